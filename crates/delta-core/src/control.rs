//! Control laws of the haptic display (dissertation chapter 5 and sections
//! 7.1-7.3; course notes 7.2, 9.2 and 9.3).
//!
//! Every strategy turns one [`Measurement`] into one [`Command`] per control
//! tick through the [`Controller`] trait:
//!
//! * [`ImpedanceController`] (5.1.4)-(5.1.8), (7.1.1)-(7.1.3): the
//!   environment effort E (V) of a [`WallScene`] at the measured (x, ẋ),
//!   U = Jᵀ E (+ G/α).
//! * [`AdmittanceController`] (5.2, 7.2): measured force → [`VirtualMass`] →
//!   position reference x_ref → lead/lag position compensators (7.2.4)-(7.2.7)
//!   on x_ref − x → E → U = Jᵀ E (+ G/α).
//! * [`ForceController`] (5.1.9)-(5.1.25), 7.3: F_ref from
//!   [`VirtualMassParams::reference_force`], lead/lag force compensators
//!   (7.3.4)-(7.3.7) on F_m − F_ref → E → U = Jᵀ E (+ G/α).
//! * [`ComputedTorqueController`] (course 9.3): τ = M(q)(q̈_d + K_d ė + K_p e)
//!   + C + G along a [`JointTrajectory`] (course 7.2), U = τ/α.
//! * [`PdGravityController`] (course 9.2): τ = K_p e − K_d q̇ + G(q), U = τ/α.
//!
//! * [`ModalController`] (7.4): the admittance scheme with a multivariable
//!   pole-placement position loop (poles −80, −60) on a 6-state reduced
//!   model (reduced by residualising the sensor states, not by the printed
//!   modal truncation; see the type's documentation).
//!
//! Units: E is the task-space effort in volts (the wall gains of 7.1 are V/m
//! and V·s/m, the compensator gains V/m and V/N), U the three motor voltages,
//! V, α the motor's N·m/V of (6.1.14). Output voltages are clamped to ±supply
//! when [`ControlParams::saturate_output`] is set. Nothing here allocates or
//! panics.

use core::fmt;

use crate::validate::{self, Invalid, Requirement};
use crate::Real;
use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::configuration::Configuration;
use crate::dynamics::{DeltaModel, DynamicsError, GravityConstants};
use crate::environment::{Environment, EnvironmentError, VirtualMass, VirtualMassParams, WallScene};
use crate::error::KinematicsError;
use crate::filters::{Discretisation, FilterError, FirstOrder, LeadLag, PerAxis};
use crate::kinematics::{inverse_kinematics, physical_root};
use crate::motor::MotorParams;
use crate::passivity::{PassivityController, PassivityParams};
use crate::plant::Plant;
use crate::real;
use crate::sensor::SensorParams;

/// One tick's sensor data after state estimation (base frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T: Real> {
    /// θ, x (forward kinematics of θ), the Jacobian and the leg states: the
    /// tick's kinematic configuration, computed once by the estimator.
    pub configuration: Configuration<T>,
    /// θ̇: actuated joint rates, rad/s.
    pub theta_dot_rad_per_s: Vector3<T>,
    /// ẋ: platform velocity (J θ̇ of the filtered θ̇, 7.3), m/s.
    pub x_dot_m_per_s: Vector3<T>,
    /// ẍ: platform acceleration (filtered second derivative, 7.3), m/s².
    pub x_ddot_m_per_s2: Vector3<T>,
    /// F_m: force the user applies on the platform (force sensor), N.
    pub force_n: Vector3<T>,
}

impl<T: Real> Measurement<T> {
    /// A measurement at rest at `configuration` with no force.
    pub fn at_rest(configuration: Configuration<T>) -> Self {
        Self {
            configuration,
            theta_dot_rad_per_s: Vector3::zeros(),
            x_dot_m_per_s: Vector3::zeros(),
            x_ddot_m_per_s2: Vector3::zeros(),
            force_n: Vector3::zeros(),
        }
    }

    /// θ: actuated joint angles, rad.
    pub fn theta_rad(&self) -> Vector3<T> {
        self.configuration.theta_rad
    }

    /// x: platform position, m.
    pub fn x_m(&self) -> Vector3<T> {
        self.configuration.x_m
    }

    fn is_finite(&self) -> bool {
        [
            &self.configuration.theta_rad,
            &self.configuration.x_m,
            &self.theta_dot_rad_per_s,
            &self.x_dot_m_per_s,
            &self.x_ddot_m_per_s2,
            &self.force_n,
        ]
        .iter()
        .all(|v| finite3(v))
    }
}

/// One tick's output: the motor voltages plus references for telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T: Real> {
    /// U: voltages of the three motors, V (saturated to ±supply when
    /// [`ControlParams::saturate_output`]).
    pub voltage_v: Vector3<T>,
    /// Position reference of the tick, m (x_ref of the admittance loop, the
    /// desired position of the joint-space laws, the measured x otherwise).
    pub reference_x_m: Vector3<T>,
    /// Force reference of the tick, N (F_ref of the force loop, the measured
    /// force for the admittance loop, zero otherwise).
    pub reference_force_n: Vector3<T>,
    /// E: task-space effort before the Jᵀ mapping, V (zero for the
    /// joint-space laws).
    pub effort_v: Vector3<T>,
    /// Energy the passivity controller has dissipated since the law was
    /// built or reset, J (zero without it, [`ControlParams::passivity`]).
    pub passivity_dissipated_j: T,
}

/// Why a control tick (or a controller's construction) failed. On an error
/// the caller should command zero volts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ControlError {
    /// Kinematics failed (unreachable target, singular configuration, …).
    Kinematics(KinematicsError),
    /// The dynamics model failed.
    Dynamics(DynamicsError),
    /// A compensator could not be discretised.
    Filter(FilterError),
    /// Invalid environment parameters.
    Environment(EnvironmentError),
    /// A parameter is out of range; the field is named.
    Invalid(Invalid),
    /// The motor parameters are invalid.
    Motor(Invalid),
    /// The modal design has no solution: the named matrix of the reduced
    /// model is singular (`"sensor"`: A₂₂ of the sensor states, `"input"`:
    /// the input matrix B_θ).
    Design(&'static str),
    /// The measurement or `dt_s` is NaN/infinite (or `dt_s` ≤ 0).
    NonFinite,
    /// The strategy is not implemented.
    Unsupported(Strategy),
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Kinematics(e) => e.fmt(f),
            Self::Dynamics(e) => e.fmt(f),
            Self::Filter(e) => e.fmt(f),
            Self::Environment(e) => e.fmt(f),
            Self::Invalid(e) => write!(f, "control: {e}"),
            Self::Motor(e) => write!(f, "control: motor: {e}"),
            Self::Design(m) => write!(f, "control: modal design failed: singular {m} matrix"),
            Self::NonFinite => write!(f, "control: non-finite measurement or time step"),
            Self::Unsupported(s) => write!(f, "control: strategy {} is not implemented", s.name()),
        }
    }
}

