//! `delta-link`: the host side of the link to a delta-haptics device,
//! below every front end (the `host-sim` binary, the host API `delta-api`,
//! the C library `libdhd`).
//!
//! * [`client::Client`]: the protocol (`delta-proto`) on any byte stream
//!   ([`client::Transport`]): a TCP socket (QEMU's UART), a serial port
//!   ([`serial`]), a pseudo-terminal ([`pty`]), an in-process device
//!   session ([`loopback`]), any of them through the fault injector
//!   ([`inject`]).
//! * [`DeviceLink`]: one trait for a controller across a link, implemented
//!   by the controller in this process ([`InProcess`]), the client, and the
//!   firmware in QEMU ([`qemu::QemuLink`]); [`Clocked`] drives one in
//!   lockstep with the plant simulator on the host or streaming on the
//!   device's own clock.
//! * [`LinkSpec`]: the one spelling of a link (`in-process`, `sim`,
//!   `sim:hand`, `qemu`, `pty`, `serial:PATH[@BAUD]`, `vboard`).
//! * [`emulator::Emulator`]: the board's streaming protocol, free running
//!   on a pseudo-terminal, for applications without a board.
//! * [`vboard`]: the stm32f407 image on the virtual board (a separate
//!   process: GPL-2.0 unicorn is never linked here), USART2 on a socket;
//!   [`board`]: the board-level outputs and injections such a link has.
//!
//! Every failure is a [`LinkError`].

pub mod board;
pub mod client;
pub mod clocking;
pub mod device;
pub mod emulator;
pub mod error;
pub mod inject;
pub mod loopback;
pub mod pty;
pub mod qemu;
pub mod serial;
pub mod spec;
pub mod vboard;

pub use client::{Client, ClientOptions, DeviceInfo, LinkStats, TickReply, Transport};
pub use clocking::{power_up_plant, Clocked, LinkInfo, TickOut};
pub use device::{DeviceLink, InProcess, WithInjector};
pub use error::LinkError;
pub use spec::{LinkSpec, SimUser, SpecError};
