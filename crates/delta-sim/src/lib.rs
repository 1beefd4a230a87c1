#![doc = include_str!("../README.md")]
//!
//! Plant simulator of the delta-haptics manipulator: the full nonlinear model of the
//! manipulator (dissertation section 6.3, (6.3.4)-(6.3.5), through
//! [`delta_core::plant::Plant`]) integrated with fixed-step RK4 inside each
//! 1 kHz control period, mechanical joint stops, the sensors as the device's
//! firmware sees them (quadrature encoders on the motor shafts, a quantised
//! and noisy force ADC), and scripted users that push on the handle.
//!
//! * [`plant_sim`]: [`PlantSim`], its configuration ([`SimConfig`], built
//!   from the same [`delta_proto::DeviceSpec`] as the controller's, so the
//!   plant's counts, ADC scale, PWM, supply and stops are the device's) and
//!   [`Truth`]; the sensors are read as a [`delta_proto::SensorFrame`];
//! * [`plant_file`]: the plant of a file or drawn from the build
//!   tolerances ([`PlantParams`], [`PlantSource`], the host API's
//!   [`PLANT_ENV`] variable);
//! * [`users`]: the [`User`] trait, the scripted push of section 7.1
//!   (Gráfico 1), a mass-spring-damper hand model tracking a moving set point,
//!   and the circular-XY-with-Z-strokes path of the experiments of section 9.1.
//!
//! Determinism: everything is `f64`, fixed-step and single-threaded, and the
//! only randomness (the force-sensor noise) comes from a seeded generator
//! implemented here ([`plant_sim::NoiseSource`]: SplitMix64 + Box–Muller), so
//! the same seed and inputs give bit-identical outputs on the same build, and
//! no dependency update can change the noise sequence of a recorded run.

pub mod as_built;
pub mod plant_file;
pub mod plant_sim;
pub mod users;

use std::fmt;

use delta_core::dynamics::DynamicsError;

pub use as_built::{AsBuilt, DrawnDevice, GearPlay, Tolerances, WindingHeating};
pub use plant_file::{plant_from_env, PlantFileError, PlantParams, PlantSource, PLANT_ENV};
pub use plant_sim::{NoiseSource, PlantFaults, PlantSim, SimConfig, StopContact, Truth, DEFAULT_MAX_STEP_S};
pub use users::{
    CircleWithStrokes, FromActivation, HandModel, HandParams, NoUser, ScriptedPush, SetPointPath, User,
    Waypoints, SECTION_7_1_START_M,
};

/// Why the simulator refused a configuration or could not advance.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is out of range; the message names it.
    InvalidConfig(String),
    /// The device spec is invalid.
    Spec(delta_proto::SpecError),
    /// The model could not be evaluated (unreachable, singular or
    /// non-assemblable configuration) at simulated time `t_s`.
    Model {
        /// Simulated time at the start of the failing sub-step, s.
        t_s: f64,
        /// What the model reported.
        source: DynamicsError,
    },
    /// The state became NaN or infinite at simulated time `t_s`.
    NonFiniteState {
        /// Simulated time at the end of the failing sub-step, s.
        t_s: f64,
    },
    /// The user model returned a NaN or infinite force at `t_s`.
    NonFiniteUserForce {
        /// Simulated time of the request, s.
        t_s: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidConfig(m) => write!(f, "simulator configuration: {m}"),
            Self::Spec(e) => write!(f, "simulator configuration: {e}"),
            Self::Model { t_s, source } => write!(f, "plant model failed at t = {t_s:.6} s: {source}"),
            Self::NonFiniteState { t_s } => {
                write!(f, "plant state became NaN or infinite at t = {t_s:.6} s")
            }
            Self::NonFiniteUserForce { t_s } => {
                write!(f, "user model returned a NaN or infinite force at t = {t_s:.6} s")
            }
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Spec(e) => Some(e),
            Self::Model { source, .. } => Some(source),
            _ => None,
        }
    }
}
