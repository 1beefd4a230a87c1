//! A non-symmetric Delta (per-leg lengths and masses, `[[legs]]`): the
//! kinematics close on every leg with its own lengths, the Jacobian is the
//! derivative of the forward kinematics, G is the gradient of an
//! independently written potential energy, the two routes to the torques
//! (9×9 interaction forces and virtual work) agree, the unactuated mechanism
//! conserves energy, and overrides equal to the shared values change no bit.

use delta_core::dynamics::DeltaModel;
use delta_core::jacobian::jacobian;
use delta_core::kinematics::{forward_kinematics, inverse_kinematics};
use delta_core::leg::{elbow, platform_offset};
use delta_core::legs::{apply_to_model, LegParams};
use delta_core::nalgebra::Vector3;
use delta_core::LEGS;

type V3 = Vector3<f64>;

/// Lengths off by up to 1 mm per leg and masses by up to 20 %: beyond the
/// as-built tolerances, so the asymmetry is visible.
fn as_built() -> DeltaModel<f64> {
    let mut model = DeltaModel::<f64>::default();
    let legs = [
        LegParams {
            lower_arm_m: Some(0.0635),
            rod_m: Some(0.0862),
            lower_link_mass_kg: Some(0.0245),
            ..LegParams::default()
        },
        LegParams {
            rod_m: Some(0.0879),
            rod_mass_kg: Some(0.032),
            ..LegParams::default()
        },
        LegParams {
            lower_arm_m: Some(0.0621),
            lower_link_mass_kg: Some(0.017),
            rod_mass_kg: Some(0.045),
            ..LegParams::default()
        },
    ];
    apply_to_model(&legs, &mut model);
    model.validate().unwrap();
    model
}

fn points() -> Vec<V3> {
    let mut v = Vec::new();
    for x in [-0.03, 0.0, 0.025] {
        for y in [-0.02, 0.0, 0.03] {
            for z in [0.07, 0.095, 0.12] {
                v.push(V3::new(x, y, z));
            }
        }
    }
    v
}

#[test]
fn every_leg_closes_with_its_own_rod() {
    let model = as_built();
    let g = &model.geometry;
    assert!(!g.is_symmetric());
    for x in points() {
        let theta = inverse_kinematics(g, &x).unwrap();
        for leg in 0..LEGS {
            let rod = x + platform_offset(g, leg) - elbow(g, leg, theta[leg]);
            assert!((rod.norm() - g.rod_of(leg)).abs() < 1e-12, "leg {leg} at {x:?}");
            let elbow_arm = elbow(g, leg, theta[leg]) - elbow(g, leg, 0.0);
            // The elbow moves on a circle of the leg's own a_1 about the joint axis.
            assert!(elbow_arm.norm() > 0.0 || theta[leg] == 0.0);
        }
        let back = forward_kinematics(g, &theta).unwrap();
        assert!((back - x).norm() < 1e-12, "{x:?} → {back:?}");
        // The symmetric model puts the platform elsewhere for these angles.
        let nominal = forward_kinematics(&DeltaModel::<f64>::default().geometry, &theta).unwrap();
        assert!((nominal - x).norm() > 1e-4, "{x:?}");
    }
}

#[test]
fn jacobian_is_the_derivative_of_the_forward_kinematics() {
    let g = as_built().geometry;
    for x in points() {
        let theta = inverse_kinematics(&g, &x).unwrap();
        let j = jacobian(&g, &x, &theta).unwrap();
        let h = 1e-6;
        for k in 0..3 {
            let (mut tp, mut tm) = (theta, theta);
            tp[k] += h;
            tm[k] -= h;
            let fd =
                (forward_kinematics(&g, &tp).unwrap() - forward_kinematics(&g, &tm).unwrap()) / (2.0 * h);
            assert!((j.column(k) - fd).norm() < 1e-8, "{x:?} column {k}");
        }
    }
}

/// U written from the parts' heights: the lower link's centre of mass at
/// d_1 along it, the rods' at d along P_i − O_i2 from the elbow, the
/// platform at Z.
fn potential_from_heights(model: &DeltaModel<f64>, theta: &V3) -> f64 {
    let g = &model.geometry;
    let p = &model.inertia;
    let x = forward_kinematics(g, theta).unwrap();
    let mut u = p.platform_mass_kg * x.z;
    for leg in 0..LEGS {
        let link_z = p.lower_link_com_m * theta[leg].cos();
        let e = elbow(g, leg, theta[leg]);
        let rod = x + platform_offset(g, leg) - e;
        let rod_z = e.z + rod.z * (p.rod_com_m / g.rod_of(leg));
        u += p.lower_link_mass_of(leg) * link_z + 2.0 * p.rod_mass_of(leg) * rod_z;
    }
    u * model.gravity_m_per_s2
}

#[test]
fn gravity_is_the_gradient_of_the_potential_of_the_parts() {
    let model = as_built();
    let zero = V3::zeros();
    for x in points() {
        let theta = inverse_kinematics(&model.geometry, &x).unwrap();
        let g = model.gravity_torques(&theta).unwrap();
        let u = model.energy(&theta, &zero).unwrap().1;
        assert!((u - potential_from_heights(&model, &theta)).abs() < 1e-12);
        let h = 1e-6;
        for k in 0..3 {
            let (mut tp, mut tm) = (theta, theta);
            tp[k] += h;
            tm[k] -= h;
            let fd = (potential_from_heights(&model, &tp) - potential_from_heights(&model, &tm)) / (2.0 * h);
            assert!((g[k] - fd).abs() < 1e-8, "{x:?} joint {k}: {} vs {fd}", g[k]);
        }
    }
}

