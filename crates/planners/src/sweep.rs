//! The cost-to-go to one cell by Gauss–Seidel sweeps over the rows of a flat graph: the same
//! bits as the reverse Dijkstra, at a few nanoseconds a cell where the optimal paths turn
//! between north- and southwards only a few times (planning maps from a GP's mean), and no
//! answer at all where they wander (random costs): the caller then runs the Dijkstra.
//!
//! A *down sweep* relaxes each row, top to bottom, from the row above it (its three neighbours
//! there) and then along itself, west to east and east to west; an *up sweep* does the same
//! bottom to top from the row below. Every move of the 8-connected grid is between two
//! neighbouring rows or along one, so a state that neither sweep changes satisfies
//! `D(v) ≤ D(u) + w(v, u)` for every move: it is the Bellman fixed point. Sweeps alternate until one
//! changes nothing; a down sweep's output is unchanged by another down sweep (its rows were
//! relaxed in order, and a west-to-east pass after an east-to-west one finds nothing: a path that
//! turns back along a row is never cheaper), so a sweep that changes nothing after one that did
//! proves the fixed point. A row is relaxed from its neighbour row only over the columns where
//! that row changed since it last was (and one either side), which changes nothing either.
//!
//! Why the bits are Dijkstra's: with move energies `w ≥ 0`, the rounded sum `a ⊕ w` is
//! monotone in `a` and never below it. Dijkstra's costs satisfy `D(v) ≤ D(u) ⊕ w(v, u)` for
//! every move (a neighbour settled later costs at least `D(v)`), so by induction along any path
//! `D(v)` is at most the path's sum folded from the goal; and each `D(v)` is such a sum. So both
//! compute the least, over all paths, of the rounded sum folded from the goal, with the same
//! move energies ([`flat_move_energy_j`] of the same two costs and lengths): the same number.
//!
//! The sweeps compute costs only, no links: a path follows the field downhill (the replanner's
//! reference, which is what they are for, needs one path per plan at most).

use terrawatt_energy::flat_move_energy_j;

use crate::GridGraph;

/// What a converged sweep did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Swept {
    /// Sweeps run, the last (which changed nothing) included.
    pub(crate) sweeps: usize,
    /// Cells relaxed from a neighbour row, summed over the sweeps.
    pub(crate) cells: usize,
}

/// A run of columns `lo..hi` of one padded row; empty if `lo >= hi`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Span {
    lo: usize,
    hi: usize,
}

impl Span {
    const EMPTY: Self = Self { lo: usize::MAX, hi: 0 };

    fn is_empty(self) -> bool {
        self.lo >= self.hi
    }

    fn union(self, other: Self) -> Self {
        Self { lo: self.lo.min(other.lo), hi: self.hi.max(other.hi) }
    }
}

/// Cells relaxed from a neighbour row at a time; the changed columns of a row are known to
/// this granularity (so that the relaxation itself has no branch and vectorises).
const BLOCK: usize = 16;

