//! Fitting hyperparameters by maximising the log marginal likelihood.

use crate::{Gp, GpError, Hyperparameters, Point};

/// The search space of [`fit_hyperparameters`]: candidate values per hyperparameter (the prior
/// mean and the noise stay fixed).
#[derive(Debug, Clone, PartialEq)]
pub struct FitGrid {
    /// Candidate signal stds, J/m.
    pub signal_std: Vec<f64>,
    /// Candidate length scales, m.
    pub length_scale_m: Vec<f64>,
    /// Candidate class-offset stds, J/m.
    pub offset_std: Vec<f64>,
}

impl FitGrid {
    /// A log-spaced default: signal std 1–64 J/m, length scale 1–`max_length_scale_m` m, offset
    /// std 0 or 1–64 J/m (factors of 2).
    pub fn default_for(max_length_scale_m: f64) -> Self {
        let powers = |lo: f64, hi: f64| {
            let mut v = Vec::new();
            let mut x = lo;
            while x <= hi * (1.0 + 1e-12) {
                v.push(x);
                x *= 2.0;
            }
            v
        };
        let mut offset = vec![0.0];
        offset.extend(powers(1.0, 64.0));
        Self {
            signal_std: powers(1.0, 64.0),
            length_scale_m: powers(1.0, max_length_scale_m.max(1.0)),
            offset_std: offset,
        }
    }
}

/// Coordinate ascent on the log marginal likelihood over `grid`, starting from `start`: each
/// pass tries every candidate of one hyperparameter with the others fixed and keeps the best;
/// at most `passes` passes, stopping early when a pass changes nothing. Each evaluation is a
/// fresh factorisation (O(n³)), so it is meant for the few hundred points of one class.
/// Returns the best hyperparameters found and their log marginal likelihood (never below the
/// start's).
pub fn fit_hyperparameters(
    points: &[Point],
    values: &[f64],
    start: Hyperparameters,
    noise_std: f64,
    grid: &FitGrid,
    passes: usize,
) -> Result<(Hyperparameters, f64), GpError> {
    let lml = |h: Hyperparameters| -> Result<f64, GpError> {
        let mut gp = Gp::new(h, noise_std)?;
        gp.add(points, values)?;
        Ok(gp.log_marginal_likelihood())
    };
    let mut best = start;
    let mut best_lml = lml(start)?;
    for _ in 0..passes {
        let before = best;
        for coordinate in 0..3 {
            let candidates = match coordinate {
                0 => &grid.signal_std,
                1 => &grid.length_scale_m,
                _ => &grid.offset_std,
            };
            for &v in candidates {
                let mut h = best;
                match coordinate {
                    0 => h.signal_std = v,
                    1 => h.length_scale_m = v,
                    _ => h.offset_std = v,
                }
                if h == best {
                    continue;
                }
                // A candidate that cannot be factorised is skipped, not fatal.
                if let Ok(l) = lml(h)
                    && l > best_lml
                {
                    best = h;
                    best_lml = l;
                }
            }
        }
        if best == before {
            break;
        }
    }
    Ok((best, best_lml))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitting_never_lowers_the_likelihood_and_finds_a_level_shift() {
        // 30 measurements of a class whose level is 20 J/m above the prior mean, little spatial
        // structure: the fit should prefer a clear offset std over the start's 0.
        let points: Vec<Point> =
            (0..30).map(|i| Point::new(f64::from(i % 6) * 3.0 + 0.5, f64::from(i / 6) * 3.0 + 0.5)).collect();
        let values: Vec<f64> = (0..30).map(|i| 70.0 + f64::from(i % 3) - 1.0).collect();
        let start = Hyperparameters { mean: 50.0, signal_std: 1.0, length_scale_m: 1.0, offset_std: 0.0 };
        let grid = FitGrid::default_for(32.0);
        let (h, l) = fit_hyperparameters(&points, &values, start, 1.0, &grid, 4).unwrap();
        let mut gp = Gp::new(start, 1.0).unwrap();
        gp.add(&points, &values).unwrap();
        assert!(l >= gp.log_marginal_likelihood());
        assert!(h.offset_std >= 8.0 || h.signal_std * h.length_scale_m >= 8.0, "{h:?}");
        assert!((h.mean - 50.0).abs() < 1e-15, "the mean stays fixed");
        assert!(grid.signal_std.contains(&h.signal_std) && grid.length_scale_m.contains(&h.length_scale_m));
    }
}
