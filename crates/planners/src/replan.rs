//! Replanning to one goal on a map that changes a little between plans: the same path as
//! [`dijkstra`](crate::dijkstra), bit for bit, from far fewer expanded cells.
//!
//! The online loop plans from the robot's cell to a fixed goal every few metres, on a cost map
//! that the newest measurements have changed slightly. [`Replanner`] keeps a *reference*: the
//! cost-to-go field `D_ref` to the goal on some earlier map `c_ref` (by row sweeps, or one reverse
//! Dijkstra run as far as the plans need, below). On the current map `c`, every path `P` from `v`
//! to the goal costs at least
//!
//! - `ρ · D_ref(v)`, with `ρ = min c/c_ref` over the cells (a move's energy is linear in its two
//!   cells' costs, so every move costs at least `ρ` times its reference energy), and
//! - `D_ref(v) − B`, with `B = √2·s · Σ max(0, c_ref − c)` (a simple path enters each cell at
//!   most once, and each cell's decrease enters at most two of its moves, each by half of at
//!   most the diagonal length),
//!
//! so `LB(v) = max` of the two is a lower bound on the cost-to-go `D(v)`, valid as long as no
//! cell impassable on `c_ref` has become passable. An upper bound `U ≥ C*` (the optimal cost
//! from the start) is the cheaper of two legal paths priced on the current map: the caller's
//! hint (the rest of the previous plan) and the reference field's own path.
//!
//! The forward Dijkstra then runs as usual, except that a cell reached at cost `g` with `g +
//! LB(v) > U` (times `1 + 10⁻⁶`, far above the rounding of any sum of `f64` energies) never
//! enters the frontier. No cell on an optimal path is dropped (`g* + D = C* ≤ U`), and nor is any
//! cell the search's tie-breaking consults: which of several equal-cost predecessors becomes a
//! cell's link depends on the order in which they are expanded, and that order is the same:
//!
//! - with the Dinitz/Dial buckets (the default for flat maps), a bucket receives no pushes while
//!   it is emptied (every move costs more than a bucket's width), so it pops in the reverse order
//!   of the pushes that gave its cells their final cost, each made while expanding the cell's
//!   link: the order among the cells on optimal paths is decided by the order of their links,
//!   which are on optimal paths too — by induction, unchanged when other cells are dropped;
//! - with the binary heap (where the search applies the same pruning hook) ties are broken by
//!   cell index, whatever else the heap holds.
//!
//! The radix heap's order among equal keys depends on the other keys it has held, so where it
//! is the frontier (gravity, zero or extreme cost ratios), nothing is dropped (the search still
//! reuses its buffers). The tests compare every plan with [`dijkstra`](crate::dijkstra): same cells,
//! same cost bits, on maps full of exact ties.
//!
//! The reference is computed by Gauss–Seidel sweeps over the rows (`sweep.rs`: the whole
//! field, the same bits as the reverse Dijkstra; on the study's 1000² planning maps they relax
//! about two maps' worth of cells at about 5 ns a cell, where the reverse Dijkstra takes about
//! 75 ns a cell it expands). Where they have not converged after four maps' worth (costs that
//! vary wildly from cell to cell, whose optimal paths wander north and south), this replanner
//! gives them up and runs the reverse Dijkstra from then on, stopped once every cell whose cost-to-go is below
//! 1.25 times the start's is settled; the cells it did not settle get that level as their
//! (lower-bound) cost-to-go. The reference's path, for the upper bound, follows its field
//! downhill. It is kept in `f32` (8 bytes a cell), its costs rounded up and its cost-to-go
//! rounded down, so that `ρ` and `D_ref` only shrink and `B` only grows: every bound stays a
//! bound. It is computed on the first plan, whenever a cell has become passable, and by the
//! ski-rental rule: once the plans since the last reference have together expanded as many
//! cells as computing it did (a swept cell counted as an eighth of an expanded one), the next
//! plan starts with a fresh one (docs/scale.md, changes 5 and 23).

use terrawatt_terrain::Cell;

use crate::pages::Pages;
use crate::search::{Field, FrontierKind, Path, check_endpoint, forward_path, prunable, run_into};
use crate::{Endpoint, GridGraph, PlanError, sweep};

/// Relative slack of the pruning test: far above the rounding of a sum of `f64` energies along
/// any path (`≤ cells · 2⁻⁵³ ≈ 2·10⁻⁹` on 16 M cells), far below any energy difference that
/// matters.
const SLACK: f64 = 1e-6;

