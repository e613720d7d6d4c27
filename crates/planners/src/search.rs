//! The purpose-built exact search: flat storage indexed by (padded) cell ([`Pages`]), neighbours by
//! fixed offsets, a radix heap keyed by the bits of non-negative `f64` costs (whose integer
//! order is the numeric order), no hashing. Every search is deterministic.

use terrawatt_energy::{flat_move_energy_j, slope_move_energy_j};
use terrawatt_terrain::Cell;
use terrawatt_terrain::ndarray::ArrayView2;

use crate::frontier::{Binary, Buckets, Frontier, Radix};
use crate::link::{Link, NO_LINK, link_offset, linked};
use crate::moves::{BACK, Window, break_tie, each, offers};
use crate::pages::Pages;
use crate::{Endpoint, GridGraph, PlanError, stripes};

/// A path from start to goal, inclusive, with its energy and horizontal length.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Cells from start to goal inclusive; consecutive cells are 8-adjacent.
    pub cells: Vec<Cell>,
    /// Energy of the path, J: the sum of its moves' energies from the start.
    pub cost_j: f64,
    /// Horizontal length of the path, m (straight moves `s`, diagonal moves `s·√2`).
    pub length_m: f64,
}

/// The cost to reach a goal from every cell, with the first move of an optimal path.
#[derive(Debug, Clone, PartialEq)]
pub struct CostToGo {
    goal: Cell,
    width: usize,
    cost_j: Pages<f64>,
    next: Pages<u32>,
}

const NONE: u32 = u32::MAX;

impl CostToGo {
    /// The goal.
    pub fn goal(&self) -> Cell {
        self.goal
    }

    /// Optimal cost from `cell` to the goal in J (`inf` if the goal cannot be reached from it),
    /// or `None` outside the grid.
    pub fn cost_j(&self, cell: Cell) -> Option<f64> {
        (cell.x < self.width).then(|| self.cost_j.get(cell.y * self.width + cell.x).copied()).flatten()
    }

    /// The costs, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.cost_j
    }

    /// The costs as a 2-D array view indexed `[y, x]` like the cost array (`inf` where the goal
    /// cannot be reached), without a copy.
    pub fn view(&self) -> ArrayView2<'_, f64> {
        ArrayView2::from_shape((self.cost_j.len() / self.width, self.width), &self.cost_j)
            .unwrap_or_else(|_| unreachable!("a field holds one cost per cell of its graph"))
    }

    /// The optimal path from `start` to the goal, following the field. `graph` must be the
    /// graph the field was computed on.
    pub fn path_from(&self, graph: &GridGraph, start: Cell) -> Result<Path, PlanError> {
        let mut i = check_endpoint(graph, start, Endpoint::Start)?;
        if !self.cost_j.get(i).is_some_and(|c| c.is_finite()) {
            return Err(PlanError::Unreachable { start, goal: self.goal });
        }
        let mut cells = vec![start];
        while self.next[i] != NONE {
            i = self.next[i] as usize;
            cells.push(graph.cell_at(i));
        }
        finish_path(graph, cells)
    }
}

/// A search's state over the padded storage: the cost of every reached cell, *negated* once the
/// cell is settled (the sign bit is the settled flag, `-0.0` for a source: no separate array to
/// load after each pop, and a settled cell fails every `g < cost` test, so it is never relaxed
/// again), the predecessor (forward) or successor (reverse) of every reached cell, and (when a
/// search reuses the field) which cells it touched, so the next search resets only those. The
/// per-cell arrays are [`Pages`] (huge pages where the kernel gives them).
#[derive(Clone)]
pub(crate) struct Field {
    pub(crate) cost_j: Pages<f64>,
    pub(crate) link: Pages<Link>,
    touched: Vec<u32>,
}

impl std::fmt::Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Millions of entries: their count, not their values.
        f.debug_struct("Field").field("cells", &self.cost_j.len()).field("touched", &self.touched.len()).finish()
    }
}

