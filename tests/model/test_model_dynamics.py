"""Dynamics of the compiled model against docs/model.md §8.3, §8.4 and the NumPy reference."""
import math

import numpy as np
import pytest

from dualrotor_ros.model import SimulationDiverged, Simulator, load_parameters
from dualrotor_ros.model.kernels import generalized_forces
from dualrotor_ros.model.layout import N_DOF, dof_index
from dualrotor_ros.model.reference import ReferenceModel, SpeedProfile, solve_reference
from dualrotor_ros.model.statics import static_equilibrium

RPM = 2 * math.pi / 60
UM = 1e-6
CONSERVATIVE = {f'pedestal_{p}.damping': 0.0 for p in (1, 2, 4)}
CONSERVATIVE.update({'rotor_inner.eccentricity': 0.0, 'rotor_outer.eccentricity': 0.0})


def perturbed_start(params):
    """docs/model.md §8.4: S0 equilibrium plus a perturbation."""
    q = static_equilibrium(params)
    q[dof_index('x_I')] += 20 * UM
    q[dof_index('y_I')] += 20 * UM
    q[dof_index('thx_I')] += 2e-5
    q[dof_index('y_II')] -= 15 * UM
    q[dof_index('thy_II')] -= 3e-5
    return q


def energy_error(case, dt, duration=0.5, every=20):
    speeds = {'A': (0.0, 0.0), 'B': (10000 * RPM, 12000 * RPM)}[case]
    over = dict(CONSERVATIVE, **{'drive.inner_speed': speeds[0], 'drive.outer_speed': speeds[1],
                                 'simulation.dt': dt, 'simulation.sample_rate': 1.0 / dt})
    p = load_parameters('S2', over)
    sim = Simulator(p, freeze_cage=True, initial_positions=perturbed_start(p))
    ref = ReferenceModel(p, freeze_cage=True)
    e0 = ref.energy(0.0, sim.z)
    e_eq = ref.energy(0.0, np.concatenate([static_equilibrium(p), np.zeros(N_DOF)]))
    worst = 0.0
    for _ in range(int(round(duration / dt / every))):
        sim.advance(every)
        worst = max(worst, abs(ref.energy(sim.time, sim.z) - e0))
    return worst / (e0 - e_eq), e0 - e_eq, e_eq


@pytest.mark.parametrize('case', ['A', 'B'])
def test_energy_conservation_and_convergence(case):
    errors = [energy_error(case, dt)[0] for dt in (1e-5, 5e-6, 2.5e-6)]
    assert errors[2] < 2e-4
    assert errors[0] > errors[1] > errors[2]


def test_oscillation_energy_matches_spec():
    _, e_osc, e_eq = energy_error('A', 1e-5, duration=1e-4)
    assert e_osc == pytest.approx(0.20650, abs=5e-5)
    assert e_eq == pytest.approx(-5.3526e-3, rel=1e-3)


def test_energy_balance_with_running_cages():
    # Case C: the energy change equals the work of the turning cages (docs/model.md §8.4).
    dt = 2.5e-6
    over = dict(CONSERVATIVE, **{'simulation.dt': dt, 'simulation.sample_rate': 1.0 / dt})
    p = load_parameters('S2', over)
    sim = Simulator(p, initial_positions=perturbed_start(p))
    ref = ReferenceModel(p)
    e0 = ref.energy(0.0, sim.z)
    n = 40000    # 0.1 s
    power = np.empty(n + 1)
    energy = np.empty(n + 1)
    power[0], energy[0] = ref.vc_power(0.0, sim.z), e0
    for k in range(1, n + 1):
        sim.advance(1)
        power[k] = ref.vc_power(sim.time, sim.z)
        energy[k] = ref.energy(sim.time, sim.z)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * dt)])
    mismatch = np.max(np.abs(energy - e0 - work))
    assert np.max(np.abs(energy - e0)) > 1e-3            # the cages do real work
    assert mismatch < 1e-4 * 0.20650


def test_zero_state_stays_zero_without_gravity():
    p = load_parameters('S2', {'gravity': 0.0, 'rotor_inner.eccentricity': 0.0,
                               'rotor_outer.eccentricity': 0.0})
    sim = Simulator(p, initial_positions=np.zeros(N_DOF))
    block = sim.advance(2000)
    assert np.all(sim.z == 0.0) and np.all(block.q == 0.0)


