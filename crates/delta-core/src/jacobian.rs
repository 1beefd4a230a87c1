//! Jacobians, singularity measures, isotropy, and velocity/acceleration
//! kinematics of the Delta (dissertation sections 3.6, 3.7 and 3.9).
//!
//! The closure R_i = |P_i − O_i2|² − a_2² = 0 of (3.4.13) differentiated in time
//! gives J_q q̇ + J_x ẋ = 0 (the printed (3.6.1) has a sign typo, see ERRATA),
//! hence ẋ = J q̇ with J = −J_x⁻¹ J_q (3.6.8). Everything here is
//! allocation-free (fixed 3×3 matrices) and may run in the control tick.

use crate::Real;
use nalgebra::{Matrix3, Vector3};

use crate::error::KinematicsError;
use crate::geometry::{from_leg_frame, Geometry, LEGS};
use crate::leg::{
    elbow_derivative_sc, elbow_second_derivative_sc, rod_vectors, sines_and_cosines, sphere_centre,
    sphere_centre_sc, sphere_centres,
};
use crate::mat3::inverse_of_rows;
use crate::real;
use crate::trig::sin_cos;

/// J_x (3.6.3), (3.6.14)-(3.6.23): row i is ∂R_i/∂x = 2 (x − c_i)ᵀ, m.
pub fn jacobian_x<T: Real>(g: &Geometry<T>, x: &Vector3<T>, theta: &Vector3<T>) -> Matrix3<T> {
    let mut jx = Matrix3::zeros();
    for leg in 0..LEGS {
        let u = x - sphere_centre(g, leg, theta[leg]);
        jx.set_row(leg, &(u.transpose() * real::<T>(2.0)));
    }
    jx
}

/// J_q (3.6.2), (3.6.10)-(3.6.13): diagonal, ∂R_i/∂θ_i1 = −2 (x − c_i)·∂O_i2/∂θ_i1, m².
pub fn jacobian_q<T: Real>(g: &Geometry<T>, x: &Vector3<T>, theta: &Vector3<T>) -> Matrix3<T> {
    let mut jq = Matrix3::zeros();
    for leg in 0..LEGS {
        let (s, c) = sin_cos(theta[leg]);
        let u = x - sphere_centre_sc(g, leg, s, c);
        jq[(leg, leg)] = -real::<T>(2.0) * u.dot(&elbow_derivative_sc(g, leg, s, c));
    }
    jq
}

/// The Jacobian J = −J_x⁻¹ J_q (3.6.8), m/rad, so that ẋ = J q̇ (3.6.9).
/// `Singular` when det J_x vanishes (parallel singularity). Control tick.
///
/// ```
/// use delta_core::jacobian::jacobian;
/// use delta_core::kinematics::{forward_kinematics, inverse_kinematics};
/// use delta_core::nalgebra::Vector3;
/// use delta_core::Geometry;
///
/// let g = Geometry::<f64>::default();
/// let x = Vector3::new(0.0, 0.0, 0.091);
/// let theta = inverse_kinematics(&g, &x).unwrap();
/// let j = jacobian(&g, &x, &theta).unwrap();
/// // ẋ = J θ̇ matches a finite difference of the forward kinematics.
/// let dq = Vector3::new(1e-7, -2e-7, 0.5e-7);
/// let dx = forward_kinematics(&g, &(theta + dq)).unwrap() - x;
/// assert!((j * dq - dx).norm() < 1e-12);
/// ```
pub fn jacobian<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
) -> Result<Matrix3<T>, KinematicsError> {
    let (s, c) = sines_and_cosines(theta);
    let rods = rod_vectors(x, &sphere_centres(g, &s, &c));
    Ok(jacobian_of_rods(g, &rods, &s, &c)?.0)
}

/// J (3.6.8) and U⁻¹ from the rod vectors u_i and the sines and cosines of
/// the actuated angles. With J_x = 2U (rows u_iᵀ) and J_q = −2 diag(u_i·∂O_i2/∂θ_i1),
/// J = U⁻¹ diag(u_i·∂O_i2/∂θ_i1); U⁻¹ in closed form (adjugate), which also
/// gives the acceleration kinematics ([`crate::configuration::Configuration`]).
/// `Singular` when |det U| ≤ 10⁻⁹ |u_1||u_2||u_3| (det J_x = 8 det U).
/// Control tick.
pub fn jacobian_of_rods<T: Real>(
    g: &Geometry<T>,
    rods: &[Vector3<T>; LEGS],
    sin_theta: &Vector3<T>,
    cos_theta: &Vector3<T>,
) -> Result<(Matrix3<T>, Matrix3<T>), KinematicsError> {
    let inv = inverse_of_rows(rods, real(1e-9)).ok_or(KinematicsError::Singular)?;
    let mut j = inv;
    for leg in 0..LEGS {
        let d = elbow_derivative_sc(g, leg, sin_theta[leg], cos_theta[leg]);
        let k = rods[leg].dot(&d);
        for row in 0..3 {
            j[(row, leg)] *= k;
        }
    }
    Ok((j, inv))
}

