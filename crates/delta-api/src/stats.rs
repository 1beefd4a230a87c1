//! Shared state between the application's threads and the I/O thread of
//! a [`crate::Device`]: nothing here allocates after construction, and
//! nothing the I/O thread does here waits for another thread.
//!
//! * [`Latest`]: the newest value of a `Copy` type. The I/O thread's
//!   stores and loads never wait ([`Latest::try_store`],
//!   [`Latest::try_load`]): a store writes a slot no reader holds, then
//!   publishes it; a reader copies the published slot. A reader
//!   descheduled while copying holds one slot, never the writer. (No
//!   `unsafe`: the slots are mutexes that are only ever tried by the I/O
//!   thread.)
//! * [`Ring`]: the newest [`RING`] values of a single writer (the I/O
//!   thread), as atomics; readers copy them out.
//! * [`Histogram`]: counts of durations in fixed buckets, the round trip
//!   of every force command since the device was opened.

use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};
use std::time::Duration;

/// Slots of a [`Latest`].
const SLOTS: usize = 4;

/// The newest value of a `Copy` type, in [`SLOTS`] slots (see the module
/// documentation): a store writes a slot no reader holds (it tries them
/// with `try_lock`, the published one last) and then publishes its index;
/// a load copies the published slot.
#[derive(Debug)]
pub struct Latest<T: Copy> {
    slots: [Mutex<T>; SLOTS],
    current: AtomicUsize,
    /// Stores so far.
    stores: AtomicU64,
}

fn relock<'a, T>(r: Result<MutexGuard<'a, T>, TryLockError<MutexGuard<'a, T>>>) -> Option<MutexGuard<'a, T>> {
    match r {
        Ok(g) => Some(g),
        Err(TryLockError::Poisoned(p)) => Some(p.into_inner()),
        Err(TryLockError::WouldBlock) => None,
    }
}

impl<T: Copy> Latest<T> {
    /// A cell holding `value`.
    pub fn new(value: T) -> Self {
        Self {
            slots: [(); SLOTS].map(|()| Mutex::new(value)),
            current: AtomicUsize::new(0),
            stores: AtomicU64::new(0),
        }
    }

    /// Stores `value` unless every slot is held by a reader (then false:
    /// nothing changed). Never waits.
    pub fn try_store(&self, value: T) -> bool {
        let cur = self.current.load(Ordering::Acquire);
        for k in 1..=SLOTS {
            let i = (cur + k) % SLOTS;
            let Some(slot) = self.slots.get(i) else {
                continue;
            };
            if let Some(mut g) = relock(slot.try_lock()) {
                *g = value;
                drop(g);
                self.current.store(i, Ordering::Release);
                self.stores.fetch_add(1, Ordering::AcqRel);
                return true;
            }
        }
        false
    }

    /// Stores `value`; when every slot is held (readers), waits for the
    /// one after the published slot.
    pub fn store(&self, value: T) {
        if self.try_store(value) {
            return;
        }
        let i = (self.current.load(Ordering::Acquire) + 1) % SLOTS;
        if let Some(slot) = self.slots.get(i) {
            *slot.lock().unwrap_or_else(|p| p.into_inner()) = value;
            self.current.store(i, Ordering::Release);
            self.stores.fetch_add(1, Ordering::AcqRel);
        }
    }

    /// The newest value, or `None` when its slot is held (a writer that
    /// came round to it, or another reader). Never waits.
    pub fn try_load(&self) -> Option<T> {
        let i = self.current.load(Ordering::Acquire);
        relock(self.slots.get(i)?.try_lock()).map(|g| *g)
    }

    /// The newest value (waits only while its slot is being copied).
    pub fn load(&self) -> T {
        let i = self.current.load(Ordering::Acquire) % SLOTS;
        *self.slots[i].lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Stores so far.
    pub fn stores(&self) -> u64 {
        self.stores.load(Ordering::Acquire)
    }
}

/// Values a [`Ring`] keeps.
pub const RING: usize = 1024;

/// The newest [`RING`] `u64`s of one writer (see the module documentation).
#[derive(Debug)]
pub struct Ring {
    slots: Box<[AtomicU64]>,
    /// Values pushed so far.
    head: AtomicU64,
}

impl Default for Ring {
    fn default() -> Self {
        Self::new()
    }
}

impl Ring {
    /// An empty ring.
    pub fn new() -> Self {
        Self {
            slots: (0..RING).map(|_| AtomicU64::new(0)).collect(),
            head: AtomicU64::new(0),
        }
    }

    /// Appends `v` (one writer).
    pub fn push(&self, v: u64) {
        let h = self.head.load(Ordering::Relaxed);
        if let Some(slot) = self.slots.get((h % RING as u64) as usize) {
            slot.store(v, Ordering::Relaxed);
        }
        self.head.store(h + 1, Ordering::Release);
    }

    /// Values pushed so far.
    pub fn pushed(&self) -> u64 {
        self.head.load(Ordering::Acquire)
    }

    /// The newest value, if any.
    pub fn last(&self) -> Option<u64> {
        let h = self.pushed();
        let i = (h.checked_sub(1)? % RING as u64) as usize;
        self.slots.get(i).map(|s| s.load(Ordering::Relaxed))
    }

