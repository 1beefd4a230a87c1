//! Glitch-free direction changes of a sign/magnitude H-bridge.
//!
//! The magnitude is a timer compare register with preload enabled
//! (TIMx_CCMRx OCxPE = 1, RM0090 §17.3.10 "PWM mode"): a write goes to the
//! preload register and becomes active at the next update event (UEV). The
//! direction is a GPIO pin and changes at once. Writing both in the same
//! tick would drive the *old* magnitude in the *new* direction until the
//! next UEV — up to one PWM period of full reverse drive.
//!
//! [`DirectionSequencer`] orders the writes so that this never happens: a
//! reversal first writes compare 0 and keeps the pin; only once an update
//! event has been seen after that write (the zero is active) does it flip
//! the pin and write the new magnitude, which becomes active at the
//! following UEV — until then the active compare is still 0. A reversal
//! therefore costs one call (one control tick) at zero drive, during which
//! the winding current decays before it is reversed.

/// What to write for one motor, in this order: the direction pin (when
/// `Some`, `true` = the pin level of positive duty), then the compare
/// register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Drive {
    /// New direction-pin state, if it changes.
    pub direction: Option<bool>,
    /// Compare value (timer counts) for the preload register.
    pub compare: u16,
}

/// Per-motor write sequencing (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DirectionSequencer {
    positive: bool,
    written: u16,
    active_is_zero: bool,
}

impl DirectionSequencer {
    /// The state after initialisation: direction pin at `positive`, compare
    /// 0 written and made active (an update generated with TIMx_EGR UG).
    pub const fn new(positive: bool) -> Self {
        Self {
            positive,
            written: 0,
            active_is_zero: true,
        }
    }

    /// The direction the pin is at.
    pub fn positive(&self) -> bool {
        self.positive
    }

    /// One write of drive `compare` (counts) in direction `positive`.
    /// `updated`: at least one update event happened since the previous
    /// call's writes (the timer's UIF, cleared after every set of writes).
    pub fn step(&mut self, positive: bool, compare: u16, updated: bool) -> Drive {
        if updated {
            // The preload register was transferred: the last write is active.
            self.active_is_zero = self.written == 0;
        }
        if compare == 0 || positive == self.positive {
            self.written = compare;
            return Drive {
                direction: None,
                compare,
            };
        }
        if self.active_is_zero && self.written == 0 {
            // Zero is active and nothing else is pending: flip now; the new
            // magnitude becomes active only at the next update.
            self.positive = positive;
            self.written = compare;
            return Drive {
                direction: Some(positive),
                compare,
            };
        }
        self.written = 0;
        Drive {
            direction: None,
            compare: 0,
        }
    }
}

/// Splits a signed duty (±`full_scale` = ±100 %) into a direction and a
/// compare value out of `top` counts (the counts of 100 %), rounded to the
/// nearest count; |duty| beyond full scale is clamped. `full_scale` ≤ 0 is
/// treated as 1.
pub const fn split_duty(duty_signed: i16, full_scale: i16, top: u16) -> (bool, u16) {
    let fs = if full_scale > 0 { full_scale as u32 } else { 1 };
    let mag = duty_signed.unsigned_abs() as u32;
    let mag = if mag > fs { fs } else { mag };
    let compare = (mag * top as u32 + fs / 2) / fs;
    (duty_signed >= 0, compare as u16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_direction_changes_apply_at_once() {
        let mut s = DirectionSequencer::new(true);
        assert_eq!(
            s.step(true, 100, false),
            Drive {
                direction: None,
                compare: 100
            }
        );
        assert_eq!(s.step(true, 40, true).compare, 40);
        // Zero needs no direction: the pin stays.
        assert_eq!(
            s.step(false, 0, true),
            Drive {
                direction: None,
                compare: 0
            }
        );
        assert!(s.positive());
    }

    #[test]
    fn a_reversal_zeroes_first_and_flips_after_an_update() {
        let mut s = DirectionSequencer::new(true);
        s.step(true, 300, false);
        assert_eq!(
            s.step(false, 200, true),
            Drive {
                direction: None,
                compare: 0
            }
        );
        assert_eq!(
            s.step(false, 200, true),
            Drive {
                direction: Some(false),
                compare: 200
            }
        );
        assert!(!s.positive());
    }

    #[test]
    fn no_flip_while_the_timer_has_not_updated() {
        let mut s = DirectionSequencer::new(true);
        s.step(true, 300, false);
        s.step(true, 300, true); // 300 is active now
        for _ in 0..10 {
            assert_eq!(s.step(false, 200, false).direction, None);
        }
        assert_eq!(s.step(false, 200, true).direction, Some(false));
    }

    #[test]
    fn a_pending_write_that_never_became_active_is_simply_replaced() {
        let mut s = DirectionSequencer::new(true);
        s.step(true, 300, false); // pending, zero still active
        assert_eq!(s.step(false, 200, false).compare, 0); // replaces the 300
        assert_eq!(s.step(false, 200, false).direction, Some(false));
    }

    #[test]
    fn a_fresh_sequencer_flips_at_once() {
        // After init the zero is active: nothing to wait for.
        let mut s = DirectionSequencer::new(false);
        assert_eq!(s.step(true, 50, false).direction, Some(true));
    }

    #[test]
    fn a_pending_nonzero_write_blocks_a_flip_even_if_zero_is_active() {
        let mut s = DirectionSequencer::new(true);
        // Active zero, but 80 waits in the preload register for the next UEV.
        s.step(true, 80, false);
        assert_eq!(s.step(false, 10, false).direction, None);
    }

    /// Timer + pin model: after every write and every update event, the
    /// active compare is either 0 or was requested for the pin's current
    /// direction.
    #[test]
    fn random_sequences_never_drive_the_old_magnitude_in_the_new_direction() {
        let mut s = DirectionSequencer::new(true);
        let mut pin = true;
        let (mut active, mut active_dir) = (0u16, true);
        let mut updated = true;
        let mut lcg = 7u32;
        let mut flips = 0;
        for _ in 0..100_000 {
            lcg = lcg.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let positive = lcg & (1 << 20) != 0;
            let compare = if lcg & (1 << 21) != 0 {
                0
            } else {
                (lcg >> 22) as u16
            };
            let d = s.step(positive, compare, updated);
            if let Some(p) = d.direction {
                pin = p;
                flips += 1;
                assert!(active == 0 || active_dir == pin, "glitch at the pin write");
            }
            let (preload, preload_dir) = (d.compare, positive);
            assert!(active == 0 || active_dir == pin);
            // Between two calls: zero, one or several update events.
            updated = lcg & (1 << 19) != 0;
            if updated {
                active = preload;
                active_dir = preload_dir;
                assert!(active == 0 || active_dir == pin, "glitch at the update");
            }
        }
        assert!(flips > 1_000, "the test must reverse often");
    }

    #[test]
    fn duty_splits_into_direction_and_rounded_compare() {
        assert_eq!(split_duty(10_000, 10_000, 4200), (true, 4200));
        assert_eq!(split_duty(-5_000, 10_000, 4200), (false, 2100));
        assert_eq!(split_duty(i16::MIN, 10_000, 4200), (false, 4200));
        assert_eq!(split_duty(1, 10_000, 4200), (true, 0)); // 0.42 counts
        assert_eq!(split_duty(2, 10_000, 4200), (true, 1)); // 0.84 counts
        assert_eq!(split_duty(0, 10_000, 4200), (true, 0));
        assert_eq!(split_duty(5, 0, 4200), (true, 4200));
    }
}
