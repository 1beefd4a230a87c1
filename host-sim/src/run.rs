//! `host-sim run` and the main job: the simulated device (plant on the host,
//! controller in-process or over a link) through a scenario, recorded as
//! `samples.csv`, `summary.json` and PNG plots.
//!
//! A run has two phases, like the real device:
//! 1. power-up: the arms rest on their upper mechanical stops, the encoders
//!    read 0; the controller homes (drives to the stops, references the
//!    encoders, moves to the home position X = Y = 0, Z = 0.091 m) and goes
//!    Idle. Nobody touches the handle. Not recorded.
//! 2. the scenario: at the first Idle tick the host selects the strategy and
//!    enables it; that tick is t = 0 s. The user starts acting then. Each
//!    recorded sample k holds the plant's true state at t_k, what the
//!    controller computed from the sensors at t_k, the voltage applied over
//!    [t_k, t_k+1) and the user's force over that period.

use std::fmt::Write as _;
use std::io::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use delta_controller::Config as DeviceConfig;
use delta_core::control::Strategy;
use delta_core::nalgebra::Vector3;
use delta_core::plant::join;
use delta_proto::{Command, StateId};
use delta_sim::{CircleWithStrokes, PlantSim, ScriptedPush, SimConfig, Truth, User};

use crate::error::{HostError, Result};
use crate::link::{DeviceLink, InProcess, LinkSpec};
use crate::params::Params;
use crate::record::{self, ReferenceWorkspace, RunContext, Sample, Summary, Walls};

/// The scenarios (`--scenario`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scenario {
    /// Section 7.1's user: −0.7 N along Z, +0.5 N along Y from 0.5 s, +0.3 N
    /// along X from 1.0 s, against the two walls.
    Walls,
    /// Section 9.1's hand: circles in XY with Z strokes through the wall.
    Circle,
}

impl Scenario {
    /// The name `--scenario` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Walls => "walls",
            Self::Circle => "circle",
        }
    }

    /// The scenario's user (acting from t = 0).
    pub fn user(self) -> Result<Box<dyn User>> {
        Ok(match self {
            Self::Walls => Box::new(ScriptedPush::section_7_1()),
            Self::Circle => Box::new(CircleWithStrokes::default().hand()?),
        })
    }
}

/// The four strategies of the dissertation that the main job compares.
pub const MAIN_JOB_STRATEGIES: [Strategy; 4] = [
    Strategy::Impedance,
    Strategy::Admittance,
    Strategy::Force,
    Strategy::Modal,
];

/// How to run one simulation.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Control law.
    pub strategy: Strategy,
    /// Scenario.
    pub scenario: Scenario,
    /// Recorded duration after activation, s.
    pub duration_s: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Show progress on stderr.
    pub progress: bool,
}

/// The controller configuration for a simulated device with these parameters.
/// The watchdog needs host heartbeats, which a lockstep run does not send, so
/// it is off (`require_heartbeat = false`); the hardware default keeps it on.
pub fn device_config(params: &Params, rate_hz: f64) -> DeviceConfig {
    let config = DeviceConfig::from_spec(params.device_spec().cast(), params.model().cast(), params.control);
    DeviceConfig {
        tick_rate_hz: rate_hz as f32,
        require_heartbeat: false,
        ..config
    }
}

/// The simulator configuration for these parameters: the same device spec
/// as [`device_config`]'s.
pub fn sim_config(params: &Params, rate_hz: f64, seed: u64) -> SimConfig {
    SimConfig {
        control_rate_hz: rate_hz,
        seed,
        ..SimConfig::from_spec(params.device_spec(), params.model(), params.sensor)
    }
}

/// The plant at power-up: at rest with every arm on its upper stop.
pub fn power_up_sim(cfg: SimConfig) -> Result<PlantSim> {
    let stop = cfg.spec.upper_stop_rad;
    let theta = Vector3::new(stop, stop, stop);
    let x = delta_core::kinematics::forward_kinematics(&cfg.model.geometry, &theta)?;
    let z = Vector3::zeros();
    Ok(PlantSim::new(cfg, join([&theta, &z, &x, &z]))?)
}

/// The scenario's user, acting from the activation time `t0_s` on.
struct FromActivation<U> {
    inner: U,
    t0_s: f64,
}

