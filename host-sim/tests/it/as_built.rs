//! `--plant`, `--as-built`, `summary.json`'s `fault` and `robustness` from
//! the command line.

use super::cli::{host_sim, json};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("host-sim-as-built-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn an_as_built_device_differs_from_the_model_and_summary_has_fault() {
    let out = tmp("run");
    let o = out.to_str().unwrap();
    // The walls run of impedance, 0.4 s, with `first` before `run`.
    let run = |first: &[&str]| {
        let tail = ["run", "--strategy", "impedance", "--duration", "0.4", "--out", o];
        json(&host_sim(&[&["--json"][..], first, &tail].concat()))
    };
    let nominal = run(&[]);
    assert!(nominal.get("fault").is_some(), "{nominal}");
    assert!(nominal["fault"].is_null());
    let run_device_5 = || run(&["--as-built", "5"]);
    let drawn = run_device_5();
    assert_ne!(nominal["max_penetration_m"], drawn["max_penetration_m"]);
    let again = run_device_5();
    assert_eq!(
        drawn["max_penetration_m"], again["max_penetration_m"],
        "a seed is one device"
    );
}

#[test]
fn a_plant_file_is_checked_before_the_run() {
    let dir = tmp("plant");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[legs]]\n[[legs]]\nrod_m = -1\n[[legs]]\n").unwrap();
    let out = host_sim(&[
        "--plant",
        bad.to_str().unwrap(),
        "run",
        "--strategy",
        "impedance",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("legs.rod_m"), "{err}");
    assert!(!dir.join("o").exists(), "nothing written for a refused plant");
    let good = dir.join("good.toml");
    std::fs::write(&good, "[[legs]]\nbacklash_rad = 0.0017\n[[legs]]\n[[legs]]\nlower_arm_m = 0.0635\n[as_built]\nwinding_heating = true\n").unwrap();
    let v = json(&host_sim(&[
        "--json",
        "--plant",
        good.to_str().unwrap(),
        "run",
        "--strategy",
        "admittance",
        "--duration",
        "0.3",
        "--out",
        dir.join("o").to_str().unwrap(),
    ]));
    assert!(v["max_penetration_m"]["horizontal"].as_f64().is_some(), "{v}");
}

#[test]
fn robustness_rows_have_the_documented_keys() {
    let out = tmp("robustness");
    let v = json(&host_sim(&[
        "--json",
        "robustness",
        "--devices",
        "2",
        "--strategy",
        "impedance",
        "--duration",
        "0.3",
        "--no-stability",
        "--out",
        out.to_str().unwrap(),
    ]));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        8,
        "2 devices × walls, circle × uncalibrated, calibrated"
    );
    for key in [
        "device_seed",
        "strategy",
        "scenario",
        "calibrated",
        "max_penetration_mm",
        "saturated_time_fraction",
        "force_ripple_n_rms",
        "fault",
        "reached_walls",
    ] {
        assert!(rows[0].get(key).is_some(), "{key}: {}", rows[0]);
    }
    assert_eq!(rows[0]["calibrated"], false);
    assert_eq!(rows[7]["calibrated"], true);
    let groups = v["summary"]["groups"].as_array().unwrap().len();
    assert_eq!(groups, 4, "{}", v["summary"]);
    assert!(out.join("robustness.png").exists() && out.join("index.html").exists());
}
