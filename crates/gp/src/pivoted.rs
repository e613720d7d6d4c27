//! Low-rank factors of the one-dimensional kernel along each axis of a lattice, for the exact
//! GP's lattice mean ([`crate::Gp::predict_mean_lattice`]).
//!
//! The squared-exponential kernel is separable, `exp(−(dx² + dy²)/2σ²) = exp(−dx²/2σ²) ·
//! exp(−dy²/2σ²)`, and along one axis of `N` lattice points its Gram matrix `G[i, j] =
//! exp(−(p_i − p_j)²/2σ²)` has a small numerical rank when the length scale is long: 9–10 at
//! `10⁻¹⁵` for `σ` equal to the lattice's length, whatever `N` (125 to 4000 points, unit
//! spacing); at `N = 1000`, 36 for `σ = N/10` and 78 for `σ = N/25`; it grows like `N/σ`
//! (measured with a numpy version of the factorisation below). A pivoted Cholesky
//! factorisation (greedy on the largest residual diagonal; Harbrecht, Peters & Schneider, "On
//! the low-rank approximation by the pivoted Cholesky decomposition", Appl. Numer. Math. 2012)
//! finds `G ≈ L·Lᵀ` with `L` of `N × r` in O(N·r²).
//!
//! With every measurement at a lattice point, each kernel factor the lattice mean multiplies is
//! an entry of `G`, so the mean `μ + σ_b²·Σα + σ_f²·Σ_k α_k·G_y[i, y_k]·G_x[j, x_k]` becomes
//! `μ + σ_b²·Σα + L_y[i, :] · C · L_x[j, :]ᵀ` with the `r_y × r_x` core `C = σ_f²·Σ_k α_k·
//! L_y[y_k, :]ᵀ·L_x[x_k, :]`: `r_x` multiply-adds per cell instead of `n`.
//!
//! The residual `R = G − L·Lᵀ` is the Schur complement of the pivots, positive semi-definite,
//! so `|R_ij| ≤ √(R_ii·R_jj) ≤ max_i R_ii`. [`AxisFactor::error`] is that maximum, recomputed
//! from the finished factor (`1 − ‖L[i, :]‖²`, not the running update), plus an allowance for
//! the rounding of the products; the tests compare it with every entry of `G − L·Lᵀ`.

use crate::kernel::exp_neg;

/// The residual diagonal at which the factorisation stops: close to the rounding of `1`.
const PIVOT_TOLERANCE: f64 = 1e-15;

/// The largest rank tried; an axis needing more keeps the dense product.
const MAX_RANK: usize = 64;

/// `G ≈ L·Lᵀ` along one axis.
#[derive(Debug, PartialEq)]
pub(crate) struct AxisFactor {
    rank: usize,
    /// `L`, points × rank, row-major: a point's `rank` components are contiguous.
    by_point: Vec<f64>,
    /// `Lᵀ`, rank × points, row-major: one component along all points is contiguous.
    by_component: Vec<f64>,
    /// A bound on `|G_ij − (L·Lᵀ)_ij|` over all pairs of points.
    error: f64,
}

impl AxisFactor {
    /// The pivoted Cholesky factor of `exp(−(p_i − p_j)²·c)` on `points` (`c = 1/2σ²`), or
    /// `None` if it needs more than [`MAX_RANK`] columns to reach [`PIVOT_TOLERANCE`].
    pub(crate) fn new(points: &[f64], c: f64) -> Option<Self> {
        Self::to_tolerance(points, c, PIVOT_TOLERANCE)
    }

