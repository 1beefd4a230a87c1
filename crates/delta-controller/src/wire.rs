//! The controller on the wire (feature `proto`): conversions between the
//! [`delta_proto`] messages and the controller's own types, and
//! [`Session`], the device side of a processor-in-the-loop (PIL) session.
//! The firmware and the host both use this module, so the two ends cannot
//! disagree about a mapping.
//!
//! # The PIL session
//! The host drives the device in lockstep; the device answers every frame it
//! reads, in order:
//!
//! | host → device | device → host |
//! |---|---|
//! | `Hello` (compatible) | `HelloReply` (also used by the host as a barrier after a command) |
//! | `Hello` (other major version) | `HelloReply`, so that the host can report the mismatch |
//! | `Hello` with version [`EXIT_VERSION`] ([`exit_request`]) | nothing: the session ends ([`Event::Exit`]) |
//! | a command (`SelectStrategy`, `SetParameter`, `Enable`, …) | nothing, or `FaultReport { Internal, detail }` with [`REFUSED_FLAG`] set when [`App::handle`] refused it ([`refusal_detail`]) |
//! | `SensorFrame { seq, .. }` | `ActuationFrame { seq, duty }` then `Telemetry` of that tick |
//! | `SensorFrame` with the seq of the last tick | the same two frames again, without ticking (retransmission) |
//! | a frame that does not decode | `FaultReport { Link, detail: decoder errors so far }` |
//!
//! A sensor frame ticks the app at `now_us = seq × period_us`
//! ([`Config::period_us`]), so a host running the same [`App`] in-process
//! with that clock gets bit-identical results.

use delta_core::control::Strategy;
use delta_proto::{
    encode_device, BoardId, DeviceMsg, HostDecoder, HostMsg, ProtoError, ProtocolVersion, StrategyId,
    MAX_FRAME, PROTOCOL_VERSION,
};

use crate::app::{App, CommandError, FaultKind, HostCommand, Inputs, ParamId, StateId, Telemetry};
use crate::config::{Config, ConfigError};

/// Firmware version reported in `HelloReply` (this crate's version).
pub const FIRMWARE_VERSION: [u8; 3] = [0, 1, 0];

/// The reserved protocol version 0.0 (never released): a `Hello` carrying
/// it asks the device to end the session ([`exit_request`]).
pub const EXIT_VERSION: ProtocolVersion = ProtocolVersion { major: 0, minor: 0 };

/// Set in the `detail` of a `FaultReport { kind: Internal }` that answers a
/// refused command (see [`refusal_detail`]).
pub const REFUSED_FLAG: u16 = 0x8000;

/// The message that ends a session: `Hello` with [`EXIT_VERSION`] (and
/// `host_seq = u32::MAX`). Every decoder of this protocol reads it as a
/// version mismatch with peer 0.0, which is how the device recognises it.
pub fn exit_request() -> HostMsg {
    HostMsg::Hello {
        protocol_version: EXIT_VERSION,
        host_seq: u32::MAX,
    }
}

/// The controller's strategy for a wire strategy.
pub fn strategy_from_wire(id: StrategyId) -> Strategy {
    match id {
        StrategyId::Impedance => Strategy::Impedance,
        StrategyId::Admittance => Strategy::Admittance,
        StrategyId::Force => Strategy::Force,
        StrategyId::Modal => Strategy::Modal,
        StrategyId::ComputedTorque => Strategy::ComputedTorque,
        StrategyId::PdGravity => Strategy::PdGravity,
    }
}

/// The wire strategy of a controller strategy.
pub fn strategy_to_wire(s: Strategy) -> StrategyId {
    match s {
        Strategy::Impedance => StrategyId::Impedance,
        Strategy::Admittance => StrategyId::Admittance,
        Strategy::Force => StrategyId::Force,
        Strategy::Modal => StrategyId::Modal,
        Strategy::ComputedTorque => StrategyId::ComputedTorque,
        Strategy::PdGravity => StrategyId::PdGravity,
    }
}

