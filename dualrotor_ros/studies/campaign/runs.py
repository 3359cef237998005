"""One campaign run: its parameter set, fault schedule and bag (a ``dualrotor simulate`` run)."""
from __future__ import annotations

import hashlib
import math
import os
import shutil
import time
from collections.abc import Mapping
from pathlib import Path

from dualrotor_ros.contract.units import RAD_S_PER_RPM

from .spec import EPOCH_NS, TYPICAL_INSTRUMENTS_SCENARIO, CampaignError


# -- one run ---------------------------------------------------------------------------------
def _instrument_values():
    from dualrotor_ros.model import load_scenarios
    scenarios, _ = load_scenarios()
    sensors = scenarios[TYPICAL_INSTRUMENTS_SCENARIO]['set']
    return {k: v for k, v in sensors.items() if k.startswith('sensors.') and k != 'sensors.seed'}


def fault_changes(run: Mapping) -> dict[str, float]:
    """The model parameters of the run's fault: {dotted name: SI value}."""
    fault, loc = run['fault'], run['location']
    if fault == 'race':
        out = {f'{loc}_defect_depth': run['depth_m']}
        if run['width_rad'] != '':
            out[f'{loc}_defect_width'] = run['width_rad']
        if run['angle_rad'] != '':
            out[f'{loc}_defect_angle'] = run['angle_rad']
        return out
    if fault == 'rub':
        out = {f'{loc}.clearance': run['rub_clearance_m'],
               f'{loc}.stiffness': run['rub_stiffness_n_per_m']}
        if run['rub_friction'] != '':
            out[f'{loc}.friction'] = run['rub_friction']
        return out
    if fault == 'misalignment':
        a = math.pi / 2 if run['offset_angle_rad'] == '' else run['offset_angle_rad']
        return {f'{loc}.offset_x': run['offset_m'] * math.cos(a),
                f'{loc}.offset_y': run['offset_m'] * math.sin(a)}
    return {}


def run_overrides(run: Mapping, base: Mapping[str, float]
                  ) -> tuple[dict, dict | None, tuple[float, float]]:
    """(overrides at start, fault changes at onset or None, (inner, outer) rad/s at start)."""
    w_i = base['drive.inner_speed'] if run['inner_rpm'] == '' else run['inner_rpm'] * RAD_S_PER_RPM
    if run['outer_rpm'] != '':
        w_o = run['outer_rpm'] * RAD_S_PER_RPM
    elif base['drive.speed_ratio'] > 0:
        w_o = base['drive.speed_ratio'] * w_i
    elif base['drive.inner_speed'] > 0:
        w_o = w_i * base['drive.outer_speed'] / base['drive.inner_speed']
    else:
        w_o = base['drive.outer_speed']
    start = {'drive.inner_speed': w_i, 'drive.outer_speed': w_o,
             'sensors.seed': int(run['sensor_seed'])}
    if run['instruments'] == 'typical':
        start |= _instrument_values()
    changes = fault_changes(run)
    if run['onset_s'] in ('', 0.0, 0):
        return start | changes, None, (w_i, w_o)
    return start, changes, (w_i, w_o)


def check_run(run: Mapping, base_cache: dict) -> tuple[float, float]:
    """The model's own checks on a run's parameters, without building the simulator."""
    from dualrotor_ros.model import ParameterError, load_parameters
    s = run['scenario']
    if s not in base_cache:
        base_cache[s] = load_parameters(s)
    base = base_cache[s]
    start, later, (w_i, w_o) = run_overrides(run, base)
    try:
        params = base.replace(start)
        if later:
            params.replace(later)
        limit = params['drive.max_speed']
        if run['ramp_to_inner_rpm'] != '':
            ratio = w_o / w_i if w_i > 0 else 1.0
            top = run['ramp_to_inner_rpm'] * RAD_S_PER_RPM * max(ratio, 1.0)
            if top > limit:
                raise ParameterError(f"ramp_to_inner_rpm {run['ramp_to_inner_rpm']:g} r/min "
                                     f'takes a rotor above drive.max_speed = {limit:g} rad/s')
    except ParameterError as exc:
        raise CampaignError(f"{run['run_id']} (group {run['group']}): {exc}") from None
    return w_i, w_o


