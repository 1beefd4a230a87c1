//! `host-sim run` and the main job: the simulated device (plant on the host,
//! controller in-process or over a link) through a scenario, recorded as
//! `samples.csv`, `summary.json` and PNG plots.
//!
//! A run has two phases, like the real device:
//! 1. power-up: the arms rest on their upper mechanical stops, the encoders
//!    read 0; the controller homes (drives to the stops, references the
//!    encoders, moves to the home position X = Y = 0, Z = 0.091 m) and goes
//!    Idle. Nobody touches the handle. Not recorded.
//! 2. the scenario: at the first Idle tick the host selects the strategy and
//!    enables it; that tick is t = 0 s. The user starts acting then. Each
//!    recorded sample k holds the plant's true state at t_k, what the
//!    controller computed from the sensors at t_k, the voltage applied over
//!    [t_k, t_k+1) and the user's force over that period.

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use delta_controller::Config as DeviceConfig;
use delta_core::control::Strategy;
use delta_proto::{Actuation, Command, ParamId, Refusal, StateId, Telemetry};
use delta_sim::{CircleWithStrokes, FromActivation, PlantSim, ScriptedPush, SimConfig, Truth, User};

use crate::cpu_time::{Clock, CpuTimer};
use crate::error::{HostError, Result};
use crate::faults::{FaultSpec, Injection, CLEAR_RETRY_S, MAX_RECOVERIES, STALL_WATCHDOG_MS};
use crate::params::Params;
use crate::record::{
    self, Extremes, FaultOutcome, ReferenceWorkspace, RunContext, RunResult, Sample, Summary, Walls,
    LATE_WINDOW_S,
};
use delta_link::pty::{DEFAULT_WAIT, TIMEOUT_ENV};
use delta_link::{DeviceLink, InProcess, LinkError, LinkSpec};

/// The scenarios (`--scenario`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    /// Section 7.1's user: −0.7 N along Z, +0.5 N along Y from 0.5 s, +0.3 N
    /// along X from 1.0 s, against the two walls.
    Walls,
    /// Section 9.1's hand: circles in XY with Z strokes through the wall.
    Circle,
}

impl Scenario {
    /// Both scenarios, in the order of their names.
    pub const ALL: [Scenario; 2] = [Self::Walls, Self::Circle];

    /// The name `--scenario` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Walls => "walls",
            Self::Circle => "circle",
        }
    }

    /// The scenario's user (acting from t = 0).
    pub fn user(self) -> Result<Box<dyn User>> {
        Ok(match self {
            Self::Walls => Box::new(ScriptedPush::section_7_1()),
            Self::Circle => Box::new(CircleWithStrokes::default().hand()?),
        })
    }
}

/// The four strategies of the dissertation that the main job compares.
pub const MAIN_JOB_STRATEGIES: [Strategy; 4] = [
    Strategy::Impedance,
    Strategy::Admittance,
    Strategy::Force,
    Strategy::Modal,
];

/// Time the device spends in Idle (motors off) after homing before the
/// host enables the strategy, s: one tick at the dissertation's 1 kHz, the
/// same time at every rate.
pub const IDLE_BEFORE_ENABLE_S: f64 = 1e-3;

/// How to run one simulation.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Control law.
    pub strategy: Strategy,
    /// Scenario.
    pub scenario: Scenario,
    /// Recorded duration after activation, s.
    pub duration_s: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Show progress on stderr.
    pub progress: bool,
    /// Faults to inject (`--faults`; empty: none).
    pub faults: FaultSpec,
}

/// The controller configuration for a simulated device with these parameters.
/// The watchdog needs host heartbeats, which a lockstep run does not send, so
/// it is off (`require_heartbeat = false`); the hardware default keeps it on.
pub fn device_config(params: &Params, rate_hz: f64) -> DeviceConfig {
    let config = DeviceConfig::from_spec(params.device_spec().cast(), params.model().cast(), params.control);
    // The friction compensation from the `[[legs]]` frictions and motors.
    let legs = params.leg_params().map(|l| l.cast());
    DeviceConfig {
        tick_rate_hz: rate_hz as f32,
        require_heartbeat: false,
        friction: delta_controller::FrictionCompensation::of_legs(&config.spec.motor, &legs),
        ..config
    }
}

/// The simulator configuration for these parameters: the plant is
/// [`Params::plant`] when set (`--plant`, `--as-built`), else the
/// controller's own model (the same device spec as [`device_config`]'s);
/// see [`crate::as_built::sim_config_of`].
pub fn sim_config(params: &Params, rate_hz: f64, seed: u64) -> SimConfig {
    crate::as_built::sim_config_of(params.plant.as_deref().unwrap_or(params), rate_hz, seed)
}

