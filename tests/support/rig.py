"""Helpers for the rig tests (no tests here): the rig as a subprocess running the `rig` console
script, and an in-process probe node on the same ROS_DOMAIN_ID that records what arrives, calls
the rig's services and sets its parameters."""
import subprocess
import tempfile
import threading
import time

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import Float64, Float64MultiArray, String

from support.bagtools import REPO, ros_env, script, stop_process
from dualrotor_ros.contract import topics as T

STARTUP_TIMEOUT_S = 120.0   # a wide margin over the measured start (s, docs/performance.md)


class RigProcess:
    """`rig --ros-args ...` in its own process; its log goes to a file (no pipe to fill)."""

    def __init__(self, domain_id, *params, params_file=None, command='rig', args=()):
        self.log = tempfile.NamedTemporaryFile('w+', suffix=f'.{command}.log')
        ros_args = ['--ros-args'] + (['--params-file', params_file] if params_file else [])
        for p in params:
            ros_args += ['-p', p]
        self.proc = subprocess.Popen([script(command), *args, *ros_args],
                                     env=ros_env(domain_id), stdout=self.log,
                                     stderr=subprocess.STDOUT, text=True, cwd=REPO)

    def output(self):
        with open(self.log.name) as f:
            return f.read()

    def stop(self, timeout=30.0):
        """SIGINT, wait for a clean exit; returns (exit code, log)."""
        return stop_process(self.proc, timeout), self.output()


