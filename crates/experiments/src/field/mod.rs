//! The paper's field test, simulated (`fixtures/field/`): a farm map from a segmentation PNG,
//! ground truth from the field robot's physics, measurements from simulated telemetry (turning
//! peaks, sensor noise) turned into J/m exactly as `terrawatt measure` does, and for every
//! start/goal pair the method's path against the shortest path, in length and in the energy the
//! robot's log records (`∫ V·I dt`) — the paper's two numbers per path.
//!
//! In `field/`: `schema.rs` (the field file), `run.rs` (driving the pairs, the seed study, the
//! report both `terrawatt field` and `cargo xtask reproduce-table` write), `report.rs` (the
//! tables), `check.rs` (the expectation and its check), `figures.rs`; the public items are
//! re-exported here by name.

mod check;
mod figures;
mod report;
mod run;
mod schema;

pub use check::{
    FieldExpectation, FieldExpected, SAVED_TOLERANCE_PP, SEEDS_FINDING_SHARE, check_field, field_expectation,
};
pub use figures::field_figures;
pub use report::{field_csv, field_json, field_markdown, seeds_markdown};
pub use run::{FIELD_METHODS, Field, FieldReport, FieldRun, FieldTrajectory, REPORT_SEEDS, SeedSummary, seeds_csv};
pub use schema::{FieldFile, FieldRunSpec, PaperNumbers, RobotSpec, TelemetrySpec, check_run_name};
