//! Reading a receive DMA stream in circular mode.
//!
//! The stream writes bytes into a [`DmaBytes`] ring and wraps (RM0090
//! §10.3.8 "Circular mode": NDTR is reloaded with the buffer length after
//! the last item). Its remaining-count register NDTR counts down from `N`
//! to 1, so the index the stream writes next is `(N − NDTR) mod N`. The
//! reader owns the read index and consumes everything between the two.
//!
//! Bytes are lost only if the stream laps the reader, i.e. more than `N`
//! bytes arrive between two drains. The board drains on the USART idle
//! line and on the stream's half- and full-transfer interrupts at the
//! highest task priority, so the gap between drains is bounded by one
//! half ring (`N/2` byte times, 11 ms for N = 256 at 115 200 Bd) plus the
//! longest critical section; the protocol's CRC rejects any frame that a
//! lap would have corrupted anyway.

use crate::dma::DmaBytes;

/// The read side of a circular receive ring of `N` bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RingReader<const N: usize> {
    read: usize,
}

impl<const N: usize> RingReader<N> {
    /// A reader at index 0 (where the stream starts).
    pub const fn new() -> Self {
        Self { read: 0 }
    }

    /// The index the stream writes next for the NDTR value `remaining`
    /// (`0` is read as `N`: the reload value; larger values are clamped).
    pub const fn write_index(remaining: u16) -> usize {
        let r = remaining as usize;
        let r = if r == 0 || r > N { N } else { r };
        (N - r) % N
    }

    /// Bytes waiting for NDTR = `remaining`.
    pub const fn available(&self, remaining: u16) -> usize {
        (Self::write_index(remaining) + N - self.read) % N
    }

    /// Hands every byte received up to NDTR = `remaining` to `sink`, in
    /// order; returns how many.
    pub fn drain(&mut self, ring: &DmaBytes<N>, remaining: u16, mut sink: impl FnMut(u8)) -> usize {
        let write = Self::write_index(remaining);
        let mut n = 0;
        while self.read != write {
            sink(ring.get(self.read));
            self.read = (self.read + 1) % N;
            n += 1;
        }
        n
    }
}

impl<const N: usize> Default for RingReader<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// The DMA stream of the test: writes bytes and keeps NDTR like the
    /// hardware (N..=1, reloaded to N after the last item).
    struct Stream<'a, const N: usize> {
        ring: &'a DmaBytes<N>,
        next: usize,
        ndtr: u16,
    }

    impl<'a, const N: usize> Stream<'a, N> {
        fn new(ring: &'a DmaBytes<N>) -> Self {
            Self {
                ring,
                next: 0,
                ndtr: N as u16,
            }
        }

        fn receive(&mut self, bytes: &[u8]) {
            for &b in bytes {
                self.ring.set(self.next, b);
                self.next = (self.next + 1) % N;
                self.ndtr -= 1;
                if self.ndtr == 0 {
                    self.ndtr = N as u16;
                }
            }
        }
    }

    fn drained<const N: usize>(reader: &mut RingReader<N>, ring: &DmaBytes<N>, ndtr: u16) -> Vec<u8> {
        let mut out = Vec::new();
        let n = reader.drain(ring, ndtr, |b| out.push(b));
        assert_eq!(n, out.len());
        out
    }

    #[test]
    fn nothing_to_read_before_the_first_byte() {
        let ring = DmaBytes::<8>::new();
        let mut r = RingReader::<8>::new();
        assert_eq!(r.available(8), 0);
        assert!(drained(&mut r, &ring, 8).is_empty());
    }

    #[test]
    fn ndtr_maps_to_the_write_index() {
        assert_eq!(RingReader::<8>::write_index(8), 0);
        assert_eq!(RingReader::<8>::write_index(1), 7);
        assert_eq!(RingReader::<8>::write_index(3), 5);
        // 0 only appears at the reload instant; it means "back at 0".
        assert_eq!(RingReader::<8>::write_index(0), 0);
        assert_eq!(RingReader::<8>::write_index(200), 0);
    }

    #[test]
    fn bytes_come_out_in_order_across_the_wrap() {
        let ring = DmaBytes::<8>::new();
        let mut s = Stream::new(&ring);
        let mut r = RingReader::<8>::new();
        s.receive(&[1, 2, 3, 4, 5]);
        assert_eq!(r.available(s.ndtr), 5);
        assert_eq!(drained(&mut r, &ring, s.ndtr), [1, 2, 3, 4, 5]);
        s.receive(&[6, 7, 8, 9, 10, 11]); // wraps after 8
        assert_eq!(drained(&mut r, &ring, s.ndtr), [6, 7, 8, 9, 10, 11]);
        s.receive(&[12, 13, 14, 15, 16, 17, 18]); // N - 1 at once
        assert_eq!(drained(&mut r, &ring, s.ndtr), [12, 13, 14, 15, 16, 17, 18]);
    }

    #[test]
    fn random_chunks_below_the_ring_size_are_all_delivered() {
        const N: usize = 64;
        let ring = DmaBytes::<N>::new();
        let mut s = Stream::new(&ring);
        let mut r = RingReader::<N>::new();
        let mut lcg = 12_345u32;
        let mut sent = Vec::new();
        let mut got = Vec::new();
        let mut value = 0u8;
        for _ in 0..2_000 {
            lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let len = (lcg >> 16) as usize % N; // 0..=N-1 between drains
            let chunk: Vec<u8> = (0..len)
                .map(|_| {
                    value = value.wrapping_add(1);
                    value
                })
                .collect();
            s.receive(&chunk);
            sent.extend_from_slice(&chunk);
            got.extend(drained(&mut r, &ring, s.ndtr));
        }
        assert!(sent.len() > 50_000);
        assert_eq!(got, sent);
    }
}
