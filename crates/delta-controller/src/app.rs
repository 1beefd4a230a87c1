//! The device application: state machine, estimation, control tick, safety
//! and telemetry. Runs unchanged in the firmware (in the tick interrupt) and
//! on the host (in lockstep with the simulated plant).
//!
//! ```text
//!  Boot ──► Homing(Seek) ──► Homing(Move) ──► Idle ◄──► Active(strategy)
//!   │ (AssumeAtPower) ───────────────────────► ▲            │
//!   │                                          │ ClearFault │ estop, watchdog,
//!   └──── any state ── EmergencyStop/fault ──► Fault ◄──────┘ limits, NaN
//!                    ClearFault, not homed ──► Boot (re-home)
//! ```
//!
//! Each state owns its data ([`Mode`]): the homing procedure its stall
//! trackers and trajectory, Active its control law.
//!
//! Commands are applied in two steps so that the expensive part never runs
//! under the tick's lock: [`App::planner`] copies what a command needs (a
//! cheap copy), [`Planner::prepare`] validates the command and builds a new
//! control law if it needs one (pure; the modal design linearises the
//! plant), and [`App::commit`] installs the result (a copy), re-checking
//! the state it was prepared for. [`App::handle`] does all three.
//!
//! Determinism: every decision depends only on the configuration, the
//! commands committed, the `now_us`/[`SensorFrame`] passed to
//! [`App::tick`] and what board code reports between ticks
//! ([`App::count_overrun`], [`App::report_condition`],
//! [`App::raise_fault`]; the host runs and the QEMU firmware report
//! nothing); time steps are the nominal period. `now_us` is used only for
//! the watchdog, the homing stall/timeout windows, overrun counting (with
//! [`OverrunDetection::Timestamps`]) and the telemetry time stamp.

use delta_core::control::{AnyController, ControlError, ControlParams, Controller, Measurement, Strategy};
use delta_core::nalgebra::Vector3;
use delta_proto::haptic::{FLAG_HOMED, FLAG_SATURATED, FLAG_STALE};
use delta_proto::{
    Actuation, Command, FaultCode, HapticState, IdentPhase, IdentSample, Object, SceneRefusal, SensorFrame,
    Specs, Telemetry,
};

use crate::command::{Action, CommandError, Pending, Planner};
use crate::config::{ms_to_us, Config, ConfigError, HomingMode, OverrunDetection};
use crate::estimator::{Estimate, Estimator};
use crate::fault::FaultKind;
use crate::force_command::{render_force, Commanded, ForceInput};
use crate::homing::{Homing, HomingPhase, MoveStep};
use crate::identify::{tracking_force_n, IdentRun};
use crate::limits::Monitor;
use crate::local_model::LocalModel;
use crate::residual::ForceResidual;
use crate::stages::{NoClock, Stage, StageClock};
use crate::state::State;

/// A tick more than this many periods after the last one follows a gap.
const GAP_PERIODS: u64 = 4;

/// Result of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outputs {
    /// The motor drive (zero in every state but homing and Active).
    pub actuation: Actuation,
    /// Telemetry of the tick (its `state` is the state after the tick).
    pub telemetry: Telemetry,
}

/// The state machine's state with the data each state owns.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Mode {
    Boot,
    Homing(Homing),
    Idle,
    Active {
        strategy: Strategy,
        /// `None`: an application mode, rendered from the host's input.
        controller: Option<AnyController<f32>>,
    },
    Fault(FaultKind),
    Identifying(IdentRun),
}

impl Mode {
    fn state(&self) -> State {
        match self {
            Self::Boot => State::Boot,
            Self::Homing(h) => State::Homing(h.phase()),
            Self::Idle => State::Idle,
            Self::Active { strategy, .. } => State::Active(*strategy),
            Self::Fault(kind) => State::Fault(*kind),
            Self::Identifying(_) => State::Identifying,
        }
    }
}

/// What a state's tick produced.
struct Step {
    voltage_v: Vector3<f32>,
    reference_x_m: Vector3<f32>,
    reference_force_n: Vector3<f32>,
    passivity_dissipated_j: f32,
}

