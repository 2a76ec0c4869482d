/* A small C test plant for the harnesses: the paper leg's rigid dynamics through
 * uwml_leg_rigid_dynamics, with the paper's schedule (38) on [20, 40] s (inertia and bias scaled
 * by 1 + 0.5 sin(0.25 pi t)) and (39) on [60, 80] s (50 sin(0.25 pi t) N.m on every joint),
 * integrated by RK4 under a held torque (docs/scenarios.md). Header-only; C99. */
#ifndef UWML_TEST_PLANT_H
#define UWML_TEST_PLANT_H
#include <math.h>
#include "uwml.h"

/* Solve m x = b for a symmetric positive definite 3x3 m (Cholesky); 0 on success. */
static int plant_solve_spd(const double m[9], const double b[3], double x[3]) {
    double l00, l10, l11, l20, l21, l22, y0, y1, y2;
    if (!(m[0] > 0.0)) return -1;
    l00 = sqrt(m[0]);
    l10 = m[3] / l00;
    l20 = m[6] / l00;
    l11 = m[4] - l10 * l10;
    if (!(l11 > 0.0)) return -1;
    l11 = sqrt(l11);
    l21 = (m[7] - l20 * l10) / l11;
    l22 = m[8] - l20 * l20 - l21 * l21;
    if (!(l22 > 0.0)) return -1;
    l22 = sqrt(l22);
    y0 = b[0] / l00;
    y1 = (b[1] - l10 * y0) / l11;
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    x[2] = y2 / l22;
    x[1] = (y1 - l21 * x[2]) / l11;
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00;
    return 0;
}

static void plant_accel(double t, const double q[3], const double dq[3], const double tau[3],
                        double ddq[3]) {
    const double w = 0.25 * 3.14159265358979323846;
    double m[9], bias[3], rhs[3], k = 1.0, d = 0.0;
    int i;
    if (t >= 20.0 && t <= 40.0) k = 1.0 + 0.5 * sin(w * t);
    if (t >= 60.0 && t <= 80.0) d = 50.0 * sin(w * t);
    uwml_leg_rigid_dynamics(q, dq, m, bias);
    for (i = 0; i < 9; i++) m[i] *= k;
    for (i = 0; i < 3; i++) rhs[i] = tau[i] - (k * bias[i] + d);
    if (plant_solve_spd(m, rhs, ddq) != 0) ddq[0] = ddq[1] = ddq[2] = 0.0;
}

/* One RK4 step of length h from t. */
static void plant_rk4(double t, double h, double q[3], double dq[3], const double tau[3]) {
    double a1[3], a2[3], a3[3], a4[3], q2[3], v2[3], q3[3], v3[3], q4[3], v4[3];
    int i;
    plant_accel(t, q, dq, tau, a1);
    for (i = 0; i < 3; i++) { q2[i] = q[i] + 0.5 * h * dq[i]; v2[i] = dq[i] + 0.5 * h * a1[i]; }
    plant_accel(t + 0.5 * h, q2, v2, tau, a2);
    for (i = 0; i < 3; i++) { q3[i] = q[i] + 0.5 * h * v2[i]; v3[i] = dq[i] + 0.5 * h * a2[i]; }
    plant_accel(t + 0.5 * h, q3, v3, tau, a3);
    for (i = 0; i < 3; i++) { q4[i] = q[i] + h * v3[i]; v4[i] = dq[i] + h * a3[i]; }
    plant_accel(t + h, q4, v4, tau, a4);
    for (i = 0; i < 3; i++) {
        q[i] += h / 6.0 * (dq[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        dq[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}

/* One control period of h: 10 RK4 substeps under the held torque. */
static void plant_period(double t, double h, double q[3], double dq[3], const double tau[3]) {
    int j;
    for (j = 0; j < 10; j++) plant_rk4(t + j * (h / 10.0), h / 10.0, q, dq, tau);
}
#endif