/// The controller parameter of a wire parameter (same index).
pub fn param_from_wire(id: delta_proto::ParamId) -> ParamId {
    use delta_proto::ParamId as W;
    match id {
        W::WallStiffnessPerM => ParamId::WallStiffnessPerM,
        W::WallDampingSPerM => ParamId::WallDampingSPerM,
        W::HorizontalWallZM => ParamId::HorizontalWallZM,
        W::VerticalWallYM => ParamId::VerticalWallYM,
        W::VirtualMassKg => ParamId::VirtualMassKg,
        W::VirtualStiffnessNPerM => ParamId::VirtualStiffnessNPerM,
        W::VirtualDampingNSPerM => ParamId::VirtualDampingNSPerM,
        W::VoltageLimitV => ParamId::VoltageLimitV,
        W::WatchdogTimeoutMs => ParamId::WatchdogTimeoutMs,
        W::GravityCompensation => ParamId::GravityCompensation,
        W::PdKpNmPerRad => ParamId::PdKpNmPerRad,
        W::PdKdNmSPerRad => ParamId::PdKdNmSPerRad,
        W::ComputedTorqueKpPerS2 => ParamId::ComputedTorqueKpPerS2,
        W::ComputedTorqueKdPerS => ParamId::ComputedTorqueKdPerS,
    }
}

/// The wire parameter of a controller parameter; `None` for
/// [`ParamId::HomingVoltageV`], which protocol 1.0 cannot set.
pub fn param_to_wire(id: ParamId) -> Option<delta_proto::ParamId> {
    use delta_proto::ParamId as W;
    Some(match id {
        ParamId::WallStiffnessPerM => W::WallStiffnessPerM,
        ParamId::WallDampingSPerM => W::WallDampingSPerM,
        ParamId::HorizontalWallZM => W::HorizontalWallZM,
        ParamId::VerticalWallYM => W::VerticalWallYM,
        ParamId::VirtualMassKg => W::VirtualMassKg,
        ParamId::VirtualStiffnessNPerM => W::VirtualStiffnessNPerM,
        ParamId::VirtualDampingNSPerM => W::VirtualDampingNSPerM,
        ParamId::VoltageLimitV => W::VoltageLimitV,
        ParamId::WatchdogTimeoutMs => W::WatchdogTimeoutMs,
        ParamId::GravityCompensation => W::GravityCompensation,
        ParamId::PdKpNmPerRad => W::PdKpNmPerRad,
        ParamId::PdKdNmSPerRad => W::PdKdNmSPerRad,
        ParamId::ComputedTorqueKpPerS2 => W::ComputedTorqueKpPerS2,
        ParamId::ComputedTorqueKdPerS => W::ComputedTorqueKdPerS,
        ParamId::HomingVoltageV => return None,
    })
}

/// The wire fault kind of a controller fault (index = [`FaultKind::wire_index`]).
pub fn fault_to_wire(kind: FaultKind) -> delta_proto::FaultKind {
    use delta_proto::FaultKind as W;
    match kind {
        FaultKind::Watchdog => W::Watchdog,
        FaultKind::EmergencyStop => W::EmergencyStop,
        FaultKind::SpeedLimit { .. } => W::JointLimit,
        FaultKind::WorkspaceLimit => W::WorkspaceLimit,
        FaultKind::Estimation(_) => W::Kinematics,
        _ => W::Internal,
    }
}

/// The `FaultReport` of a controller fault (kind and detail).
pub fn fault_report(kind: FaultKind) -> DeviceMsg {
    DeviceMsg::FaultReport {
        kind: fault_to_wire(kind),
        detail: kind.detail(),
    }
}

