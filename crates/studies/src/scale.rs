//! One "ours" episode on a big generated map, with where its time went (docs/benchmarks.md,
//! "A whole episode at field scale"; `cargo xtask scale-episode --size N`): the studies'
//! Voronoi world (informative prior, [`crate::families::generate`]), corner to corner, `m = 10`,
//! and the time split between the estimate's planning map (the posterior mean, written straight
//! into the graph the loop searches; the exact GP recomputes the classes measured since the last
//! one), taking in the measurements (the Cholesky append), and the rest (searches, driving,
//! bookkeeping).

use std::cell::Cell as StdCell;
use std::time::{Duration, Instant};

use anyhow::Result;
use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_nav::{CostEstimator, GpCostEstimator, NavError};

use crate::families::{EnvironmentSpec, Family, Prior, generate};

/// Wraps an estimator and adds up the time spent in each of its two calls.
struct Timed<E> {
    inner: E,
    plan_costs: StdCell<Duration>,
    observe: Duration,
}

impl<E: CostEstimator> CostEstimator for Timed<E> {
    fn plan_costs(&self) -> Result<EnergyGrid, NavError> {
        let t = Instant::now();
        let out = self.inner.plan_costs();
        self.plan_costs.set(self.plan_costs.get() + t.elapsed());
        out
    }

    fn plan_graph(&self, cell_size_m: f64) -> Result<terrawatt_planners::GridGraph, NavError> {
        let t = Instant::now();
        let out = self.inner.plan_graph(cell_size_m);
        self.plan_costs.set(self.plan_costs.get() + t.elapsed());
        out
    }

    fn replan_graph(
        &mut self,
        previous: Option<terrawatt_planners::GridGraph>,
        cell_size_m: f64,
    ) -> Result<terrawatt_planners::GridGraph, NavError> {
        let t = Instant::now();
        let out = self.inner.replan_graph(previous, cell_size_m);
        self.plan_costs.set(self.plan_costs.get() + t.elapsed());
        out
    }

    fn observe(&mut self, batch: &[Measurement]) -> Result<(), NavError> {
        let t = Instant::now();
        let out = self.inner.observe(batch);
        self.observe += t.elapsed();
        out
    }

    fn is_static(&self) -> bool {
        self.inner.is_static()
    }

    fn gravity(&self) -> terrawatt_nav::Gravity {
        self.inner.gravity()
    }
}

/// Where one episode's time went.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakdown {
    /// Map side, cells.
    pub size: usize,
    /// Plans made.
    pub replans: usize,
    /// Distinct cells measured (the GP's measurements at the end).
    pub measured_cells: usize,
    /// The episode's energy on the truth, J (to compare runs: the same seed gives the same).
    pub energy_j: f64,
    /// Whole episode, s (the world's generation excluded).
    pub episode_s: f64,
    /// In the planning maps (the posterior mean, written into the graph the loop searches), s.
    pub plan_costs_s: f64,
    /// Taking in the measurements, s.
    pub observe_s: f64,
    /// How the plans were searched: cells expanded by the plans and by their references.
    pub search: terrawatt_planners::ReplanStats,
}

impl Breakdown {
    /// Searches, driving and bookkeeping: the episode minus the estimator's two calls, s.
    pub fn rest_s(&self) -> f64 {
        self.episode_s - self.plan_costs_s - self.observe_s
    }
}

/// Runs "ours" on the Voronoi environment of `seed` at `size × size` cells.
pub fn ours_episode(size: usize, seed: u64) -> Result<Breakdown> {
    let spec = EnvironmentSpec { family: Family::Voronoi, prior: Prior::Informative, size, seed, replan_every: 10 };
    let scenario = generate(&spec, None)?;
    let inner =
        GpCostEstimator::new(&scenario.world.map, &scenario.ours_config(), terrawatt_nav::DEFAULT_COST_FLOOR_J_PER_M)?;
    let mut timed = Timed { inner, plan_costs: StdCell::new(Duration::ZERO), observe: Duration::ZERO };
    let t = Instant::now();
    let ep = terrawatt_nav::run_episode(
        &scenario.world,
        scenario.start(),
        scenario.goal(),
        &mut timed,
        &mut scenario.sensor()?,
        &scenario.loop_params(terrawatt_nav::Snapshots::Skip),
    )?;
    let episode_s = t.elapsed().as_secs_f64();
    Ok(Breakdown {
        size,
        replans: ep.replans,
        measured_cells: ep.measured_cells,
        energy_j: ep.energy_j,
        episode_s,
        plan_costs_s: timed.plan_costs.get().as_secs_f64(),
        observe_s: timed.observe.as_secs_f64(),
        search: ep.search,
    })
}
