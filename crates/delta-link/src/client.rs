//! [`Client`]: the host side of the protocol, one implementation for every
//! transport (QEMU's socket, a serial port, a pseudo-terminal) and every
//! use (lockstep processor-in-the-loop runs, `host-sim device`, the host
//! API).
//!
//! * Handshake ([`Client::connect`]): `Hello` every
//!   [`ClientOptions::hello_interval`] while a peer is there, until a
//!   `HelloReply`, at most [`ClientOptions::handshake_timeout`] (its own,
//!   generous deadline: a device may take seconds to notice a new
//!   connection); late duplicate replies are drained before anything else
//!   happens. A device of a protocol version this host does not support is
//!   a clear error.
//! * Commands ([`Client::command`]): `Command { seq }` with a fresh
//!   sequence number, retransmitted with the SAME number on a timeout or a
//!   device `LinkError` (the device applies a number at most once), until
//!   `Applied`/`Refused` with that number. A refusal and a command that is
//!   never acknowledged are errors naming the command.
//! * Lockstep ticks ([`Client::exchange`]): `Sensors { seq }` →
//!   `Actuation { seq }` + `Telemetry`, retransmitted the same way (the
//!   device answers a repeated seq from its cache without ticking).
//!   Telemetry is validated: a non-finite field is an error naming the
//!   field and the tick.
//! * Streaming ([`Client::next_telemetry`], [`Client::heartbeat`]).
//! * Application modes (protocol 1.2): [`Client::force_command`] (not
//!   acknowledged; the device echoes the newest number in its `State`),
//!   [`Client::last_state`] (the newest `State` seen by any wait),
//!   [`Client::upload_scene`] (objects, then an acknowledged commit),
//!   [`Client::specs`].
//!
//! Reads must time out (return `WouldBlock`/`TimedOut` after a short poll)
//! so deadlines are checked; every stream here does.

use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

use delta_proto::{
    encode_host, Actuation, BoardId, Command, DecoderStats, DeviceDecoder, DeviceMsg, FaultCode, HapticState,
    HostMsg, IdentSample, Object, ProtoError, ProtocolVersion, SceneRefusal, SensorFrame, Specs, Telemetry,
    MAX_FRAME, PROTOCOL_VERSION,
};

use crate::error::LinkError;

/// A byte stream a [`Client`] can run on: reads time out after a short
/// poll. Transports with a notion of a peer (a pseudo-terminal) say whether
/// one is there, and what to do after the exit request.
pub trait Transport: Read + Write {
    /// True when a peer is connected (writes would reach it).
    fn peer_connected(&self) -> bool {
        true
    }

    /// Called after the exit request was sent: give the bytes time to leave
    /// (or wait for the peer to hang up).
    fn after_exit(&mut self) {}

    /// True when no byte can arrive until the host writes again: an
    /// in-process device that has answered everything. A [`Client`] then
    /// ends a wait at once instead of at its deadline (the outcome is the
    /// same, only sooner), so in-process link-fault runs count events, not
    /// milliseconds.
    fn drained(&self) -> bool {
        false
    }

    /// The host sends nothing for `step_us` more (a host stall): a device
    /// in this process is told that `idle_us` have passed since the last
    /// frame; a device on a wire just sees the silence (the default sleeps
    /// `step_us`).
    fn silence(&mut self, idle_us: u64, step_us: u64) {
        let _ = idle_us;
        std::thread::sleep(Duration::from_micros(step_us));
    }
}

impl Transport for std::net::TcpStream {}

/// Timeouts and retries of a [`Client`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClientOptions {
    /// The whole handshake wait (30 s).
    pub handshake_timeout: Duration,
    /// Interval of the handshake's `Hello`s (500 ms).
    pub hello_interval: Duration,
    /// Wait for each answer before retransmitting (2 s).
    pub reply_timeout: Duration,
    /// Transmissions of one request before giving up (8).
    pub max_attempts: u32,
}

impl Default for ClientOptions {
    fn default() -> Self {
        Self {
            handshake_timeout: Duration::from_secs(30),
            hello_interval: Duration::from_millis(500),
            reply_timeout: Duration::from_secs(2),
            max_attempts: 8,
        }
    }
}

