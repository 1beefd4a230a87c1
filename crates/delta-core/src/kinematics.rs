//! Position kinematics of the Delta (dissertation sections 3.4 and 3.5).
//!
//! Conventions: `x` is the platform centre (X, Y, Z) in the base frame, m;
//! `theta` holds the actuated angles (θ_11, θ_21, θ_31), rad, measured from the
//! base normal (+Z), positive when the lower link tilts outwards (3.4.3).
//!
//! Every function here is allocation-free and bounded in time: all may run in
//! the control tick.

use crate::angle::wrap_pi;
use crate::Real;
use nalgebra::{Matrix3, Vector3};

use crate::error::KinematicsError;
use crate::geometry::{to_leg_frame, Geometry, LEGS};
use crate::jacobian::jacobian;
use crate::leg::{elbow, platform_offset, rod_vectors, sines_and_cosines, sphere_centre, sphere_centres};
use crate::mat3::inverse_of_rows;
use crate::real;
use crate::trig::sin_cos;

/// Passive rod angles (θ_i2, θ_i3) of one leg, rad (3.4.36)-(3.4.38).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveAngles<T> {
    /// θ_i2: rotation of the rods about the x axis of the elbow frame (3.4.4).
    pub theta2_rad: T,
    /// θ_i3: rotation of the rods about the rotated y axis (3.4.4).
    pub theta3_rad: T,
}

fn check_finite<T: Real>(v: &Vector3<T>) -> Result<(), KinematicsError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite)
    }
}

fn leg_number(leg: usize) -> u8 {
    // LEGS = 3, so this never truncates.
    (leg % LEGS) as u8 + 1
}

/// when leg `leg` closes.
pub fn closure_residual<T: Real>(g: &Geometry<T>, leg: usize, x: &Vector3<T>, theta_rad: T) -> T {
    (x - sphere_centre(g, leg, theta_rad)).norm_squared() - g.rod_of(leg) * g.rod_of(leg)
}

/// Coefficients (c_i1, c_i2, c_i3) of the quadratic c_i1 t² + c_i2 t + c_i3 = 0
/// in t = tan(θ_i1/2), (3.4.15)-(3.4.26), for leg `leg` (0-based), m².
///
/// Writing the leg's closure in its own frame as E + F sin θ + G cos θ = 0 with
/// E = x'² + d² + z² + a_1² − a_2², F = 2 a_1 d, G = −2 a_1 z and
/// d = y' + r_B − r_P, the substitution (3.4.14) gives c_1 = E − G, c_2 = 2F,
/// c_3 = E + G. These equal the printed coefficients once the typos of (3.4.18)
/// (L_P L_P → L_B L_P) and (3.4.19) (a_a → a_1) are fixed.
pub fn ik_polynomial<T: Real>(g: &Geometry<T>, leg: usize, x: &Vector3<T>) -> [T; 3] {
    let (e, f, gg) = ik_trig_coefficients(g, leg, x);
    [e - gg, real::<T>(2.0) * f, e + gg]
}

/// (E, F, G) of E + F sin θ + G cos θ = 0 (see [`ik_polynomial`]).
fn ik_trig_coefficients<T: Real>(g: &Geometry<T>, leg: usize, x: &Vector3<T>) -> (T, T, T) {
    let p = to_leg_frame(leg, x);
    let a1 = g.lower_arm_of(leg);
    let d = p.y + g.inradius_difference_m();
    let a2 = g.rod_of(leg);
    let e = p.x * p.x + d * d + p.z * p.z + a1 * a1 - a2 * a2;
    let two = real::<T>(2.0);
    (e, two * a1 * d, -two * a1 * p.z)
}