impl Step {
    fn zero(m: &Measurement<f32>) -> Self {
        Self::drive(Vector3::zeros(), m)
    }

    fn drive(voltage_v: Vector3<f32>, m: &Measurement<f32>) -> Self {
        Self {
            voltage_v,
            reference_x_m: m.configuration.x_m,
            reference_force_n: Vector3::zeros(),
            passivity_dissipated_j: 0.0,
        }
    }
}

/// The device controller. See the module documentation for the state
/// machine; [`App::tick`] once per period, [`App::handle`] (or
/// [`App::planner`] / [`Planner::prepare`] / [`App::commit`]) for each host
/// command.
#[derive(Debug, Clone, PartialEq)]
pub struct App {
    config: Config,
    estimator: Estimator,
    monitor: Monitor,
    residual: ForceResidual,
    mode: Mode,
    homed: bool,
    /// The last estimate was taken with the encoders referenced (false in
    /// the tick that homed by assumption: its estimate predates it).
    estimate_homed: bool,
    home_requested: bool,
    /// The first limit the last tick found violated (even while faulted):
    /// a fault cannot be cleared while its cause persists.
    cause: Option<FaultKind>,
    applied_v: Vector3<f32>,
    faults_total: u32,
    selected: Strategy,
    last_now_us: Option<u64>,
    /// A late tick reported by the board ([`App::count_overrun`]), for the
    /// next tick's overrun check.
    overrun_reported: bool,
    /// A fault condition the board reported for the next tick
    /// ([`App::report_condition`]).
    board_condition: Option<FaultKind>,
    last_heartbeat_us: u64,
    heartbeat_pending: bool,
    seq: u32,
    overruns: u32,
    fault_flags: u32,
    force_input: ForceInput,
    local_model: LocalModel,
    /// What the application mode rendered this tick.
    applied: Applied,
    haptic: HapticState,
    specs: Specs,
    /// The identification run's tick and phase of this tick, for its sample.
    ident_phase: Option<(u32, IdentPhase)>,
    ident_sample: Option<IdentSample>,
}

/// The force an application mode rendered in a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Applied {
    force_n: Vector3<f32>,
    saturated: bool,
    stale: bool,
}

impl Applied {
    const NONE: Applied = Applied {
        force_n: Vector3::new(0.0, 0.0, 0.0),
        saturated: false,
        stale: false,
    };
}

impl App {
    /// A controller in [`State::Boot`]. `config.control.sample_rate_hz` is
    /// replaced by `config.tick_rate_hz`. Offline.
    pub fn new(config: Config) -> Result<Self, ConfigError> {
        let mut config = config;
        config.control.sample_rate_hz = config.tick_rate_hz;
        config.validate()?;
        let estimator = Estimator::new(
            config.model.geometry,
            config.spec,
            config.derivative_cutoff_rad_per_s,
            config.tick_rate_hz,
        )
        .map_err(ConfigError::Filter)?;
        Ok(Self {
            estimator,
            monitor: Monitor::new(&config.limits, config.period_s()),
            residual: ForceResidual::new(
                &config.limits,
                config.period_s(),
                config.derivative_cutoff_rad_per_s,
                &config.friction.dry_nm,
            ),
            mode: Mode::Boot,
            homed: false,
            estimate_homed: false,
            home_requested: config.homing.home_on_boot,
            cause: None,
            applied_v: Vector3::zeros(),
            faults_total: 0,
            selected: config.initial_strategy,
            last_now_us: None,
            overrun_reported: false,
            board_condition: None,
            last_heartbeat_us: 0,
            heartbeat_pending: false,
            seq: 0,
            overruns: 0,
            fault_flags: 0,
            force_input: ForceInput::default(),
            local_model: LocalModel::default(),
            applied: Applied::NONE,
            haptic: HapticState::BOOT,
            specs: crate::specs::specs(&config),
            ident_phase: None,
            ident_sample: None,
            config,
        })
    }

