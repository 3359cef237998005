"""vibration: the rig's per-probe vibration numbers, computed once for every viewer (node
`vibration`; `monitor` and Foxglove both read its topics).

    vibration [--ros-args -p window_s:=1.0 -p period_s:=1.0 -p orbit_span_s:=0.05]

Publishes (relative names, SI units; sensor_msgs/JointState with name = probe names, one
message per topic every `period_s` wall seconds, header.stamp = rig time of the window's last
sample):
  vibration/direct      position = direct amplitude over the window, m peak-to-peak
  vibration/inner_1x    position = 1X amplitude against the inner keyphasor, m peak-to-peak;
  vibration/outer_1x    velocity = its phase lag, rad in [0, 2 pi) (Bently convention, see
                        dualrotor_ros.analysis.vectors); NaN without two keyphasors in the window
  orbit/<station>       geometry_msgs/PolygonStamped every `orbit_period_s`: the last
                        `orbit_span_s` of (x, y) samples of each probe pair <station>_x/_y
                        (m, float32), for Foxglove's Plot panel in XY mode (the 200 Hz preview
                        aliases a 167-200 Hz 1X orbit to a few points)
Each topic is computed only while something subscribes to it. The numbers come from the latest
contiguous run of displacement blocks spanning up to `window_s` rig seconds (sensor-data QoS: a
lost block only shortens the window); the 1X vector is dualrotor_ros.analysis.vectors'
per-revolution fit (all probes in one solve per turn), vector-averaged over the window's
turns.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import collections
import math
import sys
from collections.abc import Sequence

import numpy as np
import yaml
from geometry_msgs.msg import Point32, PolygonStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import String

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract import units
from dualrotor_ros.analysis.errors import AnalysisError
from dualrotor_ros.analysis.vectors import probe_vectors
from dualrotor_ros.nodes.intake import Intake
from dualrotor_ros.nodes.lifecycle import run_node
from dualrotor_ros.nodes.node_help import print_help_if_asked

DRAIN_PERIOD_S = 0.05


def sensor_qos(depth: int) -> QoSProfile:
    """qos_profile_sensor_data (best effort, volatile) with room for a burst of `depth`."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


def synchronous_vectors(t: np.ndarray, x: np.ndarray,
                        kp_times: np.ndarray) -> tuple[list[float], list[float]]:
    """1X vectors of every column of x (n, p) against once-per-turn times over the window's
    whole turns, one least-squares solve per turn for all probes: (amplitudes m pk-pk (p,),
    phase lags rad (p,)), NaN without two keyphasors in the window."""
    nan = [math.nan] * x.shape[1]
    kp = kp_times[(kp_times >= t[0]) & (kp_times <= t[-1])]
    if len(kp) < 2:
        return nan, list(nan)
    try:
        means = [vs.mean_vector() for vs in probe_vectors(t, x, kp)]
    except AnalysisError:
        return nan, list(nan)
    return ([units.um_to_m(float(amp_um)) for amp_um, _ in means],
            [math.radians(float(lag_deg)) for _, lag_deg in means])


def stations(names: Sequence[str]) -> list[str]:
    """Probe-pair stations: 'inner_disk' for inner_disk_x + inner_disk_y, in probe order."""
    return [n[:-2] for n in names if n.endswith('_x') and n[:-2] + '_y' in names]


def positive(text: str, low: float = 1e-3, high: float = 3600.0) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[FloatingPointRange(
        from_value=low, to_value=high, step=0.0)])


