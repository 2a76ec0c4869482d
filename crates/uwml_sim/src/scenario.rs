//! Named simulation scenarios as data (docs/scenarios.md; the names are API).
//!
//! A scenario fixes the plant, the initial state, the duration, the metrics window and the
//! controller's run options (`observer_init`, `delay_periods`, `tau_max`, applied to a copy of
//! the caller's parameters); the gains stay the caller's. [`crate::sim::run_scenario`] turns a
//! scenario into a closed-loop run.
//!
//! Extension: further scenarios (`paper-sim-uw`, `paper-experiment`) are added as new
//! constants in [`SCENARIOS`] with a new [`PlantModel`] / [`BenchModel`] variant each, and an
//! arm in `sim::run_scenario`.

use crate::plant::{Interval, PaperConditions};
use uwml_core::control::{ObserverInit, RunOptions};
use uwml_core::math::Vec3;

/// Which true plant a scenario simulates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantModel {
    /// Rigid leg of Table 2 with the paper's schedule of disturbances (38)/(39).
    Rigid(PaperConditions),
    /// The rigid leg with the schedule plus the true underwater terms of docs/disturbances.md
    /// (added mass in the plant and in Mn, no rotor inertia): `paper-sim-uw`.
    Underwater(PaperConditions),
    /// The plant of a bench ([`BenchModel::Bench`] / [`BenchModel::PaperExperiment`]):
    /// mass mismatch, underwater terms and rotor inertia as the bench's effects say.
    Bench,
}

/// Which sensor/actuator stages a scenario uses between plant and controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BenchModel {
    /// Exact measurement, torque applied as commanded (after the controller's delay).
    Ideal,
    /// The committed bench file `scenarios/paper-experiment.bench.toml` with these effects
    /// (resolved into [`BenchModel::Bench`] by [`crate::rig::resolve_scenario`]).
    PaperExperiment(crate::rig::Effects),
    /// A bench with explicit parameters (custom bench files, ablations).
    Bench(crate::rig::BenchSetup),
}

/// Where the run starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InitialState {
    /// Given joint positions \[rad\] at rest.
    At(Vec3),
    /// On the path: `q(0) = q_ref(0)`, `q̇(0) = q̇_ref(0)`.
    OnPath,
}

/// A named scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    /// API name.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Duration \[s\].
    pub duration: f64,
    /// Initial state of the plant.
    pub initial: InitialState,
    /// Run options imposed on the controller.
    pub run_options: RunOptions,
    /// The metrics window \[s\].
    pub metrics_window: Interval,
    /// Per-condition report windows \[s\].
    pub report_windows: &'static [Interval],
    /// True plant.
    pub plant: PlantModel,
    /// Sensor/actuator stages.
    pub bench: BenchModel,
    /// RK4 sub-steps per control period (docs/discretisation.md: 10).
    pub substeps: usize,
}

/// `paper-sim`'s report windows: condition 1, 2, 1, 3, 1 (Section 5.2) within 2–100 s.
pub const PAPER_SIM_WINDOWS: [Interval; 5] = [
    Interval { t0: 2.0, t1: 20.0 },
    Interval { t0: 20.0, t1: 40.0 },
    Interval { t0: 40.0, t1: 60.0 },
    Interval { t0: 60.0, t1: 80.0 },
    Interval {
        t0: 80.0,
        t1: 100.0,
    },
];

/// `paper-sim` (Section 5, docs/scenarios.md): 100 s from q(0) = (0.294, 0.158, −0.105) at rest (135 mm
/// below the path start), zero observer initialisation, no delay, no torque limit, rigid plant
/// with (38) on [20, 40] and (39) on [60, 80], metrics over 2–100 s.
pub const PAPER_SIM: Scenario = Scenario {
    name: "paper-sim",
    description: "the paper's simulation (Section 5): rigid leg, conditions (38) on [20,40] s and (39) on [60,80] s",
    duration: 100.0,
    initial: InitialState::At([0.294, 0.158, -0.105]),
    run_options: RunOptions {
        observer_init: ObserverInit::Zero,
        delay_periods: 0,
        tau_max: None,
    },
    metrics_window: Interval { t0: 2.0, t1: 100.0 },
    report_windows: &PAPER_SIM_WINDOWS,
    plant: PlantModel::Rigid(PaperConditions::paper()),
    bench: BenchModel::Ideal,
    substeps: 10,
};

/// `paper-sim-uw` (docs/scenarios.md): `paper-sim` plus the underwater terms of docs/disturbances.md with the
/// default nominal/true split, added mass in the plant and in Mn, rotor inertia off.
pub const PAPER_SIM_UW: Scenario = Scenario {
    name: "paper-sim-uw",
    description: "paper-sim plus the underwater terms (1000 m, 2 °C; added mass in plant and Mn)",
    plant: PlantModel::Underwater(PaperConditions::paper()),
    ..PAPER_SIM
};

/// `paper-experiment`'s metrics window.
pub const PAPER_EXPERIMENT_WINDOWS: [Interval; 1] = [Interval { t0: 8.0, t1: 40.0 }];

/// `paper-experiment` (Section 6 emulated, docs/scenarios.md): start on the path, measured observer
/// initialisation, 40 s, metrics over 8–40 s, all effects of the committed bench file. The
/// delay and torque limit of `run_options` are replaced from the bench file when run.
pub const PAPER_EXPERIMENT: Scenario = Scenario {
    name: "paper-experiment",
    description:
        "the paper's experiment (Section 6), emulated: the committed bench file, all effects",
    duration: 40.0,
    initial: InitialState::OnPath,
    run_options: RunOptions {
        observer_init: ObserverInit::Measured,
        delay_periods: 1,
        tau_max: None,
    },
    metrics_window: Interval { t0: 8.0, t1: 40.0 },
    report_windows: &PAPER_EXPERIMENT_WINDOWS,
    plant: PlantModel::Bench,
    bench: BenchModel::PaperExperiment(crate::rig::Effects::ALL),
    substeps: 10,
};

/// Every named scenario.
pub const SCENARIOS: &[&Scenario] = &[&PAPER_SIM, &PAPER_SIM_UW, &PAPER_EXPERIMENT];

/// Look a scenario up by its API name.
pub fn by_name(name: &str) -> Option<&'static Scenario> {
    SCENARIOS.iter().copied().find(|s| s.name == name)
}
