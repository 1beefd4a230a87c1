//! Redundancy of the force sensor with the model: a generalised-momentum
//! observer (De Luca & Mattone 2003) estimates the external joint torque
//! from what the device knows without the force sensor — the encoders, the
//! voltages it applied and the dynamic model — and the tick compares it,
//! mapped to the handle (J⁻ᵀ), with the force sensor filtered the same way.
//! A reading that disagrees with the model by more than
//! [`Limits::force_model_mismatch_n`] on one axis for
//! [`Limits::force_model_persistence_ms`] is
//! [`FaultKind::ForceModelMismatch`] (wire code `ForceSensor`): an offset or
//! a drifting gain of the force sensor, or a motor that does not deliver
//! the torque the model expects (an open winding, a sagging supply).
//!
//! The observer, with p = M(θ) θ̇ the generalised momentum and the motors'
//! link torque τ_m = α U − β θ̇ + Γ_friction(θ̇) ((6.1.14), the voltage U the
//! device applied over the last tick):
//!
//! ```text
//! r = K_o ( p − p(0) − ∫ (τ_m − G + r) dt )
//! ```
//!
//! Since ṗ = Ṁ θ̇ + M θ̈ = τ_m + Jᵀ F − G + (Ṁ θ̇ − c) (4.3.1), c = C(θ, θ̇) θ̇,
//! ṙ = K_o (Jᵀ F − r): r is the external joint torque Jᵀ F through a
//! first-order low pass of bandwidth K_o, without any acceleration. The
//! velocity-product term Ṁ θ̇ − c = Cᵀ θ̇ is left out: quadratic in θ̇, it
//! is negligible at haptic speeds (measured: with it, from the full
//! [`DeltaModel::equation_terms_at`] and Ṁ by differences, the largest
//! fault-free residual of every scenario below changed by under 0.002 N)
//! and would cost about 320 instructions more per tick on the Cortex-M4F.
//! Discretised (forward Euler) it is exactly
//! r_k = (1 − a) r_{k−1} + a Jᵀ F with a = K_o dt, so the sensor goes
//! through the same filter
//! f_k = (1 − a) f_{k−1} + a F_k; both start at zero when the check starts
//! and so agree from the first tick on. The residual is
//! f − J⁻ᵀ r, N, with J⁻ᵀ = Uᵀ diag(1/d), d_i = u_i · J e_i (the
//! configuration's J = U⁻¹ diag(d)): no solve.
//!
//! The estimator's θ̇ is a filtered differentiator (cut-off ω_c, 200 rad/s),
//! so p lags the true momentum by ω_c/(s + ω_c); the torques the observer
//! integrates and the force reading go through the same lag (a Tustin low pass) to
//! stay in phase with it. Without that, every wall impact left a transient
//! of up to 1.5 N (a 2 N push onto the impedance wall); with it 0.5 N.
//!
//! M and G come from the model on the tick's [`Configuration`] (computed
//! once by the estimator; no kinematics is recomputed): G
//! ([`DeltaModel::gravity_at`]) and M's platform share every tick, M's leg
//! shares ([`DeltaModel::leg_mass_matrix_at`]) one leg per tick, so that
//! the check adds a third of M's cost to a tick (M moves little in the 3 ms
//! a leg's share may be old); the check starts once the three are fresh.
//! Control tick, fixed size, no allocation.
//!
//! **When it is checked** ([`crate::App`]): while Active (so homed) with
//! valid kinematics and plausible readings (the range/rate checks pass), and
//! more than 0.05 rad from the joint stops, whose torques are outside the
//! model; it restarts from zero on every entry to Active, after a stop and
//! after a gap in the ticks. In Idle and Fault the motors are off or
//! braked and the arms may rest on their stops; homing drives them into the
//! stops. It is not gated on voltage saturation: the observer uses the
//! voltage actually applied (after the voltage and current clamps), so a
//! saturated drive is still modelled.
//!
//! **Defaults and measurements** (the simulator, whose plant shares the
//! controller's model, so these are the floor of a real device's residual):
//! the largest |f − J⁻ᵀ r| on any axis in fault-free runs is 0.47 N over the
//! walls and circle scenarios of every strategy at 1 kHz (0.14-0.47 N by
//! strategy), 0.39 N over the 516 points of the stability map (1-8 kHz,
//! stiff walls that buzz included) and its 32 hand checks. The threshold
//! 1.5 N leaves three times that for what a real device adds (dry friction
//! n c is ≈ 0.16 N at the handle per joint and varies by tens of %; a 20 %
//! error in the task-space mass of 0.33-0.40 kg at 2 m/s² is 0.16 N) and
//! stays below the default injected sensor offset (2 N); the persistence
//! 20 ms outlasts the impact transients (under 10 ms); K_o = 50 rad/s
//! (τ = 20 ms) averages the encoder quantisation of θ̇ while a 3 N offset is
//! found within 36 ms (tests/it/residual.rs).

