//! The GP against independent truths: a naive dense Cholesky written here (not faer's), the
//! closed-form log marginal likelihood, and algebraic properties.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]

use approx::relative_eq;
use std::collections::BTreeMap;

use proptest::prelude::*;
use terrawatt_gp::{ClassBlockGp, Gp, GpError, Hyperparameters, LatticeForm, Point};

/// Naive Cholesky, row by row (the textbook algorithm), of a dense symmetric matrix.
fn naive_cholesky(a: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                l[i][j] = (a[i][i] - s).sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    l
}

/// Solves `L Lᵀ x = b` by forward and back substitution.
fn naive_solve(l: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = l.len();
    let mut z = vec![0.0; n];
    for i in 0..n {
        z[i] = (b[i] - (0..i).map(|k| l[i][k] * z[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (z[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    x
}

/// The explicit block kernel: zero across classes.
fn block_kernel(
    h: &BTreeMap<u32, Hyperparameters>,
    default: Hyperparameters,
    p: Point,
    cp: u32,
    q: Point,
    cq: u32,
) -> f64 {
    if cp != cq {
        return 0.0;
    }
    let hh = h.get(&cp).copied().unwrap_or(default);
    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    hh.offset_std.powi(2) + hh.signal_std.powi(2) * (-d2 / (2.0 * hh.length_scale_m.powi(2))).exp()
}

/// Dense posterior over all classes at once with the explicit block kernel.
#[allow(clippy::too_many_arguments)]
fn dense_posterior(
    h: &BTreeMap<u32, Hyperparameters>,
    default: Hyperparameters,
    noise: f64,
    pts: &[Point],
    labels: &[u32],
    ys: &[f64],
    queries: &[Point],
    qlabels: &[u32],
) -> (Vec<f64>, Vec<f64>) {
    let n = pts.len();
    let mu = |c: u32| h.get(&c).copied().unwrap_or(default).mean;
    let k: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    block_kernel(h, default, pts[i], labels[i], pts[j], labels[j])
                        + if i == j { noise * noise } else { 0.0 }
                })
                .collect()
        })
        .collect();
    let l = naive_cholesky(&k);
    let r: Vec<f64> = (0..n).map(|i| ys[i] - mu(labels[i])).collect();
    let alpha = naive_solve(&l, &r);
    let mut means = Vec::new();
    let mut vars = Vec::new();
    for (q, &cq) in queries.iter().zip(qlabels) {
        let kq: Vec<f64> = (0..n).map(|i| block_kernel(h, default, *q, cq, pts[i], labels[i])).collect();
        means.push(mu(cq) + kq.iter().zip(&alpha).map(|(a, b)| a * b).sum::<f64>());
        let v = naive_solve(&l, &kq);
        vars.push(block_kernel(h, default, *q, cq, *q, cq) - kq.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>());
    }
    (means, vars)
}

fn hyper() -> impl Strategy<Value = Hyperparameters> {
    (20.0f64..80.0, 0.5f64..10.0, 0.5f64..8.0, prop_oneof![Just(0.0), 0.1f64..5.0]).prop_map(
        |(mean, signal_std, length_scale_m, offset_std)| Hyperparameters {
            mean,
            signal_std,
            length_scale_m,
            offset_std,
        },
    )
}

/// Measurements on integer cell centres (duplicates allowed), labels 0..3, values 10..120.
fn data(max: usize) -> impl Strategy<Value = Vec<(Point, u32, f64)>> {
    proptest::collection::vec(((0u32..12, 0u32..12), 0u32..3, 10.0f64..120.0), 1..max).prop_map(|v| {
        v.into_iter().map(|((x, y), c, e)| (Point::new(f64::from(x) + 0.5, f64::from(y) + 0.5), c, e)).collect()
    })
}

/// The lattice mean and the per-point posterior mean at every cell centre of a `w × h` map of
/// 1 m cells, row-major.
fn lattice_and_dense_means(model: &ClassBlockGp, w: usize, h: usize, labels: &[u32]) -> Vec<(f64, f64)> {
    #[allow(clippy::cast_precision_loss, reason = "small maps")]
    let centre = |i: usize| i as f64 + 0.5;
    let xs: Vec<f64> = (0..w).map(centre).collect();
    let yl: Vec<f64> = (0..h).map(centre).collect();
    let lat = model.predict_mean_lattice(&xs, &yl, labels).unwrap();
    let q: Vec<Point> = (0..w * h).map(|i| Point::new(xs[i % w], yl[i / w])).collect();
    let dense = model.predict(&q, labels).unwrap();
    lat.iter().copied().zip(dense.mean).collect()
}

/// A `w × h` map of class labels, row-major: class 0, with the rectangles `(x, y, width,
/// height, class)` painted over it in order (clipped to the map).
fn rect_labels(w: usize, h: usize, rects: &[(usize, usize, usize, usize, u32)]) -> Vec<u32> {
    let mut labels = vec![0u32; w * h];
    for &(x0, y0, rw, rh, c) in rects {
        for y in y0..(y0 + rh).min(h) {
            for x in x0..(x0 + rw).min(w) {
                labels[y * w + x] = c;
            }
        }
    }
    labels
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn block_gp_equals_dense_block_kernel(
        default in hyper(),
        h1 in hyper(),
        noise in 0.3f64..5.0,
        batches in proptest::collection::vec(data(12), 1..4),
        queries in proptest::collection::vec(((0.0f64..12.0, 0.0f64..12.0), 0u32..4), 1..20),
    ) {
        let overrides: BTreeMap<u32, Hyperparameters> = [(1u32, h1)].into_iter().collect();
        let mut model = ClassBlockGp::new(default, overrides.clone(), noise).unwrap();
        let mut all = Vec::new();
        for b in &batches {
            let pts: Vec<Point> = b.iter().map(|m| m.0).collect();
            let labels: Vec<u32> = b.iter().map(|m| m.1).collect();
            let ys: Vec<f64> = b.iter().map(|m| m.2).collect();
            model.add(&pts, &labels, &ys).unwrap();
            all.extend(b.iter().copied());
        }
        let pts: Vec<Point> = all.iter().map(|m| m.0).collect();
        let labels: Vec<u32> = all.iter().map(|m| m.1).collect();
        let ys: Vec<f64> = all.iter().map(|m| m.2).collect();
        let qs: Vec<Point> = queries.iter().map(|q| Point::new(q.0.0, q.0.1)).collect();
        let ql: Vec<u32> = queries.iter().map(|q| q.1).collect();
        let got = model.predict(&qs, &ql).unwrap();
        let (mean, var) = dense_posterior(&overrides, default, noise, &pts, &labels, &ys, &qs, &ql);
        for i in 0..qs.len() {
            prop_assert!(relative_eq!(got.mean[i], mean[i], epsilon = 1e-9, max_relative = 1e-9), "mean {i}: {} vs {}", got.mean[i], mean[i]);
            // The variance is a difference of O(prior) terms: compare on the prior's scale.
            let scale = model.hyperparameters(ql[i]).prior_variance();
            prop_assert!((got.variance[i] - var[i].max(0.0)).abs() <= 1e-9 * (1.0 + scale), "var {i}: {} vs {}", got.variance[i], var[i]);
            prop_assert!(got.variance[i] >= 0.0 && got.variance[i] <= scale * (1.0 + 1e-12));
        }
        // The lattice mean is the same posterior mean, reordered.
        let (xs, ys_l): (Vec<f64>, Vec<f64>) = ((0..12).map(|x| f64::from(x) + 0.5).collect(), (0..9).map(|y| f64::from(y) * 1.3).collect());
        let lattice_labels: Vec<u32> = (0..xs.len() * ys_l.len()).map(|i| u32::try_from(i % 4).unwrap()).collect();
        let lat = model.predict_mean_lattice(&xs, &ys_l, &lattice_labels).unwrap();
        prop_assert_eq!(lat.dim(), (ys_l.len(), xs.len()));
        let lq: Vec<Point> = (0..lat.len()).map(|i| Point::new(xs[i % xs.len()], ys_l[i / xs.len()])).collect();
        let dense = model.predict(&lq, &lattice_labels).unwrap();
        for (i, (a, b)) in lat.iter().zip(&dense.mean).enumerate() {
            prop_assert!(relative_eq!(*a, *b, epsilon = 1e-9, max_relative = 1e-9), "lattice {i}: {a} vs {b}");
        }
    }

    /// The class-block lattice mean computes each class only on the column ranges its cells
    /// cover per block of 32 rows: on maps of rectangles (several row blocks, classes far apart
    /// in a row, classes with no data) it must still be the dense posterior mean at every cell.
    #[test]
    fn block_lattice_mean_on_regions_equals_the_dense_mean(
        default in hyper(),
        h1 in hyper(),
        noise in 0.3f64..5.0,
        measurements in proptest::collection::vec(((0u32..90, 0u32..70), 10.0f64..120.0), 1..30),
        rects in proptest::collection::vec((0usize..90, 0usize..70, 1usize..60, 1usize..40, 0u32..5), 1..8),
    ) {
        let (w, h) = (90usize, 70usize);
        let labels = rect_labels(w, h, &rects);
        let overrides: BTreeMap<u32, Hyperparameters> = [(1u32, h1)].into_iter().collect();
        let mut model = ClassBlockGp::new(default, overrides, noise).unwrap();
        let cell = |x: u32, y: u32| labels[y as usize * w + x as usize];
        // Only classes 0–2 get data; 3 and 4 stay at their prior.
        let kept: Vec<&((u32, u32), f64)> = measurements.iter().filter(|m| cell(m.0.0, m.0.1) < 3).collect();
        let pts: Vec<Point> = kept.iter().map(|m| Point::new(f64::from(m.0.0) + 0.5, f64::from(m.0.1) + 0.5)).collect();
        let pl: Vec<u32> = kept.iter().map(|m| cell(m.0.0, m.0.1)).collect();
        let ys: Vec<f64> = kept.iter().map(|m| m.1).collect();
        model.add(&pts, &pl, &ys).unwrap();
        for (i, (a, b)) in lattice_and_dense_means(&model, w, h, &labels).into_iter().enumerate() {
            prop_assert!(a.is_finite() && relative_eq!(a, b, epsilon = 1e-9, max_relative = 1e-9), "cell ({}, {}) of class {}: {a} vs {b}", i % w, i / w, labels[i]);
        }
        // With the labels' spans made once: the same values bit for bit, for every subset of
        // the labels asked for (here the odd ones, and every one); and the runs are exactly
        // each label's cells.
        let (xs, ys_l): (Vec<f64>, Vec<f64>) = ((0..w).map(|x| x as f64 + 0.5).collect(), (0..h).map(|y| y as f64 + 0.5).collect());
        let spans = terrawatt_gp::LatticeSpans::new(w, labels.clone());
        for which in [|l: u32| l % 2 == 1, |_: u32| true] {
            let (mut plain, mut cached) = (vec![-1.0; w * h], vec![-1.0; w * h]);
            model.predict_mean_lattice_into(&xs, &ys_l, &labels, which, &mut plain).unwrap();
            model.predict_mean_lattice_spans_into(&xs, &ys_l, &spans, which, &mut cached).unwrap();
            prop_assert!(plain.iter().zip(&cached).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        for l in 0..6u32 {
            let mut cells: Vec<usize> = spans.runs(l).iter().flat_map(|&(y, a, b)| (a..b).map(move |x| y * w + x)).collect();
            cells.sort_unstable();
            let want: Vec<usize> = (0..w * h).filter(|&i| labels[i] == l).collect();
            prop_assert_eq!(cells, want);
        }
        prop_assert!(model.predict_mean_lattice_spans_into(&xs[1..], &ys_l, &spans, |_| true, &mut vec![0.0; (w - 1) * h]).is_err());
    }

    #[test]
    fn incremental_factor_equals_fresh_factorisation(
        h in hyper(),
        noise in 0.3f64..5.0,
        batches in proptest::collection::vec(data(10), 2..6),
    ) {
        let mut gp = Gp::new(h, noise).unwrap();
        for b in &batches {
            let pts: Vec<Point> = b.iter().map(|m| m.0).collect();
            let ys: Vec<f64> = b.iter().map(|m| m.2).collect();
            gp.add(&pts, &ys).unwrap();
        }
        prop_assume!(gp.jitter_added() == 0.0);
        let k = gp.covariance();
        let dense: Vec<Vec<f64>> = (0..gp.len()).map(|i| (0..gp.len()).map(|j| k[[i, j]]).collect()).collect();
        let fresh = naive_cholesky(&dense);
        let l = gp.factor();
        for i in 0..gp.len() {
            for j in 0..gp.len() {
                let want = if j <= i { fresh[i][j] } else { 0.0 };
                prop_assert!((l[[i, j]] - want).abs() <= 1e-9 * (1.0 + fresh[i][i].abs()), "L[{i},{j}] {} vs {want}", l[[i, j]]);
            }
        }
        // α solves the system.
        let r: Vec<f64> = gp.values().iter().map(|y| y - h.mean).collect();
        let alpha = naive_solve(&fresh, &r);
        for (a, b) in gp.alpha().iter().zip(&alpha) {
            prop_assert!(relative_eq!(*a, *b, epsilon = 1e-8, max_relative = 1e-8), "{a} vs {b}");
        }
        // The log marginal likelihood in closed form.
        let n = gp.len() as f64;
        let fit: f64 = r.iter().zip(&alpha).map(|(a, b)| a * b).sum();
        let logdet: f64 = (0..gp.len()).map(|i| 2.0 * fresh[i][i].ln()).sum();
        let lml = -0.5 * fit - 0.5 * logdet - 0.5 * n * (2.0 * std::f64::consts::PI).ln();
        prop_assert!(relative_eq!(gp.log_marginal_likelihood(), lml, epsilon = 1e-9, max_relative = 1e-9), "{} vs {lml}", gp.log_marginal_likelihood());
    }

    #[test]
    fn distance_only_gp_equals_dense_formula(h in hyper(), noise in 0.3f64..5.0, d in data(25)) {
        let pts: Vec<Point> = d.iter().map(|m| m.0).collect();
        let ys: Vec<f64> = d.iter().map(|m| m.2).collect();
        let mut gp = Gp::new(h, noise).unwrap();
        gp.add(&pts, &ys).unwrap();
        let qs: Vec<Point> = (0..15).map(|i| Point::new(f64::from(i) * 0.8, 11.0 - f64::from(i) * 0.7)).collect();
        let labels = vec![0u32; pts.len()];
        let ql = vec![0u32; qs.len()];
        let (mean, var) = dense_posterior(&BTreeMap::new(), h, noise, &pts, &labels, &ys, &qs, &ql);
        let got = gp.predict(&qs);
        for i in 0..qs.len() {
            prop_assert!(relative_eq!(got.mean[i], mean[i], epsilon = 1e-9, max_relative = 1e-9));
            prop_assert!((got.variance[i] - var[i].max(0.0)).abs() <= 1e-9 * (1.0 + h.prior_variance()));
        }
    }
}

fn sample_model(n: usize) -> (ClassBlockGp, Vec<Point>, Vec<u32>) {
    let default = Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 1.0 };
    let mut model = ClassBlockGp::new(default, BTreeMap::new(), 1.0).unwrap();
    let pts: Vec<Point> = (0..n).map(|i| Point::new((i * 7 % 40) as f64 + 0.5, (i * 13 % 40) as f64 + 0.5)).collect();
    let labels: Vec<u32> = (0..n).map(|i| u32::try_from(i % 5).unwrap()).collect();
    let ys: Vec<f64> = (0..n).map(|i| 40.0 + (i % 17) as f64).collect();
    model.add(&pts, &labels, &ys).unwrap();
    let qs: Vec<Point> = (0..1600).map(|i| Point::new((i % 40) as f64 + 0.5, (i / 40) as f64 + 0.5)).collect();
    let ql: Vec<u32> = (0..1600).map(|i| u32::try_from(i % 6).unwrap()).collect();
    (model, qs, ql)
}

#[test]
fn bit_identical_at_any_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (model, qs, ql) = sample_model(600);
            let p = model.predict(&qs, &ql).unwrap();
            let xs: Vec<f64> = (0..40).map(|x| f64::from(x) + 0.5).collect();
            let lat = model.predict_mean_lattice(&xs, &xs, &ql).unwrap();
            // The lattice mean's low-rank form too (a long length scale: rank about 6 here).
            let long = Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 40.0, offset_std: 1.0 };
            let mut low = ClassBlockGp::new(long, BTreeMap::new(), 1.0).unwrap();
            low.set_lattice_form(LatticeForm::LowRank);
            for (i, p) in qs.chunks(80).enumerate() {
                let labels: Vec<u32> = (0..p.len()).map(|k| u32::try_from((i + k) % 3).unwrap()).collect();
                low.add(p, &labels, &vec![45.0 + f64::from(u32::try_from(i).unwrap()); p.len()]).unwrap();
            }
            let low_lat = low.predict_mean_lattice(&xs, &xs, &ql).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&p.mean), bits(&p.variance), bits(lat.as_slice().unwrap()), bits(low_lat.as_slice().unwrap()))
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
}

