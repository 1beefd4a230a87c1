//! Rendered joint stops of the impedance strategy: a spring-damper zone
//! inside each mechanical stop, so that a platform the hand drives through
//! free space meets a soft stop instead of the hard one.
//!
//! The impedance strategy renders free space as the device alone
//! (U = Jᵀ E + G/α, E = 0 off the walls). With the friction compensation
//! ([`crate::friction`]) the device is close to a free mass, and an
//! unopposed hand accelerates it until a joint strikes a mechanical stop.
//! In the walls scenario (section 7.1: +0.3 N along X from 1 s, no wall
//! along X), the calibrated as-built devices reach 130-200 mm/s. 27 of 50
//! strike an upper stop ([`delta_proto::DeviceSpec::upper_stop_rad`]) and
//! 2 a lower stop. The hand feels the impact as a force spike: 1.4 N on
//! as-built device 47, 0.0502 N RMS of ripple over its contact. The
//! admittance, force and modal strategies already bound their motion: their
//! reference lives in the virtual mass's workspace box
//! ([`delta_core::environment::VirtualMassParams::workspace`]), with
//! free-motion damping.
//!
//! Leg i gets a voltage within the zone of width w ([`JointStops::zone_rad`])
//! inside each stop. For the upper stop the penetration is
//! d = θ_i − (θ_upper − w); the lower stop is the mirror image:
//!
//! ```text
//! U_s,i = −K d − C (d / w) θ̇_i,   clamped so that it only pushes away from the stop
//! ```
//!
//! * K = U_supply / w. At the mechanical stop the rendered stop asks for
//!   the whole supply, the most any stop can brake with. The zone's spring
//!   takes ½ α U_supply w of kinetic energy: 19 mJ at w = 0.1 rad on the
//!   nominal motor (α = 0.032 N·m/V, 12 V). The fastest calibrated walls
//!   run carries about 8 mJ: 0.4 kg along X (its 0.73 m/s² under the
//!   0.3 N) at 0.2 m/s.
//! * The damping grows with the penetration (Hunt-Crossley), so the force
//!   is continuous where the zone begins: no step, no impact. At full depth
//!   C is the scene's wall damping at the lower arm's radius, C_wall a_1²
//!   (15.9 V·s/rad on the nominal device).
//! * One-sided: the zone never pulls a joint towards its stop, and its
//!   spring pushes a joint back only as far as the zone's edge.
//! * w = 0.1 rad (5.7°) costs 7 % of the 1.45 rad joint range at each end.
//!   The circle scenario's joints stay within [0.81, 1.14] rad. Over the
//!   50 devices the result does not hang on w: the largest calibrated
//!   impedance ripple is 0.025, 0.030, 0.029 and 0.025 N for w = 0.03,
//!   0.05, 0.1 and 0.15 rad, and 0.030 N with C = 0 at w = 0.1.
//!
//! Control tick: per leg two compares; in a zone a division (C/w), two
//! multiplies, two adds and a compare; no allocation.

use delta_core::control::ControlParams;
use delta_core::dynamics::DeltaModel;
use delta_core::nalgebra::Vector3;
use delta_core::validate::{self, Invalid};
use delta_proto::DeviceSpec;

/// The rendered joint stops (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStops {
    /// Render the stops at all.
    pub enabled: bool,
    /// The lower mechanical stop, rad.
    pub lower_rad: f32,
    /// The upper mechanical stop, rad.
    pub upper_rad: f32,
    /// w: width of the zone inside each stop, rad.
    pub zone_rad: f32,
    /// K, V/rad.
    pub stiffness_v_per_rad: f32,
    /// C, V·s/rad (at full depth of the zone).
    pub damping_v_s_per_rad: f32,
}

impl JointStops {
    /// w of the default device, rad (0.1, 5.7°; see the module
    /// documentation).
    pub const ZONE_RAD: f32 = 0.1;

    /// The stops of the device `spec`: its mechanical stops, a zone of
    /// [`JointStops::ZONE_RAD`], K = U_supply / w and C = C_wall a_1² with
    /// the impedance walls' damping of `control` and `model`'s lower arm.
    /// Offline.
    pub fn of_device(spec: &DeviceSpec<f32>, model: &DeltaModel<f32>, control: &ControlParams<f32>) -> Self {
        let zone_rad = Self::ZONE_RAD;
        let a1 = model.geometry.lower_arm_m;
        Self {
            enabled: true,
            lower_rad: spec.lower_stop_rad,
            upper_rad: spec.upper_stop_rad,
            zone_rad,
            stiffness_v_per_rad: spec.motor.supply_v / zone_rad,
            damping_v_s_per_rad: control.impedance.walls.damping_s_per_m * a1 * a1,
        }
    }

