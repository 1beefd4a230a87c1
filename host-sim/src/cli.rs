//! Command-line interface (clap). The command names, flags and JSON keys are a
//! public interface documented in the README: keep them stable.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use delta_research::evaluate::Objective;
use delta_research::workspace::Estimator;

use crate::run::Scenario;
use delta_link::{LinkSpec, SimUser, SpecError};

/// Parses a `--link` value: `in-process`, `qemu`, `vboard`, `pty` or
/// `serial:PATH[@BAUD]` (the runs' user is their scenario's, so not
/// `sim:hand`).
pub fn parse_link(s: &str) -> Result<LinkSpec, String> {
    match s.parse::<LinkSpec>() {
        Ok(LinkSpec::InProcess { user: SimUser::Hand }) => Err(format!(
            "--link {s}: a run's user is its --scenario; use --link in-process"
        )),
        Ok(link) => Ok(link),
        Err(SpecError::Serial(reason)) => Err(reason),
        Err(SpecError::Unknown | SpecError::UnknownSimUser) => Err(format!(
            "unknown link '{s}' (expected in-process, qemu, vboard, pty or serial:PATH[@BAUD])"
        )),
    }
}

/// A value parser for one of `all`, by `name`: clap lists the names in
/// `--help` and in its errors (the domain types stay free of clap).
fn one_of<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(all.iter().map(|&v| name(v))).try_map(move |s: String| {
        all.iter()
            .copied()
            .find(|&v| name(v) == s)
            .ok_or_else(|| format!("unknown value '{s}'"))
    })
}

/// `--scenario`: walls or circle.
fn scenario_parser() -> impl clap::builder::TypedValueParser<Value = Scenario> {
    one_of(&Scenario::ALL, Scenario::name)
}

/// `--objective`: isotropy, dexterity, workspace, force, inertia, friction, wall.
fn objective_parser() -> impl clap::builder::TypedValueParser<Value = Objective> {
    one_of(&Objective::ALL, Objective::name)
}

/// `--estimator`: midpoint or matlab.
fn estimator_parser() -> impl clap::builder::TypedValueParser<Value = Estimator> {
    one_of(&Estimator::ALL, Estimator::name)
}

/// Simulator and analysis tools of the delta-haptics Delta manipulator.
#[derive(Debug, Parser)]
#[command(name = "host-sim", version, about)]
pub struct Cli {
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub json: bool,
    /// TOML file overriding parameters (`[geometry]` ...); unknown keys are an error.
    #[arg(long, global = true, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// The simulated device, when it is not the controller's model: a TOML
    /// file of the --params schema with [[legs]] and [as_built] (keys left
    /// out take --params' values); see docs/as-built.md.
    #[arg(long, global = true, value_name = "FILE.toml")]
    pub plant: Option<PathBuf>,
    /// The simulated device drawn from the build tolerances with this seed
    /// (around --plant's device if given, else the built-in nominal device,
    /// whatever --params says: a seed is one device); see docs/as-built.md.
    #[arg(long = "as-built", global = true, value_name = "SEED")]
    pub as_built: Option<u64>,
    /// What to do; without a subcommand, the main job: the walls scenario for
    /// the four strategies, written under runs/latest/.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inverse kinematics: actuated and passive angles for a platform position.
    Ik(IkArgs),
    /// Forward kinematics: platform position for actuated angles.
    Fk(ThetaArgs),
    /// Jacobian, singularity measures and local isotropy at actuated angles.
    Jacobian(ThetaArgs),
    /// Workspace volume and global isotropy index by the grid method (3.8, 3.9).
    Workspace(WorkspaceArgs),
    /// Simulate the device through a scenario; writes samples.csv, summary.json and plots.
    Run(RunArgs),
    /// Mechanism dynamics of section 4.3 (no motor electrics, as Appendix B).
    #[command(subcommand)]
    Dynamics(DynamicsCommand),
    /// Closed-loop poles of the position (7.2) and force (7.3) loops: printed plants vs our model.
    Analyze(AnalyzeArgs),
    /// Talk to a connected device (board, or QEMU on a pty) over the protocol.
    Device(DeviceArgs),
    /// Dimensional synthesis (3.9): optimise a_1, a_2, L_P, L_B, or sweep the haptic Pareto front.
    Design(DesignArgs),
    /// Live 3D view of a run in the browser (127.0.0.1 only), or --replay of a recorded run.
    View(ViewArgs),
    /// The fault matrix: every injectable fault through the walls scenario, one row each.
    Faults(FaultsArgs),
    /// Stability map: the stiffest wall each loop rate and grip renders, with and without passivity control, next to the bounds.
    Stability(StabilityArgs),
    /// Identification: the device's excitation run, the base-parameter fit, identified.toml (docs/bring-up.md).
    Identify(crate::identify::IdentifyArgs),
    /// A free-running device (controller + plant at 1 kHz, the board's streaming protocol) on a pseudo-terminal: open serial:/dev/pts/N.
    Emulate(EmulateArgs),
    /// Robustness over many as-built devices: walls and circle for each strategy, uncalibrated and calibrated.
    Robustness(RobustnessArgs),
}

