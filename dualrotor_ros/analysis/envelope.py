"""Envelope (demodulated) spectra with the bearings' kinematic defect frequencies marked.

A local bearing defect makes a short impact each time a ball passes it; each impact rings the
structure at its resonances. Band-passing around those resonances and taking the magnitude of
the analytic signal (Hilbert transform) recovers the impact rate: the envelope spectrum shows
lines at BPF_i, BPF_o, 2 BSF or the cage frequency, with sidebands at the modulating speed
(docs/instruments.md). Kinematic frequencies of all four bearings come from
``model.bearing`` at the recording's speeds and geometry (rig_info), bearing 3 with both
rings turning.

Amplitudes are the envelope's zero-to-peak line amplitudes in the channel's own unit (m/s^2
for accelerometers, m for probes), Hann window, one average over the window unless a
resolution is asked for.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
import scipy.signal as sps

from ..model.bearing import BEARINGS, LINE_LABELS, all_bearing_frequencies
from .errors import AnalysisError
from .spectra import enbw_hz
from dualrotor_ros.contract.units import RAD_PER_TURN, UM_PER_M, rpm_to_rad_s

if TYPE_CHECKING:
    import os

    from matplotlib.figure import Figure

    from .recording import Recording

# A marked line counts as present at this many local floors. The floor is the lower quartile
# of the local envelope spectrum (0.76 sigma for Rayleigh-distributed noise bins; the median
# sits in the sideband forest of a modulated defect): a noise bin exceeds 6 floors = 4.6 sigma
# with probability exp(-4.6^2 / 2) = 3e-5.
PROMINENCE_PRESENT = 6.0
RELATIVE_PRESENT = 0.1       # ... and at this fraction of the strongest line up to 3x the lines
_FLOOR_HALF_WIDTH_HZ = 3.0   # the local floor: lower quartile of the spectrum within +- this
MARKED_LINES = ('bpfi', 'bpfo', 'ball', 'cage')
UNIT_SCALE = {'m': (UM_PER_M, 'µm'), 'm/s^2': (1.0, 'm/s²')}


@dataclass
class Marker:
    """One kinematic line checked against an envelope spectrum."""

    bearing: int
    line: str                 # kinematics.LINES name
    freq_hz: float            # predicted from the geometry and the speeds
    found_hz: float = math.nan
    amplitude: float = math.nan
    floor: float = math.nan
    relative: float = math.nan   # amplitude / the strongest envelope line (EnvelopeSpectrum)

    @property
    def prominence(self) -> float:
        return self.amplitude / self.floor if self.floor > 0 else math.inf   # inf floor: 0

    @property
    def present(self) -> bool:
        """Above the local floor and not negligible against the strongest line (a clean,
        noise-free model has tiny lines everywhere, each of them far above its floor)."""
        return bool(self.prominence >= PROMINENCE_PRESENT and self.relative >= RELATIVE_PRESENT)

    @property
    def label(self) -> str:
        return f'bearing_{self.bearing} {LINE_LABELS[self.line]}'

    def to_dict(self) -> dict:
        return {'bearing': self.bearing, 'line': self.line, 'label': self.label,
                'freq_hz': self.freq_hz, 'found_hz': self.found_hz,
                'amplitude': self.amplitude, 'floor': self.floor,
                'prominence': self.prominence, 'relative': self.relative,
                'present': self.present}


@dataclass
class EnvelopeSpectrum:
    """Envelope spectrum of one channel with the kinematic markers it was checked against."""

    channel: str
    unit: str                          # 'm/s^2' or 'm'
    freq_hz: np.ndarray
    amplitude: np.ndarray              # envelope line amplitude, 0-pk, channel unit
    band_hz: tuple
    resolution_hz: float
    enbw_hz: float
    averages: int
    markers: list = field(default_factory=list)
    speeds_hz: tuple = ()              # (f_I, f_II) signed shaft frequencies used

    def line(self, f_hz: float, search_hz: float | None = None) -> tuple[float, float]:
        """(freq_hz, amplitude) of the largest bin within +-search_hz (default: one ENBW)."""
        half = self.enbw_hz if search_hz is None else search_hz
        sel = np.abs(self.freq_hz - f_hz) <= half
        if not sel.any():
            raise AnalysisError(f'{f_hz:g} Hz is outside the envelope spectrum '
                                f'(0-{self.freq_hz[-1]:g} Hz)')
        i = np.flatnonzero(sel)[np.argmax(self.amplitude[sel])]
        return float(self.freq_hz[i]), float(self.amplitude[i])

    def floor(self, f_hz: float, exclude_hz: float | None = None) -> float:
        """Lower quartile of the amplitudes within +-3 Hz (at least 10 ENBW) of f_hz, the bins
        within +-exclude_hz (default 2 ENBW) left out."""
        ex = 2 * self.enbw_hz if exclude_hz is None else exclude_hz
        d = np.abs(self.freq_hz - f_hz)
        sel = (d <= max(_FLOOR_HALF_WIDTH_HZ, 10 * self.enbw_hz)) & (d > ex) & (self.freq_hz > 0)
        return float(np.percentile(self.amplitude[sel], 25)) if sel.any() else math.nan

    def check(self, marker: Marker) -> Marker:
        """Fill a marker's found line (the largest bin within one bin of it), amplitude and
        local floor. A bin that is not a local maximum lies on the flank of another line: its
        prominence is then reported as 0 (not present)."""
        if not (0 < marker.freq_hz < self.freq_hz[-1]):
            return marker
        marker.found_hz, marker.amplitude = self.line(marker.freq_hz, 1.01 * self.resolution_hz)
        i = int(np.searchsorted(self.freq_hz, marker.found_hz))
        lo, hi = self.amplitude[max(i - 1, 0)], self.amplitude[min(i + 1, len(self.freq_hz) - 1)]
        peak = marker.amplitude >= lo and marker.amplitude >= hi
        marker.floor = self.floor(marker.freq_hz) if peak else math.inf
        marker.relative = marker.amplitude / self.reference if self.reference > 0 else math.inf
        return marker

    @property
    def reference(self) -> float:
        """The strongest envelope line from 2 bins up to top_hz."""
        sel = (self.freq_hz >= 2 * self.resolution_hz) & (self.freq_hz <= self.top_hz)
        return float(np.max(self.amplitude[sel])) if sel.any() else 0.0

    @property
    def top_hz(self) -> float:
        """Upper end of the defect-line range: 3x the highest marker (or 10 bins)."""
        top = max([3 * m.freq_hz for m in self.markers] + [10 * self.resolution_hz])
        return min(top, float(self.freq_hz[-1]))

    def peaks(self, n: int = 5, f_min_hz: float | None = None,
              f_max_hz: float | None = None) -> list[tuple[float, float]]:
        """The n largest local maxima from f_min_hz (default 2 bins) up to f_max_hz (default:
        everything) as (Hz, amplitude)."""
        lo = 2 * self.resolution_hz if f_min_hz is None else f_min_hz
        hi = np.inf if f_max_hz is None else f_max_hz
        idx, _ = sps.find_peaks(np.r_[0.0, self.amplitude, 0.0])
        idx = idx - 1
        idx = idx[(self.freq_hz[idx] >= lo) & (self.freq_hz[idx] <= hi)]
        idx = idx[np.argsort(self.amplitude[idx])[::-1][:n]]
        return [(float(self.freq_hz[i]), float(self.amplitude[i])) for i in idx]

    def label(self) -> str:
        return (f'band {self.band_hz[0]:.4g}-{self.band_hz[1]:.4g} Hz, Δf = '
                f'{self.resolution_hz:.3g} Hz, {self.averages} avg')

    def display(self, value: float) -> str:
        scale, unit = UNIT_SCALE.get(self.unit, (1.0, self.unit))
        return f'{value * scale:.3g} {unit}'

    def to_dict(self) -> dict:
        return {'channel': self.channel, 'unit': self.unit, 'band_hz': list(self.band_hz),
                'resolution_hz': self.resolution_hz, 'enbw_hz': self.enbw_hz,
                'averages': self.averages, 'speeds_hz': list(self.speeds_hz),
                'top_hz': self.top_hz,
                'peaks': [{'freq_hz': f, 'amplitude': a}
                          for f, a in self.peaks(8, f_max_hz=self.top_hz)],
                'markers': [m.to_dict() for m in self.markers]}

    def plot(self, path: str | os.PathLike | None = None, svg: bool = False,
             f_max_hz: float | None = None, title: str = '') -> tuple[Figure, dict]:
        """Figure of the envelope spectrum with every marker drawn; returns (fig, numbers)."""
        from matplotlib.figure import Figure

        from .plots import save
        scale, unit = UNIT_SCALE.get(self.unit, (1.0, self.unit))
        top = min(f_max_hz, self.freq_hz[-1]) if f_max_hz else self.top_hz
        sel = self.freq_hz <= top
        fig = Figure(figsize=(8.0, 4.8), layout='constrained')
        ax = fig.add_subplot()
        ax.plot(self.freq_hz[sel], self.amplitude[sel] * scale, lw=0.8, color='tab:blue')
        colours = {1: 'tab:red', 2: 'tab:orange', 3: 'tab:green', 4: 'tab:purple'}
        styles = {'bpfi': '-', 'bpfo': '--', 'ball': ':', 'cage': '-.', 'bsf': ':', 'vc': '-.'}
        y_top = float(np.max(self.amplitude[sel]) * scale) if sel.any() else 1.0
        for m in self.markers:
            if not 0 < m.freq_hz <= top:
                continue
            ax.axvline(m.freq_hz, color=colours[m.bearing], ls=styles[m.line], lw=0.9,
                       alpha=0.9 if m.present else 0.35,
                       label=f'{m.label} {m.freq_hz:.4g} Hz' + (' ✓' if m.present else ''))
            if m.present:
                ax.annotate(f'{m.label}\n{m.freq_hz:.4g} Hz', (m.freq_hz, y_top), fontsize=7,
                            rotation=90, va='top', ha='right', color=colours[m.bearing])
        ax.set_xlim(0, top)
        ax.set_xlabel('Frequency (Hz)')
        ax.set_ylabel(f'Envelope amplitude ({unit} 0-pk)')
        ax.set_title((title or f'Envelope spectrum {self.channel}') + f'\n{self.label()}',
                     fontsize=10)
        ax.grid(True, lw=0.3)
        if self.markers:
            ax.legend(fontsize=6, ncol=2, loc='upper right')
        save(fig, path, svg)
        return fig, self.to_dict()


def default_band(fs: float, markers_hz: Iterable[float] = ()) -> tuple[float, float]:
    """Band-pass for demodulation: above the defect lines and their first harmonics, below
    the anti-alias region: [max(10 x highest defect line, fs/50), 0.4 fs]."""
    highest = max([f for f in markers_hz if f > 0] or [0.0])
    lo = max(10.0 * highest, fs / 50.0)
    hi = 0.4 * fs
    if lo >= 0.8 * hi:
        lo = 0.25 * hi
    return lo, hi


def band_pass(x: ArrayLike, fs: float, band_hz: tuple[float, float],
              what: str = 'band') -> np.ndarray:
    """x (mean removed) through a 4th-order Butterworth band-pass, zero phase."""
    x = np.asarray(x, dtype=float)
    lo, hi = (float(b) for b in band_hz)
    if not 0 < lo < hi < fs / 2:
        raise AnalysisError(f'{what} {lo:g}-{hi:g} Hz must satisfy 0 < low < high < '
                            f'fs/2 = {fs / 2:g} Hz')
    sos = sps.butter(4, (lo, hi), btype='bandpass', fs=fs, output='sos')
    return sps.sosfiltfilt(sos, x - np.mean(x))


def envelope(x: ArrayLike, fs: float, band_hz: tuple[float, float],
             what: str = 'band') -> np.ndarray:
    """The demodulation: ``band_pass``, then the magnitude of the analytic signal."""
    return np.abs(sps.hilbert(band_pass(x, fs, band_hz, what)))


def envelope_spectrum(x: ArrayLike, fs: float, band_hz: tuple[float, float] | None = None,
                      resolution_hz: float | None = None, channel: str = '', unit: str = 'm/s^2',
                      markers: Iterable[Marker] = (),
                      speeds_hz: Iterable[float] = ()) -> EnvelopeSpectrum:
    """Envelope spectrum of x (channel unit) sampled at fs (Hz).

    band_hz: (low, high) band-pass (4th-order Butterworth, zero phase); default
    ``default_band``. resolution_hz: bin spacing (segments fs/Δf, 50 % overlap, averaged);
    default: the whole window in one segment. markers: Marker objects to check.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or len(x) < 64:
        raise AnalysisError(f'an envelope spectrum of {channel or "a channel"} needs at least '
                            f'64 samples; got {x.size}')
    if not np.all(np.isfinite(x)):
        raise AnalysisError(f'{channel or "the channel"} holds non-finite samples')
    if band_hz is None:
        band_hz = default_band(fs, [m.freq_hz for m in markers])
    lo, hi = (float(b) for b in band_hz)
    env = envelope(x, fs, (lo, hi), what='envelope band')
    n = len(env)
    nperseg = n if resolution_hz is None else int(round(fs / float(resolution_hz)))
    if not 8 <= nperseg <= n:
        raise AnalysisError(
            f'an envelope resolution of {fs / max(nperseg, 1):.3g} Hz needs {nperseg / fs:.4g} s'
            f' of data; the window holds {n / fs:.4g} s (finest possible: {fs / n:.3g} Hz)')
    f, p = sps.welch(env, fs=fs, window='hann', nperseg=nperseg, noverlap=nperseg // 2,
                     detrend='constant', scaling='spectrum')
    amp = np.sqrt(2.0 * p)
    averages = 1 + max(n - nperseg, 0) // (nperseg - nperseg // 2)
    spec = EnvelopeSpectrum(channel, unit, f, amp, (lo, hi), fs / nperseg,
                            enbw_hz('hann', fs, nperseg), averages, list(markers),
                            tuple(speeds_hz))
    for m in spec.markers:
        spec.check(m)
    return spec


