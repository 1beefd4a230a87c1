//! delta-haptics firmware for QEMU `mps2-an386` (Cortex-M4F): the controller
//! app in processor-in-the-loop lockstep over UART0.
//!
//! The protocol session is `delta_controller::session::Session` (shared with
//! the host's tests); this file only wires it to the board: UART0 (CMSDK APB UART at
//! 0x4000_4000, polled), SysTick (core clock, reload 0xFF_FFFF) around every
//! `App::tick`, and semihosting for the exit report.
//!
//! Exit: when the host sends `HostMsg::Exit` the firmware prints its report
//! with semihosting (`pil: ...` lines on QEMU's stdout) and exits QEMU with
//! status 0. A panic exits with status 1.
//!
//! Timing: run QEMU with `-icount shift=0`; then one instruction is 1 ns of
//! virtual time and SysTick (25 MHz) counts 25 per 1000 instructions, so
//! instructions = SysTick counts × 40 (resolution 40 instructions).
#![no_std]
#![no_main]

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use delta_controller::session::{pil_config, Event, Port, Session};
use delta_proto::{BoardId, StateId};

const UART0: usize = 0x4000_4000;
const UART_DATA: usize = UART0;
const UART_STATE: usize = UART0 + 0x04;
const UART_CTRL: usize = UART0 + 0x08;
const UART_BAUDDIV: usize = UART0 + 0x10;
const STATE_TX_FULL: u32 = 1;
const STATE_RX_FULL: u32 = 2;

/// Instructions per SysTick count under `-icount shift=0` (1000 / 25).
const INSTRUCTIONS_PER_SYSTICK: u32 = 40;
/// Tick timings kept for the median (later ticks still count in min/max/mean).
const SAMPLES: usize = 8192;
/// SysTick is a 24-bit down-counter.
const SYST_MASK: u32 = 0x00FF_FFFF;

fn reg_write(addr: usize, value: u32) {
    // SAFETY: a CMSDK UART register of the mps2-an386 memory map.
    unsafe { core::ptr::write_volatile(addr as *mut u32, value) }
}