/// Both inverse-kinematics roots of leg `leg`, rad, in (−π, π]: `[working,
/// other]` (3.4.14)-(3.4.27).
///
/// The roots of the quadratic in t = tan(θ/2) are θ = 2·atan(t); they are
/// computed here in the equivalent, division-free form
/// θ = φ ± acos(−E/√(F²+G²)), φ = atan2(F, G), which stays exact when the
/// leading coefficient c_i1 vanishes (a root at θ = π). The working branch
/// is the larger angle, as the MATLAB `funcaocineinversa` callers take
/// `max(Teta)`: at X = Y = 0, Z = 0.07 m it gives 1.1992 rad (Appendix B).
/// Control tick.
pub fn ik_leg_roots<T: Real>(g: &Geometry<T>, leg: usize, x: &Vector3<T>) -> Result<[T; 2], KinematicsError> {
    let (e, f, gg) = ik_trig_coefficients(g, leg, x);
    let r2 = f * f + gg * gg;
    let unreachable = KinematicsError::Unreachable { leg: leg_number(leg) };
    // r2 = 0: P_i lies on the joint axis, the closure does not depend on θ.
    // Overflowing terms (a point thousands of kilometres away) are out of
    // reach too, not a NaN in disguise.
    if !(r2.is_finite() && (e * e).is_finite()) || r2 <= T::zero() || e * e > r2 {
        return Err(unreachable);
    }
    let r = r2.sqrt_rn();
    let phi = f.atan2(gg);
    let delta = (-e / r).max(-T::one()).min(T::one()).acos();
    let a = wrap_pi(phi + delta);
    let b = wrap_pi(phi - delta);
    Ok(if a >= b { [a, b] } else { [b, a] })
}

/// Inverse kinematics of position on the working branch: actuated angles
/// (θ_11, θ_21, θ_31), rad, for platform position `x`, m (3.4.6)-(3.4.27).
/// Control tick.
///
/// ```
/// use delta_core::kinematics::inverse_kinematics;
/// use delta_core::nalgebra::Vector3;
/// use delta_core::Geometry;
///
/// let g = Geometry::<f64>::default();
/// let theta = inverse_kinematics(&g, &Vector3::new(0.0, 0.0, 0.07)).unwrap();
/// // Appendix B, case 1: 1.1992 rad on every leg.
/// assert!((theta[0] - 1.1992).abs() < 1e-4 && (theta[2] - theta[0]).abs() < 1e-12);
/// // Out of reach: a typed error naming the leg, never NaN.
/// assert!(inverse_kinematics(&g, &Vector3::new(0.0, 0.0, 0.5)).is_err());
/// ```
pub fn inverse_kinematics<T: Real>(g: &Geometry<T>, x: &Vector3<T>) -> Result<Vector3<T>, KinematicsError> {
    check_finite(x)?;
    let mut theta = Vector3::zeros();
    for leg in 0..LEGS {
        theta[leg] = ik_leg_roots(g, leg, x)?[0];
    }
    Ok(theta)
}

/// Rotation from the elbow frame O_i2 of leg `leg` to the base frame,
/// R_O^{i2} = R_z(α_i) R_x(θ_i1) (3.4.2)-(3.4.3), (3.4.33).
pub fn elbow_rotation<T: Real>(leg: usize, theta_rad: T) -> Matrix3<T> {
    let (ca, sa) = crate::geometry::leg_rotation::<T>(leg);
    let (s, c) = sin_cos(theta_rad);
    let rz = Matrix3::new(
        ca,
        -sa,
        T::zero(),
        sa,
        ca,
        T::zero(),
        T::zero(),
        T::zero(),
        T::one(),
    );
    let rx = Matrix3::new(T::one(), T::zero(), T::zero(), T::zero(), c, -s, T::zero(), s, c);
    rz * rx
}

/// Passive rod angles (θ_i2, θ_i3) of every leg, rad, for platform position
/// `x`, m, and actuated angles `theta`, rad (3.4.28)-(3.4.38): the rod vector
/// u = R_{i2}^O (P_i − O_i2) = a_2 (sin θ_i3, −sin θ_i2 cos θ_i3, cos θ_i2 cos θ_i3)
/// gives θ_i3 = atan2(A, √(B² + C²)) ∈ [−π/2, π/2] and θ_i2 = atan2(−B, C).
/// Offline; the tick works with their sines and cosines, which follow from
/// the rod vectors without any arctangent
/// ([`crate::configuration::Configuration::leg`]).
pub fn passive_angles<T: Real>(
    g: &Geometry<T>,
    x: &Vector3<T>,
    theta: &Vector3<T>,
) -> Result<[PassiveAngles<T>; LEGS], KinematicsError> {
    check_finite(x)?;
    check_finite(theta)?;
    let mut out = [PassiveAngles {
        theta2_rad: T::zero(),
        theta3_rad: T::zero(),
    }; LEGS];
    for (leg, slot) in out.iter_mut().enumerate() {
        let u_base = x + platform_offset(g, leg) - elbow(g, leg, theta[leg]);
        let u = elbow_rotation(leg, theta[leg]).transpose() * u_base;
        let (a, b, c) = (u.x, u.y, u.z);
        *slot = PassiveAngles {
            theta2_rad: (-b).atan2(c),
            theta3_rad: a.atan2((b * b + c * c).sqrt_rn()),
        };
    }
    Ok(out)
}

