//! `delta-vboard ELF [--ms N] [--defmt FILE]`: runs the board image for N
//! ms of virtual time and reports what it did (instructions, exceptions,
//! the bytes it sent on USART2); `--defmt` writes the image's defmt log
//! (raw frames from RTT) to FILE. `delta-vboard ELF --bench TICKS`: the
//! control tick's instructions per strategy with the plant in the loop, as
//! JSON (`cargo xtask mcu-bench` reads it). `delta-vboard ELF --serve PORT
//! [--host-window N]`: the board with the plant in the loop, USART2 on a
//! loopback TCP socket (`delta_vboard::serve`; the host API's `vboard`
//! link). `delta-vboard ELF --lockstep PORT`: the board as a lockstep
//! device, the plant on the host (`delta_vboard::lockstep`; `host-sim run
//! --link vboard`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use delta_proto::Strategy;
use delta_vboard::periph::CORE_HZ;
use delta_vboard::{Board, PlantLoop, PlantLoopError};

/// Median and max of per-tick instruction counts.
fn stats(mut v: Vec<u64>) -> (u64, u64, usize) {
    v.sort_unstable();
    let n = v.len();
    (
        v.get(n / 2).copied().unwrap_or(0),
        v.last().copied().unwrap_or(0),
        n,
    )
}

