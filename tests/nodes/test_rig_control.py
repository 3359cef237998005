"""Driving the live rig from another process: the drive follows a setpoint at the configured
acceleration and a ramp request at its own rate on the sim clock (through a parameter change,
back to the drive's limit at the next setpoint), bad setpoints, ramp requests and parameter sets
are refused with the limit and the rig carries on,
a clearance change on the running rig changes the response, the outer rotor follows the inner
one with a speed ratio, pause pauses, reset resets, and after a resume or a reset the rig runs at
real time again by its own account and by the blocks' arrival (support.rig.assert_real_time).
One rig is shared by the tests of this module; each test leaves the parameters it changed as it
found them."""
import math
import time
from types import SimpleNamespace

import numpy as np
import pytest
from rcl_interfaces.srv import DescribeParameters
from std_srvs.srv import SetBool, Trigger

from support.rig import (Probe, RigProcess, assert_contiguous, assert_real_time, block_samples,
                         rig_diagnostics, speeds_from, stamp_ns)
from dualrotor_ros.contract import topics as T
from dualrotor_ros.model import Simulator, load_parameters

DOMAIN = 71
ACCEL = 80.0          # rad/s^2, set at start instead of the default 50
PERIOD_NS = 100_000   # 10 kHz
W0 = 1000.0 * math.pi / 3.0    # 10000 r/min, S2 inner speed


def peak_to_peak(received, probe_index):
    x = np.concatenate([block_samples(m)[:, probe_index]
                        for _, m in received.get(T.DISPLACEMENT)])
    return np.ptp(x)


@pytest.fixture(scope='module')
def live():
    rig = RigProcess(DOMAIN, f'drive.max_acceleration:={ACCEL}')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        yield SimpleNamespace(rig=rig, probe=probe)
    finally:
        probe.close()
        rig.stop()


def settled_peak_to_peak(probe, probe_index=0, blocks=50, rel=0.05, windows=30):
    """Peak-to-peak of windows of `blocks` blocks (1 s of sim time), recorded one after the
    other until the last three lie within `rel` of each other: a plateau, once a transient has
    died out (two in a row could agree while the response still creeps a few % a second)."""
    pps = []
    for _ in range(windows):
        pps.append(peak_to_peak(probe.record_blocks(blocks, timeout=30.0), probe_index))
        last = pps[-3:]
        if len(last) == 3 and max(last) < (1 + rel) * min(last):
            return last[-1]
    raise AssertionError(f'the response did not settle in {windows} windows ({pps})')


def slope(t, w, low, high):
    inside = (w > low) & (w < high)
    assert inside.sum() > 20, (low, high)
    return np.polyfit(t[inside], w[inside], 1)[0]


def settle_at(probe, omega):
    """Set the inner setpoint and wait until the drive is there."""
    probe.send_setpoint('inner', omega)

    probe.wait_for(lambda: last_speed(probe, 0) == omega, 5.0, f'the inner rotor at {omega} rad/s')


def last_speed(probe, rotor):
    """The latest received speed of a rotor (rad/s), None before any joint_states (right after
    the probe cleared its record)."""
    w = speeds_from(probe.received)[1]
    return w[-1, rotor] if len(w) else None


def test_drive_follows_a_setpoint_at_the_configured_acceleration(live):
    probe = live.probe
    settle_at(probe, W0)
    probe.record(0.3)
    target = W0 + 40.0
    probe.clear()
    probe.send_setpoint('inner', target)
    # Until the drive is there, not for a span of wall time a starved host may stretch.
    probe.wait_for(lambda: last_speed(probe, 0) == target, 10.0, f'the inner rotor at {target}')
    got = probe.received
    assert_contiguous(got.get(T.DISPLACEMENT), PERIOD_NS)
    t, w = speeds_from(got)
    ramp = (w[:, 0] > W0 + 2.0) & (w[:, 0] < target - 2.0)
    assert ramp.sum() > 50
    slope = np.polyfit(t[ramp], w[ramp, 0], 1)[0]
    assert abs(slope - ACCEL) < 0.01 * ACCEL, f'drive accelerates at {slope:.3f} rad/s^2'
    assert w[-1, 0] == target and np.all(w[:, 1] == w[0, 1])


