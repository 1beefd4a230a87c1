//! What applications drive the device with (protocol 1.2): the state the
//! device streams in the two application modes ([`HapticState`]), the
//! specifications record the host reads ([`Specs`], the fields of CHAI3D's
//! `cHapticDeviceInfo` this device has) and why a scene upload was refused
//! ([`SceneRefusal`]). The scene objects themselves are
//! [`delta_core::scene::Object`]s.
//!
//! * Force command (`Strategy::ForceCommand`): the host streams
//!   [`crate::HostMsg::ForceCommand`]s; the device applies gravity
//!   compensation plus Jᵀ F, limited to what the motors can give, and
//!   streams a [`HapticState`] every tick. A command older than
//!   [`Specs::max_command_age_ms`] ramps to zero ([`HapticState::stale_count`]).
//! * Local model (`Strategy::LocalModel`): the host writes objects into the
//!   device's back buffer ([`crate::HostMsg::SceneObject`]) and commits them
//!   ([`crate::HostMsg::SceneCommit`]); the device switches buffers between
//!   two ticks and answers [`crate::DeviceMsg::SceneCommitted`] or
//!   [`crate::DeviceMsg::SceneRefused`].

use serde::{Deserialize, Serialize};

use crate::state::StateId;

/// [`HapticState::flags`]: the force was scaled down to what the motors can
/// give at this configuration (the SDK's `DHD_MOTOR_SATURATED`).
pub const FLAG_SATURATED: u8 = 1;
/// [`HapticState::flags`]: the force command is older than the allowed age
/// and the force is ramping to zero.
pub const FLAG_STALE: u8 = 2;
/// [`HapticState::flags`]: the encoders are referenced (homed).
pub const FLAG_HOMED: u8 = 4;

/// The device's state of one tick in the application modes (streamed every
/// tick, [`crate::DeviceMsg::State`]). Base frame, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct HapticState {
    /// Tick sequence number (the telemetry's `seq`).
    pub seq: u32,
    /// The tick's time, µs since boot.
    pub time_us: u64,
    /// Platform position, m.
    pub x_m: [f32; 3],
    /// Platform velocity (filtered), m/s.
    pub x_dot_m_per_s: [f32; 3],
    /// Measured force (force sensor), N.
    pub force_n: [f32; 3],
    /// The force rendered this tick (the host's command or the scene's
    /// force, after the ramp and the motor limit; gravity compensation not
    /// included), N.
    pub applied_force_n: [f32; 3],
    /// State after the tick.
    pub state: StateId,
    /// Faults raised since the last clear ([`crate::FaultCode::flag`] bits).
    pub fault_flags: u32,
    /// Sequence number of the newest force command the device has (0: none
    /// yet); the host's round trip ends when it sees its number here.
    pub command_seq: u32,
    /// Age of that command at this tick, µs (saturating).
    pub command_age_us: u32,
    /// Times the force command went stale since boot.
    pub stale_count: u32,
    /// Generation of the scene being rendered (0: the empty scene).
    pub scene_generation: u32,
    /// [`FLAG_SATURATED`], [`FLAG_STALE`], [`FLAG_HOMED`].
    pub flags: u8,
}

impl HapticState {
    /// The state of a device at power-up, before its first tick (no
    /// command yet: its age is `u32::MAX`).
    pub const BOOT: Self = Self {
        seq: 0,
        time_us: 0,
        x_m: [0.0; 3],
        x_dot_m_per_s: [0.0; 3],
        force_n: [0.0; 3],
        applied_force_n: [0.0; 3],
        state: StateId::Boot,
        fault_flags: 0,
        command_seq: 0,
        command_age_us: u32::MAX,
        stale_count: 0,
        scene_generation: 0,
        flags: 0,
    };
}

/// Length of [`Specs::model_name`], bytes.
pub const MODEL_NAME_LEN: usize = 24;

/// The device's specifications (CHAI3D `cHapticDeviceInfo`: model name,
/// workspace radius, maximum force, stiffness and damping stable at the loop
/// rate, loop rate; plus the firmware version and what the application
/// modes need). Answer to [`crate::HostMsg::SpecsRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Specs {
    /// Model name, UTF-8, zero-padded.
    pub model_name: [u8; MODEL_NAME_LEN],
    /// Firmware version, `[major, minor, patch]`.
    pub firmware_version: [u8; 3],
    /// Control loop rate, Hz.
    pub loop_rate_hz: f32,
    /// Centre of the workspace (the home position), base frame, m.
    pub workspace_centre_m: [f32; 3],
    /// Radius of the sphere about the centre the handle can reach, m.
    pub workspace_radius_m: f32,
    /// Largest force the motors can give in every direction at the centre
    /// (with gravity compensation), N.
    pub max_force_n: f32,
    /// Largest contact stiffness stable at the loop rate, N/m.
    pub max_stiffness_n_per_m: f32,
    /// Largest damping stable at the loop rate, N·s/m.
    pub max_damping_n_s_per_m: f32,
    /// Force commands older than this ramp to zero, ms.
    pub max_command_age_ms: f32,
    /// Objects a local-model scene holds at most.
    pub max_scene_objects: u8,
}

impl Specs {
    /// The model name as text (up to the first zero byte; invalid UTF-8
    /// gives the valid prefix).
    pub fn model_name(&self) -> &str {
        let end = self
            .model_name
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(MODEL_NAME_LEN);
        let bytes = self.model_name.get(..end).unwrap_or(&[]);
        match core::str::from_utf8(bytes) {
            Ok(s) => s,
            Err(e) => core::str::from_utf8(bytes.get(..e.valid_up_to()).unwrap_or(&[])).unwrap_or(""),
        }
    }

    /// `name` as a zero-padded [`Specs::model_name`] (cut to
    /// [`MODEL_NAME_LEN`] bytes).
    pub fn name_bytes(name: &str) -> [u8; MODEL_NAME_LEN] {
        let mut out = [0u8; MODEL_NAME_LEN];
        for (o, b) in out.iter_mut().zip(name.bytes()) {
            *o = b;
        }
        out
    }
}

/// Why the device refused a scene commit (the scene rendered is unchanged).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SceneRefusal {
    /// The commit names more objects than a scene holds.
    TooMany {
        /// The most a scene holds.
        max: u8,
    },
    /// Slot `slot` holds no object of this generation (its upload was lost:
    /// send the scene again).
    Missing {
        /// The slot.
        slot: u8,
    },
    /// The object in slot `slot` is invalid (a non-finite coordinate, a
    /// negative coefficient, a zero normal or size).
    Invalid {
        /// The slot.
        slot: u8,
    },
    /// An older generation than the one rendered (a late duplicate).
    Outdated {
        /// The generation rendered.
        current: u32,
    },
}

impl core::fmt::Display for SceneRefusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooMany { max } => write!(f, "a scene holds at most {max} objects"),
            Self::Missing { slot } => write!(f, "scene slot {slot} was not uploaded for this generation"),
            Self::Invalid { slot } => write!(f, "the object in scene slot {slot} is invalid"),
            Self::Outdated { current } => write!(f, "older than the scene rendered (generation {current})"),
        }
    }
}
