//! The C API's calls on an open `sim` device (through the library's Rust
//! symbols: the same code the C callers reach, without the call's few ns).
//!
//! `cargo bench -p delta-dhd --bench dhd -- --warm-up-time 1 --measurement-time 2`
//!
//! Results log (x86_64, 2 cores shared with other builds; criterion point
//! estimates of one run):
//! - 2026-12-16: dhdGetPosition 119 ns, dhdGetLinearVelocity 189 ns,
//!   dhdSetForce 368 ns, dhdGetTime 209 ns (the library's lock, the
//!   device's lock, a copy; dhdSetForce also the saturation flag).

use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn calls(c: &mut Criterion) {
    std::env::set_var("DELTA_HAPTICS_LINK", "sim");
    assert_eq!(dhd::dhdOpen(), 0, "dhdOpen");
    assert_eq!(dhd::dhdEnableForce(1, -1), 0);
    let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
    c.bench_function("dhdGetPosition", |b| {
        b.iter(|| dhd::dhdGetPosition(&mut x, &mut y, &mut z, black_box(-1)))
    });
    c.bench_function("dhdGetLinearVelocity", |b| {
        b.iter(|| dhd::dhdGetLinearVelocity(&mut x, &mut y, &mut z, black_box(-1)))
    });
    c.bench_function("dhdSetForce", |b| {
        b.iter(|| dhd::dhdSetForce(black_box(0.0), 0.0, 0.0, -1))
    });
    c.bench_function("dhdGetTime", |b| b.iter(|| dhd::dhdGetTime()));
    assert_eq!(dhd::dhdClose(-1), 0);
}

criterion_group!(benches, calls);
criterion_main!(benches);