/// The cost-to-go to padded `source` on flat `graph` into `cost_j` (padded storage, every cost
/// `inf`); `Err` with the cells relaxed if the sweeps did not converge within `max_cells` cells
/// relaxed from a neighbour row (`cost_j` then holds upper bounds, and the caller resets it).
/// `graph` must have no gravity (its moves are not symmetric).
///
/// Each row keeps the columns that changed since the row below and the row above were last
/// relaxed from it, and a row is relaxed only over those columns (and one either side), so a
/// sweep that changes little costs little.
pub(crate) fn cost_to_go(
    graph: &GridGraph,
    source: usize,
    cost_j: &mut [f64],
    max_cells: usize,
) -> Result<Swept, usize> {
    debug_assert!(!graph.has_gravity(), "the sweeps relax flat moves");
    let (costs, stride, height) = (graph.padded_costs(), graph.stride(), graph.height());
    let s = graph.cell_size_m();
    let lengths = (s, s * std::f64::consts::SQRT_2);
    debug_assert_eq!(cost_j.len(), costs.len());
    // Padded rows 1..=height hold the grid. `for_down[r]`: the columns of row r changed since
    // row r + 1 was last relaxed from it (in a down sweep); `for_up[r]`: since row r − 1 was.
    let (mut for_down, mut for_up) = (vec![Span::EMPTY; height + 2], vec![Span::EMPTY; height + 2]);
    let (r_source, x_source) = (source / stride, source % stride);
    cost_j[source] = 0.0;
    let row = |r: usize| r * stride..(r + 1) * stride;
    let first = along(&costs[row(r_source)], &mut cost_j[row(r_source)], Span { lo: x_source, hi: x_source + 1 }, s);
    (for_down[r_source], for_up[r_source]) = (first, first);
    let (mut sweeps, mut cells) = (0usize, 0usize);
    loop {
        let down = sweeps % 2 == 0;
        sweeps += 1;
        let mut changed = false;
        for k in 1..height {
            let (r, q) = if down { (k + 1, k) } else { (height - k, height - k + 1) };
            let from = std::mem::replace(if down { &mut for_down[q] } else { &mut for_up[q] }, Span::EMPTY);
            if from.is_empty() {
                continue;
            }
            // The cells whose neighbours there changed: one column either side.
            let span = Span { lo: (from.lo - 1).max(1), hi: (from.hi + 1).min(stride - 1) };
            cells += span.hi - span.lo;
            if cells > max_cells {
                return Err(cells);
            }
            // Row r and its neighbour row q, as disjoint slices.
            let (lo, hi) = cost_j.split_at_mut(r.max(q) * stride);
            let (d_row, d_nb) =
                if down { (&mut hi[..stride], &lo[q * stride..]) } else { (&mut lo[r * stride..], &hi[..stride]) };
            let (c_row, c_nb) = (&costs[row(r)], &costs[row(q)]);
            let fell = across(c_row, c_nb, d_row, d_nb, span, lengths);
            if !fell.is_empty() {
                let fell = along(c_row, d_row, fell, s);
                for_down[r] = for_down[r].union(fell);
                for_up[r] = for_up[r].union(fell);
                changed = true;
            }
        }
        if !changed && sweeps >= 2 {
            return Ok(Swept { sweeps, cells });
        }
    }
}

/// Relaxes the cells `span` of padded row `d_row` (costs `c_row`; interior columns only) from
/// the neighbour row `d_nb` (costs `c_nb`): from their three neighbours there. A diagonal move
/// needs both cells that share its corner passable. Returns the columns where a cost fell, to
/// [`BLOCK`] columns.
fn across(c_row: &[f64], c_nb: &[f64], d_row: &mut [f64], d_nb: &[f64], span: Span, lengths: (f64, f64)) -> Span {
    let mut fell = Span::EMPTY;
    let mut x = span.lo;
    while x < span.hi {
        let end = (x + BLOCK).min(span.hi);
        let block = x - 1..end + 1;
        if across_block(&c_row[block.clone()], &c_nb[block.clone()], &mut d_row[block.clone()], &d_nb[block], lengths) {
            fell = fell.union(Span { lo: x, hi: end });
        }
        x = end;
    }
    fell
}

/// [`across`] on one block: the cells `1..len − 1` of the slices (the first and last are their
/// west and east neighbours). Whether any cost fell. Branch-free, so that it vectorises.
fn across_block(
    c_row: &[f64],
    c_nb: &[f64],
    d_row: &mut [f64],
    d_nb: &[f64],
    (straight_m, diagonal_m): (f64, f64),
) -> bool {
    // The cells and their west and east neighbours, as slices of one length (no bounds checks
    // in the loop).
    let m = c_row.len() - 2;
    let (cw, cc, ce) = (&c_row[..m], &c_row[1..=m], &c_row[2..m + 2]);
    let (nw, nc, ne) = (&c_nb[..m], &c_nb[1..=m], &c_nb[2..m + 2]);
    let (dw, dc, de) = (&d_nb[..m], &d_nb[1..=m], &d_nb[2..m + 2]);
    let d = &mut d_row[1..=m];
    let mut changed = false;
    for x in 0..m {
        let c = cc[x];
        // A diagonal from (q, x ± 1) is legal if (q, x) and (r, x ± 1) are passable; an
        // illegal one is priced `inf`, so never taken.
        let open = nc[x].is_finite();
        let g_w = dw[x] + flat_move_energy_j(c, nw[x], diagonal_m);
        let g_w = if open & cw[x].is_finite() { g_w } else { f64::INFINITY };
        let g_n = dc[x] + flat_move_energy_j(c, nc[x], straight_m);
        let g_e = de[x] + flat_move_energy_j(c, ne[x], diagonal_m);
        let g_e = if open & ce[x].is_finite() { g_e } else { f64::INFINITY };
        let cur = d[x];
        let best = min(min(g_w, g_n), min(g_e, cur));
        changed |= best < cur;
        d[x] = best;
    }
    changed
}

