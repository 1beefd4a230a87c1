//! Fault injection into a byte stream at given frame indices: host →
//! device frames corrupted, dropped or truncated, device → host bytes
//! corrupted. Wraps any [`Transport`]; used by the link-fault tests.

use std::io::{self, Read, Write};
use std::sync::{Arc, Mutex};

use crate::client::Transport;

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
    pub applied: Vec<(u64, Fault)>,
    /// Device → host corruptions applied (frame indices).
    pub rx_applied: Vec<u64>,
    /// Device → host frames dropped (indices).
    pub rx_dropped: Vec<u64>,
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

impl<S: Write> Write for FaultInjector<S> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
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
        let mut plan = self.plan.lock().unwrap_or_else(|p| p.into_inner());
        let mut kept = 0;
        for k in 0..n {
            let mut b = buf[k];
            let (index, offset) = (plan.rx_frames, plan.rx_offset);
            let dropped =
                plan.rx_drop.contains(&index) || plan.rx_drop_from.is_some_and(|from| index >= from);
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
}
