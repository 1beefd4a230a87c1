//! `delta-vboard ELF --lockstep PORT`: the virtual board as a lockstep
//! device, the plant on the host (`delta_link::vboard::VboardLink`, the
//! `vboard` link of `host-sim run`), as the QEMU firmware is one: each host
//! step is one control period of the board, with the sensor readings the
//! host's plant gives, and answers with the drive the board's outputs set.
//!
//! **Time.** The timer clocks (TIM1-8: the control tick, the monotonic,
//! the PWM and its ADC trigger; and the IWDG) run only inside a host step,
//! one control period each (168 000 cycles at 1 kHz; from 7/8 of a period
//! after a TIM7 overflow to 7/8 after the next: the tick and the tasks it
//! spawns run at the period's start and are done by then). Between steps
//! they are held ([`crate::periph::Peripherals::set_hold`]) while the core,
//! USART2 and its DMA run on at 115 200 Bd: the host's frames arrive, the
//! board's tasks answer them and the UART sends what they queued, until
//! the board is quiet (asleep in `WFI`, no transfer under way). So a
//! command takes effect before the next tick, as on the in-process and
//! QEMU links, and nothing depends on the host's speed: a run is a
//! function of the image and the host's inputs.
//!
//! **The image's rate.** The period is the one the image set on TIM7
//! ([`crate::periph::Peripherals::tick_period_cycles`]): 168 000 cycles
//! for a 1 kHz image, 21 000 for an 8 kHz one (`DELTA_TICK_RATE_HZ=8000`).
//! The boot steps 1 ms at a time until its last [`WATCH_PERIODS`]-or-more
//! periods, which are the image's.
//!
//! **Telemetry every tick.** The image streams telemetry on its UART every
//! D-th tick, D = `delta_board_logic::interface::Interface::Uart`'s
//! decimation at its rate (20 at 1 kHz, 160 at 8 kHz). A lockstep host
//! needs every tick's: before each step the harness sets the tick's
//! decimation counter (`delta_board_logic::interface::Decimator`, a word
//! of the image's RAM found at boot as the only word that counts 0..D-1
//! once per tick, wrapping at least once) so that the record is due, as a
//! debug probe could. The image itself is not changed.
//!
//! **Wire format** (little-endian). Host to board: `B` frame (boot with
//! these sensor readings, before anything else), `R` u16 n, n bytes (to
//! USART2 RX), `T` frame u16 n, n bytes (the bytes, then one control
//! period with the frame), `I` u8 (an injection: 1 hang the next tick, 2
//! fault it, 3 break input active, 4 released). A frame is 3 × i32 encoder
//! counts and 3 × i16 force counts. Board to host, for each message: `S`
//! u32 n, n bytes (what USART2 sent), or for `T` `A` 3 × i16 duty, u8
//! brake (of the period's drive), u8 flags (1: drivers enabled, 2: MOE,
//! 4: a reset came; at that reset, 8: the drivers were enabled, 16: MOE
//! was on, 32: a compare was not 0), u32 tick instructions, u32 n, n bytes; `E` u32 n, a
//! message when the board stopped.

use std::io::{self, BufReader, BufWriter, Read, Write};

use delta_board_logic::interface::Interface;
use delta_proto::{Actuation, SensorFrame};
use delta_sim::SimConfig;

use crate::periph::{CORE_HZ, UART_CHAR_CYCLES};
use crate::plant::{drive, PERIOD_CYCLES};
use crate::serve::{accept_host, host_hung_up, BOOT_PERIODS};
use crate::{Board, Injection, Stop};

/// Where in the period the plant steps, in eighths of a period after the
/// TIM7 overflow (see the module documentation): after the tick and the
/// tasks it spawns, before the next tick.
const PLANT_STEP_EIGHTHS: u64 = 7;
/// RAM the decimation counter is looked for in (SRAM).
const SRAM: (u32, usize) = (0x2000_0000, 128 << 10);
/// Periods of the boot the counter is watched over, at least (and over
/// two of its cycles and a tick).
pub const WATCH_PERIODS: u64 = 60;
/// The longest a drain runs with the board busy and the UART silent,
/// characters (a task that never ends: a hung tick).
const BUSY_CHARS: u32 = 8;

