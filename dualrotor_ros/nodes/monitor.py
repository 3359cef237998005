"""monitor: a rig operator's live text dashboard, from the rig's public topics only.

    monitor [--window 1.0] [--period 1.0] [--count N] [--plain]

Per rotor the speed (r/min); per probe the direct amplitude (µm pk-pk over the window) and the
1X vector of each rotor (µm pk-pk and phase lag in degrees against that rotor's keyphasor,
Bently convention: x = (A_pp / 2) cos(theta - lag), theta the shaft angle since the keyphasor).
Subscribes with sensor-data QoS (best effort) like monitoring tools do, so a lost block only
shortens the window: everything is computed over the latest contiguous run of blocks.
The sample rate comes from rig_info (latched).
"""
import argparse
import collections
import math
import sys

import numpy as np
import rclpy
import yaml
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import String

from dualrotor_ros import topics as T
from dualrotor_ros.analysis import AnalysisError, nx_vectors

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
UM = 1e6


def sensor_qos(depth):
    """qos_profile_sensor_data (best effort, volatile) with room for a burst of `depth`."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


def synchronous_vector(t, x, kp_times):
    """1X vector of x(t) against once-per-turn times, averaged over the window's whole turns:
    (amplitude µm pk-pk, phase lag deg), or None without two keyphasors in the window."""
    kp = kp_times[(kp_times >= t[0]) & (kp_times <= t[-1])]
    if len(kp) < 2:
        return None
    try:
        return nx_vectors(t, x, kp).mean_vector()
    except AnalysisError:
        return None


class Monitor(Node):

    def __init__(self, window_s, period_s, plain):
        super().__init__('monitor')
        self.window_s = window_s
        self.plain = plain
        self.shown = 0
        self.sample_period_ns = None
        self.blocks = collections.deque()     # (stamp ns, samples (n, p)) in arrival order
        self.keyphasors = {r: collections.deque() for r in T.ROTORS}
        self.speeds_rpm = None
        self.names = ()
        self.create_subscription(String, T.RIG_INFO, self.on_info, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(PointCloud2, T.DISPLACEMENT, self.on_block, sensor_qos(50))
        for rotor in T.ROTORS:
            self.create_subscription(TimeReference, T.KEYPHASOR[rotor],
                                     lambda m, r=rotor: self.on_keyphasor(r, m), sensor_qos(500))
        self.create_subscription(JointState, T.JOINT_STATES, self.on_joints, sensor_qos(10))
        self.create_timer(period_s, self.show, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- intake ----------------------------------------------------------------------------
    def on_info(self, msg):
        info = yaml.safe_load(msg.data)
        self.sample_period_ns = int(round(1e9 / info['sample_rate']))

    def on_block(self, msg):
        layout = T.PointCloudLayout(tuple(f.name for f in msg.fields))
        self.names = layout.field_names
        stamp = T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if self.blocks and stamp < self.blocks[-1][0]:
            self.blocks.clear()     # the rig was reset: its clock went back
        self.blocks.append((stamp, layout.unpack(bytes(msg.data), msg.width).copy()))
        keep = int(2 * self.window_s * 1e9)
        while self.blocks and self.blocks[-1][0] - self.blocks[0][0] > keep:
            self.blocks.popleft()

    def on_keyphasor(self, rotor, msg):
        kp = self.keyphasors[rotor]
        stamp = T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if kp and stamp < kp[-1]:
            kp.clear()
        kp.append(stamp)
        while kp[-1] - kp[0] > 3 * self.window_s * 1e9:
            kp.popleft()

    def on_joints(self, msg):
        self.speeds_rpm = [w * RPM_PER_RAD_S for w in msg.velocity]

    # -- dashboard -------------------------------------------------------------------------
    def window(self):
        """(t s, x (n, p)) of the latest contiguous blocks, spanning up to window_s."""
        period = self.sample_period_ns
        blocks = list(self.blocks)
        run = [blocks[-1]]
        span_ns = len(blocks[-1][1]) * period
        for stamp, x in reversed(blocks[:-1]):
            if span_ns >= self.window_s * 1e9 or stamp + len(x) * period != run[-1][0]:
                break
            run.append((stamp, x))
            span_ns += len(x) * period
        run.reverse()
        t = np.concatenate([(s + np.arange(len(x)) * period) * 1e-9 for s, x in run])
        return t, np.concatenate([x for _, x in run]), span_ns * 1e-9

    def render(self):
        if self.sample_period_ns is None or not self.blocks or self.speeds_rpm is None:
            return 'monitor: waiting for the rig (rig_info, displacement, joint_states) ...'
        t, x, span = self.window()
        kp = {r: np.array(self.keyphasors[r], dtype=np.int64) * 1e-9 for r in T.ROTORS}
        speeds = '   '.join(f'{r} {w:8.1f} r/min' for r, w in zip(T.ROTORS, self.speeds_rpm))
        lines = [f'rig t = {t[-1]:10.3f} s   {speeds}   window {span:.3f} s',
                 f'{"probe":<16}{"direct":>16}' + ''.join(f'{"1X " + r:>24}' for r in T.ROTORS)]
        for i, name in enumerate(self.names):
            row = f'{name:<16}{np.ptp(x[:, i]) * UM:10.2f} µm pp'
            for rotor in T.ROTORS:
                v = synchronous_vector(t, x[:, i], kp[rotor])
                row += (f'{v[0]:11.2f} µm pp ∠{v[1]:5.1f}°' if v is not None
                        else f'{"(no keyphasor)":>24}')
            lines.append(row)
        return '\n'.join(lines)

    def show(self):
        text = self.render()
        if self.plain:
            print(text + '\n', flush=True)
        else:
            print('\x1b[H\x1b[2J' + text, flush=True)   # redraw in place
        if not text.startswith('monitor: waiting'):
            self.shown += 1


def main(args=None):
    argv = sys.argv if args is None else args
    p = argparse.ArgumentParser(prog='monitor', description=__doc__.split('\n\n')[0])
    p.add_argument('--window', type=float, default=1.0, help='analysis window, rig seconds')
    p.add_argument('--period', type=float, default=1.0, help='refresh period, wall seconds')
    p.add_argument('--count', type=int, default=0, help='exit after N dashboards (0: never)')
    p.add_argument('--plain', action='store_true',
                   help='append dashboards instead of redrawing (default when not a terminal)')
    a = p.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    if a.window <= 0 or a.period <= 0:
        print('monitor: error: --window and --period must be > 0', file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    node = Monitor(a.window, a.period, a.plain or not sys.stdout.isatty())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and (a.count == 0 or node.shown < a.count):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException, BrokenPipeError):
        pass   # Ctrl-C, or the reader of our output (e.g. `| head`) has gone
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
