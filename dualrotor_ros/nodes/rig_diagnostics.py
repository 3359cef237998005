"""The rig's 1 Hz diagnostics (diagnostic_msgs on /diagnostics): over each window between two
messages the achieved real-time factor, the model's share of the wall clock, slips and the
peak contact load per bearing; the lag, speeds and setpoints at its end."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile

from dualrotor_ros.contract import topics as T
from dualrotor_ros.contract.units import NS_PER_S, RPM_PER_RAD_S

if TYPE_CHECKING:
    from dualrotor_ros.model.simulator import Block


class RigDiagnostics:
    """The window a rig measures and its publisher; every method but publish runs under the
    rig's lock (publish takes it)."""

    def __init__(self, rig):
        self.rig = rig
        self.model_s = 0.0    # wall seconds in Simulator.advance since the window opened
        self.wall = self.sample = 0
        self.slips = 0
        self.peak_load = np.zeros(4)
        self.pub = rig.create_publisher(DiagnosticArray, T.DIAGNOSTICS, QoSProfile(depth=10))
        steady = Clock(clock_type=ClockType.STEADY_TIME)   # wall time, whatever use_sim_time
        rig.create_timer(1.0, self.publish, clock=steady)

    def reset(self, sample: int) -> None:
        self.slips = 0
        self.open_window(sample)
        self.peak_load = np.zeros(4)

    def open_window(self, sample: int | None = None, now: float | None = None) -> None:
        """Start the window (achieved rate, model_time_share) now; from `sample` too if given,
        else the window keeps counting samples from where it did."""
        self.wall = time.monotonic() if now is None else now
        self.model_s = 0.0
        if sample is not None:
            self.sample = sample

    def add_block(self, block: Block) -> None:
        np.maximum(self.peak_load, block.contact_load.max(axis=0), out=self.peak_load)

    def publish(self) -> None:
        rig = self.rig
        with rig.control():
            pacer, sim, builder = rig.pacer, rig.sim, rig.builder
            now = time.monotonic()
            running = not rig.paused and rig.diverged is None
            behind = pacer.behind_s(sim.sample_index, now) if running else 0.0
            sim_s = (sim.sample_index - self.sample) / builder.sample_rate
            achieved = sim_s / (now - self.wall) if now > self.wall else 0.0
            # Flat out this is how close the rig runs to the kernel's own ceiling (1); at real
            # time, the model's share of the wall clock.
            model_share = self.model_s / (now - self.wall) if now > self.wall else 0.0
            self.open_window(sim.sample_index, now)
            speeds, setpoints = sim.speeds, sim.setpoints
            peak, self.peak_load = self.peak_load, np.zeros(4)
            window_slips, self.slips = self.slips, pacer.slips
            if rig.diverged is not None:
                level, message = DiagnosticStatus.ERROR, f'diverged: {rig.diverged}; call ~/reset'
            elif rig.paused:
                level, message = DiagnosticStatus.OK, 'paused'
            elif pacer.slips > window_slips or (
                    rig.rtf > 0 and behind > builder.block_samples / builder.sample_rate):
                level, message = DiagnosticStatus.WARN, (
                    f'cannot keep up with real-time factor {rig.rtf:g}: {behind:.3f} s '
                    f'behind, {pacer.slipped_s:.3f} s slipped so far')
            else:
                level, message = DiagnosticStatus.OK, 'running'
            values = {
                'model': 'diverged' if rig.diverged is not None else 'ok',
                'paused': str(rig.paused).lower(),
                'wall_time_s': f'{now:.6f}',
                'sim_time_s': f'{sim.time:.6f}',
                'real_time_factor_target': f'{rig.rtf:g}',
                'real_time_factor_achieved': f'{achieved:.4f}',
                'lag_s': f'{behind:.6f}',
                'slipped_s': f'{pacer.slipped_s:.6f}',
                'slips': str(pacer.slips),
                'late_blocks': str(pacer.late_blocks),
                'model_time_share': f'{model_share:.4f}',
            }
            for i, load in enumerate(peak):
                values[f'bearing_{i + 1}_peak_contact_load_N'] = f'{load:.6g}'
            for r, rotor in enumerate(T.ROTORS):
                values[f'{rotor}_speed_rad_s'] = f'{speeds[r]:.6f}'
                values[f'{rotor}_speed_rpm'] = f'{speeds[r] * RPM_PER_RAD_S:.3f}'
                values[f'{rotor}_setpoint_rad_s'] = f'{setpoints[r]:.6f}'
                values[f'{rotor}_acceleration_rad_s2'] = f'{sim.drive[r, 2]:.6g}'
            stamp_ns = sim.sample_index * builder.sample_period_ns
        status = DiagnosticStatus(level=level, name=rig.get_fully_qualified_name(),
                                  message=message, hardware_id='dualrotor_rig',
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
        self.pub.publish(msg)