/// Whether a strategy imposes a position reference (so that the tracking
/// error means something).
fn has_position_reference(s: Strategy) -> bool {
    matches!(
        s,
        Strategy::Admittance | Strategy::Modal | Strategy::ComputedTorque | Strategy::PdGravity
    )
}

impl RunSpec {
    /// The walls scenario of `strategy` for `duration_s` at 1 kHz into
    /// `out`: noise seed 1, no progress, no faults (set the fields to
    /// change them).
    pub fn walls(strategy: Strategy, duration_s: f64, out: PathBuf) -> Self {
        Self {
            strategy,
            scenario: Scenario::Walls,
            duration_s,
            rate_hz: 1000.0,
            seed: 1,
            out,
            progress: false,
            faults: FaultSpec::default(),
        }
    }

    /// Checks the duration and the rate (before anything is opened).
    pub fn validate(&self) -> Result<()> {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 600.0) {
            return Err(HostError::input(format!(
                "--duration must be in (0, 600] s, got {}",
                self.duration_s
            )));
        }
        if !(self.rate_hz.is_finite() && (100.0..=20_000.0).contains(&self.rate_hz)) {
            return Err(HostError::input(format!(
                "--rate-hz must be in [100, 20000], got {}",
                self.rate_hz
            )));
        }
        self.faults.validate(self.duration_s).map_err(HostError::input)
    }
}

/// Sees each recorded sample (user force and applied voltage included) as
/// the run goes; `Break` ends the run early (the samples so far are kept).
/// The live view paces, decimates and streams the run through it.
pub type SampleObserver<'a> = &'a mut dyn FnMut(&Sample) -> ControlFlow<()>;

/// Where the host is with the device.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Home sent: waiting for Idle, then select and enable.
    Homing,
    /// Enabled.
    Running,
    /// In Fault after the injected faults: clearing it (again at `retry`).
    Recovering { retry: u64 },
    /// ClearFault applied: Idle (still homed) → enable; Boot → home.
    Cleared,
}

/// One recorded sample: the plant's truth at the tick's start and the
/// device's telemetry of that tick (force and voltage are filled in once
/// the plant applied them).
fn sample(k: u64, period_s: f64, truth: &Truth, t: &Telemetry) -> Sample {
    Sample {
        t_s: k as f64 * period_s,
        x_m: truth.x_m.into(),
        x_ref_m: t.reference_x_m,
        x_est_m: t.x_m,
        force_meas_n: t.force_n,
        force_ref_n: t.reference_force_n,
        force_user_n: [0.0; 3],
        voltage_v: [0.0; 3],
        theta_rad: truth.theta_rad.into(),
        state: t.state,
        force_handle_n: truth.measured_force_n.into(),
        passivity_dissipated_j: t.passivity_dissipated_j,
        fault_flags: t.fault_flags,
    }
}

