//! Fault injection (`host-sim run --faults SPEC`); the fault matrix of
//! `host-sim faults` is [`crate::fault_matrix`].
//!
//! A SPEC is a comma-separated list of faults, each
//! `KIND[:INDEX][=VALUE][@START_S[+DURATION_S]]`: INDEX picks the joint
//! (encoders, motors) or the axis (force sensor), 0-2, default 0; times are
//! seconds from the activation (t = 0 of the recorded run). Defaults, when
//! left out, are in [`DEFAULTS`] and [`Kind::default_window`].
//!
//! | kind | VALUE (default) | what happens |
//! |---|---|---|
//! | `loss` | probability (0.02) | each frame, either direction, is lost |
//! | `corrupt` | probability per byte (0.001) | a byte, either direction, is flipped |
//! | `duplicate` | probability (0.02) | a host → device frame is sent twice |
//! | `reorder` | probability (0.02) | a host → device frame is sent after the next one |
//! | `command-lost` | command name (`enable`) | the first transmission of that command is lost |
//! | `stall` | ms (50) | the host sends nothing; the plant runs on |
//! | `latency` | ms (2) | the plant receives each drive that much later |
//! | `jitter` | ms (2) | a further uniform 0..VALUE ms of delay per drive |
//! | `encoder-glitch` | counts (1000) | one encoder reads VALUE more for one tick |
//! | `encoder-jump` | counts (150) | one encoder loses VALUE counts for good |
//! | `encoder-stuck` | - | one encoder keeps its reading |
//! | `force-spike` | N (the ADC's full scale) | one axis reads VALUE for one tick |
//! | `force-offset` | N (2) | one axis reads VALUE more |
//! | `force-saturation` | - | one axis reads its full scale |
//! | `force-noise` | N standard deviation (3) | one axis gets Gaussian noise |
//! | `motor-disconnected` | - | one winding open: no current, no torque, no back-EMF damping |
//! | `supply-sag` | fraction of the supply (0.5) | the drive's supply drops |
//! | `board-panic` | - | the board's control tick faults (HardFault): outputs off, reset (`--link vboard` only) |
//! | `board-hang` | - | the board's control tick never returns: stall monitor, IWDG reset (`--link vboard` only) |
//! | `break-input` | - | the board's TIM1 break input held active (`--link vboard` only) |
//!
//! The link faults (`loss` … `stall`) need a byte link: an in-process run
//! with any fault uses the device's own protocol session in this process
//! ([`delta_link::loopback`]), the code the QEMU firmware runs. In a
//! lockstep run a lost or corrupted frame is retransmitted before the plant
//! moves on, so those faults cost time and retransmissions, not drive;
//! latency, jitter and stalls act on the plant's time. With `stall` the host
//! turns the device's link watchdog on (10 ms) before enabling.
//!
//! With faults, the host recovers from a device fault as a user would:
//! once every injected fault is over it sends `ClearFault` (again every
//! 50 ms while the device refuses because the cause persists); a device
//! that lost its encoders' reference (an encoder jump) goes to Boot and is
//! homed again; at Idle the host selects the strategy and enables it, at
//! most [`MAX_RECOVERIES`] times. The scenario's user lets go of the handle
//! while the device re-homes (and pushes on, following the script's clock,
//! once it is enabled again); during the fault itself the user keeps
//! pushing.

use std::collections::VecDeque;
use std::fmt;
use std::str::FromStr;

use delta_proto::{Actuation, Command, DeviceSpec, SensorFrame};
use delta_sim::{NoiseSource, PlantFaults};

/// Recovery attempts after device faults in one run.
pub const MAX_RECOVERIES: u32 = 3;

/// Wait before a refused `ClearFault` of a recovery is sent again, s.
pub const CLEAR_RETRY_S: f64 = 0.05;

/// When events start when `@START_S` is left out, s after activation.
pub const DEFAULT_START_S: f64 = 0.6;

/// The link watchdog timeout the host sets for runs with a `stall`, ms.
pub const STALL_WATCHDOG_MS: f32 = 10.0;

