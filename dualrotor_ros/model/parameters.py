"""The typed, validated parameter set of the dual-rotor model (docs/model.md §6).

Values come from ``config/model.yaml`` with named overlays from ``config/scenarios.yaml``.
Keys are dotted (``bearing_3.clearance``), the same names the ROS node declares as parameters.
Everything is SI. Anything unknown, non-finite or out of range is refused with a
``ParameterError`` naming the key and its allowed range.

The specs (keys, units, ranges) are in ``specs``, the packing into the kernel's arrays in
``packing``; this module loads, validates and holds a set.
"""
from __future__ import annotations

import copy
import math
import os
import re
import site
import sys
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
import yaml

from dualrotor_ros.contract.units import NS_PER_S, RAD_PER_TURN

from . import packing
from .bearing import BODIES, contact_stiffness
from .specs import (PARAMETER_SPECS, RUB_RINGS, SCENARIO_SHORTHANDS, SENSOR_SPECS,
                    ParameterError, ParameterSpec, StepSizeWarning, check_value)

__all__ = ['BETA_REFERENCE_ECCENTRICITY', 'MIN_STEPS_PER_PERIOD', 'ModelParameters',
           'PARAMETER_SPECS', 'ParameterError', 'ParameterSpec', 'RK4_STABILITY', 'RUB_RINGS',
           'SCENARIO_SHORTHANDS', 'SENSOR_SPECS', 'StepSizeWarning', 'check_value', 'config_dir',
           'cubic_stiffness_from_beta', 'load_parameters', 'load_scenarios', 'read_yaml',
           'scenario_names', 'stiffest_contact']

BETA_REFERENCE_ECCENTRICITY = 50e-6   # m, the e in beta = alpha e^2 / (k + alpha e^2) [P]


def config_dir() -> str:
    """The package's config/ folder, found without any ROS import.

    Looked for, in this order: ``<prefix>/share/dualrotor_ros/config`` for every prefix on
    AMENT_PREFIX_PATH (what ament_index would answer), the interpreter's and the user's
    install prefixes (pip), the install prefix that holds this file (colcon, a venv), and
    finally the source checkout this file sits in.
    """
    here = os.path.dirname(os.path.abspath(__file__))
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes += [sys.prefix, sys.base_prefix, getattr(site, 'USER_BASE', None) or '']
    parent = here
    while os.path.dirname(parent) != parent:   # .../lib/python3.x/site-packages/dualrotor_ros
        parent = os.path.dirname(parent)
        prefixes.append(parent)
    for prefix in prefixes:
        share = os.path.join(prefix, 'share', 'dualrotor_ros', 'config')
        if prefix and os.path.isfile(os.path.join(share, 'model.yaml')):
            return share
    return os.path.normpath(os.path.join(here, '..', '..', 'config'))


def _flatten(tree, prefix=''):
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def cubic_stiffness_from_beta(beta: float, stiffness: float) -> float:
    """alpha = beta k / ((1 - beta) e^2), docs/model.md §4."""
    if not (0.0 <= beta < 1.0):
        raise ParameterError(f"support_beta = {beta!r} is outside the allowed range [0, 1)")
    return beta * stiffness / ((1.0 - beta) * BETA_REFERENCE_ECCENTRICITY ** 2)


RK4_STABILITY = 2.0 * math.sqrt(2.0)   # |lambda dt| limit of classical RK4 on the imaginary axis
MIN_STEPS_PER_PERIOD = 20               # of the stiffest contact mode, for an accurate RK4 step


