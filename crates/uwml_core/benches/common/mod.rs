//! Shared workloads of the criterion benches (`core.rs`) and the instruction-count binary
//! (`icount.rs`), so the timed figure and the counted figure are the same code.
//!
//! Inputs cycle through 64 states near the gait's start: a fresh configuration each call (no
//! constant folding, no cache of the last answer), and in ± pairs around the reference so the
//! controllers' integrators (ξ, ueq) oscillate instead of drifting over millions of steps.
#![allow(dead_code)]

use std::hint::black_box;
use uwml_core::control::{
    Afsmc, AfsmcParams, AstSmcEso, AstSmcEsoParams, ControlOutput, Controller, Reference, Smc,
    SmcEso, SmcEsoParams, SmcParams,
};
use uwml_core::dynamics::NominalDynamics;
use uwml_core::leg::{LegParams, RigidLeg};
use uwml_core::math::Vec3;
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};

/// Number of distinct inputs (a power of two: the index is `k & (N - 1)`).
pub const N_INPUTS: usize = 64;

/// One measured state and its reference.
#[derive(Clone, Copy)]
pub struct Input {
    pub q: Vec3,
    pub dq: Vec3,
    pub r: Reference,
}

/// Deterministic inputs: q_ref(0) ± small errors (SplitMix64, no dependency).
pub fn inputs() -> [Input; N_INPUTS] {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let r = Reference {
        q: [0.2942, 0.3670, -0.2803],
        dq: [0.01, 0.12, -0.05],
        ddq: [0.3, -0.2, 0.4],
    };
    let mut out = [Input {
        q: r.q,
        dq: r.dq,
        r,
    }; N_INPUTS];
    for k in 0..N_INPUTS / 2 {
        let dq_e = [1e-3 * next(), 1e-3 * next(), 1e-3 * next()];
        let q_e = [1e-4 * next(), 1e-4 * next(), 1e-4 * next()];
        for (idx, sgn) in [(k, 1.0), (k + N_INPUTS / 2, -1.0)] {
            out[idx].q = [
                r.q[0] + sgn * q_e[0],
                r.q[1] + sgn * q_e[1],
                r.q[2] + sgn * q_e[2],
            ];
            out[idx].dq = [
                r.dq[0] + sgn * dq_e[0],
                r.dq[1] + sgn * dq_e[1],
                r.dq[2] + sgn * dq_e[2],
            ];
        }
    }
    out
}

/// The controller's nominal model with every underwater term docs/disturbances.md lets it compensate
/// (τfn, τsn, τwn = drag + buoyancy, added mass in Mn: the `paper-sim-uw` choice), at 1000 m,
/// over the rigid leg with its products precomputed (`RigidLeg`, what uwml's hot paths use).
pub fn uw_nominal() -> UnderwaterNominal<RigidLeg> {
    UnderwaterNominal::new(
        RigidLeg::new(LegParams::paper()),
        UnderwaterParams::DEFAULT,
        NominalSplit::DEFAULT,
        Terms::ALL,
        Environment::DEPTH_1000M,
    )
    .expect("default underwater parameters are valid")
}

/// Every controller of the benches, on the rigid nominal model (`RigidLeg`, as `uwml.AstSmcEso`
/// and `simulate` build them) or with underwater compensation (`_uw`).
pub enum AnyCtrl {
    Ast(AstSmcEso<RigidLeg>),
    AstUw(AstSmcEso<UnderwaterNominal<RigidLeg>>),
    SmcEso(SmcEso<RigidLeg>),
    SmcEsoUw(SmcEso<UnderwaterNominal<RigidLeg>>),
    Smc(Smc<RigidLeg>),
    SmcUw(Smc<UnderwaterNominal<RigidLeg>>),
    Afsmc(Afsmc<RigidLeg>),
    AfsmcUw(Afsmc<UnderwaterNominal<RigidLeg>>),
}

/// Names of the controller figures, in table order.
pub const CONTROLLERS: [&str; 8] = [
    "astsmc_eso",
    "astsmc_eso_uw",
    "smc_eso",
    "smc_eso_uw",
    "smc",
    "smc_uw",
    "afsmc",
    "afsmc_uw",
];

/// Build a controller figure by name (Table 3 for ASTSMC-ESO, Table 6 for the others).
pub fn controller(name: &str) -> Option<AnyCtrl> {
    let leg = RigidLeg::new(LegParams::paper());
    Some(match name {
        "astsmc_eso" => AnyCtrl::Ast(AstSmcEso::new(AstSmcEsoParams::table3(), leg).ok()?),
        "astsmc_eso_uw" => {
            AnyCtrl::AstUw(AstSmcEso::new(AstSmcEsoParams::table3(), uw_nominal()).ok()?)
        }
        "smc_eso" => AnyCtrl::SmcEso(SmcEso::new(SmcEsoParams::table6(), leg).ok()?),
        "smc_eso_uw" => AnyCtrl::SmcEsoUw(SmcEso::new(SmcEsoParams::table6(), uw_nominal()).ok()?),
        "smc" => AnyCtrl::Smc(Smc::new(SmcParams::table6(), leg).ok()?),
        "smc_uw" => AnyCtrl::SmcUw(Smc::new(SmcParams::table6(), uw_nominal()).ok()?),
        "afsmc" => AnyCtrl::Afsmc(Afsmc::new(AfsmcParams::table6(), leg).ok()?),
        "afsmc_uw" => AnyCtrl::AfsmcUw(Afsmc::new(AfsmcParams::table6(), uw_nominal()).ok()?),
        _ => return None,
    })
}

