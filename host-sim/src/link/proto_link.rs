//! [`ProtoLink`]: a [`DeviceLink`] over any byte stream speaking
//! `delta-proto` to a device running `delta_controller::wire::Session`
//! (the QEMU firmware, a board on a serial port).
//!
//! * Handshake: `Hello` → `HelloReply`; a device of another major protocol
//!   version is a clear error.
//! * Commands: the command frame, then a `Hello` barrier; the device answers
//!   a refused command with `FaultReport { Internal, REFUSED_FLAG | .. }`
//!   before the barrier's `HelloReply`, so [`DeviceLink::command`] reports
//!   refusals like the in-process link. Lost command frames are not
//!   retransmitted.
//! * Ticks: `SensorFrame { seq = now_us / period_us }` → `ActuationFrame
//!   { seq }` + `Telemetry { time_us = now_us }`. On a timeout, a frame that
//!   does not decode, or a `FaultReport { Link }` (the device could not
//!   decode something) the same sensor frame is sent again; the device
//!   answers a repeated seq from its cache without ticking, so
//!   retransmission never changes the result.
//!
//! A stream without read timeouts blocks in `read`, so the timeout only works
//! with streams that return `WouldBlock`/`TimedOut` (e.g. a `TcpStream` with
//! `set_read_timeout`).
// Used by the PIL tests and by the CLI once it offers this link; the binary
// may not reach every item.
#![allow(dead_code)]

use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

use delta_controller::wire::{self, REFUSED_FLAG};
use delta_controller::{HostCommand, Inputs};
use delta_proto::{
    encode_host, BoardId, DecoderStats, DeviceDecoder, DeviceMsg, FaultKind, HostMsg, ProtoError,
    ProtocolVersion, MAX_FRAME, PROTOCOL_VERSION,
};

use super::{DeviceLink, TickReply};
use crate::sim::SensorFrame;

/// Settings of a [`ProtoLink`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtoOptions {
    /// Wall-clock time to wait for a reply before retransmitting (2 s).
    pub reply_timeout: Duration,
    /// Transmissions of one frame before giving up (8).
    pub max_attempts: u32,
}

impl Default for ProtoOptions {
    fn default() -> Self {
        Self {
            reply_timeout: Duration::from_secs(2),
            max_attempts: 8,
        }
    }
}

/// Host-side error counters of a [`ProtoLink`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames sent again (timeouts, decode errors, device link reports).
    pub retransmits: u32,
    /// Waits that ran into [`ProtoOptions::reply_timeout`].
    pub timeouts: u32,
    /// `FaultReport { Link }` received: frames the device could not decode.
    pub device_link_reports: u32,
    /// The device's own count of undecodable frames (latest report).
    pub device_link_errors: u16,
    /// Replies that belonged to an earlier request (duplicates after a
    /// retransmission) and were skipped.
    pub stale_replies: u32,
    /// Commands the device refused.
    pub refused: u32,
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

/// A [`DeviceLink`] over the byte stream `S`. See the module documentation.
#[derive(Debug)]
pub struct ProtoLink<S> {
    stream: S,
    decoder: DeviceDecoder<MAX_FRAME>,
    rx: Vec<u8>,
    rx_pos: usize,
    options: ProtoOptions,
    info: DeviceInfo,
    period_us: u64,
    next_seq: u32,
    stats: LinkStats,
    name: String,
}

impl<S: Read + Write> ProtoLink<S> {
    /// Opens a session on `stream`: handshake (version check) and the tick
    /// period from the device's tick rate. `name` is the link's name.
    pub fn connect(stream: S, options: ProtoOptions, name: &str) -> Result<Self, String> {
        let placeholder = DeviceInfo {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: [0; 3],
            board: BoardId::Host,
            tick_rate_hz: 1,
        };
        let mut link = Self {
            stream,
            decoder: DeviceDecoder::new(),
            rx: vec![0; 512],
            rx_pos: 0,
            options,
            info: placeholder,
            period_us: 1,
            next_seq: 0,
            stats: LinkStats::default(),
            name: name.to_owned(),
        };
        link.rx.clear();
        link.info = link.barrier()?.0;
        if link.info.tick_rate_hz == 0 || link.info.tick_rate_hz > 100_000 {
            return Err(format!(
                "{name}: device reports tick rate {} Hz",
                link.info.tick_rate_hz
            ));
        }
        link.period_us = 1_000_000 / u64::from(link.info.tick_rate_hz);
        Ok(link)
    }

    /// The device's handshake.
    pub fn device_info(&self) -> DeviceInfo {
        self.info
    }

    /// The host-side counters.
    pub fn stats(&self) -> LinkStats {
        LinkStats {
            decoder: self.decoder.stats(),
            ..self.stats
        }
    }

    /// The stream (e.g. to inspect a fault injector).
    pub fn stream(&self) -> &S {
        &self.stream
    }

    /// Sends [`wire::exit_request`]: the device ends the session.
    pub fn send_exit(&mut self) -> Result<(), String> {
        self.send(&wire::exit_request())
    }