#[test]
fn mean_moves_toward_a_measurement_as_noise_shrinks() {
    let h = Hyperparameters { mean: 50.0, signal_std: 10.0, length_scale_m: 2.0, offset_std: 0.0 };
    let mut last_gap = f64::INFINITY;
    for noise in [10.0, 3.0, 1.0, 0.3, 0.1, 0.01] {
        let mut gp = Gp::new(h, noise).unwrap();
        gp.add(&[Point::new(1.5, 1.5)], &[80.0]).unwrap();
        let m = gp.predict(&[Point::new(1.5, 1.5)]).mean[0];
        let gap = (80.0 - m).abs();
        assert!(gap < last_gap, "noise {noise}: gap {gap} did not shrink from {last_gap}");
        last_gap = gap;
    }
    assert!(last_gap < 0.01);
}

#[test]
fn a_class_without_data_keeps_its_prior() {
    let h = Hyperparameters { mean: 35.0, signal_std: 4.0, length_scale_m: 5.0, offset_std: 2.0 };
    let mut model = ClassBlockGp::new(h, BTreeMap::new(), 1.0).unwrap();
    model.add(&[Point::new(0.5, 0.5)], &[0], &[90.0]).unwrap();
    let p = model.predict(&[Point::new(0.5, 0.5)], &[7]).unwrap();
    assert!(relative_eq!(p.mean[0], 35.0, epsilon = 1e-15, max_relative = 1e-15));
    assert!(relative_eq!(p.variance[0], 16.0 + 4.0, epsilon = 1e-15, max_relative = 1e-15));
    // ... while the measured class moved, also far away thanks to the offset term.
    let far = model.predict(&[Point::new(40.5, 40.5)], &[0]).unwrap();
    assert!(far.mean[0] > 35.0 + 1.0, "{}", far.mean[0]);
}

