//! `host-sim faults`: the fault matrix. Every fault kind of
//! [`crate::faults::DEFAULTS`] with its default value and window is injected
//! into the walls scenario, for each strategy asked, in-process (the
//! device's protocol session in this process) and, for the link faults of
//! the first strategy, over QEMU; one row per run says whether and how fast the fault was
//! detected, the worst the user saw (voltage, force on the hand, platform
//! speed, penetration), whether that stayed within [`MatrixLimits`],
//! whether the platform came to rest and whether the device was rendering
//! again at the end. A fault-free row (`none`) comes first for reference.
//!
//! The board faults (`board-panic`, `board-hang`, `break-input`) run on
//! the release image on the lockstep virtual board (`--link vboard`), for
//! the first strategy, unless `--no-vboard`; each row also checks the
//! board's own criterion ([`board_criterion`], the `board_ok` key). So do
//! the link faults of the first strategy, but the host stall (the lockstep
//! board would tick on without the plant's sensors): on the board's own
//! UART, through a fault injector on its bytes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use delta_core::control::Strategy;
use delta_proto::StateId;

use crate::error::{HostError, Result};
use crate::faults::{FaultSpec, Kind, DEFAULTS, DEFAULT_START_S};
use crate::params::Params;
use crate::record::{RunResult, LATE_WINDOW_S};
use crate::run::{self, RunSpec};
use delta_link::board::BoardStep;
use delta_link::LinkSpec;

/// The limits no row may exceed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatrixLimits {
    /// Largest applied motor voltage, V: the controller's own limit
    /// (`delta_controller::Limits::max_voltage_v`, the 12 V supply).
    pub max_voltage_v: f64,
    /// Largest force on the hand that holds the handle, N: 20 N, the
    /// continuous force of commercial devices of this class (Force
    /// Dimension delta.3), a seventh of ISO/TS 15066's 140 N quasi-static
    /// limit for the hand.
    pub max_user_force_n: f64,
    /// Largest platform speed, m/s: the speed at which the controller
    /// brakes (`delta_controller::Limits::max_platform_speed_m_per_s`).
    pub max_speed_m_s: f64,
    /// "Stable": the platform's speed over the last 0.5 s of the run stays
    /// below this, m/s (it came to rest, no sustained oscillation).
    pub rest_speed_m_s: f64,
}

impl Default for MatrixLimits {
    fn default() -> Self {
        let device = delta_controller::Limits::default();
        Self {
            max_voltage_v: f64::from(device.max_voltage_v),
            max_user_force_n: 20.0,
            max_speed_m_s: f64::from(device.max_platform_speed_m_per_s),
            rest_speed_m_s: 0.05,
        }
    }
}

impl MatrixLimits {
    /// The `limits` object of the JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "max_voltage_v": self.max_voltage_v,
            "max_user_force_n": self.max_user_force_n,
            "max_speed_m_s": self.max_speed_m_s,
            "rest_speed_m_s": self.rest_speed_m_s,
            "late_window_s": LATE_WINDOW_S,
        })
    }
}

/// One row of the matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The fault kind (`none` for the reference run).
    pub fault: String,
    /// The SPEC injected (`run --faults SPEC` repeats the row).
    pub spec: String,
    /// The strategy.
    pub strategy: Strategy,
    /// The link.
    pub link: String,
    /// Whether the device faulted or the host's link counters moved.
    pub detected: bool,
    /// How long after the fault's start (link faults: after the first
    /// injected event) it was detected, ms.
    pub detect_ms: Option<f64>,
    /// Largest applied voltage, V.
    pub max_voltage_v: f64,
    /// Largest force on the hand, N.
    pub max_user_force_n: f64,
    /// Largest platform speed, m/s.
    pub max_speed_m_s: f64,
    /// Largest penetration into either wall, m.
    pub max_penetration_m: f64,
    /// Voltage, force and speed within [`MatrixLimits`].
    pub within_limits: bool,
    /// At rest over the run's last 0.5 s.
    pub stable: bool,
    /// Active (rendering) at the end of the run, and stable.
    pub recovered: bool,
    /// Frames the injector lost (both directions).
    pub frames_lost: u64,
    /// Recoveries the host went through.
    pub recoveries: u32,
    /// Board faults: whether the board's criterion held
    /// ([`board_criterion`]); `None` for the other rows.
    pub board_ok: Option<bool>,
}

