//! delta-haptics firmware for QEMU `mps2-an386` (Cortex-M4F): the controller
//! app in processor-in-the-loop lockstep over UART0.
//!
//! The protocol session is `delta_controller::session::Session` (shared with
//! the host's tests); this file only wires it to the board: UART0 (CMSDK APB UART at
//! 0x4000_4000, polled), SysTick (core clock, reload 0xFF_FFFF) around every
//! `App::tick` and at the end of each of its stages (estimation, law,
//! output), semihosting for the boot arguments and the exit report.
//!
//! Boot arguments (semihosting command line, e.g. QEMU's
//! `-semihosting-config enable=on,target=native,arg=fw,arg=--rate-hz=8000`):
//! `--rate-hz=N` sets the control rate (default 1000 Hz; the period must be
//! a whole number of µs). The handshake reports the rate to the host.
//!
//! Exit: when the host sends `HostMsg::Exit` the firmware prints its report
//! with semihosting (`pil: ...` lines on QEMU's stdout) and exits QEMU with
//! status 0. A panic exits with status 1. The report has, per class of
//! ticks (`all`, `active`, `homing`), the SysTick counts and instructions
//! (min, median, mean, max) of the whole tick (`pil: tick-CLASS ...`) and of
//! each stage (`pil: stage-CLASS-STAGE ...`), and the stack's high-water
//! mark (`pil: stack bytes=N ...`: the stack is painted at boot and the
//! deepest word found overwritten at exit).
//!
//! Timing: run QEMU with `-icount shift=0`; then one instruction is 1 ns of
//! virtual time and SysTick (25 MHz) counts 25 per 1000 instructions, so
//! instructions = SysTick counts × 40 (resolution 40 instructions).
#![no_std]
#![no_main]

use core::cell::RefCell;

use cortex_m::interrupt::{self, Mutex};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln, nr};
use delta_controller::session::{pil_config, Event, Port, Session};
use delta_controller::stages::Stage;
use delta_proto::{BoardId, StateId};

const UART0: usize = 0x4000_4000;
const UART_DATA: usize = UART0;
const UART_STATE: usize = UART0 + 0x04;
const UART_CTRL: usize = UART0 + 0x08;
const UART_INTSTATUS: usize = UART0 + 0x0C;
const UART_BAUDDIV: usize = UART0 + 0x10;
const STATE_TX_FULL: u32 = 1;
const STATE_RX_FULL: u32 = 2;
/// CTRL: TX and RX enabled, RX interrupt enabled.
const CTRL_TX_RX_RXINT: u32 = 0b1011;
/// INTSTATUS: the RX interrupt (write 1 to clear).
const INT_RX: u32 = 0b10;

/// UART0's receive interrupt line on mps2-an386 (IRQ 0). It is enabled
/// in the NVIC but never taken (PRIMASK stays set): it only wakes `wfi`.
#[derive(Clone, Copy)]
struct Uart0Rx;

// SAFETY: IRQ 0 exists on the mps2-an386 (UART0 RX).
unsafe impl cortex_m::interrupt::InterruptNumber for Uart0Rx {
    fn number(self) -> u16 {
        0
    }
}

/// Instructions per SysTick count under `-icount shift=0` (1000 / 25).
const INSTRUCTIONS_PER_SYSTICK: u32 = 40;
/// Tick timings kept for the median (later ticks still count in min/max/mean).
const SAMPLES: usize = 16384;
/// SysTick is a 24-bit down-counter.
const SYST_MASK: u32 = 0x00FF_FFFF;
/// The stack paint.
const PAINT: u32 = 0xDEC0_ADDE;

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
    reg_write(UART_CTRL, CTRL_TX_RX_RXINT);
    cortex_m::interrupt::disable();
    // SAFETY: PRIMASK is set, so unmasking IRQ 0 only lets it wake `wfi`.
    unsafe { cortex_m::peripheral::NVIC::unmask(Uart0Rx) };
}

fn putc(b: u8) {
    while reg_read(UART_STATE) & STATE_TX_FULL != 0 {}
    reg_write(UART_DATA, u32::from(b));
}

