//! What a run records: one [`Sample`] per control tick, written as
//! `samples.csv`, and the `summary.json` metrics computed from them.
//!
//! The CSV column names are a public interface (documented in the README):
//! keep them stable, add new columns only at the end.

use std::fmt::Write as _;

use delta_proto::StateId;
use serde_json::{json, Value};

/// One control tick of a run, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time since the strategy was activated, s.
    pub t_s: f64,
    /// True platform position (plant), m.
    pub x_m: [f64; 3],
    /// The controller's position reference (the measured estimate for
    /// strategies without one), m (the device's f32).
    pub x_ref_m: [f32; 3],
    /// The device's estimate of the platform position (FK of its encoders),
    /// m (the device's f32).
    pub x_est_m: [f32; 3],
    /// Force the device measured (ADC reading), N (the device's f32).
    pub force_meas_n: [f32; 3],
    /// The controller's force reference, N (the device's f32).
    pub force_ref_n: [f32; 3],
    /// Force the (scripted) user applies to the handle, N.
    pub force_user_n: [f64; 3],
    /// Motor voltages applied to the plant, V.
    pub voltage_v: [f64; 3],
    /// True actuated joint angles, rad.
    pub theta_rad: [f64; 3],
    /// The controller's state (written by [`StateId::name`]).
    pub state: StateId,
}

/// Header of `samples.csv`.
pub const CSV_HEADER: &str = "t_s,x_m,y_m,z_m,x_ref_m,y_ref_m,z_ref_m,x_est_m,y_est_m,z_est_m,\
fx_meas_n,fy_meas_n,fz_meas_n,fx_ref_n,fy_ref_n,fz_ref_n,fx_user_n,fy_user_n,fz_user_n,\
u1_v,u2_v,u3_v,theta1_rad,theta2_rad,theta3_rad,state";

/// Shortest round-trip decimal of `v`; scientific notation outside
/// [1e-4, 1e15) so tiny values stay short. Deterministic.
pub fn fmt_num(out: &mut String, v: f64) {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// [`fmt_num`] for the device's `f32` values: the shortest decimal that
/// round-trips the `f32` (0.01, not 0.009999999776), same notation rule.
pub fn fmt_num32(out: &mut String, v: f32) {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// Renders the samples as CSV text. Numbers use Rust's shortest round-trip
/// formatting ([`fmt_num`]), so the same samples give byte-identical files.
pub fn to_csv(samples: &[Sample]) -> String {
    let mut out = String::with_capacity(samples.len() * 260 + CSV_HEADER.len() + 1);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for s in samples {
        fmt_num(&mut out, s.t_s);
        for &v in &s.x_m {
            out.push(',');
            fmt_num(&mut out, v);
        }
        for group in [&s.x_ref_m, &s.x_est_m, &s.force_meas_n, &s.force_ref_n] {
            for &v in group {
                out.push(',');
                fmt_num32(&mut out, v);
            }
        }
        for group in [&s.force_user_n, &s.voltage_v, &s.theta_rad] {
            for &v in group {
                out.push(',');
                fmt_num(&mut out, v);
            }
        }
        let _ = writeln!(out, ",{}", s.state.name());
    }
    out
}

/// The walls of the scenario, for the contact metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walls {
    /// Height of the horizontal wall, m (contact when z ≤ this).
    pub horizontal_z_m: f64,
    /// Position of the vertical wall, m (contact when y ≥ this).
    pub vertical_y_m: f64,
}

/// Everything `summary.json` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Strategy name.
    pub strategy: String,
    /// First time the platform reaches the horizontal wall, s.
    pub contact_horizontal_s: Option<f64>,
    /// First time the platform reaches the vertical wall, s.
    pub contact_vertical_s: Option<f64>,
    /// Deepest penetration below the horizontal wall, m (0 if never touched).
    pub max_penetration_horizontal_m: f64,
    /// Deepest penetration beyond the vertical wall, m.
    pub max_penetration_vertical_m: f64,
    /// Mean |measured force| over the last `steady_window_s` of the run, N.
    pub steady_contact_force_n: f64,
    /// Largest |U| over all motors and ticks, V.
    pub max_abs_voltage_v: f64,
    /// Fraction of ticks with some |U| at the supply limit.
    pub saturated_time_fraction: f64,
    /// RMS of |x − x_ref| for strategies that impose a position reference,
    /// m; `None` for those that do not (impedance, force).
    pub rms_tracking_error_m: Option<f64>,
    /// Simulated time (homing included) / wall-clock time of the simulation.
    pub real_time_factor: f64,
    /// Simulated time / CPU time of the simulating thread (plant, and the
    /// controller when it runs in-process; not the plots). `None` when the
    /// thread's CPU clock is unavailable. On a shared machine this is the
    /// figure that does not depend on what else runs.
    pub real_time_factor_cpu: Option<f64>,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// First time the controller was in the `fault` state, s (`None`: never).
    /// Contact, voltage and tracking metrics cover the ticks before it only.
    pub fault_time_s: Option<f64>,
}

/// Averaging window of `steady_contact_force_n`, s.
pub const STEADY_WINDOW_S: f64 = 0.2;

