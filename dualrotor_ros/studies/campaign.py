"""``dualrotor campaign SPEC.yaml --out DIR``: many labelled offline runs from one spec.

Each run is a ``dualrotor simulate`` run (the same streams, bag writer and ``faults`` ground
truth) whose scenario, speeds, fault and instruments come from the spec's grids and seeded
distributions. Every run writes ``DIR/bags/run_NNNNN`` and one row of ``DIR/index.csv``.

- Reproducible: every draw comes from the spec's seed and the run's index (never from the worker
  or the clock) and the bags hold no wall-clock time (log times are a fixed epoch plus sim
  time), so the same spec gives the same bags byte for byte on any number of workers.
- Resumable: a bag is written under ``DIR/partial`` and renamed into ``DIR/bags`` when closed;
  its row is appended afterwards as one write. A rerun does only the runs without a row (a bag
  without its row is removed and redone); a spec that differs from the one in ``DIR`` is
  refused.
- Checked first: unknown keys, wrong types, NaN, impossible ranges and a defect wider than a
  bearing's ball spacing 2 pi / n_balls are refused with one line naming the key before any run
  starts; then every run's parameter set is built and checked by the model.

The spec format is in docs/campaigns/README.md; config/campaigns/example.yaml is an example.
"""
import argparse
import csv
import hashlib
import io
import itertools
import math
import os
import re
import shutil
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import yaml

SCHEMA = 'dualrotor_ros/campaign'
VERSION = 1
RPM = 2 * math.pi / 60.0        # rad/s per r/min
EPOCH_NS = 1_767_225_600 * 10**9  # 2026-01-01T00:00:00Z: the fixed log-time origin of every bag
MAX_RUNS = 1_000_000
INDEX = 'index.csv'
SPEC_COPY = 'campaign.yaml'

FAULT_KINDS = ('healthy', 'race', 'rub', 'misalignment')
LOCATIONS = {
    'healthy': ('',),
    'race': tuple(f'bearing_{b}.{r}' for b in (1, 2, 3, 4) for r in ('inner_race', 'outer_race')),
    'rub': ('rub_inner', 'rub_outer', 'rub_shafts'),
    'misalignment': ('pedestal_1', 'pedestal_2', 'pedestal_4'),
}
INSTRUMENTS = ('ideal', 'typical')
TYPICAL_INSTRUMENTS_SCENARIO = 'S2-instruments'   # scenarios.yaml: its sensors.* values

# Factors a run is made of: name -> (kind, low, high, low open, the fault kinds it applies to).
# Numeric bounds in the factor's unit (its name says it); None: no bound.
_ALL = FAULT_KINDS
FACTORS = {
    'scenario': ('text', None, None, False, _ALL),
    'duration_s': ('number', 0.0, 1e6, True, _ALL),
    'inner_rpm': ('number', 0.0, None, False, _ALL),
    'outer_rpm': ('number', 0.0, None, False, _ALL),
    'ramp_to_inner_rpm': ('number', 0.0, None, False, _ALL),
    'ramp_rate_rpm_per_s': ('number', 0.0, 1e6, True, _ALL),
    'fault': ('text', None, None, False, _ALL),
    'location': ('text', None, None, False, _ALL),
    'onset_s': ('number', 0.0, None, False, ('race', 'rub', 'misalignment')),
    'depth_m': ('number', 0.0, 1e-3, True, ('race',)),
    'width_rad': ('number', 0.0, math.pi, True, ('race',)),
    'angle_rad': ('number', -2 * math.pi, 2 * math.pi, False, ('race',)),
    'rub_clearance_m': ('number', 0.0, 0.01, True, ('rub',)),
    'rub_stiffness_n_per_m': ('number', 0.0, 1e10, True, ('rub',)),
    'rub_friction': ('number', 0.0, 1.0, False, ('rub',)),
    'offset_m': ('number', 0.0, 1e-3, True, ('misalignment',)),
    'offset_angle_rad': ('number', -2 * math.pi, 2 * math.pi, False, ('misalignment',)),
    'instruments': ('text', None, None, False, _ALL),
    'sensor_seed': ('integer', 0, 2**31 - 1, False, _ALL),
}
REQUIRED = {'race': ('location', 'depth_m'), 'rub': ('location', 'rub_clearance_m',
                                                     'rub_stiffness_n_per_m'),
            'misalignment': ('location', 'offset_m'), 'healthy': ()}