impl Field {
    /// A field of `n` padded cells, nothing reached.
    pub(crate) fn new(n: usize) -> Self {
        Self { cost_j: Pages::filled(n, f64::INFINITY), link: Pages::filled(n, NO_LINK), touched: Vec::new() }
    }

    /// Back to "nothing reached" everywhere, whatever searched in it.
    pub(crate) fn clear(&mut self) {
        self.cost_j.fill(f64::INFINITY);
        self.link.fill(NO_LINK);
        self.touched.clear();
    }

    /// Back to "nothing reached" over `n` padded cells, resetting only the cells the last
    /// tracked search touched (or everything, if the size changed).
    pub(crate) fn reset(&mut self, n: usize) {
        if self.cost_j.len() == n {
            let (cost_j, link) = (&mut self.cost_j[..], &mut self.link[..]);
            for &i in &self.touched {
                let i = i as usize;
                cost_j[i] = f64::INFINITY;
                link[i] = NO_LINK;
            }
        } else {
            *self = Self::new(n);
        }
        self.touched.clear();
    }
}

/// Best-first search from padded index `source` over the padded storage, into `field` (which
/// must be fresh or [`Field::reset`]). `REVERSE` relaxes edges backwards (the cost *to*
/// `source`); `ASTAR` adds the lower bound to `target` to the key; `TRACK` records the touched
/// cells for [`Field::reset`]. Stops when `target` is settled. `weight(a, b, c_a, c_b, d)` is
/// the energy of the move `a → b` between cells of costs `c_a` and `c_b`; a cell reached at cost
/// `g` enters the frontier only if `keep(cell, g)` (the replanner's pruning, see `replan.rs`;
/// `|_, _| true` for a plain search), and the search also stops after expanding a cell `u`
/// settled at `g` for which `stop(u, g)`. Returns the number of cells expanded.
#[allow(
    clippy::too_many_arguments,
    reason = "the hot loop's inputs, each monomorphised; a struct of closures would only rename them"
)]
fn search<const REVERSE: bool, const ASTAR: bool, const TRACK: bool, F: Frontier>(
    graph: &GridGraph,
    source: usize,
    target: Option<usize>,
    mut heap: F,
    weight: impl Fn(usize, usize, f64, f64, f64) -> f64,
    keep: impl Fn(usize, f64) -> bool,
    mut stop: impl FnMut(usize, f64) -> bool,
    field: &mut Field,
) -> usize {
    let costs = graph.padded_costs();
    let stride = graph.stride();
    let Field { cost_j, link, touched } = field;
    // Slices once, not a deref at every access.
    let (cost_j, link) = (&mut cost_j[..], &mut link[..]);
    debug_assert_eq!(cost_j.len(), costs.len());
    let goal = target.unwrap_or(source);
    cost_j[source] = 0.0;
    #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
    if TRACK {
        touched.push(source as u32);
    }
    #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
    heap.push(0.0, source as u32);
    let mut expanded = 0usize;
    // The moves from an expanded cell: where they land in its 3×3 window of the padded storage
    // (from its north-west neighbour; one bounds check per array and expansion) and how long
    // they are.
    let window = Window::new(stride, graph.cell_size_m());
    let (span, centre) = (window.span, window.centre);
    while let Some(u) = heap.pop() {
        let u = u as usize;
        // Every cell ever pushed is inside the grid, so its 3×3 block is inside the padding.
        let base = u - centre;
        let (cw, gw, lw) = (&costs[base..base + span], &mut cost_j[base..base + span], &mut link[base..base + span]);
        let g_u = gw[centre];
        if g_u.is_sign_negative() {
            continue; // settled already
        }
        gw[centre] = -g_u;
        expanded += 1;
        if Some(u) == target || stop(u, g_u) {
            break;
        }
        let c_u = cw[centre];
        let o = offers::<false>(&window, cw, gw, g_u, |d, c_v| {
            let (v, length_m) = (base + window.at[d], window.length_m[d]);
            if REVERSE { weight(v, u, c_v, c_u, length_m) } else { weight(u, v, c_u, c_v, length_m) }
        });
        // A settled cell's cost is negated, so no offer is below it: Dijkstra never improves a
        // settled cell anyway (weights are >= 0 and a settled cost is <= g_u), and A* must not
        // reopen one, or floating-point rounding could re-link it.
        for d in each(o.lower) {
            let (off, g_v) = (window.at[d], o.cost_j[d]);
            let v = base + off;
            #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
            {
                if TRACK && gw[off] == f64::INFINITY {
                    touched.push(v as u32);
                }
                gw[off] = g_v;
                lw[off] = BACK[d]; // the direction from `v` to `u`
                if keep(v, g_v) {
                    let f = if ASTAR { g_v + graph.lower_bound_padded_j(v, goal) } else { g_v };
                    heap.push(f, v as u32);
                }
            }
        }
        if REVERSE {
            for d in each(o.same) {
                break_tie(o.cost_j[d], BACK[d], &mut lw[window.at[d]]);
            }
        }
    }
    expanded
}

