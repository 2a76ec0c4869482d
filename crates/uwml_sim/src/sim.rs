//! The closed-loop runner: plant, sensor, controller, actuator, stepped at a fixed period without
//! allocation (docs/discretisation.md, docs/scenarios.md).
//!
//! # One step k (t_k = k h)
//!
//! 1. the reference at `t_k` ([`ReferenceSource`]);
//! 2. the [`Sensor`] turns the true `q(k), q̇(k)` into the measurement;
//! 3. the [`Controller`] computes the torque command from the measurement and the reference
//!    (`Controller::step_into`, straight into the step's record);
//! 4. the [`Actuator`] turns the command into the torque the plant sees over `[t_k, t_k+1]`;
//! 5. the caller's callback receives a [`StepRecord`] (true state, reference, foot positions,
//!    controller output, applied torque) — the runner stores nothing itself;
//! 6. the plant is integrated over the period with the applied torque held ([`integrate`]).
//!
//! # Extension points (for the underwater and bench scenarios)
//!
//! - **Plant**: any [`PlantDynamics`] (e.g. an underwater plant with added mass and the true
//!   τf, τs, τw) is integrated by the same RK4 ([`crate::plant::integrate`]).
//! - **Nominal model of the controller**: controllers are generic over
//!   [`NominalDynamics`](uwml_core::dynamics::NominalDynamics); build the controller from
//!   [`AnyParams::build`] with the scenario's nominal model.
//! - **Sensor**: implement [`Sensor::measure`] (quantisation, noise from a seeded PRNG, …);
//!   [`IdealSensor`] passes the truth through.
//! - **Actuator**: implement [`Actuator::apply`] (torque limits and resolution of the drives,
//!   one period of bus delay, …); [`IdealActuator`] applies the command, optionally one period
//!   late (`delay_periods = 1`, matching the controller's observer bookkeeping of docs/discretisation.md).
//! - **Scenario**: add a [`Scenario`] constant in [`crate::scenario`] with new
//!   `PlantModel` / `BenchModel` variants and an arm in [`run_scenario`] that builds the plant,
//!   the nominal model and the stages and calls [`run_closed_loop`]. The `seed` argument of
//!   [`run_scenario`] is for those stages' PRNGs.

use crate::metrics::ScenarioMetrics;
use crate::plant::PlantDynamics;
use crate::plant::{integrate, Interval, PlantState, RigidPlant};
use crate::scenario::{BenchModel, InitialState, PlantModel, Scenario};
use crate::uncertainty::{
    perturbed_conditions, scaled_leg, Perturbation, HYDRO_DRAG, LINK_INERTIA, LINK_MASS,
    OIL_VISCOSITY, PRESSURE, SEAL_FRICTION, TEMPERATURE,
};
use core::fmt;
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use uwml_core::control::{AnyParams, ControlOutput, Controller, ParamError, Reference};
use uwml_core::leg::{IkError, LegParams, RigidLeg};
use uwml_core::math::{is_finite3, sub, Vec3};
use uwml_core::traj::Gait;

/// Turns the true joint state into what the controller measures.
pub trait Sensor {
    /// Measurement at step `k`, time `t` \[s\], from the true `q` \[rad\], `q̇` [rad/s].
    fn measure(&mut self, k: u64, t: f64, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3);
}

/// Turns the controller's command into the torque applied to the plant over the next period.
pub trait Actuator {
    /// Torque [N·m] held over `[t_k, t_k+1]` given the command `tau_cmd` [N·m] of step `k`.
    fn apply(&mut self, k: u64, tau_cmd: &Vec3) -> Vec3;
}

/// Exact measurement.
#[derive(Clone, Copy, Debug, Default)]
pub struct IdealSensor;

impl Sensor for IdealSensor {
    #[inline]
    fn measure(&mut self, _k: u64, _t: f64, q: &Vec3, dq: &Vec3) -> (Vec3, Vec3) {
        (*q, *dq)
    }
}

/// The command applied exactly, now (`delay_periods = 0`) or one period late (`1`; the first
/// period then applies zero torque).
#[derive(Clone, Copy, Debug, Default)]
pub struct IdealActuator {
    /// 0 or 1.
    pub delay_periods: u8,
    held: Vec3,
}

