//! The configuration wired into what the loop runs: the master's configuration, the
//! controller with its nominal model, the gait. The CLI (`uwml rt`) only adds the bus, the
//! files and the real-time setup; tests and other front ends call [`RtConfig::build`] the same
//! way.

use uwml_canopen::drive::MasterConfig;
use uwml_core::control::{
    AfsmcParams, AnyParams, AstSmcEsoParams, Controller, SmcEsoParams, SmcParams,
};
use uwml_core::leg::LegParams;
use uwml_core::traj::{CycloidParams, Gait, TrajError};
use uwml_core::underwater::{
    Environment, NominalSplit, Terms, UnderwaterNominal, UnderwaterParams,
};

use crate::config::{ConfigError, ControllerKind, RtConfig};

/// Why the configuration could not be wired.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// A value of the file (the error names file, key, unit and range).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The paper's gait could not be built.
    #[error("gait: {0}")]
    Gait(#[from] TrajError),
}

/// What [`RtConfig::build`] wires: everything the loop needs that follows from the file.
pub struct RtParts {
    /// The CANopen master's configuration (`[drives]`, SYNC period = `run.period_us`).
    pub master: MasterConfig,
    /// N: consecutive missed cycles tolerated (`safety.missed_cycle_tolerance`, else the
    /// master's).
    pub missed_tolerance: u32,
    /// The configured controller.
    pub controller: Box<dyn Controller + Send>,
    /// The nominal model it compensates (also the holding torque at boot).
    pub nominal: UnderwaterNominal<LegParams>,
    /// The paper's gait.
    pub gait: Gait,
}

impl RtConfig {
    /// Wire this configuration: master configuration, controller, nominal model and gait, in
    /// that order (the first error is returned).
    pub fn build(&self) -> Result<RtParts, BuildError> {
        let master = crate::drives::master_config(self)?;
        let missed_tolerance = self
            .safety
            .missed_cycle_tolerance
            .unwrap_or(u32::from(master.missed_cycle_tolerance));
        let controller = build_controller(self)?;
        let nominal = nominal_model(self)?;
        let gait = Gait::new(LegParams::paper(), CycloidParams::paper())?;
        Ok(RtParts {
            master,
            missed_tolerance,
            controller,
            nominal,
            gait,
        })
    }
}

/// The nominal model the controller compensates, at the configured operating point.
pub fn nominal_model(cfg: &RtConfig) -> Result<UnderwaterNominal<LegParams>, ConfigError> {
    let env = Environment {
        pressure_mpa: cfg.environment.pressure_mpa(),
        temperature_c: cfg.environment.oil_temperature_c,
    };
    let terms = if cfg.controller.underwater_nominal {
        // The paper's nominal model has no added mass (docs/scenarios.md); drag, buoyancy, seal and oil
        // are compensated with the default nominal/true split of docs/disturbances.md.
        Terms {
            added_mass: false,
            ..Terms::ALL
        }
    } else {
        Terms::NONE
    };
    UnderwaterNominal::new(
        LegParams::paper(),
        UnderwaterParams::DEFAULT,
        NominalSplit::DEFAULT,
        terms,
        env,
    )
    .map_err(|e| cfg.error("environment", e.to_string()))
}

/// Build the configured controller (Table 6 gains, `delay_periods = 1`, the configured torque
/// limit as `tau_max`, measured observer initialisation).
pub fn build_controller(cfg: &RtConfig) -> Result<Box<dyn Controller + Send>, ConfigError> {
    let h = f64::from(cfg.run.period_us) * 1e-6;
    let tau_max = Some(cfg.limits.tau_max_nm);
    let om = cfg.controller.omega0;
    let p = match cfg.controller.kind {
        ControllerKind::AstSmcEso => {
            let mut p = AstSmcEsoParams::table6();
            p.h = h;
            p.delay_periods = 1;
            p.tau_max = tau_max;
            if let Some(w) = om {
                p.omega0 = w;
            }
            AnyParams::AstSmcEso(p)
        }
        ControllerKind::SmcEso => {
            let mut p = SmcEsoParams::table6();
            p.h = h;
            p.delay_periods = 1;
            p.tau_max = tau_max;
            if let Some(w) = om {
                p.omega0 = w;
            }
            AnyParams::SmcEso(p)
        }
        ControllerKind::Smc => {
            let mut p = SmcParams::table6();
            p.h = h;
            p.delay_periods = 1;
            p.tau_max = tau_max;
            AnyParams::Smc(p)
        }
        ControllerKind::Afsmc => {
            let mut p = AfsmcParams::table6();
            p.h = h;
            p.delay_periods = 1;
            p.tau_max = tau_max;
            AnyParams::Afsmc(p)
        }
    };
    let model = nominal_model(cfg)?;
    let c = p
        .build(model)
        .map_err(|e| cfg.error("controller", e.to_string()))?;
    Ok(Box::new(c))
}
