//! The online loop of method.md §6 over any [`CostEstimator`]: one robot ([`run_episode`]) or a
//! fleet sharing one estimate ([`run_fleet`]), with the memory of what driving showed when the
//! robot's map is wrong.

use terrawatt_energy::EnergyGrid;
use terrawatt_planners::{GridGraph, PlanError};
use terrawatt_terrain::{Cell, Grid};

use crate::{CostEstimator, NavError, Sensor, World};

/// Parameters of the loop (what the robot measures is the [`Sensor`]'s business).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopParams {
    /// Replan after entering this many never-measured cells (the paper's `m`, >= 1).
    pub replan_every: usize,
    /// Give up after this many moves (`None`: 20 × the number of cells).
    pub max_steps: Option<usize>,
    /// Whether to keep a copy of the planning map at every replan (for figures).
    pub snapshots: Snapshots,
}

impl LoopParams {
    /// Replan every `replan_every` new cells, the default step bound, no snapshots.
    pub fn every(replan_every: usize) -> Self {
        Self { replan_every, max_steps: None, snapshots: Snapshots::Skip }
    }
}

/// Whether an episode keeps the planning map of every replan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Snapshots {
    /// Keep none (the default; the maps are big).
    #[default]
    Skip,
    /// Keep each replan's planning map and plan, and the estimate at the goal.
    Record,
}

/// The planning map at one replan.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Index into [`Episode::cells`] of the cell the plan started from.
    pub at_step: usize,
    /// The costs planned on, J/m.
    pub costs: Grid<f64>,
    /// The plan made from there.
    pub plan: Vec<Cell>,
}

/// One run from start to goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// The driven trajectory, start to goal inclusive.
    pub cells: Vec<Cell>,
    /// Its ground-truth energy, J: the sum of its moves' energies on the truth.
    pub energy_j: f64,
    /// Its horizontal length, m.
    pub length_m: f64,
    /// How many plans were made.
    pub replans: usize,
    /// How many distinct cells were measured.
    pub measured_cells: usize,
    /// The planning maps at every replan and, last, the estimate at the goal, if recorded.
    pub snapshots: Vec<Snapshot>,
    /// How its plans were searched ([`terrawatt_planners::Replanner`]): cells expanded, reference
    /// fields computed (the fallback plans through believed-impassable cells are not counted).
    pub search: terrawatt_planners::ReplanStats,
}

/// Runs the online loop: plan on the estimate from the current cell (Dijkstra), follow the plan
/// until `replan_every` never-measured cells have been entered or the goal is reached, give the
/// leg's measurements from `sensor` (e.g. [`crate::NoisyTruth`]: truth + seeded Gaussian noise)
/// to the estimate, replan. This is [`run_fleet`] with one robot.
pub fn run_episode(
    world: &World,
    start: Cell,
    goal: Cell,
    estimator: &mut dyn CostEstimator,
    sensor: &mut dyn Sensor,
    params: &LoopParams,
) -> Result<Episode, NavError> {
    let mut episodes = run_fleet(world, &[(start, goal)], estimator, sensor, params)?;
    episodes.pop().ok_or(NavError::NoRobot)
}

/// What driving has shown about the map, for when the robot's map is wrong (segmentation
/// errors): cells found impassable on the way (never planned again), cells a robot stands or
/// stood on and the goals (passable whatever the map says), and the last measured cost of each
/// cell (what a cell the map calls impassable is planned at once a robot stood on it).
struct WhatDrivingShowed {
    found_blocked: Grid<bool>,
    known_passable: Grid<bool>,
    last_measured: Grid<f64>,
    /// The cells set in `found_blocked` and in `known_passable` (row-major indices), so that
    /// checking a planning map against them costs the cells driven, not the map.
    marked: Vec<usize>,
}

impl WhatDrivingShowed {
    fn new(width: usize, height: usize) -> Result<Self, NavError> {
        Ok(Self {
            found_blocked: Grid::filled(width, height, false)?,
            known_passable: Grid::filled(width, height, false)?,
            last_measured: Grid::filled(width, height, f64::NAN)?,
            marked: Vec::new(),
        })
    }

    /// Marks a cell blocked; whether it was news.
    fn block(&mut self, cell: Cell) -> bool {
        let news = self.found_blocked.get_mut(cell).is_some_and(|b| !std::mem::replace(b, true));
        if news {
            self.marked.push(cell.y * self.found_blocked.width() + cell.x);
        }
        news
    }

    fn passable(&mut self, cell: Cell) {
        if let Some(p) = self.known_passable.get_mut(cell)
            && !std::mem::replace(p, true)
        {
            self.marked.push(cell.y * self.known_passable.width() + cell.x);
        }
    }

    fn measured(&mut self, cell: Cell, energy_j_per_m: f64) {
        if let Some(v) = self.last_measured.get_mut(cell) {
            *v = energy_j_per_m;
        }
    }

