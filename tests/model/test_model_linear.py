"""Linearisation, natural frequencies and critical speeds against docs/model.md §8.2."""
import numpy as np
import pytest

from dualrotor_ros.model import layout as L
from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.linear import RPM, bearing_kinematics, linearise
from dualrotor_ros.model.reference import ReferenceModel


@pytest.fixture(scope='module')
def lin():
    return linearise(load_parameters('S0'))


def test_tangent_stiffnesses(lin):
    expect = [(1.902e7, 4.324e7), (2.383e7, 4.988e7), (1.282e7, 3.783e7), (1.282e7, 3.783e7)]
    for K, (kxx, kyy) in zip(lin.bearing_stiffness, expect):
        assert (K[0, 0], K[1, 1]) == pytest.approx((kxx, kyy), rel=1e-3)
    assert np.ravel(lin.support_stiffness) == pytest.approx(
        [2.619e6, 2.858e6, 2.717e6, 3.152e6, 2.550e6, 2.649e6], rel=1e-3)


def test_natural_frequencies_at_rest(lin):
    expect = [77.4, 84.2, 120.3, 124.9, 147.7, 156.1, 424.3, 622.7, 710.8, 757.1, 895.7, 905.9,
              1267.2, 1359.7]
    # Contact modes shift by ~0.1 Hz with the cage averaging (docs/model.md §8.2: about +-1 %).
    assert lin.natural_frequencies() == pytest.approx(expect, rel=3e-4, abs=0.06)


def test_critical_speeds_within_one_percent(lin):
    inner = lin.critical_speeds('inner') / RPM
    outer = lin.critical_speeds('outer') / RPM
    assert inner == pytest.approx([4644, 5051, 7076, 7659, 8681, 9597], rel=0.01)
    assert outer == pytest.approx([4644, 5051, 7110, 7618, 8725, 9537], rel=0.01)


def test_damped_modes_at_operating_speed(lin):
    freq, decay, zeta = lin.damped_modes(10000 * RPM, 12000 * RPM)
    assert decay.min() == pytest.approx(20.2, abs=0.1)
    assert freq[np.argmin(decay)] == pytest.approx(77, abs=1)
    rotor = zeta[freq < 200]
    assert rotor.min() > 0.035 and rotor.max() < 0.095


# Distinct lever arms (the default has l4 = l5) so that a swapped arm cannot pass.
SKEWED_ARMS = {'layout.l1': 0.47, 'layout.l2': 0.31, 'layout.l3': 0.09, 'layout.l4': 0.13,
               'layout.l5': 0.17}


@pytest.mark.parametrize('scenario, overrides', [('S2', None), ('realistic', None),
                                                 ('S2', SKEWED_ARMS)])
def test_bearing_kinematics_matches_the_reference_deltas(scenario, overrides):
    # Both give Delta_b = journal minus housing, (x, y) in m, bearings 1-4 in order, without
    # the clearance (the reference subtracts gamma per ball, in ball_deflections).
    params = load_parameters(scenario, overrides)
    rows = bearing_kinematics(params)
    ref = ReferenceModel(params)
    rng = np.random.default_rng(21)
    scale = np.where(np.isin(np.arange(L.N_DOF), L.ROTATIONAL_DOFS), 1e-4, 1e-5)   # rad, m
    for q in rng.standard_normal((20, L.N_DOF)) * scale:
        expect = ref.deltas(q)
        assert expect.shape == (4, 2)
        for b in (1, 2, 3, 4):
            assert rows[b - 1].shape == (2, L.N_DOF)
            assert rows[b - 1] @ q == pytest.approx(expect[b - 1], rel=1e-12, abs=1e-20)


def _rigid_point(q, body, a):
    """(x, y) of the point at signed distance a along +z from body's centre, by exact
    right-handed rotation matrices about +x then +y (a pedestal only translates)."""
    x, y = {'I': (0, 1), 'II': (4, 5), 'p1': (8, 9), 'p2': (10, 11), 'p4': (12, 13)}[body]
    p = np.array([q[x], q[y], 0.0])
    if body in ('I', 'II'):
        thx, thy = (q[2], q[3]) if body == 'I' else (q[6], q[7])
        cx, sx, cy, sy = np.cos(thx), np.sin(thx), np.cos(thy), np.sin(thy)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
        ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
        p = p + ry @ rx @ np.array([0.0, 0.0, a])
    return p[:2]


def test_bearing_kinematics_is_the_small_angle_limit_of_rigid_motion():
    # Independent of both twins: journal and housing of each bearing as points of rigid bodies
    # (docs/model.md §1: which body carries which ring, and the signed lever arms), moved by
    # one degree of freedom at a time; tilts by exact rotations, so agreement to ~th holds.
    params = load_parameters('S2', SKEWED_ARMS)
    l1, l2, l3, l4, l5 = (SKEWED_ARMS[f'layout.l{i}'] for i in range(1, 6))
    rings = [(('I', -l1), ('p1', 0.0)), (('I', l2), ('p2', 0.0)), (('I', -l3), ('II', l5)),
             (('II', -l4), ('p4', 0.0))]
    rows = bearing_kinematics(params)
    step = 1e-6                                 # m or rad: second order ~1e-12 of first
    for dof in range(L.N_DOF):
        q = np.zeros(L.N_DOF)
        q[dof] = step
        for b, (journal, housing) in enumerate(rings):
            expect = _rigid_point(q, *journal) - _rigid_point(q, *housing)
            assert rows[b] @ q == pytest.approx(expect, rel=1e-5, abs=1e-18), (dof, b + 1)
