"""How sure a motion class is, and whether two runs ended on the same attractor.

``assess`` combines what each kind of motion must show (docs/model.md §9-10):
  * periodic (Pk): the returns repeat within 2 nm in window B, after a doubled transient,
    with window A periodic or still contracting towards it (P~);
  * quasi-periodic: a closed Poincaré curve, the strongest line of the return series
    incommensurate with the section, and lambda within its uncertainty of zero;
  * chaotic: lambda > 0 by more than twice its standard error, a flat (broadband) spectrum of
    the returns and the 0-1 test's K above 0.5 (on window B's x_I returns as they are when
    they repeat within 2 nm, else differenced over the base period; see ``zero_one_series``);
  * forced quasi-periodic (QPf, only where the forcing has frequencies incommensurate with
    T_eq): stable (lambda + 2 sigma < 0), neither repeating nor contracting, in both windows.
The spectra are of the returns differenced over the base period (1, 2 or 4 returns), which
removes the base orbit's own lines.
A class whose P/Q/C group changes between the two windows is 'U' (unsettled); 'P~' (contracting,
not converged) is its own kind and never counts as periodic. Every class gets 'firm' (all of
its kind's evidence holds) or 'weak'.

``same_attractor`` and ``coexisting`` compare the returns of runs that started differently
(static equilibrium, continuation up, continuation down) at the same parameter value.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from dualrotor_ros.analysis.chaos import zero_one_test
from dualrotor_ros.analysis.poincare import classify_motion, repeat_period, section_spectrum

KIND_OF = {'P': 'periodic', 'Q': 'quasi-periodic', 'C': 'chaotic', 'U': 'unsettled',
           '~': 'not converged', 'F': 'forced quasi-periodic'}
FLAT_BROADBAND = 0.1       # spectral flatness of the returns above which the spectrum is broadband
K_CHAOS = 0.5              # 0-1 test threshold
REPEAT_TOL = 2e-9          # m: the periodicity tolerance, also the 0-1 test's resolution
ZERO_ONE_MIN = 40          # returns


def group(label: str) -> str:
    """'P', 'Q', 'C', 'U' or '~' (not converged) of a class label ('' -> '?')."""
    if not label:
        return '?'
    if label == 'P~':
        return '~'
    if label == 'QPf':
        return 'F'
    return 'Q' if label.startswith('QP') else label[0]


def kind(label: str) -> str:
    return KIND_OF.get(group(label), 'failed')


def base_difference(x: ArrayLike, periods: Sequence[int] = (1, 2, 4)) -> tuple[np.ndarray, int]:
    """x_n - x_(n-k) for the k (of ``periods``) that leaves the least: removes the base
    orbit's own lines, so what remains is the torus line or the broadband part."""
    x = np.asarray(x, float)
    best = min((k for k in periods if len(x) > 3 * k),
               key=lambda k: np.sqrt(np.mean((x[k:] - x[:-k]) ** 2)), default=1)
    return x[best:] - x[:-best], best


def zero_one_series(late: np.ndarray, tol_m: float = REPEAT_TOL) -> tuple[np.ndarray, int]:
    """(series, k) for the 0-1 test from window B's returns (n, dof) in m: x_I as it is when
    the returns repeat within tol_m (k = 0; differencing an exact orbit would leave only its
    rounding noise, which reads as chaos), else x_I differenced over the base period k (a large
    base orbit would otherwise dominate and read regular whatever rides on it)."""
    late = np.asarray(late, float)
    if repeat_period(late, tol_m)[0] is not None:
        return late[:, 0], 0
    return base_difference(late[:, 0])


def zero_one_k(late: np.ndarray, tol_m: float = REPEAT_TOL) -> float | None:
    """K of the 0-1 test on window B's returns (None with fewer than ZERO_ONE_MIN)."""
    x, _ = zero_one_series(late, tol_m)
    if len(x) < ZERO_ONE_MIN:
        return None
    return zero_one_test(x, min_samples=ZERO_ONE_MIN, resolution=tol_m).K


