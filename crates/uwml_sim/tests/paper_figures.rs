//! The headline figures of `paper-sim`, `paper-sim-uw` and `paper-experiment` (seed 0), printed
//! to the last digit (`{:e}` prints the shortest string that reads back to the same `f64`).
//! A refactoring that claims "same bits" is checked by comparing this output before and after:
//!
//! `cargo test -p uwml_sim --test paper_figures -- --nocapture`

use uwml_core::control::{AfsmcParams, AnyParams, AstSmcEsoParams, SmcEsoParams, SmcParams};
use uwml_sim::scenario::{PAPER_EXPERIMENT, PAPER_SIM, PAPER_SIM_UW};
use uwml_sim::sim::run_scenario;

fn print_run(scenario: &uwml_sim::scenario::Scenario, label: &str, p: &AnyParams) {
    let s = run_scenario(scenario, p, None, 0, |_| {}).expect("scenario runs");
    let m = s.metrics.overall;
    let f = m.foot();
    println!("{} {} steps {}", scenario.name, label, s.n_steps);
    for j in 0..3 {
        println!("  joint {} max err {:e} rad", j + 1, m.joint_err_max[j]);
    }
    for a in 0..3 {
        println!(
            "  axis {} Me {:e} mu_e {:e} sigma_e {:e} mm",
            a, f.me[a], f.mu_e[a], f.sigma_e[a]
        );
    }
    for j in 0..3 {
        println!("  joint {} tau peak {:e} N·m", j + 1, m.tau_peak[j]);
    }
}

#[test]
fn print_paper_figures() {
    let controllers = [
        (
            "ASTSMC-ESO",
            AnyParams::AstSmcEso(AstSmcEsoParams::table3()),
        ),
        ("SMC-ESO", AnyParams::SmcEso(SmcEsoParams::table6())),
        ("SMC", AnyParams::Smc(SmcParams::table6())),
        ("AFSMC", AnyParams::Afsmc(AfsmcParams::table6())),
    ];
    for sc in [&PAPER_SIM, &PAPER_SIM_UW] {
        for (label, p) in &controllers {
            print_run(sc, label, p);
        }
    }
    print_run(&PAPER_EXPERIMENT, "ASTSMC-ESO", &controllers[0].1);
}
