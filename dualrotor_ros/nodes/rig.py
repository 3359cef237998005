"""rig: the dual-rotor model live on ROS 2, in real time (node `rig`).

    rig --ros-args --params-file config/rig.yaml [-p real_time_factor:=5.0] [-p scenario:=S1]

Publishes (relative names, SI units, REP 103):
  displacement          sensor_msgs/PointCloud2, one message per block (default 50 blocks/s):
                        height 1, width = samples, one little-endian FLOAT64 field per probe (m);
                        header.stamp = sim time of the block's first sample; the sample rate is
                        the parameter `simulation.sample_rate` (default 10 kHz, 20 kHz and more
                        work; 1/simulation.dt must be a whole multiple) and is in rig_info.
                        Blocks are contiguous: no sample missing or repeated, ever.
  acceleration          sensor_msgs/PointCloud2 with the stamps and sample count of displacement:
                        one little-endian FLOAT64 field per accelerometer (absolute acceleration
                        of each pedestal in X and Y, m/s^2: pedestal_1_x ... pedestal_4_y)
  displacement/preview  sensor_msgs/JointState at `preview_rate` (default 200 Hz), position in m
  inner/keyphasor, outer/keyphasor
                        sensor_msgs/TimeReference, one per turn, stamp = interpolated instant
  joint_states          sensor_msgs/JointState inner_rotor/outer_rotor: angle rad, speed rad/s
  /clock                rosgraph_msgs/Clock after each block (when `publish_clock`)
  diagnostics           diagnostic_msgs/DiagnosticArray at 1 Hz: achieved real-time factor,
                        the pacing account (wall_time_s: the rig's monotonic clock; sim_time_s;
                        slipped_s: sim seconds given up at slips since the start or reset;
                        lag_s: sim seconds behind the schedule now, 0 to one block when keeping
                        up), so that rtf x wall = sim + slipped + lag over any span without a
                        pause, reset or rate change; late blocks, slips, model health,
                        model_time_share (wall-clock share the stepping thread spent in the
                        model; flat out, 1 is the kernel's ceiling), peak contact loads, speeds,
                        setpoints and each rotor's acceleration in force
  rig_info              std_msgs/String (YAML, transient local): sample rate, probes, parameters;
                        republished whenever a parameter changes
  faults                std_msgs/String (YAML, transient local): the ground truth of the fault and
                        instrument state (model/faults.py FaultLog), at start-up and after
                        every runtime change of a fault/instrument parameter, each change with
                        the sim time it took effect (the start of the next block)
Subscribes: inner/speed_setpoint, outer/speed_setpoint (std_msgs/Float64, rad/s): the target,
            approached at drive.max_acceleration.
            inner/speed_ramp, outer/speed_ramp (std_msgs/Float64MultiArray, data = [target
            rad/s, rate rad/s^2]): a linear ramp to the target at that rate, stepped by the
            model on the sim clock (from the next block on), so it is exact whatever the host
            or DDS do; the rate holds until the next plain setpoint. Refused with a warning: not
            two values, a target outside [0, drive.max_speed], a rate outside
            (0, drive.max_acceleration].
Services: ~/reset (std_srvs/Trigger: t = 0, configured initial state, also after a divergence),
          ~/pause (std_srvs/SetBool: true pauses, false resumes; the sample stream stays
          contiguous).
Parameters: every model parameter under its dotted name (`bearing_3.clearance`, ...; read-only
unless it may change on a running rig), `scenario`, `real_time_factor` (0 = as fast as possible),
`publish_rate`, `preview_rate`, `publish_clock`.

Parameter `wait_for_subscribers` (default false): hold at t = 0 until a subscriber to
`displacement` is matched, so a recorder started with the rig gets the first block.

Timing: the model steps on a thread of its own against a monotonic deadline counted in samples
from a wall-clock anchor (dualrotor_ros/nodes/pacing.py), so it neither drifts nor bunches. When the
machine cannot keep up the rig catches up for a while (no sleep between blocks), then slips
(re-anchors: sim time falls behind wall time) and says so; it never drops or repeats samples.
The messages are CDR templates patched in place (dualrotor_ros/contract/streams.py), serialised and
published as bytes by a third thread, in block order, while the stepping thread computes the
next block (the kernel releases the GIL): flat out, the stepping thread does little but
physics. The executor (another thread) only serves setpoints, services, parameters and the 1 Hz
diagnostics, blocking until one of them has work.
"""
from __future__ import annotations

