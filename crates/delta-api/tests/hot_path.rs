//! The hot path allocates nothing: with a counting global allocator (this
//! binary's only test, so nothing else allocates meanwhile), 2,000 device
//! ticks of a spring loop (`position`, `set_force`, `sample`, the I/O
//! thread sending each force and publishing each tick) make no allocation
//! on any thread. The simulator in lockstep at its real-time pace: what is
//! counted is allocations over a number of device ticks, not time.

// A global allocator is an unsafe trait.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use delta_api::{Device, Mode, SimUser};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

#[test]
fn a_spring_loop_allocates_nothing_on_the_application_or_the_io_thread() {
    let dev = Device::with_link(delta_api::open::sim(SimUser::None).unwrap(), true).unwrap();
    dev.calibrate().unwrap();
    dev.set_mode(Mode::ForceCommand).unwrap();
    let c = dev.specs().workspace_centre_m.map(f64::from);
    let spring = |ticks: u64| {
        let t0 = dev.sample().ticks;
        let mut calls = 0u64;
        while dev.sample().ticks < t0 + ticks {
            let x = dev.position();
            let _ = dev.velocity();
            dev.set_force([0, 1, 2].map(|k| -200.0 * (x[k] - c[k]))).unwrap();
            calls += 1;
        }
        calls
    };
    // Warm up (the rings and buffers reach their sizes).
    spring(500);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let calls = spring(2000);
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    let echoed = dev.latency().map_or(0, |l| l.count);
    dev.close().unwrap();
    println!(
        "{calls} set_force calls over 2000 ticks, {echoed} echoes, {} allocations",
        after - before
    );
    assert!(
        echoed > 100,
        "the I/O thread sent forces that came back: {echoed}"
    );
    assert_eq!(after - before, 0, "allocations on the hot path");
}
