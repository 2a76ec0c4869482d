//! The hydrodynamic terms τw and MA: Morison strip model integrated along each link.

use super::*;
use crate::math::{self, Mat3, Vec3, ZERO3};

/// The quadrature used along each link for the Morison integrals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quadrature {
    /// 8-point Gauss–Legendre per link (default): exact for buoyancy and MA (polynomial of degree
    /// ≤ 2 in r) and for link 2's drag (∝ r³), within 1 % of fine strips for link 3's drag.
    GaussLegendre8,
    /// `n` equal midpoint strips per link (`n ≥ 1`; 0 is treated as 1), for convergence checks.
    Strips(u16),
}

/// Nodes of the 8-point Gauss–Legendre rule on [−1, 1] (Abramowitz & Stegun, Table 25.4;
/// the published digits are kept).
#[allow(clippy::excessive_precision)]
const GL8_X: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329_0,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329_0,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
/// Weights of the 8-point Gauss–Legendre rule (sum 2).
#[allow(clippy::excessive_precision)]
const GL8_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362_0,
    0.362_683_783_378_362_0,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// The hydrodynamic generalised forces on the leg at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroTerms {
    /// Drag part of τw [N·m] (opposes motion).
    pub drag: Vec3,
    /// Buoyancy part of τw [N·m].
    pub buoyancy: Vec3,
    /// Added-mass matrix MA(q) [kg·m²], symmetric positive semi-definite; the added-mass part of
    /// τw is `−MA q̈`.
    pub added_mass: Mat3,
}

/// The DH frames {0}…{3} of the leg (docs/conventions.md): rotation `R_0i` and origin `o_i` \[m\].
///
/// Computed here from the standard distal DH table (θ1 = q1 + π/2, θ2 = q2, θ3 = q3 − π/2,
/// a = (0, a2, a3), α = (π/2, 0, 0)) so that the hydrodynamics only needs the link lengths; a
/// test checks it against the leg model's kinematics.
pub fn link_frames(q: &Vec3, a2: f64, a3: f64) -> [(Mat3, Vec3); 4] {
    let theta = [
        q[0] + core::f64::consts::FRAC_PI_2,
        q[1],
        q[2] - core::f64::consts::FRAC_PI_2,
    ];
    let a = [0.0, a2, a3];
    // (sin α, cos α) for α = (π/2, 0, 0), exact.
    let sa = [1.0, 0.0, 0.0];
    let ca = [0.0, 1.0, 1.0];
    let mut frames = [(crate::math::IDENTITY3, ZERO3); 4];
    for i in 0..3 {
        let (st, ct) = math::sin_cos(theta[i]);
        // A_i = Rz(θ) Tx(a) Rx(α).
        let rot: Mat3 = [
            [ct, -st * ca[i], st * sa[i]],
            [st, ct * ca[i], -ct * sa[i]],
            [0.0, sa[i], ca[i]],
        ];
        let d: Vec3 = [a[i] * ct, a[i] * st, 0.0];
        let (r_prev, o_prev) = frames[i];
        let r = math::mat_mul(&r_prev, &rot);
        let o = math::add(&o_prev, &math::mat_vec(&r_prev, &d));
        frames[i + 1] = (r, o);
    }
    frames
}

/// Position and linear-velocity Jacobian of the point at `x` \[m\] along the x-axis of frame {link}
/// (`link` ∈ 1..=3), from precomputed `frames`: `Jv[:, j] = z_{j−1} × (p − o_{j−1})` for j ≤ link.
#[inline]
pub fn point_on_link(frames: &[(Mat3, Vec3); 4], link: usize, x: f64) -> (Vec3, Mat3) {
    let (r, o) = frames[link];
    let p = [o[0] + x * r[0][0], o[1] + x * r[1][0], o[2] + x * r[2][0]];
    let mut jv = [[0.0; 3]; 3];
    for j in 0..link {
        let (rj, oj) = frames[j];
        let z = [rj[0][2], rj[1][2], rj[2][2]];
        let c = math::cross(&z, &math::sub(&p, &oj));
        jv[0][j] = c[0];
        jv[1][j] = c[1];
        jv[2][j] = c[2];
    }
    (p, jv)
}

/// One link's Morison integrands in the plane of links 2–3, as affine functions of the
/// distance ξ ∈ [0, a] from the link's proximal joint (see [`hydro_terms`]).
#[derive(Clone, Copy)]
struct PlanarLink {
    /// Length a [m].
    len: f64,
    /// Horizontal distance of the point from the joint-1 axis, `px = px0 + px1 ξ` [m].
    px0: f64,
    px1: f64,
    /// Joint-2 lever `g1 = e·p = g10 + ξ` [m] (the joint-3 lever is `g2 = ξ` on link 3, 0 on link 2).
    g10: f64,
    /// 1 on link 3 (joint 3 moves it), 0 on link 2.
    has_joint3: f64,
    /// ρw g A [N/m], ρw CA A [kg/m], −½ ρw CD D [kg/m²] of the link's cylinder.
    buoy_k: f64,
    am_k: f64,
    drag_k: f64,
}

