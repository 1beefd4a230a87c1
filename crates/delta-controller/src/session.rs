//! [`Session`]: the device side of a protocol session, shared by the QEMU
//! firmware (processor in the loop) and the host's tests, so the two ends
//! cannot disagree about a mapping.
//!
//! The device answers every frame it reads, in order:
//!
//! | host → device | device → host |
//! |---|---|
//! | `Hello` (any version) | `HelloReply` (also used by the host as a barrier); a version this build does not support is answered too, so the host can report it |
//! | `Command { seq, command }` | `Applied { seq, command }` or `Refused { seq, command, reason }`; a repeated `seq` is answered from the cache without applying the command again |
//! | `Heartbeat` | nothing (restarts the watchdog) |
//! | `Sensors { seq, frame }` | `Actuation { seq, .. }`, then `State` of that tick while an application mode (force-command, local-model) is Active, then `Telemetry` of that tick |
//! | `Sensors` with the seq of the last tick | the same two frames again, without ticking (retransmission) |
//! | `Exit` | nothing: the session ends ([`Event::Exit`]) |
//! | `ForceCommand { seq, force_n }` | nothing (rendered from the next tick; `State` echoes the newest `seq`) |
//! | `SceneObject { generation, slot, object }` | nothing; `SceneRefused { TooMany }` for a slot that does not exist |
//! | `SceneCommit { generation, count }` | `SceneCommitted { generation }` or `SceneRefused { generation, reason }` (a repeat is answered again) |
//! | `SpecsRequest` | `Specs` |
//! | a frame that does not decode | `LinkError { errors }` (undecodable frames so far) |
//!
//! A sensor frame ticks the app at `now_us = seq × period_us`
//! ([`Config::period_us`]), so a host running the same [`App`] in-process
//! with that clock gets bit-identical results.

use delta_proto::{
    encode_device, BoardId, DeviceMsg, HostDecoder, HostMsg, ProtoError, MAX_FRAME, PROTOCOL_VERSION,
};

use crate::app::App;
use crate::config::{Config, ConfigError};
use delta_proto::{StateId, Strategy};

/// Firmware version reported in `HelloReply` (this crate's version).
pub const FIRMWARE_VERSION: [u8; 3] = [0, 2, 0];

/// The configuration of the simulated device, used by the
/// processor-in-the-loop firmware (it has no other source of configuration)
/// and by the host's in-process runs, so both run the same app: the defaults
/// (homing against the upper stops included), except that no heartbeat is
/// required (lockstep runs send none).
pub fn pil_config() -> Config {
    Config {
        require_heartbeat: false,
        ..Config::default()
    }
}

/// What [`Session::feed`] asks the caller to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Keep feeding bytes.
    Continue,
    /// The host asked to end the session ([`HostMsg::Exit`]).
    Exit,
}

/// The board side of a [`Session`]: where the reply bytes go, and hooks
/// around the control tick (for timing it).
pub trait Port {
    /// Sends bytes (whole frames) to the host.
    fn send(&mut self, bytes: &[u8]);
    /// Called right before [`App::tick`].
    fn tick_started(&mut self) {}
    /// Called right after [`App::tick`] with the state after it.
    fn tick_done(&mut self, _state: StateId) {}
}

/// Counters of a [`Session`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionStats {
    /// Ticks run.
    pub ticks: u32,
    /// Sensor frames that repeated the last tick's seq (answered from the
    /// cache, not ticked).
    pub repeats: u32,
    /// Commands applied.
    pub applied: u32,
    /// Commands refused by the app.
    pub refused: u32,
    /// Command frames that repeated the last command's seq (answered from
    /// the cache, not applied again).
    pub command_repeats: u32,
    /// Frames that did not decode.
    pub link_errors: u32,
    /// Handshakes answered (barriers included).
    pub hellos: u32,
    /// Times the link watchdog fired ([`Session::link_idle`]).
    pub link_watchdog: u32,
}

const REPLY_CAP: usize = 3 * MAX_FRAME;