impl core::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Kinematics(e) => Some(e),
            Self::Dynamics(e) => Some(e),
            Self::Filter(e) => Some(e),
            Self::Environment(e) => Some(e),
            Self::Invalid(e) | Self::Motor(e) => Some(e),
            _ => None,
        }
    }
}

impl From<KinematicsError> for ControlError {
    fn from(e: KinematicsError) -> Self {
        Self::Kinematics(e)
    }
}

impl From<DynamicsError> for ControlError {
    fn from(e: DynamicsError) -> Self {
        Self::Dynamics(e)
    }
}

impl From<FilterError> for ControlError {
    fn from(e: FilterError) -> Self {
        Self::Filter(e)
    }
}

impl From<Invalid> for ControlError {
    fn from(e: Invalid) -> Self {
        Self::Invalid(e)
    }
}

impl From<EnvironmentError> for ControlError {
    fn from(e: EnvironmentError) -> Self {
        Self::Environment(e)
    }
}

/// A control law run once per control tick.
pub trait Controller<T: Real> {
    /// Computes the command for measurement `m`, `dt_s` (s) after the
    /// previous tick. Control tick.
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError>;
    /// Clears the internal state (filters, virtual mass, trajectory clock).
    fn reset(&mut self);
}

/// The control strategies of the dissertation and the course notes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Strategy {
    /// Impedance control, 5.1 and 7.1.
    Impedance,
    /// Admittance control, 5.2 and 7.2.
    Admittance,
    /// Force control, 5.1.9-5.1.25 and 7.3.
    Force,
    /// Modal (multivariable pole placement) control, 7.4.
    Modal,
    /// Computed torque along a joint trajectory, course notes 9.3.
    ComputedTorque,
    /// PD with gravity compensation, course notes 9.2.
    PdGravity,
    /// Host-rendered haptics: gravity compensation plus the Cartesian force
    /// the host streams (rendered by the device app, `delta-controller`).
    ForceCommand,
    /// Device-rendered haptics of a scene the host uploads (the local
    /// model, [`crate::scene`]; rendered by the device app,
    /// `delta-controller`).
    LocalModel,
}

impl Strategy {
    /// All strategies, in declaration order.
    pub const ALL: [Strategy; 8] = [
        Strategy::Impedance,
        Strategy::Admittance,
        Strategy::Force,
        Strategy::Modal,
        Strategy::ComputedTorque,
        Strategy::PdGravity,
        Strategy::ForceCommand,
        Strategy::LocalModel,
    ];

    /// Kebab-case name: "impedance", "admittance", "force", "modal",
    /// "computed-torque", "pd-gravity", "force-command", "local-model".
    pub fn name(self) -> &'static str {
        match self {
            Self::Impedance => "impedance",
            Self::Admittance => "admittance",
            Self::Force => "force",
            Self::Modal => "modal",
            Self::ComputedTorque => "computed-torque",
            Self::PdGravity => "pd-gravity",
            Self::ForceCommand => "force-command",
            Self::LocalModel => "local-model",
        }
    }

    /// Parses a [`Strategy::name`] (exact match).
    pub fn from_name(name: &str) -> Option<Strategy> {
        Self::ALL.iter().copied().find(|s| s.name() == name)
    }

    /// True when this crate implements the strategy ([`AnyController`]):
    /// all but [`Strategy::ForceCommand`] and [`Strategy::LocalModel`],
    /// whose input streams from the host and which the device app renders.
    pub fn is_implemented(self) -> bool {
        !self.is_streaming()
    }

    /// True for the application modes, [`Strategy::ForceCommand`] and
    /// [`Strategy::LocalModel`]: their input streams from the host, so the
    /// device's link watchdog is tighter in them.
    pub fn is_streaming(self) -> bool {
        matches!(self, Self::ForceCommand | Self::LocalModel)
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Time law of a rest-to-rest [`JointTrajectory`] (course notes 7.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Profile {
    /// Cubic s(τ) = 3τ² − 2τ³: zero velocity at both ends, acceleration
    /// jumps ±6/T² at the ends.
    Cubic,
    /// Quintic s(τ) = 10τ³ − 15τ⁴ + 6τ⁵: zero velocity and acceleration at
    /// both ends.
    #[default]
    Quintic,
}

/// Rest-to-rest joint-space trajectory q(t) = q0 + (q1 − q0) s(t/T)
/// (course notes 7.2), with the time law of [`Profile`]. Before t = 0 it
/// stays at q0, after t = T at q1, both at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTrajectory<T: Real> {
    /// Start, rad.
    pub q0_rad: Vector3<T>,
    /// End, rad.
    pub q1_rad: Vector3<T>,
    /// Duration T, s (> 0).
    pub duration_s: T,
    /// Time law.
    pub profile: Profile,
}

impl<T: Real> JointTrajectory<T> {
    /// A trajectory from `q0_rad` to `q1_rad` in `duration_s` (> 0, finite).
    pub fn new(
        q0_rad: Vector3<T>,
        q1_rad: Vector3<T>,
        duration_s: T,
        profile: Profile,
    ) -> Result<Self, ControlError> {
        if !(finite3(&q0_rad) && finite3(&q1_rad)) {
            return Err(ControlError::NonFinite);
        }
        if !(duration_s > T::zero() && duration_s.is_finite()) {
            return Err(ControlError::Invalid(Invalid::new(
                "duration_s",
                Requirement::Positive,
            )));
        }
        Ok(Self {
            q0_rad,
            q1_rad,
            duration_s,
            profile,
        })
    }

    /// A trajectory that holds `q_rad` (duration 1 s).
    pub fn hold(q_rad: Vector3<T>) -> Self {
        Self {
            q0_rad: q_rad,
            q1_rad: q_rad,
            duration_s: T::one(),
            profile: Profile::Quintic,
        }
    }

    /// (q rad, q̇ rad/s, q̈ rad/s²) at time `t_s`, s. Control tick.
    pub fn sample(&self, t_s: T) -> (Vector3<T>, Vector3<T>, Vector3<T>) {
        let d = self.q1_rad - self.q0_rad;
        if !(t_s > T::zero()) {
            return (self.q0_rad, Vector3::zeros(), Vector3::zeros());
        }
        if t_s >= self.duration_s {
            return (self.q1_rad, Vector3::zeros(), Vector3::zeros());
        }
        let tt = self.duration_s;
        let s = t_s / tt;
        let s2 = s * s;
        let s3 = s2 * s;
        let (p, dp, ddp) = match self.profile {
            Profile::Cubic => (
                real::<T>(3.0) * s2 - real::<T>(2.0) * s3,
                real::<T>(6.0) * s - real::<T>(6.0) * s2,
                real::<T>(6.0) - real::<T>(12.0) * s,
            ),
            Profile::Quintic => {
                let s4 = s3 * s;
                let s5 = s4 * s;
                (
                    real::<T>(10.0) * s3 - real::<T>(15.0) * s4 + real::<T>(6.0) * s5,
                    real::<T>(30.0) * s2 - real::<T>(60.0) * s3 + real::<T>(30.0) * s4,
                    real::<T>(60.0) * s - real::<T>(180.0) * s2 + real::<T>(120.0) * s3,
                )
            }
        };
        (self.q0_rad + d * p, d * (dp / tt), d * (ddp / (tt * tt)))
    }
}

/// Parameters of all strategies, with the dissertation's values where it
/// gives them: the settings every law shares, then one table per strategy
/// (TOML `[control]`, `[control.impedance]`, `[control.admittance]`, …).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct ControlParams<T: Real> {
    /// Add the gravity compensation G(θ)/α to the task-space laws (default
    /// true). The joint-space laws always include G.
    pub gravity_compensation: bool,
    /// Clamp the output voltages to ±[`MotorParams::supply_v`] (default true).
    pub saturate_output: bool,
    /// Rate the lead/lag compensators are discretised at (Tustin), Hz
    /// (1000, the dissertation's control rate). The `dt_s` passed to
    /// [`Controller::step`] should be 1/this.
    pub sample_rate_hz: T,
    /// [`Strategy::Impedance`].
    pub impedance: ImpedanceParams<T>,
    /// [`Strategy::Admittance`].
    pub admittance: AdmittanceParams<T>,
    /// [`Strategy::Force`].
    pub force: ForceParams<T>,
    /// [`Strategy::Modal`].
    pub modal: ModalParams<T>,
    /// [`Strategy::ComputedTorque`].
    pub computed_torque: ComputedTorqueParams<T>,
    /// [`Strategy::PdGravity`].
    pub pd_gravity: PdGravityParams<T>,
    /// The time-domain passivity observer and controller on the port of
    /// every environment rendering (impedance walls, admittance and modal
    /// virtual mass, force reference); off by default.
    pub passivity: PassivityParams<T>,
}

