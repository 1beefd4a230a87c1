//! The safety limits checked every tick, each with its own fault code
//! ([`Limits`], the settings; [`Monitor`], the state they need between
//! ticks): plausibility of the sensors (non-finite values, force range and
//! rate, encoder steps no motion can explain), motion limits (joint speed,
//! platform velocity threshold, sanity workspace), the motors (current
//! limit, I²t winding-temperature model) and tick overruns.
//!
//! A fault puts the motors into the brake (windings shorted) from the same
//! tick on; see [`crate::App`].

use delta_core::motor::MotorParams;
use delta_core::nalgebra::{ComplexField, Vector3};
use delta_core::validate::{self, Invalid};

use crate::estimator::Estimate;
use crate::fault::FaultKind;

/// I²t model of the winding temperature of one motor: a first-order thermal
/// network, rise' = (i² R R_th − rise)/τ.
///
/// Table 3 gives no thermal data for the Pittman GM8724S008; the defaults
/// are typical of 30 mm brush motors of that class (our assumptions):
/// winding-to-ambient resistance 20 K/W, winding time constant 60 s, an
/// allowed rise of 80 K (class-F 155 °C winding in a 40 °C enclosure, with
/// margin). The continuous current is then √(80 / (20 · 4.33)) = 0.96 A; a
/// motor stalled at 12 V (2.77 A, 33 W) trips after
/// −60 · ln(1 − 80/665) ≈ 7.7 s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalModel {
    /// Winding-to-ambient thermal resistance, K/W (20).
    pub resistance_k_per_w: f32,
    /// Thermal time constant of the winding, s (60).
    pub time_constant_s: f32,
    /// Allowed temperature rise above ambient, K (80).
    pub max_rise_k: f32,
}

impl Default for ThermalModel {
    fn default() -> Self {
        Self {
            resistance_k_per_w: 20.0,
            time_constant_s: 60.0,
            max_rise_k: 80.0,
        }
    }
}

