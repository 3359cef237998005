"""Parameter sweeps of the model without ROS: bifurcation diagrams and resonance curves.

Two kinds (MODEL-SPEC section 7):
  * bifurcation: any dotted parameter (default use: a bearing clearance). Every point starts
    from its own static equilibrium, discards ``transient_teq`` equivalent periods, then takes
    ``points`` Poincaré points every T_eq (full 14-DOF positions), a Lyapunov estimate over the
    same periods (``lyapunov.TangentPair``) and the motion class (``classify_motion``).
  * resonance: a drive speed (``drive.inner_speed`` or ``drive.outer_speed``) stepped up and
    down. At each speed hold ``hold_revs`` turns of rotor I, record the last ``record_revs``;
    the state and the phases carry on to the next speed. Each direction starts from the static
    equilibrium at its own first speed, so jump and hysteresis show.
Independent runs (a point, or one sweep direction) go to a local process pool or a Dask
cluster. Rows go to a tidy CSV as runs finish, so an interrupted sweep resumes where it stopped.
"""
import argparse
import csv
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from dualrotor_ros.model import ParameterError, SimulationDiverged, Simulator, load_parameters
from dualrotor_ros.model import load_scenarios
from dualrotor_ros.model.statics import StaticSolveError

from .lyapunov import TangentPair
from .poincare import classify_motion, equivalent_period

UM = 1e6
RPM = 2 * math.pi / 60.0
SPEED_PARAMETERS = ('drive.inner_speed', 'drive.outer_speed')
KEY_COLUMNS = ('scenario', 'parameter', 'support_beta', 'direction', 'value')
COLUMNS = KEY_COLUMNS + (
    'value_display', 'display_unit', 'speed_inner_rpm', 'speed_outer_rpm', 'status', 'class',
    'kind', 'period', 'lambda_per_s', 'n_points', 'distinct_xI_1nm', 'curve_frac',
    'spread_xI_um', 'amplitude_xI_um', 'amplitude_yI_um', 'amplitude_xII_um', 'amplitude_yII_um',
    'amplitude_pedestal_max_um', 'transient_teq', 'dt_s', 'run_s')
POINT_COLUMNS = KEY_COLUMNS + ('index', 'x_I_um', 'y_I_um', 'x_II_um', 'y_II_um')
# Amplitudes are half peak-to-peak (spec section 7, S3) of these q columns.
AMPLITUDE_DOFS = {'amplitude_xI_um': 0, 'amplitude_yI_um': 1, 'amplitude_xII_um': 4,
                  'amplitude_yII_um': 5}
PEDESTAL_DOFS = slice(8, 14)


@dataclass
class SweepSpec:
    """What to sweep and how. Values are SI; ``overrides`` are dotted keys on the scenario."""

    scenario: str
    parameter: str
    values: tuple
    support_betas: tuple = (None,)     # None: the scenario's own supports
    overrides: dict = field(default_factory=dict)
    dt: float = 1e-5
    transient_teq: int = 200
    points: int = 100
    lyapunov: bool = True
    hold_revs: int = 40
    record_revs: int = 10
    directions: tuple = ('up', 'down')
    name: str = 'sweep'

    @property
    def kind(self):
        return 'resonance' if self.parameter in SPEED_PARAMETERS else 'bifurcation'


def grid(start, stop, step):
    """start, start + step, ..., stop (inclusive, no float drift)."""
    n = int(round((stop - start) / step))
    if n < 0 or step <= 0:
        raise ValueError(f'empty sweep: start {start:g}, stop {stop:g}, step {step:g}')
    return tuple(float(start + i * step) for i in range(n + 1))


def spec_from_named(name, scenario=None, **kw):
    """A SweepSpec for a sweep of config/scenarios.yaml (S2-b1..b4, S3-I, S3-O)."""
    _, sweeps = load_scenarios()
    if name not in sweeps:
        raise ParameterError(f"unknown sweep '{name}'; known: {', '.join(sweeps)}")
    s = sweeps[name]
    betas = tuple(s['support_beta']) if 'support_beta' in s else (None,)
    spec = SweepSpec(scenario or s['scenario'], s['parameter'],
                     grid(s['start'], s['stop'], s['step']), betas, name=name)
    return replace(spec, **kw)