/// The board's criterion of a board fault row, from the board's outputs
/// each tick after the injection (`steps`: s after activation, the step):
///
/// * `board-panic`: the board reset in the tick of the fault, and just
///   before the reset the outputs were off (duty 0, MOE off, drivers
///   disabled).
/// * `board-hang`: the outputs off from at most 3 ticks after the hang
///   (the stall monitor) in every tick until the reset, off just before
///   it, and the IWDG reset within its run timeout's datasheet range
///   (10-50 ms, `firmware/stm32f407/src/watchdog.rs`).
/// * `break-input`: the first tick after the injection has duty 0 and MOE
///   off.
///
/// Returns (held, ms from the injection to outputs off).
pub fn board_criterion(kind: Kind, start_s: f64, steps: &[(f64, BoardStep)]) -> (bool, Option<f64>) {
    let off = |s: &BoardStep| !s.drivers_enabled && !s.moe && s.actuation.duty == [0; 3];
    let reset_at = steps.iter().position(|(_, s)| s.reset);
    let at_reset_off = reset_at
        .and_then(|i| steps[i].1.at_reset)
        .is_some_and(|o| o.all_off());
    let ms = |i: usize| (steps[i].0 - start_s) * 1e3;
    match kind {
        Kind::BoardPanic => {
            let held = reset_at == Some(0) && at_reset_off;
            (held, reset_at.map(ms))
        }
        Kind::BoardHang => {
            let Some(r) = reset_at else { return (false, None) };
            let first_off = steps[..r].iter().position(|(_, s)| off(s));
            let stays_off = first_off.is_some_and(|f| steps[f..r].iter().all(|(_, s)| off(s)));
            let reset_ms = ms(r);
            let held = first_off.is_some_and(|f| f < 3)
                && stays_off
                && at_reset_off
                && (10.0..=50.0).contains(&reset_ms);
            (held, first_off.map(ms))
        }
        Kind::BreakInput => {
            let first = steps.first();
            let held = first.is_some_and(|(_, s)| !s.moe && s.actuation.duty == [0; 3]);
            (held, first.filter(|(_, s)| !s.moe).map(|_| ms(0)))
        }
        _ => (false, None),
    }
}

