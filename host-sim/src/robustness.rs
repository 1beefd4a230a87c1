//! `host-sim robustness [--devices N] [--strategy …] [--json]`: N seeded
//! as-built devices ([`crate::as_built::draw_as_built`], seeds 1..=N)
//! through the walls and circle scenarios for each strategy, uncalibrated
//! (the controller runs the nominal `--params`) and calibrated (the
//! controller runs what the in-process identification of that device gives,
//! through a [`Calibrate`] hook), in parallel on all cores (rayon) with
//! progress; then the stiffest stable impedance wall on the worst devices
//! and on a well-lubricated one (friction ×0.3), passivity control on and
//! off. Writes `robustness.json`, `robustness.png` (the distributions) and
//! `index.html` under `--out`. See `docs/as-built.md`.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use delta_core::control::Strategy;
use plotters::prelude::*;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::as_built::draw_as_built;
use crate::cli::RobustnessArgs;
use crate::error::{HostError, Result};
use crate::params::Params;
use crate::record::Summary;
use crate::run::{self, RunSpec, Scenario};
use crate::stability;
use crate::Report;
use delta_link::LinkSpec;

/// The calibration hook: the controller parameters identified in process
/// on the simulated `plant` (device `seed`), starting from the nominal
/// `controller` parameters and the lengths a builder measures. Provided by
/// the identification (`host-sim identify`); `None` in [`run_devices`]
/// leaves the calibrated rows out and says so.
pub type Calibrate = dyn Fn(&Params, &Params, u64) -> Result<Calibration> + Sync;

/// What a [`Calibrate`] hook gives for one device.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The controller parameters identified on the device.
    pub params: Params,
    /// The identified parameters against the simulated device's truth.
    pub errors: Vec<ParamError>,
}

/// One identified parameter against the truth (relative errors).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The parameter (`legs[1].joint_gravity_nm`, …).
    pub name: String,
    /// Its group in the summary (`joint_gravity`, `coulomb`, `viscous`,
    /// `torque_per_volt`, `platform_gravity`, `inertia`, `gravity_voltage`).
    pub kind: &'static str,
    /// |identified − true| / |true| in SI units (N·m, …).
    pub si: f64,
    /// The same in volts (÷ α, what the controller uses); `None` for α.
    pub volts: Option<f64>,
}

/// One device's identification errors: its seed and every parameter's.
pub type DeviceErrors = (u64, Vec<ParamError>);

/// The identification's accuracy over the devices: per group of
/// parameters the median, 90th percentile and largest relative error, in
/// SI and in volts, and how many are within 5 %.
pub fn identification_json(errors: &[DeviceErrors]) -> Value {
    let mut kinds: Vec<&'static str> = Vec::new();
    for e in errors.iter().flat_map(|(_, v)| v) {
        if !kinds.contains(&e.kind) {
            kinds.push(e.kind);
        }
    }
    // A parameter whose truth is zero has no relative error: left out.
    let stats = |v: Vec<f64>| -> Value {
        let mut v: Vec<f64> = v.into_iter().filter(|e| e.is_finite()).collect();
        if v.is_empty() {
            return Value::Null;
        }
        v.sort_by(f64::total_cmp);
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
        json!({ "median": q(0.5), "p90": q(0.9), "max": q(1.0), "count": v.len(),
                "within_5_percent": v.iter().filter(|e| **e <= 0.05).count() })
    };
    let groups: Vec<Value> = kinds
        .iter()
        .map(|k| {
            let all: Vec<&ParamError> = errors
                .iter()
                .flat_map(|(_, v)| v)
                .filter(|e| e.kind == *k)
                .collect();
            let worst = errors
                .iter()
                .flat_map(|(s, v)| v.iter().map(move |e| (*s, e)))
                .filter(|(_, e)| e.kind == *k)
                .max_by(|a, b| {
                    a.1.volts
                        .unwrap_or(a.1.si)
                        .total_cmp(&b.1.volts.unwrap_or(b.1.si))
                })
                .map(|(s, e)| json!({"device_seed": s, "name": e.name}));
            json!({
                "kind": k,
                "si": stats(all.iter().map(|e| e.si).collect()),
                "volts": stats(all.iter().filter_map(|e| e.volts).collect()),
                "worst": worst,
            })
        })
        .collect();
    json!({ "devices": errors.len(), "groups": groups })
}

