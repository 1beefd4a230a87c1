use crate::common::*;
use delta_controller::{counts_to_rad, App, CommandError, Config, FaultKind, OverrunDetection, State};
use delta_core::control::Strategy;
use delta_core::nalgebra::Vector3;
use delta_proto::{Command, FaultCode, ParamId, SensorFrame, StateId};

const HOME: [f32; 3] = [0.0, 0.0, 0.091];

fn tick_n(app: &mut App, t_us: &mut u64, n: usize, inputs: &SensorFrame) -> delta_controller::Outputs {
    let mut out = app.tick(*t_us, inputs);
    for _ in 1..n {
        *t_us += 1000;
        out = app.tick(*t_us, inputs);
    }
    *t_us += 1000;
    out
}

#[test]
fn counts_to_angle_is_exact() {
    let c = Config::default();
    let k = c.spec.rad_per_count();
    assert_eq!(k, core::f32::consts::TAU / (2048.0 * 6.3));
    assert_eq!(counts_to_rad(777, 777, k, 1.45), 1.45);
    assert_eq!(counts_to_rad(777 + 1000, 777, k, 1.45), 1000.0 * k + 1.45);
    // One joint revolution is 2048 × 6.3 = 12902.4 counts.
    assert!((counts_to_rad(12902, 0, k, 0.0) - (core::f32::consts::TAU - 0.4 * k)).abs() < 1e-5);
    // A wrap of the 32-bit counter is a difference of 10 counts.
    assert_eq!(counts_to_rad(i32::MIN + 5, i32::MAX - 4, k, 0.0), 10.0 * k);
    assert_eq!(counts_to_rad(-3, 0, k, 0.5), 0.5 - 3.0 * k);
}

#[test]
fn duty_conversion_rounds_and_clamps() {
    let spec = Config::default().spec;
    assert_eq!(spec.voltage_to_duty(12.0), 10000);
    assert_eq!(spec.voltage_to_duty(-6.0), -5000);
    assert_eq!(spec.voltage_to_duty(0.0006), 1);
    assert_eq!(spec.voltage_to_duty(100.0), 10000);
    assert_eq!(spec.voltage_to_duty(-100.0), -10000);
    assert_eq!(spec.voltage_to_duty(f32::NAN), 0);
}

#[test]
fn state_transitions() {
    let mut app = App::new(lockstep_config()).unwrap();
    assert_eq!(app.state(), State::Boot);
    assert_eq!(
        app.handle(&Command::Enable),
        Err(CommandError::NotAllowed { state: StateId::Boot })
    );
    let mut t = 0;
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!(
        (out.telemetry.state, out.actuation.duty),
        (StateId::HomingSeek, [0; 3]),
        "the boot tick drives nothing"
    );
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert!(
        out.actuation.duty.iter().all(|&d| d > 0),
        "seek pushes towards the upper stop: {:?}",
        out.actuation.duty
    );
    assert!(app.handle(&Command::Enable).is_err());
    assert!(app.handle(&Command::Disable).is_err());

    let (mut app, _) = homed_at(HOME);
    assert_eq!(app.state(), State::Idle);
    assert!(app.is_homed());
    app.handle(&Command::SelectStrategy(Strategy::PdGravity)).unwrap();
    app.handle(&Command::Enable).unwrap();
    assert_eq!(app.state(), State::Active(Strategy::PdGravity));
    assert_eq!(
        app.handle(&Command::SelectStrategy(Strategy::Impedance)),
        Err(CommandError::NotAllowed {
            state: StateId::Active
        })
    );
    let mut t = 1000;
    let out = tick_n(&mut app, &mut t, 5, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);
    app.handle(&Command::Disable).unwrap();
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!((out.telemetry.state, out.actuation.duty), (StateId::Idle, [0; 3]));
    app.handle(&Command::SelectStrategy(Strategy::Impedance)).unwrap();
    app.handle(&Command::Enable).unwrap();
    assert_eq!(app.state(), State::Active(Strategy::Impedance));
    // Telemetry sequence numbers count ticks.
    let a = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    let b = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!(b.telemetry.seq, a.telemetry.seq + 1);
    assert_eq!(b.telemetry.state, StateId::Active);
}

