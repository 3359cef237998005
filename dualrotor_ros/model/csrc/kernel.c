/* The model's stepping kernel: fixed-step RK4 over blocks of output samples (docs/model.md
 * section 6), loaded by kernels.py through ctypes. Built by setuptools at install (setup.py).
 *
 * Nothing here allocates: the caller owns every array, described once by a dr_block. The
 * fault-free and the fault entry points are one function specialised on a constant, so the
 * fault-free kernel carries no trace of the fault code and switching every fault off gives
 * the fault-free arithmetic bit for bit. ctypes releases the GIL for the call. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "contact.h"
#include "drive.h"
#include "forces.h"
#include "layout.h"

#ifndef DR_SOURCE_HASH
#define DR_SOURCE_HASH "unknown"
#endif
#define DR_API __attribute__((visibility("default")))
/* x86-64: a second copy of the block kernels for AVX2 + FMA processors, chosen when the
 * library loads (an ifunc), so one build runs on any x86-64 and at full speed on a current
 * one. The two copies round differently (FMA contraction); a machine always uses the same. */
#if defined(__x86_64__) && defined(__GNUC__) && defined(__linux__) && !defined(DR_NO_CLONES)
#define DR_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define DR_CLONES
#endif
#define TWO_PI 6.283185307179586

/* The arrays of one simulator (all float64 C-contiguous unless said otherwise). */
typedef struct {
    double *z;                /* 28: positions and velocities, updated in place */
    double *ang;              /* 8: wrapped angle accumulators (layout.h A_*) */
    double *drive;            /* 2 x 3: omega, target, max |accel| per rotor (magnitudes) */
    const double *P;          /* N_P parameters */
    const double *B;          /* 4 x N_B_COLS bearing table */
    const double *inv_mass;   /* 14 (or more): 1 / generalised mass */
    const double *periods;    /* 8: the wrap period of each angle */
    const double *limits;     /* 28: divergence bounds */
    const double *W;          /* n_probe x 14 probe readout */
    int64_t n_probe;
    int64_t steps_per_sample;
    double dt;
    double *out_probe;        /* n x n_probe */
    double *out_q;            /* n x 14 */
    double *out_speed;        /* n x 2, signed about +z */
    double *out_angle;        /* n x 2, mod 2 pi */
    double *out_load;         /* n x 4 */
    double *out_accel;        /* n x 6 */
    double *kp_times;         /* 2 x kp_capacity, s from the block start */
    int64_t kp_capacity;
    int64_t *kp_count;        /* 2 */
    int64_t *status;          /* 3: STATUS_*, step index, state index */
} dr_block;

/* Advance n_samples * steps_per_sample RK4 steps, sampling at the start of each sample
 * period; the state lives in the caller's arrays, so the result does not depend on how a run
 * is cut into blocks. Per sample: probes W q, q, speeds, rotor angles, element loads per
 * bearing and the absolute pedestal accelerations, the last two from the first RK4 stage of
 * the step that starts at the sample. Keyphasor crossings (a rotor angle through 0 mod 2 pi)
 * are interpolated inside the step. The drive and the rotor angles hold magnitudes; rotor
 * II's sense (P[DIR_II]) enters as a sign flip, never as a product, so that a co-rotating run
 * stays bit for bit what it was. Returns the samples completed (fewer on divergence). */