impl IdealActuator {
    /// An actuator with the given delay (0 or 1 periods; larger values act as 1).
    pub fn new(delay_periods: u8) -> Self {
        IdealActuator {
            delay_periods,
            held: [0.0; 3],
        }
    }
}

impl Actuator for IdealActuator {
    #[inline]
    fn apply(&mut self, _k: u64, tau_cmd: &Vec3) -> Vec3 {
        if self.delay_periods == 0 {
            *tau_cmd
        } else {
            let out = self.held;
            self.held = *tau_cmd;
            out
        }
    }
}

/// The reference the loop tracks.
pub trait ReferenceSource {
    /// Joint reference and foot reference position \[m\] at `t` \[s\].
    fn sample(&self, t: f64) -> Result<(Reference, Vec3), IkError>;
}

impl ReferenceSource for Gait {
    fn sample(&self, t: f64) -> Result<(Reference, Vec3), IkError> {
        let j = self.joint_ref(t)?;
        Ok((
            Reference {
                q: j.q,
                dq: j.dq,
                ddq: j.ddq,
            },
            self.foot(t).p,
        ))
    }
}

/// Foot position of the true plant, for the Cartesian metrics.
pub trait FootKinematics {
    /// Foot position \[m\] at joint positions `q` \[rad\].
    fn foot(&self, q: &Vec3) -> Vec3;
}

impl FootKinematics for LegParams {
    #[inline]
    fn foot(&self, q: &Vec3) -> Vec3 {
        self.fk(q)
    }
}

/// Everything about one step, handed to the caller's callback.
#[derive(Clone, Copy, Debug)]
pub struct StepRecord {
    /// Step index.
    pub k: u64,
    /// `t_k = k h` \[s\].
    pub t: f64,
    /// True joint positions at `t_k` \[rad\].
    pub q: Vec3,
    /// True joint velocities at `t_k` [rad/s].
    pub dq: Vec3,
    /// Reference at `t_k`.
    pub reference: Reference,
    /// True foot position at `t_k` \[m\].
    pub foot: Vec3,
    /// Reference foot position at `t_k` \[m\].
    pub foot_ref: Vec3,
    /// The controller's output (command and diagnostics).
    pub out: ControlOutput,
    /// Torque applied to the plant over `[t_k, t_k+1]` [N·m].
    pub tau_applied: Vec3,
}

/// Why a run stopped early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimError {
    /// The reference left the inverse kinematics' branch at `t` \[s\].
    Reference {
        /// Time \[s\].
        t: f64,
        /// The IK failure.
        err: IkError,
    },
    /// The plant state became non-finite at `t` \[s\] (the closed loop diverged).
    Diverged {
        /// Time \[s\].
        t: f64,
    },
    /// The controller's parameters (after the scenario's run options) are invalid.
    Params(ParamError),
    /// The run would take more than [`MAX_STEPS`] steps (checked before the first step).
    TooManySteps {
        /// Duration asked for \[s\].
        duration: f64,
        /// Control period \[s\].
        h: f64,
        /// `duration / h`.
        steps: f64,
    },
    /// A stop was requested (the [`CancelScope`]'s flag was set, e.g. on Ctrl-C) at `t` \[s\].
    Interrupted {
        /// Time \[s\] of the last step run.
        t: f64,
    },
    /// The metrics window has no sample in the simulated time (e.g. a run shorter than the
    /// window's start).
    EmptyWindow {
        /// The metrics window \[s\].
        window: Interval,
        /// Time of the last step \[s\].
        last_t: f64,
    },
    /// A run setting is out of range.
    Config {
        /// Field name.
        field: &'static str,
        /// Allowed range.
        allowed: &'static str,
        /// The value.
        value: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Reference { t, err } => write!(f, "reference at t = {t} s: {err}"),
            SimError::Diverged { t } => write!(
                f,
                "the closed loop diverged at t = {t} s (plant state not finite)"
            ),
            SimError::Params(e) => write!(f, "controller parameters: {e}"),
            SimError::TooManySteps { duration, h, steps } => write!(
                f,
                "duration = {} s at h = {} s is {} steps: more than the {MAX_STEPS} steps one run \
                 may take ({} s at h = 1 ms); run it in chunks, or with a longer h",
                Short(*duration),
                Short(*h),
                Short(*steps),
                MAX_STEPS / 1000
            ),
            SimError::Interrupted { t } => write!(
                f,
                "interrupted at t = {} s (a stop was requested, e.g. Ctrl-C)",
                Short(*t)
            ),
            SimError::EmptyWindow { window, last_t } => write!(
                f,
                "the metrics window [{}, {}] s has no sample: the run ends at t = {} s; give a \
                 longer duration or a window within the run",
                Short(window.t0),
                Short(window.t1),
                Short(*last_t)
            ),
            // No "= NaN" for settings that have no number (a scenario, a file).
            SimError::Config {
                field,
                allowed,
                value,
            } if value.is_nan() => write!(f, "{field}: must be {allowed}"),
            SimError::Config {
                field,
                allowed,
                value,
            } => write!(f, "{field} = {}: must be {allowed}", Short(*value)),
        }
    }
}

