//! Friction compensation (`delta_controller::friction`, issue 20 item 4) on
//! a plant whose dry and viscous friction are three times the nominal:
//! with the compensation from the plant's friction, a 0.7 N hand in free
//! space moves the platform at least 80 % as far in 150 ms as on a
//! frictionless plant (impedance: 13.8 mm against 16.2 mm, 0.22 mm
//! uncompensated); hands off, from rest, the platform moves at most 1 mm
//! in 10 s and never faster than 2 mm/s (no drift, no limit cycle).

use delta_controller::{Config, FrictionCompensation};
use delta_core::motor::MotorParams;
use delta_core::nalgebra::Vector3;
use delta_proto::{Command, SensorFrame, Strategy};
use delta_sim::{PlantSim, SimConfig, Truth, User};

use crate::common::{homed_with, lockstep_config};

/// Free space, above the horizontal wall (z = 0.086 m) and away from the
/// vertical one (y = 0.01 m).
const START: [f32; 3] = [0.0, -0.02, 0.1];

/// A 0.7 N push along −Y for `push_s`, then nothing.
struct Push {
    push_s: f64,
    force_n: Vector3<f64>,
}

impl User for Push {
    fn force_n(&mut self, t_s: f64, _truth: &Truth) -> Vector3<f64> {
        if t_s < self.push_s {
            self.force_n
        } else {
            Vector3::zeros()
        }
    }
}

fn motor_times(k: f64) -> MotorParams<f64> {
    let mut m = MotorParams::<f64>::default();
    m.dry_friction_nm *= k;
    m.viscous_friction_nm_s_per_rad *= k;
    m
}

/// Hands off, the platform has come to rest after this long, s.
const SETTLE_S: f64 = 0.5;

/// What a run gave: the platform's travel during the push, m; its
/// position [`SETTLE_S`] after the hand let go and at the end; its largest
/// speed in between, m/s.
struct Travel {
    pushed_m: f64,
    rest_m: Vector3<f64>,
    end_m: Vector3<f64>,
    max_speed_at_rest_m_s: f64,
}

/// `strategy` on a plant with friction × `plant_friction`, the controller
/// compensating `compensation` (None: off); the hand pushes for `push_s`,
/// then lets go for `hands_off_s`.
fn run(
    strategy: Strategy,
    plant_friction: f64,
    compensation: Option<f64>,
    push_s: f64,
    hands_off_s: f64,
) -> Travel {
    let mut sim = SimConfig::default();
    sim.spec.motor = motor_times(plant_friction);
    let x0 = Vector3::new(START[0] as f64, START[1] as f64, START[2] as f64);
    let (mut plant, _) = PlantSim::at_rest(sim, &x0).unwrap();
    let mut config: Config = lockstep_config();
    config.friction = match compensation {
        Some(k) => FrictionCompensation {
            enabled: true,
            ..FrictionCompensation::of_motor(&motor_times(k).cast())
        },
        None => FrictionCompensation {
            enabled: false,
            ..config.friction
        },
    };
    let (mut app, _) = homed_with(config, START);
    app.handle(&Command::SelectStrategy(strategy)).unwrap();
    app.handle(&Command::Enable).unwrap();
    let mut user = Push {
        push_s,
        force_n: Vector3::new(0.0, -0.7, 0.0),
    };
    let ticks = ((push_s + hands_off_s) * 1000.0).round() as usize;
    let push_ticks = (push_s * 1000.0).round() as usize;
    let settle_ticks = push_ticks + (SETTLE_S * 1000.0) as usize;
    let mut released = x0;
    let mut rest = x0;
    let mut max_speed_at_rest = 0.0f64;
    let mut t = 1000u64;
    for k in 0..ticks {
        let frame: SensorFrame = plant.sensors();
        let o = app.tick(t, &frame);
        assert!(
            matches!(app.state(), delta_controller::State::Active(_)),
            "{strategy}: tick {k}: {:?}",
            app.state()
        );
        plant.step(&o.actuation, &mut user).unwrap();
        t += 1000;
        if k + 1 == push_ticks {
            released = plant.truth().x_m;
        }
        if k + 1 == settle_ticks {
            rest = plant.truth().x_m;
        }
        if k >= settle_ticks {
            max_speed_at_rest = max_speed_at_rest.max(plant.truth().x_dot_m_per_s.norm());
        }
    }
    Travel {
        pushed_m: (released - x0).norm(),
        rest_m: rest,
        end_m: plant.truth().x_m,
        max_speed_at_rest_m_s: max_speed_at_rest,
    }
}

#[test]
fn a_0_7_n_hand_moves_a_triple_friction_device_and_hands_off_it_stays() {
    for strategy in [
        Strategy::Impedance,
        Strategy::Admittance,
        Strategy::Force,
        Strategy::Modal,
    ] {
        let free = run(strategy, 0.0, Some(0.0), 0.15, 0.1);
        let stuck = run(strategy, 3.0, None, 0.15, 0.1);
        let comp = run(strategy, 3.0, Some(3.0), 0.15, SETTLE_S + 10.0);
        eprintln!(
            "{strategy}: 0.7 N for 150 ms: frictionless {:.2} mm, ×3 uncompensated {:.2} mm, ×3 compensated {:.2} mm; \
             hands off, from rest, 10 s: {:.4} mm, max speed {:.5} m/s",
            free.pushed_m * 1e3,
            stuck.pushed_m * 1e3,
            comp.pushed_m * 1e3,
            (comp.end_m - comp.rest_m).norm() * 1e3,
            comp.max_speed_at_rest_m_s
        );
        // Followed: at least 80 % of the frictionless device's travel
        // (impedance: 0.22 mm without the compensation).
        assert!(comp.pushed_m >= 0.8 * free.pushed_m, "{strategy}");
        if strategy == Strategy::Impedance {
            assert!(comp.pushed_m >= 20.0 * stuck.pushed_m, "{strategy}");
        }
        // No drift and no limit cycle at rest.
        assert!((comp.end_m - comp.rest_m).norm() <= 1.0e-3, "{strategy}");
        assert!(comp.max_speed_at_rest_m_s <= 2.0e-3, "{strategy}");
    }
}
