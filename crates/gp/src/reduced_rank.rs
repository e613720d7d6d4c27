//! A reduced-rank GP: the squared-exponential kernel (with its constant offset) approximated by
//! the Laplacian eigenfunctions of a rectangle (Solin & Särkkä, "Hilbert space methods for
//! reduced-rank Gaussian process regression", Statistics and Computing 30, 2020).
//!
//! On the rectangle `[cx − Lx, cx + Lx] × [cy − Ly, cy + Ly]` (the map's extent plus a margin)
//! with Dirichlet boundaries, the eigenfunctions are products
//! `φ_jk(x, y) = φ_j(x)·φ_k(y)`, `φ_j(x) = sin(π j (x − cx + Lx) / (2 Lx)) / √Lx`, with
//! frequencies `ω_j = π j / (2 Lx)`, and
//!
//! `k(p, q) ≈ σ_b² + Σ_jk S(ω_j) S(ω_k) φ_jk(p) φ_jk(q)`,  `S(ω) = σ_f·(2π)^{1/4}·√ℓ·exp(−ℓ²ω²/4)`
//!
//! (`S(ω_j)·S(ω_k)` is the square root of the 2-D spectral density of the kernel at
//! `(ω_j, ω_k)`, so each weight has prior variance `S(ω_j)² S(ω_k)²`). The GP is then linear
//! regression on `M = mx·my (+1 for the offset)` features `f(p) = s ⊙ φ(p)`: its posterior is
//! held as `A = FᵀF + σ_ε² I` (`M × M`), its Cholesky factor and `b = Fᵀ(y − μ)`. A batch of `m`
//! measurements is a rank-`m` update of the factor — `O(m·M²)`, whatever `n` already is;
//! the memory is `O(M²)`, independent of `n`. The posterior mean at `p` is `μ + f(p)ᵀA⁻¹b`, the
//! latent variance `σ_ε² f(p)ᵀA⁻¹f(p)`. On a lattice both are separable products: the mean is
//! two matrix products, the variance two more of `O(nx·mx²·my² + nx·ny·my²)` (a quarter of that
//! by the symmetry of the pairs).
//!
//! The approximation's knob is the number of basis functions per axis and the margin
//! ([`Basis`]); [`Basis::for_kernel`] picks a cut-off frequency past which the kernel's
//! spectrum is below `e^{−12.5}` of its peak, and a margin of three length scales, which
//! measured against the exact GP gives means and standard deviations within about 1e-4·σ_f
//! (docs/scale.md, `crates/gp/tests/reduced_rank.rs`). The exact [`crate::Gp`] stays the
//! reference.

use faer::{Accum, Mat};
use ndarray::Array2;
use rayon::prelude::*;

use crate::upper_state::{cholesky, mat_mul, rank_update, solve_lower, solve_upper};
use crate::{GpError, Hyperparameters, Point};

/// The most basis functions one reduced-rank GP holds (its `A` is `8·M²` bytes: 128 MB).
pub const MAX_BASIS_FUNCTIONS: usize = 4096;

/// Lattice rows (or columns) per parallel block of [`ReducedRankGp::predict_lattice`]: fixed, so
/// every bit of the result is the same at any thread count.
const LATTICE_ROWS: usize = 64;

/// The rectangle of the basis and how many eigenfunctions span it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    /// The region the measurements and queries lie in: `[x0, x1] × [y0, y1]`, metres.
    pub extent_m: [[f64; 2]; 2],
    /// Added on every side of the extent before the boundary (where every eigenfunction is 0),
    /// metres.
    pub margin_m: f64,
    /// Eigenfunctions along x and along y.
    pub per_axis: [usize; 2],
}

impl Basis {
    /// The basis for `hyper`'s kernel over `extent_m`: a margin of `3σ_d` and, per axis, the
    /// frequencies up to `ω = 5/σ_d` (where the kernel's spectral density has fallen to
    /// `e^{−12.5}` of its peak): `m = ⌈10·L/(π σ_d)⌉`, at least 1.
    pub fn for_kernel(hyper: &Hyperparameters, extent_m: [[f64; 2]; 2]) -> Self {
        let l = hyper.length_scale_m;
        let margin_m = 3.0 * l;
        let per = |[a, b]: [f64; 2]| {
            let half = 0.5 * (b - a) + margin_m;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a small positive count")]
            let m = (10.0 * half / (std::f64::consts::PI * l)).ceil().clamp(1.0, 1e6) as usize;
            m
        };
        Self { extent_m, margin_m, per_axis: [per(extent_m[0]), per(extent_m[1])] }
    }

