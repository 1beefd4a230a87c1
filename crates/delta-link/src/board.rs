//! What a link to a board reports of the board's own outputs and takes as
//! board-level injections ([`crate::DeviceLink::board_step`],
//! [`crate::DeviceLink::inject_board`]); the virtual board
//! ([`crate::vboard`]) is the link that has them.

/// What one lockstep step of the board gave ([`crate::vboard::LockstepPort::step`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardStep {
    /// The drive the board's outputs set in the period (TIM1 compares, DIR
    /// pins, MOE, driver enable, as the plant sees them).
    pub actuation: delta_proto::Actuation,
    /// The motor drivers were enabled.
    pub drivers_enabled: bool,
    /// TIM1's main output enable.
    pub moe: bool,
    /// The board reset in the period (IWDG or software).
    pub reset: bool,
    /// The outputs just before that reset.
    pub at_reset: Option<OutputsAtReset>,
    /// Instructions of the period's control tick (TIM7's handler).
    pub tick_instructions: u32,
}

/// The board's outputs just before a reset ([`BoardStep::at_reset`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputsAtReset {
    /// The motor drivers were enabled.
    pub drivers_enabled: bool,
    /// TIM1's main output enable.
    pub moe: bool,
    /// A leg's compare was not 0.
    pub duty_nonzero: bool,
}

impl OutputsAtReset {
    /// Duty 0, MOE off, drivers disabled.
    pub fn all_off(&self) -> bool {
        !self.drivers_enabled && !self.moe && !self.duty_nonzero
    }
}

/// An injection into the lockstep board (`delta-vboard --lockstep`'s `I`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardInjection {
    /// The next tick never returns (its handler replaced by `b .` in CCM
    /// RAM at entry; the image is not changed).
    Hang = 1,
    /// The next tick faults (`udf #0`): the HardFault handler runs.
    Fault = 2,
    /// The break input (PB12) held active.
    BreakActive = 3,
    /// The break input released.
    BreakReleased = 4,
}
