"""Envelope spectra, whirl split and vector change on synthetic signals with known answers."""
import math

import numpy as np
import pytest

from dualrotor_ros.analysis.envelope import (Marker, default_band, envelope_spectrum,
                                             kinematic_markers)
from dualrotor_ros.analysis.errors import AnalysisError
from dualrotor_ros.analysis.faults_analysis import GroundTruth, vector_change, whirl_split
from dualrotor_ros.model import load_parameters

FS = 20_000.0


def impulse_train(bpf_hz, mod_hz, duration_s, resonance_hz=3000.0, decay_s=2e-3, noise=0.05,
                  seed=1):
    """Impacts at bpf_hz, each ringing a resonance, amplitudes modulated 1 + 0.5 cos(2 pi f t)
    (a defect on a ring turning through a fixed load), plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * FS)) / FS
    x = np.zeros_like(t)
    ring_t = np.arange(int(8 * decay_s * FS)) / FS
    ring = np.exp(-ring_t / decay_s) * np.sin(2 * math.pi * resonance_hz * ring_t)
    for t_k in np.arange(0.0, duration_s - ring_t[-1], 1.0 / bpf_hz):
        i = int(round(t_k * FS))
        x[i:i + len(ring)] += (1 + 0.5 * math.cos(2 * math.pi * mod_hz * t_k)) * ring
    return t, x + noise * rng.standard_normal(len(t))


def test_envelope_of_an_am_impulse_train_finds_the_impact_rate_and_its_sidebands():
    bpf, mod = 87.3, 11.0
    _, x = impulse_train(bpf, mod, 8.0)
    markers = [Marker(1, 'bpfi', bpf), Marker(2, 'bpfo', 123.4), Marker(3, 'cage', 2 * bpf)]
    s = envelope_spectrum(x, FS, band_hz=(2000.0, 4000.0), channel='acc', markers=markers)
    assert s.resolution_hz == pytest.approx(1 / 8.0)
    f, a = s.peaks(1, f_min_hz=20.0)[0]
    assert abs(f - bpf) <= s.resolution_hz            # the largest line: the impact rate
    hit, miss, harmonic = s.markers
    assert hit.present and abs(hit.found_hz - bpf) <= s.resolution_hz
    assert hit.prominence > 20
    assert not miss.present                           # nothing happens at 123.4 Hz
    assert harmonic.present                           # impulses: harmonics of the rate too
    for side in (bpf - mod, bpf + mod):               # amplitude modulation: sidebands
        fs_, amp = s.line(side, 2 * s.resolution_hz)
        assert abs(fs_ - side) <= s.resolution_hz and amp > 0.1 * a
        assert amp / s.floor(side) > 5
    # The modulation itself is in the envelope as well (the load zone).
    assert s.line(mod, 2 * s.resolution_hz)[1] / s.floor(mod) > 5


def test_envelope_resolution_band_and_bad_input():
    _, x = impulse_train(50.0, 5.0, 4.0)
    s = envelope_spectrum(x, FS, band_hz=(2000.0, 4000.0), resolution_hz=1.0)
    assert s.resolution_hz == pytest.approx(1.0) and s.averages > 4
    assert abs(s.peaks(1, 20.0)[0][0] - 50.0) <= 1.0
    for band in ((0.0, 100.0), (500.0, 400.0), (100.0, FS)):
        with pytest.raises(AnalysisError, match='envelope band'):
            envelope_spectrum(x, FS, band_hz=band)
    with pytest.raises(AnalysisError, match='needs'):
        envelope_spectrum(x, FS, resolution_hz=0.01)
    with pytest.raises(AnalysisError, match='non-finite'):
        envelope_spectrum(np.r_[x[:100], np.nan], FS)
    with pytest.raises(AnalysisError, match='at least 64'):
        envelope_spectrum(x[:10], FS)
    assert default_band(10_000.0, [8.0, 19.8]) == (200.0, 4000.0)
    lo, hi = default_band(10_000.0, [1980.0])     # S2 lines: the band stays below 0.4 fs
    assert lo < hi <= 4000.0


def test_kinematic_markers_cover_all_four_bearings_at_s1():
    p = load_parameters('S1')
    ms = kinematic_markers(p, p['drive.inner_speed'], p['drive.outer_speed'])
    table = {(m.bearing, m.line): m.freq_hz for m in ms}
    assert {b for b, _ in table} == {1, 2, 3, 4}
    assert table[(1, 'bpfi')] == pytest.approx(8.0)
    assert table[(1, 'bpfo')] == pytest.approx(16 / 3)
    assert table[(3, 'bpfi')] == pytest.approx(2.0)
    assert table[(3, 'bpfo')] == pytest.approx(4 / 3)
    assert table[(3, 'cage')] == pytest.approx(28 / 15)


def test_whirl_split_separates_forward_and_backward_circles():
    f = 25.0
    t = np.arange(int(4 * FS)) / FS
    fwd, bwd, half = 10e-6, 3e-6, 2e-6               # radii (m): forward 1X, backward 1X, 1/2X
    z = (fwd * np.exp(2j * math.pi * f * t) + bwd * np.exp(-2j * math.pi * f * t)
         + half * np.exp(-1j * math.pi * f * t))       # a backward sub-harmonic (rub-like)
    w = whirl_split(z.real, z.imag, FS, f, ('a_x', 'a_y'))
    i1, ih = w.orders.index(1.0), w.orders.index(0.5)
    assert w.forward_um[i1] == pytest.approx(10.0, rel=0.01)
    assert w.backward_um[i1] == pytest.approx(3.0, rel=0.01)
    assert w.backward_um[ih] == pytest.approx(2.0, rel=0.01)
    assert w.forward_um[ih] < 0.01
    assert w.backward_ratio_1x == pytest.approx(0.3, rel=0.02)
    assert w.band_backward_ratio == pytest.approx(math.hypot(3, 2) / 10, rel=0.02)
    assert 'backward/forward 1X 0.3' in w.text()


def test_vector_change_across_a_step_recovers_both_vectors_and_their_difference():
    f, t_step = 10.0, 3.05
    t = np.arange(int(6 * FS)) / FS
    kp = np.arange(0.0, 6.0, 1 / f)                       # keyphasor at theta = 0
    theta = 2 * math.pi * f * t
    c1_before, c1_after = 20e-6 * np.exp(-1j * 0.5), 35e-6 * np.exp(-1j * 1.2)
    c2 = 4e-6 * np.exp(-1j * 2.0)
    before = np.real(c1_before * np.exp(1j * theta)) + np.real(c2 * np.exp(2j * theta))
    after = np.real(c1_after * np.exp(1j * theta)) + np.real(c2 * np.exp(2j * theta))
    x = np.where(t < t_step, before, after) + 1e-6        # DC does not matter
    vc = vector_change(t, x, kp, t_step, revs=8, settle_revs=2, probe='p')
    assert vc.before[0] == pytest.approx(c1_before, abs=1e-9)
    assert vc.after[0] == pytest.approx(c1_after, abs=1e-9)
    assert vc.change[0] == pytest.approx(c1_after - c1_before, abs=1e-9)
    assert vc.change[1] == pytest.approx(0.0, abs=1e-9)   # 2X unchanged
    assert vc.before_s[1] <= t_step <= vc.after_s[0]
    assert vc.revolutions == (8, 8)
    d = vc.to_dict()['orders']['1X']
    assert d['before']['amplitude_um_pp'] == pytest.approx(40.0, rel=1e-6)
    assert d['before']['phase_lag_deg'] == pytest.approx(math.degrees(0.5), rel=1e-6)
    with pytest.raises(AnalysisError, match='whole revolutions'):
        vector_change(t, x, kp, 0.1)


def test_ground_truth_groups_changes_by_time():
    gt = GroundTruth({}, ['bearing_1 inner race defect 5e-06 m deep, 0.1 rad wide'], [
        {'time_s': 12.0, 'parameter': 'a', 'previous': 0.0, 'new': 5e-6, 't_rec_s': 2.0},
        {'time_s': 12.0, 'parameter': 'b', 'previous': 0.05, 'new': 0.1, 't_rec_s': 2.0}], 'S1')
    lines = gt.lines()
    assert 'bearing_1 inner race defect' in lines[0]
    assert lines[1] == '    t = 2 s (recording): a 0 -> 5e-06, b 0.05 -> 0.1'
