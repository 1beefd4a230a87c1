//! The messages: [`HostMsg`] (host → device) and [`DeviceMsg`] (device →
//! host), with the small enums they carry.
//!
//! Postcard encodes an enum as its variant index (a varint, one byte here)
//! followed by the fields in order: integers as (zig-zag) varints, `f32` as
//! 4 bytes little-endian, `u8` as one byte, arrays without a length. **The
//! variant order is the wire format**: append new variants at the end and bump
//! [`PROTOCOL_VERSION`]'s minor (new optional use) or major (changed layout).

use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::error::ProtoError;

/// Version of the wire protocol, exchanged in [`HostMsg::Hello`] and
/// [`DeviceMsg::HelloReply`].
///
/// Its layout (two bytes: major, minor) and its place right after the tag of
/// variant 0 are frozen for every version, so that any peer can read it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ProtocolVersion {
    /// Incompatible changes (message layout); peers must agree on it.
    pub major: u8,
    /// Compatible additions; peers may differ.
    pub minor: u8,
}

impl ProtocolVersion {
    /// True when a peer announcing `self` can talk to one announcing `other`
    /// (same major version).
    pub const fn is_compatible_with(self, other: ProtocolVersion) -> bool {
        self.major == other.major
    }
}

/// The protocol version this crate implements: 1.0.
pub const PROTOCOL_VERSION: ProtocolVersion = ProtocolVersion { major: 1, minor: 0 };

/// Full scale of [`DeviceMsg::ActuationFrame::duty`]: ±10000 = ±100.00 %
/// PWM duty (sign = direction).
pub const DUTY_FULL_SCALE: i16 = 10_000;

/// Control strategy selected with [`HostMsg::SelectStrategy`]; the same set
/// and names as `delta_core::control::Strategy` (this crate does not depend
/// on `delta-core`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum StrategyId {
    /// Impedance control (dissertation 5.1, 7.1).
    Impedance = 0,
    /// Admittance control (5.2, 7.2).
    Admittance = 1,
    /// Force control (7.3).
    Force = 2,
    /// Modal (multivariable pole placement) control (7.4).
    Modal = 3,
    /// Computed torque along a joint trajectory.
    ComputedTorque = 4,
    /// PD with gravity compensation.
    PdGravity = 5,
}

impl StrategyId {
    /// All strategies, in wire order (index = `as u8`).
    pub const ALL: [StrategyId; 6] = [
        StrategyId::Impedance,
        StrategyId::Admittance,
        StrategyId::Force,
        StrategyId::Modal,
        StrategyId::ComputedTorque,
        StrategyId::PdGravity,
    ];

    /// Kebab-case name: "impedance", "admittance", "force", "modal",
    /// "computed-torque", "pd-gravity".
    pub const fn name(self) -> &'static str {
        match self {
            Self::Impedance => "impedance",
            Self::Admittance => "admittance",
            Self::Force => "force",
            Self::Modal => "modal",
            Self::ComputedTorque => "computed-torque",
            Self::PdGravity => "pd-gravity",
        }
    }

    /// Parses a [`StrategyId::name`] (exact match).
    pub fn from_name(name: &str) -> Option<StrategyId> {
        Self::ALL.iter().copied().find(|s| s.name() == name)
    }

    /// The strategy with wire index `id`, if any.
    pub fn from_u8(id: u8) -> Option<StrategyId> {
        Self::ALL.get(usize::from(id)).copied()
    }
}

