"""Poincaré sections and the periodic-k / quasi-periodic / chaotic motion classifier.

Sections are stroboscopic: at the keyphasor of either rotor, or every equivalent period
T_eq = lcm(T_I, T_II) (docs/model.md §8: 5 T_I = 6 T_II at the 1.2 speed ratio), taken from the
inner keyphasor as every q-th turn so that speed drift does not smear the section.

The classifier follows the recipe behind the reference results (docs/model.md §10):
  * Pk: every coordinate repeats after k returns (k = 1..30) within 2 nm;
  * with a Lyapunov exponent lambda (1/s): lambda < -0.5 -> P~ (contracting, not converged);
    lambda > 2 -> C; lambda <= 1 -> QP if the closed-curve test passes, else QP*;
    1 < lambda <= 2 -> QP if it passes, else C~;
  * closed-curve test: normalise the (x_I, y_I) points, take each point's two nearest
    neighbours; on a smooth closed curve they lie on opposite sides, so it passes when >= 60 %
    of the points have cos(angle) < -0.5.
Without lambda (measured data) the 0-1 test on the first coordinate takes lambda's place:
K > 0.5 -> C; else QP if the curve test passes, QP* if not.
``section_spectrum`` adds the spectral evidence: the strongest line of the return series and
whether it is commensurate with the section (a QP torus gives a sharp incommensurate line),
and the spectral flatness (broadband chaos gives a flat spectrum, lines give ~0).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from .chaos import zero_one_test
from .errors import AnalysisError
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm

if TYPE_CHECKING:
    from .recording import Recording

KINDS = {'P': 'periodic', 'Q': 'quasi-periodic', 'C': 'chaotic'}


@dataclass
class Classification:
    label: str                        # 'P4', 'P~', 'QP', 'QP*', 'C', 'C~'
    kind: str                         # 'periodic', 'quasi-periodic' or 'chaotic'
    period: int = None                # k of Pk
    evidence: dict = field(default_factory=dict)

    def __str__(self):
        return f'{self.label} ({self.kind})'

    def to_dict(self) -> dict:
        return {'label': self.label, 'kind': self.kind, 'period': self.period,
                'evidence': self.evidence}


def _kind(label):
    return KINDS['Q' if label.startswith('QP') else label[0]]


def repeat_period(points: ArrayLike, tol_m: float = 2e-9,
                  k_max: int = 30) -> tuple[int | None, dict[int, float]]:
    """(smallest k whose returns all repeat within tol_m or None, {k: max return distance})."""
    pts = np.asarray(points, dtype=float)
    dist = {}
    for k in range(1, min(k_max, len(pts) // 2) + 1):
        dist[k] = float(np.max(np.abs(pts[k:] - pts[:-k])))
        if dist[k] <= tol_m:
            return k, dist
    return None, dist


def closed_curve_fraction(xy: ArrayLike) -> float:
    """Fraction of points whose two nearest neighbours lie on opposite sides (cos < -0.5)."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 4:
        return 0.0
    sd = xy.std(axis=0)
    z = (xy - xy.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
    _, idx = cKDTree(z).query(z, k=3)
    a, b = z[idx[:, 1]] - z, z[idx[:, 2]] - z
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (na > 0) & (nb > 0)
    cos = np.where(ok, np.sum(a * b, axis=1) / np.where(ok, na * nb, 1.0), 1.0)
    return float(np.mean(cos < -0.5))


def _contracting(pts, ratio=0.1, k_max=8):
    """True when, for some period k <= k_max, the repeat error falls tenfold from the first to
    the last quarter of the window."""
    for k in range(1, k_max + 1):
        if len(pts) < 4 * k + 8:
            break
        d = np.max(np.abs(pts[k:] - pts[:-k]), axis=1)
        q = len(d) // 4
        if np.median(d[-q:]) < ratio * np.median(d[:q]):
            return True
    return False


def classify_motion(points: ArrayLike, lyapunov: float | None = None, tol_m: float = 2e-9,
                    k_max: int = 30, curve_dofs: tuple[int, int] = (0, 1),
                    curve_pass: float = 0.6, forced_quasiperiodic: bool = False) -> Classification:
    """Classify Poincaré points (n_points, n_dof) in m, with an optional lambda in 1/s.

    forced_quasiperiodic: the forcing itself has frequencies incommensurate with the section
    (e.g. VC lines of real bearing geometry). A stable (lambda < -0.5) response that does not
    repeat and does not contract is then a forced torus, 'QPf', not 'P~'.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts[:, None]
    if len(pts) < 4 or not np.all(np.isfinite(pts)):
        raise AnalysisError(f'classification needs at least 4 finite Poincaré points, got '
                            f'{len(pts)} ({np.sum(~np.isfinite(pts))} non-finite values)')
    k, dist = repeat_period(pts, tol_m, k_max)
    near_k = min(dist, key=dist.get) if dist else None
    ev = {'n_points': len(pts), 'tol_m': tol_m,
          'spread_um': (np.ptp(pts, axis=0) * UM).tolist(),
          'nearest_repeat_k': near_k,
          'nearest_repeat_um': dist[near_k] * UM if near_k else None,
          'lambda_per_s': lyapunov}
    if k is not None:
        return Classification(f'P{k}', 'periodic', k, ev)
    cols = [c for c in curve_dofs if c < pts.shape[1]]
    frac = closed_curve_fraction(pts[:, cols]) if len(cols) == 2 else 0.0
    ev['curve_fraction'] = frac
    ev['curve_passed'] = passed = frac >= curve_pass
    # A contracting sequence (repeat error falling tenfold from the first to the last quarter)
    # is a periodic orbit not yet reached: measured data show it without lambda.
    ev['contracting'] = contracting = _contracting(pts)
    if lyapunov is None and contracting:
        return Classification('P~', 'periodic', None, ev)
    if lyapunov is not None:
        lam = float(lyapunov)
        if lam < -0.5:
            label = 'QPf' if forced_quasiperiodic and not contracting else 'P~'
        elif lam > 2.0:
            label = 'C'
        elif lam <= 1.0:
            label = 'QP' if passed else 'QP*'
        else:
            label = 'QP' if passed else 'C~'
    else:
        if len(pts) >= 50:
            zo = zero_one_test(pts[:, 0], min_samples=50)
            ev['zero_one_K'] = zo.K
            chaotic = zo.K > 0.5
            label = 'C' if chaotic else ('QP' if passed else 'QP*')
        else:
            ev['zero_one_K'] = None
            label = 'QP' if passed else 'C~'
    return Classification(label, _kind(label), None, ev)


def _nearest_fraction(nu, max_den):
    best = None
    for q in range(1, max_den + 1):
        p = round(nu * q)
        err = abs(nu - p / q)
        if best is None or err < best[0] - 1e-15:
            best = (err, p, q)
    return best


def section_spectrum(series: ArrayLike, max_den: int = 4, line_bins: int = 2) -> dict:
    """Spectral evidence of a return series (one value per return, any unit).

    Returns a dict: 'rotation' (frequency of the strongest line in cycles per return, 0-0.5),
    'line_fraction' (power within line_bins of it over the total, mean removed),
    'commensurate' (the line lies within 1 bin of p/q with q <= max_den: the base orbits' own
    lines; finer fractions cannot be told from irrational ones in a few hundred returns),
    'nearest_fraction' ('p/q'), 'flatness' (geometric / arithmetic mean of the power spectrum:
    about 0.56 for white noise, near 0 for lines), 'n' (returns used).
    """
    x = np.asarray(series, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 16:
        raise AnalysisError(f'a section spectrum needs at least 16 returns, got {len(x)}')
    x = x - x.mean()
    if not np.any(x):
        return {'rotation': 0.0, 'line_fraction': 1.0, 'commensurate': True,
                'nearest_fraction': '0/1', 'flatness': 0.0, 'n': len(x)}
    w = np.hanning(len(x))
    power = np.abs(np.fft.rfft(x * w)) ** 2
    freq = np.fft.rfftfreq(len(x))
    power, freq = power[1:], freq[1:]
    k = int(np.argmax(power))
    lo, hi = max(0, k - line_bins), min(len(power), k + line_bins + 1)
    # Parabolic interpolation of the peak bin in log power for a sub-bin line frequency.
    df = freq[1] - freq[0] if len(freq) > 1 else 1.0
    nu = freq[k]
    if 0 < k < len(power) - 1:
        a, b, c = np.log(power[k - 1:k + 2] + 1e-300)
        den = a - 2 * b + c
        if den < 0:
            nu += 0.5 * (a - c) / den * df
    err, p, q = _nearest_fraction(nu, max_den)
    positive = power[power > 0]
    flat = float(np.exp(np.mean(np.log(positive))) / np.mean(power)) if len(positive) else 0.0
    return {'rotation': float(nu), 'line_fraction': float(power[lo:hi].sum() / power.sum()),
            'commensurate': bool(err <= df), 'nearest_fraction': f'{p}/{q}',
            'flatness': flat, 'n': len(x)}


@dataclass
class PoincareMap:
    t_s: np.ndarray                   # section instants
    points: np.ndarray                # (n_points, n_probes) in m
    probes: tuple
    at: str                           # 'inner', 'outer' or 'teq'
    revs_per_point: int = 1           # inner-rotor turns between points (q for T_eq)
    period_s: float = None            # mean time between points

    @property
    def points_um(self) -> np.ndarray:
        return self.points * UM

    def classify(self, lyapunov: float | None = None, **kw: Any) -> Classification:
        return classify_motion(self.points, lyapunov, **kw)

    def to_dict(self) -> dict:
        return {'at': self.at, 'probes': list(self.probes), 'revs_per_point': self.revs_per_point,
                'period_s': self.period_s, 't_s': self.t_s.tolist(),
                'points_um': self.points_um.tolist()}


def equivalent_period(f_inner_hz: float, f_outer_hz: float, max_den: int = 30,
                      rel_tol: float = 1e-4) -> tuple[float, int, int]:
    """(T_eq s, q inner turns, p outer turns) with q T_I = p T_II = T_eq."""
    ratio = f_outer_hz / f_inner_hz
    frac = Fraction(ratio).limit_denominator(max_den)
    if abs(float(frac) - ratio) > rel_tol * ratio:
        raise AnalysisError(
            f'the speed ratio {ratio:.6g} is not close to a ratio of small integers '
            f'(nearest {frac} with denominator <= {max_den}), so T_eq = lcm(T_I, T_II) does not '
            'exist; sample at one rotor\'s keyphasor instead (quasi-periodic motion then shows '
            'as a closed curve)')
    q, p = frac.denominator, frac.numerator
    return q / f_inner_hz, q, p


def turn_ratio(kp_inner: ArrayLike, kp_outer: ArrayLike) -> float:
    """Outer turns per inner turn over the inner keyphasor span (exact under speed ramps)."""
    kp_i, kp_o = np.asarray(kp_inner, float), np.asarray(kp_outer, float)
    span = kp_i[[0, -1]].clip(kp_o[0], kp_o[-1])
    turns_o = np.diff(np.interp(span, kp_o, np.arange(len(kp_o))))[0]
    turns_i = np.diff(np.interp(span, kp_i, np.arange(len(kp_i))))[0]
    if turns_i <= 0:
        raise AnalysisError('the inner and outer keyphasors do not overlap in time')
    return turns_o / turns_i


def sample_at(t: ArrayLike, signals: ArrayLike, times: ArrayLike) -> np.ndarray:
    """Cubic-spline samples of signals (n, n_dof) at times (needs times inside t)."""
    spline = CubicSpline(t, signals, axis=0)
    return spline(times)


def poincare_section(t: ArrayLike, signals: ArrayLike, kp_inner: ArrayLike | None = None,
                     kp_outer: ArrayLike | None = None, at: str = 'inner', discard: int = 0,
                     probes: Sequence[str] = ()) -> PoincareMap:
    """Poincaré points of signals (n, n_dof) sampled at t, at a keyphasor or every T_eq.

    discard: section points dropped from the start (transient).
    """
    t = np.asarray(t, dtype=float)
    sig = np.asarray(signals, dtype=float)
    sig = sig[:, None] if sig.ndim == 1 else sig
    kp_of = {'inner': kp_inner, 'outer': kp_outer}
    q = 1
    if at in kp_of:
        kp = kp_of[at]
        if kp is None or len(kp) == 0:
            raise AnalysisError(f'a Poincaré section at the {at} keyphasor needs the {at} '
                                'rotor\'s keyphasor; none in the recording')
        times = np.asarray(kp, float)
    elif at == 'teq':
        if kp_inner is None or kp_outer is None or len(kp_inner) < 3 or len(kp_outer) < 3:
            raise AnalysisError('a section every T_eq needs the keyphasors of both rotors '
                                '(inner/keyphasor and outer/keyphasor) to know the speed ratio')
        _, q, _ = equivalent_period(1.0, turn_ratio(kp_inner, kp_outer))
        times = np.asarray(kp_inner, float)[::q]
    else:
        raise AnalysisError(f"unknown section '{at}'; choose inner, outer or teq")
    times = times[(times >= t[0]) & (times <= t[-1])][int(discard):]
    if len(times) < 4:
        raise AnalysisError(
            f'a Poincaré section at {at} gives {len(times)} point(s) in this window; the '
            'classifier needs at least 4 (100 or more recommended: 100 T_eq = 3 s at S2 speed)')
    pts = sample_at(t, sig, times)
    period = float(np.mean(np.diff(times))) if len(times) > 1 else None
    return PoincareMap(times, pts, tuple(probes), at, q, period)


def recording_poincare(rec: Recording, probes: Sequence[str], at: str = 'inner',
                       discard: int = 0) -> PoincareMap:
    need = {'inner': ('inner',), 'outer': ('outer',), 'teq': ('inner', 'outer')}.get(at, ())
    kps = {r: rec.keyphasor(r, minimum=3, why=f'a Poincaré section at {at}') for r in need}
    sig = np.column_stack([rec.probe(p) for p in probes])
    return poincare_section(rec.time(), sig, kps.get('inner'), kps.get('outer'), at, discard,
                            probes)
