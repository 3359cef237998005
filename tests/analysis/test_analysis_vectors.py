"""1X/nX vectors from the keyphasor: exact amplitude and Bently phase lag."""
import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError, bode_data, nx_vectors, revolution_fit
from dualrotor_ros.analysis.vectors import probe_vectors

FS = 5000.0
F_ROT = 50.0                         # 3000 r/min
KP0 = 0.001234                       # keyphasor not on a sample instant


def _signal(amp_um_pp, lag_deg, order=1, t_end=1.0, extra=True):
    t = np.arange(int(t_end * FS)) / FS
    theta = 2 * np.pi * F_ROT * (t - KP0)
    x = 0.5 * amp_um_pp * 1e-6 * np.cos(order * theta - np.radians(lag_deg))
    if extra:                        # DC gap, other orders: must not leak into the asked one
        x += 20e-6 + 7e-6 * np.cos(3 * theta + 0.4) + 4e-6 * np.sin(2 * theta)
    kp = KP0 + np.arange(0, int(t_end * F_ROT) + 1) / F_ROT
    return t, x, kp


@pytest.mark.parametrize('lag', [0.0, 35.0, 220.0, 359.0])
def test_1x_vector_exact(lag):
    t, x, kp = _signal(80.0, lag)
    vs = nx_vectors(t, x, kp, order=1, probe='p')
    assert len(vs.amplitude_um_pp) >= 48
    np.testing.assert_allclose(vs.amplitude_um_pp, 80.0, rtol=1e-9)
    d = (vs.phase_lag_deg - lag + 180) % 360 - 180
    np.testing.assert_allclose(d, 0.0, atol=1e-7)
    np.testing.assert_allclose(vs.speed_rpm, 3000.0, rtol=1e-9)
    amp, lag_mean = vs.mean_vector()
    assert amp == pytest.approx(80.0) and ((lag_mean - lag + 180) % 360 - 180) == pytest.approx(0)


def test_lag_sign_convention_peak_after_keyphasor():
    # A lag of 90 deg: the positive peak comes a quarter turn AFTER the keyphasor event.
    t, x, kp = _signal(50.0, 90.0, extra=False)
    vs = nx_vectors(t, x, kp)
    rev = (t >= kp[3]) & (t < kp[4])
    t_peak = t[rev][np.argmax(x[rev])]
    assert (t_peak - kp[3]) * F_ROT == pytest.approx(0.25, abs=1.0 / (FS / F_ROT))
    assert vs.phase_lag_deg[3] == pytest.approx(90.0, abs=1e-7)
    assert 'µm pp ∠90°' in vs.label()


def test_2x_vector_and_lag_in_2x_degrees():
    t, x, kp = _signal(30.0, 120.0, order=2)
    vs = nx_vectors(t, x, kp, order=2)
    # the added 2X term (4 um sin 2 theta) sums with the asked one: check the vector sum.
    c = 15e-6 * np.exp(-1j * np.radians(120.0)) + 4e-6 * np.exp(-1j * np.pi / 2)
    np.testing.assert_allclose(vs.complex_m, c, rtol=1e-9)


def test_filtered_reconstruction_is_1x_only():
    t, x, kp = _signal(80.0, 35.0)
    _, _, _, fit = revolution_fit(t, x, kp, orders=(1,))
    ok = np.isfinite(fit)
    pure = 40e-6 * np.cos(2 * np.pi * F_ROT * (t - KP0) - np.radians(35.0))
    np.testing.assert_allclose(fit[ok], pure[ok], atol=1e-12)


def test_bode_slow_roll_compensation():
    t, x, kp = _signal(80.0, 35.0, extra=False)
    vs = nx_vectors(t, x, kp)
    comp = vs.compensated(3000.0)
    assert np.max(comp.amplitude_um_pp) < 1e-6
    b = bode_data(vs, bin_rpm=100)
    assert len(b['speed_rpm']) == 1 and b['amplitude_um_pp'][0] == pytest.approx(80.0)


def test_no_complete_revolution_raises():
    t, x, kp = _signal(80.0, 35.0)
    with pytest.raises(AnalysisError, match='keyphasor'):
        nx_vectors(t, x, kp[:1])


def _probes_under_a_ramp():
    """Four probes of one rotor speeding up 40 -> 60 Hz (the spline angle matters), each with
    its own 1X vector, DC and 2X/3X content."""
    t = np.arange(int(1.0 * FS)) / FS
    f0, rate = 40.0, 20.0                                   # Hz, Hz/s
    theta = 2 * np.pi * (f0 * (t - KP0) + 0.5 * rate * (t - KP0) ** 2)
    turns = np.arange(0, 49)
    kp = KP0 + (-f0 + np.sqrt(f0 ** 2 + 2 * rate * turns)) / rate    # theta = 2 pi k
    amps_um_pp, lags_deg = [80.0, 30.0, 5.0, 120.0], [10.0, 100.0, 200.0, 350.0]
    x = np.column_stack([0.5e-6 * a * np.cos(theta - np.radians(lag)) + 1e-6 * i
                         + 3e-6 * np.cos(2 * theta + i) + 2e-6 * np.sin(3 * theta)
                         for i, (a, lag) in enumerate(zip(amps_um_pp, lags_deg))])
    return t, x, kp, amps_um_pp, lags_deg


def test_2d_fit_equals_the_per_probe_fit():
    t, x, kp, _, _ = _probes_under_a_ramp()
    tk, period, coef, fitted = revolution_fit(t, x, kp, orders=(1, 2))
    assert coef.shape == (len(kp) - 1, 2, 4) and fitted.shape == x.shape
    for i in range(x.shape[1]):
        tk1, period1, coef1, fitted1 = revolution_fit(t, x[:, i], kp, orders=(1, 2))
        np.testing.assert_array_equal(tk, tk1)
        np.testing.assert_array_equal(period, period1)
        np.testing.assert_allclose(coef[:, :, i], coef1, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(fitted[:, i], fitted1, rtol=1e-12, atol=1e-18, equal_nan=True)


def test_probe_vectors_known_answer_under_a_ramp():
    t, x, kp, amps_um_pp, lags_deg = _probes_under_a_ramp()
    sets = probe_vectors(t, x, kp, probes=['a', 'b', 'c', 'd'], rotor='outer')
    assert [vs.probe for vs in sets] == ['a', 'b', 'c', 'd']
    for i, vs in enumerate(sets):
        np.testing.assert_allclose(vs.amplitude_um_pp, amps_um_pp[i], rtol=1e-6)
        d = (vs.phase_lag_deg - lags_deg[i] + 180) % 360 - 180
        np.testing.assert_allclose(d, 0.0, atol=1e-4)
        one = nx_vectors(t, x[:, i], kp, probe=vs.probe, rotor='outer')
        np.testing.assert_allclose(vs.complex_m, one.complex_m, rtol=1e-12, atol=1e-18)
        assert vs.rotor == one.rotor == 'outer'
    # the speed: 60 / turn period, inside the ramp's 40-60 Hz
    assert 2400 < sets[0].speed_rpm.min() < sets[0].speed_rpm.max() < 3600


def test_probe_vectors_refuses_mismatched_names():
    t, x, kp, _, _ = _probes_under_a_ramp()
    with pytest.raises(AnalysisError, match='probe names'):
        probe_vectors(t, x, kp, probes=['a'])
    with pytest.raises(AnalysisError, match='shape'):
        revolution_fit(t, x[:-1], kp)
