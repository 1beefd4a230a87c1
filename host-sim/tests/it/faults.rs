//! Fault injection (`run --faults`) and the fault matrix (`faults`): each
//! fault does what it says, the device's safe state follows, the host
//! recovers, and no row of the matrix leaves the limits. In-process only
//! (the QEMU link faults are in `tests/tests/pil.rs`); every assertion
//! counts events or reads samples, none times anything.

use std::path::PathBuf;
use std::process::Command;

use delta_core::control::Strategy;
use delta_link::LinkSpec;
use delta_proto::StateId;
use host_sim::faults::FaultSpec;
use host_sim::params::Params;
use host_sim::record::RunResult;
use host_sim::run::{self, RunSpec};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("host-sim-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn simulate(strategy: Strategy, duration_s: f64, faults: &str) -> RunResult {
    simulate_with(&Params::default(), strategy, duration_s, faults)
}

fn simulate_with(params: &Params, strategy: Strategy, duration_s: f64, faults: &str) -> RunResult {
    let params = params.clone();
    let faults: FaultSpec = if faults.is_empty() {
        FaultSpec::default()
    } else {
        faults.parse().unwrap()
    };
    let spec = RunSpec {
        faults,
        ..RunSpec::walls(strategy, duration_s, tmp("unused"))
    };
    let mut link = run::open_run_link(&LinkSpec::IN_PROCESS, &params, 1000.0, &spec.faults).unwrap();
    let cfg = run::sim_config(&params, 1000.0, 1);
    let r = run::simulate(&spec, &params, link.as_mut(), cfg, None).unwrap_or_else(|e| panic!("{e}"));
    link.finish().unwrap();
    r
}

fn first_fault_ms(r: &RunResult) -> Option<f64> {
    r.samples
        .iter()
        .find(|s| s.state == StateId::Fault)
        .map(|s| s.t_s * 1e3)
}

#[test]
fn lost_corrupted_duplicated_and_reordered_frames_change_nothing_but_the_counters() {
    let clean = simulate(Strategy::Impedance, 1.0, "");
    let faulty = simulate(
        Strategy::Impedance,
        1.0,
        "loss=0.03,corrupt=0.002,duplicate=0.03,reorder=0.03,command-lost=enable",
    );
    let o = faulty.faults.as_ref().unwrap();
    let i = o.injected.unwrap();
    println!("{o:?}");
    // Each kind happened, dozens of times.
    assert!(i.tx_lost > 10 && i.rx_lost > 10, "{i:?}");
    assert!(
        i.bytes_corrupted > 10 && i.duplicated > 10 && i.reordered > 10,
        "{i:?}"
    );
    assert_eq!(i.commands_lost, 1);
    // The host saw them (retransmissions, reports, stale replies) ...
    assert!(o.link_events > i.total() / 2, "{o:?}");
    assert!(o.first_link_event_s.is_some());
    // ... and the lockstep run is exactly the fault-free one: every frame
    // was retransmitted or answered from the device's cache, nothing was
    // applied twice, the Enable arrived once.
    assert_eq!(clean.samples.len(), faulty.samples.len());
    for (a, b) in clean.samples.iter().zip(&faulty.samples) {
        assert_eq!(a.x_m, b.x_m, "t = {} s", a.t_s);
        assert_eq!(a.x_est_m, b.x_est_m, "t = {} s", a.t_s);
        assert_eq!(a.state, b.state, "t = {} s", a.t_s);
    }
    assert_eq!(o.recoveries, 0);
}

#[test]
fn a_host_stall_brakes_within_the_link_watchdog_and_the_host_recovers() {
    let r = simulate(Strategy::Impedance, 1.5, "stall=50@0.6");
    let o = r.faults.as_ref().unwrap();
    // The stall starts after the 0.600 s tick: the device's last frame.
    // Its watchdog (10 ms) fires within 10-11 ms of silence and brakes.
    let braked = r
        .samples
        .iter()
        .find(|s| s.t_s > 0.6005 && s.voltage_v == [0.0; 3])
        .expect("the windings are braked during the stall");
    let after_ms = (braked.t_s - 0.6) * 1e3;
    assert!(
        (10.0..=12.0).contains(&after_ms),
        "braked {after_ms} ms into the stall"
    );
    // Until then the plant kept the last drive (nobody zeroed it).
    let before = r.samples.iter().find(|s| s.t_s > 0.6005).unwrap();
    assert_ne!(before.voltage_v, [0.0; 3]);
    // The host saw the fault after the stall, cleared it (the device stayed
    // homed: no encoder jump across the gap), and the device renders again
    // at the end.
    let fault = o.first_device_fault_s.expect("LinkLost reported");
    assert!((0.64..0.7).contains(&fault), "{fault}");
    assert_eq!(o.recoveries, 1);
    assert!(!r.samples.iter().any(|s| s.state == StateId::HomingSeek));
    assert_eq!(r.samples.last().unwrap().state, StateId::Active);
}

