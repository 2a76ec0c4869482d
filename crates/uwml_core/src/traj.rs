//! Reference trajectories (docs/scenarios.md): the cycloidal foot path of eq. (37) with the (t − Tm)
//! fix, mapped to joint space with analytic rates (`q̇ = J⁻¹ṗ`, `q̈ = J⁻¹(p̈ − J̇q̇)`), and a
//! quintic joint-space approach move.
//!
//! Parameters (`CycloidParams`, `Gait`, `QuinticMove`) are `Copy` configuration; evaluation is
//! a pure function of time, allocation-free.

use core::f64::consts::PI;
use core::fmt;

use crate::error::ParamError;
use crate::leg::{IkError, LegParams};
use crate::math::{self, Vec3};

/// The cycloidal foot path of eq. (37) [m, s]. Swing on `[0, Tm]` (x forward, z up and back
/// down), stance on `(Tm, T]` (x back at `z0`); `y` constant; periodic with `period`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycloidParams {
    /// Step length `S0` \[m\].
    pub s0: f64,
    /// Step height `H0` \[m\].
    pub h0: f64,
    /// Step period `T` \[s\].
    pub period: f64,
    /// Swing ("translational phase") duration `Tm` \[s\], `0 < Tm < T`.
    pub t_m: f64,
    /// Foot height on the ground `z0` \[m\] (base frame, z up).
    pub z0: f64,
    /// Lateral foot coordinate `y` \[m\] (the paper: `L2`).
    pub y0: f64,
}

/// Foot position, velocity and acceleration in the base frame [m, m/s, m/s²].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootState {
    /// Position `p` \[m\].
    pub p: Vec3,
    /// Velocity `ṗ` [m/s].
    pub v: Vec3,
    /// Acceleration `p̈` [m/s²].
    pub a: Vec3,
}

/// A joint-space reference sample `q_ref, q̇_ref, q̈_ref` [rad, rad/s, rad/s²].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointRef {
    /// Position \[rad\].
    pub q: Vec3,
    /// Velocity [rad/s].
    pub dq: Vec3,
    /// Acceleration [rad/s²].
    pub ddq: Vec3,
}

/// A trajectory parameter outside its range, or a path the leg cannot follow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrajError {
    /// A field outside its allowed range.
    Param {
        /// The field, e.g. `t_m`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The leg parameters are invalid.
    Leg(ParamError),
    /// The path leaves the IK branch (or meets a singularity) at time `t` \[s\].
    Unreachable {
        /// Time on the path \[s\].
        t: f64,
        /// Why.
        err: IkError,
    },
}

impl fmt::Display for TrajError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajError::Param {
                field,
                value,
                unit,
                allowed,
            } => write!(
                f,
                "trajectory parameter {field} = {value} {unit} is invalid: allowed {allowed}"
            ),
            TrajError::Leg(e) => write!(f, "{e}"),
            TrajError::Unreachable { t, err } => {
                write!(f, "the foot path is unreachable at t = {t} s: {err}")
            }
        }
    }
}

impl core::error::Error for TrajError {}

fn param(field: &'static str, value: f64, unit: &'static str, allowed: &'static str) -> TrajError {
    TrajError::Param {
        field,
        value,
        unit,
        allowed,
    }
}

impl Default for CycloidParams {
    fn default() -> Self {
        Self::paper()
    }
}

impl CycloidParams {
    /// The paper's path (Section 5.1, docs/scenarios.md): S0 = 0.4 m, H0 = 0.2 m, T = 8 s, Tm = 4 s,
    /// z0 = −0.61 m, y = L2 = 0.66 m.
    pub const fn paper() -> Self {
        CycloidParams {
            s0: 0.4,
            h0: 0.2,
            period: 8.0,
            t_m: 4.0,
            z0: -0.61,
            y0: LegParams::paper().lengths[1],
        }
    }

    /// Check every field: finite, `S0 ≥ 0`, `H0 ≥ 0`, `T > 0`, `0 < Tm < T`.
    pub fn validate(&self) -> Result<(), TrajError> {
        if !(self.s0.is_finite() && self.s0 >= 0.0) {
            return Err(param("s0", self.s0, "m", "finite, ≥ 0"));
        }
        if !(self.h0.is_finite() && self.h0 >= 0.0) {
            return Err(param("h0", self.h0, "m", "finite, ≥ 0"));
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(param("period", self.period, "s", "finite, > 0"));
        }
        if !(self.t_m.is_finite() && self.t_m > 0.0 && self.t_m < self.period) {
            return Err(param("t_m", self.t_m, "s", "finite, 0 < t_m < period"));
        }
        if !self.z0.is_finite() {
            return Err(param("z0", self.z0, "m", "finite"));
        }
        if !self.y0.is_finite() {
            return Err(param("y0", self.y0, "m", "finite"));
        }
        Ok(())
    }