#[test]
fn estop_zeroes_duty_and_clear_fault_returns_to_idle() {
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let mut t = 1000;
    let out = tick_n(&mut app, &mut t, 3, &SensorFrame::default());
    assert!(
        out.actuation.duty.iter().any(|&d| d != 0),
        "gravity holding duty expected"
    );
    app.handle(&Command::EmergencyStop).unwrap();
    assert_eq!(app.state(), State::Fault(FaultKind::EmergencyStop));
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!(out.actuation.duty, [0; 3]);
    assert_eq!(out.telemetry.state, StateId::Fault);
    assert_eq!(out.telemetry.fault_flags, FaultKind::EmergencyStop.code().flag());
    assert_eq!(out.telemetry.voltage_v, [0.0; 3]);
    // Stays latched.
    assert!(app.handle(&Command::Enable).is_err());
    let out = tick_n(&mut app, &mut t, 50, &SensorFrame::default());
    assert_eq!(
        (out.telemetry.state, out.actuation.duty),
        (StateId::Fault, [0; 3])
    );
    app.handle(&Command::ClearFault).unwrap();
    assert_eq!(app.state(), State::Idle);
    assert_eq!(app.fault_flags(), 0);
    app.handle(&Command::Enable).unwrap();
}

#[test]
fn clear_fault_before_homing_rehomes() {
    let mut app = App::new(lockstep_config()).unwrap();
    let mut t = 0;
    tick_n(&mut app, &mut t, 3, &SensorFrame::default());
    app.handle(&Command::EmergencyStop).unwrap();
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!(out.actuation.duty, [0; 3]);
    app.handle(&Command::ClearFault).unwrap();
    assert_eq!(app.state(), State::Boot);
    let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::HomingSeek);
}

#[test]
fn homing_seek_times_out_when_no_stall_is_found() {
    let mut c = lockstep_config();
    c.homing.seek_timeout_ms = 500;
    let mut app = App::new(c).unwrap();
    // An arm that keeps turning slowly (2 counts per tick ≈ 1 rad/s) never stalls.
    for k in 0..600u64 {
        let n = (2 * k) as i32;
        app.tick(
            k * 1000,
            &SensorFrame {
                encoder_counts: [n, n, n],
                force_counts: [0; 3],
            },
        );
    }
    assert_eq!(app.state(), State::Fault(FaultKind::HomingTimeout));
    assert!(!app.is_homed());
}

#[test]
fn watchdog_fires_only_when_required_and_active() {
    let mut c = lockstep_config();
    c.require_heartbeat = true;
    c.watchdog_timeout_ms = 200;
    let g = c.model.geometry;
    let q = delta_core::kinematics::inverse_kinematics(&g, &Vector3::from(HOME)).unwrap();
    c.homing.mode = delta_controller::HomingMode::AssumeAtPower { theta_rad: q.into() };
    let mut app = App::new(c).unwrap();
    let mut t = 0;
    // Idle for 1 s without heartbeats: no fault.
    let out = tick_n(&mut app, &mut t, 1000, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Idle);
    // Active with heartbeats every 100 ms: no fault.
    app.handle(&Command::Enable).unwrap();
    for _ in 0..10 {
        let out = tick_n(&mut app, &mut t, 100, &SensorFrame::default());
        assert_eq!(out.telemetry.state, StateId::Active);
        app.heartbeat();
    }
    // Heartbeats stop: fault after 200 ms, not before.
    let out = tick_n(&mut app, &mut t, 200, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);
    let out = tick_n(&mut app, &mut t, 2, &SensorFrame::default());
    assert_eq!(app.state(), State::Fault(FaultKind::LinkLost));
    assert_eq!(out.actuation.duty, [0; 3]);
    assert_eq!(out.telemetry.fault_flags, FaultKind::LinkLost.code().flag());

    // require_heartbeat = false (lockstep): never.
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let mut t = 1000;
    let out = tick_n(&mut app, &mut t, 2000, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);

    // Timeout 0 disables it at run time.
    let mut c = lockstep_config();
    c.require_heartbeat = true;
    c.homing.mode = delta_controller::HomingMode::AssumeAtPower { theta_rad: q.into() };
    let mut app = App::new(c).unwrap();
    app.handle(&Command::SetParameter {
        id: ParamId::WatchdogTimeoutMs,
        value: 0.0,
    })
    .unwrap();
    let mut t = 0;
    tick_n(&mut app, &mut t, 1, &SensorFrame::default());
    app.handle(&Command::Enable).unwrap();
    let out = tick_n(&mut app, &mut t, 1000, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);
}

