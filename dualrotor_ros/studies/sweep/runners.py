"""Running the tasks of a sweep: one point (static start), one continuation branch, one
resonance direction, each from its own model; and the pools that run them (a local process
pool or a Dask cluster), yielding results as they finish.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Any

import numpy as np

from dualrotor_ros.analysis.poincare import classify_motion
from dualrotor_ros.model.bearing import BEARINGS, bearing_frequencies
from dualrotor_ros.model import ParameterError, SimulationDiverged, Simulator, load_parameters
from dualrotor_ros.model.parameters import ModelParameters
from dualrotor_ros.model.statics import StaticSolveError
from dualrotor_ros.contract.units import NM_PER_M, NS_PER_S, RAD_PER_TURN, S_PER_NS

from ..evidence import assess, group
from ..lyapunov import TangentPair
from .spec import COLUMNS, KEY_COLUMNS, RPM, UM, display


# Zero-to-peak amplitudes (half peak-to-peak over the window) of these q columns.
AMPLITUDE_DOFS = {'amplitude_xI_um': 0, 'amplitude_yI_um': 1, 'amplitude_xII_um': 4,
                  'amplitude_yII_um': 5}


PEDESTAL_DOFS = slice(8, 14)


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


def section_steps(params: ModelParameters, dt_max: float) -> tuple[float, int, int]:
    """(dt, steps per T_eq, inner turns per T_eq): the largest dt <= dt_max that puts T_eq and
    every inner-rotor turn on whole steps (docs/model.md §9)."""
    from dualrotor_ros.analysis.poincare import equivalent_period
    t_eq, q, _ = equivalent_period(params['drive.inner_speed'] / RAD_PER_TURN,
                                   params['drive.outer_speed'] / RAD_PER_TURN)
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


def point_params(task: Mapping[str, Any], value: float) -> tuple[ModelParameters, int, int]:
    changes = {**task['overrides'], task['parameter']: value}
    if task.get('speed') not in (None, ''):
        changes['drive.inner_speed'] = task['speed']
        changes['drive.outer_speed'] = task['speed'] * task['speed_ratio']
    params = _params(task['scenario'], changes, task['beta'], task['dt'])
    dt, n_teq, q = section_steps(params, task['dt'])
    dt_ns = round(dt * NS_PER_S)
    if abs(dt * NS_PER_S - dt_ns) > 1e-6:
        # dt must be whole nanoseconds (ROS time): keep the steps per turn, round dt, and move
        # the speeds onto it (a relative change below 0.5 ns / dt = 5e-5).
        if task.get('speed') in (None, ''):
            raise ParameterError(f'T_eq at these speeds is not a whole number of nanosecond '
                                 f'steps near dt = {task["dt"]:g} s; choose speeds whose turn '
                                 'period is a multiple of a whole-ns step')
        dt = dt_ns * S_PER_NS
        w_i = RAD_PER_TURN / (n_teq // q * dt)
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


def forcing_commensurate(params: ModelParameters, tol: float = 1e-6,
                         max_den: int = 1000) -> bool:
    """True when every VC frequency is a multiple of 1/T_eq (the default race radii), so a
    stable response must repeat every T_eq; False for real bearing geometry."""
    from dualrotor_ros.analysis.poincare import equivalent_period
    f_i = params['drive.inner_speed'] / RAD_PER_TURN
    f_ii = params['drive.outer_speed'] / RAD_PER_TURN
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
        'n_points': len(late), 'distinct_xI_1nm': len(np.unique(np.round(late[:, 0] * NM_PER_M))),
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


def run_point(task: Mapping[str, Any]
              ) -> tuple[dict[str, Any], list[dict[str, Any]], np.ndarray | None]:
    """One point from its static equilibrium. Returns (row, point_rows, returns (n, 14) m)."""
    t_start = time.perf_counter()
    value = task['value']
    params, n_teq, kp_step = point_params(task, value)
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


def run_branch(task: Mapping[str, Any]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Continuation through task['values'] in order: the state, the phases and the clock run on
    from value to value. Returns (rows, point_rows)."""
    values = task['values']
    params, n_teq, kp_step = point_params(task, values[0])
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


def run_direction(task: Mapping[str, Any]
                  ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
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
        rev = RAD_PER_TURN / w_i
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


def run_task(task: Mapping[str, Any]
             ) -> tuple[str | None, list[dict[str, Any]], list[dict[str, Any]]]:
    """Worker entry point (picklable): (sweep name, rows, point_rows) of one independent run."""
    if task['kind'] in ('bifurcation', 'map') and 'values' not in task:
        row, point_rows, _ = run_point(task)
        return task.get('name'), [row], point_rows
    if task['kind'] == 'bifurcation':
        return (task.get('name'),) + run_branch(task)
    return (task.get('name'),) + run_direction(task)


def local_results(tasks: Sequence[Mapping[str, Any]], jobs: int,
                  fn: Callable[[Mapping[str, Any]], Any] | None = None) -> Iterator[Any]:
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


def dask_results(tasks: Sequence[Mapping[str, Any]], scheduler: str,
                 fn: Callable[[Mapping[str, Any]], Any] | None = None) -> Iterator[Any]:
    from dask.distributed import Client, as_completed as dask_completed
    with Client(scheduler) as client:
        futures = client.map(fn or run_task, tasks, pure=False)
        for fut in dask_completed(futures):
            yield fut.result()
