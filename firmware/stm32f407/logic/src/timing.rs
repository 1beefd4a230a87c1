//! Timer periods and the USART baud divider, computed at compile time,
//! and the build-time tick rate they follow.

/// The lowest PWM frequency of the H-bridges, Hz: 20 kHz, above hearing.
pub const MIN_PWM_HZ: u32 = 20_000;

/// The PWM frequency for a control tick of `tick_rate_hz`, Hz: the smallest
/// whole multiple of the tick rate at or above [`MIN_PWM_HZ`], so that every
/// tick holds a whole number of PWM periods, i.e. of force-ADC scans (one
/// per period, averaged per tick): 20 kHz at 1, 2, 4 and 5 kHz, 24 kHz at
/// 8 kHz. `tick_rate_hz` 0 gives 0 (no PWM: `centre_aligned_arr` refuses it).
pub const fn pwm_frequency_hz(tick_rate_hz: u32) -> u32 {
    if tick_rate_hz == 0 {
        return 0;
    }
    MIN_PWM_HZ.div_ceil(tick_rate_hz) * tick_rate_hz
}

/// A rate written in decimal digits, Hz (the build-time
/// `DELTA_TICK_RATE_HZ`); `None` unless it is digits only, fits a `u32`
/// and is not zero.
pub const fn parse_hz(text: &str) -> Option<u32> {
    let b = text.as_bytes();
    if b.is_empty() {
        return None;
    }
    let mut v: u32 = 0;
    let mut i = 0;
    while i < b.len() {
        let d = b[i];
        if !d.is_ascii_digit() {
            return None;
        }
        v = match v.checked_mul(10) {
            Some(x) => match x.checked_add((d - b'0') as u32) {
                Some(y) => y,
                None => return None,
            },
            None => return None,
        };
        i += 1;
    }
    if v == 0 {
        None
    } else {
        Some(v)
    }
}

/// TIMx_ARR of a centre-aligned PWM (TIMx_CR1 CMS ≠ 00: the counter runs
/// 0 → ARR → 0, so one period is 2·ARR timer clocks; RM0090 §17.3.2
/// "Center-aligned mode (up/down counting)") at `pwm_hz` from a timer
/// clock of `timer_hz` with prescaler 1. `None` unless exact and 16-bit.
pub const fn centre_aligned_arr(timer_hz: u32, pwm_hz: u32) -> Option<u16> {
    if pwm_hz == 0 || !timer_hz.is_multiple_of(2 * pwm_hz) {
        return None;
    }
    let arr = timer_hz / (2 * pwm_hz);
    if arr == 0 || arr > 0xFFFF {
        None
    } else {
        Some(arr as u16)
    }
}

/// Prescaler and auto-reload (TIMx_PSC, TIMx_ARR) of an up-counting timer
/// that overflows at `rate_hz` from `timer_hz`, counting at 1 MHz (PSC + 1
/// = timer MHz; RM0090 §20.3.2 "Time-base unit"). `None` unless exact.
pub const fn microsecond_timer(timer_hz: u32, rate_hz: u32) -> Option<(u16, u16)> {
    if !timer_hz.is_multiple_of(1_000_000) || rate_hz == 0 || !1_000_000u32.is_multiple_of(rate_hz) {
        return None;
    }
    let psc = timer_hz / 1_000_000 - 1;
    let arr = 1_000_000 / rate_hz - 1;
    if psc > 0xFFFF || arr > 0xFFFF {
        None
    } else {
        Some((psc as u16, arr as u16))
    }
}

/// USART_BRR for oversampling by 16 (RM0090 §30.3.4 "Fractional baud rate
/// generation": USARTDIV = f_PCLK / (16 · baud), stored as 12.4 fixed
/// point, i.e. BRR = f_PCLK / baud rounded).
pub const fn usart_brr(pclk_hz: u32, baud: u32) -> u16 {
    ((pclk_hz + baud / 2) / baud) as u16
}

/// Relative baud error of divider `brr`, parts per million (positive =
/// faster than `baud`).
pub const fn usart_baud_error_ppm(pclk_hz: u32, baud: u32, brr: u16) -> i32 {
    let actual = pclk_hz as i64 * 1_000_000 / brr as i64; // µBd
    ((actual - baud as i64 * 1_000_000) / baud as i64) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pwm_of_20_khz_from_168_mhz_has_4200_steps() {
        assert_eq!(centre_aligned_arr(168_000_000, 20_000), Some(4200));
        assert_eq!(centre_aligned_arr(168_000_000, 7), None);
        assert_eq!(centre_aligned_arr(168_000_000, 1000), None); // 84 000 > 16 bits
    }

    #[test]
    fn the_pwm_holds_a_whole_number_of_periods_per_tick() {
        for (tick, pwm) in [
            (1000, 20_000),
            (2000, 20_000),
            (4000, 20_000),
            (8000, 24_000),
            (3000, 21_000),
        ] {
            assert_eq!(pwm_frequency_hz(tick), pwm, "{tick} Hz");
            assert!(pwm_frequency_hz(tick).is_multiple_of(tick));
        }
        assert_eq!(pwm_frequency_hz(0), 0);
        assert_eq!(pwm_frequency_hz(30_000), 30_000);
        // 24 kHz from 168 MHz: 3500 duty steps.
        assert_eq!(
            centre_aligned_arr(168_000_000, pwm_frequency_hz(8000)),
            Some(3500)
        );
    }

    #[test]
    fn rates_parse_from_decimal_digits_only() {
        assert_eq!(parse_hz("1000"), Some(1000));
        assert_eq!(parse_hz("8000"), Some(8000));
        assert_eq!(parse_hz("4294967295"), Some(u32::MAX));
        for bad in ["", "0", "8 kHz", "-1", "1e3", "4294967296", " 8000"] {
            assert_eq!(parse_hz(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn the_tick_timer_counts_microseconds() {
        assert_eq!(microsecond_timer(84_000_000, 1000), Some((83, 999)));
        assert_eq!(microsecond_timer(84_000_000, 8000), Some((83, 124)));
        assert_eq!(microsecond_timer(84_500_000, 1000), None);
        assert_eq!(microsecond_timer(84_000_000, 3), None);
    }

    #[test]
    fn usart2_at_115200_baud_from_42_mhz() {
        // RM0090 §30.3.4, table of programmed baud rates: 115.2 kBd at
        // f_PCLK = 42 MHz is USARTDIV 22.8125.
        let brr = usart_brr(42_000_000, 115_200);
        assert_eq!(brr, (22 << 4) | 13);
        let err = usart_baud_error_ppm(42_000_000, 115_200, brr);
        assert!((-1200..-1000).contains(&err), "{err}");
    }
}