    fn check(&self) -> Result<(), GpError> {
        for [a, b] in self.extent_m {
            if !(a.is_finite() && b.is_finite() && a <= b) {
                return Err(GpError::BadHyperparameter {
                    field: "extent_m",
                    what: "finite with x0 <= x1",
                    value: b - a,
                });
            }
        }
        if !(self.margin_m.is_finite() && self.margin_m > 0.0) {
            return Err(GpError::BadHyperparameter { field: "margin_m", what: "finite and > 0", value: self.margin_m });
        }
        let m = self.per_axis[0].saturating_mul(self.per_axis[1]);
        if self.per_axis.contains(&0) || m > MAX_BASIS_FUNCTIONS {
            #[allow(clippy::cast_precision_loss, reason = "a count in a message")]
            return Err(GpError::BadHyperparameter {
                field: "basis functions (mx·my)",
                what: "between 1 and 4096: the kernel's length scale is short against the map; use the exact GP, a longer length scale or fewer basis functions",
                value: m as f64,
            });
        }
        Ok(())
    }
}

/// One axis of the basis: centre, half-width `L` and the number of eigenfunctions.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    centre: f64,
    half: f64,
    m: usize,
    lo: f64,
    hi: f64,
}

impl Axis {
    fn new([a, b]: [f64; 2], margin: f64, m: usize) -> Self {
        Self { centre: 0.5 * (a + b), half: 0.5 * (b - a) + margin, m, lo: a, hi: b }
    }

    /// Refuses a coordinate (of query or measurement `index`) that is not finite or lies outside
    /// the extent.
    fn check(&self, index: usize, what: &'static str, v: f64) -> Result<(), GpError> {
        if !v.is_finite() {
            return Err(GpError::NonFinite { index, what, value: v });
        }
        if v < self.lo || v > self.hi {
            return Err(GpError::BadHyperparameter {
                field: "point (outside the basis' extent)",
                what: "inside the extent the reduced-rank basis was made for",
                value: v,
            });
        }
        Ok(())
    }

    /// `ω_j = π j / (2L)`, j from 1.
    #[allow(clippy::cast_precision_loss, reason = "j is a small count")]
    fn frequency(&self, j: usize) -> f64 {
        std::f64::consts::PI * (j + 1) as f64 / (2.0 * self.half)
    }

    /// `φ_1(x) … φ_m(x)` into `out`.
    fn eigenfunctions(&self, x: f64, out: &mut [f64]) {
        let norm = 1.0 / self.half.sqrt();
        let u = x - self.centre + self.half;
        for (j, o) in out.iter_mut().enumerate() {
            *o = norm * (self.frequency(j) * u).sin();
        }
    }

    /// The `(len × m)` matrix of the eigenfunctions at `xs`.
    fn table(&self, xs: &[f64]) -> Mat<f64> {
        let mut t = Mat::zeros(xs.len(), self.m);
        let mut row = vec![0.0; self.m];
        for (i, &x) in xs.iter().enumerate() {
            self.eigenfunctions(x, &mut row);
            for (j, v) in row.iter().enumerate() {
                t[(i, j)] = *v;
            }
        }
        t
    }
}

/// A reduced-rank approximation of [`crate::Gp`] (module docs): memory and append cost
/// independent of the number of measurements.
#[derive(Debug, Clone)]
pub struct ReducedRankGp {
    hyper: Hyperparameters,
    noise_std: f64,
    basis: Basis,
    ax: Axis,
    ay: Axis,
    /// Per-axis spectral factors `S(ω_j)`; weight `(j, k)` has prior std `sx[j]·sy[k]`.
    sx: Vec<f64>,
    sy: Vec<f64>,
    /// `A = FᵀF + σ_ε² I`, `M × M` (lower triangle used).
    gram: Mat<f64>,
    /// `Fᵀ(y − μ)`.
    rhs: Vec<f64>,
    /// The lower Cholesky factor of `A`.
    factor: Mat<f64>,
    /// `A⁻¹ b`: the posterior mean of the scaled weights.
    weights: Vec<f64>,
    n: usize,
    /// `Σ (y − μ)²`, for the marginal likelihood.
    residual_sq: f64,
}