def test_bearing_3_action_equals_reaction():
    over = {'gravity': 0.0, 'bearing_1.clearance': 1e-4, 'bearing_2.clearance': 1e-4,
            'bearing_4.clearance': 1e-4}
    p = load_parameters('S2', over)
    z = np.zeros(2 * N_DOF)
    z[dof_index('x_I')], z[dof_index('y_I')] = 6 * UM, -4 * UM
    Q, loads = np.zeros(N_DOF), np.zeros(4)
    cosv, sinv = np.cos(np.full(6, 0.3)), np.sin(np.full(6, 0.3))
    generalized_forces(z, cosv, sinv, 0.0, 0.0, 0.0, 0.0, p.scalar_vector(), p.bearing_table(),
                       Q, loads)
    assert abs(Q[0]) > 10 and loads[2] > 10 and loads[0] == loads[1] == loads[3] == 0.0
    assert Q[4] == pytest.approx(-Q[0], rel=1e-14)
    assert Q[5] == pytest.approx(-Q[1], rel=1e-14)
    # Mx = -a Fy: F3 at a = -l3 on rotor I, -F3 at a = +l5 on rotor II.
    assert Q[2] == pytest.approx(p['layout.l3'] * Q[1], rel=1e-12)
    assert Q[6] == pytest.approx(p['layout.l5'] * Q[1], rel=1e-12)


@pytest.mark.parametrize('n_balls, exponent', [(8, 1.5), (9, 1.5), (10, 10 / 9), (7, 10 / 9),
                                               (3, 1.5), (64, 1.5)])
def test_bearing_forces_ball_by_ball_for_odd_and_even_counts(n_balls, exponent):
    # The kernel pairs opposite balls when N_b is even; the reference takes every ball's
    # own cos/sin (NumPy), so both the paired and the plain loop are checked against it.
    over = {'gravity': 0.0, 'drive.inner_speed': 0.0, 'drive.outer_speed': 0.0}
    for b in (1, 2, 3, 4):
        over.update({f'bearing_{b}.n_balls': n_balls, f'bearing_{b}.contact_exponent': exponent,
                     f'bearing_{b}.cage_phase': 0.1 * b})
    p = load_parameters('S2', over)
    ref = ReferenceModel(p)
    rng = np.random.default_rng(n_balls)
    angles = np.concatenate([[p['rotor_inner.eccentric_angle'],
                              p['rotor_outer.eccentric_angle']], ref.cage_angles(0.0)])
    for _ in range(20):
        z = np.zeros(2 * N_DOF)
        z[:N_DOF] = rng.normal(scale=4 * UM, size=N_DOF)
        z[[2, 3, 6, 7]] *= 1e-2                       # tilts, rad: a few um at the bearings
        Q, loads = np.zeros(N_DOF), np.zeros(4)
        generalized_forces(z, np.cos(angles), np.sin(angles), 0.0, 0.0, 0.0, 0.0,
                           p.scalar_vector(), p.bearing_table(), Q, loads)
        expect = ref.forces(0.0, z[:N_DOF], z[N_DOF:])
        assert np.max(np.abs(loads)) > 1.0            # balls do touch
        assert np.max(np.abs(Q - expect)) < 1e-9 * np.max(np.abs(expect))


def rotate_state(z, chi):
    c, s = math.cos(chi), math.sin(chi)
    out = z.copy()
    for base in (0, N_DOF):
        for i in (0, 2, 4, 6, 8, 10, 12):
            x, y = z[base + i], z[base + i + 1]
            out[base + i], out[base + i + 1] = c * x - s * y, s * x + c * y
    return out


