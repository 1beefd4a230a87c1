//! The last line of defence: what a panic, a HardFault, a clock failure or
//! an unexpected interrupt does. Each handler first forces the H-bridge
//! outputs off with plain register writes (no HAL, no locks, no
//! allocation, nothing that can fail), leaves a [`CrashRecord`] in RAM that
//! survives the reset, and resets the MCU (`SCB::sys_reset`, RM0090 §7.1.2
//! "System reset": software reset via SYSRESETREQ). No debugger is needed:
//! the board reboots into Boot with the outputs off and reports the record
//! at the next start.
//!
//! A fault the handlers cannot run for is the core's lockup (a fault while
//! stacking for the HardFault itself, e.g. a stack overflow that flip-link
//! turned into a fault at the bottom of RAM): the independent watchdog,
//! which nothing feeds any more, resets the MCU within its timeout
//! (`watchdog.rs`); until then TIM1 keeps its last duty.
//!
//! `unsafe` here: the handlers reach the registers through the PAC's raw
//! pointers (the HAL owns the peripherals, and a handler may run in the
//! middle of any other code); the crash record is a `static mut` in the
//! `.uninit` section. Each block says why it is sound.
#![allow(unsafe_code)]

use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicBool, Ordering};

use cortex_m::peripheral::SCB;
use cortex_m_rt::{exception, ExceptionFrame};
use delta_board_logic::crash::{CrashKind, CrashRecord, WORDS};
use stm32f4xx_hal::pac;

/// Forces the H-bridge outputs off at once, from any context:
///
/// 1. TIM1 BDTR MOE = 0: the channel outputs go to their idle level OISx =
///    0 (low) because OSSI = 1 (set at init, `pwm.rs`; RM0090 §17.4.18
///    "TIMx_BDTR" and table "Output control bits for complementary OCx and
///    OCxN channels with break feature"). Before init (MOE and OSSI at
///    reset) the pins are not driven by TIM1 at all.
/// 2. All compare registers 0, so re-enabling MOE could not drive either.
/// 3. GPIOE: PWM pins (PE9, PE11, PE13, PE14), DIR pins (PE8, PE10, PE12)
///    and the driver enable PE15 driven low through BSRR (RM0090 §8.4.7),
///    then the PWM pins switched from TIM1 to general-purpose output in
///    MODER (§8.4.1), so they are low whatever TIM1 does. The port clock
///    is enabled first (RCC AHB1ENR GPIOEEN, §7.3.10) in case the fault
///    came before `init` enabled it.
///
/// Writes to a peripheral whose clock is off are ignored (no bus fault),
/// so every step is harmless in any state of the MCU. Also called by the
/// tick's stall monitor (`stall_check`), every period once it tripped.
pub(crate) fn force_outputs_off() {
    // SAFETY: single volatile register accesses. The handlers calling this
    // never return to the code they interrupted, so a read-modify-write
    // they interleave with cannot be completed against their writes. The
    // stall monitor returns, but calls it only once the tick stopped
    // gating the outputs (`STALLED`); a tick that was inside its gate when
    // the monitor tripped may set the driver enable once more, which the
    // next check (one period later) clears again.
    let (tim1, rcc, gpioe) = unsafe { (&*pac::TIM1::ptr(), &*pac::RCC::ptr(), &*pac::GPIOE::ptr()) };
    tim1.bdtr().modify(|_, w| w.moe().clear_bit());
    for n in 0..4 {
        tim1.ccr(n).write(|w| w.ccr().set(0));
    }
    rcc.ahb1enr().modify(|_, w| w.gpioeen().set_bit());
    // The clock enable takes effect after a few cycles (errata sheet
    // ES0182, "Delay after an RCC peripheral clock enabling"): a DSB.
    cortex_m::asm::dsb();
    gpioe.bsrr().write(|w| {
        w.br8().set_bit();
        w.br9().set_bit();
        w.br10().set_bit();
        w.br11().set_bit();
        w.br12().set_bit();
        w.br13().set_bit();
        w.br14().set_bit();
        w.br15().set_bit()
    });
    gpioe.moder().modify(|_, w| {
        w.moder9().output();
        w.moder11().output();
        w.moder13().output();
        w.moder14().output();
        w.moder15().output()
    });
}

/// Set by the first panic: a panic inside the panic handler's own logging
/// (defmt's logger taken twice) goes straight to the reset.
static PANICKING: AtomicBool = AtomicBool::new(false);

