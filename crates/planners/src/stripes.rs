//! A full cost-to-go field on several threads: the Dinitz/Dial buckets of a reverse Dijkstra,
//! emptied in lock-step by threads that each own every `T`-th stripe of rows ([`stripe_rows`]).
//!
//! Every cell of the lowest non-empty bucket is final, and none of them can improve another
//! (every move costs more than a bucket's width, `frontier.rs`), so the cells of one bucket can
//! be expanded in any order and by any thread. Each thread keeps its own ring of buckets and
//! writes only the cells of its own stripes; a move into another thread's stripe (from the
//! first or last row of a stripe) is sent to that thread as a message, which it takes in before
//! the next bucket, since a move always lands in a later bucket. After each bucket the threads
//! wait for one another and agree on the next non-empty bucket (the least over their rings and
//! the messages they sent).
//!
//! The result does not depend on the number of threads or on the order of anything:
//!
//! - the costs are the least rounded path sums folded from the goal, which every exact
//!   relaxation order reaches (the reverse Dijkstra's bits, `sweep.rs` has the argument);
//! - a cell's link is the first direction, in the order of `search.rs`'s `to`, among its
//!   equally cheap next moves: every such neighbour is settled in an earlier bucket and offers
//!   the cell exactly its final cost, and a tie keeps the smaller direction (the serial reverse
//!   search breaks its ties the same way).
//!
//! With one thread this is the serial reverse Dijkstra on the buckets; the tests compare the two
//! bit for bit, links included, at several thread counts and stripe heights.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};

use terrawatt_energy::flat_move_energy_j;

use crate::GridGraph;
use crate::search::{Link, NO_LINK, to};

/// Rows per stripe on a map of `height` rows for `threads` threads: four stripes per thread
/// (a bucket's cells, a ring around the goal, fall on every thread's stripes once the ring is a
/// few stripes across, wherever the goal is), and at least 32 rows (the first and last row of a
/// stripe send their moves across as messages). On the 1000² bench map (random costs, the goal
/// at the centre), two threads took 62–84 ms with stripes of 32 rows, 55–73 ms with 128, 54–68
/// ms with 256 and 56–67 ms with 500, against 83–115 ms for the serial search (scratch timings
/// run one after another, 2026-12-23, a slow stretch).
pub(crate) fn stripe_rows(height: usize, threads: usize) -> usize {
    height.div_ceil(4 * threads.max(1)).max(32)
}

/// A move into another thread's stripe: the cell, its cost through the move, and the move's
/// direction from the cell.
#[derive(Debug, Clone, Copy)]
struct Message {
    cell: u32,
    link: Link,
    cost_j: f64,
}

/// What the threads share: the field (each cell written only by the thread owning its row),
/// and per thread the buckets it has emptied, its next non-empty bucket after each (by the
/// parity of the bucket count, so that a thread running one bucket ahead does not overwrite a
/// value another is about to read) and the messages it sent to each other thread (by parity too).
struct Shared<'a> {
    costs: &'a [f64],
    cost_bits: Vec<AtomicU64>,
    link: Vec<AtomicU8>,
    done: Vec<AtomicU64>,
    next: Vec<[AtomicU64; 2]>,
    outbox: Vec<Vec<[Mutex<Vec<Message>>; 2]>>,
}

/// The bucket settings: the buckets' inverse width and the ring's mask (a power of two at
/// least the ratio of the dearest move to the width, plus two).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ring {
    pub(crate) inv_width: f64,
    pub(crate) mask: u64,
}

