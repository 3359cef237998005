"""Parameter sweeps of the model without ROS: bifurcation diagrams, 2-D maps, resonance curves.

Three kinds (docs/model.md §7):
  * bifurcation: any dotted parameter (default use: a bearing clearance), from up to three
    starts per value. 'static': every value from its own static equilibrium; the first
    ``transient_teq`` equivalent periods are dropped, then ``points`` Poincaré returns (every
    T_eq, full 14-DOF positions) with a Lyapunov estimate (window A); with ``check_transient``
    the run goes on to twice the transient and takes the same number of returns again (window
    B), the Lyapunov run extended over it where lambda is near zero. 'up' / 'down': one run
    through the values in that order, the state (and all phases) carried from value to value
    (continuation), ``continuation_teq`` periods dropped at each. ``evidence.assess`` gives the
    class, its kind and how sure it is.
  * map: the same point protocol over a clearance x inner-speed grid (outer at
    ``speed_ratio``), each point from its own static equilibrium.
  * resonance: a drive speed (``drive.inner_speed`` or ``drive.outer_speed``) stepped up and
    down. At each speed hold ``hold_revs`` turns of rotor I, record the last ``record_revs``;
    the state and the phases carry on to the next speed. Each direction starts from the static
    equilibrium at its own first speed, so jump and hysteresis show.
Independent runs (a point, or one sweep direction) go to a local process pool or a Dask
cluster. Rows go to a tidy CSV as runs finish, so an interrupted sweep resumes where it stopped.
Amplitudes are zero-to-peak (half peak-to-peak over the recorded window), in µm.
"""
import argparse
import csv
import gzip
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from dualrotor_ros.analysis.poincare import classify_motion
from dualrotor_ros.cliargs import finite_float, float_in_range, int_in_range, writable_dir
from dualrotor_ros.model.bearing import BEARINGS, bearing_frequencies
from dualrotor_ros.model import ParameterError, SimulationDiverged, Simulator, load_parameters
from dualrotor_ros.model import load_scenarios
from dualrotor_ros.model.statics import StaticSolveError
from dualrotor_ros.units import RAD_S_PER_RPM, UM_PER_M

from .evidence import assess, group
from .lyapunov import TangentPair

UM = UM_PER_M
RPM = RAD_S_PER_RPM
SPEED_PARAMETERS = ('drive.inner_speed', 'drive.outer_speed')
START_NAMES = ('static', 'up', 'down')
KEY_COLUMNS = ('scenario', 'parameter', 'support_beta', 'direction', 'value', 'speed')
COLUMNS = KEY_COLUMNS + (
    'value_display', 'display_unit', 'speed_inner_rpm', 'speed_outer_rpm', 'status', 'class',
    'kind', 'confidence', 'class_first', 'class_late', 'period', 'lambda_per_s',
    'lambda_err_per_s', 'lambda_periods', 'K01', 'rotation', 'commensurate', 'flatness',
    'n_points', 'distinct_xI_1nm', 'curve_frac', 'spread_xI_um', 'amplitude_xI_um',
    'amplitude_yI_um', 'amplitude_xII_um', 'amplitude_yII_um', 'amplitude_pedestal_max_um',
    'transient_teq', 'dt_s', 'run_s')
POINT_COLUMNS = KEY_COLUMNS + ('index', 'x_I_um', 'y_I_um', 'x_II_um', 'y_II_um')
TEXT_COLUMNS = ('scenario', 'parameter', 'direction', 'status', 'class', 'kind', 'confidence',
                'class_first', 'class_late', 'display_unit', 'commensurate')
# Zero-to-peak amplitudes (half peak-to-peak over the window) of these q columns.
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
    dt: float = 1e-5                   # largest RK4 step; shortened so that T_eq is whole steps
    transient_teq: int = 200
    points: int = 100
    lyapunov: bool = True
    hold_revs: int = 40
    record_revs: int = 10
    directions: tuple = ('up', 'down')
    name: str = 'sweep'
    starts: tuple = ('static',)        # bifurcation: any of 'static', 'up', 'down'
    check_transient: bool = False      # window B after twice the transient
    lyapunov_near: float = 3.0         # |lambda| (1/s) below which its run is extended
    continuation_teq: int = 60
    continuation_points: int = 60
    continuation_lyapunov: bool = False
    speeds: tuple = ()                 # map: inner-rotor speeds, rad/s
    speed_ratio: float = 1.2           # map: outer / inner speed

    @property
    def kind(self):
        if self.parameter in SPEED_PARAMETERS:
            return 'resonance'
        return 'map' if self.speeds else 'bifurcation'


