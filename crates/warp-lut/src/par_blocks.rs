//! Run `f(0), …, f(n − 1)` on the calling thread and on whichever rayon workers join in, without
//! ever waiting for a worker to wake up.
//!
//! A plain `par_chunks` from outside the pool blocks the caller until pool threads have been woken,
//! have run every job, and have woken the caller again: on a virtual machine that round trip costs
//! tens of microseconds, as much as remapping a 256² image. Here the caller starts on the blocks at
//! once; helper jobs spawned into the pool take blocks from the same counter when (and if) they get
//! to run; the caller returns as soon as every block is done. A helper that starts after the end
//! finds the counter exhausted and returns without touching the work.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The shared state: lives as long as the last helper job, while the work itself (`task`) only
/// lives until [`for_each_block`] returns.
struct State {
    next: AtomicUsize,
    done: AtomicUsize,
    panicked: AtomicBool,
    n: usize,
    /// Type-erased `&dyn Fn(usize) + Sync`; only called for a claimed block `b < n`, and every
    /// claimed block is done before `for_each_block` returns.
    task: *const (dyn Fn(usize) + Sync + 'static),
}

// SAFETY: `task` points to a `Sync` closure and is only called while it is alive (see `State`).
unsafe impl Send for State {}
unsafe impl Sync for State {}

impl State {
    /// Claim and run blocks until none is left.
    fn work(&self) {
        loop {
            let b = self.next.fetch_add(1, Ordering::Relaxed);
            if b >= self.n {
                return;
            }
            // SAFETY: b < n was claimed, so the caller is still waiting for it: the closure lives.
            let task = unsafe { &*self.task };
            if catch_unwind(AssertUnwindSafe(|| task(b))).is_err() {
                self.panicked.store(true, Ordering::Relaxed);
            }
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// Call `f(b)` for every `b < n`, each exactly once, on this thread and up to
/// `rayon::current_num_threads() − 1` pool workers. Panics (after all blocks) if any call panicked.
pub(crate) fn for_each_block(n: usize, f: impl Fn(usize) + Sync) {
    let helpers = rayon::current_num_threads().saturating_sub(1).min(n.saturating_sub(1));
    if helpers == 0 {
        (0..n).for_each(f);
        return;
    }
    let task: &(dyn Fn(usize) + Sync) = &f;
    // SAFETY: only the lifetime is erased; `State` documents why no call outlives `f`.
    let task: *const (dyn Fn(usize) + Sync + 'static) = unsafe { std::mem::transmute(task) };
    let state = Arc::new(State {
        next: AtomicUsize::new(0),
        done: AtomicUsize::new(0),
        panicked: AtomicBool::new(false),
        n,
        task,
    });
    for _ in 0..helpers {
        let s = state.clone();
        rayon::spawn(move || s.work());
    }
    state.work();
    // Blocks claimed by helpers may still be running: wait for them (at most one block each).
    while state.done.load(Ordering::Acquire) < n {
        std::hint::spin_loop();
        std::thread::yield_now();
    }
    if state.panicked.load(Ordering::Relaxed) {
        panic!("a parallel block panicked");
    }
}

/// `out` as consecutive chunks of `chunk` elements (the last may be shorter): `f(start, chunk)` for
/// each, through [`for_each_block`].
pub(crate) fn for_each_chunk_mut<T: Send>(out: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    assert!(chunk > 0, "for_each_chunk_mut: empty chunks");
    let len = out.len();
    let base = SyncPtr(out.as_mut_ptr());
    for_each_block(len.div_ceil(chunk), |b| {
        let start = b * chunk;
        let n = chunk.min(len - start);
        // SAFETY: every block index is visited once and the ranges [start, start + n) are disjoint
        // and inside `out`, which stays mutably borrowed until all blocks are done.
        let part = unsafe { std::slice::from_raw_parts_mut(base.get().add(start), n) };
        f(start, part)
    });
}

/// A pointer that may be shared between the threads writing disjoint parts behind it.
struct SyncPtr<T>(*mut T);
// SAFETY: used only for disjoint writes (see `for_each_chunk_mut`).
unsafe impl<T: Send> Sync for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    /// (A method, so closures capture the whole wrapper rather than the raw field.)
    fn get(&self) -> *mut T {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_block_runs_exactly_once() {
        for n in [0usize, 1, 2, 3, 17, 1000] {
            let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            for_each_block(n, |b| {
                hits[b].fetch_add(1, Ordering::Relaxed);
            });
            assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1), "n = {n}");
        }
    }

    #[test]
    fn works_nested_inside_the_pool_and_returns_results_in_place() {
        use rayon::prelude::*;
        let totals: Vec<usize> = (0..8usize)
            .into_par_iter()
            .map(|k| {
                let out: Vec<AtomicUsize> = (0..50).map(|_| AtomicUsize::new(0)).collect();
                for_each_block(50, |b| out[b].store(b * k, Ordering::Relaxed));
                out.iter().map(|v| v.load(Ordering::Relaxed)).sum()
            })
            .collect();
        for (k, t) in totals.iter().enumerate() {
            assert_eq!(*t, k * (0..50).sum::<usize>());
        }
    }

    #[test]
    fn chunks_cover_the_slice_once() {
        for (len, chunk) in [(0usize, 4usize), (1, 4), (10, 3), (4096, 4096), (10_000, 512)] {
            let mut v = vec![0usize; len];
            for_each_chunk_mut(&mut v, chunk, |start, part| {
                for (i, x) in part.iter_mut().enumerate() {
                    *x += start + i + 1;
                }
            });
            assert_eq!(v, (1..=len).collect::<Vec<_>>(), "len {len} chunk {chunk}");
        }
    }

    #[test]
    #[should_panic(expected = "a parallel block panicked")]
    fn a_panicking_block_is_reported() {
        for_each_block(64, |b| assert!(b != 40));
    }
}
