//! The paper's experiments: scenarios (RON files, interfaces.md, optionally with slope), the
//! runner that drives every method through the online loop, the paper's comparison table with
//! its committed expectation and figures, the slope scenario ([`slope`]), the simulated field
//! test ([`field`]), and what they share with the studies built on top (`terrawatt-studies`):
//! seed ranges and shards ([`SeedRange`], [`Shard`]), statistics ([`stats`]), the
//! bless-or-check of committed expectations ([`check`]).
//!
//! This crate is an edge: it reads files and returns `anyhow` errors with context naming the
//! file and field. The maths lives in `nav`, `baselines`, `gp` and `planners`.
//!
//! A committed scenario, run by every method:
//!
//! ```
//! use terrawatt_experiments::{Method, Scenario, Snapshots};
//!
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenarios/1-costly-middle.ron");
//! let scenario = Scenario::load(&path)?;
//! let ours = scenario.run(Method::Ours, Snapshots::Skip)?;
//! let optimum = scenario.run(Method::Optimal, Snapshots::Skip)?;
//! assert!(ours.energy_j >= optimum.energy_j);
//! assert_eq!(ours.cells.last(), Some(&scenario.goal()));
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod check;
mod episode_mcap;
pub mod field;
mod generate;
mod scenario;
mod seeds;
pub mod slope;
pub mod stats;
mod table;
mod table_figures;

pub use check::{Check, Expected, bless_or_check};
pub use episode_mcap::write_episode;
pub use generate::GeneratedTruth;
pub use scenario::{Init, Method, Scenario, ScenarioFile, Sharing, TruthSource};
pub use seeds::{SeedRange, Shard, slurm_shard};
pub use table::{ByMethod, Expectation, ExpectedRow, Table, TableRow, check_table, run_all};
pub use table_figures::table_figures;
/// What [`Scenario::run`] takes and returns, re-exported.
pub use terrawatt_nav::{Episode, Snapshots};
