"""The main-job command, scripted: `bash scripts/run.sh --duration S` starts the rig and the
recorder, shows the monitor, stops all cleanly and leaves a finished, contiguous recording."""
import os
import re
import subprocess

from support.bagtools import REPO, ros_env
from dualrotor_ros.contract import topics as T
from dualrotor_ros.bag.reader import open_bag

DOMAIN = 75


def test_run_script_records_and_stops_cleanly(tmp_path):
    env = ros_env(DOMAIN, RECORDINGS_DIR=tmp_path)
    done = subprocess.run(['bash', 'scripts/run.sh', '--duration', '12'], env=env, cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r'inner_disk_x\s+[\d.]+ µm pp', done.stdout), done.stdout
    out = re.search(r'^recording: (\S+)', done.stdout, re.M).group(1)
    bag_dir = os.path.join(REPO, out) if not os.path.isabs(out) else out
    for log in ('rig', 'recorder'):
        with open(f'{bag_dir}.{log}.log') as f:
            text = f.read()
        assert 'Traceback' not in text and 'ERROR' not in text, text
    assert os.path.isfile(os.path.join(bag_dir, 'metadata.yaml')), 'the bag was not finished'

    bag = open_bag(bag_dir)
    assert {'/' + t for t in T.RECORDED_BY_DEFAULT if 'setpoint' not in t} <= set(bag.topics())
    blocks = [msg for _, _, msg in bag.decoded(['/displacement'])]
    stamps = [T.stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec) for m in blocks]
    assert len(blocks) > 100
    assert all(b == a + 200 * 100_000 for a, b in zip(stamps, stamps[1:])), 'gap in the bag'
