//! The independent watchdog (IWDG, RM0090 §21), clocked by the LSI so it
//! keeps running when the main clocks fail.
//!
//! Started as the very first thing in `init` with [`BOOT`] (≈ 2 s: covers
//! the clock set-up, the force tare and everything else `init` does, so a
//! hang there resets the board), then shortened to [`RUN`] (20 ms at the
//! typical LSI, 13.6-37.6 ms over the datasheet's LSI range: checked at
//! compile time to stay within 10-50 ms) just before the tick starts. The
//! tick feeds it as its last action; nothing else does. A tick that hangs,
//! never ends, or is starved by a higher priority resets the board.
//!
//! Once started the IWDG cannot be stopped (§21.3.1); a debugger halt
//! freezes it (DBGMCU APB1_FZ DBG_IWDG_STOP, set in `init`).

use delta_board_logic::bounded_wait;
use delta_board_logic::iwdg::{IwdgSetting, LSI_TYPICAL_HZ};
use stm32f4xx_hal::pac;
use stm32f4xx_hal::pac::iwdg::pr::PR;

const fn setting(timeout_us: u32) -> IwdgSetting {
    match IwdgSetting::for_timeout_us(timeout_us, LSI_TYPICAL_HZ) {
        Some(s) => s,
        None => panic!("IWDG timeout out of range"),
    }
}

/// Watchdog during `init`: 2 s at the typical LSI.
pub const BOOT: IwdgSetting = setting(2_000_000);
/// Watchdog while the tick runs: 20 ms at the typical LSI.
pub const RUN: IwdgSetting = setting(20_000);

const _: () = {
    let (shortest, longest) = RUN.timeout_range_us();
    assert!(
        shortest >= 10_000 && longest <= 50_000,
        "run watchdog must be 10-50 ms"
    );
};

/// IWDG_KR keys (RM0090 §21.4.1): 0xCCCC start, 0xAAAA feed, 0x5555
/// unlock PR/RLR.
#[derive(Clone, Copy)]
enum Key {
    Start,
    Feed,
}

/// IWDG_PR of a prescaler code (÷4·2^code).
const fn prescaler(code: u8) -> PR {
    match code {
        0 => PR::DivideBy4,
        1 => PR::DivideBy8,
        2 => PR::DivideBy16,
        3 => PR::DivideBy32,
        4 => PR::DivideBy64,
        5 => PR::DivideBy128,
        _ => PR::DivideBy256,
    }
}

/// Polls of the PVU/RVU update flags: an update takes up to 5 LSI periods
/// (RM0090 §21.4.4, ≤ 300 µs at 17 kHz) — 1 000 000 polls is ≥ 24 ms at
/// 168 MHz.
const UPDATE_SPINS: u32 = 1_000_000;

/// The running watchdog.
#[derive(Debug)]
pub struct Watchdog {
    iwdg: pac::IWDG,
}

impl Watchdog {
    /// Starts the IWDG with the [`BOOT`] timeout.
    pub fn start(iwdg: pac::IWDG) -> Self {
        let mut w = Self { iwdg };
        w.key(Key::Start);
        w.configure(BOOT);
        w
    }

    /// Reloads the counter with `setting` (changes the timeout while
    /// running; §21.3.2 "Register access protection": unlock, write PR and
    /// RLR, wait for the update flags). Returns false when the update did
    /// not complete in time (the old timeout stays).
    pub fn configure(&mut self, setting: IwdgSetting) -> bool {
        let iwdg = &self.iwdg;
        let settled = || {
            let sr = iwdg.sr().read();
            sr.pvu().bit_is_clear() && sr.rvu().bit_is_clear()
        };
        if !bounded_wait(UPDATE_SPINS, settled) {
            return false;
        }
        iwdg.kr().write(|w| w.key().unlock());
        iwdg.pr()
            .write(|w| w.pr().variant(prescaler(setting.prescaler_code)));
        iwdg.rlr().write(|w| w.rl().set(setting.reload));
        let done = bounded_wait(UPDATE_SPINS, settled);
        self.feed();
        done
    }

    /// Reloads the counter (the end of every tick).
    pub fn feed(&mut self) {
        self.key(Key::Feed);
    }

    fn key(&mut self, key: Key) {
        self.iwdg.kr().write(|w| match key {
            Key::Start => w.key().start(),
            Key::Feed => w.key().feed(),
        });
    }
}