/// [`ImpedanceController`]: the rendered environment.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct ImpedanceParams<T: Real> {
    /// The walls of 7.1 (8·10⁴ V/m, 4000 V·s/m).
    pub walls: WallScene<T>,
}

/// [`AdmittanceController`]: the virtual mass and the position loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct AdmittanceParams<T: Real> {
    /// The virtual mass and its walls of 7.2 (m_v = 0.05 kg, K_v = 80000
    /// N/m, b_v = 100 N·s/m).
    pub virtual_mass: VirtualMassParams<T>,
    /// Position compensators (X, Y, Z), (7.2.4)-(7.2.7): G = 79100 V/m.
    pub compensators: [LeadLag<T>; 3],
}

/// [`ForceController`]: the force reference and the force loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct ForceParams<T: Real> {
    /// The virtual system whose force is the reference of 7.3 (same values
    /// as the admittance virtual mass).
    pub virtual_mass: VirtualMassParams<T>,
    /// Force compensators (X, Y, Z), (7.3.4)-(7.3.7): G = 220 V/N.
    pub compensators: [LeadLag<T>; 3],
    /// Share of the motors' stall torque α·supply (per joint, after
    /// gravity's) the force reference may ask for (0.9; not in the
    /// dissertation, whose F_ref reached 30 N at contact, more than the
    /// motors can give).
    pub max_force_fraction: T,
}

/// [`ModalController`]: the virtual mass and the pole placement of 7.4.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct ModalParams<T: Real> {
    /// The virtual mass that gives the position reference (as admittance).
    pub virtual_mass: VirtualMassParams<T>,
    /// Closed-loop poles, rad/s (7.4: −80 and −60, each three times). Both
    /// must be negative.
    pub poles_rad_per_s: [T; 2],
    /// Platform position the linear model is taken at, m (the rest position
    /// (0, 0, 0.091) of chapter 7).
    pub operating_point_m: Vector3<T>,
}

/// [`ComputedTorqueController`] (not in the dissertation).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct ComputedTorqueParams<T: Real> {
    /// K_p, 1/s² (400: ω_n = 20 rad/s).
    pub kp_per_s2: T,
    /// K_d, 1/s (40: critically damped with K_p = 400).
    pub kd_per_s: T,
    /// Time law of [`ComputedTorqueController::move_to`] (quintic).
    pub profile: Profile,
}

/// [`PdGravityController`] (not in the dissertation).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        deserialize = "T: Real + serde::Deserialize<'de>",
        serialize = "T: Real + serde::Serialize"
    ))
)]
pub struct PdGravityParams<T: Real> {
    /// K_p, N·m/rad (0.5).
    pub kp_nm_per_rad: T,
    /// K_d, N·m·s/rad (0.02).
    pub kd_nm_s_per_rad: T,
}

impl<T: Real> Default for ControlParams<T> {
    fn default() -> Self {
        Self {
            gravity_compensation: true,
            saturate_output: true,
            sample_rate_hz: real(1000.0),
            impedance: ImpedanceParams::default(),
            admittance: AdmittanceParams::default(),
            force: ForceParams::default(),
            modal: ModalParams::default(),
            computed_torque: ComputedTorqueParams::default(),
            pd_gravity: PdGravityParams::default(),
            passivity: PassivityParams::default(),
        }
    }
}

impl<T: Real> Default for ImpedanceParams<T> {
    fn default() -> Self {
        Self {
            walls: WallScene::dissertation(),
        }
    }
}

/// m_v of the admittance and modal strategies, kg (0.2; the dissertation's
/// 0.05 kg makes the admittance loop unstable with a hand holding the
/// handle: the light mass turns the grip spring's force into reference
/// accelerations faster than the position loop follows).
pub const ADMITTANCE_VIRTUAL_MASS_KG: f64 = 0.2;

impl<T: Real> Default for AdmittanceParams<T> {
    /// Section 7.2's compensators; its virtual mass with m_v =
    /// [`ADMITTANCE_VIRTUAL_MASS_KG`] and our free-motion damping and
    /// workspace box ([`VirtualMassParams::default`]).
    fn default() -> Self {
        Self {
            virtual_mass: VirtualMassParams {
                mass_kg: real(ADMITTANCE_VIRTUAL_MASS_KG),
                ..VirtualMassParams::default()
            },
            compensators: LeadLag::position_compensators(),
        }
    }
}

impl<T: Real> Default for ForceParams<T> {
    /// Section 7.3's reference with a wall the loop can render on the
    /// encoder quantum and a proportional force loop (ours, see docs/haptic-rendering.md):
    ///
    /// * K_v = 2500 N/m (the effective stiffness of section 7.1's impedance
    ///   wall, α · 8·10⁴ V/m = 2537 N/m) instead of 80 000 N/m, whose
    ///   15 µm encoder quantum is a 1.2 N step of F_ref; b_v = 10 N·s/m
    ///   instead of 100 (the filtered velocity of one count is 3 mm/s:
    ///   0.3 N at 100 N·s/m);
    /// * the compensators keep section 7.3's G = 220 V/N but drop the lead
    ///   (τ_p = τ_z): its high-frequency gain G τ_z/τ_p = 1467 V/N turns
    ///   each 0.01 N count of the force ADC into 14.7 V, the ±12 V chatter.
    fn default() -> Self {
        let p = |tz: f64| LeadLag::from_time_constants(real(220.0), real(tz), real(tz));
        Self {
            virtual_mass: VirtualMassParams {
                stiffness_n_per_m: real(2500.0),
                damping_n_s_per_m: real(10.0),
                ..VirtualMassParams::default()
            },
            compensators: [p(0.002), p(0.002), p(0.0018)],
            max_force_fraction: real(0.9),
        }
    }
}