/// The reverse Dijkstra from padded `goal` over the whole of `graph` (flat, with the buckets
/// `ring`), on `threads >= 1` threads over stripes of `stripe` rows: the padded field's costs
/// and links (`NO_LINK` where the goal is not reached, and at the goal).
pub(crate) fn cost_to_go(
    graph: &GridGraph,
    goal: usize,
    ring: Ring,
    threads: usize,
    stripe: usize,
) -> (Vec<f64>, Vec<Link>) {
    let n = graph.padded_costs().len();
    let threads = threads.max(1);
    let shared = Shared {
        costs: graph.padded_costs(),
        cost_bits: (0..n).map(|_| AtomicU64::new(f64::INFINITY.to_bits())).collect(),
        link: (0..n).map(|_| AtomicU8::new(NO_LINK)).collect(),
        done: (0..threads).map(|_| AtomicU64::new(0)).collect(),
        next: (0..threads).map(|_| [AtomicU64::new(u64::MAX), AtomicU64::new(u64::MAX)]).collect(),
        outbox: (0..threads)
            .map(|_| (0..threads).map(|_| [Mutex::new(Vec::new()), Mutex::new(Vec::new())]).collect())
            .collect(),
    };
    let (stride, height) = (graph.stride(), graph.height());
    // The owner of each padded row (the padding rows are never entered: their costs are `inf`).
    let owner: Vec<usize> = (0..height + 2).map(|y| (y.saturating_sub(1) / stripe.max(1)) % threads).collect();
    let job = Job { shared: &shared, owner: &owner, stride, goal, ring, threads, cell_size_m: graph.cell_size_m() };
    if threads == 1 {
        job.run(0);
    } else {
        std::thread::scope(|scope| {
            for t in 1..threads {
                scope.spawn(move || job.run(t));
            }
            job.run(0);
        });
    }
    let costs = shared.cost_bits.into_iter().map(|b| f64::from_bits(b.into_inner())).collect();
    let links = shared.link.into_iter().map(AtomicU8::into_inner).collect();
    (costs, links)
}

/// `u / stride` for `u < 2³²`, from `inv_stride = 1 / stride`, without a division: (u + ½)/stride
/// is at least ½/stride away from an integer, and the product's rounding error is at most
/// u/stride · 2⁻⁵², far below it.
#[inline]
fn row_of(u: usize, inv_stride: f64) -> usize {
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss,
        reason = "exact, as above"
    )]
    let row = ((u as f64 + 0.5) * inv_stride) as usize;
    row
}

/// One thread's part of [`cost_to_go`].
#[derive(Clone, Copy)]
struct Job<'a> {
    shared: &'a Shared<'a>,
    owner: &'a [usize],
    stride: usize,
    goal: usize,
    ring: Ring,
    threads: usize,
    cell_size_m: f64,
}

