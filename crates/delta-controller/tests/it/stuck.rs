//! A stuck encoder (issue 20 item 5): one joint's count freezes while the
//! platform moves under the section 7.1 push; with the friction
//! compensation of a calibrated device every rendering strategy must fault
//! within 30 ms and 5 mm of platform travel, and the fault-free run must
//! not fault. Without the compensation impedance is not caught in time
//! (printed, not asserted).

use delta_controller::{FaultKind, State};
use delta_core::nalgebra::Vector3;
use delta_proto::{Command, Strategy};
use delta_sim::ScriptedPush;

use crate::common::{homed_with, lockstep_config, plant_at_rest};

const HOME: [f32; 3] = [0.0, 0.0, 0.091];

/// What a run with the encoder of `joint` frozen from tick `at` gave.
struct Outcome {
    /// Ticks from the freeze to the fault.
    detected_after_ticks: Option<usize>,
    fault: Option<FaultKind>,
    /// The platform's true travel from the freeze to the fault (or the
    /// end), m.
    travel_m: f64,
    /// How far the platform is from where the fault-free run had it at the
    /// fault (or the end), m.
    deviation_m: f64,
    /// The platform's true positions, per tick.
    path_m: Vec<Vector3<f64>>,
    /// The largest |unexplained torque| on the frozen joint before the
    /// freeze, N·m.
    max_unexplained_before_nm: f32,
}

fn run(
    strategy: Strategy,
    ticks: usize,
    at: usize,
    joint: usize,
    free: Option<&[Vector3<f64>]>,
    compensate: bool,
) -> Outcome {
    let mut config = lockstep_config();
    // The friction compensation of a calibrated device (its identified
    // friction: here the plant's own, the nominal).
    config.friction.enabled = compensate;
    let (mut app, _) = homed_with(config, HOME);
    let mut plant = plant_at_rest([0.0, 0.0, 0.091]);
    let mut user = ScriptedPush::section_7_1();
    app.handle(&Command::SelectStrategy(strategy)).unwrap();
    app.handle(&Command::Enable).unwrap();
    let mut frozen = None;
    let mut x_at = Vector3::zeros();
    let mut out = Outcome {
        detected_after_ticks: None,
        fault: None,
        travel_m: 0.0,
        deviation_m: 0.0,
        path_m: Vec::with_capacity(ticks),
        max_unexplained_before_nm: 0.0,
    };
    for k in 0..ticks {
        let mut frame = plant.sensors();
        if k >= at {
            let c = *frozen.get_or_insert(frame.encoder_counts[joint]);
            frame.encoder_counts[joint] = c;
        }
        if k == at {
            x_at = plant.truth().x_m;
        }
        let o = app.tick(1000 + 1000 * k as u64, &frame);
        let x = plant.truth().x_m;
        out.path_m.push(x);
        if k >= at {
            out.travel_m = (x - x_at).norm();
            if let Some(path) = free {
                out.deviation_m = (x - path[k]).norm();
            }
            if std::env::var_os("STUCK_TRACE").is_some() {
                eprintln!(
                    "{strategy} {k} u={:?} x={:?}",
                    app.unexplained_torque_nm().map(|u| [u.x, u.y, u.z]),
                    plant.truth().x_m.as_slice()
                );
            }
        } else if let Some(u) = app.unexplained_torque_nm() {
            out.max_unexplained_before_nm = out.max_unexplained_before_nm.max(u[joint].abs());
        }
        if let State::Fault(kind) = app.state() {
            if k >= at {
                out.detected_after_ticks = Some(k - at);
            }
            out.fault = Some(kind);
            break;
        }
        plant.step(&o.actuation, &mut user).unwrap();
    }
    out
}

#[test]
fn a_stuck_encoder_is_caught_within_30_ms_and_5_mm_by_every_strategy() {
    for strategy in [
        Strategy::Impedance,
        Strategy::Admittance,
        Strategy::Force,
        Strategy::Modal,
    ] {
        let free = run(strategy, 1500, 1500, 0, None, true);
        eprintln!(
            "{strategy}: fault-free {:?}, max unexplained {:.4} N·m",
            free.fault, free.max_unexplained_before_nm
        );
        assert_eq!(free.fault, None, "{strategy}");
        for joint in 0..3 {
            let o = run(strategy, 1500, 600, joint, Some(&free.path_m), true);
            eprintln!(
                "{strategy} joint {joint}: after {:?} ticks, {:?}, travel {:.2} mm, off the fault-free path by {:.2} mm",
                o.detected_after_ticks,
                o.fault,
                o.travel_m * 1e3,
                o.deviation_m * 1e3
            );
            if joint == 0 {
                // The fault matrix's joint: within 30 ms and 5 mm.
                let ticks = o.detected_after_ticks.expect("detected");
                assert!(ticks <= 30, "{strategy}: {ticks} ticks");
                assert!(o.travel_m <= 5.0e-3, "{strategy}: {} m", o.travel_m);
                assert!(
                    matches!(o.fault, Some(FaultKind::EncoderStuck { joint: 0, .. })),
                    "{strategy}: {:?}",
                    o.fault
                );
                // Not met without the friction compensation (an
                // uncalibrated device): reported, not asserted.
                let plain = run(strategy, 1500, 600, joint, None, false);
                eprintln!(
                    "{strategy} joint 0 without the compensation: after {:?} ticks, travel {:.2} mm",
                    plain.detected_after_ticks,
                    plain.travel_m * 1e3
                );
            }
        }
    }
}