    /// Force command mode: takes the host's force command `seq` (newest
    /// wins; older, repeated or non-finite ones are ignored and give
    /// false). It is rendered from the next tick on. Cheap.
    pub fn force_command(&mut self, seq: u32, force_n: [f32; 3]) -> bool {
        self.force_input.accept(seq, force_n)
    }

    /// Local model: writes `object` of `generation` into back slot `slot`
    /// (refused with [`SceneRefusal::TooMany`] for a slot that does not
    /// exist). Cheap.
    pub fn scene_object(
        &mut self,
        generation: u32,
        slot: u8,
        object: Object<f32>,
    ) -> Result<(), SceneRefusal> {
        if self.local_model.write(generation, slot, object) {
            Ok(())
        } else {
            Err(SceneRefusal::TooMany {
                max: delta_core::scene::MAX_OBJECTS as u8,
            })
        }
    }

    /// Local model: slots `0..count` of `generation` become the rendered
    /// scene at the next tick ([`LocalModel::commit`]).
    pub fn commit_scene(&mut self, generation: u32, count: u8) -> Result<(), SceneRefusal> {
        self.local_model.commit(generation, count)
    }

    /// The local model (the rendered scene and its generation).
    pub fn local_model(&self) -> &LocalModel {
        &self.local_model
    }

    /// The specifications record ([`crate::specs`], computed at
    /// construction).
    pub fn specs(&self) -> Specs {
        self.specs
    }

    /// The application-mode state of the last tick (position, velocity,
    /// forces, the newest command's number and age, the stale count, the
    /// scene generation).
    pub fn haptic_state(&self) -> HapticState {
        self.haptic
    }

    /// The `State` a device streams with this tick's telemetry: the
    /// [`App::haptic_state`] while an application mode (force command,
    /// local model) is Active, else none.
    pub fn streamed_state(&self) -> Option<HapticState> {
        matches!(self.state(), State::Active(s) if s.is_streaming()).then_some(self.haptic)
    }

    /// The fault the controller is in, as the wire reports it (code,
    /// detail), if any.
    pub fn fault_report(&self) -> Option<(FaultCode, u16)> {
        match self.state() {
            State::Fault(kind) => Some((kind.code(), kind.detail())),
            _ => None,
        }
    }

    /// The configuration (with the run-time parameters applied).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The control-law parameters in use (with the run-time parameters).
    pub fn control_params(&self) -> &ControlParams<f32> {
        &self.config.control
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.mode.state()
    }

    /// True once the encoders are referenced.
    pub fn is_homed(&self) -> bool {
        self.homed
    }

    /// The strategy the next Enable will run.
    pub fn selected_strategy(&self) -> Strategy {
        self.selected
    }

    /// The last tick's measurement (configuration, θ̇, ẋ, ẍ, F).
    pub fn measurement(&self) -> &Measurement<f32> {
        self.estimator.last()
    }

    /// Overruns counted since boot.
    pub fn overruns(&self) -> u32 {
        self.overruns
    }

    /// Faults raised since the last ClearFault ([`FaultCode::flag`] bits).
    pub fn fault_flags(&self) -> u32 {
        self.fault_flags
    }

    /// Enters [`State::Fault`] (used by board code for hardware faults,
    /// e.g. [`FaultKind::Actuator`]). An existing fault stays the state;
    /// its flag is added; an emergency stop always becomes the state. An
    /// encoder jump also forgets the homing (the counts' reference is
    /// lost), so ClearFault leads to Boot and a new Home.
    pub fn raise_fault(&mut self, kind: FaultKind) {
        if matches!(
            kind,
            FaultKind::EncoderJump { .. } | FaultKind::EncoderStuck { .. }
        ) {
            // The encoders' reference is lost: re-home after ClearFault.
            self.homed = false;
        }
        self.fault_flags |= kind.code().flag();
        self.faults_total = self.faults_total.saturating_add(1);
        if !matches!(self.mode, Mode::Fault(_)) || kind == FaultKind::EmergencyStop {
            self.mode = Mode::Fault(kind);
        }
    }