/// What can stop a lockstep session.
#[derive(Debug)]
pub enum LockstepError {
    /// The core locked up.
    Board(Stop),
    /// Not exactly one word of RAM counts the decimation (the image
    /// changed): how many did, of the image's period (cycles) and
    /// decimation.
    Decimator {
        /// Words found.
        found: usize,
        /// The image's control period, core cycles.
        period_cycles: u64,
        /// The decimation looked for.
        decimation: u32,
    },
    /// The image had not started its tick (TIM7) by the end of the boot.
    NoTick,
}

impl std::fmt::Display for LockstepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockstepError::Board(s) => write!(f, "the virtual board stopped: {s:?}"),
            LockstepError::Decimator {
                found,
                period_cycles,
                decimation,
            } => write!(
                f,
                "found {found} words of RAM counting the telemetry decimation (0..{decimation} once \
                 per period of {period_cycles} cycles), not one: the image's tick is not what the \
                 harness knows"
            ),
            LockstepError::NoTick => {
                write!(f, "the image did not start its tick timer (TIM7) during the boot")
            }
        }
    }
}

impl std::error::Error for LockstepError {}

/// What one step gave.
#[derive(Debug, Clone, Default)]
pub struct Step {
    /// The drive of the period.
    pub actuation: Actuation,
    /// The motor drivers were enabled at the period's middle.
    pub drivers_enabled: bool,
    /// TIM1's main output enable.
    pub moe: bool,
    /// The board reset during the step (watchdog or software).
    pub reset: bool,
    /// The outputs just before that reset.
    pub at_reset: Option<crate::periph::Outputs>,
    /// Instructions of the control tick(s) in the period.
    pub tick_instructions: u64,
    /// What USART2 sent.
    pub sent: Vec<u8>,
}

/// The board in lockstep with a host's plant (see the module docs).
#[derive(Debug)]
pub struct Lockstep {
    /// The virtual board.
    pub board: Board,
    decimator: u32,
    /// The image's UART telemetry decimation at its rate.
    decimation: u32,
    /// The image's control period, core cycles.
    period_cycles: u64,
    /// Where in the period the plant is stepped (see the module docs),
    /// timer-clock cycles modulo the period.
    sample_at_cycles: u64,
    duty_full_scale: i16,
}

fn present(board: &mut Board, frame: &SensorFrame) {
    let inputs = &mut board.periph().inputs;
    inputs.encoder_counts = frame.encoder_counts;
    inputs.force_adc = frame
        .force_counts
        .map(|c| (2048 + i32::from(c)).clamp(0, 4095) as u16);
}

impl Lockstep {
    /// Boots `board` for [`BOOT_PERIODS`] with the sensors at `frame`
    /// (the host's plant at power-up), finds the decimation counter, and
    /// holds the timers at 7/8 of a period after a tick. Returns what USART2
    /// sent meanwhile.
    pub fn boot(mut board: Board, frame: &SensorFrame) -> Result<(Self, Vec<u8>), LockstepError> {
        present(&mut board, frame);
        for _ in 0..BOOT_PERIODS - WATCH_PERIODS {
            let mid = next_sample(&mut board, PERIOD_CYCLES, PERIOD_CYCLES / 2);
            board.run_until(mid).map_err(LockstepError::Board)?;
        }
        let p = board.periph();
        let (period_cycles, phase) = p
            .tick_period_cycles()
            .zip(p.tick_phase_cycles())
            .ok_or(LockstepError::NoTick)?;
        let sample_at_cycles = (phase + period_cycles * PLANT_STEP_EIGHTHS / 8) % period_cycles;
        let decimation = Interface::Uart.telemetry_decimation((CORE_HZ / period_cycles) as u32);
        let first = next_sample(&mut board, period_cycles, sample_at_cycles);
        board.run_until(first).map_err(LockstepError::Board)?;
        // The counter's words: below D at first, then +1 mod D every tick.
        let word = |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        let mut last = board.peek_bytes(SRAM.0, SRAM.1);
        let mut found: Vec<usize> = (0..SRAM.1)
            .step_by(4)
            .filter(|&i| word(&last, i) < decimation)
            .collect();
        for _ in 0..WATCH_PERIODS.max(2 * u64::from(decimation) + 1) {
            let mid = next_sample(&mut board, period_cycles, sample_at_cycles);
            board.run_until(mid).map_err(LockstepError::Board)?;
            let now = board.peek_bytes(SRAM.0, SRAM.1);
            found.retain(|&i| word(&now, i) == (word(&last, i) + 1) % decimation);
            last = now;
        }
        if found.len() != 1 {
            return Err(LockstepError::Decimator {
                found: found.len(),
                period_cycles,
                decimation,
            });
        }
        let mut me = Self {
            board,
            decimator: SRAM.0 + found[0] as u32,
            decimation,
            period_cycles,
            sample_at_cycles,
            duty_full_scale: SimConfig::default().spec.duty_full_scale,
        };
        me.board.set_hold(true);
        let sent = me.drain()?;
        Ok((me, sent))
    }