/// Computes the metrics of a run.
pub fn summarise(
    strategy: &str,
    samples: &[Sample],
    walls: &Walls,
    supply_v: f64,
    has_position_reference: bool,
    simulated_s: f64,
    wall_time_s: f64,
) -> Summary {
    let mut contact_h = None;
    let mut contact_v = None;
    let (mut pen_h, mut pen_v) = (0.0f64, 0.0f64);
    let mut vmax = 0.0f64;
    let mut saturated = 0usize;
    let mut sq = 0.0;
    let fault_time_s = samples.iter().find(|s| s.state == StateId::Fault).map(|s| s.t_s);
    let active: Vec<&Sample> = samples.iter().take_while(|s| s.state != StateId::Fault).collect();
    for s in &active {
        let dz = walls.horizontal_z_m - s.x_m[2];
        let dy = s.x_m[1] - walls.vertical_y_m;
        if dz >= 0.0 {
            contact_h.get_or_insert(s.t_s);
            pen_h = pen_h.max(dz);
        }
        if dy >= 0.0 {
            contact_v.get_or_insert(s.t_s);
            pen_v = pen_v.max(dy);
        }
        let m = s.voltage_v.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        vmax = vmax.max(m);
        if m >= supply_v * (1.0 - 1e-9) {
            saturated += 1;
        }
        sq += (0..3)
            .map(|k| (s.x_m[k] - f64::from(s.x_ref_m[k])).powi(2))
            .sum::<f64>();
    }
    let duration_s = samples.last().map_or(0.0, |s| s.t_s);
    let tail: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t_s >= duration_s - STEADY_WINDOW_S)
        .collect();
    let steady = if tail.is_empty() {
        0.0
    } else {
        tail.iter()
            .map(|s| {
                s.force_meas_n
                    .iter()
                    .map(|&f| f64::from(f).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / tail.len() as f64
    };
    let n = active.len().max(1) as f64;
    Summary {
        strategy: strategy.to_string(),
        contact_horizontal_s: contact_h,
        contact_vertical_s: contact_v,
        max_penetration_horizontal_m: pen_h,
        max_penetration_vertical_m: pen_v,
        steady_contact_force_n: steady,
        max_abs_voltage_v: vmax,
        saturated_time_fraction: saturated as f64 / n,
        rms_tracking_error_m: has_position_reference.then(|| (sq / n).sqrt()),
        real_time_factor: if wall_time_s > 0.0 {
            simulated_s / wall_time_s
        } else {
            f64::INFINITY
        },
        real_time_factor_cpu: None,
        duration_s,
        fault_time_s,
    }
}

impl Summary {
    /// The `summary.json` object (keys are a public interface).
    pub fn to_json(&self) -> Value {
        json!({
            "strategy": self.strategy,
            "duration_s": self.duration_s,
            "contact_time_s": { "horizontal": self.contact_horizontal_s, "vertical": self.contact_vertical_s },
            "max_penetration_m": { "horizontal": self.max_penetration_horizontal_m, "vertical": self.max_penetration_vertical_m },
            "steady_contact_force_n": self.steady_contact_force_n,
            "max_abs_voltage_v": self.max_abs_voltage_v,
            "saturated_time_fraction": self.saturated_time_fraction,
            "rms_tracking_error_m": self.rms_tracking_error_m,
            "real_time_factor": if self.real_time_factor.is_finite() { json!(self.real_time_factor) } else { Value::Null },
            "real_time_factor_cpu": self.real_time_factor_cpu.filter(|r| r.is_finite()),
            "fault_time_s": self.fault_time_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, z: f64, y: f64, u: f64) -> Sample {
        Sample {
            t_s: t,
            x_m: [0.0, y, z],
            x_ref_m: [0.0, y as f32, (z + 0.001) as f32],
            x_est_m: [0.0, y as f32, z as f32],
            force_meas_n: [0.0, 0.0, 0.7],
            force_ref_n: [0.0; 3],
            force_user_n: [0.0, 0.0, -0.7],
            voltage_v: [u, 0.0, 0.0],
            theta_rad: [1.0; 3],
            state: StateId::Active,
        }
    }

    #[test]
    fn metrics_of_a_simple_run() {
        let walls = Walls {
            horizontal_z_m: 0.086,
            vertical_y_m: 0.01,
        };
        let s = vec![
            sample(0.0, 0.091, 0.0, 1.0),
            sample(0.1, 0.0859, 0.0, 12.0),
            sample(0.2, 0.0858, 0.011, 3.0),
            sample(0.3, 0.0859, 0.0105, 2.0),
        ];
        let m = summarise("impedance", &s, &walls, 12.0, true, 0.3, 0.15);
        assert_eq!(m.contact_horizontal_s, Some(0.1));
        assert_eq!(m.contact_vertical_s, Some(0.2));
        assert!((m.max_penetration_horizontal_m - 0.0002).abs() < 1e-12);
        assert!((m.max_penetration_vertical_m - 0.001).abs() < 1e-12);
        assert_eq!(m.max_abs_voltage_v, 12.0);
        assert_eq!(m.saturated_time_fraction, 0.25);
        // x_ref is the device's f32: 1 mm within f32 rounding of 0.09 m.
        assert!((m.rms_tracking_error_m.unwrap() - 0.001).abs() < 1e-8);
        assert!((m.real_time_factor - 2.0).abs() < 1e-12);
        assert_eq!(m.steady_contact_force_n, f64::from(0.7f32));
        let j = m.to_json();
        assert_eq!(j["contact_time_s"]["horizontal"], json!(0.1));
        let none = summarise("force", &s[..1], &walls, 12.0, false, 0.0, 0.0);
        assert_eq!(none.to_json()["contact_time_s"]["vertical"], Value::Null);
        assert_eq!(none.to_json()["rms_tracking_error_m"], Value::Null);
    }

    #[test]
    fn csv_header_and_rows() {
        let csv = to_csv(&[sample(0.0, 0.091, 0.0, 1.0)]);
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with("t_s,x_m,y_m,z_m"));
        let row = lines.next().unwrap();
        assert_eq!(row.split(',').count(), header.split(',').count());
        assert!(row.ends_with(",active"));
    }
}