impl<U: User + ?Sized> User for FromActivation<Box<U>> {
    fn force_n(&mut self, t_s: f64, truth: &Truth) -> Vector3<f64> {
        if t_s < self.t0_s {
            Vector3::zeros()
        } else {
            self.inner.force_n(t_s - self.t0_s, truth)
        }
    }
}

/// Whether a strategy imposes a position reference (so that the tracking
/// error means something).
fn has_position_reference(s: Strategy) -> bool {
    matches!(
        s,
        Strategy::Admittance | Strategy::Modal | Strategy::ComputedTorque | Strategy::PdGravity
    )
}

impl RunSpec {
    /// Checks the duration and the rate (before anything is opened).
    pub fn validate(&self) -> Result<()> {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 600.0) {
            return Err(HostError::input(format!(
                "--duration must be in (0, 600] s, got {}",
                self.duration_s
            )));
        }
        if !(self.rate_hz.is_finite() && (100.0..=20_000.0).contains(&self.rate_hz)) {
            return Err(HostError::input(format!(
                "--rate-hz must be in [100, 20000], got {}",
                self.rate_hz
            )));
        }
        Ok(())
    }
}

/// Result of one run.
#[derive(Debug)]
pub struct RunResult {
    /// The metrics.
    pub summary: Summary,
    /// The recorded samples.
    pub samples: Vec<Sample>,
    /// Simulated homing time before activation, s.
    pub homing_s: f64,
}

/// Sees each recorded sample (user force and applied voltage included) as
/// the run goes; `Break` ends the run early (the samples so far are kept).
/// The live view paces, decimates and streams the run through it.
pub type SampleObserver<'a> = &'a mut dyn FnMut(&Sample) -> ControlFlow<()>;

/// Runs one simulation through `link` and returns the samples and metrics
/// (does not write files).
pub fn simulate(
    spec: &RunSpec,
    params: &Params,
    link: &mut dyn DeviceLink,
    sim_cfg: SimConfig,
    mut observer: Option<SampleObserver<'_>>,
) -> Result<RunResult> {
    spec.validate()?;
    let supply_v = sim_cfg.spec.motor.supply_v;
    let mut sim = power_up_sim(sim_cfg)?;
    let period_s = 1.0 / spec.rate_hz;
    let period_us = (1e6 / spec.rate_hz).round() as u64;
    let mut user = FromActivation {
        inner: spec.scenario.user()?,
        t0_s: f64::INFINITY,
    };
    let max_homing_ticks = (20.0 * spec.rate_hz) as u64;
    let total_ticks = (spec.duration_s * spec.rate_hz).round() as u64;
    let mut samples = Vec::with_capacity(total_ticks as usize + 1);
    let mut activated_at: Option<u64> = None;
    let started = Instant::now();
    let mut last_pct = 0;
    let mut tick: u64 = 0;
    // Nothing moves until the host asks: home.
    link.command(Command::Home)?;
    loop {
        let frame = sim.sensors();
        let truth = sim.truth();
        let reply = link.tick(tick * period_us, &frame)?;
        let state = reply.telemetry.state;
        match activated_at {
            None if state == StateId::Idle => {
                link.command(Command::SelectStrategy(spec.strategy))?;
                link.command(Command::Enable)?;
                activated_at = Some(tick + 1);
                user.t0_s = (tick + 1) as f64 * period_s;
            }
            None if state == StateId::Fault => {
                return Err(HostError::input(format!(
                    "the device faulted while homing (faults: {})",
                    fault_names(reply.telemetry.fault_flags)
                )));
            }
            None if tick > max_homing_ticks => {
                return Err(HostError::input("homing did not finish within 20 s"));
            }
            _ => {}
        }
        if let Some(k0) = activated_at {
            if tick >= k0 {
                let k = tick - k0;
                if k > total_ticks {
                    break;
                }
                let t = &reply.telemetry;
                samples.push(Sample {
                    t_s: k as f64 * period_s,
                    x_m: truth.x_m.into(),
                    x_ref_m: t.reference_x_m,
                    x_est_m: t.x_m,
                    force_meas_n: t.force_n,
                    force_ref_n: t.reference_force_n,
                    force_user_n: [0.0; 3],
                    voltage_v: [0.0; 3],
                    theta_rad: truth.theta_rad.into(),
                    state,
                    force_handle_n: truth.measured_force_n.into(),
                    passivity_dissipated_j: t.passivity_dissipated_j,
                });
                if spec.progress {
                    let pct = (100 * k / total_ticks.max(1)) as u32;
                    if pct >= last_pct + 10 {
                        last_pct = pct;
                        eprint!("\r  {:<16} {pct:3}%", spec.strategy.name());
                        let _ = std::io::stderr().flush();
                    }
                }
            }
        }
        sim.step(&reply.actuation, &mut user)?;
        if let Some(last) = samples.last_mut() {
            if activated_at.is_some_and(|k0| tick >= k0) {
                // What the plant applied over the tick: the user's force and
                // the motor voltages of the device's duty.
                let applied = sim.truth();
                last.force_user_n = applied.user_force_n.into();
                last.voltage_v = applied.voltage_v.into();
                if observer.as_mut().is_some_and(|see| see(last).is_break()) {
                    tick += 1;
                    break;
                }
            }
        }
        tick += 1;
    }
    if spec.progress {
        eprintln!();
    }
    let homing_s = activated_at.map_or(0.0, |k| k as f64 * period_s);
    let summary = record::summarise(
        spec.strategy.name(),
        &samples,
        &run_context(params, spec.strategy, supply_v),
        tick as f64 * period_s,
        started.elapsed().as_secs_f64(),
    );
    Ok(RunResult {
        summary,
        samples,
        homing_s,
    })
}