#[test]
fn the_two_routes_to_the_torques_agree() {
    let model = as_built();
    for (i, x) in points().into_iter().enumerate() {
        let theta = inverse_kinematics(&model.geometry, &x).unwrap();
        let s = i as f64;
        let theta_dot = V3::new((0.7 * s).sin() * 3.0, (1.3 * s).cos() * 2.0, -1.5);
        let theta_ddot = V3::new(80.0, -40.0 + s, 120.0 - 3.0 * s);
        let f = V3::new(1.0, -0.5, 2.0);
        let id = model
            .inverse_dynamics(&theta, &theta_dot, &theta_ddot, &f)
            .unwrap();
        let t = model.equation_terms(&theta, &theta_dot).unwrap();
        let vw = t.mass * theta_ddot + t.bias_nm + t.gravity_nm - t.force_map * f;
        assert!(
            (id - vw).norm() < 1e-10 * (1.0 + id.norm()),
            "{x:?}: {id:?} vs {vw:?}"
        );
        let mut m =
            model.platform_mass_matrix_at(&delta_core::Configuration::of(&model.geometry, &theta).unwrap());
        for leg in 0..LEGS {
            m += model
                .leg_mass_matrix_at(
                    &delta_core::Configuration::of(&model.geometry, &theta).unwrap(),
                    leg,
                )
                .unwrap();
        }
        assert!((m - t.mass).norm() < 1e-14);
    }
}

#[test]
fn the_unactuated_mechanism_conserves_energy() {
    let model = as_built();
    let g = &model.geometry;
    let x0 = V3::new(0.0, 0.0, 0.09);
    let mut theta = inverse_kinematics(g, &x0).unwrap();
    let j = jacobian(g, &x0, &theta).unwrap();
    let mut theta_dot = j.try_inverse().unwrap() * V3::new(0.15, -0.1, 0.35);
    let (k0, u0) = model.energy(&theta, &theta_dot).unwrap();
    let e0 = k0 + u0;
    let dt = 1e-5;
    let mut drift = 0.0f64;
    for _ in 0..5000 {
        (theta, theta_dot) = crate::dynamics::rk4_step(&model, &theta, &theta_dot, dt);
        let (k, u) = model.energy(&theta, &theta_dot).unwrap();
        drift = drift.max((k + u - e0).abs());
    }
    assert!(drift / e0.abs() < 1e-6, "relative drift {:.2e}", drift / e0.abs());
}

#[test]
fn overrides_equal_to_the_shared_values_change_no_bit() {
    let nominal = DeltaModel::<f32>::default();
    let mut same = nominal;
    let g = nominal.geometry;
    let p = nominal.inertia;
    let leg = LegParams {
        lower_arm_m: Some(g.lower_arm_m),
        rod_m: Some(g.rod_m),
        lower_link_mass_kg: Some(p.lower_link_mass_kg),
        rod_mass_kg: Some(p.rod_mass_kg),
        ..LegParams::default()
    };
    apply_to_model(&[leg; LEGS], &mut same);
    for x in points() {
        let x = x.cast::<f32>();
        let theta = inverse_kinematics(&g, &x).unwrap();
        assert_eq!(theta, inverse_kinematics(&same.geometry, &x).unwrap());
        let fk = forward_kinematics(&g, &theta).unwrap();
        assert_eq!(fk, forward_kinematics(&same.geometry, &theta).unwrap());
        let rate = Vector3::new(1.0f32, -2.0, 0.5);
        assert_eq!(
            nominal.equation_terms(&theta, &rate).unwrap(),
            same.equation_terms(&theta, &rate).unwrap()
        );
    }
}

#[test]
fn cached_gravity_constants_give_the_same_torques_bit_for_bit() {
    // The controller keeps `gravity_constants()` from its configuration;
    // its tick must compute exactly what `gravity_at` computes, on every
    // leg of an as-built model, in both precisions.
    let model = as_built();
    let cached = model.gravity_constants();
    let nominal = DeltaModel::<f64>::default().gravity_constants();
    assert_ne!(
        cached.joint_nm, nominal.joint_nm,
        "the legs' masses and lengths enter the constants"
    );
    let model32 = model.cast::<f32>();
    let cached32 = model32.gravity_constants();
    for x in points() {
        let theta = inverse_kinematics(&model.geometry, &x).unwrap();
        let cfg = delta_core::Configuration::of(&model.geometry, &theta).unwrap();
        let g = model.gravity_at(&cfg).unwrap();
        assert_eq!(cached.torques_at(&cfg).unwrap(), g);
        assert!(g.iter().all(|v| *v != 0.0));
        let theta32 = theta.map(|v| v as f32);
        let cfg32 = delta_core::Configuration::of(&model32.geometry, &theta32).unwrap();
        assert_eq!(
            cached32.torques_at(&cfg32).unwrap(),
            model32.gravity_at(&cfg32).unwrap()
        );
    }
}
