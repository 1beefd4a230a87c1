//! The complete control tick of every strategy on the host, with realistic
//! inputs: the sensor frames (and estimates) of a closed-loop run of the
//! walls scenario of section 7.1 (plant + controller, after homing: free
//! motion, the horizontal wall from 0.04-0.14 s, both walls from
//! 0.55-0.85 s), 1000 ticks per strategy, replayed in order.
//!
//! * `app tick f32 <strategy>`: `delta_controller::App::tick` itself, the
//!   firmware's code (encoder decoding, filtered rates, forward kinematics,
//!   the configuration, the law with gravity compensation, limits, duty,
//!   telemetry). The App is restored from its state at activation whenever
//!   the recording is exhausted (outside the timed region).
//! * `core tick f32|f64 <strategy>`: the generic part in both precisions:
//!   the tick's `Configuration` from θ (FK nearest the previous estimate,
//!   Jacobian, sines once), the measurement, the law with its output stage.
//!
//! Results log (host x86_64, `cargo bench -p delta-benches --bench tick --
//! --warm-up-time 1 --measurement-time 3`, criterion medians, on the shared
//! 2-core machine with other builds running; target: ≤ 1 µs median):
//! - 2026-12-16, load average ≈ 4 (another session's tests on both cores),
//!   per tick, criterion wall median / CPU-time median (31 replays), ns:
//!
//!   | strategy        | app tick f32 | core tick f32 | core tick f64 |
//!   |-----------------|--------------|---------------|---------------|
//!   | impedance       | 464 / 330    | 375 / 228     | 343 / 228     |
//!   | admittance      | 547 / 361    | 364 / 259     | 392 / 263     |
//!   | force           | 471 / 331    | 354 / 229     | 316 / 229     |
//!   | modal           | 799 / 556    | 669 / 451     | 731 / 493     |
//!   | computed-torque | 802 / 610    | 509 / 500     | 491 / 487     |
//!   | pd-gravity      | 690 / 456    | 538 / 349     | 513 / 335     |
//!
//!   `Configuration::near` f32 alone: 190 ns CPU. Target met for every
//!   strategy in both precisions, in wall and CPU time (worst: computed
//!   torque's app tick, 0.80 µs wall, 0.61 µs CPU); before issue 10 the
//!   impedance tick took about 1.7 µs. The wall medians carry the load: an
//!   earlier run at load ≈ 2 gave criterion estimates within 4 % of the CPU
//!   medians (impedance app tick 337 ns, core f32 233 ns, core f64 223 ns).
//!   The bench now iterates over the laws only (`Strategy::is_implemented`):
//!   `Strategy::ALL` gained the streaming modes force-command and
//!   local-model, which have no `AnyController`, and the bench panicked
//!   with `Unsupported(ForceCommand)`.

use std::time::{Duration, Instant};

use common::{cpu_line, cpu_median_ns};
use criterion::{black_box, criterion_group, Criterion};
use delta_controller::session::pil_config;
use delta_controller::App;
use delta_core::configuration::Configuration;
use delta_core::control::{AnyController, ControlParams, Controller, Measurement, Strategy};
use delta_core::dynamics::DeltaModel;
use delta_core::motor::MotorParams;
use delta_core::nalgebra::Vector3;
use delta_core::Real;
use delta_proto::{Command, SensorFrame, StateId};
use delta_sim::{FromActivation, PlantSim, ScriptedPush, SimConfig};

mod common;

/// Active ticks recorded per strategy.
const TICKS: usize = 1000;

/// One recorded estimate (f32, as the App computed it).
#[derive(Clone, Copy)]
struct Estimate {
    theta: Vector3<f32>,
    theta_dot: Vector3<f32>,
    x_ddot: Vector3<f32>,
    force: Vector3<f32>,
}

struct Recording {
    /// The App at its first Active tick.
    app: App,
    /// The `now_us` of that tick.
    t0_us: u64,
    frames: Vec<SensorFrame>,
    estimates: Vec<Estimate>,
}

/// A closed-loop run of the walls scenario with `strategy`, from power-up;
/// records `TICKS` active ticks (fewer if the device leaves Active).
fn record(strategy: Strategy) -> Recording {
    let cfg = SimConfig::default();
    let stop = cfg.spec.upper_stop_rad;
    let theta = Vector3::new(stop, stop, stop);
    let x = delta_core::kinematics::forward_kinematics(&cfg.model.geometry, &theta).expect("stop pose");
    let z = Vector3::zeros();
    let mut sim = PlantSim::new(cfg, delta_core::plant::join([&theta, &z, &x, &z])).expect("simulator");
    let mut app = App::new(pil_config()).expect("config");
    let mut user = FromActivation::new(ScriptedPush::section_7_1());
    let mut start: Option<(App, u64)> = None;
    let (mut frames, mut estimates) = (Vec::new(), Vec::new());
    // Nothing moves until the host asks: home.
    app.handle(&Command::Home).expect("home");
    for k in 0..20_000u64 {
        let now = k * 1000;
        let frame = sim.sensors();
        if start.is_some() {
            frames.push(frame);
        }
        let out = app.tick(now, &frame);
        if start.is_some() {
            if out.telemetry.state != StateId::Active || frames.len() == TICKS {
                break;
            }
            let m = app.measurement();
            estimates.push(Estimate {
                theta: m.configuration.theta_rad,
                theta_dot: m.theta_dot_rad_per_s,
                x_ddot: m.x_ddot_m_per_s2,
                force: m.force_n,
            });
        }
        if start.is_none() && out.telemetry.state == StateId::Idle {
            app.handle(&Command::SelectStrategy(strategy)).expect("select");
            app.handle(&Command::Enable).expect("enable");
            start = Some((app.clone(), now + 1000));
            user.t0_s = (k + 1) as f64 * 1e-3;
        }
        sim.step(&out.actuation, &mut user).expect("plant");
    }
    let (app0, t0_us) = start.expect("homing finished");
    frames.truncate(estimates.len());
    Recording {
        app: app0,
        t0_us,
        frames,
        estimates,
    }
}

