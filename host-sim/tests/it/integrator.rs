//! The plant simulator's integration step (`delta_sim::plant_sim`, module
//! documentation): the default step against a fine-step reference.
//!
//! * Open loop: the drive of a closed-loop run (walls scenario of section
//!   7.1, impedance, from power-up through homing and 1.5 s) is replayed
//!   with the scenario's user at several steps; the trajectory of the
//!   default step stays within the encoder quantum of the reference's.
//! * Closed loop: the impedance run's metrics do not move; the
//!   force-driven strategies (admittance, force) are chaotic at the
//!   contacts (their penetrations change by more with the noise seed than
//!   with the step), which is printed for the record.
//!
//! Nothing here is timed: the CPU times printed are for the convergence
//! table only.

use delta_controller::session::pil_config;
use delta_controller::App;
use delta_link::InProcess;
use delta_proto::{Actuation, Command, StateId, Strategy};
use delta_sim::{FromActivation, PlantSim, ScriptedPush, SimConfig, Truth, DEFAULT_MAX_STEP_S};
use host_sim::cpu_time::{Clock, CpuTimer};
use host_sim::params::Params;
use host_sim::run::{device_config, sim_config, simulate, RunSpec};

/// Reference step, s.
const FINE_STEP_S: f64 = 2.5e-6;

fn power_up(max_step_s: f64) -> PlantSim {
    let cfg = SimConfig {
        max_step_s,
        ..SimConfig::default()
    };
    PlantSim::power_up(cfg).unwrap()
}

/// The drive of a closed-loop impedance run at the default step and the
/// activation time.
fn closed_loop_drive() -> (Vec<Actuation>, f64) {
    let mut app = App::new(pil_config()).unwrap();
    let period_us = app.config().period_us();
    let period_s = period_us as f64 * 1e-6;
    // 1.5 s of the recorded run after activation.
    let active_ticks = (1.5 / period_s).round() as u64;
    let mut sim = power_up(DEFAULT_MAX_STEP_S);
    let mut user = FromActivation::new(ScriptedPush::section_7_1());
    let mut drive = Vec::new();
    let mut enabled = None;
    // Nothing moves until the host asks: home.
    app.handle(&Command::Home).unwrap();
    for k in 0..20_000u64 {
        let out = app.tick(k * period_us, &sim.sensors());
        if enabled.is_none() && out.telemetry.state == StateId::Idle {
            app.handle(&Command::SelectStrategy(Strategy::Impedance)).unwrap();
            app.handle(&Command::Enable).unwrap();
            enabled = Some(k + 1);
            user.t0_s = (k + 1) as f64 * period_s;
        }
        sim.step(&out.actuation, &mut user).unwrap();
        drive.push(out.actuation);
        if enabled.is_some_and(|e| k >= e + active_ticks) {
            break;
        }
    }
    assert!(enabled.is_some(), "homing finished");
    (drive, user.t0_s)
}

/// The truth after every period of `drive` replayed at `max_step_s`, and
/// the CPU seconds it took.
fn replay(drive: &[Actuation], t0_s: f64, max_step_s: f64) -> (Vec<Truth>, f64) {
    let mut sim = power_up(max_step_s);
    let mut user = FromActivation {
        t0_s,
        ..FromActivation::new(ScriptedPush::section_7_1())
    };
    let cpu = CpuTimer::start(Clock::Thread);
    let truth = drive
        .iter()
        .map(|a| {
            sim.step(a, &mut user).unwrap();
            sim.truth()
        })
        .collect();
    let secs = cpu.elapsed_s().unwrap_or(f64::NAN);
    (truth, secs)
}

