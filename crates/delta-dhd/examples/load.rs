//! The host under load (issue 19, item 6): the C SDK loop
//! (`examples/load_loop.c`, a spring at full speed through `libdhd.so`)
//! against the emulated board, with CPU hogs beside it, `RUNS` times.
//! Per run: the streaming watchdog's faults (the device's count), the
//! longest host silence as the device saw it (ticks of 1 ms with no byte
//! from the host while its watchdog was armed), and the round trip
//! (median, p99, max) of every force command as `libdhd.so` reports it
//! at `dhdClose` (`DELTA_HAPTICS_STATS`).
//!
//! ```text
//! cargo build --release -p delta-dhd --example load
//! target/release/examples/load [--runs 10] [--seconds 20] [--hogs 2] [--watchdog 255]
//! ```
//!
//! The emulated board is `host-sim emulate`'s device (`delta_link::emulator`)
//! in this process, its thread at `SCHED_FIFO` where permitted (a board is
//! not loaded by the host's processes; a loaded emulator would pause its own
//! clock and hide host silences). The hogs are `yes > /dev/null` processes
//! (the stand-in for a two-job build); the loop is a separate process with
//! normal scheduling. Results: `docs/applications-sdk.md`.

// The scheduling calls are FFI.
#![allow(unsafe_code)]

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use delta_link::emulator::{Emulator, EmulatorOptions};

struct Args {
    runs: u32,
    seconds: f64,
    hogs: u32,
    watchdog: u32,
}

fn bad() -> ! {
    eprintln!("usage: load [--runs N] [--seconds S] [--hogs N] [--watchdog 0-255]");
    std::process::exit(2)
}

fn args() -> Args {
    let mut a = Args {
        runs: 10,
        seconds: 20.0,
        hogs: 2,
        watchdog: 255,
    };
    let v: Vec<String> = std::env::args().skip(1).collect();
    for pair in v.chunks(2) {
        let value = pair.get(1).map(String::as_str).unwrap_or("");
        match pair[0].as_str() {
            "--runs" => a.runs = value.parse().unwrap_or_else(|_| bad()),
            "--seconds" => a.seconds = value.parse().unwrap_or_else(|_| bad()),
            "--hogs" => a.hogs = value.parse().unwrap_or_else(|_| bad()),
            "--watchdog" => a.watchdog = value.parse().unwrap_or_else(|_| bad()),
            _ => bad(),
        }
    }
    a
}

/// `target/<profile>`: where this example's `libdhd.so` is.
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("own path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/examples");
    assert!(
        dir.join("libdhd.so").exists(),
        "no libdhd.so in {} (cargo build -p delta-dhd --example load builds it)",
        dir.display()
    );
    dir.to_path_buf()
}

fn compile_loop(lib: &Path) -> PathBuf {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("delta-load-loop-{}", std::process::id()));
    let status = Command::new("cc")
        .args(["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror"])
        .arg(crate_dir.join("examples/load_loop.c"))
        .arg("-I")
        .arg(crate_dir.join("include"))
        .arg("-L")
        .arg(lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-ldhd", "-lm", "-o"])
        .arg(&out)
        .status()
        .expect("cc (install gcc)");
    assert!(status.success(), "cc load_loop.c failed");
    out
}

/// `SCHED_FIFO` at `priority` for the calling thread (0: back to
/// `SCHED_OTHER`); false when refused.
fn schedule(priority: i32) -> bool {
    let policy = if priority > 0 {
        libc::SCHED_FIFO
    } else {
        libc::SCHED_OTHER
    };
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: a plain call on the calling thread with a valid parameter.
    unsafe { libc::pthread_setschedparam(libc::pthread_self(), policy, &param) == 0 }
}

fn start_emulator() -> Emulator {
    // The emulator thread inherits the scheduling of the thread that
    // starts it.
    let rt = schedule(50);
    if !rt {
        eprintln!("load: SCHED_FIFO refused: the emulated board runs at normal priority");
    }
    let e = Emulator::start(EmulatorOptions::default()).expect("emulator");
    if rt {
        assert!(schedule(0), "back to SCHED_OTHER");
    }
    e
}

