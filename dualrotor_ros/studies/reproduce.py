"""``dualrotor reproduce``: regenerate the paper's figure set, the data and REPORT.md.

Li & Chen 2015: Figs 4-5 (low-speed VC response), Fig 6 (run-up waterfall), Figs 7-16
(bifurcation against each bearing's clearance, Poincaré maps, orbits), Figs 17-18 (resonance
curves up and down), plus critical speeds, a 2-D class map and intermittency statistics. Three
models (docs/model.md §6-7): the default reconstruction, the ``paper_fit`` overlay and the
``realistic`` bearing geometry (SKF 6205/6203 race radii, config/scenarios.yaml). REPORT.md
gives one verdict per claim of the paper and model, with its evidence and the rule behind it.
Reference tables are CSV files in ``studies/data``; every number in the report's prose comes
from the settings below or from this run. ``--quick`` runs coarse grids (CI).
"""
import argparse
import csv
import gzip
import io
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import resources
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator, NullFormatter, ScalarFormatter

from dualrotor_ros.analysis import plots
from dualrotor_ros.analysis.chaos import intermittency, laminar_phases, return_map
from dualrotor_ros.analysis.orbit import orbit
from dualrotor_ros.analysis.spectra import amplitude_spectrum
from dualrotor_ros.analysis.waterfall import waterfall
from dualrotor_ros.model.bearing import bearing_frequencies
from dualrotor_ros.model import Simulator, load_parameters, load_scenarios
from dualrotor_ros.model.linear import _bearing_kinematics, linearise
from dualrotor_ros.units import RAD_S_PER_RPM, UM_PER_M

from .evidence import base_difference, coexisting, group, reassess
from .sweep import (_point_params, completeness, jumps, plot_bifurcation, plot_map,
                    plot_resonance, read_rows, refined_grid, row_key, run_sweeps, spec_from_named,
                    split_curves, sweep_paths)

UM = UM_PER_M
RPM = RAD_S_PER_RPM
MODELS = ('default', 'paper_fit', 'realistic')
SCENARIO = {'default': 'S2', 'paper_fit': 'paper_fit', 'realistic': 'realistic'}
S2_BEARINGS = {'default': (1, 2, 3, 4), 'paper_fit': (1, 2, 3, 4), 'realistic': (1, 2)}
S3_MODELS = ('default', 'paper_fit')
INTERMITTENCY_MODELS = ('default', 'paper_fit')
REFERENCE_RUN = {'default': 'default_fine', 'paper_fit': 'A_c620_fine'}
FIG_NAMES = {1: ('fig07a', 'fig08'), 2: ('fig07b', 'fig09'), 3: ('fig12a', 'fig13'),
             4: ('fig12b', 'fig14')}
ORBIT_FIGS = {2: (10, 11), 3: (15, 16)}
DPI = 100
VERDICTS = ('reproduced', 'partly reproduced', 'not reproduced', 'contradicted', 'untested')
NOT_RUN = 'not run'      # a part whose runs do not exist on this model

# Grids (µm): (start, stop, step, fine step, fine windows). Full: >= 100 values per bearing,
# 0.1 µm at the paper's thresholds (2 µm for bearing 1; 5 and 20 µm for bearing 2; 2-3.5 µm
# for bearings 3/4, i.e. everywhere for the 0-10 µm sweeps).
FULL = {'dt': 1e-5, 'transient_teq': 80, 'points': 50, 'check_transient': True,
        'lyapunov_near': 3.0, 'continuation_teq': 25, 'continuation_points': 40,
        'grids_um': {1: (0, 10, 0.1, None, ()), 2: (0, 30, 0.4, 0.1, ((4, 6), (19, 21))),
                     3: (0, 10, 0.1, None, ()), 4: (0, 10, 0.1, None, ())},
        'betas': (0.0, 0.02, 0.05, 0.1), 's3_step_rpm': 100.0, 'runup_accel': 50.0,
        'waterfall_hz': 4.0, 'map': 'map-b3', 'map_grid': None, 'map_transient_teq': 40,
        'map_points': 40, 's1_long_s': 90.0, 'section_teq': 100,
        'intermittency_um': tuple(round(2.0 + 0.1 * i, 1) for i in range(16)),
        'intermittency_returns': 2000}
QUICK = dict(FULL, transient_teq=60, points=50, continuation_teq=25, continuation_points=40,
             grids_um={1: (0, 10, 2.0, None, ()), 2: (0, 30, 5.0, None, ()),
                       3: (0, 10, 2.0, None, ()), 4: (0, 10, 2.0, None, ())},
             betas=(0.02, 0.05), s3_step_rpm=200.0, runup_accel=200.0, waterfall_hz=8.0,
             map_grid=((1.0, 9.0, 2.0), (8000.0, 12000.0, 1000.0)), map_transient_teq=40,
             map_points=50, s1_long_s=30.0, section_teq=60, intermittency_um=(2.0, 3.0),
             intermittency_returns=300)
# Verdict rules (fractions of grid points, µm windows), shown in the report. Parts count
# firm points only, by verdict class (``verdict_class``): 'P1' (a single Poincaré point: firm
# P1, or on real bearing geometry a firm forced torus QPf around one point), 'Pn' (firm
# periodic with n > 1 points, reported as such), 'QP', 'C'; anything not firm is 'weak'.
SINGLE = ('P1',)
PERIODIC = ('P1', 'Pn')
RULES = {'periodic_frac': 0.9, 'chaos_frac': 0.7, 'qp_run': 3, 'qp_none_frac': 0.1,
         'threshold_tol_um': 0.5, 'nonrepeat_periodic': 0.02, 'order_growth': 2.0,
         'bend_rpm': 200.0}


# -- reference tables ------------------------------------------------------------------------
def data_rows(name):
    """Rows of a CSV table in studies/data (lines starting with # are comments)."""
    try:
        text = resources.files(__package__).joinpath('data', name).read_text()
    except (FileNotFoundError, OSError) as exc:
        raise RuntimeError(f'reference table {name} is missing from the installed package '
                           f'(dualrotor_ros/studies/data): {exc}') from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith('#')]
    return list(csv.DictReader(io.StringIO('\n'.join(lines))))


def s1_expected(model):
    return [(r['signal'], float(r['line_hz']), float(r['amplitude_um']))
            for r in data_rows('s1_expected.csv') if r['model'] == model]


def critical_reference():
    return {(r['model'], r['excitation']): tuple(int(v) for v in r['rpm'].split())
            for r in data_rows('critical_speeds.csv')}


def jump_reference():
    return {(r['model'], r['excitation'], float(r['beta']), r['direction']): r['jumps']
            for r in data_rows('jump_reference.csv')}


def reference_classes():
    return {int(b): [(float(r['lo_um']), float(r['hi_um']), r['label'])
                     for r in data_rows('reference_classes.csv') if int(r['bearing']) == int(b)]
            for b in (1, 2, 3, 4)}


def section_clearances():
    return {int(r['bearing']): tuple(float(v) for v in r['clearances_um'].split())
            for r in data_rows('section_clearances.csv')}


def claim_texts():
    return {r['id']: (r['figures'], r['claim']) for r in data_rows('claims.csv')}


def paper_fit_reference():
    """{(run, bearing, gamma0_um): class} of the reconstruction's fine reference runs."""
    return {(r['run'], int(r['bearing']), float(r['gamma0_um'])): r['class']
            for r in data_rows('paper_fit_reference.csv')}


def model_overrides(model):
    """Dotted overrides that turn the default set into ``model`` (for scenarios other than S2)."""
    if model == 'default':
        return {}
    return dict(load_scenarios()[0][SCENARIO[model]]['set'])


def _figure(size=(7.5, 5.0)):
    return Figure(figsize=size, layout='constrained')


def _save(fig, path):
    fig.savefig(path, dpi=DPI)
    return path.name


def _map(fn, items, jobs):
    if jobs <= 1 or len(items) <= 1:
        return [fn(i) for i in items]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)),
                             mp_context=get_context('spawn')) as pool:
        return list(pool.map(fn, items))


def vc_orders(params, speed_ratio=1.2):
    """VC orders (multiples of the inner-rotor speed) with the outer rotor at ``speed_ratio``
    times it (the paper's 1.2): bearings 1/2, 3, 4."""
    vc = {b: bearing_frequencies(params, b, 2 * np.pi, 2 * np.pi * speed_ratio).vc_hz
          for b in (1, 3, 4)}
    return {'VC 1/2': vc[1], 'VC 3': vc[3], 'VC 4': vc[4]}


# -- Figs 4-5: S1 low-speed varying compliance ----------------------------------------------
def s1_run(task):
    """S1 from rest to t_end: (t, q (n, 14) from t_discard, keyphasors), sampled at fs."""
    model, t_end = task
    dt, fs, t_discard = 1e-5, 1000.0, 9.0
    params = load_parameters('S1', {**model_overrides(model), 'simulation.dt': dt,
                                    'simulation.sample_rate': fs})
    sim = Simulator(params, max_block_samples=1000)
    n_total, n_skip = int(round(t_end * fs)), int(round(t_discard * fs))
    qs, kp = [], ([], [])
    while sim.sample_index < n_total:
        block = sim.advance(min(1000, n_total - sim.sample_index))
        if block.first_sample + block.n > n_skip:
            qs.append(block.q.copy())
            for r in range(2):
                kp[r].extend(block.keyphasor[r])
    q = np.concatenate(qs)[-(n_total - n_skip):]
    t = t_discard + np.arange(len(q)) / fs
    return t, q, tuple(np.asarray(k) for k in kp)


def nonrepeat_ratio(t, x, y, kp_inner, turns=5):
    """RMS change of (x, y) over one T_eq (= turns inner turns) at the rotor-I keyphasor,
    over twice the RMS radius of the orbit: 0 for a T_eq-periodic response."""
    kp = np.asarray(kp_inner, float)
    kp = kp[(kp >= t[0]) & (kp <= t[-1])]
    zx, zy = np.interp(kp, t, x), np.interp(kp, t, y)
    dx, dy = zx[turns:] - zx[:-turns], zy[turns:] - zy[:-turns]
    r = np.sqrt(np.mean((x - x.mean()) ** 2 + (y - y.mean()) ** 2))
    return float(np.sqrt(np.mean(dx ** 2 + dy ** 2)) / (2 * r)), np.c_[zx, zy]


