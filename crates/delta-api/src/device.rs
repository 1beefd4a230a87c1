//! [`Device`]: the application's handle on the haptic device. A background
//! I/O thread ticks the backend in real time (1 kHz), sends the newest
//! force, publishes the newest state; the calls only read or write that
//! shared state (cheap, never waiting for the link), except the commands,
//! which wait for the device's acknowledgement.
//!
//! The hot path (`sample`, `position`, `velocity`, `force`, `set_force`,
//! …, and the I/O thread's every tick) takes no lock and allocates
//! nothing: the newest sample and the newest force are
//! [`crate::stats::Latest`] cells (the I/O thread's stores and loads never
//! wait: a reader or writer descheduled mid-copy holds one slot, the I/O
//! thread uses another, or keeps the previous force for a tick), the loop statistics are
//! atomic rings ([`crate::stats::Ring`]), moves and scenes reach the I/O
//! thread as requests. An application spinning at millions of calls a
//! second (the SDK's loops do), or descheduled by a loaded host, cannot
//! hold up the I/O thread, which against a free-running device feeds its
//! streaming watchdog. (`crossbeam_utils::AtomicCell`, used before, lets a
//! reader whose optimistic read failed take the cell's write lock: a
//! reader preempted there stalled the I/O thread's next store.)
//!
//! Against a free-running device the I/O thread asks for real-time
//! priority ([`IoPriority`], `SCHED_FIFO` [`IO_PRIORITY_DEFAULT`], or
//! [`IO_PRIORITY_ENV`]); where the system refuses, it runs at normal
//! priority and says so once on stderr ([`Device::io_priority`]).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_core::nalgebra::Vector3;
use delta_proto::haptic::{FLAG_HOMED, FLAG_SATURATED};
use delta_proto::{
    Command, FaultCode, HapticState, Object, ParamId, SceneRefusal, Specs, StateId, Strategy, Telemetry,
};

use crate::error::ApiError;
use crate::stats::{Histogram, Latest, Ring};
use delta_link::{Clocked, LinkError, LinkInfo, TickOut};

/// Generous deadline of the calls that wait for the device (homing takes
/// about 3 s of device time; a loaded machine may run slower than real
/// time).
pub const WAIT: Duration = Duration::from_secs(120);

/// Ticks a commanded move (`move_to`) may last at most after its
/// trajectory ends before it is reported as not arrived.
const SETTLE_TICKS: u64 = 2000;

/// The newest state of the device, with when the host got it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The device's state of its newest tick (base frame, SI).
    pub state: HapticState,
    /// That tick's telemetry.
    pub telemetry: Telemetry,
    /// When the I/O thread published it.
    pub received: Instant,
    /// Device ticks run since the device was opened (a streaming device
    /// may send one sample per several ticks).
    pub ticks: u64,
}

impl Sample {
    /// The device's time of the tick, s.
    pub fn time_s(&self) -> f64 {
        self.state.time_us as f64 * 1e-6
    }

    /// True once the encoders are referenced.
    pub fn is_homed(&self) -> bool {
        self.state.flags & FLAG_HOMED != 0
    }
}

/// The device's condition ([`Device::status`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// State-machine state.
    pub state: StateId,
    /// True once homed.
    pub homed: bool,
    /// The faults latched since the last clear.
    pub faults: Vec<FaultCode>,
    /// The force was limited by the motors in the newest tick.
    pub saturated: bool,
    /// Times the force command went stale.
    pub stale_count: u32,
    /// The generation of the scene the device renders.
    pub scene_generation: u32,
    /// The newest scene the device refused, if any.
    pub scene_refusal: Option<(u32, SceneRefusal)>,
}

/// The round-trip latency host → device → host of the force commands: the
/// time from [`Device::set_force`] until the device's state echoes the
/// command (so it includes waiting for the next tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Latency {
    /// Commands measured.
    pub count: usize,
    /// Median, s.
    pub median_s: f64,
    /// 99th percentile, s.
    pub p99_s: f64,
    /// Largest, s.
    pub max_s: f64,
}

