/* A 1 kHz cyclic task shaped like a PLC task: a real-time thread wakes at absolute times
 * (clock_nanosleep TIMER_ABSTIME, so lateness does not accumulate), reads its inputs (here the
 * simulated leg; on hardware the CANopen TPDOs of docs/canopen.md, received after the SYNC),
 * calls the block FB_UwmlAstSmcEso (its C behaviour model fb_uwml.h), writes its outputs (the
 * torque; on hardware the RPDOs sent before the next SYNC), and keeps statistics. It tries
 * SCHED_FIFO (priority 80) and memory locking when UWML_CYCLIC_RT=1 is set (off by default: a
 * shared CI machine), and goes on without them when not permitted.
 * Usage: cyclic_task [CYCLES]  (default 2000 = 2 s). Exit status 0 when the block stayed Valid;
 * timing figures are printed, not asserted (a shared machine is not a PLC). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>
#include "fb_uwml.h"
#include "plant.h"

#define PERIOD_NS 1000000L

static FbUwmlAstSmcEso fb;
static double q[3] = {0.294, 0.158, -0.105}, dq[3] = {0, 0, 0};

static int64_t ns(const struct timespec *t) { return (int64_t)t->tv_sec * 1000000000LL + t->tv_nsec; }

static void add_period(struct timespec *t) {
    t->tv_nsec += PERIOD_NS;
    while (t->tv_nsec >= 1000000000L) { t->tv_nsec -= 1000000000L; t->tv_sec++; }
}

int main(int argc, char **argv) {
    long cycles = argc > 1 ? atol(argv[1]) : 2000, k, overruns = 0, invalid = 0;
    struct timespec next, now, done;
    struct sched_param sp;
    int64_t late_max = 0, late_sum = 0, exec_max = 0, exec_sum = 0;
    double t = 0.0;
    int rt;

    rt = 0;
    if (getenv("UWML_CYCLIC_RT") && atoi(getenv("UWML_CYCLIC_RT")) == 1) {
        sp.sched_priority = 80;
        rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
        if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) { /* not permitted here: go on */ }
    }

    uwml_astsmc_eso_params_table3(&fb.Params);
    fb.CycleTime = PERIOD_NS * 1e-9; /* the task's configured period, as a PLC reports it */
    fb.CycleTolerance = 0.05;
    fb.Enable = 1;

    clock_gettime(CLOCK_MONOTONIC, &next);
    for (k = 0; k < cycles; k++) {
        int64_t late, exec;
        add_period(&next);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {}
        clock_gettime(CLOCK_MONOTONIC, &now);
        /* inputs */
        uwml_paper_reference(t, fb.qRef, fb.dqRef, fb.ddqRef);
        memcpy(fb.q, q, sizeof q);
        memcpy(fb.dq, dq, sizeof dq);
        /* program */
        fb_uwml_astsmc_eso(&fb);
        if (!fb.Valid) invalid++;
        clock_gettime(CLOCK_MONOTONIC, &done);
        /* outputs: the torque to the (simulated) drives */
        plant_period(t, 1e-3, q, dq, fb.Tau);
        t += 1e-3;
        late = ns(&now) - ns(&next);
        exec = ns(&done) - ns(&now);
        if (late > late_max) late_max = late;
        if (exec > exec_max) exec_max = exec;
        late_sum += late;
        exec_sum += exec;
        if (ns(&done) > ns(&next) + PERIOD_NS) overruns++;
    }
    printf("cyclic_task: %ld cycles at 1 kHz (%s): wake-up lateness mean %.1f us max %.1f us; "
           "block execution mean %.2f us max %.2f us; %ld overruns; block not Valid in %ld "
           "cycles; final |e| = %.2e rad\n",
           cycles, rt ? "SCHED_FIFO" : "normal scheduling", late_sum / 1e3 / cycles,
           late_max / 1e3, exec_sum / 1e3 / cycles, exec_max / 1e3, overruns, invalid,
           fabs(fb.qRef[0] - q[0]));
    return invalid != 0;
}