def stiffest_contact(values: Mapping[str, float]) -> tuple[float, str]:
    """(omega_max in rad/s, description): an upper estimate of the highest contact frequency.

    Per bearing, the radial tangent stiffness at a load Q with every element of the half ring
    loaded, K = n C^(1/n) S^(1/n) Q^((n-1)/n), S = sum of cos^(n+1) over the loaded elements
    (clearance only lowers it at a given load); Q covers the weight of both rotors plus the
    larger unbalance force at drive.max_speed. K acts between the two bodies the bearing joins;
    the factor 2 covers neighbouring bearings in series on one body (docs/faults.md).
    """
    v = values
    unbalance = max(v[f'rotor_{r}.mass'] * v[f'rotor_{r}.eccentricity']
                    for r in ('inner', 'outer')) * v['drive.max_speed'] ** 2
    load = max((v['rotor_inner.mass'] + v['rotor_outer.mass']) * v['gravity'] + unbalance, 1.0)
    worst, where = 0.0, ''
    for b in (1, 2, 3, 4):
        n = v[f'bearing_{b}.contact_exponent']
        c = contact_stiffness(v, b)
        nb = v[f'bearing_{b}.n_balls']
        s = sum(max(math.cos(2 * math.pi * j / nb), 0.0) ** (n + 1) for j in range(nb))
        k = n * (c * s) ** (1.0 / n) * load ** ((n - 1.0) / n)
        m_a, m_b = (v[f'{body}.mass'] for body in BODIES[b])
        omega = 2.0 * math.sqrt(k * (1.0 / m_a + 1.0 / m_b))
        if omega > worst:
            worst, where = omega, f'bearing_{b}, about {omega / RAD_PER_TURN:.0f} Hz'
    return worst, where


class ModelParameters:
    """A complete, validated parameter set (dotted names -> SI values)."""

    def __init__(self, values, scenario=None):
        missing = sorted(set(PARAMETER_SPECS) - set(values))
        if missing:
            raise ParameterError(f"missing parameters: {', '.join(missing)}")
        self._values = {k: check_value(k, v) for k, v in values.items()}
        self.scenario = scenario
        self._check_consistency()

    def _check_consistency(self):
        v = self._values
        steps = 1.0 / (v['simulation.dt'] * v['simulation.sample_rate'])
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise ParameterError(
                f"simulation.sample_rate = {v['simulation.sample_rate']:g} Hz does not divide the "
                f"step rate 1/dt = {1.0 / v['simulation.dt']:g} Hz; choose a sample rate of "
                f"1/(dt k) for a whole k >= 1")
        dt_ns = v['simulation.dt'] * NS_PER_S
        if abs(dt_ns - round(dt_ns)) > 1e-6:
            raise ParameterError(f"simulation.dt = {v['simulation.dt']!r} s must be a whole "
                                 f"number of nanoseconds (ROS time resolution)")
        for rotor in ('inner', 'outer'):
            if v[f'drive.{rotor}_speed'] > v['drive.max_speed']:
                raise ParameterError(
                    f"drive.{rotor}_speed = {v[f'drive.{rotor}_speed']:g} rad/s exceeds "
                    f"drive.max_speed = {v['drive.max_speed']:g} rad/s")
        # One step must not turn a rotor more than a small angle (keyphasor logic, accuracy).
        if v['drive.max_speed'] * v['simulation.dt'] > 0.1:
            raise ParameterError(
                f"simulation.dt = {v['simulation.dt']:g} s is too long for drive.max_speed = "
                f"{v['drive.max_speed']:g} rad/s (more than 0.1 rad per step)")
        for b in (1, 2, 3, 4):
            spacing = 2 * math.pi / v[f'bearing_{b}.n_balls']
            for race in ('inner_race', 'outer_race'):
                key = f'bearing_{b}.{race}_defect_width'
                if v[key] > spacing * (1 + 1e-12):
                    raise ParameterError(
                        f"'{key}' = {v[key]!r} is outside the allowed range (0, {spacing:.6g}] "
                        f"rad: at most the ball spacing 2 pi / n_balls of bearing_{b}")
        omega, where = stiffest_contact(v)
        dt = v['simulation.dt']
        if omega * dt > 2 * math.pi / MIN_STEPS_PER_PERIOD:
            warnings.warn(StepSizeWarning(
                f"simulation.dt = {dt:g} s is too coarse for the stiffest contact ({where}): "
                f"fewer than {MIN_STEPS_PER_PERIOD} steps per period, use dt <= "
                f"{2 * math.pi / MIN_STEPS_PER_PERIOD / omega:.2g} s (RK4 turns unstable "
                f"above about {RK4_STABILITY / omega:.2g} s)"), stacklevel=3)

    def __getitem__(self, name):
        return self._values[name]

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)

    def with_values(self, **dotted: float) -> ModelParameters:
        """A new set with some values replaced (dotted names given with '__' for '.')."""
        return self.replace({k.replace('__', '.'): v for k, v in dotted.items()})

    def replace(self, changes: Mapping[str, float]) -> ModelParameters:
        values = dict(self._values)
        values.update(_expand_shorthands(changes, values))
        return ModelParameters(values, scenario=self.scenario)

    @property
    def steps_per_sample(self) -> int:
        return int(round(1.0 / (self['simulation.dt'] * self['simulation.sample_rate'])))

    def scalar_vector(self) -> np.ndarray:
        """The kernel's parameter vector P (layout.py order)."""
        return packing.scalar_vector(self)

    def bearing_table(self, freeze_cage: bool = False) -> np.ndarray:
        """The kernel's bearing table B (4 x N_B_COLS); see ``packing.bearing_table``."""
        return packing.bearing_table(self, freeze_cage)

    def contact_stiffness(self, b: int) -> float:
        """The stiffness of bearing b's force law: ball (N/m^1.5) or roller (N/m^(10/9))."""
        return contact_stiffness(self, b)

    def mass_vector(self) -> np.ndarray:
        return packing.mass_vector(self)


