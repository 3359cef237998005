"""The block-stepping simulator: what the ROS node, the offline runs and the sweeps drive.

``Simulator.advance(n)`` runs ``n`` output samples worth of RK4 steps through the compiled
kernel and hands back a ``Block`` of views into buffers allocated once. The simulator owns the
persistent state (positions, velocities, wrapped angles, drive), so cutting a run into blocks of
any size gives the same samples.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import layout as L
from .kernels import BlockKernel, faults_active
from .parameters import PARAMETER_SPECS, ParameterError
from .probes import default_probes, readout_matrix
from .sensors import Instruments
from .statics import static_equilibrium
from dualrotor_ros.contract.units import RAD_PER_TURN

ROTORS = ('inner', 'outer')


class SimulationDiverged(RuntimeError):
    """The state left its physical bounds or became non-finite; the run must be reset."""

    def __init__(self, time_s, state_name, value, samples_completed):
        self.time_s = time_s
        self.state_name = state_name
        self.value = value
        self.samples_completed = samples_completed
        super().__init__(f'simulation diverged at t = {time_s:.6f} s: {state_name} = {value:.4g} '
                         f'left its bound (non-finite or beyond the divergence limit)')


@dataclass
class Block:
    """Samples of one block. Arrays are views, valid until the next ``advance``."""

    first_sample: int          # index of the first sample since reset
    t0: float                  # s, sim time of the first sample
    sample_period: float       # s
    probe: np.ndarray          # (n, n_probes) m
    q: np.ndarray              # (n, 14) positions (m, rad)
    speed: np.ndarray          # (n, 2) rad/s, inner and outer
    angle: np.ndarray          # (n, 2) rad, rotor angles mod 2 pi
    contact_load: np.ndarray   # (n, 4) N, total ball load per bearing
    keyphasor: tuple           # (inner, outer) arrays of once-per-turn times, s (sim clock)
    acceleration: np.ndarray   # (n, 6) m/s^2, absolute pedestal accelerations (accelerometer_names)

    @property
    def n(self) -> int:
        return self.probe.shape[0]

    def times(self) -> np.ndarray:
        return self.t0 + self.sample_period * np.arange(self.n)

    def detached(self) -> Block:
        """A copy whose arrays outlive the next ``advance`` (for another thread to read)."""
        return Block(self.first_sample, self.t0, self.sample_period, self.probe.copy(),
                     self.q.copy(), self.speed.copy(), self.angle.copy(),
                     self.contact_load.copy(), tuple(k.copy() for k in self.keyphasor),
                     self.acceleration.copy())


class Simulator:
    """The dual-rotor model with speed drive, probes and keyphasors, stepped by blocks."""

    accelerometer_names = L.ACCELEROMETER_NAMES

    def __init__(self, params, probes=None, max_block_samples=4096, freeze_cage=False,
                 initial_positions=None):
        self.params = params
        self.probes = tuple(probes) if probes is not None else default_probes(params)
        self.max_block_samples = int(max_block_samples)
        self.freeze_cage = freeze_cage
        self._initial_positions = initial_positions
        self._build_tables()
        # Instrument imperfections (sensors.*): applied to the blocks only when one is on.
        self.instruments = Instruments(params, self.probes, self.accelerometer_names)
        n, p = self.max_block_samples, len(self.probes)
        self._out_probe = np.zeros((n, p))
        self._out_q = np.zeros((n + 1, L.N_DOF))     # + 1: the end state for _near_rub
        self._out_speed = np.zeros((n, 2))
        self._out_angle = np.zeros((n, 2))
        self._out_load = np.zeros((n, L.N_BEARINGS))
        self._out_accel = np.zeros((n, len(L.ACCELEROMETER_NAMES)))
        # At most one crossing per step (dt * max_speed <= 0.1 rad), so size by revolutions.
        revs = n * self.sample_period * params['drive.max_speed'] / RAD_PER_TURN
        self._kp_times = np.zeros((2, int(math.ceil(revs)) + 4))
        self._kp_count = np.zeros(2, dtype=np.int64)
        self._status = np.zeros(3, dtype=np.int64)
        self.z = np.zeros(L.N_STATE)
        self.ang = np.zeros(L.N_ANGLES)
        self.drive = np.zeros((2, 3))
        self._describe()
        self.reset()

    def _describe(self):
        """Hand the kernel this simulator's arrays (again after P or B were replaced)."""
        self._kernel = BlockKernel(**self._kernel_arrays())

    def __getstate__(self):
        # The kernel's description holds raw pointers: a copy (deepcopy, pickle) describes
        # its own arrays again.
        state = self.__dict__.copy()
        state.pop('_kernel', None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._describe()

    def _kernel_arrays(self):
        return dict(
            z=self.z, ang=self.ang, drive=self.drive, P=self.P, B=self.B,
            inv_mass=self.inv_mass, periods=self.periods, limits=self.limits, W=self.W,
            steps_per_sample=self.steps_per_sample, dt=self.dt, out_probe=self._out_probe,
            out_q=self._out_q, out_speed=self._out_speed, out_angle=self._out_angle,
            out_load=self._out_load, out_accel=self._out_accel, kp_times=self._kp_times,
            kp_count=self._kp_count, status=self._status)

    # -- configuration ---------------------------------------------------------------------
    def _build_tables(self):
        p = self.params
        self.dt = p['simulation.dt']
        self.steps_per_sample = p.steps_per_sample
        self.sample_period = self.dt * self.steps_per_sample
        self.P = p.scalar_vector()
        self.B = p.bearing_table(freeze_cage=self.freeze_cage)
        # Race defects need the fault kernel; rub contacts only while the orbit comes near one
        # (``advance``), so a ring never reached leaves the fault-free results bit for bit.
        self._defects = bool(np.any(self.B[:, L.B_DEFECT] > 0.0))
        self._rubs = [(base, self.P[base + L.R_GAP]) for base in L.RUB_BASES
                      if self.P[base + L.R_K] > 0.0]
        self._faults = faults_active(self.P, self.B)
        self._rub_engaged = False
        self.inv_mass = np.concatenate([1.0 / p.mass_vector(), np.zeros(L.N_DOF)])
        self.W = readout_matrix(self.probes, p)
        self.periods = np.array([2 * math.pi, 2 * math.pi]
                                + [2 * math.pi / p[f'bearing_{b}.n_balls'] for b in (1, 2, 3, 4)]
                                + [2 * math.pi, 2 * math.pi])
        lim = p['simulation.divergence_limit']
        # A tilt diverges when it moves the farthest bearing station by more than the limit.
        # Velocities are bounded through the positions; a non-finite one shows up as NaN anyway.
        tilt_lim = lim / max(p[f'layout.l{i}'] for i in range(1, 6))
        self.limits = np.concatenate([np.full(L.N_DOF, lim), np.full(L.N_DOF, np.inf)])
        self.limits[list(L.ROTATIONAL_DOFS)] = tilt_lim

    @property
    def probe_names(self) -> tuple[str, ...]:
        return tuple(pr.name for pr in self.probes)

    @property
    def time(self) -> float:
        return self.sample_index * self.sample_period

    def reset(self, positions: ArrayLike | None = None) -> None:
        """Back to t = 0: static equilibrium (or ``positions``), initial speeds and angles."""
        p = self.params
        if positions is None:
            positions = self._initial_positions
        if positions is None:
            positions = static_equilibrium(p)
        self.z[:] = 0.0
        self.z[:L.N_DOF] = positions
        self.ang[:] = 0.0
        self.ang[L.A_PSI_I] = p['rotor_inner.eccentric_angle'] % (2 * math.pi)
        self.ang[L.A_PSI_II] = p['rotor_outer.eccentric_angle'] % (2 * math.pi)
        for i, b in enumerate((1, 2, 3, 4)):
            self.ang[L.A_CAGE1 + i] = p[f'bearing_{b}.cage_phase'] % self.periods[2 + i]
        for r, rotor in enumerate(ROTORS):
            w = p[f'drive.{rotor}_speed']
            self.drive[r] = (w, w, p['drive.max_acceleration'])
        self.speed_ratio = p['drive.speed_ratio']
        if self.speed_ratio > 0:
            self.drive[1, :2] = self.speed_ratio * self.drive[0, :2]
        self.set_max_acceleration(p['drive.max_acceleration'])   # the outer's scales with ratio
        self.sample_index = 0
        self.diverged = None
        self._rub_engaged = False
        self.instruments.reset()

    def set_state(self, z: ArrayLike, time_s: float | None = None) -> None:
        """Replace positions and velocities (e.g. to carry a sweep's state forward)."""
        z = np.asarray(z, dtype=float)
        if z.shape != (L.N_STATE,) or not np.all(np.isfinite(z)):
            raise ValueError('state must be 28 finite values')
        self.z[:] = z
        self.diverged = None

    # -- speed drive -----------------------------------------------------------------------
    def set_speed_setpoint(self, rotor: str, omega: float, accel: float | None = None) -> None:
        """Target speed (rad/s) for 'inner' or 'outer', approached at max_acceleration.

        ``accel`` (rad/s^2) sets this rotor's ramp rate instead: a linear ramp to ``omega``.
        """
        r = ROTORS.index(rotor)
        omega = float(omega)
        if accel is not None and not (math.isfinite(accel) and accel > 0.0):
            raise ParameterError(f'ramp rate {accel!r} rad/s^2 refused: it must be > 0')
        limit = self.params['drive.max_speed']
        if not math.isfinite(omega) or omega < 0.0 or omega > limit:
            raise ParameterError(f'{rotor} speed setpoint {omega!r} rad/s refused: it must be '
                                 f'finite and within [0, {limit:g}] rad/s (drive.max_speed)')
        if r == 1 and self.speed_ratio > 0:
            raise ParameterError(f'outer speed setpoint refused: the outer rotor follows the inner '
                                 f'one at drive.speed_ratio = {self.speed_ratio:g}')
        self.drive[r, 1] = omega
        if accel is not None:
            self.drive[r, 2] = float(accel)
        if r == 0 and self.speed_ratio > 0:
            self.drive[1, 1] = self.speed_ratio * omega
            self.drive[1, 2] = self.speed_ratio * self.drive[0, 2]

    def set_speed(self, rotor: str, omega: float) -> None:
        """Jump a rotor's speed (and its target) to omega: for sweeps with speed steps."""
        r = ROTORS.index(rotor)
        self.drive[r, 0] = self.drive[r, 1] = float(omega)

    def set_max_acceleration(self, accel: float) -> None:
        accel = float(accel)
        if not math.isfinite(accel) or accel <= 0.0:
            raise ParameterError(f'max acceleration {accel!r} rad/s^2 refused: it must be > 0')
        self.drive[0, 2] = accel
        self.drive[1, 2] = accel * (self.speed_ratio if self.speed_ratio > 0 else 1.0)

    def set_speed_ratio(self, ratio: float) -> None:
        ratio = float(ratio)
        if not math.isfinite(ratio) or ratio < 0.0:
            raise ParameterError(f'speed ratio {ratio!r} refused: it must be >= 0')
        self.speed_ratio = ratio
        if ratio > 0:
            self.drive[1, 1] = ratio * self.drive[0, 1]
        self.set_max_acceleration(self.drive[0, 2])

    @property
    def speeds(self) -> np.ndarray:
        return self.drive[:, 0].copy()

    @property
    def setpoints(self) -> np.ndarray:
        return self.drive[:, 1].copy()

    # -- parameters on a running model -----------------------------------------------------
    def update_parameters(self, changes: Mapping[str, Any]) -> None:
        """Apply runtime-changeable model parameters; takes effect at the next block.

        Refuses (ParameterError, nothing applied) keys that are unknown, out of range or not
        changeable on a running rig (masses, geometry, ball counts, dt, ...).
        """
        for key in changes:
            spec = PARAMETER_SPECS.get(key)
            if spec is None:
                raise ParameterError(f"unknown parameter '{key}'")
            if not spec.runtime:
                raise ParameterError(f"'{key}' cannot change on a running model; restart with it")
        new = self.params.replace(changes)   # validates every value
        self.params = new
        drive = self.drive.copy()
        self._build_tables()
        self._describe()
        self.drive[:] = drive       # speeds, targets and a ramp's rate carry on
        if 'drive.speed_ratio' in changes:
            self.set_speed_ratio(new['drive.speed_ratio'])
        if 'drive.max_acceleration' in changes:
            self.set_max_acceleration(new['drive.max_acceleration'])
        self.instruments.update(new)

    # -- stepping --------------------------------------------------------------------------
    def advance(self, n_samples: int) -> Block:
        """Step n_samples sample periods; returns the Block of samples at their starts.

        With an instrument imperfection on (sensors.*), probe, acceleration and keyphasor
        arrays are what the instruments report; ``q`` and the state stay the model's.
        """
        if self.diverged is not None:
            raise self.diverged
        n = int(n_samples)
        if not 0 < n <= self.max_block_samples:
            raise ValueError(f'n_samples must be in 1..{self.max_block_samples}, got {n_samples}')
        t0 = self.time
        if not self._faults:
            done = self._kernel.advance(n, False)
        elif self._defects or self._rub_engaged:
            done = self._kernel.advance(n, True)
            if not self._defects and self._status[0] == L.STATUS_OK and not self._near_rub(n):
                self._rub_engaged = False      # clear of every ring again: the clean kernel
        else:
            saved = self.z.copy(), self.ang.copy(), self.drive.copy()
            done = self._kernel.advance(n, False)
            if self._status[0] != L.STATUS_OK or self._near_rub(n):
                # The orbit came near a ring: step the block again with the contact in.
                self.z[:], self.ang[:], self.drive[:] = saved
                self._rub_engaged = True
                done = self._kernel.advance(n, True)
        if self._status[0] != L.STATUS_OK:
            t_bad = t0 + self._status[1] * self.dt
            idx = int(self._status[2])
            self.diverged = SimulationDiverged(t_bad, L.STATE_NAMES[idx], float(self.z[idx]), done)
            self.sample_index += done
            raise self.diverged
        first = self.sample_index
        self.sample_index += n
        kp = tuple(t0 + self._kp_times[r, :self._kp_count[r]] for r in range(2))
        block = Block(first, t0, self.sample_period, self._out_probe[:n], self._out_q[:n],
                      self._out_speed[:n], self._out_angle[:n], self._out_load[:n], kp,
                      self._out_accel[:n])
        if self.instruments.active:
            block = self.instruments.apply(block)
        return block

    def _near_rub(self, n):
        """Whether the block's orbit came within reach of an active rub contact.

        The samples and the end state are checked with a margin of twice the largest distance
        moved between two samples, more than the orbit can bulge out between them.
        """
        q = self._out_q[:n + 1]
        q[n] = self.z[:L.N_DOF]           # the buffer has a spare row for the end state
        for base, gap in self._rubs:
            if base == L.RUB_INNER:
                x, y = q[:, 0], q[:, 1]
            elif base == L.RUB_OUTER:
                x, y = q[:, 4], q[:, 5]
            else:
                l3, l5 = self.P[L.L3], self.P[L.L5]
                x = (q[:, 0] - l3 * q[:, 3]) - (q[:, 4] + l5 * q[:, 7])
                y = (q[:, 1] + l3 * q[:, 2]) - (q[:, 5] - l5 * q[:, 6])
            r = math.sqrt(np.max(x * x + y * y))
            dx, dy = x[1:] - x[:-1], y[1:] - y[:-1]
            chord = math.sqrt(np.max(dx * dx + dy * dy))
            if not (r + 2.0 * chord < gap):     # NaN counts as near
                return True
        return False

    def run(self, duration_s: float, block_samples: int = 1024) -> Block | None:
        """Advance by ``duration_s`` (rounded down to whole samples); returns the last Block."""
        remaining = int(round(duration_s / self.sample_period))
        block = None
        while remaining > 0:
            n = min(remaining, block_samples, self.max_block_samples)
            block = self.advance(n)
            remaining -= n
        return block