    /// The planning graph corrected by what driving showed; returned unchanged (no copy) when
    /// nothing contradicts it.
    fn correct(&self, graph: GridGraph) -> Result<GridGraph, NavError> {
        let (found_blocked, known_passable) = (self.found_blocked.as_slice(), self.known_passable.as_slice());
        let width = self.found_blocked.width();
        let finite = |k: usize| graph.cost_j_per_m(Cell::new(k % width, k / width)).is_some_and(f64::is_finite);
        let contradicted = |k: usize| (found_blocked[k] && finite(k)) || (known_passable[k] && !finite(k));
        // Only a marked cell can contradict the map.
        if !self.marked.iter().any(|&k| contradicted(k)) {
            return Ok(graph);
        }
        let mut grid = graph.costs();
        let dearest = grid.as_slice().iter().copied().filter(|v| v.is_finite()).fold(f64::NAN, f64::max);
        for (k, v) in grid.as_mut_slice().iter_mut().enumerate() {
            if found_blocked[k] {
                *v = f64::INFINITY;
            } else if known_passable[k] && !v.is_finite() {
                *v = [self.last_measured.as_slice()[k], dearest, 1.0]
                    .into_iter()
                    .find(|x| x.is_finite() && *x >= 0.0)
                    .unwrap_or(1.0);
            }
        }
        Ok(GridGraph::new(&EnergyGrid::new(grid)?, graph.cell_size_m())?)
    }

    /// The planning map with every impassable cell not yet found so by a robot made passable
    /// at ten times the dearest finite cost.
    fn relax_unconfirmed(&self, costs: &EnergyGrid) -> Result<EnergyGrid, NavError> {
        let dearest = costs.as_slice().iter().copied().filter(|v| v.is_finite()).fold(1.0, f64::max);
        let mut grid = costs.grid().clone();
        for (v, &b) in grid.as_mut_slice().iter_mut().zip(self.found_blocked.as_slice()) {
            if !v.is_finite() && !b {
                *v = 10.0 * dearest;
            }
        }
        Ok(EnergyGrid::new(grid)?)
    }
}