impl core::error::Error for SimError {}

/// Most control steps one run may take (10⁸: a day of simulated time at 1 ms would be 8.6·10⁷;
/// about a minute of CPU at ~0.5 µs/step). Checked before the first step.
pub const MAX_STEPS: u64 = 100_000_000;

/// A float in at most 6 significant digits, for messages (no 300-digit decimals).
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
            // 1.50000e-9 -> 1.5e-9
            let mut buf = [0u8; 32];
            let s = fmt_into(&mut buf, format_args!("{x:.5e}"));
            let (m, e) = s.split_once('e').unwrap_or((s, "0"));
            let m = m.trim_end_matches('0').trim_end_matches('.');
            write!(f, "{m}e{e}")
        } else {
            let mut buf = [0u8; 48];
            let s = fmt_into(&mut buf, format_args!("{x:.6}"));
            let s = if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.')
            } else {
                s
            };
            f.write_str(s)
        }
    }
}

/// Format into a stack buffer (the crate stays allocation-free).
fn fmt_into<'a>(buf: &'a mut [u8], args: fmt::Arguments<'_>) -> &'a str {
    struct W<'b> {
        buf: &'b mut [u8],
        n: usize,
    }
    impl fmt::Write for W<'_> {
        fn write_str(&mut self, s: &str) -> fmt::Result {
            let b = s.as_bytes();
            let end = (self.n + b.len()).min(self.buf.len());
            let k = end - self.n;
            self.buf[self.n..end].copy_from_slice(&b[..k]);
            self.n = end;
            Ok(())
        }
    }
    let mut w = W { buf, n: 0 };
    let _ = fmt::write(&mut w, args);
    let n = w.n;
    core::str::from_utf8(&buf[..n]).unwrap_or("?")
}

/// What a run of a scenario will do, known before its first step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunPlan {
    /// Duration \[s\] (the caller's or the scenario's).
    pub duration: f64,
    /// Control period \[s\] (the controller's).
    pub h: f64,
    /// Steps the run takes.
    pub n_steps: u64,
    /// The metrics window ends after the last step: the metrics cover `[t0, last step]`.
    pub metrics_truncated: bool,
    /// The metrics window \[s\].
    pub window: Interval,
    /// Time of the last step \[s\].
    pub last_t: f64,
    /// No step falls in the metrics window (its figures would be those of no sample).
    pub metrics_empty: bool,
}

impl RunPlan {
    /// [`SimError::EmptyWindow`] when no step falls in the metrics window: callers that report
    /// metrics (the Python API, `uwml reproduce`) refuse such a run rather than print 0.0 mm.
    pub fn require_metrics(&self) -> Result<(), SimError> {
        if self.metrics_empty {
            Err(SimError::EmptyWindow {
                window: self.window,
                last_t: self.last_t,
            })
        } else {
            Ok(())
        }
    }
}