/// The received byte, if one is waiting.
fn try_getc() -> Option<u8> {
    if reg_read(UART_STATE) & STATE_RX_FULL == 0 {
        return None;
    }
    let b = (reg_read(UART_DATA) & 0xFF) as u8;
    reg_write(UART_INTSTATUS, INT_RX);
    cortex_m::peripheral::NVIC::unpend(Uart0Rx);
    Some(b)
}

/// The next byte from the host. Waits in `wfi` (the RX interrupt wakes
/// it): a polling loop would keep QEMU's vCPU busy, and with `-icount`
/// QEMU delivers socket bytes only when the vCPU yields.
fn getc() -> u8 {
    loop {
        if let Some(b) = try_getc() {
            return b;
        }
        cortex_m::asm::wfi();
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
/// [`SAMPLES`] of them for the median. All zeros when empty (in `.bss`).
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
            min: 0,
            max: 0,
            sum: 0,
            samples: [0; SAMPLES],
        }
    }

    fn add(&mut self, counts: u32) {
        if let Some(slot) = self.samples.get_mut(self.n as usize) {
            *slot = counts;
        }
        self.min = if self.n == 0 { counts } else { self.min.min(counts) };
        self.max = self.max.max(counts);
        self.n = self.n.saturating_add(1);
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

/// The classes of ticks reported.
const CLASSES: [&str; 3] = ["all", "active", "homing"];
/// Whole tick + one per stage.
const MEASURES: usize = 1 + Stage::ALL.len();

/// The statistics, in `.bss` (not on the stack, whose high-water mark is
/// reported): `[class][measure]`, measure 0 the whole tick, then the stages.
static STATS: Mutex<RefCell<[[TickStats; MEASURES]; CLASSES.len()]>> = Mutex::new(RefCell::new(
    [const { [const { TickStats::new() }; MEASURES] }; CLASSES.len()],
));

/// UART0 + SysTick as the session's [`Port`].
struct Board {
    /// SysTick at the start of the tick and at the end of each stage.
    marks: [u32; MEASURES],
}

impl Port for Board {
    fn send(&mut self, bytes: &[u8]) {
        for &b in bytes {
            putc(b);
        }
    }

    fn tick_started(&mut self) {
        self.marks[0] = SYST::get_current();
    }

    fn stage_done(&mut self, stage: Stage) {
        let now = SYST::get_current();
        let k = match stage {
            Stage::Estimation => 1,
            Stage::Law => 2,
            Stage::Output => 3,
        };
        self.marks[k] = now;
    }

    fn tick_done(&mut self, state: StateId) {
        let now = SYST::get_current();
        // Down-counter: elapsed = earlier − later.
        let span = |a: u32, b: u32| a.wrapping_sub(b) & SYST_MASK;
        let m = self.marks;
        let counts = [
            span(m[0], now),
            span(m[0], m[1]),
            span(m[1], m[2]),
            span(m[2], m[3]),
        ];
        let class = match state {
            StateId::Active => Some(1),
            StateId::HomingSeek | StateId::HomingMove => Some(2),
            _ => None,
        };
        interrupt::free(|cs| {
            let mut stats = STATS.borrow(cs).borrow_mut();
            for (k, c) in counts.iter().enumerate() {
                stats[0][k].add(*c);
                if let Some(class) = class {
                    stats[class][k].add(*c);
                }
            }
        });
    }
}

/// The boot arguments' rate (`--rate-hz=N`), if any.
fn rate_argument() -> Result<Option<u32>, &'static str> {
    let mut buf = [0u8; 256];
    let mut block = [buf.as_mut_ptr() as usize, buf.len() - 1];
    // SAFETY: SYS_GET_CMDLINE writes at most block[1] bytes into buf and the
    // length into block[1]; both outlive the call.
    let status = unsafe { cortex_m_semihosting::syscall1(nr::GET_CMDLINE, block.as_mut_ptr() as usize) };
    if status != 0 {
        return Ok(None);
    }
    let len = block[1].min(buf.len());
    let line = core::str::from_utf8(&buf[..len]).map_err(|_| "boot arguments are not UTF-8")?;
    for word in line.split_whitespace() {
        if let Some(v) = word.strip_prefix("--rate-hz=") {
            return v
                .parse::<u32>()
                .map(Some)
                .map_err(|_| "--rate-hz expects a positive integer");
        }
    }
    Ok(None)
}

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
}

