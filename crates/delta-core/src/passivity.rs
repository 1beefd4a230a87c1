//! Time-domain passivity observer and controller (Hannaford and Ryu, "Time
//! domain passivity control of haptic interfaces", IEEE Trans. Robotics and
//! Automation 18(1), 2002) on the port between the device and a virtual
//! environment. Not in the dissertation.
//!
//! # Observer
//!
//! The environment is passive when the energy it has absorbed from the
//! device, E(k) = Σⱼ F_env,j−1 · (x_j − x_j−1), never goes negative, where
//! F_env is the force the *device exerts on the environment* (the opposite
//! of the force the environment renders on the platform) and x the platform
//! position. The force computed at tick j−1 is the one held (zero-order
//! hold) while the platform moves from x_j−1 to x_j, so the observer pairs
//! each displacement with the force of the previous tick: this is what
//! makes it see the energy a sampled wall generates (for a spring K it
//! measures ½K(x² − Σ Δx²): the ZOH returns ½K Σ Δx² more than it
//! stored, Colgate and Schenkel's mechanism).
//!
//! Optionally the observer credits the energy the device's own losses
//! dissipate on the same port: the joint damping β Σ |Δθ|²/T (back-EMF and
//! viscous friction, [`crate::motor::MotorParams::beta_nm_s_per_rad`]) and
//! the dry friction n c Σ |Δθ| (Coulomb, at the link). Colgate's bound
//! K < 2b/T is the condition that the viscous part covers what the ZOH
//! generates, Abbott and Okamura's K < 2 f_c/Δ that the Coulomb part covers
//! what a count of quantisation generates; with the credit the controller
//! acts only where the device itself would not keep the wall passive.
//!
//! # Controller
//!
//! While E(k) < 0 the controller adds a damper α(k) v(k) to the rendered
//! force, with α(k) = −E(k)/(T |v(k)|²) (the damping that dissipates the
//! deficit over the next tick), clamped to
//! [`PassivityParams::max_damping_n_s_per_m`] (a bounded force step on a
//! velocity near zero; the observer carries what was not dissipated to the
//! next ticks). The damper only acts while the environment is in contact
//! (outside contact the environment renders nothing, and a drag in free
//! space would be felt as such); the deficit waits for the next contact.
//!
//! Everything here is allocation-free and bounded: control tick.

use crate::Real;
use nalgebra::Vector3;

use crate::real;
use crate::validate::{self, Invalid};

/// Settings of the [`PassivityController`] (TOML `[control.passivity]`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PassivityParams<T> {
    /// Run the observer and the controller (default false: the
    /// dissertation's laws unchanged).
    pub enabled: bool,
    /// Largest damping the controller adds, N·s/m (20: the filtered
    /// velocity of one 46 µm encoder count at the wall is about 9 mm/s, so a
    /// larger damper turns each count into a force step that is itself
    /// ripple: with 200 N·s/m the light grip's stiffest stable wall at 1 kHz
    /// fell from 42 to 32 kN/m in `host-sim stability`).
    pub max_damping_n_s_per_m: T,
    /// Credit the device's own losses (joint damping β |θ̇|² and dry
    /// friction n c |θ̇|) to the observer (default true; see the module
    /// documentation).
    pub credit_device_losses: bool,
}

impl<T: Real> Default for PassivityParams<T> {
    fn default() -> Self {
        Self {
            enabled: false,
            max_damping_n_s_per_m: real(20.0),
            credit_device_losses: true,
        }
    }
}

impl<T: Real> PassivityParams<T> {
    /// Checks max_damping ≥ 0. Offline.
    pub fn validate(&self) -> Result<(), Invalid> {
        validate::non_negative("passivity.max_damping_n_s_per_m", self.max_damping_n_s_per_m)?;
        Ok(())
    }
}

/// The observer's state and the controller (see the module documentation).
///
/// ```
/// use delta_core::nalgebra::Vector3;
/// use delta_core::passivity::{PassivityController, PassivityParams};
///
/// // A sampled spring wall K = 20 kN/m at 1 kHz, pressed 1 mm and released:
/// // the observer sees the energy the ZOH generates.
/// let p = PassivityParams { enabled: true, credit_device_losses: false, ..Default::default() };
/// let mut pc = PassivityController::<f64>::new(p);
/// let (k, t) = (20_000.0, 1e-3);
/// for step in (0..=10).chain((0..10).rev()) {
///     let x = Vector3::new(0.0, 0.0, -1e-4 * step as f64);
///     let depth = -x.z;
///     let wall = Vector3::new(0.0, 0.0, k * depth);
///     let v = Vector3::new(0.0, 0.0, 0.0);
///     pc.observe(&x, &Vector3::zeros(), 0.0, 0.0, t);
///     pc.render(&wall, &v, depth > 0.0, t);
/// }
/// assert!(pc.energy_j() < 0.0); // ½ K Σ Δx² = 2 mJ generated
/// assert!((pc.energy_j() + 0.5 * k * 20.0 * 1e-8).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassivityController<T: Real> {
    params: PassivityParams<T>,
    energy_j: T,
    dissipated_j: T,
    previous_x_m: Option<Vector3<T>>,
    previous_theta_rad: Option<Vector3<T>>,
    /// Force on the environment held over the current tick, N.
    held_force_n: Vector3<T>,
    damping_n_s_per_m: T,
}

