"""The paper's regime of Figs 4-6 (studies/reproduce/regime.py): the closed-orbit test over a
VC period on synthetic orbits and on short model runs whose answer follows from the forcing,
the VC/combination orders from the bearing geometry, order tracking on a synthetic run-up, and
the claim_a / claim_f rules on constructed results."""
import math

import numpy as np
import pytest

from dualrotor_ros.contract.units import RAD_PER_TURN
from dualrotor_ros.model import Simulator, load_parameters
from dualrotor_ros.studies.reproduce import claim_a, claim_f, model_overrides, nonrepeat_ratio
from dualrotor_ros.studies.reproduce import regime

FS = 1000.0


# -- closure over a period: synthetic orbits ------------------------------------------------
def test_an_orbit_periodic_at_the_vc_period_closes():
    f = 5.974641                                   # VC of bearings 1/2 at 100 r/min, realistic
    t = np.arange(0.0, 60.0, 1.0 / FS)
    x = 0.09 * np.cos(RAD_PER_TURN * f * t) + 0.018 * np.cos(2 * RAD_PER_TURN * f * t + 0.4)
    y = 0.012 * np.sin(RAD_PER_TURN * f * t) + 0.002 * np.sin(3 * RAD_PER_TURN * f * t)
    ratio, pts = nonrepeat_ratio(t, x, y, 1.0 / f)
    assert ratio < 1e-4
    assert len(pts) == math.floor((t[-1] - t[0]) * f) + 1


def test_two_incommensurate_lines_do_not_close_by_the_stated_amount():
    # z = A1 e^{i w1 t} + A2 e^{i w2 t} sampled every T = 1/f1: |dz| = 2 A2 |sin(pi f2 T)|, the
    # RMS radius sqrt(A1^2 + A2^2), so the ratio is A2 |sin(pi f2/f1)| / sqrt(A1^2 + A2^2).
    f1, f2, a1, a2 = 16.805071, 6.105263, 1.0, 0.6
    t = np.arange(0.0, 90.0, 1.0 / FS)
    z = a1 * np.exp(1j * RAD_PER_TURN * f1 * t) + a2 * np.exp(1j * RAD_PER_TURN * f2 * t)
    ratio, _ = nonrepeat_ratio(t, z.real, z.imag, 1.0 / f1)
    expected = a2 * abs(math.sin(math.pi * f2 / f1)) / math.hypot(a1, a2)
    assert ratio == pytest.approx(expected, rel=0.01)
    assert ratio > 0.1


def test_a_record_shorter_than_two_periods_is_refused():
    t = np.arange(0.0, 1.0, 1.0 / FS)
    with pytest.raises(ValueError, match='two of them'):
        nonrepeat_ratio(t, t, t, 0.6)


# -- closure on short model runs -------------------------------------------------------------
def _s1(model, t_end=14.0, t_skip=2.0):
    """S1 with both eccentricities 0, x/y of rotors I and II over [t_skip, t_end)."""
    params = load_parameters('S1', {**model_overrides(model), 'simulation.dt': 1e-5,
                                    'simulation.sample_rate': FS,
                                    'rotor_inner.eccentricity': 0.0,
                                    'rotor_outer.eccentricity': 0.0})
    sim = Simulator(params, max_block_samples=1000)
    q = np.concatenate([sim.advance(1000).q[:, [0, 1, 4, 5]].copy()
                        for _ in range(int(round(t_end)))])
    n0 = int(round(t_skip * FS))
    return params, n0 / FS + np.arange(len(q) - n0) / FS, q[n0:]


def _strobe_prediction(x, period_samples):
    """Mean |s_(k+1) - s_k|^2 of x sampled every ``period_samples`` samples (a fraction), from
    the record's DFT: x is periodic over the record, so its trigonometric interpolation is
    exact; the samples see each line at phase step 2 pi j / n_strobe per sample, and lines whose
    j agree modulo n_strobe add (Parseval over the n_strobe samples of one cycle)."""
    n = len(x)
    n_strobe = int(round(n / period_samples))
    c = np.fft.fft(x - x.mean()) / n
    j = np.fft.fftfreq(n, 1.0 / n).astype(int)
    folded = np.zeros(n_strobe, complex)
    np.add.at(folded, j % n_strobe, c)
    m = np.arange(n_strobe)
    return float(np.sum(np.abs(folded) ** 2 * 4 * np.sin(math.pi * m / n_strobe) ** 2))


