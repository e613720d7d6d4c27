//! The unit-distance energy cost of every cell.

#[cfg(feature = "io")]
use std::path::Path;

#[cfg(feature = "random")]
use rand::{RngExt, SeedableRng};
#[cfg(feature = "random")]
use rand_chacha::ChaCha8Rng;
use terrawatt_terrain::{Cell, Grid, TerrainMap, ValueProblem, ndarray};

use crate::EnergyError;

/// Unit-distance energy cost of driving across each cell on flat ground, J/m.
/// `inf` marks an impassable cell; every other value is finite and `>= 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyGrid {
    costs: Grid<f64>,
}

/// The largest finite energy per metre accepted anywhere (costs, measurements, GP means),
/// J/m: `1e12`. Far above any robot's (a Husky spends ~10²–10³ J/m), and low enough that a sum
/// over any path of a map within the cell limit stays finite and precise.
pub const MAX_ENERGY_J_PER_M: f64 = 1e12;

/// Parses one value of an energy CSV grid: a number in `[0, 1e12]`, or `inf` (impassable).
/// NaN, negative values (including `-inf`) and finite values above [`MAX_ENERGY_J_PER_M`] are
/// rejected.
pub fn parse_energy(text: &str) -> Result<f64, ValueProblem> {
    energy_from_array(terrawatt_terrain::Number::Float(terrawatt_terrain::parse_number(text)?))
}

/// An energy per metre from an array element: the rules of [`parse_energy`] (which parses the
/// text and comes here).
pub fn energy_from_array(n: terrawatt_terrain::Number) -> Result<f64, ValueProblem> {
    let v = n.to_f64()?;
    if v.is_nan() {
        Err(ValueProblem::NaN)
    } else if v < 0.0 {
        Err(ValueProblem::Negative)
    } else if v.is_finite() && v > MAX_ENERGY_J_PER_M {
        Err(ValueProblem::AboveMax(MAX_ENERGY_J_PER_M))
    } else {
        Ok(v)
    }
}

/// Energy per metre, J/m (member `energy_j_per_m` of a `.npz`): `[0, 1e12]` or `inf`.
pub const ENERGY_RULE: terrawatt_terrain::ValueRule<f64> =
    terrawatt_terrain::ValueRule { text: parse_energy, array: energy_from_array, member: "energy_j_per_m" };

impl EnergyGrid {
    /// An energy grid from costs in J/m; fails on NaN or negative values, naming the cell.
    pub fn new(costs: Grid<f64>) -> Result<Self, EnergyError> {
        // The common case in one branch-free pass (NaN fails `>= 0`); the loop below finds
        // and names the first bad cell.
        let ok = |v: f64| v >= 0.0 && (v <= MAX_ENERGY_J_PER_M || v == f64::INFINITY);
        if costs.as_slice().iter().fold(true, |all, &v| all & ok(v)) {
            return Ok(Self { costs });
        }
        for (cell, &value) in costs.iter_cells() {
            if value.is_nan() {
                return Err(EnergyError::NaNCost { cell });
            }
            if value < 0.0 {
                return Err(EnergyError::NegativeCost { cell, value });
            }
            if value.is_finite() && value > MAX_ENERGY_J_PER_M {
                return Err(EnergyError::CostTooLarge { cell, value });
            }
        }
        Ok(Self { costs })
    }

    /// An energy grid of `width × height` cells from their costs in row-major order, taken and
    /// checked in one pass (the online loop makes one of a million cells at every replan); the
    /// rules and errors of [`Self::new`], and the grid's error if the count is not
    /// `width × height`.
    pub fn from_values(width: usize, height: usize, costs: impl IntoIterator<Item = f64>) -> Result<Self, EnergyError> {
        let ok = |v: f64| v >= 0.0 && (v <= MAX_ENERGY_J_PER_M || v == f64::INFINITY);
        let mut all = true;
        #[allow(clippy::manual_inspect, reason = "`map` keeps a slice iterator's exact length, so one allocation")]
        let values: Vec<f64> = costs
            .into_iter()
            .map(|v| {
                all &= ok(v);
                v
            })
            .collect();
        let costs = Grid::from_vec(width, height, values)?;
        if all { Ok(Self { costs }) } else { Self::new(costs) }
    }

