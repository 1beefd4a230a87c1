//! Friction compensation of the rendering strategies (issue 20 item 4):
//! the motors add, per leg, the friction torque the leg's gearbox takes,
//! from the controller's per-leg friction (`[[legs]]` of `--params`, e.g.
//! the identification's `identified.toml`).
//!
//! The plant's friction at the link of leg i ((6.1.10), (6.1.13), (6.1.14)
//! with the reflected-viscous erratum; [`delta_core::motor`]) is
//! Γ_f,i = −n c_i sgn(θ̇_i) − n² b_i θ̇_i. The compensation is
//!
//! ```text
//! τ̂_f,i = g_i(θ̇, F) · ( n c_i · sat(θ̇_i / ω_d) + n² b_i θ̇_i ),   U_f,i = τ̂_f,i / α_i
//! ```
//!
//! * **Coulomb with a linear velocity dead zone**: sat(v) = v clamped to
//!   [−1, 1], so within |θ̇| < ω_d ([`FrictionCompensation::dead_zone_rad_per_s`],
//!   0.04 rad/s) the Coulomb term ramps from zero instead of switching on
//!   sgn(θ̇) of a velocity estimate that is zero or one count's spike at
//!   rest (≈ 0.089 rad/s: 2 ω_c q/(2 + ω_c T), q = 0.49 mrad, ω_c =
//!   200 rad/s, 1 kHz). With ĉ ≤ c the describing function of
//!   c sgn(v) − ĉ sat(v/ω_d) is non-negative at every amplitude: the
//!   compensated joint keeps a non-negative friction damping. ω_d trades
//!   the breakaway against the ramp's negative slope n ĉ/ω_d: measured on
//!   a ×3 plant (tests/it/friction.rs), a 0.7 N hand moves the impedance
//!   platform 13.8 mm in 150 ms with 0.04 rad/s, 14.0 mm with 0.02 and
//!   7.7 mm with 0.1 (frictionless: 16.2 mm; uncompensated: 0.22 mm).
//! * **The user's power gate** g ∈ {0, 1}: the legs are compensated only
//!   while the measured handle force drives the platform along its
//!   motion, F · ẋ > 0 (ẋ = J θ̇), with |F| ≥
//!   [`FrictionCompensation::gate_force_n`] (0.05 N, five ADC counts).
//!   Hands off (F = 0) nothing is added, so an over-estimated friction
//!   (ĉ > c: a leg whose friction is below the file's) cannot drive the
//!   device by itself: a released handle coasts to rest on the plant's own
//!   friction, and a device at rest stays at rest (no drift). A platform
//!   that a wall throws back against the hand is not compensated either
//!   (the hand opposes that motion), so the wall's rebound keeps the whole
//!   plant friction. This is a Karnopp-like stick band in the user's power
//!   instead of in the velocity alone.
//! * `g` also holds [`FrictionCompensation::fraction`] (1: the whole
//!   identified friction).
//!
//! Used by the impedance, admittance, force and modal strategies and the
//! application modes (force command, local model): every strategy whose
//! motor voltage is a task-space effort (U = Jᵀ E + G/α) or a rendered
//! force. Not by computed torque and PD + gravity (joint-space position
//! laws whose feedback takes the friction as a disturbance), homing and
//! identification (their trajectories must see the plant's own friction).
//!
//! Control tick: J θ̇ and F · ẋ, 3 legs × (clamp, 3 multiplies and adds);
//! fixed size, no allocation, one division (1/ω_d).

use delta_core::configuration::Configuration;
use delta_core::legs::LegParams;
use delta_core::motor::MotorParams;
use delta_core::nalgebra::Vector3;
use delta_core::validate::{self, Invalid};