#[test]
fn duplicates_and_near_singular_kernels_do_not_fail() {
    // Long length scale on adjacent cells with a tiny noise: K is numerically singular.
    let h = Hyperparameters { mean: 50.0, signal_std: 20.0, length_scale_m: 1e4, offset_std: 0.0 };
    let mut gp = Gp::new(h, 1e-9).unwrap();
    let pts: Vec<Point> = (0..40).map(|i| Point::new(f64::from(i % 8) + 0.5, f64::from(i / 8) + 0.5)).collect();
    let ys: Vec<f64> = (0..40).map(|i| 50.0 + f64::from(i % 3)).collect();
    gp.add(&pts, &ys).unwrap();
    gp.add(&pts[..5], &ys[..5]).unwrap(); // exact duplicates
    assert!(gp.jitter_added() > 0.0, "this case needs jitter");
    let p = gp.predict(&[Point::new(3.0, 3.0), Point::new(100.0, 100.0)]);
    assert!(p.mean.iter().chain(&p.variance).all(|v| v.is_finite()));
    assert!(p.variance.iter().all(|&v| (0.0..=400.0 * (1.0 + 1e-12)).contains(&v)));
}

#[test]
fn bad_input_is_a_typed_error() {
    let h = Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 2.0, offset_std: 0.0 };
    assert!(Gp::new(Hyperparameters { length_scale_m: 0.0, ..h }, 1.0).is_err());
    assert!(Gp::new(Hyperparameters { length_scale_m: -1.0, ..h }, 1.0).is_err());
    assert!(Gp::new(Hyperparameters { signal_std: f64::NAN, ..h }, 1.0).is_err());
    assert!(Gp::new(h, 0.0).is_err());
    assert!(Gp::new(h, -1.0).is_err());
    let mut gp = Gp::new(h, 1.0).unwrap();
    assert!(gp.add(&[Point::new(0.0, 0.0)], &[1.0, 2.0]).is_err());
    assert!(gp.add(&[Point::new(0.0, f64::NAN)], &[1.0]).is_err());
    assert!(gp.add(&[Point::new(0.0, 0.0)], &[f64::INFINITY]).is_err());
    assert!(gp.is_empty(), "a rejected batch changes nothing");
}

