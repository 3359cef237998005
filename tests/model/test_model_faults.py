"""Fault physics of the model against known answers (docs/faults.md).

Defect lines at the kinematic ball-pass frequencies (geometry), the rub force law and the
backward whirl it drives, support offsets against the support stiffness, switched-off faults
bit for bit, and the fault terms of the kernel against the independent NumPy reference.
"""
import math

import numpy as np
import pytest

from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.model.kernels import generalized_forces_at
from dualrotor_ros.model.layout import N_DOF, N_STATE
from dualrotor_ros.model.reference import ReferenceModel, solve_reference
from dualrotor_ros.model.statics import static_equilibrium

UM = 1e-6
FS = 1000.0           # Hz, S1 sample rate
WINDOW = 3000         # samples: T_eq = 3 s at S1, so every line sits on a bin (df = 1/3 Hz)


def s1_signals(over):
    """Pedestal-1 probe and bearing-3 deflection at S1 over one T_eq after a 1 s transient."""
    p = load_parameters('S1', dict(over, **{'simulation.sample_rate': FS}))
    sim = Simulator(p, max_block_samples=WINDOW)
    sim.advance(1000)
    block = sim.advance(WINDOW)
    q = block.q
    l3, l5 = p['layout.l3'], p['layout.l5']
    return {'pedestal_1_y': block.probe[:, sim.probe_names.index('pedestal_1_y')].copy(),
            'delta_3y': (q[:, 1] + l3 * q[:, 2]) - (q[:, 5] - l5 * q[:, 6])}


def line(x, f_hz):
    spec = np.fft.rfft(x - x.mean())
    k = int(round(f_hz * WINDOW / FS))
    assert abs(k * FS / WINDOW - f_hz) < 1e-9     # on a bin
    return 2 * np.abs(spec[k]) / len(x)


def kinematics(p, b, f_inner_ring, f_outer_ring):
    """Cage and ball-pass frequencies from the rolling law (no code under test)."""
    ri, ro = p[f'bearing_{b}.inner_race_radius'], p[f'bearing_{b}.outer_race_radius']
    nb = p[f'bearing_{b}.n_balls']
    fc = (ri * f_inner_ring + ro * f_outer_ring) / (ri + ro)
    return nb * abs(f_inner_ring - fc), nb * abs(f_outer_ring - fc)


DEFECT = 2e-6        # m, about half the static ball deflection: the ball loses most of its load


def test_inner_race_defect_on_bearing_1_adds_bpfi():
    p = load_parameters('S1')
    f_i = p['drive.inner_speed'] / (2 * math.pi)
    bpfi, _ = kinematics(p, 1, f_i, 0.0)
    assert bpfi == pytest.approx(8.0, rel=1e-12)       # N_b r_o / (r_i + r_o) f_I
    clean = s1_signals({})['pedestal_1_y']
    spall = s1_signals({'bearing_1.inner_race_defect_depth': DEFECT,
                        'bearing_1.inner_race_defect_width': 0.2})['pedestal_1_y']
    assert line(spall, bpfi) > 100 * line(clean, bpfi)
    assert line(spall, bpfi) > 2 * max(line(spall, bpfi - 1 / 3), line(spall, bpfi + 1 / 3))


@pytest.mark.parametrize('race, direction', [('outer_race', 1), ('inner_race', 1),
                                             ('outer_race', -1)])
def test_bearing_3_defects_with_both_rings_turning(race, direction):
    p = load_parameters('S1')
    f_i = p['drive.inner_speed'] / (2 * math.pi)
    f_o = direction * p['drive.outer_speed'] / (2 * math.pi)     # outer ring: rotor II
    bpfi, bpfo = kinematics(p, 3, f_i, f_o)
    f = bpfi if race == 'inner_race' else bpfo
    expect = {('outer_race', 1): 4 / 3, ('inner_race', 1): 2.0, ('outer_race', -1): 44 / 3}
    assert f == pytest.approx(expect[race, direction], rel=1e-12)
    base = {'drive.outer_direction': direction}
    clean = s1_signals(base)['delta_3y']
    spall = s1_signals(dict(base, **{f'bearing_3.{race}_defect_depth': DEFECT,
                                     f'bearing_3.{race}_defect_width': 0.2}))['delta_3y']
    assert line(spall, f) > 50 * line(clean, f)
    if race == 'outer_race':   # (the inner race's 2.0 Hz coincides with f_II and has f_I beside)
        assert line(spall, f) > 100 * max(line(spall, f - 1 / 3), line(spall, f + 1 / 3))