/// Runs one simulation through `link` and returns the samples and metrics
/// (does not write files). With `spec.faults`, injects them (see
/// [`crate::faults`]) and recovers from device faults once they are over.
pub fn simulate(
    spec: &RunSpec,
    params: &Params,
    link: &mut dyn DeviceLink,
    sim_cfg: SimConfig,
    mut observer: Option<SampleObserver<'_>>,
) -> Result<RunResult> {
    spec.validate()?;
    let supply_v = sim_cfg.spec.motor.supply_v;
    let period_s = 1.0 / spec.rate_hz;
    let period_us = (1e6 / spec.rate_hz).round() as u64;
    let faulty = !spec.faults.is_empty();
    let mut injection =
        faulty.then(|| Injection::new(spec.faults.clone(), period_s, &sim_cfg.spec, spec.seed));
    let plan = link.injector();
    if faulty && spec.faults.has_link_faults() && plan.is_none() {
        return Err(HostError::input(format!(
            "--faults {}: link faults need the in-process session or QEMU, not --link {}",
            spec.faults,
            link.name()
        )));
    }
    if let Some(plan) = &plan {
        let mut p = plan.lock().unwrap_or_else(|p| p.into_inner());
        p.seed(spec.seed);
        p.lose_command = spec.faults.lost_command();
    }
    let faults_end_s = spec.faults.end_s(period_s);
    let mut sim = PlantSim::power_up(sim_cfg)?;
    let mut user = FromActivation::new(spec.scenario.user()?);
    let max_homing_ticks = (20.0 * spec.rate_hz) as u64;
    let total_ticks = (spec.duration_s * spec.rate_hz).round() as u64;
    let retry_ticks = (CLEAR_RETRY_S * spec.rate_hz).round().max(1.0) as u64;
    let mut samples = Vec::with_capacity(total_ticks as usize + 1);
    let mut activated_at: Option<u64> = None;
    let idle_ticks_before_enable = ((IDLE_BEFORE_ENABLE_S * spec.rate_hz).round() as u64).max(1);
    let mut idle_ticks = 0u64;
    let started = Instant::now();
    let cpu = CpuTimer::start(Clock::Thread);
    let mut last_pct = 0;
    let mut tick: u64 = 0;
    let mut phase = Phase::Homing;
    let mut held = Actuation::duty([0; 3]);
    let mut outcome = FaultOutcome {
        spec: spec.faults.to_string(),
        injected: None,
        recoveries: 0,
        first_device_fault_s: None,
        first_injected_s: None,
        first_link_event_s: None,
        link_events: 0,
        board_steps: Vec::new(),
    };
    let mut board_done = vec![false; spec.faults.faults.len()];
    let mut board_released = board_done.clone();
    let mut link_events = link.link_errors();
    let mut first: (Option<u64>, Option<u64>, Option<u64>) = (None, None, None);
    let mut extremes = Extremes::default();
    let late_from = total_ticks.saturating_sub((LATE_WINDOW_S * spec.rate_hz).round() as u64);
    // Nothing moves until the host asks: home.
    link.command(Command::Home)?;
    'run: loop {
        let t_rel = activated_at
            .filter(|k0| tick >= *k0)
            .map(|k0| (tick - k0) as f64 * period_s);
        if let (Some(plan), Some(t)) = (&plan, t_rel) {
            let mut p = plan.lock().unwrap_or_else(|p| p.into_inner());
            p.rates = spec.faults.rates_at(t, period_s);
            p.active = true;
        }
        let truth = sim.truth();
        let frame = match injection.as_mut() {
            Some(inj) => inj.sensors(t_rel, sim.sensors()),
            None => sim.sensors(),
        };
        if let (true, Some(t)) = (spec.faults.has_board_faults(), t_rel) {
            for what in spec
                .faults
                .board_injections_at(t, period_s, &mut board_done, &mut board_released)
            {
                link.inject_board(what)?;
            }
        }
        let board_injected = board_done.iter().any(|d| *d);
        let reply = match link.tick(tick * period_us, &frame) {
            Ok(r) => r,
            // The board reset after a board fault: its session is gone
            // (the host does not reconnect yet), the run ends here.
            Err(LinkError::BoardReset { .. }) if board_injected => {
                if let (Some(t), Some(step)) = (t_rel, link.board_step()) {
                    outcome.board_steps.push((t, step));
                }
                break 'run;
            }
            Err(e) => return Err(e.into()),
        };
        if let (true, Some(t), Some(step)) = (board_injected, t_rel, link.board_step()) {
            outcome.board_steps.push((t, step));
        }
        let state = reply.telemetry.state;
        if activated_at.is_none() && state == StateId::Idle {
            idle_ticks += 1;
        }
        // Ticks of the first injected event, link event and device fault.
        if let Some(plan) = &plan {
            let injected = plan.lock().unwrap_or_else(|p| p.into_inner()).injected.total();
            if injected > 0 && first.0.is_none() {
                first.0 = Some(tick);
            }
        }
        let events = link.link_errors();
        if events > link_events && first.0.is_some() && first.1.is_none() {
            first.1 = Some(tick);
        }
        link_events = events;
        if t_rel.is_some() && state == StateId::Fault && first.2.is_none() {
            first.2 = Some(tick);
        }
        match (phase, state) {
            (Phase::Cleared, StateId::Boot) => {
                // The encoders' reference was lost: home again.
                link.command(Command::Home)?;
                phase = Phase::Homing;
                user.let_go = true;
            }
            // The strategy is first enabled after IDLE_BEFORE_ENABLE_S of
            // Idle (motors off), whatever the rate: one tick at 1 kHz,
            // eight at 8 kHz, so every rate starts from the same physical
            // state; after a recovery at once.
            (Phase::Homing | Phase::Cleared, StateId::Idle)
                if activated_at.is_some() || idle_ticks >= idle_ticks_before_enable =>
            {
                if spec.faults.has_stall() {
                    link.command(Command::SetParameter {
                        id: ParamId::WatchdogTimeoutMs,
                        value: STALL_WATCHDOG_MS,
                    })?;
                    link.command(Command::SetParameter {
                        id: ParamId::LinkWatchdog,
                        value: 1.0,
                    })?;
                }
                link.command(Command::SelectStrategy(spec.strategy))?;
                match link.command(Command::Enable) {
                    Ok(()) => {
                        phase = Phase::Running;
                        user.let_go = false;
                        if activated_at.is_none() {
                            activated_at = Some(tick + 1);
                            user.t0_s = (tick + 1) as f64 * period_s;
                        }
                    }
                    // After a fault the platform sagged out of the
                    // reference's box: home (a controlled move), then enable.
                    Err(LinkError::Refused {
                        reason: Refusal::OutsideWorkspace,
                        ..
                    }) if activated_at.is_some() => {
                        link.command(Command::Home)?;
                        phase = Phase::Homing;
                        user.let_go = true;
                    }
                    Err(e) => return Err(e.into()),
                }
            }
            (Phase::Homing, StateId::Fault) if activated_at.is_none() => {
                return Err(HostError::input(format!(
                    "the device faulted while homing (faults: {})",
                    delta_proto::FaultNames(reply.telemetry.fault_flags)
                )));
            }
            (Phase::Homing, _) if activated_at.is_none() && tick > max_homing_ticks => {
                return Err(HostError::input("homing did not finish within 20 s"));
            }
            (Phase::Homing | Phase::Running, StateId::Fault)
                if faulty
                    && outcome.recoveries < MAX_RECOVERIES
                    && t_rel.zip(faults_end_s).is_some_and(|(t, end)| t >= end) =>
            {
                phase = Phase::Recovering { retry: tick };
            }
            (Phase::Recovering { retry }, StateId::Fault) if tick >= retry => {
                match link.command(Command::ClearFault) {
                    Ok(()) => {
                        outcome.recoveries += 1;
                        phase = Phase::Cleared;
                    }
                    // The cause persists: try again later.
                    Err(LinkError::Refused { .. }) => {
                        phase = Phase::Recovering {
                            retry: tick + retry_ticks,
                        }
                    }
                    Err(e) => return Err(e.into()),
                }
            }
            _ => {}
        }
        // A host stall starting in this tick: the plant runs on while the
        // host sends nothing (the device's columns repeat its last telemetry).
        let stall = match (&injection, t_rel) {
            (Some(_), Some(t)) => spec.faults.stall_ticks_at(t, period_s),
            _ => 0,
        };
        let drive = match injection.as_mut() {
            Some(inj) => inj.delivered(tick, t_rel, reply.actuation, held),
            None => reply.actuation,
        };
        held = drive;
        let mut step_tick = |sim: &mut PlantSim,
                             user: &mut FromActivation<Box<dyn User>>,
                             tick: u64,
                             truth: &Truth,
                             telemetry: &Telemetry,
                             drive: &Actuation,
                             samples: &mut Vec<Sample>|
         -> Result<ControlFlow<()>> {
            let t = activated_at
                .filter(|k0| tick >= *k0)
                .map(|k0| (tick - k0) as f64 * period_s);
            let recording = activated_at.is_some_and(|k0| tick >= k0);
            if recording {
                let k = tick - activated_at.unwrap_or(0);
                if k > total_ticks {
                    return Ok(ControlFlow::Break(()));
                }
                samples.push(sample(k, period_s, truth, telemetry));
                let speed = truth.x_dot_m_per_s.norm();
                extremes.max_speed_m_s = extremes.max_speed_m_s.max(speed);
                extremes.max_handle_force_n = extremes.max_handle_force_n.max(truth.measured_force_n.norm());
                if k >= late_from {
                    extremes.late_max_speed_m_s = extremes.late_max_speed_m_s.max(speed);
                }

                if spec.progress {
                    let pct = (100 * k / total_ticks.max(1)) as u32;
                    if pct >= last_pct + 10 {
                        last_pct = pct;
                        crate::progress::update(format_args!("  {:<16} {pct:3}%", spec.strategy.name()));
                    }
                }
            }
            if let Some(inj) = &injection {
                sim.set_faults(inj.plant(t))?;
            }
            sim.step(drive, user)?;
            if let (true, Some(last)) = (recording, samples.last_mut()) {
                // What the plant applied over the tick: the user's force and
                // the motor voltages of the device's drive.
                let applied = sim.truth();
                last.force_user_n = applied.user_force_n.into();
                last.voltage_v = applied.voltage_v.into();
                if observer.as_mut().is_some_and(|see| see(last).is_break()) {
                    return Ok(ControlFlow::Break(()));
                }
            }
            Ok(ControlFlow::Continue(()))
        };
        // This tick, then the ticks of a stall starting in it (the plant
        // runs on with the last drive, or the one the device set itself).
        let (mut truth, mut drive) = (truth, drive);
        for idle in 0..=stall {
            if idle > 0 {
                if let Some(own) = link.idle(idle * period_us)? {
                    held = own;
                }
                (truth, drive) = (sim.truth(), held);
            }
            let flow = step_tick(
                &mut sim,
                &mut user,
                tick,
                &truth,
                &reply.telemetry,
                &drive,
                &mut samples,
            )?;
            tick += 1;
            if flow.is_break() {
                break 'run;
            }
        }
    }
    if spec.progress {
        crate::progress::end();
    }
    if let Some(plan) = &plan {
        outcome.injected = Some(plan.lock().unwrap_or_else(|p| p.into_inner()).injected);
    }
    outcome.link_events = link.link_errors();
    if let Some(k0) = activated_at {
        let at = |tick: Option<u64>| tick.map(|k| (k as f64 - k0 as f64) * period_s);
        outcome.first_injected_s = at(first.0);
        outcome.first_link_event_s = at(first.1);
        outcome.first_device_fault_s = at(first.2);
    }
    let cpu_s = cpu.elapsed_s();
    let homing_s = activated_at.map_or(0.0, |k| k as f64 * period_s);
    let mut summary = record::summarise(
        spec.strategy.name(),
        &samples,
        &run_context(params, spec.strategy, supply_v),
        tick as f64 * period_s,
        started.elapsed().as_secs_f64(),
    );
    summary.real_time_factor_cpu = cpu_s.filter(|c| *c > 0.0).map(|c| tick as f64 * period_s / c);
    Ok(RunResult {
        summary,
        samples,
        homing_s,
        faults: faulty.then_some(outcome),
        extremes,
    })
}

