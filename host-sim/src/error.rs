//! [`HostError`]: every way a host-sim command can fail. It only combines
//! the errors of the layers below, each keeping its cause: a link's
//! [`LinkError`] (`delta-link`), the simulator's [`SimError`] and a plant
//! file's [`PlantFileError`] (`delta-sim`), the controller's
//! [`ConfigError`], `delta-core`'s kinematics, dynamics and control errors,
//! the analyses' [`PolesError`], [`LoopError`] (the stability sweep's
//! closed-loop runs) and [`IdentError`]
//! (`delta-research`), a plot's [`PlotError`] (`crate::plots`); what is
//! host-sim's own is an invalid argument, a parameter file, a file's I/O and
//! an identification run without data ([`IdentifyRunError`]).
//! The binary prints its first line (`error: ...`) and exits with code 2.

use std::fmt;
use std::io;
use std::path::PathBuf;

use delta_controller::ConfigError;
use delta_core::control::ControlError;
use delta_core::dynamics::DynamicsError;
use delta_core::KinematicsError;
use delta_link::LinkError;
use delta_research::closed_loop::LoopError;
use delta_research::identification::IdentError;
use delta_research::poles::PolesError;
use delta_sim::{PlantFileError, SimError};

use crate::plots::PlotError;

/// Why `host-sim identify`'s excitation run gave nothing to fit.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum IdentifyRunError {
    /// The device faulted during the run.
    Fault {
        /// Samples streamed before the fault.
        samples: usize,
        /// The device's fault flags (`Telemetry::fault_flags`, bit = wire code).
        fault_flags: u32,
    },
    /// The link's device is identifying but the link carries no samples.
    NoSamplesOnLink {
        /// The link's name.
        link: String,
    },
    /// The run did not reach its Done phase.
    DidNotEnd,
    /// The run streamed no samples.
    NoSamples,
    /// The run streamed no Tare samples.
    NoTareSamples,
}

impl fmt::Display for IdentifyRunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Fault { samples, fault_flags } => write!(
                f,
                "identification run ended in a fault after {samples} samples (fault flags {fault_flags:#x})"
            ),
            Self::NoSamplesOnLink { link } => write!(
                f,
                "the link {link} delivers no identification samples (its device is identifying)"
            ),
            Self::DidNotEnd => f.write_str("the identification run did not end"),
            Self::NoSamples => f.write_str("the identification run streamed no samples"),
            Self::NoTareSamples => f.write_str("the identification run streamed no tare samples"),
        }
    }
}

impl std::error::Error for IdentifyRunError {}

/// Why a host-sim command failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum HostError {
    /// A command-line argument or input value is invalid; the message names
    /// it and the accepted range.
    Input(String),
    /// A parameter file could not be read or is invalid.
    Params {
        /// The file.
        path: PathBuf,
        /// What is wrong (names the key).
        reason: String,
    },
    /// Reading or writing a file failed.
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// Rendering a plot failed.
    Plot(PlotError),
    /// The link to the device failed.
    Link(LinkError),
    /// The controller configuration is invalid.
    Config(ConfigError),
    /// The plant simulator failed.
    Simulation(SimError),
    /// A kinematic computation has no answer (unreachable, singular, …).
    Kinematics(KinematicsError),
    /// A dynamics computation has no answer.
    Dynamics(DynamicsError),
    /// A control-law computation failed.
    Control(ControlError),
    /// A plant file (`--plant`) or the draw of an as-built device failed.
    Plant(PlantFileError),
    /// The pole analysis of `analyze` failed (root finding, eigenvalues).
    Poles(PolesError),
    /// A closed-loop run of the stability sweep could not be made.
    ClosedLoop(LoopError),
    /// The identification's fit failed.
    Identification(IdentError),
    /// The identification run gave nothing to fit.
    Identify(IdentifyRunError),
}

impl HostError {
    /// An invalid input; `message` names it.
    pub fn input(message: impl Into<String>) -> Self {
        Self::Input(message.into())
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

impl fmt::Display for HostError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(m) => f.write_str(m),
            Self::Params { path, reason } => write!(f, "{}: {reason}", path.display()),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Plot(e) => e.fmt(f),
            Self::Link(e) => e.fmt(f),
            Self::Config(e) => e.fmt(f),
            Self::Simulation(e) => e.fmt(f),
            Self::Kinematics(e) => e.fmt(f),
            Self::Dynamics(e) => e.fmt(f),
            Self::Control(e) => e.fmt(f),
            Self::Plant(e) => e.fmt(f),
            Self::Poles(e) => e.fmt(f),
            Self::ClosedLoop(e) => e.fmt(f),
            Self::Identification(e) => e.fmt(f),
            Self::Identify(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for HostError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Link(e) => Some(e),
            Self::Config(e) => Some(e),
            Self::Simulation(e) => Some(e),
            Self::Kinematics(e) => Some(e),
            Self::Dynamics(e) => Some(e),
            Self::Control(e) => Some(e),
            Self::Plot(e) => Some(e),
            Self::Plant(e) => Some(e),
            Self::Poles(e) => Some(e),
            Self::ClosedLoop(e) => Some(e),
            Self::Identification(e) => Some(e),
            Self::Identify(e) => Some(e),
            Self::Input(_) | Self::Params { .. } => None,
        }
    }
}

/// `From` for each layer's error: `?` keeps the cause.
macro_rules! from_layer {
    ($($source:ty => $variant:ident),* $(,)?) => {
        $(impl From<$source> for HostError {
            fn from(e: $source) -> Self {
                Self::$variant(e)
            }
        })*
    };
}

from_layer! {
    LinkError => Link,
    SimError => Simulation,
    KinematicsError => Kinematics,
    DynamicsError => Dynamics,
    ControlError => Control,
    ConfigError => Config,
    PlotError => Plot,
    PlantFileError => Plant,
    PolesError => Poles,
    LoopError => ClosedLoop,
    IdentError => Identification,
    IdentifyRunError => Identify,
}

/// The result of host-sim operations.
pub type Result<T, E = HostError> = std::result::Result<T, E>;
