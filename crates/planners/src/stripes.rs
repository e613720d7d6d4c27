//! A full cost-to-go field on several threads: the buckets of a reverse search, emptied in
//! lock-step by threads that each own every `T`-th stripe of rows ([`stripe_rows`]).
//!
//! The buckets are Δ-stepping's (Meyer & Sanders, "Δ-stepping: a parallelizable shortest path
//! algorithm", J. Algorithms 49(1), 2003): a bucket spans [`widening`] widths of the serial
//! search's Dinitz/Dial buckets (one width is the cheapest move, `frontier.rs`). A move lighter
//! than a bucket may land in its own bucket, even on a cell already expanded there, so a cell
//! is expanded whenever it is popped with a cost it was not yet expanded at (the sign of its
//! cost says whether it was, as in the serial search), and an offer below an expanded cell's
//! cost reopens it ([`offers`] with `REOPEN`). A bucket is emptied when no cell in it can
//! improve: every cell then holds its final cost, since the cells of lower buckets are final
//! and were expanded at their final costs. With a widening of 1 no move lands in its own
//! bucket, and this is the Dinitz/Dial order of the serial search.
//!
//! Each thread keeps its own ring of buckets and its own field over the padded map (on huge
//! pages, `pages.rs`; it writes only the cells of its own rows, and uses only theirs); a move
//! into another thread's stripe (from the first or last row of a stripe) is sent to that thread
//! as a message, which it takes in before the next round (which may be the same bucket again,
//! where a message lands in it). After each bucket the threads wait for one another (a short
//! spin, then asleep) and agree on the next non-empty bucket (the least over their rings and
//! the messages they sent).
//!
//! On a loaded machine a thread may not get a core when its partners wait for it, and a wait a
//! bucket (about 1 600 buckets on the 1000² bench map) would then cost a context switch each:
//! there, one thread finishes alone ([`tired`]; the others hand it their fields and buckets).
//!
//! The result does not depend on the number of threads, on which thread finishes, or on the
//! order of anything:
//!
//! - the costs are the least rounded path sums folded from the goal, which every exact
//!   relaxation order reaches (the reverse Dijkstra's bits, `sweep.rs` has the argument);
//! - a cell's link is the first direction, in the order of `search.rs`'s `to`, among its
//!   equally cheap next moves: every such neighbour (its cost is below the cell's: moves cost
//!   more than the rounding of a sum) is expanded at its final cost, and then offers the cell
//!   exactly the cell's final cost; a tie, with an expanded cell too, keeps the smaller
//!   direction (the serial reverse search breaks its ties the same way), and a link set by a
//!   strictly lower offer is one of those neighbours' (a neighbour offering the final cost from
//!   a cost not yet final would offer it from its final one too: the rounded sum is monotone).
//!
//! With one thread and a widening of 1 this is the serial reverse Dijkstra on the buckets; the
//! tests compare the two bit for bit, links included, at several thread counts, stripe heights
//! and widenings (up to a bucket for most of a map, where cells are expanded last in, first
//! out), with and without a thread finishing alone at a given bucket.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use terrawatt_energy::flat_move_energy_j;

use crate::GridGraph;
use crate::frontier::Ring;
use crate::link::{Link, NO_LINK};
use crate::moves::{BACK, NORTHWARD, SOUTHWARD, Window, break_tie, each, offers};
use crate::pages::Pages;

/// Rows per stripe on a map of `height` rows for `threads` threads: four stripes per thread
/// (a bucket's cells, a ring around the goal, fall on every thread's stripes once the ring is a
/// few stripes across, wherever the goal is), and at least 32 rows (the first and last row of a
/// stripe send their moves across as messages). Stripes from 128 to 500 rows timed alike on
/// the 1000² bench map (docs/notes.md).
pub(crate) fn stripe_rows(height: usize, threads: usize) -> usize {
    height.div_ceil(4 * threads.max(1)).max(32)
}