/// What a fault does (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// `loss=P`.
    Loss(f64),
    /// `corrupt=P`.
    Corrupt(f64),
    /// `duplicate=P`.
    Duplicate(f64),
    /// `reorder=P`.
    Reorder(f64),
    /// `command-lost=NAME`.
    CommandLost(&'static str),
    /// `stall=MS`.
    Stall(f64),
    /// `latency=MS`.
    Latency(f64),
    /// `jitter=MS`.
    Jitter(f64),
    /// `encoder-glitch=COUNTS`.
    EncoderGlitch(i32),
    /// `encoder-jump=COUNTS`.
    EncoderJump(i32),
    /// `encoder-stuck`.
    EncoderStuck,
    /// `force-spike=N`; `None`: the ADC's full scale.
    ForceSpike(Option<f64>),
    /// `force-offset=N`.
    ForceOffset(f64),
    /// `force-saturation`.
    ForceSaturation,
    /// `force-noise=N`.
    ForceNoise(f64),
    /// `motor-disconnected`.
    MotorDisconnected,
    /// `supply-sag=FRACTION`.
    SupplySag(f64),
    /// `board-panic`.
    BoardPanic,
    /// `board-hang`.
    BoardHang,
    /// `break-input`.
    BreakInput,
}

/// Every kind with its default value, in the order of the matrix.
pub const DEFAULTS: [Kind; 20] = [
    Kind::Loss(0.02),
    Kind::Corrupt(0.001),
    Kind::Duplicate(0.02),
    Kind::Reorder(0.02),
    Kind::CommandLost("enable"),
    Kind::Stall(50.0),
    Kind::Latency(2.0),
    Kind::Jitter(2.0),
    Kind::EncoderGlitch(1000),
    Kind::EncoderJump(150),
    Kind::EncoderStuck,
    Kind::ForceSpike(None),
    Kind::ForceOffset(2.0),
    Kind::ForceSaturation,
    Kind::ForceNoise(3.0),
    Kind::MotorDisconnected,
    Kind::SupplySag(0.5),
    Kind::BoardPanic,
    Kind::BoardHang,
    Kind::BreakInput,
];

/// The commands `command-lost` can name.
const COMMANDS: [Command; 4] = [
    Command::Home,
    Command::Enable,
    Command::SelectStrategy(delta_core::control::Strategy::Impedance),
    Command::SetParameter {
        id: delta_proto::ParamId::LinkWatchdog,
        value: 0.0,
    },
];

/// When a fault acts, s from activation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Window {
    /// From `start_s` to the end of the run.
    From(f64),
    /// `[start_s, start_s + duration_s)`.
    For(f64, f64),
    /// The one control tick that starts at or after `start_s`.
    Tick(f64),
}

impl Window {
    pub(crate) fn start_s(self) -> f64 {
        match self {
            Self::From(s) | Self::For(s, _) | Self::Tick(s) => s,
        }
    }

    /// The end, s (`None`: the end of the run); a tick window ends one
    /// period after its start.
    fn end_s(self, period_s: f64) -> Option<f64> {
        match self {
            Self::From(_) => None,
            Self::For(s, d) => Some(s + d),
            Self::Tick(s) => Some(s + period_s),
        }
    }

    fn contains(self, t_s: f64, period_s: f64) -> bool {
        // Half a period of slack: t_s is k × period in floating point.
        let eps = 0.5 * period_s;
        t_s >= self.start_s() - eps && self.end_s(period_s).map_or(true, |e| t_s < e - eps)
    }
}