DEFAULTS = {'scenario': 'S2', 'duration_s': 1.0, 'fault': 'healthy', 'location': '',
            'onset_s': 0.0, 'instruments': 'ideal'}
SETTINGS = {'publish_rate': (50.0, 1.0, 1e4), 'preview_rate': (200.0, 1.0, 1e5)}
COMPRESSIONS = ('zstd', 'lz4', 'none')
DISTRIBUTIONS = ('uniform', 'loguniform', 'choice', 'integers')
_TOP_KEYS = {'schema', 'version', 'description', 'seed', 'settings', 'defaults', 'groups'}
_GROUP_KEYS = {'name', 'repeat', 'set', 'grid', 'sample'}

COLUMNS = (('run', 'run_id', 'group', 'replica', 'run_seed', 'label') + tuple(FACTORS)
           + ('inner_speed_rad_s', 'outer_speed_rad_s', 'status', 'bag', 'sim_s',
              'bag_bytes', 'sha256', 'wall_s', 'cpu_s'))


class CampaignError(ValueError):
    """A spec, an output directory or an index that cannot be used (one line)."""


# -- the spec --------------------------------------------------------------------------------
def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_scalar(name, value, where):
    """A factor's value, checked against its kind and bounds; returns it (float/int/str)."""
    kind, lo, hi, lo_open, _ = FACTORS[name]
    if kind == 'text':
        if not isinstance(value, str):
            raise CampaignError(f'{where}: must be a string, got {value!r}')
        return value
    if not _is_number(value):
        raise CampaignError(f'{where}: must be a number, got {value!r}')
    if kind == 'integer':
        if isinstance(value, float) and not value.is_integer():
            raise CampaignError(f'{where}: must be a whole number, got {value!r}')
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise CampaignError(f'{where}: must be finite, got {value!r}')
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise CampaignError(f"{where}: must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and value > hi:
        raise CampaignError(f'{where}: must be <= {hi:g}, got {value!r}')
    return value


def _check_distribution(name, dist, where):
    """{uniform: [lo, hi]} | {loguniform: [lo, hi]} | {choice: [...]} | {integers: [lo, hi]}."""
    if not isinstance(dist, dict) or len(dist) != 1:
        raise CampaignError(f'{where}: expected one of {{{", ".join(DISTRIBUTIONS)}: ...}}, '
                            f'got {dist!r}')
    (law, args), = dist.items()
    if law not in DISTRIBUTIONS:
        raise CampaignError(f"{where}: unknown distribution '{law}'; use "
                            f'{", ".join(DISTRIBUTIONS)}')
    if not isinstance(args, list) or not args:
        raise CampaignError(f'{where}.{law}: expected a non-empty list, got {args!r}')
    kind = FACTORS[name][0]
    if law == 'choice':
        return {law: [_check_scalar(name, v, f'{where}.{law}[{i}]') for i, v in enumerate(args)]}
    if len(args) != 2:
        raise CampaignError(f'{where}.{law}: expected [low, high], got {args!r}')
    if kind == 'text':
        raise CampaignError(f'{where}: a text factor takes only choice: [...]')
    if law == 'integers' and kind != 'integer':
        raise CampaignError(f'{where}: integers: applies to whole-number factors only')
    if law != 'integers' and kind == 'integer':
        raise CampaignError(f'{where}: a whole-number factor takes integers: or choice:')
    lo, hi = (_check_scalar(name, v, f'{where}.{law}[{i}]') for i, v in enumerate(args))
    if not lo < hi:
        raise CampaignError(f'{where}.{law}: low {lo!r} must be below high {hi!r}')
    if law == 'loguniform' and lo <= 0:
        raise CampaignError(f'{where}.loguniform: low must be > 0, got {lo!r}')
    return {law: [lo, hi]}


def _values_of(entry):
    """Every value a grid list, fixed value or distribution can produce, or its [lo, hi]."""
    if isinstance(entry, dict):
        (law, args), = entry.items()
        return args
    return entry if isinstance(entry, list) else [entry]


def _mapping(value, where):
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise CampaignError(f'{where}: expected a mapping, got {value!r}')
    for k in value:
        if k not in FACTORS:
            raise CampaignError(f"{where}.{k}: unknown factor; known: {', '.join(FACTORS)}")
    return value


class Campaign:
    """A validated spec: seed, settings and the groups of runs."""

    def __init__(self, data, source=''):
        self.source = source
        self.text = yaml.safe_dump(data, sort_keys=True)
        self.digest = hashlib.sha256(self.text.encode()).hexdigest()
        src = f'{source}: ' if source else ''
        self.description = str(data.get('description', ''))
        self.seed = data['seed']
        self.settings = data['settings']
        self.defaults = data['defaults']
        self.groups = data['groups']
        self._src = src

    def runs(self):
        """Every run as a dict of its factor values plus run, run_id, group, replica, label."""
        out = []
        for g in self.groups:
            keys = list(g['grid'])
            for point in itertools.product(*(g['grid'][k] for k in keys)):
                for replica in range(g['repeat']):
                    index = len(out)
                    values = dict(DEFAULTS) | self.defaults | g['set'] | dict(zip(keys, point))
                    for name in sorted(g['sample']):
                        values[name] = draw(g['sample'][name], self.seed, index, name)
                    out.append(finish_run(values, index, g['name'], replica, self.seed))
        return out


def draw(dist, seed, index, name):
    """One value of a distribution for run ``index``: its own stream from (seed, index, name),
    so a draw depends on nothing else (not the worker, not the other factors)."""
    rng = np.random.default_rng([seed, index, zlib.crc32(name.encode())])
    (law, args), = dist.items()
    if law == 'choice':
        return args[int(rng.integers(len(args)))]
    if law == 'integers':
        return int(rng.integers(args[0], args[1], endpoint=True))
    if law == 'uniform':
        return float(rng.uniform(args[0], args[1]))
    return float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))