/// Check a run before its first step: the duration is in range, the parameters are valid with
/// the scenario's run options and the run takes at most [`MAX_STEPS`] steps; the plan also says
/// whether the metrics window holds a step ([`RunPlan::require_metrics`]).
pub fn plan_run(
    scenario: &Scenario,
    params: &AnyParams,
    duration: Option<f64>,
) -> Result<RunPlan, SimError> {
    let duration = duration.unwrap_or(scenario.duration);
    if !(duration.is_finite() && duration > 0.0 && duration <= 1e6) {
        return Err(SimError::Config {
            field: "duration",
            allowed: "finite, > 0 and <= 1e6 s",
            value: duration,
        });
    }
    let resolved = crate::rig::resolve_scenario(scenario)?;
    let p = with_run_options(params, &resolved)?;
    let h = p.h();
    let steps = duration / h;
    if !(steps <= MAX_STEPS as f64) {
        return Err(SimError::TooManySteps { duration, h, steps });
    }
    let n_steps = steps_for(duration, h);
    let last_t = n_steps.saturating_sub(1) as f64 * h;
    let w = resolved.metrics_window;
    // The first step in the window is about k0 = ceil(t0 / h); its neighbours absorb the
    // rounding of t0 / h. The metrics sample t = k h exactly as here.
    let k0 = libm::ceil(w.t0.max(0.0) / h).min(n_steps as f64) as u64;
    let has_sample =
        (k0.saturating_sub(1)..(k0 + 2).min(n_steps)).any(|k| w.contains(k as f64 * h));
    Ok(RunPlan {
        duration,
        h,
        n_steps,
        window: w,
        last_t,
        metrics_empty: !has_sample,
        // The run covers [0, n h]; its last sample is at (n − 1) h.
        metrics_truncated: w.t1 > n_steps as f64 * h * (1.0 + 1e-12),
    })
}

/// Settings of one closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopConfig {
    /// Initial plant state.
    pub x0: PlantState,
    /// Number of control steps (records k = 0 … n−1).
    pub n_steps: u64,
    /// Control period `h` \[s\] (the controller's).
    pub h: f64,
    /// RK4 sub-steps per period.
    pub substeps: usize,
}

thread_local! {
    /// The flag of the innermost [`CancelScope`] on this thread, if any.
    static CANCEL: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Steps between two looks at the cancellation flag: at 10^5 steps/s a stop request is seen
/// within about 10 ms, and one relaxed load per 1024 steps costs nothing.
pub const CANCEL_EVERY: u64 = 1024;

/// A stop request for the runs on this thread: while the guard lives, [`run_closed_loop`] (and
/// so every scenario run) on this thread ends with [`SimError::Interrupted`] within
/// [`CANCEL_EVERY`] steps of `flag` being set. A thread-local scope rather than an argument, so
/// the runners' signatures stay as they are; scopes nest (dropping one restores the outer).
/// Setting the flag is the caller's business (e.g. the Python bindings on Ctrl-C).
#[must_use = "the scope ends when the guard is dropped"]
pub struct CancelScope {
    outer: Option<Arc<AtomicBool>>,
}

impl CancelScope {
    /// Enter a scope whose runs stop once `flag` is set.
    pub fn enter(flag: Arc<AtomicBool>) -> CancelScope {
        let outer = CANCEL.with(|c| c.replace(Some(flag)));
        CancelScope { outer }
    }
}

impl Drop for CancelScope {
    fn drop(&mut self) {
        let outer = self.outer.take();
        CANCEL.with(|c| *c.borrow_mut() = outer);
    }
}

/// Whether the innermost [`CancelScope`] of this thread asks to stop.
fn cancel_requested() -> bool {
    CANCEL.with(|c| {
        c.borrow()
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    })
}

/// Run the loop of the module doc for `cfg.n_steps` steps, calling `on_step` once per step.
/// Allocation-free; stops with an error if the reference fails or the plant diverges, or with
/// [`SimError::Interrupted`] when the thread's [`CancelScope`] asks to stop.
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop<C, P, S, A, R, K, F>(
    ctrl: &mut C,
    plant: &P,
    sensor: &mut S,
    actuator: &mut A,
    reference: &R,
    kinematics: &K,
    cfg: &LoopConfig,
    mut on_step: F,
) -> Result<PlantState, SimError>
where
    C: Controller,
    P: PlantDynamics,
    S: Sensor,
    A: Actuator,
    R: ReferenceSource,
    K: FootKinematics,
    F: FnMut(&StepRecord),
{
    let mut x = cfg.x0;
    // One record, filled in place each step: the controller writes its output straight into
    // it (`Controller::step_into`), so the 27 floats of `ControlOutput` are not copied.
    let mut rec = StepRecord {
        k: 0,
        t: 0.0,
        q: x.q,
        dq: x.dq,
        reference: Reference::default(),
        foot: [0.0; 3],
        foot_ref: [0.0; 3],
        out: ControlOutput::fault(),
        tau_applied: [0.0; 3],
    };
    for k in 0..cfg.n_steps {
        let t = k as f64 * cfg.h;
        if !(is_finite3(&x.q) && is_finite3(&x.dq)) {
            return Err(SimError::Diverged { t });
        }
        if k % CANCEL_EVERY == 0 && k > 0 && cancel_requested() {
            return Err(SimError::Interrupted { t: t - cfg.h });
        }
        let (r, foot_ref) = reference
            .sample(t)
            .map_err(|err| SimError::Reference { t, err })?;
        let (qm, dqm) = sensor.measure(k, t, &x.q, &x.dq);
        ctrl.step_into(&qm, &dqm, &r, &mut rec.out);
        rec.tau_applied = actuator.apply(k, &rec.out.tau);
        rec.k = k;
        rec.t = t;
        rec.q = x.q;
        rec.dq = x.dq;
        rec.reference = r;
        rec.foot = kinematics.foot(&x.q);
        rec.foot_ref = foot_ref;
        on_step(&rec);
        x = integrate(plant, t, &x, &rec.tau_applied, cfg.h, cfg.substeps);
    }
    Ok(x)
}

/// The result of [`run_scenario`] besides what the callback saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioSummary {
    /// Steps run.
    pub n_steps: u64,
    /// Control period \[s\].
    pub h: f64,
    /// Metrics over the scenario's window and its report windows.
    pub metrics: ScenarioMetrics,
    /// The run options the scenario imposed.
    pub params: AnyParams,
    /// The metrics window ends after the last step: the metrics cover `[t0, last step]`.
    pub metrics_truncated: bool,
}

