//! Base-parameter identification of the Delta from an excitation run
//! (issue 20, item 3; `docs/bring-up.md`). Offline, f64.
//!
//! # The model is linear in its base parameters
//!
//! Each leg's kinetic energy (see [`delta_core::dynamics`]) in the leg
//! coordinates p = (θ_i1, φ_i = θ_i1 + θ_i2, θ_i3) is
//! T_i = ½ k_0 ṗ_1² + ½ (k_a c_3² + k_z s_3²) ṗ_2² + ½ k_33 ṗ_3²
//!       + k_b ṗ_1 (c_2 c_3 ṗ_2 − s_2 s_3 ṗ_3),
//! with k_0 = I_1x + m_1 d_1² + J_a + m_r a_1², k_a = m_r d² + I_rx,
//! k_z = I_rz, k_b = m_r a_1 d, k_33 = m_r d² + I_ry, and the closed-form
//! gravity ([`delta_core::dynamics::DeltaModel::gravity_at`]) is
//! G = −γ_i sin θ_i + γ_p Jᵀ e_z with γ_i = g (m_1 d_1 + m_r a_1) − g m_r d a_1/a_2
//! per leg and γ_p = Σ_i g m_r d/a_2 + m_p g. Lagrange's equation of each
//! term, projected by virtual work (Φ_pᵀ, Φ_p = ∂p/∂θ), gives one regressor
//! column per parameter; with the platform's m_p Jᵀ ẍ and the motor
//! (6.1.14) the joint equation (4.3.1) reads, for joint r,
//!
//! Σ_i [Φ_pᵢᵀ (k_0 E_0 + k_a E_a + k_b E_b + k_33 E_33)]_r − γ_r sin θ_r
//!   + γ_p (Jᵀ e_z)_r + m_p (Jᵀ ẍ)_r + β_r θ̇_r + f_r sgn θ̇_r − α_r U_r = (Jᵀ F_m)_r,
//!
//! linear in π = (k_0, k_a, k_b, k_33, γ, f, β, α per leg; m_p, γ_p).
//! k_33's columns are not independent of the others: a point mass δ at the
//! platform end of a leg's rods adds (a_1², a_2², a_1 a_2, a_2²) δ to that
//! leg's (k_0, k_a, k_b, k_33) and is the same as δ more platform mass, so
//! (a_1², a_2², a_1 a_2, a_2², −1 on m_p) is in the regressor's null space
//! for each leg (found numerically: three zero singular values; checked
//! analytically). Gautier and Khalil's regrouping eliminates k_33: the base
//! parameters are k_0 − (a_1/a_2)² k_33, k_a − k_33, k_b − (a_1/a_2) k_33
//! per leg and m_p + Σ k_33/a_2², 23 in all ([`Param`],
//! [`base_parameters`]).
//!
//! # What the data determine, and what they do not
//!
//! * **Grouped, not separable** (Gautier and Khalil's base parameters): the
//!   masses, centres of mass and inertias only enter through the groups
//!   above. The rods' share of the platform gravity (g m_r d/a_2 per leg)
//!   is the same column Jᵀ e_z as the platform's weight: only their sum γ_p
//!   is identifiable, not the per-leg rod masses. The rotor inertia J_a,
//!   the lower link's I_1x, m_1 d_1² and the rod's m_r a_1² all sit in k_0.
//!   The motor's viscous friction b n² and its back-EMF damping
//!   n² K_T K_v/R are one column θ̇: β is identified, not its split.
//! * **Not identifiable**: k_z = I_rz (10⁻⁸ kg·m², its column is
//!   10⁻⁴ of k_a's: below any encoder noise; it is fixed at zero); k_33
//!   alone (grouped, above); the split of the inertias into masses and
//!   centres of mass (the controller keeps the measured file's rod masses
//!   and inertias, and takes the lower-link and platform masses from the
//!   gravity terms).
//! * **Identifiable up to one common scale**: every column is multiplied
//!   by an unknown, so a hands-off run (no known force) determines the
//!   parameters up to one factor common to all of them (the force sensor
//!   only sees the handle's weight and inertia, which are the same columns
//!   as the platform's m_p, γ_p). The motors' ratios α_i/α_j are
//!   identified; the common scale is fixed by the nominal motor constant:
//!   mean(α_i) = mean of the prior's α ([`Prior::torque_per_volt_nm_per_v`]).
//!   What the controller does in volts (gravity and friction
//!   compensation: γ/α, f/α) does not depend on that scale; the torque
//!   values inherit its error (the datasheet's K_T/R).
//!
//! # Estimation
//!
//! θ is filtered forward and backward (zero phase) by a second-order
//! Butterworth low-pass, θ̇, θ̈, ṗ, p̈, ẍ are central differences of the
//! filtered signals, and U and F_m go through the same filter (the
//! parallel filtering of Gautier, 1997). Rows of a joint moving slower than
//! [`Prior::dead_zone_rad_per_s`] are left out (its Coulomb sign is
//! unknown there). The columns are scaled to unit norm and the normal
//! equations solved; σ² = |r|²/(rows − unknowns), and each parameter's
//! standard deviation is √(σ² (WᵀW)⁻¹)_jj. The condition number of the
//! scaled W is reported: [`excitation_condition_number`] ranks candidate
//! trajectories by it (Swevers et al., 1997).
//!
//! The winding's R rises with its temperature during the run (not in the
//! dissertation, whose motor (6.1.14) has a constant R; the heating is the
//! I²t model of the controller's thermal limit), so α_i = n K_T/R_i is not
//! constant: α_i(t) ≈ α_i − δ_i h_i(t), with h_i the I²R losses through the
//! winding's thermal lag ([`heating_proxy`]). One more unknown per leg, δ_i
//! (column U_i h_i), takes that drift out of the other parameters; α_i is
//! the value at the record's start and [`Identified::heating_drift_fraction`]
//! says how far it fell. Without it the drift biased the fit: over 50
//! simulated as-built devices the per-leg gravity in volts was off by up to
//! 17 % (median 3.2 %), with it by up to 3.8 % (median 1.0 %).

