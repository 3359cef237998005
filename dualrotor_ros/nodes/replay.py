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
import argparse
import signal
import sys
import threading
import time

import rclpy
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from dualrotor_ros import topics as contract
from dualrotor_ros.bag.errors import BagError
from dualrotor_ros.bag.reader import open_bag
from dualrotor_ros.nodes.bag_ros import message_class, publisher_qos

QUEUE_DEPTH = 1000
SUBSCRIBER_WAIT_S = 10.0


class Replay(Node):

    def __init__(self, **overrides):
        super().__init__('replay', parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items() if v is not None])
        self.declare_parameter('bag', '')
        self.declare_parameter('rate', 1.0)
        self.declare_parameter('start_offset_s', 0.0)
        self.declare_parameter('loop', False)
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('clock_hz', 0.0)
        self.declare_parameter('delay_s', 0.0)
        self.declare_parameter('wait_for_subscribers', False)
        param = self.get_parameter
        path = param('bag').value
        if not path:
            raise BagError('no bag given (positional argument or -p bag:=PATH)')
        self.bag = open_bag(path)
        self.rate = param('rate').value
        if not self.rate > 0:
            raise BagError(f'{path}: rate must be > 0, got {self.rate}')
        self.start_offset_ns = int(param('start_offset_s').value * 1e9)
        self.loop = param('loop').value
        self.clock_hz = param('clock_hz').value
        self.delay_s = param('delay_s').value
        self.wait_for_subscribers = param('wait_for_subscribers').value
        available = self.bag.topics()
        try:
            wanted = param('topics').value
        except ParameterUninitializedException:   # not given: every topic
            wanted = []
        selected = [available[t] for t in wanted if t in available] if wanted else \
            list(available.values())
        if self.clock_hz > 0:   # the replayed clock replaces a recorded one
            selected = [t for t in selected if t.name != contract.CLOCK]
        if not selected:
            raise BagError(f'{path}: none of the requested topics {wanted} is in the bag '
                           f'(it has {sorted(available)})')
        self.publishers_by_topic = {}
        for topic in selected:
            try:
                msg_type = message_class(topic.type)
            except ImportError as exc:
                self.get_logger().warn(f'{topic.name}: {exc}; not replayed')
                continue
            self.publishers_by_topic[topic.name] = self.create_publisher(
                msg_type, topic.name, publisher_qos(topic.offered_qos_profiles, QUEUE_DEPTH))
        self.clock_pub = self.create_publisher(
            Clock, contract.CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)) \
            if self.clock_hz > 0 else None
        self.published = 0
        self.stop = threading.Event()   # set by SIGINT/SIGTERM

    def await_subscribers(self):
        deadline = time.monotonic() + SUBSCRIBER_WAIT_S
        while time.monotonic() < deadline and not self.stop.is_set():
            if all(p.get_subscription_count() for p in self.publishers_by_topic.values()):
                return True
            self.stop.wait(0.05)
        self.get_logger().warn('not every topic has a subscriber; playing anyway')
        return False

    def play(self):
        """Play the bag (repeatedly with loop) until done or the context shuts down."""
        if self.wait_for_subscribers:
            self.await_subscribers()
        self.stop.wait(self.delay_s)
        while not self.stop.is_set():
            self.play_once()
            if not self.loop:
                break

    def play_once(self):
        start_ns = self.bag.start_time_ns + self.start_offset_ns
        clock_period_ns = int(1e9 / self.clock_hz) if self.clock_pub else None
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
        delay = (target_ns - time.monotonic_ns()) / 1e9
        if delay > 0:
            self.stop.wait(delay)


def _clock(ns):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    return msg


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n')[0])
    parser.add_argument('bag', nargs='?', help='bag directory or .mcap file')
    parser.add_argument('--rate', type=float)
    parser.add_argument('--start-offset', type=float, dest='start_offset_s')
    parser.add_argument('--loop', action='store_true', default=None)
    parser.add_argument('--topics', nargs='+')
    parser.add_argument('--clock', type=float, dest='clock_hz', metavar='HZ')
    parser.add_argument('--delay', type=float, dest='delay_s')
    parser.add_argument('--wait-for-subscribers', action='store_true', default=None)
    return vars(parser.parse_args(argv))


def main(args=None):
    argv = sys.argv if args is None else args
    overrides = parse_args(remove_ros_args(argv)[1:])
    # Own signal handling: a signal stops playback, then everything shuts down in order.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    exit_code = 0
    executor = SingleThreadedExecutor()
    playing = threading.Event()
    playing.set()

    def spin():
        while playing.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)

    # Spin in the background for parameter services; playback keeps the main thread.
    spinner = threading.Thread(target=spin)
    try:
        node = Replay(**overrides)
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda *_: node.stop.set())
        executor.add_node(node)
        spinner.start()
        node.play()
        node.get_logger().info(f'replayed {node.published} messages'
                               + (' (stopped)' if node.stop.is_set() else ''))
    except BagError as exc:
        print(f'replay: error: {exc}', file=sys.stderr)
        exit_code = 1
    finally:
        playing.clear()
        if spinner.is_alive():
            spinner.join()
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