/// Rod-pair midpoint O_i5 of leg `leg`, base frame, m, from the leg's own
/// coordinates (θ_i1, θ_i2, θ_i3) (3.4.30), (3.5.28)-(3.5.30). It coincides with
/// P_i when the leg is closed.
pub fn rod_midpoint<T: Real>(g: &Geometry<T>, leg: usize, q_leg: &Vector3<T>) -> Vector3<T> {
    let (s2, c2) = sin_cos(q_leg[1]);
    let (s3, c3) = sin_cos(q_leg[2]);
    let v = Vector3::new(s3, -s2 * c3, c2 * c3) * g.rod_of(leg);
    elbow(g, leg, q_leg[0]) + elbow_rotation(leg, q_leg[0]) * v
}

/// Both forward-kinematics solutions for actuated angles `theta`, rad:
/// `[physical, mirror]`, m (3.5.1)-(3.5.24).
///
/// Each leg constrains the platform centre to a sphere of radius a_2 about
/// c_i = O_i2 − (P_i − x), i.e. X² + K_i1 X + Y² + K_i2 Y + Z² + K_i3 Z + K_i4 = 0
/// with K_i1..3 = −2 c_i and K_i4 = |c_i|² − a_2² (equal to the printed
/// (3.5.4)-(3.5.15) after the errata). Subtracting the third equation from the
/// first two (3.5.16)-(3.5.17) gives X = C_11 Z + C_12, Y = C_21 Z + C_22
/// (3.5.18)-(3.5.23), and (3.5.1) becomes the quadratic (3.5.24) in Z.
///
/// The two roots are mirror images through the plane of the three sphere
/// centres c_i. The physical root is the device's assembly mode: the side of
/// that plane along n = (c_2 − c_1) × (c_3 − c_1), i.e. det J_x > 0 (det J_x =
/// 8 (x − c_1)·n). At home this is the root with the larger Z, the platform
/// beyond the elbows with the rods pointing away from the base. The mechanism
/// cannot move to the other mode without crossing det J_x = 0 (a parallel
/// singularity, platform in the plane of the centres). Control tick.
pub fn forward_kinematics_roots<T: Real>(
    g: &Geometry<T>,
    theta: &Vector3<T>,
) -> Result<[Vector3<T>; 2], KinematicsError> {
    check_finite(theta)?;
    let (s, c) = sines_and_cosines(theta);
    let centres = sphere_centres(g, &s, &c);
    let [r1, r2] = closed_form_roots(g, &centres)?;
    let (r1, r2) = (refine_fk(g, &centres, r1, 2), refine_fk(g, &centres, r2, 2));
    let roots = order_roots(&centres, r1, r2);
    if roots.iter().all(|r| r.iter().all(|v| v.is_finite())) {
        Ok(roots)
    } else {
        Err(KinematicsError::Singular)
    }
}

/// The forward kinematics (3.5.1)-(3.5.24) of the control tick from the
/// sphere centres ([`sphere_centres`], from the tick's sines and cosines): the root
/// nearest `previous` (the last estimate, for continuity), or the physical
/// root without one, refined by Newton steps (two in f32, whose closed form
/// loses digits; one in f64, whose closed form is good to ~10⁻¹³ m, and
/// Newton squares the error); the other root is not refined. The same roots
/// as [`forward_kinematics_roots`]. Control tick.
pub fn forward_kinematics_of_centres<T: Real>(
    g: &Geometry<T>,
    centres: &[Vector3<T>; LEGS],
    previous: Option<&Vector3<T>>,
) -> Result<Vector3<T>, KinematicsError> {
    let [a, b] = closed_form_roots(g, centres)?;
    let [a, b] = order_roots(centres, a, b);
    let x0 = match previous {
        Some(p) if (b - p).norm_squared() < (a - p).norm_squared() => b,
        _ => a,
    };
    let steps = if T::default_epsilon() < real(1e-10) { 1 } else { 2 };
    let x = refine_fk(g, centres, x0, steps);
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(KinematicsError::Singular)
    }
}

