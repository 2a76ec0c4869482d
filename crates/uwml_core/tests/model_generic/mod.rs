//! A straightforward, generic rigid-body model of the leg used ONLY to cross-check the closed
//! form in `uwml_core::leg`: D-H chain products from the table of docs/conventions.md (not eq. (1)), COM
//! Jacobians `z_{j−1} × (c − o_{j−1})`, `M = Σ m Jvᵀ Jv + Jωᵀ R I Rᵀ Jω`, and the Christoffel
//! symbols from exact first derivatives of `M` (forward-mode dual numbers). Written for clarity,
//! not speed; shares no code with `leg.rs` except `LegParams`.
#![allow(dead_code)]

use core::ops::{Add, Mul, Neg, Sub};
use uwml_core::leg::LegParams;

/// A scalar the generic model can be evaluated in.
pub trait Scalar:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn c(v: f64) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
}

impl Scalar for f64 {
    fn c(v: f64) -> Self {
        v
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
}

/// Forward-mode dual number carrying the gradient with respect to the three joint angles.
#[derive(Clone, Copy, Debug)]
pub struct Dual {
    pub v: f64,
    pub d: [f64; 3],
}

impl Dual {
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; 3];
        d[k] = 1.0;
        Dual { v, d }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1], self.d[2] + o.d[2]],
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1], self.d[2] - o.d[2]],
        }
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        let mut d = [0.0; 3];
        for k in 0..3 {
            d[k] = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: [-self.d[0], -self.d[1], -self.d[2]],
        }
    }
}
impl Scalar for Dual {
    fn c(v: f64) -> Self {
        Dual { v, d: [0.0; 3] }
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Dual {
            v: s,
            d: [c * self.d[0], c * self.d[1], c * self.d[2]],
        }
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Dual {
            v: c,
            d: [-s * self.d[0], -s * self.d[1], -s * self.d[2]],
        }
    }
}

pub type V<S> = [S; 3];
pub type M<S> = [[S; 3]; 3];