#[test]
fn a_force_spike_brakes_admittance_at_once_and_the_host_recovers() {
    // Defect 4: one i16::MAX sample (327 N) used to apply 12 V for 70 ms.
    let r = simulate(Strategy::Admittance, 2.0, "force-spike@0.6");
    let fault_ms = first_fault_ms(&r).expect("the spike is a fault");
    assert!((600.0..=601.0).contains(&fault_ms), "{fault_ms}");
    // The drive over the spike's tick is the brake (0 V), not 12 V.
    let spike = r.samples.iter().find(|s| s.t_s * 1e3 >= fault_ms - 0.5).unwrap();
    assert_eq!(spike.voltage_v, [0.0; 3]);
    assert_eq!(r.faults.as_ref().unwrap().recoveries, 1);
    assert_eq!(r.samples.last().unwrap().state, StateId::Active);
}

#[test]
fn an_encoder_jump_is_caught_and_the_device_homes_again() {
    // Defect 4: a jump below the raw-step limit left a permanent estimate
    // error while the device stayed Active.
    let r = simulate(Strategy::Impedance, 3.0, "encoder-jump:1=150@0.6");
    assert_eq!(first_fault_ms(&r), Some(600.0));
    assert!(r.samples.iter().any(|s| s.state == StateId::HomingSeek));
    let last = r.samples.last().unwrap();
    assert_eq!(last.state, StateId::Active);
    // After homing again the estimate agrees with the truth (within a few
    // encoder counts, 15 µm each), not 5.9 mm off.
    let err = (0..3)
        .map(|k| (f64::from(last.x_est_m[k]) - last.x_m[k]).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-4, "estimate off by {err} m");
}

#[test]
fn plant_faults_act_on_the_plant() {
    let clean = simulate(Strategy::Impedance, 1.2, "");
    let sag = simulate(Strategy::Impedance, 1.2, "supply-sag=0.5@0.6+0.3");
    let open = simulate(Strategy::Impedance, 1.2, "motor-disconnected:2@0.6+0.3");
    let at = |r: &RunResult, t: f64| *r.samples.iter().find(|s| s.t_s >= t).unwrap();
    // Before the fault, identical.
    assert_eq!(at(&clean, 0.599).x_m, at(&sag, 0.599).x_m);
    assert_eq!(at(&clean, 0.599).x_m, at(&open, 0.599).x_m);
    // During it, the platform goes elsewhere.
    assert_ne!(at(&clean, 0.8).x_m, at(&sag, 0.8).x_m);
    assert_ne!(at(&clean, 0.8).x_m, at(&open, 0.8).x_m);
}

