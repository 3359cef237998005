"""Amplitude spectra (half and full) of probe signals, with the window and resolution stated.

Amplitudes come out in µm, zero-to-peak per line (``amplitude_um``) and peak-to-peak
(``amplitude_um_pp`` = 2x, the rig-software convention for shaft displacement). The scaling
divides by the window's coherent gain, so a sine that falls on a bin reads its true amplitude;
use ``window='flattop'`` when lines fall between bins and amplitude accuracy matters more than
resolution.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike
import scipy.signal as sps

from .errors import AnalysisError
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm

if TYPE_CHECKING:
    from .recording import Recording


# Equivalent noise bandwidth in bins; the frequency resolution a window really delivers.
_ENBW_BINS = {'boxcar': 1.0, 'hann': 1.5, 'hamming': 1.363, 'blackman': 1.727,
              'blackmanharris': 2.004, 'flattop': 3.770}


class _Lines:
    """What both spectra share: peak-to-peak view, labels and serialisation."""

    @property
    def amplitude_um_pp(self):
        return 2.0 * self.amplitude_um

    def label(self):
        return (f'{self.window} window, Δf = {self.resolution_hz:.4g} Hz '
                f'(ENBW {self.enbw_hz:.4g} Hz), {self.averages} avg')

    def to_dict(self):
        d = asdict(self)
        d['freq_hz'] = self.freq_hz.tolist()
        d['amplitude_um'] = self.amplitude_um.tolist()
        return d


@dataclass
class Spectrum(_Lines):
    """One-sided amplitude spectrum of a real signal."""

    freq_hz: np.ndarray
    amplitude_um: np.ndarray          # zero-to-peak per line
    window: str
    resolution_hz: float              # bin spacing fs / nperseg
    enbw_hz: float                    # equivalent noise bandwidth
    nperseg: int
    averages: int
    probe: str = ''

    def peaks(self, n: int = 5, min_um: float = 0.0) -> list[tuple[float, float]]:
        """The n largest local maxima as (freq_hz, amplitude_um) sorted by amplitude."""
        idx, _ = sps.find_peaks(np.r_[0.0, self.amplitude_um, 0.0])
        idx = idx - 1
        idx = idx[self.amplitude_um[idx] > min_um]
        idx = idx[np.argsort(self.amplitude_um[idx])[::-1][:n]]
        return [(float(self.freq_hz[i]), float(self.amplitude_um[i])) for i in idx]

    def line(self, f_hz: float, search_hz: float | None = None) -> tuple[float, float]:
        """Amplitude (µm 0-pk) of the largest bin within ±search_hz (default 1 ENBW) of f_hz."""
        half = self.enbw_hz if search_hz is None else search_hz
        sel = np.abs(self.freq_hz - f_hz) <= half
        if not sel.any():
            raise AnalysisError(f'{f_hz:g} Hz is outside the spectrum (0-{self.freq_hz[-1]:g} Hz)')
        i = np.flatnonzero(sel)[np.argmax(self.amplitude_um[sel])]
        return float(self.freq_hz[i]), float(self.amplitude_um[i])


@dataclass
class FullSpectrum(_Lines):
    """Two-sided spectrum of X + jY: positive frequencies = forward whirl (rotation x -> y)."""

    freq_hz: np.ndarray               # ascending, negative = backward
    amplitude_um: np.ndarray          # radius of the circular component at each line
    window: str
    resolution_hz: float
    enbw_hz: float
    nperseg: int
    averages: int
    probes: tuple = ()

    def line(self, f_hz: float, search_hz: float | None = None) -> tuple[float, float]:
        """(freq_hz, amplitude_um) of the largest bin near f_hz (signed: <0 = backward)."""
        half = self.enbw_hz if search_hz is None else search_hz
        sel = np.abs(self.freq_hz - f_hz) <= half
        i = np.flatnonzero(sel)[np.argmax(self.amplitude_um[sel])]
        return float(self.freq_hz[i]), float(self.amplitude_um[i])

    def forward_backward(self, f_hz: float) -> tuple[float, float]:
        """(forward, backward) circle radii in µm at |f_hz|: the orbit's whirl split."""
        return self.line(abs(f_hz))[1], self.line(-abs(f_hz))[1]