/// How many of the narrowest buckets (one width is the cheapest move, `frontier.rs`) one bucket
/// of the threads spans: the ratio of a low quantile of the graph's costs to the least (the
/// 10th percentile of a sample of about 4096 cells taken at a fixed stride, so the same for
/// the same map), floored, from 1 to [`MAX_WIDENING`]. A bucket is then about as wide as the cheapest
/// tenth of the moves, and moves lighter than it (which may improve a cell of their own bucket
/// after it was expanded, and expand it again) are rare. On smooth costs the rule gives 1, where
/// wider buckets only add expansions (docs/notes.md has the counts).
pub(crate) fn widening(graph: &GridGraph) -> u32 {
    let costs = graph.padded_costs();
    let mut sample: Vec<f64> =
        costs.iter().step_by((costs.len() / 4096).max(1)).copied().filter(|c| c.is_finite()).collect();
    if sample.is_empty() {
        return 1;
    }
    let at = sample.len() / 10;
    let (_, low, _) = sample.select_nth_unstable_by(at, f64::total_cmp);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "clamped (NaN, for 0/0, gives 0)")]
    let ratio = (*low / graph.min_cost_j_per_m()).clamp(1.0, f64::from(MAX_WIDENING)) as u32;
    ratio.max(1)
}

/// The most [`widening`] gives.
pub(crate) const MAX_WIDENING: u32 = 16;

/// A move into another thread's stripe: the cell, its cost through the move, and the move's
/// direction from the cell.
#[derive(Debug, Clone, Copy)]
struct Message {
    cell: u32,
    link: Link,
    cost_j: f64,
}

/// What the threads share: what each publishes after each bucket ([`Published`]), the
/// messages each sent to each other thread (by the parity of the bucket count, as in
/// [`Published`]) and the field and cells it handed over; whether a thread panicked; and what a
/// thread that stopped spinning sleeps on.
struct Shared {
    of: Vec<Published>,
    outbox: Vec<Vec<[Outbox; 2]>>,
    handover: Vec<Mutex<Option<Handover>>>,
    failed: AtomicBool,
    sleepers: AtomicUsize,
    sleep: Mutex<()>,
    wake: Condvar,
}

/// What a thread publishes after each bucket, on cache lines of its own (so that a partner
/// reading them takes one line from it, and no other thread's writes move it): the buckets it
/// has emptied (`u64::MAX` once it has handed its work over or panicked); its next non-empty
/// bucket, whether it asks to finish alone, how long it has been waiting, and how many messages
/// it sent to each thread, all by the parity of the bucket count (so that a thread running one
/// bucket ahead does not overwrite a value another is about to read).
#[repr(align(128))]
struct Published {
    done: AtomicU64,
    next: [AtomicU64; 2],
    alone: [AtomicBool; 2],
    waits: [AtomicU64; 2],
    sent: [[AtomicUsize; 2]; MAX_THREADS],
}

impl Published {
    fn new() -> Self {
        Self {
            done: AtomicU64::new(0),
            next: [AtomicU64::new(u64::MAX), AtomicU64::new(u64::MAX)],
            alone: [AtomicBool::new(false), AtomicBool::new(false)],
            waits: [AtomicU64::new(0), AtomicU64::new(0)],
            sent: std::array::from_fn(|_| [AtomicUsize::new(0), AtomicUsize::new(0)]),
        }
    }
}

/// 2^52: between it and 2^53 the doubles are the whole numbers.
const ROUNDER: f64 = 4_503_599_627_370_496.0;

/// At most this many threads for one cost-to-go field.
pub(crate) const MAX_THREADS: usize = 8;

/// The messages one thread sent another while emptying a bucket: the first [`INLINE`] in atomics on the outbox's own cache lines (written before the sender's
/// `done`, read after it, so without a lock), the rest (rare) behind a lock.
#[repr(align(128))]
struct Outbox {
    inline: [[AtomicU64; 2]; INLINE],
    more: Mutex<Vec<Message>>,
}