impl core::fmt::Display for StrategyId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A run-time parameter set with [`HostMsg::SetParameter`]; the value is an
/// `f32` in the unit that ends the variant's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum ParamId {
    /// Wall stiffness K of the impedance wall scene, effort unit per m
    /// (V/m with voltage output, 8·10⁴ in 7.1).
    WallStiffnessPerM = 0,
    /// Wall damping C of the impedance wall scene, effort unit · s/m
    /// (V·s/m, 4000 in 7.1).
    WallDampingSPerM = 1,
    /// Height z of the horizontal wall, m (0.086).
    HorizontalWallZM = 2,
    /// Position y of the vertical wall, m (0.01).
    VerticalWallYM = 3,
    /// m_v: virtual mass of the admittance environment, kg (0.05).
    VirtualMassKg = 4,
    /// K_v: wall stiffness of the admittance environment, N/m (80000).
    VirtualStiffnessNPerM = 5,
    /// b_v: wall damping of the admittance environment, N·s/m (100).
    VirtualDampingNSPerM = 6,
    /// Motor voltage limit (symmetric clamp), V.
    VoltageLimitV = 7,
    /// Host heartbeat watchdog timeout, ms (0 disables the watchdog).
    WatchdogTimeoutMs = 8,
    /// Gravity compensation of the task-space laws: 0 = off, any other
    /// value = on.
    GravityCompensation = 9,
    /// K_p of PD + gravity, N·m/rad.
    PdKpNmPerRad = 10,
    /// K_d of PD + gravity, N·m·s/rad.
    PdKdNmSPerRad = 11,
    /// K_p of computed torque, 1/s².
    ComputedTorqueKpPerS2 = 12,
    /// K_d of computed torque, 1/s.
    ComputedTorqueKdPerS = 13,
}

impl ParamId {
    /// All parameters, in wire order (index = `as u8`).
    pub const ALL: [ParamId; 14] = [
        ParamId::WallStiffnessPerM,
        ParamId::WallDampingSPerM,
        ParamId::HorizontalWallZM,
        ParamId::VerticalWallYM,
        ParamId::VirtualMassKg,
        ParamId::VirtualStiffnessNPerM,
        ParamId::VirtualDampingNSPerM,
        ParamId::VoltageLimitV,
        ParamId::WatchdogTimeoutMs,
        ParamId::GravityCompensation,
        ParamId::PdKpNmPerRad,
        ParamId::PdKdNmSPerRad,
        ParamId::ComputedTorqueKpPerS2,
        ParamId::ComputedTorqueKdPerS,
    ];

    /// Kebab-case name for command lines and config files, e.g.
    /// "wall-stiffness", "virtual-mass".
    pub const fn name(self) -> &'static str {
        match self {
            Self::WallStiffnessPerM => "wall-stiffness",
            Self::WallDampingSPerM => "wall-damping",
            Self::HorizontalWallZM => "horizontal-wall-z",
            Self::VerticalWallYM => "vertical-wall-y",
            Self::VirtualMassKg => "virtual-mass",
            Self::VirtualStiffnessNPerM => "virtual-stiffness",
            Self::VirtualDampingNSPerM => "virtual-damping",
            Self::VoltageLimitV => "voltage-limit",
            Self::WatchdogTimeoutMs => "watchdog-timeout",
            Self::GravityCompensation => "gravity-compensation",
            Self::PdKpNmPerRad => "pd-kp",
            Self::PdKdNmSPerRad => "pd-kd",
            Self::ComputedTorqueKpPerS2 => "computed-torque-kp",
            Self::ComputedTorqueKdPerS => "computed-torque-kd",
        }
    }

    /// Unit of the value, as text ("" for flags).
    pub const fn unit(self) -> &'static str {
        match self {
            Self::WallStiffnessPerM => "1/m",
            Self::WallDampingSPerM => "s/m",
            Self::HorizontalWallZM | Self::VerticalWallYM => "m",
            Self::VirtualMassKg => "kg",
            Self::VirtualStiffnessNPerM => "N/m",
            Self::VirtualDampingNSPerM => "N*s/m",
            Self::VoltageLimitV => "V",
            Self::WatchdogTimeoutMs => "ms",
            Self::GravityCompensation => "",
            Self::PdKpNmPerRad => "N*m/rad",
            Self::PdKdNmSPerRad => "N*m*s/rad",
            Self::ComputedTorqueKpPerS2 => "1/s^2",
            Self::ComputedTorqueKdPerS => "1/s",
        }
    }

    /// Parses a [`ParamId::name`] (exact match).
    pub fn from_name(name: &str) -> Option<ParamId> {
        Self::ALL.iter().copied().find(|p| p.name() == name)
    }

    /// The parameter with wire index `id`, if any.
    pub fn from_u8(id: u8) -> Option<ParamId> {
        Self::ALL.get(usize::from(id)).copied()
    }
}

