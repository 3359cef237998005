"""Static equilibrium (MODEL-SPEC section 8.1): zero speed, zero unbalance, cages at their phase.

The problem is statically determinate, so the bearing loads follow from statics and each
bearing's deflection from inverting its force law; that chain gives an exact start that a root
finder then polishes on the full 14-DOF residual (it also covers odd ball counts and cage phases,
where x and thy are not exactly zero).
"""
import math

import numpy as np
from scipy import optimize

from . import layout as L
from .kernels import generalized_forces


class StaticSolveError(RuntimeError):
    pass


def _forcing_trig(params):
    """cos/sin of [psi_I, psi_II, cage angles] at t = 0."""
    angles = [params['rotor_inner.eccentric_angle'], params['rotor_outer.eccentric_angle']]
    angles += [params[f'bearing_{b}.cage_phase'] for b in (1, 2, 3, 4)]
    return np.cos(angles), np.sin(angles)


def static_residual(q, params, P=None, B=None):
    """Generalised force at rest (N, N m) for positions q: zero at equilibrium."""
    P = params.scalar_vector() if P is None else P
    B = params.bearing_table() if B is None else B
    cosv, sinv = _forcing_trig(params)
    z = np.zeros(L.N_STATE)
    z[:L.N_DOF] = q
    out = np.zeros(L.N_DOF)
    loads = np.zeros(L.N_BEARINGS)
    generalized_forces(z, cosv, sinv, 0.0, 0.0, 0.0, 0.0, P, B, out, loads)
    return out


def static_bearing_loads(params):
    """Vertical bearing reactions R1..R4 (N) from rigid-body statics (spec 8.1)."""
    g = params['gravity']
    l1, l2, l3 = params['layout.l1'], params['layout.l2'], params['layout.l3']
    l4, l5 = params['layout.l4'], params['layout.l5']
    w_outer = params['rotor_outer.mass'] * g
    r4 = w_outer * l5 / (l4 + l5)
    r3 = w_outer * l4 / (l4 + l5)
    w_inner = params['rotor_inner.mass'] * g
    r2 = (l1 * (w_inner + r3) - l3 * r3) / (l1 + l2)
    r1 = w_inner + r3 - r2
    return np.array([r1, r2, r3, r4])


def _vertical_force(dy, brow, cage):
    """y force on the journal of a bearing displaced by (0, dy), cage angle ``cage``."""
    nb = int(brow[L.B_NB])
    th = cage + 2 * np.pi * np.arange(nb) / nb
    d = np.maximum(dy * np.sin(th) - brow[L.B_GAMMA], 0.0)
    return -np.sum(brow[L.B_CB] * d ** brow[L.B_EXP] * np.sin(th))


def _deflection_for_load(force_y, brow, cage):
    """Solve F_y(0, dy) = force_y for dy (the journal's offset inside its bearing)."""
    if force_y == 0.0:
        return 0.0
    sign = -1.0 if force_y > 0 else 1.0    # an upward force needs the journal to sit low
    lo = brow[L.B_GAMMA]
    hi = lo + 1e-6
    while abs(_vertical_force(sign * hi, brow, cage)) < abs(force_y):
        hi = lo + 2 * (hi - lo)
        if hi > 1e-2:
            raise StaticSolveError('bearing cannot carry its static load')
    root = optimize.brentq(lambda d: abs(_vertical_force(sign * d, brow, cage)) - abs(force_y),
                           lo, hi, xtol=1e-16, rtol=1e-15)
    return sign * root


def _support_sag(force_up, params, p):
    """Pedestal sag y solving k y + alpha y^3 = -force_up."""
    k = params[f'pedestal_{p}.stiffness']
    a = params[f'pedestal_{p}.cubic_stiffness']
    f = lambda y: k * y + a * y ** 3 + force_up  # noqa: E731
    span = abs(force_up) / k + 1e-9
    return optimize.brentq(f, -span, span, xtol=1e-18, rtol=1e-15)


def chain_guess(params):
    """Equilibrium from statics and per-bearing inversion (exact for even N_b, zero cage phase)."""
    B = params.bearing_table()
    g = params['gravity']
    R = static_bearing_loads(params)
    cages = [params[f'bearing_{b}.cage_phase'] for b in (1, 2, 3, 4)]
    # Journal forces on the inner-ring bodies: supports push up; bearing 3 pushes rotor I down.
    d = [_deflection_for_load(R[0], B[0], cages[0]), _deflection_for_load(R[1], B[1], cages[1]),
         _deflection_for_load(-R[2], B[2], cages[2]), _deflection_for_load(R[3], B[3], cages[3])]
    y1 = _support_sag(R[0] + params['pedestal_1.mass'] * g, params, 1)
    y2 = _support_sag(R[1] + params['pedestal_2.mass'] * g, params, 2)
    y4 = _support_sag(R[3] + params['pedestal_4.mass'] * g, params, 4)
    l1, l2, l3 = params['layout.l1'], params['layout.l2'], params['layout.l3']
    l4, l5 = params['layout.l4'], params['layout.l5']
    j1, j2 = y1 + d[0], y2 + d[1]
    thx_i = (j1 - j2) / (l1 + l2)
    y_i = j1 - l1 * thx_i
    j4 = y4 + d[3]                        # y_II + l4 thx_II
    j3 = (y_i + l3 * thx_i) - d[2]        # y_II - l5 thx_II
    thx_ii = (j4 - j3) / (l4 + l5)
    y_ii = j4 - l4 * thx_ii
    q = np.zeros(L.N_DOF)
    q[[1, 2, 5, 6, 9, 11, 13]] = [y_i, thx_i, y_ii, thx_ii, y1, y2, y4]
    return q


def static_equilibrium(params, tol=1e-9):
    """Positions q (14) of the static equilibrium, residual below ``tol`` N (or N m)."""
    P = params.scalar_vector()
    B = params.bearing_table()
    q0 = chain_guess(params)
    fun = lambda q: static_residual(q, params, P, B)  # noqa: E731
    best = q0
    if np.max(np.abs(fun(q0))) > tol:
        for method, opts in (('hybr', {'xtol': 1e-15}), ('lm', {'xtol': 1e-15, 'ftol': 1e-15})):
            sol = optimize.root(fun, best, method=method, options=opts)
            if np.max(np.abs(fun(sol.x))) < np.max(np.abs(fun(best))):
                best = sol.x
            if np.max(np.abs(fun(best))) <= tol:
                break
    res = np.max(np.abs(fun(best)))
    if not math.isfinite(res) or res > max(tol, 1e-6):
        raise StaticSolveError(f'static equilibrium not found: residual {res:.3g} N')
    return best
