/* The paper-sim closed loop through the C ABI: ASTSMC-ESO with the Table 3 parameters and zero
 * observer initialisation (the paper's simulation, Section 5) on the rigid paper leg with the
 * schedule (38)/(39), 100 s at 1 kHz from q(0) = (0.294, 0.158, -0.105) at rest. Prints the
 * per-joint RMS and maximum tracking error over 2-100 s and fails when the loop does not track
 * (maximum error above 1e-4 rad) or any call fails. Usage: paper_sim [SECONDS]. */
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include "uwml.h"
#include "plant.h"

static UwmlAstSmcEso ctrl; /* static, as a PLC program declares it */

int main(int argc, char **argv) {
    UwmlAstSmcEsoParams p;
    UwmlDiagnostics d;
    double q[3] = {0.294, 0.158, -0.105}, dq[3] = {0.0, 0.0, 0.0};
    double qr[3], dqr[3], ddqr[3], tau[3], sum2[3] = {0, 0, 0}, emax[3] = {0, 0, 0};
    double seconds = argc > 1 ? atof(argv[1]) : 100.0;
    long k, n, counted = 0;
    int32_t rc;
    int i, bad = 0;

    if ((uwml_abi_version() >> 16) != UWML_ABI_VERSION_MAJOR) {
        fprintf(stderr, "ABI major %u, header %u\n", uwml_abi_version() >> 16, UWML_ABI_VERSION_MAJOR);
        return 1;
    }
    rc = uwml_astsmc_eso_step(&ctrl, q, dq, q, dq, dq, tau);
    if (rc != UWML_E_NOT_INITIALISED || tau[0] != 0.0) {
        fprintf(stderr, "a zeroed state must report UWML_E_NOT_INITIALISED, got %d\n", (int)rc);
        return 1;
    }
    uwml_astsmc_eso_params_table3(&p);
    p.observer_init = UWML_OBSERVER_INIT_ZERO;
    rc = uwml_astsmc_eso_init(&ctrl, &p);
    if (rc != UWML_OK) { fprintf(stderr, "init: %s\n", uwml_error_message(rc)); return 1; }
    n = (long)(seconds / p.h + 0.5);
    for (k = 0; k < n; k++) {
        double t = k * p.h;
        if (uwml_paper_reference(t, qr, dqr, ddqr) != UWML_OK) { bad = 1; break; }
        rc = uwml_astsmc_eso_step(&ctrl, q, dq, qr, dqr, ddqr, tau);
        if (rc != UWML_OK) { fprintf(stderr, "step %ld: %s\n", k, uwml_error_message(rc)); bad = 1; break; }
        if (t >= 2.0) {
            for (i = 0; i < 3; i++) {
                double e = fabs(qr[i] - q[i]);
                sum2[i] += e * e;
                if (e > emax[i]) emax[i] = e;
            }
            counted++;
        }
        plant_period(t, p.h, q, dq, tau);
    }
    uwml_astsmc_eso_diagnostics(&ctrl, &d);
    printf("paper_sim (C through uwml.h): %ld steps; over 2-%.0f s RMS |e| = %.3e %.3e %.3e rad, "
           "max |e| = %.3e %.3e %.3e rad; final L = %.4f %.4f %.4f\n",
           k, seconds, sqrt(sum2[0] / (counted ? counted : 1)), sqrt(sum2[1] / (counted ? counted : 1)),
           sqrt(sum2[2] / (counted ? counted : 1)), emax[0], emax[1], emax[2], d.l_gain[0],
           d.l_gain[1], d.l_gain[2]);
    for (i = 0; i < 3; i++)
        if (!(emax[i] < 1e-4)) bad = 1;
    if (d.steps != (uint64_t)n) bad = 1;
    return bad;
}
