//! `host-sim stability`: the arguments, progress, JSON, table and PNG map
//! of the stability sweep of [`delta_research::stability`] (the criterion,
//! the bounds and the simulated points are documented there). The sweep
//! runs on the [`rig`] of the parameters: the controller of `--params` and
//! the plant of `--plant`/`--as-built` (else the controller's model).

use std::path::{Path, PathBuf};
use std::time::Instant;

use delta_research::stability::{
    self as research, HandCheck, Outcome, Rig, BISECTIONS, HAND_CHECK_S, MAX_LIMIT_CYCLE_M, MAX_RIPPLE_N_RMS,
    WALL_Z_M, WINDOW_S,
};
pub use delta_research::stability::{Grip, Settings, Sweep};
use plotters::prelude::*;
use serde_json::{json, Value};

use crate::cli::StabilityArgs;
use crate::cpu_time::{Clock, CpuTimer};
use crate::error::{HostError, Result};
use crate::params::Params;
use crate::plots::PlotError;
use crate::run::{device_config, sim_config};
use crate::Report;

/// The sweep's device for `params`: the plant of [`sim_config`] and the
/// controller of [`device_config`] (their rates and seeds are set per
/// point), the controller's spec and geometry for the bounds.
pub fn rig(params: &Params) -> Rig {
    Rig {
        sim: sim_config(params, 1000.0, 1),
        device: device_config(params, 1000.0),
        spec: params.device_spec(),
        geometry: params.model().geometry,
    }
}

/// Runs the sweep on the [`rig`] of `params` (in parallel), with progress
/// on stderr when `progress`.
pub fn sweep(params: &Params, s: &Settings, progress: bool) -> Result<Sweep> {
    let report = |d: usize, total: usize| {
        if progress && (d % 20 == 0 || d == total) {
            crate::progress::update(format_args!("  stability: {d}/{total} points"));
        }
    };
    let sw = research::sweep(&rig(params), s, &report)?;
    if progress {
        crate::progress::end();
    }
    Ok(sw)
}

fn outcome_json(o: &Outcome) -> Value {
    json!({
        "rate_hz": o.point.rate_hz,
        "grip": o.point.grip.name(),
        "passivity": o.point.passivity,
        "damping_n_s_per_m": o.point.damping_n_s_per_m,
        "stiffness_n_per_m": o.point.stiffness_n_per_m,
        "stable": o.stable,
        "peak_to_peak_m": o.peak_to_peak_m,
        "penetration_m": o.penetration_m,
        "force_n": o.force_n,
        "force_peak_to_peak_n": o.force_peak_to_peak_n,
        "force_ripple_n_rms": o.force_ripple_n_rms,
        "slope_n_per_m": o.slope_n_per_m(),
        "passivity_dissipated_j": o.dissipated_j,
        "faulted": o.faulted,
    })
}

fn hand_json(h: &HandCheck) -> Value {
    json!({
        "strategy": h.strategy.name(),
        "grip": h.grip.name(),
        "passivity": h.passivity,
        "stable": h.stable,
        "peak_to_peak_m": h.peak_to_peak_m,
        "force_ripple_n_rms": h.force_ripple_n_rms,
        "force_n": h.force_n,
        "penetration_m": h.penetration_m,
        "faulted": h.faulted,
    })
}

/// The sweep's settings from the `stability` arguments `a`, checked
/// (the stiffness grid is log-spaced).
pub fn settings(a: &StabilityArgs) -> Result<Settings> {
    for &r in &a.rates_hz {
        if !(r.is_finite() && (1000.0..=8000.0).contains(&r)) {
            return Err(HostError::input(format!(
                "--rates: each rate must be in [1000, 8000] Hz, got {r}"
            )));
        }
    }
    if a.rates_hz.is_empty() || a.damping_n_s_per_m.is_empty() {
        return Err(HostError::input(
            "--rates and --damping need at least one value each",
        ));
    }
    for &b in &a.damping_n_s_per_m {
        if !(b.is_finite() && (0.0..=1000.0).contains(&b)) {
            return Err(HostError::input(format!(
                "--damping: each value must be in [0, 1000] N·s/m, got {b}"
            )));
        }
    }
    if !(a.min_stiffness_n_per_m.is_finite()
        && a.min_stiffness_n_per_m > 0.0
        && a.max_stiffness_n_per_m.is_finite()
        && a.max_stiffness_n_per_m > a.min_stiffness_n_per_m
        && a.max_stiffness_n_per_m <= 1e6)
    {
        return Err(HostError::input(format!(
            "need 0 < --min-stiffness < --max-stiffness <= 1e6 N/m, got {} and {}",
            a.min_stiffness_n_per_m, a.max_stiffness_n_per_m
        )));
    }
    if !(a.duration_s.is_finite() && (2.0 * WINDOW_S..=10.0).contains(&a.duration_s)) {
        return Err(HostError::input(format!(
            "--duration must be in [{}, 10] s, got {}",
            2.0 * WINDOW_S,
            a.duration_s
        )));
    }
    let n = a.points as usize;
    let ratio = (a.max_stiffness_n_per_m / a.min_stiffness_n_per_m).ln();
    let stiffnesses = (0..n)
        .map(|i| a.min_stiffness_n_per_m * (ratio * i as f64 / (n - 1) as f64).exp())
        .collect();
    Ok(Settings {
        rates_hz: a.rates_hz.clone(),
        dampings_n_s_per_m: a.damping_n_s_per_m.clone(),
        stiffnesses_n_per_m: stiffnesses,
        duration_s: a.duration_s,
        seed: a.seed,
        hand_checks: !a.no_hand_checks,
    })
}

