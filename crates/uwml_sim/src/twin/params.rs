//! The twin's parameters and the reader of its file (`scenarios/twin.prior.toml`,
//! `scenarios/twin.toml`): the same small TOML subset as the bench file (sections,
//! `key = number | bool | [n, n, n]`, `#` comments), parsed without allocation.
//!
//! Every key is required, unknown keys are errors, and every value is range-checked; a
//! rejected value is reported as a [`ParamError`] naming `section.key`, its unit and its allowed
//! range (the caller adds the file name, see [`TwinFileError`]).

use crate::toml_subset::{array, boolean, entries, number, FileError, TWIN};

use uwml_core::error::ParamError;
use uwml_core::math::Vec3;

/// Every switchable effect of the twin (each has parameters in its own section).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TwinEffects {
    /// Elastic transmission (off: a rigid reducer, the motor inertia added to the link's).
    pub elastic: bool,
    /// Lost motion (dead band) of the reducer.
    pub lost_motion: bool,
    /// Kinematic transmission error, periodic in the wave-generator angle.
    pub transmission_error: bool,
    /// Motor-side friction (bearings, wave generator): Coulomb, Stribeck, viscous.
    pub friction_motor: bool,
    /// Output-side friction of the reducer and its bearings.
    pub friction_output: bool,
    /// Dynamic seal resistance τf with its pressure law (the underwater model's).
    pub seal: bool,
    /// Drag, buoyancy, added mass and compensation-oil resistance (the underwater model's).
    pub hydro: bool,
    /// True link masses scaled by `mass.link_mass_factor`.
    pub mass_mismatch: bool,
    /// Current loop as a first-order lag.
    pub current_loop: bool,
    /// Torque ripple and cogging of the motor.
    pub ripple: bool,
    /// Current (torque) saturation of the drive.
    pub saturation: bool,
    /// ‰ quantisation of the torque command (CiA 402 0x6071).
    pub torque_quantisation: bool,
    /// Position converter quantisation.
    pub position_quantisation: bool,
    /// Sensor accuracy harmonics and noise.
    pub sensor_errors: bool,
    /// Velocity estimated from quantised motor counts (off: the true velocity at the sensor).
    pub velocity_estimation: bool,
    /// PLC → drive transport delay (off: the command acts at once).
    pub delay: bool,
    /// Jitter of the transport delay.
    pub jitter: bool,
}

impl TwinEffects {
    /// Every effect on.
    pub const ALL: TwinEffects = TwinEffects {
        elastic: true,
        lost_motion: true,
        transmission_error: true,
        friction_motor: true,
        friction_output: true,
        seal: true,
        hydro: true,
        mass_mismatch: true,
        current_loop: true,
        ripple: true,
        saturation: true,
        torque_quantisation: true,
        position_quantisation: true,
        sensor_errors: true,
        velocity_estimation: true,
        delay: true,
        jitter: true,
    };
    /// The names, in the file's `[effects]` section and the ablation's order.
    pub const NAMES: [&'static str; 17] = [
        "elastic",
        "lost_motion",
        "transmission_error",
        "friction_motor",
        "friction_output",
        "seal",
        "hydro",
        "mass_mismatch",
        "current_loop",
        "ripple",
        "saturation",
        "torque_quantisation",
        "position_quantisation",
        "sensor_errors",
        "velocity_estimation",
        "delay",
        "jitter",
    ];
    /// The switch named `name` (one of [`TwinEffects::NAMES`]).
    pub fn get_mut(&mut self, name: &str) -> Option<&mut bool> {
        Some(match name {
            "elastic" => &mut self.elastic,
            "lost_motion" => &mut self.lost_motion,
            "transmission_error" => &mut self.transmission_error,
            "friction_motor" => &mut self.friction_motor,
            "friction_output" => &mut self.friction_output,
            "seal" => &mut self.seal,
            "hydro" => &mut self.hydro,
            "mass_mismatch" => &mut self.mass_mismatch,
            "current_loop" => &mut self.current_loop,
            "ripple" => &mut self.ripple,
            "saturation" => &mut self.saturation,
            "torque_quantisation" => &mut self.torque_quantisation,
            "position_quantisation" => &mut self.position_quantisation,
            "sensor_errors" => &mut self.sensor_errors,
            "velocity_estimation" => &mut self.velocity_estimation,
            "delay" => &mut self.delay,
            "jitter" => &mut self.jitter,
            _ => return None,
        })
    }
}

