"""Soak (not a test): the main job with everything attached, for a long time, then the checks.

Starts, as `scripts/run.sh --foxglove` does, the recorder, the vibration node, foxglove_server,
the rig (config/rig.yaml, waiting for the recorder) and the monitor, each in its own process with
its own log, on its own ROS domain; then a Foxglove WebSocket client subscribed to the
displacement, a ramp profile (ramps and dwells, run again and again) and a fault schedule (run
again and again, the faults cleared between runs). After --minutes it stops everything by SIGINT
(the rig first, as run.sh does) and checks:

* the bag: every displacement block there, back to back (stamps advance by the block's samples);
* keyphasors at the rotor speed throughout: each turn's 2 pi / interval is the mean of the
  recorded speeds at its ends (joint_states), to 1e-3, on both rotors;
* no traceback in any log, every process exited 0;
* RSS of every process flat: the mean of the last tenth of the samples within 5 % of the first
  tenth's;
* the client's displacement blocks back to back.

Prints a one-screen report; exit 1 if a check fails.

    .venv/bin/python benchmarks/soak.py [--minutes 30] [--out DIR] [--domain 155]
"""
import argparse
import math
import os
import signal
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import psutil
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(REPO, 'tests'))

from support.bagtools import ros_env, script, stop_process  # noqa: E402
from support.foxglove import STORE, URL, Client  # noqa: E402
from dualrotor_ros.bag.info import validate_bag  # noqa: E402
from dualrotor_ros.bag.reader import open_bag  # noqa: E402

SAMPLE_PERIOD_NS = 100_000            # config/rig.yaml: 10 kHz
STAMP = struct.Struct('<iI')          # after the 4-byte CDR header: header.stamp sec, nanosec
RSS_PERIOD_S = 5.0
PROFILE = [                           # inside drive.max_acceleration (50 rad/s^2 = 477 r/min/s)
    {'rotor': 'inner', 'to_rpm': 9000, 'rate_rpm_per_s': 200},
    {'dwell_s': 5.0},
    {'rotor': 'outer', 'to_rpm': 11000, 'rate_rpm_per_s': 150},
    {'dwell_s': 5.0},
    {'rotor': 'inner', 'to_rpm': 10000, 'rate_rpm_per_s': 300},
    {'rotor': 'outer', 'to_rpm': 12000, 'rate_rpm_per_s': 300},
    {'dwell_s': 5.0},
]
FAULTS = 'config/faults/spall_bearing1.yaml'


