//! The rigid-body model of the 3-joint leg: kinematics (eqs. 1, 2), the foot Jacobian and the
//! joint-space dynamics `M(q) q̈ + C(q, q̇) q̇ + G(q)` of eq. (3) with the links of Table 2.
//!
//! Conventions (SPEC §1): standard (distal) Denavit–Hartenberg with offsets,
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

use core::fmt;

use crate::dynamics::NominalDynamics;
use crate::math::{self, Mat3, Vec3};

/// Mass properties of one link (Table 2), expressed in the link's D-H frame {i}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkParams {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass [m], in frame {i}.
    pub com: Vec3,
    /// Inertia tensor about the centre of mass [kg·m²], in frame {i} axes (symmetric).
    pub inertia: Mat3,
}

/// Geometry and mass properties of the leg (Tables 1–2, SPEC §1). Constant configuration:
/// build it, [`validate`](LegParams::validate) it once, then call the model functions freely.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegParams {
    /// D-H link lengths `a = (L1, L2, L3)` [m].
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

/// Why a foot target has no joint solution on the valid branch of eq. (2) (SPEC §1:
/// r > 0, |q3| ≤ π/2, 0 ≤ q2 + φ ≤ π), or why joint rates are undefined there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkError {
    /// A coordinate of the target is NaN or infinite.
    NonFinite {
        /// Coordinate index: 0 = x, 1 = y, 2 = z.
        coord: usize,
        /// The value given [m].
        value: f64,
    },
    /// The target lies on the hip-yaw axis (x = y = 0), where q1 is undefined.
    OnYawAxis {
        /// Horizontal distance from the yaw axis `r = √(x² + y²)` [m]; must be > 0.
        r: f64,
    },
    /// The target is closer to the yaw axis than the hip offset L1 (A = r − L1 < 0), which
    /// would need q2 + φ outside [0, π].
    InsideHipOffset {
        /// `A = r − L1` [m]; must be ≥ 0.
        a: f64,
    },
    /// The distance from the hip-pitch axis is outside the reach of links 2–3
    /// (`|sin q3| > 1` in eq. 2).
    OutOfReach {
        /// Distance from the hip-pitch axis `√(A² + z²)` [m].
        distance: f64,
        /// Smallest reachable distance `|L2 − L3|` [m].
        min: f64,
        /// Largest reachable distance `L2 + L3` [m].
        max: f64,
    },
    /// The foot Jacobian is singular at the target (|det J| too small), so joint velocities
    /// and accelerations from `ṗ`, `p̈` are undefined.
    Singular {
        /// `det J` [m³].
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

/// The leg's rigid-body terms at one state, sharing one evaluation of the trigonometry:
/// eq. (3) without disturbances is `τ = m q̈ + c_dq + g`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBodyTerms {
    /// `M(q)` [kg·m²].
    pub m: Mat3,
    /// `C(q, q̇) q̇` [N·m].
    pub c_dq: Vec3,
    /// `G(q)` [N·m].
    pub g: Vec3,
}

/// Tolerance on `|sin q3|` beyond 1 accepted as rounding (targets built by FK at |q3| = π/2).
const REACH_ROUNDING: f64 = 1e-12;
/// Smallest |det J| [m³] for which joint rates are computed from foot rates.
pub(crate) const DET_MIN: f64 = 1e-12;

/// Trigonometry of (q2, q3) shared by the dynamics.
#[derive(Clone, Copy)]
struct Trig23 {
    s2: f64,
    c2: f64,
    s3: f64,
    c3: f64,
    s23: f64,
    c23: f64,
}

impl Trig23 {
    #[inline(always)]
    fn new(q: &Vec3) -> Self {
        let (s2, c2) = math::sin_cos(q[1]);
        let (s3, c3) = math::sin_cos(q[2]);
        // Angle addition instead of a third sincos: exact to rounding and much cheaper.
        Trig23 {
            s2,
            c2,
            s3,
            c3,
            s23: s2 * c3 + c2 * s3,
            c23: c2 * c3 - s2 * s3,
        }
    }
}

/// `M` and the five distinct non-zero entries of `∂M/∂q2`, `∂M/∂q3` (∂M/∂q1 = 0 because
/// joint 1 is vertical; M22, M23 depend on q3 only; M33 is constant):
/// `∂M/∂q2 = [[d2m11, d2m12, f], [d2m12, 0, 0], [f, 0, 0]]`,
/// `∂M/∂q3 = [[d3m11, f, f], [f, 2h, h], [f, h, 0]]`.
#[derive(Clone, Copy)]
struct MassAndPartials {
    m: Mat3,
    d2m11: f64,
    d3m11: f64,
    d2m12: f64,
    f: f64,
    h: f64,
}

