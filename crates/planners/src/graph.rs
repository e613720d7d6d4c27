//! The 8-connected grid graph (method.md §2).
//!
//! Storage: the cost field (and elevation) is kept with a one-cell border of impassable cells
//! around it, so that the search's inner loop reaches the eight neighbours of a cell by fixed
//! index offsets with no bounds checks. "Padded" indices below refer to that storage; the
//! public API speaks row-major indices of the unpadded grid and [`Cell`]s.

use terrawatt_energy::{
    EnergyGrid, MAX_ENERGY_J_PER_M, STANDARD_GRAVITY_M_PER_S2, flat_move_energy_j, slope_move_energy_j,
};
use terrawatt_terrain::ndarray::ArrayView2;
use terrawatt_terrain::{Cell, Grid};

use crate::PlanError;
use crate::pages::Pages;

/// The eight moves `(dx, dy)`: the four straight ones first, then the diagonals.
pub(crate) const MOVES: [(isize, isize); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// An implicit 8-connected grid graph over a cost field in J/m: no edge is stored.
///
/// A move between neighbours `a → b` has length `d = cell_size_m` (straight) or
/// `cell_size_m·√2` (diagonal) and costs `(e_a + e_b)/2 · d` on flat ground, or
/// `max(0, (e_a + e_b)/2 · ℓ + m·g·(h_b − h_a))`, `ℓ = √(d² + (h_b − h_a)²)`, with an
/// elevation layer (then moves are directed). Cells with a non-finite cost are never entered,
/// and a diagonal move is allowed only when both cells sharing its corner are passable (no
/// corner cutting).
///
/// A graph can be rewritten in place where its costs changed ([`Self::rewrite_runs`]): it keeps
/// its cost bounds per 64 cells of a row and which rewrite last changed each chunk, so
/// that its own bounds and the [`Replanner`](crate::Replanner)'s pass only over what changed.
pub struct GridGraph {
    width: usize,
    height: usize,
    cell_size_m: f64,
    /// Costs with an impassable border: `(width + 2) × (height + 2)` (huge pages where the
    /// kernel gives them, as the search's arrays).
    padded_costs: Pages<f64>,
    /// Elevations with a (never used) zero border, and the robot's mass.
    gravity: Option<(Pages<f64>, f64)>,
    min_cost_j_per_m: f64,
    max_cost_j_per_m: f64,
    /// Which graph this is: new at every construction and every clone, kept by
    /// [`Self::rewrite_runs`], so that state derived from a graph (a replanner's bounds) knows
    /// whether it is still the same one.
    id: u64,
    /// How many rewrites it has had.
    version: u64,
    /// Per chunk (row-major: `row · chunks_per_row + x / CHUNK`): its finite cost bounds and the
    /// version that last changed it (0: built so).
    chunks: Vec<Chunk>,
}

/// Cells per chunk of a row, the unit in which a graph tracks its changes.
pub(crate) const CHUNK: usize = 64;

/// A chunk's smallest and largest finite cost (`inf` and `-inf` if none), and the version of
/// its graph that last changed it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chunk {
    lo: f64,
    hi: f64,
    pub(crate) changed: u64,
}

/// A fresh graph identity.
fn new_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl Clone for GridGraph {
    /// The same graph under a new identity (each copy can be rewritten on its own).
    fn clone(&self) -> Self {
        Self {
            width: self.width,
            height: self.height,
            cell_size_m: self.cell_size_m,
            padded_costs: self.padded_costs.clone(),
            gravity: self.gravity.clone(),
            min_cost_j_per_m: self.min_cost_j_per_m,
            max_cost_j_per_m: self.max_cost_j_per_m,
            id: new_id(),
            version: self.version,
            chunks: self.chunks.clone(),
        }
    }
}

impl PartialEq for GridGraph {
    /// Equal graphs: the same grid, cell size, costs and elevations, whatever their identity
    /// and history.
    fn eq(&self, other: &Self) -> bool {
        #[allow(clippy::float_cmp, reason = "equality of values, as a derived comparison has it")]
        let same = (self.width, self.height, self.cell_size_m) == (other.width, other.height, other.cell_size_m)
            && self.padded_costs == other.padded_costs
            && self.gravity == other.gravity;
        same
    }
}

