//! The project's mechanism-only step against MuJoCo on the same Delta, at
//! equal accuracy (`cargo bench -p delta-benches --bench peer`).
//!
//! Scenario (mechanism only: legs, rods, platform; no motors, sensor,
//! stops): released at home (X = Y = 0, Z = 0.091 m) with a kick
//! θ̇ = (2, −1, 0.5) rad/s, held by the constant gravity torques of home
//! plus joint springs of 0.5 N·m/rad about home, for 1 s: a nonlinear
//! oscillation of ±0.12 rad. Reference: our RK4 at h = 10 µs. Accuracy: the
//! largest |θ − θ_ref| of the actuated angles over the 1001 samples (1 ms
//! apart); "equal accuracy" is one encoder count, 4.87·10⁻⁴ rad. For each
//! simulator the largest step within it is timed (best of 5 runs, wall and
//! CPU time) and the ratio of the real-time factors is reported.
//!
//! Our side: RK4 on `DeltaModel::forward_dynamics` (closed form). MuJoCo's:
//! `benches/mujoco/peer.py` (the `mujoco` Python package: `pip install
//! mujoco`; skipped with a message when it is missing), its Euler (default),
//! RK4 and implicitfast integrators, the rod ends tied to the platform by
//! `connect` constraints with a time constant of two timesteps. MuJoCo's
//! stepping runs in C (`mj_step(..., nstep)`), so the Python loop costs one
//! call per 1 ms sample.
//!
//! `--quick`: fewer steps and one run each (a smoke test for
//! `cargo xtask test`; its numbers are not for the log).
//!
//! Results log (host x86_64, shared 2-core machine with other builds
//! running; MuJoCo 4.1.0):
//! - 2026-12-16, load average ≈ 4.5, `mujoco` 4.1.0 from PyPI in a venv
//!   put first on PATH (`PATH=/tmp/mj/bin:$PATH cargo bench -p
//!   delta-benches --bench peer`), two runs. Ours: RK4 at h = 1 ms is
//!   within 1.7·10⁻⁹ rad (3.5·10⁻⁶ counts) of the reference at 656× /
//!   680× real time in CPU time (651× / 680× wall); h = 1 ms is the largest
//!   step the 1 ms samples allow, so our side of the ratio is a lower
//!   bound. MuJoCo: at h = 1 ms every integrator is off by 2.6 counts;
//!   within one count the fastest is Euler at h = 0.5 ms (0.66 counts,
//!   3.2·10⁻⁴ rad) at 92.5× / 97.1× CPU (67× / 97× wall); implicitfast
//!   at 0.5 ms 91× CPU; RK4 at 0.5 ms 29× CPU. Ratio delta-core / MuJoCo
//!   at equal accuracy: 7.1× and 7.0× in CPU time (9.7× and 7.0× wall).
//!   MuJoCo's figures include one Python call per 1 ms sample.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use delta_core::dynamics::DeltaModel;
use delta_core::jacobian::{jacobian, leg_rates};
use delta_core::kinematics::{inverse_kinematics, passive_angles};
use delta_core::nalgebra::Vector3;
use serde_json::{json, Value};

const DURATION_S: f64 = 1.0;
const SAMPLE_S: f64 = 1e-3;
const REFERENCE_STEP_S: f64 = 10e-6;
const SPRING_NM_PER_RAD: f64 = 0.5;

struct Scenario {
    model: DeltaModel<f64>,
    theta0: Vector3<f64>,
    kick: Vector3<f64>,
    hold: Vector3<f64>,
}

impl Scenario {
    fn new() -> Self {
        let model = DeltaModel::<f64>::default();
        let theta0 = inverse_kinematics(&model.geometry, &Vector3::new(0.0, 0.0, 0.091)).expect("home");
        let hold = model.gravity_torques(&theta0).expect("gravity");
        Self {
            model,
            theta0,
            kick: Vector3::new(2.0, -1.0, 0.5),
            hold,
        }
    }

    fn acceleration(&self, theta: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
        let tau = self.hold + (self.theta0 - theta) * SPRING_NM_PER_RAD;
        self.model
            .forward_dynamics(theta, w, &tau, &Vector3::zeros())
            .expect("the oscillation stays in the workspace")
    }

