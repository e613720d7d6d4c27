//! Gaussian-process maths for terrawatt (method.md §4), and nothing else: plain slices of
//! positions (metres), labels and values in, posteriors out. No grids, files or planners.
//!
//! - [`Hyperparameters`] and the squared-exponential kernel with the optional constant class
//!   offset, `k(p, q) = σ_b² + σ_f² · exp(−|p − q|² / (2 σ_d²))`.
//! - [`Gp`]: one GP with one kernel and prior mean. Measurements are added in batches and the
//!   Cholesky factor of `K + σ_ε² I` is *extended* (bordered append: a triangular solve and an
//!   `m × m` factorisation, O(n²·m)), never recomputed. Posterior mean and latent variance at any
//!   points (R&W eq. 2.25–2.26, `σ_ε²` in both), a fast exact mean over a rectilinear lattice of
//!   query points (the kernel is separable, so the mean is one matrix product), the posterior
//!   of a weighted sum of the latent function ([`Gp::linear_functional`]: a path's energy,
//!   through the posterior covariance of its cells), and the log marginal likelihood. This is
//!   also the distance-only GP of the local planner.
//! - [`ClassBlockGp`]: one independent [`Gp`] per class label (the kernel is zero across
//!   classes, so the joint covariance is block-diagonal), each with its own hyperparameters and
//!   one shared noise; classes are updated and predicted in parallel with rayon, with results
//!   bit-identical at any thread count.
//!
//! - [`fit_hyperparameters`]: coordinate ascent of the log marginal likelihood over a grid of
//!   signal std, length scale and offset std (prior mean and noise fixed).
//!
//! Numerical policy: a factorisation that fails is retried with jitter added to the diagonal of
//! the new block, `10⁻¹⁰ · mean(diag)`, ×10 per try up to `10⁻⁴ · mean(diag)` (the approach of
//! GPy's `jitchol`); the jitter used is recorded ([`Gp::jitter_added`]). If that still fails the
//! error is [`GpError::NotPositiveDefinite`].
//!
//! Speed policy: every faer call runs on the calling thread (`Par::Seq`; parallelism is over
//! classes and query blocks, with rayon) and is followed by a `vzeroupper` (`upper_state`:
//! faer's AVX-512 kernels leave the vector registers dirty, which made every later `exp` 36×
//! slower); `exp` of arguments below −345 is flushed to 0, keeping subnormal numbers out of the
//! lattice product (docs/benchmarks.md).

mod block;
mod error;
mod fit;
mod kernel;
mod single;
mod upper_state;

pub use block::ClassBlockGp;
pub use error::GpError;
pub use fit::{FitGrid, fit_hyperparameters};
pub use kernel::{Hyperparameters, MAX_LENGTH_SCALE_M, MAX_STD, MIN_LENGTH_SCALE_M};
pub use single::{Gp, MAX_MEASUREMENTS, Posterior};

/// A position in metres, `[x_m, y_m]`.
pub type Point = [f64; 2];
