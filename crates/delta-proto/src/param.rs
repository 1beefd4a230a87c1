//! [`ParamId`]: the run-time tunables of the device, set with
//! [`crate::Command::SetParameter`].

use serde::{Deserialize, Serialize};

/// A run-time parameter; the value is an `f32` in the unit that ends the
/// variant's name. Append new parameters at the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum ParamId {
    /// Wall stiffness K of the impedance wall scene, V/m (8·10⁴ in 7.1; ≥ 0).
    WallStiffnessPerM = 0,
    /// Wall damping C of the impedance wall scene, V·s/m (4000 in 7.1; ≥ 0).
    WallDampingSPerM = 1,
    /// Height z of the horizontal wall, m (0.086).
    HorizontalWallZM = 2,
    /// Position y of the vertical wall, m (0.01).
    VerticalWallYM = 3,
    /// m_v: virtual mass of admittance, force reference and modal, kg
    /// (0.05; > 0).
    VirtualMassKg = 4,
    /// K_v: wall stiffness of the virtual mass, N/m (80000; > 0).
    VirtualStiffnessNPerM = 5,
    /// b_v: wall damping of the virtual mass, N·s/m (100; ≥ 0).
    VirtualDampingNSPerM = 6,
    /// Motor voltage limit (symmetric clamp), V (0 < v ≤ supply).
    VoltageLimitV = 7,
    /// Host heartbeat watchdog timeout, ms (0 disables; ≤ 60 000).
    WatchdogTimeoutMs = 8,
    /// Gravity compensation of the task-space laws: 0 = off, any other
    /// value = on.
    GravityCompensation = 9,
    /// K_p of PD + gravity, N·m/rad (≥ 0).
    PdKpNmPerRad = 10,
    /// K_d of PD + gravity, N·m·s/rad (≥ 0).
    PdKdNmSPerRad = 11,
    /// K_p of computed torque, 1/s² (≥ 0).
    ComputedTorqueKpPerS2 = 12,
    /// K_d of computed torque, 1/s (≥ 0).
    ComputedTorqueKdPerS = 13,
    /// Homing seek voltage, V (0 < v ≤ voltage limit).
    HomingVoltageV = 14,
    /// The link watchdog: 0 = off, any other value = on (the timeout is
    /// [`ParamId::WatchdogTimeoutMs`]; while Active, no valid host frame for
    /// that long → brake and `Fault(LinkLost)`).
    LinkWatchdog = 15,
    /// Force command mode: a command older than this ramps the force to
    /// zero (and counts as stale), ms (10; 1 ≤ v ≤ 1000). Protocol 1.2.
    ForceCommandMaxAgeMs = 16,
    /// The platform velocity threshold: faster → brake and
    /// `Fault(VelocityLimit)`, m/s (1.0; 0.01 ≤ v ≤ 2). Protocol 1.2.
    VelocityThresholdMPerS = 17,
    /// The link timeout in the streaming modes (force command, local
    /// model), ms (50; 0 disables; ≤ 60 000). Protocol 1.2.
    StreamingWatchdogTimeoutMs = 18,
}

impl ParamId {
    /// All parameters, index = code.
    pub const ALL: [ParamId; 19] = [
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
        ParamId::HomingVoltageV,
        ParamId::LinkWatchdog,
        ParamId::ForceCommandMaxAgeMs,
        ParamId::VelocityThresholdMPerS,
        ParamId::StreamingWatchdogTimeoutMs,
    ];

    /// The numeric code (`as u8`).
    pub const fn code(self) -> u8 {
        self as u8
    }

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
            Self::HomingVoltageV => "homing-voltage",
            Self::LinkWatchdog => "link-watchdog",
            Self::ForceCommandMaxAgeMs => "force-command-max-age",
            Self::VelocityThresholdMPerS => "velocity-threshold",
            Self::StreamingWatchdogTimeoutMs => "streaming-watchdog-timeout",
        }
    }

    /// Unit of the value, as text ("" for flags).
    pub const fn unit(self) -> &'static str {
        match self {
            Self::WallStiffnessPerM => "V/m",
            Self::VelocityThresholdMPerS => "m/s",
            Self::WallDampingSPerM => "V*s/m",
            Self::HorizontalWallZM | Self::VerticalWallYM => "m",
            Self::VirtualMassKg => "kg",
            Self::VirtualStiffnessNPerM => "N/m",
            Self::VirtualDampingNSPerM => "N*s/m",
            Self::VoltageLimitV | Self::HomingVoltageV => "V",
            Self::WatchdogTimeoutMs | Self::ForceCommandMaxAgeMs | Self::StreamingWatchdogTimeoutMs => "ms",
            Self::GravityCompensation | Self::LinkWatchdog => "",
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
}

impl TryFrom<u8> for ParamId {
    type Error = u8;

    /// The parameter of a [`ParamId::code`]; the unknown code back otherwise.
    fn try_from(code: u8) -> Result<Self, u8> {
        Self::ALL.get(usize::from(code)).copied().ok_or(code)
    }
}

impl core::fmt::Display for ParamId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}