impl<T: Real> Default for ModalParams<T> {
    /// Section 7.4's poles and operating point; the admittance strategy's
    /// virtual mass (m_v = [`ADMITTANCE_VIRTUAL_MASS_KG`]).
    fn default() -> Self {
        Self {
            virtual_mass: AdmittanceParams::default().virtual_mass,
            poles_rad_per_s: [real(-80.0), real(-60.0)],
            operating_point_m: Vector3::new(T::zero(), T::zero(), real(0.091)),
        }
    }
}

impl<T: Real> Default for ComputedTorqueParams<T> {
    fn default() -> Self {
        Self {
            kp_per_s2: real(400.0),
            kd_per_s: real(40.0),
            profile: Profile::Quintic,
        }
    }
}

impl<T: Real> Default for PdGravityParams<T> {
    fn default() -> Self {
        Self {
            kp_nm_per_rad: real(0.5),
            kd_nm_s_per_rad: real(0.02),
        }
    }
}

impl<T: Real> ControlParams<T> {
    /// The dissertation's laws exactly: section 7.2's virtual mass
    /// (m_v = 0.05 kg, no free-motion damping, no workspace box) for the
    /// admittance and modal strategies, section 7.3's reference (K_v =
    /// 80 000 N/m, b_v = 100 N·s/m) and lead compensators for the force
    /// strategy, its reference unbounded; no passivity control. `Default`
    /// is the project's (see docs/haptic-rendering.md).
    pub fn dissertation() -> Self {
        let d = Self::default();
        Self {
            admittance: AdmittanceParams {
                virtual_mass: VirtualMassParams::dissertation(),
                ..d.admittance
            },
            force: ForceParams {
                virtual_mass: VirtualMassParams::dissertation(),
                compensators: LeadLag::force_compensators(),
                max_force_fraction: real(1.0e9),
            },
            modal: ModalParams {
                virtual_mass: VirtualMassParams::dissertation(),
                ..d.modal
            },
            ..d
        }
    }

    /// The virtual mass whose position is `strategy`'s reference
    /// (admittance, force, modal); `None` for the others.
    pub fn virtual_mass_of(&self, strategy: Strategy) -> Option<&VirtualMassParams<T>> {
        match strategy {
            Strategy::Admittance => Some(&self.admittance.virtual_mass),
            Strategy::Force => Some(&self.force.virtual_mass),
            Strategy::Modal => Some(&self.modal.virtual_mass),
            _ => None,
        }
    }

    /// Applies `f` to the virtual mass of every strategy that has one
    /// (admittance, force, modal), e.g. to set m_v for all of them.
    pub fn for_each_virtual_mass(&mut self, mut f: impl FnMut(&mut VirtualMassParams<T>)) {
        f(&mut self.admittance.virtual_mass);
        f(&mut self.force.virtual_mass);
        f(&mut self.modal.virtual_mass);
    }

    /// Checks the rate, the environments, the compensators and the gains.
    pub fn validate(&self) -> Result<(), ControlError> {
        validate::positive("sample_rate_hz", self.sample_rate_hz)?;
        self.impedance.walls.validate()?;
        for vm in [
            &self.admittance.virtual_mass,
            &self.force.virtual_mass,
            &self.modal.virtual_mass,
        ] {
            vm.validate()?;
        }
        for c in self
            .admittance
            .compensators
            .iter()
            .chain(self.force.compensators.iter())
        {
            c.validate()?;
        }
        for (name, v) in [
            ("kp_per_s2", self.computed_torque.kp_per_s2),
            ("kd_per_s", self.computed_torque.kd_per_s),
            ("kp_nm_per_rad", self.pd_gravity.kp_nm_per_rad),
            ("kd_nm_s_per_rad", self.pd_gravity.kd_nm_s_per_rad),
        ] {
            validate::non_negative(name, v)?;
        }
        for p in self.modal.poles_rad_per_s {
            validate::negative("poles_rad_per_s", p)?;
        }
        validate::finite3("operating_point_m", &self.modal.operating_point_m)?;
        self.passivity.validate()?;
        validate::positive("force.max_force_fraction", self.force.max_force_fraction)?;
        Ok(())
    }
}

fn finite3<T: Real>(v: &Vector3<T>) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// The force that drives a virtual mass this tick: the measured F_m, minus
/// the passivity controller's damper on the mass's velocity (admittance
/// port: the observer pairs F_m with the platform's displacement) while the
/// platform or the reference is on a wall.
fn admittance_port<T: Real>(
    pc: &mut PassivityController<T>,
    output: &OutputStage<T>,
    mass: &VirtualMass<T>,
    m: &Measurement<T>,
    dt_s: T,
) -> Vector3<T> {
    if !pc.enabled() {
        return m.force_n;
    }
    output.observe(pc, m, dt_s);
    let p = mass.params();
    let in_contact = p.contacts(&m.configuration.x_m).iter().any(Option::is_some)
        || p.workspace_contacts(&mass.position_m())
            .iter()
            .any(Option::is_some);
    let v = mass.velocity_m_per_s();
    let alpha = pc.damping(&v, in_contact, dt_s);
    pc.hold(&m.force_n);
    m.force_n - v * alpha
}

fn check_tick<T: Real>(m: &Measurement<T>, dt_s: T) -> Result<(), ControlError> {
    if m.is_finite() && dt_s > T::zero() && dt_s.is_finite() {
        Ok(())
    } else {
        Err(ControlError::NonFinite)
    }
}

/// The output stage every law shares: the Jᵀ mapping of a task-space
/// effort, the gravity compensation, U = τ/α and the saturation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OutputStage<T: Real> {
    model: DeltaModel<T>,
    /// `model`'s gravity constants, kept from construction (the model
    /// does not change after it): the tick computes G from them alone.
    gravity: GravityConstants<T>,
    motor: MotorParams<T>,
    gravity_compensation: bool,
    saturate_output: bool,
}

impl<T: Real> OutputStage<T> {
    fn new(model: DeltaModel<T>, motor: MotorParams<T>, p: &ControlParams<T>) -> Result<Self, ControlError> {
        model.validate()?;
        motor.validate().map_err(ControlError::Motor)?;
        Ok(Self {
            gravity: model.gravity_constants(),
            model,
            motor,
            gravity_compensation: p.gravity_compensation,
            saturate_output: p.saturate_output,
        })
    }

    /// U = Jᵀ E (+ G(θ)/α), V.
    fn task_voltage(&self, m: &Measurement<T>, effort_v: &Vector3<T>) -> Result<Vector3<T>, ControlError> {
        let mut u = m.configuration.jacobian.transpose() * effort_v;
        if self.gravity_compensation {
            let g = self.gravity.torques_at(&m.configuration)?;
            u += g / self.motor.alpha_nm_per_v();
        }
        Ok(u)
    }