/// `robustness` arguments.
#[derive(Debug, Args)]
pub struct RobustnessArgs {
    /// Number of as-built devices (seeds 1..=N).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub devices: u32,
    /// Strategies (repeat the flag or separate with commas).
    #[arg(long = "strategy", value_parser = parse_strategy, value_delimiter = ',',
          default_values = ["impedance", "admittance", "force", "modal"])]
    pub strategies: Vec<delta_core::control::Strategy>,
    /// Recorded duration of each run, s.
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    pub duration: f64,
    /// Output directory (robustness.json, robustness.png, index.html).
    #[arg(long, default_value = "runs/robustness")]
    pub out: PathBuf,
    /// Skip the stiffest-stable-wall maps of the worst and the well-lubricated devices.
    #[arg(long)]
    pub no_stability: bool,
}

/// `emulate` arguments.
#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// Send State and Telemetry every N ticks (1: every tick, the board on USB; 20: its UART).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub telemetry_every: u32,
    /// Stop after this many seconds (default: run until interrupted).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
}

/// `faults` arguments.
#[derive(Debug, Args)]
pub struct FaultsArgs {
    /// Strategies to run the matrix for (repeat the flag or separate with commas).
    #[arg(long = "strategy", value_parser = parse_strategy, value_delimiter = ',',
          default_values = ["impedance", "admittance"])]
    pub strategies: Vec<delta_core::control::Strategy>,
    /// Recorded duration of each run, s (the faults start at 0.6 s).
    #[arg(long, default_value_t = 4.0, allow_hyphen_values = true)]
    pub duration: f64,
    /// Skip the QEMU runs of the link faults (in-process only).
    #[arg(long)]
    pub no_qemu: bool,
    /// Skip the rows on the virtual board (the board faults `board-panic`,
    /// `board-hang`, `break-input`, and the link faults but the host stall,
    /// over `--link vboard`).
    #[arg(long)]
    pub no_vboard: bool,
    /// Seed of the sensor noise and of the random link faults.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (faults.json, faults.txt).
    #[arg(long, default_value = "runs/faults")]
    pub out: PathBuf,
}

/// `stability` arguments (the point grid).
#[derive(Debug, Args)]
pub struct StabilityArgs {
    /// Wall stiffnesses per series, log-spaced from --min-stiffness to --max-stiffness.
    #[arg(long, default_value_t = 9, value_parser = clap::value_parser!(u32).range(2..=60))]
    pub points: u32,
    /// Smallest wall stiffness, N/m.
    #[arg(long = "min-stiffness", default_value_t = 1000.0, allow_hyphen_values = true)]
    pub min_stiffness_n_per_m: f64,
    /// Largest wall stiffness, N/m.
    #[arg(
        long = "max-stiffness",
        default_value_t = 100_000.0,
        allow_hyphen_values = true
    )]
    pub max_stiffness_n_per_m: f64,
    /// Wall dampings B, N·s/m (comma-separated).
    #[arg(
        long = "damping",
        value_delimiter = ',',
        default_value = "0,0.5",
        allow_hyphen_values = true
    )]
    pub damping_n_s_per_m: Vec<f64>,
    /// Loop rates, Hz (comma-separated, each in [1000, 8000]).
    #[arg(
        long = "rates",
        value_delimiter = ',',
        default_value = "1000,2000,4000,8000",
        allow_hyphen_values = true
    )]
    pub rates_hz: Vec<f64>,
    /// Simulated time per point, s (the last 0.1 s is judged).
    #[arg(long = "duration", default_value_t = 0.3, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (stability.json, stability.png).
    #[arg(long, default_value = "runs/stability")]
    pub out: PathBuf,
    /// Skip the check of every strategy coupled to the light and firm hands.
    #[arg(long)]
    pub no_hand_checks: bool,
}