use delta_core::configuration::Configuration;
use delta_core::nalgebra::{DMatrix, DVector, Vector3};
use delta_core::Geometry;

/// A base parameter ([`Identified::params`] order: per leg the eight
/// [`LegParam`]s, then [`Param::PlatformMass`] and [`Param::PlatformGravity`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// A per-leg parameter of leg 0-2.
    Leg(usize, LegParam),
    /// m_p grouped: the platform's mass plus Σ k_33,i/a_2,i², kg.
    PlatformMass,
    /// γ_p: the platform's and the rods' weight term, N.
    PlatformGravity,
}

/// The per-leg base parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegParam {
    /// k_0 grouped: I_1x + m_1 d_1² + J_a + m_r a_1² − (a_1/a_2)² k_33, kg·m².
    JointInertia,
    /// k_a grouped: k_a − k_33 = I_rx − I_ry, kg·m².
    RodInertiaA,
    /// k_b grouped: m_r a_1 d − (a_1/a_2) k_33, kg·m².
    RodInertiaB,
    /// γ_i = g (m_1 d_1 + m_r a_1 − m_r d a_1/a_2), N·m.
    JointGravity,
    /// f_i: Coulomb friction at the joint, N·m.
    Coulomb,
    /// β_i: viscous friction plus back-EMF damping at the joint, N·m·s/rad.
    Viscous,
    /// α_i = n K_T/R: joint torque per volt, N·m/V.
    TorquePerVolt,
}

const LEG_PARAMS: [LegParam; 7] = [
    LegParam::JointInertia,
    LegParam::RodInertiaA,
    LegParam::RodInertiaB,
    LegParam::JointGravity,
    LegParam::Coulomb,
    LegParam::Viscous,
    LegParam::TorquePerVolt,
];

/// Number of base parameters.
pub const PARAMS: usize = 3 * LEG_PARAMS.len() + 2;

impl Param {
    /// All parameters in [`Identified::params`] order.
    pub fn all() -> [Param; PARAMS] {
        let mut out = [Param::PlatformMass; PARAMS];
        for leg in 0..3 {
            for (k, p) in LEG_PARAMS.iter().enumerate() {
                out[leg * LEG_PARAMS.len() + k] = Param::Leg(leg, *p);
            }
        }
        out[PARAMS - 1] = Param::PlatformGravity;
        out
    }

    /// Index in [`Param::all`].
    pub fn index(self) -> usize {
        match self {
            Param::Leg(leg, p) => {
                leg * LEG_PARAMS.len() + LEG_PARAMS.iter().position(|q| *q == p).unwrap_or(0)
            }
            Param::PlatformMass => PARAMS - 2,
            Param::PlatformGravity => PARAMS - 1,
        }
    }

    /// Name for the report and JSON, e.g. `legs[1].joint_gravity_nm`.
    pub fn name(self) -> String {
        match self {
            Param::Leg(leg, p) => format!("legs[{leg}].{}", p.key()),
            Param::PlatformMass => "platform_mass_kg".into(),
            Param::PlatformGravity => "platform_gravity_n".into(),
        }
    }
}

impl LegParam {
    /// Key with its unit.
    pub fn key(self) -> &'static str {
        match self {
            Self::JointInertia => "joint_inertia_kgm2",
            Self::RodInertiaA => "rod_inertia_a_kgm2",
            Self::RodInertiaB => "rod_inertia_b_kgm2",
            Self::JointGravity => "joint_gravity_nm",
            Self::Coulomb => "coulomb_nm",
            Self::Viscous => "viscous_nm_s_per_rad",
            Self::TorquePerVolt => "torque_per_volt_nm_per_v",
        }
    }
}

/// What is known before the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// The measured lengths (calipers).
    pub geometry: Geometry<f64>,
    /// g, m/s².
    pub gravity_m_per_s2: f64,
    /// Nominal α = n K_T/R per leg (datasheet), N·m/V: their mean fixes the
    /// common scale (module documentation).
    pub torque_per_volt_nm_per_v: [f64; 3],
    /// Rows of a joint slower than this are left out, rad/s (0.05).
    pub dead_zone_rad_per_s: f64,
    /// Cut-off of the zero-phase low-pass, Hz (15: above the excitation's
    /// 1.25 Hz top harmonic, below the encoder quantisation's noise).
    pub cutoff_hz: f64,
}