def test_spall_appears_mid_run():
    p = load_parameters('S1', {'simulation.sample_rate': FS})
    a, b = Simulator(p), Simulator(p)
    first_a, first_b = a.advance(500).q.copy(), b.advance(500).q.copy()
    assert np.array_equal(first_a, first_b)
    b.update_parameters({'bearing_1.inner_race_defect_depth': DEFECT})
    qa, qb = a.advance(2000).q, b.advance(2000).q
    assert np.max(np.abs(qa - qb)) > 0.05 * UM


def test_defect_depth_zero_and_offsets_zero_change_nothing():
    base = load_parameters('S2')
    same = {f'bearing_{b}.{race}_defect_{q}': v for b in (1, 2, 3, 4)
            for race in ('inner_race', 'outer_race') for q, v in (('width', 0.3), ('angle', 1.0))}
    same.update({'pedestal_2.offset_x': 0.0, 'rub_inner.friction': 0.9})
    ref, other = Simulator(base), Simulator(base.replace(same))
    for _ in range(3):
        assert np.array_equal(ref.advance(700).probe, other.advance(700).probe)
    assert np.array_equal(ref.z, other.z)


def test_rub_rings_the_orbit_never_reaches_change_nothing():
    base = load_parameters('S2')
    rings = {'rub_inner.stiffness': 1e8, 'rub_outer.stiffness': 1e8, 'rub_shafts.stiffness': 1e8,
             'rub_inner.clearance': 1e-3, 'rub_outer.clearance': 1e-3,
             'rub_shafts.clearance': 1e-4, 'rub_inner.friction': 0.5}
    ref, other = Simulator(base), Simulator(base.replace(rings))
    for _ in range(4):
        a, b = ref.advance(1000), other.advance(1000)
        assert np.array_equal(a.probe, b.probe)
        assert np.array_equal(a.acceleration, b.acceleration)
    assert np.array_equal(ref.z, other.z)
    # The S2 orbit does reach 100 um: the same ring closer in changes the trajectory.
    near = Simulator(base.replace({'rub_inner.stiffness': 2e6, 'rub_inner.clearance': 1e-4}))
    near.run(0.4)
    assert np.max(np.abs(near.z[:N_DOF] - ref.z[:N_DOF])) > 1 * UM


def test_rub_force_law():
    """A rotor pressed 10 um into a ring, spinning forward: normal push back, friction -t."""
    gap, k, mu, c, radius = 50 * UM, 3e6, 0.25, 200.0, 0.125
    over = {'rub_inner.stiffness': k, 'rub_inner.clearance': gap, 'rub_inner.friction': mu,
            'rub_inner.damping': c, 'rub_inner.radius': radius, 'gravity': 0.0,
            'rotor_inner.eccentricity': 0.0, 'rotor_outer.eccentricity': 0.0}
    over.update({f'bearing_{b}.clearance': 100 * UM for b in (1, 2, 3, 4)})
    p = load_parameters('S2', over)
    chi = 0.6                         # contact direction
    z = np.zeros(N_STATE)
    z[0], z[1] = (gap + 10 * UM) * math.cos(chi), (gap + 10 * UM) * math.sin(chi)
    vr = 0.02                         # m/s outwards
    z[N_DOF], z[N_DOF + 1] = vr * math.cos(chi), vr * math.sin(chi)
    Q, loads = np.zeros(N_DOF), np.zeros(4)
    generalized_forces_at(z, np.zeros(8), 100.0, 120.0, 0.0, 0.0, p.scalar_vector(),
                          p.bearing_table(), Q, loads)
    fn = k * 10 * UM + c * vr
    slip = 100.0 * radius             # m/s, no tangential orbit speed
    n, t = np.array([math.cos(chi), math.sin(chi)]), np.array([-math.sin(chi), math.cos(chi)])
    expect = -fn * n - mu * fn * math.tanh(slip / 0.01) * t
    assert np.all(loads == 0.0)       # inside every bearing clearance
    assert Q[:2] == pytest.approx(expect, rel=1e-12)
    assert np.all(Q[2:] == 0.0)


