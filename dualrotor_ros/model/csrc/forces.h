/* The generalised forces of the 14-DOF model (docs/model.md section 5) and the rub contacts
 * (docs/faults.md): M qdd = Q, with the gyroscopic terms on the right. */
#ifndef DR_FORCES_H
#define DR_FORCES_H

#include <math.h>
#include "contact.h"
#include "layout.h"

/* Speeds and angles the forces need at one instant. cs/sn: cos/sin of psi_I, psi_II and the
 * four cage angles; ga: ring I, ring II, cage 1..4 angles about +z (race defects only).
 * Speeds are signed about +z (negative for a counter-rotating rotor II). */
typedef struct {
    double cs[N_TRIG], sn[N_TRIG], ga[N_TRIG];
    double wI, wII, wdI, wdII;
} dr_instant;

/* Normal force k (r - gap) + c dr/dt beyond the gap (never pulling) and Coulomb friction
 * mu F_n against the slip speed (surface speed + tangential orbit speed), sign smoothed.
 * Returns 0 when the rotor does not touch. */
static inline int rub_force(double x, double y, double vx, double vy, double surface_speed,
                            const double *P, int base, double *fx, double *fy)
{
    const double gap = P[base + R_GAP];
    const double r2 = x * x + y * y;
    if (r2 <= gap * gap)
        return 0;
    const double r = sqrt(r2);
    const double nx = x / r, ny = y / r;
    const double fn = P[base + R_K] * (r - gap) + P[base + R_C] * (vx * nx + vy * ny);
    if (fn <= 0.0)
        return 0;
    const double slip = surface_speed + (vy * nx - vx * ny);
    const double ft = -P[base + R_MU] * fn * tanh(slip / RUB_SLIP_SPEED);
    *fx = -fn * nx - ft * ny;
    *fy = -fn * ny + ft * nx;
    return 1;
}

/* Q plus the forces of the rub contacts that touch. */
static inline void add_rubs(double *Q, const double *z, double wI, double wII, const double *P)
{
    const int v = N_DOF;
    double r0 = 0.0, r1 = 0.0, r4 = 0.0, r5 = 0.0;   /* on rotor I and II at their centres */
    double sx = 0.0, sy = 0.0;                      /* rotor I against rotor II */
    double fx, fy;
    int touched = 0;
    if (P[RUB_INNER + R_K] > 0.0 &&
        rub_force(z[0], z[1], z[v], z[v + 1], wI * P[RUB_INNER + R_RADIUS], P, RUB_INNER,
                  &fx, &fy)) {
        r0 = fx; r1 = fy; touched = 1;
    }
    if (P[RUB_OUTER + R_K] > 0.0 &&
        rub_force(z[4], z[5], z[v + 4], z[v + 5], wII * P[RUB_OUTER + R_RADIUS], P, RUB_OUTER,
                  &fx, &fy)) {
        r4 = fx; r5 = fy; touched = 1;
    }
    const double l3 = P[L3], l5 = P[L5];
    /* Between the shafts: relative motion u_I(-l3) - u_II(+l5), as for bearing 3. */
    if (P[RUB_SHAFTS + R_K] > 0.0 &&
        rub_force((z[0] - l3 * z[3]) - (z[4] + l5 * z[7]),
                  (z[1] + l3 * z[2]) - (z[5] - l5 * z[6]),
                  (z[v] - l3 * z[v + 3]) - (z[v + 4] + l5 * z[v + 7]),
                  (z[v + 1] + l3 * z[v + 2]) - (z[v + 5] - l5 * z[v + 6]),
                  (wI - wII) * P[RUB_SHAFTS + R_RADIUS], P, RUB_SHAFTS, &fx, &fy)) {
        sx = fx; sy = fy; touched = 1;
    }
    if (!touched)
        return;
    /* Moments of a force at lever a: Mx = -a Fy, My = a Fx (docs/model.md section 2). */
    Q[0] += r0 + sx;
    Q[1] += r1 + sy;
    Q[2] += l3 * sy;
    Q[3] -= l3 * sx;
    Q[4] += r4 - sx;
    Q[5] += r5 - sy;
    Q[6] += l5 * sy;
    Q[7] -= l5 * sx;
}

/* Q (14) and the total element load per bearing (4) at state z. faults is a compile-time
 * constant at every call site: without it the arithmetic is exactly the fault-free model's. */