/// What the metrics of a run of `strategy` with `params` need: the walls of
/// the scenario, the reachable workspace within the stops, the supply.
pub fn run_context(params: &Params, strategy: Strategy, supply_v: f64) -> RunContext {
    let spec = params.device_spec();
    RunContext {
        walls: Walls {
            horizontal_z_m: f64::from(params.control.impedance.walls.horizontal_wall_z_m),
            vertical_y_m: f64::from(params.control.impedance.walls.vertical_wall_y_m),
        },
        workspace: ReferenceWorkspace {
            geometry: params.model().geometry,
            lower_stop_rad: spec.lower_stop_rad,
            upper_stop_rad: spec.upper_stop_rad,
        },
        supply_v,
        has_position_reference: has_position_reference(strategy),
    }
}

/// Writes `samples.csv`, `summary.json`, the plots and `index.html` (the
/// report, with the 3D replay of `setup`'s scene) of a run into `dir`.
pub fn write_outputs(
    dir: &Path,
    result: &RunResult,
    link_name: &str,
    supply_v: f64,
    setup: &crate::setup::Setup,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| HostError::io(dir, e))?;
    let csv = record::to_csv(&result.samples);
    let path = dir.join("samples.csv");
    std::fs::write(&path, csv).map_err(|e| HostError::io(&path, e))?;
    let mut json = result.summary.to_json();
    json["link"] = serde_json::json!(link_name);
    json["homing_time_s"] = serde_json::json!(result.homing_s);
    if let Some(f) = &result.faults {
        json["faults"] = f.to_json();
    }
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    let path = dir.join("summary.json");
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    crate::plots::write_all(dir, &result.summary.strategy, &result.samples, supply_v)?;
    crate::report::write_run(dir, result, &json, setup)
}

