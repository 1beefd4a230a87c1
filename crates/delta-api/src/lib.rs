#![doc = include_str!("../README.md")]
//!
//! Host API of the delta-haptics device: what a haptic application (a VR
//! cataract-surgery trainer, a CHAI3D-style loop) needs, in the shape
//! `open → calibrate → loop { position; set force }` at ≥ 1 kHz.
//!
//! * [`Device::open`] with `sim` (the plant simulator and the controller
//!   app in this process, in real time on the API's thread; `sim:hand`
//!   adds a scripted hand), `qemu` (the firmware in QEMU, processor in the
//!   loop) or `serial:PATH[@BAUD]` (a device on a serial port: the board,
//!   the emulated board of `host-sim emulate`, both streaming on their own
//!   clock, or the QEMU firmware on a pseudo-terminal, in lockstep). The
//!   same application code runs on all of them.
//! * Two modes ([`Mode`]): **force command** (the application renders:
//!   [`Device::set_force`], gravity compensation on the device, commands
//!   older than the specs' `max_command_age_ms` ramp to zero) and **local
//!   model** (the device renders a scene of planes, spheres and boxes the
//!   application updates with [`Device::set_scene`], at its own loop rate).
//! * Reads ([`Device::position`], [`Device::velocity`], [`Device::force`],
//!   [`Device::sample`] with its time stamps) return the newest state;
//!   [`Device::set_force`] never waits (the newest value wins).
//!
//! Positions and forces are in the device's base frame (Z up, SI units);
//! [`Specs::workspace_centre_m`](delta_proto::Specs::workspace_centre_m) is
//! the centre of the workspace.
//!
//! ```no_run
//! use delta_api::{Device, Mode};
//!
//! let dev = Device::open("sim")?;
//! dev.calibrate()?;
//! dev.set_mode(Mode::ForceCommand)?;
//! let centre = dev.specs().workspace_centre_m;
//! for _ in 0..1000 {
//!     let x = dev.position();
//!     // A 200 N/m spring to the centre.
//!     let f = [0, 1, 2].map(|k| -200.0 * (x[k] - f64::from(centre[k])));
//!     dev.set_force(f)?;
//!     std::thread::sleep(std::time::Duration::from_millis(1));
//! }
//! dev.close()?;
//! # Ok::<(), delta_api::ApiError>(())
//! ```

pub mod device;
pub mod error;
pub mod open;
pub mod stats;

pub use delta_link::{Clocked, LinkError, LinkInfo, LinkSpec, SimUser, TickOut};
pub use delta_proto::{HapticState, Material, Object, Shape, Specs};
pub use device::{Device, Latency, Mode, Sample, Status, WAIT};
pub use error::ApiError;