impl std::fmt::Debug for GridGraph {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridGraph")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("cell_size_m", &self.cell_size_m)
            .field("padded_costs", &self.padded_costs)
            .field("gravity", &self.gravity)
            .field("min_cost_j_per_m", &self.min_cost_j_per_m)
            .field("max_cost_j_per_m", &self.max_cost_j_per_m)
            .finish_non_exhaustive()
    }
}

/// A legal move out of a cell: the neighbour's (unpadded) index and the horizontal length.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Move {
    pub(crate) to: usize,
    pub(crate) length_m: f64,
}

impl GridGraph {
    /// A flat graph over `energy` with cells of side `cell_size_m` metres.
    pub fn new(energy: &EnergyGrid, cell_size_m: f64) -> Result<Self, PlanError> {
        Self::from_view(energy.view(), cell_size_m)
    }

    /// A flat graph straight from a 2-D array of costs in J/m indexed `[y, x]` (rows × columns,
    /// row 0 at the top, `inf` = impassable; any layout), with cells of side `cell_size_m`
    /// metres. The costs are copied once, into the graph's padded storage; a NaN, negative or
    /// too large cost (above [`terrawatt_energy::MAX_ENERGY_J_PER_M`]) is refused, naming the
    /// cell.
    ///
    /// ```
    /// use terrawatt_planners::{Cell, GridGraph, dijkstra, ndarray::Array2};
    ///
    /// let mut costs = Array2::from_elem((3, 4), 10.0); // 3 rows, 4 columns, J/m
    /// costs[[1, 1]] = f64::INFINITY; // the cell (x = 1, y = 1) is impassable
    /// let graph = GridGraph::from_array(costs.view(), 0.5)?;
    /// let path = dijkstra(&graph, Cell::new(0, 0), Cell::new(3, 2))?;
    /// assert_eq!(path.cells.first(), Some(&Cell::new(0, 0)));
    /// assert!(path.cost_j > 0.0);
    /// # Ok::<(), terrawatt_planners::PlanError>(())
    /// ```
    pub fn from_array(costs: ArrayView2<'_, f64>, cell_size_m: f64) -> Result<Self, PlanError> {
        let (height, width) = costs.dim();
        if width == 0 || height == 0 {
            return Err(PlanError::EmptyGrid { width, height });
        }
        Self::build(width, height, cell_size_m, true, copy_rows(costs))
    }

    /// A flat graph whose costs in J/m are written by `row(y, cells)` for each row `y` from the
    /// top, straight into the graph's padded storage (`cells` has `width` entries, all to be
    /// overwritten; `inf` = impassable), with cells of side `cell_size_m` metres: a planning map
    /// made from another layout (a model's mean, say) in one pass, with no grid in between. Each
    /// row is checked as [`Self::from_array`] checks, just after it is written (a NaN, negative
    /// or too large cost is refused, naming the first such cell).
    ///
    /// ```
    /// use terrawatt_planners::{Cell, GridGraph, dijkstra};
    ///
    /// // 3 rows of 4 cells: 10 J/m, the middle of row 1 impassable.
    /// let graph = GridGraph::from_rows(4, 3, 0.5, |y, cells| {
    ///     for (x, c) in cells.iter_mut().enumerate() {
    ///         *c = if y == 1 && (1..3).contains(&x) { f64::INFINITY } else { 10.0 };
    ///     }
    /// })?;
    /// assert!(!graph.is_passable(Cell::new(1, 1)));
    /// assert!(dijkstra(&graph, Cell::new(0, 1), Cell::new(3, 1))?.cost_j > 15.0);
    /// assert!(GridGraph::from_rows(2, 2, 1.0, |_, cells| cells.fill(f64::NAN)).is_err());
    /// # Ok::<(), terrawatt_planners::PlanError>(())
    /// ```
    pub fn from_rows(
        width: usize,
        height: usize,
        cell_size_m: f64,
        row: impl FnMut(usize, &mut [f64]),
    ) -> Result<Self, PlanError> {
        if width == 0 || height == 0 {
            return Err(PlanError::EmptyGrid { width, height });
        }
        Self::build(width, height, cell_size_m, true, row)
    }

    /// The graph over costs already checked (an [`EnergyGrid`]'s).
    fn from_view(costs: ArrayView2<'_, f64>, cell_size_m: f64) -> Result<Self, PlanError> {
        let (height, width) = costs.dim();
        Self::build(width, height, cell_size_m, false, copy_rows(costs))
    }