def bag_digest(directory: str | os.PathLike) -> str:
    """sha256 over the bag's files in name order (name, NUL, bytes each)."""
    h = hashlib.sha256()
    for p in sorted(Path(directory).iterdir()):
        h.update(p.name.encode() + b'\0')
        with open(p, 'rb') as f:
            for chunk in iter(lambda: f.read(1 << 20), b''):
                h.update(chunk)
    return h.hexdigest()


def run_one(task: Mapping) -> dict:
    """Worker entry point (picklable): write one run's bag, return its index row."""
    from dualrotor_ros.bag.writer import BagWriter
    from dualrotor_ros.model.faults import Schedule
    from dualrotor_ros.model import Simulator, SimulationDiverged, load_parameters
    from dualrotor_ros.tools.simulate import OfflineRecording, build_model
    from dualrotor_ros.contract.streams import StreamBuilder
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run, settings, out = task['run'], task['settings'], Path(task['out'])
    from dualrotor_ros.model import ParameterError
    from dualrotor_ros.model.statics import StaticSolveError
    base = load_parameters(run['scenario'])
    start, later, (w_i, w_o) = run_overrides(run, base)
    try:
        params, sim = build_model(run['scenario'], start, warn=lambda text: None)
    except (ParameterError, StaticSolveError) as exc:   # the same every time: a row, no bag
        return run | {'inner_speed_rad_s': w_i, 'outer_speed_rad_s': w_o, 'bag': '',
                      'status': f'failed: {" ".join(str(exc).split())}', 'sim_s': 0.0,
                      'bag_bytes': 0, 'sha256': '',
                      'wall_s': round(time.perf_counter() - wall0, 4),
                      'cpu_s': round(time.process_time() - cpu0, 4)}
    builder = StreamBuilder(sim.probe_names, params['simulation.sample_rate'],
                            settings['publish_rate'], settings['preview_rate'],
                            sim.accelerometer_names)
    if builder.block_samples > sim.max_block_samples:
        sim = Simulator(params, max_block_samples=builder.block_samples)

    def ramp():
        rate = run['ramp_rate_rpm_per_s'] * RAD_S_PER_RPM
        target = run['ramp_to_inner_rpm'] * RAD_S_PER_RPM
        ratio = w_o / w_i if w_i > 0 else 1.0
        sim.set_speed_setpoint('inner', target, rate)
        if sim.speed_ratio == 0:
            sim.set_speed_setpoint('outer', target * ratio, rate * ratio)
    ramping = run['ramp_to_inner_rpm'] != ''
    if ramping:
        ramp()
    schedule = Schedule([(float(run['onset_s']), later)]) if later else None
    partial = out / 'partial' / run['run_id']
    final = out / 'bags' / run['run_id']
    shutil.rmtree(partial, ignore_errors=True)
    n_blocks = int(math.ceil(run['duration_s'] * settings['publish_rate'] - 1e-9))
    status = 'ok'
    writer = BagWriter(partial, compression=settings['compression'],
                       custom_data={'generator': 'dualrotor campaign',
                                    'scenario': run['scenario'], 'run': run['run_id'],
                                    'label': run['label']})
    with writer:
        rec = OfflineRecording(writer, sim, builder, epoch_ns=EPOCH_NS, schedule=schedule)
        rec.write_info()
        try:
            for _ in range(n_blocks):
                before = len(rec.fault_log.changes)
                rec.apply_schedule()
                if ramping and len(rec.fault_log.changes) != before:
                    ramp()      # a parameter update resets the rates to drive.max_acceleration
                rec.write_block(sim.advance(builder.block_samples))
        except SimulationDiverged as exc:
            status = f'diverged: {" ".join(str(exc).split())}'
    shutil.rmtree(final, ignore_errors=True)
    final.parent.mkdir(parents=True, exist_ok=True)
    os.rename(partial, final)
    return run | {'inner_speed_rad_s': w_i, 'outer_speed_rad_s': w_o, 'status': status,
                  'bag': f'bags/{run["run_id"]}', 'sim_s': round(sim.time, 9),
                  'bag_bytes': sum(p.stat().st_size for p in final.iterdir()),
                  'sha256': bag_digest(final),
                  'wall_s': round(time.perf_counter() - wall0, 4),
                  'cpu_s': round(time.process_time() - cpu0, 4)}
