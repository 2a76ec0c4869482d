//! The digital twin of the paper's test rig (Section 6): per joint an elastic harmonic reducer
//! (motor-side inertia, piecewise K1/K2/K3 stiffness, damping, lost motion, kinematic
//! transmission error), friction on both sides (and the seal's pressure law), a drive (current
//! lag, ripple, cogging, saturation, ‰ command), sensors where they sit (resolution, accuracy
//! harmonic, noise, velocity from motor counts) and a PLC → drive transport delay with jitter —
//! see docs/twin.md for every parameter and its source.
//!
//! # Multi-rate integration
//!
//! The slow terms — rigid-body `M(q)`, `C q̇ + G`, the hydrodynamic drag, buoyancy, added mass
//! and oil resistance — are evaluated once per control period at its start and held; the fast
//! elastic joint (spring, damping, friction, current lag) is integrated by Heun's method at
//! `fast_substeps` sub-steps per period with `M⁻¹` and the slow bias held. The reference mode
//! (`slow_every_substep`) evaluates everything at every sub-step.
//!
//! Deterministic given the seed; no allocation per step; the parameters never depend on the
//! controller (the same command sequence gives the same trajectory).

mod params;

pub use params::{FrictionParams, TwinEffects, TwinFileError, TwinParams};

use crate::metrics::ScenarioMetrics;
use crate::plant::PlantDynamics;
use crate::plant::{Interval, PaperConditions, RigidPlant};
use crate::prng::Xoshiro256StarStar;
use crate::sim::{ReferenceSource, SimError};
use crate::UnderwaterPlant;
use uwml_core::control::{AnyController, AnyParams, ControlOutput, Controller, Reference};
use uwml_core::leg::LegParams;
use uwml_core::math::{self, Mat3, Vec3};
use uwml_core::traj::Gait;
use uwml_core::underwater::{
    Environment, NominalSplit, SealParams, Terms, UnderwaterNominal, UnderwaterParams,
};

const TAU: f64 = 2.0 * core::f64::consts::PI;

/// Piecewise-linear torsional stiffness (harmonic-drive catalogue form): torque [N·m] of the
/// deflection `d` \[rad\] with segments K1 up to T1, K2 up to T2, K3 beyond.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Spring {
    k: Vec3,
    t1: f64,
    t2: f64,
    d1: f64,
    d2: f64,
}

impl Spring {
    fn new(p: &TwinParams) -> Spring {
        let k = math::scale(p.stiffness_scale, &p.k_nm_per_rad);
        let d1 = p.t_nm[0] / k[0];
        let d2 = d1 + (p.t_nm[1] - p.t_nm[0]) / k[1];
        Spring {
            k,
            t1: p.t_nm[0],
            t2: p.t_nm[1],
            d1,
            d2,
        }
    }
    #[inline]
    fn torque(&self, d: f64) -> f64 {
        let a = d.abs();
        let t = if a <= self.d1 {
            self.k[0] * a
        } else if a <= self.d2 {
            self.t1 + self.k[1] * (a - self.d1)
        } else {
            self.t2 + self.k[2] * (a - self.d2)
        };
        if d < 0.0 {
            -t
        } else {
            t
        }
    }
}

/// The fast state of the three joints: link `q`, `q̇` [rad, rad/s], motor angle and rate
/// reflected to the joint `θ = θm/N`, `ω = ωm/N` [rad, rad/s], motor torque at the joint
/// `τm = N τmotor` [N·m] (the current-loop state).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TwinState {
    /// Link positions \[rad\].
    pub q: Vec3,
    /// Link velocities [rad/s].
    pub dq: Vec3,
    /// Motor angles / N \[rad\].
    pub th: Vec3,
    /// Motor rates / N [rad/s].
    pub w: Vec3,
    /// Motor torque times N [N·m].
    pub tau_m: Vec3,
}

