"""Figures of a sweep: bifurcation diagram, resonance curves, 2-D class map."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .spec import SPEED_PARAMETERS, START_NAMES, row_key
from .store import jumps, split_curves

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Rows = Sequence[dict[str, Any]]

KIND_STYLE = {   # colour, marker, filled; 'not converged' and 'unsettled' never look periodic
    'periodic': ('tab:blue', 'o', True), 'quasi-periodic': ('tab:green', 's', True),
    'chaotic': ('tab:red', 'D', True), 'not converged': ('0.45', 'o', False),
    'unsettled': ('tab:purple', 'x', True), 'forced quasi-periodic': ('tab:olive', 'o', True),
    'failed': ('k', 'x', True)}
BRANCH_STYLE = {'static': ('static-equilibrium start', 'k'), 'up': ('continuation up', 'C1'),
                'down': ('continuation down', 'C0')}
PARAMETER_WORDS = {'clearance': 'radial clearance γ0', 'eccentricity': 'eccentricity'}


def parameter_label(parameter: str, unit: str) -> str:
    """'bearing 3 radial clearance γ0 (µm)' from 'bearing_3.clearance', 'um'."""
    owner, _, leaf = parameter.partition('.')
    words = f"{owner.replace('_', ' ')} {PARAMETER_WORDS.get(leaf, leaf.replace('_', ' '))}"
    shown = {'um': 'µm', '': 'SI'}.get(unit, unit)
    return f'{words} ({shown})'


def _scatter_kinds(ax, xs, ys, kinds, size=3):
    for k, (colour, marker, filled) in KIND_STYLE.items():
        sel = [i for i, kk in enumerate(kinds) if kk == k]
        if not sel:
            continue
        style = ({'c': colour, 'linewidths': 0.6} if marker == 'x'     # a line marker
                 else {'c': colour if filled else 'none', 'edgecolors': colour,
                       'linewidths': 0 if filled else 0.5})
        ax.scatter([xs[i] for i in sel], [ys[i] for i in sel], s=size, marker=marker,
                   label=k, **style)


def _thin_ticks(ax):
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(nbins=10, steps=[1, 2, 2.5, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=6))


def plot_bifurcation(rows: Rows, point_rows: Rows, path: Path | None = None, title: str = '',
                     coordinate: str = 'x_I_um', coexist: Sequence[float] | None = None
                     ) -> tuple[Figure, dict[str, Any]]:
    """Poincaré returns against the parameter: the static-equilibrium starts coloured by class
    kind (top), the continuation branches up and down (middle; coexisting attractors marked),
    lambda with two standard errors (bottom)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import SymmetricalLogLocator
    branches = sorted({r['direction'] for r in rows}, key=lambda d: START_NAMES.index(d)
                      if d in START_NAMES else 9)
    has_cont = any(b in ('up', 'down') for b in branches)
    n_ax = 3 if has_cont else 2
    fig = Figure(figsize=(8.0, 3.0 + 2.2 * n_ax), layout='constrained')
    axes = fig.subplots(n_ax, 1, sharex=True, height_ratios=(3, 3, 1.6)[-n_ax:] if has_cont
                        else (3, 1.4))
    kind_of = {row_key(r): r['kind'] for r in rows}
    shown_of = {row_key(r): r['value_display'] for r in rows}
    by_dir = {}
    for p in point_rows:
        k = row_key(p)
        by_dir.setdefault(p['direction'], ([], [], []))
        xs, ys, ks = by_dir[p['direction']]
        xs.append(shown_of.get(k, p['value']))
        ys.append(p[coordinate])
        ks.append(kind_of.get(k, 'failed'))
    words = coordinate.replace('_um', '').replace('_', ' ').replace('I', 'I').split()
    ylabel = f'Poincaré return of {words[0]} of rotor {words[1]} (µm)' if len(words) == 2 \
        else f'{coordinate} (µm)'
    ax = axes[0]
    main_dir = 'static' if 'static' in by_dir else (branches[0] if branches else 'static')
    if main_dir in by_dir:
        _scatter_kinds(ax, *by_dir[main_dir])
    ax.legend(fontsize=7, loc='best', markerscale=2.5, title='class (static start)',
              title_fontsize=7)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.grid(True, lw=0.3)
    if has_cont:
        ax_c = axes[1]
        for d in ('up', 'down'):
            if d in by_dir:
                xs, ys, _ = by_dir[d]
                ax_c.scatter(xs, ys, s=3 if d == 'up' else 5, marker='^' if d == 'up' else 'v',
                             c='none' if d == 'down' else BRANCH_STYLE[d][1],
                             edgecolors=BRANCH_STYLE[d][1], linewidths=0.4,
                             label=BRANCH_STYLE[d][0])
        for v in (coexist or ()):
            ax_c.axvline(v, color='tab:purple', lw=0.5, alpha=0.35, zorder=0)
        if coexist:
            ax_c.plot([], [], color='tab:purple', lw=2, alpha=0.35,
                      label='coexisting attractors')
        ax_c.legend(fontsize=7, loc='best', markerscale=2.5)
        ax_c.set_ylabel(ylabel, fontsize=8)
        ax_c.grid(True, lw=0.3)
    ax_l = axes[-1]
    for d in branches:
        ok = [r for r in rows if r['direction'] == d and r['lambda_per_s'] is not None]
        if not ok:
            continue
        err = [2 * (r['lambda_err_per_s'] or 0.0) for r in ok]
        ax_l.errorbar([r['value_display'] for r in ok], [r['lambda_per_s'] for r in ok],
                      yerr=err, fmt='.', ms=2.5, lw=0.5, color=BRANCH_STYLE.get(d, ('', 'k'))[1],
                      label=BRANCH_STYLE.get(d, (d,))[0])
    ax_l.axhline(0, color='0.5', lw=0.5)
    ax_l.set_ylabel('largest Lyapunov\nexponent λ (1/s)', fontsize=8)
    ax_l.set_yscale('symlog', linthresh=2.0)
    unit = rows[0]['display_unit'] if rows else ''
    ax_l.set_xlabel(parameter_label(rows[0]['parameter'], unit) if rows else '')
    ax_l.grid(True, lw=0.3)
    for a in axes:
        _thin_ticks(a)
    ax_l.yaxis.set_major_locator(SymmetricalLogLocator(base=10, linthresh=2.0))
    axes[0].set_title(title or 'Bifurcation diagram', fontsize=10)
    if path:
        fig.savefig(path, dpi=100)
    return fig, {'values': [r['value_display'] for r in rows],
                 'classes': [r['class'] for r in rows]}