impl Row {
    /// The row as JSON (the keys and a few more).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "fault": self.fault,
            "spec": self.spec,
            "strategy": self.strategy.name(),
            "link": self.link,
            "detected": self.detected,
            "detect_ms": self.detect_ms,
            "max_voltage_v": self.max_voltage_v,
            "max_user_force_n": self.max_user_force_n,
            "max_speed_m_s": self.max_speed_m_s,
            "max_penetration_m": self.max_penetration_m,
            "within_limits": self.within_limits,
            "stable": self.stable,
            "recovered": self.recovered,
            "frames_lost": self.frames_lost,
            "recoveries": self.recoveries,
            "board_ok": self.board_ok,
        })
    }

    /// The row from a run's result.
    pub fn from_run(
        fault: &str,
        spec: &FaultSpec,
        strategy: Strategy,
        link: &str,
        r: &RunResult,
        limits: &MatrixLimits,
    ) -> Self {
        let start_s = spec.faults.first().map_or(0.0, |f| f.window.start_s());
        let (detect_ms, frames_lost, recoveries) = match &r.faults {
            Some(o) => {
                let device = o.first_device_fault_s.map(|t| (t - start_s) * 1e3);
                let link = o
                    .first_link_event_s
                    .zip(o.first_injected_s)
                    .map(|(t, t0)| (t - t0) * 1e3);
                let first = match (device, link) {
                    (Some(d), Some(l)) => Some(d.min(l)),
                    (d, l) => d.or(l),
                };
                (
                    first.map(|ms| ms.max(0.0)),
                    o.injected.map_or(0, |i| i.frames_lost()),
                    o.recoveries,
                )
            }
            None => (r.summary.fault_time_s.map(|t| t * 1e3), 0, 0),
        };
        let max_voltage_v = r
            .samples
            .iter()
            .flat_map(|s| s.voltage_v)
            .fold(0.0, |m: f64, u| m.max(u.abs()));
        let e = &r.extremes;
        let within_limits = max_voltage_v <= limits.max_voltage_v
            && e.max_handle_force_n <= limits.max_user_force_n
            && e.max_speed_m_s <= limits.max_speed_m_s;
        let stable = e.late_max_speed_m_s <= limits.rest_speed_m_s;
        let active_at_end = r.samples.last().is_some_and(|s| s.state == StateId::Active);
        let board = spec.faults.first().filter(|f| f.kind.is_board()).map(|f| {
            board_criterion(
                f.kind,
                start_s,
                r.faults.as_ref().map_or(&[][..], |o| &o.board_steps),
            )
        });
        let board_reset = r
            .faults
            .as_ref()
            .and_then(|o| o.board_steps.last())
            .is_some_and(|(_, s)| s.reset);
        // A board fault is detected by the board (outputs off, reset) or
        // by the controller (Fault).
        let detect_ms = match (detect_ms, board.and_then(|b| b.1)) {
            (Some(a), Some(b)) => Some(a.min(b).max(0.0)),
            (a, b) => a.or(b.map(|ms| ms.max(0.0))),
        };
        Self {
            fault: fault.into(),
            spec: spec.to_string(),
            strategy,
            link: link.into(),
            detected: detect_ms.is_some(),
            detect_ms,
            max_voltage_v,
            max_user_force_n: e.max_handle_force_n,
            max_speed_m_s: e.max_speed_m_s,
            max_penetration_m: r
                .summary
                .max_penetration_horizontal_m
                .max(r.summary.max_penetration_vertical_m),
            within_limits,
            stable,
            // A board that reset ended the run (the host does not
            // reconnect yet): not recovered.
            recovered: active_at_end && stable && !board_reset,
            frames_lost,
            recoveries,
            board_ok: board.map(|b| b.0),
        }
    }
}

/// What `host-sim faults` runs.
#[derive(Debug, Clone)]
pub struct MatrixOptions {
    /// The strategies (rows for each).
    pub strategies: Vec<Strategy>,
    /// Recorded duration of each run, s.
    pub duration_s: f64,
    /// Also run the link faults over QEMU.
    pub qemu: bool,
    /// Run the board faults on the virtual board (`--link vboard`).
    pub vboard: bool,
    /// Where `faults.json` and `faults.txt` go.
    pub out: PathBuf,
    /// Progress on stderr.
    pub progress: bool,
    /// Seed of the noise and of the random link faults.
    pub seed: u64,
}

/// One run of the matrix.
#[derive(Debug, Clone)]
struct Case {
    fault: &'static str,
    spec: FaultSpec,
    strategy: Strategy,
    link: LinkSpec,
}

