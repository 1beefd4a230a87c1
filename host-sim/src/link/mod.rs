//! Links between the simulated plant and a controller, one control tick at a
//! time (lockstep): in-process (software in the loop), or the protocol
//! [`Client`] over a socket to firmware in QEMU, a serial port or a
//! pseudo-terminal (processor in the loop).
//!
//! Every link carries the same things: host commands ([`Command`]) and,
//! each tick, the [`SensorFrame`] in and the [`TickReply`] (drive plus
//! telemetry) out. The in-process link calls the very same
//! `delta_controller::App` the firmware runs, with the same
//! `now_us = tick × period` clock, so the two can be compared sample by
//! sample.

pub mod emulator;
pub mod inject;
pub mod loopback;
pub mod pty;
pub mod qemu;
pub mod serial;

use std::fmt;
use std::str::FromStr;

use std::sync::{Arc, Mutex};

use delta_controller::{App, Config};
use delta_proto::{Actuation, Command, SensorFrame};

pub use crate::client::TickReply;
use crate::client::{Client, Transport};
use crate::error::{HostError, LinkError};

/// A controller on the other side of a link.
pub trait DeviceLink {
    /// Delivers a command and waits until the controller confirmed it; it
    /// takes effect before the next tick.
    fn command(&mut self, command: Command) -> Result<(), HostError>;
    /// Runs one control tick at `now_us` with these sensor readings.
    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, HostError>;
    /// The link's name (`in-process`, `qemu`, `serial:/dev/ttyACM0`, …).
    fn name(&self) -> String;
    /// Link-level error counters (frames lost, CRC errors, ...) for the summary.
    fn link_errors(&self) -> u64 {
        0
    }
    /// Ends the session; returns what the device reported at exit (the
    /// firmware's tick cost under QEMU), if anything.
    fn finish(&mut self) -> Result<Option<String>, HostError> {
        Ok(None)
    }
    /// A host stall, one control period of it ([`Client::idle`]): the
    /// device has seen `idle_us` of silence; returns the drive it set on its
    /// own meanwhile (its link watchdog braking), if it did.
    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, HostError> {
        let _ = idle_us;
        Err(HostError::input(format!(
            "--link {} has no protocol session to stall",
            self.name()
        )))
    }
    /// The fault injector on the link's bytes, if there is one.
    fn injector(&self) -> Option<Arc<Mutex<inject::Plan>>> {
        None
    }
}

/// A link whose bytes pass through a fault injector (`--faults`).
pub struct WithInjector {
    /// The link.
    pub link: Box<dyn DeviceLink>,
    /// Its injector's plan.
    pub plan: Arc<Mutex<inject::Plan>>,
}

impl fmt::Debug for WithInjector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("WithInjector")
            .field("link", &self.link.name())
            .field("plan", &self.plan)
            .finish()
    }
}

impl DeviceLink for WithInjector {
    fn command(&mut self, command: Command) -> Result<(), HostError> {
        self.link.command(command)
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, HostError> {
        self.link.tick(now_us, frame)
    }

    fn name(&self) -> String {
        self.link.name()
    }

    fn link_errors(&self) -> u64 {
        self.link.link_errors()
    }

    fn finish(&mut self) -> Result<Option<String>, HostError> {
        self.link.finish()
    }

    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, HostError> {
        self.link.idle(idle_us)
    }

    fn injector(&self) -> Option<Arc<Mutex<inject::Plan>>> {
        Some(Arc::clone(&self.plan))
    }
}

/// Software in the loop: the controller app runs in this process.
#[derive(Debug)]
pub struct InProcess {
    app: App,
}

impl InProcess {
    /// Builds the app from its configuration.
    pub fn new(config: Config) -> Result<Self, HostError> {
        Ok(Self {
            app: App::new(config)?,
        })
    }

    /// The controller.
    pub fn app(&self) -> &App {
        &self.app
    }
}

impl DeviceLink for InProcess {
    fn command(&mut self, command: Command) -> Result<(), HostError> {
        self.app.handle(&command).map_err(|e| HostError::Refused {
            command,
            reason: e.refusal(),
        })
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, HostError> {
        let out = self.app.tick(now_us, frame);
        Ok(TickReply {
            actuation: out.actuation,
            telemetry: out.telemetry,
        })
    }

    fn name(&self) -> String {
        "in-process".into()
    }
}

impl<S: Transport> DeviceLink for Client<S> {
    fn command(&mut self, command: Command) -> Result<(), HostError> {
        Client::command(self, command)
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, HostError> {
        let period = self.period_us();
        if now_us % period != 0 {
            return Err(LinkError::Protocol {
                link: self.name().to_owned(),
                reason: format!("now_us {now_us} is not a multiple of the device period {period} µs"),
            }
            .into());
        }
        let seq = u32::try_from(now_us / period)
            .map_err(|_| HostError::input("run too long for the tick counter"))?;
        Ok(self.exchange(seq, frame)?)
    }

    fn name(&self) -> String {
        Client::name(self).to_owned()
    }

    fn link_errors(&self) -> u64 {
        self.stats().total()
    }

    fn finish(&mut self) -> Result<Option<String>, HostError> {
        self.exit()?;
        Ok(None)
    }

    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, HostError> {
        Ok(Client::idle(self, idle_us)?)
    }
}

/// Where the controller runs (`--link`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSpec {
    /// `in-process`: the controller app in this process (software in the loop).
    InProcess,
    /// `qemu`: the firmware in `qemu-system-arm`, started by host-sim.
    Qemu,
    /// `serial:PATH[@BAUD]`: a device on a serial port.
    Serial(serial::SerialSpec),
    /// `pty`: a virtual serial port for the device to connect to.
    Pty,
}

impl LinkSpec {
    /// True for the links to a device with its own built-in configuration.
    pub fn is_device(&self) -> bool {
        !matches!(self, Self::InProcess)
    }
}

impl FromStr for LinkSpec {
    type Err = String;

    /// Parses `in-process`, `qemu`, `pty` or `serial:PATH[@BAUD]`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "in-process" => Ok(Self::InProcess),
            "qemu" => Ok(Self::Qemu),
            "pty" => Ok(Self::Pty),
            _ if s.starts_with("serial:") => serial::parse_link_spec(s).map(Self::Serial),
            other => Err(format!(
                "unknown link '{other}' (expected in-process, qemu, pty or serial:PATH[@BAUD])"
            )),
        }
    }
}

impl fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InProcess => f.write_str("in-process"),
            Self::Qemu => f.write_str("qemu"),
            Self::Pty => f.write_str("pty"),
            Self::Serial(s) => write!(f, "serial:{}@{}", s.path, s.baud),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_specs_parse_and_print() {
        assert_eq!("in-process".parse(), Ok(LinkSpec::InProcess));
        assert_eq!("qemu".parse(), Ok(LinkSpec::Qemu));
        assert_eq!("pty".parse(), Ok(LinkSpec::Pty));
        let s: LinkSpec = "serial:/dev/ttyACM0@921600".parse().unwrap();
        assert_eq!(s.to_string(), "serial:/dev/ttyACM0@921600");
        assert!(s.is_device() && !LinkSpec::InProcess.is_device());
        let e = "tcp:1".parse::<LinkSpec>().unwrap_err();
        assert!(e.contains("unknown link 'tcp:1'"), "{e}");
    }
}
