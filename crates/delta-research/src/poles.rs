//! Closed-loop poles of the position (7.2) and force (7.3) loops, from the
//! dissertation's printed plants and from our linearised model (behind
//! `host-sim analyze`, which prints [`analyse`]'s [`PoleAnalysis`]).
//! Poles are in rad/s.
//!
//! * Printed data: the plants (7.2.1)-(7.2.3), (7.3.1)-(7.3.3) closed with the
//!   lead compensators (7.2.4)-(7.2.6), (7.3.4)-(7.3.6) and gains (7.2.7),
//!   (7.3.7) (taken from [`LeadLag`]'s presets, checked against the printed
//!   constants). Characteristic polynomial den_P den_C ± K num_P num_C, roots
//!   by the Aberth–Ehrlich iteration ([`poly_roots`]).
//! * Sign of the force loop: the printed force plants have negative gain
//!   (−3170, −3927). The loop is stable only when the compensator acts on
//!   F_m − F_ref, i.e. positive feedback on the printed plant (equivalently
//!   negative feedback on −P): characteristic polynomial den_P den_C −
//!   K num_P num_C. That is the reading reported. (The position loop is plain
//!   unity negative feedback.)
//! * (7.2.1) and (7.2.2) are identical, so the printed data give the same
//!   poles for X and Y, although the dissertation lists different X and Y
//!   poles; the printed data's poles are reported as computed.
//! * Model: [`Plant`] without dry friction (as the linear model (6.3.8))
//!   linearised at rest at (0, 0, 0.091) m with the holding voltages, input
//!   E_k through U = Jᵀ e_k E_k. Position loop: all 12 states (sensor free,
//!   user force zero), output x_k. Force loop: sensor mass held fixed (only
//!   the 6 mechanism states θ, θ̇ kept), output F_m,k. Each is closed with the
//!   same compensator in state space (one extra state, [`state_space_poles`])
//!   and all eigenvalues are reported.

use std::fmt;

use delta_core::dynamics::{DeltaModel, DynamicsError};
use delta_core::filters::LeadLag;
use delta_core::jacobian::jacobian;
use delta_core::kinematics::inverse_kinematics;
use delta_core::motor::MotorParams;
use delta_core::nalgebra::{Complex, DMatrix, Matrix3, Vector3};
use delta_core::plant::Plant;
use delta_core::sensor::SensorParams;
use delta_core::KinematicsError;

/// Why a pole computation has no answer.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PolesError {
    /// Every coefficient of the polynomial is zero.
    ZeroPolynomial,
    /// A polynomial coefficient is NaN or infinite.
    NonFiniteCoefficient,
    /// The Aberth–Ehrlich iteration gave a non-finite root.
    RootsDidNotConverge,
    /// A matrix entry is NaN or infinite.
    NonFiniteMatrix,
    /// The real Schur decomposition did not converge.
    SchurDidNotConverge,
    /// The linearisation point is not reachable (or singular).
    Kinematics(KinematicsError),
    /// The model could not be linearised there.
    Dynamics(DynamicsError),
}

impl fmt::Display for PolesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroPolynomial => f.write_str("poles: zero polynomial"),
            Self::NonFiniteCoefficient => f.write_str("poles: non-finite polynomial coefficient"),
            Self::RootsDidNotConverge => f.write_str("poles: root finder did not converge"),
            Self::NonFiniteMatrix => f.write_str("poles: non-finite matrix entry"),
            Self::SchurDidNotConverge => f.write_str("poles: Schur decomposition did not converge"),
            Self::Kinematics(e) => write!(f, "poles: linearisation point: {e}"),
            Self::Dynamics(e) => write!(f, "poles: linearisation: {e}"),
        }
    }
}

impl std::error::Error for PolesError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Kinematics(e) => Some(e),
            Self::Dynamics(e) => Some(e),
            _ => None,
        }
    }
}

impl From<KinematicsError> for PolesError {
    fn from(e: KinematicsError) -> Self {
        Self::Kinematics(e)
    }
}

impl From<DynamicsError> for PolesError {
    fn from(e: DynamicsError) -> Self {
        Self::Dynamics(e)
    }
}

/// A complex number (a pole), rad/s.
pub type C64 = Complex<f64>;

/// Platform position of the linearisation (section 7.2), m.
pub const X0_M: [f64; 3] = [0.0, 0.0, 0.091];

