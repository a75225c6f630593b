//! Independent work items on several cores, results in their order (issue 12 item 2: the
//! limit check's runs and the verifier's sweep points do not depend on each other). Natively
//! the items are shared among up to [`MAX_THREADS`] scoped threads; in WebAssembly, and for
//! a single item, they run in the calling thread. Every item is computed exactly as it would
//! be alone, so the results are the same bits whatever the number of threads.
//!
//! `ROBC_THREADS` (a positive integer) caps the number of threads, e.g. `ROBC_THREADS=1` to
//! time one core.

/// Most threads one [`map`] uses.
pub const MAX_THREADS: usize = 8;

/// The threads worth using for `items` independent items: the machine's parallelism (capped
/// by `ROBC_THREADS` and [`MAX_THREADS`]), at most one per item; 1 in WebAssembly.
pub fn threads(items: usize) -> usize {
    #[cfg(target_arch = "wasm32")]
    {
        let _ = items;
        1
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let machine = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let cap = std::env::var("ROBC_THREADS")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&n| n > 0)
            .unwrap_or(MAX_THREADS);
        machine.min(cap).min(MAX_THREADS).min(items).max(1)
    }
}

/// `items.iter().map(f).collect()`, on up to `threads` threads: each thread takes the next
/// item not yet taken, so uneven items balance. A panic in `f` is resumed in the caller.
pub fn map<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    #[cfg(not(target_arch = "wasm32"))]
    if threads > 1 && items.len() > 1 {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let next = AtomicUsize::new(0);
        let mut done: Vec<(usize, R)> = std::thread::scope(|s| {
            let workers: Vec<_> = (0..threads.min(items.len()))
                .map(|_| {
                    s.spawn(|| {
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
            workers
                .into_iter()
                .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        done.sort_unstable_by_key(|&(i, _)| i);
        return done.into_iter().map(|(_, r)| r).collect();
    }
    let _ = threads;
    items.iter().map(f).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_the_items_order_whatever_the_threads() {
        let items: Vec<u64> = (0..1000).collect();
        let square = |x: &u64| x * x + 1;
        let want: Vec<u64> = items.iter().map(square).collect();
        for threads in [1, 2, 3, 8] {
            assert_eq!(map(&items, threads, square), want, "{threads} threads");
        }
        assert!(map(&[] as &[u64], 4, square).is_empty());
        assert_eq!(threads(0), 1);
        assert!(threads(1000) >= 1 && threads(1000) <= MAX_THREADS);
    }

    #[test]
    fn a_panic_in_an_item_reaches_the_caller() {
        let items: Vec<u32> = (0..64).collect();
        let r = std::panic::catch_unwind(|| {
            map(&items, 2, |&x| {
                assert!(x != 40, "item 40");
                x
            })
        });
        assert!(r.is_err());
    }
}