impl ReducedRankGp {
    /// A reduced-rank GP with no measurements.
    pub fn new(hyper: Hyperparameters, noise_std: f64, basis: Basis) -> Result<Self, GpError> {
        hyper.validate()?;
        if !(noise_std.is_finite() && noise_std > 0.0 && noise_std <= crate::MAX_STD) {
            return Err(GpError::BadHyperparameter { field: "noise_std", what: "in (0, 1e12]", value: noise_std });
        }
        basis.check()?;
        let ax = Axis::new(basis.extent_m[0], basis.margin_m, basis.per_axis[0]);
        let ay = Axis::new(basis.extent_m[1], basis.margin_m, basis.per_axis[1]);
        let l = hyper.length_scale_m;
        // S(ω) = (2π)^{1/4}·√ℓ·exp(−ℓ²ω²/4): the square root of the 1-D density √(2π)·ℓ·e^{−ℓ²ω²/2}.
        let s = |ax: &Axis| -> Vec<f64> {
            (0..ax.m)
                .map(|j| {
                    (2.0 * std::f64::consts::PI).powf(0.25) * l.sqrt() * (-0.25 * (l * ax.frequency(j)).powi(2)).exp()
                })
                .collect()
        };
        let (mut sx, sy) = (s(&ax), s(&ay));
        sx.iter_mut().for_each(|v| *v *= hyper.signal_std);
        let m = ax.m * ay.m + usize::from(hyper.offset_std > 0.0);
        let var = noise_std * noise_std;
        let gram = Mat::from_fn(m, m, |i, j| if i == j { var } else { 0.0 });
        let factor = Mat::from_fn(m, m, |i, j| if i == j { noise_std } else { 0.0 });
        Ok(Self {
            hyper,
            noise_std,
            basis,
            ax,
            ay,
            sx,
            sy,
            gram,
            rhs: vec![0.0; m],
            factor,
            weights: vec![0.0; m],
            n: 0,
            residual_sq: 0.0,
        })
    }

    /// The basis.
    pub fn basis(&self) -> &Basis {
        &self.basis
    }

    /// The number of basis functions `M` (with the offset's).
    pub fn basis_functions(&self) -> usize {
        self.rhs.len()
    }

    /// Number of measurements taken in.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no measurement was taken in.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The features `f(p)` of `points` as an `(M × q)` matrix (one column per point), or the
    /// first point outside the extent.
    fn features(&self, points: &[Point]) -> Result<Mat<f64>, GpError> {
        let (mx, my) = (self.ax.m, self.ay.m);
        let m = self.rhs.len();
        let mut f = Mat::zeros(m, points.len());
        let (mut px, mut py) = (vec![0.0; mx], vec![0.0; my]);
        for (i, p) in points.iter().enumerate() {
            self.ax.check(i, "x_m", p.x)?;
            self.ay.check(i, "y_m", p.y)?;
            self.ax.eigenfunctions(p.x, &mut px);
            self.ay.eigenfunctions(p.y, &mut py);
            for j in 0..mx {
                let a = self.sx[j] * px[j];
                for k in 0..my {
                    f[(j * my + k, i)] = a * self.sy[k] * py[k];
                }
            }
            if m > mx * my {
                f[(m - 1, i)] = self.hyper.offset_std;
            }
        }
        Ok(f)
    }

