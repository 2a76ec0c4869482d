/* Tests of the FB_UwmlAstSmcEso behaviour model (fb_uwml.h, mirrored by the ST block):
 * PLCopen Enable/Valid/Busy/Error/ErrorID, the cycle-time check, parameters applied at a cycle
 * boundary and bumplessly, error latching and recovery by Enable. Exit status 0 = all pass. */
#include <stdio.h>
#include <math.h>
#include "fb_uwml.h"
#include "plant.h"

static FbUwmlAstSmcEso fb; /* static, as a PLC instance */
static int failures = 0;
#define CHECK(cond)                                                                   \
    do {                                                                              \
        if (!(cond)) { fprintf(stderr, "fb_test:%d: %s\n", __LINE__, #cond); failures++; } \
    } while (0)

static double q[3] = {0.294, 0.158, -0.105}, dq[3] = {0, 0, 0};
static double t = 0.0;

/* One PLC cycle: read the plant, call the block, write the torque to the plant. */
static void cycle(void) {
    uwml_paper_reference(t, fb.qRef, fb.dqRef, fb.ddqRef);
    memcpy(fb.q, q, sizeof q);
    memcpy(fb.dq, dq, sizeof dq);
    fb_uwml_astsmc_eso(&fb);
    plant_period(t, 1e-3, q, dq, fb.Tau);
    t += 1e-3;
}

int main(void) {
    int k;
    UwmlAstSmcEsoParams good;
    uwml_astsmc_eso_params_table3(&good);
    fb.Params = good;
    fb.CycleTime = 1e-3;
    fb.CycleTolerance = 0.05;

    cycle(); /* disabled */
    CHECK(!fb.Valid && !fb.Busy && !fb.Error && fb.ErrorID == 0 && fb.Tau[0] == 0.0);

    fb.Enable = 1; /* enable with a task period that does not match h */
    fb.CycleTime = 2e-3;
    cycle();
    CHECK(fb.Error && fb.ErrorID == UWML_E_CYCLE_TIME && !fb.Valid && !fb.Busy && fb.Tau[1] == 0.0);
    fb.CycleTime = 1e-3;
    cycle(); /* latched until Enable falls */
    CHECK(fb.Error && fb.ErrorID == UWML_E_CYCLE_TIME);
    fb.Enable = 0;
    cycle();
    CHECK(!fb.Error && fb.ErrorID == 0);

    fb.Params.lambda1[1] = -1.0; /* invalid parameters at enable */
    fb.Enable = 1;
    cycle();
    CHECK(fb.Error && fb.ErrorID == UWML_E_PARAM_LAMBDA1);
    fb.Enable = 0;
    cycle();
    fb.Params = good;
    fb.Enable = 1;
    for (k = 0; k < 3000; k++) cycle();
    CHECK(fb.Valid && fb.Busy && !fb.Error && fb.Diag.steps == 3000);
    CHECK(fabs(fb.qRef[0] - q[0]) < 1e-3);

    /* Rejected parameter set: the controller keeps running on the old one. */
    fb.Params.epsilon[0] = 0.0;
    fb.ApplyParams = 1;
    cycle();
    CHECK(fb.Valid && !fb.Error && !fb.ParamsApplied && fb.ParamsErrorID == UWML_E_PARAM_EPSILON);
    fb.ApplyParams = 0;
    cycle();

    /* Accepted set, applied on the rising edge only, bumplessly: the torque does not jump. */
    {
        double before[3], jump = 0.0;
        int j;
        fb.Params = good;
        fb.Params.k10[0] = 13.0;
        cycle();
        memcpy(before, fb.Tau, sizeof before);
        fb.ApplyParams = 1;
        cycle();
        CHECK(fb.ParamsApplied && fb.ParamsErrorID == 0 && fb.Valid);
        for (j = 0; j < 3; j++) jump = fmax(jump, fabs(fb.Tau[j] - before[j]));
        CHECK(jump < 5.0); /* N.m between consecutive cycles: no reset transient */
        cycle();
        CHECK(!fb.ParamsApplied); /* only on the edge */
        fb.ApplyParams = 0;
    }

    /* A jitter within the tolerance is fine, a period outside it is an error at run time. */
    fb.CycleTime = 1.04e-3;
    cycle();
    CHECK(fb.Valid && !fb.Error);
    fb.CycleTime = 1.2e-3;
    cycle();
    CHECK(fb.Error && fb.ErrorID == UWML_E_CYCLE_TIME && !fb.Valid && fb.Tau[2] == 0.0);
    fb.CycleTime = 1e-3;

    /* Re-enable starts over; a non-finite measurement is an error with zero torque. */
    fb.Enable = 0;
    cycle();
    fb.Enable = 1;
    cycle();
    CHECK(fb.Valid && fb.Diag.steps == 1);
    q[1] = NAN;
    cycle();
    CHECK(fb.Error && fb.ErrorID == UWML_E_INPUT_NOT_FINITE && fb.Tau[0] == 0.0 && !fb.Valid);

    printf("fb_test: FB_UwmlAstSmcEso behaviour model: %s (%d failures)\n",
           failures ? "FAILED" : "all checks pass", failures);
    return failures != 0;
}
