//! Integration tests of `delta_core::dynamics`: Appendix B of the dissertation,
//! an independent implementation of the 12-coordinate Lagrange-multiplier
//! formulation of section 4.1, consistency of the two 3×3 routes (9×9
//! interaction-force system vs virtual work), energy conservation, and the
//! printed Appendix A matrices (with the ERRATA applied).

use delta_core::dynamics::{DeltaModel, DynamicsError, Inertia, ACTUATOR_INERTIA_KGM2, PLATFORM_MASS_KG};
use delta_core::geometry::leg_rotation;
use delta_core::jacobian::{jacobian, leg_jacobian, leg_rates};
use delta_core::kinematics::{forward_kinematics, inverse_kinematics, passive_angles, rod_midpoint};
use delta_core::leg::{elbow, elbow_derivative, elbow_second_derivative};
use delta_core::nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3};
use delta_core::validate::{Invalid, Requirement};
use delta_core::{Geometry, KinematicsError, LEGS};
use proptest::prelude::*;

type V3 = Vector3<f64>;
type M3 = Matrix3<f64>;

// ---------------------------------------------------------------------------
// helpers

/// Deterministic xorshift64* generator (no timing, no external seeds).
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn vec(&mut self, half: f64) -> V3 {
        V3::new(
            self.uniform(-half, half),
            self.uniform(-half, half),
            self.uniform(-half, half),
        )
    }
}

/// A reachable configuration of the workspace box used throughout
/// (|X|, |Y| ≤ 0.04 m, 0.06 ≤ Z ≤ 0.13 m), with its joint angles.
fn random_reachable(rng: &mut Rng, model: &DeltaModel<f64>) -> (V3, V3) {
    loop {
        let x = V3::new(
            rng.uniform(-0.04, 0.04),
            rng.uniform(-0.04, 0.04),
            rng.uniform(0.06, 0.13),
        );
        if let Ok(theta) = inverse_kinematics(&model.geometry, &x) {
            if model.mass_matrix(&theta).is_ok() {
                return (x, theta);
            }
        }
    }
}

fn rel(a: &V3, b: &V3) -> f64 {
    (a - b).norm() / b.norm().max(1e-12)
}

fn rel_m(a: &M3, b: &M3) -> f64 {
    (a - b).norm() / b.norm()
}

struct AppendixBCase {
    number: u32,
    theta: V3,
    theta_dot: V3,
    tau: V3,
    force: V3,
    published: V3,
}

fn appendix_b_cases() -> Vec<AppendixBCase> {
    include_str!("../data/appendix_b.csv")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().expect("number")).collect();
            assert_eq!(v.len(), 16, "line {l}");
            let v3 = |i: usize| V3::new(v[i], v[i + 1], v[i + 2]);
            AppendixBCase {
                number: v[0] as u32,
                theta: v3(1),
                theta_dot: v3(4),
                tau: v3(7),
                force: v3(10),
                published: v3(13),
            }
        })
        .collect()
}

/// The model as Appendix B was computed: default (Table 3 + inferred)
/// inertia, g = 10 m/s² (see `Inertia`'s documentation).
fn appendix_b_model() -> DeltaModel<f64> {
    DeltaModel {
        gravity_m_per_s2: 10.0,
        ..DeltaModel::default()
    }
}

// ---------------------------------------------------------------------------
// Appendix B

#[test]
fn appendix_b() {
    let model = appendix_b_model();
    let mut worst = 0.0f64;
    for case in appendix_b_cases() {
        let acc = model
            .forward_dynamics(&case.theta, &case.theta_dot, &case.tau, &case.force)
            .unwrap();
        for k in 0..3 {
            let e = acc[k] / case.published[k] - 1.0;
            println!(
                "Appendix B case {} joint {}: computed {:9.4} published {:8.3} rad/s², relative error {:+.4} %",
                case.number,
                k + 1,
                acc[k],
                case.published[k],
                100.0 * e
            );
            worst = worst.max(e.abs());
        }
    }
    println!("Appendix B worst relative error {:.4} %", 100.0 * worst);
    // Achieved: 0.019 % (the published values have 4-5 digits and the angles
    // are truncated IK values, so ~1e-4 is the floor).
    assert!(worst < 3e-4, "worst relative error {worst}");
}