/// The limits of [`Monitor`] (all SI, unit in every name). Defaults are
/// documented per field; the dissertation gives none of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Symmetric motor voltage limit, V (the supply, 12; a clamp, not a
    /// fault).
    pub max_voltage_v: f32,
    /// Peak winding current, A (3.5, 1.26 × the 12 V stall current): the
    /// voltage is clamped so that the estimated current (U − K_v n θ̇)/R
    /// stays within it (a clamp, not a fault).
    pub max_current_a: f32,
    /// A joint faster than this is a fault, rad/s (20).
    pub max_joint_speed_rad_per_s: f32,
    /// Platform velocity threshold, m/s (1.0; cataract-surgery motions stay
    /// below 0.1 m/s): faster → brake and [`FaultKind::VelocityLimit`], as
    /// commercial devices do.
    pub max_platform_speed_m_per_s: f32,
    /// The platform must stay within this distance of the base centre, m
    /// (0.16; the reach bound of the default geometry is 0.167 m).
    pub workspace_radius_m: f32,
    /// The platform must stay above this height, m (0.02).
    pub workspace_min_z_m: f32,
    /// A force reading beyond this on any axis is implausible, N (40: twice
    /// the ±20 N range of the handle).
    pub max_force_n: f32,
    /// A force reading that changes faster than this on any axis is
    /// implausible, N/s (50 000, 50 N per 1 ms tick; the stiffest contact
    /// of the walls scenario changes the reading by under 5 N per tick).
    pub max_force_rate_n_per_s: f32,
    /// The largest joint acceleration a count step may imply, rad/s²
    /// (20 000: the simulator's most violent motions reach 4 100 (admittance
    /// hitting the walls) and 5 650 rad/s² (the modal strategy running
    /// away); a 100-count glitch at 1 kHz implies 49 000). A tick whose
    /// second difference of the counts exceeds `max_joint_acceleration × dt²`
    /// plus three counts of quantisation (44 counts at 1 kHz, 3.6 at 8 kHz)
    /// is an encoder fault.
    pub max_joint_acceleration_rad_per_s2: f32,
    /// Check the force sensor against the model while Active
    /// ([`crate::residual`], [`FaultKind::ForceModelMismatch`]; true).
    pub force_model_check: bool,
    /// The force sensor may disagree with the model's estimate of the
    /// handle force by this much on an axis, N (1.5: three times the
    /// largest fault-free residual measured on the simulator, 0.47 N, and
    /// below the 2 N default injected offset; see [`crate::residual`]).
    pub force_model_mismatch_n: f32,
    /// ... for this long before it is a fault, ms (20: longer than the
    /// wall-impact transients, under 10 ms; rounded to whole ticks).
    pub force_model_persistence_ms: u32,
    /// The check judges only after this long from its (re)start, ms (100):
    /// enabling on a sagged platform (after a fault) engages a wall at
    /// full voltage, and the reversal under saturation left a model
    /// mismatch of over 1.5 N for 25 ms (measured: a host stall, then
    /// re-enabling impedance 7 mm inside the wall) that no sensor fault
    /// caused.
    pub force_model_settle_ms: u32,
    /// K_o: the bandwidth of the momentum observer and of the sensor's
    /// matching filter, rad/s (50, a time constant of 20 ms; at most half
    /// the tick rate).
    pub force_model_bandwidth_rad_per_s: f32,
    /// Check the encoders for a stuck count while Active
    /// ([`crate::residual`], [`FaultKind::EncoderStuck`]; true).
    pub encoder_stuck_check: bool,
    /// A joint whose count has not changed for at least this long, ms (10),
    /// ...
    pub encoder_stuck_still_ms: u32,
    /// ... while the unexplained torque on it exceeds this factor times its
    /// dry friction n c_i ([`crate::Config::friction`], the controller's
    /// per-leg value) plus [`Limits::encoder_stuck_margin_nm`] (3.0: the
    /// as-built friction tolerance ×0.5-3 of an uncalibrated device;
    /// after identification a smaller factor is safe) ...
    pub encoder_stuck_friction_factor: f32,
    /// ... plus this, N·m (0.02: the gravity error of masses 20 % off) ...
    pub encoder_stuck_margin_nm: f32,
    /// ... for this long, ms (10), has a stuck encoder.
    pub encoder_stuck_persistence_ms: u32,
    /// Winding temperature model.
    pub thermal: ThermalModel,
    /// This many overrun ticks in a row are a fault (3).
    pub max_consecutive_overruns: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_voltage_v: 12.0,
            max_current_a: 3.5,
            max_joint_speed_rad_per_s: 20.0,
            max_platform_speed_m_per_s: 1.0,
            workspace_radius_m: 0.16,
            workspace_min_z_m: 0.02,
            max_force_n: 40.0,
            max_force_rate_n_per_s: 50_000.0,
            max_joint_acceleration_rad_per_s2: 20_000.0,
            force_model_check: true,
            force_model_mismatch_n: 1.5,
            force_model_persistence_ms: 20,
            force_model_settle_ms: 100,
            force_model_bandwidth_rad_per_s: 50.0,
            encoder_stuck_check: true,
            encoder_stuck_still_ms: 10,
            encoder_stuck_friction_factor: 3.0,
            encoder_stuck_margin_nm: 0.02,
            encoder_stuck_persistence_ms: 10,
            thermal: ThermalModel::default(),
            max_consecutive_overruns: 3,
        }
    }
}

impl Limits {
    /// Checks every field (the voltage against `supply_v`). Offline.
    pub fn validate(&self, supply_v: f32) -> Result<(), Invalid> {
        validate::in_range(
            "limits.max_voltage_v",
            self.max_voltage_v,
            f32::MIN_POSITIVE,
            supply_v,
        )?;
        for (name, v) in [
            ("limits.max_current_a", self.max_current_a),
            ("limits.max_joint_speed_rad_per_s", self.max_joint_speed_rad_per_s),
            (
                "limits.max_platform_speed_m_per_s",
                self.max_platform_speed_m_per_s,
            ),
            ("limits.workspace_radius_m", self.workspace_radius_m),
            ("limits.max_force_n", self.max_force_n),
            ("limits.max_force_rate_n_per_s", self.max_force_rate_n_per_s),
            (
                "limits.max_joint_acceleration_rad_per_s2",
                self.max_joint_acceleration_rad_per_s2,
            ),
            ("limits.force_model_mismatch_n", self.force_model_mismatch_n),
            (
                "limits.force_model_bandwidth_rad_per_s",
                self.force_model_bandwidth_rad_per_s,
            ),
            (
                "limits.thermal.resistance_k_per_w",
                self.thermal.resistance_k_per_w,
            ),
            ("limits.thermal.time_constant_s", self.thermal.time_constant_s),
            ("limits.thermal.max_rise_k", self.thermal.max_rise_k),
        ] {
            validate::positive(name, v)?;
        }
        validate::finite("limits.workspace_min_z_m", self.workspace_min_z_m)?;
        for (name, v) in [
            (
                "limits.encoder_stuck_friction_factor",
                self.encoder_stuck_friction_factor,
            ),
            ("limits.encoder_stuck_margin_nm", self.encoder_stuck_margin_nm),
        ] {
            validate::non_negative(name, v)?;
        }
        Ok(())
    }
}

