//! What a robot measures on a leg it drove: the [`Sensor`] trait and the simulation's
//! [`NoisyTruth`] (the simulated robot log is [`crate::TelemetrySensor`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use terrawatt_energy::Measurement;
use terrawatt_terrain::Cell;

use crate::{NavError, World};

/// Turns the cells a robot drove into measurements.
pub trait Sensor {
    /// Robot `robot` has driven `trajectory` (its whole trajectory so far, start first), of which
    /// `trajectory[first_new..]` in the leg just finished; `finished` says it is at its goal.
    /// Returns the measurements that became available with this leg.
    fn measure(
        &mut self,
        world: &World,
        robot: usize,
        trajectory: &[Cell],
        first_new: usize,
        finished: bool,
    ) -> Result<Vec<Measurement>, NavError>;
}

/// The simulation sensor of method.md §3: one measurement per entered cell, its ground-truth
/// J/m plus seeded Gaussian noise, drawn in driving order.
#[derive(Debug, Clone)]
pub struct NoisyTruth {
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl NoisyTruth {
    /// A sensor with noise std `noise_std` (finite, `>= 0`) J/m, seeded.
    pub fn new(noise_std: f64, seed: u64) -> Result<Self, NavError> {
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(NavError::BadParameter {
                parameter: "measurement_noise_std",
                what: "finite and >= 0",
                value: noise_std,
            });
        }
        let noise = Normal::new(0.0, noise_std).map_err(|_| NavError::BadParameter {
            parameter: "measurement_noise_std",
            what: "finite and >= 0",
            value: noise_std,
        })?;
        Ok(Self { noise, rng: ChaCha8Rng::seed_from_u64(seed) })
    }
}

impl Sensor for NoisyTruth {
    fn measure(
        &mut self,
        world: &World,
        _robot: usize,
        trajectory: &[Cell],
        first_new: usize,
        _finished: bool,
    ) -> Result<Vec<Measurement>, NavError> {
        Ok(trajectory[first_new.min(trajectory.len())..]
            .iter()
            .map(|&cell| {
                let truth = world.truth.grid().get(cell).copied().unwrap_or(f64::INFINITY);
                Measurement { cell, energy_j_per_m: truth + self.noise.sample(&mut self.rng) }
            })
            .collect())
    }
}