/// Runs `robots` (start, goal) pairs at once, all sharing one estimator (method.md's "several
/// robots sharing measurements"): in every round each robot still driving plans on the shared
/// estimate (Dijkstra from its current cell) and follows the plan until it has entered
/// `replan_every` cells that no robot had measured, or its goal; after each leg the sensor
/// turns it into measurements, and all the round's measurements update the estimator together.
/// Static estimators plan once per robot and follow the plan to the goal. Returns one episode
/// per robot, its energy summed on the truth move by move. A step bound (default 20 × cells per
/// robot) and unreachable goals end with an error.
///
/// When the estimator's map is wrong about passability (a segmentation error), the plan is
/// corrected with what driving shows: a cell the truth blocks (the next cell, or a corner a
/// diagonal would cut) stops the robot in front of it and is never planned again; cells a robot
/// stands or stood on, and the goals, are passable whatever the map says; and if the map then
/// shows no way, the cells it calls impassable that no robot has found so are tried at ten times
/// the dearest finite cost. On a correct map none of this changes anything.
pub fn run_fleet(
    world: &World,
    robots: &[(Cell, Cell)],
    estimator: &mut dyn CostEstimator,
    sensor: &mut dyn Sensor,
    params: &LoopParams,
) -> Result<Vec<Episode>, NavError> {
    if params.replan_every == 0 {
        return Err(NavError::BadParameter { parameter: "replan_every", what: ">= 1", value: 0.0 });
    }
    let truth = world.truth_graph()?;
    for &(start, goal) in robots {
        for (cell, which) in [(start, terrawatt_planners::Endpoint::Start), (goal, terrawatt_planners::Endpoint::Goal)]
        {
            if truth.index_of(cell).is_none() {
                return Err(PlanError::OutOfBounds { which, cell, width: truth.width(), height: truth.height() }.into());
            }
            if !truth.is_passable(cell) {
                return Err(PlanError::Impassable { which, cell }.into());
            }
        }
    }
    let (width, height) = (world.map.width(), world.map.height());
    let max_steps = params.max_steps.unwrap_or(20 * width * height);
    let mut measured = vec![false; width * height];
    let mut shown = WhatDrivingShowed::new(width, height)?;
    for &(s, g) in robots {
        shown.passable(s);
        shown.passable(g);
    }
    let mut episodes: Vec<Episode> = robots
        .iter()
        .map(|&(s, _)| Episode {
            cells: vec![s],
            energy_j: 0.0,
            length_m: 0.0,
            replans: 0,
            measured_cells: 0,
            snapshots: Vec::new(),
            search: terrawatt_planners::ReplanStats::default(),
        })
        .collect();
    // One replanner per robot (its goal is fixed): each plan is exactly Dijkstra's, found from
    // far fewer cells on a map that changed a little (terrawatt_planners::Replanner). The rest
    // of each robot's last plan bounds its next search.
    let mut replanners: Vec<terrawatt_planners::Replanner> =
        robots.iter().map(|&(_, g)| terrawatt_planners::Replanner::new(g)).collect();
    let mut rest: Vec<Vec<Cell>> = vec![Vec::new(); robots.len()];
    // The last round's graph, handed back to the estimator, which may rewrite only what changed.
    let mut previous: Option<GridGraph> = None;
    loop {
        let active: Vec<usize> =
            (0..robots.len()).filter(|&i| episodes[i].cells.last() != Some(&robots[i].1)).collect();
        if active.is_empty() {
            break;
        }
        // The estimator writes the flat graph straight from its model (no planning map in
        // between); the costs as a grid only where a rare branch or a snapshot needs them.
        let flat = shown.correct(estimator.replan_graph(previous.take(), world.map.cell_size_m())?)?;
        let costs = |g: &GridGraph| -> Result<EnergyGrid, NavError> { Ok(EnergyGrid::new(g.costs())?) };
        let graph = world.with_gravity(flat, estimator.gravity())?;
        let mut batch = Vec::new();
        let (mut moved, mut learned_blocked) = (false, false);
        for i in active {
            let ep = &mut episodes[i];
            let current = *ep.cells.last().unwrap_or(&robots[i].0);
            let hint: &[Cell] = rest[i].iter().position(|&c| c == current).map_or(&[], |k| &rest[i][k..]);
            let plan = match replanners[i].plan(&graph, current, hint) {
                // The robot's map shows no way, and maps can be wrong: try, at ten times the
                // dearest cost, the cells it believes impassable but has not found so.
                Err(PlanError::Unreachable { .. }) => {
                    let relaxed = shown.relax_unconfirmed(&costs(&graph)?)?;
                    terrawatt_planners::dijkstra(&world.graph(&relaxed, estimator.gravity())?, current, robots[i].1)?
                }
                other => other?,
            };
            ep.replans += 1;
            rest[i].clone_from(&plan.cells);
            if params.snapshots == Snapshots::Record {
                ep.snapshots.push(Snapshot {
                    at_step: ep.cells.len() - 1,
                    costs: graph.costs(),
                    plan: plan.cells.clone(),
                });
            }
            let mut new_cells = 0usize;
            let first_new = ep.cells.len();
            for &next in &plan.cells[1..] {
                let here = *ep.cells.last().unwrap_or(&current);
                // The cells the move needs free: the next one and, for a diagonal, the two that
                // share its corner (no corner cutting).
                let needed = [next, Cell::new(here.x, next.y), Cell::new(next.x, here.y)];
                if let Some(&wall) = needed.iter().find(|&&c| !truth.is_passable(c)) {
                    // The robot's map thought it free (a segmentation error); the truth does not.
                    // The robot stops in front of it, remembers it, and replans.
                    learned_blocked |= shown.block(wall);
                    break;
                }
                ep.cells.push(next);
                shown.passable(next);
                if ep.cells.len() > max_steps {
                    return Err(NavError::StepBound { steps: max_steps });
                }
                let k = next.y * width + next.x;
                if !measured[k] {
                    measured[k] = true;
                    ep.measured_cells += 1;
                    new_cells += 1;
                }
                if !estimator.is_static() && new_cells >= params.replan_every {
                    break;
                }
            }
            if ep.cells.len() > first_new {
                moved = true;
                let finished = ep.cells.last() == Some(&robots[i].1);
                batch.extend(sensor.measure(world, i, &ep.cells, first_new, finished)?);
            }
        }
        if !moved && !learned_blocked {
            let stuck = episodes.iter().zip(robots).find(|(e, r)| e.cells.last() != Some(&r.1));
            return Err(NavError::Stuck {
                cell: stuck.and_then(|(e, _)| e.cells.last().copied()).unwrap_or(Cell::new(0, 0)),
            });
        }
        for m in &batch {
            shown.measured(m.cell, m.energy_j_per_m);
        }
        previous = Some(graph);
        estimator.observe(&batch)?;
    }
    if params.snapshots == Snapshots::Record {
        let costs = estimator.plan_costs()?;
        for (ep, &(_, goal)) in episodes.iter_mut().zip(robots) {
            ep.snapshots.push(Snapshot { at_step: ep.cells.len() - 1, costs: costs.grid().clone(), plan: vec![goal] });
        }
    }
    for (ep, r) in episodes.iter_mut().zip(&replanners) {
        ep.search = r.stats();
    }
    for ep in &mut episodes {
        (ep.energy_j, ep.length_m) = truth.path_energy_j(&ep.cells)?;
    }
    Ok(episodes)
}