    /// U = Jᵀ E + G/α with the gravity torques `gravity_nm` already
    /// computed (zero when the compensation is off), V.
    fn task_voltage_with(
        &self,
        m: &Measurement<T>,
        effort_v: &Vector3<T>,
        gravity_nm: &Vector3<T>,
    ) -> Vector3<T> {
        m.configuration.jacobian.transpose() * effort_v + gravity_nm / self.motor.alpha_nm_per_v()
    }

    /// G(θ) when the compensation is on, else zero, N·m.
    fn gravity_nm(&self, m: &Measurement<T>) -> Result<Vector3<T>, ControlError> {
        Ok(if self.gravity_compensation {
            self.gravity.torques_at(&m.configuration)?
        } else {
            Vector3::zeros()
        })
    }

    /// The passivity observer's update for this tick: the platform position
    /// and the device's joint damping β and dry friction n c (credited when
    /// so configured).
    fn observe(&self, pc: &mut PassivityController<T>, m: &Measurement<T>, dt_s: T) {
        pc.observe(
            &m.configuration.x_m,
            &m.configuration.theta_rad,
            self.motor.beta_nm_s_per_rad(),
            self.motor.gear_ratio * self.motor.dry_friction_nm,
            dt_s,
        );
    }

    /// The largest share s ∈ [0, 1] of the platform force `force_n` (N) the
    /// motors can deliver at this configuration: |(Jᵀ s F)_i| + |G_i| ≤
    /// `fraction` · α · supply on every joint. Control tick.
    fn deliverable_share(
        &self,
        m: &Measurement<T>,
        force_n: &Vector3<T>,
        gravity_nm: &Vector3<T>,
        fraction: T,
    ) -> T {
        let tau = m.configuration.jacobian.transpose() * force_n;
        let limit = fraction * self.motor.alpha_nm_per_v() * self.motor.supply_v;
        let mut share = T::one();
        for i in 0..3 {
            let need = tau[i].abs();
            let mut avail = limit - gravity_nm[i].abs();
            if avail < T::zero() {
                avail = T::zero();
            }
            if need > avail && need > T::zero() {
                let s = avail / need;
                if s < share {
                    share = s;
                }
            }
        }
        share
    }

    /// U = τ/α, V.
    fn torque_voltage(&self, tau_nm: &Vector3<T>) -> Vector3<T> {
        tau_nm / self.motor.alpha_nm_per_v()
    }

    fn finish(&self, u: Vector3<T>) -> Result<Vector3<T>, ControlError> {
        if !finite3(&u) {
            return Err(ControlError::NonFinite);
        }
        Ok(if self.saturate_output {
            u.map(|v| self.motor.saturate_v(v))
        } else {
            u
        })
    }
}

/// Impedance control (5.1.4)-(5.1.8), (7.1.1)-(7.1.3): E = effort of the
/// [`WallScene`] at the measured (x, ẋ) (zero in free space, K d − C ẋ·n̂
/// along the wall normal in contact, so it pushes out of the wall),
/// U = Jᵀ E + G(θ)/α. With [`ControlParams::passivity`] the rendered force
/// α E passes through the [`PassivityController`] (impedance port: the
/// damper −α_pc ẋ while in contact and the observed energy is negative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceController<T: Real> {
    output: OutputStage<T>,
    walls: WallScene<T>,
    passivity: PassivityController<T>,
}

impl<T: Real> ImpedanceController<T> {
    /// Builds the controller. Offline.
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            output: OutputStage::new(model, motor, params)?,
            walls: params.impedance.walls,
            passivity: PassivityController::new(params.passivity),
        })
    }
}

impl<T: Real> Controller<T> for ImpedanceController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        let r = self.walls.evaluate(&m.configuration.x_m, &m.x_dot_m_per_s);
        let mut e = r.effort;
        if self.passivity.enabled() {
            // The effort E (V) renders the force F = α E on the platform
            // (U = Jᵀ E, τ = α U = Jᵀ (α E)).
            let alpha = self.output.motor.alpha_nm_per_v();
            self.output.observe(&mut self.passivity, m, dt_s);
            let f = self
                .passivity
                .render(&(e * alpha), &m.x_dot_m_per_s, r.any_contact(), dt_s);
            e = f / alpha;
        }
        let u = self.output.task_voltage(m, &e)?;
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: m.configuration.x_m,
            reference_force_n: Vector3::zeros(),
            effort_v: e,
            passivity_dissipated_j: self.passivity.dissipated_j(),
        })
    }

    fn reset(&mut self) {
        self.passivity.reset();
    }
}

/// Admittance control (5.2, 7.2, Figure 37): the measured force drives the
/// [`VirtualMass`] (contact case from the platform position,
/// [`VirtualMass::step_at`]), whose position is the reference x_ref of the
/// per-axis lead/lag position compensators C_i (7.2.4)-(7.2.7), Tustin at
/// [`ControlParams::sample_rate_hz`]: E_i = C_i(x_ref,i − x_i),
/// U = Jᵀ E + G(θ)/α.
///
/// On the first tick after construction or [`Controller::reset`] the virtual
/// mass is placed at rest at the measured x and then advanced by `dt_s`.
///
/// The reference stays physical: the virtual mass has the free-motion
/// damping [`VirtualMassParams::free_damping_n_s_per_m`] (bounded drift
/// under an unopposed force) and lives inside the workspace box
/// [`VirtualMassParams::workspace`]. With [`ControlParams::passivity`] the
/// passivity controller (admittance port: measured force F_m, platform
/// displacement) adds a damper −α_pc ẋ_ref to the force on the mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdmittanceController<T: Real> {
    output: OutputStage<T>,
    mass: VirtualMass<T>,
    compensators: PerAxis<FirstOrder<T>>,
    passivity: PassivityController<T>,
    started: bool,
}

impl<T: Real> AdmittanceController<T> {
    /// Builds the controller (discretises the compensators). Offline.
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            output: OutputStage::new(model, motor, params)?,
            mass: VirtualMass::new(params.admittance.virtual_mass, Vector3::zeros())?,
            compensators: PerAxis::lead_lag(
                &params.admittance.compensators,
                params.sample_rate_hz,
                Discretisation::Tustin,
            )?,
            passivity: PassivityController::new(params.passivity),
            started: false,
        })
    }

    /// The virtual mass (its state is the position reference).
    pub fn virtual_mass(&self) -> &VirtualMass<T> {
        &self.mass
    }
}

impl<T: Real> Controller<T> for AdmittanceController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        if !self.started {
            self.mass.set_state(m.configuration.x_m, Vector3::zeros());
            self.started = true;
        }
        let force = admittance_port(&mut self.passivity, &self.output, &self.mass, m, dt_s);
        let (x_ref, _) = self.mass.step_at(&force, &m.configuration.x_m, dt_s);
        let e = self.compensators.step(&(x_ref - m.configuration.x_m));
        let u = self.output.task_voltage(m, &e)?;
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: x_ref,
            reference_force_n: m.force_n,
            effort_v: e,
            passivity_dissipated_j: self.passivity.dissipated_j(),
        })
    }

    fn reset(&mut self) {
        self.compensators.reset();
        self.passivity.reset();
        self.started = false;
    }
}