#[test]
fn default_step_stays_within_the_encoder_quantum_of_a_fine_reference() {
    let quantum_rad = delta_proto::DeviceSpec::<f64>::default().rad_per_count();
    let (drive, t0) = closed_loop_drive();
    let (reference, ref_cpu) = replay(&drive, t0, FINE_STEP_S);
    println!(
        "open-loop replay of the impedance walls run ({} periods), reference h = {:.1} µs ({ref_cpu:.2} s CPU)",
        drive.len(),
        FINE_STEP_S * 1e6
    );
    println!(
        "| h | sub-steps at 1 kHz | max |Δθ| | in encoder counts | max |Δx| | max |ΔF_sensor| | CPU s |"
    );
    let mut at_default = None;
    for step in [20e-6, 50e-6, 100e-6, 250e-6, 500e-6, 1e-3] {
        let (got, cpu) = replay(&drive, t0, step);
        let (mut dth, mut dx, mut df) = (0.0f64, 0.0f64, 0.0f64);
        for (a, b) in reference.iter().zip(&got) {
            dth = dth.max((a.theta_rad - b.theta_rad).amax());
            dx = dx.max((a.x_m - b.x_m).amax());
            df = df.max((a.measured_force_n - b.measured_force_n).amax());
        }
        println!(
            "| {:.0} µs | {} | {dth:.2e} rad | {:.3} | {dx:.2e} m | {df:.2e} N | {cpu:.3} |",
            step * 1e6,
            (1e-3 / step).round(),
            dth / quantum_rad
        );
        if step == DEFAULT_MAX_STEP_S {
            at_default = Some((dth, dx, df));
        }
    }
    let (dth, dx, df) = at_default.expect("the default step is in the table");
    // Within the encoder quantum (a twentieth of it, measured), and the
    // force reading within one count of the 0.01 N ADC.
    assert!(dth < quantum_rad, "{dth} rad vs quantum {quantum_rad}");
    assert!(dx < 1e-5, "{dx}");
    assert!(df < 0.01, "{df}");
}

#[test]
fn closed_loop_metrics_against_the_fine_step() {
    let params = Params::default();
    let run = |strategy: Strategy, max_step_s: f64, seed: u64| {
        let spec = RunSpec {
            seed,
            ..RunSpec::walls(strategy, 1.5, std::env::temp_dir())
        };
        let mut link = InProcess::new(device_config(&params, 1000.0)).unwrap();
        let cfg = SimConfig {
            max_step_s,
            ..sim_config(&params, 1000.0, seed)
        };
        simulate(&spec, &params, &mut link, cfg, None).unwrap().summary
    };
    let fine = 20e-6;
    let show = |tag: &str, m: &host_sim::record::Summary| {
        println!(
            "{:<11} {tag:<22} contact {:?} / {:?} s, penetration {:.3} / {:.3} mm, max |U| {:.2} V, saturated {:.1} %",
            m.strategy,
            m.contact_horizontal_s,
            m.contact_vertical_s,
            m.max_penetration_horizontal_m * 1e3,
            m.max_penetration_vertical_m * 1e3,
            m.max_abs_voltage_v,
            m.saturated_time_fraction * 100.0
        );
    };
    // Impedance: the metrics of the default step equal the fine step's.
    let (a, b) = (
        run(Strategy::Impedance, DEFAULT_MAX_STEP_S, 0),
        run(Strategy::Impedance, fine, 0),
    );
    show("h = 0.5 ms", &a);
    show("h = 20 µs", &b);
    let ms = |t: Option<f64>| t.map(|v| (v * 1e3).round());
    assert_eq!(ms(a.contact_horizontal_s), ms(b.contact_horizontal_s));
    assert!((a.contact_vertical_s.unwrap() - b.contact_vertical_s.unwrap()).abs() <= 1.5e-3);
    for (p, q) in [
        (a.max_penetration_horizontal_m, b.max_penetration_horizontal_m),
        (a.max_penetration_vertical_m, b.max_penetration_vertical_m),
    ] {
        assert!((p - q).abs() <= 0.02 * q, "{p} vs {q}");
    }
    assert!((a.max_abs_voltage_v - b.max_abs_voltage_v).abs() < 0.05);
    // The force-driven strategies: step against seed, for the record.
    for strategy in [Strategy::Admittance, Strategy::Force] {
        show("h = 0.5 ms, seed 0", &run(strategy, DEFAULT_MAX_STEP_S, 0));
        for seed in 0..3 {
            show(&format!("h = 20 µs, seed {seed}"), &run(strategy, fine, seed));
        }
    }
}