    /// Takes in a batch of `b` measurements: a rank-`b` update of the factor, `O(b·M²)` whatever
    /// the number already taken in (a batch of more than `M/8`: a refactorisation). A batch with a
    /// bad point or value changes nothing.
    pub fn add(&mut self, points: &[Point], values: &[f64]) -> Result<(), GpError> {
        if points.len() != values.len() {
            return Err(GpError::LengthMismatch { what: "points and values", left: points.len(), right: values.len() });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GpError::NonFinite { index, what: "value", value });
        }
        if points.is_empty() {
            return Ok(());
        }
        let f = self.features(points)?;
        let r: Vec<f64> = values.iter().map(|v| v - self.hyper.mean).collect();
        let mut rhs = self.rhs.clone();
        for (j, b) in rhs.iter_mut().enumerate() {
            *b += f.row(j).iter().zip(&r).map(|(a, r)| a * r).sum::<f64>();
        }
        // L Lᵀ + F Fᵀ: a small batch by a rank-b update of the factor in place (O(b·M²)); a batch
        // of more than M/8 measurements by one product and a refactorisation (O(b·M² + M³/3),
        // faster there).
        let small = points.len().saturating_mul(8) < self.rhs.len();
        let updated = if small {
            let mut w = f.clone();
            let mut ones = faer::Col::<f64>::from_fn(points.len(), |_| 1.0).into_diagonal();
            rank_update(self.factor.as_mut(), w.as_mut(), ones.as_mut())
        } else {
            false
        };
        let mut gram = std::mem::replace(&mut self.gram, Mat::zeros(0, 0));
        mat_mul(gram.as_mut(), Accum::Add, f.as_ref(), f.as_ref().transpose(), 1.0);
        if !updated {
            // A big batch, or a failed update (not expected: a positive update of a
            // positive-definite factor): refactorise; if even that fails, leave the GP as it was.
            match cholesky(&gram) {
                Some(l) => self.factor = l,
                None => {
                    mat_mul(gram.as_mut(), Accum::Add, f.as_ref(), f.as_ref().transpose(), -1.0);
                    self.factor = cholesky(&gram).ok_or(GpError::NotPositiveDefinite { jitter: 0.0 })?;
                    self.gram = gram;
                    return Err(GpError::NotPositiveDefinite { jitter: 0.0 });
                }
            }
        }
        let n = self.factor.nrows();
        for j in 1..n {
            for i in 0..j {
                self.factor[(i, j)] = 0.0;
            }
        }
        let mut v = Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        solve_lower(self.factor.as_ref(), v.as_mut());
        solve_upper(self.factor.as_ref().transpose(), v.as_mut());
        self.weights = (0..rhs.len()).map(|i| v[(i, 0)]).collect();
        self.gram = gram;
        self.rhs = rhs;
        self.n += points.len();
        self.residual_sq += r.iter().map(|v| v * v).sum::<f64>();
        Ok(())
    }

    /// Posterior mean and latent variance at `queries` (each inside the extent).
    pub fn predict(&self, queries: &[Point]) -> Result<crate::Posterior, GpError> {
        let f = self.features(queries)?;
        let mean = (0..queries.len())
            .map(|i| self.hyper.mean + f.col(i).iter().zip(&self.weights).map(|(a, w)| a * w).sum::<f64>())
            .collect();
        let mut z = f;
        solve_lower(self.factor.as_ref(), z.as_mut());
        let var = self.noise_std * self.noise_std;
        let variance =
            (0..queries.len()).map(|i| (var * z.col(i).iter().map(|v| v * v).sum::<f64>()).max(0.0)).collect();
        Ok(crate::Posterior { mean, variance })
    }

    /// `A⁻¹` (`M × M`), from the factor.
    fn inverse(&self) -> Mat<f64> {
        let m = self.rhs.len();
        let mut inv = Mat::from_fn(m, m, |i, j| if i == j { 1.0 } else { 0.0 });
        solve_lower(self.factor.as_ref(), inv.as_mut());
        solve_upper(self.factor.as_ref().transpose(), inv.as_mut());
        inv
    }

    /// The posterior mean and latent variance over the lattice `xs × ys` (cell centres, every
    /// one inside the extent), as arrays of shape `(ys.len(), xs.len())`; the variance only with
    /// `with_variance`.
    pub fn predict_lattice(
        &self,
        xs: &[f64],
        ys: &[f64],
        with_variance: bool,
    ) -> Result<(Array2<f64>, Option<Array2<f64>>), GpError> {
        for (i, &x) in xs.iter().enumerate() {
            self.ax.check(i, "x_m", x)?;
        }
        for (i, &y) in ys.iter().enumerate() {
            self.ay.check(i, "y_m", y)?;
        }
        let (mx, my) = (self.ax.m, self.ay.m);
        let (nx, ny) = (xs.len(), ys.len());
        let m = self.rhs.len();
        let offset = m > mx * my;
        // Scaled per-axis tables: Px[i, j] = S_j φ_j(x_i) (σ_f folded into x), Py[i, k] = S_k φ_k(y_i).
        let mut px = self.ax.table(xs);
        for i in 0..nx {
            for j in 0..mx {
                px[(i, j)] *= self.sx[j];
            }
        }
        let mut py = self.ay.table(ys);
        for i in 0..ny {
            for k in 0..my {
                py[(i, k)] *= self.sy[k];
            }
        }
        let off_mean = if offset { self.hyper.offset_std * self.weights[m - 1] } else { 0.0 };
        // Mean: μ + Py·Wᵀ·Pxᵀ, W[j, k] = weight (j, k).
        let w = Mat::from_fn(mx, my, |j, k| self.weights[j * my + k]);
        let mut pw = Mat::zeros(ny, mx);
        mat_mul(pw.as_mut(), Accum::Replace, py.as_ref(), w.as_ref().transpose(), 1.0);
        let mut mean_m = Mat::zeros(ny, nx);
        mat_mul(mean_m.as_mut(), Accum::Replace, pw.as_ref(), px.as_ref().transpose(), 1.0);
        let mean = Array2::from_shape_fn((ny, nx), |(y, x)| self.hyper.mean + off_mean + mean_m[(y, x)]);
        if !with_variance {
            return Ok((mean, None));
        }
        let inv = self.inverse();
        let var = self.noise_std * self.noise_std;
        // var(x, y)/σ_ε² = Σ_{j,j',k,k'} Px[x,j] Px[x,j'] Py[y,k] Py[y,k'] C[(j,k),(j',k')], C = A⁻¹
        // over the SE weights. Grouped by unordered pairs {j, j'} and {k, k'}, it is two matrix
        // products: T = P2 · C' (P2[x, {j,j'}] = Px[x,j]·Px[x,j'], C' the summed blocks of C),
        // then var = Q · Tᵀ (Q[y, {k,k'}] = Py[y,k]·Py[y,k']). The offset adds
        // 2σ_b Σ_a f_a C[a, off] + σ_b² C[off, off].
        let pairs = |m: usize| -> Vec<(usize, usize)> { (0..m).flat_map(|a| (a..m).map(move |b| (a, b))).collect() };
        let (pxs, pys) = (pairs(mx), pairs(my));
        let at = |j: usize, k: usize| j * my + k;
        let c2 = Mat::from_fn(pxs.len(), pys.len(), |r, c| {
            let ((j, jj), (k, kk)) = (pxs[r], pys[c]);
            let mut s = inv[(at(j, k), at(jj, kk))];
            if j != jj {
                s += inv[(at(jj, k), at(j, kk))];
            }
            if k != kk {
                s += inv[(at(j, kk), at(jj, k))];
            }
            if j != jj && k != kk {
                s += inv[(at(jj, kk), at(j, k))];
            }
            s
        });
        let p2 = Mat::from_fn(nx, pxs.len(), |x, r| px[(x, pxs[r].0)] * px[(x, pxs[r].1)]);
        let q = Mat::from_fn(ny, pys.len(), |y, c| py[(y, pys[c].0)] * py[(y, pys[c].1)]);
        // Row blocks of fixed size, each a sequential product: the same bits at any thread count.
        let t_blocks: Vec<Mat<f64>> = (0..nx)
            .step_by(LATTICE_ROWS)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&x0| {
                let rows = LATTICE_ROWS.min(nx - x0);
                let mut t = Mat::zeros(rows, pys.len());
                mat_mul(t.as_mut(), Accum::Replace, p2.as_ref().subrows(x0, rows), c2.as_ref(), 1.0);
                t
            })
            .collect();
        let mut t = Mat::zeros(nx, pys.len());
        for (b, block) in t_blocks.iter().enumerate() {
            t.as_mut().subrows_mut(b * LATTICE_ROWS, block.nrows()).copy_from(block.as_ref());
        }
        // The offset's cross term per column: cross(x, y) = Σ_k (Σ_j Px[x,j] U[j,k]) Py[y,k].
        let cross = offset.then(|| {
            let u = Mat::from_fn(mx, my, |j, k| inv[(at(j, k), m - 1)]);
            let mut pu = Mat::zeros(nx, my);
            mat_mul(pu.as_mut(), Accum::Replace, px.as_ref(), u.as_ref(), 1.0);
            let mut c = Mat::zeros(ny, nx);
            mat_mul(c.as_mut(), Accum::Replace, py.as_ref(), pu.as_ref().transpose(), 1.0);
            c
        });
        let b2 = if offset { self.hyper.offset_std * self.hyper.offset_std * inv[(m - 1, m - 1)] } else { 0.0 };
        let y_blocks: Vec<Vec<f64>> = (0..ny)
            .step_by(LATTICE_ROWS)
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&y0| {
                let rows = LATTICE_ROWS.min(ny - y0);
                let mut v = Mat::zeros(rows, nx);
                mat_mul(v.as_mut(), Accum::Replace, q.as_ref().subrows(y0, rows), t.as_ref().transpose(), 1.0);
                let mut out = Vec::with_capacity(rows * nx);
                for y in 0..rows {
                    for x in 0..nx {
                        let mut s = v[(y, x)] + b2;
                        if let Some(c) = &cross {
                            s += 2.0 * self.hyper.offset_std * c[(y0 + y, x)];
                        }
                        out.push((var * s).max(0.0));
                    }
                }
                out
            })
            .collect();
        let variance = Array2::from_shape_vec((ny, nx), y_blocks.concat())
            .unwrap_or_else(|_| unreachable!("the row blocks hold ny × nx values"));
        Ok((mean, Some(variance)))
    }

    /// The log marginal likelihood of the measurements under the approximate kernel:
    /// `−½[(rᵀr − bᵀA⁻¹b)/σ_ε² + log|A| + (n − M)·log σ_ε² + n·log 2π]` (the determinant lemma).
    #[allow(clippy::cast_precision_loss, reason = "counts far below 2^52")]
    pub fn log_marginal_likelihood(&self) -> f64 {
        let var = self.noise_std * self.noise_std;
        let quad = (self.residual_sq - self.rhs.iter().zip(&self.weights).map(|(b, w)| b * w).sum::<f64>()) / var;
        let log_det_a: f64 = (0..self.rhs.len()).map(|i| 2.0 * self.factor[(i, i)].ln()).sum();
        let (n, m) = (self.n as f64, self.rhs.len() as f64);
        -0.5 * (quad + log_det_a + (n - m) * var.ln() + n * (2.0 * std::f64::consts::PI).ln())
    }
}

