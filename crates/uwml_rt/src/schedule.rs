//! What the leg is asked to do at cycle k: the approach move, a short rest, the gait, then rest.
//!
//! Cycle k is SYNC k of the cyclic phase, t_k = k h. The approach is a quintic joint-space move
//! from the pose measured at boot to q_ref(0) (docs/scenarios.md: anything that moves hardware starts with
//! one; it is excluded from the tracking metrics), the gait is eq. (37) through IK, started at
//! its own t = 0 after the rest so the reference is continuous with zero velocity at the joins.

use uwml_core::control::Reference;
use uwml_core::math::Vec3;
use uwml_core::traj::{Gait, JointRef, QuinticMove};

/// The phase of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Quintic move from the measured pose to q_ref(0).
    Approach,
    /// At rest on q_ref(0), letting the observer and the adaptive gain settle.
    Settle,
    /// Following the gait; the tracking metrics cover these cycles.
    Gait,
    /// After the gait: at rest on its end pose until the stop.
    Done,
}

impl Phase {
    /// Telemetry code: 0 approach, 1 settle, 2 gait, 3 done.
    pub fn code(self) -> u8 {
        match self {
            Phase::Approach => 0,
            Phase::Settle => 1,
            Phase::Gait => 2,
            Phase::Done => 3,
        }
    }
}

/// The reference schedule of a run.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    h: f64,
    approach: QuinticMove,
    approach_cycles: u64,
    gait_start: u64,
    gait_cycles: u64,
    gait: Gait,
    end: JointRef,
}

fn to_ref(j: &JointRef) -> Reference {
    Reference {
        q: j.q,
        dq: j.dq,
        ddq: j.ddq,
    }
}

/// The schedule could not be built: which part, and the core's reason.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// The gait's start pose q_ref(0) is unreachable.
    #[error("gait start q_ref(0): {0}")]
    GaitStart(uwml_core::leg::IkError),
    /// The approach move from the measured pose is invalid.
    #[error("approach move: {0}")]
    Approach(uwml_core::traj::TrajError),
    /// The gait's end pose is unreachable.
    #[error("gait end q_ref({t_s} s): {source}")]
    GaitEnd {
        /// Time of the end pose [s].
        t_s: f64,
        /// Why.
        source: uwml_core::leg::IkError,
    },
}

impl Schedule {
    /// Approach from `q_measured` [rad] over `approach_s` [s], rest `settle_s` [s], then
    /// `gait_s` [s] of gait, at period `h` [s]. Errors if the path start is unreachable.
    pub fn new(
        gait: Gait,
        q_measured: Vec3,
        approach_s: f64,
        settle_s: f64,
        gait_s: f64,
        h: f64,
    ) -> Result<Schedule, ScheduleError> {
        let start = gait.joint_ref(0.0).map_err(ScheduleError::GaitStart)?;
        let approach =
            QuinticMove::new(q_measured, start.q, approach_s).map_err(ScheduleError::Approach)?;
        let approach_cycles = (approach_s / h).round() as u64;
        let gait_start = approach_cycles + (settle_s / h).round() as u64;
        let gait_cycles = (gait_s / h).round() as u64;
        let t_end = gait_cycles as f64 * h;
        let mut end = gait
            .joint_ref(t_end)
            .map_err(|source| ScheduleError::GaitEnd { t_s: t_end, source })?;
        // At rest after the gait: hold its last pose.
        end.dq = [0.0; 3];
        end.ddq = [0.0; 3];
        Ok(Schedule {
            h,
            approach,
            approach_cycles,
            gait_start,
            gait_cycles,
            gait,
            end,
        })
    }

    /// First gait cycle.
    pub fn gait_start(&self) -> u64 {
        self.gait_start
    }
    /// Number of gait cycles.
    pub fn gait_cycles(&self) -> u64 {
        self.gait_cycles
    }
    /// Cycle after the last gait cycle.
    pub fn gait_end(&self) -> u64 {
        self.gait_start + self.gait_cycles
    }
    /// The period h [s].
    pub fn h(&self) -> f64 {
        self.h
    }
    /// The gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// Phase and reference at cycle `k`. Never fails: the gait was checked reachable when it was
    /// built (`Gait::new`); should IK fail anyway, the last good pose at rest is returned.
    pub fn at(&self, k: u64) -> (Phase, Reference) {
        if k < self.approach_cycles {
            (
                Phase::Approach,
                to_ref(&self.approach.eval(k as f64 * self.h)),
            )
        } else if k < self.gait_start {
            (
                Phase::Settle,
                to_ref(&self.approach.eval(self.approach.duration())),
            )
        } else if k < self.gait_end() {
            let t = (k - self.gait_start) as f64 * self.h;
            match self.gait.joint_ref(t) {
                Ok(j) => (Phase::Gait, to_ref(&j)),
                Err(_) => (Phase::Gait, to_ref(&self.end)),
            }
        } else {
            (Phase::Done, to_ref(&self.end))
        }
    }

    /// Time within the gait of cycle `k` [s] (negative before the gait).
    pub fn gait_time(&self, k: u64) -> f64 {
        (k as f64 - self.gait_start as f64) * self.h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_and_continuity() {
        let gait = Gait::paper();
        let q0 = [0.294, 0.158, -0.105];
        let s = Schedule::new(gait, q0, 2.0, 0.5, 8.0, 1e-3).unwrap();
        assert_eq!(s.gait_start(), 2500);
        assert_eq!(s.gait_end(), 10_500);
        let (p, r) = s.at(0);
        assert_eq!(p, Phase::Approach);
        assert_eq!(r.q, q0);
        assert_eq!(r.dq, [0.0; 3]);
        let start = gait.joint_ref(0.0).unwrap();
        for k in [1999, 2000, 2499, 2500] {
            let (_, r) = s.at(k);
            for j in 0..3 {
                assert!((r.q[j] - start.q[j]).abs() < 1e-9, "k={k}");
            }
        }
        assert_eq!(s.at(2500).0, Phase::Gait);
        assert_eq!(s.at(10_499).0, Phase::Gait);
        let (p, r) = s.at(20_000);
        assert_eq!(p, Phase::Done);
        // After exactly one period the gait is back at its start, at rest.
        for j in 0..3 {
            assert!((r.q[j] - start.q[j]).abs() < 1e-9);
        }
        // No reference jump anywhere (max step per cycle well below 1 mrad).
        let mut prev = s.at(0).1.q;
        for k in 1..11_000 {
            let q = s.at(k).1.q;
            for j in 0..3 {
                assert!((q[j] - prev[j]).abs() < 1e-3, "jump at k={k}");
            }
            prev = q;
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(Schedule::new(Gait::paper(), [f64::NAN, 0.0, 0.0], 2.0, 0.0, 8.0, 1e-3).is_err());
    }
}
