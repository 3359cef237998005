"""The live rig in its own process, seen by a subscriber in this one: contiguous displacement
blocks for 10 s, keyphasor intervals of 2 pi / omega, /clock with the blocks, preview and joint
states consistent with the blocks, diagnostics, rig_info; achieved real-time factor 1 and 5."""
import math

import numpy as np
import psutil
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from test_rig_support import (Probe, RigProcess, assert_contiguous, block_samples,
                              rig_diagnostics, stamp_ns)
from dualrotor_ros import topics as T

DOMAIN = 70
RECORD_S = 10.0


def measured_rtf(blocks):
    """Sim time of the blocks over the wall time they arrived in."""
    (t_first, m_first), (t_last, m_last) = blocks[0], blocks[-1]
    return (stamp_ns(m_last) - stamp_ns(m_first)) * 1e-9 / (t_last - t_first)


def test_stream_contract_and_real_time():
    rig = RigProcess(DOMAIN, params_file='config/rig.yaml')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        info = probe.rig_info()
        got = probe.record(RECORD_S)
        rate = info['sample_rate']
        period_ns = round(1e9 / rate)
        assert rate == 10000.0 and info['block_samples'] == 200
        names = [p['name'] for p in info['probes']]

        # Displacement: layout, contiguity end to end, finite samples, real time.
        blocks = got.get(T.DISPLACEMENT)
        assert len(blocks) >= 0.95 * RECORD_S * 50
        m = blocks[0][1]
        assert [f.name for f in m.fields] == names
        assert {f.datatype for f in m.fields} == {8} and not m.is_bigendian and m.height == 1
        assert m.point_step == 8 * len(names) and m.header.frame_id == T.PROBE_FRAME
        stamps = assert_contiguous(blocks, period_ns)
        samples = np.concatenate([block_samples(m) for _, m in blocks])
        assert samples.shape == (len(blocks) * 200, len(names))
        assert np.all(np.isfinite(samples)) and 1e-6 < np.ptp(samples[:, 0]) < 1e-3
        rtf = measured_rtf(blocks)
        assert abs(rtf - 1.0) <= 0.05, f'achieved real-time factor {rtf:.4f}'

        # Keyphasors: one per turn at constant speed, interval 2 pi / omega within 1 us.
        for rotor in T.ROTORS:
            omega = info['parameters'][f'drive.{rotor}_speed']
            pulses = got.get(T.KEYPHASOR[rotor])
            kp = np.array([stamp_ns(m) for _, m in pulses])
            assert all(m.header.frame_id == T.KEYPHASOR_FRAME[rotor]
                       and stamp_ns(m) == T.stamp_to_ns(m.time_ref.sec, m.time_ref.nanosec)
                       for _, m in pulses)
            assert len(kp) >= 0.95 * RECORD_S * omega / (2 * math.pi)
            err = np.abs(np.diff(kp) * 1e-9 - 2 * math.pi / omega)
            assert err.max() < 1e-6, f'{rotor} keyphasor interval off by {err.max():.3g} s'

        # /clock: the end of each block, advancing with them.
        clocks = np.array([T.stamp_to_ns(m.clock.sec, m.clock.nanosec)
                           for _, m in got.get(T.CLOCK)])
        assert np.all(np.diff(clocks) == 200 * period_ns)
        ends = set((stamps + 200 * period_ns).tolist())
        assert len(ends & set(clocks.tolist())) >= len(stamps) - 2

        # Preview: every 50th sample of the blocks, contiguous at 200 Hz.
        preview = got.get(T.DISPLACEMENT_PREVIEW)
        pstamps = np.array([stamp_ns(m) for _, m in preview])
        assert np.all(np.diff(pstamps) == 50 * period_ns)
        assert list(preview[0][1].name) == names
        index = {s: i for i, s in enumerate(range(stamps[0], stamps[-1] + 200 * period_ns,
                                                  period_ns))}
        common = [(index[stamp_ns(m)], m) for _, m in preview if stamp_ns(m) in index]
        assert len(common) > 700
        for i, m in common[::50]:
            assert list(m.position) == samples[i].tolist()

        # Joint states: both rotors at their constant speeds, angles in [0, 2 pi).
        joints = got.get(T.JOINT_STATES)
        assert list(joints[0][1].name) == list(T.ROTOR_JOINTS)
        velocity = np.array([list(m.velocity) for _, m in joints])
        angle = np.array([list(m.position) for _, m in joints])
        expect = [info['parameters']['drive.inner_speed'], info['parameters']['drive.outer_speed']]
        np.testing.assert_allclose(velocity, np.tile(expect, (len(joints), 1)), rtol=1e-12)
        assert np.all((angle >= 0) & (angle < 2 * math.pi))

        # Diagnostics at 1 Hz: healthy, real time, loads and speeds. (A shared machine may
        # stall the rig briefly: then it says so with WARN and late blocks, never ERROR.)
        diags = rig_diagnostics(got)
        assert 8 <= len(diags) <= 12
        for status, values in diags:
            assert status.level in (DiagnosticStatus.OK, DiagnosticStatus.WARN), status.message
            assert values['model'] == 'ok' and values['paused'] == 'false'
            assert float(values['bearing_3_peak_contact_load_N']) > 0
            assert abs(float(values['inner_speed_rpm']) - 10000) < 1e-3
            assert int(values['late_blocks']) >= 0 and float(values['lag_s']) >= 0
        achieved = [float(v['real_time_factor_achieved']) for _, v in diags[1:]]
        assert abs(np.median(achieved) - 1.0) < 0.05, achieved

        # Far more than the machine can do: the rig says so and slips, no sample is lost.
        assert probe.set_parameters(real_time_factor=100.0)[0].successful
        got = probe.record(3.0)
        assert_contiguous(got.get(T.DISPLACEMENT), period_ns)
        status, values = rig_diagnostics(got)[-1]
        assert status.level == DiagnosticStatus.WARN and 'cannot keep up' in status.message
        assert int(values['slips']) > 0 and float(values['slipped_s']) > 0
        assert float(values['real_time_factor_achieved']) < 50
        assert 'cannot keep up with real-time factor 100' in rig.output()

        # Five times real time, set on the running rig: still contiguous, RTF 5. That needs
        # most of a core; if other jobs saturate the machine the rig must say it slips.
        probe.keep_only(T.DISPLACEMENT, T.DIAGNOSTICS)
        result = probe.set_parameters(real_time_factor=5.0)
        assert result[0].successful, result[0].reason
        probe.record(1.0)
        psutil.cpu_percent()
        fast = probe.record(RECORD_S)
        machine_busy = psutil.cpu_percent()
        blocks = fast.get(T.DISPLACEMENT)
        assert_contiguous(blocks, period_ns)
        rtf = measured_rtf(blocks)
        if abs(rtf - 5.0) > 0.25:
            diags = rig_diagnostics(fast)
            assert any(s.level == DiagnosticStatus.WARN and 'cannot keep up' in s.message
                       for s, _ in diags), f'RTF {rtf:.3f} without a warning'
            if machine_busy > 90.0:
                pytest.skip(f'machine saturated by other jobs ({machine_busy:.0f} % of all '
                            f'cores): the rig reached {rtf:.2f}x and reported slipping')
            raise AssertionError(f'achieved real-time factor {rtf:.3f}, not 5, on a machine '
                                 f'{machine_busy:.0f} % busy')
    finally:
        probe.close()
        code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log
