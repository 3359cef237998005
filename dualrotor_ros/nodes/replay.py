"""replay: plays a bag (directory or bare .mcap) on its original topics with the original timing.

    replay BAG [--rate R] [--start-offset S] [--loop] [--topics T ...] [--clock HZ]
               [--delay S] [--wait-for-subscribers] [--ros-args ...]

Publishes the recorded CDR bytes as they are (no re-serialisation), with the QoS the recording
publishers offered. Each message goes out at anchor + (log_time - start) / rate on the monotonic
clock, so timing errors do not accumulate. With --clock, rosgraph_msgs/Clock carrying the bag
time is published on /clock at HZ (for subscribers with use_sim_time). The same settings are ROS
parameters: bag, rate, start_offset_s, loop, topics, clock_hz (0 = off), delay_s,
wait_for_subscribers.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import math
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import ParameterDescriptor
from rosgraph_msgs.msg import Clock

from dualrotor_ros.contract import topics as contract
from dualrotor_ros.contract.units import NS_PER_S
from dualrotor_ros.bag.cli import OneLineArgumentParser
from dualrotor_ros.bag.errors import BagError
from dualrotor_ros.bag.reader import open_bag
from dualrotor_ros.nodes.bag_ros import message_class, publisher_qos
from dualrotor_ros.nodes.lifecycle import run_node
from dualrotor_ros.nodes.node_help import plain_arguments

QUEUE_DEPTH = 1000
ACK_WAIT_S = 30.0    # at most, for the last reliable samples to be acknowledged
SUBSCRIBER_WAIT_S = 10.0


# name: (lowest, highest, lowest allowed?) of each numeric setting, checked before the bag opens.
LIMITS = {
    'rate': (0.0, 1e6, False),
    'start_offset_s': (0.0, 1e9, True),
    'clock_hz': (0.0, 1e4, True),     # 0 = no /clock
    'delay_s': (0.0, 3600.0, True),
}
OPTIONS = {'rate': '--rate', 'start_offset_s': '--start-offset', 'clock_hz': '--clock',
           'delay_s': '--delay'}


def check_setting(name: str, value: object) -> float:
    """The setting as float; BagError naming it (parameter and option) if out of range."""
    low, high, low_ok = LIMITS[name]
    where = f'{name} ({OPTIONS[name]})'
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BagError(f'{where} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or value > high or value < low or (value == low and not low_ok):
        interval = f'{"[" if low_ok else "("}{low:g}, {high:g}]'
        raise BagError(f'{where} must be a finite number in {interval}, got {value:g}')
    return value


class Replay(Node):

    def __init__(self, **overrides):
        super().__init__('replay', parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items() if v is not None])
        self.declare_parameter('bag', '')
        # Numbers may come as integers too (-p rate:=2): typed and range-checked below.
        number = ParameterDescriptor(dynamic_typing=True)
        self.declare_parameter('rate', 1.0, number)
        self.declare_parameter('start_offset_s', 0.0, number)
        self.declare_parameter('loop', False)
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('clock_hz', 0.0, number)
        self.declare_parameter('delay_s', 0.0, number)
        self.declare_parameter('wait_for_subscribers', False)
        self.stop = threading.Event()   # run() takes the life cycle's
        param = self.get_parameter
        path = param('bag').value
        if not path:
            raise BagError('no bag given (positional argument or -p bag:=PATH)')
        settings = {name: check_setting(name, param(name).value) for name in LIMITS}
        self.rate = settings['rate']
        self.clock_hz = settings['clock_hz']
        self.delay_s = settings['delay_s']
        self.loop = param('loop').value
        self.wait_for_subscribers = param('wait_for_subscribers').value
        self.bag = open_bag(path)
        if settings['start_offset_s'] * NS_PER_S > self.bag.duration_ns:
            raise BagError(f'start_offset_s (--start-offset) {settings["start_offset_s"]:g} s is '
                           f'past the end of {path} ({self.bag.duration_ns / NS_PER_S:g} s long)')
        self.start_offset_ns = int(settings['start_offset_s'] * NS_PER_S)
        available = self.bag.topics()
        try:
            wanted = param('topics').value
        except ParameterUninitializedException:   # not given: every topic
            wanted = []
        unknown = [t for t in wanted if t not in available]
        if unknown and len(unknown) < len(wanted):
            self.get_logger().warn(f'not in the bag, skipped: {", ".join(unknown)}')
        selected = [available[t] for t in wanted if t in available] if wanted else \
            list(available.values())
        if self.clock_hz > 0:   # the replayed clock replaces a recorded one
            selected = [t for t in selected if t.name != contract.CLOCK]
        if not selected:
            raise BagError(f'{path}: none of the requested topics {wanted} is in the bag '
                           f'(it has {sorted(available)})')
        self.publishers_by_topic = {}
        not_installed = []
        for topic in selected:
            try:
                msg_type = message_class(topic.type)
            except ImportError as exc:
                self.get_logger().warn(f'{topic.name}: {exc}; not replayed')
                not_installed.append(f'{topic.name} ({topic.type})')
                continue
            self.publishers_by_topic[topic.name] = self.create_publisher(
                msg_type, topic.name, publisher_qos(topic.offered_qos_profiles, QUEUE_DEPTH))
        if not self.publishers_by_topic:
            raise BagError(f'{path}: nothing to replay: the message types of every selected '
                           f'topic are not installed: {", ".join(not_installed)}; source the '
                           'workspace that provides them')
        self.clock_pub = self.create_publisher(
            Clock, contract.CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)) \
            if self.clock_hz > 0 else None
        self.published = 0
        self.completed = False

    def await_subscribers(self) -> bool:
        deadline = time.monotonic() + SUBSCRIBER_WAIT_S
        while time.monotonic() < deadline and not self.stop.is_set():
            if all(p.get_subscription_count() for p in self.publishers_by_topic.values()):
                return True
            self.stop.wait(0.05)
        self.get_logger().warn('not every topic has a subscriber; playing anyway')
        return False

    def run(self, stop: threading.Event) -> None:
        """run_node's main thread: play until done or stopped."""
        self.stop = stop
        self.play()
        self.completed = not stop.is_set()
        if self.completed:
            self.await_acknowledgements()

    def await_acknowledgements(self) -> None:
        """Before the node goes, let reliable subscribers take what was sent: destroying a
        writer drops the samples a slow reader has not acknowledged yet (a burst of a bag's
        messages at one log time on a loaded host). Bounded, and a signal ends it."""
        deadline = time.monotonic() + ACK_WAIT_S
        for pub in self.publishers_by_topic.values():
            while not self.stop.is_set() and time.monotonic() < deadline:
                if pub.wait_for_all_acked(Duration(seconds=0.2)):
                    break

    def close(self) -> None:
        self.get_logger().info(f'replayed {self.published} messages'
                               + ('' if self.completed else ' (stopped)'))

    def play(self) -> None:
        """Play the bag (repeatedly with loop) until done or the context shuts down."""
        if self.wait_for_subscribers:
            self.await_subscribers()
        self.stop.wait(self.delay_s)
        while not self.stop.is_set():
            self.play_once()
            if not self.loop:
                break

    def play_once(self) -> None:
        start_ns = self.bag.start_time_ns + self.start_offset_ns
        clock_period_ns = int(NS_PER_S / self.clock_hz) if self.clock_pub else None
        next_clock_ns = start_ns
        anchor = time.monotonic_ns()

        def wall_ns(bag_ns):
            return anchor + int((bag_ns - start_ns) / self.rate)

        for message in self.bag.messages(list(self.publishers_by_topic)):
            if message.log_time_ns < start_ns:
                continue
            # /clock ticks due before this message go out first, in bag-time order.
            while clock_period_ns and next_clock_ns <= message.log_time_ns:
                self._sleep_until(wall_ns(next_clock_ns))
                self.clock_pub.publish(_clock(next_clock_ns))
                next_clock_ns += clock_period_ns
            self._sleep_until(wall_ns(message.log_time_ns))
            if self.stop.is_set():
                return
            self.publishers_by_topic[message.topic].publish(message.data)
            self.published += 1
        if self.clock_pub:
            self.clock_pub.publish(_clock(self.bag.end_time_ns))

    def _sleep_until(self, target_ns):
        delay = (target_ns - time.monotonic_ns()) / NS_PER_S
        if delay > 0:
            self.stop.wait(delay)


def _clock(ns):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, NS_PER_S)
    return msg


def parse_args(argv: Sequence[str]) -> dict[str, Any]:
    parser = OneLineArgumentParser(prog='replay', description=__doc__.split('\n')[0])
    parser.add_argument('bag', nargs='?', help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float)
    parser.add_argument('--start-offset', type=float, dest='start_offset_s')
    parser.add_argument('--loop', action='store_true', default=None)
    parser.add_argument('--topics', nargs='+')
    parser.add_argument('--clock', type=float, dest='clock_hz', metavar='HZ')
    parser.add_argument('--delay', type=float, dest='delay_s')
    parser.add_argument('--wait-for-subscribers', action='store_true', default=None)
    return vars(parser.parse_args(argv))


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    # plain_arguments, not rclpy's remove_ros_args: that parses (and raises on) params files.
    overrides = parse_args(plain_arguments(argv))
    # The shared life cycle: a signal stops playback (or the start), then everything shuts down
    # in order; bad --ros-args and bad settings are one line.
    return run_node('replay', lambda: Replay(**overrides), argv, errors=(BagError,))


if __name__ == '__main__':
    sys.exit(main())
