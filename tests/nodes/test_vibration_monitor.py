"""The vibration node and the monitor on the live rig (real processes, real DDS).

vibration/* against what this test computes itself from the blocks and keyphasors it receives
reliably (window cut here; 1X by a plain least-squares fit written below, not the project's
analysis code) and against geometry (the y probe sits 90 deg
after the x probe in the direction of rotation, so its 1X lag is 90 deg more in forward whirl);
orbit/* are the probe samples themselves. The monitor prints exactly the vibration node's
numbers, hosts a vibration node itself when none runs, and stops on SIGINT without a traceback
or a never-awaited coroutine."""
import math
import re
import signal
import subprocess
import time

import numpy as np
import pytest
from geometry_msgs.msg import PolygonStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from support.bagtools import REPO, ros_env, script
from support.rig import Probe, RigProcess, block_samples, stamp_ns
from dualrotor_ros.contract import topics as T

DOMAIN = 112
PERIOD_NS = 100_000    # 10 kHz
ROW = re.compile(r'^(\w+)\s+([\d.]+) µm pp\s+([\d.]+) µm pp ∠\s*([\d.]+)°\s+([\d.]+) µm pp ∠\s*'
                 r'([\d.]+)°$')
HEADER = re.compile(r'^rig t =\s+([\d.]+) s\s+inner\s+([\d.]+) r/min\s+outer\s+([\d.]+) r/min')


@pytest.fixture(scope='module')
def rig():
    rig = RigProcess(DOMAIN, params_file='config/rig.yaml')
    probe = Probe(DOMAIN)
    try:
        probe.wait_started(rig)
        probe.keep_only(T.DISPLACEMENT, T.KEYPHASOR['inner'], T.KEYPHASOR['outer'],
                        T.JOINT_STATES)
        yield rig, probe
    finally:
        probe.close()
        rig.stop()


@pytest.fixture(scope='module')
def vibration(rig):
    _, probe = rig
    node = RigProcess(DOMAIN, command='vibration')
    topics = {T.VIBRATION[k]: JointState for k in T.VIBRATION}
    topics[f'{T.ORBIT_NAMESPACE}/inner_disk'] = PolygonStamped
    with probe.lock:
        for topic, msg_type in topics.items():
            probe.subscriptions[topic] = probe.node.create_subscription(
                msg_type, topic, lambda m, t=topic: probe.received.add(t, m), QoSProfile(depth=100))
    try:
        probe.wait_for(lambda: probe.received.count(T.VIBRATION['inner']) >= 3, 60,
                       'vibration messages')
        yield node
    finally:
        code, log = node.stop()
        assert code == 0 and 'Traceback' not in log, log


