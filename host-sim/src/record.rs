//! What a run records: one [`Sample`] per control tick, written as
//! `samples.csv`, the `summary.json` metrics computed from them, and the
//! whole [`RunResult`] (extremes, what injected faults did).
//!
//! The CSV column names are a public interface (documented in the README):
//! keep them stable, add new columns only at the end.

use std::fmt::Write as _;

use delta_core::kinematics::inverse_kinematics;
use delta_core::Geometry;
use delta_link::inject::Injected;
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
    /// True force at the handle (the plant's ideal force-sensor reading
    /// k_s (q_s − x) before the ADC, what the hand feels), N. Not in
    /// `samples.csv`; the ripple metric's signal.
    pub force_handle_n: [f64; 3],
    /// Energy the device's passivity controller has dissipated since the
    /// law was enabled, J (the device's f32). Not in `samples.csv`.
    pub passivity_dissipated_j: f32,
    /// The device's fault flags ([`delta_proto::FaultCode`] bits) at this
    /// tick. Not in `samples.csv`; `summary.json`'s `fault`.
    pub fault_flags: u32,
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

/// Where a position reference is physical: the platform can reach it with
/// every actuated joint inside the mechanical stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceWorkspace {
    /// The mechanism's geometry.
    pub geometry: Geometry<f64>,
    /// Lower mechanical stop of every actuated joint, rad.
    pub lower_stop_rad: f64,
    /// Upper mechanical stop, rad.
    pub upper_stop_rad: f64,
}

impl ReferenceWorkspace {
    /// Whether `x_m` has an inverse kinematics solution with θ within the
    /// stops.
    pub fn contains(&self, x_m: &[f64; 3]) -> bool {
        let x = delta_core::nalgebra::Vector3::from(*x_m);
        inverse_kinematics(&self.geometry, &x).is_ok_and(|theta| {
            theta
                .iter()
                .all(|&q| (self.lower_stop_rad..=self.upper_stop_rad).contains(&q))
        })
    }
}

/// What the metrics of a run need to know besides its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunContext {
    /// The scenario's walls.
    pub walls: Walls,
    /// Where references are physical.
    pub workspace: ReferenceWorkspace,
    /// Supply voltage (the saturation level), V.
    pub supply_v: f64,
    /// Whether the strategy imposes a position reference (so that the
    /// tracking error means something).
    pub has_position_reference: bool,
}

pub use delta_research::signal::{high_pass, RIPPLE_CUTOFF_HZ};

/// Samples after each change of the contact state left out of the ripple
/// metric, s (one period of the 50 Hz cut-off: the impact transient).
pub const RIPPLE_SETTLE_S: f64 = 0.02;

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
    /// The wire name ([`delta_proto::FaultCode::name`]) of the fault that
    /// ended the strategy's run, at [`Summary::fault_time_s`] (several,
    /// comma-separated, when more than one flag rose on that tick); `None`:
    /// no fault.
    pub fault: Option<String>,
    /// RMS of the handle force above [`RIPPLE_CUTOFF_HZ`] (second-order
    /// Butterworth high-pass, each axis, the vector's norm) over the ticks
    /// in contact with a wall, leaving out [`RIPPLE_SETTLE_S`] after each
    /// change of the contact state, N (`None`: never in steady contact).
    pub force_ripple_n_rms: Option<f64>,
    /// Time the position reference spent outside the
    /// [`ReferenceWorkspace`], s.
    pub reference_out_of_workspace_s: f64,
    /// Energy the passivity controller dissipated over the run, J.
    pub passivity_dissipated_j: f64,
}

/// Averaging window of `steady_contact_force_n`, s.
pub const STEADY_WINDOW_S: f64 = 0.2;

