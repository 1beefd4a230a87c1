//! The device spec's per-tick conversions compute in the scalar type only
//! (no `f64` in the f32 instantiation): they must give exactly what the
//! earlier implementation through `f64` gave, for every input.

use delta_proto::DeviceSpec;
use proptest::prelude::*;

/// The earlier `voltage_to_duty`: scaled and rounded in `f32`, truncated
/// through `f64`, clamped in `i32`.
fn duty_through_f64(spec: &DeviceSpec<f32>, voltage_v: f32) -> i16 {
    let full = i32::from(spec.duty_full_scale);
    let scaled = voltage_v / spec.motor.supply_v * full as f32;
    let rounded = if scaled >= 0.0 { scaled + 0.5 } else { scaled - 0.5 };
    (f64::from(rounded) as i32).clamp(-full, full) as i16
}

/// The same for the `f64` instantiation.
fn duty_f64(spec: &DeviceSpec<f64>, voltage_v: f64) -> i16 {
    let full = i32::from(spec.duty_full_scale);
    let scaled = voltage_v / spec.motor.supply_v * f64::from(full);
    let rounded = if scaled >= 0.0 { scaled + 0.5 } else { scaled - 0.5 };
    (rounded as i32).clamp(-full, full) as i16
}

#[test]
fn duty_edges() {
    let spec = DeviceSpec::<f32>::default();
    for v in [
        0.0,
        -0.0,
        0.0006,
        -0.0006,
        0.000_599_9,
        12.0,
        -12.0,
        11.999_4,
        1.0e30,
        -1.0e30,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        f32::MIN_POSITIVE,
        f32::MAX,
        f32::MIN,
    ] {
        assert_eq!(spec.voltage_to_duty(v), duty_through_f64(&spec, v), "U = {v}");
    }
    assert_eq!(spec.voltage_to_duty(f32::NAN), 0);
    assert_eq!(spec.voltage_to_duty(f32::INFINITY), 10_000);
    assert_eq!(spec.voltage_to_duty(f32::NEG_INFINITY), -10_000);
    // Round half away from zero: 0.0006 V is exactly 0.5 duty steps in f32.
    assert_eq!(spec.voltage_to_duty(0.0006), 1);
    assert_eq!(spec.voltage_to_duty(-0.0006), -1);
}

#[test]
fn duty_to_voltage_clamps_without_ord_clamp() {
    let spec = DeviceSpec::<f32>::default();
    assert_eq!(spec.duty_to_voltage(i16::MAX), 12.0);
    assert_eq!(spec.duty_to_voltage(i16::MIN), -12.0);
    assert_eq!(spec.duty_to_voltage(-5000), -6.0);
    let spec64 = DeviceSpec::<f64>::default();
    assert_eq!(spec64.duty_to_voltage(2500), 3.0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    /// Any f32 bit pattern (NaNs and infinities included).
    #[test]
    fn duty_f32_matches_the_f64_path(bits in any::<u32>()) {
        let spec = DeviceSpec::<f32>::default();
        let v = f32::from_bits(bits);
        prop_assert_eq!(spec.voltage_to_duty(v), duty_through_f64(&spec, v));
    }

    /// Around the rounding steps of the duty (where a different rounding
    /// path would show), in both instantiations.
    #[test]
    fn duty_near_half_steps(step in -10_001i32..10_001, offset in -4i32..=4) {
        let spec = DeviceSpec::<f32>::default();
        let at = (step as f32 + 0.5) * 12.0 / 10_000.0;
        let v = f32::from_bits((at.to_bits() as i32 + offset) as u32);
        prop_assert_eq!(spec.voltage_to_duty(v), duty_through_f64(&spec, v));
        let spec64 = DeviceSpec::<f64>::default();
        let v64 = (f64::from(step) + 0.5) * 12.0 / 10_000.0 + f64::from(offset) * 1e-15;
        prop_assert_eq!(spec64.voltage_to_duty(v64), duty_f64(&spec64, v64));
    }

    /// Forces: (counts − tare) · scale, the integer difference converted
    /// straight to f32 equals the conversion through f64.
    #[test]
    fn force_matches_the_f64_path(counts in any::<i16>(), zero in any::<i16>()) {
        let spec = DeviceSpec::<f32>::default();
        let d = i32::from(counts) - i32::from(zero);
        prop_assert_eq!(spec.force_n(counts, zero), (f64::from(d) as f32) * spec.force_n_per_count);
    }
}