/// Redo the inference of `platform_mass_kg` and `actuator_inertia_kgm2`:
/// the residual torques r = τ_ID(θ, θ̇, θ̈_published, F) − Γ are affine in
/// (m_p, J_a), so a linear least-squares fit over the nine of them gives the
/// values; then check the fit in acceleration space, for g = 10 and g = 9.8.
#[test]
fn appendix_b_inference() {
    let cases = appendix_b_cases();
    let fit = |g: f64| -> (f64, f64, f64) {
        let with = |mp: f64, ja: f64| DeltaModel {
            gravity_m_per_s2: g,
            inertia: Inertia {
                platform_mass_kg: mp,
                actuator_inertia_kgm2: ja,
                ..Inertia::default()
            },
            ..DeltaModel::default()
        };
        let mut ata = Matrix2::zeros();
        let mut atb = Vector2::zeros();
        for c in &cases {
            let id = |m: DeltaModel<f64>| {
                m.inverse_dynamics(&c.theta, &c.theta_dot, &c.published, &c.force)
                    .unwrap()
                    - c.tau
            };
            let r0 = id(with(0.0, 0.0));
            let rm = id(with(1.0, 0.0)) - r0;
            let rj = id(with(0.0, 1.0)) - r0;
            for k in 0..3 {
                // Scale each torque row by 1/(published acceleration · M_kk-ish) so
                // that rows weigh like relative acceleration errors.
                let w = 1.0 / c.published[k];
                let a = Vector2::new(rm[k], rj[k]) * w;
                ata += a * a.transpose();
                atb -= a * (r0[k] * w);
            }
        }
        let s = ata.try_inverse().unwrap() * atb;
        let m = with(s[0], s[1]);
        let mut worst = 0.0f64;
        for c in &cases {
            let acc = m
                .forward_dynamics(&c.theta, &c.theta_dot, &c.tau, &c.force)
                .unwrap();
            for k in 0..3 {
                worst = worst.max((acc[k] / c.published[k] - 1.0).abs());
            }
        }
        (s[0], s[1], worst)
    };
    let (mp10, ja10, w10) = fit(10.0);
    let (mp98, ja98, w98) = fit(9.8);
    println!("g = 10 : m_p = {mp10:.5} kg, J_a = {ja10:.5e} kg m^2, worst relative error {w10:.2e}");
    println!("g = 9.8: m_p = {mp98:.5} kg, J_a = {ja98:.5e} kg m^2, worst relative error {w98:.2e}");
    let two_jm_n2 = 2.0 * 1.6e-6 * 6.3 * 6.3;
    assert!((ja10 / two_jm_n2 - 1.0).abs() < 0.005, "J_a = {ja10}");
    assert!((mp10 - PLATFORM_MASS_KG).abs() < 5e-4, "m_p = {mp10}");
    assert!(w10 < 2e-4, "{w10}");
    // No exact fit exists with g = 9.8.
    assert!(w98 > 2e-3, "{w98}");
    assert_eq!(ACTUATOR_INERTIA_KGM2, two_jm_n2);
}

#[test]
fn f32_matches_f64_on_appendix_b() {
    let m64 = appendix_b_model();
    let m32 = DeltaModel::<f32> {
        gravity_m_per_s2: 10.0,
        ..DeltaModel::default()
    };
    for c in appendix_b_cases() {
        let a64 = m64
            .forward_dynamics(&c.theta, &c.theta_dot, &c.tau, &c.force)
            .unwrap();
        let a32 = m32
            .forward_dynamics(
                &c.theta.cast(),
                &c.theta_dot.cast(),
                &c.tau.cast(),
                &c.force.cast(),
            )
            .unwrap();
        let e = rel(&a32.cast(), &a64);
        println!("case {}: f32 vs f64 relative difference {e:.2e}", c.number);
        assert!(e < 1e-3, "case {}: {e}", c.number);
    }
}

// ---------------------------------------------------------------------------
// Independent leg model (projected Newton-Euler) and the 12-coordinate
// Lagrange-multiplier formulation (4.1.16)-(4.1.31).

/// Body quantities of one leg: mass matrix M_i and the remaining terms
/// h_i = C_i + G_i, from the Newton-Euler equations of the lower link and of
/// the equivalent rod (2 m_2, 2 I_2), projected on the leg coordinates with
/// body Jacobians built from the kinematics module only.
fn leg_newton_euler(model: &DeltaModel<f64>, leg: usize, q: &V3, qd: &V3) -> (M3, V3, f64) {
    let g = &model.geometry;
    let p = &model.inertia;
    let a1 = g.lower_arm_m;
    let gvec = V3::new(0.0, 0.0, -model.gravity_m_per_s2);
    let mut m = M3::zeros();
    let mut h = V3::zeros();
    let mut kinetic = 0.0;

    // Lower link: COM on the segment O_i1 → O_i2 at d_1 from the axis.
    let s = p.lower_link_com_m / a1;
    let jv1 = elbow_derivative(g, leg, q[0]) * s; // ∂p1/∂θ1
    let acc_bias1 = elbow_second_derivative(g, leg, q[0]) * (s * qd[0] * qd[0]);
    let i_axis = p.lower_link_inertia_x_kgm2 + p.actuator_inertia_kgm2;
    let m1 = p.lower_link_mass_kg;
    m[(0, 0)] += m1 * jv1.dot(&jv1) + i_axis;
    h[0] += jv1.dot(&((acc_bias1 - gvec) * m1));
    kinetic += 0.5 * m1 * (jv1 * qd[0]).norm_squared() + 0.5 * i_axis * qd[0] * qd[0];

    // Equivalent rod: COM = rod_midpoint of a geometry whose rod length is d.
    let gd = Geometry {
        rod_m: p.rod_com_m,
        ..*g
    };
    let (jv, jvdot_qd) = leg_jacobian(&gd, leg, q, qd);
    let mr = 2.0 * p.rod_mass_kg;
    let phi = q[0] + q[1];
    let phid = qd[0] + qd[1];
    let (ca, sa) = leg_rotation::<f64>(leg);
    let rz = M3::new(ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0);
    let rx = M3::new(
        1.0,
        0.0,
        0.0,
        0.0,
        phi.cos(),
        -phi.sin(),
        0.0,
        phi.sin(),
        phi.cos(),
    );
    let ry = M3::new(
        q[2].cos(),
        0.0,
        q[2].sin(),
        0.0,
        1.0,
        0.0,
        -q[2].sin(),
        0.0,
        q[2].cos(),
    );
    let r = rz * rx * ry;
    let ex = rz * V3::x();
    let ey = rz * rx * V3::y();
    let jw = M3::from_columns(&[ex, ex, ey]);
    let jwdot_qd = rz * rx * V3::z() * (qd[2] * phid);
    let ib = M3::from_diagonal(&V3::new(
        2.0 * p.rod_inertia_x_kgm2,
        2.0 * p.rod_inertia_y_kgm2,
        2.0 * p.rod_inertia_z_kgm2,
    ));
    let iw = r * ib * r.transpose();
    let w = jw * qd;
    m += jv.transpose() * jv * mr + jw.transpose() * iw * jw;
    h += jv.transpose() * ((jvdot_qd - gvec) * mr) + jw.transpose() * (iw * jwdot_qd + w.cross(&(iw * w)));
    kinetic += 0.5 * mr * (jv * qd).norm_squared() + 0.5 * w.dot(&(iw * w));
    (m, h, kinetic)
}

