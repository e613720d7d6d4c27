//! The one error type of the crate.

use terrawatt_energy::EnergyError;
use terrawatt_gp::GpError;
use terrawatt_planners::PlanError;
use terrawatt_terrain::{Cell, TerrainError};

/// Everything that can go wrong configuring an estimator, a world or a sensor, updating the
/// estimate, or running the loop. Errors of the layers below are kept as sources.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NavError {
    /// The GP config is not valid RON for a [`crate::GpConfig`]; the message gives the line
    /// and column. (ron's error type is the source, deliberately: it carries the position.)
    #[error("GP config: {0}")]
    ConfigSyntax(#[from] ron::error::SpannedError),
    /// A field of the GP config is out of range.
    #[error("GP config: {field}: {source}")]
    ConfigPrior {
        /// `default` or `classes[K]`.
        field: String,
        /// What the GP said of those hyperparameters.
        source: GpError,
    },
    /// The GP config's noise is out of range.
    #[error("GP config: noise_std must be finite, > 0 and at most 1e12 J/m, got {0}")]
    ConfigNoise(f64),
    /// A distance-only config lists per-class overrides.
    #[error(
        "GP config: per-class overrides (`classes`) are only meaningful with kernel: PerClass; DistanceOnly uses `default` for every cell"
    )]
    ConfigOverridesWithoutClasses,
    /// A parameter of the loop, an estimator, a sensor or the budget planner is out of range.
    #[error("{parameter} must be {what}, got {value}")]
    BadParameter {
        /// The parameter.
        parameter: &'static str,
        /// What it must be.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A world with slope was asked of a map without elevation.
    #[error("a world with slope needs a map with an elevation grid")]
    NoElevation,
    /// The loop was given no robot.
    #[error("the loop was given no robot")]
    NoRobot,
    /// A grid of the world or the estimate could not be built.
    #[error(transparent)]
    Terrain(#[from] TerrainError),
    /// A cost map could not be built (a cost is NaN, negative or out of range).
    #[error(transparent)]
    Energy(#[from] EnergyError),
    /// The simulated robot log could not be made or measured.
    #[error("telemetry: {0}")]
    Telemetry(#[source] EnergyError),
    /// The GP could not be updated.
    #[error(transparent)]
    Gp(#[from] GpError),
    /// Planning failed (unreachable goal, endpoints outside the map or impassable).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The loop exceeded its step bound.
    #[error("the robot did not reach the goal within {steps} moves")]
    StepBound {
        /// The bound.
        steps: usize,
    },
    /// The plan could not be followed a single step.
    #[error("the robot is stuck at {cell}: the plan's next cell is impassable")]
    Stuck {
        /// Where.
        cell: Cell,
    },
    /// A measurement lies outside the map.
    #[error("measurement at cell {cell} is outside the {width}×{height} map")]
    MeasurementOutside {
        /// The cell.
        cell: Cell,
        /// Map columns.
        width: usize,
        /// Map rows.
        height: usize,
    },
}
