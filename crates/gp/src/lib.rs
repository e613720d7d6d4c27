//! Gaussian-process maths for terrawatt (method.md §4), and nothing else: plain slices of
//! positions (metres), labels and values in, posteriors out. No grids, files or planners.
//!
//! - [`Hyperparameters`] and the squared-exponential kernel with the optional constant class
//!   offset, `k(p, q) = σ_b² + σ_f² · exp(−|p − q|² / (2 σ_d²))`.
//! - [`Gp`]: one GP with one kernel and prior mean. Measurements are added in batches and the
//!   Cholesky factor of `K + σ_ε² I` is *extended* (bordered append: a triangular solve and an
//!   `m × m` factorisation, O(n²·m)), never recomputed. Posterior mean and latent variance at any
//!   points (R&W eq. 2.25–2.26, `σ_ε²` in both), a fast exact mean over a rectilinear lattice of
//!   query points (the kernel is separable, so the mean is one matrix product; with a long
//!   length scale, a product of pivoted-Cholesky factors of each axis' kernel of rank ~10,
//!   [`LatticeForm`]), the posterior
//!   of a weighted sum of the latent function ([`Gp::linear_functional`]: a path's energy,
//!   through the posterior covariance of its cells), and the log marginal likelihood. This is
//!   also the distance-only GP of the local planner.
//! - [`ClassBlockGp`]: one independent [`Gp`] per class label (the kernel is zero across
//!   classes, so the joint covariance is block-diagonal), each with its own hyperparameters and
//!   one shared noise; classes are updated and predicted in parallel with rayon, with results
//!   bit-identical at any thread count.
//!
//! - [`ReducedRankGp`] and [`ReducedRankBlockGp`]: the same kernel approximated by the Laplacian
//!   eigenfunctions of a rectangle (Solin & Särkkä 2020): memory and the cost of a batch
//!   independent of the number of measurements, the lattice mean and variance as matrix
//!   products; [`Basis::for_kernel`] picks the basis from the length scale. Tested against the
//!   exact [`Gp`], which stays the reference.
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
//!
//! A per-class GP updated with measurements, its posterior at points and its mean over a lattice:
//!
//! ```
//! use std::collections::BTreeMap;
//! use terrawatt_gp::{ClassBlockGp, Hyperparameters, Point};
//!
//! let prior = Hyperparameters { mean: 40.0, signal_std: 8.0, length_scale_m: 3.0, offset_std: 0.0 };
//! let corn = Hyperparameters { mean: 70.0, ..prior };
//! let mut gp = ClassBlockGp::new(prior, BTreeMap::from([(2, corn)]), 1.5)?;
//! // Positions in metres, class labels, J/m: two grass cells (class 0) and a corn cell.
//! let p = Point::new;
//! gp.add(&[p(0.5, 0.5), p(1.5, 0.5), p(5.5, 4.5)], &[0, 0, 2], &[52.0, 50.0, 64.0])?;
//! gp.add(&[p(2.5, 0.5)], &[0], &[49.0])?; // a later batch extends the factor
//! let at = gp.predict(&[p(2.0, 0.5), p(2.0, 0.5)], &[0, 1])?;
//! assert!(at.mean[0] > 45.0 && at.variance[0] < 64.0); // grass learnt near the drive
//! assert_eq!((at.mean[1], at.variance[1]), (40.0, 64.0)); // class 1: no data, its prior
//! let labels = [0, 0, 2, 0, 2, 2];
//! let map = gp.predict_mean_lattice(&[0.5, 1.5, 2.5], &[0.5, 1.5], &labels)?;
//! assert_eq!(map.dim(), (2, 3)); // (rows, columns), like the map
//! # Ok::<(), terrawatt_gp::GpError>(())
//! ```

mod block;
mod error;
mod fit;
mod kernel;
mod pivoted;
mod reduced_rank;
mod single;
mod upper_state;

pub use block::{ClassBlockGp, LatticeSpans};
pub use error::GpError;
pub use fit::{FitGrid, fit_hyperparameters};
pub use kernel::{Hyperparameters, MAX_LENGTH_SCALE_M, MAX_STD, MIN_LENGTH_SCALE_M};
pub use reduced_rank::{Basis, MAX_BASIS_FUNCTIONS, ReducedRankBlockGp, ReducedRankGp};
pub use single::{Gp, LatticeForm, MAX_MEASUREMENTS, Posterior};

/// A position in metres (`p.x`, `p.y`): nalgebra's point, the same type as
/// `terrawatt_terrain::Point`, so a map's cell centres go into the GP as they are.
pub type Point = nalgebra::Point2<f64>;

/// The linear-algebra crate of [`Point`], re-exported so that its version is the one used here.
pub use nalgebra;
