"""Faults and instruments as data: which parameters they are, the ground-truth log, schedules.

Pure Python, no ROS: the rig node, ``dualrotor simulate``, the ``fault`` tool and the analysis
all use this module, so the fault parameter set and the ground-truth format live in one place.

- ``FAULT_PARAMETERS``: every parameter a user changes to make the machine go wrong (bearing
  defects, rub rings, support offsets, direction of the outer rotor, unbalance, clearances) or
  to make the instruments imperfect (``sensors.*``).
- ``FaultLog``: the complete fault and instrument state plus every change with the sim time it
  took effect; ``text()`` is the YAML of the latched ``faults`` topic.
- ``load_schedule``: a validated YAML fault schedule (steps at a time, linear ramps expanded to
  steps), with ``due(t0, t1)`` giving what takes effect in a time window.
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import yaml

from dualrotor_ros.model.parameters import PARAMETER_SPECS, ParameterError, check_value, read_yaml

if TYPE_CHECKING:
    from dualrotor_ros.model.parameters import ModelParameters

FAULTS_SCHEMA = 'dualrotor_ros/faults'
FAULTS_VERSION = 1
SCHEDULE_SCHEMA = 'dualrotor_ros/fault_schedule'
SCHEDULE_VERSION = 1

BEARINGS = (1, 2, 3, 4)
PEDESTALS = (1, 2, 4)
RACES = ('inner_race', 'outer_race')
RUB_STATIONS = ('rub_inner', 'rub_outer', 'rub_shafts')
SENSOR_PARAMETERS = tuple(f'sensors.{k}' for k in (
    'probe_noise', 'probe_quantisation', 'probe_runout', 'probe_range', 'accelerometer_noise',
    'keyphasor_jitter', 'seed'))

DEFECT_PARAMETERS = tuple(f'bearing_{b}.{race}_defect_{q}' for b in BEARINGS for race in RACES
                          for q in ('depth', 'width', 'angle'))
RUB_PARAMETERS = tuple(f'{s}.{q}' for s in RUB_STATIONS
                       for q in ('clearance', 'stiffness', 'friction', 'damping', 'radius'))
OFFSET_PARAMETERS = tuple(f'pedestal_{p}.offset_{a}' for p in PEDESTALS for a in ('x', 'y'))
UNBALANCE_PARAMETERS = tuple(f'rotor_{r}.{q}' for r in ('inner', 'outer')
                             for q in ('eccentricity', 'eccentric_angle'))
CLEARANCE_PARAMETERS = tuple(f'bearing_{b}.clearance' for b in BEARINGS)
DIRECTION_PARAMETERS = ('drive.outer_direction',)

FAULT_PARAMETERS = (DEFECT_PARAMETERS + RUB_PARAMETERS + OFFSET_PARAMETERS
                    + DIRECTION_PARAMETERS + UNBALANCE_PARAMETERS + CLEARANCE_PARAMETERS
                    + SENSOR_PARAMETERS)
_FAULT_SET = frozenset(FAULT_PARAMETERS)

MAX_SCHEDULE_STEPS = 100_000   # a ramp expanded finer than this is a typo, not a test


class ScheduleError(ValueError):
    """A fault schedule that cannot be used (one line, naming the file and the entry)."""


def is_fault_parameter(name: str) -> bool:
    return name in _FAULT_SET


def available_fault_parameters() -> tuple[str, ...]:
    """The fault parameters the model declares (all of them once the fault physics is in)."""
    return tuple(k for k in FAULT_PARAMETERS if k in PARAMETER_SPECS)


def active_faults(state: Mapping[str, float]) -> list[str]:
    """Short descriptions of what is not healthy in a fault state {name: value}.

    Unbalance and clearances are always present on a real machine: they appear in the change
    list when changed, not here.
    """
    out = []
    for b in BEARINGS:
        for race in RACES:
            depth = state.get(f'bearing_{b}.{race}_defect_depth', 0.0)
            if depth:
                width = state.get(f'bearing_{b}.{race}_defect_width', 0.0)
                out.append(f'bearing_{b} {race.replace("_", " ")} defect {depth:.3g} m deep, '
                           f'{width:.3g} rad wide')
    for s in RUB_STATIONS:
        k = state.get(f'{s}.stiffness', 0.0)
        if k:
            out.append(f'{s} ring at {state.get(f"{s}.clearance", float("nan")):.3g} m, '
                       f'{k:.3g} N/m, friction {state.get(f"{s}.friction", 0.0):.3g}')
    for p in PEDESTALS:
        x = state.get(f'pedestal_{p}.offset_x', 0.0)
        y = state.get(f'pedestal_{p}.offset_y', 0.0)
        if x or y:
            out.append(f'pedestal_{p} support offset ({x:.3g}, {y:.3g}) m')
    if state.get('drive.outer_direction', 1) < 0:
        out.append('outer rotor counter-rotating')
    for k in SENSOR_PARAMETERS:
        if k != 'sensors.seed' and state.get(k, 0.0):
            out.append(f'{k} = {state[k]:.3g}')
    return out


def _plain(value):
    """A YAML-friendly scalar: int stays int, everything else a Python float."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value
    return float(value)