    /// θ at every sample, RK4 at step `h` (which divides the sample period).
    fn simulate(&self, h: f64) -> Vec<Vector3<f64>> {
        let per_sample = (SAMPLE_S / h).round() as usize;
        let samples = (DURATION_S / SAMPLE_S).round() as usize;
        let (mut th, mut w) = (self.theta0, self.kick);
        let mut out = Vec::with_capacity(samples + 1);
        out.push(th);
        for _ in 0..samples {
            for _ in 0..per_sample {
                let a1 = self.acceleration(&th, &w);
                let (t2, w2) = (th + w * (h / 2.0), w + a1 * (h / 2.0));
                let a2 = self.acceleration(&t2, &w2);
                let (t3, w3) = (th + w2 * (h / 2.0), w + a2 * (h / 2.0));
                let a3 = self.acceleration(&t3, &w3);
                let (t4, w4) = (th + w3 * h, w + a3 * h);
                let a4 = self.acceleration(&t4, &w4);
                th += (w + w2 * 2.0 + w3 * 2.0 + w4) * (h / 6.0);
                w += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
            }
            out.push(th);
        }
        out
    }

    /// The JSON the MuJoCo side reads: parameters, the consistent initial
    /// state of every MuJoCo joint, the reference.
    fn to_json(&self, reference: &[Vector3<f64>], runs: &[(&str, f64)], repeats: usize) -> Value {
        let g = &self.model.geometry;
        let x0 = Vector3::new(0.0, 0.0, 0.091);
        let pa = passive_angles(g, &x0, &self.theta0).expect("passive angles");
        let x_dot = jacobian(g, &x0, &self.theta0).expect("jacobian") * self.kick;
        let mut qpos = serde_json::Map::new();
        let mut qvel = serde_json::Map::new();
        for (axis, name) in ["px", "py", "pz"].iter().enumerate() {
            qpos.insert((*name).into(), json!(x0[axis]));
            qvel.insert((*name).into(), json!(x_dot[axis]));
        }
        for (leg, p) in pa.iter().enumerate() {
            let q = Vector3::new(self.theta0[leg], p.theta2_rad, p.theta3_rad);
            let (q_dot, _) = leg_rates(g, leg, &q, &x_dot, &Vector3::zeros()).expect("leg rates");
            for (k, name) in ["theta", "phi", "psi"].iter().enumerate() {
                qpos.insert(format!("{name}{leg}"), json!(q[k]));
                qvel.insert(
                    format!("{name}{leg}"),
                    json!(if k == 0 { self.kick[leg] } else { q_dot[k] }),
                );
            }
        }
        let i = &self.model.inertia;
        json!({
            "geometry": {
                "base_side_m": g.base_side_m, "platform_side_m": g.platform_side_m,
                "lower_arm_m": g.lower_arm_m, "rod_m": g.rod_m,
            },
            "inertia": {
                "lower_link_mass_kg": i.lower_link_mass_kg, "rod_mass_kg": i.rod_mass_kg,
                "lower_link_com_m": i.lower_link_com_m, "rod_com_m": i.rod_com_m,
                "lower_link_inertia_x_kgm2": i.lower_link_inertia_x_kgm2,
                "lower_link_inertia_y_kgm2": i.lower_link_inertia_y_kgm2,
                "lower_link_inertia_z_kgm2": i.lower_link_inertia_z_kgm2,
                "rod_inertia_x_kgm2": i.rod_inertia_x_kgm2, "rod_inertia_y_kgm2": i.rod_inertia_y_kgm2,
                "rod_inertia_z_kgm2": i.rod_inertia_z_kgm2, "platform_mass_kg": i.platform_mass_kg,
                "actuator_inertia_kgm2": i.actuator_inertia_kgm2,
            },
            "gravity_m_per_s2": self.model.gravity_m_per_s2,
            "spring_nm_per_rad": SPRING_NM_PER_RAD,
            "spring_ref_rad": self.theta0.as_slice(),
            "hold_torque_nm": self.hold.as_slice(),
            "initial_qpos": qpos,
            "initial_qvel": qvel,
            "sample_dt_s": SAMPLE_S,
            "reference_theta_rad": reference.iter().map(|t| t.as_slice().to_vec()).collect::<Vec<_>>(),
            "runs": runs.iter().map(|(i, h)| json!([i, h])).collect::<Vec<_>>(),
            "repeats": repeats,
        })
    }
}

fn max_error(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).amax()).fold(0.0, f64::max)
}

fn thread_cpu_s() -> f64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_THREAD_CPUTIME_ID)
        .map_or(f64::NAN, |t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
}

/// One timed result row.
#[derive(Debug, Clone)]
struct Row {
    who: String,
    step_s: f64,
    error_rad: f64,
    rtf: f64,
    rtf_cpu: f64,
}