    /// The graph whose row `y` `row` writes; its costs are checked if `check` (else they must
    /// have been). One pass writes the padded storage and finds both bounds, each row while it
    /// is in cache (a graph is built at every replan of a million-cell map).
    fn build(
        width: usize,
        height: usize,
        cell_size_m: f64,
        check: bool,
        mut row: impl FnMut(usize, &mut [f64]),
    ) -> Result<Self, PlanError> {
        if terrawatt_terrain::check_cell_size(cell_size_m).is_err() {
            return Err(PlanError::BadCellSize(cell_size_m));
        }
        let padded_cells = (width + 2).checked_mul(height + 2);
        if padded_cells.is_none_or(|n| n >= u32::MAX as usize) {
            return Err(PlanError::TooLarge { cells: width.saturating_mul(height) });
        }
        let mut bad = None;
        let mut chunks = Vec::with_capacity(height * width.div_ceil(CHUNK));
        let padded_costs = pad_rows(width, height, f64::INFINITY, |y, cells| {
            if bad.is_some() {
                return;
            }
            row(y, cells);
            for (k, part) in cells.chunks(CHUNK).enumerate() {
                let (all_ok, lo, hi) = finite_bounds(part, check);
                if check && !all_ok {
                    bad = part.iter().position(|&v| !cost_ok(v)).map(|x| (Cell::new(k * CHUNK + x, y), part[x]));
                    return;
                }
                chunks.push(Chunk { lo, hi, changed: 0 });
            }
        });
        if let Some((cell, value)) = bad {
            return Err(PlanError::BadCost { cell, value });
        }
        let mut graph = Self {
            width,
            height,
            cell_size_m,
            padded_costs,
            gravity: None,
            min_cost_j_per_m: f64::INFINITY,
            max_cost_j_per_m: f64::INFINITY,
            id: new_id(),
            version: 0,
            chunks,
        };
        graph.fold_bounds();
        Ok(graph)
    }

