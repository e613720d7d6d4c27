//! The reduced-rank GP against the exact GP (the reference): means and standard deviations over
//! random maps within a measured bound, the lattice path against the point path, batches, the
//! marginal likelihood, refusals, and bit-identical results at any thread count.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
#![allow(clippy::cast_precision_loss, reason = "test sizes are small")]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrawatt_gp::{Basis, Gp, Hyperparameters, Point, ReducedRankGp};

struct Case {
    hyper: Hyperparameters,
    noise: f64,
    extent: [[f64; 2]; 2],
    n: usize,
    seed: u64,
}

fn data(c: &Case) -> (Vec<Point>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
    let [[x0, x1], [y0, y1]] = c.extent;
    let pts: Vec<Point> = (0..c.n).map(|_| Point::new(rng.random_range(x0..x1), rng.random_range(y0..y1))).collect();
    let vals = pts
        .iter()
        .map(|p| c.hyper.mean + 8.0 * (p.x / 7.0).sin() * (p.y / 5.0).cos() + rng.random_range(-2.0..2.0))
        .collect();
    (pts, vals)
}

fn queries(c: &Case, k: usize) -> Vec<Point> {
    let [[x0, x1], [y0, y1]] = c.extent;
    (0..k * k)
        .map(|i| {
            Point::new(
                x0 + (x1 - x0) * ((i % k) as f64 + 0.5) / k as f64,
                y0 + (y1 - y0) * ((i / k) as f64 + 0.5) / k as f64,
            )
        })
        .collect()
}

/// Largest |mean difference| and |std difference| against the exact GP, over σ_f.
fn errors(c: &Case) -> (f64, f64, usize) {
    let (pts, vals) = data(c);
    let mut exact = Gp::new(c.hyper, c.noise).unwrap();
    exact.add(&pts, &vals).unwrap();
    let mut rr = ReducedRankGp::new(c.hyper, c.noise, Basis::for_kernel(&c.hyper, c.extent)).unwrap();
    rr.add(&pts, &vals).unwrap();
    let q = queries(c, 23);
    let (a, b) = (exact.predict(&q), rr.predict(&q).unwrap());
    let dm = a.mean.iter().zip(&b.mean).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let ds = a.variance.iter().zip(&b.variance).map(|(x, y)| (x.sqrt() - y.sqrt()).abs()).fold(0.0, f64::max);
    (dm / c.hyper.signal_std, ds / c.hyper.signal_std, rr.basis_functions())
}

fn cases() -> Vec<Case> {
    let h =
        |signal_std, length_scale_m, offset_std| Hyperparameters { mean: 50.0, signal_std, length_scale_m, offset_std };
    vec![
        Case { hyper: h(6.0, 5.0, 0.0), noise: 1.5, extent: [[0.0, 30.0], [0.0, 20.0]], n: 150, seed: 1 },
        Case { hyper: h(10.0, 12.0, 0.0), noise: 1.0, extent: [[0.0, 60.0], [0.0, 60.0]], n: 300, seed: 2 },
        Case { hyper: h(5.0, 8.0, 4.0), noise: 2.0, extent: [[10.0, 50.0], [-5.0, 25.0]], n: 200, seed: 3 },
        Case { hyper: h(20.0, 48.0, 0.0), noise: 1.0, extent: [[0.0, 48.0], [0.0, 48.0]], n: 100, seed: 4 },
        Case { hyper: h(15.0, 30.0, 0.0), noise: 3.0, extent: [[0.0, 60.0], [0.0, 40.0]], n: 40, seed: 5 },
    ]
}

#[test]
fn agrees_with_the_exact_gp() {
    for c in cases() {
        let (dm, ds, m) = errors(&c);
        eprintln!(
            "ℓ = {}, extent {:?}: M = {m}, mean err {dm:.2e} σ_f, std err {ds:.2e} σ_f",
            c.hyper.length_scale_m, c.extent
        );
        assert!(dm < 1e-4 && ds < 1e-4, "mean {dm:e}, std {ds:e} (× σ_f)");
    }
}