/// Per-leg friction compensation settings (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionCompensation {
    /// Compensate at all (true when built from per-leg friction,
    /// [`FrictionCompensation::of_legs`]; false by default: the
    /// compensation needs the device's identified friction).
    pub enabled: bool,
    /// n c_i: the Coulomb friction of each leg at the link, N·m (the leg's
    /// c and the gear ratio).
    pub dry_nm: [f32; 3],
    /// n² b_i: the viscous friction of each leg at the link, N·m·s/rad.
    pub viscous_nm_s_per_rad: [f32; 3],
    /// 1/α_i = R_i/(n K_T,i): volts per link torque of each leg's motor,
    /// V/(N·m).
    pub volts_per_nm: [f32; 3],
    /// ω_d: the Coulomb term ramps linearly within |θ̇| < ω_d, rad/s
    /// (0.04: twice the plant model's friction smoothing; see the module
    /// documentation for the measured trade-off).
    pub dead_zone_rad_per_s: f32,
    /// The share of the identified friction compensated (1.0).
    pub fraction: f32,
    /// Below this handle force, N, nothing is compensated (0.05: five
    /// counts of the 0.01 N ADC, above its noise).
    pub gate_force_n: f32,
}

impl FrictionCompensation {
    /// The compensation of three legs with the shared `motor` and the
    /// per-leg overrides `legs` (K_T, R, c, b where set;
    /// [`LegParams::motor`]). Enabled when a leg gives its own friction
    /// (`[[legs]]` `dry_friction_nm` or `viscous_friction_nm_s_per_rad`,
    /// as the identification's `identified.toml` does): the compensation
    /// runs from identified friction only. Offline.
    pub fn of_legs(motor: &MotorParams<f32>, legs: &[LegParams<f32>; 3]) -> Self {
        let identified = legs
            .iter()
            .any(|l| l.dry_friction_nm.is_some() || l.viscous_friction_nm_s_per_rad.is_some());
        let mut dry_nm = [0.0; 3];
        let mut viscous_nm_s_per_rad = [0.0; 3];
        let mut volts_per_nm = [0.0; 3];
        for (i, leg) in legs.iter().enumerate() {
            let m = leg.motor(motor);
            let n = m.gear_ratio;
            dry_nm[i] = n * m.dry_friction_nm;
            viscous_nm_s_per_rad[i] = n * n * m.viscous_friction_nm_s_per_rad;
            volts_per_nm[i] = 1.0 / m.alpha_nm_per_v();
        }
        Self {
            enabled: identified,
            dry_nm,
            viscous_nm_s_per_rad,
            volts_per_nm,
            dead_zone_rad_per_s: 0.04,
            fraction: 1.0,
            gate_force_n: 0.05,
        }
    }

    /// The compensation of three legs all with `motor`, disabled (no leg
    /// gives an identified friction; set `enabled` to use it). Offline.
    pub fn of_motor(motor: &MotorParams<f32>) -> Self {
        Self::of_legs(motor, &[LegParams::none(); 3])
    }

    /// Checks the ranges: frictions ≥ 0, dead zone > 0, 0 ≤ fraction ≤ 1,
    /// gate ≥ 0. Offline.
    pub fn validate(&self) -> Result<(), Invalid> {
        for v in self.dry_nm.iter().chain(&self.viscous_nm_s_per_rad) {
            validate::non_negative("friction.dry_nm/viscous_nm_s_per_rad", *v)?;
        }
        for v in self.volts_per_nm {
            validate::positive("friction.volts_per_nm", v)?;
        }
        validate::positive("friction.dead_zone_rad_per_s", self.dead_zone_rad_per_s)?;
        validate::in_range("friction.fraction", self.fraction, 0.0, 1.0)?;
        validate::non_negative("friction.gate_force_n", self.gate_force_n)?;
        Ok(())
    }

    /// U_f: the voltages that compensate the friction at the configuration
    /// `cfg`, the joint rates `theta_dot_rad_per_s` and the handle force
    /// `force_n`, V (zero when off). Control tick.
    pub fn voltage_v(
        &self,
        cfg: &Configuration<f32>,
        theta_dot_rad_per_s: &Vector3<f32>,
        force_n: &Vector3<f32>,
    ) -> Vector3<f32> {
        let mut u = Vector3::zeros();
        if !self.enabled || !(force_n.norm_squared() >= self.gate_force_n * self.gate_force_n) {
            return u;
        }
        // F · ẋ = (Jᵀ F) · θ̇: the hand's power into the platform.
        let x_dot = cfg.jacobian * theta_dot_rad_per_s;
        if !(force_n.dot(&x_dot) > 0.0) {
            return u;
        }
        let inv_zone = 1.0 / self.dead_zone_rad_per_s;
        for i in 0..3 {
            let w = theta_dot_rad_per_s[i];
            // Constant bounds: clamp's assertion folds away.
            let ramp = (w * inv_zone).clamp(-1.0, 1.0);
            let tau = self.dry_nm[i] * ramp + self.viscous_nm_s_per_rad[i] * w;
            u[i] = self.fraction * tau * self.volts_per_nm[i];
        }
        u
    }
}

