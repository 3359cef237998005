"""The issue's "done when", on the live rig (ROS_DOMAIN_ID 132): start the rig (S1) and the
recorder, make a spall on bearing 1 with `fault set`, record, and `dualrotor analyze` shows the
envelope line at bearing 1's BPF_i (8 * 0.6 * 100/60 = 8.0 Hz from the geometry) next to the
recorded ground truth, whose change time (read back by rosbags) lies inside the recording."""
import json
import subprocess
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from support.bagtools import REPO, ros_env, script
from dualrotor_ros.contract import topics as T
from dualrotor_ros.model.faults import parse_fault_text
from support.recorder import live_recording

pytestmark = pytest.mark.slow    # a rig start or tens of simulated seconds

DOMAIN = 132
BPF_I_HZ = 8 * 0.030 / (0.020 + 0.030) * 100 / 60
AFTER_S = 16.0         # sim seconds recorded after the spall appeared (0.06 Hz bins)


def read_truth_and_start(bag):
    """(last faults message, first displacement stamp s) through rosbags."""
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        faults, first = [], None
        for c, _, raw in reader.messages():
            msg = reader.deserialize(raw, c.msgtype)
            if c.topic == '/' + T.FAULTS:
                faults.append(parse_fault_text(msg.data))
            elif c.topic == '/' + T.DISPLACEMENT:
                s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                first = s if first is None else min(first, s)
    return faults, first


def test_fault_set_on_the_live_rig_is_recorded_and_found_by_analyze(tmp_path):
    bag = tmp_path / 'live'
    with live_recording(bag, DOMAIN, 'scenario:=S1', topics=(T.DISPLACEMENT, T.FAULTS)) as live:
        clock, recorder, rig = live.clock, live.recorder, live.rig
        clock.wait(lambda: clock.latest_s >= 1.0, 30.0, '1 s of sim time', rig)
        # --timeout 150: a generous margin for a starved host (the rig answers at its next block)
        p = subprocess.run([script('fault'), '--timeout', '150', 'set',
                            'bearing_1.inner_race_defect_depth', '5e-6',
                            'bearing_1.inner_race_defect_width', '0.1'],
                           env=ros_env(DOMAIN), capture_output=True, text=True, timeout=200,
                           cwd=REPO)
        assert p.returncode == 0, p.stderr
        set_at = clock.latest_s
        clock.wait(lambda: clock.latest_s >= set_at + AFTER_S + 0.5, 3 * AFTER_S + 150.0,
                   f'{AFTER_S:g} s of sim time with the spall', recorder, rig)

    faults, first_s = read_truth_and_start(bag)
    last = faults[-1]
    change = {c['parameter']: c for c in last['changes']}
    t_change = change['bearing_1.inner_race_defect_depth']['time_s']
    assert change['bearing_1.inner_race_defect_depth']['new'] == 5e-6
    assert change['bearing_1.inner_race_defect_width']['time_s'] == t_change   # one set
    assert first_s < t_change                      # the recording saw the healthy machine too
    start = t_change - first_s + 0.5               # analyse the spall, transient left out
    out_dir = tmp_path / 'analysis'
    p = subprocess.run([script('dualrotor'), 'analyze', str(bag), '--what', 'envelope',
                        '--start', f'{start:.3f}', '--out', str(out_dir)],
                       capture_output=True, text=True, timeout=600, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    assert lines[1].startswith('  ground truth (S1): active: bearing_1 inner race defect '
                               '5e-06 m deep, 0.1 rad wide'), p.stdout
    assert f't = {t_change - first_s:.4g} s (recording): bearing_1.inner_race_defect_depth ' \
           '0 -> 5e-06' in p.stdout
    at = lines.index(next(ln for ln in lines if ln.startswith('  envelope pedestal_1_y')))
    assert lines[at + 1].startswith(f'    bearing_1 BPFI {BPF_I_HZ:.4g} Hz: found '), p.stdout
    assert '(present) <- ground truth: bearing_1 inner race defect 5e-06 m' in lines[at + 1]
    env = json.loads((out_dir / 'summary.json').read_text())['results']['envelope']
    m = next(m for m in env['pedestal_1_y']['markers'] if m['bearing'] == 1
             and m['line'] == 'bpfi')
    assert abs(m['found_hz'] - BPF_I_HZ) <= env['pedestal_1_y']['resolution_hz']