impl<T: Real> PassivityController<T> {
    /// A controller with an empty observer. Offline.
    pub fn new(params: PassivityParams<T>) -> Self {
        Self {
            params,
            energy_j: T::zero(),
            dissipated_j: T::zero(),
            previous_x_m: None,
            previous_theta_rad: None,
            held_force_n: Vector3::zeros(),
            damping_n_s_per_m: T::zero(),
        }
    }

    /// Whether the controller is enabled.
    pub fn enabled(&self) -> bool {
        self.params.enabled
    }

    /// E: energy the environment has absorbed (observer), J. Negative: it
    /// generated energy.
    pub fn energy_j(&self) -> T {
        self.energy_j
    }

    /// Energy the controller's damper has dissipated since construction
    /// or [`Self::reset`], J.
    pub fn dissipated_j(&self) -> T {
        self.dissipated_j
    }

    /// Damping the controller applied at the last tick, N·s/m.
    pub fn damping_n_s_per_m(&self) -> T {
        self.damping_n_s_per_m
    }

    /// Clears the observer and the dissipated energy.
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// Observer update at the start of a tick: the platform moved to `x_m`
    /// (m) under the force held since the last tick; `theta_rad` (rad),
    /// `beta_nm_s_per_rad` (joint damping) and `dry_friction_nm` (dry
    /// friction at the link, n c) give the credit of the device's own losses
    /// (ignored unless [`PassivityParams::credit_device_losses`]); `dt_s`
    /// the tick period, s. Control tick.
    pub fn observe(
        &mut self,
        x_m: &Vector3<T>,
        theta_rad: &Vector3<T>,
        beta_nm_s_per_rad: T,
        dry_friction_nm: T,
        dt_s: T,
    ) {
        if !self.params.enabled {
            return;
        }
        if let Some(prev) = self.previous_x_m {
            let dx = x_m - prev;
            self.energy_j += self.held_force_n.dot(&dx);
        }
        if self.params.credit_device_losses {
            if let Some(prev) = self.previous_theta_rad {
                if dt_s > T::zero() {
                    let dq = theta_rad - prev;
                    self.energy_j += beta_nm_s_per_rad * dq.norm_squared() / dt_s
                        + dry_friction_nm * (dq.x.abs() + dq.y.abs() + dq.z.abs());
                }
            }
            self.previous_theta_rad = Some(*theta_rad);
        }
        self.previous_x_m = Some(*x_m);
    }

    /// Controller: the damping α (N·s/m) to add at platform (or reference)
    /// velocity `velocity_m_per_s` (m/s): −E/(T |v|²) while the observed
    /// energy E is negative and `in_contact`, clamped to
    /// [`PassivityParams::max_damping_n_s_per_m`]; 0 otherwise or when
    /// disabled. Counts the expected dissipation α |v|² T. The caller
    /// applies the damper and tells [`Self::hold`] the resulting force.
    /// Control tick.
    pub fn damping(&mut self, velocity_m_per_s: &Vector3<T>, in_contact: bool, dt_s: T) -> T {
        let v2 = velocity_m_per_s.norm_squared();
        let mut alpha = T::zero();
        if self.params.enabled
            && in_contact
            && self.energy_j < T::zero()
            && v2 > T::zero()
            && dt_s > T::zero()
        {
            alpha = -self.energy_j / (dt_s * v2);
            if alpha > self.params.max_damping_n_s_per_m {
                alpha = self.params.max_damping_n_s_per_m;
            }
            if !alpha.is_finite() {
                alpha = T::zero();
            }
            self.dissipated_j += alpha * v2 * dt_s;
        }
        self.damping_n_s_per_m = alpha;
        alpha
    }

    /// The force the device exerts on the environment over the coming tick,
    /// N (for the next [`Self::observe`]). Control tick.
    pub fn hold(&mut self, force_on_environment_n: &Vector3<T>) {
        self.held_force_n = *force_on_environment_n;
    }

