"""Compiled kernels: the right-hand side of docs/model.md §5 and the fixed-step RK4 block.

Everything here is numba ``njit`` with ``cache=True`` (compiled once per machine, then loaded
from the cache) and allocates nothing: the caller owns every array. The Python side lives in
``simulator.py``; index constants come from ``layout.py``.

How the hot path stays fast without changing the physics:
* inside the step, the right-hand side works on tuples of scalars (state, sin/cos, parameters),
  never on arrays: numba reference-counts every array handed to a function, even an inlined one,
  and those atomic operations took 60 % of the time before this layout (perf);
* the balls of a bearing follow ball 1 by a fixed rotation of 2 pi / N_b (no sin/cos per ball),
  with an even N_b ball j + N_b / 2 is ball j's direction negated, and d^1.5 is d sqrt(d);
* the forcing angles' sin/cos are rotated by small-angle series from step to step and evaluated
  exactly once per output sample, which also keeps results independent of the block size;
* every fault (race defects, rub contacts; docs/faults.md) sits behind a branch on its own
  switch, so a switched-off fault adds a predicted-not-taken branch and nothing else, and the
  trajectory stays bit for bit what it was without the fault code.
"""
import math

import numpy as np
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

from .layout import (
    A_CAGE1, A_PSI_I, A_ROT_I, A_ROT_II, B_CAGE_I, B_CAGE_II, B_CB, B_COS_STEP, B_DEFECT,
    B_DI_ANG0, B_DI_DEPTH, B_DI_HALF, B_DI_K, B_DO_ANG0, B_DO_DEPTH, B_DO_HALF, B_DO_K, B_EXP,
    B_GAMMA, B_NB, B_SIN_STEP, B_SPACING, C_P1, C_P2, C_P4, D_ACCEL, D_OMEGA, D_TARGET, DIR_II,
    E_I, E_II, GRAV, JP_I, JP_II, K_P1, K_P2, K_P4, A_P1, A_P2, A_P4, L1, L2, L3, L4, L5, M_I,
    M_II, M_P1, M_P2, M_P4, N_ANGLES, N_BEARINGS, N_DOF, N_P, N_STATE, N_TRIG, OX_P1, OX_P2,
    OX_P4, OY_P1, OY_P2, OY_P4, R_C, R_GAP, R_K, R_MU, R_RADIUS, RUB_INNER, RUB_OUTER,
    RUB_SHAFTS, STATUS_DIVERGED, STATUS_OK,
)

TWO_PI = 2.0 * math.pi
# Friction sign smoothed as tanh(v / RUB_SLIP_SPEED): below 1 cm/s of slip the friction force
# fades to zero instead of jumping (docs/faults.md); far below any surface speed of the rig.
RUB_SLIP_SPEED = 0.01
# A crowned roller touches as a point before its contact spreads over the roller length: below
# ROLLER_POINT_DEFLECTION the 10/9 line-contact law is continued by a point-contact-like
# u [16/9 x^1.5 - 7/9 x^2], x = d / d0, which meets it with value and slope at d0. This keeps
# the curvature integrable at first contact, as for a ball; the pure 10/9 law's d^(-8/9)
# there costs RK4 its order (docs/faults.md, rollers).
ROLLER_POINT_DEFLECTION = 0.1e-6
ROLLER_POINT_FORCE = ROLLER_POINT_DEFLECTION ** (10.0 / 9.0)   # times C: the force at d0

# No 'nnan'/'ninf': the divergence check must still see NaN and inf.
FAST = {'nsz', 'arcp', 'contract', 'reassoc'}


# The per-element laws are left to LLVM to inline (they are small, it does). Inlined at numba's
# IR level as well, the paired loops' 6 copies per bearing, times 4 bearings, at every call of
# the right-hand side, made a cold rig start take 6 min and 4 GB; both kernels now compile in
# about 3 min (2:40 and 3:12 here), at the same speed (0.795x of e45f191's block,
# benchmarks/bench_kernel_ab.py).
@njit(cache=True, fastmath=FAST)
def roller_force(cb, d):
    """Contact force of one roller at deflection d > 0 (N)."""
    if d >= ROLLER_POINT_DEFLECTION:
        return cb * d ** (10.0 / 9.0)
    x = d / ROLLER_POINT_DEFLECTION
    return cb * ROLLER_POINT_FORCE * x * (16.0 / 9.0 * math.sqrt(x) - 7.0 / 9.0 * x)


@njit(cache=True, fastmath=FAST)
def ball_contact(d, c, s, cb, fx, fy, load):
    """(fx, fy, load) plus a ball at deflection d along (c, s) if it touches (Hertz d^1.5)."""
    if d > 0.0:
        f = cb * d * math.sqrt(d)
        return fx - f * c, fy - f * s, load + f
    return fx, fy, load