/// Which priority queue a search runs on. Every choice gives the same costs (the tests check
/// they agree bit for bit); they differ in speed (docs/benchmarks.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrontierKind {
    /// The fastest that applies: Dinitz/Dial buckets of width `<=` the smallest edge weight
    /// (Dijkstra on a flat graph whose costs are positive and within a bounded ratio), else a
    /// radix heap (Dijkstra), else a binary heap (A*).
    #[default]
    Auto,
    /// Always a binary heap.
    Binary,
    /// A radix heap where the keys are monotone (Dijkstra), else a binary heap.
    Radix,
}

/// Runs [`search`] with the graph's move energy, monomorphised for flat and sloped graphs and
/// for the frontier, into a fresh field.
fn run<const REVERSE: bool, const ASTAR: bool>(
    graph: &GridGraph,
    source: usize,
    target: Option<usize>,
    kind: FrontierKind,
) -> Field {
    let mut field = Field::new(graph.padded_costs().len());
    run_into::<REVERSE, ASTAR, false>(graph, source, target, kind, |_, _| true, |_, _| false, &mut field);
    field
}

/// Whether a forward Dijkstra on `graph` runs on a frontier where [`run_into`] applies its
/// pruning hook: the Dinitz/Dial buckets (a flat graph with a bounded cost ratio).
pub(crate) fn prunable(graph: &GridGraph) -> bool {
    !graph.has_gravity() && flat_buckets(graph).is_some()
}

/// The Dinitz/Dial buckets for `graph`'s flat edge weights (from a straight move on the
/// cheapest cell to a diagonal on the dearest), if they apply.
pub(crate) fn flat_buckets(graph: &GridGraph) -> Option<Buckets> {
    let s = graph.cell_size_m();
    Buckets::new(
        graph.min_cost_j_per_m() * s,
        graph.max_cost_j_per_m() * s * std::f64::consts::SQRT_2,
        graph.cell_count(),
    )
}

