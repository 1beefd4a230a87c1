//! The three encoder timers (TIM2 32-bit, TIM3 and TIM8 16-bit) in encoder
//! mode 3 with input filters, extended to `i32` counts.
//!
//! Register set-up per timer (RM0090 §18.3.12 "Encoder interface mode" for
//! TIM2/TIM3, §17.3.16 for TIM8):
//! * CCMR1: CC1S = CC2S = 01 (IC1 on TI1, IC2 on TI2), IC1F = IC2F =
//!   [`FILTER_CODE`]; CCER: both polarities non-inverted.
//! * SMCR SMS = 011: count on both edges of both inputs (×4).
//! * ARR = the counter's maximum, so it wraps at its full width.
//! * CR1 CKD sets f_DTS, the filter's sampling base: ÷1 on TIM2/TIM3
//!   (84 MHz timer clock), ÷2 on TIM8 (168 MHz), so all three filter alike.
//!
//! Filter: code 9 = 8 equal samples at f_DTS/8 = 10.5 MHz: a level must
//! hold 0.76 µs to count. That rejects the switching spikes of the PWM
//! (tens to hundreds of ns) and passes edges up to 1.3 million per second:
//! 640 motor rev/s at 2048 counts per rev, ten times the motor's no-load
//! speed.

use delta_board_logic::encoder::{CountExtender, InputFilter};
use delta_controller::hal::QuadratureEncoder;
use stm32f4xx_hal::pac;

/// TIMx_CCMR1 ICxF of the encoder inputs.
pub const FILTER_CODE: u8 = 9;

/// Shortest level the filter lets through, ns (TIM2/TIM3 at 84 MHz with
/// CKD ÷1; TIM8 at 168 MHz with CKD ÷2 gives the same).
pub const FILTER_MIN_PULSE_NS: u32 = match InputFilter::of_code(FILTER_CODE) {
    Some(f) => f.min_pulse_ns(84_000_000, 1),
    None => panic!("no filter"),
};

const _: () = assert!(
    FILTER_MIN_PULSE_NS >= 500 && FILTER_MIN_PULSE_NS <= 2_000,
    "encoder filter between 0.5 and 2 µs"
);

/// TIMx_SMCR SMS of encoder mode 3 (count on TI1 and TI2 edges).
const SMS_ENCODER_MODE_3: u8 = 0b011;

macro_rules! encoder_mode {
    ($tim:expr, $ckd:ident, $max:expr) => {{
        let t = &$tim;
        t.ccmr1_input().write(|w| {
            w.cc1s().ti1();
            w.cc2s().ti2();
            w.ic1f().set(FILTER_CODE);
            w.ic2f().set(FILTER_CODE)
        });
        t.ccer().write(|w| w.cc1p().clear_bit().cc2p().clear_bit());
        t.smcr().write(|w| w.sms().set(SMS_ENCODER_MODE_3));
        t.arr().write(|w| w.arr().set($max));
        t.cr1().write(|w| w.ckd().$ckd().cen().enabled());
    }};
}

/// The encoders of the three legs.
#[derive(Debug)]
pub enum LegEncoder {
    /// Leg 0, TIM2 (32-bit).
    Tim2(pac::TIM2, CountExtender),
    /// Leg 1, TIM3 (16-bit).
    Tim3(pac::TIM3, CountExtender),
    /// Leg 2, TIM8 (16-bit).
    Tim8(pac::TIM8, CountExtender),
}

impl LegEncoder {
    /// Configures the three timers (clocks enabled by the caller) and
    /// starts counting from 0.
    pub fn setup(tim2: pac::TIM2, tim3: pac::TIM3, tim8: pac::TIM8) -> [Self; 3] {
        encoder_mode!(tim2, div1, u32::MAX);
        encoder_mode!(tim3, div1, u16::MAX);
        encoder_mode!(tim8, div2, u16::MAX);
        let e2 = CountExtender::new(32, tim2.cnt().read().bits());
        let e3 = CountExtender::new(16, tim3.cnt().read().bits() & 0xFFFF);
        let e8 = CountExtender::new(16, tim8.cnt().read().bits() & 0xFFFF);
        [Self::Tim2(tim2, e2), Self::Tim3(tim3, e3), Self::Tim8(tim8, e8)]
    }
}

impl QuadratureEncoder for LegEncoder {
    fn count(&mut self) -> i32 {
        match self {
            Self::Tim2(t, e) => e.update(t.cnt().read().bits()),
            Self::Tim3(t, e) => e.update(t.cnt().read().bits() & 0xFFFF),
            Self::Tim8(t, e) => e.update(t.cnt().read().bits() & 0xFFFF),
        }
    }
}
