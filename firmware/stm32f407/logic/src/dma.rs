//! Memory shared with a DMA stream, and the layout of the stream flags.
//!
//! A DMA stream reads or writes its buffer while the program runs, outside
//! the Rust abstract machine. The buffers here are arrays of atomics
//! (interior mutability, same layout as `u8`/`u16`), so the program never
//! holds a `&mut` to memory the controller writes, and every element access
//! is a single load or store of the element's width. Ordering against the
//! stream's registers is the board code's job: a `dmb` between filling a
//! buffer and enabling the stream (RM0090 §10.3.17 "Stream configuration procedure": the last
//! step only starts the stream; the memory writes must be complete before it).

use core::sync::atomic::{AtomicU16, AtomicU8, Ordering};

/// A byte buffer for a DMA stream (USART RX ring, TX queue storage).
#[derive(Debug)]
pub struct DmaBytes<const N: usize> {
    buf: [AtomicU8; N],
}

impl<const N: usize> DmaBytes<N> {
    /// Length, bytes; the stream's NDTR counts at most this (16-bit
    /// register, RM0090 §10.5.6: 0..=65535 items).
    pub const LEN: usize = {
        assert!(N > 0 && N <= 65_535, "a DMA stream moves 1..=65535 items");
        N
    };

    /// A zeroed buffer (usable in a `static`).
    pub const fn new() -> Self {
        Self {
            buf: [const { AtomicU8::new(0) }; N],
        }
    }

    /// Address of element 0, for the stream's memory address register.
    pub fn as_mut_ptr(&self) -> *mut u8 {
        self.buf.as_ptr().cast::<u8>().cast_mut()
    }

    /// Element `i` (modulo the length).
    pub fn get(&self, i: usize) -> u8 {
        self.buf[i % Self::LEN].load(Ordering::Relaxed)
    }

    /// Stores element `i` (modulo the length).
    pub fn set(&self, i: usize, value: u8) {
        self.buf[i % Self::LEN].store(value, Ordering::Relaxed);
    }
}

impl<const N: usize> Default for DmaBytes<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// A half-word buffer for a DMA stream (ADC results, RM0090 §13.8.1: the
/// 12-bit right-aligned conversion in a 16-bit data register).
#[derive(Debug)]
pub struct DmaHalfWords<const N: usize> {
    buf: [AtomicU16; N],
}

impl<const N: usize> DmaHalfWords<N> {
    /// Length, items (1..=65535, see [`DmaBytes::LEN`]).
    pub const LEN: usize = {
        assert!(N > 0 && N <= 65_535, "a DMA stream moves 1..=65535 items");
        N
    };

    /// A zeroed buffer (usable in a `static`).
    pub const fn new() -> Self {
        Self {
            buf: [const { AtomicU16::new(0) }; N],
        }
    }

    /// Address of element 0, for the stream's memory address register.
    pub fn as_mut_ptr(&self) -> *mut u16 {
        self.buf.as_ptr().cast::<u16>().cast_mut()
    }

    /// Element `i` (modulo the length).
    pub fn get(&self, i: usize) -> u16 {
        self.buf[i % Self::LEN].load(Ordering::Relaxed)
    }

    /// Stores element `i` (modulo the length).
    pub fn set(&self, i: usize, value: u16) {
        self.buf[i % Self::LEN].store(value, Ordering::Relaxed);
    }
}

impl<const N: usize> Default for DmaHalfWords<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// FIFO error flag of a stream, before [`flag_shift`] (RM0090 §10.5.1).
pub const FEIF: u32 = 1 << 0;
/// Direct-mode error flag.
pub const DMEIF: u32 = 1 << 2;
/// Transfer error flag.
pub const TEIF: u32 = 1 << 3;
/// Half-transfer flag.
pub const HTIF: u32 = 1 << 4;
/// Transfer-complete flag.
pub const TCIF: u32 = 1 << 5;
/// Every flag of a stream.
pub const ALL_FLAGS: u32 = FEIF | DMEIF | TEIF | HTIF | TCIF;

/// Bit offset of stream `stream`'s flags in LISR/LIFCR (streams 0-3) or
/// HISR/HIFCR (streams 4-7), RM0090 §10.5.1-10.5.4: 0, 6, 16, 22.
pub const fn flag_shift(stream: u8) -> u32 {
    match stream % 4 {
        0 => 0,
        1 => 6,
        2 => 16,
        _ => 22,
    }
}

/// True when stream `stream`'s flags are in the high registers (HISR/HIFCR).
pub const fn flags_in_high_register(stream: u8) -> bool {
    stream >= 4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_flags_sit_where_rm0090_puts_them() {
        // DMA1 stream 5 (USART2 RX): TCIF5 = HISR bit 11, HTIF5 = bit 10.
        assert_eq!(TCIF << flag_shift(5), 1 << 11);
        assert_eq!(HTIF << flag_shift(5), 1 << 10);
        assert!(flags_in_high_register(5));
        // DMA1 stream 6 (USART2 TX): TCIF6 = HISR bit 21, TEIF6 = bit 19.
        assert_eq!(TCIF << flag_shift(6), 1 << 21);
        assert_eq!(TEIF << flag_shift(6), 1 << 19);
        // DMA2 stream 0 (ADC1): TCIF0 = LISR bit 5, FEIF0 = bit 0.
        assert_eq!(TCIF << flag_shift(0), 1 << 5);
        assert!(!flags_in_high_register(0));
        // Stream 3/7: TCIF = bit 27.
        assert_eq!(TCIF << flag_shift(7), 1 << 27);
        assert_eq!(ALL_FLAGS << flag_shift(3), 0b11_1101 << 22);
    }

    #[test]
    fn buffers_wrap_their_index_and_keep_values() {
        let b = DmaBytes::<4>::new();
        b.set(5, 7);
        assert_eq!(b.get(1), 7);
        assert_eq!(b.get(0), 0);
        let h = DmaHalfWords::<3>::new();
        h.set(2, 4095);
        assert_eq!(h.get(5), 4095);
        assert_eq!(h.as_mut_ptr() as usize % 2, 0, "half-word aligned");
    }
}