def display(parameter, value):
    """(display value, unit) for the CSV and the figures: µm for lengths, r/min for speeds."""
    if parameter in SPEED_PARAMETERS:
        return value / RPM, 'r/min'
    if parameter.endswith('.clearance') or parameter.endswith('.eccentricity'):
        return value * UM, 'um'
    return value, ''


def _key_text(v):
    return '' if v is None or v == '' else f'{float(v):.12g}'


def row_key(row):
    """The identity of a row, as text, for resume."""
    return (str(row['scenario']), str(row['parameter']), _key_text(row['support_beta']),
            str(row['direction']), _key_text(row['value']))


def _params(scenario, overrides, beta, dt):
    changes = dict(overrides)
    if beta is not None:
        changes['support_beta'] = beta
    changes['simulation.dt'] = dt
    changes['simulation.sample_rate'] = 1.0 / dt    # every step: T_eq lands on a sample
    return load_parameters(scenario, changes)


def _speeds(params, parameter, value):
    """(omega_I, omega_II) with the swept rotor at value and the other at the speed ratio."""
    ratio = params['drive.speed_ratio']
    w_i, w_ii = params['drive.inner_speed'], params['drive.outer_speed']
    if parameter == 'drive.inner_speed':
        return value, (ratio * value if ratio > 0 else w_ii)
    return (value / ratio if ratio > 0 else w_i), value


def _steps(duration, dt, what):
    n = duration / dt
    if abs(n - round(n)) > 1e-6 * n:
        raise ValueError(f'{what} = {duration:.9g} s is not a whole number of steps of '
                         f'dt = {dt:g} s; choose dt so that it is (spec section 9)')
    return int(round(n))


class _Extent:
    """Running min/max of the positions over the recorded window."""

    def __init__(self):
        self.lo = np.full(14, np.inf)
        self.hi = np.full(14, -np.inf)

    def add(self, q):
        np.minimum(self.lo, q.min(axis=0), out=self.lo)
        np.maximum(self.hi, q.max(axis=0), out=self.hi)

    def half_pp_um(self):
        half = 0.5 * (self.hi - self.lo) * UM
        out = {name: float(half[i]) for name, i in AMPLITUDE_DOFS.items()}
        out['amplitude_pedestal_max_um'] = float(np.max(half[PEDESTAL_DOFS]))
        return out


def _base_row(task, value, params):
    shown, unit = display(task['parameter'], value)
    w = (params['drive.inner_speed'], params['drive.outer_speed'])
    return dict.fromkeys(COLUMNS, '') | {
        'scenario': task['scenario'], 'parameter': task['parameter'],
        'support_beta': '' if task['beta'] is None else task['beta'],
        'direction': task['direction'], 'value': value, 'value_display': shown,
        'display_unit': unit, 'speed_inner_rpm': w[0] / RPM, 'speed_outer_rpm': w[1] / RPM,
        'dt_s': task['dt']}