/// The goals of the walls scenario on every device (issue 20, "Done when").
pub const GOAL_PENETRATION_MM: f64 = 2.0;
/// Largest saturated fraction of the ticks.
pub const GOAL_SATURATION: f64 = 0.05;
/// Largest force ripple, N RMS.
pub const GOAL_RIPPLE_N: f64 = 0.05;

/// Friction factor of the well-lubricated device (the plant's own damping
/// at its lowest).
pub const LUBRICATED_FRICTION_FACTOR: f64 = 0.3;

/// One run of the matrix (the keys of a `robustness.json` row).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The as-built device's seed.
    pub device_seed: u64,
    /// Control strategy.
    pub strategy: Strategy,
    /// Scenario.
    pub scenario: Scenario,
    /// The controller ran identified parameters.
    pub calibrated: bool,
    /// Deepest penetration into either wall, mm.
    pub max_penetration_mm: f64,
    /// Fraction of ticks at the supply limit.
    pub saturated_time_fraction: f64,
    /// Force ripple in contact, N RMS (`None`: never in steady contact).
    pub force_ripple_n_rms: Option<f64>,
    /// The fault that ended the run (wire name), or `None`.
    pub fault: Option<String>,
    /// Walls: both walls touched; circle: either wall touched (its strokes
    /// may or may not reach one; not one of the goals).
    pub reached_walls: bool,
}

impl Row {
    fn of(device_seed: u64, strategy: Strategy, scenario: Scenario, calibrated: bool, s: &Summary) -> Self {
        let reached_walls = match scenario {
            Scenario::Walls => s.contact_horizontal_s.is_some() && s.contact_vertical_s.is_some(),
            Scenario::Circle => s.contact_horizontal_s.is_some() || s.contact_vertical_s.is_some(),
        };
        Self {
            device_seed,
            strategy,
            scenario,
            calibrated,
            max_penetration_mm: 1e3 * s.max_penetration_horizontal_m.max(s.max_penetration_vertical_m),
            saturated_time_fraction: s.saturated_time_fraction,
            force_ripple_n_rms: s.force_ripple_n_rms,
            fault: s.fault.clone(),
            reached_walls,
        }
    }

    /// The goals of the walls scenario: both walls, penetration ≤ 2 mm,
    /// saturation ≤ 5 %, ripple ≤ 0.05 N, no fault.
    pub fn meets_goals(&self) -> bool {
        self.reached_walls
            && self.fault.is_none()
            && self.max_penetration_mm <= GOAL_PENETRATION_MM
            && self.saturated_time_fraction <= GOAL_SATURATION
            && self.force_ripple_n_rms.map_or(true, |r| r <= GOAL_RIPPLE_N)
    }

