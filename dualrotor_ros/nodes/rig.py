"""rig: the dual-rotor model live on ROS 2, in real time (node `rig`).

    rig --ros-args --params-file config/rig.yaml [-p real_time_factor:=5.0] [-p scenario:=S1]

Publishes (relative names, SI units, REP 103):
  displacement          sensor_msgs/PointCloud2, one message per block (default 50 blocks/s):
                        height 1, width = samples, one little-endian FLOAT64 field per probe (m);
                        header.stamp = sim time of the block's first sample; the sample rate is
                        the parameter `simulation.sample_rate` (default 10 kHz, 20 kHz and more
                        work; 1/simulation.dt must be a whole multiple) and is in rig_info.
                        Blocks are contiguous: no sample missing or repeated, ever.
  displacement/preview  sensor_msgs/JointState at `preview_rate` (default 200 Hz), position in m
  inner/keyphasor, outer/keyphasor
                        sensor_msgs/TimeReference, one per turn, stamp = interpolated instant
  joint_states          sensor_msgs/JointState inner_rotor/outer_rotor: angle rad, speed rad/s
  /clock                rosgraph_msgs/Clock after each block (when `publish_clock`)
  diagnostics           diagnostic_msgs/DiagnosticArray at 1 Hz: achieved real-time factor, lag,
                        late blocks, slips, model health, peak contact loads, speeds, setpoints
  rig_info              std_msgs/String (YAML, transient local): sample rate, probes, parameters;
                        republished whenever a parameter changes
Subscribes: inner/speed_setpoint, outer/speed_setpoint (std_msgs/Float64, rad/s).
Services: ~/reset (std_srvs/Trigger: t = 0, configured initial state, also after a divergence),
          ~/pause (std_srvs/SetBool: true pauses, false resumes; the sample stream stays
          contiguous).
Parameters: every model parameter under its dotted name (`bearing_3.clearance`, ...; read-only
unless it may change on a running rig), `scenario`, `real_time_factor` (0 = as fast as possible),
`publish_rate`, `preview_rate`, `publish_clock`.

Timing: a steady-clock timer advances the model by whole blocks against a wall-clock anchor
counted in samples, so it neither drifts nor bunches. When the machine cannot keep up the rig
catches up for a while, then slips (re-anchors: sim time falls behind wall time) and says so;
it never drops or repeats samples.
"""
import array
import gc
import importlib
import math
import signal
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from dualrotor_ros import streams as S
from dualrotor_ros import topics as T
from dualrotor_ros.model import (PARAMETER_SPECS, ModelParameters, ParameterError,
                                 SimulationDiverged, Simulator, load_parameters)

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
MIN_TICK_S = 0.01        # fastest stepping timer: above real time several blocks go per tick
MAX_LAG_S = 0.5          # backlog the rig catches up; beyond it, it slips
AFAP_BUDGET_S = 0.05     # stepping time per tick in as-fast-as-possible mode
WARN_INTERVAL_S = 5.0    # at most one "cannot keep up" log line per interval


# -- message content (dicts from dualrotor_ros.streams) -> rclpy messages ---------------------
_ELEMENT_CLASSES = {}


def _element_class(msg, field):
    """Message class of the elements of a sequence-of-messages field (cached)."""
    key = (type(msg), field)
    if key not in _ELEMENT_CLASSES:
        slot = type(msg).SLOT_TYPES[list(msg.get_fields_and_field_types()).index(field)]
        value_type = slot.value_type
        module = importlib.import_module('.'.join(value_type.namespaces))
        _ELEMENT_CLASSES[key] = getattr(module, value_type.name)
    return _ELEMENT_CLASSES[key]


def fill(msg, content):
    """Write a dict in the ROS field layout into msg (nested messages in place); returns msg."""
    for name, value in content.items():
        if type(value) is dict:
            fill(getattr(msg, name), value)
        elif type(value) is list and value and type(value[0]) is dict:
            element = _element_class(msg, name)
            setattr(msg, name, [fill(element(), v) for v in value])
        elif type(value) is bytes:
            setattr(msg, name, array.array('B', value))   # a memcpy, not a per-byte check
        else:
            setattr(msg, name, value)
    return msg