    fn send(&mut self, msg: &HostMsg) -> Result<(), String> {
        let mut buf = [0u8; MAX_FRAME];
        let frame = encode_host(msg, &mut buf).map_err(|e| format!("{}: encode {msg:?}: {e}", self.name))?;
        self.stream
            .write_all(frame)
            .and_then(|()| self.stream.flush())
            .map_err(|e| format!("{}: write: {e}", self.name))
    }

    /// The next frame outcome from the device, `None` at the deadline.
    fn next(&mut self, deadline: Instant) -> Result<Option<Result<DeviceMsg, ProtoError>>, String> {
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
                self.decoder.abort_partial();
                return Ok(None);
            }
            let mut chunk = [0u8; 256];
            match self.stream.read(&mut chunk) {
                Ok(0) => return Err(format!("{}: the device closed the link", self.name)),
                Ok(n) => self.rx.extend_from_slice(&chunk[..n]),
                Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => {}
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(format!("{}: read: {e}", self.name)),
            }
        }
    }

    fn note_report(&mut self, kind: FaultKind, detail: u16, refusals: &mut Vec<u16>) -> bool {
        match kind {
            FaultKind::Link => {
                self.stats.device_link_reports += 1;
                self.stats.device_link_errors = detail;
                true
            }
            FaultKind::Internal if detail & REFUSED_FLAG != 0 => {
                refusals.push(detail);
                false
            }
            _ => false,
        }
    }

    /// `Hello` → `HelloReply`, retransmitted on timeouts; returns the reply
    /// and the refusal details of commands answered before it.
    fn barrier(&mut self) -> Result<(DeviceInfo, Vec<u16>), String> {
        let hello = HostMsg::Hello {
            protocol_version: PROTOCOL_VERSION,
            host_seq: self.next_seq,
        };
        let mut refusals = Vec::new();
        for attempt in 0..self.options.max_attempts {
            if attempt > 0 {
                self.stats.retransmits += 1;
            }
            self.send(&hello)?;
            let deadline = Instant::now() + self.options.reply_timeout;
            loop {
                match self.next(deadline)? {
                    None => {
                        self.stats.timeouts += 1;
                        break;
                    }
                    Some(Ok(DeviceMsg::HelloReply {
                        protocol_version,
                        firmware_version,
                        board,
                        tick_rate_hz,
                    })) => {
                        let info = DeviceInfo {
                            protocol_version,
                            firmware_version,
                            board,
                            tick_rate_hz,
                        };
                        return Ok((info, refusals));
                    }
                    Some(Ok(DeviceMsg::FaultReport { kind, detail })) => {
                        self.note_report(kind, detail, &mut refusals);
                    }
                    Some(Ok(_)) => self.stats.stale_replies += 1,
                    Some(Err(ProtoError::VersionMismatch { peer })) => {
                        return Err(format!(
                            "{}: protocol version mismatch: the device speaks {}.{}, this host {}.{}; \
                             rebuild the firmware from this source tree",
                            self.name, peer.major, peer.minor, PROTOCOL_VERSION.major, PROTOCOL_VERSION.minor
                        ));
                    }
                    Some(Err(_)) => {}
                }
            }
        }
        Err(format!(
            "{}: no HelloReply after {} attempts of {:?}",
            self.name, self.options.max_attempts, self.options.reply_timeout
        ))
    }
}

impl<S: Read + Write> DeviceLink for ProtoLink<S> {
    fn command(&mut self, cmd: HostCommand) -> Result<(), String> {
        let msg = wire::command_to_wire(cmd)
            .ok_or_else(|| format!("{}: {cmd:?} has no message in protocol 1.0", self.name))?;
        self.send(&msg)?;
        let (_, refusals) = self.barrier()?;
        if refusals.is_empty() {
            Ok(())
        } else {
            self.stats.refused += refusals.len() as u32;
            Err(format!(
                "{}: device refused {cmd:?} (detail {:#06x})",
                self.name, refusals[0]
            ))
        }
    }

    fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Result<TickReply, String> {
        if now_us % self.period_us != 0 {
            return Err(format!(
                "{}: now_us {now_us} is not a multiple of the device period {} µs",
                self.name, self.period_us
            ));
        }
        let seq = (now_us / self.period_us) as u32;
        let inputs = Inputs {
            encoder_counts: frame.encoder_counts,
            force_counts: frame.force_counts,
        };
        let msg = wire::sensor_frame(seq, &inputs);
        let mut refusals = Vec::new();
        let mut duty = None;
        let mut telemetry = None;
        for attempt in 0..self.options.max_attempts {
            if attempt > 0 {
                self.stats.retransmits += 1;
            }
            self.send(&msg)?;
            let deadline = Instant::now() + self.options.reply_timeout;
            loop {
                match self.next(deadline)? {
                    None => {
                        self.stats.timeouts += 1;
                        break;
                    }
                    Some(Ok(DeviceMsg::ActuationFrame { seq: s, duty: d })) if s == seq => duty = Some(d),
                    Some(Ok(m @ DeviceMsg::Telemetry { time_us, .. }))
                        if time_us == now_us && duty.is_some() =>
                    {
                        telemetry = Some(wire::telemetry_from_wire(&m).ok_or_else(|| {
                            format!("{}: telemetry with an unknown state: {m:?}", self.name)
                        })?);
                    }
                    Some(Ok(DeviceMsg::FaultReport { kind, detail })) => {
                        if self.note_report(kind, detail, &mut refusals) && duty.is_none() {
                            // The device dropped a frame, likely this one: resend now.
                            break;
                        }
                    }
                    Some(Ok(_)) => self.stats.stale_replies += 1,
                    // A broken reply: ask again (the device answers from its cache).
                    Some(Err(_)) => break,
                }
                if let (Some(duty), Some(telemetry)) = (duty, telemetry) {
                    self.next_seq = seq.wrapping_add(1);
                    return Ok(TickReply { duty, telemetry });
                }
            }
        }
        Err(format!(
            "{}: no reply to sensor frame {seq} after {} attempts",
            self.name, self.options.max_attempts
        ))
    }

