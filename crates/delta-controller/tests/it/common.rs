//! Helpers shared by the controller's integration tests: the plant
//! simulator of `delta-sim` in closed loop with the app, and homed apps.

use delta_controller::{App, Config, HomingMode, Outputs};
use delta_core::nalgebra::Vector3;
use delta_proto::{SensorFrame, StateId};
use delta_sim::{NoUser, PlantSim, SimConfig};

/// The simulated plant at rest at platform position `x_m` (the sensor
/// unloaded, nobody touching the handle); its encoders read 0 there.
pub fn plant_at_rest(x_m: [f64; 3]) -> PlantSim {
    PlantSim::at_rest(SimConfig::default(), &Vector3::from(x_m))
        .expect("reachable")
        .0
}

/// Runs `app` on `plant` for up to `ticks` 1 ms ticks starting at `t0_us`,
/// stopping early when `stop` returns true. Returns the last outputs and
/// the time of the next tick.
pub fn run(
    app: &mut App,
    plant: &mut PlantSim,
    t0_us: u64,
    ticks: usize,
    mut stop: impl FnMut(&App, &Outputs, &PlantSim) -> bool,
) -> (Outputs, u64) {
    let mut t = t0_us;
    let mut last = app.tick(t, &plant.sensors());
    for _ in 0..ticks {
        plant.step(&last.actuation, &mut NoUser).expect("plant steps");
        t += 1000;
        last = app.tick(t, &plant.sensors());
        if stop(app, &last, plant) {
            break;
        }
    }
    (last, t + 1000)
}

/// The default device without the heartbeat watchdog (lockstep runs send
/// no heartbeats).
pub fn lockstep_config() -> Config {
    let mut c = Config {
        require_heartbeat: false,
        ..Config::default()
    };
    c.homing.home_on_boot = true;
    c
}

/// A homed device (AssumeAtPower at the joint angles of `x_m`), Idle.
pub fn homed_at(x_m: [f32; 3]) -> (App, [f32; 3]) {
    homed_with(lockstep_config(), x_m)
}

/// [`homed_at`] with the configuration `c`.
pub fn homed_with(mut c: Config, x_m: [f32; 3]) -> (App, [f32; 3]) {
    let g = c.model.geometry;
    let q = delta_core::kinematics::inverse_kinematics(&g, &Vector3::from(x_m)).unwrap();
    let theta = [q.x, q.y, q.z];
    c.homing.mode = HomingMode::AssumeAtPower { theta_rad: theta };
    let mut app = App::new(c).unwrap();
    let out = app.tick(0, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Idle);
    (app, theta)
}