/// A virtual-mass strategy is not enabled with the platform outside its
/// reference's workspace box (the box's stiff walls would throw the
/// reference, and the platform with it, at the box); impedance is.
#[test]
fn enable_is_refused_outside_the_reference_workspace() {
    let sagged = [0.0, 0.0, 0.05];
    // Homed by assumption, then one estimate with the referenced encoders.
    let at = |x_m| {
        let (mut app, _) = homed_at(x_m);
        app.tick(1000, &SensorFrame::default());
        app
    };
    for strategy in [Strategy::Admittance, Strategy::Force, Strategy::Modal] {
        let mut app = at(sagged);
        app.handle(&Command::SelectStrategy(strategy)).unwrap();
        let e = app.handle(&Command::Enable).unwrap_err();
        assert_eq!(e, CommandError::OutsideWorkspace, "{strategy}");
        assert_eq!(e.refusal(), delta_proto::Refusal::OutsideWorkspace);
        assert_eq!(app.state(), State::Idle);
        // At home it is enabled.
        let mut app = at(HOME);
        app.handle(&Command::SelectStrategy(strategy)).unwrap();
        app.handle(&Command::Enable).unwrap();
        assert_eq!(app.state(), State::Active(strategy));
    }
    let mut app = at(sagged);
    app.handle(&Command::Enable).unwrap();
    assert_eq!(app.state(), State::Active(Strategy::Impedance));
}

/// In the streaming modes the link timeout is the streaming one (50 ms by
/// default), in the other strategies the general one (200 ms).
#[test]
fn the_streaming_modes_have_the_tighter_link_timeout() {
    let start = |strategy: Strategy| {
        let mut c = lockstep_config();
        c.require_heartbeat = true;
        let q = delta_core::kinematics::inverse_kinematics(&c.model.geometry, &Vector3::from(HOME)).unwrap();
        c.homing.mode = delta_controller::HomingMode::AssumeAtPower { theta_rad: q.into() };
        assert_eq!(
            (c.watchdog_timeout_ms, c.streaming_watchdog_timeout_ms),
            (200, 50)
        );
        let mut app = App::new(c).unwrap();
        let mut t = 0;
        tick_n(&mut app, &mut t, 1, &SensorFrame::default());
        app.handle(&Command::SelectStrategy(strategy)).unwrap();
        app.handle(&Command::Enable).unwrap();
        app.heartbeat();
        (app, t)
    };
    for strategy in [Strategy::ForceCommand, Strategy::LocalModel] {
        let (mut app, mut t) = start(strategy);
        // The heartbeat is taken at the next tick; 50 ms after it: Active.
        let out = tick_n(&mut app, &mut t, 51, &SensorFrame::default());
        assert_eq!(out.telemetry.state, StateId::Active, "{strategy}");
        let out = tick_n(&mut app, &mut t, 1, &SensorFrame::default());
        assert_eq!(app.state(), State::Fault(FaultKind::LinkLost), "{strategy}");
        assert!(out.actuation.brake, "{strategy}");
    }
    // Impedance: still Active 100 ms after the last heartbeat.
    let (mut app, mut t) = start(Strategy::Impedance);
    let out = tick_n(&mut app, &mut t, 100, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);
    // The streaming timeout is a parameter (0 disables it).
    let (mut app, mut t) = start(Strategy::ForceCommand);
    app.handle(&Command::SetParameter {
        id: ParamId::StreamingWatchdogTimeoutMs,
        value: 0.0,
    })
    .unwrap();
    let out = tick_n(&mut app, &mut t, 500, &SensorFrame::default());
    assert_eq!(out.telemetry.state, StateId::Active);
}