    /// Counts one late tick measured by the board (with
    /// [`OverrunDetection::Reported`]: e.g. the tick timer's pending flag
    /// was set again before the tick ended): added to [`App::overruns`] at
    /// once, and the next tick counts it in the run of late ticks that
    /// [`Limits::max_consecutive_overruns`](crate::Limits::max_consecutive_overruns)
    /// turns into [`FaultKind::Overrun`]; a tick without a report ends the
    /// run. Call it at most once per tick, between ticks. Meant for
    /// `Reported`: with [`OverrunDetection::Timestamps`] the tick times
    /// count as well, so a late tick seen both ways counts twice. Cheap.
    pub fn count_overrun(&mut self) {
        self.overruns = self.overruns.saturating_add(1);
        self.overrun_reported = true;
    }

    /// Reports a fault condition that only the board sees (its hardware
    /// break input, a force ADC that stopped delivering readings), for the
    /// next tick: that tick treats it as one of its own checks, i.e.
    /// raises it (the brake) and refuses a [`Command::ClearFault`]
    /// ([`CommandError::CausePersists`]) while it is reported. Call it
    /// before every tick for as long as the condition holds; when several
    /// are reported for one tick the first counts. Cheap.
    pub fn report_condition(&mut self, kind: FaultKind) {
        self.board_condition = self.board_condition.or(Some(kind));
    }

    /// Restarts the watchdog timer (at the next tick). Cheap.
    pub fn heartbeat(&mut self) {
        self.heartbeat_pending = true;
    }

    /// A copy of what preparing a command needs (cheap: take it under the
    /// tick's lock, prepare outside it).
    pub fn planner(&self) -> Planner {
        Planner {
            config: self.config,
            selected: self.selected,
            state: self.state(),
            cause: self.cause,
            x_m: self
                .estimate_homed
                .then_some(self.measurement().configuration.x_m),
        }
    }

    /// [`Planner::prepare`] on the current state.
    pub fn prepare(&self, command: &Command) -> Result<Pending, CommandError> {
        self.planner().prepare(command)
    }

    /// Installs a prepared command (a copy). Refused when the state changed
    /// since it was prepared so that it no longer applies (e.g. a fault
    /// came between an Enable's prepare and its commit).
    pub fn commit(&mut self, pending: Pending) -> Result<(), CommandError> {
        let not_allowed = CommandError::NotAllowed {
            state: self.state().id(),
        };
        match pending.action {
            Action::Select(s) => {
                if matches!(self.mode, Mode::Active { .. }) {
                    return Err(not_allowed);
                }
                self.selected = s;
            }
            Action::Enable { strategy, controller } => match self.mode {
                Mode::Idle => {
                    self.mode = Mode::Active { strategy, controller };
                    self.heartbeat_pending = true;
                }
                Mode::Active { .. } => {}
                _ => return Err(not_allowed),
            },
            Action::AlreadyActive => {
                if !matches!(self.mode, Mode::Active { .. }) {
                    return Err(not_allowed);
                }
            }
            Action::Disable => {
                if let Mode::Active { .. } | Mode::Identifying(_) = self.mode {
                    self.mode = Mode::Idle;
                }
            }
            Action::Identify(seed) => {
                if !matches!(self.mode, Mode::Idle) {
                    return Err(not_allowed);
                }
                let x = self.measurement().configuration.x_m;
                let home = self.config.spec.home_m;
                self.mode = Mode::Identifying(IdentRun::new(seed, x, home, &self.config.identify));
            }
            Action::EmergencyStop => self.raise_fault(FaultKind::EmergencyStop),
            Action::Home => match self.mode {
                Mode::Boot => self.home_requested = true,
                Mode::Idle => {
                    self.home_requested = true;
                    self.mode = Mode::Boot;
                }
                Mode::Homing(_) => {}
                _ => return Err(not_allowed),
            },
            Action::Configure { config, controller } => {
                if let (
                    Some((built_for, c)),
                    Mode::Active {
                        strategy,
                        controller: slot,
                    },
                ) = (controller, &mut self.mode)
                {
                    if built_for == *strategy {
                        *slot = c;
                    }
                }
                self.config = config;
            }
            Action::ClearFault => {
                if let Some(cause) = self.cause {
                    return Err(CommandError::CausePersists(cause));
                }
                if let Mode::Fault(_) = self.mode {
                    self.fault_flags = 0;
                    self.mode = if self.homed { Mode::Idle } else { Mode::Boot };
                    self.home_requested = self.config.homing.home_on_boot;
                }
            }
            Action::Nothing => {}
        }
        Ok(())
    }