def enbw_hz(window: str, fs: float, nperseg: int) -> float:
    """Equivalent noise bandwidth (Hz) of ``window`` over segments of ``nperseg`` samples."""
    return _ENBW_BINS[window] * fs / nperseg


def segment_length(n: int, fs: float, window: str, resolution_hz: float | None,
                   averages: int | None) -> int:
    """nperseg for the asked bin spacing (default: the whole record, one average); a window
    that is not known or a record too short for the spacing is refused in one line."""
    if window not in _ENBW_BINS:
        raise AnalysisError(f"unknown window '{window}'; choose one of {', '.join(_ENBW_BINS)}")
    if resolution_hz is None:
        nperseg = n // max(int(averages), 1) if averages else n
    else:
        nperseg = int(round(fs / float(resolution_hz)))
    if nperseg > n or nperseg < 8:
        need = nperseg / fs
        raise AnalysisError(
            f'a spectrum with Δf = {fs / max(nperseg, 1):.4g} Hz ({window} window) needs '
            f'{need:.4g} s of data per average; the window holds {n / fs:.4g} s '
            f'({n} samples at {fs:g} Hz). Record longer, widen --start/--end, or ask for a '
            f'coarser resolution (finest possible here: {fs / n:.4g} Hz).')
    return nperseg


def _welch(x, fs, window, nperseg, two_sided):
    # scaling='spectrum' divides by (sum w)^2, i.e. by the coherent gain: a line reads its power.
    f, p = sps.welch(x, fs=fs, window=window, nperseg=nperseg, noverlap=nperseg // 2,
                     detrend='constant', scaling='spectrum', return_onesided=not two_sided)
    averages = 1 + max(len(x) - nperseg, 0) // (nperseg - nperseg // 2)
    return f, p, averages


def amplitude_spectrum(x: ArrayLike, fs: float, window: str = 'hann',
                       resolution_hz: float | None = None, averages: int | None = None,
                       probe: str = '') -> Spectrum:
    """One-sided amplitude spectrum of ``x`` (m) in µm; DC removed.

    resolution_hz fixes the bin spacing (segment length fs/Δf, 50 % overlap, power-averaged);
    without it one segment spans the record (or ``averages`` equal segments).
    """
    x = np.asarray(x, dtype=float)
    nperseg = segment_length(len(x), fs, window, resolution_hz, averages)
    f, p, navg = _welch(x, fs, window, nperseg, two_sided=False)
    amp = np.sqrt(p)
    amp[1:] *= np.sqrt(2.0)           # one-sided power holds rms^2; peak = rms * sqrt(2)
    if nperseg % 2 == 0:
        amp[-1] /= np.sqrt(2.0)       # Nyquist bin is not doubled by welch
    return Spectrum(f, amp * UM, window, fs / nperseg, enbw_hz(window, fs, nperseg),
                    nperseg, navg, probe)


def full_spectrum(x: ArrayLike, y: ArrayLike, fs: float, window: str = 'hann',
                  resolution_hz: float | None = None, averages: int | None = None,
                  probes: tuple[str, ...] = ()) -> FullSpectrum:
    """Full spectrum from the complex signal x + jy (m): forward lines at +f, backward at -f.

    With x horizontal and y vertical up, both rotors turn from x towards y (about +z), so
    positive frequencies are forward precession. Each line's amplitude is the radius (µm) of
    its circular component; an ellipse of forward radius a and backward radius b has semi-axes
    a + b and |a - b|.
    """
    z = np.asarray(x, dtype=float) + 1j * np.asarray(y, dtype=float)
    nperseg = segment_length(len(z), fs, window, resolution_hz, averages)
    f, p, navg = _welch(z, fs, window, nperseg, two_sided=True)
    order = np.argsort(f)
    return FullSpectrum(f[order], np.sqrt(p[order]) * UM, window, fs / nperseg,
                        enbw_hz(window, fs, nperseg), nperseg, navg, tuple(probes))


def recording_spectrum(rec: Recording, probe: str, **kw: Any) -> Spectrum:
    return amplitude_spectrum(rec.probe(probe), rec.fs, probe=probe, **kw)


def recording_full_spectrum(rec: Recording, x_probe: str, y_probe: str,
                            **kw: Any) -> FullSpectrum:
    return full_spectrum(rec.probe(x_probe), rec.probe(y_probe), rec.fs,
                         probes=(x_probe, y_probe), **kw)
