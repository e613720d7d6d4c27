//! One Gaussian process with an incrementally extended Cholesky factor.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

use faer::{Accum, Mat};
use ndarray::Array2;
use rayon::prelude::*;

use crate::kernel::exp_neg;
use crate::pivoted::AxisFactor;
use crate::upper_state::{cholesky, mat_mul, solve_lower, solve_upper};
use crate::{GpError, Hyperparameters, Point};

/// Queries per block in [`Gp::predict`]: fixed, so the arithmetic (and therefore every bit of the
/// result) does not depend on the number of threads.
const QUERY_BLOCK: usize = 256;
/// Lattice rows per block in [`Gp::predict_mean_lattice`], for the same reason.
pub(crate) const LATTICE_BLOCK: usize = 32;
/// The most kernel factors (`(columns + rows) × measurements`, 8 bytes each: 32 MB) a GP keeps
/// for the lattice it was last asked about; above it they are computed at every call.
const LATTICE_FACTORS_MAX: usize = 1 << 22;

/// Posterior mean and latent variance (without the measurement noise) at query points.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    /// Posterior mean, J/m.
    pub mean: Vec<f64>,
    /// Posterior variance of the latent function, (J/m)², clamped at 0 against rounding.
    pub variance: Vec<f64>,
}

/// A GP with one squared-exponential kernel (plus constant offset) and one prior mean.
///
/// Holds the measurements, the lower Cholesky factor `L` of `K + σ_ε² I` and
/// `α = (K + σ_ε² I)⁻¹ (y − μ)`. [`Gp::add`] extends `L` by a bordered append. The factor's
/// storage grows by 25% (at least 256 rows) when full, so an append copies the factor only once
/// every `n/4` measurements: amortised O(n) per measurement, on top of the O(n²·m) append.
#[derive(Debug)]
pub struct Gp {
    hyper: Hyperparameters,
    noise_std: f64,
    points: Vec<Point>,
    values: Vec<f64>,
    factor: Mat<f64>,
    /// Rows and columns reserved for the factor (grown geometrically, so that appending does
    /// not copy the factor every batch).
    capacity: usize,
    /// `w = L⁻¹ (y − μ)`, extended by each append (the new rows of `L` only).
    whitened: Vec<f64>,
    alpha: Vec<f64>,
    jitter_added: f64,
    /// The kernel's factors on the last lattice asked about (see [`LatticeFactors`]).
    lattice: Mutex<Option<Arc<LatticeFactors>>>,
    /// The kernel's low-rank factors along the axes of the last lattice asked about (they
    /// depend on the length scale and the lattice only, so copies share them).
    axes: Mutex<Option<Arc<LatticeAxes>>>,
    form: LatticeForm,
}

/// How the lattice mean ([`Gp::predict_mean_lattice`]) is computed. Both forms are exact up to
/// rounding: the low-rank one is used only where a bound on its error, checked at every call,
/// is no larger than the bound on the dense product's own rounding (measured, both are within
/// `4·10⁻¹²` J/m of the per-point formula on the tests' maps), but they round differently.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LatticeForm {
    /// The low-rank form (pivoted Cholesky factors of each axis' kernel) where it applies and
    /// the dense product would take at least 2²⁴ multiply-adds; the dense product otherwise.
    #[default]
    Auto,
    /// Always the dense product: bit for bit the results from before the low-rank form.
    Dense,
    /// The low-rank form wherever it applies, whatever the size (tests and comparisons).
    LowRank,
}

impl Gp {
    /// A GP with no measurements. `noise_std` must be finite and `> 0`.
    pub fn new(hyper: Hyperparameters, noise_std: f64) -> Result<Self, GpError> {
        hyper.validate()?;
        if !(noise_std.is_finite() && noise_std > 0.0 && noise_std <= crate::MAX_STD) {
            return Err(GpError::BadHyperparameter { field: "noise_std", what: "in (0, 1e12]", value: noise_std });
        }
        Ok(Self {
            hyper,
            noise_std,
            points: Vec::new(),
            values: Vec::new(),
            factor: Mat::zeros(0, 0),
            capacity: 0,
            whitened: Vec::new(),
            alpha: Vec::new(),
            jitter_added: 0.0,
            lattice: Mutex::new(None),
            axes: Mutex::new(None),
            form: LatticeForm::Auto,
        })
    }

    /// Chooses how the lattice mean is computed ([`LatticeForm`]; [`LatticeForm::Auto`] unless
    /// set).
    pub fn set_lattice_form(&mut self, form: LatticeForm) {
        self.form = form;
    }

    /// How the lattice mean is computed.
    pub fn lattice_form(&self) -> LatticeForm {
        self.form
    }

    /// The hyperparameters.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// The noise standard deviation `σ_ε`.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// Number of measurements.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no measurements (the posterior is the prior).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The measurement positions.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The measured values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// A copy of the lower Cholesky factor `L` of `K + σ_ε² I` (`n × n`; for tests and
    /// diagnostics — the factor itself is kept in faer's storage, which stays private).
    pub fn factor(&self) -> Array2<f64> {
        let l = self.factor.as_ref();
        Array2::from_shape_fn((self.len(), self.len()), |(i, j)| l[(i, j)])
    }

    /// `α = (K + σ_ε² I)⁻¹ (y − μ)`.
    pub fn alpha(&self) -> &[f64] {
        &self.alpha
    }