/// The physical forward-kinematics root (3.5.24) of `theta`, rad (the first of
/// [`forward_kinematics_roots`], the same value), computed as the tick
/// does: each sine once, the closed form, only that root refined. No
/// iterative fallback (see [`forward_kinematics`] for one). Control tick.
pub fn physical_root<T: Real>(g: &Geometry<T>, theta: &Vector3<T>) -> Result<Vector3<T>, KinematicsError> {
    check_finite(theta)?;
    let (s, c) = sines_and_cosines(theta);
    forward_kinematics_of_centres(g, &sphere_centres(g, &s, &c), None)
}

/// [physical, mirror]: the physical root is on the side of the centres'
/// plane along n = (c_2 − c_1) × (c_3 − c_1), where det J_x = 8 (x − c_1)·n > 0.
fn order_roots<T: Real>(c: &[Vector3<T>; LEGS], r1: Vector3<T>, r2: Vector3<T>) -> [Vector3<T>; 2] {
    let n = (c[1] - c[0]).cross(&(c[2] - c[0]));
    if (r1 - c[0]).dot(&n) >= (r2 - c[0]).dot(&n) {
        [r1, r2]
    } else {
        [r2, r1]
    }
}

/// The two unrefined roots of (3.5.16)-(3.5.24) for the sphere centres `c`.
fn closed_form_roots<T: Real>(
    g: &Geometry<T>,
    c: &[Vector3<T>; LEGS],
) -> Result<[Vector3<T>; 2], KinematicsError> {
    let two = real::<T>(2.0);
    let a2sq = rod_squares(g);
    // K_i = (−2c_x, −2c_y, −2c_z, |c|² − a2_i²)  (3.5.4)-(3.5.15); a non-symmetric
    // Delta only changes K_i4, the linear elimination below is unchanged.
    let k = |i: usize| {
        (
            -two * c[i].x,
            -two * c[i].y,
            -two * c[i].z,
            c[i].norm_squared() - a2sq[i],
        )
    };
    let (k11, k12, k13, k14) = k(0);
    let (k21, k22, k23, k24) = k(1);
    let (k31, k32, k33, k34) = k(2);
    // (3.5.16)-(3.5.17): a_i1 X + a_i2 Y = −a_i3 Z − a_i4
    let (m11, m12, m13, m14) = (k11 - k31, k12 - k32, k13 - k33, k14 - k34);
    let (m21, m22, m23, m24) = (k21 - k31, k22 - k32, k23 - k33, k24 - k34);
    let det = m11 * m22 - m12 * m21;
    let scale = (m11.abs() + m12.abs()) * (m21.abs() + m22.abs());
    if !(det.abs() > real::<T>(1e-9) * scale) || !scale.is_finite() {
        return Err(KinematicsError::Singular);
    }
    // Cramer's rule: (3.5.20)-(3.5.23)
    let inv_det = T::one() / det;
    let c11 = (-m13 * m22 + m23 * m12) * inv_det;
    let c12 = (-m14 * m22 + m24 * m12) * inv_det;
    let c21 = (-m23 * m11 + m13 * m21) * inv_det;
    let c22 = (-m24 * m11 + m14 * m21) * inv_det;
    // (3.5.24), with the erratum 2·C22² → C22²
    let qa = c11 * c11 + c21 * c21 + T::one();
    let qb = two * c12 * c11 + two * c22 * c21 + k11 * c11 + k12 * c21 + k13;
    let qc = c12 * c12 + c22 * c22 + k11 * c12 + k12 * c22 + k14;
    let disc = qb * qb - real::<T>(4.0) * qa * qc;
    if !(disc >= T::zero()) {
        return Err(KinematicsError::NotAssemblable);
    }
    // Numerically stable roots of the quadratic.
    let sq = disc.sqrt_rn();
    let q = if qb >= T::zero() {
        -(qb + sq) / two
    } else {
        (sq - qb) / two
    };
    let z1 = q / qa;
    let z2 = if q != T::zero() { qc / q } else { z1 };
    let sol = |z: T| Vector3::new(c11 * z + c12, c21 * z + c22, z);
    Ok([sol(z1), sol(z2)])
}

