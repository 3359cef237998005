"""``dualrotor identify``: search for one overlay on the realistic bearing geometry that
reproduces the paper's clearance routes together, with the reproduction's own verdict rules as
the objective.

Each candidate is a set of overrides on the ``realistic`` scenario (the search space,
``SPACE``). It is scored by coarse static-start clearance sweeps of bearings 1-4 run exactly as
the reproduction runs its points (two windows, lambda, firm classes only) and judged by the
reproduction's claim functions: claims (b) bearing 1, (c) bearing 2 and (d) bearings 3 and 4.
The score is the number of parts that hold (a part decided only by weak points counts nothing;
a contradicted claim costs one). Candidates come from a Latin hypercube, then a local stage
around the best; the best few are re-scored with both drive speeds 3 % lower and 3 % higher,
and the winner is the best whose score survives both. Every candidate's parts are written to
``<out>/search.csv`` (resumable: the sweep tables under ``<out>/runs`` are kept).
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from dualrotor_ros.contract.units import M_PER_UM, RAD_PER_TURN, S_PER_MIN
from dualrotor_ros.model import ParameterError, load_parameters

from .reproduce.claims import (claim_b, claim_c, claim_d, fraction, longest_run, select,
                               static_rows, verdict)
from .reproduce.settings import FULL, RULES
from .sweep import SweepSpec, read_rows, refined_grid, run_sweeps, spec_from_named

BASE_SCENARIO = 'realistic'
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Dimension:
    """One searched quantity: the dotted keys it sets, its range and how it is sampled."""

    name: str
    keys: tuple[str, ...]
    low: float
    high: float
    log: bool = False
    scale_of_base: bool = False     # the value multiplies each key's base value
    wraps: bool = False             # an angle: steps past an end come in at the other

    def value(self, u: float) -> float:
        """The value at u in [0, 1] of the range."""
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + (self.high - self.low) * u)

    def unit(self, v: float) -> float:
        """The inverse of value: where v lies in [0, 1] of the range."""
        if self.log:
            return math.log(v / self.low) / math.log(self.high / self.low)
        return (v - self.low) / (self.high - self.low)


SPACE = (
    Dimension('pedestal_damping_Ns_per_m',
              ('pedestal_1.damping', 'pedestal_2.damping', 'pedestal_4.damping'),
              250.0, 2500.0, log=True),
    Dimension('support_beta', ('support_beta',), 0.0, 0.1),
    Dimension('outer_unbalance_angle_rad', ('rotor_outer.eccentric_angle',), 0.0, TWO_PI,
              wraps=True),
    Dimension('unbalance_scale', ('rotor_inner.eccentricity', 'rotor_outer.eccentricity'),
              0.5, 2.0, log=True, scale_of_base=True),
    Dimension('contact_stiffness_scale',
              tuple(f'bearing_{b}.contact_stiffness' for b in (1, 2, 3, 4)),
              0.5, 2.0, log=True, scale_of_base=True),
)

# Coarse grids (µm): the claims' windows at 0.5 µm (bearing 2 at 1 µm, 0.5 µm near 20 µm).
GRIDS_UM = {1: (0.0, 10.0, 0.5, None, ()), 2: (0.0, 30.0, 1.0, 0.5, ((18.0, 22.0),)),
            3: (0.0, 10.0, 0.5, None, ()), 4: (0.0, 10.0, 0.5, None, ())}
CLAIMS = (('b', 1, claim_b), ('c', 2, claim_c), ('d3', 3, claim_d), ('d4', 4, claim_d))
# Short names of the claims' parts, in the order the claim functions give them.
PART_NAMES = {'b': ('b1 P1 below 2 µm', 'b1 onset at 2 µm', 'b1 QP stage',
                    'b1 chaos at the top'),
              'c': ('b2 P1 below 5 µm', 'b2 QP band after 5 µm', 'b2 periodic near 20 µm',
                    'b2 QP in 20-28 µm', 'b2 chaos at 28-30 µm'),
              'd3': ('b3 P1 up to 2 µm', 'b3 chaos above 3.5 µm', 'b3 directly'),
              'd4': ('b4 P1 up to 2 µm', 'b4 chaos above 3.5 µm', 'b4 directly')}
SPEED_CHANGE = 0.03


def speed_factor_near(factor: float, dt: float) -> float:
    """The speed factor nearest ``factor`` whose inner-rotor turn is a whole number of ``dt``
    steps (the sweeps need T_eq and every turn on whole-nanosecond steps)."""
    turn = RAD_PER_TURN / base_speeds()[0]
    return turn / (round(turn / factor / dt) * dt)


def base_speeds() -> tuple[float, float]:
    """(inner, outer) drive speeds of the base scenario, rad/s."""
    p = load_parameters(BASE_SCENARIO)
    return p['drive.inner_speed'], p['drive.outer_speed']


def base_values() -> dict[str, float]:
    """The searched keys' values on the base scenario (for the scale dimensions)."""
    p = load_parameters(BASE_SCENARIO)
    return {k: float(p.as_dict()[k]) for d in SPACE if d.scale_of_base for k in d.keys}