    /// Total jitter added to the diagonal so far (0 unless a factorisation needed it).
    pub fn jitter_added(&self) -> f64 {
        self.jitter_added
    }

    /// The noisy covariance `K(X, X) + σ_ε² I` of the current measurements (dense; for tests
    /// and diagnostics).
    pub fn covariance(&self) -> Array2<f64> {
        let s2 = self.noise_std * self.noise_std;
        Array2::from_shape_fn((self.len(), self.len()), |(i, j)| {
            self.hyper.kernel(self.points[i], self.points[j]) + if i == j { s2 } else { 0.0 }
        })
    }

    /// Adds a batch of measurements, extending the factor in O(n²·m):
    /// `Z = L⁻¹ K(X, X_new)`, `S = K(X_new, X_new) + σ_ε² I − Zᵀ Z = L₂₂ L₂₂ᵀ`,
    /// `L ← [[L, 0], [Zᵀ, L₂₂]]`; the whitened residual `w = L⁻¹(y − μ)` gains its new rows
    /// `L₂₂⁻¹(r₂ − Zᵀ w)`, and `α = L⁻ᵀ w` takes one backward solve (O(n²)). Two passes over `L`
    /// in all. On error nothing changes.
    pub fn add(&mut self, points: &[Point], values: &[f64]) -> Result<(), GpError> {
        if let Some(update) = self.prepare(points, values)? {
            self.commit(update);
        }
        Ok(())
    }

    /// Everything of [`Self::add`] that can fail, without changing the GP: the new rows of the
    /// factor and of the whitened residual (`None` for an empty batch). [`Self::commit`] then
    /// writes them, which cannot fail; so a model of several GPs can prepare every class's
    /// batch first and change none of them if one fails, without copying a factor.
    pub(crate) fn prepare(&self, points: &[Point], values: &[f64]) -> Result<Option<Update>, GpError> {
        if points.len() != values.len() {
            return Err(GpError::LengthMismatch { what: "points and values", left: points.len(), right: values.len() });
        }
        for (index, (p, &v)) in points.iter().zip(values).enumerate() {
            for (what, value) in [("x_m", p.x), ("y_m", p.y), ("value", v)] {
                if !value.is_finite() {
                    return Err(GpError::NonFinite { index, what, value });
                }
            }
        }
        if points.is_empty() {
            return Ok(None);
        }
        let (n, m) = (self.len(), points.len());
        // The factor is (n + m)² doubles: refuse what no machine holds instead of aborting in
        // the allocator.
        let total = n + m;
        if total > MAX_MEASUREMENTS {
            return Err(GpError::TooLarge { n: total, max: MAX_MEASUREMENTS });
        }
        let h = self.hyper;
        let mut z = Mat::from_fn(n, m, |i, j| h.kernel(self.points[i], points[j]));
        solve_lower(self.factor.as_ref(), z.as_mut());
        let s2 = self.noise_std * self.noise_std;
        let mut s = Mat::from_fn(m, m, |i, j| h.kernel(points[i], points[j]) + if i == j { s2 } else { 0.0 });
        mat_mul(s.as_mut(), Accum::Add, z.transpose(), z.as_ref(), -1.0);
        let (l22, jitter) = jittered_cholesky(s)?;
        // w₂ = L₂₂⁻¹ (r₂ − Zᵀ w₁): only the new rows of L are touched.
        let mu = self.hyper.mean;
        let mut w2 =
            Mat::from_fn(m, 1, |i, _| values[i] - mu - (0..n).map(|k| z[(k, i)] * self.whitened[k]).sum::<f64>());
        solve_lower(l22.as_ref(), w2.as_mut());
        Ok(Some(Update {
            points: points.to_vec(),
            values: values.to_vec(),
            z,
            l22,
            whitened: (0..m).map(|i| w2[(i, 0)]).collect(),
            jitter,
        }))
    }

    /// Writes an update [`Self::prepare`] made on this GP as it is now.
    pub(crate) fn commit(&mut self, update: Update) {
        let Update { points, values, z, l22, whitened, jitter } = update;
        let (n, m) = (self.len(), points.len());
        debug_assert_eq!((z.nrows(), z.ncols()), (n, m), "an update made on this GP as it is");
        self.jitter_added += jitter;
        if n + m > self.capacity {
            self.reserve(m);
        }
        self.factor.resize_with(n + m, n + m, |_, _| 0.0);
        for j in 0..n {
            for i in 0..m {
                self.factor[(n + i, j)] = z[(j, i)];
            }
        }
        for j in 0..m {
            for i in j..m {
                self.factor[(n + i, n + j)] = l22[(i, j)];
            }
        }
        self.whitened.extend(whitened);
        self.points.extend(points);
        self.values.extend(values);
        self.update_alpha();
    }

    /// Makes room for `additional` more measurements without reallocating the factor (grows by
    /// at least 25% or 256 rows).
    pub fn reserve(&mut self, additional: usize) {
        let needed = self.len() + additional;
        if needed > self.capacity {
            self.capacity = needed.max(self.capacity + (self.capacity / 4).max(256));
            self.factor.reserve(self.capacity, self.capacity);
        }
    }

    /// `α = L⁻ᵀ w`: one backward solve (one pass over `L`).
    fn update_alpha(&mut self) {
        let mut r = Mat::from_fn(self.len(), 1, |i, _| self.whitened[i]);
        solve_upper(self.factor.transpose(), r.as_mut());
        self.alpha = (0..self.len()).map(|i| r[(i, 0)]).collect();
    }

