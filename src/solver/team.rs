//! A fixed team of threads stepping one net together: a spinning barrier between the
//! phases of a substep and a shared view of the arrays whose ranges the threads own.
//!
//! rayon's fork-join costs a wake-up per parallel loop (several per substep), which at a
//! few thousand elements costs more than the loop saves. Here the team is started once per
//! `advance` call (one `broadcast` on the backend's pool) and synchronises with a barrier
//! that spins briefly and then yields, so a busy machine does not lose a core to spinning.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Sense-reversing barrier for a fixed number of threads.
pub struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    /// Set by a thread that met an error; read by all after the next barrier.
    pub stop: AtomicBool,
}

/// Spins before yielding: a barrier between two busy cores completes within a few hundred
/// nanoseconds, while a descheduled partner takes a time slice, so spinning longer than
/// this only burns a core another process could use.
const SPINS_BEFORE_YIELD: u32 = 4000;

impl SpinBarrier {
    /// A barrier for `threads` threads.
    pub fn new(threads: usize) -> SpinBarrier {
        SpinBarrier {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
        }
    }

    /// Waits until all threads have arrived. Everything written before the call by any
    /// thread is visible to every thread after it (release on arrival, acquire on leave).
    pub fn wait(&self) {
        if self.threads == 1 {
            return;
        }
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if spins < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// A mutable slice shared by the team. Each phase of a substep either reads an array
/// (nobody writes it in that phase) or writes ranges or slots only one thread owns; the
/// barrier between phases orders the accesses. The methods are unsafe because that
/// discipline is the caller's to keep.
pub struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: `Shared` is a raw view; access is governed by the phase discipline above, and
// T: Send makes handing its values between threads sound.
unsafe impl<T: Send> Send for Shared<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// Views `s` (which must outlive every use of the view).
    pub fn new(s: &mut [T]) -> Shared<T> {
        Shared {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }

    /// The whole array for reading.
    ///
    /// # Safety
    /// No thread writes the array while the returned slice is alive.
    pub unsafe fn read(&self) -> &[T] {
        // SAFETY: the pointer and length come from a live slice; see the contract.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }

    /// A range for writing.
    ///
    /// # Safety
    /// No other thread accesses `r` while the returned slice is alive.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range_mut(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        // SAFETY: in bounds (checked); exclusive by the contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// One element for reading and writing.
    ///
    /// # Safety
    /// No other thread accesses element `i` while the reference is alive.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn at(&self, i: usize) -> &mut T {
        assert!(i < self.len);
        // SAFETY: in bounds (checked); exclusive by the contract.
        unsafe { &mut *self.ptr.add(i) }
    }
}

/// Splits `0..weights.len()` into `parts` contiguous ranges of about equal total weight.
pub fn balanced_ranges(weights: &[usize], parts: usize) -> Vec<std::ops::Range<usize>> {
    let total: usize = weights.iter().sum();
    let mut ranges = Vec::with_capacity(parts);
    let (mut start, mut acc, mut i) = (0, 0usize, 0);
    for p in 1..=parts {
        let goal = total * p / parts;
        while i < weights.len() && (acc < goal || p == parts) {
            acc += weights[i];
            i += 1;
        }
        ranges.push(start..i);
        start = i;
    }
    ranges
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_ranges_cover_everything_once_in_order() {
        for (w, parts) in [(vec![1; 10], 3), (vec![5, 1, 1, 1, 1, 1], 2), (vec![], 2)] {
            let r = balanced_ranges(&w, parts);
            assert_eq!(r.len(), parts);
            assert_eq!(r[0].start, 0);
            assert_eq!(r[parts - 1].end, w.len());
            for p in 1..parts {
                assert_eq!(r[p - 1].end, r[p].start);
            }
        }
        // Equal weights split evenly.
        assert_eq!(balanced_ranges(&[1; 10], 2), vec![0..5, 5..10]);
    }

    #[test]
    fn barrier_orders_writes_between_threads() {
        let barrier = SpinBarrier::new(2);
        let mut data = vec![0u64; 2];
        let view = Shared::new(&mut data);
        std::thread::scope(|s| {
            for me in 0..2usize {
                let (barrier, view) = (&barrier, &view);
                s.spawn(move || {
                    for round in 1..=1000u64 {
                        // SAFETY: each thread writes only its own element in this phase.
                        unsafe { *view.at(me) = round };
                        barrier.wait();
                        // SAFETY: nobody writes between the two barriers.
                        let other = unsafe { view.read()[1 - me] };
                        assert_eq!(other, round);
                        barrier.wait();
                    }
                });
            }
        });
    }
}