/// [`run`] into a given field, with the pruning hook `keep` and the stopping rule `stop`. `keep` is applied only where it
/// cannot change which of several equal-cost paths the search returns (replan.rs): with the
/// Dinitz/Dial buckets and the binary heap; the radix heap's order among equal keys depends on
/// the other keys it has held, so there every reached cell enters the frontier ([`prunable`]
/// says which applies). Returns the number of cells expanded.
pub(crate) fn run_into<const REVERSE: bool, const ASTAR: bool, const TRACK: bool>(
    graph: &GridGraph,
    source: usize,
    target: Option<usize>,
    kind: FrontierKind,
    keep: impl Fn(usize, f64) -> bool,
    stop: impl FnMut(usize, f64) -> bool,
    field: &mut Field,
) -> usize {
    let all = |_: usize, _: f64| true;
    match graph.padded_gravity() {
        None => {
            let flat = |_: usize, _: usize, c_a: f64, c_b: f64, d: f64| flat_move_energy_j(c_a, c_b, d);
            let buckets = (!ASTAR && kind == FrontierKind::Auto).then(|| flat_buckets(graph)).flatten();
            match (buckets, kind) {
                (Some(b), _) => search::<REVERSE, ASTAR, TRACK, _>(graph, source, target, b, flat, keep, stop, field),
                // A*'s keys are monotone only up to rounding: a binary heap, as when asked for.
                (None, k) if ASTAR || k == FrontierKind::Binary => search::<REVERSE, ASTAR, TRACK, _>(
                    graph,
                    source,
                    target,
                    Binary::default(),
                    flat,
                    keep,
                    stop,
                    field,
                ),
                (None, _) => {
                    search::<REVERSE, ASTAR, TRACK, _>(graph, source, target, Radix::new(), flat, all, stop, field)
                }
            }
        }
        Some((h, m)) => {
            let slope =
                |a: usize, b: usize, c_a: f64, c_b: f64, d: f64| slope_move_energy_j(c_a, c_b, d, h[b] - h[a], m);
            match kind {
                FrontierKind::Radix if !ASTAR => {
                    search::<REVERSE, ASTAR, TRACK, _>(graph, source, target, Radix::new(), slope, all, stop, field)
                }
                _ => search::<REVERSE, ASTAR, TRACK, _>(
                    graph,
                    source,
                    target,
                    Binary::default(),
                    slope,
                    keep,
                    stop,
                    field,
                ),
            }
        }
    }
}

pub(crate) fn check_endpoint(graph: &GridGraph, cell: Cell, which: Endpoint) -> Result<usize, PlanError> {
    let i = graph.index_of(cell).ok_or(PlanError::OutOfBounds {
        which,
        cell,
        width: graph.width(),
        height: graph.height(),
    })?;
    if !graph.passable_index(i) {
        return Err(PlanError::Impassable { which, cell });
    }
    Ok(i)
}

fn finish_path(graph: &GridGraph, cells: Vec<Cell>) -> Result<Path, PlanError> {
    let (cost_j, length_m) = graph.path_energy_j(&cells)?;
    Ok(Path { cells, cost_j, length_m })
}

pub(crate) fn forward_path(
    graph: &GridGraph,
    field: &Field,
    start: Cell,
    goal: Cell,
    s: usize,
    t: usize,
) -> Result<Path, PlanError> {
    if !field.cost_j[t].is_finite() {
        return Err(PlanError::Unreachable { start, goal });
    }
    let (link, stride) = (&field.link[..], graph.stride());
    let mut rev = vec![t];
    let mut i = t;
    while i != s {
        i = linked(i, link[i], stride);
        rev.push(i);
    }
    let cells = rev.into_iter().rev().map(|p| graph.cell_at(graph.unpadded(p))).collect();
    finish_path(graph, cells)
}

/// Optimal path from `start` to `goal` by Dijkstra's algorithm, stopping as soon as the goal is
/// settled.
pub fn dijkstra(graph: &GridGraph, start: Cell, goal: Cell) -> Result<Path, PlanError> {
    dijkstra_with(graph, start, goal, FrontierKind::Auto)
}

/// [`dijkstra`] on a chosen priority queue.
pub fn dijkstra_with(graph: &GridGraph, start: Cell, goal: Cell, kind: FrontierKind) -> Result<Path, PlanError> {
    let s = graph.padded(check_endpoint(graph, start, Endpoint::Start)?);
    let t = graph.padded(check_endpoint(graph, goal, Endpoint::Goal)?);
    let field = run::<false, false>(graph, s, Some(t), kind);
    forward_path(graph, &field, start, goal, s, t)
}

