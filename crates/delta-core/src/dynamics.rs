//! Rigid-body dynamics of the Delta (dissertation chapter 4 and Appendix A).
//!
//! # Model
//!
//! The mechanism is cut into four open sub-chains (section 4.1, Figure 31):
//! three legs with coordinates q_i = (θ_i1, θ_i2, θ_i3) and the platform, a
//! point mass that only translates, with coordinates x = (X, Y, Z). Each leg is
//!
//! * the lower link (mass m_1, inertia I_1x about its centre of mass, axis
//!   parallel to the actuated axis) rotating about the actuated axis, plus the
//!   rotor inertia J_a reflected onto the joint;
//! * the two parallel rods. Their offsets ±e/2 lie along the actuated axis,
//!   whose direction is fixed, so both rods have the same centre-of-mass
//!   velocity and the same angular velocity: they act as one equivalent rod of
//!   mass 2m_2 and inertia 2I_2 (ERRATA). The rod orientation is
//!   R_z(α_i) R_x(θ_i1 + θ_i2) R_y(θ_i3), with the rod along its local z axis;
//!   the spin about the rod axis that this parametrisation implies carries the
//!   (negligible) I_2z, as in Appendix A.
//!
//! With φ = θ_i1 + θ_i2, the rod centre of mass at distance d = `rod_com_m` from
//! the elbow, m_r = 2m_2, I_r = 2I_2 and the lower-link centre of mass at
//! d_1 = `lower_link_com_m` from the actuated axis, the kinetic energy of a leg is
//!
//! T_i = ½ I_0 θ̇_1² + ½ m_r a_1² θ̇_1² + ½ A φ̇² + ½ (m_r d² + I_ry) θ̇_3²
//!       + θ̇_1 (B φ̇ − D θ̇_3),
//!
//! I_0 = I_1x + m_1 d_1² + J_a, A = (m_r d² + I_rx) cos²θ_3 + I_rz sin²θ_3,
//! B = m_r a_1 d cos θ_2 cos θ_3, D = m_r a_1 d sin θ_2 sin θ_3, and its potential
//! energy, with gravity g along −Z, is
//! U_i = g [(m_1 d_1 + m_r a_1) cos θ_1 + m_r d cos φ cos θ_3].
//! Lagrange's equations give (4.1.14), M_i q̈_i + C_i + G_i = τ_i, with
//! [`DeltaModel::leg_mass_matrix`], [`DeltaModel::leg_velocity_terms`] and
//! [`DeltaModel::leg_gravity`]. They agree with Appendix A once its typos are
//! fixed (ERRATA: the spurious I_2z in M_i(2,2), the sign of G_i, …).
//!
//! # Two routes to the 3×3 model
//!
//! * [`DeltaModel::inverse_dynamics`] follows section 4.2 literally: the
//!   passive rows of the three leg equations and the platform's Newton equation
//!   form the 9×9 system (4.2.11)-(4.2.14) in the interaction forces F_iP; the
//!   actuated rows then give the torques (4.2.15)-(4.2.17).
//! * [`DeltaModel::mass_matrix`], [`DeltaModel::bias_forces`] and
//!   [`DeltaModel::gravity_torques`] project the same leg and platform
//!   equations by virtual work, Φ_i = ∂q_i/∂θ = J_i⁻¹ J:
//!   M = Σ Φ_iᵀ M_i Φ_i + m_p JᵀJ, C = Σ Φ_iᵀ(M_i q̈_i⁰ + C_i) + m_p Jᵀ ẍ⁰ (with
//!   θ̈ = 0), G = Σ Φ_iᵀ G_i + m_p g Jᵀ e_z. This is what the unit-acceleration
//!   calls of section 4.3 compute, without the three extra solves.
//!   The tests check that both routes agree.
//!
//! Every function that takes joint angles runs the forward kinematics itself;
//! the `_at` variants take the tick's [`Configuration`] instead. All of them
//! are allocation-free and usable in the control tick; the 3×3 model is in
//! closed form (no leg solves: the passive rates follow from the rod
//! directions, see Φ_i (`Configuration::passive_rows`); gravity from the platform's
//! height, see [`DeltaModel::gravity_at`]).
//!
//! # Example
//!
//! Appendix B, case 1 (the mechanism released at rest at X = Y = 0,
//! Z = 0.07 m; Appendix B was computed with g = 10 m/s², see [`Inertia`]):
//!
//! ```
//! use delta_core::dynamics::DeltaModel;
//! use delta_core::nalgebra::Vector3;
//!
//! let model = DeltaModel::<f64> { gravity_m_per_s2: 10.0, ..DeltaModel::default() };
//! let theta = Vector3::new(1.1992, 1.1992, 1.1992);
//! let zero = Vector3::zeros();
//! let acc = model.forward_dynamics(&theta, &zero, &zero, &zero).unwrap();
//! assert!((acc[0] / 88.203 - 1.0).abs() < 3e-4); // published: 88.203 rad/s²
//! // and back: the inverse dynamics of that acceleration needs no torque
//! let tau = model.inverse_dynamics(&theta, &zero, &acc, &zero).unwrap();
//! assert!(tau.norm() < 1e-12);
//! ```

use core::fmt;

use crate::validate::{finite, non_negative, Invalid};
use crate::Real;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::configuration::{passive_axes, Configuration, LegState};
use crate::error::KinematicsError;
use crate::geometry::{Geometry, GeometryError, LEGS};
use crate::jacobian::{leg_jacobian, leg_rates, platform_acceleration};
use crate::kinematics::{forward_kinematics, passive_angles};
use crate::leg::{elbow_derivative_sc, elbow_second_derivative_sc};
use crate::mat3::solve_spd;
use crate::real;
use crate::trig::sin_cos;

/// Why a dynamics computation could not produce a finite answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DynamicsError {
    /// The kinematics failed (unreachable, singular, non-finite input, …).
    Kinematics(KinematicsError),
    /// A mass, length or inertia parameter is negative, NaN or infinite (or
    /// the gravity is not finite); the field is named.
    Invalid(Invalid),
    /// The 3×3 mass matrix (or the 9×9 interaction-force system) is not
    /// invertible: a model without mass, or a singular configuration.
    SingularMassMatrix,
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Kinematics(e) => e.fmt(f),
            Self::Invalid(e) => write!(f, "dynamics: {e}"),
            Self::SingularMassMatrix => write!(f, "dynamics: mass matrix is not invertible"),
        }
    }
}

impl core::error::Error for DynamicsError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Kinematics(e) => Some(e),
            Self::Invalid(e) => Some(e),
            _ => None,
        }
    }
}

impl From<KinematicsError> for DynamicsError {
    fn from(e: KinematicsError) -> Self {
        Self::Kinematics(e)
    }
}

impl From<GeometryError> for DynamicsError {
    fn from(e: GeometryError) -> Self {
        Self::Kinematics(KinematicsError::Geometry(e))
    }
}

