//! Small fixed-size linear algebra on plain arrays, and the `no_std` math path.
//!
//! The leg has three joints, so `[f64; 3]` vectors and row-major `[[f64; 3]; 3]` matrices are
//! clearer and faster than a general matrix library here. Transcendental functions come from
//! `libm`, so the core builds without `std`.

/// A 3-vector (joint-space or Cartesian; the unit is the caller's).
pub type Vec3 = [f64; 3];
/// A row-major 3×3 matrix: `m[row][col]`.
pub type Mat3 = [[f64; 3]; 3];

/// The zero 3-vector.
pub const ZERO3: Vec3 = [0.0; 3];
/// The 3×3 identity.
pub const IDENTITY3: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `sin x` (radians), via `libm`.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}
/// `cos x` (radians), via `libm`.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}
/// `(sin x, cos x)` (radians): bit-identical to `libm::sincos` (checked in the tests).
///
/// The joint angles of the leg's dynamics mostly lie in `|x| ≤ π/4`, where `libm::sincos` is
/// just its two minimax kernels (FreeBSD/musl `__sin`, `__cos` with a zero tail). There the
/// same kernels run inline — no call, no caller-saved registers spilled around it, the two
/// polynomials interleaved — and everywhere else (argument reduction, tiny, ±∞, NaN) the libm
/// call does the work.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // High word of |x|, as libm tests it: ≤ 0x3fe921fb is |x| ≲ π/4, < 0x3e46a09e is
    // |x| < 2⁻²⁷·√2 (where libm returns (x, 1) exactly).
    let ix = ((x.to_bits() >> 32) as u32) & 0x7fff_ffff;
    if (0x3e46_a09e..=0x3fe9_21fb).contains(&ix) {
        (kernel_sin(x), kernel_cos(x))
    } else {
        libm::sincos(x)
    }
}

/// libm's `k_sin(x, 0, 0)`: sin on `[−π/4, π/4]`, coefficients and order of operations as
/// FreeBSD's `__kernel_sin` (so the result is the same bits).
// libm's coefficients digit for digit, so they can be checked against its source.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x + v * (S1 + z * r)
}

/// libm's `k_cos(x, 0)`: cos on `[−π/4, π/4]`, as FreeBSD's `__kernel_cos` with a zero tail
/// (`z r − x·0` is `z r` there: `z r > 0` on this interval).
// libm's coefficients digit for digit, so they can be checked against its source.
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * r)
}
/// `√x`, via `libm`.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}
/// `atan2(y, x)` in radians, via `libm`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}
/// `asin x` in radians, via `libm`.
#[inline]
pub fn asin(x: f64) -> f64 {
    libm::asin(x)
}
/// `acos x` in radians, via `libm`.
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}
/// `eˣ`, via `libm`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}
/// `tanh x`, via `libm`.
#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}
/// `|x|`.
#[inline]
pub fn abs(x: f64) -> f64 {
    libm::fabs(x)
}
/// `xʸ`, via `libm`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}
/// `sign(x)` with `sign(0) = 0` (docs/control.md), and `sign(NaN) = 0`.
#[inline]
pub fn sign(x: f64) -> f64 {
    // Branch-free: s(t) of a sliding-mode loop chatters around 0, so a branch on its sign is
    // mispredicted about every other step. Same values as the if/else chain (±0 and NaN → 0).
    ((x > 0.0) as i8 - (x < 0.0) as i8) as f64
}

/// `a + b`.
#[inline]
pub fn add(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
/// `a − b`.
#[inline]
pub fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// `k a`.
#[inline]
pub fn scale(k: f64, a: &Vec3) -> Vec3 {
    [k * a[0], k * a[1], k * a[2]]
}
/// `a + k b` (axpy).
#[inline]
pub fn axpy(a: &Vec3, k: f64, b: &Vec3) -> Vec3 {
    [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]]
}
/// Dot product `a · b`.
#[inline]
pub fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// Cross product `a × b`.
#[inline]
pub fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// Element-wise product `a ∘ b`.
#[inline]
pub fn hadamard(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}
/// ∞-norm `max |aᵢ|`.
#[inline]
pub fn norm_inf(a: &Vec3) -> f64 {
    abs(a[0]).max(abs(a[1])).max(abs(a[2]))
}
/// Euclidean norm `‖a‖₂`.
#[inline]
pub fn norm2(a: &Vec3) -> f64 {
    sqrt(dot(a, a))
}
/// True when every element is finite.
#[inline]
pub fn is_finite3(a: &Vec3) -> bool {
    a[0].is_finite() && a[1].is_finite() && a[2].is_finite()
}