impl AnyCtrl {
    /// One step into the caller's output (`Controller::step_into`, the controllers' primitive;
    /// static dispatch inside each arm, the match is one predictable branch). The output is not
    /// moved: the step writes every field of `out` in place.
    #[inline(always)]
    pub fn step_into(&mut self, x: &Input, out: &mut ControlOutput) {
        match self {
            AnyCtrl::Ast(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::AstUw(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::SmcEso(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::SmcEsoUw(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::Smc(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::SmcUw(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::Afsmc(c) => c.step_into(&x.q, &x.dq, &x.r, out),
            AnyCtrl::AfsmcUw(c) => c.step_into(&x.q, &x.dq, &x.r, out),
        }
    }
}

/// The output every controller figure steps into, stale on purpose (NaN values, flags set): a
/// step must overwrite every field, which `core.rs` checks after each figure.
pub fn output() -> ControlOutput {
    ControlOutput {
        tau: [f64::NAN; 3],
        tau_unlimited: [f64::NAN; 3],
        s: [f64::NAN; 3],
        x_hat: [[f64::NAN; 3]; 3],
        l_gain: [f64::NAN; 3],
        saturated: [true; 3],
        input_fault: true,
    }
}

/// One controller figure: a step from input `x` into `out`, then the whole output handed to
/// `black_box` by reference (every field counts as read; nothing is copied).
#[inline(always)]
pub fn controller_step(c: &mut AnyCtrl, x: &Input, out: &mut ControlOutput) {
    c.step_into(black_box(x), out);
    black_box(&*out);
}

/// The dynamics figures compared with Pinocchio (same names as bench/cpp/pinocchio_leg.cpp).
pub const DYNAMICS: [&str; 5] = ["crba", "coriolis_matrix", "gravity", "mcg", "m_nle"];

/// The leg as the dynamics figures use it: `LegParams` (M, the matrix C and G are its methods)
/// and `RigidLeg` (its products precomputed; the hot path of controllers and plant).
pub struct Models {
    pub leg: LegParams,
    pub rigid: RigidLeg,
}

impl Models {
    pub fn paper() -> Self {
        Models {
            leg: LegParams::paper(),
            rigid: RigidLeg::new(LegParams::paper()),
        }
    }
}

/// One dynamics figure; returns a scalar that depends on every output so nothing is elided.
#[inline(always)]
pub fn dynamics(name: &str, models: &Models, x: &Input) -> f64 {
    let leg = &models.leg;
    match name {
        "crba" => {
            let m = leg.mass_matrix(&x.q);
            m[0][0] + m[1][2]
        }
        "coriolis_matrix" => {
            let c = leg.coriolis_matrix(&x.q, &x.dq);
            c[0][1] + c[2][2]
        }
        "gravity" => leg.gravity(&x.q)[1],
        // What Pinocchio's three calls produce: M, the matrix C, G.
        "mcg" => {
            let m = leg.mass_matrix(&x.q);
            let c = leg.coriolis_matrix(&x.q, &x.dq);
            let g = leg.gravity(&x.q);
            m[0][0] + c[0][1] + g[1]
        }
        // What a controller needs: M and C q̇ + G (Pinocchio: crba + nonLinearEffects), on the
        // leg with its products precomputed (`RigidLeg`, bit-identical to `LegParams`).
        "m_nle" => {
            let t = models.rigid.rigid_body_terms(&x.q, &x.dq);
            t.m[0][0] + t.c_dq[1] + t.g[1]
        }
        _ => f64::NAN,
    }
}

/// `Mn(q)` and the bias of the underwater nominal model (the compensation's own cost).
#[inline(always)]
pub fn uw_nominal_terms(n: &UnderwaterNominal<RigidLeg>, x: &Input) -> f64 {
    let (m, b) = n.mass_and_bias(&x.q, &x.dq);
    m[0][0] + b[1]
}

/// Plant figures (same work as the MuJoCo baseline: rigid leg, no disturbance schedule, one
/// 1 ms period with the torque held): name → RK4 sub-steps.
pub const PLANT: [(&str, usize); 2] = [("plant_period_10", 10), ("plant_period_1", 1)];

/// The rigid plant of the plant figures, prepared as `paper-sim` integrates it.
pub fn rigid_plant() -> uwml_sim::plant::PreparedRigidPlant {
    uwml_sim::plant::RigidPlant {
        leg: LegParams::paper(),
        conditions: uwml_sim::plant::PaperConditions::none(),
    }
    .prepared()
}

/// One control period of the plant from input `x` with a torque near gravity compensation.
#[inline(always)]
pub fn plant_period<P: uwml_sim::plant::PlantDynamics>(
    plant: &P,
    substeps: usize,
    x: &Input,
) -> f64 {
    let s = uwml_sim::plant::PlantState { q: x.q, dq: x.dq };
    let tau = [5.0, 180.0, 10.0];
    let y = uwml_sim::plant::integrate(plant, 1.0, &s, &tau, 1e-3, substeps);
    y.q[1] + y.dq[2]
}