/// Printed position plants (7.2.1)-(7.2.3): (numerator, denominator), highest power first.
pub fn printed_position_plant(axis: usize) -> (Vec<f64>, Vec<f64>) {
    if axis < 2 {
        (
            vec![0.07925, 224.1, 3.17e5],
            vec![1.0, 2901.0, 4.108e6, 1.073e7, 0.0],
        )
    } else {
        (
            vec![0.09817, 277.6, 3.927e5],
            vec![1.0, 2920.0, 4.137e6, 1.814e7, 0.0],
        )
    }
}

/// Printed force plants (7.3.1)-(7.3.3).
pub fn printed_force_plant(axis: usize) -> (Vec<f64>, Vec<f64>) {
    if axis < 2 {
        (vec![-3170.0], vec![1.0, 73.34, 9.994e4])
    } else {
        (vec![-3927.0], vec![1.0, 92.06, 1.238e5])
    }
}

/// The printed position compensators (gain, τ_z, τ_p) of (7.2.4)-(7.2.7).
pub const PRINTED_POSITION_COMP: [[f64; 3]; 3] = [
    [79100.0, 0.021, 0.003],
    [79100.0, 0.021, 0.003],
    [79100.0, 0.017, 0.003],
];
/// The printed force compensators (gain, τ_z, τ_p) of (7.3.4)-(7.3.7).
pub const PRINTED_FORCE_COMP: [[f64; 3]; 3] = [
    [220.0, 0.002, 0.0003],
    [220.0, 0.002, 0.0003],
    [220.0, 0.0018, 0.0003],
];

/// Closed-loop poles the dissertation lists after (7.2.7) and (7.3.7).
pub fn listed_position_poles(axis: usize) -> Vec<C64> {
    let c = C64::new;
    match axis {
        0 => vec![
            c(-127.0, 0.0),
            c(-106.0, 70.0),
            c(-106.0, -70.0),
            c(-1310.0, 568.0),
            c(-1310.0, -568.0),
        ],
        1 => vec![
            c(-115.0, 0.0),
            c(-110.0, 75.0),
            c(-110.0, -75.0),
            c(-1450.0, 1410.0),
            c(-1450.0, -1410.0),
        ],
        _ => vec![
            c(-146.0, 0.0),
            c(-94.6, 90.1),
            c(-94.6, -90.1),
            c(-1460.0, 1410.0),
            c(-1460.0, -1410.0),
        ],
    }
}

/// Closed-loop poles the dissertation lists after (7.3.7).
pub fn listed_force_poles(axis: usize) -> Vec<C64> {
    let c = C64::new;
    if axis < 2 {
        vec![c(-1120.0, 0.0), c(-1170.0, 1020.0), c(-1170.0, -1020.0)]
    } else {
        vec![c(-1280.0, 0.0), c(-1090.0, 1100.0), c(-1090.0, -1100.0)]
    }
}

/// The product of two polynomials (coefficients highest power first).
pub fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// a + k b, aligned at the constant term.
pub fn poly_add_scaled(a: &[f64], b: &[f64], k: f64) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (i, x) in a.iter().rev().enumerate() {
        out[n - 1 - i] += x;
    }
    for (i, y) in b.iter().rev().enumerate() {
        out[n - 1 - i] += k * y;
    }
    out
}

/// p(z) and p'(z), coefficients highest power first.
fn eval_with_derivative(p: &[f64], z: C64) -> (C64, C64) {
    let mut v = C64::new(0.0, 0.0);
    let mut d = C64::new(0.0, 0.0);
    for &c in p {
        d = d * z + v;
        v = v * z + c;
    }
    (v, d)
}

