//! One replan of the online loop on a million-cell map (docs/benchmarks.md has the numbers and
//! the command): taking in the batch (`observe`), the planning map (the GP posterior mean over
//! every cell, `plan_costs`; with the graph on it in one pass, `plan_graph`; rewritten in the
//! last graph where the classes changed, `replan_graph`, as the loop asks for it) and the search
//! on it (Dijkstra, and the loop's `Replanner` with the reference it would hold, on a fresh
//! graph and on the rewritten one), after the robot has measured a realistic number of cells and
//! then 10 more.
//!
//! Input: the seeded Voronoi environment of the studies (`families::generate`, informative
//! prior, seed 0) at 1000 × 1000 cells of 1 m, and the measurements along its optimal path
//! (every cell of it, truth + N(0, 1), 1227 measurements, taken in batches of 10), or with
//! `TERRAWATT_BENCH_N=5000` cells of more paths across the map added up to that many
//! measurements.
//!
//! Each timed routine hands back, with its result, the copy of the estimator or replanner it
//! worked on, so that criterion drops it after the timing: the loop keeps one estimator and one
//! replanner for the whole episode and never frees a copy of either (dropping the estimator's
//! copy with its Cholesky factors is milliseconds at n = 5000, work the loop never does).

#![allow(clippy::expect_used, reason = "benchmark inputs are constructed valid; a failure is a bug to see")]
use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use terrawatt_energy::Measurement;
use terrawatt_nav::{CostEstimator, DEFAULT_COST_FLOOR_J_PER_M, GpCostEstimator};
use terrawatt_studies::families::{EnvironmentSpec, Family, Prior, generate};

