//! The force sensor's ADC, oversampled: one scan of the three axes per PWM
//! period lands in a circular DMA buffer; each tick averages the whole
//! buffer (the last `K` scans, one tick's worth), a boxcar decimation
//! filter with zeros at multiples of the tick rate.

use crate::dma::DmaHalfWords;

/// Axes of the force sensor (X, Y, Z), interleaved in scan order.
pub const AXES: usize = 3;

/// Nominal reading at zero force: mid-scale of the 12-bit converter.
pub const ADC_MID_SCALE: u16 = 2048;

/// Rounded mean per axis of an interleaved buffer `[x0, y0, z0, x1, …]`
/// of `N` = `AXES` × K half-words (K ≥ 1).
pub fn axis_means<const N: usize>(buf: &DmaHalfWords<N>) -> [u16; AXES] {
    const {
        assert!(
            N.is_multiple_of(AXES) && N >= AXES,
            "whole scans of the three axes"
        )
    };
    let k = (N / AXES) as u32;
    let mut sum = [0u32; AXES];
    for i in 0..N {
        // 12-bit samples: K ≤ 21 845 scans cannot overflow a u32.
        sum[i % AXES] += u32::from(buf.get(i) & 0x0FFF);
    }
    sum.map(|s| ((s + k / 2) / k) as u16)
}

/// True when every axis of the mean `mean` is within `max_offset` counts
/// of mid-scale: a tare further off is not trusted (handle loaded at boot,
/// amplifier off).
pub fn tare_acceptable(mean: [u16; AXES], max_offset: u16) -> bool {
    mean.iter().all(|&m| m.abs_diff(ADC_MID_SCALE) <= max_offset)
}

/// Signed counts of `raw` around the zero offsets `zero` (12-bit values:
/// the difference always fits).
pub fn signed_counts(raw: [u16; AXES], zero: [u16; AXES]) -> [i16; AXES] {
    [0, 1, 2].map(|i| (raw[i] & 0x0FFF) as i16 - (zero[i] & 0x0FFF) as i16)
}

/// VDDA from a VREFINT reading, mV: VDDA = 3300 mV × VREFINT_CAL / raw,
/// where VREFINT_CAL is the factory reading at VDDA = 3.3 V and 30 °C
/// (DS8626, "Internal reference voltage calibration values": a half-word
/// at 0x1FFF 7A2A). `None` for a zero or implausible (< 1.7 V, > 3.6 V) result.
pub fn vdda_mv(vrefint_cal: u16, raw: u16) -> Option<u32> {
    if raw == 0 {
        return None;
    }
    let mv = 3300 * u32::from(vrefint_cal) / u32::from(raw);
    (1700..=3600).contains(&mv).then_some(mv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_per_axis_over_the_whole_buffer() {
        let b = DmaHalfWords::<6>::new();
        for (i, v) in [100u16, 2000, 4095, 101, 2001, 4095].into_iter().enumerate() {
            b.set(i, v);
        }
        assert_eq!(axis_means(&b), [101, 2001, 4095]); // 100.5 rounds up
    }

    #[test]
    fn means_ignore_bits_above_twelve() {
        let b = DmaHalfWords::<3>::new();
        b.set(0, 0xF123);
        assert_eq!(axis_means(&b)[0], 0x123);
    }

    #[test]
    fn tare_window_and_signed_counts() {
        assert!(tare_acceptable([2048, 1648, 2448], 400));
        assert!(!tare_acceptable([2048, 1647, 2048], 400));
        assert_eq!(
            signed_counts([0, 4095, 2048], [2048, 2048, 2000]),
            [-2048, 2047, 48]
        );
    }

    #[test]
    fn vdda_from_the_factory_calibration() {
        // CAL taken at 3.3 V; the same reading means 3.3 V.
        assert_eq!(vdda_mv(1500, 1500), Some(3300));
        // A higher reading means a lower VDDA (Discovery: ≈ 3.0 V).
        assert_eq!(vdda_mv(1500, 1650), Some(3000));
        assert_eq!(vdda_mv(1500, 0), None);
        assert_eq!(vdda_mv(1500, 100), None);
    }
}