def is_firm(g: str, two_windows: bool, first_group: str, curve_passed: bool | None,
            commensurate: bool | None, flatness: float | None, lam: float | None,
            lam_err: float | None, k01: float | None) -> bool:
    """Whether a class of group g has all of its kind's evidence (module docstring)."""
    err = lam_err if lam_err is not None and math.isfinite(lam_err) else 0.0
    if g == 'P':                # window A periodic or contracting towards it (P~)
        return bool(two_windows and first_group in ('P', '~'))
    if g == 'Q':
        return bool(curve_passed and commensurate is False and flatness is not None
                    and flatness < FLAT_BROADBAND and lam is not None
                    and abs(lam) <= 1.0 + 2 * err)
    if g == 'F':
        return bool(two_windows and lam is not None and lam + 2 * err < 0.0)
    if g == 'C':
        return bool(lam is not None and lam - 2 * err > 0.0 and flatness is not None
                    and flatness > FLAT_BROADBAND and k01 is not None and k01 > K_CHAOS)
    return False


def assess(points_a: ArrayLike, points_b: ArrayLike | None = None, lam: float | None = None,
           lam_err: float | None = None, keyphasor_x: ArrayLike | None = None,
           forced_quasiperiodic: bool = False) -> tuple[str, str, dict]:
    """Class, kind, confidence and the evidence numbers of a run's Poincaré returns.

    points_a, points_b: (n, dof) returns in m of the first window and of the window after the
    doubled transient (None: one window only). lam, lam_err: lambda and its standard error, 1/s.
    keyphasor_x: unused (kept for callers); the 0-1 test runs on the T_eq returns, because the
    turn-by-turn series carries rotor II's T_eq pattern.
    """
    late = points_b if points_b is not None else points_a
    kw = {'forced_quasiperiodic': forced_quasiperiodic}
    cls_a = classify_motion(points_a, lyapunov=lam, **kw)
    cls = classify_motion(late, lyapunov=lam, **kw) if points_b is not None else cls_a
    label = cls.label
    settled = ('P', 'Q', 'C', 'F')
    if (points_b is not None and group(cls_a.label) in settled and group(cls.label) in settled
            and group(cls_a.label) != group(cls.label)):
        label = 'U'
    ev = {'class_first': cls_a.label, 'class_late': cls.label, 'period': cls.period,
          'curve_frac': cls.evidence.get('curve_fraction')}
    diff, k_base = base_difference(late[:, 0])
    spec = section_spectrum(diff) if len(diff) >= 16 else None
    zo = zero_one_k(late)
    ev['base_k'] = k_base
    ev.update({'rotation': spec['rotation'] if spec else None,
               'commensurate': spec['commensurate'] if spec else None,
               'flatness': spec['flatness'] if spec else None, 'K01': zo})
    firm = is_firm(group(label), points_b is not None, group(cls_a.label),
                   cls.evidence.get('curve_passed'), ev['commensurate'], ev['flatness'], lam,
                   lam_err, zo)
    ev['confidence'] = 'firm' if firm else 'weak'
    return label, kind(label), ev


def reassess(row: Mapping, late: np.ndarray, two_windows: bool) -> tuple[str, float | None]:
    """(confidence, K01) of a sweep CSV row from its stored evidence and window B's returns
    late (n, dof) m, by the rules of ``assess``: the verdicts can be re-derived from the
    tables without re-simulating. two_windows: the run had the doubled-transient check."""
    commensurate = {'True': True, 'False': False}.get(row.get('commensurate'))
    curve = row.get('curve_frac')
    k01 = zero_one_k(late) if late is not None and len(late) else None
    firm = is_firm(group(row['class']), two_windows, group(row.get('class_first') or ''),
                   curve is not None and curve >= 0.6, commensurate, row.get('flatness'),
                   row.get('lambda_per_s'), row.get('lambda_err_per_s'), k01)
    return ('firm' if firm else 'weak'), k01


def still_settling(x: ArrayLike, ratio: float = 0.85) -> bool:
    """Whether a return series x (n,) is still converging: the rms of its base difference
    over the second half below ``ratio`` of that over the first half (a settled torus or
    strange attractor keeps it level; an orbit being approached shrinks it)."""
    x = np.asarray(x, float)
    if len(x) < 20:
        return False
    d, _ = base_difference(x)
    h = len(d) // 2
    first = np.sqrt(np.mean(d[:h] ** 2))
    return bool(first > 0 and np.sqrt(np.mean(d[h:] ** 2)) < ratio * first)