    fn json(&self) -> Value {
        json!({
            "device_seed": self.device_seed,
            "strategy": self.strategy.name(),
            "scenario": self.scenario.name(),
            "calibrated": self.calibrated,
            "max_penetration_mm": self.max_penetration_mm,
            "saturated_time_fraction": self.saturated_time_fraction,
            "force_ripple_n_rms": self.force_ripple_n_rms,
            "fault": self.fault,
            "reached_walls": self.reached_walls,
        })
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Device seeds.
    pub seeds: Vec<u64>,
    /// Strategies.
    pub strategies: Vec<Strategy>,
    /// Recorded duration per run, s.
    pub duration_s: f64,
    /// Progress on stderr.
    pub progress: bool,
}

/// One simulation: `controller` drives the device `plant` through
/// `scenario`; no files written.
pub fn run_device(
    controller: &Params,
    plant: &Params,
    strategy: Strategy,
    scenario: Scenario,
    duration_s: f64,
) -> Result<Summary> {
    let spec = RunSpec {
        strategy,
        scenario,
        duration_s,
        rate_hz: 1000.0,
        seed: 1,
        out: std::path::PathBuf::new(),
        progress: false,
        faults: Default::default(),
    };
    let mut link = run::open_run_link(&LinkSpec::IN_PROCESS, controller, spec.rate_hz, &spec.faults)?;
    let cfg = crate::as_built::sim_config_of(plant, spec.rate_hz, spec.seed);
    Ok(run::simulate(&spec, controller, link.as_mut(), cfg, None)?.summary)
}

/// Runs every (device, strategy, scenario, calibrated) in parallel; rows in
/// that order (uncalibrated first), and each calibrated device's
/// identification errors. `calibrate`: see [`Calibrate`].
pub fn run_devices(
    controller: &Params,
    o: &Options,
    calibrate: Option<&Calibrate>,
) -> Result<(Vec<Row>, Vec<DeviceErrors>)> {
    // Every input is checked before any run: the devices and the calibrations.
    let plants: Vec<(u64, Params)> = o
        .seeds
        .iter()
        .map(|&s| (s, draw_as_built(controller, s)))
        .collect();
    let calibrations = AtomicUsize::new(0);
    let calibrated: Vec<Option<Calibration>> = match calibrate {
        None => vec![None; plants.len()],
        Some(f) => plants
            .par_iter()
            .map(|(seed, plant)| {
                let c = f(controller, plant, *seed).map(Some);
                let n = calibrations.fetch_add(1, Ordering::Relaxed) + 1;
                if o.progress {
                    eprintln!("robustness: {n}/{} devices identified", plants.len());
                }
                c
            })
            .collect::<Result<_>>()?,
    };
    let mut jobs = Vec::new();
    for cal in [false, true] {
        for (i, (seed, _)) in plants.iter().enumerate() {
            if cal && calibrated[i].is_none() {
                continue;
            }
            for &strategy in &o.strategies {
                for scenario in [Scenario::Walls, Scenario::Circle] {
                    jobs.push((i, *seed, strategy, scenario, cal));
                }
            }
        }
    }
    let done = AtomicUsize::new(0);
    let total = jobs.len();
    let step = (total / 20).max(1);
    jobs.par_iter()
        .map(|&(i, seed, strategy, scenario, cal)| {
            let ctl = if cal {
                calibrated[i].as_ref().map_or(controller, |c| &c.params)
            } else {
                controller
            };
            let summary = run_device(ctl, &plants[i].1, strategy, scenario, o.duration_s)?;
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if o.progress && (n % step == 0 || n == total) {
                eprintln!("robustness: {n}/{total} runs");
            }
            Ok(Row::of(seed, strategy, scenario, cal, &summary))
        })
        .collect::<Result<Vec<Row>>>()
        .map(|rows| {
            let errors = plants
                .iter()
                .zip(calibrated)
                .filter_map(|((seed, _), c)| c.map(|c| (*seed, c.errors)))
                .collect();
            (rows, errors)
        })
}

/// Per (strategy, scenario, calibrated): counts, worst values, medians.
pub fn summary_json(rows: &[Row]) -> Value {
    let mut groups: Vec<Value> = Vec::new();
    let mut keys: Vec<(Strategy, Scenario, bool)> = Vec::new();
    for r in rows {
        let k = (r.strategy, r.scenario, r.calibrated);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (strategy, scenario, calibrated) in keys {
        let g: Vec<&Row> = rows
            .iter()
            .filter(|r| r.strategy == strategy && r.scenario == scenario && r.calibrated == calibrated)
            .collect();
        let mut pen: Vec<f64> = g.iter().map(|r| r.max_penetration_mm).collect();
        pen.sort_by(f64::total_cmp);
        let quant = |q: f64| pen[((pen.len() - 1) as f64 * q).round() as usize];
        let worst_ripple = g
            .iter()
            .filter_map(|r| r.force_ripple_n_rms)
            .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))));
        let worst = g
            .iter()
            .max_by(|a, b| a.max_penetration_mm.total_cmp(&b.max_penetration_mm))
            .map(|r| r.device_seed);
        groups.push(json!({
            "strategy": strategy.name(),
            "scenario": scenario.name(),
            "calibrated": calibrated,
            "devices": g.len(),
            "faulted": g.iter().filter(|r| r.fault.is_some()).count(),
            "reached_walls": g.iter().filter(|r| r.reached_walls).count(),
            "meet_walls_goals": (scenario == Scenario::Walls).then(|| g.iter().filter(|r| r.meets_goals()).count()),
            "penetration_mm": { "median": quant(0.5), "p95": quant(0.95), "max": quant(1.0) },
            "worst_device_seed": worst,
            "max_saturated_time_fraction": g.iter().map(|r| r.saturated_time_fraction).fold(0.0, f64::max),
            "max_force_ripple_n_rms": worst_ripple,
        }));
    }
    Value::Array(groups)
}