/// `design` arguments (bounds and constraints: the `[design]` table of --params).
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Grid cells per axis of the W and η estimates.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(4..=400))]
    pub grid: u32,
    /// Objective: isotropy (global isotropy index η, 3.9.2, maximised: the
    /// dissertation's), dexterity (global dexterity index, 3.9.1), workspace
    /// (volume W, 3.8.1), force (continuous force in every direction over the
    /// required workspace), inertia (apparent inertia at the handle,
    /// minimised), friction (dry friction at the handle, minimised), wall
    /// (stable wall stiffness 2b/T).
    #[arg(long, value_parser = objective_parser(), default_value = "isotropy")]
    pub objective: Objective,
    /// Grid estimator of W and η: midpoint (cell-centred grid, all three
    /// legs tested) or matlab (port of the dissertation's MATLAB routines:
    /// leg 1 only, biased grid).
    #[arg(long, value_parser = estimator_parser(), default_value = "midpoint")]
    pub estimator: Estimator,
    /// Sweep the design space instead and write the Pareto front (pareto.json, pareto.png) into --out.
    #[arg(long)]
    pub pareto: bool,
    /// Output directory of --pareto.
    #[arg(long, default_value = "runs/design")]
    pub out: PathBuf,
}

/// `view` arguments.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Where the controller runs: in-process, qemu, serial:PATH[@BAUD] or pty (as for `run`).
    #[arg(long, default_value = "in-process", conflicts_with = "replay", value_parser = parse_link)]
    pub link: LinkSpec,
    /// Strategy of the first run (the page can pick another).
    #[arg(long, value_parser = parse_strategy, default_value = "impedance", conflicts_with = "replay")]
    pub strategy: delta_core::control::Strategy,
    /// Scenario: walls or circle.
    #[arg(long, value_parser = scenario_parser(), default_value = "walls", conflicts_with = "replay")]
    pub scenario: Scenario,
    /// Play a recorded run (RUN_DIR/samples.csv) with a time slider instead of running one.
    #[arg(long, value_name = "RUN_DIR")]
    pub replay: Option<PathBuf>,
    /// Port on 127.0.0.1; 0 picks a free one.
    #[arg(long, default_value_t = 8014)]
    pub port: u16,
    /// Open the page with xdg-open (if there is one).
    #[arg(long)]
    pub open: bool,
    /// Recorded duration of each run after activation, s.
    #[arg(
        long,
        default_value_t = 1.5,
        conflicts_with = "replay",
        allow_hyphen_values = true
    )]
    pub duration: f64,
    /// Pace: simulated seconds per wall-clock second (1 = real time, 0.25 = slow motion).
    #[arg(
        long,
        default_value_t = 1.0,
        conflicts_with = "replay",
        allow_hyphen_values = true
    )]
    pub speed: f64,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1, conflicts_with = "replay")]
    pub seed: u64,
    /// Directory of the recorded runs (each run in a new NNN-strategy/ inside).
    #[arg(long, default_value = "runs/view", conflicts_with = "replay")]
    pub out: PathBuf,
}

/// `device` arguments.
#[derive(Debug, Args)]
pub struct DeviceArgs {
    /// The device's serial port: serial:PATH[@BAUD] (8N1, 115200 baud by default).
    #[arg(long, value_name = "serial:PATH[@BAUD]", value_parser = parse_link)]
    pub link: LinkSpec,
    /// Seconds to wait for each answer after the handshake (a command's
    /// acknowledgement, each telemetry frame).
    #[arg(long, default_value_t = 3.0, allow_hyphen_values = true)]
    pub timeout: f64,
    /// Seconds the handshake may take (a device may notice a new connection
    /// only after a second or more).
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    pub handshake_timeout: f64,
    /// What to do.
    #[command(subcommand)]
    pub action: DeviceAction,
}

