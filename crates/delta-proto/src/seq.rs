//! Sequence numbers: [`SeqCounter`] on the sending side, [`SeqTracker`] on
//! the receiving side. Both wrap at `u32::MAX` (4.9 days of 10 kHz frames).

/// Hands out consecutive, wrapping sequence numbers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SeqCounter {
    next: u32,
}

impl SeqCounter {
    /// A counter whose first number is `first`.
    pub const fn starting_at(first: u32) -> Self {
        Self { next: first }
    }

    /// The number the next [`SeqCounter::next_seq`] returns.
    pub const fn peek(&self) -> u32 {
        self.next
    }

    /// Returns the current number and advances (wrapping).
    pub fn next_seq(&mut self) -> u32 {
        let seq = self.next;
        self.next = seq.wrapping_add(1);
        seq
    }
}

/// What [`SeqTracker::observe`] made of one sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SeqEvent {
    /// First number seen (since creation or [`SeqTracker::reset`]).
    First,
    /// The expected next number.
    InOrder,
    /// Newer than expected: `missing` numbers were skipped (frames lost).
    Gap {
        /// How many numbers were skipped.
        missing: u32,
    },
    /// Not newer than the last one seen (duplicate or reordered); ignored for
    /// the expectation.
    Stale,
}

/// Tracks a stream of sequence numbers and counts lost and stale ones.
///
/// With wrapping numbers, a number up to 2³¹ − 1 ahead of the expected one is
/// a gap, anything else (including an exact repeat of the last one) is
/// stale.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SeqTracker {
    expected: Option<u32>,
    received: u32,
    gaps: u32,
    lost: u32,
    stale: u32,
}

impl SeqTracker {
    /// A tracker that has seen nothing.
    pub const fn new() -> Self {
        Self {
            expected: None,
            received: 0,
            gaps: 0,
            lost: 0,
            stale: 0,
        }
    }

    /// Records `seq` and classifies it.
    pub fn observe(&mut self, seq: u32) -> SeqEvent {
        self.received = self.received.saturating_add(1);
        let event = match self.expected {
            None => SeqEvent::First,
            Some(expected) => {
                let ahead = seq.wrapping_sub(expected);
                if ahead == 0 {
                    SeqEvent::InOrder
                } else if ahead < 1 << 31 {
                    SeqEvent::Gap { missing: ahead }
                } else {
                    SeqEvent::Stale
                }
            }
        };
        match event {
            SeqEvent::Stale => self.stale = self.stale.saturating_add(1),
            SeqEvent::Gap { missing } => {
                self.gaps = self.gaps.saturating_add(1);
                self.lost = self.lost.saturating_add(missing);
                self.expected = Some(seq.wrapping_add(1));
            }
            SeqEvent::First | SeqEvent::InOrder => self.expected = Some(seq.wrapping_add(1)),
        }
        event
    }

    /// The number expected next, `None` before the first one.
    pub const fn expected(&self) -> Option<u32> {
        self.expected
    }

    /// Numbers observed (all kinds).
    pub const fn received(&self) -> u32 {
        self.received
    }

    /// Gaps seen (each [`SeqEvent::Gap`] counts one, whatever its size).
    pub const fn gaps(&self) -> u32 {
        self.gaps
    }

    /// Numbers skipped in all gaps (frames presumed lost).
    pub const fn lost(&self) -> u32 {
        self.lost
    }

    /// Stale numbers (duplicates, reordered).
    pub const fn stale(&self) -> u32 {
        self.stale
    }

    /// Forgets everything (e.g. after a new handshake).
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_stale_and_wrap() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(u32::MAX - 1), SeqEvent::First);
        assert_eq!(t.observe(u32::MAX), SeqEvent::InOrder);
        assert_eq!(t.observe(0), SeqEvent::InOrder);
        assert_eq!(t.observe(3), SeqEvent::Gap { missing: 2 });
        assert_eq!(t.observe(3), SeqEvent::Stale);
        assert_eq!(t.observe(1), SeqEvent::Stale);
        assert_eq!(t.observe(4), SeqEvent::InOrder);
        assert_eq!((t.received(), t.gaps(), t.lost(), t.stale()), (7, 1, 2, 2));
        assert_eq!(t.expected(), Some(5));

        let mut c = SeqCounter::starting_at(u32::MAX);
        assert_eq!((c.next_seq(), c.next_seq(), c.peek()), (u32::MAX, 0, 1));
    }
}