/// Force control (5.1.9)-(5.1.25), 7.3: F_ref =
/// [`VirtualMassParams::reference_force`] at the measured (x, ẋ, ẍ) (the
/// estimator's filtered derivatives), per-axis lead/lag force compensators
/// C_i (7.3.4)-(7.3.7), Tustin: E_i = C_i(F_m,i − F_ref,i), U = Jᵀ E + G(θ)/α.
///
/// Sign: the error is F_m − F_ref, as in (5.1.11). The printed force plants
/// (7.3.1)-(7.3.3) (effort E → measured force F_m) have negative gains
/// (−3170, −3927): pushing the platform along +E unloads the user's hand.
/// With F_m − F_ref the loop is stable (poles near the printed −1120,
/// −1170 ± 1020i, see [`LeadLag::force_x`]); with F_ref − F_m it is not.
/// Physically: a user who pushes harder than the virtual system needs
/// (F_m > F_ref) gets E along the push, so the platform yields.
///
/// References stay physical: F_ref is scaled down (direction kept) to what
/// the motors can deliver at the tick's configuration
/// ([`ForceParams::max_force_fraction`] of α·supply per joint, gravity's
/// share included); the default wall is one the loop can render on a 15 µm
/// encoder quantum ([`ForceParams::default`]). With
/// [`ControlParams::passivity`] the passivity controller adds a damper
/// α_pc ẋ to F_ref while in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceController<T: Real> {
    output: OutputStage<T>,
    reference: VirtualMassParams<T>,
    compensators: PerAxis<FirstOrder<T>>,
    max_force_fraction: T,
    passivity: PassivityController<T>,
}

impl<T: Real> ForceController<T> {
    /// Builds the controller (discretises the compensators). Offline.
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            output: OutputStage::new(model, motor, params)?,
            reference: params.force.virtual_mass,
            compensators: PerAxis::lead_lag(
                &params.force.compensators,
                params.sample_rate_hz,
                Discretisation::Tustin,
            )?,
            max_force_fraction: params.force.max_force_fraction,
            passivity: PassivityController::new(params.passivity),
        })
    }
}

impl<T: Real> Controller<T> for ForceController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        let x = &m.configuration.x_m;
        let mut f_ref = self
            .reference
            .reference_force(x, &m.x_dot_m_per_s, &m.x_ddot_m_per_s2);
        if self.passivity.enabled() {
            self.output.observe(&mut self.passivity, m, dt_s);
            let in_contact = self.reference.contacts(x).iter().any(Option::is_some);
            let alpha = self.passivity.damping(&m.x_dot_m_per_s, in_contact, dt_s);
            self.passivity.hold(&m.force_n);
            // A damper on the virtual system: the user must push harder
            // along the motion.
            f_ref += m.x_dot_m_per_s * alpha;
        }
        let g = self.output.gravity_nm(m)?;
        f_ref *= self
            .output
            .deliverable_share(m, &f_ref, &g, self.max_force_fraction);
        let e = self.compensators.step(&(m.force_n - f_ref));
        let u = self.output.task_voltage_with(m, &e, &g);
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: m.configuration.x_m,
            reference_force_n: f_ref,
            effort_v: e,
            passivity_dissipated_j: self.passivity.dissipated_j(),
        })
    }

    fn reset(&mut self) {
        self.compensators.reset();
        self.passivity.reset();
    }
}

/// Computed torque (course notes 9.3): with e = q_d − q, ė = q̇_d − q̇,
/// τ = M(q)(q̈_d + K_d ė + K_p e) + C(q, q̇) + G(q), U = τ/α. On the exact
/// model the error obeys ë + K_d ė + K_p e = 0.
///
/// The trajectory clock starts at 0 with [`Self::set_trajectory`] /
/// [`Self::move_to`] and advances by `dt_s` after each tick (the first tick
/// samples t = 0). Without a trajectory the controller holds the joint
/// angles measured at its first tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorqueController<T: Real> {
    output: OutputStage<T>,
    kp_per_s2: T,
    kd_per_s: T,
    profile: Profile,
    trajectory: Option<JointTrajectory<T>>,
    time_s: T,
}

impl<T: Real> ComputedTorqueController<T> {
    /// Builds the controller. Offline.
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            output: OutputStage::new(model, motor, params)?,
            kp_per_s2: params.computed_torque.kp_per_s2,
            kd_per_s: params.computed_torque.kd_per_s,
            profile: params.computed_torque.profile,
            trajectory: None,
            time_s: T::zero(),
        })
    }

    /// Follows `trajectory` from t = 0.
    pub fn set_trajectory(&mut self, trajectory: JointTrajectory<T>) {
        self.trajectory = Some(trajectory);
        self.time_s = T::zero();
    }

    /// The active trajectory, if any.
    pub fn trajectory(&self) -> Option<&JointTrajectory<T>> {
        self.trajectory.as_ref()
    }

    /// Time on the trajectory clock, s.
    pub fn time_s(&self) -> T {
        self.time_s
    }

    /// Plans a rest-to-rest joint-space move (profile
    /// [`ComputedTorqueParams::profile`]) from `theta_now_rad` to the inverse
    /// kinematics of `x_target_m` in `duration_s`, like Force Dimension's
    /// `drdMoveTo`. Errors: unreachable target, bad duration.
    pub fn move_to(
        &mut self,
        theta_now_rad: &Vector3<T>,
        x_target_m: &Vector3<T>,
        duration_s: T,
    ) -> Result<(), ControlError> {
        let q1 = inverse_kinematics(&self.output.model.geometry, x_target_m)?;
        let traj = JointTrajectory::new(*theta_now_rad, q1, duration_s, self.profile)?;
        self.set_trajectory(traj);
        Ok(())
    }
}

impl<T: Real> Controller<T> for ComputedTorqueController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        let traj = *self
            .trajectory
            .get_or_insert(JointTrajectory::hold(m.configuration.theta_rad));
        let (qd, qd_dot, qd_ddot) = traj.sample(self.time_s);
        let e = qd - m.configuration.theta_rad;
        let e_dot = qd_dot - m.theta_dot_rad_per_s;
        let terms = self
            .output
            .model
            .equation_terms_at(&m.configuration, &m.theta_dot_rad_per_s)?;
        let v = qd_ddot + e_dot * self.kd_per_s + e * self.kp_per_s2;
        let tau = terms.mass * v + terms.bias_nm + terms.gravity_nm;
        let u = self.output.torque_voltage(&tau);
        let x_ref = physical_root(&self.output.model.geometry, &qd).unwrap_or(m.configuration.x_m);
        self.time_s += dt_s;
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: x_ref,
            reference_force_n: Vector3::zeros(),
            effort_v: Vector3::zeros(),
            passivity_dissipated_j: T::zero(),
        })
    }

    fn reset(&mut self) {
        self.trajectory = None;
        self.time_s = T::zero();
    }
}

/// PD with gravity compensation (course notes 9.2): with e = q_d − q,
/// τ = K_p e − K_d q̇ + G(q), U = τ/α. Asymptotically stable at q_d for any
/// K_p, K_d > 0 (Lyapunov, course 9.2). Without a target it holds the joint
/// angles measured at its first tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGravityController<T: Real> {
    output: OutputStage<T>,
    kp_nm_per_rad: T,
    kd_nm_s_per_rad: T,
    target_rad: Option<Vector3<T>>,
}

