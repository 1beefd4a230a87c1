//! `host-sim run --link vboard` against `--link in-process`: the release
//! image of `firmware/stm32f407` on the virtual board, in lockstep with the
//! run's plant (`delta_link::vboard::VboardLink`), homes and runs the walls
//! scenario; its samples are compared with the controller in this process
//! column by column, at 1 kHz and at 8 kHz (the image built with
//! `DELTA_TICK_RATE_HZ=8000`). Builds the virtual board and the images when
//! they are missing (cargo decides; before anything is compared). Nothing
//! here is timed: the board's time is its instruction count.

use std::path::{Path, PathBuf};

use delta_link::LinkSpec;
use delta_proto::Strategy;
use host_sim::params::Params;
use host_sim::run::{run_one, RunSpec};

/// The walls run of `strategy` for `duration_s` at `rate_hz` on `link`
/// under `base`.
fn walls(base: &Path, link: &LinkSpec, strategy: Strategy, duration_s: f64, rate_hz: f64) -> PathBuf {
    let out = base.join(format!("{}-{}-{rate_hz}", strategy.name(), link));
    let spec = RunSpec {
        rate_hz,
        ..RunSpec::walls(strategy, duration_s, out.clone())
    };
    run_one(&spec, &Params::default(), link).unwrap_or_else(|e| panic!("{strategy:?} on {link}: {e}"));
    out
}

/// Rows of samples.csv: the numbers of each row and its state.
fn rows(dir: &Path) -> Vec<(Vec<f64>, String)> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            let state = f.pop().unwrap_or_default().to_owned();
            (f.iter().map(|v| v.parse::<f64>().unwrap()).collect(), state)
        })
        .collect()
}

/// How two runs' samples differ.
#[derive(Debug, Default)]
struct Diff {
    identical_rows: usize,
    states_differ: usize,
    /// max |Δ| of the true position (x, y, z), m.
    x_m: f64,
    /// max |Δ| of the device's position estimate, m.
    x_est_m: f64,
    /// max |Δ| of the measured force, N.
    force_meas_n: f64,
    /// max |Δ| of the motor voltages, V.
    voltage_v: f64,
}

fn diff(a: &[(Vec<f64>, String)], b: &[(Vec<f64>, String)]) -> Diff {
    let mut d = Diff::default();
    let max = |ra: &[f64], rb: &[f64], cols: std::ops::Range<usize>| {
        cols.map(|c| (ra[c] - rb[c]).abs()).fold(0.0, f64::max)
    };
    for ((ra, sa), (rb, sb)) in a.iter().zip(b) {
        if ra == rb && sa == sb {
            d.identical_rows += 1;
        }
        if sa != sb {
            d.states_differ += 1;
        }
        // Columns: t, x(3), x_ref(3), x_est(3), f_meas(3), f_ref(3), f_user(3), u(3), theta(3).
        d.x_m = d.x_m.max(max(ra, rb, 1..4));
        d.x_est_m = d.x_est_m.max(max(ra, rb, 7..10));
        d.force_meas_n = d.force_meas_n.max(max(ra, rb, 10..13));
        d.voltage_v = d.voltage_v.max(max(ra, rb, 19..22));
    }
    d
}

/// Instructions of the control tick on the image (`firmware_report.txt`:
/// median, max).
fn tick_instructions(dir: &Path) -> (u64, u64) {
    let report = std::fs::read_to_string(dir.join("firmware_report.txt")).unwrap();
    let field = |key: &str| {
        delta_link::qemu::report_field(&report, "vboard:", key)
            .unwrap_or_else(|| panic!("no {key} in the report:\n{report}"))
    };
    (field("tick_instructions_median"), field("tick_instructions_max"))
}

/// Every strategy's walls run at `rate_hz` on the board image built for it
/// homes, activates at the same tick and is in the same controller state
/// every tick as the in-process run; the plant's trajectory stays within
/// `bound_m` (measured: `docs/virtual-board.md`). The strategies run on two
/// threads (each run is deterministic on its own).
fn walls_on_the_image_follow_the_in_process_runs(rate_hz: f64, bound_m: f64) {
    let base = std::env::temp_dir().join(format!("delta-tests-vboard-{rate_hz}-{}", std::process::id()));
    let halves = Strategy::ALL.chunks(Strategy::ALL.len().div_ceil(2));
    std::thread::scope(|s| {
        let runs: Vec<_> = halves
            .map(|strategies| {
                let base = &base;
                s.spawn(move || {
                    for &strategy in strategies {
                        let v = walls(base, &LinkSpec::Vboard, strategy, 1.0, rate_hz);
                        let i = walls(base, &LinkSpec::IN_PROCESS, strategy, 1.0, rate_hz);
                        let (rv, ri) = (rows(&v), rows(&i));
                        let d = diff(&rv, &ri);
                        let (median, max) = tick_instructions(&v);
                        println!(
                            "{rate_hz} Hz {strategy:?}: tick instructions median {median} max {max}; {d:?}"
                        );
                        assert_eq!(
                            rv.len(),
                            ri.len(),
                            "{strategy:?} at {rate_hz} Hz: samples.csv rows"
                        );
                        assert_eq!(d.states_differ, 0, "{strategy:?} at {rate_hz} Hz: {d:?}");
                        assert!(
                            d.x_m < bound_m && d.x_est_m < bound_m,
                            "{strategy:?} at {rate_hz} Hz: {d:?}"
                        );
                    }
                })
            })
            .collect();
        for r in runs {
            if let Err(e) = r.join() {
                std::panic::resume_unwind(e);
            }
        }
    });
    let _ = std::fs::remove_dir_all(&base);
}

/// At 1 kHz. The pin-level drive (TIM1 at 4 200 steps against the duty's
/// ±10 000) and the board's boot tare of the force sensor move the plant a
/// little off the in-process run: at most 1.34 mm measured (Admittance,
/// Modal); 2 mm is the bound.
#[test]
fn walls_runs_on_the_board_image_follow_the_in_process_runs() {
    walls_on_the_image_follow_the_in_process_runs(1000.0, 2e-3);
}

/// At 8 kHz, on the image built for it (TIM1 at 3 500 steps: 24 kHz PWM).
/// Measured: see docs/virtual-board.md; 2 mm is the bound, as at 1 kHz.
#[test]
fn walls_runs_at_8_khz_on_the_board_image_follow_the_in_process_runs() {
    walls_on_the_image_follow_the_in_process_runs(8000.0, 2e-3);
}