def test_shaft_rub_acts_equal_and_opposite_with_moments():
    over = {'rub_shafts.stiffness': 1e7, 'rub_shafts.clearance': 2 * UM, 'gravity': 0.0,
            'rub_shafts.friction': 0.3, 'rotor_inner.eccentricity': 0.0,
            'rotor_outer.eccentricity': 0.0}
    over.update({f'bearing_{b}.clearance': 100 * UM for b in (1, 2, 3, 4)})
    p = load_parameters('S2', over)
    z = np.zeros(N_STATE)
    z[0], z[1] = 3 * UM, -4 * UM                 # rotor I off by 5 um, rotor II centred
    Q, loads = np.zeros(N_DOF), np.zeros(4)
    generalized_forces_at(z, np.zeros(8), 100.0, -120.0, 0.0, 0.0, p.scalar_vector(),
                          p.bearing_table(), Q, loads)
    fn = 1e7 * 3 * UM
    n, t = np.array([0.6, -0.8]), np.array([0.8, 0.6])
    slip = (100.0 + 120.0) * p['rub_shafts.radius']       # counter-rotating: the sum
    f = -fn * n - 0.3 * fn * math.tanh(slip / 0.01) * t
    l3, l5 = p['layout.l3'], p['layout.l5']
    assert Q[[0, 1]] == pytest.approx(f, rel=1e-12)
    assert Q[[4, 5]] == pytest.approx(-f, rel=1e-12)
    assert Q[[2, 3]] == pytest.approx([l3 * f[1], -l3 * f[0]], rel=1e-12)
    assert Q[[6, 7]] == pytest.approx([l5 * f[1], -l5 * f[0]], rel=1e-12)


def backward_ratio(over):
    p = load_parameters('S2', dict({'drive.inner_speed': 300.0, 'drive.outer_speed': 360.0},
                                   **over))
    sim = Simulator(p)
    sim.run(0.3)
    q = sim.advance(3000).q
    orbit = q[:, 0] + 1j * q[:, 1]
    spec = np.abs(np.fft.fft((orbit - orbit.mean()) * np.hanning(len(orbit)))) ** 2
    f = np.fft.fftfreq(len(orbit), sim.sample_period)
    return spec[f < 0].sum() / spec[f > 0].sum()


def test_touched_ring_with_friction_drives_backward_whirl():
    ring = {'rub_inner.stiffness': 5e6, 'rub_inner.clearance': 40 * UM}
    free = backward_ratio({})
    smooth = backward_ratio(dict(ring, **{'rub_inner.friction': 0.0}))
    rough = backward_ratio(dict(ring, **{'rub_inner.friction': 0.3}))
    assert free < 0.03                 # unbalance response: forward whirl
    assert rough > 5 * free            # full spectrum: backward content from the rub
    assert rough > 1.15 * smooth       # friction opposing the forward slip adds to it


def test_support_offset_shifts_the_equilibrium_as_the_support_stiffness_predicts():
    """Pedestal 2's rest point moved by 10 um in x: at rest its spring pulls the pedestal
    there against the bearing, whose reaction depends on the rotor; in the statically
    determinate rotor the x loads stay zero, so the pedestal moves by exactly the offset."""
    p0 = load_parameters('S0')
    dx = 10 * UM
    q0 = static_equilibrium(p0)
    q1 = static_equilibrium(p0.replace({'pedestal_2.offset_x': dx}))
    # Pedestal 2 follows its rest point; the rotor follows its bearing: a rigid-body tilt
    # and shift of rotor I through bearing 2's station, everything vertical unchanged.
    assert q1[10] - q0[10] == pytest.approx(dx, rel=1e-6)
    l1, l2 = p0['layout.l1'], p0['layout.l2']
    # Rotor I: x at bearing 1 unchanged, x at bearing 2 moves by dx (u_x = x + a thy).
    assert (q1[0] - l1 * q1[3]) - (q0[0] - l1 * q0[3]) == pytest.approx(0.0, abs=1e-3 * dx)
    assert (q1[0] + l2 * q1[3]) - (q0[0] + l2 * q0[3]) == pytest.approx(dx, rel=1e-3)
    assert np.max(np.abs(q1[[1, 9, 11, 13]] - q0[[1, 9, 11, 13]])) < 1e-3 * dx
    # A vertical offset on pedestal 1 lifts it by the offset: the load is the same, so the
    # spring's deflection from its (moved) rest point is unchanged.
    q2 = static_equilibrium(p0.replace({'pedestal_1.offset_y': dx}))
    assert q2[9] - q0[9] == pytest.approx(dx, rel=1e-6)


