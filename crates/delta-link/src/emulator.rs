//! [`Emulator`] (`host-sim emulate`): a free-running device on a
//! pseudo-terminal, for trying the board's streaming protocol (and every
//! application written against it) without a board.
//!
//! The device is the controller app with the board's configuration
//! (`Config::default()`: link watchdog on, homing on a `Home` command) and
//! the plant simulator (powered up with the arms on their upper stops, no
//! user), ticking on its own at the controller's rate (1 kHz) on a thread
//! of this process. Its protocol is the board's ([`Session::tick_free`]):
//! `HelloReply` with [`BoardId::Emulator`], acknowledged commands,
//! `State` (application modes) and `Telemetry` every tick (every
//! [`EmulatorOptions::telemetry_every`]-th: 20 is the board's UART),
//! `Fault` events; `Sensors` and `Exit` are ignored. Applications open the
//! slave side as a serial port (`serial:/dev/pts/N`).
//!
//! Timing: the device's clock is its tick count × the period, so the
//! controller's watchdogs and command ages count device ticks; the ticks
//! are paced by the wall clock (sleeping to each period's start). A thread
//! that falls more than two periods behind (a loaded machine) does not
//! burst to catch up: it counts a late tick ([`EmulatorStats::late`]) and
//! goes on from there, as a device whose clock paused. (A burst would
//! squeeze device time: the host's frames sent meanwhile arrive together,
//! and the ticks after them would count as host silence.) Nothing it sends ever
//! blocks the tick: frames go out without waiting; when the host does not
//! read and 64 KiB are pending, whole frames are dropped and counted, as
//! the board's transmit queue does. With no peer on the slave, output is
//! discarded.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_controller::session::{Port, Session, SessionStats};
use delta_controller::Config;
use delta_proto::BoardId;
use delta_sim::NoUser;

use crate::error::LinkError;
use crate::pty::PtyPort;
use delta_sim::{PlantSim, SimConfig};

/// Bytes that may wait for the host before frames are dropped.
const PENDING_CAP: usize = 64 * 1024;

/// What the emulated device does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmulatorOptions {
    /// `State` and `Telemetry` every this many ticks (1: every tick, the
    /// board on USB; 20: the board on its UART).
    pub telemetry_every: u32,
    /// When set, the device's clock waits while a connected host has sent
    /// nothing for this many ticks: a test harness for a loaded machine,
    /// where the host's scheduling stalls would otherwise change what the
    /// device does (the host API sends a frame for every sample it takes,
    /// so with a window of a few ticks the device stays that close to the
    /// host, as in lockstep, while the host still streams). A real board
    /// never waits. `None` (the default): free running.
    pub host_window_ticks: Option<u64>,
}

impl Default for EmulatorOptions {
    fn default() -> Self {
        Self {
            telemetry_every: 1,
            host_window_ticks: None,
        }
    }
}

/// Counters of an [`Emulator`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EmulatorStats {
    /// Ticks run.
    pub ticks: u64,
    /// Times the thread fell more than two periods behind the wall clock.
    pub late: u64,
    /// Frames dropped because the host did not read.
    pub dropped_frames: u64,
    /// Bytes sent to the host.
    pub sent_bytes: u64,
    /// Bytes received from the host.
    pub received_bytes: u64,
    /// The longest run of ticks with no byte from the host while the
    /// device's link watchdog was armed (Active): the host's stalls as the
    /// device sees them.
    pub max_host_silence_ticks: u64,
    /// Times the device entered its fault state.
    pub faults: u64,
    /// Of those, faults of its link watchdog (`LinkLost`: the host was
    /// silent for the streaming or link timeout while Active).
    pub link_lost_faults: u64,
    /// The protocol session's counters.
    pub session: SessionStats,
}

/// The running device (see the module documentation). Stopped on
/// [`Emulator::stop`] or drop.
#[derive(Debug)]
pub struct Emulator {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<EmulatorStats, LinkError>>>,
}

/// Outgoing bytes of one tick, then written without blocking.
struct Outbox {
    pending: VecDeque<u8>,
    peer: bool,
    dropped_frames: u64,
}

impl Port for Outbox {
    fn send(&mut self, bytes: &[u8]) {
        if !self.peer {
            return;
        }
        if self.pending.len() + bytes.len() > PENDING_CAP {
            self.dropped_frames += 1;
            return;
        }
        self.pending.extend(bytes);
    }
}

