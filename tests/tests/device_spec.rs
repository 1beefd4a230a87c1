//! The plant simulator and the controller are built from ONE
//! [`DeviceSpec`]: change any field and they still agree — the force the
//! controller reads is the force on the handle, its joint angles are the
//! plant's, the voltage it commands is the voltage the plant gets, it homes
//! against the plant's stop and parks at the spec's home.

use delta_controller::{App, Config, HomingMode, State};
use delta_core::control::ControlParams;
use delta_core::dynamics::DeltaModel;
use delta_core::nalgebra::Vector3;
use delta_core::plant::join;
use delta_core::sensor::SensorParams;
use delta_proto::{Actuation, Command, DeviceSpec, StateId};
use delta_sim::{NoUser, PlantSim, SimConfig};

/// A noiseless sensor, so that one reading is exact to one count.
fn quiet() -> SensorParams<f64> {
    SensorParams {
        noise_std_n: 0.0,
        ..SensorParams::default()
    }
}

/// The pair built from `spec`: the simulator's and the controller's
/// configuration (no heartbeat: lockstep).
fn pair(spec: DeviceSpec<f64>) -> (SimConfig, Config) {
    let model = DeltaModel::<f64>::default();
    let sim = SimConfig::from_spec(spec, model, quiet());
    let config = Config {
        require_heartbeat: false,
        ..Config::from_spec(spec.cast(), model.cast(), ControlParams::default())
    };
    (sim, config)
}

const HOME: [f64; 3] = [0.0, 0.0, 0.091];

/// A controller referenced at the plant's power-up angles (no homing), and
/// the plant at rest at `x_m`.
fn referenced(spec: DeviceSpec<f64>, x_m: [f64; 3]) -> (PlantSim, App) {
    let (sim_cfg, mut config) = pair(spec);
    let (plant, _) = PlantSim::at_rest(sim_cfg, &Vector3::from(x_m)).unwrap();
    let theta = plant.truth().theta_rad;
    config.homing.mode = HomingMode::AssumeAtPower {
        theta_rad: [theta.x as f32, theta.y as f32, theta.z as f32],
    };
    let mut app = App::new(config).unwrap();
    app.handle(&Command::Home).unwrap();
    let out = app.tick(0, &plant.sensors());
    assert_eq!(out.telemetry.state, StateId::Idle);
    (plant, app)
}

#[test]
fn the_measured_force_is_the_users_force_for_any_adc_scale_and_tare() {
    let user = Vector3::new(0.3, 0.5, -0.7);
    for (scale, tare) in [
        (0.01, [0, 0, 0]),
        (0.02, [0, 0, 0]),
        (0.005, [0, 0, 0]),
        (0.01, [100, -200, 37]),
        (0.0123, [-1000, 5, 2047]),
    ] {
        let spec = DeviceSpec {
            force_n_per_count: scale,
            force_zero_counts: tare,
            ..DeviceSpec::default()
        };
        let (sim_cfg, config) = pair(spec);
        // The handle loaded with `user` at rest: q_s − x = F/k_s.
        let (rest, _) = sim_cfg.plant().rest_state(&Vector3::from(HOME)).unwrap();
        let mut s = rest;
        for k in 0..3 {
            s[6 + k] += user[k] / sim_cfg.sensor.stiffness_n_per_m;
        }
        let plant = PlantSim::new(sim_cfg, s).unwrap();
        let mut app = App::new(config).unwrap();
        app.tick(0, &plant.sensors());
        let read = app.measurement().force_n;
        for k in 0..3 {
            let err = (f64::from(read[k]) - user[k]).abs();
            assert!(
                err <= 0.5 * scale + 1e-6,
                "scale {scale} N/count, tare {tare:?}: axis {k} reads {} N for {} N",
                read[k],
                user[k]
            );
        }
    }
}

#[test]
fn saturated_force_readings_agree() {
    let spec = DeviceSpec {
        force_n_per_count: 0.01,
        force_saturation_counts: 2047,
        ..DeviceSpec::default()
    };
    let (sim_cfg, config) = pair(spec);
    let (rest, _) = sim_cfg.plant().rest_state(&Vector3::from(HOME)).unwrap();
    let mut s = rest;
    s[8] += -50.0 / sim_cfg.sensor.stiffness_n_per_m; // −50 N on Z: beyond ±20.47 N
    let plant = PlantSim::new(sim_cfg, s).unwrap();
    assert_eq!(plant.sensors().force_counts[2], -2047);
    let mut app = App::new(config).unwrap();
    app.tick(0, &plant.sensors());
    assert!((app.measurement().force_n.z + 20.47).abs() < 1e-5);
}

#[test]
fn the_joint_angles_agree_for_any_encoder_resolution_and_gear_ratio() {
    for (counts, gear) in [(2048, 6.3), (4000, 6.3), (500, 6.3), (2048, 10.0), (8192, 3.5)] {
        let mut spec = DeviceSpec {
            encoder_counts_per_motor_rev: counts,
            ..DeviceSpec::default()
        };
        spec.motor.gear_ratio = gear;
        let (mut plant, mut app) = referenced(spec, HOME);
        // Let the unpowered plant sag for 50 ms: the arms turn.
        let mut t = 1000;
        for _ in 0..50 {
            plant.step(&Actuation::OFF, &mut NoUser).unwrap();
            app.tick(t, &plant.sensors());
            t += 1000;
        }
        let truth = plant.truth().theta_rad;
        let est = app.measurement().configuration.theta_rad;
        let quantum = spec.rad_per_count();
        for k in 0..3 {
            assert!(
                (truth[k] - est[k] as f64).abs() <= quantum + 1e-6,
                "{counts} counts/rev, n = {gear}: joint {k} is {} rad, the controller says {}",
                truth[k],
                est[k]
            );
        }
        assert!(
            (truth - Vector3::from(sag_start(&spec))).norm() > 10.0 * quantum,
            "the arms moved"
        );
    }
}