    /// Posterior mean and latent variance at `queries` (dense: O(n) for the mean and O(n²) for
    /// the variance per query). Blocks of queries run in parallel; results do not depend on the
    /// number of threads.
    pub fn predict(&self, queries: &[Point]) -> Posterior {
        let prior_var = self.hyper.prior_variance();
        if self.is_empty() {
            return Posterior { mean: vec![self.hyper.mean; queries.len()], variance: vec![prior_var; queries.len()] };
        }
        let blocks: Vec<(Vec<f64>, Vec<f64>)> = queries
            .par_chunks(QUERY_BLOCK)
            .map(|block| {
                let h = self.hyper;
                let mut ks = Mat::from_fn(self.len(), block.len(), |i, j| h.kernel(self.points[i], block[j]));
                let mean: Vec<f64> = (0..block.len())
                    .map(|j| h.mean + (0..self.len()).map(|i| ks[(i, j)] * self.alpha[i]).sum::<f64>())
                    .collect();
                solve_lower(self.factor.as_ref(), ks.as_mut());
                let var: Vec<f64> = (0..block.len())
                    .map(|j| (prior_var - ks.col(j).iter().map(|v| v * v).sum::<f64>()).max(0.0))
                    .collect();
                (mean, var)
            })
            .collect();
        let mut out =
            Posterior { mean: Vec::with_capacity(queries.len()), variance: Vec::with_capacity(queries.len()) };
        for (m, v) in blocks {
            out.mean.extend(m);
            out.variance.extend(v);
        }
        out
    }

    /// The posterior of a weighted sum of the latent function, `S = Σⱼ wⱼ f(qⱼ)` — a path's
    /// energy is one, with `qⱼ` its cells and `wⱼ` the metres driven in them. `S` is Gaussian
    /// with mean `Σⱼ wⱼ μ(qⱼ) = μ·Σw + αᵀu` and variance `wᵀK_qq w − ‖L⁻¹u‖²`, `u = K_Xq w`:
    /// the posterior **covariance** between the queries, not the sum of their variances
    /// (neighbouring cells of one class are strongly correlated). O(m² + n·m + n²) for `m`
    /// queries and `n` measurements.
    ///
    /// With `lattice = Some(s)` every point and query must be a cell centre `((i+½)s, (j+½)s)`
    /// (as the map estimator's are); the kernel's separable factors then come from two tables
    /// of `exp(−(k·s)²/2σ²)` instead of `m² + n·m` exponentials. Points off the lattice give
    /// [`GpError::NotOnLattice`].
    pub fn linear_functional(
        &self,
        queries: &[Point],
        weights: &[f64],
        lattice: Option<f64>,
    ) -> Result<(f64, f64), GpError> {
        if queries.len() != weights.len() {
            return Err(GpError::LengthMismatch {
                what: "queries and weights",
                left: queries.len(),
                right: weights.len(),
            });
        }
        for (index, (q, &w)) in queries.iter().zip(weights).enumerate() {
            for (what, value) in [("x_m", q.x), ("y_m", q.y), ("weight", w)] {
                if !value.is_finite() {
                    return Err(GpError::NonFinite { index, what, value });
                }
            }
        }
        let h = self.hyper;
        let (b2, s2, c) = (h.offset_std * h.offset_std, h.signal_std * h.signal_std, h.inv_two_l2());
        let w_sum: f64 = weights.iter().sum();
        // wᵀK_qq w and u = K_Xq w; each row is a sequential sum and the rows are collected in
        // order, so the result does not depend on the number of threads.
        let weighted = |row: Vec<f64>| -> f64 { row.iter().zip(weights).map(|(k, w)| k * w).sum() };
        let (prior, u): (f64, Vec<f64>) = match lattice {
            None => {
                let row = |p: Point| -> f64 { queries.iter().zip(weights).map(|(&q, w)| h.kernel(p, q) * w).sum() };
                let prior_rows: Vec<f64> = queries.par_iter().map(|&p| row(p)).collect();
                (weighted(prior_rows), self.points.par_iter().map(|&p| row(p)).collect())
            }
            Some(spacing) => {
                let index = |v: f64| -> Result<i64, GpError> {
                    let i = (v / spacing - 0.5).round();
                    if (v - (i + 0.5) * spacing).abs() <= 1e-9 * spacing.max(v.abs()) && i.abs() < 1e9 {
                        #[allow(clippy::cast_possible_truncation, reason = "a whole number below 1e9")]
                        Ok(i as i64)
                    } else {
                        Err(GpError::NotOnLattice { value: v, spacing })
                    }
                };
                let cells = |ps: &[Point]| -> Result<Vec<(i64, i64)>, GpError> {
                    ps.iter().map(|p| Ok((index(p.x)?, index(p.y)?))).collect()
                };
                let (qc, pc) = (cells(queries)?, cells(&self.points)?);
                let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
                for c in qc.iter().chain(&pc) {
                    lo = (lo.0.min(c.0), lo.1.min(c.1));
                    hi = (hi.0.max(c.0), hi.1.max(c.1));
                }
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a span of cells")]
                let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(0) as usize + 1;
                #[allow(clippy::cast_precision_loss, reason = "cell offsets")]
                let table: Vec<f64> = (0..span)
                    .map(|k| {
                        let d = k as f64 * spacing;
                        exp_neg(-d * d * c)
                    })
                    .collect();
                #[allow(clippy::cast_possible_truncation, reason = "within the span")]
                let k = |a: (i64, i64), b: (i64, i64)| {
                    b2 + s2 * table[(a.0 - b.0).unsigned_abs() as usize] * table[(a.1 - b.1).unsigned_abs() as usize]
                };
                let row = |p: (i64, i64)| -> f64 { qc.iter().zip(weights).map(|(&q, w)| k(p, q) * w).sum() };
                let prior_rows: Vec<f64> = qc.par_iter().map(|&p| row(p)).collect();
                (weighted(prior_rows), pc.par_iter().map(|&p| row(p)).collect())
            }
        };
        if self.is_empty() {
            return Ok((h.mean * w_sum, prior.max(0.0)));
        }
        let mean = h.mean * w_sum + u.iter().zip(&self.alpha).map(|(a, b)| a * b).sum::<f64>();
        let mut v = Mat::from_fn(self.len(), 1, |i, _| u[i]);
        solve_lower(self.factor.as_ref(), v.as_mut());
        let explained: f64 = v.col(0).iter().map(|x| x * x).sum();
        Ok((mean, (prior - explained).max(0.0)))
    }