impl Kind {
    /// The kind's name in SPEC.
    pub fn name(self) -> &'static str {
        match self {
            Self::Loss(_) => "loss",
            Self::Corrupt(_) => "corrupt",
            Self::Duplicate(_) => "duplicate",
            Self::Reorder(_) => "reorder",
            Self::CommandLost(_) => "command-lost",
            Self::Stall(_) => "stall",
            Self::Latency(_) => "latency",
            Self::Jitter(_) => "jitter",
            Self::EncoderGlitch(_) => "encoder-glitch",
            Self::EncoderJump(_) => "encoder-jump",
            Self::EncoderStuck => "encoder-stuck",
            Self::ForceSpike(_) => "force-spike",
            Self::ForceOffset(_) => "force-offset",
            Self::ForceSaturation => "force-saturation",
            Self::ForceNoise(_) => "force-noise",
            Self::MotorDisconnected => "motor-disconnected",
            Self::SupplySag(_) => "supply-sag",
            Self::BoardPanic => "board-panic",
            Self::BoardHang => "board-hang",
            Self::BreakInput => "break-input",
        }
    }

    /// True for the faults of the link (they need a byte link).
    pub fn is_link(self) -> bool {
        matches!(
            self,
            Self::Loss(_)
                | Self::Corrupt(_)
                | Self::Duplicate(_)
                | Self::Reorder(_)
                | Self::CommandLost(_)
                | Self::Stall(_)
                | Self::Latency(_)
                | Self::Jitter(_)
        )
    }

    /// True for the faults of the board itself (injected into the
    /// lockstep virtual board, `DeviceLink::inject_board`).
    pub fn is_board(self) -> bool {
        matches!(self, Self::BoardPanic | Self::BoardHang | Self::BreakInput)
    }

    /// The kind `name` with its default value ([`DEFAULTS`]).
    pub fn default_value(name: &str) -> Option<Self> {
        DEFAULTS.into_iter().find(|k| k.name() == name)
    }

    /// When the kind acts if `@…` is left out: rates, latency and jitter
    /// over the whole run; glitches, spikes and stalls once at
    /// [`DEFAULT_START_S`]; a jump from then on; the rest for 0.3 s
    /// (noise bursts 0.1 s) from then.
    pub fn default_window(self) -> Window {
        match self {
            Self::Loss(_)
            | Self::Corrupt(_)
            | Self::Duplicate(_)
            | Self::Reorder(_)
            | Self::CommandLost(_)
            | Self::Latency(_)
            | Self::Jitter(_) => Window::From(0.0),
            Self::Stall(_)
            | Self::EncoderGlitch(_)
            | Self::ForceSpike(_)
            | Self::BoardPanic
            | Self::BoardHang => Window::Tick(DEFAULT_START_S),
            Self::EncoderJump(_) => Window::From(DEFAULT_START_S),
            Self::ForceNoise(_) => Window::For(DEFAULT_START_S, 0.1),
            _ => Window::For(DEFAULT_START_S, 0.3),
        }
    }

    fn with_value(self, v: &str) -> Result<Self, String> {
        let num = |what: &str| -> Result<f64, String> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{}: VALUE must be {what}, got '{v}'", self.name()))
        };
        let prob = || -> Result<f64, String> {
            let p = num("a probability")?;
            if (0.0..1.0).contains(&p) {
                Ok(p)
            } else {
                Err(format!(
                    "{}: the probability must be in [0, 1), got {p}",
                    self.name()
                ))
            }
        };
        let ms = || -> Result<f64, String> {
            let m = num("milliseconds")?;
            if (0.0..=10_000.0).contains(&m) {
                Ok(m)
            } else {
                Err(format!("{}: must be in [0, 10000] ms, got {m}", self.name()))
            }
        };
        let counts = || -> Result<i32, String> {
            v.parse::<i32>()
                .ok()
                .filter(|c| *c != 0 && c.unsigned_abs() <= 1 << 24)
                .ok_or_else(|| {
                    format!(
                        "{}: VALUE must be a non-zero count within ±2^24, got '{v}'",
                        self.name()
                    )
                })
        };
        let newtons = || -> Result<f64, String> {
            let f = num("newtons")?;
            if f.abs() <= 1000.0 {
                Ok(f)
            } else {
                Err(format!("{}: must be within ±1000 N, got {f}", self.name()))
            }
        };
        Ok(match self {
            Self::Loss(_) => Self::Loss(prob()?),
            Self::Corrupt(_) => Self::Corrupt(prob()?),
            Self::Duplicate(_) => Self::Duplicate(prob()?),
            Self::Reorder(_) => Self::Reorder(prob()?),
            Self::CommandLost(_) => Self::CommandLost(
                COMMANDS
                    .iter()
                    .map(Command::name)
                    .find(|n| *n == v)
                    .ok_or_else(|| {
                        let names: Vec<&str> = COMMANDS.iter().map(Command::name).collect();
                        format!(
                            "command-lost: unknown command '{v}' (one of {})",
                            names.join(", ")
                        )
                    })?,
            ),
            Self::Stall(_) => Self::Stall(ms()?),
            Self::Latency(_) => Self::Latency(ms()?),
            Self::Jitter(_) => Self::Jitter(ms()?),
            Self::EncoderGlitch(_) => Self::EncoderGlitch(counts()?),
            Self::EncoderJump(_) => Self::EncoderJump(counts()?),
            Self::ForceSpike(_) => Self::ForceSpike(Some(newtons()?)),
            Self::ForceOffset(_) => Self::ForceOffset(newtons()?),
            Self::ForceNoise(_) => {
                let s = newtons()?;
                if s < 0.0 {
                    return Err(format!(
                        "force-noise: the deviation must not be negative, got {s}"
                    ));
                }
                Self::ForceNoise(s)
            }
            Self::SupplySag(_) => {
                let f = num("a fraction of the supply")?;
                if !(0.0..=1.0).contains(&f) {
                    return Err(format!("supply-sag: the fraction must be in [0, 1], got {f}"));
                }
                Self::SupplySag(f)
            }
            Self::EncoderStuck
            | Self::ForceSaturation
            | Self::MotorDisconnected
            | Self::BoardPanic
            | Self::BoardHang
            | Self::BreakInput => return Err(format!("{} takes no VALUE, got '{v}'", self.name())),
        })
    }

    fn value_text(self) -> Option<String> {
        match self {
            Self::Loss(p) | Self::Corrupt(p) | Self::Duplicate(p) | Self::Reorder(p) => Some(format!("{p}")),
            Self::CommandLost(n) => Some(n.into()),
            Self::Stall(m) | Self::Latency(m) | Self::Jitter(m) => Some(format!("{m}")),
            Self::EncoderGlitch(c) | Self::EncoderJump(c) => Some(format!("{c}")),
            Self::ForceSpike(f) => f.map(|f| format!("{f}")),
            Self::ForceOffset(f) | Self::ForceNoise(f) | Self::SupplySag(f) => Some(format!("{f}")),
            Self::EncoderStuck
            | Self::ForceSaturation
            | Self::MotorDisconnected
            | Self::BoardPanic
            | Self::BoardHang
            | Self::BreakInput => None,
        }
    }
}

