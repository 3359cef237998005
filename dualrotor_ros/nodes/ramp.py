"""ramp: speed ramps for the rig over its setpoint topics (r/min for people, rad/s on the wire).

    ramp --rotor inner --from-rpm 0 --to-rpm 12000 --rate-rpm-per-s 100     # run-up
    ramp --rotor inner --coast-down --rate-rpm-per-s 200                    # to rest
    ramp --profile dwell.yaml                                                # a profile

Without --from-rpm a ramp starts from the rotor's current speed (from joint_states). A profile
is a YAML list of steps, run in order:

    - {rotor: inner, to_rpm: 3000, rate_rpm_per_s: 200}   # ramp (optional from_rpm)
    - {dwell_s: 10}                                        # hold every setpoint
    - {rotor: outer, to_rpm: 3600, rate_rpm_per_s: 240}

The rig runs each ramp itself: the tool sends one ramp request (inner/speed_ramp or
outer/speed_ramp, std_msgs/Float64MultiArray [target rad/s, rate rad/s^2]) and the model steps
the drive along it on the sim clock, so the slope is the asked rate in the rig's seconds
exactly, whatever the host's load, DDS latency or the real-time factor. The tool then waits
until joint_states shows the target. A dwell is timed on the rig's clock (/clock) from the sim
instant the ramp before it ended (worked out from joint_states); the next ramp starts when its
request reaches the rig, typically within a block. With from_rpm the rotor first goes there at
drive.max_acceleration. A rate above the rig's drive.max_acceleration, a speed above
drive.max_speed or an outer ramp while drive.speed_ratio > 0 is refused before anything is sent
(the limits come from rig_info). A ramp request holds until the next plain setpoint.

--wall-clock instead streams setpoints at --publish-rate Hz, timed by the wall clock (a rig at
real time then follows the rate only as well as the host keeps it in real time).
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import argparse
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import rclpy
import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String

from dualrotor_ros.contract import topics as T
from dualrotor_ros.tools.cliargs import (YamlFileError, existing_file, float_in_range,
                                         load_yaml_file, positive_float)
from dualrotor_ros.nodes.lifecycle import EXIT_OK, raise_if_stopped, run_tool, usage_error
from dualrotor_ros.nodes.node_help import plain_arguments
from dualrotor_ros.contract.units import RAD_S_PER_RPM, RPM_PER_RAD_S, S_PER_NS
from dualrotor_ros.tools.fleet import NAMESPACE_HELP, namespaced_argv


class ProfileError(ValueError):
    pass


def parse_profile(steps: object) -> list[dict[str, Any]]:
    """Validate a profile (list of ramp/dwell dicts) -> list of normalised step dicts."""
    if not isinstance(steps, list) or not steps:
        raise ProfileError('a profile is a non-empty YAML list of steps')
    out = []
    for i, step in enumerate(steps):
        if not isinstance(step, dict):
            raise ProfileError(f'step {i + 1}: expected a mapping, got {step!r}')
        if set(step) == {'dwell_s'}:
            dwell = _number(step, 'dwell_s', i)
            if dwell < 0:
                raise ProfileError(f'step {i + 1}: dwell_s must be >= 0')
            out.append({'dwell_s': dwell})
            continue
        unknown = set(step) - {'rotor', 'from_rpm', 'to_rpm', 'rate_rpm_per_s'}
        if unknown or 'to_rpm' not in step or 'rate_rpm_per_s' not in step:
            raise ProfileError(f'step {i + 1}: a ramp has rotor, to_rpm, rate_rpm_per_s and '
                               f'optionally from_rpm; a dwell has only dwell_s; got {step}')
        rotor = step.get('rotor', 'inner')
        if rotor not in T.ROTORS:
            raise ProfileError(f"step {i + 1}: rotor must be 'inner' or 'outer', got {rotor!r}")
        ramp = {'rotor': rotor, 'to_rpm': _number(step, 'to_rpm', i),
                'rate_rpm_per_s': _number(step, 'rate_rpm_per_s', i),
                'from_rpm': _number(step, 'from_rpm', i) if 'from_rpm' in step else None}
        if ramp['rate_rpm_per_s'] <= 0:
            raise ProfileError(f'step {i + 1}: rate_rpm_per_s must be > 0')
        if ramp['to_rpm'] < 0 or (ramp['from_rpm'] or 0) < 0:
            raise ProfileError(f'step {i + 1}: speeds must be >= 0 r/min')
        out.append(ramp)
    return out


def _number(step, key, i):
    value = step[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProfileError(f'step {i + 1}: {key} must be a finite number, got {value!r}')
    return float(value)


def ramp_value(from_rpm: float, to_rpm: float, rate_rpm_per_s: float, elapsed_s: float) -> float:
    """Setpoint (r/min) of a linear ramp elapsed_s after its start."""
    step = rate_rpm_per_s * max(elapsed_s, 0.0)   # a rig reset moves its clock back
    if to_rpm >= from_rpm:
        return min(to_rpm, from_rpm + step)
    return max(to_rpm, from_rpm - step)


class RigError(RuntimeError):
    """The rig refuses or loses the ramp (one line, exit 1)."""


def ramp_end_time(t0: float, w0: float, t1: float, target: float, rate: float) -> float:
    """Sim instant a linear ramp at `rate` reached `target`, from the last speed before it
    (w0 at t0) and the first sample at the target (t1): within [t0, t1]."""
    return min(max(t0 + abs(target - w0) / rate, t0), t1)


RESEND_S = 1.0   # a ramp request goes again (idempotent) until the rotor is there


class Ramp(Node):

    def __init__(self, steps, publish_rate, wall_clock):
        super().__init__('ramp')
        self.steps = steps
        self.period = 1.0 / publish_rate
        self.wall_clock = wall_clock
        self.pubs = {r: self.create_publisher(Float64, T.SPEED_SETPOINT[r], 10)
                     for r in T.ROTORS}
        self.ramp_pubs = {r: self.create_publisher(Float64MultiArray, T.SPEED_RAMP[r], 10)
                          for r in T.ROTORS}
        self.speeds_rpm = None
        self.joints = []          # (sim s, |speed| rad/s per rotor) since the last clear
        self.clock_s = None       # the rig's sim time, latest /clock
        self.reset_seen = False
        self.limits = None        # rig_info parameters
        self.active = None        # the rotor of a ramp request the rig is running
        self.create_subscription(JointState, T.JOINT_STATES, self.on_joints, 100)
        self.create_subscription(Clock, T.CLOCK, self.on_clock, 10)
        self.create_subscription(String, T.RIG_INFO, self.on_info, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE))

    def on_joints(self, msg: JointState) -> None:
        self.speeds_rpm = [abs(w) * RPM_PER_RAD_S for w in msg.velocity]
        stamp = T.stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec) * S_PER_NS
        self.joints.append((stamp, [abs(w) for w in msg.velocity]))

    def on_clock(self, msg: Clock) -> None:
        t = T.stamp_to_ns(msg.clock.sec, msg.clock.nanosec) * S_PER_NS
        if self.clock_s is not None and t < self.clock_s:
            self.reset_seen = True
        self.clock_s = t

    def on_info(self, msg: String) -> None:
        try:
            self.limits = yaml.safe_load(msg.data)['parameters']
        except (yaml.YAMLError, KeyError, TypeError):
            pass

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            raise_if_stopped()
            rclpy.spin_once(self, timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_for_rig(self, timeout: float) -> bool:
        """Until the rig subscribes to our topics and its speeds, clock and limits are known."""
        pubs = self.pubs if self.wall_clock else self.ramp_pubs
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            raise_if_stopped()
            rclpy.spin_once(self, timeout_sec=0.05)
            if (all(p.get_subscription_count() > 0 for p in pubs.values())
                    and all(p.get_subscription_count() > 0 for p in self.pubs.values())
                    and self.speeds_rpm is not None and self.clock_s is not None
                    and (self.wall_clock or self.limits is not None)):
                return True
        return False

    def check_limits(self) -> None:
        """Every step against the rig's drive limits, before anything is sent."""
        top = self.limits['drive.max_speed'] * RPM_PER_RAD_S
        accel = self.limits['drive.max_acceleration'] * RPM_PER_RAD_S
        for i, step in enumerate(self.steps):
            if 'dwell_s' in step:
                continue
            for key in ('from_rpm', 'to_rpm'):
                if step[key] is not None and step[key] > top:
                    raise RigError(f'step {i + 1}: {key} {step[key]:g} r/min is above the rig\'s '
                                   f'drive.max_speed ({top:.6g} r/min)')
            if step['rate_rpm_per_s'] > accel:
                raise RigError(f"step {i + 1}: rate {step['rate_rpm_per_s']:g} r/min/s is above "
                               f"the rig's drive.max_acceleration ({accel:.6g} r/min/s)")
            if step['rotor'] == 'outer' and self.limits['drive.speed_ratio'] > 0:
                raise RigError(f'step {i + 1}: the outer rotor follows the inner one '
                               f"(drive.speed_ratio = {self.limits['drive.speed_ratio']:g})")

    def publish(self, rotor: str, rpm: float) -> None:
        self.pubs[rotor].publish(Float64(data=rpm * RAD_S_PER_RPM))

    def run(self) -> None:
        if not self.wall_clock:
            self.check_limits()
        end_s = None    # rig time the last ramp ended (a dwell counts from there)
        for step in self.steps:
            if 'dwell_s' in step:
                self.get_logger().info(f"dwell {step['dwell_s']:g} s")
                end_s = self.hold(step['dwell_s'], end_s)
            elif self.wall_clock:
                self.stream_ramp(step)
            else:
                end_s = self.rig_ramp(step)

    # -- on the rig's clock (the rig runs the ramp) ----------------------------------------
    def rig_time(self) -> float:
        if self.reset_seen:
            raise RigError('the rig was reset (its clock went back) during the profile')
        return self.clock_s

    def hold(self, seconds: float, since: float | None = None) -> float | None:
        """Until `seconds` past `since` (default: now) on the rig's clock (or the wall clock)."""
        if self.wall_clock:
            self.spin_for(seconds)
            return None
        start = self.rig_time() if since is None else since
        while self.rig_time() < start + seconds:
            self.spin_for(self.period)
        return start + seconds

    def go_to(self, rotor: str, target: float, rate: float | None = None) -> float:
        """Send a setpoint (rate None: the rig's drive limit) or a ramp request and wait until
        joint_states shows the rotor at the target; returns the sim time it got there."""
        r = T.ROTORS.index(rotor)
        self.joints = []
        self.active = rotor
        sent = -math.inf
        last_report = time.monotonic()
        while True:
            if time.monotonic() - sent >= RESEND_S:
                sent = time.monotonic()
                if rate is None:
                    self.pubs[rotor].publish(Float64(data=target))
                else:
                    self.ramp_pubs[rotor].publish(Float64MultiArray(data=[target, rate]))
            self.spin_for(self.period)
            self.rig_time()
            there = [k for k, (_, w) in enumerate(self.joints)
                     if math.isclose(w[r], target, rel_tol=1e-12, abs_tol=1e-12)]
            if there:
                self.active = None
                k = there[0]
                t1 = self.joints[k][0]
                if k == 0 or rate is None:
                    return t1
                t0, w0 = self.joints[k - 1][0], self.joints[k - 1][1][r]
                return ramp_end_time(t0, w0, t1, target, rate)
            if time.monotonic() - last_report >= 1.0 and self.speeds_rpm is not None:
                last_report = time.monotonic()
                print(f'{rotor} speed {self.speeds_rpm[r]:8.1f} r/min -> '
                      f'{target * RPM_PER_RAD_S:.1f} r/min', flush=True)
            if len(self.joints) > 1000:
                self.joints = self.joints[-2:]

    def rig_ramp(self, step: dict[str, Any]) -> float:
        rotor = step['rotor']
        if step['from_rpm'] is not None:
            self.get_logger().info(f"{rotor}: to {step['from_rpm']:.0f} r/min first")
            self.go_to(rotor, step['from_rpm'] * RAD_S_PER_RPM)
        start_rpm = self.speeds_rpm[T.ROTORS.index(rotor)]
        to_rpm, rate = step['to_rpm'], step['rate_rpm_per_s']
        self.get_logger().info(f'{rotor}: {start_rpm:.0f} -> {to_rpm:.0f} r/min at '
                               f'{rate:g} r/min/s ({abs(to_rpm - start_rpm) / rate:.1f} s of '
                               f'rig time, run by the rig)')
        return self.go_to(rotor, to_rpm * RAD_S_PER_RPM, rate * RAD_S_PER_RPM)

    def hold_here(self) -> None:
        """Interrupted: the rig would run a ramp request on to its target; hold the rotor at
        the speed it has reached instead (a plain setpoint, as a streamed ramp stops)."""
        if self.active is None or self.speeds_rpm is None:
            return
        rotor, self.active = self.active, None
        self.publish(rotor, self.speeds_rpm[T.ROTORS.index(rotor)])
        end = time.monotonic() + 0.3   # for the reliable setpoint to reach the rig
        while time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=0.05)

    # -- on the wall clock (setpoints streamed from here) ----------------------------------
    def stream_ramp(self, step: dict[str, Any]) -> None:
        rotor = step['rotor']
        start_rpm = step['from_rpm']
        if start_rpm is None:
            start_rpm = self.speeds_rpm[T.ROTORS.index(rotor)]
        to_rpm, rate = step['to_rpm'], step['rate_rpm_per_s']
        self.get_logger().info(f'{rotor}: {start_rpm:.0f} -> {to_rpm:.0f} r/min at '
                               f'{rate:g} r/min/s ({abs(to_rpm - start_rpm) / rate:.1f} s, '
                               f'wall clock)')
        start = time.monotonic()
        last_report = -math.inf
        while True:
            rpm = ramp_value(start_rpm, to_rpm, rate, time.monotonic() - start)
            self.publish(rotor, rpm)
            if rpm == to_rpm:
                break
            if time.monotonic() - last_report >= 1.0:
                last_report = time.monotonic()
                measured = self.speeds_rpm[T.ROTORS.index(rotor)]
                print(f'{rotor} setpoint {rpm:8.1f} r/min, speed {measured:8.1f} r/min',
                      flush=True)
            self.spin_for(self.period)


