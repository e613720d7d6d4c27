//! Navigation for terrawatt: the online loop of method.md §6 ([`run_episode`]: plan → drive `m`
//! new cells → measure → update → replan) over a [`CostEstimator`], and the estimators built on
//! the GP: [`MapEstimator`] turns per-cell measurements into a posterior over every cell of a
//! [`terrawatt_terrain::TerrainMap`] (method.md §4), configured by the GP config of interfaces.md
//! ([`GpConfig`], RON), and [`GpCostEstimator`] is "ours" (and the local planner, with a
//! distance-only config) for the loop. What a robot measures on a leg comes from a [`Sensor`]:
//! [`NoisyTruth`] (truth + seeded noise per entered cell, the default) or [`TelemetrySensor`]
//! (the simulated robot log, measured as `terrawatt measure` does); [`run_episode`] and [`run_fleet`] take
//! it, and also corrects the planning map when the robot's class map is wrong about
//! passability. [`World::with_slope`] adds method.md §2's gravity term. A path's energy under
//! the estimate is a Gaussian [`PathEnergy`] ([`MapEstimator::path_energy`]), and [`budget`]
//! plans the cheapest path that fits an energy budget with a given probability.
//!
//! Positions given to the GP are cell centres in metres, `((x + ½)·s, (y + ½)·s)`. With
//! `kernel: PerClass` each terrain class is its own GP ([`terrawatt_gp::ClassBlockGp`]); with
//! `kernel: DistanceOnly` every cell shares one GP with the `default` hyperparameters (the local
//! planner's model).
//!
//! One episode of "ours" on a 12 × 8 map of two classes, learning their costs while driving:
//!
//! ```
//! use terrawatt_energy::EnergyGrid;
//! use terrawatt_nav::{DEFAULT_COST_FLOOR_J_PER_M, GpConfig, GpCostEstimator, LoopParams, NoisyTruth, World, run_episode};
//! use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};
//!
//! let classes = Grid::from_vec(12, 8, (0..96).map(|i| ClassId(u16::from(i % 12 >= 6))).collect())?;
//! let map = TerrainMap::new(classes, 1.0)?;
//! let truth = EnergyGrid::new(map.classes().map(|c| if c.0 == 0 { 30.0 } else { 55.0 }))?;
//! let world = World::new(map.clone(), truth)?;
//! let config = GpConfig::from_ron_str(
//!     "(kernel: PerClass, noise_std: 1.0, default: (mean: 20.0, signal_std: 5.0, length_scale_m: 4.0, offset_std: 0.0))",
//! )?;
//! let mut ours = GpCostEstimator::new(&map, &config, DEFAULT_COST_FLOOR_J_PER_M)?;
//! let mut sensor = NoisyTruth::new(1.0, 7)?; // truth + N(0, 1 J/m) per entered cell, seed 7
//! let episode = run_episode(&world, Cell::new(0, 0), Cell::new(11, 7), &mut ours, &mut sensor, &LoopParams::every(5))?;
//! assert_eq!(episode.cells.last(), Some(&Cell::new(11, 7)));
//! assert!(episode.replans >= 1 && episode.energy_j > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod budget;
mod config;
mod cost_estimator;
mod episode;
mod error;
mod estimator;
mod normal;
mod sensor;
mod telemetry_sensor;
mod world;

pub use config::{Approximation, ClassPrior, GpConfig, KernelKind};
pub use cost_estimator::{CostEstimator, DEFAULT_COST_FLOOR_J_PER_M, GpCostEstimator};
pub use episode::{Episode, LoopParams, Snapshot, Snapshots, run_episode, run_fleet};
pub use error::NavError;
pub use estimator::{MapEstimate, MapEstimator, PathEnergy};
pub use normal::{normal_cdf, normal_quantile};
pub use sensor::{NoisyTruth, Sensor};
pub use telemetry_sensor::TelemetrySensor;
pub use world::{Gravity, World};
