"""The parameter specs of the dual-rotor model: every dotted key with its SI unit, allowed range
and whether it may change on a running rig (``PARAMETER_SPECS``), and the check of one value
against its spec. docs/model.md §6.
"""
import math
from dataclasses import dataclass

import numpy as np


class ParameterError(ValueError):
    """A parameter set or a single value that the model refuses."""


class StepSizeWarning(UserWarning):
    """simulation.dt is too coarse for the stiffest contact (docs/faults.md, step-size check)."""


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    unit: str
    low: float
    high: float
    description: str
    integer: bool = False
    runtime: bool = False    # may change on a running rig without a restart
    low_inclusive: bool = True
    choices: tuple = ()      # if set, the only accepted values


def _rotor(name, label):
    return [
        ParameterSpec(f'{name}.mass', 'kg', 0.0, 1e4, f'{label} mass', low_inclusive=False),
        ParameterSpec(f'{name}.diametral_inertia', 'kg m^2', 0.0, 1e3,
                      f'{label} diametral moment of inertia', low_inclusive=False),
        ParameterSpec(f'{name}.polar_inertia', 'kg m^2', 0.0, 1e3,
                      f'{label} polar moment of inertia'),
        ParameterSpec(f'{name}.eccentricity', 'm', 0.0, 1e-3,
                      f'{label} mass eccentricity (unbalance)', runtime=True),
        ParameterSpec(f'{name}.eccentric_angle', 'rad', -2 * math.pi, 2 * math.pi,
                      f'{label} initial eccentric angle'),
    ]


def _pedestal(p):
    return [
        ParameterSpec(f'pedestal_{p}.mass', 'kg', 0.0, 1e3, f'pedestal {p} mass',
                      low_inclusive=False),
        ParameterSpec(f'pedestal_{p}.stiffness', 'N/m', 0.0, 1e10,
                      f'support {p} linear stiffness k', low_inclusive=False, runtime=True),
        ParameterSpec(f'pedestal_{p}.cubic_stiffness', 'N/m^3', 0.0, 1e18,
                      f'support {p} cubic stiffness alpha', runtime=True),
        ParameterSpec(f'pedestal_{p}.damping', 'N s/m', 0.0, 1e6, f'support {p} viscous damping',
                      runtime=True),
    ]


def _defect(b, race):
    ring = race.replace('_race', ' ring')
    return [
        ParameterSpec(f'bearing_{b}.{race}_defect_depth', 'm', 0.0, 1e-4,
                      f'bearing {b} {ring} local defect (spall) depth, 0 = none', runtime=True),
        ParameterSpec(f'bearing_{b}.{race}_defect_width', 'rad', 0.0, 2 * math.pi,
                      f'bearing {b} {ring} defect arc on the race (at most the ball spacing '
                      f'2 pi / n_balls)', low_inclusive=False, runtime=True),
        ParameterSpec(f'bearing_{b}.{race}_defect_angle', 'rad', -2 * math.pi, 2 * math.pi,
                      f'bearing {b} {ring} defect centre on the ring at t = 0 (from +x)',
                      runtime=True),
    ]


def _bearing(b):
    return [
        ParameterSpec(f'bearing_{b}.n_balls', '-', 3, 64, f'bearing {b} number of balls',
                      integer=True),
        ParameterSpec(f'bearing_{b}.inner_race_radius', 'm', 0.0, 1.0,
                      f'bearing {b} inner race radius r_i', low_inclusive=False),
        ParameterSpec(f'bearing_{b}.outer_race_radius', 'm', 0.0, 1.0,
                      f'bearing {b} outer race radius r_o', low_inclusive=False),
        ParameterSpec(f'bearing_{b}.contact_stiffness', 'N/m^1.5', 0.0, 1e13,
                      f'bearing {b} Hertz point-contact stiffness C_b of a ball (n = 3/2)',
                      low_inclusive=False, runtime=True),
        ParameterSpec(f'bearing_{b}.roller_contact_stiffness', 'N/m^(10/9)', 0.0, 1e13,
                      f'bearing {b} line-contact stiffness of a roller (n = 10/9, Palmgren)',
                      low_inclusive=False, runtime=True),
        ParameterSpec(f'bearing_{b}.clearance', 'm', 0.0, 100e-6,
                      f'bearing {b} radial clearance gamma_0', runtime=True),
        ParameterSpec(f'bearing_{b}.contact_exponent', '-', 1.0, 1.5,
                      f'bearing {b} Hertz exponent n: 1.5 (ball) or 10/9 (roller)',
                      choices=(1.5, 10.0 / 9.0)),
        ParameterSpec(f'bearing_{b}.cage_phase', 'rad', -2 * math.pi, 2 * math.pi,
                      f'bearing {b} initial cage angle offset'),
    ] + _defect(b, 'inner_race') + _defect(b, 'outer_race')


RUB_RINGS = {'rub_inner': 'stator ring at the inner-rotor disk',
             'rub_outer': 'stator ring at the outer rotor',
             'rub_shafts': 'contact between the two rotors at the intershaft station'}


def _rub(name):
    where = RUB_RINGS[name]
    return [
        ParameterSpec(f'{name}.clearance', 'm', 0.0, 1e-2,
                      f'{where}: radial clearance from the undeflected axis',
                      low_inclusive=False, runtime=True),
        ParameterSpec(f'{name}.stiffness', 'N/m', 0.0, 1e10,
                      f'{where}: contact stiffness, 0 = off', runtime=True),
        ParameterSpec(f'{name}.friction', '-', 0.0, 1.0,
                      f'{where}: Coulomb friction coefficient', runtime=True),
        ParameterSpec(f'{name}.damping', 'N s/m', 0.0, 1e5,
                      f'{where}: normal contact damping (acts only while in contact)',
                      runtime=True),
        ParameterSpec(f'{name}.radius', 'm', 0.0, 1.0,
                      f'{where}: rotor surface radius at the contact (relative surface speed)',
                      low_inclusive=False, runtime=True),
    ]