/// Host-side counters of a [`Client`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Requests sent again (timeouts, device link errors, broken replies).
    pub retransmits: u32,
    /// Waits that ran into [`ClientOptions::reply_timeout`].
    pub timeouts: u32,
    /// `LinkError` reports received: frames the device could not decode.
    pub device_link_reports: u32,
    /// The device's own count of undecodable frames (latest report).
    pub device_link_errors: u32,
    /// Replies that belonged to an earlier request and were skipped.
    pub stale_replies: u32,
    /// Commands the device refused.
    pub refused: u32,
    /// Replies from the device that did not decode (device → host).
    pub broken_replies: u32,
    /// The host decoder's counters (device → host).
    pub decoder: DecoderStats,
}

impl LinkStats {
    /// Everything that went wrong on the link, one number.
    pub fn total(&self) -> u64 {
        u64::from(self.retransmits)
            + u64::from(self.timeouts)
            + u64::from(self.device_link_reports)
            + u64::from(self.stale_replies)
            + u64::from(self.decoder.errors())
    }
}

/// What the device said in its handshake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceInfo {
    /// Its protocol version.
    pub protocol_version: ProtocolVersion,
    /// Its firmware version.
    pub firmware_version: [u8; 3],
    /// Its board.
    pub board: BoardId,
    /// Its tick rate, Hz.
    pub tick_rate_hz: u32,
}

impl DeviceInfo {
    /// Before the handshake: nothing known yet.
    pub const UNKNOWN: Self = Self {
        protocol_version: PROTOCOL_VERSION,
        firmware_version: [0; 3],
        board: BoardId::Host,
        tick_rate_hz: 1,
    };
}

/// What the device answered to one lockstep tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickReply {
    /// The motor drive.
    pub actuation: Actuation,
    /// The controller's telemetry for this tick.
    pub telemetry: Telemetry,
    /// The identification sample of this tick (`Some` while the device
    /// runs its identification mode, `delta_controller::identify`).
    pub ident: Option<IdentSample>,
}

/// The host side of a session on the stream `S`. See the module
/// documentation.
#[derive(Debug)]
pub struct Client<S> {
    stream: S,
    decoder: DeviceDecoder<MAX_FRAME>,
    rx: Vec<u8>,
    rx_pos: usize,
    options: ClientOptions,
    info: DeviceInfo,
    period_us: u64,
    next_command_seq: u32,
    stats: LinkStats,
    faults: Vec<(FaultCode, u16)>,
    name: String,
    last_state: Option<HapticState>,
}

/// A telemetry field that must be finite, by name.
fn check_telemetry(t: &Telemetry) -> Result<(), String> {
    for (name, v) in [
        ("theta_rad", t.theta_rad),
        ("x_m", t.x_m),
        ("force_n", t.force_n),
        ("voltage_v", t.voltage_v),
        ("reference_x_m", t.reference_x_m),
        ("reference_force_n", t.reference_force_n),
    ] {
        if let Some(k) = v.iter().position(|c| !c.is_finite()) {
            return Err(format!(
                "the device sent telemetry of tick {} with {name}[{k}] = {}",
                t.seq, v[k]
            ));
        }
    }
    if !t.passivity_dissipated_j.is_finite() {
        return Err(format!(
            "the device sent telemetry of tick {} with passivity_dissipated_j = {}",
            t.seq, t.passivity_dissipated_j
        ));
    }
    Ok(())
}

enum Wait<T> {
    Got(T),
    Retransmit,
}

/// What a reply means to the request waiting for it.
enum Reply<T> {
    /// The answer.
    Done(T),
    /// Part of the answer (the lockstep `Actuation` before its telemetry).
    Part,
    /// Not for this request (a late duplicate of an earlier answer).
    Stale,
}

impl<S: Transport> Client<S> {
    /// Opens a session on `stream` (the handshake; see the module
    /// documentation). `name` names the link in messages.
    pub fn connect(stream: S, options: ClientOptions, name: &str) -> Result<Self, LinkError> {
        let mut client = Self {
            stream,
            decoder: DeviceDecoder::new(),
            rx: Vec::with_capacity(512),
            rx_pos: 0,
            options,
            info: DeviceInfo::UNKNOWN,
            period_us: 1,
            next_command_seq: 1,
            stats: LinkStats::default(),
            faults: Vec::new(),
            name: name.to_owned(),
            last_state: None,
        };
        client.info = client.handshake()?;
        let rate = client.info.tick_rate_hz;
        if rate == 0 || rate > 100_000 {
            return Err(LinkError::Protocol {
                link: client.name.clone(),
                reason: format!("the device reports a tick rate of {rate} Hz"),
            });
        }
        client.period_us = 1_000_000 / u64::from(rate);
        Ok(client)
    }

