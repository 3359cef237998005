"""Start-up benchmark: how long a `rig` takes from its start to its first `displacement` block.

    .venv/bin/python benchmarks/bench_start.py [--runs 5] [--cold-runs 3] [--timeout 120]
        [--fresh-clone] [--json OUT]

Each run starts the rig console script of a venv as its own process on its own ROS domain
(loopback discovery only) and waits, in this process, for the first block on `displacement`
(the time a user waits: imports, parameters, static equilibrium, kernel, DDS matching). The
rig's peak resident memory (VmHWM) is read from /proc when the block arrives. This process
loads rclpy and subscribes before the rig starts, so its own start-up is not counted.

* cold: the package's byte-code caches removed first (what a first start after an install
  finds: nothing of the package compiled yet; the model kernel was built by the install);
* warm: the same again with everything left in place.
* --fresh-clone: before the runs, clone this repository's HEAD into a temporary folder, time
  `bash scripts/setup.sh` there (its own venv, the pinned lock file, the kernel build) and
  start that clone's rig, so the first cold run is a machine's very first start.

Figures: per kind the median, min and max of the time to the first block and of the peak RSS.
The host's speed swings by up to 2x (a shared 2-core VM): quote medians.
"""
import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, 'tests'))
from support.domains import DOMAINS  # noqa: E402

DOMAIN = DOMAINS['bench_start'][0]
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402


class FirstBlock:
    """A subscriber that notes the wall time of each displacement block's arrival."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = Node('bench_start', context=self.context)
        self.arrived = threading.Event()
        self.at = None
        self.node.create_subscription(PointCloud2, 'displacement', self.on_block,
                                      qos_profile_sensor_data)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()

    def on_block(self, _msg):
        if self.at is None:
            self.at = time.monotonic()
            self.arrived.set()

    def reset(self):
        self.at = None
        self.arrived.clear()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def peak_rss(pid):
    """VmHWM of a process, bytes (0 if it is gone)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def clear_bytecode(package_dir):
    for root, dirs, _ in os.walk(package_dir):
        if '__pycache__' in dirs:
            shutil.rmtree(os.path.join(root, '__pycache__'), ignore_errors=True)


def one_start(probe, rig, timeout):
    probe.reset()
    t0 = time.monotonic()
    proc = subprocess.Popen([rig], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    ok = probe.arrived.wait(timeout)
    rss = peak_rss(proc.pid)
    proc.send_signal(signal.SIGINT)
    try:
        log = proc.communicate(timeout=30)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        log = proc.communicate()[0]
    if not ok:
        raise SystemExit(f'bench_start: no displacement block within {timeout:g} s; the rig '
                         f'said:\n{log[-2000:]}')
    return probe.at - t0, rss


def fresh_clone(workdir):
    """Clone HEAD into workdir/clone and run its setup; returns (rig path, setup seconds)."""
    clone = os.path.join(workdir, 'clone')
    subprocess.run(('git', 'clone', '--quiet', '--no-hardlinks', REPO, clone), check=True)
    env = dict(os.environ)
    env.pop('DUALROTOR_VENV', None)
    t = time.monotonic()
    subprocess.run(('bash', os.path.join(clone, 'scripts', 'setup.sh')), check=True, env=env)
    return os.path.join(clone, '.venv', 'bin', 'rig'), time.monotonic() - t, clone


def summary(values, scale=1.0):
    return {'median': statistics.median(values) * scale, 'min': min(values) * scale,
            'max': max(values) * scale, 'n': len(values)}


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--runs', type=int, default=5, help='warm starts (default 5)')
    p.add_argument('--cold-runs', type=int, default=3, help='cold starts (default 3)')
    p.add_argument('--timeout', type=float, default=120.0, help='s to wait for a first block')
    p.add_argument('--fresh-clone', action='store_true',
                   help='clone HEAD, time its setup.sh and start that clone')
    p.add_argument('--json', metavar='OUT', help='also write the figures as JSON')
    a = p.parse_args()
    if a.runs < 1 or a.cold_runs < 0 or not 1 <= a.timeout <= 3600:
        p.error('--runs >= 1, --cold-runs >= 0 and --timeout in 1..3600 s')
    work = tempfile.mkdtemp(prefix='bench_start_')
    result = {}
    probe = FirstBlock()
    try:
        venv = os.environ.get('DUALROTOR_VENV', os.path.join(REPO, '.venv'))
        rig, package = os.path.join(venv, 'bin', 'rig'), os.path.join(REPO, 'dualrotor_ros')
        if a.fresh_clone:
            rig, setup_s, clone = fresh_clone(work)
            package = os.path.join(clone, 'dualrotor_ros')
            result['setup_s'] = setup_s
            print(f'fresh clone: scripts/setup.sh took {setup_s:.1f} s', flush=True)
        for kind, runs in (('cold', a.cold_runs), ('warm', a.runs)):
            times, peaks = [], []
            for i in range(runs):
                if kind == 'cold':
                    clear_bytecode(package)
                t, rss = one_start(probe, rig, a.timeout)
                times.append(t)
                peaks.append(rss)
                print(f'{kind} start {i + 1}: first block after {t:.2f} s, peak RSS '
                      f'{rss / 2**20:.0f} MB', flush=True)
            if runs:
                result[kind] = {'first_block_s': summary(times),
                                'peak_rss_MB': summary(peaks, 1 / 2**20)}
        for kind in ('cold', 'warm'):
            if kind in result:
                t, m = result[kind]['first_block_s'], result[kind]['peak_rss_MB']
                print(f'{kind}: first block {t["median"]:.2f} s median ({t["min"]:.2f}-'
                      f'{t["max"]:.2f}, {t["n"]} runs); peak RSS {m["median"]:.0f} MB '
                      f'({m["min"]:.0f}-{m["max"]:.0f})')
        if a.json:
            with open(a.json, 'w') as f:
                json.dump(result, f, indent=2)
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        probe.close()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