def grid(start, stop, step):
    """start, start + step, ..., stop (inclusive, no float drift)."""
    n = int(round((stop - start) / step))
    if n < 0 or step <= 0:
        raise ValueError(f'empty sweep: start {start:g}, stop {stop:g}, step {step:g}')
    return tuple(float(start + i * step) for i in range(n + 1))


def refined_grid(start, stop, step, fine_step=None, fine_windows=()):
    """A grid of ``step`` with ``fine_step`` inside each (lo, hi) window (SI, sorted, unique)."""
    values = set(round(v, 15) for v in grid(start, stop, step))
    for lo, hi in fine_windows:
        lo, hi = max(lo, start), min(hi, stop)
        if hi > lo:
            values |= set(round(v, 15) for v in grid(lo, hi, fine_step))
    return tuple(sorted(values))


def named_values(s):
    """The values of a named sweep of scenarios.yaml: start/stop/step plus optional fine windows
    ``fine: {step: s, windows: [[lo, hi], ...]}``."""
    fine = s.get('fine') or {}
    return refined_grid(s['start'], s['stop'], s['step'], fine.get('step'),
                        [tuple(w) for w in fine.get('windows', ())])


def spec_from_named(name, scenario=None, **kw):
    """A SweepSpec for a sweep of config/scenarios.yaml (S2-b1..b4, S3-I, S3-O, maps)."""
    _, sweeps = load_scenarios()
    if name not in sweeps:
        raise ParameterError(f"unknown sweep '{name}'; known: {', '.join(sweeps)}")
    s = sweeps[name]
    betas = tuple(s['support_beta']) if 'support_beta' in s else (None,)
    speeds = ()
    if 'inner_speed' in s:
        sp = s['inner_speed']
        speeds = grid(sp['start'], sp['stop'], sp['step'])
    spec = SweepSpec(scenario or s['scenario'], s['parameter'], named_values(s), betas,
                     name=name, speeds=speeds, speed_ratio=float(s.get('speed_ratio', 1.2)))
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
            str(row['direction']), _key_text(row['value']), _key_text(row.get('speed')))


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


def section_steps(params, dt_max):
    """(dt, steps per T_eq, inner turns per T_eq): the largest dt <= dt_max that puts T_eq and
    every inner-rotor turn on whole steps (docs/model.md §9)."""
    from dualrotor_ros.analysis.poincare import equivalent_period
    t_eq, q, _ = equivalent_period(params['drive.inner_speed'] / (2 * math.pi),
                                   params['drive.outer_speed'] / (2 * math.pi))
    per_turn = int(math.ceil(t_eq / (q * dt_max) - 1e-9))
    return t_eq / (q * per_turn), q * per_turn, q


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
        'direction': task['direction'], 'value': value, 'speed': task.get('speed', ''),
        'value_display': shown, 'display_unit': unit, 'speed_inner_rpm': w[0] / RPM,
        'speed_outer_rpm': w[1] / RPM, 'dt_s': task['dt']}


