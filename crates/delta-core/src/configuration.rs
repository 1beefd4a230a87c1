//! [`Configuration`]: the kinematic state of one instant — actuated angles
//! and their sines and cosines, platform position, the rod vectors, the
//! Jacobian and the inverse of the rod matrix — computed once (by the
//! device's state estimator, once per control tick; by the plant once per
//! right-hand side) and shared by everything that needs it: the control
//! law (Jᵀ E), the gravity compensation
//! ([`crate::dynamics::DeltaModel::gravity_at`]), the mass matrix and
//! velocity terms of the model-based laws, and the output stage.
//!
//! Every sine and cosine of the tick is taken here, once: the three of the
//! actuated angles. The passive angles are never needed as angles in the
//! tick: their sines and cosines follow from the rod directions
//! ([`Configuration::leg`]), without arctangents.

use nalgebra::{Matrix3, Vector3};

use crate::error::KinematicsError;
use crate::geometry::{from_leg_frame, to_leg_frame, Geometry, LEGS};
use crate::jacobian::jacobian_of_rods;
use crate::kinematics::forward_kinematics_of_centres;
use crate::leg::{elbow_derivative_sc, rod_vectors, sines_and_cosines, sphere_centres};
use crate::Real;

/// One leg's sub-chain at a [`Configuration`]: the sines and cosines of its
/// coordinates q_i = (θ_i1, θ_i2, θ_i3) (3.4.35)-(3.4.38) and of
/// φ_i = θ_i1 + θ_i2, from the rod direction. Control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegState<T> {
    /// (sin θ_i1, sin θ_i2, sin θ_i3).
    pub sin_q: Vector3<T>,
    /// (cos θ_i1, cos θ_i2, cos θ_i3).
    pub cos_q: Vector3<T>,
    /// sin(θ_i1 + θ_i2).
    pub sin_phi: T,
    /// cos(θ_i1 + θ_i2).
    pub cos_phi: T,
}

/// The base-frame axes on which the rod's motion shows its passive rates:
/// e_φ = R_i (0, −cos φ, −sin φ) (∂n/∂φ = cos θ_i3 e_φ) and the leg's x
/// axis e_x = R_i (1, 0, 0) (∂n/∂θ_i3 · e_x = cos θ_i3).
pub(crate) fn passive_axes<T: Real>(leg: usize, s: &LegState<T>) -> (Vector3<T>, Vector3<T>) {
    let (ca, sa) = crate::geometry::leg_rotation::<T>(leg);
    let e_phi = from_leg_frame(leg, &Vector3::new(T::zero(), -s.cos_phi, -s.sin_phi));
    (e_phi, Vector3::new(ca, sa, T::zero()))
}

/// The kinematic state of the mechanism at one instant (see the module
/// documentation). All fields are consistent with each other: `x_m` is the
/// forward kinematics of `theta_rad`, `rods_m` the rod vectors at (x, θ),
/// `jacobian` J(x, θ) of (3.6.8) and `rods_inverse_per_m` the inverse of
/// the matrix whose rows are the rod vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration<T> {
    /// Actuated joint angles θ, rad.
    pub theta_rad: Vector3<T>,
    /// sin θ, each computed once.
    pub sin_theta: Vector3<T>,
    /// cos θ, each computed once.
    pub cos_theta: Vector3<T>,
    /// Platform position x, m.
    pub x_m: Vector3<T>,
    /// J = ∂x/∂θ = −J_x⁻¹ J_q (3.6.8), m/rad: ẋ = J θ̇, τ = Jᵀ F.
    pub jacobian: Matrix3<T>,
    /// Row i: the rod vector u_i = P_i − O_i2 of leg i (|u_i| = a_2), m,
    /// base frame; J_x = 2 U (3.6.3).
    pub rods_m: Matrix3<T>,
    /// U⁻¹, 1/m (closed form): J = U⁻¹ diag(u_i·∂O_i2/∂θ_i1), and the
    /// platform acceleration of the velocity terms.
    pub rods_inverse_per_m: Matrix3<T>,
}

impl<T: Real> Default for Configuration<T> {
    /// All zeros: the placeholder of an estimator whose encoders are not
    /// referenced yet (never a valid configuration of the mechanism).
    fn default() -> Self {
        Self {
            theta_rad: Vector3::zeros(),
            sin_theta: Vector3::zeros(),
            cos_theta: Vector3::zeros(),
            x_m: Vector3::zeros(),
            jacobian: Matrix3::zeros(),
            rods_m: Matrix3::zeros(),
            rods_inverse_per_m: Matrix3::zeros(),
        }
    }
}