/// The twin's plant: the elastic joints and the rigid, underwater leg.
#[derive(Clone, Copy, Debug)]
pub struct TwinPlant {
    p: TwinParams,
    e: TwinEffects,
    slow: UnderwaterPlant<RigidPlant>,
    spring: Spring,
    out_friction: FrictionParams,
    seal: [FrictionParams; 3],
    /// The output friction and the seal share their Stribeck and smoothing velocities, so
    /// `seal` holds their sum as one law (one exp and one tanh per evaluation instead of two).
    merged: bool,
    jr: f64,
    limit: f64,
    lag: f64,
    dt: f64,
    n_sub: usize,
}

/// The seal law of the underwater model at pressure `p_mpa` as a [`FrictionParams`] (same
/// form: `(Tc + (Ts − Tc) exp(−(v/vSt)²)) tanh(v/vε) + bf v`, Tc, Ts, bf at that pressure).
fn seal_friction(s: &SealParams, p_mpa: f64) -> FrictionParams {
    let tc = s.tc0 + s.kp * p_mpa;
    FrictionParams {
        coulomb_nm: tc,
        static_ratio: s.ts_ratio,
        stribeck_rad_s: s.w_stribeck,
        viscous_nms_per_rad: s.bf0 * libm::exp(s.alpha_p * p_mpa),
        eps_rad_s: s.w_eps,
    }
}

impl TwinPlant {
    /// Build from validated parameters and the active effects.
    pub fn new(p: &TwinParams) -> Result<TwinPlant, SimError> {
        p.validate().map_err(bad)?;
        let e = p.effects;
        let leg = LegParams::paper();
        let true_leg = if e.mass_mismatch {
            crate::rig::scaled_leg(&leg, p.link_mass_factor)
        } else {
            leg
        };
        let terms = if e.hydro {
            Terms {
                seal: false,
                ..Terms::ALL
            }
        } else {
            Terms::NONE
        };
        let slow = UnderwaterPlant::new(
            RigidPlant {
                leg: true_leg,
                conditions: PaperConditions::none(),
            },
            UnderwaterParams::DEFAULT,
            terms,
            [0.0; 3],
            env(p),
        )
        .map_err(bad)?;
        let mut seal = [seal_friction(&SealParams::DEFAULT, p.pressure_mpa); 3];
        for (j, s) in seal.iter_mut().enumerate() {
            if let uwml_core::underwater::SealModel::Parametric(sp) =
                UnderwaterParams::DEFAULT.seal[j]
            {
                *s = seal_friction(&sp, p.pressure_mpa);
            }
        }
        // Same form and same velocities: (F1 + F2)(1 + w exp(−r²)) tanh(v/vε) + (b1 + b2) v with
        // w the Coulomb-weighted excess of the breakaway ratios.
        let of = p.friction_output;
        let merged = e.friction_output
            && e.seal
            && seal
                .iter()
                .all(|s| s.stribeck_rad_s == of.stribeck_rad_s && s.eps_rad_s == of.eps_rad_s);
        if merged {
            for s in seal.iter_mut() {
                let fc = s.coulomb_nm + of.coulomb_nm;
                let excess =
                    s.coulomb_nm * (s.static_ratio - 1.0) + of.coulomb_nm * (of.static_ratio - 1.0);
                *s = FrictionParams {
                    coulomb_nm: fc,
                    static_ratio: if fc > 0.0 { 1.0 + excess / fc } else { 1.0 },
                    stribeck_rad_s: of.stribeck_rad_s,
                    viscous_nms_per_rad: s.viscous_nms_per_rad + of.viscous_nms_per_rad,
                    eps_rad_s: of.eps_rad_s,
                };
            }
        }
        let n_sub = p.fast_substeps as usize;
        let dt = p.h_s / n_sub as f64;
        Ok(TwinPlant {
            p: *p,
            e,
            slow,
            spring: Spring::new(p),
            out_friction: p.friction_output,
            seal,
            merged,
            jr: p.gear_ratio * p.gear_ratio * p.motor_inertia_kgm2,
            limit: if e.saturation {
                p.joint_torque_limit()
            } else {
                f64::INFINITY
            },
            lag: if e.current_loop {
                libm::exp(-TAU * p.current_bandwidth_hz * dt)
            } else {
                0.0
            },
            dt,
            n_sub,
        })
    }