    /// Checks the ranges: a zone > 0 that fits twice between the stops,
    /// K, C ≥ 0. Offline.
    pub fn validate(&self) -> Result<(), Invalid> {
        validate::in_range(
            "stops.zone_rad",
            self.zone_rad,
            f32::MIN_POSITIVE,
            0.5 * (self.upper_rad - self.lower_rad),
        )?;
        for v in [self.stiffness_v_per_rad, self.damping_v_s_per_rad] {
            validate::non_negative("stops.stiffness_v_per_rad/damping_v_s_per_rad", v)?;
        }
        Ok(())
    }

    /// U_s: the stops' voltages at the joint angles `theta_rad` and rates
    /// `theta_dot_rad_per_s`, V (zero off the zones or when off). Control
    /// tick.
    pub fn voltage_v(&self, theta_rad: &Vector3<f32>, theta_dot_rad_per_s: &Vector3<f32>) -> Vector3<f32> {
        let mut u = Vector3::zeros();
        if !self.enabled {
            return u;
        }
        let k = self.stiffness_v_per_rad;
        // C/w, V·s/rad², computed in a zone only.
        let c_per_zone = || self.damping_v_s_per_rad / self.zone_rad;
        let (lo, hi) = (self.lower_rad + self.zone_rad, self.upper_rad - self.zone_rad);
        for i in 0..3 {
            let (th, rate) = (theta_rad[i], theta_dot_rad_per_s[i]);
            // −K d − C (d/w) θ̇ = −d (K + C θ̇/w) at the upper stop, clamped
            // at zero (never towards the stop): d > 0 keeps the sign of the
            // bracket. The lower stop mirrors it. Off the zones (nearly
            // every tick) nothing but the two compares.
            // Comparisons, not f32::max: ARMv7-M has no float max (a call).
            if th > hi {
                let b = k + c_per_zone() * rate;
                if b > 0.0 {
                    u[i] = (hi - th) * b;
                }
            } else if th < lo {
                let b = k - c_per_zone() * rate;
                if b > 0.0 {
                    u[i] = (lo - th) * b;
                }
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stops() -> JointStops {
        JointStops::of_device(
            &DeviceSpec::default(),
            &DeltaModel::default(),
            &ControlParams::default(),
        )
    }

    #[test]
    fn the_zone_the_spring_the_damper_and_the_clamp() {
        let s = stops();
        assert!(s.enabled);
        assert!(s.validate().is_ok());
        let (lo, hi, w) = (s.lower_rad, s.upper_rad, s.zone_rad);
        assert_eq!((lo, hi, w), (0.0, 1.45, 0.1));
        assert!((s.stiffness_v_per_rad - 120.0).abs() < 1e-3, "12 V over 0.1 rad");
        // 4000 V·s/m at a_1 = 63 mm.
        assert!((s.damping_v_s_per_rad - 15.876).abs() < 1e-3);
        let still = Vector3::zeros();
        // Off the zones: nothing.
        let mid = Vector3::new(0.5, 1.0, hi - w - 1e-3);
        assert_eq!(s.voltage_v(&mid, &still), Vector3::zeros());
        // At rest in the zones: the spring, away from each stop.
        let th = Vector3::new(hi - 0.5 * w, lo + 0.75 * w, 1.0);
        let u = s.voltage_v(&th, &still);
        assert!((u[0] + 6.0).abs() < 1e-3, "{u:?}");
        assert!((u[1] - 3.0).abs() < 1e-3, "{u:?}");
        assert_eq!(u[2], 0.0);
        // At the mechanical stop: the whole supply.
        let u = s.voltage_v(&Vector3::new(hi, lo, 1.0), &still);
        assert!((u[0] + 12.0).abs() < 1e-3 && (u[1] - 12.0).abs() < 1e-3, "{u:?}");
        // Moving in: the damper adds, in proportion to the depth.
        let rate = Vector3::new(1.0, -1.0, 0.0);
        let u = s.voltage_v(&th, &rate);
        assert!((u[0] + 6.0 + 0.5 * s.damping_v_s_per_rad).abs() < 1e-3, "{u:?}");
        assert!((u[1] - 3.0 - 0.25 * s.damping_v_s_per_rad).abs() < 1e-3, "{u:?}");
        // Moving out fast: the damper would pull towards the stop; clamped.
        let u = s.voltage_v(&th, &(-10.0 * rate));
        assert_eq!((u[0], u[1]), (0.0, 0.0), "{u:?}");
        let off = JointStops { enabled: false, ..s };
        assert_eq!(off.voltage_v(&th, &rate), Vector3::zeros());
        assert!(JointStops { zone_rad: 1.0, ..s }.validate().is_err());
        assert!(JointStops { zone_rad: 0.0, ..s }.validate().is_err());
    }
}
