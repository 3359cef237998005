"""Laminar-phase statistics on series with known laminar lengths (intermittency evidence):
constructed laminar runs, the Pomeau-Manneville channel, the logistic map just below its
period-3 saddle-node (type I, eps^-1/2), and two torus routes that must fail the test."""
import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError
from dualrotor_ros.analysis.chaos import (base_period, fit_power_law, intermittency,
                                          laminar_phases, return_map)

R_SADDLE_NODE_3 = 1 + np.sqrt(8)      # the logistic map's period-3 window opens here
GOLDEN = (np.sqrt(5) - 1) / 2


def test_constructed_period_2_series_gives_the_built_in_laminar_lengths():
    # P2 pattern segments of known length separated by bursts of values far off the orbit.
    rng = np.random.default_rng(1)
    segments, bursts = [7, 12, 30, 5, 18], [3, 1, 4, 2]
    x = []
    for i, n in enumerate(segments):
        x += [0.0 if j % 2 == 0 else 1.0 for j in range(n)]
        if i < len(bursts):
            x += list(10.0 + 5.0 * rng.random(bursts[i]) + 20.0 * np.arange(bursts[i]))
    lp = laminar_phases(x, period=2, tol=1e-3)
    # A return is laminar when it repeats the one two earlier: the first two returns of each
    # segment after a burst compare with burst values. The first and last runs touch the ends.
    assert list(lp.lengths) == [n - 2 for n in segments[1:-1]]
    assert list(lp.bursts)[:2] == [bursts[0] + 2, bursts[1] + 2]
    assert lp.mean_length == pytest.approx(np.mean([n - 2 for n in segments[1:-1]]))
    full = laminar_phases(x, period=2, tol=1e-3, complete_only=False)
    assert list(full.lengths) == [segments[0] - 2] + [n - 2 for n in segments[1:]]


def _type_i_map(eps, n, seed=0):
    """x -> x + x^2 + eps near its saddle-node, reinjected uniformly in [-0.5, -0.3] once x
    leaves through 0.5 (type-I intermittency, Pomeau-Manneville)."""
    rng = np.random.default_rng(seed)
    x = np.empty(n)
    v = -0.4
    for i in range(n):
        v = v + v * v + eps
        if v > 0.5:
            v = rng.uniform(-0.5, -0.3)
        x[i] = v
    return x


def test_type_i_intermittency_laminar_length_scales_as_eps_to_minus_one_half():
    # Known answer: the mean passage through the channel is ~ pi / sqrt(eps) for small eps.
    eps = np.array([1e-5, 4e-5, 1.6e-4, 6.4e-4])
    mean = []
    for e in eps:
        lp = laminar_phases(_type_i_map(e, 250_000), period=1, tol=0.01)
        assert len(lp.lengths) > 50
        mean.append(lp.mean_length)
    slope = np.polyfit(np.log(eps), np.log(mean), 1)[0]
    assert slope == pytest.approx(-0.5, abs=0.05)
    # In the channel |x_n - x_(n-1)| = x^2 + eps < tol: its width is 2 sqrt(tol - eps), so
    # the passage takes (2 / sqrt(eps)) atan(sqrt((tol - eps) / eps)) returns.
    e = eps[0]
    expect = 2 / np.sqrt(e) * np.arctan(np.sqrt((0.01 - e) / e))
    assert mean[0] == pytest.approx(expect, rel=0.05)


def test_bad_input_is_refused_with_a_clear_error():
    with pytest.raises(AnalysisError, match='finite 1-D'):
        laminar_phases([1.0, np.nan, 2.0, 3.0, 4.0, 5.0], period=1)
    with pytest.raises(AnalysisError, match='period'):
        laminar_phases(np.arange(20.0), period=0)


def _logistic(r, n, x0=0.3, skip=1000):
    x = x0
    for _ in range(skip):
        x = r * x * (1 - x)
    out = np.empty(n)
    for i in range(n):
        x = r * x * (1 - x)
        out[i] = x
    return out


