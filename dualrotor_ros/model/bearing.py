"""One rolling-element bearing of the model, in one place (docs/model.md §3, docs/faults.md).

Which bodies a bearing joins and which carry its rings (``BODIES``, ``RINGS``), how fast its cage
turns (``cage_rate``, the one rolling law; ``cage_fractions`` and ``bearing_frequencies`` use
it), which stiffness its contact law takes (``contact_stiffness``), the element law in NumPy form
(``element_force``, ``element_stiffness``: the reference model and the linearisation use it; the
C kernel has its own form in csrc/contact.h, and the tests hold the two against each other) and
its kinematic defect frequencies.

Kinematic frequencies of the four ball bearings with both rings turning:

The model's rolling law (zero contact angle, no slip): a ball touches the inner race at radius
r_i and the outer race at r_o, so the cage turns at f_c = (r_i f_i + r_o f_o) / (r_i + r_o)
with f_i, f_o the signed ring speeds (Hz). Ball diameter D = r_o - r_i, pitch diameter
d_m = r_i + r_o. A point defect on a ring is passed by N_b balls per revolution of the cage
relative to that ring:

- BPF_i = N_b |f_i - f_c|     (inner-race defect)
- BPF_o = N_b |f_o - f_c|     (outer-race defect)
- BSF = (d_m / (2 D)) (1 - (D / d_m)^2) |f_i - f_o|   (ball spin); a ball defect strikes both
  races: 2 BSF
- VC = N_b |f_c|: the balls pass a load fixed in space (gravity; for bearings 1, 2, 4 = BPF_o)

Rings: bearings 1 and 2 have the inner ring on rotor I and a fixed outer ring, bearing 4 the
inner ring on rotor II, bearing 3 (intershaft) the inner ring on rotor I and the outer ring in
rotor II. Speeds are the drive's magnitudes (rad/s); ``drive.outer_direction`` = -1 makes
rotor II turn the other way (counter-rotation), which changes bearing 3 entirely.

An inner-race defect of a ring loaded from a fixed direction is amplitude-modulated at that
ring's speed (sidebands BPF_i +- k f_i); likewise an outer-race defect on a turning outer ring
(bearing 3) at f_o, and a ball defect at the cage speed.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dualrotor_ros.contract.units import RAD_PER_TURN

BEARINGS = (1, 2, 3, 4)
# (inner ring, outer ring) carriers: 'I', 'II' or None (fixed in space).
RINGS = {1: ('I', None), 2: ('I', None), 3: ('I', 'II'), 4: ('II', None)}
# (body of the inner ring, body of the outer ring), by parameter prefix.
BODIES = {1: ('rotor_inner', 'pedestal_1'), 2: ('rotor_inner', 'pedestal_2'),
          3: ('rotor_inner', 'rotor_outer'), 4: ('rotor_outer', 'pedestal_4')}
BALL_EXPONENT = 1.5          # Hertz point contact; 10/9 is the roller's line contact
# A crowned roller touches as a point before its contact spreads over the roller length: below
# this deflection (m) the 10/9 law is continued by u [16/9 x^1.5 - 7/9 x^2], x = d / d0, which
# meets it with value and slope at d0 and keeps the curvature integrable at first contact.
# csrc/contact.h has the same number (kernels.py refuses a library with another).
ROLLER_POINT_DEFLECTION = 0.1e-6


if TYPE_CHECKING:
    from .parameters import ModelParameters

    # A validated set, or the plain {name: value} of a recording's rig_info.
    Params = ModelParameters | Mapping[str, float]


def contact_stiffness(params: Params, b: int) -> float:
    """The stiffness of bearing b's contact law: ball (N/m^1.5) or roller (N/m^(10/9))."""
    if params[f'bearing_{b}.contact_exponent'] == BALL_EXPONENT:
        return params[f'bearing_{b}.contact_stiffness']
    return params[f'bearing_{b}.roller_contact_stiffness']


def cage_rate(params: Params, b: int, rate_I: float, rate_II: float) -> float:
    """The model's rolling law, the one place it is written: bearing b's cage turns at
    (r_i w_inner ring + r_o w_outer ring) / (r_i + r_o), each ring at the signed rate of the
    rotor carrying it (rate_I, rate_II: any unit, the cage's comes out in it) or 0 if fixed."""
    ri = params[f'bearing_{b}.inner_race_radius']
    ro = params[f'bearing_{b}.outer_race_radius']
    rate = {'I': rate_I, 'II': rate_II, None: 0.0}
    inner, outer = RINGS[b]
    return (ri * rate[inner] + ro * rate[outer]) / (ri + ro)


def cage_fractions(params: Params, b: int) -> tuple[float, float]:
    """(k_I, k_II) with d(cage angle) = k_I dPhi_I + k_II dPhi_II, Phi the rotor angles as the
    drive turns them (magnitudes): ``cage_rate`` per unit rate of each rotor, rotor II's with
    the sign of ``drive.outer_direction``."""
    return (cage_rate(params, b, 1.0, 0.0),
            _param(params, 'drive.outer_direction', 1) * cage_rate(params, b, 0.0, 1.0))