fn finite<T: Real>(v: &Vector3<T>) -> Result<(), KinematicsError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite)
    }
}

impl<T: Real> Configuration<T> {
    /// The configuration at a known pair (x, θ) (e.g. a forward-kinematics
    /// root): the sines and cosines of θ, the rod vectors, J (3.6.8) and
    /// U⁻¹. `Singular` at a parallel singularity. Control tick.
    ///
    /// ```
    /// use delta_core::configuration::Configuration;
    /// use delta_core::kinematics::inverse_kinematics;
    /// use delta_core::nalgebra::Vector3;
    /// use delta_core::Geometry;
    ///
    /// let g = Geometry::<f64>::default();
    /// let x = Vector3::new(0.0, 0.0, 0.091);
    /// let theta = inverse_kinematics(&g, &x).unwrap();
    /// let c = Configuration::at(&g, &x, &theta).unwrap();
    /// // At home the legs are symmetric and the Jacobian is diagonal in Z.
    /// let (l0, l1) = (c.leg(&g, 0).unwrap(), c.leg(&g, 1).unwrap());
    /// assert!((l0.sin_q[2] - l1.sin_q[2]).abs() < 1e-12);
    /// assert!(c.jacobian[(2, 0)] < 0.0); // θ up → platform down
    /// ```
    pub fn at(g: &Geometry<T>, x_m: &Vector3<T>, theta_rad: &Vector3<T>) -> Result<Self, KinematicsError> {
        finite(x_m)?;
        finite(theta_rad)?;
        let (s, c) = sines_and_cosines(theta_rad);
        let centres = sphere_centres(g, &s, &c);
        Self::assemble(g, theta_rad, s, c, x_m, &centres)
    }

    /// The configuration of the actuated angles `theta_rad`: the physical
    /// forward-kinematics root (closed form only, (3.5.1)-(3.5.24)), then
    /// as [`Configuration::at`]. Control tick.
    pub fn of(g: &Geometry<T>, theta_rad: &Vector3<T>) -> Result<Self, KinematicsError> {
        Self::near(g, theta_rad, None)
    }

    /// As [`Configuration::of`], choosing the forward-kinematics root
    /// nearest `previous` (the last estimate) when there is one: the
    /// estimator of the control tick. One sine and cosine per actuated
    /// angle, the closed-form FK refined on the chosen root only, the
    /// Jacobian by the adjugate. Control tick.
    pub fn near(
        g: &Geometry<T>,
        theta_rad: &Vector3<T>,
        previous: Option<&Vector3<T>>,
    ) -> Result<Self, KinematicsError> {
        finite(theta_rad)?;
        let (s, c) = sines_and_cosines(theta_rad);
        let centres = sphere_centres(g, &s, &c);
        let x = forward_kinematics_of_centres(g, &centres, previous)?;
        Self::assemble(g, theta_rad, s, c, &x, &centres)
    }

    fn assemble(
        g: &Geometry<T>,
        theta_rad: &Vector3<T>,
        sin_theta: Vector3<T>,
        cos_theta: Vector3<T>,
        x_m: &Vector3<T>,
        centres: &[Vector3<T>; LEGS],
    ) -> Result<Self, KinematicsError> {
        let rods = rod_vectors(x_m, centres);
        let (jacobian, inverse) = jacobian_of_rods(g, &rods, &sin_theta, &cos_theta)?;
        Ok(Self {
            theta_rad: *theta_rad,
            sin_theta,
            cos_theta,
            x_m: *x_m,
            jacobian,
            rods_m: Matrix3::from_rows(&[rods[0].transpose(), rods[1].transpose(), rods[2].transpose()]),
            rods_inverse_per_m: inverse,
        })
    }

    /// The rod vector u_i of leg `leg` (0-based), m, base frame.
    pub fn rod_m(&self, leg: usize) -> Vector3<T> {
        self.rods_m.row(leg % LEGS).transpose()
    }

