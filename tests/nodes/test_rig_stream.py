"""The live rig in its own process, seen by a subscriber in this one (one rig shared by the
tests of this module): contiguous displacement blocks for 10 s at real time, keyphasor intervals
of 2 pi / omega, /clock with the blocks, preview and joint states consistent with the blocks,
diagnostics, rig_info; overload slips without losing samples; five times real time set on the
running rig. Where the machine cannot give the rig the CPU it needs, the contract is that the
rig loses nothing and accounts for every second: its diagnostics' slip time plus its sim time
equal the wall time (asserted, support.rig.assert_pacing_account), and with no slip the rate
is the target within 5 %; strict timing figures are benchmarks/bench_rig.py's."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from support.rig import (Probe, RigProcess, assert_contiguous, assert_pacing_account, block_samples,
                         measured_rtf, rig_diagnostics, stamp_ns)
from dualrotor_ros.contract import topics as T

DOMAIN = 70
RECORD_S = 10.0


@pytest.fixture(scope='module')
def live():
    rig = RigProcess(DOMAIN, params_file='config/rig.yaml')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        info = probe.rig_info()
        got = probe.record(RECORD_S)
        blocks = got.get(T.DISPLACEMENT)
        period_ns = round(1e9 / info['sample_rate'])
        yield SimpleNamespace(
            rig=rig, probe=probe, info=info, got=got, blocks=blocks, period_ns=period_ns,
            names=[p['name'] for p in info['probes']],
            stamps=assert_contiguous(blocks, period_ns),
            samples=np.concatenate([block_samples(m) for _, m in blocks]))
    finally:
        probe.close()
        rig.stop()


def test_displacement_layout_contiguity_and_real_time(live):
    assert live.info['sample_rate'] == 10000.0 and live.info['block_samples'] == 200
    blocks, names = live.blocks, live.names
    m = blocks[0][1]
    assert [f.name for f in m.fields] == names
    assert {f.datatype for f in m.fields} == {8} and not m.is_bigendian and m.height == 1
    assert m.point_step == 8 * len(names) and m.header.frame_id == T.PROBE_FRAME
    assert live.samples.shape == (len(blocks) * 200, len(names))
    assert np.all(np.isfinite(live.samples)) and 1e-6 < np.ptp(live.samples[:, 0]) < 1e-3
    sim_s, slipped_s, wall_s = assert_pacing_account(live.got, 1.0)
    if slipped_s == 0:
        rtf = measured_rtf(blocks)
        assert abs(rtf - 1.0) <= 0.05, f'real-time factor {rtf:.4f} and no slip reported'
        assert len(blocks) >= 0.95 * RECORD_S * 50
    # What the rig says it stepped is what arrived: contiguous blocks spanning its sim time
    # (less the one or two blocks still on their way when the recording stopped).
    assert (len(blocks) + 2) * 0.02 >= sim_s, (len(blocks), sim_s)


def test_keyphasor_once_per_turn(live):
    for rotor in T.ROTORS:
        omega = live.info['parameters'][f'drive.{rotor}_speed']
        pulses = live.got.get(T.KEYPHASOR[rotor])
        kp = np.array([stamp_ns(m) for _, m in pulses])
        assert all(m.header.frame_id == T.KEYPHASOR_FRAME[rotor]
                   and stamp_ns(m) == T.stamp_to_ns(m.time_ref.sec, m.time_ref.nanosec)
                   and m.source == T.KEYPHASOR_SOURCE[rotor] for _, m in pulses)
        span_s = (live.stamps[-1] - live.stamps[0]) * 1e-9
        assert len(kp) >= 0.95 * span_s * omega / (2 * math.pi)
        err = np.abs(np.diff(kp) * 1e-9 - 2 * math.pi / omega)
        assert err.max() < 1e-6, f'{rotor} keyphasor interval off by {err.max():.3g} s'


def test_clock_marks_the_end_of_each_block(live):
    clocks = np.array([T.stamp_to_ns(m.clock.sec, m.clock.nanosec)
                       for _, m in live.got.get(T.CLOCK)])
    assert np.all(np.diff(clocks) == 200 * live.period_ns)
    ends = set((live.stamps + 200 * live.period_ns).tolist())
    assert len(ends & set(clocks.tolist())) >= len(live.stamps) - 2


def test_preview_is_every_50th_sample_of_the_blocks(live):
    preview = live.got.get(T.DISPLACEMENT_PREVIEW)
    pstamps = np.array([stamp_ns(m) for _, m in preview])
    assert np.all(np.diff(pstamps) == 50 * live.period_ns)
    assert list(preview[0][1].name) == live.names
    index = {s: i for i, s in enumerate(range(live.stamps[0],
                                              live.stamps[-1] + 200 * live.period_ns,
                                              live.period_ns))}
    common = [(index[stamp_ns(m)], m) for _, m in preview if stamp_ns(m) in index]
    assert len(common) > 0.7 * len(live.blocks) * 4
    for i, m in common[::50]:
        assert list(m.position) == live.samples[i].tolist()
        assert m.header.frame_id == T.PROBE_FRAME and not m.velocity and not m.effort


def test_joint_states_at_constant_speed(live):
    joints = live.got.get(T.JOINT_STATES)
    assert list(joints[0][1].name) == list(T.ROTOR_JOINTS)
    velocity = np.array([list(m.velocity) for _, m in joints])
    angle = np.array([list(m.position) for _, m in joints])
    p = live.info['parameters']
    expect = [p['drive.inner_speed'], p['drive.outer_speed']]
    np.testing.assert_allclose(velocity, np.tile(expect, (len(joints), 1)), rtol=1e-12)
    assert np.all((angle >= 0) & (angle < 2 * math.pi))
    # Angles advance by omega * 5 ms between consecutive states (on the circle).
    error = np.diff(angle, axis=0) - np.array(expect) * 0.005
    assert np.abs((error + math.pi) % (2 * math.pi) - math.pi).max() < 1e-6


def test_diagnostics_at_1_hz(live):
    # A shared machine may stall the rig briefly: then it says so with WARN, never ERROR.
    diags = rig_diagnostics(live.got)
    assert 8 <= len(diags) <= 12
    for status, values in diags:
        assert status.level in (DiagnosticStatus.OK, DiagnosticStatus.WARN), status.message
        assert values['model'] == 'ok' and values['paused'] == 'false'
        assert float(values['bearing_3_peak_contact_load_N']) > 0
        assert abs(float(values['inner_speed_rpm']) - 10000) < 1e-3
        assert int(values['late_blocks']) >= 0 and float(values['lag_s']) >= 0
        # At real time the model takes a few per cent of the wall clock, not most of it.
        assert 0 < float(values['model_time_share']) < 0.5, values['model_time_share']
    _, slipped_s, _ = assert_pacing_account(live.got, 1.0)
    if slipped_s == 0:
        achieved = [float(v['real_time_factor_achieved']) for _, v in diags[1:]]
        assert abs(np.median(achieved) - 1.0) < 0.05, achieved


def test_overload_slips_and_loses_no_sample(live):
    # Far more than the machine can do: the rig says so and slips, no sample is lost.
    probe = live.probe
    assert probe.set_parameters(real_time_factor=100.0)[0].successful
    try:
        probe.record(1.0)   # the report straddling the rate change is not on one schedule
        got = probe.record(3.0)
        assert_contiguous(got.get(T.DISPLACEMENT), live.period_ns)
        # Each slip is accounted for: 100 x wall = sim + slipped + lag, to within one block.
        assert assert_pacing_account(got, 100.0)[1] > 0
        status, values = rig_diagnostics(got)[-1]
        assert status.level == DiagnosticStatus.WARN and 'cannot keep up' in status.message
        assert int(values['slips']) > 0 and float(values['slipped_s']) > 0
        assert float(values['real_time_factor_achieved']) < 50
        # Behind schedule the stepping thread hardly leaves the model (the messages are
        # published by another thread): most of the wall clock is in Simulator.advance.
        assert 0.5 < float(values['model_time_share']) <= 1.0, values['model_time_share']
        assert 'cannot keep up with real-time factor 100' in live.rig.output()
    finally:
        assert probe.set_parameters(real_time_factor=1.0)[0].successful


def test_five_times_real_time_on_the_running_rig(live):
    # RTF 5 needs most of a core: the rig reaches it, or its slip time is exactly the
    # shortfall; it loses nothing either way (bench_rig.py measures how fast it goes).
    probe = live.probe
    probe.keep_only(T.DISPLACEMENT, T.DIAGNOSTICS)
    result = probe.set_parameters(real_time_factor=5.0)
    assert result[0].successful, result[0].reason
    try:
        probe.record(1.0)
        fast = probe.record(RECORD_S)
        blocks = fast.get(T.DISPLACEMENT)
        assert_contiguous(blocks, live.period_ns)
        sim_s, slipped_s, wall_s = assert_pacing_account(fast, 5.0)
        if slipped_s == 0:
            rtf = measured_rtf(blocks)
            assert abs(rtf - 5.0) <= 0.25, f'real-time factor {rtf:.3f} and no slip reported'
        target = [v['real_time_factor_target'] for _, v in rig_diagnostics(fast)]
        assert target and set(target) == {'5'}
    finally:
        assert probe.set_parameters(real_time_factor=1.0)[0].successful


def test_clean_shutdown(live):
    code, log = live.rig.stop()
    assert code == 0 and 'Traceback' not in log, log
