//! `host-sim design`: the dimensional synthesis of section 3.9 and the
//! haptic Pareto sweep (CLI glue over `delta_research`; JSON, text, PNG).

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use delta_research::design::{Constraint, VARIABLES};
use delta_research::evaluate::{Evaluator, Metrics, Objective};
use delta_research::haptic::HapticModel;
use delta_research::optimise::SearchOptions;
use delta_research::pareto::{
    dominates, non_dominated, pareto_sweep, scores, ParetoSweep, PARETO_OBJECTIVES,
};
use delta_research::synthesis::{coarse_grid, synthesise, Synthesis};
use plotters::prelude::*;
use serde_json::{json, Value};

use crate::cli::DesignArgs;
use crate::cpu_time::{Clock, CpuTimer};
use crate::error::HostError;
use crate::params::Params;
use crate::Report;

/// The metrics of one design as a JSON object (haptic keys null when the
/// required sphere does not fit).
pub fn design_json(m: &Metrics) -> Value {
    let d = &m.design;
    let h = m.haptic.as_ref();
    let hv = |f: fn(&delta_research::haptic::HapticMetrics) -> f64| h.map_or(Value::Null, |h| json!(f(h)));
    json!({
        "lower_arm_m": d.lower_arm_m,
        "rod_m": d.rod_m,
        "platform_side_m": d.platform_side_m,
        "base_side_m": d.base_side_m,
        "base_minus_platform_m": d.base_side_m - d.platform_side_m,
        "isotropy_index_m3": m.isotropy_index_m3,
        "workspace_m3": m.workspace_m3,
        "working_mode_volume_m3": m.working_mode_volume_m3,
        "dexterity_index_m3": m.dexterity_index_m3,
        "mean_isotropy": if m.workspace_m3 > 0.0 { m.isotropy_index_m3 / m.workspace_m3 } else { 0.0 },
        "required_workspace_centre_z_m": hv(|h| h.centre_z_m),
        "min_inverse_condition": hv(|h| h.min_inverse_condition),
        "continuous_force_n": hv(|h| h.continuous_force_n),
        "continuous_force_net_n": hv(|h| h.continuous_force_net_n),
        "apparent_inertia_kg": hv(|h| h.apparent_inertia_kg),
        "friction_n": hv(|h| h.friction_n),
        "damping_n_s_per_m": hv(|h| h.damping_n_s_per_m),
        "wall_stiffness_n_per_m": hv(|h| h.wall_stiffness_n_per_m),
        "gravity_torque_nm": hv(|h| h.gravity_torque_nm),
        "feasible": m.feasible(),
        "violated_constraints": names(&m.violated),
    })
}

fn names(cs: &[Constraint]) -> Vec<String> {
    cs.iter().map(ToString::to_string).collect()
}

/// `host-sim design [--grid N] [--objective O] [--estimator E] [--pareto [--out DIR]]`.
pub fn run(p: &Params, a: &DesignArgs, show_progress: bool) -> Result<Report, HostError> {
    let estimator = a.estimator;
    let haptic = HapticModel::new(
        p.motor,
        p.inertia,
        &p.geometry,
        p.world.gravity_m_per_s2,
        &p.design,
    );
    let ev = Evaluator::new(
        p.design,
        estimator,
        a.grid as usize,
        p.geometry.rod_spacing_m,
        haptic,
    );
    if a.pareto {
        return pareto(&ev, &a.out, show_progress);
    }
    let obj = a.objective;
    let started = Instant::now();
    let cpu = CpuTimer::start(Clock::Process);
    let mut last = 0;
    let s = synthesise(&ev, obj, &SearchOptions::default(), |n| {
        if show_progress && n >= last + 50 {
            last = n;
            crate::progress::update(format_args!("design: {n} evaluations"));
        }
    })
    .map_err(|e| HostError::input(format!("design: {e} (check the [design] constraints)")))?;
    if show_progress {
        crate::progress::finish(format_args!("design: {} evaluations, done", s.evaluations));
    }
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu.elapsed_s();
    Ok(report(&ev, &s, wall_s, cpu_s))
}