def run_point(task):
    """One bifurcation point. Returns (row, point_rows, Poincaré points (n, 14) in m or None)."""
    t_start = time.perf_counter()
    value = task['value']
    params = _params(task['scenario'], {**task['overrides'], task['parameter']: value},
                     task['beta'], task['dt'])
    row = _base_row(task, value, params)
    row['transient_teq'] = task['transient_teq']
    t_eq, _, _ = equivalent_period(params['drive.inner_speed'] / (2 * math.pi),
                                   params['drive.outer_speed'] / (2 * math.pi))
    n_teq = _steps(t_eq, task['dt'], 'T_eq')
    pts = np.zeros((task['points'], 14))
    try:
        sim = Simulator(params, max_block_samples=n_teq)
        for _ in range(task['transient_teq']):
            sim.advance(n_teq)
        pair = TangentPair(sim) if task['lyapunov'] else None
        extent = _Extent()
        for i in range(task['points']):
            block = pair.advance(n_teq) if pair else sim.advance(n_teq)
            extent.add(block.q)
            pts[i] = sim.z[:14]
    except (SimulationDiverged, StaticSolveError, FloatingPointError) as exc:
        row['status'] = f'failed: {type(exc).__name__}'
        row['run_s'] = time.perf_counter() - t_start
        return row, [], None
    lam = pair.exponent if pair else None
    cls = classify_motion(pts, lyapunov=lam)
    row.update(extent.half_pp_um())
    row.update({
        'status': 'ok', 'class': cls.label, 'kind': cls.kind,
        'period': cls.period or '', 'lambda_per_s': '' if lam is None else lam,
        'n_points': len(pts),
        'distinct_xI_1nm': len(np.unique(np.round(pts[:, 0] * 1e9))),
        'curve_frac': cls.evidence.get('curve_fraction', ''),
        'spread_xI_um': float(np.ptp(pts[:, 0]) * UM),
        'run_s': time.perf_counter() - t_start})
    key = {k: row[k] for k in KEY_COLUMNS}
    # Picometre rounding keeps the file small; the class was decided on the full values.
    point_rows = [key | {'index': i, 'x_I_um': round(p[0] * UM, 6), 'y_I_um': round(p[1] * UM, 6),
                         'x_II_um': round(p[4] * UM, 6), 'y_II_um': round(p[5] * UM, 6)}
                  for i, p in enumerate(pts)]
    return row, point_rows, pts


def run_direction(task):
    """One resonance sweep direction with the state carried forward. Returns (rows, [])."""
    values = task['values']
    w0 = _speeds(load_parameters(task['scenario'], task['overrides']), task['parameter'],
                 values[0])
    params = _params(task['scenario'], {**task['overrides'], 'drive.inner_speed': w0[0],
                                        'drive.outer_speed': w0[1]}, task['beta'], task['dt'])
    sim = Simulator(params)
    block_max = sim.max_block_samples
    rows = []
    for value in values:
        t_start = time.perf_counter()
        w_i, w_ii = _speeds(params, task['parameter'], value)
        sim.set_speed('inner', w_i)
        sim.set_speed('outer', w_ii)
        rev = 2 * math.pi / w_i
        n_hold = int(round(task['hold_revs'] * rev / task['dt']))
        n_rec = int(round(task['record_revs'] * rev / task['dt']))
        row = _base_row(task, value, params)
        row.update({'speed_inner_rpm': w_i / RPM, 'speed_outer_rpm': w_ii / RPM})
        extent = _Extent()
        try:
            done = 0
            while done < n_hold:
                n = min(block_max, n_hold - done)
                block = sim.advance(n)
                if done + n > n_hold - n_rec:    # the part of this block inside the record
                    extent.add(block.q[max(0, n_hold - n_rec - done):])
                done += n
        except SimulationDiverged as exc:
            row.update({'status': f'failed: {type(exc).__name__}',
                        'run_s': time.perf_counter() - t_start})
            rows.append(row)
            break
        row.update(extent.half_pp_um())
        row.update({'status': 'ok', 'run_s': time.perf_counter() - t_start})
        rows.append(row)
    return rows, []


def run_task(task):
    """Worker entry point (picklable): (sweep name, rows, point_rows) of one independent run."""
    if task['kind'] == 'bifurcation':
        row, point_rows, _ = run_point(task)
        return task.get('name'), [row], point_rows
    return (task.get('name'),) + run_direction(task)


def make_tasks(spec):
    """The independent runs of a sweep, with the row keys each will produce."""
    common = {'scenario': spec.scenario, 'parameter': spec.parameter, 'dt': spec.dt,
              'overrides': dict(spec.overrides), 'kind': spec.kind}
    tasks = []
    for beta in spec.support_betas:
        if spec.kind == 'bifurcation':
            for v in spec.values:
                tasks.append(common | {'beta': beta, 'direction': '', 'value': v,
                                       'transient_teq': spec.transient_teq,
                                       'points': spec.points, 'lyapunov': spec.lyapunov})
            continue
        for direction in spec.directions:
            vals = tuple(sorted(spec.values, reverse=(direction == 'down')))
            tasks.append(common | {'beta': beta, 'direction': direction, 'values': vals,
                                   'hold_revs': spec.hold_revs,
                                   'record_revs': spec.record_revs})
    return tasks


