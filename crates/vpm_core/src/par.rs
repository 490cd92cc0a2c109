//! The one loop abstraction: chunked loops that run on rayon's pool with the `parallel`
//! feature and serially without it. None of these allocate (rayon's `join` keeps its jobs on
//! the stack), which the zero-allocation step test relies on.

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// True when the loops should run on rayon's pool: the `parallel` feature is on and the pool has
/// more than one thread. With one thread the loops run inline on the caller (a one-thread pool
/// would still hand every loop to its worker and back, ~7 % of a step at 512 × 256).
#[inline]
fn parallel() -> bool {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads() > 1
    }
    #[cfg(not(feature = "parallel"))]
    {
        false
    }
}

/// Number of worker threads the loops will use.
pub fn threads() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// `f(k, chunk_k)` for consecutive chunks of `chunk` elements of `data`.
#[inline]
pub fn for_chunks<T: Send>(
    data: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync + Send,
) {
    if parallel() {
        #[cfg(feature = "parallel")]
        data.par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(k, c)| f(k, c));
        return;
    }
    data.chunks_mut(chunk)
        .enumerate()
        .for_each(|(k, c)| f(k, c));
}

/// NaN-propagating maximum (`f64::max` would drop a NaN).
#[inline]
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// `max_k f(k, chunk_k)` over consecutive chunks of `chunk` elements of `data`: a chunked loop
/// that also reduces a maximum (0 for empty `data`). NaN propagates.
#[inline]
pub fn max_over_chunks<T: Send>(
    data: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) -> f64 + Sync + Send,
) -> f64 {
    if parallel() {
        #[cfg(feature = "parallel")]
        return data
            .par_chunks_mut(chunk)
            .enumerate()
            .map(|(k, c)| f(k, c))
            .reduce(|| 0.0, nan_max);
    }
    data.chunks_mut(chunk)
        .enumerate()
        .map(|(k, c)| f(k, c))
        .fold(0.0, nan_max)
}

/// [`max_over_chunks`] over the paired chunks of two slices of equal length, reducing a pair
/// of maxima component-wise. NaN propagates.
#[inline]
pub fn max_over_chunks2<T: Send>(
    a: &mut [T],
    b: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T], &mut [T]) -> (f64, f64) + Sync + Send,
) -> (f64, f64) {
    debug_assert_eq!(a.len(), b.len());
    let m = |x: (f64, f64), y: (f64, f64)| (nan_max(x.0, y.0), nan_max(x.1, y.1));
    if parallel() {
        #[cfg(feature = "parallel")]
        return a
            .par_chunks_mut(chunk)
            .zip(b.par_chunks_mut(chunk))
            .enumerate()
            .map(|(k, (x, y))| f(k, x, y))
            .reduce(|| (0.0, 0.0), m);
    }
    a.chunks_mut(chunk)
        .zip(b.chunks_mut(chunk))
        .enumerate()
        .map(|(k, (x, y))| f(k, x, y))
        .fold((0.0, 0.0), m)
}

/// `f(k, chunk_k, scratch_k)`: chunks of `data` paired with per-chunk scratch.
/// `scratch.len()` must be at least the number of chunks.
#[inline]
pub fn for_chunks_with<T: Send, S: Send>(
    data: &mut [T],
    chunk: usize,
    scratch: &mut [S],
    f: impl Fn(usize, &mut [T], &mut S) + Sync + Send,
) {
    debug_assert!(data.len().div_ceil(chunk) <= scratch.len());
    if parallel() {
        #[cfg(feature = "parallel")]
        data.par_chunks_mut(chunk)
            .zip(scratch.par_iter_mut())
            .enumerate()
            .for_each(|(k, (c, s))| f(k, c, s));
        return;
    }
    data.chunks_mut(chunk)
        .zip(scratch.iter_mut())
        .enumerate()
        .for_each(|(k, (c, s))| f(k, c, s));
}

