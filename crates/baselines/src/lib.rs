//! The baselines of the paper (section 5.2, method.md §7), as [`terrawatt_nav::CostEstimator`]s for the
//! same online loop as "ours":
//!
//! - [`StaticCosts::shortest_distance`]: a uniform cost on every passable cell, planned once:
//!   the shortest path, with no energy information.
//! - [`local_planner`]: the same loop and GP machinery as "ours" with one squared-exponential
//!   kernel over distance for every cell ([`local_planner_config`]): it cannot tell classes
//!   apart, so its prior mean is the smallest of the per-class priors.
//! - [`StaticCosts::optimal`]: the ground truth, planned once: the 100% of the table.
//!
//! ```
//! use terrawatt_baselines::StaticCosts;
//! use terrawatt_energy::EnergyGrid;
//! use terrawatt_nav::{LoopParams, NoisyTruth, World, run_episode};
//! use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};
//!
//! let map = TerrainMap::new(Grid::filled(10, 6, ClassId(0))?, 1.0)?;
//! let truth = EnergyGrid::new(Grid::from_vec(10, 6, (0..60).map(|i| if i % 10 == 5 && i < 50 { 200.0 } else { 20.0 }).collect())?)?;
//! let world = World::new(map.clone(), truth.clone())?;
//! let (params, mut sensor) = (LoopParams::every(10), NoisyTruth::new(0.0, 0)?);
//! let (start, goal) = (Cell::new(0, 0), Cell::new(9, 0));
//! let shortest = run_episode(&world, start, goal, &mut StaticCosts::shortest_distance(&map)?, &mut sensor, &params)?;
//! let optimum = run_episode(&world, start, goal, &mut StaticCosts::optimal(&truth), &mut sensor, &params)?;
//! assert!(optimum.energy_j < shortest.energy_j && optimum.length_m > shortest.length_m);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_nav::{CostEstimator, GpConfig, GpCostEstimator, Gravity, KernelKind, NavError};
use terrawatt_terrain::TerrainMap;

/// A cost map that never changes, so the loop plans once and follows the plan: shortest
/// distance (a uniform map) and the optimum (the truth).
#[derive(Debug, Clone)]
pub struct StaticCosts {
    costs: EnergyGrid,
    gravity: Gravity,
}

impl StaticCosts {
    /// Shortest distance: 1 J/m on every passable cell (impassable classes stay impassable),
    /// so the plan minimises length; on a world with slope it still minimises length (it knows
    /// nothing of energy).
    pub fn shortest_distance(map: &TerrainMap) -> Result<Self, NavError> {
        let grid = map.classes().map(|c| if map.impassable_classes().contains(c) { f64::INFINITY } else { 1.0 });
        Ok(Self { costs: EnergyGrid::new(grid)?, gravity: Gravity::Ignore })
    }

    /// The optimum: the ground truth (J/m, `inf` = impassable), with the gravity term on a
    /// world with slope.
    pub fn optimal(truth: &EnergyGrid) -> Self {
        Self { costs: truth.clone(), gravity: Gravity::Include }
    }

    /// The optimum of a world without its slope: the best path on the flat-ground truth, which
    /// on a world with slope is what a planner that ignores the DEM drives.
    pub fn optimal_ignoring_slope(truth: &EnergyGrid) -> Self {
        Self { costs: truth.clone(), gravity: Gravity::Ignore }
    }
}

impl CostEstimator for StaticCosts {
    fn plan_costs(&self) -> Result<EnergyGrid, NavError> {
        Ok(self.costs.clone())
    }

    fn observe(&mut self, _batch: &[Measurement]) -> Result<(), NavError> {
        Ok(())
    }

    fn is_static(&self) -> bool {
        true
    }

    fn gravity(&self) -> Gravity {
        self.gravity
    }
}

/// The local planner's GP config derived from "ours": `kernel: DistanceOnly`, the default
/// kernel, and as prior mean the smallest prior mean of the classes present in the map (its
/// admissible bound when it cannot tell classes apart); computed as "ours" is (exact or
/// reduced-rank).
pub fn local_planner_config(ours: &GpConfig, map: &TerrainMap) -> GpConfig {
    let mean = map.classes_present().iter().map(|c| ours.prior(c.0).mean).fold(f64::INFINITY, f64::min);
    let mut default = ours.default;
    if mean.is_finite() {
        default.mean = mean;
    }
    GpConfig {
        kernel: KernelKind::DistanceOnly,
        noise_std: ours.noise_std,
        default,
        classes: Default::default(),
        approximation: ours.approximation,
    }
}

/// The local planner: a distance-only GP through the same loop.
pub fn local_planner(map: &TerrainMap, config: &GpConfig, floor_j_per_m: f64) -> Result<GpCostEstimator, NavError> {
    GpCostEstimator::new(map, config, floor_j_per_m)
}
