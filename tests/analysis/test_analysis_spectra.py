"""Amplitude spectrum and full spectrum with known lines."""
import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError, amplitude_spectrum, full_spectrum

FS = 2000.0


def test_two_sines_on_bins_hann():
    t = np.arange(4000) / FS                      # 2 s: df = 0.5 Hz
    x = 30e-6 * np.sin(2 * np.pi * 50 * t) + 5e-6 * np.cos(2 * np.pi * 137.5 * t) + 1e-3
    s = amplitude_spectrum(x, FS, window='hann')
    assert s.resolution_hz == pytest.approx(0.5) and s.enbw_hz == pytest.approx(0.75)
    (f1, a1), (f2, a2) = s.peaks(2)
    assert (f1, f2) == (50.0, 137.5)
    assert a1 == pytest.approx(30.0, rel=0.01) and a2 == pytest.approx(5.0, rel=0.01)
    assert s.line(137.5)[1] * 2 == pytest.approx(s.amplitude_um_pp[275])


def test_two_sines_between_bins_flattop_with_resolution():
    t = np.arange(int(8 * FS)) / FS
    x = 12e-6 * np.sin(2 * np.pi * 33.3 * t) + 2e-6 * np.sin(2 * np.pi * 211.7 * t + 1.0)
    s = amplitude_spectrum(x, FS, window='flattop', resolution_hz=1.0)
    assert s.resolution_hz == pytest.approx(1.0) and s.averages > 1
    assert s.line(33.3)[1] == pytest.approx(12.0, rel=0.01)
    assert s.line(211.7)[1] == pytest.approx(2.0, rel=0.01)
    assert 'flattop window, Δf = 1 Hz' in s.label()


def test_too_short_for_resolution():
    x = np.zeros(1000)
    with pytest.raises(AnalysisError, match=r'needs 2 s of data .* holds 0.5 s'):
        amplitude_spectrum(x, FS, resolution_hz=0.5)


def test_full_spectrum_forward_and_backward_circles():
    t = np.arange(4000) / FS
    w = 2 * np.pi * 40.0
    fwd = full_spectrum(10e-6 * np.cos(w * t), 10e-6 * np.sin(w * t), FS)
    bwd = full_spectrum(10e-6 * np.cos(w * t), -10e-6 * np.sin(w * t), FS)
    assert fwd.line(40.0)[0] == pytest.approx(40.0) and fwd.line(40.0)[1] == pytest.approx(10.0)
    assert fwd.line(-40.0)[1] < 1e-6
    assert bwd.line(-40.0)[0] == pytest.approx(-40.0) and bwd.line(-40.0)[1] == pytest.approx(10)
    assert bwd.line(40.0)[1] < 1e-6


def test_full_spectrum_ellipse_split():
    t = np.arange(4000) / FS
    w = 2 * np.pi * 25.0
    # Ellipse with semi-axes 8 (x) and 2 (y), turning forward: radii (8+2)/2 and (8-2)/2.
    s = full_spectrum(8e-6 * np.cos(w * t), 2e-6 * np.sin(w * t), FS)
    fw, bw = s.forward_backward(25.0)
    assert fw == pytest.approx(5.0, rel=1e-6) and bw == pytest.approx(3.0, rel=1e-6)