impl PlanarLink {
    /// Drag sums `Σ w ‖vn‖ (px² q̇1, g1 u, g2 u)` over the nodes `(ξ, w)` (without `drag_k`).
    #[inline]
    fn drag_sums(&self, dq: &Vec3, nodes: impl Iterator<Item = (f64, f64)>) -> Vec3 {
        let mut t = ZERO3;
        for (xi, w) in nodes {
            let px = self.px0 + self.px1 * xi;
            let g1 = self.g10 + xi;
            let g2 = self.has_joint3 * xi;
            // In-plane normal speed u and out-of-plane speed px q̇1 (the normal velocity's two
            // components in the basis (ẑ1 × e, ẑ1)).
            let u = g1 * dq[1] + g2 * dq[2];
            let wz = px * dq[0];
            let c = w * math::sqrt(u * u + wz * wz);
            t[0] += c * px * wz;
            t[1] += c * g1 * u;
            t[2] += c * g2 * u;
        }
        t
    }
}

/// `∫₀ᵃ (α + βξ)(γ + δξ) dξ` from the moments a, a²/2, a³/3.
#[inline]
fn int_lin2(m: &[f64; 3], alpha: f64, beta: f64, gamma: f64, delta: f64) -> f64 {
    alpha * gamma * m[0] + (alpha * delta + beta * gamma) * m[1] + beta * delta * m[2]
}