/// One fault of a SPEC: what, where (joint or axis) and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledFault {
    /// What.
    pub kind: Kind,
    /// Joint or axis, 0-2.
    pub index: usize,
    /// When.
    pub window: Window,
}

impl ScheduledFault {
    /// True at `t_s` (s after activation; `None`: before it) with control
    /// period `period_s`.
    fn in_effect(&self, t_s: Option<f64>, period_s: f64) -> bool {
        t_s.is_some_and(|t| self.window.contains(t, period_s))
    }
}

impl fmt::Display for ScheduledFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.kind.name())?;
        if self.index != 0 {
            write!(f, ":{}", self.index)?;
        }
        if let Some(v) = self.kind.value_text() {
            write!(f, "={v}")?;
        }
        match self.window {
            Window::From(s) | Window::Tick(s) => write!(f, "@{s}"),
            Window::For(s, d) => write!(f, "@{s}+{d}"),
        }
    }
}

impl FromStr for ScheduledFault {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (head, when) = match text.split_once('@') {
            Some((h, w)) => (h, Some(w)),
            None => (text, None),
        };
        let (head, value) = match head.split_once('=') {
            Some((h, v)) => (h, Some(v)),
            None => (head, None),
        };
        let (name, index) = match head.split_once(':') {
            Some((n, i)) => (
                n,
                i.parse::<usize>()
                    .ok()
                    .filter(|i| *i < 3)
                    .ok_or_else(|| format!("{n}: INDEX must be 0, 1 or 2, got '{i}'"))?,
            ),
            None => (head, 0),
        };
        let mut kind = Kind::default_value(name).ok_or_else(|| {
            let names: Vec<&str> = DEFAULTS.iter().map(|k| k.name()).collect();
            format!("unknown fault '{name}' (one of {})", names.join(", "))
        })?;
        if let Some(v) = value {
            kind = kind.with_value(v)?;
        }
        let default = kind.default_window();
        let window = match when {
            None => default,
            Some(w) => {
                let time = |s: &str, what: &str| -> Result<f64, String> {
                    s.parse::<f64>()
                        .ok()
                        .filter(|t| t.is_finite() && *t >= 0.0)
                        .ok_or_else(|| format!("{name}: {what} must be seconds ≥ 0, got '{s}'"))
                };
                let (start, duration) = match w.split_once('+') {
                    Some((s, d)) => (time(s, "START_S")?, Some(time(d, "DURATION_S")?)),
                    None => (time(w, "START_S")?, None),
                };
                match (default, duration) {
                    (Window::Tick(_), Some(_)) => {
                        return Err(format!("{name} lasts one tick: no +DURATION_S"));
                    }
                    (Window::Tick(_), None) => Window::Tick(start),
                    (_, Some(d)) if d > 0.0 => Window::For(start, d),
                    (_, Some(_)) => return Err(format!("{name}: DURATION_S must be positive")),
                    (Window::For(_, d), None) => Window::For(start, d),
                    (Window::From(_), None) => Window::From(start),
                }
            }
        };
        Ok(Self { kind, index, window })
    }
}