fn app_tick(c: &mut Criterion, strategy: Strategy, rec: &Recording) {
    c.bench_function(&format!("app tick f32 {}", strategy.name()), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0u64;
            while done < iters {
                let mut app = rec.app.clone();
                let n = (rec.frames.len() as u64).min(iters - done) as usize;
                let t = Instant::now();
                for (k, f) in rec.frames[..n].iter().enumerate() {
                    black_box(app.tick(rec.t0_us + k as u64 * 1000, black_box(f)));
                }
                total += t.elapsed();
                done += n as u64;
            }
            total
        })
    });
}

/// The core-tick inputs of a recording in precision `T`, and its law.
fn core_setup<T: Real>(strategy: Strategy, rec: &Recording) -> (Vec<[Vector3<T>; 4]>, AnyController<T>) {
    let cast = |v: &Vector3<f32>| v.map(|x| delta_core::real::<T>(f64::from(x)));
    let inputs = rec
        .estimates
        .iter()
        .map(|e| {
            [
                cast(&e.theta),
                cast(&e.theta_dot),
                cast(&e.x_ddot),
                cast(&e.force),
            ]
        })
        .collect();
    let model: DeltaModel<T> = DeltaModel::default();
    let params: ControlParams<T> = ControlParams::default();
    let controller =
        AnyController::new(strategy, &params, model, MotorParams::default()).expect("controller");
    (inputs, controller)
}

/// Runs the core tick over `inputs` in order (a fresh law, as at activation).
fn core_pass<T: Real>(inputs: &[[Vector3<T>; 4]], controller: &AnyController<T>) {
    let g = DeltaModel::<T>::default().geometry;
    let dt = delta_core::real::<T>(1e-3);
    let mut law = *controller;
    let mut previous: Option<Vector3<T>> = None;
    for [theta, theta_dot, x_ddot, force] in inputs {
        let Ok(cfg) = Configuration::near(&g, black_box(theta), previous.as_ref()) else {
            continue;
        };
        previous = Some(cfg.x_m);
        let m = Measurement {
            configuration: cfg,
            theta_dot_rad_per_s: *theta_dot,
            x_dot_m_per_s: cfg.platform_velocity(theta_dot),
            x_ddot_m_per_s2: *x_ddot,
            force_n: *force,
        };
        let _ = black_box(law.step(&m, dt));
    }
}

fn core_tick<T: Real>(c: &mut Criterion, strategy: Strategy, rec: &Recording, name: &str) {
    let (inputs, controller) = core_setup::<T>(strategy, rec);
    c.bench_function(&format!("core tick {name} {}", strategy.name()), |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0u64;
            while done < iters {
                let n = (inputs.len() as u64).min(iters - done) as usize;
                let t = Instant::now();
                core_pass(&inputs[..n], &controller);
                total += t.elapsed();
                done += n as u64;
            }
            total
        })
    });
}

/// The strategies with a law of their own (`AnyController`); the streaming
/// application modes (force command, local model) render the host's input.
fn laws() -> impl Iterator<Item = Strategy> {
    Strategy::ALL.into_iter().filter(|s| s.is_implemented())
}

fn ticks(c: &mut Criterion) {
    for strategy in laws() {
        let rec = record(strategy);
        eprintln!(
            "{}: {} active ticks recorded from the walls scenario",
            strategy.name(),
            rec.frames.len()
        );
        app_tick(c, strategy, &rec);
        core_tick::<f32>(c, strategy, &rec, "f32");
        core_tick::<f64>(c, strategy, &rec, "f64");
    }
}

/// The ticks in CPU time of the benchmark thread, per strategy.
fn cpu_time_table() {
    println!("per tick, ns (31 replays of the recorded walls run):");
    println!(
        "  {:<16} {:>12} {:>14} {:>14}",
        "strategy", "app tick f32", "core tick f32", "core tick f64"
    );
    for strategy in laws() {
        let rec = record(strategy);
        let n = rec.frames.len();
        let app = cpu_median_ns(n, || {
            let mut app = rec.app.clone();
            for (k, f) in rec.frames.iter().enumerate() {
                black_box(app.tick(rec.t0_us + k as u64 * 1000, black_box(f)));
            }
        });
        let (i32_, c32) = core_setup::<f32>(strategy, &rec);
        let (i64_, c64) = core_setup::<f64>(strategy, &rec);
        let f32_ = cpu_median_ns(i32_.len(), || core_pass(&i32_, &c32));
        let f64_ = cpu_median_ns(i64_.len(), || core_pass(&i64_, &c64));
        println!("  {:<16} {app:>12.0} {f32_:>14.0} {f64_:>14.0}", strategy.name());
    }
    // The kinematic part alone (FK nearest the last estimate, J, sines).
    let rec = record(Strategy::Impedance);
    let theta = rec.estimates[rec.estimates.len() / 2].theta;
    let g = DeltaModel::<f32>::default().geometry;
    let cfg = Configuration::of(&g, &theta).expect("configuration");
    cpu_line(
        "Configuration::near f32 (the estimator's kinematics)",
        20_000,
        || {
            let _ = black_box(Configuration::near(&g, black_box(&theta), Some(&cfg.x_m)));
        },
    );
}

criterion_group!(benches, ticks);

fn main() {
    common::run(benches, cpu_time_table);
}