/// Messages per outbox without a lock (a bucket sends one or two on the bench map).
const INLINE: usize = 6;

impl Outbox {
    fn new() -> Self {
        Self { inline: std::array::from_fn(|_| [AtomicU64::new(0), AtomicU64::new(0)]), more: Mutex::new(Vec::new()) }
    }

    /// Puts `msgs` in the box (and empties `msgs`); the sender publishes their count.
    fn fill(&self, msgs: &mut Vec<Message>) {
        for (slot, m) in self.inline.iter().zip(msgs.iter()) {
            slot[0].store(u64::from(m.cell) | u64::from(m.link) << 32, Ordering::Relaxed);
            slot[1].store(m.cost_j.to_bits(), Ordering::Relaxed);
        }
        if msgs.len() > INLINE {
            self.more.lock().unwrap_or_else(PoisonError::into_inner).extend_from_slice(&msgs[INLINE..]);
        }
        msgs.clear();
    }

    /// The `count` messages in the box, into `into`.
    fn take(&self, count: usize, into: &mut Vec<Message>) {
        #[allow(clippy::cast_possible_truncation, reason = "a cell index and a link, packed by `fill`")]
        into.extend(self.inline.iter().take(count).map(|slot| {
            let w = slot[0].load(Ordering::Relaxed);
            Message { cell: w as u32, link: (w >> 32) as Link, cost_j: f64::from_bits(slot[1].load(Ordering::Relaxed)) }
        }));
        if count > INLINE {
            into.append(&mut self.more.lock().unwrap_or_else(PoisonError::into_inner));
        }
    }
}

/// What a thread hands the one that finishes alone: its field and the cells in its ring.
type Handover = (Part, Vec<u32>);

impl Shared {
    /// Thread `me` has emptied `round` buckets (or, with `u64::MAX`, handed its work over).
    fn arrive(&self, me: usize, round: u64) {
        self.of[me].done.store(round, Ordering::SeqCst);
        // A waiter counts itself before it checks, and this checks after the store: either it
        // sees the store or this sees it (sequentially consistent), so no wake-up is lost.
        if self.sleepers.load(Ordering::SeqCst) > 0 {
            let _guard = self.sleep.lock().unwrap_or_else(PoisonError::into_inner);
            self.wake.notify_all();
        }
    }

