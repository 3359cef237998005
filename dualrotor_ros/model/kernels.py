"""Compiled kernels: the right-hand side of MODEL-SPEC section 5 and the fixed-step RK4 block.

Everything here is numba ``njit`` with ``cache=True`` (compiled once per machine, then loaded
from the cache) and allocates nothing: the caller owns every array. The Python side lives in
``simulator.py``; index constants come from ``layout.py``.

Speed-ups that keep the physics exact:
* the ball loop runs in the cage frame against a fixed table of ball offsets, so it has
  independent iterations that vectorise and needs no sin/cos per ball;
* the forcing angles' sin/cos are rotated by small-angle series between exact evaluations;
* d * sqrt(d) instead of d ** 1.5 for ball bearings;
* everything called per step is inlined: a numba call with array arguments pays reference
  counting on every array (measured: 130 of 180 ns per right-hand side).
"""
import math

import numpy as np
from numba import njit

from .layout import (
    A_CAGE1, A_PSI_I, A_PSI_II, A_ROT_I, A_ROT_II, B_CAGE0, B_CAGE_I, B_CAGE_II, B_CB,
    B_EXP, B_GAMMA, B_NB, C_P1, C_P2, C_P4, D_ACCEL, D_OMEGA, D_TARGET,
    E_I, E_II, GRAV, JD_I, JD_II, JP_I, JP_II, K_P1, K_P2, K_P4, A_P1, A_P2, A_P4, L1, L2, L3,
    L4, L5, M_I, M_II, M_P1, M_P2, M_P4, N_ANGLES, N_BEARINGS, N_DOF, N_STATE, N_TRIG,
    STATUS_DIVERGED, STATUS_OK,
)

TWO_PI = 2.0 * math.pi
# No 'nnan'/'ninf': the divergence check must still see NaN and inf.
FAST = {'nsz', 'arcp', 'contract', 'reassoc'}


@njit(cache=True, fastmath=FAST)
def ball_sums_general(a, b, cb, gamma, expo, nb):
    """Ball-load sums in the cage frame for an exponent other than 3/2 (roller: 10/9).

    Out of line and with scalar arguments only: inlining a second ball loop, or passing arrays
    to a called function (reference counting), slows the ball-bearing path by half.
    """
    fc = 0.0
    fs = 0.0
    load = 0.0
    for j in range(nb):
        cj = math.cos(TWO_PI * j / nb)
        sj = math.sin(TWO_PI * j / nb)
        d = a * cj + b * sj - gamma
        if d > 0.0:
            f = cb * d ** expo
            fc += f * cj
            fs += f * sj
            load += f
    return fc, fs, load


@njit(cache=True, inline='always', fastmath=FAST)
def bearing_force(dx, dy, cos0, sin0, B, balls, row):
    """Force on the inner-ring body of one bearing (spec section 3) for Delta = (dx, dy).

    cos0, sin0: cage angle of ball 1; balls[row]: cos/sin of the ball offsets 2 pi j/N_b.
    Indexes B and balls by row instead of slicing them: a slice is a refcounted view.
    Works in the cage frame, so the ball loop has independent iterations and vectorises:
    delta_j = a cos_j + b sin_j - gamma with (a, b) = Delta turned back by the cage angle.
    Returns (Fx, Fy, sum of ball loads).
    """
    nb = int(B[row, B_NB])
    cb = B[row, B_CB]
    gamma = B[row, B_GAMMA]
    expo = B[row, B_EXP]
    a = dx * cos0 + dy * sin0
    b = dy * cos0 - dx * sin0
    if expo != 1.5:
        fc, fs, load = ball_sums_general(a, b, cb, gamma, expo, nb)
    else:
        fc = 0.0
        fs = 0.0
        load = 0.0
        for j in range(nb):
            d = a * balls[row, 0, j] + b * balls[row, 1, j] - gamma
            if d > 0.0:
                f = cb * d * math.sqrt(d)     # d^1.5 without pow
                fc += f * balls[row, 0, j]
                fs += f * balls[row, 1, j]
                load += f
    return -(cos0 * fc - sin0 * fs), -(sin0 * fc + cos0 * fs), load


