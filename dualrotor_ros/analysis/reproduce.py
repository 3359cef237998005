"""``dualrotor reproduce``: regenerate the paper's figure set and REPORT.md from the model.

Li & Chen 2015 (MODEL-SPEC.md): Figs 4-5 (S1 low-speed VC response), Fig 6 (run-up
waterfall), Figs 7-14 (bifurcation diagrams against each bearing's clearance, Poincaré maps and
orbits), Figs 17-18 (resonance curves, inner- and outer-excited, up and down), plus the critical
speeds. Everything runs twice: the spec's default model and the ``paper_fit`` overlay
(PAPER-FIT.md). The report sets each of the paper's claims beside what the model gives.
``--quick`` runs coarse grids and short transients (CI); the full run takes a few minutes.
"""
import argparse
import csv
import math
import os
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from dualrotor_ros.model import Simulator, load_parameters, load_scenarios
from dualrotor_ros.model.linear import _bearing_kinematics, linearise

from . import plots
from .orbit import orbit
from .poincare import equivalent_period
from .spectra import amplitude_spectrum
from .sweep import (RPM, grid, jumps, plot_bifurcation, plot_resonance, read_rows, row_key,
                    run_sweeps, spec_from_named, split_curves)
from .waterfall import waterfall

UM = 1e6
REPO = Path(__file__).resolve().parents[2]
REFERENCE_CSV = REPO / 'docs' / 'results' / 'reference' / 'paper-fit-fine.csv'
MODELS = ('default', 'paper_fit')
REFERENCE_RUN = {'default': 'default_fine', 'paper_fit': 'A_c620_fine'}
DPI = 100

# Spec 8.3 S1 amplitudes (µm, single-sided) and PAPER-FIT's y_I 1X for the overlay.
S1_EXPECTED = [('Delta_1y', 5.3333, 0.020), ('Delta_2y', 5.3333, 0.026),
               ('Delta_3y', 18.6667, 0.0091), ('Delta_4y', 9.0, 0.0091),
               ('y_I', 1.6667, 0.014), ('y_I', 2.0, 0.0042), ('y_I', 5.3333, 0.024)]
S1_EXPECTED_PAPER_FIT = {('y_I', 1.6667): 0.0152}

# Spec 8.2 critical speeds (r/min of the exciting rotor); PAPER-FIT 1 for the overlay (inner).
CRITICAL_RPM = {('default', 'inner'): (4644, 5051, 7076, 7659, 8681, 9597),
                ('default', 'outer'): (4644, 5051, 7110, 7618, 8725, 9537),
                ('paper_fit', 'inner'): (4585, 4877, 7031, 7579, 8544, 9364)}

# Spec section 10 classification of the default model against gamma_0 (µm): (lo, hi, label).
# A label with a number is compared exactly; 'P', 'QP', 'C' by kind; '?' is not scored.
SPEC_10 = {
    1: [(0, 1, 'P4'), (1.5, 1.5, 'P1'), (2, 2.5, 'P4'), (3, 3, 'P2'), (3.5, 3.5, 'P8'),
        (4, 4, 'P2'), (4.5, 4.5, 'C'), (5, 5, 'P1'), (5.5, 5.5, 'P'), (6, 7.5, 'C'),
        (8, 8, 'P2'), (8.5, 10, 'C')],
    2: [(0, 1, 'P4'), (2, 5, 'P1'), (6, 7, '?'), (8, 8, 'P3'), (9, 30, 'C')],
    3: [(0, 2.5, 'P4'), (3, 8.5, 'QP'), (9, 9, 'P'), (9.5, 10, 'QP')],
    4: [(0, 3, 'P4'), (3.5, 8, 'QP'), (8.5, 8.5, 'P'), (9, 10, 'QP')],
}
# Spec section 10 / PAPER-FIT 1 jump speeds (r/min): (excitation, beta, direction) -> text.
JUMP_REFERENCE = {
    'default': {('inner', 0.0, 'up'): 'none (single-valued)',
                ('inner', 0.02, 'up'): '8700 -> 8800', ('inner', 0.02, 'down'): '5700 -> 5600',
                ('inner', 0.05, 'up'): 'none (upper branch to 12000)',
                ('inner', 0.05, 'down'): '6200 -> 6100',
                ('inner', 0.1, 'up'): 'none (upper branch to 12000)',
                ('inner', 0.1, 'down'): '6700 -> 6600',
                ('outer', 0.0, 'up'): 'none (peaks 4560, 7560)',
                ('outer', 0.05, 'up'): '5280 -> 5400',
                ('outer', 0.05, 'down'): '5280 -> 5160; 9960 -> 9840',
                ('outer', 0.1, 'up'): '6360 -> 6480',
                ('outer', 0.1, 'down'): '11160 -> 11040; 5640 -> 5520'},
    'paper_fit': {('inner', 0.02, 'up'): '6700 -> 6800', ('inner', 0.02, 'down'): '5700 -> 5600',
                  ('outer', 0.05, 'up'): '12240 -> 12360',
                  ('outer', 0.05, 'down'): '5160 -> 5040'},
}
# Clearances (µm) shown as Poincaré maps / orbits, after the paper's Figs 8, 9, 13, 14.
SECTION_CLEARANCES_UM = {1: (1, 4.5, 7, 10), 2: (3, 6, 20, 28), 3: (2, 3.5, 5, 8),
                         4: (2, 3.5, 5, 8)}