/// Friction law of one side of a joint: `(Fc + (Fs − Fc) exp(−(v/vs)²)) tanh(v/vε) + b v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionParams {
    /// Coulomb torque Fc [N·m]. Allowed [0, 500].
    pub coulomb_nm: f64,
    /// Breakaway to Coulomb ratio Fs/Fc \[1\]. Allowed [1, 5].
    pub static_ratio: f64,
    /// Stribeck velocity vs [rad/s]. Allowed (0, 1000].
    pub stribeck_rad_s: f64,
    /// Viscous coefficient b [N·m·s/rad]. Allowed [0, 1000].
    pub viscous_nms_per_rad: f64,
    /// Smoothing velocity vε of the sign [rad/s] (numerical; continuous law). Allowed (0, 100].
    pub eps_rad_s: f64,
}

impl FrictionParams {
    /// Friction torque at velocity `v` [rad/s] [N·m] (opposes motion when subtracted).
    #[inline]
    pub fn torque(&self, v: f64) -> f64 {
        let r = v / self.stribeck_rad_s;
        let r2 = r * r;
        // Beyond r² = 40, (Fs/Fc − 1) e^{−r²} ≤ 4 × 4.3e-18 is below half an ulp of 1, so the
        // bracket is exactly 1: skipping the exp changes no bit. Likewise tanh(x) rounds to
        // exactly ±1 beyond |x| = 20.
        let stribeck = if r2 > 40.0 {
            1.0
        } else {
            1.0 + (self.static_ratio - 1.0) * libm::exp(-r2)
        };
        let x = v / self.eps_rad_s;
        let sign = if x > 20.0 {
            1.0
        } else if x < -20.0 {
            -1.0
        } else {
            libm::tanh(x)
        };
        self.coulomb_nm * stribeck * sign + self.viscous_nms_per_rad * v
    }
}

