#![allow(clippy::unwrap_used, reason = "tests")]
#![allow(clippy::cast_possible_truncation, clippy::cast_precision_loss, reason = "small test indices")]
//! The GP estimator writes the loop's graph straight from its mean (`plan_graph`): the same
//! graph, bit for bit, as the planning map made into one (`plan_costs`), before and after
//! measurements, with impassable classes, and with the optimism of κ > 0.

use std::collections::BTreeMap;

use terrawatt_energy::Measurement;
use terrawatt_nav::{ClassPrior, CostEstimator, GpConfig, GpCostEstimator, KernelKind};
use terrawatt_planners::GridGraph;
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

/// The tests' GP: a prior mean that some low measurements pull below the floor, so that the
/// clamp is exercised.
fn config(kernel: KernelKind) -> GpConfig {
    GpConfig {
        kernel,
        noise_std: 0.5,
        default: ClassPrior { mean: 20.0, signal_std: 15.0, length_scale_m: 3.0, offset_std: 2.0 },
        classes: BTreeMap::new(),
        approximation: Default::default(),
    }
}

#[test]
fn the_graph_from_the_mean_is_the_graph_of_the_planning_map() {
    let (w, h) = (23, 17);
    let classes =
        Grid::from_vec(w, h, (0..w * h).map(|i| ClassId(((i % w) / 6 + (i / w) / 5) as u16 % 4)).collect()).unwrap();
    let map = TerrainMap::new(classes, 0.5).unwrap().with_impassable([ClassId(3)]);
    let config = config(KernelKind::PerClass);
    let same = |est: &GpCostEstimator| {
        let from_mean = est.plan_graph(0.5).unwrap();
        assert_eq!(from_mean, GridGraph::new(&est.plan_costs().unwrap(), 0.5).unwrap());
        from_mean
    };
    let mut est = GpCostEstimator::new(&map, &config, 1e-3).unwrap();
    let before = same(&est);
    let batch: Vec<Measurement> = (0..40)
        .map(|k| Cell::new((k * 7) % w, (k * 3) % h))
        .filter(|&c| map.class_at(c) != Some(ClassId(3)))
        .enumerate()
        .map(|(k, cell)| Measurement { cell, energy_j_per_m: if k % 5 == 0 { 0.0 } else { 5.0 + k as f64 } })
        .collect();
    est.observe(&batch).unwrap();
    let after = same(&est);
    assert_ne!(before, after, "the measurements moved the map");
    assert!(!after.is_passable(Cell::new(18, 0)), "the impassable class stays impassable");
    assert_eq!(after.min_cost_j_per_m().to_bits(), 1e-3f64.to_bits(), "the floor clamps some cells");
    same(&est.clone().with_optimism(1.5).unwrap());
}

/// The loop hands the estimator its last graph back (`replan_graph`): the estimator rewrites,
/// in place, only the cells of the classes measured since, and the graph is the one
/// `plan_graph` builds afresh, bit for bit, after every batch: batches in one class and in
/// several, with hyperparameter fitting (a refit class changes), with a distance-only kernel
/// (one label: every cell), with κ > 0 (never reused), and when handed another graph.
#[test]
fn graphs_rewritten_where_the_classes_changed_are_the_fresh_ones() {
    // Rows of two and a half chunks of 64 cells; four classes in blocks, one impassable.
    let (w, h) = (150, 12);
    let classes =
        Grid::from_vec(w, h, (0..w * h).map(|i| ClassId(((i % w) / 37 + (i / w) / 4) as u16 % 4)).collect()).unwrap();
    let map = TerrainMap::new(classes, 0.5).unwrap().with_impassable([ClassId(3)]);
    let batches: Vec<Vec<Measurement>> = (0..12)
        .map(|b| {
            (0..10)
                .map(|k| {
                    // Early batches stay in one block (one class); later ones cross several.
                    let x = if b < 4 { 40 + (k * 3) % 30 } else { (b * 31 + k * 17) % w };
                    Cell::new(x, (b + k) % h)
                })
                .filter(|&c| map.class_at(c) != Some(ClassId(3)))
                .map(|cell| Measurement { cell, energy_j_per_m: 3.0 + (cell.x % 9) as f64 * 4.0 })
                .collect()
        })
        .collect();
    let estimators = [
        GpCostEstimator::new(&map, &config(KernelKind::PerClass), 1e-3).unwrap(),
        GpCostEstimator::new(&map, &config(KernelKind::PerClass), 1e-3)
            .unwrap()
            .with_hyperparameter_fitting(terrawatt_gp::FitGrid::default_for(8.0)),
        GpCostEstimator::new(&map, &config(KernelKind::DistanceOnly), 1e-3).unwrap(),
        GpCostEstimator::new(&map, &config(KernelKind::PerClass), 1e-3).unwrap().with_optimism(1.0).unwrap(),
    ];
    for (e, mut est) in estimators.into_iter().enumerate() {
        let mut graph = est.replan_graph(None, 0.5).unwrap();
        for (b, batch) in batches.iter().enumerate() {
            est.observe(batch).unwrap();
            let id = graph.id();
            // Every third round the loop hands back a copy: not the graph it wrote.
            let handed = if b % 3 == 2 { graph.clone() } else { graph };
            let handed_id = handed.id();
            graph = est.replan_graph(Some(handed), 0.5).unwrap();
            let fresh = est.plan_graph(0.5).unwrap();
            assert_eq!(graph, fresh, "estimator {e}, batch {b}");
            assert_eq!(graph.min_cost_j_per_m().to_bits(), fresh.min_cost_j_per_m().to_bits());
            assert_eq!(graph.max_cost_j_per_m().to_bits(), fresh.max_cost_j_per_m().to_bits());
            let kept = graph.id() == handed_id;
            assert_eq!(kept, e != 3 && handed_id == id, "estimator {e}, batch {b}: rewritten in place or built afresh");
        }
    }
}