    /// Leg `leg`'s passive sines and cosines from its rod direction
    /// n = u_i/a_2, which in the leg frame is (sin θ_i3, −sin φ cos θ_i3,
    /// cos φ cos θ_i3) (3.4.35)-(3.4.38): cos θ_i3 = √(n_y² + n_z²) ≥ 0,
    /// then θ_i2 = φ − θ_i1 by the difference formulas. One square root,
    /// no arctangent. `Singular` when cos θ_i3 vanishes (rods along the
    /// joint axis: J_i loses rank). Control tick.
    pub fn leg(&self, g: &Geometry<T>, leg: usize) -> Result<LegState<T>, KinematicsError> {
        let leg = leg % LEGS;
        let n = to_leg_frame(leg, &self.rod_m(leg)) / g.rod_of(leg);
        let c3 = (n.y * n.y + n.z * n.z).sqrt_rn();
        if !(c3 > crate::real::<T>(1e-6)) {
            return Err(KinematicsError::Singular);
        }
        let s3 = n.x;
        let sp = -n.y / c3;
        let cp = n.z / c3;
        let (s1, c1) = (self.sin_theta[leg], self.cos_theta[leg]);
        // θ2 = φ − θ1
        let s2 = sp * c1 - cp * s1;
        let c2 = cp * c1 + sp * s1;
        Ok(LegState {
            sin_q: Vector3::new(s1, s2, s3),
            cos_q: Vector3::new(c1, c2, c3),
            sin_phi: sp,
            cos_phi: cp,
        })
    }

    /// The three legs ([`Configuration::leg`]).
    pub fn legs(&self, g: &Geometry<T>) -> Result<[LegState<T>; LEGS], KinematicsError> {
        Ok([self.leg(g, 0)?, self.leg(g, 1)?, self.leg(g, 2)?])
    }

    /// (∂φ_i/∂θ, ∂θ_i3/∂θ) as vectors: the passive rows of Φ_i = ∂q_i/∂θ,
    /// the map from the actuated rates to the rates of leg `leg`'s
    /// coordinates q_i = (θ_i1, θ_i2, θ_i3) (rows e_iᵀ, φ̇-row − e_iᵀ,
    /// θ̇_i3-row), in closed form: with u̇_i = (J − ∂O_i2/∂θ_i1 e_iᵀ) θ̇ and
    /// the rod's rates read off u̇_i = a_2 ṅ, φ̇ = u̇_i·e_φ/(a_2 cos θ_i3)
    /// with e_φ = R_i (0, −cos φ, −sin φ) and θ̇_i3 = u̇_i·e_x/(a_2 cos θ_i3)
    /// with e_x = R_i (1, 0, 0). No solve. Control tick.
    pub(crate) fn passive_rows(
        &self,
        g: &Geometry<T>,
        leg: usize,
        s: &LegState<T>,
    ) -> (Vector3<T>, Vector3<T>) {
        let k = T::one() / (g.rod_of(leg) * s.cos_q[2]);
        let (e_phi, e_x) = passive_axes(leg, s);
        // u̇·e_φ = e_φᵀ J θ̇ − a_1 cos θ_i2 θ̇_i (e_φ·∂O_i2/∂θ_i1 = a_1 cos θ_i2);
        // u̇·e_x = e_xᵀ J θ̇ (the elbow moves in the leg's y-z plane).
        let mut phi_row = self.jacobian.tr_mul(&e_phi) * k;
        phi_row[leg] -= g.lower_arm_of(leg) * s.cos_q[1] * k;
        let theta3_row = self.jacobian.tr_mul(&e_x) * k;
        (phi_row, theta3_row)
    }

    /// θ̇ = J⁻¹ ẋ (3.7.4), rad/s, without a solve: J = U⁻¹ diag(u_i·∂O_i2/∂θ_i1),
    /// so θ̇_i = u_i·ẋ / (u_i·∂O_i2/∂θ_i1). `Singular` at a serial singularity
    /// (the divisor vanishes). Control tick.
    pub fn joint_velocity(
        &self,
        g: &Geometry<T>,
        x_dot_m_per_s: &Vector3<T>,
    ) -> Result<Vector3<T>, KinematicsError> {
        let mut out = Vector3::zeros();
        for leg in 0..LEGS {
            let u = self.rod_m(leg);
            let d = elbow_derivative_sc(g, leg, self.sin_theta[leg], self.cos_theta[leg]);
            let k = u.dot(&d);
            // |u·∂O/∂θ| ≤ a_1 a_2: compare against that scale.
            if !(k.abs() > crate::real::<T>(1e-9) * g.lower_arm_of(leg) * g.rod_of(leg)) {
                return Err(KinematicsError::Singular);
            }
            out[leg] = u.dot(x_dot_m_per_s) / k;
        }
        Ok(out)
    }

    /// ẋ = J θ̇ (3.6.9), m/s.
    pub fn platform_velocity(&self, theta_dot_rad_per_s: &Vector3<T>) -> Vector3<T> {
        self.jacobian * theta_dot_rad_per_s
    }
}
