//! Links between the simulated plant and a controller, one control tick at a
//! time (lockstep): in-process (software in the loop), over a serial link to
//! firmware in QEMU or on a board (processor in the loop).
//!
//! Every link carries the same things: host commands ([`HostCommand`]) and,
//! each tick, the sensor frame in and the duty cycles plus telemetry out. The
//! in-process link calls the very same `delta_controller::App` the firmware
//! runs, with the same `now_us = tick × period` clock, so the two can be
//! compared sample by sample.

pub mod proto_link;
pub mod pty;
pub mod qemu;
pub mod serial;

use delta_controller::{App, Config, HostCommand, Inputs, Telemetry};

use crate::sim::SensorFrame;

/// What a controller answers to one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickReply {
    /// Duty cycles, ±10000 = ±100 % of the supply.
    pub duty: [i16; 3],
    /// The controller's telemetry for this tick.
    pub telemetry: Telemetry,
}

/// A controller on the other side of a link.
pub trait DeviceLink {
    /// Delivers a host command; it takes effect before the next tick.
    fn command(&mut self, cmd: HostCommand) -> Result<(), String>;
    /// Runs one control tick at `now_us` with these sensor readings.
    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, String>;
    /// Human-readable name of the link ("in-process", "qemu", ...).
    fn name(&self) -> String;
    /// Link-level error counters (frames lost, CRC errors, ...) for the summary.
    fn link_errors(&self) -> u64 {
        0
    }
    /// Ends the session; returns what the device reported at exit (the
    /// firmware's tick cost under QEMU), if anything.
    fn finish(&mut self) -> Result<Option<String>, String> {
        Ok(None)
    }
}

/// Software in the loop: the controller app runs in this process.
#[derive(Debug)]
pub struct InProcess {
    app: App,
}

impl InProcess {
    /// Builds the app from its configuration.
    pub fn new(config: Config) -> Result<Self, String> {
        Ok(Self {
            app: App::new(config).map_err(|e| format!("controller config: {e}"))?,
        })
    }
}

impl DeviceLink for InProcess {
    fn command(&mut self, cmd: HostCommand) -> Result<(), String> {
        self.app
            .handle(cmd)
            .map_err(|e| format!("controller refused {cmd:?}: {e}"))
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, String> {
        let out = self.app.tick(
            now_us,
            &Inputs {
                encoder_counts: frame.encoder_counts,
                force_counts: frame.force_counts,
            },
        );
        Ok(TickReply {
            duty: out.duty,
            telemetry: out.telemetry,
        })
    }

    fn name(&self) -> String {
        "in-process".into()
    }
}
