//! The sufficient gain conditions of Theorem 2 (eqs. 24–29, A17) as per-joint findings.
//!
//! The conditions certify finite-time convergence; violating them does not make a controller
//! unusable (the paper's own Tables 3 and 6 violate several), so this module reports and never
//! refuses (docs/control.md). Identifiers are those of docs/api.md:
//!
//! | id | condition |
//! |----|-----------|
//! | `A17` | `k20 > (8 k10² β0 + 22 k10² + 9 α0² k10²) / (4 (β0 − 1))` |
//! | `a<1/beta0` | `0 < a < 1/β0 < 1` (35) |
//! | `alpha0>5^0.25` | `α0 > 5^¼` (A17) |
//! | `beta0>1` | `β0 > 1` (A17) |
//! | `k10>0` | `k10 > 0` (A17) |
//! | `P>0` | `P` of (24) positive definite |
//! | `B>0` | `B` of (25) positive definite |
//! | `Q>0` | `Q(ϑ) = A − C(ϑ)` of (26)–(28) positive definite for every `|ϑ| < 1` (29) |
//!
//! `Q(ϑ)` is affine in ϑ, so its smallest eigenvalue is concave in ϑ and its infimum over
//! `|ϑ| < 1` is attained at `ϑ = ±1`; the check evaluates both ends and ϑ = 0.

use super::AstSmcEsoParams;
use crate::math::{acos, cos, powf, sqrt, Mat3};
use core::f64::consts::PI as PI_F64;
use core::fmt;

/// One condition of Theorem 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Condition {
    /// (A17)'s bound on `k20`.
    A17,
    /// `0 < a < 1/β0 < 1` (35).
    AInvBeta0,
    /// `α0 > 5^¼`.
    Alpha0,
    /// `β0 > 1`.
    Beta0,
    /// `k10 > 0`.
    K10,
    /// `P` (24) positive definite.
    P,
    /// `B` (25) positive definite.
    B,
    /// `Q` (26) positive definite for `|ϑ| < 1`.
    Q,
}

impl Condition {
    /// The identifier of docs/api.md.
    pub fn id(self) -> &'static str {
        match self {
            Condition::A17 => "A17",
            Condition::AInvBeta0 => "a<1/beta0",
            Condition::Alpha0 => "alpha0>5^0.25",
            Condition::Beta0 => "beta0>1",
            Condition::K10 => "k10>0",
            Condition::P => "P>0",
            Condition::B => "B>0",
            Condition::Q => "Q>0",
        }
    }
}

/// A violated condition on one joint, with the numbers that show it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Finding {
    /// Which condition.
    pub condition: Condition,
    /// Joint 1–3.
    pub joint: u8,
    /// The quantity tested (e.g. `k20`, `a`, or λmin of the matrix) [unit of the gain].
    pub value: f64,
    /// The bound it had to exceed (for `a<1/beta0`: stay below) [same unit].
    pub bound: f64,
    /// For `Q>0`: λmin(Q) at ϑ = 0 (NaN otherwise).
    pub extra: f64,
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} violated on joint {}: ",
            self.condition.id(),
            self.joint
        )?;
        match self.condition {
            Condition::A17 => write!(f, "k20 = {} <= bound {:.6}", self.value, self.bound),
            Condition::AInvBeta0 => {
                write!(
                    f,
                    "a = {} not in (0, 1/beta0 = {}) with 1/beta0 < 1",
                    self.value, self.bound
                )
            }
            Condition::Alpha0 => write!(f, "alpha0 = {} <= 5^0.25 = {:.6}", self.value, self.bound),
            Condition::Beta0 => write!(f, "beta0 = {} <= 1", self.value),
            Condition::K10 => write!(f, "k10 = {} <= 0", self.value),
            Condition::P => write!(f, "lambda_min(P) = {:.6e} <= 0", self.value),
            Condition::B => write!(f, "lambda_min(B) = {:.6e} <= 0", self.value),
            Condition::Q => write!(
                f,
                "lambda_min(Q) = {:.6e} at |theta| -> 1 and {:.6e} at theta = 0 (must be > 0)",
                self.value, self.extra
            ),
        }
    }
}

/// Up to 8 conditions × 3 joints of findings, without allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Findings {
    items: [Option<Finding>; 24],
    len: usize,
}

impl Findings {
    fn new() -> Self {
        Findings {
            items: [None; 24],
            len: 0,
        }
    }
    fn push(&mut self, f: Finding) {
        if self.len < self.items.len() {
            self.items[self.len] = Some(f);
            self.len += 1;
        }
    }
    /// Number of findings.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when every condition holds.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The findings in order (by joint, then condition).
    pub fn iter(&self) -> impl Iterator<Item = &Finding> {
        self.items[..self.len].iter().filter_map(|x| x.as_ref())
    }
    /// True when `condition` is violated on `joint` (1–3).
    pub fn has(&self, condition: Condition, joint: u8) -> bool {
        self.iter()
            .any(|f| f.condition == condition && f.joint == joint)
    }
}