fn print_row(r: &Row, quantum: f64) {
    println!(
        "{:<22} h = {:>7.1} µs  max |Δθ| {:>9.2e} rad ({:>8.3} counts)  {:>8.1}× real time wall, {:>8.1}× CPU",
        r.who,
        r.step_s * 1e6,
        r.error_rad,
        r.error_rad / quantum,
        r.rtf,
        r.rtf_cpu
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    // `cargo bench` passes `--bench`; nothing else is expected.
    let quantum = delta_proto::DeviceSpec::<f64>::default().rad_per_count();
    let s = Scenario::new();
    let reference = s.simulate(REFERENCE_STEP_S);
    let repeats = if quick { 1 } else { 5 };
    println!(
        "peer scenario: mechanism only, kicked oscillation about home for {DURATION_S} s; reference RK4 h = {} µs; equal accuracy = one encoder count ({quantum:.3e} rad)",
        REFERENCE_STEP_S * 1e6
    );
    let our_steps: &[f64] = if quick {
        &[1e-3, 5e-4]
    } else {
        &[1e-3, 5e-4, 2.5e-4, 1e-4]
    };
    let mut ours = Vec::new();
    for &h in our_steps {
        let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
        let mut got = Vec::new();
        for _ in 0..repeats {
            let (w0, c0) = (Instant::now(), thread_cpu_s());
            got = s.simulate(h);
            wall = wall.min(w0.elapsed().as_secs_f64());
            cpu = cpu.min(thread_cpu_s() - c0);
        }
        let row = Row {
            who: "delta-core RK4".into(),
            step_s: h,
            error_rad: max_error(&got, &reference),
            rtf: DURATION_S / wall,
            rtf_cpu: DURATION_S / cpu,
        };
        print_row(&row, quantum);
        ours.push(row);
    }
    let mut runs: Vec<(&str, f64)> = Vec::new();
    let mj_steps: &[f64] = if quick {
        &[1e-3, 1e-4]
    } else {
        &[1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5, 2e-5, 1e-5]
    };
    for integrator in ["Euler", "RK4", "implicitfast"] {
        for &h in mj_steps {
            runs.push((integrator, h));
        }
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("mujoco/peer.py");
    let input = std::env::temp_dir().join(format!("delta-peer-{}.json", std::process::id()));
    if let Err(e) = std::fs::write(&input, s.to_json(&reference, &runs, repeats).to_string()) {
        println!("peer comparison skipped: cannot write {}: {e}", input.display());
        return;
    }
    let out = Command::new("python3").arg(&script).arg(&input).output();
    let _ = std::fs::remove_file(&input);
    let out = match out {
        Ok(o) if o.status.code() == Some(3) => {
            println!(
                "MuJoCo peer comparison skipped: the Python package `mujoco` is not installed ({}); `pip install mujoco` to run it",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            return;
        }
        Ok(o) if o.status.success() => o,
        Ok(o) => {
            println!(
                "MuJoCo peer comparison failed ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            );
            std::process::exit(1);
        }
        Err(e) => {
            println!("MuJoCo peer comparison skipped: python3 cannot be run ({e})");
            return;
        }
    };
    let mut theirs = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            continue;
        };
        if let Some(version) = v["mujoco_version"].as_str() {
            println!("MuJoCo {version} (Python package)");
            continue;
        }
        let who = format!("MuJoCo {}", v["integrator"].as_str().unwrap_or("?"));
        if let Some(e) = v["error"].as_str() {
            println!(
                "{who:<22} h = {:>7.1} µs  failed: {e}",
                v["timestep_s"].as_f64().unwrap_or(0.0) * 1e6
            );
            continue;
        }
        let row = Row {
            who,
            step_s: v["timestep_s"].as_f64().unwrap_or(f64::NAN),
            error_rad: v["max_error_rad"].as_f64().unwrap_or(f64::INFINITY),
            rtf: v["real_time_factor"].as_f64().unwrap_or(f64::NAN),
            rtf_cpu: v["real_time_factor_cpu"].as_f64().unwrap_or(f64::NAN),
        };
        print_row(&row, quantum);
        theirs.push(row);
    }
    // At equal accuracy: the fastest run of each side within one count.
    let best = |rows: &[Row]| {
        rows.iter()
            .filter(|r| r.error_rad <= quantum)
            .max_by(|a, b| a.rtf_cpu.total_cmp(&b.rtf_cpu))
            .cloned()
    };
    match (best(&ours), best(&theirs)) {
        (Some(a), Some(b)) => {
            println!("at equal accuracy (≤ 1 encoder count):");
            print_row(&a, quantum);
            print_row(&b, quantum);
            println!(
                "ratio delta-core / MuJoCo: {:.1}× (CPU time), {:.1}× (wall time)",
                a.rtf_cpu / b.rtf_cpu,
                a.rtf / b.rtf
            );
        }
        (Some(a), None) => {
            println!("no MuJoCo run reached one encoder count; ours:");
            print_row(&a, quantum);
        }
        _ => println!("no run reached one encoder count"),
    }
}
