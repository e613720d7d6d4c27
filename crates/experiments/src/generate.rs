//! Ground truth generated from a seeded description: a level per class times a smooth random
//! variation, `e(x, y) = level[c(x, y)] · (1 + variation · f(x, y))`, where `f` is white noise
//! (ChaCha8, seeded) blurred by a separable Gaussian of std `length_scale_m` and normalised to
//! zero mean and unit standard deviation over the map.

use std::collections::BTreeMap;

use anyhow::{Result, bail};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;
use terrawatt_energy::EnergyGrid;
use terrawatt_terrain::{Grid, TerrainMap};

/// The description of a generated ground truth.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratedTruth {
    /// Unit-distance cost of each class, J/m (every passable class of the map needs one).
    pub levels: BTreeMap<u16, f64>,
    /// Relative amplitude of the smooth variation (e.g. 0.05 for ±5% at one std).
    #[serde(default)]
    pub variation: f64,
    /// Length scale of the variation, metres.
    #[serde(default = "default_length_scale_m")]
    pub length_scale_m: f64,
    /// Seed of the variation.
    #[serde(default)]
    pub seed: u64,
}

fn default_length_scale_m() -> f64 {
    6.0
}

impl GeneratedTruth {
    /// The ground truth over `map` (impassable classes are `inf`); every value is clamped at 0.
    pub fn generate(&self, map: &TerrainMap) -> Result<EnergyGrid> {
        if !(self.variation.is_finite() && self.variation >= 0.0) {
            bail!("variation must be a finite number >= 0, got {}", self.variation);
        }
        if !(self.length_scale_m.is_finite() && self.length_scale_m > 0.0 && self.length_scale_m <= 1e9) {
            bail!("length_scale_m must be a number in (0, 1e9] m, got {}", self.length_scale_m);
        }
        if self.variation > 1e6 {
            bail!("variation must be at most 1e6, got {}", self.variation);
        }
        for (c, &v) in &self.levels {
            if !(v.is_finite() && (0.0..=1e6).contains(&v)) {
                bail!("levels: class {c} has level {v}; levels must be J/m in [0, 1e6]");
            }
        }
        let field = smooth_field(map.width(), map.height(), self.length_scale_m / map.cell_size_m(), self.seed);
        let mut out = Vec::with_capacity(field.len());
        for (class, f) in map.classes().as_slice().iter().zip(field) {
            if map.impassable_classes().contains(class) {
                out.push(f64::INFINITY);
                continue;
            }
            let Some(&level) = self.levels.get(&class.0) else {
                bail!("levels: class {class} occurs in the map but has no level");
            };
            out.push((level * (1.0 + self.variation * f)).max(0.0));
        }
        Ok(EnergyGrid::new(Grid::from_vec(map.width(), map.height(), out)?)?)
    }
}

/// Zero-mean, unit-std smooth field: seeded white noise blurred by a Gaussian of `sigma_cells`.
#[allow(
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_sign_loss,
    reason = "map sides and blur radii are below the cell limit (2^24), far inside isize and exact in f64"
)]
fn smooth_field(width: usize, height: usize, sigma_cells: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut a: Vec<f64> = (0..width * height).map(|_| StandardNormal.sample(&mut rng)).collect();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a small positive radius")]
    // Beyond the map's longest side no weight meets a cell, so the radius is capped there (the
    // blur is the same, and a huge length scale does not allocate a huge kernel).
    let radius = (3.0 * sigma_cells).ceil().clamp(1.0, width.max(height) as f64) as usize;
    #[allow(clippy::cast_precision_loss, reason = "small offsets")]
    let kernel: Vec<f64> = (0..=2 * radius)
        .map(|k| {
            let d = k as f64 - radius as f64;
            (-d * d / (2.0 * sigma_cells * sigma_cells)).exp()
        })
        .collect();
    let blur = |src: &[f64], n: usize, stride: usize, count: usize, step: usize| -> Vec<f64> {
        let mut out = vec![0.0; src.len()];
        for line in 0..count {
            for i in 0..n {
                let (mut acc, mut wsum) = (0.0, 0.0);
                for (k, w) in kernel.iter().enumerate() {
                    let j = i as isize + k as isize - radius as isize;
                    if j >= 0 && (j as usize) < n {
                        acc += w * src[line * step + j as usize * stride];
                        wsum += w;
                    }
                }
                out[line * step + i * stride] = acc / wsum;
            }
        }
        out
    };
    a = blur(&a, width, 1, height, width);
    a = blur(&a, height, width, width, 1);
    #[allow(clippy::cast_precision_loss, reason = "cell counts are far below 2^52")]
    let n = a.len() as f64;
    let mean = a.iter().sum::<f64>() / n;
    let std = (a.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt();
    a.iter().map(|v| if std > 0.0 { (v - mean) / std } else { 0.0 }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrawatt_terrain::ClassId;

    fn map() -> TerrainMap {
        let classes = Grid::from_vec(30, 20, (0..600).map(|i| ClassId(u16::from(i % 30 >= 15))).collect()).unwrap();
        TerrainMap::new(classes, 1.0).unwrap()
    }

    #[test]
    #[allow(
        clippy::cast_precision_loss,
        reason = "map sides and blur radii are below the cell limit (2^24), far inside isize and exact in f64"
    )]
    fn levels_and_variation() {
        let g = GeneratedTruth { levels: [(0, 40.0), (1, 80.0)].into(), variation: 0.05, length_scale_m: 4.0, seed: 3 };
        let e = g.generate(&map()).unwrap();
        let left: Vec<f64> = e.as_slice().iter().enumerate().filter(|(i, _)| i % 30 < 15).map(|(_, v)| *v).collect();
        let mean = left.iter().sum::<f64>() / left.len() as f64;
        assert!((mean - 40.0).abs() < 2.0, "{mean}");
        assert!(left.iter().all(|v| (30.0..50.0).contains(v)));
        assert_eq!(e, g.generate(&map()).unwrap(), "seeded");
        let other = GeneratedTruth { seed: 4, ..g.clone() }.generate(&map()).unwrap();
        assert_ne!(e, other);
        let flat = GeneratedTruth { variation: 0.0, ..g }.generate(&map()).unwrap();
        assert!(flat.as_slice().iter().all(|&v| v.to_bits() == 40f64.to_bits() || v.to_bits() == 80f64.to_bits()));
    }

    #[test]
    fn the_blur_radius_is_capped_at_the_map() {
        // 1e9 m aborted in the kernel allocation before.
        let g = GeneratedTruth { levels: [(0, 40.0), (1, 80.0)].into(), variation: 0.05, length_scale_m: 1e9, seed: 3 };
        let t0 = std::time::Instant::now();
        let e = g.generate(&map()).unwrap();
        assert!(e.as_slice().iter().all(|v| v.is_finite()));
        assert!(t0.elapsed().as_secs() < 5);
        assert!(GeneratedTruth { length_scale_m: 1e300, ..g }.generate(&map()).is_err());
    }

    #[test]
    fn missing_or_bad_levels_are_rejected() {
        let g = GeneratedTruth { levels: [(0, 40.0)].into(), variation: 0.0, length_scale_m: 4.0, seed: 0 };
        assert!(g.generate(&map()).unwrap_err().to_string().contains("class 1"));
        let g =
            GeneratedTruth { levels: [(0, 40.0), (1, f64::NAN)].into(), variation: 0.0, length_scale_m: 4.0, seed: 0 };
        assert!(g.generate(&map()).is_err());
    }
}
