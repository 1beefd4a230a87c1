//! Dynamics terms the control tick needs (gravity compensation every tick;
//! M, C for computed torque) and the full-model RHS the simulator integrates.
//!
//! Results log (host x86_64, `cargo bench -p delta-benches --bench dynamics
//! -- --warm-up-time 1 --measurement-time 2`, criterion point estimates of
//! one run on the shared 2-core machine while two compiles ran beside it):
//! - 2026-12-14: gravity_torques 1.72 µs (f64) / 1.02 µs (f32); mass_matrix
//!   1.77 / 1.10 µs; forward_dynamics 3.18 / 2.28 µs; inverse_dynamics (9×9)
//!   3.52 / 2.33 µs; full-model RHS (plant, f64) 2.58 µs. Gravity compensation
//!   every tick costs about a thousandth of a 1 kHz period on the host.
//! - 2026-12-16 (after issue 10's closed-form M, C, G; load average ≈ 4.6,
//!   part of `cargo bench -p delta-benches -- --warm-up-time 1
//!   --measurement-time 2`), criterion estimate (wall) / CPU-time median,
//!   f64 then f32: gravity_torques 312 / 198 ns, 348 / 210 ns; mass_matrix
//!   1.64 µs / 300 ns, 357 / 315 ns; forward_dynamics 1.31 µs / 393 ns
//!   (wall interval 0.66-2.6 µs: the load), 437 / 408 ns; inverse_dynamics
//!   (9×9) 2.10 / 1.69 µs, 1.94 / 1.63 µs; full-model RHS (plant, f64, at
//!   rest) 430 / 430 ns. The CPU medians are the numbers to compare; they
//!   are 3.5-9× below the 2026-12-14 estimates (wall time, also loaded) for
//!   gravity, M and forward dynamics.

use common::cpu_line;
use criterion::{black_box, criterion_group, Criterion};
use delta_core::dynamics::DeltaModel;
use delta_core::nalgebra::Vector3;
use delta_core::plant::Plant;
use delta_core::real;

mod common;

fn bench_scalar<T: delta_core::Real>(c: &mut Criterion, name: &str) {
    let m: DeltaModel<T> = DeltaModel::default();
    let theta = Vector3::new(real::<T>(1.0544), real(0.89358), real(0.53135));
    let w = Vector3::new(real::<T>(1.0), real(-1.0), real(1.0));
    let tau = Vector3::new(real::<T>(0.1), real(0.1), real(0.2));
    let f = Vector3::new(real::<T>(0.1), real(-0.2), real(3.0));
    c.bench_function(&format!("gravity_torques {name}"), |b| {
        b.iter(|| m.gravity_torques(black_box(&theta)))
    });
    c.bench_function(&format!("mass_matrix {name}"), |b| {
        b.iter(|| m.mass_matrix(black_box(&theta)))
    });
    c.bench_function(&format!("forward_dynamics {name}"), |b| {
        b.iter(|| m.forward_dynamics(black_box(&theta), black_box(&w), &tau, &f))
    });
    c.bench_function(&format!("inverse_dynamics {name}"), |b| {
        b.iter(|| m.inverse_dynamics(black_box(&theta), black_box(&w), &tau, &f))
    });
}

fn dynamics(c: &mut Criterion) {
    bench_scalar::<f64>(c, "f64");
    bench_scalar::<f32>(c, "f32");
    let p = Plant::<f64>::default();
    let (s, u) = p.rest_state(&Vector3::new(0.0, 0.0, 0.091)).expect("reachable");
    c.bench_function("plant rhs f64", |b| {
        b.iter(|| p.rhs(black_box(&s), &u, &Vector3::zeros()))
    });
}

fn cpu_scalar<T: delta_core::Real>(name: &str) {
    let m: DeltaModel<T> = DeltaModel::default();
    let theta = Vector3::new(real::<T>(1.0544), real(0.89358), real(0.53135));
    let w = Vector3::new(real::<T>(1.0), real(-1.0), real(1.0));
    let tau = Vector3::new(real::<T>(0.1), real(0.1), real(0.2));
    let f = Vector3::new(real::<T>(0.1), real(-0.2), real(3.0));
    cpu_line(&format!("gravity_torques {name}"), 20_000, || {
        let _ = black_box(m.gravity_torques(black_box(&theta)));
    });
    cpu_line(&format!("mass_matrix {name}"), 20_000, || {
        let _ = black_box(m.mass_matrix(black_box(&theta)));
    });
    cpu_line(&format!("forward_dynamics {name}"), 20_000, || {
        let _ = black_box(m.forward_dynamics(black_box(&theta), black_box(&w), &tau, &f));
    });
    cpu_line(&format!("inverse_dynamics {name}"), 5_000, || {
        let _ = black_box(m.inverse_dynamics(black_box(&theta), black_box(&w), &tau, &f));
    });
}

criterion_group!(benches, dynamics);

fn main() {
    common::run(benches, || {
        cpu_scalar::<f64>("f64");
        cpu_scalar::<f32>("f32");
        let p = Plant::<f64>::default();
        let (s, u) = p.rest_state(&Vector3::new(0.0, 0.0, 0.091)).expect("reachable");
        cpu_line("plant rhs f64 (at rest)", 20_000, || {
            let _ = black_box(p.rhs(black_box(&s), &u, &Vector3::zeros()));
        });
    });
}