    /// Posterior mean only at `queries` (dense, O(n) per query; no variance). Blocks of queries
    /// run in parallel; results do not depend on the number of threads.
    pub fn predict_mean(&self, queries: &[Point]) -> Vec<f64> {
        let h = self.hyper;
        queries
            .par_chunks(QUERY_BLOCK)
            .flat_map_iter(|block| {
                block.iter().map(move |&q| {
                    h.mean + self.points.iter().zip(&self.alpha).map(|(&p, a)| h.kernel(p, q) * a).sum::<f64>()
                })
            })
            .collect()
    }

    /// Posterior mean at every point `(xs[j], ys[i])` of a rectilinear lattice, as an array of
    /// shape `(ys.len(), xs.len())` indexed `[i, j]` (row-major, like a map), exactly (same formula as [`Gp::predict`], reordered):
    /// the kernel is separable, `exp(−(dx² + dy²)/2σ²) = exp(−dx²/2σ²)·exp(−dy²/2σ²)`, so
    /// `mean = μ + σ_b²·Σα + A·B` with `A[i, k] = σ_f²·α_k·exp(−(ys_i − y_k)²/2σ²)` and
    /// `B[k, j] = exp(−(xs_j − x_k)²/2σ²)`: one matrix product instead of `n` kernel
    /// evaluations per query. Where every measurement is at a lattice point and the kernel along
    /// each axis has a small numerical rank (a long length scale), the product is taken in its
    /// low-rank form instead, `r_x` multiply-adds per cell instead of `n`, where its error bound
    /// is no larger than the dense product's ([`LatticeForm`], `pivoted.rs`).
    pub fn predict_mean_lattice(&self, xs: &[f64], ys: &[f64]) -> Array2<f64> {
        let w = xs.len();
        if self.is_empty() || w == 0 || ys.is_empty() {
            return Array2::from_elem((ys.len(), w), self.hyper.mean);
        }
        self.lattice_mean(xs, ys, self.keeps_lattice_factors(xs, ys))
    }

    /// Whether the factors on this lattice are small enough to keep ([`LATTICE_FACTORS_MAX`]).
    fn keeps_lattice_factors(&self, xs: &[f64], ys: &[f64]) -> bool {
        (xs.len() + ys.len()).saturating_mul(self.len()) <= LATTICE_FACTORS_MAX
    }

    /// [`Self::predict_mean_lattice`] on a GP with data, keeping the factors or not.
    fn lattice_mean(&self, xs: &[f64], ys: &[f64], keep: bool) -> Array2<f64> {
        let w = xs.len();
        let columns = self.lattice_columns_kept(xs, ys, keep);
        let mut out = vec![0.0; w * ys.len()];
        out.par_chunks_mut(LATTICE_BLOCK * w).zip(ys.par_chunks(LATTICE_BLOCK)).enumerate().for_each(
            |(b, (rows, block))| self.lattice_rows(&columns, b * LATTICE_BLOCK, block, &[(0, w)], rows, |_, _| true),
        );
        lattice_array(ys.len(), w, out)
    }

    /// The part of the lattice mean shared by every block of rows: `B[k, j] = exp(−(xs_j −
    /// x_k)²/2σ²)` and the constant `μ + σ_b²·Σα`. Needs at least one measurement.
    ///
    /// A GP only ever gains measurements and its kernel never changes, so the factors of both
    /// axes on the lattice last asked about are kept (up to [`LATTICE_FACTORS_MAX`]) and
    /// extended by the new measurements only: the online loop asks for the same lattice at
    /// every replan, with ten more measurements. The kept factors are the same numbers the
    /// computation makes afresh, so results do not depend on them.
    pub(crate) fn lattice_columns(&self, xs: &[f64], ys: &[f64]) -> LatticeColumns {
        self.lattice_columns_kept(xs, ys, self.keeps_lattice_factors(xs, ys))
    }