    /// The control period of the image, core cycles.
    pub fn period_cycles(&self) -> u64 {
        self.period_cycles
    }

    /// Where the decimation counter is.
    pub fn decimator(&self) -> u32 {
        self.decimator
    }

    /// Runs the held board until it is quiet; returns what USART2 sent.
    fn drain(&mut self) -> Result<Vec<u8>, LockstepError> {
        let mut silent = 0;
        loop {
            if self.board.quiet() {
                break;
            }
            let busy = {
                let p = self.board.periph();
                p.rx_busy() || p.tx_busy()
            };
            silent = if busy { 0 } else { silent + 1 };
            if silent > BUSY_CHARS {
                break;
            }
            let to = self.board.cycles() + UART_CHAR_CYCLES;
            self.board.run_until(to).map_err(LockstepError::Board)?;
        }
        Ok(self.board.take_sent())
    }

    /// Host bytes to USART2 RX, taken with the timers held.
    pub fn uart(&mut self, bytes: &[u8]) -> Result<Vec<u8>, LockstepError> {
        self.board.send(bytes);
        self.drain()
    }

    /// `rx` to USART2 RX (timers held), then one control period with the
    /// sensors at `frame`, its tick's telemetry due.
    pub fn step(&mut self, frame: &SensorFrame, rx: &[u8]) -> Result<Step, LockstepError> {
        let mut sent = if rx.is_empty() { Vec::new() } else { self.uart(rx)? };
        present(&mut self.board, frame);
        self.board.poke(self.decimator, self.decimation - 1);
        let (before, _) = self.board.tick_instructions();
        let resets = self.board.resets;
        self.board.outputs_at_reset = None;
        self.board.set_hold(false);
        let mid = next_sample(&mut self.board, self.period_cycles, self.sample_at_cycles);
        self.board.run_until(mid).map_err(LockstepError::Board)?;
        self.board.set_hold(true);
        let out = self.board.periph().outputs();
        let actuation = drive(&out, self.duty_full_scale);
        let tick_instructions = self.board.tick_instructions().0 - before;
        sent.extend(self.drain()?);
        Ok(Step {
            actuation,
            drivers_enabled: out.drivers_enabled,
            moe: out.moe,
            reset: self.board.resets != resets,
            at_reset: self.board.outputs_at_reset.take(),
            tick_instructions,
            sent,
        })
    }

    /// An injection: into the next tick (`Hang`, `Fault`), or the break
    /// input held active or released.
    pub fn inject(&mut self, what: u8) {
        match what {
            1 => self.board.inject = Some(Injection::Hang),
            2 => self.board.inject = Some(Injection::Fault),
            3 => self.board.periph().inputs.break_active = true,
            4 => self.board.periph().inputs.break_active = false,
            _ => {}
        }
    }
}

/// The core cycle of the next point `at_cycles` (< `period_cycles`) of a
/// period of `period_cycles` in the timers' time (the board's clocks not
/// held).
fn next_sample(board: &mut Board, period_cycles: u64, at_cycles: u64) -> u64 {
    let t = board.periph().timer_cycles();
    let mut next = (t / period_cycles) * period_cycles + at_cycles;
    if next <= t {
        next += period_cycles;
    }
    board.cycles() + (next - t)
}