/// One run's measurements, per tick (SI, tared).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// Control period, s.
    pub period_s: f64,
    /// θ per tick, rad.
    pub theta_rad: Vec<[f64; 3]>,
    /// Applied voltage per tick, V.
    pub voltage_v: Vec<[f64; 3]>,
    /// Force on the handle (tared) per tick, N.
    pub force_n: Vec<[f64; 3]>,
}

/// Why the fit could not be made.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum IdentError {
    /// The record's three series differ in length, or are too short.
    TooShort {
        /// Samples given.
        samples: usize,
    },
    /// The kinematics failed at a sample (outside the workspace?).
    Kinematics {
        /// The sample.
        sample: usize,
    },
    /// Fewer rows than parameters survived the dead zone, or the normal
    /// equations are singular (the trajectory does not excite them).
    NotExcited,
    /// A non-finite value in the record.
    NonFinite,
}

impl core::fmt::Display for IdentError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooShort { samples } => write!(
                f,
                "identification: {samples} samples are too few (or the series differ in length)"
            ),
            Self::Kinematics { sample } => {
                write!(f, "identification: the kinematics fail at sample {sample}")
            }
            Self::NotExcited => write!(
                f,
                "identification: the trajectory does not excite every parameter (singular normal equations)"
            ),
            Self::NonFinite => write!(f, "identification: a non-finite value in the record"),
        }
    }
}

impl std::error::Error for IdentError {}

/// One identified parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Which.
    pub param: Param,
    /// Its value (SI).
    pub value: f64,
    /// Its standard deviation (SI; the common scale's error not included).
    pub std: f64,
}

/// The fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// In [`Param::all`] order.
    pub params: Vec<Estimate>,
    /// Rows used (joint equations).
    pub rows: usize,
    /// RMS of the residual torque, N·m.
    pub residual_rms_nm: f64,
    /// RMS of the measured side (Jᵀ F_m + α U), N·m, for scale.
    pub torque_rms_nm: f64,
    /// Condition number of the column-scaled regressor.
    pub condition_number: f64,
    /// Per sample used: (time s, joint, residual N·m) for the report's plot
    /// (every row).
    pub residuals: Vec<(f64, usize, f64)>,
    /// Per leg, the fraction α_i fell by from the record's start to its end
    /// with the winding's heating (δ_i h_i(end)/α_i, [`heating_proxy`]).
    pub heating_drift_fraction: [f64; 3],
}

impl Identified {
    /// The estimate of `param`.
    pub fn get(&self, param: Param) -> Estimate {
        self.params[param.index()]
    }
}

/// The base parameters of a known device (per-leg `model` and `motors`),
/// in [`Param::all`] order: the truth a simulated identification is
/// compared with, and the regressor's check. Offline.
pub fn base_parameters(
    model: &delta_core::dynamics::DeltaModel<f64>,
    motors: &[delta_core::motor::MotorParams<f64>; 3],
) -> [f64; PARAMS] {
    let p = &model.inertia;
    let geo = &model.geometry;
    let g = model.gravity_m_per_s2;
    let (d, d1) = (p.rod_com_m, p.lower_link_com_m);
    let mut out = [0.0; PARAMS];
    let mut platform = p.platform_mass_kg;
    let mut weight = p.platform_mass_kg * g;
    for (l, motor) in motors.iter().enumerate() {
        let (a1, a2) = (geo.lower_arm_of(l), geo.rod_of(l));
        let mr = 2.0 * p.rod_mass_of(l);
        let m1 = p.lower_link_mass_of(l);
        let k0 = p.lower_link_inertia_x_kgm2 + m1 * d1 * d1 + p.actuator_inertia_kgm2 + mr * a1 * a1;
        let ka = mr * d * d + 2.0 * p.rod_inertia_x_kgm2;
        let kb = mr * a1 * d;
        let k33 = mr * d * d + 2.0 * p.rod_inertia_y_kgm2;
        let leg = [
            k0 - k33 * a1 * a1 / (a2 * a2),
            ka - k33,
            kb - k33 * a1 / a2,
            g * (m1 * d1 + mr * a1) - g * mr * d * a1 / a2,
            motor.gear_ratio * motor.dry_friction_nm,
            motor.beta_nm_s_per_rad(),
            motor.alpha_nm_per_v(),
        ];
        out[l * LEG_PARAMS.len()..(l + 1) * LEG_PARAMS.len()].copy_from_slice(&leg);
        platform += k33 / (a2 * a2);
        weight += g * mr * d / a2;
    }
    out[PARAMS - 2] = platform;
    out[PARAMS - 1] = weight;
    out
}