@njit(cache=True, fastmath=FAST)
def roller_contact(d, c, s, cb, fx, fy, load):
    """``ball_contact`` for a roller (``roller_force``)."""
    if d > 0.0:
        f = roller_force(cb, d)
        return fx - f * c, fy - f * s, load + f
    return fx, fy, load


@njit(cache=True, inline='always', fastmath=FAST)
def bearing_force(dx, dy, cos0, sin0, bt):
    """Force on the inner-ring body of one bearing (docs/model.md §3) for Delta = (dx, dy).

    cos0, sin0: cage angle of ball 1; bt: the bearing's tuple (``bearing_tuples``).
    Returns (Fx, Fy, total ball load).
    """
    nb = int(bt[0])
    cb = bt[1]
    gamma = bt[2]
    cstep = bt[4]
    sstep = bt[5]
    fx = 0.0
    fy = 0.0
    load = 0.0
    c = cos0
    s = sin0
    # With an even count, ball j + N_b/2 sits opposite ball j, along (-c, -s) exactly, so
    # half as many rotations do; they form a serial chain (each waits on the one before),
    # which set the pace: the S2 block takes 0.79x the time (benchmarks/bench_kernel_ab.py).
    # Four separate loops keep the law and the parity branches out of the loop bodies.
    if bt[3] == 1.5 and nb % 2 == 0:
        for _ in range(nb // 2):
            p = dx * c + dy * s
            fx, fy, load = ball_contact(p - gamma, c, s, cb, fx, fy, load)
            fx, fy, load = ball_contact(-p - gamma, -c, -s, cb, fx, fy, load)
            c, s = c * cstep - s * sstep, s * cstep + c * sstep
    elif bt[3] == 1.5:
        for _ in range(nb):
            fx, fy, load = ball_contact(dx * c + dy * s - gamma, c, s, cb, fx, fy, load)
            c, s = c * cstep - s * sstep, s * cstep + c * sstep
    elif nb % 2 == 0:           # roller bearing (10/9)
        for _ in range(nb // 2):
            p = dx * c + dy * s
            fx, fy, load = roller_contact(p - gamma, c, s, cb, fx, fy, load)
            fx, fy, load = roller_contact(-p - gamma, -c, -s, cb, fx, fy, load)
            c, s = c * cstep - s * sstep, s * cstep + c * sstep
    else:
        for _ in range(nb):
            fx, fy, load = roller_contact(dx * c + dy * s - gamma, c, s, cb, fx, fy, load)
            c, s = c * cstep - s * sstep, s * cstep + c * sstep
    return fx, fy, load


@njit(cache=True, inline='always', fastmath=FAST)
def defect_hit(cage, defect_angle, spacing, nb, half, kfac, depth):
    """(ball index, depth at that ball) of the one ball inside a race defect, else (-1, 0).

    Ball j sits at cage + j spacing; the defect spans defect_angle +- half (half <= spacing / 2
    keeps it to one ball) with the half-sine profile depth cos(kfac phi), kfac = pi / width.
    """
    k = math.floor((defect_angle - cage) / spacing + 0.5)
    phi = cage + k * spacing - defect_angle
    if depth > 0.0 and abs(phi) < half:
        j = int(k) % nb
        return j, depth * math.cos(kfac * phi)
    return -1, 0.0


@njit(cache=True, inline='always', fastmath=FAST)
def bearing_force_faults(dx, dy, cos0, sin0, bt, cage, ring_in, ring_out):
    """``bearing_force`` with the local race defects of the bearing's tuple.

    cage: angle of ball 1 (any representative mod 2 pi / N_b); ring_in, ring_out: angles of the
    inner and outer ring about +z (0 for a ring fixed in a pedestal). A ball inside a defect
    loses contact deflection by the local depth (docs/faults.md). No defect: ``bearing_force``.
    """
    if bt[6] == 0.0:
        return bearing_force(dx, dy, cos0, sin0, bt)
    nb = int(bt[0])
    cb = bt[1]
    gamma = bt[2]
    ball = bt[3] == 1.5
    cstep = bt[4]
    sstep = bt[5]
    spacing = bt[7]
    ji, hi = defect_hit(cage, ring_in + bt[11], spacing, nb, bt[9], bt[10], bt[8])
    jo, ho = defect_hit(cage, ring_out + bt[15], spacing, nb, bt[13], bt[14], bt[12])
    fx = 0.0
    fy = 0.0
    load = 0.0
    c = cos0
    s = sin0
    for j in range(nb):
        d = dx * c + dy * s - gamma
        if j == ji:
            d -= hi
        if j == jo:
            d -= ho
        if ball:
            fx, fy, load = ball_contact(d, c, s, cb, fx, fy, load)
        else:
            fx, fy, load = roller_contact(d, c, s, cb, fx, fy, load)
        c, s = c * cstep - s * sstep, s * cstep + c * sstep
    return fx, fy, load


@njit(cache=True, inline='always', fastmath=FAST)
def rub_force(x, y, vx, vy, surface_speed, P, base):
    """Force (Fx, Fy) of a rub contact on the rotor at relative position (x, y), velocity (vx, vy).

    Normal force k (r - gap) + c dr/dt beyond the gap (never pulling), Coulomb friction
    mu F_n opposing the slip speed surface_speed + tangential orbit speed, sign smoothed by tanh.
    Returns (0, 0, False) when the rotor does not touch.
    """
    gap = P[base + R_GAP]
    r2 = x * x + y * y
    if r2 <= gap * gap:
        return 0.0, 0.0, False
    r = math.sqrt(r2)
    nx = x / r
    ny = y / r
    fn = P[base + R_K] * (r - gap) + P[base + R_C] * (vx * nx + vy * ny)
    if fn <= 0.0:
        return 0.0, 0.0, False
    slip = surface_speed + (vy * nx - vx * ny)
    ft = -P[base + R_MU] * fn * math.tanh(slip / RUB_SLIP_SPEED)
    return -fn * nx - ft * ny, -fn * ny + ft * nx, True


@njit(cache=True, inline='always', fastmath=FAST)
def add_rubs(Q, z, wI, wII, P):
    """Q plus the forces of the rub contacts that touch (Q itself, untouched, if none does)."""
    v = N_DOF
    r0 = r1 = r4 = r5 = 0.0     # forces on rotor I and II at their centre planes
    sx = sy = 0.0               # rotor I against rotor II at the intershaft station
    touched = False
    if P[RUB_INNER + R_K] > 0.0:
        rx, ry, touch = rub_force(z[0], z[1], z[v], z[v + 1], wI * P[RUB_INNER + R_RADIUS], P,
                                  RUB_INNER)
        if touch:
            r0, r1, touched = rx, ry, True
    if P[RUB_OUTER + R_K] > 0.0:
        rx, ry, touch = rub_force(z[4], z[5], z[v + 4], z[v + 5],
                                  wII * P[RUB_OUTER + R_RADIUS], P, RUB_OUTER)
        if touch:
            r4, r5, touched = rx, ry, True
    l3 = P[L3]
    l5 = P[L5]
    if P[RUB_SHAFTS + R_K] > 0.0:
        # Relative motion u_I(-l3) - u_II(+l5), as for bearing 3; slip of the two surfaces.
        rx, ry, touch = rub_force(
            (z[0] - l3 * z[3]) - (z[4] + l5 * z[7]), (z[1] + l3 * z[2]) - (z[5] - l5 * z[6]),
            (z[v] - l3 * z[v + 3]) - (z[v + 4] + l5 * z[v + 7]),
            (z[v + 1] + l3 * z[v + 2]) - (z[v + 5] - l5 * z[v + 6]),
            (wI - wII) * P[RUB_SHAFTS + R_RADIUS], P, RUB_SHAFTS)
        if touch:
            sx, sy, touched = rx, ry, True
    if not touched:
        return Q
    # Moments of a force at lever a: Mx = -a Fy, My = a Fx (docs/model.md §2).
    return (Q[0] + r0 + sx, Q[1] + r1 + sy, Q[2] + l3 * sy, Q[3] - l3 * sx,
            Q[4] + r4 - sx, Q[5] + r5 - sy, Q[6] + l5 * sy, Q[7] - l5 * sx,
            Q[8], Q[9], Q[10], Q[11], Q[12], Q[13])


@njit(cache=True, inline='always', fastmath=FAST)
def forces_tuple(z, cs, sn, wI, wII, wdI, wdII, P, Bt, ga, faults):
    """Generalised forces (M qdd = Q, gyroscopic terms on the right) on tuples.

    z: 28-state tuple; cs/sn: cos/sin of [psi_I, psi_II, cage_1..cage_4]; P: parameter tuple;
    Bt: four bearing tuples; ga: angles (ring I, ring II, cage_1..cage_4), rad about +z, used
    only by race defects. wII, wdII are signed (about +z): negative for a counter-rotating
    rotor II. ``faults`` (a constant at every call site) adds race defects and rub contacts;
    without it the arithmetic is exactly that of the fault-free model. Tuples are indexed only
    by constants: a tuple indexed by a runtime value is copied to the stack on every access.
    Returns (Q as a 14-tuple, per-bearing total ball load as a 4-tuple).
    """
    l1 = P[L1]
    l2 = P[L2]
    l3 = P[L3]
    l4 = P[L4]
    l5 = P[L5]
    xI, yI, txI, tyI = z[0], z[1], z[2], z[3]
    xII, yII, txII, tyII = z[4], z[5], z[6], z[7]
    x1, y1, x2, y2, x4, y4 = z[8], z[9], z[10], z[11], z[12], z[13]
    if faults:
        # Inner rings: rotor I for bearings 1-3, rotor II for bearing 4; outer rings: the
        # pedestals (fixed, angle 0) except bearing 3's, which turns with rotor II.
        f1x, f1y, q1 = bearing_force_faults(xI - l1 * tyI - x1, yI + l1 * txI - y1, cs[2],
                                            sn[2], Bt[0], ga[2], ga[0], 0.0)
        f2x, f2y, q2 = bearing_force_faults(xI + l2 * tyI - x2, yI - l2 * txI - y2, cs[3],
                                            sn[3], Bt[1], ga[3], ga[0], 0.0)
        f3x, f3y, q3 = bearing_force_faults((xI - l3 * tyI) - (xII + l5 * tyII),
                                            (yI + l3 * txI) - (yII - l5 * txII), cs[4], sn[4],
                                            Bt[2], ga[4], ga[0], ga[1])
        f4x, f4y, q4 = bearing_force_faults(xII - l4 * tyII - x4, yII + l4 * txII - y4, cs[5],
                                            sn[5], Bt[3], ga[5], ga[1], 0.0)
    else:
        f1x, f1y, q1 = bearing_force(xI - l1 * tyI - x1, yI + l1 * txI - y1, cs[2], sn[2],
                                     Bt[0])
        f2x, f2y, q2 = bearing_force(xI + l2 * tyI - x2, yI - l2 * txI - y2, cs[3], sn[3],
                                     Bt[1])
        f3x, f3y, q3 = bearing_force((xI - l3 * tyI) - (xII + l5 * tyII),
                                     (yI + l3 * txI) - (yII - l5 * txII), cs[4], sn[4], Bt[2])
        f4x, f4y, q4 = bearing_force(xII - l4 * tyII - x4, yII + l4 * txII - y4, cs[5], sn[5],
                                     Bt[3])

    g = P[GRAV]
    meI = P[M_I] * P[E_I]
    meII = P[M_II] * P[E_II]
    w2I = wI * wI
    w2II = wII * wII
    jpI = P[JP_I]
    jpII = P[JP_II]
    # Supports: springs about their rest points (offsets 0 leave x - 0.0 = x bit for bit).
    e1x = x1 - P[OX_P1]
    e1y = y1 - P[OY_P1]
    e2x = x2 - P[OX_P2]
    e2y = y2 - P[OY_P2]
    e4x = x4 - P[OX_P4]
    e4y = y4 - P[OY_P4]
    s1 = P[K_P1] + P[A_P1] * (e1x * e1x + e1y * e1y)
    s2 = P[K_P2] + P[A_P2] * (e2x * e2x + e2y * e2y)
    s4 = P[K_P4] + P[A_P4] * (e4x * e4x + e4y * e4y)
    v = N_DOF
    Q = (
        # Rotor I: x, y, thx, thy.
        f1x + f2x + f3x + meI * (w2I * cs[0] + wdI * sn[0]),
        f1y + f2y + f3y + meI * (w2I * sn[0] - wdI * cs[0]) - P[M_I] * g,
        l1 * f1y - l2 * f2y + l3 * f3y - jpI * wI * z[v + 3] - jpI * wdI * tyI,
        -l1 * f1x + l2 * f2x - l3 * f3x + jpI * wI * z[v + 2],
        # Rotor II: bearing 3 acts on it with the opposite force.
        f4x - f3x + meII * (w2II * cs[1] + wdII * sn[1]),
        f4y - f3y + meII * (w2II * sn[1] - wdII * cs[1]) - P[M_II] * g,
        l4 * f4y + l5 * f3y - jpII * wII * z[v + 7] - jpII * wdII * tyII,
        -l4 * f4x - l5 * f3x + jpII * wII * z[v + 6],
        # Pedestals on cubic elastic supports with viscous dampers.
        -f1x - s1 * e1x - P[C_P1] * z[v + 8],
        -f1y - s1 * e1y - P[C_P1] * z[v + 9] - P[M_P1] * g,
        -f2x - s2 * e2x - P[C_P2] * z[v + 10],
        -f2y - s2 * e2y - P[C_P2] * z[v + 11] - P[M_P2] * g,
        -f4x - s4 * e4x - P[C_P4] * z[v + 12],
        -f4y - s4 * e4y - P[C_P4] * z[v + 13] - P[M_P4] * g,
    )
    if faults:
        Q = add_rubs(Q, z, wI, wII, P)
    return Q, (q1, q2, q3, q4)


@njit(cache=True, inline='always')
def _bearing_row(B, b):
    return (B[b, B_NB], B[b, B_CB], B[b, B_GAMMA], B[b, B_EXP], B[b, B_COS_STEP],
            B[b, B_SIN_STEP], B[b, B_DEFECT], B[b, B_SPACING],
            B[b, B_DI_DEPTH], B[b, B_DI_HALF], B[b, B_DI_K], B[b, B_DI_ANG0],
            B[b, B_DO_DEPTH], B[b, B_DO_HALF], B[b, B_DO_K], B[b, B_DO_ANG0])


@njit(cache=True, inline='always')
def bearing_tuples(B):
    """Per-bearing tuples from the table: (n_balls, C_b, gamma_0, n, cos, sin of 2 pi / N_b,
    defect switch, 2 pi / N_b, then depth, half width, pi / width, angle of the inner-race and
    of the outer-race defect)."""
    return (_bearing_row(B, 0), _bearing_row(B, 1), _bearing_row(B, 2), _bearing_row(B, 3))


@njit(cache=True)
def generalized_forces_at(z, angles, wI, wII, wdI, wdII, P, B, out, loads):
    """Q and ball loads at given angles: [psi_I, psi_II, cage_1..cage_4, ring I, ring II].

    All angles and speeds signed about +z (physical), every fault included; for tests.
    """
    cs = (math.cos(angles[0]), math.cos(angles[1]), math.cos(angles[2]), math.cos(angles[3]),
          math.cos(angles[4]), math.cos(angles[5]))
    sn = (math.sin(angles[0]), math.sin(angles[1]), math.sin(angles[2]), math.sin(angles[3]),
          math.sin(angles[4]), math.sin(angles[5]))
    ga = (angles[6], angles[7], angles[2], angles[3], angles[4], angles[5])
    Q, qb = forces_tuple(to_fixed_tuple(z, N_STATE), cs, sn, wI, wII, wdI, wdII,
                         to_fixed_tuple(P, N_P), bearing_tuples(B), ga, True)
    for i in range(N_DOF):
        out[i] = Q[i]      # runtime tuple index: fine outside the hot loop
    for b in range(N_BEARINGS):
        loads[b] = qb[b]


@njit(cache=True)
def _generalized_forces(z, cosv, sinv, wI, wII, wdI, wdII, P, B, out, loads):
    ga = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    Q, qb = forces_tuple(to_fixed_tuple(z, N_STATE), to_fixed_tuple(cosv, N_TRIG),
                         to_fixed_tuple(sinv, N_TRIG), wI, wII, wdI, wdII,
                         to_fixed_tuple(P, N_P), bearing_tuples(B), ga, False)
    for i in range(N_DOF):
        out[i] = Q[i]
    for b in range(N_BEARINGS):
        loads[b] = qb[b]


@njit(cache=True)
def _generalized_forces_faults(z, cosv, sinv, wI, wII, wdI, wdII, P, B, out, loads):
    ga = (0.0, 0.0, math.atan2(sinv[2], cosv[2]), math.atan2(sinv[3], cosv[3]),
          math.atan2(sinv[4], cosv[4]), math.atan2(sinv[5], cosv[5]))
    Q, qb = forces_tuple(to_fixed_tuple(z, N_STATE), to_fixed_tuple(cosv, N_TRIG),
                         to_fixed_tuple(sinv, N_TRIG), wI, wII, wdI, wdII,
                         to_fixed_tuple(P, N_P), bearing_tuples(B), ga, True)
    for i in range(N_DOF):
        out[i] = Q[i]
    for b in range(N_BEARINGS):
        loads[b] = qb[b]


def faults_active(P, B):
    """Whether a race defect or a rub contact is switched on (the fault kernel is needed)."""
    return bool(np.any(B[:, B_DEFECT] > 0.0)
                or any(P[base + R_K] > 0.0 for base in (RUB_INNER, RUB_OUTER, RUB_SHAFTS)))


def generalized_forces(z, cosv, sinv, wI, wII, wdI, wdII, P, B, out, loads):
    """Q (into ``out``) and ball loads for Python callers (statics, tests).

    cosv/sinv: of [psi_I, psi_II, cage_1..cage_4]; speeds signed about +z; the rings at their
    t = 0 angle (0), so a race defect sits where its angle parameter puts it.
    """
    fn = _generalized_forces_faults if faults_active(P, B) else _generalized_forces
    fn(z, cosv, sinv, wI, wII, wdI, wdII, P, B, out, loads)


@njit(cache=True, inline='always')
def drive_eval(omega0, target, accel, tau):
    """Speed drive over [0, tau]: approach target at |d omega/dt| = accel, then hold.

    Returns (angle advanced, speed at tau, acceleration at tau). Exact for constant speeds,
    linear ramps and setpoint following with an acceleration limit.
    """
    diff = target - omega0
    if diff == 0.0:
        return omega0 * tau, omega0, 0.0
    a = accel if diff > 0.0 else -accel
    t_reach = diff / a
    if tau < t_reach:
        return omega0 * tau + 0.5 * a * tau * tau, omega0 + a * tau, a
    return omega0 * t_reach + 0.5 * a * t_reach * t_reach + target * (tau - t_reach), target, 0.0


@njit(cache=True, inline='always')
def drive_time_of_angle(omega0, target, accel, angle):
    """Inverse of drive_eval: the tau at which the advanced angle equals ``angle`` (>= 0)."""
    diff = target - omega0
    if diff != 0.0:
        a = accel if diff > 0.0 else -accel
        t_reach = diff / a
        angle_reach = omega0 * t_reach + 0.5 * a * t_reach * t_reach
        if angle < angle_reach:
            # Stable root of 0.5 a tau^2 + omega0 tau - angle = 0.
            return 2.0 * angle / (omega0 + math.sqrt(omega0 * omega0 + 2.0 * a * angle))
        return t_reach + (angle - angle_reach) / target
    return angle / omega0


@njit(cache=True, inline='always')
def rotate_small(c0, s0, d):
    """(cos, sin) of (theta0 + d) from those of theta0, for |d| <= 0.1 rad (series to 1e-17)."""
    d2 = d * d
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 / 40320.0)))
    sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0 - d2 / 362880.0))))
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@njit(cache=True, nogil=True, fastmath=FAST)
def advance_block(z, ang, drive, P, B, inv_mass, periods, limits, n_samples, steps_per_sample,
                  dt, W, out_probe, out_q, out_speed, out_angle, out_load, out_accel, kp_times,
                  kp_count, work, ztmp, status):
    """The fault-free model (``_advance``): no race defect, no rub contact switched on."""
    return _advance(z, ang, drive, P, B, inv_mass, periods, limits, n_samples,
                    steps_per_sample, dt, W, out_probe, out_q, out_speed, out_angle, out_load,
                    out_accel, kp_times, kp_count, work, ztmp, status, False)


