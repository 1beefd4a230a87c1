//! Static configuration of the device (all SI units, unit in every name).
//! The electrical interface (counts, gear, ADC scale, PWM, supply, stops,
//! home) is the [`DeviceSpec`] the plant simulator is built from too.

use core::fmt;

use delta_core::control::{ControlError, ControlParams, Strategy};
use delta_core::dynamics::{DeltaModel, DynamicsError};
use delta_core::filters::{DerivativeEstimator, FilterError};
use delta_core::validate::{self, Invalid, Requirement};
use delta_proto::{DeviceSpec, SpecError};

use crate::force_command::ForceCommandConfig;
use crate::friction::FrictionCompensation;
use crate::identify::IdentifyConfig;
use crate::joint_stops::JointStops;
use crate::limits::Limits;

/// How [`App::tick`](crate::App::tick) learns that a tick started late
/// (an overrun, counted in [`Telemetry::overruns`](delta_proto::Telemetry::overruns);
/// [`Limits::max_consecutive_overruns`] in a row are a fault).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum OverrunDetection {
    /// From the tick times: a tick whose `now_us` comes more than 1.5
    /// periods after the previous tick's was late (the default; the host's
    /// in-process runs and the QEMU firmware).
    #[default]
    Timestamps,
    /// The board measures lateness in hardware (the STM32 board: its tick
    /// timer's pending flag set again before the tick ended) and reports
    /// each late tick with [`App::count_overrun`](crate::App::count_overrun);
    /// `now_us` plays no part in it.
    Reported,
}

/// How the encoders are referenced (their counts are relative).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum HomingMode {
    /// Drive every arm with [`HomingConfig::voltage_v`] (θ increasing: the
    /// links tilt outwards, helped by gravity) until it stalls against the
    /// upper mechanical stop at [`DeviceSpec::upper_stop_rad`], reference
    /// the encoder there, then move to [`DeviceSpec::home_m`].
    UpperStop,
    /// Bench tests: the device was at a known pose at power-up; the first
    /// tick's counts are referenced to `theta_rad` and the device goes from
    /// Boot straight to Idle, without moving.
    AssumeAtPower {
        /// Joint angles at power-up, rad.
        theta_rad: [f32; 3],
    },
}

/// Homing (encoder referencing) settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomingConfig {
    /// How to reference the encoders (default [`HomingMode::UpperStop`]).
    pub mode: HomingMode,
    /// Start homing at the first tick (false: nothing moves until the host
    /// sends [`delta_proto::Command::Home`]).
    pub home_on_boot: bool,
    /// Constant motor voltage while seeking the stop, V (> 0: towards the
    /// upper stop; default 1.0 V).
    pub voltage_v: f32,
    /// Voltage that confirms a stall, V (3.0; ≥ `voltage_v`): an arm that
    /// stops under `voltage_v` is pushed with this for another
    /// [`HomingConfig::stall_ms`]; only an arm that stays put under it is at
    /// the stop (one that moves was held by its load and seeks on at this
    /// voltage). α·3 V = 0.095 N·m exceeds the largest gravity torque on a
    /// joint within the stops, 0.075 N·m (θ = (0, 1.0, 1.45) rad: one arm
    /// down, the others up, where 1 V cannot lift it), plus the dry
    /// friction; at the stop it is 0.7 A, below the continuous current.
    pub confirm_voltage_v: f32,
    /// An arm is stalled when its count moved by at most
    /// [`HomingConfig::stall_counts`] for this long, ms (100).
    pub stall_ms: u32,
    /// Count change tolerated during a stall window, counts (1).
    pub stall_counts: u32,
    /// Give up seeking after this long, ms (10 000) → fault.
    pub seek_timeout_ms: u32,
    /// Duration of the quintic joint move from the stop to home, s (1.5).
    pub move_duration_s: f32,
    /// Homing ends (→ Idle) once |x − home| is below this after the move, m
    /// (0.5 mm).
    pub home_tolerance_m: f32,
    /// Time allowed after the move to come within the tolerance, ms (2000)
    /// → fault [`crate::FaultKind::HomingTimeout`] (the device stays homed).
    pub settle_timeout_ms: u32,
    /// Integral gain added to the computed-torque move against dry friction,
    /// V per rad·s (0 disables it; default 300).
    pub integral_v_per_rad_s: f32,
    /// Clamp of the integral voltage, V (1.0, about twice the dry friction).
    pub integral_limit_v: f32,
    /// K_p of the computed-torque move, 1/s² (2500: ω_n = 50 rad/s).
    pub kp_per_s2: f32,
    /// K_d of the computed-torque move, 1/s (100: critically damped).
    pub kd_per_s: f32,
}

