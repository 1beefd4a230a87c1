//! The wall of issue 13 in the simulator: rendered as a local model at
//! 1 kHz host updates it is as stiff and as stable as the on-device wall,
//! and far stiffer than the same wall rendered host-side over a link with
//! a 4 ms round trip (USB full speed with the host's scheduling, or a fast
//! UART). Deterministic lockstep runs; the full sweep is the example
//! `wall_comparison` (table in docs/applications.md).

use delta_research::wall_study::{max_stable, run_wall, Rendering};

const B: f64 = 2.0;
const PUSH: f64 = 1.0;

#[test]
fn local_model_matches_the_on_device_wall() {
    for k in [2000.0, 16_000.0] {
        let on = run_wall(Rendering::OnDevice, k, B, PUSH).unwrap();
        let lm = run_wall(Rendering::LocalModel { update_ticks: 1 }, k, B, PUSH).unwrap();
        println!("K {k}: on-device {on:?}\n        local model {lm:?}");
        assert!(on.stable() && lm.stable(), "K {k}: {on:?} {lm:?}");
        let rel = (lm.felt_stiffness_n_per_m - on.felt_stiffness_n_per_m).abs() / on.felt_stiffness_n_per_m;
        assert!(
            rel < 0.01,
            "K {k}: felt {} vs {}",
            lm.felt_stiffness_n_per_m,
            on.felt_stiffness_n_per_m
        );
        assert!((lm.oscillation_m - on.oscillation_m).abs() < 1e-5);
    }
}

#[test]
fn host_side_over_a_4_ms_link_is_far_softer() {
    let ks = [1000.0, 2000.0, 4000.0, 8000.0, 16_000.0];
    let (lm, _) = max_stable(Rendering::LocalModel { update_ticks: 1 }, &ks, B, PUSH).unwrap();
    let (host, runs) = max_stable(Rendering::HostSide { round_trip_ticks: 4 }, &ks, B, PUSH).unwrap();
    let lm = lm.expect("the local model is stable");
    let host = host.expect("the host-side wall is stable at 1000 N/m");
    println!("local model: {lm:?}\nhost-side (4 ms): {host:?}\n{runs:#?}");
    assert_eq!(lm.stiffness_n_per_m, 16_000.0);
    assert!(host.stiffness_n_per_m <= 4000.0, "{host:?}");
    assert!(
        !runs.last().unwrap().stable(),
        "host-side at 16 kN/m must oscillate"
    );
    assert!(
        lm.felt_stiffness_n_per_m > 2.5 * host.felt_stiffness_n_per_m,
        "{} vs {}",
        lm.felt_stiffness_n_per_m,
        host.felt_stiffness_n_per_m
    );
}
