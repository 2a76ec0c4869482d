/* The behaviour model of the IEC 61131-3 block FB_UwmlAstSmcEso (st/FB_UwmlAstSmcEso.st) in C:
 * the same state machine, statement for statement, so the C harness (fb_test.c, cyclic_task.c)
 * tests what the Structured Text does. PLCopen "Enable"-type behaviour:
 *
 *   Enable rising  -> check the ABI version and the cycle time against Params.h, init; Busy while enabled and healthy
 *   Valid          -> Tau holds this cycle's torque (Enable, no error, the step returned 0)
 *   Error/ErrorID  -> latched until Enable falls; Tau = 0 while in error or disabled
 *   ApplyParams    -> on its rising edge, Params is applied bumplessly before this cycle's step
 *                     (a cycle boundary); a rejected set keeps the old one and reports
 *                     ParamsErrorID without stopping the controller
 *   CycleTime      -> measured task period [s]; |CycleTime - h| > CycleTolerance * h is an error
 * Header-only; C99. */
#ifndef UWML_FB_H
#define UWML_FB_H
#include <math.h>
#include <string.h>
#include "uwml.h"

typedef struct FbUwmlAstSmcEso {
    /* VAR_INPUT */
    int Enable;
    UwmlAstSmcEsoParams Params;
    int ApplyParams;
    double CycleTime;      /* [s] measured task period */
    double CycleTolerance; /* [1] relative, e.g. 0.05 */
    double q[3], dq[3], qRef[3], dqRef[3], ddqRef[3];
    /* VAR_OUTPUT */
    int Valid, Busy, Error;
    uint32_t ErrorID;
    int ParamsApplied;      /* TRUE for the cycle in which new parameters were applied */
    uint32_t ParamsErrorID; /* code of the last rejected parameter set, 0 after an accepted one */
    double Tau[3];
    UwmlDiagnostics Diag;
    /* VAR (internal) */
    int enablePrev, applyPrev, active;
    double h;
    UwmlAstSmcEso ctrl;
} FbUwmlAstSmcEso;

static int fb_cycle_ok(const FbUwmlAstSmcEso *fb, double h) {
    return fabs(fb->CycleTime - h) <= fb->CycleTolerance * h;
}

static void fb_zero_tau(FbUwmlAstSmcEso *fb) { fb->Tau[0] = fb->Tau[1] = fb->Tau[2] = 0.0; }

static void fb_uwml_astsmc_eso(FbUwmlAstSmcEso *fb) {
    int32_t rc;
    int rising = fb->Enable && !fb->enablePrev;
    int applyRising = fb->ApplyParams && !fb->applyPrev;
    fb->enablePrev = fb->Enable;
    fb->applyPrev = fb->ApplyParams;
    fb->ParamsApplied = 0;

    if (!fb->Enable) { /* disabled: everything off, error cleared */
        fb->active = 0;
        fb->Valid = fb->Busy = fb->Error = 0;
        fb->ErrorID = 0;
        fb->ParamsErrorID = 0;
        fb_zero_tau(fb);
        return;
    }
    if (rising) {
        fb->Error = 0;
        fb->ErrorID = 0;
        fb->ParamsErrorID = 0;
        fb->active = 0;
        if ((uwml_abi_version() >> 16) != UWML_ABI_VERSION_MAJOR) {
            fb->Error = 1;
            fb->ErrorID = UWML_E_ABI_VERSION;
        } else if (!fb_cycle_ok(fb, fb->Params.h)) {
            fb->Error = 1;
            fb->ErrorID = UWML_E_CYCLE_TIME;
        } else {
            rc = uwml_astsmc_eso_init(&fb->ctrl, &fb->Params);
            if (rc != UWML_OK) {
                fb->Error = 1;
                fb->ErrorID = (uint32_t)rc;
            } else {
                fb->active = 1;
                fb->h = fb->Params.h;
            }
        }
    } else if (fb->active && applyRising) { /* cycle boundary: before this cycle's step */
        rc = uwml_astsmc_eso_set_params(&fb->ctrl, &fb->Params);
        if (rc == UWML_OK) {
            fb->ParamsApplied = 1;
            fb->ParamsErrorID = 0;
            fb->h = fb->Params.h;
        } else {
            fb->ParamsErrorID = (uint32_t)rc;
        }
    }
    if (fb->active && !fb_cycle_ok(fb, fb->h)) {
        fb->active = 0;
        fb->Error = 1;
        fb->ErrorID = UWML_E_CYCLE_TIME;
    }
    if (fb->active) {
        rc = uwml_astsmc_eso_step(&fb->ctrl, fb->q, fb->dq, fb->qRef, fb->dqRef, fb->ddqRef, fb->Tau);
        uwml_astsmc_eso_diagnostics(&fb->ctrl, &fb->Diag);
        if (rc != UWML_OK) {
            fb->active = 0;
            fb->Error = 1;
            fb->ErrorID = (uint32_t)rc;
        }
    }
    fb->Busy = fb->active;
    fb->Valid = fb->active;
    if (!fb->active) fb_zero_tau(fb);
}
#endif
