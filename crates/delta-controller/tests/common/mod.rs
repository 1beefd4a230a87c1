#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]
//! Test-only plant: the full 12-state model of delta-core (f64, RK4) with a
//! stiff upper joint stop, quantising encoders and force ADC.
#![allow(dead_code)]

use delta_controller::{App, Config, HomingMode, Inputs, Outputs};
use delta_core::nalgebra::Vector3;
use delta_core::plant::{Plant, State};

pub const STOP_RAD: f64 = 1.45;

pub struct SimPlant {
    pub plant: Plant<f64>,
    pub s: State<f64>,
    /// Physical angle at which each encoder reads `count_at_zero`.
    pub theta_at_count0: [f64; 3],
    pub count0: [i32; 3],
    pub rad_per_count: f64,
    pub substeps: usize,
    pub f_ext_n: Vector3<f64>,
}

impl SimPlant {
    /// Plant at rest at platform position `x_m`, encoders reading `count0`.
    pub fn at_rest(x_m: [f64; 3], count0: [i32; 3]) -> Self {
        let plant = Plant::<f64>::default();
        let (s, _) = plant.rest_state(&Vector3::from(x_m)).unwrap();
        let theta = [s[0], s[1], s[2]];
        let rad_per_count = std::f64::consts::TAU / (2048.0 * 6.3);
        Self {
            plant,
            s,
            theta_at_count0: theta,
            count0,
            rad_per_count,
            substeps: 10,
            f_ext_n: Vector3::zeros(),
        }
    }

    pub fn theta(&self) -> [f64; 3] {
        [self.s[0], self.s[1], self.s[2]]
    }

    pub fn x_m(&self) -> Vector3<f64> {
        delta_core::kinematics::forward_kinematics(
            &self.plant.model.geometry,
            &Vector3::new(self.s[0], self.s[1], self.s[2]),
        )
        .unwrap()
    }

    pub fn inputs(&self) -> Inputs {
        let mut enc = [0i32; 3];
        for i in 0..3 {
            let d = ((self.s[i] - self.theta_at_count0[i]) / self.rad_per_count).floor();
            enc[i] = self.count0[i].wrapping_add(d as i32);
        }
        let e = self
            .plant
            .evaluate(&self.s, &Vector3::zeros(), &self.f_ext_n)
            .unwrap();
        let mut force = [0i16; 3];
        for i in 0..3 {
            force[i] = (e.measured_force_n[i] / 0.01).round() as i16;
        }
        Inputs {
            encoder_counts: enc,
            force_counts: force,
        }
    }

    /// Advances 1 ms with the duties applied (12 V supply).
    pub fn step(&mut self, duty: [i16; 3], dt_s: f64) {
        let u = Vector3::new(duty[0] as f64, duty[1] as f64, duty[2] as f64) * (12.0 / 10000.0);
        let h = dt_s / self.substeps as f64;
        for _ in 0..self.substeps {
            let f = |s: &State<f64>| self.plant.rhs(s, &u, &self.f_ext_n).unwrap();
            let k1 = f(&self.s);
            let k2 = f(&(self.s + k1 * (h / 2.0)));
            let k3 = f(&(self.s + k2 * (h / 2.0)));
            let k4 = f(&(self.s + k3 * h));
            self.s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            for i in 0..3 {
                if self.s[i] > STOP_RAD {
                    self.s[i] = STOP_RAD;
                    if self.s[3 + i] > 0.0 {
                        self.s[3 + i] = 0.0;
                    }
                }
            }
        }
    }
}

/// Runs `app` on `plant` for up to `ticks` 1 ms ticks starting at `t0_us`,
/// stopping early when `stop` returns true. Returns the last outputs and
/// the time of the next tick.
pub fn run(
    app: &mut App,
    plant: &mut SimPlant,
    t0_us: u64,
    ticks: usize,
    mut stop: impl FnMut(&App, &Outputs, &SimPlant) -> bool,
) -> (Outputs, u64) {
    let mut t = t0_us;
    let mut last = app.tick(t, &plant.inputs());
    for _ in 0..ticks {
        plant.step(last.duty, 1e-3);
        t += 1000;
        last = app.tick(t, &plant.inputs());
        if stop(app, &last, plant) {
            break;
        }
    }
    (last, t + 1000)
}

pub fn lockstep_config() -> Config {
    let mut c = Config::default();
    c.require_heartbeat = false;
    c
}

/// A homed device (AssumeAtPower at the joint angles of `x_m`), Idle.
pub fn homed_at(x_m: [f32; 3]) -> (App, [f32; 3]) {
    let mut c = lockstep_config();
    let g = c.model.geometry;
    let q = delta_core::kinematics::inverse_kinematics(&g, &Vector3::from(x_m)).unwrap();
    let theta = [q.x, q.y, q.z];
    c.homing.mode = HomingMode::AssumeAtPower { theta_rad: theta };
    let mut app = App::new(c).unwrap();
    let out = app.tick(0, &Inputs::default());
    assert_eq!(out.state, delta_controller::StateId::Idle);
    (app, theta)
}