def test_a_ramp_request_runs_at_its_rate_on_the_sim_clock(live):
    # 5 rad/s^2 asked, below the drive's 80: the slope is the asked rate in sim seconds
    # (joint_states stamps), also across a parameter change mid-ramp (which resets the drive's
    # rates inside the model); the next plain setpoint is followed at drive.max_acceleration.
    probe = live.probe
    settle_at(probe, W0)
    target, rate = W0 + 30.0, 5.0
    probe.clear()
    probe.send_ramp('inner', target, rate)
    probe.wait_for(lambda: (last_speed(probe, 0) or 0) > W0 + 5, 10.0, 'the ramp under way')
    assert probe.set_parameters(drive__max_acceleration=ACCEL)[0].successful
    assert last_speed(probe, 0) < target - 5, 'the parameter change came after the ramp'
    probe.wait_for(lambda: last_speed(probe, 0) == target, 20.0, f'the inner rotor at {target}')
    t, w = speeds_from(probe.received)
    assert slope(t, w[:, 0], W0 + 1.0, target - 1.0) == pytest.approx(rate, rel=0.01)
    probe.clear()
    probe.send_setpoint('inner', W0)
    probe.wait_for(lambda: last_speed(probe, 0) == W0, 10.0, f'the inner rotor at {W0}')
    t, w = speeds_from(probe.received)
    assert slope(t, w[:, 0], W0 + 2.0, target - 2.0) == pytest.approx(-ACCEL, rel=0.01)
    assert np.all(w[:, 1] == w[0, 1])   # the outer rotor was left alone
    assert 'inner ramp:' in live.rig.output()


def test_bad_ramp_requests_are_refused_with_the_limit(live):
    probe, target = live.probe, W0 + 20.0
    settle_at(probe, target)
    log_before = len(live.rig.output().splitlines())
    bad = [((math.nan, 10.0), 'drive.max_speed'), ((2500.0, 10.0), 'drive.max_speed'),
           ((-1.0, 10.0), 'drive.max_speed'), ((W0, math.nan), 'drive.max_acceleration'),
           ((W0, 0.0), 'drive.max_acceleration'), ((W0, -5.0), 'drive.max_acceleration'),
           ((W0, ACCEL + 1.0), 'drive.max_acceleration'), ((W0,), 'needs data'),
           ((W0, 10.0, 1.0), 'needs data')]
    for values, _ in bad:
        probe.send_ramp('inner', *values)
    got = probe.record_blocks(40)
    _, w = speeds_from(got)
    assert np.all(w[:, 0] == target)
    probe.wait_for(lambda: sum('[WARN]' in line for line in
                               live.rig.output().splitlines()[log_before:]) >= len(bad),
                   10.0, 'a warning per bad ramp request')
    warnings = [line for line in live.rig.output().splitlines()[log_before:]
                if '[WARN]' in line]
    assert len(warnings) == len(bad), warnings
    for line, (_, limit) in zip(warnings, bad):
        assert limit in line and f'keeping {target:.6g} rad/s' in line, line
    assert live.rig.proc.poll() is None


def test_bad_setpoints_are_refused_and_the_setpoint_kept(live):
    probe, target = live.probe, W0 + 20.0
    settle_at(probe, target)
    log_before = len(live.rig.output().splitlines())   # this test's lines only
    for bad in (math.nan, math.inf, -1.0, 2500.0):
        probe.send_setpoint('inner', bad)
    got = probe.record_blocks(40)
    _, w = speeds_from(got)
    assert np.all(w[:, 0] == target)
    warnings = [line for line in live.rig.output().splitlines()[log_before:]
                if '[WARN]' in line and 'drive.max_speed' in line and '2000' in line]
    assert len(warnings) == 4, live.rig.output()
    assert all(f'keeping {target:.6g} rad/s' in line for line in warnings)


def test_parameters_are_described_with_unit_range_and_mutability(live):
    request = DescribeParameters.Request(
        names=['bearing_3.clearance', 'simulation.dt', 'bearing_1.n_balls',
               'wait_for_subscribers'])
    clearance, dt, balls, wait = live.probe.call(DescribeParameters, 'describe_parameters',
                                                 request).descriptors
    assert '[m]' in clearance.description and not clearance.read_only
    assert clearance.floating_point_range[0].to_value == 100e-6
    assert dt.read_only and '[s]' in dt.description
    assert balls.integer_range[0].from_value == 3 and balls.read_only
    assert wait.read_only and 'displacement' in wait.description


@pytest.mark.parametrize('name, value, why', [
    ('bearing_3.clearance', 1.0, 'range'),
    ('pedestal_1.stiffness', 0.0, 'outside the allowed range'),
    ('simulation.dt', 1e-6, 'read-only'),
    ('real_time_factor', math.nan, 'real_time_factor'),
])
def test_bad_parameter_sets_are_refused_with_a_reason(live, name, value, why):
    result = live.probe.set_parameters(**{name.replace('.', '__'): value})[0]
    assert not result.successful and why in result.reason, (name, result.reason)
    assert live.rig.proc.poll() is None


