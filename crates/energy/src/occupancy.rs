//! Energy per metre as ROS occupancy values, for Nav2 (docs/ros2.md).
//!
//! Nav2's static costmap layer turns an `OccupancyGrid` value `v` into a cost: `v ≥
//! lethal_cost_threshold` (100 by default) is lethal (254), `−1` is unknown (255), and with
//! `trinary_costmap: false` any other value becomes `⌊v/100 · 254⌋` (0–251). So an energy map
//! reaches a Nav2 planner as values `0..=99` linear in J/m between two bounds, and impassable
//! cells as `100`:
//!
//! `v = round((e − lo)/(hi − lo) · 99)`, clamped to `0..=99` (`0` everywhere when `hi = lo`);
//! `e ≈ lo + v/99 · (hi − lo)`, within half a step, `(hi − lo)/198`.

use terrawatt_terrain::Grid;

use crate::EnergyError;

/// The `OccupancyGrid` value of an impassable cell: lethal in Nav2's static layer.
pub const LETHAL: u8 = 100;

/// The largest value of a passable cell.
pub const MAX_FREE: u8 = 99;

/// The linear map between J/m and occupancy values `0..=99`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OccupancyScale {
    /// J/m of value 0.
    pub lo_j_per_m: f64,
    /// J/m of value 99.
    pub hi_j_per_m: f64,
}

impl OccupancyScale {
    /// The scale from the least to the largest finite value of `grid` (`None` if none is
    /// finite).
    pub fn spanning(grid: &Grid<f64>) -> Option<Self> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in grid.as_slice() {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        lo.is_finite().then_some(Self { lo_j_per_m: lo, hi_j_per_m: hi })
    }

    /// A scale from `lo` to `hi` J/m: both finite, `lo ≤ hi`.
    pub fn new(lo_j_per_m: f64, hi_j_per_m: f64) -> Result<Self, EnergyError> {
        if !(lo_j_per_m.is_finite() && hi_j_per_m.is_finite() && lo_j_per_m <= hi_j_per_m) {
            return Err(EnergyError::BadRange { lo: lo_j_per_m, hi: hi_j_per_m });
        }
        Ok(Self { lo_j_per_m, hi_j_per_m })
    }

    /// The value of `e` J/m: `0..=99` for finite `e` (clamped outside the range), [`LETHAL`] for
    /// `+inf` (impassable). NaN has no value.
    pub fn value(&self, e: f64) -> Option<u8> {
        if e == f64::INFINITY {
            return Some(LETHAL);
        }
        if !e.is_finite() {
            return None;
        }
        let span = self.hi_j_per_m - self.lo_j_per_m;
        if span <= 0.0 {
            return Some(0);
        }
        let v = ((e - self.lo_j_per_m) / span * f64::from(MAX_FREE)).round().clamp(0.0, f64::from(MAX_FREE));
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "clamped to 0..=99")]
        Some(v as u8)
    }

    /// The J/m a value stands for (`+inf` for [`LETHAL`] and above).
    pub fn energy_j_per_m(&self, v: u8) -> f64 {
        if v >= LETHAL {
            return f64::INFINITY;
        }
        self.lo_j_per_m + f64::from(v) / f64::from(MAX_FREE) * (self.hi_j_per_m - self.lo_j_per_m)
    }

    /// Every cell's value; an error names the first NaN cell.
    pub fn values(&self, grid: &Grid<f64>) -> Result<Grid<u8>, EnergyError> {
        let mut out = Vec::with_capacity(grid.len());
        for (cell, &e) in grid.iter_cells() {
            match self.value(e) {
                Some(v) => out.push(v),
                None => return Err(EnergyError::NaNCost { cell }),
            }
        }
        Ok(Grid::from_vec(grid.width(), grid.height(), out)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_linear_clamped_and_invert_within_half_a_step() {
        let s = OccupancyScale::new(20.0, 119.0).unwrap();
        assert_eq!(s.value(20.0), Some(0));
        assert_eq!(s.value(119.0), Some(99));
        assert_eq!(s.value(70.0), Some(50));
        assert_eq!((s.value(-5.0), s.value(1e6)), (Some(0), Some(99)), "clamped");
        assert_eq!(s.value(f64::INFINITY), Some(LETHAL));
        assert_eq!(s.value(f64::NAN), None);
        let mut last = 0;
        let mut e = 20.0;
        while e <= 119.0 {
            let v = s.value(e).unwrap();
            assert!(v >= last, "monotone at {e}");
            assert!((s.energy_j_per_m(v) - e).abs() <= (119.0 - 20.0) / 198.0 + 1e-12, "{e} -> {v}");
            last = v;
            e += 0.37;
        }
        assert_eq!(s.energy_j_per_m(LETHAL).to_bits(), f64::INFINITY.to_bits());
        assert_eq!(OccupancyScale::new(5.0, 5.0).unwrap().value(5.0), Some(0), "a flat map is all 0");
        assert!(OccupancyScale::new(5.0, 4.0).is_err() && OccupancyScale::new(f64::NAN, 4.0).is_err());
    }

    #[test]
    fn spanning_ignores_impassable_cells_and_values_name_a_nan_cell() {
        let g = Grid::from_vec(3, 1, vec![10.0, f64::INFINITY, 30.0]).unwrap();
        let s = OccupancyScale::spanning(&g).unwrap();
        assert_eq!((s.lo_j_per_m.to_bits(), s.hi_j_per_m.to_bits()), (10f64.to_bits(), 30f64.to_bits()));
        assert_eq!(s.values(&g).unwrap().as_slice(), &[0, LETHAL, 99]);
        let bad = Grid::from_vec(2, 1, vec![10.0, f64::NAN]).unwrap();
        assert!(s.values(&bad).unwrap_err().to_string().contains("(1, 0)"));
        assert!(OccupancyScale::spanning(&Grid::from_vec(1, 1, vec![f64::INFINITY]).unwrap()).is_none());
    }
}
