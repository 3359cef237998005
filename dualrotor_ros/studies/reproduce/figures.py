"""One function per figure (Figs 4-18, Campbell): each draws from its runs or sweep rows and
returns its file names with the values the claims need.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator, NullFormatter, ScalarFormatter

from dualrotor_ros.analysis import plots
from dualrotor_ros.analysis.chaos import laminar_phases, return_map
from dualrotor_ros.analysis.orbit import orbit
from dualrotor_ros.analysis.spectra import amplitude_spectrum
from dualrotor_ros.analysis.waterfall import waterfall
from dualrotor_ros.contract.units import M_PER_UM, NM_PER_M, rpm_to_hz
from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.linear import _bearing_kinematics, linearise

from ..sweep import plot_bifurcation, row_key
from .claims import by_direction
from .data import model_overrides, s1_expected
from .runs import nonrepeat_ratio, vc_orders
from .settings import DPI, FIG_NAMES, ORBIT_FIGS, RPM, S2_BEARINGS, SCENARIO, UM

if TYPE_CHECKING:
    from dualrotor_ros.analysis.chaos import Intermittency


def _figure(size=(7.5, 5.0)):
    return Figure(figsize=size, layout='constrained')


def _save(fig, path):
    fig.savefig(path, dpi=DPI)
    return path.name


def figs_4_5(model: str, out: Path,
             s1: tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]) -> dict:
    t_long, q_long, kp_long = s1
    params = load_parameters('S1', model_overrides(model))
    sel = t_long < 15.0 + 1e-9          # the paper-like 6 s window, t = 9-15 s
    t, q = t_long[sel], q_long[sel]
    fs = 1000.0
    f_i, f_ii = rpm_to_hz(100.0), rpm_to_hz(120.0)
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
        ax.semilogy(spec.freq_hz, np.maximum(spec.amplitude_um * NM_PER_M * M_PER_UM, 1e-4), lw=0.8)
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


def fig_6(model: str, out: Path, settings: Mapping,
          run: tuple[np.ndarray, np.ndarray, float]) -> dict:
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


def _nearest(values, target):
    return min(values, key=lambda v: abs(v - target))


def branch_attractors(rows: Sequence[dict], point_rows: Sequence[dict]
                      ) -> dict[str, dict[float, tuple[str, np.ndarray]]]:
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


def bifurcation_figures(model: str, out: Path, rows_by_b: Mapping[int, Sequence[dict]],
                        points_by_b: Mapping[int, Sequence[dict]],
                        coexist_by_b: Mapping[int, Mapping[float, list]],
                        sections: Mapping) -> list[str]:
    files = []
    for b in S2_BEARINGS[model]:
        bif, pmap = FIG_NAMES[b]
        path = out / f'{bif}_{model}_bifurcation_b{b}.png'
        plot_bifurcation(rows_by_b[b], points_by_b[b], path, coexist=sorted(coexist_by_b[b]),
                         title=f'{bif[3:]} ({model}): Poincaré returns every T_eq against the '
                               f'clearance of bearing {b}, 10000/12000 r/min')
        files.append(path.name)
        static = by_direction(rows_by_b[b], 'static')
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
        static = by_direction(rows_by_b[b], 'static')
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


def intermittency_figure(model: str, b: int, out: Path, series: Mapping[float, np.ndarray],
                         res: Intermittency | str) -> str:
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


# -- Campbell ---------------------------------------------------------------------------------
def campbell(model: str, out: Path) -> dict:
    params = load_parameters(SCENARIO[model])
    lin = linearise(params)
    crit = {e: lin.critical_speeds(e) / RPM for e in ('inner', 'outer')}
    rpm = np.linspace(0, 12000, 41)
    freqs = np.array([lin.natural_frequencies(w * RPM, 1.2 * w * RPM)[:8] for w in rpm])
    fig = _figure((7.5, 5.0))
    ax = fig.add_subplot()
    ax.plot(rpm, freqs, color='tab:blue', lw=0.8)
    ax.plot(rpm, rpm_to_hz(rpm), 'r--', lw=0.8, label='1X inner')
    ax.plot(rpm, rpm_to_hz(1.2 * rpm), 'm--', lw=0.8, label='1X outer (1.2 × inner)')
    for w in crit['inner']:
        ax.plot(w, rpm_to_hz(w), 'ko', ms=3)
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
