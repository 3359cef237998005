"""Plain-NumPy right-hand side, energy and a ``solve_ivp`` reference (MODEL-SPEC sections 3-5).

Written independently of the compiled kernel (vectorised over balls, speeds as functions of
time) so that the two implementations check each other. This is also the baseline a user
would otherwise write, which ``dualrotor bench`` times against the kernel.
"""
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from . import layout as L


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
        self.bearings = []
        for b in (1, 2, 3, 4):
            nb = params[f'bearing_{b}.n_balls']
            ri = params[f'bearing_{b}.inner_race_radius']
            ro = params[f'bearing_{b}.outer_race_radius']
            # Cage angle = cI Phi_I + cII Phi_II + phase; ring speeds as in spec section 3.
            ring = {1: (ri, 0.0), 2: (ri, 0.0), 3: (ri, ro), 4: (0.0, ri)}[b]
            self.bearings.append(dict(
                offsets=2 * np.pi * np.arange(nb) / nb,
                cI=0.0 if freeze_cage else ring[0] / (ri + ro),
                cII=0.0 if freeze_cage else ring[1] / (ri + ro),
                phase=params[f'bearing_{b}.cage_phase'],
                Cb=params[f'bearing_{b}.contact_stiffness'],
                gamma=params[f'bearing_{b}.clearance'], n=params[f'bearing_{b}.contact_exponent']))

    # -- pieces ----------------------------------------------------------------------------
    def deltas(self, q):
        """Delta_b (4 x 2): journal minus housing (spec section 2)."""
        p = self.p
        l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))

        def u(x, y, thx, thy, a):
            return np.array([x + a * thy, y - a * thx])

        uI = lambda a: u(q[0], q[1], q[2], q[3], a)     # noqa: E731
        uII = lambda a: u(q[4], q[5], q[6], q[7], a)    # noqa: E731
        return np.array([uI(-l1) - q[8:10], uI(l2) - q[10:12], uI(-l3) - uII(l5),
                         uII(-l4) - q[12:14]])

    def cage_angles(self, t):
        phi, _, _ = self.speed(t)
        return np.array([bb['cI'] * phi[0] + bb['cII'] * phi[1] + bb['phase']
                         for bb in self.bearings])

    def ball_deflections(self, b, delta, cage):
        th = cage + self.bearings[b]['offsets']
        d = delta[0] * np.cos(th) + delta[1] * np.sin(th) - self.bearings[b]['gamma']
        return np.maximum(d, 0.0), th

    def bearing_forces(self, q, t):
        """Force of each bearing on its inner-ring body (4 x 2), N."""
        D = self.deltas(q)
        cages = self.cage_angles(t)
        F = np.zeros((4, 2))
        for b, bb in enumerate(self.bearings):
            d, th = self.ball_deflections(b, D[b], cages[b])
            f = bb['Cb'] * d ** bb['n']
            F[b] = -np.sum(f * np.cos(th)), -np.sum(f * np.sin(th))
        return F

    def forces(self, t, q, qd):
        """Generalised forces M qdd = Q(t, q, qd)."""
        p = self.p
        l1, l2, l3, l4, l5 = (p[f'layout.l{i}'] for i in range(1, 6))
        g = p['gravity']
        phi, w, wd = self.speed(t)
        F = self.bearing_forces(q, t)
        (f1x, f1y), (f2x, f2y), (f3x, f3y), (f4x, f4y) = F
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
        for k, (pid, fb) in enumerate(((1, F[0]), (2, F[1]), (4, F[3]))):
            xy = q[8 + 2 * k: 10 + 2 * k]
            v = qd[8 + 2 * k: 10 + 2 * k]
            stiff = (p[f'pedestal_{pid}.stiffness']
                     + p[f'pedestal_{pid}.cubic_stiffness'] * (xy @ xy))
            Q[8 + 2 * k: 10 + 2 * k] = -fb - stiff * xy - p[f'pedestal_{pid}.damping'] * v
            Q[9 + 2 * k] -= p[f'pedestal_{pid}.mass'] * g
        return Q

    def rhs(self, t, z):
        q, qd = z[:L.N_DOF], z[L.N_DOF:]
        return np.concatenate([qd, self.forces(t, q, qd) / self.mass])

    # -- energy (spec section 5, 8.4) -------------------------------------------------------
    def energy(self, t, z):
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

    def vc_power(self, t, z):
        """Work rate of the turning cages on the system (spec section 5), W."""
        q = z[:L.N_DOF]
        _, w, _ = self.speed(t)
        D = self.deltas(q)
        cages = self.cage_angles(t)
        power = 0.0
        for b, bb in enumerate(self.bearings):
            d, th = self.ball_deflections(b, D[b], cages[b])
            wc = bb['cI'] * w[0] + bb['cII'] * w[1]
            f = bb['Cb'] * d ** bb['n']
            power += wc * np.sum(f * (-D[b][0] * np.sin(th) + D[b][1] * np.cos(th)))
        return power


def solve_reference(model, z0, t_end, t_eval=None, rtol=1e-11, atol=1e-14, method='DOP853'):
    """Integrate the NumPy model with scipy's adaptive DOP853 (the accuracy reference)."""
    sol = solve_ivp(model.rhs, (0.0, t_end), np.asarray(z0, dtype=float), method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f'reference integration failed: {sol.message}')
    return sol
