"""Static equilibrium (docs/model.md §8): zero speed, zero unbalance, cages at their phase.

The rotors are statically determinate, so the bearing loads follow from statics and each
bearing's deflection from inverting its force law: that chain gives the start (exact for even
ball counts at zero cage phase). From there a damped Newton relaxation on the full 14-DOF
residual finishes the job. At rest every force is conservative (contacts, supports, gravity), so
the equilibrium minimises a convex potential; the relaxation uses that without ever evaluating
the potential:

* the tangent stiffness K (central differences of the residual, symmetrised, negative
  curvature clipped) plus a pseudo-transient term mu M gives a step that always goes downhill,
  also where K is singular (a journal sliding inside its clearance along a flat of the ball
  polygon, or a ball just leaving contact);
* a line search along the step finds where the directional force F . p changes sign, which is
  the potential's minimum on that line (F . p falls monotonically for a convex potential);
* mu shrinks while full steps are taken (Newton's convergence near the solution) and grows
  when the line search has to cut the step;
* a second search along the sum of the last two steps (parallel tangents) ends the zigzag that
  stiff roller contacts (n = 10/9: the stiffness of a barely touching roller is already a good
  part of a loaded one's) cause between contact sets (docs/model.md §9).

Sets whose rotor tilt is not held by two bearings are refused, and so are sets whose equilibrium
lies beyond ``simulation.divergence_limit`` (the simulator would call the start diverged).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize

from . import layout as L
from .kernels import bearing_force, generalized_forces

if TYPE_CHECKING:
    from .parameters import ModelParameters


ACCEPT_N = 1e-6      # largest residual (N, N m) accepted when roundoff keeps tol out of reach


class StaticSolveError(RuntimeError):
    """No usable static equilibrium for this parameter set; the message says why."""


def _forcing_trig(params):
    """cos/sin of [psi_I, psi_II, cage angles] at t = 0."""
    angles = [params['rotor_inner.eccentric_angle'], params['rotor_outer.eccentric_angle']]
    angles += [params[f'bearing_{b}.cage_phase'] for b in (1, 2, 3, 4)]
    return np.cos(angles), np.sin(angles)


def _residual_function(params, P=None, B=None):
    """f(q) -> generalised force at rest, with every buffer allocated once."""
    P = params.scalar_vector() if P is None else P
    B = params.bearing_table() if B is None else B
    cosv, sinv = _forcing_trig(params)
    z = np.zeros(L.N_STATE)
    loads = np.zeros(L.N_BEARINGS)

    def f(q):
        z[:L.N_DOF] = q
        out = np.zeros(L.N_DOF)
        generalized_forces(z, cosv, sinv, 0.0, 0.0, 0.0, 0.0, P, B, out, loads)
        return out
    return f


def static_residual(q: np.ndarray, params: ModelParameters, P: np.ndarray | None = None,
                    B: np.ndarray | None = None) -> np.ndarray:
    """Generalised force at rest (N, N m) for positions q: zero at equilibrium."""
    return _residual_function(params, P, B)(q)


def _check_determinate(params):
    """Each rotor's tilt must be held by two bearing stations (else any tilt is a solution)."""
    spans = ((('layout.l1', 'layout.l2'), 'rotor I (bearings 1 and 2)'),
             (('layout.l4', 'layout.l5'), 'rotor II (bearings 4 and 3)'))
    for (a, b), what in spans:
        if params[a] + params[b] <= 0.0:
            raise StaticSolveError(
                f'no static equilibrium: {a} + {b} = 0 puts both supports of {what} at its '
                f'centre of mass, so nothing holds its tilt; give the bearings a span > 0 m')


def static_bearing_loads(params: ModelParameters) -> np.ndarray:
    """Vertical bearing reactions R1..R4 (N) from rigid-body statics (docs/model.md §8)."""
    _check_determinate(params)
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


def _vertical_force(dy, bt, cage):
    """y force on the journal of a bearing displaced by (0, dy), cage angle ``cage``."""
    return bearing_force(0.0, dy, math.cos(cage), math.sin(cage), bt)[1]


