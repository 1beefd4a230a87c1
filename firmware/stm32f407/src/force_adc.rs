//! The strain-gauge force sensor on ADC1 (PC1, PC2, PC4 = X, Y, Z):
//! scanned by DMA, triggered by TIM1 at the centre of every PWM pulse,
//! averaged over each tick (RM0090 §13 "Analog-to-digital converter").
//!
//! * ADC clock PCLK2/4 = 21 MHz (ADC_CCR ADCPRE, §13.13.16; DS8626: at
//!   most 36 MHz). Sample time 56 cycles: one conversion is 56 + 12 = 68
//!   cycles = 3.2 µs (§13.5 "Channel-wise programmable sampling time"), a
//!   scan of the three axes 9.7 µs, well inside the 50 µs PWM period.
//! * Regular sequence X, Y, Z (SQR1 L = 2, SQR3 SQ1..SQ3 = 11, 12, 14) in
//!   scan mode (CR1 SCAN, §13.3.7), started by the rising edge of TIM1 CC1
//!   (CR2 EXTEN = 01, EXTSEL = 0000, §13.6 "Conversion on external
//!   trigger"): one scan per PWM period at the pulse centre (`pwm.rs`).
//! * DMA (CR2 DMA = 1, DDS = 1: requests continue after the last transfer,
//!   §13.8.1 "Using the DMA") into a circular buffer of
//!   [`SCANS_PER_TICK`] scans on DMA2 stream 0; each tick averages the
//!   whole buffer, a boxcar of one tick (zeros at multiples of the tick
//!   rate: it also removes what the tick would alias): ×20 oversampling at
//!   1 kHz, ×3 at 8 kHz (24 kHz PWM).
//! * Health, per tick: the stream's half/full-transfer flags show new
//!   scans (two per tick); an ADC overrun (SR OVR) or a DMA transfer error
//!   stops the DMA requests (§13.8.1), and the converter and stream are
//!   restarted. A buffer that stops filling shows as stale (`main.rs`
//!   raises a board fault).
//! * VDDA is measured once at boot from VREFINT (channel 17, 480-cycle
//!   sample time ≥ the 10 µs DS8626 requires) and the factory calibration.
//!
//! Amplifier assumption: one bridge amplifier per axis (INA125-class
//! instrumentation amplifier) with its output biased at VDDA/2 at zero
//! force and a gain chosen so that **one ADC count (VDDA/4096: 0.73 mV at
//! the Discovery's 3.0 V, 0.81 mV at 3.3 V) is 0.01 N**; the half-range
//! swing is then ±2048 counts = ±20.48 N. The outputs must stay within
//! 0…VDDA (the analog pins are not 5 V tolerant).
//!
//! `unsafe`: the SQRx fields have no safe writer in the PAC; the factory
//! calibration is read from system memory.
#![allow(unsafe_code)]

use core::sync::atomic::{AtomicI16, Ordering};

use delta_board_logic::bounded_wait;
use delta_board_logic::dma::{DmaHalfWords, HTIF, TCIF, TEIF};
use delta_board_logic::force::{axis_means, signed_counts, tare_acceptable, vdda_mv, ADC_MID_SCALE, AXES};
use delta_controller::hal::ForceSensor;
use stm32f4xx_hal::pac;
use stm32f4xx_hal::pac::adc1::smpr1::SMP10;

use crate::dma::{Direction, Setup, Stream};
use crate::link::TICK_RATE_HZ;
use crate::pins::{ForcePins, PWM_FREQUENCY_HZ};

/// Scans per tick: one per PWM period.
pub const SCANS_PER_TICK: usize = (PWM_FREQUENCY_HZ / TICK_RATE_HZ) as usize;
const _: () = assert!(PWM_FREQUENCY_HZ.is_multiple_of(TICK_RATE_HZ) && SCANS_PER_TICK >= 2);
const SAMPLES: usize = AXES * SCANS_PER_TICK;

/// The scan buffer the DMA stream fills.
static SCANS: DmaHalfWords<SAMPLES> = DmaHalfWords::new();