/// What the device renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Motors off (Idle).
    Off,
    /// Host-rendered: gravity compensation plus [`Device::set_force`].
    ForceCommand,
    /// Device-rendered: the scene of [`Device::set_scene`].
    LocalModel,
}

#[derive(Clone, Copy)]
struct Move {
    from: Vector3<f32>,
    to: Vector3<f32>,
    start_tick: u64,
    ticks: u64,
}

/// What the waits need besides the sample (rare events, set under the
/// lock; the I/O thread never takes it on a tick).
struct Inner {
    scene_refusal: Option<(u32, SceneRefusal)>,
    closing: bool,
    stopped: Option<ApiError>,
}

/// The newest force the application set, and when.
#[derive(Debug, Clone, Copy)]
struct ForceSet {
    force_n: [f32; 3],
    at: Instant,
}

struct Shared {
    inner: Mutex<Inner>,
    /// Notified at every published tick (without the lock: a wait that
    /// misses one sees the next) and at the rare events.
    changed: Condvar,
    /// The newest sample (one writer: the I/O thread).
    sample: Latest<Option<Sample>>,
    /// The newest force; `force_calls` counts the `set_force` calls (the
    /// I/O thread sends a force when the count moved).
    force: Latest<Option<ForceSet>>,
    force_calls: AtomicU64,
    /// The I/O thread stopped (the cause is in `inner`).
    stopped: AtomicBool,
    /// The time base of the rings, ns.
    epoch: Instant,
    /// When each tick was published (ns since `epoch`), and the
    /// `set_force` calls so far then.
    published_ns: Ring,
    calls_at_publish: Ring,
    /// Round trips of the newest force commands, ns.
    latencies_ns: Ring,
    /// The round trip of every force command echoed since the open.
    round_trips: Histogram,
    /// Moves asked for ([`Device::move_to`]) and ended (arrived, given up,
    /// replaced or stopped): a move runs while they differ.
    moves_requested: AtomicU64,
    moves_ended: AtomicU64,
    /// What the I/O thread's priority request gave.
    priority: OnceLock<IoPriority>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

enum Request {
    Command(Command, mpsc::Sender<Result<(), ApiError>>),
    Close(mpsc::Sender<Result<(), ApiError>>),
    /// A move and its number (`moves_requested`).
    Move(Move, u64),
    StopMove,
    /// A scene and its generation (the newest wins).
    Scene(u32, Vec<Object<f32>>),
}

fn ns_since(epoch: Instant, t: Instant) -> u64 {
    u64::try_from(t.saturating_duration_since(epoch).as_nanos()).unwrap_or(u64::MAX)
}

/// The environment variable setting the I/O thread's real-time priority
/// (`SCHED_FIFO` 1-99; 0: do not ask).
pub const IO_PRIORITY_ENV: &str = "DELTA_HAPTICS_IO_PRIORITY";

/// The I/O thread's `SCHED_FIFO` priority against a free-running device
/// unless [`IO_PRIORITY_ENV`] says otherwise: above every normal thread,
/// below the kernel's interrupt threads (50).
pub const IO_PRIORITY_DEFAULT: i32 = 40;

/// The scheduling the I/O thread got ([`Device::io_priority`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IoPriority {
    /// `SCHED_FIFO` at this priority.
    RealTime(i32),
    /// Normal scheduling: the request for `SCHED_FIFO` `asked` was refused
    /// with `errno` (`EPERM`: no `CAP_SYS_NICE` and no `RLIMIT_RTPRIO`).
    Refused {
        /// The priority asked for.
        asked: i32,
        /// The error number of the refusal.
        errno: i32,
    },
    /// Normal scheduling, not asked: a lockstep device (the host paces
    /// it; its stalls do not count against a watchdog), or
    /// [`IO_PRIORITY_ENV`] = 0.
    NotRequested,
}