    /// A state at rest-free start on `q`, `q̇` with the reducer undeflected and no torque.
    pub fn initial_state(&self, q: &Vec3, dq: &Vec3) -> TwinState {
        TwinState {
            q: *q,
            dq: *dq,
            th: *q,
            w: *dq,
            tau_m: [0.0; 3],
        }
    }

    /// Output-side friction (reducer output + seal) at link rate `v` of joint `j` [N·m].
    #[inline]
    fn friction_out(&self, j: usize, v: f64) -> f64 {
        if self.merged {
            return self.seal[j].torque(v);
        }
        let mut f = 0.0;
        if self.e.friction_output {
            f += self.out_friction.torque(v);
        }
        if self.e.seal {
            f += self.seal[j].torque(v);
        }
        f
    }

    /// Motor-side friction reflected to the joint, at reflected rate `w` [N·m].
    #[inline]
    fn friction_motor(&self, w: f64) -> f64 {
        if self.e.friction_motor {
            let n = self.p.gear_ratio;
            n * self.p.friction_motor.torque(n * w)
        } else {
            0.0
        }
    }

    /// `(q̈, ω̇)` of the elastic joints given the held slow terms and motor torque.
    #[inline]
    fn accel(
        &self,
        x: &TwinState,
        minv: &Mat3,
        bias: &Vec3,
        tau_m: &Vec3,
        te: &Vec3,
    ) -> (Vec3, Vec3) {
        let half_lm = if self.e.lost_motion {
            0.5 * self.p.lost_motion_rad
        } else {
            0.0
        };
        let mut rhs = [0.0; 3];
        let mut dw = [0.0; 3];
        for j in 0..3 {
            let mut d = x.th[j] - x.q[j] - te[j];
            d = if d > half_lm {
                d - half_lm
            } else if d < -half_lm {
                d + half_lm
            } else {
                0.0
            };
            let tt = self.spring.torque(d) + self.p.damping_nms_per_rad * (x.w[j] - x.dq[j]);
            rhs[j] = tt - bias[j] - self.friction_out(j, x.dq[j]);
            dw[j] = (tau_m[j] - tt - self.friction_motor(x.w[j])) / self.jr;
        }
        (math::mat_vec(minv, &rhs), dw)
    }

    /// `q̈` of the rigid transmission (elastic off): the motor inertia and friction act on the
    /// link directly.
    #[inline]
    fn accel_rigid(&self, x: &TwinState, minv: &Mat3, bias: &Vec3, tau_m: &Vec3) -> Vec3 {
        let mut rhs = [0.0; 3];
        for j in 0..3 {
            rhs[j] =
                tau_m[j] - bias[j] - self.friction_out(j, x.dq[j]) - self.friction_motor(x.dq[j]);
        }
        math::mat_vec(minv, &rhs)
    }

    fn slow_terms(&self, x: &TwinState) -> Option<(Mat3, Vec3)> {
        let (mut m, b) = self.slow.mass_and_bias(0.0, &x.q, &x.dq);
        if !self.e.elastic {
            for j in 0..3 {
                m[j][j] += self.jr;
            }
        }
        Some((math::inverse(&m)?, b))
    }