    /// Until thread `t` has emptied `round` buckets: a short spin (a bucket is a few
    /// microseconds of work), then asleep, so that a thread whose partner lost its core (a
    /// loaded machine) waits without taking the core from it.
    fn wait_for(&self, t: usize, round: u64) {
        for _ in 0..SPINS {
            if self.of[t].done.load(Ordering::Acquire) >= round {
                return;
            }
            std::hint::spin_loop();
        }
        let mut guard = self.sleep.lock().unwrap_or_else(PoisonError::into_inner);
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        while self.of[t].done.load(Ordering::SeqCst) < round {
            guard = self.wake.wait_timeout(guard, Duration::from_millis(1)).unwrap_or_else(PoisonError::into_inner).0;
        }
        self.sleepers.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Spins before a waiting thread sleeps (a few microseconds, about a bucket's work).
const SPINS: u32 = 500;

/// Buckets over which a thread averages its waiting and working time (each [`BLOCK`] of buckets
/// weighs `BLOCK / WINDOW` in the running averages), and after which it may ask to finish alone.
const WINDOW: u64 = 64;

/// Buckets between two readings of the clock (outside waits) for [`tired`]'s averages.
const BLOCK: u64 = 16;

/// A wait counts at most this long in the averages (a partner preempted once for a few
/// milliseconds is not a loaded machine).
const WAIT_CAP_S: f64 = 100e-6;

/// A thread asks that one thread finish alone when, over the last [`WINDOW`] buckets or so, it
/// waited more than 15 µs a bucket (a bucket is a few microseconds of work, and on two idle
/// cores a thread waits about one) and more than twice as long as it worked: its partners are
/// not getting their cores (a loaded machine), where lock-step buckets cost a context switch
/// each. (A thread with nothing to expand while the buckets' ring lies in other stripes waits
/// only as long as they work, well under that.)
fn tired(round: u64, (waited, worked): (f64, f64)) -> bool {
    round >= WINDOW && waited > 15e-6 && waited > 2.0 * worked
}

/// One thread's field over the whole padded map, on huge pages: the costs (expanded ones
/// negated) and links of the cells of its own rows. The other rows are never written and hold
/// whatever the memory held: an expansion next to them reads them with its other neighbours
/// but drops what it computes there (a move into them is a message).
pub(crate) struct Part {
    pub(crate) cost_j: Pages<f64>,
    pub(crate) link: Pages<Link>,
}

/// The field of [`cost_to_go`]: each padded row in the part of the thread that owned it (or
/// all in one part, where one thread finished alone).
pub(crate) struct Striped {
    parts: Vec<Part>,
    owner: Vec<usize>,
    stride: usize,
}

impl Striped {
    /// Padded row `y`'s costs and links.
    pub(crate) fn row(&self, y: usize) -> (&[f64], &[Link]) {
        let part = if self.parts.len() == 1 { &self.parts[0] } else { &self.parts[self.owner[y]] };
        let r = y * self.stride..(y + 1) * self.stride;
        (&part.cost_j[r.clone()], &part.link[r])
    }
}

/// The reverse Dijkstra from padded `goal` over the whole of `graph` (flat, with the buckets
/// `ring`), on `threads >= 1` threads over stripes of `stripe` rows: the padded field's costs
/// and links (`NO_LINK` where the goal is not reached, and at the goal). `alone_at`: the bucket
/// count at which a given thread takes over all the work (for the tests; otherwise the one that
/// waited most does when the threads wait more than they work, [`tired`]).
pub(crate) fn cost_to_go(
    graph: &GridGraph,
    goal: usize,
    ring: Ring,
    (threads, stripe): (usize, usize),
    alone_at: Option<(u64, usize)>,
) -> Striped {
    let threads = threads.clamp(1, MAX_THREADS);
    let shared = Shared {
        of: (0..threads).map(|_| Published::new()).collect(),
        outbox: (0..threads).map(|_| (0..threads).map(|_| [Outbox::new(), Outbox::new()]).collect()).collect(),
        handover: (0..threads).map(|_| Mutex::new(None)).collect(),
        failed: AtomicBool::new(false),
        sleepers: AtomicUsize::new(0),
        sleep: Mutex::new(()),
        wake: Condvar::new(),
    };
    let (stride, height) = (graph.stride(), graph.height());
    // The owner of each padded row (the padding rows are never entered: their costs are `inf`).
    let owner: Vec<usize> = (0..height + 2).map(|y| (y.saturating_sub(1) / stripe.max(1)) % threads).collect();
    let job = Job {
        shared: &shared,
        costs: graph.padded_costs(),
        owner: &owner,
        stride,
        goal,
        ring,
        threads,
        cell_size_m: graph.cell_size_m(),
        alone_at,
    };
    let parts: Vec<Part> = if threads == 1 {
        job.run(0).into_iter().collect()
    } else {
        std::thread::scope(|scope| {
            let others: Vec<_> = (1..threads).map(|t| scope.spawn(move || job.run(t))).collect();
            let first = job.run(0);
            // The others' parts follow thread 0's (only one part is left where one thread
            // finished alone); a thread's panic is passed on, not its part.
            let rest: Vec<Option<Part>> =
                others.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect();
            first.into_iter().chain(rest.into_iter().flatten()).collect()
        })
    };
    Striped { parts, owner, stride }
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

/// Marks its thread failed and arrived for good if it is dropped in a panic.
struct OnPanic<'a> {
    shared: &'a Shared,
    me: usize,
}

impl Drop for OnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.shared.failed.store(true, Ordering::SeqCst);
            self.shared.arrive(self.me, u64::MAX);
        }
    }
}