def run_seed(seed, index):
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] % (2**31 - 1))


def finish_run(values, index, group, replica, seed):
    fault = values['fault']
    run = {k: values.get(k, '') for k in FACTORS}
    for k, (_, _, _, _, applies) in FACTORS.items():
        if fault not in applies:
            run[k] = ''      # a factor of another fault kind: not part of this run
    if fault == 'healthy':
        run['location'] = ''
    rs = run_seed(seed, index)
    if run['sensor_seed'] == '':
        run['sensor_seed'] = rs
    label = 'healthy' if fault == 'healthy' else run['location']
    return {'run': index, 'run_id': f'run_{index:05d}', 'group': group, 'replica': replica,
            'run_seed': rs, 'label': label} | run


def _validate_group(i, g, defaults, src, scenarios):
    where = f'{src}groups[{i}]'
    if not isinstance(g, dict):
        raise CampaignError(f'{where}: expected a mapping, got {g!r}')
    unknown = sorted(set(map(str, g)) - _GROUP_KEYS)
    if unknown:
        raise CampaignError(f"{where}.{unknown[0]}: unknown key; use "
                            f"{', '.join(sorted(_GROUP_KEYS))}")
    name = g.get('name', f'group_{i}')
    if not isinstance(name, str) or not re.fullmatch(r'[A-Za-z0-9_-]+', name):
        raise CampaignError(f'{where}.name: must be a word (letters, digits, _ or -), '
                            f'got {name!r}')
    where = f'{src}groups[{i}] ({name})'
    repeat = g.get('repeat', 1)
    if not _is_number(repeat) or not float(repeat).is_integer() or not 1 <= repeat <= MAX_RUNS:
        raise CampaignError(f'{where}.repeat: must be a whole number >= 1, got {repeat!r}')
    fixed = {k: _check_scalar(k, v, f'{where}.set.{k}')
             for k, v in _mapping(g.get('set'), f'{where}.set').items()}
    grid = {}
    for k, v in _mapping(g.get('grid'), f'{where}.grid').items():
        if not isinstance(v, list) or not v:
            raise CampaignError(f'{where}.grid.{k}: expected a non-empty list, got {v!r}')
        grid[k] = [_check_scalar(k, x, f'{where}.grid.{k}[{j}]') for j, x in enumerate(v)]
    sample = {k: _check_distribution(k, v, f'{where}.sample.{k}')
              for k, v in _mapping(g.get('sample'), f'{where}.sample').items()}
    for a, b, sa, sb in (('set', 'grid', fixed, grid), ('set', 'sample', fixed, sample),
                         ('grid', 'sample', grid, sample)):
        both = sorted(set(sa) & set(sb))
        if both:
            raise CampaignError(f'{where}: {both[0]} is both in {a} and in {b}')
    merged = dict(DEFAULTS) | defaults | fixed | grid | sample
    where_of = {k: f'{where}.{part}.{k}' for part, d in (('set', fixed), ('grid', grid),
                                                         ('sample', sample)) for k in d}

    def at(k):
        return where_of.get(k, f'{src}defaults.{k}' if k in defaults else f'{where}: {k}')

    for k in ('scenario', 'fault', 'location', 'instruments'):
        allowed = {'scenario': scenarios, 'fault': FAULT_KINDS,
                   'instruments': INSTRUMENTS}.get(k)
        if allowed is not None:
            for v in _values_of(merged[k]):
                if v not in allowed:
                    raise CampaignError(f"{at(k)}: unknown {k} '{v}'; known: "
                                        f"{', '.join(allowed)}")
    faults = _values_of(merged['fault'])
    for k in merged:
        if k not in DEFAULTS and not set(FACTORS[k][4]) & set(faults):
            raise CampaignError(f'{at(k)}: applies to fault {"/".join(FACTORS[k][4])}, and '
                                f'this group has only {"/".join(faults)}')
    for fault in faults:
        for k in REQUIRED[fault]:
            if k not in merged or (k == 'location' and merged[k] == ''):
                raise CampaignError(f'{where}: fault {fault} needs {k}')
    if len(faults) > 1 and 'location' in merged and merged['location'] != '':
        raise CampaignError(f'{at("fault")}: a group with a location holds one fault kind; '
                            'put each kind in its own group')
    fault = faults[0]
    for v in _values_of(merged['location']):
        if fault != 'healthy' and v not in LOCATIONS[fault]:
            raise CampaignError(f"{at('location')}: '{v}' is not a {fault} location; known: "
                                f"{', '.join(LOCATIONS[fault])}")
    for k in ('ramp_to_inner_rpm', 'ramp_rate_rpm_per_s'):
        other = 'ramp_rate_rpm_per_s' if k == 'ramp_to_inner_rpm' else 'ramp_to_inner_rpm'
        if k in merged and other not in merged:
            raise CampaignError(f'{at(k)}: a ramp needs both ramp_to_inner_rpm and '
                                'ramp_rate_rpm_per_s')
    durations = [float(v) for v in _values_of(merged['duration_s'])]
    onsets = [float(v) for v in _values_of(merged.get('onset_s', 0.0))]
    if 'onset_s' in merged and max(onsets) >= min(durations):
        raise CampaignError(f"{at('onset_s')}: onset up to {max(onsets):g} s is not inside a "
                            f'run of {min(durations):g} s (duration_s)')
    if 'width_rad' in merged:
        widest = max(float(v) for v in _values_of(merged['width_rad']))
        for scenario in _values_of(merged['scenario']):
            for loc in _values_of(merged['location']):
                b = int(loc.split('.')[0].split('_')[1])
                n = scenarios[scenario]['bearing_{}.n_balls'.format(b)]
                if widest > 2 * math.pi / n:
                    raise CampaignError(
                        f"{at('width_rad')}: up to {widest:g} rad is beyond bearing {b}'s ball "
                        f'spacing 2 pi / {n} = {2 * math.pi / n:.4g} rad (scenario {scenario})')
    count = g['repeat'] if 'repeat' in g else 1
    for v in grid.values():
        count *= len(v)
    if count > MAX_RUNS:
        raise CampaignError(f'{where}: {count} runs; at most {MAX_RUNS} per campaign')
    return {'name': name, 'repeat': int(repeat), 'set': fixed, 'grid': grid, 'sample': sample}