#[test]
fn the_lattice_path_equals_the_point_path() {
    for c in cases() {
        let (pts, vals) = data(&c);
        let mut rr = ReducedRankGp::new(c.hyper, c.noise, Basis::for_kernel(&c.hyper, c.extent)).unwrap();
        rr.add(&pts, &vals).unwrap();
        let [[x0, x1], [y0, y1]] = c.extent;
        let xs: Vec<f64> = (0..37).map(|i| x0 + (x1 - x0) * (f64::from(i) + 0.5) / 37.0).collect();
        let ys: Vec<f64> = (0..21).map(|i| y0 + (y1 - y0) * (f64::from(i) + 0.5) / 21.0).collect();
        let (mean, var) = rr.predict_lattice(&xs, &ys, true).unwrap();
        let var = var.unwrap();
        assert_eq!(mean.dim(), (21, 37));
        let q: Vec<Point> = ys.iter().flat_map(|&y| xs.iter().map(move |&x| Point::new(x, y))).collect();
        let p = rr.predict(&q).unwrap();
        for (i, (m, v)) in p.mean.iter().zip(&p.variance).enumerate() {
            let (y, x) = (i / 37, i % 37);
            assert!((mean[(y, x)] - m).abs() <= 1e-9 * m.abs().max(1.0), "mean at ({x}, {y})");
            assert!(
                (var[(y, x)] - v).abs() <= 1e-9 * c.hyper.signal_std.powi(2),
                "variance at ({x}, {y}): {} vs {v}",
                var[(y, x)]
            );
        }
        let (mean_only, none) = rr.predict_lattice(&xs, &ys, false).unwrap();
        assert!(none.is_none());
        assert_eq!(mean_only, mean);
    }
}

#[test]
fn batches_add_up_and_the_likelihood_is_the_exact_ones() {
    let c = &cases()[1];
    let (pts, vals) = data(c);
    let basis = Basis::for_kernel(&c.hyper, c.extent);
    let mut whole = ReducedRankGp::new(c.hyper, c.noise, basis).unwrap();
    whole.add(&pts, &vals).unwrap();
    let mut parts = ReducedRankGp::new(c.hyper, c.noise, basis).unwrap();
    for (p, v) in pts.chunks(37).zip(vals.chunks(37)) {
        parts.add(p, v).unwrap();
    }
    parts.add(&[], &[]).unwrap();
    assert_eq!(parts.len(), pts.len());
    let q = queries(c, 9);
    let (a, b) = (whole.predict(&q).unwrap(), parts.predict(&q).unwrap());
    for (x, y) in a.mean.iter().zip(&b.mean).chain(a.variance.iter().zip(&b.variance)) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0));
    }
    let mut exact = Gp::new(c.hyper, c.noise).unwrap();
    exact.add(&pts, &vals).unwrap();
    let (l1, l2) = (exact.log_marginal_likelihood(), whole.log_marginal_likelihood());
    assert!((l1 - l2).abs() <= 1e-4 * l1.abs(), "{l1} vs {l2}");
}

#[test]
fn refusals_change_nothing() {
    let c = &cases()[0];
    let mut rr = ReducedRankGp::new(c.hyper, c.noise, Basis::for_kernel(&c.hyper, c.extent)).unwrap();
    rr.add(&[Point::new(1.0, 1.0)], &[55.0]).unwrap();
    let before = rr.predict(&queries(c, 5)).unwrap();
    assert!(rr.add(&[Point::new(31.0, 1.0)], &[55.0]).is_err(), "outside the extent");
    assert!(rr.add(&[Point::new(1.0, f64::NAN)], &[55.0]).is_err());
    assert!(rr.add(&[Point::new(1.0, 1.0)], &[f64::INFINITY]).is_err());
    assert!(rr.add(&[Point::new(1.0, 1.0)], &[1.0, 2.0]).is_err());
    assert_eq!(rr.len(), 1);
    assert_eq!(rr.predict(&queries(c, 5)).unwrap(), before);
    assert!(rr.predict(&[Point::new(-0.1, 0.0)]).is_err());
    let tiny = Hyperparameters { length_scale_m: 0.01, ..c.hyper };
    let err = ReducedRankGp::new(tiny, 1.0, Basis::for_kernel(&tiny, [[0.0, 100.0], [0.0, 100.0]])).unwrap_err();
    assert!(err.to_string().contains("exact GP"), "{err}");
    let bad = Basis { margin_m: 0.0, ..Basis::for_kernel(&c.hyper, c.extent) };
    assert!(ReducedRankGp::new(c.hyper, 1.0, bad).is_err());
}

#[test]
fn the_lattice_is_bit_identical_at_any_thread_count() {
    let c = &cases()[2];
    let (pts, vals) = data(c);
    let mut rr = ReducedRankGp::new(c.hyper, c.noise, Basis::for_kernel(&c.hyper, c.extent)).unwrap();
    rr.add(&pts, &vals).unwrap();
    let xs: Vec<f64> = (0..70).map(|i| 10.0 + 40.0 * (f64::from(i) + 0.5) / 70.0).collect();
    let ys: Vec<f64> = (0..30).map(|i| -5.0 + (f64::from(i) + 0.5)).collect();
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| rr.predict_lattice(&xs, &ys, true).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.0.mapv(f64::to_bits), b.0.mapv(f64::to_bits));
    assert_eq!(a.1.unwrap().mapv(f64::to_bits), b.1.unwrap().mapv(f64::to_bits));
}