# First, before rclpy and numpy: a quiet Ctrl-C while the imports run (launch_guard.py).
from dualrotor_ros.nodes import launch_guard  # noqa: F401
import contextlib
import gc
import math
import queue
import sys
import threading
import time
from collections.abc import Iterator, Sequence

from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, QoSOfferedIncompatibleQoSInfo
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from dualrotor_ros.contract import streams as S
from dualrotor_ros.contract import topics as T
from dualrotor_ros.model.faults import FaultLog
from dualrotor_ros.model import PARAMETER_SPECS, ParameterError, SimulationDiverged, Simulator
from dualrotor_ros.model.simulator import Block
from dualrotor_ros.model.statics import StaticSolveError
from dualrotor_ros.nodes.lifecycle import name_native_thread, run_node
from dualrotor_ros.nodes.rig_diagnostics import RigDiagnostics
from dualrotor_ros.nodes.rig_parameters import declare_parameters, model_from
from dualrotor_ros.nodes.pacing import Pacer
from dualrotor_ros.contract.units import RPM_PER_RAD_S

MAX_LAG_S = 0.5          # backlog the rig catches up; beyond it, it slips
# Blocks computed but not yet published: one being published and one waiting keeps both
# threads busy flat out; more would only let the model run ahead of its subscribers.
OUTBOX_BLOCKS = 2
WARN_INTERVAL_S = 5.0    # at most one "cannot keep up" log line per interval
SUBSCRIBER_POLL_S = 0.05


