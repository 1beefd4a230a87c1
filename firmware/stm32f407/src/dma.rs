//! DMA streams (RM0090 §10 "DMA controller"), one handle per stream.
//!
//! Stream use (request mapping, RM0090 §10.3.3, tables "DMA1 request
//! mapping" and "DMA2 request mapping"):
//! * DMA1 stream 5 channel 4: USART2_RX, circular, into the RX ring;
//! * DMA1 stream 6 channel 4: USART2_TX, one chunk of the TX queue at a time;
//! * DMA2 stream 0 channel 0: ADC1, circular, into the force scan buffer.
//!
//! Direct mode (no FIFO: FCR left at reset), peripheral and memory of the
//! same width, single transfers. Every stream is configured by
//! [`Stream::start`] following the procedure of §10.3.17 "Stream
//! configuration procedure" (disable and wait for EN = 0, clear the flags,
//! addresses, count, control word, then EN).
//!
//! `unsafe`: the controllers are reached through the PAC's pointers after
//! their singletons were consumed ([`controller`]); each [`Stream`] only
//! touches its own stream's registers and its own bits of the
//! write-1-to-clear flag register, so handles in different tasks do not
//! interfere; addresses written to PAR/M0AR are raw writes.
#![allow(unsafe_code)]

use delta_board_logic::bounded_wait;
use delta_board_logic::dma::{flag_shift, flags_in_high_register, ALL_FLAGS};
use stm32f4xx_hal::pac;

/// Register block of either DMA controller.
pub type Controller = pac::dma2::RegisterBlock;

/// Polls of EN after clearing it: a stream stops after its current single
/// transfer (§10.3.14 "DMA transfer suspension"), far below this bound.
const DISABLE_SPINS: u32 = 10_000;

/// The registers of a DMA controller, from its consumed singleton.
pub trait IntoController {
    /// The controller's registers.
    fn controller(self) -> &'static Controller;
}

impl IntoController for pac::DMA1 {
    fn controller(self) -> &'static Controller {
        // SAFETY: the singleton is consumed here, once; the streams of the
        // returned block are handed out one [`Stream`] each.
        unsafe { &*pac::DMA1::ptr() }
    }
}

impl IntoController for pac::DMA2 {
    fn controller(self) -> &'static Controller {
        // SAFETY: as for DMA1.
        unsafe { &*pac::DMA2::ptr() }
    }
}

/// Transfer direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Peripheral register → memory (receive, ADC).
    PeripheralToMemory,
    /// Memory → peripheral register (transmit).
    MemoryToPeripheral,
}

/// How a stream is set up for a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Setup {
    /// Request channel (CHSEL).
    pub channel: u8,
    /// Direction.
    pub direction: Direction,
    /// Circular mode (§10.3.8): restart at the buffer start forever.
    pub circular: bool,
    /// 16-bit items (else bytes), on both sides.
    pub half_words: bool,
    /// Interrupts on half transfer, transfer complete, transfer error.
    pub interrupts: bool,
}

/// One stream of one controller.
#[derive(Debug)]
pub struct Stream {
    controller: *const Controller,
    n: u8,
}

// SAFETY: a handle is moved into the one task that uses its stream; the
// pointer is the controller's fixed register address (see the module
// documentation for why handles of different streams do not interfere).
unsafe impl Send for Stream {}

impl Stream {
    /// Stream `n` (0-7) of `dma`. Create one handle per stream only.
    pub fn new(dma: &'static Controller, n: u8) -> Self {
        Self {
            controller: dma,
            n: n & 7,
        }
    }

    fn dma(&self) -> &'static Controller {
        // SAFETY: made from a `&'static Controller` in `new`.
        unsafe { &*self.controller }
    }

    /// The stream's registers (the mask lets the compiler see the index
    /// is in range: no bounds check, nothing here can panic).
    fn st(&self) -> &'static pac::dma2::ST {
        self.dma().st(usize::from(self.n & 7))
    }

    /// The stream's flags, shifted down to bit 0 (`delta_board_logic::dma`
    /// FEIF … TCIF).
    pub fn flags(&self) -> u32 {
        let isr = if flags_in_high_register(self.n) {
            self.dma().hisr().read().bits()
        } else {
            self.dma().lisr().read().bits()
        };
        (isr >> flag_shift(self.n)) & ALL_FLAGS
    }

    /// Clears the flags in `mask` (bit 0 based).
    pub fn clear_flags(&self, mask: u32) {
        let bits = (mask & ALL_FLAGS) << flag_shift(self.n);
        // SAFETY: write-1-to-clear; only this stream's bits are 1.
        if flags_in_high_register(self.n) {
            self.dma().hifcr().write(|w| unsafe { w.bits(bits) });
        } else {
            self.dma().lifcr().write(|w| unsafe { w.bits(bits) });
        }
    }

    /// Items left (NDTR, §10.5.6): counts down, reloaded in circular mode.
    pub fn remaining(&self) -> u16 {
        self.st().ndtr().read().ndt().bits()
    }

    /// True while the stream is enabled (EN is cleared by the hardware at
    /// the end of a normal-mode transfer).
    pub fn is_enabled(&self) -> bool {
        self.st().cr().read().en().bit_is_set()
    }

    /// Disables the stream and waits (bounded) until it stopped.
    pub fn stop(&self) -> bool {
        let st = self.st();
        st.cr().modify(|_, w| w.en().clear_bit());
        bounded_wait(DISABLE_SPINS, || st.cr().read().en().bit_is_clear())
    }

    /// (Re)starts a transfer of `items` between the peripheral register at
    /// `peripheral` and memory at `memory`. False when the stream did not
    /// stop in time (then nothing is started).
    pub fn start(&self, setup: Setup, peripheral: u32, memory: u32, items: u16) -> bool {
        if !self.stop() {
            return false;
        }
        self.clear_flags(ALL_FLAGS);
        let st = self.st();
        // SAFETY: plain addresses; the caller passes a peripheral data
        // register and a 'static buffer of at least `items` items.
        st.par().write(|w| unsafe { w.pa().bits(peripheral) });
        st.m0ar().write(|w| unsafe { w.m0a().bits(memory) });
        st.ndtr().write(|w| w.ndt().set(items));
        st.cr().write(|w| {
            w.chsel().set(setup.channel);
            match setup.direction {
                Direction::PeripheralToMemory => w.dir().peripheral_to_memory(),
                Direction::MemoryToPeripheral => w.dir().memory_to_peripheral(),
            };
            if setup.half_words {
                w.psize().bits16().msize().bits16();
            } else {
                w.psize().bits8().msize().bits8();
            }
            w.minc().incremented();
            w.pinc().fixed();
            w.circ().bit(setup.circular);
            w.pl().very_high();
            w.htie().bit(setup.interrupts && setup.circular);
            w.tcie().bit(setup.interrupts);
            w.teie().bit(setup.interrupts)
        });
        // The buffer writes must be done before the stream reads memory.
        cortex_m::asm::dmb();
        st.cr().modify(|_, w| w.en().set_bit());
        true
    }
}
