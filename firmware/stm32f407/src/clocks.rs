//! System clocks: a bounded HSE start, the clock security system, then the
//! HAL's PLL set-up (SYSCLK 168 MHz, APB1 42 MHz, APB2 84 MHz, and the
//! 48 MHz of USB OTG-FS from the PLL's Q output).
//!
//! **48 MHz.** The PLL input is divided to 2 MHz (M = 4 from the 8 MHz
//! crystal, M = 8 from the 16 MHz HSI), multiplied to a 336 MHz VCO
//! (N = 168), divided by P = 2 for SYSCLK = 168 MHz and by Q = 7 for
//! 336 / 7 = 48 MHz exactly (RM0090 §7.3.2 RCC_PLLCFGR; the USB core needs
//! 48 MHz ±0.25 %). `require_pll48clk` makes the HAL choose Q for 48 MHz
//! and report it (`Clocks::pll48clk`); `init` starts USB only when that is
//! exactly 48 000 000 Hz.
//!
//! The HAL's `freeze` waits for HSERDY without a limit; here the HSE is
//! started first and given [`HSE_STARTUP_SPINS`] polls (≥ 100 ms at the
//! 16 MHz HSI the core runs from until the switch). A crystal that does
//! not start leaves the board on the HSI (±1 % at 25 °C, DS8626 "HSI
//! oscillator characteristics"): the PLL is fed from it at the same
//! frequencies, the link's baud error stays well within the UART's
//! tolerance, and the boot log says so. The PLL lock wait inside `freeze`
//! is covered by the start-up watchdog (`watchdog.rs`).
//!
//! With the HSE running, CSSON enables the clock security system (RM0090
//! §7.2.7): if the HSE stops, the hardware switches SYSCLK to the HSI,
//! sends a break to TIM1 (outputs at their idle level without software)
//! and raises the NMI (`safe_state.rs`).

use delta_board_logic::bounded_wait;
use stm32f4xx_hal::pac;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Clocks;

/// Polls of HSERDY before giving up: one poll is ≥ 4 core cycles (load,
/// test, branch, counter), so 400 000 polls are ≥ 100 ms at 16 MHz. The
/// crystal of the Discovery starts in about 2 ms (DS8626 "HSE 4-26 MHz
/// oscillator characteristics": t_SU(HSE) 2 ms typical).
pub const HSE_STARTUP_SPINS: u32 = 400_000;

/// Frequency of the Discovery's crystal.
pub const HSE_HZ: u32 = 8_000_000;

/// Which oscillator feeds the PLL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, defmt::Format)]
pub enum Source {
    /// The crystal, supervised by the CSS.
    Hse,
    /// The internal RC (the crystal did not start in time).
    Hsi,
}

/// Starts the HSE with a bounded wait and configures the clock tree;
/// enables the CSS when the HSE runs.
pub fn setup(rcc: pac::RCC) -> (Clocks, Source) {
    rcc.cr().modify(|_, w| w.hseon().set_bit());
    let hse_ready = bounded_wait(HSE_STARTUP_SPINS, || rcc.cr().read().hserdy().bit_is_set());
    let source = if hse_ready {
        // RM0090 §7.3.1 RCC_CR CSSON: the detector is armed once the HSE is
        // ready; a failure then breaks TIM1 and raises the NMI.
        rcc.cr().modify(|_, w| w.csson().set_bit());
        Source::Hse
    } else {
        rcc.cr().modify(|_, w| w.hseon().clear_bit());
        Source::Hsi
    };
    let cfgr = rcc.constrain().cfgr;
    let cfgr = match source {
        // HSERDY is already set: the HAL's wait for it returns at once.
        Source::Hse => cfgr.use_hse(HSE_HZ.Hz()),
        Source::Hsi => cfgr,
    };
    let clocks = cfgr
        .sysclk(168.MHz())
        .pclk1(42.MHz())
        .pclk2(84.MHz())
        .require_pll48clk()
        .freeze();
    (clocks, source)
}
