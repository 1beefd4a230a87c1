//! Offline signal processing of recorded runs: the high-pass filter behind
//! the handle-force ripple metric (`summary.json`'s `force_ripple_n_rms`,
//! the stability sweep's criterion).

/// Cut-off of the ripple metric's high-pass filter, Hz.
pub const RIPPLE_CUTOFF_HZ: f64 = 50.0;

/// Second-order Butterworth high-pass at `cutoff_hz` (bilinear transform,
/// pre-warped) of `x` sampled every `dt_s`, started in steady state at the
/// first value. Offline.
pub fn high_pass(x: &[f64], dt_s: f64, cutoff_hz: f64) -> Vec<f64> {
    if x.is_empty() || !(dt_s > 0.0) {
        return vec![0.0; x.len()];
    }
    let k = (std::f64::consts::PI * cutoff_hz * dt_s).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let (b0, b1, b2) = (norm, -2.0 * norm, norm);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - k / q + k * k) * norm;
    let x0 = x[0];
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&v| {
            let u = v - x0;
            let y = b0 * u + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, u, y1, y);
            y
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn high_pass_keeps_fast_and_drops_slow() {
        let dt = 1e-3;
        let rms = |f_hz: f64| {
            let x: Vec<f64> = (0..4000)
                .map(|k| 1.0 + (2.0 * std::f64::consts::PI * f_hz * k as f64 * dt).sin())
                .collect();
            let y = high_pass(&x, dt, RIPPLE_CUTOFF_HZ);
            let tail = &y[2000..];
            (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt()
        };
        // A sine's rms is 1/√2; at the cut-off a Butterworth passes 1/√2 of it.
        assert!(rms(5.0) < 0.02, "{}", rms(5.0));
        assert!(
            (rms(RIPPLE_CUTOFF_HZ) - 0.5).abs() < 0.02,
            "{}",
            rms(RIPPLE_CUTOFF_HZ)
        );
        assert!(
            (rms(300.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.02,
            "{}",
            rms(300.0)
        );
        assert_eq!(high_pass(&[], dt, 50.0), Vec::<f64>::new());
    }
}
