//! TIM1: the three H-bridge PWM channels, the ADC trigger, the break
//! input (RM0090 §17 "Advanced-control timers (TIM1&TIM8)").
//!
//! * Centre-aligned mode 1 (CR1 CMS = 01, §17.3.2): the counter runs
//!   0 → ARR → 0 at the 168 MHz timer clock, ARR = 4200 for 20 kHz (3500 for the 24 kHz of an 8 kHz build). The
//!   legs' channels (CH4, CH2, CH3) are in PWM mode 1 (OCxM = 110,
//!   §17.3.10), active while CNT < CCRx: every pulse is centred on the
//!   counter's valley (CNT = 0), whatever its width.
//! * Compare preload on (OCxPE = 1, auto-reload preload ARPE = 1): a new
//!   duty takes effect at the next update event. With the repetition
//!   counter RCR = 1 written before the counter starts, the update event
//!   comes once per period, at the overflow (the counter's peak, the
//!   middle of the off-time: §17.3.3 "Repetition counter"), so every pulse
//!   is symmetrical. Direction changes are sequenced against these update
//!   events ([`Motor`], `delta_board_logic::direction`).
//! * CH1 is the ADC trigger (not on a pin): PWM mode 2 with CCR1 =
//!   [`ADC_TRIGGER_COUNTS`] gives a rising OC1REF edge 0.25 µs after the
//!   valley, i.e. at the centre of the legs' pulses, where no leg switches.
//!   ADC1's regular group starts on it (EXTSEL = TIM1_CC1, `force_adc.rs`).
//!   Because a channel trigger passes through the output stage, MOE stays
//!   set in normal operation (also in Fault: then the legs' channels are
//!   *forced inactive*, OCxM = 100, which takes effect at once, §17.4.7).
//! * Break (BDTR, §17.3.13 "Using the break function", §17.4.18): BKE = 1,
//!   BKP = 0 — the BKIN pin (PB12) active low; the clock security system's
//!   failure event is a break too (RM0090 §7.2.7). A break clears MOE
//!   asynchronously, in hardware, with no clock needed; with OSSI = 1 the
//!   outputs then go to their idle level OISx = 0 (low). AOE = 0: only
//!   software sets MOE again, and only when the controller is out of Fault
//!   and the break is gone. LOCK level 1 then freezes BKE, BKP, AOE, DTG
//!   and OISx until the next reset (§17.4.18 LOCK): no stray write can
//!   disable the break.
//! * The STM32F407's break input has no digital filter (no BKF field in
//!   BDTR): filter it on the board (README: RC on PB12).
//! * Debug: DBGMCU APB2_FZ DBG_TIM1_STOP = 1 (set in `init`, RM0090 §38.16):
//!   a debugger halt stops the counter and disables the outputs "as if
//!   MOE was reset" (§17.3.21 "Debug mode"), i.e. idle low with OSSI = 1.
//!
//! `unsafe`: the three legs' [`Motor`]s write their own compare register
//! and read the update flag through the PAC's pointer while [`Pwm`] owns
//! the timer: see [`tim1`].
#![allow(unsafe_code)]

use core::convert::Infallible;

use delta_board_logic::direction::{split_duty, DirectionSequencer};
use delta_board_logic::timing::centre_aligned_arr;
use delta_controller::hal::MotorDrive;
use stm32f4xx_hal::pac;

use crate::pins::{DirPin, PwmGpio, PwmPins, PWM_CHANNEL, PWM_FREQUENCY_HZ};

/// TIM1 kernel clock: APB2 timers at 2 × PCLK2 = 168 MHz (RM0090 §7.2
/// "Clocks": timers on an APB with prescaler ≠ 1 run at twice its clock).
pub const TIMER_HZ: u32 = 168_000_000;

/// Counts of 100 % duty (TIM1 ARR).
pub const ARR: u16 = match centre_aligned_arr(TIMER_HZ, PWM_FREQUENCY_HZ) {
    Some(arr) => arr,
    None => panic!("PWM frequency not reachable in centre-aligned mode"),
};

