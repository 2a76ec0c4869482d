//! Model uncertainty of a scenario (docs/scenarios.md, "Model uncertainty"): the
//! `[uncertainty.<name>]` tables of a scenario file, and one model drawn from them by a seed.
//!
//! ```toml
//! [uncertainty.link_mass_factor]
//! dist = "uniform"      # "uniform" (low, high), "normal" (mean, std) or "lognormal" (mean, std)
//! low = 0.9
//! high = 1.1
//! mode = "factor"       # "factor": multiplies the scenario's value; "absolute": replaces it
//! ```
//!
//! The names ([`NAMES`]) and what they act on (the true plant only; the controller's nominal
//! model stays the scenario's, which is the point of the exercise):
//!
//! | name | target |
//! |---|---|
//! | `link_mass_factor` | every link mass (bench: the bench file's `link_mass_factor`) \[1\] |
//! | `link_inertia_factor` | every link inertia tensor \[1\] |
//! | `seal_friction_factor` | seal torque τf: Coulomb `tc0`, its pressure slope `kp`, viscous `bf0` \[1\] |
//! | `oil_viscosity_factor` | oil viscosity `mu_ref` of τs \[1\] |
//! | `hydro_drag_factor` | drag coefficient `cd` of τw \[1\] |
//! | `disturbance_amplitude_factor` | amplitudes of (38) and (39) \[1\] |
//! | `pressure_mpa` | ambient pressure \[MPa\] (underwater and bench scenarios) |
//! | `temperature_c` | oil temperature \[°C\] (underwater and bench scenarios) |
//!
//! `lognormal`: `ln X ~ N(ln mean, std)`, i.e. `mean` is the median in the target's units and
//! `std` the spread of the logarithm \[1\]. Each name draws from its own stream of the seed, so
//! adding a name to a table does not change the draws of the others.
//! Without `perturb`, none of this applies (the seed only varies the noise).

use crate::prng::{splitmix64, Xoshiro256StarStar};

/// The names an `[uncertainty]` table may carry, in this order (a new target: a name here, an
/// index constant below and its use where the true plant is built, `sim::run_scenario_perturbed`).
pub const NAMES: [&str; 8] = [
    "link_mass_factor",
    "link_inertia_factor",
    "seal_friction_factor",
    "oil_viscosity_factor",
    "hydro_drag_factor",
    "disturbance_amplitude_factor",
    "pressure_mpa",
    "temperature_c",
];

/// Index of `link_mass_factor` in [`NAMES`] (and so on).
pub const LINK_MASS: usize = 0;
/// Index of `link_inertia_factor`.
pub const LINK_INERTIA: usize = 1;
/// Index of `seal_friction_factor`.
pub const SEAL_FRICTION: usize = 2;
/// Index of `oil_viscosity_factor`.
pub const OIL_VISCOSITY: usize = 3;
/// Index of `hydro_drag_factor`.
pub const HYDRO_DRAG: usize = 4;
/// Index of `disturbance_amplitude_factor`.
pub const DISTURBANCE: usize = 5;
/// Index of `pressure_mpa`.
pub const PRESSURE: usize = 6;
/// Index of `temperature_c`.
pub const TEMPERATURE: usize = 7;

/// A named distribution, in the units of its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dist {
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound (> low).
        high: f64,
    },
    /// Normal with `mean` and standard deviation `std`.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        std: f64,
    },
    /// Log-normal: `ln X ~ N(ln mean, std)`.
    LogNormal {
        /// Median (> 0).
        mean: f64,
        /// Standard deviation of `ln X` \[1\] (≥ 0).
        std: f64,
    },
}

/// How a drawn value acts on its target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Multiplies the scenario's value.
    Factor,
    /// Replaces the scenario's value.
    Absolute,
}

/// One entry of an `[uncertainty]` table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    /// The distribution.
    pub dist: Dist,
    /// How the draw acts.
    pub mode: Mode,
}

/// A scenario's `[uncertainty]` table (one optional entry per name of [`NAMES`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Uncertainty {
    /// Entries by index of [`NAMES`].
    pub entries: [Option<Entry>; NAMES.len()],
}

/// One drawn model: the value and mode of every declared name.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Perturbation {
    /// Drawn values by index of [`NAMES`] (`None`: not declared, the scenario's value).
    pub values: [Option<(f64, Mode)>; NAMES.len()],
}

impl Perturbation {
    /// No perturbation.
    pub const NONE: Perturbation = Perturbation {
        values: [None; NAMES.len()],
    };
    /// The target `i` of [`NAMES`] given the scenario's value `nominal`.
    #[inline]
    pub fn apply(&self, i: usize, nominal: f64) -> f64 {
        match self.values[i] {
            None => nominal,
            Some((v, Mode::Factor)) => nominal * v,
            Some((v, Mode::Absolute)) => v,
        }
    }
    /// The first drawn value outside its physical range (name, value): factors must be > 0,
    /// the pressure ≥ 0 MPa, the temperature in [−2, 40] °C (sea water with liquid oil).
    pub fn out_of_range(&self) -> Option<(&'static str, f64)> {
        for (i, v) in self.values.iter().enumerate() {
            let Some((x, mode)) = *v else { continue };
            let ok = match i {
                PRESSURE if mode == Mode::Absolute => x >= 0.0,
                TEMPERATURE if mode == Mode::Absolute => (-2.0..=40.0).contains(&x),
                _ => x > 0.0,
            };
            if !(ok && x.is_finite()) {
                return Some((NAMES[i], x));
            }
        }
        None
    }
    /// True when nothing is perturbed.
    pub fn is_none(&self) -> bool {
        self.values.iter().all(Option::is_none)
    }
}

