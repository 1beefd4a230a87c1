//! Cost of one design evaluation of `host-sim design`: the grid integrals W
//! and η (ours, parallel, vs `crate::workspace::sweep`, serial), the
//! haptic metrics over the required sphere, and a whole evaluation.
//!
//! Results log (host x86_64, `cargo bench -p delta-research --bench design
//! -- --warm-up-time 1 --measurement-time 3`, criterion point estimates of
//! one run on the shared 2-core machine, load average 3.4 from other builds,
//! so the parallel figures had well under two cores):
//! - 2026-12-16: integrate (ours, parallel) 3.8 ms at grid 30, 21.4 ms at grid
//!   60; `crate::workspace::sweep` (serial, nalgebra SVD) 6.1 / 39.8 ms;
//!   haptic metrics over the 20 mm sphere 2.6 ms; a whole evaluation at grid
//!   60 35.9 ms (midpoint estimator) / 40.6 ms (MATLAB port).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use delta_research::design::{Design, DesignConfig};
use delta_research::evaluate::Evaluator;
use delta_research::grid::{integrate, GridOptions};
use delta_research::haptic::HapticModel;
use delta_research::workspace::{sweep, Estimator, WorkspaceOptions};

fn bench(c: &mut Criterion) {
    let d = Design::dissertation();
    let g = d.geometry(0.03);
    let mut group = c.benchmark_group("design");
    group.sample_size(10);
    for n in [30usize, 60] {
        group.bench_function(format!("integrate grid {n} (parallel)"), |b| {
            b.iter(|| integrate(black_box(&g), &GridOptions::aligned(n, true)))
        });
        group.bench_function(format!("delta_core sweep grid {n} (serial)"), |b| {
            b.iter(|| {
                sweep(
                    black_box(&g),
                    &WorkspaceOptions {
                        grid: n,
                        z_positive: true,
                        ..Default::default()
                    },
                )
            })
        });
    }
    let ev = Evaluator::new(
        DesignConfig::default(),
        Estimator::Midpoint,
        60,
        0.03,
        HapticModel::default(),
    );
    group.bench_function("haptic metrics (sphere placement + metrics)", |b| {
        b.iter(|| ev.haptic_metrics(black_box(&d)))
    });
    group.bench_function("evaluate grid 60", |b| b.iter(|| ev.evaluate(black_box(&d))));
    let matlab = Evaluator::new(
        DesignConfig::default(),
        Estimator::Matlab,
        60,
        0.03,
        HapticModel::default(),
    );
    group.bench_function("evaluate grid 60, matlab estimator", |b| {
        b.iter(|| matlab.evaluate(black_box(&d)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