    /// Prepares and commits `command`. Cheap except [`Command::Enable`]
    /// and a gain [`Command::SetParameter`] while Active, which build the
    /// control law (the modal design linearises the plant: in the firmware
    /// prepare outside the tick's lock instead).
    pub fn handle(&mut self, command: &Command) -> Result<(), CommandError> {
        let pending = self.prepare(command)?;
        self.commit(pending)
    }

    /// One control tick at time `now_us` (µs, monotonic) with the raw
    /// sensor readings `frame`: the overrun count, the estimate, the
    /// board's reported condition, the sensor plausibility and
    /// motor-temperature checks, the state's step, the
    /// voltage and current limits, the drive (the brake in Fault) and the
    /// telemetry. Bounded time (closed-form kinematics, no loops beyond the
    /// three joints); never panics.
    pub fn tick(&mut self, now_us: u64, frame: &SensorFrame) -> Outputs {
        self.tick_staged(now_us, frame, &mut NoClock)
    }

    /// [`App::tick`], reporting the end of each [`Stage`] to `clock`
    /// (per-stage timing on a board).
    pub fn tick_staged<C: StageClock>(&mut self, now_us: u64, frame: &SensorFrame, clock: &mut C) -> Outputs {
        let period = self.config.period_us();
        let elapsed_us = self.last_now_us.map(|last| now_us.saturating_sub(last));
        self.last_now_us = Some(now_us);
        if elapsed_us.is_some_and(|e| e > period.saturating_mul(GAP_PERIODS)) {
            // Ticks were missed (the host stalled): differences across the
            // gap are not one period's, so estimation and the sensor checks
            // start afresh instead of seeing a jump.
            self.estimator.restart();
            self.monitor.reset_sensors();
            self.residual.reset();
        }
        let timed_late = match self.config.overrun_detection {
            OverrunDetection::Timestamps => {
                let late = elapsed_us.is_some_and(|e| e.saturating_mul(2) > period.saturating_mul(3));
                if late {
                    self.overruns = self.overruns.saturating_add(1);
                }
                late
            }
            OverrunDetection::Reported => false,
        };
        // A late tick `count_overrun` reported (and counted already).
        let late = core::mem::take(&mut self.overrun_reported) || timed_late;
        let board = self.board_condition.take().map_or(Ok(()), Err);
        if self.heartbeat_pending {
            self.last_heartbeat_us = now_us;
            self.heartbeat_pending = false;
        }
        let est = self.estimator.update(frame, self.homed);
        self.estimate_homed = self.homed;
        clock.stage_done(Stage::Estimation);
        let m = est.measurement;
        self.local_model.switch();
        let commanded = self.force_input.tick(now_us, &self.config.force_command);
        self.applied = Applied::NONE;
        let limits = self.config.limits;
        let period_s = self.config.period_s();
        let rad_per_count = self.config.spec.rad_per_count();
        // Checks that hold in every state; their verdict is also the cause
        // a ClearFault must wait for.
        let sensors = self.monitor.sensors(&est, &limits, period_s, rad_per_count);
        let thermal = self.monitor.thermal(
            &self.applied_v,
            &m.theta_dot_rad_per_s,
            &self.config.spec.motor,
            &limits,
        );
        let overrun = self.monitor.overrun(late, &limits);
        let motion = if self.homed {
            Monitor::motion(&est, &limits)
        } else {
            Ok(())
        };
        // The model check, while Active only: there the motors follow the
        // model (in Idle and Fault they are off or braked, the arms may rest
        // on their stops; homing drives them into the stops).
        let model = match (&self.mode, est.kinematics, sensors) {
            (Mode::Active { .. }, Ok(()), Ok(())) => self.residual.check(
                &m.configuration,
                &m.theta_dot_rad_per_s,
                &self.applied_v,
                &m.force_n,
                &est.count_delta,
                &self.config.model,
                &self.config.spec,
                &limits,
                period_s,
            ),
            _ => {
                self.residual.reset();
                Ok(())
            }
        };
        let checks = board.and(sensors).and(thermal).and(overrun);
        self.cause = checks.and(motion).and(model).err();
        let step = checks.and_then(|()| match self.mode {
            Mode::Boot => {
                self.boot(now_us, frame);
                Ok(Step::zero(&m))
            }
            Mode::Homing(h) => match h.phase() {
                HomingPhase::Seek => self.seek(h, now_us, frame, &est),
                HomingPhase::Move => motion.and_then(|()| self.homing_move(h, now_us, &est)),
            },
            Mode::Idle => motion.map(|()| Step::zero(&m)),
            Mode::Active { .. } => motion
                .and(model)
                .and_then(|()| self.active(now_us, &est, &commanded)),
            Mode::Fault(_) => Ok(Step::zero(&m)),
            Mode::Identifying(_) => motion.and_then(|()| self.identifying(&est)),
        });
        let step = match step {
            Ok(s) if s.voltage_v.iter().all(|v| v.is_finite()) => s,
            Ok(_) => {
                self.raise_fault(FaultKind::Control(ControlError::NonFinite));
                Step::zero(&m)
            }
            Err(kind) => {
                self.raise_fault(kind);
                Step::zero(&m)
            }
        };
        clock.stage_done(Stage::Law);
        let faulted = matches!(self.mode, Mode::Fault(_));
        let voltage = if faulted {
            Vector3::zeros()
        } else {
            Monitor::limit_output(
                &step.voltage_v,
                &m.theta_dot_rad_per_s,
                &self.config.spec.motor,
                &limits,
            )
        };
        self.applied_v = voltage;
        let spec = &self.config.spec;
        let actuation = if faulted {
            Actuation::BRAKE
        } else {
            Actuation::duty([
                spec.voltage_to_duty(voltage.x),
                spec.voltage_to_duty(voltage.y),
                spec.voltage_to_duty(voltage.z),
            ])
        };
        let telemetry = Telemetry {
            seq: self.seq,
            time_us: now_us,
            theta_rad: m.configuration.theta_rad.into(),
            x_m: m.configuration.x_m.into(),
            force_n: m.force_n.into(),
            voltage_v: voltage.into(),
            reference_x_m: step.reference_x_m.into(),
            reference_force_n: step.reference_force_n.into(),
            state: self.state().id(),
            fault_flags: self.fault_flags,
            overruns: self.overruns,
            faults_total: self.faults_total,
            passivity_dissipated_j: step.passivity_dissipated_j,
        };
        self.haptic = self.haptic_of(&telemetry, &m, faulted);
        self.ident_sample = self.ident_phase.take().map(|(tick, phase)| IdentSample {
            seq: self.seq,
            tick,
            phase,
            encoder_counts: frame.encoder_counts,
            force_counts: frame.force_counts,
            voltage_v: voltage.into(),
        });
        self.seq = self.seq.wrapping_add(1);
        clock.stage_done(Stage::Output);
        Outputs { actuation, telemetry }
    }