    /// [`Self::lattice_columns`], keeping the factors (extending those kept) or not.
    fn lattice_columns_kept(&self, xs: &[f64], ys: &[f64], keep: bool) -> LatticeColumns {
        let h = self.hyper;
        let c = h.inv_two_l2();
        let n = self.len();
        let base = h.mean + h.offset_std * h.offset_std * self.alpha.iter().sum::<f64>();
        if let Some((axes, core)) = self.low_rank_core(xs, ys) {
            return LatticeColumns { kind: Columns::LowRank { axes, core }, base };
        }
        let factor = |a: f64, b: f64| {
            let d = a - b;
            exp_neg(-d * d * c)
        };
        let mut slot = self.lattice.lock().unwrap_or_else(PoisonError::into_inner);
        if !keep {
            *slot = None;
            let b = Mat::from_fn(n, xs.len(), |k, j| factor(xs[j], self.points[k].x));
            let factors = LatticeFactors { xs: Vec::new(), ys: Vec::new(), b, e: None, capacity: n };
            return LatticeColumns { kind: Columns::Dense(Arc::new(factors)), base };
        }
        let mut factors = match slot.take() {
            Some(f) if f.xs == xs && f.ys == ys && f.b.nrows() <= n => f,
            _ => Arc::new(LatticeFactors {
                xs: xs.to_vec(),
                ys: ys.to_vec(),
                b: Mat::zeros(0, xs.len()),
                e: Some(Mat::zeros(ys.len(), 0)),
                capacity: 0,
            }),
        };
        if factors.b.nrows() < n {
            let f = Arc::make_mut(&mut factors);
            let e = f.e.get_or_insert_with(|| Mat::zeros(ys.len(), 0));
            if f.capacity < n {
                // Grown by a quarter at a time, so that extending rarely copies.
                f.capacity = n.max(f.capacity + f.capacity / 4);
                f.b.reserve(f.capacity, xs.len());
                e.reserve(ys.len(), f.capacity);
            }
            f.b.resize_with(n, xs.len(), |k, j| factor(xs[j], self.points[k].x));
            e.resize_with(ys.len(), n, |i, k| factor(ys[i], self.points[k].y));
        }
        *slot = Some(Arc::clone(&factors));
        LatticeColumns { kind: Columns::Dense(factors), base }
    }

    /// The low-rank form of the lattice mean (`pivoted.rs`), if it applies: both axes have a
    /// factor, every measurement is at a lattice point, the rank is at most a quarter of the
    /// measurements and (for [`LatticeForm::Auto`]) the dense product would take at least
    /// [`LOW_RANK_MIN_WORK`] multiply-adds (below either, the dense product is as cheap), and the
    /// bound on its difference from the exact mean, `σ_f²·Σ|α_k|·(ε_x + ε_y + ε_x·ε_y)`, is no
    /// larger than the bound on the dense product's own rounding, `n·u·σ_f²·Σ|α_k|`, and at most
    /// [`LOW_RANK_TOLERANCE`]` · σ_f`. Returns the axes and the core `C` (`r_y × r_x`,
    /// row-major).
    fn low_rank_core(&self, xs: &[f64], ys: &[f64]) -> Option<(Arc<LatticeAxes>, Vec<f64>)> {
        let h = self.hyper;
        if self.form == LatticeForm::Dense {
            return None;
        }
        let axes = {
            let mut slot = self.axes.lock().unwrap_or_else(PoisonError::into_inner);
            match slot.as_ref() {
                Some(a) if a.xs == xs && a.ys == ys => Arc::clone(a),
                _ => {
                    let a = Arc::new(LatticeAxes::new(xs, ys, h.inv_two_l2()));
                    *slot = Some(Arc::clone(&a));
                    a
                }
            }
        };
        let (fx, fy) = (axes.x.as_ref()?, axes.y.as_ref()?);
        let (rx, ry) = (fx.rank(), fy.rank());
        let dense_work = xs.len().saturating_mul(ys.len()).saturating_mul(self.len());
        if 4 * rx > self.len() || (self.form == LatticeForm::Auto && dense_work < LOW_RANK_MIN_WORK) {
            return None;
        }
        let s2 = h.signal_std * h.signal_std;
        let kernel_error = fx.error() + fy.error() + fx.error() * fy.error();
        let bound = s2 * self.alpha.iter().map(|a| a.abs()).sum::<f64>() * kernel_error;
        // The dense product's own rounding is bounded by `n·u·σ_f²·Σ|α_k|` (a sum of `n`
        // products; u = 2⁻⁵³): the low-rank form only where its bound is no larger.
        #[allow(clippy::cast_precision_loss, reason = "n <= 2^18")]
        let dense_rounding = self.len() as f64 * (f64::EPSILON / 2.0);
        // A NaN bound (never: α is finite) keeps the dense product too.
        if kernel_error > dense_rounding || bound.is_nan() || bound > LOW_RANK_TOLERANCE * h.signal_std {
            return None;
        }
        let mut core = vec![0.0; ry * rx];
        for (p, &alpha) in self.points.iter().zip(&self.alpha) {
            let (ix, iy) = (axes.x_index.get(&p.x.to_bits())?, axes.y_index.get(&p.y.to_bits())?);
            let (lx, ly) = (fx.point(*ix), fy.point(*iy));
            let w = s2 * alpha;
            for (a, &l) in ly.iter().enumerate() {
                let wl = w * l;
                for (v, &x) in core[a * rx..(a + 1) * rx].iter_mut().zip(lx) {
                    *v += wl * x;
                }
            }
        }
        Some((axes, core))
    }