/// The seeds of the `n` devices with the deepest uncalibrated impedance
/// penetration in the walls scenario (the stability map's worst devices).
pub fn worst_devices(rows: &[Row], n: usize) -> Vec<u64> {
    let mut g: Vec<&Row> = rows
        .iter()
        .filter(|r| !r.calibrated && r.strategy == Strategy::Impedance && r.scenario == Scenario::Walls)
        .collect();
    g.sort_by(|a, b| {
        b.fault
            .is_some()
            .cmp(&a.fault.is_some())
            .then(b.max_penetration_mm.total_cmp(&a.max_penetration_mm))
    });
    g.iter().take(n).map(|r| r.device_seed).collect()
}

/// The device of seed `seed` with every friction ×`factor` (dry and
/// viscous, every leg).
pub fn with_friction(controller: &Params, seed: u64, factor: f64) -> Params {
    let mut p = draw_as_built(controller, seed);
    let mut legs = p.leg_params();
    for leg in &mut legs {
        leg.dry_friction_nm = Some(leg.motor(&p.motor).dry_friction_nm * factor);
        leg.viscous_friction_nm_s_per_rad = Some(leg.motor(&p.motor).viscous_friction_nm_s_per_rad * factor);
    }
    p.set_leg_params(legs);
    p
}

/// Stiffest stable impedance wall at 1 kHz (B = 0) per grip, passivity
/// control off and on, for the plant `plant` (`stability --plant`).
fn stiffest_walls(controller: &Params, plant: Params, progress: bool) -> Result<Value> {
    let mut p = controller.clone();
    p.plant = Some(Box::new(plant));
    let n = 9usize;
    let settings = stability::Settings {
        rates_hz: vec![1000.0],
        dampings_n_s_per_m: vec![0.0],
        stiffnesses_n_per_m: (0..n)
            .map(|i| 1000.0 * 100f64.powf(i as f64 / (n - 1) as f64))
            .collect(),
        duration_s: 0.3,
        seed: 1,
        hand_checks: false,
    };
    let sw = stability::sweep(&p, &settings, progress)?;
    Ok(Value::Array(
        sw.rows
            .iter()
            .map(|(rate, grip, passivity, k, _)| {
                json!({ "rate_hz": rate, "grip": grip.name(), "passivity": passivity, "max_stable_stiffness_n_per_m": k })
            })
            .collect(),
    ))
}

fn cpu_time_s() -> f64 {
    nix::sys::resource::getrusage(nix::sys::resource::UsageWho::RUSAGE_SELF).map_or(0.0, |u| {
        let t = |tv: nix::sys::time::TimeVal| tv.tv_sec() as f64 + tv.tv_usec() as f64 * 1e-6;
        t(u.user_time()) + t(u.system_time())
    })
}

/// A row's plotted value (`None`: not defined for that row).
type RowValue = fn(&Row) -> Option<f64>;