    /// The identification sample of the last tick (`Some` in every tick
    /// the identification mode ran, [`crate::identify`]), for the session
    /// to stream.
    pub fn ident_sample(&self) -> Option<IdentSample> {
        self.ident_sample
    }

    /// One tick of the identification run: the reference of its phase,
    /// the bounded tracking force with gravity compensation, each voltage
    /// within ±`identify.max_voltage_v`; Idle after the last sample.
    fn identifying(&mut self, est: &Estimate) -> Result<Step, FaultKind> {
        let Mode::Identifying(run) = &mut self.mode else {
            return Ok(Step::zero(&est.measurement));
        };
        let m = &est.measurement;
        let cfg = self.config.identify;
        let tick = run.tick();
        let target = run.advance(self.config.period_s());
        self.ident_phase = Some((tick, target.phase));
        if target.phase == IdentPhase::Done {
            self.mode = Mode::Idle;
            return Ok(Step::zero(m));
        }
        let force = tracking_force_n(&target, &m.configuration.x_m, &m.x_dot_m_per_s, &cfg);
        let r = render_force(
            &m.configuration,
            &m.theta_dot_rad_per_s,
            &force,
            true,
            &self.config.model,
            &self.config.spec,
            &self.config.limits,
        )
        .map_err(|e| FaultKind::Control(ControlError::Dynamics(e)))?;
        let u = cfg.max_voltage_v;
        Ok(Step {
            // max/min, not clamp: clamp's assertion formats floats (10 kB
            // of flash); a NaN stays NaN and faults below.
            voltage_v: r.voltage_v.map(|v| v.max(-u).min(u)),
            reference_x_m: target.x_m,
            reference_force_n: r.force_n,
            passivity_dissipated_j: 0.0,
        })
    }