/// `device` subcommands.
#[derive(Debug, Subcommand)]
pub enum DeviceAction {
    /// Handshake: protocol version, firmware version, board, tick rate.
    Hello,
    /// Handshake and the latest telemetry frame, if the device streams any.
    Status,
    /// Print telemetry frames as they stream (JSON lines with --json).
    Telemetry {
        /// Frames to print.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        count: u32,
    },
    /// Enable the motors (after selecting --strategy, if given).
    Enable {
        /// Strategy to select first: impedance, admittance, force, modal, computed-torque, pd-gravity.
        #[arg(long, value_parser = parse_strategy)]
        strategy: Option<delta_core::control::Strategy>,
    },
    /// Disable the motors.
    Disable,
    /// Emergency stop.
    Estop,
    /// Clear a latched fault (after its cause is gone): Idle again if the
    /// device is homed, else it homes again.
    ClearFault,
}

/// `analyze` arguments (none: the operating point is the dissertation's (0, 0, 0.091) m).
#[derive(Debug, Args)]
pub struct AnalyzeArgs {}

/// `run` arguments.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Control strategy: impedance, admittance, force, modal, computed-torque, pd-gravity.
    #[arg(long, value_parser = parse_strategy)]
    pub strategy: delta_core::control::Strategy,
    /// Scenario: walls (section 7.1 user forces against the two walls) or circle (section 9.1 hand).
    #[arg(long, value_parser = scenario_parser(), default_value = "walls")]
    pub scenario: Scenario,
    /// Recorded duration after activation, s.
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    pub duration: f64,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    pub rate_hz: f64,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Where the controller runs: in-process (software in the loop); qemu (the
    /// firmware in QEMU, started by host-sim); vboard (the stm32f407 release
    /// image on the virtual board, in lockstep); serial:PATH[@BAUD] (a device on
    /// a serial port, 8N1, 115200 baud by default); pty (a virtual serial port
    /// /dev/pts/N for the device to connect to, e.g. QEMU's `-serial
    /// /dev/pts/N`; waits 60 s or HOST_SIM_PTY_TIMEOUT_S seconds).
    #[arg(long, default_value = "in-process", value_parser = parse_link)]
    pub link: LinkSpec,
    /// Faults to inject: KIND[:INDEX][=VALUE][@START_S[+DURATION_S]],...
    /// (loss, corrupt, duplicate, reorder, command-lost, stall, latency,
    /// jitter, encoder-glitch, encoder-jump, encoder-stuck, force-spike,
    /// force-offset, force-saturation, force-noise, motor-disconnected,
    /// supply-sag; board-panic, board-hang, break-input on --link vboard;
    /// see docs/safety.md). The host recovers from device faults
    /// once they are over.
    #[arg(long, value_name = "SPEC", value_parser = parse_faults, allow_hyphen_values = true)]
    pub faults: Option<crate::faults::FaultSpec>,
}

/// Parses a `--faults` SPEC.
pub fn parse_faults(s: &str) -> Result<crate::faults::FaultSpec, String> {
    s.parse()
}

/// Parses a strategy name.
pub fn parse_strategy(s: &str) -> Result<delta_core::control::Strategy, String> {
    delta_core::control::Strategy::from_name(s).ok_or_else(|| {
        format!("unknown strategy '{s}' (expected impedance, admittance, force, modal, computed-torque or pd-gravity)")
    })
}

/// `dynamics` subcommands.
#[derive(Debug, Subcommand)]
pub enum DynamicsCommand {
    /// Forward dynamics: joint accelerations θ̈ = M⁻¹(Γ + JᵀF − C − G).
    Fd(FdArgs),
    /// Inverse dynamics: actuator torques for a motion (section 4.2).
    Id(IdArgs),
    /// Gravity torques G(θ): the actuator torques that hold the platform still.
    Gravity(ThetaArgs),
}