static inline __attribute__((always_inline)) int64_t
advance(const dr_block *restrict blk, int64_t n_samples, const int faults)
{
    double *restrict z = blk->z;
    double *restrict ang = blk->ang;
    double *restrict drive = blk->drive;
    const double *restrict P = blk->P;
    const double *restrict B = blk->B;
    const int64_t n_probe = blk->n_probe, sps = blk->steps_per_sample, cap = blk->kp_capacity;
    const double dt = blk->dt, half = 0.5 * dt, sixth = dt / 6.0;
    const int backwards = P[DIR_II] < 0.0;
    const int any_defect = faults && (B[B_DEFECT] + B[N_B_COLS + B_DEFECT]
                                      + B[2 * N_B_COLS + B_DEFECT]
                                      + B[3 * N_B_COLS + B_DEFECT]) > 0.0;
    double K[4][N_STATE], zs[N_STATE], Q[N_DOF], loads[N_BEARINGS];
    /* cos/sin of the forcing angles at t, t + dt/2, t + dt; their increments (defects). */
    double c0[N_TRIG], s0[N_TRIG], ch[N_TRIG], sh[N_TRIG], c1[N_TRIG], s1[N_TRIG];
    double eh[N_TRIG], e1[N_TRIG];
    dr_ring rings[N_BEARINGS];
    for (int b = 0; b < N_BEARINGS; ++b)
        fill_ring(rings + b, B + b * N_B_COLS);
    int64_t step = 0;
    int64_t *kp_count = blk->kp_count;
    blk->status[0] = STATUS_OK;
    kp_count[0] = 0;
    kp_count[1] = 0;
    for (int64_t i = 0; i < n_samples; ++i) {
        /* Exact sin/cos at every sample start keeps the per-step rotations from drifting. */
        for (int k = 0; k < N_TRIG; ++k) {
            c0[k] = cos(ang[A_PSI_I + k]);
            s0[k] = sin(ang[A_PSI_I + k]);
        }
        double *q_row = blk->out_q + i * N_DOF;
        for (int j = 0; j < N_DOF; ++j)
            q_row[j] = z[j];
        for (int64_t p = 0; p < n_probe; ++p) {
            const double *w = blk->W + p * N_DOF;
            double acc = 0.0;
            for (int j = 0; j < N_DOF; ++j)
                acc += w[j] * z[j];
            blk->out_probe[i * n_probe + p] = acc;
        }
        blk->out_speed[2 * i] = drive[D_OMEGA];
        blk->out_speed[2 * i + 1] = backwards ? -drive[3 + D_OMEGA] : drive[3 + D_OMEGA];
        blk->out_angle[2 * i] = ang[A_ROT_I];
        blk->out_angle[2 * i + 1] = (!backwards || ang[A_ROT_II] == 0.0)
                                        ? ang[A_ROT_II] : TWO_PI - ang[A_ROT_II];

        for (int64_t sub = 0; sub < sps; ++sub) {
            const double w0I = drive[D_OMEGA], w0II = drive[3 + D_OMEGA];
            const double tI = drive[D_TARGET], aI = drive[D_ACCEL];
            const double tII = drive[3 + D_TARGET], aII = drive[3 + D_ACCEL];
            double dpIh, wIh, wdIh, dpIIh, wIIh, wdIIh, dpI1, wI1, wdI1, dpII1, wII1, wdII1;
            double unused_a, unused_w, wdI0, wdII0;
            drive_eval(w0I, tI, aI, half, &dpIh, &wIh, &wdIh);
            drive_eval(w0II, tII, aII, half, &dpIIh, &wIIh, &wdIIh);
            drive_eval(w0I, tI, aI, dt, &dpI1, &wI1, &wdI1);
            drive_eval(w0II, tII, aII, dt, &dpII1, &wII1, &wdII1);
            drive_eval(w0I, tI, aI, 0.0, &unused_a, &unused_w, &wdI0);
            drive_eval(w0II, tII, aII, 0.0, &unused_a, &unused_w, &wdII0);
            for (int k = 0; k < N_TRIG; ++k) {
                double dh, d1;
                if (k == 0) {
                    dh = dpIh;
                    d1 = dpI1;
                } else if (k == 1) {
                    dh = backwards ? -dpIIh : dpIIh;
                    d1 = backwards ? -dpII1 : dpII1;
                } else {
                    const double cI = B[(k - 2) * N_B_COLS + B_CAGE_I];
                    const double cII = B[(k - 2) * N_B_COLS + B_CAGE_II];
                    dh = cI * dpIh + cII * dpIIh;
                    d1 = cI * dpI1 + cII * dpII1;
                }
                rotate_small(c0[k], s0[k], dh, &ch[k], &sh[k]);
                rotate_small(c0[k], s0[k], d1, &c1[k], &s1[k]);
                eh[k] = dh;
                e1[k] = d1;
            }

            for (int stage = 0; stage < 4; ++stage) {
                dr_instant in;
                const double *cs, *sn;
                if (stage == 0) {
                    cs = c0; sn = s0;
                    in.wI = w0I; in.wII = w0II; in.wdI = wdI0; in.wdII = wdII0;
                    for (int j = 0; j < N_STATE; ++j)
                        zs[j] = z[j];
                } else if (stage < 3) {
                    cs = ch; sn = sh;
                    in.wI = wIh; in.wII = wIIh; in.wdI = wdIh; in.wdII = wdIIh;
                    for (int j = 0; j < N_STATE; ++j)
                        zs[j] = z[j] + half * K[stage - 1][j];
                } else {
                    cs = c1; sn = s1;
                    in.wI = wI1; in.wII = wII1; in.wdI = wdI1; in.wdII = wdII1;
                    for (int j = 0; j < N_STATE; ++j)
                        zs[j] = z[j] + dt * K[2][j];
                }
                for (int k = 0; k < N_TRIG; ++k) {
                    in.cs[k] = cs[k];
                    in.sn[k] = sn[k];
                    in.ga[k] = 0.0;
                }
                if (any_defect) {
                    const double *e = stage == 0 ? NULL : stage < 3 ? eh : e1;
                    const double eI = stage == 0 ? 0.0 : stage < 3 ? dpIh : dpI1;
                    const double eII = ang[A_ROT_II]
                                       + (stage == 0 ? 0.0 : stage < 3 ? dpIIh : dpII1);
                    in.ga[0] = ang[A_ROT_I] + eI;
                    in.ga[1] = backwards ? -eII : eII;
                    for (int b = 0; b < N_BEARINGS; ++b)
                        in.ga[2 + b] = ang[A_CAGE1 + b] + (e ? e[2 + b] : 0.0);
                }
                if (backwards) {
                    in.wII = -in.wII;
                    in.wdII = -in.wdII;
                }
                forces(zs, &in, P, B, rings, faults, Q, loads);
                for (int j = 0; j < N_DOF; ++j) {
                    K[stage][j] = zs[N_DOF + j];
                    K[stage][N_DOF + j] = Q[j] * blk->inv_mass[j];
                }
                if (stage == 0 && sub == 0) {
                    /* The right-hand side at the sample: loads and pedestal accelerations. */
                    for (int b = 0; b < N_BEARINGS; ++b)
                        blk->out_load[i * N_BEARINGS + b] = loads[b];
                    for (int k = 0; k < N_ACCEL; ++k)
                        blk->out_accel[i * N_ACCEL + k] = K[0][N_DOF + 8 + k];
                }
            }
            int bad = -1;
            for (int j = 0; j < N_STATE; ++j) {
                const double v = z[j] + sixth * (K[0][j] + 2.0 * (K[1][j] + K[2][j]) + K[3][j]);
                z[j] = v;
                if (!(fabs(v) < blk->limits[j]))   /* also true for NaN */
                    bad = j;
            }

            /* Keyphasor: a rotor angle crossing 0 mod 2 pi inside this step. */
            const double t_step = (double)step * dt;
            if (ang[A_ROT_I] + dpI1 >= TWO_PI && kp_count[0] < cap) {
                const double tau = drive_time_of_angle(w0I, tI, aI, TWO_PI - ang[A_ROT_I]);
                blk->kp_times[kp_count[0]++] = t_step + tau;
            }
            if (ang[A_ROT_II] + dpII1 >= TWO_PI && kp_count[1] < cap) {
                const double tau = drive_time_of_angle(w0II, tII, aII, TWO_PI - ang[A_ROT_II]);
                blk->kp_times[cap + kp_count[1]++] = t_step + tau;
            }

            /* Advance and wrap the angle accumulators; carry the t + dt trig on. */
            ang[A_PSI_I] += dpI1;
            ang[A_PSI_II] += backwards ? -dpII1 : dpII1;
            for (int b = 0; b < N_BEARINGS; ++b)
                ang[A_CAGE1 + b] += B[b * N_B_COLS + B_CAGE_I] * dpI1
                                    + B[b * N_B_COLS + B_CAGE_II] * dpII1;
            ang[A_ROT_I] += dpI1;
            ang[A_ROT_II] += dpII1;
            for (int k = 0; k < N_ANGLES; ++k) {
                const double period = blk->periods[k];
                if (ang[k] >= period || ang[k] < 0.0)    /* < 0: turning backwards */
                    ang[k] -= period * floor(ang[k] / period);
            }
            memcpy(c0, c1, sizeof c0);
            memcpy(s0, s1, sizeof s0);
            drive[D_OMEGA] = wI1;
            drive[3 + D_OMEGA] = wII1;
            ++step;
            if (bad >= 0) {
                blk->status[0] = STATUS_DIVERGED;
                blk->status[1] = step;
                blk->status[2] = bad;
                return i;
            }
        }
    }
    return n_samples;
}

