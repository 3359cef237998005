"""1X / nX vectors per revolution from the keyphasor (Bently Nevada convention), Bode and polar.

Per revolution k (keyphasor t_k to t_k+1) the shaft angle theta since the keyphasor comes from
a cubic spline through (t_k, 2 pi k) (linear in t at steady speed, right under ramps), and the
signal is fitted by least squares with
a0 + sum_m Re(C_m exp(j m theta)) over that revolution. Least squares over exactly one turn is
exact for any mix of the fitted orders, whatever the number of samples per turn.

Convention: the nX signal reads x_n = (A_pp / 2) cos(n theta - phi). phi is the phase LAG in
degrees (0-360): the angle the shaft turns from the keyphasor event to the next positive peak
of the nX signal at that transducer, so it grows opposite to rotation and is 0 when the peak
is at the keyphasor instant. A_pp is µm peak-to-peak. Written like "90 µm pp ∠220°".
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from .errors import AnalysisError
from dualrotor_ros.contract.units import RPM_PER_HZ
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm

if TYPE_CHECKING:
    from .recording import Recording


@dataclass
class VectorSet:
    """nX vectors of one probe, one per complete revolution."""

    order: int
    t_s: np.ndarray                   # revolution start (keyphasor) times
    speed_rpm: np.ndarray             # RPM_PER_HZ / revolution period
    amplitude_um_pp: np.ndarray
    phase_lag_deg: np.ndarray         # 0 <= lag < 360
    complex_m: np.ndarray             # C_n in m: x_n = Re(C_n exp(j n theta))
    probe: str = ''
    rotor: str = 'inner'
    slow_roll_rpm: float = None

    def mean_vector(self) -> tuple[float, float]:
        """(amplitude_um_pp, phase_lag_deg) of the vector-averaged revolutions."""
        c = np.mean(self.complex_m)
        return _amp_pp_um(c), _lag_deg(c)

    def compensated(self, slow_roll_rpm: float, band_rpm: float | None = None) -> VectorSet:
        """Slow-roll compensation: subtract the mean vector measured near slow_roll_rpm."""
        band = max(0.02 * slow_roll_rpm, 1.0) if band_rpm is None else band_rpm
        sel = np.abs(self.speed_rpm - slow_roll_rpm) <= band
        if not sel.any():
            raise AnalysisError(
                f'slow-roll compensation at {slow_roll_rpm:g} r/min needs revolutions within '
                f'±{band:g} r/min of it; the record spans {self.speed_rpm.min():.0f}-'
                f'{self.speed_rpm.max():.0f} r/min')
        c = self.complex_m - np.mean(self.complex_m[sel])
        return VectorSet(self.order, self.t_s, self.speed_rpm, _amp_pp_um(c), _lag_deg(c), c,
                         self.probe, self.rotor, slow_roll_rpm)

    def label(self) -> str:
        amp, lag = self.mean_vector()
        return f'{self.order}X {amp:.3g} µm pp ∠{lag:.0f}°'

    def to_dict(self) -> dict:
        return {'probe': self.probe, 'rotor': self.rotor, 'order': self.order,
                'slow_roll_rpm': self.slow_roll_rpm, 't_s': self.t_s.tolist(),
                'speed_rpm': self.speed_rpm.tolist(),
                'amplitude_um_pp': self.amplitude_um_pp.tolist(),
                'phase_lag_deg': self.phase_lag_deg.tolist()}


def _amp_pp_um(c):
    return 2.0 * np.abs(c) * UM


def _lag_deg(c):
    # x_n = |C| cos(n theta + arg C): the peak comes at n theta = -arg C, so lag = -arg C.
    return np.mod(-np.degrees(np.angle(c)), 360.0)


def revolution_fit(t: ArrayLike, x: ArrayLike, kp_times: ArrayLike,
                   orders: tuple[int, ...] = (1,), max_order: int | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-revolution least-squares harmonic fit.

    x is one signal (n,) or several sampled together (n, p), e.g. every probe of a block:
    each revolution is then one least-squares solve with p right-hand sides (the basis is the
    same for all), with the per-signal result.
    Returns (t_k (n_rev,), period (n_rev,), coef complex in x's units (n_rev, len(orders)) or
    (n_rev, len(orders), p), fitted (n,) or (n, p): the reconstruction of the asked orders on t,
    NaN outside complete turns).
    The fit basis holds DC and orders 1..max_order (default max(orders, 4)) so the other low
    harmonics do not leak into the asked ones.
    """
    t, x, kp = np.asarray(t, float), np.asarray(x, float), np.asarray(kp_times, float)
    if x.ndim not in (1, 2) or len(x) != len(t):
        raise AnalysisError(f'revolution_fit: x must be (n,) or (n, p) with n = len(t) = '
                            f'{len(t)}, got shape {x.shape}')
    columns = x.reshape(len(t), -1)
    orders = [int(o) for o in orders]
    if min(orders) < 1:
        raise AnalysisError('vector orders start at 1 (1X)')
    kp = kp[(kp >= t[0]) & (kp <= t[-1])]
    if len(kp) < 2:
        raise AnalysisError(
            'nX vectors need at least one complete revolution between two keyphasor instants '
            f'inside {t[0]:.4g}-{t[-1]:.4g} s; found {len(kp)} keyphasor(s)')
    h = max(max(orders), 4) if max_order is None else max(max_order, max(orders))
    edges = np.searchsorted(t, kp)
    # Shaft angle through the keyphasor instants; a spline, not a per-turn straight line,
    # so the phase stays right while the speed ramps (computed order tracking).
    angle = CubicSpline(kp, 2 * np.pi * np.arange(len(kp)))
    if len(kp) == 2:
        angle = lambda tt: 2 * np.pi * (tt - kp[0]) / (kp[1] - kp[0])  # noqa: E731
    p = columns.shape[1]
    coef = np.full((len(kp) - 1, len(orders), p), np.nan + 0j)
    fitted = np.full(columns.shape, np.nan)
    m = np.arange(1, h + 1)
    pick = np.array(orders) - 1
    for k in range(len(kp) - 1):
        i0, i1 = edges[k], edges[k + 1]
        if i1 - i0 < 2 * h + 2:
            raise AnalysisError(
                f'revolution {k} has {i1 - i0} samples; a fit up to {h}X needs at least '
                f'{2 * h + 2} per turn (raise the sample rate or lower the order)')
        theta = angle(t[i0:i1]) - 2 * np.pi * k
        basis = np.column_stack([np.ones_like(theta), np.cos(np.outer(theta, m)),
                                 np.sin(np.outer(theta, m))])
        sol = np.linalg.lstsq(basis, columns[i0:i1], rcond=None)[0]    # (2h + 1, p)
        c = sol[1:h + 1] - 1j * sol[h + 1:]      # a cos + b sin = Re((a - jb) e^{j theta})
        coef[k] = c[pick]
        fitted[i0:i1] = np.real(np.exp(1j * np.outer(theta, orders)) @ coef[k])
    if x.ndim == 1:
        return kp[:-1], np.diff(kp), coef[:, :, 0], fitted[:, 0]
    return kp[:-1], np.diff(kp), coef, fitted