/// True when (x, θ) is in the device's working assembly mode, det J_x > 0
/// (see [`crate::kinematics::forward_kinematics_roots`]). Control tick.
pub fn in_working_mode<T: Real>(g: &Geometry<T>, x: &Vector3<T>, theta: &Vector3<T>) -> bool {
    jacobian_x(g, x, theta).determinant() > T::zero()
}

/// Singularity and isotropy measures at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditioning<T> {
    /// det J_x, m³: zero at parallel (architecture/direct) singularities,
    /// where the platform gains a degree of freedom.
    pub det_jx: T,
    /// det J_q, m⁶: zero at serial (inverse) singularities, where a leg is
    /// stretched or folded and the platform loses a direction.
    pub det_jq: T,
    /// det J, (m/rad)³.
    pub det_j: T,
    /// 2-norm condition number σ_max/σ_min of J (∞ at a singularity).
    pub condition_number: T,
    /// 1/condition number ∈ [0, 1], the integrand of the dexterity index (3.9.1).
    pub inverse_condition: T,
    /// Local isotropy min|λ|/max|λ| ∈ [0, 1] over the (complex) eigenvalues λ
    /// of J, the integrand of (3.9.2) (as in `funcaoisotropia`).
    pub isotropy: T,
}

/// Singular values (descending) of a 3×3 matrix, allocation-free.
pub fn singular_values<T: Real>(m: &Matrix3<T>) -> Vector3<T> {
    let mut s = m.singular_values();
    // nalgebra's order is not guaranteed; sort descending.
    for i in 0..3 {
        for j in (i + 1)..3 {
            if s[j] > s[i] {
                s.swap_rows(i, j);
            }
        }
    }
    s
}

/// Moduli of the eigenvalues of a real 3×3 matrix, by its characteristic
/// polynomial λ³ − tr λ² + c₂ λ − det = 0 solved in closed form (one real
/// root by a safeguarded Newton iteration, the remaining quadratic exactly).
pub fn eigenvalue_moduli<T: Real>(m: &Matrix3<T>) -> Vector3<T> {
    let tr = m.trace();
    let c2 = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)] - m[(0, 2)] * m[(2, 0)]
        + m[(1, 1)] * m[(2, 2)]
        - m[(1, 2)] * m[(2, 1)];
    let det = m.determinant();
    let p = |l: T| ((l - tr) * l + c2) * l - det;
    let dp = |l: T| (real::<T>(3.0) * l - real::<T>(2.0) * tr) * l + c2;
    // Bracket a real root: the cubic is monic, so p(-B) < 0 < p(B) for the Cauchy bound B.
    let bound = T::one() + tr.abs().max(c2.abs()).max(det.abs());
    let (mut lo, mut hi) = (-bound, bound);
    let mut l = T::zero();
    for _ in 0..200 {
        let pl = p(l);
        if pl == T::zero() {
            break;
        }
        if pl < T::zero() {
            lo = l;
        } else {
            hi = l;
        }
        let d = dp(l);
        let newton = l - pl / d;
        l = if d != T::zero() && newton > lo && newton < hi {
            newton
        } else {
            (lo + hi) * real(0.5)
        };
        if (hi - lo) <= T::default_epsilon() * (T::one() + l.abs()) {
            break;
        }
    }
    // Deflate: λ² + b λ + c with b = l − tr, c = c2 + l (l − tr)
    let b = l - tr;
    let c = c2 + l * b;
    let disc = b * b - real::<T>(4.0) * c;
    let (m1, m2) = if disc >= T::zero() {
        let sq = disc.sqrt_rn();
        (((-b + sq) * real(0.5)).abs(), ((-b - sq) * real(0.5)).abs())
    } else {
        // complex pair: |λ|² = c
        let modulus = c.abs().sqrt_rn();
        (modulus, modulus)
    };
    Vector3::new(l.abs(), m1, m2)
}