    /// The graph's cost bounds from its chunks' (exact: a minimum and a maximum are the same in
    /// any order).
    fn fold_bounds(&mut self) {
        let (lo, hi) =
            self.chunks.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| (lo.min(c.lo), hi.max(c.hi)));
        self.min_cost_j_per_m = lo;
        self.max_cost_j_per_m = if lo.is_finite() { hi } else { f64::INFINITY };
    }

    /// The same graph with the costs of `runs` rewritten: each run `(y, x_start, x_end)` is the
    /// cells `x_start..x_end` of row `y`, whose new costs in J/m `write(y, x_start, cells)`
    /// writes (every entry of `cells`, as [`Self::from_rows`]' `row` does). The rewritten cells
    /// are checked as [`Self::from_rows`] checks them; on an error the graph is consumed (it is
    /// never left half-rewritten). Its identity is kept, and so is every other cell, with no
    /// pass over them: on a map of which a fraction changed, the cost of that fraction.
    ///
    /// ```
    /// use terrawatt_planners::{Cell, GridGraph};
    ///
    /// let graph = GridGraph::from_rows(4, 3, 1.0, |_, cells| cells.fill(10.0))?;
    /// // Cells 1 and 2 of row 2 become 3 J/m.
    /// let graph = graph.rewrite_runs(&[(2, 1, 3)], |_, _, cells| cells.fill(3.0))?;
    /// assert_eq!(graph.cost_j_per_m(Cell::new(2, 2)), Some(3.0));
    /// assert_eq!(graph.min_cost_j_per_m(), 3.0);
    /// assert_eq!(graph, GridGraph::from_rows(4, 3, 1.0, |y, c| { c.fill(10.0); if y == 2 { c[1..3].fill(3.0) } })?);
    /// assert!(graph.rewrite_runs(&[(0, 0, 1)], |_, _, c| c.fill(f64::NAN)).is_err());
    /// # Ok::<(), terrawatt_planners::PlanError>(())
    /// ```
    pub fn rewrite_runs(
        mut self,
        runs: &[(usize, usize, usize)],
        mut write: impl FnMut(usize, usize, &mut [f64]),
    ) -> Result<Self, PlanError> {
        let (w, stride, per_row) = (self.width, self.stride(), self.width.div_ceil(CHUNK));
        let version = self.version + 1;
        let mut dirty = Vec::new();
        for &(y, x0, x1) in runs {
            if y >= self.height || x0 > x1 || x1 > w {
                return Err(PlanError::BadRun { y, x_start: x0, x_end: x1, width: w, height: self.height });
            }
            if x0 == x1 {
                continue;
            }
            let start = (y + 1) * stride + 1;
            write(y, x0, &mut self.padded_costs[start + x0..start + x1]);
            dirty.extend((x0 / CHUNK..=(x1 - 1) / CHUNK).map(|k| y * per_row + k));
        }
        dirty.sort_unstable();
        dirty.dedup();
        for k in dirty {
            let (first, span) = self.chunk(k);
            let part = &self.padded_costs[span];
            let (all_ok, lo, hi) = finite_bounds(part, true);
            if !all_ok {
                let x = part.iter().position(|&v| !cost_ok(v)).unwrap_or(0);
                return Err(PlanError::BadCost { cell: Cell::new(first.x + x, first.y), value: part[x] });
            }
            self.chunks[k] = Chunk { lo, hi, changed: version };
        }
        self.version = version;
        self.fold_bounds();
        Ok(self)
    }

    /// Chunk `k`'s first cell and its cells as a range of padded indices.
    pub(crate) fn chunk(&self, k: usize) -> (Cell, std::ops::Range<usize>) {
        let per_row = self.width.div_ceil(CHUNK);
        let (y, x0) = (k / per_row, (k % per_row) * CHUNK);
        let start = (y + 1) * self.stride() + 1;
        (Cell::new(x0, y), start + x0..start + (x0 + CHUNK).min(self.width))
    }

    /// Which graph this is, how many rewrites it has had, and its chunks (the last rewrite that
    /// changed each), for state derived from it.
    pub(crate) fn history(&self) -> (u64, u64, &[Chunk]) {
        (self.id, self.version, &self.chunks)
    }

    /// Which graph this is: new at every construction and clone, kept by
    /// [`Self::rewrite_runs`]. A caller that keeps what it wrote into a graph (an estimator that
    /// rewrites only what changed) tells by it that a graph handed back is the one it wrote.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Adds the gravity term: `elevation_m` (same shape as the cost field, finite metres) and
    /// the robot's mass in kg. Moves become directed.
    pub fn with_elevation(mut self, elevation_m: &Grid<f64>, mass_kg: f64) -> Result<Self, PlanError> {
        if elevation_m.shape() != (self.width, self.height) {
            return Err(PlanError::ElevationShape { expected: (self.width, self.height), found: elevation_m.shape() });
        }
        if let Some((cell, &value)) = elevation_m.iter_cells().find(|(_, h)| !h.is_finite()) {
            return Err(PlanError::BadElevation { cell, value });
        }
        if !(mass_kg.is_finite() && mass_kg >= 0.0) {
            return Err(PlanError::BadMass(mass_kg));
        }
        self.gravity = Some((pad(elevation_m.view(), 0.0), mass_kg));
        Ok(self)
    }

    /// Adds the gravity term from an elevation with nodata: a NaN height is a cell whose height
    /// is unknown, so no move into or out of it has an energy, and the cell becomes impassable
    /// (its cost `inf`); every other height must be finite. Returns the graph and the nodata
    /// cells, in row-major order. The one nodata rule of the CLI's `plan` and Python's `plan`.
    ///
    /// ```
    /// use terrawatt_planners::{Cell, Grid, GridGraph};
    ///
    /// let graph = GridGraph::from_rows(3, 2, 1.0, |_, cells| cells.fill(10.0))?;
    /// let heights = Grid::from_vec(3, 2, vec![0.0, f64::NAN, 0.5, 0.0, 0.0, 1.0]).unwrap();
    /// let (graph, nodata) = graph.with_elevation_nodata(&heights, 20.0)?;
    /// assert_eq!(nodata, vec![Cell::new(1, 0)]);
    /// assert!(!graph.is_passable(Cell::new(1, 0)) && graph.has_gravity());
    /// # Ok::<(), terrawatt_planners::PlanError>(())
    /// ```
    pub fn with_elevation_nodata(self, elevation_m: &Grid<f64>, mass_kg: f64) -> Result<(Self, Vec<Cell>), PlanError> {
        if elevation_m.shape() != (self.width, self.height) {
            return Err(PlanError::ElevationShape { expected: (self.width, self.height), found: elevation_m.shape() });
        }
        let nodata: Vec<Cell> = elevation_m.iter_cells().filter(|(_, h)| h.is_nan()).map(|(c, _)| c).collect();
        let runs: Vec<(usize, usize, usize)> = nodata.iter().map(|c| (c.y, c.x, c.x + 1)).collect();
        let graph = self.rewrite_runs(&runs, |_, _, cells| cells.fill(f64::INFINITY))?;
        let heights = elevation_m.map(|h| if h.is_nan() { 0.0 } else { *h });
        Ok((graph.with_elevation(&heights, mass_kg)?, nodata))
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.width * self.height
    }

    /// Side of a cell, metres.
    pub fn cell_size_m(&self) -> f64 {
        self.cell_size_m
    }

    /// Whether moves pay the gravity term (and are therefore directed).
    pub fn has_gravity(&self) -> bool {
        self.gravity.is_some()
    }

    /// The smallest finite cost per metre of the field (`inf` if no cell is passable): the
    /// floor of A*'s heuristic.
    pub fn min_cost_j_per_m(&self) -> f64 {
        self.min_cost_j_per_m
    }

    /// The largest finite cost per metre of the field (`inf` if no cell is passable).
    pub fn max_cost_j_per_m(&self) -> f64 {
        self.max_cost_j_per_m
    }

    /// The cost field in J/m (`inf` = impassable), row-major, as a grid: a copy.
    pub fn costs(&self) -> Grid<f64> {
        let stride = self.stride();
        let mut values = Vec::with_capacity(self.cell_count());
        for y in 0..self.height {
            let start = (y + 1) * stride + 1;
            values.extend_from_slice(&self.padded_costs[start..start + self.width]);
        }
        Grid::from_vec(self.width, self.height, values)
            .unwrap_or_else(|_| unreachable!("a graph has at least one cell and one cost per cell"))
    }

    /// The cost of `cell` in J/m, or `None` outside the grid.
    pub fn cost_j_per_m(&self, cell: Cell) -> Option<f64> {
        self.index_of(cell).map(|i| self.padded_costs[self.padded(i)])
    }

    /// Row-major index of a cell, or `None` outside the grid.
    pub fn index_of(&self, cell: Cell) -> Option<usize> {
        (cell.x < self.width && cell.y < self.height).then(|| cell.y * self.width + cell.x)
    }

    /// The cell at a row-major index (`index < cell_count()`).
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new(index % self.width, index / self.width)
    }

    /// Whether `cell` is inside the grid with a finite cost.
    pub fn is_passable(&self, cell: Cell) -> bool {
        self.cost_j_per_m(cell).is_some_and(f64::is_finite)
    }

    /// Row stride of the padded storage.
    #[inline]
    pub(crate) fn stride(&self) -> usize {
        self.width + 2
    }

    /// Padded index of an unpadded row-major index.
    #[inline]
    pub(crate) fn padded(&self, index: usize) -> usize {
        index + self.stride() + 1 + 2 * (index / self.width)
    }

    /// Unpadded row-major index of a padded index inside the grid.
    #[inline]
    pub(crate) fn unpadded(&self, padded: usize) -> usize {
        let stride = self.stride();
        (padded / stride - 1) * self.width + (padded % stride - 1)
    }

    /// The padded cost storage.
    #[inline]
    pub(crate) fn padded_costs(&self) -> &[f64] {
        &self.padded_costs
    }

    /// The padded elevation storage and the mass, if the graph has gravity.
    #[inline]
    pub(crate) fn padded_gravity(&self) -> Option<(&[f64], f64)> {
        self.gravity.as_ref().map(|(h, m)| (&h[..], *m))
    }

    #[inline]
    pub(crate) fn passable_index(&self, index: usize) -> bool {
        self.padded_costs[self.padded(index)].is_finite()
    }

    /// The `k`-th move (`k < 8`, order of [`MOVES`]) out of the cell with row-major index
    /// `from`, if it is legal. (The search does not use this; it walks the padded storage.)
    pub(crate) fn step(&self, from: usize, k: usize) -> Option<Move> {
        let (x, y) = (from % self.width, from / self.width);
        let (dx, dy) = MOVES[k];
        let nx = x.checked_add_signed(dx).filter(|&v| v < self.width)?;
        let ny = y.checked_add_signed(dy).filter(|&v| v < self.height)?;
        let to = ny * self.width + nx;
        if !self.passable_index(to) {
            return None;
        }
        if dx != 0 && dy != 0 {
            // No corner cutting: both cells that share the corner must be passable.
            if !(self.passable_index(y * self.width + nx) && self.passable_index(ny * self.width + x)) {
                return None;
            }
            return Some(Move { to, length_m: self.cell_size_m * std::f64::consts::SQRT_2 });
        }
        Some(Move { to, length_m: self.cell_size_m })
    }

    /// Energy in J of the move `from → to` (padded indices) of horizontal length `length_m`,
    /// assumed legal.
    #[inline]
    pub(crate) fn energy_padded_j(&self, from: usize, to: usize, length_m: f64) -> f64 {
        let c = &self.padded_costs;
        match &self.gravity {
            None => flat_move_energy_j(c[from], c[to], length_m),
            Some((h, m)) => slope_move_energy_j(c[from], c[to], length_m, h[to] - h[from], *m),
        }
    }

    /// Energy in J of the move `from → to` (row-major indices), assumed legal.
    pub(crate) fn energy_index_j(&self, from: usize, to: usize, length_m: f64) -> f64 {
        self.energy_padded_j(self.padded(from), self.padded(to), length_m)
    }

    /// The legal move `from → to` as (energy J, horizontal length m), or why it is not legal.
    pub fn move_energy_j(&self, from: Cell, to: Cell) -> Result<(f64, f64), PlanError> {
        let illegal = |reason: &'static str| PlanError::IllegalMove { from, to, reason };
        let a = self.index_of(from).ok_or(illegal("it starts outside the grid"))?;
        self.index_of(to).ok_or(illegal("it ends outside the grid"))?;
        if !self.passable_index(a) {
            return Err(illegal("it starts on an impassable cell"));
        }
        let k = MOVES
            .iter()
            .position(|&(dx, dy)| {
                from.x.checked_add_signed(dx) == Some(to.x) && from.y.checked_add_signed(dy) == Some(to.y)
            })
            .ok_or(illegal("the cells are not 8-adjacent"))?;
        let m = self.step(a, k).ok_or(if self.is_passable(to) {
            illegal("it cuts the corner of an impassable cell")
        } else {
            illegal("it enters an impassable cell")
        })?;
        Ok((self.energy_index_j(a, m.to, m.length_m), m.length_m))
    }

    /// Energy (J) and horizontal length (m) of a trajectory given as consecutive cells, summed
    /// move by move from the first cell; fails on the first illegal move.
    pub fn path_energy_j(&self, cells: &[Cell]) -> Result<(f64, f64), PlanError> {
        if let Some(&first) = cells.first()
            && !self.is_passable(first)
        {
            return Err(PlanError::IllegalMove { from: first, to: first, reason: "it starts on an impassable cell" });
        }
        let mut energy_j = 0.0;
        let mut length_m = 0.0;
        for pair in cells.windows(2) {
            let (e, d) = self.move_energy_j(pair[0], pair[1])?;
            energy_j += e;
            length_m += d;
        }
        Ok((energy_j, length_m))
    }

    /// A consistent lower bound on the cost from `from` to `to` (padded indices): the floor
    /// cost per metre times the octile distance, plus with gravity the climb `m·g·(h_to −
    /// h_from)`, clamped at 0. Every move costs at least `floor·d + m·g·Δh` (as `ℓ ≥ d`), so the
    /// sum over any path is at least this, and the bound changes by at most one move's cost
    /// between neighbours.
    #[inline]
    pub(crate) fn lower_bound_padded_j(&self, from: usize, to: usize) -> f64 {
        let stride = self.stride();
        let dx = (from % stride).abs_diff(to % stride);
        let dy = (from / stride).abs_diff(to / stride);
        let (lo, hi) = (dx.min(dy), dx.max(dy));
        #[allow(clippy::cast_precision_loss, reason = "grid dimensions are far below 2^52")]
        let octile_m = self.cell_size_m * ((std::f64::consts::SQRT_2 - 1.0) * lo as f64 + hi as f64);
        let flat = self.min_cost_j_per_m * octile_m;
        match &self.gravity {
            None => flat,
            Some((h, m)) => (flat + m * STANDARD_GRAVITY_M_PER_S2 * (h[to] - h[from])).max(0.0),
        }
    }
}