    /// Impedance-type port in one call: the environment renders `force_n`
    /// (N) on the platform moving at `velocity_m_per_s` (m/s); returns
    /// `force_n − α v` ([`Self::damping`]) and holds its opposite (the
    /// force on the environment). Disabled: returns `force_n` unchanged.
    /// Control tick.
    pub fn render(
        &mut self,
        force_n: &Vector3<T>,
        velocity_m_per_s: &Vector3<T>,
        in_contact: bool,
        dt_s: T,
    ) -> Vector3<T> {
        if !self.params.enabled {
            return *force_n;
        }
        let alpha = self.damping(velocity_m_per_s, in_contact, dt_s);
        let out = force_n - velocity_m_per_s * alpha;
        self.hold(&-out);
        out
    }
}

crate::impl_cast!(PassivityParams {
    enabled,
    max_damping_n_s_per_m,
    credit_device_losses
});

#[cfg(test)]
mod tests {
    use super::*;

    fn params(credit: bool) -> PassivityParams<f64> {
        PassivityParams {
            enabled: true,
            max_damping_n_s_per_m: 1e6,
            credit_device_losses: credit,
        }
    }

    #[test]
    fn the_observer_sees_half_k_sum_dx2_generated_by_a_sampled_spring() {
        // The generated energy ½ K Σ Δx² shrinks with the step.
        let k = 1000.0;
        for steps in [1000usize, 10] {
            let mut pc = PassivityController::new(PassivityParams {
                max_damping_n_s_per_m: 0.0,
                ..params(false)
            });
            let dx = 1e-3 / steps as f64;
            let path = (0..=steps).chain((0..steps).rev());
            for i in path {
                let x = Vector3::new(-dx * i as f64, 0.0, 0.0);
                pc.observe(&x, &Vector3::zeros(), 0.0, 0.0, 1e-3);
                pc.render(&Vector3::new(k * -x.x, 0.0, 0.0), &Vector3::zeros(), true, 1e-3);
            }
            let expected = -0.5 * k * (2 * steps) as f64 * dx * dx;
            assert!((pc.energy_j() - expected).abs() < 1e-12, "{}", pc.energy_j());
            assert!(pc.energy_j() < 0.0);
            assert_eq!(pc.dissipated_j(), 0.0);
        }
    }

    #[test]
    fn the_damper_dissipates_the_deficit_and_only_in_contact() {
        let mut pc = PassivityController::new(params(false));
        pc.energy_j = -1e-3;
        let v = Vector3::new(0.0, 0.0, 0.1);
        let t = 1e-3;
        // Not in contact: nothing.
        let f = pc.render(&Vector3::zeros(), &v, false, t);
        assert_eq!(f, Vector3::zeros());
        // In contact: α = 1e-3 / (1e-3 · 0.01) = 100 N·s/m, against v.
        let f = pc.render(&Vector3::zeros(), &v, true, t);
        assert!((pc.damping_n_s_per_m() - 100.0).abs() < 1e-9);
        assert!((f.z + 10.0).abs() < 1e-9);
        assert!((pc.dissipated_j() - 1e-3).abs() < 1e-12);
        // The platform moves v·T against the damper: the observer gets it back.
        pc.previous_x_m = Some(Vector3::zeros());
        pc.observe(&(v * t), &Vector3::zeros(), 0.0, 0.0, t);
        assert!(pc.energy_j().abs() < 1e-12, "{}", pc.energy_j());
        // Clamped damping.
        let mut c = PassivityController::new(PassivityParams {
            max_damping_n_s_per_m: 5.0,
            ..params(false)
        });
        c.energy_j = -1.0;
        c.render(&Vector3::zeros(), &v, true, t);
        assert_eq!(c.damping_n_s_per_m(), 5.0);
    }

    #[test]
    fn device_damping_is_credited() {
        let mut pc = PassivityController::new(params(true));
        pc.observe(&Vector3::zeros(), &Vector3::zeros(), 0.01, 0.02, 1e-3);
        pc.observe(
            &Vector3::zeros(),
            &Vector3::new(1e-3, 0.0, -1e-3),
            0.01,
            0.02,
            1e-3,
        );
        // β |Δθ|²/T + n c Σ|Δθ|.
        let expected = 0.01 * 2e-6 / 1e-3 + 0.02 * 2e-3;
        assert!((pc.energy_j() - expected).abs() < 1e-15, "{}", pc.energy_j());
        let off = PassivityController::new(PassivityParams::<f64>::default());
        assert!(!off.enabled());
        let mut off = off;
        let f = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(off.render(&f, &Vector3::new(1.0, 0.0, 0.0), true, 1e-3), f);
    }
}