impl core::fmt::Display for ParamId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// The board a device runs on, reported in [`DeviceMsg::HelloReply`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum BoardId {
    /// STM32F407 (Cortex-M4F) hardware.
    Stm32f407 = 0,
    /// The firmware under QEMU (`mps2-an386`).
    Qemu = 1,
    /// The controller running in-process on the host (simulation).
    Host = 2,
}

/// Kind of a [`DeviceMsg::FaultReport`]; the meaning of its `detail` is given
/// per variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum FaultKind {
    /// No heartbeat from the host within the watchdog timeout; detail:
    /// milliseconds since the last one (saturated).
    Watchdog = 0,
    /// Emergency stop (host message or local input); detail: 0 = host, 1 =
    /// local input.
    EmergencyStop = 1,
    /// A joint left its allowed range; detail: joint index 0-2.
    JointLimit = 2,
    /// The end effector left the allowed workspace; detail: 0.
    WorkspaceLimit = 3,
    /// Encoder reading implausible (jump, stuck); detail: joint index 0-2.
    Encoder = 4,
    /// Force sensor reading implausible or saturated; detail: axis 0-2.
    ForceSensor = 5,
    /// Control tick overran its period; detail: overrun count (saturated).
    Overrun = 6,
    /// Forward kinematics failed (no assembly); detail: 0.
    Kinematics = 7,
    /// Link errors exceeded a limit; detail: errors counted (saturated).
    Link = 8,
    /// Anything else; detail: implementation defined.
    Internal = 9,
}

/// Host → device messages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum HostMsg {
    /// Opens a session; the device answers with [`DeviceMsg::HelloReply`]
    /// (also when the versions do not match, so that the host can report
    /// it). Must stay variant 0 with the version first.
    Hello {
        /// The host's [`PROTOCOL_VERSION`].
        protocol_version: ProtocolVersion,
        /// Sequence number the host's next [`HostMsg::SensorFrame`] will
        /// carry.
        host_seq: u32,
    },
    /// Selects the control strategy (device must be disabled).
    SelectStrategy(StrategyId),
    /// Sets one run-time parameter.
    SetParameter {
        /// Which parameter.
        id: ParamId,
        /// New value, in the unit of `id`.
        value: f32,
    },
    /// Enables the motors (leaves the safe state).
    Enable,
    /// Disables the motors (zero duty).
    Disable,
    /// Keeps the device's watchdog from tripping.
    Heartbeat,
    /// Immediate stop: zero duty and latch a fault until re-enabled.
    EmergencyStop,
    /// Processor in the loop: one tick of simulated sensor readings.
    SensorFrame {
        /// Tick sequence number (wrapping); the device echoes it in its
        /// [`DeviceMsg::ActuationFrame`].
        seq: u32,
        /// Raw encoder counts of the three actuated joints.
        encoder_counts: [i32; 3],
        /// Raw force sensor ADC counts (X, Y, Z).
        force_counts: [i16; 3],
    },
}

