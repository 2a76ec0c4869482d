//! The leg's joint-space dynamics `M(q) q̈ + C(q, q̇) q̇ + G(q)` of eq. (3) in closed form:
//! [`LegConsts`] holds the parameter-only products, [`RigidLeg`] is the leg built once from
//! validated [`LegParams`] and stepped on the hot paths; the `LegParams` methods of the same
//! names form the products at every call (same arithmetic, so the same bits).

use super::LegParams;
use crate::dynamics::NominalDynamics;
use crate::error::ParamError;
use crate::math::{self, Mat3, Vec3};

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
    /// Validate `params` and build the leg (build, then step): the error names the first
    /// offending field, its unit and the allowed range ([`LegParams::validate`]).
    pub fn try_new(params: LegParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(RigidLeg::new(params))
    }
    /// Precompute the products of `params` without validating them (for parameters already
    /// validated, e.g. the paper's; [`RigidLeg::try_new`] validates).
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

impl LegParams {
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

// The unit tests reach the private products (`LegConsts`, `Trig23`), so they are a child of
// this module.
#[cfg(test)]
#[path = "tests.rs"]
mod tests;
