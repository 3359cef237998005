"""Orbits: whirl direction, keyphasor dots and nX filtering."""
import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError, Recording, orbit, recording_orbit

FS, F = 4000.0, 40.0
KP0 = 0.0031


def _orbit_signals(direction=+1, lag_deg=30.0, r_um=20.0, with_2x=True):
    t = np.arange(int(FS)) / FS
    th = 2 * np.pi * F * (t - KP0)
    ph = th - np.radians(lag_deg)
    x = r_um * 1e-6 * np.cos(ph) + 5e-6
    y = direction * r_um * 1e-6 * np.sin(ph) - 8e-6
    if with_2x:
        x = x + 3e-6 * np.cos(2 * th + 1.0)
        y = y + 3e-6 * np.sin(2 * th + 1.0)
    kp = KP0 + np.arange(int(F)) / F
    return t, x, y, kp


def test_forward_and_backward_direction():
    for d, name in ((+1, 'forward'), (-1, 'backward')):
        t, x, y, kp = _orbit_signals(d)
        assert orbit(t, x, y, kp).direction() == name
        assert orbit(t, x, y, kp, order=1).direction() == name


def test_keyphasor_dots_and_dc_removed():
    t, x, y, kp = _orbit_signals(+1, lag_deg=30.0, with_2x=False)
    o = orbit(t, x, y, kp)
    assert o.mean_x_um == pytest.approx(5.0, abs=1e-3)
    assert o.mean_y_um == pytest.approx(-8.0, abs=1e-3)
    # At the keyphasor theta = 0: (R cos(-lag), R sin(-lag)).
    np.testing.assert_allclose(o.kp_x_um, 20 * np.cos(np.radians(30)), atol=1e-4)
    np.testing.assert_allclose(o.kp_y_um, -20 * np.sin(np.radians(30)), atol=1e-4)
    xpp, ypp, smax = o.peak_to_peak_um()
    assert xpp == pytest.approx(40.0, rel=1e-3) and smax == pytest.approx(40.0, rel=1e-3)


def test_1x_filter_removes_2x_exactly():
    t, x, y, kp = _orbit_signals(+1, lag_deg=30.0, with_2x=True)
    o = orbit(t, x, y, kp, order=1)
    ok = np.isfinite(o.x_um)
    ph = 2 * np.pi * F * (t - KP0) - np.radians(30.0)
    np.testing.assert_allclose(o.x_um[ok], 20 * np.cos(ph[ok]), atol=1e-6)
    np.testing.assert_allclose(o.y_um[ok], 20 * np.sin(ph[ok]), atol=1e-6)
    np.testing.assert_allclose(o.kp_x_um, 20 * np.cos(np.radians(30)), atol=1e-6)
    o2 = orbit(t, x, y, kp, order=2)
    assert o2.peak_to_peak_um()[0] == pytest.approx(6.0, rel=2e-3)   # sampled peaks


def test_filtered_orbit_without_keyphasor_is_refused():
    t, x, y, kp = _orbit_signals()
    rec = Recording({'d_x': x, 'd_y': y}, FS)
    assert recording_orbit(rec, 'd').filter == 'unfiltered'
    with pytest.raises(AnalysisError, match='1X-filtered orbit needs at least 2 once-per-turn'):
        recording_orbit(rec, 'd', order=1)
    with pytest.raises(AnalysisError, match='needs the X/Y pair e_x, e_y'):
        recording_orbit(rec, 'e')
