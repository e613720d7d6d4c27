//! The online loop of method.md §6 over any [`CostEstimator`].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_planners::{GridGraph, PlanError};
use terrawatt_terrain::{Cell, Grid, TerrainMap};

use crate::{MapEstimator, NavError};

/// What the robot believes each cell costs, updated from measurements.
pub trait CostEstimator {
    /// The cost map to plan on now: J/m per cell, `inf` on impassable cells.
    fn plan_costs(&self) -> Result<EnergyGrid, NavError>;
    /// Takes a batch of new measurements into account.
    fn observe(&mut self, batch: &[Measurement]) -> Result<(), NavError>;
    /// Whether the estimate never changes (then the loop plans once and follows the plan).
    fn is_static(&self) -> bool {
        false
    }
    /// Whether plans add the gravity term of a world with slope (method.md §2) to the costs;
    /// a planner that knows nothing of energy (shortest distance) does not.
    fn plans_with_slope(&self) -> bool {
        true
    }
}

/// The world of one episode: the map (classes, cell size, impassable classes) and the ground
/// truth the robot never sees directly.
#[derive(Debug, Clone)]
pub struct World {
    /// The segmented map.
    pub map: TerrainMap,
    /// Ground-truth J/m per cell (`inf` on the map's impassable classes).
    pub truth: EnergyGrid,
    /// The robot's mass, kg, when moves pay the gravity term over the map's elevation
    /// ([`World::with_slope`]); `None`: flat ground.
    pub mass_kg: Option<f64>,
}

impl World {
    /// A world; the truth must have the map's shape, and impassable classes become `inf`.
    pub fn new(map: TerrainMap, truth: EnergyGrid) -> Result<Self, NavError> {
        let truth = truth.with_impassable_classes(&map)?;
        Ok(Self { map, truth, mass_kg: None })
    }

    /// Moves pay the gravity term `m·g·Δh` over the map's elevation grid (method.md §2, moves
    /// directed): in the truth's energies and in the plans of estimators that plan with slope.
    /// The robot's measurements stay the flat-ground cost (the sensor removed the term).
    pub fn with_slope(mut self, mass_kg: f64) -> Result<Self, NavError> {
        if self.map.elevation_m().is_none() {
            return Err(NavError::NoElevation);
        }
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(NavError::BadParameter {
                parameter: "the robot's mass",
                what: "positive and finite",
                value: mass_kg,
            });
        }
        self.mass_kg = Some(mass_kg);
        Ok(self)
    }

    /// The graph over `costs` (J/m per cell), with the gravity term if the world has slope and
    /// `slope` is asked for.
    pub fn graph(&self, costs: &EnergyGrid, slope: bool) -> Result<GridGraph, NavError> {
        let graph = GridGraph::new(costs, self.map.cell_size_m())?;
        Ok(match (slope, self.mass_kg, self.map.elevation_m()) {
            (true, Some(m), Some(h)) => graph.with_elevation(h, m)?,
            _ => graph,
        })
    }

    /// The graph over the ground truth (with the gravity term if the world has slope).
    pub fn truth_graph(&self) -> Result<GridGraph, NavError> {
        self.graph(&self.truth, true)
    }
}

/// Parameters of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopParams {
    /// Replan after entering this many never-measured cells (the paper's `m`, >= 1).
    pub replan_every: usize,
    /// Standard deviation of the Gaussian noise added to each measurement, J/m.
    pub measurement_noise_std: f64,
    /// Seed of the measurement noise.
    pub seed: u64,
    /// Give up after this many moves (`None`: 20 × the number of cells).
    pub max_steps: Option<usize>,
    /// Keep a copy of the planning map at every replan (for figures).
    pub record_snapshots: bool,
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
}

/// Runs the online loop: plan on the estimate from the current cell (Dijkstra), follow the plan
/// measuring every entered cell (truth + seeded Gaussian noise) until `replan_every`
/// never-measured cells have been entered or the goal is reached, update the estimate, replan.
/// This is [`run_fleet`] with one robot.
pub fn run_episode(
    world: &World,
    start: Cell,
    goal: Cell,
    estimator: &mut dyn CostEstimator,
    params: &LoopParams,
) -> Result<Episode, NavError> {
    let mut episodes = run_fleet(world, &[(start, goal)], estimator, params)?;
    episodes.pop().ok_or(NavError::NoRobot)
}

/// Turns the cells a robot drove into measurements.
pub trait Sensor {
    /// Robot `robot` has driven `trajectory` (its whole trajectory so far, start first), of which
    /// `trajectory[first_new..]` in the leg just finished; `finished` says it is at its goal.
    /// Returns the measurements that became available with this leg.
    fn measure(
        &mut self,
        world: &World,
        robot: usize,
        trajectory: &[Cell],
        first_new: usize,
        finished: bool,
    ) -> Result<Vec<Measurement>, NavError>;
}

