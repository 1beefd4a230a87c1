//! When the board lets the controller leave Boot (and start homing, which
//! moves the arms).
//!
//! The controller of today starts homing on its first tick in Boot. Until
//! the protocol's `Command::Home` and the controller's "wait in Boot" flag
//! exist, the board holds the controller in Boot (it does not run its
//! tick) until the start condition of [`HomingStart`] is met.

/// What starts homing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HomingStart {
    /// The controller's own behaviour: homing right after reset (and after
    /// a ClearFault that finds the encoders unreferenced). Bench use only.
    AtPowerUp,
    /// A deliberate press of the board's user button (held, see the
    /// firmware's `HOME_BUTTON_HOLD_TICKS`): a person at the device starts
    /// the motion.
    UserButton,
}

impl HomingStart {
    /// A short name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::AtPowerUp => "power-up",
            Self::UserButton => "the user button",
        }
    }
}

/// Holds the controller in Boot until homing is requested.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BootHold {
    requested: bool,
}

impl BootHold {
    /// Nothing requested.
    pub const fn new() -> Self {
        Self { requested: false }
    }

    /// One tick: `controller_in_boot` is the controller's state,
    /// `start_event` the start condition of `start` seen this tick (the
    /// button press). Returns true while the controller must be held. A
    /// request is used up once the controller leaves Boot, so a later
    /// return to Boot waits for a new one.
    pub fn hold(&mut self, start: HomingStart, controller_in_boot: bool, start_event: bool) -> bool {
        if !controller_in_boot {
            self.requested = false;
            return false;
        }
        match start {
            HomingStart::AtPowerUp => false,
            HomingStart::UserButton => {
                self.requested |= start_event;
                !self.requested
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_controller_waits_in_boot_for_the_button() {
        let mut h = BootHold::new();
        assert!(h.hold(HomingStart::UserButton, true, false));
        assert!(h.hold(HomingStart::UserButton, true, false));
        assert!(!h.hold(HomingStart::UserButton, true, true));
        // Released on the following ticks until it leaves Boot.
        assert!(!h.hold(HomingStart::UserButton, true, false));
        assert!(!h.hold(HomingStart::UserButton, false, false));
        // Back in Boot (ClearFault before homing finished): wait again.
        assert!(h.hold(HomingStart::UserButton, true, false));
    }

    #[test]
    fn a_press_outside_boot_does_not_count_later() {
        let mut h = BootHold::new();
        assert!(!h.hold(HomingStart::UserButton, false, true));
        assert!(h.hold(HomingStart::UserButton, true, false));
    }

    #[test]
    fn at_power_up_never_holds() {
        let mut h = BootHold::new();
        assert!(!h.hold(HomingStart::AtPowerUp, true, false));
    }
}
