"""Plain-NumPy right-hand side, energy and a ``solve_ivp`` reference (docs/model.md §3-5).

Written independently of the compiled kernel (vectorised over balls, speeds as functions of
time) so that the two implementations check each other, faults included (race defects, rub
contacts, support offsets, counter-rotation; docs/faults.md). This is also the baseline a user
would otherwise write, which ``dualrotor bench`` times against the kernel.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from . import layout as L
from .bearing import RINGS, contact_stiffness, element_force

if TYPE_CHECKING:
    from scipy.optimize import OptimizeResult   # solve_ivp returns this subclass


@dataclass(frozen=True)
class SpeedProfile:
    """omega(t) = omega0 + accel t for each rotor (constant when accel = 0)."""

    omega0: tuple = (0.0, 0.0)   # rad/s
    accel: tuple = (0.0, 0.0)    # rad/s^2

    def __call__(self, t):
        """(Phi, omega, d omega/dt) arrays of the two rotors at time t."""
        w0 = np.asarray(self.omega0, dtype=float)
        a = np.asarray(self.accel, dtype=float)
        return w0 * t + 0.5 * a * t * t, w0 + a * t, a


class ReferenceModel:
    def __init__(self, params, speed=None, freeze_cage=False):
        self.p = params
        self.speed = speed or SpeedProfile((params['drive.inner_speed'],
                                            params['drive.outer_speed']))
        self.freeze_cage = freeze_cage
        self.mass = params.mass_vector()
        self.direction = params['drive.outer_direction']   # rotor II about +z: +1 or -1
        self.bearings = []
        for b in (1, 2, 3, 4):
            nb = params[f'bearing_{b}.n_balls']
            ri = params[f'bearing_{b}.inner_race_radius']
            ro = params[f'bearing_{b}.outer_race_radius']
            n = params[f'bearing_{b}.contact_exponent']
            # Cage angle = (r_i Phi_inner ring + r_o Phi_outer ring) / (r_i + r_o) + phase with
            # signed ring angles (docs/model.md §3); which rotor carries which ring:
            rings = RINGS[b]
            self.bearings.append(dict(
                offsets=2 * np.pi * np.arange(nb) / nb, rings=rings, ri=ri, ro=ro,
                phase=params[f'bearing_{b}.cage_phase'],
                Cb=contact_stiffness(params, b),
                gamma=params[f'bearing_{b}.clearance'], n=n,
                defects=[(params[f'bearing_{b}.{race}_defect_depth'],
                          params[f'bearing_{b}.{race}_defect_width'],
                          params[f'bearing_{b}.{race}_defect_angle'], ring)
                         for race, ring in (('inner_race', rings[0]), ('outer_race', rings[1]))]))
        self.rubs = {name: {q: params[f'{name}.{q}'] for q in
                            ('clearance', 'stiffness', 'friction', 'damping', 'radius')}
                     for name in ('rub_inner', 'rub_outer', 'rub_shafts')}

    def ring_angles(self, t: float) -> dict[str | None, float]:
        """Signed angles (about +z) of rotor I and rotor II at time t."""
        phi, _, _ = self.speed(t)
        return {'I': phi[0], 'II': self.direction * phi[1], None: 0.0}

    def ring_speeds(self, t: float) -> dict[str | None, float]:
        _, w, _ = self.speed(t)
        return {'I': w[0], 'II': self.direction * w[1], None: 0.0}

    # -- pieces ----------------------------------------------------------------------------
    def deltas(self, q: np.ndarray) -> np.ndarray:
        """Delta_b (4 x 2): journal minus housing (docs/model.md §2)."""
        p = self.p
        l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))

        def u(x, y, thx, thy, a):
            return np.array([x + a * thy, y - a * thx])

        uI = lambda a: u(q[0], q[1], q[2], q[3], a)     # noqa: E731
        uII = lambda a: u(q[4], q[5], q[6], q[7], a)    # noqa: E731
        return np.array([uI(-l1) - q[8:10], uI(l2) - q[10:12], uI(-l3) - uII(l5),
                         uII(-l4) - q[12:14]])

    def cage_speeds(self, t: float) -> np.ndarray:
        if self.freeze_cage:
            return np.zeros(4)
        w = self.ring_speeds(t)
        return np.array([(bb['ri'] * w[bb['rings'][0]] + bb['ro'] * w[bb['rings'][1]])
                         / (bb['ri'] + bb['ro']) for bb in self.bearings])

    def cage_angles(self, t: float) -> np.ndarray:
        phases = np.array([bb['phase'] for bb in self.bearings])
        if self.freeze_cage:
            return phases
        a = self.ring_angles(t)
        return phases + np.array([(bb['ri'] * a[bb['rings'][0]] + bb['ro'] * a[bb['rings'][1]])
                                  / (bb['ri'] + bb['ro']) for bb in self.bearings])

    def ball_deflections(self, b: int, delta: np.ndarray, cage: float,
                         t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Contact deflections [delta_j]_+ of bearing b's balls and their angles.

        A ball inside a race defect (the arc turning with its ring) loses the local depth,
        a half-sine over the arc (docs/faults.md).
        """
        bb = self.bearings[b]
        th = cage + bb['offsets']
        d = delta[0] * np.cos(th) + delta[1] * np.sin(th) - bb['gamma']
        rings = self.ring_angles(t)
        for depth, width, angle, ring in bb['defects']:
            if depth > 0.0:
                phi = np.angle(np.exp(1j * (th - angle - rings[ring])))   # to (-pi, pi]
                inside = np.abs(phi) < 0.5 * width
                d = d - np.where(inside, depth * np.cos(np.pi * phi / width), 0.0)
        return np.maximum(d, 0.0), th

    def bearing_forces(self, q: np.ndarray, t: float) -> np.ndarray:
        """Force of each bearing on its inner-ring body (4 x 2), N."""
        D = self.deltas(q)
        cages = self.cage_angles(t)
        F = np.zeros((4, 2))
        for b, bb in enumerate(self.bearings):
            d, th = self.ball_deflections(b, D[b], cages[b], t)
            f = element_force(bb['Cb'], bb['n'], d)
            F[b] = -np.sum(f * np.cos(th)), -np.sum(f * np.sin(th))
        return F

    def rub_forces(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Rub contact forces: on rotor I and II at their centres, and rotor I vs II (3 x 2)."""
        p = self.p
        l3, l5 = p['layout.l3'], p['layout.l5']
        w = self.ring_speeds(t)
        rel = lambda v: np.array([(v[0] - l3 * v[3]) - (v[4] + l5 * v[7]),    # noqa: E731
                                  (v[1] + l3 * v[2]) - (v[5] - l5 * v[6])])
        cases = {'rub_inner': (q[0:2], qd[0:2], w['I']), 'rub_outer': (q[4:6], qd[4:6], w['II']),
                 'rub_shafts': (rel(q), rel(qd), w['I'] - w['II'])}
        out = np.zeros((3, 2))
        for k, (name, (u, du, spin)) in enumerate(cases.items()):
            c = self.rubs[name]
            r = np.hypot(u[0], u[1])
            if c['stiffness'] <= 0.0 or r <= c['clearance']:
                continue
            n = u / r
            tang = np.array([-n[1], n[0]])
            fn = c['stiffness'] * (r - c['clearance']) + c['damping'] * (du @ n)
            if fn <= 0.0:
                continue
            slip = spin * c['radius'] + du @ tang
            out[k] = -fn * n - c['friction'] * fn * np.tanh(slip / 0.01) * tang
        return out

    def forces(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Generalised forces M qdd = Q(t, q, qd)."""
        p = self.p
        l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
        g = p['gravity']
        phi, w, wd = self.speed(t)
        F = self.bearing_forces(q, t)
        (f1x, f1y), (f2x, f2y), (f3x, f3y), (f4x, f4y) = F
        # Signed: rotor II's angle, speed and acceleration about +z carry its direction.
        sign = np.array([1.0, self.direction])
        phi, w, wd = phi * sign, w * sign, wd * sign
        psi = phi + np.array([p['rotor_inner.eccentric_angle'], p['rotor_outer.eccentric_angle']])
        me = np.array([p['rotor_inner.mass'] * p['rotor_inner.eccentricity'],
                       p['rotor_outer.mass'] * p['rotor_outer.eccentricity']])
        fux = me * (w ** 2 * np.cos(psi) + wd * np.sin(psi))
        fuy = me * (w ** 2 * np.sin(psi) - wd * np.cos(psi))
        jp = np.array([p['rotor_inner.polar_inertia'], p['rotor_outer.polar_inertia']])
        Q = np.zeros(L.N_DOF)
        Q[0] = f1x + f2x + f3x + fux[0]
        Q[1] = f1y + f2y + f3y + fuy[0] - p['rotor_inner.mass'] * g
        Q[2] = l1 * f1y - l2 * f2y + l3 * f3y - jp[0] * w[0] * qd[3] - jp[0] * wd[0] * q[3]
        Q[3] = -l1 * f1x + l2 * f2x - l3 * f3x + jp[0] * w[0] * qd[2]
        Q[4] = f4x - f3x + fux[1]
        Q[5] = f4y - f3y + fuy[1] - p['rotor_outer.mass'] * g
        Q[6] = l4 * f4y + l5 * f3y - jp[1] * w[1] * qd[7] - jp[1] * wd[1] * q[7]
        Q[7] = -l4 * f4x - l5 * f3x + jp[1] * w[1] * qd[6]
        R = self.rub_forces(t, q, qd)
        Q[0:2] += R[0] + R[2]
        Q[4:6] += R[1] - R[2]
        Q[2] += l3 * R[2][1]     # at a = -l3 on rotor I: Mx = -a Fy, My = a Fx
        Q[3] -= l3 * R[2][0]
        Q[6] += l5 * R[2][1]     # -R at a = +l5 on rotor II
        Q[7] -= l5 * R[2][0]
        for k, (pid, fb) in enumerate(((1, F[0]), (2, F[1]), (4, F[3]))):
            xy = q[8 + 2 * k: 10 + 2 * k] - np.array([p[f'pedestal_{pid}.offset_x'],
                                                      p[f'pedestal_{pid}.offset_y']])
            v = qd[8 + 2 * k: 10 + 2 * k]
            stiff = (p[f'pedestal_{pid}.stiffness']
                     + p[f'pedestal_{pid}.cubic_stiffness'] * (xy @ xy))
            Q[8 + 2 * k: 10 + 2 * k] = -fb - stiff * xy - p[f'pedestal_{pid}.damping'] * v
            Q[9 + 2 * k] -= p[f'pedestal_{pid}.mass'] * g
        return Q

    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        q, qd = z[:L.N_DOF], z[L.N_DOF:]
        return np.concatenate([qd, self.forces(t, q, qd) / self.mass])

    # -- energy (docs/model.md §5, §8.4; fault-free) ------------------------------------------
    def energy(self, t: float, z: np.ndarray) -> float:
        """Kinetic + support + contact + gravity potential energy, J (origin = zero)."""
        p = self.p
        q, qd = z[:L.N_DOF], z[L.N_DOF:]
        E = 0.5 * np.sum(self.mass * qd * qd)
        for k, pid in enumerate((1, 2, 4)):
            r2 = q[8 + 2 * k] ** 2 + q[9 + 2 * k] ** 2
            E += 0.5 * p[f'pedestal_{pid}.stiffness'] * r2
            E += 0.25 * p[f'pedestal_{pid}.cubic_stiffness'] * r2 * r2
        D = self.deltas(q)
        cages = self.cage_angles(t)
        for b, bb in enumerate(self.bearings):
            d, _ = self.ball_deflections(b, D[b], cages[b])
            E += bb['Cb'] / (bb['n'] + 1) * np.sum(d ** (bb['n'] + 1))
        heights = q[[1, 5, 9, 11, 13]]
        masses = self.mass[[1, 5, 9, 11, 13]]
        return E + p['gravity'] * np.sum(masses * heights)

    def vc_power(self, t: float, z: np.ndarray) -> float:
        """Work rate of the turning cages on the system (docs/model.md §5), W."""
        q = z[:L.N_DOF]
        D = self.deltas(q)
        cages = self.cage_angles(t)
        speeds = self.cage_speeds(t)
        power = 0.0
        for b, bb in enumerate(self.bearings):
            d, th = self.ball_deflections(b, D[b], cages[b])
            wc = speeds[b]
            f = element_force(bb['Cb'], bb['n'], d)
            power += wc * np.sum(f * (-D[b][0] * np.sin(th) + D[b][1] * np.cos(th)))
        return power


def solve_reference(model: ReferenceModel, z0: ArrayLike, t_end: float,
                    t_eval: ArrayLike | None = None, rtol: float = 1e-11, atol: float = 1e-14,
                    method: str = 'DOP853') -> OptimizeResult:
    """Integrate the NumPy model with scipy's adaptive DOP853 (the accuracy reference)."""
    sol = solve_ivp(model.rhs, (0.0, t_end), np.asarray(z0, dtype=float), method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f'reference integration failed: {sol.message}')
    return sol
