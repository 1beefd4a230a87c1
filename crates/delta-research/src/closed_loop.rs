//! What the closed-loop studies share ([`crate::stability`],
//! [`crate::wall_study`]): the device's controller app and the plant
//! simulator in lockstep in this process, no link, no real time; why such
//! a run cannot be made ([`LoopError`]) and the start of the run
//! ([`enable`]).

use std::fmt;

use delta_controller::{App, ConfigError};
use delta_core::KinematicsError;
use delta_proto::{Command, Refusal, SceneRefusal, Strategy};
use delta_sim::SimError;

/// Why a closed-loop study run could not be made.
#[derive(Debug)]
#[non_exhaustive]
pub enum LoopError {
    /// The wall study's K, B or push is not a finite number (K and B
    /// non-negative).
    Input {
        /// Stiffness asked for, N/m.
        stiffness_n_per_m: f64,
        /// Damping asked for, N·s/m.
        damping_n_s_per_m: f64,
        /// Push, N.
        push_n: f64,
    },
    /// The start posture or the contact point is not reachable.
    Kinematics(KinematicsError),
    /// The Jacobian is singular at the stability sweep's contact point.
    SingularJacobian,
    /// The controller refused its configuration.
    Config(ConfigError),
    /// The plant simulator (or the hand model) failed or refused its
    /// configuration.
    Simulation(SimError),
    /// The controller did not boot into Idle (the flags name the faults).
    Boot {
        /// `Telemetry::fault_flags` bits.
        fault_flags: u32,
    },
    /// The controller refused a command.
    Refused {
        /// The command.
        command: Command,
        /// The controller's reason.
        reason: Refusal,
    },
    /// The controller refused a scene.
    SceneRefused {
        /// The generation refused.
        generation: u32,
        /// Why.
        reason: SceneRefusal,
    },
}

impl fmt::Display for LoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input {
                stiffness_n_per_m,
                damping_n_s_per_m,
                push_n,
            } => write!(
                f,
                "wall study: K {stiffness_n_per_m} N/m, B {damping_n_s_per_m} N·s/m and push {push_n} N must be finite, K and B >= 0"
            ),
            Self::Kinematics(e) => write!(f, "closed-loop run: start posture: {e}"),
            Self::SingularJacobian => f.write_str("closed-loop run: the Jacobian is singular at the contact point"),
            Self::Config(e) => write!(f, "closed-loop run: {e}"),
            Self::Simulation(e) => write!(f, "closed-loop run: {e}"),
            Self::Boot { fault_flags } => write!(
                f,
                "closed-loop run: the controller did not boot into Idle (fault flags {fault_flags:#x})"
            ),
            Self::Refused { command, reason } => {
                write!(f, "closed-loop run: the controller refused {}: {reason}", command.name())
            }
            Self::SceneRefused { generation, reason } => {
                write!(f, "closed-loop run: scene {generation} refused: {reason:?}")
            }
        }
    }
}

impl std::error::Error for LoopError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Kinematics(e) => Some(e),
            Self::Config(e) => Some(e),
            Self::Simulation(e) => Some(e),
            _ => None,
        }
    }
}

impl From<KinematicsError> for LoopError {
    fn from(e: KinematicsError) -> Self {
        Self::Kinematics(e)
    }
}

impl From<SimError> for LoopError {
    fn from(e: SimError) -> Self {
        Self::Simulation(e)
    }
}

impl From<ConfigError> for LoopError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

/// Selects `strategy` and enables the controller `app` (Idle, homed).
pub fn enable(app: &mut App, strategy: Strategy) -> Result<(), LoopError> {
    for command in [Command::SelectStrategy(strategy), Command::Enable] {
        app.handle(&command).map_err(|e| LoopError::Refused {
            command,
            reason: e.refusal(),
        })?;
    }
    Ok(())
}
