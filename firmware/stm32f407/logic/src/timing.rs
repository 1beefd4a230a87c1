//! Timer periods and the USART baud divider, computed at compile time.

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
    fn the_tick_timer_counts_microseconds() {
        assert_eq!(microsecond_timer(84_000_000, 1000), Some((83, 999)));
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
