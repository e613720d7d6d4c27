//! The purpose-built exact search: flat `Vec` storage indexed by cell, a binary heap keyed by
//! the bits of non-negative `f64` costs (whose order is the numeric order), no hashing.
//!
//! Ties are broken by cell index, so every search is deterministic.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use terrain::Cell;

use crate::{GridGraph, PlanError};

/// Which end of a query a cell is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// The start cell.
    Start,
    /// The goal cell.
    Goal,
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Start => "start",
            Self::Goal => "goal",
        })
    }
}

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
    cost_j: Vec<f64>,
    next: Vec<u32>,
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

/// A search's result: tentative costs and the predecessor (forward) or successor (reverse)
/// of every reached cell.
struct Field {
    cost_j: Vec<f64>,
    link: Vec<u32>,
}

/// Non-negative `f64` as a key whose integer order is the numeric order (`-0.0` folded to `+0.0`).
#[inline]
fn key(cost_j: f64) -> u64 {
    (cost_j + 0.0).to_bits()
}

/// Best-first search from `source`. `REVERSE` relaxes edges backwards (cost to reach `source`),
/// `ASTAR` adds the lower bound to `target` to the heap key. Stops when `target` is settled.
fn search<const REVERSE: bool, const ASTAR: bool>(
    graph: &GridGraph,
    source: usize,
    target: Option<usize>,
    floor_j_per_m: f64,
) -> Field {
    let n = graph.cell_count();
    let width = graph.width();
    let mut cost_j = vec![f64::INFINITY; n];
    let mut link = vec![NONE; n];
    let mut closed = vec![false; n];
    let mut heap = BinaryHeap::with_capacity(1024);
    cost_j[source] = 0.0;
    #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks cell_count < u32::MAX")]
    heap.push(Reverse((key(0.0), source as u32)));
    let goal = target.unwrap_or(source);
    while let Some(Reverse((_, u))) = heap.pop() {
        let u = u as usize;
        if closed[u] {
            continue;
        }
        closed[u] = true;
        if Some(u) == target {
            break;
        }
        let g_u = cost_j[u];
        let (x, y) = (u % width, u / width);
        for k in 0..8 {
            let Some(m) = graph.step_at(x, y, k) else { continue };
            let v = m.to;
            if closed[v] {
                continue;
            }
            let w = if REVERSE {
                graph.energy_index_j(v, u, m.length_m)
            } else {
                graph.energy_index_j(u, v, m.length_m)
            };
            let g_v = g_u + w;
            if g_v < cost_j[v] {
                cost_j[v] = g_v;
                #[allow(clippy::cast_possible_truncation, reason = "GridGraph::new checks cell_count < u32::MAX")]
                {
                    link[v] = u as u32;
                    let f = if ASTAR { g_v + graph.lower_bound_j(floor_j_per_m, v, goal) } else { g_v };
                    heap.push(Reverse((key(f), v as u32)));
                }
            }
        }
    }
    Field { cost_j, link }
}

fn check_endpoint(graph: &GridGraph, cell: Cell, which: Endpoint) -> Result<usize, PlanError> {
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

fn forward_path(graph: &GridGraph, field: &Field, start: Cell, goal: Cell, s: usize, t: usize) -> Result<Path, PlanError> {
    if !field.cost_j[t].is_finite() {
        return Err(PlanError::Unreachable { start, goal });
    }
    let mut rev = vec![t];
    let mut i = t;
    while i != s {
        i = field.link[i] as usize;
        rev.push(i);
    }
    let cells = rev.into_iter().rev().map(|i| graph.cell_at(i)).collect();
    finish_path(graph, cells)
}

/// Optimal path from `start` to `goal` by Dijkstra's algorithm, stopping as soon as the goal is
/// settled.
pub fn dijkstra(graph: &GridGraph, start: Cell, goal: Cell) -> Result<Path, PlanError> {
    let s = check_endpoint(graph, start, Endpoint::Start)?;
    let t = check_endpoint(graph, goal, Endpoint::Goal)?;
    let field = search::<false, false>(graph, s, Some(t), 0.0);
    forward_path(graph, &field, start, goal, s, t)
}

/// Optimal path from `start` to `goal` by A* with a consistent heuristic: the smallest cost per
/// metre on the map times the octile distance (plus, with gravity, the climb `m·g·Δh`, clamped
/// at 0). Same cost as [`dijkstra`]; fewer cells expanded when costs vary little.
pub fn astar(graph: &GridGraph, start: Cell, goal: Cell) -> Result<Path, PlanError> {
    let s = check_endpoint(graph, start, Endpoint::Start)?;
    let t = check_endpoint(graph, goal, Endpoint::Goal)?;
    let floor = graph.costs_j_per_m().iter().copied().filter(|c| c.is_finite()).fold(f64::INFINITY, f64::min);
    let field = search::<false, true>(graph, s, Some(t), floor);
    forward_path(graph, &field, start, goal, s, t)
}

/// The optimal cost from every cell to `goal` (one reverse Dijkstra over the whole graph; with
/// gravity the edges are walked backwards so the field is the cost *to* the goal).
pub fn cost_to_go(graph: &GridGraph, goal: Cell) -> Result<CostToGo, PlanError> {
    let t = check_endpoint(graph, goal, Endpoint::Goal)?;
    let Field { cost_j, link } = search::<true, false>(graph, t, None, 0.0);
    Ok(CostToGo { goal, width: graph.width(), cost_j, next: link })
}

