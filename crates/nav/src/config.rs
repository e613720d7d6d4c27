//! The GP configuration file (interfaces.md).

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::NavError;

/// Which kernel the estimator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum KernelKind {
    /// One GP per terrain class (block-diagonal kernel): "ours".
    PerClass,
    /// One kernel over distance for all cells, classes ignored: the local planner's model.
    DistanceOnly,
}

/// How the GP is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Approximation {
    /// The exact GP (the reference; O(n²) memory per class, O(n²) per cell for the variance).
    #[default]
    Exact,
    /// The reduced-rank GP of Laplacian eigenfunctions over the map's rectangle
    /// ([`terrawatt_gp::ReducedRankGp`]): memory and update cost independent of the number of
    /// measurements, the variance over a million cells in a fraction of a second; `basis_per_axis`
    /// eigenfunctions along x and y (default: chosen from each class's length scale,
    /// [`terrawatt_gp::Basis::for_kernel`]). No hyperparameter fitting.
    ReducedRank {
        /// Eigenfunctions along x and along y.
        #[serde(default)]
        basis_per_axis: Option<(usize, usize)>,
    },
}

/// Prior hyperparameters of one class (or of every class, as `default`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassPrior {
    /// Prior mean `μ`, J/m.
    pub mean: f64,
    /// Signal std `σ_f`, J/m.
    pub signal_std: f64,
    /// Length scale `σ_d`, metres.
    pub length_scale_m: f64,
    /// Class-offset std `σ_b`, J/m (default 0: the paper's kernel).
    #[serde(default)]
    pub offset_std: f64,
}

impl From<ClassPrior> for terrawatt_gp::Hyperparameters {
    fn from(p: ClassPrior) -> Self {
        terrawatt_gp::Hyperparameters {
            mean: p.mean,
            signal_std: p.signal_std,
            length_scale_m: p.length_scale_m,
            offset_std: p.offset_std,
        }
    }
}

/// The GP configuration:
///
/// ```ron
/// (
///     kernel: PerClass,
///     noise_std: 1.0,
///     default: (mean: 40.0, signal_std: 5.0, length_scale_m: 10.0, offset_std: 0.0),
///     classes: { 2: (mean: 45.0, signal_std: 3.0, length_scale_m: 8.0, offset_std: 0.0) },
///     approximation: Exact, // or ReducedRank(basis_per_axis: Some((40, 40))), or ReducedRank()
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpConfig {
    /// Per-class or distance-only.
    pub kernel: KernelKind,
    /// Measurement noise std `σ_ε`, J/m (> 0).
    pub noise_std: f64,
    /// Hyperparameters of every class without an override.
    pub default: ClassPrior,
    /// Per-class overrides (PerClass only).
    #[serde(default)]
    pub classes: BTreeMap<u16, ClassPrior>,
    /// Exact (default) or reduced-rank.
    #[serde(default)]
    pub approximation: Approximation,
}