/// (bottom, top) of the stack region.
fn stack_bounds() -> (usize, usize) {
    (
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    )
}

/// Paints the free stack below the current frame (minus a margin).
fn paint_stack() {
    let (bottom, _) = stack_bounds();
    let sp = cortex_m::register::msp::read() as usize;
    let mut p = (bottom + 3) & !3;
    while p + 256 < sp {
        // SAFETY: [bottom, sp − 256) is the unused part of the stack region
        // (between the end of .uninit and the current stack pointer).
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Bytes of stack ever used: from the top to the deepest overwritten word.
fn stack_high_water() -> usize {
    let (bottom, top) = stack_bounds();
    let mut p = (bottom + 3) & !3;
    // SAFETY: reads within the stack region painted by `paint_stack`.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}

#[entry]
fn main() -> ! {
    paint_stack();
    uart_init();
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        fail("peripherals taken twice")
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(SYST_MASK);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();

    let mut config = pil_config();
    match rate_argument() {
        Ok(Some(rate)) if rate > 0 && 1_000_000 % rate == 0 => config.tick_rate_hz = rate as f32,
        Ok(Some(_)) => fail("--rate-hz must divide 1 000 000 (a whole number of µs per tick)"),
        Ok(None) => {}
        Err(why) => fail(why),
    }
    let Ok(mut session) = Session::new(config, BoardId::Qemu) else {
        fail("invalid controller configuration")
    };
    let mut board = Board { marks: [0; MEASURES] };
    hprintln!(
        "pil: qemu board up, protocol {}.{}, rate_hz={}, session {} B on the stack",
        delta_proto::PROTOCOL_VERSION.major,
        delta_proto::PROTOCOL_VERSION.minor,
        config.tick_rate_hz as u32,
        core::mem::size_of::<Session>()
    );
    let mut silence = Silence::new();
    let mut watchdog_at_us = None;
    'session: loop {
        // Polled while the link watchdog is armed (it must see the
        // silence grow), asleep in `wfi` otherwise.
        let byte = if session.link_watchdog_armed() {
            let Some(byte) = try_getc() else {
                let idle = silence.us();
                if session.link_idle(idle, &mut board) {
                    watchdog_at_us = Some(idle);
                }
                continue 'session;
            };
            byte
        } else {
            getc()
        };
        silence.restart();
        if session.feed(byte, &mut board) == Event::Exit {
            break 'session;
        }
    }
    cp.SYST.disable_counter();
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
    let (bottom, top) = stack_bounds();
    hprintln!("pil: stack bytes={} region={}", stack_high_water(), top - bottom);
    interrupt::free(|cs| {
        let mut stats = STATS.borrow(cs).borrow_mut();
        for (class, row) in CLASSES.iter().zip(stats.iter_mut()) {
            let mut name: heapless_name::Name = heapless_name::Name::new();
            name.set("tick-", class, "");
            row[0].report(name.as_str());
            for (stage, st) in Stage::ALL.iter().zip(row[1..].iter_mut()) {
                name.set("stage-", class, stage.name());
                st.report(name.as_str());
            }
        }
    });
    hprintln!("pil: exit");
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}

/// Report line names built without allocation.
mod heapless_name {
    /// `prefix` + class + (`-` stage).
    pub struct Name {
        buf: [u8; 48],
        len: usize,
    }

    impl Name {
        pub const fn new() -> Self {
            Self { buf: [0; 48], len: 0 }
        }

        pub fn set(&mut self, prefix: &str, class: &str, stage: &str) {
            self.len = 0;
            self.push(prefix);
            self.push(class);
            if !stage.is_empty() {
                self.push("-");
                self.push(stage);
            }
        }

        fn push(&mut self, s: &str) {
            for &b in s.as_bytes() {
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = b;
                    self.len += 1;
                }
            }
        }

        pub fn as_str(&self) -> &str {
            core::str::from_utf8(&self.buf[..self.len]).unwrap_or("?")
        }
    }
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
