//! Fault injection into a byte stream: at given frame indices (host →
//! device frames corrupted, dropped or truncated, device → host bytes
//! corrupted or frames dropped; the link-fault tests), and at random with
//! given rates while [`Plan::active`] (frames lost both ways, bytes
//! corrupted, host frames duplicated or delayed behind the next one, the
//! first transmission of a named command lost; `host-sim run --faults`).
//! Wraps any [`Transport`]. The random faults are drawn from a seeded
//! generator, so an in-process run repeats exactly.

use std::io::{self, Read, Write};
use std::sync::{Arc, Mutex};

use delta_proto::{decode_frame, HostMsg};
use delta_sim::NoiseSource;

use crate::client::Transport;

/// Random link faults, each a probability in [0, 1).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rates {
    /// A frame (either direction) is lost.
    pub loss: f64,
    /// A byte (either direction, delimiters excepted) is flipped.
    pub corrupt: f64,
    /// A host → device frame is sent twice.
    pub duplicate: f64,
    /// A host → device frame is held back and sent after the next one.
    pub reorder: f64,
}

/// What the random faults did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Injected {
    /// Host → device frames lost.
    pub tx_lost: u64,
    /// Device → host frames lost.
    pub rx_lost: u64,
    /// Bytes flipped, both directions.
    pub bytes_corrupted: u64,
    /// Host → device frames sent twice.
    pub duplicated: u64,
    /// Host → device frames sent after the next one.
    pub reordered: u64,
    /// Commands whose first transmission was lost.
    pub commands_lost: u64,
}

impl Injected {
    /// Frames lost, both directions (a held-back frame is not lost).
    pub fn frames_lost(&self) -> u64 {
        self.tx_lost + self.rx_lost + self.commands_lost
    }

    /// Every injected event.
    pub fn total(&self) -> u64 {
        self.frames_lost() + self.bytes_corrupted + self.duplicated + self.reordered
    }
}

/// The random faults' draws (SplitMix64, [`NoiseSource`]).
#[derive(Debug, Clone)]
struct Draw(NoiseSource);

impl Default for Draw {
    fn default() -> Self {
        Self(NoiseSource::new(0))
    }
}

impl Draw {
    /// True with probability `p` (no draw when `p` ≤ 0).
    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.0.uniform() < p
    }
}

/// What to do to one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameFault {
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
    pub tx: Vec<(u64, FrameFault)>,
    /// (frame index, byte offset) corruptions of device → host frames.
    pub rx_corrupt: Vec<(u64, usize)>,
    /// Device → host frames (by index) not delivered at all.
    pub rx_drop: Vec<u64>,
    /// Device → host frames from this index on are not delivered.
    pub rx_drop_from: Option<u64>,
    /// Host → device frames seen so far.
    pub tx_frames: u64,
    /// Device → host frames seen so far.
    pub rx_frames: u64,
    rx_offset: usize,
    /// Faults applied, in order.
    pub applied: Vec<(u64, FrameFault)>,
    /// Device → host corruptions applied (frame indices).
    pub rx_applied: Vec<u64>,
    /// Device → host frames dropped (indices).
    pub rx_dropped: Vec<u64>,
    /// Random faults, applied while [`Plan::active`].
    pub rates: Rates,
    /// Whether the random faults apply now.
    pub active: bool,
    /// Lose the first transmission of the next command of this name
    /// ([`delta_proto::Command::name`]).
    pub lose_command: Option<&'static str>,
    /// What the random faults did.
    pub injected: Injected,
    draw: Draw,
    held: Option<Vec<u8>>,
    rx_losing: bool,
}

impl Plan {
    /// Seeds the generator of the random faults.
    pub fn seed(&mut self, seed: u64) {
        self.draw = Draw(NoiseSource::new(seed));
    }

    /// Applies the random faults and the command loss to one host → device
    /// frame; returns what to send (possibly nothing, possibly two frames).
    fn random_tx(&mut self, mut frame: Vec<u8>) -> Vec<u8> {
        if let Some(name) = self.lose_command {
            let mut body = frame.clone();
            body.pop();
            if let Ok(HostMsg::Command { command, .. }) = decode_frame::<HostMsg>(&mut body) {
                if command.name() == name {
                    self.lose_command = None;
                    self.injected.commands_lost += 1;
                    return Vec::new();
                }
            }
        }
        if !self.active {
            return frame;
        }
        if self.draw.chance(self.rates.loss) {
            self.injected.tx_lost += 1;
            return self.held.take().unwrap_or_default();
        }
        let body = frame.len().saturating_sub(1);
        for b in frame.iter_mut().take(body) {
            if self.draw.chance(self.rates.corrupt) {
                *b = flip(*b);
                self.injected.bytes_corrupted += 1;
            }
        }
        if self.draw.chance(self.rates.duplicate) {
            self.injected.duplicated += 1;
            frame.extend_from_within(..);
        }
        if self.held.is_none() && self.draw.chance(self.rates.reorder) {
            self.injected.reordered += 1;
            self.held = Some(frame);
            return Vec::new();
        }
        if let Some(held) = self.held.take() {
            frame.extend_from_slice(&held);
        }
        frame
    }
}

