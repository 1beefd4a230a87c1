//! Per-tick monitors of the board: tick overruns (from the tick timer's
//! pending flag), staleness of a DMA-fed input, a debounced button, and
//! the board's own fault conditions.

/// Tick overruns counted from the tick timer's update flag: when a tick
/// ends and the flag (TIMx_SR UIF, cleared when the tick started) is set
/// again, the next period already began, so this tick overran. No
/// timestamps involved: a flag set by the hardware at the period boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OverrunCounter {
    total: u32,
    consecutive: u32,
}

impl OverrunCounter {
    /// No overruns yet.
    pub const fn new() -> Self {
        Self {
            total: 0,
            consecutive: 0,
        }
    }

    /// Records the end of a tick; `pending_again` is the timer's update
    /// flag read then. Returns the number of consecutive overruns.
    pub fn end_of_tick(&mut self, pending_again: bool) -> u32 {
        if pending_again {
            self.total = self.total.saturating_add(1);
            self.consecutive = self.consecutive.saturating_add(1);
        } else {
            self.consecutive = 0;
        }
        self.consecutive
    }

    /// Overruns since boot.
    pub fn total(&self) -> u32 {
        self.total
    }

    /// Overruns in a row up to the last tick.
    pub fn consecutive(&self) -> u32 {
        self.consecutive
    }
}

/// Ticks since an input last showed new data (for the force ADC: the DMA
/// stream's half- or full-transfer flag, set twice per tick when the ADC
/// is triggered).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Freshness {
    ticks_without_data: u32,
}

impl Freshness {
    /// Fresh.
    pub const fn new() -> Self {
        Self {
            ticks_without_data: 0,
        }
    }

    /// Records one tick; `new_data` when the input signalled new data
    /// since the previous call. Returns the ticks without data so far.
    pub fn tick(&mut self, new_data: bool) -> u32 {
        self.ticks_without_data = if new_data {
            0
        } else {
            self.ticks_without_data.saturating_add(1)
        };
        self.ticks_without_data
    }

    /// True after more than `limit` ticks without data.
    pub fn is_stale(&self, limit: u32) -> bool {
        self.ticks_without_data > limit
    }
}

/// A push button that counts as pressed once it was held for a number of
/// consecutive ticks (debounce and a deliberate press in one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HeldButton {
    held_ticks: u32,
}

impl HeldButton {
    /// Released.
    pub const fn new() -> Self {
        Self { held_ticks: 0 }
    }

    /// One tick with the button `pressed`; true on exactly the tick the
    /// press reaches `hold_ticks` (≥ 1), not again until released.
    pub fn update(&mut self, pressed: bool, hold_ticks: u32) -> bool {
        if !pressed {
            self.held_ticks = 0;
            return false;
        }
        self.held_ticks = self.held_ticks.saturating_add(1);
        self.held_ticks == hold_ticks.max(1)
    }
}

/// A fault the board detects itself (the controller detects the others).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardFault {
    /// The TIM1 break input is or was active (driver fault line or E-stop
    /// loop): the hardware already cleared the outputs.
    HardwareBreak,
    /// The force ADC's DMA stream stopped delivering scans (ADC overrun,
    /// DMA error, trigger lost).
    ForceAdcStalled,
    /// Too many consecutive tick overruns.
    TickOverruns,
}

/// What the board saw in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoardConditions {
    /// Break flag (TIMx_SR BIF) set or the break input active now.
    pub break_active: bool,
    /// The force input is stale.
    pub force_stale: bool,
    /// Consecutive overruns beyond the limit.
    pub overruns_exceeded: bool,
}

impl BoardConditions {
    /// The board fault to raise in the controller, if any: only when the
    /// controller is not in Fault already (it stays there until the host
    /// clears it; a condition that persists is raised again right after).
    /// The break comes first: it is the one that already acted.
    pub fn fault_to_raise(&self, controller_in_fault: bool) -> Option<BoardFault> {
        if controller_in_fault {
            return None;
        }
        if self.break_active {
            Some(BoardFault::HardwareBreak)
        } else if self.force_stale {
            Some(BoardFault::ForceAdcStalled)
        } else if self.overruns_exceeded {
            Some(BoardFault::TickOverruns)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overruns_count_pending_flags_and_runs_of_them() {
        let mut c = OverrunCounter::new();
        assert_eq!(c.end_of_tick(false), 0);
        assert_eq!(c.end_of_tick(true), 1);
        assert_eq!(c.end_of_tick(true), 2);
        assert_eq!(c.end_of_tick(false), 0);
        assert_eq!(c.end_of_tick(true), 1);
        assert_eq!((c.total(), c.consecutive()), (3, 1));
    }

    #[test]
    fn an_input_is_stale_after_the_limit_and_fresh_again_on_data() {
        let mut f = Freshness::new();
        for _ in 0..3 {
            f.tick(false);
        }
        assert!(!f.is_stale(3));
        assert_eq!(f.tick(false), 4);
        assert!(f.is_stale(3));
        f.tick(true);
        assert!(!f.is_stale(0));
    }

    #[test]
    fn a_button_fires_once_per_long_enough_press() {
        let mut b = HeldButton::new();
        let fired: usize = (0..10).filter(|_| b.update(true, 5)).count();
        assert_eq!(fired, 1);
        // Bounces shorter than the hold time never fire.
        for _ in 0..20 {
            assert!(!b.update(false, 5));
            assert!(!b.update(true, 5));
        }
        b.update(false, 5);
        assert!((0..5).any(|_| b.update(true, 5)));
    }

    #[test]
    fn board_faults_are_raised_only_outside_fault_and_break_first() {
        let all = BoardConditions {
            break_active: true,
            force_stale: true,
            overruns_exceeded: true,
        };
        assert_eq!(all.fault_to_raise(false), Some(BoardFault::HardwareBreak));
        assert_eq!(all.fault_to_raise(true), None);
        let adc = BoardConditions {
            force_stale: true,
            overruns_exceeded: true,
            ..Default::default()
        };
        assert_eq!(adc.fault_to_raise(false), Some(BoardFault::ForceAdcStalled));
        let late = BoardConditions {
            overruns_exceeded: true,
            ..Default::default()
        };
        assert_eq!(late.fault_to_raise(false), Some(BoardFault::TickOverruns));
        assert_eq!(BoardConditions::default().fault_to_raise(false), None);
    }
}