proptest! {
    // Each case appends hundreds of measurements and compares every cell with the per-point
    // mean: fewer cases.
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// With long length scales and many measurements the lattice mean takes its low-rank form
    /// (pivoted Cholesky factors of each axis' kernel): still the dense posterior mean at every
    /// cell, within 1e-9 · σ_f (measured: a few 1e-12 J/m, as close as the dense product is).
    #[test]
    fn low_rank_lattice_mean_on_regions_equals_the_dense_mean(
        signal_std in 1.0f64..30.0,
        length_scale_m in 15.0f64..300.0,
        offset_std in prop_oneof![Just(0.0), 0.1f64..5.0],
        noise in 0.3f64..5.0,
        measurements in proptest::collection::vec(((0u32..70, 0u32..50), 10.0f64..120.0), 150..300),
        rects in proptest::collection::vec((0usize..70, 0usize..50, 1usize..50, 1usize..40, 0u32..3), 1..6),
    ) {
        let (w, h) = (70usize, 50usize);
        let labels = rect_labels(w, h, &rects);
        let default = Hyperparameters { mean: 50.0, signal_std, length_scale_m, offset_std };
        let mut model = ClassBlockGp::new(default, BTreeMap::new(), noise).unwrap();
        // At every size (the default keeps the dense product below 2^24 multiply-adds).
        model.set_lattice_form(LatticeForm::LowRank);
        let cell = |x: u32, y: u32| labels[y as usize * w + x as usize];
        let pts: Vec<Point> = measurements.iter().map(|m| Point::new(f64::from(m.0.0) + 0.5, f64::from(m.0.1) + 0.5)).collect();
        let pl: Vec<u32> = measurements.iter().map(|m| cell(m.0.0, m.0.1)).collect();
        let ys: Vec<f64> = measurements.iter().map(|m| m.1).collect();
        for ((p, l), v) in pts.chunks(10).zip(pl.chunks(10)).zip(ys.chunks(10)) {
            model.add(p, l, v).unwrap();
        }
        for (i, (a, b)) in lattice_and_dense_means(&model, w, h, &labels).into_iter().enumerate() {
            prop_assert!((a - b).abs() <= 1e-9 * signal_std, "cell ({}, {}) of class {}: {a} vs {b}", i % w, i / w, labels[i]);
        }
    }
}