/// The reference settles every cell whose cost-to-go is below this factor times the start's
/// (the robot mostly approaches the goal, and the cells beyond cannot be on its path).
const REACH: f64 = 1.25;

/// Cells relaxed by the sweeps in the time a plan's search expands one cell (measured on the
/// 1000² study episode; docs/benchmarks.md). The ski rental prices a swept reference with it.
const SWEEP_CELLS_PER_EXPANSION: usize = 8;

/// The sweeps give up after relaxing this many maps' worth of cells (they need about two on a
/// planning map from a GP's mean, and hundreds on random costs), and the replanner computes its
/// references by the reverse Dijkstra from then on.
const SWEEP_BUDGET_MAPS: usize = 4;

/// Plans to one goal, again and again, on changing maps (see the module documentation):
/// every [`Replanner::plan`] returns exactly what [`dijkstra`](crate::dijkstra) would.
///
/// ```
/// use terrawatt_planners::ndarray::Array2;
/// use terrawatt_planners::{Cell, GridGraph, Replanner, dijkstra};
///
/// let (start, goal) = (Cell::new(0, 0), Cell::new(59, 39));
/// let mut replanner = Replanner::new(goal);
/// let mut costs = Array2::from_elem((40, 60), 10.0);
/// let mut hint = Vec::new();
/// for step in 0..5 {
///     costs[[20, 10 + 5 * step]] = 3.0; // the map changes a little between plans
///     let graph = GridGraph::from_array(costs.view(), 0.5)?;
///     let plan = replanner.plan(&graph, start, &hint)?;
///     assert_eq!(plan, dijkstra(&graph, start, goal)?);
///     hint = plan.cells;
/// }
/// assert_eq!(replanner.stats().plans, 5);
/// # Ok::<(), terrawatt_planners::PlanError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Replanner {
    goal: Cell,
    reference: Option<Reference>,
    /// The forward search's state, reused from plan to plan.
    field: Field,
    /// The bounds per chunk of the graph, against the current reference.
    chunks: ChunkBounds,
    refresh: bool,
    since: usize,
    /// The sweeps gave up on an earlier map: references by the reverse Dijkstra from now on.
    sweeps_fail: bool,
    stats: ReplanStats,
}

/// What the replanner has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReplanStats {
    /// Plans made.
    pub plans: usize,
    /// Reference fields computed (swept, or by a partial reverse Dijkstra).
    pub references: usize,
    /// Cells expanded by the references' reverse Dijkstras, summed (none where the sweeps
    /// computed them).
    pub reference_expanded: usize,
    /// Cells relaxed by the references' sweeps from a neighbour row, summed (about two per
    /// cell of the map for a reference on a planning map made from a GP's mean), those of
    /// sweeps that gave up included.
    pub reference_swept: usize,
    /// Cells expanded by the plans' forward searches, summed.
    pub expanded: usize,
    /// Plans whose search dropped cells by the bounds (the others ran on the radix heap or
    /// without a reference, and expanded what Dijkstra does).
    pub pruned: usize,
}

/// The full cost-to-go to the goal on an earlier map, in padded storage.
#[derive(Debug, Clone)]
struct Reference {
    width: usize,
    height: usize,
    cell_size_m: f64,
    goal: usize,
    /// What computing it took (what a fresh one costs).
    work: Work,
    /// The reference map's costs, each rounded up to the next `f32` (4 bytes a cell, and a
    /// ratio `c/r` or decrease `r − c` computed from them bounds the true one from the safe
    /// side).
    costs: Pages<f32>,
    /// The cost-to-go to the goal on it, each rounded down to the next `f32` (a lower bound
    /// of a lower bound).
    to_goal_j: Pages<f32>,
}

/// `x >= 0` rounded up to an `f32` (`inf` stays `inf`): rounded to the nearest, then one step
/// up where that fell below (the next `f32` up from a non-negative one is the next bit
/// pattern), without a branch (a branch here made the reference's conversion measurably slower).
#[inline]
fn f32_up(x: f64) -> f32 {
    #[allow(clippy::cast_possible_truncation, reason = "rounded, then corrected upwards")]
    let f = x as f32;
    f32::from_bits(f.to_bits() + u32::from(f64::from(f) < x))
}

