//! The planners against independent truths: a brute-force Bellman–Ford over an edge list built
//! here from method.md §2 (not from the crate's move rule), petgraph's algorithms on the
//! implicit grid, and hand-computed slope cases.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]

use approx::relative_eq;
use petgraph::visit::EdgeRef;
use proptest::prelude::*;
use terrawatt_energy::{EnergyGrid, STANDARD_GRAVITY_M_PER_S2};
use terrawatt_planners::{Endpoint, FrontierKind, GridGraph, PlanError, astar, cost_to_go, cost_to_go_with, dijkstra};
use terrawatt_terrain::{Cell, Grid};

/// A small world: costs (J/m, inf = impassable), optional (elevation, mass), cell size.
#[derive(Debug, Clone)]
struct World {
    width: usize,
    height: usize,
    costs: Vec<f64>,
    gravity: Option<(Vec<f64>, f64)>,
    cell_size_m: f64,
}

impl World {
    fn graph(&self) -> GridGraph {
        let energy = EnergyGrid::new(Grid::from_vec(self.width, self.height, self.costs.clone()).unwrap()).unwrap();
        let g = GridGraph::new(&energy, self.cell_size_m).unwrap();
        match &self.gravity {
            None => g,
            Some((h, m)) => g.with_elevation(&Grid::from_vec(self.width, self.height, h.clone()).unwrap(), *m).unwrap(),
        }
    }

    fn idx(&self, x: usize, y: usize) -> usize {
        y * self.width + x
    }

    fn passable(&self, x: usize, y: usize) -> bool {
        self.costs[self.idx(x, y)].is_finite()
    }

    /// Every legal directed move `(a, b, energy_j)`, written from the specification.
    fn edges(&self) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::new();
        for ay in 0..self.height {
            for ax in 0..self.width {
                for by in ay.saturating_sub(1)..(ay + 2).min(self.height) {
                    for bx in ax.saturating_sub(1)..(ax + 2).min(self.width) {
                        if let Some(e) = self.move_energy(ax, ay, bx, by) {
                            out.push((self.idx(ax, ay), self.idx(bx, by), e));
                        }
                    }
                }
            }
        }
        out
    }

    /// Energy of the move (ax, ay) → (bx, by) if it is legal.
    fn move_energy(&self, ax: usize, ay: usize, bx: usize, by: usize) -> Option<f64> {
        let (dx, dy) = (ax.abs_diff(bx), ay.abs_diff(by));
        if dx > 1 || dy > 1 || (dx == 0 && dy == 0) || !self.passable(ax, ay) || !self.passable(bx, by) {
            return None;
        }
        if dx == 1 && dy == 1 && !(self.passable(bx, ay) && self.passable(ax, by)) {
            return None;
        }
        let d = if dx + dy == 2 { self.cell_size_m * 2f64.sqrt() } else { self.cell_size_m };
        let (ea, eb) = (self.costs[self.idx(ax, ay)], self.costs[self.idx(bx, by)]);
        Some(match &self.gravity {
            None => (ea + eb) / 2.0 * d,
            Some((h, m)) => {
                let dh = h[self.idx(bx, by)] - h[self.idx(ax, ay)];
                let l = (d * d + dh * dh).sqrt();
                ((ea + eb) / 2.0 * l + m * STANDARD_GRAVITY_M_PER_S2 * dh).max(0.0)
            }
        })
    }

    /// Bellman–Ford from `source`: cost to every cell (`reverse`: cost from every cell to `source`).
    fn bellman_ford(&self, source: usize, reverse: bool) -> Vec<f64> {
        let edges = self.edges();
        let mut dist = vec![f64::INFINITY; self.costs.len()];
        dist[source] = 0.0;
        for _ in 0..self.costs.len() {
            let mut changed = false;
            for &(a, b, w) in &edges {
                let (from, to) = if reverse { (b, a) } else { (a, b) };
                if dist[from] + w < dist[to] {
                    dist[to] = dist[from] + w;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        dist
    }

    /// Checks that `cells` is a legal trajectory from start to goal and returns its energy.
    fn check_path(&self, cells: &[Cell], start: Cell, goal: Cell) -> Result<f64, String> {
        if cells.first() != Some(&start) || cells.last() != Some(&goal) {
            return Err(format!("path does not run from {start} to {goal}: {cells:?}"));
        }
        let mut total = 0.0;
        for w in cells.windows(2) {
            total += self
                .move_energy(w[0].x, w[0].y, w[1].x, w[1].y)
                .ok_or_else(|| format!("illegal move {} → {}", w[0], w[1]))?;
        }
        Ok(total)
    }
}

fn cost() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(f64::INFINITY),
        1 => Just(0.0),
        6 => 0.5f64..100.0,
    ]
}

