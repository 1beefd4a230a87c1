//! Streaming decoder: bytes in, messages (or counted errors) out.

use core::fmt;
use core::marker::PhantomData;

use crate::error::ProtoError;
use crate::frame::decode_frame;
use crate::message::{DeviceMsg, HostMsg, WireMessage};

/// Counters of every outcome of a [`Decoder`], one per [`ProtoError`]
/// variant it can report. All counters saturate at `u32::MAX`.
///
/// Every non-empty frame ended by a delimiter produces exactly one outcome;
/// so does every frame that overflows the buffer (counted once, when it
/// overflows) and every [`Decoder::abort_partial`] with bytes pending.
/// Empty frames (consecutive delimiters) are idle fill and not counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct DecoderStats {
    /// Frames decoded into a message.
    pub frames_ok: u32,
    /// [`ProtoError::Cobs`] frames.
    pub cobs_errors: u32,
    /// [`ProtoError::Crc`] frames.
    pub crc_errors: u32,
    /// [`ProtoError::Oversized`] frames.
    pub oversized: u32,
    /// [`ProtoError::Truncated`] frames.
    pub truncated: u32,
    /// [`ProtoError::UnknownMessage`] frames.
    pub unknown_message: u32,
    /// [`ProtoError::Deserialize`] frames.
    pub deserialize_errors: u32,
    /// [`ProtoError::VersionMismatch`] frames.
    pub version_mismatch: u32,
}

impl DecoderStats {
    /// Sum of all error counters (saturating).
    pub fn errors(&self) -> u32 {
        [
            self.cobs_errors,
            self.crc_errors,
            self.oversized,
            self.truncated,
            self.unknown_message,
            self.deserialize_errors,
            self.version_mismatch,
        ]
        .iter()
        .fold(0u32, |acc, &n| acc.saturating_add(n))
    }

    /// All outcomes: [`DecoderStats::frames_ok`] plus
    /// [`DecoderStats::errors`] (saturating).
    pub fn frames_seen(&self) -> u32 {
        self.frames_ok.saturating_add(self.errors())
    }

    fn record<M>(&mut self, result: &Result<M, ProtoError>) {
        let counter = match result {
            Ok(_) => &mut self.frames_ok,
            Err(ProtoError::Cobs) => &mut self.cobs_errors,
            Err(ProtoError::Crc) => &mut self.crc_errors,
            Err(ProtoError::Oversized) => &mut self.oversized,
            Err(ProtoError::Truncated) => &mut self.truncated,
            Err(ProtoError::UnknownMessage { .. }) => &mut self.unknown_message,
            Err(ProtoError::VersionMismatch { .. }) => &mut self.version_mismatch,
            // Deserialize, and the encode-only errors that decode never returns.
            Err(_) => &mut self.deserialize_errors,
        };
        *counter = counter.saturating_add(1);
    }
}

/// Streaming frame decoder for the message set `M` with an `N`-byte frame
/// buffer (COBS bytes of one frame, delimiter excluded; `N = MAX_FRAME` fits
/// every frame this crate encodes).
///
/// Feed it bytes in any chunking; it yields one `Result` per frame. It never
/// panics, never allocates, and after any error it resynchronises at the
/// next `0x00`. A frame longer than `N` is reported as
/// [`ProtoError::Oversized`] as soon as it overflows, and its remaining bytes
/// up to the next delimiter are dropped.
///
/// The decoder holds no session state: a [`ProtoError::VersionMismatch`] is
/// only ever raised for the handshake message itself; ignoring the other
/// messages until a handshake succeeded is the application's job.
pub struct Decoder<M, const N: usize> {
    buf: [u8; N],
    len: usize,
    skipping: bool,
    stats: DecoderStats,
    _msg: PhantomData<fn() -> M>,
}

/// Decoder on the device side: reads [`HostMsg`]s.
pub type HostDecoder<const N: usize> = Decoder<HostMsg, N>;

/// Decoder on the host side: reads [`DeviceMsg`]s.
pub type DeviceDecoder<const N: usize> = Decoder<DeviceMsg, N>;

impl<M, const N: usize> fmt::Debug for Decoder<M, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Decoder")
            .field("capacity", &N)
            .field("pending", &self.len)
            .field("skipping", &self.skipping)
            .field("stats", &self.stats)
            .finish()
    }
}

impl<M: WireMessage, const N: usize> Default for Decoder<M, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: WireMessage, const N: usize> Decoder<M, N> {
    /// An empty decoder with zeroed statistics.
    pub const fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            skipping: false,
            stats: DecoderStats {
                frames_ok: 0,
                cobs_errors: 0,
                crc_errors: 0,
                oversized: 0,
                truncated: 0,
                unknown_message: 0,
                deserialize_errors: 0,
                version_mismatch: 0,
            },
            _msg: PhantomData,
        }
    }

    /// Feeds one byte; returns the outcome of the frame this byte completes
    /// (or overflows), `None` otherwise.
    pub fn feed(&mut self, byte: u8) -> Option<Result<M, ProtoError>> {
        if byte == 0 {
            let len = core::mem::replace(&mut self.len, 0);
            if core::mem::replace(&mut self.skipping, false) || len == 0 {
                return None;
            }
            let result = match self.buf.get_mut(..len) {
                Some(frame) => decode_frame::<M>(frame),
                None => Err(ProtoError::Oversized),
            };
            self.stats.record(&result);
            return Some(result);
        }
        if self.skipping {
            return None;
        }
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
                None
            }
            None => {
                self.len = 0;
                self.skipping = true;
                let result = Err(ProtoError::Oversized);
                self.stats.record(&result);
                Some(result)
            }
        }
    }

    /// Iterator over the outcomes of the frames that `bytes` completes; bytes
    /// of an unfinished last frame stay buffered for the next call. Dropping
    /// the iterator early leaves the unread bytes unfed.
    pub fn feed_slice<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> DecodeIter<'d, 'b, M, N> {
        DecodeIter { decoder: self, bytes }
    }

    /// Gives up on a partly received frame (e.g. after a link idle timeout):
    /// returns and counts [`ProtoError::Truncated`] if bytes were pending,
    /// `None` if the buffer was empty or already skipping an oversized frame.
    /// The next byte starts a new frame.
    pub fn abort_partial(&mut self) -> Option<ProtoError> {
        let len = core::mem::replace(&mut self.len, 0);
        if core::mem::replace(&mut self.skipping, false) || len == 0 {
            return None;
        }
        let result: Result<M, ProtoError> = Err(ProtoError::Truncated);
        self.stats.record(&result);
        result.err()
    }

    /// Bytes of the current, unfinished frame.
    pub fn pending_len(&self) -> usize {
        self.len
    }

    /// The counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Zeroes the counters (the buffer is kept).
    pub fn reset_stats(&mut self) {
        self.stats = DecoderStats::default();
    }
}

/// Iterator returned by [`Decoder::feed_slice`].
pub struct DecodeIter<'d, 'b, M, const N: usize> {
    decoder: &'d mut Decoder<M, N>,
    bytes: &'b [u8],
}

impl<M, const N: usize> fmt::Debug for DecodeIter<'_, '_, M, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DecodeIter")
            .field("decoder", &self.decoder)
            .field("remaining", &self.bytes.len())
            .finish()
    }
}

impl<M: WireMessage, const N: usize> Iterator for DecodeIter<'_, '_, M, N> {
    type Item = Result<M, ProtoError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some((&byte, rest)) = self.bytes.split_first() {
            self.bytes = rest;
            if let Some(result) = self.decoder.feed(byte) {
                return Some(result);
            }
        }
        None
    }
}
