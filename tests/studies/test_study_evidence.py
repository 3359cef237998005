"""Known answers for the confidence pieces: section spectrum, Lyapunov uncertainty, assess."""
import math

import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError, zero_one_test
from dualrotor_ros.analysis.poincare import classify_motion, section_spectrum
from support.synthetic import logistic_map
from dualrotor_ros.studies.evidence import (assess, base_difference, branch_confidence, group,
                                            kind, reassess, still_settling)
from dualrotor_ros.studies.lyapunov import exponent_uncertainty

GOLDEN = (math.sqrt(5) - 1) / 2


def _torus(n, rho=GOLDEN, r=1e-6):
    """Returns of a quasi-periodic motion: a circle of radius r (m) turned by 2 pi rho."""
    th = 2 * np.pi * rho * np.arange(n)
    pts = np.zeros((n, 4))
    pts[:, 0], pts[:, 1] = r * np.cos(th), r * np.sin(th)
    return pts


def test_section_spectrum_finds_an_irrational_rotation_and_the_flatness_of_noise():
    sp = section_spectrum(np.cos(2 * np.pi * 0.2 * GOLDEN * np.arange(400)))
    assert sp['rotation'] == pytest.approx(0.2 * GOLDEN, abs=1 / 400)
    assert not sp['commensurate'] and sp['flatness'] < 0.05
    locked = section_spectrum(np.cos(np.pi * np.arange(400)))     # period 2: line at 1/2
    assert locked['rotation'] == pytest.approx(0.5, abs=1 / 400) and locked['commensurate']
    white = section_spectrum(np.random.default_rng(0).standard_normal(4096))
    assert white['flatness'] == pytest.approx(np.exp(-np.euler_gamma), rel=0.1)   # 0.561
    with pytest.raises(AnalysisError, match='16 returns'):
        section_spectrum(np.ones(8))


def test_base_difference_removes_the_base_orbit():
    x = np.tile([1.0, -2.0], 50) + 1e-3 * np.cos(2 * np.pi * GOLDEN * np.arange(100))
    d, k = base_difference(x)
    assert k == 2 and np.max(np.abs(d)) < 3e-3


def test_batch_mean_uncertainty_of_iid_rates_is_sigma_over_sqrt_n():
    rates = np.random.default_rng(3).normal(0.0, 2.0, 5000)
    assert exponent_uncertainty(rates) == pytest.approx(2.0 / math.sqrt(5000), rel=0.6)
    assert math.isnan(exponent_uncertainty([1.0, 2.0]))


def test_assess_firm_quasi_periodic_torus():
    pts = _torus(128)
    label, k, ev = assess(pts[:64], pts[64:], lam=0.05, lam_err=0.1)
    assert (label, k, ev['confidence']) == ('QP', 'quasi-periodic', 'firm')
    assert not ev['commensurate']


def test_assess_firm_chaos_needs_positive_lambda_broadband_and_zero_one():
    x = logistic_map(500, r=3.99)
    pts = np.zeros((len(x), 4))
    pts[:, 0], pts[:, 1] = x * 1e-6, np.roll(x, 1) * 1e-6
    label, k, ev = assess(pts[:250], pts[250:], lam=8.0, lam_err=1.0)
    assert (group(label), k, ev['confidence']) == ('C', 'chaotic', 'firm')
    assert ev['K01'] > 0.8 and ev['flatness'] > 0.1
    # The same returns with a lambda indistinguishable from zero are not firm chaos.
    assert assess(pts[:250], pts[250:], lam=8.0, lam_err=5.0)[2]['confidence'] == 'weak'


def test_periodic_in_both_windows_is_firm_and_a_class_change_is_unsettled():
    p2 = np.zeros((80, 4))
    p2[::2, 0] = 1e-6
    assert assess(p2[:40], p2[40:], lam=-5.0, lam_err=0.5)[:2] == ('P2', 'periodic')
    assert assess(p2[:40], p2[40:], lam=-5.0)[2]['confidence'] == 'firm'
    assert assess(p2[:40], None, lam=-5.0)[2]['confidence'] == 'weak'   # one window only
    label, k, _ = assess(p2[:64], _torus(64), lam=0.1)
    assert (label, k) == ('U', 'unsettled')


def test_not_converged_is_never_periodic_and_forced_torus_needs_forced_forcing():
    # A P1 orbit approached geometrically: contracting, not yet within 2 nm.
    decay = 1e-6 * 0.9 ** np.arange(60)
    pts = np.zeros((60, 4))
    pts[:, 0] = decay
    label, k, _ = assess(pts[:30], pts[30:], lam=-3.0)
    assert label == 'P~' and k == 'not converged' and kind('P~') != 'periodic'
    assert classify_motion(pts).label == 'P~'          # without lambda: the contraction test
    torus = _torus(64, r=3e-8)
    assert classify_motion(torus, lyapunov=-3.0).label == 'P~'
    assert classify_motion(torus, lyapunov=-3.0, forced_quasiperiodic=True).label == 'QPf'
    assert kind('QPf') == 'forced quasi-periodic'