/// Eigenvalues of a symmetric 3×3 matrix, ascending (trigonometric closed form).
pub fn sym_eigenvalues(m: &Mat3) -> [f64; 3] {
    let p1 = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
    if p1 == 0.0 {
        // diagonal: sort the three by hand (no_std arrays have no sort without alloc-free slices
        // of a total order on f64)
        let (a, b, c) = (m[0][0], m[1][1], m[2][2]);
        let lo = a.min(b).min(c);
        let hi = a.max(b).max(c);
        return [lo, a + b + c - lo - hi, hi];
    }
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    let p2 = (m[0][0] - q) * (m[0][0] - q)
        + (m[1][1] - q) * (m[1][1] - q)
        + (m[2][2] - q) * (m[2][2] - q)
        + 2.0 * p1;
    let p = sqrt(p2 / 6.0);
    let mut b = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            b[i][j] = (m[i][j] - if i == j { q } else { 0.0 }) / p;
        }
    }
    let detb = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
        - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let r = (detb / 2.0).clamp(-1.0, 1.0);
    let phi = acos(r) / 3.0;
    let e_max = q + 2.0 * p * cos(phi);
    let e_min = q + 2.0 * p * cos(phi + 2.0 * PI_F64 / 3.0);
    let e_mid = 3.0 * q - e_max - e_min;
    [e_min, e_mid, e_max]
}

/// `P` of (24) for one joint.
pub fn p_matrix(alpha0: f64, beta0: f64, k10: f64, k20: f64) -> Mat3 {
    [
        [
            0.5 * (4.0 * beta0 + alpha0 * alpha0),
            0.5 * alpha0 * k10,
            -0.5 * alpha0,
        ],
        [
            0.5 * alpha0 * k10,
            0.5 * (2.0 * k20 + k10 * k10),
            -0.5 * k10,
        ],
        [-0.5 * alpha0, -0.5 * k10, 1.0],
    ]
}

/// `B` of (25) for one joint.
pub fn b_matrix(alpha0: f64, beta0: f64, k10: f64, k20: f64) -> Mat3 {
    [
        [k10 * (beta0 + 2.0 * alpha0 * alpha0), 0.0, 0.0],
        [0.0, k10 * (k20 + k10 * k10), -k10 * k10],
        [0.0, -k10 * k10, k10],
    ]
}

/// `Q(ϑ) = A − C(ϑ)` of (26)–(28) for one joint.
pub fn q_matrix(alpha0: f64, beta0: f64, k10: f64, k20: f64, theta: f64) -> Mat3 {
    let h = 0.5 * alpha0;
    let a = [
        [h * (2.0 * beta0 + alpha0 * alpha0), 0.0, -h * alpha0],
        [0.0, h * (2.0 * k20 + 5.0 * k10 * k10), -h * 3.0 * k10],
        [-h * alpha0, -h * 3.0 * k10, h],
    ];
    let c = [
        [-alpha0 * theta, -0.5 * k10 * theta, theta],
        [-0.5 * k10 * theta, 0.0, 0.0],
        [theta, 0.0, 0.0],
    ];
    let mut q = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            q[i][j] = a[i][j] - c[i][j];
        }
    }
    q
}

/// The (A17) lower bound on `k20`; `+∞` when `β0 ≤ 1` (no `k20` satisfies it).
pub fn a17_bound(alpha0: f64, beta0: f64, k10: f64) -> f64 {
    if beta0 <= 1.0 {
        return f64::INFINITY;
    }
    let k2 = k10 * k10;
    (8.0 * k2 * beta0 + 22.0 * k2 + 9.0 * alpha0 * alpha0 * k2) / (4.0 * (beta0 - 1.0))
}

