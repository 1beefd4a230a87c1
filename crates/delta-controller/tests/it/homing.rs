use crate::common::*;
use delta_controller::{App, HomingPhase, State};
use delta_proto::StateId;

#[test]
fn homing_on_the_simulated_plant_ends_idle_at_home() {
    let mut plant = plant_at_rest([0.01, -0.005, 0.1]);
    let mut app = App::new(lockstep_config()).unwrap();
    let mut seen_move = false;
    let mut max_speed: f64 = 0.0;
    let (out, _) = run(&mut app, &mut plant, 5_000, 8000, |app, out, p| {
        seen_move |= app.state() == State::Homing(HomingPhase::Move);
        for i in 0..3 {
            max_speed = max_speed.max(p.truth().theta_dot_rad_per_s[i].abs());
        }
        out.telemetry.state == StateId::Idle || matches!(app.state(), State::Fault(_))
    });
    eprintln!(
        "t = {} us, state {:?}, max speed {max_speed:.2} rad/s",
        out.telemetry.time_us,
        app.state()
    );
    assert_eq!(app.state(), State::Idle, "{:?}", app.state());
    assert!(seen_move);
    assert!(app.is_homed());
    let x = plant.truth().x_m;
    let err = ((x.x - 0.0).powi(2) + x.y.powi(2) + (x.z - 0.091).powi(2)).sqrt();
    eprintln!("home error {:.3} mm, estimate {:?}", err * 1e3, out.telemetry.x_m);
    assert!(err < 1e-3, "true position {x} is {err} m from home");
    // The estimate agrees with the plant (encoders referenced at the stop).
    for i in 0..3 {
        assert!((f64::from(out.telemetry.x_m[i]) - x[i]).abs() < 2e-4);
        assert!((f64::from(out.telemetry.theta_rad[i]) - plant.truth().theta_rad[i]).abs() < 2e-3);
    }
    assert_eq!(out.actuation.duty, [0, 0, 0]);
}

/// Homing from one arm resting on its lower stop and the others up
/// (θ = (0, 1.0, 1.45) rad, where gravity holds arm 1 down with 0.075 N·m
/// and the 1 V seek cannot lift it): the confirm push finds that arm was
/// not at the upper stop, and homing still ends Idle at home with the
/// encoders referenced correctly (with a stall at 1 V taken for the stop,
/// arm 1 would be referenced 1.45 rad wrong).
#[test]
fn homing_from_an_arm_on_its_lower_stop_ends_at_home() {
    use delta_core::nalgebra::Vector3;
    use delta_sim::{PlantSim, SimConfig};
    let mut plant = PlantSim::at_angles(SimConfig::default(), &Vector3::new(0.0, 1.0, 1.45)).unwrap();
    let mut app = App::new(lockstep_config()).unwrap();
    let (out, _) = run(&mut app, &mut plant, 5_000, 12_000, |app, out, _| {
        out.telemetry.state == StateId::Idle || matches!(app.state(), State::Fault(_))
    });
    assert_eq!(app.state(), State::Idle, "{:?}", app.state());
    let x = plant.truth().x_m;
    let err = (x - Vector3::new(0.0, 0.0, 0.091)).norm();
    assert!(err < 1e-3, "true position {x} is {err} m from home");
    for i in 0..3 {
        assert!((f64::from(out.telemetry.theta_rad[i]) - plant.truth().theta_rad[i]).abs() < 2e-3);
    }
}