def figs_4_5(model, out, s1):
    t_long, q_long, kp_long = s1
    params = load_parameters('S1', model_overrides(model))
    sel = t_long < 15.0 + 1e-9          # the paper-like 6 s window, t = 9-15 s
    t, q = t_long[sel], q_long[sel]
    fs = 1000.0
    f_i, f_ii = 100 / 60, 2.0
    orders = vc_orders(params)
    vc = {'VC 1/2': orders['VC 1/2'] * f_i, 'VC 3': orders['VC 3'] * f_i,
          'VC 4': orders['VC 4'] * f_i, '1X I': f_i, '1X II': f_ii}
    delta = [T @ q_long.T for T in _bearing_kinematics(params)]
    commensurate = model != 'realistic'
    # Default geometry: the 6 s window is 2 T_eq and every line is on a bin (boxcar exact).
    # Realistic: lines off the bins; a Hann window over the long record.
    if commensurate:
        sig = {f'Delta_{b}y': delta[b - 1][1][sel] for b in (1, 2, 3, 4)}
        sig |= {'y_I': q[:, 1], 'y_II': q[:, 5]}
        spectra = {n: amplitude_spectrum(s, fs, window='boxcar', probe=n) for n, s in sig.items()}
        search = 0.01
    else:
        sig = {f'Delta_{b}y': delta[b - 1][1] for b in (1, 2, 3, 4)}
        sig |= {'y_I': q_long[:, 1], 'y_II': q_long[:, 5]}
        spectra = {n: amplitude_spectrum(s, fs, window='hann', probe=n) for n, s in sig.items()}
        search = 0.05
    measured = []
    for name, f, exp in s1_expected(model):
        amp = spectra[name].line(f, search_hz=search)[1]
        measured.append((name, f, amp, exp, abs(amp / exp - 1) <= 0.05))
    vc_of = {1: vc['VC 1/2'], 2: vc['VC 1/2'], 3: vc['VC 3'], 4: vc['VC 4']}
    vc_lines = {b: (vc_of[b], spectra[f'Delta_{b}y'].line(vc_of[b], search_hz=search)[1])
                for b in (1, 2, 3, 4)}
    ratio = {}
    kp_pts = {}
    for rotor, (ix, iy) in (('inner', (0, 1)), ('outer', (4, 5))):
        ratio[rotor], kp_pts[rotor] = nonrepeat_ratio(t_long, q_long[:, ix], q_long[:, iy],
                                                      kp_long[0])
    files = []
    for rotor, (ix, iy), fig_no in (('inner', (0, 1), 4), ('outer', (4, 5), 5)):
        roman = 'I' if rotor == 'inner' else 'II'
        fig = _figure((9.0, 7.5))
        gs = fig.add_gridspec(2, 3)
        ax_t = fig.add_subplot(gs[0, :2])
        ax_o = fig.add_subplot(gs[0, 2])
        ax_s = fig.add_subplot(gs[1, :2])
        ax_p = fig.add_subplot(gs[1, 2])
        for i, lbl in ((ix, 'x'), (iy, 'y')):
            ax_t.plot(t, (q[:, i] - q[:, i].mean()) * UM, lw=0.7, label=f'{lbl} (mean removed)')
        ax_t.set_xlabel('time (s)')
        ax_t.set_ylabel(f'displacement of rotor {roman} (µm)')
        ax_t.legend(fontsize=7)
        ax_t.grid(True, lw=0.3)
        orb = orbit(t, q[:, ix], q[:, iy], kp_long[0 if rotor == 'inner' else 1], rotor=rotor)
        ax_o.plot(orb.x_um, orb.y_um, lw=0.6)
        ax_o.scatter(orb.kp_x_um, orb.kp_y_um, **plots.KP_STYLE)
        ax_o.set_aspect('equal', adjustable='datalim')
        ax_o.set_xlabel('x, mean removed (µm)')
        ax_o.set_ylabel('y, mean removed (µm)')
        ax_o.set_title('orbit, t = 9-15 s (keyphasor dots)', fontsize=8)
        spec = spectra['y_I' if rotor == 'inner' else 'y_II']
        ax_s.semilogy(spec.freq_hz, np.maximum(spec.amplitude_um, 1e-7), lw=0.8)
        for name, f in vc.items():
            ax_s.axvline(f, color='tab:red', lw=0.6, ls='--')
            ax_s.annotate(name, (f, 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                          va='top', ha='right', fontsize=7, color='tab:red')
        ax_s.set_xlim(0, 40)
        ax_s.set_xlabel('frequency (Hz)')
        ax_s.set_ylabel(f'y of rotor {roman}, amplitude (µm, zero-to-peak)', fontsize=8)
        ax_s.set_title(spec.label(), fontsize=8)
        ax_s.grid(True, lw=0.3, which='both')
        pts = (kp_pts[rotor] - kp_pts[rotor].mean(axis=0)) * UM
        ax_p.plot(pts[:, 0], pts[:, 1], '.', ms=3)
        ax_p.set_xlabel('x at rotor-I keyphasor (µm)')
        ax_p.set_ylabel('y at rotor-I keyphasor (µm)')
        ax_p.set_title(f'{len(pts)} returns, every one; non-repeat over T_eq '
                       f'{ratio[rotor]:.3f}', fontsize=8)
        ax_p.grid(True, lw=0.3)
        fig.suptitle(f'Fig {fig_no} ({model}): 100/120 r/min, rotor {roman}', fontsize=10)
        files.append(_save(fig, out / f'fig{fig_no:02d}_{model}_s1_{rotor}.png'))
    fig = _figure((7.5, 7.0))
    axes = fig.subplots(4, 1, sharex=True)
    for ax, b in zip(axes, (1, 2, 3, 4)):
        spec = spectra[f'Delta_{b}y']
        ax.semilogy(spec.freq_hz, np.maximum(spec.amplitude_um * 1e3, 1e-4), lw=0.8)
        ax.axvline(vc_of[b], color='tab:red', lw=0.6, ls='--')
        ax.set_ylabel(f'bearing {b}\ny deflection (nm)', fontsize=8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlim(0, 60)
    axes[-1].set_xlabel('frequency (Hz)')
    axes[0].set_title(f'100/120 r/min ({model}): bearing deflection spectra (zero-to-peak), '
                      'VC lines dashed', fontsize=10)
    files.append(_save(fig, out / f'fig04_{model}_s1_bearing_spectra.png'))
    return {'measured': measured, 'files': files, 'nonrepeat': ratio, 'vc_hz': vc,
            'vc_lines': vc_lines, 'duration_s': float(t_long[-1] - t_long[0])}


# -- Fig 6: waterfall from a run-up ---------------------------------------------------------
def runup(task):
    model, accel = task
    fs = 5000.0
    params = load_parameters('S2', {**model_overrides(model), 'simulation.dt': 1e-5,
                                    'simulation.sample_rate': fs, 'drive.speed_ratio': 1.2,
                                    'drive.inner_speed': 500 * RPM,
                                    'drive.outer_speed': 600 * RPM,
                                    'drive.max_acceleration': accel})
    sim = Simulator(params, max_block_samples=2500)
    sim.set_speed_setpoint('inner', 10000 * RPM)
    duration = (10000 - 500) * RPM / accel + 0.2
    qs, speed = [], []
    while sim.time < duration:
        block = sim.advance(2500)
        qs.append(block.q[:, [0, 4]].copy())
        speed.append(block.speed[:, 0].copy())
    return np.concatenate(qs), np.concatenate(speed), duration


def fig_6(model, out, settings, run):
    q, w, duration = run
    fs = 5000.0
    t = np.arange(len(q)) / fs
    params = load_parameters(SCENARIO[model])
    vco = vc_orders(params)
    orders = {'1X': 1.0, '1.2X': 1.2, '2X': 2.0} | {k: round(v, 4) for k, v in vco.items()}
    files, tracks = [], {}
    for col, rotor in ((0, 'inner'), (1, 'outer')):
        roman = 'I' if rotor == 'inner' else 'II'
        wf = waterfall(q[:, col], fs, lambda tc: np.interp(tc, t, w) / RPM,
                       resolution_hz=settings['waterfall_hz'], probe=f'x of rotor {roman}')
        for log in (False, True):
            fig, _ = plots.plot_waterfall(
                wf, None, title=f'Fig 6 ({model}): run-up 500-10000 r/min at '
                                f'{settings["runup_accel"]:g} rad/s², x of rotor {roman}',
                f_max_hz=1000.0, orders=tuple(orders.values()), log=log,
                zero_to_peak=True)
            files.append(_save(fig, out / f'fig06_{model}_waterfall_{rotor}'
                                          f'{"_log" if log else ""}.png'))
        tracks[rotor] = (wf.speed_rpm, {n: wf.order_track(o) for n, o in orders.items()})
    fig = _figure((7.5, 5.6))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, rotor in zip(axes, ('inner', 'outer')):
        rpm, tr = tracks[rotor]
        for n, amp in tr.items():
            ax.semilogy(rpm, np.maximum(amp, 1e-6), lw=0.8, label=f'{n} ({orders[n]:g}×)')
        ax.set_ylabel(f'x of rotor {"I" if rotor == "inner" else "II"}\n'
                      '(µm, zero-to-peak)', fontsize=8)
        ax.grid(True, lw=0.3, which='both')
        ax.legend(fontsize=6, ncol=3)
    axes[-1].set_xlabel('inner rotor speed (r/min); outer at 1.2×')
    axes[0].set_title(f'Fig 6 ({model}): order tracks of the run-up (log scale)', fontsize=10)
    files.append(_save(fig, out / f'fig06_{model}_orders.png'))
    summary = {}
    for rotor, (rpm, tr) in tracks.items():
        lo, hi = rpm < 3000, rpm > 9000
        summary[rotor] = {n: (float(np.median(a[lo])), float(np.median(a[hi])))
                          for n, a in tr.items()}
    return {'files': files, 'duration_s': duration, 'orders': summary,
            'vc_orders': {k: v for k, v in orders.items() if k.startswith('VC')}}


# -- Figs 7-16: bifurcation against clearance -----------------------------------------------
def s2_values(b, settings):
    """Clearances (m) of bearing b's grid."""
    start, stop, step, fine, windows = settings['grids_um'][b]
    return refined_grid(start / UM, stop / UM, step / UM, (fine or step) / UM,
                        [(lo / UM, hi / UM) for lo, hi in windows])


def s2_specs(model, settings):
    specs = []
    for b in S2_BEARINGS[model]:
        named = spec_from_named(f'S2-b{b}', SCENARIO[model], dt=settings['dt'],
                                transient_teq=settings['transient_teq'],
                                points=settings['points'],
                                check_transient=settings['check_transient'],
                                lyapunov_near=settings['lyapunov_near'],
                                continuation_teq=settings['continuation_teq'],
                                continuation_points=settings['continuation_points'],
                                starts=('static', 'up', 'down'))
        specs.append(replace(named, values=s2_values(b, settings), name=f'{model}_S2-b{b}'))
    return specs


def s3_specs(model, settings):
    specs = []
    for excitation, name in (('inner', 'S3-I'), ('outer', 'S3-O')):
        named = spec_from_named(name, dt=settings['dt'])
        step = settings['s3_step_rpm'] * RPM * (1.0 if excitation == 'inner' else 1.2)
        lo, hi = named.values[0], named.values[-1]
        n = int(round((hi - lo) / step))
        values = tuple(lo + i * step for i in range(n + 1))
        specs.append(replace(named, values=values, support_betas=settings['betas'],
                             overrides=model_overrides(model), name=f'{model}_{name}'))
    return specs


def map_spec(settings):
    spec = spec_from_named(settings['map'], dt=settings['dt'],
                           transient_teq=settings['map_transient_teq'],
                           points=settings['map_points'], check_transient=False)
    if settings['map_grid']:
        (c0, c1, cs), (w0, w1, ws) = settings['map_grid']
        n_c, n_w = int(round((c1 - c0) / cs)), int(round((w1 - w0) / ws))
        spec = replace(spec, values=tuple((c0 + i * cs) * 1e-6 for i in range(n_c + 1)),
                       speeds=tuple((w0 + i * ws) * RPM for i in range(n_w + 1)))
    return replace(spec, name=f'map_{spec.scenario}_{spec.parameter.split(".")[0]}')


def map_title(spec):
    return (f'Motion class ({spec.scenario}), {spec.parameter.split(".")[0].replace("_", " ")}'
            ' clearance × inner-rotor speed\neach point from its own static equilibrium')


def section_run(task):
    """From the static equilibrium: drop 2 x transient, then record every rotor-I turn for
    n_teq equivalent periods. Returns (returns at every keyphasor (n, 4) m, returns at T_eq
    (m, 4), orbit over the last 5 T_eq (k, 4) m), columns x_I, y_I, x_II, y_II."""
    scenario, parameter, value, dt, transient, n_teq_rec = task
    spec_task = {'scenario': scenario, 'parameter': parameter, 'overrides': {}, 'beta': None,
                 'dt': dt}
    params, n_teq, kp_step = _point_params(spec_task, value)
    q = n_teq // kp_step
    sim = Simulator(params, max_block_samples=n_teq)
    for _ in range(2 * transient):
        sim.advance(n_teq)
    kp, hist = [], []
    for i in range(n_teq_rec):
        block = sim.advance(n_teq)
        kp.append(block.q[kp_step::kp_step][:, [0, 1, 4, 5]].copy())
        kp.append(sim.z[[0, 1, 4, 5]][None, :].copy())
        if i >= n_teq_rec - 5:
            hist.append(block.q[::10][:, [0, 1, 4, 5]].copy())
    kp = np.concatenate(kp)
    return kp, kp[q - 1::q], np.concatenate(hist)


def _nearest(values, target):
    return min(values, key=lambda v: abs(v - target))


def _by_direction(rows, direction):
    return sorted([r for r in rows if r['direction'] == direction],
                  key=lambda r: r['value_display'])


def branch_attractors(rows, point_rows):
    """{start: {clearance µm: (kind, returns (n, 4) m)}} for coexistence checks."""
    pts = {}
    for p in point_rows:
        pts.setdefault(row_key(p), []).append((p['x_I_um'], p['y_I_um'], p['x_II_um'],
                                               p['y_II_um']))
    out = {}
    for r in rows:
        k = row_key(r)
        if k in pts and r['kind']:
            out.setdefault(r['direction'], {})[round(r['value_display'], 6)] = (
                r['kind'], np.asarray(pts[k]) / UM)
    return out


def bifurcation_figures(model, out, rows_by_b, points_by_b, coexist_by_b, sections):
    files = []
    for b in S2_BEARINGS[model]:
        bif, pmap = FIG_NAMES[b]
        path = out / f'{bif}_{model}_bifurcation_b{b}.png'
        plot_bifurcation(rows_by_b[b], points_by_b[b], path, coexist=sorted(coexist_by_b[b]),
                         title=f'{bif[3:]} ({model}): Poincaré returns every T_eq against the '
                               f'clearance of bearing {b}, 10000/12000 r/min')
        files.append(path.name)
        static = _by_direction(rows_by_b[b], 'static')
        fig = _figure((8.5, 12.0))
        axes = fig.subplots(4, 2)
        for (ax_t, ax_k), (c, (kp, teq, _)), tag in zip(axes, sections[b], 'abcd'):
            r = min(static, key=lambda r: abs(r['value_display'] - c))
            lam = ''
            if r['lambda_per_s'] is not None:
                err = r['lambda_err_per_s']
                lam = (f', λ = {r["lambda_per_s"]:.2g}'
                       + (f' ± {2 * err:.1g}' if err else '') + ' 1/s')
            ax_t.plot(teq[:, 0] * UM, teq[:, 1] * UM, 'o', ms=2.5, color='tab:blue')
            ax_t.set_title(f'({tag}) γ0 = {c:g} µm, every T_eq ({len(teq)} returns): '
                           f'{r["class"]} ({r["confidence"]}){lam}', fontsize=7)
            ax_k.plot(kp[:, 0] * UM, kp[:, 1] * UM, '.', ms=1.5, color='0.3')
            ax_k.set_title(f'every rotor-I keyphasor ({len(kp)} returns)', fontsize=7)
            for ax in (ax_t, ax_k):
                ax.set_xlabel('x of rotor I (µm)', fontsize=8)
                ax.set_ylabel('y of rotor I (µm)', fontsize=8)
                ax.grid(True, lw=0.3)
                ax.tick_params(labelsize=7)
                ax.xaxis.set_major_locator(MaxNLocator(5))
        fig.suptitle(f'{pmap[3:]} ({model}): Poincaré maps, bearing {b}, every return; class '
                     'and λ (± 2σ) of the static-start point', fontsize=10)
        files.append(_save(fig, out / f'{pmap}_{model}_poincare_b{b}.png'))
    for b in ORBIT_FIGS:
        if b not in S2_BEARINGS[model]:
            continue
        static = _by_direction(rows_by_b[b], 'static')
        for cols, rotor, no in (((0, 1), 'I', ORBIT_FIGS[b][0]), ((2, 3), 'II', ORBIT_FIGS[b][1])):
            fig = _figure((8.0, 7.5))
            for ax, (c, (_, _, h)), tag in zip(fig.subplots(2, 2).ravel(), sections[b], 'abcd'):
                r = min(static, key=lambda r: abs(r['value_display'] - c))
                ax.plot(h[:, cols[0]] * UM, h[:, cols[1]] * UM, lw=0.5)
                ax.set_title(f'({tag}) γ0 = {c:g} µm: {r["class"]}', fontsize=9)
                ax.set_xlabel(f'x of rotor {rotor} (µm)')
                ax.set_ylabel(f'y of rotor {rotor} (µm)')
                ax.set_aspect('equal', adjustable='datalim')
                ax.grid(True, lw=0.3)
            fig.suptitle(f'Fig {no} ({model}): orbits of rotor {rotor} over 5 T_eq, bearing {b}',
                         fontsize=10)
            files.append(_save(fig, out / f'fig{no}_{model}_orbits_{rotor}_b{b}.png'))
    return files


# -- intermittency (bearings 3/4) ------------------------------------------------------------
def intermittency_run(task):
    """(x_I, y_I) returns every T_eq (n, 2) m over n returns after the transient, from the
    static equilibrium."""
    scenario, parameter, value, dt, transient, n = task
    spec_task = {'scenario': scenario, 'parameter': parameter, 'overrides': {}, 'beta': None,
                 'dt': dt}
    params, n_teq, _ = _point_params(spec_task, value)
    sim = Simulator(params, max_block_samples=n_teq)
    for _ in range(transient):
        sim.advance(n_teq)
    out = np.zeros((n, 2))
    for i in range(n):
        sim.advance(n_teq)
        out[i] = sim.z[:2]
    return out


def intermittency_path(data, model, b):
    return Path(data) / f'intermittency_{model}_b{b}.csv.gz'


def write_intermittency(path, series):
    """Tidy CSV: clearance_um, index, x_I_um, y_I_um (0.1 nm rounding, as the sweep tables)."""
    rows = [{'clearance_um': c, 'index': i, 'x_I_um': round(p[0] * UM, 4),
             'y_I_um': round(p[1] * UM, 4)}
            for c, x in sorted(series.items()) for i, p in enumerate(x)]
    with gzip.open(path, 'wt', newline='') as f:
        w = csv.DictWriter(f, fieldnames=['clearance_um', 'index', 'x_I_um', 'y_I_um'])
        w.writeheader()
        w.writerows(rows)


def read_intermittency(path):
    """{clearance µm: (n, 2) returns in m} of a table written by write_intermittency."""
    path = Path(path)
    if not path.exists():
        return {}
    out = {}
    with gzip.open(path, 'rt', newline='') as f:
        for r in csv.DictReader(f):
            out.setdefault(float(r['clearance_um']), []).append(
                (float(r['x_I_um']) / UM, float(r['y_I_um']) / UM))
    return {c: np.asarray(v) for c, v in out.items()}


def intermittency_onset(rows):
    """Clearance (µm) where the periodic motion the paper reports at 2 µm is lost: midway
    between the last static-start periodic point (any period, the grid's own class) of the
    periodic run through or below 2 µm and the next point; None without such a run."""
    rs = [r for r in rows if r['status'] == 'ok']
    if not rs:
        return None
    i = min(range(len(rs)), key=lambda k: abs(rs[k]['value_display'] - 2.0))
    if group(rs[i]['class']) != 'P':
        below = [k for k in range(i) if group(rs[k]['class']) == 'P']
        if not below:
            return None
        i = below[-1]
    while i + 1 < len(rs) and group(rs[i + 1]['class']) == 'P':
        i += 1
    if i + 1 == len(rs):
        return None
    return 0.5 * (rs[i]['value_display'] + rs[i + 1]['value_display'])


def intermittency_result(series, onset):
    """analysis.chaos.intermittency on the (x_I, y_I) series in µm, or why not (a string)."""
    if onset is None:
        return 'no loss of periodic motion near 2 µm in the bifurcation data'
    past = {c: x * UM for c, x in series.items() if c > onset}
    if not past:
        return f'no recorded series past the onset {onset:g} µm'
    return intermittency(past, onset)


def intermittency_figure(model, b, out, series, res):
    """Repeat error over the base period (laminar / burst), first-return maps, mean laminar
    length against the distance from the onset (log-log, with the fit and the type-I slope)
    and the laminar fraction."""
    fig = _figure((10.0, 8.0))
    gs = fig.add_gridspec(3, 3)
    ok = not isinstance(res, str)
    past = sorted(c for c in series if ok and c > res.onset)
    shown = past[-3:] if past else sorted(series)[-3:]
    for i, c in enumerate(shown):
        x = series[c] * UM
        ax = fig.add_subplot(gs[i, 0])
        ax_r = fig.add_subplot(gs[i, 1])
        lp = laminar_phases(x, tol=res.tol if ok else None)
        err = np.max(np.abs(x[lp.period:] - x[:-lp.period]), axis=1)
        n = np.arange(lp.period, len(x))
        lam = lp.laminar[lp.period:]
        floor = 1e-4                    # the tables' 0.1 nm rounding, in µm
        ax.semilogy(n, np.maximum(err, floor), lw=0.3, color='0.6')
        ax.scatter(n[lam], np.maximum(err[lam], floor), s=1.5, color='tab:blue',
                   label='laminar')
        ax.scatter(n[~lam], np.maximum(err[~lam], floor), s=1.5, color='tab:red',
                   label='burst')
        ax.axhline(lp.tol, color='k', lw=0.6, ls='--', label=f'channel {lp.tol:.2g} µm')
        ax.set_ylabel(f'repeat error over P{lp.period}\n(µm), γ0 = {c:g} µm', fontsize=7)
        ax.grid(True, lw=0.3)
        ax.tick_params(labelsize=7)
        u, v = return_map(x[:, 0], lp.period)
        ax_r.plot(u, v, '.', ms=1.0, color='0.3')
        lim = [min(u.min(), v.min()), max(u.max(), v.max())]
        ax_r.plot(lim, lim, color='tab:red', lw=0.5)
        ax_r.set_xlabel('x of rotor I, x_n (µm)', fontsize=7)
        ax_r.set_ylabel(f'x_(n+{lp.period}) (µm)', fontsize=7)
        ax_r.set_title(f'return map over the base period {lp.period}', fontsize=7)
        ax_r.tick_params(labelsize=7)
        ax_r.grid(True, lw=0.3)
        if i == 0:
            ax.legend(fontsize=6, markerscale=3)
    ax.set_xlabel('return number (one per T_eq)', fontsize=7)
    ax_l = fig.add_subplot(gs[:2, 2])
    ax_f = fig.add_subplot(gs[2, 2])
    if ok and len(res.distance):
        ax_l.errorbar(res.distance, res.mean_length,
                      yerr=res.mean_length * res.length_cv / np.sqrt(res.n_phases), fmt='o',
                      ms=3, lw=0.6, label='mean laminar length')
        if np.isfinite(res.exponent):
            e = np.geomspace(res.distance.min(), res.distance.max(), 20)
            # Both lines through the points' geometric mean.
            gm_e, gm_l = (np.exp(np.mean(np.log(v))) for v in (res.distance, res.mean_length))
            ax_l.plot(e, gm_l * (e / gm_e) ** -res.exponent, lw=0.8,
                      label=f'fit: exponent {round(res.exponent, 2) + 0.0:.2f} '
                            f'± {res.exponent_err:.2f}')
            ax_l.plot(e, gm_l * (e / gm_e) ** -0.5, lw=0.6, ls='--', color='0.5',
                      label='type I: exponent 0.5')
        ax_l.set_xscale('log')
        ax_l.set_yscale('log')
        for axis in (ax_l.xaxis, ax_l.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
        ax_l.legend(fontsize=6)
        ax_f.plot(res.distance, res.fraction, 'o-', ms=3)
    else:
        ax_l.text(0.5, 0.5, res if isinstance(res, str) else 'no clearance with 5 complete '
                  'laminar phases', transform=ax_l.transAxes, ha='center', va='center',
                  fontsize=7, wrap=True)
    ax_l.set_xlabel('distance from the onset ε (µm)', fontsize=7)
    ax_l.set_ylabel('mean laminar length (returns)', fontsize=7)
    ax_l.grid(True, lw=0.3, which='both')
    ax_f.set_xlabel('distance from the onset ε (µm)', fontsize=7)
    ax_f.set_ylabel('laminar fraction', fontsize=7)
    ax_f.set_ylim(-0.05, 1.05)
    ax_f.grid(True, lw=0.3)
    onset = f'{res.onset:g} µm' if ok else 'none'
    fig.suptitle(f'Intermittency ({model}), bearing {b}: laminar when a return repeats the one '
                 f'a base period earlier (adapted per clearance); onset {onset}', fontsize=10)
    return _save(fig, out / f'intermittency_{model}_b{b}.png')


# -- resonance ---------------------------------------------------------------------------------
def _hysteretic(js, rows, other, amp, min_ratio=1.3):
    """Keep the jumps where the opposite sweep is on another branch at either end: a steep
    flank that both directions trace alike is not a jump."""
    if not other:
        return js
    this = {round(r['value_display']): r[amp] for r in rows}
    back = {round(r['value_display']): r[amp] for r in other}

    def differs(rpm):
        a, b = this.get(round(rpm)), back.get(round(rpm))
        return bool(a and b) and max(a, b) / min(a, b) > min_ratio

    return [j for j in js if differs(j[0]) or differs(j[1])]


def _chains(js):
    """Consecutive jumps in the same sense (8700 -> 8800 -> 8900) as one chain of speeds."""
    chains = []
    for a, b, x, y in js:
        last = chains[-1] if chains else None
        if last and last[0][-1] == a and (last[1][-1] > last[1][-2]) == (y > x):
            last[0].append(b)
            last[1].append(y)
        else:
            chains.append(([a, b], [x, y]))
    return chains


def jump_table(rows, excitation):
    """{(beta, direction): {'chains': [(speeds, amps, hysteretic)], 'jumps': text, 'peak': ...}}"""
    amp = 'amplitude_xI_um' if excitation == 'inner' else 'amplitude_xII_um'
    out = {}
    curves = split_curves(rows)
    for (beta, direction), rs in curves.items():
        other = curves.get((beta, 'up' if direction == 'down' else 'down'), [])
        js = jumps(rs, amp)
        kept = {j[:2] for j in _hysteretic(js, rs, other, amp)}
        chains = []
        for speeds, amps in _chains(js):
            hyst = any(step in kept for step in zip(speeds, speeds[1:]))
            chains.append((speeds, amps, hyst))
        peak = max(rs, key=lambda r: r[amp] or 0)
        out[(beta, direction)] = {
            'chains': chains,
            'jumps': '; '.join(' -> '.join(f'{v:.0f}' for v in sp) + ' ('
                               + ' -> '.join(f'{a:.0f}' for a in am) + ' µm)'
                               + ('' if h else ' [same both ways: no hysteresis]')
                               for sp, am, h in chains) or 'none',
            'peak_rpm': peak['value_display'], 'peak_um': peak[amp],
            'peak': f"{peak[amp]:.1f} µm at {peak['value_display']:.0f}"}
    return out


def resonance_peaks(rows, excitation, beta=0.0):
    """Speeds (r/min) of the two largest local maxima of the beta up-sweep."""
    amp = 'amplitude_xI_um' if excitation == 'inner' else 'amplitude_xII_um'
    rs = split_curves(rows).get((beta, 'up'), [])
    a = np.array([r[amp] or 0.0 for r in rs])
    idx = [i for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1]]
    idx = sorted(sorted(idx, key=lambda i: -a[i])[:2])
    return [rs[i]['value_display'] for i in idx]


# -- Campbell ---------------------------------------------------------------------------------
def campbell(model, out):
    params = load_parameters(SCENARIO[model])
    lin = linearise(params)
    crit = {e: lin.critical_speeds(e) / RPM for e in ('inner', 'outer')}
    rpm = np.linspace(0, 12000, 41)
    freqs = np.array([lin.natural_frequencies(w * RPM, 1.2 * w * RPM)[:8] for w in rpm])
    fig = _figure((7.5, 5.0))
    ax = fig.add_subplot()
    ax.plot(rpm, freqs, color='tab:blue', lw=0.8)
    ax.plot(rpm, rpm / 60, 'r--', lw=0.8, label='1X inner')
    ax.plot(rpm, 1.2 * rpm / 60, 'm--', lw=0.8, label='1X outer (1.2 × inner)')
    for w in crit['inner']:
        ax.plot(w, w / 60, 'ko', ms=3)
    ax.set_xlabel('inner rotor speed (r/min); outer at 1.2×')
    ax.set_ylabel('natural frequency (Hz)')
    ax.set_ylim(0, 300)
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    ax.set_title(f'Campbell diagram ({model}), linearised at the static equilibrium',
                 fontsize=10)
    name = _save(fig, out / f'campbell_{model}.png')
    modes = lin.damped_modes(10000 * RPM, 12000 * RPM)
    return {'critical_rpm': crit, 'file': name, 'slowest_decay': float(np.min(modes[1]))}


# -- verdicts ---------------------------------------------------------------------------------
def verdict(parts):
    """parts: [(text, passed, exclusive)], passed True / False / None (undecided: weak points
    stand where firm ones would decide) / NOT_RUN. An exclusive part that fails (the model
    firmly shows what the paper rules out) makes it 'contradicted'; a part whose runs do not
    exist makes it 'untested'; 'reproduced' needs every part to hold."""
    if any(p[2] and p[1] is False for p in parts):
        return 'contradicted'
    if any(p[1] == NOT_RUN for p in parts):
        return 'untested'
    n_ok = sum(p[1] is True for p in parts)
    if parts and n_ok == len(parts):
        return 'reproduced'
    return 'partly reproduced' if n_ok else 'not reproduced'


def _parts_text(parts):
    mark = {True: 'yes', False: 'no', None: 'undecided', NOT_RUN: 'not run'}
    return '; '.join(f'{t}: {mark[ok]}' for t, ok, _ in parts)


def verdict_class(row, late, two_windows):
    """'P1', 'Pn', 'QP', 'C' for a firm static-start point, 'weak' otherwise; re-derives the
    row's confidence and K01 from its stored evidence and window-B returns late (n, 4) m
    (evidence.reassess), so the rules apply alike to fresh runs and to committed tables."""
    if row.get('status') != 'ok' or not row.get('class'):
        return 'weak'
    row['confidence'], row['K01'] = reassess(row, late, two_windows)
    if row['confidence'] != 'firm':
        return 'weak'
    g = group(row['class'])
    if g == 'P':
        return 'P1' if int(row['period'] or 0) == 1 else 'Pn'
    if g == 'F':                   # a forced torus: one smeared point, or several
        return 'P1' if late is not None and base_difference(late[:, 0])[1] == 1 else 'Pn'
    return {'Q': 'QP', 'C': 'C'}.get(g, 'weak')


def _sel(rows, lo=-1e9, hi=1e9):
    return [r for r in rows if lo - 1e-9 <= r['value_display'] <= hi + 1e-9]


def _frac(rows, classes):
    return (sum(r['vclass'] in classes for r in rows) / len(rows)) if rows else float('nan')


def census(rows):
    """'P1 a, Pn b (P2 x2, P4 x3), QP c, C d, weak e' of the rows' verdict classes."""
    n = {k: sum(r['vclass'] == k for r in rows) for k in ('P1', 'Pn', 'QP', 'C', 'weak')}
    pn = {}
    for r in rows:
        if r['vclass'] == 'Pn':
            lab = r['class'] if group(r['class']) == 'P' else 'QPf'
            pn[lab] = pn.get(lab, 0) + 1
    pn_text = (' (' + ', '.join(f'{k} ×{v}' for k, v in sorted(pn.items())) + ')') if pn else ''
    return (f'firm P1 {n["P1"]}, Pn {n["Pn"]}{pn_text}, QP {n["QP"]}, C {n["C"]}; '
            f'weak {n["weak"]}')


def longest_run(rows, classes):
    """(length, (first, last) value) of the longest run of consecutive points in classes."""
    classes = (classes,) if isinstance(classes, str) else classes
    best, cur, start, best_span = 0, 0, None, None
    for r in rows:
        if r['vclass'] in classes:
            cur += 1
            start = r['value_display'] if cur == 1 else start
            if cur > best:
                best, best_span = cur, (start, r['value_display'])
        else:
            cur = 0
    return best, best_span


def chaos_threshold(rows, window_um=1.0, frac=0.7):
    """Smallest clearance from which at least frac of the points within window_um are firm
    chaos (the point itself firm chaos); None if never."""
    for r in rows:
        if r['vclass'] != 'C':
            continue
        win = _sel(rows, r['value_display'], r['value_display'] + window_um)
        if len(win) >= 3 and _frac(win, ('C',)) >= frac:
            return r['value_display']
    return None


def first_not(rows, classes, above=-1.0):
    r = next((r for r in rows if r['value_display'] >= above and r['vclass'] not in classes),
             None)
    return (r['value_display'], r['class'] + ('' if r['vclass'] != 'weak' else ', weak')) \
        if r else (None, '')


def _fmt(v, unit=' µm'):
    return 'none' if v is None else f'{v:g}{unit}'


def _span(s):
    return f', {s[0]:g}-{s[1]:g} µm' if s else ''


def _single_part(rows, where):
    f_1 = _frac(rows, SINGLE)
    return (f'single-point periodic (P1) {where} ({f_1:.0%} of {len(rows)}: {census(rows)})',
            f_1 >= RULES['periodic_frac'], False)


def claim_b(rows):
    lo = _sel(rows, hi=2.0 - 1e-6)
    thr = chaos_threshold(rows)
    onset, onset_cls = first_not(rows, SINGLE)
    qp, span = longest_run(_sel(rows, 0, thr if thr is not None else 1e9), 'QP')
    top = _sel(rows, 0.8 * rows[-1]['value_display'])
    f_c = _frac(top, ('C',))
    parts = [_single_part(lo, 'below 2 µm'),
             (f'first point that is not firm P1 {_fmt(onset)}'
              + (f' ({onset_cls})' if onset_cls else '')
              + f' within ±{RULES["threshold_tol_um"]:g} µm of 2 µm',
              onset is not None and abs(onset - 2.0) <= RULES['threshold_tol_um'], False),
             (f'quasi-periodic stage before chaos (longest firm QP run {qp} points{_span(span)})',
              qp >= RULES['qp_run'], False),
             (f'chaos at the top 20 % of the range (firm C {f_c:.0%}; chaos threshold '
              f'{_fmt(thr)})', f_c >= RULES['chaos_frac'], False)]
    return parts, {'threshold': thr, 'qp_run': qp}


def claim_c(rows):
    lo = _sel(rows, hi=5.0 - 1e-6)
    qp1, s1 = longest_run(_sel(rows, 5.0, 18.0), 'QP')
    p20, s20 = longest_run(_sel(rows, 18.0, 22.0), SINGLE)
    pn20, sn20 = longest_run(_sel(rows, 18.0, 22.0), PERIODIC)
    qp2, s2 = longest_run(_sel(rows, 20.0, 28.0), 'QP')
    top = _sel(rows, 28.0)
    f_c = _frac(top, ('C',))
    thr = chaos_threshold(rows)
    parts = [_single_part(lo, 'below 5 µm'),
             (f'QP band after 5 µm (longest firm QP run {qp1}{_span(s1)})',
              qp1 >= RULES['qp_run'], False),
             (f'periodic again near 20 µm (longest firm P1 run in 18-22 µm: {p20}{_span(s20)};'
              f' firm periodic of any period: {pn20}{_span(sn20)})', p20 >= 2, False),
             (f'QP again in 20-28 µm (longest firm QP run {qp2}{_span(s2)})',
              qp2 >= RULES['qp_run'], False),
             (f'chaos at 28-30 µm (firm C {f_c:.0%}; chaos threshold {_fmt(thr)})',
              f_c >= RULES['chaos_frac'], False)]
    return parts, {'threshold': thr, 'qp_run': qp1}


def claim_d(rows):
    lo = _sel(rows, hi=2.0)
    hi = _sel(rows, 3.5 + 1e-6)
    f_c = _frac(hi, ('C',))
    thr = chaos_threshold(rows)
    mid = _sel(rows, 2.0 + 1e-6)
    f_q = _frac(mid, ('QP',))
    qp, span = longest_run(_sel(rows, 2.0, thr if thr is not None else 1e9), 'QP')
    # Between 2 µm and the threshold the route is decided by firm points only.
    route = _sel(rows, 2.0 + 1e-6, thr if thr is not None else 1e9)
    f_weak = _frac(route, ('weak',))
    if f_q > RULES['qp_none_frac'] or qp >= RULES['qp_run']:
        direct = False
    elif thr is None or f_weak > RULES['qp_none_frac']:
        direct = None
    else:
        direct = True
    parts = [_single_part(lo, 'at and below 2 µm'),
             (f'chaos above 3.5 µm (firm C {f_c:.0%} of {len(hi)}; threshold {_fmt(thr)})',
              f_c >= RULES['chaos_frac'], False),
             (f'directly: no QP stage (firm QP {f_q:.0%} of the points above 2 µm, longest run '
              f'{qp}; weak {f_weak:.0%} of the {len(route)} points from 2 µm to the threshold)',
              direct, True)]
    return parts, {'threshold': thr, 'qp_run': qp}


def intermittency_part(res):
    """Type-I intermittency: analysis.chaos.intermittency on the recorded return series."""
    if res is None:
        return ('intermittency: no return series past the onset in the data', None, False)
    if isinstance(res, str):
        return (f'intermittency: {res}', False, False)
    n = len(res.distance)
    if n:
        periods = ', '.join(f'P{k}' for k in sorted(set(int(k) for k in res.period)))
        used = (f'{n} clearance(s) with 5 or more complete laminar phases at ε '
                f'{res.distance.min():.2g}-{res.distance.max():.2g} µm, base period {periods}, '
                f'mean laminar length {res.mean_length.min():.1f}-{res.mean_length.max():.1f} '
                f'returns, laminar fraction {res.fraction[0]:.2f} → {res.fraction[-1]:.2f}, '
                f'median CV of the lengths {np.median(res.length_cv):.2f}')
    else:
        used = 'no clearance with 5 complete laminar phases'
    if res.settling:
        used += ('; left out, still converging to an orbit: '
                 + ', '.join(f'{v:g}' for v in res.settling) + ' µm')
    exp = ('exponent not fitted (fewer than 3 such clearances)' if not np.isfinite(res.exponent)
           else f'fitted exponent {round(res.exponent, 2) + 0.0:.2f} ± {res.exponent_err:.2f} '
           '(type I: 0.5)')
    checks = ', '.join(f'{k} {"yes" if v else "no"}' for k, v in res.checks.items())
    return (f'intermittency past the onset {res.onset:g} µm ({used}; {exp}'
            + (f'; {checks}' if checks else '') + ')', res.type_i, False)


def claim_routes(model, res):
    thr = {b: res['claim_info'][b]['threshold'] for b in res['claim_info']}
    qp = {b: res['claim_info'][b]['qp_run'] for b in res['claim_info']}
    inner = [b for b in (1, 2) if b in thr]
    outer = [b for b in (3, 4) if b in thr]
    parts = [(f'bearings 1/2 through QP (longest firm QP runs '
              f'{", ".join(str(qp[b]) for b in inner)})',
              all(qp[b] >= RULES['qp_run'] for b in inner), False)]
    if outer:
        parts.append((f'bearings 3/4 directly (longest firm QP runs '
                      f'{", ".join(str(qp[b]) for b in outer)}; thresholds '
                      f'{", ".join(_fmt(thr[b]) for b in outer)})',
                      all(qp[b] < RULES['qp_run'] and thr[b] is not None for b in outer), False))
        t_in = [thr[b] for b in inner]
        t_out = [thr[b] for b in outer]
        known = all(t is not None for t in t_in + t_out)
        parts.append((f'chaos thresholds of bearings 1/2 ({", ".join(_fmt(t) for t in t_in)}) '
                      f'above those of 3/4 ({", ".join(_fmt(t) for t in t_out)})',
                      known and min(t_in) > max(t_out), False))
    else:
        parts.append(('bearings 3/4 (no sweep on this model)', NOT_RUN, False))
    return parts


def claim_a(model, s1):
    vcl = s1['vc_lines']
    present = all(a > 1e-4 for _, a in vcl.values())
    nr = s1['nonrepeat']
    parts = [('VC line of each bearing in its deflection (' + ', '.join(
        f'b{b} {a * 1e3:.2g} nm at {f:.3g} Hz' for b, (f, a) in vcl.items()) + ')', present,
        False),
        (f'inner rotor periodic (non-repeat over T_eq {nr["inner"]:.3f})',
         nr['inner'] < RULES['nonrepeat_periodic'], False),
        (f'outer rotor quasi-periodic (non-repeat over T_eq {nr["outer"]:.3f})',
         nr['outer'] >= RULES['nonrepeat_periodic'], False)]
    if s1['measured']:
        n_ok = sum(m[4] for m in s1['measured'])
        parts.append((f'reconstruction line amplitudes within ±5 % ({n_ok}/{len(s1["measured"])})',
                      n_ok == len(s1['measured']), False))
    return parts


def claim_f(fig6):
    o = fig6['orders']
    vcn = list(fig6['vc_orders'])

    def growth(rotor):
        lo = sum(o[rotor][n][0] for n in vcn)
        hi = sum(o[rotor][n][1] for n in vcn)
        return hi / lo if lo > 0 else float('inf'), lo, hi
    gi, li, hi_i = growth('inner')
    go, lo_o, hi_o = growth('outer')
    g = RULES['order_growth']
    return [(f'VC orders grow with speed in rotor I (sum {li:.2g} -> {hi_i:.2g} µm, ×{gi:.2g})',
             gi >= g, False),
            (f'little change in rotor II (×{go:.2g})', 1 / g <= go <= g, False)]


def claim_e17(jt, peaks_by_beta):
    betas = sorted({b for b, _ in jt})
    hyst = {b: [c for d in ('up', 'down') for c in jt.get((b, d), {}).get('chains', [])
                if c[2]] for b in betas}
    band = {}
    for b in betas:
        up = [c for c in jt.get((b, 'up'), {}).get('chains', []) if c[2] and c[1][-1] < c[1][0]]
        down = [c for c in jt.get((b, 'down'), {}).get('chains', [])
                if c[2] and c[1][-1] > c[1][0]]
        if down:
            top = up[0][0][0] if up else None     # None: upper branch to the end of the range
            band[b] = (down[-1][0][-1], top)
    pk = [peaks_by_beta[b] for b in betas if peaks_by_beta.get(b) is not None]
    bend = len(pk) >= 2 and pk[-1] - pk[0] >= RULES['bend_rpm']
    jump = any(hyst[b] for b in betas if b > 0)

    def width(b):
        lo, hi = band[b]
        return float('inf') if hi is None else hi - lo
    widths = [width(b) for b in betas if b in band]
    grows = len(widths) >= 2 and all(w2 >= w1 for w1, w2 in zip(widths, widths[1:]))
    band_text = ', '.join(f'β {b:g}: {band[b][0]:.0f}-'
                          + ('end of range' if band[b][1] is None else f'{band[b][1]:.0f}')
                          for b in betas if b in band) or 'none'
    pk_text = ', '.join(f'β {b:g}: {peaks_by_beta[b]:.0f}' for b in betas
                        if peaks_by_beta.get(b) is not None)
    return [(f'rightward bend (up-sweep peak at {pk_text} r/min)', bend, False),
            ('jump and hysteresis for β > 0', jump, False),
            (f'hysteresis band grows with β ({band_text})', grows, False)]


def claim_e18(jt, peaks0):
    if len(peaks0) < 2:
        return [('two resonance zones found at β = 0', False, False)], None
    boundary = 0.5 * (peaks0[0] + peaks0[1])
    zone = {1: [], 2: []}
    by_beta = {}
    for (b, d), v in sorted(jt.items()):
        for speeds, amps, h in v['chains']:
            if h and b > 0:
                z = 1 if speeds[0] < boundary else 2
                zone[z].append(f'β {b:g} {d} {speeds[0]:.0f}')
                by_beta.setdefault(b, set()).add(z)
    holds = [b for b, zs in sorted(by_beta.items()) if zs == {2}]
    holds_text = ', '.join(f'{b:g}' for b in holds) or 'none'
    return [(f'jumps at the second critical zone (> {boundary:.0f} r/min: '
             f'{"; ".join(zone[2]) or "none"})', bool(zone[2]), False),
            (f'none at the first (< {boundary:.0f} r/min: {"; ".join(zone[1]) or "none"}; '
             f'second zone only, as the paper says, at β {holds_text})',
             not zone[1], True)], boundary


# -- report -----------------------------------------------------------------------------------
def _git_commit():
    """Short HEAD of the working directory's repository, if any (informative only)."""
    try:
        head = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], text=True,
                              capture_output=True, check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(['git', 'diff', '--quiet', 'HEAD', '--', 'dualrotor_ros/model',
                                'config'], timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return head + (' (with uncommitted changes to the model)' if dirty else '')


def _img(name, width=420):
    return f'<img src="{name}" width="{width}">'


def _grid_text(settings, b):
    start, stop, step, fine, windows = settings['grids_um'][b]
    text = f'{start:g}-{stop:g} µm in {step:g} µm steps'
    if fine and windows:
        text += f', {fine:g} µm in ' + ', '.join(f'{lo:g}-{hi:g}' for lo, hi in windows)
    return text


def write_report(out, quick, settings, results, timings, total_s):
    L = []
    add = L.append
    mode = 'QUICK (coarse grids, CI check; not the reference result)' if quick else 'full'
    texts = claim_texts()
    add('# Li & Chen 2015 against the dualrotor_ros model: one verdict per claim\n')
    src = results.get('from_data')
    if src:
        add(f'Generated by `dualrotor reproduce --from-data` at commit {_git_commit()}, on '
            f'{time.strftime("%Y-%m-%d %H:%M")}: **no new sweep point**; the verdict rules '
            f'below re-applied to the sweep tables of `data/` as committed in '
            f'**{src["data_commit"]}** (see Provenance). Wall time {total_s / 60:.1f} min.\n')
    else:
        add(f'Generated by `dualrotor reproduce{" --quick" if quick else ""}` (mode: '
            f'**{mode}**), commit {_git_commit()}, on {time.strftime("%Y-%m-%d %H:%M")}. Wall '
            f'time **{total_s / 60:.1f} min** on {os.cpu_count()} cores ('
            + ', '.join(f'{k} {v:.0f} s' for k, v in timings.items()) + ').\n')
    add('Models: **default** = the reconstruction (docs/model.md §6); **paper_fit** = its '
        'overlay (docs/model.md, "paper_fit overlay": φ_II = π, support β 0.06, c = 620 N s/m); '
        '**realistic** = default with SKF 6205 (bearings 1-3) and 6203 (bearing 4) race radii '
        'and ball counts, so the VC and ball-pass frequencies are incommensurate with the '
        'shaft speeds (config/scenarios.yaml). The paper\'s equations and tables did not '
        'survive (docs/model.md §0, §11): its claims are qualitative targets, and every '
        'verdict below follows the stated rule from this run\'s numbers.\n')
    add('Amplitude convention everywhere in this report and its figures: **zero-to-peak** '
        '(half peak-to-peak of a time signal; single-sided line amplitude of a spectrum), '
        'in µm. (The rig dashboard and `dualrotor analyze` show peak-to-peak, as rig software '
        'does.)\n')

    missing = {k: v for k, v in results['completeness'].items() if v[0] < v[1]}
    if missing:
        add('**Incomplete sweeps** (rows present / expected; verdicts use what is there): '
            + ', '.join(f'{k} {a}/{b}' for k, (a, b) in missing.items()) + '.\n')
    add('## Verdicts\n')
    add('| claim | paper (surviving text) | ' + ' | '.join(MODELS) + ' |')
    add('|---|---|' + '---|' * len(MODELS))
    for cid in ('a', 'f', 'b', 'c', 'd3', 'd4', 'r', 'e17', 'e18'):
        figs, text = texts[cid]
        cells = []
        for m in MODELS:
            parts = results['claims'][m].get(cid)
            if parts is None:
                cells.append('not run on this model')
                continue
            if isinstance(parts, Carried):
                cells.append(parts.cell + CARRIED_CELL)
                continue
            cells.append(f'**{verdict(parts)}**: {_parts_text(parts)}')
        add(f'| {figs} | {text} | ' + ' | '.join(cells) + ' |')
    add('')
    add('Verdict rule: **reproduced** when every part holds; **partly reproduced** when some '
        'do; **not reproduced** when none does; **contradicted** when the model firmly shows '
        'what the paper rules out (a firm quasi-periodic stage where the paper says "directly", '
        'jumps at the first critical where it says "not the first"); **untested** when a part\'s '
        'runs do not exist on the model. **Only firm points count** (`confidence` in the CSVs, '
        're-derived here from the stored evidence): a weak point is drawn and listed but never '
        'carries a "yes"; a part that weak points would have to decide is **undecided** and '
        'keeps the claim below "reproduced". Where the paper says periodic with a single '
        'Poincaré point (bearings 1-4 at small clearance, bearing 2 near 20 µm), the part needs '
        '**P1**: firm period 1 at T_eq, or on real bearing geometry a firm forced torus QPf '
        'around one point (its returns spread only by the VC ripple); firm Pn (n > 1) is '
        'counted and named (P2 ×k, ...) but is not the paper\'s orbit. Parts use the '
        f'static-start class of each point: P1 / firm-chaos fractions of at least '
        f'{RULES["periodic_frac"]:.0%} / {RULES["chaos_frac"]:.0%}, a QP stage = at least '
        f'{RULES["qp_run"]} consecutive firm quasi-periodic points, "no QP" = at most '
        f'{RULES["qp_none_frac"]:.0%} firm QP points above 2 µm and no such stage (undecided '
        f'when more than {RULES["qp_none_frac"]:.0%} of the points from 2 µm to the threshold '
        f'are weak), a chaos threshold = the first firm chaotic clearance with '
        f'{RULES["chaos_frac"]:.0%} firm chaos in the next 1 µm, thresholds within '
        f'±{RULES["threshold_tol_um"]:g} µm, intermittency = type I by '
        '`analysis.chaos.intermittency` (the laminar test adapts the base period to each '
        'clearance; mean laminar length against the distance ε from the onset fitted as '
        'ε^-a with a within two standard errors of 1/2, the error at most 0.15, on three or '
        'more clearances with five complete laminar phases; the laminar fraction falling past '
        'the onset; the laminar lengths scattered, coefficient of variation at least 0.25, as '
        'chaotic reinjection scatters them and a torus does not; a clearance whose repeat '
        'error still falls tenfold over its record is converging to an orbit and left out), '
        'a periodic response = '
        f'non-repeat over one T_eq below {RULES["nonrepeat_periodic"]:g}, growth = a factor '
        f'{RULES["order_growth"]:g}, a bend = the peak moving by {RULES["bend_rpm"]:g} r/min.\n')
    add('### Where the reconstruction and the paper disagree\n')
    for line in results['disagreements']:
        add(f'* {line}')
    add('')

    add('## How the classes are decided\n')
    add(f'Each clearance runs from three starts: its own static equilibrium, and continuation '
        f'up and down the grid (the state, the phases and the clock carried from value to '
        f'value). Static start: dt ≤ {settings["dt"]:g} s with T_eq on whole steps, '
        f'{settings["transient_teq"]} T_eq dropped, window A = {settings["points"]} returns '
        f'every T_eq with a Lyapunov estimate (two trajectories, d0 = 1e-9 on x_I, '
        f'renormalised every T_eq); then on to twice the transient and window B = another '
        f'{settings["points"]} returns; where window A is not periodic and |λ| < '
        f'{settings["lyapunov_near"]:g} 1/s the Lyapunov run goes on through window B '
        f'({2 * settings["transient_teq"]} T_eq in all). λ carries a standard error from five '
        f'batch means. The class is window B\'s; **U** (unsettled) when windows A and B fall '
        f'in different groups; **P~** = contracting but not converged (its own grey hollow '
        f'marker, never drawn as periodic). Continuation: {settings["continuation_teq"]} T_eq '
        f'dropped at each value, {settings["continuation_points"]} returns (no λ; a '
        f'contracting repeat error marks P~). Firm evidence per kind: periodic = exact repeat '
        f'(2 nm) in window B, window A periodic or contracting towards it; quasi-periodic = '
        f'closed Poincaré curve + the strongest line of '
        f'the return series away from the base orbits\' fractions (q ≤ 4) + a line spectrum '
        f'(flatness < 0.1) + |λ| ≤ 1 + 2σ; chaotic = λ − 2σ > 0 + broadband returns (flatness '
        f'> 0.1) + 0-1 test K > 0.5 (the spectra use the returns differenced over the base '
        f'period, which removes the base orbit\'s own lines; the 0-1 test runs on window B\'s '
        f'x_I returns, as they are when they repeat within 2 nm and differenced otherwise, '
        f'with the mean removed and c kept off the series\' own lines: exactly periodic points '
        f'give K < 0.2). Other classes are marked weak in the CSV (`confidence`). '
        f'Coexisting attractors: at one clearance, runs '
        f'from different starts whose exact periodic sets lie more than 50 nm apart, or whose '
        f'returns (tori, strange attractors, orbits not yet reached) have means that differ by '
        f'more than 15 % of its range in any coordinate (three standard errors of a mean of 50 '
        f'returns); they are '
        f'counted in the tables and marked by purple lines in the bifurcation figures. The '
        f'continuation runs carry no λ, so starts are compared by geometry alone (exact '
        f'periodic sets point by point, anything else by its mean).\n')
    add('Grids: ' + '; '.join(f'bearing {b}: {_grid_text(settings, b)}' for b in (1, 2, 3, 4))
        + '.\n')

    for model in MODELS:
        res = results[model]
        add(f'## {model}\n')
        add('| bearing | values | P / QPf / P~ / QP / U / C (static start) | firm | firm '
            'verdict classes | weak points (values) | coexisting attractors (values) | '
            'agreement with the reference classes |')
        add('|---|---|---|---|---|---|---|---|')
        for b in S2_BEARINGS[model]:
            st = _by_direction(res['s2_rows'][b], 'static')
            counts = {k: sum(r['kind'] == k for r in st) for k in
                      ('periodic', 'forced quasi-periodic', 'not converged', 'quasi-periodic',
                       'unsettled', 'chaotic')}
            firm = sum(r['vclass'] != 'weak' for r in st)
            weak = [r['value_display'] for r in st if r['vclass'] == 'weak']
            weak_text = f'{len(weak)}' + (' (' + ', '.join(f'{v:g}' for v in weak) + ')'
                                          if 0 < len(weak) <= 12 else
                                          f' ({weak[0]:g}-{weak[-1]:g} µm)' if weak else '')
            vc = census(st).split('; ')[0].replace('firm ', '')
            co = sorted(res['coexist'][b])
            co_text = f'{len(co)}' + (f' ({co[0]:g}-{co[-1]:g} µm)' if co else '')
            ag = res['agreement'].get(b)
            ag_text = (f'{ag[0]}/{ag[1]} by P/Q/C group' if ag and ag[1] else '-')
            add(f'| {b} | {len(st)} | ' + ' / '.join(str(v) for v in counts.values())
                + f' | {firm} | {vc} | {weak_text} | {co_text} | {ag_text} |')
        add('')
        add(' '.join(_img(f) for f in res['bif_files']) + '\n')
        if res.get('intermittency_files'):
            add('Intermittency: ' + ' '.join(_img(f) for f in res['intermittency_files']) + '\n')
        add('Figs 4-6: ' + ' '.join(_img(f) for f in res['s1_files'] + res['fig6_files'])
            + '\n')
        cb = res['campbell']
        add('Critical speeds (r/min, linearised): inner-excited '
            + ', '.join(f'{w:.0f}' for w in cb['critical_rpm']['inner']) + '; outer-excited '
            + ', '.join(f'{w:.0f}' for w in cb['critical_rpm']['outer'])
            + f'. Slowest decay at 10000/12000 r/min: {cb["slowest_decay"]:.1f} 1/s. '
            + _img(cb['file'], 360) + '\n')

    add('## Known answers (checks of this run)\n')
    ref = critical_reference()
    add('| check | this run | reference |')
    add('|---|---|---|')
    for model in ('default', 'paper_fit'):
        got = results[model]['campbell']['critical_rpm']
        for e in ('inner', 'outer'):
            if (model, e) in ref:
                add(f'| {model} critical speeds, {e}-excited (r/min) | '
                    + ', '.join(f'{w:.0f}' for w in got[e]) + ' | '
                    + ', '.join(map(str, ref[(model, e)])) + ' |')
        for name, f, amp, exp, ok in results[model]['s1_measured']:
            add(f'| {model} 100/120 r/min: {name} at {f:.3f} Hz (µm) | {amp:.4f} | {exp:g} ± 5 % '
                f'({"pass" if ok else "FAIL"}) |')
        if src:
            for line in src['s1_rows']:
                if line.startswith(f'| {model} 100/120'):
                    add(line.rstrip(' |') + CARRIED_ROW)
    jref = jump_reference()
    for model in S3_MODELS:
        for e in ('inner', 'outer'):
            for (beta, d), v in sorted(results[model]['jumps'][e].items()):
                r = jref.get((model, e, beta, d))
                if r:
                    add(f'| {model} {e}-excited β {beta:g} {d}: jumps | {v["jumps"]} | {r} |')
    add('')

    add('## Figs 17-18: resonance curves\n')
    add(f'Zero-to-peak x of rotor I (inner-excited) or II (outer-excited) over the last 10 '
        f'of 40 turns of rotor I per speed, steps of {settings["s3_step_rpm"]:g} r/min (inner), '
        'each direction from the static equilibrium at its first speed.\n')
    add('| model | excitation | β | direction | jumps (r/min, µm) | peak |')
    add('|---|---|---|---|---|---|')
    for model in S3_MODELS:
        for e in ('inner', 'outer'):
            for (beta, d), v in sorted(results[model]['jumps'][e].items()):
                add(f'| {model} | {e} | {beta:g} | {d} | {v["jumps"]} | {v["peak"]} |')
    add('')
    for model in S3_MODELS:
        add(' '.join(_img(f, 460) for f in results[model]['s3_files']) + '\n')

    if results.get('map'):
        mp = results['map']
        add('## 2-D map: motion class over clearance × speed\n')
        add(f'{mp["text"]} {_img(mp["file"], 560)}\n')
        add(f'Tidy CSV: `data/{mp["csv"]}` (one row per point: clearance, speeds, class, kind, '
            'confidence, evidence).\n')
    if results.get('provenance'):
        add(results['provenance'])
    (out / 'REPORT.md').write_text('\n'.join(L) + '\n')


def agreement(model, b, rows, ref):
    """(agree, n) by P/Q/C group against the reference fine run at the shared clearances."""
    if model not in REFERENCE_RUN:
        return None
    st = _by_direction(rows, 'static')
    agree = n = 0
    for r in st:
        other = ref.get((REFERENCE_RUN[model], b, round(r['value_display'], 6)))
        if other is None or not r['class']:
            continue
        n += 1
        g_ref = 'Q' if other.startswith('QP') else other[:1]
        g_ref = '~' if other == 'P~' else g_ref
        agree += g_ref == group(r['class'])
    return agree, n


def disagreements(results):
    """Every part of a claim that fails, per model (carried claims: their previous lines)."""
    out = []
    texts = claim_texts()
    for m in MODELS:
        for cid, parts in results['claims'][m].items():
            if isinstance(parts, Carried):
                out += parts.disagreements
                continue
            for text, ok, exclusive in parts:
                if ok is False:
                    out.append(f'**{m}**, {texts[cid][0]}: {text}'
                               + (' (the paper rules this out)' if exclusive else ''))
    return out or ['none found by the rules above']


CARRIED_CELL = ' (carried from the previous REPORT.md: this claim uses no motion class)'
CARRIED_ROW = ' (carried) |'
PREVIOUS_ACCOUNT = 'The previous report\'s account of how the tables were made:'


@dataclass
class Carried:
    """A claim cell taken from the previous REPORT.md (claims that use no motion class, when
    the runs behind them are not in data/)."""
    cell: str
    disagreements: list


def previous_report(path):
    """What --from-data carries from an existing REPORT.md: {(figures, model): cell},
    the disagreement lines per figures label, the S1 known-answer rows, the provenance
    (a report that was itself re-derived gives what it carried: re-running is idempotent)."""
    path = Path(path)
    if not path.exists():
        raise RuntimeError(f'{path} is missing: --from-data re-derives the verdicts of an '
                           'existing report and carries its Figs 4-6 cells')
    text = path.read_text()
    cells, dis, s1_rows = {}, {}, []
    for line in text.splitlines():
        cols = line.split(' | ')
        if line.startswith('| Fig') and len(cols) == 2 + len(MODELS):
            for m, c in zip(MODELS, cols[2:]):
                cells[(cols[0][2:], m)] = c.rstrip(' |').replace(CARRIED_CELL, '')
        elif line.startswith('* **'):
            dis.setdefault(line.split(':')[0], []).append(line[2:])
        elif '100/120 r/min:' in line and line.startswith('| '):
            s1_rows.append(line.replace(CARRIED_ROW, ' |').replace('  |', ' |'))
    prov = text.split('## Provenance', 1)[1].split('\n', 1)[1] if '## Provenance' in text else ''
    prov = prov.split(PREVIOUS_ACCOUNT, 1)[-1]
    return {'cells': cells, 'disagreements': dis, 's1_rows': s1_rows,
            'provenance': prov.strip()}


def _git(args, cwd):
    try:
        return subprocess.run(['git', *args], text=True, capture_output=True, check=True,
                              timeout=10, cwd=cwd).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ''


def data_commit(files):
    """(short commit, subject) of the last commit that changed any of the files."""
    files = [Path(f).resolve() for f in files if Path(f).exists()]
    if not files:
        return 'no file', ''
    cwd = files[0].parent
    names = [str(f) for f in files]
    line = _git(['log', '-1', '--format=%h%x09%s', '--', *names], cwd=cwd)
    if not line:
        return 'an uncommitted copy', 'not in a git repository'
    h, _, subject = line.partition('\t')
    dirty = _git(['status', '--porcelain', '--', *names], cwd=cwd)
    return h + (' (with uncommitted changes)' if dirty else ''), subject[:100]


def static_rows(rows, point_rows, two_windows):
    """Static-start rows sorted by value, each with its verdict class ('vclass')."""
    late = {}
    for p in point_rows:
        if p['direction'] == 'static':
            late.setdefault(row_key(p), []).append(
                (p['x_I_um'], p['y_I_um'], p['x_II_um'], p['y_II_um']))
    st = _by_direction(rows, 'static')
    for r in st:
        pts = late.get(row_key(r))
        r['vclass'] = verdict_class(r, np.asarray(pts) / UM if pts else None, two_windows)
    return st


def intermittency_series(settings, data, jobs, run=True):
    """{(model, bearing): {clearance µm: (n, 2) m}}: run and store the series (run=True), or
    read what data/ holds."""
    keys = [(m, b) for m in INTERMITTENCY_MODELS for b in (3, 4)]
    if run:
        tasks = [(SCENARIO[m], f'bearing_{b}.clearance', c * 1e-6, settings['dt'],
                  settings['transient_teq'], settings['intermittency_returns'])
                 for m, b in keys for c in settings['intermittency_um']]
        done = iter(_map(intermittency_run, tasks, jobs))
        out = {k: {c: next(done) for c in settings['intermittency_um']} for k in keys}
        data.mkdir(parents=True, exist_ok=True)
        for (m, b), series in out.items():
            write_intermittency(intermittency_path(data, m, b), series)
        return out
    return {(m, b): read_intermittency(intermittency_path(data, m, b)) for m, b in keys}


def reproduce(out, quick=False, jobs=None, progress=True, reuse_only=False, from_data=False,
              record_intermittency=False):
    """from_data: no simulation at all; the verdicts of the tables in <out>/data by the
    current rules (the Figs 4-6 cells, the S1 checks and the figures that need runs are
    carried from <out>/REPORT.md). record_intermittency (with from_data): run and store the
    intermittency series first (a few core-minutes)."""
    settings = QUICK if quick else FULL
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / 'data'
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    timings = {}
    previous = previous_report(out / 'REPORT.md') if from_data else None
    specs = [s for m in MODELS for s in s2_specs(m, settings)]
    specs += [s for m in S3_MODELS for s in s3_specs(m, settings)]
    mspec = map_spec(settings) if settings['map'] else None
    if mspec:
        specs.append(mspec)
    if reuse_only or from_data:     # figures and verdicts from the sweep rows in <out>/data
        paths = sweep_paths(specs, data)
    else:
        paths = run_sweeps(specs, data, jobs, progress=progress, draw=False)
    complete = completeness(specs, data)
    timings['sweeps'] = time.perf_counter() - t0
    t1 = time.perf_counter()
    sec = section_clearances()
    if from_data:
        s1_runs = runups = [None] * len(MODELS)
        sec_out = None
        int_series = intermittency_series(settings, data, jobs, run=record_intermittency)
    else:
        # Long S1 runs, run-ups, Poincaré/orbit sections and intermittency series.
        s1_runs = _map(s1_run, [(m, 9.0 + settings['s1_long_s']) for m in MODELS], jobs)
        runups = _map(runup, [(m, settings['runup_accel']) for m in MODELS], jobs)
        sec_tasks = [(SCENARIO[m], f'bearing_{b}.clearance', c * 1e-6, settings['dt'],
                      settings['transient_teq'], settings['section_teq'])
                     for m in MODELS for b in S2_BEARINGS[m] for c in sec[b]]
        sec_out = iter(_map(section_run, sec_tasks, jobs))
        int_series = intermittency_series(settings, data, jobs)
    timings['sections and runs'] = time.perf_counter() - t1
    t2 = time.perf_counter()
    ref = paper_fit_reference()
    texts = claim_texts()
    results = {'claims': {}}
    for mi, model in enumerate(MODELS):
        res = {'campbell': campbell(model, out)}
        claims = {}
        if from_data:
            for cid in ('a', 'f'):
                figs = texts[cid][0]
                claims[cid] = Carried(previous['cells'].get((figs, model), 'not in the report'),
                                      previous['disagreements'].get(f'* **{model}**, {figs}',
                                                                    []))
            res['s1_files'] = [f'fig04_{model}_s1_inner.png', f'fig05_{model}_s1_outer.png',
                               f'fig04_{model}_s1_bearing_spectra.png']
            res['fig6_files'] = [f'fig06_{model}_{n}.png' for n in
                                 ('waterfall_inner', 'waterfall_inner_log', 'waterfall_outer',
                                  'waterfall_outer_log', 'orders')]
            res['s1_measured'] = []
        else:
            s1 = figs_4_5(model, out, s1_runs[mi])
            fig6 = fig_6(model, out, settings, runups[mi])
            res['s1_files'], res['fig6_files'] = s1['files'], fig6['files']
            res['s1_measured'] = s1['measured']
            claims['a'], claims['f'] = claim_a(model, s1), claim_f(fig6)
        bs = S2_BEARINGS[model]
        rows = {b: read_rows(paths[f'{model}_S2-b{b}'][0]) for b in bs}
        pts = {b: read_rows(paths[f'{model}_S2-b{b}'][1]) for b in bs}
        static = {b: static_rows(rows[b], pts[b], settings['check_transient']) for b in bs}
        res['s2_rows'] = rows
        # Continuation runs carry no lambda: compare starts by geometry, not by class.
        res['coexist'] = {b: coexisting(branch_attractors(rows[b], pts[b]), by_kind=False)
                          for b in bs}
        res['agreement'] = {b: agreement(model, b, rows[b], ref) for b in bs}
        if from_data:
            res['bif_files'] = []
            for b in bs:
                bif, pmap = FIG_NAMES[b]
                path = out / f'{bif}_{model}_bifurcation_b{b}.png'
                plot_bifurcation(rows[b], pts[b], path, coexist=sorted(res['coexist'][b]),
                                 title=f'{bif[3:]} ({model}): Poincaré returns every T_eq '
                                       f'against the clearance of bearing {b}, 10000/12000 '
                                       'r/min')
                res['bif_files'] += [path.name, f'{pmap}_{model}_poincare_b{b}.png']
            res['bif_files'] += [f'fig{no}_{model}_orbits_{rot}_b{b}.png'
                                 for b, nos in ORBIT_FIGS.items() if b in bs
                                 for rot, no in zip(('I', 'II'), nos)]
        else:
            sections = {b: [(c, next(sec_out)) for c in sec[b]] for b in bs}
            res['bif_files'] = bifurcation_figures(model, out, rows, pts, res['coexist'],
                                                   sections)
        inter = {}
        res['intermittency_files'] = []
        if model in INTERMITTENCY_MODELS:
            for b in (3, 4):
                series = int_series.get((model, b)) or {}
                if not series:
                    continue
                inter[b] = intermittency_result(series, intermittency_onset(static[b]))
                res['intermittency_files'].append(
                    intermittency_figure(model, b, out, series, inter[b]))
        info = {}
        claims['b'], info[1] = claim_b(static[1])
        claims['c'], info[2] = claim_c(static[2])
        for b in (3, 4):
            if b in bs:
                claims[f'd{b}'], info[b] = claim_d(static[b])
                claims[f'd{b}'].append(intermittency_part(inter.get(b)))
        res['claim_info'] = info
        claims['r'] = claim_routes(model, res)
        res['jumps'], res['s3_files'] = {}, []
        if model in S3_MODELS:
            peaks = {}
            for e, name, no in (('inner', 'S3-I', 17), ('outer', 'S3-O', 18)):
                s3 = read_rows(paths[f'{model}_{name}'][0])
                res['jumps'][e] = jump_table(s3, e)
                # Where the up-sweep peaks (its largest amplitude; the range end when it rides
                # the upper branch all the way).
                peaks[e] = {b: res['jumps'][e][(b, 'up')]['peak_rpm']
                            for b in settings['betas'] if (b, 'up') in res['jumps'][e]}
                peaks[e + '0'] = resonance_peaks(s3, e, min(settings['betas']))
                for log in (False, True):
                    path = out / f'fig{no}_{model}_resonance_{e}{"_log" if log else ""}.png'
                    plot_resonance(s3, path, log=log,
                                   title=f'Fig {no} ({model}): resonance curves, {e}-excited '
                                         '(solid up, dashed down)')
                    res['s3_files'].append(path.name)
            claims['e17'] = claim_e17(res['jumps']['inner'], peaks['inner'])
            claims['e18'], _ = claim_e18(res['jumps']['outer'], peaks['outer0'])
        results['claims'][model] = claims
        results[model] = res
    if mspec:
        rows = read_rows(paths[mspec.name][0])
        path = out / f'{mspec.name}.png'
        kinds = plot_map(rows, path, title=map_title(mspec))[1]
        n_run = sum(r['run_s'] or 0 for r in rows)
        n_firm = sum(r['confidence'] == 'firm' for r in rows)
        results['map'] = {
            'file': path.name, 'csv': Path(paths[mspec.name][0]).name,
            'text': (f'{mspec.scenario}, {len(mspec.values)} clearances × {len(mspec.speeds)} '
                     f'inner speeds ({len(rows)} points, each from its own static equilibrium, '
                     f'{mspec.transient_teq} T_eq dropped, {mspec.points} returns, no λ: class '
                     f'from the returns, the contraction test and the 0-1 test). Counts: '
                     + ', '.join(f'{k} {v}' for k, v in kinds.items() if v)
                     + f'; firm {n_firm} of {len(rows)} (one window and no λ per point), so '
                     f'the map illustrates and decides no verdict. Compute: {n_run / 60:.1f} '
                     f'core-min; run inside the sweep pool ({jobs} workers).')}
    results['disagreements'] = disagreements(results)
    results['completeness'] = complete
    if from_data:
        commit, subject = data_commit([f for pair in paths.values() for f in pair])
        int_files = [intermittency_path(data, m, b) for m in INTERMITTENCY_MODELS
                     for b in (3, 4)]
        int_commit, int_subject = data_commit(int_files)
        results['from_data'] = {'data_commit': commit, 'data_subject': subject,
                                's1_rows': previous['s1_rows']}
        missing = [f'{m} b{b}' for m in INTERMITTENCY_MODELS for b in (3, 4)
                   if not int_series.get((m, b))]
        results['provenance'] = (
            '## Provenance\n\n'
            f'This report re-derives the verdicts of the sweep tables in `data/` (committed '
            f'in {commit}: {subject}) by the rules above without simulating: each '
            f'static-start point\'s '
            f'confidence and 0-1 K come again from its stored evidence and its window-B returns '
            f'(`evidence.reassess`). Carried unchanged from the previous report: the Figs 4-6 '
            f'verdicts and S1 checks (they use no motion class) and the figures that need runs '
            f'(S1, run-up, Poincaré sections, orbits). Redrawn from the tables: bifurcation '
            f'diagrams, resonance curves, the map'
            + (', the intermittency figures' if len(missing) < 4 else '') + '. '
            + (f'The intermittency series (`data/intermittency_*.csv.gz`, '
               f'{settings["intermittency_returns"]} '
               f'returns every T_eq after {settings["transient_teq"]} T_eq from the static '
               f'equilibrium, at {settings["intermittency_um"][0]:g}-'
               f'{settings["intermittency_um"][-1]:g} µm) were recorded with '
               f'`--record-intermittency` and committed in {int_commit} ({int_subject}). '
               if len(missing) < 4 else '')
            + (f'No intermittency series in data/ for {", ".join(missing)}: those parts are '
               f'undecided (`dualrotor reproduce --from-data --record-intermittency` runs '
               f'them). ' if missing else '')
            + f'\n\n{PREVIOUS_ACCOUNT}\n\n'
            + (previous['provenance'] or '(none given)') + '\n')
    timings['figures and verdicts'] = time.perf_counter() - t2
    total = time.perf_counter() - t0
    write_report(out, quick, settings, results, timings, total)
    return out / 'REPORT.md', total


def main(argv=None):
    p = argparse.ArgumentParser(
        prog='dualrotor reproduce',
        description="Regenerate the paper's figures (default, paper_fit and realistic models), "
                    'the verdict per claim (REPORT.md) and the data (<out>/data, resumable).')
    p.add_argument('--quick', action='store_true',
                   help='coarse grids and short transients (a few minutes on 2 cores)')
    p.add_argument('--out', help='output directory (the repository keeps its copy in '
                                 'docs/results)')
    p.add_argument('--from-data', metavar='DIR',
                   help='no simulation: re-derive the verdicts of DIR/data by the current '
                        'rules and rewrite DIR/REPORT.md (carrying what needs runs)')
    p.add_argument('--record-intermittency', action='store_true',
                   help='with --from-data: run and store the intermittency series first')
    p.add_argument('--jobs', type=int, help='worker processes (default: all cores)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.add_argument('--reuse-data', action='store_true',
                   help='run no new sweep points: figures and verdicts from <out>/data as it is')
    args = p.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        print(f'dualrotor reproduce: --jobs must be >= 1, got {args.jobs}', file=sys.stderr)
        return 2
    if bool(args.out) == bool(args.from_data):
        print('dualrotor reproduce: give either --out DIR or --from-data DIR', file=sys.stderr)
        return 2
    if args.record_intermittency and not args.from_data:
        print('dualrotor reproduce: --record-intermittency goes with --from-data',
              file=sys.stderr)
        return 2
    if args.from_data and not (Path(args.from_data) / 'data').is_dir():
        print(f'dualrotor reproduce: --from-data {args.from_data}: no data/ directory there',
              file=sys.stderr)
        return 2
    try:
        report, total = reproduce(args.out or args.from_data, args.quick, args.jobs,
                                  not args.quiet, reuse_only=args.reuse_data,
                                  from_data=bool(args.from_data),
                                  record_intermittency=args.record_intermittency)
    except (OSError, RuntimeError) as exc:
        print(f'dualrotor reproduce: {exc}', file=sys.stderr)
        return 1
    print(f'wrote {report} in {total / 60:.1f} min')
    return 0