def _expand_shorthands(changes, base_values):
    out = {}
    for key, value in changes.items():
        if key == 'support_beta':
            for p in (1, 2, 4):
                k = changes.get(f'pedestal_{p}.stiffness', base_values[f'pedestal_{p}.stiffness'])
                out[f'pedestal_{p}.cubic_stiffness'] = cubic_stiffness_from_beta(float(value), k)
        elif key not in PARAMETER_SPECS:
            raise ParameterError(f"unknown parameter '{key}'")
        else:
            out[key] = value
    return out


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads 2.5e6 as a float (YAML 1.2), not as the string '2.5e6'."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'''^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$''', re.X),
    list('-+0123456789.'))


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping with YAML 1.2 floats; ParameterError on any problem."""
    try:
        with open(path) as f:
            data = yaml.load(f, Loader=_Loader)
    except OSError as exc:
        raise ParameterError(f'cannot read {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ParameterError(f'{path} is not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: expected a mapping at the top level')
    return data


def load_scenarios(path: str | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    path = path or os.path.join(config_dir(), 'scenarios.yaml')
    data = read_yaml(path)
    unknown = set(data) - {'scenarios', 'sweeps'}
    if unknown:
        raise ParameterError(f"{path}: unknown top-level keys {sorted(unknown)}")
    return data.get('scenarios', {}), data.get('sweeps', {})


def scenario_names() -> list[str]:
    return list(load_scenarios()[0])


def load_parameters(scenario: str | None = 'S2', overrides: Mapping[str, Any] | None = None,
                    model_file: str | None = None,
                    scenario_file: str | None = None) -> ModelParameters:
    """Load the default set, apply a named scenario overlay, then explicit overrides."""
    model_file = model_file or os.path.join(config_dir(), 'model.yaml')
    data = read_yaml(model_file)
    values = _flatten(data)
    unknown = sorted(set(values) - set(PARAMETER_SPECS))
    if unknown:
        raise ParameterError(f"{model_file}: unknown parameters {', '.join(unknown)}")
    if scenario is not None:
        scenarios, _ = load_scenarios(scenario_file)
        if scenario not in scenarios:
            raise ParameterError(f"unknown scenario '{scenario}'; known: {', '.join(scenarios)}")
        values.update(_expand_shorthands(copy.deepcopy(scenarios[scenario].get('set', {})),
                                         values))
    if overrides:
        values.update(_expand_shorthands(dict(overrides), values))
    return ModelParameters(values, scenario=scenario)