fn hogs(n: u32) -> Vec<Child> {
    (0..n)
        .map(|_| Command::new("yes").stdout(Stdio::null()).spawn().expect("yes"))
        .collect()
}

/// The number after `key` in `text`.
fn number_after(text: &str, key: &str) -> Option<f64> {
    let rest = &text[text.find(key)? + key.len()..];
    let s: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    s.parse().ok()
}

struct Run {
    /// Faults of the streaming watchdog (`LinkLost`).
    faults: u32,
    other_faults: u32,
    silence_ms: u64,
    late: u64,
    median_ms: f64,
    p99_ms: f64,
    max_ms: f64,
    passed: bool,
}

fn run_once(exe: &Path, a: &Args) -> Run {
    let emulator = start_emulator();
    let mut load = hogs(a.hogs);
    let mut child = Command::new(exe)
        .arg(a.seconds.to_string())
        .arg(a.watchdog.to_string())
        .env("DELTA_HAPTICS_LINK", emulator.spec())
        .env("DELTA_HAPTICS_STATS", "1")
        .env_remove("LD_LIBRARY_PATH")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("load_loop");
    let mut out = String::new();
    let mut err = String::new();
    let _ = child.stdout.take().map(|mut s| s.read_to_string(&mut out));
    let _ = child.stderr.take().map(|mut s| s.read_to_string(&mut err));
    let status = child.wait().expect("wait");
    for h in &mut load {
        let _ = h.kill();
        let _ = h.wait();
    }
    std::thread::sleep(Duration::from_millis(100));
    let stats = emulator.stop().expect("emulator stats");
    let text = format!("{out}{err}");
    print!("{text}");
    Run {
        faults: u32::try_from(stats.link_lost_faults).unwrap_or(u32::MAX),
        other_faults: u32::try_from(stats.faults - stats.link_lost_faults).unwrap_or(u32::MAX),
        silence_ms: stats.max_host_silence_ticks,
        late: stats.late,
        median_ms: number_after(&text, "median").unwrap_or(f64::NAN),
        p99_ms: number_after(&text, "p99").unwrap_or(f64::NAN),
        max_ms: number_after(&text, "max").unwrap_or(f64::NAN),
        passed: status.success() && text.contains("PASS"),
    }
}

fn main() {
    let a = args();
    let lib = lib_dir();
    let exe = compile_loop(&lib);
    println!(
        "load: {} runs of {} s, {} hogs (yes > /dev/null), dhdSetWatchdog({}), {} CPUs, libdhd.so of {}",
        a.runs,
        a.seconds,
        a.hogs,
        a.watchdog,
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        lib.display()
    );
    let mut runs = Vec::new();
    for k in 1..=a.runs {
        let r = run_once(&exe, &a);
        println!(
            "run {k}: watchdog faults {} (other faults {}) | longest host silence {} ms | round trip median {:.3} p99 {:.3} max {:.3} ms | device late ticks {} | {}",
            r.faults,
            r.other_faults,
            r.silence_ms,
            r.median_ms,
            r.p99_ms,
            r.max_ms,
            r.late,
            if r.passed { "PASS" } else { "FAILED" }
        );
        runs.push(r);
    }
    let faulted = runs.iter().filter(|r| r.faults > 0).count();
    let silence = runs.iter().map(|r| r.silence_ms).max().unwrap_or(0);
    let mut p99: Vec<f64> = runs.iter().map(|r| r.p99_ms).collect();
    p99.sort_by(f64::total_cmp);
    let worst_max = runs.iter().map(|r| r.max_ms).fold(0.0, f64::max);
    println!(
        "summary: faulted {faulted}/{} runs | longest host silence {silence} ms | round-trip p99 median of runs {:.3} ms, worst run {:.3} ms | longest round trip {worst_max:.3} ms",
        runs.len(),
        p99.get(p99.len() / 2).copied().unwrap_or(f64::NAN),
        p99.last().copied().unwrap_or(f64::NAN),
    );
    let _ = std::fs::remove_file(&exe);
}