impl<T: Real> PdGravityController<T> {
    /// Builds the controller. Offline.
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            output: OutputStage::new(model, motor, params)?,
            kp_nm_per_rad: params.pd_gravity.kp_nm_per_rad,
            kd_nm_s_per_rad: params.pd_gravity.kd_nm_s_per_rad,
            target_rad: None,
        })
    }

    /// Sets the joint target q_d, rad.
    pub fn set_target_joint(&mut self, q_rad: Vector3<T>) -> Result<(), ControlError> {
        if !finite3(&q_rad) {
            return Err(ControlError::NonFinite);
        }
        self.target_rad = Some(q_rad);
        Ok(())
    }

    /// Sets the target from a platform position, m (inverse kinematics).
    pub fn set_target_position(&mut self, x_m: &Vector3<T>) -> Result<(), ControlError> {
        let q = inverse_kinematics(&self.output.model.geometry, x_m)?;
        self.set_target_joint(q)
    }

    /// The joint target, rad.
    pub fn target_rad(&self) -> Option<Vector3<T>> {
        self.target_rad
    }
}

impl<T: Real> Controller<T> for PdGravityController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        let qd = *self.target_rad.get_or_insert(m.configuration.theta_rad);
        let g = self.output.gravity.torques_at(&m.configuration)?;
        let tau = (qd - m.configuration.theta_rad) * self.kp_nm_per_rad
            - m.theta_dot_rad_per_s * self.kd_nm_s_per_rad
            + g;
        let u = self.output.torque_voltage(&tau);
        let x_ref = physical_root(&self.output.model.geometry, &qd).unwrap_or(m.configuration.x_m);
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: x_ref,
            reference_force_n: Vector3::zeros(),
            effort_v: Vector3::zeros(),
            passivity_dissipated_j: T::zero(),
        })
    }

    fn reset(&mut self) {
        self.target_rad = None;
    }
}

/// Multivariable pole placement on a reduced 6-state model (7.4, Figure 49),
/// used as the position loop of the admittance scheme: the measured force
/// drives the [`VirtualMass`] as in [`AdmittanceController`], its
/// (x_ref, ẋ_ref) is mapped to joint space (θ_ref by inverse kinematics,
/// θ̇_ref = J⁻¹ ẋ_ref) and U = G(θ)/α − K [θ − θ_ref; θ̇ − θ̇_ref].
///
/// # Design (offline, in [`ModalController::new`])
///
/// 1. The 12-state model of 6.3 ([`crate::plant::Plant`]: mechanism, motors,
///    force sensor) is linearised at rest at
///    [`ModalParams::operating_point_m`], without dry friction (the
///    linear model (6.3.8) has none; the smoothed tanh would add n c/ω_s of
///    damping), inputs: the three voltages.
/// 2. Order reduction 12 → 6 eliminating the six fast sensor poles. The
///    dissertation truncates the modal form (x = T x*, keeping the six
///    dominant modes, F_m, H_r); this implementation instead residualises the
///    sensor states (singular perturbation: ṡ_sensor = 0), which removes the
///    same fast poles and keeps the physical state (θ, θ̇) so that no modal
///    observer is needed: A_r = A₁₁ − A₁₂ A₂₂⁻¹ A₂₁, B_r = B₁ − A₁₂ A₂₂⁻¹ B₂.
///    This is a deviation from the printed procedure in the reduction step
///    only; the reduced model's closed-loop poles are the printed ones.
///    On the full 12-state linear model the same gain gives six dominant
///    poles near −66 ± 12i (|s|² within 6 % of 80·60) and six fast, stable
///    sensor poles near −750 ± 1245i (tests/control.rs).
/// 3. A_r = `[[0, I], [A_θ, A_θ̇]]`, B_r = `[[0], [B_θ]]`, so the gain
///    K = B_θ⁻¹ [A_θ + p₁p₂ I, A_θ̇ − (p₁ + p₂) I] gives
///    A_r − B_r K = `[[0, I], [−p₁p₂ I, (p₁ + p₂) I]]`: every joint has the
///    poles p₁ = −80 and p₂ = −60 rad/s (7.4).
///
/// The gain is fixed (computed at the operating point); G(θ)/α is evaluated
/// at the measured state every tick (always, regardless of
/// [`ControlParams::gravity_compensation`], since the linear design assumes
/// it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalController<T: Real> {
    output: OutputStage<T>,
    mass: VirtualMass<T>,
    passivity: PassivityController<T>,
    gain: SMatrix<T, 3, 6>,
    reduced_a: SMatrix<T, 6, 6>,
    reduced_b: SMatrix<T, 6, 3>,
    started: bool,
}

impl<T: Real> ModalController<T> {
    /// Designs the controller (linearisation, reduction, pole placement) for
    /// the mechanism `model`, the motors `motor` and the force sensor
    /// `sensor`. Offline (fixed-size, no allocation).
    pub fn new(
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
        sensor: SensorParams<T>,
    ) -> Result<Self, ControlError> {
        params.validate()?;
        let mut design_motor = motor;
        design_motor.dry_friction_nm = T::zero();
        let full = Plant {
            model,
            motor: design_motor,
            sensor,
            legs: [crate::legs::LegParams::none(); crate::LEGS],
        };
        let (s0, u0) = full.rest_state(&params.modal.operating_point_m)?;
        let (a, b, _, _) = full.linearise(&s0, &u0, &Vector3::zeros())?;
        let a11: SMatrix<T, 6, 6> = a.fixed_view::<6, 6>(0, 0).into_owned();
        let a12: SMatrix<T, 6, 6> = a.fixed_view::<6, 6>(0, 6).into_owned();
        let a21: SMatrix<T, 6, 6> = a.fixed_view::<6, 6>(6, 0).into_owned();
        let a22: SMatrix<T, 6, 6> = a.fixed_view::<6, 6>(6, 6).into_owned();
        let b1: SMatrix<T, 6, 3> = b.fixed_view::<6, 3>(0, 0).into_owned();
        let b2: SMatrix<T, 6, 3> = b.fixed_view::<6, 3>(6, 0).into_owned();
        let lu = a22.lu();
        let a22_a21 = lu.solve(&a21).ok_or(ControlError::Design("sensor"))?;
        let a22_b2 = lu.solve(&b2).ok_or(ControlError::Design("sensor"))?;
        let reduced_a = a11 - a12 * a22_a21;
        let reduced_b = b1 - a12 * a22_b2;
        let [p1, p2] = params.modal.poles_rad_per_s;
        let a_theta: Matrix3<T> = reduced_a.fixed_view::<3, 3>(3, 0).into_owned();
        let a_theta_dot: Matrix3<T> = reduced_a.fixed_view::<3, 3>(3, 3).into_owned();
        let b_theta: Matrix3<T> = reduced_b.fixed_view::<3, 3>(3, 0).into_owned();
        let b_inv = b_theta.try_inverse().ok_or(ControlError::Design("input"))?;
        let k_pos = b_inv * (a_theta + Matrix3::identity() * (p1 * p2));
        let k_vel = b_inv * (a_theta_dot - Matrix3::identity() * (p1 + p2));
        let mut gain = SMatrix::<T, 3, 6>::zeros();
        gain.fixed_view_mut::<3, 3>(0, 0).copy_from(&k_pos);
        gain.fixed_view_mut::<3, 3>(0, 3).copy_from(&k_vel);
        if !gain.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFinite);
        }
        let mut p = *params;
        p.gravity_compensation = true;
        Ok(Self {
            output: OutputStage::new(model, motor, &p)?,
            mass: VirtualMass::new(params.modal.virtual_mass, Vector3::zeros())?,
            passivity: PassivityController::new(params.passivity),
            gain,
            reduced_a,
            reduced_b,
            started: false,
        })
    }

    /// The state-feedback gain K (3×6, V/rad and V·s/rad) on [δθ; δθ̇].
    pub fn gain(&self) -> &SMatrix<T, 3, 6> {
        &self.gain
    }

    /// The reduced model (A_r 6×6, B_r 6×3) on the state [θ; θ̇].
    pub fn reduced_model(&self) -> (&SMatrix<T, 6, 6>, &SMatrix<T, 6, 3>) {
        (&self.reduced_a, &self.reduced_b)
    }

    /// The virtual mass (its state is the position reference).
    pub fn virtual_mass(&self) -> &VirtualMass<T> {
        &self.mass
    }
}

