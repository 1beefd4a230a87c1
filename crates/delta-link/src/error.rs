//! [`LinkError`]: every way talking to a device can fail, keeping its
//! cause: opening the link, its bytes, the handshake, a command the device
//! refused or never acknowledged, the in-process device's configuration or
//! plant.

use std::fmt;
use std::io;
use std::time::Duration;

use delta_controller::ConfigError;
use delta_proto::{Command, ProtocolVersion, Refusal};
use delta_sim::{PlantFileError, SimError};

/// Why a link to a device failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum LinkError {
    /// The link could not be opened (missing port, QEMU not installed, no
    /// free socket, firmware build failed, …); the message says which and
    /// how to fix it.
    Open {
        /// The link (`qemu`, `serial:/dev/ttyACM0`, `pty`).
        link: String,
        /// What went wrong.
        reason: String,
    },
    /// Reading or writing the link failed.
    Io {
        /// The link.
        link: String,
        /// The I/O error.
        source: io::Error,
    },
    /// The device closed the link.
    Closed {
        /// The link.
        link: String,
    },
    /// Nothing answered the handshake within the wait.
    NoAnswer {
        /// The link.
        link: String,
        /// How long the host waited.
        waited: Duration,
    },
    /// The device speaks a protocol version this host does not support.
    Version {
        /// The link.
        link: String,
        /// The device's version.
        device: ProtocolVersion,
    },
    /// The device did not answer a request after every retransmission.
    Unanswered {
        /// The link.
        link: String,
        /// What was asked (e.g. "sensor frame 12").
        what: String,
        /// Transmissions made.
        attempts: u32,
    },
    /// The device answered something that breaks the protocol (a telemetry
    /// field that is not finite, a tick rate out of range, …).
    Protocol {
        /// The link.
        link: String,
        /// What was wrong, naming the field and the tick.
        reason: String,
    },
    /// A streaming device sent no telemetry within a generous deadline.
    Silent {
        /// The link.
        link: String,
        /// How long the host waited.
        waited: Duration,
    },
    /// The device refused a command.
    Refused {
        /// The command.
        command: Command,
        /// The device's reason.
        reason: Refusal,
    },
    /// The device never acknowledged a command.
    NotAcknowledged {
        /// The command.
        command: Command,
        /// Transmissions made.
        attempts: u32,
    },
    /// The link cannot do this (a host stall on a link without a protocol
    /// session, a lockstep tick count past the 32-bit sequence number).
    Unsupported {
        /// The link.
        link: String,
        /// What was asked, as the message says it.
        what: String,
    },
    /// The board reset (its watchdog or a fault handler) in lockstep step
    /// `step`: its session is gone.
    BoardReset {
        /// The link.
        link: String,
        /// The step.
        step: u64,
    },
    /// The host ended the session on purpose; the message says why.
    Cancelled(String),
    /// The in-process controller's configuration is invalid.
    Config(ConfigError),
    /// The plant simulator (on the host, lockstep) failed.
    Simulation(SimError),
    /// The host's plant could not be loaded (`DELTA_HAPTICS_PLANT`: the
    /// value, the file or a key of it is invalid).
    Plant(PlantFileError),
    /// A thread of the link (the emulated board's) could not start or
    /// panicked.
    Thread(String),
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { link, reason } => write!(f, "{link}: {reason}"),
            Self::Io { link, source } => write!(f, "{link}: {source}"),
            Self::Closed { link } => write!(f, "{link}: the device closed the link"),
            Self::BoardReset { link, step } => write!(f, "{link}: the board reset in step {step}"),
            Self::NoAnswer { link, waited } => write!(
                f,
                "no answer from {link} within {} s (is the device connected and running the delta-haptics firmware?)",
                waited.as_secs_f64()
            ),
            Self::Version { link, device } => write!(
                f,
                "{link}: protocol version mismatch: the device speaks {}.{}, this host {}.{} (oldest supported {}.{}); \
                 rebuild the firmware from this source tree",
                device.major,
                device.minor,
                delta_proto::PROTOCOL_VERSION.major,
                delta_proto::PROTOCOL_VERSION.minor,
                delta_proto::OLDEST_COMPATIBLE.major,
                delta_proto::OLDEST_COMPATIBLE.minor
            ),
            Self::Unanswered { link, what, attempts } => {
                write!(f, "{link}: no reply to {what} after {attempts} attempts")
            }
            Self::Protocol { link, reason } => write!(f, "{link}: {reason}"),
            Self::Silent { link, waited } => write!(
                f,
                "{link}: no telemetry from the streaming device within {:.0} s",
                waited.as_secs_f64()
            ),
            Self::Refused { command, reason } => {
                write!(f, "the device refused {}: {reason}", command.name())
            }
            Self::NotAcknowledged { command, attempts } => write!(
                f,
                "the device did not acknowledge {} after {attempts} attempts",
                command.name()
            ),
            Self::Unsupported { what, .. } => f.write_str(what),
            Self::Config(e) => e.fmt(f),
            Self::Simulation(e) => e.fmt(f),
            Self::Plant(e) => e.fmt(f),
            Self::Thread(m) | Self::Cancelled(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for LinkError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Config(e) => Some(e),
            Self::Simulation(e) => Some(e),
            Self::Plant(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ConfigError> for LinkError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl From<SimError> for LinkError {
    fn from(e: SimError) -> Self {
        Self::Simulation(e)
    }
}

impl From<PlantFileError> for LinkError {
    fn from(e: PlantFileError) -> Self {
        Self::Plant(e)
    }
}