fn report(ev: &Evaluator, s: &Synthesis, wall_s: f64, cpu_s: Option<f64>) -> Report {
    let rate = s.evaluations as f64 / wall_s.max(1e-9);
    let noise_key = s.noise.metric.key();
    let json = json!({
        "objective": s.objective.name(),
        "estimator": ev.estimator.name(),
        "optimum": design_json(&s.optimum),
        "active_constraints": names(&s.active),
        "nearly_active_constraints": names(&s.nearly_active),
        "dissertation_design": design_json(&s.dissertation),
        "grid": ev.grid,
        "coarse_grid": coarse_grid(ev.grid),
        "evaluations": s.evaluations,
        "coarse_evaluations": s.coarse_evaluations,
        "final_step_m": VARIABLES.iter().zip(s.final_step_m).map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "grid_noise": {
            "metric": noise_key,
            "samples": s.noise.samples,
            "mean_m3": s.noise.mean_m3,
            "std_m3": s.noise.std_m3,
            "relative_std": s.noise.relative_std,
        },
        "wall_time_s": wall_s,
        "cpu_time_s": cpu_s,
        "evaluations_per_s": rate,
    });
    let mut t = String::new();
    let sense = if s.objective.maximised() {
        "maximise"
    } else {
        "minimise"
    };
    let _ = writeln!(
        t,
        "design: {sense} {} ({} estimator, grid {}^3, lattice stage on {}^3)",
        s.objective.key(),
        ev.estimator.name(),
        ev.grid,
        coarse_grid(ev.grid)
    );
    let cpu = cpu_s.map_or(String::new(), |c| format!(", {c:.1} s CPU"));
    let _ = writeln!(
        t,
        "{} evaluations ({} on the coarse grid) in {wall_s:.1} s wall{cpu}: {rate:.0} evaluations/s",
        s.evaluations, s.coarse_evaluations
    );
    let _ = writeln!(t, "{:<32}{:>14}{:>14}", "", "optimum", "dissertation");
    let (o, d) = (design_json(&s.optimum), design_json(&s.dissertation));
    for key in [
        "lower_arm_m",
        "rod_m",
        "platform_side_m",
        "base_side_m",
        "base_minus_platform_m",
        "isotropy_index_m3",
        "workspace_m3",
        "working_mode_volume_m3",
        "dexterity_index_m3",
        "required_workspace_centre_z_m",
        "continuous_force_n",
        "continuous_force_net_n",
        "apparent_inertia_kg",
        "friction_n",
        "wall_stiffness_n_per_m",
    ] {
        let f = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.5e}"));
        let _ = writeln!(t, "{key:<32}{:>14}{:>14}", f(&o[key]), f(&d[key]));
    }
    let list = |cs: &[Constraint]| {
        if cs.is_empty() {
            "none".to_string()
        } else {
            names(cs).join(", ")
        }
    };
    let _ = writeln!(t, "active constraints: {}", list(&s.active));
    let _ = writeln!(
        t,
        "nearly active (objective flat within the grid noise): {}",
        list(&s.nearly_active)
    );
    if !s.dissertation.feasible() {
        let _ = writeln!(
            t,
            "the dissertation's design violates: {}",
            list(&s.dissertation.violated)
        );
    }
    let _ = writeln!(
        t,
        "grid noise of {noise_key}: {:.2e} m^3 ({:.1e} relative, {} lattices)",
        s.noise.std_m3, s.noise.relative_std, s.noise.samples
    );
    Report { json, text: t }
}

// ---- Pareto sweep -------------------------------------------------------------

