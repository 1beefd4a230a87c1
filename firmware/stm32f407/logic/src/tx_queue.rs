//! The transmit queue: whole frames in, contiguous chunks out to a DMA
//! stream in normal (one-shot) mode.
//!
//! Producers append whole frames into the free part of a [`DmaBytes`] ring;
//! the transfer-complete interrupt hands the stream the next contiguous
//! chunk (at most up to the end of the ring, so a wrapped frame goes out
//! as two transfers). The chunk in flight lies inside the queued bytes,
//! and producers only write outside them, so the stream never reads a byte
//! that is being overwritten.

use crate::dma::DmaBytes;

/// A chunk handed to the stream: start index in the ring and length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Chunk {
    /// Index of the first byte in the ring.
    pub start: usize,
    /// Bytes, ≥ 1.
    pub len: usize,
}

/// Queue state (indices only; the bytes live in a [`DmaBytes`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TxQueue<const N: usize> {
    head: usize,
    len: usize,
    in_flight: usize,
    dropped_frames: u32,
}

impl<const N: usize> TxQueue<N> {
    /// An empty, idle queue.
    pub const fn new() -> Self {
        Self {
            head: 0,
            len: 0,
            in_flight: 0,
            dropped_frames: 0,
        }
    }

    /// Appends the whole `frame` into `ring`, or nothing (and counts a drop)
    /// when it does not fit: a partial frame would only cost the host a
    /// resynchronisation. Empty frames are ignored.
    pub fn push_frame(&mut self, ring: &DmaBytes<N>, frame: &[u8]) -> bool {
        if frame.len() > N - self.len {
            self.dropped_frames = self.dropped_frames.wrapping_add(1);
            return false;
        }
        for (k, &b) in frame.iter().enumerate() {
            ring.set(self.head + self.len + k, b);
        }
        self.len += frame.len();
        true
    }

    /// When the stream is idle and bytes are queued: the next contiguous
    /// chunk, now in flight until [`TxQueue::complete`].
    pub fn start(&mut self) -> Option<Chunk> {
        if self.in_flight > 0 || self.len == 0 {
            return None;
        }
        let len = self.len.min(N - self.head);
        self.in_flight = len;
        Some(Chunk {
            start: self.head,
            len,
        })
    }

    /// The chunk in flight left the ring (transfer complete, or aborted
    /// after a transfer error: its bytes are then lost to the host, who
    /// notices a bad frame).
    pub fn complete(&mut self) {
        self.head = (self.head + self.in_flight) % N;
        self.len -= self.in_flight;
        self.in_flight = 0;
    }

    /// True while a chunk is in flight.
    pub fn is_busy(&self) -> bool {
        self.in_flight > 0
    }

    /// Bytes queued (including the chunk in flight).
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Frames refused because the queue was full.
    pub fn dropped_frames(&self) -> u32 {
        self.dropped_frames
    }
}

impl<const N: usize> Default for TxQueue<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// Copies what the stream would send for `c`.
    fn read<const N: usize>(ring: &DmaBytes<N>, c: Chunk) -> Vec<u8> {
        (c.start..c.start + c.len).map(|i| ring.get(i)).collect()
    }

    #[test]
    fn frames_go_out_in_order_and_a_wrapped_frame_in_two_chunks() {
        let ring = DmaBytes::<8>::new();
        let mut q = TxQueue::<8>::new();
        assert_eq!(q.start(), None);
        assert!(q.push_frame(&ring, &[1, 2, 3, 4, 5]));
        let c = q.start().unwrap();
        assert_eq!(read(&ring, c), [1, 2, 3, 4, 5]);
        assert_eq!(q.start(), None, "one chunk at a time");
        q.complete();
        assert!(q.push_frame(&ring, &[6, 7, 8, 9, 10])); // indices 5..10: wraps
        let c1 = q.start().unwrap();
        assert_eq!(read(&ring, c1), [6, 7, 8]);
        q.complete();
        let c2 = q.start().unwrap();
        assert_eq!((c2.start, read(&ring, c2)), (0, std::vec![9, 10]));
        q.complete();
        assert!(q.is_empty() && !q.is_busy());
    }

    #[test]
    fn a_full_queue_refuses_whole_frames_and_counts_them() {
        let ring = DmaBytes::<8>::new();
        let mut q = TxQueue::<8>::new();
        assert!(q.push_frame(&ring, &[0; 6]));
        assert!(!q.push_frame(&ring, &[0; 3]));
        assert_eq!((q.len(), q.dropped_frames()), (6, 1));
        assert!(q.push_frame(&ring, &[0; 2]));
        assert_eq!(q.len(), 8);
    }

    #[test]
    fn producers_never_overwrite_the_chunk_in_flight() {
        const N: usize = 32;
        let ring = DmaBytes::<N>::new();
        let mut q = TxQueue::<N>::new();
        let mut lcg = 99u32;
        let mut value = 0u8;
        let mut sent = Vec::new();
        let mut accepted = Vec::new();
        for _ in 0..5_000 {
            lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let len = 1 + (lcg >> 20) as usize % 12;
            let frame: Vec<u8> = (0..len)
                .map(|_| {
                    value = value.wrapping_add(1);
                    value
                })
                .collect();
            if q.push_frame(&ring, &frame) {
                accepted.extend_from_slice(&frame);
            }
            if let Some(c) = q.start() {
                let before = read(&ring, c);
                // More frames arrive while the chunk is on the wire.
                lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let extra: Vec<u8> = (0..(lcg >> 28) as usize).map(|_| 0xEE).collect();
                if q.push_frame(&ring, &extra) {
                    accepted.extend_from_slice(&extra);
                }
                assert_eq!(read(&ring, c), before, "chunk changed while in flight");
                sent.extend(before);
                q.complete();
            }
        }
        while let Some(c) = q.start() {
            sent.extend(read(&ring, c));
            q.complete();
        }
        assert!(q.dropped_frames() > 0, "the test must fill the queue");
        assert_eq!(sent, accepted);
    }
}