DR_API DR_CLONES int64_t dr_advance_block(const dr_block *blk, int64_t n_samples)
{
    return advance(blk, n_samples, 0);
}

DR_API DR_CLONES int64_t dr_advance_block_faults(const dr_block *blk, int64_t n_samples)
{
    return advance(blk, n_samples, 1);
}

/* Q and the element loads for Python callers (statics, linearisation, tests): cs/sn of
 * psi_I, psi_II, cage 1..4; ga the ring and cage angles for race defects. */
DR_API void dr_generalized_forces(const double *z, const double *cs, const double *sn,
                                  const double *ga, double wI, double wII, double wdI,
                                  double wdII, const double *P, const double *B, int64_t faults,
                                  double *Q, double *loads)
{
    dr_instant in;
    for (int k = 0; k < N_TRIG; ++k) {
        in.cs[k] = cs[k];
        in.sn[k] = sn[k];
        in.ga[k] = ga[k];
    }
    in.wI = wI;
    in.wII = wII;
    in.wdI = wdI;
    in.wdII = wdII;
    dr_ring rings[N_BEARINGS];
    for (int b = 0; b < N_BEARINGS; ++b)
        fill_ring(rings + b, B + b * N_B_COLS);
    if (faults)
        forces(z, &in, P, B, rings, 1, Q, loads);
    else
        forces(z, &in, P, B, rings, 0, Q, loads);
}