impl<T: Real> Controller<T> for ModalController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        check_tick(m, dt_s)?;
        if !self.started {
            self.mass.set_state(m.configuration.x_m, Vector3::zeros());
            self.started = true;
        }
        let force = admittance_port(&mut self.passivity, &self.output, &self.mass, m, dt_s);
        let (x_ref, v_ref) = self.mass.step_at(&force, &m.configuration.x_m, dt_s);
        let g = &self.output.model.geometry;
        let theta_ref = inverse_kinematics(g, &x_ref)?;
        let theta_dot_ref = Configuration::at(g, &x_ref, &theta_ref)?.joint_velocity(g, &v_ref)?;
        let mut err = SMatrix::<T, 6, 1>::zeros();
        err.fixed_rows_mut::<3>(0)
            .copy_from(&(m.configuration.theta_rad - theta_ref));
        err.fixed_rows_mut::<3>(3)
            .copy_from(&(m.theta_dot_rad_per_s - theta_dot_ref));
        let feedback: Vector3<T> = -(self.gain * err);
        let u = self.output.task_voltage(m, &Vector3::zeros())? + feedback;
        Ok(Command {
            voltage_v: self.output.finish(u)?,
            reference_x_m: x_ref,
            reference_force_n: m.force_n,
            effort_v: Vector3::zeros(),
            passivity_dissipated_j: self.passivity.dissipated_j(),
        })
    }

    fn reset(&mut self) {
        self.passivity.reset();
        self.started = false;
    }
}

/// Any implemented strategy behind one type (static dispatch, no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum AnyController<T: Real> {
    /// [`Strategy::Impedance`].
    Impedance(ImpedanceController<T>),
    /// [`Strategy::Admittance`].
    Admittance(AdmittanceController<T>),
    /// [`Strategy::Force`].
    Force(ForceController<T>),
    /// [`Strategy::ComputedTorque`].
    ComputedTorque(ComputedTorqueController<T>),
    /// [`Strategy::PdGravity`].
    PdGravity(PdGravityController<T>),
    /// [`Strategy::Modal`].
    Modal(ModalController<T>),
}

impl<T: Real> AnyController<T> {
    /// Builds the controller of `strategy` (the modal design uses the
    /// default [`SensorParams`]; use [`ModalController::new`] for others).
    /// Offline.
    pub fn new(
        strategy: Strategy,
        params: &ControlParams<T>,
        model: DeltaModel<T>,
        motor: MotorParams<T>,
    ) -> Result<Self, ControlError> {
        Ok(match strategy {
            Strategy::Impedance => Self::Impedance(ImpedanceController::new(params, model, motor)?),
            Strategy::Admittance => Self::Admittance(AdmittanceController::new(params, model, motor)?),
            Strategy::Force => Self::Force(ForceController::new(params, model, motor)?),
            Strategy::ComputedTorque => {
                Self::ComputedTorque(ComputedTorqueController::new(params, model, motor)?)
            }
            Strategy::PdGravity => Self::PdGravity(PdGravityController::new(params, model, motor)?),
            Strategy::Modal => Self::Modal(ModalController::new(
                params,
                model,
                motor,
                SensorParams::default(),
            )?),
            Strategy::ForceCommand | Strategy::LocalModel => return Err(ControlError::Unsupported(strategy)),
        })
    }

    /// The strategy this controller implements.
    pub fn strategy(&self) -> Strategy {
        match self {
            Self::Impedance(_) => Strategy::Impedance,
            Self::Admittance(_) => Strategy::Admittance,
            Self::Force(_) => Strategy::Force,
            Self::ComputedTorque(_) => Strategy::ComputedTorque,
            Self::PdGravity(_) => Strategy::PdGravity,
            Self::Modal(_) => Strategy::Modal,
        }
    }
}

impl<T: Real> Controller<T> for AnyController<T> {
    fn step(&mut self, m: &Measurement<T>, dt_s: T) -> Result<Command<T>, ControlError> {
        match self {
            Self::Impedance(c) => c.step(m, dt_s),
            Self::Admittance(c) => c.step(m, dt_s),
            Self::Force(c) => c.step(m, dt_s),
            Self::ComputedTorque(c) => c.step(m, dt_s),
            Self::PdGravity(c) => c.step(m, dt_s),
            Self::Modal(c) => c.step(m, dt_s),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Impedance(c) => c.reset(),
            Self::Admittance(c) => c.reset(),
            Self::Force(c) => c.reset(),
            Self::ComputedTorque(c) => c.reset(),
            Self::PdGravity(c) => c.reset(),
            Self::Modal(c) => c.reset(),
        }
    }
}

crate::impl_cast!(ControlParams {
    gravity_compensation,
    saturate_output,
    sample_rate_hz,
    impedance,
    admittance,
    force,
    modal,
    computed_torque,
    pd_gravity,
    passivity,
});
crate::impl_cast!(ImpedanceParams { walls });
crate::impl_cast!(AdmittanceParams {
    virtual_mass,
    compensators
});
crate::impl_cast!(ForceParams {
    virtual_mass,
    compensators,
    max_force_fraction
});
crate::impl_cast!(ModalParams {
    virtual_mass,
    poles_rad_per_s,
    operating_point_m
});
crate::impl_cast!(ComputedTorqueParams {
    kp_per_s2,
    kd_per_s,
    profile
});
crate::impl_cast!(PdGravityParams {
    kp_nm_per_rad,
    kd_nm_s_per_rad
});

impl<U> crate::cast::Cast<U> for Profile {
    type Output = Profile;
    fn cast_to(&self) -> Profile {
        *self
    }
}