def _scenario_table():
    """{scenario: {bearing_N.n_balls: n}}: what the range checks need, read once."""
    from dualrotor_ros.model import load_parameters, scenario_names
    out = {}
    for s in scenario_names():
        p = load_parameters(s)
        out[s] = {f'bearing_{b}.n_balls': p[f'bearing_{b}.n_balls'] for b in (1, 2, 3, 4)}
    return out


def parse_spec(data, source='', scenarios=None):
    """A Campaign from the YAML data of a spec; CampaignError (one line) on anything wrong."""
    src = f'{source}: ' if source else ''
    if not isinstance(data, dict):
        raise CampaignError(f'{src}expected a mapping with seed and groups, got {data!r}')
    unknown = sorted(set(map(str, data)) - _TOP_KEYS)
    if unknown:
        raise CampaignError(f"{src}{unknown[0]}: unknown key; use {', '.join(sorted(_TOP_KEYS))}")
    if data.get('schema', SCHEMA) != SCHEMA:
        raise CampaignError(f"{src}schema: is {data['schema']!r}, expected {SCHEMA}")
    if data.get('version', VERSION) != VERSION:
        raise CampaignError(f"{src}version: {data['version']!r} is not {VERSION}, the one this "
                            'reader knows')
    seed = data.get('seed')
    if not _is_number(seed) or not float(seed).is_integer() or not 0 <= seed < 2**63:
        raise CampaignError(f'{src}seed: must be a whole number >= 0, got {seed!r}')
    settings = {k: d for k, (d, _, _) in SETTINGS.items()} | {'compression': 'zstd'}
    raw = data.get('settings') or {}
    if not isinstance(raw, dict):
        raise CampaignError(f'{src}settings: expected a mapping, got {raw!r}')
    for k, v in raw.items():
        if k == 'compression':
            if v not in COMPRESSIONS:
                raise CampaignError(f"{src}settings.compression: must be one of "
                                    f"{', '.join(COMPRESSIONS)}, got {v!r}")
            settings[k] = v
            continue
        if k not in SETTINGS:
            raise CampaignError(f"{src}settings.{k}: unknown key; use compression, "
                                f"{', '.join(SETTINGS)}")
        _, lo, hi = SETTINGS[k]
        if not _is_number(v) or not math.isfinite(v) or not lo <= v <= hi:
            raise CampaignError(f'{src}settings.{k}: must be a number in [{lo:g}, {hi:g}] per '
                                f's, got {v!r}')
        settings[k] = float(v)
    defaults = {k: _check_scalar(k, v, f'{src}defaults.{k}')
                for k, v in _mapping(data.get('defaults'), f'{src}defaults').items()}
    groups = data.get('groups')
    if not isinstance(groups, list) or not groups:
        raise CampaignError(f'{src}groups: expected a non-empty list of groups')
    scenarios = scenarios if scenarios is not None else _scenario_table()
    checked = [_validate_group(i, g, defaults, src, scenarios) for i, g in enumerate(groups)]
    names = [g['name'] for g in checked]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise CampaignError(f"{src}groups: name '{dupes[0]}' is used twice")
    total = sum(g['repeat'] * math.prod(len(v) for v in g['grid'].values()) for g in checked)
    if total > MAX_RUNS:
        raise CampaignError(f'{src}groups: {total} runs; at most {MAX_RUNS} per campaign')
    clean = {'schema': SCHEMA, 'version': VERSION, 'description': str(data.get('description', '')),
             'seed': int(seed), 'settings': settings, 'defaults': defaults, 'groups': checked}
    return Campaign(clean, source)