/// A device on a link carries its own configuration (the defaults): the host
/// cannot hand it another model, motor, device spec, control parameters or
/// rate. The QEMU firmware takes its rate as a boot argument, so
/// `--link qemu` accepts `--rate-hz` when the period is a whole number of
/// µs (the device reports its rate in the handshake, which is checked).
fn require_builtin(config: &DeviceConfig, link: &LinkSpec) -> Result<()> {
    let builtin = device_config(&Params::default(), 1000.0);
    if config.model != builtin.model
        || config.spec != builtin.spec
        || config.control != builtin.control
        || config.friction != builtin.friction
    {
        return Err(HostError::input(format!(
            "--link {link} runs the device's built-in parameters: drop the --params \
             [geometry]/[inertia]/[world]/[motor]/[device]/[control]/[[legs]] overrides"
        )));
    }
    if config.tick_rate_hz != builtin.tick_rate_hz {
        let rate = config.tick_rate_hz;
        let whole_us = rate.fract() == 0.0 && 1_000_000 % (rate as u32) == 0;
        if !matches!(link, LinkSpec::Qemu | LinkSpec::Vboard) {
            return Err(HostError::input(format!(
                "--link {link} runs at the device's built-in rate: drop --rate-hz"
            )));
        }
        if !whole_us {
            return Err(HostError::input(format!(
                "--link {link} needs a rate whose period is a whole number of µs (e.g. 1000, 2000, 4000, 8000), got --rate-hz {rate}"
            )));
        }
    }
    Ok(())
}

