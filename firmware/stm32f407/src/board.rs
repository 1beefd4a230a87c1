//! The thin adaptors from the STM32F4 peripherals to the
//! `delta_controller::hal` traits: encoders, motors, force sensor.

use delta_controller::hal::{ForceSensor, PwmDirMotor, QuadratureEncoder};
use stm32f4xx_hal::adc::config::SampleTime;
use stm32f4xx_hal::adc::Adc;
use stm32f4xx_hal::hal_02::Qei as _;
use stm32f4xx_hal::pac;
use stm32f4xx_hal::qei::{Instance as QeiInstance, Qei};

use crate::pins::{DirPin, ForcePins, PwmPin};

/// One H-bridge: TIM1 PWM channel (magnitude) + direction pin (sign).
pub type Motor = PwmDirMotor<PwmPin, DirPin>;

/// A timer in encoder mode (×4 decoding), its 16- or 32-bit hardware counter
/// extended to a wrapping `i32`.
///
/// Each [`QuadratureEncoder::count`] adds the wrapped difference of the
/// hardware counter since the previous call (sign-extended from the
/// counter's width), so the count stays right as long as the shaft moves
/// less than half the counter range between two calls: ±32 767 counts per
/// tick for the 16-bit timers, i.e. 16 motor revolutions per millisecond at
/// 2048 counts/rev, far beyond any real motor.
pub struct Encoder<TIM: QeiInstance> {
    qei: Qei<TIM>,
    last_raw: u32,
    count: i32,
}

impl<TIM: QeiInstance> Encoder<TIM> {
    /// Width of the hardware counter, bits (16 or 32).
    const BITS: u32 = (core::mem::size_of::<TIM::Width>() * 8) as u32;

    /// Starts counting from 0.
    pub fn new(qei: Qei<TIM>) -> Self {
        let last_raw = qei.count().into();
        Self {
            qei,
            last_raw,
            count: 0,
        }
    }
}

/// Signed difference `raw - last` of a `bits`-wide wrapping counter.
const fn wrapped_delta(raw: u32, last: u32, bits: u32) -> i32 {
    let shift = 32 - bits;
    // Shift the counter's sign bit into bit 31, then back (arithmetic).
    ((raw.wrapping_sub(last) << shift) as i32) >> shift
}

// The target has no test harness: check the wrap handling at compile time.
const _: () = {
    assert!(wrapped_delta(2, 0xFFFE, 16) == 4);
    assert!(wrapped_delta(0xFFFE, 2, 16) == -4);
    assert!(wrapped_delta(0x8000, 0, 16) == -32768);
    assert!(wrapped_delta(5, 0xFFFF_FFFB, 32) == 10);
    assert!(wrapped_delta(0xFFFF_FFFB, 5, 32) == -10);
};

impl<TIM: QeiInstance> QuadratureEncoder for Encoder<TIM> {
    fn count(&mut self) -> i32 {
        let raw: u32 = self.qei.count().into();
        self.count = self
            .count
            .wrapping_add(wrapped_delta(raw, self.last_raw, Self::BITS));
        self.last_raw = raw;
        self.count
    }
}

/// The three encoders of the legs: different timers, one type for
/// `Device`'s `[E; 3]`.
pub enum LegEncoder {
    /// Leg 0, TIM2.
    Tim2(Encoder<pac::TIM2>),
    /// Leg 1, TIM3.
    Tim3(Encoder<pac::TIM3>),
    /// Leg 2, TIM8.
    Tim8(Encoder<pac::TIM8>),
}

impl QuadratureEncoder for LegEncoder {
    fn count(&mut self) -> i32 {
        match self {
            Self::Tim2(e) => e.count(),
            Self::Tim3(e) => e.count(),
            Self::Tim8(e) => e.count(),
        }
    }
}

/// Nominal ADC reading at zero force: mid-scale of the 12-bit converter.
pub const ADC_MID_SCALE: u16 = 2048;

/// A tare further than this from mid-scale is not trusted (the handle was
/// probably pushed at boot, or the amplifier is off): counts.
pub const MAX_TARE_OFFSET: u16 = 400;

/// ADC sample time per channel. With the ADC clock at PCLK2/4 = 21 MHz a
/// conversion takes 56 + 12 cycles = 3.2 µs, ≈ 10 µs for the three axes.
const SAMPLE_TIME: SampleTime = SampleTime::Cycles_56;

/// The strain-gauge force sensor on ADC1 (PC1, PC2, PC4 = X, Y, Z).
///
/// Amplifier assumption: one bridge amplifier per axis (INA125-class
/// instrumentation amplifier) with its output biased at VDDA/2 at zero
/// force and a gain chosen so that **one ADC count (VDDA/4096: 0.73 mV at
/// the Discovery's 3.0 V, 0.81 mV at 3.3 V) is 0.01 N**; the half-range
/// swing is then ±2048 counts = ±20.48 N, covering the handle's ±20 N.
/// `Config::force_n_per_count` = 0.01 is that scale, so the samples here
/// are signed counts around the zero offset. The output must stay within
/// 0…VDDA (the analog pins are not 5 V tolerant), and the axes of the
/// outputs must match the base frame (X, Y, Z).
///
/// The zero offset is the mid-scale 2048 unless [`ForceAdc::tare`]
/// measured another one (at boot, handle untouched).
pub struct ForceAdc {
    adc: Adc<pac::ADC1>,
    pins: ForcePins,
    zero: [u16; 3],
}

impl ForceAdc {
    /// Wraps the configured ADC and the three analog pins; zero = mid-scale.
    pub fn new(adc: Adc<pac::ADC1>, pins: ForcePins) -> Self {
        Self {
            adc,
            pins,
            zero: [ADC_MID_SCALE; 3],
        }
    }

    /// VDDA measured by the HAL at start-up (factory VREFINT calibration), mV.
    pub fn vdda_mv(&self) -> u32 {
        self.adc.reference_voltage()
    }

    /// One raw 12-bit reading per axis.
    pub fn raw(&mut self) -> [u16; 3] {
        let (x, y, z) = &self.pins;
        [
            self.adc.convert(x, SAMPLE_TIME),
            self.adc.convert(y, SAMPLE_TIME),
            self.adc.convert(z, SAMPLE_TIME),
        ]
    }

    /// Averages `n` readings per axis and takes them as the zero offset when
    /// each is within [`MAX_TARE_OFFSET`] of mid-scale; returns the offsets
    /// in use and whether the tare was accepted.
    pub fn tare(&mut self, n: u16) -> ([u16; 3], bool) {
        let n = n.max(1);
        let mut sum = [0u32; 3];
        for _ in 0..n {
            for (s, r) in sum.iter_mut().zip(self.raw()) {
                *s += u32::from(r);
            }
        }
        let mean = sum.map(|s| (s / u32::from(n)) as u16);
        let ok = mean.iter().all(|&m| m.abs_diff(ADC_MID_SCALE) <= MAX_TARE_OFFSET);
        if ok {
            self.zero = mean;
        }
        (self.zero, ok)
    }
}

impl ForceSensor for ForceAdc {
    fn sample(&mut self) -> [i16; 3] {
        let raw = self.raw();
        // 12-bit readings: the difference always fits in i16.
        [0, 1, 2].map(|i| raw[i] as i16 - self.zero[i] as i16)
    }
}
