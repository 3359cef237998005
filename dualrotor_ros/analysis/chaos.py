"""The 0-1 test for chaos (Gottwald & Melbourne), from measured data alone.

Follows Gottwald & Melbourne, "On the implementation of the 0-1 test for chaos", SIAM J. Appl.
Dyn. Syst. 8 (2009) 129-145: translation variables p, q for random c in (pi/5, 4pi/5), the
modified mean-square displacement D_c(n) = M_c(n) - V_osc(c, n), and K_c = corr(n, D_c(n)) for
n <= n_cut = N/10; K = median over c. K near 0: regular; K near 1: chaotic.

Feed it once-per-revolution or Poincaré samples: an oversampled continuous signal looks
regular at the sampling scale and gives K near 0 whatever the dynamics.
"""
from dataclasses import dataclass

import numpy as np

from .errors import AnalysisError


@dataclass
class ZeroOneResult:
    K: float                          # median of K_c
    K_c: np.ndarray
    c: np.ndarray
    n_samples: int
    n_cut: int

    @property
    def verdict(self):
        return 'chaotic' if self.K > 0.5 else 'regular'

    def to_dict(self):
        return {'K': self.K, 'verdict': self.verdict, 'n_samples': self.n_samples,
                'n_cut': self.n_cut,
                'K_c_quartiles': np.percentile(self.K_c, [25, 50, 75]).tolist()}


def zero_one_test(phi, n_c=100, n_cut=None, seed=0, min_samples=100):
    """0-1 test of the scalar series phi (any unit). Returns ZeroOneResult."""
    phi = np.asarray(phi, dtype=float).ravel()
    phi = phi[np.isfinite(phi)]
    n_total = len(phi)
    if n_total < min_samples:
        raise AnalysisError(
            f'the 0-1 test needs at least {min_samples} once-per-rev or Poincaré samples '
            f'(about 1000 for a firm verdict); got {n_total}. Record more revolutions.')
    if np.ptp(phi) == 0:
        # A constant series is a fixed point: perfectly regular.
        return ZeroOneResult(0.0, np.zeros(n_c), np.zeros(n_c), n_total, 0)
    n_cut = n_total // 10 if n_cut is None else int(n_cut)
    n_sum = n_total - n_cut           # every M_c(n) averages over the same N - n_cut starts
    rng = np.random.default_rng(seed)
    c = rng.uniform(np.pi / 5, 4 * np.pi / 5, n_c)
    j = np.arange(1, n_total + 1)
    phase = np.outer(c, j)
    p = np.cumsum(phi * np.cos(phase), axis=1)
    q = np.cumsum(phi * np.sin(phase), axis=1)
    n = np.arange(1, n_cut + 1)
    m = np.empty((n_c, n_cut))
    for k, nn in enumerate(n):
        dp = p[:, nn:nn + n_sum] - p[:, :n_sum]
        dq = q[:, nn:nn + n_sum] - q[:, :n_sum]
        m[:, k] = np.mean(dp * dp + dq * dq, axis=1)
    # Remove the bounded oscillatory term so that K converges faster (GM 2009, eq. 3.2).
    v_osc = np.mean(phi) ** 2 * (1 - np.cos(np.outer(c, n))) / (1 - np.cos(c))[:, None]
    d = m - v_osc
    nc = n - n.mean()
    dc = d - d.mean(axis=1, keepdims=True)
    denom = np.sqrt(np.sum(nc ** 2) * np.sum(dc ** 2, axis=1))
    kc = np.where(denom > 0, (dc @ nc) / np.where(denom > 0, denom, 1.0), 0.0)
    return ZeroOneResult(float(np.median(kc)), kc, c, n_total, n_cut)
