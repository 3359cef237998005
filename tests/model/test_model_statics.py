"""Static equilibrium and the bearing force law against docs/model.md §8 (derived checks)."""
import math

import numpy as np
import pytest

from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.kernels import bearing_force
from dualrotor_ros.model.layout import N_DOF, dof_index
from dualrotor_ros.model.reference import ReferenceModel, SpeedProfile
from dualrotor_ros.model.statics import (StaticSolveError, static_bearing_loads,
                                         static_equilibrium, static_residual)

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


def bearing_deflections(p, q):
    """Journal minus housing of bearings 1..4 (x, y), from the layout of docs/model.md §1-2."""
    l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
    xI, yI, txI, tyI, xII, yII, txII, tyII = q[:8]
    return np.array([[xI - l1 * tyI - q[8], yI + l1 * txI - q[9]],
                     [xI + l2 * tyI - q[10], yI - l2 * txI - q[11]],
                     [(xI - l3 * tyI) - (xII + l5 * tyII), (yI + l3 * txI) - (yII - l5 * txII)],
                     [xII - l4 * tyII - q[12], yII + l4 * txII - q[13]]])


def test_three_balls_journal_slides_into_the_polygon_corner():
    # Three balls at 0, 120, 240 deg: a vertical load cannot sit on one ball. The journal slides
    # along a flat of the clearance triangle into its corner, where two balls share the load:
    # F_0 = R / sqrt3, F_240 = 2 R / sqrt3 (bearing 1, load up); bearing 3 carries -R3 on
    # balls 0 and 120 deg. Deflection of each ball d = (F / C_b)^(2/3) beyond the clearance.
    gamma = 5e-6
    p = load_parameters('S0', {'bearing_1.n_balls': 3, 'bearing_1.clearance': gamma,
                               'bearing_3.n_balls': 3, 'bearing_3.clearance': gamma})
    q = static_equilibrium(p)
    assert np.max(np.abs(static_residual(q, p))) < 1e-9
    r1, _, r3, _ = static_bearing_loads(p)
    cb = p['bearing_1.contact_stiffness']
    sq3 = math.sqrt(3.0)
    d = lambda f: (f / cb) ** (2.0 / 3.0)  # noqa: E731
    dx = gamma + d(r1 / sq3)
    expect1 = (dx, -(2 / sq3) * (gamma + d(2 * r1 / sq3) + 0.5 * dx))
    dx = gamma + d(r3 / sq3)
    expect3 = (dx, (2 / sq3) * (gamma + d(2 * r3 / sq3) + 0.5 * dx))
    got = bearing_deflections(p, q)
    assert got[0] / UM == pytest.approx(np.array(expect1) / UM, abs=1e-6)
    assert got[2] / UM == pytest.approx(np.array(expect3) / UM, abs=1e-6)


ISSUE_SET = {   # issue 10: ended in StaticSolveError (residual 0.65 N) before the relaxation
    'bearing_1.n_balls': 11, 'bearing_1.clearance': 6.03e-7,
    'bearing_1.contact_stiffness': 1.1037e10,
    'bearing_2.n_balls': 9, 'bearing_2.clearance': 1.7246e-5,
    'bearing_2.contact_stiffness': 8.225e9,
    'bearing_3.n_balls': 6, 'bearing_3.clearance': 1.1199e-5,
    'bearing_3.contact_stiffness': 1.4933e10,
    'bearing_4.n_balls': 8, 'bearing_4.clearance': 9.799e-6,
    'bearing_4.contact_stiffness': 1.9174e10,
    'pedestal_1.stiffness': 3.713e6, 'pedestal_1.cubic_stiffness': 2.731e12,
    'pedestal_1.damping': 1867, 'pedestal_2.stiffness': 3.567e6, 'pedestal_2.damping': 1786,
    'pedestal_4.stiffness': 4.381e6, 'pedestal_4.cubic_stiffness': 0, 'pedestal_4.damping': 910,
    'bearing_1.cage_phase': 0.055, 'bearing_2.cage_phase': 0.469, 'bearing_3.cage_phase': 0.138,
    'bearing_4.cage_phase': 0.710}


def test_issue_set_starts_and_each_bearing_carries_its_statics_load():
    p = load_parameters('S2', overrides=ISSUE_SET)
    q = static_equilibrium(p)
    ref = ReferenceModel(p, speed=SpeedProfile((0.0, 0.0)))
    assert np.max(np.abs(ref.forces(0.0, q, np.zeros(N_DOF)))) < 1e-7
    # Statically determinate: every bearing force is vertical and equals its rigid-body load.
    forces = ref.bearing_forces(q, 0.0)
    r1, r2, r3, r4 = static_bearing_loads(p)
    assert forces == pytest.approx(np.array([[0, r1], [0, r2], [0, -r3], [0, r4]]), abs=1e-7)


def test_too_soft_a_support_is_refused_with_the_reason():
    # k = 1 N/m, no cubic term: the pedestal would sag by its load in metres.
    p = load_parameters('S0', {'pedestal_1.stiffness': 1.0, 'pedestal_1.cubic_stiffness': 0.0})
    with pytest.raises(StaticSolveError, match=r'divergence limit: y_1 = -8\d\.\d+'):
        static_equilibrium(p)


def test_untilted_rotor_is_refused_with_the_reason():
    p = load_parameters('S0', {'layout.l1': 0.0, 'layout.l2': 0.0})
    with pytest.raises(StaticSolveError, match='layout.l1 [+] layout.l2 = 0'):
        static_equilibrium(p)


def force(delta_um, cage, gamma=1e-6, p=None):
    p = p or load_parameters('S2', {'bearing_1.clearance': gamma})
    fx, fy, _ = bearing_force(delta_um[0] * UM, delta_um[1] * UM, math.cos(cage),
                              math.sin(cage), p.bearing_table()[0])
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
