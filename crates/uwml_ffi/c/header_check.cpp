// The header from C++11 (`c++ -std=c++11 -Wall -Wextra -Werror`): the states are standard-layout
// PODs a C++ module (a TwinCAT TcCOM class, a CODESYS component) can hold as members, and the
// functions link with C linkage. Runs a few steps of each controller.
#include <cmath>
#include <cstdio>
#include <type_traits>
#include "uwml.h"

static_assert(std::is_standard_layout<UwmlAstSmcEso>::value, "state is standard layout");
static_assert(std::is_trivially_copyable<UwmlAstSmcEso>::value, "state is trivially copyable");
static_assert(sizeof(UwmlAstSmcEso) == UWML_ASTSMC_ESO_WORDS * 8, "state size is the words");
static_assert(alignof(UwmlAstSmcEso) == alignof(uint64_t), "u64 alignment only");
static_assert(std::is_pod<UwmlAstSmcEsoParams>::value, "params are POD");

namespace {
// A PLC-module-like owner: the states are members, no heap.
struct Module {
    UwmlAstSmcEso ast;
    UwmlSmcEso smc_eso;
    UwmlSmc smc;
    UwmlAfsmc afsmc;
};
Module module_instance;
}  // namespace

int main() {
    UwmlAstSmcEsoParams pa;
    UwmlSmcEsoParams pe;
    UwmlSmcParams ps;
    UwmlAfsmcParams pf;
    int bad = 0;
    bad |= uwml_astsmc_eso_params_table6(&pa) | uwml_astsmc_eso_init(&module_instance.ast, &pa);
    bad |= uwml_smc_eso_params_table6(&pe) | uwml_smc_eso_init(&module_instance.smc_eso, &pe);
    bad |= uwml_smc_params_table6(&ps) | uwml_smc_init(&module_instance.smc, &ps);
    bad |= uwml_afsmc_params_table6(&pf) | uwml_afsmc_init(&module_instance.afsmc, &pf);
    const double q[3] = {0.3, 0.2, -0.1}, dq[3] = {0.0, 0.0, 0.0};
    double qr[3], dqr[3], ddqr[3], tau[3];
    for (int k = 0; k < 10 && !bad; ++k) {
        bad |= uwml_paper_reference(k * 1e-3, qr, dqr, ddqr);
        bad |= uwml_astsmc_eso_step(&module_instance.ast, q, dq, qr, dqr, ddqr, tau);
        bad |= uwml_smc_eso_step(&module_instance.smc_eso, q, dq, qr, dqr, ddqr, tau);
        bad |= uwml_smc_step(&module_instance.smc, q, dq, qr, dqr, ddqr, tau);
        bad |= uwml_afsmc_step(&module_instance.afsmc, q, dq, qr, dqr, ddqr, tau);
        for (double t : tau) bad |= !std::isfinite(t);
    }
    std::printf("header_check (C++11): four controllers stepped through uwml.h: %s\n",
                bad ? "FAILED" : "ok");
    return bad;
}