/// `x >= 0` rounded down to an `f32` (`inf` stays `inf`, a finite `x` beyond `f32`'s range
/// becomes its largest), as [`f32_up`] does it.
#[inline]
fn f32_down(x: f64) -> f32 {
    #[allow(clippy::cast_possible_truncation, reason = "rounded, then corrected downwards")]
    let f = x as f32;
    f32::from_bits(f.to_bits() - u32::from(f64::from(f) > x))
}

/// `ρ`, the decrease and whether a cell opened, per chunk of the graph (64 cells of a row,
/// `GridGraph::chunk`) against the current reference, kept from plan to plan: a graph rewritten in
/// place ([`GridGraph::rewrite_runs`]) says which chunks changed since, and only those are
/// passed over again.
#[derive(Debug, Clone, Default)]
struct ChunkBounds {
    /// The graph (identity, version) they are of; `None`: none yet for this reference.
    of: Option<(u64, u64)>,
    rho: Vec<f64>,
    decrease: Vec<f64>,
    opened: Vec<bool>,
}

impl ChunkBounds {
    /// Room for `chunks` chunks, each of which the caller then computes.
    fn resize(&mut self, chunks: usize) {
        self.rho.resize(chunks, 1.0);
        self.decrease.resize(chunks, 0.0);
        self.opened.resize(chunks, false);
    }

    /// Chunk `k`'s bounds from its costs and its reference costs.
    fn set(&mut self, k: usize, costs: &[f64], reference: &[f32]) {
        (self.rho[k], self.decrease[k], self.opened[k]) = chunk_bounds(costs, reference);
    }
}

/// The bounds of the module documentation on the current map.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    rho: f64,
    decrease_j: f64,
}

impl Bounds {
    /// The lower bound on the current cost-to-go from a cell whose reference cost-to-go is
    /// `to_goal_j`.
    #[inline]
    fn lower_bound_j(self, to_goal_j: f64) -> f64 {
        let d = to_goal_j;
        if d == f64::INFINITY {
            return d;
        }
        (self.rho * d).max(d - self.decrease_j) * (1.0 - SLACK)
    }
}

impl Reference {
    /// The cost-to-go to `goal` on `graph`: by sweeps (`sweep.rs`: the whole field, the same bits
    /// as the reverse Dijkstra) unless `*sweeps_fail`; where they do not converge within
    /// [`SWEEP_BUDGET_MAPS`] maps' worth of cells, they set `*sweeps_fail` and the reverse
    /// Dijkstra runs instead, until every cell whose cost-to-go is below `REACH` times the
    /// start's is settled. Every other cell then gets that level as its (lower-bound)
    /// cost-to-go: a Dijkstra settles cells in order of cost, so those it did not settle cost at
    /// least that much. Both run in the plans' own `field` (fresh or reset), which is left as it
    /// was found: nothing reached. `old`, if given, lends its buffers (no second reference is
    /// ever held, and no fresh pages are touched).
    fn compute(
        graph: &GridGraph,
        (goal, start): (usize, usize),
        old: Option<Self>,
        field: &mut Field,
        sweeps_fail: &mut bool,
        chunks: &mut ChunkBounds,
    ) -> Self {
        let n = graph.padded_costs().len();
        let budget = SWEEP_BUDGET_MAPS * graph.cell_count();
        let swept = (!*sweeps_fail).then(|| sweep::cost_to_go(graph, goal, &mut field.cost_j, budget));
        let (work, level_j) = match swept {
            Some(Ok(done)) => (Work { swept: done.cells, expanded: 0 }, None),
            Some(Err(cells)) => {
                *sweeps_fail = true;
                field.cost_j.fill(f64::INFINITY);
                let (expanded, level_j) = partial_reverse_dijkstra(graph, (goal, start), field);
                (Work { swept: cells, expanded }, Some(level_j))
            }
            None => {
                let (expanded, level_j) = partial_reverse_dijkstra(graph, (goal, start), field);
                (Work { swept: 0, expanded }, Some(level_j))
            }
        };
        let (mut costs, mut to_goal_j) = match old {
            Some(old) if old.costs.len() == n => (old.costs, old.to_goal_j),
            _ => (Pages::scratch(n), Pages::scratch(n)),
        };
        // Every element written: the costs rounded up, the cost-to-go rounded down, so that
        // every bound computed from them errs on the safe side.
        reference_costs(graph, &mut costs, chunks);
        match level_j {
            // The sweeps' field back to "nothing reached" in the same pass (they set no links).
            None => {
                for (out, d) in to_goal_j.iter_mut().zip(field.cost_j.iter_mut()) {
                    *out = f32_down(*d);
                    *d = f64::INFINITY;
                }
            }
            // The Dijkstra's settled costs are negated (search.rs): back to their values; the
            // others get the level (or stay `inf` if the start was never reached).
            Some(level_j) => {
                for (out, &d) in to_goal_j.iter_mut().zip(field.cost_j.iter()) {
                    *out = f32_down(if d.is_sign_negative() {
                        -d
                    } else if level_j.is_finite() {
                        level_j
                    } else {
                        d
                    });
                }
                field.clear();
            }
        }
        Self {
            width: graph.width(),
            height: graph.height(),
            cell_size_m: graph.cell_size_m(),
            goal,
            work,
            costs,
            to_goal_j,
        }
    }

