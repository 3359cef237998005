"""Fault, instrument and accelerometer parameters: declared, off by default, bad values refused."""
import math
import warnings

import numpy as np
import pytest

from dualrotor_ros.model import PARAMETER_SPECS, ParameterError, Simulator, load_parameters
from dualrotor_ros.model.layout import N_DOF
from dualrotor_ros.model.parameters import StepSizeWarning

DEFECTS = [f'bearing_{b}.{race}_defect_{q}' for b in (1, 2, 3, 4)
           for race in ('inner_race', 'outer_race') for q in ('depth', 'width', 'angle')]
RUBS = [f'{r}.{q}' for r in ('rub_inner', 'rub_outer', 'rub_shafts')
        for q in ('clearance', 'stiffness', 'friction', 'damping', 'radius')]
OFFSETS = [f'pedestal_{p}.offset_{a}' for p in (1, 2, 4) for a in ('x', 'y')]
SENSORS = [f'sensors.{k}' for k in ('probe_noise', 'probe_quantisation', 'probe_runout',
                                    'probe_range', 'accelerometer_noise', 'keyphasor_jitter',
                                    'seed')]


def test_every_fault_parameter_is_declared_runtime_and_off():
    p = load_parameters('S2')
    for key in DEFECTS + RUBS + OFFSETS + SENSORS:
        assert PARAMETER_SPECS[key].runtime, key
    for key in DEFECTS:
        if key.endswith('depth'):
            assert p[key] == 0.0
    for key in RUBS:
        if key.endswith('stiffness'):
            assert p[key] == 0.0
    assert all(p[k] == 0.0 for k in OFFSETS + SENSORS)
    assert p['drive.outer_direction'] == 1
    assert not PARAMETER_SPECS['drive.outer_direction'].runtime
    assert PARAMETER_SPECS['bearing_1.inner_race_defect_width'].unit == 'rad'
    assert PARAMETER_SPECS['sensors.seed'].integer


@pytest.mark.parametrize('key, value, words', [
    ('bearing_1.inner_race_defect_depth', -1e-6, ['bearing_1.inner_race_defect_depth', 'm']),
    ('bearing_2.outer_race_defect_width', 0.0, ['bearing_2.outer_race_defect_width', 'rad']),
    ('bearing_3.inner_race_defect_width', -0.1, ['bearing_3.inner_race_defect_width']),
    # Ball spacing of bearing 1 (8 balls) is pi/4 = 0.785 rad.
    ('bearing_1.outer_race_defect_width', 0.8, ['bearing_1.outer_race_defect_width', '0.785398',
                                                'ball spacing']),
    ('bearing_4.outer_race_defect_angle', math.nan, ['bearing_4.outer_race_defect_angle',
                                                     'finite']),
    ('rub_inner.clearance', 0.0, ['rub_inner.clearance', 'allowed range']),
    ('rub_outer.clearance', -1e-4, ['rub_outer.clearance']),
    ('rub_shafts.friction', 1.5, ['rub_shafts.friction', '[0, 1]']),
    ('rub_inner.friction', -0.1, ['rub_inner.friction']),
    ('rub_outer.stiffness', float('inf'), ['rub_outer.stiffness', 'finite']),
    ('pedestal_2.offset_x', 'up', ['pedestal_2.offset_x', 'number']),
    ('drive.outer_direction', 0, ['drive.outer_direction', '1 or -1']),
    ('drive.outer_direction', 2, ['drive.outer_direction']),
    ('sensors.seed', 1.5, ['sensors.seed', 'integer']),
    ('sensors.probe_noise', -1e-7, ['sensors.probe_noise']),
])
def test_bad_fault_values_are_refused(key, value, words):
    with pytest.raises(ParameterError) as err:
        load_parameters('S2', {key: value})
    for w in words:
        assert w in str(err.value)


def test_counter_rotation_accepted():
    assert load_parameters('S2', {'drive.outer_direction': -1})['drive.outer_direction'] == -1


def test_runtime_refusal_keeps_the_previous_state():
    sim = Simulator(load_parameters('S2'))
    sim.advance(10)
    before = sim.params.as_dict()
    z = sim.z.copy()
    bad = {'bearing_1.inner_race_defect_depth': 5e-6, 'rub_inner.friction': 2.0}
    with pytest.raises(ParameterError, match='rub_inner.friction'):
        sim.update_parameters(bad)
    assert sim.params.as_dict() == before and np.array_equal(sim.z, z)
    with pytest.raises(ParameterError, match='cannot change on a running model'):
        sim.update_parameters({'drive.outer_direction': -1})
    sim.update_parameters({'bearing_1.inner_race_defect_depth': 5e-6,
                           'pedestal_1.offset_x': 1e-5, 'sensors.probe_noise': 1e-7})
    assert sim.params['bearing_1.inner_race_defect_depth'] == 5e-6
    assert sim.advance(10).n == 10