def test_default_geometry_without_unbalance_closes_over_t_eq_and_matches_its_spectrum():
    # e = 0: the forcing is the VC lines 16/3, 56/3 and 9 Hz, all multiples of 1/T_eq = 1/3 Hz,
    # so the settled response repeats every T_eq = 3 s; 12 s is 4 T_eq.
    params, t, q = _s1('default')
    assert not regime.real_geometry(params)
    for ix, iy in ((0, 1), (2, 3)):
        assert nonrepeat_ratio(t, q[:, ix], q[:, iy], 3.0)[0] < 1e-3
    # Rotor II every VC-4 period (1/9 s): the time-domain ratio against the one predicted
    # from the spectrum.
    vc4 = regime.vc_hz(params)[4]
    assert vc4 == pytest.approx(9.0)
    x, y = q[:, 2], q[:, 3]
    ratio = nonrepeat_ratio(t, x, y, 1.0 / vc4)[0]
    r = np.sqrt(np.mean((x - x.mean()) ** 2 + (y - y.mean()) ** 2))
    pred = math.sqrt(sum(_strobe_prediction(v, FS / vc4) for v in (x, y))) / (2 * r)
    assert ratio == pytest.approx(pred, rel=0.03)
    assert ratio > 0.1                  # the VC lines of bearings 1/2 and 3 move the samples


def test_real_geometry_without_unbalance_does_not_close_over_t_eq():
    # Incommensurate VC lines (SKF 6205/6203 geometry): no response repeats every T_eq.
    params, t, q = _s1('realistic')
    assert regime.real_geometry(params)
    assert nonrepeat_ratio(t, q[:, 2], q[:, 3], 3.0)[0] > 0.05


# -- the regime and the orders, from the geometry -------------------------------------------
def test_the_regime_applies_to_real_geometry_only():
    assert regime.s1_overrides('default') == {}
    over = regime.s1_overrides('realistic')
    assert over['rotor_inner.eccentricity'] == over['rotor_outer.eccentricity'] \
        == regime.ECCENTRICITY <= 2e-6
    assert regime.runup_overrides('default', 50.0) == ({}, 50.0)
    assert regime.runup_overrides('realistic', 50.0)[1] == regime.RUNUP_ACCEL


def test_vc_and_combination_orders_from_the_race_radii():
    params = load_parameters('S2', model_overrides('realistic'))
    from dualrotor_ros.studies.reproduce import vc_orders
    vco = vc_orders(params, 1.2)
    cage = 15.55 / (15.55 + 23.49)              # r_i / (r_i + r_o), outer race still
    assert vco['VC 1/2'] == pytest.approx(9 * cage, rel=1e-9)
    assert vco['VC 4'] == pytest.approx(8 * 10.875 / (10.875 + 17.625) * 1.2, rel=1e-9)
    lines = regime.combination_orders(vco, 1.2)
    o = vco['VC 1/2']
    got = sorted(v for n, (vc, v) in lines.items() if vc == 'VC 1/2')
    assert got == pytest.approx(sorted([o, o + 1, o - 1, o + 2, o - 2, o + 1.2, o - 1.2,
                                        o + 2.4, o - 2.4]))
    # 0.0152 orders from the shaft grid (multiples of 0.2 at 1.2): 6 bins need 512 turns.
    assert abs(o - 3.6) == pytest.approx(0.0152, abs=1e-4)
    assert regime.track_revolutions([v for _, v in lines.values()], 1.2) == 512


