"""The `fault` console tool against a real rig process over DDS (ROS_DOMAIN_ID 131): set, show,
clear and schedules through the rig's standard parameter services; refusals carry the rig's
reason and change nothing; the rig keeps running."""
import subprocess

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters

from support.bagtools import REPO, ros_env, script
from dualrotor_ros.contract import topics as T
from dualrotor_ros.nodes.fault import FaultToolError, expand_keys, parse_pairs, split_at
from support.rig import Probe, RigProcess

pytestmark = pytest.mark.slow    # a rig start or tens of simulated seconds

DOMAIN = 131
DEPTH = 'bearing_1.inner_race_defect_depth'
WIDTH = 'bearing_1.inner_race_defect_width'


def fault(*args, timeout=200):
    # --timeout 150: a generous margin for a starved host (the rig answers at its next block)
    # (15-90 s, more on a loaded machine) when the cache is cold; the rig answers after that.
    p = subprocess.run([script('fault'), '--timeout', '150', *args],
                       env=ros_env(DOMAIN), capture_output=True, text=True, timeout=timeout,
                       cwd=REPO)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope='module')
def rig():
    proc = RigProcess(DOMAIN, 'scenario:=S1')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(proc)
        yield proc, probe
    finally:
        probe.close()
        code, log = proc.stop()
        assert code == 0, log


def values(probe, *names):
    res = probe.call(GetParameters, 'get_parameters', GetParameters.Request(names=list(names)))
    out = {}
    for n, v in zip(names, res.values):
        out[n] = v.integer_value if v.type == ParameterType.PARAMETER_INTEGER else v.double_value
    return out


def still_streaming(probe):
    got = probe.record(1.0)
    assert got.count(T.DISPLACEMENT) > 10


def test_set_show_clear_on_the_live_rig(rig):
    proc, probe = rig
    code, out, err = fault('set', DEPTH, '5e-6', WIDTH, '0.1')
    assert code == 0, err
    assert 'set bearing_1.inner_race_defect_depth = 5e-06' in out and 'rig time' in out
    assert values(probe, DEPTH, WIDTH) == {DEPTH: 5e-6, WIDTH: 0.1}
    code, out, err = fault('show')
    assert code == 0, err
    assert 'active: bearing_1 inner race defect 5e-06 m deep, 0.1 rad wide' in out
    assert f'  {DEPTH} = 5e-06 *' in out          # * = differs from the start-up state
    # the rig's ground truth (faults topic): the change with the sim time it took effect
    change = next(ln for ln in out.splitlines() if f'{DEPTH}: 0.0 -> 5e-06' in ln)
    assert float(change.split('t = ')[1].split(' s')[0]) > 0
    code, out, err = fault('clear', 'bearing_1')
    assert code == 0, err
    assert 'cleared' in out and DEPTH in out
    after = values(probe, DEPTH, WIDTH)
    assert after[DEPTH] == 0.0 and after[WIDTH] != 0.1     # the start-up values
    code, out, _ = fault('clear', '--all')
    assert code == 0 and 'nothing to clear' in out
    still_streaming(probe)


REFUSED = [      # what only the rig can check: its current set, read-only parameters
    ((WIDTH, '1.0'), 'ball spacing'),                         # 8 balls: at most 0.785 rad
    (('drive.outer_direction', '-1'), 'read-only'),           # a restart parameter
    # Atomic: one bad value and nothing is applied, not even the good one.
    ((DEPTH, '7e-6', WIDTH, '2.0'), 'ball spacing'),
]

# The model's range check, done before any rig is looked for (no rig on this domain).
REFUSED_LOCALLY = [
    ((DEPTH, '-5e-6'), 'outside the allowed range [0,'),
    (('bearing_3.outer_race_defect_width', '-0.1'), 'bearing_3.outer_race_defect_width'),
    (('rub_inner.clearance', '0'), "'rub_inner.clearance' = 0.0 is outside"),
    (('rub_outer.friction', '1.5'), 'rub_outer.friction'),
    (('rub_shafts.friction', '-0.1'), 'rub_shafts.friction'),
    ((DEPTH, 'nan'), 'must be finite, got nan'),
    (('pedestal_2.offset_x', 'inf'), 'must be finite, got inf'),
    ((DEPTH, 'five'), "must be a number in m, got 'five'"),
    (('sensors.seed', '1.5'), 'must be an integer'),
    (('bearing_9.crack', '1'), "unknown parameter 'bearing_9.crack'"),
    ((DEPTH, '7e-6', 'rub_inner.friction', '2'), 'rub_inner.friction'),
]