/// One thread's part of [`cost_to_go`].
#[derive(Clone, Copy)]
struct Job<'a> {
    shared: &'a Shared,
    costs: &'a [f64],
    owner: &'a [usize],
    stride: usize,
    goal: usize,
    ring: Ring,
    threads: usize,
    cell_size_m: f64,
    alone_at: Option<(u64, usize)>,
}

impl Job<'_> {
    /// Thread `me`'s loop: take in the messages of the last bucket, empty this bucket, send,
    /// wait for the others, move to the next non-empty bucket. Its part of the field, or `None`
    /// where it handed it to the thread that finished alone.
    fn run(self, me: usize) -> Option<Part> {
        let Shared { of, outbox, handover, failed, .. } = self.shared;
        // Should this thread panic (a bug), the others stop waiting for it and stop.
        let _on_panic = OnPanic { shared: self.shared, me };
        let costs = self.costs;
        let n = costs.len();
        let (stride, mask) = (self.stride, self.ring.mask);
        // Only this thread's rows are ever used (moves into the others' are messages; a thread
        // that finishes alone copies theirs in first): only they start unreached.
        let mut part = Part { cost_j: Pages::scratch(n), link: Pages::scratch(n) };
        let (cost_j, link) = (&mut part.cost_j[..], &mut part.link[..]);
        for y in (0..self.owner.len()).filter(|&y| self.owner[y] == me) {
            cost_j[y * stride..(y + 1) * stride].fill(f64::INFINITY);
            link[y * stride..(y + 1) * stride].fill(NO_LINK);
        }
        #[allow(clippy::cast_possible_truncation, reason = "masked to the ring length")]
        let slot = |k: u64| (k & mask) as usize;
        // A cost's bucket: the nearest whole number of widths, as the bits of its sum with 2^52
        // (where a sum is rounded to a whole number) less 2^52's; costs are >= 0 and < 10^11
        // widths. A bucket is one width wide whether its edges are at whole or half widths, and
        // the cells of the lowest one are final either way (frontier.rs).
        let inv_width = self.ring.inv_width;
        let bucket = |cost_j: f64| (cost_j * inv_width + ROUNDER).to_bits() - ROUNDER.to_bits();
        // The bucket a cost enters while bucket `k` is emptied (its own, or `k` if that is
        // lower), within the ring's reach of `k`.
        let at = |cost_j: f64, k: u64| {
            let b = bucket(cost_j).max(k);
            debug_assert!(b - k <= mask, "bucket {b} beyond the ring from {k}");
            b
        };
        let mut ring: Vec<Vec<u32>> = vec![Vec::new(); slot(u64::MAX) + 1];
        let mut sent: Vec<Vec<Message>> = vec![Vec::new(); self.threads];
        let mut inbox: Vec<Message> = Vec::new();
        let mut handed: Vec<u32> = Vec::new();
        #[allow(clippy::cast_precision_loss, reason = "padded indices < 2^32")]
        let inv_stride = 1.0 / stride as f64;
        let row_of = |u: usize| row_of(u, inv_stride);
        // The moves from an expanded cell: where they land in its 3×3 window (from its
        // north-west neighbour; one bounds check per array and expansion) and how long they are.
        let window = Window::new(stride, self.cell_size_m);
        let (span, centre) = (window.span, window.centre);
        // A move offering a cell owned here (its cost and link `cost`, `link`) the cost `g`
        // with direction `l`: the rule of the module documentation. Whether the cell must enter
        // a bucket.
        let offer = |cost: &mut f64, link: &mut Link, g: f64, l: Link| -> bool {
            if g < cost.abs() {
                (*cost, *link) = (g, l);
                true
            } else {
                if g.to_bits() == cost.abs().to_bits() {
                    break_tie(g, l, link);
                }
                false
            }
        };
        // By padded row: the moves from it that go into rows owned by other threads.
        let rows = self.owner.len();
        let mut abroad: Vec<u32> = (0..rows)
            .map(|y| {
                let foreign = |r: usize| r < rows && self.owner[r] != me;
                (if y > 0 && foreign(y - 1) { NORTHWARD } else { 0 }) | (if foreign(y + 1) { SOUTHWARD } else { 0 })
            })
            .collect();
        let mut k = 0u64;
        if self.owner[row_of(self.goal)] == me {
            cost_j[self.goal] = 0.0;
            #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
            ring[0].push(self.goal as u32);
        }
        let mut round = 0u64;
        // Whether this thread works alone (every row is its own).
        let mut solo = false;
        // Running averages over about `WINDOW` buckets of the seconds a bucket this thread waited
        // (each wait capped at `WAIT_CAP_S`) and worked, updated every `BLOCK` buckets (the
        // clock is read there and around waits, not at every bucket): the block's start and the
        // seconds waited in it.
        let mut load = (0.0f64, 0.0f64);
        #[allow(clippy::cast_precision_loss, reason = "small constants")]
        let (decay, per_round) = (BLOCK as f64 / WINDOW as f64, 1.0 / BLOCK as f64);
        let (mut block, mut waited) = (Instant::now(), 0.0f64);
        loop {
            let parity = usize::from(round % 2 == 1);
            // The messages the others sent while emptying the last bucket.
            if round > 0 && !solo {
                for from in (0..self.threads).filter(|&t| t != me) {
                    let count = of[from].sent[me][1 - parity].load(Ordering::Relaxed);
                    outbox[from][me][1 - parity].take(count, &mut inbox);
                    for m in inbox.drain(..) {
                        let v = m.cell as usize;
                        if offer(&mut cost_j[v], &mut link[v], m.cost_j, m.link) {
                            ring[slot(at(m.cost_j, k))].push(m.cell);
                        }
                    }
                }
            }
            let mut least_sent = u64::MAX;
            let here = slot(k);
            while let Some(u) = ring[here].pop() {
                let u = u as usize;
                // Every cell ever pushed is inside the grid, so its 3×3 block is inside the padding.
                let base = u - centre;
                let (cw, gw, lw) =
                    (&costs[base..base + span], &mut cost_j[base..base + span], &mut link[base..base + span]);
                let g_u = gw[centre];
                if g_u.is_sign_negative() {
                    continue; // expanded at this cost already
                }
                gw[centre] = -g_u;
                let c_u = cw[centre];
                let o = offers::<true>(&window, cw, gw, g_u, |d, c_v| flat_move_energy_j(c_v, c_u, window.length_m[d]));
                // Every open move into a row owned elsewhere is a message (this part's costs
                // there are not kept).
                let abroad = abroad[row_of(u)];
                for d in each(o.lower & !abroad) {
                    let off = window.at[d];
                    (gw[off], lw[off]) = (o.cost_j[d], BACK[d]);
                    #[allow(
                        clippy::cast_possible_truncation,
                        reason = "GridGraph::new checks the padded size < u32::MAX"
                    )]
                    ring[slot(at(o.cost_j[d], k))].push((base + off) as u32);
                }
                for d in each(o.open & abroad) {
                    let (v, g) = (base + window.at[d], o.cost_j[d]);
                    least_sent = least_sent.min(at(g, k));
                    #[allow(
                        clippy::cast_possible_truncation,
                        reason = "GridGraph::new checks the padded size < u32::MAX"
                    )]
                    sent[self.owner[row_of(v)]].push(Message { cell: v as u32, link: BACK[d], cost_j: g });
                }
                // Exact ties (rare with real-valued costs): the smaller direction.
                for d in each(o.same & !abroad) {
                    break_tie(o.cost_j[d], BACK[d], &mut lw[window.at[d]]);
                }
            }
            // The next non-empty bucket of this ring (stale entries included: they cost one
            // empty round at most), or of the messages sent.
            let mine = (1..=mask).map(|d| k + d).find(|&b| !ring[slot(b)].is_empty()).unwrap_or(u64::MAX);
            round += 1;
            if solo {
                k = mine;
                if k == u64::MAX {
                    return Some(part);
                }
                continue;
            }
            for (to_thread, msgs) in sent.iter_mut().enumerate().filter(|&(t, _)| t != me) {
                of[me].sent[to_thread][parity].store(msgs.len(), Ordering::Relaxed);
                outbox[me][to_thread][parity].fill(msgs);
            }
            of[me].next[parity].store(mine.min(least_sent), Ordering::Relaxed);
            let tired = tired(round, load) || self.alone_at.is_some_and(|(r, _)| r == round);
            of[me].alone[parity].store(tired, Ordering::Relaxed);
            of[me].waits[parity].store(load.0.to_bits(), Ordering::Relaxed);
            self.shared.arrive(me, round);
            let others = |t: &usize| *t != me;
            if !(0..self.threads).filter(others).all(|t| of[t].done.load(Ordering::Acquire) >= round) {
                let idle = Instant::now();
                for t in (0..self.threads).filter(others) {
                    self.shared.wait_for(t, round);
                }
                waited += idle.elapsed().as_secs_f64().min(WAIT_CAP_S);
            }
            if failed.load(Ordering::SeqCst) {
                return None;
            }
            if round.is_multiple_of(BLOCK) {
                let now = Instant::now();
                let (w, x) = load;
                let worked = ((now - block).as_secs_f64() - waited).max(0.0);
                load = (w + (waited * per_round - w) * decay, x + (worked * per_round - x) * decay);
                (block, waited) = (now, 0.0);
            }
            k = (0..self.threads).map(|t| of[t].next[parity].load(Ordering::Relaxed)).min().unwrap_or(u64::MAX);
            if k == u64::MAX {
                return Some(part);
            }
            if (0..self.threads).any(|t| of[t].alone[parity].load(Ordering::Relaxed)) {
                // One thread finishes alone: the one that waited most (its partners were the
                // ones without a core to themselves; every thread computes the same from what
                // they all published). The others hand it their fields and the cells in their
                // rings, and stop; it copies their rows into its field, takes in every message
                // of this bucket (whoever it was for) and the cells handed over.
                let waited = |t: usize| f64::from_bits(of[t].waits[parity].load(Ordering::Relaxed));
                let chief = match self.alone_at {
                    Some((r, chief)) if r == round => chief % self.threads,
                    _ => (1..self.threads).fold(0, |c, t| if waited(t) > waited(c) { t } else { c }),
                };
                if me != chief {
                    let cells = ring.iter_mut().flat_map(|b| b.drain(..)).collect();
                    *handover[me].lock().unwrap_or_else(PoisonError::into_inner) = Some((part, cells));
                    self.shared.arrive(me, u64::MAX);
                    return None;
                }
                solo = true;
                abroad.fill(0);
                for (t, theirs) in handover.iter().enumerate().filter(|&(t, _)| t != me) {
                    self.shared.wait_for(t, u64::MAX);
                    let Some((theirs, cells)) = theirs.lock().unwrap_or_else(PoisonError::into_inner).take() else {
                        continue;
                    };
                    for y in (0..self.owner.len()).filter(|&y| self.owner[y] == t) {
                        let r = y * stride..(y + 1) * stride;
                        cost_j[r.clone()].copy_from_slice(&theirs.cost_j[r.clone()]);
                        link[r.clone()].copy_from_slice(&theirs.link[r]);
                    }
                    handed.extend(cells);
                }
                for (from, boxes) in outbox.iter().enumerate() {
                    for (to_thread, slots) in boxes.iter().enumerate().filter(|&(t, _)| t != from) {
                        slots[parity].take(of[from].sent[to_thread][parity].load(Ordering::Relaxed), &mut inbox);
                    }
                }
                for m in inbox.drain(..) {
                    let v = m.cell as usize;
                    if offer(&mut cost_j[v], &mut link[v], m.cost_j, m.link) {
                        ring[slot(at(m.cost_j, k))].push(m.cell);
                    }
                }
                for c in handed.drain(..) {
                    let cost = cost_j[c as usize];
                    if !cost.is_sign_negative() {
                        ring[slot(at(cost, k))].push(c);
                    }
                }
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

    /// The widening rule: about the 10th percentile over the least cost where costs spread
    /// widely, 1 where they do not (a bucket as wide as the cheapest move already holds a tenth
    /// of them).
    #[test]
    fn buckets_widen_only_where_the_cheapest_moves_are_rare() {
        let graph = |energy: EnergyGrid| GridGraph::new(&energy, 0.5).unwrap();
        let spread = graph(EnergyGrid::random_uniform(300, 200, 1.0, 100.0, 7).unwrap());
        assert!((9..=11).contains(&widening(&spread)), "{}", widening(&spread));
        let narrow = graph(EnergyGrid::random_uniform(300, 200, 40.0, 60.0, 7).unwrap());
        assert_eq!(widening(&narrow), 1);
        let uniform = graph(EnergyGrid::new(Grid::from_vec(50, 40, vec![3.0; 2000]).unwrap()).unwrap());
        assert_eq!(widening(&uniform), 1);
        let huge = graph(EnergyGrid::random_uniform(100, 100, 0.01, 1000.0, 7).unwrap());
        assert_eq!(widening(&huge), 16, "at most 16");
        let walls =
            graph(EnergyGrid::new(Grid::from_vec(3, 1, vec![f64::INFINITY, 2.0, f64::INFINITY]).unwrap()).unwrap());
        assert_eq!(widening(&walls), 1);
    }

    /// A widened ring reaches as far as the narrow one (the kernel's debug assertion checks
    /// every push against it), and a widening of 1 leaves it as it was.
    #[test]
    fn widened_rings_reach_a_move_ahead() {
        for len in [4u64, 8, 256, 1 << 17] {
            let ring = Ring { inv_width: 0.25, mask: len - 1 };
            assert_eq!(ring.widened(1).mask, ring.mask);
            for factor in [2, 3, 10, 16, 1000] {
                let wide = ring.widened(factor);
                assert!((wide.mask + 1).is_power_of_two());
                assert!(wide.mask > (len - 2).div_ceil(u64::from(factor)), "{len} {factor}");
                assert!(wide.inv_width.to_bits() == (0.25 / f64::from(factor)).to_bits());
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Any number of threads, any stripe height, one thread taking over alone at any bucket
        /// or not: the serial search's field bit for bit, links included, on maps with walls
        /// and with exact ties everywhere (costs from a few values) or nowhere.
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
            alone_at in proptest::option::of((1u64..40, 0usize..3)),
            wide in prop_oneof![Just(1u32), 2u32..5, Just(16), Just(1000)],
        ) {
            let g = GridGraph::new(&EnergyGrid::new(Grid::from_vec(w, h, costs).unwrap()).unwrap(), 0.7).unwrap();
            let goal = g.padded(goal);
            prop_assume!(g.padded_costs()[goal].is_finite());
            let ring = crate::search::flat_buckets(&g).unwrap().ring().widened(wide);
            let striped = cost_to_go(&g, goal, ring, (threads, stripe), alone_at);
            let (want_costs, want_links) = serial(&g, goal);
            let bits = |v: &[f64]| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
            let stride = g.stride();
            for y in 0..h + 2 {
                let (costs, links) = striped.row(y);
                let r = y * stride..(y + 1) * stride;
                prop_assert_eq!(bits(costs), bits(&want_costs[r.clone()]), "row {}", y);
                prop_assert_eq!(links, &want_links[r], "row {}", y);
            }
        }
    }
}