#[test]
fn impedance_in_free_space_outputs_the_gravity_holding_duty() {
    let (mut app, theta) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let mut t = 1000;
    let out = tick_n(&mut app, &mut t, 10, &SensorFrame::default());
    let c = app.config();
    let g = c.model.gravity_torques(&Vector3::from(theta)).unwrap();
    let u = g / c.spec.motor.alpha_nm_per_v();
    let expected = [u.x, u.y, u.z].map(|v| Config::default().spec.voltage_to_duty(v));
    eprintln!(
        "gravity voltage {u}, duty {:?} (expected {expected:?})",
        out.actuation.duty
    );
    for i in 0..3 {
        assert!(
            (out.actuation.duty[i] - expected[i]).abs() <= 1,
            "{:?} vs {expected:?}",
            out.actuation.duty
        );
        // Gravity tilts the links outwards (θ increasing): holding needs U < 0.
        assert!(out.actuation.duty[i] < 0, "{:?}", out.actuation.duty);
        assert!((out.telemetry.voltage_v[i] - u[i]).abs() < 1e-3);
    }
    // x estimate at home.
    for i in 0..3 {
        assert!((out.telemetry.x_m[i] - HOME[i]).abs() < 1e-5);
    }
}

#[test]
fn speed_and_workspace_limits_fault() {
    // The joint speed limit alone (a generous platform velocity threshold).
    let mut c = lockstep_config();
    c.limits.max_platform_speed_m_per_s = 10.0;
    let (mut app, _) = homed_with(c, HOME);
    app.handle(&Command::Enable).unwrap();
    let mut t = 1000;
    // Joint 1 accelerating at 3 counts per tick², 1460 rad/s² (within the
    // acceleration an encoder step may imply): the filtered speed crosses
    // the 20 rad/s limit after a few tens of ticks.
    let mut fault = None;
    for k in 0..100 {
        let out = app.tick(
            t,
            &SensorFrame {
                encoder_counts: [0, 3 * k * (k + 1) / 2, 0],
                force_counts: [0; 3],
            },
        );
        t += 1000;
        if out.telemetry.state == StateId::Fault {
            assert_eq!(out.actuation.duty, [0; 3]);
            fault = Some(app.state());
            break;
        }
    }
    assert_eq!(fault, Some(State::Fault(FaultKind::SpeedLimit { joint: 1 })));

    // With the default 1 m/s velocity threshold the platform speed trips
    // first, and the device brakes.
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let mut braked = None;
    for k in 0..100 {
        let out = app.tick(
            1000 * (k + 1) as u64,
            &SensorFrame {
                encoder_counts: [0, 3 * k * (k + 1) / 2, 0],
                force_counts: [0; 3],
            },
        );
        if out.telemetry.state == StateId::Fault {
            braked = Some(out.actuation);
            break;
        }
    }
    assert_eq!(braked, Some(delta_proto::Actuation::BRAKE));
    assert!(
        matches!(app.state(), State::Fault(FaultKind::VelocityLimit { speed_m_per_s }) if speed_m_per_s > 1.0),
        "{:?}",
        app.state()
    );

    // The same speed reached in one step is an encoder jump: no motion
    // accelerates a joint to 49 rad/s within one tick.
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let out = app.tick(
        1000,
        &SensorFrame {
            encoder_counts: [0, 100, 0],
            force_counts: [0; 3],
        },
    );
    assert_eq!(out.telemetry.state, StateId::Fault);
    assert_eq!(
        app.state(),
        State::Fault(FaultKind::EncoderJump {
            joint: 1,
            counts: 100
        })
    );
    // The reference is lost: clearing the fault leads to Boot, not Idle,
    // and Enable is refused until the device has homed again.
    assert!(!app.is_homed());
    for now_us in [2000, 3000, 4000] {
        app.tick(
            now_us,
            &SensorFrame {
                encoder_counts: [0, 100, 0],
                force_counts: [0; 3],
            },
        );
    }
    app.handle(&Command::ClearFault).unwrap();
    assert_eq!(app.state(), State::Boot);
    assert!(app.handle(&Command::Enable).is_err());

    // The same step after a gap in the ticks (a host stall of 50 ms) is
    // motion over the gap, not a jump: estimation starts afresh.
    let (mut app, _) = homed_at(HOME);
    app.tick(1000, &SensorFrame::default());
    let out = app.tick(
        51_000,
        &SensorFrame {
            encoder_counts: [0, 100, 0],
            force_counts: [0; 3],
        },
    );
    assert_eq!(out.telemetry.state, StateId::Idle, "{:?}", app.state());
    assert_eq!(app.measurement().theta_dot_rad_per_s, Vector3::zeros());

    // Workspace: a tight radius makes home illegal.
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let mut c = *app.config();
    c.limits.workspace_radius_m = 0.05;
    let q: [f32; 3] = delta_core::kinematics::inverse_kinematics(&c.model.geometry, &Vector3::from(HOME))
        .unwrap()
        .into();
    c.homing.mode = delta_controller::HomingMode::AssumeAtPower { theta_rad: q };
    let mut app = App::new(c).unwrap();
    app.tick(0, &SensorFrame::default());
    app.handle(&Command::Enable).unwrap();
    let out = app.tick(1000, &SensorFrame::default());
    assert_eq!(app.state(), State::Fault(FaultKind::WorkspaceLimit));
    assert_eq!(out.actuation.duty, [0; 3]);
}

