//! Bit identity of the ABI: 10^5 steps of a Rust run of each controller on the paper-sim loop
//! (the core's `Controller::step_into` on the rigid paper leg), replayed through the
//! `extern "C"` functions (called from Rust here; `c/replay.c` does the same from C on the
//! recorded file). Every torque must have the same bits.

#[path = "common/cases.rs"]
mod cases;
#[path = "common/paper_loop.rs"]
mod paper_loop;

use uwml_core::control::{AnyParams, ControlOutput, Controller, Reference};
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_ffi::*;

const STEPS: usize = 100_000;

/// Drive the ABI controller of `params` over `recs`; the torque of each step.
fn replay(params: &AnyParams, recs: &[paper_loop::Record]) -> Vec<[f64; 3]> {
    let mut words = vec![0u64; UWML_ASTSMC_ESO_WORDS.max(UWML_AFSMC_WORDS)];
    let st = words.as_mut_ptr();
    let mut out = Vec::with_capacity(recs.len());
    // SAFETY (test): `words` is larger than every state and u64-aligned; pointers to locals.
    unsafe {
        let code = match params {
            AnyParams::AstSmcEso(p) => {
                uwml_astsmc_eso_init(st.cast(), &UwmlAstSmcEsoParams::from_core(p))
            }
            AnyParams::SmcEso(p) => uwml_smc_eso_init(st.cast(), &UwmlSmcEsoParams::from_core(p)),
            AnyParams::Smc(p) => uwml_smc_init(st.cast(), &UwmlSmcParams::from_core(p)),
            AnyParams::Afsmc(p) => uwml_afsmc_init(st.cast(), &UwmlAfsmcParams::from_core(p)),
        };
        assert_eq!(code, UWML_OK);
        for r in recs {
            let mut tau = [f64::NAN; 3];
            let args = (
                r.q.as_ptr(),
                r.dq.as_ptr(),
                r.q_ref.as_ptr(),
                r.dq_ref.as_ptr(),
                r.ddq_ref.as_ptr(),
            );
            let code = match params {
                AnyParams::AstSmcEso(_) => uwml_astsmc_eso_step(
                    st.cast(),
                    args.0,
                    args.1,
                    args.2,
                    args.3,
                    args.4,
                    tau.as_mut_ptr(),
                ),
                AnyParams::SmcEso(_) => uwml_smc_eso_step(
                    st.cast(),
                    args.0,
                    args.1,
                    args.2,
                    args.3,
                    args.4,
                    tau.as_mut_ptr(),
                ),
                AnyParams::Smc(_) => uwml_smc_step(
                    st.cast(),
                    args.0,
                    args.1,
                    args.2,
                    args.3,
                    args.4,
                    tau.as_mut_ptr(),
                ),
                AnyParams::Afsmc(_) => uwml_afsmc_step(
                    st.cast(),
                    args.0,
                    args.1,
                    args.2,
                    args.3,
                    args.4,
                    tau.as_mut_ptr(),
                ),
            };
            assert_eq!(code, UWML_OK);
            out.push(tau);
        }
    }
    out
}

#[test]
fn abi_torques_are_bit_identical_to_the_rust_step_over_1e5_steps() {
    for case in cases::cases() {
        let mut ctrl = case
            .params
            .build(RigidLeg::new(LegParams::paper()))
            .unwrap();
        let mut o = ControlOutput {
            tau: [0.0; 3],
            tau_unlimited: [0.0; 3],
            s: [0.0; 3],
            x_hat: [[0.0; 3]; 3],
            l_gain: [0.0; 3],
            saturated: [false; 3],
            input_fault: false,
        };
        let mut recs = Vec::with_capacity(STEPS);
        let mut saturated = 0usize;
        paper_loop::run(
            STEPS,
            case.params.h(),
            |q, dq, qr, dqr, ddqr| {
                let r = Reference {
                    q: *qr,
                    dq: *dqr,
                    ddq: *ddqr,
                };
                ctrl.step_into(q, dq, &r, &mut o);
                saturated += o.saturated.iter().any(|&s| s) as usize;
                o.tau
            },
            |r| recs.push(*r),
        );
        let abi = replay(&case.params, &recs);
        let mismatches = recs
            .iter()
            .zip(&abi)
            .filter(|(r, a)| r.tau.map(f64::to_bits) != a.map(f64::to_bits))
            .count();
        let last = recs.last().unwrap();
        let err = (0..3)
            .map(|i| (last.q_ref[i] - last.q[i]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{}: {} steps, {} bit mismatches, {} steps with a clipped joint, final |e|inf = {:.2e} rad",
            case.name, STEPS, mismatches, saturated, err
        );
        assert_eq!(mismatches, 0, "{}", case.name);
        if case.name == "astsmc_eso_limit" {
            assert!(saturated > 0, "the limit case must exercise the limit");
        }
    }
}