/// Singularity and isotropy measures of J at (x, θ) (3.6.x, 3.9.1, 3.9.2).
/// Reports a singular J as condition ∞ and isotropy 0 rather than an error,
/// so workspace sweeps can integrate through it. Control tick capable.
pub fn conditioning<T: Real>(g: &Geometry<T>, x: &Vector3<T>, theta: &Vector3<T>) -> Conditioning<T> {
    let jx = jacobian_x(g, x, theta);
    let jq = jacobian_q(g, x, theta);
    let det_jx = jx.determinant();
    let det_jq = jq.determinant();
    match jacobian(g, x, theta) {
        Ok(j) => {
            let s = singular_values(&j);
            let inverse_condition = if s[0] > T::zero() { s[2] / s[0] } else { T::zero() };
            let condition_number = if s[2] > T::zero() {
                s[0] / s[2]
            } else {
                T::max_value().unwrap_or(s[0])
            };
            let ev = eigenvalue_moduli(&j);
            let max = ev.max();
            let isotropy = if max > T::zero() {
                ev.min() / max
            } else {
                T::zero()
            };
            Conditioning {
                det_jx,
                det_jq,
                det_j: j.determinant(),
                condition_number,
                inverse_condition,
                isotropy,
            }
        }
        Err(_) => Conditioning {
            det_jx,
            det_jq,
            det_j: T::zero(),
            condition_number: T::max_value().unwrap_or(T::one()),
            inverse_condition: T::zero(),
            isotropy: T::zero(),
        },
    }
}

/// Forward velocity kinematics ẋ = J q̇ (3.7.1), m/s. Control tick.
pub fn platform_velocity<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
    theta_dot: &Vector3<T>,
) -> Result<Vector3<T>, KinematicsError> {
    Ok(jacobian(g, x, theta)? * theta_dot)
}

/// Inverse velocity kinematics q̇ = J⁻¹ ẋ = −J_q⁻¹ J_x ẋ (3.7.4), rad/s.
/// `Singular` at a serial singularity (a zero diagonal entry of J_q).
pub fn joint_velocity<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
    x_dot: &Vector3<T>,
) -> Result<Vector3<T>, KinematicsError> {
    let jx = jacobian_x(g, x, theta);
    let jq = jacobian_q(g, x, theta);
    let rhs = -(jx * x_dot);
    diagonal_solve(&jq, &rhs, g)
}

fn diagonal_solve<T: Real>(
    jq: &Matrix3<T>,
    rhs: &Vector3<T>,
    g: &Geometry<T>,
) -> Result<Vector3<T>, KinematicsError> {
    // |J_q,ii| ≤ 2 a_1 a_2, so compare against that scale.
    let mut out = Vector3::zeros();
    for i in 0..LEGS {
        let tol = real::<T>(1e-9) * g.lower_arm_of(i) * g.rod_of(i);
        let d = jq[(i, i)];
        if !(d.abs() > tol) {
            return Err(KinematicsError::Singular);
        }
        out[i] = rhs[i] / d;
    }
    Ok(out)
}

/// Time derivatives (J̇_x, J̇_q) along the motion (ẋ, q̇), for the acceleration
/// kinematics (3.7.2)-(3.7.5).
pub fn jacobian_rates<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
    x_dot: &Vector3<T>,
    theta_dot: &Vector3<T>,
) -> (Matrix3<T>, Matrix3<T>) {
    let two = real::<T>(2.0);
    let mut jx_dot = Matrix3::zeros();
    let mut jq_dot = Matrix3::zeros();
    for leg in 0..LEGS {
        let (s, c) = sin_cos(theta[leg]);
        let u = x - sphere_centre_sc(g, leg, s, c);
        let d1 = elbow_derivative_sc(g, leg, s, c);
        let d2 = elbow_second_derivative_sc(g, leg, s, c);
        let u_dot = x_dot - d1 * theta_dot[leg];
        jx_dot.set_row(leg, &(u_dot.transpose() * two));
        jq_dot[(leg, leg)] = -two * (u_dot.dot(&d1) + u.dot(&d2) * theta_dot[leg]);
    }
    (jx_dot, jq_dot)
}

/// Forward acceleration kinematics ẍ = J_x⁻¹(−J̇_x ẋ − J̇_q q̇ − J_q q̈) (3.7.3),
/// m/s², with ẋ = J q̇. Returns (ẋ, ẍ). Control tick.
pub fn platform_acceleration<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
    theta_dot: &Vector3<T>,
    theta_ddot: &Vector3<T>,
) -> Result<(Vector3<T>, Vector3<T>), KinematicsError> {
    let jx = jacobian_x(g, x, theta);
    let jq = jacobian_q(g, x, theta);
    let jx_inv = jx.try_inverse().ok_or(KinematicsError::Singular)?;
    let x_dot = -(jx_inv * jq * theta_dot);
    let (jx_dot, jq_dot) = jacobian_rates(g, x, theta, &x_dot, theta_dot);
    let x_ddot = jx_inv * (-(jx_dot * x_dot) - jq_dot * theta_dot - jq * theta_ddot);
    Ok((x_dot, x_ddot))
}