    /// [`Self::new`], stopping at a residual diagonal of `tolerance` (the tests also try coarser
    /// ones, where the residual, not the rounding, makes the bound).
    fn to_tolerance(points: &[f64], c: f64, tolerance: f64) -> Option<Self> {
        let n = points.len();
        if n == 0 {
            return None;
        }
        let mut residual = vec![1.0f64; n];
        let mut columns: Vec<Vec<f64>> = Vec::new();
        loop {
            // The first largest residual (deterministic).
            let (pivot, largest) = residual
                .iter()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (i, &d)| if d > best.1 { (i, d) } else { best });
            if largest <= tolerance {
                break;
            }
            if columns.len() == MAX_RANK.min(n) {
                return None;
            }
            let at = points[pivot];
            let mut column: Vec<f64> = points
                .iter()
                .map(|&p| {
                    let d = p - at;
                    exp_neg(-d * d * c)
                })
                .collect();
            for previous in &columns {
                let scale = previous[pivot];
                for (v, &l) in column.iter_mut().zip(previous) {
                    *v -= l * scale;
                }
            }
            let root = largest.sqrt();
            for (v, d) in column.iter_mut().zip(residual.iter_mut()) {
                *v /= root;
                *d -= *v * *v;
            }
            residual[pivot] = 0.0;
            columns.push(column);
        }
        let rank = columns.len();
        let mut by_point = vec![0.0; n * rank];
        for (a, column) in columns.iter().enumerate() {
            for (i, &v) in column.iter().enumerate() {
                by_point[i * rank + a] = v;
            }
        }
        // The residual diagonal from the finished factor, and the rounding: an entry of L·Lᵀ is
        // a sum of `rank` products whose magnitudes add up to at most ‖L[i, :]‖·‖L[j, :]‖ <= 1,
        // so it is off by at most `rank` units of rounding, and `G`'s entry (one `exp`) by one.
        let diagonal = by_point.chunks(rank.max(1)).map(|row| (1.0 - row.iter().map(|v| v * v).sum::<f64>()).abs());
        #[allow(clippy::cast_precision_loss, reason = "rank <= 64")]
        let rounding = (rank as f64 + 2.0) * (f64::EPSILON / 2.0);
        let error = diagonal.fold(0.0f64, f64::max) + rounding;
        Some(Self { rank, by_component: columns.concat(), by_point, error })
    }

    /// The number of columns of `L`.
    pub(crate) fn rank(&self) -> usize {
        self.rank
    }

    /// Point `i`'s components, `L[i, :]`.
    pub(crate) fn point(&self, i: usize) -> &[f64] {
        &self.by_point[i * self.rank..(i + 1) * self.rank]
    }

    /// Component `a` at every point, `L[:, a]`.
    pub(crate) fn component(&self, a: usize) -> &[f64] {
        let n = self.by_point.len() / self.rank.max(1);
        &self.by_component[a * n..(a + 1) * n]
    }

    /// The bound on `|G_ij − (L·Lᵀ)_ij|`.
    pub(crate) fn error(&self) -> f64 {
        self.error
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every entry of `G − L·Lᵀ`, against the bound, on lattices of several sizes and length
    /// scales, stopped at the working tolerance and at coarser ones (where a bound that missed
    /// the residual would fail).
    #[test]
    fn the_error_bound_holds_for_every_entry() {
        for (n, spacing, length) in [
            (1usize, 1.0, 1.0),
            (7, 1.0, 50.0),
            (125, 1.0, 125.0),
            (300, 0.5, 150.0),
            (400, 1.0, 40.0),
            (200, 2.0, 400.0),
        ] {
            #[allow(clippy::cast_precision_loss, reason = "small")]
            let points: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * spacing).collect();
            let c = 0.5 / (length * length);
            for tolerance in [PIVOT_TOLERANCE, 1e-10, 1e-6, 1e-3] {
                let f = AxisFactor::to_tolerance(&points, c, tolerance).expect("a long length scale has a small rank");
                assert!(f.rank() <= 40 && f.rank() >= 1, "{n} {length}: rank {}", f.rank());
                let mut worst = 0.0f64;
                for i in 0..n {
                    for j in 0..n {
                        let d = points[i] - points[j];
                        let g = exp_neg(-d * d * c);
                        let approx: f64 = f.point(i).iter().zip(f.point(j)).map(|(a, b)| a * b).sum();
                        worst = worst.max((g - approx).abs());
                    }
                    for a in 0..f.rank() {
                        assert_eq!(f.component(a)[i].to_bits(), f.point(i)[a].to_bits());
                    }
                }
                assert!(worst <= f.error(), "{n} {length} {tolerance:e}: worst {worst:e} > bound {:e}", f.error());
                // The bound is the residual's: at most the tolerance and the rounding.
                assert!(f.error() <= tolerance + 1e-14, "{n} {length} {tolerance:e}: bound {:e}", f.error());
            }
        }
    }

    #[test]
    fn a_short_length_scale_needs_more_than_the_largest_rank() {
        #[allow(clippy::cast_precision_loss, reason = "small")]
        let points: Vec<f64> = (0..1000).map(|i| i as f64 + 0.5).collect();
        assert_eq!(AxisFactor::new(&points, 0.5 / (4.0 * 4.0)), None);
        assert_eq!(AxisFactor::new(&[], 1.0), None);
    }
}