/// Run `scenario` with a copy of `params` whose run options the scenario replaces (docs/api.md);
/// `duration` \[s\] overrides the scenario's; `seed` feeds the scenario's random stages (the
/// ideal stages of `paper-sim` have none). Calls `on_step` for every step; allocation-free.
pub fn run_scenario<F: FnMut(&StepRecord)>(
    scenario: &Scenario,
    params: &AnyParams,
    duration: Option<f64>,
    seed: u64,
    on_step: F,
) -> Result<ScenarioSummary, SimError> {
    run_scenario_perturbed(
        scenario,
        params,
        duration,
        seed,
        &Perturbation::NONE,
        on_step,
    )
}

/// [`run_scenario`] on a true plant perturbed by `perturbation` (a model drawn from the
/// scenario's `[uncertainty]` table, [`crate::uncertainty`]); the controller's nominal model
/// stays the scenario's. `Perturbation::NONE` is exactly [`run_scenario`].
pub fn run_scenario_perturbed<F: FnMut(&StepRecord)>(
    scenario: &Scenario,
    params: &AnyParams,
    duration: Option<f64>,
    seed: u64,
    perturbation: &Perturbation,
    mut on_step: F,
) -> Result<ScenarioSummary, SimError> {
    let pert = perturbation;
    let plan = plan_run(scenario, params, duration)?;
    // Benches impose their run options and carry their parsed parameters.
    let resolved = crate::rig::resolve_scenario(scenario)?;
    let scenario = &resolved;
    let p = with_run_options(params, scenario)?;
    let h = p.h();
    let n_steps = plan.n_steps;
    let gait = Gait::paper();
    let x0 = match scenario.initial {
        InitialState::At(q) => PlantState { q, dq: [0.0; 3] },
        InitialState::OnPath => {
            let (r, _) = gait
                .sample(0.0)
                .map_err(|err| SimError::Reference { t: 0.0, err })?;
            PlantState { q: r.q, dq: r.dq }
        }
    };
    let cfg = LoopConfig {
        x0,
        n_steps,
        h,
        substeps: scenario.substeps,
    };
    let mut metrics = ScenarioMetrics::new(scenario.metrics_window, scenario.report_windows);
    let mut record = |rec: &StepRecord| {
        let foot_err = sub(&rec.foot_ref, &rec.foot);
        let joint_err = sub(&rec.reference.q, &rec.q);
        metrics.push(rec.t, &foot_err, &joint_err, &rec.out.tau);
        on_step(rec);
    };
    match (scenario.plant, scenario.bench) {
        (PlantModel::Rigid(conditions), BenchModel::Ideal) => {
            let leg = LegParams::paper();
            for i in [
                SEAL_FRICTION,
                OIL_VISCOSITY,
                HYDRO_DRAG,
                PRESSURE,
                TEMPERATURE,
            ] {
                if pert.values[i].is_some() {
                    return Err(SimError::Config {
                        field: crate::uncertainty::NAMES[i],
                        allowed: "declared for underwater or bench scenarios only (the rigid \
                                  plant has no seals, oil, drag, pressure or temperature)",
                        value: f64::NAN,
                    });
                }
            }
            let (true_leg, conditions) = if pert.is_none() {
                (leg, conditions)
            } else {
                (
                    scaled_leg(
                        &leg,
                        pert.apply(LINK_MASS, 1.0),
                        pert.apply(LINK_INERTIA, 1.0),
                    ),
                    perturbed_conditions(&conditions, pert),
                )
            };
            // Prepared once: the leg's parameter-only products are not re-formed at each of the
            // 4 × sub-steps plant evaluations and the controller's step (bit-identical).
            let plant = RigidPlant {
                leg: true_leg,
                conditions,
            }
            .prepared();
            let mut ctrl = p.build(RigidLeg::new(leg)).map_err(SimError::Params)?;
            let mut actuator = IdealActuator::new(scenario.run_options.delay_periods);
            run_closed_loop(
                &mut ctrl,
                &plant,
                &mut IdealSensor,
                &mut actuator,
                &gait,
                &leg,
                &cfg,
                &mut record,
            )?;
        }
        // paper-sim-uw and the benches (crate::rig).
        (PlantModel::Underwater(conditions), BenchModel::Ideal) => {
            crate::rig::run_underwater(
                conditions,
                &p,
                &cfg,
                scenario.run_options.delay_periods,
                pert,
                &mut record,
            )?;
        }
        (PlantModel::Bench, BenchModel::Bench(setup)) => {
            crate::rig::run_bench(&setup, &p, &cfg, seed, pert, &mut record)?;
        }
        _ => {
            return Err(SimError::Config {
                field: "scenario",
                allowed: "a plant/bench pair that run_scenario knows",
                value: f64::NAN,
            })
        }
    }
    Ok(ScenarioSummary {
        n_steps,
        h,
        metrics,
        params: p,
        metrics_truncated: plan.metrics_truncated,
    })
}

