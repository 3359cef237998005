"""dualrotor campaign: spec refusals, seeded draws, bags with their ground truth, byte-for-byte
reproduction at 1 and 2 workers and on Dask, resume after a kill."""
import csv
import hashlib
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from dualrotor_ros.contract.units import RAD_S_PER_RPM as RPM
from dualrotor_ros.studies import campaign as C

REPO = Path(__file__).resolve().parents[2]
VARYING = ('wall_s', 'cpu_s')     # the only columns that may differ between two runs

TINY = {
    'seed': 11,
    'defaults': {'scenario': 'S2', 'duration_s': 0.2},
    'groups': [
        {'name': 'healthy', 'repeat': 2, 'set': {'instruments': 'typical'},
         'sample': {'inner_rpm': {'uniform': [7000, 9000]}}},
        {'name': 'race', 'grid': {'fault': ['race'],
                                  'location': ['bearing_1.inner_race', 'bearing_4.outer_race']},
         'sample': {'depth_m': {'loguniform': [2e-6, 6e-6]}, 'width_rad': {'uniform': [0.05, 0.2]},
                    'onset_s': {'choice': [0.0, 0.1]}}},
        {'name': 'mis', 'set': {'fault': 'misalignment', 'location': 'pedestal_2',
                                'offset_m': 4e-5, 'offset_angle_rad': 0.5, 'onset_s': 0.1,
                                'inner_rpm': 8000, 'ramp_to_inner_rpm': 9000,
                                'ramp_rate_rpm_per_s': 2000}},
    ]}