impl ReducedRankGp {
    /// The posterior of `Σ wᵢ f(pᵢ)` (e.g. a path's energy, `wᵢ` the metres driven in cell `i`):
    /// its mean and latent variance, `μΣw + gᵀA⁻¹b` and `σ_ε² gᵀA⁻¹g` with `g = Σ wᵢ f(pᵢ)`.
    pub fn linear_functional(&self, points: &[Point], weights: &[f64]) -> Result<(f64, f64), GpError> {
        if points.len() != weights.len() {
            return Err(GpError::LengthMismatch {
                what: "points and weights",
                left: points.len(),
                right: weights.len(),
            });
        }
        if let Some((index, &value)) = weights.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GpError::NonFinite { index, what: "weight", value });
        }
        let f = self.features(points)?;
        let mut g =
            Mat::from_fn(self.rhs.len(), 1, |j, _| f.row(j).iter().zip(weights).map(|(a, w)| a * w).sum::<f64>());
        let mean = self.hyper.mean * weights.iter().sum::<f64>()
            + (0..self.rhs.len()).map(|j| g[(j, 0)] * self.weights[j]).sum::<f64>();
        solve_lower(self.factor.as_ref(), g.as_mut());
        let var = self.noise_std * self.noise_std * (0..self.rhs.len()).map(|j| g[(j, 0)] * g[(j, 0)]).sum::<f64>();
        Ok((mean, var.max(0.0)))
    }
}

