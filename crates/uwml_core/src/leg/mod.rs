//! The rigid-body model of the 3-joint leg: kinematics (eqs. 1, 2), the foot Jacobian and the
//! joint-space dynamics `M(q) q̈ + C(q, q̇) q̇ + G(q)` of eq. (3) with the links of Table 2.
//!
//! Conventions (docs/conventions.md): standard (distal) Denavit–Hartenberg with offsets,
//! θ1 = q1 + π/2, θ2 = q2, θ3 = q3 − π/2, a = (L1, L2, L3), α = (π/2, 0, 0), d = 0; frame {i}
//! sits at the distal end of link i; base z0 points up and gravity acts along −z0.
//!
//! The dynamics are written in closed form for this leg. Joint 1 is vertical and joints 2–3 are
//! parallel and horizontal, so `M` depends on (q2, q3) only, `G1 ≡ 0`, and everything needs just
//! two `sincos` calls. A straightforward generic implementation (COM Jacobians from
//! [`LegParams::point_jacobian`], Christoffel symbols from forward-mode derivatives of `M`) lives
//! in the tests and cross-checks this one; Pinocchio cross-checks both (tests/test_pinocchio.py).
//!
//! `LegParams` is constant configuration (`Copy`); no method allocates or keeps state.
//!
//! Modules by concern: [`kinematics`] (eqs. 1, 2, the Jacobians) and [`rigid`] (the dynamics
//! of eq. 3: [`RigidLeg`], built once from validated [`LegParams`]).

use core::fmt;

use crate::math::{self, Mat3, Vec3};

pub mod kinematics;
pub mod rigid;

pub(crate) use kinematics::DET_MIN;
pub use rigid::{LegConsts, RigidBodyTerms, RigidLeg};

/// Mass properties of one link (Table 2), expressed in the link's D-H frame {i}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkParams {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass \[m\], in frame {i}.
    pub com: Vec3,
    /// Inertia tensor about the centre of mass [kg·m²], in frame {i} axes (symmetric).
    pub inertia: Mat3,
}

/// Geometry and mass properties of the leg (Tables 1–2, docs/conventions.md). Constant configuration:
/// build it, [`validate`](LegParams::validate) it once, then call the model functions freely.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegParams {
    /// D-H link lengths `a = (L1, L2, L3)` \[m\].
    pub lengths: Vec3,
    /// Links 1–3 (index 0 is link 1).
    pub links: [LinkParams; 3],
    /// Gravitational acceleration `g` [m/s²], acting along −z0.
    pub gravity: f64,
}

/// The leg's parameter error is the core's [`ParamError`].
#[deprecated(note = "use uwml_core::error::ParamError")]
pub type LegParamsError = ParamError;
pub use crate::error::ParamError;

/// Why a foot target has no joint solution on the valid branch of eq. (2) (docs/conventions.md:
/// r > 0, |q3| ≤ π/2, 0 ≤ q2 + φ ≤ π), or why joint rates are undefined there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkError {
    /// A coordinate of the target is NaN or infinite.
    NonFinite {
        /// Coordinate index: 0 = x, 1 = y, 2 = z.
        coord: usize,
        /// The value given \[m\].
        value: f64,
    },
    /// The target lies on the hip-yaw axis (x = y = 0), where q1 is undefined.
    OnYawAxis {
        /// Horizontal distance from the yaw axis `r = √(x² + y²)` \[m\]; must be > 0.
        r: f64,
    },
    /// The target is closer to the yaw axis than the hip offset L1 (A = r − L1 < 0), which
    /// would need q2 + φ outside [0, π].
    InsideHipOffset {
        /// `A = r − L1` \[m\]; must be ≥ 0.
        a: f64,
    },
    /// The distance from the hip-pitch axis is outside the reach of links 2–3
    /// (`|sin q3| > 1` in eq. 2).
    OutOfReach {
        /// Distance from the hip-pitch axis `√(A² + z²)` \[m\].
        distance: f64,
        /// Smallest reachable distance `|L2 − L3|` \[m\].
        min: f64,
        /// Largest reachable distance `L2 + L3` \[m\].
        max: f64,
    },
    /// The foot Jacobian is singular at the target (|det J| too small), so joint velocities
    /// and accelerations from `ṗ`, `p̈` are undefined.
    Singular {
        /// `det J` \[m³\].
        det: f64,
    },
}

const COORD: [&str; 3] = ["x", "y", "z"];

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            IkError::NonFinite { coord, value } => write!(
                f,
                "foot target {} = {} m is not finite",
                COORD.get(coord).copied().unwrap_or("?"),
                value
            ),
            IkError::OnYawAxis { r } => write!(
                f,
                "foot target (x, y) is on the hip-yaw axis: r = √(x²+y²) = {r} m must be > 0 \
                 (q1 undefined)"
            ),
            IkError::InsideHipOffset { a } => write!(
                f,
                "foot target (x, y) is inside the hip offset: A = r − L1 = {a} m must be ≥ 0 \
                 (q2 + φ outside [0, π])"
            ),
            IkError::OutOfReach { distance, min, max } => write!(
                f,
                "foot target is out of reach: distance from the hip-pitch axis √(A²+z²) = \
                 {distance:.6} m, reachable [{min:.6}, {max:.6}] m (|q3| ≤ π/2)"
            ),
            IkError::Singular { det } => write!(
                f,
                "foot Jacobian is singular at the target: det J = {det} m³ \
                 (joint rates undefined)"
            ),
        }
    }
}

