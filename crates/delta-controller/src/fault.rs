//! [`FaultKind`]: why the device is in [`State::Fault`](crate::State::Fault),
//! with the cause and the value that crossed the limit, and its wire code.

use core::fmt;

use delta_core::control::ControlError;
use delta_core::KinematicsError;
use delta_proto::FaultCode;
#[cfg(doc)]
use delta_proto::Telemetry;

/// Why the device is in [`State::Fault`](crate::State::Fault) (keeps the cause and the value
/// that crossed the limit). The motors are braked (windings shorted).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum FaultKind {
    /// No valid host frame or heartbeat within the link timeout while
    /// Active.
    LinkLost,
    /// Emergency stop commanded.
    EmergencyStop,
    /// A joint exceeded [`Limits::max_joint_speed_rad_per_s`](crate::Limits::max_joint_speed_rad_per_s).
    SpeedLimit {
        /// Joint index, 0-2.
        joint: u8,
    },
    /// The platform moved faster than
    /// [`Limits::max_platform_speed_m_per_s`](crate::Limits::max_platform_speed_m_per_s).
    VelocityLimit {
        /// Its speed, m/s.
        speed_m_per_s: f32,
    },
    /// The platform left the sanity workspace ([`Limits::workspace_radius_m`](crate::Limits::workspace_radius_m),
    /// [`Limits::workspace_min_z_m`](crate::Limits::workspace_min_z_m)).
    WorkspaceLimit,
    /// An encoder count jumped by more than any motion within
    /// [`Limits::max_joint_acceleration_rad_per_s2`](crate::Limits::max_joint_acceleration_rad_per_s2) explains.
    EncoderJump {
        /// Joint index, 0-2.
        joint: u8,
        /// Second difference of its counts over the tick.
        counts: i32,
    },
    /// An encoder's count stayed put while the model says its joint must
    /// move: the unexplained torque on the joint (the force sensor's share
    /// minus the momentum observer's, [`crate::residual`]) exceeded what
    /// its dry friction can hold
    /// ([`Limits::encoder_stuck_friction_factor`](crate::Limits::encoder_stuck_friction_factor))
    /// while the count did not change. Wire code `Encoder`, like a jump.
    EncoderStuck {
        /// Joint index, 0-2.
        joint: u8,
        /// The unexplained torque, N·m.
        unexplained_nm: f32,
    },
    /// A force reading beyond [`Limits::max_force_n`](crate::Limits::max_force_n).
    ForceRange {
        /// Axis 0-2 (X, Y, Z).
        axis: u8,
        /// The reading, N.
        force_n: f32,
    },
    /// A force reading changing faster than [`Limits::max_force_rate_n_per_s`](crate::Limits::max_force_rate_n_per_s).
    ForceRate {
        /// Axis 0-2 (X, Y, Z).
        axis: u8,
        /// The rate, N/s.
        rate_n_per_s: f32,
    },
    /// A winding's estimated temperature rise passed
    /// [`crate::limits::ThermalModel::max_rise_k`].
    Thermal {
        /// Motor index, 0-2.
        motor: u8,
        /// Its estimated rise, K.
        rise_k: f32,
    },
    /// [`Limits::max_consecutive_overruns`](crate::Limits::max_consecutive_overruns) late ticks in a row.
    Overrun {
        /// Late ticks in a row.
        in_a_row: u32,
    },
    /// A measured value was NaN or infinite.
    NonFinite,
    /// State estimation failed (forward kinematics / configuration).
    Estimation(KinematicsError),
    /// The control law failed or produced a non-finite voltage.
    Control(ControlError),
    /// Homing did not finish in time (stall not found, or home not reached).
    HomingTimeout,
    /// A motor driver reported an error.
    Actuator {
        /// Motor index, 0-2.
        motor: u8,
    },
    /// The force sensor disagrees with the model's estimate of the handle
    /// force (momentum observer, [`crate::residual`]) by more than
    /// [`Limits::force_model_mismatch_n`](crate::Limits::force_model_mismatch_n)
    /// for [`Limits::force_model_persistence_ms`](crate::Limits::force_model_persistence_ms):
    /// a sensor offset or gain error, or motors not delivering the modelled
    /// torque (an open winding, a sagging supply).
    ForceModelMismatch {
        /// Axis 0-2 (X, Y, Z).
        axis: u8,
        /// The filtered reading minus the model's estimate, N.
        mismatch_n: f32,
    },
    /// The force sensor delivers no new readings (detected by the board:
    /// e.g. its ADC overran or its DMA stream stalled), so the last reading
    /// would be reused.
    ForceSensorStale,
}

