"""Benchmark of the live rig (a `rig` process, measured from this one over real DDS).

    .venv/bin/python benchmarks/bench_rig.py [--repeats 3] [--window 10] [--pairs 10]
        [--modes rt,recorder,fast] [--json OUT] [--rig-script OTHER_REVISION/rig.py]

1. Default configuration at real time with one reliable subscriber (displacement and
   joint_states, this process): CPU share of the rig process (psutil, user + system over the
   window, % of one core), i.e. the rig's CPU seconds per sim second, and the achieved
   real-time factor. Target: <= 15 % of one core.
2. The same with the recorder subscribed too (a `recorder` process writing a bag to a temporary
   directory). Target: <= 20 % of one core (the rig's share; the recorder's own is shown).
3. As fast as possible (real_time_factor 0) with a reliable displacement subscriber: blocks per
   second delivered, against the blocks per second the model alone (`Simulator.advance`,
   nothing else, in this process) reaches in a window just before, while the rig is paused
   (~/pause): `--pairs` such pairs, the ratio per pair, its median. Targets: >= 0.9 of the
   kernel and >= 10x real time. The rig's own `model_time_share` diagnostic (the wall-clock
   share its stepping thread spends in the model, taken in the same windows) is printed too:
   it does not move with the host's speed.
4. Latency at real time from a setpoint message to the first joint_states message of the block
   that shows the new drive command (its speed leaves the old value). Target: < 50 ms.
The CPU split: per thread of the rig, by OS thread name (stepping, publishing, executor, Fast
DDS's dds.*, other), and at real time the kernel's share as the delivered block rate times the
CPU per block of the model alone called at the same pace (cold caches between blocks make a
block dearer than in a hot loop). Figures are medians over the repeated windows;
min and max are shown, and the machine's load (all cores, % of one core) over each window.

Why pairs: the host's speed swings by up to 2x within a minute, more than the effect measured,
so a kernel figure from another minute would make the flat-out ratio a lottery.

Current figures and how to reproduce them: docs/performance.md.
"""

import argparse
import functools
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import psutil
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOMAIN = 89
W0 = 1000.0 * math.pi / 3.0    # rad/s, S2 inner speed (10000 r/min)
BLOCK_SAMPLES = 200            # the default: 10 kHz / 50 blocks per second
BLOCK_RATE = 50.0