/// Optimal path from `start` to `goal` by A* with a consistent heuristic: the smallest cost per
/// metre on the map times the octile distance (plus, with gravity, the climb `m·g·Δh`, clamped
/// at 0). Same cost as [`dijkstra`]; fewer cells expanded when costs vary little.
pub fn astar(graph: &GridGraph, start: Cell, goal: Cell) -> Result<Path, PlanError> {
    let s = graph.padded(check_endpoint(graph, start, Endpoint::Start)?);
    let t = graph.padded(check_endpoint(graph, goal, Endpoint::Goal)?);
    let field = run::<false, true>(graph, s, Some(t), FrontierKind::Auto);
    forward_path(graph, &field, start, goal, s, t)
}

/// The optimal cost from every cell to `goal` (one reverse Dijkstra over the whole graph; with
/// gravity the edges are walked backwards so the field is the cost *to* the goal), on several
/// threads where the map is large ([`cost_to_go_with`] says when): the same field at any
/// thread count.
pub fn cost_to_go(graph: &GridGraph, goal: Cell) -> Result<CostToGo, PlanError> {
    cost_to_go_with(graph, goal, FrontierKind::Auto)
}

/// [`cost_to_go`] on a chosen priority queue. With [`FrontierKind::Auto`] on a flat graph where
/// the Dinitz/Dial buckets apply, a map of at least 262 144 cells (fewer where the threads'
/// buckets are wider, down to 16 384: `stripes::widening`) is searched on the threads of the
/// current rayon pool (up to 8): the same field, links included, bit for bit, at any thread
/// count. Where several next moves are equally cheap, the link is the first of them in the
/// order E, W, S, N, SE, NE, SW, NW (with zero-cost cells, or gravity, among those settled
/// first).
pub fn cost_to_go_with(graph: &GridGraph, goal: Cell, kind: FrontierKind) -> Result<CostToGo, PlanError> {
    let t = graph.padded(check_endpoint(graph, goal, Endpoint::Goal)?);
    let threads = rayon::current_num_threads().min(stripes::MAX_THREADS);
    let n = graph.cell_count();
    let striped = (kind == FrontierKind::Auto
        && n >= PARALLEL_CELLS / stripes::MAX_WIDENING as usize
        && threads > 1
        && !graph.has_gravity())
    .then(|| flat_buckets(graph))
    .flatten()
    .map(|buckets| (buckets, stripes::widening(graph)))
    .filter(|&(_, wide)| n * wide as usize >= PARALLEL_CELLS);
    if let Some((buckets, wide)) = striped {
        let rows = (threads, stripes::stripe_rows(graph.height(), threads));
        let ring = buckets.ring().widened(wide);
        let field = stripes::cost_to_go(graph, t, ring, rows, None);
        return Ok(cost_to_go_output(graph, goal, |y| field.row(y)));
    }
    let field = run::<true, false>(graph, t, None, kind);
    let stride = graph.stride();
    Ok(cost_to_go_output(graph, goal, |y| {
        let r = y * stride..(y + 1) * stride;
        (&field.cost_j[r.clone()], &field.link[r])
    }))
}

/// Maps from this many cells, divided by the threads' widening, get their cost-to-go on
/// several threads. Below, waiting for one another at every bucket costs more than it saves
/// (the measurements behind the threshold are in docs/notes.md).
const PARALLEL_CELLS: usize = 1 << 18;

