"""Helpers for the bag/recorder/replay tests: a rig-like test publisher (run as a script in its
own process), subprocess environments, and a bag written without ROS.

    python tests/support/bagtools.py publish --duration 3 --rate-scale 1 --summary out.json

publishes `displacement` (PointCloud2, 200 samples x 10 FLOAT64 probes, first sample of the
first probe = sequence number) at 50 Hz and `inner/keyphasor` (TimeReference, time_ref.sec =
sequence number) at 167 Hz, waits for a subscriber on both before the first message, and writes
the counts it published to the summary file.

    python tests/support/bagtools.py subscribe --expect N --summary out.json [--clock]

subscribes (reliable) to both topics (and /clock, with use_sim_time), prints `ready` once its
subscriptions exist, and writes every received message as [topic, sequence, receive time ns,
source timestamp ns],
the /clock values and node clock readings to the summary file after N messages (or when
nothing arrived for 3 s, or after 60 s).
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# The venv the scripts use: DUALROTOR_VENV moves it (scripts/env.sh).
VENV = os.environ.get('DUALROTOR_VENV') or os.path.join(REPO, '.venv')
VENV_BIN = os.path.join(VENV, 'bin')
sys.path.insert(0, REPO)

from dualrotor_ros.contract.topics import DISPLACEMENT, KEYPHASOR, PointCloudLayout  # noqa: E402

PROBES = PointCloudLayout(tuple(f'{axis}_{plane}' for plane in range(5) for axis in 'xy'))
SAMPLES_PER_BLOCK = 200
BLOCK_RATE_HZ = 50.0
KEYPHASOR_RATE_HZ = 167.0


def ros_env(domain_id, **extra):
    """Environment for a ROS subprocess: own domain, discovery kept on this machine."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    env.update({k: str(v) for k, v in extra.items()})
    return env


