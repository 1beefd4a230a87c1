//! TIM7, the control tick (RM0090 §20 "Basic timers (TIM6&TIM7)").
//!
//! Counts microseconds (PSC = 83 at the 84 MHz APB1 timer clock) and
//! overflows every [`crate::link::TICK_RATE_HZ`]⁻¹ (ARR = 999); the update
//! interrupt is the tick task. URS = 1 (§20.4.1): only an overflow sets
//! UIF, not the UG that loads the prescaler.
//!
//! Overruns are seen on UIF alone: the tick clears it first thing; if it
//! is set again when the tick ends, the next period has already begun, and
//! the next tick reports it to the controller (`App::count_overrun`, with
//! `Config::overrun_detection = Reported`: no timestamps involved).

use delta_board_logic::timing::microsecond_timer;
use stm32f4xx_hal::pac;

use crate::link::TICK_RATE_HZ;

/// APB1 timer clock (2 × PCLK1), Hz.
pub const TIMER_HZ: u32 = 84_000_000;

const PSC_ARR: (u16, u16) = match microsecond_timer(TIMER_HZ, TICK_RATE_HZ) {
    Some(p) => p,
    None => panic!("tick rate not reachable"),
};

/// The running tick timer.
#[derive(Debug)]
pub struct TickTimer {
    tim: pac::TIM7,
}

impl TickTimer {
    /// Configures TIM7 (clock enabled by the caller) and starts it with
    /// the update interrupt enabled.
    pub fn start(tim: pac::TIM7) -> Self {
        tim.cr1().write(|w| w.urs().counter_only().arpe().enabled());
        tim.psc().write(|w| w.psc().set(PSC_ARR.0));
        tim.arr().write(|w| w.arr().set(PSC_ARR.1));
        tim.egr().write(|w| w.ug().set_bit());
        tim.sr().write(|w| w.uif().clear_bit());
        tim.dier().write(|w| w.uie().set_bit());
        tim.cr1().modify(|_, w| w.cen().enabled());
        Self { tim }
    }

    /// Clears the update flag (start of the tick).
    pub fn clear_pending(&mut self) {
        self.tim.sr().write(|w| w.uif().clear_bit());
    }

    /// The update flag: set again means the next period has begun.
    pub fn pending(&self) -> bool {
        self.tim.sr().read().uif().bit_is_set()
    }
}