/// One independent [`ReducedRankGp`] per class label over one extent: the reduced-rank
/// counterpart of [`crate::ClassBlockGp`] (each class its own hyperparameters, one noise std).
#[derive(Debug, Clone)]
pub struct ReducedRankBlockGp {
    noise_std: f64,
    default: Hyperparameters,
    overrides: std::collections::BTreeMap<u32, Hyperparameters>,
    extent_m: [[f64; 2]; 2],
    per_axis: Option<[usize; 2]>,
    classes: std::collections::BTreeMap<u32, ReducedRankGp>,
}

impl ReducedRankBlockGp {
    /// A model with no measurements over `extent_m`; each class's basis is
    /// [`Basis::for_kernel`] of its kernel, with `per_axis` eigenfunctions instead if given.
    pub fn new(
        default: Hyperparameters,
        overrides: std::collections::BTreeMap<u32, Hyperparameters>,
        noise_std: f64,
        extent_m: [[f64; 2]; 2],
        per_axis: Option<[usize; 2]>,
    ) -> Result<Self, GpError> {
        let model = Self { noise_std, default, overrides, extent_m, per_axis, classes: Default::default() };
        // Every class's GP is made once here, so that a bad kernel or basis fails now.
        for h in std::iter::once(&model.default).chain(model.overrides.values()) {
            ReducedRankGp::new(*h, noise_std, model.basis_for(h))?;
        }
        Ok(model)
    }