/// The faults of a run (`--faults`); empty: none.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultSpec {
    /// The faults, in SPEC order.
    pub faults: Vec<ScheduledFault>,
}

impl FromStr for FaultSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let faults = text
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(ScheduledFault::from_str)
            .collect::<Result<Vec<_>, _>>()?;
        if faults.is_empty() {
            return Err("--faults needs at least one fault".into());
        }
        Ok(Self { faults })
    }
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, fault) in self.faults.iter().enumerate() {
            if k > 0 {
                f.write_str(",")?;
            }
            write!(f, "{fault}")?;
        }
        Ok(())
    }
}

impl FaultSpec {
    /// True when there is nothing to inject.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// True when a fault needs the byte link.
    pub fn has_link_faults(&self) -> bool {
        self.faults.iter().any(|f| f.kind.is_link())
    }

    /// True when a fault is injected into the board itself.
    pub fn has_board_faults(&self) -> bool {
        self.faults.iter().any(|f| f.kind.is_board())
    }

    /// The board injections due at `t_s` (s after activation), given
    /// which faults were injected (`done`, by index) and released
    /// (`released`): a faulting or hung tick once at its start, the break
    /// input held over its window and released after it.
    pub fn board_injections_at(
        &self,
        t_s: f64,
        period_s: f64,
        done: &mut [bool],
        released: &mut [bool],
    ) -> Vec<delta_link::board::BoardInjection> {
        use delta_link::board::BoardInjection as I;
        let mut v = Vec::new();
        for (k, f) in self.faults.iter().enumerate() {
            let what = match f.kind {
                Kind::BoardPanic => I::Fault,
                Kind::BoardHang => I::Hang,
                Kind::BreakInput => I::BreakActive,
                _ => continue,
            };
            if !done[k] && f.window.contains(t_s, period_s) {
                done[k] = true;
                v.push(what);
            }
            if what == I::BreakActive && done[k] && !released[k] && !f.window.contains(t_s, period_s) {
                released[k] = true;
                v.push(I::BreakReleased);
            }
        }
        v
    }