    fn fits(&self, graph: &GridGraph) -> bool {
        (self.width, self.height) == (graph.width(), graph.height())
            && self.cell_size_m.to_bits() == graph.cell_size_m().to_bits()
            && !graph.has_gravity()
    }

    /// `ρ` and `B` on `graph`'s costs, or `None` if a cell impassable on the reference map is
    /// passable now (the reference's field no longer bounds anything there), from the bounds
    /// per chunk in `chunks`: computed afresh for a graph they are not of, else only where the
    /// graph was rewritten since. A minimum is exact in any order; the sum of the chunks'
    /// decreases rounds differently from one sum over the map, far below [`SLACK`].
    fn bounds(&self, graph: &GridGraph, chunks: &mut ChunkBounds) -> Option<Bounds> {
        let (id, version, changes) = graph.history();
        let since = match chunks.of {
            Some((of, seen)) if of == id && chunks.rho.len() == changes.len() => Some(seen),
            // Every chunk is computed below: only the lengths matter.
            _ => {
                chunks.resize(changes.len());
                None
            }
        };
        let (costs, reference) = (graph.padded_costs(), &self.costs[..]);
        for (k, chunk) in changes.iter().enumerate() {
            if since.is_some_and(|seen| chunk.changed <= seen) {
                continue;
            }
            let (_, span) = graph.chunk(k);
            chunks.set(k, &costs[span.clone()], &reference[span]);
        }
        chunks.of = Some((id, version));
        let rho = chunks.rho.iter().copied().fold(1.0, f64::min);
        let decrease: f64 = chunks.decrease.iter().sum();
        let opened = chunks.opened.iter().any(|&o| o);
        (!opened).then_some(Bounds { rho, decrease_j: decrease * graph.cell_size_m() * std::f64::consts::SQRT_2 })
    }

    /// A path from padded `from` to the goal on the reference map, as padded indices: down the
    /// reference's cost-to-go, each move to the neighbour (legal on the reference map) that
    /// minimises its cost-to-go plus the move, among those whose cost-to-go is lower. Near
    /// optimal on the reference map (its costs and cost-to-go are rounded to `f32`); `None`
    /// where it finds no lower neighbour before the goal (a cell the reverse Dijkstra did not
    /// settle has a level, not a cost-to-go). Only an upper bound is made of it.
    fn path(&self, from: usize) -> Option<Vec<usize>> {
        let (d, c, stride) = (&self.to_goal_j[..], &self.costs[..], self.width + 2);
        if !d.get(from)?.is_finite() {
            return None;
        }
        let (straight_m, diagonal_m) = (self.cell_size_m, self.cell_size_m * std::f64::consts::SQRT_2);
        let mut out = vec![from];
        let mut i = from;
        while i != self.goal {
            let here = f64::from(d[i]);
            let mut best: Option<(f64, usize)> = None;
            // Every cell on the path is inside the grid, so its neighbours are inside the padding.
            let w = stride.cast_signed();
            for (dy, dx) in [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)] {
                let j = i.wrapping_add_signed(dy * w + dx);
                let diagonal = dy != 0 && dx != 0;
                // No corner cutting: both cells sharing a diagonal's corner passable.
                let open = !diagonal
                    || (c[i.wrapping_add_signed(dx)].is_finite() && c[i.wrapping_add_signed(dy * w)].is_finite());
                let (d_j, c_j) = (f64::from(d[j]), f64::from(c[j]));
                if !(open && c_j.is_finite() && d_j < here) {
                    continue;
                }
                let length_m = if diagonal { diagonal_m } else { straight_m };
                let via = d_j + terrawatt_energy::flat_move_energy_j(f64::from(c[i]), c_j, length_m);
                if best.is_none_or(|(b, _)| via < b) {
                    best = Some((via, j));
                }
            }
            i = best?.1;
            out.push(i);
        }
        Some(out)
    }
}