/// What the metrics of a run of `strategy` with `params` need: the walls of
/// the scenario, the reachable workspace within the stops, the supply.
pub fn run_context(params: &Params, strategy: Strategy, supply_v: f64) -> RunContext {
    let spec = params.device_spec();
    RunContext {
        walls: Walls {
            horizontal_z_m: f64::from(params.control.impedance.walls.horizontal_wall_z_m),
            vertical_y_m: f64::from(params.control.impedance.walls.vertical_wall_y_m),
        },
        workspace: ReferenceWorkspace {
            geometry: params.model().geometry,
            lower_stop_rad: spec.lower_stop_rad,
            upper_stop_rad: spec.upper_stop_rad,
        },
        supply_v,
        has_position_reference: has_position_reference(strategy),
    }
}

/// Writes `samples.csv`, `summary.json`, the plots and `index.html` (the
/// report, with the 3D replay of `setup`'s scene) of a run into `dir`.
pub fn write_outputs(
    dir: &Path,
    result: &RunResult,
    link_name: &str,
    supply_v: f64,
    setup: &crate::view::Setup,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| HostError::io(dir, e))?;
    let csv = record::to_csv(&result.samples);
    let path = dir.join("samples.csv");
    std::fs::write(&path, csv).map_err(|e| HostError::io(&path, e))?;
    let mut json = result.summary.to_json();
    json["link"] = serde_json::json!(link_name);
    json["homing_time_s"] = serde_json::json!(result.homing_s);
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    let path = dir.join("summary.json");
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    crate::plots::write_all(dir, &result.summary.strategy, &result.samples, supply_v)?;
    crate::report::write_run(dir, result, &json, setup)
}

/// A device on a link carries its own configuration (the defaults): the host
/// cannot hand it another model, motor, device spec, control parameters or
/// rate.
fn require_builtin(config: &DeviceConfig, link: &LinkSpec) -> Result<()> {
    let builtin = device_config(&Params::default(), 1000.0);
    if config.model != builtin.model
        || config.spec != builtin.spec
        || config.control != builtin.control
        || config.tick_rate_hz != builtin.tick_rate_hz
    {
        return Err(HostError::input(format!(
            "--link {link} runs the device's built-in parameters: drop the --params \
             [geometry]/[inertia]/[world]/[motor]/[device]/[control] overrides and --rate-hz"
        )));
    }
    Ok(())
}

/// Opens the link named by `--link`.
pub fn open_link(link: &LinkSpec, params: &Params, rate_hz: f64) -> Result<Box<dyn DeviceLink>> {
    let config = device_config(params, rate_hz);
    if link.is_device() {
        require_builtin(&config, link)?;
    }
    Ok(match link {
        LinkSpec::InProcess => Box::new(InProcess::new(config)?),
        LinkSpec::Qemu => Box::new(crate::link::qemu::QemuLink::start(
            &crate::link::qemu::QemuOptions::default(),
        )?),
        LinkSpec::Pty => {
            let wait = crate::link::pty::wait_timeout()?;
            Box::new(crate::link::pty::open(
                wait,
                crate::client::ClientOptions::default(),
            )?)
        }
        LinkSpec::Serial(serial) => Box::new(crate::link::serial::open(
            serial,
            crate::link::serial::serial_client_options(),
        )?),
    })
}