# Sanity bounds, checked before the rig is looked for (the rig refuses speeds above its own
# drive.max_speed): far beyond any rotor, small enough to keep the arithmetic finite.
MAX_RPM = 1e6
MAX_RATE_RPM_PER_S = 1e6
MAX_PUBLISH_RATE_HZ = 1000.0
MAX_TIMEOUT_S = 86400.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='ramp', description=__doc__.split('\n\n')[0])
    speed = float_in_range(0.0, MAX_RPM, unit='r/min')
    p.add_argument('--rotor', choices=T.ROTORS, default='inner')
    p.add_argument('--namespace', metavar='NS', help=NAMESPACE_HELP)
    p.add_argument('--from-rpm', type=speed, help='start speed (default: the current speed)')
    p.add_argument('--to-rpm', type=speed, help='final speed, r/min')
    p.add_argument('--coast-down', action='store_true', help='ramp down to rest (--to-rpm 0)')
    p.add_argument('--rate-rpm-per-s', type=positive_float(MAX_RATE_RPM_PER_S, unit='r/min/s'),
                   default=100.0, help='ramp rate, r/min/s')
    p.add_argument('--profile', type=existing_file,
                   help='YAML list of ramp and dwell steps (instead of --to-rpm)')
    p.add_argument('--publish-rate', type=positive_float(MAX_PUBLISH_RATE_HZ, unit='Hz'),
                   default=50.0, help='setpoints per second with --wall-clock; how often the '
                                      'tool looks at the rig otherwise')
    p.add_argument('--wall-clock', action='store_true',
                   help='stream setpoints timed by the wall clock instead of having the rig run '
                        'the ramp on its own clock')
    p.add_argument('--timeout', type=positive_float(MAX_TIMEOUT_S, unit='s'), default=30.0,
                   help='wait for the rig, s')
    return p