def test_logistic_below_the_period_3_saddle_node_is_type_i_with_exponent_one_half():
    # Known answer (Pomeau & Manneville 1980; Hirsch, Huberman & Scalapino 1982): just below
    # r_c = 1 + sqrt(8) the third iterate is tangent to the diagonal and the mean laminar
    # length grows as eps^-1/2, eps = r_c - r. Parameter value -r, so eps = value - onset.
    eps = np.array([2e-7, 8e-7, 3.2e-6, 1.28e-5])
    series = {-(R_SADDLE_NODE_3 - e): _logistic(R_SADDLE_NODE_3 - e, 600_000) for e in eps}
    res = intermittency(series, onset=-R_SADDLE_NODE_3)
    assert list(res.period) == [3, 3, 3, 3]          # adapted to the lost period-3 orbit
    assert res.distance == pytest.approx(eps, rel=1e-6)
    assert abs(res.exponent - 0.5) <= 2 * res.exponent_err and res.exponent_err < 0.05
    assert np.all(np.diff(res.mean_length) < 0) and np.all(np.diff(res.fraction) < 0)
    assert np.min(res.length_cv) > 0.5              # chaotic reinjection scatters the lengths
    assert res.checks == {'scaling': True, 'falling': True, 'irregular': True} and res.type_i
    # Its first-return map over three returns touches the diagonal in the laminar channel.
    x, y = return_map(series[-(R_SADDLE_NODE_3 - eps[0])], 3)
    assert np.min(np.abs(y - x)) < 1e-4 and np.max(np.abs(y - x)) > 0.3


def test_torus_whose_second_frequency_grows_fails_as_regular():
    # A P1 orbit losing stability to a torus: the second frequency (slow, irrational) grows as
    # sqrt(mu). Near its turning points x lingers, so "laminar" runs scale like mu^-1/2 and
    # their share falls: it mimics two signatures, but its runs all have one length.
    n = np.arange(40_000)
    series = {mu: 1.0 + np.sqrt(mu) * np.cos(2 * np.pi * 0.01 * GOLDEN * n)
              for mu in (1e-2, 4e-2, 0.16, 0.64)}
    res = intermittency(series, onset=0.0, tol=0.002)
    assert abs(res.exponent - 0.5) < 0.05 and res.checks['falling']
    assert np.max(res.length_cv) < 0.25 and not res.checks['irregular']
    assert not res.type_i


def test_circle_map_past_its_locking_edge_fails_as_regular():
    # theta -> theta + Omega - k/(2 pi) sin(2 pi theta), k = 0.5 (invertible: a torus route):
    # past the 0/1 tongue's edge Omega_c = k / (2 pi) the phase slips once every ~eps^-1/2
    # steps, like clockwork.
    k = 0.5

    def circle(om, n):
        th, out = 0.0, np.empty((n, 2))
        for i in range(n):
            th = th + om - k / (2 * np.pi) * np.sin(2 * np.pi * th)
            out[i] = np.cos(2 * np.pi * th), np.sin(2 * np.pi * th)
        return out
    eps = (1e-6, 4e-6, 1.6e-5, 6.4e-5)
    res = intermittency({e: circle(k / (2 * np.pi) + e, 100_000) for e in eps}, onset=0.0)
    assert abs(res.exponent - 0.5) < 0.05            # the saddle-node law holds ...
    assert np.max(res.length_cv) < 0.05 and not res.type_i    # ... but the slips are regular


def test_base_period_adapts_to_the_series():
    rng = np.random.default_rng(2)
    for k in (1, 2, 3, 5):
        x = np.resize(rng.standard_normal(k), 300) + 1e-6 * rng.standard_normal(300)
        if k == 1:
            x = 1e-6 * np.cumsum(rng.standard_normal(300))     # slow drift: period 1
        assert base_period(x) == k
        assert laminar_phases(x).period == k


def test_power_law_fit_recovers_a_known_exponent_and_its_error():
    eps = np.logspace(-6, -3, 6)
    rng = np.random.default_rng(0)
    sem = 0.02 * np.ones_like(eps)
    fits = [fit_power_law(eps, 3 * eps ** -0.5 * np.exp(rng.normal(0, 0.02, 6)), 3 * eps ** -0.5
                          * sem) for _ in range(400)]
    b, se = np.array(fits).T
    assert np.mean(b) == pytest.approx(0.5, abs=0.005)
    assert np.std(b) == pytest.approx(np.median(se), rel=0.25)    # the error is honest


def test_intermittency_refuses_values_all_below_the_onset():
    with pytest.raises(AnalysisError, match='past the onset'):
        intermittency({1.0: np.arange(50.0)}, onset=2.0)


def test_a_series_still_converging_to_its_orbit_is_left_out():
    # A P2 orbit approached geometrically: its early returns look like bursts, its late ones
    # like a laminar phase, and neither is intermittency.
    n = np.arange(2000)
    converging = np.resize([0.0, 1.0], 2000) + 0.5 * 0.995 ** n * np.cos(2.0 * n)
    eps = np.array([2e-7, 8e-7, 3.2e-6, 1.28e-5])
    series = {-(R_SADDLE_NODE_3 - e): _logistic(R_SADDLE_NODE_3 - e, 200_000) for e in eps}
    series[-(R_SADDLE_NODE_3 - 5e-5)] = converging
    res = intermittency(series, onset=-R_SADDLE_NODE_3)
    assert res.settling == (-(R_SADDLE_NODE_3 - 5e-5),) and len(res.distance) == 4