    /// The same costs with `cells` made impassable (`inf`).
    #[must_use]
    pub fn with_impassable_cells(mut self, cells: impl IntoIterator<Item = Cell>) -> Self {
        for c in cells {
            if let Some(v) = self.costs.get_mut(c) {
                *v = f64::INFINITY;
            }
        }
        self
    }

    #[cfg(feature = "io")]
    /// Reads an energy grid from a headerless CSV file (J/m, `inf` = impassable).
    pub fn read_csv(path: &Path) -> Result<Self, EnergyError> {
        let costs = terrawatt_terrain::read_csv_grid(path, parse_energy)?;
        Ok(Self { costs })
    }

    /// Reads an energy grid (J/m, `inf` = impassable) from a file chosen by its extension:
    /// `.npy`, `.npz` (member `energy_j_per_m`) or a headerless CSV grid.
    #[cfg(feature = "io")]
    pub fn read(path: &Path) -> Result<Self, EnergyError> {
        let costs = terrawatt_terrain::read_grid(path, ENERGY_RULE)?;
        Ok(Self { costs })
    }

    /// An energy grid from a 2-D array of costs in J/m indexed `[y, x]` (rows × columns, row 0
    /// at the top; `inf` = impassable): without a copy when the array is in standard layout.
    /// Fails on an empty array, NaN or a negative cost, naming the cell.
    pub fn from_array(costs: ndarray::Array2<f64>) -> Result<Self, EnergyError> {
        Self::new(Grid::from_array(costs)?)
    }

    /// The costs as a 2-D array view indexed `[y, x]`, without a copy.
    pub fn view(&self) -> ndarray::ArrayView2<'_, f64> {
        self.costs.view()
    }

    /// Every cell costs `cost_j_per_m`.
    pub fn uniform(width: usize, height: usize, cost_j_per_m: f64) -> Result<Self, EnergyError> {
        Self::new(Grid::filled(width, height, cost_j_per_m)?)
    }

    #[cfg(feature = "random")]
    /// A synthetic grid with independent costs drawn uniformly from `[low, high)` J/m by a
    /// ChaCha8 generator seeded with `seed`: the input of the search benchmarks and of
    /// `cargo xtask gen-grid`, so that peers can be measured on the same graph.
    pub fn random_uniform(width: usize, height: usize, low: f64, high: f64, seed: u64) -> Result<Self, EnergyError> {
        if !(low.is_finite() && high.is_finite() && 0.0 <= low && low < high) {
            return Err(EnergyError::BadParameter { field: "cost range", what: "0 <= low < high, finite", value: low });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = width.checked_mul(height).unwrap_or(0);
        let cells = (0..n).map(|_| rng.random_range(low..high)).collect();
        Self::new(Grid::from_vec(width, height, cells)?)
    }

    /// Sets every cell whose class the map marks impassable to `inf`. The map must have the
    /// grid's shape.
    pub fn with_impassable_classes(mut self, map: &TerrainMap) -> Result<Self, EnergyError> {
        map.classes().check_same_shape(&self.costs, "energy")?;
        for (cost, class) in self.costs.as_mut_slice().iter_mut().zip(map.classes().as_slice()) {
            if map.impassable_classes().contains(class) {
                *cost = f64::INFINITY;
            }
        }
        Ok(self)
    }

    /// The costs, J/m.
    pub fn grid(&self) -> &Grid<f64> {
        &self.costs
    }

    /// The costs, J/m, row-major.
    pub fn as_slice(&self) -> &[f64] {
        self.costs.as_slice()
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.costs.width()
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.costs.height()
    }

    /// The cost of `cell` in J/m, or `None` outside the grid.
    pub fn cost_j_per_m(&self, cell: Cell) -> Option<f64> {
        self.costs.get(cell).copied()
    }

    /// Whether `cell` is inside the grid with a finite cost.
    pub fn is_passable(&self, cell: Cell) -> bool {
        self.cost_j_per_m(cell).is_some_and(f64::is_finite)
    }

    /// The smallest finite cost, or `None` if every cell is impassable.
    pub fn min_passable_cost_j_per_m(&self) -> Option<f64> {
        self.as_slice().iter().copied().filter(|c| c.is_finite()).reduce(f64::min)
    }
}