def nx_vectors(t: ArrayLike, x: ArrayLike, kp_times: ArrayLike, order: int = 1, probe: str = '',
               rotor: str = 'inner') -> VectorSet:
    """nX vectors per revolution of one probe signal x (m) sampled at times t (s)."""
    return probe_vectors(t, np.asarray(x, float)[:, None], kp_times, order, (probe,), rotor)[0]


def probe_vectors(t: ArrayLike, x: ArrayLike, kp_times: ArrayLike, order: int = 1,
                  probes: Sequence[str] | None = None, rotor: str = 'inner') -> list[VectorSet]:
    """nX vectors of several probes sampled together, x (n, p) in m: a list of p VectorSets,
    each the same as nx_vectors of its column, from one fit per revolution for all."""
    tk, period, coef, _ = revolution_fit(t, x, kp_times, orders=(order,))
    probes = [''] * coef.shape[2] if probes is None else list(probes)
    if len(probes) != coef.shape[2]:
        raise AnalysisError(f'{len(probes)} probe names for {coef.shape[2]} signals')
    speed = RPM_PER_HZ / period
    return [VectorSet(order, tk, speed, _amp_pp_um(c), _lag_deg(c), c, name, rotor)
            for c, name in zip(np.ascontiguousarray(coef[:, 0, :].T), probes)]


def recording_vectors(rec: Recording, probe: str, rotor: str = 'inner',
                      order: int = 1) -> VectorSet:
    kp = rec.keyphasor(rotor, minimum=2, why=f'{order}X vectors')
    return nx_vectors(rec.time(), rec.probe(probe), kp, order, probe, rotor)


def bode_data(vs: VectorSet, bin_rpm: float | None = None) -> dict:
    """Bode/polar data: vectors averaged in speed bins (None: one point per revolution).

    Returns dict speed_rpm, amplitude_um_pp, phase_lag_deg (unwrapped for Bode plotting in
    phase_lag_unwrapped_deg), real/imag parts in µm of the pk vector for the polar plot.
    """
    speed, c = vs.speed_rpm, vs.complex_m
    if bin_rpm:
        idx = np.round(speed / bin_rpm).astype(int)     # bins centred on multiples
        keys = np.unique(idx)
        speed = np.array([speed[idx == k].mean() for k in keys])
        c = np.array([c[idx == k].mean() for k in keys])
    order = np.argsort(speed, kind='stable') if bin_rpm else np.arange(len(speed))
    speed, c = speed[order], c[order]
    lag = _lag_deg(c)
    return {'probe': vs.probe, 'order': vs.order, 'speed_rpm': speed,
            'amplitude_um_pp': _amp_pp_um(c), 'phase_lag_deg': lag,
            'phase_lag_unwrapped_deg': np.degrees(np.unwrap(np.radians(lag))),
            'polar_lag_deg': lag, 'polar_amp_um_pp': _amp_pp_um(c)}
