//! The wall comparison of issue 13: a wall rendered on the device, as a
//! local model updated by the host at 1 kHz, and host-side over links of
//! growing latency; the largest stable stiffness of each and what the user
//! feels there. Deterministic (lockstep simulation).
//!
//! `cargo run --release -p delta-research --example wall_comparison`

use delta_research::wall_study::{max_stable, Rendering};

fn main() -> Result<(), delta_research::wall_study::WallStudyError> {
    let ks = [
        250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0, 12_000.0, 16_000.0, 24_000.0, 32_000.0, 48_000.0,
        64_000.0,
    ];
    let damping = 2.0;
    let push = 1.0;
    println!("wall 1 mm below the handle, B = {damping} N·s/m, user pushing {push} N (a pure force, no hand damping)");
    println!(
        "{:<34} {:>16} {:>14} {:>16}   stable at (N/m)",
        "rendering", "max stable K", "felt K (N/m)", "oscillation (mm)"
    );
    for r in [
        Rendering::OnDevice,
        Rendering::LocalModel { update_ticks: 1 },
        Rendering::LocalModel { update_ticks: 33 },
        Rendering::HostSide { round_trip_ticks: 1 },
        Rendering::HostSide { round_trip_ticks: 2 },
        Rendering::HostSide { round_trip_ticks: 4 },
        Rendering::HostSide { round_trip_ticks: 10 },
    ] {
        let (best, runs) = max_stable(r, &ks, damping, push)?;
        let stable: Vec<String> = runs
            .iter()
            .map(|w| {
                format!(
                    "{}{}",
                    w.stiffness_n_per_m,
                    if w.stable() {
                        ""
                    } else if w.faulted {
                        "(fault)"
                    } else {
                        "(osc)"
                    }
                )
            })
            .collect();
        match best {
            Some(b) => println!(
                "{:<34} {:>16.0} {:>14.0} {:>16.4}   {}",
                r.to_string(),
                b.stiffness_n_per_m,
                b.felt_stiffness_n_per_m,
                b.oscillation_m * 1e3,
                stable.join(" ")
            ),
            None => println!(
                "{:<34} {:>16} {:>14} {:>16}   {}",
                r.to_string(),
                "none",
                "-",
                "-",
                stable.join(" ")
            ),
        }
    }
    Ok(())
}
