"""monitor: a rig operator's live text dashboard, from the rig's public topics only.

    monitor [--window 1.0] [--period 1.0] [--count N] [--plain]

Per rotor the speed (r/min); per probe the direct amplitude (µm pk-pk over the window) and the
1X vector of each rotor (µm pk-pk and phase lag in degrees against that rotor's keyphasor,
Bently convention: x = (A_pp / 2) cos(theta - lag), theta the shaft angle since the keyphasor).
The numbers are the `vibration` node's (vibration/direct, vibration/inner_1x, vibration/outer_1x):
computed once, for the monitor and Foxglove alike. When no vibration node is on the graph after
a few seconds the monitor hosts one itself (with --window), so it also works on its own.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import argparse
import math
import sys
import threading
import time
from collections.abc import Sequence

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract import units
from dualrotor_ros.tools.cliargs import float_in_range, int_in_range
from dualrotor_ros.tools.fleet import NAMESPACE_HELP, namespaced_argv
from dualrotor_ros.nodes.lifecycle import run_node
from dualrotor_ros.nodes.node_help import plain_arguments

VIBRATION_WAIT_S = 4.0   # discovery of a separately started vibration node


def sensor_qos(depth: int) -> QoSProfile:
    """qos_profile_sensor_data (best effort, volatile) with room for a burst of `depth`."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


class Monitor(Node):

    def __init__(self, plain, window_s=1.0, period_s=1.0, count=0):
        super().__init__('monitor')
        self.plain = plain
        self.window_s, self.period_s, self.count = window_s, period_s, count
        self.shown = 0
        self.hosted = self.hosted_executor = None   # a vibration node of our own, if needed
        self.latest = {}          # 'direct' / rotor -> JointState
        self.speeds_rpm = None
        for key, topic in T.VIBRATION.items():
            self.create_subscription(JointState, topic,
                                     lambda m, k=key: self.latest.__setitem__(k, m), 10)
        self.create_subscription(JointState, T.JOINT_STATES, self.on_joints, sensor_qos(10))

    def on_joints(self, msg: JointState) -> None:
        self.speeds_rpm = [units.rad_s_to_rpm(w) for w in msg.velocity]

    def vibration_published(self) -> bool:
        return self.count_publishers(T.VIBRATION['direct']) > 0

    def run(self, stop: threading.Event) -> None:
        """run_node's main thread: a dashboard every period until stopped or `count` shown.
        This node's callbacks run on the life cycle's executor thread; a hosted vibration node
        is spun here, between dashboards."""
        started = time.monotonic()
        next_show = started + self.period_s
        try:
            while not stop.is_set() and (self.count == 0 or self.shown < self.count):
                now = time.monotonic()
                if self.hosted is None and now - started > VIBRATION_WAIT_S \
                        and not self.vibration_published():
                    self.host_vibration()
                wait = min(0.05, max(0.0, next_show - now))
                if self.hosted_executor is not None:
                    self.hosted_executor.spin_once(timeout_sec=wait)
                else:
                    stop.wait(wait)
                now = time.monotonic()
                if now >= next_show:
                    next_show += self.period_s * max(1, math.ceil((now - next_show)
                                                                  / self.period_s))
                    self.show()
        except BrokenPipeError:
            pass   # the reader of our output (e.g. `| head`) has gone

    def host_vibration(self) -> None:
        from dualrotor_ros.nodes.vibration import Vibration   # analysis only if needed
        self.hosted = Vibration(window_s=self.window_s, period_s=self.period_s)
        self.hosted_executor = SingleThreadedExecutor(context=self.context)
        self.hosted_executor.add_node(self.hosted)
        self.get_logger().info('no vibration node on the graph: computing here')

    def close(self) -> None:
        """run_node, after run() returned: the hosted vibration node goes first."""
        if self.hosted is not None:
            self.hosted_executor.shutdown()
            self.hosted.destroy_node()

    # -- dashboard -------------------------------------------------------------------------
    def render(self) -> str:
        if 'direct' not in self.latest or self.speeds_rpm is None:
            return 'monitor: waiting for the rig and the vibration node (vibration/*, joint_states)'
        direct = self.latest['direct']
        stamp = T.stamp_to_ns(direct.header.stamp.sec, direct.header.stamp.nanosec) * units.S_PER_NS
        speeds = '   '.join(f'{r} {w:8.1f} r/min' for r, w in zip(T.ROTORS, self.speeds_rpm))
        lines = [f'rig t = {stamp:10.3f} s   {speeds}',
                 f'{"probe":<16}{"direct":>16}' + ''.join(f'{"1X " + r:>24}' for r in T.ROTORS)]
        vectors = {r: self.latest.get(r) for r in T.ROTORS}
        for i, name in enumerate(direct.name):
            row = f'{name:<16}{units.m_to_um(direct.position[i]):10.2f} µm pp'
            for rotor in T.ROTORS:
                v = vectors[rotor]
                ok = v is not None and i < len(v.position) and i < len(v.velocity) \
                    and math.isfinite(v.position[i]) and math.isfinite(v.velocity[i])
                row += (f'{units.m_to_um(v.position[i]):11.2f} µm pp '
                        f'∠{math.degrees(v.velocity[i]):5.1f}°' if ok
                        else f'{"(no keyphasor)":>24}')
            lines.append(row)
        return '\n'.join(lines)

    def show(self) -> None:
        text = self.render()
        if self.plain:
            print(text + '\n', flush=True)
        else:
            print('\x1b[H\x1b[2J' + text, flush=True)   # redraw in place
        if not text.startswith('monitor: waiting'):
            self.shown += 1


def main(args: Sequence[str] | None = None) -> int:
    argv = namespaced_argv(args, 'monitor')
    p = argparse.ArgumentParser(prog='monitor', description=__doc__.split('\n\n')[0])
    p.add_argument('--window', type=float_in_range(1e-3, 3600.0, unit='s'), default=1.0,
                   help='analysis window, rig seconds (of the vibration node it hosts, if any)')
    p.add_argument('--period', type=float_in_range(1e-3, 3600.0, unit='s'), default=1.0,
                   help='refresh period, wall seconds')
    p.add_argument('--count', type=int_in_range(0, 10 ** 9), default=0,
                   help='exit after N dashboards (0: never)')
    p.add_argument('--namespace', metavar='NS', help=NAMESPACE_HELP)
    p.add_argument('--plain', action='store_true',
                   help='append dashboards instead of redrawing (default when not a terminal)')
    # plain_arguments, not rclpy's remove_ros_args: that parses (and raises on) params files.
    a = p.parse_args(plain_arguments(argv))
    # The shared life cycle: bad ROS arguments are one line (exit 2); a signal ends run()
    # between dashboards, then the nodes go down in order.
    return run_node('monitor', lambda: Monitor(a.plain or not sys.stdout.isatty(), a.window,
                                               a.period, a.count), argv)


if __name__ == '__main__':
    sys.exit(main())
