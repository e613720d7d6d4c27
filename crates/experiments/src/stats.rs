//! Statistics for studies: mean, median, percentile bootstrap confidence intervals and the
//! Wilcoxon signed-rank test (two-sided; zero differences dropped, as scipy's default
//! `zero_method="wilcox"`; exact null distribution for n <= 50 without ties, else the normal
//! approximation with the tie correction and no continuity correction, as scipy's `"auto"`).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrawatt_nav::normal_cdf;

/// Arithmetic mean (NaN for no values).
pub fn mean(values: &[f64]) -> f64 {
    #[allow(clippy::cast_precision_loss, reason = "sample sizes are small")]
    let n = values.len() as f64;
    values.iter().sum::<f64>() / n
}

/// Median (NaN for no values).
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// The percentile bootstrap confidence interval of the mean: `resamples` resamples with
/// replacement drawn by ChaCha8 from `seed`, the `(1 − level)/2` and `(1 + level)/2` quantiles
/// of their means (nearest rank).
pub fn bootstrap_mean_ci(values: &[f64], level: f64, resamples: usize, seed: u64) -> (f64, f64) {
    if values.is_empty() || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = values.len();
    let mut means: Vec<f64> =
        (0..resamples).map(|_| mean(&(0..n).map(|_| values[rng.random_range(0..n)]).collect::<Vec<_>>())).collect();
    means.sort_by(f64::total_cmp);
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "indices")]
    let at = |q: f64| means[((q * resamples as f64).floor() as usize).min(resamples - 1)];
    (at((1.0 - level) / 2.0), at((1.0 + level) / 2.0))
}

/// The result of a Wilcoxon signed-rank test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wilcoxon {
    /// `min(W+, W−)` over the non-zero differences.
    pub statistic: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Number of non-zero differences.
    pub n: usize,
}

/// Two-sided Wilcoxon signed-rank test of paired differences against zero.
pub fn wilcoxon(differences: &[f64]) -> Wilcoxon {
    let mut d: Vec<f64> = differences.iter().copied().filter(|v| *v != 0.0 && v.is_finite()).collect();
    let n = d.len();
    if n == 0 {
        return Wilcoxon { statistic: 0.0, p_value: 1.0, n };
    }
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    // Average ranks over ties of |d|.
    let mut ranks = vec![0.0; n];
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        // Exact ties of |d| share a rank (bit equality: the test's definition of a tie).
        while j + 1 < n && d[j + 1].abs().to_bits() == d[i].abs().to_bits() {
            j += 1;
        }
        #[allow(clippy::cast_precision_loss, reason = "small")]
        let (avg, t) = ((i + j) as f64 / 2.0 + 1.0, (j - i + 1) as f64);
        for r in &mut ranks[i..=j] {
            *r = avg;
        }
        tie_term += t * t * t - t;
        i = j + 1;
    }
    let w_plus: f64 = d.iter().zip(&ranks).filter(|(v, _)| **v > 0.0).map(|(_, r)| r).sum();
    #[allow(clippy::cast_precision_loss, reason = "small")]
    let nf = n as f64;
    let total = nf * (nf + 1.0) / 2.0;
    let statistic = w_plus.min(total - w_plus);
    let p_value = if n <= 50 && tie_term == 0.0 {
        exact_p(n, statistic)
    } else {
        let mean = total / 2.0;
        let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term / 48.0;
        let z = (statistic - mean) / var.sqrt();
        (2.0 * normal_cdf(z)).min(1.0)
    };
    Wilcoxon { statistic, p_value, n }
}