/// All roots of a real polynomial (highest power first) by the Aberth–Ehrlich
/// simultaneous iteration, each then polished by Newton steps.
pub fn poly_roots(p: &[f64]) -> Result<Vec<C64>, PolesError> {
    let start = p
        .iter()
        .position(|c| *c != 0.0)
        .ok_or(PolesError::ZeroPolynomial)?;
    let p = &p[start..];
    let n = p.len() - 1;
    if n == 0 {
        return Ok(Vec::new());
    }
    if p.iter().any(|c| !c.is_finite()) {
        return Err(PolesError::NonFiniteCoefficient);
    }
    // Monic, and scaled by the Cauchy bound so the roots lie in |z| <= 1.
    let lead = p[0];
    let bound = 1.0 + p[1..].iter().map(|c| (c / lead).abs()).fold(0.0, f64::max);
    let mut radius = 0.0f64;
    for (k, c) in p.iter().enumerate().skip(1) {
        radius = radius.max((c / lead).abs().powf(1.0 / k as f64));
    }
    let scale = (2.0 * radius).clamp(f64::MIN_POSITIVE, bound);
    let q: Vec<f64> = p
        .iter()
        .enumerate()
        .map(|(k, c)| c / lead / scale.powi(k as i32))
        .collect();
    let mut z: Vec<C64> = (0..n)
        .map(|k| C64::from_polar(0.7, 0.4 + 2.0 * std::f64::consts::PI * k as f64 / n as f64))
        .collect();
    for _ in 0..500 {
        let mut moved = 0.0f64;
        for i in 0..n {
            let (v, d) = eval_with_derivative(&q, z[i]);
            if v.norm() == 0.0 {
                continue;
            }
            let ratio = v / d;
            let mut s = C64::new(0.0, 0.0);
            for (j, zj) in z.iter().enumerate() {
                if j != i {
                    s += C64::new(1.0, 0.0) / (z[i] - zj);
                }
            }
            let w = ratio / (C64::new(1.0, 0.0) - ratio * s);
            if w.is_finite() {
                z[i] -= w;
                moved = moved.max(w.norm());
            }
        }
        if moved < 1e-15 {
            break;
        }
    }
    let mut roots: Vec<C64> = z
        .into_iter()
        .map(|mut r| {
            for _ in 0..3 {
                let (v, d) = eval_with_derivative(&q, r);
                let step = v / d;
                if step.is_finite() {
                    r -= step;
                }
            }
            r * scale
        })
        .collect();
    if roots.iter().any(|r| !r.is_finite()) {
        return Err(PolesError::RootsDidNotConverge);
    }
    for r in &mut roots {
        if r.im.abs() < 1e-9 * r.norm().max(1.0) {
            r.im = 0.0;
        }
    }
    sort_poles(&mut roots);
    Ok(roots)
}

/// Sorts by real part (most negative first; real parts equal to 1e-6 rad/s,
/// as of a conjugate pair, count as equal), then imaginary part descending.
pub fn sort_poles(p: &mut [C64]) {
    let key = |z: &C64| ((z.re * 1e6).round(), -z.im);
    p.sort_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
}

/// Eigenvalues of a real square matrix (balanced, then real Schur form).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<C64>, PolesError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(PolesError::NonFiniteMatrix);
    }
    let mut b = m.clone();
    delta_core::nalgebra::linalg::balancing::balance_parlett_reinsch(&mut b);
    let schur = b
        .try_schur(1e-14, 100_000)
        .ok_or(PolesError::SchurDidNotConverge)?;
    let mut ev: Vec<C64> = schur.complex_eigenvalues().iter().copied().collect();
    for r in &mut ev {
        if r.im.abs() < 1e-9 * r.norm().max(1.0) {
            r.im = 0.0;
        }
    }
    sort_poles(&mut ev);
    Ok(ev)
}

/// Closed-loop poles of the printed transfer function P = num/den with
/// `gain (τ_z s + 1)/(τ_p s + 1)`: roots of den den_C + sign K num num_C
/// (`sign` = +1 for unity negative feedback, −1 for positive feedback).
pub fn transfer_function_poles(
    num: &[f64],
    den: &[f64],
    c: &LeadLag<f64>,
    sign: f64,
) -> Result<Vec<C64>, PolesError> {
    let num_c = [c.zero_time_constant_s, 1.0];
    let den_c = [c.pole_time_constant_s, 1.0];
    let char_poly = poly_add_scaled(&poly_mul(den, &den_c), &poly_mul(num, &num_c), sign * c.gain);
    poly_roots(&char_poly)
}