/// Leg coordinates and rates of every leg at (θ, θ̇), from the kinematics.
fn leg_states(model: &DeltaModel<f64>, theta: &V3, theta_dot: &V3) -> (V3, V3, [V3; 3], [V3; 3]) {
    let g = &model.geometry;
    let x = forward_kinematics(g, theta).unwrap();
    let xd = jacobian(g, &x, theta).unwrap() * theta_dot;
    let pa = passive_angles(g, &x, theta).unwrap();
    let mut q = [V3::zeros(); 3];
    let mut qd = [V3::zeros(); 3];
    for leg in 0..LEGS {
        q[leg] = V3::new(theta[leg], pa[leg].theta2_rad, pa[leg].theta3_rad);
        qd[leg] = leg_rates(g, leg, &q[leg], &xd, &V3::zeros()).unwrap().0;
    }
    (x, xd, q, qd)
}

/// Forward dynamics by the 12-coordinate formulation of section 4.1:
/// M q̈ + C + G = τ − Aᵀλ (4.1.26), A q̇ = 0 (4.1.27), λ from (4.1.31),
/// q̈ from (4.1.29). Returns (θ̈, q̈ of all 12 coordinates).
fn lagrange_multiplier_fd(
    model: &DeltaModel<f64>,
    theta: &V3,
    theta_dot: &V3,
    tau: &V3,
    f_ext: &V3,
) -> (V3, SVector<f64, 12>) {
    let g = &model.geometry;
    let (_, _, q, qd) = leg_states(model, theta, theta_dot);
    let mut mm = SMatrix::<f64, 12, 12>::zeros();
    let mut h = SVector::<f64, 12>::zeros();
    let mut t = SVector::<f64, 12>::zeros();
    let mut a = SMatrix::<f64, 9, 12>::zeros();
    let mut adot_qd = SVector::<f64, 9>::zeros();
    for leg in 0..LEGS {
        let (mi, hi, _) = leg_newton_euler(model, leg, &q[leg], &qd[leg]);
        mm.fixed_view_mut::<3, 3>(3 * leg, 3 * leg).copy_from(&mi);
        h.fixed_rows_mut::<3>(3 * leg).copy_from(&hi);
        t[3 * leg] = tau[leg];
        let (ji, jdot_qd) = leg_jacobian(g, leg, &q[leg], &qd[leg]);
        a.fixed_view_mut::<3, 3>(3 * leg, 3 * leg).copy_from(&ji);
        a.fixed_view_mut::<3, 3>(3 * leg, 9).copy_from(&(-M3::identity()));
        // d/dt of (O_i5 − P_i): P_i = x + const has no velocity-product term.
        adot_qd.fixed_rows_mut::<3>(3 * leg).copy_from(&jdot_qd);
    }
    let mp = model.inertia.platform_mass_kg;
    mm.fixed_view_mut::<3, 3>(9, 9).copy_from(&(M3::identity() * mp));
    h[11] = mp * model.gravity_m_per_s2;
    t.fixed_rows_mut::<3>(9).copy_from(f_ext);
    let minv = mm.try_inverse().unwrap();
    let free = minv * (t - h);
    // (4.1.31): λ = (A M⁻¹ Aᵀ)⁻¹ [Ȧq̇ + A M⁻¹(−C − G + τ)]
    let lambda = (a * minv * a.transpose()).try_inverse().unwrap() * (adot_qd + a * free);
    let qdd = free - minv * a.transpose() * lambda; // (4.1.29)
    (V3::new(qdd[0], qdd[3], qdd[6]), qdd)
}

#[test]
fn twelve_coordinate_lagrange_formulation_agrees_with_forward_dynamics() {
    let model = DeltaModel::<f64>::default();
    let mut rng = Rng(0x5eed_0001);
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let (_, theta) = random_reachable(&mut rng, &model);
        let theta_dot = rng.vec(4.0);
        let tau = rng.vec(0.2);
        let f = rng.vec(3.0);
        let fd = model.forward_dynamics(&theta, &theta_dot, &tau, &f).unwrap();
        let (lm, qdd) = lagrange_multiplier_fd(&model, &theta, &theta_dot, &tau, &f);
        let e = rel(&fd, &lm);
        worst = worst.max(e);
        assert!(e < 1e-9, "θ={theta:?} θ̇={theta_dot:?}: {fd:?} vs {lm:?} ({e:e})");
        // The platform acceleration of the 12-coordinate solution is the
        // kinematic one for these θ̈.
        let x = forward_kinematics(&model.geometry, &theta).unwrap();
        let (_, xdd) =
            delta_core::jacobian::platform_acceleration(&model.geometry, &x, &theta, &theta_dot, &fd)
                .unwrap();
        let xdd12 = V3::new(qdd[9], qdd[10], qdd[11]);
        assert!(rel(&xdd12, &xdd) < 1e-8, "{xdd12:?} vs {xdd:?}");
    }
    println!("12-coordinate vs 3×3 forward dynamics: worst relative difference {worst:.2e}");
    // Also the published states.
    let model = appendix_b_model();
    for c in appendix_b_cases() {
        let fd = model
            .forward_dynamics(&c.theta, &c.theta_dot, &c.tau, &c.force)
            .unwrap();
        let (lm, _) = lagrange_multiplier_fd(&model, &c.theta, &c.theta_dot, &c.tau, &c.force);
        assert!(rel(&fd, &lm) < 1e-9);
    }
}