@njit(cache=True, inline='always')
def bearing_deltas(q, P, out):
    """Relative displacements Delta_b (journal minus housing), b = 1..4 -> out[b-1, 0:2]."""
    l1 = P[L1]
    l2 = P[L2]
    l3 = P[L3]
    l4 = P[L4]
    l5 = P[L5]
    xI, yI, txI, tyI = q[0], q[1], q[2], q[3]
    xII, yII, txII, tyII = q[4], q[5], q[6], q[7]
    out[0, 0] = xI - l1 * tyI - q[8]
    out[0, 1] = yI + l1 * txI - q[9]
    out[1, 0] = xI + l2 * tyI - q[10]
    out[1, 1] = yI - l2 * txI - q[11]
    out[2, 0] = (xI - l3 * tyI) - (xII + l5 * tyII)
    out[2, 1] = (yI + l3 * txI) - (yII - l5 * txII)
    out[3, 0] = xII - l4 * tyII - q[12]
    out[3, 1] = yII + l4 * txII - q[13]


@njit(cache=True, inline='always', fastmath=FAST)
def generalized_forces(z, cosv, sinv, wI, wII, wdI, wdII, P, B, balls, out, loads):
    """Generalised forces Q(z, t) such that M qdd = Q (gyroscopic terms moved to the right).

    cosv/sinv: cos/sin of [psi_I, psi_II, cage_1..cage_4]; balls: (4, 2, n) ball offset table
    (ModelParameters.ball_table). out: N_DOF. loads: per-bearing sum
    of ball loads (N), written as a by-product.
    """
    l1 = P[L1]
    l2 = P[L2]
    l3 = P[L3]
    l4 = P[L4]
    l5 = P[L5]
    xI, yI, txI, tyI = z[0], z[1], z[2], z[3]
    xII, yII, txII, tyII = z[4], z[5], z[6], z[7]
    d1x = xI - l1 * tyI - z[8]
    d1y = yI + l1 * txI - z[9]
    d2x = xI + l2 * tyI - z[10]
    d2y = yI - l2 * txI - z[11]
    d3x = (xI - l3 * tyI) - (xII + l5 * tyII)
    d3y = (yI + l3 * txI) - (yII - l5 * txII)
    d4x = xII - l4 * tyII - z[12]
    d4y = yII + l4 * txII - z[13]
    f1x, f1y, loads[0] = bearing_force(d1x, d1y, cosv[2], sinv[2], B, balls, 0)
    f2x, f2y, loads[1] = bearing_force(d2x, d2y, cosv[3], sinv[3], B, balls, 1)
    f3x, f3y, loads[2] = bearing_force(d3x, d3y, cosv[4], sinv[4], B, balls, 2)
    f4x, f4y, loads[3] = bearing_force(d4x, d4y, cosv[5], sinv[5], B, balls, 3)

    g = P[GRAV]
    meI = P[M_I] * P[E_I]
    meII = P[M_II] * P[E_II]
    w2I = wI * wI
    w2II = wII * wII
    fuIx = meI * (w2I * cosv[0] + wdI * sinv[0])
    fuIy = meI * (w2I * sinv[0] - wdI * cosv[0])
    fuIIx = meII * (w2II * cosv[1] + wdII * sinv[1])
    fuIIy = meII * (w2II * sinv[1] - wdII * cosv[1])

    jpI = P[JP_I]
    jpII = P[JP_II]
    # Rotor I: x, y, thx, thy (gyroscopic terms on the right-hand side).
    out[0] = f1x + f2x + f3x + fuIx
    out[1] = f1y + f2y + f3y + fuIy - P[M_I] * g
    out[2] = l1 * f1y - l2 * f2y + l3 * f3y - jpI * wI * z[N_DOF + 3] - jpI * wdI * tyI
    out[3] = -l1 * f1x + l2 * f2x - l3 * f3x + jpI * wI * z[N_DOF + 2]
    # Rotor II: bearing 3 acts on it with the opposite force.
    out[4] = f4x - f3x + fuIIx
    out[5] = f4y - f3y + fuIIy - P[M_II] * g
    out[6] = l4 * f4y + l5 * f3y - jpII * wII * z[N_DOF + 7] - jpII * wdII * tyII
    out[7] = -l4 * f4x - l5 * f3x + jpII * wII * z[N_DOF + 6]
    # Pedestals on cubic elastic supports with viscous dampers.
    x1, y1, x2, y2, x4, y4 = z[8], z[9], z[10], z[11], z[12], z[13]
    s1 = P[K_P1] + P[A_P1] * (x1 * x1 + y1 * y1)
    s2 = P[K_P2] + P[A_P2] * (x2 * x2 + y2 * y2)
    s4 = P[K_P4] + P[A_P4] * (x4 * x4 + y4 * y4)
    out[8] = -f1x - s1 * x1 - P[C_P1] * z[N_DOF + 8]
    out[9] = -f1y - s1 * y1 - P[C_P1] * z[N_DOF + 9] - P[M_P1] * g
    out[10] = -f2x - s2 * x2 - P[C_P2] * z[N_DOF + 10]
    out[11] = -f2y - s2 * y2 - P[C_P2] * z[N_DOF + 11] - P[M_P2] * g
    out[12] = -f4x - s4 * x4 - P[C_P4] * z[N_DOF + 12]
    out[13] = -f4y - s4 * y4 - P[C_P4] * z[N_DOF + 13] - P[M_P4] * g