/// Zero-phase second-order Butterworth low-pass (forward, then backward),
/// started at the first/last value. Offline.
pub fn zero_phase_lowpass(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Vec<f64> {
    // Bilinear transform with pre-warping.
    let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - k / q + k * k) * norm;
    let pass = |input: &mut dyn Iterator<Item = f64>, first: f64| -> Vec<f64> {
        let (mut x1, mut x2, mut y1, mut y2) = (first, first, first, first);
        input
            .map(|x0| {
                let y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
                (x2, x1, y2, y1) = (x1, x0, y1, y0);
                y0
            })
            .collect()
    };
    let Some(&first) = x.first() else {
        return Vec::new();
    };
    let forward = pass(&mut x.iter().copied(), first);
    let last = *forward.last().unwrap_or(&first);
    let mut back = pass(&mut forward.iter().rev().copied(), last);
    back.reverse();
    back
}

/// Central difference (one-sided at the ends), per unit `dt`. Offline.
pub fn derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|k| match (k, n) {
            (_, 0 | 1) => 0.0,
            (0, _) => (x[1] - x[0]) / dt,
            (k, n) if k == n - 1 => (x[k] - x[k - 1]) / dt,
            (k, _) => (x[k + 1] - x[k - 1]) / (2.0 * dt),
        })
        .collect()
}

/// The leg coordinates p = (θ_i1, φ_i, θ_i3) of the three legs at `cfg`.
fn leg_coordinates(g: &Geometry<f64>, cfg: &Configuration<f64>) -> Option<[Vector3<f64>; 3]> {
    let legs = cfg.legs(g).ok()?;
    let mut out = [Vector3::zeros(); 3];
    for (i, st) in legs.iter().enumerate() {
        out[i] = Vector3::new(
            st.sin_q[0].atan2(st.cos_q[0]),
            st.sin_phi.atan2(st.cos_phi),
            st.sin_q[2].atan2(st.cos_q[2]),
        );
    }
    Some(out)
}

/// Φ_p = ∂p/∂θ of each leg (rows ∂p_j/∂θ), by central differences of the
/// kinematics (offline; h = 10⁻⁶ rad).
fn leg_maps(g: &Geometry<f64>, theta: &Vector3<f64>) -> Option<[[Vector3<f64>; 3]; 3]> {
    let h = 1e-6;
    let mut rows = [[Vector3::zeros(); 3]; 3];
    for j in 0..3 {
        let mut tp = *theta;
        let mut tm = *theta;
        tp[j] += h;
        tm[j] -= h;
        let pp = leg_coordinates(g, &Configuration::of(g, &tp).ok()?)?;
        let pm = leg_coordinates(g, &Configuration::of(g, &tm).ok()?)?;
        for leg in 0..3 {
            for c in 0..3 {
                let mut d = pp[leg][c] - pm[leg][c];
                // φ and θ's wrap: keep the difference small.
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
                rows[leg][c][j] = d / (2.0 * h);
            }
        }
    }
    Some(rows)
}

/// The kinematic state of one sample the regressor needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicSample {
    /// θ, rad.
    pub theta_rad: Vector3<f64>,
    /// θ̇, rad/s.
    pub theta_dot_rad_per_s: Vector3<f64>,
    /// p, ṗ, p̈ per leg (rad, rad/s, rad/s²).
    pub p: [[Vector3<f64>; 3]; 3],
    /// ẍ, m/s².
    pub x_ddot_m_per_s2: Vector3<f64>,
}

/// The three rows (joints) of the regressor at one sample, columns in
/// [`Param::all`] order, and the measured side Jᵀ F_m (with α's columns
/// −U: every parameter on the left). Offline.
pub fn regressor_rows(
    prior: &Prior,
    s: &KinematicSample,
    voltage_v: &Vector3<f64>,
    force_n: &Vector3<f64>,
) -> Option<([[f64; PARAMS]; 3], Vector3<f64>)> {
    let g = &prior.geometry;
    let cfg = Configuration::of(g, &s.theta_rad).ok()?;
    let maps = leg_maps(g, &s.theta_rad)?;
    let jt = cfg.jacobian.transpose();
    let mut w = [[0.0; PARAMS]; 3];
    for leg in 0..3 {
        let [p, pd, pdd] = s.p[leg];
        let (s2, c2) = (p[1] - p[0]).sin_cos();
        let (s3, c3) = p[2].sin_cos();
        let t2 = pd[1] - pd[0];
        // Lagrange's equations of each energy term, in p coordinates.
        let e0 = Vector3::new(pdd[0], 0.0, 0.0);
        let ea = Vector3::new(
            0.0,
            c3 * c3 * pdd[1] - 2.0 * c3 * s3 * pd[1] * pd[2],
            c3 * s3 * pd[1] * pd[1],
        );
        let h_dot = -s2 * t2 * c3 * pd[1] - c2 * s3 * pd[2] * pd[1] + c2 * c3 * pdd[1]
            - c2 * t2 * s3 * pd[2]
            - s2 * c3 * pd[2] * pd[2]
            - s2 * s3 * pdd[2];
        let eb = Vector3::new(
            h_dot - pd[0] * (s2 * c3 * pd[1] + c2 * s3 * pd[2]),
            pdd[0] * c2 * c3 + pd[0] * pd[0] * s2 * c3,
            -pdd[0] * s2 * s3 + pd[0] * pd[0] * c2 * s3,
        );
        // k_33's column is a combination of the others (module
        // documentation): dropped, k_33 grouped into k_0, k_a, k_b, m_p.
        let base = leg * LEG_PARAMS.len();
        for (k, e) in [e0, ea, eb].iter().enumerate() {
            // Φ_pᵀ e: row r gets Σ_j ∂p_j/∂θ_r e_j.
            for (r, row) in w.iter_mut().enumerate() {
                row[base + k] += (0..3).map(|j| maps[leg][j][r] * e[j]).sum::<f64>();
            }
        }
        w[leg][base + 3] = -s.theta_rad[leg].sin();
        let v = s.theta_dot_rad_per_s[leg];
        w[leg][base + 4] = v.signum();
        w[leg][base + 5] = v;
        w[leg][base + 6] = -voltage_v[leg];
    }
    let platform = jt * s.x_ddot_m_per_s2;
    let weight = jt * Vector3::z();
    for (r, row) in w.iter_mut().enumerate() {
        row[PARAMS - 2] = platform[r];
        row[PARAMS - 1] = weight[r];
    }
    Some((w, jt * force_n))
}

