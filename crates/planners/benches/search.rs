//! Search benchmarks (docs/benchmarks.md has the numbers and the command).
//!
//! Inputs: `EnergyGrid::random_uniform(n, n, 1.0, 100.0, seed = 1)`, the same grid that
//! `cargo xtask gen-grid` writes for the SciPy comparison script (and, for the replanner's
//! first plan, a smooth map of sines).

#![allow(clippy::expect_used, reason = "benchmark inputs are constructed valid; a failure is a bug to see")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use petgraph::visit::EdgeRef;
use terrawatt_energy::EnergyGrid;
use terrawatt_planners::{FrontierKind, GridGraph, astar, cost_to_go_with, dijkstra};
use terrawatt_terrain::Cell;

fn graph(n: usize) -> GridGraph {
    let energy = EnergyGrid::random_uniform(n, n, 1.0, 100.0, 1).expect("valid range");
    GridGraph::new(&energy, 1.0).expect("valid graph")
}

fn full_field(c: &mut Criterion) {
    let mut group = c.benchmark_group("cost_to_go");
    group.sample_size(10);
    for n in [300usize, 1000] {
        let g = graph(n);
        group.throughput(Throughput::Elements((n * n) as u64));
        for (name, kind) in [
            ("buckets", FrontierKind::Auto),
            ("binary_heap", FrontierKind::Binary),
            ("radix_heap", FrontierKind::Radix),
        ] {
            group.bench_with_input(BenchmarkId::new(name, n), &g, |b, g| {
                b.iter(|| cost_to_go_with(black_box(g), Cell::new(n / 2, n / 2), kind).expect("passable goal"));
            });
        }
    }
    let n = 300;
    let g = graph(n);
    let goal = g.index_of(Cell::new(n / 2, n / 2)).expect("inside");
    group.throughput(Throughput::Elements((n * n) as u64));
    group.bench_with_input(BenchmarkId::new("petgraph_dijkstra", n), &g, |b, g| {
        b.iter(|| petgraph::algo::dijkstra(black_box(g), goal, None, |e| *e.weight()));
    });
    group.finish();
}

fn single_pair(c: &mut Criterion) {
    let mut group = c.benchmark_group("single_pair_corner_to_corner");
    group.sample_size(10);
    for n in [300usize, 1000] {
        let g = graph(n);
        let (s, t) = (Cell::new(0, 0), Cell::new(n - 1, n - 1));
        group.bench_with_input(BenchmarkId::new("dijkstra", n), &g, |b, g| {
            b.iter(|| dijkstra(black_box(g), s, t).expect("reachable"));
        });
        group.bench_with_input(BenchmarkId::new("astar", n), &g, |b, g| {
            b.iter(|| astar(black_box(g), s, t).expect("reachable"));
        });
    }
    let n = 300;
    let g = graph(n);
    let (s, t) = (0usize, n * n - 1);
    group.bench_with_input(BenchmarkId::new("petgraph_dijkstra", n), &g, |b, g| {
        b.iter(|| petgraph::algo::dijkstra(black_box(g), s, Some(t), |e| *e.weight()));
    });
    let floor = 1.0;
    group.bench_with_input(BenchmarkId::new("petgraph_astar", n), &g, |b, g| {
        b.iter(|| {
            petgraph::algo::astar(
                black_box(g),
                s,
                |v| v == t,
                |e| *e.weight(),
                |v| {
                    let (dx, dy) = ((n - 1) - v % n, (n - 1) - v / n);
                    floor * ((2f64.sqrt() - 1.0) * dx.min(dy) as f64 + dx.max(dy) as f64)
                },
            )
        });
    });
    group.finish();
}

/// Where A* pays: uniform costs (the heuristic is exact up to the octile metric), and the
/// gravity case, whose Dijkstra cannot use buckets.
fn special_cases(c: &mut Criterion) {
    let mut group = c.benchmark_group("special_cases");
    group.sample_size(10);
    let n = 1000;
    let uniform = GridGraph::new(&EnergyGrid::uniform(n, n, 50.0).expect("valid"), 1.0).expect("valid graph");
    let (s, t) = (Cell::new(0, 0), Cell::new(n - 1, n - 1));
    group.bench_function("uniform_1000/dijkstra", |b| {
        b.iter(|| dijkstra(black_box(&uniform), s, t).expect("reachable"))
    });
    group.bench_function("uniform_1000/astar", |b| b.iter(|| astar(black_box(&uniform), s, t).expect("reachable")));
    let hills = terrawatt_terrain::Grid::from_vec(
        n,
        n,
        (0..n * n).map(|i| 5.0 * ((i % n) as f64 / 50.0).sin() * ((i / n) as f64 / 70.0).cos()).collect(),
    )
    .expect("valid shape");
    let sloped = graph(n).with_elevation(&hills, 20.0).expect("valid elevation");
    for (name, kind) in [("radix_heap", FrontierKind::Radix), ("binary_heap", FrontierKind::Binary)] {
        group.bench_function(format!("gravity_cost_to_go_1000/{name}"), |b| {
            b.iter(|| cost_to_go_with(black_box(&sloped), Cell::new(n / 2, n / 2), kind).expect("passable goal"));
        });
    }
    group.finish();
}

/// What `terrawatt.plan` does in Rust, for the Python overhead (scripts/bench_python.py): the
/// graph from a C-order `Array2` of costs (one copy), then Dijkstra corner to corner.
fn from_array_then_plan(c: &mut Criterion) {
    let mut group = c.benchmark_group("from_array_then");
    group.sample_size(20);
    let n = 1000;
    let costs = EnergyGrid::random_uniform(n, n, 1.0, 100.0, 1).expect("valid range").grid().clone().into_array();
    let (s, t) = (Cell::new(0, 0), Cell::new(n - 1, n - 1));
    group.bench_function("dijkstra_1000", |b| {
        b.iter(|| {
            let g = GridGraph::from_array(black_box(costs.view()), 1.0).expect("valid graph");
            dijkstra(&g, s, t).expect("reachable")
        });
    });
    group.finish();
}

/// A replanner's first plan: its reference (the cost-to-go to the goal over the whole map) and
/// the plan bounded by it. On smooth costs (a planning map from a GP's mean) the reference is
/// swept (`sweep.rs`); on the random costs of the benches above the sweeps give up after four
/// maps' worth of cells and the reverse Dijkstra computes it (the worst case: both).
fn first_replan(c: &mut Criterion) {
    let mut group = c.benchmark_group("replanner_first_plan_1000");
    group.sample_size(10);
    let n = 1000;
    let smooth = terrawatt_planners::ndarray::Array2::from_shape_fn((n, n), |(y, x)| {
        20.0 + 15.0 * ((x as f64 / n as f64 * 7.0).sin() * (y as f64 / n as f64 * 5.0).cos())
    });
    let smooth = GridGraph::from_array(smooth.view(), 1.0).expect("valid graph");
    let (s, t) = (Cell::new(0, 0), Cell::new(n - 1, n - 1));
    for (name, g) in [("smooth", &smooth), ("random", &graph(n))] {
        group.bench_function(name, |b| {
            b.iter(|| terrawatt_planners::Replanner::new(t).plan(black_box(g), s, &[]).expect("reachable"));
        });
    }
    group.bench_function("smooth/dijkstra", |b| b.iter(|| dijkstra(black_box(&smooth), s, t).expect("reachable")));
    group.finish();
}

criterion_group!(benches, full_field, single_pair, special_cases, from_array_then_plan, first_replan);
criterion_main!(benches);