/// Masses and inertias of the Delta (Table 3, plus the two values Table 3
/// omits, inferred from Appendix B).
///
/// Table 3 values are per part: `rod_mass_kg` and the `rod_inertia_*` are for
/// ONE rod; each leg has two rods, which move together (see the module
/// documentation), so the model uses 2·m_2 and 2·I_2 per leg, exactly as the
/// printed Appendix A matrices do.
///
/// Frames for the inertias (Table 3): principal axes through the centre of
/// mass, x parallel to the actuated axis; for the rods z is the rod axis.
///
/// # The two defaults that are not in Table 3 (inferred from Appendix B)
///
/// Appendix B publishes nine joint accelerations (three states × three
/// joints) computed with "the masses and inertias of Table 3", which gives
/// neither a platform mass nor any inertia on the actuated joints. Written in
/// torque form, r = M(m_p, J_a) θ̈_published + C(m_p) + G(m_p) − Γ − JᵀF, the
/// published numbers are linear in the platform mass m_p and in an inertia J_a
/// added on each actuated joint, so (m_p, J_a) follow from a linear least-squares
/// fit over the nine torques (test `appendix_b_inference` in `tests/dynamics.rs`
/// redoes it), with every Table 3 value held fixed and this model's physics:
///
/// * with g = 9.8 m/s² the best fit (m_p = 0.0437 kg, J_a = 1.14·10⁻⁴ kg·m²)
///   leaves errors of up to 0.32 %, and no third physical unknown (a scale
///   on the rod mass or inertia, the COM positions, viscous friction, a scale
///   on the velocity terms) brings them below 0.22 %;
/// * letting g float as a third unknown gives g = 10.003 m/s² and residuals at
///   the print precision (≤ 0.01 %): Appendix B was computed with g = 10 m/s²
///   (the text only ever writes 9.8, in section 4.3). With g = 10 the fit is
///   J_a = 1.269·10⁻⁴ kg·m² = 2 J_m n² (1.6·10⁻⁶ · 6.3² · 2 = 1.2701·10⁻⁴, Table
///   3) within 0.1 %, and then m_p = 0.0402 kg; the nine accelerations are
///   reproduced within 0.02 % (see the test `appendix_b`).
///
/// The same fits confirm the reading of Appendix A: m_2 and I_2 are per rod
/// and enter twice per leg (freeing a scale on them returns 1.000 ± 0.001),
/// C_11 and C_12 put the centres of mass at mid-link (freed, they come back
/// as 0.03147 m and 0.04351 m), and the signs of the
/// velocity terms are those derived here (not the printed C_i(2,1), C_i(3,1)).
/// The factor 2 on J_m n² is not explained by the text; the likeliest story
/// is that the rotor inertia was counted both in the mechanism model and in
/// the actuator model. These are the documented defaults; when a motor model
/// adds its own M_m = J_m n² (6.3.3), lower `actuator_inertia_kgm2` so the
/// rotor is not counted twice.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Inertia<T> {
    /// m_1: mass of one lower (actuated) link, kg (Table 3: 0.0204).
    pub lower_link_mass_kg: T,
    /// m_2: mass of ONE of the two parallel rods of a leg, kg (Table 3: 0.0389).
    pub rod_mass_kg: T,
    /// Distance from the actuated axis to the centre of mass of the lower
    /// link, m (Table 3: C_11 = 0.0315 = a_1/2; Appendix A writes it as
    /// a_1 − C_11, the same point for this symmetric link).
    pub lower_link_com_m: T,
    /// Distance from the elbow (the rods' upper spherical joints) to the
    /// centre of mass of a rod, along the rod, m (Table 3: C_12 = 0.0435 =
    /// a_2/2; Appendix A writes a_2 − C_12, the same point).
    pub rod_com_m: T,
    /// I_1x: lower-link moment of inertia about its centre of mass, about the
    /// axis parallel to the actuated axis, kg·m² (Table 3: 6.7666·10⁻⁶). The
    /// only lower-link inertia that enters the dynamics.
    pub lower_link_inertia_x_kgm2: T,
    /// I_1y: lower-link moment of inertia about its y axis, kg·m² (Table 3:
    /// 9.4729·10⁻⁶). Kept for completeness: the link only rotates about x.
    pub lower_link_inertia_y_kgm2: T,
    /// I_1z: lower-link moment of inertia about its long (z) axis, kg·m²
    /// (Table 3: 2.7369·10⁻⁶). Kept for completeness: the link only rotates
    /// about x.
    pub lower_link_inertia_z_kgm2: T,
    /// I_2x: moment of inertia of ONE rod about its centre of mass, about the
    /// transverse axis that is parallel to the actuated axis when θ_i3 = 0,
    /// kg·m² (Table 3: 3.1317·10⁻⁴).
    pub rod_inertia_x_kgm2: T,
    /// I_2y: moment of inertia of ONE rod about its centre of mass, about the
    /// other transverse axis (rotation θ_i3), kg·m² (Table 3: 3.1317·10⁻⁴).
    pub rod_inertia_y_kgm2: T,
    /// I_2z: moment of inertia of ONE rod about its own axis, kg·m² (Table 3:
    /// 5.8811·10⁻⁹).
    pub rod_inertia_z_kgm2: T,
    /// Mass of the moving platform (including whatever it carries: force
    /// sensor, handle), treated as a point mass at the platform centre, kg.
    /// Not in Table 3; default 0.0402 kg, inferred from Appendix B (see the
    /// type documentation).
    pub platform_mass_kg: T,
    /// Rotational inertia added on each actuated joint, kg·m², e.g. the motor
    /// rotor reflected through the reduction, J_m n² (Table 3: J_m = 1.6·10⁻⁶,
    /// n = 6.3, J_m n² = 6.35·10⁻⁵). Default 1.27008·10⁻⁴ = 2 J_m n², the value
    /// Appendix B implies (see the type documentation). Set it to zero for
    /// the bare mechanism, or to what is not already in a separate motor model.
    pub actuator_inertia_kgm2: T,
    /// Per-leg masses of an as-built mechanism, in leg order, as offsets
    /// from [`Inertia::lower_link_mass_kg`] and [`Inertia::rod_mass_kg`]
    /// (`[[legs]]` tables, [`crate::legs::apply_to_model`], see
    /// `docs/as-built.md`); zero keeps the shared value (one addition in
    /// the tick, no branch; x + 0 = x keeps a symmetric model exact). The centres of
    /// mass and the inertias stay the shared ones (a heavier link of the
    /// same shape would scale its inertia too; the tolerances of an as-built
    /// device change the masses, which carry the gravity terms the
    /// controller compensates).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub legs: [LegMasses<T>; LEGS],
}

/// How the masses of one leg differ from the shared ones (see
/// [`Inertia::legs`]), kg; zero: the shared value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegMasses<T> {
    /// This leg's m_1 minus [`Inertia::lower_link_mass_kg`], kg.
    pub lower_link_mass_offset_kg: T,
    /// This leg's m_2 (one rod) minus [`Inertia::rod_mass_kg`], kg.
    pub rod_mass_offset_kg: T,
}

crate::impl_cast!(LegMasses {
    lower_link_mass_offset_kg,
    rod_mass_offset_kg
});