    fn name(&self) -> String {
        self.name.clone()
    }

    fn link_errors(&self) -> u64 {
        self.stats().total()
    }
}

/// Test-only fault injection into a byte stream (host → device frames, and
/// device → host corruption), at given frame indices.
#[cfg(test)]
pub mod fault {
    use std::io::{self, Read, Write};
    use std::sync::{Arc, Mutex};

    /// What to do to one frame.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Fault {
        /// XOR the byte at this offset (clamped to the frame) with a value
        /// that keeps it non-zero, so the frame stays one frame.
        Corrupt {
            /// Offset in the frame.
            offset: usize,
        },
        /// Do not send the frame at all.
        Drop,
        /// Send only the first `keep` bytes and then the delimiter.
        Truncate {
            /// Bytes kept.
            keep: usize,
        },
    }

    /// The shared plan and record of an injector.
    #[derive(Debug, Default)]
    pub struct Plan {
        /// (frame index, fault) for host → device frames.
        pub tx: Vec<(u64, Fault)>,
        /// (frame index, byte offset) corruptions of device → host frames.
        pub rx_corrupt: Vec<(u64, usize)>,
        /// Host → device frames seen so far.
        pub tx_frames: u64,
        /// Device → host frames seen so far.
        pub rx_frames: u64,
        rx_offset: usize,
        /// Faults applied, in order.
        pub applied: Vec<(u64, Fault)>,
        /// Device → host corruptions applied (frame indices).
        pub rx_applied: Vec<u64>,
    }

    /// The byte stream `S` with the faults of a shared [`Plan`].
    #[derive(Debug)]
    pub struct FaultInjector<S> {
        inner: S,
        pending: Vec<u8>,
        plan: Arc<Mutex<Plan>>,
    }

    impl<S> FaultInjector<S> {
        /// Wraps `inner`; returns the injector and the handle of its plan.
        pub fn new(inner: S) -> (Self, Arc<Mutex<Plan>>) {
            let plan = Arc::new(Mutex::new(Plan::default()));
            (
                Self {
                    inner,
                    pending: Vec::new(),
                    plan: Arc::clone(&plan),
                },
                plan,
            )
        }
    }

    fn flip(b: u8) -> u8 {
        if b ^ 0x55 == 0 {
            b ^ 0xAA
        } else {
            b ^ 0x55
        }
    }

    impl<S: Write> Write for FaultInjector<S> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            for &b in buf {
                self.pending.push(b);
                if b != 0 {
                    continue;
                }
                let mut frame = std::mem::take(&mut self.pending);
                let mut plan = self.plan.lock().expect("fault plan");
                let index = plan.tx_frames;
                plan.tx_frames += 1;
                let fault = plan.tx.iter().find(|(i, _)| *i == index).map(|(_, f)| *f);
                if let Some(f) = fault {
                    plan.applied.push((index, f));
                    let body = frame.len() - 1;
                    match f {
                        Fault::Corrupt { offset } => {
                            let k = offset.min(body.saturating_sub(1));
                            frame[k] = flip(frame[k]);
                        }
                        Fault::Drop => frame.clear(),
                        Fault::Truncate { keep } => {
                            frame.truncate(keep.min(body.saturating_sub(1)));
                            frame.push(0);
                        }
                    }
                }
                drop(plan);
                self.inner.write_all(&frame)?;
            }
            Ok(buf.len())
        }

        fn flush(&mut self) -> io::Result<()> {
            self.inner.flush()
        }
    }

    impl<S: Read> Read for FaultInjector<S> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let n = self.inner.read(buf)?;
            let mut plan = self.plan.lock().expect("fault plan");
            for b in &mut buf[..n] {
                let (index, offset) = (plan.rx_frames, plan.rx_offset);
                if *b == 0 {
                    plan.rx_frames += 1;
                    plan.rx_offset = 0;
                    continue;
                }
                plan.rx_offset += 1;
                if plan.rx_corrupt.contains(&(index, offset)) {
                    *b = flip(*b);
                    plan.rx_applied.push(index);
                }
            }
            Ok(n)
        }
    }
}
