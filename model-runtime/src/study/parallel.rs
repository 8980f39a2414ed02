//! The study's runs over the cores: scoped threads taking the next job from a shared
//! counter.
//!
//! Why not rayon: a study is a few dozen to a few hundred whole simulations of
//! milliseconds to seconds each, so work stealing and nested parallelism buy nothing
//! here, while rayon and its crossbeam crates were 5-6 s of CPU in every cold build of
//! the binary (docs/performance.md, "The cold build"). A panic in a job propagates out of
//! [`map`] as it did with rayon.

use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` applied to every item, in parallel over the cores the process may use
/// (`std::thread::available_parallelism`, which follows the CPU affinity and cgroup
/// quota a cluster scheduler sets); results in the items' order.
pub fn map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len());
    if workers <= 1 {
        return items.iter().map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else { break };
                        mine.push((i, f(item)));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(mine) => mine,
                Err(panic) => std::panic::resume_unwind(panic),
            })
            .collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    use super::map;

    #[test]
    fn every_item_once_in_order() {
        let items: Vec<u64> = (0..1000).collect();
        let out = map(&items, |&x| x * x);
        assert_eq!(out, items.iter().map(|x| x * x).collect::<Vec<_>>());
    }

    #[test]
    fn empty_and_single() {
        assert!(map(&[] as &[u8], |&x| x).is_empty());
        assert_eq!(map(&[7u8], |&x| x + 1), vec![8]);
    }

    #[test]
    fn a_panicking_job_panics_the_caller() {
        let items: Vec<u32> = (0..64).collect();
        let caught = std::panic::catch_unwind(|| {
            map(&items, |&x| {
                assert!(x != 33, "job 33");
                x
            })
        });
        assert!(caught.is_err());
    }
}