def test_clearance_change_on_the_running_rig_changes_the_response(live):
    probe = live.probe
    settle_at(probe, W0)
    # The speed ramp's transient dies out first (1 s windows until two agree to 5 %).
    before = settled_peak_to_peak(probe)
    result = probe.set_parameters(bearing_3__clearance=50e-6)[0]
    assert result.successful, result.reason
    try:
        after = settled_peak_to_peak(probe)
        # At 50 um bearing 3 has coexisting steady orbits, and the phase of the orbit at the
        # change (the host's timing) picks one: 1.24x, 1.34x or 1.71x of `before` (the model
        # offline, the change at ten phases). A settled window is within 5 % of its
        # neighbours (settled_peak_to_peak), so 1.15x, three times that, tells a change from
        # none on every one of them.
        assert after > 1.15 * before, (before, after)
        assert probe.rig_info()['parameters']['bearing_3.clearance'] == 50e-6
    finally:
        assert probe.set_parameters(bearing_3__clearance=1e-6)[0].successful


def test_outer_rotor_follows_the_inner_one_with_a_ratio(live):
    probe, target = live.probe, W0 + 40.0
    settle_at(probe, target)
    assert probe.set_parameters(drive__speed_ratio=1.2)[0].successful
    try:
        probe.send_setpoint('outer', 1000.0)
        probe.wait_for(lambda: last_speed(probe, 1) == 1.2 * target, 3.0,
                       'the outer rotor at 1.2 x the inner setpoint')
        assert 'outer rotor follows the inner one at drive.speed_ratio = 1.2' in \
            live.rig.output()
    finally:
        assert probe.set_parameters(drive__speed_ratio=0.0)[0].successful


def test_pause_and_resume_keep_the_stream_contiguous(live):
    probe = live.probe
    probe.record(0.5)
    assert probe.call(SetBool, 'pause', SetBool.Request(data=True)).success
    time.sleep(0.3)   # what was published before the pause may still be on its way
    n_blocks, n_clock = probe.received.count(T.DISPLACEMENT), probe.received.count(T.CLOCK)
    time.sleep(1.0)
    assert probe.received.count(T.DISPLACEMENT) == n_blocks
    assert probe.received.count(T.CLOCK) == n_clock
    status, values = rig_diagnostics(probe.received)[-1]
    assert values['paused'] == 'true', status.message
    assert probe.call(SetBool, 'pause', SetBool.Request(data=False)).success
    # A count, not a second of wall time: a starved host delivered 32 blocks in one (CI).
    probe.wait_for(lambda: probe.received.count(T.DISPLACEMENT) > n_blocks + 40, 10.0,
                   '40 blocks after the resume')
    blocks = probe.received.get(T.DISPLACEMENT)
    assert_contiguous(blocks, PERIOD_NS)
    waits = np.diff([t for t, _ in blocks])
    assert waits.max() > 1.0, 'no pause in the stream'
    # Real time again, over a window that starts 1 s of sim time after the resume.
    probe.record_blocks(50)
    assert_real_time(probe.record_blocks(200, timeout=60.0))


def test_reset_returns_to_the_configured_initial_state(live):
    # Back to t = 0, initial speeds and the samples of the model's configured initial state
    # (the same model run here; every parameter changed above is back at its start value).
    probe = live.probe
    probe.send_setpoint('inner', W0 + 30.0)
    probe.clear()
    response = probe.call(Trigger, 'reset', Trigger.Request())
    assert response.success and 't = 0' in response.message
    time.sleep(1.0)
    after_reset = [m for _, m in probe.received.get(T.DISPLACEMENT) if stamp_ns(m) == 0]
    assert len(after_reset) == 1, 'no block from t = 0 after the reset'
    model = Simulator(load_parameters('S2', {'drive.max_acceleration': ACCEL}))
    np.testing.assert_allclose(block_samples(after_reset[0]), model.advance(200).probe,
                               rtol=1e-12, atol=1e-18)
    _, w = speeds_from(probe.received)
    assert w[-1, 0] == W0
    # Real time again, over a window that starts 1 s of sim time after the reset.
    probe.record_blocks(50)
    assert_real_time(probe.record_blocks(200, timeout=60.0))


def test_clean_shutdown(live):
    code, log = live.rig.stop()
    assert code == 0 and 'Traceback' not in log, log
