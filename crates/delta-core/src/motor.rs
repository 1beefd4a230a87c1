//! DC motor + gearbox of each leg (dissertation section 6.1, (6.1.1)-(6.1.15)),
//! Pittman GM8724S008 values of Table 3.
//!
//! With the armature inductance neglected (L/R ≈ 0, (6.1.3)), the motor of
//! leg i seen at the lower link (joint side of the n:1 gearbox) obeys
//! (6.1.9): J_m n² θ̈ = n τ_friction + n (K_T U/R − K_T K_v n θ̇ / R) − τ, i.e.
//! in matrix form (6.1.14) M_m θ̈ = Γ_friction + α U − β θ̇ − Γ with
//! M_m = J_m n², α = n K_T/R and β = b n² + n² K_T K_v/R.
//!
//! Two corrections to the printed matrix form (see ERRATA): the viscous term
//! b acts on the rotor speed n θ̇ and is reflected by another n, so β carries
//! b n² (printed: b n); the dry friction c acts on the rotor too and reaches
//! the link as n c (the printed (6.1.15) drops the n), always opposing the
//! motion (the printed sign says otherwise).

use crate::validate::{non_negative, positive, Invalid};
use crate::Real;
use nalgebra::Vector3;

use crate::real;

/// Parameters of one motor + gearbox; all three legs use the same.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct MotorParams<T> {
    /// n: gearbox reduction (motor turns per link turn), Table 3: 6.3.
    pub gear_ratio: T,
    /// R: armature resistance, Ω (Table 3: 4.33).
    pub resistance_ohm: T,
    /// K_v: back-EMF constant, V·s/rad (Table 3: 0.0218).
    pub back_emf_v_s_per_rad: T,
    /// K_T: torque constant, N·m/A (Table 3: 0.0218).
    pub torque_constant_nm_per_a: T,
    /// b: viscous friction at the rotor, N·m·s/rad (Table 3: 1.4e-6).
    pub viscous_friction_nm_s_per_rad: T,
    /// J_m: rotor inertia, kg·m² (Table 3: 1.6e-6).
    pub rotor_inertia_kgm2: T,
    /// c: dry (Coulomb) friction at the rotor, N·m (Table 3: 0.0025).
    pub dry_friction_nm: T,
    /// Supply voltage: |U| is limited to this, V (12 V, section 7.1).
    pub supply_v: T,
    /// Link speed below which the dry friction is smoothed, rad/s:
    /// τ = n c tanh(θ̇ / ω_s) instead of n c sign(θ̇) (6.1.12). Not in the
    /// dissertation; 0.02 rad/s (about 1 °/s, well below the motions of
    /// surgery training) removes the chatter of sign() in fixed-step
    /// integration while keeping 96 % of the friction at 0.04 rad/s.
    pub friction_smoothing_rad_per_s: T,
}

impl<T: Real> Default for MotorParams<T> {
    fn default() -> Self {
        Self {
            gear_ratio: real(6.3),
            resistance_ohm: real(4.33),
            back_emf_v_s_per_rad: real(0.0218),
            torque_constant_nm_per_a: real(0.0218),
            viscous_friction_nm_s_per_rad: real(1.4e-6),
            rotor_inertia_kgm2: real(1.6e-6),
            dry_friction_nm: real(0.0025),
            supply_v: real(12.0),
            friction_smoothing_rad_per_s: real(0.02),
        }
    }
}