def load_spec(path):
    """A Campaign from a YAML file (YAML 1.2 floats: 2.0e6 is a number)."""
    from dualrotor_ros.model import ParameterError
    from dualrotor_ros.model.parameters import read_yaml
    try:
        data = read_yaml(path)
    except ParameterError as exc:
        raise CampaignError(' '.join(str(exc).split())) from None
    except UnicodeDecodeError:
        raise CampaignError(f'{path}: not a text file (not UTF-8), expected YAML') from None
    return parse_spec(data, str(path))


# -- one run ---------------------------------------------------------------------------------
def _instrument_values():
    from dualrotor_ros.model import load_scenarios
    scenarios, _ = load_scenarios()
    sensors = scenarios[TYPICAL_INSTRUMENTS_SCENARIO]['set']
    return {k: v for k, v in sensors.items() if k.startswith('sensors.') and k != 'sensors.seed'}


def fault_changes(run):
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


def run_overrides(run, base):
    """(overrides at start, fault changes at onset or None, (inner, outer) rad/s at start)."""
    w_i = base['drive.inner_speed'] if run['inner_rpm'] == '' else run['inner_rpm'] * RPM
    if run['outer_rpm'] != '':
        w_o = run['outer_rpm'] * RPM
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


def check_run(run, base_cache):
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
            top = run['ramp_to_inner_rpm'] * RPM * max(ratio, 1.0)
            if top > limit:
                raise ParameterError(f"ramp_to_inner_rpm {run['ramp_to_inner_rpm']:g} r/min "
                                     f'takes a rotor above drive.max_speed = {limit:g} rad/s')
    except ParameterError as exc:
        raise CampaignError(f"{run['run_id']} (group {run['group']}): {exc}") from None
    return w_i, w_o