def task_keys(task):
    values = task['values'] if 'values' in task else (task['value'],)
    return [row_key({'scenario': task['scenario'], 'parameter': task['parameter'],
                     'support_beta': '' if task['beta'] is None else task['beta'],
                     'direction': task['direction'], 'value': v}) for v in values]


def read_rows(path):
    """Rows of a sweep CSV as dicts; numeric columns as float (blank -> None)."""
    path = Path(path)
    if not path.exists():
        return []
    text = ('scenario', 'parameter', 'direction', 'status', 'class', 'kind', 'display_unit')
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k not in text:
                r[k] = float(v) if v not in ('', None) else None
    return rows


def _append(path, columns, rows):
    new = not path.exists() or path.stat().st_size == 0
    with open(path, 'a', newline='') as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction='ignore')
        if new:
            w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())


def _local_results(tasks, jobs):
    if jobs <= 1:
        for t in tasks:
            yield run_task(t)
        return
    # spawn: workers must not inherit the parent's threads (tqdm, Dask, numba).
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context('spawn')) as pool:
        for fut in as_completed([pool.submit(run_task, t) for t in tasks]):
            yield fut.result()


def _dask_results(tasks, scheduler):
    from dask.distributed import Client, as_completed as dask_completed
    with Client(scheduler) as client:
        futures = client.map(run_task, tasks, pure=False)
        for fut in dask_completed(futures):
            yield fut.result()


def run_sweeps(specs, out_dir, jobs=None, scheduler=None, progress=True):
    """Run (or resume) sweeps in one worker pool; returns {name: (csv, points csv, figure)}.

    Rows already in ``<out_dir>/<name>.csv`` are skipped; new rows are appended as each run
    finishes, and the files are sorted and the figures drawn once everything is in.
    """
    from tqdm import tqdm
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {s.name: (out_dir / f'{s.name}.csv', out_dir / f'{s.name}_points.csv',
                      out_dir / f'{s.name}.png') for s in specs}
    if len(paths) != len(specs):
        raise ValueError('sweeps run together need distinct names')
    done = {name: {row_key(r) for r in read_rows(p[0])} for name, p in paths.items()}
    tasks = []
    for spec in specs:
        tasks += [t | {'name': spec.name} for t in make_tasks(spec)
                  if not set(task_keys(t)) <= done[spec.name]]
    tasks.sort(key=lambda t: t['kind'] != 'resonance')    # longest runs first
    jobs = jobs or os.cpu_count() or 1
    results = (_dask_results(tasks, scheduler) if scheduler
               else _local_results(tasks, min(jobs, max(len(tasks), 1))))
    desc = specs[0].name if len(specs) == 1 else f'{len(specs)} sweeps'
    with tqdm(total=len(tasks), desc=desc, unit='run', disable=not progress,
              file=sys.stderr) as bar:
        for name, rows, point_rows in results:
            csv_path, pts_path, _ = paths[name]
            _append(csv_path, COLUMNS, [r for r in rows if row_key(r) not in done[name]])
            if point_rows:
                _append(pts_path, POINT_COLUMNS, point_rows)
            bar.update()
    for name, (csv_path, pts_path, fig_path) in paths.items():
        if csv_path.exists():
            _sort_csv(csv_path, COLUMNS)
        if pts_path.exists():
            _sort_csv(pts_path, POINT_COLUMNS)
        plot_sweep(read_rows(csv_path), read_rows(pts_path), fig_path, title=name)
    return paths


def run_sweep(spec, out_dir, jobs=None, scheduler=None, progress=True):
    """One sweep (see run_sweeps); returns the paths of its CSV, points CSV and figure."""
    return run_sweeps([spec], out_dir, jobs, scheduler, progress)[spec.name]


def _sort_key(row):
    value = float(row['value'])
    sign = -1.0 if row['direction'] == 'down' else 1.0
    beta = float(row['support_beta']) if row['support_beta'] not in ('', None) else -1.0
    index = float(row.get('index') or 0)
    return (row['scenario'], row['parameter'], beta, row['direction'], sign * value, index)


