//! Data parallelism for the core without a runtime: scoped threads over an index range.

use std::sync::atomic::{AtomicUsize, Ordering};

/// The number of threads to use by default: the available cores.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f(i)` for every `i < n` on up to `threads` threads that take the next index from a shared
/// counter: the calling thread and `threads − 1` scoped ones. Result `i` is at place `i`, so the
/// output does not depend on the schedule; place `i` is `None` when `f(i)` panicked (the panic is
/// caught there and the thread goes on). The calling thread works too, so that what it keeps
/// between calls (the synthesis keeps its Clarabel solvers per thread) serves the next call.
pub fn map_indexed<T: Send>(
    n: usize,
    threads: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<Option<T>> {
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    let work = || {
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break done;
            }
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i)));
            done.push((i, r.ok()));
        }
    };
    std::thread::scope(|scope| {
        let helpers: Vec<_> = (1..threads.clamp(1, n.max(1)))
            .map(|_| scope.spawn(work))
            .collect();
        let mut results = vec![work()];
        for helper in helpers {
            if let Ok(done) = helper.join() {
                results.push(done);
            }
        }
        for (i, r) in results.into_iter().flatten() {
            out[i] = r;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_their_places_and_a_panic_leaves_a_hole() {
        let out = map_indexed(50, 3, |i| i * i);
        assert!(out.iter().enumerate().all(|(i, v)| *v == Some(i * i)));
        let out = map_indexed(4, 1, |i| if i == 2 { panic!("boom") } else { i });
        assert_eq!(out, vec![Some(0), Some(1), None, Some(3)]);
        let out = map_indexed(0, 4, |i| i);
        assert!(out.is_empty());
    }
}