#[test]
fn overruns_are_counted_not_faulted() {
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    app.tick(1000, &SensorFrame::default());
    app.tick(2000, &SensorFrame::default());
    app.tick(3500, &SensorFrame::default()); // exactly 1.5 periods: not an overrun
    let out = app.tick(5100, &SensorFrame::default()); // 1.6 periods
    assert_eq!(out.telemetry.overruns, 1);
    assert_eq!(out.telemetry.state, StateId::Active);
}

#[test]
fn timestamp_overruns_in_a_row_fault() {
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let limit = app.config().limits.max_consecutive_overruns;
    let mut t = 1000;
    app.tick(t, &SensorFrame::default());
    for k in 1..=limit {
        t += 2000; // two periods: late
        let out = app.tick(t, &SensorFrame::default());
        assert_eq!(out.telemetry.overruns, k);
    }
    assert_eq!(app.state(), State::Fault(FaultKind::Overrun { in_a_row: limit }));
}

#[test]
fn reported_overruns_count_and_fault_in_a_row_not_timestamps() {
    let mut c = lockstep_config();
    c.overrun_detection = OverrunDetection::Reported;
    let (mut app, _) = homed_with(c, HOME);
    app.handle(&Command::Enable).unwrap();
    let limit = app.config().limits.max_consecutive_overruns;
    assert!(limit >= 2);
    let frame = SensorFrame::default();
    // Late timestamps alone count nothing here.
    let out = app.tick(50_000, &frame);
    assert_eq!((out.telemetry.overruns, app.state().id()), (0, StateId::Active));
    // One short of the limit, then an on-time tick ends the run.
    let mut t = 50_000;
    for k in 1..limit {
        app.count_overrun();
        assert_eq!(app.overruns(), k);
        t += 1000;
        assert_eq!(app.tick(t, &frame).telemetry.state, StateId::Active);
    }
    t += 1000;
    app.tick(t, &frame);
    assert_eq!(app.state().id(), StateId::Active);
    // `limit` reported in a row: the fault, with the brake.
    for _ in 0..limit {
        app.count_overrun();
        t += 1000;
        app.tick(t, &frame);
    }
    assert_eq!(app.state(), State::Fault(FaultKind::Overrun { in_a_row: limit }));
    assert_eq!(app.overruns(), 2 * limit - 1);
    t += 1000;
    let out = app.tick(t, &frame);
    assert_eq!(out.actuation, delta_proto::Actuation::BRAKE);
    assert_eq!(out.telemetry.overruns, 2 * limit - 1);
    // On time again: the cause is gone and the fault clears.
    app.handle(&Command::ClearFault).unwrap();
    assert_eq!(app.state(), State::Idle);
}

#[test]
fn a_board_condition_faults_and_holds_the_clear_fault() {
    let (mut app, _) = homed_at(HOME);
    app.handle(&Command::Enable).unwrap();
    let frame = SensorFrame::default();
    app.tick(1000, &frame);
    app.report_condition(FaultKind::ForceSensorStale);
    app.report_condition(FaultKind::EmergencyStop); // the first one counts
    let out = app.tick(2000, &frame);
    assert_eq!(app.state(), State::Fault(FaultKind::ForceSensorStale));
    assert_eq!(out.actuation, delta_proto::Actuation::BRAKE);
    assert_eq!(out.telemetry.fault_flags, FaultCode::ForceSensor.flag());
    // Still reported: ClearFault is refused with the cause.
    app.report_condition(FaultKind::ForceSensorStale);
    app.tick(3000, &frame);
    assert_eq!(
        app.handle(&Command::ClearFault),
        Err(CommandError::CausePersists(FaultKind::ForceSensorStale))
    );
    // No longer reported: cleared, Idle.
    app.tick(4000, &frame);
    app.handle(&Command::ClearFault).unwrap();
    assert_eq!(app.state(), State::Idle);
    // A reported break (board E-stop) raises an emergency stop.
    app.report_condition(FaultKind::EmergencyStop);
    app.tick(5000, &frame);
    assert_eq!(app.state(), State::Fault(FaultKind::EmergencyStop));
}

