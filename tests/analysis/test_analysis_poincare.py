"""Poincaré sections and the P/QP/C classifier on signals with a known answer."""
import numpy as np
import pytest

from support.synthetic import logistic_map
from dualrotor_ros.analysis import (AnalysisError, classify_motion, closed_curve_fraction,
                                    equivalent_period, poincare_section)

F1 = 50.0
FS = 200 * F1
RHO = (np.sqrt(5) - 1) / 2           # golden mean: as far from rational as it gets


def _run(n_rev):
    t = np.arange(int(n_rev * FS / F1) + 1) / FS
    kp = np.arange(n_rev + 1) / F1
    return t, kp


def test_quasi_periodic_signal_gives_a_closed_curve():
    t, kp = _run(300)
    w1, w2 = 2 * np.pi * F1, 2 * np.pi * F1 * RHO
    x = 10e-6 * np.cos(w1 * t) + 3e-6 * np.cos(w2 * t)
    y = 10e-6 * np.sin(w1 * t) + 2e-6 * np.sin(w2 * t + 0.5)
    pm = poincare_section(t, np.column_stack([x, y]), kp_inner=kp, at='inner', probes=('x', 'y'))
    assert len(pm.points) == 301 and pm.period_s == pytest.approx(1 / F1)
    # The section is the ellipse (10 + 3 cos, 2 sin(. + 0.5)) traced by the slow frequency.
    assert np.ptp(pm.points_um[:, 0]) == pytest.approx(6.0, rel=1e-3)
    cls = classify_motion(pm.points)
    assert cls.label == 'QP' and cls.kind == 'quasi-periodic'
    assert cls.evidence['curve_fraction'] > 0.7 and cls.evidence['zero_one_K'] < 0.2
    assert classify_motion(pm.points, lyapunov=0.05).label == 'QP'


def test_period_three_subharmonic_is_p3():
    t, kp = _run(120)
    w1 = 2 * np.pi * F1
    x = 10e-6 * np.cos(w1 * t) + 4e-6 * np.cos(w1 / 3 * t + 0.3)
    y = 10e-6 * np.sin(w1 * t) + 4e-6 * np.sin(w1 / 3 * t + 0.3)
    pm = poincare_section(t, np.column_stack([x, y]), kp_inner=kp, discard=10)
    cls = pm.classify()
    assert (cls.label, cls.period, cls.kind) == ('P3', 3, 'periodic')
    assert cls.evidence['nearest_repeat_um'] < 2e-3


def test_p3_sequence_and_tolerance():
    base = np.array([[1e-6, 2e-6, 0], [3e-6, -1e-6, 1e-7], [0.5e-6, 0, -1e-6]])
    pts = np.tile(base, (40, 1))
    assert classify_motion(pts).label == 'P3'
    noisy = pts + np.random.default_rng(0).uniform(-0.9e-9, 0.9e-9, pts.shape)
    assert classify_motion(noisy).label == 'P3'          # within 2 nm
    assert classify_motion(pts + np.random.default_rng(0).normal(0, 2e-8, pts.shape),
                           lyapunov=-3.0).label == 'P~'


def _logistic(n, r=4.0, x0=0.3, skip=100):
    return logistic_map(n, r, x0, skip)


def test_logistic_map_embedded_is_chaotic():
    x = _logistic(301) * 20e-6
    pts = np.column_stack([x[:-1], np.roll(x, 7)[:-1], x[1:]])
    cls = classify_motion(pts)
    assert (cls.label, cls.kind) == ('C', 'chaotic') and cls.evidence['zero_one_K'] > 0.8
    assert classify_motion(pts, lyapunov=5.0).label == 'C'


def test_random_cloud_fails_the_curve_test():
    pts = np.random.default_rng(3).normal(size=(200, 2)) * 1e-6
    frac = closed_curve_fraction(pts)
    assert 0.1 < frac < 0.5
    assert classify_motion(pts, lyapunov=1.5).label == 'C~'
    assert classify_motion(pts, lyapunov=0.5).label == 'QP*'
    assert classify_motion(pts).label == 'C'


def test_equivalent_period_of_the_s2_speeds():
    t_eq, q, p = equivalent_period(10000 / 60, 12000 / 60)
    assert t_eq == pytest.approx(0.03) and (q, p) == (5, 6)
    with pytest.raises(AnalysisError, match='not close to a ratio of small integers'):
        equivalent_period(1.0, np.pi / 2, max_den=10)


def test_section_every_t_eq_is_period_one():
    # Both rotors' 1X at the 1.2 ratio: periodic with T_eq = 5 T_I, so P1 at T_eq, P5 at KP.
    f2 = 1.2 * F1
    t, kp1 = _run(200)
    kp2 = np.arange(int(t[-1] * f2) + 1) / f2
    x = 10e-6 * np.cos(2 * np.pi * F1 * t) + 6e-6 * np.cos(2 * np.pi * f2 * t)
    y = 10e-6 * np.sin(2 * np.pi * F1 * t) + 6e-6 * np.sin(2 * np.pi * f2 * t)
    sig = np.column_stack([x, y])
    pm = poincare_section(t, sig, kp1, kp2, at='teq')
    assert pm.revs_per_point == 5 and pm.period_s == pytest.approx(5 / F1)
    assert pm.classify().label == 'P1'
    assert poincare_section(t, sig, kp1, kp2, at='inner').classify().label == 'P5'
    assert poincare_section(t, sig, kp1, kp2, at='outer').classify().label == 'P6'


def test_too_few_points_and_missing_keyphasor():
    t, kp = _run(3)
    sig = np.zeros((len(t), 2))
    with pytest.raises(AnalysisError, match=r'gives 3 point\(s\).*needs at least 4'):
        poincare_section(t, sig, kp_inner=kp[:3], at='inner')
    with pytest.raises(AnalysisError, match='keyphasors of both rotors'):
        poincare_section(t, sig, kp_inner=kp, at='teq')