/// Box plots of the walls-scenario penetration per strategy, uncalibrated
/// and calibrated side by side, and the same for the ripple.
fn plot(rows: &[Row], strategies: &[Strategy], path: &Path) -> Result<()> {
    crate::plots::ensure_font();
    let err = crate::plots::PlotError::at(path);
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(50);
    top.titled(
        "As-built devices, walls scenario: distributions per strategy (blue uncalibrated, red calibrated)",
        ("sans-serif", 22),
    )
    .map_err(err)?;
    fn penetration(r: &Row) -> Option<f64> {
        Some(r.max_penetration_mm)
    }
    fn ripple(r: &Row) -> Option<f64> {
        r.force_ripple_n_rms
    }
    let panels: [(&str, f64, RowValue); 2] = [
        ("max penetration, mm", GOAL_PENETRATION_MM, penetration),
        ("force ripple, N RMS", GOAL_RIPPLE_N, ripple),
    ];
    for (area, (label, goal, value)) in body.split_evenly((1, 2)).iter().zip(panels.iter()) {
        let mut hi = *goal * 1.2;
        for r in rows.iter().filter(|r| r.scenario == Scenario::Walls) {
            if let Some(v) = value(r) {
                if v.is_finite() {
                    hi = hi.max(v * 1.1);
                }
            }
        }
        let n = strategies.len() as f64;
        let mut chart = ChartBuilder::on(area)
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..(n - 0.5), 0.0..hi)
            .map_err(err)?;
        let names: Vec<&str> = strategies.iter().map(|s| s.name()).collect();
        chart
            .configure_mesh()
            .x_labels(strategies.len())
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 0.01 && i >= 0.0 && (i as usize) < names.len() {
                    names[i as usize].to_string()
                } else {
                    String::new()
                }
            })
            .y_desc(*label)
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                vec![(-0.5, *goal), (n - 0.5, *goal)],
                RGBColor(20, 150, 60),
            ))
            .map_err(err)?;
        for (i, s) in strategies.iter().enumerate() {
            for (cal, dx, colour) in [
                (false, -0.15, RGBColor(0, 90, 200)),
                (true, 0.15, RGBColor(200, 40, 40)),
            ] {
                let mut v: Vec<f64> = rows
                    .iter()
                    .filter(|r| r.strategy == *s && r.scenario == Scenario::Walls && r.calibrated == cal)
                    .filter_map(value)
                    .filter(|v| v.is_finite())
                    .collect();
                if v.is_empty() {
                    continue;
                }
                v.sort_by(f64::total_cmp);
                let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
                let x = i as f64 + dx;
                let (w, style) = (0.1, ShapeStyle::from(colour).stroke_width(2));
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x - w, q(0.25)), (x + w, q(0.75))],
                        style,
                    )))
                    .map_err(err)?;
                chart
                    .draw_series([
                        PathElement::new(vec![(x - w, q(0.5)), (x + w, q(0.5))], style),
                        PathElement::new(vec![(x, q(0.0)), (x, q(0.25))], style),
                        PathElement::new(vec![(x, q(0.75)), (x, q(1.0))], style),
                    ])
                    .map_err(err)?;
                chart
                    .draw_series(
                        v.iter()
                            .map(|&y| Circle::new((x + 0.02, y), 2, colour.mix(0.5).filled())),
                    )
                    .map_err(err)?;
            }
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

fn text_table(groups: &Value) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<11} {:<7} {:<5} {:>7} {:>7} {:>7} {:>7} {:>9} {:>9} {:>9} {:>7} {:>9}",
        "strategy",
        "scene",
        "cal",
        "devices",
        "faulted",
        "reached",
        "goals",
        "pen_med",
        "pen_p95",
        "pen_max",
        "sat_max",
        "ripple_max"
    );
    for g in groups.as_array().into_iter().flatten() {
        let f = |k: &str| g["penetration_mm"][k].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "{:<11} {:<7} {:<5} {:>7} {:>7} {:>7} {:>7} {:>9.3} {:>9.3} {:>9.3} {:>7.3} {:>9}",
            g["strategy"].as_str().unwrap_or(""),
            g["scenario"].as_str().unwrap_or(""),
            if g["calibrated"].as_bool() == Some(true) {
                "yes"
            } else {
                "no"
            },
            g["devices"].as_u64().unwrap_or(0),
            g["faulted"].as_u64().unwrap_or(0),
            g["reached_walls"].as_u64().unwrap_or(0),
            g["meet_walls_goals"]
                .as_u64()
                .map_or("-".into(), |v| v.to_string()),
            f("median"),
            f("p95"),
            f("max"),
            g["max_saturated_time_fraction"].as_f64().unwrap_or(f64::NAN),
            g["max_force_ripple_n_rms"]
                .as_f64()
                .map_or("-".into(), |v| format!("{v:.4}")),
        );
    }
    s
}