/// Closed-loop eigenvalues of the plant ẋ = A x + Σ_k b_k u_k, y_k = c_k x with
/// decentralised compensators u_k = C_k(s) e_k, e_k = −sign·y_k (sign = +1:
/// negative feedback). One loop gives the SISO closed loop.
/// C(s) = G(τ_z s + 1)/(τ_p s + 1) = d + r/(s + 1/τ_p), realised ż = −z/τ_p + e,
/// u = r z + d e, with d = G τ_z/τ_p and r = (G/τ_p)(1 − τ_z/τ_p).
pub fn state_space_poles(
    a: &DMatrix<f64>,
    loops: &[(&[f64], &[f64], &LeadLag<f64>)],
    sign: f64,
) -> Result<Vec<C64>, PolesError> {
    let n = a.nrows();
    let mut m = DMatrix::<f64>::zeros(n + loops.len(), n + loops.len());
    m.view_mut((0, 0), (n, n)).copy_from(a);
    for (l, (b, c, comp)) in loops.iter().enumerate() {
        let tp = comp.pole_time_constant_s;
        let d = comp.gain * comp.zero_time_constant_s / tp;
        let r = comp.gain / tp * (1.0 - comp.zero_time_constant_s / tp);
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] -= sign * d * b[i] * c[j];
            }
            m[(i, n + l)] = r * b[i];
            m[(n + l, i)] = -sign * c[i];
        }
        m[(n + l, n + l)] = -1.0 / tp;
    }
    eigenvalues(&m)
}

/// Splits closed-loop poles into those the loop moved and those equal (to a
/// relative 1e-5) to an open-loop eigenvalue, each open-loop eigenvalue used
/// once: the latter are modes the SISO loop can neither excite nor see (the
/// other axes' modes), which MATLAB's `minreal` would cancel.
pub fn split_fixed_modes(closed: &[C64], open: &[C64]) -> (Vec<C64>, Vec<C64>) {
    let mut unused: Vec<C64> = open.to_vec();
    let mut moved = Vec::new();
    let mut fixed = Vec::new();
    for p in closed {
        let hit = unused
            .iter()
            .position(|o| (p - o).norm() <= 1e-5 * o.norm().max(1.0));
        match hit {
            Some(i) => {
                fixed.push(*p);
                unused.remove(i);
            }
            None => moved.push(*p),
        }
    }
    (moved, fixed)
}

/// DC gain −c A⁻¹ b of a state-space SISO plant (None if A is singular).
pub fn dc_gain(a: &DMatrix<f64>, b: &[f64], c: &[f64]) -> Option<f64> {
    let bv = delta_core::nalgebra::DVector::from_column_slice(b);
    let x = a.clone().lu().solve(&bv)?;
    Some(-c.iter().zip(x.iter()).map(|(ci, xi)| ci * xi).sum::<f64>())
}

