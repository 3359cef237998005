"""vibration node benchmark (not a test): its CPU share of one core while something subscribes.

The rig (config defaults, real-time factor 1) and the vibration node run in their own processes
(own ROS domain, LOCALHOST discovery); this process subscribes to vibration/* (so the node
computes) and, after a warm-up, measures the node's CPU (psutil, user+system) over --runs windows
of --window s each. Prints each window, the median and the messages received. --tree DIR runs
the vibration node from another source tree (PYTHONPATH=DIR), e.g. an export of an older commit:

    git archive HEAD dualrotor_ros | tar -x -C /tmp/old
    .venv/bin/python benchmarks/bench_vibration.py [--runs 3] [--window 20] [--tree /tmp/old]

Current figures: docs/performance.md.
"""
import argparse
import os
import statistics
import subprocess
import sys
import threading
import time

import psutil

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))

from support.bagtools import REPO, ros_env  # noqa: E402
from support.rig import RigProcess  # noqa: E402

DOMAIN_ID = 118


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--window', type=float, default=20.0, help='s per measurement window')
    ap.add_argument('--warmup', type=float, default=8.0, help='s before the first window')
    ap.add_argument('--tree', help='run the vibration node from this source tree')
    a = ap.parse_args()
    os.environ.update(ros_env(DOMAIN_ID))
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from dualrotor_ros.contract import topics as T

    rig = RigProcess(DOMAIN_ID)
    env = ros_env(DOMAIN_ID)
    if a.tree:
        env['PYTHONPATH'] = a.tree
    node_proc = subprocess.Popen([sys.executable, '-m', 'dualrotor_ros.nodes.vibration'],
                                 env=env, cwd='/tmp', stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('bench_vibration_reader')
    received = {k: 0 for k in T.VIBRATION}

    def count(key):
        def on(_msg):
            received[key] += 1
        return on
    for key, topic in T.VIBRATION.items():
        node.create_subscription(JointState, topic, count(key), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(0.1)
                                               for _ in iter(stop.is_set, True)], daemon=True)
    spinner.start()
    shares = []
    try:
        proc = psutil.Process(node_proc.pid)
        time.sleep(a.warmup)
        for i in range(a.runs):
            c0, t0 = proc.cpu_times(), time.monotonic()
            n0 = received['inner']
            time.sleep(a.window)
            c1, t1 = proc.cpu_times(), time.monotonic()
            share = 100 * ((c1.user + c1.system) - (c0.user + c0.system)) / (t1 - t0)
            shares.append(share)
            print(f'window {i + 1}: vibration node {share:.1f} % of a core, '
                  f'{received["inner"] - n0} inner_1x messages', flush=True)
    finally:
        stop.set()
        spinner.join(2)
        node_proc.terminate()
        node_proc.wait(10)
        rig.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'median {statistics.median(shares):.1f} % of a core over {a.runs} x {a.window:g} s; '
          f'load {os.getloadavg()[0]:.1f}; {"tree " + a.tree if a.tree else REPO}')


if __name__ == '__main__':
    main()