    /// Integrate one control period; `target(t)` gives the drive's torque target at the joint
    /// [N·m] (after transport) at sub-step start time `t` \[s\].
    pub fn step_period<F: FnMut(f64) -> Vec3>(
        &self,
        t0: f64,
        x: &mut TwinState,
        mut target: F,
    ) -> bool {
        let p = &self.p;
        let n = p.gear_ratio;
        let mut slow = match self.slow_terms(x) {
            Some(s) => s,
            None => return false,
        };
        let dt = self.dt;
        for i in 0..self.n_sub {
            if i > 0 && p.slow_every_substep {
                slow = match self.slow_terms(x) {
                    Some(s) => s,
                    None => return false,
                };
            }
            let t = t0 + i as f64 * dt;
            let tgt = target(t);
            // Current loop: exact first-order lag over the sub-step (the target is held).
            let mut tm_eff = [0.0; 3];
            let mut te = [0.0; 3];
            for j in 0..3 {
                let g = tgt[j].clamp(-self.limit, self.limit);
                let tm0 = x.tau_m[j];
                let tm1 = g + (tm0 - g) * self.lag;
                x.tau_m[j] = tm1;
                let tm = 0.5 * (tm0 + tm1);
                let motor_angle = n * x.th[j];
                let mut eff = tm;
                if self.e.ripple {
                    eff +=
                        tm * p.ripple_fraction * libm::sin(p.ripple_cycles_per_rev * motor_angle)
                            + n * p.cogging_nm * libm::sin(p.cogging_cycles_per_rev * motor_angle);
                }
                tm_eff[j] = eff;
                if self.e.transmission_error && self.e.elastic {
                    te[j] = p.te_amplitude_rad * libm::sin(p.te_cycles_per_rev * motor_angle);
                }
            }
            let (minv, bias) = (&slow.0, &slow.1);
            if self.e.elastic {
                let (a1, b1) = self.accel(x, minv, bias, &tm_eff, &te);
                let mut xp = *x;
                for j in 0..3 {
                    xp.q[j] += dt * x.dq[j];
                    xp.dq[j] += dt * a1[j];
                    xp.th[j] += dt * x.w[j];
                    xp.w[j] += dt * b1[j];
                }
                let (a2, b2) = self.accel(&xp, minv, bias, &tm_eff, &te);
                for j in 0..3 {
                    x.q[j] += 0.5 * dt * (x.dq[j] + xp.dq[j]);
                    x.th[j] += 0.5 * dt * (x.w[j] + xp.w[j]);
                    x.dq[j] += 0.5 * dt * (a1[j] + a2[j]);
                    x.w[j] += 0.5 * dt * (b1[j] + b2[j]);
                }
            } else {
                let a1 = self.accel_rigid(x, minv, bias, &tm_eff);
                let mut xp = *x;
                for j in 0..3 {
                    xp.q[j] += dt * x.dq[j];
                    xp.dq[j] += dt * a1[j];
                }
                let a2 = self.accel_rigid(&xp, minv, bias, &tm_eff);
                for j in 0..3 {
                    x.q[j] += 0.5 * dt * (x.dq[j] + xp.dq[j]);
                    x.dq[j] += 0.5 * dt * (a1[j] + a2[j]);
                }
                x.th = x.q;
                x.w = x.dq;
            }
        }
        math::is_finite3(&x.q) && math::is_finite3(&x.dq)
    }
}

fn env(p: &TwinParams) -> Environment {
    Environment {
        pressure_mpa: p.pressure_mpa,
        temperature_c: p.temperature_c,
    }
}

fn bad(e: uwml_core::error::ParamError) -> SimError {
    SimError::Config {
        field: e.field,
        allowed: e.allowed,
        value: e.value,
    }
}

/// The sensors: the position converter where it sits, the motor resolver's counts for the
/// velocity (difference per period, first-order filter), accuracy harmonics and noise.
#[derive(Clone, Copy, Debug)]
pub struct TwinSensors {
    p: TwinParams,
    e: TwinEffects,
    motor_quantum: f64,
    prev_count: [f64; 3],
    v_filt: Vec3,
    alpha: f64,
    started: bool,
    rng: Xoshiro256StarStar,
}

impl TwinSensors {
    /// Sensors seeded by `seed`.
    pub fn new(p: &TwinParams, seed: u64) -> TwinSensors {
        TwinSensors {
            p: *p,
            e: p.effects,
            motor_quantum: TAU / p.motor_counts_per_rev,
            prev_count: [0.0; 3],
            v_filt: [0.0; 3],
            alpha: 1.0 - libm::exp(-TAU * p.velocity_filter_hz * p.h_s),
            started: false,
            rng: Xoshiro256StarStar::seed_from_u64(seed ^ 0x005E_ED0F_7E1E),
        }
    }