def bag_digest(directory):
    """sha256 over the bag's files in name order (name, NUL, bytes each)."""
    h = hashlib.sha256()
    for p in sorted(Path(directory).iterdir()):
        h.update(p.name.encode() + b'\0')
        with open(p, 'rb') as f:
            for chunk in iter(lambda: f.read(1 << 20), b''):
                h.update(chunk)
    return h.hexdigest()


def run_one(task):
    """Worker entry point (picklable): write one run's bag, return its index row."""
    from dualrotor_ros.bag.writer import BagWriter
    from dualrotor_ros.faults import Schedule
    from dualrotor_ros.model import Simulator, SimulationDiverged, load_parameters
    from dualrotor_ros.simulate import OfflineRecording, build_model
    from dualrotor_ros.streams import StreamBuilder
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
        rate = run['ramp_rate_rpm_per_s'] * RPM
        target = run['ramp_to_inner_rpm'] * RPM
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


# -- the index -------------------------------------------------------------------------------
def _line(row):
    buf = io.StringIO()
    csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction='ignore',
                   lineterminator='\n').writerow(row)
    return buf.getvalue()


def append_row(path, row):
    """One row as one write to a file opened for append: a kill leaves it whole or absent."""
    data = _line(row).encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        if os.fstat(fd).st_size == 0:
            data = (','.join(COLUMNS) + '\n').encode() + data
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def read_index(path):
    """Rows of an index (text values) keyed by run_id; a torn last line is dropped."""
    path = Path(path)
    if not path.exists():
        return {}
    text = path.read_text()
    if text and not text.endswith('\n'):
        text = text[:text.rfind('\n') + 1]
    rows = {}
    for r in csv.DictReader(io.StringIO(text)):
        if None in r or any(v is None for v in r.values()):
            continue
        rows[r['run_id']] = r
    return rows


def write_index(path, rows):
    """The whole index, sorted by run, written atomically."""
    rows = sorted(rows, key=lambda r: int(r['run']))
    tmp = Path(str(path) + '.tmp')
    with open(tmp, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction='ignore', lineterminator='\n')
        w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _same_run(row, run):
    """An index row describes this run: the same factors, as the CSV writer spells them."""
    return all(row.get(k) == str(run[k]) for k in ('label', 'group') + tuple(FACTORS))


def prepare(campaign, out):
    """Check the output directory against the spec and bring the index to a consistent state.
    Returns (all runs, runs still to do)."""
    out = Path(out)
    runs = campaign.runs()
    base_cache = {}
    for run in runs:
        check_run(run, base_cache)
    out.mkdir(parents=True, exist_ok=True)
    spec_copy = out / SPEC_COPY
    if spec_copy.exists():
        if spec_copy.read_text() != campaign.text:
            raise CampaignError(f'{out}: holds a different campaign ({SPEC_COPY}); use another '
                                '--out or remove it')
    else:
        tmp = out / (SPEC_COPY + '.tmp')
        tmp.write_text(campaign.text)
        os.replace(tmp, spec_copy)
    index = out / INDEX
    rows = read_index(index)
    by_id = {r['run_id']: r for r in runs}
    keep = {}
    for rid, row in rows.items():
        run = by_id.get(rid)
        has_bag = row['bag'] == '' or (out / row['bag']).is_dir()
        if run is not None and _same_run(row, run) and has_bag:
            keep[rid] = row
    if len(keep) != len(rows) or (index.exists() and not index.read_text().endswith('\n')):
        write_index(index, keep.values())
    todo = [r for r in runs if r['run_id'] not in keep]
    for r in todo:          # a bag without its row: from a killed run, redone
        shutil.rmtree(out / 'bags' / r['run_id'], ignore_errors=True)
    shutil.rmtree(out / 'partial', ignore_errors=True)
    return runs, todo