use delta_core::configuration::Configuration;
use delta_core::dynamics::DeltaModel;
use delta_core::nalgebra::{Matrix3, Vector3};
use delta_proto::DeviceSpec;

use crate::fault::FaultKind;
use crate::limits::Limits;

/// |d_i| below this (m per rad: the platform barely moves along the rod
/// when joint i turns, an arm stretched along its rod) makes J⁻ᵀ
/// ill-conditioned: the residual is not evaluated there.
const MIN_LEVER_M: f32 = 1.0e-3;

/// Within this of a joint stop, rad, the check pauses (restarts from zero
/// afterwards): a stop's torque is an external torque the force sensor does
/// not see (0.05 rad, about 3°; the stops act from their angle on).
const STOP_MARGIN_RAD: f32 = 0.05;

/// The observer and the sensor filter, started when the check starts
/// ([`ForceResidual::reset`] stops it).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Running {
    /// p(0) + ∫ (…) dt, N·m·s.
    integral_nm_s: Vector3<f32>,
    /// r: the observed external joint torque, N·m.
    r_nm: Vector3<f32>,
    /// The force sensor through the observer's filter, N.
    sensor_n: Vector3<f32>,
    /// The integrand τ_m − G − c of the last tick, N·m, and its lagged
    /// value (the velocity estimate's lag, see [`Lag`]).
    previous_torque_nm: Vector3<f32>,
    lagged_torque_nm: Vector3<f32>,
    /// The force reading of the last tick and its lagged value, N.
    previous_force_n: Vector3<f32>,
    lagged_force_n: Vector3<f32>,
    /// Consecutive ticks over the threshold.
    over_ticks: u32,
    /// Consecutive ticks each still joint's unexplained torque was over
    /// its threshold (the stuck-encoder check).
    stuck_ticks: [u32; 3],
    /// Ticks since the start, up to the settling time.
    ticks: u32,
}

/// The lag of the velocity estimate, ω_c/(s + ω_c) (the estimator's
/// θ̇ is the Tustin filtered differentiator s ω_c/(s + ω_c) of θ, so the
/// momentum p the observer differentiates is lagged by this): the same
/// Tustin low pass, y_k = c y_{k−1} + d (x_k + x_{k−1}), on the torques the
/// observer integrates and on the force reading keeps them in phase with p.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lag {
    c: f32,
    d: f32,
}

impl Lag {
    fn new(cutoff_rad_per_s: f32, period_s: f32) -> Self {
        let wt = cutoff_rad_per_s * period_s;
        Self {
            c: (2.0 - wt) / (2.0 + wt),
            d: wt / (2.0 + wt),
        }
    }

    fn step(&self, y: &Vector3<f32>, x: &Vector3<f32>, x_previous: &Vector3<f32>) -> Vector3<f32> {
        y * self.c + (x + x_previous) * self.d
    }
}