/// All parameters of the twin (one file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwinParams {
    /// Reducer ratio N \[1\]. Allowed [1, 1000].
    pub gear_ratio: f64,
    /// Catalogue torsional stiffness of the three segments K1, K2, K3 [N·m/rad]. Allowed
    /// (0, 1e7], each.
    pub k_nm_per_rad: Vec3,
    /// Segment limits T1, T2 [N·m] (T3 unused). Allowed (0, 1e4], T1 < T2.
    pub t_nm: [f64; 2],
    /// Factor on K1..K3 (a calibration candidate) \[1\]. Allowed [0.05, 20].
    pub stiffness_scale: f64,
    /// Torsional damping across the reducer [N·m·s/rad]. Allowed [0, 1e4].
    pub damping_nms_per_rad: f64,
    /// Lost motion, full width of the dead band \[rad\] at the output. Allowed [0, 0.01].
    pub lost_motion_rad: f64,
    /// Kinematic transmission error amplitude \[rad\] at the output. Allowed [0, 0.01].
    pub te_amplitude_rad: f64,
    /// Cycles of the transmission error per wave-generator revolution \[1\]. Allowed [0, 20].
    pub te_cycles_per_rev: f64,
    /// Rotor plus wave-generator inertia Jm [kg·m²] at the motor. Allowed (0, 0.1].
    pub motor_inertia_kgm2: f64,
    /// Friction at the motor shaft (values at the motor: N·m, rad/s of the motor).
    pub friction_motor: FrictionParams,
    /// Friction at the joint output (values at the output).
    pub friction_output: FrictionParams,
    /// Motor torque constant Kt [N·m/A]. Allowed (0, 10].
    pub kt_nm_per_a: f64,
    /// Rated current, the ‰ basis \[A\]. Allowed (0, 1000].
    pub rated_current_a: f64,
    /// Peak current \[A\]. Allowed [rated, 2000].
    pub peak_current_a: f64,
    /// Current-loop bandwidth \[Hz\] (first-order lag). Allowed [10, 1e5].
    pub current_bandwidth_hz: f64,
    /// Torque ripple, relative amplitude \[1\]. Allowed [0, 0.5].
    pub ripple_fraction: f64,
    /// Ripple cycles per motor revolution \[1\]. Allowed [0, 1000].
    pub ripple_cycles_per_rev: f64,
    /// Cogging torque amplitude at the motor [N·m]. Allowed [0, 10].
    pub cogging_nm: f64,
    /// Cogging cycles per motor revolution \[1\]. Allowed [0, 1000].
    pub cogging_cycles_per_rev: f64,
    /// Command resolution [‰ of rated torque]. Allowed (0, 100].
    pub resolution_per_mille: f64,
    /// Per joint: 1 = the position sensor sits on the output (link side), 0 = the position is
    /// the motor resolver's divided by N. Allowed {0, 1}.
    pub position_on_output: Vec3,
    /// Position converter quantum of an output-side sensor \[rad\]. Allowed [1e-7, 0.01].
    pub position_quantum_rad: f64,
    /// Counts per motor revolution of the motor resolver (velocity, and position where
    /// `position_on_output` = 0) \[1\]. Allowed [16, 2^31].
    pub motor_counts_per_rev: f64,
    /// Per joint: accuracy harmonic amplitude of the position sensor [rad at the joint].
    /// Allowed [0, 0.01].
    pub position_accuracy_rad: Vec3,
    /// Per joint: cycles of that error per sensor revolution \[1\]. Allowed [0, 100].
    pub position_accuracy_cycles: Vec3,
    /// Position noise, standard deviation \[rad\]. Allowed [0, 0.01].
    pub position_noise_rad: f64,
    /// Velocity filter bandwidth of the drive's count-difference estimate \[Hz\]. Allowed
    /// [1, 1e5].
    pub velocity_filter_hz: f64,
    /// PLC → drive transport delay \[s\]. Allowed [0, 0.01].
    pub delay_s: f64,
    /// Jitter of the delay, uniform ± this \[s\]. Allowed [0, 0.002].
    pub jitter_s: f64,
    /// True/nominal factor on link masses and inertias \[1\]. Allowed [0.5, 2].
    pub link_mass_factor: f64,
    /// Ambient pressure \[MPa\]. Allowed [0, 120].
    pub pressure_mpa: f64,
    /// Oil temperature [°C]. Allowed [-5, 60].
    pub temperature_c: f64,
    /// Control period h \[s\]. Allowed [1e-4, 0.01].
    pub h_s: f64,
    /// Fast (elastic) sub-steps per control period \[1\]. Allowed [1, 1000].
    pub fast_substeps: f64,
    /// Evaluate the slow (rigid-body and hydrodynamic) terms at every fast sub-step
    /// (the reference mode) instead of once per period.
    pub slow_every_substep: bool,
    /// The delay the controllers assume (their observer bookkeeping) \[periods\]. Allowed {0, 1}.
    pub controller_delay_periods: f64,
    /// ESO bandwidth ω0 of ASTSMC-ESO [rad/s] (Table 6 gives none). Allowed (0, 1e4].
    pub eso_omega0: f64,
    /// AFSMC's initial fuzzy weights θ̂(0) [N·m]. Allowed [-500, 500].
    pub afsmc_theta0_nm: f64,
    /// Run duration \[s\]. Allowed (0, 1000].
    pub duration_s: f64,
    /// Metrics window start \[s\]. Allowed [0, duration).
    pub window_t0_s: f64,
    /// Metrics window end \[s\]. Allowed (t0, duration].
    pub window_t1_s: f64,
    /// Active effects.
    pub effects: TwinEffects,
}