/// `f(k, scratch)` for `k` in `0..n`, each task handed the scratch of the worker that runs it
/// (`scratch[i]` for rayon worker `i`; `scratch[0]` inline). The tasks are not tied to the scratch
/// slots, so `n` may be large and rayon balances them one by one:
/// the Poisson column pass has 33 blocks at 512 × 256, which 8 fixed tasks of 5 split 20 : 13
/// between two threads. `f` must not start parallel work itself (a worker then never runs two
/// tasks at once, which is what makes the slot exclusive). Needs `scratch.len() ≥ threads()`;
/// with fewer slots it runs inline.
#[inline]
pub fn for_range_with_worker_scratch<S: Send>(
    n: usize,
    scratch: &mut [S],
    f: impl Fn(usize, &mut S) + Sync + Send,
) {
    if parallel() && scratch.len() >= threads() {
        #[cfg(feature = "parallel")]
        {
            let slots = SharedMut(scratch.as_mut_ptr());
            let len = scratch.len();
            (0..n).into_par_iter().for_each(|k| {
                // Called through `into_par_iter`, every task runs on a worker of the current
                // pool, whose index is below `threads() ≤ len`.
                let i = rayon::current_thread_index().unwrap_or(0);
                assert!(i < len, "worker index {i} beyond {len} scratch slots");
                // SAFETY: slot i is used only by worker i, which runs one task at a time
                // because `f` starts no parallel work (see above).
                let s = unsafe { &mut *slots.get().add(i) };
                f(k, s)
            });
            return;
        }
    }
    if let Some(s) = scratch.first_mut() {
        (0..n).for_each(|k| f(k, s));
    } else {
        assert!(n == 0, "for_range_with_worker_scratch needs a scratch slot");
    }
}

/// Run `f` on a worker of the pool (returns its result). Called from outside the pool (the
/// Python thread, a test's main thread), every parallel loop inside `f` would otherwise be
/// injected into the pool with the caller asleep until it finishes: two thread hand-offs per
/// loop, about ten loops per step. On a worker the loops split in place and the calling
/// worker takes part. Measured (`profile_step 512 256`, two threads, four interleaved rounds):
/// 2–3 % per step. Inline when the pool has one thread or `f` already runs on a worker.
#[inline]
pub fn on_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    if parallel() && rayon::current_thread_index().is_none() {
        return rayon::scope(|_| f());
    }
    f()
}

/// `f(k)` for `k` in `0..n` (independent tasks).
#[inline]
pub fn for_range(n: usize, f: impl Fn(usize) + Sync + Send) {
    if parallel() {
        #[cfg(feature = "parallel")]
        (0..n).into_par_iter().for_each(f);
        return;
    }
    (0..n).for_each(f);
}

/// `max_k f(k)` over `0..n` (returns `init` for `n = 0`). NaN propagates.
#[inline]
pub fn max_over(n: usize, init: f64, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
    if parallel() {
        #[cfg(feature = "parallel")]
        return (0..n).into_par_iter().map(f).reduce(|| init, nan_max);
    }
    (0..n).map(f).fold(init, nan_max)
}

/// Component-wise `max_k f(k)` of pairs over `0..n` (NaN-ignoring `f64::max`).
#[inline]
pub fn max_over2(n: usize, f: impl Fn(usize) -> (f64, f64) + Sync + Send) -> (f64, f64) {
    let m = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
    if parallel() {
        #[cfg(feature = "parallel")]
        return (0..n).into_par_iter().map(f).reduce(|| (0.0, 0.0), m);
    }
    (0..n).map(f).fold((0.0, 0.0), m)
}

/// A raw pointer that may be shared between threads. Used only where disjointness of the
/// writes is guaranteed by construction (documented at each use).
pub(crate) struct SharedMut<T>(pub *mut T);
// Not derived: the derive would require `T: Copy`; the pointer is always copyable.
impl<T> Clone for SharedMut<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SharedMut<T> {}
unsafe impl<T> Send for SharedMut<T> {}
unsafe impl<T> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    /// The pointer (a method, so that closures capture the whole `Send + Sync` wrapper).
    #[inline(always)]
    pub(crate) fn get(self) -> *mut T {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every task runs once, on its worker's slot, whatever the pool size; the slots' sums add
    /// up to the serial one.
    #[test]
    fn worker_scratch_runs_every_task_once_on_exclusive_slots() {
        let n = 33;
        let expect: u64 = (0..n as u64).map(|k| k * k).sum();
        let run = || {
            let mut slots = vec![(0u64, 0usize); 8];
            for_range_with_worker_scratch(n, &mut slots, |k, s| {
                // A read-modify-write with a pause between: a second task on the same slot at
                // the same time would lose an update.
                let before = s.0;
                std::hint::black_box(&s);
                s.0 = before + (k * k) as u64;
                s.1 += 1;
            });
            let total: u64 = slots.iter().map(|s| s.0).sum();
            let count: usize = slots.iter().map(|s| s.1).sum();
            (total, count)
        };
        assert_eq!(run(), (expect, n));
        #[cfg(feature = "parallel")]
        for t in [2, 4, 8] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            assert_eq!(pool.install(run), (expect, n), "{t} threads");
        }
        // Fewer slots than threads: inline, still every task once.
        #[cfg(feature = "parallel")]
        {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(4)
                .build()
                .unwrap();
            let mut one = vec![0u64; 2];
            pool.install(|| {
                for_range_with_worker_scratch(n, &mut one, |k, s| *s += (k * k) as u64)
            });
            assert_eq!(one, vec![expect, 0]);
        }
    }
}