    /// The lattice mean on the rows at `block` (their `ys`, at most [`LATTICE_BLOCK`], starting
    /// at lattice row `first_row`) and the column ranges `spans`, written into `out`
    /// (`block.len()` rows of `out.len() / block.len()` columns) where `keep(row, column)`:
    /// `A·B[:, lo..hi]` with `A[i, k] = σ_f²·α_k·exp(−(ys_i − y_k)²/2σ²)`, one matrix product
    /// per range.
    #[allow(clippy::too_many_arguments, reason = "one block of one class's lattice product")]
    pub(crate) fn lattice_rows(
        &self,
        columns: &LatticeColumns,
        first_row: usize,
        block: &[f64],
        spans: &[(usize, usize)],
        out: &mut [f64],
        keep: impl Fn(usize, usize) -> bool,
    ) {
        let factors = match &columns.kind {
            Columns::Dense(f) => f,
            Columns::LowRank { axes, core } => {
                return low_rank_rows(axes, core, columns.base, first_row, block.len(), spans, out, keep);
            }
        };
        let (n, w) = (self.len(), factors.b.ncols());
        let h = self.hyper;
        let (c, s2) = (h.inv_two_l2(), h.signal_std * h.signal_std);
        let a = match &factors.e {
            Some(e) => Mat::from_fn(block.len(), n, |i, k| s2 * self.alpha[k] * e[(first_row + i, k)]),
            None => Mat::from_fn(block.len(), n, |i, k| {
                let d = block[i] - self.points[k].y;
                s2 * self.alpha[k] * exp_neg(-d * d * c)
            }),
        };
        for &(lo, hi) in spans {
            let (lo, hi) = (lo.min(w), hi.min(w));
            if lo >= hi {
                continue;
            }
            let mut product = Mat::<f64>::zeros(block.len(), hi - lo);
            mat_mul(product.as_mut(), Accum::Replace, a.as_ref(), factors.b.as_ref().subcols(lo, hi - lo), 1.0);
            for i in 0..block.len() {
                for (j, v) in out[i * w + lo..i * w + hi].iter_mut().enumerate() {
                    if keep(i, lo + j) {
                        *v = columns.base + product[(i, j)];
                    }
                }
            }
        }
    }

    /// Log marginal likelihood `−½ (y−μ)ᵀ α − Σ log Lᵢᵢ − (n/2) log 2π` (0 with no data).
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.len();
        let fit: f64 = self.values.iter().zip(&self.alpha).map(|(y, a)| (y - self.hyper.mean) * a).sum();
        let log_det_half: f64 = (0..n).map(|i| self.factor[(i, i)].ln()).sum();
        #[allow(clippy::cast_precision_loss, reason = "n is far below 2^52")]
        let n_f = n as f64;
        -0.5 * fit - log_det_half - 0.5 * n_f * (2.0 * std::f64::consts::PI).ln()
    }
}

impl Clone for Gp {
    /// A copy with the same reserved capacity (so that a clone appends as cheaply as the
    /// original) and its own copy of the kept lattice factors.
    fn clone(&self) -> Self {
        let factors =
            self.lattice.lock().unwrap_or_else(PoisonError::into_inner).as_ref().map(|f| Arc::new((**f).clone()));
        let n = self.len();
        let mut factor = Mat::zeros(0, 0);
        factor.reserve(self.capacity, self.capacity);
        factor.resize_with(n, n, |i, j| self.factor[(i, j)]);
        Self {
            hyper: self.hyper,
            noise_std: self.noise_std,
            points: self.points.clone(),
            values: self.values.clone(),
            factor,
            capacity: self.capacity,
            whitened: self.whitened.clone(),
            alpha: self.alpha.clone(),
            jitter_added: self.jitter_added,
            lattice: Mutex::new(factors),
            axes: Mutex::new(self.axes.lock().unwrap_or_else(PoisonError::into_inner).clone()),
            form: self.form,
        }
    }
}

/// A batch's new rows of a GP's factor and whitened residual ([`Gp::prepare`]).
pub(crate) struct Update {
    points: Vec<Point>,
    values: Vec<f64>,
    /// `L₁₁⁻¹ K₁₂`, old measurements × new.
    z: Mat<f64>,
    /// The factor of the new block's Schur complement.
    l22: Mat<f64>,
    whitened: Vec<f64>,
    jitter: f64,
}

/// The row-independent part of a lattice mean ([`Gp::lattice_columns`]).
pub(crate) struct LatticeColumns {
    kind: Columns,
    /// `μ + σ_b²·Σα`.
    base: f64,
}

/// How a lattice mean is computed: the dense product or the low-rank form.
enum Columns {
    Dense(Arc<LatticeFactors>),
    /// The axes' factors and the core `C` (`r_y × r_x`, row-major), `pivoted.rs`.
    LowRank {
        axes: Arc<LatticeAxes>,
        core: Vec<f64>,
    },
}

/// The largest difference the low-rank lattice mean may have from the exact mean, as a
/// fraction of `σ_f`, by the bound of [`Gp::low_rank_core`].
pub(crate) const LOW_RANK_TOLERANCE: f64 = 1e-6;

/// The dense lattice product's size (lattice cells × measurements) from which the low-rank
/// form is used: 2²⁴ multiply-adds, a few milliseconds. Below it the dense product costs little,
/// and keeping it keeps the results of small maps bit for bit what they were (the two forms are
/// equally accurate, but they round differently, and an exact tie between two paths is decided
/// by the last bit; docs/scale.md).
pub(crate) const LOW_RANK_MIN_WORK: usize = 1 << 24;