/// a_2² of each leg, m² (the sphere radii of (3.5.1)-(3.5.3)).
fn rod_squares<T: Real>(g: &Geometry<T>) -> [T; LEGS] {
    [0, 1, 2].map(|leg| {
        let a2 = g.rod_of(leg);
        a2 * a2
    })
}

/// `steps` Newton steps on the sphere equations |x − c_i|² = a_2², in the
/// cancellation-free form (x − c_i first), to polish the closed form (whose
/// expanded K_i4 loses digits in f32): x ← x − U⁻¹ r / 2 with the rows
/// u_i = x − c_i of U, inverted in closed form. Falls back to the input
/// when U is singular (at the mirror plane both roots coincide).
fn refine_fk<T: Real>(g: &Geometry<T>, c: &[Vector3<T>; LEGS], x0: Vector3<T>, steps: usize) -> Vector3<T> {
    let a2sq = rod_squares(g);
    let half = real::<T>(0.5);
    let mut x = x0;
    for _ in 0..steps {
        let u = rod_vectors(&x, c);
        let r = Vector3::new(
            u[0].norm_squared() - a2sq[0],
            u[1].norm_squared() - a2sq[1],
            u[2].norm_squared() - a2sq[2],
        );
        match inverse_of_rows(&u, real(1e-12)) {
            Some(inv) => x -= inv * r * half,
            None => break,
        }
    }
    x
}

/// Forward kinematics of position: the physical platform position, m, for
/// actuated angles `theta`, rad (3.5.1)-(3.5.24); see
/// [`forward_kinematics_roots`]. Falls back to the iterative scheme of
/// Figure 30 from the home position when the closed form is degenerate.
/// Control tick.
///
/// ```
/// use delta_core::kinematics::{forward_kinematics, inverse_kinematics};
/// use delta_core::nalgebra::Vector3;
/// use delta_core::Geometry;
///
/// let g = Geometry::<f64>::default();
/// let x = Vector3::new(0.01, -0.02, 0.09);
/// let theta = inverse_kinematics(&g, &x).unwrap();
/// assert!((forward_kinematics(&g, &theta).unwrap() - x).norm() < 1e-12);
/// ```
pub fn forward_kinematics<T: Real>(
    g: &Geometry<T>,
    theta: &Vector3<T>,
) -> Result<Vector3<T>, KinematicsError> {
    match forward_kinematics_roots(g, theta) {
        Ok(r) => Ok(r[0]),
        Err(KinematicsError::Singular) => {
            let home = Vector3::new(T::zero(), T::zero(), g.lower_arm_m.max(g.rod_m));
            forward_kinematics_iterative(g, theta, &home, &IterativeFk::default())
        }
        Err(e) => Err(e),
    }
}

/// Forward kinematics choosing, of the two roots, the one nearest to a
/// previous estimate `previous` (for continuity in the control tick).
pub fn forward_kinematics_near<T: Real>(
    g: &Geometry<T>,
    theta: &Vector3<T>,
    previous: &Vector3<T>,
) -> Result<Vector3<T>, KinematicsError> {
    let [a, b] = forward_kinematics_roots(g, theta)?;
    Ok(
        if (a - previous).norm_squared() <= (b - previous).norm_squared() {
            a
        } else {
            b
        },
    )
}

/// Settings of the iterative forward kinematics (Figure 30).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterativeFk<T> {
    /// α: step factor of x_{k+1} = x_k + α J (q_ref − q_k), 0 < α ≤ 1.
    pub gain: T,
    /// Stop when max |q_ref − q_k| is below this, rad.
    pub tolerance_rad: T,
    /// Give up after this many iterations.
    pub max_iterations: u16,
}

impl<T: Real> Default for IterativeFk<T> {
    fn default() -> Self {
        let eps = T::default_epsilon();
        Self {
            gain: T::one(),
            tolerance_rad: eps * real(64.0),
            max_iterations: 100,
        }
    }
}