def branch_confidence(row: Mapping, returns: ArrayLike) -> tuple[str, float | None]:
    """(confidence, K01) of a continuation row with lambda, its window (n, dof) m split in two
    halves that stand for windows A and B of a static start (``reassess``)."""
    pts = np.asarray(returns, float)
    if row.get('lambda_per_s') is None or len(pts) < 2 * ZERO_ONE_MIN:
        return 'weak', row.get('K01')
    half = len(pts) // 2
    first = classify_motion(pts[:half], lyapunov=row['lambda_per_s'],
                            forced_quasiperiodic=row['class'] == 'QPf').label
    return reassess(dict(row, class_first=first), pts[half:], True)


def _coords(points):
    p = np.asarray(points, float)
    return p if p.ndim == 2 else p[:, None]


def attractor_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Symmetric mean nearest-neighbour distance between two return sets (same unit)."""
    a, b = _coords(a), _coords(b)
    d_ab = cKDTree(b).query(a)[0].mean()
    d_ba = cKDTree(a).query(b)[0].mean()
    return float(max(d_ab, d_ba))


def _family(k):
    # A periodic orbit not yet reached (P~) is compared with the periodic ones, loosely.
    return 'periodic' if k == 'not converged' else k


def same_attractor(a: ArrayLike, b: ArrayLike, kind_a: str | None = None,
                   kind_b: str | None = None, tol: float = 5e-8, rel: float = 0.15) -> bool:
    """True when two return sets lie on one attractor: same kind (when given; a P~ run counts
    as periodic), and then either (both exactly periodic) a mean nearest-neighbour distance
    between the sets within tol (absolute, the unit of the points), or (otherwise) means that
    agree, coordinate by coordinate, within tol + rel times the larger range of that
    coordinate (0.15: about three standard errors of the mean of 50 returns spread over
    it; at least a fifth of the largest range). A sampled torus or strange
    attractor is covered only as finely as its few returns, so two samples of one attractor
    need not lie near each other point by point; their means do."""
    if kind_a and kind_b and _family(kind_a) != _family(kind_b):
        return False
    a, b = _coords(a), _coords(b)
    if kind_a == kind_b == 'periodic':          # finite point sets: they must match
        return attractor_distance(a, b) <= tol
    spread = np.maximum(np.ptp(a, axis=0), np.ptp(b, axis=0))     # per coordinate
    # A coordinate that barely moves is judged on a fifth of the largest range instead.
    spread = np.maximum(spread, 0.2 * spread.max())
    shift = np.abs(a.mean(axis=0) - b.mean(axis=0))
    return bool(np.all(shift <= tol + rel * spread))


def coexisting(branches: Mapping[str, Mapping[float, tuple[str, ArrayLike]]], tol: float = 5e-8,
               rel: float = 0.15,
               comparable: Sequence[str] = ('periodic', 'not converged', 'quasi-periodic',
                                            'chaotic', 'forced quasi-periodic'),
               by_kind: bool = True) -> dict[float, list[list[str]]]:
    """Values where runs from different starts end on different attractors.

    branches: {start name: {value: (kind, returns (n, dof))}}. Runs whose kind is not in
    ``comparable`` (unsettled, failed) are left out of the comparison; a not-converged run
    counts as periodic with the loose tolerance of a sampled set.
    by_kind=False compares by geometry alone (two exact periodic sets point by point, anything
    else by its mean), for runs classified on different evidence (with and without lambda).
    Returns {value: [groups of start names, one group per distinct attractor]} for the values
    with two or more attractors.
    """
    values = sorted({v for runs in branches.values() for v in runs})
    out = {}
    for v in values:
        runs = [(name, runs[v]) for name, runs in branches.items()
                if v in runs and runs[v][0] in comparable]
        groups = []
        for name, (k, pts) in runs:
            for g in groups:
                k0, p0 = g['ref']
                kinds = (k0, k) if by_kind else (None, None)
                if k0 == k == 'periodic':
                    kinds = (k0, k)         # exact sets: compared point by point
                if same_attractor(p0, pts, *kinds, tol, rel):
                    g['names'].append(name)
                    break
            else:
                groups.append({'ref': (k, pts), 'names': [name]})
        if len(groups) > 1:
            out[v] = [g['names'] for g in groups]
    return out