/// The model-based check of the force sensor (see the module
/// documentation). Fixed size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceResidual {
    /// The legs' shares of M ([`DeltaModel::leg_mass_matrix_at`]), one
    /// refreshed per tick, kg·m².
    leg_mass: [Matrix3<f32>; 3],
    /// The leg refreshed next.
    next_leg: usize,
    /// How many leg shares are fresh since the check (re)started (0-3).
    legs_ready: u8,
    /// a = K_o dt.
    gain: f32,
    lag: Lag,
    /// The persistence in ticks (at least 1).
    persistence_ticks: u32,
    /// [`Limits::force_model_settle_ms`] in ticks.
    settle_ticks: u32,
    running: Option<Running>,
    residual_n: Option<Vector3<f32>>,
    /// Ticks each joint's count has not changed (saturating).
    still_ticks: [u32; 3],
    /// [`Limits::encoder_stuck_still_ms`] in ticks.
    still_min_ticks: u32,
    /// [`Limits::encoder_stuck_persistence_ms`] in ticks (at least 1).
    stuck_persistence_ticks: u32,
    /// The unexplained torque a still joint may carry, N·m: factor × n c_i
    /// + margin ([`Limits::encoder_stuck_friction_factor`]).
    stuck_threshold_nm: [f32; 3],
    unexplained_nm: Option<Vector3<f32>>,
}

impl ForceResidual {
    /// A check for ticks of `period_s` seconds with the bandwidth and the
    /// persistence of `limits` (validated: K_o dt < 1), for a velocity
    /// estimate of cut-off `derivative_cutoff_rad_per_s`, on legs whose dry
    /// friction at the link is `dry_friction_nm` (n c_i, N·m). Offline.
    pub fn new(
        limits: &Limits,
        period_s: f32,
        derivative_cutoff_rad_per_s: f32,
        dry_friction_nm: &[f32; 3],
    ) -> Self {
        // Rounded to whole ticks (20 ms: 20 ticks at 1 kHz, 160 at 8 kHz).
        let in_ticks = |ms: u32| (ms as f32 * 1.0e-3 / period_s + 0.5) as u32;
        Self {
            still_ticks: [0; 3],
            still_min_ticks: in_ticks(limits.encoder_stuck_still_ms),
            stuck_persistence_ticks: in_ticks(limits.encoder_stuck_persistence_ms).max(1),
            stuck_threshold_nm: dry_friction_nm
                .map(|c| limits.encoder_stuck_friction_factor * c + limits.encoder_stuck_margin_nm),
            unexplained_nm: None,
            settle_ticks: in_ticks(limits.force_model_settle_ms),
            gain: limits.force_model_bandwidth_rad_per_s * period_s,
            lag: Lag::new(derivative_cutoff_rad_per_s, period_s),
            persistence_ticks: in_ticks(limits.force_model_persistence_ms).max(1),
            running: None,
            residual_n: None,
            leg_mass: [Matrix3::zeros(); 3],
            next_leg: 0,
            legs_ready: 0,
        }
    }

    /// Stops the check (it starts again from zero at the next
    /// [`ForceResidual::check`]): when it is not meaningful (not Active),
    /// and after a gap in the ticks.
    pub fn reset(&mut self) {
        self.running = None;
        self.residual_n = None;
        self.unexplained_nm = None;
        self.legs_ready = 0;
    }

    /// The last tick's unexplained joint torque Jᵀ f − r, N·m: what the
    /// force sensor says acts on each joint beyond what the observer
    /// explains from its motion (`None` while the check is stopped).
    pub fn unexplained_nm(&self) -> Option<Vector3<f32>> {
        self.unexplained_nm
    }

    /// The last tick's residual f − J⁻ᵀ r, N (`None` while the check is
    /// stopped or was not evaluated).
    pub fn residual_n(&self) -> Option<Vector3<f32>> {
        self.residual_n
    }

