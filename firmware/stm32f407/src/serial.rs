//! USART2, the host link, with both directions on DMA (RM0090 §30
//! "Universal synchronous asynchronous receiver transmitter (USART)").
//!
//! * 115 200 Bd 8N1, oversampling by 16 (BRR from
//!   `delta_board_logic::timing::usart_brr`, −0.11 % at 42 MHz).
//! * Receive (§30.3.13 "Continuous communication using DMA", reception):
//!   CR3 DMAR, DMA1 stream 5 in circular mode into a [`RX_RING`]-byte ring.
//!   The USART's idle-line interrupt (CR1 IDLEIE: one character time of
//!   idle line after a frame) and the stream's half/full-transfer
//!   interrupts wake the drain, which hands the new bytes to the frame
//!   decoder. Errors (framing, noise, overrun: CR3 EIE) are counted; the
//!   bytes involved fail the frame's CRC.
//! * Transmit: CR3 DMAT, DMA1 stream 6 in normal mode sends one contiguous
//!   chunk of the [`TX_QUEUE`]-byte queue; its transfer-complete interrupt
//!   starts the next chunk.

use delta_board_logic::dma::{DmaBytes, HTIF, TCIF, TEIF};
use delta_board_logic::rx_ring::RingReader;
use delta_board_logic::timing::{usart_baud_error_ppm, usart_brr};
use delta_board_logic::tx_queue::TxQueue;
use stm32f4xx_hal::pac;

use crate::dma::{Direction, Setup, Stream};
use crate::pins::{LinkPins, LINK_BAUD};

/// Receive ring, bytes: 22 ms of a continuous stream at 115 200 Bd; the
/// drain runs at least every half ring (11 ms) and on every idle line.
pub const RX_RING: usize = 256;
/// Transmit queue, bytes: ≈ 5 telemetry frames of ≈ 100 bytes.
pub const TX_QUEUE: usize = 512;

/// APB1 clock of USART2, Hz (`clocks.rs`).
pub const PCLK1_HZ: u32 = 42_000_000;
const BRR: u16 = usart_brr(PCLK1_HZ, LINK_BAUD);
const _: () = {
    let ppm = usart_baud_error_ppm(PCLK1_HZ, LINK_BAUD, BRR);
    assert!(ppm > -5_000 && ppm < 5_000, "baud error beyond 0.5 %");
};

/// DMA1 request channel of USART2 RX (stream 5) and TX (stream 6).
const DMA_CHANNEL: u8 = 4;

static RX_BUF: DmaBytes<RX_RING> = DmaBytes::new();
static TX_BUF: DmaBytes<TX_QUEUE> = DmaBytes::new();

/// Address of USART2's data register (the streams' peripheral side).
fn data_register(usart: &pac::USART2) -> u32 {
    usart.dr().as_ptr() as u32
}

/// The receive side.
#[derive(Debug)]
pub struct SerialRx {
    usart: pac::USART2,
    stream: Stream,
    reader: RingReader<RX_RING>,
}

/// Counts of one drain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Drained {
    /// Line errors seen (framing, noise, overrun), 0 or 1.
    pub line_errors: u32,
    /// The stream reported a transfer error and was restarted.
    pub dma_error: bool,
}

impl SerialRx {
    /// Hands every byte received so far to `sink` and clears the
    /// interrupt causes (idle line, line errors, half/full transfer).
    pub fn drain(&mut self, sink: impl FnMut(u8)) -> Drained {
        let mut out = Drained::default();
        let sr = self.usart.sr().read();
        if sr.idle().bit_is_set() || sr.fe().bit_is_set() || sr.nf().bit_is_set() || sr.ore().bit_is_set() {
            out.line_errors =
                u32::from(sr.fe().bit_is_set() || sr.nf().bit_is_set() || sr.ore().bit_is_set());
            // IDLE, ORE, NF, FE are cleared by reading SR then DR
            // (§30.6.1). The line has been idle for a character time, so
            // no byte is waiting in DR for the DMA: the read takes nothing
            // from the stream.
            let _ = self.usart.dr().read();
        }
        let flags = self.stream.flags();
        self.stream.clear_flags(HTIF | TCIF | TEIF);
        if flags & TEIF != 0 {
            // A transfer error disables the stream (§10.3.18): restart it
            // at the ring's start; bytes in flight are lost (bad CRC).
            out.dma_error = true;
            start_rx(&self.stream, &self.usart);
            self.reader = RingReader::new();
        }
        self.reader.drain(&RX_BUF, self.stream.remaining(), sink);
        out
    }
}