/// The kernel's low-rank factors along both axes of one lattice, and where each lattice
/// coordinate is (measurements must sit exactly on one for the low-rank form).
#[derive(Debug)]
pub(crate) struct LatticeAxes {
    xs: Vec<f64>,
    ys: Vec<f64>,
    x: Option<AxisFactor>,
    y: Option<AxisFactor>,
    x_index: HashMap<u64, usize>,
    y_index: HashMap<u64, usize>,
}

impl LatticeAxes {
    fn new(xs: &[f64], ys: &[f64], c: f64) -> Self {
        let index = |v: &[f64]| v.iter().enumerate().map(|(i, x)| (x.to_bits(), i)).collect();
        Self {
            xs: xs.to_vec(),
            ys: ys.to_vec(),
            x: AxisFactor::new(xs, c),
            y: AxisFactor::new(ys, c),
            x_index: index(xs),
            y_index: index(ys),
        }
    }
}

/// [`Gp::lattice_rows`] in the low-rank form: per row `i`, `p = L_y[i, :]·C`, then at each
/// column `j` of the spans `base + Σ_b p_b·L_x[j, b]` (a fixed order of sums, so the result does
/// not depend on threads).
#[allow(clippy::too_many_arguments, reason = "one block of one class's lattice product")]
fn low_rank_rows(
    axes: &LatticeAxes,
    core: &[f64],
    base: f64,
    first_row: usize,
    rows: usize,
    spans: &[(usize, usize)],
    out: &mut [f64],
    keep: impl Fn(usize, usize) -> bool,
) {
    let (Some(fx), Some(fy)) = (axes.x.as_ref(), axes.y.as_ref()) else {
        unreachable!("the low-rank form is chosen only with both factors");
    };
    let (w, rx) = (axes.xs.len(), fx.rank());
    let mut p = vec![0.0; rx];
    let mut sum = vec![0.0; w];
    for i in 0..rows {
        p.fill(0.0);
        for (&l, c) in fy.point(first_row + i).iter().zip(core.chunks_exact(rx)) {
            for (v, &c) in p.iter_mut().zip(c) {
                *v += l * c;
            }
        }
        for &(lo, hi) in spans {
            let (lo, hi) = (lo.min(w), hi.min(w));
            if lo >= hi {
                continue;
            }
            let sum = &mut sum[lo..hi];
            sum.fill(0.0);
            for (b, &pb) in p.iter().enumerate() {
                for (v, &x) in sum.iter_mut().zip(&fx.component(b)[lo..hi]) {
                    *v += pb * x;
                }
            }
            for (j, v) in sum.iter().enumerate() {
                if keep(i, lo + j) {
                    out[i * w + lo + j] = base + v;
                }
            }
        }
    }
}

/// A GP's kernel factors on one lattice, for its first `b.nrows()` measurements.
pub(crate) struct LatticeFactors {
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// `exp(−(xs_j − x_k)²/2σ²)`, measurements × columns.
    b: Mat<f64>,
    /// `exp(−(ys_i − y_k)²/2σ²)`, rows × measurements (`None`: not kept, computed per block).
    e: Option<Mat<f64>>,
    /// Measurements reserved for in `b` and `e`.
    capacity: usize,
}

impl Clone for LatticeFactors {
    fn clone(&self) -> Self {
        let capacity = self.b.nrows();
        Self { xs: self.xs.clone(), ys: self.ys.clone(), b: self.b.clone(), e: self.e.clone(), capacity }
    }
}

impl std::fmt::Debug for LatticeFactors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Millions of numbers: their shape, not their values.
        f.debug_struct("LatticeFactors")
            .field("columns", &self.xs.len())
            .field("rows", &self.ys.len())
            .field("measurements", &self.b.nrows())
            .finish()
    }
}

/// The most measurements one exact GP accepts: 2¹⁸ = 262 144 (a factor of 550 GB; callers set
/// their own, lower limits from the memory they have).
pub const MAX_MEASUREMENTS: usize = 1 << 18;

/// Lower Cholesky factor of a symmetric matrix, retrying with jitter on the diagonal
/// (`10⁻¹⁰ · mean(diag)`, ×10 per try, up to `10⁻⁴ · mean(diag)`). Returns the factor and the
/// jitter used (0 if none was needed).
fn jittered_cholesky(a: Mat<f64>) -> Result<(Mat<f64>, f64), GpError> {
    if let Some(l) = cholesky(&a) {
        return Ok((l, 0.0));
    }
    let n = a.nrows();
    #[allow(clippy::cast_precision_loss, reason = "n is far below 2^52")]
    let mean_diag = ((0..n).map(|i| a[(i, i)].abs()).sum::<f64>() / n as f64).max(f64::MIN_POSITIVE);
    if !mean_diag.is_finite() {
        return Err(GpError::NotPositiveDefinite { jitter: mean_diag });
    }
    let mut jitter = 1e-10 * mean_diag;
    // Seven tries: 1e-10 … 1e-4 of the mean diagonal.
    for _ in 0..7 {
        let mut b = a.clone();
        for i in 0..n {
            b[(i, i)] += jitter;
        }
        if let Some(l) = cholesky(&b) {
            return Ok((l, jitter));
        }
        jitter *= 10.0;
    }
    Err(GpError::NotPositiveDefinite { jitter: jitter / 10.0 })
}