impl MassAndPartials {
    /// The two partial-derivative matrices (for `coriolis_matrix`; the fast paths use the
    /// scalars directly so no multiplications by structural zeros are spent).
    fn matrices(&self) -> (Mat3, Mat3) {
        let (f, h) = (self.f, self.h);
        (
            [
                [self.d2m11, self.d2m12, f],
                [self.d2m12, 0.0, 0.0],
                [f, 0.0, 0.0],
            ],
            [[self.d3m11, f, f], [f, 2.0 * h, h], [f, h, 0.0]],
        )
    }
}

/// The parameter-only products of the closed-form dynamics (`m2·z2`, `m3·L2`, `2 Ixy`, the
/// constant parts of M11, M22 and M33, `g·m`, …), formed once by [`RigidLeg::new`] instead of at
/// every evaluation.
///
/// Every product here is a left-most sub-expression of the formula it came from (Rust evaluates
/// `a * b * c` as `(a * b) * c` and sums left to right), so folding it changes no rounding: the
/// results are bit-identical to forming it at each call. The derivation is in docs/model.md:
/// each COM in frame {1} coordinates `P = (Px, Py, Pz)`; frame {1} turns about the vertical y1
/// at q̇1, so `|v|² = (Ṗx + Pz q̇1)² + Ṗy² + Px² q̇1²`; links 2–3 turn about z1 by β with body rate
/// `ω = (q̇1 sβ, q̇1 cβ, β̇)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegConsts {
    l1: f64,
    l2: f64,
    /// COM offsets: a = L + cx (along the link), b = cy, z = cz (along the joint axis).
    a2: f64,
    b2: f64,
    a3: f64,
    b3: f64,
    z2sq: f64,
    z3sq: f64,
    m2: f64,
    m3: f64,
    /// `m1 (ex1² + cz1²) + I1yy`: the constant head of M11.
    m11_0: f64,
    /// `(−m2) z2`, `(−m3) z3`, `m3 z3`.
    nm2z2: f64,
    nm3z3: f64,
    m3z3: f64,
    /// `m3 L2`.
    m3l2: f64,
    /// `−2 m2`, `2 m3`, `−2 m3`.
    n2m2: f64,
    t2m3: f64,
    n2m3: f64,
    /// M33 and the constant head of M22.
    m33: f64,
    m22_0: f64,
    /// Per link 2, 3: Ixx, 2 Ixy, Iyy, Ixz, Iyz, 2 (Ixx − Iyy).
    in2: [f64; 6],
    in3: [f64; 6],
    /// `g m2`, `g m3`.
    gm2: f64,
    gm3: f64,
    /// The common case of the paper's leg: no hip offset (L1 = 0), centres of mass of links 2
    /// and 3 in their link's x–z plane (b2 = b3 = 0) and their inertias diagonal in the D-H
    /// axes. The terms these zeros multiply then vanish exactly, so
    /// [`mass_and_partials`](Self::mass_and_partials) skips them: the same bits (a sum with `±0`
    /// is the sum without it), about 45 fewer floating-point operations per evaluation.
    aligned: bool,
}

impl LegConsts {
    /// Form the products from `p`.
    #[inline(always)]
    pub fn new(p: &LegParams) -> Self {
        let [l1, l2, l3] = p.lengths;
        let [k1, k2, k3] = &p.links;
        let (m1, m2, m3) = (k1.mass, k2.mass, k3.mass);
        let a2 = l2 + k2.com[0];
        let b2 = k2.com[1];
        let z2 = k2.com[2];
        let a3 = l3 + k3.com[0];
        let b3 = k3.com[1];
        let z3 = k3.com[2];
        let ex1 = l1 + k1.com[0];
        let m33 = m3 * (a3 * a3 + b3 * b3) + k3.inertia[2][2];
        let m3l2 = m3 * l2;
        let inr = |i: &Mat3| {
            [
                i[0][0],
                2.0 * i[0][1],
                i[1][1],
                i[0][2],
                i[1][2],
                2.0 * (i[0][0] - i[1][1]),
            ]
        };
        LegConsts {
            l1,
            l2,
            a2,
            b2,
            a3,
            b3,
            z2sq: z2 * z2,
            z3sq: z3 * z3,
            m2,
            m3,
            m11_0: m1 * (ex1 * ex1 + k1.com[2] * k1.com[2]) + k1.inertia[1][1],
            nm2z2: -m2 * z2,
            nm3z3: -m3 * z3,
            m3z3: m3 * z3,
            m3l2,
            n2m2: -2.0 * m2,
            t2m3: 2.0 * m3,
            n2m3: -2.0 * m3,
            m33,
            m22_0: m2 * (a2 * a2 + b2 * b2) + k2.inertia[2][2] + m3l2 * l2 + m33,
            in2: inr(&k2.inertia),
            in3: inr(&k3.inertia),
            gm2: p.gravity * m2,
            gm3: p.gravity * m3,
            aligned: l1 == 0.0
                && b2 == 0.0
                && b3 == 0.0
                && [&k2.inertia, &k3.inertia]
                    .iter()
                    .all(|i| i[0][1] == 0.0 && i[0][2] == 0.0 && i[1][2] == 0.0),
        }
    }