fn start_rx(stream: &Stream, usart: &pac::USART2) -> bool {
    let setup = Setup {
        channel: DMA_CHANNEL,
        direction: Direction::PeripheralToMemory,
        circular: true,
        half_words: false,
        interrupts: true,
    };
    stream.start(
        setup,
        data_register(usart),
        RX_BUF.as_mut_ptr() as u32,
        RX_RING as u16,
    )
}

/// The transmit side: the queue and its stream.
#[derive(Debug)]
pub struct SerialTx {
    stream: Stream,
    queue: TxQueue<TX_QUEUE>,
    data_register: u32,
    dma_errors: u32,
}

impl SerialTx {
    /// Queues a whole frame (or drops it, counted) and starts sending if
    /// the stream is idle.
    pub fn push_frame(&mut self, frame: &[u8]) {
        if self.queue.push_frame(&TX_BUF, frame) {
            self.kick();
        }
    }

    /// The stream's interrupt: the chunk in flight is done (or failed),
    /// start the next.
    pub fn on_interrupt(&mut self) {
        let flags = self.stream.flags();
        self.stream.clear_flags(HTIF | TCIF | TEIF);
        if flags & TEIF != 0 {
            self.dma_errors = self.dma_errors.wrapping_add(1);
        }
        if flags & (TCIF | TEIF) != 0 && !self.stream.is_enabled() {
            self.queue.complete();
        }
        self.kick();
    }

    fn kick(&mut self) {
        if let Some(chunk) = self.queue.start() {
            let setup = Setup {
                channel: DMA_CHANNEL,
                direction: Direction::MemoryToPeripheral,
                circular: false,
                half_words: false,
                interrupts: true,
            };
            let memory = TX_BUF.as_mut_ptr() as u32 + chunk.start as u32;
            if !self
                .stream
                .start(setup, self.data_register, memory, chunk.len as u16)
            {
                // The stream did not stop: drop the chunk rather than wait.
                self.dma_errors = self.dma_errors.wrapping_add(1);
                self.queue.complete();
            }
        }
    }

    /// Frames dropped because the queue was full.
    pub fn dropped_frames(&self) -> u32 {
        self.queue.dropped_frames()
    }

    /// Transfer errors of the stream.
    pub fn dma_errors(&self) -> u32 {
        self.dma_errors
    }
}

/// Configures USART2 (clock enabled by the caller) and both streams;
/// starts receiving.
pub fn setup(
    usart: pac::USART2,
    _pins: LinkPins,
    rx_stream: Stream,
    tx_stream: Stream,
) -> (SerialRx, SerialTx) {
    usart.cr1().write(|w| w.ue().clear_bit());
    usart.brr().write(|w| {
        w.div_mantissa()
            .set(BRR >> 4)
            .div_fraction()
            .set((BRR & 0xF) as u8)
    });
    usart.cr2().write(|w| w.stop().stop1());
    if !start_rx(&rx_stream, &usart) {
        defmt::error!("USART2 RX DMA stream did not start");
    }
    usart
        .cr3()
        .write(|w| w.dmar().set_bit().dmat().set_bit().eie().set_bit());
    usart.cr1().write(|w| {
        w.ue().set_bit();
        w.te().set_bit();
        w.re().set_bit();
        w.idleie().set_bit()
    });
    let data_register = data_register(&usart);
    (
        SerialRx {
            usart,
            stream: rx_stream,
            reader: RingReader::new(),
        },
        SerialTx {
            stream: tx_stream,
            queue: TxQueue::new(),
            data_register,
            dma_errors: 0,
        },
    )
}