def load_profile(path: str) -> list[dict[str, Any]]:
    """A profile file -> steps; every problem is one ProfileError line naming the file."""
    try:
        content = load_yaml_file(path, '--profile')
    except YamlFileError as exc:
        raise ProfileError(str(exc)) from None
    try:
        return parse_profile(content)
    except ProfileError as exc:
        raise ProfileError(f'--profile {path}: {exc}') from None


def steps_from_args(a: argparse.Namespace) -> list[dict[str, Any]]:
    if a.profile:
        return load_profile(a.profile)
    if a.coast_down:
        if a.to_rpm not in (None, 0.0):
            raise ProfileError('--coast-down goes to 0 r/min: leave out --to-rpm')
        a.to_rpm = 0.0
    if a.to_rpm is None:
        raise ProfileError('give --to-rpm, --coast-down or --profile')
    step = {'rotor': a.rotor, 'to_rpm': a.to_rpm, 'rate_rpm_per_s': a.rate_rpm_per_s}
    if a.from_rpm is not None:
        step['from_rpm'] = a.from_rpm
    return parse_profile([step])


def main(args: Sequence[str] | None = None) -> int:
    argv = namespaced_argv(args, 'ramp')
    a = build_parser().parse_args(plain_arguments(argv))   # rclpy's would raise on bad ones
    try:
        steps = steps_from_args(a)
    except ProfileError as exc:
        return usage_error('ramp', exc)

    def ramp(node: Ramp) -> int:
        if not node.wait_for_rig(a.timeout):
            raise RigError(f'no rig (setpoint and ramp subscribers, joint_states, /clock'
                           f'{"" if a.wall_clock else ", rig_info"}) within {a.timeout:g} s')
        node.run()
        node.spin_for(0.5)   # let the last reliable setpoints reach the rig
        node.get_logger().info('ramp done')
        return EXIT_OK

    return run_tool('ramp', argv, lambda: Ramp(steps, a.publish_rate, a.wall_clock), ramp,
                    errors=(RigError,), on_interrupt=Ramp.hold_here)


if __name__ == '__main__':
    sys.exit(main())
