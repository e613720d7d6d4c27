//! GP benchmarks (docs/benchmarks.md has the numbers and the command).
//!
//! Data: `n` measurement positions at random cell centres of a 500 m × 500 m map (1 m cells),
//! values `50 + 5·N(0,1)`-like uniform noise, drawn by ChaCha8 from seed 7; hyperparameters
//! `μ = 50, σ_f = 5 J/m, σ_d = 10 m, σ_b = 0`, `σ_ε = 1 J/m` (the sklearn comparison,
//! `scripts/bench_sklearn_gp.py`, uses the same sizes and hyperparameters).

#![allow(clippy::expect_used, reason = "benchmark inputs are constructed valid; a failure is a bug to see")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]

use std::hint::black_box;

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrawatt_gp::{Basis, Gp, Hyperparameters, Point, ReducedRankGp};

const HYPER: Hyperparameters = Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 10.0, offset_std: 0.0 };

fn data(n: usize, seed: u64) -> (Vec<Point>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pts = (0..n)
        .map(|_| Point::new(f64::from(rng.random_range(0u32..500)) + 0.5, f64::from(rng.random_range(0u32..500)) + 0.5))
        .collect();
    let ys = (0..n).map(|_| 50.0 + rng.random_range(-8.0..8.0)).collect();
    (pts, ys)
}

fn fitted(n: usize) -> Gp {
    let (pts, ys) = data(n, 7);
    let mut gp = Gp::new(HYPER, 1.0).expect("valid");
    gp.add(&pts, &ys).expect("factorises");
    gp
}

fn append(c: &mut Criterion) {
    let mut group = c.benchmark_group("append_10");
    group.sample_size(20);
    for n in [500usize, 1000, 2000, 4000] {
        let mut gp = fitted(n);
        // Steady state: the factor has room for the batch (it grows by 25% when full).
        gp.reserve(10);
        let (pts, ys) = data(10, 8);
        group.bench_with_input(BenchmarkId::new("to_n", n), &gp, |b, gp| {
            b.iter_batched(
                || gp.clone(),
                |mut g| {
                    g.add(black_box(&pts), black_box(&ys)).expect("factorises");
                    g
                },
                BatchSize::LargeInput,
            );
        });
    }
    // The one append in n/4 that grows the storage (copies the factor).
    let gp = fitted(2000);
    let (pts, ys) = data(10, 8);
    group.bench_function("to_n/2000_with_growth", |b| {
        b.iter_batched(
            || gp.clone(),
            |mut g| {
                g.add(black_box(&pts), black_box(&ys)).expect("factorises");
                g
            },
            BatchSize::LargeInput,
        );
    });
    let (pts, ys) = data(2010, 7);
    group.bench_function("fresh_factorisation_2010", |b| {
        b.iter(|| {
            let mut g = Gp::new(HYPER, 1.0).expect("valid");
            g.add(black_box(&pts), black_box(&ys)).expect("factorises");
            g
        });
    });
    group.finish();
}

fn lattice(side: usize) -> Vec<f64> {
    (0..side).map(|i| i as f64 * 500.0 / side as f64 + 0.5).collect()
}

fn mean(c: &mut Criterion) {
    let mut group = c.benchmark_group("posterior_mean");
    group.sample_size(10);
    let gp = fitted(2000);
    for side in [100usize, 250, 500, 1000] {
        let xs = lattice(side);
        group.throughput(Throughput::Elements((side * side) as u64));
        group.bench_with_input(BenchmarkId::new("lattice_n2000_cells", side * side), &xs, |b, xs| {
            b.iter(|| gp.predict_mean_lattice(black_box(xs), black_box(xs)));
        });
    }
    for n in [250usize, 500, 1000, 4000] {
        let g = fitted(n);
        let xs = lattice(500);
        group.throughput(Throughput::Elements(250_000));
        group.bench_with_input(BenchmarkId::new("lattice_250k_cells_n", n), &xs, |b, xs| {
            b.iter(|| g.predict_mean_lattice(black_box(xs), black_box(xs)));
        });
    }
    let xs = lattice(250);
    let queries: Vec<Point> = xs.iter().flat_map(|&y| xs.iter().map(move |&x| Point::new(x, y))).collect();
    group.throughput(Throughput::Elements(queries.len() as u64));
    group.bench_function("dense_mean_n2000_cells_62500", |b| b.iter(|| gp.predict_mean(black_box(&queries))));
    let few: Vec<Point> = queries.iter().step_by(25).copied().collect();
    group.throughput(Throughput::Elements(few.len() as u64));
    group.bench_function("dense_mean_and_variance_n2000_cells_2500", |b| b.iter(|| gp.predict(black_box(&few))));
    group.finish();
}