/// `grid` with a one-cell border of `fill` around it, row-major.
fn pad(grid: ArrayView2<'_, f64>, fill: f64) -> Pages<f64> {
    let (h, w) = grid.dim();
    pad_rows(w, h, fill, copy_rows(grid))
}

/// Writes row `y` of `grid` (for [`pad_rows`]).
fn copy_rows(grid: ArrayView2<'_, f64>) -> impl FnMut(usize, &mut [f64]) {
    move |y, cells| {
        let src = grid.row(y);
        match src.as_slice() {
            Some(src) => cells.copy_from_slice(src),
            None => cells.iter_mut().zip(src.iter()).for_each(|(c, &v)| *c = v),
        }
    }
}

/// Padded storage of `h` rows of `w` cells with a border of `fill`, whose row `y` `each_row`
/// writes (all of it) in place, in order from the top.
fn pad_rows(w: usize, h: usize, fill: f64, mut each_row: impl FnMut(usize, &mut [f64])) -> Pages<f64> {
    let stride = w + 2;
    // Written once, in order, every element, over storage that is not written before (fresh
    // zero pages or the last graph's, `Pages::scratch`: no fill of the whole storage first, as a
    // replan of a million-cell map builds one).
    let mut pages = Pages::scratch(stride * (h + 2));
    let out = &mut pages[..];
    out[..stride].fill(fill);
    for y in 0..h {
        let start = (y + 1) * stride;
        out[start] = fill;
        each_row(y, &mut out[start + 1..start + 1 + w]);
        out[start + 1 + w] = fill;
    }
    out[(h + 1) * stride..].fill(fill);
    pages
}

