//! Project automation. `cargo xtask test` is the single test entry point used
//! locally and by CI (`.ci/run`): on a machine with only Rust installed it adds
//! what it needs (the thumbv7em-none-eabihf target, rustfmt, clippy,
//! `flip-link` from crates.io for the STM32 board's link, and
//! `qemu-system-arm` and `chromium` with apt-get), then runs formatting,
//! lints, the no_std cross builds, both firmware boards (the STM32 board's
//! host-tested logic crate included), and the workspace tests (which include
//! the processor-in-the-loop run of the firmware in QEMU and the browser tests
//! of `host-sim view` in headless Chromium). `cargo xtask mcu-bench [--json]`
//! measures the control tick on the emulated MCU ([`mcu_bench`]);
//! `cargo xtask firmware BOARD` builds a firmware board. Each installs what
//! it needs first when it is missing, saying so ([`setup`]).

use std::process::{Command, ExitCode};
use std::time::Instant;

use setup::{output, run, say, THUMB};

mod mcu_bench;
mod setup;

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Runs `cargo ARGS` in `dir` (a firmware board: its own cargo workspace,
/// with its own target directory), echoing the command when `echo`.
fn cargo_in(dir: &str, args: &[&str], echo: bool) -> Result<(), String> {
    cargo_in_env(dir, args, echo, &[])
}

/// The firmware image of `firmware/stm32f407` built for a tick rate other
/// than its default 1 kHz: `DELTA_TICK_RATE_HZ=<rate>` into its own target
/// directory (as `delta_link::vboard::locate_or_build_image_at` builds it).
const STM32_8KHZ: (&str, &str) = ("8000", "target/tick-8000hz");

/// [`cargo_in`] with environment variables set (`DELTA_TICK_RATE_HZ`, the
/// firmware's build-time tick rate, is cleared unless given).
fn cargo_in_env(dir: &str, args: &[&str], echo: bool, envs: &[(&str, &str)]) -> Result<(), String> {
    let cargo = cargo();
    if echo {
        let shown: String = envs.iter().map(|(k, v)| format!("{k}={v} ")).collect();
        setup::echo(&format!("    $ (cd {dir} && {shown}{cargo} {})", args.join(" ")));
    }
    let status = setup::command(&cargo)
        .args(args)
        .current_dir(dir)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("DELTA_TICK_RATE_HZ")
        .envs(envs.iter().copied())
        .status()
        .map_err(|e| format!("cannot start cargo in {dir}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`cargo {}` in {dir} failed ({status})", args.join(" ")))
    }
}

/// The virtual board (`firmware/vboard`, its own workspace: unicorn,
/// GPL-2.0): lints and its tests, which run the release image of
/// firmware/stm32f407 built just before.
fn virtual_board() -> Result<(), String> {
    let dir = "firmware/vboard";
    say(&format!(
        "virtual board: the stm32f407 release image on unicorn, with the plant in the loop ({dir})"
    ));
    let in_dir = |args: &[&str]| cargo_in(dir, args, true);
    in_dir(&["fmt", "--all", "--check"])?;
    in_dir(&["clippy", "--release", "--all-targets", "--", "-D", "warnings"])?;
    in_dir(&["test", "--release"])
}

/// The host's target triple (`rustc -vV`), for host tests inside a
/// firmware workspace whose default target is the MCU.
fn host_triple() -> Result<String, String> {
    let info = output("rustc", &["-vV"]).ok_or("cannot run `rustc -vV`")?;
    info.lines()
        .find_map(|l| l.strip_prefix("host: "))
        .map(|h| h.trim().to_string())
        .ok_or_else(|| "`rustc -vV` printed no host triple".into())
}

/// Builds (and lints) a firmware board; each is its own cargo workspace.
fn firmware(board: &str) -> Result<(), String> {
    let dir = format!("firmware/{board}");
    say(&format!(
        "firmware board {board}: clippy and release build ({dir})"
    ));
    let in_dir = |args: &[&str]| cargo_in(&dir, args, true);
    in_dir(&["fmt", "--all", "--check"])?;
    in_dir(&["clippy", "--release", "--", "-D", "warnings"])?;
    in_dir(&["build", "--release"])?;
    if board == "stm32f407" {
        let (rate, target) = STM32_8KHZ;
        say(&format!(
            "firmware board {board}: the {rate} Hz image (release, {dir}/{target})"
        ));
        cargo_in_env(
            &dir,
            &["build", "--release", "--target-dir", target],
            true,
            &[("DELTA_TICK_RATE_HZ", rate)],
        )?;
        let host = host_triple()?;
        say(&format!(
            "firmware board {board}: the board's logic crate (delta-board-logic) on the host ({host})"
        ));
        let logic = ["-p", "delta-board-logic", "--target", host.as_str()];
        in_dir(
            &[
                &["clippy"][..],
                &logic,
                &["--all-targets", "--", "-D", "warnings"],
            ]
            .concat(),
        )?;
        in_dir(&[&["test"][..], &logic].concat())?;
    }
    Ok(())
}

