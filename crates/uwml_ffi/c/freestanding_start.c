/* A freestanding image around the no-std build of the ABI: no libc, no start files, no libm —
 * only memcpy and memset, defined here the way a PLC runtime or a bare-metal BSP provides them.
 * scripts/check_ffi.sh links it with `-nostdlib -static`: the link succeeds only if the
 * library needs nothing else. Never run (it has no exit); linking is the check. */
#include <stddef.h>
#include "uwml.h"

void *memcpy(void *dst, const void *src, size_t n) {
    unsigned char *d = (unsigned char *)dst;
    const unsigned char *s = (const unsigned char *)src;
    while (n--) *d++ = *s++;
    return dst;
}

void *memset(void *dst, int c, size_t n) {
    unsigned char *d = (unsigned char *)dst;
    while (n--) *d++ = (unsigned char)c;
    return dst;
}

static UwmlAstSmcEso ast;
static UwmlSmcEso smc_eso;
static UwmlSmc smc;
static UwmlAfsmc afsmc;
volatile double sink;

void _start(void) {
    UwmlAstSmcEsoParams pa;
    UwmlSmcEsoParams pe;
    UwmlSmcParams ps;
    UwmlAfsmcParams pf;
    UwmlDiagnostics d;
    double q[3] = {0.3, 0.2, -0.1}, z[3] = {0.0, 0.0, 0.0}, qr[3], dqr[3], ddqr[3], tau[3];
    uwml_astsmc_eso_params_table3(&pa);
    uwml_astsmc_eso_init(&ast, &pa);
    uwml_astsmc_eso_set_underwater(&ast, UWML_TERMS_ALL, 10.1, 2.0);
    uwml_paper_reference(0.5, qr, dqr, ddqr);
    uwml_astsmc_eso_step(&ast, q, z, qr, dqr, ddqr, tau);
    uwml_astsmc_eso_set_params(&ast, &pa);
    uwml_astsmc_eso_diagnostics(&ast, &d);
    uwml_smc_eso_params_table6(&pe);
    uwml_smc_eso_init(&smc_eso, &pe);
    uwml_smc_eso_step(&smc_eso, q, z, qr, dqr, ddqr, tau);
    uwml_smc_params_table6(&ps);
    uwml_smc_init(&smc, &ps);
    uwml_smc_step(&smc, q, z, qr, dqr, ddqr, tau);
    uwml_afsmc_params_table6(&pf);
    uwml_afsmc_init(&afsmc, &pf);
    uwml_afsmc_step(&afsmc, q, z, qr, dqr, ddqr, tau);
    sink = tau[0] + d.s[0] + (double)uwml_abi_version() + (double)*uwml_error_message(3);
    for (;;) {}
}