impl Default for FrictionCompensation {
    /// [`FrictionCompensation::of_motor`] of the default motor (disabled).
    fn default() -> Self {
        Self::of_motor(&MotorParams::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use delta_core::Geometry;

    fn cfg() -> Configuration<f32> {
        Configuration::of(&Geometry::<f32>::default(), &Vector3::new(0.9, 1.0, 1.1)).unwrap()
    }

    #[test]
    fn the_ramp_the_gate_and_the_per_leg_values() {
        let motor = MotorParams::<f32>::default();
        let legs = [
            LegParams::none(),
            LegParams {
                dry_friction_nm: Some(3.0 * motor.dry_friction_nm),
                ..LegParams::none()
            },
            LegParams {
                resistance_ohm: Some(2.0 * motor.resistance_ohm),
                ..LegParams::none()
            },
        ];
        let f = FrictionCompensation::of_legs(&motor, &legs);
        assert!(f.enabled, "a leg gives its friction");
        assert!(!FrictionCompensation::of_motor(&motor).enabled);
        let n = motor.gear_ratio;
        let c_nm = n * motor.dry_friction_nm;
        let v_per_nm = 1.0 / motor.alpha_nm_per_v();
        assert!((f.dry_nm[0] - c_nm).abs() < 1e-7);
        assert!((f.dry_nm[1] - 3.0 * c_nm).abs() < 1e-7, "{:?}", f.dry_nm);
        // Twice R: half α, twice the voltage for the same torque.
        assert!((f.volts_per_nm[2] - 2.0 * v_per_nm).abs() < 1e-4);
        let dry_v = |i: usize| f.dry_nm[i] * f.volts_per_nm[i];
        let visc_v = |i: usize| f.viscous_nm_s_per_rad[i] * f.volts_per_nm[i];
        let cfg = cfg();
        // The hand's torque along +θ̇ on every joint: J⁻ᵀ of (1, 1, 1)·0.01.
        let hand = delta_controller_force(&cfg, &Vector3::new(0.01, 0.01, 0.01));
        let fast = Vector3::new(1.0, 1.0, 1.0);
        let u = f.voltage_v(&cfg, &fast, &hand);
        for i in 0..3 {
            let want = dry_v(i) + visc_v(i);
            assert!((u[i] - want).abs() < 1e-6, "{i}: {u:?}");
        }
        // In the dead zone: linear.
        let slow = Vector3::new(0.02, 0.02, 0.02);
        let u = f.voltage_v(&cfg, &slow, &hand);
        assert!((u[0] - (0.5 * dry_v(0) + 0.02 * visc_v(0))).abs() < 1e-6);
        // Hands off, or a hand that opposes the motion: nothing.
        assert_eq!(f.voltage_v(&cfg, &fast, &Vector3::zeros()), Vector3::zeros());
        assert_eq!(f.voltage_v(&cfg, &(-fast), &hand), Vector3::zeros());
        // At rest: nothing.
        assert_eq!(f.voltage_v(&cfg, &Vector3::zeros(), &hand), Vector3::zeros());
        let off = FrictionCompensation { enabled: false, ..f };
        assert_eq!(off.voltage_v(&cfg, &fast, &hand), Vector3::zeros());
        assert!(f.validate().is_ok());
        assert!(FrictionCompensation { fraction: 1.5, ..f }.validate().is_err());
    }

    /// The handle force whose joint torques are `tau_nm`.
    fn delta_controller_force(cfg: &Configuration<f32>, tau_nm: &Vector3<f32>) -> Vector3<f32> {
        crate::residual::external_force_n(cfg, tau_nm).unwrap()
    }
}