@pytest.mark.parametrize('pairs, reason', REFUSED_LOCALLY)
def test_values_the_model_refuses_need_no_rig(pairs, reason):
    p = subprocess.run([script('fault'), '--timeout', '2', 'set', *pairs],
                       env=ros_env(DOMAIN), capture_output=True, text=True, timeout=60,
                       cwd=REPO)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stdout + p.stderr
    assert len(lines) == 1 and lines[0].startswith('fault: error: ') and reason in lines[0], \
        p.stderr
    assert 'no rig' not in p.stderr


@pytest.mark.parametrize('pairs, reason', REFUSED)
def test_refusals_show_the_rigs_reason_and_change_nothing(rig, pairs, reason):
    proc, probe = rig
    names = list(pairs[::2])
    before = values(probe, *names)
    code, out, err = fault('set', *pairs)
    assert code == 1, out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('fault: error: the rig refused'), err
    assert reason in lines[0] and 'nothing changed' in lines[0]
    assert 'Traceback' not in err
    assert values(probe, *names) == before
    assert proc.proc.poll() is None


def test_local_refusals_before_anything_is_sent(rig):
    proc, probe = rig
    code, _, err = fault('set', 'no_such_parameter', '1')      # no model name: the rig says
    assert code == 1 and "the rig has no parameter 'no_such_parameter'" in err
    code, _, err = fault('set', 'publish_clock', 'maybe')
    assert code == 1 and 'boolean' in err
    assert values(probe, DEPTH)[DEPTH] == 0.0


def test_schedule_runs_on_the_rig_clock_and_a_bad_one_is_refused_whole(rig, tmp_path):
    proc, probe = rig
    good = tmp_path / 'spall.yaml'
    good.write_text('faults:\n'
                    f'  - {{at: 0.5, set: {{{WIDTH}: 0.1}}}}\n'
                    f'  - {{from: 0.5, to: 1.5, every: 0.5, '
                    f'ramp: {{{DEPTH}: [1.0e-6, 3.0e-6]}}}}\n')
    code, out, err = fault('--schedule', str(good), '--relative')
    assert code == 0, err
    rows = [ln for ln in out.splitlines() if ln.startswith('rig time')]
    assert len(rows) == 3
    for row in rows:            # applied when the rig clock had reached the step's time
        applied = float(row.split()[2])
        step = float(row.split('step at ')[1].split()[0])
        assert applied >= step
    assert values(probe, DEPTH, WIDTH) == pytest.approx({DEPTH: 3e-6, WIDTH: 0.1})
    # A later step the model refuses: refused before the first step, nothing applied.
    bad = tmp_path / 'bad.yaml'
    bad.write_text('faults:\n'
                   f'  - {{at: 0.2, set: {{{DEPTH}: 9.0e-6}}}}\n'
                   f'  - {{at: 0.4, set: {{{WIDTH}: 2.0}}}}\n')
    code, out, err = fault('--schedule', str(bad), '--relative')
    assert code == 1 and 'faults[1]' in err and 'ball spacing' in err
    assert values(probe, DEPTH, WIDTH) == pytest.approx({DEPTH: 3e-6, WIDTH: 0.1})
    code, _, err = fault('clear', '--all')
    assert code == 0, err
    assert values(probe, DEPTH)[DEPTH] == 0.0
    still_streaming(probe)


def test_usage_errors_need_no_rig(tmp_path):
    assert fault()[0] == 2
    code, _, err = fault('--schedule', str(tmp_path / 'missing.yaml'))
    assert code == 2 and 'cannot read' in err
    code, _, err = fault('clear')
    assert code == 2 and 'clear what?' in err
    code, _, err = fault('clear', 'bearing_9')
    assert code == 2 and 'neither a fault parameter' in err
    assert split_at(['a', '-5e-6', '--at', '30']) == (['a', '-5e-6'], 30.0)
    assert split_at(['--at=2.5', 'a', '1']) == (['a', '1'], 2.5)
    assert parse_pairs(['a', '1', 'b', '-2']) == {'a': '1', 'b': '-2'}
    for bad in ([], ['a'], ['a', '1', 'a', '2']):
        with pytest.raises(FaultToolError):
            parse_pairs(bad)
    assert expand_keys(['rub_inner']) == ['rub_inner.clearance', 'rub_inner.stiffness',
                                          'rub_inner.friction', 'rub_inner.damping',
                                          'rub_inner.radius']