def stop_process(proc, timeout):
    """SIGINT, then wait up to timeout for a clean exit (killed after it); the exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def script(name):
    return os.path.join(VENV_BIN, name)


def start_publisher(domain_id, duration_s, summary_path, rate_scale=1.0,
                    keyphasor_rate_hz=KEYPHASOR_RATE_HZ):
    return subprocess.Popen(
        [sys.executable, os.path.abspath(__file__), 'publish', '--duration', str(duration_s),
         '--rate-scale', str(rate_scale), '--keyphasor-rate', str(keyphasor_rate_hz),
         '--summary', str(summary_path)],
        env=ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def block_samples(seq):
    """Deterministic samples of block `seq`; sample [0, 0] is the sequence number."""
    samples = np.full((SAMPLES_PER_BLOCK, len(PROBES.field_names)), 1e-6 * (seq % 97))
    samples[0, 0] = seq
    return samples


def block_dict(seq):
    """A displacement block as a message dict (for dualrotor_ros.bag.cdr)."""
    ns = int(seq * 1e9 / BLOCK_RATE_HZ)
    header = {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': 'rig'}
    return PROBES.message_dict(header, block_samples(seq))


def block_sequence(data):
    return int(PROBES.unpack(bytes(data), SAMPLES_PER_BLOCK)[0, 0])


def publish(duration_s, rate_scale, summary_path, keyphasor_rate_hz=KEYPHASOR_RATE_HZ):
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import PointCloud2, PointField, TimeReference

    rclpy.init()
    node = Node('test_publisher')
    blocks = node.create_publisher(PointCloud2, DISPLACEMENT, 100)
    keyphasor = node.create_publisher(TimeReference, KEYPHASOR['inner'], 100)
    deadline = time.monotonic() + 30.0
    while blocks.get_subscription_count() == 0 or keyphasor.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print('no subscriber', file=sys.stderr)
            return 2
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)   # let the reliable reader's matching finish on the writer side

    def block(seq):
        d = block_dict(seq)
        m = PointCloud2(height=1, width=SAMPLES_PER_BLOCK, point_step=d['point_step'],
                        row_step=d['row_step'], is_dense=True, data=d['data'])
        m.header.stamp.sec = d['header']['stamp']['sec']
        m.header.stamp.nanosec = d['header']['stamp']['nanosec']
        m.header.frame_id = 'rig'
        m.fields = [PointField(**f) for f in d['fields']]
        return m

    periods = {'blocks': 1.0 / (BLOCK_RATE_HZ * rate_scale),
               'keyphasor': 1.0 / (keyphasor_rate_hz * rate_scale)}
    counts = {'blocks': 0, 'keyphasor': 0}
    anchor = time.monotonic()
    end = anchor + duration_s
    while True:
        now = time.monotonic()
        if now >= end:
            break
        # Publish everything due by now (wall-clock anchor: no drift, catch up after a stall).
        while counts['blocks'] * periods['blocks'] <= now - anchor:
            blocks.publish(block(counts['blocks']))
            counts['blocks'] += 1
        while counts['keyphasor'] * periods['keyphasor'] <= now - anchor:
            m = TimeReference(source='inner_keyphasor')
            m.header.frame_id = 'inner_rotor'
            m.time_ref.sec = counts['keyphasor']
            keyphasor.publish(m)
            counts['keyphasor'] += 1
        next_due = min(counts[k] * periods[k] for k in counts) + anchor
        time.sleep(max(0.0, min(next_due, end) - time.monotonic()))
    time.sleep(1.0)   # let reliable retransmissions finish before the writers go away
    with open(summary_path, 'w') as f:
        json.dump(counts, f)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def subscribe(expect, summary_path, clock):
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import PointCloud2, TimeReference

    rclpy.init()
    node = Node('test_subscriber', parameter_overrides=[
        Parameter('use_sim_time', value=bool(clock))])
    received, clocks, node_clock = [], [], []

    # [topic, sequence, receive time, the writer's source timestamp]: the last says in which
    # order the replay published, whatever order this process's executor took them in.
    def on_block(msg, info):
        received.append(['/displacement', block_sequence(msg.data), time.monotonic_ns(),
                         info['source_timestamp']])
        node_clock.append(node.get_clock().now().nanoseconds)

    def on_keyphasor(msg, info):
        received.append(['/inner/keyphasor', msg.time_ref.sec, time.monotonic_ns(),
                         info['source_timestamp']])

    node.create_subscription(PointCloud2, '/displacement', on_block, 1000)
    node.create_subscription(TimeReference, '/inner/keyphasor', on_keyphasor, 1000)
    node.create_subscription(Clock, '/clock', lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), 100)
    print('ready', flush=True)
    deadline = time.monotonic() + 60.0
    last_count, last_change = 0, time.monotonic()
    while len(received) < expect and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        if len(received) != last_count:
            last_count, last_change = len(received), time.monotonic()
        elif received and time.monotonic() - last_change > 3.0:
            break   # the stream stopped short: report what arrived
    with open(summary_path, 'w') as f:
        json.dump({'received': received, 'clock': clocks, 'node_clock': node_clock}, f)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def write_test_bag(directory, n_blocks=100, compression='zstd', keyphasor_reliability='best_effort',
                   **writer_args):
    """A bag written without ROS: displacement blocks + keyphasors, interleaved in time."""
    from dualrotor_ros.bag.cdr import encode
    from dualrotor_ros.bag.qos import qos_dict
    from dualrotor_ros.bag.writer import BagWriter

    t0 = 1_700_000_000_000_000_000
    with BagWriter(directory, compression=compression, **writer_args) as writer:
        writer.add_topic('/displacement', 'sensor_msgs/msg/PointCloud2', [qos_dict()])
        writer.add_topic('/inner/keyphasor', 'sensor_msgs/msg/TimeReference',
                         [qos_dict(reliability=keyphasor_reliability)])
        for seq in range(n_blocks):
            t = t0 + seq * 20_000_000
            writer.write('/displacement', encode('sensor_msgs/msg/PointCloud2', block_dict(seq)),
                         t, t - 1000)
            writer.write('/inner/keyphasor', encode('sensor_msgs/msg/TimeReference', {
                'header': {'stamp': {'sec': 0, 'nanosec': 0}, 'frame_id': 'inner_rotor'},
                'time_ref': {'sec': seq, 'nanosec': 0}, 'source': 'inner_keyphasor'}),
                t + 10_000_000, t + 10_000_000)
    return writer


if __name__ == '__main__':
    parser = argparse.ArgumentParser()
    parser.add_argument('command', choices=['publish', 'subscribe'])
    parser.add_argument('--expect', type=int, default=0)
    parser.add_argument('--clock', action='store_true')
    parser.add_argument('--duration', type=float, default=3.0)
    parser.add_argument('--rate-scale', type=float, default=1.0)
    parser.add_argument('--keyphasor-rate', type=float, default=KEYPHASOR_RATE_HZ)
    parser.add_argument('--summary', required=True)
    a = parser.parse_args()
    if a.command == 'subscribe':
        sys.exit(subscribe(a.expect, a.summary, a.clock))
    sys.exit(publish(a.duration, a.rate_scale, a.summary, a.keyphasor_rate))