    /// `M` and the five distinct non-zero entries of its partial derivatives: the aligned
    /// path when the parameters allow it (a branch that always goes the same way), else the
    /// general one. Both give the same bits on an aligned leg (checked in the tests).
    #[inline(always)]
    fn mass_and_partials(&self, t: &Trig23) -> MassAndPartials {
        if self.aligned {
            self.mass_and_partials_of::<true>(t)
        } else {
            self.mass_and_partials_of::<false>(t)
        }
    }

    /// `M` and the five distinct non-zero entries of its partial derivatives. With `ALIGNED`
    /// (only for a leg whose [`aligned`](Self::aligned) holds) `L1 = b2 = b3 = 0` and diagonal
    /// link inertias are substituted at compile time: every dropped term is an exact `±0`, and
    /// the remaining operations are the general path's in the same order.
    #[inline(always)]
    fn mass_and_partials_of<const ALIGNED: bool>(&self, t: &Trig23) -> MassAndPartials {
        let LegConsts {
            l1,
            l2,
            a2,
            b2,
            a3,
            b3,
            m2,
            m3,
            ..
        } = *self;
        let Trig23 {
            s2,
            c2,
            s3,
            c3,
            s23,
            c23,
        } = *t;
        // Link 3's β3 = q2 + q3 − π/2.
        let (sb3, cb3) = (-c23, s23);
        // Planar COM offsets rotated into frame {1}: (u, w) = Rz(β)(a, b); x = Px of the COM.
        let (u2, w2, u3, w3, x2, x3) = if ALIGNED {
            let (u2, u3) = (a2 * c2, a3 * s23);
            (u2, a2 * s2, u3, -a3 * c23, u2, l2 * c2 + u3)
        } else {
            let (u2, u3) = (a2 * c2 - b2 * s2, a3 * s23 + b3 * c23);
            let (w2, w3) = (a2 * s2 + b2 * c2, -a3 * c23 + b3 * s23);
            (u2, w2, u3, w3, l1 + u2, l1 + l2 * c2 + u3)
        };
        // Rotational M11 part of a link turned by β: Ixx s² + 2Ixy s c + Iyy c², and ∂/∂β; the
        // M1j parts Ixz s + Iyz c (zero for diagonal inertias).
        let rot11 = |i: &[f64; 6], s: f64, c: f64| {
            if ALIGNED {
                i[0] * s * s + i[2] * c * c
            } else {
                i[0] * s * s + i[1] * s * c + i[2] * c * c
            }
        };
        let drot11 = |i: &[f64; 6], s: f64, c: f64| {
            if ALIGNED {
                i[5] * s * c
            } else {
                i[5] * s * c + i[1] * (c * c - s * s)
            }
        };
        let rot1j = |i: &[f64; 6], s: f64, c: f64| i[3] * s + i[4] * c;
        let drot1j = |i: &[f64; 6], s: f64, c: f64| i[3] * c - i[4] * s;
        let (i2, i3) = (&self.in2, &self.in3);

        let m11 = self.m11_0
            + m2 * (x2 * x2 + self.z2sq)
            + m3 * (x3 * x3 + self.z3sq)
            + rot11(i2, s2, c2)
            + rot11(i3, sb3, cb3);
        let mut m12 = self.nm2z2 * w2 - self.m3z3 * (l2 * s2 + w3);
        let mut m13 = self.nm3z3 * w3;
        if !ALIGNED {
            let r3j = rot1j(i3, sb3, cb3);
            m12 = m12 + rot1j(i2, s2, c2) + r3j;
            m13 += r3j;
        }
        let m33 = self.m33;
        let coupling = self.m3l2 * if ALIGNED { a3 * s3 } else { a3 * s3 + b3 * c3 };
        let m23 = m33 + coupling;
        let m22 = self.m22_0 + 2.0 * coupling;

        let dr3 = drot11(i3, sb3, cb3);
        let d2m11 =
            self.n2m2 * x2 * w2 - self.t2m3 * x3 * (l2 * s2 + w3) + drot11(i2, s2, c2) + dr3;
        let d3m11 = self.n2m3 * x3 * w3 + dr3;
        // ∂3 M12 = ∂2 M13 = ∂3 M13
        let mut f = self.nm3z3 * u3;
        let mut d2m12 = self.nm2z2 * u2 - self.m3z3 * (l2 * c2 + u3);
        if !ALIGNED {
            f += drot1j(i3, sb3, cb3);
            d2m12 = d2m12 + drot1j(i2, s2, c2) + drot1j(i3, sb3, cb3);
        }
        // ∂3 M23; ∂3 M22 = 2h
        let h = self.m3l2 * if ALIGNED { a3 * c3 } else { a3 * c3 - b3 * s3 };
        MassAndPartials {
            m: [[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]],
            d2m11,
            d3m11,
            d2m12,
            f,
            h,
        }
    }