    /// True when the run stalls the host (the link watchdog is turned on).
    pub fn has_stall(&self) -> bool {
        self.faults.iter().any(|f| matches!(f.kind, Kind::Stall(_)))
    }

    /// Checks the times against the run's duration, s.
    pub fn validate(&self, duration_s: f64) -> Result<(), String> {
        for f in &self.faults {
            if f.window.start_s() >= duration_s {
                return Err(format!(
                    "--faults {f}: starts at {} s, after the run's {duration_s} s",
                    f.window.start_s()
                ));
            }
        }
        Ok(())
    }

    /// When the last fault that ends is over, s (`None`: one lasts to the
    /// end of the run, so no recovery is attempted while it acts). A
    /// stall ends when the host resumes; link rates never end.
    pub fn end_s(&self, period_s: f64) -> Option<f64> {
        let mut end: f64 = 0.0;
        for f in &self.faults {
            let e = match (f.kind, f.window) {
                (Kind::Stall(ms), w) => w.start_s() + ms * 1e-3,
                // A lost encoder count is over once it happened (homing
                // references the encoder again).
                (Kind::EncoderJump(_), w) => w.start_s() + period_s,
                (_, w) => w.end_s(period_s)?,
            };
            end = end.max(e);
        }
        Some(end)
    }

    /// The link rates in effect at `t_s` (for the injector).
    pub fn rates_at(&self, t_s: f64, period_s: f64) -> delta_link::inject::Rates {
        let mut r = delta_link::inject::Rates::default();
        for f in self.faults.iter().filter(|f| f.window.contains(t_s, period_s)) {
            match f.kind {
                Kind::Loss(p) => r.loss = p,
                Kind::Corrupt(p) => r.corrupt = p,
                Kind::Duplicate(p) => r.duplicate = p,
                Kind::Reorder(p) => r.reorder = p,
                _ => {}
            }
        }
        r
    }

    /// The command whose first transmission is lost, if any.
    pub fn lost_command(&self) -> Option<&'static str> {
        self.faults.iter().find_map(|f| match f.kind {
            Kind::CommandLost(n) => Some(n),
            _ => None,
        })
    }

    /// The host stall that starts in the tick at `t_s`, in ticks.
    pub fn stall_ticks_at(&self, t_s: f64, period_s: f64) -> u64 {
        self.faults
            .iter()
            .filter(|f| f.window.contains(t_s, period_s))
            .filter_map(|f| match f.kind {
                Kind::Stall(ms) => Some((ms * 1e-3 / period_s).round() as u64),
                _ => None,
            })
            .max()
            .unwrap_or(0)
    }
}

/// The state of a run's sensor, plant and timing faults: applied tick by
/// tick by the run's loop (`run::simulate`).
#[derive(Debug)]
pub struct Injection {
    spec: FaultSpec,
    period_s: f64,
    force_n_per_count: f64,
    force_saturation_counts: i32,
    noise: NoiseSource,
    stuck: [Option<i32>; 3],
    delays: VecDeque<(u64, Actuation)>,
    last_arrival: u64,
    /// The uniform draws of the latency jitter.
    draws: NoiseSource,
}

impl Injection {
    /// The faults of `spec` for a run at `period_s` on a device with `device`.
    pub fn new(spec: FaultSpec, period_s: f64, device: &DeviceSpec<f64>, seed: u64) -> Self {
        Self {
            spec,
            period_s,
            force_n_per_count: device.force_n_per_count,
            force_saturation_counts: i32::from(device.force_saturation_counts),
            noise: NoiseSource::new(seed ^ 0xFA17),
            stuck: [None; 3],
            delays: VecDeque::new(),
            last_arrival: 0,
            draws: NoiseSource::new(seed),
        }
    }

    fn active(&self, t_s: Option<f64>) -> impl Iterator<Item = &ScheduledFault> {
        let period = self.period_s;
        self.spec.faults.iter().filter(move |f| f.in_effect(t_s, period))
    }