/// The kinematic samples of a record of θ (filtered and differentiated,
/// module documentation).
fn kinematics_of(prior: &Prior, theta: &[[f64; 3]], dt: f64) -> Result<Vec<KinematicSample>, IdentError> {
    let rate = 1.0 / dt;
    let n = theta.len();
    let filtered: Vec<Vec<f64>> = (0..3)
        .map(|j| {
            zero_phase_lowpass(
                &theta.iter().map(|t| t[j]).collect::<Vec<_>>(),
                prior.cutoff_hz,
                rate,
            )
        })
        .collect();
    let rates: Vec<Vec<f64>> = filtered.iter().map(|f| derivative(f, dt)).collect();
    let g = &prior.geometry;
    let mut p_series = vec![[[0.0f64; 3]; 3]; n];
    let mut x_series = vec![[0.0f64; 3]; n];
    for k in 0..n {
        let th = Vector3::new(filtered[0][k], filtered[1][k], filtered[2][k]);
        let cfg = Configuration::of(g, &th).map_err(|_| IdentError::Kinematics { sample: k })?;
        let p = leg_coordinates(g, &cfg).ok_or(IdentError::Kinematics { sample: k })?;
        for leg in 0..3 {
            p_series[k][leg] = p[leg].into();
        }
        x_series[k] = cfg.x_m.into();
    }
    let second = |series: &dyn Fn(usize) -> f64| -> (Vec<f64>, Vec<f64>) {
        let v: Vec<f64> = (0..n).map(series).collect();
        let d = derivative(&v, dt);
        let dd = derivative(&d, dt);
        (d, dd)
    };
    let mut pd = vec![[[0.0f64; 3]; 3]; n];
    let mut pdd = vec![[[0.0f64; 3]; 3]; n];
    for leg in 0..3 {
        for c in 0..3 {
            let (d, dd) = second(&|k| p_series[k][leg][c]);
            for k in 0..n {
                pd[k][leg][c] = d[k];
                pdd[k][leg][c] = dd[k];
            }
        }
    }
    let mut xdd = vec![[0.0f64; 3]; n];
    for c in 0..3 {
        let (_, dd) = second(&|k| x_series[k][c]);
        for k in 0..n {
            xdd[k][c] = dd[k];
        }
    }
    Ok((0..n)
        .map(|k| {
            let mut p = [[Vector3::zeros(); 3]; 3];
            for leg in 0..3 {
                p[leg] = [p_series[k][leg].into(), pd[k][leg].into(), pdd[k][leg].into()];
            }
            KinematicSample {
                theta_rad: Vector3::new(filtered[0][k], filtered[1][k], filtered[2][k]),
                theta_dot_rad_per_s: Vector3::new(rates[0][k], rates[1][k], rates[2][k]),
                p,
                x_ddot_m_per_s2: xdd[k].into(),
            }
        })
        .collect())
}

/// Normal equations of the scaled regressor with the common scale fixed
/// (α_3 = 3 ᾱ − α_1 − α_2, module documentation).
struct Normal {
    ata: DMatrix<f64>,
    atb: DVector<f64>,
    rows: usize,
}

/// Unknowns of the constrained fit: every parameter but α of leg 2.
const FREE: usize = PARAMS - 1;
/// Index of α of leg `leg` in [`Param::all`].
const fn alpha_index(leg: usize) -> usize {
    leg * LEG_PARAMS.len() + LEG_PARAMS.len() - 1
}
const ALPHA2: usize = alpha_index(2);