def to_message(cls, content):
    return fill(cls(), content)


# -- parameters ------------------------------------------------------------------------------
def model_descriptor(spec):
    low = '[' if spec.low_inclusive else '('
    text = f'{spec.description} [{spec.unit}], allowed {low}{spec.low:g}, {spec.high:g}]'
    if spec.choices:
        text += ', one of ' + ' or '.join(f'{c:.12g}' for c in spec.choices)
    if not spec.runtime:
        text += '; read-only on a running rig (set it at start)'
    if spec.integer:
        rng = {'integer_range': [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                              step=1)]}
    else:
        rng = {'floating_point_range': [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]}
    return ParameterDescriptor(description=text, read_only=not spec.runtime, **rng)


def node_descriptor(text, low=None, high=None, read_only=True):
    rng = {}
    if low is not None:
        rng['floating_point_range'] = [FloatingPointRange(from_value=low, to_value=high,
                                                          step=0.0)]
    return ParameterDescriptor(description=text, read_only=read_only, **rng)


class Rig(Node):

    def __init__(self):
        super().__init__('rig')
        self.scenario = self.declare_parameter('scenario', 'S2', node_descriptor(
            'model scenario of config/scenarios.yaml the parameters start from')).value
        base = load_parameters(self.scenario)
        values = {}
        for name, spec in PARAMETER_SPECS.items():
            default = int(base[name]) if spec.integer else float(base[name])
            values[name] = self.declare_parameter(name, default, model_descriptor(spec)).value
        self.rtf = self.declare_parameter('real_time_factor', 1.0, node_descriptor(
            'sim seconds per wall second; 0 runs as fast as possible', 0.0, 1000.0,
            read_only=False)).value
        publish_rate = self.declare_parameter('publish_rate', 50.0, node_descriptor(
            'displacement blocks per sim second [Hz]; must divide the sample rate',
            0.1, 10000.0)).value
        preview_rate = self.declare_parameter('preview_rate', 200.0, node_descriptor(
            'displacement/preview and joint_states rate [Hz]; must divide the sample rate',
            0.1, 100000.0)).value
        self.publish_clock = self.declare_parameter('publish_clock', True, ParameterDescriptor(
            description='publish /clock after each block (for use_sim_time nodes)')).value

        self.sim = Simulator(ModelParameters(values, scenario=self.scenario))
        self.builder = S.StreamBuilder(self.sim.probe_names, self.sim.params[
            'simulation.sample_rate'], publish_rate, preview_rate)
        if self.builder.block_samples > self.sim.max_block_samples:
            raise S.StreamConfigError(
                f'{self.builder.block_samples} samples per block is more than the '
                f'{self.sim.max_block_samples} the model steps at once: raise publish_rate')
        self.lock = threading.Lock()     # the simulator and the stepping state
        self.paused = False
        self.stopping = False
        self.diverged = None

        reliable = QoSProfile(depth=10)
        events = QoSProfile(depth=100)   # several per block: keep a burst for a slow reader
        # A reliable keep-last writer drops its oldest unacknowledged sample when the history is
        # full: 2 s of blocks lets a reader (the recorder) stall that long without a gap.
        blocks = QoSProfile(depth=min(int(2 * publish_rate) + 10, 1000))
        self.pub_displacement = self.create_publisher(PointCloud2, T.DISPLACEMENT, blocks)
        self.pub_preview = self.create_publisher(JointState, T.DISPLACEMENT_PREVIEW, events)
        self.pub_joints = self.create_publisher(JointState, T.JOINT_STATES, events)
        self.pub_keyphasor = {r: self.create_publisher(TimeReference, T.KEYPHASOR[r], events)
                              for r in T.ROTORS}
        self.pub_clock = self.create_publisher(ClockMsg, T.CLOCK, reliable)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, T.DIAGNOSTICS, reliable)
        self.messages = {'clock': ClockMsg(), 'displacement': PointCloud2(),
                         'preview': JointState(), 'joints': JointState(),
                         'keyphasor': TimeReference()}
        self.pub_info = self.create_publisher(String, T.RIG_INFO, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE))

        # Stepping has a group of its own, so services, setpoints and parameter changes
        # (other threads of the MultiThreadedExecutor) never delay it beyond one block.
        stepping = MutuallyExclusiveCallbackGroup()
        control = MutuallyExclusiveCallbackGroup()
        for rotor in T.ROTORS:
            self.create_subscription(Float64, T.SPEED_SETPOINT[rotor],
                                     lambda msg, r=rotor: self.on_setpoint(r, msg),
                                     10, callback_group=control)
        self.create_service(Trigger, '~/reset', self.on_reset, callback_group=control)
        self.create_service(SetBool, '~/pause', self.on_pause, callback_group=control)
        steady = Clock(clock_type=ClockType.STEADY_TIME)   # wall time, whatever use_sim_time
        self.create_timer(1.0, self.publish_diagnostics, callback_group=control, clock=steady)
        self.step_timer = self.create_timer(self.tick_period(), self.step,
                                            callback_group=stepping, clock=steady)
        self.anchor_wall = None    # the schedule starts at the first tick
        self.reset_counters()
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.publish_info()
        w = self.sim.speeds * RPM_PER_RAD_S
        self.get_logger().info(
            f'scenario {self.scenario}: {self.builder.sample_rate:g} Hz, '
            f'{self.builder.block_samples} samples per block, probes '
            f'{", ".join(self.sim.probe_names)}; speeds {w[0]:.0f}/{w[1]:.0f} r/min; '
            f'real-time factor {self.rtf:g}' + (' (as fast as possible)' if not self.rtf else ''))

    # -- timing ----------------------------------------------------------------------------
    def block_wall_period(self):
        return self.builder.block_samples / (self.builder.sample_rate * self.rtf)

    def tick_period(self):
        return max(self.block_wall_period(), MIN_TICK_S) if self.rtf > 0 else MIN_TICK_S

    def anchor(self):
        """Restart the wall-clock schedule at the current sample (start, resume, slip, reset).

        The schedule is set half a tick ahead of the timer's next call, so timer jitter up to
        half a tick neither delays a block to the following tick nor bunches two."""
        now = time.monotonic()
        if self.rtf > 0:
            next_tick = now + max(self.step_timer.time_until_next_call() or 0, 0) * 1e-9
            self.anchor_wall = next_tick - self.block_wall_period() - 0.5 * self.tick_period()
        else:
            self.anchor_wall = now
        self.anchor_sample = self.sim.sample_index

    def reset_counters(self):
        self.late_blocks = 0
        self.slips = 0
        self.window_slips = 0
        self.slipped_s = 0.0
        self.lag_s = 0.0
        self.window_wall = time.monotonic()
        self.window_sample = self.sim.sample_index
        self.peak_load = [0.0] * 4
        self.last_warning = -math.inf

    def step(self):
        """Timer: advance and publish every block due by now on the wall-clock schedule."""
        start = time.monotonic()
        budget = AFAP_BUDGET_S if self.rtf == 0 else MAX_LAG_S
        while time.monotonic() - start < budget:
            with self.lock:
                if self.paused or self.stopping or self.diverged is not None:
                    return
                if self.anchor_wall is None:
                    # The first block loads the compiled kernel: start the schedule after it.
                    self.advance_and_publish()
                    self.anchor()
                    return
                if self.rtf > 0:
                    done = ((self.sim.sample_index - self.anchor_sample)
                            // self.builder.block_samples)
                    due = self.anchor_wall + (done + 1) * self.block_wall_period()
                    now = time.monotonic()
                    if now < due:
                        self.lag_s = 0.0
                        return
                    self.lag_s = now - due
                    if self.lag_s > MAX_LAG_S:
                        self.slip(now)
                        continue
                    if self.lag_s > self.block_wall_period():
                        self.late_blocks += 1
                self.advance_and_publish()
            # threading.Lock is not fair: without a yield, a rig catching up re-takes the lock
            # block after block and a setpoint or service waits until it has caught up.
            time.sleep(0)

    def slip(self, now):
        """Too far behind: let sim time fall behind wall time (no sample is dropped)."""
        self.slips += 1
        self.slipped_s += self.lag_s
        if now - self.last_warning > WARN_INTERVAL_S:
            self.last_warning = now
            self.get_logger().warn(
                f'cannot keep up with real-time factor {self.rtf:g}: {self.lag_s:.3f} s behind, '
                f'slipping (sim time falls behind wall time; {self.slipped_s:.3f} s so far)')
        self.lag_s = 0.0
        self.anchor()

    def advance_and_publish(self):
        """One block under the lock: model, then every stream of it, in that order."""
        try:
            block = self.sim.advance(self.builder.block_samples)
        except SimulationDiverged as exc:
            self.diverged = exc
            self.get_logger().error(f'{exc}; nothing is published until ~/reset')
            return
        loads = block.contact_load.max(axis=0)
        self.peak_load = [max(a, float(b)) for a, b in zip(self.peak_load, loads)]
        out = self.builder.streams(block)
        b, m = self.builder, self.messages
        # publish() serialises at once, so each stream refills one message object.
        if self.publish_clock:
            self.pub_clock.publish(fill(m['clock'], S.clock_dict(out.end_ns)))
        self.pub_displacement.publish(fill(m['displacement'], b.displacement_dict(
            out.displacement_stamp_ns, out.displacement)))
        for ns, values in out.preview:
            self.pub_preview.publish(fill(m['preview'], b.preview_dict(ns, values)))
        for ns, angles, speeds in out.joint_states:
            self.pub_joints.publish(fill(m['joints'], S.joint_state_dict(ns, angles, speeds)))
        for rotor in T.ROTORS:
            for ns in out.keyphasor[rotor]:
                self.pub_keyphasor[rotor].publish(
                    fill(m['keyphasor'], S.keyphasor_dict(rotor, ns)))

    def stop(self):
        """No block after this returns (shutdown)."""
        with self.lock:
            self.stopping = True

    # -- inputs ----------------------------------------------------------------------------
    def on_setpoint(self, rotor, msg):
        with self.lock:
            try:
                self.sim.set_speed_setpoint(rotor, msg.data)
            except ParameterError as exc:
                w = self.sim.setpoints[T.ROTORS.index(rotor)]
                self.get_logger().warn(f'{exc}; keeping {w:.6g} rad/s')

    def on_reset(self, request, response):
        with self.lock:
            self.sim.reset()
            self.diverged = None
            self.reset_counters()
            self.anchor()
            w = self.sim.speeds * RPM_PER_RAD_S
        response.success = True
        response.message = (f'reset to t = 0, speeds {w[0]:.0f}/{w[1]:.0f} r/min'
                            + (' (still paused)' if self.paused else ''))
        self.get_logger().info(response.message)
        return response

    def on_pause(self, request, response):
        with self.lock:
            if self.paused and not request.data:
                self.anchor()   # resume from the same sample: no catch-up burst, no gap
                self.window_wall = time.monotonic()
            self.paused = bool(request.data)
            t = self.sim.time
        response.success = True
        response.message = f"{'paused' if self.paused else 'running'} at t = {t:.6f} s"
        self.get_logger().info(response.message)
        return response

    def on_set_parameters(self, params):
        model = {p.name: p.value for p in params if p.name in PARAMETER_SPECS}
        rtf = next((p.value for p in params if p.name == 'real_time_factor'), None)
        if rtf is not None and not math.isfinite(rtf):
            return SetParametersResult(successful=False, reason='real_time_factor must be finite')
        with self.lock:
            if model:
                try:
                    self.sim.update_parameters(model)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            for p in params:
                if p.name == 'publish_clock':
                    self.publish_clock = p.value
            if rtf is not None and rtf != self.rtf:
                self.rtf = float(rtf)
                self.step_timer.timer_period_ns = int(self.tick_period() * 1e9)
                self.anchor()
                self.window_wall, self.window_sample = time.monotonic(), self.sim.sample_index
        if model:
            self.publish_info()
            self.get_logger().info('parameters changed: ' + ', '.join(
                f'{k} = {v!r}' for k, v in model.items()))
        return SetParametersResult(successful=True)

    # -- status ----------------------------------------------------------------------------
    def publish_info(self):
        with self.lock:
            text = S.rig_info_text(self.sim, self.builder, self.scenario)
        self.pub_info.publish(String(data=text))

    def publish_diagnostics(self):
        with self.lock:
            now = time.monotonic()
            sim_s = (self.sim.sample_index - self.window_sample) / self.builder.sample_rate
            achieved = sim_s / (now - self.window_wall) if now > self.window_wall else 0.0
            self.window_wall, self.window_sample = now, self.sim.sample_index
            speeds, setpoints = self.sim.speeds, self.sim.setpoints
            peak, self.peak_load = self.peak_load, [0.0] * 4
            window_slips, self.window_slips = self.window_slips, self.slips
            if self.diverged is not None:
                level, message = DiagnosticStatus.ERROR, f'diverged: {self.diverged}; call ~/reset'
            elif self.paused:
                level, message = DiagnosticStatus.OK, 'paused'
            elif self.slips > window_slips or (
                    self.rtf > 0 and self.lag_s > self.block_wall_period()):
                level, message = DiagnosticStatus.WARN, (
                    f'cannot keep up with real-time factor {self.rtf:g}: {self.lag_s:.3f} s '
                    f'behind, {self.slipped_s:.3f} s slipped so far')
            else:
                level, message = DiagnosticStatus.OK, 'running'
            values = {
                'model': 'diverged' if self.diverged is not None else 'ok',
                'paused': str(self.paused).lower(),
                'sim_time_s': f'{self.sim.time:.6f}',
                'real_time_factor_target': f'{self.rtf:g}',
                'real_time_factor_achieved': f'{achieved:.4f}',
                'lag_s': f'{self.lag_s:.6f}',
                'slipped_s': f'{self.slipped_s:.6f}',
                'slips': str(self.slips),
                'late_blocks': str(self.late_blocks),
            }
            for i, load in enumerate(peak):
                values[f'bearing_{i + 1}_peak_contact_load_N'] = f'{load:.6g}'
            for r, rotor in enumerate(T.ROTORS):
                values[f'{rotor}_speed_rad_s'] = f'{speeds[r]:.6f}'
                values[f'{rotor}_speed_rpm'] = f'{speeds[r] * RPM_PER_RAD_S:.3f}'
                values[f'{rotor}_setpoint_rad_s'] = f'{setpoints[r]:.6f}'
            stamp_ns = self.sim.sample_index * self.builder.sample_period_ns
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                                  message=message, hardware_id='dualrotor_rig',
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header = to_message(type(msg.header), S.header_dict(stamp_ns, ''))
        self.pub_diagnostics.publish(msg)


def main(args=None):
    # Own signal handling: SIGINT/SIGTERM end the spin loop, then everything shuts down in
    # order (with rclpy's handlers a KeyboardInterrupt can land in the middle of the cleanup).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        node = Rig()
    except (ParameterError, S.StreamConfigError, InvalidParameterTypeException,
            InvalidParameterValueException) as exc:
        hint = ('; ROS parameters are typed: write floats with a decimal point (5.0, not 5)'
                if isinstance(exc, InvalidParameterTypeException) else '')
        print(f'rig: error: {exc}{hint}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    # Move everything loaded so far (numba, numpy, rclpy: ~10^5 objects) out of the collector's
    # reach: a full collection over them stalled the stream for a few hundred ms.
    gc.collect()
    gc.freeze()
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.stop()
        # rclpy 7.1's Executor.shutdown() does not wait for running callbacks: wait for the
        # pool's tasks so that none touches the node or the executor while they go away.
        deadline = time.monotonic() + 2.0
        while any(not task.done() for task in executor._futures) and time.monotonic() < deadline:
            time.sleep(0.01)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
