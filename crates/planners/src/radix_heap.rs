//! A radix heap: a monotone priority queue for Dijkstra-like searches.
//!
//! Keys are `u64` and every key pushed must be `>=` the last key popped — true of Dijkstra on
//! non-negative weights (a tentative cost is a popped cost plus a weight) and, once keys are
//! clamped to the last popped key, of A* with a consistent heuristic. Non-negative `f64` costs
//! become keys through their bit patterns, whose integer order is the numeric order.
//!
//! Bucket `i > 0` holds the keys whose highest bit differing from the last popped key is bit
//! `i − 1`; bucket 0 holds keys equal to it. A pop empties the first non-empty bucket into lower
//! ones, so each element moves at most 64 times and typically far fewer: on the search's
//! workload this beats `std::collections::BinaryHeap` (docs/benchmarks.md).

/// The monotone priority queue.
#[derive(Debug, Clone)]
pub(crate) struct RadixHeap {
    last: u64,
    len: usize,
    /// Bit `i` is set iff `buckets[i]` is non-empty.
    occupied: u128,
    buckets: Vec<Vec<(u64, u32)>>,
}

#[inline]
fn bucket_of(key: u64, last: u64) -> usize {
    (64 - (key ^ last).leading_zeros()) as usize
}

impl RadixHeap {
    pub(crate) fn new() -> Self {
        Self { last: 0, len: 0, occupied: 0, buckets: vec![Vec::new(); 65] }
    }

    /// The last key popped (0 before the first pop): the smallest key that may be pushed.
    #[inline]
    pub(crate) fn floor(&self) -> u64 {
        self.last
    }

    /// Pushes `item` with `key >= self.floor()`.
    #[inline]
    pub(crate) fn push(&mut self, key: u64, item: u32) {
        debug_assert!(key >= self.last, "radix heap keys must be monotone: {key} < {}", self.last);
        let b = bucket_of(key, self.last);
        self.buckets[b].push((key, item));
        self.occupied |= 1 << b;
        self.len += 1;
    }

    /// Removes an element with the smallest key. Among equal keys the order is deterministic
    /// (it depends only on the sequence of pushes and pops).
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(u64, u32)> {
        if self.occupied & 1 == 0 {
            if self.occupied == 0 {
                return None;
            }
            let i = self.occupied.trailing_zeros() as usize;
            let mut moving = std::mem::take(&mut self.buckets[i]);
            self.occupied &= !(1 << i);
            let new_last = moving.iter().map(|e| e.0).min().unwrap_or(self.last);
            self.last = new_last;
            for e in moving.drain(..) {
                let b = bucket_of(e.0, new_last);
                self.buckets[b].push(e);
                self.occupied |= 1 << b;
            }
            // Keep the emptied bucket's allocation for later pushes.
            self.buckets[i] = moving;
        }
        let e = self.buckets[0].pop();
        if self.buckets[0].is_empty() {
            self.occupied &= !1;
        }
        if e.is_some() {
            self.len -= 1;
        }
        e
    }

    /// Number of elements.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.len
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A monotone workload (each push is the last popped key plus a non-negative step, as
        /// in Dijkstra) pops keys in exactly the order a binary heap does.
        #[test]
        fn pops_in_key_order(ops in proptest::collection::vec((any::<bool>(), 0u64..1 << 40), 1..400)) {
            let mut radix = RadixHeap::new();
            let mut reference = std::collections::BinaryHeap::new();
            let mut item = 0u32;
            for (pop, step) in ops {
                if pop {
                    let a = radix.pop().map(|e| e.0);
                    let b = reference.pop().map(|std::cmp::Reverse(k)| k);
                    prop_assert_eq!(a, b);
                } else {
                    let key = radix.floor() + step;
                    radix.push(key, item);
                    reference.push(std::cmp::Reverse(key));
                    item += 1;
                }
                prop_assert_eq!(radix.len(), reference.len());
            }
            while let Some(std::cmp::Reverse(k)) = reference.pop() {
                prop_assert_eq!(radix.pop().map(|e| e.0), Some(k));
            }
            prop_assert_eq!(radix.pop(), None);
        }
    }

    #[test]
    fn float_bits_order() {
        let mut h = RadixHeap::new();
        for (i, v) in [3.5f64, 0.0, 1e-300, 2.0, 1e300, 2.0].iter().enumerate() {
            h.push(v.to_bits(), u32::try_from(i).unwrap());
        }
        let order: Vec<f64> = std::iter::from_fn(|| h.pop()).map(|(k, _)| f64::from_bits(k)).collect();
        assert_eq!(
            order.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            [0.0f64, 1e-300, 2.0, 2.0, 3.5, 1e300].iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