    /// The hyperparameters of a class.
    pub fn hyperparameters(&self, label: u32) -> Hyperparameters {
        self.overrides.get(&label).copied().unwrap_or(self.default)
    }

    /// The basis of a kernel.
    pub fn basis_for(&self, hyper: &Hyperparameters) -> Basis {
        let b = Basis::for_kernel(hyper, self.extent_m);
        Basis { per_axis: self.per_axis.unwrap_or(b.per_axis), ..b }
    }

    /// The GP of a class, if it has measurements.
    pub fn class(&self, label: u32) -> Option<&ReducedRankGp> {
        self.classes.get(&label)
    }

    /// Total number of measurements.
    pub fn len(&self) -> usize {
        self.classes.values().map(ReducedRankGp::len).sum()
    }

    /// Whether no class has measurements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The shared noise std.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// Adds a batch with class labels (classes in parallel; a failure leaves the model as it was).
    pub fn add(&mut self, points: &[Point], labels: &[u32], values: &[f64]) -> Result<(), GpError> {
        let batches = crate::block::by_label(points, labels, values, "points, labels and values")?;
        let updated: Vec<(u32, Result<ReducedRankGp, GpError>)> = batches
            .par_iter()
            .map(|(&label, (pts, vals))| {
                let gp = match self.classes.get(&label) {
                    Some(gp) => Ok(gp.clone()),
                    None => {
                        let h = self.hyperparameters(label);
                        ReducedRankGp::new(h, self.noise_std, self.basis_for(&h))
                    }
                };
                (label, gp.and_then(|mut gp| gp.add(pts, vals).map(|()| gp)))
            })
            .collect();
        let mut fresh = std::collections::BTreeMap::new();
        for (label, r) in updated {
            fresh.insert(label, r?);
        }
        self.classes.extend(fresh);
        Ok(())
    }

    /// Posterior mean and latent variance at `queries` of classes `labels` (a class without
    /// measurements gives its exact prior: `μ` and `σ_f² + σ_b²`).
    pub fn predict(&self, queries: &[Point], labels: &[u32]) -> Result<crate::Posterior, GpError> {
        if queries.len() != labels.len() {
            return Err(GpError::LengthMismatch {
                what: "queries and labels",
                left: queries.len(),
                right: labels.len(),
            });
        }
        let mut mean = vec![0.0; queries.len()];
        let mut variance = vec![0.0; queries.len()];
        let mut groups: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
        for (i, &l) in labels.iter().enumerate() {
            groups.entry(l).or_default().push(i);
        }
        for (l, idx) in groups {
            let h = self.hyperparameters(l);
            match self.classes.get(&l) {
                Some(gp) => {
                    let pts: Vec<Point> = idx.iter().map(|&i| queries[i]).collect();
                    let p = gp.predict(&pts)?;
                    for (k, &i) in idx.iter().enumerate() {
                        (mean[i], variance[i]) = (p.mean[k], p.variance[k]);
                    }
                }
                None => {
                    for &i in &idx {
                        (mean[i], variance[i]) = (h.mean, h.signal_std * h.signal_std + h.offset_std * h.offset_std);
                    }
                }
            }
        }
        Ok(crate::Posterior { mean, variance })
    }

    /// The posterior mean (and latent variance) over the lattice `xs × ys` whose cells have
    /// classes `labels` (row-major, `ys.len() × xs.len()`), as arrays of shape `(rows,
    /// columns)`. Each class with data is computed on the bounding box of its cells only.
    pub fn predict_lattice(
        &self,
        xs: &[f64],
        ys: &[f64],
        labels: &[u32],
        with_variance: bool,
    ) -> Result<(Array2<f64>, Option<Array2<f64>>), GpError> {
        let (nx, ny) = (xs.len(), ys.len());
        if labels.len() != nx * ny {
            return Err(GpError::LengthMismatch { what: "lattice and labels", left: nx * ny, right: labels.len() });
        }
        let mut mean = Array2::zeros((ny, nx));
        let mut var = with_variance.then(|| Array2::zeros((ny, nx)));
        for (l, [x0, x1, y0, y1]) in label_boxes(labels, nx, |_| true) {
            let h = self.hyperparameters(l);
            let part = match self.classes.get(&l) {
                Some(gp) => Some(gp.predict_lattice(&xs[x0..x1], &ys[y0..y1], with_variance)?),
                None => None,
            };
            for y in y0..y1 {
                for x in x0..x1 {
                    if labels[y * nx + x] != l {
                        continue;
                    }
                    let (m, v) = match &part {
                        Some((pm, pv)) => (pm[(y - y0, x - x0)], pv.as_ref().map_or(0.0, |pv| pv[(y - y0, x - x0)])),
                        None => (h.mean, h.signal_std * h.signal_std + h.offset_std * h.offset_std),
                    };
                    mean[(y, x)] = m;
                    if let Some(var) = var.as_mut() {
                        var[(y, x)] = v;
                    }
                }
            }
        }
        Ok((mean, var))
    }