/// Wall and CPU time of a sweep, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Wall time, s.
    pub wall_s: f64,
    /// CPU time of the process, s.
    pub cpu_s: f64,
}

/// The sweep's row of (`rate_hz`, `grip`, `passivity`).
fn row(
    sw: &Sweep,
    rate_hz: f64,
    grip: Grip,
    passivity: bool,
) -> Option<&(f64, Grip, bool, f64, Option<Outcome>)> {
    sw.rows
        .iter()
        .find(|r| r.0 == rate_hz && r.1 == grip && r.2 == passivity)
}

/// The `stability --json` object (keys of the issue first).
pub fn to_json(sw: &Sweep, s: &Settings, png: &Path, time: Timing) -> Value {
    let top = s.rates_hz.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pick = |pc: bool| row(sw, top, Grip::Firm, pc).map_or(0.0, |r| r.3);
    let rows: Vec<Value> = sw
        .rows
        .iter()
        .map(|(rate, grip, pc, k, o)| {
            json!({
                "rate_hz": rate,
                "grip": grip.name(),
                "passivity": pc,
                "max_stable_stiffness_n_per_m": k,
                "slope_n_per_m": o.and_then(|o| o.slope_n_per_m()),
            })
        })
        .collect();
    let bounds: Vec<Value> = s
        .rates_hz
        .iter()
        .map(|&r| {
            json!({
                "rate_hz": r,
                "colgate_n_per_m": sw.losses.colgate_n_per_m(r),
                "abbott_okamura_n_per_m": sw.losses.abbott_okamura_n_per_m(r),
            })
        })
        .collect();
    json!({
        "rows": rows,
        "bounds": bounds,
        "max_stable_stiffness_n_per_m": pick(false),
        "max_stable_stiffness_passivity_n_per_m": pick(true),
        "colgate_n_per_m": sw.losses.colgate_n_per_m(top),
        "platform": {
            "damping_n_s_per_m": sw.losses.damping_n_s_per_m,
            "coulomb_friction_n": sw.losses.coulomb_n,
            "quantum_m": sw.losses.quantum_m,
        },
        "criterion": {
            "window_s": WINDOW_S,
            "max_peak_to_peak_m": MAX_LIMIT_CYCLE_M,
            "max_force_ripple_n_rms": MAX_RIPPLE_N_RMS,
        },
        "grid": {
            "stiffness_n_per_m": s.stiffnesses_n_per_m,
            "damping_n_s_per_m": s.dampings_n_s_per_m,
            "rates_hz": s.rates_hz,
            "duration_s": s.duration_s,
            "bisections": BISECTIONS,
        },
        "points": sw.outcomes.iter().map(outcome_json).collect::<Vec<_>>(),
        "hand_checks": sw.hands.iter().map(hand_json).collect::<Vec<_>>(),
        "run_time_s": time.wall_s,
        "cpu_time_s": time.cpu_s,
        "png": png.display().to_string(),
    })
}

/// The table for people.
pub fn to_text(sw: &Sweep, s: &Settings, png: &Path, time: Timing) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "platform at (0, 0, {WALL_Z_M}) m along +Z: b = {:.3} N·s/m, f_c = {:.3} N, Δ = {:.1} µm",
        sw.losses.damping_n_s_per_m,
        sw.losses.coulomb_n,
        sw.losses.quantum_m * 1e6
    );
    let _ = writeln!(
        t,
        "{:>7} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "rate_Hz", "grip", "K_max", "K_max_pc", "pc/colg", "slope_pc", "colgate", "abbott", "K/colg"
    );
    for &rate in &s.rates_hz {
        for grip in Grip::ALL {
            let k = row(sw, rate, grip, false).map_or(0.0, |r| r.3);
            let pc = row(sw, rate, grip, true);
            let kp = pc.map_or(0.0, |r| r.3);
            let slope = pc.and_then(|r| r.4).and_then(|o| o.slope_n_per_m());
            let c = sw.losses.colgate_n_per_m(rate);
            let _ = writeln!(
                t,
                "{:>7} {:>6} {:>10.0} {:>10.0} {:>10.2} {:>10} {:>10.0} {:>10.0} {:>10.2}",
                rate,
                grip.name(),
                k,
                kp,
                kp / c,
                slope.map_or("-".into(), |v| format!("{v:.0}")),
                c,
                sw.losses.abbott_okamura_n_per_m(rate),
                k / c
            );
        }
    }
    let _ = writeln!(
        t,
        "every strategy pressed on the wall by the hand (1 kHz, {HAND_CHECK_S} s; ripple N rms, p2p µm):"
    );
    for h in &sw.hands {
        let _ = writeln!(
            t,
            "  {:<16} {:<6} pc={:<5} {:<8} ripple {:.4}  p2p {:>7.1}  F {:.2} N",
            h.strategy.name(),
            h.grip.name(),
            h.passivity,
            if h.stable { "stable" } else { "UNSTABLE" },
            h.force_ripple_n_rms,
            h.peak_to_peak_m * 1e6,
            h.force_n
        );
    }
    let _ = writeln!(
        t,
        "{} points in {:.1} s wall, {:.1} s CPU; map: {}",
        sw.outcomes.len(),
        time.wall_s,
        time.cpu_s,
        png.display()
    );
    t
}

