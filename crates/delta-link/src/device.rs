//! [`DeviceLink`]: a controller on the other side of a link, one control
//! tick at a time: in-process ([`InProcess`], software in the loop), or the
//! protocol [`Client`] over a socket to firmware in QEMU, a serial port or
//! a pseudo-terminal (processor in the loop), or a free-running device
//! that streams its ticks (the board, the emulator).
//!
//! Every link carries the same things: host commands ([`Command`]), the
//! application modes (force commands, scenes, the specifications record)
//! and, each lockstep tick, the [`SensorFrame`] in and the [`TickReply`]
//! (drive plus telemetry) out. The in-process link calls the very same
//! `delta_controller::App` the firmware runs, with the same
//! `now_us = tick × period` clock, so the two can be compared sample by
//! sample. How a device is clocked (lockstep with a plant on the host, or
//! streaming on its own clock) is [`crate::clocking`].

use std::fmt;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use delta_controller::{App, Config};
use delta_proto::{
    Actuation, BoardId, Command, HapticState, Object, SceneRefusal, SensorFrame, Specs, Telemetry,
    PROTOCOL_VERSION,
};

use crate::client::{Client, DeviceInfo, LinkStats, TickReply, Transport};
use crate::error::LinkError;
use crate::inject;

/// A controller on the other side of a link.
pub trait DeviceLink {
    /// Delivers a command and waits until the controller confirmed it; it
    /// takes effect before the next tick.
    fn command(&mut self, command: Command) -> Result<(), LinkError>;
    /// Runs one lockstep control tick at `now_us` with these sensor readings.
    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, LinkError>;
    /// The link's name (`in-process`, `qemu`, `serial:/dev/ttyACM0`, …).
    fn name(&self) -> String;
    /// What the device said in its handshake.
    fn info(&self) -> DeviceInfo;
    /// The device's tick period, µs.
    fn period_us(&self) -> u64;
    /// Force command mode: the force `force_n` (N, base frame) numbered
    /// `seq` (not acknowledged; the newest number wins). Links without the
    /// application modes: [`LinkError::Unsupported`].
    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        let _ = (seq, force_n);
        Err(self.unsupported(format!("{}: no application modes", self.name())))
    }
    /// Local model: writes `objects` as scene `generation` and commits it.
    /// `Ok(Err(refusal))`: the device refused the scene.
    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        let _ = (generation, objects);
        Err(self.unsupported(format!("{}: no application modes", self.name())))
    }
    /// The device's specifications record.
    fn specs(&mut self) -> Result<Specs, LinkError> {
        Err(self.unsupported(format!("{}: no specifications record", self.name())))
    }
    /// The newest [`HapticState`] the device reported, if any.
    fn last_state(&self) -> Option<HapticState> {
        None
    }
    /// Link-level error counters (frames lost, CRC errors, ...) for the summary.
    fn link_errors(&self) -> u64 {
        0
    }
    /// The host-side counters of the protocol session, if there is one.
    fn stats(&self) -> Option<LinkStats> {
        None
    }
    /// Ends the session; returns what the device reported at exit (the
    /// firmware's tick cost under QEMU), if anything.
    fn finish(&mut self) -> Result<Option<String>, LinkError> {
        Ok(None)
    }
    /// A host stall, one control period of it ([`Client::idle`]): the
    /// device has seen `idle_us` of silence; returns the drive it set on its
    /// own meanwhile (its link watchdog braking), if it did.
    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, LinkError> {
        let _ = idle_us;
        Err(self.unsupported(format!("--link {} has no protocol session to stall", self.name())))
    }
    /// Restarts the watchdog of a streaming device (not acknowledged).
    fn heartbeat(&mut self) -> Result<(), LinkError> {
        Err(self.unsupported(format!("{}: not a streaming device", self.name())))
    }
    /// The next telemetry frame a streaming device sends, `None` after
    /// `window` ([`Client::next_telemetry`]).
    fn next_telemetry(&mut self, window: Duration) -> Result<Option<Telemetry>, LinkError> {
        let _ = window;
        Err(self.unsupported(format!("{}: not a streaming device", self.name())))
    }
    /// An injection into the board itself (a faulting or hung tick, the
    /// break input): the lockstep virtual board only.
    fn inject_board(&mut self, what: crate::board::BoardInjection) -> Result<(), LinkError> {
        let _ = what;
        Err(self.unsupported(format!("{}: no board to inject into", self.name())))
    }
    /// The board's outputs over the last tick, where the link sees them
    /// (the lockstep virtual board).
    fn board_step(&self) -> Option<crate::board::BoardStep> {
        None
    }
    /// The fault injector on the link's bytes, if there is one.
    fn injector(&self) -> Option<Arc<Mutex<inject::Plan>>> {
        None
    }
    /// [`LinkError::Unsupported`] on this link.
    fn unsupported(&self, what: String) -> LinkError {
        LinkError::Unsupported {
            link: self.name(),
            what,
        }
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
    fn command(&mut self, command: Command) -> Result<(), LinkError> {
        self.link.command(command)
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, LinkError> {
        self.link.tick(now_us, frame)
    }

    fn name(&self) -> String {
        self.link.name()
    }

    fn info(&self) -> DeviceInfo {
        self.link.info()
    }

    fn period_us(&self) -> u64 {
        self.link.period_us()
    }

    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        self.link.force_command(seq, force_n)
    }

    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        self.link.upload_scene(generation, objects)
    }

    fn specs(&mut self) -> Result<Specs, LinkError> {
        self.link.specs()
    }

    fn last_state(&self) -> Option<HapticState> {
        self.link.last_state()
    }

    fn link_errors(&self) -> u64 {
        self.link.link_errors()
    }

    fn stats(&self) -> Option<LinkStats> {
        self.link.stats()
    }

    fn finish(&mut self) -> Result<Option<String>, LinkError> {
        self.link.finish()
    }

    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, LinkError> {
        self.link.idle(idle_us)
    }

    fn heartbeat(&mut self) -> Result<(), LinkError> {
        self.link.heartbeat()
    }

    fn next_telemetry(&mut self, window: Duration) -> Result<Option<Telemetry>, LinkError> {
        self.link.next_telemetry(window)
    }

    fn injector(&self) -> Option<Arc<Mutex<inject::Plan>>> {
        Some(Arc::clone(&self.plan))
    }

    fn inject_board(&mut self, what: crate::board::BoardInjection) -> Result<(), LinkError> {
        self.link.inject_board(what)
    }

    fn board_step(&self) -> Option<crate::board::BoardStep> {
        self.link.board_step()
    }
}