/// CCR1 of the ADC trigger: the rising edge of OC1REF (PWM mode 2: active
/// while CNT > CCR1) comes 42 counts (0.25 µs) after the valley; the low
/// phase of 84 counts (0.5 µs) is long enough for the ADC's trigger
/// detection at the 84 MHz APB2 clock.
pub const ADC_TRIGGER_COUNTS: u16 = 42;

/// OCxM: PWM mode 1, active while CNT < CCRx (RM0090 §17.4.7).
const PWM_MODE_1: u8 = 0b110;
/// OCxM: PWM mode 2, active while CNT > CCRx.
const PWM_MODE_2: u8 = 0b111;
/// OCxM: force inactive level, at once (no preload on OCxM).
const FORCE_INACTIVE: u8 = 0b100;

/// The timer's registers for the legs' [`Motor`]s.
///
/// SAFETY of the callers: TIM1 is owned by [`Pwm`] (taken from the PAC's
/// singleton in [`Pwm::setup`]); each [`Motor`] only writes its own CCRx
/// (a single-register write nobody else makes after set-up) and reads SR.
/// All of them run in the tick (one priority); the fault handlers that
/// also write TIM1 never return.
fn tim1() -> &'static pac::tim1::RegisterBlock {
    // SAFETY: see above; the pointer is the PAC's fixed TIM1 address.
    unsafe { &*pac::TIM1::ptr() }
}

/// TIM1 as configured by [`Pwm::setup`].
#[derive(Debug)]
pub struct Pwm {
    tim: pac::TIM1,
}

impl Pwm {
    /// Configures TIM1 as in the module documentation, starts the counter,
    /// then hands the PWM pins to it (their idle level is defined first)
    /// and sets MOE (the legs' channels still forced inactive: low).
    pub fn setup(tim: pac::TIM1, pins: PwmGpio) -> (Self, PwmPins) {
        // Counter stopped while configuring (reset state; CEN = 0).
        tim.cr1()
            .write(|w| w.cms().center_aligned1().arpe().enabled().ckd().div1());
        tim.psc().write(|w| w.psc().set(0));
        tim.arr().write(|w| w.arr().set(ARR));
        // RCR = 1 before CEN: the update event at each overflow (§17.3.3).
        // SAFETY: REP is an 8-bit count; 1 is in range.
        tim.rcr().write(|w| unsafe { w.rep().bits(1) });
        // CH1: ADC trigger, PWM mode 2. CH2: leg 1, forced inactive.
        tim.ccmr1_output().write(|w| {
            w.oc1m().set(PWM_MODE_2);
            w.oc1pe().enabled();
            w.oc2m().set(FORCE_INACTIVE);
            w.oc2pe().enabled()
        });
        // CH3: leg 2, CH4: leg 0, forced inactive.
        tim.ccmr2_output().write(|w| {
            w.oc3m().set(FORCE_INACTIVE);
            w.oc3pe().enabled();
            w.oc4m().set(FORCE_INACTIVE);
            w.oc4pe().enabled()
        });
        tim.ccr(0).write(|w| w.ccr().set(ADC_TRIGGER_COUNTS));
        for n in 1..4 {
            tim.ccr(n).write(|w| w.ccr().set(0));
        }
        // Active-high outputs, no complementary outputs (§17.4.9 CCER).
        tim.ccer().write(|w| {
            w.cc1e().set_bit();
            w.cc2e().set_bit();
            w.cc3e().set_bit();
            w.cc4e().set_bit()
        });
        // Idle levels low (OISx = 0), written before LOCK freezes them.
        tim.cr2().write(|w| {
            w.ois1().reset();
            w.ois2().reset();
            w.ois3().reset();
            w.ois4().reset()
        });
        // Break on, BKIN active low, no automatic re-enable, off-state
        // levels defined, no dead time (single outputs), LOCK level 1.
        tim.bdtr().write(|w| {
            w.bke().set_bit();
            w.bkp().clear_bit();
            w.aoe().clear_bit();
            w.ossi().set_bit();
            w.ossr().set_bit();
            w.dtg().set(0);
            w.lock().set(1);
            w.moe().clear_bit()
        });
        // Load the preload registers (ARR, CCRx, RCR) now (§17.4.6 EGR UG),
        // then clear the flags that raised.
        tim.egr().write(|w| w.ug().set_bit());
        tim.sr().write(|w| w.uif().clear_bit().bif().clear_bit());
        tim.cr1().modify(|_, w| w.cen().enabled());

        let (p0, p1, p2) = pins;
        let pins = (p0.into_alternate(), p1.into_alternate(), p2.into_alternate());
        let mut pwm = Self { tim };
        pwm.enable_outputs();
        (pwm, pins)
    }