/// The state the limits need between ticks. Fixed size, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Monitor {
    previous_force_n: Option<Vector3<f32>>,
    previous_step_counts: Option<[i32; 3]>,
    /// e^(−dt/τ) of the thermal model.
    thermal_decay: f32,
    rise_k: [f32; 3],
    overrun_streak: u32,
}

impl Monitor {
    /// A monitor for ticks of `period_s` seconds.
    pub fn new(limits: &Limits, period_s: f32) -> Self {
        Self {
            previous_force_n: None,
            previous_step_counts: None,
            thermal_decay: ComplexField::exp(-period_s / limits.thermal.time_constant_s),
            rise_k: [0.0; 3],
            overrun_streak: 0,
        }
    }

    /// Forgets the sensor history (after the encoders are referenced again).
    pub fn reset_sensors(&mut self) {
        self.previous_force_n = None;
        self.previous_step_counts = None;
    }

    /// Estimated winding temperature rise of each motor, K.
    pub fn winding_rise_k(&self) -> [f32; 3] {
        self.rise_k
    }

    /// Plausibility of the raw readings, every tick: non-finite values,
    /// force range and rate, encoder steps no motion explains. Control tick.
    pub fn sensors(
        &mut self,
        est: &Estimate,
        limits: &Limits,
        period_s: f32,
        rad_per_count: f32,
    ) -> Result<(), FaultKind> {
        let m = &est.measurement;
        if !(validate::all_finite(&m.force_n)
            && validate::all_finite(&m.theta_dot_rad_per_s)
            && validate::all_finite(&m.configuration.theta_rad))
        {
            return Err(FaultKind::NonFinite);
        }
        let max_step_n = limits.max_force_rate_n_per_s * period_s;
        for axis in 0..3u8 {
            let f = m.force_n[usize::from(axis)];
            if !(f.abs() <= limits.max_force_n) {
                self.previous_force_n = None;
                return Err(FaultKind::ForceRange { axis, force_n: f });
            }
            if let Some(prev) = self.previous_force_n {
                let df = f - prev[usize::from(axis)];
                if !(df.abs() <= max_step_n) {
                    self.previous_force_n = Some(m.force_n);
                    return Err(FaultKind::ForceRate {
                        axis,
                        rate_n_per_s: df / period_s,
                    });
                }
            }
        }
        self.previous_force_n = Some(m.force_n);
        // Second difference of the counts: physical accelerations move it by
        // a·dt²/q; quantisation by at most ±2 counts.
        let bound = limits.max_joint_acceleration_rad_per_s2 * period_s * period_s / rad_per_count + 3.0;
        // Before the first difference the device is taken at rest (power-up,
        // a re-reference): a first step is checked against zero.
        if let (prev, true) = (self.previous_step_counts.unwrap_or([0; 3]), est.has_previous) {
            for joint in 0..3u8 {
                let j = usize::from(joint);
                let jump = est.count_delta[j].wrapping_sub(prev[j]);
                if !((jump.unsigned_abs() as f32) <= bound) {
                    self.previous_step_counts = Some(est.count_delta);
                    return Err(FaultKind::EncoderJump { joint, counts: jump });
                }
            }
        }
        if est.has_previous {
            self.previous_step_counts = Some(est.count_delta);
        }
        Ok(())
    }