ORBIT_BEARINGS = (2, 3)           # Figs 10-11 (bearing 2) and 15-16 (bearing 3)

FULL = {'dt': 1e-5, 'transient_teq': 200, 'points': 100, 'betas': (0.0, 0.02, 0.05, 0.1),
        's2_step_um': {1: 0.5, 2: 1.0, 3: 0.5, 4: 0.5}, 's3_step_rpm': 100.0,
        'runup_accel': 50.0, 'waterfall_hz': 4.0}
QUICK = {'dt': 1e-5, 'transient_teq': 100, 'points': 50, 'betas': (0.02, 0.05),
         's2_step_um': {1: 1.0, 2: 3.0, 3: 1.0, 4: 1.0}, 's3_step_rpm': 200.0,
         'runup_accel': 200.0, 'waterfall_hz': 8.0}


def model_overrides(model):
    """Dotted overrides that turn the default set into ``model`` (for scenarios other than S2)."""
    if model == 'default':
        return {}
    return dict(load_scenarios()[0]['paper_fit']['set'])


def s2_scenario(model):
    return 'S2' if model == 'default' else 'paper_fit'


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


# -- Figs 4-5: S1 low-speed varying compliance ----------------------------------------------
def s1_run(model, dt=1e-5, fs=1000.0, t_discard=9.0, t_end=15.0):
    """S1 from rest: (t, q (n, 14)) over t_discard..t_end, sampled at fs, and the params."""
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
    return t, q, params, tuple(np.asarray(k) for k in kp)