/// How long `--link pty` waits for a device: [`TIMEOUT_ENV`] if set, else [`DEFAULT_WAIT`].
pub fn pty_wait_timeout() -> Result<std::time::Duration> {
    match std::env::var(TIMEOUT_ENV) {
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(s) if s.is_finite() && s > 0.0 && s < 1e6 => Ok(std::time::Duration::from_secs_f64(s)),
            _ => Err(HostError::input(format!(
                "{TIMEOUT_ENV}='{v}' is not a positive number of seconds"
            ))),
        },
        Err(_) => Ok(DEFAULT_WAIT),
    }
}

/// Opens the link named by `--link`.
pub fn open_link(link: &LinkSpec, params: &Params, rate_hz: f64) -> Result<Box<dyn DeviceLink>> {
    let config = device_config(params, rate_hz);
    if link.is_device() {
        require_builtin(&config, link)?;
    }
    Ok(match link {
        LinkSpec::InProcess { .. } => Box::new(InProcess::new(config)?),
        LinkSpec::Qemu => Box::new(delta_link::qemu::QemuLink::start(
            &delta_link::qemu::QemuOptions {
                rate_hz: Some(config.tick_rate_hz as u32),
                ..delta_link::qemu::QemuOptions::default()
            },
        )?),
        LinkSpec::Pty => {
            let wait = pty_wait_timeout()?;
            Box::new(delta_link::pty::open(
                wait,
                delta_link::client::ClientOptions::default(),
            )?)
        }
        LinkSpec::Vboard => Box::new(open_vboard(params, rate_hz, 0)?),
        LinkSpec::Serial(serial) => {
            let client = delta_link::serial::open(serial, delta_link::serial::serial_client_options())?;
            let board = client.info().board;
            if board.is_free_running() {
                return Err(HostError::input(format!(
                    "serial:{} is a free-running device ({}): it ticks on its own clock with its own \
                     sensors, so a simulated run cannot drive it in lockstep; use `host-sim device` or \
                     the host API (delta-api, libdhd) with it, and the QEMU firmware for runs",
                    serial.path,
                    board.name()
                )));
            }
            Box::new(client)
        }
    })
}

/// The stm32f407 image built for `rate_hz` on the virtual board in
/// lockstep with the plant of a run (`delta_link::vboard::VboardLink`),
/// booted with the sensors of that plant at power-up
/// (`sim_config(params, rate_hz, seed)`: the board tares its force sensor
/// on them).
pub fn open_vboard(params: &Params, rate_hz: f64, seed: u64) -> Result<delta_link::vboard::VboardLink> {
    open_vboard_with(params, rate_hz, seed, &FaultSpec::default())
}

/// [`open_vboard`] for a run with `faults`: with a fault injector on the
/// board's UART when they include link faults (a host stall is refused: the
/// board would tick on without the plant's sensors).
pub fn open_vboard_with(
    params: &Params,
    rate_hz: f64,
    seed: u64,
    faults: &FaultSpec,
) -> Result<delta_link::vboard::VboardLink> {
    use delta_link::vboard::VboardLink;
    let config = device_config(params, rate_hz);
    require_builtin(&config, &LinkSpec::Vboard)?;
    if faults.has_stall() {
        return Err(HostError::input(format!(
            "--faults {faults}: a host stall is not injected on --link vboard (the board would \
             tick on without the plant's sensors); use --link in-process or qemu"
        )));
    }
    let frame = PlantSim::power_up(sim_config(params, rate_hz, seed))?.sensors();
    let rate = rate_hz as u32;
    Ok(if faults.has_link_faults() {
        VboardLink::start_with_link_faults(&frame, rate)?
    } else {
        VboardLink::start(&frame, rate)?
    })
}