/// Whether `v` is a cost a graph takes: `>= 0` and at most [`MAX_ENERGY_J_PER_M`], or `inf`.
#[inline]
fn cost_ok(v: f64) -> bool {
    (v >= 0.0) & ((v <= MAX_ENERGY_J_PER_M) | (v == f64::INFINITY))
}

/// Whether every value of `row` is a cost a graph takes ([`cost_ok`]), and its smallest and
/// largest finite values (`inf` and `-inf` if none): the bounds in four independent lanes, so
/// that the compiler uses vector instructions (a minimum and a maximum are exact in any order),
/// and, if `check` (else the values are known to be costs and the verdict is only the bounds'),
/// a second pass for NaN. Every value is a cost a graph takes exactly when there is no NaN, the
/// smallest is `>= 0` (no negative cost, no `-inf`) and the largest finite one is at most
/// [`MAX_ENERGY_J_PER_M`]. (One pass with a third lane for NaN, or selects in place of
/// `min`/`max`, keep the compiler from vectorising it.)
fn finite_bounds(row: &[f64], check: bool) -> (bool, f64, f64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let chunks = row.chunks_exact(4);
    let tail = chunks.remainder();
    for chunk in chunks {
        for k in 0..4 {
            let c = chunk[k];
            lo[k] = lo[k].min(c);
            hi[k] = hi[k].max(if c < f64::INFINITY { c } else { f64::NEG_INFINITY });
        }
    }
    for &c in tail {
        lo[0] = lo[0].min(c);
        hi[0] = hi[0].max(if c < f64::INFINITY { c } else { f64::NEG_INFINITY });
    }
    let (lo, hi) = (lo[0].min(lo[1]).min(lo[2].min(lo[3])), hi[0].max(hi[1]).max(hi[2].max(hi[3])));
    // A NaN changes neither bound: its own pass (an OR of comparisons, vectorised too).
    #[allow(clippy::eq_op, clippy::float_cmp, reason = "the NaN test the compiler vectorises")]
    let nan = check && row.iter().fold(false, |any, &c| any | (c != c));
    (!nan && lo >= 0.0 && hi <= MAX_ENERGY_J_PER_M, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The four-lane bounds are the plain running minimum and maximum over the finite
        /// values, at every row length (whole chunks, tails, empty) and with impassable cells.
        #[test]
        fn finite_bounds_are_the_running_ones(
            row in proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 4 => 0.0f64..1e6], 0..23)
        ) {
            let finite = row.iter().copied().filter(|v| v.is_finite());
            let plain = (finite.clone().fold(f64::INFINITY, f64::min), finite.fold(f64::NEG_INFINITY, f64::max));
            let (ok, lo, hi) = finite_bounds(&row, true);
            prop_assert!(ok);
            prop_assert_eq!((lo, hi), plain);
            // Any one bad value anywhere fails the check, and changes neither bound.
            for bad in [f64::NAN, -1.0, -f64::INFINITY, 2.0 * MAX_ENERGY_J_PER_M] {
                for at in 0..row.len() {
                    let mut r = row.clone();
                    r[at] = bad;
                    let finite = r.iter().copied().filter(|v| v.is_finite() && cost_ok(*v));
                    let (ok, lo, hi) = finite_bounds(&r, true);
                    prop_assert!(!ok, "{} at {} passed", bad, at);
                    if bad.is_nan() {
                        let plain = (finite.clone().fold(f64::INFINITY, f64::min), finite.fold(f64::NEG_INFINITY, f64::max));
                        prop_assert_eq!((lo, hi), plain);
                    }
                }
            }
        }

        /// A graph written row by row is the graph of the same array (storage, bounds), and
        /// a bad cost is refused with the same error, naming the same (first) cell.
        #[test]
        fn rows_written_in_place_are_the_array(
            (w, h, costs) in (1usize..9, 1usize..7).prop_flat_map(|(w, h)| (
                Just(w), Just(h),
                proptest::collection::vec(
                    prop_oneof![2 => Just(f64::INFINITY), 1 => Just(f64::NAN), 1 => Just(-1.0), 1 => Just(2e12), 40 => 0.0f64..1e3],
                    w * h,
                ),
            ))
        ) {
            let array = ArrayView2::from_shape((h, w), &costs).unwrap();
            let rows = GridGraph::from_rows(w, h, 0.7, |y, cells| cells.copy_from_slice(&costs[y * w..(y + 1) * w]));
            prop_assert_eq!(format!("{:?}", rows), format!("{:?}", GridGraph::from_array(array, 0.7)));
            if let Ok(g) = rows {
                let back = g.costs();
                prop_assert_eq!(back.as_slice(), &costs[..]);
            }
        }
    }

    #[test]
    fn rows_refuse_what_a_grid_refuses() {
        assert!(matches!(
            GridGraph::from_rows(0, 3, 1.0, |_, _| {}),
            Err(PlanError::EmptyGrid { width: 0, height: 3 })
        ));
        assert!(matches!(GridGraph::from_rows(2, 2, 0.0, |_, c| c.fill(1.0)), Err(PlanError::BadCellSize(_))));
        let bad = GridGraph::from_rows(3, 2, 1.0, |y, c| {
            c.fill(1.0);
            if y == 1 {
                c[2] = -4.0;
            }
        });
        assert!(matches!(bad, Err(PlanError::BadCost { cell: Cell { x: 2, y: 1 }, .. })), "{bad:?}");
    }

    proptest! {
        /// Nodata heights give the graph built from the costs with `inf` at those cells and
        /// their heights 0: the same costs, bounds and gravity, whatever cells are nodata.
        #[test]
        fn nodata_cells_are_impassable(
            (w, h, costs, nan) in (1usize..7, 1usize..7).prop_flat_map(|(w, h)| (
                Just(w), Just(h),
                proptest::collection::vec(prop_oneof![1 => Just(f64::INFINITY), 4 => 0.5f64..100.0], w * h),
                proptest::collection::vec(proptest::bool::weighted(0.3), w * h),
            ))
        ) {
            let heights: Vec<f64> = (0..w * h).map(|i| if nan[i] { f64::NAN } else { f64::from(u32::try_from(i).unwrap()) * 0.25 }).collect();
            let graph = GridGraph::from_rows(w, h, 0.5, |y, c| c.copy_from_slice(&costs[y * w..(y + 1) * w])).unwrap();
            let (got, nodata) = graph.with_elevation_nodata(&Grid::from_vec(w, h, heights.clone()).unwrap(), 12.0).unwrap();
            let masked: Vec<f64> = (0..w * h).map(|i| if nan[i] { f64::INFINITY } else { costs[i] }).collect();
            let zeroed: Vec<f64> = heights.iter().map(|v| if v.is_nan() { 0.0 } else { *v }).collect();
            let want = GridGraph::from_rows(w, h, 0.5, |y, c| c.copy_from_slice(&masked[y * w..(y + 1) * w]))
                .unwrap()
                .with_elevation(&Grid::from_vec(w, h, zeroed).unwrap(), 12.0)
                .unwrap();
            prop_assert_eq!(&got, &want);
            prop_assert_eq!((got.min_cost_j_per_m(), got.max_cost_j_per_m()), (want.min_cost_j_per_m(), want.max_cost_j_per_m()));
            let want_nodata: Vec<Cell> = (0..w * h).filter(|&i| nan[i]).map(|i| Cell::new(i % w, i / w)).collect();
            prop_assert_eq!(nodata, want_nodata);
        }
    }
}