/// The MuJoCo peer comparison (benches/benches/peer.rs), optional: it runs
/// when the Python package `mujoco` is importable, and is skipped with a
/// message otherwise (the test command never installs it, so it does not
/// depend on PyPI being reachable). It checks that both simulators run the
/// scenario and reports their accuracy and speed; it asserts nothing about
/// speed.
fn peer_comparison(cargo: &str) -> Result<(), String> {
    let importable = Command::new("python3")
        .args(["-c", "import mujoco"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !importable {
        say("MuJoCo peer comparison skipped: the Python package `mujoco` is not installed (optional; `pip install mujoco` to include it)");
        return Ok(());
    }
    say("MuJoCo peer comparison (quick): cargo bench -p delta-benches --bench peer -- --quick");
    run(
        cargo,
        &["bench", "-p", "delta-benches", "--bench", "peer", "--", "--quick"],
    )
}

fn test() -> Result<(), String> {
    let cargo = cargo();
    let start = Instant::now();
    setup::ensure_target()?;
    setup::ensure_components()?;
    setup::ensure_qemu("the processor-in-the-loop tests")?;
    setup::ensure_flip_link(&cargo)?;
    setup::ensure_vboard_build_deps()?;
    setup::ensure_chromium();
    say("checking formatting (cargo fmt --check)");
    run(&cargo, &["fmt", "--all", "--", "--check"])?;
    say("lints (cargo clippy --all-targets -- -D warnings)");
    run(
        &cargo,
        &["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"],
    )?;
    say(&format!(
        "no_std builds of delta-core, delta-proto and delta-controller for {THUMB}"
    ));
    run(
        &cargo,
        &[
            "build",
            "-p",
            "delta-core",
            "--no-default-features",
            "--target",
            THUMB,
        ],
    )?;
    run(
        &cargo,
        &[
            "build",
            "-p",
            "delta-proto",
            "--no-default-features",
            "--target",
            THUMB,
        ],
    )?;
    run(&cargo, &["build", "-p", "delta-controller", "--target", THUMB])?;
    firmware("stm32f407")?;
    virtual_board()?;
    firmware("qemu")?;
    say("workspace tests (cargo test), including processor-in-the-loop under QEMU and headless Chromium");
    run(&cargo, &["test", "--workspace"])?;
    peer_comparison(&cargo)?;
    say(&format!(
        "all checks passed in {:.0} s",
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// `cargo xtask firmware BOARD`: what the board needs (the MCU target,
/// flip-link for the STM32 board), then its release build.
fn build_firmware(args: &[String]) -> Result<(), String> {
    let [board] = args else {
        return Err("usage: cargo xtask firmware stm32f407|qemu".into());
    };
    if !["stm32f407", "qemu"].contains(&board.as_str()) {
        return Err(format!("unknown firmware board {board} (stm32f407 or qemu)"));
    }
    let cargo = cargo();
    setup::ensure_board(board, &cargo)?;
    let dir = format!("firmware/{board}");
    say(&format!("firmware board {board}: release build ({dir})"));
    cargo_in(&dir, &["build", "--release"], true)?;
    say(&format!(
        "built {dir}/target/{THUMB}/release/delta-firmware-{board}"
    ));
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => test(),
        Some("mcu-bench") => mcu_bench::run(&args[1..]),
        Some("firmware") => build_firmware(&args[1..]),
        _ => {
            eprintln!(
                "usage: cargo xtask test    # fmt, clippy, no_std builds, firmware, tests incl. QEMU (what CI runs)\n       \
                 cargo xtask mcu-bench [--json] [--duration S] [--rate-hz N]    # tick cost per strategy on the emulated Cortex-M4F, sizes\n       \
                 cargo xtask firmware stm32f407|qemu    # installs the MCU target (and flip-link) when missing, builds the board (release)"
            );
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("\nxtask: FAILED: {e}");
            ExitCode::FAILURE
        }
    }
}