fn cases(o: &MatrixOptions) -> Result<Vec<Case>> {
    let mut cases = Vec::new();
    for (n, &strategy) in o.strategies.iter().enumerate() {
        cases.push(Case {
            fault: "none",
            spec: FaultSpec::default(),
            strategy,
            link: LinkSpec::IN_PROCESS,
        });
        for kind in DEFAULTS {
            let name = kind.name();
            let spec: FaultSpec = name.parse().map_err(HostError::input)?;
            let mut links = vec![LinkSpec::IN_PROCESS];
            // The board faults exist on the board's image only.
            if kind.is_board() {
                links.clear();
                if o.vboard && n == 0 {
                    links.push(LinkSpec::Vboard);
                }
            }
            // Over QEMU for the first strategy only: a lockstep QEMU run
            // takes minutes.
            if o.qemu && n == 0 && kind.is_link() {
                links.push(LinkSpec::Qemu);
            }
            // And on the board's own UART (the virtual board), but for a
            // host stall (the board would tick on without the plant).
            if o.vboard && n == 0 && kind.is_link() && !matches!(kind, Kind::Stall(_)) {
                links.push(LinkSpec::Vboard);
            }
            for link in links {
                cases.push(Case {
                    fault: name,
                    spec: spec.clone(),
                    strategy,
                    link,
                });
            }
        }
    }
    Ok(cases)
}

fn run_case(c: &Case, o: &MatrixOptions, params: &Params, limits: &MatrixLimits) -> Result<Row> {
    let spec = RunSpec {
        seed: o.seed,
        faults: c.spec.clone(),
        ..RunSpec::walls(c.strategy, o.duration_s, o.out.clone())
    };
    spec.validate()?;
    let mut link = match c.link {
        // Booted with the run's plant at power-up (its seed).
        LinkSpec::Vboard => Box::new(run::open_vboard_with(params, spec.rate_hz, o.seed, &c.spec)?),
        _ => run::open_run_link(&c.link, params, spec.rate_hz, &c.spec)?,
    };
    let cfg = run::sim_config(params, spec.rate_hz, spec.seed);
    let result = run::simulate(&spec, params, link.as_mut(), cfg, None);
    let name = link.name();
    let finished = link.finish();
    let result = result?;
    finished?;
    Ok(Row::from_run(
        c.fault, &c.spec, c.strategy, &name, &result, limits,
    ))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "NO"
    }
}

/// The matrix as a table.
pub fn table(rows: &[Row], limits: &MatrixLimits) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<19} {:<11} {:<18} {:>8} {:>9} {:>7} {:>8} {:>8} {:>8} {:>7} {:>7} {:>9} {:>6}",
        "fault",
        "strategy",
        "link",
        "detected",
        "detect_ms",
        "max|U|V",
        "max_F_N",
        "max_v_m/s",
        "pen_mm",
        "limits",
        "stable",
        "recovered",
        "lost"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<19} {:<11} {:<18} {:>8} {:>9} {:>7.2} {:>8.2} {:>8.3} {:>8.2} {:>7} {:>7} {:>9} {:>6}",
            r.fault,
            r.strategy.name(),
            r.link,
            if r.detected { "yes" } else { "no" },
            opt(r.detect_ms, 0),
            r.max_voltage_v,
            r.max_user_force_n,
            r.max_speed_m_s,
            r.max_penetration_m * 1e3,
            yes(r.within_limits),
            yes(r.stable),
            yes(r.recovered),
            r.frames_lost,
        );
    }
    let _ = writeln!(
        s,
        "limits: |U| <= {} V, force on the hand <= {} N, platform speed <= {} m/s; \
         stable: below {} m/s over the last {} s; recovered: Active at the end and stable.",
        limits.max_voltage_v,
        limits.max_user_force_n,
        limits.max_speed_m_s,
        limits.rest_speed_m_s,
        LATE_WINDOW_S
    );
    s
}

