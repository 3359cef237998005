"""Real-time pacing of block stepping against a monotonic clock, with no ROS import.

The rig computes a block of samples when the sim time of the block's end is due on the wall
clock. Deadlines are counted in samples from an anchor (a wall time and the sample index it
belongs to), so they neither drift nor bunch, whatever the sleep jitter. When the machine
cannot keep up, the pacer first catches up (the next block is due already: step without
sleeping); beyond `max_lag_s` it slips: it re-anchors at the current sample, sim time falls
behind wall time, and the slip is counted and reported. Samples are never dropped or repeated:
the pacer only decides *when* the next block is computed, never which one.

The accounting is exact: over any span without a pause, reset or rate change,
`rtf * wall seconds == sim seconds stepped + slipped_s gained + behind_s gained`, where
`slipped_s` is the sim time given up at slips and `behind_s(sample)` the sim time the stepping
is behind its schedule now (0 to one block when keeping up, up to `max_lag_s * rtf` while
catching up).

A real-time factor of 0 runs flat out: every block is due at once.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Decision:
    """What the stepping loop does next."""

    wait_s: float          # > 0: sleep this long (or until woken), then ask again
    catching_up: bool      # the block after this one is due already (yield, don't sleep)
    late: bool = False     # this block was due more than one block period ago
    slipped_s: float = 0.0  # > 0: the schedule was re-anchored, this much sim time (s) lost


class Pacer:
    """Deadlines for blocks of `block_samples` samples at `sample_rate` Hz sim time, played at
    `real_time_factor` sim seconds per wall second, on `clock` (monotonic seconds)."""

    def __init__(self, block_samples, sample_rate, real_time_factor=1.0, max_lag_s=0.5,
                 clock=time.monotonic):
        if not (isinstance(block_samples, int) and block_samples > 0):
            raise ValueError(f'block_samples must be a positive integer, got {block_samples!r}')
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise ValueError(f'sample_rate must be positive and finite, got {sample_rate!r}')
        if not (math.isfinite(max_lag_s) and max_lag_s > 0):
            raise ValueError(f'max_lag_s must be positive and finite, got {max_lag_s!r}')
        self.block_samples = block_samples
        self.sample_rate = float(sample_rate)
        self.max_lag_s = float(max_lag_s)
        self.clock = clock
        self.rtf = self._check_rtf(real_time_factor)
        self.anchor_wall = None     # no schedule until anchor()
        self.anchor_sample = 0
        self.reset_counters()

    @staticmethod
    def _check_rtf(rtf):
        if not (math.isfinite(rtf) and rtf >= 0):
            raise ValueError(f'real_time_factor must be finite and >= 0, got {rtf!r}')
        return float(rtf)

    def reset_counters(self) -> None:
        self.late_blocks = 0
        self.slips = 0
        self.slipped_s = 0.0   # sim seconds given up at slips
        self.lag_s = 0.0       # wall seconds the last block was computed after it was due

    @property
    def anchored(self) -> bool:
        return self.anchor_wall is not None

    @property
    def block_wall_period(self) -> float:
        """Wall seconds per block at the current rate (0 flat out)."""
        return self.block_samples / (self.sample_rate * self.rtf) if self.rtf > 0 else 0.0

    def anchor(self, sample_index: int, now: float | None = None) -> None:
        """Restart the schedule: the block starting at sample_index is due one block period
        from now (start, resume after a pause, reset, slip, rate change)."""
        self.anchor_wall = self.clock() if now is None else now
        self.anchor_sample = int(sample_index)
        self.lag_s = 0.0

    def set_rate(self, real_time_factor: float, sample_index: int) -> None:
        """A new real-time factor from the current sample on (no catch-up, no jump)."""
        self.rtf = self._check_rtf(real_time_factor)
        if self.anchored:
            self.anchor(sample_index)

    def behind_s(self, sample_index: int, now: float | None = None) -> float:
        """Sim seconds between the schedule at `now` and sample_index (the next sample to
        step): 0 to one block when keeping up, more while catching up; 0 unanchored or flat out."""
        if not self.anchored or self.rtf == 0:
            return 0.0
        now = self.clock() if now is None else now
        scheduled = (now - self.anchor_wall) * self.rtf + self.anchor_sample / self.sample_rate
        return scheduled - sample_index / self.sample_rate

    def due(self, sample_index: int) -> float:
        """Wall time at which the block starting at sample_index is due (its end in sim time)."""
        if self.rtf == 0:
            return self.anchor_wall
        samples = sample_index - self.anchor_sample + self.block_samples
        return self.anchor_wall + samples / (self.sample_rate * self.rtf)

    def next(self, sample_index: int) -> Decision:
        """Decision for the block starting at sample_index (anchors on the first call)."""
        if not self.anchored:
            self.anchor(sample_index)
        if self.rtf == 0:
            self.lag_s = 0.0
            return Decision(wait_s=0.0, catching_up=True)
        now = self.clock()
        due = self.due(sample_index)
        if now < due:
            self.lag_s = 0.0
            return Decision(wait_s=due - now, catching_up=False)
        lag = now - due
        if lag > self.max_lag_s:
            # Give up on the backlog: this block is computed now and the next one a block
            # period later; the schedule moves on by `lag` wall seconds.
            lost = lag * self.rtf
            self.slips += 1
            self.slipped_s += lost
            self.anchor(sample_index, now - self.block_wall_period)
            return Decision(wait_s=0.0, catching_up=False, slipped_s=lost)
        self.lag_s = lag
        late = lag > self.block_wall_period
        if late:
            self.late_blocks += 1
        return Decision(wait_s=0.0, late=late,
                        catching_up=self.due(sample_index + self.block_samples) <= now)