class ClockWatch:
    """The rig's /clock seen from this process: how far sim time has got (latest_ns), and a
    wait that spins until a predicate holds, failing early if a watched process exits."""

    def __init__(self, domain_id, name='test_clock_watch'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.latest_ns = None
        self.node.create_subscription(Clock, T.CLOCK, self._on_clock, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_clock(self, msg):
        self.latest_ns = T.stamp_to_ns(msg.clock.sec, msg.clock.nanosec)

    @property
    def latest_s(self):
        return None if self.latest_ns is None else self.latest_ns * 1e-9

    def wait(self, predicate, timeout, what, *processes):
        deadline = time.monotonic() + timeout
        while not predicate():
            for p in processes:
                if p.proc.poll() is not None:
                    raise AssertionError(f'{what}: a node exited early:\n{p.output()}')
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class Received:
    """(receive time monotonic s, message) per topic, appended by the probe's spin thread."""

    def __init__(self):
        self.items = {}

    def add(self, topic, msg):
        self.items.setdefault(topic, []).append((time.monotonic(), msg))

    def get(self, topic):
        return list(self.items.get(topic, []))

    def count(self, topic):
        return len(self.items.get(topic, []))


class Probe:
    """A node in this test process subscribed (reliable) to the rig's topics."""

    TOPICS = {T.DISPLACEMENT: PointCloud2, T.DISPLACEMENT_PREVIEW: JointState,
              T.KEYPHASOR['inner']: TimeReference, T.KEYPHASOR['outer']: TimeReference,
              T.JOINT_STATES: JointState, T.DIAGNOSTICS: DiagnosticArray, T.CLOCK: Clock}

    def __init__(self, domain_id, node_name='rig'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('rig_test_probe', context=self.context)
        self.rig = '/' + node_name
        self.received = Received()
        self.subscriptions = {
            topic: self.node.create_subscription(
                msg_type, topic, lambda m, t=topic: self.received.add(t, m),
                QoSProfile(depth=1000))
            for topic, msg_type in self.TOPICS.items()}
        self.node.create_subscription(String, T.RIG_INFO, lambda m: self.received.add(
            T.RIG_INFO, m), QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.setpoint = {r: self.node.create_publisher(Float64, T.SPEED_SETPOINT[r], 10)
                         for r in T.ROTORS}
        self.ramp = {r: self.node.create_publisher(Float64MultiArray, T.SPEED_RAMP[r], 10)
                     for r in T.ROTORS}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # rclpy entities must not be destroyed while the executor waits on them in another
        # thread (InvalidHandle kills the spin thread): creation and destruction take this lock.
        self.lock = threading.Lock()
        self.spinning = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.spinning:
            with self.lock:
                self.executor.spin_once(timeout_sec=0.05)
            time.sleep(0)   # hand the lock to a waiting create/destroy

    def close(self):
        self.spinning = False
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def keep_only(self, *topics):
        """Drop the other subscriptions (receiving everything costs CPU the rig may need)."""
        with self.lock:
            for topic in set(self.subscriptions) - set(topics):
                self.node.destroy_subscription(self.subscriptions.pop(topic))

    # -- waiting and recording -------------------------------------------------------------
    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
            time.sleep(0.02)

    def wait_started(self, rig):
        """Until the rig publishes blocks and our setpoint publishers are matched."""
        def started():
            if rig.proc.poll() is not None:
                raise AssertionError(f'rig exited early:\n{rig.output()}')
            return (self.received.count(T.DISPLACEMENT) > 0
                    and all(p.get_subscription_count() > 0
                            for p in (*self.setpoint.values(), *self.ramp.values())))
        self.wait_for(started, STARTUP_TIMEOUT_S, 'the first displacement block')

    def clear(self):
        self.received.items = {k: v for k, v in self.received.items.items() if k == T.RIG_INFO}

    def record(self, seconds):
        """Clear, collect for `seconds`, return what arrived."""
        self.clear()
        time.sleep(seconds)
        return self.received

    def record_blocks(self, n_blocks, timeout=10.0):
        """Clear, collect until `n_blocks` displacement blocks arrived, return what arrived.

        For checks that need a number of blocks rather than a span of wall time: a starved
        host delivered 32 blocks in a second that should hold 50."""
        self.clear()
        self.wait_for(lambda: self.received.count(T.DISPLACEMENT) >= n_blocks, timeout,
                      f'{n_blocks} displacement blocks')
        return self.received

    # -- rig control -----------------------------------------------------------------------
    def call(self, srv_type, name, request, timeout=10.0):
        with self.lock:
            client = self.node.create_client(srv_type, f'{self.rig}/{name}')
        try:
            self.wait_for(client.service_is_ready, timeout, f'service {name}')
            future = client.call_async(request)
            self.wait_for(future.done, timeout, f'the {name} response')
            return future.result()
        finally:
            with self.lock:
                self.node.destroy_client(client)

    def set_parameters(self, **values):
        """Set rig parameters (dotted names as keys with '__' for '.'); returns the results."""
        request = SetParameters.Request(parameters=[
            Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
            for k, v in values.items()])
        return self.call(SetParameters, 'set_parameters', request).results

    def send_setpoint(self, rotor, omega):
        self.setpoint[rotor].publish(Float64(data=float(omega)))

    def send_ramp(self, rotor, *values):
        """A ramp request: data = [target rad/s, rate rad/s^2] (or anything, to be refused)."""
        self.ramp[rotor].publish(Float64MultiArray(data=[float(v) for v in values]))

    def rig_info(self):
        self.wait_for(lambda: self.received.count(T.RIG_INFO) > 0, 10.0, 'rig_info')
        return yaml.safe_load(self.received.get(T.RIG_INFO)[-1][1].data)


# -- decoding --------------------------------------------------------------------------------
def stamp_ns(msg):
    return T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def block_samples(msg):
    """(width, n_probes) float64 of a displacement block."""
    layout = T.PointCloudLayout(tuple(f.name for f in msg.fields))
    return layout.unpack(bytes(msg.data), msg.width)


def diagnostic_values(msg):
    status = msg.status[0]
    return status, {kv.key: kv.value for kv in status.values}


def rig_diagnostics(received):
    """(status, values) of the rig's diagnostics (the recorder publishes on the topic too)."""
    return [diagnostic_values(m) for _, m in received.get(T.DIAGNOSTICS)
            if m.status and m.status[0].name.endswith('/rig')]


def assert_contiguous(blocks, period_ns):
    """Every block starts where the previous one ended; returns the stamps (ns)."""
    stamps = np.array([stamp_ns(m) for _, m in blocks], dtype=np.int64)
    widths = np.array([m.width for _, m in blocks], dtype=np.int64)
    assert len(stamps) > 1, 'fewer than two displacement blocks'
    gaps = np.nonzero(stamps[1:] != stamps[:-1] + widths[:-1] * period_ns)[0]
    assert gaps.size == 0, (
        f'{gaps.size} discontinuities, first after block {gaps[:1]}: stamps '
        f'{stamps[gaps[0]:gaps[0] + 2].tolist() if gaps.size else ""}')
    return stamps


def speeds_from(received):
    """(stamps s, speeds (n, 2) rad/s) of joint_states."""
    js = received.get(T.JOINT_STATES)
    return (np.array([stamp_ns(m) for _, m in js]) * 1e-9,
            np.array([list(m.velocity) for _, m in js]))


def measured_rtf(blocks):
    """Sim seconds per wall second of arrival: the least-squares slope over all blocks (one
    late delivery to this process at either end does not decide it)."""
    arrival = np.array([t for t, _ in blocks])
    sim = np.array([stamp_ns(m) for _, m in blocks]) * 1e-9
    return np.polyfit(arrival - arrival[0], sim - sim[0], 1)[0]


def assert_real_time(received, rtf=1.0):
    """assert_pacing_account over the window, and with no slip in it the rate of the blocks'
    arrival here within 5 % of rtf. Returns (sim s, slipped s, wall s)."""
    account = assert_pacing_account(received, rtf)
    if account[1] == 0:
        achieved = measured_rtf(received.get(T.DISPLACEMENT))
        assert abs(achieved - rtf) <= 0.05 * rtf, (
            f'real-time factor {achieved:.4f} of {rtf:g} and no slip reported')
    return account


def timed_rig_diagnostics(received):
    """(arrival s here, status, values) of the rig's diagnostics."""
    return [(t, *diagnostic_values(m)) for t, m in received.get(T.DIAGNOSTICS)
            if m.status and m.status[0].name.endswith('/rig')]


BLOCK_S = 0.02   # sim seconds per block at the default 10 kHz / 200 samples
MAX_REPORT_LATENCY_S = 5.0   # from the rig's stamp to this process: generous for a starved host


def assert_pacing_account(received, rtf, block_s=BLOCK_S):
    """The rig's real-time account, asserted rather than trusted, over the diagnostics in
    `received` (a span without pause, reset or rate change at target `rtf`):

    * between any two reports, rtf x wall time = sim time stepped + sim time slipped + the
      change in how far it is behind its schedule, to within one block; the wall time is the
      machine's monotonic clock (each report arrives after the instant it states);
    * the slip count grows exactly when the slipped time does, and a report says 'cannot keep
      up' exactly when it slipped since the last one or is more than a block behind.

    Returns (sim s, slipped s, wall s) over the whole span, for the caller's rate checks."""
    diags = timed_rig_diagnostics(received)
    assert len(diags) >= 3, f'{len(diags)} diagnostics in the window'
    rows = []
    for arrival, status, v in diags:
        assert v['paused'] == 'false' and v['model'] == 'ok', status.message
        assert float(v['real_time_factor_target']) == rtf, v['real_time_factor_target']
        rows.append((arrival, float(v['wall_time_s']), float(v['sim_time_s']),
                     float(v['slipped_s']), float(v['lag_s']), int(v['slips']), status))
    for a, b in zip(rows, rows[1:]):
        d_wall, d_sim, d_slip, d_lag = (b[i] - a[i] for i in (1, 2, 3, 4))
        assert d_wall > 0 and d_sim >= 0 and d_slip >= 0 and b[4] >= -1e-6
        error = rtf * d_wall - (d_sim + d_slip + d_lag)
        assert abs(error) <= block_s, (
            f'{rtf:g} x {d_wall:.6f} s wall != {d_sim:.6f} s sim + {d_slip:.6f} s slipped + '
            f'{d_lag:.6f} s lag (off by {error:.6f} s)')
        assert (b[5] > a[5]) == (d_slip > 0), (a[5], b[5], d_slip)
        warned = b[6].level == DiagnosticStatus.WARN and 'cannot keep up' in b[6].message
        assert warned == (b[5] > a[5] or b[4] > block_s), (b[6].message, b[4], a[5], b[5])
    # The rig's wall time is this machine's monotonic clock, the one the arrivals are read on:
    # each report arrives after the instant it states, and not seconds later. (A fit of the
    # two clocks' rates over a few reports measured the delivery jitter of a loaded host.)
    latency = np.array([r[0] - r[1] for r in rows])
    assert np.all(latency > -1e-3), f'reports arrived before their wall time: {latency}'
    assert np.all(latency < MAX_REPORT_LATENCY_S), f'reports {latency} s late'
    first, last = rows[0], rows[-1]
    return last[2] - first[2], last[3] - first[3], last[1] - first[1]
