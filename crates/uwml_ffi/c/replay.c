/* Replay a recorded Rust run (examples/record.rs) through the C ABI and compare every torque bit
 * for bit. Usage: replay FILE... ; exit status 0 only if every step of every file matches.
 * The Rust run stepped the core's controller directly; this program starts the same controller
 * from its preset through uwml.h, feeds it the recorded measurements and references, and
 * compares the torque words with memcmp (NaN-safe, sign-of-zero-exact). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "uwml.h"

typedef union {
    UwmlAstSmcEso ast;
    UwmlSmcEso smc_eso;
    UwmlSmc smc;
    UwmlAfsmc afsmc;
} AnyState;

static AnyState state; /* static: the way a PLC program declares it */

static int init_controller(uint32_t id, uint8_t obs, uint8_t delay, const double tau_max[3]) {
    int32_t rc = UWML_E_INTERNAL;
    switch (id) {
    case 1: {
        UwmlAstSmcEsoParams p;
        uwml_astsmc_eso_params_table3(&p);
        p.observer_init = obs;
        p.delay_periods = delay;
        memcpy(p.tau_max, tau_max, sizeof p.tau_max);
        rc = uwml_astsmc_eso_init(&state.ast, &p);
        break;
    }
    case 2: {
        UwmlSmcEsoParams p;
        uwml_smc_eso_params_table6(&p);
        p.observer_init = obs;
        p.delay_periods = delay;
        memcpy(p.tau_max, tau_max, sizeof p.tau_max);
        rc = uwml_smc_eso_init(&state.smc_eso, &p);
        break;
    }
    case 3: {
        UwmlSmcParams p;
        uwml_smc_params_table6(&p);
        p.delay_periods = delay;
        memcpy(p.tau_max, tau_max, sizeof p.tau_max);
        rc = uwml_smc_init(&state.smc, &p);
        break;
    }
    case 4: {
        UwmlAfsmcParams p;
        uwml_afsmc_params_table6(&p);
        p.delay_periods = delay;
        memcpy(p.tau_max, tau_max, sizeof p.tau_max);
        rc = uwml_afsmc_init(&state.afsmc, &p);
        break;
    }
    default:
        break;
    }
    return rc;
}

static int32_t step(uint32_t id, const double *r, double tau[3]) {
    switch (id) {
    case 1: return uwml_astsmc_eso_step(&state.ast, r, r + 3, r + 6, r + 9, r + 12, tau);
    case 2: return uwml_smc_eso_step(&state.smc_eso, r, r + 3, r + 6, r + 9, r + 12, tau);
    case 3: return uwml_smc_step(&state.smc, r, r + 3, r + 6, r + 9, r + 12, tau);
    case 4: return uwml_afsmc_step(&state.afsmc, r, r + 3, r + 6, r + 9, r + 12, tau);
    default: return UWML_E_INTERNAL;
    }
}

static int replay(const char *path) {
    FILE *f = fopen(path, "rb");
    char magic[8];
    uint32_t hdr[4];
    double tau_max[3], rec[18], tau[3];
    uint64_t n, k, mismatches = 0;
    int32_t rc;
    if (!f) { perror(path); return 1; }
    if (fread(magic, 1, 8, f) != 8 || memcmp(magic, "UWMLRPL1", 8) != 0 ||
        fread(hdr, sizeof hdr[0], 4, f) != 4 || fread(tau_max, sizeof tau_max[0], 3, f) != 3 ||
        fread(&n, sizeof n, 1, f) != 1) {
        fprintf(stderr, "%s: not a replay file\n", path);
        fclose(f);
        return 1;
    }
    rc = init_controller(hdr[0], (uint8_t)hdr[1], (uint8_t)hdr[2], tau_max);
    if (rc != UWML_OK) {
        fprintf(stderr, "%s: init failed: %s\n", path, uwml_error_message(rc));
        fclose(f);
        return 1;
    }
    for (k = 0; k < n; k++) {
        if (fread(rec, sizeof rec[0], 18, f) != 18) {
            fprintf(stderr, "%s: truncated at step %llu\n", path, (unsigned long long)k);
            fclose(f);
            return 1;
        }
        rc = step(hdr[0], rec, tau);
        if (rc != UWML_OK || memcmp(tau, rec + 15, sizeof tau) != 0) {
            if (mismatches < 5)
                fprintf(stderr, "%s: step %llu: rc %d, tau (%.17g %.17g %.17g) != (%.17g %.17g %.17g)\n",
                        path, (unsigned long long)k, (int)rc, tau[0], tau[1], tau[2], rec[15],
                        rec[16], rec[17]);
            mismatches++;
        }
    }
    fclose(f);
    printf("replay %s: %llu steps, %llu torques differ in any bit\n", path, (unsigned long long)n,
           (unsigned long long)mismatches);
    return mismatches != 0;
}

int main(int argc, char **argv) {
    int i, bad = 0;
    if (argc < 2) { fprintf(stderr, "usage: replay FILE...\n"); return 2; }
    for (i = 1; i < argc; i++) bad |= replay(argv[i]);
    return bad;
}