impl GpConfig {
    /// Parses and validates a RON config; errors give the line and column.
    pub fn from_ron_str(text: &str) -> Result<Self, NavError> {
        let config: GpConfig = ron::from_str(text)?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value: `noise_std > 0`, each length scale `> 0`, stds `>= 0`, finite means,
    /// and no per-class overrides with `DistanceOnly`.
    pub fn validate(&self) -> Result<(), NavError> {
        let check = |field: String, p: &ClassPrior| {
            terrawatt_gp::Hyperparameters::from(*p).validate().map_err(|source| NavError::ConfigPrior { field, source })
        };
        if !(self.noise_std.is_finite() && self.noise_std > 0.0 && self.noise_std <= terrawatt_gp::MAX_STD) {
            return Err(NavError::ConfigNoise(self.noise_std));
        }
        check("default".into(), &self.default)?;
        for (class, p) in &self.classes {
            check(format!("classes[{class}]"), p)?;
        }
        if self.kernel == KernelKind::DistanceOnly && !self.classes.is_empty() {
            return Err(NavError::ConfigOverridesWithoutClasses);
        }
        Ok(())
    }

    /// The prior of a class.
    pub fn prior(&self, class: u16) -> ClassPrior {
        match self.kernel {
            KernelKind::PerClass => self.classes.get(&class).copied().unwrap_or(self.default),
            KernelKind::DistanceOnly => self.default,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r"(
        kernel: PerClass,        // or DistanceOnly
        noise_std: 1.0,
        default: (mean: 40.0, signal_std: 5.0, length_scale_m: 10.0, offset_std: 0.0),
        classes: {
            2: (mean: 45.0, signal_std: 3.0, length_scale_m: 8.0, offset_std: 0.0),
        },
    )";

    #[test]
    fn parses_the_interface_example() {
        let c = GpConfig::from_ron_str(EXAMPLE).unwrap();
        assert_eq!(c.kernel, KernelKind::PerClass);
        assert!((c.prior(2).mean - 45.0).abs() < 1e-12);
        assert!((c.prior(7).mean - 40.0).abs() < 1e-12);
        let short = GpConfig::from_ron_str(
            "(kernel: DistanceOnly, noise_std: 2.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0))",
        )
        .unwrap();
        assert!(short.prior(2).offset_std.abs() < 1e-12);
    }

    fn check_rejected(text: &str, needle: &str) {
        let e = GpConfig::from_ron_str(text).unwrap_err().to_string();
        assert!(e.contains(needle), "{text}: {e}");
    }

    #[test]
    fn rejects_bad_configs() {
        let with = |s: &str| EXAMPLE.replace("length_scale_m: 8.0", s);
        check_rejected(&with("length_scale_m: 0.0"), "classes[2]: GP hyperparameter length_scale_m");
        check_rejected(&with("length_scale_m: -3.0"), "length_scale_m");
        check_rejected(&EXAMPLE.replace("noise_std: 1.0", "noise_std: 0.0"), "noise_std must be finite, > 0");
        check_rejected(&EXAMPLE.replace("noise_std: 1.0", "noise_std: -1.0"), "noise_std");
        // Values whose squares overflow, or whose jitter loop would never end.
        check_rejected(&EXAMPLE.replace("noise_std: 1.0", "noise_std: 1.5e154"), "at most 1e12");
        check_rejected(&EXAMPLE.replace("signal_std: 5.0", "signal_std: 1e200"), "signal_std must be in [0, 1e12]");
        check_rejected(&with("length_scale_m: 1e300"), "length_scale_m must be in [1e-6, 1e9]");
        check_rejected(&EXAMPLE.replace("mean: 40.0", "mean: 1e308"), "mean must be finite");
        check_rejected(&EXAMPLE.replace("PerClass", "Matern"), "Matern");
        check_rejected(
            &EXAMPLE.replace("kernel: PerClass,", "kernel: DistanceOnly,"),
            "only meaningful with kernel: PerClass",
        );
        check_rejected(&EXAMPLE.replace("signal_std: 5.0", "signal_sd: 5.0"), "signal_sd");
        check_rejected("(kernel: PerClass, noise_std: 1.0,\n default: (mean: 40.0 signal_std: 5.0))", "2:");
    }

    #[test]
    fn the_approximation_is_exact_unless_said() {
        let base = "kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 10.0)";
        let parse = |extra: &str| GpConfig::from_ron_str(&format!("({base}{extra})"));
        assert_eq!(parse("").unwrap().approximation, Approximation::Exact);
        assert_eq!(
            parse(", approximation: ReducedRank()").unwrap().approximation,
            Approximation::ReducedRank { basis_per_axis: None }
        );
        assert_eq!(
            parse(", approximation: ReducedRank(basis_per_axis: Some((40, 30)))").unwrap().approximation,
            Approximation::ReducedRank { basis_per_axis: Some((40, 30)) }
        );
        assert!(parse(", approximation: LowRank").is_err());
        assert!(parse(", approximation: ReducedRank(basis: 3)").is_err());
    }
}