def run_monitor(*args, timeout=90):
    return subprocess.run([script('monitor'), '--plain', *args], env=ros_env(DOMAIN), cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def dashboards(stdout):
    """[(header match, {probe: [direct, amp_i, lag_i, amp_o, lag_o]})] of every dashboard."""
    out = []
    for text in stdout.strip().split('\n\n'):
        lines = text.strip().splitlines()
        header = HEADER.match(lines[0]) if lines else None
        if header:
            out.append((header, {m.group(1): [float(g) for g in m.groups()[1:]]
                                 for m in map(ROW.match, lines[2:]) if m}))
    return out


def test_monitor_hosts_the_computation_when_no_vibration_node_runs(rig):
    done = run_monitor('--count', '1', '--window', '0.5')
    assert done.returncode == 0, done.stderr
    assert 'computing here' in done.stderr
    (header, rows), *_ = dashboards(done.stdout)
    assert len(rows) == 10 and all(0 < r[1] < r[0] for r in rows.values())


def window_here(probe, end_ns, span_ns):
    """(t s, x (n, p)) of the blocks received here, samples in (end - span, end]."""
    blocks = probe.received.get(T.DISPLACEMENT)
    t = np.concatenate([(stamp_ns(m) + np.arange(m.width) * PERIOD_NS) for _, m in blocks])
    x = np.concatenate([block_samples(m) for _, m in blocks])
    keep = (t > end_ns - span_ns) & (t <= end_ns)
    return t[keep] * 1e-9, x[keep]


def one_x(t, x, kp, other_hz):
    """(pk-pk amplitude, phase lag deg) of each column's 1X against the keyphasor.

    At constant speed the shaft angle is 2 pi (t - t0) / T with t0, T the least-squares line
    through the keyphasor instants (the angle is 0 at a pulse). One least-squares fit over the
    window: DC and orders 1-4 of both rotors' speeds. The 1X term a cos + b sin peaks at
    atan2(b, a) after the pulse: that angle is the lag."""
    kp = kp[(kp >= t[0]) & (kp <= t[-1])]
    k = np.arange(len(kp))
    period, t0 = np.polyfit(k, kp, 1)
    columns = [np.ones_like(t)]
    for f in other_hz:
        for m in range(1, 5):
            columns += [np.cos(2 * np.pi * m * f * t), np.sin(2 * np.pi * m * f * t)]
    theta = 2 * np.pi * (t - t0) / period
    for m in range(1, 5):
        columns += [np.cos(m * theta), np.sin(m * theta)]
    coef, *_ = np.linalg.lstsq(np.column_stack(columns), x, rcond=None)
    a, b = coef[-8], coef[-7]          # cos(theta), sin(theta)
    return 2 * np.hypot(a, b), np.degrees(np.arctan2(b, a)) % 360


def test_vibration_numbers_match_an_independent_computation(rig, vibration):
    _, probe = rig
    probe.clear()

    def covered():   # a vibration window that lies wholly in what arrived here since clear()
        blocks = probe.received.get(T.DISPLACEMENT)
        return blocks and any(stamp_ns(m) - 1_000_000_000 >= stamp_ns(blocks[0][1])
                              for _, m in probe.received.get(T.VIBRATION['outer']))
    probe.wait_for(covered, 30, 'a window received here too')
    direct = probe.received.get(T.VIBRATION['direct'])[-1][1]
    stamp = stamp_ns(direct)
    vectors = {}
    for rotor in T.ROTORS:
        vectors[rotor] = next(m for _, m in probe.received.get(T.VIBRATION[rotor])
                              if stamp_ns(m) == stamp)
    t, x = window_here(probe, stamp, 1_000_000_000)
    assert len(t) >= 9000   # (nearly) the full 1 s window arrived here
    names = list(direct.name)
    assert names[:2] == ['inner_disk_x', 'inner_disk_y'] and len(names) == x.shape[1]
    np.testing.assert_allclose(direct.position, np.ptp(x, axis=0), rtol=0.05)
    kps = {rotor: np.array([stamp_ns(m) for _, m in probe.received.get(T.KEYPHASOR[rotor])])
           * 1e-9 for rotor in T.ROTORS}
    speeds = {rotor: 1.0 / np.median(np.diff(kp)) for rotor, kp in kps.items()}
    assert speeds['inner'] * 60 == pytest.approx(10000.0, rel=1e-3)   # S2 at steady speed
    for rotor in T.ROTORS:
        amp_m, lag_deg = one_x(t, x, kps[rotor], [f for r, f in speeds.items() if r != rotor])
        for i in range(len(names)):
            assert vectors[rotor].position[i] == pytest.approx(amp_m[i], rel=0.05), names[i]
            diff = (math.degrees(vectors[rotor].velocity[i]) - lag_deg[i] + 180) % 360 - 180
            assert abs(diff) < 5.0, (rotor, names[i])
    # Geometry: forward whirl at the inner disk, 1X of the inner rotor: y lags x by 90 deg.
    lag_x, lag_y = vectors['inner'].velocity[0], vectors['inner'].velocity[1]
    assert math.degrees((lag_y - lag_x) % (2 * math.pi)) == pytest.approx(90.0, abs=10.0)


def test_orbit_messages_are_the_probe_samples(rig, vibration):
    _, probe = rig
    probe.clear()
    topic = f'{T.ORBIT_NAMESPACE}/inner_disk'

    def orbit_after_first_block():
        blocks = probe.received.get(T.DISPLACEMENT)
        if not blocks:
            return None
        first = stamp_ns(blocks[0][1])
        return next((m for _, m in probe.received.get(topic) if stamp_ns(m) >= first), None)

    # An orbit that starts after this probe's first block since the clear; then wait until its
    # last sample has arrived here too (on a loaded machine this probe can lag the vibration
    # node by more than an orbit period: seen in a fresh-clone run).
    probe.wait_for(lambda: orbit_after_first_block() is not None, 30, 'an orbit message')
    orbit = orbit_after_first_block()
    start = stamp_ns(orbit)
    n = len(orbit.polygon.points)
    assert n == 500   # orbit_span_s 0.05 at 10 kHz
    end = start + (n - 1) * PERIOD_NS

    def holds_the_end():
        last = probe.received.get(T.DISPLACEMENT)[-1][1]
        return stamp_ns(last) + (last.width - 1) * PERIOD_NS >= end
    probe.wait_for(holds_the_end, 10, "the orbit's samples")
    t, x = window_here(probe, end, n * PERIOD_NS)
    assert len(t) == n and round(t[0] * 1e9) == start
    got = np.array([[p.x, p.y] for p in orbit.polygon.points], dtype=np.float32)
    np.testing.assert_array_equal(got, x[:, :2].astype(np.float32))


def test_monitor_prints_the_vibration_numbers(rig, vibration):
    _, probe = rig
    done = run_monitor('--count', '2')
    assert done.returncode == 0, done.stderr
    assert 'computing here' not in done.stderr and 'Traceback' not in done.stderr
    header, rows = dashboards(done.stdout)[-1]
    assert [float(header.group(2)), float(header.group(3))] == [10000.0, 12000.0]
    published = {round(stamp_ns(m) * 1e-9, 3): m for _, m in
                 probe.received.get(T.VIBRATION['direct'])}
    direct = published[float(header.group(1))]
    inner = next(m for _, m in probe.received.get(T.VIBRATION['inner'])
                 if stamp_ns(m) == stamp_ns(direct))
    for i, name in enumerate(direct.name):
        assert rows[name][0] == pytest.approx(direct.position[i] * 1e6, abs=0.006)
        assert rows[name][1] == pytest.approx(inner.position[i] * 1e6, abs=0.006)
        assert rows[name][2] == pytest.approx(math.degrees(inner.velocity[i]), abs=0.06)


def test_monitor_stops_cleanly_on_sigint(rig, vibration):
    proc = subprocess.Popen([script('monitor'), '--plain'], env=ros_env(DOMAIN), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    deadline = time.monotonic() + 60
    while not any(line.startswith('rig t =') for line in lines):   # running, showing numbers
        assert time.monotonic() < deadline and proc.poll() is None, lines
        lines.append(proc.stdout.readline())
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert 'never awaited' not in err and 'Traceback' not in err, err
