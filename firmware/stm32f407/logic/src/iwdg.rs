//! Independent watchdog (IWDG) settings (RM0090 §21 "Independent watchdog").
//!
//! The IWDG counts down from the reload value RLR (12 bits) at the LSI RC
//! oscillator divided by 4·2^PR (PR = 0..=6: /4 … /256) and resets the MCU
//! when it reaches 0 (RM0090 §21.3, table "Min/max IWDG timeout period at
//! 32 kHz"). The LSI is inaccurate: the datasheet DS8626 ("LSI oscillator
//! characteristics") gives 17-47 kHz (32 kHz typical), so the real timeout
//! of a setting spans a factor of 2.8; [`IwdgSetting::timeout_range_us`]
//! gives it for the datasheet's extremes.

/// LSI frequency, minimum over temperature and supply (DS8626), Hz.
pub const LSI_MIN_HZ: u32 = 17_000;
/// LSI frequency, typical, Hz.
pub const LSI_TYPICAL_HZ: u32 = 32_000;
/// LSI frequency, maximum, Hz.
pub const LSI_MAX_HZ: u32 = 47_000;

/// Prescaler code (IWDG_PR) and reload value (IWDG_RLR).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IwdgSetting {
    /// IWDG_PR: divider 4·2^code, code 0..=6.
    pub prescaler_code: u8,
    /// IWDG_RLR: 0..=0xFFF; the timeout is RLR + 1 counts.
    pub reload: u16,
}

impl IwdgSetting {
    /// The finest setting (smallest prescaler) whose timeout at `lsi_hz`
    /// is `timeout_us` (rounded to the nearest count); `None` when out of
    /// range (beyond 4096 × 256 counts, or below one count).
    pub const fn for_timeout_us(timeout_us: u32, lsi_hz: u32) -> Option<Self> {
        let mut code = 0u8;
        while code <= 6 {
            let div = 4u64 << code;
            // counts = timeout · f / (div · 1e6), rounded.
            let num = timeout_us as u64 * lsi_hz as u64;
            let den = div * 1_000_000;
            let counts = (num + den / 2) / den;
            if counts >= 1 && counts <= 4096 {
                return Some(Self {
                    prescaler_code: code,
                    reload: (counts - 1) as u16,
                });
            }
            code += 1;
        }
        None
    }

    /// Divider of the LSI clock: 4·2^PR.
    pub const fn divider(&self) -> u32 {
        4 << self.prescaler_code
    }

    /// Timeout at LSI frequency `lsi_hz`, µs (rounded down).
    pub const fn timeout_us(&self, lsi_hz: u32) -> u32 {
        ((self.reload as u64 + 1) * self.divider() as u64 * 1_000_000 / lsi_hz as u64) as u32
    }

    /// Shortest and longest timeout over the datasheet's LSI range, µs.
    pub const fn timeout_range_us(&self) -> (u32, u32) {
        (self.timeout_us(LSI_MAX_HZ), self.timeout_us(LSI_MIN_HZ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twenty_ms_nominal_stays_within_10_to_50_ms_over_the_lsi_range() {
        let s = IwdgSetting::for_timeout_us(20_000, LSI_TYPICAL_HZ).unwrap();
        assert_eq!((s.prescaler_code, s.reload), (0, 159));
        assert_eq!(s.timeout_us(LSI_TYPICAL_HZ), 20_000);
        let (lo, hi) = s.timeout_range_us();
        assert!((13_000..14_000).contains(&lo), "{lo}");
        assert!((37_000..38_000).contains(&hi), "{hi}");
    }

    #[test]
    fn long_timeouts_pick_a_larger_prescaler() {
        let s = IwdgSetting::for_timeout_us(2_000_000, LSI_TYPICAL_HZ).unwrap();
        assert_eq!((s.prescaler_code, s.reload), (2, 3999));
        // The reset values (PR = 0, RLR = 0xFFF): 512 ms at 32 kHz (RM0090 §21.3).
        let reset = IwdgSetting {
            prescaler_code: 0,
            reload: 0xFFF,
        };
        assert_eq!(reset.timeout_us(32_000), 512_000);
    }

    #[test]
    fn out_of_range_timeouts_are_refused() {
        assert_eq!(IwdgSetting::for_timeout_us(40_000_000, LSI_TYPICAL_HZ), None);
        assert_eq!(IwdgSetting::for_timeout_us(10, LSI_TYPICAL_HZ), None);
    }
}