    /// `(q_meas, q̇_meas)` of the state at a period start.
    pub fn measure(&mut self, x: &TwinState) -> (Vec3, Vec3) {
        let p = &self.p;
        let n = p.gear_ratio;
        let mut qm = [0.0; 3];
        let mut vm = [0.0; 3];
        for j in 0..3 {
            let motor = n * x.th[j];
            let count = if self.e.position_quantisation || self.e.velocity_estimation {
                libm::round(motor / self.motor_quantum)
            } else {
                motor / self.motor_quantum
            };
            if p.position_on_output[j] == 1.0 {
                let mut y = x.q[j];
                if self.e.sensor_errors {
                    y += p.position_accuracy_rad[j]
                        * libm::sin(p.position_accuracy_cycles[j] * x.q[j])
                        + p.position_noise_rad * self.rng.next_normal();
                }
                if self.e.position_quantisation {
                    let qq = p.position_quantum_rad;
                    y = libm::round(y / qq) * qq;
                }
                qm[j] = y;
            } else {
                let mut y = if self.e.position_quantisation {
                    count * self.motor_quantum / n
                } else {
                    x.th[j]
                };
                if self.e.sensor_errors {
                    y += p.position_accuracy_rad[j]
                        * libm::sin(p.position_accuracy_cycles[j] * motor);
                }
                qm[j] = y;
            }
            if self.e.velocity_estimation {
                if !self.started {
                    self.prev_count[j] = count;
                    self.v_filt[j] = x.w[j];
                }
                let raw = (count - self.prev_count[j]) * self.motor_quantum / n / p.h_s;
                self.prev_count[j] = count;
                self.v_filt[j] += self.alpha * (raw - self.v_filt[j]);
                vm[j] = self.v_filt[j];
            } else {
                vm[j] = x.w[j];
            }
        }
        self.started = true;
        (qm, vm)
    }
}

/// Most commands in flight (delay ≤ 10 ms at h ≥ 0.1 ms would need more; the file limits the
/// delay to 10 ms and the runner checks `delay + jitter < (SLOTS − 1) h`).
const SLOTS: usize = 16;

/// The PLC → drive path: the ‰ command and its arrival time (delay, jitter).
#[derive(Clone, Copy, Debug)]
struct Transport {
    step: f64,
    delay: f64,
    jitter: f64,
    arrival: [f64; SLOTS],
    value: [Vec3; SLOTS],
    next: usize,
    rng: Xoshiro256StarStar,
}

impl Transport {
    fn new(p: &TwinParams, seed: u64) -> Transport {
        let e = p.effects;
        Transport {
            step: if e.torque_quantisation {
                p.torque_step()
            } else {
                0.0
            },
            delay: if e.delay { p.delay_s } else { 0.0 },
            jitter: if e.jitter && e.delay { p.jitter_s } else { 0.0 },
            arrival: [f64::NEG_INFINITY; SLOTS],
            value: [[0.0; 3]; SLOTS],
            next: 0,
            rng: Xoshiro256StarStar::seed_from_u64(seed ^ 0x7A25_D0E1),
        }
    }
    /// Send command `tau` [N·m] at `t` \[s\].
    fn send(&mut self, t: f64, tau: &Vec3) {
        let mut v = [0.0; 3];
        for j in 0..3 {
            let x = if tau[j].is_finite() { tau[j] } else { 0.0 };
            v[j] = if self.step > 0.0 {
                libm::round(x / self.step).clamp(-32767.0, 32767.0) * self.step
            } else {
                x
            };
        }
        let jit = if self.jitter > 0.0 {
            self.jitter * (2.0 * self.rng.next_f64() - 1.0)
        } else {
            0.0
        };
        let i = self.next % SLOTS;
        self.arrival[i] = t + (self.delay + jit).max(0.0);
        self.value[i] = v;
        self.next += 1;
    }
    /// The newest command that has arrived by `t` (zero before the first).
    fn at(&self, t: f64) -> Vec3 {
        let tol = 1e-9;
        for back in 1..=SLOTS.min(self.next) {
            let i = (self.next - back) % SLOTS;
            if self.arrival[i] <= t + tol {
                return self.value[i];
            }
        }
        [0.0; 3]
    }
}

/// Which controller a twin run uses (Table 6 gains, the twin file's ω0 and θ̂(0)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwinController {
    /// SMC (40).
    Smc,
    /// AFSMC (41)–(44).
    Afsmc,
    /// ASTSMC-ESO.
    AstSmcEso,
}