/// Opens the link of a run: with link faults, through a fault injector
/// (in-process: the device's protocol session in this process, the code
/// the QEMU firmware runs).
pub fn open_run_link(
    link: &LinkSpec,
    params: &Params,
    rate_hz: f64,
    faults: &FaultSpec,
) -> Result<Box<dyn DeviceLink>> {
    use delta_link::client::{Client, ClientOptions};
    use delta_link::inject::FaultInjector;
    use delta_link::WithInjector;
    if !faults.has_link_faults() {
        return open_link(link, params, rate_hz);
    }
    let config = device_config(params, rate_hz);
    match link {
        LinkSpec::InProcess { .. } => {
            let (stream, plan) = FaultInjector::new(delta_link::loopback::Loopback::new(config)?);
            // The session answers at once or never: attempts cost nothing.
            let options = ClientOptions {
                max_attempts: 20,
                ..ClientOptions::default()
            };
            let client = Client::connect(stream, options, "in-process-session")?;
            Ok(Box::new(WithInjector {
                link: Box::new(client),
                plan,
            }))
        }
        LinkSpec::Qemu => {
            require_builtin(&config, link)?;
            // A lost frame waits for this before its retransmission; a late
            // answer under load only costs a harmless repeat (the device
            // answers a repeated sequence number from its cache).
            let client = ClientOptions {
                reply_timeout: std::time::Duration::from_millis(250),
                max_attempts: 20,
                ..ClientOptions::default()
            };
            let slot = std::sync::Arc::new(std::sync::Mutex::new(None));
            let put = std::sync::Arc::clone(&slot);
            let qemu = delta_link::qemu::QemuLink::start_wrapped(
                &delta_link::qemu::QemuOptions {
                    elf: None,
                    client,
                    rate_hz: Some(config.tick_rate_hz as u32),
                },
                move |s| {
                    let (injector, plan) = FaultInjector::new(s);
                    *put.lock().unwrap_or_else(|p| p.into_inner()) = Some(plan);
                    injector
                },
            )?;
            let plan = slot
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .take()
                .ok_or_else(|| HostError::input("the QEMU link started without its injector"))?;
            Ok(Box::new(WithInjector {
                link: Box::new(qemu),
                plan,
            }))
        }
        LinkSpec::Vboard => Ok(Box::new(open_vboard_with(params, rate_hz, 0, faults)?)),
        other => Err(HostError::input(format!(
            "--faults {faults}: link faults are injected on --link in-process, qemu or vboard, not {other}"
        ))),
    }
}

/// Files that mark a directory as the output of an earlier run (or main
/// job), which a new one may replace whole.
const RUN_MARKERS: [&str; 4] = ["summary.json", "samples.csv", "comparison.json", "faults.json"];

/// Makes `dir` ready for a run's outputs, before any work starts: a missing
/// or empty directory is fine; a previous run's directory is replaced whole
/// (nothing of it mixes with the new run); anything else is refused, so
/// that nothing is lost or silently overwritten.
pub fn prepare_output_dir(dir: &Path) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(HostError::io(dir, e)),
    };
    let names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    if !names.iter().any(|n| RUN_MARKERS.contains(&n.as_str())) {
        return Err(HostError::input(format!(
            "--out {} is a non-empty directory that is not a previous host-sim run; \
             choose another directory or empty it",
            dir.display()
        )));
    }
    std::fs::remove_dir_all(dir).map_err(|e| HostError::io(dir, e))?;
    eprintln!("host-sim: replacing the previous run in {}", dir.display());
    Ok(())
}

/// One `host-sim run`: simulate, write the outputs, return the summary.
pub fn run_one(spec: &RunSpec, params: &Params, link_spec: &LinkSpec) -> Result<RunResult> {
    spec.validate()?;
    if spec.out.exists() && !spec.out.is_dir() {
        return Err(HostError::input(format!(
            "--out {} is a file, not a directory",
            spec.out.display()
        )));
    }
    prepare_output_dir(&spec.out)?;
    let mut link: Box<dyn DeviceLink> = match link_spec {
        // Booted with this run's plant at power-up (its noise seed).
        LinkSpec::Vboard => Box::new(open_vboard_with(params, spec.rate_hz, spec.seed, &spec.faults)?),
        _ => open_run_link(link_spec, params, spec.rate_hz, &spec.faults)?,
    };
    let cfg = sim_config(params, spec.rate_hz, spec.seed);
    let supply_v = cfg.spec.motor.supply_v;
    let result = simulate(spec, params, link.as_mut(), cfg, None)?;
    let errors = link.link_errors();
    let report = link.finish()?;
    let setup = crate::setup::Setup::new(params, spec.strategy.name(), spec.scenario.name(), &link.name());
    write_outputs(&spec.out, &result, &link.name(), supply_v, &setup)?;
    if let Some(report) = report {
        let path = spec.out.join("firmware_report.txt");
        std::fs::write(&path, &report).map_err(|e| HostError::io(&path, e))?;
    }
    if errors > 0 {
        eprintln!("link: {errors} link-level errors were detected and recovered");
    }
    Ok(result)
}