def _spec(tmp_path, data=TINY, name='spec.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _rows(out):
    with open(Path(out) / 'index.csv', newline='') as f:
        return list(csv.DictReader(f))


def _stable(rows):
    return [{k: v for k, v in r.items() if k not in VARYING} for r in rows]


def _files_sha256(bag):
    """The digest recomputed here from the files (name, NUL, bytes, in name order)."""
    h = hashlib.sha256()
    for p in sorted(Path(bag).iterdir()):
        h.update(p.name.encode() + b'\0' + p.read_bytes())
    return h.hexdigest()


def _with(path, value):
    """TINY with one entry replaced: path is a tuple of keys/indexes, value None deletes."""
    data = yaml.safe_load(yaml.safe_dump(TINY))
    node = data
    for k in path[:-1]:
        node = node[k]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize('path, value, words', [
    (('colour',), 'red', 'colour: unknown key'),
    (('groups', 0, 'set', 'speed'), 1.0, "groups[0] (healthy).set.speed: unknown factor"),
    (('groups', 0, 'repeat'), 0, 'repeat: must be a whole number >= 1'),
    (('groups', 0, 'sample', 'inner_rpm'), {'uniform': [9000, 7000]},
     'sample.inner_rpm.uniform: low 9000.0 must be below high 7000.0'),
    (('groups', 0, 'sample', 'inner_rpm'), {'uniform': [7000, float('nan')]},
     'sample.inner_rpm.uniform[1]: must be finite'),
    (('groups', 0, 'sample', 'inner_rpm'), {'normal': [7000, 10]},
     "sample.inner_rpm: unknown distribution 'normal'"),
    (('groups', 1, 'sample', 'width_rad'), {'uniform': [0.05, 0.9]},
     "width_rad: up to 0.9 rad is beyond bearing 1's ball spacing 2 pi / 8 = 0.7854 rad"),
    (('groups', 1, 'sample', 'depth_m'), {'loguniform': ['deep', 6e-6]},
     "sample.depth_m.loguniform[0]: must be a number, got 'deep'"),
    (('groups', 1, 'sample', 'onset_s'), {'choice': [0.0, 0.2]},
     'onset_s: onset up to 0.2 s is not inside a run of 0.2 s'),
    (('groups', 1, 'grid', 'location'), ['bearing_5.inner_race'],
     "'bearing_5.inner_race' is not a race location"),
    (('groups', 1, 'sample', 'depth_m'), None, 'fault race needs depth_m'),
    (('groups', 2, 'set', 'ramp_rate_rpm_per_s'), None, 'a ramp needs both'),
    (('groups', 2, 'set', 'ramp_to_inner_rpm'), 30000,
     'ramp_to_inner_rpm 30000 r/min takes a rotor above drive.max_speed'),
    (('groups', 0, 'set', 'depth_m'), 1e-6, 'applies to fault race'),
    (('defaults', 'scenario'), 'S9', "unknown scenario 'S9'"),
    (('defaults', 'duration_s'), -1.0, 'defaults.duration_s: must be > 0'),
    (('seed',), 1.5, 'seed: must be a whole number'),
])
def test_a_bad_spec_is_refused_in_one_line_naming_the_key_before_anything_runs(
        tmp_path, capsys, path, value, words):
    out = tmp_path / 'out'
    assert C.main([str(_spec(tmp_path, _with(path, value))), '--out', str(out), '--quiet']) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and err.startswith('dualrotor campaign: ')
    assert words in err
    assert not out.exists()


def test_draws_come_from_the_seed_and_the_run_index_only(tmp_path):
    runs = C.parse_spec(yaml.safe_load(yaml.safe_dump(TINY))).runs()
    again = C.parse_spec(yaml.safe_load(yaml.safe_dump(TINY))).runs()
    assert runs == again
    assert [r['run_id'] for r in runs] == [f'run_{i:05d}' for i in range(5)]
    assert [r['label'] for r in runs] == ['healthy', 'healthy', 'bearing_1.inner_race',
                                          'bearing_4.outer_race', 'pedestal_2']
    assert 7000 <= runs[0]['inner_rpm'] <= 9000 and runs[0]['inner_rpm'] != runs[1]['inner_rpm']
    assert all(2e-6 <= r['depth_m'] <= 6e-6 for r in runs[2:4])
    assert runs[0]['depth_m'] == ''                  # a factor of another fault kind: blank
    other_seed = C.parse_spec(yaml.safe_load(yaml.safe_dump(TINY | {'seed': 12}))).runs()
    assert other_seed[0]['inner_rpm'] != runs[0]['inner_rpm']
    # a draw does not depend on the other factors sampled with it
    fewer = _with(('groups', 1, 'sample', 'width_rad'), None)
    assert C.parse_spec(fewer).runs()[2]['depth_m'] == runs[2]['depth_m']


def test_bags_hold_the_runs_ground_truth_and_speeds(tmp_path):
    from dualrotor_ros.analysis.recording import load_recording
    out = tmp_path / 'out'
    assert C.main([str(_spec(tmp_path)), '--out', str(out), '--jobs', '1', '--quiet']) == 0
    rows = {r['run_id']: r for r in _rows(out)}
    assert len(rows) == 5 and all(r['status'] == 'ok' for r in rows.values())
    for rid, r in rows.items():
        assert _files_sha256(out / r['bag']) == r['sha256']
        rec = load_recording(out / r['bag'])
        assert abs(rec.duration - 0.2) < 1e-9
        truth = rec.faults[-1][1]
        if r['label'] == 'healthy':
            assert [a for a in truth['active'] if not a.startswith('sensors.')] == []
            assert truth['state']['sensors.seed'] == int(r['sensor_seed'])
            assert truth['state']['sensors.probe_noise'] > 0         # typical instruments
        elif r['fault'] == 'race':
            key = f"{r['location']}_defect_depth"
            assert truth['state'][key] == float(r['depth_m'])
            assert truth['state'][f"{r['location']}_defect_width"] == float(r['width_rad'])
            onset = float(r['onset_s'])
            changes = [c for c in truth['changes'] if c['parameter'] == key]
            if onset == 0:
                assert changes == [] and rec.faults[0][1]['state'][key] == float(r['depth_m'])
            else:       # takes effect at the first block (20 ms) starting at or after it
                assert [c['time_s'] for c in changes] == [pytest.approx(0.1)]
        else:
            offset, angle = float(r['offset_m']), float(r['offset_angle_rad'])
            assert truth['state']['pedestal_2.offset_x'] == pytest.approx(offset * math.cos(angle))
            assert truth['state']['pedestal_2.offset_y'] == pytest.approx(offset * math.sin(angle))
            assert [c['time_s'] for c in truth['changes']] == pytest.approx([0.1, 0.1])
            # ramp from 8000 r/min at 2000 r/min/s: 8000 + 2000 t, independent of the model
            t, w = rec.speeds['inner']
            expect = (8000 + 2000 * t) * RPM
            assert max(abs(w - expect)) < 1e-6 * expect.max()
            assert float(r['inner_speed_rad_s']) == pytest.approx(8000 * RPM)


def test_the_same_spec_gives_the_same_bags_at_one_and_two_workers(tmp_path):
    spec = _spec(tmp_path)
    assert C.main([str(spec), '--out', str(tmp_path / 'one'), '--jobs', '1', '--quiet']) == 0
    assert C.main([str(spec), '--out', str(tmp_path / 'two'), '--jobs', '2', '--quiet']) == 0
    one, two = _rows(tmp_path / 'one'), _rows(tmp_path / 'two')
    assert _stable(one) == _stable(two)
    for a in one:
        for f in sorted((tmp_path / 'one' / a['bag']).iterdir()):
            assert f.read_bytes() == (tmp_path / 'two' / a['bag'] / f.name).read_bytes()
        assert _files_sha256(tmp_path / 'two' / a['bag']) == a['sha256']
    assert len({r['sha256'] for r in one}) == len(one)


def test_a_dask_scheduler_gives_the_same_bags(tmp_path):
    distributed = pytest.importorskip('dask.distributed')
    spec = _spec(tmp_path)
    assert C.main([str(spec), '--out', str(tmp_path / 'pool'), '--jobs', '1', '--quiet']) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol='tcp', host='127.0.0.1',
                                  dashboard_address=None) as cluster:
        assert C.main([str(spec), '--out', str(tmp_path / 'dask'), '--scheduler',
                       cluster.scheduler_address, '--quiet']) == 0
    assert _stable(_rows(tmp_path / 'pool')) == _stable(_rows(tmp_path / 'dask'))


