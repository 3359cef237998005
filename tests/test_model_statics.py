"""Static equilibrium and the bearing force law against MODEL-SPEC section 8.1."""
import math

import numpy as np
import pytest

from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.kernels import bearing_force, bearing_tuples
from dualrotor_ros.model.layout import dof_index
from dualrotor_ros.model.statics import static_bearing_loads, static_equilibrium, static_residual

UM = 1e-6


@pytest.fixture(scope='module')
def s0():
    p = load_parameters('S0')
    return p, static_equilibrium(p)


def test_bearing_loads_from_statics(s0):
    p, _ = s0
    r1, r2, r3, r4 = static_bearing_loads(p)
    assert (r3, r4) == pytest.approx((29.430, 29.430), abs=5e-4)
    assert r2 == pytest.approx(100.553, abs=5e-4)
    assert r1 == pytest.approx(66.218, abs=6e-4)   # spec rounds 66.2175 up
    g = p['gravity']
    springs = np.array([r1 + 2.0 * g, r2 + 2.0 * g, r4 + 2.5 * g])
    assert springs == pytest.approx([85.838, 120.173, 53.955], abs=5e-4)
    assert springs.sum() == pytest.approx(259.965, abs=5e-4)


def test_full_solve_matches_spec(s0):
    p, q = s0
    assert np.max(np.abs(static_residual(q, p))) < 1e-9
    expect = {'y_I': -43.8261, 'thx_I': 15.2253, 'y_II': -34.0517, 'thx_II': 70.4758,
              'y_1': -32.7708, 'y_2': -44.2247, 'y_4': -21.1609}
    for name, value in expect.items():
        assert q[dof_index(name)] / UM == pytest.approx(value, abs=2e-3), name
    for name in ('x_I', 'thy_I', 'x_II', 'thy_II', 'x_1', 'x_2', 'x_4'):
        assert abs(q[dof_index(name)]) < 1e-12, name
    # Bearing deflections (journal minus housing).
    l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
    yI, txI, yII, txII = q[1], q[2], q[5], q[6]
    d1 = yI + l1 * txI - q[9]
    d2 = yI - l2 * txI - q[11]
    d3 = (yI + l3 * txI) - (yII - l5 * txII)
    d4 = yII + l4 * txII - q[13]
    expect = [-3.4427, -4.1690, 2.3195, -2.3195]
    assert np.array([d1, d2, d3, d4]) / UM == pytest.approx(expect, abs=2e-4)


def test_equilibrium_with_cage_phase_and_odd_balls():
    # No symmetry shortcut here: the root finder must do the work.
    p = load_parameters('S0', {'bearing_1.cage_phase': 0.2, 'bearing_3.n_balls': 9})
    q = static_equilibrium(p)
    assert np.max(np.abs(static_residual(q, p))) < 1e-9
    assert abs(q[dof_index('x_I')]) > 1e-10     # the asymmetric ball pattern pushes sideways


def force(delta_um, cage, gamma=1e-6, p=None):
    p = p or load_parameters('S2', {'bearing_1.clearance': gamma})
    fx, fy, _ = bearing_force(delta_um[0] * UM, delta_um[1] * UM, math.cos(cage),
                              math.sin(cage), bearing_tuples(p.bearing_table())[0])
    return np.array([fx, fy])


@pytest.mark.parametrize('delta, cage, expect', [
    ((5, 0), 0.0, (-145.3236, 0.0)),
    ((5, 0), math.pi / 8, (-141.9494, 0.0)),
    ((0, -3.4427), 0.0, (0.0, 66.2197)),
    ((3, -4), 0.3, (-83.9973, 114.5739)),
])
def test_bearing_force_unit_values(delta, cage, expect):
    assert force(delta, cage) == pytest.approx(expect, abs=2e-4)


def test_bearing_force_zero_inside_clearance_covariant_and_periodic():
    for d in ((1, 0), (0.6, -0.8), (0, 0), (-0.3, 0.2)):
        assert np.all(force(d, 0.37) == 0.0)
    delta = np.array([3.0, -4.0])
    f0 = force(delta, 0.3)
    chi = 0.7
    R = np.array([[math.cos(chi), -math.sin(chi)], [math.sin(chi), math.cos(chi)]])
    assert force(R @ delta, 0.3 + chi) == pytest.approx(R @ f0, rel=1e-12, abs=1e-9)
    assert force(delta, 0.3 + 2 * math.pi / 8) == pytest.approx(f0, rel=1e-12, abs=1e-9)