    /// Foot state at time `t` \[s\], eq. (37) with the (t − Tm) fix, periodic with `period`
    /// (any finite `t`, also negative). The stance phase is normalised by its own duration
    /// `T − Tm`, which is docs/scenarios.md's `(t − Tm)/Tm` for the paper's T = 2 Tm and keeps x
    /// continuous at T otherwise. A non-finite `t` gives non-finite values.
    pub fn foot(&self, t: f64) -> FootState {
        // Euclidean remainder (core has no f64::rem_euclid): τ ∈ [0, T).
        let mut tau = libm::fmod(t, self.period);
        if tau < 0.0 {
            tau += self.period;
        }
        if tau >= self.period {
            tau = 0.0;
        }
        let (s0, h0, tm) = (self.s0, self.h0, self.t_m);
        // Cycloid in x: x = S0/(2π)(θ − sin θ) − S0/2 forward during swing, mirrored in stance.
        let (phase_x, dur_x, dir) = if tau <= tm {
            (tau, tm, 1.0)
        } else {
            (tau - tm, self.period - tm, -1.0)
        };
        let th = 2.0 * PI * phase_x / dur_x;
        let (sth, cth) = math::sin_cos(th);
        let xc = s0 / (2.0 * PI) * (th - sth); // 0 → S0
        let vx = s0 / dur_x * (1.0 - cth);
        let ax = s0 * 2.0 * PI / (dur_x * dur_x) * sth;
        let (x, vx, ax) = if dir > 0.0 {
            (xc - 0.5 * s0, vx, ax)
        } else {
            (0.5 * s0 - xc, -vx, -ax)
        };
        // Height: up to z0 + H0 at Tm/2 and back down during swing; z0 in stance.
        let (z, vz, az) = if tau <= tm {
            let ph = 4.0 * PI * tau / tm;
            let (sph, cph) = math::sin_cos(ph);
            let rise = 2.0 * h0 * (tau / tm - sph / (4.0 * PI));
            let vr = 2.0 * h0 / tm * (1.0 - cph);
            let ar = 2.0 * h0 / tm * (4.0 * PI / tm) * sph;
            if tau <= 0.5 * tm {
                (rise + self.z0, vr, ar)
            } else {
                (2.0 * h0 - rise + self.z0, -vr, -ar)
            }
        } else {
            (self.z0, 0.0, 0.0)
        };
        FootState {
            p: [x, self.y0, z],
            v: [vx, 0.0, vz],
            a: [ax, 0.0, az],
        }
    }
}

/// The reference gait: the foot path of eq. (37) followed by the leg through IK (docs/scenarios.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// The leg whose IK maps the path to joint space.
    pub leg: LegParams,
    /// The foot path.
    pub path: CycloidParams,
}

impl Default for Gait {
    fn default() -> Self {
        Self::paper()
    }
}

/// Samples per period used by [`Gait::new`] to check that the whole path is reachable.
const REACH_SAMPLES: usize = 2000;

impl Gait {
    /// The paper's leg and path.
    pub const fn paper() -> Self {
        Gait {
            leg: LegParams::paper(),
            path: CycloidParams::paper(),
        }
    }

    /// Validate the leg and the path, and check that the path stays on the IK branch away from
    /// singularities (sampled densely over one period, phase boundaries included).
    pub fn new(leg: LegParams, path: CycloidParams) -> Result<Self, TrajError> {
        leg.validate().map_err(TrajError::Leg)?;
        path.validate()?;
        let gait = Gait { leg, path };
        let special = [0.0, 0.5 * path.t_m, path.t_m, path.period];
        let sampled = (0..REACH_SAMPLES).map(|k| k as f64 * path.period / REACH_SAMPLES as f64);
        for t in special.into_iter().chain(sampled) {
            gait.joint_ref(t)
                .map_err(|err| TrajError::Unreachable { t, err })?;
        }
        Ok(gait)
    }

    /// Foot state at `t` \[s\] (eq. 37, periodic).
    pub fn foot(&self, t: f64) -> FootState {
        self.path.foot(t)
    }