/// The output of a reverse search: its padded field's costs (settled ones negated) and links,
/// padded row `y` by `row(y)`.
fn cost_to_go_output<'a>(
    graph: &GridGraph,
    goal: Cell,
    row: impl Fn(usize) -> (&'a [f64], &'a [Link]) + Sync,
) -> CostToGo {
    use rayon::prelude::*;
    let w = graph.width();
    let n = graph.cell_count();
    // Every value is written below, row by row.
    let mut cost_j = Pages::scratch(n);
    let mut next = Pages::scratch(n);
    // A link's target as an offset in the unpadded storage (row stride `w`), by direction: row
    // by row, without a division per cell.
    #[allow(clippy::cast_possible_truncation, reason = "the 8 directions")]
    let step: [isize; 8] = std::array::from_fn(|l| link_offset(l as Link, w));
    let convert = |y: usize, (out_costs, out_next): (&mut [f64], &mut [u32])| {
        let (costs, links) = row(y + 1);
        let (costs, links) = (&costs[1..=w], &links[1..=w]);
        let row = y * w;
        for (out, c) in out_costs.iter_mut().zip(costs) {
            *out = c.abs(); // settled costs are negated
        }
        for (x, (out, &l)) in out_next.iter_mut().zip(links).enumerate() {
            #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks the padded size < u32::MAX")]
            let to = match l {
                NO_LINK => NONE,
                l => (row + x).wrapping_add_signed(step[usize::from(l)]) as u32,
            };
            *out = to;
        }
    };
    if n >= PARALLEL_CELLS && w > 0 {
        cost_j.par_chunks_mut(w).zip(next.par_chunks_mut(w)).enumerate().for_each(|(y, rows)| convert(y, rows));
    } else {
        cost_j.chunks_mut(w.max(1)).zip(next.chunks_mut(w.max(1))).enumerate().for_each(|(y, rows)| convert(y, rows));
    }
    CostToGo { goal, width: w, cost_j, next }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use terrawatt_energy::EnergyGrid;
    use terrawatt_terrain::Grid;

    fn graph(w: usize, h: usize, costs: Vec<f64>, gravity: Option<Vec<f64>>) -> GridGraph {
        let g = GridGraph::new(&EnergyGrid::new(Grid::from_vec(w, h, costs).unwrap()).unwrap(), 0.7).unwrap();
        match gravity {
            None => g,
            Some(e) => g.with_elevation(&Grid::from_vec(w, h, e).unwrap(), 3.0).unwrap(),
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    proptest! {
        /// Every frontier computes the same floating-point fixpoint: bit-identical fields.
        #[test]
        fn frontiers_agree_bit_for_bit(
            (w, h, costs, elevation, goal) in (1usize..14, 1usize..14).prop_flat_map(|(w, h)| (
                Just(w), Just(h),
                proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 6 => 0.5f64..100.0], w * h),
                proptest::option::of(proptest::collection::vec(-2.0f64..2.0, w * h)),
                0..w * h,
            ))
        ) {
            let g = graph(w, h, costs, elevation);
            let goal = g.cell_at(goal);
            prop_assume!(g.is_passable(goal));
            let fields: Vec<_> = [FrontierKind::Auto, FrontierKind::Binary, FrontierKind::Radix]
                .into_iter()
                .map(|k| cost_to_go_with(&g, goal, k).unwrap())
                .collect();
            for f in &fields[1..] {
                prop_assert_eq!(bits(f.as_slice()), bits(fields[0].as_slice()));
            }
            for start in (0..w * h).map(|i| g.cell_at(i)).filter(|&c| g.is_passable(c)).take(5) {
                let paths: Vec<_> = [FrontierKind::Auto, FrontierKind::Binary, FrontierKind::Radix]
                    .into_iter()
                    .map(|k| dijkstra_with(&g, start, goal, k).map(|p| p.cost_j.to_bits()).ok())
                    .collect();
                prop_assert_eq!(paths[0], paths[1]);
                prop_assert_eq!(paths[0], paths[2]);
            }
        }
    }

    #[test]
    fn buckets_apply_only_where_exact() {
        assert!(Buckets::new(1.0, 141.0, 1_000_000).is_some());
        assert!(Buckets::new(0.0, 141.0, 100).is_none(), "zero-weight edges need a heap");
        assert!(Buckets::new(1e-6, 100.0, 100).is_none(), "too many buckets");
        assert!(Buckets::new(1.0, 100.0, 100_000_000).is_some());
        assert!(Buckets::new(1.0, 100.0, 2_000_000_000).is_none(), "bucket index would lose exactness");
    }
}