def overrides_of(point: Mapping[str, float], base: Mapping[str, float]) -> dict[str, float]:
    """Dotted overrides (SI) of a candidate {dimension name: value}."""
    out = {}
    for d in SPACE:
        for k in d.keys:
            out[k] = point[d.name] * base[k] if d.scale_of_base else point[d.name]
    return out


def latin_hypercube(n: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc
    return qmc.LatinHypercube(d=len(SPACE), seed=seed).random(n)


def local_stage(best_u: Sequence[np.ndarray], n: int, seed: int,
                radius: float = 0.12) -> np.ndarray:
    """n points in the unit cube around the best (Gaussian steps of ``radius``, clipped; the
    angle dimension wraps)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        c = np.asarray(best_u[i % len(best_u)], float)
        u = c + rng.normal(0.0, radius, size=len(c))
        for j, d in enumerate(SPACE):
            u[j] = u[j] % 1.0 if d.wraps else min(max(u[j], 0.0), 1.0)
        out.append(u)
    return np.asarray(out)


def candidate_specs(name: str, overrides: Mapping[str, float],
                    speed_factor: float = 1.0) -> list[SweepSpec]:
    """The four coarse static-start sweeps of one candidate, as the reproduction runs them."""
    ov = dict(overrides)
    if speed_factor != 1.0:
        w_i, w_ii = base_speeds()
        ov['drive.inner_speed'] = w_i * speed_factor
        ov['drive.outer_speed'] = w_ii * speed_factor
    specs = []
    for b, (start, stop, step, fine, windows) in GRIDS_UM.items():
        values = refined_grid(start * M_PER_UM, stop * M_PER_UM, step * M_PER_UM,
                              (fine or step) * M_PER_UM,
                              [(lo * M_PER_UM, hi * M_PER_UM) for lo, hi in windows])
        named = spec_from_named(f'S2-b{b}', BASE_SCENARIO, dt=FULL['dt'],
                                transient_teq=FULL['transient_teq'], points=FULL['points'],
                                check_transient=True, lyapunov_near=FULL['lyapunov_near'],
                                starts=('static',))
        specs.append(replace(named, values=values, overrides=ov, name=f'{name}_b{b}'))
    return specs


def _frac(rows, lo, hi, classes):
    sel = select(rows, lo, hi)
    return fraction(sel, classes) if sel else 0.0


def _run(rows, lo, hi, classes, need):
    return min(1.0, longest_run(select(rows, lo, hi), classes)[0] / need)


def route_score(cid: str, rows: Sequence[dict], parts: Sequence[tuple]) -> float:
    """The graded route score of one claim (0 to its number of parts): the firm fraction of
    each window in the class the paper gives it, a stage as its firm run over the run the rule
    needs, and "directly" only as a route: no QP from 2 to 3.5 µm, times periodic up to 2 µm,
    times chaos above 3.5 µm (a sweep chaotic or toroidal at every clearance is no route)."""
    periodic = ('P1', 'Pn')
    if cid == 'b':
        return (_frac(rows, 0, 1.95, ('P1',)) + float(parts[1][1] is True)
                + _run(rows, 2, 10, 'QP', RULES['qp_run']) + _frac(rows, 8, 10, ('C',)))
    if cid == 'c':
        return (_frac(rows, 0, 4.95, ('P1',)) + _run(rows, 5, 18, 'QP', RULES['qp_run'])
                + _run(rows, 18, 22, ('P1',), 2) + _run(rows, 20, 28, 'QP', RULES['qp_run'])
                + _frac(rows, 28, 30, ('C',)))
    p_low, c_high = _frac(rows, 0, 2, ('P1',)), _frac(rows, 3.55, 10, ('C',))
    direct = ((1.0 - _frac(rows, 2.05, 3.5, ('QP',))) * _frac(rows, 0, 2, periodic)
              * c_high)
    return p_low + c_high + direct


def score_runs(paths: Mapping[str, tuple[Path, Path, Path]], name: str) -> dict[str, Any]:
    """Parts, verdicts and the scores of one candidate from its sweep tables: 'score' the
    graded route score (the objective), 'parts_held' the parts that hold less one per
    contradicted claim."""
    out: dict[str, Any] = {'score': 0.0, 'parts_held': 0.0, 'parts': 0}
    firm = total = 0
    for cid, b, fn in CLAIMS:
        csv_path, pts_path, _ = paths[f'{name}_b{b}']
        rows = static_rows(read_rows(csv_path), read_rows(pts_path), True)
        firm += sum(r['vclass'] != 'weak' for r in rows)
        total += len(rows)
        parts, _ = fn(rows)
        v = verdict(parts)
        n_ok = sum(p[1] is True for p in parts)
        out[f'{cid}_verdict'] = v
        out[f'{cid}_parts'] = ''.join({True: 'y', False: 'n', None: 'u'}.get(p[1], '-')
                                      for p in parts)
        out[f'{cid}_route'] = route_score(cid, rows, parts)
        out[f'{cid}_text'] = '; '.join(t for t, ok, _ in parts if ok is not True)
        out['parts_held'] += n_ok - (1.0 if v == 'contradicted' else 0.0)
        out['score'] += out[f'{cid}_route']
        out['parts'] += len(parts)
    out['firm_fraction'] = firm / total if total else 0.0
    return out


COLUMNS = (('stage', 'candidate', 'speed_factor') + tuple(d.name for d in SPACE)
           + ('score', 'parts_held', 'parts', 'firm_fraction')
           + tuple(f'{c}_{k}' for c, _, _ in CLAIMS for k in ('route', 'verdict', 'parts'))
           + ('run_core_s',) + tuple(f'{c}_text' for c, _, _ in CLAIMS))


def evaluate(batch: Sequence[tuple[str, str, dict[str, float], float]], out: Path, jobs: int,
             progress: bool) -> list[dict[str, Any]]:
    """Run (or resume) a batch of (stage, name, point, speed factor) in one pool; rows for
    search.csv."""
    base = base_values()
    specs = []
    for _, name, point, sf in batch:
        specs += candidate_specs(name, overrides_of(point, base), sf)
    paths = run_sweeps(specs, out / 'runs', jobs, progress=progress, draw=False)
    rows = []
    for stage, name, point, sf in batch:
        r = {'stage': stage, 'candidate': name, 'speed_factor': sf, **point}
        r.update(score_runs(paths, name))
        r['run_core_s'] = sum(float(x['run_s'] or 0.0) for b in GRIDS_UM
                              for x in read_rows(paths[f'{name}_b{b}'][0]))
        rows.append(r)
    return rows


def write_search(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, COLUMNS, extrasaction='ignore')
        w.writeheader()
        for r in rows:
            w.writerow({k: (f'{v:.10g}' if k == 'speed_factor' else f'{v:.6g}'
                            if isinstance(v, float) else v) for k, v in r.items()})


def local_name(point: Mapping[str, float]) -> str:
    """A name that only this point has (its sweep tables resume under it)."""
    text = ','.join(f'{point[d.name]:.6g}' for d in SPACE)
    return 'l' + hashlib.sha1(text.encode()).hexdigest()[:8]


def point_at(u: np.ndarray) -> dict[str, float]:
    return {d.name: round(d.value(float(x)), 6) for d, x in zip(SPACE, u)}


def unit_of(point: Mapping[str, float]) -> np.ndarray:
    return np.asarray([d.unit(float(point[d.name])) for d in SPACE])


def search(out: str | os.PathLike, n_global: int = 40, n_local: int = 16, n_robust: int = 3,
           seed: int = 19, jobs: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The whole search; returns the winner's row (with 'robust' rows of its speed checks)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    rows = evaluate([('global', f'g{i:03d}', point_at(u), 1.0)
                     for i, u in enumerate(latin_hypercube(n_global, seed))], out, jobs, progress)
    write_search(out / 'search.csv', rows)
    best = sorted(rows, key=lambda r: (-r['score'], -r['firm_fraction']))[:3]
    local = local_stage([unit_of(r) for r in best], n_local, seed + 1)
    rows += evaluate([('local', local_name(point_at(u)), point_at(u), 1.0) for u in local],
                     out, jobs, progress)
    write_search(out / 'search.csv', rows)
    ranked = sorted(rows, key=lambda r: (-r['score'], -r['firm_fraction']))[:n_robust]
    speed_factors = [speed_factor_near(1 + s * SPEED_CHANGE, FULL['dt']) for s in (-1, 1)]
    checks = evaluate([('robust', f'{r["candidate"]}_s{sf:.4f}', {d.name: r[d.name] for d in SPACE},
                        sf) for r in ranked for sf in speed_factors],
                      out, jobs, progress)
    rows += checks
    write_search(out / 'search.csv', rows)

    def worst(r):
        mine = [c['score'] for c in checks if c['candidate'].startswith(r['candidate'] + '_')]
        return min([r['score']] + mine)
    winner = max(ranked, key=lambda r: (worst(r), r['score'], r['firm_fraction']))
    plot_landscape(rows, out / 'landscape.png', winner['candidate'])
    mine = winner['candidate'] + '_'
    winner = dict(winner, worst_score=worst(winner),
                  robust=[c for c in checks if c['candidate'].startswith(mine)],
                  wall_s=time.perf_counter() - t0, core_s=sum(r['run_core_s'] for r in rows))
    (out / 'summary.md').write_text(summary_text(rows, winner))
    return winner


def read_search(path: str | os.PathLike) -> list[dict[str, Any]]:
    """search.csv's rows with the numbers as floats."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ('speed_factor', 'score', 'parts_held', 'parts', 'firm_fraction', 'run_core_s',
                  *(f'{c}_route' for c, _, _ in CLAIMS),
                  *(d.name for d in SPACE)):
            r[k] = float(r[k])
    return rows