    /// The motion limits once homed: kinematics, joint speed, platform
    /// velocity threshold, sanity workspace. Control tick.
    pub fn motion(est: &Estimate, limits: &Limits) -> Result<(), FaultKind> {
        est.kinematics.map_err(FaultKind::Estimation)?;
        let m = &est.measurement;
        for (joint, w) in (0u8..).zip(m.theta_dot_rad_per_s.iter()) {
            if !(w.abs() <= limits.max_joint_speed_rad_per_s) {
                return Err(FaultKind::SpeedLimit { joint });
            }
        }
        let v = delta_core::trig::sqrt_f32(m.x_dot_m_per_s.norm_squared());
        if !(v <= limits.max_platform_speed_m_per_s) {
            return Err(FaultKind::VelocityLimit { speed_m_per_s: v });
        }
        let x = m.configuration.x_m;
        if !(delta_core::trig::sqrt_f32(x.norm_squared()) <= limits.workspace_radius_m
            && x.z >= limits.workspace_min_z_m)
        {
            return Err(FaultKind::WorkspaceLimit);
        }
        Ok(())
    }

    /// Clamps the voltages to ±the voltage limit and to the current limit:
    /// |U − K_v n θ̇| ≤ i_max R. Control tick.
    pub fn limit_output(
        u_v: &Vector3<f32>,
        theta_dot: &Vector3<f32>,
        motor: &MotorParams<f32>,
        limits: &Limits,
    ) -> Vector3<f32> {
        let v_max = limits.max_voltage_v;
        let i_r = limits.max_current_a * motor.resistance_ohm;
        let emf_per_rad_s = motor.back_emf_v_s_per_rad * motor.gear_ratio;
        Vector3::from_fn(|k, _| {
            let emf = emf_per_rad_s * theta_dot[k];
            // Inputs are finite here (the step's voltages and θ̇ are checked
            // before), so plain comparisons clamp: ARMv7-M has no min/max
            // instruction and `f32::min`/`max` are libm calls (~12
            // instructions each, 12 per tick).
            let current_limited = greater(lesser(u_v[k], emf + i_r), emf - i_r);
            greater(lesser(current_limited, v_max), -v_max)
        })
    }

    /// Advances the thermal model by one tick with the voltages applied over
    /// it and the joint rates; a fault when a winding is over its allowed
    /// rise. Control tick.
    pub fn thermal(
        &mut self,
        applied_v: &Vector3<f32>,
        theta_dot: &Vector3<f32>,
        motor: &MotorParams<f32>,
        limits: &Limits,
    ) -> Result<(), FaultKind> {
        let emf_per_rad_s = motor.back_emf_v_s_per_rad * motor.gear_ratio;
        let r = motor.resistance_ohm;
        let gain = 1.0 - self.thermal_decay;
        let mut over = None;
        for (k, rise) in self.rise_k.iter_mut().enumerate() {
            let i = (applied_v[k] - emf_per_rad_s * theta_dot[k]) / r;
            let steady = i * i * r * limits.thermal.resistance_k_per_w;
            if steady.is_finite() {
                *rise += (steady - *rise) * gain;
            }
            if over.is_none() && *rise > limits.thermal.max_rise_k {
                over = Some(k as u8);
            }
        }
        match over {
            Some(motor) => Err(FaultKind::Thermal {
                motor,
                rise_k: self.rise_k[usize::from(motor)],
            }),
            None => Ok(()),
        }
    }

    /// Counts overruns in a row; a fault after the limit. Control tick.
    pub fn overrun(&mut self, late: bool, limits: &Limits) -> Result<(), FaultKind> {
        self.overrun_streak = if late {
            self.overrun_streak.saturating_add(1)
        } else {
            0
        };
        if self.overrun_streak >= limits.max_consecutive_overruns {
            Err(FaultKind::Overrun {
                in_a_row: self.overrun_streak,
            })
        } else {
            Ok(())
        }
    }
}

/// The lesser of two finite values (a comparison, no libm call).
#[inline]
fn lesser(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

/// The greater of two finite values (a comparison, no libm call).
#[inline]
fn greater(a: f32, b: f32) -> f32 {
    if b > a {
        b
    } else {
        a
    }
}