class FaultLog:
    """Ground truth: the complete fault + instrument state and every change with its sim time.

    ``params`` is the model's parameter set at start-up (anything with ``[name]``); only the
    fault parameters it holds are tracked.
    """

    def __init__(self, params, scenario=None):
        self.initial = {}
        for name in FAULT_PARAMETERS:
            try:
                self.initial[name] = _plain(params[name])
            except KeyError:
                continue
        self.state = dict(self.initial)
        self.changes = []
        self.scenario = scenario if scenario is not None else getattr(params, 'scenario', None)

    def record(self, changes: Mapping[str, float], time_s: float) -> list[dict[str, Any]]:
        """Note the changes that took effect at sim time ``time_s``; returns those recorded.

        Non-fault parameters and values equal to the current state are ignored.
        """
        t = float(time_s)
        if not math.isfinite(t) or t < 0:
            raise ValueError(f'fault change time must be a finite sim time >= 0 s, got {time_s!r}')
        recorded = []
        for name in sorted(changes):
            if name not in self.state:
                continue
            new = _plain(changes[name])
            previous = self.state[name]
            if new == previous:
                continue
            entry = {'time_s': t, 'parameter': name, 'previous': previous, 'new': new}
            self.changes.append(entry)
            recorded.append(entry)
            self.state[name] = new
        return recorded

    def as_dict(self) -> dict[str, Any]:
        return {
            'schema': FAULTS_SCHEMA,
            'version': FAULTS_VERSION,
            'scenario': self.scenario,
            'active': active_faults(self.state),
            'state': dict(self.state),
            'initial': dict(self.initial),
            'changes': [dict(c) for c in self.changes],
        }

    def text(self) -> str:
        """YAML of the ``faults`` topic (std_msgs/String)."""
        return yaml.safe_dump(self.as_dict(), sort_keys=False, default_flow_style=False,
                              width=100)