/// [`Summary::force_ripple_n_rms`] of `samples` (the ticks before a fault).
fn force_ripple(samples: &[&Sample], walls: &Walls) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    let dt = samples[1].t_s - samples[0].t_s;
    let hp: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            let x: Vec<f64> = samples.iter().map(|s| s.force_handle_n[k]).collect();
            high_pass(&x, dt, RIPPLE_CUTOFF_HZ)
        })
        .collect();
    let mut since_change = f64::NEG_INFINITY;
    let mut last_case = None;
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, s) in samples.iter().enumerate() {
        let case = (s.x_m[2] <= walls.horizontal_z_m, s.x_m[1] >= walls.vertical_y_m);
        if last_case != Some(case) {
            since_change = s.t_s;
            last_case = Some(case);
        }
        if (case.0 || case.1) && s.t_s - since_change >= RIPPLE_SETTLE_S {
            sum += (0..3).map(|k| hp[k][i].powi(2)).sum::<f64>();
            n += 1;
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// The wire names of the faults in `flags`, comma-separated ("unknown"
/// for a Fault state without a known flag).
pub fn fault_wire_names(flags: u32) -> String {
    let names: Vec<&str> = delta_proto::FaultCode::from_flags(flags)
        .map(|c| c.name())
        .collect();
    if names.is_empty() {
        "unknown".into()
    } else {
        names.join(",")
    }
}

/// Computes the metrics of a run.
pub fn summarise(
    strategy: &str,
    samples: &[Sample],
    context: &RunContext,
    simulated_s: f64,
    wall_time_s: f64,
) -> Summary {
    let walls = &context.walls;
    let supply_v = context.supply_v;
    let has_position_reference = context.has_position_reference;
    let mut contact_h = None;
    let mut contact_v = None;
    let (mut pen_h, mut pen_v) = (0.0f64, 0.0f64);
    let mut vmax = 0.0f64;
    let mut saturated = 0usize;
    let mut sq = 0.0;
    let first_fault = samples.iter().find(|s| s.state == StateId::Fault);
    let fault_time_s = first_fault.map(|s| s.t_s);
    let fault = first_fault.map(|s| fault_wire_names(s.fault_flags));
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
    let period_s = if samples.len() > 1 {
        samples[1].t_s - samples[0].t_s
    } else {
        0.0
    };
    let outside = active
        .iter()
        .filter(|s| !context.workspace.contains(&s.x_ref_m.map(f64::from)))
        .count();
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
        fault,
        force_ripple_n_rms: force_ripple(&active, walls),
        reference_out_of_workspace_s: outside as f64 * period_s,
        passivity_dissipated_j: samples
            .last()
            .map_or(0.0, |s| f64::from(s.passivity_dissipated_j)),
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
            "fault": self.fault,
            "force_ripple_n_rms": self.force_ripple_n_rms,
            "reference_out_of_workspace_s": self.reference_out_of_workspace_s,
            "passivity_dissipated_j": self.passivity_dissipated_j,
        })
    }
}

/// What the injected faults did in a run (`--faults`).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultOutcome {
    /// The faults, as a SPEC.
    pub spec: String,
    /// What the link's injector did, if the run had one.
    pub injected: Option<Injected>,
    /// Recoveries the host went through (ClearFault, Home, Enable).
    pub recoveries: u32,
    /// The first time, s after activation, the device was in Fault.
    pub first_device_fault_s: Option<f64>,
    /// The first time, s after activation (negative: before it), the
    /// link's injector did something.
    pub first_injected_s: Option<f64>,
    /// The first time, s after activation (negative: before it), the
    /// host's link counters (retransmissions, link-error reports, stale or
    /// broken replies) moved after an injected event.
    pub first_link_event_s: Option<f64>,
    /// The host's link counters at the end (`delta_link::DeviceLink::link_errors`).
    pub link_events: u64,
    /// The board's outputs each tick from the first board injection on
    /// (s after activation; `--link vboard`), the last one the reset's if
    /// the board reset (the run ends there).
    pub board_steps: Vec<(f64, delta_link::board::BoardStep)>,
}

impl FaultOutcome {
    /// The `faults` object of `summary.json`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "spec": self.spec,
            "recoveries": self.recoveries,
            "first_device_fault_s": self.first_device_fault_s,
            "first_injected_s": self.first_injected_s,
            "first_link_event_s": self.first_link_event_s,
            "link_events": self.link_events,
            "injected": self.injected.map(|i| serde_json::json!({
                "tx_lost": i.tx_lost,
                "rx_lost": i.rx_lost,
                "bytes_corrupted": i.bytes_corrupted,
                "duplicated": i.duplicated,
                "reordered": i.reordered,
                "commands_lost": i.commands_lost,
            })),
        })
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
    /// What the injected faults did (`None` without faults).
    pub faults: Option<FaultOutcome>,
    /// Extremes of the plant's truth over the recorded ticks.
    pub extremes: Extremes,
}

