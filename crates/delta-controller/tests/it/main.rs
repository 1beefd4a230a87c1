//! The controller's integration tests, one binary: the state machine and
//! commands (`app`), the hardware adaptors (`hal`), homing on the simulated
//! plant (`homing`), robustness against arbitrary inputs (`robustness`).
#![allow(clippy::field_reassign_with_default, clippy::needless_range_loop)]

mod app;
mod application;
mod common;
mod friction;
mod hal;
mod homing;
mod residual;
mod robustness;
mod stuck;