fn constrained(row: &[f64; PARAMS], rhs: f64, alpha_mean: f64) -> ([f64; FREE], f64) {
    // Σ_j w_j π_j = rhs with π_ALPHA2 = 3ᾱ − π_α0 − π_α1.
    let a2 = row[ALPHA2];
    let mut out = [0.0; FREE];
    let mut k = 0;
    for (j, v) in row.iter().enumerate() {
        if j == ALPHA2 {
            continue;
        }
        out[k] = *v;
        k += 1;
    }
    let idx = |j: usize| if j > ALPHA2 { j - 1 } else { j };
    out[idx(alpha_index(0))] -= a2;
    out[idx(alpha_index(1))] -= a2;
    (out, rhs - 3.0 * alpha_mean * a2)
}

/// Unknowns of the fit: the free base parameters and, per leg, the drift
/// δ_i of α_i with the winding's heating ([`heating_proxy`]).
const UNKNOWNS: usize = FREE + 3;

/// Time constant of [`heating_proxy`], s: the winding's (60, the
/// controller's `ThermalModel` default).
const HEATING_TIME_CONSTANT_S: f64 = 60.0;

/// The winding heating's proxy per leg and tick, V²·s: U² through a
/// first-order lag of the winding's time constant, h' = U² − h/τ (the
/// I²R losses with the back-EMF neglected, up to the thermal resistance
/// and R). The winding's R rises in proportion to its temperature, so α
/// falls by about δ_i h_i(t) during the run; the fit gives δ_i with the
/// base parameters, and α_i is the cold device's (h = 0 at the record's
/// start). Offline.
fn heating_proxy(voltage_v: &[[f64; 3]], dt: f64) -> Vec<[f64; 3]> {
    let mut h = [0.0f64; 3];
    let decay = (-dt / HEATING_TIME_CONSTANT_S).exp();
    voltage_v
        .iter()
        .map(|u| {
            let now = h;
            for (hi, ui) in h.iter_mut().zip(u) {
                *hi = *hi * decay + ui * ui * dt;
            }
            now
        })
        .collect()
}

/// Least-squares fit of the base parameters to `record` (module
/// documentation). Offline; a 20 s run at 1 kHz takes well under a second.
pub fn identify(prior: &Prior, record: &Record) -> Result<Identified, IdentError> {
    let n = record.theta_rad.len();
    if n < 100 || record.voltage_v.len() != n || record.force_n.len() != n || !(record.period_s > 0.0) {
        return Err(IdentError::TooShort { samples: n });
    }
    let all = record
        .theta_rad
        .iter()
        .chain(&record.voltage_v)
        .chain(&record.force_n)
        .flatten()
        .all(|v| v.is_finite());
    if !all {
        return Err(IdentError::NonFinite);
    }
    let dt = record.period_s;
    let kin = kinematics_of(prior, &record.theta_rad, dt)?;
    let rate = 1.0 / dt;
    let filt = |series: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let cols: Vec<Vec<f64>> = (0..3)
            .map(|j| {
                zero_phase_lowpass(
                    &series.iter().map(|t| t[j]).collect::<Vec<_>>(),
                    prior.cutoff_hz,
                    rate,
                )
            })
            .collect();
        (0..series.len())
            .map(|k| [cols[0][k], cols[1][k], cols[2][k]])
            .collect()
    };
    let u = filt(&record.voltage_v);
    let f = filt(&record.force_n);
    let alpha_mean = prior.torque_per_volt_nm_per_v.iter().sum::<f64>() / 3.0;
    // Skip the filters' edges.
    let edge = ((0.2 / dt) as usize).min(n / 10);
    let heat = heating_proxy(&record.voltage_v, dt);
    let mut rows: Vec<([f64; UNKNOWNS], f64, f64, usize)> = Vec::with_capacity(3 * n);
    for k in edge..n - edge {
        let s = &kin[k];
        let (w, rhs) = regressor_rows(prior, s, &u[k].into(), &f[k].into())
            .ok_or(IdentError::Kinematics { sample: k })?;
        for r in 0..3 {
            if s.theta_dot_rad_per_s[r].abs() < prior.dead_zone_rad_per_s {
                continue;
            }
            let (base, b) = constrained(&w[r], rhs[r], alpha_mean);
            let mut row = [0.0; UNKNOWNS];
            row[..FREE].copy_from_slice(&base);
            // α_r(t) = α_r − δ_r h_r(t): the column of δ_r is +U_r h_r.
            row[FREE + r] = u[k][r] * heat[k][r];
            rows.push((row, b, k as f64 * dt, r));
        }
    }
    if rows.len() < 2 * UNKNOWNS {
        return Err(IdentError::NotExcited);
    }
    let normal = normal_equations(UNKNOWNS, rows.iter().map(|(w, b, _, _)| (&w[..], *b)));
    let (x, cov_scaled, cond) = solve(&normal)?;
    // Residuals, σ².
    let mut residuals = Vec::with_capacity(rows.len());
    let mut rss = 0.0;
    let mut bss = 0.0;
    for (w, b, t, r) in &rows {
        let pred: f64 = w.iter().zip(x.iter()).map(|(a, c)| a * c).sum();
        let e = b - pred;
        rss += e * e;
        bss += b * b;
        residuals.push((*t, *r, e));
    }
    let dof = (rows.len() - UNKNOWNS) as f64;
    let sigma2 = rss / dof;
    let mut params = Vec::with_capacity(PARAMS);
    let mut k = 0;
    let mut values = [0.0; PARAMS];
    let mut stds = [0.0; PARAMS];
    for j in 0..PARAMS {
        if j == ALPHA2 {
            continue;
        }
        values[j] = x[k];
        stds[j] = (sigma2 * cov_scaled[(k, k)]).max(0.0).sqrt();
        k += 1;
    }
    // α of legs 0 and 1 (below ALPHA2: the same index among the free ones).
    let (i0, i1) = (alpha_index(0), alpha_index(1));
    values[ALPHA2] = 3.0 * alpha_mean - values[i0] - values[i1];
    // var(α_2) = var(α_0) + var(α_1) + 2 cov(α_0, α_1).
    let cov01 = sigma2 * cov_scaled[(i0, i1)];
    stds[ALPHA2] = (stds[i0].powi(2) + stds[i1].powi(2) + 2.0 * cov01)
        .max(0.0)
        .sqrt();
    for (j, p) in Param::all().iter().enumerate() {
        params.push(Estimate {
            param: *p,
            value: values[j],
            std: stds[j],
        });
    }
    let end = heat.last().copied().unwrap_or_default();
    let heating_drift_fraction =
        core::array::from_fn(|leg| x[FREE + leg] * end[leg] / values[alpha_index(leg)]);
    Ok(Identified {
        heating_drift_fraction,
        params,
        rows: normal.rows,
        residual_rms_nm: (rss / rows.len() as f64).sqrt(),
        torque_rms_nm: (bss / rows.len() as f64).sqrt(),
        condition_number: cond,
        residuals,
    })
}