fn replan(c: &mut Criterion) {
    let spec =
        EnvironmentSpec { family: Family::Voronoi, prior: Prior::Informative, size: 1000, seed: 0, replan_every: 10 };
    let s = generate(&spec, None).expect("valid environment");
    let graph = s.world.truth_graph().expect("valid graph");
    let path = terrawatt_planners::dijkstra(&graph, s.start(), s.goal()).expect("reachable");
    let noise = Normal::new(0.0, 1.0).expect("valid");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut batch: Vec<Measurement> = path
        .cells
        .iter()
        .map(|&cell| Measurement { cell, energy_j_per_m: s.world.truth.grid()[cell] + noise.sample(&mut rng) })
        .collect();
    // The optimal path's cells (the 1000² episode ends with 1226 measurements), or as many plus
    // cells of more paths across the map (corner to corner the other way, the mid-lines, the
    // quarter-lines), to `TERRAWATT_BENCH_N` (5000: the field-scale replan target; at most what
    // those paths hold).
    let target_n: usize = std::env::var("TERRAWATT_BENCH_N")
        .map(|v| v.parse().expect("TERRAWATT_BENCH_N must be a number of measurements, e.g. 5000"))
        .unwrap_or(0);
    if target_n > batch.len() {
        let side = s.world.map.width();
        let ends = [
            (terrawatt_terrain::Cell::new(side - 1, 0), terrawatt_terrain::Cell::new(0, side - 1)),
            (terrawatt_terrain::Cell::new(0, side / 2), terrawatt_terrain::Cell::new(side - 1, side / 2)),
            (terrawatt_terrain::Cell::new(side / 2, 0), terrawatt_terrain::Cell::new(side / 2, side - 1)),
            (terrawatt_terrain::Cell::new(0, side / 4), terrawatt_terrain::Cell::new(side - 1, side / 4)),
            (terrawatt_terrain::Cell::new(side / 4, 0), terrawatt_terrain::Cell::new(side / 4, side - 1)),
        ];
        let mut seen: std::collections::BTreeSet<_> = batch.iter().map(|m| m.cell).collect();
        'more: for (a, b) in ends {
            let Ok(p) = terrawatt_planners::dijkstra(&graph, a, b) else { continue };
            for cell in p.cells {
                if batch.len() >= target_n {
                    break 'more;
                }
                if seen.insert(cell) {
                    batch.push(Measurement {
                        cell,
                        energy_j_per_m: s.world.truth.grid()[cell] + noise.sample(&mut rng),
                    });
                }
            }
        }
    }
    let mut est = GpCostEstimator::new(&s.world.map, &s.ours_config(), DEFAULT_COST_FLOOR_J_PER_M).expect("valid");
    // In batches of 10, as the loop takes them (so each class's factor has the room the loop's
    // geometric growth leaves it, and an append in the benches below grows it only as rarely).
    for chunk in batch.chunks(10) {
        est.observe(chunk).expect("valid measurements");
    }
    eprintln!("{} measurements on {} cells", batch.len(), s.world.map.classes().len());
    let mut group = c.benchmark_group(format!("replan_1000x1000_n{}", batch.len()));
    group.sample_size(10);
    let before = est.plan_costs().expect("valid");
    // The next replan: 10 more measurements (the paper's m), beside the first ones, then the
    // planning map — which recomputes only the classes they fall in.
    let next: Vec<Measurement> = batch[..10]
        .iter()
        .map(|m| Measurement { cell: m.cell, energy_j_per_m: m.energy_j_per_m + noise.sample(&mut rng) })
        .collect();
    // The planning map after `next`, from an estimator whose last planning map is cached (as in
    // the loop, where every replan asks for one).
    let after_next = |group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
                      name: &str,
                      est: &GpCostEstimator| {
        est.plan_costs().expect("valid");
        group.bench_function(name, |b| {
            b.iter_batched(
                || {
                    let mut e = est.clone();
                    e.observe(&next).expect("valid measurements");
                    e
                },
                |e| {
                    let costs = e.plan_costs().expect("valid");
                    black_box((e, costs))
                },
                BatchSize::LargeInput,
            )
        });
    };
    // Taking the 10 in (the Cholesky append of the classes they fall in), on a copy of the
    // estimator as the loop holds it.
    group.bench_function("observe_10_more", |b| {
        b.iter_batched(
            || est.clone(),
            |mut e| {
                e.observe(&next).expect("valid measurements");
                black_box(e)
            },
            BatchSize::LargeInput,
        )
    });
    after_next(&mut group, "plan_costs_after_10_more", &est);
    // What the loop asks for since the graph is written straight from the mean: the planning
    // map and the graph on it in one pass (it replaces `plan_costs` + `graph`).
    est.plan_costs().expect("valid");
    let cell_size_m = s.world.map.cell_size_m();
    group.bench_function("plan_graph_after_10_more", |b| {
        b.iter_batched(
            || {
                let mut e = est.clone();
                e.observe(&next).expect("valid measurements");
                e
            },
            |e| {
                let graph = e.plan_graph(cell_size_m).expect("valid");
                black_box((e, graph))
            },
            BatchSize::LargeInput,
        )
    });
    // What the loop does since it hands its last graph back: the estimator rewrites only the
    // cells of the classes the 10 fall in (`replan_graph`), in the graph it wrote before them.
    group.bench_function("replan_graph_after_10_more", |b| {
        b.iter_batched(
            || {
                let mut e = est.clone();
                let written = e.replan_graph(None, cell_size_m).expect("valid");
                e.observe(&next).expect("valid measurements");
                (e, written)
            },
            |(mut e, written)| {
                let graph = e.replan_graph(Some(written), cell_size_m).expect("valid");
                black_box((e, graph))
            },
            BatchSize::LargeInput,
        )
    });
    // The same with the reduced-rank GP (`approximation: ReducedRank()`), whose update cost does
    // not grow with n.
    let mut rr_config = s.ours_config();
    rr_config.approximation = terrawatt_nav::Approximation::ReducedRank { basis_per_axis: None };
    let mut rr = GpCostEstimator::new(&s.world.map, &rr_config, DEFAULT_COST_FLOOR_J_PER_M).expect("valid");
    rr.observe(&batch).expect("valid measurements");
    after_next(&mut group, "plan_costs_after_10_more_reduced_rank", &rr);
    let mut after_est = est.clone();
    after_est.observe(&next).expect("valid measurements");
    let costs = after_est.plan_costs().expect("valid");
    let g = s.world.graph(&costs, terrawatt_nav::Gravity::Include).expect("valid graph");
    group.bench_function("graph", |b| {
        b.iter(|| black_box(s.world.graph(&costs, terrawatt_nav::Gravity::Include).expect("valid graph")))
    });
    group.bench_function("dijkstra", |b| {
        b.iter(|| black_box(terrawatt_planners::dijkstra(&g, s.start(), s.goal()).expect("reachable")))
    });
    // The replanner as the loop holds it: its reference from the map before the batch, the
    // previous plan as the hint.
    let g_before = s.world.graph(&before, terrawatt_nav::Gravity::Include).expect("valid graph");
    let mut primed = terrawatt_planners::Replanner::new(s.goal());
    let hint = primed.plan(&g_before, s.start(), &[]).expect("reachable").cells;
    group.bench_function("replanner", |b| {
        b.iter_batched(
            || primed.clone(),
            |mut r| {
                let plan = r.plan(&g, s.start(), &hint).expect("reachable");
                black_box((r, plan))
            },
            BatchSize::LargeInput,
        )
    });
    // The replanner as the loop holds it since the graph is rewritten in place: its bounds per
    // chunk of the graph before the batch are kept, and only the chunks the rewrite changed are
    // passed over again.
    let mut written_est = est.clone();
    let written = written_est.replan_graph(None, cell_size_m).expect("valid");
    let mut primed_in_place = terrawatt_planners::Replanner::new(s.goal());
    let hint_in_place = primed_in_place.plan(&written, s.start(), &[]).expect("reachable").cells;
    written_est.observe(&next).expect("valid measurements");
    let rewritten = written_est.replan_graph(Some(written), cell_size_m).expect("valid");
    assert_eq!(rewritten, g, "the rewritten graph is the fresh one");
    group.bench_function("replanner_on_the_rewritten_graph", |b| {
        b.iter_batched(
            || primed_in_place.clone(),
            |mut r| {
                let plan = r.plan(&rewritten, s.start(), &hint_in_place).expect("reachable");
                black_box((r, plan))
            },
            BatchSize::LargeInput,
        )
    });
    group.bench_function("replanner_fresh_reference", |b| {
        b.iter(|| black_box(terrawatt_planners::Replanner::new(s.goal()).plan(&g, s.start(), &[]).expect("reachable")))
    });
    group.finish();
}

criterion_group!(benches, replan);
criterion_main!(benches);
