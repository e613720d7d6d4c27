//! Planning under an energy budget: the cheapest path whose energy fits a budget with a given
//! probability under the GP, and the return-to-start check (docs/real-data.md, "Energy
//! budgets").
//!
//! **Method.** Candidate paths are the optimal paths on the cost maps `μ + λ·σ` (posterior
//! mean plus `λ` posterior standard deviations per cell, clamped below at 1e-3 J/m) for
//! `λ ∈ {0, 0.25, 0.5, 1, 1.5, 2, 3, 4}`: `λ = 0` is the cheapest path on the mean, larger `λ`
//! trade mean energy for certainty (known cells over unknown ones). Each candidate's energy is
//! then evaluated **exactly** as a Gaussian through the posterior covariance of its cells
//! ([`crate::MapEstimator::path_energy`]); with the return trip, over the path out and the
//! path back together (their cells' costs are the same unknowns, so the two legs are
//! correlated, not independent). The chosen path is the candidate of least mean energy whose
//! probability of fitting the budget is at least `level`.
//!
//! **What it guarantees.** Under the GP model, the chosen path fits the budget with probability
//! at least `level` (the probability is computed, not bounded). It does not guarantee that no
//! cheaper path meets the constraint: the candidates are a one-parameter family, not a search
//! over all paths (that problem is not a shortest-path problem: the variance is not additive).
//! When no candidate meets the level, the result says so and reports the best one.

use std::collections::BTreeSet;

use terrawatt_energy::EnergyGrid;
use terrawatt_planners::GridGraph;
use terrawatt_terrain::{Cell, ClassId, TerrainMap};

use crate::{MapEstimator, NavError, PathEnergy};

/// The `λ` of the candidate cost maps `μ + λ·σ`.
pub const LAMBDAS: [f64; 8] = [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0];

/// One candidate path and its energy.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The `λ` of the cost map it is optimal on.
    pub lambda: f64,
    /// Cells from start to goal (and, with the return, back to the start).
    pub cells: Vec<Cell>,
    /// Horizontal length, m.
    pub length_m: f64,
    /// Its energy under the GP.
    pub energy: PathEnergy,
    /// `P(energy ≤ budget)`.
    pub probability: f64,
}

/// The outcome of [`plan_within_budget`].
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetPlan {
    /// Index into `candidates` of the chosen path (`None`: no candidate reaches the level).
    pub chosen: Option<usize>,
    /// Every distinct candidate, in `λ` order.
    pub candidates: Vec<Candidate>,
}