/// Device → host messages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DeviceMsg {
    /// Answer to [`HostMsg::Hello`]. Must stay variant 0 with the version
    /// first.
    HelloReply {
        /// The device's [`PROTOCOL_VERSION`].
        protocol_version: ProtocolVersion,
        /// Firmware version, `[major, minor, patch]`.
        firmware_version: [u8; 3],
        /// Board the firmware runs on.
        board: BoardId,
        /// Control tick rate, Hz.
        tick_rate_hz: u32,
    },
    /// Periodic state report (decimated from the control tick).
    Telemetry {
        /// Telemetry sequence number (wrapping).
        seq: u32,
        /// Device time, µs since boot.
        time_us: u64,
        /// Actuated joint angles, rad.
        theta_rad: [f32; 3],
        /// End-effector position (base frame), m.
        x_m: [f32; 3],
        /// Measured force (base frame), N.
        force_n: [f32; 3],
        /// Commanded motor voltages, V.
        voltage_v: [f32; 3],
        /// Position reference of the control law (the measured position
        /// when the law has none), m.
        reference_x_m: [f32; 3],
        /// Force reference of the control law (zero when it has none), N.
        reference_force_n: [f32; 3],
        /// Controller state-machine state (code defined by the controller
        /// application).
        state: u8,
        /// Active fault bits (bit `k` = [`FaultKind`] with index `k`).
        fault_flags: u16,
        /// Control tick overruns since boot.
        overruns: u32,
    },
    /// A fault was raised.
    FaultReport {
        /// What happened.
        kind: FaultKind,
        /// Kind-specific detail (see [`FaultKind`]).
        detail: u16,
    },
    /// Processor in the loop: the device's answer to one
    /// [`HostMsg::SensorFrame`].
    ActuationFrame {
        /// The `seq` of the sensor frame this answers.
        seq: u32,
        /// PWM duty per motor, ±[`DUTY_FULL_SCALE`] = ±100.00 % (sign =
        /// direction).
        duty: [i16; 3],
    },
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::HostMsg {}
    impl Sealed for super::DeviceMsg {}
}

/// A message set that can be framed: [`HostMsg`] or [`DeviceMsg`] (sealed).
pub trait WireMessage: Serialize + DeserializeOwned + sealed::Sealed {
    /// Number of variants; tags `0..VARIANT_COUNT` are known.
    const VARIANT_COUNT: u32;
    /// Tag of the handshake message (`Hello` / `HelloReply`) whose body starts
    /// with the [`ProtocolVersion`].
    const HELLO_TAG: u32 = 0;

    /// The wire tag (postcard variant index) of this message.
    fn tag(&self) -> u32;

    /// Checks the version carried by a handshake message; other messages
    /// carry none and always pass.
    fn check_version(&self) -> Result<(), ProtoError>;
}

fn check_peer(peer: ProtocolVersion) -> Result<(), ProtoError> {
    if PROTOCOL_VERSION.is_compatible_with(peer) {
        Ok(())
    } else {
        Err(ProtoError::VersionMismatch { peer })
    }
}

impl WireMessage for HostMsg {
    const VARIANT_COUNT: u32 = 8;

    fn tag(&self) -> u32 {
        match self {
            Self::Hello { .. } => 0,
            Self::SelectStrategy(_) => 1,
            Self::SetParameter { .. } => 2,
            Self::Enable => 3,
            Self::Disable => 4,
            Self::Heartbeat => 5,
            Self::EmergencyStop => 6,
            Self::SensorFrame { .. } => 7,
        }
    }

    fn check_version(&self) -> Result<(), ProtoError> {
        match self {
            Self::Hello { protocol_version, .. } => check_peer(*protocol_version),
            _ => Ok(()),
        }
    }
}

impl WireMessage for DeviceMsg {
    const VARIANT_COUNT: u32 = 4;

    fn tag(&self) -> u32 {
        match self {
            Self::HelloReply { .. } => 0,
            Self::Telemetry { .. } => 1,
            Self::FaultReport { .. } => 2,
            Self::ActuationFrame { .. } => 3,
        }
    }

    fn check_version(&self) -> Result<(), ProtoError> {
        match self {
            Self::HelloReply { protocol_version, .. } => check_peer(*protocol_version),
            _ => Ok(()),
        }
    }
}
