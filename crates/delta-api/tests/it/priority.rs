//! The I/O thread's priority request: against a free-running device (the
//! emulated board) it asks for `SCHED_FIFO` and reports what it got, and
//! the kernel's view of the thread (`/proc/self/task/*/stat`) agrees;
//! against a lockstep device (the simulator) it does not ask. What is
//! checked is the request and its report, not timing.

use delta_api::device::{IoPriority, IO_PRIORITY_DEFAULT};
use delta_api::Device;
use delta_link::emulator::{Emulator, EmulatorOptions};

/// The scheduling policies (field 41 of `stat`) of this process's threads
/// named `name`.
fn policies_of(name: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for task in std::fs::read_dir("/proc/self/task").unwrap().flatten() {
        let Ok(comm) = std::fs::read_to_string(task.path().join("comm")) else {
            continue;
        };
        if comm.trim() != name {
            continue;
        }
        let stat = std::fs::read_to_string(task.path().join("stat")).unwrap();
        // The fields after the command name (which is in parentheses).
        let rest = &stat[stat.rfind(')').unwrap() + 2..];
        // Field 41 overall is the 39th after the name (state is field 3).
        let policy = rest.split_whitespace().nth(38).unwrap().parse().unwrap();
        out.push(policy);
    }
    out
}

#[test]
fn against_a_free_running_device_the_io_thread_asks_for_real_time_priority() {
    let emulator = Emulator::start(EmulatorOptions::default()).unwrap();
    let dev = Device::open(&emulator.spec()).unwrap();
    let got = dev.io_priority();
    println!("emulated board: I/O thread {got:?}");
    let policies = policies_of("delta-api io");
    match got {
        IoPriority::RealTime(p) => {
            assert_eq!(p, IO_PRIORITY_DEFAULT);
            assert!(policies.contains(&(libc::SCHED_FIFO as u32)), "{policies:?}");
        }
        IoPriority::Refused { asked, errno } => {
            assert_eq!(asked, IO_PRIORITY_DEFAULT);
            assert_eq!(errno, libc::EPERM, "refused for want of permission");
            assert!(!policies.contains(&(libc::SCHED_FIFO as u32)), "{policies:?}");
        }
        IoPriority::NotRequested => panic!("a streaming device's I/O thread must ask"),
    }
    dev.close().unwrap();
    emulator.stop().unwrap();
}

#[test]
fn against_the_lockstep_simulator_it_does_not_ask() {
    let dev = Device::open("sim").unwrap();
    assert_eq!(dev.io_priority(), IoPriority::NotRequested);
    dev.close().unwrap();
}