/// The crash record slot: `.uninit` is not zeroed by the start-up code
/// (cortex-m-rt), so it survives a system reset; after power-on it holds
/// noise, which [`CrashRecord::decode`] rejects.
#[link_section = ".uninit.delta_crash"]
static mut CRASH_SLOT: MaybeUninit<[u32; WORDS]> = MaybeUninit::uninit();

fn store(record: &CrashRecord) {
    let raw = record.encode();
    // SAFETY: the slot is only touched here (handlers, which never return)
    // and in `take_crash_record` (init, before any handler can run for a
    // software cause); volatile word writes into a static of that size.
    let slot = core::ptr::addr_of_mut!(CRASH_SLOT).cast::<u32>();
    for (i, w) in raw.into_iter().enumerate() {
        // SAFETY: i < WORDS, inside the slot.
        unsafe { slot.add(i).write_volatile(w) };
    }
}

/// The record of the previous reset, if it was one of ours; clears the
/// slot. Call once, early in `init`.
pub fn take_crash_record() -> Option<CrashRecord> {
    let mut raw = [0u32; WORDS];
    // SAFETY: see `store`; reading the slot's words volatile (any bit
    // pattern is a valid u32: after power-on it is noise, not a record).
    let slot = core::ptr::addr_of_mut!(CRASH_SLOT).cast::<u32>();
    for (i, w) in raw.iter_mut().enumerate() {
        // SAFETY: i < WORDS.
        *w = unsafe { slot.add(i).read_volatile() };
    }
    for i in 0..WORDS {
        // SAFETY: i < WORDS.
        unsafe { slot.add(i).write_volatile(0) };
    }
    CrashRecord::decode(&raw)
}

/// The source file of a panic record, if the pointer still points into
/// this image's flash at valid UTF-8 (it does unless the board was
/// reflashed between the panic and this boot).
pub fn panic_file(record: &CrashRecord) -> Option<&'static str> {
    const FLASH: core::ops::Range<u32> = 0x0800_0000..0x0810_0000;
    let [ptr, len, ..] = record.words;
    if record.kind != CrashKind::Panic || !FLASH.contains(&ptr) || len > 512 || ptr + len > FLASH.end {
        return None;
    }
    // SAFETY: the whole range lies in the memory-mapped flash, which is
    // always readable and never written while the firmware runs.
    let bytes = unsafe { core::slice::from_raw_parts(ptr as *const u8, len as usize) };
    core::str::from_utf8(bytes).ok()
}

/// Resets the MCU (does not return).
fn reset() -> ! {
    SCB::sys_reset()
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    force_outputs_off();
    let (file, line, column) = info
        .location()
        .map(|l| (l.file(), l.line(), l.column()))
        .unwrap_or(("", 0, 0));
    store(&CrashRecord {
        kind: CrashKind::Panic,
        words: [file.as_ptr() as u32, file.len() as u32, line, column, 0],
    });
    if !PANICKING.swap(true, Ordering::Relaxed) {
        // The location and a literal message only: formatting arguments
        // would pull core::fmt (and its float printing) into the image.
        defmt::error!(
            "panic at {}:{}:{}, outputs off, resetting: {}",
            file,
            line,
            column,
            info.message().as_str().unwrap_or("(formatted message)")
        );
    }
    reset()
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    force_outputs_off();
    // SAFETY: reading the fault status registers of the system control
    // block (Cortex-M4 programming manual PM0214, "System control block").
    let scb = unsafe { &*SCB::PTR };
    store(&CrashRecord {
        kind: CrashKind::HardFault,
        words: [
            frame.pc(),
            frame.lr(),
            scb.cfsr.read(),
            scb.hfsr.read(),
            scb.bfar.read(),
        ],
    });
    reset()
}

/// NMI: raised by the clock security system when the HSE fails (RM0090
/// §7.2.7 "Clock security system (CSS)"). The CSS has already sent a break
/// to TIM1 (outputs at idle) and switched the system clock to the HSI; the
/// CSSF flag would re-raise the NMI until cleared, so do not return.
#[exception]
unsafe fn NonMaskableInt() {
    force_outputs_off();
    // SAFETY: reading RCC CIR (CSSF is bit 7).
    let cir = unsafe { (*pac::RCC::ptr()).cir().read().bits() };
    store(&CrashRecord {
        kind: CrashKind::ClockFailure,
        words: [cir, 0, 0, 0, 0],
    });
    reset()
}

/// An enabled interrupt without a task: a bug; the default handler of
/// cortex-m-rt would spin forever at that priority with the outputs on.
#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    force_outputs_off();
    store(&CrashRecord {
        kind: CrashKind::UnexpectedInterrupt,
        words: [irqn as u32, 0, 0, 0, 0],
    });
    reset()
}
