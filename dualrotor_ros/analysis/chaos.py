"""The 0-1 test for chaos (Gottwald & Melbourne) and laminar-phase (intermittency) statistics.

0-1 test, after Gottwald & Melbourne, "On the implementation of the 0-1 test for chaos", SIAM
J. Appl. Dyn. Syst. 8 (2009) 129-145: translation variables p, q for random c in (pi/5, 4pi/5),
the mean-square displacement M_c(n) and K_c = corr(n, D_c(n)) for n <= n_cut; K = median over
c. K near 0: regular; K near 1: chaotic. Three choices make it specific on short Poincaré
records, where the plain recipe reads an exact period-2 orbit as chaos:
  * the mean is subtracted before the sums, which removes GM's oscillating term V_osc (the
    mean's contribution) and its cross terms exactly;
  * c is drawn away from the series' own lines: a line at omega resonates with c = omega and
    makes M_c grow like n^2 whatever the dynamics; a c at least 2 pi / n_cut away sees the
    line as a bounded oscillation of at least one full cycle over the lags;
  * n_cut is N/10 for long records but at least min(N/3, 30) lags, so a bounded oscillation
    is seen over cycles, not as a ramp.
A period k reads regular only when the record holds many periods (N of about 30 k or more):
a record shorter than a few periods cannot be told from chaos by any test.

Feed it once-per-revolution or Poincaré samples: an oversampled continuous signal looks
regular at the sampling scale and gives K near 0 whatever the dynamics.
"""
from __future__ import annotations

from collections.abc import Mapping

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .errors import AnalysisError

LINE_POWER = 0.1        # a line holding this share of the power is avoided by c


@dataclass
class ZeroOneResult:
    K: float                          # median of K_c
    K_c: np.ndarray
    c: np.ndarray
    n_samples: int
    n_cut: int
    lines: tuple = ()                 # line frequencies (rad per sample) that c avoids

    @property
    def verdict(self) -> str:
        return 'chaotic' if self.K > 0.5 else 'regular'

    def to_dict(self) -> dict:
        return {'K': self.K, 'verdict': self.verdict, 'n_samples': self.n_samples,
                'n_cut': self.n_cut, 'avoided_lines_rad': [float(w) for w in self.lines],
                'K_c_quartiles': np.percentile(self.K_c, [25, 50, 75]).tolist()}


def spectral_lines(x: ArrayLike, share: float = LINE_POWER, max_lines: int = 8,
                   pad: int = 8) -> tuple[float, ...]:
    """Frequencies (rad per sample, 0..pi) of the lines holding at least ``share`` of the
    power of the mean-removed series (Hann window, zero-padded for a fine peak position)."""
    x = np.asarray(x, float) - np.mean(x)
    n = len(x)
    power = np.abs(np.fft.rfft(x * np.hanning(n), pad * n)) ** 2
    total = power.sum()
    if total <= 0:
        return ()
    omega = np.fft.rfftfreq(pad * n) * 2 * np.pi
    up = np.r_[True, power[1:] >= power[:-1]]
    down = np.r_[power[:-1] >= power[1:], True]
    peaks = np.flatnonzero(up & down)
    lobe = 2 * pad                    # the Hann main lobe: 2 bins of the unpadded series
    out = []
    for i in peaks[np.argsort(-power[peaks])][:max_lines]:
        if power[max(0, i - lobe):i + lobe + 1].sum() >= share * total:
            out.append(float(omega[i]))
    return tuple(out)


