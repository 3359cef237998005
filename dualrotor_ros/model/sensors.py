"""The instrument model: what real probes, accelerometers and keyphasors add to the clean model.

Every imperfection is off by default (all ``sensors.*`` amplitudes 0): ``Instruments.apply``
then hands the block back untouched, so the clean model stays bit for bit. When on, in the
order a real measurement chain applies them:

1. runout (rotor probes only): a once-per-turn pattern fixed to the shaft surface (mechanical
   out-of-roundness and electrical runout), a few harmonics with seeded amplitudes and phases,
   scaled to ``sensors.probe_runout`` peak to peak. X and Y probes at the same station look at
   the same track, so they see the same pattern 90 degrees apart;
2. probe white noise, ``sensors.probe_noise`` m rms (every probe, pedestal probes too);
3. linear-range saturation: the probe is gapped at the middle of its linear range
   ``sensors.probe_range`` (full span, m), so readings clip at +-range/2 (0 = unlimited);
4. quantisation of the digitiser, ``sensors.probe_quantisation`` m per step;
5. accelerometer white noise, ``sensors.accelerometer_noise`` m/s^2 rms;
6. keyphasor trigger jitter, ``sensors.keyphasor_jitter`` s rms on every once-per-turn time.

Random streams are drawn from ``numpy.random.SeedSequence(sensors.seed)``, one stream per
effect, in sample order, so a run cut into blocks of any size gives the same samples and
``reset()`` reproduces a run. Vectorised numpy on buffers allocated once (grown on demand).
Typical values of commercial systems: docs/instruments.md.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .parameters import ModelParameters
    from .simulator import Block

RUNOUT_HARMONICS = 4          # orders of the runout pattern (1X dominant, amplitude ~ 1/k)
_RUNOUT_GRID = 4096           # points on which the pattern is normalised to its peak to peak
ROTOR_INDEX = {'inner': 0, 'outer': 1}


def _get(params, name, default=0.0):
    try:
        return params[name]
    except KeyError:      # the instrument keys not declared (an older parameter set)
        return default


@dataclasses.dataclass
class _Settings:
    probe_noise: float = 0.0
    probe_quantisation: float = 0.0
    probe_runout: float = 0.0
    probe_range: float = 0.0
    accelerometer_noise: float = 0.0
    keyphasor_jitter: float = 0.0
    seed: int = 0

    @classmethod
    def from_params(cls, params):
        return cls(**{f.name: (int if f.name == 'seed' else float)(
            _get(params, f'sensors.{f.name}', f.default)) for f in dataclasses.fields(cls)})

    @property
    def probes_active(self):
        return bool(self.probe_noise or self.probe_quantisation or self.probe_runout
                    or self.probe_range)

    @property
    def active(self):
        return bool(self.probes_active or self.accelerometer_noise or self.keyphasor_jitter)


class Instruments:
    """Probe, accelerometer and keyphasor imperfections applied to simulator blocks.

    ``probes``: the simulator's Probe tuple (name, body, angle_rad, axial_position);
    ``accelerometer_names``: the columns of ``block.acceleration``.
    """

    def __init__(self, params, probes, accelerometer_names=()):
        self.probes = tuple(probes)
        self.accelerometer_names = tuple(accelerometer_names)
        self.settings = _Settings.from_params(params)
        rotor_rows = [i for i, p in enumerate(self.probes) if p.body in ROTOR_INDEX]
        self._rotor_rows = np.array(rotor_rows, dtype=np.intp)
        self._rotor_of_row = np.array([ROTOR_INDEX[self.probes[i].body] for i in rotor_rows],
                                      dtype=np.intp)
        self._probe_angle = np.array([self.probes[i].angle_rad for i in rotor_rows])
        # Probes on the same rotor at the same axial station share a track (one pattern).
        tracks = {}
        self._track_of_row = np.array(
            [tracks.setdefault((self.probes[i].body, round(self.probes[i].axial_position, 6)),
                               len(tracks)) for i in rotor_rows], dtype=np.intp)
        self.n_tracks = len(tracks)
        self._capacity = 0
        self._seed_streams()

    # -- configuration -----------------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.settings.active

    def update(self, params: ModelParameters | Mapping[str, float]) -> None:
        """New amplitudes at the next block; a new seed restarts the random streams."""
        new = _Settings.from_params(params)
        reseed = new.seed != self.settings.seed
        self.settings = new
        if reseed:
            self._seed_streams()

    def reset(self) -> None:
        """Restart every random stream from the seed (the runout pattern is the seed's)."""
        self._seed_streams()

    def _seed_streams(self):
        ss = np.random.SeedSequence(self.settings.seed)
        runout, probe, accel, kp = ss.spawn(4)
        self._rng_probe = np.random.Generator(np.random.PCG64(probe))
        self._rng_accel = np.random.Generator(np.random.PCG64(accel))
        self._rng_kp = np.random.Generator(np.random.PCG64(kp))
        g = np.random.Generator(np.random.PCG64(runout))
        k = np.arange(1, RUNOUT_HARMONICS + 1)
        amp = g.uniform(0.5, 1.0, (self.n_tracks, RUNOUT_HARMONICS)) / k
        phase = g.uniform(0.0, 2 * math.pi, (self.n_tracks, RUNOUT_HARMONICS))
        grid = np.linspace(0.0, 2 * math.pi, _RUNOUT_GRID, endpoint=False)
        waves = np.cos(k[None, :, None] * grid[None, None, :] + phase[:, :, None])
        shape = np.einsum('tk,tkg->tg', amp, waves)
        ptp = np.ptp(shape, axis=1) if self.n_tracks else np.ones(0)
        # Unit peak to peak per track: sensors.probe_runout is the peak to peak.
        self._runout_amp = amp / ptp[:, None]
        self._runout_phase = phase

    def runout_pattern(self, track: int, surface_angle: float | np.ndarray) -> np.ndarray:
        """Unit peak-to-peak runout of ``track`` at shaft-fixed angles (rad)."""
        k = np.arange(1, RUNOUT_HARMONICS + 1)
        a = np.asarray(surface_angle, dtype=float)[..., None]
        return np.sum(self._runout_amp[track] * np.cos(k * a + self._runout_phase[track]),
                      axis=-1)

    def _buffers(self, n):
        if n > self._capacity:
            self._capacity = max(n, 2 * self._capacity)
            self._probe_out = np.empty((self._capacity, len(self.probes)))
            self._probe_noise = np.empty((self._capacity, len(self.probes)))
            self._accel_out = np.empty((self._capacity, len(self.accelerometer_names)))

    # -- the block ----------------------------------------------------------------------------
    def apply(self, block: Block) -> Block:
        """The block as the instruments report it (the same object when everything is off).

        Arrays of the returned block are this object's buffers, valid until the next apply.
        """
        s = self.settings
        if not s.active:
            return block
        n = block.n
        self._buffers(n)
        changes = {}
        if s.probes_active:
            out = self._probe_out[:n]
            np.copyto(out, block.probe)
            if s.probe_runout and len(self._rotor_rows):
                # The shaft point under a probe at angle a is at shaft angle a - Phi(t).
                surface = self._probe_angle[None, :] - block.angle[:, self._rotor_of_row]
                pattern = self.runout_pattern(self._track_of_row[None, :], surface)
                out[:, self._rotor_rows] += s.probe_runout * pattern
            if s.probe_noise:
                noise = self._probe_noise[:n]
                self._rng_probe.standard_normal(out=noise)
                noise *= s.probe_noise
                out += noise
            if s.probe_range:
                np.clip(out, -0.5 * s.probe_range, 0.5 * s.probe_range, out=out)
            if s.probe_quantisation:
                out /= s.probe_quantisation
                np.rint(out, out=out)
                out *= s.probe_quantisation
            changes['probe'] = out
        accel = getattr(block, 'acceleration', None)
        if s.accelerometer_noise and accel is not None and accel.shape[1]:
            out = self._accel_out[:n]
            self._rng_accel.standard_normal(out=out)
            out *= s.accelerometer_noise
            out += accel
            changes['acceleration'] = out
        if s.keyphasor_jitter:
            kps = []
            for times in block.keyphasor:
                jittered = times + s.keyphasor_jitter * self._rng_kp.standard_normal(len(times))
                # Published with its block even if the jitter moved it a few us across the
                # block's edge (clipping there would make the result depend on the cuts).
                np.maximum(jittered, 0.0, out=jittered)
                jittered.sort()
                kps.append(jittered)
            changes['keyphasor'] = tuple(kps)
        return dataclasses.replace(block, **changes) if changes else block