/// Check every condition of Theorem 2 on every joint of `p`; empty when all hold.
pub fn validate_gains(p: &AstSmcEsoParams) -> Findings {
    let mut out = Findings::new();
    let fifth_root4 = powf(5.0, 0.25);
    for i in 0..3 {
        let j = i as u8 + 1;
        let (al, be, k1, k2, a) = (p.alpha0[i], p.beta0[i], p.k10[i], p.k20[i], p.a[i]);
        let f = |condition, value, bound| Finding {
            condition,
            joint: j,
            value,
            bound,
            extra: f64::NAN,
        };
        let bound = a17_bound(al, be, k1);
        if !(k2 > bound) {
            out.push(f(Condition::A17, k2, bound));
        }
        let inv = 1.0 / be;
        if !(a > 0.0 && a < inv && inv < 1.0) {
            out.push(f(Condition::AInvBeta0, a, inv));
        }
        if !(al > fifth_root4) {
            out.push(f(Condition::Alpha0, al, fifth_root4));
        }
        if !(be > 1.0) {
            out.push(f(Condition::Beta0, be, 1.0));
        }
        if !(k1 > 0.0) {
            out.push(f(Condition::K10, k1, 0.0));
        }
        let lp = sym_eigenvalues(&p_matrix(al, be, k1, k2))[0];
        if !(lp > 0.0) {
            out.push(f(Condition::P, lp, 0.0));
        }
        let lb = sym_eigenvalues(&b_matrix(al, be, k1, k2))[0];
        if !(lb > 0.0) {
            out.push(f(Condition::B, lb, 0.0));
        }
        let lq_end = sym_eigenvalues(&q_matrix(al, be, k1, k2, 1.0))[0]
            .min(sym_eigenvalues(&q_matrix(al, be, k1, k2, -1.0))[0]);
        let lq0 = sym_eigenvalues(&q_matrix(al, be, k1, k2, 0.0))[0];
        // Concavity: PD on |ϑ| < 1 ⇔ λmin ≥ 0 at both ends and > 0 inside (ϑ = 0 suffices then).
        if !(lq_end >= 0.0 && lq0 > 0.0) {
            out.push(Finding {
                condition: Condition::Q,
                joint: j,
                value: lq_end,
                bound: 0.0,
                extra: lq0,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{mat_vec, norm_inf};

    #[test]
    fn eigenvalues_match_their_definition() {
        let m = [[4.0, 1.0, -2.0], [1.0, 3.0, 0.5], [-2.0, 0.5, 1.0]];
        let ev = sym_eigenvalues(&m);
        assert!(ev[0] <= ev[1] && ev[1] <= ev[2]);
        // trace and det identities
        assert!((ev.iter().sum::<f64>() - 8.0).abs() < 1e-12);
        assert!((ev[0] * ev[1] * ev[2] - crate::math::det(&m)).abs() < 1e-10);
        // each makes M − λI singular
        for &l in &ev {
            let mut a = m;
            for k in 0..3 {
                a[k][k] -= l;
            }
            assert!(crate::math::det(&a).abs() < 1e-9);
        }
        let _ = mat_vec(&m, &[1.0, 0.0, 0.0]);
        let _ = norm_inf(&ev);
    }

    #[test]
    fn table3_findings_are_a17_q_and_a_on_every_joint() {
        let f = validate_gains(&AstSmcEsoParams::table3());
        for j in 1..=3 {
            assert!(f.has(Condition::A17, j));
            assert!(f.has(Condition::Q, j));
            assert!(f.has(Condition::AInvBeta0, j));
        }
        assert_eq!(f.len(), 9, "{:?}", f);
        // docs/control.md's bounds: 3793, 10537, 365 against k20 = 200
        let b: [f64; 3] = core::array::from_fn(|i| {
            let p = AstSmcEsoParams::table3();
            a17_bound(p.alpha0[i], p.beta0[i], p.k10[i])
        });
        assert!(
            (b[0] - 3793.0).abs() < 1.0
                && (b[1] - 10537.0).abs() < 1.0
                && (b[2] - 365.0).abs() < 1.0,
            "{b:?}"
        );
    }

    #[test]
    fn table6_findings_are_a17_q_everywhere_and_a_on_joint3() {
        let f = validate_gains(&AstSmcEsoParams::table6());
        for j in 1..=3 {
            assert!(f.has(Condition::A17, j));
            assert!(f.has(Condition::Q, j));
        }
        assert!(!f.has(Condition::AInvBeta0, 1) && !f.has(Condition::AInvBeta0, 2));
        assert!(f.has(Condition::AInvBeta0, 3));
        assert_eq!(f.len(), 7);
    }

    #[test]
    fn gains_meeting_a17_and_a_pass_every_condition() {
        // A17 with margin (×2) and a < 1/β0: the certificate holds, so P, B and Q are positive
        // definite too (Q is computed independently from (26)–(28), not inferred from A17).
        let mut p = AstSmcEsoParams::table3();
        p.a = [0.05; 3];
        for i in 0..3 {
            p.k20[i] = 2.0 * a17_bound(p.alpha0[i], p.beta0[i], p.k10[i]);
        }
        let f = validate_gains(&p);
        assert!(f.is_empty(), "{:?}", f);
        // and Q fails again once k20 drops below 2 k10² (its lower-right minor at ϑ = 0)
        p.k20[0] = 1.9 * p.k10[0] * p.k10[0];
        assert!(validate_gains(&p).has(Condition::Q, 1));
    }
}