impl<T: Real> Default for Inertia<T> {
    /// Table 3, with the platform mass and actuator inertia inferred from
    /// Appendix B (see the type documentation).
    fn default() -> Self {
        Self {
            lower_link_mass_kg: real(0.0204),
            rod_mass_kg: real(0.0389),
            lower_link_com_m: real(0.0315),
            rod_com_m: real(0.0435),
            lower_link_inertia_x_kgm2: real(6.7666e-6),
            lower_link_inertia_y_kgm2: real(9.4729e-6),
            lower_link_inertia_z_kgm2: real(2.7369e-6),
            rod_inertia_x_kgm2: real(3.1317e-4),
            rod_inertia_y_kgm2: real(3.1317e-4),
            rod_inertia_z_kgm2: real(5.8811e-9),
            platform_mass_kg: real(PLATFORM_MASS_KG),
            actuator_inertia_kgm2: real(ACTUATOR_INERTIA_KGM2),
            legs: [LegMasses {
                lower_link_mass_offset_kg: T::zero(),
                rod_mass_offset_kg: T::zero(),
            }; LEGS],
        }
    }
}

/// Default platform mass, kg (inferred from Appendix B, see [`Inertia`]).
pub const PLATFORM_MASS_KG: f64 = 0.0402;
/// Default inertia on each actuated joint, kg·m²: 2 J_m n² = 2 · 1.6·10⁻⁶ · 6.3²
/// (Table 3's J_m and n; the factor 2 is what Appendix B implies, see [`Inertia`]).
pub const ACTUATOR_INERTIA_KGM2: f64 = 2.0 * 1.6e-6 * 6.3 * 6.3;
/// Default gravitational acceleration, m/s² (the dissertation's 9.8; note that
/// Appendix B's numbers imply 10, see [`Inertia`]).
pub const GRAVITY_M_S2: f64 = 9.8;

impl<T: Real> Inertia<T> {
    /// The dissertation's values (same as `Default`).
    pub fn dissertation() -> Self {
        Self::default()
    }

    /// Checks that every parameter is finite and not negative (zero is
    /// allowed: a massless part). Offline or at parameter load.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let fields = [
            ("lower_link_mass_kg", self.lower_link_mass_kg),
            ("rod_mass_kg", self.rod_mass_kg),
            ("lower_link_com_m", self.lower_link_com_m),
            ("rod_com_m", self.rod_com_m),
            ("lower_link_inertia_x_kgm2", self.lower_link_inertia_x_kgm2),
            ("lower_link_inertia_y_kgm2", self.lower_link_inertia_y_kgm2),
            ("lower_link_inertia_z_kgm2", self.lower_link_inertia_z_kgm2),
            ("rod_inertia_x_kgm2", self.rod_inertia_x_kgm2),
            ("rod_inertia_y_kgm2", self.rod_inertia_y_kgm2),
            ("rod_inertia_z_kgm2", self.rod_inertia_z_kgm2),
            ("platform_mass_kg", self.platform_mass_kg),
            ("actuator_inertia_kgm2", self.actuator_inertia_kgm2),
        ];
        for (name, value) in fields {
            non_negative(name, value).map_err(DynamicsError::Invalid)?;
        }
        for leg in 0..LEGS {
            non_negative("legs.lower_link_mass_kg", self.lower_link_mass_of(leg))
                .map_err(DynamicsError::Invalid)?;
            non_negative("legs.rod_mass_kg", self.rod_mass_of(leg)).map_err(DynamicsError::Invalid)?;
        }
        Ok(())
    }

    /// m_1 of leg `leg` (0-based), kg: [`Inertia::lower_link_mass_kg`]
    /// plus the leg's offset ([`Inertia::legs`]). Control tick.
    #[inline]
    pub fn lower_link_mass_of(&self, leg: usize) -> T {
        self.lower_link_mass_kg + self.legs[leg % LEGS].lower_link_mass_offset_kg
    }

    /// m_2 (one rod) of leg `leg` (0-based), kg: [`Inertia::rod_mass_kg`]
    /// plus the leg's offset ([`Inertia::legs`]). Control tick.
    #[inline]
    pub fn rod_mass_of(&self, leg: usize) -> T {
        self.rod_mass_kg + self.legs[leg % LEGS].rod_mass_offset_kg
    }

    /// Sets leg `leg`'s masses (`None`: the shared value), kg. Offline.
    pub fn set_leg_masses(&mut self, leg: usize, lower_link_mass_kg: Option<T>, rod_mass_kg: Option<T>) {
        let (m1, m2) = (self.lower_link_mass_kg, self.rod_mass_kg);
        let l = &mut self.legs[leg % LEGS];
        l.lower_link_mass_offset_kg = lower_link_mass_kg.map_or_else(T::zero, |v| v - m1);
        l.rod_mass_offset_kg = rod_mass_kg.map_or_else(T::zero, |v| v - m2);
    }
}

/// Geometry, inertia and gravity: everything the dynamics needs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(deserialize = "T: Real + serde::Deserialize<'de>"))
)]
pub struct DeltaModel<T> {
    /// Lengths of the mechanism.
    pub geometry: Geometry<T>,
    /// Masses and inertias.
    pub inertia: Inertia<T>,
    /// Gravitational acceleration, m/s², acting along −Z (towards the base
    /// plane); default 9.8 as written in the dissertation (section 4.3).
    /// Appendix B's accelerations were computed with 10 (see [`Inertia`]).
    /// Zero switches gravity off.
    pub gravity_m_per_s2: T,
}

impl<T: Real> Default for DeltaModel<T> {
    /// The dissertation's mechanism with g = 9.8 m/s².
    fn default() -> Self {
        Self {
            geometry: Geometry::default(),
            inertia: Inertia::default(),
            gravity_m_per_s2: real(GRAVITY_M_S2),
        }
    }
}

/// Result of [`DeltaModel::inverse_dynamics_detailed`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseDynamics<T> {
    /// Actuator torques (τ_11, τ_21, τ_31), N·m (4.2.15)-(4.2.17).
    pub torque_nm: Vector3<T>,
    /// Interaction forces F_iP exerted by leg i on the platform, base frame,
    /// N (the unknowns (4.2.13)); the leg feels −F_iP.
    pub interaction_force_n: [Vector3<T>; LEGS],
}

/// The terms of M θ̈ + C + G = Γ + Jᵀ F (4.3.1) at one state, from
/// [`DeltaModel::equation_terms`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquationTerms<T> {
    /// M: 3×3 joint-space mass matrix, kg·m² (symmetric positive definite).
    pub mass: Matrix3<T>,
    /// C: velocity-product (Coriolis and centrifugal) torques, N·m.
    pub bias_nm: Vector3<T>,
    /// G: gravity torques, N·m (the torques that hold the mechanism still).
    pub gravity_nm: Vector3<T>,
    /// Jᵀ: maps a platform force, N, to joint torques, N·m.
    pub force_map: Matrix3<T>,
}

/// The constants of G in closed form ([`DeltaModel::gravity_at`]), from
/// [`DeltaModel::gravity_constants`]: G = −(k_1 − k_r a_1/a_2)_i sin θ_i +
/// (Σ_i k_r/a_2 + m_p g) Jᵀ e_z, each leg with its own a_1, a_2, m_1, m_r.
/// They depend on the model's parameters only, not on the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityConstants<T> {
    /// (k_1 − k_r a_1/a_2) per leg, N·m: the torque on the actuated joint
    /// per unit sin θ_i1.
    pub joint_nm: [T; LEGS],
    /// Σ_i k_r/a_2 + m_p g, N: the weight carried at the platform's height
    /// (a force along Z, mapped by Jᵀ e_z).
    pub platform_n: T,
}

