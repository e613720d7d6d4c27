//! Energy for terrawatt: what a move between two cells costs, the field robot's physics model,
//! and the [`EnergyGrid`] (unit-distance cost in J/m per cell) that planners search on.
//!
//! - [`move_energy`]: method.md §2. On flat ground `E(a→b) = (e_a + e_b)/2 · d`; with an
//!   elevation difference `Δh` the move also works against gravity,
//!   `E = max(0, (e_a + e_b)/2 · ℓ + m·g·Δh)` with `ℓ = √(d² + Δh²)`: moves become directed and
//!   the clamp at 0 means no regenerative braking.
//! - [`RobotModel`]: method.md §3, `e_T = m·g·μ_T/η` per terrain class and
//!   `m·g·(μ_T cos θ + sin θ)·ℓ/η` on a slope.
//! - [`EnergyGrid`]: J/m per cell, `inf` = impassable; negative and NaN costs are rejected.
//! - [`Measurement`] and [`read_measurements_csv`]: measured J/m per cell (the input of the GP).
//! - [`telemetry`]: robot logs (`t_s,x_m,y_m,voltage_v,current_a`) to one measurement per cell
//!   visit, with gravity removed given an elevation grid; writing logs back as CSV.
//! - [`occupancy`]: J/m as ROS `OccupancyGrid` values 0–99 (impassable 100) for Nav2's static
//!   costmap layer, and back.
//! - [`telemetry_sim`]: the robot's logger simulated along a path (physics or a per-cell cost
//!   grid, turning energy, sensor noise, seeded).
//!
//! This crate does no search and no estimation; it reads energy grids through the terrain
//! crate's CSV reader so errors name file, line and column.
//!
//! ```
//! use terrawatt_energy::{EnergyGrid, flat_move_energy_j, slope_move_energy_j};
//! use terrawatt_terrain::{Cell, ndarray::array};
//!
//! // A straight 1 m move between cells of 40 and 60 J/m costs their mean; 0.2 m up with 50 kg
//! // adds the gravity work m·g·Δh over the slope length.
//! assert_eq!(flat_move_energy_j(40.0, 60.0, 1.0), 50.0);
//! let up = slope_move_energy_j(40.0, 60.0, 1.0, 0.2, 50.0);
//! assert!((up - (50.0 * 1.04f64.sqrt() + 50.0 * 9.80665 * 0.2)).abs() < 1e-9);
//! // Costs per cell, J/m, `inf` = impassable; NaN and negative costs are refused.
//! let costs = EnergyGrid::from_array(array![[40.0, 60.0], [f64::INFINITY, 45.0]])?;
//! assert!(!costs.is_passable(Cell::new(0, 1)));
//! assert!(EnergyGrid::from_array(array![[40.0, -1.0]]).is_err());
//! # Ok::<(), terrawatt_energy::EnergyError>(())
//! ```

mod error;
mod grid;
mod measurements;
mod model;
pub mod move_energy;
pub mod occupancy;
pub mod telemetry;
#[cfg(feature = "random")]
pub mod telemetry_sim;

pub use error::EnergyError;
pub use grid::{ENERGY_RULE, EnergyGrid, MAX_ENERGY_J_PER_M, energy_from_array, parse_energy};
pub use measurements::Measurement;
#[cfg(feature = "io")]
pub use measurements::read_measurements_csv;
pub use model::RobotModel;
pub use move_energy::{STANDARD_GRAVITY_M_PER_S2, flat_move_energy_j, slope_move_energy_j};