    /// The sensor readings the controller gets at `t_s` (`None`: before
    /// activation, untouched).
    pub fn sensors(&mut self, t_s: Option<f64>, mut frame: SensorFrame) -> SensorFrame {
        let n_per_count = self.force_n_per_count;
        let sat = self.force_saturation_counts;
        let counts = |f: f64| (f / n_per_count).round() as i32;
        let mut stuck_now = [false; 3];
        let period = self.period_s;
        let mut force: [i32; 3] = frame.force_counts.map(i32::from);
        // By index (`ScheduledFault` is `Copy`): the body draws from `self`.
        for k in 0..self.spec.faults.len() {
            let f = self.spec.faults[k];
            if !f.in_effect(t_s, period) {
                continue;
            }
            let i = f.index;
            match f.kind {
                Kind::EncoderGlitch(c) | Kind::EncoderJump(c) => {
                    frame.encoder_counts[i] = frame.encoder_counts[i].wrapping_add(c);
                }
                Kind::EncoderStuck => {
                    stuck_now[i] = true;
                    frame.encoder_counts[i] = *self.stuck[i].get_or_insert(frame.encoder_counts[i]);
                }
                Kind::ForceSpike(n) => force[i] = n.map_or(sat, counts),
                Kind::ForceOffset(n) => force[i] += counts(n),
                Kind::ForceSaturation => force[i] = sat,
                Kind::ForceNoise(std_n) => force[i] += counts(std_n * self.noise.standard_normal()),
                _ => {}
            }
        }
        for (k, s) in self.stuck.iter_mut().enumerate() {
            if !stuck_now[k] {
                *s = None;
            }
        }
        // The ADC cannot read beyond its full scale.
        frame.force_counts = force.map(|c| c.clamp(-sat, sat) as i16);
        frame
    }

    /// The plant's electrical faults at `t_s`.
    pub fn plant(&self, t_s: Option<f64>) -> PlantFaults {
        let mut p = PlantFaults::default();
        for f in self.active(t_s) {
            match f.kind {
                Kind::MotorDisconnected => p.open_winding[f.index] = true,
                Kind::SupplySag(frac) => p.supply_fraction = p.supply_fraction.min(frac),
                _ => {}
            }
        }
        p
    }

    /// Uniform in [0, 1) (SplitMix64).
    fn uniform(&mut self) -> f64 {
        self.draws.uniform()
    }