/// The byte stream `S` with the faults of a shared [`Plan`].
#[derive(Debug)]
pub struct FaultInjector<S> {
    inner: S,
    pending: Vec<u8>,
    plan: Arc<Mutex<Plan>>,
}

impl<S> FaultInjector<S> {
    /// The wrapped stream.
    pub fn inner(&self) -> &S {
        &self.inner
    }

    /// The wrapped stream, mutable.
    pub fn inner_mut(&mut self) -> &mut S {
        &mut self.inner
    }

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

impl<S> FaultInjector<S> {
    /// The host → device bytes `buf` with the plan's faults applied: what
    /// reaches the device (complete frames; the bytes of a frame not yet
    /// complete wait for its end). For a transport that takes the host's
    /// bytes another way than [`Write`] (the lockstep virtual board's
    /// step).
    pub fn filter_tx(&mut self, buf: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        for &b in buf {
            self.pending.push(b);
            if b != 0 {
                continue;
            }
            let mut frame = std::mem::take(&mut self.pending);
            let mut plan = self.plan.lock().unwrap_or_else(|p| p.into_inner());
            let index = plan.tx_frames;
            plan.tx_frames += 1;
            let fault = plan.tx.iter().find(|(i, _)| *i == index).map(|(_, f)| *f);
            if let Some(f) = fault {
                plan.applied.push((index, f));
                let body = frame.len() - 1;
                match f {
                    FrameFault::Corrupt { offset } => {
                        let k = offset.min(body.saturating_sub(1));
                        frame[k] = flip(frame[k]);
                    }
                    FrameFault::Drop => frame.clear(),
                    FrameFault::Truncate { keep } => {
                        frame.truncate(keep.min(body.saturating_sub(1)));
                        frame.push(0);
                    }
                }
            }
            let frame = plan.random_tx(frame);
            out.extend(frame);
        }
        out
    }
}

impl<S: Write> Write for FaultInjector<S> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let out = self.filter_tx(buf);
        if !out.is_empty() {
            self.inner.write_all(&out)?;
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
        let mut plan = self.plan.lock().unwrap_or_else(|p| p.into_inner());
        let mut kept = 0;
        for k in 0..n {
            let mut b = buf[k];
            let (index, offset) = (plan.rx_frames, plan.rx_offset);
            if offset == 0 {
                // A new frame: lost at random?
                let loss = plan.rates.loss;
                plan.rx_losing = plan.active && plan.draw.chance(loss);
                if plan.rx_losing {
                    plan.injected.rx_lost += 1;
                }
            }
            let dropped = plan.rx_losing
                || plan.rx_drop.contains(&index)
                || plan.rx_drop_from.is_some_and(|from| index >= from);
            if b == 0 {
                plan.rx_frames += 1;
                plan.rx_offset = 0;
                if dropped {
                    plan.rx_dropped.push(index);
                }
            } else {
                plan.rx_offset += 1;
                if plan.rx_corrupt.contains(&(index, offset)) {
                    b = flip(b);
                    plan.rx_applied.push(index);
                }
                let corrupt = plan.rates.corrupt;
                if plan.active && plan.draw.chance(corrupt) {
                    b = flip(b);
                    plan.injected.bytes_corrupted += 1;
                }
            }
            if !dropped {
                buf[kept] = b;
                kept += 1;
            }
        }
        if n > 0 && kept == 0 {
            // Everything read was dropped: nothing arrived (not the end of
            // the stream).
            return Err(io::Error::new(io::ErrorKind::WouldBlock, "frame dropped"));
        }
        Ok(kept)
    }
}

impl<S: Transport> Transport for FaultInjector<S> {
    fn peer_connected(&self) -> bool {
        self.inner.peer_connected()
    }

    fn after_exit(&mut self) {
        self.inner.after_exit();
    }

    fn drained(&self) -> bool {
        self.inner.drained()
    }

    fn silence(&mut self, idle_us: u64, step_us: u64) {
        self.inner.silence(idle_us, step_us);
    }
}
