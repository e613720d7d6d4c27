//! Experiments: scenarios (RON files, interfaces.md, optionally with slope), the runner that
//! drives every method through the online loop, the paper's comparison table with its committed
//! expectation, the figures ([`figures`]), the studies over generated environments
//! ([`families`], [`study`], [`stats`]), the simulated field test ([`field`]), real robot
//! measurements ([`borealtc`]), the calibration of path-energy predictions per family
//! ([`calibration`]), ROS 2 messages in MCAP files ([`ros2`]), telemetry from rosbag2
//! recordings ([`rosbag`]) and all-or-nothing output files
//! ([`output`]).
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

pub mod borealtc;
pub mod calibration;
pub mod check;
pub mod families;
pub mod field;
pub mod figures;
mod generate;
pub mod output;
pub mod ros2;
pub mod rosbag;
pub mod scale;
mod scenario;
pub mod slope;
pub mod stats;
pub mod study;
mod table;

pub use check::{Check, Expected, bless_or_check};
pub use generate::GeneratedTruth;
pub use scenario::{Init, Method, Scenario, ScenarioFile, Sharing, TruthSource};
pub use table::{ByMethod, Expectation, ExpectedRow, Table, TableRow, check_table, run_all};
/// What [`Scenario::run`] takes and returns, re-exported.
pub use terrawatt_nav::{Episode, Snapshots};
