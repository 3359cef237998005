"""0-1 test for chaos: logistic map r = 4 -> K near 1; periodic and quasi-periodic -> K near 0."""
import numpy as np
import pytest

from support.synthetic import logistic_map
from dualrotor_ros.analysis import AnalysisError, zero_one_test


def _logistic(n, r, x0=0.3, skip=500):
    return logistic_map(n, r, x0, skip)


def test_logistic_r4_is_chaotic():
    res = zero_one_test(_logistic(2000, 4.0))
    assert res.K > 0.95 and res.verdict == 'chaotic'
    assert res.n_cut == 200 and len(res.K_c) == 100
    assert np.all((res.c > np.pi / 5) & (res.c < 4 * np.pi / 5))


def test_logistic_period_four_is_regular():
    x = _logistic(2000, 3.5)                  # stable period-4 cycle
    assert np.allclose(x[4:], x[:-4], atol=1e-9)
    res = zero_one_test(x)
    assert abs(res.K) < 0.05 and res.verdict == 'regular'


def test_quasi_periodic_samples_are_regular():
    n = np.arange(2000)
    x = np.cos(2 * np.pi * (np.sqrt(5) - 1) / 2 * n) + 0.5 * np.cos(2 * np.pi * np.sqrt(2) * n)
    assert abs(zero_one_test(x).K) < 0.1


def test_logistic_r38_weak_chaos_and_seed_independence():
    x = _logistic(2000, 3.8)
    ks = [zero_one_test(x, seed=s).K for s in range(3)]
    assert min(ks) > 0.8 and np.ptp(ks) < 0.05


def test_constant_series_and_too_short():
    assert zero_one_test(np.full(500, 3.0)).K == 0.0
    with pytest.raises(AnalysisError, match='at least 100 once-per-rev or Poincaré samples'):
        zero_one_test(np.arange(20.0))


# -- specificity on exactly periodic series (short Poincaré records included) ----------------
def _iterate(f, x0, n, skip=500):
    """n iterates of the map f after skip, computed here (not with the analysis helpers)."""
    x = x0
    for _ in range(skip):
        x = f(x)
    out = []
    for _ in range(n):
        x = f(x)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize('n', [50, 100, 400, 2000])
def test_exact_period_two_reads_regular_on_short_and_long_records(n):
    # The plain recipe gave K 0.93-0.98 on such orbits; rounding noise rides on the pattern.
    rng = np.random.default_rng(n)
    x = np.resize([-44.68e-6, -50.96e-6], n) + 1e-13 * rng.standard_normal(n)
    ks = [zero_one_test(x, seed=s, min_samples=50).K for s in range(10)]
    assert max(ks) < 0.2


@pytest.mark.parametrize('k', [3, 4, 5, 6])
def test_short_periods_read_regular_and_c_avoids_their_lines(k):
    rng = np.random.default_rng(k)
    x = np.resize(rng.standard_normal(k), 200)
    res = zero_one_test(x)
    assert res.K < 0.2
    # Lines of a period k sit at 2 pi m / k; every c keeps a full cycle over the lags away.
    lines = [2 * np.pi * m / k for m in range(1, k // 2 + 1)]
    gap = np.min(np.abs(res.c[:, None] - np.array(lines)[None, :]), axis=1)
    assert np.all(gap >= 2 * np.pi / res.n_cut - 1e-12)


def test_logistic_period_four_short_record_reads_regular():
    x = _iterate(lambda v: 3.5 * v * (1 - v), 0.3, 100)
    assert np.allclose(x[4:], x[:-4], atol=1e-12)
    assert zero_one_test(x).K < 0.2


def test_long_period_reads_regular_when_the_record_holds_many_periods():
    n = np.arange(2000)
    x = np.cos(2 * np.pi * 3 * n / 37) + 0.3 * np.cos(2 * np.pi * 11 * n / 37 + 1.0)
    assert np.allclose(x[37:], x[:-37], atol=1e-9)
    assert zero_one_test(x).K < 0.2


def test_quasi_periodic_torus_reads_regular_on_a_short_record():
    n = np.arange(100)
    x = 1e-6 * np.cos(2 * np.pi * 0.2 * (np.sqrt(5) - 1) / 2 * n + 0.4)
    assert zero_one_test(x).K < 0.2


def test_chaotic_logistic_and_henon_read_chaotic():
    x = _iterate(lambda v: 3.97 * v * (1 - v), 0.3, 1000)
    assert zero_one_test(x).K > 0.9
    assert zero_one_test(x[:100]).K > 0.8           # short Poincaré-like record
    h = _iterate(lambda s: (1 - 1.4 * s[0] ** 2 + s[1], 0.3 * s[0]), (0.1, 0.1), 1000)
    assert zero_one_test(h[:, 0]).K > 0.9


def test_variation_within_the_resolution_is_a_fixed_point():
    x = 5e-6 + 1e-12 * np.random.default_rng(0).standard_normal(200)
    assert zero_one_test(x, resolution=2e-9).K == 0.0
    assert zero_one_test(x).K > 0.5                 # without it the noise reads as chaos
    with pytest.raises(AnalysisError, match='n_cut'):
        zero_one_test(np.arange(200.0) % 7, n_cut=1)