/// `m v`.
#[inline]
pub fn mat_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}
/// `mᵀ v`.
#[inline]
pub fn mat_t_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}
/// `a b`.
#[inline]
pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cij) in row.iter_mut().enumerate() {
            *cij = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}
/// `mᵀ`.
#[inline]
pub fn transpose(m: &Mat3) -> Mat3 {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}
/// `a + b`.
#[inline]
pub fn mat_add(a: &Mat3, b: &Mat3) -> Mat3 {
    [add(&a[0], &b[0]), add(&a[1], &b[1]), add(&a[2], &b[2])]
}
/// `k m`.
#[inline]
pub fn mat_scale(k: f64, m: &Mat3) -> Mat3 {
    [scale(k, &m[0]), scale(k, &m[1]), scale(k, &m[2])]
}
/// ∞-norm of a matrix as used for comparisons (largest absolute element, docs/conventions.md).
#[inline]
pub fn mat_norm_inf(m: &Mat3) -> f64 {
    norm_inf(&m[0]).max(norm_inf(&m[1])).max(norm_inf(&m[2]))
}
/// Determinant.
#[inline]
pub fn det(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}
/// Inverse by the adjugate; `None` when `|det| ≤ 1e-300` or the result is not finite.
#[inline]
pub fn inverse(m: &Mat3) -> Option<Mat3> {
    let d = det(m);
    if !(abs(d) > 1e-300) {
        return None;
    }
    let k = 1.0 / d;
    let inv = [
        [
            k * (m[1][1] * m[2][2] - m[1][2] * m[2][1]),
            k * (m[0][2] * m[2][1] - m[0][1] * m[2][2]),
            k * (m[0][1] * m[1][2] - m[0][2] * m[1][1]),
        ],
        [
            k * (m[1][2] * m[2][0] - m[1][0] * m[2][2]),
            k * (m[0][0] * m[2][2] - m[0][2] * m[2][0]),
            k * (m[0][2] * m[1][0] - m[0][0] * m[1][2]),
        ],
        [
            k * (m[1][0] * m[2][1] - m[1][1] * m[2][0]),
            k * (m[0][1] * m[2][0] - m[0][0] * m[2][1]),
            k * (m[0][0] * m[1][1] - m[0][1] * m[1][0]),
        ],
    ];
    if inv.iter().all(is_finite3) {
        Some(inv)
    } else {
        None
    }
}
/// Solve `m x = b` for a symmetric positive definite `m` by Cholesky (`m = R Rᵀ`).
/// `None` when `m` is not positive definite (a pivot ≤ 0 or not finite).
#[inline]
pub fn solve_spd(m: &Mat3, b: &Vec3) -> Option<Vec3> {
    let l00 = m[0][0];
    if !(l00 > 0.0) {
        return None;
    }
    let l00 = sqrt(l00);
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let d1 = m[1][1] - l10 * l10;
    if !(d1 > 0.0) {
        return None;
    }
    let l11 = sqrt(d1);
    let l21 = (m[2][1] - l20 * l10) / l11;
    let d2 = m[2][2] - l20 * l20 - l21 * l21;
    if !(d2 > 0.0) {
        return None;
    }
    let l22 = sqrt(d2);
    // forward: L y = b
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    // backward: Lᵀ x = y
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    let x = [x0, x1, x2];
    if is_finite3(&x) {
        Some(x)
    } else {
        None
    }
}

