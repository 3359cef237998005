"""0-1 test for chaos: logistic map r = 4 -> K near 1; periodic and quasi-periodic -> K near 0."""
import numpy as np
import pytest

from dualrotor_ros.analysis.synthetic import logistic_map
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