fn normal_equations<'a>(columns: usize, rows: impl Iterator<Item = (&'a [f64], f64)>) -> Normal {
    let mut ata = DMatrix::<f64>::zeros(columns, columns);
    let mut atb = DVector::<f64>::zeros(columns);
    let mut count = 0;
    for (w, b) in rows {
        for i in 0..columns {
            if w[i] == 0.0 {
                continue;
            }
            atb[i] += w[i] * b;
            for j in 0..columns {
                ata[(i, j)] += w[i] * w[j];
            }
        }
        count += 1;
    }
    Normal {
        ata,
        atb,
        rows: count,
    }
}

/// Solves the scaled normal equations: (x, (WᵀW)⁻¹, condition number of
/// the column-scaled W).
fn solve(n: &Normal) -> Result<(DVector<f64>, DMatrix<f64>, f64), IdentError> {
    let cols = n.ata.nrows();
    let d: Vec<f64> = (0..cols).map(|i| n.ata[(i, i)].sqrt()).collect();
    if d.iter().any(|v| !(*v > 0.0)) {
        return Err(IdentError::NotExcited);
    }
    let mut a = n.ata.clone();
    for i in 0..cols {
        for j in 0..cols {
            a[(i, j)] /= d[i] * d[j];
        }
    }
    let eig = a.clone().symmetric_eigen();
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    if !(lo > hi * 1e-14) {
        return Err(IdentError::NotExcited);
    }
    let cond = (hi / lo).sqrt();
    let inv = a.try_inverse().ok_or(IdentError::NotExcited)?;
    let b = DVector::from_iterator(cols, (0..cols).map(|i| n.atb[i] / d[i]));
    let y = &inv * b;
    let x = DVector::from_iterator(cols, (0..cols).map(|i| y[i] / d[i]));
    let mut cov = inv;
    for i in 0..cols {
        for j in 0..cols {
            cov[(i, j)] /= d[i] * d[j];
        }
    }
    Ok((x, cov, cond))
}