/// Evaluate the Morison integrals (drag, buoyancy, added-mass matrix) at `(q, dq)`
/// (docs/disturbances.md "Hydrodynamics τw"; τw enters eq. (3) as −τw). Units: `q` \[rad\], `dq`
/// [rad/s]; drag and buoyancy [N·m], added mass [kg·m²].
///
/// The per-node sum of the chosen rule, rearranged (see `docs/disturbances.md`): in frame {1}
/// links 2–3 lie in the x₁y₁ plane, joints 2–3 turn about ẑ₁ and joint 1 about ŷ₁ (the vertical,
/// which is also the buoyancy direction). At the point p = o + ξ e of a link (ξ from its proximal
/// joint, e its axis) the point-Jacobian columns projected normal to e are `−px ẑ₁` (joint 1),
/// `g1 ẑ₁ × e` (joint 2, `g1 = e·p`) and `g2 ẑ₁ × e` (joint 3, `g2 = ξ` on link 3), where
/// `px`, `g1`, `g2` are affine in ξ. Hence:
/// - buoyancy `τj = ρw g A ∫ (p − o_{j−1})ₓ dξ` and added mass
///   `MA = ρw CA A ∫ diag-block(px², [g1², g1 g2; g1 g2, g2²]) dξ` are integrals of polynomials
///   of degree ≤ 2 — closed form, and the 8-point Gauss–Legendre sum equals them exactly
///   (rounding aside); MA couples joint 1 to neither joint 2 nor 3;
/// - drag `τ = −½ ρw CD D Σ w ‖vn‖ (px² q̇1, g1 u, g2 u)` with `u = g1 q̇2 + g2 q̇3` and
///   `‖vn‖ = √(u² + (px q̇1)²)`: on link 2 every factor is ∝ ξ, so its integrand is
///   `ξ³ × const` (closed form, exact for GL8); link 3 keeps the 8 nodes.
///
/// `Quadrature::Strips(n)` evaluates every term at its n midpoints the same way. The tests check
/// both rules against the plain per-node 3-D evaluation (`link_frames`, `point_on_link`) to
/// 1e-12 relative. Only the terms selected in `terms` are computed (the others are zero).
/// Independent of q1 (a rotation about the vertical). Allocation-free; finite for finite inputs.
pub fn hydro_terms(
    hp: &HydroParams,
    q: &Vec3,
    dq: &Vec3,
    quad: Quadrature,
    terms: Terms,
) -> HydroTerms {
    let mut out = HydroTerms {
        drag: ZERO3,
        buoyancy: ZERO3,
        added_mass: [[0.0; 3]; 3],
    };
    if !terms.any_hydro() {
        return out;
    }
    let (s2, c2) = math::sin_cos(q[1]);
    let (s3, c3) = math::sin_cos(q[2]);
    // θ2 = q2, θ3 = q3 − π/2 (docs/conventions.md): e2 = (cos q2, sin q2), e3 = (sin(q2+q3), −cos(q2+q3))
    // in frame {1}, and e3·e2 = sin q3.
    let s23 = s2 * c3 + c2 * s3;
    let (a2, a3) = (hp.length_m[0], hp.length_m[1]);
    let link = |l: usize| {
        let dia = hp.diameter_m[l];
        let area = core::f64::consts::PI * dia * dia / 4.0;
        let (len, px0, px1, g10, has_joint3) = if l == 0 {
            (a2, 0.0, c2, 0.0, 0.0)
        } else {
            (a3, a2 * c2, s23, a2 * s3, 1.0)
        };
        PlanarLink {
            len,
            px0,
            px1,
            g10,
            has_joint3,
            buoy_k: hp.rho_w * hp.g * area,
            am_k: hp.rho_w * hp.ca * area,
            drag_k: -0.5 * hp.rho_w * hp.cd * dia,
        }
    };
    let links = [link(0), link(1)];
    match quad {
        Quadrature::GaussLegendre8 => {
            let [l2, l3] = &links;
            // ∫₀ᵃ ξᵏ dξ, k = 0, 1, 2, of each link.
            let m2 = [a2, a2 * a2 / 2.0, a2 * a2 * a2 / 3.0];
            let m3 = [a3, a3 * a3 / 2.0, a3 * a3 * a3 / 3.0];
            if terms.buoyancy {
                // τ2 = F ∫ px over both links; τ3 = F ∫ (p − o2)ₓ = F s23 ∫ ξ over link 3.
                out.buoyancy[1] =
                    l2.buoy_k * (l2.px1 * m2[1]) + l3.buoy_k * (l3.px0 * m3[0] + l3.px1 * m3[1]);
                out.buoyancy[2] = l3.buoy_k * (l3.px1 * m3[1]);
            }
            if terms.added_mass {
                // Link 2: px = c2 ξ, g1 = ξ; link 3: px, g1 = g10 + ξ, g2 = ξ.
                let ma = &mut out.added_mass;
                ma[0][0] = l2.am_k * (l2.px1 * l2.px1 * m2[2])
                    + l3.am_k * int_lin2(&m3, l3.px0, l3.px1, l3.px0, l3.px1);
                ma[1][1] = l2.am_k * m2[2] + l3.am_k * int_lin2(&m3, l3.g10, 1.0, l3.g10, 1.0);
                ma[1][2] = l3.am_k * (l3.g10 * m3[1] + m3[2]);
                ma[2][1] = ma[1][2];
                ma[2][2] = l3.am_k * m3[2];
            }
            if terms.drag {
                // Link 2: px = c2 ξ, g1 = ξ, u = ξ q̇2, so ‖vn‖ = ξ V and the integrand is
                // ξ³ × const: ∫ = a⁴/4 (GL8 is exact for it).
                let v = math::sqrt(dq[1] * dq[1] + (c2 * dq[0]) * (c2 * dq[0]));
                let i3 = l2.drag_k * v * (a2 * a2) * (a2 * a2) / 4.0;
                // Link 3: the 8 nodes.
                let half = 0.5 * a3;
                let nodes = (0..8).map(|i| (half + half * GL8_X[i], half * GL8_W[i]));
                let t3 = l3.drag_sums(dq, nodes);
                out.drag = [
                    i3 * (c2 * c2) * dq[0] + l3.drag_k * t3[0],
                    i3 * dq[1] + l3.drag_k * t3[1],
                    l3.drag_k * t3[2],
                ];
            }
        }
        Quadrature::Strips(n) => {
            let n = n.max(1);
            for k in &links {
                let h = k.len / n as f64;
                let nodes = (0..n).map(|i| ((i as f64 + 0.5) * h, h));
                let j3 = k.has_joint3;
                for (xi, w) in nodes.clone() {
                    let px = k.px0 + k.px1 * xi;
                    let g1 = k.g10 + xi;
                    let g2 = j3 * xi;
                    if terms.buoyancy {
                        out.buoyancy[1] += k.buoy_k * w * px;
                        out.buoyancy[2] += k.buoy_k * w * j3 * k.px1 * xi;
                    }
                    if terms.added_mass {
                        out.added_mass[0][0] += k.am_k * w * px * px;
                        out.added_mass[1][1] += k.am_k * w * g1 * g1;
                        out.added_mass[1][2] += k.am_k * w * g1 * g2;
                        out.added_mass[2][1] += k.am_k * w * g1 * g2;
                        out.added_mass[2][2] += k.am_k * w * g2 * g2;
                    }
                }
                if terms.drag {
                    out.drag = math::axpy(&out.drag, k.drag_k, &k.drag_sums(dq, nodes));
                }
            }
        }
    }
    out
}
