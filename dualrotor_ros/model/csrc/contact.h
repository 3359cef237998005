/* Rolling-element contact laws and the force of one bearing (docs/model.md section 3,
 * docs/faults.md for race defects and rollers). */
#ifndef DR_CONTACT_H
#define DR_CONTACT_H

#include <math.h>
#include "layout.h"

/* A crowned roller touches as a point before its contact spreads over its length: below
 * ROLLER_POINT_DEFLECTION the 10/9 line-contact law is continued by u [16/9 x^1.5 - 7/9 x^2],
 * x = d / d0, which meets it with value and slope at d0 and keeps the curvature integrable
 * at first contact (the pure 10/9 law's d^(-8/9) there costs RK4 its order). */
#define ROLLER_POINT_DEFLECTION 0.1e-6
/* Friction sign smoothed as tanh(v / RUB_SLIP_SPEED): far below any surface speed of the rig. */
#define RUB_SLIP_SPEED 0.01

typedef struct { double fx, fy, load; } dr_force;

static inline double roller_force(double cb, double d)
{
    if (d >= ROLLER_POINT_DEFLECTION)
        return cb * pow(d, 10.0 / 9.0);
    const double f0 = pow(ROLLER_POINT_DEFLECTION, 10.0 / 9.0);   /* folded at compile time */
    const double x = d / ROLLER_POINT_DEFLECTION;
    return cb * f0 * x * (16.0 / 9.0 * sqrt(x) - 7.0 / 9.0 * x);
}

#define MAX_ELEMENTS 64   /* bearing_N.n_balls is at most 64 (parameters.py) */
#define ALWAYS_INLINE static inline __attribute__((always_inline))

/* The directions of a bearing's elements relative to element 1: element j sits at
 * 2 pi j / N_b from it. Filled once per block (and per Python call). */
typedef struct { double c[MAX_ELEMENTS], s[MAX_ELEMENTS]; } dr_ring;

static inline void fill_ring(dr_ring *r, const double *b)
{
    const int nb = (int)b[B_NB];
    for (int j = 0; j < nb && j < MAX_ELEMENTS; ++j) {
        r->c[j] = cos(j * b[B_SPACING]);
        r->s[j] = sin(j * b[B_SPACING]);
    }
}

/* Force of a ball at deflection d (Hertz d^1.5); 0 when it does not touch. Branch-free, so
 * that the element loops vectorise: max(d, 0) gives exactly 0 for a free element. */
ALWAYS_INLINE double ball_force(double cb, double d)
{
    const double dp = d > 0.0 ? d : 0.0;
    return cb * dp * sqrt(dp);
}

/* Force on the inner-ring body of bearing row b for Delta = (dx, dy); (c0, s0): the cage
 * angle of element 1; ring: the element directions relative to it. In the cage's frame the
 * element j's deflection is a C_j + b S_j - gamma with a, b the components of Delta, so the
 * loop sums U = sum q_j C_j, V = sum q_j S_j and turns (U, V) back once: no dependency chain
 * between the elements, and with an even count element j + N_b / 2 (the opposite one, at
 * -C_j, -S_j) shares element j's products and its law evaluation. */
ALWAYS_INLINE dr_force bearing_force(double dx, double dy, double c0, double s0,
                                     const double *b, const dr_ring *restrict ring)
{
    const int nb = (int)b[B_NB];
    const double cb = b[B_CB], gamma = b[B_GAMMA];
    const double a = dx * c0 + dy * s0, bb = dy * c0 - dx * s0;
    const double *restrict C = ring->c, *restrict S = ring->s;
    double u = 0.0, v = 0.0, load = 0.0;
    if (b[B_EXP] == 1.5 && nb % 2 == 0) {
        /* Of a pair at +-p along (C_j, S_j) at most one touches (gamma >= 0): the one on the
         * side of p, with force f(|p| - gamma); so one law evaluation per pair. */
        for (int j = 0; j < nb / 2; ++j) {
            const double p = a * C[j] + bb * S[j];
            const double q = ball_force(cb, fabs(p) - gamma);
            const double qs = copysign(q, p);
            u += qs * C[j];
            v += qs * S[j];
            load += q;
        }
    } else if (b[B_EXP] == 1.5) {
        for (int j = 0; j < nb; ++j) {
            const double q = ball_force(cb, a * C[j] + bb * S[j] - gamma);
            u += q * C[j];
            v += q * S[j];
            load += q;
        }
    } else {                    /* roller bearing (10/9): few elements touch, keep the branch */
        for (int j = 0; j < nb; ++j) {
            const double d = a * C[j] + bb * S[j] - gamma;
            if (d > 0.0) {
                const double q = roller_force(cb, d);
                u += q * C[j];
                v += q * S[j];
                load += q;
            }
        }
    }
    const dr_force f = {-(c0 * u - s0 * v), -(s0 * u + c0 * v), load};
    return f;
}

/* The element inside a race defect, if any: element j sits at cage + j spacing; the defect
 * spans angle +- half (half <= spacing / 2 keeps it to one element) with the half-sine depth
 * profile depth cos(kfac phi), kfac = pi / width. Returns the index (-1: none), *h its depth. */
static inline int defect_hit(double cage, double angle, double spacing, int nb, double half,
                             double kfac, double depth, double *h)
{
    const double k = floor((angle - cage) / spacing + 0.5);
    const double phi = cage + k * spacing - angle;
    if (depth > 0.0 && fabs(phi) < half) {
        int j = (int)((long long)k % nb);
        if (j < 0)
            j += nb;
        *h = depth * cos(kfac * phi);
        return j;
    }
    *h = 0.0;
    return -1;
}

/* bearing_force with the bearing's local race defects. cage: angle of element 1 (any
 * representative mod 2 pi / N_b); ring_in, ring_out: the rings' angles about +z (0 for a ring
 * fixed in a pedestal). An element inside a defect loses contact deflection by the local
 * depth. No defect on this bearing: exactly bearing_force. */
ALWAYS_INLINE dr_force bearing_force_defects(double dx, double dy, double c0, double s0,
                                             const double *b, const dr_ring *restrict ring,
                                             double cage, double ring_in, double ring_out)
{
    if (b[B_DEFECT] == 0.0)
        return bearing_force(dx, dy, c0, s0, b, ring);
    const int nb = (int)b[B_NB];
    const double cb = b[B_CB], gamma = b[B_GAMMA], spacing = b[B_SPACING];
    const int ball = b[B_EXP] == 1.5;
    double hi, ho;
    const int ji = defect_hit(cage, ring_in + b[B_DI_ANG0], spacing, nb, b[B_DI_HALF],
                              b[B_DI_K], b[B_DI_DEPTH], &hi);
    const int jo = defect_hit(cage, ring_out + b[B_DO_ANG0], spacing, nb, b[B_DO_HALF],
                              b[B_DO_K], b[B_DO_DEPTH], &ho);
    const double a = dx * c0 + dy * s0, bb = dy * c0 - dx * s0;
    double u = 0.0, v = 0.0, load = 0.0;
    for (int j = 0; j < nb; ++j) {
        double d = a * ring->c[j] + bb * ring->s[j] - gamma;
        if (j == ji)
            d -= hi;
        if (j == jo)
            d -= ho;
        const double q = ball ? ball_force(cb, d) : (d > 0.0 ? roller_force(cb, d) : 0.0);
        u += q * ring->c[j];
        v += q * ring->s[j];
        load += q;
    }
    const dr_force f = {-(c0 * u - s0 * v), -(s0 * u + c0 * v), load};
    return f;
}

#endif
