//! The tick's stall monitor: a periodic check above the control tick
//! (SysTick, one control period apart) that watches a counter the tick
//! advances as it ends. When the counter has not moved over
//! [`STALL_CHECKS`] consecutive checks, no tick has completed for at least
//! that many periods: the tick hangs (or is starved), and the monitor takes
//! the outputs off (duty 0, MOE off, drivers disabled) until the
//! independent watchdog, which nobody feeds once the monitor tripped,
//! resets the board.
//!
//! Why two checks: a healthy tick starts every period and ends within it,
//! so every interval of one whole period holds a completion except when
//! the tick's own duration jitters across the check; two consecutive
//! checks without one span two periods, which always hold a completion.
//! The outputs are therefore off at most three periods after the last
//! completed tick, instead of the IWDG's whole timeout.

/// Consecutive checks without a completed tick that trip the monitor.
pub const STALL_CHECKS: u32 = 2;

/// The monitor's state ([`StallMonitor::check`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StallMonitor {
    last: u32,
    misses: u32,
    tripped: bool,
}

impl StallMonitor {
    /// A monitor that has seen no tick yet (its first check counts as a
    /// miss only if the counter is still 0 then: start it with the tick).
    pub const fn new() -> Self {
        Self {
            last: 0,
            misses: 0,
            tripped: false,
        }
    }

    /// One check with the tick's completion counter `completed`; true
    /// while tripped (latched: once tripped, the outputs stay off until
    /// the reset).
    pub fn check(&mut self, completed: u32) -> bool {
        if self.tripped {
            return true;
        }
        if completed == self.last {
            self.misses += 1;
        } else {
            self.last = completed;
            self.misses = 0;
        }
        self.tripped = self.misses >= STALL_CHECKS;
        self.tripped
    }

    /// Whether the monitor tripped.
    pub const fn tripped(&self) -> bool {
        self.tripped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_completing_each_period_never_trips_even_when_it_straddles_a_check() {
        let mut m = StallMonitor::new();
        let mut done = 0u32;
        // Completions per check interval: 1, or 0 then 2 when the tick's
        // end moves across the check.
        for k in 0..1000u32 {
            done += match k % 7 {
                3 => 0,
                4 => 2,
                _ => 1,
            };
            assert!(!m.check(done), "check {k}");
        }
        // Wrapping counter.
        let mut m = StallMonitor::new();
        let mut done = u32::MAX - 2;
        for _ in 0..10 {
            done = done.wrapping_add(1);
            assert!(!m.check(done));
        }
    }

    #[test]
    fn a_hung_tick_trips_at_the_second_check_and_stays_tripped() {
        let mut m = StallMonitor::new();
        for done in 1..=20u32 {
            assert!(!m.check(done));
        }
        // The tick hangs: the counter stays at 20.
        assert!(!m.check(20), "one period without a completion is jitter");
        assert!(m.check(20), "two are a stall");
        assert!(m.tripped());
        // A tick that completes late does not bring the outputs back.
        assert!(m.check(21));
        assert!(m.check(22));
    }
}