def zero_one_test(phi: ArrayLike, n_c: int = 100, n_cut: int | None = None, seed: int = 0,
                  min_samples: int = 100, resolution: float = 0.0) -> ZeroOneResult:
    """0-1 test of the scalar series phi (any unit). Returns ZeroOneResult.

    resolution: variations up to this size (unit of phi) are not dynamics; a series whose
    range does not exceed it is a fixed point (K = 0).
    """
    phi = np.asarray(phi, dtype=float).ravel()
    phi = phi[np.isfinite(phi)]
    n_total = len(phi)
    if n_total < min_samples:
        raise AnalysisError(
            f'the 0-1 test needs at least {min_samples} once-per-rev or Poincaré samples '
            f'(about 1000 for a firm verdict); got {n_total}. Record more revolutions.')
    if not np.ptp(phi) > resolution:
        return ZeroOneResult(0.0, np.zeros(n_c), np.zeros(n_c), n_total, 0)
    x = phi - phi.mean()
    n_cut = max(n_total // 10, min(n_total // 3, 30)) if n_cut is None else int(n_cut)
    if not 2 <= n_cut < n_total:
        raise AnalysisError(f'n_cut must be between 2 and {n_total - 1} lags, got {n_cut}')
    n_sum = n_total - n_cut           # every M_c(n) averages over the same N - n_cut starts
    rng = np.random.default_rng(seed)
    lines = spectral_lines(x)
    cand = rng.uniform(np.pi / 5, 4 * np.pi / 5, 10 * n_c)
    if lines:
        dist = np.min(np.abs(cand[:, None] - np.asarray(lines)[None, :]), axis=1)
        ok = cand[dist >= 2 * np.pi / n_cut]
        # Too many lines to avoid them all by a full cycle: the n_c farthest from any.
        c = ok[:n_c] if len(ok) >= n_c else cand[np.argsort(-dist)[:n_c]]
    else:
        c = cand[:n_c]
    j = np.arange(1, n_total + 1)
    phase = np.outer(c, j)
    p = np.cumsum(x * np.cos(phase), axis=1)
    q = np.cumsum(x * np.sin(phase), axis=1)
    n = np.arange(1, n_cut + 1)
    d = np.empty((len(c), n_cut))
    for k, nn in enumerate(n):
        dp = p[:, nn:nn + n_sum] - p[:, :n_sum]
        dq = q[:, nn:nn + n_sum] - q[:, :n_sum]
        d[:, k] = np.mean(dp * dp + dq * dq, axis=1)
    nc = n - n.mean()
    dc = d - d.mean(axis=1, keepdims=True)
    denom = np.sqrt(np.sum(nc ** 2) * np.sum(dc ** 2, axis=1))
    kc = np.where(denom > 0, (dc @ nc) / np.where(denom > 0, denom, 1.0), 0.0)
    return ZeroOneResult(float(np.median(kc)), kc, c, n_total, n_cut, lines)


@dataclass
class LaminarPhases:
    """Laminar/burst structure of a Poincaré series (intermittency evidence).

    laminar[n] is True where return n repeats return n - period within tol (the periodic
    orbit's signature); lengths are the runs of consecutive laminar returns.
    """
    laminar: np.ndarray               # bool per return (the first `period` are False)
    lengths: np.ndarray               # laminar run lengths, in returns
    bursts: np.ndarray                # burst run lengths, in returns
    period: int
    tol: float

    @property
    def fraction(self) -> float:
        n = len(self.laminar) - self.period
        return float(np.sum(self.laminar) / n) if n > 0 else 0.0

    @property
    def mean_length(self) -> float:
        return float(np.mean(self.lengths)) if len(self.lengths) else 0.0

    def histogram(self, bins: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(counts, edges) of the laminar lengths."""
        if not len(self.lengths):
            return np.zeros(0, int), np.zeros(1)
        bins = bins or max(1, min(20, int(np.ptp(self.lengths)) + 1))
        return np.histogram(self.lengths, bins=bins)

    def to_dict(self) -> dict:
        return {'period': self.period, 'tol': self.tol, 'fraction': self.fraction,
                'n_laminar_phases': len(self.lengths), 'mean_length': self.mean_length,
                'max_length': int(self.lengths.max()) if len(self.lengths) else 0}


def _runs(mask):
    """Lengths of the runs of True in a bool array."""
    m = np.r_[False, np.asarray(mask, bool), False]
    edges = np.flatnonzero(np.diff(m.astype(int)))
    return edges[1::2] - edges[::2]


def _as_returns(series):
    x = np.asarray(series, dtype=float)
    return x[:, None] if x.ndim == 1 else x


def _repeat_error(x, k):
    """max over coordinates of |x_n - x_(n-k)|, n = k..N-1."""
    return np.max(np.abs(x[k:] - x[:-k]), axis=1)


def base_period(series: ArrayLike, k_max: int = 12, rel: float = 1.5,
                quantile: float = 20) -> int:
    """Period (in returns) of the near-periodic laminar motion of a return series: the k whose
    repeat error |x_n - x_(n-k)| has the smallest lower quantile (laminar phases may hold only
    part of the record), or the smallest k within a factor ``rel`` of it (a multiple of the
    period repeats as well)."""
    x = _as_returns(series)
    ks = [k for k in range(1, k_max + 1) if len(x) > 4 * k]
    if not ks:
        return 1
    err = {k: np.percentile(_repeat_error(x, k), quantile) for k in ks}
    best = min(err.values())
    return next(k for k in ks if err[k] <= rel * best)


def laminar_phases(series: ArrayLike, period: int | None = None, tol: float | None = None,
                   complete_only: bool = True) -> LaminarPhases:
    """Laminar phases of a return series (any unit): |x_n - x_(n-period)| < tol.

    series: (n,) or (n, d) returns; with d coordinates the largest coordinate change counts.
    period: None adapts it to the series (``base_period``). tol: default 1 % of the series'
    range. complete_only drops a laminar run touching either end of the record (its length
    is unknown), as in laminar-length statistics.
    """
    x = np.asarray(series, dtype=float)
    if x.ndim not in (1, 2) or len(x) < 8 or not np.all(np.isfinite(x)):
        raise AnalysisError(f'laminar phases need a finite 1-D series (or n x d returns) of at '
                            f'least 8 returns; got shape {x.shape}')
    x = _as_returns(x)
    period = base_period(x) if period is None else int(period)
    if period < 1:
        raise AnalysisError(f'period must be >= 1 return, got {period}')
    if len(x) < 2 * period + 2:
        raise AnalysisError(f'laminar phases of period {period} need more than '
                            f'{2 * period + 2} returns; got {len(x)}')
    if tol is None:
        tol = 0.01 * float(np.ptp(x)) or 1e-12
    lam = np.zeros(len(x), bool)
    lam[period:] = _repeat_error(x, period) < tol
    body = lam[period:]
    lengths = _runs(body)
    if complete_only and len(lengths):
        if body[0]:
            lengths = lengths[1:]
        if len(lengths) and body[-1]:
            lengths = lengths[:-1]
    bursts = _runs(~body)
    return LaminarPhases(lam, np.asarray(lengths, int), np.asarray(bursts, int), int(period),
                         float(tol))


def return_map(series: ArrayLike, period: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(x_n, x_(n+period)): the first-return map of the period-``period`` motion. Near a
    saddle-node (type-I intermittency) it is tangent to the diagonal at the laminar channel."""
    x = np.asarray(series, dtype=float)
    return x[:-period], x[period:]


@dataclass
class Intermittency:
    """Laminar statistics against the distance from the onset, and what they say.

    Type-I (Pomeau-Manneville) intermittency: laminar phases near a lost periodic orbit
    interrupted by chaotic bursts; the mean laminar length scales as eps^-1/2 with the
    distance eps from the saddle-node, the laminar fraction falls past the onset, and the
    chaotic reinjection scatters the laminar lengths. A torus route fails the last test: its
    "laminar" stretches recur with the slow frequency, all of about one length.
    """
    onset: float
    distance: np.ndarray              # eps = value - onset, per point used in the fit
    period: np.ndarray                # base period per point (returns)
    mean_length: np.ndarray           # returns
    length_cv: np.ndarray             # coefficient of variation of the lengths per point
    n_phases: np.ndarray
    fraction: np.ndarray              # laminar fraction per point
    exponent: float                   # -d log(mean length) / d log(eps)
    exponent_err: float               # standard error of the fitted exponent
    tol: float
    checks: dict                      # name -> bool
    settling: tuple = ()              # values left out: their series still converges

    @property
    def type_i(self) -> bool:
        return bool(self.checks) and all(self.checks.values())

    def to_dict(self) -> dict:
        return {'onset': self.onset, 'distance': self.distance.tolist(),
                'period': self.period.tolist(), 'mean_length': self.mean_length.tolist(),
                'length_cv': self.length_cv.tolist(), 'n_phases': self.n_phases.tolist(),
                'fraction': self.fraction.tolist(), 'exponent': self.exponent,
                'exponent_err': self.exponent_err, 'tol': self.tol, 'checks': self.checks,
                'settling': list(self.settling), 'type_i': self.type_i}


TYPE_I_EXPONENT = 0.5


def fit_power_law(eps: ArrayLike, mean: ArrayLike, sem: ArrayLike) -> tuple[float, float]:
    """Weighted least squares of log(mean) = a - b log(eps) with sigma = sem / mean.
    Returns (b, standard error of b); the error is scaled up by the reduced chi-square when
    the points scatter more than their errors say."""
    x = np.log(np.asarray(eps, float))
    y = np.log(np.asarray(mean, float))
    sig = np.maximum(np.asarray(sem, float) / np.asarray(mean, float), 1e-12)
    w = 1.0 / sig ** 2
    a_mat = np.c_[np.ones_like(x), x]
    cov = np.linalg.inv(a_mat.T @ (a_mat * w[:, None]))
    coef = cov @ (a_mat.T @ (w * y))
    dof = len(x) - 2
    chi2 = float(np.sum(w * (y - a_mat @ coef) ** 2) / dof) if dof > 0 else 1.0
    return float(-coef[1]), float(np.sqrt(cov[1, 1] * max(1.0, chi2)))


def settling(series: ArrayLike, period: int | None = None, ratio: float = 0.1) -> bool:
    """True when the repeat error over the base period still falls tenfold from the first to
    the last quarter of the record: an orbit being reached, whose "laminar" stretches are its
    transient."""
    x = _as_returns(series)
    k = base_period(x) if period is None else int(period)
    err = _repeat_error(x, k)
    q = len(err) // 4
    if q < 2:
        return False
    return bool(np.median(err[-q:]) < ratio * np.median(err[:q]))


def intermittency(series_by_value: Mapping[float, ArrayLike], onset: float,
                  tol: float | None = None, period: int | None = None, min_phases: int = 5,
                  max_err: float = 0.15, min_cv: float = 0.25) -> Intermittency:
    """Laminar statistics of return series past an onset (a value where periodic motion is
    lost). series_by_value: {parameter value: 1-D return series}; values at or below the
    onset are ignored. tol: the laminar channel's width (unit of the series; default 1 % of
    the largest repeat error over the base period in any series, one width for all values);
    period: None adapts the base period to each value. A value enters the fit with at least
    ``min_phases`` complete laminar phases and a settled series (``settling``: values whose
    record still converges to an orbit are left out and listed).

    checks: 'scaling' (the fitted exponent within 2 standard errors of 1/2, the error at most
    max_err, three or more values), 'falling' (the laminar fraction falls with the distance
    from the onset, by at least 0.1 over the range), 'irregular' (median coefficient of
    variation of the laminar lengths at least min_cv: chaotic reinjection, not a torus).
    """
    vals = sorted(v for v in series_by_value if v > onset)
    if not vals:
        raise AnalysisError('intermittency statistics need series at values past the onset '
                            f'{onset:g}; got none')
    unsettled = tuple(v for v in vals if settling(series_by_value[v], period))
    vals = [v for v in vals if v not in unsettled]
    if tol is None:
        # The channel is scaled by the bursts (the largest repeat error over the base
        # period), not by the range, which a large base orbit would set.
        worst = 0.0
        for v in vals:
            x = _as_returns(series_by_value[v])
            k = base_period(x) if period is None else int(period)
            if len(x) > k:
                worst = max(worst, float(np.max(_repeat_error(x, k))))
        tol = 0.01 * worst or 1e-12
    rows = []
    for v in vals:
        lp = laminar_phases(series_by_value[v], period=period, tol=tol)
        n = len(lp.lengths)
        if n < min_phases:
            continue
        m = float(np.mean(lp.lengths))
        sd = float(np.std(lp.lengths, ddof=1)) if n > 1 else 0.0
        rows.append((v - onset, lp.period, m, sd / m if m else 0.0, n, lp.fraction,
                     sd / np.sqrt(n)))
    cols = [np.array(c) for c in zip(*rows)] if rows else [np.zeros(0)] * 7
    eps, per, mean, cv, n_ph, frac, sem = cols
    checks = {}
    exponent = err = float('nan')
    if len(eps) >= 3:
        exponent, err = fit_power_law(eps, mean, np.maximum(sem, 1e-3 * mean))
        checks['scaling'] = bool(err <= max_err
                                 and abs(exponent - TYPE_I_EXPONENT) <= 2 * err)
        slope = np.polyfit(np.log(eps), frac, 1)[0]
        checks['falling'] = bool(slope < 0 and frac[0] - frac[-1] >= 0.1)
        checks['irregular'] = bool(np.median(cv) >= min_cv)
    return Intermittency(float(onset), eps, per.astype(int), mean, cv, n_ph.astype(int), frac,
                         exponent, err, float(tol), checks, unsettled)