def test_accelerometer_block():
    sim = Simulator(load_parameters('S2'))
    assert sim.accelerometer_names == ('pedestal_1_x', 'pedestal_1_y', 'pedestal_2_x',
                                       'pedestal_2_y', 'pedestal_4_x', 'pedestal_4_y')
    block = sim.advance(50)
    assert block.acceleration.shape == (50, 6) and np.all(np.isfinite(block.acceleration))


def test_acceleration_is_the_derivative_of_the_pedestal_velocities():
    # Sampled at every step: central differences of the velocities against the samples.
    dt = 5e-6
    sim = Simulator(load_parameters('S2', {'simulation.sample_rate': 1 / dt}))
    sim.run(0.02)
    n = 400
    vel = np.empty((n, 6))
    acc = np.empty((n, 6))
    for i in range(n):
        acc[i] = sim.advance(1).acceleration[0]    # at the sample, before the step
        vel[i] = sim.z[N_DOF + 8:N_DOF + 14]       # state after the step: sample i + 1
    # vel[i] is at t_{i+1}, so (vel[i] - vel[i-2]) / 2 dt is the derivative at t_{i-1}.
    fd = (vel[2:] - vel[:-2]) / (2 * dt)
    scale = np.max(np.abs(acc))
    assert scale > 100.0                              # m/s^2: the S2 orbit shakes the pedestals
    # Central-difference error (third derivative x dt^2 / 6) of the contact content: ~6e-5.
    assert np.max(np.abs(fd - acc[2:])) < 5e-4 * scale
    assert np.max(np.abs(fd - acc[1:-1])) > 2e-3 * scale   # one sample off is visible


def test_step_size_check_warns_for_a_stiff_contact():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        load_parameters('S2')                                   # the default step is fine
        load_parameters('S2', {'bearing_1.contact_exponent': 10 / 9})
    with pytest.warns(StepSizeWarning, match='simulation.dt'):
        load_parameters('S2', {'simulation.dt': 5e-5, 'simulation.sample_rate': 2e4,
                               'bearing_1.contact_stiffness': 1e13})
    with pytest.warns(StepSizeWarning, match='bearing_2'):
        # A roller with the ball's stiffness value: the inconsistency issue 10 found.
        load_parameters('S2', {'bearing_2.contact_exponent': 10 / 9,
                               'bearing_2.roller_contact_stiffness': 1.06e10})


def test_roller_uses_its_own_stiffness():
    p = load_parameters('S2', {'bearing_2.contact_exponent': 10 / 9})
    B = p.bearing_table()
    assert B[1, 1] == p['bearing_2.roller_contact_stiffness'] and B[0, 1] == 1.06e10
    # Palmgren: delta = 2 x 3.84e-5 Q^0.9 / l^0.8 (mm, N; two races), l = 10 mm roller.
    q = 100.0
    delta = 2 * 3.84e-5 * q ** 0.9 / 10.0 ** 0.8 * 1e-3
    assert p['bearing_2.roller_contact_stiffness'] * delta ** (10 / 9) == pytest.approx(
        q, rel=1e-4)
    assert math.isclose(p['bearing_2.contact_exponent'], 10 / 9)


def test_instruments_hooked_only_when_active():
    p = load_parameters('S2')
    clean = Simulator(p).advance(300)
    sim = Simulator(p)
    assert not sim.instruments.active
    same = sim.advance(300)
    assert np.array_equal(same.probe, clean.probe)
    noisy = Simulator(p.replace({'sensors.probe_noise': 1e-6, 'sensors.seed': 7}))
    a = noisy.advance(300).probe.copy()
    assert noisy.instruments.active
    assert 0.5e-6 < np.std(a - clean.probe) < 2e-6
    noisy.reset()
    assert np.array_equal(noisy.advance(300).probe, a)        # reset restarts the streams
    sim.update_parameters({'sensors.accelerometer_noise': 0.1})
    assert sim.instruments.active
    sim.update_parameters({'sensors.accelerometer_noise': 0.0})
    assert not sim.instruments.active
