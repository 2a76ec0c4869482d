//! Kinematics of the leg: forward and inverse kinematics (eqs. 1, 2), the foot Jacobian and
//! its derivative, link poses and point Jacobians (docs/conventions.md).

use super::{IkError, LegParams};
use crate::math::{self, Mat3, Vec3};

/// Tolerance on `|sin q3|` beyond 1 accepted as rounding (targets built by FK at |q3| = π/2).
const REACH_ROUNDING: f64 = 1e-12;
/// Smallest |det J| [m³] for which joint rates are computed from foot rates.
pub(crate) const DET_MIN: f64 = 1e-12;

impl LegParams {
    /// Forward kinematics, eq. (1): the foot (origin of frame {3}) in the base frame \[m\].
    /// `x = −s1 r, y = c1 r, z = L2 s2 − L3 c23, r = L1 + L2 c2 + L3 s23`.
    pub fn fk(&self, q: &Vec3) -> Vec3 {
        let [l1, l2, l3] = self.lengths;
        let (s1, c1) = math::sin_cos(q[0]);
        let (s2, c2) = math::sin_cos(q[1]);
        let (s23, c23) = math::sin_cos(q[1] + q[2]);
        let r = l1 + l2 * c2 + l3 * s23;
        [-s1 * r, c1 * r, l2 * s2 - l3 * c23]
    }

    /// Inverse kinematics, eq. (2), on the valid branch of docs/conventions.md (r > 0, |q3| ≤ π/2,
    /// 0 ≤ q2 + φ ≤ π) \[rad\]. Uses `r = −x s1 + y c1` instead of the paper's `y/c1` (no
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
    /// `p̈ = J q̈ + J̇ q̇` (used by docs/scenarios.md, `q̈ = J⁻¹(p̈ − J̇ q̇)`).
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
    /// (`i > 3` is treated as 3). Frame {i} sits at the distal end of link i (docs/conventions.md).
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
    /// coordinates `r` \[m\] in that frame: its base-frame position \[m\] and its linear Jacobian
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
}
