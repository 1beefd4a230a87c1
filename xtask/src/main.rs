//! Project automation. `cargo xtask test` is the single test entry point used
//! locally and by CI (`.ci/run`): on a machine with only Rust installed it adds
//! what it needs (the thumbv7em-none-eabihf target, rustfmt, clippy, and
//! `qemu-system-arm` with apt-get), then runs formatting, lints, the no_std
//! cross builds, both firmware boards, and the workspace tests (which include
//! the processor-in-the-loop run of the firmware in QEMU). `cargo xtask
//! mcu-bench [--json]` measures the control tick on the emulated MCU
//! ([`mcu_bench`]).

use std::process::{Command, ExitCode};
use std::time::Instant;

mod mcu_bench;

const THUMB: &str = "thumbv7em-none-eabihf";

fn say(msg: &str) {
    println!("\n==> xtask: {msg}");
}

fn run(program: &str, args: &[&str]) -> Result<(), String> {
    println!("    $ {program} {}", args.join(" "));
    let start = Instant::now();
    let status = Command::new(program)
        .args(args)
        .status()
        .map_err(|e| format!("cannot start {program}: {e}"))?;
    println!("    ({:.1} s)", start.elapsed().as_secs_f64());
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{program} {}` failed ({status})", args.join(" ")))
    }
}

fn output(program: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(program).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Installs the cross target and components when rustup is there and they are missing.
fn ensure_toolchain() -> Result<(), String> {
    let Some(installed) = output("rustup", &["target", "list", "--installed"]) else {
        say("rustup not found; assuming the toolchain already has the thumbv7em-none-eabihf target");
        return Ok(());
    };
    if installed.lines().any(|l| l.trim() == THUMB) {
        say(&format!("target {THUMB} is installed"));
    } else {
        say(&format!(
            "installing the Rust target {THUMB} with rustup (needed for the no_std build)"
        ));
        run("rustup", &["target", "add", THUMB])?;
    }
    let components = output("rustup", &["component", "list", "--installed"]).unwrap_or_default();
    for comp in ["rustfmt", "clippy"] {
        if !components.lines().any(|l| l.starts_with(comp)) {
            say(&format!("installing the rustup component {comp}"));
            run("rustup", &["component", "add", comp])?;
        }
    }
    Ok(())
}

/// Installs qemu-system-arm with apt-get when it is not on PATH (the
/// processor-in-the-loop tests need it).
fn ensure_qemu() -> Result<(), String> {
    if output("qemu-system-arm", &["--version"]).is_some() {
        say("qemu-system-arm is installed");
        return Ok(());
    }
    say("qemu-system-arm is missing: installing it with apt-get (needed by the processor-in-the-loop tests)");
    let sudo = output("id", &["-u"]).is_some_and(|u| u.trim() != "0");
    let apt = |args: &[&str]| -> Result<(), String> {
        if sudo {
            let mut a = vec!["apt-get"];
            a.extend_from_slice(args);
            run("sudo", &a)
        } else {
            run("apt-get", args)
        }
    };
    apt(&["update", "-qq"])?;
    apt(&["install", "-y", "-qq", "qemu-system-arm"])?;
    if output("qemu-system-arm", &["--version"]).is_none() {
        return Err("qemu-system-arm still not found after apt-get install".into());
    }
    Ok(())
}

/// Builds (and lints) a firmware board; each is its own cargo workspace.
fn firmware(cargo: &str, board: &str) -> Result<(), String> {
    let dir = format!("firmware/{board}");
    say(&format!(
        "firmware board {board}: clippy and release build ({dir})"
    ));
    let in_dir = |args: &[&str]| -> Result<(), String> {
        println!("    $ (cd {dir} && {cargo} {})", args.join(" "));
        let status = Command::new(cargo)
            .args(args)
            .current_dir(&dir)
            .env_remove("CARGO_TARGET_DIR")
            .status()
            .map_err(|e| format!("cannot start cargo in {dir}: {e}"))?;
        if status.success() {
            Ok(())
        } else {
            Err(format!("`cargo {}` in {dir} failed ({status})", args.join(" ")))
        }
    };
    in_dir(&["fmt", "--check"])?;
    in_dir(&["clippy", "--release", "--", "-D", "warnings"])?;
    in_dir(&["build", "--release"])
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
    ensure_toolchain()?;
    ensure_qemu()?;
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
    firmware(&cargo, "stm32f407")?;
    firmware(&cargo, "qemu")?;
    say("workspace tests (cargo test), including processor-in-the-loop under QEMU");
    run(&cargo, &["test", "--workspace"])?;
    peer_comparison(&cargo)?;
    say(&format!(
        "all checks passed in {:.0} s",
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => test(),
        Some("mcu-bench") => mcu_bench::run(&args[1..]),
        _ => {
            eprintln!(
                "usage: cargo xtask test    # fmt, clippy, no_std builds, firmware, tests incl. QEMU (what CI runs)\n       \
                 cargo xtask mcu-bench [--json] [--duration S] [--rate-hz N]    # tick cost per strategy on the emulated Cortex-M4F, sizes"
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
