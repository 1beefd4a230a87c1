//! The host link's board side: what travels between the tasks, the
//! transmit byte queue, and the few board-specific messages. The mapping
//! between `delta_proto` messages and controller types is
//! `delta_controller::wire` (shared with the QEMU firmware and the host),
//! used through [`host_command`] and [`outgoing_msg`] only.

use delta_controller::wire;
use delta_controller::{CommandError, FaultKind, HostCommand, Telemetry};
use delta_proto::{BoardId, DeviceMsg, HostMsg, PROTOCOL_VERSION};

/// Control tick rate this firmware is built for, Hz (`Config::tick_rate_hz`,
/// also the TIM7 rate).
pub const TICK_RATE_HZ: u32 = 1000;

/// Every this many ticks one telemetry frame is sent: 1 kHz / 20 = 50 Hz.
/// A telemetry frame is ≈ 110 bytes on the wire, ≈ 10 ms at 115 200 Bd, so
/// 50 Hz uses about half the link and leaves room for replies.
pub const TELEMETRY_DECIMATION: u32 = 20;

/// What the serial receive interrupt hands to the command task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming {
    /// A decoded, CRC-checked message.
    Msg(HostMsg),
    /// A `Hello` of another major version (or the PIL exit request, which
    /// means nothing on hardware): answered with our `HelloReply` so that
    /// the host can report the mismatch.
    HelloMismatch,
    /// A frame that did not decode; the decoder's error count so far.
    FrameError(u32),
}

/// What the tasks hand to the telemetry (transmit) task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outgoing {
    /// Answer a `Hello`.
    HelloReply,
    /// One decimated telemetry record from the tick.
    Telemetry(Telemetry),
    /// The app entered the Fault state.
    Fault(FaultKind),
    /// A command was refused: the message and why.
    Refused(HostMsg, CommandError),
    /// A frame did not decode: decoder errors so far.
    LinkError(u32),
}

/// Firmware version `[major, minor, patch]` (the controller crate's, as in
/// the other firmware images).
pub const FIRMWARE_VERSION: [u8; 3] = wire::FIRMWARE_VERSION;

/// The controller command of a host message; `None` for messages the board
/// answers itself (`Hello`) or ignores (`SensorFrame`, processor-in-the-loop
/// only: this board has real sensors).
pub fn host_command(msg: &HostMsg) -> Option<HostCommand> {
    wire::command_from_wire(msg)
}

/// The wire message of an outgoing record.
pub fn outgoing_msg(out: &Outgoing) -> DeviceMsg {
    match *out {
        Outgoing::HelloReply => DeviceMsg::HelloReply {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: FIRMWARE_VERSION,
            board: BoardId::Stm32f407,
            tick_rate_hz: TICK_RATE_HZ,
        },
        Outgoing::Telemetry(t) => wire::telemetry_to_wire(&t),
        Outgoing::Fault(kind) => wire::fault_report(kind),
        Outgoing::Refused(msg, err) => DeviceMsg::FaultReport {
            kind: delta_proto::FaultKind::Internal,
            detail: wire::refusal_detail(&msg, err),
        },
        Outgoing::LinkError(errors) => DeviceMsg::FaultReport {
            kind: delta_proto::FaultKind::Link,
            detail: u16::try_from(errors).unwrap_or(u16::MAX),
        },
    }
}

/// Transmit byte queue between the telemetry task (producer, whole frames)
/// and the USART2 interrupt (consumer, one byte per TXE).
pub struct TxQueue<const N: usize> {
    buf: [u8; N],
    head: usize,
    len: usize,
    /// Frames dropped because the queue was full.
    pub dropped_frames: u32,
}

impl<const N: usize> TxQueue<N> {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            buf: [0; N],
            head: 0,
            len: 0,
            dropped_frames: 0,
        }
    }

    /// Appends the whole `frame`, or nothing (and counts a drop) when it
    /// does not fit: a partial frame would only cost the host a resync.
    pub fn push_frame(&mut self, frame: &[u8]) -> bool {
        if N - self.len < frame.len() {
            self.dropped_frames = self.dropped_frames.wrapping_add(1);
            return false;
        }
        for &b in frame {
            self.buf[(self.head + self.len) % N] = b;
            self.len += 1;
        }
        true
    }

    /// Takes the oldest byte.
    pub fn pop(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let b = self.buf[self.head];
        self.head = (self.head + 1) % N;
        self.len -= 1;
        Some(b)
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<const N: usize> Default for TxQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}
