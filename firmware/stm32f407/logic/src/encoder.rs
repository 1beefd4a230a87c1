//! Quadrature encoders on timers in encoder mode: extending the 16- or
//! 32-bit hardware counter, and the input filter.

/// Signed difference `raw − last` of a `bits`-wide wrapping counter
/// (`bits` in 1..=32).
pub const fn wrapped_delta(raw: u32, last: u32, bits: u32) -> i32 {
    let shift = 32 - bits;
    // Shift the counter's sign bit into bit 31, then back (arithmetic).
    ((raw.wrapping_sub(last) << shift) as i32) >> shift
}

/// A hardware counter extended to a wrapping `i32`: each
/// [`CountExtender::update`] adds the wrapped difference since the previous
/// one, so the count stays right as long as the shaft moves less than half
/// the counter range between two calls (±32 767 counts for a 16-bit timer:
/// 16 motor revolutions per tick at 2048 counts/rev).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CountExtender {
    bits: u32,
    last_raw: u32,
    count: i32,
}

impl CountExtender {
    /// Starts at count 0 with the counter at `raw`, `bits` wide (16 or 32).
    pub const fn new(bits: u32, raw: u32) -> Self {
        Self {
            bits,
            last_raw: raw,
            count: 0,
        }
    }

    /// The extended count after the counter moved to `raw`.
    pub fn update(&mut self, raw: u32) -> i32 {
        self.count = self
            .count
            .wrapping_add(wrapped_delta(raw, self.last_raw, self.bits));
        self.last_raw = raw;
        self.count
    }
}

/// The digital input filter of a timer channel, TIMx_CCMR1 ICxF (RM0090
/// §17.4.7 for TIM1/TIM8, §18.4.7 for TIM2-TIM5): a level is accepted after
/// `n` consecutive equal samples at `f_CK_INT` (codes 1-3) or
/// `f_DTS / divider` (codes 4-15; code 0 = no filter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputFilter {
    /// Samples at the timer kernel clock instead of f_DTS.
    pub on_ck_int: bool,
    /// Divider of the sampling clock (1, 2, 4, 8, 16, 32).
    pub divider: u32,
    /// Consecutive equal samples required.
    pub n: u32,
}

impl InputFilter {
    /// The filter of code `icf` (0..=15; `None` for 0 = no filter or > 15).
    pub const fn of_code(icf: u8) -> Option<Self> {
        let (on_ck_int, divider, n) = match icf {
            1 => (true, 1, 2),
            2 => (true, 1, 4),
            3 => (true, 1, 8),
            4 => (false, 2, 6),
            5 => (false, 2, 8),
            6 => (false, 4, 6),
            7 => (false, 4, 8),
            8 => (false, 8, 6),
            9 => (false, 8, 8),
            10 => (false, 16, 5),
            11 => (false, 16, 6),
            12 => (false, 16, 8),
            13 => (false, 32, 5),
            14 => (false, 32, 6),
            15 => (false, 32, 8),
            _ => return None,
        };
        Some(Self {
            on_ck_int,
            divider,
            n,
        })
    }

    /// Shortest pulse that passes, ns, for the timer kernel clock
    /// `f_ck_int_hz` and TIMx_CR1 CKD division `ckd_div` (1, 2 or 4:
    /// f_DTS = f_CK_INT / ckd_div). Shorter pulses are rejected.
    pub const fn min_pulse_ns(&self, f_ck_int_hz: u32, ckd_div: u32) -> u32 {
        let f_dts = if self.on_ck_int {
            f_ck_int_hz
        } else {
            f_ck_int_hz / ckd_div
        };
        let f_sample = f_dts / self.divider;
        (self.n as u64 * 1_000_000_000).div_ceil(f_sample as u64) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_of_16_and_32_bit_counters() {
        assert_eq!(wrapped_delta(2, 0xFFFE, 16), 4);
        assert_eq!(wrapped_delta(0xFFFE, 2, 16), -4);
        assert_eq!(wrapped_delta(0x8000, 0, 16), -32_768);
        assert_eq!(wrapped_delta(0x7FFF, 0, 16), 32_767);
        assert_eq!(wrapped_delta(5, 0xFFFF_FFFB, 32), 10);
        assert_eq!(wrapped_delta(0xFFFF_FFFB, 5, 32), -10);
    }

    #[test]
    fn a_16_bit_counter_extends_over_many_wraps() {
        let mut e = CountExtender::new(16, 65_000);
        let mut raw = 65_000u32;
        let mut expected = 0i32;
        for step in [30_000i32, 30_000, 30_000, -20_000, -32_767, 1, 0, 32_767] {
            raw = (raw as i64 + step as i64).rem_euclid(65_536) as u32;
            expected += step;
            assert_eq!(e.update(raw), expected);
        }
    }

    #[test]
    fn filter_times_follow_the_rm0090_table() {
        // TIM2/TIM3 on APB1 timers at 84 MHz, CKD = 1: code 9 = f_DTS/8, N = 8.
        let f = InputFilter::of_code(9).unwrap();
        assert_eq!(f.min_pulse_ns(84_000_000, 1), 762);
        // TIM8 at 168 MHz with CKD = 2 samples at the same rate.
        assert_eq!(f.min_pulse_ns(168_000_000, 2), 762);
        // Codes 1-3 ignore CKD.
        assert_eq!(InputFilter::of_code(3).unwrap().min_pulse_ns(84_000_000, 4), 96);
        assert_eq!(
            InputFilter::of_code(15).unwrap().min_pulse_ns(84_000_000, 1),
            3_048
        );
        assert_eq!(InputFilter::of_code(0), None);
        assert_eq!(InputFilter::of_code(16), None);
    }
}