impl Default for HomingConfig {
    fn default() -> Self {
        Self {
            mode: HomingMode::UpperStop,
            home_on_boot: false,
            voltage_v: 1.0,
            confirm_voltage_v: 3.0,
            stall_ms: 100,
            stall_counts: 1,
            seek_timeout_ms: 10_000,
            move_duration_s: 1.5,
            home_tolerance_m: 0.0005,
            settle_timeout_ms: 2000,
            integral_v_per_rad_s: 300.0,
            integral_limit_v: 1.0,
            kp_per_s2: 2500.0,
            kd_per_s: 100.0,
        }
    }
}

/// Everything the device needs to know, SI units. `Default` is the
/// dissertation's device ([`DeviceSpec::default`]: 512-line encoders on
/// the motor shafts, 6.3:1 gearboxes, 12 V, 0.01 N/count) at 1 kHz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Control tick rate, Hz (1000). Also the rate the control laws'
    /// compensators are discretised at (overrides
    /// `control.sample_rate_hz`); every tick uses the nominal period
    /// 1/rate as its time step.
    pub tick_rate_hz: f32,
    /// The electrical interface: encoder counts per motor revolution, motor
    /// and gearbox (gear ratio, supply voltage), force ADC scale and tare,
    /// duty full scale, stops, home.
    pub spec: DeviceSpec<f32>,
    /// Cut-off of the filtered derivatives (θ̇, θ̈, ẍ), rad/s (200, 7.3).
    pub derivative_cutoff_rad_per_s: f32,
    /// The safety limits checked every tick.
    pub limits: Limits,
    /// Fault ([`crate::FaultKind::LinkLost`]) when no valid host frame or
    /// heartbeat arrives for [`Config::watchdog_timeout_ms`] while Active
    /// (true; the simulator sets it false for lockstep runs).
    pub require_heartbeat: bool,
    /// Link timeout, ms (200; 0 disables the watchdog).
    pub watchdog_timeout_ms: u32,
    /// Link timeout in the streaming modes (force command, local model),
    /// ms (50; 0 disables). The host streams every tick there, so a
    /// silence this long means it is gone. The force of a stopped haptic
    /// loop is already zero by then: a command older than
    /// `force_command.max_age_ms` (10) ramps to zero over 10 ms, with
    /// gravity compensation kept. 10 ms faulted a desktop host's ordinary
    /// scheduling stalls (7-11 ms measured under load by `host-sim
    /// emulate`: the unchanged SDK loop faulted in 3 of 6 runs).
    pub streaming_watchdog_timeout_ms: u32,
    /// Where tick overruns are measured ([`OverrunDetection::Timestamps`]).
    pub overrun_detection: OverrunDetection,
    /// Homing settings.
    pub homing: HomingConfig,
    /// Strategy selected at boot (impedance).
    pub initial_strategy: Strategy,
    /// Mechanism model (geometry, inertia, gravity).
    pub model: DeltaModel<f32>,
    /// Parameters of the control laws.
    pub control: ControlParams<f32>,
    /// The force command mode (command age, stale ramp).
    pub force_command: ForceCommandConfig,
    /// The identification mode's trajectory and bounds.
    pub identify: IdentifyConfig,
    /// Per-leg friction compensation of the rendering strategies
    /// ([`crate::friction`]; default: the spec's motor on every leg,
    /// disabled; `host-sim` enables it when `--params` gives per-leg
    /// friction, e.g. `identified.toml`).
    pub friction: FrictionCompensation,
    /// The rendered joint stops of the impedance strategy
    /// ([`crate::joint_stops`]; default [`JointStops::of_device`]).
    pub stops: JointStops,
}

impl Default for Config {
    fn default() -> Self {
        Self::from_spec(
            DeviceSpec::default(),
            DeltaModel::default(),
            ControlParams::default(),
        )
    }
}

/// Why a [`Config`] was rejected; keeps the cause.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ConfigError {
    /// A field of the configuration is out of range; named.
    Invalid(Invalid),
    /// The device spec is invalid.
    Spec(SpecError),
    /// The mechanism model is invalid.
    Model(DynamicsError),
    /// The control-law parameters are invalid.
    Control(ControlError),
    /// The derivative filters cannot be built at this rate.
    Filter(FilterError),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid(e) => write!(f, "config: {e}"),
            Self::Spec(e) => write!(f, "config: {e}"),
            Self::Model(e) => write!(f, "config: model: {e}"),
            Self::Control(e) => write!(f, "config: control: {e}"),
            Self::Filter(e) => write!(f, "config: derivative filter: {e}"),
        }
    }
}