impl<T: Real> MotorParams<T> {
    /// Checks signs and finiteness. Offline / at parameter load.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (name, v) in [
            ("gear_ratio", self.gear_ratio),
            ("resistance_ohm", self.resistance_ohm),
            ("torque_constant_nm_per_a", self.torque_constant_nm_per_a),
            ("supply_v", self.supply_v),
            ("friction_smoothing_rad_per_s", self.friction_smoothing_rad_per_s),
        ] {
            positive(name, v)?;
        }
        for (name, v) in [
            ("back_emf_v_s_per_rad", self.back_emf_v_s_per_rad),
            (
                "viscous_friction_nm_s_per_rad",
                self.viscous_friction_nm_s_per_rad,
            ),
            ("rotor_inertia_kgm2", self.rotor_inertia_kgm2),
            ("dry_friction_nm", self.dry_friction_nm),
        ] {
            non_negative(name, v)?;
        }
        Ok(())
    }

    /// α = n K_T / R: link torque per volt at standstill, N·m/V (6.1.14).
    pub fn alpha_nm_per_v(&self) -> T {
        self.gear_ratio * self.torque_constant_nm_per_a / self.resistance_ohm
    }

    /// β = b n² + n² K_T K_v / R: viscous plus back-EMF damping at the link,
    /// N·m·s/rad ((6.1.14) with the reflected-viscous erratum).
    pub fn beta_nm_s_per_rad(&self) -> T {
        let n2 = self.gear_ratio * self.gear_ratio;
        self.viscous_friction_nm_s_per_rad * n2
            + n2 * self.torque_constant_nm_per_a * self.back_emf_v_s_per_rad / self.resistance_ohm
    }

    /// M_m = J_m n²: rotor inertia reflected to the link, kg·m² (6.1.7).
    pub fn reflected_inertia_kgm2(&self) -> T {
        self.rotor_inertia_kgm2 * self.gear_ratio * self.gear_ratio
    }

    /// Clamps a commanded voltage to ±supply, V. NaN becomes 0 V (never
    /// drive on a NaN). Control tick.
    pub fn saturate_v(&self, u_v: T) -> T {
        if u_v > self.supply_v {
            self.supply_v
        } else if u_v < -self.supply_v {
            -self.supply_v
        } else if u_v.is_finite() {
            u_v
        } else {
            T::zero() // NaN: every comparison above was false
        }
    }

    /// Dry friction at the link, −n c tanh(θ̇/ω_s), N·m ((6.1.10), (6.1.13),
    /// smoothed; see [`MotorParams::friction_smoothing_rad_per_s`]).
    pub fn dry_friction_torque_nm(&self, theta_dot_rad_per_s: T) -> T {
        let x = theta_dot_rad_per_s / self.friction_smoothing_rad_per_s;
        // Beyond |x| = 20 tanh rounds to ±1 in f32 and f64 (libm returns
        // ±(1 − tiny) there): skip the exponentials, same result.
        let t = if x > real(20.0) {
            T::one()
        } else if x < real(-20.0) {
            -T::one()
        } else {
            x.tanh()
        };
        -self.gear_ratio * self.dry_friction_nm * t
    }

    /// Torque the motor delivers to the link, N·m, excluding the reflected
    /// rotor inertia (which belongs on the left of (6.1.14)):
    /// Γ_friction + α sat(U) − β θ̇. Plant simulation and control tick.
    pub fn link_torque_nm(&self, u_v: T, theta_dot_rad_per_s: T) -> T {
        self.alpha_nm_per_v() * self.saturate_v(u_v) - self.beta_nm_s_per_rad() * theta_dot_rad_per_s
            + self.dry_friction_torque_nm(theta_dot_rad_per_s)
    }

    /// [`MotorParams::link_torque_nm`] for the three legs.
    pub fn link_torques_nm(&self, u_v: &Vector3<T>, theta_dot_rad_per_s: &Vector3<T>) -> Vector3<T> {
        Vector3::new(
            self.link_torque_nm(u_v.x, theta_dot_rad_per_s.x),
            self.link_torque_nm(u_v.y, theta_dot_rad_per_s.y),
            self.link_torque_nm(u_v.z, theta_dot_rad_per_s.z),
        )
    }

    /// Voltage that produces link torque `tau_nm` at standstill, τ/α, V
    /// (used for gravity compensation, G/α). Control tick.
    pub fn voltage_for_torque_v(&self, tau_nm: T) -> T {
        tau_nm / self.alpha_nm_per_v()
    }

    /// Armature current for voltage `u_v` at link speed θ̇, A (6.1.3).
    pub fn current_a(&self, u_v: T, theta_dot_rad_per_s: T) -> T {
        (self.saturate_v(u_v) - self.back_emf_v_s_per_rad * self.gear_ratio * theta_dot_rad_per_s)
            / self.resistance_ohm
    }
}

crate::impl_cast!(MotorParams {
    gear_ratio,
    resistance_ohm,
    back_emf_v_s_per_rad,
    torque_constant_nm_per_a,
    viscous_friction_nm_s_per_rad,
    rotor_inertia_kgm2,
    dry_friction_nm,
    supply_v,
    friction_smoothing_rad_per_s,
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::Requirement;

    #[test]
    fn table_3_derived_constants() {
        let m = MotorParams::<f64>::default();
        assert!((m.alpha_nm_per_v() - 6.3 * 0.0218 / 4.33).abs() < 1e-15);
        let beta = 1.4e-6 * 6.3 * 6.3 + 6.3 * 6.3 * 0.0218 * 0.0218 / 4.33;
        assert!((m.beta_nm_s_per_rad() - beta).abs() < 1e-15);
        assert!((m.reflected_inertia_kgm2() - 1.6e-6 * 39.69).abs() < 1e-18);
        assert_eq!(m.validate(), Ok(()));
    }

    #[test]
    fn stall_torque_and_no_load_speed() {
        let m = MotorParams::<f64>::default();
        // At stall the motor gives α·12 V minus nothing but (zero-speed) friction.
        assert!((m.link_torque_nm(12.0, 0.0) - m.alpha_nm_per_v() * 12.0).abs() < 1e-15);
        // Saturation.
        assert_eq!(m.link_torque_nm(100.0, 0.0), m.link_torque_nm(12.0, 0.0));
        assert_eq!(m.saturate_v(f64::NAN), 0.0);
        // No-load speed: α U = β ω + n c (tanh ≈ 1).
        let w = (m.alpha_nm_per_v() * 12.0 - m.gear_ratio * m.dry_friction_nm) / m.beta_nm_s_per_rad();
        assert!(
            m.link_torque_nm(12.0, w).abs() < 1e-9,
            "{}",
            m.link_torque_nm(12.0, w)
        );
    }

    #[test]
    fn friction_opposes_motion() {
        let m = MotorParams::<f64>::default();
        assert!(m.link_torque_nm(0.0, 1.0) < 0.0);
        assert!(m.link_torque_nm(0.0, -1.0) > 0.0);
        assert_eq!(m.link_torque_nm(0.0, 0.0), 0.0);
        // n·c at the link once moving (ERRATA reading).
        assert!((m.dry_friction_torque_nm(1.0) + 6.3 * 0.0025).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let m = MotorParams::<f64> {
            resistance_ohm: 0.0,
            ..Default::default()
        };
        assert_eq!(
            m.validate(),
            Err(Invalid::new("resistance_ohm", Requirement::Positive))
        );
        let m = MotorParams::<f64> {
            dry_friction_nm: -1.0,
            ..Default::default()
        };
        assert_eq!(
            m.validate(),
            Err(Invalid::new("dry_friction_nm", Requirement::NonNegative))
        );
    }
}