/// Number of control steps in `duration` \[s\] at period `h` \[s\] (rounded, so 100 s at 1 ms is
/// exactly 100 000 steps despite binary rounding of h).
pub fn steps_for(duration: f64, h: f64) -> u64 {
    let n = duration / h;
    let r = libm::round(n);
    if (n - r).abs() < 1e-6 {
        r as u64
    } else {
        libm::ceil(n) as u64
    }
}

/// `params` with the scenario's run options (validated).
///
/// A bench scenario also imposes its control period (`[timing] h_s` of the bench file): the
/// drives and the bus run at that period, whatever `params.h` says.
pub fn with_run_options(params: &AnyParams, scenario: &Scenario) -> Result<AnyParams, SimError> {
    let o = scenario.run_options;
    let mut params = *params;
    if let BenchModel::Bench(b) = scenario.bench {
        let h = b.params.h_s;
        match &mut params {
            AnyParams::AstSmcEso(p) => p.h = h,
            AnyParams::SmcEso(p) => p.h = h,
            AnyParams::Smc(p) => p.h = h,
            AnyParams::Afsmc(p) => p.h = h,
        }
    }
    let p = match params {
        AnyParams::AstSmcEso(mut p) => {
            p.observer_init = o.observer_init;
            p.delay_periods = o.delay_periods;
            p.tau_max = o.tau_max;
            p.validate().map_err(SimError::Params)?;
            AnyParams::AstSmcEso(p)
        }
        AnyParams::SmcEso(mut p) => {
            p.observer_init = o.observer_init;
            p.delay_periods = o.delay_periods;
            p.tau_max = o.tau_max;
            p.validate().map_err(SimError::Params)?;
            AnyParams::SmcEso(p)
        }
        AnyParams::Smc(mut p) => {
            p.delay_periods = o.delay_periods;
            p.tau_max = o.tau_max;
            p.validate().map_err(SimError::Params)?;
            AnyParams::Smc(p)
        }
        AnyParams::Afsmc(mut p) => {
            p.delay_periods = o.delay_periods;
            p.tau_max = o.tau_max;
            p.validate().map_err(SimError::Params)?;
            AnyParams::Afsmc(p)
        }
    };
    Ok(p)
}