/// The identification's accuracy as text: per group, median / p90 / max
/// relative error in SI and in volts, and the count within 5 %.
pub fn identification_table(ident: &Value) -> String {
    let mut s = String::new();
    let Some(groups) = ident["groups"].as_array() else {
        return s;
    };
    if groups.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "identified against the truth on {} devices (relative error: median / p90 / max, within 5 %):",
        ident["devices"]
    );
    for g in groups {
        let f = |u: &str| {
            let v = &g[u];
            if v.is_null() {
                return "-".to_string();
            }
            let p = |k: &str| 100.0 * v[k].as_f64().unwrap_or(f64::NAN);
            format!(
                "{:.1} / {:.1} / {:.1} % ({}/{})",
                p("median"),
                p("p90"),
                p("max"),
                v["within_5_percent"],
                v["count"]
            )
        };
        let _ = writeln!(
            s,
            "  {:<17} SI {:<32} volts {}",
            g["kind"].as_str().unwrap_or(""),
            f("si"),
            f("volts")
        );
    }
    s
}

/// `host-sim robustness`. `calibrate`: the identification's hook, or
/// `None` (the calibrated rows are then left out and the report says so).
pub fn run_with(
    params: &Params,
    a: &RobustnessArgs,
    progress: bool,
    calibrate: Option<&Calibrate>,
) -> Result<Report> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 60.0) {
        return Err(HostError::input(format!(
            "--duration must be in (0, 60] s, got {}",
            a.duration
        )));
    }
    if a.strategies.is_empty() {
        return Err(HostError::input("--strategy: give at least one"));
    }
    if params.plant.is_some() {
        return Err(HostError::input(
            "robustness draws its own devices: --plant and --as-built do not apply (the devices are drawn around --params)",
        ));
    }
    run::prepare_output_dir(&a.out)?;
    std::fs::create_dir_all(&a.out).map_err(|e| HostError::io(&a.out, e))?;
    let options = Options {
        seeds: (1..=u64::from(a.devices)).collect(),
        strategies: a.strategies.clone(),
        duration_s: a.duration,
        progress,
    };
    if progress {
        eprintln!(
            "robustness: {} devices × {} strategies × 2 scenarios{} on {} threads",
            a.devices,
            a.strategies.len(),
            if calibrate.is_some() {
                " × uncalibrated/calibrated"
            } else {
                ", uncalibrated"
            },
            rayon::current_num_threads()
        );
    }
    let started = Instant::now();
    let cpu0 = cpu_time_s();
    let (rows, ident_errors) = run_devices(params, &options, calibrate)?;
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu_time_s() - cpu0;
    let groups = summary_json(&rows);
    let png = a.out.join("robustness.png");
    plot(&rows, &a.strategies, &png)?;
    let mut stability = Vec::new();
    if !a.no_stability {
        let worst = worst_devices(&rows, 2);
        let lubricated_seed = worst.first().copied().unwrap_or(1);
        let mut plants: Vec<(String, u64, Params)> = worst
            .iter()
            .map(|&s| {
                (
                    format!("worst uncalibrated impedance device {s}"),
                    s,
                    draw_as_built(params, s),
                )
            })
            .collect();
        plants.push((
            format!("device {lubricated_seed}, friction ×{LUBRICATED_FRICTION_FACTOR}"),
            lubricated_seed,
            with_friction(params, lubricated_seed, LUBRICATED_FRICTION_FACTOR),
        ));
        for (label, seed, plant) in plants {
            if progress {
                eprintln!("robustness: stiffest stable wall of {label}");
            }
            stability.push(json!({ "device": label, "device_seed": seed, "walls": stiffest_walls(params, plant, progress)? }));
        }
    }
    let calibration = if calibrate.is_some() {
        json!("identified in process (host-sim identify's fit)")
    } else {
        json!("not available: no identification hook in this build; calibrated rows left out")
    };
    let json = json!({
        "rows": rows.iter().map(Row::json).collect::<Vec<_>>(),
        "summary": {
            "devices": a.devices,
            "strategies": a.strategies.iter().map(|s| s.name()).collect::<Vec<_>>(),
            "duration_s": a.duration,
            "calibration": calibration,
            "goals": { "max_penetration_mm": GOAL_PENETRATION_MM, "max_saturated_time_fraction": GOAL_SATURATION, "max_force_ripple_n_rms": GOAL_RIPPLE_N },
            "groups": groups,
            "identification": identification_json(&ident_errors),
            "wall_time_s": wall_s,
            "cpu_time_s": cpu_s,
            "threads": rayon::current_num_threads(),
            "stability": stability,
            "plot": png.display().to_string(),
        }
    });
    let path = a.out.join("robustness.json");
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    let mut table = text_table(&json["summary"]["groups"]);
    table.push_str(&identification_table(&json["summary"]["identification"]));
    let _ = writeln!(
        table,
        "{} runs in {wall_s:.1} s wall, {cpu_s:.1} s CPU on {} threads; calibration: {}",
        rows.len(),
        rayon::current_num_threads(),
        json["summary"]["calibration"].as_str().unwrap_or("")
    );
    for s in &stability {
        let _ = write!(
            table,
            "stiffest stable impedance wall at 1 kHz, {}:",
            s["device"].as_str().unwrap_or("")
        );
        for w in s["walls"].as_array().into_iter().flatten() {
            let _ = write!(
                table,
                " {}/{} {:.0} N/m;",
                w["grip"].as_str().unwrap_or(""),
                if w["passivity"].as_bool() == Some(true) {
                    "PC"
                } else {
                    "no PC"
                },
                w["max_stable_stiffness_n_per_m"].as_f64().unwrap_or(f64::NAN)
            );
        }
        let _ = writeln!(table);
    }
    let html = format!(
        "<!doctype html><meta charset=utf-8><title>robustness</title><h1>Robustness over as-built devices</h1>\
         <p>{} devices drawn from the build tolerances of docs/as-built.md; calibration: {}.</p>\
         <img src=robustness.png alt='distributions'><pre>{}</pre>",
        a.devices,
        crate::report::esc(json["summary"]["calibration"].as_str().unwrap_or("")),
        crate::report::esc(&table)
    );
    let path = a.out.join("index.html");
    std::fs::write(&path, html).map_err(|e| HostError::io(&path, e))?;
    let _ = writeln!(
        table,
        "wrote {}/robustness.json, robustness.png, index.html",
        a.out.display()
    );
    Ok(Report { json, text: table })
}