fn pareto(ev: &Evaluator, out: &Path, show_progress: bool) -> Result<Report, HostError> {
    // The output directory first: a bad --out fails before the sweep.
    std::fs::create_dir_all(out).map_err(|e| HostError::io(out, e))?;
    let started = Instant::now();
    let cpu = CpuTimer::start(Clock::Process);
    let step = std::sync::atomic::AtomicUsize::new(0);
    let sweep = pareto_sweep(ev, |k, n| {
        let pct = k * 100 / n.max(1);
        if show_progress && pct >= step.load(std::sync::atomic::Ordering::Relaxed) + 10 {
            step.store(pct, std::sync::atomic::Ordering::Relaxed);
            crate::progress::update(format_args!("pareto: {k}/{n} designs"));
        }
    });
    if show_progress {
        crate::progress::finish(format_args!("pareto: {} designs, done", sweep.evaluated));
    }
    if sweep.designs.is_empty() {
        return Err(HostError::input(format!(
            "pareto: none of the {} swept designs satisfies the [design] constraints",
            sweep.evaluated
        )));
    }
    let dissertation = ev.evaluate(&delta_research::design::Design::dissertation());
    let dominated_by = scores(&dissertation).map_or(0, |ds| {
        sweep
            .designs
            .iter()
            .filter_map(scores)
            .filter(|s| dominates(s, &ds))
            .count()
    });
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu.elapsed_s();
    let front: Vec<Value> = sweep
        .designs
        .iter()
        .zip(&sweep.on_front)
        .filter(|(_, f)| **f)
        .map(|(m, _)| design_json(m))
        .collect();
    let mut dj = design_json(&dissertation);
    dj["dominated_by"] = json!(dominated_by);
    let objectives: Vec<Value> = PARETO_OBJECTIVES
        .iter()
        .map(|o| json!({"key": o.key(), "sense": if o.maximised() { "max" } else { "min" }}))
        .collect();
    let summary = json!({
        "objectives": objectives,
        "estimator": ev.estimator.name(),
        "grid": ev.grid,
        "evaluations": sweep.evaluated,
        "feasible_designs": sweep.designs.len(),
        "violations": sweep.violations.iter().map(|(c, n)| json!({"constraint": c.to_string(), "designs": n})).collect::<Vec<_>>(),
        "front": front,
        "dissertation_design": dj,
        "wall_time_s": wall_s,
        "cpu_time_s": cpu_s,
        "evaluations_per_s": sweep.evaluated as f64 / wall_s.max(1e-9),
    });
    let json_path = out.join("pareto.json");
    let png_path = out.join("pareto.png");
    let replaced: Vec<String> = [&json_path, &png_path]
        .iter()
        .filter(|p| p.exists())
        .map(|p| p.display().to_string())
        .collect();
    let mut file = summary.clone();
    file["designs"] = Value::Array(
        sweep
            .designs
            .iter()
            .zip(&sweep.on_front)
            .map(|(m, f)| {
                let mut v = design_json(m);
                v["on_front"] = json!(f);
                v
            })
            .collect(),
    );
    let text = serde_json::to_string_pretty(&file).unwrap_or_default();
    std::fs::write(&json_path, text + "\n").map_err(|e| HostError::io(&json_path, e))?;
    plot(&png_path, &sweep, &dissertation, ev)?;
    let mut summary = summary;
    summary["out"] = json!(out.display().to_string());
    summary["files"] = json!([json_path.display().to_string(), png_path.display().to_string()]);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "pareto: {} designs swept ({} feasible, {} on the front) in {wall_s:.1} s wall{}",
        sweep.evaluated,
        sweep.designs.len(),
        front_len(&sweep),
        cpu_s.map_or(String::new(), |c| format!(", {c:.1} s CPU"))
    );
    let _ = writeln!(
        t,
        "objectives: isotropy_index_m3 (max), continuous_force_n (max), apparent_inertia_kg (min), friction_n (min), wall_stiffness_n_per_m (max)"
    );
    for (c, n) in &sweep.violations {
        let _ = writeln!(t, "  {n} designs violate {c}");
    }
    let _ = writeln!(
        t,
        "the dissertation's design is dominated by {dominated_by} swept design(s)"
    );
    let _ = writeln!(t, "wrote {} and {}", json_path.display(), png_path.display());
    if !replaced.is_empty() {
        let _ = writeln!(t, "(replaced the previous {})", replaced.join(" and "));
    }
    Ok(Report {
        json: summary,
        text: t,
    })
}

fn front_len(s: &ParetoSweep) -> usize {
    s.on_front.iter().filter(|f| **f).count()
}

/// The 2×2 panels of the Pareto plot: (x metric, y metric).
const PANELS: [(Objective, Objective); 4] = [
    (Objective::Force, Objective::Isotropy),
    (Objective::Force, Objective::Inertia),
    (Objective::Force, Objective::Friction),
    (Objective::Inertia, Objective::Wall),
];

fn label(o: Objective) -> &'static str {
    match o {
        Objective::Isotropy => "isotropy index η (m³, max)",
        Objective::Force => "continuous force (N, max)",
        Objective::Inertia => "apparent inertia (kg, min)",
        Objective::Friction => "dry friction (N, min)",
        Objective::Wall => "stable wall 2b/T (N/m, max)",
        _ => o.key(),
    }
}

