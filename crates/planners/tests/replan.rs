//! The replanner against a full Dijkstra at every replan: the same result (cells, cost bits,
//! errors) on sequences of changing maps — maps of a few cost values, full of exact ties, where
//! a search that explored in another order would link cells differently; maps that change
//! slightly or a lot, gain and lose walls; a robot that moves along its plan or jumps; hints
//! that are right, stale or nonsense — and proof that the pruning happens.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(clippy::cast_precision_loss, reason = "test sizes are small")]

use proptest::prelude::*;
use terrawatt_energy::EnergyGrid;
use terrawatt_planners::ndarray::Array2;
use terrawatt_planners::{Cell, GridGraph, Path, PlanError, Replanner, dijkstra};
use terrawatt_terrain::Grid;

fn graph(w: usize, h: usize, costs: &[f64], elevation: Option<&[f64]>) -> GridGraph {
    let g = GridGraph::new(&EnergyGrid::new(Grid::from_vec(w, h, costs.to_vec()).unwrap()).unwrap(), 0.5).unwrap();
    match elevation {
        None => g,
        Some(e) => g.with_elevation(&Grid::from_vec(w, h, e.to_vec()).unwrap(), 20.0).unwrap(),
    }
}

/// Equal as Dijkstra's answers must be: the same cells and the same cost and length bits.
fn same(got: &Result<Path, PlanError>, want: &Result<Path, PlanError>) -> Result<(), TestCaseError> {
    match (got, want) {
        (Ok(a), Ok(b)) => {
            prop_assert_eq!(&a.cells, &b.cells);
            prop_assert_eq!(a.cost_j.to_bits(), b.cost_j.to_bits());
            prop_assert_eq!(a.length_m.to_bits(), b.length_m.to_bits());
        }
        (a, b) => prop_assert_eq!(a, b),
    }
    Ok(())
}

/// One change between plans: cells set to new values, and how far the robot moves.
#[derive(Debug, Clone)]
struct Change {
    cells: Vec<(usize, f64)>,
    advance: usize,
    /// A cell the robot is put on instead (kidnapped), if any.
    jump: Option<usize>,
    hint: Hint,
}

#[derive(Debug, Clone, Copy)]
enum Hint {
    /// The rest of the previous plan (what the online loop passes).
    Rest,
    /// None.
    Empty,
    /// A path that is not one (reversed).
    Nonsense,
}

fn value(ties: bool) -> BoxedStrategy<f64> {
    if ties {
        prop_oneof![1 => Just(f64::INFINITY), 3 => Just(1.0), 3 => Just(2.0), 1 => Just(3.0)].boxed()
    } else {
        prop_oneof![1 => Just(f64::INFINITY), 8 => 0.5f64..40.0].boxed()
    }
}