/* (Fx, Fy, total load) of one bearing (a row of B) for Delta = (dx, dy). */
DR_API void dr_bearing_force(double dx, double dy, double c0, double s0, const double *row,
                             double *out)
{
    dr_ring ring;
    fill_ring(&ring, row);
    const dr_force f = bearing_force(dx, dy, c0, s0, row, &ring);
    out[0] = f.fx;
    out[1] = f.fy;
    out[2] = f.load;
}

/* The layout constants in a fixed order, for kernels.py to compare with layout.py. */
DR_API int64_t dr_layout(int64_t *out, int64_t n)
{
    const int64_t v[] = {
        N_DOF, N_STATE, N_P, N_B_COLS, N_BEARINGS, N_ANGLES, N_TRIG,
        GRAV, DIR_II, OY_P4, RUB_INNER, RUB_OUTER, RUB_SHAFTS, R_RADIUS,
        B_EXP, B_CAGE_II, B_SPACING, B_DEFECT, B_DO_ANG0, A_CAGE1, A_ROT_II, D_ACCEL,
        STATUS_DIVERGED, (int64_t)sizeof(dr_block),
    };
    const int64_t m = (int64_t)(sizeof v / sizeof v[0]);
    for (int64_t i = 0; i < n && i < m; ++i)
        out[i] = v[i];
    return m;
}

/* Constants of the contact laws, so that Python reads them from the one place they live. */
DR_API void dr_constants(double *out)
{
    out[0] = ROLLER_POINT_DEFLECTION;
    out[1] = RUB_SLIP_SPEED;
}

/* The sha256 of the sources this library was built from (setup.py), to detect a stale build. */
DR_API const char *dr_source_hash(void)
{
    return DR_SOURCE_HASH;
}