/// Iterative forward kinematics of Figure 30 (3.5.25)-(3.5.27): starting from
/// `initial`, m, repeat x ← x + α J(x) (q_ref − IK(x)) until the angle error is
/// below the tolerance. When a step leaves the workspace the step is halved.
/// Bounded by `settings.max_iterations`; usable in the control tick as a
/// refinement from the previous position.
pub fn forward_kinematics_iterative<T: Real>(
    g: &Geometry<T>,
    theta_ref: &Vector3<T>,
    initial: &Vector3<T>,
    settings: &IterativeFk<T>,
) -> Result<Vector3<T>, KinematicsError> {
    check_finite(theta_ref)?;
    check_finite(initial)?;
    let mut x = *initial;
    let mut q = inverse_kinematics(g, &x)?;
    let half = real::<T>(0.5);
    for it in 0..settings.max_iterations {
        let err = theta_ref - q;
        if err.amax() <= settings.tolerance_rad {
            return Ok(x);
        }
        let j = jacobian(g, &x, &q)?;
        let step = j * err * settings.gain;
        let mut scale = T::one();
        let mut accepted = false;
        for _ in 0..20 {
            let candidate = x + step * scale;
            if let Ok(qc) = inverse_kinematics(g, &candidate) {
                x = candidate;
                q = qc;
                accepted = true;
                break;
            }
            scale *= half;
        }
        if !accepted {
            return Err(KinematicsError::NoConvergence { iterations: it + 1 });
        }
    }
    Err(KinematicsError::NoConvergence {
        iterations: settings.max_iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Geometry<f64> {
        Geometry::default()
    }

    #[test]
    fn appendix_b_home_angle() {
        let theta = inverse_kinematics(&g(), &Vector3::new(0.0, 0.0, 0.07)).unwrap();
        for leg in 0..3 {
            assert!((theta[leg] - 1.1992).abs() < 5e-5, "{theta:?}");
        }
    }

    #[test]
    fn printed_polynomial_coefficients_leg_1() {
        // (3.4.18)-(3.4.20) with errata applied, at an arbitrary point.
        let gg = g();
        let (lb, lp, a1, a2) = (gg.base_side_m, gg.platform_side_m, gg.lower_arm_m, gg.rod_m);
        let (x, y, z) = (0.013, -0.021, 0.095);
        let s3 = 3f64.sqrt();
        let common = lp * lp / 12.0 + x * x - lb * lp / 6.0 + s3 / 3.0 * lb * y - s3 / 3.0 * lp * y
            + y * y
            + lb * lb / 12.0
            + z * z
            + a1 * a1
            - a2 * a2;
        let c11 = common + 2.0 * a1 * z;
        let c12 = 2.0 * s3 / 3.0 * a1 * lb + 4.0 * a1 * y - 2.0 * s3 / 3.0 * a1 * lp;
        let c13 = common - 2.0 * a1 * z;
        let c = ik_polynomial(&gg, 0, &Vector3::new(x, y, z));
        assert!((c[0] - c11).abs() < 1e-15 && (c[1] - c12).abs() < 1e-15 && (c[2] - c13).abs() < 1e-15);
    }

    #[test]
    fn printed_polynomial_coefficients_legs_2_and_3() {
        // (3.4.21)-(3.4.26).
        let gg = g();
        let (lb, lp, a1, a2) = (gg.base_side_m, gg.platform_side_m, gg.lower_arm_m, gg.rod_m);
        let (x, y, z) = (-0.017, 0.008, 0.081);
        let s3 = 3f64.sqrt();
        let base = lb * lb / 12.0 + lp * lp / 12.0 + x * x - lb * lp / 6.0 - s3 / 6.0 * lb * y
            + s3 / 6.0 * lp * y
            + y * y
            + z * z
            + a1 * a1
            - a2 * a2;
        let c21 = base - 0.5 * lb * x + 0.5 * lp * x + 2.0 * a1 * z;
        let c22 = 2.0 * s3 / 3.0 * a1 * lb - 2.0 * s3 * a1 * x - 2.0 * a1 * y - 2.0 * s3 / 3.0 * a1 * lp;
        let c23 = base - 0.5 * lb * x + 0.5 * lp * x - 2.0 * a1 * z;
        let c31 = base + 0.5 * lb * x - 0.5 * lp * x + 2.0 * a1 * z;
        let c32 = 2.0 * s3 / 3.0 * a1 * lb + 2.0 * s3 * a1 * x - 2.0 * a1 * y - 2.0 * s3 / 3.0 * a1 * lp;
        let c33 = base + 0.5 * lb * x - 0.5 * lp * x - 2.0 * a1 * z;
        let p = Vector3::new(x, y, z);
        let c2 = ik_polynomial(&gg, 1, &p);
        let c3 = ik_polynomial(&gg, 2, &p);
        for (a, b) in c2.iter().chain(c3.iter()).zip([c21, c22, c23, c31, c32, c33]) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
    }

    #[test]
    fn both_roots_solve_the_quadratic_in_tan_half() {
        let gg = g();
        let p = Vector3::new(0.02, -0.01, 0.09);
        for leg in 0..3 {
            let c = ik_polynomial(&gg, leg, &p);
            for theta in ik_leg_roots(&gg, leg, &p).unwrap() {
                let t = (theta / 2.0).tan();
                let r = c[0] * t * t + c[1] * t + c[2];
                assert!(
                    r.abs() < 1e-14 * (1.0 + t * t),
                    "leg {leg} θ={theta} residual {r}"
                );
                assert!(closure_residual(&gg, leg, &p, theta).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn unreachable_names_the_leg() {
        let gg = g();
        assert_eq!(
            inverse_kinematics(&gg, &Vector3::new(0.0, 0.0, 0.5)),
            Err(KinematicsError::Unreachable { leg: 1 })
        );
        // Far along -Y only leg 1 can reach (its joint axis is on the −Y side).
        let e = inverse_kinematics(&gg, &Vector3::new(0.0, 0.12, 0.05)).unwrap_err();
        assert!(matches!(e, KinematicsError::Unreachable { leg: 2 | 3 }), "{e:?}");
        assert_eq!(
            inverse_kinematics(&gg, &Vector3::new(f64::NAN, 0.0, 0.05)),
            Err(KinematicsError::NonFinite)
        );
    }

    #[test]
    fn fk_closed_form_and_iterative_agree() {
        let gg = g();
        let x = Vector3::new(0.015, -0.02, 0.1);
        let theta = inverse_kinematics(&gg, &x).unwrap();
        let fk = forward_kinematics(&gg, &theta).unwrap();
        assert!((fk - x).norm() < 1e-12, "{fk:?}");
        let it = forward_kinematics_iterative(
            &gg,
            &theta,
            &Vector3::new(0.0, 0.0, 0.07),
            &IterativeFk::default(),
        )
        .unwrap();
        assert!((it - x).norm() < 1e-12, "{it:?}");
    }

    #[test]
    fn mirror_root_is_reflection_through_centre_plane() {
        let gg = g();
        let theta = Vector3::new(1.0, 0.9, 1.1);
        let [p, m] = forward_kinematics_roots(&gg, &theta).unwrap();
        assert!(p.z > m.z);
        for leg in 0..3 {
            assert!(closure_residual(&gg, leg, &p, theta[leg]).abs() < 1e-15);
            assert!(closure_residual(&gg, leg, &m, theta[leg]).abs() < 1e-15);
        }
        let near = forward_kinematics_near(&gg, &theta, &(m + Vector3::new(0.0, 0.0, 1e-3))).unwrap();
        assert_eq!(near, m);
    }

    #[test]
    fn unassemblable_angles_are_an_error_not_nan() {
        // With the dissertation's dimensions every angle triple assembles (the
        // sphere centres are never more than 2(r_B − r_P + a_1) = 0.155 m < 2 a_2
        // apart); short rods make the spheres miss each other.
        let mut short = g();
        short.rod_m = 0.03;
        let theta = Vector3::new(1.5, 1.5, 1.5);
        assert_eq!(
            forward_kinematics(&short, &theta),
            Err(KinematicsError::NotAssemblable)
        );
        assert_eq!(
            forward_kinematics(&g(), &Vector3::new(f64::INFINITY, 0.0, 0.0)),
            Err(KinematicsError::NonFinite)
        );
    }

    #[test]
    fn passive_angles_close_the_leg() {
        let gg = g();
        let x = Vector3::new(-0.02, 0.02, 0.11);
        let theta = inverse_kinematics(&gg, &x).unwrap();
        let pa = passive_angles(&gg, &x, &theta).unwrap();
        for leg in 0..3 {
            let q = Vector3::new(theta[leg], pa[leg].theta2_rad, pa[leg].theta3_rad);
            let o5 = rod_midpoint(&gg, leg, &q);
            let p = x + platform_offset(&gg, leg);
            assert!((o5 - p).norm() < 1e-15, "leg {leg}");
            assert!(((p - elbow(&gg, leg, theta[leg])).norm() - gg.rod_m).abs() < 1e-15);
        }
    }
}