def plot_resonance(rows: Rows, path: Path | None = None, title: str = '',
                   amplitude: str | None = None, log: bool = False
                   ) -> tuple[Figure, dict[str, Any]]:
    """Zero-to-peak amplitude (half peak-to-peak) against speed, up (solid) and down (dashed)
    per beta."""
    from matplotlib.figure import Figure
    if amplitude is None:
        inner = rows and rows[0]['parameter'] == 'drive.inner_speed'
        amplitude = 'amplitude_xI_um' if inner else 'amplitude_xII_um'
    fig = Figure(figsize=(7.5, 4.8), layout='constrained')
    ax = fig.add_subplot()
    colours = {}
    numbers = {}
    for (beta, direction), rs in sorted(split_curves(rows).items(),
                                        key=lambda kv: (kv[0][0] or 0, kv[0][1])):
        colour = colours.setdefault(beta, f'C{len(colours)}')
        ax.plot([r['value_display'] for r in rs], [r[amplitude] for r in rs],
                '-' if direction == 'up' else '--', color=colour, lw=0.9,
                marker='^' if direction == 'up' else 'v', ms=2.5,
                label=f'β = {beta:g}, sweep {direction}' if beta is not None else direction)
        numbers[f'{beta}:{direction}'] = jumps(rs, amplitude)
    inner = 'inner' in (rows[0]['parameter'] if rows else '')
    ax.set_xlabel(f'{"inner" if inner else "outer"} rotor speed (r/min)')
    coord = amplitude.replace('amplitude_', '').replace('_um', '')
    ax.set_ylabel(f'amplitude of {coord[0]} of rotor {coord[1:]} (µm, zero-to-peak)')
    if log:
        ax.set_yscale('log')
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, lw=0.3)
    _thin_ticks(ax)
    ax.set_title(title or 'Resonance curves', fontsize=10)
    if path:
        fig.savefig(path, dpi=100)
    return fig, numbers


MAP_KINDS = ('periodic', 'forced quasi-periodic', 'not converged', 'quasi-periodic', 'unsettled',
             'chaotic', 'failed')


def plot_map(rows: Rows, path: Path | None = None,
             title: str = '') -> tuple[Figure, dict[str, int]]:
    """Motion class over clearance x inner-rotor speed, one coloured cell per point."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    xs = sorted({r['value_display'] for r in rows})
    ys = sorted({r['speed_inner_rpm'] for r in rows})
    grid_kind = np.full((len(ys), len(xs)), np.nan)
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    for r in rows:
        grid_kind[iy[r['speed_inner_rpm']], ix[r['value_display']]] = \
            MAP_KINDS.index(r['kind'] if r['kind'] in MAP_KINDS else 'failed')
    colours = [KIND_STYLE[k][0] for k in MAP_KINDS]
    colours[MAP_KINDS.index('not converged')] = '0.75'
    fig = Figure(figsize=(7.5, 6.0), layout='constrained')
    ax = fig.add_subplot()

    def edges(v):
        v = np.asarray(v, float)
        if len(v) == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.r_[v[0] - (mid[0] - v[0]), mid, v[-1] + (v[-1] - mid[-1])]
    ax.pcolormesh(edges(xs), edges(ys), grid_kind, cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=len(MAP_KINDS) - 0.5)
    present = sorted({int(k) for k in grid_kind[np.isfinite(grid_kind)].ravel()})
    ax.legend(handles=[Patch(color=colours[k], label=MAP_KINDS[k]) for k in present],
              fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0), title='class')
    unit = rows[0]['display_unit'] if rows else ''
    ax.set_xlabel(parameter_label(rows[0]['parameter'], unit) if rows else '')
    ratio = rows[0]['speed_outer_rpm'] / rows[0]['speed_inner_rpm'] if rows else 1.2
    ax.set_ylabel(f'inner rotor speed (r/min); outer at {ratio:.2g}×')
    _thin_ticks(ax)
    ax.set_title(title or 'Motion class map', fontsize=10)
    if path:
        fig.savefig(path, dpi=100)
    counts = {k: int(np.sum(grid_kind == i)) for i, k in enumerate(MAP_KINDS)}
    return fig, counts


def plot_sweep(rows: Rows, point_rows: Rows, path: Path,
               title: str = '') -> tuple[Figure, dict[str, Any]] | None:
    if not rows:
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    if rows[0]['parameter'] in SPEED_PARAMETERS:
        return plot_resonance(rows, path, title)
    if any(r.get('speed') not in (None, '') for r in rows):
        return plot_map(rows, path, title)
    return plot_bifurcation(rows, point_rows, path, title)
