//! The 8-connected grid graph (method.md §2).

use energy::{EnergyGrid, flat_move_energy_j, slope_move_energy_j};
use terrain::{Cell, Grid};

use crate::PlanError;

/// The eight moves `(dx, dy)`: the four straight ones first, then the diagonals.
pub(crate) const MOVES: [(isize, isize); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// The gravity layer of a graph: elevation per cell and the robot's mass.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Gravity {
    pub(crate) elevation_m: Vec<f64>,
    pub(crate) mass_kg: f64,
}

/// An implicit 8-connected grid graph over a cost field in J/m: no edge is stored.
///
/// A move between neighbours `a → b` has length `d = cell_size_m` (straight) or
/// `cell_size_m·√2` (diagonal) and costs `(e_a + e_b)/2 · d` on flat ground, or
/// `max(0, (e_a + e_b)/2 · ℓ + m·g·(h_b − h_a))` with an elevation layer (then moves are
/// directed). Cells with a non-finite cost are never entered, and a diagonal move is allowed
/// only when both cells sharing its corner are passable (no corner cutting).
#[derive(Debug, Clone, PartialEq)]
pub struct GridGraph {
    width: usize,
    height: usize,
    cell_size_m: f64,
    costs: Vec<f64>,
    gravity: Option<Gravity>,
}

/// A legal move out of a cell: the neighbour's index and the horizontal length of the move.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Move {
    pub(crate) to: usize,
    pub(crate) length_m: f64,
}

impl GridGraph {
    /// A flat graph over `energy` with cells of side `cell_size_m` metres.
    pub fn new(energy: &EnergyGrid, cell_size_m: f64) -> Result<Self, PlanError> {
        if !(cell_size_m.is_finite() && cell_size_m > 0.0) {
            return Err(PlanError::BadCellSize(cell_size_m));
        }
        let (width, height) = energy.grid().shape();
        if u32::try_from(width * height).is_err() || width * height == u32::MAX as usize {
            return Err(PlanError::TooLarge { cells: width * height });
        }
        Ok(Self { width, height, cell_size_m, costs: energy.as_slice().to_vec(), gravity: None })
    }

    /// Adds the gravity term: `elevation_m` (same shape as the cost field, finite metres) and
    /// the robot's mass. Moves become directed.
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
        self.gravity = Some(Gravity { elevation_m: elevation_m.as_slice().to_vec(), mass_kg });
        Ok(self)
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
        self.costs.len()
    }

    /// Side of a cell, metres.
    pub fn cell_size_m(&self) -> f64 {
        self.cell_size_m
    }

    /// Whether moves pay the gravity term (and are therefore directed).
    pub fn has_gravity(&self) -> bool {
        self.gravity.is_some()
    }

    /// The cost field, J/m, row-major.
    pub fn costs_j_per_m(&self) -> &[f64] {
        &self.costs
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
        self.index_of(cell).is_some_and(|i| self.costs[i].is_finite())
    }

    #[inline]
    pub(crate) fn passable_index(&self, index: usize) -> bool {
        self.costs[index].is_finite()
    }

    /// The `k`-th move (`k < 8`, order of [`MOVES`]) out of `from`, if it is legal.
    #[inline]
    pub(crate) fn step(&self, from: usize, k: usize) -> Option<Move> {
        self.step_at(from % self.width, from / self.width, k)
    }

    /// [`Self::step`] with the source's column and row already known.
    #[inline]
    pub(crate) fn step_at(&self, x: usize, y: usize, k: usize) -> Option<Move> {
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

    /// Energy in J of the move `from → to` of horizontal length `length_m` (assumed legal).
    #[inline]
    pub(crate) fn energy_index_j(&self, from: usize, to: usize, length_m: f64) -> f64 {
        match &self.gravity {
            None => flat_move_energy_j(self.costs[from], self.costs[to], length_m),
            Some(g) => slope_move_energy_j(
                self.costs[from],
                self.costs[to],
                length_m,
                g.elevation_m[to] - g.elevation_m[from],
                g.mass_kg,
            ),
        }
    }

    /// The legal move `from → to` as (energy J, horizontal length m), or why it is not legal.
    pub fn move_energy_j(&self, from: Cell, to: Cell) -> Result<(f64, f64), PlanError> {
        let illegal = |reason: &'static str| PlanError::IllegalMove { from, to, reason };
        let a = self.index_of(from).ok_or(illegal("it starts outside the grid"))?;
        self.index_of(to).ok_or(illegal("it ends outside the grid"))?;
        if !from.is_8_adjacent(to) {
            return Err(illegal("the cells are not 8-adjacent"));
        }
        if !self.passable_index(a) {
            return Err(illegal("it starts on an impassable cell"));
        }
        let k = MOVES
            .iter()
            .position(|&(dx, dy)| from.x.checked_add_signed(dx) == Some(to.x) && from.y.checked_add_signed(dy) == Some(to.y))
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

    /// A lower bound on the cost from `from` to `to` that A* may use (consistent):
    /// the smallest cost per metre times the octile distance, plus with gravity the climb
    /// `m·g·(h_to − h_from)`, clamped at 0.
    #[inline]
    pub(crate) fn lower_bound_j(&self, floor_j_per_m: f64, from: usize, to: usize) -> f64 {
        let (fx, fy) = (from % self.width, from / self.width);
        let (tx, ty) = (to % self.width, to / self.width);
        let (dx, dy) = (fx.abs_diff(tx), fy.abs_diff(ty));
        let (lo, hi) = (dx.min(dy), dx.max(dy));
        #[allow(clippy::cast_precision_loss, reason = "grid dimensions are far below 2^52")]
        let octile_m = self.cell_size_m * ((std::f64::consts::SQRT_2 - 1.0) * lo as f64 + hi as f64);
        let flat = floor_j_per_m * octile_m;
        match &self.gravity {
            None => flat,
            Some(g) => (flat + g.mass_kg * energy::STANDARD_GRAVITY_M_PER_S2 * (g.elevation_m[to] - g.elevation_m[from]))
                .max(0.0),
        }
    }
}

