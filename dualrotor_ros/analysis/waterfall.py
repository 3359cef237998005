"""Cascade (waterfall) of amplitude spectra against speed for run-ups and coast-downs."""
from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
import scipy.signal as sps

from .errors import AnalysisError
from .spectra import enbw_hz, segment_length
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm
from dualrotor_ros.contract.units import rpm_to_hz

if TYPE_CHECKING:
    from .recording import Recording


@dataclass
class Waterfall:
    """Spectra of successive segments; amplitude_um[i] is the 0-pk spectrum of segment i."""

    freq_hz: np.ndarray
    t_s: np.ndarray                   # segment centres
    speed_rpm: np.ndarray             # speed of the reference rotor at each centre
    amplitude_um: np.ndarray          # (n_segments, n_freq), zero-to-peak
    window: str
    resolution_hz: float
    enbw_hz: float
    probe: str = ''
    rotor: str = 'inner'

    @property
    def amplitude_um_pp(self) -> np.ndarray:
        return 2.0 * self.amplitude_um

    def ridge(self, f_min_hz: float = 0.0) -> np.ndarray:
        """Frequency of the largest line of each segment above f_min_hz."""
        sel = self.freq_hz >= f_min_hz
        return self.freq_hz[sel][np.argmax(self.amplitude_um[:, sel], axis=1)]

    def order_track(self, order: float = 1.0) -> np.ndarray:
        """Amplitude (µm 0-pk) along the order line f = order * speed / 60 (nearest bin)."""
        f = order * rpm_to_hz(self.speed_rpm)
        idx = np.clip(np.round(f / self.resolution_hz).astype(int), 0, len(self.freq_hz) - 1)
        return self.amplitude_um[np.arange(len(idx)), idx]

    def label(self) -> str:
        return f'{self.window} window, Δf = {self.resolution_hz:.4g} Hz'

    def to_dict(self) -> dict:
        return {'probe': self.probe, 'rotor': self.rotor, 'window': self.window,
                'resolution_hz': self.resolution_hz, 'enbw_hz': self.enbw_hz,
                'freq_hz': self.freq_hz.tolist(), 't_s': self.t_s.tolist(),
                'speed_rpm': self.speed_rpm.tolist(), 'amplitude_um': self.amplitude_um.tolist()}


def waterfall(x: ArrayLike, fs: float, speed_rpm_of_t: Callable[[np.ndarray], ArrayLike],
              resolution_hz: float | None = None, window: str = 'hann', overlap: float = 0.5,
              t_start: float = 0.0, probe: str = '', rotor: str = 'inner',
              max_segments: int = 200) -> Waterfall:
    """Cascade of x (m): segments of fs/Δf samples, speed at each centre from speed_rpm_of_t.

    Default resolution gives about 40 segments. Amplitudes use the coherent-gain scaling of
    spectra.amplitude_spectrum, so a steady line reads its 0-pk amplitude.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    if resolution_hz is None:
        resolution_hz = fs / max(n // 20, 8)
    nperseg = segment_length(n, fs, window, resolution_hz, None)
    noverlap = int(nperseg * overlap)
    if n < 2 * nperseg - noverlap:
        raise AnalysisError(
            f'a waterfall with Δf = {fs / nperseg:.4g} Hz needs at least two segments, i.e. '
            f'{(2 * nperseg - noverlap) / fs:.4g} s; the window holds {n / fs:.4g} s. '
            'Ask for a coarser --resolution or a longer window.')
    step = nperseg - noverlap
    nseg = 1 + (n - nperseg) // step
    if nseg > max_segments:          # thin the segments rather than the resolution
        step = (n - nperseg) // (max_segments - 1)
        noverlap = nperseg - step
    f, tc, p = sps.spectrogram(x, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap,
                               detrend='constant', scaling='spectrum', mode='psd')
    amp = np.sqrt(p.T)
    amp[:, 1:] *= np.sqrt(2.0)
    t = t_start + tc
    return Waterfall(f, t, np.asarray(speed_rpm_of_t(t), dtype=float), amp * UM, window,
                     fs / nperseg, enbw_hz(window, fs, nperseg), probe, rotor)


def recording_waterfall(rec: Recording, probe: str, rotor: str = 'inner',
                        **kw: Any) -> Waterfall:
    rec.speed_rpm(rotor)              # raises early, saying which topics would give a speed
    return waterfall(rec.probe(probe), rec.fs, lambda t: rec.speed_rpm_at(t, rotor),
                     t_start=rec.t_start, probe=probe, rotor=rotor, **kw)