def test_exact_period_two_with_rounding_noise_has_a_small_zero_one_k():
    # The returns of an exact P2 orbit carry only rounding noise past the pattern; differenced
    # over the base period they were pure noise, and the 0-1 test read K 0.93-0.98.
    rng = np.random.default_rng(4)
    p2 = np.zeros((100, 4))
    p2[:, 0] = np.resize([-44.6786e-6, -50.9634e-6], 100) + 1e-13 * rng.standard_normal(100)
    p2[:, 1] = np.resize([3e-6, 1e-6], 100)
    label, _, ev = assess(p2[:50], p2[50:], lam=-5.0, lam_err=0.5)
    assert label == 'P2' and ev['confidence'] == 'firm'
    assert ev['K01'] is not None and ev['K01'] < 0.2
    noise = base_difference(p2[50:, 0])[0]          # what the 0-1 test used to be fed
    assert zero_one_test(noise, min_samples=40).K > 0.5


def test_periodic_after_a_contracting_first_window_is_firm_and_a_torus_first_is_not():
    p2 = np.zeros((80, 4))
    p2[::2, 0] = 1e-6
    decay = np.zeros((40, 4))
    decay[:, 0] = 1e-6 * 0.9 ** np.arange(40) + np.resize([0.0, 1e-6], 40)
    label, _, ev = assess(decay, p2[40:], lam=-5.0)
    assert label == 'P2' and ev['class_first'] == 'P~' and ev['confidence'] == 'firm'
    assert assess(_torus(40), p2[40:], lam=0.1)[0] == 'U'


def test_reassess_from_a_csv_row_gives_the_confidence_assess_gave():
    x = logistic_map(500, r=3.99)
    pts = np.zeros((len(x), 4))
    pts[:, 0], pts[:, 1] = x * 1e-6, np.roll(x, 1) * 1e-6
    label, _, ev = assess(pts[:250], pts[250:], lam=8.0, lam_err=1.0)
    row = {'class': label, 'class_first': ev['class_first'], 'curve_frac': ev['curve_frac'],
           'commensurate': str(ev['commensurate']), 'flatness': ev['flatness'],
           'lambda_per_s': 8.0, 'lambda_err_per_s': 1.0}
    # The tables keep window B rounded to 0.1 nm.
    conf, k01 = reassess(row, np.round(pts[250:] * 1e10) / 1e10, two_windows=True)
    assert conf == ev['confidence'] == 'firm' and k01 == pytest.approx(ev['K01'], abs=0.05)
    assert reassess(dict(row, lambda_err_per_s=5.0), pts[250:], True)[0] == 'weak'
    p2 = np.zeros((50, 4))
    p2[::2, 0] = 1e-6
    row_p = {'class': 'P2', 'class_first': 'P2'}
    assert reassess(row_p, p2, two_windows=True)[0] == 'firm'
    assert reassess(row_p, p2, two_windows=False)[0] == 'weak'


def test_still_settling_is_a_shrinking_base_difference_and_a_torus_is_not():
    n = 50
    # Converging on a P2 orbit by 1 % per return: the P2 difference falls to 0.99^25 = 0.78
    # of itself from the first half to the second (below 0.85).
    x = np.resize([0.0, 1e-6], n) + 1e-7 * 0.99 ** np.arange(n)
    assert still_settling(x)
    # By 0.2 % per return (second half at 0.95 of the first): settled enough.
    assert not still_settling(np.resize([0.0, 1e-6], n) + 1e-7 * 0.998 ** np.arange(n))
    assert not still_settling(_torus(n)[:, 0])          # a torus keeps its rms
    assert not still_settling(np.resize([0.0, 1e-6], 10))   # too short to tell


def test_a_long_continuation_window_split_in_halves_decides_firm_or_weak():
    p2 = np.zeros((80, 4))
    p2[::2, 0] = 1e-6
    row = {'class': 'P2', 'period': 2.0, 'lambda_per_s': -20.0, 'lambda_err_per_s': 1.0}
    assert branch_confidence(row, p2)[0] == 'firm'
    assert branch_confidence(dict(row, lambda_per_s=None), p2)[0] == 'weak'    # no lambda
    assert branch_confidence(row, p2[:40])[0] == 'weak'       # halves shorter than 40 returns
    # Contracting over the first half, exactly P2 over the second: firm, as a static start.
    late = p2.copy()
    late[:40, 0] += 1e-7 * 0.8 ** np.arange(40)
    assert branch_confidence(row, late)[0] == 'firm'
    # A torus in the first half (lambda near zero) and P2 in the second: no settled class.
    mixed = np.r_[_torus(40), p2[40:]]
    assert branch_confidence(dict(row, lambda_per_s=0.0), mixed)[0] == 'weak'