#[test]
fn parameters_are_validated_and_applied() {
    let (mut app, _) = homed_at(HOME);
    assert_eq!(
        app.handle(&Command::SetParameter {
            id: ParamId::VoltageLimitV,
            value: f32::NAN
        }),
        Err(CommandError::InvalidValue(ParamId::VoltageLimitV))
    );
    assert!(app
        .handle(&Command::SetParameter {
            id: ParamId::VoltageLimitV,
            value: 13.0
        })
        .is_err());
    assert!(app
        .handle(&Command::SetParameter {
            id: ParamId::VirtualMassKg,
            value: -1.0
        })
        .is_err());
    assert!(app
        .handle(&Command::SetParameter {
            id: ParamId::WallStiffnessPerM,
            value: -1.0
        })
        .is_err());
    app.handle(&Command::SetParameter {
        id: ParamId::WallStiffnessPerM,
        value: 5.0e4,
    })
    .unwrap();
    assert_eq!(app.control_params().impedance.walls.stiffness_per_m, 5.0e4);
    assert_eq!(ParamId::try_from(14), Ok(ParamId::HomingVoltageV));
    assert_eq!(ParamId::try_from(16), Ok(ParamId::ForceCommandMaxAgeMs));
    assert_eq!(ParamId::try_from(17), Ok(ParamId::VelocityThresholdMPerS));
    assert_eq!(ParamId::try_from(18), Ok(ParamId::StreamingWatchdogTimeoutMs));
    assert_eq!(ParamId::try_from(19), Err(19));
    assert!(app
        .handle(&Command::SetParameter {
            id: ParamId::VelocityThresholdMPerS,
            value: 5.0
        })
        .is_err());
    app.handle(&Command::SetParameter {
        id: ParamId::VelocityThresholdMPerS,
        value: 0.5,
    })
    .unwrap();
    assert_eq!(app.config().limits.max_platform_speed_m_per_s, 0.5);
    for bad in [0.5, 1001.0, f32::NAN] {
        assert!(app
            .handle(&Command::SetParameter {
                id: ParamId::ForceCommandMaxAgeMs,
                value: bad
            })
            .is_err());
    }
    app.handle(&Command::SetParameter {
        id: ParamId::ForceCommandMaxAgeMs,
        value: 25.0,
    })
    .unwrap();
    assert_eq!(app.config().force_command.max_age_ms, 25.0);
    // A 0.1 V limit clamps the gravity holding voltage.
    app.handle(&Command::SetParameter {
        id: ParamId::VoltageLimitV,
        value: 0.1,
    })
    .unwrap();
    app.handle(&Command::Enable).unwrap();
    let out = app.tick(1000, &SensorFrame::default());
    assert!(out.telemetry.voltage_v.iter().all(|v| v.abs() <= 0.1 + 1e-6));
    assert!(out.actuation.duty.iter().all(|d| d.abs() <= 84));
    // Gravity compensation off: the impedance law in free space outputs 0 V.
    app.handle(&Command::SetParameter {
        id: ParamId::GravityCompensation,
        value: 0.0,
    })
    .unwrap();
    let out = app.tick(2000, &SensorFrame::default());
    assert_eq!(out.actuation.duty, [0; 3]);
}

#[test]
fn invalid_config_is_rejected() {
    let mut c = Config::default();
    c.spec.force_n_per_count = f32::NAN;
    assert!(App::new(c).is_err());
    let mut c = Config::default();
    c.limits.max_voltage_v = 24.0;
    assert!(App::new(c).is_err());
    let mut c = Config::default();
    c.tick_rate_hz = 0.0;
    assert!(App::new(c).is_err());
}