#[test]
fn independent_leg_model_matches_leg_matrices_and_kinetic_energy() {
    let model = DeltaModel::<f64>::default();
    let no_gravity = DeltaModel {
        gravity_m_per_s2: 0.0,
        ..model
    };
    let mut rng = Rng(0x5eed_0002);
    for _ in 0..30 {
        let (_, theta) = random_reachable(&mut rng, &model);
        let theta_dot = rng.vec(4.0);
        let (_, _, q, qd) = leg_states(&model, &theta, &theta_dot);
        let mut kinetic = 0.0;
        for leg in 0..LEGS {
            let (m_ne, h_ne, k) = leg_newton_euler(&model, leg, &q[leg], &qd[leg]);
            let (_, c_ne, _) = leg_newton_euler(&no_gravity, leg, &q[leg], &qd[leg]);
            kinetic += k;
            assert!(rel_m(&model.leg_mass_matrix(leg, &q[leg]), &m_ne) < 1e-12);
            let c = model.leg_velocity_terms(leg, &q[leg], &qd[leg]);
            assert!(
                (c - c_ne).norm() < 1e-12 * (1.0 + c_ne.norm()),
                "{c:?} vs {c_ne:?}"
            );
            let g = model.leg_gravity(leg, &q[leg]);
            assert!(rel(&g, &(h_ne - c_ne)) < 1e-12);
        }
        let xd = jacobian(
            &model.geometry,
            &forward_kinematics(&model.geometry, &theta).unwrap(),
            &theta,
        )
        .unwrap()
            * theta_dot;
        kinetic += 0.5 * model.inertia.platform_mass_kg * xd.norm_squared();
        let (k, _) = model.energy(&theta, &theta_dot).unwrap();
        assert!((k / kinetic - 1.0).abs() < 1e-12, "{k} vs {kinetic}");
    }
}

// ---------------------------------------------------------------------------
// The two 3×3 routes: 9×9 interaction forces (4.2) vs virtual work

#[test]
fn inverse_dynamics_9x9_agrees_with_virtual_work_terms() {
    let model = DeltaModel::<f64>::default();
    let mut rng = Rng(0x5eed_0003);
    for _ in 0..60 {
        let (_, theta) = random_reachable(&mut rng, &model);
        let theta_dot = rng.vec(4.0);
        let theta_ddot = rng.vec(150.0);
        let f = rng.vec(3.0);
        let id = model
            .inverse_dynamics(&theta, &theta_dot, &theta_ddot, &f)
            .unwrap();
        let t = model.equation_terms(&theta, &theta_dot).unwrap();
        let vw = t.mass * theta_ddot + t.bias_nm + t.gravity_nm - t.force_map * f;
        assert!((id - vw).norm() < 1e-10 * (1.0 + id.norm()), "{id:?} vs {vw:?}");
        // Same terms from the separate entry points.
        assert!(rel_m(&model.mass_matrix(&theta).unwrap(), &t.mass) < 1e-14);
        assert!((model.bias_forces(&theta, &theta_dot).unwrap() - t.bias_nm).norm() < 1e-15);
        assert!(rel(&model.gravity_torques(&theta).unwrap(), &t.gravity_nm) < 1e-12);
        assert!(rel_m(&model.external_force_map(&theta).unwrap(), &t.force_map) < 1e-15);
    }
}

/// Section 4.3: the columns of M are inverse-dynamics torques for unit
/// accelerations (θ̇ = 0, g = 0, F = 0); C is the inverse dynamics with θ̈ = 0,
/// g = 0; G the inverse dynamics at rest; −Jᵀ F the inverse dynamics of F
/// alone. The 9×9 route gives a symmetric M on its own.
#[test]
fn section_4_3_unit_acceleration_construction() {
    let model = DeltaModel::<f64>::default();
    let no_g = DeltaModel {
        gravity_m_per_s2: 0.0,
        ..model
    };
    let mut rng = Rng(0x5eed_0004);
    let z = V3::zeros();
    for _ in 0..30 {
        let (x, theta) = random_reachable(&mut rng, &model);
        let mut m = M3::zeros();
        for k in 0..3 {
            let mut e = V3::zeros();
            e[k] = 1.0;
            m.set_column(k, &no_g.inverse_dynamics(&theta, &z, &e, &z).unwrap());
        }
        assert!(rel_m(&m, &m.transpose()) < 1e-12, "asymmetric {m}");
        assert!(rel_m(&m, &model.mass_matrix(&theta).unwrap()) < 1e-12);
        let theta_dot = rng.vec(4.0);
        let c = no_g.inverse_dynamics(&theta, &theta_dot, &z, &z).unwrap();
        let cb = model.bias_forces(&theta, &theta_dot).unwrap();
        assert!((c - cb).norm() < 1e-12 * (1.0 + c.norm()));
        let g = model.inverse_dynamics(&theta, &z, &z, &z).unwrap();
        assert!(rel(&g, &model.gravity_torques(&theta).unwrap()) < 1e-12);
        assert!(rel(&g, &model.gravity_torques_at(&x, &theta).unwrap()) < 1e-12);
        let f = rng.vec(3.0);
        let tf = -no_g.inverse_dynamics(&theta, &z, &z, &f).unwrap();
        assert!(rel(&tf, &(model.external_force_map(&theta).unwrap() * f)) < 1e-12);
    }
}

