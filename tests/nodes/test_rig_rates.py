"""The live rig at the rates the README promises besides the default: `real_time_factor` 0 (as
fast as possible: sim time runs ahead of the wall clock, the stream stays contiguous) and a
20 kHz `simulation.sample_rate` (blocks of 400 samples 20 ms apart, contiguous, rig_info says
so). Each rig is a real process on its own domain; the probe keeps only displacement."""
import numpy as np

from support.domains import DOMAINS
from support.rig import Probe, RigProcess, assert_contiguous, block_samples, stamp_ns
from dualrotor_ros.contract import topics as T

FLAT_OUT_DOMAIN, FAST_SAMPLING_DOMAIN = DOMAINS['test_rig_rates']
PROBES = 10   # the default probe set (README)


def started_rig(domain, *params):
    rig = RigProcess(domain, *params, params_file='config/rig.yaml')
    probe = Probe(domain)
    try:
        probe.wait_started(rig)
        info = probe.rig_info()
        probe.keep_only(T.DISPLACEMENT)
    except BaseException:
        probe.close()
        rig.stop()
        raise
    return rig, probe, info


def stop(rig, probe):
    probe.close()
    code, log = rig.stop()
    assert code == 0 and 'Traceback' not in log, log


def sim_over_wall(blocks):
    """Sim seconds per wall second of arrival (least-squares slope over the blocks)."""
    wall = np.array([t for t, _ in blocks])
    sim = np.array([stamp_ns(m) for _, m in blocks]) * 1e-9
    return np.polyfit(wall - wall[0], sim - sim[0], 1)[0]


def test_real_time_factor_zero_runs_ahead_and_stays_contiguous():
    rig, probe, info = started_rig(FLAT_OUT_DOMAIN, 'real_time_factor:=0.0')
    try:
        assert info['sample_rate'] == 10000.0 and info['block_samples'] == 200
        received = probe.record_blocks(250, timeout=60.0)   # 5 sim s
        blocks = received.get(T.DISPLACEMENT)
        assert_contiguous(blocks, 100_000)
        # unpaced: more than one sim second per wall second (the kernel alone does ~10x here)
        assert sim_over_wall(blocks) > 1.0
    finally:
        stop(rig, probe)


def test_twenty_kilohertz_blocks_are_contiguous_with_the_right_width():
    rig, probe, info = started_rig(FAST_SAMPLING_DOMAIN, 'simulation.sample_rate:=20000.0')
    try:
        assert info['sample_rate'] == 20000.0 and info['block_samples'] == 400
        received = probe.record_blocks(60, timeout=30.0)
        blocks = received.get(T.DISPLACEMENT)
        stamps = assert_contiguous(blocks, 50_000)
        assert set(np.diff(stamps)) == {20_000_000}        # 400 samples of 50 us
        for _, m in blocks:
            assert (m.height, m.width) == (1, 400)
            assert len(m.fields) == PROBES and m.point_step == 8 * PROBES
            assert m.row_step == 400 * m.point_step and len(m.data) == m.row_step
        # one continuous signal: no step where one block meets the next (the largest jump
        # between blocks is no larger than the largest jump inside them)
        x = np.concatenate([block_samples(m) for _, m in blocks])
        jumps = np.abs(np.diff(x, axis=0))
        seams = np.arange(400, len(x), 400) - 1
        inside = np.delete(jumps, seams, axis=0)
        assert np.all(jumps[seams].max(axis=0) <= inside.max(axis=0))
    finally:
        stop(rig, probe)