    /// `G(q) = ∂V/∂q`, V = Σ m g·height of each COM; height of COM 3 = L2 s2 + w3, ∂/∂q3 = u3.
    #[inline(always)]
    fn gravity(&self, t: &Trig23) -> Vec3 {
        let u3 = self.a3 * t.s23 + self.b3 * t.c23;
        let g3 = self.gm3 * u3;
        let g2 = self.gm2 * (self.a2 * t.c2 - self.b2 * t.s2) + self.gm3 * (self.l2 * t.c2 + u3);
        [0.0, g2, g3]
    }
}

/// [`LegParams`] with its [`LegConsts`] formed once: the same model (every result bit-identical
/// to `LegParams`'s), cheaper per evaluation. What the controllers' nominal model and the
/// simulated plant use on their hot paths; build it once from validated parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidLeg {
    params: LegParams,
    k: LegConsts,
}

impl From<LegParams> for RigidLeg {
    fn from(params: LegParams) -> Self {
        RigidLeg::new(params)
    }
}

impl Default for RigidLeg {
    fn default() -> Self {
        RigidLeg::new(LegParams::paper())
    }
}

impl RigidLeg {
    /// Precompute the products of `params` (validate `params` first).
    pub fn new(params: LegParams) -> Self {
        RigidLeg {
            params,
            k: LegConsts::new(&params),
        }
    }
    /// The parameters.
    pub fn params(&self) -> &LegParams {
        &self.params
    }
    /// `M(q)` [kg·m²], as [`LegParams::mass_matrix`].
    #[inline]
    pub fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        self.k.mass_and_partials(&Trig23::new(q)).m
    }
    /// `G(q)` [N·m], as [`LegParams::gravity`].
    #[inline]
    pub fn gravity(&self, q: &Vec3) -> Vec3 {
        self.k.gravity(&Trig23::new(q))
    }
    /// `C(q, q̇) q̇` [N·m], as [`LegParams::coriolis_vector`].
    #[inline]
    pub fn coriolis_vector(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        LegParams::c_dq_from(&self.k.mass_and_partials(&Trig23::new(q)), dq)
    }
    /// `M`, `C q̇` and `G` in one pass, as [`LegParams::rigid_body_terms`].
    #[inline]
    pub fn rigid_body_terms(&self, q: &Vec3, dq: &Vec3) -> RigidBodyTerms {
        let t = Trig23::new(q);
        let mp = self.k.mass_and_partials(&t);
        RigidBodyTerms {
            m: mp.m,
            c_dq: LegParams::c_dq_from(&mp, dq),
            g: self.k.gravity(&t),
        }
    }
}

impl NominalDynamics for RigidLeg {
    /// `M(q)` [kg·m²].
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        RigidLeg::mass_matrix(self, q)
    }
    /// `C(q, q̇) q̇ + G(q)` [N·m] (rigid body only).
    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        let t = Trig23::new(q);
        let mp = self.k.mass_and_partials(&t);
        math::add(&LegParams::c_dq_from(&mp, dq), &self.k.gravity(&t))
    }
    /// `(M(q), C(q, q̇) q̇ + G(q))` in one pass. Always inlined: it is the controllers' model
    /// call, and as a call its 12 results went through memory twice (≈ 40 instructions a step).
    #[inline(always)]
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let t = Trig23::new(q);
        let mp = self.k.mass_and_partials(&t);
        (
            mp.m,
            math::add(&LegParams::c_dq_from(&mp, dq), &self.k.gravity(&t)),
        )
    }
}

impl Default for LegParams {
    fn default() -> Self {
        Self::paper()
    }
}

impl LegParams {
    /// The paper's leg: Table 1 lengths (0, 0.66, 0.85) m, Table 2 links, g = 9.81 m/s²
    /// (SPEC §1).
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