impl Uncertainty {
    /// True when the table declares nothing.
    pub fn is_empty(&self) -> bool {
        self.entries.iter().all(Option::is_none)
    }
    /// The model drawn by `seed`: each name from its own stream (seed, name index).
    pub fn draw(&self, seed: u64) -> Perturbation {
        let mut out = Perturbation::NONE;
        for (i, e) in self.entries.iter().enumerate() {
            let Some(e) = e else { continue };
            // A stream of its own per name, decorrelated from the noise stream of the same seed.
            let mut s = seed ^ 0x005e_ed0f_0de1_u64.wrapping_mul(i as u64 + 1);
            let mut rng = Xoshiro256StarStar::seed_from_u64(splitmix64(&mut s));
            let v = match e.dist {
                Dist::Uniform { low, high } => low + (high - low) * rng.next_f64(),
                Dist::Normal { mean, std } => mean + std * rng.next_normal(),
                Dist::LogNormal { mean, std } => {
                    libm::exp(libm::log(mean) + std * rng.next_normal())
                }
            };
            out.values[i] = Some((v, e.mode));
        }
        out
    }
}

/// The true leg with link masses scaled by `mass_factor` and inertia tensors by
/// `inertia_factor` \[1\].
pub fn scaled_leg(
    leg: &uwml_core::leg::LegParams,
    mass_factor: f64,
    inertia_factor: f64,
) -> uwml_core::leg::LegParams {
    let mut out = *leg;
    for link in out.links.iter_mut() {
        link.mass *= mass_factor;
        link.inertia = uwml_core::math::mat_scale(inertia_factor, &link.inertia);
    }
    out
}

/// The true underwater models with the seal, oil and drag factors of `p` applied.
pub fn perturbed_underwater(
    base: &uwml_core::underwater::UnderwaterParams,
    p: &Perturbation,
) -> uwml_core::underwater::UnderwaterParams {
    use uwml_core::underwater::{OilModel, SealModel};
    let mut uw = *base;
    for seal in uw.seal.iter_mut() {
        if let SealModel::Parametric(s) = seal {
            s.tc0 = p.apply(SEAL_FRICTION, s.tc0);
            s.kp = p.apply(SEAL_FRICTION, s.kp);
            s.bf0 = p.apply(SEAL_FRICTION, s.bf0);
        }
    }
    for oil in uw.oil.iter_mut() {
        if let OilModel::Parametric(o) = oil {
            o.mu_ref = p.apply(OIL_VISCOSITY, o.mu_ref);
        }
    }
    uw.hydro.cd = p.apply(HYDRO_DRAG, uw.hydro.cd);
    uw
}

/// The ambient conditions with the pressure and temperature of `p` applied.
pub fn perturbed_env(
    env: &uwml_core::underwater::Environment,
    p: &Perturbation,
) -> uwml_core::underwater::Environment {
    let mut e = *env;
    e.pressure_mpa = p.apply(PRESSURE, e.pressure_mpa);
    e.temperature_c = p.apply(TEMPERATURE, e.temperature_c);
    e
}

/// The disturbance schedule (38)/(39) with its amplitudes scaled.
pub fn perturbed_conditions(
    c: &crate::plant::PaperConditions,
    p: &Perturbation,
) -> crate::plant::PaperConditions {
    let mut out = *c;
    out.parametric_amplitude = p.apply(DISTURBANCE, c.parametric_amplitude);
    out.external_amplitude = p.apply(DISTURBANCE, c.external_amplitude);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_seeded_per_name_and_none_is_the_identity() {
        let mut u = Uncertainty::default();
        u.entries[LINK_MASS] = Some(Entry {
            dist: Dist::Uniform {
                low: 0.8,
                high: 1.2,
            },
            mode: Mode::Factor,
        });
        let a = u.draw(7);
        assert_eq!(a, u.draw(7));
        assert_ne!(a, u.draw(8));
        let (v, _) = a.values[LINK_MASS].unwrap();
        assert!((0.8..1.2).contains(&v));
        // Adding a name leaves the draws of the others unchanged.
        u.entries[PRESSURE] = Some(Entry {
            dist: Dist::Normal {
                mean: 10.0,
                std: 1.0,
            },
            mode: Mode::Absolute,
        });
        assert_eq!(u.draw(7).values[LINK_MASS], a.values[LINK_MASS]);
        assert_eq!(Perturbation::NONE.apply(LINK_MASS, 1.25), 1.25);
        assert_eq!(
            u.draw(7).apply(PRESSURE, 3.0),
            u.draw(7).values[PRESSURE].unwrap().0
        );
    }
}