/// The simulation sensor of method.md §3: one measurement per entered cell, its ground-truth
/// J/m plus seeded Gaussian noise, drawn in driving order.
#[derive(Debug, Clone)]
pub struct NoisyTruth {
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl NoisyTruth {
    /// A sensor with noise std `noise_std` (finite, `>= 0`) J/m, seeded.
    pub fn new(noise_std: f64, seed: u64) -> Result<Self, NavError> {
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(NavError::BadParameter {
                parameter: "measurement_noise_std",
                what: "finite and >= 0",
                value: noise_std,
            });
        }
        let noise = Normal::new(0.0, noise_std).map_err(|_| NavError::BadParameter {
            parameter: "measurement_noise_std",
            what: "finite and >= 0",
            value: noise_std,
        })?;
        Ok(Self { noise, rng: ChaCha8Rng::seed_from_u64(seed) })
    }
}

impl Sensor for NoisyTruth {
    fn measure(
        &mut self,
        world: &World,
        _robot: usize,
        trajectory: &[Cell],
        first_new: usize,
        _finished: bool,
    ) -> Result<Vec<Measurement>, NavError> {
        Ok(trajectory[first_new.min(trajectory.len())..]
            .iter()
            .map(|&cell| {
                let truth = world.truth.grid().get(cell).copied().unwrap_or(f64::INFINITY);
                Measurement { cell, energy_j_per_m: truth + self.noise.sample(&mut self.rng) }
            })
            .collect())
    }
}

/// The planning map corrected by what the robot found while driving (see `run_fleet_with`);
/// returned unchanged (no copy) when nothing contradicts it.
fn with_what_the_robot_found(
    costs: EnergyGrid,
    found_blocked: &[bool],
    known_passable: &[bool],
    last_measured: &[f64],
) -> Result<EnergyGrid, NavError> {
    let g = costs.as_slice();
    let contradicted = |k: usize| (found_blocked[k] && g[k].is_finite()) || (known_passable[k] && !g[k].is_finite());
    if !(0..g.len()).any(contradicted) {
        return Ok(costs);
    }
    let dearest = g.iter().copied().filter(|v| v.is_finite()).fold(f64::NAN, f64::max);
    let mut grid = costs.grid().clone();
    for (k, v) in grid.as_mut_slice().iter_mut().enumerate() {
        if found_blocked[k] {
            *v = f64::INFINITY;
        } else if known_passable[k] && !v.is_finite() {
            *v = [last_measured[k], dearest, 1.0].into_iter().find(|x| x.is_finite() && *x >= 0.0).unwrap_or(1.0);
        }
    }
    Ok(EnergyGrid::new(grid)?)
}

/// The planning map with every impassable cell not yet found so by the robot made passable at
/// ten times the dearest finite cost.
fn relax_unconfirmed(costs: &EnergyGrid, found_blocked: &[bool]) -> Result<EnergyGrid, NavError> {
    let dearest = costs.as_slice().iter().copied().filter(|v| v.is_finite()).fold(1.0, f64::max);
    let mut grid = costs.grid().clone();
    for (v, &b) in grid.as_mut_slice().iter_mut().zip(found_blocked) {
        if !v.is_finite() && !b {
            *v = 10.0 * dearest;
        }
    }
    Ok(EnergyGrid::new(grid)?)
}

/// "Ours" (and, with a distance-only config, the local planner): the GP posterior mean,
/// clamped below at a floor, with `inf` on impassable classes.
#[derive(Debug, Clone)]
pub struct GpCostEstimator {
    estimator: MapEstimator,
    impassable: Vec<bool>,
    floor_j_per_m: f64,
    optimism_kappa: f64,
    fitting: Option<(terrawatt_gp::FitGrid, std::collections::BTreeMap<u32, usize>)>,
    /// `k` of the robust update, and each class's measurements so far (as taken).
    clip: Option<(f64, std::collections::BTreeMap<u16, Vec<f64>>)>,
    classes: Vec<u16>,
}

/// The default floor of the planning map (method.md §4: "clamped below at a small positive
/// floor"), J/m.
pub const DEFAULT_COST_FLOOR_J_PER_M: f64 = 1e-3;