def test_rotation_covariance():
    chi = 0.7
    base = {'gravity': 0.0, 'simulation.sample_rate': 1e4}
    p = load_parameters('S2', base)
    z0 = np.zeros(2 * N_DOF)
    z0[:N_DOF] = perturbed_start(load_parameters('S0')) * 0.3
    z0[N_DOF + 1] = 0.01
    sim = Simulator(p, initial_positions=np.zeros(N_DOF))
    sim.set_state(z0)
    turned = {'rotor_inner.eccentric_angle': chi, 'rotor_outer.eccentric_angle': chi}
    turned.update({f'bearing_{b}.cage_phase': chi for b in (1, 2, 3, 4)})
    sim_r = Simulator(load_parameters('S2', dict(base, **turned)),
                      initial_positions=np.zeros(N_DOF))
    sim_r.set_state(rotate_state(z0, chi))
    for _ in range(5):
        sim.advance(100)
        sim_r.advance(100)      # 10000 steps in all
    expect = rotate_state(sim.z, chi)
    scale = np.max(np.abs(expect[:N_DOF]))
    assert scale > 10 * UM
    assert np.max(np.abs(sim_r.z[:N_DOF] - expect[:N_DOF])) / scale < 1e-10


@pytest.mark.parametrize('accel', [0.0, 2000.0])
def test_rk4_against_dop853_reference(accel):
    p = load_parameters('S2', {'simulation.sample_rate': 2e5, 'drive.max_acceleration': 2000.0})
    sim = Simulator(p)
    w0 = (p['drive.inner_speed'], p['drive.outer_speed'])
    if accel:
        sim.set_speed_setpoint('inner', w0[0] + 500)
        sim.set_speed_setpoint('outer', w0[1] + 500)
    ref = ReferenceModel(p, speed=SpeedProfile(w0, (accel, accel)))
    sol = solve_reference(ref, sim.z.copy(), 0.01, rtol=1e-10, atol=1e-14)
    sim.run(0.01)
    amplitude = np.max(np.abs(sol.y[:N_DOF, -1]))
    assert np.max(np.abs(sim.z[:N_DOF] - sol.y[:N_DOF, -1])) < 1e-6 * amplitude
    assert sim.speeds == pytest.approx(np.array(w0) + accel * 0.01, rel=1e-12)


def test_keyphasor_times_constant_speed():
    p = load_parameters('S2')
    sim = Simulator(p)
    times = [[], []]
    for _ in range(25):
        block = sim.advance(200)
        for r in range(2):
            times[r].extend(block.keyphasor[r])
    for r, w in enumerate((p['drive.inner_speed'], p['drive.outer_speed'])):
        t = np.array(times[r])
        k = np.arange(1, len(t) + 1)
        assert len(t) == int(0.5 * w / (2 * math.pi) - 1e-9)
        assert np.max(np.abs(t - 2 * math.pi * k / w)) < 1e-9


def test_keyphasor_times_during_a_ramp():
    a = 300.0
    p = load_parameters('S2', {'drive.inner_speed': 100.0, 'drive.outer_speed': 120.0,
                               'drive.max_acceleration': a})
    sim = Simulator(p)
    sim.set_speed_setpoint('inner', 1500.0)
    times = []
    for _ in range(50):
        times.extend(sim.advance(200).keyphasor[0])
    t = np.array(times)
    k = np.arange(1, len(t) + 1)
    exact = (-100.0 + np.sqrt(100.0 ** 2 + 4 * math.pi * k * a)) / a
    assert len(t) > 30
    assert np.max(np.abs(t - exact)) < 1e-9


def test_blocks_are_independent_of_block_size():
    p = load_parameters('S2')
    one = Simulator(p).advance(1000).probe.copy()
    sim = Simulator(p)
    parts = []
    done = 0
    for n in (37, 200, 1, 500, 262):
        block = sim.advance(n)
        assert block.first_sample == done
        parts.append(block.probe.copy())
        done += n
    assert np.array_equal(np.vstack(parts), one)


def test_a_detached_block_outlives_the_next_advance():
    """Block arrays are views of the simulator's buffers; detached() copies every one (the
    rig hands blocks to its publishing thread while the next one is computed)."""
    sim = Simulator(load_parameters('S2'))
    block = sim.advance(200)
    fields = ('probe', 'q', 'speed', 'angle', 'contact_load', 'acceleration')
    before = {f: getattr(block, f).copy() for f in fields}
    kept = block.detached()
    sim.advance(200)
    for f in fields:
        assert not np.array_equal(getattr(block, f), before[f]) or f == 'speed', f
        assert np.array_equal(getattr(kept, f), before[f]), f
    assert (kept.first_sample, kept.t0, kept.n) == (0, 0.0, 200)
    assert all(np.array_equal(a, b) for a, b in zip(kept.keyphasor, block.keyphasor))