fn reg_read(addr: usize) -> u32 {
    // SAFETY: a CMSDK UART register of the mps2-an386 memory map.
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

fn uart_init() {
    reg_write(UART_BAUDDIV, 16);
    reg_write(UART_CTRL, 0b11); // TX and RX enabled, no interrupts
}

fn putc(b: u8) {
    while reg_read(UART_STATE) & STATE_TX_FULL != 0 {}
    reg_write(UART_DATA, u32::from(b));
}

/// The received byte, if one is waiting.
fn try_getc() -> Option<u8> {
    if reg_read(UART_STATE) & STATE_RX_FULL == 0 {
        None
    } else {
        Some((reg_read(UART_DATA) & 0xFF) as u8)
    }
}

/// Virtual µs per SysTick count: 25 counts per µs under `-icount shift=0`.
const SYSTICK_PER_US: u32 = 25;

/// Time since the last byte from the host, from the free-running 24-bit
/// SysTick (read often enough that it never wraps twice between reads).
struct Silence {
    last: u32,
    counts: u64,
}

impl Silence {
    fn new() -> Self {
        Self {
            last: SYST::get_current(),
            counts: 0,
        }
    }

    fn restart(&mut self) {
        self.last = SYST::get_current();
        self.counts = 0;
    }

    /// Microseconds of silence so far.
    fn us(&mut self) -> u64 {
        let now = SYST::get_current();
        // SysTick counts down.
        self.counts += u64::from(self.last.wrapping_sub(now) & SYST_MASK);
        self.last = now;
        self.counts / u64::from(SYSTICK_PER_US)
    }
}

/// Min/max/sum of the SysTick counts of a set of ticks, and the first
/// [`SAMPLES`] of them for the median.
struct TickStats {
    n: u32,
    min: u32,
    max: u32,
    sum: u64,
    samples: [u32; SAMPLES],
}

impl TickStats {
    const fn new() -> Self {
        Self {
            n: 0,
            min: u32::MAX,
            max: 0,
            sum: 0,
            samples: [0; SAMPLES],
        }
    }

    fn add(&mut self, counts: u32) {
        if let Some(slot) = self.samples.get_mut(self.n as usize) {
            *slot = counts;
        }
        self.n = self.n.saturating_add(1);
        self.min = self.min.min(counts);
        self.max = self.max.max(counts);
        self.sum += u64::from(counts);
    }

    fn report(&mut self, name: &str) {
        if self.n == 0 {
            hprintln!("pil: {} ticks=0", name);
            return;
        }
        let kept = (self.n as usize).min(SAMPLES);
        let sorted = &mut self.samples[..kept];
        sorted.sort_unstable();
        let median = sorted[kept / 2];
        let mean = self.sum / u64::from(self.n);
        let i = u64::from(INSTRUCTIONS_PER_SYSTICK);
        hprintln!(
            "pil: {} ticks={} systick min={} median={} mean={} max={} instructions min={} median={} mean={} max={}",
            name,
            self.n,
            self.min,
            median,
            mean,
            self.max,
            u64::from(self.min) * i,
            u64::from(median) * i,
            mean * i,
            u64::from(self.max) * i
        );
    }
}

/// UART0 + SysTick as the session's [`Port`].
struct Board {
    syst: SYST,
    started: u32,
    all: TickStats,
    active: TickStats,
}

impl Port for Board {
    fn send(&mut self, bytes: &[u8]) {
        for &b in bytes {
            putc(b);
        }
    }

    fn tick_started(&mut self) {
        self.started = SYST::get_current();
    }

    fn tick_done(&mut self, state: StateId) {
        let now = SYST::get_current();
        let counts = self.started.wrapping_sub(now) & SYST_MASK;
        self.all.add(counts);
        if state == StateId::Active {
            self.active.add(counts);
        }
    }
}

#[entry]
fn main() -> ! {
    uart_init();
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        fail("peripherals taken twice")
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(SYST_MASK);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();

    let Ok(mut session) = Session::new(pil_config(), BoardId::Qemu) else {
        fail("invalid controller configuration")
    };
    // 64 KiB of samples on the stack (4 MiB of RAM).
    let mut board = Board {
        syst: cp.SYST,
        started: 0,
        all: TickStats::new(),
        active: TickStats::new(),
    };
    hprintln!(
        "pil: qemu board up, protocol {}.{}, session {} B, board {} B on the stack",
        delta_proto::PROTOCOL_VERSION.major,
        delta_proto::PROTOCOL_VERSION.minor,
        core::mem::size_of::<Session>(),
        core::mem::size_of::<Board>()
    );
    let mut silence = Silence::new();
    let mut watchdog_at_us = None;
    'session: loop {
        match try_getc() {
            Some(byte) => {
                silence.restart();
                if session.feed(byte, &mut board) == Event::Exit {
                    break 'session;
                }
            }
            None => {
                let idle = silence.us();
                if session.link_idle(idle, &mut board) {
                    watchdog_at_us = Some(idle);
                }
            }
        }
    }
    board.syst.disable_counter();
    let s = session.stats();
    let d = session.decoder_stats();
    hprintln!(
        "pil: session ticks={} repeats={} applied={} refused={} command_repeats={} link_errors={} hellos={} link_watchdog={}",
        s.ticks,
        s.repeats,
        s.applied,
        s.refused,
        s.command_repeats,
        s.link_errors,
        s.hellos,
        s.link_watchdog
    );
    hprintln!(
        "pil: decoder frames_ok={} cobs={} crc={} oversized={} truncated={} unknown={} deserialize={} version_mismatch={}",
        d.frames_ok,
        d.cobs_errors,
        d.crc_errors,
        d.oversized,
        d.truncated,
        d.unknown_message,
        d.deserialize_errors,
        d.version_mismatch
    );
    if let Some(us) = watchdog_at_us {
        hprintln!("pil: link watchdog fired after {} us of silence", us);
    }
    board.all.report("tick-all");
    board.active.report("tick-active");
    hprintln!("pil: exit");
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}

fn fail(why: &str) -> ! {
    hprintln!("pil: error: {}", why);
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    hprintln!("pil: panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}