ALWAYS_INLINE void forces(const double *restrict z, const dr_instant *restrict in,
                          const double *restrict P, const double *restrict B,
                          const dr_ring *restrict rings, const int faults,
                          double *restrict Q, double *restrict loads)
{
    const double l1 = P[L1], l2 = P[L2], l3 = P[L3], l4 = P[L4], l5 = P[L5];
    const double xI = z[0], yI = z[1], txI = z[2], tyI = z[3];
    const double xII = z[4], yII = z[5], txII = z[6], tyII = z[7];
    const double x1 = z[8], y1 = z[9], x2 = z[10], y2 = z[11], x4 = z[12], y4 = z[13];
    const double *cs = in->cs, *sn = in->sn, *ga = in->ga;
    const double d1x = xI - l1 * tyI - x1, d1y = yI + l1 * txI - y1;
    const double d2x = xI + l2 * tyI - x2, d2y = yI - l2 * txI - y2;
    const double d3x = (xI - l3 * tyI) - (xII + l5 * tyII);
    const double d3y = (yI + l3 * txI) - (yII - l5 * txII);
    const double d4x = xII - l4 * tyII - x4, d4y = yII + l4 * txII - y4;
    dr_force f1, f2, f3, f4;
    if (faults) {
        /* Inner rings: rotor I for bearings 1-3, rotor II for bearing 4; outer rings: the
         * pedestals (fixed) except bearing 3's, which turns with rotor II. */
        f1 = bearing_force_defects(d1x, d1y, cs[2], sn[2], B, rings, ga[2], ga[0], 0.0);
        f2 = bearing_force_defects(d2x, d2y, cs[3], sn[3], B + N_B_COLS, rings + 1, ga[3],
                                   ga[0], 0.0);
        f3 = bearing_force_defects(d3x, d3y, cs[4], sn[4], B + 2 * N_B_COLS, rings + 2, ga[4],
                                   ga[0], ga[1]);
        f4 = bearing_force_defects(d4x, d4y, cs[5], sn[5], B + 3 * N_B_COLS, rings + 3, ga[5],
                                   ga[1], 0.0);
    } else {
        f1 = bearing_force(d1x, d1y, cs[2], sn[2], B, rings);
        f2 = bearing_force(d2x, d2y, cs[3], sn[3], B + N_B_COLS, rings + 1);
        f3 = bearing_force(d3x, d3y, cs[4], sn[4], B + 2 * N_B_COLS, rings + 2);
        f4 = bearing_force(d4x, d4y, cs[5], sn[5], B + 3 * N_B_COLS, rings + 3);
    }
    const double g = P[GRAV];
    const double meI = P[M_I] * P[E_I], meII = P[M_II] * P[E_II];
    const double wI = in->wI, wII = in->wII, wdI = in->wdI, wdII = in->wdII;
    const double w2I = wI * wI, w2II = wII * wII;
    const double jpI = P[JP_I], jpII = P[JP_II];
    /* Supports: springs about their rest points (offsets 0 leave x - 0.0 = x bit for bit). */
    const double e1x = x1 - P[OX_P1], e1y = y1 - P[OY_P1];
    const double e2x = x2 - P[OX_P2], e2y = y2 - P[OY_P2];
    const double e4x = x4 - P[OX_P4], e4y = y4 - P[OY_P4];
    const double s1 = P[K_P1] + P[A_P1] * (e1x * e1x + e1y * e1y);
    const double s2 = P[K_P2] + P[A_P2] * (e2x * e2x + e2y * e2y);
    const double s4 = P[K_P4] + P[A_P4] * (e4x * e4x + e4y * e4y);
    const int v = N_DOF;
    /* Rotor I: x, y, thx, thy. */
    Q[0] = f1.fx + f2.fx + f3.fx + meI * (w2I * cs[0] + wdI * sn[0]);
    Q[1] = f1.fy + f2.fy + f3.fy + meI * (w2I * sn[0] - wdI * cs[0]) - P[M_I] * g;
    Q[2] = l1 * f1.fy - l2 * f2.fy + l3 * f3.fy - jpI * wI * z[v + 3] - jpI * wdI * tyI;
    Q[3] = -l1 * f1.fx + l2 * f2.fx - l3 * f3.fx + jpI * wI * z[v + 2];
    /* Rotor II: bearing 3 acts on it with the opposite force. */
    Q[4] = f4.fx - f3.fx + meII * (w2II * cs[1] + wdII * sn[1]);
    Q[5] = f4.fy - f3.fy + meII * (w2II * sn[1] - wdII * cs[1]) - P[M_II] * g;
    Q[6] = l4 * f4.fy + l5 * f3.fy - jpII * wII * z[v + 7] - jpII * wdII * tyII;
    Q[7] = -l4 * f4.fx - l5 * f3.fx + jpII * wII * z[v + 6];
    /* Pedestals on cubic elastic supports with viscous dampers. */
    Q[8] = -f1.fx - s1 * e1x - P[C_P1] * z[v + 8];
    Q[9] = -f1.fy - s1 * e1y - P[C_P1] * z[v + 9] - P[M_P1] * g;
    Q[10] = -f2.fx - s2 * e2x - P[C_P2] * z[v + 10];
    Q[11] = -f2.fy - s2 * e2y - P[C_P2] * z[v + 11] - P[M_P2] * g;
    Q[12] = -f4.fx - s4 * e4x - P[C_P4] * z[v + 12];
    Q[13] = -f4.fy - s4 * e4y - P[C_P4] * z[v + 13] - P[M_P4] * g;
    if (faults)
        add_rubs(Q, z, wI, wII, P);
    loads[0] = f1.load;
    loads[1] = f2.load;
    loads[2] = f3.load;
    loads[3] = f4.load;
}

#endif
