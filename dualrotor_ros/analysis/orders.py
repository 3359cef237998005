"""Order analysis: signals resampled to uniform shaft angle, their spectra in shaft orders.

A line fixed to the shaft (1X, 2X) or to a bearing's kinematics (BPFI = a constant times the
shaft speed) keeps its order when the speed changes, so on a ramp it stays one line of an order
spectrum where a frequency spectrum smears it over the speed range. The shaft angle comes from
the once-per-turn keyphasor instants (computed order tracking: the angle is 2 pi k at the k-th
pulse, a cubic spline between). ``envelope.envelope`` gives the demodulated time signal, so an
envelope can be order-resampled too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from .errors import AnalysisError
from dualrotor_ros.contract.units import RAD_PER_TURN


def shaft_angle(t: ArrayLike, keyphasor_s: ArrayLike) -> np.ndarray:
    """Unwrapped shaft angle (rad) at the times t from once-per-turn pulse instants (s): 2 pi k
    at pulse k, a cubic spline between and beyond (at least 4 pulses)."""
    kp = np.asarray(keyphasor_s, dtype=float)
    if kp.ndim != 1 or len(kp) < 4 or not np.all(np.diff(kp) > 0):
        raise AnalysisError(f'a shaft angle needs at least 4 increasing keyphasor instants; '
                            f'got {np.size(kp)}')
    return CubicSpline(kp, RAD_PER_TURN * np.arange(len(kp)))(np.asarray(t, dtype=float))


@dataclass
class OrderSpectrum:
    """Amplitude spectrum over shaft orders (the signal's unit; Hann window, scaled by its
    coherent gain so a line on a bin reads its amplitude). A real signal: one-sided, 0-pk. A
    complex one (X + jY): two-sided, the radius of each circular component, order < 0 whirling
    against the shaft (backward)."""

    order: np.ndarray
    amplitude: np.ndarray
    revolutions: float            # the window; the bin spacing is 1 / revolutions orders

    @property
    def resolution(self) -> float:
        return float(self.order[1] - self.order[0])

    def line(self, order: float, search: float | None = None) -> float:
        """Largest amplitude within +-search orders (default 1.01 bins) of ``order``."""
        half = 1.01 * self.resolution if search is None else search
        sel = np.abs(self.order - order) <= half
        if not sel.any():
            raise AnalysisError(f'order {order:g} is outside the order spectrum '
                                f'(0-{self.order[-1]:g})')
        return float(np.max(self.amplitude[sel]))

    def floor(self, order: float, half_width: float, exclude: float | None = None) -> float:
        """Median amplitude within +-half_width orders of ``order``, the bins within +-exclude
        (default 2 bins) left out: the local background a line stands on."""
        ex = 2 * self.resolution if exclude is None else exclude
        d = np.abs(self.order - order)
        sel = (d <= half_width) & (d > ex) & (self.order != 0)
        return float(np.median(self.amplitude[sel])) if sel.any() else math.nan

    def prominence(self, order: float, half_width: float) -> float:
        """line / floor at ``order`` (1: the line is not above its background)."""
        floor = self.floor(order, half_width)
        return self.line(order) / floor if floor > 0 else math.inf

    def band_energy(self, lo: float, hi: float) -> float:
        """Sum of squared amplitudes of the bins in [lo, hi] orders."""
        sel = (self.order >= lo) & (self.order <= hi)
        return float(np.sum(self.amplitude[sel] ** 2))


def order_spectrum(x: ArrayLike, t: ArrayLike, angle_rad: ArrayLike,
                   samples_per_rev: int = 64) -> OrderSpectrum:
    """Order spectrum of x (real, or complex X + jY) sampled at times t, the shaft at angle_rad
    (rad, increasing) there: x is resampled (linearly) to ``samples_per_rev`` points per turn
    over the whole turns the window holds; the highest order is samples_per_rev / 2."""
    x = np.asarray(x)
    x = x.astype(complex) if np.iscomplexobj(x) else x.astype(float)
    t, a = (np.asarray(v, dtype=float) for v in (t, angle_rad))
    if not (x.shape == t.shape == a.shape) or x.ndim != 1:
        raise AnalysisError('an order spectrum needs x, t and the angle of the same length')
    if not np.all(np.diff(a) > 0):
        raise AnalysisError('the shaft angle must increase over the window')
    turns = math.floor((a[-1] - a[0]) / RAD_PER_TURN)
    if turns < 2 or samples_per_rev < 8:
        raise AnalysisError(f'an order spectrum needs at least 2 turns and 8 samples per turn; '
                            f'the window holds {turns} turns')
    grid = a[0] + RAD_PER_TURN * np.arange(turns * samples_per_rev) / samples_per_rev
    if np.iscomplexobj(x):
        y = np.interp(grid, a, x.real) + 1j * np.interp(grid, a, x.imag)
    else:
        y = np.interp(grid, a, x)
    w = np.hanning(len(y))
    if np.iscomplexobj(y):
        order = np.fft.fftshift(np.fft.fftfreq(len(y), 1.0 / samples_per_rev))
        amp = np.fft.fftshift(np.abs(np.fft.fft((y - np.mean(y)) * w))) / np.sum(w)
    else:
        order = np.fft.rfftfreq(len(y), 1.0 / samples_per_rev)
        amp = np.abs(np.fft.rfft((y - np.mean(y)) * w)) * 2.0 / np.sum(w)
    return OrderSpectrum(order, amp, float(turns))
