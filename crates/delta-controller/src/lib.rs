#![doc = include_str!("../README.md")]
//!
//! The device's brain: state machine, estimation, control tick, safety and
//! telemetry of the Delta haptic display, `no_std` and allocation-free.
//!
//! * [`hal`]: the small hardware traits (encoders, motors, force sensor,
//!   clock, byte link) and a PWM + direction-pin motor adaptor over
//!   `embedded-hal` 1.0.
//! * [`Config`]: all settings in SI units; the electrical interface is the
//!   protocol crate's [`delta_proto::DeviceSpec`], shared with the plant
//!   simulator.
//! * [`App`]: `tick(now_us, &SensorFrame) -> Outputs` and commands
//!   (`planner` / `prepare` / `commit`, or `handle`), the state machine
//!   Boot → Homing → Idle ⇄ Active → Fault. Its inputs and outputs are the
//!   protocol's types ([`delta_proto::SensorFrame`],
//!   [`delta_proto::Actuation`], [`delta_proto::Telemetry`],
//!   [`delta_proto::Command`]).
//! * [`limits`]: the safety limits checked every tick; [`residual`]: the
//!   force sensor checked against the model (momentum observer).
//! * [`identify`]: the identification mode (excitation trajectory, its
//!   bounds, the streamed samples).
//! * [`Device`]: [`App`] wired to hardware through [`hal`] (firmware).
//! * [`session`]: the device side of a protocol session (QEMU firmware,
//!   host tests).
//! * The application modes ([`delta_core::control::Strategy::ForceCommand`]
//!   and [`delta_core::control::Strategy::LocalModel`]): [`force_command`]
//!   (the host's force stream, its age, the shared output stage),
//!   [`local_model`] (the double-buffered scene), [`specs`] (the
//!   specifications record).
//! * [`friction`]: the per-leg friction compensation of the rendering
//!   strategies (Coulomb with a velocity dead zone, gated by the user's
//!   power).
//!
//! The scalar is `f32` (the MCU's type); the same code runs in the firmware
//! and in host simulation, deterministically.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod app;
pub mod command;
pub mod config;
pub mod device;
pub mod estimator;
pub mod fault;
pub mod force_command;
pub mod friction;
pub mod hal;
pub mod homing;
pub mod identify;
pub mod joint_stops;
pub mod limits;
pub mod local_model;
pub mod residual;
pub mod session;
pub mod specs;
pub mod stages;
pub mod state;

pub use app::{App, Outputs};
pub use command::{CommandError, Pending, Planner};
pub use config::{Config, ConfigError, HomingConfig, HomingMode, OverrunDetection};
pub use device::Device;
pub use estimator::{counts_to_rad, Estimate, Estimator};
pub use fault::FaultKind;
pub use force_command::{ForceCommandConfig, ForceInput};
pub use friction::FrictionCompensation;
pub use homing::HomingPhase;
pub use joint_stops::JointStops;
pub use limits::{Limits, Monitor, ThermalModel};
pub use local_model::LocalModel;
pub use residual::ForceResidual;
pub use specs::FIRMWARE_VERSION;
pub use state::State;
