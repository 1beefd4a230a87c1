//! [`Telemetry`]: the device's report of one tick.

use serde::{Deserialize, Serialize};

use crate::state::StateId;

/// State report of one control tick (the controller's own output, sent
/// as [`crate::DeviceMsg::Telemetry`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Telemetry {
    /// Tick sequence number (wrapping).
    pub seq: u32,
    /// The tick's time, µs since boot.
    pub time_us: u64,
    /// Actuated joint angles, rad.
    pub theta_rad: [f32; 3],
    /// Platform position (base frame, last valid estimate), m.
    pub x_m: [f32; 3],
    /// Measured force (base frame), N.
    pub force_n: [f32; 3],
    /// Applied motor voltages (after limiting), V.
    pub voltage_v: [f32; 3],
    /// Position reference of the control law (the measured position when
    /// the law has none), m.
    pub reference_x_m: [f32; 3],
    /// Force reference of the control law (zero when it has none), N.
    pub reference_force_n: [f32; 3],
    /// State after the tick.
    pub state: StateId,
    /// Faults raised since the last clear (bit = [`crate::FaultCode::flag`]).
    pub fault_flags: u32,
    /// Ticks that started late (overruns) since boot.
    pub overruns: u32,
    /// Faults raised since boot (every one, cleared or not).
    pub faults_total: u32,
    /// Energy the passivity controller of the active law has dissipated
    /// since the law was enabled, J (0 without passivity control).
    pub passivity_dissipated_j: f32,
}

impl Telemetry {
    /// The telemetry of a device at power-up, before its first tick.
    pub const BOOT: Self = Self {
        seq: 0,
        time_us: 0,
        theta_rad: [0.0; 3],
        x_m: [0.0; 3],
        force_n: [0.0; 3],
        voltage_v: [0.0; 3],
        reference_x_m: [0.0; 3],
        reference_force_n: [0.0; 3],
        state: StateId::Boot,
        fault_flags: 0,
        overruns: 0,
        faults_total: 0,
        passivity_dissipated_j: 0.0,
    };
}