impl From<EnergyGrid> for Grid<f64> {
    fn from(g: EnergyGrid) -> Self {
        g.costs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrawatt_terrain::{ClassId, TerrainError};

    fn check(text: &str, expected: Result<f64, ValueProblem>) {
        assert_eq!(parse_energy(text), expected, "{text:?}");
    }

    #[test]
    fn energy_values() {
        check("0", Ok(0.0));
        check("42.5", Ok(42.5));
        check("inf", Ok(f64::INFINITY));
        check("nan", Err(ValueProblem::NaN));
        check("-1", Err(ValueProblem::Negative));
        check("-inf", Err(ValueProblem::Negative));
        check("x", Err(ValueProblem::NotNumeric));
    }

    /// `from_values` is `new` over the same values: the same grid, or the same error for the
    /// same cell, whichever value is bad and wherever.
    #[test]
    fn from_values_is_new_in_one_pass() {
        let bad = [f64::NAN, -1.0, f64::NEG_INFINITY, 2e12, 0.0, f64::INFINITY, MAX_ENERGY_J_PER_M];
        for (w, h) in [(1, 1), (3, 2), (7, 5)] {
            for k in 0..w * h {
                for &v in &bad {
                    let values: Vec<f64> = (0..w * h).map(|i| if i == k { v } else { 3.0 }).collect();
                    let a = EnergyGrid::from_values(w, h, values.iter().copied());
                    let b = EnergyGrid::new(Grid::from_vec(w, h, values).unwrap());
                    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{w}x{h}, {v} at {k}");
                }
            }
        }
        let empty = EnergyGrid::from_values(0, 3, []);
        assert!(matches!(empty, Err(EnergyError::Terrain(TerrainError::EmptyGrid { .. }))), "{empty:?}");
        let short = EnergyGrid::from_values(3, 3, [1.0; 8]);
        assert!(matches!(short, Err(EnergyError::Terrain(TerrainError::CellCount { found: 8, .. }))), "{short:?}");
        assert!(EnergyGrid::from_values(usize::MAX, 3, [1.0]).is_err(), "too many cells is an error, not a panic");
    }

    #[test]
    fn in_memory_validation_names_cell() {
        let mut g = Grid::filled(3, 3, 1.0).unwrap();
        g.as_mut_slice()[5] = -2.0;
        let e = EnergyGrid::new(g.clone()).unwrap_err();
        assert!(matches!(e, EnergyError::NegativeCost { cell: Cell { x: 2, y: 1 }, .. }), "{e}");
        g.as_mut_slice()[5] = f64::NAN;
        assert!(matches!(EnergyGrid::new(g).unwrap_err(), EnergyError::NaNCost { .. }));
    }

    #[test]
    fn file_errors_name_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.csv");
        std::fs::write(&p, "1,2\n3,nan\n").unwrap();
        let e = EnergyGrid::read_csv(&p).unwrap_err();
        assert!(
            matches!(
                e,
                EnergyError::Terrain(TerrainError::BadValue { line: 2, column: 2, problem: ValueProblem::NaN, .. })
            ),
            "{e}"
        );
        assert!(e.to_string().contains("e.csv line 2, column 2"), "{e}");
    }

    #[test]
    fn impassable_classes_become_inf() {
        let classes = Grid::from_vec(2, 1, vec![ClassId(0), ClassId(3)]).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap().with_impassable([ClassId(3)]);
        let g = EnergyGrid::uniform(2, 1, 5.0).unwrap().with_impassable_classes(&map).unwrap();
        assert!(g.is_passable(Cell::new(0, 0)));
        assert!(!g.is_passable(Cell::new(1, 0)));
        let wrong = EnergyGrid::uniform(3, 1, 5.0).unwrap().with_impassable_classes(&map).unwrap_err();
        assert!(matches!(wrong, EnergyError::Terrain(TerrainError::SizeMismatch { layer: "energy", .. })));
    }

    #[test]
    fn random_grid_is_seeded() {
        let a = EnergyGrid::random_uniform(10, 7, 1.0, 100.0, 3).unwrap();
        let b = EnergyGrid::random_uniform(10, 7, 1.0, 100.0, 3).unwrap();
        let c = EnergyGrid::random_uniform(10, 7, 1.0, 100.0, 4).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.as_slice().iter().all(|&v| (1.0..100.0).contains(&v)));
    }
}
