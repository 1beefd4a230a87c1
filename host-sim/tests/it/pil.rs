//! `host-sim run --link qemu` against `--link in-process`: the walls
//! scenario with the impedance strategy writes byte-identical samples.csv
//! (and the same summary.json) through the firmware in QEMU as through the
//! controller in this process, at 1 kHz and at 8 kHz. Needs
//! `qemu-system-arm` (the tests FAIL without it) and builds the firmware
//! when it is missing or stale (before any timed wait).

use std::path::PathBuf;

use delta_link::LinkSpec;
use delta_proto::Strategy;
use host_sim::params::Params;
use host_sim::run::{run_one, RunSpec};

/// `key=value` from the firmware report.
fn report_field(report: &str, line: &str, key: &str) -> u64 {
    delta_link::qemu::report_field(report, line, key)
        .unwrap_or_else(|| panic!("no `{line}` line with {key}=N in the firmware report:\n{report}"))
}

/// The impedance walls run of `duration_s` at `rate_hz` through QEMU and
/// in-process, under a fresh temporary directory `base`: (base, QEMU run
/// directory, in-process run directory), their `samples.csv` checked
/// byte-identical.
fn walls_on_both_links(tag: &str, duration_s: f64, rate_hz: f64) -> (PathBuf, PathBuf, PathBuf) {
    let base = std::env::temp_dir().join(format!("delta-tests-{tag}-{}", std::process::id()));
    let run = |link: LinkSpec| {
        let out = base.join(link.to_string());
        let spec = RunSpec {
            rate_hz,
            ..RunSpec::walls(Strategy::Impedance, duration_s, out.clone())
        };
        run_one(&spec, &Params::default(), &link).unwrap_or_else(|e| panic!("{link}: {e}"));
        out
    };
    let (q, i) = (run(LinkSpec::Qemu), run(LinkSpec::IN_PROCESS));
    let csv_q = std::fs::read(q.join("samples.csv")).unwrap();
    let csv_i = std::fs::read(i.join("samples.csv")).unwrap();
    assert_eq!(csv_q.len(), csv_i.len(), "samples.csv lengths at {rate_hz} Hz");
    assert!(
        csv_q == csv_i,
        "samples.csv differs between QEMU and in-process at {rate_hz} Hz"
    );
    (base, q, i)
}

/// `host-sim run --link qemu` writes the same samples.csv and summary.json as
/// the in-process run of the walls scenario with the impedance strategy.
#[test]
fn walls_run_through_qemu_matches_in_process() {
    let (base, q, i) = walls_on_both_links("pil", 1.5, 1000.0);
    let strip = |p: &std::path::Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("real_time_factor");
        m.remove("real_time_factor_cpu");
        m.remove("link");
        v
    };
    let (sq, si) = (strip(&q.join("summary.json")), strip(&i.join("summary.json")));
    assert_eq!(sq, si);
    assert!(sq["contact_time_s"]["horizontal"].is_number() && sq["contact_time_s"]["vertical"].is_number());
    let report = std::fs::read_to_string(q.join("firmware_report.txt")).unwrap();
    println!("{report}");
    assert!(report.contains("QEMU exited: exit status: 0"), "{report}");
    let _ = std::fs::remove_dir_all(&base);
}

/// The rate is a boot argument of the QEMU firmware: at 8 kHz the device
/// reports 8000 Hz in the handshake and the run is byte-identical to the
/// in-process one at 8 kHz.
#[test]
fn eight_khz_run_through_qemu_matches_in_process() {
    let (base, q, _) = walls_on_both_links("pil8k", 0.2, 8000.0);
    let report = std::fs::read_to_string(q.join("firmware_report.txt")).unwrap();
    assert!(report.contains("rate_hz=8000"), "{report}");
    // 0.2 s at 8 kHz: 1601 recorded ticks, all Active.
    assert!(
        report_field(&report, "pil: tick-active", "ticks") >= 1601,
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&base);
}