def test_divergence_is_detected_and_reset_recovers():
    sim = Simulator(load_parameters('S2', {'simulation.divergence_limit': 60 * UM}))
    with pytest.raises(SimulationDiverged) as err:
        sim.run(0.2)
    assert err.value.time_s > 0 and 'diverged at t =' in str(err.value)
    with pytest.raises(SimulationDiverged):
        sim.advance(10)
    sim.reset()
    assert sim.advance(10).n == 10


def test_numerical_blow_up_is_reported_not_returned():
    # Far too long a step for a very stiff contact: explicit RK4 goes unstable.
    p = load_parameters('S2', {'simulation.dt': 5e-5, 'simulation.sample_rate': 2e4,
                               'bearing_1.contact_stiffness': 1e13})
    sim = Simulator(p)
    with pytest.raises(SimulationDiverged) as err:
        sim.run(1.0)
    assert err.value.state_name in ('x_I', 'y_I', 'thx_I', 'thy_I', 'x_1', 'y_1', 'x_II',
                                    'y_II', 'thx_II', 'thy_II', 'x_2', 'y_2', 'x_4', 'y_4')


def test_s1_varying_compliance_lines():
    """docs/model.md §8.3: at 100/120 r/min each bearing's Delta_y carries its own VC line."""
    p = load_parameters('S1', {'simulation.sample_rate': 1000.0})
    sim = Simulator(p, max_block_samples=15000)
    q = sim.advance(15000).q[9000:].copy()    # t = 9-15 s: every line on an exact bin
    l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
    yI, txI, yII, txII = q[:, 1], q[:, 2], q[:, 5], q[:, 6]
    signals = {
        'd1y': yI + l1 * txI - q[:, 9], 'd2y': yI - l2 * txI - q[:, 11],
        'd3y': (yI + l3 * txI) - (yII - l5 * txII), 'd4y': yII + l4 * txII - q[:, 13],
        'yI': yI,
    }

    def line(x, f_hz):
        spec = np.fft.rfft(x - x.mean())
        return 2 * np.abs(spec[int(round(f_hz * 6))]) / len(x) / UM

    expect = [('d1y', 16 / 3, 0.0202), ('d2y', 16 / 3, 0.0263), ('d3y', 56 / 3, 0.0091),
              ('d4y', 9.0, 0.0091), ('yI', 5 / 3, 0.0141), ('yI', 2.0, 0.0042),
              ('yI', 16 / 3, 0.024)]
    for name, f, amp in expect:
        assert line(signals[name], f) == pytest.approx(amp, rel=0.05), (name, f)


def test_independent_linear_ramps_and_speed_ratio():
    p = load_parameters('S2', {'drive.inner_speed': 100.0, 'drive.outer_speed': 100.0})
    sim = Simulator(p)
    sim.set_speed_setpoint('inner', 200.0, accel=100.0)    # 1 s ramp
    sim.set_speed_setpoint('outer', 150.0, accel=500.0)    # 0.1 s ramp, then hold
    block = sim.advance(4000)                              # 0.4 s
    t = block.times()
    assert block.speed[:, 0] == pytest.approx(100.0 + 100.0 * t, rel=1e-10)
    assert block.speed[:, 1] == pytest.approx(np.minimum(100.0 + 500.0 * t, 150.0), rel=1e-10)
    sim.set_speed_ratio(1.2)
    sim.set_speed_setpoint('inner', 300.0)
    sim.run(3.0)
    assert sim.speeds == pytest.approx([300.0, 360.0], rel=1e-12)


def test_ratio_follower_ramps_locked_from_reset():
    p = load_parameters('S3-I', {'drive.inner_speed': 100.0, 'drive.max_acceleration': 200.0})
    sim = Simulator(p)
    sim.set_speed_setpoint('inner', 300.0)
    block = sim.advance(4000)
    assert block.speed[:, 1] == pytest.approx(1.2 * block.speed[:, 0], rel=1e-10)