@njit(cache=True, inline='always', fastmath=FAST)
def rhs(z, cosv, sinv, wI, wII, wdI, wdII, P, B, balls, inv_mass, dz, force, loads):
    """dz/dt for the 28 first-order states."""
    generalized_forces(z, cosv, sinv, wI, wII, wdI, wdII, P, B, balls, force, loads)
    for i in range(N_DOF):
        dz[i] = z[N_DOF + i]
        dz[N_DOF + i] = force[i] * inv_mass[i]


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


@njit(cache=True, inline='always')
def stage_trig(cos0, sin0, dphiI, dphiII, B, cosv, sinv):
    """sin/cos of the six forcing angles after the rotors have advanced by dphiI, dphiII.

    Rotates the step-start values instead of calling sin/cos: one step turns no angle by more
    than 0.1 rad (checked by the parameter set), and the exact values are restored every sample.
    """
    cosv[0], sinv[0] = rotate_small(cos0[0], sin0[0], dphiI)
    cosv[1], sinv[1] = rotate_small(cos0[1], sin0[1], dphiII)
    for b in range(N_BEARINGS):
        d = B[b, B_CAGE_I] * dphiI + B[b, B_CAGE_II] * dphiII
        cosv[2 + b], sinv[2 + b] = rotate_small(cos0[2 + b], sin0[2 + b], d)


@njit(cache=True)
def init_trig(ang, trig):
    """Fill trig[0] (cos) and trig[1] (sin) exactly from the wrapped angle accumulators."""
    for k in range(N_TRIG):
        trig[0, k] = math.cos(ang[A_PSI_I + k])
        trig[1, k] = math.sin(ang[A_PSI_I + k])


