"""Largest Lyapunov exponent of the model from two nearby trajectories (docs/model.md §9).

A shadow simulator runs in lockstep with the reference one, offset by d0 in state space. After
every renormalisation interval (T_eq in the sweeps) the separation d is measured with the norm
over positions plus ``velocity_weight`` times the velocities, log(d / d0) is accumulated and the
shadow is pulled back to distance d0 along the same direction (Benettin's method). The average
growth rate is lambda in 1/s: < -0.5 periodic, about 0 quasi-periodic, > 2 chaotic (§9).
The per-interval growth rates are kept, so lambda comes with a standard error from batch means.
"""
from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from dualrotor_ros.model import layout as L

if TYPE_CHECKING:
    from dualrotor_ros.model.simulator import Block, Simulator


def separation(z_a: ArrayLike, z_b: ArrayLike, velocity_weight: float = 1e-3) -> float:
    """docs/model.md §9 norm of z_a - z_b: positions (m, rad) plus weighted velocities."""
    d = np.asarray(z_a, float) - np.asarray(z_b, float)
    d[L.N_DOF:] *= velocity_weight
    return float(np.linalg.norm(d))


class TangentPair:
    """A reference Simulator and its shadow; ``advance`` steps both and renormalises.

    The shadow is a deep copy of the reference (rotor and cage angles, drive, clock), so both
    see the same forcing; only the state differs. Default first offset: d0 on x_I.
    """

    def __init__(self, sim, d0=1e-9, velocity_weight=1e-3, direction=None):
        self.sim = sim
        self.d0 = float(d0)
        self.velocity_weight = float(velocity_weight)
        self.shadow = copy.deepcopy(sim)
        if direction is None:
            direction = np.zeros(L.N_STATE)
            direction[0] = 1.0
        direction = np.asarray(direction, float)
        self._set_offset(direction / separation(direction, 0.0, self.velocity_weight))
        self.log_sum = 0.0
        self.elapsed_s = 0.0
        self.intervals = 0
        self.rates = []               # log growth per interval / interval length, 1/s

    def _set_offset(self, unit):
        self.shadow.set_state(self.sim.z + self.d0 * unit)

    def advance(self, n_samples: int) -> Block:
        """Advance both by n_samples and renormalise; returns the reference's Block."""
        block = self.sim.advance(n_samples)
        self.shadow.advance(n_samples)
        d = separation(self.shadow.z, self.sim.z, self.velocity_weight)
        if not (math.isfinite(d) and d > 0.0):
            raise FloatingPointError(f'trajectory separation became {d!r}')
        growth = math.log(d / self.d0)
        span = n_samples * self.sim.sample_period
        self.log_sum += growth
        self.elapsed_s += span
        self.rates.append(growth / span)
        self.intervals += 1
        self._set_offset((self.shadow.z - self.sim.z) / d)
        return block

    @property
    def exponent(self) -> float:
        """lambda (1/s) averaged over the intervals so far."""
        return self.log_sum / self.elapsed_s if self.elapsed_s > 0 else float('nan')

    def restart(self) -> None:
        """A fresh shadow at d0 along the current separation direction (after the reference
        ran alone for a while); the accumulated intervals are kept."""
        self.shadow = copy.deepcopy(self.sim)
        direction = np.zeros(L.N_STATE)
        direction[0] = 1.0
        self._set_offset(direction / separation(direction, 0.0, self.velocity_weight))

    @property
    def uncertainty(self) -> float:
        """Standard error of lambda (1/s) from batch means over the intervals so far."""
        return exponent_uncertainty(self.rates)


def exponent_uncertainty(rates: ArrayLike, n_batches: int = 5) -> float:
    """Standard error of the mean growth rate from n_batches contiguous batch means; the first
    intervals, where the offset turns into the most unstable direction, count like the rest."""
    rates = np.asarray(rates, float)
    if len(rates) < 2 * n_batches:
        return float('nan')
    means = [b.mean() for b in np.array_split(rates, n_batches)]
    return float(np.std(means, ddof=1) / math.sqrt(n_batches))


def largest_lyapunov(sim: Simulator, interval_samples: int, n_intervals: int,
                     **kw: Any) -> float:
    """lambda (1/s) over n_intervals renormalisation intervals, starting from sim's state."""
    pair = TangentPair(sim, **kw)
    for _ in range(int(n_intervals)):
        pair.advance(interval_samples)
    return pair.exponent