def plot_landscape(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike,
                   winner: str | None = None) -> Path:
    """The score of every candidate against each searched quantity (the landscape)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    from dualrotor_ros.analysis.plots import save
    fig = Figure(figsize=(11.0, 3.4), layout='constrained')
    axes = fig.subplots(1, len(SPACE), sharey=True)
    style = {'global': ('tab:blue', 'o'), 'local': ('tab:orange', 's'),
             'robust': ('tab:green', '^')}
    for ax, d in zip(axes, SPACE):
        for stage, (color, marker) in style.items():
            sel = [r for r in rows if r['stage'] == stage]
            ax.scatter([r[d.name] for r in sel], [r['score'] for r in sel], s=14, c=color,
                       marker=marker, label=stage if d is SPACE[0] else None, alpha=0.8)
        win = [r for r in rows if r['candidate'] == winner]
        ax.scatter([r[d.name] for r in win], [r['score'] for r in win], s=80,
                   facecolors='none', edgecolors='k', label='winner' if d is SPACE[0] else None)
        if d.log:
            ax.set_xscale('log')
            ax.xaxis.set_major_formatter(FormatStrFormatter('%g'))
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks([v for v in (0.5, 1.0, 2.0, 250.0, 500.0, 1000.0, 2000.0)
                           if d.low <= v <= d.high])
        ax.set_xlabel(d.name.replace('_', ' '), fontsize=8)
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel(f'route score (of {int(rows[0]["parts"])})' if rows else 'score')
    axes[0].legend(fontsize=7)
    fig.suptitle('dualrotor identify: route score of each candidate (claims b, c, d on '
                 'bearings 1-4, firm points only)', fontsize=9)
    return save(fig, path, dpi=100)[0]


Conflicts = tuple[dict[str, int], list[tuple[str, str]]]


def part_table(rows: Sequence[Mapping[str, Any]]) -> Conflicts:
    """({part: candidates where it holds}, [(part, part) that each hold somewhere but never
    together]) over the rows at the nominal speed: which constraints conflict."""
    nominal = [r for r in rows if r['stage'] != 'robust']
    held = {}
    for cid, names in PART_NAMES.items():
        for i, name in enumerate(names):
            held[name] = {r['candidate'] for r in nominal if len(r[f'{cid}_parts']) > i
                          and r[f'{cid}_parts'][i] == 'y'}
    names = [n for n in held if held[n]]
    never = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]
             if not held[a] & held[b]]
    return {n: len(c) for n, c in held.items()}, never


def summary_text(rows: Sequence[Mapping[str, Any]], winner: Mapping[str, Any]) -> str:
    """Markdown: the best candidates, how often each part held, the parts that never held
    together, and the winner's speed checks (docs/identification.md quotes it)."""
    nominal = [r for r in rows if r['stage'] != 'robust']
    dims = [d.name for d in SPACE]
    n_stage = {k: sum(r['stage'] == k for r in rows) for k in ('global', 'local', 'robust')}
    L = [f'{len(nominal)} candidates at the nominal speed ({n_stage["global"]} '
         f'Latin-hypercube, {n_stage["local"]} local), '
         f'{n_stage["robust"]} speed checks; '
         f'{sum(r["run_core_s"] for r in rows) / S_PER_MIN:.0f} core-min of runs.', '',
         '| candidate | ' + ' | '.join(d.replace('_', ' ') for d in dims)
         + ' | route score | parts held | firm | b1 | b2 | b3 | b4 |',
         '|' + '---|' * (len(dims) + 8)]
    for r in sorted(nominal, key=lambda r: (-r['score'], -r['firm_fraction']))[:8]:
        L.append(f'| {r["candidate"]} | ' + ' | '.join(f'{r[d]:.4g}' for d in dims)
                 + f' | {r["score"]:.2f} | {r["parts_held"]:g} | {r["firm_fraction"]:.0%} | '
                 + ' | '.join(r[f'{c}_parts'] for c, _, _ in CLAIMS) + ' |')
    L += ['', 'Parts: y holds, n fails, u undecided (weak points), in the order of the claim '
          'functions: ' + '; '.join(f'{c}: ' + ', '.join(PART_NAMES[c]) for c in PART_NAMES)
          + '.', '']
    held, never = part_table(rows)
    L.append('| part | candidates where it holds |')
    L.append('|---|---|')
    L += [f'| {n} | {k} of {len(nominal)} |' for n, k in held.items()]
    L += ['', 'Parts that each hold in some candidate but never in the same one: '
          + ('; '.join(f'{a} / {b}' for a, b in never) or 'none') + '.', '']
    L.append(f'Winner **{winner["candidate"]}**: route score {winner["score"]:.2f} of '
             f'{winner["parts"]:g} at the nominal speed, '
             + ', '.join(f'{c["score"]:.2f} at ×{c["speed_factor"]:.4f}'
                         for c in winner.get('robust', ())) + '.')
    return '\n'.join(L) + '\n'


