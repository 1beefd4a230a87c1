//! `host-sim`: the host side of the delta-haptics manipulator — the
//! simulated device (plant of `delta-sim` with the controller in-process or
//! over a link), scenarios, runs, plots and reports; the links to a device
//! (in-process, QEMU, serial, pty) through one protocol [`client`]; the
//! `device` commands; the analysis commands (kinematics, workspace,
//! dynamics, closed-loop poles). The binary (`main.rs`) only parses the
//! command line and prints; everything else is here, where the tests reach
//! it.
//!
//! Errors are [`Error`]s (a command's [`HostError`], a link's
//! [`LinkError`] inside it, or the view's [`view::ViewError`]): the binary
//! prints the first line and exits with code 2 (and `{"error": ...}` on
//! stdout with `--json`).

pub mod as_built;
pub mod cli;
pub mod cpu_time;
pub mod design_cmd;
pub mod device;
pub mod dynamics_cmd;
pub mod error;
pub mod fault_matrix;
pub mod faults;
pub mod identify;
pub mod kinematics_cmd;
pub mod params;
pub mod plots;
pub mod poles_cmd;
pub mod progress;
pub mod record;
pub mod report;
pub mod robustness;
pub mod run;
pub mod setup;
pub mod stability;
pub mod view;

pub use delta_link::LinkError;
pub use error::HostError;

use cli::{Cli, Command};

/// What a command produced: a JSON object and the same facts for people.
#[derive(Debug)]
pub struct Report {
    /// Printed with `--json`.
    pub json: serde_json::Value,
    /// Printed otherwise.
    pub text: String,
}

/// Why a command failed: the commands' [`HostError`] (with a link's
/// [`LinkError`] inside), or the live view's [`view::ViewError`].
#[derive(Debug)]
#[non_exhaustive]
pub enum Error {
    /// A command failed.
    Host(HostError),
    /// `host-sim view` could not start.
    View(view::ViewError),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Host(e) => e.fmt(f),
            Self::View(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Host(e) => Some(e),
            Self::View(e) => Some(e),
        }
    }
}

impl From<HostError> for Error {
    fn from(e: HostError) -> Self {
        Self::Host(e)
    }
}

impl From<view::ViewError> for Error {
    fn from(e: view::ViewError) -> Self {
        Self::View(e)
    }
}

/// Runs the command line `cli` (no subcommand: the main job).
pub fn execute(cli: &Cli) -> Result<Report, Error> {
    let mut params = params::Params::load(cli.params.as_deref())?;
    params.plant =
        as_built::load_plant(cli.plant.as_deref(), cli.as_built, cli.params.as_deref())?.map(Box::new);
    match &cli.command {
        Some(Command::View(a)) => Ok(view::run(&params, a, cli.json)?),
        _ => Ok(command(cli, &params)?),
    }
}