fn opt_ms(v: Option<f64>) -> String {
    v.map_or("-".into(), |t| format!("{t:.3}"))
}

/// The comparison table of the main job, with the dissertation's reported
/// behaviour for reference.
pub fn comparison_table(results: &[(Strategy, Summary)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:>7} {:>7} {:>8} {:>8} {:>7} {:>6} {:>8} {:>8} {:>9} {:>7} {:>5} {:>6}",
        "strategy",
        "t_hor_s",
        "t_ver_s",
        "pen_h_mm",
        "pen_v_mm",
        "max|U|V",
        "sat%",
        "rms_mm",
        "ripple_N",
        "ref_out_s",
        "fault_s",
        "RTF",
        "RTFcpu"
    );
    for (strategy, m) in results {
        let _ = writeln!(
            s,
            "{:<15} {:>7} {:>7} {:>8.3} {:>8.3} {:>7.2} {:>6.2} {:>8} {:>8} {:>9.3} {:>7} {:>5.1} {:>6}",
            strategy.name(),
            opt_ms(m.contact_horizontal_s),
            opt_ms(m.contact_vertical_s),
            m.max_penetration_horizontal_m * 1e3,
            m.max_penetration_vertical_m * 1e3,
            m.max_abs_voltage_v,
            m.saturated_time_fraction * 100.0,
            m.rms_tracking_error_m
                .map_or("-".into(), |e| format!("{:.3}", e * 1e3)),
            m.force_ripple_n_rms.map_or("-".into(), |r| format!("{r:.4}")),
            m.reference_out_of_workspace_s,
            opt_ms(m.fault_time_s),
            m.real_time_factor,
            m.real_time_factor_cpu.map_or("-".into(), |r| format!("{r:.1}")),
        );
    }
    let _ = writeln!(
        s,
        "dissertation (7.1): impedance touches the horizontal wall at 0.14 s, the vertical at 0.86 s, no saturation;\n\
         (7.2, 7.3): admittance and force control track well in free motion, saturate at contact transitions."
    );
    s
}

/// The main job: the walls scenario for the four strategies, under `out`.
pub fn main_job(params: &Params, out: &Path, duration_s: f64, seed: u64) -> Result<String> {
    prepare_output_dir(out)?;
    eprintln!(
        "delta-haptics: walls scenario (section 7) for {} strategies -> {}",
        MAIN_JOB_STRATEGIES.len(),
        out.display()
    );
    let mut results = Vec::new();
    let mut json = serde_json::Map::new();
    for strategy in MAIN_JOB_STRATEGIES {
        let spec = RunSpec {
            seed,
            progress: true,
            ..RunSpec::walls(strategy, duration_s, out.join(strategy.name()))
        };
        let r = run_one(&spec, params, &LinkSpec::IN_PROCESS)?;
        json.insert(strategy.name().into(), r.summary.to_json());
        results.push((strategy, r.summary));
    }
    let table = comparison_table(&results);
    let path = out.join("comparison.txt");
    std::fs::write(&path, &table).map_err(|e| HostError::io(&path, e))?;
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(json)).unwrap_or_default();
    let path = out.join("comparison.json");
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    crate::report::write_main(out, &results)?;
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The emulator and the host API power up `delta_link::power_up_plant`
    /// (the default device); with default parameters a run's plant is that
    /// same plant.
    #[test]
    fn default_parameters_give_the_default_plant() {
        for (rate_hz, seed) in [(1000.0, 1), (8000.0, 7)] {
            let run = sim_config(&Params::default(), rate_hz, seed);
            assert_eq!(
                run,
                SimConfig {
                    control_rate_hz: rate_hz,
                    seed,
                    ..SimConfig::default()
                }
            );
            let a = PlantSim::power_up(run).unwrap();
            let b = delta_link::power_up_plant(rate_hz, seed).unwrap();
            assert_eq!(a.truth(), b.truth());
            assert_eq!(a.sensors(), b.sensors());
        }
    }
}
