//! `cargo xtask mcu-bench [--json] [--duration S] [--rate-hz N]`: the
//! complete control tick of every strategy on the emulated Cortex-M4F.
//!
//! Installs what it needs when missing, saying so (the MCU target,
//! flip-link, qemu-system-arm: [`crate::setup`]), builds both firmware
//! boards (release) and reads their ELF section sizes
//! (flash: the allocated sections with contents — vector table, code,
//! read-only data, the initial values of `.data`; static RAM: `.data`,
//! `.bss`, `.uninit`), then runs the walls scenario (free motion, contact
//! with the horizontal wall, both walls, after homing) once per strategy
//! with `host-sim run --link qemu` and reads the firmware's exit report:
//! SysTick counts under `-icount shift=0` converted to instructions (40
//! per count), per tick class and per stage (estimation, law, output), and
//! the stack's high-water mark. Instruction counts are exact and do not
//! depend on the machine's speed.
//!
//! The STM32 board's own release image is measured on the virtual board
//! (`firmware/vboard`, unicorn): the TIM7 handler's instructions per tick
//! for every strategy after homing, with the plant in the loop (median and
//! max of 1000 ticks; the image is built for 1 kHz). Skipped with the reason
//! when the virtual board cannot be built (it needs libclang-dev and cmake).
//! The image built for 8 kHz (`DELTA_TICK_RATE_HZ=8000`, into
//! `target/tick-8000hz`) is sized too (`flash_bytes.stm32f407_8000hz`,
//! `ram_bytes.stm32f407_8000hz`); its ticks are measured by the 8 kHz
//! walls runs of `host-sim/tests/it/vboard.rs` (docs/virtual-board.md).
//!
//! When an objdump (`llvm-objdump`, `rust-objdump`, `arm-none-eabi-objdump`)
//! is on PATH it also lists the functions of the QEMU image that call a
//! soft-float double routine (`__aeabi_d*`, `__aeabi_f2d`, …).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

/// The strategies, as `host-sim run --strategy` names them.
const STRATEGIES: [&str; 6] = [
    "impedance",
    "admittance",
    "force",
    "modal",
    "computed-torque",
    "pd-gravity",
];
const STAGES: [&str; 3] = ["estimation", "law", "output"];
const BOARDS: [&str; 2] = ["stm32f407", "qemu"];
/// The key of the STM32 image built for 8 kHz in `flash_bytes` and
/// `ram_bytes`.
const STM32_8KHZ_KEY: &str = "stm32f407_8000hz";

/// The targets (instructions, bytes).
const IMPEDANCE_MAX_INSTRUCTIONS: u64 = 6_000;
const STRATEGY_MAX_INSTRUCTIONS: u64 = 10_000;
const HOMING_MAX_INSTRUCTIONS: u64 = 15_000;
const FLASH_MAX_B: u64 = 128 * 1024;
const RAM_MAX_B: u64 = 32 * 1024;

struct Options {
    json: bool,
    duration_s: f64,
    rate_hz: u32,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        json: false,
        duration_s: 1.5,
        rate_hz: 1000,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--json" => o.json = true,
            "--duration" => {
                let v = it.next().ok_or("--duration needs a value in seconds")?;
                o.duration_s = v
                    .parse()
                    .ok()
                    .filter(|d: &f64| d.is_finite() && *d > 0.0 && *d <= 60.0)
                    .ok_or_else(|| format!("--duration must be in (0, 60] s, got {v}"))?;
            }
            "--rate-hz" => {
                let v = it.next().ok_or("--rate-hz needs a value")?;
                o.rate_hz = v
                    .parse()
                    .ok()
                    .filter(|r: &u32| *r > 0 && 1_000_000 % *r == 0)
                    .ok_or_else(|| format!("--rate-hz must divide 1000000 (e.g. 1000, 8000), got {v}"))?;
            }
            other => return Err(format!("mcu-bench: unknown argument {other}")),
        }
    }
    Ok(o)
}

fn note(json: bool, msg: &str) {
    // With --json stdout carries the JSON only; progress goes to stderr.
    if json {
        eprintln!("xtask mcu-bench: {msg}");
    } else {
        println!("==> xtask mcu-bench: {msg}");
    }
}

fn build_board(board: &str) -> Result<PathBuf, String> {
    build_board_in(board, "target", &[])
}