/// The PNG map: per grip, the largest stable stiffness against the rate,
/// with and without passivity control, and the two bounds.
pub fn plot(sw: &Sweep, s: &Settings, path: &Path) -> Result<(), PlotError> {
    crate::plots::ensure_font();
    let err = PlotError::at(path);
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(50);
    top.titled(
        "Largest stable wall stiffness (impedance, hand on the wall) vs loop rate",
        ("sans-serif", 24),
    )
    .map_err(err)?;
    let r_lo = s.rates_hz.iter().copied().fold(f64::INFINITY, f64::min) / 1.3;
    let r_hi = s.rates_hz.iter().copied().fold(f64::NEG_INFINITY, f64::max) * 1.3;
    let k_lo = s.stiffnesses_n_per_m[0] / 2.0;
    let k_hi = s.stiffnesses_n_per_m[s.stiffnesses_n_per_m.len() - 1]
        .max(sw.losses.colgate_n_per_m(r_hi / 1.3))
        * 1.5;
    for (area, grip) in body.split_evenly((1, 3)).iter().zip(Grip::ALL) {
        let mut chart = ChartBuilder::on(area)
            .margin(14)
            .caption(format!("grip: {}", grip.name()), ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((r_lo..r_hi).log_scale(), (k_lo..k_hi).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .x_desc("loop rate, Hz")
            .y_desc("K, N/m")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(err)?;
        let series = |pc: bool| -> Vec<(f64, f64)> {
            s.rates_hz
                .iter()
                .map(|&r| (r, row(sw, r, grip, pc).map_or(k_lo, |x| x.3.max(k_lo))))
                .collect()
        };
        let colgate: Vec<(f64, f64)> = s
            .rates_hz
            .iter()
            .map(|&r| (r, sw.losses.colgate_n_per_m(r)))
            .collect();
        let abbott: Vec<(f64, f64)> = s
            .rates_hz
            .iter()
            .map(|&r| (r, sw.losses.abbott_okamura_n_per_m(r)))
            .collect();
        let top = s.stiffnesses_n_per_m[s.stiffnesses_n_per_m.len() - 1];
        let ceiling = vec![(r_lo, top), (r_hi, top)];
        let lines = [
            ("largest K swept", RGBColor(150, 150, 150), ceiling, 1),
            (
                "stable, no passivity control",
                RGBColor(0, 90, 200),
                series(false),
                6,
            ),
            (
                "stable, passivity control",
                RGBColor(200, 40, 40),
                series(true),
                2,
            ),
            ("Colgate 2b/T", RGBColor(60, 60, 60), colgate, 1),
            ("Abbott-Okamura", RGBColor(20, 150, 60), abbott, 1),
        ];
        for (label, colour, pts, width) in lines {
            let style = ShapeStyle::from(colour).stroke_width(width);
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// `host-sim stability`.
pub fn run(params: &Params, a: &StabilityArgs, progress: bool) -> Result<Report> {
    let s = settings(a)?;
    let out: PathBuf = a.out.clone();
    std::fs::create_dir_all(&out).map_err(|e| HostError::io(&out, e))?;
    if progress {
        eprintln!(
            "stability: {} rates × 3 grips × 2 × {} dampings × {} stiffnesses, {} s each, on {} threads",
            s.rates_hz.len(),
            s.dampings_n_s_per_m.len(),
            s.stiffnesses_n_per_m.len(),
            s.duration_s,
            rayon::current_num_threads()
        );
    }
    let started = Instant::now();
    let cpu = CpuTimer::start(Clock::Process);
    let sw = sweep(params, &s, progress)?;
    let time = Timing {
        wall_s: started.elapsed().as_secs_f64(),
        cpu_s: cpu.elapsed_s().unwrap_or(0.0),
    };
    let png = out.join("stability.png");
    plot(&sw, &s, &png)?;
    let json = to_json(&sw, &s, &png, time);
    let path = out.join("stability.json");
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    std::fs::write(&path, text + "\n").map_err(|e| HostError::io(&path, e))?;
    Ok(Report {
        text: to_text(&sw, &s, &png, time),
        json,
    })
}