/// Asks for `SCHED_FIFO` at `priority` for the calling thread.
// The one foreign call of the crate.
#[allow(unsafe_code)]
pub fn request_real_time(priority: i32) -> IoPriority {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: a call on the calling thread's own handle with a valid
    // parameter block.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        IoPriority::RealTime(priority)
    } else {
        IoPriority::Refused {
            asked: priority,
            errno: r,
        }
    }
}

/// The priority to ask for: [`IO_PRIORITY_ENV`] (clamped to 0-99) or
/// [`IO_PRIORITY_DEFAULT`].
fn asked_priority() -> i32 {
    std::env::var(IO_PRIORITY_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<i32>().ok())
        .map_or(IO_PRIORITY_DEFAULT, |p| p.clamp(0, 99))
}

/// The I/O thread's priority request, reported once per process when
/// refused.
fn io_priority(paced_by_device: bool) -> IoPriority {
    static REPORTED: std::sync::Once = std::sync::Once::new();
    let asked = asked_priority();
    if !paced_by_device || asked == 0 {
        return IoPriority::NotRequested;
    }
    let p = request_real_time(asked);
    if let IoPriority::Refused { asked, errno } = p {
        REPORTED.call_once(|| {
            eprintln!(
                "delta-api: the I/O thread runs at normal priority: SCHED_FIFO {asked} refused ({}); \
                 a loaded host may stall it past the device's streaming watchdog \
                 (grant CAP_SYS_NICE or an rtprio limit: docs/applications-sdk.md)",
                std::io::Error::from_raw_os_error(errno)
            );
        });
    }
    p
}

/// An open haptic device. See the crate documentation for an example.
pub struct Device {
    shared: Arc<Shared>,
    requests: mpsc::Sender<Request>,
    io: Option<JoinHandle<()>>,
    specs: Specs,
    info: LinkInfo,
    next_generation: u32,
}

impl std::fmt::Debug for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Device")
            .field("link", &self.info.name)
            .field("board", &self.info.board)
            .finish_non_exhaustive()
    }
}

impl Device {
    /// Opens the device named by `spec` (`sim`, `sim:hand`, `qemu`,
    /// `serial:PATH[@BAUD]`): starts the backend, reads the specifications
    /// record and starts the I/O thread. The device is not homed yet
    /// ([`Device::calibrate`]).
    pub fn open(spec: &str) -> Result<Self, ApiError> {
        Self::with_link(crate::open::open(spec)?, true)
    }

    /// Opens the clocked device `backend`; `real_time` paces the ticks at
    /// the device's rate (false: as fast as the device goes, for
    /// benchmarks). A device with a clock of its own
    /// ([`Clocked::paced_by_device`]) is never paced by the host.
    pub fn with_link(mut backend: Clocked, real_time: bool) -> Result<Self, ApiError> {
        let specs = backend.specs()?;
        let info = backend.info();
        let shared = Arc::new(Shared {
            inner: Mutex::new(Inner {
                scene_refusal: None,
                closing: false,
                stopped: None,
            }),
            changed: Condvar::new(),
            sample: Latest::new(None),
            force: Latest::new(None),
            force_calls: AtomicU64::new(0),
            stopped: AtomicBool::new(false),
            epoch: Instant::now(),
            published_ns: Ring::new(),
            calls_at_publish: Ring::new(),
            latencies_ns: Ring::new(),
            round_trips: Histogram::new(),
            moves_requested: AtomicU64::new(0),
            moves_ended: AtomicU64::new(0),
            priority: OnceLock::new(),
        });
        let (tx, rx) = mpsc::channel();
        let period = Duration::from_micros(info.period_us);
        let thread_shared = Arc::clone(&shared);
        let io = std::thread::Builder::new()
            .name("delta-api io".into())
            .spawn(move || io_thread(backend, &thread_shared, &rx, period, real_time))
            .map_err(|e| ApiError::Input(format!("cannot start the I/O thread: {e}")))?;
        let device = Self {
            shared,
            requests: tx,
            io: Some(io),
            specs,
            info,
            next_generation: 1,
        };
        device.wait_for("the first device tick", |_, _| true)?;
        Ok(device)
    }

    /// The specifications record (read at open).
    pub fn specs(&self) -> &Specs {
        &self.specs
    }

