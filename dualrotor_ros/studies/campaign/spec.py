"""A campaign spec: its keys, their checks and the seeded draws of every run.

The format: docs/campaigns/README.md.
"""
from __future__ import annotations

import hashlib
import itertools
import math
import os
import re
import zlib
from collections.abc import Mapping

import numpy as np
import yaml

SCHEMA = 'dualrotor_ros/campaign'
VERSION = 1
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

    def runs(self) -> list[dict]:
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


def draw(dist: Mapping[str, list], seed: int, index: int, name: str) -> float | int | str:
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


def run_seed(seed: int, index: int) -> int:
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] % (2**31 - 1))


def finish_run(values: Mapping, index: int, group: str, replica: int, seed: int) -> dict:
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


def parse_spec(data: object, source: str = '', scenarios: Mapping | None = None) -> Campaign:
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


def load_spec(path: str | os.PathLike) -> Campaign:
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
