"""Benchmark of the live rig (a `rig` process, measured from this one over real DDS).

    .venv/bin/python benchmarks/bench_rig.py [--repeats 3] [--window 10]

1. Default configuration at real time: CPU share of the rig process (psutil, user + system over
   the window, % of one core) and achieved real-time factor, with a displacement subscriber.
   Target: holds real time at <= 30 % of one core.
2. As fast as possible (real_time_factor 0), with the same subscriber, so serialisation and
   publishing are included. Target: >= 5x real time. Also shown: RTF per core (achieved RTF
   over the rig's CPU share), what a core of its own would give on a shared machine.
3. Latency at real time from a setpoint message to the first joint_states message of the block
   that shows the new drive command (its speed leaves the old value). Target: < 50 ms.
Figures are medians over the repeated windows (the machine is shared); min and max are shown.
"""
import argparse
import math
import os
import random
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Float64

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOMAIN = 89
W0 = 1000.0 * math.pi / 3.0    # rad/s, S2 inner speed (10000 r/min)


class Listener:
    """Receives displacement and joint_states (reliable) in a spin thread of its own."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = Node('rig_bench', context=self.context)
        self.blocks = []    # (receive time, stamp s)
        self.joints = []    # (receive time, inner speed rad/s)
        self.node.create_subscription(PointCloud2, 'displacement', lambda m: self.blocks.append(
            (time.monotonic(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
            QoSProfile(depth=100))
        self.node.create_subscription(JointState, 'joint_states', lambda m: self.joints.append(
            (time.monotonic(), m.velocity[0])), QoSProfile(depth=100))
        self.setpoint = self.node.create_publisher(Float64, 'inner/speed_setpoint', 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self.spin, daemon=True)
        self.thread.start()

    def spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def start_rig(*params):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    args = [os.path.join(REPO, '.venv', 'bin', 'rig'), '--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            cwd=REPO)


def wait_for_blocks(listener, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not listener.blocks or listener.setpoint.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            raise SystemExit('bench_rig: the rig did not start')
        time.sleep(0.05)


def measure_windows(rig, listener, repeats, window):
    """[(cpu % of one core, achieved RTF)] per window."""
    proc = psutil.Process(rig.pid)
    out = []
    for _ in range(repeats):
        n0, c0, t0 = len(listener.blocks), proc.cpu_times(), time.monotonic()
        time.sleep(window)
        c1, t1 = proc.cpu_times(), time.monotonic()
        blocks = listener.blocks[n0:]
        cpu = (c1.user + c1.system - c0.user - c0.system) / (t1 - t0) * 100.0
        rtf = (blocks[-1][1] - blocks[0][1]) / (blocks[-1][0] - blocks[0][0])
        out.append((cpu, rtf))
    return out


def measure_latency(listener, count):
    """Wall seconds from each setpoint to the first joint state showing the new command."""
    latencies = []
    for i in range(count):
        time.sleep(0.3 + 0.2 * random.random())   # a random phase against the block timer
        old = listener.joints[-1][1]
        target = W0 + (10.0 if i % 2 == 0 else 0.0)
        n = len(listener.joints)
        sent = time.monotonic()
        listener.setpoint.publish(Float64(data=target))
        deadline = sent + 2.0
        while time.monotonic() < deadline:
            changed = [t for t, w in listener.joints[n:] if w != old]
            if changed:
                latencies.append(changed[0] - sent)
                break
            time.sleep(0.001)
        time.sleep(0.5)   # let the drive settle at the new setpoint (10 rad/s at 50 rad/s^2)
    return latencies


def summary(name, values, unit, fmt='.1f'):
    v = np.array(values)
    return (f'{name:<34} median {np.median(v):{fmt}} {unit}   (min {v.min():{fmt}}, '
            f'max {v.max():{fmt}}, n = {len(v)})')


def run(params, listener, repeats, window, latency_count=0):
    rig = start_rig(*params)
    try:
        wait_for_blocks(listener)
        time.sleep(2.0)    # past the start-up transient
        windows = measure_windows(rig, listener, repeats, window)
        latencies = measure_latency(listener, latency_count) if latency_count else []
    finally:
        rig.send_signal(2)
        rig.wait(timeout=30)
        listener.blocks.clear()
        listener.joints.clear()
    return windows, latencies


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--repeats', type=int, default=3, help='measurement windows per mode')
    p.add_argument('--window', type=float, default=10.0, help='seconds per window')
    p.add_argument('--latency-count', type=int, default=15)
    a = p.parse_args()
    listener = Listener()
    try:
        print(f'machine: {psutil.cpu_count()} cores, load average '
              f'{", ".join(f"{x:.2f}" for x in os.getloadavg())}')
        rt, latency = run([], listener, a.repeats, a.window, a.latency_count)
        fast, _ = run(['real_time_factor:=0.0'], listener, a.repeats, a.window)
    finally:
        listener.close()
    cpu_rt = [c for c, _ in rt]
    print(summary('real time: rig CPU (% of a core)', cpu_rt, '%'))
    print(summary('real time: achieved RTF', [r for _, r in rt], 'x', '.4f'))
    print(summary('as fast as possible: achieved RTF', [r for _, r in fast], 'x', '.2f'))
    print(summary('as fast as possible: rig CPU', [c for c, _ in fast], '%'))
    # Other jobs on a shared machine take CPU from the rig: sim seconds per CPU second of the
    # rig is what one whole core would give.
    print(summary('as fast as possible: RTF per core', [r / (c / 100) for c, r in fast], 'x',
                  '.2f'))
    print(summary('setpoint -> first block latency', [x * 1e3 for x in latency], 'ms'))
    checks = [('CPU at real time <= 30 %', np.median(cpu_rt) <= 30.0),
              ('real time held (RTF within 5 %)', abs(np.median([r for _, r in rt]) - 1) < 0.05),
              ('as fast as possible >= 5x', np.median([r for _, r in fast]) >= 5.0),
              ('latency < 50 ms', bool(latency) and np.median(latency) < 0.05)]
    for text, ok in checks:
        print(f"{'PASS' if ok else 'MISS'}  {text}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