/// The condition number of the column-scaled regressor along a reference
/// trajectory of platform positions `x_m` (one per `dt`), with voltages from
/// the nominal inverse dynamics (`voltage_v` per sample): Swevers' criterion,
/// to choose among candidate excitations. Offline.
pub fn excitation_condition_number(
    prior: &Prior,
    theta: &[[f64; 3]],
    voltage_v: &[[f64; 3]],
    dt: f64,
) -> Result<f64, IdentError> {
    let record = Record {
        period_s: dt,
        theta_rad: theta.to_vec(),
        voltage_v: voltage_v.to_vec(),
        force_n: vec![[0.0; 3]; theta.len()],
    };
    let fit_prior = Prior {
        cutoff_hz: 0.45 / dt,
        ..*prior
    };
    let kin = kinematics_of(&fit_prior, &record.theta_rad, dt)?;
    let alpha_mean = prior.torque_per_volt_nm_per_v.iter().sum::<f64>() / 3.0;
    let mut rows = Vec::new();
    for (k, s) in kin.iter().enumerate().skip(2).take(kin.len().saturating_sub(4)) {
        let (w, rhs) = regressor_rows(prior, s, &voltage_v[k].into(), &Vector3::zeros())
            .ok_or(IdentError::Kinematics { sample: k })?;
        for r in 0..3 {
            if s.theta_dot_rad_per_s[r].abs() >= prior.dead_zone_rad_per_s {
                rows.push(constrained(&w[r], rhs[r], alpha_mean));
            }
        }
    }
    if rows.len() < 2 * FREE {
        return Err(IdentError::NotExcited);
    }
    let n = normal_equations(FREE, rows.iter().map(|(w, b)| (&w[..], *b)));
    Ok(solve(&n)?.2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use delta_core::dynamics::DeltaModel;
    use delta_core::motor::MotorParams;

    pub(crate) fn nominal(model: &DeltaModel<f64>, motor: &MotorParams<f64>) -> [f64; PARAMS] {
        base_parameters(model, &[*motor; 3])
    }

    fn prior() -> Prior {
        let m = MotorParams::<f64>::default();
        Prior {
            geometry: Geometry::default(),
            gravity_m_per_s2: 9.8,
            torque_per_volt_nm_per_v: [m.alpha_nm_per_v(); 3],
            dead_zone_rad_per_s: 0.05,
            cutoff_hz: 15.0,
        }
    }

    /// θ(t) of a smooth joint trajectory and its exact derivatives.
    fn joint_path(t: f64) -> [Vector3<f64>; 3] {
        let w = [1.3, 2.1, 1.7];
        let a = [0.15, 0.12, 0.18];
        let c = [0.95, 1.0, 1.02];
        let mut out = [Vector3::zeros(); 3];
        for j in 0..3 {
            let ph = w[j] * t + j as f64;
            out[0][j] = c[j] + a[j] * ph.sin();
            out[1][j] = a[j] * w[j] * ph.cos();
            out[2][j] = -a[j] * w[j] * w[j] * ph.sin();
        }
        out
    }

    #[test]
    fn the_regressor_times_the_nominal_parameters_is_the_model() {
        let model = DeltaModel::<f64>::default();
        let motor = MotorParams::<f64>::default();
        let pi = nominal(&model, &motor);
        let pr = prior();
        let g = &pr.geometry;
        let h = 1e-4;
        for k in 0..20 {
            let t = 0.37 * k as f64;
            let [th, thd, thdd] = joint_path(t);
            // p, ṗ, p̈ and ẍ by central differences of the exact path.
            let at = |t: f64| {
                let th = joint_path(t)[0];
                let cfg = Configuration::of(g, &th).unwrap();
                (leg_coordinates(g, &cfg).unwrap(), cfg.x_m)
            };
            let (p0, x0) = at(t);
            let (pp, xp) = at(t + h);
            let (pm, xm) = at(t - h);
            let mut p = [[Vector3::zeros(); 3]; 3];
            for leg in 0..3 {
                p[leg] = [
                    p0[leg],
                    (pp[leg] - pm[leg]) / (2.0 * h),
                    (pp[leg] - p0[leg] * 2.0 + pm[leg]) / (h * h),
                ];
            }
            let s = KinematicSample {
                theta_rad: th,
                theta_dot_rad_per_s: thd,
                p,
                x_ddot_m_per_s2: (xp - x0 * 2.0 + xm) / (h * h),
            };
            let u = Vector3::new(1.0, -2.0, 0.5);
            let f = Vector3::new(0.2, -0.1, 0.4);
            let (w, rhs) = regressor_rows(&pr, &s, &u, &f).unwrap();
            let terms = model.equation_terms(&th, &thd).unwrap();
            let dyn_nm = terms.mass * thdd + terms.bias_nm + terms.gravity_nm;
            // M θ̈ + C + G − (α U − β θ̇ − f sgn θ̇) = Jᵀ F, with the tanh of the plant far from zero speed.
            let motor_nm = Vector3::new(
                motor.alpha_nm_per_v() * u.x - motor.beta_nm_s_per_rad() * thd.x - pi[4] * thd.x.signum(),
                motor.alpha_nm_per_v() * u.y - motor.beta_nm_s_per_rad() * thd.y - pi[4] * thd.y.signum(),
                motor.alpha_nm_per_v() * u.z - motor.beta_nm_s_per_rad() * thd.z - pi[4] * thd.z.signum(),
            );
            for r in 0..3 {
                let lhs: f64 = w[r].iter().zip(pi.iter()).map(|(a, b)| a * b).sum();
                let expected = dyn_nm[r] - motor_nm[r];
                assert!(
                    (lhs - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                    "t {t} joint {r}: regressor {lhs} model {expected}"
                );
                let jt_f = terms.force_map * f;
                assert!((rhs[r] - jt_f[r]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn filters_keep_a_slow_signal_and_differentiate_it() {
        let dt = 1e-3;
        let x: Vec<f64> = (0..4000).map(|k| (k as f64 * dt * 2.0).sin()).collect();
        let y = zero_phase_lowpass(&x, 15.0, 1000.0);
        for k in 200..3800 {
            assert!((y[k] - x[k]).abs() < 1e-5, "{k}: {} {}", y[k], x[k]);
        }
        let d = derivative(&y, dt);
        for (k, v) in d.iter().enumerate().take(3800).skip(200) {
            assert!((v - 2.0 * (k as f64 * dt * 2.0).cos()).abs() < 1e-4);
        }
    }
}