def scenario_text(winner: Mapping[str, Any]) -> str:
    """The winner as a scenarios.yaml ``set`` (overrides on the realistic scenario)."""
    ov = overrides_of({d.name: winner[d.name] for d in SPACE}, base_values())
    return '{' + ', '.join(f'{k}: {v:.6g}' for k, v in ov.items()) + '}'


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog='dualrotor identify',
        description='Search an overlay on the realistic bearing geometry for the paper\'s '
                    'clearance routes of bearings 1-4 together (firm classes only, the '
                    'reproduction\'s verdict rules as the objective). Writes <out>/search.csv; '
                    'resumes from <out>/runs.')
    p.add_argument('--out', default='identify', help='output directory (default identify/)')
    p.add_argument('--global', dest='n_global', type=int, default=40,
                   help='Latin-hypercube candidates (default 40)')
    p.add_argument('--local', dest='n_local', type=int, default=16,
                   help='local candidates around the best three (default 16)')
    p.add_argument('--robust', dest='n_robust', type=int, default=3,
                   help='best candidates re-scored at -3 %% and +3 %% speed (default 3)')
    p.add_argument('--seed', type=int, default=19)
    p.add_argument('--jobs', type=int, help='worker processes (default: all cores)')
    p.add_argument('--quiet', action='store_true')
    a = p.parse_args(argv)
    for name, v, low, high in (('--global', a.n_global, 1, 10000),
                               ('--local', a.n_local, 0, 10000),
                               ('--robust', a.n_robust, 1, 100),
                               ('--jobs', 1 if a.jobs is None else a.jobs, 1, 1024)):
        if not low <= v <= high:
            print(f'dualrotor identify: {name} must be in [{low}, {high}], got {v}',
                  file=sys.stderr)
            return 2
    n = a.n_global + a.n_local + 2 * a.n_robust
    per = sum(len(s.values) for s in candidate_specs('x', {}))
    print(f'dualrotor identify: {n} candidates x {per} clearances on '
          f'{a.jobs or os.cpu_count()} worker(s), about 1 core-s each; resumes from '
          f'{a.out}/runs', file=sys.stderr)
    try:
        w = search(a.out, a.n_global, a.n_local, a.n_robust, a.seed, a.jobs, not a.quiet)
    except (OSError, ParameterError) as exc:
        print(f'dualrotor identify: {exc}', file=sys.stderr)
        return 1
    print(f'winner {w["candidate"]}: route score {w["score"]:.2f} of {w["parts"]} (worst at '
          f'±3 % speed {w["worst_score"]:.2f}), parts held {w["parts_held"]:g}, firm '
          f'{w["firm_fraction"]:.0%}; '
          f'{w["core_s"] / S_PER_MIN:.0f} core-min in {w["wall_s"] / S_PER_MIN:.1f} min')
    print(f'  set: {scenario_text(w)}')
    return 0


__all__ = ['SPACE', 'Dimension', 'candidate_specs', 'main', 'overrides_of', 'scenario_text',
           'score_runs', 'search']