fn world(gravity: bool) -> impl Strategy<Value = World> {
    let dims = prop_oneof![
        1 => (Just(1usize), 1usize..12),
        1 => (1usize..12, Just(1usize)),
        4 => (1usize..8, 1usize..8),
    ];
    (dims, prop_oneof![Just(1.0), 0.1f64..5.0]).prop_flat_map(move |((w, h), s)| {
        let n = w * h;
        let grav = if gravity {
            (proptest::collection::vec(-3.0f64..3.0, n), 0.0f64..30.0).prop_map(Some).boxed()
        } else {
            Just(None).boxed()
        };
        (proptest::collection::vec(cost(), n), grav).prop_map(move |(costs, gravity)| World {
            width: w,
            height: h,
            costs,
            gravity,
            cell_size_m: s,
        })
    })
}

fn world_and_query(gravity: bool) -> impl Strategy<Value = (World, Cell, Cell)> {
    world(gravity).prop_flat_map(|w| {
        let (width, height) = (w.width, w.height);
        (Just(w), 0..width, 0..height, 0..width, 0..height)
            .prop_map(|(w, sx, sy, gx, gy)| (w, Cell::new(sx, sy), Cell::new(gx, gy)))
    })
}

/// The planners' answer for one query against Bellman–Ford.
fn check_query(w: &World, start: Cell, goal: Cell) -> Result<(), TestCaseError> {
    let graph = w.graph();
    let (s, t) = (w.idx(start.x, start.y), w.idx(goal.x, goal.y));
    let truth = w.bellman_ford(s, false)[t];
    let results = [("dijkstra", dijkstra(&graph, start, goal)), ("astar", astar(&graph, start, goal))];
    for (name, result) in results {
        match result {
            Ok(path) => {
                let walked = w.check_path(&path.cells, start, goal).map_err(TestCaseError::fail)?;
                prop_assert!(
                    relative_eq!(walked, path.cost_j, epsilon = 1e-9, max_relative = 1e-9),
                    "{name}: path sums to {walked}, reported {}",
                    path.cost_j
                );
                prop_assert!(
                    relative_eq!(path.cost_j, truth, epsilon = 1e-9, max_relative = 1e-9),
                    "{name}: cost {} vs Bellman–Ford {truth}",
                    path.cost_j
                );
            }
            Err(PlanError::Impassable { which: Endpoint::Start, .. }) => prop_assert!(!w.passable(start.x, start.y)),
            Err(PlanError::Impassable { which: Endpoint::Goal, .. }) => {
                prop_assert!(w.passable(start.x, start.y) && !w.passable(goal.x, goal.y));
            }
            Err(PlanError::Unreachable { .. }) => {
                prop_assert!(truth.is_infinite(), "{name}: unreachable but BF {truth}")
            }
            Err(e) => return Err(TestCaseError::fail(format!("{name}: unexpected error {e}"))),
        }
    }
    Ok(())
}

