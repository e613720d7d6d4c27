//! A sensor that measures like the field robot: it simulates the robot's telemetry along the
//! driven trajectory (physics, turning cost, sensor noise: [`terrawatt_energy::telemetry_sim`]) and turns
//! the log into measurements exactly as `terrawatt measure` does ([`terrawatt_energy::telemetry`]).

use terrawatt_energy::Measurement;
use terrawatt_energy::telemetry::{Gravity, Sample, TelemetryOptions, measurements_from_telemetry};
use terrawatt_energy::telemetry_sim::TelemetrySimulator;
use terrawatt_terrain::Cell;

use crate::{NavError, Sensor, World};

/// Measures from simulated telemetry. A cell's visit is reported once the robot has left the
/// cell (its energy, turn included, is complete then), and the last visit when the robot is at
/// its goal; so the cell the robot stands in at a replan is measured in the next leg.
///
/// Each robot's log is simulated from its start over its whole trajectory so far at every leg
/// (seed `sim.seed + robot`, noise per sample index), so earlier samples never change and the
/// final log is the log of one continuous drive.
#[derive(Debug, Clone)]
pub struct TelemetrySensor {
    sim: TelemetrySimulator,
    max_gap_s: f64,
    min_distance_m: f64,
    truth_costs: bool,
    reported: Vec<usize>,
}

impl TelemetrySensor {
    /// A sensor from a simulator (its settings validated); `measure` rules: visits shorter than
    /// `min_distance_m` give no measurement, sample gaps longer than `max_gap_s` are skipped
    /// (see [`terrawatt_energy::telemetry`]).
    pub fn new(sim: TelemetrySimulator, max_gap_s: f64, min_distance_m: f64) -> Result<Self, NavError> {
        sim.validate().map_err(NavError::Telemetry)?;
        if !(max_gap_s.is_finite() && max_gap_s > 0.0) {
            return Err(NavError::BadParameter {
                parameter: "max_gap_s",
                what: "positive and finite",
                value: max_gap_s,
            });
        }
        if !(min_distance_m.is_finite() && min_distance_m >= 0.0) {
            return Err(NavError::BadParameter {
                parameter: "min_distance_m",
                what: "finite and >= 0",
                value: min_distance_m,
            });
        }
        Ok(Self { sim, max_gap_s, min_distance_m, truth_costs: false, reported: Vec::new() })
    }

    /// The robot's flat-ground power follows the world's ground truth cell by cell
    /// ([`TelemetrySimulator::simulate_with_costs`]) instead of its model's rolling resistance
    /// per class: for worlds whose truth varies within a class.
    #[must_use]
    pub fn with_truth_costs(mut self) -> Self {
        self.truth_costs = true;
        self
    }

    /// The simulator.
    pub fn simulator(&self) -> &TelemetrySimulator {
        &self.sim
    }

    /// The log of robot `robot` driving `trajectory` from its start.
    pub fn log(&self, world: &World, robot: usize, trajectory: &[Cell]) -> Result<Vec<Sample>, NavError> {
        let mut sim = self.sim.clone();
        sim.seed = sim.seed.wrapping_add(robot as u64);
        let log = if self.truth_costs {
            sim.simulate_with_costs(&world.map, world.truth.grid(), trajectory)
        } else {
            sim.simulate(&world.map, trajectory)
        };
        log.map_err(NavError::Telemetry)
    }

    /// The options `measure` uses on `world`'s map: with an elevation grid, the gravity term of
    /// method.md §2 (`m·g·Δh`, the planner's) is removed, so on slopes the GP learns the flat
    /// cost plus the drivetrain's share of the climb, `m·g·Δh·(1/η − 1)` per metre driven.
    pub fn options<'w>(&self, world: &'w World) -> TelemetryOptions<'w> {
        TelemetryOptions {
            cell_size_m: world.map.cell_size_m(),
            width: world.map.width(),
            height: world.map.height(),
            max_gap_s: self.max_gap_s,
            min_distance_m: self.min_distance_m,
            gravity: world.map.elevation_m().map(|h| Gravity {
                elevation_m: h,
                mass_kg: self.sim.model.mass_kg(),
                drivetrain_efficiency: 1.0,
            }),
        }
    }
}

impl Sensor for TelemetrySensor {
    fn measure(
        &mut self,
        world: &World,
        robot: usize,
        trajectory: &[Cell],
        _first_new: usize,
        finished: bool,
    ) -> Result<Vec<Measurement>, NavError> {
        if self.reported.len() <= robot {
            self.reported.resize(robot + 1, 0);
        }
        let log = self.log(world, robot, trajectory)?;
        let measured = measurements_from_telemetry(&log, &self.options(world)).map_err(NavError::Telemetry)?;
        let mut visits = measured.measurements;
        // The visit of the cell the robot stands in is still going on.
        if !finished && visits.last().map(|m| m.cell) == trajectory.last().copied() {
            visits.pop();
        }
        let from = self.reported[robot].min(visits.len());
        self.reported[robot] = visits.len();
        Ok(visits.split_off(from))
    }
}