/// The release image of `board` built into `target` with `envs`.
fn build_board_in(board: &str, target: &str, envs: &[(&str, &str)]) -> Result<PathBuf, String> {
    let dir = format!("firmware/{board}");
    crate::cargo_in_env(
        &dir,
        &["build", "--release", "--quiet", "--target-dir", target],
        false,
        envs,
    )?;
    let elf = Path::new(&dir)
        .join(target)
        .join("thumbv7em-none-eabihf/release")
        .join(format!("delta-firmware-{board}"));
    if elf.exists() {
        Ok(elf)
    } else {
        Err(format!("the build did not produce {}", elf.display()))
    }
}

/// (flash, static RAM) bytes of a 32-bit little-endian ELF image.
fn elf_sizes(path: &Path) -> Result<(u64, u64), String> {
    let data = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let bad = || format!("{} is not a 32-bit little-endian ELF file", path.display());
    if data.len() < 52 || &data[..4] != b"\x7fELF" || data[4] != 1 || data[5] != 1 {
        return Err(bad());
    }
    let u16_at = |o: usize| -> Result<u64, String> {
        data.get(o..o + 2)
            .map(|b| u64::from(u16::from_le_bytes([b[0], b[1]])))
            .ok_or_else(bad)
    };
    let u32_at = |o: usize| -> Result<u64, String> {
        data.get(o..o + 4)
            .map(|b| u64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])))
            .ok_or_else(bad)
    };
    let shoff = u32_at(0x20)? as usize;
    let shentsize = u16_at(0x2e)? as usize;
    let shnum = u16_at(0x30)? as usize;
    const SHT_NOBITS: u64 = 8;
    const SHF_WRITE: u64 = 1;
    const SHF_ALLOC: u64 = 2;
    let (mut flash, mut ram) = (0, 0);
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let (kind, flags, size) = (u32_at(h + 4)?, u32_at(h + 8)?, u32_at(h + 20)?);
        if flags & SHF_ALLOC == 0 {
            continue;
        }
        if kind != SHT_NOBITS {
            flash += size; // code, constants, and the initial values of .data
        }
        if flags & SHF_WRITE != 0 {
            ram += size; // .data, .bss, .uninit
        }
    }
    Ok((flash, ram))
}

/// One line of the firmware report: (median, max) instructions.
fn report_line(report: &str, name: &str) -> Option<(u64, u64)> {
    let line = report.lines().find(|l| l.starts_with(&format!("pil: {name} ")))?;
    let after = &line[line.find(" instructions ")? + " instructions ".len()..];
    let field = |key: &str| -> Option<u64> {
        after
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{key}=")))?
            .parse()
            .ok()
    };
    Some((field("median")?, field("max")?))
}

fn stack_bytes(report: &str) -> Option<u64> {
    let line = report.lines().find(|l| l.starts_with("pil: stack "))?;
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix("bytes="))?
        .parse()
        .ok()
}

/// `{"median", "max", "stages": {stage: {"median", "max"}}}` of a tick class.
fn class_json(report: &str, class: &str) -> Result<Value, String> {
    let missing = |what: &str| format!("the firmware report has no `{what}` line:\n{report}");
    let tick = format!("tick-{class}");
    let (median, max) = report_line(report, &tick).ok_or_else(|| missing(&tick))?;
    let mut stages = serde_json::Map::new();
    for stage in STAGES {
        let name = format!("stage-{class}-{stage}");
        let (m, x) = report_line(report, &name).ok_or_else(|| missing(&name))?;
        stages.insert(stage.into(), json!({"median": m, "max": x}));
    }
    Ok(json!({"median": median, "max": max, "stages": stages}))
}

