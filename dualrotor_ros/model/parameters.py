"""The typed, validated parameter set of the dual-rotor model (docs/model.md §6).

Values come from ``config/model.yaml`` with named overlays from ``config/scenarios.yaml``.
Keys are dotted (``bearing_3.clearance``), the same names the ROS node declares as parameters.
Everything is SI. Anything unknown, non-finite or out of range is refused with a
``ParameterError`` naming the key and its allowed range.
"""
import copy
import math
import os
import re
import site
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import yaml

from . import layout as L
from .bearing import BODIES, cage_fractions, contact_stiffness

BETA_REFERENCE_ECCENTRICITY = 50e-6   # m, the e in beta = alpha e^2 / (k + alpha e^2) [P]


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


def config_dir():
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


def check_value(name, value):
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


def cubic_stiffness_from_beta(beta, stiffness):
    """alpha = beta k / ((1 - beta) e^2), docs/model.md §4."""
    if not (0.0 <= beta < 1.0):
        raise ParameterError(f"support_beta = {beta!r} is outside the allowed range [0, 1)")
    return beta * stiffness / ((1.0 - beta) * BETA_REFERENCE_ECCENTRICITY ** 2)


RK4_STABILITY = 2.0 * math.sqrt(2.0)   # |lambda dt| limit of classical RK4 on the imaginary axis
MIN_STEPS_PER_PERIOD = 20               # of the stiffest contact mode, for an accurate RK4 step


