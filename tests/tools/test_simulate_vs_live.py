"""`dualrotor simulate` writes what the recorder records from the live rig: same topics, types
and schemas, and for every message both cover the same decoded content (displacement samples
bit for bit, field layout, frame ids, preview, joint states, keyphasor stamps, rig_info); log
times aside. The live rig starts at sim time 0 from the same static equilibrium as the offline
run, so the blocks match from the first one the recorder caught. Also: bad input to
`dualrotor simulate` is a one-line error and a non-zero exit, no traceback."""
import subprocess
import sys

import pytest
import yaml

from support.bagtools import REPO
from support.recorder import TOPIC, read_mcap, record_live
from dualrotor_ros.contract import topics as T

DOMAIN = 91
SCENARIO = 'paper_fit'           # chaotic: any difference in the model grows, none may appear
OVERRIDE = ('bearing_3.clearance', '3.0e-6')
LIVE_S = 3.0
MIN_COMMON_BLOCKS = 100


def simulate(*args):
    return subprocess.Popen([sys.executable, '-m', 'dualrotor_ros', 'simulate', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)


def by_stamp(messages):
    return {m['stamp']: m for m in messages}


def window(messages, start_ns, end_ns):
    return [m for m in messages if start_ns <= m['stamp'] < end_ns]


def test_offline_simulation_equals_live_recording(tmp_path):
    # wait_for_subscribers: the rig holds at t = 0 until the recorder's subscription matched.
    record_live(tmp_path / 'live', DOMAIN, LIVE_S, f'scenario:={SCENARIO}', ':='.join(OVERRIDE),
                'wait_for_subscribers:=true')
    live, live_schemas, _ = read_mcap(next((tmp_path / 'live').glob('*.mcap')))
    live_raw = {topic: {c['stamp']: raw for _, raw, c in items}
                for topic, items in live.items() if topic == TOPIC[T.DISPLACEMENT]}
    live = {topic: [c for _, _, c in items] for topic, items in live.items()}
    # DDS discovery sometimes takes ~3 s here, so the recording may start late in sim time:
    # the offline run covers up to the last live block.
    offline = simulate('--scenario', SCENARIO, '--set', '='.join(OVERRIDE), '--duration',
                       str(live[TOPIC[T.DISPLACEMENT]][-1]['stamp'] * 1e-9 + 0.1),
                       '--out', str(tmp_path / 'offline'), '--quiet')
    _, err = offline.communicate(timeout=120)
    assert offline.returncode == 0, err
    sim, sim_schemas, _ = read_mcap(next((tmp_path / 'offline').glob('*.mcap')))
    sim_raw = {topic: {c['stamp']: raw for _, raw, c in items}
               for topic, items in sim.items() if topic == TOPIC[T.DISPLACEMENT]}
    sim = {topic: [c for _, _, c in items] for topic, items in sim.items()}

    # The same topics with the same schemas (the live bag also has both nodes' diagnostics).
    assert set(sim) == set(live) - {TOPIC[T.DIAGNOSTICS]}
    assert {t: live_schemas[t] for t in sim} == sim_schemas
    assert sim[TOPIC[T.RIG_INFO]] == live[TOPIC[T.RIG_INFO]]
    info = yaml.safe_load(live[TOPIC[T.RIG_INFO]][0]['data'])
    assert info['scenario'] == SCENARIO
    assert info['parameters'][OVERRIDE[0]] == float(OVERRIDE[1])
    period_ns = round(1e9 / info['sample_rate'])

    # Displacement and acceleration: every live block within the offline run has an identical
    # offline twin; the recording starts with the rig's first block (wait_for_subscribers).
    assert live[TOPIC[T.DISPLACEMENT]][0]['stamp'] == 0
    for topic in (TOPIC[T.DISPLACEMENT], TOPIC[T.ACCELERATION]):
        sim_blocks = by_stamp(sim[topic])
        live_blocks = live[topic]
        common = [b for b in live_blocks if b['stamp'] <= max(sim_blocks)]
        assert len(common) == len(live_blocks) >= MIN_COMMON_BLOCKS, topic
        for block in common:
            assert block == sim_blocks.get(block['stamp']), f'{topic} at {block["stamp"]} ns'
    common = [b for b in live[TOPIC[T.DISPLACEMENT]] if b['stamp'] <= max(sim_blocks)]
    # Both are the rig's CDR template, byte for byte (streams.py).
    raw = TOPIC[T.DISPLACEMENT]
    assert all(live_raw[raw][b['stamp']] == sim_raw[raw][b['stamp']] for b in common)

    # Decimated streams and keyphasors: equal over the sim time both runs cover.
    start = common[0]['stamp']
    end = common[-1]['stamp'] + common[-1]['width'] * period_ns
    for topic in (TOPIC[T.DISPLACEMENT_PREVIEW], TOPIC[T.JOINT_STATES],
                  TOPIC[T.KEYPHASOR['inner']], TOPIC[T.KEYPHASOR['outer']]):
        live_part = window(live[topic], start, end)
        # Each subscription matched on its own (up to ~0.5 s apart when discovery is slow);
        # all end at the recorder's final drain.
        first, last = live_part[0]['stamp'], live_part[-1]['stamp']
        assert first - start < 1e9 and end - last < 0.1e9, topic
        assert live_part == window(sim[topic], first, last + 1), f'{topic} differs'


@pytest.mark.parametrize('args, message', [
    (['--scenario', 'S9'], "unknown scenario 'S9'"),
    (['--set', 'bearing_9.clearance=1e-6'], "unknown parameter 'bearing_9.clearance'"),
    (['--set', 'bearing_3.clearance=wide'], "'wide' is not a number"),
    (['--set', 'bearing_3.clearance=-1e-6'], 'outside the allowed range'),
    (['--set', 'bearing_3.clearance'], 'expects key=value'),
    (['--duration', '-1'], '--duration must be a positive number'),
    (['--duration', '1e300'], 'at most 1e+06'),
    (['--set', 'pedestal_1.stiffness=1', '--set', 'pedestal_1.cubic_stiffness=0'],
     'static equilibrium lies beyond the divergence limit'),
    ('existing', 'output directory exists and is not empty'),
])
def test_simulate_bad_input_is_one_clear_line(tmp_path, args, message):
    out = tmp_path / 'bag'
    if args == 'existing':
        out.mkdir()
        (out / 'keep.txt').write_text('mine')
        args = []
    result = simulate('--duration', '0.1', '--out', str(out), '--quiet', *args)   # last wins
    _, err = result.communicate(timeout=60)
    assert result.returncode != 0
    assert err.startswith('dualrotor simulate: ') and message in err, err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    if out.exists():
        assert [p.name for p in out.iterdir()] == ['keep.txt']
        assert (out / 'keep.txt').read_text() == 'mine'


def test_a_coarse_step_is_one_warning_line_and_the_run_goes_on(tmp_path):
    # dt = 2e-5 s: fewer than 20 steps per period of the stiffest contact (the model's check)
    out = tmp_path / 'bag'
    result = simulate('--duration', '0.02', '--out', str(out), '--quiet',
                      '--set', 'simulation.dt=2e-5')
    _, err = result.communicate(timeout=300)
    assert result.returncode == 0, err
    assert err.startswith('dualrotor simulate: warning: simulation.dt = 2e-05 s is too coarse'), err
    assert err.count('\n') == 1 and 'StepSizeWarning' not in err, err
    assert (out / 'metadata.yaml').exists()


def test_simulate_applies_a_fault_schedule_between_blocks(tmp_path):
    schedule = tmp_path / 'faults.yaml'
    schedule.write_text(yaml.safe_dump({'faults': [
        {'at': 0.1, 'set': {'rotor_inner.eccentricity': 80e-6}},
        {'at': 0.205, 'set': {'bearing_1.inner_race_defect_depth': 5e-6}}]}))
    run = simulate('--duration', '0.3', '--out', str(tmp_path / 'bag'), '--quiet',
                   '--faults', str(schedule))
    _, err = run.communicate(timeout=300)
    assert run.returncode == 0, err
    got, _, _ = read_mcap(next((tmp_path / 'bag').glob('*.mcap')))
    faults = [(log, yaml.safe_load(c['data'])) for log, _, c in got[TOPIC[T.FAULTS]]]
    infos = [yaml.safe_load(c['data']) for _, _, c in got[TOPIC[T.RIG_INFO]]]
    # Start-up, then one message per step, each in effect from the first block starting at or
    # after its time (blocks start every 20 ms: 0.1 s exactly, 0.205 s -> 0.22 s).
    assert len(faults) == len(infos) == 3
    assert faults[0][1]['changes'] == []
    assert faults[0][1]['state']['rotor_inner.eccentricity'] == \
        infos[0]['parameters']['rotor_inner.eccentricity']
    assert [(c['time_s'], c['parameter'], c['new']) for c in faults[2][1]['changes']] == [
        (0.1, 'rotor_inner.eccentricity', 80e-6),
        (0.22, 'bearing_1.inner_race_defect_depth', 5e-6)]
    assert faults[2][1]['state']['bearing_1.inner_race_defect_depth'] == 5e-6
    assert infos[2]['parameters']['bearing_1.inner_race_defect_depth'] == 5e-6
    # Logged when they took effect, as a live rig would publish them.
    assert faults[2][0] - faults[0][0] == 220_000_000
    assert faults[1][0] - faults[0][0] == 100_000_000


@pytest.mark.parametrize('text, message', [
    ('faults: [\n', 'faults.yaml'),
    (yaml.safe_dump({'faults': [{'at': 1.0, 'set': {'bearing_1.inner_race_defect_depth': -1e-6}}]}),
     'bearing_1.inner_race_defect_depth'),
])
def test_simulate_refuses_a_bad_fault_schedule(tmp_path, text, message):
    schedule = tmp_path / 'faults.yaml'
    schedule.write_text(text)
    run = simulate('--duration', '0.1', '--out', str(tmp_path / 'bag'), '--quiet',
                   '--faults', str(schedule))
    _, err = run.communicate(timeout=300)
    assert run.returncode == 2 and err.startswith('dualrotor simulate: ') and message in err, err
    assert err.count('\n') == 1 and 'Traceback' not in err
    assert not (tmp_path / 'bag').exists()