    /// The link's name, board and versions.
    pub fn info(&self) -> &LinkInfo {
        &self.info
    }

    /// The scheduling the I/O thread got (real-time against a
    /// free-running device where the system permits it).
    pub fn io_priority(&self) -> IoPriority {
        self.shared
            .priority
            .get()
            .copied()
            .unwrap_or(IoPriority::NotRequested)
    }

    fn request(&self, command: Command) -> Result<(), ApiError> {
        let (tx, rx) = mpsc::channel();
        self.requests
            .send(Request::Command(command, tx))
            .map_err(|_| self.stopped())?;
        match rx.recv_timeout(WAIT) {
            Ok(r) => r,
            Err(mpsc::RecvTimeoutError::Timeout) => Err(ApiError::Timeout {
                what: "acknowledgement of the command",
                waited: WAIT,
            }),
            Err(mpsc::RecvTimeoutError::Disconnected) => Err(self.stopped()),
        }
    }

    fn stopped(&self) -> ApiError {
        match self.shared.lock().stopped.clone() {
            Some(e) => ApiError::Stopped(Box::new(e)),
            None => ApiError::Closed,
        }
    }

    /// Waits (at most [`WAIT`]) until the shared state satisfies `done`
    /// (checked at every published tick); returns the newest sample.
    fn wait_for(
        &self,
        what: &'static str,
        mut done: impl FnMut(&Sample, &Inner) -> bool,
    ) -> Result<Sample, ApiError> {
        let deadline = Instant::now() + WAIT;
        let mut g = self.shared.lock();
        loop {
            if let Some(e) = &g.stopped {
                return Err(ApiError::Stopped(Box::new(e.clone())));
            }
            if g.closing {
                return Err(ApiError::Closed);
            }
            if let Some(s) = self.shared.sample.load() {
                if done(&s, &g) {
                    return Ok(s);
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ApiError::Timeout { what, waited: WAIT });
            }
            g = self
                .shared
                .changed
                .wait_timeout(g, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    /// Calibrates (homes) the device: drives the arms to their stops,
    /// references the encoders, moves to the centre; returns once the
    /// device reports it is homed and Idle. A homed device is left as is.
    pub fn calibrate(&self) -> Result<(), ApiError> {
        if self.sample().is_homed() {
            return Ok(());
        }
        self.request(Command::Home)?;
        let s = self.wait_for("end of homing", |s, _| {
            (s.is_homed() && s.state.state == StateId::Idle) || s.state.state == StateId::Fault
        })?;
        if s.state.state == StateId::Fault {
            return Err(ApiError::Fault {
                during: "homing",
                fault_flags: s.state.fault_flags,
            });
        }
        Ok(())
    }

    /// Selects what the device renders: motors off, the host's forces, or
    /// the scene. Waits for the device's acknowledgement.
    pub fn set_mode(&self, mode: Mode) -> Result<(), ApiError> {
        let s = self.sample();
        let active = s.state.state == StateId::Active;
        if active {
            self.request(Command::Disable)?;
        }
        let strategy = match mode {
            Mode::Off => return Ok(()),
            Mode::ForceCommand => Strategy::ForceCommand,
            Mode::LocalModel => Strategy::LocalModel,
        };
        self.request(Command::SelectStrategy(strategy))?;
        self.request(Command::Enable)?;
        Ok(())
    }

    /// [`Mode::ForceCommand`] on, or [`Mode::Off`].
    pub fn enable_force(&self, on: bool) -> Result<(), ApiError> {
        if on {
            if self.sample().state.state == StateId::Active {
                return Ok(());
            }
            self.set_mode(Mode::ForceCommand)
        } else {
            self.set_mode(Mode::Off)
        }
    }

    /// The current mode (from the newest state: Active in force-command or
    /// local-model, else off).
    pub fn is_active(&self) -> bool {
        self.sample().state.state == StateId::Active
    }

    /// Gravity compensation of the application modes on or off.
    pub fn set_gravity_compensation(&self, on: bool) -> Result<(), ApiError> {
        self.request(Command::SetParameter {
            id: ParamId::GravityCompensation,
            value: if on { 1.0 } else { 0.0 },
        })
    }

    /// Any command (parameters, emergency stop, …), acknowledged.
    pub fn command(&self, command: Command) -> Result<(), ApiError> {
        self.request(command)
    }

    /// The newest sample (before the first tick: the open waits for it).
    pub fn sample(&self) -> Sample {
        // `with_backend` returns only after the first tick.
        self.shared.sample.load().unwrap_or_else(empty_sample)
    }

    /// Platform position (base frame), m, of the newest tick.
    pub fn position(&self) -> [f64; 3] {
        self.sample().state.x_m.map(f64::from)
    }

    /// Platform velocity, m/s, of the newest tick.
    pub fn velocity(&self) -> [f64; 3] {
        self.sample().state.x_dot_m_per_s.map(f64::from)
    }

    /// Force the device rendered in the newest tick (after the motor
    /// limit; gravity compensation not included), N.
    pub fn force(&self) -> [f64; 3] {
        self.sample().state.applied_force_n.map(f64::from)
    }

    /// The force sensor's reading of the newest tick, N.
    pub fn measured_force(&self) -> [f64; 3] {
        self.sample().state.force_n.map(f64::from)
    }

    /// Sets the force (base frame, N) to render from the next tick on;
    /// never waits (the newest value wins). A non-finite force is refused.
    /// Returns true when the newest tick had to limit the force (the
    /// motors cannot give more at this configuration).
    pub fn set_force(&self, force_n: [f64; 3]) -> Result<bool, ApiError> {
        if !force_n.iter().all(|f| f.is_finite()) {
            return Err(ApiError::Input(format!(
                "set_force: non-finite force {force_n:?}"
            )));
        }
        if self.shared.stopped.load(Ordering::Acquire) {
            return Err(self.stopped());
        }
        self.shared.force.store(Some(ForceSet {
            force_n: force_n.map(|f| f as f32),
            at: Instant::now(),
        }));
        self.shared.force_calls.fetch_add(1, Ordering::Release);
        Ok(self
            .shared
            .sample
            .load()
            .is_some_and(|s| s.state.flags & FLAG_SATURATED != 0))
    }

    /// Replaces the scene the device renders in [`Mode::LocalModel`]
    /// (validated here; uploaded by the I/O thread, the newest wins; never
    /// waits). Returns its generation ([`Device::wait_scene`]).
    pub fn set_scene(&mut self, objects: &[Object<f32>]) -> Result<u32, ApiError> {
        let max = usize::from(self.specs.max_scene_objects);
        if objects.len() > max {
            return Err(ApiError::Input(format!(
                "set_scene: {} objects, the device holds at most {max}",
                objects.len()
            )));
        }
        for (i, o) in objects.iter().enumerate() {
            o.validated()
                .map_err(|e| ApiError::Input(format!("set_scene: object {i}: {e}")))?;
        }
        let generation = self.next_generation;
        self.next_generation = self.next_generation.wrapping_add(1).max(1);
        self.requests
            .send(Request::Scene(generation, objects.to_vec()))
            .map_err(|_| self.stopped())?;
        Ok(generation)
    }

    /// Waits until the device renders scene `generation` (or a newer one);
    /// an error if it refused it.
    pub fn wait_scene(&self, generation: u32) -> Result<(), ApiError> {
        let mut refused = None;
        self.wait_for("the scene on the device", |s, g| {
            if let Some((gen, reason)) = g.scene_refusal {
                if gen == generation {
                    refused = Some(reason);
                    return true;
                }
            }
            s.state.scene_generation.wrapping_sub(generation) < 1 << 31
        })?;
        match refused {
            Some(reason) => Err(ApiError::SceneRefused { generation, reason }),
            None => Ok(()),
        }
    }

    /// A smooth (quintic) move of the handle to `x_m` (base frame) over
    /// `duration_s`, rendered as a spring-damper to the moving set point
    /// through the force commands (the device must be in
    /// [`Mode::ForceCommand`]). `wait`: return once the handle is within
    /// 2 mm of the target and slow.
    pub fn move_to(&self, x_m: [f64; 3], duration_s: f64, wait: bool) -> Result<(), ApiError> {
        if !(x_m.iter().all(|v| v.is_finite()) && duration_s.is_finite() && duration_s > 0.0) {
            return Err(ApiError::Input(format!(
                "move_to: target {x_m:?} and duration {duration_s} s must be finite (duration > 0)"
            )));
        }
        let to = Vector3::from(x_m.map(|v| v as f32));
        let centre = Vector3::from(self.specs.workspace_centre_m);
        if (to - centre).norm() > self.specs.workspace_radius_m {
            return Err(ApiError::Input(format!(
                "move_to: {x_m:?} is outside the workspace ({:.1} mm about the centre)",
                self.specs.workspace_radius_m * 1e3
            )));
        }
        if self.sample().state.state != StateId::Active {
            self.enable_force(true)?;
        }
        let s = self.sample();
        let ticks = ((duration_s * 1e6) / self.info.period_us as f64).ceil() as u64;
        let id = self.shared.moves_requested.fetch_add(1, Ordering::AcqRel) + 1;
        let m = Move {
            from: Vector3::from(s.state.x_m),
            to,
            start_tick: s.ticks,
            ticks: ticks.max(1),
        };
        self.requests
            .send(Request::Move(m, id))
            .map_err(|_| self.stopped())?;
        if wait {
            let ended = &self.shared.moves_ended;
            let s = self.wait_for("end of the move", |_, _| ended.load(Ordering::Acquire) >= id)?;
            if (Vector3::from(s.state.x_m) - to).norm() > 2e-3 {
                return Err(ApiError::Timeout {
                    what: "arrival at the move's target",
                    waited: WAIT,
                });
            }
        }
        Ok(())
    }

    /// Waits for the device's next tick and returns its sample (at most
    /// [`WAIT`]).
    pub fn wait_tick(&self) -> Result<Sample, ApiError> {
        let seen = self.sample().ticks;
        self.wait_for("the next device tick", |s, _| s.ticks != seen)
    }

    /// True while a [`Device::move_to`] runs.
    pub fn is_moving(&self) -> bool {
        self.shared.moves_ended.load(Ordering::Acquire) < self.shared.moves_requested.load(Ordering::Acquire)
    }

    /// Stops a move (the force goes back to [`Device::set_force`]'s).
    pub fn stop_move(&self) {
        let asked = self.shared.moves_requested.load(Ordering::Acquire);
        let _ = self.requests.send(Request::StopMove);
        self.shared.moves_ended.fetch_max(asked, Ordering::AcqRel);
    }

    /// State, homing, faults, saturation, staleness, scene.
    pub fn status(&self) -> Status {
        let g = self.shared.lock();
        let s = self.sample().state;
        Status {
            state: s.state,
            homed: s.flags & FLAG_HOMED != 0,
            faults: FaultCode::from_flags(s.fault_flags).collect(),
            saturated: s.flags & FLAG_SATURATED != 0,
            stale_count: s.stale_count,
            scene_generation: s.scene_generation,
            scene_refusal: g.scene_refusal,
        }
    }

    /// Clears a latched fault (refused while its cause persists).
    pub fn clear_fault(&self) -> Result<(), ApiError> {
        self.request(Command::ClearFault)
    }

    /// Rate of the device's ticks as the host receives them, Hz (over the
    /// last 1024 ticks).
    pub fn loop_frequency_hz(&self) -> f64 {
        let t = self.shared.published_ns.to_vec();
        match (t.first(), t.last()) {
            (Some(&a), Some(&b)) if t.len() > 1 && b > a => (t.len() - 1) as f64 / ((b - a) as f64 * 1e-9),
            _ => 0.0,
        }
    }

    /// Rate of the application's [`Device::set_force`] calls, Hz (over the
    /// last 1024 device samples).
    pub fn com_frequency_hz(&self) -> f64 {
        // The two rings are pushed together; their newest entries pair up.
        let (t, n) = (
            self.shared.published_ns.to_vec(),
            self.shared.calls_at_publish.to_vec(),
        );
        let k = t.len().min(n.len());
        let (t, n) = (&t[t.len() - k..], &n[n.len() - k..]);
        match (t.first(), t.last(), n.first(), n.last()) {
            (Some(&t0), Some(&t1), Some(&n0), Some(&n1)) if t1 > t0 && n1 >= n0 => {
                (n1 - n0) as f64 / ((t1 - t0) as f64 * 1e-9)
            }
            _ => 0.0,
        }
    }

    /// The round-trip latency of the last (up to 1024) force commands.
    pub fn latency(&self) -> Option<Latency> {
        let mut v = self.shared.latencies_ns.to_vec();
        if v.is_empty() {
            return None;
        }
        v.sort_unstable();
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize] as f64 * 1e-9;
        Some(Latency {
            count: v.len(),
            median_s: at(0.5),
            p99_s: at(0.99),
            max_s: at(1.0),
        })
    }

    /// The round trip of every force command echoed since the open
    /// (quantiles to the 50 µs of [`crate::stats::BUCKET_US`]).
    pub fn latency_since_open(&self) -> Option<Latency> {
        let h = &self.shared.round_trips;
        Some(Latency {
            count: usize::try_from(h.count()).unwrap_or(usize::MAX),
            median_s: h.quantile(0.5)?.as_secs_f64(),
            p99_s: h.quantile(0.99)?.as_secs_f64(),
            max_s: h.max().as_secs_f64(),
        })
    }

    /// Motors off, session ended, I/O thread joined. Also on drop.
    pub fn close(mut self) -> Result<(), ApiError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<(), ApiError> {
        let Some(io) = self.io.take() else {
            return Ok(());
        };
        let (tx, rx) = mpsc::channel();
        let sent = self.requests.send(Request::Close(tx)).is_ok();
        let result = if sent {
            rx.recv_timeout(WAIT).unwrap_or(Err(ApiError::Timeout {
                what: "end of the session",
                waited: WAIT,
            }))
        } else {
            Ok(())
        };
        self.shared.lock().closing = true;
        self.shared.changed.notify_all();
        let _ = io.join();
        result
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}

/// A sample of a device that has not ticked (never returned once open).
fn empty_sample() -> Sample {
    Sample {
        state: HapticState::BOOT,
        telemetry: Telemetry::BOOT,
        received: Instant::now(),
        ticks: 0,
    }
}

/// The move's force: a spring-damper to the quintic set point, N.
fn move_force(m: &Move, tick: u64, s: &HapticState, period_s: f32) -> ([f32; 3], bool) {
    const K_N_PER_M: f32 = 300.0;
    const B_N_S_PER_M: f32 = 15.0;
    let k = tick.saturating_sub(m.start_tick);
    let tau = (k as f32 / m.ticks as f32).min(1.0);
    let s5 = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / (m.ticks as f32 * period_s);
    let xd = m.from + (m.to - m.from) * s5;
    let vd = (m.to - m.from) * ds;
    let x = Vector3::from(s.x_m);
    let v = Vector3::from(s.x_dot_m_per_s);
    let f = (xd - x) * K_N_PER_M + (vd - v) * B_N_S_PER_M;
    let arrived = tau >= 1.0 && (x - m.to).norm() < 1e-3 && v.norm() < 5e-3;
    let given_up = k > m.ticks + SETTLE_TICKS;
    ([f.x, f.y, f.z], arrived || given_up)
}

fn io_thread(
    mut backend: Clocked,
    shared: &Shared,
    requests: &mpsc::Receiver<Request>,
    period: Duration,
    real_time: bool,
) {
    let paced_by_device = backend.paced_by_device();
    let _ = shared.priority.set(io_priority(paced_by_device));
    let mut seq: u32 = 0;
    let mut sent: VecDeque<(u32, Instant)> = VecDeque::with_capacity(64);
    let mut last_echo = 0u32;
    let mut ticks: u64 = 0;
    let mut force_calls_sent = 0u64;
    let mut moving: Option<(Move, u64)> = None;
    let mut scene: Option<(u32, Vec<Object<f32>>)> = None;
    let mut last_state: Option<HapticState> = None;
    let mut next = Instant::now();
    let period_s = period.as_secs_f32();
    let outcome: Result<(), ApiError> = (|| loop {
        // Requests between two ticks (never waits: an empty channel is a
        // load of an atomic).
        while let Ok(req) = requests.try_recv() {
            match req {
                Request::Command(c, reply) => {
                    let _ = reply.send(backend.command(c).map_err(ApiError::from));
                }
                Request::Move(m, id) => {
                    if let Some((_, old)) = moving.replace((m, id)) {
                        shared.moves_ended.fetch_max(old, Ordering::AcqRel);
                    }
                }
                Request::StopMove => moving = None,
                Request::Scene(gen, objects) => scene = Some((gen, objects)),
                Request::Close(reply) => {
                    let r = backend
                        .command(Command::Disable)
                        .or_else(|e| match e {
                            // Disable outside Active/Idle (homing, fault): nothing to switch off.
                            LinkError::Refused { .. } => Ok(()),
                            other => Err(other),
                        })
                        .and_then(|()| backend.finish())
                        .map_err(ApiError::from);
                    let _ = reply.send(r);
                    return Ok(());
                }
            }
        }
        // The move's force, or the newest force the application set.
        let mut force = None;
        if let Some((m, id)) = moving {
            if let Some(s) = last_state {
                let (f, done) = move_force(&m, ticks, &s, period_s);
                force = Some((f, Instant::now()));
                if done {
                    moving = None;
                    shared.moves_ended.fetch_max(id, Ordering::AcqRel);
                }
            }
        } else {
            let calls = shared.force_calls.load(Ordering::Acquire);
            if calls != force_calls_sent {
                // A store in progress: this tick keeps the previous force
                // (the count stays, so the next tick sends it).
                if let Some(f) = shared.force.try_load() {
                    force_calls_sent = calls;
                    force = f.map(|f| (f.force_n, f.at));
                }
            }
        }
        if let Some((f, set_at)) = force {
            seq = seq.wrapping_add(1).max(1);
            backend.force_command(seq, f)?;
            if sent.len() == 64 {
                sent.pop_front();
            }
            sent.push_back((seq, set_at));
        }
        if let Some((gen, objects)) = scene.take() {
            if let Err(reason) = backend.upload_scene(gen, &objects)? {
                shared.lock().scene_refusal = Some((gen, reason));
            }
        }
        let TickOut {
            state,
            telemetry,
            advanced_ticks,
        } = backend.tick()?;
        ticks += advanced_ticks;
        let now = Instant::now();
        if state.command_seq != last_echo {
            last_echo = state.command_seq;
            while let Some(&(s, t)) = sent.front() {
                if s.wrapping_sub(state.command_seq) < 1 << 31 && s != state.command_seq {
                    break;
                }
                sent.pop_front();
                if s == state.command_seq {
                    let d = now - t;
                    shared
                        .latencies_ns
                        .push(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
                    shared.round_trips.record(d);
                }
            }
        }
        last_state = Some(state);
        // Every slot held by readers (four application threads
        // descheduled mid-copy): this tick is not published, the next is.
        let _ = shared.sample.try_store(Some(Sample {
            state,
            telemetry,
            received: now,
            ticks,
        }));
        shared.published_ns.push(ns_since(shared.epoch, now));
        shared
            .calls_at_publish
            .push(shared.force_calls.load(Ordering::Acquire));
        shared.changed.notify_all();
        if real_time && !paced_by_device {
            next += period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else if now - next > Duration::from_millis(50) {
                // Far behind (a loaded machine): do not burst to catch up.
                next = now;
            }
        }
    })();
    if let Err(e) = outcome {
        shared.lock().stopped = Some(e);
        shared.stopped.store(true, Ordering::Release);
        shared.changed.notify_all();
    }
}
