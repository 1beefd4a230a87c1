use crate::common::*;
use delta_controller::State;
use delta_proto::{Command, SensorFrame, StateId};

const DUTY_FULL_SCALE: i16 = 10_000;
use delta_core::control::Strategy;
use proptest::prelude::*;

fn strategy() -> impl proptest::strategy::Strategy<Value = Strategy> {
    prop::sample::select(vec![
        Strategy::Impedance,
        Strategy::Admittance,
        Strategy::Force,
        Strategy::ComputedTorque,
        Strategy::PdGravity,
    ])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random encoder and force readings (anything from small jitter to
    /// unassemblable angles) never panic; the device either keeps a bounded
    /// duty or faults with zero duty.
    #[test]
    fn random_inputs_never_panic(
        s in strategy(),
        seq in prop::collection::vec((prop::array::uniform3(-20_000i32..20_000), prop::array::uniform3(any::<i16>())), 1..40),
        wild in prop::array::uniform3(any::<i32>()),
    ) {
        let (mut app, _) = homed_at([0.0, 0.0, 0.091]);
        app.handle(&Command::SelectStrategy(s)).unwrap();
        app.handle(&Command::Enable).unwrap();
        let mut t = 1000u64;
        for (enc, force) in seq.iter().copied().chain(core::iter::once((wild, [0; 3]))) {
            let out = app.tick(t, &SensorFrame { encoder_counts: enc, force_counts: force });
            t += 1000;
            prop_assert!(out.actuation.duty.iter().all(|d| d.abs() <= DUTY_FULL_SCALE));
            prop_assert!(out.telemetry.voltage_v.iter().all(|v| v.is_finite()));
            if let State::Fault(_) = app.state() {
                prop_assert_eq!(out.actuation.duty, [0; 3]);
                prop_assert_eq!(out.telemetry.state, StateId::Fault);
            }
        }
    }

    /// Same in every state before homing (counts are relative there).
    #[test]
    fn random_inputs_while_homing_never_panic(
        seq in prop::collection::vec(prop::array::uniform3(any::<i32>()), 1..40),
    ) {
        let mut app = delta_controller::App::new(lockstep_config()).unwrap();
        for (k, enc) in seq.iter().enumerate() {
            let out = app.tick(k as u64 * 1000, &SensorFrame { encoder_counts: *enc, force_counts: [0; 3] });
            prop_assert!(out.actuation.duty.iter().all(|d| d.abs() <= DUTY_FULL_SCALE));
        }
    }
}

#[test]
fn unassemblable_angles_fault_with_zero_duty() {
    let (mut app, _) = homed_at([0.0, 0.0, 0.091]);
    app.handle(&Command::Enable).unwrap();
    // Joint 0 a third of a turn away (jump; the estimate cannot assemble it).
    let out = app.tick(
        1000,
        &SensorFrame {
            encoder_counts: [4300, 0, 0],
            force_counts: [0; 3],
        },
    );
    assert_eq!(out.telemetry.state, StateId::Fault);
    assert_eq!(out.actuation.duty, [0; 3]);
    assert!(
        matches!(
            app.state(),
            State::Fault(
                delta_controller::FaultKind::Estimation(_)
                    | delta_controller::FaultKind::SpeedLimit { .. }
                    | delta_controller::FaultKind::EncoderJump { joint: 0, .. }
            )
        ),
        "{:?}",
        app.state()
    );
}

#[test]
fn lockstep_runs_are_deterministic() {
    let go = || {
        let mut plant = plant_at_rest([0.01, -0.005, 0.1]);
        let mut app = delta_controller::App::new(lockstep_config()).unwrap();
        let mut trace = Vec::new();
        run(&mut app, &mut plant, 0, 600, |_, out, _| {
            trace.push(out.actuation.duty);
            false
        });
        trace
    };
    assert_eq!(go(), go());
}

#[test]
fn unassemblable_estimate_in_idle_faults_estimation() {
    // Allow any count step, so that the estimate, not the encoder check,
    // meets the impossible angle.
    let mut c = lockstep_config();
    c.limits.max_joint_acceleration_rad_per_s2 = 1.0e12;
    let (mut app, theta) = homed_with(c, [0.0, 0.0, 0.091]);
    let k = app.config().spec.rad_per_count();
    let g = app.config().model.geometry;
    // Find a count on joint 0 whose angles cannot be assembled.
    let counts = (1..6000)
        .map(|c| c * 4)
        .find(|&c| {
            let q = delta_core::nalgebra::Vector3::new(theta[0] + c as f32 * k, theta[1], theta[2]);
            delta_core::kinematics::forward_kinematics_roots(&g, &q).is_err()
        })
        .expect("some angle cannot be assembled");
    app.tick(1000, &SensorFrame::default());
    let out = app.tick(
        2000,
        &SensorFrame {
            encoder_counts: [counts, 0, 0],
            force_counts: [0; 3],
        },
    );
    assert_eq!(out.actuation.duty, [0; 3]);
    assert!(
        matches!(
            app.state(),
            State::Fault(delta_controller::FaultKind::Estimation(_))
        ),
        "{:?}",
        app.state()
    );
}