def parse_fault_text(text: str) -> dict[str, Any]:
    """The ground truth back from the ``faults`` topic's YAML; ValueError if it is not one."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f'faults message is not valid YAML: {exc}') from None
    if not isinstance(data, dict) or data.get('schema') != FAULTS_SCHEMA:
        raise ValueError(f"faults message lacks schema: {FAULTS_SCHEMA}")
    if data.get('version') != FAULTS_VERSION:
        raise ValueError(f"faults message version {data.get('version')!r} is not "
                         f'{FAULTS_VERSION}, the one this reader knows')
    for key in ('state', 'changes'):
        if key not in data:
            raise ValueError(f"faults message lacks '{key}'")
    return data


# ------------------------------------------------------------------------------------------------
# Schedules


class Schedule:
    """Fault changes in sim time: sorted (time_s, {param: value}) steps."""

    def __init__(self, steps, source='', description=''):
        self.steps = steps
        self.source = source
        self.description = description

    def __len__(self):
        return len(self.steps)

    @property
    def parameters(self) -> list[str]:
        return sorted({k for _, ch in self.steps for k in ch})

    @property
    def end_s(self) -> float:
        return self.steps[-1][0] if self.steps else 0.0

    def due(self, t0_s: float, t1_s: float) -> list[tuple[float, dict[str, float]]]:
        """Steps with t0_s <= time < t1_s, in time order: [(time_s, {param: value})]."""
        return [(t, dict(ch)) for t, ch in self.steps if t0_s <= t < t1_s]


_TOP_KEYS = {'schema', 'version', 'description', 'every', 'faults'}
_STEP_KEYS = {'at', 'set', 'note'}
_RAMP_KEYS = {'from', 'to', 'every', 'ramp', 'note'}


def _number(value, where, what, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScheduleError(f'{where}: {what} must be a number, got {value!r}')
    v = float(value)
    if not math.isfinite(v):
        raise ScheduleError(f'{where}: {what} must be finite, got {value!r}')
    if v < 0 or (positive and v == 0):
        raise ScheduleError(f"{where}: {what} must be {'> 0' if positive else '>= 0'} s, "
                            f'got {value!r}')
    return v


def _value(name, value, where):
    if not isinstance(name, str) or name not in _FAULT_SET:
        raise ScheduleError(f"{where}: '{name}' is not a fault parameter; known: bearing_N."
                            "{inner,outer}_race_defect_{depth,width,angle}, rub_*.{clearance,"
                            'stiffness,friction,damping,radius}, pedestal_N.offset_{x,y}, '
                            'drive.outer_direction,'
                            ' rotor_*.eccentricity/eccentric_angle, bearing_N.clearance, '
                            'sensors.*')
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScheduleError(f"{where}: '{name}' must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ScheduleError(f"{where}: '{name}' must be finite, got {value!r}")
    if name in PARAMETER_SPECS:
        try:
            return check_value(name, value)
        except ParameterError as exc:
            raise ScheduleError(f'{where}: {exc}') from None
    return value


def _label(i, entry):
    if isinstance(entry, dict):
        if 'at' in entry:
            return f'faults[{i}] (at {entry["at"]!r} s)'
        if 'from' in entry:
            return f'faults[{i}] (ramp from {entry["from"]!r} s)'
    return f'faults[{i}]'


def _expand(i, entry, default_every, src):
    where = f'{src}{_label(i, entry)}'
    if not isinstance(entry, dict):
        raise ScheduleError(f'{where}: expected a mapping with at/set or from/to/ramp, '
                            f'got {entry!r}')
    if 'at' in entry or 'set' in entry:
        unknown = sorted(set(entry) - _STEP_KEYS)
        if unknown:
            raise ScheduleError(f'{where}: unknown key(s) {", ".join(map(str, unknown))}; a step '
                                'has at (s), set {parameter: value} and an optional note')
        if 'at' not in entry or 'set' not in entry:
            raise ScheduleError(f'{where}: a step needs both at (s) and set')
        t = _number(entry['at'], where, 'at')
        if not isinstance(entry['set'], dict) or not entry['set']:
            raise ScheduleError(f'{where}: set must be a non-empty mapping parameter: value')
        return [(t, {k: _value(k, v, where) for k, v in entry['set'].items()})]
    if 'ramp' in entry or 'from' in entry:
        unknown = sorted(set(entry) - _RAMP_KEYS)
        if unknown:
            raise ScheduleError(f'{where}: unknown key(s) {", ".join(map(str, unknown))}; a ramp '
                                'has from, to, every (s), ramp {parameter: [start, end]}, note')
        missing = [k for k in ('from', 'to', 'ramp') if k not in entry]
        if missing:
            raise ScheduleError(f'{where}: a ramp needs {", ".join(missing)}')
        t0 = _number(entry['from'], where, 'from')
        t1 = _number(entry['to'], where, 'to')
        if t1 <= t0:
            raise ScheduleError(f'{where}: to = {t1:g} s must be after from = {t0:g} s')
        every = entry.get('every', default_every)
        if every is None:
            raise ScheduleError(f'{where}: a ramp needs every (s), here or at the top level')
        every = _number(every, where, 'every', positive=True)
        if not isinstance(entry['ramp'], dict) or not entry['ramp']:
            raise ScheduleError(f'{where}: ramp must be a non-empty mapping parameter: '
                                '[start, end]')
        ends = {}
        for k, pair in entry['ramp'].items():
            if not isinstance(pair, (list, tuple)) or len(pair) != 2:
                raise ScheduleError(f"{where}: ramp '{k}' must be [start, end], got {pair!r}")
            ends[k] = (_value(k, pair[0], where), _value(k, pair[1], where))
            spec = PARAMETER_SPECS.get(k)
            if spec is not None and spec.integer and ends[k][0] != ends[k][1]:
                raise ScheduleError(f"{where}: '{k}' is an integer; it cannot ramp, use a step")
        n = int(math.floor((t1 - t0) / every + 1e-9))
        if n + 2 > MAX_SCHEDULE_STEPS:
            raise ScheduleError(f'{where}: {n + 1} steps of {every:g} s; at most '
                                f'{MAX_SCHEDULE_STEPS} per schedule: choose a longer every')
        times = [t0 + j * every for j in range(n + 1)]
        if t1 - times[-1] > 1e-9 * max(t1, 1.0):
            times.append(t1)
        else:
            times[-1] = t1
        out = []
        for t in times:
            frac = (t - t0) / (t1 - t0)
            out.append((t, {k: a + (b - a) * frac for k, (a, b) in ends.items()}))
        return out
    raise ScheduleError(f'{where}: expected a step (at, set) or a ramp (from, to, every, ramp)')


def load_schedule(path: str | os.PathLike, params: ModelParameters | None = None) -> Schedule:
    """Read and validate a YAML fault schedule; returns a ``Schedule``.

    Format (times are sim time in s, values SI)::

        schema: dualrotor_ros/fault_schedule   # optional
        version: 1                             # optional
        every: 1.0                             # default ramp interval, s
        faults:
          - at: 30.0
            set: {rotor_inner.eccentricity: 80.0e-6}
          - from: 10.0
            to: 190.0
            every: 5.0
            ramp: {bearing_1.inner_race_defect_depth: [1.0e-6, 20.0e-6]}

    ``params`` (a ModelParameters): every step is also applied, in order, to it, so that the
    model's cross-checks (a defect wider than the ball spacing, ...) refuse a bad schedule
    before it starts instead of half-way through a run.
    """
    src = f'{path}: '
    try:
        data = read_yaml(path)
    except ParameterError as exc:
        raise ScheduleError(str(exc)) from None
    except UnicodeDecodeError as exc:
        raise ScheduleError(f'{src}not a text file ({exc.reason} at byte {exc.start})') from None
    unknown = sorted(set(map(str, data)) - _TOP_KEYS)
    if unknown:
        raise ScheduleError(f'{src}unknown top-level key(s) {", ".join(unknown)}; '
                            f'use {", ".join(sorted(_TOP_KEYS))}')
    if 'schema' in data and data['schema'] != SCHEDULE_SCHEMA:
        raise ScheduleError(f"{src}schema is {data['schema']!r}, expected {SCHEDULE_SCHEMA}")
    if 'version' in data and data['version'] != SCHEDULE_VERSION:
        raise ScheduleError(f"{src}version {data['version']!r} is not {SCHEDULE_VERSION}, the "
                            'one this reader knows')
    entries = data.get('faults')
    if not isinstance(entries, list) or not entries:
        raise ScheduleError(f'{src}expected a non-empty list under faults:')
    default_every = data.get('every')
    if default_every is not None:
        default_every = _number(default_every, f'{src}every', 'every', positive=True)
    merged, origin = {}, {}
    for i, entry in enumerate(entries):
        for t, changes in _expand(i, entry, default_every, src):
            key = round(t, 9)   # ns: the rig clock's resolution
            slot = merged.setdefault(key, {})
            for k, v in changes.items():
                if k in slot and slot[k] != v:
                    raise ScheduleError(
                        f"{src}{_label(i, entry)}: '{k}' set to {v!r} at {t:g} s, but "
                        f'{origin[(key, k)]} sets it to {slot[k]!r} at the same time')
                slot[k] = v
                origin[(key, k)] = _label(i, entry)
        if len(merged) > MAX_SCHEDULE_STEPS:
            raise ScheduleError(f'{src}more than {MAX_SCHEDULE_STEPS} distinct step times')
    steps = sorted(merged.items())
    if params is not None:
        current = params
        for t, changes in steps:
            try:
                current = current.replace(changes)
            except ParameterError as exc:
                where = ', '.join(sorted({origin[(t, k)] for k in changes}))
                raise ScheduleError(f'{src}{where}, at {t:g} s: {exc}') from None
    return Schedule(steps, source=str(path), description=str(data.get('description', '')))