fn run_strategy(strategy: &str, o: &Options, out: &Path) -> Result<String, String> {
    let dir = out.join(strategy);
    let duration = o.duration_s.to_string();
    let rate = o.rate_hz.to_string();
    let output = Command::new(crate::cargo())
        .args(["run", "--release", "--quiet", "-p", "host-sim", "--", "run"])
        .args(["--strategy", strategy, "--scenario", "walls", "--link", "qemu"])
        .args(["--duration", &duration, "--rate-hz", &rate])
        .arg("--out")
        .arg(&dir)
        .output()
        .map_err(|e| format!("cannot run host-sim: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "host-sim run --strategy {strategy} --link qemu failed ({}):\n{}",
            output.status,
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let path = dir.join("firmware_report.txt");
    std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Functions of `elf` that call a soft-float double routine, if an
/// objdump is available (`None` otherwise).
fn soft_float_callers(elf: &Path) -> Option<Vec<String>> {
    let text = ["llvm-objdump", "rust-objdump", "arm-none-eabi-objdump"]
        .iter()
        .find_map(|tool| {
            let out = Command::new(tool)
                .args(["-d", "-C", "--no-show-raw-insn"])
                .arg(elf)
                .output()
                .ok()?;
            out.status
                .success()
                .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
        })?;
    let mut current = String::new();
    let mut callers = std::collections::BTreeSet::new();
    for line in text.lines() {
        if let Some(name) = line
            .strip_suffix(">:")
            .and_then(|l| l.split_once(" <"))
            .map(|(_, n)| n)
        {
            // `$t`/`$d` mark code/data inside the enclosing function.
            if !name.starts_with('$') {
                current = name.to_string();
            }
            continue;
        }
        let calls_double = line.contains("bl\t")
            && [
                "<__aeabi_d",
                "<__aeabi_f2d",
                "<__aeabi_i2d",
                "<__aeabi_ui2d",
                "<__aeabi_l2d",
            ]
            .iter()
            .any(|p| line.contains(p));
        if calls_double && !current.starts_with("__aeabi_") && !current.starts_with("compiler_builtins") {
            callers.insert(current.clone());
        }
    }
    Some(callers.into_iter().collect())
}

/// The stm32f407 image's tick per strategy on the virtual board, as its
/// `--bench` prints it.
fn vboard_ticks(elf: &Path) -> Result<Value, String> {
    let dir = "firmware/vboard";
    crate::cargo_in(dir, &["build", "--release", "--quiet"], false)?;
    let bin = Path::new(dir).join("target/release/delta-vboard");
    let out = Command::new(&bin)
        .arg(elf)
        .args(["--bench", "1000"])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} --bench failed: {}",
            bin.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    serde_json::from_slice(&out.stdout).map_err(|e| format!("cannot read the virtual board's report: {e}"))
}

pub fn run(args: &[String]) -> Result<(), String> {
    let o = parse(args)?;
    if o.json {
        crate::setup::log_to_stderr();
    }
    let cargo = crate::cargo();
    for board in BOARDS {
        crate::setup::ensure_board(board, &cargo)?;
    }
    crate::setup::ensure_qemu("cargo xtask mcu-bench: the QEMU firmware runs the strategies")?;
    note(o.json, "building both firmware boards (release)");
    let mut elves = BTreeMap::new();
    let mut flash = serde_json::Map::new();
    let mut ram = serde_json::Map::new();
    let mut sizes = BTreeMap::new();
    for board in BOARDS {
        let elf = build_board(board)?;
        let (f, r) = elf_sizes(&elf)?;
        flash.insert(board.into(), json!(f));
        ram.insert(board.into(), json!(r));
        sizes.insert(board, (f, r));
        elves.insert(board, elf);
    }
    // The STM32 image built for 8 kHz (its own flash and RAM: the ADC
    // buffer and the PWM follow the rate).
    let (rate, target) = crate::STM32_8KHZ;
    let elf8 = build_board_in("stm32f407", target, &[("DELTA_TICK_RATE_HZ", rate)])?;
    let (f8, r8) = elf_sizes(&elf8)?;
    flash.insert(STM32_8KHZ_KEY.into(), json!(f8));
    ram.insert(STM32_8KHZ_KEY.into(), json!(r8));
    let out = std::env::temp_dir().join(format!("delta-mcu-bench-{}", std::process::id()));
    let mut strategies = serde_json::Map::new();
    let mut stack = 0u64;
    let mut homing: Option<Value> = None;
    for strategy in STRATEGIES {
        note(
            o.json,
            &format!(
                "{strategy}: walls scenario, {} s at {} Hz after homing, firmware in QEMU (-icount shift=0)",
                o.duration_s, o.rate_hz
            ),
        );
        let report = run_strategy(strategy, &o, &out)?;
        strategies.insert(strategy.into(), class_json(&report, "active")?);
        let h = class_json(&report, "homing")?;
        homing = Some(match homing {
            // Homing is the same in every run (it precedes the strategy);
            // keep the worst case anyway.
            Some(prev) if prev["max"].as_u64() >= h["max"].as_u64() => prev,
            _ => h,
        });
        stack = stack.max(stack_bytes(&report).ok_or("the firmware report has no stack line")?);
    }
    if let Some(h) = homing {
        strategies.insert("homing".into(), h);
    }
    let _ = std::fs::remove_dir_all(&out);
    note(
        o.json,
        "stm32f407 release image on the virtual board (firmware/vboard): 1000 ticks per strategy after homing, plant in the loop",
    );
    let vboard = match vboard_ticks(&elves["stm32f407"]) {
        Ok(v) => v,
        Err(why) => {
            note(o.json, &format!("virtual board skipped: {why}"));
            json!({ "skipped": why })
        }
    };
    let result = json!({
        "stm32f407_vboard": vboard,
        "strategies": strategies,
        "stack_bytes": stack,
        "flash_bytes": flash,
        "ram_bytes": ram,
    });
    let soft = elves.get("qemu").and_then(|e| soft_float_callers(e));
    if o.json {
        println!("{}", serde_json::to_string_pretty(&result).unwrap_or_default());
        return Ok(());
    }
    println!(
        "\ncomplete tick on the emulated Cortex-M4F (instructions; 1 instruction = 1 ns of virtual time, {} Hz loop)",
        o.rate_hz
    );
    println!(
        "{:<16} {:>7} {:>7}   {:>17} {:>17} {:>17}   target",
        "strategy", "median", "max", "estimation med/max", "law med/max", "output med/max"
    );
    for name in STRATEGIES.iter().copied().chain(["homing"]) {
        let Some(v) = strategies.get(name) else { continue };
        let target = match name {
            "impedance" => IMPEDANCE_MAX_INSTRUCTIONS,
            "homing" => HOMING_MAX_INSTRUCTIONS,
            _ => STRATEGY_MAX_INSTRUCTIONS,
        };
        let num = |x: &Value| x.as_u64().unwrap_or(u64::MAX);
        let max = num(&v["max"]);
        let stage = |s: &str| {
            format!(
                "{}/{}",
                num(&v["stages"][s]["median"]),
                num(&v["stages"][s]["max"])
            )
        };
        println!(
            "{:<16} {:>7} {:>7}   {:>17} {:>17} {:>17}   max ≤ {target}: {}",
            name,
            num(&v["median"]),
            max,
            stage("estimation"),
            stage("law"),
            stage("output"),
            if max <= target { "met" } else { "MISSED" }
        );
    }
    if let Some(v) = vboard.get("strategies") {
        println!(
            "\nstm32f407 release image on the virtual board (TIM7 handler, instructions per tick at 1 kHz; 1 instruction ≈ 1 cycle at 168 MHz, a lower bound)"
        );
        println!("{:<16} {:>7} {:>7}", "strategy", "median", "max");
        let names = v
            .as_object()
            .map(|m| m.keys().cloned().collect::<Vec<_>>())
            .unwrap_or_default();
        for name in names {
            let e = &v[&name];
            println!(
                "{:<16} {:>7} {:>7}",
                name,
                e["median"].as_u64().unwrap_or(0),
                e["max"].as_u64().unwrap_or(0)
            );
        }
    }
    println!("stack high-water mark (QEMU firmware, whole stack incl. main's session): {stack} B");
    for board in BOARDS {
        let (f, r) = sizes[board];
        let verdict = |ok: bool| if ok { "met" } else { "MISSED" };
        if board == "stm32f407" {
            println!(
                "{board:<10} flash {f} B (≤ {FLASH_MAX_B}: {}), static RAM {r} B (≤ {RAM_MAX_B}: {})",
                verdict(f <= FLASH_MAX_B),
                verdict(r <= RAM_MAX_B)
            );
        } else {
            println!("{board:<10} flash {f} B, static RAM {r} B (includes the tick-statistics buffers of the report)");
        }
    }
    println!(
        "stm32f407 built for 8 kHz (DELTA_TICK_RATE_HZ=8000): flash {f8} B (≤ {FLASH_MAX_B}: {}), static RAM {r8} B (≤ {RAM_MAX_B}: {})",
        if f8 <= FLASH_MAX_B { "met" } else { "MISSED" },
        if r8 <= RAM_MAX_B { "met" } else { "MISSED" }
    );
    match soft {
        Some(v) if v.is_empty() => println!("soft-float double calls in the QEMU image: none"),
        Some(v) => println!(
            "soft-float double calls in the QEMU image, from: {}",
            v.join(", ")
        ),
        None => {
            println!("soft-float check skipped: no llvm-objdump/rust-objdump/arm-none-eabi-objdump on PATH")
        }
    }
    Ok(())
}