    /// Forward kinematics, eq. (1): the foot (origin of frame {3}) in the base frame [m].
    /// `x = −s1 r, y = c1 r, z = L2 s2 − L3 c23, r = L1 + L2 c2 + L3 s23`.
    pub fn fk(&self, q: &Vec3) -> Vec3 {
        let [l1, l2, l3] = self.lengths;
        let (s1, c1) = math::sin_cos(q[0]);
        let (s2, c2) = math::sin_cos(q[1]);
        let (s23, c23) = math::sin_cos(q[1] + q[2]);
        let r = l1 + l2 * c2 + l3 * s23;
        [-s1 * r, c1 * r, l2 * s2 - l3 * c23]
    }

    /// Inverse kinematics, eq. (2), on the valid branch of SPEC §1 (r > 0, |q3| ≤ π/2,
    /// 0 ≤ q2 + φ ≤ π) [rad]. Uses `r = −x s1 + y c1` instead of the paper's `y/c1` (no
    /// singularity at c1 = 0). A target outside the branch is an [`IkError`], never a NaN.
    pub fn ik(&self, p: &Vec3) -> Result<Vec3, IkError> {
        for (coord, &value) in p.iter().enumerate() {
            if !value.is_finite() {
                return Err(IkError::NonFinite { coord, value });
            }
        }
        let [l1, l2, l3] = self.lengths;
        let [x, y, z] = *p;
        let q1 = math::atan2(-x, y);
        let (s1, c1) = math::sin_cos(q1);
        let r = -x * s1 + y * c1;
        if !(r > 0.0) {
            return Err(IkError::OnYawAxis {
                r: math::sqrt(x * x + y * y),
            });
        }
        let a = r - l1;
        if a < 0.0 {
            return Err(IkError::InsideHipOffset { a });
        }
        let s3 = (a * a + z * z - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
        if !(math::abs(s3) <= 1.0 + REACH_ROUNDING) {
            return Err(IkError::OutOfReach {
                distance: math::sqrt(a * a + z * z),
                min: math::abs(l2 - l3),
                max: l2 + l3,
            });
        }
        let q3 = math::asin(s3.clamp(-1.0, 1.0));
        let (s3, c3) = math::sin_cos(q3);
        let mm = l2 + l3 * s3;
        let nn = l3 * c3;
        let rho = math::sqrt(mm * mm + nn * nn);
        if !(rho > 0.0) {
            // Only when L2 = L3 and the leg is folded onto the hip-pitch axis.
            return Err(IkError::OutOfReach {
                distance: math::sqrt(a * a + z * z),
                min: math::abs(l2 - l3),
                max: l2 + l3,
            });
        }
        let phi = math::atan2(mm, nn);
        // ρ² = A² + z², so |−z/ρ| ≤ 1 up to rounding.
        let q2 = math::acos((-z / rho).clamp(-1.0, 1.0)) - phi;
        Ok([q1, q2, q3])
    }

    /// Foot linear Jacobian `J = ∂p/∂q` of eq. (1) [m/rad], so `ṗ = J q̇`.
    pub fn jacobian(&self, q: &Vec3) -> Mat3 {
        let [l1, l2, l3] = self.lengths;
        let (s1, c1) = math::sin_cos(q[0]);
        let (s2, c2) = math::sin_cos(q[1]);
        let (s23, c23) = math::sin_cos(q[1] + q[2]);
        let r = l1 + l2 * c2 + l3 * s23;
        let z = l2 * s2 - l3 * c23;
        // ∂r/∂q2 = −z, ∂r/∂q3 = L3 c23, ∂z/∂q2 = r − L1, ∂z/∂q3 = L3 s23.
        let r2 = -z;
        let r3 = l3 * c23;
        [
            [-c1 * r, -s1 * r2, -s1 * r3],
            [-s1 * r, c1 * r2, c1 * r3],
            [0.0, r - l1, l3 * s23],
        ]
    }

    /// `J̇(q, q̇) q̇` [m/s²]: the velocity-product part of the foot acceleration,
    /// `p̈ = J q̈ + J̇ q̇` (used by SPEC §7, `q̈ = J⁻¹(p̈ − J̇ q̇)`).
    pub fn jacobian_dot_qdot(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        let [l1, l2, l3] = self.lengths;
        let (s1, c1) = math::sin_cos(q[0]);
        let (s2, c2) = math::sin_cos(q[1]);
        let (s23, c23) = math::sin_cos(q[1] + q[2]);
        let r = l1 + l2 * c2 + l3 * s23;
        let z = l2 * s2 - l3 * c23;
        let a = r - l1;
        let [w1, w2, w3] = *dq;
        let w23 = w2 + w3;
        let dr = -z * w2 + l3 * c23 * w3;
        let dz = a * w2 + l3 * s23 * w3;
        // Velocity parts of r̈ and z̈ (terms without q̈).
        let ddr = -dz * w2 - l3 * s23 * w23 * w3;
        let ddz = dr * w2 + l3 * c23 * w23 * w3;
        [
            s1 * w1 * w1 * r - 2.0 * c1 * w1 * dr - s1 * ddr,
            -c1 * w1 * w1 * r - 2.0 * s1 * w1 * dr + c1 * ddr,
            ddz,
        ]
    }

    /// Pose of D-H frame {i} in the base frame: `(R_0i, o_i)` [–, m], `i = 0..=3`
    /// (`i > 3` is treated as 3). Frame {i} sits at the distal end of link i (SPEC §1).
    pub fn link_pose(&self, q: &Vec3, i: usize) -> (Mat3, Vec3) {
        let [l1, l2, l3] = self.lengths;
        if i == 0 {
            return (math::IDENTITY3, math::ZERO3);
        }
        let (s1, c1) = math::sin_cos(q[0]);
        // Axes of frame {1}: x1 horizontal in the leg plane, y1 = z0 (up), z1 = joint 2/3 axis.
        let x1 = [-s1, c1, 0.0];
        let o1 = math::scale(l1, &x1);
        // Frames {2}, {3} are {1} rotated by β about z1: R_0i = R_01 Rz(β).
        let rot = |sb: f64, cb: f64| -> Mat3 {
            [
                [-s1 * cb, s1 * sb, c1],
                [c1 * cb, -c1 * sb, s1],
                [sb, cb, 0.0],
            ]
        };
        if i == 1 {
            return (rot(0.0, 1.0), o1);
        }
        let (s2, c2) = math::sin_cos(q[1]);
        let o2 = [o1[0] - s1 * l2 * c2, o1[1] + c1 * l2 * c2, l2 * s2];
        if i == 2 {
            return (rot(s2, c2), o2);
        }
        // β3 = q2 + q3 − π/2: sin β3 = −c23, cos β3 = s23.
        let (s23, c23) = math::sin_cos(q[1] + q[2]);
        let o3 = [
            o2[0] - s1 * l3 * s23,
            o2[1] + c1 * l3 * s23,
            o2[2] - l3 * c23,
        ];
        (rot(-c23, s23), o3)
    }

    /// A point fixed in frame {link} (`link` 1..=3; 0 is the base, > 3 is treated as 3) at
    /// coordinates `r` [m] in that frame: its base-frame position [m] and its linear Jacobian
    /// `Jv` [m/rad] (`v = Jv q̇`; columns of joints beyond `link` are zero). Column j is
    /// `z_{j−1} × (p − o_{j−1})`.
    pub fn point_jacobian(&self, q: &Vec3, link: usize, r: &Vec3) -> (Vec3, Mat3) {
        let link = link.min(3);
        let (rot, o) = self.link_pose(q, link);
        let p = math::add(&o, &math::mat_vec(&rot, r));
        let mut jv = [[0.0; 3]; 3];
        if link == 0 {
            return (p, jv);
        }
        let (s1, c1) = math::sin_cos(q[0]);
        let l1 = self.lengths[0];
        let z0 = [0.0, 0.0, 1.0];
        let z1 = [c1, s1, 0.0];
        let o1 = [-s1 * l1, c1 * l1, 0.0];
        let cols = [
            math::cross(&z0, &p),
            math::cross(&z1, &math::sub(&p, &o1)),
            math::cross(&z1, &math::sub(&p, &self.link_pose(q, 2).1)),
        ];
        for (j, col) in cols.iter().enumerate().take(link) {
            for k in 0..3 {
                jv[k][j] = col[k];
            }
        }
        (p, jv)
    }

    /// Closed-form `M(q)` and its partial derivatives ([`LegConsts::mass_and_partials`], with
    /// the parameter-only products formed here at every call).
    #[inline(always)]
    fn mass_and_partials(&self, t: &Trig23) -> MassAndPartials {
        LegConsts::new(self).mass_and_partials(t)
    }

    /// `C(q, q̇) q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q` from the partials, expanded by hand: with the
    /// sparsity of ∂M/∂q the q̇1 q̇2 and q̇1 q̇3 terms of rows 2–3 cancel exactly.
    #[inline(always)]
    fn c_dq_from(mp: &MassAndPartials, dq: &Vec3) -> Vec3 {
        let [w1, w2, w3] = *dq;
        let (f, h) = (mp.f, mp.h);
        let w23 = w2 + w3;
        [
            (mp.d2m11 * w2 + mp.d3m11 * w3) * w1 + (mp.d2m12 * w2 + f * w3) * w2 + f * w23 * w3,
            h * (2.0 * w2 + w3) * w3 - 0.5 * mp.d2m11 * w1 * w1,
            -h * w2 * w2 - 0.5 * mp.d3m11 * w1 * w1,
        ]
    }

    /// Closed-form `G(q)` ([`LegConsts::gravity`]).
    #[inline(always)]
    fn gravity_from(&self, t: &Trig23) -> Vec3 {
        LegConsts::new(self).gravity(t)
    }

    /// Joint-space inertia `M(q)` of eq. (3) [kg·m²], symmetric positive definite; depends on
    /// (q2, q3) only.
    pub fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        self.mass_and_partials(&Trig23::new(q)).m
    }