/// The device side of a session (see the module documentation): feed it
/// the bytes read from the host, it runs the [`App`] and sends the replies
/// through a [`Port`]. No allocation; the same code runs in the firmware
/// and, for tests, on the host.
#[derive(Debug)]
pub struct Session {
    app: App,
    decoder: HostDecoder<MAX_FRAME>,
    board: BoardId,
    tick_rate_hz: u32,
    period_us: u64,
    last_seq: Option<u32>,
    reply: [u8; REPLY_CAP],
    reply_len: usize,
    last_command: Option<(u32, DeviceMsg)>,
    stats: SessionStats,
    watchdog_fired: bool,
}

impl Session {
    /// A session with a fresh [`App`] on `board`.
    pub fn new(config: Config, board: BoardId) -> Result<Self, ConfigError> {
        let app = App::new(config)?;
        let period_us = app.config().period_us();
        // Validated 1 Hz ..= 100 kHz.
        let tick_rate_hz = app.config().tick_rate_hz as u32;
        Ok(Self {
            app,
            decoder: HostDecoder::new(),
            board,
            tick_rate_hz,
            period_us,
            last_seq: None,
            reply: [0; REPLY_CAP],
            reply_len: 0,
            last_command: None,
            stats: SessionStats::default(),
            watchdog_fired: false,
        })
    }

    /// The controller.
    pub fn app(&self) -> &App {
        &self.app
    }

    /// The session counters.
    pub fn stats(&self) -> SessionStats {
        self.stats
    }

    /// The decoder's counters.
    pub fn decoder_stats(&self) -> delta_proto::DecoderStats {
        self.decoder.stats()
    }

    fn send_msg<P: Port>(port: &mut P, msg: &DeviceMsg) {
        let mut buf = [0u8; MAX_FRAME];
        // Every DeviceMsg fits in MAX_FRAME (delta-proto's size tests).
        if let Ok(frame) = encode_device(msg, &mut buf) {
            port.send(frame);
        }
    }

    fn hello_reply(&self) -> DeviceMsg {
        DeviceMsg::HelloReply {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: FIRMWARE_VERSION,
            board: self.board,
            tick_rate_hz: self.tick_rate_hz,
        }
    }

    /// The link watchdog of a lockstep device, whose ticks only come with
    /// the host's frames: call it while waiting for bytes with the board
    /// time since the last valid frame, µs. When the app's link watchdog is
    /// on ([`delta_proto::ParamId::LinkWatchdog`]) and the device is Active,
    /// `idle_us` beyond the timeout faults the app (`LinkLost`, brake) and
    /// tells the host: `Fault { LinkLost }` and a braking `Actuation` for the
    /// last tick. Returns true when it fired (once per silence).
    pub fn link_idle<P: Port>(&mut self, idle_us: u64, port: &mut P) -> bool {
        let config = self.app.config();
        let timeout_us = u64::from(config.watchdog_timeout_ms) * 1000;
        let armed =
            config.require_heartbeat && timeout_us > 0 && matches!(self.app.state(), crate::State::Active(_));
        if self.watchdog_fired || !armed || idle_us <= timeout_us {
            return false;
        }
        self.watchdog_fired = true;
        self.stats.link_watchdog = self.stats.link_watchdog.saturating_add(1);
        self.app.raise_fault(crate::FaultKind::LinkLost);
        let code = crate::FaultKind::LinkLost.code();
        Self::send_msg(port, &DeviceMsg::Fault { code, detail: 0 });
        Self::send_msg(
            port,
            &DeviceMsg::Actuation {
                seq: self.last_seq.unwrap_or(0),
                actuation: delta_proto::Actuation::BRAKE,
            },
        );
        true
    }

    /// Feeds one byte from the host; replies go to `port`.
    pub fn feed<P: Port>(&mut self, byte: u8, port: &mut P) -> Event {
        let Some(result) = self.decoder.feed(byte) else {
            return Event::Continue;
        };
        if result.is_ok() {
            // Any valid host frame keeps the link alive.
            self.watchdog_fired = false;
            self.app.heartbeat();
        }
        match result {
            Ok(msg) => return self.on_message(&msg, port),
            Err(ProtoError::VersionMismatch { .. }) => {
                self.stats.hellos = self.stats.hellos.saturating_add(1);
                Self::send_msg(port, &self.hello_reply());
            }
            Err(_) => {
                self.stats.link_errors = self.stats.link_errors.saturating_add(1);
                let errors = self.stats.link_errors;
                Self::send_msg(port, &DeviceMsg::LinkError { errors });
            }
        }
        Event::Continue
    }

