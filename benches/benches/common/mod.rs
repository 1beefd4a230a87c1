//! CPU-time medians for the results logs: on the shared, loaded machine the
//! wall-clock medians of criterion include the time the benchmark thread
//! was descheduled; the thread's CPU clock does not.

/// CPU time consumed by this thread, s.
pub fn thread_cpu_s() -> f64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_THREAD_CPUTIME_ID)
        .map_or(f64::NAN, |t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
}

/// Median over 31 runs of `f` (each doing `items` operations) of the CPU
/// time per operation, ns.
pub fn cpu_median_ns(items: usize, mut f: impl FnMut()) -> f64 {
    let mut per_item: Vec<f64> = (0..31)
        .map(|_| {
            let c0 = thread_cpu_s();
            f();
            (thread_cpu_s() - c0) / items as f64
        })
        .collect();
    per_item.sort_by(f64::total_cmp);
    per_item[per_item.len() / 2] * 1e9
}

/// Prints `name` and the CPU-time median of `reps` calls of `f`, ns.
pub fn cpu_line(name: &str, reps: usize, mut f: impl FnMut()) {
    let ns = cpu_median_ns(reps, || {
        for _ in 0..reps {
            f();
        }
    });
    println!("  {name:<52} {ns:>9.0} ns");
}

/// A bench binary's `main`: criterion's group `benches` (its options from
/// the command line), then `cpu_table`, the CPU-time medians of the
/// results log, under their heading.
pub fn run(benches: fn(), cpu_table: impl FnOnce()) {
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
    println!("\nin CPU time of the benchmark thread (median of 31 runs):");
    cpu_table();
}