/// The reverse Dijkstra from `goal` into `field` (fresh), run until every cell whose cost-to-go
/// is below `REACH` times `start`'s is settled: the cells expanded, and that level (`inf` if
/// `start` was never reached).
fn partial_reverse_dijkstra(graph: &GridGraph, (goal, start): (usize, usize), field: &mut Field) -> (usize, f64) {
    // The buckets pop cells in order of cost up to one bucket's width, which is below the
    // smallest move's energy: once a cell costing more than the level plus that energy is
    // settled, every unsettled cell costs more than the level.
    let width_j = graph.min_cost_j_per_m() * graph.cell_size_m();
    let mut level_j = f64::INFINITY;
    let stop = |u: usize, g: f64| {
        if u == start {
            level_j = g * REACH;
        }
        g > level_j + width_j
    };
    let expanded = run_into::<true, false, false>(graph, goal, None, FrontierKind::Auto, |_, _| true, stop, field);
    (expanded, level_j)
}

/// What computing a reference cost, in cells.
#[derive(Debug, Clone, Copy)]
struct Work {
    /// Cells the sweeps relaxed (all of the reference's, or those before they gave up).
    swept: usize,
    /// Cells the reverse Dijkstra expanded (none where the sweeps converged).
    expanded: usize,
}

impl Work {
    /// In cells a plan's search expands in the same time ([`SWEEP_CELLS_PER_EXPANSION`]).
    fn as_expansions(self) -> usize {
        self.expanded + self.swept / SWEEP_CELLS_PER_EXPANSION
    }
}

/// `graph`'s padded costs rounded up into `reference`, and the bounds per chunk of `graph`
/// against them into `chunks` (what [`Reference::bounds`] would compute for `graph` afresh),
/// each chunk while its costs are in the cache: one pass over the map, not two.
fn reference_costs(graph: &GridGraph, reference: &mut [f32], chunks: &mut ChunkBounds) {
    let (id, version, changes) = graph.history();
    let costs = graph.padded_costs();
    chunks.resize(changes.len());
    // Up to `done`, the costs are written; the padding between chunks is written with the next.
    let mut done = 0;
    for k in 0..changes.len() {
        let (_, span) = graph.chunk(k);
        for (r, &c) in reference[done..span.end].iter_mut().zip(&costs[done..span.end]) {
            *r = f32_up(c);
        }
        done = span.end;
        chunks.set(k, &costs[span.clone()], &reference[span]);
    }
    for (r, &c) in reference[done..].iter_mut().zip(&costs[done..]) {
        *r = f32_up(c);
    }
    chunks.of = Some((id, version));
}

/// `ρ` (at most 1), the sum of the decreases `max(0, r − c)` and whether a cell opened (finite
/// `c` where `r` is `inf`), for the costs `costs` against the reference costs `reference`.
///
/// In four independent lanes of selects (no branch on whether a cell fell, no chain of
/// dependent minima and sums from cell to cell), because where whether a cell fell is a coin
/// flip the plain loop's branch mispredicts (docs/notes.md has the timing).
fn chunk_bounds(costs: &[f64], reference: &[f32]) -> (f64, f64, bool) {
    let (mut rho, mut decrease, mut opened) = ([1.0f64; 4], [0.0f64; 4], false);
    let mut lane = |k: usize, c: f64, r: f32| {
        let r = f64::from(r);
        opened |= c.is_finite() && !r.is_finite();
        let fall = r - c;
        let falls = fall > 0.0 && r < f64::INFINITY;
        decrease[k] += if falls { fall } else { 0.0 };
        let q = c / r;
        rho[k] = if falls && q < rho[k] { q } else { rho[k] };
    };
    let n = costs.len().min(reference.len());
    let (costs, reference) = (&costs[..n], &reference[..n]);
    for (c, r) in costs.chunks_exact(4).zip(reference.chunks_exact(4)) {
        for k in 0..4 {
            lane(k, c[k], r[k]);
        }
    }
    for i in n - n % 4..n {
        lane(0, costs[i], reference[i]);
    }
    let rho = rho[0].min(rho[1]).min(rho[2].min(rho[3]));
    (rho, (decrease[0] + decrease[1]) + (decrease[2] + decrease[3]), opened)
}