/// The cost-to-go field against a reverse Bellman–Ford, and the paths it yields.
fn check_field(w: &World, goal: Cell) -> Result<(), TestCaseError> {
    let graph = w.graph();
    let Ok(field) = cost_to_go(&graph, goal) else {
        prop_assert!(!w.passable(goal.x, goal.y));
        return Ok(());
    };
    let truth = w.bellman_ford(w.idx(goal.x, goal.y), true);
    for (i, &t) in truth.iter().enumerate() {
        let cell = Cell::new(i % w.width, i / w.width);
        let got = field.cost_j(cell).unwrap();
        prop_assert!(relative_eq!(got, t, epsilon = 1e-9, max_relative = 1e-9), "cost-to-go at {cell}: {got} vs {t}");
        if t.is_finite() {
            let path = field.path_from(&graph, cell).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let walked = w.check_path(&path.cells, cell, goal).map_err(TestCaseError::fail)?;
            prop_assert!(
                relative_eq!(walked, t, epsilon = 1e-9, max_relative = 1e-9),
                "path from {cell} costs {walked}, field says {t}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn flat_search_equals_bellman_ford((w, start, goal) in world_and_query(false)) {
        check_query(&w, start, goal)?;
    }

    #[test]
    fn slope_search_equals_bellman_ford((w, start, goal) in world_and_query(true)) {
        check_query(&w, start, goal)?;
    }

    #[test]
    fn cost_to_go_equals_reverse_bellman_ford((w, _, goal) in world_and_query(true)) {
        check_field(&w, goal)?;
    }

    #[test]
    fn flat_cost_to_go_equals_bellman_ford((w, _, goal) in world_and_query(false)) {
        check_field(&w, goal)?;
    }

    #[test]
    fn petgraph_agrees_with_purpose_built((w, start, goal) in world_and_query(true)) {
        let graph = w.graph();
        let (s, t) = (w.idx(start.x, start.y), w.idx(goal.x, goal.y));
        prop_assume!(w.passable(start.x, start.y) && w.passable(goal.x, goal.y));
        // The implicit graph's edge list is exactly the specification's.
        let mut mine: Vec<_> = petgraph::visit::IntoEdgeReferences::edge_references(&graph)
            .map(|e| (e.source(), e.target(), *e.weight()))
            .collect();
        let mut spec = w.edges();
        mine.sort_by_key(|e| (e.0, e.1));
        spec.sort_by_key(|e| (e.0, e.1));
        prop_assert_eq!(mine.len(), spec.len());
        for (a, b) in mine.iter().zip(&spec) {
            prop_assert!(a.0 == b.0 && a.1 == b.1 && relative_eq!(a.2, b.2, epsilon = 1e-9, max_relative = 1e-9), "{a:?} vs {b:?}");
        }
        let scores = petgraph::algo::dijkstra(&graph, s, None, |e| *e.weight());
        let fast = dijkstra(&graph, start, goal);
        match (scores.get(&t), &fast) {
            (Some(c), Ok(p)) => prop_assert!(relative_eq!(*c, p.cost_j, epsilon = 1e-9, max_relative = 1e-9), "petgraph dijkstra {c} vs {}", p.cost_j),
            (None, Err(PlanError::Unreachable { .. })) => {}
            other => return Err(TestCaseError::fail(format!("disagree: {other:?}"))),
        }
        let floor = w.costs.iter().copied().filter(|c| c.is_finite()).fold(f64::INFINITY, f64::min);
        let (gx, gy) = (goal.x, goal.y);
        let cell_size = w.cell_size_m;
        let width = w.width;
        let gravity = w.gravity.clone();
        let heuristic = |v: usize| {
            let (dx, dy) = ((v % width).abs_diff(gx), (v / width).abs_diff(gy));
            let octile = cell_size * ((2f64.sqrt() - 1.0) * dx.min(dy) as f64 + dx.max(dy) as f64);
            match &gravity {
                None => floor * octile,
                Some((h, m)) => (floor * octile + m * STANDARD_GRAVITY_M_PER_S2 * (h[t] - h[v])).max(0.0),
            }
        };
        let pg = petgraph::algo::astar(&graph, s, |v| v == t, |e| *e.weight(), heuristic);
        match (pg, &fast) {
            (Some((c, nodes)), Ok(p)) => {
                prop_assert!(relative_eq!(c, p.cost_j, epsilon = 1e-9, max_relative = 1e-9), "petgraph astar {c} vs {}", p.cost_j);
                let cells: Vec<Cell> = nodes.iter().map(|&i| graph.cell_at(i)).collect();
                let walked = w.check_path(&cells, start, goal).map_err(TestCaseError::fail)?;
                prop_assert!(relative_eq!(walked, c, epsilon = 1e-9, max_relative = 1e-9));
            }
            (None, Err(PlanError::Unreachable { .. })) => {}
            other => return Err(TestCaseError::fail(format!("astar disagree: {other:?}"))),
        }
    }
}

/// Where a cell has several equally cheap next moves, a cost-to-go field links it to the first
/// in the order E, W, S, N, SE, NE, SW, NW (as `cost_to_go_with` documents), on every frontier
/// that computes a field. On uniform costs the cell (0, 0) reaches the goal (2, 1) as cheaply
/// east then south-east as south-east then east (the same two sums, added in either order).
#[test]
fn a_tie_links_to_the_first_direction() {
    let graph = GridGraph::new(&EnergyGrid::uniform(5, 4, 10.0).unwrap(), 1.0).unwrap();
    let (start, goal) = (Cell::new(0, 0), Cell::new(2, 1));
    for kind in [FrontierKind::Auto, FrontierKind::Binary, FrontierKind::Radix] {
        let field = cost_to_go_with(&graph, goal, kind).unwrap();
        let path = field.path_from(&graph, start).unwrap();
        assert_eq!(path.cells, vec![start, Cell::new(1, 0), goal], "{kind:?}");
        // The other way costs exactly as much: a tie, not a cheaper move.
        let other = graph.path_energy_j(&[start, Cell::new(1, 1), goal]).unwrap().0;
        assert_eq!(other.to_bits(), path.cost_j.to_bits(), "{kind:?}");
    }
}

#[test]
fn no_corner_cutting() {
    // . #
    // . .   the diagonal (0,0)→(1,1) touches the impassable (1,0): the path must go round.
    let w = World { width: 2, height: 2, costs: vec![1.0, f64::INFINITY, 1.0, 1.0], gravity: None, cell_size_m: 1.0 };
    let p = dijkstra(&w.graph(), Cell::new(0, 0), Cell::new(1, 1)).unwrap();
    assert_eq!(p.cells, vec![Cell::new(0, 0), Cell::new(0, 1), Cell::new(1, 1)]);
    assert!(relative_eq!(p.cost_j, 2.0, epsilon = 1e-9, max_relative = 1e-9));
    assert!(relative_eq!(p.length_m, 2.0, epsilon = 1e-9, max_relative = 1e-9));
    let e = w.graph().path_energy_j(&[Cell::new(0, 0), Cell::new(1, 1)]).unwrap_err();
    assert!(e.to_string().contains("cuts the corner"), "{e}");
}

#[test]
fn slope_directed_and_clamped_by_hand() {
    // A 3×1 strip, cell size 4 m, e = 10 J/m everywhere, heights 0, 3, 0 m, mass 2 kg.
    // Uphill 0 → 1: ℓ = 5 m, 10·5 + 2·g·3 = 50 + 58.84 = 108.84 J.
    // Downhill 1 → 2: 50 − 58.84 < 0, clamped to 0 J.
    let g = STANDARD_GRAVITY_M_PER_S2;
    let w = World {
        width: 3,
        height: 1,
        costs: vec![10.0; 3],
        gravity: Some((vec![0.0, 3.0, 0.0], 2.0)),
        cell_size_m: 4.0,
    };
    let graph = w.graph();
    let (up, d) = graph.move_energy_j(Cell::new(0, 0), Cell::new(1, 0)).unwrap();
    assert!(relative_eq!(up, 50.0 + 6.0 * g, epsilon = 1e-9, max_relative = 1e-9), "{up}");
    assert!(relative_eq!(d, 4.0, epsilon = 1e-9, max_relative = 1e-9));
    let (down, _) = graph.move_energy_j(Cell::new(1, 0), Cell::new(2, 0)).unwrap();
    assert!(relative_eq!(down, 0.0, epsilon = 1e-9, max_relative = 1e-9), "{down}");
    // The whole crossing costs the climb only; the flat graph would say 80 J.
    let p = dijkstra(&graph, Cell::new(0, 0), Cell::new(2, 0)).unwrap();
    assert!(relative_eq!(p.cost_j, 50.0 + 6.0 * g, epsilon = 1e-9, max_relative = 1e-9), "{}", p.cost_j);
    assert!(relative_eq!(p.length_m, 8.0, epsilon = 1e-9, max_relative = 1e-9));
    // Directed: reversing gives the same here by symmetry, but from the summit both ways are free.
    let back = dijkstra(&graph, Cell::new(1, 0), Cell::new(0, 0)).unwrap();
    assert!(relative_eq!(back.cost_j, 0.0, epsilon = 1e-9, max_relative = 1e-9));
    let field = cost_to_go(&graph, Cell::new(2, 0)).unwrap();
    assert!(relative_eq!(field.cost_j(Cell::new(1, 0)).unwrap(), 0.0, epsilon = 1e-9, max_relative = 1e-9));
    assert!(relative_eq!(field.cost_j(Cell::new(0, 0)).unwrap(), 50.0 + 6.0 * g, epsilon = 1e-9, max_relative = 1e-9));
}

#[test]
fn slope_changes_the_best_path() {
    // 3×3, flat costs equal; a 2 m hill in the centre. Flat: straight through the centre
    // (two straight moves, 20 J). With gravity, going over the hill costs the climb, so the path
    // goes round it through a corner cell at the same height as the ends.
    let mut h = vec![0.0; 9];
    h[4] = 2.0;
    let w = World { width: 3, height: 3, costs: vec![10.0; 9], gravity: Some((h, 5.0)), cell_size_m: 1.0 };
    let p = dijkstra(&w.graph(), Cell::new(0, 1), Cell::new(2, 1)).unwrap();
    assert!(!p.cells.contains(&Cell::new(1, 1)), "{:?}", p.cells);
    let flat = World { gravity: None, ..w.clone() };
    let q = dijkstra(&flat.graph(), Cell::new(0, 1), Cell::new(2, 1)).unwrap();
    assert_eq!(q.cells, vec![Cell::new(0, 1), Cell::new(1, 1), Cell::new(2, 1)]);
}

fn check_error(w: &World, start: Cell, goal: Cell, expected: &str) {
    let e = dijkstra(&w.graph(), start, goal).unwrap_err();
    assert!(e.to_string().contains(expected), "{e}");
    let e2 = astar(&w.graph(), start, goal).unwrap_err();
    assert_eq!(e, e2);
}

#[test]
fn bad_queries_are_typed_errors() {
    let inf = f64::INFINITY;
    // 3×3 with a wall in column 1.
    let w = World {
        width: 3,
        height: 3,
        costs: vec![1.0, inf, 1.0, 1.0, inf, 1.0, 1.0, inf, 1.0],
        gravity: None,
        cell_size_m: 1.0,
    };
    check_error(&w, Cell::new(3, 0), Cell::new(0, 0), "start cell (3, 0) is outside the 3×3 grid");
    check_error(&w, Cell::new(0, 0), Cell::new(0, 9), "goal cell (0, 9) is outside");
    check_error(&w, Cell::new(1, 0), Cell::new(0, 0), "start cell (1, 0) is impassable");
    check_error(&w, Cell::new(0, 0), Cell::new(1, 2), "goal cell (1, 2) is impassable");
    check_error(&w, Cell::new(0, 0), Cell::new(2, 2), "cannot be reached");
    assert!(matches!(cost_to_go(&w.graph(), Cell::new(1, 1)), Err(PlanError::Impassable { .. })));
}

#[test]
fn start_equals_goal() {
    let w = World { width: 2, height: 2, costs: vec![3.0; 4], gravity: None, cell_size_m: 1.0 };
    let p = dijkstra(&w.graph(), Cell::new(1, 1), Cell::new(1, 1)).unwrap();
    assert_eq!(p.cells, vec![Cell::new(1, 1)]);
    assert!(
        relative_eq!(p.cost_j, 0.0, epsilon = 1e-9, max_relative = 1e-9)
            && relative_eq!(p.length_m, 0.0, epsilon = 1e-9, max_relative = 1e-9)
    );
}

#[test]
fn graph_rejects_bad_parameters() {
    let e = EnergyGrid::uniform(2, 2, 1.0).unwrap();
    assert!(matches!(GridGraph::new(&e, 0.0), Err(PlanError::BadCellSize(_))));
    assert!(matches!(GridGraph::new(&e, f64::NAN), Err(PlanError::BadCellSize(_))));
    let g = GridGraph::new(&e, 1.0).unwrap();
    let wrong = Grid::filled(3, 2, 0.0).unwrap();
    assert!(matches!(g.clone().with_elevation(&wrong, 1.0), Err(PlanError::ElevationShape { .. })));
    let ok = Grid::filled(2, 2, 0.0).unwrap();
    assert!(matches!(g.with_elevation(&ok, -1.0), Err(PlanError::BadMass(_))));
}

/// A map big enough for `cost_to_go` to run on several threads (≥ 262 144 cells): the same
/// field, costs and links, in pools of 1, 2 and 3 threads, the binary heap's (which never runs
/// in parallel) on the same costs, and paths from it that cost what it says; with three cost
/// values (the threads' buckets as wide as the serial search's) and with whole costs from 1 to
/// 100 (about ten times as wide: moves that land in their own bucket).
#[test]
fn cost_to_go_is_the_same_at_any_thread_count() {
    cost_to_go_on_threads(|hash| [4.0, 6.0, 10.0][(hash >> 40) as usize % 3]);
    cost_to_go_on_threads(|hash| 1.0 + ((hash >> 40) % 100) as f64);
}

fn cost_to_go_on_threads(cost: impl Fn(u64) -> f64) {
    let (w, h) = (520, 510);
    // Costs from a fixed hash (exact ties everywhere), walls with gaps and one walled-in pocket
    // around (402, 102).
    let costs: Vec<f64> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let hash = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            let pocket =
                (400..=404).contains(&x) && (100..=104).contains(&y) && (x == 400 || x == 404 || y == 100 || y == 104);
            if (x % 50 == 25 && y % 90 >= 30) || (y % 70 == 35 && x % 110 >= 30) || pocket {
                f64::INFINITY
            } else {
                cost(hash)
            }
        })
        .collect();
    let graph = GridGraph::new(&EnergyGrid::new(Grid::from_vec(w, h, costs).unwrap()).unwrap(), 0.5).unwrap();
    for goal in [Cell::new(260, 255), Cell::new(3, 2), Cell::new(519, 400)] {
        let fields: Vec<_> = [1, 2, 3]
            .into_iter()
            .map(|threads| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| cost_to_go(&graph, goal).unwrap())
            })
            .collect();
        // `assert!`, not `assert_eq!`: a failure would print 265 000 costs.
        assert!(fields[1] == fields[0], "2 threads against 1, goal {goal}");
        assert!(fields[2] == fields[0], "3 threads against 1, goal {goal}");
        let binary =
            terrawatt_planners::cost_to_go_with(&graph, goal, terrawatt_planners::FrontierKind::Binary).unwrap();
        assert!(binary == fields[1], "the binary heap's field, goal {goal}");
        // (402, 102) is walled in: no path, in the field as in Dijkstra.
        for start in [Cell::new(0, 0), Cell::new(402, 102), Cell::new(120, 40), Cell::new(519, 509)] {
            let field_j = fields[1].cost_j(start).unwrap();
            let Ok(path) = fields[1].path_from(&graph, start) else {
                assert!(field_j.is_infinite() && dijkstra(&graph, start, goal).is_err(), "from {start} to {goal}");
                continue;
            };
            // Summed from the start rather than folded from the goal: equal up to rounding.
            assert!(relative_eq!(path.cost_j, field_j, max_relative = 1e-12), "from {start} to {goal}");
            assert!(relative_eq!(path.cost_j, dijkstra(&graph, start, goal).unwrap().cost_j, max_relative = 1e-12));
        }
    }
}
