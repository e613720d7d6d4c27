//! The priority queues the search can run on ("frontiers"), all exact.
//!
//! - [`Buckets`]: Dinitz's generalisation of Dial's algorithm. With bucket width
//!   `Δ <= w_min` (the smallest edge weight), no cell can improve another cell of the same
//!   bucket, so every cell of the lowest non-empty bucket is final and buckets are emptied
//!   in any order, without comparisons. Needs `w_min > 0` and a bounded `w_max / w_min`;
//!   `Δ` is taken a relative 1e-4 below the bound so floating-point rounding of `d/Δ` cannot
//!   put two cells a full edge apart into one bucket (rounding error in bucket units is about
//!   `2·2⁻⁵³ · d/Δ`, which the size check below, `d/Δ <= 10¹¹`, keeps under 2.2e-5).
//! - [`Binary`]: `std::collections::BinaryHeap` keyed by the bits of non-negative `f64` keys
//!   (their integer order is the numeric order), ties by cell index.
//! - [`Radix`]: a radix heap on the same keys (monotone keys only).
//!
//! The search picks [`Buckets`] for Dijkstra on flat graphs where it applies, [`Radix`] for
//! other Dijkstra searches (gravity, zero-cost cells, extreme cost ratios) and [`Binary`] for
//! A* (whose keys are monotone only up to rounding); docs/benchmarks.md has the measurements.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::radix_heap::RadixHeap;

/// The bucket settings: the buckets' inverse width and the ring's mask (a power of two at
/// least the ratio of the dearest move to the width, plus two).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ring {
    pub(crate) inv_width: f64,
    pub(crate) mask: u64,
}

impl Ring {
    /// Buckets `factor` times as wide, in a ring long enough for them: a move spans at most
    /// `mask - 1` narrow widths, so it lands at most `⌈(mask - 1) / factor⌉ + 1` wide buckets
    /// ahead (one more for the rounding to whole buckets); with a factor of 1, the same ring.
    pub(crate) fn widened(self, factor: u32) -> Self {
        #[allow(clippy::cast_possible_truncation, reason = "the ring's length is at most 2^17")]
        let spanned = self.mask as usize - 1;
        let wide = (spanned.div_ceil(factor.max(1) as usize) + 2).next_power_of_two();
        Self { inv_width: self.inv_width / f64::from(factor.max(1)), mask: wide as u64 - 1 }
    }
}

/// A priority queue of cells keyed by non-negative costs.
pub(crate) trait Frontier {
    /// Inserts `cell` with `key_j >= 0` (for monotone queues, `>=` the last popped key).
    fn push(&mut self, key_j: f64, cell: u32);
    /// Removes a cell with the smallest key (for [`Buckets`]: a cell whose key is final).
    fn pop(&mut self) -> Option<u32>;
}

/// Non-negative `f64` as a key whose integer order is the numeric order (`-0.0` folded to `+0.0`).
#[inline]
fn key_bits(cost_j: f64) -> u64 {
    (cost_j + 0.0).to_bits()
}

/// A binary heap.
#[derive(Debug, Default)]
pub(crate) struct Binary(BinaryHeap<Reverse<(u64, u32)>>);

impl Frontier for Binary {
    #[inline]
    fn push(&mut self, key_j: f64, cell: u32) {
        self.0.push(Reverse((key_bits(key_j), cell)));
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        self.0.pop().map(|Reverse((_, c))| c)
    }
}

/// A radix heap (keys clamped to the last popped key, which is a no-op for Dijkstra).
#[derive(Debug)]
pub(crate) struct Radix(RadixHeap);

impl Radix {
    pub(crate) fn new() -> Self {
        Self(RadixHeap::new())
    }
}

impl Frontier for Radix {
    #[inline]
    fn push(&mut self, key_j: f64, cell: u32) {
        let floor = self.0.floor();
        self.0.push(key_bits(key_j).max(floor), cell);
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        self.0.pop().map(|(_, c)| c)
    }
}

/// Dinitz/Dial buckets of width `Δ <= w_min`, in a ring of at least `w_max/Δ + 2` buckets
/// (a power of two, so the slot is a mask, not a division).
#[derive(Debug)]
pub(crate) struct Buckets {
    ring: Vec<Vec<u32>>,
    mask: u64,
    inv_width: f64,
    current: u64,
    len: usize,
}

impl Buckets {
    /// Buckets for edge weights in `[w_min, w_max]` on a graph of `cells` cells, or `None` when
    /// they do not apply (`w_min = 0`, or too many buckets for exactness or memory).
    pub(crate) fn new(w_min: f64, w_max: f64, cells: usize) -> Option<Self> {
        if !(w_min > 0.0 && w_max.is_finite() && w_max >= w_min) {
            return None;
        }
        let width = w_min * (1.0 - 1e-4);
        let ratio = w_max / width;
        // Largest possible distance in bucket units: a simple path has < `cells` edges.
        #[allow(clippy::cast_precision_loss, reason = "an estimate")]
        let max_units = ratio * cells as f64;
        if ratio > f64::from(1u32 << 16) || max_units > 1e11 {
            return None;
        }
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "ratio <= 2^16 checked above")]
        let ring_len = (ratio.floor() as usize + 2).next_power_of_two();
        Some(Self {
            ring: vec![Vec::new(); ring_len],
            mask: ring_len as u64 - 1,
            inv_width: 1.0 / width,
            current: 0,
            len: 0,
        })
    }
}

impl Buckets {
    /// The buckets' inverse width and ring mask, for a search that keeps rings of its own
    /// (`stripes.rs`).
    pub(crate) fn ring(&self) -> Ring {
        Ring { inv_width: self.inv_width, mask: self.mask }
    }
}

impl Frontier for Buckets {
    #[inline]
    fn push(&mut self, key_j: f64, cell: u32) {
        // Through `i64`, whose conversion is shorter than `u64`'s: the same whole number for
        // keys >= 0 and < 1e11 units.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "keys are >= 0 and < 1e11 units")]
        let k = ((key_j * self.inv_width) as i64 as u64).max(self.current);
        debug_assert!(k - self.current <= self.mask, "key beyond the ring");
        #[allow(clippy::cast_possible_truncation, reason = "masked to the ring length")]
        self.ring[(k & self.mask) as usize].push(cell);
        self.len += 1;
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        loop {
            #[allow(clippy::cast_possible_truncation, reason = "masked to the ring length")]
            let slot = (self.current & self.mask) as usize;
            if let Some(c) = self.ring[slot].pop() {
                self.len -= 1;
                return Some(c);
            }
            self.current += 1;
        }
    }
}
