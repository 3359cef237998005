"""Orbits: X against Y of a probe pair, unfiltered or nX-filtered, with keyphasor dots."""
from __future__ import annotations

from typing import TYPE_CHECKING

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from .errors import AnalysisError
from .vectors import revolution_fit
from dualrotor_ros.contract.units import UM_PER_M as UM  # display: m -> µm

if TYPE_CHECKING:
    from .recording import Recording


@dataclass
class Orbit:
    """x_um/y_um: the orbit in µm (filtered orbits hold NaN outside complete revolutions)."""

    t_s: np.ndarray
    x_um: np.ndarray
    y_um: np.ndarray
    kp_t_s: np.ndarray                # keyphasor instants inside the window
    kp_x_um: np.ndarray               # orbit position at each keyphasor: the KP dots
    kp_y_um: np.ndarray
    probes: tuple
    rotor: str = 'inner'
    filter: str = 'unfiltered'        # or '1X', '2X', ...
    mean_x_um: float = 0.0            # removed DC (shaft centreline position)
    mean_y_um: float = 0.0

    def direction(self) -> str:
        """'forward' if the orbit turns from x to y (with the rotors), else 'backward'."""
        x, y = self.x_um, self.y_um
        ok = np.isfinite(x) & np.isfinite(y)
        area = 0.5 * np.sum(x[ok][:-1] * y[ok][1:] - x[ok][1:] * y[ok][:-1])
        return 'forward' if area > 0 else 'backward'

    def peak_to_peak_um(self) -> tuple[float, float, float]:
        """(x pk-pk, y pk-pk, S_max,pp ≈ 2 max radius) in µm."""
        x, y = self.x_um, self.y_um
        return (float(np.nanmax(x) - np.nanmin(x)), float(np.nanmax(y) - np.nanmin(y)),
                float(2 * np.nanmax(np.hypot(x, y))))

    def to_dict(self, max_points: int = 20000) -> dict:
        step = max(1, len(self.t_s) // max_points)
        return {'probes': list(self.probes), 'rotor': self.rotor, 'filter': self.filter,
                'direction': self.direction(), 'mean_x_um': self.mean_x_um,
                'mean_y_um': self.mean_y_um,
                'pk_pk_um': dict(zip(('x', 'y', 's_max_pp'), self.peak_to_peak_um())),
                'kp_t_s': self.kp_t_s.tolist(), 'kp_x_um': self.kp_x_um.tolist(),
                'kp_y_um': self.kp_y_um.tolist(), 't_s': self.t_s[::step].tolist(),
                'x_um': self.x_um[::step].tolist(), 'y_um': self.y_um[::step].tolist()}


def orbit(t: ArrayLike, x: ArrayLike, y: ArrayLike, kp_times: ArrayLike | None = None,
          order: int | None = None, probes: tuple[str, str] = ('x', 'y'), rotor: str = 'inner',
          remove_mean: bool = True) -> Orbit:
    """Orbit of x, y (m) sampled at t (s); order=n gives the nX-filtered orbit (needs kp)."""
    t, x, y = np.asarray(t, float), np.asarray(x, float), np.asarray(y, float)
    kp = np.empty(0) if kp_times is None else np.asarray(kp_times, float)
    kp = kp[(kp >= t[0]) & (kp <= t[-1])]
    mx, my = (float(np.mean(x)), float(np.mean(y))) if remove_mean else (0.0, 0.0)
    if order:
        if len(kp) < 2:
            raise AnalysisError(
                f'a {order}X-filtered orbit needs the keyphasor of the {rotor} rotor with at '
                f'least one complete revolution in the window; found {len(kp)} keyphasor(s)')
        _, _, cx, xf = revolution_fit(t, x, kp, orders=(order,))
        _, _, cy, yf = revolution_fit(t, y, kp, orders=(order,))
        # At the keyphasor theta = 0, so the filtered dot is Re(C) of each complete turn.
        kp, kx, ky = kp[:-1], np.real(cx[:, 0]), np.real(cy[:, 0])
        label = f'{order}X'
    else:
        xf, yf, label = x - mx, y - my, 'unfiltered'
        dots = CubicSpline(t, np.column_stack([xf, yf]))(kp) if len(kp) else np.empty((0, 2))
        kx, ky = dots[:, 0], dots[:, 1]
    return Orbit(t, xf * UM, yf * UM, kp, kx * UM, ky * UM, tuple(probes), rotor, label,
                 mx * UM, my * UM)


def recording_orbit(rec: Recording, pair: str | tuple[str, str], rotor: str = 'inner',
                    order: int | None = None) -> Orbit:
    """Orbit of a probe pair ('inner_disk' or (x_name, y_name)) of a Recording."""
    xn, yn = rec.xy_pair(pair) if isinstance(pair, str) else pair
    kp = rec.keyphasor(rotor, minimum=2 if order else 0,
                       why=f'a {order}X-filtered orbit' if order else 'an orbit')
    return orbit(rec.time(), rec.probe(xn), rec.probe(yn), kp, order, (xn, yn), rotor)