/// The command a host message carries; `None` for `Hello` and
/// `SensorFrame`, which are session messages.
pub fn command_from_wire(msg: &HostMsg) -> Option<HostCommand> {
    Some(match *msg {
        HostMsg::SelectStrategy(s) => HostCommand::SelectStrategy(strategy_from_wire(s)),
        HostMsg::SetParameter { id, value } => HostCommand::SetParameter(param_from_wire(id), value),
        HostMsg::Enable => HostCommand::Enable,
        HostMsg::Disable => HostCommand::Disable,
        HostMsg::Heartbeat => HostCommand::Heartbeat,
        HostMsg::EmergencyStop => HostCommand::EmergencyStop,
        HostMsg::Hello { .. } | HostMsg::SensorFrame { .. } => return None,
    })
}

/// The host message of a command; `None` for the commands protocol 1.0 has
/// no message for ([`HostCommand::ClearFault`],
/// [`ParamId::HomingVoltageV`]).
pub fn command_to_wire(cmd: HostCommand) -> Option<HostMsg> {
    Some(match cmd {
        HostCommand::SelectStrategy(s) => HostMsg::SelectStrategy(strategy_to_wire(s)),
        HostCommand::SetParameter(id, value) => HostMsg::SetParameter {
            id: param_to_wire(id)?,
            value,
        },
        HostCommand::Enable => HostMsg::Enable,
        HostCommand::Disable => HostMsg::Disable,
        HostCommand::Heartbeat => HostMsg::Heartbeat,
        HostCommand::EmergencyStop => HostMsg::EmergencyStop,
        HostCommand::ClearFault => return None,
    })
}

/// The sensor frame message of one tick.
pub fn sensor_frame(seq: u32, inputs: &Inputs) -> HostMsg {
    HostMsg::SensorFrame {
        seq,
        encoder_counts: inputs.encoder_counts,
        force_counts: inputs.force_counts,
    }
}

/// The sequence number and inputs of a `SensorFrame`, `None` otherwise.
pub fn inputs_from_wire(msg: &HostMsg) -> Option<(u32, Inputs)> {
    match *msg {
        HostMsg::SensorFrame {
            seq,
            encoder_counts,
            force_counts,
        } => Some((
            seq,
            Inputs {
                encoder_counts,
                force_counts,
            },
        )),
        _ => None,
    }
}

/// The state of a [`StateId::code`].
pub fn state_from_code(code: u8) -> Option<StateId> {
    Some(match code {
        0 => StateId::Boot,
        1 => StateId::HomingSeek,
        2 => StateId::HomingMove,
        3 => StateId::Idle,
        4 => StateId::Active,
        5 => StateId::Fault,
        _ => return None,
    })
}

/// The `Telemetry` message of a tick's telemetry (lossless).
pub fn telemetry_to_wire(t: &Telemetry) -> DeviceMsg {
    DeviceMsg::Telemetry {
        seq: t.seq,
        time_us: t.time_us,
        theta_rad: t.theta_rad,
        x_m: t.x_m,
        force_n: t.force_n,
        voltage_v: t.voltage_v,
        reference_x_m: t.reference_x_m,
        reference_force_n: t.reference_force_n,
        state: t.state.code(),
        fault_flags: t.fault_flags,
        overruns: t.overruns,
    }
}

/// The telemetry of a `Telemetry` message; `None` for other messages and
/// unknown state codes. Inverse of [`telemetry_to_wire`].
pub fn telemetry_from_wire(msg: &DeviceMsg) -> Option<Telemetry> {
    match *msg {
        DeviceMsg::Telemetry {
            seq,
            time_us,
            theta_rad,
            x_m,
            force_n,
            voltage_v,
            reference_x_m,
            reference_force_n,
            state,
            fault_flags,
            overruns,
        } => Some(Telemetry {
            seq,
            time_us,
            theta_rad,
            x_m,
            force_n,
            voltage_v,
            reference_x_m,
            reference_force_n,
            state: state_from_code(state)?,
            fault_flags,
            overruns,
        }),
        _ => None,
    }
}