/// A class-block batch in which one class's part fails changes no class: the classes before it
/// are not updated, and a class new to the model is not created.
#[test]
fn a_batch_failing_in_one_class_changes_no_class() {
    let h = Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 2.0, offset_std: 0.0 };
    let mut model = ClassBlockGp::new(h, BTreeMap::new(), 1.0).unwrap();
    let p = Point::new;
    model.add(&[p(0.5, 0.5), p(3.5, 1.5), p(1.5, 4.5)], &[0, 1, 0], &[48.0, 61.0, 52.0]).unwrap();
    let queries = [p(1.0, 1.0), p(3.0, 2.0), p(6.0, 6.0)];
    let before = model.predict(&queries, &[0, 1, 2]).unwrap();
    // Classes 0 and 2 are fine, class 1's value is not finite.
    let e = model.add(&[p(2.5, 0.5), p(4.5, 1.5), p(6.5, 6.5)], &[0, 1, 2], &[47.0, f64::NAN, 40.0]).unwrap_err();
    assert!(matches!(e, GpError::NonFinite { .. }), "{e:?}");
    assert_eq!(model.len(), 3);
    assert_eq!(model.class(0).unwrap().len(), 2);
    assert!(model.class(2).is_none(), "no class created by a failed batch");
    let after = model.predict(&queries, &[0, 1, 2]).unwrap();
    assert_eq!(before, after);
    // The same batch without the bad value goes in whole.
    model.add(&[p(2.5, 0.5), p(4.5, 1.5), p(6.5, 6.5)], &[0, 1, 2], &[47.0, 60.0, 40.0]).unwrap();
    assert_eq!((model.len(), model.class(2).map(Gp::len)), (6, Some(1)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A weighted sum's posterior (a path's energy) against the dense posterior covariance of
    /// the explicit block kernel: `Σᵢⱼ wᵢ wⱼ Σ(qᵢ, qⱼ)`, exactly and through the lattice tables.
    #[test]
    fn linear_functional_equals_the_dense_covariance(
        default in hyper(),
        h1 in hyper(),
        noise in 0.3f64..5.0,
        measured in data(14),
        path in proptest::collection::vec(((0u32..12, 0u32..12), 0u32..4, 0.1f64..1.5), 1..25),
    ) {
        let overrides: BTreeMap<u32, Hyperparameters> = [(1u32, h1)].into_iter().collect();
        let mut model = ClassBlockGp::new(default, overrides.clone(), noise).unwrap();
        let pts: Vec<Point> = measured.iter().map(|m| m.0).collect();
        let labels: Vec<u32> = measured.iter().map(|m| m.1).collect();
        let ys: Vec<f64> = measured.iter().map(|m| m.2).collect();
        model.add(&pts, &labels, &ys).unwrap();
        let q: Vec<Point> = path.iter().map(|((x, y), _, _)| Point::new(f64::from(*x) + 0.5, f64::from(*y) + 0.5)).collect();
        let ql: Vec<u32> = path.iter().map(|p| p.1).collect();
        let w: Vec<f64> = path.iter().map(|p| p.2).collect();
        // Dense: posterior means and the full posterior covariance between the queries.
        let n = pts.len();
        let kmat: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| block_kernel(&overrides, default, pts[i], labels[i], pts[j], labels[j]) + if i == j { noise * noise } else { 0.0 }).collect())
            .collect();
        let l = naive_cholesky(&kmat);
        let (means, _) = dense_posterior(&overrides, default, noise, &pts, &labels, &ys, &q, &ql);
        let kq: Vec<Vec<f64>> = q.iter().zip(&ql).map(|(a, &ca)| (0..n).map(|i| block_kernel(&overrides, default, *a, ca, pts[i], labels[i])).collect()).collect();
        let solved: Vec<Vec<f64>> = kq.iter().map(|k| naive_solve(&l, k)).collect();
        let mut var = 0.0;
        for i in 0..q.len() {
            for j in 0..q.len() {
                let prior = block_kernel(&overrides, default, q[i], ql[i], q[j], ql[j]);
                let explained: f64 = kq[i].iter().zip(&solved[j]).map(|(a, b)| a * b).sum();
                var += w[i] * w[j] * (prior - explained);
            }
        }
        let mean: f64 = means.iter().zip(&w).map(|(m, wi)| m * wi).sum();
        for lattice in [None, Some(1.0)] {
            let (m, v) = model.linear_functional(&q, &ql, &w, lattice).unwrap();
            prop_assert!(relative_eq!(m, mean, epsilon = 1e-9, max_relative = 1e-9), "{lattice:?}: mean {m} vs {mean}");
            prop_assert!((v - var.max(0.0)).abs() <= 1e-7 * (1.0 + var.abs()), "{lattice:?}: variance {v} vs {var}");
        }
        // Off the lattice is an error, not a wrong number.
        prop_assert!(model.linear_functional(&[Point::new(0.3, 0.5)], &[0], &[1.0], Some(1.0)).is_err());
    }
}