    /// The device's handshake.
    pub fn info(&self) -> DeviceInfo {
        self.info
    }

    /// The link's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The host-side counters.
    pub fn stats(&self) -> LinkStats {
        LinkStats {
            decoder: self.decoder.stats(),
            ..self.stats
        }
    }

    /// Fault events the device sent so far (streaming devices).
    pub fn faults(&self) -> &[(FaultCode, u16)] {
        &self.faults
    }

    /// The stream (e.g. to inspect a fault injector).
    pub fn stream(&self) -> &S {
        &self.stream
    }

    /// The stream, mutable (e.g. to let time pass on a loopback device).
    pub fn stream_mut(&mut self) -> &mut S {
        &mut self.stream
    }

    /// The device's tick period, µs.
    pub fn period_us(&self) -> u64 {
        self.period_us
    }

    fn io_err(&self, source: io::Error) -> LinkError {
        LinkError::Io {
            link: self.name.clone(),
            source,
        }
    }

    /// Writes one frame; a write that times out (a serial port's own short
    /// timeout) is retried until the reply timeout, so a slow link is not a
    /// failure.
    fn send(&mut self, msg: &HostMsg) -> Result<(), LinkError> {
        let mut buf = [0u8; MAX_FRAME];
        // Every HostMsg fits MAX_FRAME (delta-proto's size tests).
        let frame = encode_host(msg, &mut buf).map_err(|e| LinkError::Protocol {
            link: self.name.clone(),
            reason: format!("cannot encode {msg:?}: {e}"),
        })?;
        let deadline = Instant::now() + self.options.reply_timeout;
        let retry = |e: &io::Error| {
            matches!(
                e.kind(),
                io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
            ) && Instant::now() < deadline
        };
        let mut rest = frame;
        while !rest.is_empty() {
            match self.stream.write(rest) {
                Ok(0) => {
                    return Err(LinkError::Closed {
                        link: self.name.clone(),
                    })
                }
                Ok(n) => rest = rest.get(n..).unwrap_or(&[]),
                Err(e) if retry(&e) => std::thread::sleep(Duration::from_millis(1)),
                Err(e) => return Err(self.io_err(e)),
            }
        }
        loop {
            match self.stream.flush() {
                Ok(()) => return Ok(()),
                Err(e) if retry(&e) => std::thread::sleep(Duration::from_millis(1)),
                Err(e) => return Err(self.io_err(e)),
            }
        }
    }

    /// The next frame outcome from the device, `None` at the deadline (a
    /// frame cut by the deadline is dropped: a late reply is not one).
    fn next(&mut self, deadline: Instant) -> Result<Option<Result<DeviceMsg, ProtoError>>, LinkError> {
        self.next_frame(deadline, false)
    }