impl GpCostEstimator {
    /// A GP estimator over `map` with `config`; the planning map is the posterior mean clamped
    /// below at `floor_j_per_m`.
    pub fn new(map: &TerrainMap, config: &crate::GpConfig, floor_j_per_m: f64) -> Result<Self, NavError> {
        if !(floor_j_per_m.is_finite() && floor_j_per_m > 0.0) {
            return Err(NavError::BadParameter { parameter: "the cost floor", what: "> 0", value: floor_j_per_m });
        }
        let impassable = map.classes().as_slice().iter().map(|c| map.impassable_classes().contains(c)).collect();
        Ok(Self {
            estimator: MapEstimator::new(map, config)?,
            impassable,
            floor_j_per_m,
            optimism_kappa: 0.0,
            fitting: None,
            clip: None,
            classes: map.classes().as_slice().iter().map(|c| c.0).collect(),
        })
    }

    /// A robust update for heavy-tailed measurements: once a class has 8 measurements, each new
    /// one is winsorised to `median ± k · 1.4826 · MAD` of that class's measurements so far
    /// before the GP sees it (an outlier still says "dear", but not by a factor of ten). `k`
    /// must be finite and `> 0`. Off by default (the paper's Gaussian update).
    pub fn with_outlier_clipping(mut self, k: f64) -> Result<Self, NavError> {
        if !(k.is_finite() && k > 0.0) {
            return Err(NavError::BadParameter { parameter: "the clipping width k", what: "finite and > 0", value: k });
        }
        self.clip = Some((k, Default::default()));
        Ok(self)
    }

    /// Plans on `mean − κ·std` of the posterior instead of the mean (optimism in the face of
    /// uncertainty: a generalisation of the admissible initialisation; κ = 0 is the paper's
    /// method). κ must be finite and `>= 0`. With κ > 0 every replan computes the posterior
    /// variance (O(n²) per cell).
    pub fn with_optimism(mut self, kappa: f64) -> Result<Self, NavError> {
        if !(kappa.is_finite() && kappa >= 0.0) {
            return Err(NavError::BadParameter { parameter: "optimism κ", what: "finite and >= 0", value: kappa });
        }
        self.optimism_kappa = kappa;
        Ok(self)
    }

    /// Fits each class's signal std, length scale and offset std to its measurements by
    /// maximising the log marginal likelihood over `grid`, whenever the class has at least 8
    /// measurements and twice as many as at its last fit (so O(log n) fits per class).
    #[must_use]
    pub fn with_hyperparameter_fitting(mut self, grid: terrawatt_gp::FitGrid) -> Self {
        self.fitting = Some((grid, Default::default()));
        self
    }

    /// The underlying map estimator.
    pub fn estimator(&self) -> &MapEstimator {
        &self.estimator
    }
}

impl CostEstimator for GpCostEstimator {
    fn plan_costs(&self) -> Result<EnergyGrid, NavError> {
        let mut mean = if self.optimism_kappa > 0.0 {
            let p = self.estimator.posterior()?;
            let mut m = p.mean;
            for (v, var) in m.as_mut_slice().iter_mut().zip(p.variance.as_slice()) {
                *v -= self.optimism_kappa * var.sqrt();
            }
            m
        } else {
            self.estimator.mean()?
        };
        for (m, &blocked) in mean.as_mut_slice().iter_mut().zip(&self.impassable) {
            *m = if blocked { f64::INFINITY } else { m.max(self.floor_j_per_m) };
        }
        Ok(EnergyGrid::new(mean)?)
    }

    fn observe(&mut self, batch: &[Measurement]) -> Result<(), NavError> {
        if let Some((k, seen)) = &mut self.clip {
            let width = self.estimator.width();
            let mut clipped = Vec::with_capacity(batch.len());
            for m in batch {
                let class = self.classes.get(m.cell.y * width + m.cell.x).copied().unwrap_or(0);
                let history = seen.entry(class).or_default();
                let mut value = m.energy_j_per_m;
                if history.len() >= 8 {
                    let mut sorted = history.clone();
                    sorted.sort_by(f64::total_cmp);
                    let median = sorted[sorted.len() / 2];
                    let mut dev: Vec<f64> = sorted.iter().map(|v| (v - median).abs()).collect();
                    dev.sort_by(f64::total_cmp);
                    let half = *k * 1.4826 * dev[dev.len() / 2];
                    value = value.clamp(median - half, median + half);
                }
                history.push(value);
                clipped.push(Measurement { cell: m.cell, energy_j_per_m: value });
            }
            self.estimator.add(&clipped)?;
        } else {
            self.estimator.add(batch)?;
        }
        if let Some((grid, fitted_at)) = &mut self.fitting {
            self.estimator.refit(grid, 8, fitted_at)?;
        }
        Ok(())
    }
}