class Process:
    def __init__(self, name, argv, out, domain):
        self.name = name
        self.log_path = os.path.join(out, f'{name}.log')
        self.log = open(self.log_path, 'w')
        self.proc = subprocess.Popen(argv, env=ros_env(domain), cwd=REPO, stdout=self.log,
                                     stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.ps = psutil.Process(self.proc.pid)
        self.rss = []

    def output(self):
        with open(self.log_path) as f:
            return f.read()

    def sample_rss(self):
        try:
            self.rss.append(self.ps.memory_info().rss)
        except psutil.Error:
            pass

    def stop(self, timeout=60.0):
        code = stop_process(self.proc, timeout)
        self.log.close()
        return code


class StampClient(Client):
    """A Foxglove client that keeps only the stamp and width of each displacement message (a
    30-minute stream would not fit in memory)."""

    def __init__(self, url):
        self.stamps = []
        self.width = None
        super().__init__(url)

    def _file(self, frame):
        if isinstance(frame, str) or not frame or frame[0] != 0x01:
            return super()._file(frame)
        sub_id = struct.unpack_from('<I', frame, 1)[0]
        if self.subscriptions.get(sub_id) != '/displacement':
            return None
        payload = bytes(frame[13:])
        if self.width is None:
            self.width = STORE.deserialize_cdr(payload, 'sensor_msgs/msg/PointCloud2').width
        sec, nanosec = STAMP.unpack_from(payload, 4)
        self.stamps.append(sec * 1_000_000_000 + nanosec)
        return None


def repeat(stop, argv, domain, out, name, after=None):
    """Run argv again and again until stop (then SIGINT); logs appended to out/name.log."""
    path = os.path.join(out, f'{name}.log')
    runs = 0
    bad = []
    while not stop.is_set():
        with open(path, 'a') as log:
            proc = subprocess.Popen(argv, env=ros_env(domain), cwd=REPO, stdout=log,
                                    stderr=subprocess.STDOUT, text=True)
            while proc.poll() is None:
                if stop.wait(0.2):
                    proc.send_signal(signal.SIGINT)
                    proc.wait(timeout=60)
            runs += 1
            if proc.returncode not in (0, 130):
                bad.append(proc.returncode)
        if after is not None and not stop.is_set():
            subprocess.run(after, env=ros_env(domain), cwd=REPO, capture_output=True,
                           timeout=120)
    return runs, bad


def contiguous(stamps, width):
    """Blocks missing or repeated between consecutive stamps."""
    stamps = np.asarray(stamps, dtype=np.int64)
    if len(stamps) < 2:
        return 0, 0
    step = np.diff(stamps)
    block = width * SAMPLE_PERIOD_NS
    return int(np.sum(step[step > block] // block - 1)), int(np.sum(step <= 0))


def read_bag(path):
    """From the bag: displacement stamps and width, keyphasor stamps, joint_states speeds."""
    bag = open_bag(path)
    errors, warnings, _ = validate_bag(bag)
    disp, kp, js_t, js_w = [], {'inner': [], 'outer': []}, [], []
    width = None
    for m in bag.messages(['/displacement', '/inner/keyphasor', '/outer/keyphasor',
                           '/joint_states']):
        if m.topic == '/displacement':
            if width is None:
                width = STORE.deserialize_cdr(m.data, 'sensor_msgs/msg/PointCloud2').width
            sec, nanosec = STAMP.unpack_from(m.data, 4)
            disp.append(sec * 1_000_000_000 + nanosec)
        elif m.topic == '/joint_states':
            msg = STORE.deserialize_cdr(m.data, 'sensor_msgs/msg/JointState')
            js_t.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            js_w.append(np.abs(msg.velocity))
        else:
            sec, nanosec = STAMP.unpack_from(m.data, 4)
            kp[m.topic.split('/')[1]].append(sec * 1_000_000_000 + nanosec)
    return bag, errors, warnings, disp, width, kp, np.array(js_t), np.array(js_w)


def keyphasor_errors(kp, js_t, js_w, rotor_index):
    """Worst relative difference between each turn's mean speed 2 pi / interval and the mean
    of the recorded speeds at its ends, and the number of turns checked."""
    t = np.sort(np.array(kp, dtype=np.int64))
    t = t[(t >= js_t[0]) & (t <= js_t[-1])]
    if len(t) < 2:
        return math.inf, 0
    mean_speed = 2 * math.pi / (np.diff(t) * 1e-9)
    w = np.interp(t, js_t, js_w[:, rotor_index])
    ends = 0.5 * (w[1:] + w[:-1])
    return float(np.max(np.abs(mean_speed / ends - 1))), len(mean_speed)


def rss_growth(samples):
    n = max(1, len(samples) // 10)
    if len(samples) < 2 * n or n == 0:
        return math.nan
    first, last = np.mean(samples[:n]), np.mean(samples[-n:])
    return last / first - 1


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--minutes', type=float, default=30.0)
    p.add_argument('--out', default=os.path.join(REPO, 'recordings', time.strftime(
        'soak_%Y_%m_%d-%H_%M_%S')))
    p.add_argument('--domain', type=int, default=155)
    a = p.parse_args()
    if not (math.isfinite(a.minutes) and 0 < a.minutes <= 24 * 60):
        p.error('--minutes must be in (0, 1440]')
    os.makedirs(a.out, exist_ok=True)
    bag_path = os.path.join(a.out, 'bag')
    profile = os.path.join(a.out, 'profile.yaml')
    with open(profile, 'w') as f:
        yaml.safe_dump(PROFILE, f)

    started = time.monotonic()
    procs = [Process('recorder', [script('recorder'), '--ros-args', '-p',
                                  f'output_dir:={bag_path}'], a.out, a.domain),
             Process('vibration', [script('vibration')], a.out, a.domain),
             Process('foxglove_server', [script('foxglove_server'), '--ros-args', '-p',
                                         'port:=0'], a.out, a.domain)]
    fox = procs[-1]
    deadline = time.monotonic() + 120
    while not URL.search(fox.output()):
        if fox.proc.poll() is not None or time.monotonic() > deadline:
            sys.exit(f'soak: foxglove_server did not start:\n{fox.output()}')
        time.sleep(0.1)
    url = URL.search(fox.output()).group(1)
    rig = Process('rig', [script('rig'), '--ros-args', '--params-file', 'config/rig.yaml',
                          '-p', 'wait_for_subscribers:=true'], a.out, a.domain)
    procs.insert(0, rig)
    procs.append(Process('monitor', [script('monitor'), '--plain', '--period', '5'], a.out,
                         a.domain))
    client = StampClient(url)
    client.wait_channels(['/displacement'], timeout=300)
    client.subscribe('/displacement')

    stop = threading.Event()
    results = {}

    def run(name, *args, **kwargs):
        results[name] = repeat(stop, *args, **kwargs)
    # The tools wait for the rig to come up.
    tools = [threading.Thread(target=run, args=(
                 'ramp', [script('ramp'), '--profile', profile, '--timeout', '600'], a.domain,
                 a.out, 'ramp')),
             threading.Thread(target=run, args=(
                 'fault', [script('fault'), '--schedule', FAULTS, '--relative', '--timeout',
                           '600'], a.domain, a.out, 'fault'),
                 kwargs={'after': [script('fault'), 'clear', '--all']})]
    for t in tools:
        t.start()
    end = started + a.minutes * 60
    next_rss = time.monotonic()
    while time.monotonic() < end:
        if any(pr.proc.poll() is not None for pr in procs):
            break
        if time.monotonic() >= next_rss:
            for pr in procs:
                pr.sample_rss()
            next_rss += RSS_PERIOD_S
        time.sleep(0.2)
    ran_s = time.monotonic() - started
    stop.set()
    for t in tools:
        t.join(timeout=120)
    client_stamps, client_width = list(client.stamps), client.width
    codes = {pr.name: pr.stop() for pr in procs}   # the rig first, as run.sh does
    try:
        client.close()
    except Exception:   # noqa: BLE001 - the server has gone
        pass

    failures = []
    lines = [f'soak: {ran_s / 60:.1f} min of {a.minutes:g}, out {a.out}']
    bag, errors, warnings, disp, width, kp, js_t, js_w = read_bag(bag_path)
    missing, repeated = contiguous(disp, width)
    lines.append(f'bag: {bag.message_count} messages, {len(disp)} displacement blocks '
                 f'({len(disp) * width * SAMPLE_PERIOD_NS * 1e-9:.1f} s of sim time), '
                 f'{missing} missing, {repeated} repeated; validation: {len(errors)} errors, '
                 f'{len(warnings)} warnings')
    if missing or repeated or errors or warnings or len(disp) < 2:
        failures.append('bag')
    for r, rotor in enumerate(('inner', 'outer')):
        worst, turns = keyphasor_errors(kp[rotor], js_t, js_w, r)
        lines.append(f'keyphasor {rotor}: {turns} turns, worst |2 pi/interval / speed - 1| '
                     f'= {worst:.2e}')
        if not worst < 1e-3:
            failures.append(f'keyphasor {rotor}')
    c_missing, c_repeated = contiguous(client_stamps, client_width or width)
    lines.append(f'foxglove client: {len(client_stamps)} blocks, {c_missing} missing, '
                 f'{c_repeated} repeated')
    if c_missing or c_repeated or len(client_stamps) < 2:
        failures.append('client')
    logs = [os.path.join(a.out, f) for f in sorted(os.listdir(a.out)) if f.endswith('.log')]
    tracebacks = {os.path.basename(f): open(f).read().count('Traceback') for f in logs}
    lines.append('tracebacks: ' + ', '.join(f'{k} {v}' for k, v in tracebacks.items()))
    if any(tracebacks.values()):
        failures.append('tracebacks')
    lines.append('exit codes: ' + ', '.join(f'{k} {v}' for k, v in codes.items()))
    if any(codes.values()):
        failures.append('exit codes')
    for name, (runs, bad) in results.items():
        lines.append(f'{name}: {runs} runs, bad exits {bad}')
        if bad:
            failures.append(name)
    with open(os.path.join(a.out, 'rss.csv'), 'w') as f:   # every sample, for a plot
        f.write('process,time_s,rss_bytes\n')
        for pr in procs:
            f.writelines(f'{pr.name},{k * RSS_PERIOD_S:g},{v}\n' for k, v in enumerate(pr.rss))
    for pr in procs:
        growth = rss_growth(pr.rss)
        mib = np.array(pr.rss) / 2**20
        lines.append(f'RSS {pr.name}: {mib[0]:.0f} -> {mib[-1]:.0f} MiB (max {mib.max():.0f}), '
                     f'last tenth / first tenth {growth * 100:+.1f} %' if len(mib) else
                     f'RSS {pr.name}: no samples')
        if not growth < 0.05:
            failures.append(f'RSS {pr.name}')
    lines.append('PASS' if not failures else 'FAIL: ' + ', '.join(failures))
    print('\n'.join(lines))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
