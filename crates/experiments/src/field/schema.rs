//! The field file (`fixtures/field/field.ron`): the robot, its telemetry, the pairs to drive
//! and the paper's numbers.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use terrawatt_nav::GpConfig;

/// The robot's physics in a field file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Drivetrain efficiency `η`, in (0, 1].
    pub drivetrain_efficiency: f64,
    /// Rolling resistance `μ` per passable class.
    pub rolling_resistance: BTreeMap<u16, f64>,
}

/// The telemetry simulator and `measure` settings in a field file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TelemetrySpec {
    /// Driving speed, m/s.
    pub speed_m_per_s: f64,
    /// Turning energy of the skid-steer robot, J per radian of heading change.
    pub turn_energy_j_per_rad: f64,
    /// Time a turn's energy is spread over, s.
    pub turn_duration_s: f64,
    /// Logging rate, Hz.
    pub rate_hz: f64,
    /// Battery voltage, V.
    pub voltage_v: f64,
    /// Voltage sensor noise std, V.
    pub voltage_noise_std: f64,
    /// Current sensor noise std, A.
    pub current_noise_std: f64,
    /// `measure`: sample gaps longer than this are skipped, s.
    pub max_gap_s: f64,
    /// `measure`: visits shorter than this give no measurement, m.
    pub min_distance_m: f64,
}

/// What the paper reports for one path (method.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PaperNumbers {
    /// Shortest path's length, m.
    pub shortest_length_m: f64,
    /// Energy to follow it, J.
    pub shortest_energy_j: f64,
    /// The method's trajectory length, m.
    pub ours_length_m: f64,
    /// Its energy, J.
    pub ours_energy_j: f64,
    /// The saving as the paper states it, percent (19.7 and 11.9: its energies give 19.76 and
    /// 11.91, so it rounds down).
    pub saved_percent: f64,
}

/// One start/goal pair.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldRunSpec {
    /// Name in tables and figure file names.
    pub name: String,
    /// Start cell `(x, y)`.
    pub start: (usize, usize),
    /// Goal cell `(x, y)`.
    pub goal: (usize, usize),
    /// The paper's numbers to print beside ours (optional).
    #[serde(default)]
    pub paper: Option<PaperNumbers>,
}

impl FieldRunSpec {
    /// The run's name as used in file names: spaces become dashes.
    pub fn file_stem(&self) -> String {
        self.name.replace(' ', "-")
    }
}

/// A run name becomes part of file names (`field-<name>.png`, `logs/<name>-<method>.csv`): it
/// must be 1–64 characters of letters, digits, spaces, `-`, `_` and `.`, and not start with `.`.
pub fn check_run_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name.chars().count() <= 64
        && !name.starts_with('.')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, ' ' | '-' | '_' | '.'));
    if !ok {
        bail!(
            "run name {:?} is not accepted: names become file names, so they are 1–64 characters of letters, digits, spaces, '-', '_' and '.', not starting with '.'",
            terrawatt_outputs::cut(name, 80)
        );
    }
    Ok(())
}

/// A field file (`fixtures/field/field.ron`), paths relative to it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldFile {
    /// Name shown in the table.
    pub name: String,
    /// Side of a cell, m.
    pub cell_size_m: f64,
    /// Class map: CSV grid or PNG (grayscale ids, or RGB with `palette`).
    pub classes: PathBuf,
    /// Palette of an RGB segmentation PNG.
    #[serde(default)]
    pub palette: Option<PathBuf>,
    /// Classes the robot may not enter (the corn).
    #[serde(default)]
    pub impassable: Vec<u16>,
    /// Elevation grid (CSV grid or GeoTIFF, metres; optional): the robot climbs and descends
    /// it (physics `/η` in the telemetry), the planner adds method.md §2's gravity term, and
    /// the measurements have `m·g·Δh` removed.
    #[serde(default)]
    pub elevation: Option<PathBuf>,
    /// The robot's physics: the ground truth is `m·g·μ/η` per class.
    pub robot: RobotSpec,
    /// How the robot's logger behaves and how the log is turned into measurements.
    pub telemetry: TelemetrySpec,
    /// The GP of "ours" (its prior means: the optimistic initial costs).
    pub gp: GpConfig,
    /// Replan every `m` newly measured cells.
    pub replan_every: usize,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The start/goal pairs.
    pub runs: Vec<FieldRunSpec>,
}
