//! How HSVI's parallel steps share rayon's threads: a parallel map whose
//! tasks are taken from one shared queue, largest first, and a join that
//! stays on one thread when one side has nothing to do.
//!
//! The map is Graham's list scheduling in decreasing order ("Bounds on
//! multiprocessing timing anomalies", SIAM J. Appl. Math. 17(2), 1969).
//!
//! Rayon's own split of an indexed iterator halves the range and lets an
//! idle thread steal halves of halves: a steal per split, and a last task
//! that may be the largest. Here each thread takes the next task from one
//! counter, so a thread that is free takes whatever is left, and the tasks
//! left at the end are the smallest ones. Results come back in the tasks'
//! order whoever computed them, so the outcome does not depend on the
//! thread count.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

/// `task(i)` for every `i` in `0..work.len()`, in that order, computed on
/// rayon's threads, largest `work[i]` first (ties in index order).
pub(super) fn map_largest_first<R: Send>(work: &[usize], task: impl Fn(usize) -> R + Sync) -> Vec<R> {
    let mut order: Vec<usize> = (0..work.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(work[i]));
    let next = AtomicUsize::new(0);
    let worker = || {
        let mut done = Vec::new();
        while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
            done.push((i, task(i)));
        }
        done
    };
    let parts = on_each_thread(work.len(), worker);
    let mut all: Vec<(usize, R)> = parts.into_iter().flatten().collect();
    all.sort_unstable_by_key(|&(i, _)| i);
    all.into_iter().map(|(_, r)| r).collect()
}

/// `worker()` once on each of rayon's threads that is free to take it
/// (at most `max` of them, and at least one), for workers that share their
/// tasks through a counter: a thread that finds none left returns at once.
pub(super) fn on_each_thread<R: Send>(max: usize, worker: impl Fn() -> R + Sync) -> Vec<R> {
    let threads = rayon::current_num_threads().clamp(1, max.max(1));
    (0..threads).into_par_iter().with_max_len(1).map(|_| worker()).collect()
}

/// `(a(), b())`, side by side on rayon's threads when `b` has work to do,
/// else one after the other: a join wakes a sleeping thread of the pool,
/// which costs the caller a system call even when `b` returns at once.
pub(super) fn join_if_work<RA: Send, RB: Send>(
    b_has_work: bool,
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    if b_has_work { rayon::join(a, b) } else { (a(), b()) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_task_order_on_any_number_of_threads() {
        let work: Vec<usize> = (0..200).map(|i| (i * 37) % 101).collect();
        let expected: Vec<usize> = (0..200).map(|i| i * i + work[i]).collect();
        for threads in [1, 2, 3, 8] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let got = pool.install(|| map_largest_first(&work, |i| i * i + work[i]));
            assert_eq!(got, expected, "{threads} threads");
        }
        assert!(map_largest_first(&[], |i| i).is_empty());
    }

    #[test]
    fn the_largest_tasks_start_first() {
        // On one thread the tasks run in the queue's order.
        let work = [3, 9, 1, 9, 5];
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let started = std::sync::Mutex::new(Vec::new());
        pool.install(|| {
            map_largest_first(&work, |i| started.lock().unwrap().push(i));
        });
        assert_eq!(started.into_inner().unwrap(), vec![1, 3, 4, 0, 2]);
    }
}