    /// [`Client::next`]; with `keep_partial` a frame cut by the deadline
    /// stays in the decoder for the next read.
    fn next_frame(
        &mut self,
        deadline: Instant,
        keep_partial: bool,
    ) -> Result<Option<Result<DeviceMsg, ProtoError>>, LinkError> {
        loop {
            while self.rx_pos < self.rx.len() {
                let byte = self.rx[self.rx_pos];
                self.rx_pos += 1;
                if let Some(outcome) = self.decoder.feed(byte) {
                    return Ok(Some(outcome));
                }
            }
            self.rx.clear();
            self.rx_pos = 0;
            if Instant::now() >= deadline {
                if !keep_partial {
                    self.decoder.abort_partial();
                }
                return Ok(None);
            }
            let mut chunk = [0u8; 1024];
            match self.stream.read(&mut chunk) {
                Ok(0) => {
                    return Err(LinkError::Closed {
                        link: self.name.clone(),
                    })
                }
                Ok(n) => self.rx.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
                    ) =>
                {
                    if self.stream.drained() {
                        if !keep_partial {
                            self.decoder.abort_partial();
                        }
                        return Ok(None);
                    }
                }
                Err(e) => return Err(self.io_err(e)),
            }
        }
    }

    /// Notes what every wait must: device link errors and fault events.
    /// True when the message was a link-error report.
    fn note(&mut self, msg: &DeviceMsg) -> bool {
        match *msg {
            DeviceMsg::LinkError { errors } => {
                self.stats.device_link_reports += 1;
                self.stats.device_link_errors = errors;
                true
            }
            DeviceMsg::Fault { code, detail } => {
                self.faults.push((code, detail));
                false
            }
            DeviceMsg::State(s) => {
                self.last_state = Some(s);
                false
            }
            _ => false,
        }
    }

    fn version_error(&self, device: ProtocolVersion) -> LinkError {
        LinkError::Version {
            link: self.name.clone(),
            device,
        }
    }

    fn handshake(&mut self) -> Result<DeviceInfo, LinkError> {
        let deadline = Instant::now() + self.options.handshake_timeout;
        let hello = HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: 0,
        };
        let info = 'outer: loop {
            if Instant::now() >= deadline {
                return Err(LinkError::NoAnswer {
                    link: self.name.clone(),
                    waited: self.options.handshake_timeout,
                });
            }
            if !self.stream.peer_connected() {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            if self.send(&hello).is_err() {
                // The peer went away between the check and the write.
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            let next_hello = (Instant::now() + self.options.hello_interval).min(deadline);
            loop {
                match self.next(next_hello) {
                    Ok(None) => break,
                    Ok(Some(Ok(DeviceMsg::HelloReply {
                        protocol_version,
                        firmware_version,
                        board,
                        tick_rate_hz,
                    }))) => {
                        break 'outer DeviceInfo {
                            protocol_version,
                            firmware_version,
                            board,
                            tick_rate_hz,
                        }
                    }
                    Ok(Some(Err(ProtoError::VersionMismatch { peer }))) => {
                        return Err(self.version_error(peer))
                    }
                    Ok(Some(_)) => {}
                    // A peer that hangs up while connecting (a pty whose
                    // device reconnects): try again.
                    Err(LinkError::Closed { .. }) => {
                        std::thread::sleep(Duration::from_millis(20));
                        continue 'outer;
                    }
                    Err(e) => return Err(e),
                }
            }
        };
        // Replies to earlier Hellos may still come: drain until 300 ms
        // without one (at most 3 s; a streaming device's telemetry does not
        // extend the wait).
        let drain_end = Instant::now() + Duration::from_secs(3);
        let mut quiet = (Instant::now() + Duration::from_millis(300)).min(drain_end);
        loop {
            // A streaming device's frame cut by the deadline stays whole.
            match self.next_frame(quiet, true)? {
                None => break,
                Some(Ok(m)) => {
                    if matches!(m, DeviceMsg::HelloReply { .. }) {
                        quiet = (Instant::now() + Duration::from_millis(300)).min(drain_end);
                    }
                    self.note(&m);
                }
                Some(Err(_)) => {}
            }
            if Instant::now() >= drain_end {
                break;
            }
        }
        Ok(info)
    }

    /// Sends `msg` and waits for the reply `accept` picks out, retransmitting
    /// on timeouts, device link-error reports and broken replies.
    fn request<T>(
        &mut self,
        msg: &HostMsg,
        mut accept: impl FnMut(&DeviceMsg) -> Result<Reply<T>, LinkError>,
    ) -> Result<Option<T>, LinkError> {
        for attempt in 0..self.options.max_attempts {
            if attempt > 0 {
                self.stats.retransmits += 1;
            }
            self.send(msg)?;
            let deadline = Instant::now() + self.options.reply_timeout;
            let outcome = loop {
                match self.next(deadline)? {
                    None => {
                        self.stats.timeouts += 1;
                        break Wait::Retransmit;
                    }
                    Some(Ok(m)) => {
                        if self.note(&m) {
                            // The device dropped a frame, likely this one.
                            break Wait::Retransmit;
                        }
                        match accept(&m)? {
                            Reply::Done(v) => break Wait::Got(v),
                            Reply::Part => {}
                            Reply::Stale => {
                                // Fault events and streamed telemetry are not replies.
                                if !matches!(
                                    m,
                                    DeviceMsg::Fault { .. } | DeviceMsg::Telemetry(_) | DeviceMsg::State(_)
                                ) {
                                    self.stats.stale_replies += 1;
                                }
                            }
                        }
                    }
                    Some(Err(ProtoError::VersionMismatch { peer })) => return Err(self.version_error(peer)),
                    Some(Err(_)) => {
                        // A broken reply: ask again (answered from the cache).
                        self.stats.broken_replies += 1;
                        break Wait::Retransmit;
                    }
                }
            };
            if let Wait::Got(v) = outcome {
                return Ok(Some(v));
            }
        }
        Ok(None)
    }

    /// Sends `command` and waits for its acknowledgement (see the module
    /// documentation). Errors: refused, not acknowledged, link failures.
    pub fn command(&mut self, command: Command) -> Result<(), LinkError> {
        let seq = self.next_command_seq;
        self.next_command_seq = self.next_command_seq.wrapping_add(1);
        let msg = HostMsg::Command { seq, command };
        let ack = self.request(&msg, |m| {
            Ok(match *m {
                DeviceMsg::Applied { seq: s, .. } if s == seq => Reply::Done(Ok(())),
                DeviceMsg::Refused { seq: s, reason, .. } if s == seq => Reply::Done(Err(reason)),
                _ => Reply::Stale,
            })
        })?;
        match ack {
            Some(Ok(())) => Ok(()),
            Some(Err(reason)) => {
                self.stats.refused += 1;
                Err(LinkError::Refused { command, reason })
            }
            None => Err(LinkError::NotAcknowledged {
                command,
                attempts: self.options.max_attempts,
            }),
        }
    }

    /// One lockstep tick: the sensor frame with sequence number `seq` →
    /// the device's drive and telemetry of that tick.
    pub fn exchange(&mut self, seq: u32, frame: &SensorFrame) -> Result<TickReply, LinkError> {
        let msg = HostMsg::Sensors { seq, frame: *frame };
        let time_us = u64::from(seq) * self.period_us;
        let mut actuation = None;
        let mut ident = None;
        let link = self.name.clone();
        let reply = self.request(&msg, |m| {
            Ok(match *m {
                DeviceMsg::Actuation { seq: s, actuation: a } if s == seq => {
                    actuation = Some(a);
                    Reply::Part
                }
                // Sent between this tick's actuation and its telemetry.
                DeviceMsg::Identification(sample) if actuation.is_some() => {
                    ident = Some(sample);
                    Reply::Part
                }
                DeviceMsg::Telemetry(t) if t.time_us == time_us => match actuation {
                    Some(a) => {
                        check_telemetry(&t).map_err(|reason| LinkError::Protocol {
                            link: link.clone(),
                            reason,
                        })?;
                        Reply::Done(TickReply {
                            actuation: a,
                            telemetry: t,
                            ident,
                        })
                    }
                    // Its actuation was lost: wait for the repeat.
                    None => Reply::Stale,
                },
                _ => Reply::Stale,
            })
        })?;
        reply.ok_or_else(|| LinkError::Unanswered {
            link: self.name.clone(),
            what: format!("sensor frame {seq}"),
            attempts: self.options.max_attempts,
        })
    }

    /// The next telemetry frame a streaming device sends, `None` after
    /// `window`; validated like the lockstep telemetry. Other frames are
    /// noted on the way (the `State` of the tick, fault events).
    pub fn next_telemetry(&mut self, window: Duration) -> Result<Option<Telemetry>, LinkError> {
        let deadline = Instant::now() + window;
        // A frame still arriving at the deadline is completed by the next
        // call (short windows on a slow UART).
        while let Some(outcome) = self.next_frame(deadline, true)? {
            match outcome {
                Ok(DeviceMsg::Telemetry(t)) => {
                    check_telemetry(&t).map_err(|reason| LinkError::Protocol {
                        link: self.name.clone(),
                        reason,
                    })?;
                    return Ok(Some(t));
                }
                Ok(m) => {
                    self.note(&m);
                }
                Err(ProtoError::VersionMismatch { peer }) => return Err(self.version_error(peer)),
                Err(_) => self.stats.broken_replies += 1,
            }
        }
        Ok(None)
    }

    /// A host stall, one control period of it: the host sends nothing, the
    /// device has seen `idle_us` of silence since the last frame. Returns
    /// the drive the device set on its own meanwhile, if it did (its link
    /// watchdog braking, with a `Fault { LinkLost }` event, noted in
    /// [`Client::faults`]).
    pub fn idle(&mut self, idle_us: u64) -> Result<Option<Actuation>, LinkError> {
        self.stream.silence(idle_us, self.period_us);
        let mut drive = None;
        // What arrived during the silence (one read, nothing more is
        // waited for; a frame still arriving is completed by the next call).
        let deadline = Instant::now() + Duration::from_millis(1);
        while let Some(outcome) = self.next_frame(deadline, true)? {
            match outcome {
                Ok(DeviceMsg::Actuation { actuation, .. }) => drive = Some(actuation),
                Ok(m) => {
                    self.note(&m);
                }
                Err(ProtoError::VersionMismatch { peer }) => return Err(self.version_error(peer)),
                Err(_) => self.stats.broken_replies += 1,
            }
        }
        Ok(drive)
    }

    /// Force command mode: sends the force `force_n` (N, base frame) with
    /// the number `seq` (not acknowledged; the device renders the newest
    /// number and echoes it in [`HapticState::command_seq`]).
    pub fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> Result<(), LinkError> {
        self.send(&HostMsg::ForceCommand { seq, force_n })
    }

    /// The newest [`HapticState`] any wait of this client has seen (the
    /// device sends one per tick in the application modes).
    pub fn last_state(&self) -> Option<HapticState> {
        self.last_state
    }

    /// Local model: writes `objects` as scene `generation` (> 0) and
    /// commits it; the commit is acknowledged (retransmitted like a
    /// command). An upload the device reports incomplete (a lost object
    /// frame) is sent again, up to [`ClientOptions::max_attempts`] times.
    /// `Ok(Err(refusal))`: the device refused the scene (it renders the
    /// previous one).
    pub fn upload_scene(
        &mut self,
        generation: u32,
        objects: &[Object<f32>],
    ) -> Result<Result<(), SceneRefusal>, LinkError> {
        let count = u8::try_from(objects.len()).unwrap_or(u8::MAX);
        let mut outcome = None;
        for _ in 0..self.options.max_attempts {
            for (slot, object) in (0u8..).zip(objects) {
                self.send(&HostMsg::SceneObject {
                    generation,
                    slot,
                    object: *object,
                })?;
            }
            let commit = HostMsg::SceneCommit { generation, count };
            let reply = self.request(&commit, |m| {
                Ok(match *m {
                    DeviceMsg::SceneCommitted { generation: g } if g == generation => Reply::Done(Ok(())),
                    DeviceMsg::SceneRefused {
                        generation: g,
                        reason,
                    } if g == generation => Reply::Done(Err(reason)),
                    _ => Reply::Stale,
                })
            })?;
            match reply {
                Some(Err(SceneRefusal::Missing { .. })) => {
                    self.stats.retransmits += 1;
                    outcome = reply;
                }
                Some(r) => return Ok(r),
                None => break,
            }
        }
        match outcome {
            Some(r) => Ok(r),
            None => Err(LinkError::Unanswered {
                link: self.name.clone(),
                what: format!("scene commit {generation}"),
                attempts: self.options.max_attempts,
            }),
        }
    }

    /// The device's specifications record (protocol 1.2).
    pub fn specs(&mut self) -> Result<Specs, LinkError> {
        let reply = self.request(&HostMsg::SpecsRequest, |m| {
            Ok(match *m {
                DeviceMsg::Specs(s) => Reply::Done(s),
                _ => Reply::Stale,
            })
        })?;
        reply.ok_or_else(|| LinkError::Unanswered {
            link: self.name.clone(),
            what: "the specifications request".into(),
            attempts: self.options.max_attempts,
        })
    }

    /// Restarts the device's watchdog (not acknowledged).
    pub fn heartbeat(&mut self) -> Result<(), LinkError> {
        self.send(&HostMsg::Heartbeat)
    }

    /// Ends the session ([`HostMsg::Exit`]), then lets the transport wind
    /// down ([`Transport::after_exit`]).
    pub fn exit(&mut self) -> Result<(), LinkError> {
        let sent = self.send(&HostMsg::Exit);
        self.stream.after_exit();
        sent
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nonfinite_telemetry_names_the_field_and_the_tick() {
        let mut t = Telemetry {
            seq: 41,
            time_us: 41_000,
            theta_rad: [1.0; 3],
            x_m: [0.0, 0.0, 0.09],
            state: delta_proto::StateId::Active,
            ..Telemetry::BOOT
        };
        assert!(check_telemetry(&t).is_ok());
        t.x_m[1] = f32::NAN;
        let e = check_telemetry(&t).unwrap_err();
        assert!(e.contains("tick 41") && e.contains("x_m[1] = NaN"), "{e}");
        t.x_m[1] = 0.0;
        t.reference_force_n[2] = f32::INFINITY;
        assert!(check_telemetry(&t)
            .unwrap_err()
            .contains("reference_force_n[2] = inf"));
    }
}