class Vibration(Node):

    def __init__(self, **overrides):
        super().__init__('vibration', parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        self.window_s = self.declare_parameter('window_s', 1.0, positive(
            'analysis window, rig seconds')).value
        period_s = self.declare_parameter('period_s', 1.0, positive(
            'vibration/* publish period, wall seconds')).value
        orbit_period_s = self.declare_parameter('orbit_period_s', 0.1, positive(
            'orbit/* publish period, wall seconds')).value
        self.orbit_span_s = self.declare_parameter('orbit_span_s', 0.05, positive(
            'rig seconds of samples per orbit message', 1e-3, 10.0)).value
        self.sample_period_ns = None
        self.blocks = collections.deque()     # (stamp ns, samples (n, p)) in arrival order
        self.keyphasors = {r: collections.deque() for r in T.ROTORS}
        self.names = ()
        self.published = 0
        self.intake = Intake(self, '_vibration_intake')
        self.intake.subscribe(String, T.RIG_INFO, self.on_info, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.intake.subscribe(PointCloud2, T.DISPLACEMENT, self.on_block, sensor_qos(50))
        for rotor in T.ROTORS:
            self.intake.subscribe(TimeReference, T.KEYPHASOR[rotor],
                                  lambda m, _, r=rotor: self.on_keyphasor(r, m), sensor_qos(500))
        self.pub = {key: self.create_publisher(JointState, topic, 10)
                    for key, topic in T.VIBRATION.items()}
        self.pub_orbit = {}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DRAIN_PERIOD_S, self.intake.drain, clock=steady)
        self.create_timer(period_s, self.publish_vibration, clock=steady)
        self.create_timer(orbit_period_s, self.publish_orbits, clock=steady)

    # -- intake ----------------------------------------------------------------------------
    def on_info(self, msg: String, _info: dict | None = None) -> None:
        try:
            rate = float(yaml.safe_load(msg.data)['sample_rate'])
        except (yaml.YAMLError, KeyError, TypeError, ValueError):
            self.get_logger().warn('rig_info without a readable sample_rate: ignored')
            return
        if math.isfinite(rate) and rate > 0:
            self.sample_period_ns = int(round(units.NS_PER_S / rate))

    def on_block(self, msg: PointCloud2, _info: dict | None = None) -> None:
        layout = T.PointCloudLayout(tuple(f.name for f in msg.fields))
        if layout.field_names != self.names:
            self.names = layout.field_names
            self.blocks.clear()
            self.create_orbit_publishers()
        stamp = T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if self.blocks and stamp < self.blocks[-1][0]:
            self.blocks.clear()     # the rig was reset: its clock went back
        try:
            samples = layout.unpack(bytes(msg.data), msg.width).copy()
        except ValueError:
            return   # not the rig's layout (one FLOAT64 per probe)
        self.blocks.append((stamp, samples))
        keep = int(2 * max(self.window_s, self.orbit_span_s) * units.NS_PER_S)
        while self.blocks and self.blocks[-1][0] - self.blocks[0][0] > keep:
            self.blocks.popleft()

    def on_keyphasor(self, rotor: str, msg: TimeReference) -> None:
        kp = self.keyphasors[rotor]
        stamp = T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if kp and stamp < kp[-1]:
            kp.clear()
        kp.append(stamp)
        while kp[-1] - kp[0] > 3 * self.window_s * units.NS_PER_S:
            kp.popleft()

    def create_orbit_publishers(self) -> None:
        for station in stations(self.names):
            if station not in self.pub_orbit:
                self.pub_orbit[station] = self.create_publisher(
                    PolygonStamped, f'{T.ORBIT_NAMESPACE}/{station}', 10)

    # -- numbers ---------------------------------------------------------------------------
    def window(self, span_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(t s, x (n, p)) of the latest contiguous blocks spanning up to span_s."""
        period = self.sample_period_ns
        blocks = list(self.blocks)
        run = [blocks[-1]]
        span_ns = len(blocks[-1][1]) * period
        for stamp, x in reversed(blocks[:-1]):
            if span_ns >= span_s * units.NS_PER_S or stamp + len(x) * period != run[-1][0]:
                break
            run.append((stamp, x))
            span_ns += len(x) * period
        run.reverse()
        t = np.concatenate([(s + np.arange(len(x)) * period) * units.S_PER_NS for s, x in run])
        return t, np.concatenate([x for _, x in run])

    def ready(self) -> bool:
        return self.sample_period_ns is not None and bool(self.blocks)

    def compute(self) -> tuple[int, list[float], dict[str, tuple[list[float], list[float]]]] | None:
        """(stamp ns, direct (p,), {rotor: (amplitudes (p,), lags (p,))}) or None."""
        if not self.ready():
            return None
        t, x = self.window(self.window_s)
        kp = {r: np.array(self.keyphasors[r], dtype=np.int64) * units.S_PER_NS for r in T.ROTORS}
        vectors = {}
        for rotor in T.ROTORS:
            vectors[rotor] = synchronous_vectors(t, x, kp[rotor])
        stamp_ns = int(round(t[-1] * units.NS_PER_S))
        return stamp_ns, np.ptp(x, axis=0).tolist(), vectors

    def publish_vibration(self) -> None:
        if not any(p.get_subscription_count() for p in self.pub.values()):
            return   # the analysis is the node's main cost: only for a reader
        result = self.compute()
        if result is None:
            return
        stamp_ns, direct, vectors = result
        sec, nanosec = divmod(stamp_ns, units.NS_PER_S)

        def message(position, velocity=()):
            msg = JointState(name=list(self.names), position=position, velocity=list(velocity))
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.header.frame_id = T.PROBE_FRAME
            return msg

        self.pub['direct'].publish(message(direct))
        for rotor, (amplitudes, lags) in vectors.items():
            self.pub[rotor].publish(message(amplitudes, lags))
        self.published += 1

    def publish_orbits(self) -> None:
        if not self.ready() or not self.pub_orbit:
            return
        t, x = self.window(self.orbit_span_s)
        n = min(len(t), int(round(self.orbit_span_s * units.NS_PER_S / self.sample_period_ns)))
        t, x = t[-n:], x[-n:]
        sec, nanosec = divmod(int(round(t[0] * units.NS_PER_S)), units.NS_PER_S)
        index = {name: i for i, name in enumerate(self.names)}
        for station, pub in self.pub_orbit.items():
            if not pub.get_subscription_count():
                continue
            msg = PolygonStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.header.frame_id = T.PROBE_FRAME
            xs, ys = x[:, index[station + '_x']], x[:, index[station + '_y']]
            msg.polygon.points = [Point32(x=float(a), y=float(b)) for a, b in zip(xs, ys)]
            pub.publish(msg)

    def destroy_node(self) -> None:
        self.intake.destroy()
        return super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if print_help_if_asked(argv, __doc__):
        return 0
    # The shared life cycle (as the rig): bad --params-file / ROS arguments and bad parameter
    # values are one line; signals end the executor between callbacks.
    return run_node('vibration', Vibration, argv)


if __name__ == '__main__':
    sys.exit(main())
