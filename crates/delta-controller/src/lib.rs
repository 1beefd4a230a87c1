//! The device's brain: state machine, estimation, control tick, safety and
//! telemetry of the Delta haptic display, `no_std` and allocation-free.
//!
//! * [`hal`]: the small hardware traits (encoders, motors, force sensor,
//!   clock, byte link) and a PWM + direction-pin motor adaptor over
//!   `embedded-hal` 1.0.
//! * [`Config`]: all settings in SI units with the dissertation's defaults.
//! * [`App`]: `tick(now_us, &Inputs) -> Outputs` and `handle(HostCommand)`,
//!   the state machine Boot → Homing → Idle ⇄ Active → Fault.
//! * [`Device`]: [`App`] wired to hardware through [`hal`] (firmware).
//! * `wire` (feature `proto`): conversions to and from the `delta-proto`
//!   messages and the device side of a processor-in-the-loop session.
//!
//! The scalar is `f32` (the MCU's type); the same code runs in the firmware
//! and in host simulation, deterministically.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod app;
pub mod config;
pub mod device;
pub mod estimator;
pub mod hal;
#[cfg(feature = "proto")]
pub mod wire;

pub use app::{
    voltage_to_duty, App, CommandError, FaultKind, HomingPhase, HostCommand, Inputs, Outputs, ParamId, State,
    StateId, Telemetry, RAW_STEP_FACTOR,
};
pub use config::{Config, ConfigError, HomingConfig, HomingMode};
pub use device::Device;
pub use estimator::{counts_to_rad, Estimate, Estimator};
pub use hal::DUTY_FULL_SCALE;