#[test]
fn run_faults_is_checked_before_anything_runs_and_reported() {
    let host_sim = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_host-sim"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = tmp("cli");
    let dir = out.to_str().unwrap();
    let run = |more: &[&str]| host_sim(&[&["run", "--strategy", "impedance"], more].concat());
    let o = run(&["--out", dir, "--faults", "encoder-jump=9@5"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("after the run's 1.5 s"), "{err}");
    assert!(!out.exists(), "nothing was written");
    let o = run(&["--faults", "lose=1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown fault 'lose'"));
    // Link faults need a link with a protocol session.
    let o = run(&["--link", "serial:/dev/null", "--faults", "loss"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("in-process, qemu or vboard"));
    // A host stall is not injected on the virtual board (before it starts).
    let o = run(&["--link", "vboard", "--faults", "stall"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("host stall is not injected on --link vboard"));
    // A faulty run writes what the faults did into summary.json.
    let o = run(&["--out", dir, "--faults", "force-saturation:2@0.5+0.1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let f = &summary["faults"];
    assert_eq!(f["spec"], "force-saturation:2@0.5+0.1");
    assert_eq!(f["first_device_fault_s"], 0.5);
    assert_eq!(f["recoveries"], 1);
}

#[test]
fn the_matrix_stays_within_its_limits() {
    let out = tmp("matrix");
    let o = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args([
            "faults",
            "--json",
            "--no-qemu",
            "--duration",
            "2.5",
            "--strategy",
            "impedance",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    // One row per fault in process (the board faults on the virtual board
    // instead), and the link faults but the host stall again on the board's
    // own UART (the virtual board).
    let vboard_link_rows = host_sim::faults::DEFAULTS
        .iter()
        .filter(|k| k.is_link() && k.name() != "stall")
        .count();
    assert_eq!(
        rows.len(),
        1 + host_sim::faults::DEFAULTS.len() + vboard_link_rows
    );
    for r in rows {
        for key in [
            "fault",
            "detected",
            "detect_ms",
            "max_voltage_v",
            "max_user_force_n",
            "max_speed_m_s",
            "within_limits",
            "stable",
            "recovered",
        ] {
            assert!(r.get(key).is_some(), "row lacks {key}: {r}");
        }
        assert_eq!(r["within_limits"], true, "{r}");
        assert!(r["max_voltage_v"].as_f64().unwrap() <= v["limits"]["max_voltage_v"].as_f64().unwrap());
    }
    let row = |name: &str| rows.iter().find(|r| r["fault"] == name).unwrap();
    assert_eq!(row("none")["detected"], false);
    for caught in [
        "loss",
        "stall",
        "encoder-glitch",
        "encoder-jump",
        // The stuck-encoder check (delta_controller::residual).
        "encoder-stuck",
        "force-spike",
        "force-saturation",
        // The force sensor against the model (delta_controller::residual).
        "force-offset",
        "motor-disconnected",
        "supply-sag",
    ] {
        assert_eq!(row(caught)["detected"], true, "{caught}");
    }
    // The board faults, on the release image on the lockstep virtual board
    // (included by default): detected, within the limits, and the board's
    // own criterion held (panic: outputs off before the reset; hang:
    // outputs off within 3 ticks until the IWDG reset within its window;
    // break: PWM stopped at the next tick).
    for board in ["board-panic", "board-hang", "break-input"] {
        let r = row(board);
        assert_eq!(r["link"], "vboard", "{r}");
        assert_eq!(r["detected"], true, "{r}");
        assert_eq!(r["board_ok"], true, "{r}");
        assert_eq!(r["within_limits"], true, "{r}");
    }
    assert!(row("board-hang")["detect_ms"].as_f64().unwrap() <= 3.0);
    // The link faults on the board's UART: within the limits (above);
    // loss, corruption and a lost command detected there too
    // (retransmissions, lost records, the board's undecodable frames). A
    // duplicated or reordered heartbeat (the only frame a lockstep tick
    // sends over the UART: the sensors go to the pins) changes nothing and
    // is not seen.
    let on_vboard: Vec<_> = rows
        .iter()
        .filter(|r| r["link"] == "vboard" && !r["fault"].as_str().unwrap().starts_with("board-"))
        .filter(|r| r["fault"] != "break-input")
        .collect();
    assert_eq!(on_vboard.len(), vboard_link_rows, "{on_vboard:?}");
    for caught in ["loss", "corrupt", "command-lost"] {
        let r = on_vboard.iter().find(|r| r["fault"] == caught).unwrap();
        assert_eq!(r["detected"], true, "{r}");
    }
    assert!(out.join("faults.txt").exists() && out.join("faults.json").exists());
}

/// Issue 20 item 5: a stuck encoder (joint 0, from 0.6 s) faults every
/// rendering strategy within 30 ms with at most 5 mm of platform travel
/// since the freeze (and as far from the fault-free run's path); the
/// fault is the stuck-encoder check's (wire code `encoder`). The
/// controller runs a calibrated device's parameters: `[[legs]]` with the
/// (nominal) friction, so the friction compensation is on. Without it
/// impedance is caught only after 363 ms (docs/as-built.md).
#[test]
fn a_stuck_encoder_faults_every_strategy_within_30_ms_and_5_mm() {
    let m = delta_core::motor::MotorParams::<f64>::default();
    let legs = "[[legs]]\n".repeat(3).replace(
        "[[legs]]\n",
        &format!("[[legs]]\ndry_friction_nm = {}\n", m.dry_friction_nm),
    );
    let params = Params::from_toml(&legs).unwrap();
    for strategy in [
        Strategy::Impedance,
        Strategy::Admittance,
        Strategy::Force,
        Strategy::Modal,
    ] {
        let clean = simulate_with(&params, strategy, 0.8, "");
        assert_eq!(first_fault_ms(&clean), None, "{strategy}");
        let r = simulate_with(&params, strategy, 0.8, "encoder-stuck");
        let at = r
            .samples
            .iter()
            .position(|s| s.state == StateId::Fault)
            .unwrap_or_else(|| panic!("{strategy}: not detected"));
        let start = r
            .samples
            .iter()
            .position(|s| s.t_s >= host_sim::faults::DEFAULT_START_S - 1e-9)
            .unwrap();
        let detect_ms = (r.samples[at].t_s - r.samples[start].t_s) * 1e3;
        let dist = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let travel_m = dist(r.samples[at].x_m, r.samples[start].x_m);
        let off_path_m = dist(r.samples[at].x_m, clean.samples[at].x_m);
        eprintln!(
            "{strategy}: after {detect_ms:.0} ms, {:.2} mm travel, {:.2} mm off the fault-free path",
            travel_m * 1e3,
            off_path_m * 1e3
        );
        assert!(detect_ms <= 30.0, "{strategy}: {detect_ms} ms");
        assert!(travel_m <= 5e-3 && off_path_m <= 5e-3, "{strategy}");
        assert_eq!(r.summary.fault.as_deref(), Some("encoder"), "{strategy}");
    }
}