def _deflection_for_load(force_y, bt, cage, max_deflection):
    """Solve F_y(0, dy) = force_y for dy (the journal's offset inside its bearing)."""
    if force_y == 0.0:
        return 0.0
    sign = -1.0 if force_y > 0 else 1.0    # an upward force needs the journal to sit low
    lo = bt[L.B_GAMMA]                     # clearance: no force inside it
    hi = lo + 1e-6
    while abs(_vertical_force(sign * hi, bt, cage)) < abs(force_y):
        hi = lo + 2 * (hi - lo)
        if hi > max_deflection:
            raise StaticSolveError(f'deflection beyond {max_deflection:g} m')
    root = optimize.brentq(lambda d: abs(_vertical_force(sign * d, bt, cage)) - abs(force_y),
                           lo, hi, xtol=1e-16, rtol=1e-15)
    return sign * root


def _support_sag(force_up, params, p):
    """Pedestal sag y solving k y + alpha y^3 = -force_up."""
    k = params[f'pedestal_{p}.stiffness']
    a = params[f'pedestal_{p}.cubic_stiffness']
    f = lambda y: k * y + a * y ** 3 + force_up  # noqa: E731
    span = abs(force_up) / k + 1e-9
    return optimize.brentq(f, -span, span, xtol=1e-18, rtol=1e-15)


def chain_guess(params: ModelParameters, max_deflection: float = 1.0) -> np.ndarray:
    """Equilibrium from statics and per-bearing inversion (exact for even N_b, zero cage phase)."""
    Bt = params.bearing_table()
    g = params['gravity']
    R = static_bearing_loads(params)
    cages = [params[f'bearing_{b}.cage_phase'] for b in (1, 2, 3, 4)]
    # Journal forces on the inner-ring bodies: supports push up; bearing 3 pushes rotor I down.
    d = [_deflection_for_load(f, Bt[i], cages[i], max_deflection)
         for i, f in enumerate((R[0], R[1], -R[2], R[3]))]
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


def _steps(params, q):
    """Finite-difference steps per DOF: 1e-9 of the problem's length scale (tilts by lever)."""
    trans = [i for i in range(L.N_DOF) if i not in L.ROTATIONAL_DOFS]
    gammas = [params[f'bearing_{b}.clearance'] for b in (1, 2, 3, 4)]
    length = max(np.max(np.abs(q[trans])), max(gammas), 1e-6)
    lever = max(params[f'layout.l{i}'] for i in range(1, 6))
    h = np.full(L.N_DOF, 1e-9 * length)
    h[list(L.ROTATIONAL_DOFS)] /= lever
    return h


def _tangent_stiffness(f, q, h):
    """-dF/dq by central differences, symmetrised (the forces at rest derive from a potential)."""
    K = np.empty((L.N_DOF, L.N_DOF))
    for j in range(L.N_DOF):
        e = np.zeros(L.N_DOF)
        e[j] = h[j]
        K[:, j] = (f(q - e) - f(q + e)) / (2 * h[j])
    return 0.5 * (K + K.T)


def _line_search(f, q, p, g0):
    """Step length s where F(q + s p) . p reaches (about) zero: the minimum along the line."""
    s_lo, g_lo, s_hi, g_hi = 0.0, g0, None, None
    s = 1.0
    for _ in range(60):
        gs = float(f(q + s * p) @ p)
        if not math.isfinite(gs):
            s_hi, g_hi = s, -math.inf
        elif abs(gs) <= 0.1 * g0:
            return s
        elif gs > 0:
            s_lo, g_lo = s, gs
        else:
            s_hi, g_hi = s, gs
        if s_hi is None:
            s *= 4.0
            if s > 1e8:
                return s_lo
            continue
        width = s_hi - s_lo
        if math.isfinite(g_hi):    # secant, kept inside the bracket's middle 80 %
            s = s_lo + width * min(max(g_lo / (g_lo - g_hi), 0.1), 0.9)
        else:
            s = s_lo + 0.5 * width
    return s_lo if s_lo > 0 else s