/// The smaller of two costs, neither NaN, as a select (`f64::min`'s NaN handling is a branch).
#[inline]
fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Relaxes a padded row along itself from the cells `fell`, whose costs fell: west to east, then
/// east to west, each as far as costs keep falling. Returns the columns where costs have fallen.
fn along(c_row: &[f64], d_row: &mut [f64], fell: Span, straight_m: f64) -> Span {
    let (interior, d_row) = (1..c_row.len() - 1, &mut d_row[..c_row.len()]);
    let Span { mut lo, mut hi } = fell;
    // West to east: cell x from x − 1. Past the fallen cells, a cell that does not fall ends it.
    for x in lo + 1..interior.end {
        let g = d_row[x - 1] + flat_move_energy_j(c_row[x], c_row[x - 1], straight_m);
        if g < d_row[x] {
            d_row[x] = g;
            hi = hi.max(x + 1);
        } else if x >= hi {
            break;
        }
    }
    // East to west: cell x from x + 1.
    for x in (interior.start..hi - 1).rev() {
        let g = d_row[x + 1] + flat_move_energy_j(c_row[x], c_row[x + 1], straight_m);
        if g < d_row[x] {
            d_row[x] = g;
            lo = lo.min(x);
        } else if x < lo {
            break;
        }
    }
    Span { lo, hi }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{Field, FrontierKind, run_into};
    use proptest::prelude::*;
    use terrawatt_terrain::ndarray::ArrayView2;

    fn graph(w: usize, costs: &[f64]) -> GridGraph {
        let view = ArrayView2::from_shape((costs.len() / w, w), costs).unwrap_or_else(|e| panic!("{e}"));
        GridGraph::from_array(view, 0.7).unwrap_or_else(|e| panic!("{e}"))
    }

    proptest! {
        /// The sweeps' costs are the reverse Dijkstra's, bit for bit, on maps with walls and
        /// exact ties, on rows of up to four blocks (so that a row is relaxed over some of its
        /// columns only).
        #[test]
        fn sweeps_are_dijkstras_bits(
            (w, costs, source) in (1usize..70, 1usize..12).prop_flat_map(|(w, h)| (
                Just(w),
                proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 1 => Just(3.0), 6 => 0.5f64..100.0], w * h),
                0..w * h,
            ))
        ) {
            let g = graph(w, &costs);
            prop_assume!(costs[source].is_finite());
            let t = g.padded(source);
            let n = g.padded_costs().len();
            let mut dijkstra = Field::new(n);
            run_into::<true, false, false>(&g, t, None, FrontierKind::Binary, |_, _| true, |_, _| false, &mut dijkstra);
            let mut swept = vec![f64::INFINITY; n];
            let done = cost_to_go(&g, t, &mut swept, usize::MAX);
            prop_assert!(done.is_ok());
            for i in 0..g.cell_count() {
                let p = g.padded(i);
                let (want, got) = (dijkstra.cost_j[p].abs(), swept[p]);
                prop_assert_eq!(want.to_bits(), got.to_bits(), "cell {}", i);
            }
        }
    }

    #[test]
    fn a_wandering_field_is_refused_within_its_budget() {
        // A serpentine corridor of columns: every path from the top-left corner runs down one
        // column and up the next, so each sweep opens one more column; a budget of a few
        // sweeps' rows is exceeded.
        let (w, h) = (21, 9);
        let mut costs = vec![1.0; w * h];
        for x in (1..w).step_by(2) {
            let gap = if x % 4 == 1 { h - 1 } else { 0 };
            for y in (0..h).filter(|&y| y != gap) {
                costs[y * w + x] = f64::INFINITY;
            }
        }
        let g = graph(w, &costs);
        let mut field = vec![f64::INFINITY; g.padded_costs().len()];
        assert!(cost_to_go(&g, g.padded(0), &mut field, w * h).is_err());
        field.fill(f64::INFINITY);
        let done = cost_to_go(&g, g.padded(0), &mut field, usize::MAX).unwrap_or_else(|_| unreachable!("no budget"));
        assert!(done.sweeps > 10 && done.cells > w * h, "{done:?}");
        assert!(field[g.padded(w * h - 1)].is_finite());
    }
}
