"""Linearisation about the static equilibrium: tangent stiffness, natural frequencies,
Campbell data and critical speeds (docs/model.md §8.2).

The tangent stiffness of each bearing is averaged over its cage angle in [0, 2 pi / N_b)
(the ball pattern makes it vary with the cage position). Speeds are given as the drive knows
them (magnitudes); a counter-rotating rotor II (drive.outer_direction = -1) enters the
gyroscopic matrix with its spin about -z. Race defects and rub contacts are local or
intermittent and stay out of the linear model; support offsets move the equilibrium about
which it is taken.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import linalg, optimize

from . import layout as L
from .bearing import contact_stiffness, element_stiffness
from .statics import static_equilibrium
from dualrotor_ros.contract.units import RAD_PER_TURN, RAD_S_PER_RPM as RPM

if TYPE_CHECKING:
    from .parameters import ModelParameters


def bearing_tangent_stiffness(params: ModelParameters, b: int, delta: np.ndarray,
                              n_cage: int = 64) -> np.ndarray:
    """2x2 tangent stiffness of bearing b at deflection delta, averaged over the cage angle."""
    nb = params[f'bearing_{b}.n_balls']
    cb = contact_stiffness(params, b)
    gamma = params[f'bearing_{b}.clearance']
    n = params[f'bearing_{b}.contact_exponent']
    K = np.zeros((2, 2))
    for cage in np.arange(n_cage) * (2 * np.pi / nb) / n_cage:
        th = cage + 2 * np.pi * np.arange(nb) / nb
        c, s = np.cos(th), np.sin(th)
        d = delta[0] * c + delta[1] * s - gamma
        k = np.where(d > 0, element_stiffness(cb, n, np.maximum(d, 0.0)), 0.0)
        kxy = np.sum(k * c * s)
        K += np.array([[np.sum(k * c * c), kxy], [kxy, np.sum(k * s * s)]])
    return K / n_cage


def bearing_kinematics(params: ModelParameters) -> list[np.ndarray]:
    """Rows mapping q to Delta_b (2 x 14 each) of bearings 1-4, from docs/model.md §2
    (reference.py's ``deltas`` is its independent twin)."""
    l1, l2, l3, l4, l5 = (params[f'layout.l{i}'] for i in range(1, 6))

    def u(first, a):
        T = np.zeros((2, L.N_DOF))
        T[0, first], T[0, first + 3] = 1.0, a       # x + a thy
        T[1, first + 1], T[1, first + 2] = 1.0, -a  # y - a thx
        return T

    def ped(i):
        T = np.zeros((2, L.N_DOF))
        T[0, i], T[1, i + 1] = 1.0, 1.0
        return T

    return [u(0, -l1) - ped(8), u(0, l2) - ped(10), u(0, -l3) - u(4, l5), u(4, -l4) - ped(12)]


@dataclass
class Linearisation:
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    q_static: np.ndarray
    bearing_stiffness: list      # four 2x2 averaged tangent stiffnesses, N/m
    support_stiffness: list      # three (k_xx, k_yy), N/m
    jp: tuple                    # polar inertias (rotor I, II)
    outer_direction: int = 1     # +1 co-rotating, -1 counter-rotating rotor II

    def gyroscopic(self, omega_inner: float, omega_outer: float) -> np.ndarray:
        """G of M q'' + (C + G) q' + K q = 0 for the speed magnitudes; spin about +z signed."""
        G = np.zeros((L.N_DOF, L.N_DOF))
        rotors = (((2, 3), self.jp[0], omega_inner),
                  ((6, 7), self.jp[1], self.outer_direction * omega_outer))
        for (ix, iy), jp, w in rotors:
            G[ix, iy] = jp * w
            G[iy, ix] = -jp * w
        return G

    def natural_frequencies(self, omega_inner: float = 0.0,
                            omega_outer: float = 0.0) -> np.ndarray:
        """Undamped natural frequencies (Hz, ascending) with gyroscopics."""
        n = L.N_DOF
        Minv = np.diag(1.0 / np.diag(self.M))
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-Minv @ self.K, -Minv @ self.gyroscopic(omega_inner, omega_outer)]])
        lam = linalg.eigvals(A)
        f = np.sort(np.abs(lam.imag[lam.imag > 0])) / RAD_PER_TURN
        return f

    def damped_modes(self, omega_inner: float = 0.0, omega_outer: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(frequency Hz, decay rate 1/s, damping ratio) of the damped modes, by frequency."""
        n = L.N_DOF
        Minv = np.diag(1.0 / np.diag(self.M))
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-Minv @ self.K,
                       -Minv @ (self.C + self.gyroscopic(omega_inner, omega_outer))]])
        lam = linalg.eigvals(A)
        lam = lam[lam.imag > 0]
        order = np.argsort(lam.imag)
        lam = lam[order]
        return lam.imag / RAD_PER_TURN, -lam.real, -lam.real / np.abs(lam)

    def critical_speeds(self, excited: str = 'inner', ratio: float = 1.2,
                        speed_max: float = 12000 * RPM, n_grid: int = 400) -> np.ndarray:
        """Speeds (rad/s of the exciting rotor) where a natural frequency meets its 1X line."""
        def mismatch(w, k):
            wi, wo = (w, ratio * w) if excited == 'inner' else (w / ratio, w)
            return RAD_PER_TURN * self.natural_frequencies(wi, wo)[k] - w

        grid = np.linspace(1.0, speed_max, n_grid)
        found = []
        for k in range(L.N_DOF):
            vals = np.array([mismatch(w, k) for w in grid])
            for i in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
                found.append(optimize.brentq(mismatch, grid[i], grid[i + 1], args=(k,),
                                             xtol=1e-6))
        return np.array(sorted(found))


def linearise(params: ModelParameters, n_cage: int = 64) -> Linearisation:
    """Tangent M, K, C at the static equilibrium (docs/model.md §8.2)."""
    q0 = static_equilibrium(params)
    T = bearing_kinematics(params)
    K = np.zeros((L.N_DOF, L.N_DOF))
    kb = []
    for b in range(4):
        Kb = bearing_tangent_stiffness(params, b + 1, T[b] @ q0, n_cage)
        kb.append(Kb)
        K += T[b].T @ Kb @ T[b]
    ks = []
    C = np.zeros((L.N_DOF, L.N_DOF))
    for k, pid in enumerate((1, 2, 4)):
        i = 8 + 2 * k
        # About the support's rest point (moved by a misalignment offset).
        x = q0[i] - params[f'pedestal_{pid}.offset_x']
        y = q0[i + 1] - params[f'pedestal_{pid}.offset_y']
        k_lin = params[f'pedestal_{pid}.stiffness']
        a = params[f'pedestal_{pid}.cubic_stiffness']
        Ks = np.array([[k_lin + a * (3 * x * x + y * y), 2 * a * x * y],
                       [2 * a * x * y, k_lin + a * (x * x + 3 * y * y)]])
        ks.append((Ks[0, 0], Ks[1, 1]))
        K[i:i + 2, i:i + 2] += Ks
        C[i, i] = C[i + 1, i + 1] = params[f'pedestal_{pid}.damping']
    return Linearisation(np.diag(params.mass_vector()), K, C, q0, kb, ks,
                         (params['rotor_inner.polar_inertia'], params['rotor_outer.polar_inertia']),
                         params['drive.outer_direction'])