/// A tare further than this from mid-scale is not trusted, counts.
pub const MAX_TARE_OFFSET_COUNTS: u16 = 400;

/// Channels of X, Y, Z (PC1, PC2, PC4: ADC123_IN11, IN12, IN14).
const CHANNELS: [u8; AXES] = [11, 12, 14];
/// VREFINT is ADC1 channel 17 (§13.10).
const VREFINT_CHANNEL: u8 = 17;
/// The factory VREFINT reading at 3.3 V (DS8626).
const VREFINT_CAL_ADDR: usize = 0x1FFF_7A2A;
/// DMA2 stream 0 request channel of ADC1.
const DMA_CHANNEL: u8 = 0;

/// ADC stabilisation time t_STAB after ADON (DS8626: 3 µs), core cycles
/// at 168 MHz.
const STAB_CYCLES: u32 = 3 * 168;
/// Polls of EOC for the one boot conversion (≈ 25 µs).
const EOC_SPINS: u32 = 100_000;
/// Polls of the transfer-complete flag per tick of the tare (1 ms per
/// buffer; a poll is ≥ 4 cycles, so 200 000 polls ≥ 4.7 ms).
const TARE_SPINS_PER_BUFFER: u32 = 200_000;

/// The ADC, its DMA stream and the zero offsets.
#[derive(Debug)]
pub struct ForceAdc {
    adc: pac::ADC1,
    stream: Stream,
    zero: [u16; AXES],
    restarts: u32,
}

/// One tick's reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reading {
    /// Signed counts around the zero offsets (the controller's force frame).
    pub counts: [i16; AXES],
    /// New scans arrived since the previous reading.
    pub fresh: bool,
}

impl ForceAdc {
    /// Configures ADC1 and its DMA stream (clocks enabled by the caller),
    /// measures VDDA (mV, `None` if implausible) and starts the triggered
    /// scans. TIM1 must be running for scans to arrive.
    pub fn setup(
        adc: pac::ADC1,
        common: pac::ADC_COMMON,
        stream: Stream,
        _pins: ForcePins,
    ) -> (Self, Option<u32>) {
        common.ccr().write(|w| w.adcpre().div4().tsvrefe().set_bit());
        adc.cr2().write(|w| w.adon().set_bit());
        cortex_m::asm::delay(STAB_CYCLES);

        // One software-started conversion of VREFINT.
        adc.smpr1().write(|w| w.smp17().variant(SMP10::Cycles480));
        adc.sqr1().write(|w| unsafe { w.l().bits(0) });
        adc.sqr3().write(|w| unsafe { w.sq1().bits(VREFINT_CHANNEL) });
        adc.sr().write(|w| w.eoc().clear_bit().ovr().clear_bit());
        adc.cr2().modify(|_, w| w.swstart().set_bit());
        let vdda = if bounded_wait(EOC_SPINS, || adc.sr().read().eoc().bit_is_set()) {
            let raw = adc.dr().read().data().bits();
            // SAFETY: a half-word in system memory (read-only, always mapped).
            let cal = unsafe { core::ptr::read_volatile(VREFINT_CAL_ADDR as *const u16) };
            vdda_mv(cal, raw)
        } else {
            None
        };
        common.ccr().modify(|_, w| w.tsvrefe().clear_bit());

        // The triggered scan.
        adc.smpr1().write(|w| {
            w.smp11().variant(SMP10::Cycles56);
            w.smp12().variant(SMP10::Cycles56);
            w.smp14().variant(SMP10::Cycles56)
        });
        adc.sqr1().write(|w| unsafe { w.l().bits(AXES as u8 - 1) });
        adc.sqr3().write(|w| unsafe {
            w.sq1().bits(CHANNELS[0]);
            w.sq2().bits(CHANNELS[1]);
            w.sq3().bits(CHANNELS[2])
        });
        adc.cr1().write(|w| w.scan().set_bit().res().twelve_bit());
        let mut me = Self {
            adc,
            stream,
            zero: [ADC_MID_SCALE; AXES],
            restarts: 0,
        };
        me.start();
        (me, vdda)
    }