    /// One tick: advances the observer with the configuration, θ̇, rad/s,
    /// the voltages `applied_v`, V, applied since the last tick, the force
    /// reading `force_n`, N, and the tick's count changes `count_delta`; a
    /// fault when an axis's residual has exceeded
    /// [`Limits::force_model_mismatch_n`] for the persistence, or when a
    /// joint whose count has not moved carries more unexplained torque
    /// than its friction can hold (a stuck encoder, see the module
    /// documentation). Off ([`Limits::force_model_check`] and
    /// [`Limits::encoder_stuck_check`] false) it does nothing; near a
    /// joint stop of `spec` (where the stop's torque is outside the model)
    /// it pauses, and starts from zero when the arm leaves it. Control
    /// tick.
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &mut self,
        cfg: &Configuration<f32>,
        theta_dot_rad_per_s: &Vector3<f32>,
        applied_v: &Vector3<f32>,
        force_n: &Vector3<f32>,
        count_delta: &[i32; 3],
        model: &DeltaModel<f32>,
        spec: &DeviceSpec<f32>,
        limits: &Limits,
        period_s: f32,
    ) -> Result<(), FaultKind> {
        for (still, d) in self.still_ticks.iter_mut().zip(count_delta) {
            *still = if *d == 0 { still.saturating_add(1) } else { 0 };
        }
        if !(limits.force_model_check || limits.encoder_stuck_check) {
            return Ok(());
        }
        let (low, high) = (
            spec.lower_stop_rad + STOP_MARGIN_RAD,
            spec.upper_stop_rad - STOP_MARGIN_RAD,
        );
        if !cfg.theta_rad.iter().all(|q| (low..=high).contains(q)) {
            self.reset();
            return Ok(());
        }
        // M is refreshed one leg per tick (a third of its cost; M moves
        // little in 3 ms); the check starts once all three are fresh.
        let leg = self.next_leg;
        let (Ok(leg_mass), Ok(gravity_nm)) = (model.leg_mass_matrix_at(cfg, leg), model.gravity_at(cfg))
        else {
            // A singular configuration: the motion checks fault on it.
            self.reset();
            return Ok(());
        };
        self.leg_mass[leg] = leg_mass;
        self.next_leg = (leg + 1) % 3;
        if self.legs_ready < 3 {
            self.legs_ready += 1;
            if self.legs_ready < 3 {
                return Ok(());
            }
        }
        let mass =
            model.platform_mass_matrix_at(cfg) + self.leg_mass[0] + self.leg_mass[1] + self.leg_mass[2];
        let p = mass * theta_dot_rad_per_s;
        let torque = spec.motor.link_torques_nm(applied_v, theta_dot_rad_per_s) - gravity_nm;
        let Some(mut s) = self.running else {
            // Started with the lags in steady state and both low passes at
            // zero: r and the filtered reading agree from here on.
            self.running = Some(Running {
                integral_nm_s: p,
                r_nm: Vector3::zeros(),
                sensor_n: Vector3::zeros(),
                previous_torque_nm: torque,
                lagged_torque_nm: torque,
                previous_force_n: *force_n,
                lagged_force_n: *force_n,
                over_ticks: 0,
                stuck_ticks: [0; 3],
                ticks: 0,
            });
            self.residual_n = limits.force_model_check.then_some(Vector3::zeros());
            return Ok(());
        };
        s.lagged_torque_nm = self.lag.step(&s.lagged_torque_nm, &torque, &s.previous_torque_nm);
        s.previous_torque_nm = torque;
        s.lagged_force_n = self.lag.step(&s.lagged_force_n, force_n, &s.previous_force_n);
        s.previous_force_n = *force_n;
        s.integral_nm_s += (s.lagged_torque_nm + s.r_nm) * period_s;
        s.r_nm = (p - s.integral_nm_s) * (self.gain / period_s);
        s.sensor_n += (s.lagged_force_n - s.sensor_n) * self.gain;
        let residual = external_force_n(cfg, &s.r_nm).map(|f| s.sensor_n - f);
        self.residual_n = residual.filter(|_| limits.force_model_check);
        let unexplained = cfg.jacobian.transpose() * s.sensor_n - s.r_nm;
        self.unexplained_nm = Some(unexplained);
        let mut worst: Option<(u8, f32)> = None;
        let mut stuck: Option<(u8, f32)> = None;
        let judging = s.ticks.saturating_add(1) >= self.settle_ticks;
        for (joint, ((n, u), threshold)) in (0u8..).zip(
            s.stuck_ticks
                .iter_mut()
                .zip(unexplained.iter())
                .zip(self.stuck_threshold_nm),
        ) {
            let still = self.still_ticks[usize::from(joint)] >= self.still_min_ticks;
            // A NaN counts as over.
            let over = limits.encoder_stuck_check && judging && still && !(u.abs() <= threshold);
            *n = if over { n.saturating_add(1) } else { 0 };
            if *n >= self.stuck_persistence_ticks && stuck.is_none() {
                stuck = Some((joint, *u));
            }
        }
        if let (Some(e), true) = (residual, limits.force_model_check) {
            for (axis, v) in (0u8..).zip(e.iter()) {
                // A NaN counts as over (never silently passes).
                if !(v.abs() <= limits.force_model_mismatch_n)
                    && worst.map_or(true, |(_, w)| !(v.abs() <= w.abs()))
                {
                    worst = Some((axis, *v));
                }
            }
        }
        s.ticks = s.ticks.saturating_add(1);
        if s.ticks < self.settle_ticks {
            // Settling after the (re)start: observed, not judged.
            worst = None;
        }
        s.over_ticks = if worst.is_some() {
            s.over_ticks.saturating_add(1)
        } else {
            0
        };
        self.running = Some(s);
        if let Some((joint, unexplained_nm)) = stuck {
            return Err(FaultKind::EncoderStuck {
                joint,
                unexplained_nm,
            });
        }
        match worst {
            Some((axis, mismatch_n)) if s.over_ticks >= self.persistence_ticks => {
                Err(FaultKind::ForceModelMismatch { axis, mismatch_n })
            }
            _ => Ok(()),
        }
    }
}

