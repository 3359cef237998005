"""recorder: records topics into a rosbag2 (Jazzy) MCAP bag, like `ros2 bag record -s mcap`.

Raw subscriptions: the serialised bytes are written as received, with rosbag2's times
(log_time = receive time, publish_time = DDS source time). The subscriptions live on a hidden
intake node that no executor waits on; the main thread drains them every 50 ms from a plain
sleep loop, which also runs discovery and diagnostics: an executor wake-up per message (or even
a drain timer) costs more Python than the writing (docs/performance.md). An executor on a side
thread only serves the parameter services.
DDS stamps the receive time, so batching the takes does not move log times. Topics are
discovered periodically and subscribed with QoS adapted to what their publishers offer; the
offers are recorded. SIGINT/SIGTERM finish the bag (summary, statistics, metadata.yaml) with
what was still queued; after SIGKILL run `dualrotor bag recover`.

Parameters: output_dir (default recordings/dualrotor_<date-time>), topics (default: what the
rig publishes, relative names resolved in the node namespace), topics_regex (if set, record every
matching topic instead of the list), compression (zstd|lz4|none), split_size_bytes,
split_duration_s (default 600: a new file every 10 min, so that memory stays flat however long
the recording; 0 = one file), chunk_size (bytes, uncompressed), use_sim_time_for_log
(log_time from the ROS clock; sets use_sim_time), queue_depth, discovery_interval_s.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import os
import re
import sys
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from dualrotor_ros import compat
from dualrotor_ros.contract import topics as contract
from dualrotor_ros.bag.errors import BagError
from dualrotor_ros.bag.writer import DEFAULT_CHUNK_SIZE, BagWriter
from dualrotor_ros.nodes.bag_ros import (message_class, profile_to_dict, subscription_qos,
                                         type_hash_text)
from dualrotor_ros.nodes.lifecycle import run_node

if TYPE_CHECKING:
    from rclpy.topic_endpoint_info import TopicEndpointInfo


def int_range(text: str, low: int, high: int) -> ParameterDescriptor:
    """A read-only descriptor with an integer range: rclpy refuses a value outside it while
    declaring, with a reason naming the parameter and the range (one line from run_node)."""
    return ParameterDescriptor(description=f'{text}, allowed [{low}, {high}]', read_only=True,
                               integer_range=[IntegerRange(from_value=low, to_value=high,
                                                           step=1)])


def float_range(text: str, low: float, high: float) -> ParameterDescriptor:
    """As int_range for a float; NaN and inf are outside every range."""
    return ParameterDescriptor(description=f'{text}, allowed [{low:g}, {high:g}]',
                               read_only=True,
                               floating_point_range=[FloatingPointRange(
                                   from_value=low, to_value=high, step=0.0)])


DEFAULT_SPLIT_S = 600.0   # s, a new file every 10 min


def default_output_dir() -> str:
    return os.path.join('recordings', time.strftime('dualrotor_%Y_%m_%d-%H_%M_%S'))


class Recorder(Node):

    def __init__(self):
        super().__init__('recorder')
        self.declare_parameter('output_dir', '')
        self.declare_parameter('topics', list(contract.RECORDED_BY_DEFAULT))
        self.declare_parameter('topics_regex', '')
        self.declare_parameter('compression', 'zstd')
        self.declare_parameter('split_size_bytes', 0, int_range(
            'start a new file after this many bytes, 0 = no split', 0, 1 << 50))
        # A file's chunk index stays in memory until the file is finished: without splits the
        # recorder's memory grows with the recording (about 1 kB per chunk).
        self.declare_parameter('split_duration_s', DEFAULT_SPLIT_S, float_range(
            'start a new file after this many seconds, 0 = no split', 0.0, 1e9))
        self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, int_range(
            'MCAP chunk size, bytes uncompressed', 1, 1 << 30))
        self.declare_parameter('use_sim_time_for_log', False)
        self.declare_parameter('queue_depth', 1000, int_range(
            'subscription queue depth (messages)', 1, 1_000_000))
        self.declare_parameter('discovery_interval_s', 0.5, float_range(
            'period of topic discovery, s', 0.01, 3600.0))
        self.declare_parameter('drain_interval_s', 0.05, float_range(
            'period of the drain loop, s', 0.001, 10.0))
        param = self.get_parameter
        output_dir = param('output_dir').value or default_output_dir()
        self.wanted = {self.resolve_topic_name(t) for t in param('topics').value}
        regex = param('topics_regex').value
        self.topics_regex = re.compile(regex) if regex else None
        self.queue_depth = param('queue_depth').value
        self.use_sim_time_for_log = param('use_sim_time_for_log').value
        if self.use_sim_time_for_log:
            self.set_parameters([Parameter('use_sim_time', value=True)])
        self.writer = BagWriter(output_dir, compression=param('compression').value,
                                split_size_bytes=param('split_size_bytes').value or None,
                                split_duration_s=param('split_duration_s').value or None,
                                chunk_size=param('chunk_size').value)
        split_s = param('split_duration_s').value
        self.get_logger().info(f'recording to {self.writer.directory}' + (
            f' (a new file every {split_s:g} s)' if split_s else ''))
        self.recorded = {}   # topic -> (subscription, message class, write function)
        self.intake = Node('_recorder_intake', namespace=self.get_namespace(),
                           context=self.context)
        self.started = time.monotonic()
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, 10)
        self.discovery_interval_s = param('discovery_interval_s').value
        self.drain_interval_s = param('drain_interval_s').value
        self.discover()

    def run(self, stop: threading.Event) -> None:
        """Record until `stop` is set: drain every drain_interval_s, discover and report on
        their own periods. All writer access is on this one thread."""
        next_discovery = next_report = time.monotonic()
        while not stop.is_set():
            time.sleep(self.drain_interval_s)   # a signal handler runs during the sleep
            self.drain()
            now = time.monotonic()
            if now >= next_discovery:
                self.discover()
                next_discovery = now + self.discovery_interval_s
            if now >= next_report:
                self.publish_diagnostics()
                next_report = now + 1.0

    def selected(self, topic: str, types: Sequence[str]) -> bool:
        if self.topics_regex is not None:
            # Service-event topics have `---` schemas most readers cannot parse.
            return bool(self.topics_regex.search(topic)) and '/srv/' not in types[0]
        return topic in self.wanted

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.recorded or not self.selected(topic, types):
                continue
            if len(types) != 1:
                self.get_logger().warn(f'{topic} has several types {types}: not recorded')
                continue
            publishers = [p for p in self.get_publishers_info_by_topic(topic)
                          if p.topic_type == types[0]]
            if not publishers:
                continue   # only subscribers so far: wait for a publisher to learn its QoS
            self.subscribe(topic, types[0], publishers)

    def subscribe(self, topic: str, type_name: str,
                  publishers: Sequence[TopicEndpointInfo]) -> None:
        offered = [profile_to_dict(p.qos_profile) for p in publishers]
        type_hash = next((type_hash_text(p.topic_type_hash) for p in publishers), '')
        try:
            msg_type = message_class(type_name)
        except ImportError:
            self.get_logger().warn(f'{topic}: type {type_name} is not installed: not recorded')
            return
        self.writer.add_topic(topic, type_name, offered_qos_profiles=offered,
                              type_hash=type_hash or None)
        write = self.writer.write
        if self.use_sim_time_for_log:
            clock = self.get_clock()

            def on_message(data, info):
                write(topic, data, clock.now().nanoseconds, info['source_timestamp'])
        else:
            def on_message(data, info):
                write(topic, data, info['received_timestamp'], info['source_timestamp'])
        qos = subscription_qos(offered, self.queue_depth)
        subscription = self.intake.create_subscription(msg_type, topic, on_message, qos, raw=True)
        self.recorded[topic] = (subscription, msg_type, on_message)
        self.get_logger().info(f'recording {topic} ({type_name}, {qos.reliability.name.lower()}'
                               f', {qos.durability.name.lower()})')

    def drain(self) -> None:
        """Write every message waiting in the subscriptions (the executor never sees them)."""
        for subscription, _, on_message in self.recorded.values():
            for data, info in compat.drain_serialized(subscription):
                on_message(data, info)

    def status(self) -> DiagnosticStatus:
        """DiagnosticStatus of the recording: per-topic messages/bytes, file size, splits."""
        values = [KeyValue(key='output_dir', value=self.writer.directory),
                  KeyValue(key='file_size_bytes', value=str(self.writer.bytes_on_disk)),
                  KeyValue(key='split_count', value=str(self.writer.split_count)),
                  KeyValue(key='messages', value=str(self.writer.message_count))]
        for topic, (count, size) in sorted(self.writer.topic_stats().items()):
            values += [KeyValue(key=f'{topic} messages', value=str(count)),
                       KeyValue(key=f'{topic} bytes', value=str(size))]
        return DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                                message=f'recording {len(self.recorded)} topics',
                                hardware_id='', values=values)

    def publish_diagnostics(self) -> None:
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)

    def close(self) -> None:
        """End of the recording (dualrotor_ros.nodes.lifecycle): finish the bag, then drop the
        intake node."""
        try:
            self.finish()
        except BagError as exc:
            raise BagError(f'cannot finish the bag: {exc}') from None
        finally:
            self.intake.destroy_node()

    def finish(self) -> None:
        """Write what is still queued, close the bag and log what was recorded."""
        self.drain()
        self.writer.close()
        elapsed = time.monotonic() - self.started
        lines = [f'bag finished: {self.writer.directory} ({len(self.writer.files)} file(s), '
                 f'{self.writer.message_count} messages, {self.writer.bytes_on_disk} bytes, '
                 f'{elapsed:.1f} s)']
        lines += [f'  {t}: {n} messages, {b} bytes'
                  for t, (n, b) in sorted(self.writer.topic_stats().items())]
        self.get_logger().info('\n'.join(lines))


def main(args: Sequence[str] | None = None) -> int:
    # dualrotor_ros.nodes.lifecycle: SIGINT/SIGTERM end the recording loop with the context still
    # up, so the final drain (close) takes what is queued; the parameter services run on the
    # executor's side thread (the node has no timers or subscriptions: it sleeps in rcl_wait).
    return run_node('recorder', Recorder, args, errors=(BagError,))


if __name__ == '__main__':
    sys.exit(main())