def test_commensurate_orders_are_counted_once():
    vco = {'VC 1/2': 3.2, 'VC 3': 11.2, 'VC 4': 5.4}      # default geometry at 1.2
    lines = regime.combination_orders(vco, 1.2)
    orders = [v for _, v in lines.values()]
    assert len(orders) == len(set(round(v, 9) for v in orders))
    assert [lines[n] for n in vco] == [(n, v) for n, v in vco.items()]    # VC lines always
    assert 'VC 4 − 1fII' not in lines           # 4.2 = VC 1/2 + f_I, already there
    assert 'VC 1/2 − 2fI' not in lines          # 1.2 = f_II: the outer rotor's unbalance line
    assert 'VC 1/2 − 1fII' not in lines         # 2.0 = 2 f_I
    assert 'VC 1/2 − 2fII' not in lines         # 0.8 = 2 f_I - f_II
    assert lines['VC 4 + 1fI'] == ('VC 4', pytest.approx(6.4))     # |m| + |n| > 3: kept
    assert regime.track_revolutions(orders, 1.2) == regime.TRACK_MIN_REVS


def test_order_tracks_separate_a_line_off_the_shaft_grid_on_a_ramp():
    # Shaft angle 2 pi (f0 t + a t^2 / 2); a line at order 3.5848 of 0.05 beside one ten times
    # larger at 3.6 (a shaft harmonic): tracked at its own amplitude in every window.
    fs, f0, a = 5000.0, 10.0, 8.0
    t = np.arange(0.0, 24.0, 1.0 / fs)
    turns = f0 * t + 0.5 * a * t ** 2
    kp = (-f0 + np.sqrt(f0 ** 2 + 2 * a * np.arange(int(turns[-1]) + 1))) / a
    x = 0.5 * np.cos(RAD_PER_TURN * 3.6 * turns) + 0.05 * np.cos(RAD_PER_TURN * 3.5848 * turns)
    speed = RAD_PER_TURN * (f0 + a * t)
    tr = regime.order_tracks(x, fs, kp, speed, {'line': 3.5848, 'grid': 3.6}, 512)
    assert len(tr['rpm']) >= 4 and np.all(np.diff(tr['rpm']) > 0)
    np.testing.assert_allclose(tr['amp']['line'], 0.05, rtol=0.01)
    np.testing.assert_allclose(tr['amp']['grid'], 0.5, rtol=0.01)


# -- the claim rules -------------------------------------------------------------------------
def _s1_result(inner, outer3, outer4, teq_outer):
    return {'vc_lines': {b: (5.97, 1e-2) for b in (1, 2, 3, 4)}, 'measured': [],
            'closure': {'inner': {'VC 1/2': (inner, 0.167)},
                        'outer': {'VC 3': (outer3, 0.0595), 'VC 4': (outer4, 0.164)}},
            'nonrepeat_teq': {'inner': 0.3, 'outer': teq_outer}, 't_eq_s': 3.0,
            'eccentricity_um': 1.0}


def test_claim_a_closed_inner_and_open_outer():
    parts = claim_a('any', _s1_result(0.01, 0.86, 0.2, 0.56))
    assert [p[1] for p in parts] == [True, True, True]
    assert 'closed below 0.02' in parts[1][0] and 'e = 1 µm' in parts[1][0]
    # Outer closed over T_eq (commensurate geometry): periodic, not quasi-periodic.
    assert claim_a('any', _s1_result(0.01, 0.86, 0.2, 0.0))[2][1] is False
    assert claim_a('any', _s1_result(0.05, 0.86, 0.2, 0.56))[1][1] is False


def test_claim_f_growth_in_rotor_i_little_change_in_rotor_ii():
    def fig6(inner, outer):
        return {'revs': 512, 'eccentricity_um': 1.0,
                'summary': {r: {'vc': v, 'comb': v, 'total': v}
                            for r, v in (('inner', inner), ('outer', outer))}}
    parts = claim_f(fig6((0.01, 0.03), (0.1, 0.12)))
    assert [p[1] for p in parts] == [True, True] and '×3' in parts[0][0]
    parts = claim_f(fig6((0.05, 0.09), (0.1, 0.01)))
    assert [p[1] for p in parts] == [False, False]
    assert claim_f(fig6((math.nan, 0.09), (0.1, 0.1)))[0][1] is None