    /// The kept values, oldest first (a value overwritten while copying
    /// may appear as its successor: these are statistics).
    pub fn to_vec(&self) -> Vec<u64> {
        let h = self.pushed();
        let n = h.min(RING as u64);
        (h - n..h)
            .filter_map(|k| self.slots.get((k % RING as u64) as usize))
            .map(|s| s.load(Ordering::Relaxed))
            .collect()
    }
}

/// Width of a [`Histogram`] bucket, µs.
pub const BUCKET_US: u64 = 50;
/// Buckets of a [`Histogram`]: 0-200 ms; longer durations count in the
/// last bucket (and in [`Histogram::max`] exactly).
pub const BUCKETS: usize = 4000;

/// Counts of durations in buckets of [`BUCKET_US`] (see the module
/// documentation).
#[derive(Debug)]
pub struct Histogram {
    counts: Box<[AtomicU32]>,
    total: AtomicU64,
    max_ns: AtomicU64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// No durations yet.
    pub fn new() -> Self {
        Self {
            counts: (0..BUCKETS).map(|_| AtomicU32::new(0)).collect(),
            total: AtomicU64::new(0),
            max_ns: AtomicU64::new(0),
        }
    }

    /// Counts `d`.
    pub fn record(&self, d: Duration) {
        let us = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        let b = usize::try_from(us / BUCKET_US)
            .unwrap_or(usize::MAX)
            .min(BUCKETS - 1);
        if let Some(c) = self.counts.get(b) {
            c.fetch_add(1, Ordering::Relaxed);
        }
        self.total.fetch_add(1, Ordering::Relaxed);
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
    }

    /// Durations counted.
    pub fn count(&self) -> u64 {
        self.total.load(Ordering::Relaxed)
    }

    /// The longest duration counted.
    pub fn max(&self) -> Duration {
        Duration::from_nanos(self.max_ns.load(Ordering::Relaxed))
    }

    /// The `q`-quantile (0..=1), as the upper edge of its bucket (at most
    /// [`Histogram::max`]); `None` before the first duration.
    pub fn quantile(&self, q: f64) -> Option<Duration> {
        let counts: Vec<u64> = self
            .counts
            .iter()
            .map(|c| u64::from(c.load(Ordering::Relaxed)))
            .collect();
        let total: u64 = counts.iter().sum();
        if total == 0 {
            return None;
        }
        // The rank of the quantile, 1-based (nearest rank).
        let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (b, c) in counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                if b == BUCKETS - 1 {
                    return Some(self.max());
                }
                let edge = Duration::from_micros((b as u64 + 1) * BUCKET_US);
                return Some(edge.min(self.max()));
            }
        }
        Some(self.max())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latest_gives_the_newest_value_and_counts_stores() {
        let c = Latest::new([0.0f32; 3]);
        assert_eq!(c.load(), [0.0; 3]);
        c.store([1.0, 2.0, 3.0]);
        assert!(c.try_store([4.0, 5.0, 6.0]));
        assert_eq!(c.load(), [4.0, 5.0, 6.0]);
        assert_eq!(c.try_load(), Some([4.0, 5.0, 6.0]));
        assert_eq!(c.stores(), 2);
    }

    #[test]
    fn a_store_never_waits_for_a_reader_holding_a_slot() {
        let c = Latest::new(7u32);
        // A reader descheduled while copying the published slot.
        let held = c.slots[c.current.load(Ordering::Acquire)].lock().unwrap();
        for v in 8..20 {
            assert!(c.try_store(v), "stored past the held slot");
        }
        assert_eq!(*held, 7);
        drop(held);
        // Every slot held: the store gives up instead of waiting.
        let guards: Vec<_> = c.slots.iter().map(|m| m.lock().unwrap()).collect();
        assert!(!c.try_store(99));
        assert_eq!(c.try_load(), None, "a held slot is not waited for");
        drop(guards);
        assert_eq!(c.load(), 19);
    }

    #[test]
    fn concurrent_readers_never_see_a_torn_value() {
        let c = std::sync::Arc::new(Latest::new([0u64; 8]));
        let w = {
            let c = std::sync::Arc::clone(&c);
            std::thread::spawn(move || {
                for k in 1..=20_000u64 {
                    c.store([k; 8]);
                }
            })
        };
        let mut reads = 0u64;
        while !w.is_finished() || reads < 1000 {
            let v = c.load();
            assert!(v.iter().all(|x| *x == v[0]), "torn read {v:?}");
            reads += 1;
        }
        w.join().unwrap();
        assert_eq!(c.load(), [20_000; 8]);
    }

    #[test]
    fn a_ring_keeps_the_newest_values_in_order() {
        let r = Ring::new();
        assert_eq!(r.last(), None);
        assert!(r.to_vec().is_empty());
        for k in 0..(RING as u64 + 10) {
            r.push(k);
        }
        let v = r.to_vec();
        assert_eq!(v.len(), RING);
        assert_eq!(v.first(), Some(&10));
        assert_eq!(r.last(), Some(RING as u64 + 9));
        assert_eq!(r.pushed(), RING as u64 + 10);
    }

    #[test]
    fn histogram_quantiles_are_bucket_edges_bounded_by_the_maximum() {
        let h = Histogram::new();
        assert_eq!(h.quantile(0.5), None);
        for _ in 0..99 {
            h.record(Duration::from_micros(120));
        }
        h.record(Duration::from_millis(7));
        assert_eq!(h.count(), 100);
        assert_eq!(h.quantile(0.5), Some(Duration::from_micros(150)));
        assert_eq!(h.quantile(0.99), Some(Duration::from_micros(150)));
        assert_eq!(h.quantile(1.0), Some(Duration::from_millis(7)));
        assert_eq!(h.max(), Duration::from_millis(7));
        h.record(Duration::from_secs(3));
        assert_eq!(h.quantile(1.0), Some(Duration::from_secs(3)));
    }
}