impl Job<'_> {
    /// Thread `me`'s loop: take in the messages of the last bucket, empty this bucket, send,
    /// wait for the others, move to the next non-empty bucket.
    fn run(self, me: usize) {
        let Shared { costs, cost_bits, link, done, next, outbox } = self.shared;
        let (stride, mask) = (self.stride, self.ring.mask);
        #[allow(clippy::cast_possible_truncation, reason = "masked to the ring length")]
        let slot = |k: u64| (k & mask) as usize;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "keys are >= 0 and < 1e11 units")]
        let bucket = |cost_j: f64| (cost_j * self.ring.inv_width) as u64;
        let mut ring: Vec<Vec<u32>> = vec![Vec::new(); slot(u64::MAX) + 1];
        let mut sent: Vec<Vec<Message>> = vec![Vec::new(); self.threads];
        let mut inbox: Vec<Message> = Vec::new();
        #[allow(clippy::cast_precision_loss, reason = "padded indices < 2^32")]
        let inv_stride = 1.0 / stride as f64;
        let row_of = |u: usize| row_of(u, inv_stride);
        let (straight_m, diagonal_m) = (self.cell_size_m, self.cell_size_m * std::f64::consts::SQRT_2);
        // A move offering a cell owned here (its cost and link `cost`, `link`) the cost `g`
        // with direction `l`: the rule of the module documentation. Whether the cell must enter
        // a bucket.
        let offer = |cost: &AtomicU64, link: &AtomicU8, g: f64, l: Link| -> bool {
            let bits = cost.load(Ordering::Relaxed);
            if g < f64::from_bits(bits) {
                cost.store(g.to_bits(), Ordering::Relaxed);
                link.store(l, Ordering::Relaxed);
                true
            } else {
                if g.to_bits() == bits && g > 0.0 && l < link.load(Ordering::Relaxed) {
                    link.store(l, Ordering::Relaxed);
                }
                false
            }
        };
        let mut k = 0u64;
        if self.owner[row_of(self.goal)] == me {
            cost_bits[self.goal].store(0.0f64.to_bits(), Ordering::Relaxed);
            #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
            ring[0].push(self.goal as u32);
        }
        let mut round = 0u64;
        loop {
            let parity = usize::from(round % 2 == 1);
            // The messages the others sent while emptying the last bucket.
            if round > 0 {
                for from in (0..self.threads).filter(|&t| t != me) {
                    let mut slot_msgs =
                        outbox[from][me][1 - parity].lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                    std::mem::swap(&mut *slot_msgs, &mut inbox);
                    drop(slot_msgs);
                    for m in inbox.drain(..) {
                        let v = m.cell as usize;
                        if offer(&cost_bits[v], &link[v], m.cost_j, m.link) {
                            ring[slot(bucket(m.cost_j).max(k))].push(m.cell);
                        }
                    }
                }
            }
            let mut least_sent = u64::MAX;
            let here = slot(k);
            // The 3×3 block around an expanded cell, as offsets into a window that starts at
            // its north-west neighbour (one bounds check per array and expansion).
            let (span, centre) = (2 * stride + 3, stride + 1);
            while let Some(u) = ring[here].pop() {
                let u = u as usize;
                // Every cell ever pushed is inside the grid, so its 3×3 block is inside the padding.
                let base = u - centre;
                let (cw, bw, lw) = (&costs[base..base + span], &cost_bits[base..base + span], &link[base..base + span]);
                let g_u = f64::from_bits(bw[centre].load(Ordering::Relaxed));
                if g_u.is_sign_negative() {
                    continue; // settled already
                }
                bw[centre].store((-g_u).to_bits(), Ordering::Relaxed);
                let c_u = cw[centre];
                let y = row_of(u);
                let (north_here, south_here) = (self.owner[y - 1] == me, self.owner[y + 1] == me);
                // A macro rather than a closure so the relaxation is always inlined.
                macro_rules! relax {
                    ($off:expr, $length_m:expr, $link:expr, $mine:expr) => {{
                        let off: usize = $off;
                        let g = g_u + flat_move_energy_j(cw[off], c_u, $length_m);
                        let v = base + off;
                        #[allow(
                            clippy::cast_possible_truncation,
                            reason = "GridGraph::new checks the padded size < u32::MAX"
                        )]
                        if !$mine {
                            least_sent = least_sent.min(bucket(g).max(k + 1));
                            sent[self.owner[row_of(v)]].push(Message { cell: v as u32, link: $link, cost_j: g });
                        } else if offer(&bw[off], &lw[off], g, $link) {
                            ring[slot(bucket(g).max(k))].push(v as u32);
                        }
                    }};
                }
                let (east, west, south, north) = (centre + 1, centre - 1, centre + stride, 1);
                let (e, w, s, nn) =
                    (cw[east].is_finite(), cw[west].is_finite(), cw[south].is_finite(), cw[north].is_finite());
                if e {
                    relax!(east, straight_m, to::WEST, true);
                }
                if w {
                    relax!(west, straight_m, to::EAST, true);
                }
                if s {
                    relax!(south, straight_m, to::NORTH, south_here);
                }
                if nn {
                    relax!(north, straight_m, to::SOUTH, north_here);
                }
                if e && s && cw[south + 1].is_finite() {
                    relax!(south + 1, diagonal_m, to::NORTH_WEST, south_here);
                }
                if e && nn && cw[north + 1].is_finite() {
                    relax!(north + 1, diagonal_m, to::SOUTH_WEST, north_here);
                }
                if w && s && cw[south - 1].is_finite() {
                    relax!(south - 1, diagonal_m, to::NORTH_EAST, south_here);
                }
                if w && nn && cw[0].is_finite() {
                    relax!(0, diagonal_m, to::SOUTH_EAST, north_here);
                }
            }
            for (to_thread, msgs) in sent.iter_mut().enumerate().filter(|&(t, _)| t != me) {
                let mut out = outbox[me][to_thread][parity].lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                std::mem::swap(&mut *out, msgs);
            }
            // The next non-empty bucket of this ring (stale entries included: they cost one
            // empty round at most), or of the messages sent.
            let mine = (1..=mask).map(|d| k + d).find(|&b| !ring[slot(b)].is_empty()).unwrap_or(u64::MAX);
            next[me][parity].store(mine.min(least_sent), Ordering::Relaxed);
            round += 1;
            done[me].store(round, Ordering::Release);
            let mut spins = 0u32;
            for t in (0..self.threads).filter(|&t| t != me) {
                while done[t].load(Ordering::Acquire) < round {
                    spins += 1;
                    if spins < 4096 {
                        std::hint::spin_loop();
                    } else {
                        std::thread::yield_now();
                    }
                }
            }
            k = (0..self.threads).map(|t| next[t][parity].load(Ordering::Relaxed)).min().unwrap_or(u64::MAX);
            if k == u64::MAX {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{Field, FrontierKind, run_into};
    use proptest::prelude::*;
    use terrawatt_energy::EnergyGrid;
    use terrawatt_terrain::Grid;

    /// The serial reverse Dijkstra on the buckets: padded costs (settled negated) and links.
    fn serial(graph: &GridGraph, goal: usize) -> (Vec<f64>, Vec<Link>) {
        let mut field = Field::new(graph.padded_costs().len());
        run_into::<true, false, false>(graph, goal, None, FrontierKind::Auto, |_, _| true, |_, _| false, &mut field);
        (field.cost_j.to_vec(), field.link.to_vec())
    }

    proptest! {
        /// The division-free row is the quotient, at and around every multiple of the stride.
        #[test]
        fn rows_are_quotients(stride in 3usize..70_000, q in 0usize..60_000, r in 0usize..3) {
            #[allow(clippy::cast_precision_loss, reason = "small")]
            let inv = 1.0 / stride as f64;
            for u in [q * stride, q * stride + r, (q * stride).saturating_sub(r + 1), q * stride + stride - 1] {
                prop_assume!(u < 1 << 32);
                prop_assert_eq!(row_of(u, inv), u / stride);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Any number of threads, any stripe height: the serial search's field bit for bit,
        /// links included, on maps with walls and with exact ties everywhere (costs from a
        /// few values) or nowhere.
        #[test]
        fn striped_fields_are_the_serial_ones(
            (w, h, costs, goal) in (1usize..24, 1usize..40).prop_flat_map(|(w, h)| (
                Just(w), Just(h),
                prop_oneof![
                    proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 6 => (1u8..4).prop_map(|c| f64::from(c) * 5.0)], w * h),
                    proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 6 => 1.0f64..100.0], w * h),
                ],
                0..w * h,
            )),
            threads in 1usize..4,
            stripe in 1usize..5,
        ) {
            let g = GridGraph::new(&EnergyGrid::new(Grid::from_vec(w, h, costs).unwrap()).unwrap(), 0.7).unwrap();
            let goal = g.padded(goal);
            prop_assume!(g.padded_costs()[goal].is_finite());
            let ring = crate::search::flat_buckets(&g).unwrap().ring();
            let (costs, links) = cost_to_go(&g, goal, ring, threads, stripe);
            let (want_costs, want_links) = serial(&g, goal);
            let bits = |v: &[f64]| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&costs), bits(&want_costs));
            prop_assert_eq!(links, want_links);
        }
    }
}