/// One `host-sim run`: simulate, write the outputs, return the summary.
pub fn run_one(spec: &RunSpec, params: &Params, link_spec: &LinkSpec) -> Result<RunResult> {
    spec.validate()?;
    let mut link = open_link(link_spec, params, spec.rate_hz)?;
    let cfg = sim_config(params, spec.rate_hz, spec.seed);
    let supply_v = cfg.spec.motor.supply_v;
    let result = simulate(spec, params, link.as_mut(), cfg, None)?;
    let errors = link.link_errors();
    let report = link.finish()?;
    let setup = crate::view::Setup::new(params, spec.strategy.name(), spec.scenario.name(), &link.name());
    write_outputs(&spec.out, &result, &link.name(), supply_v, &setup)?;
    if let Some(report) = report {
        let path = spec.out.join("firmware_report.txt");
        std::fs::write(&path, &report).map_err(|e| HostError::io(&path, e))?;
    }
    if errors > 0 {
        eprintln!("link: {errors} link-level errors were detected and recovered");
    }
    Ok(result)
}

/// The names of the faults whose bits are set in `flags` ("none" if none).
pub fn fault_names(flags: u32) -> String {
    let names: Vec<&str> = delta_proto::FaultCode::from_flags(flags)
        .map(|c| c.name())
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn opt_ms(v: Option<f64>) -> String {
    v.map_or("-".into(), |t| format!("{t:.3}"))
}

/// The comparison table of the main job, with the dissertation's reported
/// behaviour for reference.
pub fn comparison_table(results: &[(Strategy, Summary)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:>7} {:>7} {:>8} {:>8} {:>7} {:>6} {:>8} {:>8} {:>9} {:>7} {:>5}",
        "strategy",
        "t_hor_s",
        "t_ver_s",
        "pen_h_mm",
        "pen_v_mm",
        "max|U|V",
        "sat%",
        "rms_mm",
        "ripple_N",
        "ref_out_s",
        "fault_s",
        "RTF"
    );
    for (strategy, m) in results {
        let _ = writeln!(
            s,
            "{:<15} {:>7} {:>7} {:>8.3} {:>8.3} {:>7.2} {:>6.2} {:>8} {:>8} {:>9.3} {:>7} {:>5.1}",
            strategy.name(),
            opt_ms(m.contact_horizontal_s),
            opt_ms(m.contact_vertical_s),
            m.max_penetration_horizontal_m * 1e3,
            m.max_penetration_vertical_m * 1e3,
            m.max_abs_voltage_v,
            m.saturated_time_fraction * 100.0,
            m.rms_tracking_error_m
                .map_or("-".into(), |e| format!("{:.3}", e * 1e3)),
            m.force_ripple_n_rms.map_or("-".into(), |r| format!("{r:.4}")),
            m.reference_out_of_workspace_s,
            opt_ms(m.fault_time_s),
            m.real_time_factor,
        );
    }
    let _ = writeln!(
        s,
        "dissertation (7.1): impedance touches the horizontal wall at 0.14 s, the vertical at 0.86 s, no saturation;\n\
         (7.2, 7.3): admittance and force control track well in free motion, saturate at contact transitions."
    );
    s
}

/// The main job: the walls scenario for the four strategies, under `out`.
pub fn main_job(params: &Params, out: &Path, duration_s: f64, seed: u64) -> Result<String> {
    eprintln!(
        "delta-haptics: walls scenario (section 7) for {} strategies -> {}",
        MAIN_JOB_STRATEGIES.len(),
        out.display()
    );
    let mut results = Vec::new();
    let mut json = serde_json::Map::new();
    for strategy in MAIN_JOB_STRATEGIES {
        let spec = RunSpec {
            strategy,
            scenario: Scenario::Walls,
            duration_s,
            rate_hz: 1000.0,
            seed,
            out: out.join(strategy.name()),
            progress: true,
        };
        let r = run_one(&spec, params, &LinkSpec::InProcess)?;
        json.insert(strategy.name().into(), r.summary.to_json());
        results.push((strategy, r.summary));
    }
    let table = comparison_table(&results);
    let path = out.join("comparison.txt");
    std::fs::write(&path, &table).map_err(|e| HostError::io(&path, e))?;
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(json)).unwrap_or_default();
    let path = out.join("comparison.json");
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    crate::report::write_main(out, &results)?;
    Ok(table)
}