/// For each pole of `ours`, the relative distance |p − l|/|l| to the nearest
/// listed pole l; returns the largest.
pub fn worst_relative_distance(ours: &[C64], listed: &[C64]) -> f64 {
    ours.iter()
        .map(|p| {
            listed
                .iter()
                .map(|l| (p - l).norm() / l.norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Poles per axis (x, y, z), rad/s.
pub type PerAxis = Vec<Vec<C64>>;

/// A compensator preset of [`LeadLag`] that differs from the printed one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PresetMismatch {
    /// The force loop's preset (else the position loop's).
    pub force: bool,
    /// The axis, 0..3.
    pub axis: usize,
}

/// Everything `host-sim analyze` reports (each per axis x, y, z unless
/// said otherwise; sorted by [`sort_poles`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PoleAnalysis {
    /// The position compensators used ([`LeadLag::position_compensators`]).
    pub position_compensators: [LeadLag<f64>; 3],
    /// The force compensators used ([`LeadLag::force_compensators`]).
    pub force_compensators: [LeadLag<f64>; 3],
    /// Presets that differ from (7.2.4)-(7.2.7), (7.3.4)-(7.3.7).
    pub preset_mismatches: Vec<PresetMismatch>,
    /// Printed position plants with the compensators, unity negative feedback.
    pub printed_position: PerAxis,
    /// Printed force plants, compensator on F_m − F_ref.
    pub printed_force: PerAxis,
    /// Printed force plants, compensator on F_ref − F_m.
    pub printed_force_other_sign: PerAxis,
    /// The poles the dissertation lists after (7.2.7).
    pub listed_position: PerAxis,
    /// The poles the dissertation lists after (7.3.7).
    pub listed_force: PerAxis,
    /// Model position loop: the closed-loop eigenvalues the loop moves.
    pub model_position: PerAxis,
    /// Model position loop: those equal to open-loop eigenvalues.
    pub model_position_fixed: PerAxis,
    /// Model force loop (sensor fixed): the moved eigenvalues.
    pub model_force: PerAxis,
    /// Model force loop: the fixed ones.
    pub model_force_fixed: PerAxis,
    /// Model force loop on F_ref − F_m: the moved eigenvalues.
    pub model_force_other_sign: PerAxis,
    /// Model F_m,k/E_k DC gain, N/V (`None`: A singular).
    pub model_force_dc_gain_n_per_v: [Option<f64>; 3],
    /// Open-loop eigenvalues of the 12-state model.
    pub open_position: Vec<C64>,
    /// Open-loop eigenvalues of the 6-state (sensor fixed) model.
    pub open_force: Vec<C64>,
    /// The three position loops closed together.
    pub model_position_all: Vec<C64>,
    /// The three force loops closed together.
    pub model_force_all: Vec<C64>,
}

/// Whether every pole has a negative real part.
pub fn stable(p: &[C64]) -> bool {
    p.iter().all(|z| z.re < 0.0)
}

/// The pole analysis of the module documentation for the mechanism
/// `model`, the motors `motor` (their dry friction is dropped, as in
/// (6.3.8)) and the sensor `sensor`.
pub fn analyse(
    model: DeltaModel<f64>,
    motor: MotorParams<f64>,
    sensor: SensorParams<f64>,
) -> Result<PoleAnalysis, PolesError> {
    let pos_comp = LeadLag::<f64>::position_compensators();
    let force_comp = LeadLag::<f64>::force_compensators();
    let same = |c: &LeadLag<f64>, p: &[f64; 3]| {
        (c.gain - p[0]).abs() <= 1e-9 * p[0]
            && (c.zero_time_constant_s - p[1]).abs() <= 1e-12
            && (c.pole_time_constant_s - p[2]).abs() <= 1e-12
    };
    let mut preset_mismatches = Vec::new();
    for axis in 0..3 {
        if !same(&pos_comp[axis], &PRINTED_POSITION_COMP[axis]) {
            preset_mismatches.push(PresetMismatch { force: false, axis });
        }
        if !same(&force_comp[axis], &PRINTED_FORCE_COMP[axis]) {
            preset_mismatches.push(PresetMismatch { force: true, axis });
        }
    }

    // 1. Printed data.
    let mut printed_pos = Vec::new();
    let mut printed_force = Vec::new();
    let mut printed_force_other_sign = Vec::new();
    for k in 0..3 {
        let (n, d) = printed_position_plant(k);
        printed_pos.push(transfer_function_poles(&n, &d, &pos_comp[k], 1.0)?);
        let (n, d) = printed_force_plant(k);
        printed_force.push(transfer_function_poles(&n, &d, &force_comp[k], -1.0)?);
        printed_force_other_sign.push(transfer_function_poles(&n, &d, &force_comp[k], 1.0)?);
    }

    // 2. Our linearised model, frictionless like (6.3.8) ("forças de atrito
    // nulas"): the smoothed dry friction would otherwise linearise into n·c/ω_s
    // = 0.79 N·m·s/rad of damping per joint, 18 times β.
    let mut plant = Plant::<f64> {
        model,
        motor,
        sensor,
        legs: [delta_core::legs::LegParams::none(); delta_core::LEGS],
    };
    plant.motor.dry_friction_nm = 0.0;
    let x0 = Vector3::from(X0_M);
    let (s0, u0) = plant.rest_state(&x0)?;
    let (a, b, c, _d) = plant.linearise(&s0, &u0, &Vector3::zeros())?;
    let theta = inverse_kinematics(&plant.model.geometry, &x0)?;
    let j: Matrix3<f64> = jacobian(&plant.model.geometry, &x0, &theta)?;
    let jt = j.transpose();
    let a_full = DMatrix::from_fn(12, 12, |r, col| a[(r, col)]);
    let a_mech = DMatrix::from_fn(6, 6, |r, col| a[(r, col)]);
    let open_pos = eigenvalues(&a_full)?;
    let open_force = eigenvalues(&a_mech)?;
    let mut model_pos = Vec::new();
    let mut model_pos_fixed = Vec::new();
    let mut model_force = Vec::new();
    let mut model_force_fixed = Vec::new();
    let mut model_force_other = Vec::new();
    let mut model_dc = [None; 3];
    let mut bks = Vec::new();
    let mut c_poss = Vec::new();
    let mut c_forces = Vec::new();
    for k in 0..3 {
        // Input column for E_k: B_U Jᵀ e_k.
        let bk: Vec<f64> = (0..12)
            .map(|r| (0..3).map(|i| b[(r, i)] * jt[(i, k)]).sum())
            .collect();
        let c_pos: Vec<f64> = (0..12).map(|col| c[(k, col)]).collect();
        let c_force: Vec<f64> = (0..6).map(|col| c[(3 + k, col)]).collect();
        let closed = state_space_poles(&a_full, &[(&bk, &c_pos, &pos_comp[k])], 1.0)?;
        let (moved, fixed) = split_fixed_modes(&closed, &open_pos);
        model_pos.push(moved);
        model_pos_fixed.push(fixed);
        let closed = state_space_poles(&a_mech, &[(&bk[..6], &c_force, &force_comp[k])], -1.0)?;
        let (moved, fixed) = split_fixed_modes(&closed, &open_force);
        model_force.push(moved);
        model_force_fixed.push(fixed);
        let closed = state_space_poles(&a_mech, &[(&bk[..6], &c_force, &force_comp[k])], 1.0)?;
        model_force_other.push(split_fixed_modes(&closed, &open_force).0);
        model_dc[k] = dc_gain(&a_mech, &bk[..6], &c_force);
        bks.push(bk);
        c_poss.push(c_pos);
        c_forces.push(c_force);
    }
    let pos_loops: Vec<(&[f64], &[f64], &LeadLag<f64>)> = (0..3)
        .map(|k| (&bks[k][..], &c_poss[k][..], &pos_comp[k]))
        .collect();
    let force_loops: Vec<(&[f64], &[f64], &LeadLag<f64>)> = (0..3)
        .map(|k| (&bks[k][..6], &c_forces[k][..], &force_comp[k]))
        .collect();
    let model_pos_all = state_space_poles(&a_full, &pos_loops, 1.0)?;
    let model_force_all = state_space_poles(&a_mech, &force_loops, -1.0)?;
    let sorted = |mut v: Vec<C64>| {
        sort_poles(&mut v);
        v
    };
    Ok(PoleAnalysis {
        position_compensators: pos_comp,
        force_compensators: force_comp,
        preset_mismatches,
        printed_position: printed_pos,
        printed_force,
        printed_force_other_sign,
        listed_position: (0..3).map(|k| sorted(listed_position_poles(k))).collect(),
        listed_force: (0..3).map(|k| sorted(listed_force_poles(k))).collect(),
        model_position: model_pos,
        model_position_fixed: model_pos_fixed,
        model_force,
        model_force_fixed,
        model_force_other_sign: model_force_other,
        model_force_dc_gain_n_per_v: model_dc,
        open_position: open_pos,
        open_force,
        model_position_all: model_pos_all,
        model_force_all,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_known_polynomial() {
        // (s + 1)(s + 2)(s^2 + 2s + 5) = s^4 + 5s^3 + 13s^2 + 19s + 10
        let r = poly_roots(&[1.0, 5.0, 13.0, 19.0, 10.0]).unwrap();
        let want = [
            C64::new(-2.0, 0.0),
            C64::new(-1.0, 2.0),
            C64::new(-1.0, 0.0),
            C64::new(-1.0, -2.0),
        ];
        for (a, b) in r.iter().zip(&want) {
            assert!((a - b).norm() < 1e-9, "{r:?}");
        }
    }

    #[test]
    fn roots_match_eigenvalues_of_companion() {
        let p = [1.0, 2901.0, 4.108e6, 1.073e7, 0.0];
        let r = poly_roots(&p).unwrap();
        let mut comp = DMatrix::<f64>::zeros(4, 4);
        for j in 0..4 {
            comp[(0, j)] = -p[j + 1];
        }
        for i in 1..4 {
            comp[(i, i - 1)] = 1.0;
        }
        let e = eigenvalues(&comp).unwrap();
        for (a, b) in r.iter().zip(&e) {
            assert!((a - b).norm() < 1e-6 * b.norm().max(1.0), "{r:?} {e:?}");
        }
    }
}