@njit(cache=True, nogil=True, fastmath=FAST)
def advance_block_faults(z, ang, drive, P, B, inv_mass, periods, limits, n_samples,
                         steps_per_sample, dt, W, out_probe, out_q, out_speed, out_angle,
                         out_load, out_accel, kp_times, kp_count, work, ztmp, status):
    """The model with race defects and rub contacts (``_advance``)."""
    return _advance(z, ang, drive, P, B, inv_mass, periods, limits, n_samples,
                    steps_per_sample, dt, W, out_probe, out_q, out_speed, out_angle, out_load,
                    out_accel, kp_times, kp_count, work, ztmp, status, True)


@njit(cache=True, inline='always', fastmath=FAST)
def _advance(z, ang, drive, P, B, inv_mass, periods, limits, n_samples, steps_per_sample,
             dt, W, out_probe, out_q, out_speed, out_angle, out_load, out_accel, kp_times,
             kp_count, work, ztmp, status, faults):
    """Advance ``n_samples * steps_per_sample`` RK4 steps, sampling before each sample period.

    z (28), ang (8) and drive (2 x 3) are the persistent state, updated in place, so the
    result does not depend on how a run is cut into blocks. Outputs per sample i:
    out_probe[i] = W @ q, out_q[i] = q, out_speed[i] = (omega_I, omega_II) and
    out_angle[i] = rotor angles mod 2 pi, both about +z (rotor II's negative / running down
    when it counter-rotates), out_load[i] = total ball load per bearing (N),
    out_accel[i] = absolute pedestal accelerations (x1, y1, x2, y2, x4, y4), m/s^2: the
    right-hand side at the sample, i.e. RK4's first stage of the step that starts there (read
    from the slopes, not recomputed: recomputing them at the sample changed fastmath's
    instruction choices in the step, and with them the last bits of the trajectory).
    Keyphasor crossings (rotor angle through 0 mod 2 pi, either sense of rotation) land in
    kp_times[r, kp_count[r]] as times relative to the block start (s), interpolated inside the
    step. The drive and ang[A_ROT_*] hold speed magnitudes and angles turned; P[DIR_II] turns
    rotor II's into signed ones for the physics.
    status[0] = STATUS_OK or STATUS_DIVERGED, status[1] = step index in the block,
    status[2] = state index that left its limit. Returns the number of samples completed.
    The kernel releases the GIL: the ROS node's callbacks run while a block is stepped.
    ``faults`` is a constant per entry point: the fault-free kernel is compiled without a trace
    of the fault code, so switching every fault off gives the old model bit for bit.
    """
    n_probe = W.shape[0]
    Pt = to_fixed_tuple(P, N_P)
    Bt = bearing_tuples(B)
    # Rotor II's sense as a sign flip, never as a product: a multiplication by 1.0 would let
    # fastmath re-associate the products it enters and change the co-rotating results' bits.
    backwards = P[DIR_II] < 0.0
    any_defect = faults and (B[0, B_DEFECT] + B[1, B_DEFECT] + B[2, B_DEFECT]
                             + B[3, B_DEFECT]) > 0.0
    # work rows: 0-3 RK4 slopes, 5-10 cos/sin at t, t + dt/2, t + dt, 11-12 the angle
    # increments at t + dt/2, t + dt (defects only); ztmp: the stage state.
    K = work
    half = 0.5 * dt
    sixth = dt / 6.0
    step = 0
    status[0] = STATUS_OK
    kp_count[0] = 0
    kp_count[1] = 0
    for i in range(n_samples):
        # Exact sin/cos at every sample start keeps the per-step rotations from drifting.
        for k in range(N_TRIG):
            work[5, k] = math.cos(ang[A_PSI_I + k])
            work[6, k] = math.sin(ang[A_PSI_I + k])
        # Literal tuples in the hot path: to_fixed_tuple costs ~130 ns a call.
        zt = (z[0], z[1], z[2], z[3], z[4], z[5], z[6], z[7], z[8], z[9], z[10], z[11],
              z[12], z[13], z[14], z[15], z[16], z[17], z[18], z[19], z[20], z[21], z[22],
              z[23], z[24], z[25], z[26], z[27])
        cs = (work[5, 0], work[5, 1], work[5, 2], work[5, 3], work[5, 4], work[5, 5])
        sn = (work[6, 0], work[6, 1], work[6, 2], work[6, 3], work[6, 4], work[6, 5])
        if any_defect:
            ga = (ang[A_ROT_I], -ang[A_ROT_II] if backwards else ang[A_ROT_II], ang[A_CAGE1],
                  ang[A_CAGE1 + 1], ang[A_CAGE1 + 2], ang[A_CAGE1 + 3])
        else:
            ga = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        wII = -drive[1, D_OMEGA] if backwards else drive[1, D_OMEGA]
        Q, qb = forces_tuple(zt, cs, sn, drive[0, D_OMEGA], wII, 0.0, 0.0, Pt, Bt, ga, faults)
        for j in range(N_DOF):
            out_q[i, j] = z[j]
        for p in range(n_probe):
            acc = 0.0
            for j in range(N_DOF):
                acc += W[p, j] * z[j]
            out_probe[i, p] = acc
        out_speed[i, 0] = drive[0, D_OMEGA]
        out_speed[i, 1] = wII
        out_angle[i, 0] = ang[A_ROT_I]
        if not backwards or ang[A_ROT_II] == 0.0:
            out_angle[i, 1] = ang[A_ROT_II]
        else:
            out_angle[i, 1] = TWO_PI - ang[A_ROT_II]
        out_load[i, 0] = qb[0]
        out_load[i, 1] = qb[1]
        out_load[i, 2] = qb[2]
        out_load[i, 3] = qb[3]

        for sub in range(steps_per_sample):
            w0I = drive[0, D_OMEGA]
            w0II = drive[1, D_OMEGA]
            dpIh, wIh, wdIh = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], half)
            dpIIh, wIIh, wdIIh = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], half)
            dpI1, wI1, wdI1 = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], dt)
            dpII1, wII1, wdII1 = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], dt)
            wdI0 = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], 0.0)[2]
            wdII0 = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], 0.0)[2]
            for k in range(N_TRIG):
                if k == 0:
                    dh, d1 = dpIh, dpI1
                elif k == 1:
                    dh, d1 = (-dpIIh, -dpII1) if backwards else (dpIIh, dpII1)
                else:
                    cI = B[k - 2, B_CAGE_I]
                    cII = B[k - 2, B_CAGE_II]
                    dh, d1 = cI * dpIh + cII * dpIIh, cI * dpI1 + cII * dpII1
                work[7, k], work[8, k] = rotate_small(work[5, k], work[6, k], dh)
                work[9, k], work[10, k] = rotate_small(work[5, k], work[6, k], d1)
                work[11, k] = dh
                work[12, k] = d1

            for stage in range(4):
                if stage == 0:
                    r, wI, wII, wdI, wdII = 5, w0I, w0II, wdI0, wdII0
                    for j in range(N_STATE):
                        ztmp[j] = z[j]
                elif stage < 3:
                    r, wI, wII, wdI, wdII = 7, wIh, wIIh, wdIh, wdIIh
                    for j in range(N_STATE):
                        ztmp[j] = z[j] + half * K[stage - 1, j]
                else:
                    r, wI, wII, wdI, wdII = 9, wI1, wII1, wdI1, wdII1
                    for j in range(N_STATE):
                        ztmp[j] = z[j] + dt * K[2, j]
                if not any_defect:
                    ga = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                elif stage == 0:
                    ga = (ang[A_ROT_I], -ang[A_ROT_II] if backwards else ang[A_ROT_II],
                          ang[A_CAGE1], ang[A_CAGE1 + 1], ang[A_CAGE1 + 2], ang[A_CAGE1 + 3])
                else:
                    e = 11 if stage < 3 else 12
                    eI = dpIh if stage < 3 else dpI1
                    eII = dpIIh if stage < 3 else dpII1
                    eII = ang[A_ROT_II] + eII
                    ga = (ang[A_ROT_I] + eI, -eII if backwards else eII,
                          ang[A_CAGE1] + work[e, 2], ang[A_CAGE1 + 1] + work[e, 3],
                          ang[A_CAGE1 + 2] + work[e, 4], ang[A_CAGE1 + 3] + work[e, 5])
                # Literal tuples: a row view (work[r]) would be reference-counted.
                cs = (work[r, 0], work[r, 1], work[r, 2], work[r, 3], work[r, 4], work[r, 5])
                sn = (work[r + 1, 0], work[r + 1, 1], work[r + 1, 2], work[r + 1, 3],
                      work[r + 1, 4], work[r + 1, 5])
                zt = (ztmp[0], ztmp[1], ztmp[2], ztmp[3], ztmp[4], ztmp[5], ztmp[6],
                      ztmp[7], ztmp[8], ztmp[9], ztmp[10], ztmp[11], ztmp[12], ztmp[13],
                      ztmp[14], ztmp[15], ztmp[16], ztmp[17], ztmp[18], ztmp[19], ztmp[20],
                      ztmp[21], ztmp[22], ztmp[23], ztmp[24], ztmp[25], ztmp[26], ztmp[27])
                if backwards:
                    wII, wdII = -wII, -wdII
                Q, qb = forces_tuple(zt, cs, sn, wI, wII, wdI, wdII, Pt, Bt, ga, faults)
                for j in range(N_DOF):
                    K[stage, j] = ztmp[N_DOF + j]
                # Unrolled: Q is a tuple (constant indices only).
                K[stage, 14] = Q[0] * inv_mass[0]
                K[stage, 15] = Q[1] * inv_mass[1]
                K[stage, 16] = Q[2] * inv_mass[2]
                K[stage, 17] = Q[3] * inv_mass[3]
                K[stage, 18] = Q[4] * inv_mass[4]
                K[stage, 19] = Q[5] * inv_mass[5]
                K[stage, 20] = Q[6] * inv_mass[6]
                K[stage, 21] = Q[7] * inv_mass[7]
                K[stage, 22] = Q[8] * inv_mass[8]
                K[stage, 23] = Q[9] * inv_mass[9]
                K[stage, 24] = Q[10] * inv_mass[10]
                K[stage, 25] = Q[11] * inv_mass[11]
                K[stage, 26] = Q[12] * inv_mass[12]
                K[stage, 27] = Q[13] * inv_mass[13]
            if sub == 0:
                # Stage 1 of the sample's first step is the right-hand side at the sample.
                for k in range(6):
                    out_accel[i, k] = K[0, N_DOF + 8 + k]
            bad = -1
            for j in range(N_STATE):
                v = z[j] + sixth * (K[0, j] + 2.0 * (K[1, j] + K[2, j]) + K[3, j])
                z[j] = v
                if not (abs(v) < limits[j]):   # also true for NaN
                    bad = j

            # Keyphasor: rotor angle crossing 0 mod 2 pi inside this step.
            t_step = step * dt
            if ang[A_ROT_I] + dpI1 >= TWO_PI and kp_count[0] < kp_times.shape[1]:
                tau = drive_time_of_angle(w0I, drive[0, D_TARGET], drive[0, D_ACCEL],
                                          TWO_PI - ang[A_ROT_I])
                kp_times[0, kp_count[0]] = t_step + tau
                kp_count[0] += 1
            if ang[A_ROT_II] + dpII1 >= TWO_PI and kp_count[1] < kp_times.shape[1]:
                tau = drive_time_of_angle(w0II, drive[1, D_TARGET], drive[1, D_ACCEL],
                                          TWO_PI - ang[A_ROT_II])
                kp_times[1, kp_count[1]] = t_step + tau
                kp_count[1] += 1

            # Advance and wrap the angle accumulators; carry the t + dt trig to the next step.
            ang[A_PSI_I] += dpI1
            ang[A_PSI_I + 1] += -dpII1 if backwards else dpII1
            for b in range(N_BEARINGS):
                ang[A_CAGE1 + b] += B[b, B_CAGE_I] * dpI1 + B[b, B_CAGE_II] * dpII1
            ang[A_ROT_I] += dpI1
            ang[A_ROT_II] += dpII1
            for k in range(N_ANGLES):
                if ang[k] >= periods[k] or ang[k] < 0.0:    # < 0: turning backwards
                    ang[k] -= periods[k] * math.floor(ang[k] / periods[k])
            for k in range(N_TRIG):
                work[5, k] = work[9, k]
                work[6, k] = work[10, k]
            drive[0, D_OMEGA] = wI1
            drive[1, D_OMEGA] = wII1
            step += 1
            if bad >= 0:
                status[0] = STATUS_DIVERGED
                status[1] = step
                status[2] = bad
                return i
    return n_samples


def empty_work():
    """Scratch space for advance_block (allocated once per simulator)."""
    return np.zeros((13, N_STATE))