/// Every command but `view`.
fn command(cli: &Cli, params: &params::Params) -> Result<Report, HostError> {
    let Some(command) = &cli.command else {
        let out = std::path::Path::new("runs/latest");
        let table = run::main_job(params, out, 1.5, 1)?;
        return Ok(Report {
            json: serde_json::json!({ "out": out.display().to_string() }),
            text: table,
        });
    };
    match command {
        Command::Run(a) => {
            let spec = run::RunSpec {
                strategy: a.strategy,
                scenario: a.scenario,
                duration_s: a.duration,
                rate_hz: a.rate_hz,
                seed: a.seed,
                out: a.out.clone(),
                progress: !cli.json,
                faults: a.faults.clone().unwrap_or_default(),
            };
            let r = run::run_one(&spec, params, &a.link)?;
            let text = format!(
                "{}wrote {}/samples.csv, summary.json and plots\n",
                run::comparison_table(&[(a.strategy, r.summary.clone())]),
                a.out.display()
            );
            Ok(Report {
                json: r.summary.to_json(),
                text,
            })
        }
        Command::Ik(a) => kinematics_cmd::ik(params, a),
        Command::Fk(a) => kinematics_cmd::fk(params, a),
        Command::Jacobian(a) => kinematics_cmd::jacobian(params, a),
        Command::Workspace(a) => kinematics_cmd::workspace(params, a, !cli.json),
        Command::Dynamics(d) => dynamics_cmd::run(params, d),
        Command::Analyze(a) => poles_cmd::run(params, a),
        Command::Device(a) => device::run(a, cli.json),
        Command::Design(a) => design_cmd::run(params, a, !cli.json),
        Command::View(_) => Err(HostError::input("host-sim view runs through execute")),
        Command::Emulate(a) => emulate(a, params, cli.json),
        Command::Robustness(a) => robustness::run(params, a, !cli.json),
        Command::Faults(a) => {
            let options = fault_matrix::MatrixOptions {
                strategies: a.strategies.clone(),
                duration_s: a.duration,
                qemu: !a.no_qemu,
                vboard: !a.no_vboard,
                out: a.out.clone(),
                progress: !cli.json,
                seed: a.seed,
            };
            let (rows, text) = fault_matrix::run_matrix(params, &options)?;
            Ok(Report {
                json: fault_matrix::to_json(&rows, &fault_matrix::MatrixLimits::default()),
                text,
            })
        }
        Command::Stability(a) => stability::run(params, a, !cli.json),
        Command::Identify(a) => identify::run(params, a, cli.json),
    }
}

/// `host-sim emulate`: starts the [`delta_link::emulator::Emulator`], prints the
/// port to open (stdout, at once: `serial:/dev/pts/N`, or with `--json` the
/// line `{"link": "serial:/dev/pts/N"}`) and runs until `--duration` or an
/// interrupt; reports the device's counters.
fn emulate(args: &cli::EmulateArgs, params: &params::Params, json_out: bool) -> Result<Report, HostError> {
    use std::io::Write as _;
    let duration = match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0 && d < 1e7) => {
            return Err(HostError::input(format!(
                "--duration {d}: must be a positive number of seconds"
            )))
        }
        d => d.map(std::time::Duration::from_secs_f64),
    };
    let emulator = delta_link::emulator::Emulator::start_with_plant(
        delta_link::emulator::EmulatorOptions {
            telemetry_every: args.telemetry_every,
            host_window_ticks: None,
        },
        run::sim_config(
            params,
            f64::from(delta_controller::Config::default().tick_rate_hz),
            1,
        ),
    )?;
    let spec = emulator.spec();
    eprintln!(
        "host-sim: emulated board running at {} — open it as {spec} (e.g. DELTA_HAPTICS_LINK={spec}); {}",
        emulator.path().display(),
        match duration {
            Some(d) => format!("stops after {:.0} s", d.as_secs_f64()),
            None => "Ctrl-C stops it".into(),
        }
    );
    if json_out {
        println!("{}", serde_json::json!({ "link": spec }));
    } else {
        println!("{spec}");
    }
    let _ = std::io::stdout().flush();
    let start = std::time::Instant::now();
    while duration.map_or(true, |d| start.elapsed() < d) && emulator.is_running() {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let stats = emulator.stop()?;
    let json = serde_json::json!({
        "link": spec,
        "ticks": stats.ticks,
        "late": stats.late,
        "dropped_frames": stats.dropped_frames,
        "sent_bytes": stats.sent_bytes,
        "received_bytes": stats.received_bytes,
        "max_host_silence_ticks": stats.max_host_silence_ticks,
        "commands_applied": stats.session.applied,
        "commands_refused": stats.session.refused,
        "link_errors": stats.session.link_errors,
        "hellos": stats.session.hellos,
    });
    let text = format!(
        "emulator: {} ticks ({} late), {} B sent, {} B received (host silent for {} ticks at most), {} frames dropped; {} commands applied, {} refused, {} link errors, {} handshakes\n",
        stats.ticks,
        stats.late,
        stats.sent_bytes,
        stats.received_bytes,
        stats.max_host_silence_ticks,
        stats.dropped_frames,
        stats.session.applied,
        stats.session.refused,
        stats.session.link_errors,
        stats.session.hellos
    );
    Ok(Report { json, text })
}