def stiffest_contact(values):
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
            worst, where = omega, f'bearing_{b}, about {omega / (2 * math.pi):.0f} Hz'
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
        dt_ns = v['simulation.dt'] * 1e9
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

    def as_dict(self):
        return dict(self._values)

    def with_values(self, **dotted):
        """A new set with some values replaced (dotted names given with '__' for '.')."""
        return self.replace({k.replace('__', '.'): v for k, v in dotted.items()})

    def replace(self, changes):
        values = dict(self._values)
        values.update(_expand_shorthands(changes, values))
        return ModelParameters(values, scenario=self.scenario)

    @property
    def steps_per_sample(self):
        return int(round(1.0 / (self['simulation.dt'] * self['simulation.sample_rate'])))

    def scalar_vector(self):
        """The kernel's parameter vector P (layout.py order)."""
        v = self._values
        P = np.zeros(L.N_P)
        P[L.M_I] = v['rotor_inner.mass']
        P[L.JD_I] = v['rotor_inner.diametral_inertia']
        P[L.JP_I] = v['rotor_inner.polar_inertia']
        P[L.M_II] = v['rotor_outer.mass']
        P[L.JD_II] = v['rotor_outer.diametral_inertia']
        P[L.JP_II] = v['rotor_outer.polar_inertia']
        P[L.E_I] = v['rotor_inner.eccentricity']
        P[L.E_II] = v['rotor_outer.eccentricity']
        P[L.PHI_I] = v['rotor_inner.eccentric_angle']
        P[L.PHI_II] = v['rotor_outer.eccentric_angle']
        for i, idx in enumerate((L.L1, L.L2, L.L3, L.L4, L.L5), start=1):
            P[idx] = v[f'layout.l{i}']
        for p, (im, ik, ia, ic) in {1: (L.M_P1, L.K_P1, L.A_P1, L.C_P1),
                                    2: (L.M_P2, L.K_P2, L.A_P2, L.C_P2),
                                    4: (L.M_P4, L.K_P4, L.A_P4, L.C_P4)}.items():
            P[im] = v[f'pedestal_{p}.mass']
            P[ik] = v[f'pedestal_{p}.stiffness']
            P[ia] = v[f'pedestal_{p}.cubic_stiffness']
            P[ic] = v[f'pedestal_{p}.damping']
        P[L.GRAV] = v['gravity']
        P[L.DIR_II] = v['drive.outer_direction']
        for p, (ix, iy) in {1: (L.OX_P1, L.OY_P1), 2: (L.OX_P2, L.OY_P2),
                            4: (L.OX_P4, L.OY_P4)}.items():
            P[ix] = v[f'pedestal_{p}.offset_x']
            P[iy] = v[f'pedestal_{p}.offset_y']
        for ring, base in (('rub_inner', L.RUB_INNER), ('rub_outer', L.RUB_OUTER),
                           ('rub_shafts', L.RUB_SHAFTS)):
            P[base + L.R_K] = v[f'{ring}.stiffness']
            P[base + L.R_GAP] = v[f'{ring}.clearance']
            P[base + L.R_MU] = v[f'{ring}.friction']
            P[base + L.R_C] = v[f'{ring}.damping']
            P[base + L.R_RADIUS] = v[f'{ring}.radius']
        return P

    def bearing_table(self, freeze_cage=False):
        """The kernel's bearing table B (4 x N_B_COLS).

        Cage speed (r_i w_i + r_o w_o)/(r_i + r_o): bearings 1, 2 have the inner ring on rotor I
        and a fixed outer ring, bearing 4 the inner ring on rotor II, bearing 3 the inner ring on
        rotor I and the outer ring in rotor II (docs/model.md §3). ``freeze_cage`` holds every cage
        at its initial angle (only the energy checks of docs/model.md §8.4 use it).
        """
        B = np.zeros((L.N_BEARINGS, L.N_B_COLS))
        for row, b in enumerate((1, 2, 3, 4)):
            nb = self[f'bearing_{b}.n_balls']
            B[row, L.B_NB] = nb
            B[row, L.B_CB] = self.contact_stiffness(b)
            B[row, L.B_GAMMA] = self[f'bearing_{b}.clearance']
            B[row, L.B_EXP] = self[f'bearing_{b}.contact_exponent']
            B[row, L.B_CAGE0] = self[f'bearing_{b}.cage_phase']
            B[row, L.B_COS_STEP] = math.cos(2 * math.pi / nb)    # ball j+1 from ball j
            B[row, L.B_SIN_STEP] = math.sin(2 * math.pi / nb)
            B[row, L.B_SPACING] = 2 * math.pi / nb
            for race, (depth, half, k, ang0) in (
                    ('inner_race', (L.B_DI_DEPTH, L.B_DI_HALF, L.B_DI_K, L.B_DI_ANG0)),
                    ('outer_race', (L.B_DO_DEPTH, L.B_DO_HALF, L.B_DO_K, L.B_DO_ANG0))):
                width = self[f'bearing_{b}.{race}_defect_width']
                B[row, depth] = self[f'bearing_{b}.{race}_defect_depth']
                B[row, half] = 0.5 * width
                B[row, k] = math.pi / width
                B[row, ang0] = self[f'bearing_{b}.{race}_defect_angle']
            B[row, L.B_DEFECT] = float(B[row, L.B_DI_DEPTH] > 0.0 or B[row, L.B_DO_DEPTH] > 0.0)
            if freeze_cage:
                continue
            B[row, L.B_CAGE_I], B[row, L.B_CAGE_II] = cage_fractions(self, b)
        return B

    def contact_stiffness(self, b):
        """The stiffness of bearing b's force law: ball (N/m^1.5) or roller (N/m^(10/9))."""
        return contact_stiffness(self, b)

    def mass_vector(self):
        v = self._values
        return np.array([
            v['rotor_inner.mass'], v['rotor_inner.mass'],
            v['rotor_inner.diametral_inertia'], v['rotor_inner.diametral_inertia'],
            v['rotor_outer.mass'], v['rotor_outer.mass'],
            v['rotor_outer.diametral_inertia'], v['rotor_outer.diametral_inertia'],
            v['pedestal_1.mass'], v['pedestal_1.mass'], v['pedestal_2.mass'],
            v['pedestal_2.mass'], v['pedestal_4.mass'], v['pedestal_4.mass']])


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


def read_yaml(path):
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


def load_scenarios(path=None):
    path = path or os.path.join(config_dir(), 'scenarios.yaml')
    data = read_yaml(path)
    unknown = set(data) - {'scenarios', 'sweeps'}
    if unknown:
        raise ParameterError(f"{path}: unknown top-level keys {sorted(unknown)}")
    return data.get('scenarios', {}), data.get('sweeps', {})


def scenario_names():
    return list(load_scenarios()[0])


def load_parameters(scenario='S2', overrides=None, model_file=None, scenario_file=None):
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