    /// The posterior mean of [`Self::predict_lattice`] for the cells whose label satisfies
    /// `which` only, written into `out` (row-major; other cells left as they are). A class's
    /// values depend on its own cells and measurements alone, so they are exactly
    /// [`Self::predict_lattice`]'s, and a caller can keep those of the classes that did not change.
    pub fn predict_mean_lattice_into(
        &self,
        xs: &[f64],
        ys: &[f64],
        labels: &[u32],
        which: impl Fn(u32) -> bool,
        out: &mut [f64],
    ) -> Result<(), GpError> {
        let nx = xs.len();
        if labels.len() != nx * ys.len() || out.len() != labels.len() {
            return Err(GpError::LengthMismatch {
                what: "lattice, labels and output",
                left: nx * ys.len(),
                right: labels.len().max(out.len()),
            });
        }
        for (l, [x0, x1, y0, y1]) in label_boxes(labels, nx, which) {
            let part = match self.classes.get(&l) {
                Some(gp) => Some(gp.predict_lattice(&xs[x0..x1], &ys[y0..y1], false)?.0),
                None => None,
            };
            let prior = self.hyperparameters(l).mean;
            for y in y0..y1 {
                for x in x0..x1 {
                    if labels[y * nx + x] == l {
                        out[y * nx + x] = part.as_ref().map_or(prior, |pm| pm[(y - y0, x - x0)]);
                    }
                }
            }
        }
        Ok(())
    }

    /// The posterior of `Σ wᵢ f(pᵢ)` over points of classes `labels`: classes are independent,
    /// so their means and variances add (a class without data adds its prior).
    pub fn linear_functional(&self, points: &[Point], labels: &[u32], weights: &[f64]) -> Result<(f64, f64), GpError> {
        let groups = crate::block::by_label(points, labels, weights, "points, labels and weights")?;
        let (mut mean, mut var) = (0.0, 0.0);
        for (l, (pts, ws)) in groups {
            let (m, v) = match self.classes.get(&l) {
                Some(gp) => gp.linear_functional(&pts, &ws)?,
                None => {
                    // The exact prior of Σ wᵢ f(pᵢ) for one class: Σᵢⱼ wᵢ wⱼ k(pᵢ, pⱼ).
                    let h = self.hyperparameters(l);
                    let mut v = 0.0;
                    for (p, a) in pts.iter().zip(&ws) {
                        for (q, b) in pts.iter().zip(&ws) {
                            v += a * b * h.kernel(*p, *q);
                        }
                    }
                    (h.mean * ws.iter().sum::<f64>(), v)
                }
            };
            mean += m;
            var += v;
        }
        Ok((mean, var.max(0.0)))
    }

    /// Sum of the classes' log marginal likelihoods.
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.classes.values().map(ReducedRankGp::log_marginal_likelihood).sum()
    }
}

/// The bounding box `[x0, x1, y0, y1]` (half-open) of each label of a row-major lattice `nx`
/// wide, for the labels `which` accepts.
fn label_boxes(labels: &[u32], nx: usize, which: impl Fn(u32) -> bool) -> std::collections::BTreeMap<u32, [usize; 4]> {
    let mut boxes: std::collections::BTreeMap<u32, [usize; 4]> = Default::default();
    for (i, &l) in labels.iter().enumerate() {
        if which(l) {
            let (x, y) = (i % nx, i / nx);
            let b = boxes.entry(l).or_insert([x, x + 1, y, y + 1]);
            *b = [b[0].min(x), b[1].max(x + 1), b[2].min(y), b[3].max(y + 1)];
        }
    }
    boxes
}
