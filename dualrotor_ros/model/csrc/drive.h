/* The speed drive and the small-angle rotations of the forcing angles. */
#ifndef DR_DRIVE_H
#define DR_DRIVE_H

#include <math.h>

/* Speed over [0, tau]: approach target at |d omega / dt| = accel, then hold. Gives the angle
 * advanced, the speed and the acceleration at tau; exact for constant speeds, linear ramps and
 * setpoint following with an acceleration limit. */
static inline void drive_eval(double omega0, double target, double accel, double tau,
                              double *angle, double *omega, double *alpha)
{
    const double diff = target - omega0;
    if (diff == 0.0) {
        *angle = omega0 * tau;
        *omega = omega0;
        *alpha = 0.0;
        return;
    }
    const double a = diff > 0.0 ? accel : -accel;
    const double t_reach = diff / a;
    if (tau < t_reach) {
        *angle = omega0 * tau + 0.5 * a * tau * tau;
        *omega = omega0 + a * tau;
        *alpha = a;
        return;
    }
    *angle = omega0 * t_reach + 0.5 * a * t_reach * t_reach + target * (tau - t_reach);
    *omega = target;
    *alpha = 0.0;
}

/* Inverse of drive_eval: the tau at which the advanced angle equals angle (>= 0). */
static inline double drive_time_of_angle(double omega0, double target, double accel,
                                         double angle)
{
    const double diff = target - omega0;
    if (diff != 0.0) {
        const double a = diff > 0.0 ? accel : -accel;
        const double t_reach = diff / a;
        const double angle_reach = omega0 * t_reach + 0.5 * a * t_reach * t_reach;
        if (angle < angle_reach)   /* the stable root of 0.5 a tau^2 + omega0 tau - angle */
            return 2.0 * angle / (omega0 + sqrt(omega0 * omega0 + 2.0 * a * angle));
        return t_reach + (angle - angle_reach) / target;
    }
    return angle / omega0;
}

/* cos, sin of (theta0 + d) from those of theta0 for |d| <= 0.1 rad (series to 1e-17). */
static inline void rotate_small(double c0, double s0, double d, double *c, double *s)
{
    const double d2 = d * d;
    const double cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 / 40320.0)));
    const double sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0
                                                                         - d2 / 362880.0))));
    *c = c0 * cd - s0 * sd;
    *s = s0 * cd + c0 * sd;
}

#endif