/// Runs `robots` (start, goal) pairs at once, all sharing one estimator (method.md's "several
/// robots sharing measurements"): in every round each robot still driving plans on the shared
/// estimate (Dijkstra from its current cell) and follows the plan, measuring every entered cell
/// (truth + seeded Gaussian noise), until it has entered `replan_every` cells that no robot had
/// measured, or its goal; then all the round's measurements update the estimator together.
/// Static estimators plan once per robot and follow the plan to the goal. Returns one episode
/// per robot, its energy summed on the truth move by move. The noise is seeded once for the
/// fleet; a step bound (default 20 × cells per robot) and unreachable goals end with an error.
///
/// This is [`run_fleet_with`] and the sensor [`NoisyTruth`] seeded with `params.seed`.
pub fn run_fleet(
    world: &World,
    robots: &[(Cell, Cell)],
    estimator: &mut dyn CostEstimator,
    params: &LoopParams,
) -> Result<Vec<Episode>, NavError> {
    let mut sensor = NoisyTruth::new(params.measurement_noise_std, params.seed)?;
    run_fleet_with(world, robots, estimator, &mut sensor, params)
}

/// [`run_fleet`] with any [`Sensor`]: after each leg a robot drives, the sensor turns the leg
/// into measurements (`params.measurement_noise_std` and `params.seed` are the default sensor's
/// and unused here). The replanning rule still counts entered never-measured cells.
///
/// When the estimator's map is wrong about passability (a segmentation error), the plan is
/// corrected with what driving shows: a cell the truth blocks (the next cell, or a corner a
/// diagonal would cut) stops the robot in front of it and is never planned again; cells a robot
/// stands or stood on, and the goals, are passable whatever the map says; and if the map then
/// shows no way, the cells it calls impassable that no robot has found so are tried at ten times
/// the dearest finite cost. On a correct map none of this changes anything.
pub fn run_fleet_with(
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
    // What driving shows when the robot's map is wrong (segmentation errors): cells found
    // impassable on the way are never planned again; cells it stands or stood on, and the goals,
    // are passable even where the map says otherwise (planned at their last measured cost, or
    // the dearest finite cost of the map).
    let mut found_blocked = vec![false; width * height];
    let mut known_passable = vec![false; width * height];
    let mut last_measured = vec![f64::NAN; width * height];
    for &(s, g) in robots {
        known_passable[s.y * width + s.x] = true;
        known_passable[g.y * width + g.x] = true;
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
        })
        .collect();
    loop {
        let active: Vec<usize> =
            (0..robots.len()).filter(|&i| episodes[i].cells.last() != Some(&robots[i].1)).collect();
        if active.is_empty() {
            break;
        }
        let costs =
            with_what_the_robot_found(estimator.plan_costs()?, &found_blocked, &known_passable, &last_measured)?;
        let graph = world.graph(&costs, estimator.plans_with_slope())?;
        let mut batch = Vec::new();
        let (mut moved, mut learned_blocked) = (false, false);
        for i in active {
            let ep = &mut episodes[i];
            let current = *ep.cells.last().unwrap_or(&robots[i].0);
            let plan = match terrawatt_planners::dijkstra(&graph, current, robots[i].1) {
                // The robot's map shows no way, and maps can be wrong: try, at ten times the
                // dearest cost, the cells it believes impassable but has not found so.
                Err(PlanError::Unreachable { .. }) => {
                    let relaxed = relax_unconfirmed(&costs, &found_blocked)?;
                    terrawatt_planners::dijkstra(
                        &world.graph(&relaxed, estimator.plans_with_slope())?,
                        current,
                        robots[i].1,
                    )?
                }
                other => other?,
            };
            ep.replans += 1;
            if params.record_snapshots {
                ep.snapshots.push(Snapshot {
                    at_step: ep.cells.len() - 1,
                    costs: costs.grid().clone(),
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
                    let k = wall.y * width + wall.x;
                    learned_blocked |= !found_blocked[k];
                    found_blocked[k] = true;
                    break;
                }
                ep.cells.push(next);
                known_passable[next.y * width + next.x] = true;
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
            if let Some(v) = last_measured.get_mut(m.cell.y * width + m.cell.x) {
                *v = m.energy_j_per_m;
            }
        }
        estimator.observe(&batch)?;
    }
    if params.record_snapshots {
        let costs = estimator.plan_costs()?;
        for (ep, &(_, goal)) in episodes.iter_mut().zip(robots) {
            ep.snapshots.push(Snapshot { at_step: ep.cells.len() - 1, costs: costs.grid().clone(), plan: vec![goal] });
        }
    }
    for ep in &mut episodes {
        (ep.energy_j, ep.length_m) = truth.path_energy_j(&ep.cells)?;
    }
    Ok(episodes)
}