/// Extremes of the plant's truth over the recorded ticks of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Extremes {
    /// Largest platform speed |ẋ|, m/s.
    pub max_speed_m_s: f64,
    /// Largest force in the sensor between the handle and the platform,
    /// |F|, N: the force the device puts on the hand that holds the handle.
    pub max_handle_force_n: f64,
    /// Largest platform speed over the last [`LATE_WINDOW_S`] of the run, m/s.
    pub late_max_speed_m_s: f64,
}

/// The end of a run over which [`Extremes::late_max_speed_m_s`] is taken, s.
pub const LATE_WINDOW_S: f64 = 0.5;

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
            force_handle_n: [0.0, 0.0, 0.7],
            passivity_dissipated_j: 0.0,
            fault_flags: 0,
        }
    }

    fn context(has_position_reference: bool) -> RunContext {
        RunContext {
            walls: Walls {
                horizontal_z_m: 0.086,
                vertical_y_m: 0.01,
            },
            workspace: ReferenceWorkspace {
                geometry: Geometry::default(),
                lower_stop_rad: 0.0,
                upper_stop_rad: 1.45,
            },
            supply_v: 12.0,
            has_position_reference,
        }
    }

    #[test]
    fn metrics_of_a_simple_run() {
        let s = vec![
            sample(0.0, 0.091, 0.0, 1.0),
            sample(0.1, 0.0859, 0.0, 12.0),
            sample(0.2, 0.0858, 0.011, 3.0),
            sample(0.3, 0.0859, 0.0105, 2.0),
        ];
        let m = summarise("impedance", &s, &context(true), 0.3, 0.15);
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
        let none = summarise("force", &s[..1], &context(false), 0.0, 0.0);
        assert_eq!(none.to_json()["contact_time_s"]["vertical"], Value::Null);
        assert_eq!(none.to_json()["rms_tracking_error_m"], Value::Null);
    }

    #[test]
    fn ripple_is_the_rms_above_50_hz_in_steady_contact() {
        let dt = 1e-3;
        let c = context(false);
        let run = |amp_n: f64, freq_hz: f64, z: f64| {
            let s: Vec<Sample> = (0..2000)
                .map(|k| {
                    let t = k as f64 * dt;
                    let mut x = sample(t, z, 0.0, 0.0);
                    x.force_handle_n[2] = 0.7 + amp_n * (std::f64::consts::TAU * freq_hz * t).sin();
                    x
                })
                .collect();
            summarise("impedance", &s, &c, 2.0, 1.0).force_ripple_n_rms
        };
        // 200 Hz, 0.1 N amplitude: 0.1/√2 (the filter passes it at -0.3 dB).
        let r = run(0.1, 200.0, 0.085).unwrap();
        assert!((r - 0.1 / 2f64.sqrt()).abs() < 0.004, "{r}");
        // 5 Hz is not ripple; a constant force neither.
        assert!(run(0.1, 5.0, 0.085).unwrap() < 0.002);
        assert!(run(0.0, 5.0, 0.085).unwrap() < 1e-12);
        // Never in contact: no ripple to report.
        assert_eq!(run(0.1, 200.0, 0.09), None);
    }

    #[test]
    fn references_outside_the_reachable_workspace_are_timed() {
        let mut s: Vec<Sample> = (0..10).map(|k| sample(k as f64 * 1e-3, 0.09, 0.0, 0.0)).collect();
        for x in &mut s[6..] {
            x.x_ref_m = [0.7, 0.0, 0.09];
        }
        let m = summarise("admittance", &s, &context(true), 0.01, 1.0);
        assert!((m.reference_out_of_workspace_s - 4e-3).abs() < 1e-12);
        assert_eq!(
            m.to_json()["reference_out_of_workspace_s"],
            json!(m.reference_out_of_workspace_s)
        );
    }

    #[test]
    fn the_virtual_mass_workspace_box_is_inside_the_reference_workspace() {
        let ws = context(true).workspace;
        let vm = delta_core::environment::VirtualMassParams::<f64>::default();
        let [bx, by, bz] = vm.workspace;
        for x in [bx.lower_m.unwrap(), bx.upper_m.unwrap()] {
            for y in [by.lower_m.unwrap(), by.upper_m.unwrap()] {
                for z in [bz.lower_m.unwrap(), bz.upper_m.unwrap()] {
                    // A reference pressed 1 mm into the box wall is still inside.
                    for d in [0.0, 0.001] {
                        let p = [x + d * x.signum(), y + d * y.signum(), z + d * (z - 0.1).signum()];
                        assert!(ws.contains(&p), "{p:?}");
                    }
                }
            }
        }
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
