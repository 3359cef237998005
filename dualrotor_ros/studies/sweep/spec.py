"""What a sweep is: ``SweepSpec``, its value grids, the named sweeps of scenarios.yaml, the
CSV columns and row keys, and the independent tasks a spec splits into.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from dualrotor_ros.model import ParameterError, load_scenarios
from dualrotor_ros.contract.units import RAD_S_PER_RPM, UM_PER_M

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
    def kind(self) -> str:
        if self.parameter in SPEED_PARAMETERS:
            return 'resonance'
        return 'map' if self.speeds else 'bifurcation'


def grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ..., stop (inclusive, no float drift)."""
    n = int(round((stop - start) / step))
    if n < 0 or step <= 0:
        raise ValueError(f'empty sweep: start {start:g}, stop {stop:g}, step {step:g}')
    return tuple(float(start + i * step) for i in range(n + 1))


def refined_grid(start: float, stop: float, step: float, fine_step: float | None = None,
                 fine_windows: Iterable[tuple[float, float]] = ()) -> tuple[float, ...]:
    """A grid of ``step`` with ``fine_step`` inside each (lo, hi) window (SI, sorted, unique)."""
    values = set(round(v, 15) for v in grid(start, stop, step))
    for lo, hi in fine_windows:
        lo, hi = max(lo, start), min(hi, stop)
        if hi > lo:
            values |= set(round(v, 15) for v in grid(lo, hi, fine_step))
    return tuple(sorted(values))


def named_values(s: Mapping[str, Any]) -> tuple[float, ...]:
    """The values of a named sweep of scenarios.yaml: start/stop/step plus optional fine windows
    ``fine: {step: s, windows: [[lo, hi], ...]}``."""
    fine = s.get('fine') or {}
    return refined_grid(s['start'], s['stop'], s['step'], fine.get('step'),
                        [tuple(w) for w in fine.get('windows', ())])


def spec_from_named(name: str, scenario: str | None = None, **kw: Any) -> SweepSpec:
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


def display(parameter: str, value: float) -> tuple[float, str]:
    """(display value, unit) for the CSV and the figures: µm for lengths, r/min for speeds."""
    if parameter in SPEED_PARAMETERS:
        return value / RPM, 'r/min'
    if parameter.endswith('.clearance') or parameter.endswith('.eccentricity'):
        return value * UM, 'um'
    return value, ''


def _key_text(v):
    return '' if v is None or v == '' else f'{float(v):.12g}'


def row_key(row: Mapping[str, Any]) -> tuple[str, ...]:
    """The identity of a row, as text, for resume."""
    return (str(row['scenario']), str(row['parameter']), _key_text(row['support_beta']),
            str(row['direction']), _key_text(row['value']), _key_text(row.get('speed')))


def make_tasks(spec: SweepSpec) -> list[dict[str, Any]]:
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


def task_keys(task: Mapping[str, Any]) -> list[tuple[str, ...]]:
    values = task['values'] if 'values' in task else (task['value'],)
    return [row_key({'scenario': task['scenario'], 'parameter': task['parameter'],
                     'support_beta': '' if task['beta'] is None else task['beta'],
                     'direction': task['direction'], 'value': v,
                     'speed': task.get('speed', '')}) for v in values]