impl<T: Real> GravityConstants<T> {
    /// G at a [`Configuration`], N·m: six multiplications and three
    /// subtractions (the same numbers as [`DeltaModel::gravity_at`], bit
    /// for bit). Control tick.
    #[inline]
    pub fn torques_at(&self, cfg: &Configuration<T>) -> Result<Vector3<T>, DynamicsError> {
        let (joint, platform) = (&self.joint_nm, self.platform_n);
        let j = &cfg.jacobian;
        let tau = Vector3::new(
            platform * j[(2, 0)] - joint[0] * cfg.sin_theta[0],
            platform * j[(2, 1)] - joint[1] * cfg.sin_theta[1],
            platform * j[(2, 2)] - joint[2] * cfg.sin_theta[2],
        );
        if tau.iter().all(|v| v.is_finite()) {
            Ok(tau)
        } else {
            Err(KinematicsError::Singular.into())
        }
    }
}

fn check_finite<T: Real>(v: &Vector3<T>) -> Result<(), DynamicsError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite.into())
    }
}

impl<T: Real> DeltaModel<T> {
    /// The dissertation's model (same as `Default`).
    pub fn dissertation() -> Self {
        Self::default()
    }

    /// Checks geometry, inertia and gravity. Offline or at parameter load.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        self.geometry.validate()?;
        self.inertia.validate()?;
        finite("gravity_m_per_s2", self.gravity_m_per_s2).map_err(DynamicsError::Invalid)?;
        Ok(())
    }

    // ---- leg sub-chain (4.1.14), Appendix A ----------------------------------

    /// Leg `leg`'s constants: (I_0 + m_r a_1², m_r d² + I_rx, I_rz, m_r a_1 d,
    /// m_r d² + I_ry), with its own a_1, m_1 and m_r = 2 m_2 (a non-symmetric
    /// Delta: [`Geometry::legs`], [`Inertia::legs`]).
    fn leg_constants(&self, leg: usize) -> (T, T, T, T, T) {
        let p = &self.inertia;
        let two = real::<T>(2.0);
        let a1 = self.geometry.lower_arm_of(leg);
        let mr = two * p.rod_mass_of(leg);
        let d = p.rod_com_m;
        let d1 = p.lower_link_com_m;
        let i0 = p.lower_link_inertia_x_kgm2 + p.lower_link_mass_of(leg) * d1 * d1 + p.actuator_inertia_kgm2;
        (
            i0 + mr * a1 * a1,
            mr * d * d + two * p.rod_inertia_x_kgm2,
            two * p.rod_inertia_z_kgm2,
            mr * a1 * d,
            mr * d * d + two * p.rod_inertia_y_kgm2,
        )
    }

    /// M_i(q_i): mass matrix of one leg sub-chain in its coordinates
    /// (θ_i1, θ_i2, θ_i3), kg·m² (4.1.14), Appendix A (with the ERRATA fixed).
    /// Includes the actuator inertia in M_i(1,1). Leg `leg` (0-based): the
    /// same for every leg of a symmetric Delta. Control tick.
    pub fn leg_mass_matrix(&self, leg: usize, q_leg: &Vector3<T>) -> Matrix3<T> {
        self.leg_mass_matrix_of(leg, &leg_state(q_leg))
    }

    /// [`DeltaModel::leg_mass_matrix`] from the leg's sines and cosines.
    pub fn leg_mass_matrix_of(&self, leg: usize, st: &LegState<T>) -> Matrix3<T> {
        let (k0, ka, krz, kb, k33) = self.leg_constants(leg);
        let (s2, c2) = (st.sin_q[1], st.cos_q[1]);
        let (s3, c3) = (st.sin_q[2], st.cos_q[2]);
        let a = ka * c3 * c3 + krz * s3 * s3;
        let b = kb * c2 * c3;
        let d = kb * s2 * s3;
        let two = real::<T>(2.0);
        let z = T::zero();
        Matrix3::new(k0 + a + two * b, a + b, -d, a + b, a, z, -d, z, k33)
    }

    /// ∂M_i/∂θ_i2 and ∂M_i/∂θ_i3 (M_i does not depend on θ_i1).
    fn leg_mass_derivatives(&self, leg: usize, st: &LegState<T>) -> (Matrix3<T>, Matrix3<T>) {
        let (_, ka, krz, kb, _) = self.leg_constants(leg);
        let (s2, c2) = (st.sin_q[1], st.cos_q[1]);
        let (s3, c3) = (st.sin_q[2], st.cos_q[2]);
        let two = real::<T>(2.0);
        let z = T::zero();
        let a3 = -two * (ka - krz) * s3 * c3;
        let b2 = -kb * s2 * c3;
        let b3 = -kb * c2 * s3;
        let d2 = kb * c2 * s3;
        let d3 = kb * s2 * c3;
        let m2 = Matrix3::new(two * b2, b2, -d2, b2, z, z, -d2, z, z);
        let m3 = Matrix3::new(a3 + two * b3, a3 + b3, -d3, a3 + b3, a3, z, -d3, z, z);
        (m2, m3)
    }

    /// C_i(q_i, q̇_i): velocity-product terms of one leg, N·m (4.1.14),
    /// C_i = Ṁ_i q̇_i − ½ ∂(q̇_iᵀ M_i q̇_i)/∂q_i. Control tick.
    pub fn leg_velocity_terms(&self, leg: usize, q_leg: &Vector3<T>, q_leg_dot: &Vector3<T>) -> Vector3<T> {
        self.leg_velocity_terms_of(leg, &leg_state(q_leg), q_leg_dot)
    }

    /// [`DeltaModel::leg_velocity_terms`] from the leg's sines and cosines.
    pub fn leg_velocity_terms_of(&self, leg: usize, st: &LegState<T>, q_leg_dot: &Vector3<T>) -> Vector3<T> {
        let (m2, m3) = self.leg_mass_derivatives(leg, st);
        let half = real::<T>(0.5);
        let m_dot = m2 * q_leg_dot[1] + m3 * q_leg_dot[2];
        let quad = Vector3::new(
            T::zero(),
            q_leg_dot.dot(&(m2 * q_leg_dot)),
            q_leg_dot.dot(&(m3 * q_leg_dot)),
        );
        m_dot * q_leg_dot - quad * half
    }

    /// G_i(q_i) = ∂U_i/∂q_i: gravity terms of one leg, N·m (4.1.14), with
    /// gravity along −Z: U_i = g [(m_1 d_1 + 2m_2 a_1) cos θ_i1 +
    /// 2m_2 d cos(θ_i1 + θ_i2) cos θ_i3]. (Appendix A's sign holds for g = +9.8,
    /// not for the −9.8 of section 4.3; see ERRATA.) Control tick.
    pub fn leg_gravity(&self, leg: usize, q_leg: &Vector3<T>) -> Vector3<T> {
        self.leg_gravity_of(leg, &leg_state(q_leg))
    }

    /// [`DeltaModel::leg_gravity`] from the leg's sines and cosines.
    pub fn leg_gravity_of(&self, leg: usize, st: &LegState<T>) -> Vector3<T> {
        let (k1, kr) = self.leg_gravity_constants(leg);
        let (sp, cp) = (st.sin_phi, st.cos_phi);
        let (s3, c3) = (st.sin_q[2], st.cos_q[2]);
        let g2 = -kr * sp * c3;
        Vector3::new(-k1 * st.sin_q[0] + g2, g2, -kr * cp * s3)
    }

    /// (g (m_1 d_1 + m_r a_1), g m_r d) of leg `leg`.
    fn leg_gravity_constants(&self, leg: usize) -> (T, T) {
        let p = &self.inertia;
        let g = self.gravity_m_per_s2;
        let mr = real::<T>(2.0) * p.rod_mass_of(leg);
        (
            g * (p.lower_link_mass_of(leg) * p.lower_link_com_m + mr * self.geometry.lower_arm_of(leg)),
            g * mr * p.rod_com_m,
        )
    }

    /// U_i: potential energy of leg `leg` relative to the base plane, J.
    fn leg_potential(&self, leg: usize, st: &LegState<T>) -> T {
        let (k1, kr) = self.leg_gravity_constants(leg);
        k1 * st.cos_q[0] + kr * st.cos_phi * st.cos_q[2]
    }

    // ---- configuration ----------------------------------------------------------

    fn configuration(&self, theta: &Vector3<T>) -> Result<Configuration<T>, DynamicsError> {
        check_finite(theta)?;
        Ok(Configuration::of(&self.geometry, theta)?)
    }

    /// Leg `leg`'s terms of M_p = [[k_0, B, −D], [B, A, 0], [−D, 0, k_33]]
    /// (see [`DeltaModel::mass_and_bias`]) at `cfg`: the rows of φ_i and
    /// θ_i3 in θ, A, B, D (kg·m²) and the cross row B Φ_φ − D Φ_θ3, shared
    /// by M and by one leg's share of it. Control tick.
    fn leg_mass_terms(&self, cfg: &Configuration<T>, leg: usize, st: &LegState<T>) -> LegMassTerms<T> {
        let (_, ka, krz, kb, _) = self.leg_constants(leg);
        let (phi_row, theta3_row) = cfg.passive_rows(&self.geometry, leg, st);
        let (s2, c2) = (st.sin_q[1], st.cos_q[1]);
        let (s3, c3) = (st.sin_q[2], st.cos_q[2]);
        let a = ka * c3 * c3 + krz * s3 * s3;
        let b = kb * c2 * c3;
        let d = kb * s2 * s3;
        LegMassTerms {
            phi_row,
            theta3_row,
            a,
            b,
            d,
            cross: phi_row * b - theta3_row * d,
        }
    }

    /// M and, with rates, C at `cfg` in closed form (see
    /// [`DeltaModel::equation_terms_at`]).
    ///
    /// Each leg is written in the coordinates p = (θ_i1, φ_i, θ_i3),
    /// φ_i = θ_i1 + θ_i2, in which its kinetic energy (module documentation)
    /// has the mass matrix M_p = [[k_0, B, −D], [B, A, 0], [−D, 0, k_33]]
    /// (A = (m_r d² + I_rx) cos²θ_3 + I_rz sin²θ_3, B = m_r a_1 d cos θ_2 cos θ_3,
    /// D = m_r a_1 d sin θ_2 sin θ_3) and velocity terms
    /// C_p = Ṁ_p ṗ − ½ ∂(ṗᵀ M_p ṗ)/∂p; the rows of ∂p/∂θ are e_iᵀ and the
    /// rod's rows of Φ_i (`Configuration::passive_rows`), so M = Σ Φ_pᵀ M_p Φ_p + m_p JᵀJ
    /// and C = Σ Φ_pᵀ (M_p p̈⁰ + C_p) + m_p Jᵀ ẍ⁰ are a few outer products.
    fn mass_and_bias(
        &self,
        cfg: &Configuration<T>,
        theta_dot: Option<&Vector3<T>>,
    ) -> Result<(Matrix3<T>, Vector3<T>), DynamicsError> {
        let g = &self.geometry;
        let j = &cfg.jacobian;
        let mp = self.inertia.platform_mass_kg;
        let zero = Vector3::zeros();
        let w = theta_dot.copied().unwrap_or(zero);
        let two = real::<T>(2.0);
        let half = real::<T>(0.5);
        // Platform acceleration at θ̈ = 0: differentiating |u_i|² = a_2² twice,
        // u_i·ẍ⁰ = θ̇_i² u_i·∂²O_i2/∂θ_i1² − |u̇_i|², u̇_i = ẋ − ∂O_i2/∂θ_i1 θ̇_i.
        let mut elbow_curvature = [zero; LEGS];
        let mut x_ddot0 = zero;
        if theta_dot.is_some() {
            let x_dot = j * w;
            let mut r = zero;
            for leg in 0..LEGS {
                let (s, c) = (cfg.sin_theta[leg], cfg.cos_theta[leg]);
                let d1 = elbow_derivative_sc(g, leg, s, c);
                let d2 = elbow_second_derivative_sc(g, leg, s, c);
                let u_dot = x_dot - d1 * w[leg];
                r[leg] = w[leg] * w[leg] * cfg.rod_m(leg).dot(&d2) - u_dot.norm_squared();
                elbow_curvature[leg] = d2;
            }
            x_ddot0 = cfg.rods_inverse_per_m * r;
        }
        let mut m = j.tr_mul(j) * mp;
        let mut c = j.tr_mul(&x_ddot0) * mp;
        for leg in 0..LEGS {
            let (k0, ka, krz, kb, k33) = self.leg_constants(leg);
            let a2 = g.rod_of(leg);
            let st = cfg.leg(g, leg)?;
            let (e_phi, e_x) = passive_axes(leg, &st);
            let LegMassTerms {
                phi_row,
                theta3_row,
                a,
                b,
                d,
                cross,
            } = self.leg_mass_terms(cfg, leg, &st);
            let (s2, c2) = (st.sin_q[1], st.cos_q[1]);
            let (s3, c3) = (st.sin_q[2], st.cos_q[2]);
            // M += k_0 e eᵀ + A a aᵀ + k_33 b bᵀ + e wᵀ + w eᵀ, w = B a − D b.
            for r in 0..3 {
                for col in 0..3 {
                    m[(r, col)] += a * phi_row[r] * phi_row[col] + k33 * theta3_row[r] * theta3_row[col];
                }
                m[(leg, r)] += cross[r];
                m[(r, leg)] += cross[r];
            }
            m[(leg, leg)] += k0;
            if theta_dot.is_some() {
                let (p1, p2, p3) = (w[leg], phi_row.dot(&w), theta3_row.dot(&w));
                let psi_dot = p2 - p1;
                // Passive accelerations at θ̈ = 0 from ü_i = ẍ⁰ − ∂²O_i2/∂θ² θ̇_i² = a_2 n̈:
                // a_2 cos θ_3 φ̈ = ü·e_φ + 2 a_2 sin θ_3 φ̇ θ̇_3,
                // a_2 cos θ_3 θ̈_3 = ü·e_x + a_2 sin θ_3 θ̇_3².
                let u_ddot = x_ddot0 - elbow_curvature[leg] * (w[leg] * w[leg]);
                let k = T::one() / (a2 * c3);
                let phi_ddot = (u_ddot.dot(&e_phi) + two * a2 * s3 * p2 * p3) * k;
                let theta3_ddot = (u_ddot.dot(&e_x) + a2 * s3 * p3 * p3) * k;
                // Partial derivatives of B and D (θ_2 = φ − θ_1) and A.
                let (kc3s2, ks3c2) = (kb * c3 * s2, kb * s3 * c2);
                let (b1, b2, b3) = (kc3s2, -kc3s2, -ks3c2);
                let (d1, d2, d3) = (-ks3c2, ks3c2, kc3s2);
                let a3 = two * (krz - ka) * s3 * c3;
                let b_dot = -kc3s2 * psi_dot - ks3c2 * p3;
                let d_dot = ks3c2 * psi_dot + kc3s2 * p3;
                let cp1 = b_dot * p2 - d_dot * p3 - b1 * p1 * p2 + d1 * p1 * p3;
                let cp2 = b_dot * p1 + a3 * p3 * p2 - b2 * p1 * p2 + d2 * p1 * p3;
                let cp3 = -d_dot * p1 - half * a3 * p2 * p2 - b3 * p1 * p2 + d3 * p1 * p3;
                // Φ_pᵀ (M_p p̈⁰ + C_p), p̈⁰ = (0, φ̈, θ̈_3).
                let f1 = b * phi_ddot - d * theta3_ddot + cp1;
                let f2 = a * phi_ddot + cp2;
                let f3 = k33 * theta3_ddot + cp3;
                c += phi_row * f2 + theta3_row * f3;
                c[leg] += f1;
            }
        }
        let m = (m + m.transpose()) * half;
        if m.iter().chain(c.iter()).all(|v| v.is_finite()) {
            Ok((m, c))
        } else {
            Err(KinematicsError::Singular.into())
        }
    }

    // ---- public 3×3 model (section 4.3) ----------------------------------------

    /// M(θ): 3×3 joint-space mass matrix, kg·m² (4.3.1), the torques of the
    /// inverse dynamics for unit joint accelerations with θ̇ = 0, g = 0, F = 0
    /// (section 4.3), computed by projection in closed form (see the module
    /// documentation). Includes `actuator_inertia_kgm2` on the diagonal.
    /// Control tick.
    pub fn mass_matrix(&self, theta: &Vector3<T>) -> Result<Matrix3<T>, DynamicsError> {
        let cfg = self.configuration(theta)?;
        self.mass_matrix_at(&cfg)
    }

    /// M at a [`Configuration`], kg·m². Control tick.
    pub fn mass_matrix_at(&self, cfg: &Configuration<T>) -> Result<Matrix3<T>, DynamicsError> {
        Ok(self.mass_and_bias(cfg, None)?.0)
    }

    /// M's platform share m_p Jᵀ J, kg·m², at a [`Configuration`]: with the
    /// three [`DeltaModel::leg_mass_matrix_at`] it sums to M (4.3.1), so a
    /// caller may refresh the legs one per tick. Control tick (a 3×3
    /// product).
    pub fn platform_mass_matrix_at(&self, cfg: &Configuration<T>) -> Matrix3<T> {
        cfg.jacobian.tr_mul(&cfg.jacobian) * self.inertia.platform_mass_kg
    }

    /// M's share of leg `leg` (0-2), Φ_iᵀ M_i Φ_i with M_i of (4.1.14), in
    /// M of (4.3.1), kg·m², at a
    /// [`Configuration`], in the closed form of [`DeltaModel::mass_matrix_at`]
    /// (the same terms, summed separately: equal to it within rounding).
    /// `Singular` when the leg's rods are along the joint axis. Control tick
    /// (a third of M's cost).
    ///
    /// ```
    /// use delta_core::configuration::Configuration;
    /// use delta_core::dynamics::DeltaModel;
    /// use delta_core::nalgebra::Vector3;
    ///
    /// let model = DeltaModel::<f64>::default();
    /// let cfg = Configuration::of(&model.geometry, &Vector3::new(0.9, 1.0, 1.1)).unwrap();
    /// let mut m = model.platform_mass_matrix_at(&cfg);
    /// for leg in 0..3 {
    ///     m += model.leg_mass_matrix_at(&cfg, leg).unwrap();
    /// }
    /// assert!((m - model.mass_matrix_at(&cfg).unwrap()).norm() < 1e-15);
    /// ```
    pub fn leg_mass_matrix_at(
        &self,
        cfg: &Configuration<T>,
        leg: usize,
    ) -> Result<Matrix3<T>, DynamicsError> {
        let leg = leg % LEGS;
        let (k0, _, _, _, k33) = self.leg_constants(leg);
        let st = cfg.leg(&self.geometry, leg)?;
        let LegMassTerms {
            phi_row,
            theta3_row,
            a,
            cross,
            ..
        } = self.leg_mass_terms(cfg, leg, &st);
        let mut m = phi_row * phi_row.transpose() * a + theta3_row * theta3_row.transpose() * k33;
        for r in 0..3 {
            m[(leg, r)] += cross[r];
            m[(r, leg)] += cross[r];
        }
        m[(leg, leg)] += k0;
        if m.iter().all(|v| v.is_finite()) {
            Ok(m)
        } else {
            Err(KinematicsError::Singular.into())
        }
    }

    /// C(θ, θ̇): velocity-product torques, N·m (4.3.1): the inverse dynamics
    /// with θ̈ = 0, g = 0, F = 0 (section 4.3). No gravity. Control tick.
    pub fn bias_forces(
        &self,
        theta: &Vector3<T>,
        theta_dot: &Vector3<T>,
    ) -> Result<Vector3<T>, DynamicsError> {
        check_finite(theta_dot)?;
        let cfg = self.configuration(theta)?;
        Ok(self.mass_and_bias(&cfg, Some(theta_dot))?.1)
    }

    /// G(θ): gravity torques, N·m (4.3.1): the torques that hold the
    /// mechanism at rest, ∂U/∂θ. Runs the forward kinematics; when the
    /// platform position is already known use [`DeltaModel::gravity_torques_at`].
    /// Control tick.
    pub fn gravity_torques(&self, theta: &Vector3<T>) -> Result<Vector3<T>, DynamicsError> {
        let cfg = self.configuration(theta)?;
        self.gravity_at(&cfg)
    }

    /// G at a known platform position `x`, m (consistent with `theta`, e.g.
    /// from the state estimator), N·m; see [`DeltaModel::gravity_at`].
    /// Control tick.
    pub fn gravity_torques_at(
        &self,
        x: &Vector3<T>,
        theta: &Vector3<T>,
    ) -> Result<Vector3<T>, DynamicsError> {
        check_finite(x)?;
        check_finite(theta)?;
        self.gravity_at(&Configuration::at(&self.geometry, x, theta)?)
    }

    /// G at a [`Configuration`], N·m, in closed form. Each rod's height
    /// follows from the platform's: the rod direction's Z component is
    /// cos φ_i cos θ_i3 = (Z − a_1 cos θ_i1)/a_2, so the potential energy
    /// U = Σ U_i + m_p g Z is
    /// Σ_i (k_1 − k_r a_1/a_2) cos θ_i1 + (Σ_i k_r/a_2 + m_p g) Z, with
    /// k_1 = g (m_1 d_1 + m_r a_1) and k_r = g m_r d (each leg's own a_1, a_2,
    /// m_1, m_r), and G = ∂U/∂θ = −(k_1 − k_r a_1/a_2)_i sin θ_i +
    /// (Σ_i k_r/a_2 + m_p g) Jᵀ e_z (3 k_r/a_2 for the symmetric Delta).
    /// The same as Σ Φ_iᵀ G_i + m_p g Jᵀ e_z of section 4.3 (tests), without
    /// any leg quantity. Control tick (a dozen multiplications).
    pub fn gravity_at(&self, cfg: &Configuration<T>) -> Result<Vector3<T>, DynamicsError> {
        self.gravity_constants().torques_at(cfg)
    }

    /// The constants of [`DeltaModel::gravity_at`], computed once: the
    /// controller keeps them from its configuration (they change only with
    /// the model's parameters) and its tick needs only
    /// [`GravityConstants::torques_at`]. Offline.
    pub fn gravity_constants(&self) -> GravityConstants<T> {
        let g = &self.geometry;
        let mut joint = [T::zero(); LEGS];
        let mut per_height = [T::zero(); LEGS];
        for leg in 0..LEGS {
            let (k1, kr) = self.leg_gravity_constants(leg);
            per_height[leg] = kr / g.rod_of(leg);
            joint[leg] = k1 - per_height[leg] * g.lower_arm_of(leg);
        }
        GravityConstants {
            joint_nm: joint,
            // For a symmetric Delta the sum is k_r/a_2 + k_r/a_2 + k_r/a_2,
            // which rounds exactly as 3 k_r/a_2 (the first addition is exact).
            platform_n: per_height[0]
                + per_height[1]
                + per_height[2]
                + self.inertia.platform_mass_kg * self.gravity_m_per_s2,
        }
    }

    /// Jᵀ(θ): maps a force on the platform, N, to joint torques, N·m, so that
    /// τ_ext = Jᵀ F (4.3.1), with J of (3.6.8). Control tick.
    pub fn external_force_map(&self, theta: &Vector3<T>) -> Result<Matrix3<T>, DynamicsError> {
        Ok(self.configuration(theta)?.jacobian.transpose())
    }

    /// M, C, G and Jᵀ of (4.3.1) at one state in a single pass (one forward
    /// kinematics). Control tick.
    pub fn equation_terms(
        &self,
        theta: &Vector3<T>,
        theta_dot: &Vector3<T>,
    ) -> Result<EquationTerms<T>, DynamicsError> {
        let cfg = self.configuration(theta)?;
        self.equation_terms_at(&cfg, theta_dot)
    }

    /// M, C, G and Jᵀ of (4.3.1) at a [`Configuration`], in closed form:
    /// the leg maps Φ_i from the rod directions
    /// (Φ_i (`Configuration::passive_rows`)), M = Σ Φ_iᵀ M_i Φ_i + m_p JᵀJ,
    /// C = Σ Φ_iᵀ (M_i q̈_i⁰ + C_i) + m_p Jᵀ ẍ⁰ with the platform and leg
    /// accelerations at θ̈ = 0 (ẍ⁰ = U⁻¹ r from the twice-differentiated
    /// closure, q̈_i⁰ projected from the rod's acceleration), G of
    /// [`DeltaModel::gravity_at`]. No 3×3 solve, no trigonometry beyond the
    /// configuration's; three square roots (the rods' cos θ_i3). Control
    /// tick.
    pub fn equation_terms_at(
        &self,
        cfg: &Configuration<T>,
        theta_dot: &Vector3<T>,
    ) -> Result<EquationTerms<T>, DynamicsError> {
        check_finite(theta_dot)?;
        let (mass, bias_nm) = self.mass_and_bias(cfg, Some(theta_dot))?;
        Ok(EquationTerms {
            mass,
            bias_nm,
            gravity_nm: self.gravity_at(cfg)?,
            force_map: cfg.jacobian.transpose(),
        })
    }

    /// Forward dynamics θ̈ = M⁻¹(Γ + Jᵀ F − C − G) (4.3.2), rad/s², for joint
    /// angles `theta`, rad, rates `theta_dot`, rad/s, actuator torques
    /// `tau_nm`, N·m, and an external force on the platform `f_ext_n`, N.
    /// Unlike the printed `funcaoDinamicaDireta` (whose `q=0` should read
    /// `q=O`, ERRATA) M, C, G are evaluated at the actual configuration.
    /// Control tick.
    ///
    /// ```
    /// use delta_core::dynamics::DeltaModel;
    /// use delta_core::nalgebra::Vector3;
    ///
    /// let model = DeltaModel::<f64>::default();
    /// let theta = Vector3::new(0.98, 0.98, 0.98);
    /// let zero = Vector3::zeros();
    /// // Holding the gravity torques keeps the mechanism still.
    /// let g = model.gravity_torques(&theta).unwrap();
    /// let acc = model.forward_dynamics(&theta, &zero, &g, &zero).unwrap();
    /// assert!(acc.norm() < 1e-9);
    /// // Released, it falls: the links tilt outwards (θ̈ > 0).
    /// let acc = model.forward_dynamics(&theta, &zero, &zero, &zero).unwrap();
    /// assert!(acc.iter().all(|a| *a > 0.0));
    /// ```
    pub fn forward_dynamics(
        &self,
        theta: &Vector3<T>,
        theta_dot: &Vector3<T>,
        tau_nm: &Vector3<T>,
        f_ext_n: &Vector3<T>,
    ) -> Result<Vector3<T>, DynamicsError> {
        let cfg = self.configuration(theta)?;
        self.forward_dynamics_at(&cfg, theta_dot, tau_nm, f_ext_n)
    }

    /// [`DeltaModel::forward_dynamics`] at a [`Configuration`]: M, C, G in
    /// closed form and a closed-form LDLᵀ solve. Control tick and plant
    /// simulation.
    pub fn forward_dynamics_at(
        &self,
        cfg: &Configuration<T>,
        theta_dot: &Vector3<T>,
        tau_nm: &Vector3<T>,
        f_ext_n: &Vector3<T>,
    ) -> Result<Vector3<T>, DynamicsError> {
        check_finite(tau_nm)?;
        check_finite(f_ext_n)?;
        let t = self.equation_terms_at(cfg, theta_dot)?;
        let rhs = tau_nm + t.force_map * f_ext_n - t.bias_nm - t.gravity_nm;
        solve_spd(&t.mass, &rhs).ok_or(DynamicsError::SingularMassMatrix)
    }

    // ---- inverse dynamics (section 4.2) ----------------------------------------

    /// Inverse dynamics of section 4.2: actuator torques Γ, N·m, that produce
    /// joint accelerations `theta_ddot`, rad/s², at `theta`, rad, and
    /// `theta_dot`, rad/s, with an external force `f_ext_n`, N, on the
    /// platform. See [`DeltaModel::inverse_dynamics_detailed`]. Control tick.
    pub fn inverse_dynamics(
        &self,
        theta: &Vector3<T>,
        theta_dot: &Vector3<T>,
        theta_ddot: &Vector3<T>,
        f_ext_n: &Vector3<T>,
    ) -> Result<Vector3<T>, DynamicsError> {
        Ok(self
            .inverse_dynamics_detailed(theta, theta_dot, theta_ddot, f_ext_n)?
            .torque_nm)
    }

    /// Inverse dynamics of section 4.2 with the interaction forces.
    ///
    /// 1. x from the forward kinematics, ẋ and ẍ from (3.7.1)-(3.7.3), the
    ///    leg coordinates q_i, q̇_i, q̈_i from (3.4.36)-(3.4.38), (3.7.14)-(3.7.15).
    /// 2. The passive rows (θ_i2, θ_i3, zero torque) of the leg equations
    ///    M_i q̈_i + C_i + G_i = τ_i − J_iᵀ F_iP (4.2.5) and the platform
    ///    equation m_p ẍ + m_p g e_z = F_ext + Σ F_iP (4.2.6) form the 9×9 system
    ///    (4.2.11)-(4.2.14) (with the (4.2.12) erratum J2(1,·) → J2(2,·)),
    ///    solved by LU.
    /// 3. τ_i1 = J_i(·,1)ᵀ F_iP + (M_i q̈_i + C_i + G_i)_1 (4.2.15)-(4.2.17).
    ///
    /// Control tick (fixed-size 9×9 LU, no allocation).
    pub fn inverse_dynamics_detailed(
        &self,
        theta: &Vector3<T>,
        theta_dot: &Vector3<T>,
        theta_ddot: &Vector3<T>,
        f_ext_n: &Vector3<T>,
    ) -> Result<InverseDynamics<T>, DynamicsError> {
        check_finite(theta)?;
        check_finite(theta_dot)?;
        check_finite(theta_ddot)?;
        check_finite(f_ext_n)?;
        let g = &self.geometry;
        let x = forward_kinematics(g, theta)?;
        let (x_dot, x_ddot) = platform_acceleration(g, &x, theta, theta_dot, theta_ddot)?;
        let pa = passive_angles(g, &x, theta)?;
        let zero = Vector3::zeros();
        let mut sys = SMatrix::<T, 9, 9>::zeros();
        let mut rhs = SVector::<T, 9>::zeros();
        let mut b = [zero; LEGS];
        let mut ji = [Matrix3::zeros(); LEGS];
        for leg in 0..LEGS {
            let q = Vector3::new(theta[leg], pa[leg].theta2_rad, pa[leg].theta3_rad);
            let (q_dot, q_ddot) = leg_rates(g, leg, &q, &x_dot, &x_ddot)?;
            // The leg's own θ̈_i1 is the input; leg_rates reproduces it.
            let q_ddot = Vector3::new(theta_ddot[leg], q_ddot[1], q_ddot[2]);
            let q_dot = Vector3::new(theta_dot[leg], q_dot[1], q_dot[2]);
            b[leg] = self.leg_mass_matrix(leg, &q) * q_ddot
                + self.leg_velocity_terms(leg, &q, &q_dot)
                + self.leg_gravity(leg, &q);
            let (jl, _) = leg_jacobian(g, leg, &q, &zero);
            ji[leg] = jl;
            for k in 0..2 {
                let row = 2 * leg + k;
                for c in 0..3 {
                    sys[(row, 3 * leg + c)] = -jl[(c, k + 1)];
                }
                rhs[row] = b[leg][k + 1];
            }
            for c in 0..3 {
                sys[(6 + c, 3 * leg + c)] = T::one();
            }
        }
        let mp = self.inertia.platform_mass_kg;
        let platform = x_ddot * mp + Vector3::new(T::zero(), T::zero(), mp * self.gravity_m_per_s2) - f_ext_n;
        for c in 0..3 {
            rhs[6 + c] = platform[c];
        }
        let f = sys.lu().solve(&rhs).ok_or(DynamicsError::SingularMassMatrix)?;
        let mut out = InverseDynamics {
            torque_nm: zero,
            interaction_force_n: [zero; LEGS],
        };
        for leg in 0..LEGS {
            let fl = Vector3::new(f[3 * leg], f[3 * leg + 1], f[3 * leg + 2]);
            out.interaction_force_n[leg] = fl;
            out.torque_nm[leg] = ji[leg].column(0).dot(&fl) + b[leg][0];
        }
        if out.torque_nm.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(DynamicsError::SingularMassMatrix)
        }
    }

    // ---- energy -------------------------------------------------------------------

    /// (kinetic, potential) energy of the mechanism, J: T = ½ θ̇ᵀ M θ̇ (legs,
    /// actuators and platform) and U = Σ U_i + m_p g Z relative to the base
    /// plane. For checks and simulations; control tick capable.
    pub fn energy(&self, theta: &Vector3<T>, theta_dot: &Vector3<T>) -> Result<(T, T), DynamicsError> {
        check_finite(theta_dot)?;
        let cfg = self.configuration(theta)?;
        let m = self.mass_matrix_at(&cfg)?;
        let kinetic = theta_dot.dot(&(m * theta_dot)) * real::<T>(0.5);
        let mut potential = self.inertia.platform_mass_kg * self.gravity_m_per_s2 * cfg.x_m.z;
        for (leg, st) in cfg.legs(&self.geometry)?.iter().enumerate() {
            potential += self.leg_potential(leg, st);
        }
        Ok((kinetic, potential))
    }
}

