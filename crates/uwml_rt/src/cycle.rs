//! One control cycle without I/O: measurement hook, supervisor, reference, controller, limits,
//! and the tracking metrics. The loop in [`crate::runtime`] feeds it what the bus delivered and
//! sends what it returns, so this logic is tested without a bus.

use uwml_core::control::{ControlOutput, Controller, Reference};
use uwml_core::leg::LegParams;
use uwml_core::math::Vec3;
use uwml_core::stats::AxisStats;

use crate::schedule::{Phase, Schedule};
use crate::supervisor::{Observation, SafetyAction, Supervisor};

/// Test hook of the unit-conversion path: make joint `joint` (0–2) of the measured position
/// NaN at cycle `cycle`. The bus carries integers, so a non-finite measurement can only appear
/// through a broken conversion (e.g. a zero scale); this hook is how that path is tested.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NanHook {
    /// Cycle of the injection.
    pub cycle: u64,
    /// Joint, 0–2.
    pub joint: usize,
}

/// Apply the hook to a converted measurement.
pub fn apply_nan_hook(hook: Option<NanHook>, k: u64, q: &mut Vec3) {
    if let Some(h) = hook {
        if h.cycle == k {
            q[h.joint.min(2)] = f64::NAN;
        }
    }
}

/// Per-axis error statistics over the gait (max, mean, std of |e|), accumulated without storage:
/// the core's Welford accumulator ([`uwml_core::stats::AxisStats`]), the one the simulation's
/// metrics use, so the runtime and `simulate` report the same figures for the same errors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats(AxisStats);

impl ErrorStats {
    /// Add one error vector.
    pub fn add(&mut self, e: &Vec3) {
        self.0.push(e);
    }
    /// Samples.
    pub fn count(&self) -> u64 {
        self.0.n
    }
    /// Max |e| per axis.
    pub fn max(&self) -> Vec3 {
        self.0.max
    }
    /// Mean |e| per axis (0 before the first sample).
    pub fn mean(&self) -> Vec3 {
        self.0.mean
    }
    /// Population standard deviation of |e| per axis.
    pub fn std(&self) -> Vec3 {
        self.0.std()
    }
    /// The accumulator itself.
    pub fn axis_stats(&self) -> &AxisStats {
        &self.0
    }
}

/// What one cycle decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleResult {
    /// The supervisor's command.
    pub command: SafetyAction,
    /// Torque to put into the RPDOs [N·m] (limited, finite).
    pub tau: Vec3,
    /// Phase of the schedule.
    pub phase: Phase,
    /// Reference of this cycle.
    pub reference: Reference,
    /// The controller's output, when it was stepped.
    pub output: Option<ControlOutput>,
}

/// The cycle logic: controller, supervisor and schedule, plus tracking metrics.
pub struct CycleCore {
    controller: Box<dyn Controller + Send>,
    supervisor: Supervisor,
    schedule: Schedule,
    leg: LegParams,
    tau_max: Vec3,
    last_tau: Vec3,
    joint_err: ErrorStats,
    foot_err: ErrorStats,
}

fn clamp_tau(tau: &Vec3, tau_max: &Vec3, fallback: &Vec3) -> Vec3 {
    let mut out = *tau;
    for j in 0..3 {
        out[j] = if out[j].is_finite() {
            out[j].clamp(-tau_max[j], tau_max[j])
        } else {
            fallback[j]
        };
    }
    out
}

impl CycleCore {
    /// A cycle core. `initial_tau` is the torque holding the leg at boot (e.g. gravity), used
    /// until the controller's first output.
    pub fn new(
        controller: Box<dyn Controller + Send>,
        supervisor: Supervisor,
        schedule: Schedule,
        tau_max: Vec3,
        initial_tau: Vec3,
    ) -> CycleCore {
        let z = [0.0; 3];
        CycleCore {
            controller,
            supervisor,
            schedule,
            leg: LegParams::paper(),
            tau_max,
            last_tau: clamp_tau(&initial_tau, &tau_max, &z),
            joint_err: ErrorStats::default(),
            foot_err: ErrorStats::default(),
        }
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }
    /// The schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }
    /// Joint error statistics over the gait [rad] (from the measured position).
    pub fn joint_error(&self) -> &ErrorStats {
        &self.joint_err
    }
    /// Foot error statistics over the gait [m] (FK of the measured position).
    pub fn foot_error(&self) -> &ErrorStats {
        &self.foot_err
    }
    /// The last torque sent [N·m].
    pub fn last_tau(&self) -> Vec3 {
        self.last_tau
    }