impl core::error::Error for IkError {}

impl Default for LegParams {
    fn default() -> Self {
        Self::paper()
    }
}

impl LegParams {
    /// The paper's leg: Table 1 lengths (0, 0.66, 0.85) m, Table 2 links, g = 9.81 m/s²
    /// (docs/conventions.md).
    pub const fn paper() -> Self {
        const fn diag(a: f64, b: f64, c: f64) -> Mat3 {
            [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
        }
        LegParams {
            lengths: [0.0, 0.66, 0.85],
            links: [
                LinkParams {
                    mass: 10.758,
                    com: [0.0, 0.001, -0.017],
                    inertia: diag(0.044, 0.039, 0.032),
                },
                LinkParams {
                    mass: 19.261,
                    com: [-0.154, 0.0, -0.014],
                    inertia: diag(0.135, 1.455, 1.375),
                },
                LinkParams {
                    mass: 10.375,
                    com: [-0.391, 0.0, -0.045],
                    inertia: diag(0.138, 2.437, 2.327),
                },
            ],
            gravity: 9.81,
        }
    }

    /// Validate and build the dynamics model [`RigidLeg`] (its products formed once): the
    /// leg's build-then-step entry point.
    pub fn build(&self) -> Result<RigidLeg, ParamError> {
        RigidLeg::try_new(*self)
    }

    /// Check every field: finite lengths with L1 ≥ 0, L2 > 0, L3 > 0; finite positive masses;
    /// finite centres of mass; symmetric, positive definite inertias obeying the triangle
    /// inequality of a physical body (Ixx + Iyy ≥ Izz and cyclic); finite g ≥ 0.
    pub fn validate(&self) -> Result<(), ParamError> {
        const LEN: [&str; 3] = ["lengths[0] (L1)", "lengths[1] (L2)", "lengths[2] (L3)"];
        const MASS: [&str; 3] = ["links[0].mass", "links[1].mass", "links[2].mass"];
        const COM: [[&str; 3]; 3] = [
            ["links[0].com[0]", "links[0].com[1]", "links[0].com[2]"],
            ["links[1].com[0]", "links[1].com[1]", "links[1].com[2]"],
            ["links[2].com[0]", "links[2].com[1]", "links[2].com[2]"],
        ];
        const INERTIA: [&str; 3] = ["links[0].inertia", "links[1].inertia", "links[2].inertia"];
        let err = |field, value, unit, allowed| {
            Err(ParamError {
                field,
                joint: None,
                value,
                unit,
                allowed,
            })
        };
        for (k, &l) in self.lengths.iter().enumerate() {
            if k == 0 {
                if !(l.is_finite() && l >= 0.0) {
                    return err(LEN[k], l, "m", "finite, ≥ 0");
                }
            } else if !(l.is_finite() && l > 0.0) {
                return err(LEN[k], l, "m", "finite, > 0");
            }
        }
        for (i, link) in self.links.iter().enumerate() {
            if !(link.mass.is_finite() && link.mass > 0.0) {
                return err(MASS[i], link.mass, "kg", "finite, > 0");
            }
            for k in 0..3 {
                if !link.com[k].is_finite() {
                    return err(COM[i][k], link.com[k], "m", "finite");
                }
            }
            let ii = &link.inertia;
            let mut scale: f64 = 0.0;
            for row in ii {
                for &v in row {
                    if !v.is_finite() {
                        return err(INERTIA[i], v, "kg·m²", "finite elements");
                    }
                    scale = scale.max(math::abs(v));
                }
            }
            for (r, c) in [(0, 1), (0, 2), (1, 2)] {
                let asym = math::abs(ii[r][c] - ii[c][r]);
                if asym > 1e-12 * scale {
                    return err(
                        INERTIA[i],
                        asym,
                        "kg·m²",
                        "symmetric (|I_rc − I_cr| ≤ 1e-12·max|I|)",
                    );
                }
            }
            // Cholesky pivots: all > 0 ⇔ positive definite.
            let d0 = ii[0][0];
            let d1 = ii[0][0] * ii[1][1] - ii[0][1] * ii[0][1];
            let d2 = math::det(ii);
            // Sylvester's criterion; the value reported is the failing leading principal minor.
            for (d, unit) in [(d0, "kg·m²"), (d1, "kg²·m⁴"), (d2, "kg³·m⁶")] {
                if !(d > 0.0) {
                    return err(
                        INERTIA[i],
                        d,
                        unit,
                        "positive definite (leading principal minors > 0)",
                    );
                }
            }
            let (a, b, c) = (ii[0][0], ii[1][1], ii[2][2]);
            for excess in [a + b - c, b + c - a, c + a - b] {
                // A rigid body has Ixx + Iyy − Izz = 2∫z² dm ≥ 0 in any frame.
                if excess < -1e-12 * scale {
                    return err(
                        INERTIA[i],
                        excess,
                        "kg·m²",
                        "triangle inequality Ixx + Iyy ≥ Izz (cyclic)",
                    );
                }
            }
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return err("gravity", self.gravity, "m/s²", "finite, ≥ 0");
        }
        Ok(())
    }
}