fn sag_start(spec: &DeviceSpec<f64>) -> [f64; 3] {
    let sim = SimConfig::from_spec(*spec, DeltaModel::default(), quiet());
    let (plant, _) = PlantSim::at_rest(sim, &Vector3::from(HOME)).unwrap();
    plant.truth().theta_rad.into()
}

#[test]
fn the_plant_gets_the_voltage_the_controller_commands_for_any_pwm_and_supply() {
    for (full, supply) in [
        (10_000, 12.0),
        (1_000, 12.0),
        (32_767, 12.0),
        (10_000, 24.0),
        (4_095, 5.0),
    ] {
        let mut spec = DeviceSpec {
            duty_full_scale: full,
            ..DeviceSpec::default()
        };
        spec.motor.supply_v = supply;
        let (mut plant, mut app) = referenced(spec, HOME);
        // Impedance in free space: the gravity-holding voltage.
        app.handle(&Command::Enable).unwrap();
        let out = app.tick(1000, &plant.sensors());
        assert_eq!(out.telemetry.state, StateId::Active);
        plant.step(&out.actuation, &mut NoUser).unwrap();
        let applied = plant.truth().voltage_v;
        let step = supply / f64::from(full);
        for k in 0..3 {
            let commanded = f64::from(out.telemetry.voltage_v[k]);
            assert!(commanded.abs() > 0.05, "a holding voltage is commanded");
            assert!(
                (applied[k] - commanded).abs() <= 0.5 * step + 1e-6,
                "duty full scale {full}, supply {supply} V: motor {k} commanded {commanded} V, applied {} V",
                applied[k]
            );
        }
    }
}

#[test]
fn homing_finds_the_plants_stop_and_parks_at_the_specs_home() {
    for (stop, home) in [(1.45, HOME), (1.40, HOME), (1.45, [0.005, -0.004, 0.095])] {
        let spec = DeviceSpec {
            upper_stop_rad: stop,
            home_m: home,
            ..DeviceSpec::default()
        };
        let (sim_cfg, config) = pair(spec);
        // Power-up: at rest with the arms on the upper stop.
        let theta = Vector3::repeat(stop);
        let x = delta_core::kinematics::forward_kinematics(&sim_cfg.model.geometry, &theta).unwrap();
        let z = Vector3::zeros();
        let mut plant = PlantSim::new(sim_cfg, join([&theta, &z, &x, &z])).unwrap();
        let mut app = App::new(config).unwrap();
        app.handle(&Command::Home).unwrap();
        let mut t = 0;
        let mut state = StateId::Boot;
        for _ in 0..8000 {
            let out = app.tick(t, &plant.sensors());
            state = out.telemetry.state;
            if state == StateId::Idle || state == StateId::Fault {
                break;
            }
            plant.step(&out.actuation, &mut NoUser).unwrap();
            t += 1000;
        }
        assert_eq!(
            state,
            StateId::Idle,
            "stop {stop}, home {home:?}: {:?}",
            app.state()
        );
        assert_eq!(app.state(), State::Idle);
        let truth = plant.truth();
        let est = app.measurement().configuration;
        let home_err = (truth.x_m - Vector3::from(home)).norm();
        assert!(
            home_err < 1e-3,
            "stop {stop}, home {home:?}: parked {home_err} m away"
        );
        for k in 0..3 {
            // Referenced at the stop it was pressed into: within a few counts.
            assert!(
                (truth.theta_rad[k] - f64::from(est.theta_rad[k])).abs() < 2e-3,
                "stop {stop}: joint {k} estimate {} vs {}",
                est.theta_rad[k],
                truth.theta_rad[k]
            );
            assert!((truth.x_m[k] - f64::from(est.x_m[k])).abs() < 2e-4);
        }
    }
}

#[test]
fn the_plant_enforces_the_specs_lower_stop() {
    for low in [0.0, 0.3] {
        let spec = DeviceSpec {
            lower_stop_rad: low,
            ..DeviceSpec::default()
        };
        let (sim_cfg, _) = pair(spec);
        let (mut plant, _) = PlantSim::at_rest(sim_cfg, &Vector3::from(HOME)).unwrap();
        // Full reverse voltage drives every arm up against the lower stop.
        let full = spec.duty_full_scale;
        for _ in 0..600 {
            plant.step(&Actuation::duty([-full; 3]), &mut NoUser).unwrap();
        }
        // Pressed into the stop by the stall torque α·U ≈ 0.38 N·m against
        // the 500 N·m/rad contact: 0.76 mrad deep once settled.
        for theta in plant.truth().theta_rad.iter() {
            assert!(
                *theta > low - 0.002 && *theta < low,
                "lower stop {low}: an arm rests at {theta} rad"
            );
        }
    }
}