impl TwinController {
    /// By API name (`smc`, `afsmc`, `astsmc_eso`).
    pub fn from_name(s: &str) -> Option<TwinController> {
        match s {
            "smc" => Some(TwinController::Smc),
            "afsmc" => Some(TwinController::Afsmc),
            "astsmc_eso" | "astsmc-eso" => Some(TwinController::AstSmcEso),
            _ => None,
        }
    }
}

/// Result of a twin run: Table 7's metrics on the measured signal, plus the diagnostics the
/// calibration's rejection rules need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwinSummary {
    /// Metrics over the window, foot error = FK(q_ref) − FK(q_measured) (what the joint
    /// sensors report; docs/twin.md "Which signal").
    pub metrics: ScenarioMetrics,
    /// Fraction of window steps where the torque saturates: the controller clipped its command
    /// at the limit it knows, or the command reaches the drive's current limit.
    pub saturated_fraction: f64,
    /// Per joint: RMS of the measured joint error above ≈ 8 Hz over its total RMS (a sustained
    /// limit cycle puts this near 1).
    pub hf_ratio: Vec3,
    /// Per joint: RMS of the measured joint error above ≈ 8 Hz \[rad\].
    pub hf_rms: Vec3,
    /// Per joint: RMS of the torque command's change per period [N·m] (chatter).
    pub dtau_rms: Vec3,
}

/// Table 6's parameters of `which` with the twin file's period, ω0 (ASTSMC-ESO).
pub fn table6_params(p: &TwinParams, which: TwinController) -> AnyParams {
    match which {
        TwinController::Smc => {
            let mut s = uwml_core::control::SmcParams::table6();
            s.h = p.h_s;
            AnyParams::Smc(s)
        }
        TwinController::Afsmc => {
            let mut s = uwml_core::control::AfsmcParams::table6();
            s.h = p.h_s;
            AnyParams::Afsmc(s)
        }
        TwinController::AstSmcEso => {
            let mut s = uwml_core::control::AstSmcEsoParams::table6();
            s.h = p.h_s;
            s.omega0 = p.eso_omega0;
            AnyParams::AstSmcEso(s)
        }
    }
}

/// Run one closed loop on the twin with Table 6's `which` and seed `seed`, calling
/// `on_step(t, q_true, q_meas, out)` each period. Allocation-free.
pub fn run_twin<F: FnMut(f64, &Vec3, &Vec3, &ControlOutput)>(
    p: &TwinParams,
    which: TwinController,
    seed: u64,
    on_step: F,
) -> Result<TwinSummary, SimError> {
    run_twin_with(p, &table6_params(p, which), seed, on_step)
}

