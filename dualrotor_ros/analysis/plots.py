"""Rig-software style figures (matplotlib, no pyplot state, so any backend and threads work).

Every function takes a result object, draws it, optionally saves PNG (+ SVG when svg=True)
and returns ``(figure, numbers)`` where numbers is the dict written to the JSON report.
Axes are in µm (pk-pk where the label says pp), Hz and r/min.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dualrotor_ros.contract.units import rpm_to_hz
from matplotlib.figure import Figure
from scipy.signal import find_peaks

if TYPE_CHECKING:
    from .chaos import ZeroOneResult
    from .orbit import Orbit
    from .poincare import Classification, PoincareMap
    from .spectra import FullSpectrum, Spectrum
    from .waterfall import Waterfall

# At most this many spectrum lines are drawn in a cascade.
_MAX_CASCADE_ROWS = 60

KP_STYLE = dict(marker='o', s=36, facecolors='white', edgecolors='black', zorder=5,
                linewidths=1.2, label='Keyphasor')


def _figure(size=(6.4, 4.8)):
    return Figure(figsize=size, layout='constrained')


def save(fig: Figure, path: str | os.PathLike | None, svg: bool = False,
         dpi: int = 120) -> list[Path]:
    """Write fig to path (.png forced) and beside it an .svg when asked; returns the paths."""
    if path is None:
        return []
    path = Path(path).with_suffix('.png')
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    out = [path]
    if svg:
        fig.savefig(path.with_suffix('.svg'))
        out.append(path.with_suffix('.svg'))
    return out


def _title(ax, text, sub=''):
    ax.set_title(text + (f'\n{sub}' if sub else ''), fontsize=10)


def plot_orbit(orb: Orbit, path: str | os.PathLike | None = None, svg: bool = False,
               title: str = '') -> tuple[Figure, dict]:
    fig = _figure((5.6, 5.6))
    ax = fig.add_subplot()
    ax.plot(orb.x_um, orb.y_um, lw=0.8, color='tab:blue')
    if len(orb.kp_x_um):
        ax.scatter(orb.kp_x_um, orb.kp_y_um, **KP_STYLE)
    lim = np.nanmax(np.abs(np.r_[orb.x_um, orb.y_um, 1e-12]))
    ax.set_xlim(-1.1 * lim, 1.1 * lim)
    ax.set_ylim(-1.1 * lim, 1.1 * lim)
    ax.set_aspect('equal')
    ax.axhline(0, color='0.7', lw=0.5)
    ax.axvline(0, color='0.7', lw=0.5)
    ax.set_xlabel(f'{orb.probes[0]} (µm)')
    ax.set_ylabel(f'{orb.probes[1]} (µm)')
    xpp, ypp, smax = orb.peak_to_peak_um()
    _title(ax, title or f'Orbit {orb.filter}, KP {orb.rotor}',
           f'{xpp:.3g} / {ypp:.3g} µm pp (X/Y), {orb.direction()} precession')
    ax.grid(True, lw=0.3)
    save(fig, path, svg)
    return fig, orb.to_dict()


def plot_timebase(t_s: np.ndarray, signals_um: Sequence[np.ndarray], names: Sequence[str],
                  kp_t_s: Sequence[float] = (), path: str | os.PathLike | None = None,
                  svg: bool = False, title: str = '') -> tuple[Figure, dict]:
    """Stacked traces in µm against time with a vertical mark at each keyphasor."""
    fig = _figure((7.5, 1.6 + 1.3 * len(names)))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, sig, name in zip(axes, signals_um, names):
        ax.plot(t_s, sig, lw=0.7)
        for k in kp_t_s:
            ax.axvline(k, color='k', lw=0.4, alpha=0.5)
        ax.set_ylabel(f'{name}\n(µm)', fontsize=8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel('time (s)')
    _title(axes[0], title or 'Timebase (keyphasor marks)')
    save(fig, path, svg)
    return fig, {'names': list(names)}


def plot_spectrum(spec: Spectrum, path: str | os.PathLike | None = None, svg: bool = False,
                  title: str = '', f_max_hz: float | None = None,
                  marks: Mapping[str, float] | None = None) -> tuple[Figure, dict]:
    """marks: {label: freq_hz} drawn as labelled vertical lines (e.g. VC lines)."""
    fig = _figure((7.5, 4.2))
    ax = fig.add_subplot()
    ax.plot(spec.freq_hz, spec.amplitude_um_pp, lw=0.8)
    ax.set_xlim(0, f_max_hz or spec.freq_hz[-1])
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('amplitude (µm pp)')
    for name, f in (marks or {}).items():
        ax.axvline(f, color='tab:red', lw=0.6, ls='--')
        ax.annotate(name, (f, 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                    va='top', ha='right', fontsize=7, color='tab:red')
    _title(ax, title or f'Spectrum {spec.probe}', spec.label())
    ax.grid(True, lw=0.3)
    save(fig, path, svg)
    numbers = {'probe': spec.probe, 'window': spec.window, 'resolution_hz': spec.resolution_hz,
               'enbw_hz': spec.enbw_hz, 'averages': spec.averages,
               'peaks': [{'freq_hz': f, 'amplitude_um_pp': 2 * a} for f, a in spec.peaks(8)]}
    return fig, numbers


def plot_full_spectrum(fsp: FullSpectrum, path: str | os.PathLike | None = None,
                       svg: bool = False, title: str = '',
                       f_max_hz: float | None = None) -> tuple[Figure, dict]:
    fig = _figure((7.5, 4.2))
    ax = fig.add_subplot()
    fwd = fsp.freq_hz >= 0
    ax.plot(fsp.freq_hz[fwd], fsp.amplitude_um_pp[fwd], lw=0.8, color='tab:blue',
            label='forward')
    ax.plot(fsp.freq_hz[~fwd], fsp.amplitude_um_pp[~fwd], lw=0.8, color='tab:orange',
            label='reverse')
    fm = f_max_hz or fsp.freq_hz.max()
    ax.set_xlim(-fm, fm)
    ax.axvline(0, color='0.5', lw=0.5)
    ax.set_xlabel('frequency (Hz)   ← reverse | forward →')
    ax.set_ylabel('amplitude (µm pp)')
    ax.legend(fontsize=8)
    _title(ax, title or f'Full spectrum {"/".join(fsp.probes)}', fsp.label())
    ax.grid(True, lw=0.3)
    save(fig, path, svg)
    idx, _ = find_peaks(np.r_[0.0, fsp.amplitude_um, 0.0])
    idx = idx - 1
    idx = idx[np.argsort(fsp.amplitude_um[idx])[::-1][:8]]
    numbers = {'probes': list(fsp.probes), 'window': fsp.window,
               'resolution_hz': fsp.resolution_hz,
               'lines': [{'freq_hz': float(fsp.freq_hz[i]),
                          'direction': 'forward' if fsp.freq_hz[i] >= 0 else 'reverse',
                          'amplitude_um_pp': float(fsp.amplitude_um_pp[i])} for i in idx]}
    return fig, numbers


def plot_waterfall(wf: Waterfall, path: str | os.PathLike | None = None, svg: bool = False,
                   title: str = '', f_max_hz: float | None = None,
                   orders: Sequence[float] = (1, 2),
                   log: bool = False, floor_db: float = -60.0,
                   zero_to_peak: bool = False) -> tuple[Figure, dict]:
    """Cascade: one spectrum line per segment, offset by its speed; order lines dashed.

    zero_to_peak: amplitudes 0-pk (the reproduction's convention) instead of pk-pk.
    log: heights in dB re the tallest line, clipped at floor_db, so lines 1000x below the
    largest still show."""
    fig = _figure((7.5, 6.0))
    ax = fig.add_subplot()
    # Default span: up to 5X of the top speed, where rotor lines live.
    fm = f_max_hz or min(wf.freq_hz[-1], 5 * rpm_to_hz(max(wf.speed_rpm.max(), 1.0)))
    sel = wf.freq_hz <= fm
    amp = (wf.amplitude_um if zero_to_peak else wf.amplitude_um_pp)[:, sel]
    unit = 'µm 0-pk' if zero_to_peak else 'µm pp'
    top = max(amp.max(), 1e-12)
    if log:
        height = np.clip(20 * np.log10(np.maximum(amp, 1e-300) / top), floor_db, 0) - floor_db
        h_top = -floor_db
    else:
        height, h_top = amp, top
    step = max(1, len(wf.speed_rpm) // _MAX_CASCADE_ROWS)
    rows = range(0, len(wf.speed_rpm), step)
    spacing = max(np.ptp(wf.speed_rpm), 1.0) / max(len(rows) - 1, 1)
    scale = 3.0 * spacing / h_top     # tallest peak spans three rows
    for i in rows:
        base = wf.speed_rpm[i]
        # Rows nearer the viewer (lower speed) are drawn last, hiding what lies behind them.
        z = len(wf.speed_rpm) - i
        ax.fill_between(wf.freq_hz[sel], base, base + scale * height[i], color='white',
                        zorder=z)
        ax.plot(wf.freq_hz[sel], base + scale * height[i], lw=0.6, color='tab:blue', zorder=z)
    rpm = np.linspace(wf.speed_rpm.min(), wf.speed_rpm.max(), 2)
    for n in orders:
        ax.plot(n * rpm_to_hz(rpm), rpm, ls='--', lw=0.7, color='tab:red', zorder=10 ** 6)
        ax.annotate(f'{n:g}X', (min(n * rpm_to_hz(rpm[-1]), fm), rpm[-1]), color='tab:red',
                    fontsize=7, zorder=10 ** 6, rotation=60)
    ax.set_xlim(0, fm)
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel(f'{wf.rotor} rotor speed (r/min)')
    scale_text = (f'heights in dB re the tallest line, floor {floor_db:g} dB' if log
                  else 'linear heights')
    _title(ax, title or f'Cascade {wf.probe}',
           f'{wf.label()}; tallest line {top:.3g} {unit}; {scale_text}')
    save(fig, path, svg)
    numbers = {'probe': wf.probe, 'rotor': wf.rotor, 'resolution_hz': wf.resolution_hz,
               'speed_rpm': wf.speed_rpm.tolist(), 'ridge_hz': wf.ridge(0.5).tolist(),
               'order1_um_pp': (2 * wf.order_track(1)).tolist()}
    return fig, numbers


def plot_bode(bode: dict, path: str | os.PathLike | None = None, svg: bool = False,
              title: str = '') -> tuple[Figure, dict]:
    """bode: dict from vectors.bode_data. Phase lag grows downward, as on rig software."""
    fig = _figure((7.5, 5.6))
    ax_p, ax_a = fig.subplots(2, 1, sharex=True)
    ax_p.plot(bode['speed_rpm'], bode['phase_lag_unwrapped_deg'], '.-', ms=2, lw=0.6)
    ax_p.invert_yaxis()
    ax_p.set_ylabel('phase lag (°)')
    ax_a.plot(bode['speed_rpm'], bode['amplitude_um_pp'], '.-', ms=2, lw=0.6)
    ax_a.set_ylabel(f'{bode["order"]}X amplitude (µm pp)')
    ax_a.set_xlabel('speed (r/min)')
    for ax in (ax_p, ax_a):
        ax.grid(True, lw=0.3)
    _title(ax_p, title or f'Bode {bode["probe"]} {bode["order"]}X')
    save(fig, path, svg)
    return fig, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in bode.items()}


def plot_polar(bode: dict, path: str | os.PathLike | None = None, svg: bool = False,
               title: str = '') -> tuple[Figure, dict]:
    """0° at the transducer (top); lag grows opposite to rotation (rotation x -> y is CCW)."""
    fig = _figure((5.6, 5.6))
    ax = fig.add_subplot(projection='polar')
    ax.set_theta_zero_location('N')
    ax.set_theta_direction(-1)
    amp = np.asarray(bode['polar_amp_um_pp'])
    ax.plot(np.radians(bode['polar_lag_deg']), amp, '.-', ms=4, lw=0.6)
    ax.set_rlim(0, 1.15 * max(np.nanmax(amp) if len(amp) else 0.0, 1e-9))
    _title(ax, title or f'Polar {bode["probe"]} {bode["order"]}X (µm pp, lag °)')
    save(fig, path, svg)
    return fig, {'speed_rpm': np.asarray(bode['speed_rpm']).tolist(),
                 'amplitude_um_pp': np.asarray(bode['polar_amp_um_pp']).tolist(),
                 'phase_lag_deg': np.asarray(bode['polar_lag_deg']).tolist()}


def plot_poincare(pm: PoincareMap, classification: Classification | None = None,
                  path: str | os.PathLike | None = None, svg: bool = False, title: str = '',
                  dofs: tuple[int, int] = (0, 1)) -> tuple[Figure, dict]:
    fig = _figure((5.6, 5.6))
    ax = fig.add_subplot()
    pts = pm.points_um
    i, j = dofs if pts.shape[1] > 1 else (0, 0)
    ax.plot(pts[:, i], pts[:, j], 'o', ms=3, color='tab:blue')
    ax.set_xlabel(f'{pm.probes[i]} (µm)')
    ax.set_ylabel(f'{pm.probes[j]} (µm)')
    ax.grid(True, lw=0.3)
    where = {'teq': f'every T_eq ({pm.revs_per_point} inner turns)'}.get(
        pm.at, f'{pm.at} keyphasor')
    sub = f'{len(pts)} points at {where}'
    if classification is not None:
        sub += f'; {classification}'
    _title(ax, title or 'Poincaré map', sub)
    save(fig, path, svg)
    numbers = pm.to_dict()
    if classification is not None:
        numbers['classification'] = classification.to_dict()
    return fig, numbers


def plot_zero_one(res: ZeroOneResult, path: str | os.PathLike | None = None, svg: bool = False,
                  title: str = '') -> tuple[Figure, dict]:
    fig = _figure((6.4, 4.0))
    ax = fig.add_subplot()
    ax.plot(res.c, res.K_c, '.', ms=4)
    ax.axhline(res.K, color='tab:red', lw=0.8, label=f'median K = {res.K:.3f}')
    ax.set_ylim(-0.2, 1.1)
    ax.set_xlabel('c (rad)')
    ax.set_ylabel('K_c')
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    _title(ax, title or f'0-1 test for chaos: {res.verdict}',
           f'{res.n_samples} samples, n_cut = {res.n_cut}')
    save(fig, path, svg)
    return fig, res.to_dict()
