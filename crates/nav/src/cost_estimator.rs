//! What the loop plans on: the [`CostEstimator`] trait, and "ours", the GP's
//! [`GpCostEstimator`] (the baselines' estimators are in `terrawatt-baselines`).

use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_planners::GridGraph;
use terrawatt_terrain::TerrainMap;

use crate::{Gravity, MapEstimator, NavError};

/// What the robot believes each cell costs, updated from measurements.
pub trait CostEstimator {
    /// The cost map to plan on now: J/m per cell, `inf` on impassable cells.
    fn plan_costs(&self) -> Result<EnergyGrid, NavError>;
    /// The same map as a flat graph with cells of side `cell_size_m`, which is what the loop
    /// searches: by default [`Self::plan_costs`] made into one; an estimator may write the
    /// graph straight from its model instead (one pass over a million-cell map, not two).
    fn plan_graph(&self, cell_size_m: f64) -> Result<GridGraph, NavError> {
        Ok(GridGraph::new(&self.plan_costs()?, cell_size_m)?)
    }
    /// [`Self::plan_graph`], handed back the graph this estimator returned last (the loop keeps
    /// it from plan to plan): an estimator that knows which cells changed since may rewrite
    /// only those in place ([`GridGraph::rewrite_runs`]). The result is the same graph
    /// [`Self::plan_graph`] gives; by default it is built afresh.
    fn replan_graph(&mut self, previous: Option<GridGraph>, cell_size_m: f64) -> Result<GridGraph, NavError> {
        drop(previous);
        self.plan_graph(cell_size_m)
    }
    /// Takes a batch of new measurements into account.
    fn observe(&mut self, batch: &[Measurement]) -> Result<(), NavError>;
    /// Whether the estimate never changes (then the loop plans once and follows the plan).
    fn is_static(&self) -> bool {
        false
    }
    /// Whether plans add the gravity term of a world with slope (method.md §2) to the costs;
    /// a planner that knows nothing of energy (shortest distance) does not.
    fn gravity(&self) -> Gravity {
        Gravity::Include
    }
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
    /// The graph it wrote last ([`CostEstimator::replan_graph`]): its identity and the
    /// estimate's generation it was written at.
    written: Option<(u64, u64)>,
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
            written: None,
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

/// A planning map's cost of a cell whose estimate is `m` J/m: `inf` on an impassable class,
/// else `m` clamped below at `floor` (a NaN becomes the floor, as `f64::max` would make it).
/// Selects, not `f64::max`'s NaN branch, so that a loop over a row is vectorised.
#[inline]
fn planning_cost(m: f64, blocked: bool, floor: f64) -> f64 {
    let v = if m > floor { m } else { floor };
    if blocked { f64::INFINITY } else { v }
}

impl CostEstimator for GpCostEstimator {
    fn plan_costs(&self) -> Result<EnergyGrid, NavError> {
        let cost = |m: f64, &blocked: &bool| planning_cost(m, blocked, self.floor_j_per_m);
        let (w, h) = (self.estimator.width(), self.estimator.height());
        if self.optimism_kappa > 0.0 {
            let p = self.estimator.posterior()?;
            let lcb =
                p.mean.as_slice().iter().zip(p.variance.as_slice()).map(|(m, v)| m - self.optimism_kappa * v.sqrt());
            return Ok(EnergyGrid::from_values(w, h, lcb.zip(&self.impassable).map(|(m, b)| cost(m, b)))?);
        }
        // One pass from the estimator's cached mean to the checked planning map (what callers
        // outside the loop ask for; the loop takes `plan_graph`).
        let planning =
            |mean: &[f64]| EnergyGrid::from_values(w, h, mean.iter().zip(&self.impassable).map(|(&m, b)| cost(m, b)));
        Ok(self.estimator.with_mean(planning)??)
    }

    fn plan_graph(&self, cell_size_m: f64) -> Result<GridGraph, NavError> {
        if self.optimism_kappa > 0.0 {
            return Ok(GridGraph::new(&self.plan_costs()?, cell_size_m)?);
        }
        let w = self.estimator.width();
        let floor = self.floor_j_per_m;
        // One pass from the estimator's cached mean into the graph's storage, the same values
        // as `plan_costs` (a replan of a million-cell map makes one).
        let graph = |mean: &[f64]| {
            GridGraph::from_rows(w, self.estimator.height(), cell_size_m, |y, cells| {
                let (mean, blocked) = (&mean[y * w..(y + 1) * w], &self.impassable[y * w..(y + 1) * w]);
                for ((c, &m), &b) in cells.iter_mut().zip(mean).zip(blocked) {
                    *c = planning_cost(m, b, floor);
                }
            })
        };
        Ok(self.estimator.with_mean(graph)??)
    }

    /// Rewrites, in the graph it wrote last, only the cells of the classes measured (or
    /// refitted) since: a batch moves one or two classes' means, so on a million-cell map of a
    /// few classes a fraction of the pass [`Self::plan_graph`] makes (and no fresh storage).
    /// Any other graph, a graph with gravity, or planning on `mean − κ·std`: built afresh.
    fn replan_graph(&mut self, previous: Option<GridGraph>, cell_size_m: f64) -> Result<GridGraph, NavError> {
        let (w, h) = (self.estimator.width(), self.estimator.height());
        let reusable = |g: &GridGraph, (id, _): (u64, u64)| {
            g.id() == id
                && !g.has_gravity()
                && (g.width(), g.height()) == (w, h)
                && g.cell_size_m().to_bits() == cell_size_m.to_bits()
        };
        let graph = match (previous, self.written) {
            (Some(g), Some(written)) if self.optimism_kappa == 0.0 && reusable(&g, written) => {
                let runs = self.estimator.runs_of(&self.estimator.labels_changed_since(written.1));
                let (floor, impassable) = (self.floor_j_per_m, &self.impassable);
                let rewrite = |mean: &[f64]| {
                    g.rewrite_runs(&runs, |y, x0, cells| {
                        let k = y * w + x0;
                        let (mean, blocked) = (&mean[k..k + cells.len()], &impassable[k..k + cells.len()]);
                        for ((c, &m), &b) in cells.iter_mut().zip(mean).zip(blocked) {
                            *c = planning_cost(m, b, floor);
                        }
                    })
                };
                self.estimator.with_mean(rewrite)??
            }
            _ => self.plan_graph(cell_size_m)?,
        };
        self.written = (self.optimism_kappa == 0.0).then(|| (graph.id(), self.estimator.generation()));
        Ok(graph)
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