fn read_frame(r: &mut impl Read) -> io::Result<SensorFrame> {
    let mut b = [0u8; 18];
    r.read_exact(&mut b)?;
    let i = |o: usize| i32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let h = |o: usize| i16::from_le_bytes([b[o], b[o + 1]]);
    Ok(SensorFrame {
        encoder_counts: [i(0), i(4), i(8)],
        force_counts: [h(12), h(14), h(16)],
    })
}

fn read_bytes(r: &mut impl Read) -> io::Result<Vec<u8>> {
    let mut n = [0u8; 2];
    r.read_exact(&mut n)?;
    let mut v = vec![0u8; usize::from(u16::from_le_bytes(n))];
    r.read_exact(&mut v)?;
    Ok(v)
}

fn sent_reply(tag: u8, bytes: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(5 + bytes.len());
    v.push(tag);
    v.extend((bytes.len() as u32).to_le_bytes());
    v.extend(bytes);
    v
}

fn step_reply(s: &Step) -> Vec<u8> {
    let mut v = vec![b'A'];
    for d in s.actuation.duty {
        v.extend(d.to_le_bytes());
    }
    v.push(u8::from(s.actuation.brake));
    let at = s.at_reset.map_or(0, |o| {
        u8::from(o.drivers_enabled) << 3 | u8::from(o.moe) << 4 | u8::from(o.compare != [0; 3]) << 5
    });
    v.push(u8::from(s.drivers_enabled) | u8::from(s.moe) << 1 | u8::from(s.reset) << 2 | at);
    v.extend((s.tick_instructions.min(u64::from(u32::MAX)) as u32).to_le_bytes());
    v.extend((s.sent.len() as u32).to_le_bytes());
    v.extend(&s.sent);
    v
}

/// Listens on 127.0.0.1:`port` (`ready` called then), accepts one host and
/// runs its session (see the module documentation) until it hangs up.
/// Returns the steps run.
pub fn serve(board: Board, port: u16, ready: impl FnOnce()) -> Result<u64, String> {
    let stream = accept_host(port, ready)?;
    let _ = stream.set_nodelay(true);
    let io_err = |e: io::Error| format!("the host's socket failed: {e}");
    let mut r = BufReader::new(stream.try_clone().map_err(io_err)?);
    let mut w = BufWriter::new(stream);
    let mut board = Some(board);
    let mut ls: Option<Lockstep> = None;
    let mut steps = 0u64;
    loop {
        let mut tag = [0u8; 1];
        match r.read_exact(&mut tag) {
            Ok(()) => {}
            Err(e) if host_hung_up(&e) => return Ok(steps),
            Err(e) => return Err(io_err(e)),
        }
        let reply: Result<Vec<u8>, LockstepError> = match (tag[0], ls.as_mut()) {
            (b'B', None) => {
                let frame = read_frame(&mut r).map_err(io_err)?;
                let b = board.take().ok_or("a second boot")?;
                match Lockstep::boot(b, &frame) {
                    Ok((l, sent)) => {
                        ls = Some(l);
                        Ok(sent_reply(b'S', &sent))
                    }
                    Err(e) => Err(e),
                }
            }
            (b'R', Some(l)) => {
                let bytes = read_bytes(&mut r).map_err(io_err)?;
                l.uart(&bytes).map(|sent| sent_reply(b'S', &sent))
            }
            (b'T', Some(l)) => {
                let frame = read_frame(&mut r).map_err(io_err)?;
                let bytes = read_bytes(&mut r).map_err(io_err)?;
                steps += 1;
                l.step(&frame, &bytes).map(|s| step_reply(&s))
            }
            (b'I', Some(l)) => {
                let mut what = [0u8; 1];
                r.read_exact(&mut what).map_err(io_err)?;
                l.inject(what[0]);
                Ok(sent_reply(b'S', &[]))
            }
            (t, _) => return Err(format!("unexpected message {t:#04x} from the host")),
        };
        match reply {
            Ok(v) => w.write_all(&v).map_err(io_err)?,
            Err(e) => {
                let msg = e.to_string();
                let _ = w.write_all(&sent_reply(b'E', msg.as_bytes()));
                let _ = w.flush();
                return Err(msg);
            }
        }
        w.flush().map_err(io_err)?;
    }
}