def _offsets(p):
    return [ParameterSpec(f'pedestal_{p}.offset_{a}', 'm', -1e-3, 1e-3,
                          f'support {p} rest point moved along {a} (misalignment)', runtime=True)
            for a in ('x', 'y')]


SENSOR_SPECS = [
    ParameterSpec('sensors.probe_noise', 'm', 0.0, 1e-3, 'proximity-probe white noise, rms',
                  runtime=True),
    ParameterSpec('sensors.probe_quantisation', 'm', 0.0, 1e-3,
                  'proximity-probe quantisation step, 0 = none', runtime=True),
    ParameterSpec('sensors.probe_runout', 'm', 0.0, 1e-3,
                  'proximity-probe runout (once-per-turn pattern on the shaft surface)',
                  runtime=True),
    ParameterSpec('sensors.probe_range', 'm', 0.0, 1.0,
                  'proximity-probe linear range (saturation), 0 = unlimited', runtime=True),
    ParameterSpec('sensors.accelerometer_noise', 'm/s^2', 0.0, 1e3,
                  'accelerometer white noise, rms', runtime=True),
    ParameterSpec('sensors.keyphasor_jitter', 's', 0.0, 1e-2, 'keyphasor trigger jitter, rms',
                  runtime=True),
    ParameterSpec('sensors.seed', '-', 0, 2 ** 31 - 1,
                  'seed of the instrument noise (reproducible runs)', integer=True, runtime=True),
]
PARAMETER_SPECS = {s.name: s for s in (
    _rotor('rotor_inner', 'rotor I (inner)') + _rotor('rotor_outer', 'rotor II (outer)')
    + [ParameterSpec(f'layout.l{i}', 'm', 0.0, 10.0, f'lever arm l{i} (docs/model.md §1)')
       for i in range(1, 6)]
    + _pedestal(1) + _pedestal(2) + _pedestal(4)
    + _offsets(1) + _offsets(2) + _offsets(4)
    + _bearing(1) + _bearing(2) + _bearing(3) + _bearing(4)
    + _rub('rub_inner') + _rub('rub_outer') + _rub('rub_shafts')
    + SENSOR_SPECS
    + [
        ParameterSpec('gravity', 'm/s^2', 0.0, 100.0, 'gravitational acceleration (-y)'),
        ParameterSpec('drive.inner_speed', 'rad/s', 0.0, 1e4, 'initial speed of rotor I'),
        ParameterSpec('drive.outer_speed', 'rad/s', 0.0, 1e4, 'initial speed of rotor II'),
        ParameterSpec('drive.outer_direction', '-', -1, 1,
                      'sense of rotation of rotor II: +1 co-rotating with rotor I, '
                      '-1 counter-rotating', integer=True, choices=(1, -1)),
        ParameterSpec('drive.speed_ratio', '-', 0.0, 10.0,
                      'outer/inner speed ratio the outer rotor follows (0: independent)',
                      runtime=True),
        ParameterSpec('drive.max_acceleration', 'rad/s^2', 0.0, 1e5,
                      'largest |d omega/dt| of the speed drive', low_inclusive=False,
                      runtime=True),
        ParameterSpec('drive.max_speed', 'rad/s', 0.0, 1e4, 'largest accepted speed setpoint',
                      low_inclusive=False),
        ParameterSpec('simulation.dt', 's', 0.0, 1e-4, 'fixed RK4 step', low_inclusive=False),
        ParameterSpec('simulation.sample_rate', 'Hz', 0.0, 1e6, 'output sample rate',
                      low_inclusive=False),
        ParameterSpec('simulation.divergence_limit', 'm', 0.0, 1.0,
                      '|displacement| that counts as divergence (tilts: the same at the '
                      'farthest bearing station)',
                      low_inclusive=False, runtime=True),
    ]
)}
SCENARIO_SHORTHANDS = ('support_beta',)


def check_value(name: str, value: object) -> float | int:
    """Validate one value against its spec; returns it as float/int or raises ParameterError."""
    spec = PARAMETER_SPECS.get(name)
    if spec is None:
        raise ParameterError(f"unknown parameter '{name}'")
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"'{name}' must be a number in {spec.unit}, got {value!r}")
    v = float(value)
    rng = f"{'[' if spec.low_inclusive else '('}{spec.low:g}, {spec.high:g}] {spec.unit}"
    if not math.isfinite(v):
        raise ParameterError(f"'{name}' must be finite, got {value!r}; allowed range {rng}")
    if spec.integer and v != int(v):
        raise ParameterError(f"'{name}' must be an integer, got {value!r}; allowed range {rng}")
    if spec.choices and not any(abs(v - c) <= 1e-12 * abs(c) for c in spec.choices):
        allowed = ' or '.join(f'{c:.12g}' for c in spec.choices)
        raise ParameterError(f"'{name}' = {value!r} is not allowed; use {allowed}")
    if spec.choices:
        v = min(spec.choices, key=lambda c: abs(v - c))
    too_low = v < spec.low or (v == spec.low and not spec.low_inclusive)
    if too_low or v > spec.high:
        raise ParameterError(f"'{name}' = {value!r} is outside the allowed range {rng}")
    return int(v) if spec.integer else v