/// A rejected twin file (line numbers 1-based); keys are written `section.key`. The caller
/// prefixes the file name.
pub type TwinFileError<'a> = FileError<'a, TWIN>;

enum Slot<'p> {
    Num(&'p mut f64),
    Arr(&'p mut Vec3),
    Pair(&'p mut [f64; 2]),
    Flag(&'p mut bool),
}

fn friction_slot<'p>(f: &'p mut FrictionParams, key: &str) -> Option<Slot<'p>> {
    Some(Slot::Num(match key {
        "coulomb_nm" => &mut f.coulomb_nm,
        "static_ratio" => &mut f.static_ratio,
        "stribeck_rad_s" => &mut f.stribeck_rad_s,
        "viscous_nms_per_rad" => &mut f.viscous_nms_per_rad,
        "eps_rad_s" => &mut f.eps_rad_s,
        _ => return None,
    }))
}

impl TwinParams {
    fn unset() -> TwinParams {
        let nan = f64::NAN;
        let fr = FrictionParams {
            coulomb_nm: nan,
            static_ratio: nan,
            stribeck_rad_s: nan,
            viscous_nms_per_rad: nan,
            eps_rad_s: nan,
        };
        TwinParams {
            gear_ratio: nan,
            k_nm_per_rad: [nan; 3],
            t_nm: [nan; 2],
            stiffness_scale: nan,
            damping_nms_per_rad: nan,
            lost_motion_rad: nan,
            te_amplitude_rad: nan,
            te_cycles_per_rev: nan,
            motor_inertia_kgm2: nan,
            friction_motor: fr,
            friction_output: fr,
            kt_nm_per_a: nan,
            rated_current_a: nan,
            peak_current_a: nan,
            current_bandwidth_hz: nan,
            ripple_fraction: nan,
            ripple_cycles_per_rev: nan,
            cogging_nm: nan,
            cogging_cycles_per_rev: nan,
            resolution_per_mille: nan,
            position_on_output: [nan; 3],
            position_quantum_rad: nan,
            motor_counts_per_rev: nan,
            position_accuracy_rad: [nan; 3],
            position_accuracy_cycles: [nan; 3],
            position_noise_rad: nan,
            velocity_filter_hz: nan,
            delay_s: nan,
            jitter_s: nan,
            link_mass_factor: nan,
            pressure_mpa: nan,
            temperature_c: nan,
            h_s: nan,
            fast_substeps: nan,
            slow_every_substep: false,
            controller_delay_periods: nan,
            eso_omega0: nan,
            afsmc_theta0_nm: nan,
            duration_s: nan,
            window_t0_s: nan,
            window_t1_s: nan,
            effects: TwinEffects::ALL,
        }
    }

    fn slot<'p>(&'p mut self, section: &str, key: &str) -> Option<Slot<'p>> {
        Some(match (section, key) {
            ("transmission", "gear_ratio") => Slot::Num(&mut self.gear_ratio),
            ("transmission", "stiffness_nm_per_rad") => Slot::Arr(&mut self.k_nm_per_rad),
            ("transmission", "segment_limits_nm") => Slot::Pair(&mut self.t_nm),
            ("transmission", "stiffness_scale") => Slot::Num(&mut self.stiffness_scale),
            ("transmission", "damping_nms_per_rad") => Slot::Num(&mut self.damping_nms_per_rad),
            ("transmission", "lost_motion_rad") => Slot::Num(&mut self.lost_motion_rad),
            ("transmission", "te_amplitude_rad") => Slot::Num(&mut self.te_amplitude_rad),
            ("transmission", "te_cycles_per_rev") => Slot::Num(&mut self.te_cycles_per_rev),
            ("transmission", "motor_inertia_kgm2") => Slot::Num(&mut self.motor_inertia_kgm2),
            ("friction_motor", k) => return friction_slot(&mut self.friction_motor, k),
            ("friction_output", k) => return friction_slot(&mut self.friction_output, k),
            ("motor", "kt_nm_per_a") => Slot::Num(&mut self.kt_nm_per_a),
            ("motor", "rated_current_a") => Slot::Num(&mut self.rated_current_a),
            ("motor", "peak_current_a") => Slot::Num(&mut self.peak_current_a),
            ("motor", "current_bandwidth_hz") => Slot::Num(&mut self.current_bandwidth_hz),
            ("motor", "ripple_fraction") => Slot::Num(&mut self.ripple_fraction),
            ("motor", "ripple_cycles_per_rev") => Slot::Num(&mut self.ripple_cycles_per_rev),
            ("motor", "cogging_nm") => Slot::Num(&mut self.cogging_nm),
            ("motor", "cogging_cycles_per_rev") => Slot::Num(&mut self.cogging_cycles_per_rev),
            ("motor", "resolution_per_mille") => Slot::Num(&mut self.resolution_per_mille),
            ("sensor", "position_on_output") => Slot::Arr(&mut self.position_on_output),
            ("sensor", "position_quantum_rad") => Slot::Num(&mut self.position_quantum_rad),
            ("sensor", "motor_counts_per_rev") => Slot::Num(&mut self.motor_counts_per_rev),
            ("sensor", "position_accuracy_rad") => Slot::Arr(&mut self.position_accuracy_rad),
            ("sensor", "position_accuracy_cycles") => Slot::Arr(&mut self.position_accuracy_cycles),
            ("sensor", "position_noise_rad") => Slot::Num(&mut self.position_noise_rad),
            ("sensor", "velocity_filter_hz") => Slot::Num(&mut self.velocity_filter_hz),
            ("transport", "delay_s") => Slot::Num(&mut self.delay_s),
            ("transport", "jitter_s") => Slot::Num(&mut self.jitter_s),
            ("mass", "link_mass_factor") => Slot::Num(&mut self.link_mass_factor),
            ("underwater", "pressure_mpa") => Slot::Num(&mut self.pressure_mpa),
            ("underwater", "temperature_c") => Slot::Num(&mut self.temperature_c),
            ("numerics", "h_s") => Slot::Num(&mut self.h_s),
            ("numerics", "fast_substeps") => Slot::Num(&mut self.fast_substeps),
            ("numerics", "slow_every_substep") => Slot::Flag(&mut self.slow_every_substep),
            ("experiment", "controller_delay_periods") => {
                Slot::Num(&mut self.controller_delay_periods)
            }
            ("experiment", "eso_omega0_rad_s") => Slot::Num(&mut self.eso_omega0),
            ("experiment", "afsmc_theta0_nm") => Slot::Num(&mut self.afsmc_theta0_nm),
            ("experiment", "duration_s") => Slot::Num(&mut self.duration_s),
            ("experiment", "window_t0_s") => Slot::Num(&mut self.window_t0_s),
            ("experiment", "window_t1_s") => Slot::Num(&mut self.window_t1_s),
            ("effects", k) => Slot::Flag(self.effects.get_mut(k)?),
            _ => return None,
        })
    }

    /// Set one numeric value by `section.key` (e.g. a calibrated parameter); `Err` names an
    /// unknown or non-numeric key. The caller validates afterwards.
    pub fn set(&mut self, section: &str, key: &str, value: f64) -> Result<(), &'static str> {
        match self.slot(section, key) {
            Some(Slot::Num(v)) => {
                *v = value;
                Ok(())
            }
            Some(_) => Err("not a scalar numeric key"),
            None => Err("unknown key"),
        }
    }

    /// Set one effect switch by name (one of [`TwinEffects::NAMES`]).
    pub fn set_effect(&mut self, name: &str, on: bool) -> Result<(), &'static str> {
        *self.effects.get_mut(name).ok_or("unknown effect")? = on;
        Ok(())
    }

    /// Set one boolean by `section.key` (an effect or `numerics.slow_every_substep`).
    pub fn set_flag(&mut self, section: &str, key: &str, on: bool) -> Result<(), &'static str> {
        match self.slot(section, key) {
            Some(Slot::Flag(v)) => {
                *v = on;
                Ok(())
            }
            Some(_) => Err("not a boolean key"),
            None => Err("unknown key"),
        }
    }

    /// Parse a twin file. Sections `[calibration]` and `[fit]` (bounds, residuals, seeds of
    /// the calibration, read by `uwml calibrate`) are skipped here.
    pub fn from_toml_str(text: &str) -> Result<TwinParams, TwinFileError<'_>> {
        let mut p = TwinParams::unset();
        let mut seen_flags = 0usize;
        let mut seen_slow = false;
        // `[calibration]` and `[fit]` belong to `uwml calibrate`; not even their syntax is ours.
        for entry in entries(text, &["calibration", "fit"]) {
            let e = entry?;
            let value = e.value;
            let bad = |expected| e.wrong_value(expected);
            match p.slot(e.section, e.key) {
                None => return Err(e.unknown_key()),
                Some(Slot::Num(v)) => *v = number(value).ok_or(bad("a number"))?,
                Some(Slot::Flag(v)) => {
                    *v = boolean(value).ok_or(bad("true or false"))?;
                    if e.section == "effects" {
                        seen_flags += 1;
                    } else {
                        seen_slow = true;
                    }
                }
                Some(Slot::Arr(v)) => array(value, v).ok_or(bad("[a, b, c]"))?,
                Some(Slot::Pair(v)) => array(value, v).ok_or(bad("[a, b]"))?,
            }
        }
        if seen_flags < TwinEffects::NAMES.len() {
            return Err(TwinFileError::Missing {
                field: "effects.* (every effect switch)",
            });
        }
        if !seen_slow {
            return Err(TwinFileError::Missing {
                field: "numerics.slow_every_substep",
            });
        }
        p.validate().map_err(TwinFileError::from_validation)?;
        Ok(p)
    }

    /// Check every range documented on the fields (the first failure, as `section.key`).
    pub fn validate(&self) -> Result<(), ParamError> {
        fn r(
            field: &'static str,
            unit: &'static str,
            allowed: &'static str,
            v: f64,
            lo: f64,
            hi: f64,
        ) -> Result<(), ParamError> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(ParamError::new(field, unit, allowed, v))
            }
        }
        fn pos(
            field: &'static str,
            unit: &'static str,
            allowed: &'static str,
            v: f64,
            hi: f64,
        ) -> Result<(), ParamError> {
            if v.is_finite() && v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err(ParamError::new(field, unit, allowed, v))
            }
        }
        fn fr(f: &FrictionParams, which: [&'static str; 5]) -> Result<(), ParamError> {
            r(which[0], "N*m", "[0, 500]", f.coulomb_nm, 0.0, 500.0)?;
            r(which[1], "1", "[1, 5]", f.static_ratio, 1.0, 5.0)?;
            pos(which[2], "rad/s", "(0, 1000]", f.stribeck_rad_s, 1000.0)?;
            r(
                which[3],
                "N*m*s/rad",
                "[0, 1000]",
                f.viscous_nms_per_rad,
                0.0,
                1000.0,
            )?;
            pos(which[4], "rad/s", "(0, 100]", f.eps_rad_s, 100.0)
        }
        r(
            "transmission.gear_ratio",
            "1",
            "[1, 1000]",
            self.gear_ratio,
            1.0,
            1000.0,
        )?;
        for (j, &k) in self.k_nm_per_rad.iter().enumerate() {
            pos(
                "transmission.stiffness_nm_per_rad",
                "N*m/rad",
                "(0, 1e7]",
                k,
                1e7,
            )
            .map_err(|e| e.at_joint(j as u8 + 1))?;
        }
        pos(
            "transmission.segment_limits_nm",
            "N*m",
            "(0, 1e4]",
            self.t_nm[0],
            1e4,
        )?;
        r(
            "transmission.segment_limits_nm",
            "N*m",
            "(T1, 1e4] for T2",
            self.t_nm[1],
            self.t_nm[0] * (1.0 + 1e-12),
            1e4,
        )?;
        r(
            "transmission.stiffness_scale",
            "1",
            "[0.05, 20]",
            self.stiffness_scale,
            0.05,
            20.0,
        )?;
        r(
            "transmission.damping_nms_per_rad",
            "N*m*s/rad",
            "[0, 1e4]",
            self.damping_nms_per_rad,
            0.0,
            1e4,
        )?;
        r(
            "transmission.lost_motion_rad",
            "rad",
            "[0, 0.01]",
            self.lost_motion_rad,
            0.0,
            0.01,
        )?;
        r(
            "transmission.te_amplitude_rad",
            "rad",
            "[0, 0.01]",
            self.te_amplitude_rad,
            0.0,
            0.01,
        )?;
        r(
            "transmission.te_cycles_per_rev",
            "1",
            "[0, 20]",
            self.te_cycles_per_rev,
            0.0,
            20.0,
        )?;
        pos(
            "transmission.motor_inertia_kgm2",
            "kg*m^2",
            "(0, 0.1]",
            self.motor_inertia_kgm2,
            0.1,
        )?;
        fr(
            &self.friction_motor,
            [
                "friction_motor.coulomb_nm",
                "friction_motor.static_ratio",
                "friction_motor.stribeck_rad_s",
                "friction_motor.viscous_nms_per_rad",
                "friction_motor.eps_rad_s",
            ],
        )?;
        fr(
            &self.friction_output,
            [
                "friction_output.coulomb_nm",
                "friction_output.static_ratio",
                "friction_output.stribeck_rad_s",
                "friction_output.viscous_nms_per_rad",
                "friction_output.eps_rad_s",
            ],
        )?;
        pos(
            "motor.kt_nm_per_a",
            "N*m/A",
            "(0, 10]",
            self.kt_nm_per_a,
            10.0,
        )?;
        pos(
            "motor.rated_current_a",
            "A",
            "(0, 1000]",
            self.rated_current_a,
            1000.0,
        )?;
        r(
            "motor.peak_current_a",
            "A",
            "[rated_current_a, 2000]",
            self.peak_current_a,
            self.rated_current_a,
            2000.0,
        )?;
        r(
            "motor.current_bandwidth_hz",
            "Hz",
            "[10, 1e5]",
            self.current_bandwidth_hz,
            10.0,
            1e5,
        )?;
        r(
            "motor.ripple_fraction",
            "1",
            "[0, 0.5]",
            self.ripple_fraction,
            0.0,
            0.5,
        )?;
        r(
            "motor.ripple_cycles_per_rev",
            "1",
            "[0, 1000]",
            self.ripple_cycles_per_rev,
            0.0,
            1000.0,
        )?;
        r(
            "motor.cogging_nm",
            "N*m",
            "[0, 10]",
            self.cogging_nm,
            0.0,
            10.0,
        )?;
        r(
            "motor.cogging_cycles_per_rev",
            "1",
            "[0, 1000]",
            self.cogging_cycles_per_rev,
            0.0,
            1000.0,
        )?;
        pos(
            "motor.resolution_per_mille",
            "per mille",
            "(0, 100]",
            self.resolution_per_mille,
            100.0,
        )?;
        for j in 0..3 {
            let at = |e: ParamError| e.at_joint(j as u8 + 1);
            let s = self.position_on_output[j];
            if !(s == 0.0 || s == 1.0) {
                return Err(at(ParamError::new(
                    "sensor.position_on_output",
                    "1",
                    "0 (motor side) or 1 (output side)",
                    s,
                )));
            }
            r(
                "sensor.position_accuracy_rad",
                "rad",
                "[0, 0.01]",
                self.position_accuracy_rad[j],
                0.0,
                0.01,
            )
            .map_err(at)?;
            r(
                "sensor.position_accuracy_cycles",
                "1",
                "[0, 100]",
                self.position_accuracy_cycles[j],
                0.0,
                100.0,
            )
            .map_err(at)?;
        }
        r(
            "sensor.position_quantum_rad",
            "rad",
            "[1e-7, 0.01]",
            self.position_quantum_rad,
            1e-7,
            0.01,
        )?;
        r(
            "sensor.motor_counts_per_rev",
            "1",
            "[16, 2^31]",
            self.motor_counts_per_rev,
            16.0,
            2147483648.0,
        )?;
        r(
            "sensor.position_noise_rad",
            "rad",
            "[0, 0.01]",
            self.position_noise_rad,
            0.0,
            0.01,
        )?;
        r(
            "sensor.velocity_filter_hz",
            "Hz",
            "[1, 1e5]",
            self.velocity_filter_hz,
            1.0,
            1e5,
        )?;
        r(
            "transport.delay_s",
            "s",
            "[0, 0.01]",
            self.delay_s,
            0.0,
            0.01,
        )?;
        r(
            "transport.jitter_s",
            "s",
            "[0, 0.002]",
            self.jitter_s,
            0.0,
            0.002,
        )?;
        r(
            "mass.link_mass_factor",
            "1",
            "[0.5, 2]",
            self.link_mass_factor,
            0.5,
            2.0,
        )?;
        r(
            "underwater.pressure_mpa",
            "MPa",
            "[0, 120]",
            self.pressure_mpa,
            0.0,
            120.0,
        )?;
        r(
            "underwater.temperature_c",
            "degC",
            "[-5, 60]",
            self.temperature_c,
            -5.0,
            60.0,
        )?;
        r("numerics.h_s", "s", "[1e-4, 0.01]", self.h_s, 1e-4, 0.01)?;
        r(
            "numerics.fast_substeps",
            "1",
            "[1, 1000] (an integer)",
            self.fast_substeps,
            1.0,
            1000.0,
        )?;
        if libm::trunc(self.fast_substeps) != self.fast_substeps {
            return Err(ParamError::new(
                "numerics.fast_substeps",
                "1",
                "[1, 1000] (an integer)",
                self.fast_substeps,
            ));
        }
        let d = self.controller_delay_periods;
        if !(d == 0.0 || d == 1.0) {
            return Err(ParamError::new(
                "experiment.controller_delay_periods",
                "periods",
                "0 or 1",
                d,
            ));
        }
        pos(
            "experiment.eso_omega0_rad_s",
            "rad/s",
            "(0, 1e4]",
            self.eso_omega0,
            1e4,
        )?;
        r(
            "experiment.afsmc_theta0_nm",
            "N*m",
            "[-500, 500]",
            self.afsmc_theta0_nm,
            -500.0,
            500.0,
        )?;
        pos(
            "experiment.duration_s",
            "s",
            "(0, 1000]",
            self.duration_s,
            1000.0,
        )?;
        r(
            "experiment.window_t0_s",
            "s",
            "[0, duration_s)",
            self.window_t0_s,
            0.0,
            self.duration_s * (1.0 - 1e-12),
        )?;
        r(
            "experiment.window_t1_s",
            "s",
            "(window_t0_s, duration_s]",
            self.window_t1_s,
            self.window_t0_s * (1.0 + 1e-12) + 1e-12,
            self.duration_s,
        )
    }

    /// Joint torque limit of the drive [N·m]: N Kt I_peak (efficiency is in the friction).
    pub fn joint_torque_limit(&self) -> f64 {
        self.gear_ratio * self.kt_nm_per_a * self.peak_current_a
    }

    /// One ‰ command step at the joint [N·m]: N Kt I_rated / 1000 × resolution.
    pub fn torque_step(&self) -> f64 {
        self.gear_ratio * self.kt_nm_per_a * self.rated_current_a * self.resolution_per_mille
            / 1000.0
    }
}