/// `detail` of the `FaultReport { Internal }` answering a refused command:
/// [`REFUSED_FLAG`] | wire tag of the command << 8 | reason (1 not allowed
/// in this state, 2 invalid value, 3 control law could not be built).
pub fn refusal_detail(msg: &HostMsg, err: CommandError) -> u16 {
    use delta_proto::WireMessage;
    let reason = match err {
        CommandError::NotAllowed { .. } => 1,
        CommandError::InvalidValue(_) => 2,
        _ => 3,
    };
    REFUSED_FLAG | ((msg.tag() as u16 & 0x7F) << 8) | reason
}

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
    /// The host asked to end the session ([`exit_request`]).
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
    /// Commands refused by [`App::handle`].
    pub refused: u32,
    /// Frames that did not decode (the exit request excluded).
    pub link_errors: u32,
    /// Handshakes answered (barriers included).
    pub hellos: u32,
}

const REPLY_CAP: usize = 2 * MAX_FRAME;

/// The device side of a PIL session (see the module documentation): feed it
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
    stats: SessionStats,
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
            stats: SessionStats::default(),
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

    /// The decoder's counters (the exit request shows as one version
    /// mismatch).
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

    /// Feeds one byte from the host; replies go to `port`.
    pub fn feed<P: Port>(&mut self, byte: u8, port: &mut P) -> Event {
        let Some(result) = self.decoder.feed(byte) else {
            return Event::Continue;
        };
        match result {
            Ok(msg) => self.on_message(&msg, port),
            Err(ProtoError::VersionMismatch { peer }) if peer == EXIT_VERSION => return Event::Exit,
            Err(ProtoError::VersionMismatch { .. }) => {
                self.stats.hellos = self.stats.hellos.saturating_add(1);
                Self::send_msg(port, &self.hello_reply());
            }
            Err(_) => {
                self.stats.link_errors = self.stats.link_errors.saturating_add(1);
                let detail = u16::try_from(self.stats.link_errors).unwrap_or(u16::MAX);
                Self::send_msg(
                    port,
                    &DeviceMsg::FaultReport {
                        kind: delta_proto::FaultKind::Link,
                        detail,
                    },
                );
            }
        }
        Event::Continue
    }

    fn on_message<P: Port>(&mut self, msg: &HostMsg, port: &mut P) {
        if let Some((seq, inputs)) = inputs_from_wire(msg) {
            if self.last_seq == Some(seq) {
                self.stats.repeats = self.stats.repeats.saturating_add(1);
            } else {
                self.tick(seq, &inputs, port);
            }
            if let Some(reply) = self.reply.get(..self.reply_len) {
                port.send(reply);
            }
        } else if let Some(cmd) = command_from_wire(msg) {
            if let Err(e) = self.app.handle(cmd) {
                self.stats.refused = self.stats.refused.saturating_add(1);
                let report = DeviceMsg::FaultReport {
                    kind: delta_proto::FaultKind::Internal,
                    detail: refusal_detail(msg, e),
                };
                Self::send_msg(port, &report);
            }
        } else {
            // Hello (compatible version).
            self.stats.hellos = self.stats.hellos.saturating_add(1);
            Self::send_msg(port, &self.hello_reply());
        }
    }

    fn tick<P: Port>(&mut self, seq: u32, inputs: &Inputs, port: &mut P) {
        let now_us = u64::from(seq).saturating_mul(self.period_us);
        port.tick_started();
        let out = self.app.tick(now_us, inputs);
        port.tick_done(out.state);
        self.stats.ticks = self.stats.ticks.saturating_add(1);
        self.last_seq = Some(seq);
        self.reply_len = 0;
        let actuation = DeviceMsg::ActuationFrame { seq, duty: out.duty };
        let telemetry = telemetry_to_wire(&out.telemetry);
        for msg in [actuation, telemetry] {
            let rest = self.reply.get_mut(self.reply_len..).unwrap_or(&mut []);
            if let Ok(frame) = encode_device(&msg, rest) {
                self.reply_len += frame.len();
            }
        }
    }
}