    /// The drive the plant receives at plant tick `tick` (time `t_s`) when
    /// the device computed `drive` in it: with latency and jitter, a drive
    /// arrives `round((latency + U(0, jitter)) / period)` ticks later, in
    /// order (a serial link is first in, first out); until a newer one
    /// arrives the plant keeps `held`.
    pub fn delivered(&mut self, tick: u64, t_s: Option<f64>, drive: Actuation, held: Actuation) -> Actuation {
        let (mut latency_ms, mut jitter_ms) = (0.0, 0.0);
        for f in self.active(t_s) {
            match f.kind {
                Kind::Latency(ms) => latency_ms = ms,
                Kind::Jitter(ms) => jitter_ms = ms,
                _ => {}
            }
        }
        if latency_ms == 0.0 && jitter_ms == 0.0 && self.delays.is_empty() {
            return drive;
        }
        let delay_ms = latency_ms + jitter_ms * self.uniform();
        let arrival = (tick + (delay_ms * 1e-3 / self.period_s).round() as u64).max(self.last_arrival);
        self.last_arrival = arrival;
        self.delays.push_back((arrival, drive));
        let mut out = held;
        while let Some(&(at, a)) = self.delays.front() {
            if at > tick {
                break;
            }
            out = a;
            self.delays.pop_front();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_print_and_name_their_errors() {
        let s: FaultSpec =
            "loss=0.05,encoder-jump:2=-150@1.5,force-offset=1@0.2+0.4,stall@1,motor-disconnected:1"
                .parse()
                .unwrap();
        assert_eq!(s.faults.len(), 5);
        assert_eq!(s.faults[1].kind, Kind::EncoderJump(-150));
        assert_eq!(s.faults[1].index, 2);
        assert_eq!(s.faults[1].window, Window::From(1.5));
        assert_eq!(s.faults[2].window, Window::For(0.2, 0.4));
        assert_eq!(s.faults[3].kind, Kind::Stall(50.0));
        assert_eq!(s.faults[3].window, Window::Tick(1.0));
        assert_eq!(s.faults[4].window, Window::For(DEFAULT_START_S, 0.3));
        // Printing gives a spec that parses to the same.
        let again: FaultSpec = s.to_string().parse().unwrap();
        assert_eq!(again, s);
        assert!(s.has_link_faults() && s.has_stall());
        for (bad, says) in [
            ("lose=0.1", "unknown fault 'lose'"),
            ("loss=1.5", "[0, 1)"),
            ("loss=x", "probability"),
            ("encoder-jump:3", "INDEX must be 0, 1 or 2"),
            ("encoder-jump=0", "non-zero"),
            ("encoder-glitch@1+0.2", "one tick"),
            ("encoder-stuck=3", "takes no VALUE"),
            ("supply-sag=2", "[0, 1]"),
            ("command-lost=fly", "unknown command 'fly'"),
            ("stall=-1", "[0, 10000] ms"),
            ("force-noise=-1", "not be negative"),
            ("latency@-1", "seconds ≥ 0"),
            (",", "at least one fault"),
        ] {
            let e = bad.parse::<FaultSpec>().unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        let e = s.validate(1.0).unwrap_err();
        assert!(e.contains("after the run's 1 s"), "{e}");
    }

    #[test]
    fn sensor_faults_change_only_their_channel_and_window() {
        let device = DeviceSpec::<f64>::default();
        let spec: FaultSpec = "encoder-glitch:1=1000@0.5,force-offset:2=2@0.5+0.002,encoder-stuck@0.5+0.002"
            .parse()
            .unwrap();
        let mut inj = Injection::new(spec, 1e-3, &device, 7);
        let frame = |k: i32| SensorFrame {
            encoder_counts: [k, 10 * k, 0],
            force_counts: [0, 0, 100],
        };
        assert_eq!(inj.sensors(None, frame(1)), frame(1));
        assert_eq!(inj.sensors(Some(0.499), frame(1)), frame(1));
        let f = inj.sensors(Some(0.5), frame(2));
        assert_eq!(f.encoder_counts, [2, 1020, 0]);
        let offset = (2.0 / device.force_n_per_count).round() as i16;
        assert_eq!(f.force_counts, [0, 0, 100 + offset]);
        // The glitch is over; the encoder stays stuck at its reading.
        let f = inj.sensors(Some(0.501), frame(3));
        assert_eq!(f.encoder_counts, [2, 30, 0]);
        assert_eq!(f.force_counts[2], 100 + offset);
        assert_eq!(inj.sensors(Some(0.502), frame(4)), frame(4));
    }

    #[test]
    fn latency_delays_drives_in_order() {
        let device = DeviceSpec::<f64>::default();
        let mut inj = Injection::new("latency=3".parse().unwrap(), 1e-3, &device, 1);
        let d = |k: i16| Actuation::duty([k, 0, 0]);
        let mut held = d(0);
        let mut got = Vec::new();
        for k in 0..6u64 {
            held = inj.delivered(k, Some(k as f64 * 1e-3), d(k as i16 + 1), held);
            got.push(held.duty[0]);
        }
        assert_eq!(got, [0, 0, 0, 1, 2, 3]);
        let plant = Injection::new(
            "supply-sag=0.4@0+1,motor-disconnected:2@0+1".parse().unwrap(),
            1e-3,
            &device,
            1,
        );
        let p = plant.plant(Some(0.5));
        assert_eq!((p.supply_fraction, p.open_winding), (0.4, [false, false, true]));
        assert_eq!(plant.plant(Some(1.5)), PlantFaults::default());
    }
}
