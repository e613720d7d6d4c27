//! The world of an episode: the map, the ground truth the robot never sees, and the gravity
//! term of a world with slope.

use terrawatt_energy::EnergyGrid;
use terrawatt_planners::GridGraph;
use terrawatt_terrain::TerrainMap;

use crate::NavError;

/// The world of one episode: the map (classes, cell size, impassable classes) and the ground
/// truth the robot never sees directly.
#[derive(Debug, Clone)]
pub struct World {
    /// The segmented map.
    pub map: TerrainMap,
    /// Ground-truth J/m per cell (`inf` on the map's impassable classes).
    pub truth: EnergyGrid,
    /// The robot's mass, kg, when moves pay the gravity term over the map's elevation
    /// ([`World::with_slope`]); `None`: flat ground.
    pub mass_kg: Option<f64>,
}

impl World {
    /// A world; the truth must have the map's shape, and impassable classes become `inf`.
    pub fn new(map: TerrainMap, truth: EnergyGrid) -> Result<Self, NavError> {
        let truth = truth.with_impassable_classes(&map)?;
        Ok(Self { map, truth, mass_kg: None })
    }

    /// Moves pay the gravity term `m·g·Δh` over the map's elevation grid (method.md §2, moves
    /// directed): in the truth's energies and in the plans of estimators that plan with slope.
    /// The robot's measurements stay the flat-ground cost (the sensor removed the term).
    pub fn with_slope(mut self, mass_kg: f64) -> Result<Self, NavError> {
        if self.map.elevation_m().is_none() {
            return Err(NavError::NoElevation);
        }
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(NavError::BadParameter {
                parameter: "the robot's mass",
                what: "positive and finite",
                value: mass_kg,
            });
        }
        self.mass_kg = Some(mass_kg);
        Ok(self)
    }

    /// The graph over `costs` (J/m per cell), with the gravity term if the world has slope and
    /// `gravity` includes it.
    pub fn graph(&self, costs: &EnergyGrid, gravity: Gravity) -> Result<GridGraph, NavError> {
        self.with_gravity(GridGraph::new(costs, self.map.cell_size_m())?, gravity)
    }

    /// `flat` with the gravity term if the world has slope and `gravity` includes it (`flat` as
    /// it is otherwise).
    pub fn with_gravity(&self, flat: GridGraph, gravity: Gravity) -> Result<GridGraph, NavError> {
        Ok(match (gravity, self.mass_kg, self.map.elevation_m()) {
            (Gravity::Include, Some(m), Some(h)) => flat.with_elevation(h, m)?,
            _ => flat,
        })
    }

    /// The graph over the ground truth (with the gravity term if the world has slope).
    pub fn truth_graph(&self) -> Result<GridGraph, NavError> {
        self.graph(&self.truth, Gravity::Include)
    }
}

/// Whether a plan adds the gravity term of a world with slope (method.md §2) to the costs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Gravity {
    /// Moves pay `m·g·Δh` where the world has slope (what an energy-aware planner does).
    #[default]
    Include,
    /// The costs alone, as on flat ground (what a planner that knows nothing of energy does).
    Ignore,
}