    /// The last tick's force residual, the filtered force reading minus the
    /// model's estimate of the handle force, N ([`crate::residual`]; `None`
    /// while the check does not run: not Active, or off).
    pub fn force_residual_n(&self) -> Option<Vector3<f32>> {
        self.residual.residual_n()
    }

    /// The last tick's unexplained joint torque, N·m, the stuck-encoder
    /// check's input ([`ForceResidual::unexplained_nm`]; `None` while the
    /// check does not run).
    pub fn unexplained_torque_nm(&self) -> Option<Vector3<f32>> {
        self.residual.unexplained_nm()
    }

    /// Estimated winding temperature rise of each motor, K (I²t model).
    pub fn winding_rise_k(&self) -> [f32; 3] {
        self.monitor.winding_rise_k()
    }

    fn boot(&mut self, now_us: u64, frame: &SensorFrame) {
        if !self.home_requested {
            return;
        }
        self.home_requested = false;
        match self.config.homing.mode {
            HomingMode::AssumeAtPower { theta_rad } => {
                self.estimator.set_reference(frame.encoder_counts, theta_rad);
                self.homed = true;
                self.mode = Mode::Idle;
            }
            HomingMode::UpperStop => {
                self.homed = false;
                self.mode = Mode::Homing(Homing::new(now_us, frame.encoder_counts));
            }
        }
    }

    fn seek(
        &mut self,
        mut h: Homing,
        now_us: u64,
        frame: &SensorFrame,
        est: &Estimate,
    ) -> Result<Step, FaultKind> {
        let m = &est.measurement;
        let step = h.seek(&self.config, now_us, frame, m)?;
        if step.at_stops {
            let stop = self.config.spec.upper_stop_rad;
            self.estimator.set_reference(frame.encoder_counts, [stop; 3]);
            self.homed = true;
        }
        self.mode = Mode::Homing(h);
        Ok(Step::drive(step.voltage_v, m))
    }

    fn homing_move(&mut self, mut h: Homing, now_us: u64, est: &Estimate) -> Result<Step, FaultKind> {
        let m = &est.measurement;
        match h.step_move(&self.config, now_us, m)? {
            MoveStep::AtHome => {
                self.mode = Mode::Idle;
                Ok(Step::zero(m))
            }
            MoveStep::Drive {
                voltage_v,
                reference_x_m,
            } => {
                self.mode = Mode::Homing(h);
                Ok(Step {
                    voltage_v,
                    reference_x_m,
                    reference_force_n: Vector3::zeros(),
                    passivity_dissipated_j: 0.0,
                })
            }
        }
    }