/// `host-sim robustness` as the CLI runs it: the calibration hook is the
/// identification's when this build has one.
pub fn run(params: &Params, a: &RobustnessArgs, progress: bool) -> Result<Report> {
    run_with(params, a, progress, Some(&crate::identify::calibrate))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seed: u64, pen: f64, fault: Option<&str>) -> Row {
        Row {
            device_seed: seed,
            strategy: Strategy::Impedance,
            scenario: Scenario::Walls,
            calibrated: false,
            max_penetration_mm: pen,
            saturated_time_fraction: 0.0,
            force_ripple_n_rms: Some(0.01),
            fault: fault.map(String::from),
            reached_walls: true,
        }
    }

    #[test]
    fn worst_devices_put_faults_first_then_penetration() {
        let rows = vec![
            row(1, 0.5, None),
            row(2, 1.5, None),
            row(3, 0.1, Some("force-model")),
            row(4, 0.9, None),
        ];
        assert_eq!(worst_devices(&rows, 2), vec![3, 2]);
        assert!(rows[0].meets_goals());
        assert!(!rows[2].meets_goals());
        assert!(!row(5, 2.5, None).meets_goals());
        let g = summary_json(&rows);
        assert_eq!(g[0]["devices"], 4);
        assert_eq!(g[0]["faulted"], 1);
        assert_eq!(g[0]["penetration_mm"]["max"], 1.5);
    }

    #[test]
    fn a_device_runs_and_reports_its_row() {
        let controller = Params::default();
        let plant = draw_as_built(&controller, 1);
        let s = run_device(&controller, &plant, Strategy::Impedance, Scenario::Walls, 0.3).unwrap();
        let r = Row::of(1, Strategy::Impedance, Scenario::Walls, false, &s);
        assert!(r.max_penetration_mm.is_finite());
        assert_eq!(r.json()["device_seed"], 1);
        let lubricated = with_friction(&controller, 1, 0.3);
        let d = lubricated.leg_params()[0]
            .motor(&lubricated.motor)
            .dry_friction_nm;
        let d0 = plant.leg_params()[0].motor(&plant.motor).dry_friction_nm;
        assert!((d / d0 - 0.3).abs() < 1e-12);
    }
}