/// A row-major lattice result as an array of shape `(rows, columns)`, without a copy.
pub(crate) fn lattice_array(rows: usize, columns: usize, values: Vec<f64>) -> Array2<f64> {
    Array2::from_shape_vec((rows, columns), values)
        .unwrap_or_else(|_| unreachable!("a lattice result holds rows × columns values"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The low-rank lattice mean (`pivoted.rs`) is chosen where it applies and agrees with the
    /// dense posterior mean within `10⁻⁹ · σ_f` (its bound is far tighter); where it does not
    /// apply (a short length scale, too few measurements, a measurement off the lattice) the
    /// dense product runs, as before.
    #[test]
    fn the_low_rank_lattice_mean_is_the_dense_mean_within_its_bound() {
        use rand::{RngExt, SeedableRng};
        let (w, h) = (61usize, 47usize);
        #[allow(clippy::cast_precision_loss, reason = "small")]
        let axis = |n: usize| (0..n).map(|i| (i as f64 + 0.5) * 0.5).collect::<Vec<f64>>();
        let (xs, ys) = (axis(w), axis(h));
        for (seed, length, n, on_lattice, low_rank) in [
            (1u64, 30.0, 200usize, true, true),
            (2, 15.0, 120, true, true),
            (3, 100.0, 60, true, true),
            (4, 30.0, 20, true, false),   // rank above a quarter of n
            (5, 1.0, 200, true, false),   // rank above the largest tried
            (6, 30.0, 200, false, false), // a measurement between lattice points
        ] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let hyper = Hyperparameters { mean: 60.0, signal_std: 20.0, length_scale_m: length, offset_std: 0.5 };
            let mut gp = Gp::new(hyper, 1.0).unwrap();
            gp.set_lattice_form(LatticeForm::LowRank);
            let mut points: Vec<Point> =
                (0..n).map(|_| Point::new(xs[rng.random_range(0..w)], ys[rng.random_range(0..h)])).collect();
            if !on_lattice {
                points[n / 2].x += 0.1;
            }
            let values: Vec<f64> =
                points.iter().map(|p| 55.0 + 0.3 * p.x - 0.2 * p.y + rng.random_range(-2.0..2.0)).collect();
            for (p, v) in points.chunks(10).zip(values.chunks(10)) {
                gp.add(p, v).unwrap();
            }
            let chosen = matches!(gp.lattice_columns(&xs, &ys).kind, Columns::LowRank { .. });
            assert_eq!(chosen, low_rank, "seed {seed}");
            let lattice = gp.predict_mean_lattice(&xs, &ys);
            let queries: Vec<Point> = (0..w * h).map(|i| Point::new(xs[i % w], ys[i / w])).collect();
            let dense = gp.predict_mean(&queries);
            let worst = lattice.iter().zip(&dense).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(worst <= 1e-9 * hyper.signal_std, "seed {seed}: {worst:e}");
        }
    }

    /// Kept factors are the numbers computed afresh: after every batch (appended by `add`, or
    /// prepared and committed as the class-block model does), on two lattices asked about in turn (so the kept
    /// factors are replaced and rebuilt), and in a clone (its own copy, extended by its own
    /// batches), the lattice mean has the same bits as without them.
    #[test]
    fn kept_lattice_factors_change_no_bit() {
        let hyper = Hyperparameters { mean: 40.0, signal_std: 6.0, length_scale_m: 3.0, offset_std: 0.5 };
        let mut gp = Gp::new(hyper, 0.7).unwrap();
        let axis = |n: u32, step: f64, at: f64| (0..n).map(|i| at + step * f64::from(i)).collect::<Vec<f64>>();
        let lattices = [(axis(37, 0.5, 0.25), axis(70, 0.5, 0.25)), (axis(20, 1.0, 0.5), axis(9, 1.5, 0.5))];
        let bits = |a: &Array2<f64>| a.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        let mut copy: Option<Gp> = None;
        for batch in 0..12u32 {
            let points: Vec<Point> = (0..5 + batch)
                .map(|k| {
                    let k = f64::from(k + 17 * batch);
                    Point::new((k * 7.31) % 18.0, (k * 3.17) % 35.0)
                })
                .collect();
            let values: Vec<f64> = points.iter().map(|p| 30.0 + p.x - 0.5 * p.y).collect();
            if batch % 2 == 0 {
                gp.add(&points, &values).unwrap();
            } else {
                // As the class-block model updates: prepared, then committed in place.
                let update = gp.prepare(&points, &values).unwrap().unwrap();
                gp.commit(update);
            }
            if batch == 5 {
                copy = Some(gp.clone());
            }
            if let Some(c) = copy.as_mut().filter(|_| batch > 5) {
                c.add(&points[..3], &values[..3]).unwrap();
            }
            for (xs, ys) in lattices.iter().chain(&lattices[..1]) {
                for g in std::iter::once(&gp).chain(copy.as_ref()) {
                    // Kept from the last call (extended by this batch's measurements), or rebuilt.
                    let kept = g.lattice_mean(xs, ys, true);
                    let plain = g.clone();
                    *plain.lattice.lock().unwrap() = None;
                    let fresh = plain.lattice_mean(xs, ys, false);
                    assert!(plain.lattice.lock().unwrap().is_none(), "not kept");
                    assert_eq!(bits(&kept), bits(&fresh), "batch {batch}, a {}-column lattice", xs.len());
                }
            }
        }
        let kept = gp.lattice.lock().unwrap().clone().unwrap();
        assert_eq!((kept.b.nrows(), kept.xs.len()), (gp.len(), 37), "the factors cover every measurement");
    }
}
