//! Work split over two threads at a sweep's end, when the process may run on two cores.
//!
//! The machines this runs on have two cores, and between a sweep's last line and its candidates
//! the daemon has nothing else to do: every stage whose items are independent (points, cells,
//! candidates) is split in two halves, and independent stages run side by side. The work and the
//! result are the same as on one thread, in the same order; only the wait is shorter.

use std::sync::OnceLock;

/// Fewer items than this, a thread costs more than it saves (spawning one is some 20–50 µs).
const MIN_ITEMS: usize = 64;

/// Whether the process may run on two cores or more (asked once: the answer reads cgroup files).
pub fn two_cores() -> bool {
    static TWO: OnceLock<bool> = OnceLock::new();
    *TWO.get_or_init(|| std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2))
}

fn halves_of_at_least<T>(items: &[T], min: usize) -> Option<(&[T], &[T])> {
    (two_cores() && items.len() >= min.max(2)).then(|| items.split_at(items.len() / 2))
}

fn joined<R>(r: std::thread::Result<R>) -> R {
    r.unwrap_or_else(|panic| std::panic::resume_unwind(panic))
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
    std::thread::scope(|s| {
        let other = s.spawn(|| second.iter().map(&f).collect::<Vec<R>>());
        let mut out: Vec<R> = Vec::with_capacity(items.len());
        out.extend(first.iter().map(&f));
        out.extend(joined(other.join()));
        out
    })
}

/// The `Some` results of `f` over the items, in their order.
pub fn filter_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> Option<R> + Sync) -> Vec<R> {
    let Some((first, second)) = halves_of_at_least(items, MIN_ITEMS) else {
        return items.iter().filter_map(&f).collect();
    };
    std::thread::scope(|s| {
        let other = s.spawn(|| second.iter().filter_map(&f).collect::<Vec<R>>());
        let mut out: Vec<R> = first.iter().filter_map(&f).collect();
        out.extend(joined(other.join()));
        out
    })
}

/// `f` of each half of the items, concatenated: for work that wants scratch space per thread.
pub fn chunked<T: Sync, R: Send>(items: &[T], f: impl Fn(&[T]) -> Vec<R> + Sync) -> Vec<R> {
    let Some((first, second)) = halves_of_at_least(items, MIN_ITEMS) else {
        return f(items);
    };
    std::thread::scope(|s| {
        let other = s.spawn(|| f(second));
        let mut out = f(first);
        out.extend(joined(other.join()));
        out
    })
}

/// `a()` and `b()`, `b` on a second thread.
pub fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if !two_cores() {
        let ra = a();
        return (ra, b());
    }
    std::thread::scope(|s| {
        let other = s.spawn(b);
        let ra = a();
        (ra, joined(other.join()))
    })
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