fn zero<S: Scalar>() -> S {
    S::c(0.0)
}
fn vadd<S: Scalar>(a: V<S>, b: V<S>) -> V<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn vsub<S: Scalar>(a: V<S>, b: V<S>) -> V<S> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross<S: Scalar>(a: V<S>, b: V<S>) -> V<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn mv<S: Scalar>(m: &M<S>, v: V<S>) -> V<S> {
    let mut out = [zero(); 3];
    for i in 0..3 {
        out[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
    }
    out
}
fn mm<S: Scalar>(a: &M<S>, b: &M<S>) -> M<S> {
    let mut c = [[zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}
fn tr<S: Scalar>(a: &M<S>) -> M<S> {
    let mut c = [[zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[j][i];
        }
    }
    c
}

/// D-H table of docs/conventions.md: θ offsets (π/2, 0, −π/2), α = (π/2, 0, 0), d = 0, a = lengths.
pub const THETA_OFFSET: [f64; 3] = [
    core::f64::consts::FRAC_PI_2,
    0.0,
    -core::f64::consts::FRAC_PI_2,
];
pub const ALPHA: [f64; 3] = [core::f64::consts::FRAC_PI_2, 0.0, 0.0];

/// Frame poses `(R_0i, o_i)` for i = 0..=3 by chaining standard D-H transforms
/// `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`.
pub fn frames<S: Scalar>(leg: &LegParams, q: V<S>) -> [(M<S>, V<S>); 4] {
    let one = S::c(1.0);
    let mut out = [([[zero(); 3]; 3], [zero(); 3]); 4];
    out[0].0 = [
        [one, zero(), zero()],
        [zero(), one, zero()],
        [zero(), zero(), one],
    ];
    for i in 0..3 {
        let th = q[i] + S::c(THETA_OFFSET[i]);
        let (st, ct) = (th.sin(), th.cos());
        let (sa, ca) = (S::c(ALPHA[i].sin()), S::c(ALPHA[i].cos()));
        let a = S::c(leg.lengths[i]);
        let r: M<S> = [
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [zero(), sa, ca],
        ];
        let p: V<S> = [a * ct, a * st, zero()];
        let (r_prev, o_prev) = out[i];
        out[i + 1] = (mm(&r_prev, &r), vadd(o_prev, mv(&r_prev, p)));
    }
    out
}

/// Foot position (origin of frame {3}) from the chain.
pub fn fk<S: Scalar>(leg: &LegParams, q: V<S>) -> V<S> {
    frames(leg, q)[3].1
}

fn lift(m: &[[f64; 3]; 3]) -> M<f64> {
    *m
}

/// `M(q)` from COM Jacobians.
pub fn mass_matrix<S: Scalar>(leg: &LegParams, q: V<S>) -> M<S> {
    let f = frames(leg, q);
    let mut m = [[zero(); 3]; 3];
    for i in 1..=3 {
        let link = &leg.links[i - 1];
        let (r, o) = f[i];
        let c = vadd(o, mv(&r, link.com.map(S::c)));
        let mut jv = [[zero(); 3]; 3];
        let mut jw = [[zero(); 3]; 3];
        for j in 0..i {
            let (rj, oj) = f[j];
            let z = [rj[0][2], rj[1][2], rj[2][2]];
            let col = cross(z, vsub(c, oj));
            for k in 0..3 {
                jv[k][j] = col[k];
                jw[k][j] = z[k];
            }
        }
        let ib = lift(&link.inertia).map(|row| row.map(S::c));
        let iw = mm(&mm(&r, &ib), &tr(&r));
        let a = mm(&tr(&jv), &jv);
        let b = mm(&mm(&tr(&jw), &iw), &jw);
        let mass = S::c(link.mass);
        for p in 0..3 {
            for k in 0..3 {
                m[p][k] = m[p][k] + mass * a[p][k] + b[p][k];
            }
        }
    }
    m
}

/// Potential energy `V = Σ m g z_c` [J].
pub fn potential<S: Scalar>(leg: &LegParams, q: V<S>) -> S {
    let f = frames(leg, q);
    let mut v = zero();
    for i in 1..=3 {
        let link = &leg.links[i - 1];
        let (r, o) = f[i];
        let c = vadd(o, mv(&r, link.com.map(S::c)));
        v = v + S::c(link.mass * leg.gravity) * c[2];
    }
    v
}

fn duals(q: &[f64; 3]) -> V<Dual> {
    [Dual::var(q[0], 0), Dual::var(q[1], 1), Dual::var(q[2], 2)]
}

/// `∂M/∂q_k` for k = 0..3, exact (dual numbers).
pub fn mass_partials(leg: &LegParams, q: &[f64; 3]) -> [[[f64; 3]; 3]; 3] {
    let m = mass_matrix(leg, duals(q));
    let mut d = [[[0.0; 3]; 3]; 3];
    for k in 0..3 {
        for i in 0..3 {
            for j in 0..3 {
                d[k][i][j] = m[i][j].d[k];
            }
        }
    }
    d
}

/// Christoffel `C_ij = Σ_k ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k`.
pub fn coriolis_matrix(leg: &LegParams, q: &[f64; 3], dq: &[f64; 3]) -> [[f64; 3]; 3] {
    let d = mass_partials(leg, q);
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                c[i][j] += 0.5 * (d[k][i][j] + d[j][i][k] - d[i][j][k]) * dq[k];
            }
        }
    }
    c
}

/// `G = ∂V/∂q`, exact (dual numbers).
pub fn gravity(leg: &LegParams, q: &[f64; 3]) -> [f64; 3] {
    potential(leg, duals(q)).d
}

/// Foot Jacobian `∂p/∂q`, exact (dual numbers).
pub fn jacobian(leg: &LegParams, q: &[f64; 3]) -> [[f64; 3]; 3] {
    let p = fk(leg, duals(q));
    [p[0].d, p[1].d, p[2].d]
}