def _sort_csv(path, columns):
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    rows.sort(key=_sort_key)
    tmp = path.with_suffix('.tmp')
    with open(tmp, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


# -- results ---------------------------------------------------------------------------------
def jumps(rows, amplitude='amplitude_xI_um', min_ratio=1.5):
    """Jumps of a resonance curve: consecutive speeds whose amplitudes differ by > min_ratio.

    rows: one direction, in sweep order. Returns [(rpm_from, rpm_to, amp_from, amp_to)].
    """
    out = []
    for a, b in zip(rows, rows[1:]):
        x, y = a[amplitude], b[amplitude]
        if x and y and max(x, y) / min(x, y) > min_ratio:
            out.append((a['value_display'], b['value_display'], x, y))
    return out


def split_curves(rows):
    """{(beta, direction): rows in sweep order} of a resonance CSV."""
    curves = {}
    for r in rows:
        curves.setdefault((r['support_beta'], r['direction']), []).append(r)
    for rs in curves.values():
        rs.sort(key=lambda r: r['value'] * (-1 if r['direction'] == 'down' else 1))
    return curves


KIND_COLOURS = {'periodic': 'tab:blue', 'quasi-periodic': 'tab:green', 'chaotic': 'tab:red'}


def plot_bifurcation(rows, point_rows, path=None, title='', coordinate='x_I_um'):
    """Poincaré points against the parameter (coloured by motion kind) and lambda below."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.5, 5.6), layout='constrained')
    ax, ax_l = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    kind_of = {row_key(r): r['kind'] for r in rows}
    shown_of = {row_key(r): r['value_display'] for r in rows}
    xs, ys, cs = [], [], []
    for p in point_rows:
        k = row_key(p)
        xs.append(shown_of.get(k, p['value']))
        ys.append(p[coordinate])
        cs.append(KIND_COLOURS.get(kind_of.get(k), 'k'))
    ax.scatter(xs, ys, s=2, c=cs, linewidths=0)
    for kind, colour in KIND_COLOURS.items():
        ax.scatter([], [], s=12, c=colour, label=kind)
    ax.legend(fontsize=7, loc='best')
    ax.set_ylabel(f'Poincaré {coordinate.replace("_um", "")} (µm)')
    ax.grid(True, lw=0.3)
    ok = [r for r in rows if r['lambda_per_s'] is not None]
    ax_l.plot([r['value_display'] for r in ok], [r['lambda_per_s'] for r in ok], '.-', ms=4,
              lw=0.6)
    ax_l.axhline(0, color='0.5', lw=0.5)
    ax_l.set_ylabel('λ (1/s)')
    unit = rows[0]['display_unit'] if rows else ''
    ax_l.set_xlabel(f'{rows[0]["parameter"] if rows else ""} ({unit or "SI"})')
    ax_l.grid(True, lw=0.3)
    for r in rows:
        ax.annotate(r['class'] or '', (r['value_display'], 1.0),
                    xycoords=('data', 'axes fraction'), fontsize=5, rotation=90, va='top',
                    ha='center', color='0.3')
    ax.set_title(title or 'Bifurcation diagram', fontsize=10)
    if path:
        fig.savefig(path, dpi=100)
    return fig, {'values': [r['value_display'] for r in rows],
                 'classes': [r['class'] for r in rows]}


def plot_resonance(rows, path=None, title='', amplitude=None):
    """Half peak-to-peak amplitude against speed, up (solid) and down (dashed) per beta."""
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
                label=f'β = {beta:g} {direction}' if beta is not None else direction)
        numbers[f'{beta}:{direction}'] = jumps(rs, amplitude)
    ax.set_xlabel(f'{"inner" if "inner" in (rows[0]["parameter"] if rows else "") else "outer"}'
                  ' rotor speed (r/min)')
    ax.set_ylabel(f'{amplitude.replace("amplitude_", "A of ").replace("_um", "")} '
                  '(µm, half pk-pk)')
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, lw=0.3)
    ax.set_title(title or 'Resonance curves', fontsize=10)
    if path:
        fig.savefig(path, dpi=100)
    return fig, numbers


def plot_sweep(rows, point_rows, path, title=''):
    if not rows:
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    if rows[0]['parameter'] in SPEED_PARAMETERS:
        return plot_resonance(rows, path, title)
    return plot_bifurcation(rows, point_rows, path, title)


# -- command line ----------------------------------------------------------------------------
def _parser():
    p = argparse.ArgumentParser(
        prog='dualrotor sweep',
        description='Bifurcation diagrams (any parameter; each point from its own static '
                    'equilibrium) and resonance curves (a drive speed stepped up and down with '
                    'the state carried forward). Writes <out>/<name>.csv (one row per point or '
                    'speed), <name>_points.csv (Poincaré points) and <name>.png; resumes.')
    p.add_argument('--sweep', help='named sweep of scenarios.yaml (S2-b1..b4, S3-I, S3-O)')
    p.add_argument('--scenario', help='scenario (S2, paper_fit, S3-I, ...); default: the '
                                      "sweep's own, else S2")
    p.add_argument('--parameter', help='dotted parameter, e.g. bearing_1.clearance')
    p.add_argument('--start', type=float, help='first value, SI (m, rad/s, ...)')
    p.add_argument('--stop', type=float, help='last value, SI')
    p.add_argument('--step', type=float, help='step, SI')
    p.add_argument('--support-beta', type=float, nargs='+', metavar='BETA',
                   help='support nonlinearity index values (one sweep each)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='extra parameter override (SI), repeatable')
    p.add_argument('--transient-teq', type=int, default=200,
                   help='equivalent periods discarded per point (default 200)')
    p.add_argument('--points', type=int, default=100,
                   help='Poincaré points per point, one per T_eq (default 100)')
    p.add_argument('--no-lyapunov', action='store_true', help='skip the Lyapunov estimate')
    p.add_argument('--hold-revs', type=int, default=40,
                   help='resonance: inner-rotor turns held per speed (default 40)')
    p.add_argument('--record-revs', type=int, default=10,
                   help='resonance: last turns recorded per speed (default 10)')
    p.add_argument('--directions', nargs='+', choices=('up', 'down'), default=['up', 'down'])
    p.add_argument('--dt', type=float, default=1e-5, help='RK4 step, s (default 1e-5)')
    p.add_argument('--jobs', type=int, help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS', help='Dask scheduler address')
    p.add_argument('--name', help='output file stem (default: <sweep or parameter>_<scenario>)')
    p.add_argument('--out', default='sweeps', help='output directory (default sweeps/)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def spec_from_args(args):
    explicit = (args.parameter, args.start, args.stop, args.step)
    settings = {'dt': args.dt, 'transient_teq': args.transient_teq, 'points': args.points,
                'lyapunov': not args.no_lyapunov, 'hold_revs': args.hold_revs,
                'record_revs': args.record_revs, 'directions': tuple(args.directions)}
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep:
            raise ParameterError(f"--set expects KEY=VALUE, got '{item}'")
        overrides[key.strip()] = float(value)
    if args.sweep:
        spec = spec_from_named(args.sweep, args.scenario, **settings)
    elif all(v is not None for v in explicit):
        spec = SweepSpec(args.scenario or 'S2', args.parameter,
                         grid(args.start, args.stop, args.step), **settings)
    else:
        raise ParameterError('give --sweep NAME, or --parameter, --start, --stop and --step')
    if args.support_beta:
        spec = replace(spec, support_betas=tuple(args.support_beta))
    name = args.name or f'{args.sweep or args.parameter}_{spec.scenario}'
    spec = replace(spec, overrides=overrides, name=name)
    for v in (spec.values[0], spec.values[-1]):     # fail early on a bad scenario, key or value
        load_parameters(spec.scenario, {**overrides, spec.parameter: v})
    return spec


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        spec = spec_from_args(args)
    except (ParameterError, ValueError) as exc:
        print(f'dualrotor sweep: {exc}', file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    paths = run_sweep(spec, args.out, args.jobs, args.scheduler, progress=not args.quiet)
    print(f'{spec.name}: {time.perf_counter() - t0:.1f} s; wrote '
          + ', '.join(str(p) for p in paths if Path(p).exists()))
    return 0
