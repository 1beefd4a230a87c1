//! [`Device`]: the application's handle on the haptic device. A background
//! I/O thread ticks the backend in real time (1 kHz), sends the newest
//! force, publishes the newest state; the calls only read or write that
//! shared state (cheap, never waiting for the link), except the commands,
//! which wait for the device's acknowledgement.
//!
//! The hot calls (`sample`, `position`, `velocity`, `force`,
//! `set_force`, …) take no lock the I/O thread takes: the newest sample and
//! the newest force are sequence-locked cells (`crossbeam_utils::AtomicCell`:
//! a read never blocks the writer). An application spinning on them at
//! millions of calls a second (the SDK's loops do) cannot starve the I/O
//! thread of a mutex, which against a free-running device would starve its
//! link watchdog.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_utils::atomic::AtomicCell;
use delta_core::nalgebra::Vector3;
use delta_proto::haptic::{FLAG_HOMED, FLAG_SATURATED};
use delta_proto::{
    Command, FaultCode, HapticState, Object, ParamId, SceneRefusal, Specs, StateId, Strategy, Telemetry,
};

use crate::error::ApiError;
use crate::stats::Histogram;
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

struct Move {
    from: Vector3<f32>,
    to: Vector3<f32>,
    start_tick: u64,
    ticks: u64,
}

struct Inner {
    /// (when, `set_force` calls so far) at each published tick.
    force_calls: VecDeque<(Instant, u64)>,
    published: VecDeque<Instant>,
    latencies: VecDeque<Duration>,
    moving: Option<Move>,
    scene: Option<(u32, Vec<Object<f32>>)>,
    scene_refusal: Option<(u32, SceneRefusal)>,
    closing: bool,
    stopped: Option<ApiError>,
}

/// The newest force the application set, and when.
#[derive(Clone, Copy)]
struct ForceSet {
    force_n: [f32; 3],
    at: Instant,
}

struct Shared {
    inner: Mutex<Inner>,
    changed: Condvar,
    /// The newest sample (stored while `inner` is locked, so the waits
    /// on `changed` see it).
    sample: AtomicCell<Option<Sample>>,
    /// The newest force; `force_calls` counts the `set_force` calls (the
    /// I/O thread sends a force when the count moved).
    force: AtomicCell<Option<ForceSet>>,
    force_calls: AtomicU64,
    /// The I/O thread stopped (the cause is in `inner`).
    stopped: AtomicBool,
    /// The round trip of every force command echoed since the open.
    round_trips: Histogram,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

enum Request {
    Command(Command, mpsc::Sender<Result<(), ApiError>>),
    Close(mpsc::Sender<Result<(), ApiError>>),
}

const RING: usize = 1024;

fn push_ring<T>(q: &mut VecDeque<T>, v: T) {
    if q.len() == RING {
        q.pop_front();
    }
    q.push_back(v);
}

fn rate_hz(q: &VecDeque<Instant>) -> f64 {
    match (q.front(), q.back()) {
        (Some(a), Some(b)) if q.len() > 1 && *b > *a => (q.len() - 1) as f64 / (*b - *a).as_secs_f64(),
        _ => 0.0,
    }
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
                force_calls: VecDeque::with_capacity(RING),
                published: VecDeque::with_capacity(RING),
                latencies: VecDeque::with_capacity(RING),
                moving: None,
                scene: None,
                scene_refusal: None,
                closing: false,
                stopped: None,
            }),
            changed: Condvar::new(),
            sample: AtomicCell::new(None),
            force: AtomicCell::new(None),
            force_calls: AtomicU64::new(0),
            stopped: AtomicBool::new(false),
            round_trips: Histogram::new(),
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
        self.shared.lock().scene = Some((generation, objects.to_vec()));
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
        self.shared.lock().moving = Some(Move {
            from: Vector3::from(s.state.x_m),
            to,
            start_tick: s.ticks,
            ticks: ticks.max(1),
        });
        if wait {
            let s = self.wait_for("end of the move", |_, g| g.moving.is_none())?;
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
        self.shared.lock().moving.is_some()
    }

    /// Stops a move (the force goes back to [`Device::set_force`]'s).
    pub fn stop_move(&self) {
        self.shared.lock().moving = None;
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
        rate_hz(&self.shared.lock().published)
    }

    /// Rate of the application's [`Device::set_force`] calls, Hz (over the
    /// last 1024 device samples).
    pub fn com_frequency_hz(&self) -> f64 {
        let g = self.shared.lock();
        match (g.force_calls.front(), g.force_calls.back()) {
            (Some(&(t0, n0)), Some(&(t1, n1))) if t1 > t0 => (n1 - n0) as f64 / (t1 - t0).as_secs_f64(),
            _ => 0.0,
        }
    }

    /// The round-trip latency of the last (up to 1024) force commands.
    pub fn latency(&self) -> Option<Latency> {
        let mut v: Vec<Duration> = self.shared.lock().latencies.iter().copied().collect();
        if v.is_empty() {
            return None;
        }
        v.sort_unstable();
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize].as_secs_f64();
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
    let mut seq: u32 = 0;
    let mut sent: VecDeque<(u32, Instant)> = VecDeque::with_capacity(64);
    let mut last_echo = 0u32;
    let mut ticks: u64 = 0;
    let mut uploaded: u32 = 0;
    let mut force_calls_sent = 0u64;
    let paced_by_device = backend.paced_by_device();
    let mut next = Instant::now();
    let period_s = period.as_secs_f32();
    let outcome: Result<(), ApiError> = (|| loop {
        // Commands between two ticks.
        while let Ok(req) = requests.try_recv() {
            match req {
                Request::Command(c, reply) => {
                    let _ = reply.send(backend.command(c).map_err(ApiError::from));
                }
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
        // The newest force (or the move's) and the newest scene.
        let (force, scene) = {
            let mut g = shared.lock();
            let last = shared.sample.load().map(|s| s.state);
            // (force, when the application set it).
            let mut force = None;
            if let (Some(m), Some(s)) = (&g.moving, last) {
                let (f, done) = move_force(m, ticks, &s, period_s);
                force = Some((f, Instant::now()));
                if done {
                    g.moving = None;
                }
            } else {
                let calls = shared.force_calls.load(Ordering::Acquire);
                if calls != force_calls_sent {
                    force_calls_sent = calls;
                    force = shared.force.load().map(|f| (f.force_n, f.at));
                }
            }
            let scene = match &g.scene {
                Some((gen, objects)) if *gen != uploaded => Some((*gen, objects.clone())),
                _ => None,
            };
            (force, scene)
        };
        if let Some((f, set_at)) = force {
            seq = seq.wrapping_add(1).max(1);
            backend.force_command(seq, f)?;
            if sent.len() == 64 {
                sent.pop_front();
            }
            sent.push_back((seq, set_at));
        }
        if let Some((gen, objects)) = scene {
            uploaded = gen;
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
        {
            let mut g = shared.lock();
            if state.command_seq != last_echo {
                last_echo = state.command_seq;
                while let Some(&(s, t)) = sent.front() {
                    if s.wrapping_sub(state.command_seq) < 1 << 31 && s != state.command_seq {
                        break;
                    }
                    sent.pop_front();
                    if s == state.command_seq {
                        push_ring(&mut g.latencies, now - t);
                        shared.round_trips.record(now - t);
                    }
                }
            }
            let sample = Some(Sample {
                state,
                telemetry,
                received: now,
                ticks,
            });
            shared.sample.store(sample);
            push_ring(&mut g.published, now);
            let calls = shared.force_calls.load(Ordering::Acquire);
            push_ring(&mut g.force_calls, (now, calls));
        }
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