/// A path of `k` cells: a staircase walk from (10, 10) (a step right or up, seeded), with the
/// metres driven in each cell as weights — a planned path's shape.
fn path(k: usize) -> (Vec<Point>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut x, mut y) = (10u32, 10u32);
    let mut pts = Vec::with_capacity(k);
    for _ in 0..k {
        pts.push(Point::new(f64::from(x) + 0.5, f64::from(y) + 0.5));
        if rng.random_range(0..2) == 0 { x += 1 } else { y += 1 }
    }
    (pts, vec![1.2; k])
}

/// A path's energy under the GP: mean and variance through the posterior covariance.
fn path_energy(c: &mut Criterion) {
    let mut group = c.benchmark_group("path_energy");
    group.sample_size(20);
    let gp = fitted(2000);
    for k in [500usize, 2000] {
        let (q, w) = path(k);
        group.bench_with_input(BenchmarkId::new("lattice_n2000_cells", k), &(q.clone(), w.clone()), |b, (q, w)| {
            b.iter(|| gp.linear_functional(black_box(q), black_box(w), Some(1.0)).expect("on the lattice"));
        });
        group.bench_with_input(BenchmarkId::new("exact_n2000_cells", k), &(q, w), |b, (q, w)| {
            b.iter(|| gp.linear_functional(black_box(q), black_box(w), None).expect("valid"));
        });
    }
    group.finish();
}

/// The reduced-rank GP at field scale: a 500 m × 500 m map of 1000 × 1000 cells
/// (0.5 m), the field test's kernel (`σ_f = 15`, `σ_d = 30 m`), `σ_ε = 3`, the default basis
/// (`Basis::for_kernel`: 37 × 37 = 1369 functions); measurements at random positions.
fn reduced_rank(c: &mut Criterion) {
    let hyper = Hyperparameters { mean: 30.0, signal_std: 15.0, length_scale_m: 30.0, offset_std: 0.0 };
    let basis = Basis::for_kernel(&hyper, [[0.0, 500.0], [0.0, 500.0]]);
    let field = |n: usize, seed: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pts: Vec<Point> =
            (0..n).map(|_| Point::new(rng.random_range(0.0..500.0), rng.random_range(0.0..500.0))).collect();
        let ys: Vec<f64> = (0..n).map(|_| 45.0 + rng.random_range(-8.0..8.0)).collect();
        (pts, ys)
    };
    let fitted = |n: usize| {
        let mut gp = ReducedRankGp::new(hyper, 3.0, basis).expect("valid basis");
        let (pts, ys) = field(n, 7);
        gp.add(&pts, &ys).expect("finite data");
        gp
    };
    let mut group = c.benchmark_group("reduced_rank");
    group.sample_size(10);
    let (new_pts, new_ys) = field(10, 8);
    for n in [1000usize, 50_000] {
        let gp = fitted(n);
        group.bench_function(BenchmarkId::new("append_10_onto", n), |b| {
            b.iter_batched(
                || gp.clone(),
                |mut g| g.add(black_box(&new_pts), black_box(&new_ys)).expect("finite data"),
                BatchSize::LargeInput,
            );
        });
    }
    let gp = fitted(5000);
    let centres: Vec<f64> = (0..1000).map(|i| (f64::from(i) + 0.5) * 0.5).collect();
    group.throughput(Throughput::Elements(1_000_000));
    group.bench_function("lattice_mean_1000x1000_n5000", |b| {
        b.iter(|| gp.predict_lattice(black_box(&centres), &centres, false).expect("inside"));
    });
    group.bench_function("lattice_mean_and_std_1000x1000_n5000", |b| {
        b.iter(|| gp.predict_lattice(black_box(&centres), &centres, true).expect("inside"));
    });
    group.finish();
}

criterion_group!(benches, append, mean, path_energy, reduced_rank);
criterion_main!(benches);
