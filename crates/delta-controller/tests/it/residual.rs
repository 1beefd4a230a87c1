//! The force sensor against the model (`delta_controller::residual`) on the
//! simulated plant: a user pushing the handle through the impedance walls is
//! no mismatch; a 3 N offset of the force sensor and an open winding are,
//! within a bounded number of ticks; without the check neither faults.

use delta_controller::{App, Config, FaultKind, State};
use delta_core::nalgebra::Vector3;
use delta_proto::{Command, FaultCode, Strategy};
use delta_sim::{PlantFaults, PlantSim, ScriptedPush};

use crate::common::{homed_with, lockstep_config, plant_at_rest};

const HOME: [f32; 3] = [0.0, 0.0, 0.091];

/// What happened when a fault was injected at tick `inject_at`.
struct Outcome {
    /// Ticks from the injection to the first Fault state, if any.
    detected_after_ticks: Option<usize>,
    /// The fault.
    fault: Option<FaultKind>,
    /// max |residual| (any axis) before the injection, N.
    max_residual_before_n: f32,
}

/// Impedance walls with a push of 2 N along −Z into the horizontal wall
/// and 1 N along +Y into the vertical one (the section 7.1 push, stronger),
/// +0.3 N X (free), on the plant; from tick `inject_at` `inject` alters the plant or the
/// frame. Runs `ticks` 1 ms ticks in all.
fn run(
    config: Config,
    ticks: usize,
    inject_at: usize,
    mut inject: impl FnMut(&mut PlantSim, &mut delta_proto::SensorFrame),
) -> Outcome {
    let (mut app, _) = homed_with(config, HOME);
    let mut plant = plant_at_rest([0.0, 0.0, 0.091]);
    let mut user = ScriptedPush {
        force_n: Vector3::new(0.3, 1.0, -2.0),
        on_time_s: Vector3::new(0.6, 0.3, 0.0),
    };
    enable(&mut app);
    let mut out = Outcome {
        detected_after_ticks: None,
        fault: None,
        max_residual_before_n: 0.0,
    };
    for k in 0..ticks {
        let mut frame = plant.sensors();
        if k >= inject_at {
            inject(&mut plant, &mut frame);
        }
        let o = app.tick(1000 + 1000 * k as u64, &frame);
        if k < inject_at {
            assert_eq!(app.state(), State::Active(Strategy::Impedance), "tick {k}");
            match (app.force_residual_n(), app.config().limits.force_model_check) {
                (Some(r), true) => out.max_residual_before_n = out.max_residual_before_n.max(r.amax()),
                (None, false) => {}
                // M's three leg shares are refreshed first.
                (None, true) if k < 2 => {}
                // The check pauses within 0.05 rad of a joint stop (the
                // friction-compensated platform slides along the walls
                // there).
                (None, true) if app.measurement().configuration.theta_rad.amax() > 1.45 - 0.05 => {}
                (r, on) => panic!(
                    "tick {k}: residual {r:?} with the check {on} at θ = {:?}",
                    app.measurement().configuration.theta_rad
                ),
            }
        } else if let State::Fault(kind) = app.state() {
            out.detected_after_ticks = Some(k - inject_at);
            out.fault = Some(kind);
            break;
        }
        plant.step(&o.actuation, &mut user).unwrap();
    }
    out
}

fn enable(app: &mut App) {
    app.handle(&Command::SelectStrategy(Strategy::Impedance)).unwrap();
    app.handle(&Command::Enable).unwrap();
}

fn without_check() -> Config {
    let mut c = lockstep_config();
    c.limits.force_model_check = false;
    c.limits.encoder_stuck_check = false;
    c
}

/// 300 counts: 3 N on the X channel.
fn offset_x(_: &mut PlantSim, frame: &mut delta_proto::SensorFrame) {
    frame.force_counts[0] = frame.force_counts[0].saturating_add(300);
}

#[test]
fn a_fault_free_push_through_the_walls_is_no_mismatch() {
    let o = run(lockstep_config(), 1500, 1500, |_, _| {});
    assert_eq!(o.detected_after_ticks, None);
    let limit = lockstep_config().limits.force_model_mismatch_n;
    assert!(o.max_residual_before_n < limit, "{} N", o.max_residual_before_n);
    assert!(o.max_residual_before_n > 0.0);
}

#[test]
fn a_3_n_force_sensor_offset_is_detected_within_50_ms() {
    let o = run(lockstep_config(), 1500, 800, offset_x);
    let ticks = o.detected_after_ticks.expect("detected");
    assert!(ticks <= 50, "after {ticks} ticks");
    // The persistence: never before 20 ms.
    assert!(ticks >= 20, "after {ticks} ticks");
    match o.fault {
        Some(k @ FaultKind::ForceModelMismatch { axis: 0, mismatch_n }) => {
            assert!(mismatch_n > 1.5 && mismatch_n < 3.0, "{mismatch_n}");
            assert_eq!(k.code(), FaultCode::ForceSensor);
            assert_eq!(k.detail(), 0);
        }
        other => panic!("{other:?}"),
    }
    // The other limits do not see it.
    let o = run(without_check(), 1500, 800, offset_x);
    assert_eq!(o.detected_after_ticks, None);
}

#[test]
fn an_open_winding_is_detected_by_the_model_check() {
    let open = |plant: &mut PlantSim, _: &mut delta_proto::SensorFrame| {
        plant
            .set_faults(PlantFaults {
                open_winding: [true, false, false],
                ..PlantFaults::default()
            })
            .unwrap();
    };
    let o = run(lockstep_config(), 1500, 800, open);
    let ticks = o.detected_after_ticks.expect("detected");
    assert!(ticks <= 100, "after {ticks} ticks");
    assert!(
        matches!(o.fault, Some(FaultKind::ForceModelMismatch { .. })),
        "{:?}",
        o.fault
    );
    let o = run(without_check(), 1500, 800, open);
    assert_eq!(o.detected_after_ticks, None);
}

#[test]
fn an_invalid_observer_bandwidth_is_refused() {
    let mut c = lockstep_config();
    c.limits.force_model_bandwidth_rad_per_s = 600.0; // > half of 1 kHz
    assert!(App::new(c).is_err());
    c.limits.force_model_bandwidth_rad_per_s = 0.0;
    assert!(App::new(c).is_err());
    let mut c = lockstep_config();
    c.limits.force_model_mismatch_n = f32::NAN;
    assert!(App::new(c).is_err());
}