#[test]
fn interaction_forces_balance_the_platform() {
    let model = DeltaModel::<f64>::default();
    let mut rng = Rng(0x5eed_0005);
    for _ in 0..20 {
        let (x, theta) = random_reachable(&mut rng, &model);
        let theta_dot = rng.vec(3.0);
        let theta_ddot = rng.vec(100.0);
        let f = rng.vec(3.0);
        let r = model
            .inverse_dynamics_detailed(&theta, &theta_dot, &theta_ddot, &f)
            .unwrap();
        let (_, xdd) =
            delta_core::jacobian::platform_acceleration(&model.geometry, &x, &theta, &theta_dot, &theta_ddot)
                .unwrap();
        let sum: V3 = r.interaction_force_n.iter().sum();
        let mp = model.inertia.platform_mass_kg;
        let newton = xdd * mp + V3::new(0.0, 0.0, mp * model.gravity_m_per_s2) - f;
        assert!((sum - newton).norm() < 1e-12 * (1.0 + newton.norm()));
    }
}

// ---------------------------------------------------------------------------
// Properties

#[test]
fn mass_matrix_is_symmetric_positive_definite_over_the_workspace_grid() {
    let model = DeltaModel::<f64>::default();
    let bare = DeltaModel {
        inertia: Inertia {
            actuator_inertia_kgm2: 0.0,
            platform_mass_kg: 0.0,
            ..Inertia::default()
        },
        ..model
    };
    let (mut checked, mut skipped) = (0, 0);
    let mut min_eig = f64::INFINITY;
    for iz in 0..=14 {
        for ix in -8..=8 {
            for iy in -8..=8 {
                let x = V3::new(0.005 * ix as f64, 0.005 * iy as f64, 0.06 + 0.005 * iz as f64);
                let Ok(theta) = inverse_kinematics(&model.geometry, &x) else {
                    skipped += 1;
                    continue;
                };
                for m in [&model, &bare] {
                    let mm = match m.mass_matrix(&theta) {
                        Ok(mm) => mm,
                        Err(DynamicsError::Kinematics(KinematicsError::Singular)) => {
                            skipped += 1;
                            continue;
                        }
                        Err(e) => panic!("{e}"),
                    };
                    assert_eq!(mm, mm.transpose());
                    let eig = mm.symmetric_eigenvalues();
                    assert!(eig.min() > 0.0, "x={x:?}: {eig:?}");
                    assert!(mm.cholesky().is_some());
                    if std::ptr::eq(m, &model) {
                        min_eig = min_eig.min(eig.min());
                        // The actuator inertia sits on the diagonal.
                        let mb = bare.mass_matrix(&theta).unwrap();
                        let diff = mm - mb - model.geometry_free_platform_part(&theta);
                        assert!(
                            (diff - M3::identity() * ACTUATOR_INERTIA_KGM2).norm() < 1e-15,
                            "{diff}"
                        );
                    }
                    checked += 1;
                }
            }
        }
    }
    println!("mass matrix SPD at {checked} grid evaluations ({skipped} skipped), smallest eigenvalue {min_eig:.3e} kg m^2");
    assert!(checked > 1000);
}

/// Helper trait for the test above: the platform's m_p JᵀJ part of M.
trait PlatformPart {
    fn geometry_free_platform_part(&self, theta: &V3) -> M3;
}

impl PlatformPart for DeltaModel<f64> {
    fn geometry_free_platform_part(&self, theta: &V3) -> M3 {
        let jt = self.external_force_map(theta).unwrap();
        jt * jt.transpose() * self.inertia.platform_mass_kg
    }
}

#[test]
fn gravity_torques_are_the_gradient_of_the_potential_energy() {
    let model = DeltaModel::<f64>::default();
    let mut rng = Rng(0x5eed_0006);
    let z = V3::zeros();
    let mut worst = 0.0f64;
    for _ in 0..40 {
        let (_, theta) = random_reachable(&mut rng, &model);
        let g = model.gravity_torques(&theta).unwrap();
        let h = 1e-6;
        let mut fd = V3::zeros();
        for k in 0..3 {
            let mut tp = theta;
            let mut tm = theta;
            tp[k] += h;
            tm[k] -= h;
            fd[k] = (model.energy(&tp, &z).unwrap().1 - model.energy(&tm, &z).unwrap().1) / (2.0 * h);
        }
        let e = rel(&g, &fd);
        worst = worst.max(e);
        assert!(e < 1e-7, "{g:?} vs {fd:?}");
    }
    println!("G vs central differences of U: worst relative difference {worst:.2e}");
    // Gravity pulls the platform towards the base: at the home position the
    // unactuated mechanism accelerates towards larger θ (Appendix B case 1).
    let theta = inverse_kinematics(&model.geometry, &V3::new(0.0, 0.0, 0.09)).unwrap();
    let g = model.gravity_torques(&theta).unwrap();
    assert!(g.iter().all(|&v| v < 0.0), "{g:?}");
}