impl FaultKind {
    /// The wire fault code (the bit of [`Telemetry::fault_flags`]).
    pub fn code(self) -> FaultCode {
        match self {
            Self::LinkLost => FaultCode::LinkLost,
            Self::EmergencyStop => FaultCode::EmergencyStop,
            Self::SpeedLimit { .. } => FaultCode::SpeedLimit,
            Self::VelocityLimit { .. } => FaultCode::VelocityLimit,
            Self::WorkspaceLimit => FaultCode::WorkspaceLimit,
            Self::EncoderJump { .. } | Self::EncoderStuck { .. } => FaultCode::Encoder,
            Self::ForceRange { .. } | Self::ForceRate { .. } => FaultCode::ForceSensor,
            Self::Thermal { .. } => FaultCode::Thermal,
            Self::Overrun { .. } => FaultCode::Overrun,
            Self::NonFinite => FaultCode::NonFinite,
            Self::Estimation(_) => FaultCode::Kinematics,
            Self::Control(_) => FaultCode::Control,
            Self::HomingTimeout => FaultCode::HomingTimeout,
            Self::Actuator { .. } => FaultCode::Actuator,
            Self::ForceModelMismatch { .. } | Self::ForceSensorStale => FaultCode::ForceSensor,
        }
    }

    /// Detail for a fault report: the joint, axis or motor index, else 0.
    pub fn detail(self) -> u16 {
        match self {
            Self::SpeedLimit { joint }
            | Self::EncoderJump { joint, .. }
            | Self::EncoderStuck { joint, .. } => u16::from(joint),
            Self::ForceRange { axis, .. }
            | Self::ForceRate { axis, .. }
            | Self::ForceModelMismatch { axis, .. } => u16::from(axis),
            Self::Actuator { motor } | Self::Thermal { motor, .. } => u16::from(motor),
            _ => 0,
        }
    }
}

impl fmt::Display for FaultKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LinkLost => write!(f, "fault: link lost (no host frame within the link timeout)"),
            Self::EmergencyStop => write!(f, "fault: emergency stop"),
            Self::SpeedLimit { joint } => write!(f, "fault: joint {joint} over the joint speed limit"),
            Self::VelocityLimit { speed_m_per_s } => {
                write!(
                    f,
                    "fault: platform at {speed_m_per_s} m/s, over the velocity threshold"
                )
            }
            Self::WorkspaceLimit => write!(f, "fault: platform outside the workspace limits"),
            Self::EncoderJump { joint, counts } => {
                write!(f, "fault: encoder {joint} jumped by {counts} counts")
            }
            Self::EncoderStuck {
                joint,
                unexplained_nm,
            } => {
                write!(
                    f,
                    "fault: encoder {joint} stuck ({unexplained_nm} N·m on its joint and no count)"
                )
            }
            Self::ForceRange { axis, force_n } => {
                write!(
                    f,
                    "fault: force sensor axis {axis} reads {force_n} N, out of range"
                )
            }
            Self::ForceRate { axis, rate_n_per_s } => {
                write!(
                    f,
                    "fault: force sensor axis {axis} changes at {rate_n_per_s} N/s, implausibly fast"
                )
            }
            Self::ForceModelMismatch { axis, mismatch_n } => {
                write!(
                    f,
                    "fault: force sensor axis {axis} disagrees with the model by {mismatch_n} N"
                )
            }
            Self::Thermal { motor, rise_k } => {
                write!(
                    f,
                    "fault: motor {motor} winding {rise_k} K above ambient, over its limit"
                )
            }
            Self::Overrun { in_a_row } => write!(f, "fault: {in_a_row} control ticks late in a row"),
            Self::NonFinite => write!(f, "fault: a measured value is NaN or infinite"),
            Self::Estimation(e) => write!(f, "fault: state estimation failed: {e}"),
            Self::Control(e) => write!(f, "fault: control law failed: {e}"),
            Self::HomingTimeout => write!(f, "fault: homing timed out"),
            Self::Actuator { motor } => write!(f, "fault: motor driver {motor} failed"),
            Self::ForceSensorStale => write!(f, "fault: the force sensor delivers no new readings"),
        }
    }
}
