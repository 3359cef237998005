"""The runs behind the figures: S1 and run-up tasks, the sweep specs of S2/S3 and the map,
Poincaré sections and intermittency series. Tasks are module-level functions (the pool spawns).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import TYPE_CHECKING, Any
from multiprocessing import get_context

import numpy as np
from scipy.interpolate import CubicSpline

from dualrotor_ros.contract.units import M_PER_UM, RAD_PER_TURN
from dualrotor_ros.model.bearing import bearing_frequencies
from dualrotor_ros.model import Simulator, load_parameters, load_scenarios

from ..sweep import point_params, refined_grid, spec_from_named
from .data import intermittency_path, model_overrides, read_intermittency, write_intermittency
from .regime import runup_overrides, s1_overrides
from .settings import INTERMITTENCY_MODELS, RPM, S2_BEARINGS, SCENARIO, UM

if TYPE_CHECKING:
    import os

    from dualrotor_ros.model.parameters import ModelParameters

    from ..sweep import SweepSpec


def pool_map(fn: Callable[[Any], Any], items: Sequence, jobs: int) -> list:
    if jobs <= 1 or len(items) <= 1:
        return [fn(i) for i in items]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)),
                             mp_context=get_context('spawn')) as pool:
        return list(pool.map(fn, items))


def vc_orders(params: ModelParameters, speed_ratio: float = 1.2) -> dict[str, float]:
    """VC orders (multiples of the inner-rotor speed) with the outer rotor at ``speed_ratio``
    times it (the paper's 1.2): bearings 1/2, 3, 4."""
    vc = {b: bearing_frequencies(params, b, RAD_PER_TURN, RAD_PER_TURN * speed_ratio).vc_hz
          for b in (1, 3, 4)}
    return {'VC 1/2': vc[1], 'VC 3': vc[3], 'VC 4': vc[4]}


# -- Figs 4-5: S1 low-speed varying compliance ----------------------------------------------
def s1_run(task: tuple[str, float]) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
    """S1 from rest to t_end: (t, q (n, 14) from t_discard, keyphasors), sampled at fs; on real
    bearing geometry in the paper's regime (regime.s1_overrides)."""
    model, t_end = task
    dt, fs, t_discard = 1e-5, 1000.0, 9.0
    params = load_parameters('S1', {**s1_overrides(model), 'simulation.dt': dt,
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


def nonrepeat_ratio(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                    period: float) -> tuple[float, np.ndarray]:
    """(ratio, samples (n, 2)): (x, y) sampled once every ``period`` s from t[0] (cubic
    interpolation); the RMS change between successive samples over twice the RMS radius of the
    orbit. 0 for an orbit that closes over ``period``; |sin(pi f period)| for a circle at f."""
    if not period > 0 or t[-1] - t[0] < 2 * period:
        raise ValueError(f'the non-repeat ratio needs a period > 0 and two of them in the '
                         f'record; got {period!r} s over {t[-1] - t[0]:.3g} s')
    tk = t[0] + period * np.arange(int(np.floor((t[-1] - t[0]) / period)) + 1)
    pts = CubicSpline(t, np.column_stack([x, y]))(tk)
    r = np.sqrt(np.mean((x - x.mean()) ** 2 + (y - y.mean()) ** 2))
    d = np.diff(pts, axis=0)
    return float(np.sqrt(np.mean(np.sum(d ** 2, axis=1))) / (2 * r)), pts


# -- Fig 6: waterfall from a run-up ---------------------------------------------------------
def runup(task: tuple[str, float]) -> dict:
    """Run-up 500 -> 10000 r/min of rotor I, rotor II at 1.2x, at the ramp ``accel`` (rad/s^2;
    on real bearing geometry the paper's regime, regime.runup_overrides): {'x': (n, 2) x_I,
    x_II (m), 'speed': (n, 2) rad/s, 'kp': keyphasors of I and II (s), 'fs', 'duration_s',
    'accel', 'eccentricity' (m), 'cpu_s'}."""
    model, accel = task
    fs = 5000.0
    over, accel = runup_overrides(model, accel)
    params = load_parameters('S2', {**over, 'simulation.dt': 1e-5,
                                    'simulation.sample_rate': fs, 'drive.speed_ratio': 1.2,
                                    'drive.inner_speed': 500 * RPM,
                                    'drive.outer_speed': 600 * RPM,
                                    'drive.max_acceleration': accel})
    cpu = time.process_time()
    sim = Simulator(params, max_block_samples=2500)
    sim.set_speed_setpoint('inner', 10000 * RPM)
    duration = (10000 - 500) * RPM / accel + 0.2
    qs, speed, kp = [], [], ([], [])
    while sim.time < duration:
        block = sim.advance(2500)
        qs.append(block.q[:, [0, 4]].copy())
        speed.append(block.speed.copy())
        for r in range(2):
            kp[r].extend(block.keyphasor[r])
    return {'x': np.concatenate(qs), 'speed': np.concatenate(speed),
            'kp': tuple(np.asarray(k) for k in kp), 'fs': fs, 'duration_s': duration,
            'accel': accel, 'eccentricity': params['rotor_inner.eccentricity'],
            'cpu_s': time.process_time() - cpu}


# -- Figs 7-16: bifurcation against clearance -----------------------------------------------
def s2_values(b: int, settings: Mapping) -> np.ndarray:
    """Clearances (m) of bearing b's grid."""
    start, stop, step, fine, windows = settings['grids_um'][b]
    return refined_grid(start / UM, stop / UM, step / UM, (fine or step) / UM,
                        [(lo / UM, hi / UM) for lo, hi in windows])


def s2_specs(model: str, settings: Mapping) -> list[SweepSpec]:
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


def settle_specs(model: str, settings: Mapping,
                 unsettled: Mapping[int, Sequence[float]]) -> list[SweepSpec]:
    """Static starts again with ``settle_teq`` T_eq dropped, at the clearances (SI) per bearing
    whose first-pass returns were still settling ({bearing: values})."""
    specs = []
    for b, values in sorted(unsettled.items()):
        if values:
            base = s2_specs(model, settings)[S2_BEARINGS[model].index(b)]
            specs.append(replace(base, values=tuple(sorted(values)), starts=('static',),
                                 transient_teq=settings['settle_teq'],
                                 name=f'{model}_S2-b{b}_settle'))
    return specs


def branch_specs(model: str, settings: Mapping) -> list[SweepSpec]:
    """Continuation up and down the whole grid with ``branch_teq`` T_eq dropped at each value
    and lambda over ``branch_points`` returns, on the bearings of settings['long_branches']:
    long enough that a continuation member of a coexisting pair can be firm."""
    specs = []
    for b in settings['long_branches'].get(model, ()):
        base = s2_specs(model, settings)[S2_BEARINGS[model].index(b)]
        specs.append(replace(base, starts=('up', 'down'),
                             continuation_teq=settings['branch_teq'],
                             continuation_points=settings['branch_points'],
                             continuation_lyapunov=True, name=f'{model}_S2-b{b}_branch'))
    return specs


def s3_specs(model: str, settings: Mapping) -> list[SweepSpec]:
    specs = []
    for excitation, name in (('inner', 'S3-I'), ('outer', 'S3-O')):
        named = spec_from_named(name, dt=settings['dt'])
        if excitation == 'inner':
            step, betas, hold = settings['s3_step_rpm'] * RPM, settings['betas'], named.hold_revs
        else:       # steps in outer r/min
            step, betas = settings['s3o_step_rpm'] * RPM, settings['s3o_betas']
            hold = settings['s3o_hold_revs']
        lo, hi = named.values[0], named.values[-1]
        n = int(round((hi - lo) / step))
        values = tuple(lo + i * step for i in range(n + 1))
        # The S3 scenario's own keys (the unbalance it removes) win over the model's.
        own = load_scenarios()[0][name]['set']
        over = {k: v for k, v in model_overrides(model).items() if k not in own}
        specs.append(replace(named, values=values, support_betas=betas, hold_revs=hold,
                             overrides=over, name=f'{model}_{name}'))
    return specs


def map_spec(settings: Mapping) -> SweepSpec:
    spec = spec_from_named(settings['map'], dt=settings['dt'],
                           transient_teq=settings['map_transient_teq'],
                           points=settings['map_points'],
                           check_transient=settings['map_check_transient'])
    if settings['map_grid']:
        (c0, c1, cs), (w0, w1, ws) = settings['map_grid']
        n_c, n_w = int(round((c1 - c0) / cs)), int(round((w1 - w0) / ws))
        spec = replace(spec, values=tuple((c0 + i * cs) * M_PER_UM for i in range(n_c + 1)),
                       speeds=tuple((w0 + i * ws) * RPM for i in range(n_w + 1)))
    return replace(spec, name=f'map_{spec.scenario}_{spec.parameter.split(".")[0]}')


def map_title(spec: SweepSpec) -> str:
    return (f'Motion class ({spec.scenario}), {spec.parameter.split(".")[0].replace("_", " ")}'
            ' clearance × inner-rotor speed\neach point from its own static equilibrium')


def section_run(task: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the static equilibrium: drop 2 x transient, then record every rotor-I turn for
    n_teq equivalent periods. Returns (returns at every keyphasor (n, 4) m, returns at T_eq
    (m, 4), orbit over the last 5 T_eq (k, 4) m), columns x_I, y_I, x_II, y_II."""
    scenario, parameter, value, dt, transient, n_teq_rec = task
    spec_task = {'scenario': scenario, 'parameter': parameter, 'overrides': {}, 'beta': None,
                 'dt': dt}
    params, n_teq, kp_step = point_params(spec_task, value)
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


# -- intermittency (bearings 3/4) ------------------------------------------------------------
def intermittency_run(task: tuple) -> np.ndarray:
    """(x_I, y_I) returns every T_eq (n, 2) m over n returns after the transient, from the
    static equilibrium."""
    scenario, parameter, value, dt, transient, n = task
    spec_task = {'scenario': scenario, 'parameter': parameter, 'overrides': {}, 'beta': None,
                 'dt': dt}
    params, n_teq, _ = point_params(spec_task, value)
    sim = Simulator(params, max_block_samples=n_teq)
    for _ in range(transient):
        sim.advance(n_teq)
    out = np.zeros((n, 2))
    for i in range(n):
        sim.advance(n_teq)
        out[i] = sim.z[:2]
    return out


def intermittency_series(settings: Mapping, data: str | os.PathLike, jobs: int,
                         run: bool = True) -> dict[tuple[str, int], dict[float, np.ndarray]]:
    """{(model, bearing): {clearance µm: (n, 2) m}}: run and store the series (run=True), or
    read what data/ holds."""
    keys = [(m, b) for m in INTERMITTENCY_MODELS for b in (3, 4)]
    if run:
        grid = {k: settings['intermittency_um_by'].get(k, settings['intermittency_um'])
                for k in keys}
        tasks = [(SCENARIO[m], f'bearing_{b}.clearance', c * M_PER_UM, settings['dt'],
                  settings['transient_teq'], settings['intermittency_returns'])
                 for m, b in keys for c in grid[(m, b)]]
        done = iter(pool_map(intermittency_run, tasks, jobs))
        out = {k: {c: next(done) for c in grid[k]} for k in keys}
        data.mkdir(parents=True, exist_ok=True)
        for (m, b), series in out.items():
            write_intermittency(intermittency_path(data, m, b), series)
        # Read back: a fresh run and --from-data then judge the very same (stored) numbers.
    return {(m, b): read_intermittency(intermittency_path(data, m, b)) for m, b in keys}