/// The sines and cosines of leg coordinates `q_leg` (for the q-based API).
fn leg_state<T: Real>(q_leg: &Vector3<T>) -> LegState<T> {
    let (s1, c1) = sin_cos(q_leg[0]);
    let (s2, c2) = sin_cos(q_leg[1]);
    let (s3, c3) = sin_cos(q_leg[2]);
    let (sp, cp) = sin_cos(q_leg[0] + q_leg[1]);
    LegState {
        sin_q: Vector3::new(s1, s2, s3),
        cos_q: Vector3::new(c1, c2, c3),
        sin_phi: sp,
        cos_phi: cp,
    }
}

crate::impl_cast!(Inertia {
    lower_link_mass_kg,
    rod_mass_kg,
    lower_link_com_m,
    rod_com_m,
    lower_link_inertia_x_kgm2,
    lower_link_inertia_y_kgm2,
    lower_link_inertia_z_kgm2,
    rod_inertia_x_kgm2,
    rod_inertia_y_kgm2,
    rod_inertia_z_kgm2,
    platform_mass_kg,
    actuator_inertia_kgm2,
    legs,
});
crate::impl_cast!(DeltaModel {
    geometry,
    inertia,
    gravity_m_per_s2
});

/// One leg's mass terms ([`DeltaModel::leg_mass_terms`]).
struct LegMassTerms<T: Real> {
    phi_row: Vector3<T>,
    theta3_row: Vector3<T>,
    a: T,
    b: T,
    d: T,
    cross: Vector3<T>,
}