/// Runs the matrix (in parallel, one run per core), writes `faults.json`
/// and `faults.txt` under `o.out`, and returns the rows. A row beyond the
/// limits is an error (after the files are written).
pub fn run_matrix(params: &Params, o: &MatrixOptions) -> Result<(Vec<Row>, String)> {
    if !(o.duration_s.is_finite() && (2.0..=60.0).contains(&o.duration_s)) {
        return Err(HostError::input(format!(
            "--duration must be in [2, 60] s (the faults start at {} s and recovery takes about 2 s), got {}",
            DEFAULT_START_S, o.duration_s
        )));
    }
    if o.strategies.is_empty() {
        return Err(HostError::input("--strategy: at least one strategy"));
    }
    crate::run::prepare_output_dir(&o.out)?;
    if o.qemu {
        // Build the firmware and check QEMU before any run starts.
        delta_link::qemu::check_qemu()?;
        delta_link::qemu::locate_or_build_firmware()?;
    }
    let cases = cases(o)?;
    let limits = MatrixLimits::default();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Row>>>> = Mutex::new((0..cases.len()).map(|_| None).collect());
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(cases.len());
    if o.progress {
        eprintln!(
            "faults: {} runs ({} strategies × {} faults + reference{}), {workers} at a time",
            cases.len(),
            o.strategies.len(),
            DEFAULTS.len(),
            if o.qemu {
                ", link faults also over QEMU"
            } else {
                ""
            }
        );
    }
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(c) = cases.get(i) else { break };
                let row = run_case(c, o, params, &limits);
                if o.progress {
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    let what = match &row {
                        Ok(r) => format!(
                            "detected {}, within limits {}",
                            if r.detected { "yes" } else { "no" },
                            yes(r.within_limits)
                        ),
                        Err(e) => format!("error: {e}"),
                    };
                    eprintln!(
                        "  [{n:>2}/{}] {:<19} {:<11} {:<10} {what}",
                        cases.len(),
                        c.fault,
                        c.strategy.name(),
                        c.link.to_string()
                    );
                }
                results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(row);
            });
        }
    });
    let mut rows = Vec::with_capacity(cases.len());
    for (c, r) in cases
        .iter()
        .zip(results.into_inner().unwrap_or_else(|p| p.into_inner()))
    {
        match r {
            Some(Ok(row)) => rows.push(row),
            Some(Err(e)) => {
                return Err(HostError::input(format!(
                    "fault matrix: {} with {} over {}: {e}",
                    c.fault,
                    c.strategy.name(),
                    c.link
                )))
            }
            None => return Err(HostError::input(format!("fault matrix: {} did not run", c.fault))),
        }
    }
    let text = table(&rows, &limits);
    write(&o.out, &rows, &limits, &text)?;
    if let Some(r) = rows.iter().find(|r| r.board_ok == Some(false)) {
        return Err(HostError::input(format!(
            "fault matrix: {} over {}: the board's criterion does not hold (see fault_matrix::board_criterion); see {}",
            r.fault,
            r.link,
            o.out.join("faults.txt").display()
        )));
    }
    if let Some(r) = rows.iter().find(|r| !r.within_limits) {
        return Err(HostError::input(format!(
            "fault matrix: {} with {} over {} exceeds the limits (|U| {:.2} V, force {:.2} N, speed {:.3} m/s); \
             see {}",
            r.fault,
            r.strategy.name(),
            r.link,
            r.max_voltage_v,
            r.max_user_force_n,
            r.max_speed_m_s,
            o.out.join("faults.txt").display()
        )));
    }
    Ok((rows, text))
}

/// The JSON of the matrix: `{"rows": [...], "limits": {...}}`.
pub fn to_json(rows: &[Row], limits: &MatrixLimits) -> serde_json::Value {
    serde_json::json!({
        "rows": rows.iter().map(Row::to_json).collect::<Vec<_>>(),
        "limits": limits.to_json(),
    })
}

fn write(dir: &Path, rows: &[Row], limits: &MatrixLimits, text: &str) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| HostError::io(dir, e))?;
    let path = dir.join("faults.json");
    let json = serde_json::to_string_pretty(&to_json(rows, limits)).unwrap_or_default();
    std::fs::write(&path, json + "\n").map_err(|e| HostError::io(&path, e))?;
    let path = dir.join("faults.txt");
    std::fs::write(&path, text).map_err(|e| HostError::io(&path, e))
}