def run_campaign(campaign, out, jobs=None, scheduler=None, progress=True):
    """Run (or resume) a campaign into ``out``; returns a summary dict."""
    from tqdm import tqdm
    from .sweep.runners import dask_results, local_results
    out = Path(out)
    runs, todo = prepare(campaign, out)
    jobs = jobs or os.cpu_count() or 1
    tasks = [{'run': r, 'settings': campaign.settings, 'out': str(out.resolve())} for r in todo]
    wall0 = time.perf_counter()
    results = (dask_results(tasks, scheduler, fn=run_one) if scheduler
               else local_results(tasks, min(jobs, max(len(tasks), 1)), fn=run_one))
    index = out / INDEX
    done = []
    with tqdm(total=len(tasks), desc='campaign', unit='run', disable=not progress,
              file=sys.stderr) as bar:
        for row in results:
            append_row(index, row)
            done.append(row)
            bar.update()
    wall = time.perf_counter() - wall0
    rows = read_index(index)
    write_index(index, rows.values())
    shutil.rmtree(out / 'partial', ignore_errors=True)
    workers = 'scheduler' if scheduler else min(jobs, max(len(tasks), 1))
    return {'runs': len(runs), 'done_now': len(done), 'skipped': len(runs) - len(todo),
            'wall_s': wall, 'workers': workers,
            'cpu_s': sum(r['cpu_s'] for r in done), 'sim_s': sum(r['sim_s'] for r in done),
            'failed': sum(1 for r in done if r['status'] != 'ok'), 'index': str(index)}


# -- command line ----------------------------------------------------------------------------
def _parser():
    from dualrotor_ros.cliargs import existing_file, int_in_range, writable_dir
    p = argparse.ArgumentParser(prog='dualrotor campaign', description=__doc__.split('\n')[0])
    p.add_argument('spec', type=existing_file, help='campaign spec (YAML)')
    p.add_argument('--out', type=writable_dir, required=True,
                   help='output directory (bags/, index.csv); a rerun resumes')
    p.add_argument('--jobs', type=int_in_range(1, 1024),
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='Dask scheduler address (e.g. tcp://127.0.0.1:8786)')
    p.add_argument('--dry-run', action='store_true',
                   help='check the spec and list the runs to do, run nothing')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def main(argv=None):
    from .sweep.cli import scheduler_address_ok
    args = _parser().parse_args(argv)
    try:
        if args.scheduler is not None and not scheduler_address_ok(args.scheduler):
            raise CampaignError(f"--scheduler must be a Dask scheduler address such as "
                                f"tcp://127.0.0.1:8786, got '{args.scheduler}'")
        campaign = load_spec(args.spec)
        if args.dry_run:
            runs = campaign.runs()
            cache = {}
            for r in runs:
                check_run(r, cache)
            labels = {}
            for r in runs:
                labels[r['label']] = labels.get(r['label'], 0) + 1
            print(f'{args.spec}: {len(runs)} runs, '
                  f"{sum(r['duration_s'] for r in runs):.1f} s of sim time; labels: "
                  + ', '.join(f'{k} {v}' for k, v in sorted(labels.items())))
            return 0
        summary = run_campaign(campaign, args.out, args.jobs, args.scheduler,
                               progress=not args.quiet)
    except CampaignError as exc:
        print(f'dualrotor campaign: {exc}', file=sys.stderr)
        return 2
    s = summary
    cores = s['workers'] if isinstance(s['workers'], int) else None
    rate = ''
    if s['done_now'] and s['cpu_s'] > 0:
        rate = (f"; {s['done_now'] / (s['cpu_s'] / 3600):.0f} runs and "
                f"{s['sim_s'] / (s['cpu_s'] / 3600):.0f} sim-s per CPU-hour of the runs")
        if cores:
            rate += (f", {s['done_now'] / (s['wall_s'] * cores / 3600):.0f} runs per core-hour "
                     f'on {cores} workers')
    print(f"{s['index']}: {s['runs']} runs ({s['skipped']} already done, {s['done_now']} now "
          f"in {s['wall_s']:.1f} s, {s['failed']} failed){rate}")
    return 1 if s['failed'] else 0