/// Energy of a path of padded indices on `graph`, if every move is legal there.
fn priced(graph: &GridGraph, cells: &[usize]) -> Option<f64> {
    let c = graph.padded_costs();
    let stride = graph.stride();
    if !c[*cells.first()?].is_finite() {
        return None;
    }
    let mut energy = 0.0;
    for pair in cells.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (ax, ay, bx, by) = (a % stride, a / stride, b % stride, b / stride);
        let (dx, dy) = (ax.abs_diff(bx), ay.abs_diff(by));
        if dx > 1 || dy > 1 || dx + dy == 0 || !c[b].is_finite() {
            return None;
        }
        let length = if dx + dy == 2 {
            // No corner cutting: both cells sharing the corner must be passable.
            if !(c[ay * stride + bx].is_finite() && c[by * stride + ax].is_finite()) {
                return None;
            }
            graph.cell_size_m() * std::f64::consts::SQRT_2
        } else {
            graph.cell_size_m()
        };
        energy += graph.energy_padded_j(a, b, length);
    }
    Some(energy)
}

impl Replanner {
    /// A replanner to `goal`, with no reference yet.
    pub fn new(goal: Cell) -> Self {
        Self {
            goal,
            reference: None,
            field: Field::new(0),
            chunks: ChunkBounds::default(),
            refresh: false,
            since: 0,
            sweeps_fail: false,
            stats: ReplanStats::default(),
        }
    }

    /// The goal.
    pub fn goal(&self) -> Cell {
        self.goal
    }

    /// What it has done so far.
    pub fn stats(&self) -> ReplanStats {
        self.stats
    }

