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
from dualrotor_ros.analysis.poincare import equivalent_period
from dualrotor_ros.contract.units import M_PER_UM, NM_PER_M, RAD_PER_TURN, RPM_PER_RAD_S, rpm_to_hz
from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.linear import bearing_kinematics, linearise

from ..sweep import plot_bifurcation, row_key
from ..sweep.runners import forcing_commensurate
from .claims import by_direction
from .data import s1_expected
from .regime import (HIGH_RPM, LOW_RPM, TRACK_SAMPLES_PER_REV, combination_orders, low_high,
                     order_tracks, runup_overrides, s1_overrides, track_revolutions, vc_hz)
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
    params = load_parameters('S1', s1_overrides(model))
    sel = t_long < 15.0 + 1e-9          # the paper-like 6 s window, t = 9-15 s
    t, q = t_long[sel], q_long[sel]
    fs = 1000.0
    f_i, f_ii = (params[f'drive.{r}_speed'] / RAD_PER_TURN for r in ('inner', 'outer'))
    vcb = vc_hz(params)
    vc = {'VC 1/2': vcb[1], 'VC 3': vcb[3], 'VC 4': vcb[4], '1X I': f_i, '1X II': f_ii}
    delta = [T @ q_long.T for T in bearing_kinematics(params)]
    commensurate = forcing_commensurate(params)
    # Default geometry: the 6 s window is 2 T_eq and every line is on a bin (boxcar exact).
    # Real geometry: lines off the bins; a Hann window over the long record.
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
    vc_lines = {b: (vcb[b], spectra[f'Delta_{b}y'].line(vcb[b], search_hz=search)[1])
                for b in (1, 2, 3, 4)}
    # Closure over the period of each VC line that drives the rotor (I: bearings 1/2; II:
    # bearings 3 and 4), and over T_eq, which every line shares on commensurate geometry.
    t_eq = equivalent_period(f_i, f_ii)[0]
    closure, teq, pts = {}, {}, {}
    for rotor, (ix, iy), drivers in (('inner', (0, 1), (1, 2)), ('outer', (4, 5), (3, 4))):
        closure[rotor], pts[rotor] = {}, {}
        for b in drivers:
            if any(abs(vcb[b] - vcb[c]) < 1e-9 * vcb[b] for c in drivers if c < b):
                continue                # bearings 1 and 2 share their VC line
            name = 'VC 1/2' if rotor == 'inner' and abs(vcb[1] - vcb[2]) < 1e-9 * vcb[1] \
                else f'VC {b}'
            ratio, p = nonrepeat_ratio(t_long, q_long[:, ix], q_long[:, iy], 1.0 / vcb[b])
            closure[rotor][name], pts[rotor][name] = (ratio, 1.0 / vcb[b]), p
        teq[rotor] = nonrepeat_ratio(t_long, q_long[:, ix], q_long[:, iy], t_eq)[0]
    e_um = params['rotor_inner.eccentricity'] * UM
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
        orb = orbit(t, q[:, ix], q[:, iy])
        ax_o.plot(orb.x_um, orb.y_um, lw=0.6)
        ax_o.set_title('orbit, t = 9-15 s', fontsize=8)
        spec = spectra['y_I' if rotor == 'inner' else 'y_II']
        ax_s.semilogy(spec.freq_hz, np.maximum(spec.amplitude_um, 1e-7), lw=0.8)
        for k, (name, f) in enumerate(sorted(vc.items(), key=lambda v: v[1])):
            ax_s.axvline(f, color='tab:red', lw=0.6, ls='--')
            ax_s.annotate(name, (f, 1.0 - 0.2 * (k % 2)), xycoords=('data', 'axes fraction'),
                          rotation=90, va='top', ha='right', fontsize=7, color='tab:red')
        ax_s.set_xlim(0, 40)
        ax_s.set_xlabel('frequency (Hz)')
        ax_s.set_ylabel(f'y of rotor {roman}, amplitude (µm, zero-to-peak)', fontsize=8)
        ax_s.set_title(spec.label(), fontsize=8)
        ax_s.grid(True, lw=0.3, which='both')
        # On the orbit's scale: a closed orbit piles its samples onto one point.
        ax_p.plot(orb.x_um, orb.y_um, lw=0.4, color='0.75')
        for name, p in pts[rotor].items():
            p = p * UM - (orb.mean_x_um, orb.mean_y_um)
            ratio, period = closure[rotor][name]
            ax_p.plot(p[:, 0], p[:, 1], '.', ms=2, alpha=0.6,
                      label=f'every {name} period ({period:.3g} s): {ratio:.3f}')
        for ax in (ax_o, ax_p):
            ax.set_aspect('equal', adjustable='datalim')
            ax.set_xlabel('x, mean removed (µm)')
            ax.set_ylabel('y, mean removed (µm)')
            ax.grid(True, lw=0.3)
        ax_p.set_title(f'sampled once per VC period, t = 9-{t_long[-1]:.0f} s\n'
                       f'non-closure (over T_eq = {t_eq:g} s: {teq[rotor]:.3f})', fontsize=8)
        ax_p.legend(fontsize=6, loc='lower center')
        fig.suptitle(f'Fig {fig_no} ({model}): 100/120 r/min, e = {e_um:g} µm, rotor {roman}',
                     fontsize=10)
        files.append(_save(fig, out / f'fig{fig_no:02d}_{model}_s1_{rotor}.png'))
    fig = _figure((7.5, 7.0))
    axes = fig.subplots(4, 1, sharex=True)
    for ax, b in zip(axes, (1, 2, 3, 4)):
        spec = spectra[f'Delta_{b}y']
        ax.semilogy(spec.freq_hz, np.maximum(spec.amplitude_um * NM_PER_M * M_PER_UM, 1e-4), lw=0.8)
        ax.axvline(vcb[b], color='tab:red', lw=0.6, ls='--')
        ax.set_ylabel(f'bearing {b}\ny deflection (nm)', fontsize=8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlim(0, 60)
    axes[-1].set_xlabel('frequency (Hz)')
    axes[0].set_title(f'100/120 r/min ({model}, e = {e_um:g} µm): bearing deflection spectra '
                      '(zero-to-peak), VC lines dashed', fontsize=10)
    files.append(_save(fig, out / f'fig04_{model}_s1_bearing_spectra.png'))
    return {'measured': measured, 'files': files, 'closure': closure, 'nonrepeat_teq': teq,
            't_eq_s': t_eq, 'eccentricity_um': e_um, 'vc_hz': vc, 'vc_lines': vc_lines,
            'duration_s': float(t_long[-1] - t_long[0])}


def _orders_axis(ax, ratio, axis='x'):
    """A second speed (or order) axis in N2 = ratio * N1 (orders of N2 = orders of N1 / ratio)."""
    fwd = (lambda v: v * ratio, lambda v: v / ratio)
    return (ax.secondary_xaxis('top', functions=fwd) if axis == 'x'
            else ax.secondary_yaxis('right', functions=fwd))


def fig_6(model: str, out: Path, settings: Mapping, run: dict) -> dict:
    x, w, fs = run['x'], run['speed'], run['fs']
    t = np.arange(len(x)) / fs
    ratio = 1.2
    params = load_parameters('S2', runup_overrides(model, run['accel'])[0])
    top_hz = rpm_to_hz(float(np.max(w[:, 0])) * RPM_PER_RAD_S)
    # Lines the record and the order resampling can hold (below 0.9 of either Nyquist).
    o_max = 0.9 * min(fs / 2 / top_hz, TRACK_SAMPLES_PER_REV / 2)
    lines = {n: v for n, v in combination_orders(vc_orders(params, ratio), ratio).items()
             if v[1] < o_max}
    orders = {n: o for n, (_, o) in lines.items()}
    shaft = {'1X': 1.0, f'{ratio:g}X': ratio}
    revs = track_revolutions(list(orders.values()), ratio)
    f_max = 1000.0                      # the VC 1/2 and VC 4 families; all in the orders figure
    files, tracks = [], {}
    title = (f'run-up 500-10000 r/min at {run["accel"]:g} rad/s², e = '
             f'{run["eccentricity"] * UM:g} µm')
    for col, rotor in ((0, 'inner'), (1, 'outer')):
        roman = 'I' if rotor == 'inner' else 'II'
        wf = waterfall(x[:, col], fs, lambda tc: np.interp(tc, t, w[:, 0]) * RPM_PER_RAD_S,
                       resolution_hz=settings['waterfall_hz'], probe=f'x of rotor {roman}')
        for log in (False, True):
            fig, _ = plots.plot_waterfall(
                wf, None, title=f'Fig 6 ({model}): {title}, x of rotor {roman}',
                f_max_hz=f_max, orders=(1.0, ratio, 2.0), log=log, zero_to_peak=True,
                floor_db=-80.0)
            ax = fig.axes[0]
            rpm = np.array([wf.speed_rpm.min(), wf.speed_rpm.max()])
            mains = [n for n, (vc, _) in lines.items() if n == vc]
            for n, (vc, o) in lines.items():
                main = n == vc
                ax.plot(o * rpm_to_hz(rpm), rpm, ls='--' if main else ':', zorder=10 ** 6,
                        lw=0.8 if main else 0.5, color='tab:red' if main else 'tab:orange')
                f_end = o * rpm_to_hz(rpm[1])
                if main and f_end < f_max:
                    ax.annotate(n, (f_end, rpm[1]), fontsize=6, color='tab:red',
                                zorder=10 ** 6, ha='left' if mains.index(n) % 2 else 'right',
                                va='bottom')
            ax.set_ylabel('N1, inner rotor speed (r/min)')
            _orders_axis(ax, ratio, 'y').set_ylabel('N2, outer rotor speed (r/min)')
            ax.text(0.99, 0.01, 'VC lines red dashed, VC ± k f_I, VC ± k f_II (k = 1, 2) '
                    'orange dotted', transform=ax.transAxes, ha='right', fontsize=6,
                    zorder=10 ** 6, bbox={'fc': 'white', 'ec': 'none', 'alpha': 0.8})
            files.append(_save(fig, out / f'fig06_{model}_waterfall_{rotor}'
                                          f'{"_log" if log else ""}.png'))
        tracks[rotor] = order_tracks(x[:, col], fs, run['kp'][0], w[:, 0], orders | shaft, revs,
                                     samples_per_rev=TRACK_SAMPLES_PER_REV)
    summary = _fig_6_orders(model, out, title, lines, shaft, tracks, revs, ratio)
    files.append(f'fig06_{model}_orders.png')
    return {'files': files, 'duration_s': run['duration_s'], 'accel': run['accel'],
            'eccentricity_um': run['eccentricity'] * UM, 'revs': revs, 'summary': summary,
            'lines': lines, 'cpu_s': run.get('cpu_s'),
            'commensurate': forcing_commensurate(params)}


def _fig_6_orders(model, out, title, lines, shaft, tracks, revs, ratio):
    """Order tracks against N1 and N2 (left) and order spectra at low and high speed (right);
    returns {rotor: {'vc', 'comb', 'total': (low, high) median sums, µm}}."""
    fig = _figure((11.0, 7.5))
    axes = fig.subplots(2, 2, gridspec_kw={'width_ratios': (1.1, 1.0)})
    vcs = list(dict.fromkeys(v for v, _ in lines.values()))
    colours = dict(zip(vcs, ('tab:red', 'tab:green', 'tab:purple', 'tab:brown')))
    summary = {}
    for (ax, ax_sp), rotor in zip(axes, ('inner', 'outer')):
        roman = 'I' if rotor == 'inner' else 'II'
        tr = tracks[rotor]
        rpm, amp = tr['rpm'], {n: a * UM for n, a in tr['amp'].items()}
        for n in shaft:
            ax.semilogy(rpm, amp[n], lw=0.8, color='0.6', ls='-' if n == '1X' else '--',
                        label=f'{n} (shaft)')
        total = sum(amp[n] for n in lines)
        for vc in vcs:
            combo = sum(amp[n] for n, (v, _) in lines.items() if v == vc and n != vc)
            ax.semilogy(rpm, amp[vc], lw=1.0, color=colours[vc],
                        label=f'{vc} ({lines[vc][1]:.4g} N1 = {lines[vc][1] / ratio:.4g} N2)')
            ax.semilogy(rpm, np.maximum(combo, 1e-7), lw=0.7, ls=':', color=colours[vc],
                        label=f'{vc} ± k f_I, ± k f_II: sum')
        ax.semilogy(rpm, total, lw=1.4, color='k', label='VC + combinations: sum')
        for edge in (LOW_RPM, HIGH_RPM):
            ax.axvline(edge, color='0.4', lw=0.5, ls='-.')
        ax.set_ylabel(f'x of rotor {roman}, line amplitude\n(µm, zero-to-peak)', fontsize=8)
        ax.set_xlabel('N1, inner rotor speed (r/min)', fontsize=8)
        _orders_axis(ax, ratio).set_xlabel('N2, outer rotor speed (r/min)', fontsize=8)
        ax.grid(True, lw=0.3, which='both')
        if rotor == 'inner':
            fig.legend(handles=ax.get_legend_handles_labels()[0], fontsize=7, ncol=5,
                       loc='outside lower center')
        vc_sum = sum(amp[vc] for vc in vcs)
        summary[rotor] = {k: low_high(rpm, a) for k, a in
                          (('vc', vc_sum), ('comb', total - vc_sum), ('total', total))}
        lo = [s for s in tr['spectra'] if s[0] < LOW_RPM] or tr['spectra'][:1]
        for (r, sp), c in ((lo[len(lo) // 2], 'tab:blue'), (tr['spectra'][-1], 'k')):
            ax_sp.semilogy(sp.order, np.maximum(sp.amplitude * UM, 1e-7), lw=0.5, color=c,
                           label=f'{r:.0f} r/min')
        for n, (vc, o) in lines.items():
            ax_sp.axvline(o, color=colours[vc], lw=0.6 if n == vc else 0.4,
                          ls='--' if n == vc else ':')
        ax_sp.set_xlim(0, max(o for _, o in lines.values()) + 0.5)
        ax_sp.set_ylim(bottom=1e-6)
        ax_sp.set_xlabel('order of N1 (inner turns)', fontsize=8)
        _orders_axis(ax_sp, 1.0 / ratio).set_xlabel('order of N2', fontsize=8)
        ax_sp.set_ylabel('µm, zero-to-peak', fontsize=8)
        ax_sp.grid(True, lw=0.3, which='both')
        ax_sp.legend(fontsize=6, title=f'x of rotor {roman}, {revs} turns, Hann\ntracked: VC '
                     'dashed, combinations dotted', title_fontsize=6)
    fig.suptitle(f'Fig 6 ({model}): {title}; VC and combination lines tracked as orders of N1 '
                 f'and N2 (windows of {revs} inner turns, half overlapping)', fontsize=9)
    _save(fig, out / f'fig06_{model}_orders.png')
    return summary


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
