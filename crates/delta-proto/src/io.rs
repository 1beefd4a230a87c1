//! What the device reads and writes each tick: the raw sensor readings
//! ([`SensorFrame`]) and the motor drive ([`Actuation`]). The controller
//! takes a [`SensorFrame`] as its tick input and returns an [`Actuation`];
//! the plant simulator produces the one and consumes the other; in
//! processor-in-the-loop runs they travel as [`crate::HostMsg::Sensors`] and
//! [`crate::DeviceMsg::Actuation`].

use serde::{Deserialize, Serialize};

/// Raw sensor readings of one tick, in the device's own counts (scales in
/// [`crate::DeviceSpec`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SensorFrame {
    /// Quadrature counts of the three motor encoders (relative, extended to
    /// 32 bits; only differences matter).
    pub encoder_counts: [i32; 3],
    /// Force-sensor ADC counts on the X, Y and Z channels.
    pub force_counts: [i16; 3],
}

/// The motor drive of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Actuation {
    /// Signed PWM duty per motor in ±[`crate::DeviceSpec::duty_full_scale`]
    /// (= ±100 % of the supply); the sign is the direction, positive =
    /// increasing joint angle.
    pub duty: [i16; 3],
    /// Brake: the H-bridges short the windings through their low sides (the
    /// duty is zero then). The safe state of a fault: the back-EMF current
    /// damps any motion. The plant simulator's zero volts are a shorted
    /// winding too, so it treats both alike.
    pub brake: bool,
}

impl Actuation {
    /// All motors off, windings open-circuit at the driver's discretion
    /// (zero duty).
    pub const OFF: Actuation = Actuation {
        duty: [0; 3],
        brake: false,
    };

    /// All motors off, windings shorted (the safe state).
    pub const BRAKE: Actuation = Actuation {
        duty: [0; 3],
        brake: true,
    };

    /// A drive with these duties (no brake).
    pub const fn duty(duty: [i16; 3]) -> Actuation {
        Actuation { duty, brake: false }
    }
}
