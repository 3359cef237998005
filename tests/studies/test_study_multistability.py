"""Multistability detection on a system with two known attractors: the hardening Duffing
oscillator x'' + d x' + a x + b x^3 = F cos(w t) inside its hysteresis band.

Known answer (first-order harmonic balance): the response amplitudes A solve
A^2 [(a - w^2 + 3/4 b A^2)^2 + (d w)^2] = F^2; where the cubic in A^2 has three positive
roots, the largest and the smallest are stable and coexist. Continuation up in w stays on the
large branch, down on the small one; ``coexisting`` must find two attractors exactly there.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dualrotor_ros.studies.evidence import attractor_distance, coexisting, same_attractor

D, A, B, F = 0.1, 1.0, 0.1, 0.5


def harmonic_balance(w):
    """Positive real amplitudes A of the first-order harmonic balance at w."""
    # (9/16) b^2 s^3 + (3/2) b (a - w^2) s^2 + ((a - w^2)^2 + (d w)^2) s - F^2 = 0, s = A^2
    k = A - w * w
    s = np.roots([9 / 16 * B ** 2, 1.5 * B * k, k * k + (D * w) ** 2, -F ** 2])
    s = np.sort(s[np.abs(s.imag) < 1e-9].real)
    return np.sqrt(s[s > 0])


def _rhs(t, z, w):
    x, v = z
    return [v, F * np.cos(w * t) - D * v - A * x - B * x ** 3]


def _settle(z, w, periods=100, returns=8):
    """Stroboscopic returns (x, v) every forcing period after `periods`, and the amplitude."""
    T = 2 * np.pi / w
    sol = solve_ivp(_rhs, (0, periods * T), z, args=(w,), rtol=1e-8, atol=1e-10,
                    t_eval=T * np.arange(periods - returns, periods + 1), dense_output=True)
    tt = np.linspace((periods - 1) * T, periods * T, 200)
    amp = np.max(np.abs(sol.sol(tt)[0]))
    return sol.y[:, -1], sol.y.T[1:], amp


def _continuation(ws, z0=(0.0, 0.0)):
    z, out = np.array(z0), {}
    for w in ws:
        z, returns, amp = _settle(z, w)
        out[round(w, 6)] = ('periodic', returns, amp)
    return out


@pytest.fixture(scope='module')
def branches():
    ws = np.round(np.arange(1.0, 1.81, 0.05), 6)
    up = _continuation(ws)
    down = _continuation(ws[::-1])
    return ws, up, down


def test_continuation_branches_follow_the_harmonic_balance_roots(branches):
    # Up rides the large-amplitude root, down the small one; outside the band both ride the
    # single root. First-order balance neglects the 3rd harmonic (about b A^2 / (32 w^2)).
    ws, up, down = branches
    for w in ws:
        roots = harmonic_balance(w)
        assert up[round(w, 6)][2] == pytest.approx(roots.max(), rel=0.05), (w, roots)
        assert down[round(w, 6)][2] == pytest.approx(roots.min(), rel=0.05), (w, roots)


def test_coexisting_attractors_found_exactly_in_the_hysteresis_band(branches):
    ws, up, down = branches
    runs = {'up': {w: v[:2] for w, v in up.items()}, 'down': {w: v[:2] for w, v in down.items()}}
    found = coexisting(runs, tol=1e-3)
    band = {round(w, 6) for w in ws if len(harmonic_balance(w)) == 3}
    assert len(band) >= 3                      # the test really has a band to find
    assert set(found) == band
    for w in band:
        assert sorted(map(tuple, found[w])) == [('down',), ('up',)]


def test_same_attractor_for_two_starts_on_one_branch_and_not_across():
    w = 1.0                                    # below the band: a single attractor
    (_, r1, _), (_, r2, _) = _settle(np.zeros(2), w), _settle(np.array([1.5, 0.0]), w)
    assert attractor_distance(r1, r2) < 1e-6
    assert same_attractor(r1, r2, 'periodic', 'periodic', tol=1e-3)
    assert not same_attractor(r1, r2 + 0.1, 'periodic', 'periodic', tol=1e-3)
    assert not same_attractor(r1, r2, 'periodic', 'chaotic', tol=1e-3)