/// [`run_twin`] with any controller parameters (their run options are replaced by the twin's:
/// measured observer start, the file's assumed delay, the drive's torque limit).
pub fn run_twin_with<F: FnMut(f64, &Vec3, &Vec3, &ControlOutput)>(
    p: &TwinParams,
    params: &AnyParams,
    seed: u64,
    mut on_step: F,
) -> Result<TwinSummary, SimError> {
    let plant = TwinPlant::new(p)?;
    if p.delay_s + p.jitter_s >= (SLOTS as f64 - 2.0) * p.h_s {
        return Err(SimError::Config {
            field: "transport.delay_s",
            allowed: "delay_s + jitter_s < 14 h_s",
            value: p.delay_s,
        });
    }
    let e = p.effects;
    let leg = LegParams::paper();
    let uw = UnderwaterParams::DEFAULT;
    let nominal_terms = Terms {
        added_mass: false,
        seal: e.seal,
        drag: e.hydro,
        buoyancy: e.hydro,
        oil: e.hydro,
    };
    let nominal = UnderwaterNominal::new(leg, uw, NominalSplit::DEFAULT, nominal_terms, env(p))
        .map_err(bad)?;
    let opts = uwml_core::control::RunOptions {
        observer_init: uwml_core::control::ObserverInit::Measured,
        delay_periods: p.controller_delay_periods as u8,
        tau_max: Some([p.joint_torque_limit(); 3]),
    };
    let mut ctrl = params.build(nominal).map_err(SimError::Params)?;
    ctrl.set_run_options(&opts).map_err(SimError::Params)?;
    if let AnyController::Afsmc(c) = &mut ctrl {
        c.state.theta = [[p.afsmc_theta0_nm; uwml_core::control::afsmc::N_RULES]; 3];
    }
    let gait = Gait::paper();
    let (r0, _) = gait
        .sample(0.0)
        .map_err(|err| SimError::Reference { t: 0.0, err })?;
    let mut x = plant.initial_state(&r0.q, &r0.dq);
    let mut sensors = TwinSensors::new(p, seed);
    let mut transport = Transport::new(p, seed);
    let window = Interval {
        t0: p.window_t0_s,
        t1: p.window_t1_s,
    };
    let mut metrics = ScenarioMetrics::new(window, &[window]);
    let mut out = ControlOutput {
        tau: [0.0; 3],
        tau_unlimited: [0.0; 3],
        s: [0.0; 3],
        x_hat: [[0.0; 3]; 3],
        l_gain: [0.0; 3],
        saturated: [false; 3],
        input_fault: false,
    };
    let n = crate::sim::steps_for(p.duration_s, p.h_s);
    let limit = if e.saturation {
        p.joint_torque_limit()
    } else {
        f64::INFINITY
    };
    // High-pass of the joint error: e − EMA(e) with a 20 ms time constant (≈ 8 Hz).
    let a_hp = 1.0 - libm::exp(-p.h_s / 0.02);
    let mut ema = [0.0; 3];
    let (mut n_win, mut n_sat) = (0u64, 0u64);
    let mut s_e2 = [0.0; 3];
    let mut s_hp2 = [0.0; 3];
    let mut s_dt2 = [0.0; 3];
    let mut tau_prev = [0.0; 3];
    for k in 0..n {
        let t = k as f64 * p.h_s;
        let (r, foot_ref) = gait
            .sample(t)
            .map_err(|err| SimError::Reference { t, err })?;
        let (qm, dqm) = sensors.measure(&x);
        let reference = Reference {
            q: r.q,
            dq: r.dq,
            ddq: r.ddq,
        };
        ctrl.step_into(&qm, &dqm, &reference, &mut out);
        let foot_err = math::sub(&foot_ref, &leg.fk(&qm));
        let joint_err = math::sub(&r.q, &qm);
        metrics.push(t, &foot_err, &joint_err, &out.tau);
        if k == 0 {
            ema = joint_err;
        }
        let in_win = window.contains(t);
        for j in 0..3 {
            ema[j] += a_hp * (joint_err[j] - ema[j]);
            if in_win {
                let hp = joint_err[j] - ema[j];
                s_e2[j] += joint_err[j] * joint_err[j];
                s_hp2[j] += hp * hp;
                let d = out.tau[j] - tau_prev[j];
                s_dt2[j] += d * d;
            }
            tau_prev[j] = out.tau[j];
        }
        transport.send(t, &out.tau);
        if in_win {
            n_win += 1;
            // Saturated: the controller clipped at the limit it knows, or the drive's current
            // limit clips what arrives (a command at the limit counts: the torque saturates).
            let sent = transport.value[(transport.next - 1) % SLOTS];
            if out.saturated.iter().any(|&s| s) || sent.iter().any(|v| v.abs() >= limit) {
                n_sat += 1;
            }
        }
        on_step(t, &x.q, &qm, &out);
        if !plant.step_period(t, &mut x, |ts| transport.at(ts)) {
            return Err(SimError::Diverged { t });
        }
    }
    let nw = n_win.max(1) as f64;
    let mut hf_ratio = [0.0; 3];
    let mut hf_rms = [0.0; 3];
    let mut dtau_rms = [0.0; 3];
    for j in 0..3 {
        hf_rms[j] = libm::sqrt(s_hp2[j] / nw);
        hf_ratio[j] = if s_e2[j] > 0.0 {
            libm::sqrt(s_hp2[j] / s_e2[j])
        } else {
            0.0
        };
        dtau_rms[j] = libm::sqrt(s_dt2[j] / nw);
    }
    Ok(TwinSummary {
        metrics,
        saturated_fraction: n_sat as f64 / nw,
        hf_ratio,
        hf_rms,
        dtau_rms,
    })
}

#[cfg(test)]
mod tests;