    fn on_message<P: Port>(&mut self, msg: &HostMsg, port: &mut P) -> Event {
        match *msg {
            HostMsg::Hello { .. } => {
                self.stats.hellos = self.stats.hellos.saturating_add(1);
                Self::send_msg(port, &self.hello_reply());
            }
            HostMsg::Command { seq, command } => {
                let reply = match self.last_command {
                    Some((last, reply)) if last == seq => {
                        self.stats.command_repeats = self.stats.command_repeats.saturating_add(1);
                        reply
                    }
                    _ => {
                        let reply = match self.app.handle(&command) {
                            Ok(()) => {
                                self.stats.applied = self.stats.applied.saturating_add(1);
                                DeviceMsg::Applied { seq, command }
                            }
                            Err(e) => {
                                self.stats.refused = self.stats.refused.saturating_add(1);
                                DeviceMsg::Refused {
                                    seq,
                                    command,
                                    reason: e.refusal(),
                                }
                            }
                        };
                        self.last_command = Some((seq, reply));
                        reply
                    }
                };
                Self::send_msg(port, &reply);
            }
            HostMsg::Heartbeat => self.app.heartbeat(),
            HostMsg::Sensors { seq, frame } => {
                if self.last_seq == Some(seq) {
                    self.stats.repeats = self.stats.repeats.saturating_add(1);
                } else {
                    self.tick(seq, &frame, port);
                }
                if let Some(reply) = self.reply.get(..self.reply_len) {
                    port.send(reply);
                }
            }
            HostMsg::Exit => return Event::Exit,
            HostMsg::ForceCommand { seq, force_n } => {
                self.app.force_command(seq, force_n);
            }
            HostMsg::SceneObject {
                generation,
                slot,
                object,
            } => {
                if !self.app.scene_object(generation, slot, object) {
                    let max = delta_core::scene::MAX_OBJECTS as u8;
                    let reason = delta_proto::SceneRefusal::TooMany { max };
                    Self::send_msg(port, &DeviceMsg::SceneRefused { generation, reason });
                }
            }
            HostMsg::SceneCommit { generation, count } => {
                let reply = match self.app.commit_scene(generation, count) {
                    Ok(()) => DeviceMsg::SceneCommitted { generation },
                    Err(reason) => DeviceMsg::SceneRefused { generation, reason },
                };
                Self::send_msg(port, &reply);
            }
            HostMsg::SpecsRequest => Self::send_msg(port, &DeviceMsg::Specs(self.app.specs())),
        }
        Event::Continue
    }

    fn tick<P: Port>(&mut self, seq: u32, frame: &delta_proto::SensorFrame, port: &mut P) {
        let now_us = u64::from(seq).saturating_mul(self.period_us);
        port.tick_started();
        let out = self.app.tick(now_us, frame);
        port.tick_done(out.telemetry.state);
        self.stats.ticks = self.stats.ticks.saturating_add(1);
        self.last_seq = Some(seq);
        self.reply_len = 0;
        let actuation = DeviceMsg::Actuation {
            seq,
            actuation: out.actuation,
        };
        let application = matches!(
            self.app.state(),
            crate::State::Active(Strategy::ForceCommand | Strategy::LocalModel)
        );
        let state = application.then(|| DeviceMsg::State(self.app.haptic_state()));
        for msg in [Some(actuation), state, Some(DeviceMsg::Telemetry(out.telemetry))]
            .into_iter()
            .flatten()
        {
            let rest = self.reply.get_mut(self.reply_len..).unwrap_or(&mut []);
            if let Ok(frame) = encode_device(&msg, rest) {
                self.reply_len += frame.len();
            }
        }
    }
}
