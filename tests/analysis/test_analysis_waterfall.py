"""Cascade of a run-up chirp: the ridge follows 1X and reads the 1X amplitude."""
import numpy as np
import pytest

from dualrotor_ros.analysis import AnalysisError, Recording, recording_waterfall
from support.synthetic import keyphasor_times, rotor_angle

FS, DUR = 1000.0, 20.0


def _run_up():
    t = np.arange(int(DUR * FS)) / FS
    theta, _ = rotor_angle(t, 600.0, 4800.0, DUR)        # 10 -> 80 Hz
    x = 25e-6 * np.cos(theta - 1.0) + 2e-6 * np.cos(3 * theta) + 1e-6 * np.cos(2 * np.pi * 120 * t)
    kp = keyphasor_times(t[-1], 600.0, 4800.0, DUR)
    return Recording({'p_x': x}, FS, keyphasors={'inner': kp})


def test_ridge_follows_1x():
    wf = recording_waterfall(_run_up(), 'p_x', resolution_hz=1.0)
    assert wf.resolution_hz == 1.0 and len(wf.speed_rpm) >= 30
    assert wf.speed_rpm[0] == pytest.approx(600 + 4200 * 0.5 / DUR, rel=1e-3)
    assert np.all(np.diff(wf.speed_rpm) > 0)
    f1x = wf.speed_rpm / 60.0
    np.testing.assert_allclose(wf.ridge(5.0), f1x, atol=1.5 * wf.resolution_hz)
    # The line sweeps 3.5 Hz per 1 s segment, so it spreads over bins: >= 80 % of 25 um remains.
    assert np.all(wf.order_track(1) > 20.0) and np.all(wf.order_track(1) < 25.5)


def test_waterfall_needs_a_speed():
    rec = Recording({'p_x': np.zeros(5000)}, FS)
    with pytest.raises(AnalysisError,
                       match="no speed for the inner rotor: needs 'inner/keyphasor'"):
        recording_waterfall(rec, 'p_x')


def test_waterfall_too_short_for_resolution():
    rec = _run_up().window(0.0, 1.2)
    with pytest.raises(AnalysisError, match='needs at least two segments'):
        recording_waterfall(rec, 'p_x', resolution_hz=1.0)