def _point_params(task, value):
    changes = {**task['overrides'], task['parameter']: value}
    if task.get('speed') not in (None, ''):
        changes['drive.inner_speed'] = task['speed']
        changes['drive.outer_speed'] = task['speed'] * task['speed_ratio']
    params = _params(task['scenario'], changes, task['beta'], task['dt'])
    dt, n_teq, q = section_steps(params, task['dt'])
    dt_ns = round(dt * 1e9)
    if abs(dt * 1e9 - dt_ns) > 1e-6:
        # dt must be whole nanoseconds (ROS time): keep the steps per turn, round dt, and move
        # the speeds onto it (a relative change below 0.5 ns / dt = 5e-5).
        if task.get('speed') in (None, ''):
            raise ParameterError(f'T_eq at these speeds is not a whole number of nanosecond '
                                 f'steps near dt = {task["dt"]:g} s; choose speeds whose turn '
                                 'period is a multiple of a whole-ns step')
        dt = dt_ns * 1e-9
        w_i = 2 * math.pi / (n_teq // q * dt)
        changes['drive.inner_speed'] = w_i
        changes['drive.outer_speed'] = w_i * task['speed_ratio']
        params = _params(task['scenario'], changes, task['beta'], dt)
    elif dt != params['simulation.dt']:
        params = params.replace({'simulation.dt': dt, 'simulation.sample_rate': 1.0 / dt})
    return params, n_teq, n_teq // q


def _window(sim, pair, n_teq, n_points, extent, kp_step):
    """n_points returns every T_eq (positions, m) and x_I at every rotor-I turn (kp_step steps)."""
    pts = np.zeros((n_points, 14))
    kp = []
    for i in range(n_points):
        block = pair.advance(n_teq) if pair else sim.advance(n_teq)
        extent.add(block.q)
        kp.append(block.q[kp_step::kp_step, 0].copy())
        kp.append([sim.z[0]])
        pts[i] = sim.z[:14]
    return pts, np.concatenate(kp)


def forcing_commensurate(params, tol=1e-6, max_den=1000):
    """True when every VC frequency is a multiple of 1/T_eq (the default race radii), so a
    stable response must repeat every T_eq; False for real bearing geometry."""
    from dualrotor_ros.analysis.poincare import equivalent_period
    f_i = params['drive.inner_speed'] / (2 * math.pi)
    f_ii = params['drive.outer_speed'] / (2 * math.pi)
    t_eq, _, _ = equivalent_period(f_i, f_ii)
    for b in BEARINGS:
        m = bearing_frequencies(params, b, params['drive.inner_speed'],
                                params['drive.outer_speed']).vc_hz * t_eq
        if abs(m - round(m)) > tol * max(1.0, m):
            return False
    return True


def _finish(row, pts_a, pts_b, pair, extent, t_start, kp_x=None, forced=False):
    # kp_x (x_I at every rotor-I turn) is kept for figures; the 0-1 test uses the T_eq returns:
    # the turn-by-turn series carries the T_eq pattern of rotor II and reads regular.
    lam = pair.exponent if pair else None
    err = pair.uncertainty if pair else None
    label, kind, ev = assess(pts_a, pts_b, lam, err, forced_quasiperiodic=forced)
    late = pts_b if pts_b is not None else pts_a
    row.update(extent.half_pp_um())
    row.update({
        'status': 'ok', 'class': label, 'kind': kind, 'confidence': ev['confidence'],
        'class_first': ev['class_first'], 'class_late': ev['class_late'],
        'period': ev['period'] or '', 'lambda_per_s': '' if lam is None else lam,
        'lambda_err_per_s': '' if err is None or not math.isfinite(err) else err,
        'lambda_periods': pair.intervals if pair else '',
        'K01': '' if ev['K01'] is None else ev['K01'],
        'rotation': '' if ev['rotation'] is None else ev['rotation'],
        'commensurate': '' if ev['commensurate'] is None else str(ev['commensurate']),
        'flatness': '' if ev['flatness'] is None else ev['flatness'],
        'n_points': len(late), 'distinct_xI_1nm': len(np.unique(np.round(late[:, 0] * 1e9))),
        'curve_frac': '' if ev['curve_frac'] is None else ev['curve_frac'],
        'spread_xI_um': float(np.ptp(late[:, 0]) * UM),
        'run_s': time.perf_counter() - t_start})
    key = {k: row[k] for k in KEY_COLUMNS}
    # 0.1 nm rounding keeps the files small; the class was decided on the full values.
    point_rows = [key | {'index': i, 'x_I_um': round(p[0] * UM, 4), 'y_I_um': round(p[1] * UM, 4),
                         'x_II_um': round(p[4] * UM, 4), 'y_II_um': round(p[5] * UM, 4)}
                  for i, p in enumerate(late)]
    return row, point_rows, late


def _failed(row, exc, t_start):
    row['status'] = f'failed: {type(exc).__name__}'
    row['kind'] = 'failed'
    row['run_s'] = time.perf_counter() - t_start
    return row, [], None


def run_point(task):
    """One point from its static equilibrium. Returns (row, point_rows, returns (n, 14) m)."""
    t_start = time.perf_counter()
    value = task['value']
    params, n_teq, kp_step = _point_params(task, value)
    row = _base_row(task, value, params)
    row['dt_s'] = params['simulation.dt']
    transient, n = task['transient_teq'], task['points']
    row['transient_teq'] = transient
    try:
        sim = Simulator(params, max_block_samples=n_teq)
        for _ in range(transient):
            sim.advance(n_teq)
        pair = TangentPair(sim) if task['lyapunov'] else None
        extent = _Extent()
        pts_a, kp_x = _window(sim, pair, n_teq, n, extent, kp_step)
        pts_b = None
        if task.get('check_transient'):
            first = classify_motion(pts_a, lyapunov=pair.exponent if pair else None,
                                    forced_quasiperiodic=not forcing_commensurate(params))
            extend = (pair is not None and group(first.label) != 'P'
                      and abs(pair.exponent) < task.get('lyapunov_near', 3.0))
            stepper = pair if extend else None
            for _ in range(max(transient - n, 0)):
                (stepper or sim).advance(n_teq)
            extent = _Extent()
            pts_b, kp_b = _window(sim, stepper, n_teq, n, extent, kp_step)
            kp_x = np.r_[kp_x, kp_b]
    except (SimulationDiverged, StaticSolveError, FloatingPointError) as exc:
        return _failed(row, exc, t_start)
    return _finish(row, pts_a, pts_b, pair, extent, t_start, kp_x,
                   not forcing_commensurate(params))


def run_branch(task):
    """Continuation through task['values'] in order: the state, the phases and the clock run on
    from value to value. Returns (rows, point_rows)."""
    values = task['values']
    params, n_teq, kp_step = _point_params(task, values[0])
    rows, point_rows = [], []
    try:
        sim = Simulator(params, max_block_samples=n_teq)
    except StaticSolveError as exc:
        row, _, _ = _failed(_base_row(task, values[0], params), exc, time.perf_counter())
        return [row], []
    for i, value in enumerate(values):
        t_start = time.perf_counter()
        row = _base_row(task, value, params)
        row['dt_s'] = params['simulation.dt']
        # The first value starts from the static equilibrium: it gets the full transient.
        settle = (max(task['continuation_teq'], task['transient_teq']) if i == 0
                  else task['continuation_teq'])
        row['transient_teq'] = settle
        try:
            sim.update_parameters({task['parameter']: value})
            for _ in range(settle):
                sim.advance(n_teq)
            pair = TangentPair(sim) if task['continuation_lyapunov'] else None
            extent = _Extent()
            pts, kp_x = _window(sim, pair, n_teq, task['continuation_points'], extent, kp_step)
        except (SimulationDiverged, FloatingPointError) as exc:
            rows.append(_failed(row, exc, t_start)[0])
            break
        row, prs, _ = _finish(row, pts, None, pair, extent, t_start, kp_x,
                              not forcing_commensurate(params))
        rows.append(row)
        point_rows += prs
    return rows, point_rows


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
    if task['kind'] in ('bifurcation', 'map') and 'values' not in task:
        row, point_rows, _ = run_point(task)
        return task.get('name'), [row], point_rows
    if task['kind'] == 'bifurcation':
        return (task.get('name'),) + run_branch(task)
    return (task.get('name'),) + run_direction(task)


def make_tasks(spec):
    """The independent runs of a sweep, with the row keys each will produce."""
    common = {'scenario': spec.scenario, 'parameter': spec.parameter, 'dt': spec.dt,
              'overrides': dict(spec.overrides), 'kind': spec.kind}
    point = {'transient_teq': spec.transient_teq, 'points': spec.points,
             'lyapunov': spec.lyapunov, 'check_transient': spec.check_transient,
             'lyapunov_near': spec.lyapunov_near}
    tasks = []
    for beta in spec.support_betas:
        if spec.kind == 'map':
            for w in spec.speeds:
                for v in spec.values:
                    tasks.append(common | point | {'beta': beta, 'direction': 'static',
                                                   'value': v, 'speed': w,
                                                   'speed_ratio': spec.speed_ratio})
            continue
        if spec.kind == 'bifurcation':
            for start in spec.starts:
                if start == 'static':
                    tasks += [common | point | {'beta': beta, 'direction': 'static', 'value': v}
                              for v in spec.values]
                    continue
                if start not in START_NAMES:
                    raise ValueError(f"unknown start '{start}'; choose from {START_NAMES}")
                tasks.append(common | {
                    'beta': beta, 'direction': start,
                    'values': tuple(sorted(spec.values, reverse=(start == 'down'))),
                    'continuation_teq': spec.continuation_teq,
                    'transient_teq': spec.transient_teq,
                    'continuation_points': spec.continuation_points,
                    'continuation_lyapunov': spec.continuation_lyapunov})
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
                     'direction': task['direction'], 'value': v,
                     'speed': task.get('speed', '')}) for v in values]