impl Outbox {
    /// Writes what the pty takes now; returns the bytes written.
    fn flush(&mut self, port: &mut PtyPort) -> io::Result<u64> {
        let mut written = 0u64;
        while !self.pending.is_empty() {
            let (head, _) = self.pending.as_slices();
            match port.write(head) {
                Ok(0) => break,
                Ok(n) => {
                    self.pending.drain(..n);
                    written += n as u64;
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                // The peer closed the slave meanwhile: nobody to send to.
                Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => {
                    self.pending.clear();
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        Ok(written)
    }
}

impl Emulator {
    /// Creates the pseudo-terminal and starts the device.
    pub fn start(options: EmulatorOptions) -> Result<Self, LinkError> {
        let rate_hz = f64::from(Config::default().tick_rate_hz);
        Self::start_with_plant(
            options,
            SimConfig {
                control_rate_hz: rate_hz,
                seed: 1,
                ..SimConfig::default()
            },
        )
    }

    /// [`Emulator::start`] with the simulated plant `sim` (an as-built
    /// device, or the model; its `control_rate_hz` must be the board's
    /// default tick rate).
    pub fn start_with_plant(options: EmulatorOptions, sim: SimConfig) -> Result<Self, LinkError> {
        let mut session = Session::new(Config::default(), BoardId::Emulator)?;
        session.set_telemetry_every(options.telemetry_every);
        let plant = PlantSim::power_up(sim)?;
        let mut port = PtyPort::open()?;
        port.set_nonblocking()?;
        port.set_read_timeout(Duration::ZERO);
        let path = port.path().to_path_buf();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("delta emulator".into())
            .spawn(move || run(session, plant, port, options.host_window_ticks, &flag))
            .map_err(|e| LinkError::Thread(format!("cannot start the emulator thread: {e}")))?;
        Ok(Self {
            path,
            stop,
            thread: Some(thread),
        })
    }

    /// The slave side to open, `/dev/pts/N`.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The device spec applications open it with, `serial:/dev/pts/N`.
    pub fn spec(&self) -> String {
        format!("serial:{}", self.path.display())
    }

    /// True while the device runs (false once it failed).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the device; its counters, or what stopped it.
    pub fn stop(mut self) -> Result<EmulatorStats, LinkError> {
        self.halt()
    }

    fn halt(&mut self) -> Result<EmulatorStats, LinkError> {
        self.stop.store(true, Ordering::Release);
        match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err(LinkError::Thread("the emulator thread panicked".into()))),
            None => Ok(EmulatorStats::default()),
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.halt();
    }
}

fn run(
    mut session: Session,
    mut plant: delta_sim::PlantSim,
    mut port: PtyPort,
    host_window_ticks: Option<u64>,
    stop: &AtomicBool,
) -> Result<EmulatorStats, LinkError> {
    let link = format!("emulator:{}", port.path().display());
    let io_err = |source: io::Error| LinkError::Io {
        link: link.clone(),
        source,
    };
    let period_us = session.app().config().period_us();
    let period = Duration::from_micros(period_us);
    let mut stats = EmulatorStats::default();
    let mut out = Outbox {
        pending: VecDeque::new(),
        peer: false,
        dropped_frames: 0,
    };
    let mut next = Instant::now();
    let mut buf = [0u8; 1024];
    // Ticks since the host's last byte while the watchdog is armed.
    let mut silence = 0u64;
    // Ticks since the connected host's last byte (None: it sent none yet).
    let mut since_host: Option<u64> = None;
    // The device was in its fault state at the previous tick.
    let mut faulted = false;
    while !stop.load(Ordering::Acquire) {
        out.peer = port.has_peer();
        // What the host sent since the last tick.
        if out.peer {
            loop {
                match port.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => {
                        stats.received_bytes += n as u64;
                        silence = 0;
                        since_host = Some(0);
                        for &b in &buf[..n] {
                            let _ = session.feed(b, &mut out);
                        }
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
                        ) =>
                    {
                        break
                    }
                    // The peer closed the slave meanwhile.
                    Err(e) if e.raw_os_error() == Some(nix::libc::EIO) => break,
                    Err(e) => return Err(io_err(e)),
                }
            }
        } else {
            out.pending.clear();
            since_host = None;
        }
        if host_window_ticks.is_some_and(|w| since_host.is_some_and(|s| s >= w)) {
            // Wait for the host (its replies still go out); no tick, and
            // no burst of ticks afterwards.
            stats.sent_bytes += out.flush(&mut port).map_err(io_err)?;
            std::thread::sleep(Duration::from_micros(100));
            next = Instant::now();
            continue;
        }
        since_host = since_host.map(|s| s + 1);
        if session.link_watchdog_armed() {
            stats.max_host_silence_ticks = stats.max_host_silence_ticks.max(silence);
            silence += 1;
        } else {
            silence = 0;
        }
        let frame = plant.sensors();
        let actuation = session.tick_free(stats.ticks * period_us, &frame, &mut out);
        let fault = match session.app().state() {
            delta_controller::state::State::Fault(kind) => Some(kind),
            _ => None,
        };
        if let (Some(kind), false) = (fault, faulted) {
            stats.faults += 1;
            if kind == delta_controller::FaultKind::LinkLost {
                stats.link_lost_faults += 1;
            }
        }
        faulted = fault.is_some();
        plant.step(&actuation, &mut NoUser)?;
        stats.ticks += 1;
        stats.sent_bytes += out.flush(&mut port).map_err(io_err)?;
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else if now - next > 2 * period {
            // Starved: go on from now (the clock pauses) rather than run
            // the missed ticks in a burst, which would squeeze device time
            // and make a host that kept sending look silent.
            stats.late += 1;
            next = now;
        }
    }
    stats.dropped_frames = out.dropped_frames;
    stats.session = session.stats();
    Ok(stats)
}
