"""Order analysis against signals whose orders are known by construction: a shaft on a constant
ramp (angle a quadratic in time, keyphasor instants from its closed-form inverse), a sine at a
fixed order, and impacts at a bearing defect's order ringing a 3 kHz resonance."""
import math

import numpy as np
import pytest

from dualrotor_ros.analysis.errors import AnalysisError
from dualrotor_ros.analysis.envelope import envelope
from dualrotor_ros.analysis.orders import order_spectrum, shaft_angle

FS = 10_000.0
F0, RAMP = 100.0, 20.0          # shaft at 100 rev/s rising 20 rev/s per s: 20 % over 1 s


def _turns(t):
    return F0 * t + 0.5 * RAMP * t**2


def _keyphasor(n):
    """Instants of whole turns k: F0 t + RAMP t^2 / 2 = k."""
    k = np.arange(n)
    return (-F0 + np.sqrt(F0**2 + 2 * RAMP * k)) / RAMP


T = np.arange(int(FS)) / FS
KP = _keyphasor(int(_turns(T[-1])) + 2)


def test_the_shaft_angle_from_the_keyphasor_follows_the_ramp():
    angle = shaft_angle(T, KP)
    exact = 2 * math.pi * _turns(T)
    assert np.max(np.abs(angle - exact)) < 1e-6       # a cubic spline holds a quadratic
    with pytest.raises(AnalysisError, match='at least 4 increasing'):
        shaft_angle(T, KP[:3])


def test_a_line_at_a_fixed_order_stays_one_line_on_a_ramp():
    turns = math.floor(_turns(T[-1]))                  # 109 whole turns in the window
    order, amp = 273 / turns, 3.0                       # 2.505: on a bin of that window
    x = amp * np.cos(2 * math.pi * order * _turns(T))
    spec = order_spectrum(x, T, shaft_angle(T, KP), samples_per_rev=64)
    assert spec.revolutions == turns and spec.resolution == pytest.approx(1 / turns)
    peak = spec.order[np.argmax(spec.amplitude)]
    assert peak == pytest.approx(order)
    # Hann scaled by its coherent gain: a line on a bin reads its amplitude (the linear
    # resampling of a sine of 36 samples per cycle loses under 0.5 %)
    assert 0.995 * amp <= spec.line(order) <= 1.001 * amp
    # the same sine in a plain FFT is spread over 250-300 Hz: its highest bin is far lower
    w = np.hanning(len(x))
    plain = np.abs(np.fft.rfft(x * w)) * 2 / w.sum()
    assert plain.max() < 0.4 * amp


def test_a_whirl_against_the_shaft_is_a_negative_order():
    turns = _turns(T)
    x = np.cos(2 * math.pi * turns) + 0.25 * np.cos(2 * math.pi * turns)
    y = np.sin(2 * math.pi * turns) - 0.25 * np.sin(2 * math.pi * turns)
    spec = order_spectrum(x + 1j * y, T, shaft_angle(T, KP))
    # forward circle radius 1, backward 0.25 (x = cos + 0.25 cos, y = sin - 0.25 sin)
    assert spec.line(1.0) == pytest.approx(1.0, rel=0.01)
    assert spec.line(-1.0) / spec.line(1.0) == pytest.approx(0.25, rel=0.02)


def test_impacts_at_a_defect_order_make_the_envelope_peak_there():
    defect = 3.5848                  # BPFO of an SKF 6205 (data sheet) in shaft orders
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 0.2, len(T))
    k = np.arange(1, int(_turns(T[-1]) * defect))
    hits = (-F0 + np.sqrt(F0**2 + 2 * RAMP * k / defect)) / RAMP     # turns = k / defect
    for t0 in hits[hits < T[-1] - 0.01]:
        i = int(round(t0 * FS))
        tau = T[i:i + 60] - T[i]
        x[i:i + 60] += np.exp(-tau / 1e-3) * np.sin(2 * math.pi * 3000 * tau)
    angle = shaft_angle(T, KP)
    spec = order_spectrum(envelope(x, FS, (2000, 4500)), T, angle)
    sel = (spec.order > 0.5) & (spec.order < 10)
    top = spec.order[sel][np.argmax(spec.amplitude[sel])]
    assert abs(top - defect) <= 1.01 * spec.resolution
    assert spec.prominence(defect, 0.5) > 10
    assert spec.prominence(2 * defect, 0.5) > 5          # its harmonic
    # noise alone: nothing stands out at that order
    quiet = order_spectrum(envelope(rng.normal(0.0, 0.2, len(T)), FS, (2000, 4500)), T, angle)
    assert quiet.prominence(defect, 0.5) < 4