/// Axis tick text: plain decimals in [0.01, 1e5), otherwise scientific.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (0.01..1e5).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).clamp(0, 4) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.2e}")
    }
}

fn bounds(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(hi.abs() * 1e-6).max(1e-12);
    (lo - pad, hi + pad)
}

/// Writes the Pareto PNG: four trade-off panels; grey all feasible swept
/// designs, blue the five-objective front, a black line the two-objective
/// front of the panel, red the dissertation's design.
fn plot(
    path: &Path,
    s: &ParetoSweep,
    dissertation: &Metrics,
    ev: &Evaluator,
) -> Result<(), crate::plots::PlotError> {
    crate::plots::ensure_font();
    let err = crate::plots::PlotError::at(path);
    let root = BitMapBackend::new(path, (1400, 1100)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(80);
    let r = ev.config.required_workspace_radius_m * 1e3;
    let grey = RGBColor(170, 170, 170);
    let blue = RGBColor(0, 90, 200);
    let red = RGBColor(210, 30, 30);
    top.draw_text(
        &format!(
            "Pareto front: {} feasible designs (a_1, a_2, L_B - L_P swept), metrics over a sphere of {r:.0} mm radius, grid {}^3",
            s.designs.len(),
            ev.grid
        ),
        &("sans-serif", 22).into_text_style(&top),
        (20, 12),
    )
    .map_err(err)?;
    let legend = ("sans-serif", 17).into_text_style(&top);
    let mut x = 30;
    for (text, colour, triangle) in [
        ("feasible design", grey, false),
        ("on the five-objective front", blue, false),
        ("dissertation's design (0.063, 0.087, 0.07, 0.12)", red, true),
    ] {
        if triangle {
            top.draw(&TriangleMarker::new((x, 56), 9, colour.filled()))
                .map_err(err)?;
        } else {
            top.draw(&Circle::new((x, 56), 5, colour.filled())).map_err(err)?;
        }
        top.draw_text(text, &legend, (x + 14, 47)).map_err(err)?;
        x += 24 + 9 * text.len() as i32;
    }
    top.draw(&PathElement::new(
        vec![(x, 56), (x + 26, 56)],
        BLACK.stroke_width(2),
    ))
    .map_err(err)?;
    top.draw_text("two-objective front of the panel", &legend, (x + 34, 47))
        .map_err(err)?;
    for (area, (xo, yo)) in body.split_evenly((2, 2)).iter().zip(PANELS) {
        let pts: Vec<(f64, f64, bool)> = s
            .designs
            .iter()
            .zip(&s.on_front)
            .filter_map(|(m, f)| Some((xo.value(m)?, yo.value(m)?, *f)))
            .collect();
        let dis = xo.value(dissertation).zip(yo.value(dissertation));
        let (x0, x1) = bounds(pts.iter().map(|p| p.0).chain(dis.map(|d| d.0)));
        let (y0, y1) = bounds(pts.iter().map(|p| p.1).chain(dis.map(|d| d.1)));
        let mut chart = ChartBuilder::on(area)
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(label(xo))
            .y_desc(label(yo))
            .label_style(("sans-serif", 14))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| !p.2)
                    .map(|p| Circle::new((p.0, p.1), 3, grey.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| p.2)
                    .map(|p| Circle::new((p.0, p.1), 4, blue.filled())),
            )
            .map_err(err)?;
        // The two-objective front of this panel, as a line.
        let sign = |o: Objective| if o.maximised() { 1.0 } else { -1.0 };
        let sc: Vec<Vec<f64>> = pts.iter().map(|p| vec![sign(xo) * p.0, sign(yo) * p.1]).collect();
        let mut line: Vec<(f64, f64)> = pts
            .iter()
            .zip(non_dominated(&sc))
            .filter(|(_, f)| *f)
            .map(|(p, _)| (p.0, p.1))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line, BLACK.stroke_width(2)))
            .map_err(err)?;
        if let Some((dx, dy)) = dis {
            chart
                .draw_series([TriangleMarker::new((dx, dy), 11, red.filled())])
                .map_err(err)?;
        }
    }
    root.present().map_err(err)
}
