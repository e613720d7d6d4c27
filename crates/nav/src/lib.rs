//! Navigation for terrawatt. So far: the energy-map estimator that turns per-cell measurements
//! into a posterior over every cell of a [`terrain::TerrainMap`] (method.md §4), configured by
//! the GP config of interfaces.md ([`GpConfig`], RON). The online loop (plan → drive `m` new
//! cells → measure → update → replan) will live here too, over the same estimator.
//!
//! Positions given to the GP are cell centres in metres, `((x + ½)·s, (y + ½)·s)`. With
//! `kernel: PerClass` each terrain class is its own GP ([`gp::ClassBlockGp`]); with
//! `kernel: DistanceOnly` every cell shares one GP with the `default` hyperparameters (the local
//! planner's model).

mod config;
mod estimator;

pub use config::{ClassPrior, GpConfig, KernelKind};
pub use estimator::{MapEstimate, MapEstimator, NavError};
