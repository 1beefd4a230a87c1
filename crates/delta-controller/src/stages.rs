//! Per-stage timing hooks of the control tick, in the manner of ODrive's
//! task timers: [`crate::App::tick_staged`] reports the end of each
//! [`Stage`] to a [`StageClock`], which a board implements with its cycle
//! counter (the QEMU firmware with SysTick). [`crate::App::tick`] passes
//! [`NoClock`], which compiles to nothing.

/// The stages of one control tick, in the order they end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Stage {
    /// Encoder decoding, filtered rates, forward kinematics, the tick's
    /// configuration (J), force ADC → N.
    Estimation,
    /// The state machine's step: safety checks, the environment and the
    /// control law (or the homing procedure), gravity compensation.
    Law,
    /// Voltage limits, duty cycles and the telemetry record.
    Output,
}

impl Stage {
    /// All stages, in order.
    pub const ALL: [Stage; 3] = [Stage::Estimation, Stage::Law, Stage::Output];

    /// Lower-case name: "estimation", "law", "output".
    pub fn name(self) -> &'static str {
        match self {
            Self::Estimation => "estimation",
            Self::Law => "law",
            Self::Output => "output",
        }
    }
}

/// Receives the end of each stage of a tick (see the module documentation).
pub trait StageClock {
    /// `stage` just ended.
    fn stage_done(&mut self, stage: Stage);
}

/// A [`StageClock`] that does nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoClock;

impl StageClock for NoClock {
    #[inline(always)]
    fn stage_done(&mut self, _stage: Stage) {}
}