    /// Coriolis/centrifugal matrix `C(q, q̇)` of eq. (3) [N·m·s] built from the Christoffel
    /// symbols `c_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`, `C_ij = Σ_k c_ijk q̇_k`,
    /// so `Ṁ − 2C` is skew-symmetric.
    pub fn coriolis_matrix(&self, q: &Vec3, dq: &Vec3) -> Mat3 {
        let mp = self.mass_and_partials(&Trig23::new(q));
        // C = ½(Ṁ + B − Bᵀ) with B[:, j] = (∂M/∂q_j) q̇ and ∂M/∂q1 = 0.
        let (d2, d3) = mp.matrices();
        let b1 = math::mat_vec(&d2, dq);
        let b2 = math::mat_vec(&d3, dq);
        let b = [
            [0.0, b1[0], b2[0]],
            [0.0, b1[1], b2[1]],
            [0.0, b1[2], b2[2]],
        ];
        let mut c = [[0.0; 3]; 3];
        for (i, row) in c.iter_mut().enumerate() {
            for (j, cij) in row.iter_mut().enumerate() {
                let mdot = d2[i][j] * dq[1] + d3[i][j] * dq[2];
                *cij = 0.5 * (mdot + b[i][j] - b[j][i]);
            }
        }
        c
    }

    /// `C(q, q̇) q̇` [N·m] without forming `C` (the controller's fast path).
    pub fn coriolis_vector(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        Self::c_dq_from(&self.mass_and_partials(&Trig23::new(q)), dq)
    }