    fn haptic_of(&self, t: &Telemetry, m: &Measurement<f32>, faulted: bool) -> HapticState {
        let applied = if faulted { Applied::NONE } else { self.applied };
        let flags = [
            (applied.saturated, FLAG_SATURATED),
            (applied.stale, FLAG_STALE),
            (self.homed, FLAG_HOMED),
        ]
        .iter()
        .fold(0, |f, &(on, bit)| if on { f | bit } else { f });
        HapticState {
            seq: t.seq,
            time_us: t.time_us,
            x_m: t.x_m,
            x_dot_m_per_s: m.x_dot_m_per_s.into(),
            force_n: t.force_n,
            applied_force_n: applied.force_n.into(),
            state: t.state,
            fault_flags: t.fault_flags,
            command_seq: self.force_input.seq(),
            command_age_us: self.force_input.age_us(t.time_us),
            stale_count: self.force_input.stale_count(),
            scene_generation: self.local_model.generation(),
            flags,
        }
    }

    /// The application modes' tick: the command's (or the scene's) force
    /// through the shared output stage ([`render_force`]).
    fn application(
        &mut self,
        strategy: Strategy,
        est: &Estimate,
        commanded: &Commanded,
    ) -> Result<Step, FaultKind> {
        let m = &est.measurement;
        let (force, stale) = match strategy {
            Strategy::LocalModel => (
                self.local_model.force_n(&m.configuration.x_m, &m.x_dot_m_per_s),
                false,
            ),
            _ => (commanded.force_n, commanded.stale),
        };
        let r = render_force(
            &m.configuration,
            &m.theta_dot_rad_per_s,
            &force,
            self.config.control.gravity_compensation,
            &self.config.model,
            &self.config.spec,
            &self.config.limits,
        )
        .map_err(|e| FaultKind::Control(ControlError::Dynamics(e)))?;
        let friction_v = self.friction_v(m);
        self.applied = Applied {
            force_n: r.force_n,
            saturated: r.saturated,
            stale,
        };
        Ok(Step {
            voltage_v: r.voltage_v + friction_v,
            reference_x_m: m.configuration.x_m,
            reference_force_n: force,
            passivity_dissipated_j: 0.0,
        })
    }

    /// The friction compensation of a rendering strategy's tick
    /// ([`crate::friction`]), V.
    fn friction_v(&self, m: &Measurement<f32>) -> Vector3<f32> {
        self.config
            .friction
            .voltage_v(&m.configuration, &m.theta_dot_rad_per_s, &m.force_n)
    }

    fn active(&mut self, now_us: u64, est: &Estimate, commanded: &Commanded) -> Result<Step, FaultKind> {
        let dt = self.config.period_s();
        let Mode::Active { strategy, controller } = &mut self.mode else {
            return Ok(Step::zero(&est.measurement));
        };
        let strategy = *strategy;
        let timeout = self.config.link_timeout_ms(strategy);
        if self.config.require_heartbeat
            && timeout > 0
            && now_us.saturating_sub(self.last_heartbeat_us) > ms_to_us(timeout)
        {
            return Err(FaultKind::LinkLost);
        }
        let Some(controller) = controller else {
            return self.application(strategy, est, commanded);
        };
        let cmd = controller
            .step(&est.measurement, dt)
            .map_err(FaultKind::Control)?;
        let m = &est.measurement;
        // The friction compensation, and the impedance strategy's joint stops.
        let added_v = match strategy {
            Strategy::Impedance => {
                self.friction_v(m)
                    + self
                        .config
                        .stops
                        .voltage_v(&m.configuration.theta_rad, &m.theta_dot_rad_per_s)
            }
            Strategy::Admittance | Strategy::Force | Strategy::Modal => self.friction_v(m),
            _ => Vector3::zeros(),
        };
        Ok(Step {
            voltage_v: cmd.voltage_v + added_v,
            reference_x_m: cmd.reference_x_m,
            reference_force_n: cmd.reference_force_n,
            passivity_dissipated_j: cmd.passivity_dissipated_j,
        })
    }
}