class Listener:
    """Receives displacement and joint_states (reliable) in a spin thread of its own."""

    def __init__(self, joints=True):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN)
        self.node = Node('rig_bench', context=self.context)
        self.blocks = []    # (receive time, stamp s)
        self.joints = []    # (receive time, inner speed rad/s)
        self.node.create_subscription(PointCloud2, 'displacement', lambda m: self.blocks.append(
            (time.monotonic(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
            QoSProfile(depth=100))
        self.model_share = []   # (receive time, the rig's model_time_share diagnostic)
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self.on_diagnostics,
                                      QoSProfile(depth=10))
        if joints:
            self.node.create_subscription(JointState, 'joint_states',
                                          lambda m: self.joints.append(
                                              (time.monotonic(), m.velocity[0])),
                                          QoSProfile(depth=100))
        self.setpoint = self.node.create_publisher(Float64, 'inner/speed_setpoint', 10)
        self.pause_client = self.node.create_client(SetBool, 'rig/pause')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self.spin, daemon=True)
        self.thread.start()

    def spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def on_diagnostics(self, msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'model_time_share' in values:
                self.model_share.append((time.monotonic(), float(values['model_time_share'])))

    def pause(self, paused, timeout=10.0):
        """The rig's ~/pause service, answered (the executor thread spins the client)."""
        deadline = time.monotonic() + timeout
        while not self.pause_client.service_is_ready():
            if time.monotonic() > deadline:
                raise SystemExit('bench_rig: the rig offers no ~/pause service')
            time.sleep(0.05)
        future = self.pause_client.call_async(SetBool.Request(data=paused))
        while not future.done():
            if time.monotonic() > deadline:
                raise SystemExit('bench_rig: no answer from the rig\'s ~/pause')
            time.sleep(0.005)

    def close(self):
        self.running = False
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def ros_env():
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')


# Flat out, short windows alternate with the kernel alone (the rig paused): the host's speed
# swung by up to 2x within a minute here (other virtual machines), which paired windows cancel.
KERNEL_PAIR_S = 2.0
VENV_BIN = os.path.join(os.environ.get('DUALROTOR_VENV') or os.path.join(REPO, '.venv'), 'bin')
INSTALLED_RIG = (os.path.join(VENV_BIN, 'rig'),)


def start_rig(command, *params):
    """`command`: the installed rig, or (python, another revision's rig.py) for an A/B run."""
    args = list(command) + ['--ros-args']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, env=ros_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=REPO)


def start_recorder(directory):
    args = [os.path.join(VENV_BIN, 'recorder'), '--ros-args', '-p',
            f'output_dir:={os.path.join(directory, "bag")}']
    return subprocess.Popen(args, env=ros_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=REPO)


def wait_for_blocks(listener, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not listener.blocks or listener.setpoint.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            raise SystemExit('bench_rig: the rig did not start')
        time.sleep(0.05)


def cpu_s(proc):
    c = proc.cpu_times()
    return c.user + c.system


def machine_cpu_s():
    c = psutil.cpu_times()
    return c.user + c.system + c.nice + getattr(c, 'irq', 0) + getattr(c, 'softirq', 0)


# The rig's threads by their OS names (nodes/lifecycle.py name_native_thread); Fast DDS names
# its own 'dds.*'; the rest is the main thread and rclpy's.
THREAD_GROUPS = (('stepping', 'rig-stepping'), ('publishing', 'rig-publishing'),
                 ('executor', 'rig-executor'), ('dds', 'dds.'))


def thread_cpu_s(proc):
    """CPU seconds of the process's threads, summed per THREAD_GROUPS entry (+ 'other')."""
    out = dict.fromkeys([g for g, _ in THREAD_GROUPS] + ['other'], 0.0)
    for t in proc.threads():
        try:
            with open(f'/proc/{proc.pid}/task/{t.id}/comm') as f:
                name = f.read().strip()
        except OSError:   # the thread ended
            continue
        group = next((g for g, prefix in THREAD_GROUPS if name.startswith(prefix)), 'other')
        out[group] += t.user_time + t.system_time
    return out


def measure_windows(rig, listener, repeats, window, others=(), before_each=None):
    """Per window: rig CPU (% of a core) in all and per thread group, achieved RTF, delivered
    blocks/s, machine CPU (% of one core, all processes), other watched processes' CPU; and
    what `before_each()` returned, if given (it runs before each window)."""
    proc = psutil.Process(rig.pid)
    watched = [psutil.Process(p.pid) for p in others]
    out = []
    for _ in range(repeats):
        paired = before_each() if before_each else None
        n0, c0, m0, t0 = len(listener.blocks), cpu_s(proc), machine_cpu_s(), time.monotonic()
        o0, g0 = [cpu_s(p) for p in watched], thread_cpu_s(proc)
        time.sleep(window)
        c1, m1, t1 = cpu_s(proc), machine_cpu_s(), time.monotonic()
        o1, g1 = [cpu_s(p) for p in watched], thread_cpu_s(proc)
        blocks = listener.blocks[n0:]
        span = blocks[-1][0] - blocks[0][0]
        # The rig's own 1 Hz figures whose window lies inside this one (None: an older rig).
        shares = [v for t, v in listener.model_share if t0 + 1.05 < t <= t1]
        out.append({'cpu': (c1 - c0) / (t1 - t0) * 100.0,
                    'threads': {g: (g1[g] - g0[g]) / (t1 - t0) * 100.0 for g in g0},
                    'rtf': (blocks[-1][1] - blocks[0][1]) / span,
                    'blocks_per_s': (len(blocks) - 1) / span,
                    'machine': (m1 - m0) / (t1 - t0) * 100.0,
                    'others': [(b - a) / (t1 - t0) * 100.0 for a, b in zip(o0, o1)],
                    'paired': paired,
                    'model_time_share': float(np.median(shares)) if shares else None})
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


@functools.lru_cache(maxsize=None)
def kernel_sim():
    """The model alone, S2 defaults, kernel compiled or loaded from the cache (once)."""
    from dualrotor_ros.model import Simulator, load_parameters
    sim = Simulator(load_parameters('S2'))
    sim.advance(BLOCK_SAMPLES)
    return sim


def measure_kernel(repeats, window):
    """The model alone, BLOCK_SAMPLES per advance: [(blocks/s wall, CPU s per block)] per
    window."""
    sim = kernel_sim()
    out = []
    for _ in range(repeats):
        n, t0, c0 = 0, time.perf_counter(), time.thread_time()
        while time.perf_counter() - t0 < window:
            sim.advance(BLOCK_SAMPLES)
            n += 1
        out.append((n / (time.perf_counter() - t0), (time.thread_time() - c0) / n))
    return out


def print_threads(mode, windows):
    for group in windows[0]['threads']:
        print(summary(f'{mode}: thread {group} (% of a core)',
                      [w['threads'][group] for w in windows], '%'))


def summary(name, values, unit, fmt='.1f'):
    v = np.array(values)
    return (f'{name:<44} median {np.median(v):{fmt}} {unit}   (min {v.min():{fmt}}, '
            f'max {v.max():{fmt}}, n = {len(v)})')


def measure_kernel_paced(blocks=150):
    """CPU seconds per block of the model alone called at the rig's real-time pace (one block
    per 1 / BLOCK_RATE s, sleeping between): caches go cold between blocks, so a hot loop would
    understate the kernel's share at real time."""
    sim = kernel_sim()
    cpu = []
    next_due = time.monotonic()
    for _ in range(blocks):
        next_due += 1.0 / BLOCK_RATE
        time.sleep(max(0.0, next_due - time.monotonic()))
        c0 = time.thread_time()
        sim.advance(BLOCK_SAMPLES)
        cpu.append(time.thread_time() - c0)
    return float(np.median(cpu))


def kernel_while_paused(listener, window):
    """The kernel alone in this process while the rig is paused, then the rig resumed: a
    kernel figure taken next to each rig window, so a change in the host's speed (other
    jobs, other virtual machines) moves both sides of the ratio alike."""
    listener.pause(True)
    time.sleep(0.2)
    figure = measure_kernel(1, window)[0]
    listener.pause(False)
    time.sleep(0.5)   # the rig back at full speed
    return figure


def run(rig_command, params, repeats, window, latency_count=0, recorder=False, joints=True,
        paired_kernel=False):
    """One rig and a listener of its own (displacement, and joint_states if `joints`); with
    `paired_kernel`, the kernel alone is measured before each window, the rig paused."""
    listener = Listener(joints)
    rig = start_rig(rig_command, *params)
    workdir = tempfile.mkdtemp(prefix='bench_rig_')
    rec = None
    try:
        wait_for_blocks(listener)
        if recorder:
            rec = start_recorder(workdir)
            time.sleep(4.0)   # discovery and its subscriptions
        time.sleep(2.0)    # past the start-up transient
        windows = measure_windows(
            rig, listener, repeats, window, [rec] if rec else [],
            (lambda: kernel_while_paused(listener, KERNEL_PAIR_S)) if paired_kernel else None)
        latencies = measure_latency(listener, latency_count) if latency_count else []
    finally:
        for p in (rec, rig):
            if p is not None:
                p.send_signal(2)
                p.wait(timeout=30)
        shutil.rmtree(workdir, ignore_errors=True)
        listener.close()
    return windows, latencies


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--repeats', type=int, default=3, help='measurement windows per mode')
    p.add_argument('--window', type=float, default=10.0, help='seconds per window')
    p.add_argument('--latency-count', type=int, default=15)
    p.add_argument('--json', help='also write the raw figures to this file')
    p.add_argument('--rig-script', help='run this rig module (a copy of dualrotor_ros/nodes/'
                   'rig.py from another revision) instead of the installed rig, to compare')
    p.add_argument('--pairs', type=int, default=10,
                   help='flat out: rig windows, each after a kernel-alone window')
    p.add_argument('--pair-window', type=float, default=3.0,
                   help='flat out: seconds per rig window')
    p.add_argument('--fast-joint-states', action='store_true',
                   help='flat out, subscribe to joint_states too (default: displacement only)')
    p.add_argument('--modes', default='rt,recorder,fast',
                   help='comma-separated subset of rt, recorder, fast (default: all three)')
    a = p.parse_args()
    for name in ('repeats', 'pairs', 'latency_count'):
        if getattr(a, name) < 1:
            p.error(f'--{name.replace("_", "-")} must be at least 1, got {getattr(a, name)}')
    for name in ('window', 'pair_window'):
        if not 1.0 <= getattr(a, name) <= 3600.0:   # also refuses NaN
            p.error(f'--{name.replace("_", "-")} must be 1 to 3600 s, got {getattr(a, name)}')
    if a.rig_script and not os.path.isfile(a.rig_script):
        p.error(f'--rig-script: no such file: {a.rig_script}')
    modes = set(a.modes.split(','))
    if not modes or not modes <= {'rt', 'recorder', 'fast'}:
        p.error(f'--modes: a comma-separated subset of rt, recorder, fast, got {a.modes!r}')
    rig = ((sys.executable, os.path.abspath(a.rig_script)) if a.rig_script else
           INSTALLED_RIG)
    rt = rec = fast = latency = []
    load = os.getloadavg()
    print(f'machine: {psutil.cpu_count()} cores, load average '
          f'{", ".join(f"{x:.2f}" for x in load)}', flush=True)
    if 'rt' in modes:
        rt, latency = run(rig, [], a.repeats, a.window, a.latency_count)
    kernel = measure_kernel(a.repeats, min(a.window, 5.0))
    kernel_paced = measure_kernel_paced() if 'rt' in modes else None
    if 'recorder' in modes:
        rec, _ = run(rig, [], a.repeats, a.window, recorder=True)
    if 'fast' in modes:
        # A displacement subscriber only: joint_states (4 per block) would make this process
        # take a core's share from the rig on a 2-core machine and measure the listener.
        fast, _ = run(rig, ['real_time_factor:=0.0'], a.pairs, a.pair_window,
                      joints=a.fast_joint_states, paired_kernel=True)
    kernel += measure_kernel(a.repeats, min(a.window, 5.0))
    kernel_bps = np.median([k[0] for k in kernel])
    kernel_cpu_per_block = np.median([k[1] for k in kernel])
    checks = []
    if rt:
        cpu_rt = [w['cpu'] for w in rt]
        print(summary('real time: rig CPU (% of a core)', cpu_rt, '%'))
        print(summary('real time: achieved RTF', [w['rtf'] for w in rt], 'x', '.4f'))
        print(summary('real time: machine CPU (% of one core)', [w['machine'] for w in rt], '%'))
        kernel_share = [w['blocks_per_s'] * kernel_paced * 100 for w in rt]
        print(f'{"kernel alone at the real-time pace: CPU per block":<44} {kernel_paced * 1e3:.3f} '
              f'ms (in a hot loop {kernel_cpu_per_block * 1e3:.3f} ms)')
        print(summary('real time: of which kernel (% of a core)', kernel_share, '%'))
        print(summary('real time: of which the rest (% of a core)',
                      [c - k for c, k in zip(cpu_rt, kernel_share)], '%'))
        print_threads('real time', rt)
        print(summary('setpoint -> first block latency',
                      [x * 1e3 for x in latency] or [math.nan], 'ms'))
        checks += [('CPU at real time <= 15 %', np.median(cpu_rt) <= 15.0),
                   ('real time held (RTF within 5 %)',
                    abs(np.median([w['rtf'] for w in rt]) - 1) < 0.05),
                   ('latency < 50 ms', bool(latency) and np.median(latency) < 0.05)]
    if rec:
        cpu_rec = [w['cpu'] for w in rec]
        print(summary('with recorder: rig CPU (% of a core)', cpu_rec, '%'))
        print(summary('with recorder: recorder CPU (% of a core)',
                      [w['others'][0] for w in rec], '%'))
        print(summary('with recorder: machine CPU (% of one core)',
                      [w['machine'] for w in rec], '%'))
        checks.append(('CPU at real time with the recorder <= 20 %', np.median(cpu_rec) <= 20.0))
    print(summary('kernel alone: blocks/s', [k[0] for k in kernel], '/s', '.0f'))
    print(summary('kernel alone: CPU per block', [k[1] * 1e3 for k in kernel], 'ms', '.3f'))
    if fast:
        fast_bps = [w['blocks_per_s'] for w in fast]
        print(summary('as fast as possible: blocks/s', fast_bps, '/s', '.0f'))
        paired = [w['blocks_per_s'] / w['paired'][0] for w in fast]
        print(summary('as fast as possible: kernel alone, rig paused', [w['paired'][0] for w in
                                                                        fast], '/s', '.0f'))
        print(summary('as fast as possible: ratio to the kernel next to it', paired, '', '.3f'))
        print(summary('as fast as possible: ratio to kernel alone (all kernel runs)',
                      [b / kernel_bps for b in fast_bps], '', '.3f'))
        # On a shared machine other jobs take CPU from both: blocks per CPU second of the rig
        # against the kernel's (1 / CPU per block) is the load-independent form of the ratio
        # of work (the rig's publishing thread counts, though it runs beside the kernel).
        print(summary('as fast as possible: blocks per rig CPU-s / kernel',
                      [w['blocks_per_s'] / (w['cpu'] / 100) * kernel_cpu_per_block
                       for w in fast], '', '.3f'))
        shares = [w['model_time_share'] for w in fast if w['model_time_share'] is not None]
        if shares:
            print(summary('as fast as possible: rig\'s model_time_share', shares, '', '.3f'))
        print(summary('as fast as possible: achieved RTF', [w['rtf'] for w in fast], 'x', '.2f'))
        print(summary('as fast as possible: rig CPU', [w['cpu'] for w in fast], '%'))
        print(summary('as fast as possible: kernel (% of a core)',
                      [w['blocks_per_s'] * kernel_cpu_per_block * 100 for w in fast], '%'))
        print_threads('as fast as possible', fast)
        print(summary('as fast as possible: machine CPU (% of one core)',
                      [w['machine'] for w in fast], '%'))
        checks += [('as fast as possible >= 0.9 of the kernel alone (paired windows)',
                    np.median(paired) >= 0.9),
                   ('as fast as possible >= 10x', np.median([w['rtf'] for w in fast]) >= 10.0)]
    for text, ok in checks:
        print(f"{'PASS' if ok else 'MISS'}  {text}")
    if a.json:
        with open(a.json, 'w') as f:
            json.dump({'load_average': load, 'real_time': rt, 'recorder': rec, 'fast': fast,
                       'kernel': kernel, 'kernel_paced_cpu_per_block': kernel_paced,
                       'latency_s': latency}, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