/// Inverse acceleration kinematics q̈ = J_q⁻¹(−J̇_q q̇ − J̇_x ẋ − J_x ẍ) (3.7.5),
/// rad/s², with q̇ = J⁻¹ ẋ. Returns (q̇, q̈). Control tick.
pub fn joint_acceleration<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
    x_dot: &Vector3<T>,
    x_ddot: &Vector3<T>,
) -> Result<(Vector3<T>, Vector3<T>), KinematicsError> {
    let theta_dot = joint_velocity(g, x, theta, x_dot)?;
    let jx = jacobian_x(g, x, theta);
    let jq = jacobian_q(g, x, theta);
    let (jx_dot, jq_dot) = jacobian_rates(g, x, theta, x_dot, &theta_dot);
    let rhs = -(jq_dot * theta_dot) - jx_dot * x_dot - jx * x_ddot;
    Ok((theta_dot, diagonal_solve(&jq, &rhs, g)?))
}

/// Leg Jacobian J_i = ∂O_i5/∂(θ_i1, θ_i2, θ_i3) of the rod midpoint of leg
/// `leg` (3.7.8), m/rad, and the velocity-product term J̇_i q̇_i (3.7.11), m/s²,
/// for leg coordinates `q_leg` and rates `q_leg_dot`. Control tick.
pub fn leg_jacobian<T: Real>(
    g: &Geometry<T>,
    leg: usize,
    q_leg: &Vector3<T>,
    q_leg_dot: &Vector3<T>,
) -> (Matrix3<T>, Vector3<T>) {
    let a1 = g.lower_arm_of(leg);
    let a2 = g.rod_of(leg);
    let (s1, c1) = sin_cos(q_leg[0]);
    let (s2, c2) = sin_cos(q_leg[1]);
    let (s3, c3) = sin_cos(q_leg[2]);
    let z = T::zero();
    // In the leg frame: O_i5 = (0, −r_B, 0) + R_x(θ1) w, w = (0, 0, a1) + v(θ2, θ3).
    let v = Vector3::new(s3, -s2 * c3, c2 * c3) * a2;
    let w = v + Vector3::new(z, z, a1);
    let v2 = Vector3::new(z, -c2 * c3, -s2 * c3) * a2;
    let v3 = Vector3::new(c3, s2 * s3, -c2 * s3) * a2;
    let v22 = Vector3::new(z, s2 * c3, -c2 * c3) * a2;
    let v23 = Vector3::new(z, c2 * s3, s2 * s3) * a2;
    let v33 = Vector3::new(-s3, s2 * c3, -c2 * c3) * a2;
    let rx = Matrix3::new(T::one(), z, z, z, c1, -s1, z, s1, c1);
    let rx1 = Matrix3::new(z, z, z, z, -s1, -c1, z, c1, -s1);
    let rx11 = Matrix3::new(z, z, z, z, -c1, s1, z, -s1, -c1);
    let mut j = Matrix3::zeros();
    j.set_column(0, &(rx1 * w));
    j.set_column(1, &(rx * v2));
    j.set_column(2, &(rx * v3));
    let (d1, d2, d3) = (q_leg_dot[0], q_leg_dot[1], q_leg_dot[2]);
    let two = real::<T>(2.0);
    let bias = rx11 * w * (d1 * d1)
        + (rx1 * v2 * (d1 * d2) + rx1 * v3 * (d1 * d3)) * two
        + rx * (v22 * (d2 * d2) + v23 * (two * d2 * d3) + v33 * (d3 * d3));
    let mut jb = Matrix3::zeros();
    for col in 0..3 {
        jb.set_column(col, &from_leg_frame(leg, &j.column(col).into_owned()));
    }
    (jb, from_leg_frame(leg, &bias))
}

/// Leg joint rates from the platform velocity, q̇_i = J_i⁻¹ ẋ (3.7.14), and
/// accelerations q̈_i = J_i⁻¹(ẍ − J̇_i q̇_i) (3.7.15), rad/s and rad/s². The
/// platform only translates, so Ȯ_i5 = ẋ. Control tick.
pub fn leg_rates<T: Real>(
    g: &Geometry<T>,
    leg: usize,
    q_leg: &Vector3<T>,
    x_dot: &Vector3<T>,
    x_ddot: &Vector3<T>,
) -> Result<(Vector3<T>, Vector3<T>), KinematicsError> {
    let zero = Vector3::zeros();
    let (j, _) = leg_jacobian(g, leg, q_leg, &zero);
    let lu = j.lu();
    let q_dot = lu.solve(x_dot).ok_or(KinematicsError::Singular)?;
    let (_, bias) = leg_jacobian(g, leg, q_leg, &q_dot);
    let q_ddot = lu.solve(&(x_ddot - bias)).ok_or(KinematicsError::Singular)?;
    if q_dot.iter().chain(q_ddot.iter()).all(|v| v.is_finite()) {
        Ok((q_dot, q_ddot))
    } else {
        Err(KinematicsError::Singular)
    }
}