    /// Run cycle `o.cycle`: the supervisor decides; on `Control` the controller steps.
    /// Never fails and does not allocate.
    pub fn step(&mut self, o: &Observation) -> CycleResult {
        let (phase, reference) = self.schedule.at(o.cycle);
        let command = self.supervisor.step(o);
        let mut output = None;
        if command == SafetyAction::Control {
            let out = self.controller.step(&o.q, &o.dq, &reference);
            // A refused input (non-finite) gives zero torque in the controller; never send that:
            // hold the last torque (the supervisor already caught non-finite measurements).
            let tau = if out.input_fault {
                self.last_tau
            } else {
                clamp_tau(&out.tau, &self.tau_max, &self.last_tau)
            };
            self.last_tau = tau;
            output = Some(out);
            if phase == Phase::Gait {
                let e = [
                    reference.q[0] - o.q[0],
                    reference.q[1] - o.q[1],
                    reference.q[2] - o.q[2],
                ];
                self.joint_err.add(&e);
                let p = self.leg.fk(&o.q);
                let pr = self
                    .schedule
                    .gait()
                    .foot(self.schedule.gait_time(o.cycle))
                    .p;
                self.foot_err
                    .add(&[pr[0] - p[0], pr[1] - p[1], pr[2] - p[2]]);
            }
        }
        CycleResult {
            command,
            tau: self.last_tau,
            phase,
            reference,
            output,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::supervisor::{FaultKind, SupervisorParams};
    use uwml_core::control::{ParamError, RunOptions};
    use uwml_core::traj::Gait;

    /// A PD controller with gravity feed-forward, enough to exercise the cycle logic.
    struct Pd {
        steps: u64,
    }
    impl Controller for Pd {
        fn step_into(&mut self, q: &Vec3, dq: &Vec3, r: &Reference, out: &mut ControlOutput) {
            self.steps += 1;
            let g = LegParams::paper().gravity(q);
            let mut tau = [0.0; 3];
            for j in 0..3 {
                tau[j] = g[j] + 2000.0 * (r.q[j] - q[j]) + 100.0 * (r.dq[j] - dq[j]);
            }
            let bad = !(q.iter().chain(dq.iter()).all(|x| x.is_finite()));
            *out = ControlOutput {
                tau,
                tau_unlimited: tau,
                s: [0.0; 3],
                x_hat: [[f64::NAN; 3]; 3],
                l_gain: [f64::NAN; 3],
                saturated: [false; 3],
                input_fault: bad,
            };
        }
        fn reset(&mut self) {}
        fn period(&self) -> f64 {
            1e-3
        }
        fn delay_periods(&self) -> u8 {
            1
        }
        fn set_run_options(&mut self, _: &RunOptions) -> Result<(), ParamError> {
            Ok(())
        }
    }

    fn core() -> CycleCore {
        let sup = Supervisor::new(SupervisorParams {
            missed_tolerance: 3,
            q_min: [-1.5; 3],
            q_max: [1.5; 3],
            dq_max: [5.0; 3],
        });
        let q0 = [0.294, 0.158, -0.105];
        let sched = Schedule::new(Gait::paper(), q0, 1.0, 0.1, 8.0, 1e-3).unwrap();
        CycleCore::new(
            Box::new(Pd { steps: 0 }),
            sup,
            sched,
            [100.0, 400.0, 200.0],
            [0.0, 163.0, 2.5],
        )
    }

    #[test]
    fn nan_hook_hits_only_its_cycle() {
        let h = Some(NanHook { cycle: 5, joint: 1 });
        let mut q = [0.0; 3];
        apply_nan_hook(h, 4, &mut q);
        assert!(q.iter().all(|x| x.is_finite()));
        apply_nan_hook(h, 5, &mut q);
        assert!(q[1].is_nan() && q[0] == 0.0);
    }

    #[test]
    fn control_hold_and_nonfinite() {
        let mut c = core();
        let q = [0.294, 0.158, -0.105];
        let r = c.step(&Observation::nominal(0, q, [0.0; 3]));
        assert_eq!(r.command, SafetyAction::Control);
        assert!(r.output.is_some());
        assert!(r.tau[1] > 100.0 && r.tau[1] <= 400.0);
        let tau0 = r.tau;
        // A missed cycle holds the torque exactly.
        let r = c.step(&Observation {
            feedback_complete: false,
            ..Observation::nominal(1, q, [0.0; 3])
        });
        assert_eq!((r.command, r.tau), (SafetyAction::HoldLast, tau0));
        assert!(r.output.is_none());
        // NaN through the hook: quick stop in the same cycle, torque held (never zero).
        let mut qn = q;
        apply_nan_hook(Some(NanHook { cycle: 2, joint: 2 }), 2, &mut qn);
        let o = Observation {
            finite: qn.iter().all(|x| x.is_finite()),
            ..Observation::nominal(2, qn, [0.0; 3])
        };
        let r = c.step(&o);
        assert_eq!(r.command, SafetyAction::QuickStop);
        assert_eq!(r.tau, tau0);
        assert_eq!(c.supervisor().fault().unwrap().kind, FaultKind::NonFinite);
    }

    #[test]
    fn torque_is_limited() {
        let mut c = core();
        // Far from the reference: the PD wants a large torque; the limit clips it.
        let r = c.step(&Observation::nominal(0, [1.0, 1.0, 1.0], [0.0; 3]));
        assert_eq!(r.tau[0].abs(), 100.0);
        assert_eq!(r.tau[1].abs(), 400.0);
    }

    #[test]
    fn error_stats() {
        let mut s = ErrorStats::default();
        s.add(&[1.0, -2.0, 0.0]);
        s.add(&[-3.0, 2.0, 0.0]);
        assert_eq!(s.max(), [3.0, 2.0, 0.0]);
        assert_eq!(s.mean(), [2.0, 2.0, 0.0]);
        assert_eq!(s.std(), [1.0, 0.0, 0.0]);
    }
}
