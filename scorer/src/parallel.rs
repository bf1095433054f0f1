//! Work split over two threads at a sweep's end, when the process may run on two cores.
//!
//! The machines this runs on have two cores, and between a sweep's last line and its candidates
//! the daemon has nothing else to do: every stage whose items are independent (points, cells,
//! candidates) is split in two halves, and independent stages run side by side. The work and the
//! result are the same as on one thread, in the same order; only the wait is shorter.
//!
//! The two threads are a rayon pool made once, not threads spawned per split. At the daemon's
//! pace (a sweep's end every 2 s, idle between) a spawned thread was often started on the
//! caller's own core and moved later, 1–3 ms late per split, and the second core gave nothing:
//! a real-pace replay of an LMS511 at 100 Hz took 39 ms a sweep on two cores and on one. While a
//! sweep's end runs ([`on_workers`]), the second thread also keeps its core awake, taking every
//! half the moment it is offered.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Fewer items than this, a split costs more than it saves.
const MIN_ITEMS: usize = 64;

/// Whether the process may run on two cores or more (asked once: the answer reads cgroup files).
pub fn two_cores() -> bool {
    static TWO: OnceLock<bool> = OnceLock::new();
    *TWO.get_or_init(|| std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2))
}

fn halves_of_at_least<T>(items: &[T], min: usize) -> Option<(&[T], &[T])> {
    (two_cores() && items.len() >= min.max(2)).then(|| items.split_at(items.len() / 2))
}

/// The two scorer threads, made once: persistent, so that a split wakes a thread that waits on
/// the other core rather than spawning one (a new thread is often started on the caller's own
/// core and moved later: measured, at the daemon's pace, 1–3 ms late per split on this 2-vCPU VM).
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        two_cores()
            .then(|| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(2)
                    .thread_name(|i| format!("scorer-{i}"))
                    .build()
                    .ok()
            })
            .flatten()
    })
    .as_ref()
}

/// Runs `f` on one of the scorer's threads (in place if already on one, or with one core): the
/// splits inside it then hand work to the other thread without another hop. A sweep's end is
/// wrapped in this once.
pub fn on_workers<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let Some(pool) = pool() else {
        return f();
    };
    if rayon::current_thread_index().is_some() {
        return f(); // already on them, kept awake by the outer call
    }
    // The other thread keeps its core awake until `f` is done, taking each split's second half
    // the moment it is offered: an idle core (a vCPU halted by its host, here) took 0.5–3 ms to
    // start a thread, more than many halves take.
    let done = Arc::new(AtomicBool::new(false));
    let awake = Arc::clone(&done);
    pool.spawn(move || {
        while !awake.load(Ordering::Acquire) {
            if rayon::yield_now() != Some(rayon::Yield::Executed) {
                // Keeps the core awake but lets any other runnable thread have it first.
                std::thread::yield_now();
            }
        }
    });
    let out = pool.install(f);
    done.store(true, Ordering::Release);
    out
}

fn both<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    match pool() {
        Some(pool) => pool.install(|| rayon::join(a, b)),
        None => (a(), b()),
    }
}

/// `f` of every item, in their order.
pub fn map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    map_split_from(items, MIN_ITEMS, f)
}

/// [`map`] for items that each take a millisecond or so (a candidate's every quantity): split
/// from two items on.
pub fn map_costly<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    map_split_from(items, 2, f)
}

fn map_split_from<T: Sync, R: Send>(items: &[T], min: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let Some((first, second)) = halves_of_at_least(items, min) else {
        return items.iter().map(&f).collect();
    };
    let (mut out, rest) = both(
        || {
            let mut out: Vec<R> = Vec::with_capacity(items.len());
            out.extend(first.iter().map(&f));
            out
        },
        || second.iter().map(&f).collect::<Vec<R>>(),
    );
    out.extend(rest);
    out
}

/// The `Some` results of `f` over the items, in their order.
pub fn filter_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> Option<R> + Sync) -> Vec<R> {
    let Some((first, second)) = halves_of_at_least(items, MIN_ITEMS) else {
        return items.iter().filter_map(&f).collect();
    };
    let (mut out, rest) = both(
        || first.iter().filter_map(&f).collect::<Vec<R>>(),
        || second.iter().filter_map(&f).collect::<Vec<R>>(),
    );
    out.extend(rest);
    out
}

/// `f` of each half of the items, concatenated: for work that wants scratch space per thread.
pub fn chunked<T: Sync, R: Send>(items: &[T], f: impl Fn(&[T]) -> Vec<R> + Sync) -> Vec<R> {
    let Some((first, second)) = halves_of_at_least(items, MIN_ITEMS) else {
        return f(items);
    };
    let (mut out, rest) = both(|| f(first), || f(second));
    out.extend(rest);
    out
}

/// `a()` and `b()`, `b` on a second thread.
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    both(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_threads_give_what_one_gives_in_the_same_order() {
        let items: Vec<u32> = (0..1000).collect();
        let f = |i: &u32| (!i.is_multiple_of(3)).then_some(u64::from(*i) * 7);
        let one: Vec<u64> = items.iter().filter_map(f).collect();
        assert_eq!(filter_map(&items, f), one);
        assert_eq!(filter_map(&items[..10], f), one[..6].to_vec());
        assert!(filter_map(&[] as &[u32], f).is_empty());
        let squares: Vec<u64> = items.iter().map(|i| u64::from(*i).pow(2)).collect();
        assert_eq!(map(&items, |i| u64::from(*i).pow(2)), squares);
        assert_eq!(map(&items[..3], |i| u64::from(*i).pow(2)), [0, 1, 4]);
        assert_eq!(map_costly(&items[..3], |i| u64::from(*i).pow(2)), [0, 1, 4]);
        assert_eq!(map_costly(&items, |i| u64::from(*i).pow(2)), squares);
        assert_eq!(join(|| 2 + 2, || "four"), (4, "four"));
        let doubled = |half: &[u32]| half.iter().map(|i| i * 2).collect::<Vec<u32>>();
        assert_eq!(chunked(&items, doubled), doubled(&items));
        assert_eq!(chunked(&items[..5], doubled), [0, 2, 4, 6, 8]);
    }

    #[test]
    fn a_panic_on_the_second_thread_reaches_the_caller() {
        let items: Vec<u32> = (0..200).collect();
        let caught = std::panic::catch_unwind(|| {
            map(&items, |i| {
                assert!(*i != 150, "item 150");
                *i
            })
        });
        assert!(caught.is_err());
    }
}