/// Solve `m x = b` for a symmetric positive definite `m` by the adjugate (Cramer's rule), using
/// only the upper triangle of `m`. `None` when `m` is not positive definite (Sylvester: a leading
/// principal minor ≤ 0 or not finite) or the result is not finite.
///
/// Same answer as [`solve_spd`] to rounding (a few ulps for the leg's well-conditioned inertia),
/// but one division instead of Cholesky's chain of three square roots and six dependent
/// divisions, so the latency is a fraction: this is the solve on the controllers' and the
/// plant's hot paths.
#[inline]
pub fn solve_spd_adj(m: &Mat3, b: &Vec3) -> Option<Vec3> {
    let (m00, m01, m02) = (m[0][0], m[0][1], m[0][2]);
    let (m11, m12, m22) = (m[1][1], m[1][2], m[2][2]);
    // Cofactors of the symmetric matrix (the adjugate is symmetric too).
    let c00 = m11 * m22 - m12 * m12;
    let c01 = m02 * m12 - m01 * m22;
    let c02 = m01 * m12 - m02 * m11;
    let c11 = m00 * m22 - m02 * m02;
    let c12 = m01 * m02 - m00 * m12;
    let c22 = m00 * m11 - m01 * m01;
    let d = m00 * c00 + m01 * c01 + m02 * c02;
    if !(m00 > 0.0 && c22 > 0.0 && d > 0.0) {
        return None;
    }
    let k = 1.0 / d;
    let x = [
        k * (c00 * b[0] + c01 * b[1] + c02 * b[2]),
        k * (c01 * b[0] + c11 * b[1] + c12 * b[2]),
        k * (c02 * b[0] + c12 * b[1] + c22 * b[2]),
    ];
    if is_finite3(&x) {
        Some(x)
    } else {
        None
    }
}

/// `R` for a rotation of angle `theta` \[rad\] about z.
#[inline]
pub fn rot_z(theta: f64) -> Mat3 {
    let (s, c) = sin_cos(theta);
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_cholesky_agree() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let b = [1.0, -2.0, 0.5];
        let x1 = mat_vec(&inverse(&m).unwrap(), &b);
        let x2 = solve_spd(&m, &b).unwrap();
        for i in 0..3 {
            assert!((x1[i] - x2[i]).abs() < 1e-14);
        }
        let r = mat_vec(&m, &x2);
        assert!(norm_inf(&sub(&r, &b)) < 1e-14);
    }

    #[test]
    fn adjugate_solve_agrees_with_cholesky() {
        let ms = [
            [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]],
            // the leg's inertia at the reference state of docs/conventions.md
            crate::leg::LegParams::paper().mass_matrix(&[0.294, 0.158, -0.105]),
            [[1e-3, 0.0, 0.0], [0.0, 1e3, 1.0], [0.0, 1.0, 2.0]],
        ];
        for m in &ms {
            for b in [[1.0, -2.0, 0.5], [150.0, -3.0, 1e-3], [0.0; 3]] {
                let x1 = solve_spd(m, &b).unwrap();
                let x2 = solve_spd_adj(m, &b).unwrap();
                for i in 0..3 {
                    assert!((x1[i] - x2[i]).abs() <= 1e-13 * norm_inf(&x1).max(1e-300));
                }
            }
        }
        let indefinite = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(solve_spd_adj(&indefinite, &[1.0; 3]).is_none());
        let negative = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]; // det > 0
        assert!(solve_spd_adj(&negative, &[1.0; 3]).is_none());
        assert!(solve_spd_adj(&[[f64::NAN; 3]; 3], &[1.0; 3]).is_none());
        assert!(solve_spd_adj(&IDENTITY3, &[f64::INFINITY, 0.0, 0.0]).is_none());
    }

    #[test]
    fn cholesky_rejects_indefinite() {
        let m = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(solve_spd(&m, &[1.0, 1.0, 1.0]).is_none());
        assert!(solve_spd(&[[f64::NAN; 3]; 3], &[1.0; 3]).is_none());
    }

    #[test]
    fn sin_cos_is_bit_identical_to_libm() {
        let check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (ls.to_bits(), lc.to_bits()),
                "x = {x:e}"
            );
        };
        // A dense sweep over ±1 rad (the inline range and both sides of its ends) ...
        for k in -200_000..=200_000 {
            check(k as f64 * 5e-6);
        }
        // ... every float next to the range's ends ...
        for &e in &[core::f64::consts::FRAC_PI_4, 2f64.powi(-27) * 2f64.sqrt()] {
            let mut x = e;
            for _ in 0..64 {
                x = f64::from_bits(x.to_bits() - 1);
            }
            for _ in 0..128 {
                check(x);
                check(-x);
                x = f64::from_bits(x.to_bits() + 1);
            }
        }
        // ... and what libm alone handles: large, tiny, zero, subnormal, ±∞, NaN.
        for x in [
            1e6,
            -3.0,
            4.0,
            1e300,
            1e-300,
            5e-324,
            0.0,
            -0.0,
            1e-9,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            check(x);
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn sign_of_zero_is_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(f64::NAN), 0.0);
        assert_eq!(sign(-2.0), -1.0);
    }
}