def figs_4_5(model, out):
    t, q, params, kp = s1_run(model)
    fs = 1.0 / (t[1] - t[0])
    delta = [T @ q.T for T in _bearing_kinematics(params)]    # (2, n) per bearing
    signals = {f'Delta_{b}y': delta[b - 1][1] for b in (1, 2, 3, 4)}
    signals['y_I'] = q[:, 1]
    signals['y_II'] = q[:, 5]
    vc = {'VC 1/2': 8 * 0.4 * 100 / 60, 'VC 4': 10 * 0.45 * 120 / 60,
          'VC 3': 10 * (0.4 * 100 / 60 + 0.6 * 120 / 60), '1X I': 100 / 60, '1X II': 2.0}
    # The 6 s window is 2 T_eq and every line sits on a bin: the boxcar window is exact.
    spectra = {n: amplitude_spectrum(s, fs, window='boxcar', probe=n) for n, s in signals.items()}
    measured = []
    for name, f, exp in S1_EXPECTED:
        if model == 'paper_fit':
            exp = S1_EXPECTED_PAPER_FIT.get((name, f), exp)
        amp = spectra[name].line(f, search_hz=0.01)[1]
        measured.append((name, f, amp, exp, abs(amp / exp - 1) <= 0.05))
    files = []
    for rotor, (ix, iy), fig_no in (('inner', (0, 1), 4), ('outer', (4, 5), 5)):
        fig = _figure((9.0, 7.0))
        gs = fig.add_gridspec(2, 2, width_ratios=(1.5, 1))
        ax_t = fig.add_subplot(gs[0, 0])
        ax_s = fig.add_subplot(gs[1, :])
        ax_o = fig.add_subplot(gs[0, 1])
        for i, lbl in ((ix, 'x'), (iy, 'y')):
            ax_t.plot(t, (q[:, i] - q[:, i].mean()) * UM, lw=0.7, label=f'{lbl} (mean removed)')
        ax_t.set_xlabel('time (s)')
        ax_t.set_ylabel(f'rotor {"I" if rotor == "inner" else "II"} (µm)')
        ax_t.legend(fontsize=7)
        ax_t.grid(True, lw=0.3)
        orb = orbit(t, q[:, ix], q[:, iy], kp[0 if rotor == 'inner' else 1], rotor=rotor)
        ax_o.plot(orb.x_um, orb.y_um, lw=0.6)
        ax_o.scatter(orb.kp_x_um, orb.kp_y_um, **plots.KP_STYLE)
        ax_o.set_aspect('equal', adjustable='datalim')
        ax_o.set_xlabel('x (µm)')
        ax_o.set_ylabel('y (µm)')
        ax_o.set_title('orbit (KP dots)', fontsize=9)
        spec = spectra['y_I' if rotor == 'inner' else 'y_II']
        ax_s.plot(spec.freq_hz, spec.amplitude_um, lw=0.8)
        for name, f in vc.items():
            ax_s.axvline(f, color='tab:red', lw=0.6, ls='--')
            ax_s.annotate(name, (f, 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                          va='top', ha='right', fontsize=7, color='tab:red')
        ax_s.set_xlim(0, 40)
        ax_s.set_xlabel('frequency (Hz)')
        ax_s.set_ylabel(f'{spec.probe} amplitude (µm 0-pk)')
        ax_s.set_title(spec.label(), fontsize=8)
        ax_s.grid(True, lw=0.3)
        fig.suptitle(f'Fig {fig_no} ({model}): S1 100/120 r/min, rotor '
                     f'{"I" if rotor == "inner" else "II"}, t = 9-15 s', fontsize=10)
        files.append(_save(fig, out / f'fig{fig_no:02d}_{model}_s1_{rotor}.png'))
    fig = _figure((7.5, 7.0))
    axes = fig.subplots(4, 1, sharex=True)
    for ax, b in zip(axes, (1, 2, 3, 4)):
        spec = spectra[f'Delta_{b}y']
        ax.plot(spec.freq_hz, spec.amplitude_um * 1e3, lw=0.8)
        f_vc = vc['VC 1/2'] if b in (1, 2) else vc[f'VC {b}']
        ax.axvline(f_vc, color='tab:red', lw=0.6, ls='--')
        ax.set_ylabel(f'Δ{b}y (nm)', fontsize=8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlim(0, 60)
    axes[-1].set_xlabel('frequency (Hz)')
    axes[0].set_title(f'S1 ({model}): bearing deflection spectra, VC lines dashed', fontsize=10)
    files.append(_save(fig, out / f'fig04_{model}_s1_bearing_spectra.png'))
    return {'measured': measured, 'files': files}


# -- Fig 6: waterfall from a run-up ---------------------------------------------------------
def fig_6(model, out, settings):
    accel = settings['runup_accel']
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
    q, w = np.concatenate(qs), np.concatenate(speed)
    t = np.arange(len(q)) / fs
    files, numbers, tracks = [], {}, {}
    orders = (1, 1.2, 2, 3.2, 5.4)
    for col, rotor in ((0, 'inner'), (1, 'outer')):
        wf = waterfall(q[:, col], fs, lambda tc: np.interp(tc, t, w) / RPM,
                       resolution_hz=settings['waterfall_hz'], probe=f'x_{rotor}')
        fig, numbers[rotor] = plots.plot_waterfall(
            wf, None, title=f'Fig 6 ({model}): run-up 500-10000 r/min at {accel:g} rad/s², '
                            f'x of rotor {"I" if rotor == "inner" else "II"}',
            f_max_hz=1000.0, orders=orders)
        files.append(_save(fig, out / f'fig06_{model}_waterfall_{rotor}.png'))
        tracks[rotor] = (wf.speed_rpm, {n: wf.order_track(n) for n in orders})
    # The cascade's linear scale shows 1X only; the order tracks on a log scale show the rest.
    fig = _figure((7.5, 5.6))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, rotor in zip(axes, ('inner', 'outer')):
        rpm, tr = tracks[rotor]
        for n, amp in tr.items():
            ax.semilogy(rpm, np.maximum(amp, 1e-6), lw=0.8, label=f'{n:g}X')
        ax.set_ylabel(f'x_{"I" if rotor == "inner" else "II"} (µm 0-pk)')
        ax.grid(True, lw=0.3, which='both')
        ax.legend(fontsize=7, ncol=5)
    axes[-1].set_xlabel('inner rotor speed (r/min)')
    axes[0].set_title(f'Fig 6 ({model}): order tracks of the run-up (3.2X = VC 1/2, '
                      '5.4X = VC 4)', fontsize=10)
    files.append(_save(fig, out / f'fig06_{model}_orders.png'))
    summary = {}
    for rotor, (rpm, tr) in tracks.items():
        lo, hi = rpm < 3000, rpm > 9000
        summary[rotor] = {n: (float(np.median(a[lo])), float(np.median(a[hi])))
                          for n, a in tr.items()}
    return {'files': files, 'duration_s': duration, 'orders': summary}


# -- Figs 7-14: bifurcation against clearance -----------------------------------------------
def s2_specs(model, settings):
    specs = []
    for b in (1, 2, 3, 4):
        named = spec_from_named(f'S2-b{b}', s2_scenario(model), dt=settings['dt'],
                                transient_teq=settings['transient_teq'],
                                points=settings['points'])
        stop = named.values[-1]
        specs.append(replace(named, values=grid(0.0, stop, settings['s2_step_um'][b] / UM),
                             name=f'{model}_S2-b{b}'))
    return specs


def s3_specs(model, settings):
    specs = []
    for excitation, name in (('inner', 'S3-I'), ('outer', 'S3-O')):
        named = spec_from_named(name, dt=settings['dt'])
        step = settings['s3_step_rpm'] * RPM * (1.0 if excitation == 'inner' else 1.2)
        values = grid(named.values[0], named.values[-1], step)
        specs.append(replace(named, values=values, support_betas=settings['betas'],
                             overrides=model_overrides(model), name=f'{model}_{name}'))
    return specs


def _nearest(values_um, target):
    return min(values_um, key=lambda v: abs(v - target))


def orbit_run(task):
    """Positions over the last 5 T_eq after the sweep's transient, at one clearance."""
    scenario, parameter, value, dt, transient = task
    params = load_parameters(scenario, {parameter: value, 'simulation.dt': dt,
                                        'simulation.sample_rate': 1.0 / (10 * dt)})
    t_eq, _, _ = equivalent_period(params['drive.inner_speed'] / (2 * math.pi),
                                   params['drive.outer_speed'] / (2 * math.pi))
    n = int(round(t_eq / (10 * dt)))
    sim = Simulator(params, max_block_samples=n)
    for _ in range(transient):
        sim.advance(n)
    return np.concatenate([sim.advance(n).q[:, [0, 1, 4, 5]].copy() for _ in range(5)])


def bifurcation_figures(model, out, rows_by_b, points_by_b, settings, jobs):
    names = {1: 'fig07a', 2: 'fig07b', 3: 'fig12a', 4: 'fig12b'}
    maps = {1: 'fig08', 2: 'fig09', 3: 'fig13', 4: 'fig14'}
    files = []
    chosen = {}
    for b in (1, 2, 3, 4):
        rows = rows_by_b[b]
        path = out / f'{names[b]}_{model}_bifurcation_b{b}.png'
        plot_bifurcation(rows, points_by_b[b], path,
                         title=f'{names[b][3:]} ({model}): Poincaré x_I vs clearance of '
                               f'bearing {b}, 10000/12000 r/min')
        files.append(path.name)
        grid_um = [r['value_display'] for r in rows]
        chosen[b] = [_nearest(grid_um, c) for c in SECTION_CLEARANCES_UM[b]]
        # The base orbit is P4 (default) or P2 (paper_fit): every k-th return shows one branch
        # of it, where a torus or a strange attractor around it is visible, not k far clusters.
        k = int(rows[0]['period'] or 1)
        fig = _figure((8.0, 7.5))
        axes = fig.subplots(2, 2).ravel()
        for ax, c, tag in zip(axes, chosen[b], 'abcd'):
            r = next(r for r in rows if r['value_display'] == c)
            pts = [p for p in points_by_b[b] if row_key(p) == row_key(r)][::k]
            ax.plot([p['x_I_um'] for p in pts], [p['y_I_um'] for p in pts], 'o', ms=2.5)
            lam = '' if r['lambda_per_s'] is None else f', λ = {r["lambda_per_s"]:.2g} 1/s'
            ax.set_title(f'({tag}) γ0 = {c:g} µm: {r["class"]}{lam}', fontsize=9)
            ax.set_xlabel('x_I (µm)')
            ax.set_ylabel('y_I (µm)')
            ax.grid(True, lw=0.3)
        fig.suptitle(f'{maps[b][3:]} ({model}): Poincaré maps every {k} T_eq (one branch of '
                     f'the P{k} base orbit), bearing {b}; classes from all returns', fontsize=10)
        files.append(_save(fig, out / f'{maps[b]}_{model}_poincare_b{b}.png'))
    tasks = [(s2_scenario(model), f'bearing_{b}.clearance', c / UM, settings['dt'],
              settings['transient_teq']) for b in ORBIT_BEARINGS for c in chosen[b]]
    histories = iter(_map(orbit_run, tasks, jobs))
    fig_no = {2: (10, 11), 3: (15, 16)}
    for b in ORBIT_BEARINGS:
        runs = [next(histories) for _ in chosen[b]]
        for (ix, iy), rotor, no in (((0, 1), 'I', fig_no[b][0]), ((2, 3), 'II', fig_no[b][1])):
            fig = _figure((8.0, 7.5))
            for ax, c, h, tag in zip(fig.subplots(2, 2).ravel(), chosen[b], runs, 'abcd'):
                r = next(r for r in rows_by_b[b] if r['value_display'] == c)
                ax.plot(h[:, ix] * UM, h[:, iy] * UM, lw=0.5)
                ax.set_title(f'({tag}) γ0 = {c:g} µm: {r["class"]}', fontsize=9)
                ax.set_xlabel(f'x_{rotor} (µm)')
                ax.set_ylabel(f'y_{rotor} (µm)')
                ax.set_aspect('equal', adjustable='datalim')
                ax.grid(True, lw=0.3)
            fig.suptitle(f'Fig {no} ({model}): orbits of rotor {rotor} over 5 T_eq, '
                         f'bearing {b}', fontsize=10)
            files.append(_save(fig, out / f'fig{no}_{model}_orbits_{rotor}_b{b}.png'))
    return files


# -- comparison with the references ---------------------------------------------------------
def _group(label):
    return 'Q' if label.startswith('QP') else label[:1]


def _spec10_label(b, gamma_um):
    for lo, hi, label in SPEC_10[b]:
        if lo - 1e-9 <= gamma_um <= hi + 1e-9:
            return label
    return '?'


def reference_rows(path=REFERENCE_CSV):
    """{(run, bearing, gamma0_um): class} from PAPER-FIT's fine runs (CSV as published)."""
    if not Path(path).exists():
        return {}
    with open(path, newline='') as f:
        return {(r['run'], int(r['bearing']), float(r['gamma0_um'])): r['class']
                for r in csv.DictReader(f)}


def agreement(model, b, rows, ref):
    """Counts against PAPER-FIT's fine run and (default model) spec section 10."""
    out = {'n': len(rows), 'pf_exact': 0, 'pf_group': 0, 'pf_n': 0, 's10_ok': 0, 's10_n': 0}
    for r in rows:
        g = round(r['value_display'], 6)
        other = ref.get((REFERENCE_RUN[model], b, g))
        if other is not None and r['class']:
            out['pf_n'] += 1
            out['pf_exact'] += other == r['class']
            out['pf_group'] += _group(other) == _group(r['class'])
        if model == 'default' and r['class']:
            want = _spec10_label(b, g)
            if want != '?':
                out['s10_n'] += 1
                exact = any(ch.isdigit() for ch in want)
                out['s10_ok'] += (r['class'] == want) if exact else (_group(r['class']) == want[0])
    return out


def class_runs(rows):
    """'0-1 P4; 1.5 P1; ...': runs of equal class with λ ranges."""
    parts, i = [], 0
    while i < len(rows):
        j = i
        while j + 1 < len(rows) and rows[j + 1]['class'] == rows[i]['class']:
            j += 1
        lo, hi = rows[i]['value_display'], rows[j]['value_display']
        lams = [r['lambda_per_s'] for r in rows[i:j + 1] if r['lambda_per_s'] is not None]
        span = f'{lo:g}' if i == j else f'{lo:g}-{hi:g}'
        lam = ''
        if lams:
            lam = (f' ({min(lams):.2g})' if len(lams) == 1
                   else f' ({min(lams):.2g}..{max(lams):.2g})')
        parts.append(f'{span} {rows[i]["class"] or rows[i]["status"]}{lam}')
        i = j + 1
    return '; '.join(parts)


def claim_b(rows):
    below = [r for r in rows if r['value_display'] < 2]
    after = [r for r in rows if r['value_display'] >= 2]
    first = next((r for r in after if _group(r['class'] or '?') != 'P'), None)
    first = f"{first['value_display']:g} µm {first['class']}" if first else 'none'
    tail = [r for r in rows if r['value_display'] >= 8]
    return (f"P below 2 µm: {sum(_group(r['class']) == 'P' for r in below)}/{len(below)}; "
            f"first non-P at/after 2 µm: {first}; "
            f"C at 8-10 µm: {sum(_group(r['class']) == 'C' for r in tail)}/{len(tail)}")


def _count(rows, pred, group):
    sel = [r for r in rows if pred(r['value_display'])]
    return f"{sum(_group(r['class'] or '?') == group for r in sel)}/{len(sel)}"


def claim_c(rows):
    return (f"P below 5 µm: {_count(rows, lambda g: g < 5, 'P')}; "
            f"QP in 5-18 µm: {_count(rows, lambda g: 5 <= g < 18, 'Q')}; "
            f"P in 18-22 µm: {_count(rows, lambda g: 18 <= g <= 22, 'P')}; "
            f"QP in 20-28 µm: {_count(rows, lambda g: 20 <= g < 28, 'Q')}; "
            f"C at 28-30 µm: {_count(rows, lambda g: g >= 28, 'C')}")


def claim_d(rows):
    return (f"P at <= 2 µm: {_count(rows, lambda g: g <= 2, 'P')}; "
            f"C above 3.5 µm: {_count(rows, lambda g: g > 3.5, 'C')}; "
            f"QP above 2 µm: {_count(rows, lambda g: g > 2, 'Q')}")


def jump_table(rows, excitation):
    amp = 'amplitude_xI_um' if excitation == 'inner' else 'amplitude_xII_um'
    out = {}
    curves = split_curves(rows)
    for (beta, direction), rs in curves.items():
        other = curves.get((beta, 'up' if direction == 'down' else 'down'), [])
        js = jumps(rs, amp)
        kept = _hysteretic(js, rs, other, amp)
        peak = max(rs, key=lambda r: r[amp] or 0)
        out[(beta, direction)] = {
            'jumps': '; '.join(' -> '.join(f'{v:.0f}' for v in speeds) + ' ('
                               + ' -> '.join(f'{a:.0f}' for a in amps) + ' µm)'
                               + ('' if hyst else ' [same both ways: no hysteresis]')
                               for (speeds, amps), hyst in _chains_marked(js, kept)) or 'none',
            'peak': f"{peak[amp]:.1f} µm at {peak['value_display']:.0f}"}
    return out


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


def _chains_marked(js, hysteretic):
    """Chains of jumps, each with whether any of its jumps is hysteretic."""
    keep = set(hysteretic)
    marked = []
    for chain in _chains(js):
        steps = list(zip(chain[0], chain[0][1:]))
        marked.append((chain, any(j[:2] in steps for j in keep)))
    return marked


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


# -- Campbell / critical speeds ---------------------------------------------------------------
def campbell(model, out):
    params = load_parameters(s2_scenario(model))
    lin = linearise(params)
    crit = {e: lin.critical_speeds(e) / RPM for e in ('inner', 'outer')}
    rpm = np.linspace(0, 12000, 41)
    freqs = np.array([lin.natural_frequencies(w * RPM, 1.2 * w * RPM)[:8] for w in rpm])
    fig = _figure((7.5, 5.0))
    ax = fig.add_subplot()
    ax.plot(rpm, freqs, color='tab:blue', lw=0.8)
    ax.plot(rpm, rpm / 60, 'r--', lw=0.8, label='1X inner')
    ax.plot(rpm, 1.2 * rpm / 60, 'm--', lw=0.8, label='1X outer (1.2 ω_I)')
    for w in crit['inner']:
        ax.plot(w, w / 60, 'ko', ms=3)
    ax.set_xlabel('inner rotor speed (r/min), ω_II = 1.2 ω_I')
    ax.set_ylabel('natural frequency (Hz)')
    ax.set_ylim(0, 300)
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    ax.set_title(f'Campbell diagram ({model}), linearised at S0', fontsize=10)
    name = _save(fig, out / f'campbell_{model}.png')
    modes = lin.damped_modes(10000 * RPM, 12000 * RPM)
    return {'critical_rpm': crit, 'file': name, 'slowest_decay': float(np.min(modes[1])),
            'rest_hz': lin.natural_frequencies()[:6]}


# -- report -----------------------------------------------------------------------------------
def _git_commit():
    """Short HEAD, flagged when the model or its config differ from it (a shared tree)."""
    try:
        head = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=REPO, text=True,
                              capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(['git', 'diff', '--quiet', 'HEAD', '--', 'dualrotor_ros/model',
                                'config'], cwd=REPO).returncode != 0
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'
    return head + (' (with uncommitted changes to the model)' if dirty else '')


def _img(name, width=480):
    return f'<img src="{name}" width="{width}">'


def write_report(out, quick, settings, results, timings, total_s):
    L = []
    add = L.append
    mode = 'QUICK (reduced grids, CI check; not the reference result)' if quick else 'full'
    add('# Li & Chen 2015 reproduced by the dualrotor_ros model\n')
    add(f'Generated by `dualrotor reproduce{" --quick" if quick else ""}` (mode: **{mode}**), '
        f'commit {_git_commit()}, on {time.strftime("%Y-%m-%d %H:%M")}. '
        f'Wall time **{total_s / 60:.1f} min** on {os.cpu_count()} cores '
        f'({", ".join(f"{k} {v:.0f} s" for k, v in timings.items())}).\n')
    add('Two models side by side: **default** = MODEL-SPEC.md section 6; **paper_fit** = the '
        'PAPER-FIT.md overlay A620 (phi_II = pi, support beta 0.06, c = 620 N s/m; for S3 the '
        'scenario\'s own beta set applies). Everything below is computed by this run; the '
        'reference columns quote MODEL-SPEC sections 8 and 10 and PAPER-FIT.md. The paper\'s '
        'own numbers are unknown (spec section 0), so its claims are qualitative targets.\n')
    add(f'Settings: dt = {settings["dt"]:g} s (T_eq/dt = 3000), S2 points from their own static '
        f'equilibrium, {settings["transient_teq"]} T_eq discarded, {settings["points"]} Poincaré '
        f'points every T_eq; lambda from two trajectories (d0 = 1e-9 on x_I, renormalised every '
        f'T_eq, positions + 1e-3 x velocities) over the same periods. S3: 40 turns of rotor I '
        f'per speed, last 10 recorded, steps of {settings["s3_step_rpm"]:g} r/min (inner), '
        f'betas {", ".join(f"{b:g}" for b in settings["betas"])}.\n')

    add('## Paper claims vs this model\n')
    add('| # | paper (surviving text) | default | paper_fit |')
    add('|---|---|---|---|')
    cl = results['claims']
    for key, text in (
            ('a', 'Figs 4-5, low speed: VC lines of each bearing in the response; inner rotor '
                  'periodic (closed orbit), outer rotor quasi-periodic (VC frequencies '
                  'irreducible)'),
            ('f', 'Fig 6: with speed, VC/combination components appear in the inner rotor; '
                  'little change in the outer'),
            ('b', 'Fig 7a/8, bearing 1: periodic below 2 µm, then quasi-periodic, then chaos'),
            ('c', 'Fig 7b/9, bearing 2: periodic below 5 µm, QP, periodic again at 20 µm, QP, '
                  'chaos'),
            ('d3', 'Fig 12a/13, bearing 3: periodic at 2 µm, chaos above 3.5 µm directly '
                   '(intermittency)'),
            ('d4', 'Fig 12b/14, bearing 4: the same route as bearing 3'),
            ('e', 'Figs 17-18: larger cubic support stiffness bends the resonance to the right; '
                  'jump and hysteresis; outer-excited only at the second critical')):
        add(f'| {key} | {text} | {cl["default"][key]} | {cl["paper_fit"][key]} |')
    add('')
    add('Known differences (MODEL-SPEC section 11): the reconstruction makes every VC and '
        'ball-pass frequency an integer multiple of 1/T_eq by choice of the race radii, so '
        'the low-speed response is exactly T_eq-periodic (the paper\'s "quasi-periodic from '
        'irreducible VC frequencies" cannot appear); the bearing-3/4 route in the default is '
        'to quasi-periodic motion, not chaos (paper_fit fixes that); the periodic window at '
        '20 µm for bearing 2 is not reproduced by either model; the S2 default orbit is P4.\n')

    add('## Critical speeds (linearised at S0, spec 8.2)\n')
    add('| model | excitation | this run (r/min) | reference (r/min) |')
    add('|---|---|---|---|')
    for model in MODELS:
        cb = results[model]['campbell']
        for e in ('inner', 'outer'):
            ref = CRITICAL_RPM.get((model, e))
            add(f'| {model} | {e} | {", ".join(f"{w:.0f}" for w in cb["critical_rpm"][e])} | '
                f'{", ".join(map(str, ref)) if ref else "-"} |')
    add('\nSlowest decay rate at 10000/12000 r/min: '
        + ', '.join(f'{m} {results[m]["campbell"]["slowest_decay"]:.1f} 1/s' for m in MODELS)
        + ' (spec 20.2, PAPER-FIT 25.2).\n')
    add(' '.join(_img(results[m]['campbell']['file'], 420) for m in MODELS) + '\n')

    add('## Figs 4-5: S1 varying-compliance vibration (100/120 r/min)\n')
    add('Single-sided line amplitudes over t = 9-15 s (boxcar window, lines on exact bins) '
        'against spec 8.3 (paper_fit: PAPER-FIT 1 for y_I at 1.667 Hz); pass = within ±5 %.\n')
    add('| signal | line (Hz) | default (µm) | paper_fit (µm) | expected default / paper_fit | '
        'pass |')
    add('|---|---|---|---|---|---|')
    md, mp = results['default']['s1']['measured'], results['paper_fit']['s1']['measured']
    for d, p in zip(md, mp):
        add(f'| {d[0]} | {d[1]:.3f} | {d[2]:.4f} | {p[2]:.4f} | {d[3]:g} / {p[3]:g} | '
            f'{"yes" if d[4] else "NO"} / {"yes" if p[4] else "NO"} |')
    add('')
    for model in MODELS:
        add(' '.join(_img(f, 420) for f in results[model]['s1']['files']) + '\n')

    add('## Fig 6: waterfall from a run-up\n')
    add(f'S2 unbalance, 500 -> 10000 r/min (inner; outer at 1.2x) at '
        f'{settings["runup_accel"]:g} rad/s^2 from the static equilibrium. Order lines: 1X, '
        '1.2X (outer 1X), 2X, 3.2X (VC of bearings 1/2), 5.4X (VC of bearing 4).\n')
    for model in MODELS:
        add(' '.join(_img(f, 420) for f in results[model]['fig6']['files']) + '\n')

    add('## Figs 7-14: bifurcation against bearing clearance (10000/12000 r/min)\n')
    add('Classes (PAPER-FIT section 3 recipe via `classify_motion`): Pk periodic, P~ '
        'contracting but not converged, QP closed curve, QP* weak QP, C chaos (lambda > 2), '
        'C~ weak chaos; lambda in 1/s in brackets.\n')
    for model in MODELS:
        add(f'### {model}\n')
        add('| bearing | classification vs gamma_0 (µm) | agreement with PAPER-FIT '
            f'{REFERENCE_RUN[model]} (exact class / P-Q-C group) | agreement with spec '
            'section 10 |')
        add('|---|---|---|---|')
        for b in (1, 2, 3, 4):
            ag = results[model]['agreement'][b]
            s10 = f'{ag["s10_ok"]}/{ag["s10_n"]}' if model == 'default' else '-'
            pf = (f'{ag["pf_exact"]}/{ag["pf_n"]} / {ag["pf_group"]}/{ag["pf_n"]}'
                  if ag['pf_n'] else 'reference not found')
            add(f'| {b} | {results[model]["classes"][b]} | {pf} | {s10} |')
        add('')
        add(' '.join(_img(f, 420) for f in results[model]['bif_files']) + '\n')
    add('Chaotic Poincaré points are not reproducible point by point between implementations '
        '(spec section 9); the comparison is by class only.\n')

    add('## Figs 17-18: resonance curves (jump and hysteresis)\n')
    add('Amplitude = half peak-to-peak of x_I (inner-excited, S3-I) or x_II (outer-excited, '
        'S3-O) over the last 10 turns at each speed. Each direction starts from the static '
        'equilibrium at its first speed.\n')
    add('| model | excitation | beta | direction | jumps found (r/min, µm) | peak | reference |')
    add('|---|---|---|---|---|---|---|')
    for model in MODELS:
        for e in ('inner', 'outer'):
            for (beta, direction), v in sorted(results[model]['jumps'][e].items()):
                ref = JUMP_REFERENCE[model].get((e, beta, direction), '-')
                add(f'| {model} | {e} | {beta:g} | {direction} | {v["jumps"]} | {v["peak"]} | '
                    f'{ref} |')
    add('')
    for model in MODELS:
        add(' '.join(_img(f, 460) for f in results[model]['s3_files']) + '\n')
    (out / 'REPORT.md').write_text('\n'.join(L) + '\n')


def claims(model, res):
    meas = res['s1']['measured']
    n_ok = sum(m[4] for m in meas)
    rows = res['s2_rows']
    jt = res['jumps']

    def hyst(e):
        found = [f'β {b:g} {d}: {v["jumps"]}' for (b, d), v in sorted(jt[e].items())
                 if v['jumps'] != 'none']
        return '; '.join(found) or 'no jumps'
    return {
        'a': (f'VC lines present at the spec 8.3 frequencies, {n_ok}/{len(meas)} amplitudes '
              'within ±5 %; response exactly T_eq-periodic by construction (VC lines are '
              'multiples of 1/T_eq), so no quasi-periodic outer rotor'),
        'f': '; '.join(
            f'rotor {"I" if r == "inner" else "II"}: ' + ', '.join(
                f'{n:g}X {a:.2g} -> {b:.2g} µm' for n, (a, b) in res['fig6']['orders'][r].items())
            for r in ('inner', 'outer')) + ' (median below 3000 -> above 9000 r/min)',
        'b': claim_b(rows[1]), 'c': claim_c(rows[2]), 'd3': claim_d(rows[3]),
        'd4': claim_d(rows[4]),
        'e': f'inner: {hyst("inner")}. outer: {hyst("outer")}',
    }


def reproduce(out, quick=False, jobs=None, progress=True):
    settings = QUICK if quick else FULL
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / 'data'
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    timings = {}
    specs = [s for m in MODELS for s in s2_specs(m, settings) + s3_specs(m, settings)]
    paths = run_sweeps(specs, data, jobs, progress=progress)
    timings['sweeps'] = time.perf_counter() - t0
    ref = reference_rows()
    results = {}
    for model in MODELS:
        t1 = time.perf_counter()
        res = {'s1': figs_4_5(model, out), 'fig6': fig_6(model, out, settings),
               'campbell': campbell(model, out)}
        rows = {b: read_rows(paths[f'{model}_S2-b{b}'][0]) for b in (1, 2, 3, 4)}
        pts = {b: read_rows(paths[f'{model}_S2-b{b}'][1]) for b in (1, 2, 3, 4)}
        res['s2_rows'] = rows
        res['classes'] = {b: class_runs(rows[b]) for b in rows}
        res['agreement'] = {b: agreement(model, b, rows[b], ref) for b in rows}
        res['bif_files'] = bifurcation_figures(model, out, rows, pts, settings, jobs)
        res['jumps'], res['s3_files'] = {}, []
        for e, name, no in (('inner', 'S3-I', 17), ('outer', 'S3-O', 18)):
            s3 = read_rows(paths[f'{model}_{name}'][0])
            res['jumps'][e] = jump_table(s3, e)
            path = out / f'fig{no}_{model}_resonance_{e}.png'
            plot_resonance(s3, path, title=f'Fig {no} ({model}): resonance curves, '
                                           f'{e}-excited (solid up, dashed down)')
            res['s3_files'].append(path.name)
        results[model] = res
        timings[model + ' figures'] = time.perf_counter() - t1
    results['claims'] = {m: claims(m, results[m]) for m in MODELS}
    total = time.perf_counter() - t0
    write_report(out, quick, settings, results, timings, total)
    return out / 'REPORT.md', total


def main(argv=None):
    p = argparse.ArgumentParser(
        prog='dualrotor reproduce',
        description="Regenerate the paper's figures (default model and paper_fit) and "
                    'REPORT.md. Sweep data go to <out>/data (resumable).')
    p.add_argument('--quick', action='store_true',
                   help='reduced grids and transients (under 10 min on 2 cores)')
    p.add_argument('--out', default=str(REPO / 'docs' / 'results'),
                   help='output directory (default docs/results)')
    p.add_argument('--jobs', type=int, help='worker processes (default: all cores)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    args = p.parse_args(argv)
    report, total = reproduce(args.out, args.quick, args.jobs, not args.quiet)
    print(f'wrote {report} in {total / 60:.1f} min')
    return 0
