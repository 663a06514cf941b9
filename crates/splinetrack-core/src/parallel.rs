//! Data parallelism for the core without an async runtime: an index range over the calling thread
//! and the threads of rayon's global pool, which live as long as the process.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The number of threads to use by default: the available cores.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f(i)` for every `i < n` on up to `threads` threads that take the next index from a shared
/// counter: the calling thread and `threads − 1` tasks on rayon's global pool. Result `i` is at
/// place `i`, so the output does not depend on the schedule; place `i` is `None` when `f(i)`
/// panicked (the panic is caught there and the thread goes on).
///
/// The threads that help are the pool's, not new ones, so that what a thread keeps between calls
/// (the synthesis keeps its Clarabel solvers per thread and program shape) serves the next call
/// on every thread, not only on the caller's: a new thread per call would set up its solvers
/// again each time.
pub fn map_indexed<T: Send>(
    n: usize,
    threads: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<Option<T>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= n {
            break;
        }
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i)));
        // a poisoned lock still holds every result written before (no panic happens under it)
        let mut out = results
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        out[i] = r.ok();
    };
    let helpers = threads.clamp(1, n.max(1)) - 1;
    if helpers == 0 {
        work();
    } else {
        rayon::in_place_scope(|scope| {
            for _ in 0..helpers {
                scope.spawn(|_| work());
            }
            work();
        });
    }
    results
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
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
        let out = map_indexed(7, 3, |i| if i % 3 == 0 { panic!("boom") } else { i });
        let want: Vec<_> = (0..7).map(|i| (i % 3 != 0).then_some(i)).collect();
        assert_eq!(out, want);
    }

    #[test]
    fn helpers_are_threads_that_outlive_the_call() {
        // a thread's id is never given to another thread, so a helper id seen in two calls is one
        // thread serving both (with a new thread per call no id would repeat)
        use std::collections::HashSet;
        let caller = std::thread::current().id();
        let helper_ids = || -> HashSet<std::thread::ThreadId> {
            map_indexed(16, 2, |_| {
                std::thread::sleep(std::time::Duration::from_micros(300));
                std::thread::current().id()
            })
            .into_iter()
            .flatten()
            .filter(|id| *id != caller)
            .collect()
        };
        // the pool is shared with the other tests running at the same time: while they keep its
        // threads busy the caller may do every index itself, so a call is tried until a helper
        // takes part (a bounded number of times)
        let first = (0..1000)
            .map(|_| helper_ids())
            .find(|ids| !ids.is_empty())
            .expect("no helper thread took an index in 1000 calls");
        let again = (0..1000).any(|_| !helper_ids().is_disjoint(&first));
        assert!(
            again,
            "no helper thread of the first call served a later one"
        );
    }
}