/// `--bench`: homing, then each strategy for `ticks` ticks (from power-up
/// each), with the plant; one JSON object on stdout.
fn bench(elf: &std::path::Path, ticks: u64) -> Result<String, String> {
    let err = |e: PlantLoopError| e.to_string();
    let mut entries = Vec::new();
    let mut homing = Vec::new();
    for strategy in Strategy::ALL {
        eprintln!(
            "delta-vboard --bench: {} ({ticks} ticks after homing)",
            strategy.name()
        );
        let board = Board::load(elf).map_err(|e| e.to_string())?;
        let mut lp = PlantLoop::new(board).map_err(err)?;
        let home = lp.boot_and_home().map_err(err)?;
        if homing.is_empty() {
            // The homing ticks (after the first 300 ms of Boot).
            homing = home.tick_instructions.clone();
        }
        let run = lp.run_strategy(strategy, ticks).map_err(err)?;
        if let Some(bad) = run.msgs.iter().find(|m| {
            matches!(
                m,
                delta_proto::DeviceMsg::Fault { .. } | delta_proto::DeviceMsg::Refused { .. }
            )
        }) {
            return Err(format!("{}: {bad:?}", strategy.name()));
        }
        // The first 20 periods: the Select/Enable arrive on the link.
        let (median, max, n) = stats(run.tick_instructions.into_iter().skip(20).collect());
        entries.push(format!(
            "\"{}\": {{\"median\": {median}, \"max\": {max}, \"ticks\": {n}}}",
            strategy.name()
        ));
    }
    let (median, max, n) = stats(homing);
    entries.push(format!(
        "\"homing\": {{\"median\": {median}, \"max\": {max}, \"ticks\": {n}}}"
    ));
    Ok(format!(
        "{{\"tick_hz\": 1000, \"strategies\": {{{}}}}}",
        entries.join(", ")
    ))
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut elf = None;
    let mut ms = 100u64;
    let mut defmt_out: Option<PathBuf> = None;
    let mut bench_ticks: Option<u64> = None;
    let mut serve_port: Option<u16> = None;
    let mut host_window: Option<u64> = None;
    let mut lockstep_port: Option<u16> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--ms" => match args.next().and_then(|v| v.parse().ok()) {
                Some(v) => ms = v,
                None => {
                    eprintln!("error: --ms needs a whole number of milliseconds");
                    return ExitCode::from(2);
                }
            },
            "--bench" => match args.next().and_then(|v| v.parse().ok()).filter(|&t| t > 20) {
                Some(t) => bench_ticks = Some(t),
                None => {
                    eprintln!("error: --bench needs a number of ticks per strategy above 20");
                    return ExitCode::from(2);
                }
            },
            "--serve" => match args.next().and_then(|v| v.parse().ok()) {
                Some(p) => serve_port = Some(p),
                None => {
                    eprintln!("error: --serve needs a TCP port on 127.0.0.1");
                    return ExitCode::from(2);
                }
            },
            "--lockstep" => match args.next().and_then(|v| v.parse().ok()) {
                Some(p) => lockstep_port = Some(p),
                None => {
                    eprintln!("error: --lockstep needs a TCP port on 127.0.0.1");
                    return ExitCode::from(2);
                }
            },
            "--host-window" => match args.next().and_then(|v| v.parse().ok()).filter(|&w| w > 0) {
                Some(w) => host_window = Some(w),
                None => {
                    eprintln!("error: --host-window needs a number of control periods above 0");
                    return ExitCode::from(2);
                }
            },
            "--defmt" => match args.next() {
                Some(v) => defmt_out = Some(PathBuf::from(v)),
                None => {
                    eprintln!("error: --defmt needs a file to write the raw defmt frames to");
                    return ExitCode::from(2);
                }
            },
            _ if elf.is_none() => elf = Some(PathBuf::from(a)),
            _ => {
                eprintln!("error: unexpected argument {a}");
                return ExitCode::from(2);
            }
        }
    }
    let Some(elf) = elf else {
        eprintln!(
            "usage: delta-vboard ELF [--ms N] [--defmt FILE] | ELF --bench TICKS | ELF --serve PORT [--host-window N] | ELF --lockstep PORT"
        );
        return ExitCode::from(2);
    };
    if let Some(ticks) = bench_ticks {
        return match bench(&elf, ticks) {
            Ok(json) => {
                println!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if let Some(port) = lockstep_port {
        let board = match Board::load(&elf) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        let ready = || eprintln!("delta-vboard: lockstep on 127.0.0.1:{port}");
        return match delta_vboard::lockstep::serve(board, port, ready) {
            Ok(steps) => {
                eprintln!("delta-vboard: session ended after {steps} steps");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if let Some(port) = serve_port {
        let board = match Board::load(&elf) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        let ready = || eprintln!("delta-vboard: listening on 127.0.0.1:{port}");
        return match delta_vboard::serve::serve(board, port, host_window, ready) {
            Ok(stats) => {
                eprintln!("delta-vboard: session ended: {stats:?}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let mut board = match Board::load(&elf) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let t0 = Instant::now();
    let until = ms * CORE_HZ / 1000;
    let step = CORE_HZ / 1000;
    let mut sent = 0usize;
    let mut log = Vec::new();
    let mut at = 0;
    while at < until {
        at = (at + step).min(until);
        if let Err(stop) = board.run_until(at) {
            eprintln!("stopped: {stop:?}");
            return ExitCode::FAILURE;
        }
        sent += board.take_sent().len();
        log.extend(board.take_defmt());
    }
    if let Some(path) = &defmt_out {
        if path.exists() {
            eprintln!("error: {} exists; not overwriting it", path.display());
            return ExitCode::FAILURE;
        }
        if let Err(e) = std::fs::write(path, &log) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!(
            "{} bytes of defmt frames in {} (decode: defmt-print -e ELF < FILE)",
            log.len(),
            path.display()
        );
    }
    let wall = t0.elapsed().as_secs_f64();
    let scans = board.periph().scans;
    println!(
        "{ms} ms virtual in {wall:.3} s wall ({:.2}x real time): {} instructions, {} UART bytes sent, TIM7 ticks {}, resets (watchdog, software) {:?}, ADC scans {}",
        ms as f64 / 1000.0 / wall,
        board.instructions,
        sent,
        board.exceptions[16 + 55],
        board.resets,
        scans,
    );
    for (a, n) in board.hot_blocks(12) {
        eprintln!("hot block {a:#010x}: {n} instructions");
    }
    ExitCode::SUCCESS
}