    /// Gravity torque `G(q)` of eq. (3) [N·m]; `G1 ≡ 0` (joint 1 is vertical).
    pub fn gravity(&self, q: &Vec3) -> Vec3 {
        self.gravity_from(&Trig23::new(q))
    }

    /// `M(q)`, `C(q, q̇) q̇` and `G(q)` in one pass sharing the trigonometry (the hot path of
    /// controllers and plants).
    #[inline]
    pub fn rigid_body_terms(&self, q: &Vec3, dq: &Vec3) -> RigidBodyTerms {
        let t = Trig23::new(q);
        let mp = self.mass_and_partials(&t);
        RigidBodyTerms {
            m: mp.m,
            c_dq: Self::c_dq_from(&mp, dq),
            g: self.gravity_from(&t),
        }
    }

    /// Inverse dynamics of eq. (3) without disturbances: `τ = M q̈ + C q̇ + G` [N·m].
    pub fn inverse_dynamics(&self, q: &Vec3, dq: &Vec3, ddq: &Vec3) -> Vec3 {
        let t = self.rigid_body_terms(q, dq);
        math::add(&math::add(&math::mat_vec(&t.m, ddq), &t.c_dq), &t.g)
    }
}

impl NominalDynamics for LegParams {
    /// `M(q)` [kg·m²].
    fn mass_matrix(&self, q: &Vec3) -> Mat3 {
        LegParams::mass_matrix(self, q)
    }
    /// `C(q, q̇) q̇ + G(q)` [N·m] (rigid body only; no underwater terms).
    fn bias(&self, q: &Vec3, dq: &Vec3) -> Vec3 {
        let t = Trig23::new(q);
        let mp = self.mass_and_partials(&t);
        math::add(&Self::c_dq_from(&mp, dq), &self.gravity_from(&t))
    }
    /// `(M(q), C(q, q̇) q̇ + G(q))` in one pass sharing the trigonometry.
    #[inline]
    fn mass_and_bias(&self, q: &Vec3, dq: &Vec3) -> (Mat3, Vec3) {
        let r = self.rigid_body_terms(q, dq);
        (r.m, math::add(&r.c_dq, &r.g))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_reference_values() {
        let leg = LegParams::paper();
        let q = [0.294, 0.158, -0.105];
        let g = leg.gravity(&q);
        let m = leg.mass_matrix(&q);
        assert!(g[0] == 0.0 && (g[1] - 163.230).abs() < 5e-4 && (g[2] - 2.4748).abs() < 5e-5);
        assert!((m[0][0] - 11.1855).abs() < 1e-4);
        assert!((m[1][1] - 14.6799).abs() < 1e-4);
        assert!((m[2][2] - 4.5128).abs() < 1e-4);
        assert!((m[1][2] - 4.1834).abs() < 1e-4);
    }

    #[test]
    fn rigid_leg_is_bit_identical_to_leg_params() {
        // The paper's leg and one with every term non-zero (L1, off-diagonal inertias, COM
        // offsets along every axis), over a spread of states.
        let mut odd = LegParams::paper();
        odd.lengths[0] = 0.07;
        for (i, link) in odd.links.iter_mut().enumerate() {
            let e = 0.01 * (i as f64 + 1.0);
            link.com = [link.com[0] + e, link.com[1] - e, link.com[2] + 0.5 * e];
            link.inertia[0][1] = e;
            link.inertia[1][0] = e;
            link.inertia[0][2] = -0.5 * e;
            link.inertia[2][0] = -0.5 * e;
            link.inertia[1][2] = 0.3 * e;
            link.inertia[2][1] = 0.3 * e;
        }
        odd.validate().unwrap();
        for leg in [LegParams::paper(), odd] {
            let fast = RigidLeg::new(leg);
            for k in 0..200 {
                let x = k as f64;
                let q = [
                    (0.37 * x).sin(),
                    1.5 * (0.23 * x).cos(),
                    -1.2 * (0.41 * x).sin(),
                ];
                let dq = [
                    3.0 * (0.11 * x).cos(),
                    -2.0 * (0.29 * x).sin(),
                    4.0 * (0.17 * x).cos(),
                ];
                assert_eq!(
                    fast.rigid_body_terms(&q, &dq),
                    leg.rigid_body_terms(&q, &dq)
                );
                assert_eq!(fast.mass_matrix(&q), leg.mass_matrix(&q));
                assert_eq!(fast.gravity(&q), leg.gravity(&q));
                assert_eq!(fast.coriolis_vector(&q, &dq), leg.coriolis_vector(&q, &dq));
                assert_eq!(
                    NominalDynamics::mass_and_bias(&fast, &q, &dq),
                    NominalDynamics::mass_and_bias(&leg, &q, &dq)
                );
                assert_eq!(
                    NominalDynamics::bias(&fast, &q, &dq),
                    NominalDynamics::bias(&leg, &q, &dq)
                );
            }
        }
    }

    #[test]
    fn aligned_path_is_bit_identical_to_the_general_one() {
        let k = LegConsts::new(&LegParams::paper());
        assert!(k.aligned, "the paper's leg takes the aligned path");
        let general = LegConsts {
            aligned: false,
            ..k
        };
        let (mut worst_seen, mut n) = (0.0f64, 0);
        // Wide angles (every quadrant of q2, q3 and of q2 + q3) and fine steps near zero.
        for a in -300..=300 {
            for b in (-300..=300).step_by(7) {
                let q = [0.3, a as f64 * 0.0211, b as f64 * 0.0137];
                let t = Trig23::new(&q);
                let (x, y) = (k.mass_and_partials(&t), general.mass_and_partials(&t));
                assert_eq!(x.m, y.m, "M at {q:?}");
                assert_eq!(
                    (x.d2m11, x.d3m11, x.d2m12, x.f, x.h),
                    (y.d2m11, y.d3m11, y.d2m12, y.f, y.h),
                    "partials at {q:?}"
                );
                worst_seen = worst_seen.max(x.m[0][1].abs());
                n += 1;
            }
        }
        assert!(
            n > 20_000 && worst_seen > 0.1,
            "the sweep exercised the coupling terms"
        );
        // Any one non-zero of the skipped parameters sends a leg down the general path.
        let mut leg = LegParams::paper();
        leg.links[2].inertia[0][2] = 1e-3;
        leg.links[2].inertia[2][0] = 1e-3;
        assert!(!LegConsts::new(&leg).aligned);
        let mut leg = LegParams::paper();
        leg.lengths[0] = 0.05;
        assert!(!LegConsts::new(&leg).aligned);
        let mut leg = LegParams::paper();
        leg.links[1].com[1] = 0.01;
        assert!(!LegConsts::new(&leg).aligned);
    }

    #[test]
    fn fk_ik_round_trip_at_start() {
        let leg = LegParams::paper();
        let q = [0.2942, 0.3670, -0.2803];
        let back = leg.ik(&leg.fk(&q)).unwrap();
        for k in 0..3 {
            assert!((back[k] - q[k]).abs() < 1e-12);
        }
    }
}