def _open(path, mode):
    path = Path(path)
    if path.suffix == '.gz':
        return gzip.open(path, mode + 't', newline='')
    return open(path, mode, newline='')


def read_rows(path):
    """Rows of a sweep CSV as dicts; numeric columns as float (blank -> None)."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return []
    with _open(path, 'r') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k not in TEXT_COLUMNS:
                r[k] = float(v) if v not in ('', None) else None
    return rows


def _append(path, columns, rows):
    new = not path.exists() or path.stat().st_size == 0
    with _open(path, 'a') as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction='ignore')
        if new:
            w.writeheader()
        w.writerows(rows)
        f.flush()


def _local_results(tasks, jobs, fn=None):
    """fn(task) for every task (default run_task; campaigns pass theirs), as they finish."""
    fn = fn or run_task
    if jobs <= 1:
        for t in tasks:
            yield fn(t)
        return
    # spawn: workers must not inherit the parent's threads (tqdm, Dask, numba).
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context('spawn')) as pool:
        for fut in as_completed([pool.submit(fn, t) for t in tasks]):
            yield fut.result()


def _dask_results(tasks, scheduler, fn=None):
    from dask.distributed import Client, as_completed as dask_completed
    with Client(scheduler) as client:
        futures = client.map(fn or run_task, tasks, pure=False)
        for fut in dask_completed(futures):
            yield fut.result()


def sweep_paths(specs, out_dir):
    """{name: (csv, points csv, figure)} of sweeps written to out_dir."""
    out_dir = Path(out_dir)
    paths = {s.name: (out_dir / f'{s.name}.csv', out_dir / f'{s.name}_points.csv.gz',
                      out_dir / f'{s.name}.png') for s in specs}
    if len(paths) != len(specs):
        raise ValueError('sweeps run together need distinct names')
    return paths


def completeness(specs, out_dir):
    """{name: (rows present, rows expected)} of sweeps in out_dir."""
    paths = sweep_paths(specs, out_dir)
    out = {}
    for spec in specs:
        have = {row_key(r) for r in read_rows(paths[spec.name][0])}
        want = {k for t in make_tasks(spec) for k in task_keys(t)}
        out[spec.name] = (len(have & want), len(want))
    return out


def run_sweeps(specs, out_dir, jobs=None, scheduler=None, progress=True, draw=True):
    """Run (or resume) sweeps in one worker pool; returns {name: (csv, points csv, figure)}.

    Rows already in ``<out_dir>/<name>.csv`` are skipped; new rows are appended as each run
    finishes, and the files are sorted (and the figures drawn, with ``draw``) once everything
    is in.
    """
    from tqdm import tqdm
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = sweep_paths(specs, out_dir)
    done = {name: {row_key(r) for r in read_rows(p[0])} for name, p in paths.items()}
    tasks = []
    for spec in specs:
        tasks += [t | {'name': spec.name} for t in make_tasks(spec)
                  if not set(task_keys(t)) <= done[spec.name]]
    tasks.sort(key=lambda t: 'values' not in t)    # whole-direction runs (longest) first
    jobs = jobs or os.cpu_count() or 1
    results = (_dask_results(tasks, scheduler) if scheduler
               else _local_results(tasks, min(jobs, max(len(tasks), 1))))
    desc = specs[0].name if len(specs) == 1 else f'{len(specs)} sweeps'
    with tqdm(total=len(tasks), desc=desc, unit='run', disable=not progress,
              file=sys.stderr) as bar:
        for name, rows, point_rows in results:
            csv_path, pts_path, _ = paths[name]
            _append(csv_path, COLUMNS, [r for r in rows if row_key(r) not in done[name]])
            point_rows = [p for p in point_rows if row_key(p) not in done[name]]
            if point_rows:
                _append(pts_path, POINT_COLUMNS, point_rows)
            bar.update()
    for name, (csv_path, pts_path, fig_path) in paths.items():
        if csv_path.exists():
            _sort_csv(csv_path, COLUMNS)
        if pts_path.exists():
            _sort_csv(pts_path, POINT_COLUMNS)
        if draw:
            plot_sweep(read_rows(csv_path), read_rows(pts_path), fig_path, title=name)
    return paths


def run_sweep(spec, out_dir, jobs=None, scheduler=None, progress=True):
    """One sweep (see run_sweeps); returns the paths of its CSV, points CSV and figure."""
    return run_sweeps([spec], out_dir, jobs, scheduler, progress)[spec.name]


def _sort_key(row):
    value = float(row['value'])
    sign = -1.0 if row['direction'] == 'down' else 1.0
    beta = float(row['support_beta']) if row['support_beta'] not in ('', None) else -1.0
    speed = float(row['speed']) if row.get('speed') not in ('', None) else -1.0
    index = float(row.get('index') or 0)
    return (row['scenario'], row['parameter'], beta, row['direction'], speed, sign * value,
            index)


def _sort_csv(path, columns):
    with _open(path, 'r') as f:
        rows = list(csv.DictReader(f))
    rows.sort(key=_sort_key)
    tmp = path.with_name(path.name + '.tmp')
    with (gzip.open(tmp, 'wt', newline='') if path.suffix == '.gz'
          else open(tmp, 'w', newline='')) as f:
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


KIND_STYLE = {   # colour, marker, filled; 'not converged' and 'unsettled' never look periodic
    'periodic': ('tab:blue', 'o', True), 'quasi-periodic': ('tab:green', 's', True),
    'chaotic': ('tab:red', 'D', True), 'not converged': ('0.45', 'o', False),
    'unsettled': ('tab:purple', 'x', True), 'forced quasi-periodic': ('tab:olive', 'o', True),
    'failed': ('k', 'x', True)}
BRANCH_STYLE = {'static': ('static-equilibrium start', 'k'), 'up': ('continuation up', 'C1'),
                'down': ('continuation down', 'C0')}
PARAMETER_WORDS = {'clearance': 'radial clearance γ0', 'eccentricity': 'eccentricity'}


def parameter_label(parameter, unit):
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


def plot_bifurcation(rows, point_rows, path=None, title='', coordinate='x_I_um',
                     coexist=None):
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


def plot_resonance(rows, path=None, title='', amplitude=None, log=False):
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


def plot_map(rows, path=None, title=''):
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


def plot_sweep(rows, point_rows, path, title=''):
    if not rows:
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    if rows[0]['parameter'] in SPEED_PARAMETERS:
        return plot_resonance(rows, path, title)
    if any(r.get('speed') not in (None, '') for r in rows):
        return plot_map(rows, path, title)
    return plot_bifurcation(rows, point_rows, path, title)


# -- command line ----------------------------------------------------------------------------
def _parser():
    p = argparse.ArgumentParser(
        prog='dualrotor sweep',
        description='Bifurcation diagrams (any parameter; from each point\'s static '
                    'equilibrium and/or by continuation up and down), 2-D class maps over '
                    'parameter x inner-rotor speed, and resonance curves (a drive speed stepped '
                    'up and down with the state carried forward). Writes <out>/<name>.csv (one '
                    'row per point or speed), <name>_points.csv.gz (Poincaré returns) and '
                    '<name>.png; resumes.')
    p.add_argument('--sweep', help='named sweep of scenarios.yaml (S2-b1..b4, S3-I, S3-O)')
    p.add_argument('--scenario', help='scenario (S2, paper_fit, S3-I, ...); default: the '
                                      "sweep's own, else S2")
    p.add_argument('--parameter', help='dotted parameter, e.g. bearing_1.clearance')
    p.add_argument('--start', type=finite_float, help='first value, SI (m, rad/s, ...)')
    p.add_argument('--stop', type=finite_float, help='last value, SI')
    p.add_argument('--step', type=float_in_range(0.0, low_open=True), help='step, SI')
    p.add_argument('--support-beta', type=float_in_range(0.0, 1.0, high_open=True), nargs='+',
                   metavar='BETA',
                   help='support nonlinearity index values (one sweep each)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='extra parameter override (SI), repeatable')
    p.add_argument('--transient-teq', type=int, default=200,
                   help='equivalent periods discarded per point (default 200)')
    p.add_argument('--points', type=int, default=100,
                   help='Poincaré points per point, one per T_eq (default 100)')
    p.add_argument('--no-lyapunov', action='store_true', help='skip the Lyapunov estimate')
    p.add_argument('--starts', nargs='+', choices=START_NAMES, default=['static'],
                   help='bifurcation: static-equilibrium start per value and/or continuation '
                        'up / down (default static)')
    p.add_argument('--check-transient', action='store_true',
                   help='classify again after twice the transient (and extend lambda near 0)')
    p.add_argument('--continuation-teq', type=int, default=60,
                   help='continuation: equivalent periods dropped at each value (default 60)')
    p.add_argument('--inner-speeds', type=float, nargs=3, metavar=('START', 'STOP', 'STEP'),
                   help='map: inner-rotor speeds in rad/s (outer at --speed-ratio)')
    p.add_argument('--speed-ratio', type=float, default=1.2,
                   help='map: outer / inner speed (default 1.2)')
    p.add_argument('--hold-revs', type=int, default=40,
                   help='resonance: inner-rotor turns held per speed (default 40)')
    p.add_argument('--record-revs', type=int, default=10,
                   help='resonance: last turns recorded per speed (default 10)')
    p.add_argument('--directions', nargs='+', choices=('up', 'down'), default=['up', 'down'])
    p.add_argument('--dt', type=float, default=1e-5, help='RK4 step, s (default 1e-5)')
    p.add_argument('--jobs', type=int_in_range(1, 1024),
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS', help='Dask scheduler address')
    p.add_argument('--name', help='output file stem (default: <sweep or parameter>_<scenario>)')
    p.add_argument('--out', type=writable_dir, default='sweeps',
                   help='output directory (default sweeps/)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def _scheduler_address_ok(address):
    host, sep, port = address.rpartition(':')
    return bool(sep) and port.isdigit() and 0 < int(port) < 65536 and bool(host.split('//')[-1])


def spec_from_args(args):
    explicit = (args.parameter, args.start, args.stop, args.step)
    for name, v in (('--transient-teq', args.transient_teq), ('--points', args.points),
                    ('--hold-revs', args.hold_revs), ('--record-revs', args.record_revs),
                    ('--continuation-teq', args.continuation_teq)):
        if v < 1:
            raise ParameterError(f'{name} must be >= 1, got {v}')
    if not (math.isfinite(args.speed_ratio) and 0 < args.speed_ratio <= 10):
        raise ParameterError(f'--speed-ratio must be in (0, 10], got {args.speed_ratio}')
    if args.inner_speeds and not all(math.isfinite(v) and v > 0 for v in args.inner_speeds):
        raise ParameterError(f'--inner-speeds START STOP STEP must be finite and > 0 rad/s, '
                             f'got {args.inner_speeds}')
    if args.points < 4:
        raise ParameterError(f'--points must be >= 4 (the classifier needs 4), got {args.points}')
    if not (math.isfinite(args.dt) and 0 < args.dt <= 1e-4):
        raise ParameterError(f'--dt must be in (0, 1e-4] s, got {args.dt}')
    settings = {'dt': args.dt, 'transient_teq': args.transient_teq, 'points': args.points,
                'lyapunov': not args.no_lyapunov, 'hold_revs': args.hold_revs,
                'record_revs': args.record_revs, 'directions': tuple(args.directions),
                'starts': tuple(args.starts), 'check_transient': args.check_transient,
                'continuation_teq': args.continuation_teq}
    overrides = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep:
            raise ParameterError(f"--set expects KEY=VALUE, got '{item}'")
        overrides[key.strip()] = float(value)
    if args.sweep:
        spec = spec_from_named(args.sweep, args.scenario, **settings)
    elif all(v is not None for v in explicit):
        if args.start != args.stop and args.step > abs(args.stop - args.start):
            raise ParameterError(f'--step {args.step:g} is larger than the range '
                                 f'--start {args.start:g} .. --stop {args.stop:g}')
        if abs(args.stop - args.start) / args.step > 1e6:
            raise ParameterError(f'--step {args.step:g} gives more than 1e6 points')
        spec = SweepSpec(args.scenario or 'S2', args.parameter,
                         grid(args.start, args.stop, args.step), **settings)
    else:
        raise ParameterError('give --sweep NAME, or --parameter, --start, --stop and --step')
    if args.scheduler is not None and not _scheduler_address_ok(args.scheduler):
        raise ParameterError(f"--scheduler must be a Dask scheduler address such as "
                             f"tcp://127.0.0.1:8786, got '{args.scheduler}'")
    if args.support_beta:
        spec = replace(spec, support_betas=tuple(args.support_beta))
    if args.inner_speeds:
        spec = replace(spec, speeds=grid(*args.inner_speeds), speed_ratio=args.speed_ratio)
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