    /// The legs' channels: `true` = PWM mode 1 (the compare registers
    /// drive), `false` = forced inactive (low at once, whatever the compare
    /// registers hold).
    pub fn set_running(&mut self, running: bool) {
        let mode = if running { PWM_MODE_1 } else { FORCE_INACTIVE };
        self.tim.ccmr1_output().modify(|_, w| w.oc2m().set(mode));
        self.tim
            .ccmr2_output()
            .modify(|_, w| w.oc3m().set(mode).oc4m().set(mode));
    }

    /// Sets MOE (no effect while the break input is active, §17.4.18).
    pub fn enable_outputs(&mut self) {
        self.tim.bdtr().modify(|_, w| w.moe().set_bit());
    }

    /// MOE: the outputs are enabled.
    pub fn outputs_enabled(&self) -> bool {
        self.tim.bdtr().read().moe().bit_is_set()
    }

    /// Reads and clears the break flag BIF (§17.4.5): true when a break
    /// happened since the last call. BIF cannot be cleared while the break
    /// input is still active, so an active break shows in every call.
    pub fn take_break(&mut self) -> bool {
        let seen = self.tim.sr().read().bif().bit_is_set();
        if seen {
            // rc_w0: the PAC's write starts with 1 in every such flag
            // (no effect), so only BIF is cleared.
            self.tim.sr().write(|w| w.bif().clear_bit());
        }
        seen
    }

    /// Clears the update flag UIF after the tick's compare writes, so that
    /// the next tick's [`Motor`]s see whether an update event (preload
    /// transfer) happened after them.
    pub fn clear_update(&mut self) {
        // Only UIF (rc_w0, see `take_break`).
        self.tim.sr().write(|w| w.uif().clear_bit());
    }
}

/// One H-bridge: a TIM1 compare channel (magnitude) and a direction pin
/// (sign), written in the order [`DirectionSequencer`] gives.
#[derive(Debug)]
pub struct Motor {
    channel: usize,
    dir: DirPin,
    inverted: bool,
    full_scale: i16,
    sequencer: DirectionSequencer,
}

impl Motor {
    /// Leg `leg`'s motor (0-2; channel from [`PWM_CHANNEL`]) with its direction
    /// pin (low), `inverted` for a motor wired the other way round, and
    /// the duty `full_scale` of 100 % (`DeviceSpec::duty_full_scale`).
    pub fn new(leg: usize, dir: DirPin, inverted: bool, full_scale: i16) -> Self {
        Self {
            channel: PWM_CHANNEL[leg % 3],
            dir,
            inverted,
            full_scale,
            // The pin is low: that is the positive direction iff inverted.
            sequencer: DirectionSequencer::new(inverted),
        }
    }
}

impl MotorDrive for Motor {
    type Error = Infallible;

    fn set_output(&mut self, duty_signed: i16) -> Result<(), Infallible> {
        let tim = tim1();
        let updated = tim.sr().read().uif().bit_is_set();
        let (positive, compare) = split_duty(duty_signed, self.full_scale, ARR);
        let drive = self.sequencer.step(positive, compare, updated);
        if let Some(positive) = drive.direction {
            // The active compare is 0 now: flip the pin, and make sure the
            // pin write has completed (DSB) before the new magnitude can
            // reach the preload register and be loaded by an update event.
            self.dir.set_state((positive != self.inverted).into());
            cortex_m::asm::dsb();
        }
        // One match instead of indexing the CCR array: no bounds check,
        // nothing in the tick that could panic.
        let ccr = match self.channel {
            1 => tim.ccr1(),
            2 => tim.ccr2(),
            3 => tim.ccr3(),
            _ => tim.ccr4(),
        };
        ccr.write(|w| w.ccr().set(drive.compare));
        Ok(())
    }
}