/// `dynamics fd` arguments.
#[derive(Debug, Args)]
pub struct FdArgs {
    /// Actuated angles θ11,θ21,θ31, rad.
    #[arg(long, value_name = "T1,T2,T3", value_parser = parse_triple, allow_hyphen_values = true)]
    pub theta: Triple,
    /// Joint rates, rad/s.
    #[arg(long, value_name = "W1,W2,W3", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub omega: Triple,
    /// Actuator torques, N·m.
    #[arg(long, value_name = "T1,T2,T3", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub tau: Triple,
    /// External force on the platform, N.
    #[arg(long, value_name = "FX,FY,FZ", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub fext: Triple,
}

/// `dynamics id` arguments.
#[derive(Debug, Args)]
pub struct IdArgs {
    /// Actuated angles θ11,θ21,θ31, rad.
    #[arg(long, value_name = "T1,T2,T3", value_parser = parse_triple, allow_hyphen_values = true)]
    pub theta: Triple,
    /// Joint rates, rad/s.
    #[arg(long, value_name = "W1,W2,W3", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub omega: Triple,
    /// Joint accelerations, rad/s².
    #[arg(long, value_name = "A1,A2,A3", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub alpha: Triple,
    /// External force on the platform, N.
    #[arg(long, value_name = "FX,FY,FZ", value_parser = parse_triple, allow_hyphen_values = true, default_value = "0,0,0")]
    pub fext: Triple,
}

/// Three comma-separated finite numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triple(pub [f64; 3]);

/// Parses `A,B,C` into three finite numbers.
pub fn parse_triple(s: &str) -> Result<Triple, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers, got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; 3];
    for (slot, p) in out.iter_mut().zip(&parts) {
        let v: f64 = p.parse().map_err(|_| format!("'{p}' is not a number"))?;
        if !v.is_finite() {
            return Err(format!("'{p}' is not a finite number"));
        }
        *slot = v;
    }
    Ok(Triple(out))
}

/// Parses `LO,HI` (rad).
pub fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match nums {
        Ok(v) if v.len() == 2 && v.iter().all(|x| x.is_finite()) && v[0] < v[1] => Ok((v[0], v[1])),
        _ => Err("expected LO,HI with two finite numbers, LO < HI".into()),
    }
}

/// `ik` arguments.
#[derive(Debug, Args)]
pub struct IkArgs {
    /// Platform position X,Y,Z in metres.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_triple, allow_hyphen_values = true)]
    pub xyz: Triple,
}

/// Arguments naming the three actuated angles.
#[derive(Debug, Args)]
pub struct ThetaArgs {
    /// Actuated angles θ11,θ21,θ31 in radians.
    #[arg(long, value_name = "T1,T2,T3", value_parser = parse_triple, allow_hyphen_values = true)]
    pub theta: Triple,
}

/// `workspace` arguments.
#[derive(Debug, Args)]
pub struct WorkspaceArgs {
    /// Grid points per axis.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub grid: u32,
    /// Count only Z > 0 (the device's usable half-space).
    #[arg(long)]
    pub z_positive: bool,
    /// Estimator: midpoint (cell-centred grid, all three legs tested) or
    /// matlab (port of the dissertation's MATLAB routines: leg 1 only,
    /// biased grid).
    #[arg(long, value_parser = estimator_parser(), default_value = "midpoint")]
    pub estimator: Estimator,
    /// Limits LO,HI (rad) of the passive angles θ_i2 for the restricted volume.
    #[arg(long, value_name = "LO,HI", value_parser = parse_pair, allow_hyphen_values = true)]
    pub theta2_limits: Option<(f64, f64)>,
    /// Limits LO,HI (rad) of the passive angles θ_i3 for the restricted volume.
    #[arg(long, value_name = "LO,HI", value_parser = parse_pair, allow_hyphen_values = true)]
    pub theta3_limits: Option<(f64, f64)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples() {
        assert_eq!(parse_triple("0, 0,0.07"), Ok(Triple([0.0, 0.0, 0.07])));
        assert!(parse_triple("1,2").is_err());
        assert!(parse_triple("1,2,x").unwrap_err().contains("'x'"));
        assert!(parse_triple("1,2,NaN").is_err());
        assert!(parse_triple("1,2,inf").is_err());
    }

    #[test]
    fn pairs() {
        assert_eq!(parse_pair("-0.5,0.5"), Ok((-0.5, 0.5)));
        assert!(parse_pair("0.5,-0.5").is_err());
    }

    #[test]
    fn cli_is_well_formed() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