def kinematic_markers(params: Mapping[str, float], inner_speed_rad_s: float,
                      outer_speed_rad_s: float,
                      lines: Iterable[str] = MARKED_LINES) -> list[Marker]:
    """Markers for every bearing and line at the given drive speeds (zero lines dropped)."""
    freqs = all_bearing_frequencies(params, inner_speed_rad_s, outer_speed_rad_s)
    out = []
    for b in BEARINGS:
        table = freqs[b].lines()
        for name in lines:
            if table[name] > 0:
                out.append(Marker(b, name, table[name]))
    return out


def recording_speeds(rec: Recording) -> tuple[float, float]:
    """Mean drive speeds (rad/s, magnitudes) of both rotors over the window (keyphasors, else
    joint_states); AnalysisError when a rotor's speed cannot be told."""
    out = []
    for rotor in ('inner', 'outer'):
        t, rpm = rec.speed_rpm(rotor)
        sel = (t >= rec.t_start) & (t <= rec.t_end)
        if sel.any():
            rpm = rpm[sel]
        if len(rpm) == 0:
            raise AnalysisError(f'no {rotor}-rotor speed in the window for the kinematic lines')
        out.append(rpm_to_rad_s(float(np.mean(rpm))))
    return tuple(out)


def recording_envelope(rec: Recording, channel: str, band_hz: tuple[float, float] | None = None,
                       resolution_hz: float | None = None,
                       params: Mapping[str, float] | None = None) -> EnvelopeSpectrum:
    """Envelope spectrum of an accelerometer (m/s^2) or probe (m) of a Recording, with the
    kinematic lines of all four bearings at the recording's mean speeds."""
    if channel in rec.acceleration:
        x, fs, unit = rec.accelerometer(channel), rec.acceleration_fs, 'm/s^2'
    else:
        x, fs, unit = rec.probe(channel), rec.fs, 'm'
    params = params if params is not None else (rec.rig_info or {}).get('parameters')
    markers, speeds_hz = [], ()
    if params:
        w_i, w_o = recording_speeds(rec)
        markers = kinematic_markers(params, w_i, w_o)
        direction = -1.0 if params.get('drive.outer_direction', 1) < 0 else 1.0
        speeds_hz = (w_i / RAD_PER_TURN, direction * w_o / RAD_PER_TURN)
    return envelope_spectrum(x, fs, band_hz, resolution_hz, channel, unit, markers, speeds_hz)