# nogil: the ROS node's service and parameter callbacks run while a block is stepped.
@njit(cache=True, nogil=True, fastmath=FAST)
def advance_block(z, ang, trig, drive, P, B, balls, inv_mass, periods, limits, n_samples,
                  steps_per_sample, dt, W, out_probe, out_q, out_speed, out_angle, out_load,
                  kp_times, kp_count, work, status):
    """Advance ``n_samples * steps_per_sample`` RK4 steps, sampling before each sample period.

    z (28), ang (8), trig (2 x 6) and drive (2 x 3) are the persistent state, updated in place,
    so the result does not depend on how a run is cut into blocks. Outputs per sample i:
    out_probe[i] = W @ q, out_q[i] = q, out_speed[i] = (omega_I, omega_II),
    out_angle[i] = rotor angles mod 2 pi, out_load[i] = total ball load per bearing (N).
    Keyphasor crossings (rotor angle through 0 mod 2 pi) land in kp_times[r, kp_count[r]] as
    times relative to the block start (s), interpolated inside the step.
    status[0] = STATUS_OK or STATUS_DIVERGED, status[1] = step index in the block,
    status[2] = state index that left its limit. Returns the number of samples completed.
    """
    n_probe = W.shape[0]
    # Parameters as a tuple of scalars: unlike an array, a tuple cannot alias the state arrays,
    # so LLVM keeps the values in registers across the stores of each stage (~10 % faster).
    P = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11], P[12], P[13],
         P[14], P[15], P[16], P[17], P[18], P[19], P[20], P[21], P[22], P[23], P[24], P[25],
         P[26], P[27])
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    ztmp = work[4]
    force = work[5]
    loads = work[6]
    cos_h = work[7]
    sin_h = work[8]
    cos_1 = work[9]
    sin_1 = work[10]
    cos_0 = trig[0]
    sin_0 = trig[1]
    half = 0.5 * dt
    sixth = dt / 6.0
    step = 0
    status[0] = STATUS_OK
    kp_count[0] = 0
    kp_count[1] = 0
    for i in range(n_samples):
        # Exact sin/cos once per sample keeps the per-step rotations from drifting; doing it at
        # every sample (not every block) keeps results independent of the block size.
        init_trig(ang, trig)
        # Sample the state at the start of the sample period.
        for j in range(N_DOF):
            out_q[i, j] = z[j]
        for p in range(n_probe):
            acc = 0.0
            for j in range(N_DOF):
                acc += W[p, j] * z[j]
            out_probe[i, p] = acc
        out_speed[i, 0] = drive[0, D_OMEGA]
        out_speed[i, 1] = drive[1, D_OMEGA]
        out_angle[i, 0] = ang[A_ROT_I]
        out_angle[i, 1] = ang[A_ROT_II]
        generalized_forces(z, cos_0, sin_0, drive[0, D_OMEGA], drive[1, D_OMEGA], 0.0, 0.0,
                           P, B, balls, force, loads)
        for b in range(N_BEARINGS):
            out_load[i, b] = loads[b]

        for _ in range(steps_per_sample):
            w0I = drive[0, D_OMEGA]
            w0II = drive[1, D_OMEGA]
            dpIh, wIh, wdIh = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], half)
            dpIIh, wIIh, wdIIh = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], half)
            dpI1, wI1, wdI1 = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], dt)
            dpII1, wII1, wdII1 = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], dt)
            wdI0 = drive_eval(w0I, drive[0, D_TARGET], drive[0, D_ACCEL], 0.0)[2]
            wdII0 = drive_eval(w0II, drive[1, D_TARGET], drive[1, D_ACCEL], 0.0)[2]
            stage_trig(cos_0, sin_0, dpIh, dpIIh, B, cos_h, sin_h)
            stage_trig(cos_0, sin_0, dpI1, dpII1, B, cos_1, sin_1)

            rhs(z, cos_0, sin_0, w0I, w0II, wdI0, wdII0, P, B, balls, inv_mass, k1, force, loads)
            for j in range(N_STATE):
                ztmp[j] = z[j] + half * k1[j]
            rhs(ztmp, cos_h, sin_h, wIh, wIIh, wdIh, wdIIh, P, B, balls, inv_mass, k2, force, loads)
            for j in range(N_STATE):
                ztmp[j] = z[j] + half * k2[j]
            rhs(ztmp, cos_h, sin_h, wIh, wIIh, wdIh, wdIIh, P, B, balls, inv_mass, k3, force, loads)
            for j in range(N_STATE):
                ztmp[j] = z[j] + dt * k3[j]
            rhs(ztmp, cos_1, sin_1, wI1, wII1, wdI1, wdII1, P, B, balls, inv_mass, k4, force, loads)
            bad = -1
            for j in range(N_STATE):
                v = z[j] + sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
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
            ang[A_PSI_II] += dpII1
            for b in range(N_BEARINGS):
                ang[A_CAGE1 + b] += B[b, B_CAGE_I] * dpI1 + B[b, B_CAGE_II] * dpII1
            ang[A_ROT_I] += dpI1
            ang[A_ROT_II] += dpII1
            for k in range(N_ANGLES):
                if ang[k] >= periods[k]:
                    ang[k] -= periods[k] * math.floor(ang[k] / periods[k])
            for k in range(N_TRIG):
                cos_0[k] = cos_1[k]
                sin_0[k] = sin_1[k]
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
    return np.zeros((11, N_STATE))
