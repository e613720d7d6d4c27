//! Exact search on the 8-connected grid graph of method.md §2, for any cost field in J/m.
//!
//! Main types: [`GridGraph`] (implicit: no edge is stored; flat or with the directed gravity
//! term; no corner cutting; cells with a non-finite cost are never entered), [`Path`] and
//! [`CostToGo`]. Searches: [`dijkstra`] (single pair, early exit), [`astar`] (admissible,
//! consistent heuristic: floor cost × octile distance, plus the climb with gravity) and
//! [`cost_to_go`] (the whole field to a goal, on the threads of the current rayon pool where the
//! map is large: the same field at any thread count); [`Replanner`] returns [`dijkstra`]'s path again and
//! again on a map that changes between plans (the online loop), from far fewer cells. They are
//! the fast path: flat storage indexed by cell (on huge pages where the kernel gives them),
//! Dinitz/Dial buckets or a radix heap, no hashing, deterministic.
//!
//! The graph also implements petgraph's visit traits ([`petgraph_visit`]), so
//! `petgraph::algo::dijkstra` and `astar` run on it without materialising edges; the tests check
//! that they agree and the benchmarks compare them (docs/benchmarks.md).
//!
//! This crate plans on costs it is given; it does not estimate them and reads no files.
//!
//! Plan on an array of costs (J/m, rows × columns, `inf` = impassable), and the whole cost-to-go
//! field to the goal:
//!
//! ```
//! use terrawatt_planners::ndarray::Array2;
//! use terrawatt_planners::{Cell, GridGraph, cost_to_go, dijkstra};
//!
//! let mut costs = Array2::from_elem((20, 30), 10.0);
//! costs.column_mut(15).iter_mut().take(18).for_each(|c| *c = f64::INFINITY); // a wall, open at the bottom
//! let graph = GridGraph::from_array(costs.view(), 1.0)?;
//! let path = dijkstra(&graph, Cell::new(0, 0), Cell::new(29, 0))?;
//! let field = cost_to_go(&graph, Cell::new(29, 0))?;
//! assert_eq!(field.cost_j(Cell::new(0, 0)), Some(path.cost_j));
//! assert_eq!(field.view().dim(), (20, 30));
//! # Ok::<(), terrawatt_planners::PlanError>(())
//! ```

mod error;
mod frontier;
mod graph;
mod link;
mod moves;
mod pages;
pub mod petgraph_visit;
mod radix_heap;
mod replan;
mod search;
mod stripes;
mod sweep;

pub use error::{Endpoint, PlanError};
pub use graph::GridGraph;
pub use replan::{ReplanStats, Replanner};
pub use search::{CostToGo, FrontierKind, Path, astar, cost_to_go, cost_to_go_with, dijkstra, dijkstra_with};
pub use terrawatt_energy::EnergyGrid;
pub use terrawatt_terrain::{Cell, Grid, ndarray};
