//! Closed-form 3×3 linear algebra for the control tick: the inverse of a
//! matrix given by its rows (adjugate over determinant) and the solve of a
//! symmetric positive-definite system (LDLᵀ). Straight-line code, no
//! pivoting loops: a few dozen multiplications and one or three divisions,
//! against the generic LU's loops and pivot searches.

use nalgebra::{Matrix3, Vector3};

use crate::Real;

/// The inverse of the matrix whose rows are `r0`, `r1`, `r2`:
/// columns (r1 × r2, r2 × r0, r0 × r1) / det with det = r0 · (r1 × r2).
/// `None` unless |det| > `rel_tol` · |r0| |r1| |r2| (Hadamard's bound on
/// |det|; compared squared, without square roots) and the inverse is
/// finite. Control tick.
///
/// ```
/// use delta_core::mat3::inverse_of_rows;
/// use delta_core::nalgebra::{Matrix3, Vector3};
///
/// let r = [Vector3::new(2.0, 0.0, 1.0), Vector3::new(0.0, 1.0, 0.0), Vector3::new(1.0, 0.0, 3.0)];
/// let inv = inverse_of_rows(&r, 1e-12).unwrap();
/// let m = Matrix3::from_rows(&[r[0].transpose(), r[1].transpose(), r[2].transpose()]);
/// assert!((m * inv - Matrix3::identity()).norm() < 1e-15);
/// ```
pub fn inverse_of_rows<T: Real>(rows: &[Vector3<T>; 3], rel_tol: T) -> Option<Matrix3<T>> {
    let [r0, r1, r2] = rows;
    let c0 = r1.cross(r2);
    let c1 = r2.cross(r0);
    let c2 = r0.cross(r1);
    let det = r0.dot(&c0);
    let bound2 = r0.norm_squared() * r1.norm_squared() * r2.norm_squared();
    if !(det * det > rel_tol * rel_tol * bound2) {
        return None;
    }
    let inv_det = T::one() / det;
    let inv = Matrix3::from_columns(&[c0 * inv_det, c1 * inv_det, c2 * inv_det]);
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

/// Solves M a = b for a symmetric positive-definite `m` (only its lower
/// triangle is read) by the closed-form LDLᵀ factorisation. `None` when a
/// pivot is not positive (not positive definite, or NaN). Control tick.
///
/// ```
/// use delta_core::mat3::solve_spd;
/// use delta_core::nalgebra::{Matrix3, Vector3};
///
/// let m = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
/// let b = Vector3::new(1.0, -2.0, 0.5);
/// let a = solve_spd(&m, &b).unwrap();
/// assert!((m * a - b).norm() < 1e-15);
/// assert!(solve_spd(&(-m), &b).is_none());
/// ```
pub fn solve_spd<T: Real>(m: &Matrix3<T>, b: &Vector3<T>) -> Option<Vector3<T>> {
    let zero = T::zero();
    let d0 = m[(0, 0)];
    if !(d0 > zero) {
        return None;
    }
    let l10 = m[(1, 0)] / d0;
    let l20 = m[(2, 0)] / d0;
    let d1 = m[(1, 1)] - l10 * m[(1, 0)];
    if !(d1 > zero) {
        return None;
    }
    let l21 = (m[(2, 1)] - l20 * m[(1, 0)]) / d1;
    let d2 = m[(2, 2)] - l20 * m[(2, 0)] - l21 * l21 * d1;
    if !(d2 > zero) {
        return None;
    }
    // L y = b, D z = y, Lᵀ a = z.
    let y0 = b[0];
    let y1 = b[1] - l10 * y0;
    let y2 = b[2] - l20 * y0 - l21 * y1;
    let a2 = y2 / d2;
    let a1 = y1 / d1 - l21 * a2;
    let a0 = y0 / d0 - l10 * a1 - l20 * a2;
    let a = Vector3::new(a0, a1, a2);
    a.iter().all(|v| v.is_finite()).then_some(a)
}

/// The smallest eigenvalue of the symmetric 3×3 matrix `m` (its upper
/// triangle is read), in closed form (Smith, "Eigenvalues of a symmetric
/// 3 × 3 matrix", Comm. ACM 4(4), 1961): with q = tr m/3,
/// p = √(‖m − qI‖²_F/6) and r = det((m − qI)/p)/2, the eigenvalues are
/// q + 2p cos(φ + 2πk/3), φ = acos(r)/3; the smallest is k = 1. No
/// iteration (nalgebra's symmetric eigensolver is 3 KiB of code on the
/// MCU); cosines in the scalar's precision ([`crate::trig`]). Accurate to
/// a few ε of ‖m‖ for distinct eigenvalues and to about √ε near a repeated
/// one (acos near ±1): 1.5·10⁻⁸ relative in f64, 3.5·10⁻⁴ in f32. NaN for
/// a non-finite input. Offline (the specifications record).
///
/// ```
/// use delta_core::mat3::min_eigenvalue_symmetric;
/// use delta_core::nalgebra::Matrix3;
///
/// let m = Matrix3::<f64>::new(4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0);
/// let reference = m.symmetric_eigenvalues().min();
/// assert!((min_eigenvalue_symmetric(&m) - reference).abs() < 1e-12);
/// ```
pub fn min_eigenvalue_symmetric<T: Real>(m: &Matrix3<T>) -> T {
    let (a00, a11, a22) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let (a01, a02, a12) = (m[(0, 1)], m[(0, 2)], m[(1, 2)]);
    let off = a01 * a01 + a02 * a02 + a12 * a12;
    let three = T::one() + T::one() + T::one();
    let q = (a00 + a11 + a22) / three;
    let (d0, d1, d2) = (a00 - q, a11 - q, a22 - q);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + (off + off);
    if p2 == T::zero() {
        // A multiple of the identity (p2 is NaN for a non-finite input).
        return q;
    }
    let six = three + three;
    let p = (p2 / six).sqrt_rn();
    let (b00, b11, b22) = (d0 / p, d1 / p, d2 / p);
    let (b01, b02, b12) = (a01 / p, a02 / p, a12 / p);
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02);
    let half = T::one() / (T::one() + T::one());
    let r = (det * half).max(-T::one()).min(T::one());
    let phi = r.acos() / three;
    let two_pi_3 = T::two_pi() / three;
    let (_, c) = crate::trig::sin_cos(phi + two_pi_3);
    q + (p + p) * c
}
