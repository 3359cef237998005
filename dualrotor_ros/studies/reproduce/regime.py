"""The paper's regime of Figs 4-6 on real bearing geometry (docs/model.md §7, "The paper's
low-speed regime"): small unbalance, the VC periods the closed-orbit test samples at
(``runs.nonrepeat_ratio``), and the VC and VC/shaft combination lines of the run-up tracked as
shaft orders.

Whether a model has real bearing geometry is read from its forcing
(``sweep.runners.forcing_commensurate``), never from its name.
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np
import scipy.signal as sps

from dualrotor_ros.analysis.orders import OrderSpectrum, order_spectrum, shaft_angle
from dualrotor_ros.contract.units import RAD_PER_TURN, RPM_PER_RAD_S
from dualrotor_ros.model import load_parameters
from dualrotor_ros.model.bearing import bearing_frequencies

from ..sweep.runners import forcing_commensurate
from .data import model_overrides

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from dualrotor_ros.model.parameters import ModelParameters

# Both rotors. 1 µm: the 1X lines (∝ e) fall far below the VC lines, "sufficiently small".
ECCENTRICITY = 1.0e-6                 # m
# Run-up ramp on real geometry: slow enough that 500-3000 r/min holds several order windows
# of TRACK_MAX_REVS turns, the resolution the lines 0.0155 orders off the shaft grid need.
RUNUP_ACCEL = 5.0                     # rad/s^2
TRACK_MIN_REVS, TRACK_MAX_REVS = 32, 512
TRACK_SAMPLES_PER_REV = 32           # order spectra up to order 16 (VC 3 + 2 f_II is 12.5)
# Hann main lobe +-2 bins: a tracked line LOBE_BINS bins from its nearest shaft-harmonic line
# sits past the main lobes and the near side lobes of both.
LOBE_BINS = 6.0
LOW_RPM, HIGH_RPM = 3000.0, 9000.0    # the "low" and "high" speeds of Fig 6's comparison
COMBINATION_K = (1, 2)
SHAFT_PRODUCTS = 3                    # unbalance products left out of the combinations


def real_geometry(params: ModelParameters) -> bool:
    """True when the VC frequencies are not multiples of 1/T_eq (real bearing geometry)."""
    return not forcing_commensurate(params)


def s1_overrides(model: str) -> dict:
    """Overrides of the S1 run of ``model``: on real bearing geometry the paper's regime (both
    eccentricities ECCENTRICITY); on the default geometry the model as it is."""
    over = dict(model_overrides(model))
    if real_geometry(load_parameters('S1', over)):
        over |= {'rotor_inner.eccentricity': ECCENTRICITY,
                 'rotor_outer.eccentricity': ECCENTRICITY}
    return over


def runup_overrides(model: str, accel: float) -> tuple[dict, float]:
    """(overrides on S2, ramp rad/s^2) of the Fig 6 run-up: on real bearing geometry the
    paper's regime (ECCENTRICITY, RUNUP_ACCEL); else the model with the ramp ``accel``."""
    over = dict(model_overrides(model))
    if real_geometry(load_parameters('S2', over)):
        return over | {'rotor_inner.eccentricity': ECCENTRICITY,
                       'rotor_outer.eccentricity': ECCENTRICITY}, RUNUP_ACCEL
    return over, accel


def vc_hz(params: ModelParameters) -> dict[int, float]:
    """{bearing: VC frequency (Hz)} at the parameter set's drive speeds."""
    return {b: bearing_frequencies(params, b, params['drive.inner_speed'],
                                   params['drive.outer_speed']).vc_hz for b in (1, 2, 3, 4)}


# -- Fig 6: VC and combination lines as shaft orders ------------------------------------------
def combination_orders(vc_orders: Mapping[str, float],
                       speed_ratio: float) -> dict[str, tuple[str, float]]:
    """{name: (VC line it belongs to, order of N1)}: each VC line and f_VC ± k f_I,
    f_VC ± k f_II (k in COMBINATION_K), the positive ones, each order once (the VC lines
    always). On commensurate geometry combinations of different VC lines coincide, and some
    fall on the unbalance lines and their low products m f_I + n f_II, |m| + |n| at most
    SHAFT_PRODUCTS (2 f_I - f_II = 0.8 f_I is large at e = 50 µm): those are left out, the
    unbalance response is not a VC combination. f_II = speed_ratio f_I."""
    shaft = [m + n * speed_ratio for m in range(-SHAFT_PRODUCTS, SHAFT_PRODUCTS + 1)
             for n in range(-SHAFT_PRODUCTS, SHAFT_PRODUCTS + 1)
             if 0 < abs(m) + abs(n) <= SHAFT_PRODUCTS]
    out = {}

    def add(name, vc, o, avoid):
        taken = avoid + [v for _, v in out.values()]
        if o > 0 and all(abs(o - v) > 1e-9 * o for v in taken):
            out[name] = (vc, o)
    for vc, o in vc_orders.items():
        add(vc, vc, o, [])
    for vc, o in vc_orders.items():
        for k in COMBINATION_K:
            for rotor, f in (('I', 1.0), ('II', speed_ratio)):
                for sign, s in (('+', 1), ('−', -1)):
                    add(f'{vc} {sign} {k}f{rotor}', vc, o + s * k * f, shaft)
    return out