def element_force(cb: float, n: float, d: float | np.ndarray) -> float | np.ndarray:
    """Element force C d^n (ball) or the roller's 10/9 law continued below d0, for d >= 0."""
    if n == BALL_EXPONENT:
        return cb * d ** 1.5
    d0 = ROLLER_POINT_DEFLECTION
    x = np.minimum(d / d0, 1.0)
    point = cb * d0 ** (10 / 9) * x * (16 / 9 * np.sqrt(x) - 7 / 9 * x)
    return np.where(d < d0, point, cb * d ** (10 / 9))


def element_stiffness(cb: float, n: float, d: float | np.ndarray) -> float | np.ndarray:
    """d(force)/d(deflection) of one element, d >= 0 (0 out of contact)."""
    if n == BALL_EXPONENT:
        return 1.5 * cb * np.sqrt(d)
    d0 = ROLLER_POINT_DEFLECTION
    x = np.minimum(d / d0, 1.0)
    point = cb * d0 ** (1 / 9) * (24 / 9 * np.sqrt(x) - 14 / 9 * x)
    return np.where(d < d0, point, 10 / 9 * cb * np.maximum(d, d0) ** (1 / 9))


LINES = ('cage', 'bpfi', 'bpfo', 'bsf', 'ball', 'vc')
LINE_LABELS = {'cage': 'FTF (cage)', 'bpfi': 'BPFI', 'bpfo': 'BPFO', 'bsf': 'BSF',
               'ball': '2 BSF (ball defect)', 'vc': 'VC'}


@dataclass(frozen=True)
class BearingFrequencies:
    """Kinematic frequencies of one bearing (Hz; ring and cage speeds signed, lines >= 0)."""

    bearing: int
    n_balls: int
    inner_ring_hz: float
    outer_ring_hz: float
    cage_hz: float
    bpfi_hz: float
    bpfo_hz: float
    bsf_hz: float
    vc_hz: float

    @property
    def ball_hz(self) -> float:
        """A ball defect strikes inner and outer race once each per spin turn: 2 BSF."""
        return 2.0 * self.bsf_hz

    def lines(self) -> dict[str, float]:
        """{line name: Hz} for the defect and cage lines (LINES order)."""
        return {'cage': abs(self.cage_hz), 'bpfi': self.bpfi_hz, 'bpfo': self.bpfo_hz,
                'bsf': self.bsf_hz, 'ball': self.ball_hz, 'vc': self.vc_hz}

    def modulation_hz(self, line: str) -> float:
        """The speed that amplitude-modulates a defect's impacts (sideband spacing), Hz."""
        return {'bpfi': abs(self.inner_ring_hz), 'bpfo': abs(self.outer_ring_hz),
                'ball': abs(self.cage_hz), 'bsf': abs(self.cage_hz)}.get(line, 0.0)

    def as_dict(self) -> dict[str, float]:
        d = {'bearing': self.bearing, 'n_balls': self.n_balls,
             'inner_ring_hz': self.inner_ring_hz, 'outer_ring_hz': self.outer_ring_hz}
        d.update({f'{k}_hz': v for k, v in self.lines().items()})
        d['cage_hz'] = self.cage_hz
        return d


def _param(params, name, default):
    try:
        return params[name]
    except KeyError:      # a parameter set from before counter-rotation existed
        return default


def rotor_frequencies(params: Params, inner_speed_rad_s: float,
                      outer_speed_rad_s: float) -> tuple[float, float]:
    """Signed shaft frequencies (Hz) of rotors I and II; rotor II's sign from the direction."""
    direction = _param(params, 'drive.outer_direction', 1)
    sign = -1.0 if direction < 0 else 1.0
    return (inner_speed_rad_s / RAD_PER_TURN, sign * outer_speed_rad_s / RAD_PER_TURN)


def bearing_frequencies(params: Params, bearing: int, inner_speed_rad_s: float,
                        outer_speed_rad_s: float) -> BearingFrequencies:
    """BearingFrequencies of ``bearing`` (1..4) at the given drive speeds (rad/s)."""
    if bearing not in RINGS:
        raise ValueError(f'bearing must be one of {BEARINGS}, got {bearing!r}')
    f_rotor = dict(zip(('I', 'II'), rotor_frequencies(params, inner_speed_rad_s,
                                                      outer_speed_rad_s)))
    carrier_i, carrier_o = RINGS[bearing]
    f_i = f_rotor[carrier_i]
    f_o = f_rotor[carrier_o] if carrier_o else 0.0
    nb = int(params[f'bearing_{bearing}.n_balls'])
    ri = params[f'bearing_{bearing}.inner_race_radius']
    ro = params[f'bearing_{bearing}.outer_race_radius']
    d_ball, d_m = ro - ri, ri + ro
    f_c = cage_rate(params, bearing, f_rotor['I'], f_rotor['II'])
    bsf = (d_m / (2 * d_ball)) * (1 - (d_ball / d_m) ** 2) * abs(f_i - f_o)
    return BearingFrequencies(bearing, nb, f_i, f_o, f_c, nb * abs(f_i - f_c),
                              nb * abs(f_o - f_c), bsf, nb * abs(f_c))


def all_bearing_frequencies(params: Params, inner_speed_rad_s: float,
                            outer_speed_rad_s: float) -> dict[int, BearingFrequencies]:
    """{bearing: BearingFrequencies} for the four bearings."""
    return {b: bearing_frequencies(params, b, inner_speed_rad_s, outer_speed_rad_s)
            for b in BEARINGS}