def test_support_offset_shifts_by_the_load_over_the_stiffness_when_the_bearing_pulls():
    """With the rotor shaft held, an x offset loads the bearing: the pedestal and the
    journal share it as two springs in series (support k + 3 alpha r^2 tangent, bearing)."""
    p0 = load_parameters('S0')
    from dualrotor_ros.model.linear import linearise
    lin = linearise(p0)
    dx = 0.2 * UM
    # Rotor II held through bearings 3 and 4; a small offset of pedestal 4 in x moves the
    # whole rotor II: with the linear tangents, pedestal 4 moves by dx k_s / (k_s + k_eff).
    q0 = static_equilibrium(p0)
    q1 = static_equilibrium(p0.replace({'pedestal_4.offset_x': dx}))
    K = lin.K.copy()
    k_s = lin.support_stiffness[2][0]
    load = np.zeros(N_DOF)
    load[12] = k_s * dx                # the moved rest point as a force on pedestal 4
    expect = np.linalg.solve(K, load)
    assert q1 - q0 == pytest.approx(expect, abs=0.02 * dx)


FAULT_CASES = {
    'defects and offsets': {
        'bearing_1.inner_race_defect_depth': 5 * UM, 'bearing_1.inner_race_defect_width': 0.3,
        'bearing_3.outer_race_defect_depth': 3 * UM, 'bearing_3.outer_race_defect_width': 0.3,
        'bearing_3.outer_race_defect_angle': 1.0, 'bearing_4.inner_race_defect_depth': 3 * UM,
        'bearing_4.inner_race_defect_width': 0.3, 'pedestal_1.offset_x': 20 * UM,
        'pedestal_4.offset_y': -10 * UM},
    'counter-rotation, rubs': {
        'drive.outer_direction': -1, 'rub_inner.stiffness': 5e6, 'rub_inner.clearance': 60 * UM,
        'rub_inner.friction': 0.3, 'rub_shafts.stiffness': 1e7, 'rub_shafts.clearance': 2 * UM,
        'rub_shafts.friction': 0.2, 'bearing_3.clearance': 5 * UM, 'rub_inner.damping': 50.0,
        'bearing_3.outer_race_defect_depth': 3 * UM, 'bearing_3.outer_race_defect_width': 0.3},
}


@pytest.mark.parametrize('case', list(FAULT_CASES))
def test_fault_terms_rk4_against_dop853_reference(case):
    over = dict(FAULT_CASES[case], **{'simulation.sample_rate': 2e5})
    p = load_parameters('S2', over)
    sim = Simulator(p)
    clean = Simulator(load_parameters('S2', {'simulation.sample_rate': 2e5}),
                      initial_positions=sim.z[:N_DOF].copy())
    t_end = 0.005
    sol = solve_reference(ReferenceModel(p), sim.z.copy(), t_end, rtol=1e-9, atol=1e-14)
    sim.run(t_end)
    clean.run(t_end)
    amplitude = np.max(np.abs(sol.y[:N_DOF, -1]))
    error = np.max(np.abs(sim.z[:N_DOF] - sol.y[:N_DOF, -1]))
    effect = np.max(np.abs(sim.z[:N_DOF] - clean.z[:N_DOF]))
    assert error < 2e-5 * amplitude
    assert effect > 1000 * error        # the faults matter far beyond the integration error