class Rig(Node):

    def __init__(self):
        super().__init__('rig')
        cfg = declare_parameters(self)
        self.scenario = cfg.scenario
        self.publish_clock = cfg.publish_clock
        self.wait_for_subscribers = cfg.wait_for_subscribers
        params, self.sim = model_from(cfg, self.get_logger())
        publish_rate, rtf = cfg.publish_rate, cfg.rtf
        self.builder = S.StreamBuilder(self.sim.probe_names, params['simulation.sample_rate'],
                                       publish_rate, cfg.preview_rate,
                                       self.sim.accelerometer_names)
        if self.builder.block_samples > self.sim.max_block_samples:
            self.sim = Simulator(params, max_block_samples=self.builder.block_samples)
        self.pacer = Pacer(self.builder.block_samples, self.builder.sample_rate, rtf,
                           max_lag_s=MAX_LAG_S)
        self.lock = threading.Lock()     # the simulator and the stepping state
        self.control_waiting = 0         # executor callbacks waiting for the lock
        self.wake = threading.Event()    # the stepping thread re-reads its state
        self.paused = False
        self.stopping = False
        self.diverged = None
        self.ramp_rates = [None, None]   # per rotor: rad/s^2 of a ramp request in force
        self.stepper = None
        self.sender = None
        self.diagnostics = RigDiagnostics(self)   # its window counts from the first block
        self.outbox = queue.Queue(maxsize=OUTBOX_BLOCKS)   # (Block copy, publish /clock)
        self.first_block = self.advance()
        self.create_streams(publish_rate)
        self.fault_log = FaultLog(params, self.scenario)
        self.create_inputs()
        self.reset_counters()
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.publish_info()
        self.publish_faults()
        w = self.sim.speeds * RPM_PER_RAD_S
        self.get_logger().info(
            f'scenario {self.scenario}: {self.builder.sample_rate:g} Hz, '
            f'{self.builder.block_samples} samples per block, probes '
            f'{", ".join(self.sim.probe_names)}; speeds {w[0]:.0f}/{w[1]:.0f} r/min; '
            f'real-time factor {rtf:g}' + (' (as fast as possible)' if not rtf else ''))

    def create_streams(self, publish_rate: float) -> None:
        """The publishers: the sample streams, keyphasors and /clock; rig_info and faults."""
        events = QoSProfile(depth=100)   # several per block: keep a burst for a slow reader
        # A reliable keep-last writer drops its oldest unacknowledged sample when the history is
        # full: 2 s of blocks lets a reader (the recorder) stall that long without a gap.
        blocks = QoSProfile(depth=min(int(2 * publish_rate) + 10, 1000))
        # No default QoS event handlers on the streams: each is a waitable the executor wakes
        # for. Only displacement keeps a warning for a subscriber asking incompatible QoS.
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        warn = PublisherEventCallbacks(incompatible_qos=self.on_incompatible_qos,
                                       use_default_callbacks=False)
        self.publishers_by_topic = {
            T.DISPLACEMENT: self.create_publisher(PointCloud2, T.DISPLACEMENT, blocks,
                                                  event_callbacks=warn),
            T.ACCELERATION: self.create_publisher(PointCloud2, T.ACCELERATION, blocks,
                                                  event_callbacks=quiet),
            T.DISPLACEMENT_PREVIEW: self.create_publisher(
                JointState, T.DISPLACEMENT_PREVIEW, events, event_callbacks=quiet),
            T.JOINT_STATES: self.create_publisher(JointState, T.JOINT_STATES, events,
                                                  event_callbacks=quiet),
            T.CLOCK: self.create_publisher(ClockMsg, T.CLOCK, QoSProfile(depth=10),
                                           event_callbacks=quiet),
        }
        for rotor in T.ROTORS:
            self.publishers_by_topic[T.KEYPHASOR[rotor]] = self.create_publisher(
                TimeReference, T.KEYPHASOR[rotor], events, event_callbacks=quiet)
        self.pub_displacement = self.publishers_by_topic[T.DISPLACEMENT]
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.pub_info = self.create_publisher(String, T.RIG_INFO, latched)
        self.pub_faults = self.create_publisher(String, T.FAULTS, latched)

    def create_inputs(self) -> None:
        """Speed setpoints and ramps per rotor, ~/reset and ~/pause."""
        for rotor in T.ROTORS:
            self.create_subscription(Float64, T.SPEED_SETPOINT[rotor],
                                     lambda msg, r=rotor: self.on_setpoint(r, msg), 10)
            self.create_subscription(Float64MultiArray, T.SPEED_RAMP[rotor],
                                     lambda msg, r=rotor: self.on_ramp(r, msg), 10)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_service(SetBool, '~/pause', self.on_pause)

    @property
    def rtf(self) -> float:
        return self.pacer.rtf

    def on_incompatible_qos(self, event: QoSOfferedIncompatibleQoSInfo) -> None:
        self.get_logger().warn(f'a subscriber to {T.DISPLACEMENT} asks for QoS this publisher '
                               f'does not offer (policy {event.last_policy_kind})')

    # -- life cycle (dualrotor_ros.nodes.lifecycle) ----------------------------------------
    def start(self, stop: threading.Event) -> None:
        self.sender = threading.Thread(target=self.send_loop, name='rig-publishing',
                                       daemon=True)
        self.sender.start()
        self.stepper = threading.Thread(target=self.step_loop, name='rig-stepping',
                                        daemon=True)
        self.stepper.start()

    def close(self) -> None:
        """No block after this returns (shutdown); the blocks computed are all published."""
        self.stopping = True
        self.wake.set()
        if self.stepper is not None:
            self.stepper.join(timeout=10.0)
        if self.sender is not None:
            self.outbox.put(None)
            self.sender.join(timeout=10.0)

    # -- stepping (its own thread) ---------------------------------------------------------
    def reset_counters(self) -> None:
        self.pacer.reset_counters()
        self.diagnostics.reset(self.sim.sample_index)
        self.last_warning = -math.inf

    def hold_for_subscribers(self) -> None:
        self.get_logger().info(f'wait_for_subscribers: holding at t = 0 until a subscriber to '
                               f'{T.DISPLACEMENT} is matched')
        while not self.stopping and self.pub_displacement.get_subscription_count() == 0:
            self.wake.clear()
            self.wake.wait(SUBSCRIBER_POLL_S)
        if not self.stopping:
            self.get_logger().info(f'{T.DISPLACEMENT} has a subscriber: starting')

    def step_loop(self) -> None:
        """Advance and publish every block when it is due; sleep (woken early by pause,
        resume, reset, a rate change or shutdown) when none is."""
        name_native_thread()
        if self.wait_for_subscribers:
            self.hold_for_subscribers()
        while True:
            self.wake.clear()
            catching_up = False
            with self.lock:
                if self.stopping:
                    return
                if self.paused or self.diverged is not None:
                    wait = None
                elif not self.pacer.anchored:
                    # The schedule starts with the first block.
                    block, self.first_block = self.first_block, None
                    self.publish_block(block if block is not None else self.advance())
                    self.pacer.anchor(self.sim.sample_index)
                    self.diagnostics.open_window()
                    wait = 0.0
                else:
                    decision = self.pacer.next(self.sim.sample_index)
                    wait = decision.wait_s
                    if wait <= 0:
                        if decision.slipped_s:
                            self.report_slip(decision.slipped_s)
                        self.advance_and_publish()
                        catching_up = decision.catching_up
            if wait is None:
                self.wake.wait()
            elif wait > 0:
                self.wake.wait(wait)
            elif catching_up and self.control_waiting:
                # threading.Lock is not fair: without a yield, a rig catching up re-takes the
                # lock block after block and a setpoint or service waits until it caught up.
                time.sleep(0)

    def report_slip(self, lag_s: float) -> None:
        """Too far behind: sim time falls behind wall time (no sample is dropped)."""
        now = time.monotonic()
        if now - self.last_warning > WARN_INTERVAL_S:
            self.last_warning = now
            self.get_logger().warn(
                f'cannot keep up with real-time factor {self.rtf:g}: {lag_s:.3f} s behind, '
                f'slipping (sim time falls behind wall time; {self.pacer.slipped_s:.3f} s '
                f'so far)')

    def advance_and_publish(self) -> None:
        """One block under the lock: model, then every stream of it, in that order."""
        self.publish_block(self.advance())

    def advance(self) -> Block | None:
        """The next block, or None if the model diverged (reported once)."""
        try:
            t0 = time.perf_counter()
            block = self.sim.advance(self.builder.block_samples)
            self.diagnostics.model_s += time.perf_counter() - t0
            return block
        except SimulationDiverged as exc:
            self.diverged = exc
            self.get_logger().error(f'{exc}; nothing is published until ~/reset')
            return None

    def publish_block(self, block: Block | None) -> None:
        """Queue a copy of the block (the simulator's arrays are overwritten by the next
        advance) for the publishing thread; waits while the outbox is full."""
        if block is None:
            return
        self.diagnostics.add_block(block)
        self.outbox.put((block.detached(), self.publish_clock))

    def send_loop(self) -> None:
        """The publishing thread: every queued block serialised (the builder's templates are
        this thread's alone) and published, in order, until None."""
        name_native_thread()
        publishers = self.publishers_by_topic
        while True:
            item = self.outbox.get()
            try:
                if item is None:
                    return
                block, clock = item
                for topic, _, data in self.builder.messages(block, clock=clock):
                    publishers[topic].publish(data)
            except Exception as exc:   # noqa: BLE001 - the thread must keep draining
                # Only seen at shutdown (the context goes first); a dead publishing thread
                # would leave the stepping thread blocked on a full outbox.
                if not self.stopping:
                    self.get_logger().error(f'publishing a block failed: {exc}')
            finally:
                self.outbox.task_done()

    def flush(self) -> None:
        """Wait until every block computed so far is published (under the lock: a service's
        answer then follows the blocks before it, as when the stepping thread published)."""
        if self.sender is not None and self.sender.is_alive():
            self.outbox.join()

    # -- inputs (executor thread) ----------------------------------------------------------
    @contextlib.contextmanager
    def control(self) -> Iterator[None]:
        """The lock, for the executor's callbacks: flags the wait, so that a stepping thread
        that is catching up (or flat out) yields to it, and only then."""
        self.control_waiting += 1
        try:
            with self.lock:
                yield
        finally:
            self.control_waiting -= 1

    def on_setpoint(self, rotor: str, msg: Float64) -> None:
        with self.control():
            try:
                # Back to the drive's limit after a ramp request.
                self.sim.set_speed_setpoint(rotor, msg.data,
                                            accel=self.sim.params['drive.max_acceleration'])
                self.ramp_rates[T.ROTORS.index(rotor)] = None
            except ParameterError as exc:
                w = self.sim.setpoints[T.ROTORS.index(rotor)]
                self.get_logger().warn(f'{exc}; keeping {w:.6g} rad/s')

    def on_ramp(self, rotor: str, msg: Float64MultiArray) -> None:
        r = T.ROTORS.index(rotor)
        with self.control():
            w = self.sim.setpoints[r]
            try:
                values = list(msg.data)
                if len(values) != 2:
                    raise ParameterError(f'{T.SPEED_RAMP[rotor]} needs data = [target rad/s, '
                                         f'rate rad/s^2], got {len(values)} values')
                target, rate = values
                if self.ramp_rates[r] == rate and w == target:
                    return   # a resent request: already in force
                limit = self.sim.params['drive.max_acceleration']
                if not (math.isfinite(rate) and 0.0 < rate <= limit):
                    raise ParameterError(f'{rotor} ramp rate {rate!r} rad/s^2 refused: it must '
                                         f'be within (0, {limit:g}] rad/s^2 '
                                         f'(drive.max_acceleration)')
                self.sim.set_speed_setpoint(rotor, target, accel=rate)
                self.ramp_rates[r] = rate
            except ParameterError as exc:
                self.get_logger().warn(f'{exc}; keeping {w:.6g} rad/s')
                return
            speed = self.sim.speeds[r]
        self.get_logger().info(f'{rotor} ramp: {speed:.6g} -> {target:.6g} rad/s at '
                               f'{rate:.6g} rad/s^2 from t = {self.sim.time:.6f} s')

    def restore_ramps(self) -> None:
        """Re-apply the ramp rates in force (a parameter update resets every rotor's rate to
        drive.max_acceleration), under the lock."""
        for r, rotor in enumerate(T.ROTORS):
            if self.ramp_rates[r] is not None:
                try:
                    self.sim.set_speed_setpoint(rotor, self.sim.setpoints[r],
                                                accel=self.ramp_rates[r])
                except ParameterError:   # e.g. the outer rotor now follows a speed ratio
                    self.ramp_rates[r] = None

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self.control():
            self.flush()
            self.sim.reset()
            self.ramp_rates = [None, None]
            self.first_block = None
            self.diverged = None
            self.reset_counters()
            if self.pacer.anchored:
                self.pacer.anchor(self.sim.sample_index)
            w = self.sim.speeds * RPM_PER_RAD_S
        self.wake.set()
        response.success = True
        response.message = (f'reset to t = 0, speeds {w[0]:.0f}/{w[1]:.0f} r/min'
                            + (' (still paused)' if self.paused else ''))
        self.get_logger().info(response.message)
        return response

    def on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self.control():
            self.flush()
            if self.paused and not request.data:
                # Resume from the same sample: no catch-up burst, no gap.
                if self.pacer.anchored:
                    self.pacer.anchor(self.sim.sample_index)
                self.diagnostics.open_window()
            self.paused = bool(request.data)
            t = self.sim.time
        self.wake.set()
        response.success = True
        response.message = f"{'paused' if self.paused else 'running'} at t = {t:.6f} s"
        self.get_logger().info(response.message)
        return response

    def on_set_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        model = {p.name: p.value for p in params if p.name in PARAMETER_SPECS}
        rtf = next((p.value for p in params if p.name == 'real_time_factor'), None)
        if rtf is not None and not math.isfinite(rtf):
            return SetParametersResult(successful=False, reason='real_time_factor must be finite')
        with self.control():
            faults = []
            if model:
                try:
                    self.sim.update_parameters(model)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                self.restore_ramps()
                # In effect from the next block on, which starts at the current sim time.
                faults = self.fault_log.record(model, self.sim.time)
            for p in params:
                if p.name == 'publish_clock':
                    self.publish_clock = p.value
            if rtf is not None and rtf != self.rtf:
                self.pacer.set_rate(float(rtf), self.sim.sample_index)
                self.diagnostics.open_window(self.sim.sample_index)
        self.wake.set()
        if model:
            self.publish_info()
            self.get_logger().info('parameters changed: ' + ', '.join(
                f'{k} = {v!r}' for k, v in model.items()))
        if faults:
            self.publish_faults()
        return SetParametersResult(successful=True)

    # -- status ----------------------------------------------------------------------------
    def publish_info(self) -> None:
        with self.control():
            text = S.rig_info_text(self.sim, self.builder, self.scenario)
        self.pub_info.publish(S.string_message(text))

    def publish_faults(self) -> None:
        with self.control():
            text = self.fault_log.text()
        self.pub_faults.publish(S.string_message(text))


def start(node: Rig, stop: threading.Event) -> None:
    # Everything loaded so far out of the collector's reach: a full collection over it stalls
    # the stream.
    gc.collect()
    gc.freeze()
    node.start(stop)


def main(args: Sequence[str] | None = None) -> int:
    from dualrotor_ros.tools.fleet import namespaced_argv  # the clock follows the namespace
    return run_node('rig', Rig, namespaced_argv(args, 'rig'),
                    errors=(ParameterError, S.StreamConfigError, StaticSolveError),
                    on_start=start)


if __name__ == '__main__':
    sys.exit(main())