    /// The optimal path from `start` to the goal on `graph`: exactly
    /// [`dijkstra(graph, start, goal)`](crate::dijkstra)'s, cells and cost bits, and the same
    /// errors. `hint` is any path believed to lead from `start` to the goal (the rest of the
    /// previous plan; empty for none): if it is legal on `graph` its cost bounds the search,
    /// otherwise it is ignored. Only the speed depends on it.
    pub fn plan(&mut self, graph: &GridGraph, start: Cell, hint: &[Cell]) -> Result<Path, PlanError> {
        let s = graph.padded(check_endpoint(graph, start, Endpoint::Start)?);
        let t = graph.padded(check_endpoint(graph, self.goal, Endpoint::Goal)?);
        let n = graph.padded_costs().len();
        self.field.reset(n);
        self.stats.plans += 1;
        let ran = if !prunable(graph) {
            // Gravity (moves not linear in the costs) or the radix heap: plan as Dijkstra does,
            // on the reused buffers. A reference kept from before stays valid for later plans.
            run_into::<false, false, true>(
                graph,
                s,
                Some(t),
                FrontierKind::Auto,
                |_, _| true,
                |_, _| false,
                &mut self.field,
            )
        } else {
            let chunks = &mut self.chunks;
            let mut bounds = self.reference.as_ref().filter(|r| r.fits(graph)).and_then(|r| r.bounds(graph, chunks));
            if bounds.is_none() || self.refresh {
                let old = self.reference.take();
                // The bounds per chunk against the new reference, on its own map, are made with it.
                let fresh =
                    Reference::compute(graph, (t, s), old, &mut self.field, &mut self.sweeps_fail, &mut self.chunks);
                self.stats.references += 1;
                self.stats.reference_expanded += fresh.work.expanded;
                self.stats.reference_swept += fresh.work.swept;
                self.reference = Some(fresh);
                self.refresh = false;
                self.since = 0;
                bounds = Some(Bounds { rho: 1.0, decrease_j: 0.0 });
            }
            let (Some(reference), Some(b)) = (self.reference.as_ref(), bounds) else {
                unreachable!("a reference and its bounds were just made");
            };
            let mut upper_j = reference.path(s).and_then(|p| priced(graph, &p)).unwrap_or(f64::INFINITY);
            if hint.first() == Some(&start) && hint.last() == Some(&self.goal) {
                let padded: Option<Vec<usize>> =
                    hint.iter().map(|&c| graph.index_of(c).map(|i| graph.padded(i))).collect();
                if let Some(p) = padded.and_then(|p| priced(graph, &p)) {
                    upper_j = upper_j.min(p);
                }
            }
            let threshold_j = upper_j * (1.0 + SLACK);
            // The reference's field as a slice once, not a deref at every push.
            let to_goal_j = &reference.to_goal_j[..];
            let keep = |v: usize, g: f64| g + b.lower_bound_j(f64::from(to_goal_j[v])) <= threshold_j;
            let ran = run_into::<false, false, true>(
                graph,
                s,
                Some(t),
                FrontierKind::Auto,
                keep,
                |_, _| false,
                &mut self.field,
            );
            // Ski rental: once the plans since the reference have together expanded as many
            // cells as computing it did, the next plan starts with a fresh one.
            self.since += ran;
            self.refresh = self.since > reference.work.as_expansions();
            self.stats.pruned += 1;
            ran
        };
        self.stats.expanded += ran;
        forward_path(graph, &self.field, start, self.goal, s, t)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp, clippy::cast_possible_truncation, reason = "exact rounding is the point")]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check_rounding(x: f64) -> Result<(), TestCaseError> {
        let (up, down) = (f32_up(x), f32_down(x));
        prop_assert!(f64::from(up) >= x && f64::from(down) <= x, "{x}: {down} .. {up}");
        if f64::from(x as f32) == x {
            prop_assert_eq!((up, down), (x as f32, x as f32));
        } else {
            // The two neighbours of x among the f32s.
            prop_assert_eq!(down.next_up(), up);
        }
        Ok(())
    }

    proptest! {
        /// The reference's costs are rounded up and its cost-to-go down to the nearest f32 on
        /// that side: over the magnitudes a map holds, from subnormal to the largest cost.
        #[test]
        fn f32_rounding_errs_on_the_named_side(mantissa in 1.0f64..2.0, exponent in -160i32..45) {
            // Bit-stepping is next_up / next_down for non-negative values.
            let f = (mantissa * 2f64.powi(exponent)) as f32;
            prop_assert_eq!(f32::from_bits(f.to_bits() + 1), f.next_up());
            if f > 0.0 {
                prop_assert_eq!(f32::from_bits(f.to_bits() - 1), f.next_down());
            }
            check_rounding(mantissa * 2f64.powi(exponent))?;
        }
    }

    fn graph(w: usize, costs: &[f64]) -> GridGraph {
        let view = terrawatt_terrain::ndarray::ArrayView2::from_shape((costs.len() / w, w), costs);
        GridGraph::from_array(view.unwrap_or_else(|e| panic!("{e}")), 0.5).unwrap_or_else(|e| panic!("{e}"))
    }

    proptest! {
        /// The four-lane bounds per chunk are the plain loop's over the whole map: the same ρ
        /// (a minimum), the same decrease up to the order of the sum, the same verdict on opened
        /// cells — computed afresh, and kept from the reference's own map (made as its costs
        /// are rounded) across a rewrite of some rows into the new one (only the chunks changed
        /// are passed over again), on rows of one to three chunks.
        #[test]
        fn bounds_in_lanes_are_the_plain_ones(
            (w, old, new, rows) in (1usize..150, 1usize..5).prop_flat_map(|(w, h)| {
                let cost = || prop_oneof![1 => Just(f64::INFINITY), 6 => 0.5f64..100.0];
                (
                    Just(w),
                    proptest::collection::vec(cost(), w * h),
                    proptest::collection::vec(cost(), w * h),
                    proptest::collection::vec(any::<bool>(), h),
                )
            })
        ) {
            // Rows not rewritten keep the old costs.
            let new: Vec<f64> = new.iter().zip(&old).enumerate().map(|(i, (&n, &o))| if rows[i / w] { n } else { o }).collect();
            let (before, after) = (graph(w, &old), graph(w, &new));
            let reference = Reference {
                width: before.width(),
                height: before.height(),
                cell_size_m: 0.5,
                goal: 0,
                work: Work { swept: 0, expanded: 0 },
                costs: Pages::from_slice(&before.padded_costs().iter().map(|&c| f32_up(c)).collect::<Vec<_>>()),
                to_goal_j: Pages::from_slice(&[]),
            };
            let (mut rho, mut decrease, mut opened) = (1.0f64, 0.0f64, false);
            for (&c, &r) in after.padded_costs().iter().zip(reference.costs.iter()) {
                let r = f64::from(r);
                opened |= c.is_finite() && !r.is_finite();
                if c < r && r.is_finite() {
                    decrease += r - c;
                    rho = rho.min(c / r);
                }
            }
            // Kept: the bounds of the reference's own map as the replanner makes them, with its
            // rounded costs (the same costs, the same bounds as computed afresh), then that
            // graph's rows rewritten.
            let mut kept = ChunkBounds::default();
            let mut written = vec![0.0f32; before.padded_costs().len()];
            reference_costs(&before, &mut written, &mut kept);
            prop_assert_eq!(
                written.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                reference.costs.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
            );
            let mut afresh = ChunkBounds::default();
            prop_assert!(reference.bounds(&before, &mut afresh).is_some(), "nothing opened on its own map");
            prop_assert_eq!((&kept.of, &kept.rho, &kept.decrease, &kept.opened), (&afresh.of, &afresh.rho, &afresh.decrease, &afresh.opened));
            let runs: Vec<(usize, usize, usize)> = (0..rows.len()).filter(|&y| rows[y]).map(|y| (y, 0, w)).collect();
            let rewritten =
                before.rewrite_runs(&runs, |y, _, cells| cells.copy_from_slice(&new[y * w..(y + 1) * w])).unwrap();
            for got in [reference.bounds(&after, &mut ChunkBounds::default()), reference.bounds(&rewritten, &mut kept)] {
                match got {
                    None => prop_assert!(opened),
                    Some(b) => {
                        prop_assert!(!opened);
                        prop_assert_eq!(b.rho, rho);
                        let plain = decrease * 0.5 * std::f64::consts::SQRT_2;
                        prop_assert!((b.decrease_j - plain).abs() <= 1e-12 * plain, "{} vs {}", b.decrease_j, plain);
                    }
                }
            }
        }
    }

    /// The reference's path (down its field) is a legal path to the goal that costs the
    /// optimum to within the field's `f32` rounding, for a swept reference and for the partial
    /// reverse Dijkstra's (from a start it settled), on a map with a wall and a gap.
    #[test]
    fn the_reference_path_is_near_optimal() {
        let (w, h) = (40, 30);
        let costs: Vec<f64> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x == 20 && y > 3 {
                    f64::INFINITY
                } else {
                    5.0 + f64::from(u8::try_from((x * 7 + y * 13) % 11).unwrap_or(0))
                }
            })
            .collect();
        let g = graph(w, &costs);
        let goal = Cell::new(w - 1, h - 1);
        let t = g.padded(goal.y * w + goal.x);
        for sweeps_fail in [false, true] {
            for start in [Cell::new(0, 0), Cell::new(0, h - 1), Cell::new(19, 29), Cell::new(25, 5)] {
                let s = g.padded(start.y * w + start.x);
                let mut field = Field::new(g.padded_costs().len());
                let mut failed = sweeps_fail;
                let reference =
                    Reference::compute(&g, (t, s), None, &mut field, &mut failed, &mut ChunkBounds::default());
                assert_eq!(reference.work.expanded > 0, sweeps_fail, "{start:?}");
                let path = reference.path(s).unwrap_or_else(|| panic!("{start:?}: no path"));
                assert_eq!((path.first(), path.last()), (Some(&s), Some(&t)));
                let cost = priced(&g, &path).unwrap_or_else(|| panic!("{start:?}: an illegal move"));
                let optimum = crate::dijkstra(&g, start, goal).unwrap_or_else(|e| panic!("{e}")).cost_j;
                assert!(cost >= optimum && cost <= optimum * (1.0 + 1e-5), "{start:?}: {cost} against {optimum}");
            }
        }
    }

    #[test]
    fn f32_rounding_keeps_the_ends() {
        for x in [0.0, f64::INFINITY, 1e12, f64::from(f32::MAX), 1e-45, 1.0 / 3.0] {
            check_rounding(x).unwrap_or_else(|e| panic!("{e}"));
        }
        assert_eq!(f32_up(f64::INFINITY), f32::INFINITY);
        assert_eq!(f32_down(f64::INFINITY), f32::INFINITY);
        assert_eq!(f32_down(1e39), f32::MAX, "beyond f32's range a lower bound is its largest");
    }
}