/// F = J⁻ᵀ τ, N, for joint torques `tau_nm`, N·m, at `cfg`: with
/// J = U⁻¹ diag(d), d_i = u_i · J e_i, J⁻ᵀ τ = Uᵀ (τ_i / d_i). `None` near
/// a serial singularity (|d_i| < 1 mm/rad). Control tick (no solve).
///
/// ```
/// use delta_controller::residual::external_force_n;
/// use delta_core::configuration::Configuration;
/// use delta_core::nalgebra::Vector3;
/// use delta_core::Geometry;
///
/// let cfg = Configuration::of(&Geometry::<f32>::default(), &Vector3::new(0.9, 1.0, 1.1)).unwrap();
/// let f = Vector3::new(0.3, -1.0, 2.0);
/// // The joint torques of a handle force map back to it: Jᵀ F → F.
/// let back = external_force_n(&cfg, &(cfg.jacobian.transpose() * f)).unwrap();
/// assert!((back - f).norm() < 1e-4);
/// ```
pub fn external_force_n(cfg: &Configuration<f32>, tau_nm: &Vector3<f32>) -> Option<Vector3<f32>> {
    let u = &cfg.rods_m;
    let mut scaled = Vector3::zeros();
    for i in 0..3 {
        let d = u.row(i).transpose().dot(&cfg.jacobian.column(i));
        if !(d.abs() >= MIN_LEVER_M * delta_core::trig::sqrt_f32(cfg.rod_m(i).norm_squared())) {
            return None;
        }
        scaled[i] = tau_nm[i] / d;
    }
    Some(u.transpose() * scaled)
}
