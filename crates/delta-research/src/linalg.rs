//! Closed-form 3×3 linear algebra for the grid sweeps, where nalgebra's
//! iterative SVD dominated the cost of a design evaluation. Offline.

use delta_core::nalgebra::{Matrix3, Vector3};

/// Eigenvalues of a symmetric 3×3 matrix, descending, in closed form
/// (the trigonometric solution of the characteristic cubic, O. K. Smith,
/// "Eigenvalues of a symmetric 3×3 matrix", CACM 4(4), 1961). Accurate to a
/// few ε of the largest eigenvalue, except near a double eigenvalue, where
/// acos loses half the digits (relative error up to about √ε = 1.5e-8).
pub fn symmetric_eigenvalues(a: &Matrix3<f64>) -> Vector3<f64> {
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    if !(p2 > 0.0) {
        // A multiple of the identity (or NaN, which propagates).
        return Vector3::new(a[(0, 0)], a[(1, 1)], a[(2, 2)]).map(|v| v + 0.0 * p2);
    }
    let p = (p2 / 6.0).sqrt();
    let b = (a - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    Vector3::new(e1, 3.0 * q - e1 - e3, e3)
}

/// Singular values of a 3×3 matrix, descending: σ_1, σ_2 the square roots
/// of the two largest eigenvalues of MᵀM ([`symmetric_eigenvalues`]) and
/// σ_3 = |det M| / (σ_1 σ_2). Taking σ_3 from the eigenvalue too would lose
/// half the digits (its error would be about √ε·σ_1); from the determinant
/// it keeps a relative error of a few ε·σ_1/σ_2 (plus the √ε of
/// [`symmetric_eigenvalues`] near coinciding singular values).
pub fn singular_values(m: &Matrix3<f64>) -> Vector3<f64> {
    // √ of a non-negative eigenvalue; rounding may leave it slightly below 0; NaN stays.
    let root = |e: f64| {
        if e > 0.0 {
            e.sqrt()
        } else if e.is_nan() {
            e
        } else {
            0.0
        }
    };
    let e = symmetric_eigenvalues(&(m.transpose() * m));
    let (s1, s2) = (root(e[0]), root(e[1]));
    let s3 = if s1 * s2 > 0.0 {
        (m.determinant().abs() / (s1 * s2)).min(s2)
    } else {
        root(e[2])
    };
    Vector3::new(s1, s2, s3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn agrees_with_nalgebra_svd(v in proptest::collection::vec(-1.0f64..1.0, 9)) {
            let m = Matrix3::from_row_slice(&v);
            let ours = singular_values(&m);
            let theirs = delta_core::jacobian::singular_values(&m);
            let scale = theirs[0].max(1e-300);
            for i in 0..3 {
                prop_assert!((ours[i] - theirs[i]).abs() <= 1e-7 * scale, "{ours:?} vs {theirs:?}");
            }
            prop_assert!(ours[0] >= ours[1] && ours[1] >= ours[2]);
        }
    }

    #[test]
    fn special_cases() {
        assert_eq!(
            singular_values(&(Matrix3::identity() * 2.0)),
            Vector3::new(2.0, 2.0, 2.0)
        );
        let d = Matrix3::from_diagonal(&Vector3::new(3.0, -1.0, 0.0));
        let s = singular_values(&d);
        assert!((s - Vector3::new(3.0, 1.0, 0.0)).norm() < 1e-12, "{s:?}");
        assert!(singular_values(&Matrix3::from_element(f64::NAN))[0].is_nan());
    }
}
