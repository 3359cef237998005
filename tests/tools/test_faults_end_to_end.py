"""End to end, as a user runs it: `dualrotor simulate --scenario S1 --faults <bearing-1 spall>`
records, the ground truth is in the bag (read back by rosbags, an independent reader), and
`dualrotor analyze` shows the envelope line at bearing 1's BPF_i next to the recorded ground
truth. BPF_i from the geometry: N_b r_o / (r_i + r_o) f_I = 8 * 0.6 * (100/60) = 8.0 Hz."""
import json
import os
import subprocess
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from support.bagtools import REPO, script
from dualrotor_ros.model.faults import parse_fault_text

pytestmark = pytest.mark.slow    # a rig start or tens of simulated seconds

SCHEDULE = os.path.join(REPO, 'config', 'faults', 'spall_bearing1_quick.yaml')
BPF_I_HZ = 8 * 0.030 / (0.020 + 0.030) * 100 / 60


def run(*args, timeout=900):
    p = subprocess.run([script('dualrotor'), *args], capture_output=True, text=True,
                       timeout=timeout, cwd=REPO)
    return p.returncode, p.stdout, p.stderr


def faults_messages(bag):
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = [c for c in reader.connections if c.topic.endswith('/faults')]
        return [parse_fault_text(reader.deserialize(raw, c.msgtype).data)
                for c, _, raw in reader.messages(connections=conns)]


def test_simulated_spall_is_found_by_analyze_beside_the_ground_truth(tmp_path):
    bag = tmp_path / 'spall'
    code, out, err = run('simulate', '--scenario', 'S1', '--duration', '6', '--faults',
                         SCHEDULE, '--out', str(bag), '--quiet')
    assert code == 0, err
    truth = faults_messages(bag)
    assert truth[0]['state']['bearing_1.inner_race_defect_depth'] == 0.0     # start-up
    last = truth[-1]
    assert last['state']['bearing_1.inner_race_defect_depth'] == 5e-6
    assert {c['parameter']: (c['time_s'], c['new']) for c in last['changes']} == {
        'bearing_1.inner_race_defect_depth': (0.0, 5e-6),
        'bearing_1.inner_race_defect_width': (0.0, 0.1)}

    out_dir = tmp_path / 'analysis'
    code, out, err = run('analyze', str(bag), '--what', 'envelope', '--out', str(out_dir))
    assert code == 0, out + err
    lines = out.splitlines()
    assert lines[1].startswith('  ground truth (S1): active: bearing_1 inner race defect '
                               '5e-06 m deep, 0.1 rad wide')
    at = lines.index(next(ln for ln in lines if ln.startswith('  envelope pedestal_1_y')))
    assert lines[at + 1].startswith(f'    bearing_1 BPFI {BPF_I_HZ:.4g} Hz: found '), out
    assert '(present) <- ground truth: bearing_1 inner race defect 5e-06 m' in lines[at + 1]
    summary = json.loads((out_dir / 'summary.json').read_text())
    env = summary['results']['envelope']['pedestal_1_y']
    m = next(m for m in env['markers'] if m['bearing'] == 1 and m['line'] == 'bpfi')
    assert m['freq_hz'] == pytest.approx(BPF_I_HZ, rel=1e-3)
    assert abs(m['found_hz'] - BPF_I_HZ) <= env['resolution_hz'] and m['present']
    assert summary['ground_truth']['state']['bearing_1.inner_race_defect_depth'] == 5e-6
    assert (out_dir / 'envelope_pedestal_1_y.png').stat().st_size > 10_000


def test_simulate_refuses_a_bad_schedule_in_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('faults:\n  - {at: 1.0, set: {bearing_1.inner_race_defect_width: 2.0}}\n')
    code, out, err = run('simulate', '--scenario', 'S1', '--duration', '1', '--faults',
                         str(bad), '--out', str(tmp_path / 'never'))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and 'ball spacing' in err and 'faults[0]' in err
    assert not (tmp_path / 'never').exists()
