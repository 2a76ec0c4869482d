//! A rig scenario: its setup, how the named scenarios resolve to it, and the closed-loop runs
//! of `paper-sim-uw` and the rig.

use super::*;
use crate::plant::{PaperConditions, RigidPlant};
use crate::scenario::{BenchModel, Scenario};
use crate::sim::{self, run_closed_loop, LoopConfig, SimError, StepRecord};
use crate::underwater_plant::UnderwaterPlant;
use uwml_core::control::{AnyParams, ObserverInit, RunOptions};
use uwml_core::error::ParamError;
use uwml_core::leg::LegParams;
use uwml_core::traj::Gait;
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};

/// A bench: its parameters and which of its effects are active.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchSetup {
    /// The bench parameters (e.g. from the committed file).
    pub params: BenchParams,
    /// The active effects.
    pub effects: Effects,
}

impl BenchSetup {
    /// The run options the bench imposes on the controller: the observer starts from the
    /// measurement; the delay and the torque limit are known to the controller when active
    /// (so its observer uses the right τa and its anti-windup acts).
    pub fn run_options(&self) -> RunOptions {
        RunOptions {
            observer_init: ObserverInit::Measured,
            delay_periods: if self.effects.delay {
                self.params.delay_periods
            } else {
                0
            },
            tau_max: if self.effects.torque {
                Some([self.params.drive.joint_torque_limit(); 3])
            } else {
                None
            },
        }
    }
}

/// Replace a scenario that names the committed bench ([`BenchModel::PaperExperiment`]) by one
/// carrying the parsed parameters, and impose a bench's run options; other scenarios are
/// returned unchanged.
pub fn resolve_scenario(scenario: &Scenario) -> Result<Scenario, SimError> {
    let mut s = *scenario;
    if let BenchModel::PaperExperiment(effects) = s.bench {
        let params = BenchParams::paper_experiment().map_err(|_| SimError::Config {
            field: "scenarios/paper-experiment.bench.toml",
            allowed: "a valid bench file (checked by the bench tests)",
            value: f64::NAN,
        })?;
        s.bench = BenchModel::Bench(BenchSetup { params, effects });
    }
    if let BenchModel::Bench(setup) = s.bench {
        s.run_options = setup.run_options();
    }
    Ok(s)
}

/// The `paper-sim-uw` arm of [`sim::run_scenario`]: the rigid plant with the paper's conditions
/// plus the true underwater terms (added mass in the plant and in Mn, no rotor inertia, the
/// default nominal split, 1000 m and 2 °C); the controller compensates the nominal terms.
pub fn run_underwater<F: FnMut(&StepRecord)>(
    conditions: PaperConditions,
    params: &AnyParams,
    cfg: &LoopConfig,
    delay_periods: u8,
    record: &mut F,
) -> Result<(), SimError> {
    let leg = LegParams::paper();
    let uw = UnderwaterParams::DEFAULT;
    let env = Environment::DEPTH_1000M;
    let bad = |e: ParamError| SimError::Config {
        field: e.field,
        allowed: e.allowed,
        value: e.value,
    };
    let plant = UnderwaterPlant::new(
        RigidPlant { leg, conditions },
        uw,
        Terms::ALL,
        [0.0; 3],
        env,
    )
    .map_err(bad)?;
    let nominal =
        UnderwaterNominal::new(leg, uw, NominalSplit::DEFAULT, Terms::ALL, env).map_err(bad)?;
    let mut ctrl = params.build(nominal).map_err(SimError::Params)?;
    let mut actuator = sim::IdealActuator::new(delay_periods);
    run_closed_loop(
        &mut ctrl,
        &plant,
        &mut sim::IdealSensor,
        &mut actuator,
        &Gait::paper(),
        &leg,
        cfg,
        record,
    )?;
    Ok(())
}

/// The bench arm of [`sim::run_scenario`] (`paper-experiment` and custom benches): builds the true
/// plant, the controller's nominal model, the sensors (seeded by `seed`) and the drives from
/// `setup`, then runs the loop.
pub fn run_bench<F: FnMut(&StepRecord)>(
    setup: &BenchSetup,
    params: &AnyParams,
    cfg: &LoopConfig,
    seed: u64,
    record: &mut F,
) -> Result<(), SimError> {
    let b = &setup.params;
    let e = setup.effects;
    let bad = |e: ParamError| SimError::Config {
        field: e.field,
        allowed: e.allowed,
        value: e.value,
    };
    b.validate().map_err(bad)?;
    let leg = LegParams::paper();
    let true_leg = if e.mass_mismatch {
        scaled_leg(&leg, b.link_mass_factor)
    } else {
        leg
    };
    let uw = UnderwaterParams::DEFAULT;
    let env = b.underwater.env;
    let (plant_terms, nominal_terms) = if e.underwater {
        (
            Terms::ALL,
            Terms {
                added_mass: b.underwater.added_mass_in_mn,
                ..Terms::ALL
            },
        )
    } else {
        (Terms::NONE, Terms::NONE)
    };
    let rotor = if e.rotor_inertia {
        [b.reflected_rotor_inertia(); 3]
    } else {
        [0.0; 3]
    };
    let plant = UnderwaterPlant::new(
        RigidPlant {
            leg: true_leg,
            conditions: PaperConditions::none(),
        },
        uw,
        plant_terms,
        rotor,
        env,
    )
    .map_err(bad)?;
    let nominal =
        UnderwaterNominal::new(leg, uw, b.underwater.split, nominal_terms, env).map_err(bad)?;
    let mut ctrl = params.build(nominal).map_err(SimError::Params)?;
    // The rig is built from the one drive-train description (uwml_core::drivetrain).
    let train = b.drive_train();
    let mut sensor = JointSensors::from_drive_train(
        &train,
        b.sensor.velocity_noise_std_rad_s,
        e.quantisation,
        e.velocity_noise,
        seed,
    );
    let drive = Drive::from_drive_train(&train, e.torque, e.torque);
    let mut actuator = BenchActuator::new(drive, if e.delay { b.delay_periods } else { 0 });
    run_closed_loop(
        &mut ctrl,
        &plant,
        &mut sensor,
        &mut actuator,
        &Gait::paper(),
        &leg,
        cfg,
        record,
    )?;
    Ok(())
}

/// A bench scenario from the `paper-experiment` template with the given setup (used for the
/// ablation and for custom bench files): start on the path, 40 s, metrics over 8–40 s.
pub fn bench_scenario(setup: BenchSetup) -> Scenario {
    let mut s = crate::scenario::PAPER_EXPERIMENT;
    s.bench = BenchModel::Bench(setup);
    s.run_options = setup.run_options();
    s
}