def _relax(f, q, params, tol, floor=1e-6, max_iter=600, patience=25):
    """Damped Newton / pseudo-transient relaxation from q; returns the best (q, max |F|).

    Runs to ``tol``, or stops once the residual is below ``floor`` and ``patience``
    iterations have not halved it (roundoff with very stiff contacts sets that limit)."""
    inv_sqrt_m = 1.0 / np.sqrt(params.mass_vector())
    F = f(q)
    res = np.max(np.abs(F))
    best_q, best_res, mark, since = q, res, res, 0
    rho = 1e-2                 # pseudo-transient damping mu, relative to the largest K / M
    behind = before = None     # the iterates one and two steps back
    for _ in range(max_iter):
        if not res > tol:
            break
        if since >= patience and best_res <= floor:
            break
        Ks = _tangent_stiffness(f, q, _steps(params, q)) * np.outer(inv_sqrt_m, inv_sqrt_m)
        lam, V = np.linalg.eigh(Ks)
        mu = rho * max(lam[-1], 1e-300)
        lam = np.maximum(lam, 0.0)
        p = inv_sqrt_m * (V @ ((V.T @ (inv_sqrt_m * F)) / (lam + mu)))
        g0 = float(F @ p)
        if not g0 > 0:
            break
        s = _line_search(f, q, p, g0)
        if s > 0.0:
            q = q + s * p
            F = f(q)
            # Parallel tangents: a zigzag between two contact sets (steps alternately too
            # long and too short) is cut short by a search along the last two steps' sum.
            if behind is not None:
                a = q - behind
                ga = float(F @ a)
                if ga > 0:
                    q = q + _line_search(f, q, a, ga) * a
                    F = f(q)
            res = np.max(np.abs(F))
        behind, before = before, q
        if res < best_res:
            best_q, best_res = q, res
        if best_res < 0.5 * mark:
            mark, since = best_res, 0
        else:
            since += 1
        # Full (or longer) steps: trust the tangent more; cut steps: damp more.
        rho *= 0.1 if s >= 0.5 else 10.0 if s < 0.1 else 1.0
        rho = min(max(rho, 1e-13), 1.0)
    return best_q, best_res


def _check_within_limits(q, params):
    """The simulator calls any |q| beyond the divergence limit diverged (tilts at the far end)."""
    lim = params['simulation.divergence_limit']
    lever = max(params[f'layout.l{i}'] for i in range(1, 6))
    bounds = np.full(L.N_DOF, lim)
    bounds[list(L.ROTATIONAL_DOFS)] = lim / lever
    worst = int(np.argmax(np.abs(q) / bounds))
    if not abs(q[worst]) <= bounds[worst]:
        raise StaticSolveError(
            f'the static equilibrium lies beyond the divergence limit: {L.DOF_NAMES[worst]} = '
            f'{q[worst]:.4g} (bound {bounds[worst]:.4g}, simulation.divergence_limit = {lim:g} '
            f'm); supports or contacts are too soft for the load')


def static_equilibrium(params: ModelParameters, tol: float = 1e-9) -> np.ndarray:
    """Positions q (14) of the static equilibrium, residual below ``tol`` N (or N m).

    Raises ``StaticSolveError`` with the reason when the set has no usable equilibrium.
    """
    _check_determinate(params)
    P = params.scalar_vector()
    B = params.bearing_table()
    f = _residual_function(params, P, B)
    try:
        q = chain_guess(params, max_deflection=10 * params['simulation.divergence_limit'])
    except (StaticSolveError, ValueError, ArithmeticError):
        q = np.zeros(L.N_DOF)      # contacts too soft to invert: relax from the centre
    with np.errstate(all='ignore'):
        res = np.max(np.abs(f(q)))
        if not res <= tol:
            q, res = _relax(f, q, params, tol, floor=max(tol, ACCEPT_N))
        if not res <= tol:         # roundoff floor: let MINPACK polish the last digits
            sol = optimize.root(f, q, method='hybr', options={'xtol': 1e-15})
            res_polish = np.max(np.abs(f(sol.x)))
            if res_polish < res:
                q, res = sol.x, res_polish
    if not math.isfinite(res) or res > max(tol, ACCEPT_N):
        _check_within_limits(q, params)
        worst = L.DOF_NAMES[int(np.argmax(np.abs(f(q))))]
        raise StaticSolveError(f'static equilibrium not found: residual {res:.3g} N '
                               f'(largest on {worst})')
    _check_within_limits(q, params)
    return q