/// Exact two-sided p-value: `2·P(W <= t)` under the null, by counting subsets of ranks 1..=n.
#[allow(clippy::cast_possible_wrap, reason = "n <= 50 for the exact test")]
fn exact_p(n: usize, t: f64) -> f64 {
    let max = n * (n + 1) / 2;
    let mut counts = vec![0f64; max + 1];
    counts[0] = 1.0;
    for r in 1..=n {
        for s in (r..=max).rev() {
            counts[s] += counts[s - r];
        }
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "t is a whole rank sum here")]
    let t = t.floor() as usize;
    let below: f64 = counts[..=t.min(max)].iter().sum();
    #[allow(clippy::cast_possible_truncation, reason = "n <= 50")]
    let all = 2f64.powi(n as i32);
    (2.0 * below / all).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::relative_eq;

    /// Expected values from scipy 1.17.1 `scipy.stats.wilcoxon(d)` (default arguments).
    #[test]
    fn wilcoxon_matches_scipy() {
        let w = wilcoxon(&[1.2, -0.5, 3.1, 2.2, 0.7, -1.1, 4.0, 2.5]);
        assert!(
            (w.statistic - 4.0).abs() < 1e-12 && relative_eq!(w.p_value, 0.054_687_5, max_relative = 1e-12),
            "{w:?}"
        );
        let w = wilcoxon(&[0.3, -0.1, 0.4, 0.5, 0.2, 0.6, -0.7, 0.8, 0.9, 1.0, 1.1, 1.2]);
        assert!(
            (w.statistic - 8.0).abs() < 1e-12 && relative_eq!(w.p_value, 0.012_207_031_25, max_relative = 1e-12),
            "{w:?}"
        );
        // n = 80 > 50: normal approximation.
        let d: Vec<f64> = (0..80).map(|i| f64::from((i * 7919) % 1000) / 500.0 - 0.8).collect();
        let w = wilcoxon(&d);
        assert!(
            (w.statistic - 1039.0).abs() < 1e-9
                && relative_eq!(w.p_value, 0.005_325_713_784_640_156, max_relative = 1e-9),
            "{w:?}"
        );
        // Ties and zeros (4 zeros dropped).
        let d: Vec<f64> =
            (0..70).map(|i| ((f64::from((i * 7919) % 1000) / 500.0 - 0.9) * 10.0).round() / 10.0).collect();
        let w = wilcoxon(&d);
        assert!(
            (w.statistic - 860.5).abs() < 1e-9
                && relative_eq!(w.p_value, 0.117_082_980_605_726_26, max_relative = 1e-9),
            "{w:?}"
        );
        assert_eq!(w.n, 66);
        // n = 30 with ties: normal approximation with the tie correction.
        let d: Vec<f64> = (0..30).map(|i| f64::from((i * 31) % 17) - 7.5).collect();
        let w = wilcoxon(&d);
        assert!(
            (w.statistic - 203.0).abs() < 1e-9 && relative_eq!(w.p_value, 0.543_333_869_723_746, max_relative = 1e-9),
            "{w:?}"
        );
        assert!((wilcoxon(&[0.0, 0.0]).p_value - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bootstrap_known_cases() {
        assert_eq!(bootstrap_mean_ci(&[3.0; 7], 0.95, 500, 1), (3.0, 3.0));
        // Two values {0, 1}: resampled means are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4, so
        // the 2.5% and 97.5% quantiles are 0 and 1.
        let (lo, hi) = bootstrap_mean_ci(&[0.0, 1.0], 0.95, 4000, 2);
        assert!(lo.abs() < 1e-15 && (hi - 1.0).abs() < 1e-15, "({lo}, {hi})");
        // A 40% interval of the same: the 30% and 70% quantiles both fall on 0.5.
        let (lo, hi) = bootstrap_mean_ci(&[0.0, 1.0], 0.4, 4000, 2);
        assert!((lo - 0.5).abs() < 1e-15 && (hi - 0.5).abs() < 1e-15, "({lo}, {hi})");
        let v: Vec<f64> = (0..50).map(f64::from).collect();
        let (lo, hi) = bootstrap_mean_ci(&v, 0.95, 2000, 3);
        assert!(lo < 24.5 && 24.5 < hi && hi - lo < 20.0, "({lo}, {hi})");
        assert_eq!(bootstrap_mean_ci(&v, 0.95, 2000, 3), (lo, hi), "seeded");
        assert!((median(&[3.0, 1.0, 2.0]) - 2.0).abs() < 1e-15 && (median(&[4.0, 1.0, 2.0, 3.0]) - 2.5).abs() < 1e-15);
    }
}