/// Software in the loop: the controller app runs in this process (the
/// device of `host-sim run --link in-process` and of the host API's `sim`).
#[derive(Debug)]
pub struct InProcess {
    app: App,
}

impl InProcess {
    /// Builds the app from its configuration.
    pub fn new(config: Config) -> Result<Self, LinkError> {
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
    fn command(&mut self, command: Command) -> Result<(), LinkError> {
        self.app.handle(&command).map_err(|e| LinkError::Refused {
            command,
            reason: e.refusal(),
        })
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, LinkError> {
        let out = self.app.tick(now_us, frame);
        Ok(TickReply {
            actuation: out.actuation,
            telemetry: out.telemetry,
            ident: self.app.ident_sample(),
        })
    }

    fn name(&self) -> String {
        "in-process".into()
    }

    fn info(&self) -> DeviceInfo {
        DeviceInfo {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: delta_controller::FIRMWARE_VERSION,
            board: BoardId::Host,
            tick_rate_hz: self.app.config().tick_rate_hz as u32,
        }
    }

    fn period_us(&self) -> u64 {
        self.app.config().period_us()
    }

    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        self.app.force_command(seq, force_n);
        Ok(())
    }

    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        for (slot, o) in (0u8..).zip(objects) {
            if let Err(refusal) = self.app.scene_object(generation, slot, *o) {
                return Ok(Err(refusal));
            }
        }
        let count = u8::try_from(objects.len()).unwrap_or(u8::MAX);
        Ok(self.app.commit_scene(generation, count))
    }

    fn specs(&mut self) -> Result<Specs, LinkError> {
        Ok(self.app.specs())
    }

    /// The app's state of its latest tick (every tick has one in-process).
    fn last_state(&self) -> Option<HapticState> {
        Some(self.app.haptic_state())
    }
}

impl<S: Transport> DeviceLink for Client<S> {
    fn command(&mut self, command: Command) -> Result<(), LinkError> {
        Client::command(self, command)
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, LinkError> {
        let period = self.period_us();
        if now_us % period != 0 {
            return Err(LinkError::Protocol {
                link: self.name().to_owned(),
                reason: format!("now_us {now_us} is not a multiple of the device period {period} µs"),
            });
        }
        let seq = u32::try_from(now_us / period)
            .map_err(|_| DeviceLink::unsupported(self, "run too long for the tick counter".into()))?;
        self.exchange(seq, frame)
    }

    fn name(&self) -> String {
        Client::name(self).to_owned()
    }

    fn info(&self) -> DeviceInfo {
        Client::info(self)
    }

    fn period_us(&self) -> u64 {
        Client::period_us(self)
    }

    fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        Client::force_command(self, seq, force_n)
    }

    fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        Client::upload_scene(self, generation, objects)
    }

    fn specs(&mut self) -> Result<Specs, LinkError> {
        Client::specs(self)
    }

    fn last_state(&self) -> Option<HapticState> {
        Client::last_state(self)
    }

    fn link_errors(&self) -> u64 {
        Client::stats(self).total()
    }

    fn stats(&self) -> Option<LinkStats> {
        Some(Client::stats(self))
    }

    fn finish(&mut self) -> Result<Option<String>, LinkError> {
        self.exit()?;
        Ok(None)
    }

    fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, LinkError> {
        Client::idle(self, idle_us)
    }

    fn heartbeat(&mut self) -> Result<(), LinkError> {
        Client::heartbeat(self)
    }

    fn next_telemetry(&mut self, window: Duration) -> Result<Option<Telemetry>, LinkError> {
        Client::next_telemetry(self, window)
    }
}