def shaft_grid(speed_ratio: float) -> float:
    """Spacing (orders of N1) of the lines m f_I + n f_II: 1/q for a ratio p/q."""
    return 1.0 / Fraction(speed_ratio).limit_denominator(100).denominator


def track_revolutions(orders: Sequence[float], speed_ratio: float) -> int:
    """Order-window length (inner turns, a power of 2): LOBE_BINS bins between every tracked
    line and its nearest shaft-harmonic line; lines on that grid (commensurate geometry) only
    need the grid itself resolved."""
    g = shaft_grid(speed_ratio)
    off = [abs(o - g * round(o / g)) for o in orders]
    d = min([v for v in off if v > 1e-6], default=g)
    n = 2 ** math.ceil(math.log2(LOBE_BINS / d))
    return int(min(max(n, TRACK_MIN_REVS), TRACK_MAX_REVS))


def order_tracks(x: np.ndarray, fs: float, kp_inner: np.ndarray, speed_rad_s: np.ndarray,
                 orders: Mapping[str, float], revs: int, upsample: int = 4,
                 samples_per_rev: int = TRACK_SAMPLES_PER_REV) -> dict:
    """Line amplitudes (m, 0-pk) at ``orders`` (of N1) in windows of ``revs`` inner turns,
    half overlapping, along a run-up: {'rpm': centre speed of rotor I (r/min), 'amp':
    {name: (n,)}, 'spectra': [(rpm, OrderSpectrum)]}. x is band-limited upsampled before
    analysis.orders resamples it to shaft angle, so lines near Nyquist keep their amplitude."""
    t = np.arange(len(x)) / fs
    angle = shaft_angle(t, kp_inner)
    turns = angle / RAD_PER_TURN
    starts = np.arange(math.ceil(turns[0]), turns[-1] - revs, revs / 2)
    pad = 64                          # raw samples each side: resample_poly's edge ringing
    rpm, amp, spectra = [], {n: [] for n in orders}, []
    for s in starts:
        i0, i1 = np.searchsorted(turns, [s, s + revs])
        i0 = max(i0 - 1, 0)             # the window spans revs turns, not a hair less
        j0, j1 = max(i0 - pad, 0), min(i1 + pad, len(x) - 1)
        xs = sps.resample_poly(x[j0:j1 + 1] - np.mean(x[i0:i1 + 1]), upsample, 1)
        ts = t[j0] + np.arange(len(xs)) / (fs * upsample)
        keep = (ts >= t[i0]) & (ts <= t[i1])
        sp = order_spectrum(xs[keep], ts[keep], np.interp(ts[keep], t, angle),
                            samples_per_rev=samples_per_rev)
        rpm.append(float(np.mean(speed_rad_s[i0:i1 + 1])) * RPM_PER_RAD_S)
        spectra.append((rpm[-1], sp))
        for n, o in orders.items():
            amp[n].append(line_amplitude(sp, o))
    return {'rpm': np.asarray(rpm), 'amp': {n: np.asarray(a) for n, a in amp.items()},
            'spectra': spectra}


def line_amplitude(sp: OrderSpectrum, order: float) -> float:
    """Amplitude of a line at a known ``order``: the nearest bin over the Hann window's
    response at that offset (sinc(d) / (1 - d^2), d in bins), so a line between bins reads its
    amplitude, not up to 15 % less."""
    k = int(round(order / sp.resolution))
    d = order / sp.resolution - k
    return float(sp.amplitude[k] / (np.sinc(d) / (1 - d ** 2)))


def low_high(rpm: np.ndarray, amp: np.ndarray) -> tuple[float, float]:
    """Median of ``amp`` over the windows below LOW_RPM and above HIGH_RPM (NaN if none)."""
    lo, hi = amp[rpm < LOW_RPM], amp[rpm > HIGH_RPM]
    return (float(np.median(lo)) if len(lo) else math.nan,
            float(np.median(hi)) if len(hi) else math.nan)
