//! Record Rust runs for the C replay (`c/replay.c`): each case of `tests/common/cases.rs` runs
//! 10^5 steps of the core's controller (`Controller::step_into`, rigid paper leg) on the
//! paper-sim loop, and its inputs and torques go to `DIR/NAME.bin`:
//!
//! ```text
//! "UWMLRPL1"  u32 controller id (1 ASTSMC-ESO, 2 SMC-ESO, 3 SMC, 4 AFSMC)
//!             u32 observer_init (UWML_OBSERVER_INIT_*), u32 delay_periods, u32 0
//!             f64[3] tau_max (INFINITY = no limit)   u64 n
//! n × f64[18]: q, dq, q_ref, dq_ref, ddq_ref, tau     (little-endian, native bit patterns)
//! ```
//!
//! The replay starts from the preset (Table 3 for ASTSMC-ESO, Table 6 otherwise) with these
//! options. Usage: `cargo run --release -p uwml_ffi --example record -- DIR [STEPS]`.

#[path = "../tests/common/cases.rs"]
mod cases;
#[path = "../tests/common/paper_loop.rs"]
mod paper_loop;

use std::io::Write;
use uwml_core::control::{AnyParams, ControlOutput, Controller, ObserverInit, Reference};
use uwml_core::leg::{LegParams, RigidLeg};

fn main() -> std::io::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/ffi".into()));
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    std::fs::create_dir_all(&dir)?;
    for case in cases::cases() {
        let (obs, delay, tau_max) = match &case.params {
            AnyParams::AstSmcEso(p) => (p.observer_init, p.delay_periods, p.tau_max),
            AnyParams::SmcEso(p) => (p.observer_init, p.delay_periods, p.tau_max),
            AnyParams::Smc(p) => (ObserverInit::Measured, p.delay_periods, p.tau_max),
            AnyParams::Afsmc(p) => (ObserverInit::Measured, p.delay_periods, p.tau_max),
        };
        let mut ctrl = case
            .params
            .build(RigidLeg::new(LegParams::paper()))
            .expect("the cases are valid");
        let mut o = ControlOutput {
            tau: [0.0; 3],
            tau_unlimited: [0.0; 3],
            s: [0.0; 3],
            x_hat: [[0.0; 3]; 3],
            l_gain: [0.0; 3],
            saturated: [false; 3],
            input_fault: false,
        };
        let mut buf: Vec<u8> = Vec::with_capacity(64 + steps * 144);
        buf.extend_from_slice(b"UWMLRPL1");
        let obs_code: u32 = match obs {
            ObserverInit::Measured => 0,
            ObserverInit::Zero => 1,
        };
        for w in [case.id, obs_code, delay as u32, 0] {
            buf.extend_from_slice(&w.to_le_bytes());
        }
        for x in tau_max.unwrap_or([f64::INFINITY; 3]) {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        buf.extend_from_slice(&(steps as u64).to_le_bytes());
        paper_loop::run(
            steps,
            case.params.h(),
            |q, dq, qr, dqr, ddqr| {
                let r = Reference {
                    q: *qr,
                    dq: *dqr,
                    ddq: *ddqr,
                };
                ctrl.step_into(q, dq, &r, &mut o);
                o.tau
            },
            |r| {
                for v in [r.q, r.dq, r.q_ref, r.dq_ref, r.ddq_ref, r.tau] {
                    for x in v {
                        buf.extend_from_slice(&x.to_le_bytes());
                    }
                }
            },
        );
        let path = dir.join(format!("{}.bin", case.name));
        std::fs::File::create(&path)?.write_all(&buf)?;
        println!(
            "recorded {} steps of {} to {}",
            steps,
            case.name,
            path.display()
        );
    }
    Ok(())
}
