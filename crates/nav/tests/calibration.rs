//! Calibration of path-energy budgets (docs/real-data.md, "Energy budgets"): on worlds drawn
//! from the GP's own prior, the realised energy of a path must fall inside the predicted 50%
//! and 90% intervals as often as they say — within ±5 points over 400 worlds — both for a path
//! fixed in advance (where the Gaussian is exact) and for the path planned on the posterior mean
//! (where choosing the cheapest-looking path biases the prediction low).

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use terrawatt_energy::{EnergyGrid, Measurement, flat_move_energy_j};
use terrawatt_nav::{ClassPrior, GpConfig, KernelKind, MapEstimator};
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

const SIDE: usize = 24;
const PRIORS: [ClassPrior; 2] = [
    ClassPrior { mean: 40.0, signal_std: 8.0, length_scale_m: 4.0, offset_std: 4.0 },
    ClassPrior { mean: 55.0, signal_std: 8.0, length_scale_m: 4.0, offset_std: 4.0 },
];
const NOISE: f64 = 2.0;

/// Lower Cholesky factor of the 1-D SE matrix over `SIDE` cell centres (1 m), with jitter.
fn chol_1d(length_scale_m: f64) -> Vec<Vec<f64>> {
    let k = |i: usize, j: usize| {
        let d = i as f64 - j as f64;
        (-d * d / (2.0 * length_scale_m * length_scale_m)).exp() + if i == j { 1e-9 } else { 0.0 }
    };
    let mut l = vec![vec![0.0; SIDE]; SIDE];
    for i in 0..SIDE {
        for j in 0..=i {
            let s: f64 = (0..j).map(|m| l[i][m] * l[j][m]).sum();
            l[i][j] = if i == j { (k(i, i) - s).sqrt() } else { (k(i, j) - s) / l[j][j] };
        }
    }
    l
}

/// One class's field from its GP prior on the whole lattice: `μ + b + σ_f · L Z Lᵀ` (the SE
/// kernel on a grid is the Kronecker product of two 1-D ones).
fn prior_field(p: &ClassPrior, l: &[Vec<f64>], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let z: Vec<f64> = (0..SIDE * SIDE).map(|_| StandardNormal.sample(rng)).collect();
    let g: f64 = StandardNormal.sample(rng);
    let b = p.offset_std * g;
    let mut lz = vec![0.0; SIDE * SIDE]; // rows: L · Z
    for i in 0..SIDE {
        for j in 0..SIDE {
            lz[i * SIDE + j] = (0..=i).map(|k| l[i][k] * z[k * SIDE + j]).sum();
        }
    }
    let mut out = vec![0.0; SIDE * SIDE]; // (L Z) · Lᵀ
    for i in 0..SIDE {
        for j in 0..SIDE {
            let v: f64 = (0..=j).map(|k| lz[i * SIDE + k] * l[j][k]).sum();
            out[i * SIDE + j] = p.mean + b + p.signal_std * v;
        }
    }
    out
}

fn true_energy(truth: &Grid<f64>, cells: &[Cell]) -> f64 {
    cells
        .windows(2)
        .map(|w| {
            let d = if w[0].x != w[1].x && w[0].y != w[1].y { 2f64.sqrt() } else { 1.0 };
            flat_move_energy_j(truth[w[0]], truth[w[1]], d)
        })
        .sum()
}

#[test]
fn budgets_are_calibrated_on_worlds_from_the_prior() {
    let l = chol_1d(PRIORS[0].length_scale_m);
    let config = GpConfig {
        kernel: KernelKind::PerClass,
        noise_std: NOISE,
        default: PRIORS[0],
        classes: [(0u16, PRIORS[0]), (1u16, PRIORS[1])].into_iter().collect(),
        approximation: Default::default(),
    };
    let (start, goal) = (Cell::new(0, 0), Cell::new(SIDE - 1, SIDE - 1));
    // A fixed path: along the bottom row, then up the right column.
    let fixed: Vec<Cell> =
        (0..SIDE).map(|x| Cell::new(x, 0)).chain((1..SIDE).map(|y| Cell::new(SIDE - 1, y))).collect();
    let worlds = 400;
    let (mut fixed_50, mut fixed_90, mut planned_50, mut planned_90) = (0, 0, 0, 0);
    let mut planned_bias = 0.0;
    for seed in 0..worlds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Two classes split by a random diagonal line.
        let cut = rng.random_range(10..38);
        let classes = Grid::from_vec(
            SIDE,
            SIDE,
            (0..SIDE * SIDE).map(|i| ClassId(u16::from(i % SIDE + i / SIDE > cut))).collect(),
        )
        .unwrap();
        let fields = [prior_field(&PRIORS[0], &l, &mut rng), prior_field(&PRIORS[1], &l, &mut rng)];
        let truth = Grid::from_vec(
            SIDE,
            SIDE,
            classes.as_slice().iter().enumerate().map(|(i, c)| fields[usize::from(c.0)][i]).collect(),
        )
        .unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap();
        let mut est = MapEstimator::new(&map, &config).unwrap();
        let measured: Vec<Measurement> = (0..30)
            .map(|_| {
                let cell = Cell::new(rng.random_range(0..SIDE), rng.random_range(0..SIDE));
                let e: f64 = StandardNormal.sample(&mut rng);
                Measurement { cell, energy_j_per_m: truth[cell] + NOISE * e }
            })
            .collect();
        est.add(&measured).unwrap();
        let mean = est.mean().unwrap().map(|v| v.max(1e-3));
        let graph = terrawatt_planners::GridGraph::new(&EnergyGrid::new(mean).unwrap(), 1.0).unwrap();
        let planned = terrawatt_planners::dijkstra(&graph, start, goal).unwrap().cells;
        for (cells, in50, in90) in
            [(&fixed, &mut fixed_50, &mut fixed_90), (&planned, &mut planned_50, &mut planned_90)]
        {
            let pe = est.path_energy(cells).unwrap();
            let real = true_energy(&truth, cells);
            let (a, b) = pe.interval(0.5);
            let (c, d) = pe.interval(0.9);
            *in50 += usize::from(a <= real && real <= b);
            *in90 += usize::from(c <= real && real <= d);
            if std::ptr::eq(cells, &planned) {
                planned_bias += (real - pe.mean_j) / pe.std_j;
            }
        }
    }
    let pct = |k: usize| 100.0 * k as f64 / worlds as f64;
    eprintln!(
        "fixed path: {:.1}% in the 50% interval, {:.1}% in the 90%; planned path: {:.1}% / {:.1}%, mean (real − predicted)/std {:.2}",
        pct(fixed_50),
        pct(fixed_90),
        pct(planned_50),
        pct(planned_90),
        planned_bias / worlds as f64
    );
    for (what, got, nominal) in [
        ("fixed 50%", pct(fixed_50), 50.0),
        ("fixed 90%", pct(fixed_90), 90.0),
        ("planned 50%", pct(planned_50), 50.0),
        ("planned 90%", pct(planned_90), 90.0),
    ] {
        assert!((got - nominal).abs() <= 5.0, "{what}: {got:.1}% against {nominal}%");
    }
}