    /// Joint reference at `t` \[s\]: `q_ref = IK(p)` (eq. 2), `q̇_ref = J⁻¹ ṗ`,
    /// `q̈_ref = J⁻¹(p̈ − J̇ q̇_ref)` (docs/scenarios.md). Errors where the path leaves the IK branch or
    /// the Jacobian is singular (never for the paper's gait).
    pub fn joint_ref(&self, t: f64) -> Result<JointRef, IkError> {
        let f = self.path.foot(t);
        let q = self.leg.ik(&f.p)?;
        let j = self.leg.jacobian(&q);
        let det = math::det(&j);
        if !(math::abs(det) > crate::leg::DET_MIN) {
            return Err(IkError::Singular { det });
        }
        let jinv = math::inverse(&j).ok_or(IkError::Singular { det })?;
        let dq = math::mat_vec(&jinv, &f.v);
        let jdq = self.leg.jacobian_dot_qdot(&q, &dq);
        let ddq = math::mat_vec(&jinv, &math::sub(&f.a, &jdq));
        Ok(JointRef { q, dq, ddq })
    }
}

/// A quintic joint-space move from `q0` to `q1` in `duration` seconds with zero velocity and
/// acceleration at both ends (docs/scenarios.md's approach move): `q = q0 + Δ (10s³ − 15s⁴ + 6s⁵)`,
/// `s = t / duration`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticMove {
    q0: Vec3,
    delta: Vec3,
    duration: f64,
}

impl QuinticMove {
    /// Build a move; errors for non-finite poses or a duration that is not finite and > 0 \[s\].
    pub fn new(q0: Vec3, q1: Vec3, duration: f64) -> Result<Self, TrajError> {
        const Q0: [&str; 3] = ["q0[0]", "q0[1]", "q0[2]"];
        const Q1: [&str; 3] = ["q1[0]", "q1[1]", "q1[2]"];
        for k in 0..3 {
            if !q0[k].is_finite() {
                return Err(param(Q0[k], q0[k], "rad", "finite"));
            }
            if !q1[k].is_finite() {
                return Err(param(Q1[k], q1[k], "rad", "finite"));
            }
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(param("duration", duration, "s", "finite, > 0"));
        }
        Ok(QuinticMove {
            q0,
            delta: math::sub(&q1, &q0),
            duration,
        })
    }

    /// Start pose \[rad\].
    pub fn start(&self) -> Vec3 {
        self.q0
    }

    /// End pose \[rad\].
    pub fn end(&self) -> Vec3 {
        math::add(&self.q0, &self.delta)
    }

    /// Duration \[s\].
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The reference at `t` \[s\] since the start; clamps to the end poses outside
    /// `[0, duration]` (at rest there). A NaN `t` is treated as 0 (the start, at rest).
    pub fn eval(&self, t: f64) -> JointRef {
        let d = self.duration;
        // `clamp` would pass NaN through; max/min map it to 0.
        #[allow(clippy::manual_clamp)]
        let s = (t / d).max(0.0).min(1.0);
        let s2 = s * s;
        let s3 = s2 * s;
        let pos = s3 * (10.0 - 15.0 * s + 6.0 * s2);
        let vel = s2 * (30.0 - 60.0 * s + 30.0 * s2) / d;
        let acc = s * (60.0 - 180.0 * s + 120.0 * s2) / (d * d);
        JointRef {
            q: math::axpy(&self.q0, pos, &self.delta),
            dq: math::scale(vel, &self.delta),
            ddq: math::scale(acc, &self.delta),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gait_starts_where_spec_says() {
        let g = Gait::new(LegParams::paper(), CycloidParams::paper()).unwrap();
        let r = g.joint_ref(0.0).unwrap();
        let want = [0.2942, 0.3670, -0.2803];
        for k in 0..3 {
            assert!((r.q[k] - want[k]).abs() < 1e-4, "{:?}", r.q);
            assert!(r.dq[k].abs() < 1e-12);
        }
    }

    #[test]
    fn quintic_ends() {
        let m = QuinticMove::new([0.0; 3], [1.0, -2.0, 0.5], 2.0).unwrap();
        assert_eq!(m.eval(-1.0).q, [0.0; 3]);
        let e = m.eval(5.0);
        assert_eq!(e.q, [1.0, -2.0, 0.5]);
        assert_eq!(e.dq, [0.0; 3]);
        assert!(QuinticMove::new([0.0; 3], [0.0; 3], 0.0).is_err());
    }
}
