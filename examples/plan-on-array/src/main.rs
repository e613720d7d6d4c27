//! Plans on a 2-D array of costs with `terrawatt-planners` as the only dependency: at most ten
//! lines of planning (`cargo run -p example-plan-on-array`).

use terrawatt_planners::ndarray::Array2;
use terrawatt_planners::{Cell, GridGraph, PlanError, dijkstra};

#[allow(clippy::print_stdout, reason = "an example program prints its result")]
fn main() -> Result<(), PlanError> {
    // 200 rows × 300 columns of 10 J/m, a wall of impassable cells with a gap at the bottom.
    let mut costs = Array2::from_elem((200, 300), 10.0);
    costs.slice_mut(terrawatt_planners::ndarray::s![..180, 150]).fill(f64::INFINITY);
    let graph = GridGraph::from_array(costs.view(), 0.5)?;
    let path = dijkstra(&graph, Cell::new(0, 0), Cell::new(299, 0))?;
    println!("{} cells, {:.1} m, {:.1} J", path.cells.len(), path.length_m, path.cost_j);
    Ok(())
}
