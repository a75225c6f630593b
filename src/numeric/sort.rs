//! Sorting with one compiled copy in WebAssembly: consumes slices and comparators, produces
//! the same order as the standard library's stable sort (issue 12 item 4).
//!
//! Every `slice::sort_by` call with its own closure instantiates the whole of the standard
//! sort (run detection, merges, small-sort networks: several KiB of code each); with about
//! forty call sites they made up an eighth of the playground's module. Natively the
//! methods below are the standard sorts themselves. In WebAssembly they sort an index
//! vector with one shared comparator, then permute the slice: the same stable order, so
//! the same reports everywhere, from one copy of the sort.

use std::cmp::Ordering;

/// Stable sorts under their own names, so each call site says it wants the compact copy.
pub trait CompactSort<T> {
    /// [`slice::sort_by`].
    fn compact_sort_by<F: FnMut(&T, &T) -> Ordering>(&mut self, cmp: F);

    /// [`slice::sort_by_key`].
    fn compact_sort_by_key<K: Ord, F: FnMut(&T) -> K>(&mut self, mut key: F) {
        self.compact_sort_by(|a, b| key(a).cmp(&key(b)));
    }

    /// [`slice::sort`]; also right where `sort_unstable` was used on values whose equal
    /// elements are indistinguishable (every order of them is the same slice).
    fn compact_sort(&mut self)
    where
        T: Ord,
    {
        self.compact_sort_by(T::cmp);
    }
}

impl<T> CompactSort<T> for [T] {
    #[cfg(target_arch = "wasm32")]
    fn compact_sort_by<F: FnMut(&T, &T) -> Ordering>(&mut self, mut cmp: F) {
        let order = stable_order(self.len(), &mut |i, j| cmp(&self[i], &self[j]));
        permute(self, &order);
    }

    #[cfg(not(target_arch = "wasm32"))]
    #[inline]
    fn compact_sort_by<F: FnMut(&T, &T) -> Ordering>(&mut self, cmp: F) {
        self.sort_by(cmp);
    }
}

/// The indices `0..n` in the stable order of `cmp` (one instantiation of the sort).
#[cfg_attr(not(any(test, target_arch = "wasm32")), allow(dead_code))]
#[inline(never)]
fn stable_order(n: usize, cmp: &mut dyn FnMut(usize, usize) -> Ordering) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| cmp(i, j));
    order
}

/// Rearranges `v` so that `v[k]` becomes the old `v[order[k]]` (`order` a permutation),
/// one cycle at a time: each swap puts one element in place and carries the displaced
/// one along the cycle.
#[cfg_attr(not(any(test, target_arch = "wasm32")), allow(dead_code))]
fn permute<T>(v: &mut [T], order: &[usize]) {
    let mut done = vec![false; v.len()];
    for start in 0..v.len() {
        let mut k = start;
        while !done[k] {
            done[k] = true;
            let from = order[k];
            if from == start {
                break;
            }
            v.swap(k, from);
            k = from;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// The index sort and permutation give exactly the standard stable sort, ties
        /// (equal keys with different payloads) included.
        #[test]
        fn the_index_sort_is_the_stable_sort(v in proptest::collection::vec((0u8..6, 0u32..1000), 0..200)) {
            let mut want = v.clone();
            want.sort_by_key(|p| p.0);
            let mut got = v.clone();
            let order = stable_order(got.len(), &mut |i, j| v[i].0.cmp(&v[j].0));
            permute(&mut got, &order);
            proptest::prop_assert_eq!(&got, &want);
            let mut native = v.clone();
            native.compact_sort_by_key(|p| p.0);
            proptest::prop_assert_eq!(native, want);
        }
    }
}