    /// (Re)starts the stream at the buffer's first item and the converter
    /// at the first channel of the sequence (ADON 0 → 1 resets the
    /// sequencer), so buffer slot k always holds axis k mod 3.
    fn start(&mut self) {
        self.adc.cr2().write(|w| w.adon().clear_bit());
        let setup = Setup {
            channel: DMA_CHANNEL,
            direction: Direction::PeripheralToMemory,
            circular: true,
            half_words: true,
            interrupts: false,
        };
        let started = self.stream.start(
            setup,
            self.adc.dr().as_ptr() as u32,
            SCANS.as_mut_ptr() as u32,
            SAMPLES as u16,
        );
        self.adc
            .sr()
            .write(|w| w.ovr().clear_bit().eoc().clear_bit().strt().clear_bit());
        if started {
            self.adc.cr2().write(|w| {
                w.adon().set_bit();
                w.dma().set_bit();
                w.dds().set_bit();
                w.exten().rising_edge();
                w.extsel().tim1cc1()
            });
            cortex_m::asm::delay(STAB_CYCLES);
        }
    }

    /// Averages `buffers` full buffers (one tick each) and takes the mean as
    /// the zero offsets when it lies within [`MAX_TARE_OFFSET_COUNTS`] of
    /// mid-scale. Returns the offsets in use and whether the tare was
    /// accepted; false also when the scans did not arrive in time. Call
    /// with the handle untouched.
    pub fn tare(&mut self, buffers: u16) -> ([u16; AXES], bool) {
        let mut sum = [0u32; AXES];
        let n = buffers.max(1);
        for _ in 0..n {
            self.stream.clear_flags(TCIF);
            if !bounded_wait(TARE_SPINS_PER_BUFFER, || self.stream.flags() & TCIF != 0) {
                return (self.zero, false);
            }
            for (s, m) in sum.iter_mut().zip(axis_means(&SCANS)) {
                *s += u32::from(m);
            }
        }
        let mean = sum.map(|s| ((s + u32::from(n) / 2) / u32::from(n)) as u16);
        let ok = tare_acceptable(mean, MAX_TARE_OFFSET_COUNTS);
        if ok {
            self.zero = mean;
        }
        (self.zero, ok)
    }

    /// This tick's reading; restarts the converter and the stream after an
    /// overrun or a transfer error.
    pub fn read(&mut self) -> Reading {
        let flags = self.stream.flags();
        self.stream.clear_flags(HTIF | TCIF);
        if self.adc.sr().read().ovr().bit_is_set() || flags & TEIF != 0 {
            self.restarts = self.restarts.wrapping_add(1);
            self.start();
        }
        Reading {
            counts: signed_counts(axis_means(&SCANS), self.zero),
            fresh: flags & (HTIF | TCIF) != 0,
        }
    }

    /// Restarts after an overrun or a DMA error, since boot.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }
}

/// The last tick's force counts, latched by the tick before it runs the
/// controller ([`latch`]), read by the controller through [`LatchedForce`]
/// (the [`delta_controller::Device`] owns its sensor; the tick keeps the
/// ADC to check its health and to read it while the controller is held in
/// Boot).
static LATCHED: [AtomicI16; AXES] = [const { AtomicI16::new(0) }; AXES];

/// Latches this tick's counts for [`LatchedForce`].
pub fn latch(counts: [i16; AXES]) {
    for (l, c) in LATCHED.iter().zip(counts) {
        l.store(c, Ordering::Relaxed);
    }
}

/// The controller's force sensor: the counts [`latch`]ed by the tick.
#[derive(Debug)]
pub struct LatchedForce;

impl ForceSensor for LatchedForce {
    fn sample(&mut self) -> [i16; 3] {
        [0, 1, 2].map(|i| LATCHED[i].load(Ordering::Relaxed))
    }
}
