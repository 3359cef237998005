"""Driving the live rig from another process: the drive follows a setpoint at the configured
acceleration, bad setpoints and parameter sets are refused with the limit and the rig carries on,
a clearance change on the running rig changes the response, the outer rotor follows the inner
one with a speed ratio, pause pauses, reset resets."""
import math
import time

import numpy as np
from rcl_interfaces.srv import DescribeParameters
from std_srvs.srv import SetBool, Trigger

from test_rig_support import (Probe, RigProcess, assert_contiguous, block_samples,
                              rig_diagnostics, speeds_from, stamp_ns)
from dualrotor_ros import topics as T
from dualrotor_ros.model import Simulator, load_parameters

DOMAIN = 71
ACCEL = 80.0          # rad/s^2, set at start instead of the default 50
PERIOD_NS = 100_000   # 10 kHz
W0 = 1000.0 * math.pi / 3.0    # 10000 r/min, S2 inner speed


def peak_to_peak(received, probe_index):
    x = np.concatenate([block_samples(m)[:, probe_index]
                        for _, m in received.get(T.DISPLACEMENT)])
    return np.ptp(x)


def test_drive_bad_input_parameters_pause_reset():
    rig = RigProcess(DOMAIN, f'drive.max_acceleration:={ACCEL}')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)

        # The drive follows a setpoint at the configured acceleration, samples stay contiguous.
        probe.record(0.3)
        target = W0 + 40.0
        probe.send_setpoint('inner', target)
        got = probe.record(1.5)
        assert_contiguous(got.get(T.DISPLACEMENT), PERIOD_NS)
        t, w = speeds_from(got)
        ramp = (w[:, 0] > W0 + 2.0) & (w[:, 0] < target - 2.0)
        assert ramp.sum() > 50
        slope = np.polyfit(t[ramp], w[ramp, 0], 1)[0]
        assert abs(slope - ACCEL) < 0.01 * ACCEL, f'drive accelerates at {slope:.3f} rad/s^2'
        assert w[-1, 0] == target and np.all(w[:, 1] == w[0, 1])

        # Bad setpoints: refused with a warning naming the limit; the rig keeps its setpoint.
        for bad in (math.nan, math.inf, -1.0, 2500.0):
            probe.send_setpoint('inner', bad)
        got = probe.record(1.0)
        assert len(got.get(T.DISPLACEMENT)) >= 40
        _, w = speeds_from(got)
        assert np.all(w[:, 0] == target)
        warnings = [line for line in rig.output().splitlines()
                    if '[WARN]' in line and 'drive.max_speed' in line and '2000' in line]
        assert len(warnings) == 4, rig.output()
        assert all(f'keeping {target:.6g} rad/s' in line for line in warnings)

        # Model parameters are declared with unit, range and whether they change at run time.
        request = DescribeParameters.Request(
            names=['bearing_3.clearance', 'simulation.dt', 'bearing_1.n_balls'])
        clearance, dt, balls = probe.call(DescribeParameters, 'describe_parameters',
                                          request).descriptors
        assert '[m]' in clearance.description and not clearance.read_only
        assert clearance.floating_point_range[0].to_value == 100e-6
        assert dt.read_only and '[s]' in dt.description
        assert balls.integer_range[0].from_value == 3 and balls.read_only

        # Parameter sets out of range, refused by the model, or read-only: refused with a reason.
        for name, value, why in (('bearing_3.clearance', 1.0, 'range'),
                                 ('pedestal_1.stiffness', 0.0, 'outside the allowed range'),
                                 ('simulation.dt', 1e-6, 'read-only')):
            result = probe.set_parameters(**{name.replace('.', '__'): value})[0]
            assert not result.successful and why in result.reason, (name, result.reason)

        # A clearance change on the running rig changes the response (inner disk, x).
        before = peak_to_peak(probe.record(1.0), 0)
        result = probe.set_parameters(bearing_3__clearance=50e-6)[0]
        assert result.successful, result.reason
        probe.record(0.5)
        after = peak_to_peak(probe.record(1.0), 0)
        assert after > 1.3 * before, (before, after)
        assert probe.rig_info()['parameters']['bearing_3.clearance'] == 50e-6

        # With a speed ratio the outer rotor follows the inner one; its own setpoint is refused.
        assert probe.set_parameters(drive__speed_ratio=1.2)[0].successful
        probe.send_setpoint('outer', 1000.0)
        probe.wait_for(lambda: speeds_from(probe.received)[1][-1, 1] == 1.2 * target, 3.0,
                       'the outer rotor at 1.2 x the inner setpoint')
        assert 'outer rotor follows the inner one at drive.speed_ratio = 1.2' in rig.output()
        assert probe.set_parameters(drive__speed_ratio=0.0)[0].successful

        # Pause stops the stream and the clock; resume continues from the same sample.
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
        time.sleep(1.0)
        blocks = probe.received.get(T.DISPLACEMENT)
        assert len(blocks) > n_blocks + 40
        assert_contiguous(blocks, PERIOD_NS)
        waits = np.diff([t for t, _ in blocks])
        assert waits.max() > 1.0, 'no pause in the stream'

        # Reset: back to t = 0, initial speeds and, with the clearance restored, the samples
        # of the model's configured initial state (the same model run here).
        assert probe.set_parameters(bearing_3__clearance=1e-6)[0].successful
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
    finally:
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
