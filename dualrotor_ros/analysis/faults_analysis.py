"""Fault signatures beside the ground truth: whirl split (rub), 1X/2X vector change across a
step, and the recorded fault state (the ``faults`` topic) as text.

- ``whirl_split``: forward and backward circle radii of the full spectrum (X + jY) at the
  orders a rub shows (1/3 X, 1/2 X, 1X, 2X, 3X) and the backward/forward ratio of the whole
  band. A touched stator ring with friction drives backward whirl.
- ``vector_change``: 1X and 2X vectors (keyphasor-referenced, Bently Nevada convention:
  µm pp, phase lag) averaged over whole revolutions before and after a fault change, and the
  change vector after - before (what the fault added: for an unbalance step in the linear
  regime, the response to the added unbalance).
- ``ground_truth_lines``: what the rig recorded as changed, and when, for printing.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .errors import AnalysisError
from .spectra import full_spectrum
from .vectors import revolution_fit
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm
from dualrotor_ros.contract.units import S_PER_NS, rpm_to_hz

if TYPE_CHECKING:
    import os

    from matplotlib.figure import Figure

    from .recording import Recording

WHIRL_ORDERS = (1 / 3, 1 / 2, 1.0, 2.0, 3.0)
_ORDER_LABEL = {1 / 3: '1/3X', 1 / 2: '1/2X', 1.0: '1X', 2.0: '2X', 3.0: '3X'}


def _vec_text(c):
    return f'{2 * abs(c) * UM:.3g} µm pp ∠{math.degrees(-np.angle(c)) % 360:.0f}°'


# ------------------------------------------------------------------------------------------------
# Whirl split (full spectrum)


@dataclass
class WhirlSplit:
    """Forward/backward whirl of one X/Y probe pair (radii in µm of the circular parts)."""

    pair: tuple
    shaft_hz: float
    orders: tuple
    forward_um: np.ndarray
    backward_um: np.ndarray
    band_backward_ratio: float      # rms of the backward half / rms of the forward half
    band_hz: tuple
    resolution_hz: float
    spectrum: object = None         # the spectra.FullSpectrum it came from

    @property
    def backward_ratio_1x(self) -> float:
        i = self.orders.index(1.0)
        return self.backward_um[i] / self.forward_um[i] if self.forward_um[i] > 0 else math.inf

    def text(self) -> str:
        parts = [f'{_ORDER_LABEL.get(o, f"{o:g}X")} {f:.3g}/{b:.3g}'
                 for o, f, b in zip(self.orders, self.forward_um, self.backward_um)]
        return (f'whirl {self.pair[0][:-2]}: forward/backward µm at ' + ', '.join(parts)
                + f'; backward/forward 1X {self.backward_ratio_1x:.3g}, band '
                f'{self.band_hz[0]:.3g}-{self.band_hz[1]:.4g} Hz {self.band_backward_ratio:.3g}')

    def to_dict(self) -> dict:
        return {'pair': list(self.pair), 'shaft_hz': self.shaft_hz,
                'orders': list(self.orders), 'forward_um': self.forward_um.tolist(),
                'backward_um': self.backward_um.tolist(),
                'backward_ratio_1x': self.backward_ratio_1x,
                'band_backward_ratio': self.band_backward_ratio, 'band_hz': list(self.band_hz),
                'resolution_hz': self.resolution_hz}

    def plot(self, path: str | os.PathLike | None = None, svg: bool = False,
             title: str = '') -> tuple[Figure, dict]:
        from matplotlib.figure import Figure

        from .plots import save
        fig = Figure(figsize=(8.0, 4.8), layout='constrained')
        ax, bx = fig.subplots(1, 2, width_ratios=(2, 1))
        s = self.spectrum
        if s is not None:
            top = 3.5 * self.shaft_hz
            sel = np.abs(s.freq_hz) <= top
            ax.plot(s.freq_hz[sel], s.amplitude_um[sel], lw=0.8, color='tab:blue')
            ax.axvline(0, color='0.5', lw=0.5)
            for o in self.orders:
                for sign in (1, -1):
                    ax.axvline(sign * o * self.shaft_hz, color='tab:red' if sign < 0 else
                               'tab:green', lw=0.5, ls=':')
            ax.set_xlabel('Frequency (Hz): + forward, - backward')
            ax.set_ylabel('Circle radius (µm)')
            ax.grid(True, lw=0.3)
            ax.set_title(title or f'Full spectrum {self.pair[0][:-2]}', fontsize=10)
        x = np.arange(len(self.orders))
        bx.bar(x - 0.2, self.forward_um, 0.4, label='forward', color='tab:green')
        bx.bar(x + 0.2, self.backward_um, 0.4, label='backward', color='tab:red')
        bx.set_xticks(x, [_ORDER_LABEL.get(o, f'{o:g}X') for o in self.orders])
        bx.set_ylabel('µm')
        bx.set_title(f'backward/forward 1X {self.backward_ratio_1x:.3g}\n'
                     f'band {self.band_backward_ratio:.3g}', fontsize=9)
        bx.legend(fontsize=7)
        save(fig, path, svg)
        return fig, self.to_dict()


def whirl_split(x: ArrayLike, y: ArrayLike, fs: float, shaft_hz: float,
                pair: tuple[str, str] = ('x', 'y'), resolution_hz: float | None = None,
                f_max_hz: float | None = None) -> WhirlSplit:
    """Whirl split of probe signals x, y (m) at a shaft frequency shaft_hz (Hz)."""
    if not shaft_hz > 0:
        raise AnalysisError('a whirl split needs a turning shaft (keyphasor speed > 0)')
    s = full_spectrum(x, y, fs, window='hann', resolution_hz=resolution_hz, probes=pair)
    half = s.enbw_hz + s.resolution_hz
    fwd, bwd = [], []
    for o in WHIRL_ORDERS:
        f = o * shaft_hz
        fwd.append(s.line(f, half)[1])
        bwd.append(s.line(-f, half)[1])
    top = f_max_hz or min(10.0 * shaft_hz, fs / 2)
    lo = max(2 * s.enbw_hz, 0.2 * shaft_hz)
    band_f = (s.freq_hz >= lo) & (s.freq_hz <= top)
    band_b = (s.freq_hz <= -lo) & (s.freq_hz >= -top)
    pf = np.sum(s.amplitude_um[band_f] ** 2)
    pb = np.sum(s.amplitude_um[band_b] ** 2)
    ratio = math.sqrt(pb / pf) if pf > 0 else math.inf
    return WhirlSplit(tuple(pair), shaft_hz, WHIRL_ORDERS, np.array(fwd), np.array(bwd),
                      ratio, (lo, top), s.resolution_hz, s)


def recording_whirl(rec: Recording, x_probe: str, y_probe: str, rotor: str = 'inner',
                    **kw: Any) -> WhirlSplit:
    t, rpm = rec.speed_rpm(rotor)
    sel = (t >= rec.t_start) & (t <= rec.t_end)
    shaft_hz = rpm_to_hz(float(np.mean(rpm[sel] if sel.any() else rpm)))
    return whirl_split(rec.probe(x_probe), rec.probe(y_probe), rec.fs, shaft_hz,
                       (x_probe, y_probe), **kw)


# ------------------------------------------------------------------------------------------------
# Vector change across a step


@dataclass
class VectorChange:
    """1X and 2X vectors of one probe before and after a step at t_step_s (recording time)."""

    probe: str
    rotor: str
    t_step_s: float
    before_s: tuple                 # (start, end) of the revolutions averaged before
    after_s: tuple
    orders: tuple
    before: np.ndarray              # complex (m), x_n = Re(C exp(j n theta))
    after: np.ndarray
    revolutions: tuple              # (before, after) counts
    cause: str = ''

    @property
    def change(self) -> np.ndarray:
        return self.after - self.before

    def text(self) -> str:
        rows = []
        for i, o in enumerate(self.orders):
            rows.append(f'{o}X {_vec_text(self.before[i])} -> {_vec_text(self.after[i])} '
                        f'(change {_vec_text(self.change[i])})')
        return (f'vector change {self.probe} at {self.t_step_s:.4g} s'
                + (f' ({self.cause})' if self.cause else '') + ': ' + '; '.join(rows))

    def to_dict(self) -> dict:
        def vec(c):
            return {'amplitude_um_pp': 2 * abs(c) * UM,
                    'phase_lag_deg': math.degrees(-np.angle(c)) % 360,
                    're_m': float(c.real), 'im_m': float(c.imag)}
        return {'probe': self.probe, 'rotor': self.rotor, 't_step_s': self.t_step_s,
                'before_s': list(self.before_s), 'after_s': list(self.after_s),
                'revolutions': list(self.revolutions), 'cause': self.cause,
                'orders': {f'{o}X': {'before': vec(b), 'after': vec(a), 'change': vec(a - b)}
                           for o, b, a in zip(self.orders, self.before, self.after)}}

    def plot(self, path: str | os.PathLike | None = None, svg: bool = False,
             title: str = '') -> tuple[Figure, dict]:
        """Polar view (phase lag clockwise from the top as in rig software) of the vectors."""
        from matplotlib.figure import Figure

        from .plots import save
        fig = Figure(figsize=(4.0 * len(self.orders), 4.4), layout='constrained')
        for i, o in enumerate(self.orders):
            ax = fig.add_subplot(1, len(self.orders), i + 1, projection='polar')
            ax.set_theta_zero_location('N')
            ax.set_theta_direction(-1)          # lag grows clockwise
            for c, colour, name in ((self.before[i], 'tab:blue', 'before'),
                                    (self.after[i], 'tab:red', 'after'),
                                    (self.change[i], 'tab:green', 'change')):
                lag = -np.angle(c)
                ax.annotate('', xy=(lag, 2 * abs(c) * UM), xytext=(0, 0),
                            arrowprops=dict(arrowstyle='->', color=colour, lw=1.5))
                ax.plot([lag], [2 * abs(c) * UM], 'o', color=colour, ms=3, label=name)
            ax.set_title(f'{o}X (µm pp, lag)', fontsize=9)
            ax.legend(fontsize=7, loc='lower right')
        fig.suptitle(title or f'{self.probe}: step at {self.t_step_s:.4g} s', fontsize=10)
        save(fig, path, svg)
        return fig, self.to_dict()


def vector_change(t: ArrayLike, x: ArrayLike, kp: ArrayLike, t_step_s: float, revs: int = 8,
                  settle_revs: int = 2, orders: tuple[int, ...] = (1, 2), probe: str = '',
                  rotor: str = 'inner', cause: str = '') -> VectorChange:
    """Vectors over ``revs`` whole revolutions ending at the step and over ``revs`` starting
    ``settle_revs`` revolutions after it (the transient left out)."""
    kp = np.asarray(kp, dtype=float)
    t = np.asarray(t, dtype=float)
    kp = kp[(kp >= t[0]) & (kp <= t[-1])]
    i_step = int(np.searchsorted(kp, t_step_s))        # first keyphasor at or after the step
    before = kp[max(i_step - revs - 1, 0):i_step]       # edges of whole turns before the step
    after = kp[i_step + settle_revs:i_step + settle_revs + revs + 1]
    if len(before) < 3 or len(after) < 3:
        raise AnalysisError(
            f'a vector change at {t_step_s:.4g} s needs at least 2 whole revolutions before it '
            f'and 2 after {settle_revs} settling ones inside the window; found '
            f'{max(len(before) - 1, 0)} and {max(len(after) - 1, 0)}')
    out = []
    for edges in (before, after):
        sel = (t >= edges[0]) & (t < edges[-1] + 0.5 * (t[1] - t[0]))
        _, _, coef, _ = revolution_fit(t[sel], x[sel], edges, orders=orders)
        out.append(np.mean(coef, axis=0))
    return VectorChange(probe, rotor, float(t_step_s), (float(before[0]), float(before[-1])),
                        (float(after[0]), float(after[-1])), tuple(orders), out[0], out[1],
                        (len(before) - 1, len(after) - 1), cause)


def recording_vector_change(rec: Recording, probe: str, t_step_s: float, rotor: str = 'inner',
                            **kw: Any) -> VectorChange:
    kp = rec.keyphasor(rotor, minimum=6, why='a vector change across a step')
    return vector_change(rec.time(), rec.probe(probe), kp, t_step_s, probe=probe, rotor=rotor,
                         **kw)


# ------------------------------------------------------------------------------------------------
# Ground truth


@dataclass
class GroundTruth:
    """The last recorded fault state and every change, times in recording seconds too."""

    state: dict = field(default_factory=dict)
    active: list = field(default_factory=list)
    changes: list = field(default_factory=list)   # dicts with time_s (sim) and t_rec_s
    scenario: str = None

    def steps(self) -> list[tuple[float, str]]:
        """[(t_rec_s, 'param old -> new, ...')] grouped by change time."""
        groups = {}
        for c in self.changes:
            groups.setdefault(c['t_rec_s'], []).append(
                f"{c['parameter']} {c['previous']:.4g} -> {c['new']:.4g}")
        return sorted((t, ', '.join(v)) for t, v in groups.items())

    def lines(self, limit: int = 12) -> list[str]:
        out = [f"  ground truth ({self.scenario or 'scenario ?'}): active: "
               + ('; '.join(self.active) if self.active else 'none (healthy, ideal instruments)')]
        steps = self.steps()
        for t, what in steps[:limit]:
            out.append(f'    t = {t:.4g} s (recording): {what}')
        if len(steps) > limit:
            out.append(f'    ... {len(steps) - limit} more change time(s) in summary.json')
        return out

    def to_dict(self) -> dict:
        return {'scenario': self.scenario, 'active': list(self.active),
                'state': dict(self.state), 'changes': list(self.changes)}


CHANGE_KEYS = ('time_s', 'parameter', 'previous', 'new')   # a FaultLog change entry


def _number(value):
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(value))


def _check_change(i, c):
    """One entry of the faults topic's changes list, as FaultLog writes it, or AnalysisError."""
    where = f"faults topic: changes[{i}]"
    if not isinstance(c, dict):
        raise AnalysisError(f'{where} is not a mapping (got {type(c).__name__})')
    missing = [k for k in CHANGE_KEYS if k not in c]
    if missing:
        raise AnalysisError(f"{where} lacks {', '.join(missing)} (an entry holds "
                            f"{', '.join(CHANGE_KEYS)})")
    bad = [k for k in ('time_s', 'previous', 'new') if not _number(c[k])]
    if bad or not isinstance(c['parameter'], str):
        raise AnalysisError(f"{where}: {', '.join(bad) or 'parameter'} must be "
                            f"{'a finite number' if bad else 'a name'}, got {c}")


def ground_truth(rec: Recording) -> GroundTruth | None:
    """GroundTruth from a Recording's ``faults`` messages (None when none were recorded)."""
    if not rec.faults:
        return None
    data = rec.faults[-1][1] or {}
    t0_s = rec.t0_ns * S_PER_NS
    changes = []
    for i, c in enumerate(data.get('changes', []) or []):
        _check_change(i, c)
        changes.append(dict(c, t_rec_s=float(c['time_s']) - t0_s))
    return GroundTruth(dict(data.get('state', {}) or {}), list(data.get('active', []) or []),
                       changes, data.get('scenario'))