fn scenario() -> impl Strategy<Value = (usize, usize, Vec<f64>, Vec<Change>, usize, usize, bool, bool)> {
    (2usize..18, 2usize..18, any::<bool>(), any::<bool>()).prop_flat_map(|(w, h, ties, sloped)| {
        let n = w * h;
        let change = (
            proptest::collection::vec((0..n, value(ties)), 0..12),
            0usize..6,
            proptest::option::weighted(0.15, 0..n),
            prop_oneof![6 => Just(Hint::Rest), 1 => Just(Hint::Empty), 1 => Just(Hint::Nonsense)],
        )
            .prop_map(|(cells, advance, jump, hint)| Change { cells, advance, jump, hint });
        (
            Just(w),
            Just(h),
            proptest::collection::vec(value(ties), n),
            proptest::collection::vec(change, 1..8),
            0..n,
            0..n,
            Just(ties),
            Just(sloped),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// Every plan equals a fresh Dijkstra's, whatever the maps, moves and hints.
    #[test]
    fn every_plan_is_dijkstras((w, h, mut costs, changes, start, goal, _ties, sloped) in scenario()) {
        let elevation: Vec<f64> = (0..w * h).map(|i| ((i % w) as f64 * 0.7).sin() + (i / w) as f64 * 0.1).collect();
        let elevation = sloped.then_some(elevation.as_slice());
        let goal = Cell::new(goal % w, goal / w);
        let mut here = Cell::new(start % w, start / w);
        let mut replanner = Replanner::new(goal);
        let mut previous: Vec<Cell> = Vec::new();
        for change in changes {
            for (i, v) in change.cells {
                costs[i] = v;
            }
            // The robot moves along its last plan (the online loop), then plans again.
            if let Some(k) = previous.iter().position(|&c| c == here) {
                here = previous[(k + change.advance).min(previous.len() - 1)];
            }
            if let Some(j) = change.jump {
                here = Cell::new(j % w, j / w);
            }
            let g = graph(w, h, &costs, elevation);
            let rest: Vec<Cell> = previous.iter().skip_while(|&&c| c != here).copied().collect();
            let hint = match change.hint {
                Hint::Rest => rest,
                Hint::Empty => Vec::new(),
                Hint::Nonsense => rest.into_iter().rev().collect(),
            };
            let got = replanner.plan(&g, here, &hint);
            let want = dijkstra(&g, here, goal);
            same(&got, &want)?;
            previous = got.map(|p| p.cells).unwrap_or_default();
        }
    }
}

/// A 200 × 200 map of random costs that changes by a few percent around the robot between
/// plans: every plan is Dijkstra's, every plan is pruned, and together they expand a small
/// fraction of what the full searches would.
#[test]
fn plans_on_a_slowly_changing_map_expand_few_cells() {
    let n = 200;
    let mut costs =
        Array2::from_shape_fn((n, n), |(y, x)| 5.0 + 4.0 * ((x as f64 / 17.0).sin() * (y as f64 / 23.0).cos()));
    let goal = Cell::new(n - 1, n - 1);
    let mut here = Cell::new(0, 0);
    let mut replanner = Replanner::new(goal);
    let mut hint = Vec::new();
    let mut plans = 0;
    while here != goal {
        // The newest measurements: the costs near the robot move by up to ±3%.
        for y in here.y.saturating_sub(5)..(here.y + 6).min(n) {
            for x in here.x.saturating_sub(5)..(here.x + 6).min(n) {
                costs[[y, x]] *= 1.0 + 0.03 * ((x * 7 + y * 13 + plans) as f64).sin();
            }
        }
        let g = GridGraph::from_array(costs.view(), 0.5).unwrap();
        let plan = replanner.plan(&g, here, &hint).unwrap();
        assert_eq!(plan, dijkstra(&g, here, goal).unwrap(), "plan {plans}");
        here = plan.cells[plan.cells.len().min(11) - 1];
        hint = plan.cells.iter().skip_while(|&&c| c != here).copied().collect();
        plans += 1;
    }
    let stats = replanner.stats();
    assert_eq!(stats.plans, plans);
    assert_eq!(stats.pruned, plans, "every plan ran on the buckets with bounds");
    // A full single-pair Dijkstra from the corner expands nearly the whole map; these plans
    // together expand far less than one such search per plan.
    let per_plan = stats.expanded as f64 / plans as f64;
    assert!(per_plan < 0.1 * (n * n) as f64, "{per_plan} cells expanded per plan of {}", n * n);
    assert!(stats.references < plans / 4, "{} references for {plans} plans", stats.references);
}

/// A cell that opens (impassable on the reference, passable now) invalidates the reference, and
/// the plan through the opening is still found.
#[test]
fn an_opened_wall_is_planned_through() {
    let (w, h) = (30, 20);
    let mut costs = Array2::from_elem((h, w), 4.0);
    for y in 0..h - 1 {
        costs[[y, 15]] = f64::INFINITY;
    }
    let (start, goal) = (Cell::new(0, 0), Cell::new(29, 0));
    let mut replanner = Replanner::new(goal);
    let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
    let around = replanner.plan(&g, start, &[]).unwrap();
    assert_eq!(around, dijkstra(&g, start, goal).unwrap());
    costs[[0, 15]] = 4.0;
    let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
    let through = replanner.plan(&g, start, &around.cells).unwrap();
    assert_eq!(through, dijkstra(&g, start, goal).unwrap());
    assert!(through.cost_j < around.cost_j);
    assert_eq!(replanner.stats().references, 2);
}

/// A robot put far from where it planned last (beyond what the reference settled): the plans
/// from there are still Dijkstra's, on maps that change between them.
#[test]
fn a_robot_moved_beyond_the_reference_plans_right() {
    let n = 40;
    let goal = Cell::new(n - 1, n - 1);
    for seed in 0..20usize {
        let mut costs = Array2::from_shape_fn((n, n), |(y, x)| 1.0 + ((x * 31 + y * 17 + seed * 7) % 5) as f64);
        let mut replanner = Replanner::new(goal);
        let near = Cell::new(n - 6, n - 4);
        let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
        assert_eq!(replanner.plan(&g, near, &[]).unwrap(), dijkstra(&g, near, goal).unwrap());
        for (k, far) in [Cell::new(0, 0), Cell::new(3, n - 1), Cell::new(n - 1, 2)].into_iter().enumerate() {
            // A legal path from there (the optimum before the change) bounds the search.
            let before = GridGraph::from_array(costs.view(), 1.0).unwrap();
            let hint = dijkstra(&before, far, goal).unwrap().cells;
            costs[[k + 5, 9]] *= 0.9;
            let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
            assert_eq!(
                replanner.plan(&g, far, &hint).unwrap(),
                dijkstra(&g, far, goal).unwrap(),
                "seed {seed}, {far:?}"
            );
        }
    }
}

/// A map big enough that its per-cell arrays of `f64` live in their own huge-page mappings
/// (2 MiB and more: the padded costs, the search's costs, the reference's field and costs), of
/// three "classes" of integer costs (full of exact ties) whose costs move as a whole between
/// plans, down and up, as the online loop's do: every plan is still Dijkstra's, cells and bits.
#[test]
fn plans_on_a_map_of_mapped_arrays_are_dijkstras() {
    let n = 520; // (n + 2)² · 8 bytes = 2.18 MB ≥ 2 MiB
    let class = |x: usize, y: usize| (x / 40 + 2 * (y / 60)) % 3;
    let mut level = [4.0, 6.0, 9.0];
    let goal = Cell::new(n - 1, n - 3);
    let mut replanner = Replanner::new(goal);
    let mut here = Cell::new(0, 2);
    let mut hint = Vec::new();
    for (step, (k, factor)) in [(0, 1.0), (1, 0.5), (2, 1.25), (0, 0.75)].into_iter().enumerate() {
        level[k] *= factor;
        let costs = Array2::from_shape_fn((n, n), |(y, x)| level[class(x, y)]);
        let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
        let plan = replanner.plan(&g, here, &hint).unwrap();
        assert_eq!(plan, dijkstra(&g, here, goal).unwrap(), "plan {step}");
        here = plan.cells[40];
        hint = plan.cells[40..].to_vec();
    }
    assert_eq!(replanner.stats().pruned, 4);
}

/// Runs of a row to rewrite between plans, each `(y, x_start, length, value)`.
type Rewrites = Vec<(usize, usize, usize, f64)>;

/// A map's side, costs, rewrites (each with how far the robot moves after it), start and goal.
type Rewritten = (usize, usize, Vec<f64>, Vec<(Rewrites, usize)>, usize, usize);

fn rewritten_scenario() -> impl Strategy<Value = Rewritten> {
    // Rows of up to three chunks of 64 cells, so that a rewrite changes some chunks of a row
    // and not others.
    (60usize..150, 2usize..5, any::<bool>()).prop_flat_map(|(w, h, ties)| {
        let run = (0..h, 0..w, 1usize..80, value(ties));
        (
            Just(w),
            Just(h),
            proptest::collection::vec(value(ties), w * h),
            proptest::collection::vec((proptest::collection::vec(run, 0..4), 0usize..40), 1..8),
            0..w * h,
            0..w * h,
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    /// On a graph rewritten in place between plans (as the online loop's estimator does), where
    /// the replanner passes again only over the chunks a rewrite changed, every plan is a fresh
    /// Dijkstra's on the same costs built afresh, and the rewritten graph is that graph.
    #[test]
    fn plans_on_a_rewritten_graph_are_dijkstras((w, h, mut costs, rewrites, start, goal) in rewritten_scenario()) {
        let goal = Cell::new(goal % w, goal / w);
        let mut here = Cell::new(start % w, start / w);
        let mut replanner = Replanner::new(goal);
        let mut g = graph(w, h, &costs, None);
        let mut previous: Vec<Cell> = Vec::new();
        for (runs, advance) in rewrites {
            let spans: Vec<(usize, usize, usize)> =
                runs.iter().map(|&(y, x0, len, _)| (y, x0, (x0 + len).min(w))).collect();
            for &(y, x0, len, v) in &runs {
                costs[y * w + x0..y * w + (x0 + len).min(w)].fill(v);
            }
            let id = g.id();
            g = g.rewrite_runs(&spans, |y, x0, cells| cells.copy_from_slice(&costs[y * w + x0..y * w + x0 + cells.len()])).unwrap();
            prop_assert_eq!(g.id(), id, "rewritten in place");
            let fresh = graph(w, h, &costs, None);
            prop_assert_eq!(&g, &fresh);
            prop_assert_eq!(g.min_cost_j_per_m().to_bits(), fresh.min_cost_j_per_m().to_bits());
            prop_assert_eq!(g.max_cost_j_per_m().to_bits(), fresh.max_cost_j_per_m().to_bits());
            if let Some(k) = previous.iter().position(|&c| c == here) {
                here = previous[(k + advance).min(previous.len() - 1)];
            }
            let rest: Vec<Cell> = previous.iter().skip_while(|&&c| c != here).copied().collect();
            let got = replanner.plan(&g, here, &rest);
            same(&got, &dijkstra(&fresh, here, goal))?;
            previous = got.map(|p| p.cells).unwrap_or_default();
        }
    }
}

/// A rewrite that is not a span of the grid, or writes a cost a graph refuses, is an error
/// naming it.
#[test]
fn bad_rewrites_are_refused() {
    let g = || graph(70, 3, &[2.0; 210], None);
    let e = g().rewrite_runs(&[(3, 0, 1)], |_, _, c| c.fill(1.0)).unwrap_err();
    assert!(matches!(e, PlanError::BadRun { y: 3, .. }), "{e}");
    assert!(g().rewrite_runs(&[(0, 5, 71)], |_, _, c| c.fill(1.0)).is_err());
    assert!(g().rewrite_runs(&[(0, 6, 5)], |_, _, c| c.fill(1.0)).is_err());
    let e = g().rewrite_runs(&[(1, 60, 70)], |_, _, c| c[7] = -1.0).unwrap_err();
    assert!(matches!(e, PlanError::BadCost { cell: Cell { x: 67, y: 1 }, .. }), "{e}");
    // An empty run changes nothing.
    assert_eq!(g().rewrite_runs(&[(2, 4, 4)], |_, _, c| c.fill(f64::NAN)).unwrap(), g());
}

/// The references are the sweeps' fields where those converge (a smooth map) and reverse
/// Dijkstras where they do not (costs that vary by 1000× from cell to cell, whose optimal paths
/// wander north and south; the sweeps are then not tried again): either way every plan is
/// Dijkstra's.
#[test]
fn references_are_swept_or_searched_and_plans_are_dijkstras() {
    let n = 120;
    let smooth = |x: usize, y: usize| 5.0 + 4.0 * ((x as f64 / 17.0).sin() * (y as f64 / 23.0).cos());
    // A fixed scramble of the cells, costs 1 to 1000 (log-uniform).
    let rough = |x: usize, y: usize| 10f64.powf(3.0 * (((x * 7919 + y * 104_729) % 1009) as f64 / 1009.0));
    for (name, cost, swept) in [("smooth", &smooth as &dyn Fn(usize, usize) -> f64, true), ("rough", &rough, false)] {
        let goal = Cell::new(n - 1, n / 2);
        let mut replanner = Replanner::new(goal);
        let mut here = Cell::new(0, n / 3);
        for step in 0..6 {
            let costs = Array2::from_shape_fn((n, n), |(y, x)| cost(x, y) * (1.0 + 0.2 * ((x / 30 + step) % 3) as f64));
            let g = GridGraph::from_array(costs.view(), 1.0).unwrap();
            let plan = replanner.plan(&g, here, &[]).unwrap();
            assert_eq!(plan, dijkstra(&g, here, goal).unwrap(), "{name}, plan {step}");
            here = plan.cells[plan.cells.len() / 4];
        }
        let stats = replanner.stats();
        assert!(stats.references >= 2, "{name}: {stats:?}");
        assert!(stats.reference_swept > 0, "{name}: the sweeps were tried: {stats:?}");
        assert_eq!(stats.reference_expanded == 0, swept, "{name}: {stats:?}");
        if !swept {
            // Given up once for good: one attempt's worth (four maps and the row that went over).
            assert!(stats.reference_swept <= 4 * n * n + n, "{name}: {stats:?}");
        }
    }
}