/// Plans from `start` to `goal` (and back with `return_to_start`) for `P(energy ≤ budget_j) ≥
/// level` (module docs).
#[allow(clippy::too_many_arguments, reason = "the planning problem's parts")]
pub fn plan_within_budget(
    estimator: &MapEstimator,
    map: &TerrainMap,
    impassable: &BTreeSet<ClassId>,
    start: Cell,
    goal: Cell,
    budget_j: f64,
    level: f64,
    return_to_start: bool,
) -> Result<BudgetPlan, NavError> {
    if !budget_j.is_finite() {
        return Err(NavError::BadParameter {
            parameter: "the budget",
            what: "a finite number of joules",
            value: budget_j,
        });
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(NavError::BadParameter { parameter: "the confidence level", what: "in (0, 1)", value: level });
    }
    let post = estimator.posterior()?;
    let mut candidates: Vec<Candidate> = Vec::new();
    for &lambda in &LAMBDAS {
        let costs = post.mean.iter_cells().zip(post.variance.as_slice()).map(|((cell, &m), &v)| {
            if map.class_at(cell).is_some_and(|c| impassable.contains(&c)) {
                f64::INFINITY
            } else {
                (m + lambda * v.max(0.0).sqrt()).max(1e-3)
            }
        });
        let grid = terrawatt_terrain::Grid::from_vec(map.width(), map.height(), costs.collect())?;
        let graph = GridGraph::new(&EnergyGrid::new(grid)?, map.cell_size_m())?;
        let out = terrawatt_planners::dijkstra(&graph, start, goal)?;
        let mut cells = out.cells.clone();
        let mut length_m = out.length_m;
        if return_to_start {
            let back = terrawatt_planners::dijkstra(&graph, goal, start)?;
            cells.extend(back.cells.iter().skip(1));
            length_m += back.length_m;
        }
        if candidates.iter().any(|c| c.cells == cells) {
            continue;
        }
        let energy = estimator.path_energy(&cells)?;
        let probability = energy.probability_within(budget_j);
        candidates.push(Candidate { lambda, cells, length_m, energy, probability });
    }
    let chosen = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.probability >= level)
        .min_by(|a, b| a.1.energy.mean_j.total_cmp(&b.1.energy.mean_j))
        .map(|(i, _)| i);
    Ok(BudgetPlan { chosen, candidates })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClassPrior, GpConfig, KernelKind};
    use terrawatt_energy::Measurement;
    use terrawatt_terrain::Grid;

    /// A 12 × 5 map: a known class-0 corridor along the top row (measured, cheap-ish, certain)
    /// and an unmeasured class 1 below whose prior mean is lower but very uncertain.
    fn setup() -> (TerrainMap, MapEstimator) {
        let classes = Grid::from_vec(12, 5, (0..60).map(|i| ClassId(u16::from(i >= 12))).collect()).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap();
        let p = |mean: f64, s: f64| ClassPrior { mean, signal_std: s, length_scale_m: 3.0, offset_std: s };
        let config = GpConfig {
            kernel: KernelKind::PerClass,
            noise_std: 1.0,
            default: p(50.0, 5.0),
            classes: [(0u16, p(50.0, 5.0)), (1u16, p(40.0, 30.0))].into_iter().collect(),
            approximation: Default::default(),
        };
        let mut est = MapEstimator::new(&map, &config).unwrap();
        let m: Vec<Measurement> =
            (0..12).map(|x| Measurement { cell: Cell::new(x, 0), energy_j_per_m: 50.0 }).collect();
        est.add(&m).unwrap();
        (map, est)
    }

    #[test]
    fn a_tight_budget_with_high_confidence_takes_the_known_way() {
        let (map, est) = setup();
        let none = BTreeSet::new();
        let (s, g) = (Cell::new(0, 1), Cell::new(11, 1));
        // Generous budget: the cheapest mean (through the uncertain class 1) fits.
        let easy = plan_within_budget(&est, &map, &none, s, g, 2000.0, 0.95, false).unwrap();
        let c = &easy.candidates[easy.chosen.unwrap()];
        assert_eq!(c.lambda.to_bits(), 0f64.to_bits());
        // A budget the most certain candidate meets with 97.7% (its mean + 2 std) but the
        // uncertain way (λ = 0) meets with less than 95%: a larger λ wins, at a higher mean.
        let certain = easy.candidates.iter().min_by(|a, b| a.energy.std_j.total_cmp(&b.energy.std_j)).unwrap();
        let budget = certain.energy.mean_j + 2.0 * certain.energy.std_j;
        let mean0 = easy.candidates[0].energy.mean_j;
        let tight = plan_within_budget(&est, &map, &none, s, g, budget, 0.95, false).unwrap();
        assert!(tight.candidates[0].probability < 0.95, "{:?}", tight.candidates[0]);
        let chosen = &tight.candidates[tight.chosen.expect("a candidate meets the level")];
        assert!(chosen.lambda > 0.0 && chosen.probability >= 0.95, "{chosen:?}");
        assert!(chosen.energy.mean_j > mean0);
        // It is the cheapest (in mean) of the candidates that meet the level.
        for c in tight.candidates.iter().filter(|c| c.probability >= 0.95) {
            assert!(c.energy.mean_j >= chosen.energy.mean_j);
        }
        // An impossible budget: nothing is chosen, every candidate is reported.
        let none_fits = plan_within_budget(&est, &map, &none, s, g, 10.0, 0.95, false).unwrap();
        assert!(none_fits.chosen.is_none() && !none_fits.candidates.is_empty());
        assert!(plan_within_budget(&est, &map, &none, s, g, f64::NAN, 0.95, false).is_err());
        assert!(plan_within_budget(&est, &map, &none, s, g, 100.0, 1.0, false).is_err());
    }

    #[test]
    fn the_return_trip_is_correlated_with_the_way_out() {
        let (map, est) = setup();
        let none = BTreeSet::new();
        let (s, g) = (Cell::new(0, 2), Cell::new(11, 2));
        let one = plan_within_budget(&est, &map, &none, s, g, 1e6, 0.5, false).unwrap();
        let both = plan_within_budget(&est, &map, &none, s, g, 1e6, 0.5, true).unwrap();
        let (a, b) = (&one.candidates[0], &both.candidates[0]);
        assert_eq!(b.cells.first(), Some(&s));
        assert_eq!(b.cells.last(), Some(&s));
        // On flat ground the way back is the way out reversed: twice the mean, and twice the
        // std (fully correlated), not √2 times (independent legs).
        assert!((b.energy.mean_j - 2.0 * a.energy.mean_j).abs() < 1e-6 * a.energy.mean_j);
        assert!(
            (b.energy.std_j - 2.0 * a.energy.std_j).abs() < 1e-6 * a.energy.std_j,
            "{} vs {}",
            b.energy.std_j,
            a.energy.std_j
        );
    }
}