pub(crate) fn rk4_step(model: &DeltaModel<f64>, theta: &V3, theta_dot: &V3, dt: f64) -> (V3, V3) {
    let z = V3::zeros();
    let acc = |t: &V3, td: &V3| model.forward_dynamics(t, td, &z, &z).unwrap();
    let k1v = *theta_dot;
    let k1a = acc(theta, theta_dot);
    let k2v = theta_dot + k1a * (dt / 2.0);
    let k2a = acc(&(theta + k1v * (dt / 2.0)), &k2v);
    let k3v = theta_dot + k2a * (dt / 2.0);
    let k3a = acc(&(theta + k2v * (dt / 2.0)), &k3v);
    let k4v = theta_dot + k3a * dt;
    let k4a = acc(&(theta + k3v * dt), &k4v);
    (
        theta + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0),
        theta_dot + (k1a + k2a * 2.0 + k3a * 2.0 + k4a) * (dt / 6.0),
    )
}

#[test]
fn energy_is_conserved_by_the_unactuated_undamped_mechanism() {
    let model = DeltaModel::<f64>::default();
    let g = &model.geometry;
    let x0 = V3::new(0.0, 0.0, 0.09);
    let mut theta = inverse_kinematics(g, &x0).unwrap();
    // Start moving up and sideways, so that gravity turns it round and the
    // velocity-product terms are exercised; it stays well inside the workspace.
    let j = jacobian(g, &x0, &theta).unwrap();
    let mut theta_dot = j.try_inverse().unwrap() * V3::new(0.15, -0.1, 0.35);
    let (k0, u0) = model.energy(&theta, &theta_dot).unwrap();
    let e0 = k0 + u0;
    let dt = 1e-5;
    let steps = 10_000; // 0.1 s
    let mut max_drift = 0.0f64;
    let mut max_kinetic = k0;
    let mut z_min = f64::INFINITY;
    let mut z_max = f64::NEG_INFINITY;
    for _ in 0..steps {
        (theta, theta_dot) = rk4_step(&model, &theta, &theta_dot, dt);
        let (k, u) = model.energy(&theta, &theta_dot).unwrap();
        max_drift = max_drift.max((k + u - e0).abs());
        max_kinetic = max_kinetic.max(k);
        let z = forward_kinematics(g, &theta).unwrap().z;
        z_min = z_min.min(z);
        z_max = z_max.max(z);
    }
    let rel_total = max_drift / e0.abs();
    let rel_kinetic = max_drift / max_kinetic;
    println!(
        "energy over 0.1 s (RK4, dt = 1e-5 s): E0 = {e0:.6e} J, max |ΔE| = {max_drift:.3e} J, \
         relative to E0 {rel_total:.2e}, relative to max kinetic energy ({max_kinetic:.3e} J) {rel_kinetic:.2e}; \
         Z from {z_min:.4} to {z_max:.4} m"
    );
    assert!(z_max - z_min > 0.005, "the platform should have moved");
    assert!(rel_total < 1e-6);
    assert!(rel_kinetic < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn inverse_of_forward_dynamics_is_identity(
        px in -0.04f64..0.04, py in -0.04f64..0.04, pz in 0.06f64..0.13,
        td in prop::array::uniform3(-5.0f64..5.0),
        tau in prop::array::uniform3(-0.3f64..0.3),
        f in prop::array::uniform3(-5.0f64..5.0),
    ) {
        let model = DeltaModel::<f64>::default();
        let x = V3::new(px, py, pz);
        let Ok(theta) = inverse_kinematics(&model.geometry, &x) else { return Ok(()); };
        let (td, tau, f) = (V3::from(td), V3::from(tau), V3::from(f));
        let acc = match model.forward_dynamics(&theta, &td, &tau, &f) {
            Ok(a) => a,
            Err(DynamicsError::Kinematics(KinematicsError::Singular)) => return Ok(()),
            Err(e) => panic!("{e}"),
        };
        let back = model.inverse_dynamics(&theta, &td, &acc, &f).unwrap();
        prop_assert!((back - tau).norm() < 1e-10 * (1.0 + tau.norm()), "{:?} vs {:?}", back, tau);
    }

    #[test]
    fn mass_matrix_is_spd_at_random_points(
        px in -0.04f64..0.04, py in -0.04f64..0.04, pz in 0.06f64..0.13,
        v in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let model = DeltaModel::<f64>::default();
        let Ok(theta) = inverse_kinematics(&model.geometry, &V3::new(px, py, pz)) else { return Ok(()); };
        let Ok(m) = model.mass_matrix(&theta) else { return Ok(()); };
        let v = V3::from(v);
        prop_assert!(v.dot(&(m * v)) > 0.0 || v.norm() == 0.0);
        prop_assert!(m.cholesky().is_some());
    }
}

// ---------------------------------------------------------------------------
// Appendix A, printed formulas (with the ERRATA applied), as a sanity check

#[test]
fn printed_appendix_a_terms_with_errata() {
    let model = DeltaModel::<f64> {
        inertia: Inertia {
            actuator_inertia_kgm2: 0.0,
            ..Inertia::default()
        },
        gravity_m_per_s2: 9.8,
        ..DeltaModel::default()
    };
    let p = &model.inertia;
    let (m1, m2, c11, c12) = (
        p.lower_link_mass_kg,
        p.rod_mass_kg,
        p.lower_link_com_m,
        p.rod_com_m,
    );
    let (i1x, i2x, i2y, i2z) = (
        p.lower_link_inertia_x_kgm2,
        p.rod_inertia_x_kgm2,
        p.rod_inertia_y_kgm2,
        p.rod_inertia_z_kgm2,
    );
    let (a1, a2) = (model.geometry.lower_arm_m, model.geometry.rod_m);
    // Appendix A measures the COMs from the far ends: a_i − C_1i; with Table 3
    // (C = a/2) both readings coincide. Use the printed symbols literally.
    let (c11, c12) = (a1 - c11, a2 - c12);
    let g = 9.8;
    let mut rng = Rng(0x5eed_0007);
    for _ in 0..20 {
        let q = V3::new(
            rng.uniform(0.2, 1.6),
            rng.uniform(-0.8, 0.8),
            rng.uniform(-0.8, 0.8),
        );
        let qd = rng.vec(3.0);
        let (t1, t2, t3) = (q[0], q[1], q[2]);
        let (d1, d2, d3) = (qd[0], qd[1], qd[2]);
        let c2t3 = (2.0 * t3).cos();
        let rod_rot = i2x + i2x * c2t3 + i2z - i2z * c2t3;
        let rod_sq = -2.0 * m2 * c12 * a2 + m2 * a2 * a2 + m2 * c12 * c12;
        let m11 = 2.0 * m2 * a1 * a1 + rod_sq + (m2 * c12 * c12 + m2 * a2 * a2 - 2.0 * m2 * c12 * a2) * c2t3
            - 2.0 * m2 * a1 * c12 * (t3 + t2).cos()
            - 2.0 * m2 * a1 * c12 * (-t3 + t2).cos()
            + 2.0 * m2 * a1 * a2 * (-t3 + t2).cos()
            + 2.0 * m2 * a1 * a2 * (t3 + t2).cos()
            + m1 * c11 * c11
            - 2.0 * m1 * c11 * a1
            + m1 * a1 * a1
            + i1x
            + rod_rot;
        let m12 = rod_sq * (1.0 + c2t3) + m2 * a1 * a2 * ((t3 + t2).cos() + (-t3 + t2).cos())
            - m2 * a1 * c12 * ((t3 + t2).cos() + (-t3 + t2).cos())
            + rod_rot;
        let m13 = -m2 * a1 * c12 * (t3 + t2).cos() + m2 * a1 * c12 * (-t3 + t2).cos()
            - m2 * a1 * a2 * (-t3 + t2).cos()
            + m2 * a1 * a2 * (t3 + t2).cos();
        // Erratum: the printed M(2,2) has one I_2z too many.
        let m22 = rod_sq * (1.0 + c2t3) + rod_rot;
        let m33 = 2.0 * m2 * c12 * c12 - 4.0 * m2 * c12 * a2 + 2.0 * m2 * a2 * a2 + 2.0 * i2y;
        let printed = M3::new(m11, m12, m13, m12, m22, 0.0, m13, 0.0, m33);
        assert!(rel_m(&model.leg_mass_matrix(0, &q), &printed) < 1e-13);

        // G with g = +9.8 (the printed sign holds for g along −Z written as +9.8).
        let g1 = (m1 * t1.sin() * c11 - m1 * t1.sin() * a1
            + m2 * c12 * (t3 + t2 + t1).sin()
            + m2 * c12 * (-t3 + t2 + t1).sin()
            - m2 * a2 * (t3 + t2 + t1).sin()
            - m2 * a2 * (-t3 + t2 + t1).sin()
            - 2.0 * m2 * t1.sin() * a1)
            * g;
        let g2 = 2.0 * m2 * g * t3.cos() * (c12 - a2) * (t1.sin() * t2.cos() + t1.cos() * t2.sin());
        let g3 = -2.0 * m2 * g * t3.sin() * (c12 - a2) * (-t1.cos() * t2.cos() + t1.sin() * t2.sin());
        assert!(rel(&model.leg_gravity(0, &q), &V3::new(g1, g2, g3)) < 1e-13);

        // C(2,1) and C(3,1) with the lost minus sign on the m_2 bracket restored.
        let (s2, c2, s3, c3) = (t2.sin(), t2.cos(), t3.sin(), t3.cos());
        let c21 = -2.0
            * c3
            * (s2 * d1 * d1 * a1 * c12 - s2 * d1 * d1 * a1 * a2 - 4.0 * s3 * d1 * d3 * c12 * a2
                + 2.0 * s3 * d1 * d3 * a2 * a2
                + 2.0 * s3 * d1 * d3 * c12 * c12
                - 4.0 * d2 * d3 * s3 * c12 * a2
                + 2.0 * d2 * d3 * s3 * a2 * a2
                + 2.0 * d2 * d3 * s3 * c12 * c12)
            * m2
            - 2.0
                * c3
                * (2.0 * s3 * d1 * d3 * i2x - 2.0 * s3 * d1 * d3 * i2z - 2.0 * d2 * d3 * s3 * i2z
                    + 2.0 * d2 * d3 * s3 * i2x);
        let c31 = -2.0
            * s3
            * (-2.0 * d1 * d2 * c12 * c12 * c3 + 4.0 * d1 * d2 * c12 * a2 * c3 - d1 * d1 * a2 * a1 * c2
                + d1 * d1 * c12 * a1 * c2
                - d1 * d1 * a2 * a2 * c3
                - d1 * d1 * c12 * c12 * c3
                - d2 * d2 * c3 * c12 * c12
                + 2.0 * d2 * d2 * c3 * c12 * a2
                - d2 * d2 * c3 * a2 * a2
                - 2.0 * d1 * d2 * a2 * a2 * c3
                + 2.0 * d1 * d1 * c12 * a2 * c3)
            * m2
            - 2.0
                * s3
                * (-d1 * d1 * c3 * i2x + d1 * d1 * i2z * c3 - i2x * c3 * d2 * d2
                    + i2z * c3 * d2 * d2
                    + 2.0 * d1 * d2 * i2z * c3
                    - 2.0 * d1 * d2 * c3 * i2x);
        let c = model.leg_velocity_terms(0, &q, &qd);
        assert!(
            (c[1] - c21).abs() < 1e-12 * (1.0 + c21.abs()),
            "{} vs {c21}",
            c[1]
        );
        assert!(
            (c[2] - c31).abs() < 1e-12 * (1.0 + c31.abs()),
            "{} vs {c31}",
            c[2]
        );
    }
}

// ---------------------------------------------------------------------------
// Parameters and errors

#[test]
fn defaults_validation_and_errors() {
    let m = DeltaModel::<f64>::default();
    assert_eq!(m.validate(), Ok(()));
    assert_eq!(m.gravity_m_per_s2, 9.8);
    let i = Inertia::<f64>::dissertation();
    assert_eq!(i.lower_link_mass_kg, 0.0204);
    assert_eq!(i.rod_mass_kg, 0.0389);
    assert_eq!(i.lower_link_com_m, 0.0315);
    assert_eq!(i.rod_com_m, 0.0435);
    assert_eq!(i.rod_inertia_x_kgm2, 3.1317e-4);
    assert_eq!(i.rod_inertia_z_kgm2, 5.8811e-9);
    assert_eq!(i.platform_mass_kg, PLATFORM_MASS_KG);

    let mut bad = m;
    bad.inertia.rod_mass_kg = -1.0;
    assert_eq!(
        bad.validate(),
        Err(DynamicsError::Invalid(Invalid::new(
            "rod_mass_kg",
            Requirement::NonNegative
        )))
    );
    bad = m;
    bad.inertia.platform_mass_kg = f64::NAN;
    assert_eq!(
        bad.validate(),
        Err(DynamicsError::Invalid(Invalid::new(
            "platform_mass_kg",
            Requirement::NonNegative
        )))
    );
    bad = m;
    bad.gravity_m_per_s2 = f64::INFINITY;
    assert_eq!(
        bad.validate(),
        Err(DynamicsError::Invalid(Invalid::new(
            "gravity_m_per_s2",
            Requirement::Finite
        )))
    );
    bad = m;
    bad.geometry.rod_m = 0.0;
    assert!(matches!(
        bad.validate(),
        Err(DynamicsError::Kinematics(KinematicsError::Geometry(_)))
    ));

    let z = V3::zeros();
    assert_eq!(
        m.forward_dynamics(&V3::new(f64::NAN, 1.0, 1.0), &z, &z, &z),
        Err(DynamicsError::Kinematics(KinematicsError::NonFinite))
    );
    assert_eq!(
        m.inverse_dynamics(&V3::new(1.0, 1.0, 1.0), &V3::new(0.0, f64::INFINITY, 0.0), &z, &z),
        Err(DynamicsError::Kinematics(KinematicsError::NonFinite))
    );
    // A massless model has no invertible mass matrix.
    let massless = DeltaModel {
        inertia: Inertia {
            lower_link_mass_kg: 0.0,
            rod_mass_kg: 0.0,
            lower_link_inertia_x_kgm2: 0.0,
            rod_inertia_x_kgm2: 0.0,
            rod_inertia_y_kgm2: 0.0,
            rod_inertia_z_kgm2: 0.0,
            platform_mass_kg: 0.0,
            actuator_inertia_kgm2: 0.0,
            ..Inertia::default()
        },
        ..m
    };
    let theta = V3::new(1.0, 1.0, 1.0);
    assert_eq!(
        massless.forward_dynamics(&theta, &z, &z, &z),
        Err(DynamicsError::SingularMassMatrix)
    );
    let text = format!(
        "{}",
        DynamicsError::Invalid(Invalid::new("rod_mass_kg", Requirement::NonNegative))
    );
    assert!(text.contains("rod_mass_kg"));
    assert!(!format!("{}", DynamicsError::SingularMassMatrix).is_empty());
}

#[test]
fn elbow_and_rod_helpers_are_consistent_with_the_body_model() {
    // The test's Newton-Euler model places the rod COM with a shortened-rod
    // geometry; check that this is the point at distance d along the rod.
    let model = DeltaModel::<f64>::default();
    let g = &model.geometry;
    let q = V3::new(0.9, 0.2, -0.3);
    for leg in 0..LEGS {
        let gd = Geometry {
            rod_m: model.inertia.rod_com_m,
            ..*g
        };
        let e = elbow(g, leg, q[0]);
        let com = rod_midpoint(&gd, leg, &q);
        let end = rod_midpoint(g, leg, &q);
        let along = (end - e) * (model.inertia.rod_com_m / g.rod_m);
        assert!((com - e - along).norm() < 1e-15);
    }
}