impl core::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Invalid(e) => Some(e),
            Self::Spec(e) => Some(e),
            Self::Model(e) => Some(e),
            Self::Control(e) => Some(e),
            Self::Filter(e) => Some(e),
        }
    }
}

impl From<Invalid> for ConfigError {
    fn from(e: Invalid) -> Self {
        Self::Invalid(e)
    }
}

impl Config {
    /// The configuration of a device with the interface `spec`, the
    /// mechanism `model` and the control laws `control`; every other
    /// setting at its default.
    pub fn from_spec(spec: DeviceSpec<f32>, model: DeltaModel<f32>, control: ControlParams<f32>) -> Self {
        Self {
            tick_rate_hz: 1000.0,
            spec,
            derivative_cutoff_rad_per_s: DerivativeEstimator::<f32>::dissertation_cutoff_rad_per_s(),
            limits: Limits {
                max_voltage_v: spec.motor.supply_v,
                ..Limits::default()
            },
            require_heartbeat: true,
            watchdog_timeout_ms: 200,
            streaming_watchdog_timeout_ms: 50,
            overrun_detection: OverrunDetection::Timestamps,
            homing: HomingConfig::default(),
            initial_strategy: Strategy::Impedance,
            model,
            control,
            force_command: ForceCommandConfig::default(),
            identify: IdentifyConfig::default(),
            friction: FrictionCompensation::of_motor(&spec.motor),
            stops: JointStops::of_device(&spec, &model, &control),
        }
    }

    /// The link timeout while `strategy` is Active, ms (0: none):
    /// [`Config::streaming_watchdog_timeout_ms`] in the streaming modes,
    /// [`Config::watchdog_timeout_ms`] otherwise.
    pub fn link_timeout_ms(&self, strategy: Strategy) -> u32 {
        if strategy.is_streaming() {
            self.streaming_watchdog_timeout_ms
        } else {
            self.watchdog_timeout_ms
        }
    }

    /// Nominal tick period, s.
    pub fn period_s(&self) -> f32 {
        1.0 / self.tick_rate_hz
    }

    /// Nominal tick period, µs (rounded down).
    pub fn period_us(&self) -> u64 {
        // Validated: 1 ≤ tick_rate_hz ≤ 100 kHz, so this is 10..=1e6.
        (1.0e6 / self.tick_rate_hz) as u64
    }

    /// Checks ranges. Offline / at start-up.
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate::in_range("tick_rate_hz", self.tick_rate_hz, 1.0, 100_000.0)?;
        self.spec.validate().map_err(ConfigError::Spec)?;
        validate::positive("derivative_cutoff_rad_per_s", self.derivative_cutoff_rad_per_s)?;
        self.model.validate().map_err(ConfigError::Model)?;
        self.control.validate().map_err(ConfigError::Control)?;
        self.limits.validate(self.spec.motor.supply_v)?;
        // The observer's step a = K_o dt must stay well below 1.
        validate::in_range(
            "limits.force_model_bandwidth_rad_per_s",
            self.limits.force_model_bandwidth_rad_per_s,
            f32::MIN_POSITIVE,
            0.5 * self.tick_rate_hz,
        )?;
        self.force_command.validate()?;
        self.friction.validate()?;
        self.stops.validate()?;
        if !self.identify.is_valid() {
            return Err(Invalid::new("identify", Requirement::Positive).into());
        }
        let h = &self.homing;
        validate::in_range(
            "homing.voltage_v",
            h.voltage_v,
            f32::MIN_POSITIVE,
            self.limits.max_voltage_v,
        )?;
        validate::in_range(
            "homing.confirm_voltage_v",
            h.confirm_voltage_v,
            h.voltage_v,
            self.limits.max_voltage_v,
        )?;
        if h.stall_ms == 0 {
            return Err(Invalid::new("homing.stall_ms", Requirement::Positive).into());
        }
        validate::positive("homing.move_duration_s", h.move_duration_s)?;
        validate::positive("homing.home_tolerance_m", h.home_tolerance_m)?;
        for (name, v) in [
            ("homing.integral_v_per_rad_s", h.integral_v_per_rad_s),
            ("homing.integral_limit_v", h.integral_limit_v),
            ("homing.kp_per_s2", h.kp_per_s2),
            ("homing.kd_per_s", h.kd_per_s),
        ] {
            validate::non_negative(name, v)?;
        }
        if let HomingMode::AssumeAtPower { theta_rad } = h.mode {
            for v in theta_rad {
                validate::finite("homing.mode.theta_rad", v)?;
            }
        }
        Ok(())
    }
}

/// Milliseconds to microseconds.
pub(crate) fn ms_to_us(ms: u32) -> u64 {
    u64::from(ms) * 1000
}