def test_a_rerun_does_only_what_is_missing(tmp_path, monkeypatch):
    spec = _spec(tmp_path)
    out = tmp_path / 'out'
    assert C.main([str(spec), '--out', str(out), '--jobs', '1', '--quiet']) == 0
    full = _stable(_rows(out))
    index = out / 'index.csv'
    lines = index.read_text().splitlines(keepends=True)
    # killed mid-campaign: run 4's row torn in half, run 3's bag written but its row not yet,
    # run 1's bag lost although its row is there
    index.write_text(''.join(lines[:4]) + lines[5][:40])
    (out / 'bags' / 'run_00001' / 'metadata.yaml').unlink()
    for p in (out / 'bags' / 'run_00001').iterdir():
        p.unlink()
    (out / 'bags' / 'run_00001').rmdir()
    done = []
    real = C.run_one
    monkeypatch.setattr(C, 'run_one', lambda task: done.append(task['run']['run_id'])
                        or real(task))
    assert C.main([str(spec), '--out', str(out), '--jobs', '1', '--quiet']) == 0
    assert sorted(done) == ['run_00001', 'run_00003', 'run_00004']
    assert _stable(_rows(out)) == full
    assert C.main([str(spec), '--out', str(out), '--jobs', '1', '--quiet']) == 0
    assert len(done) == 3
    other = _spec(tmp_path, TINY | {'seed': 99}, 'other.yaml')
    assert C.main([str(other), '--out', str(out), '--quiet']) == 2


def test_killed_with_sigkill_a_rerun_completes_the_same_index(tmp_path):
    spec = _spec(tmp_path, TINY | {'defaults': {'scenario': 'S2', 'duration_s': 0.2}})
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    cmd = [sys.executable, '-m', 'dualrotor_ros', 'campaign', str(spec), '--jobs', '1',
           '--quiet']
    ref = tmp_path / 'ref'
    subprocess.run(cmd + ['--out', str(ref)], check=True, env=env, timeout=600)
    out = tmp_path / 'out'
    proc = subprocess.Popen(cmd + ['--out', str(out)], env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / 'index.csv').exists() and len(_rows(out)) >= 2:
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = len(_rows(out))
    assert before < 5, 'the campaign finished before the kill: nothing to resume'
    subprocess.run(cmd + ['--out', str(out)], check=True, env=env, timeout=600)
    assert _stable(_rows(out)) == _stable(_rows(ref))
    assert sorted(p.name for p in (out / 'bags').iterdir()) == [f'run_{i:05d}' for i in range(5)]
    assert not (out / 'partial').exists() or not any((out / 'partial').iterdir())


def test_the_dispatcher_runs_campaign(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'dualrotor_ros', 'campaign',
                          str(_spec(tmp_path)), '--out', str(tmp_path / 'o'), '--dry-run'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert '5 runs, 1.0 s of sim time' in out.stdout


def test_the_example_spec_is_valid_and_its_committed_index_matches_it():
    example = C.load_spec(REPO / 'config' / 'campaigns' / 'example.yaml')
    runs = example.runs()
    assert len(runs) == 200
    assert {r['fault'] for r in runs} == set(C.FAULT_KINDS)
    assert {r['location'] for r in runs if r['fault'] == 'race'} == set(C.LOCATIONS['race'])
    path = REPO / 'docs' / 'campaigns' / 'example_index.csv'
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    assert [r['run_id'] for r in rows] == [r['run_id'] for r in runs]
    assert all(C.same_run(row, run) for row, run in zip(rows, runs))
    assert all(r['status'] == 'ok' and len(r['sha256']) == 64 for r in rows)


def test_the_committed_index_holds_the_bags_the_code_writes_now(tmp_path):
    # The committed index stands for its bags (sha256): one run of each fault kind and race
    # location, the faults present from the start where the spec has them, written again by
    # today's code give those bytes. A change to the kernel or the streams that moves a bag
    # fails here, and the example must then be run again and recommitted.
    example = C.load_spec(REPO / 'config' / 'campaigns' / 'example.yaml')
    with open(REPO / 'docs' / 'campaigns' / 'example_index.csv', newline='') as f:
        committed = {r['run_id']: r['sha256'] for r in csv.DictReader(f)}
    picked = {}
    for run in example.runs():
        picked.setdefault((run['fault'], run['location']), run)
    assert len(picked) >= 6
    for run in picked.values():
        row = C.run_one({'run': run, 'settings': example.settings, 'out': str(tmp_path)})
        assert row['status'] == 'ok' and row['sha256'] == committed[run['run_id']], run['run_id']
