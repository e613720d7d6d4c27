//! The paper's field test, simulated (`fixtures/field/`): a farm map from a segmentation PNG,
//! ground truth from the field robot's physics, measurements from simulated telemetry (turning
//! peaks, sensor noise) turned into J/m exactly as `terrawatt measure` does, and for every
//! start/goal pair the method's path against the shortest path, in length and in the energy the
//! robot's log records (`∫ V·I dt`) — the paper's two numbers per path.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use terrawatt_energy::RobotModel;
use terrawatt_energy::telemetry::{log_energy_j, measurements_from_telemetry};
use terrawatt_energy::telemetry_sim::TelemetrySimulator;
use terrawatt_nav::{
    CostEstimator, DEFAULT_COST_FLOOR_J_PER_M, Episode, GpConfig, GpCostEstimator, LoopParams, TelemetrySensor, World,
};
use terrawatt_terrain::{Cell, ClassId, Palette};

use crate::Method;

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
            crate::output::cut(name, 80)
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

/// A loaded field test.
#[derive(Debug, Clone)]
pub struct Field {
    /// Where it came from.
    pub path: PathBuf,
    /// The parsed file.
    pub file: FieldFile,
    /// The map and the physics' ground truth.
    pub world: World,
    /// The palette of the class PNG, if any (figures use its colours).
    pub palette: Option<Palette>,
    /// The robot's model.
    pub robot: RobotModel,
}

/// The methods of the field table.
pub const FIELD_METHODS: [Method; 3] = [Method::Shortest, Method::Ours, Method::Optimal];

/// One trajectory of the field test.
#[derive(Debug, Clone)]
pub struct FieldTrajectory {
    /// Shortest, ours or optimal.
    pub method: Method,
    /// The loop's episode (cells, model energy on the truth, length, replans).
    pub episode: Episode,
    /// The energy the simulated log of the whole drive records, `∫ V·I dt`, J.
    pub logged_energy_j: f64,
    /// The measured J/m along the trajectory: (distance driven at the visit's middle, m; J/m).
    pub profile: Vec<(f64, f64)>,
}

/// One start/goal pair's trajectories.
#[derive(Debug, Clone)]
pub struct FieldRun {
    /// The pair.
    pub spec: FieldRunSpec,
    /// Shortest, ours, optimal (the order of [`FIELD_METHODS`]).
    pub trajectories: Vec<FieldTrajectory>,
}

impl FieldRun {
    /// The trajectory of a method.
    pub fn get(&self, method: Method) -> Option<&FieldTrajectory> {
        self.trajectories.iter().find(|t| t.method == method)
    }

    /// Energy saved by ours against the shortest path, in the logged energy, percent.
    pub fn saved_percent(&self) -> f64 {
        match (self.get(Method::Ours), self.get(Method::Shortest)) {
            (Some(o), Some(s)) => 100.0 * (1.0 - o.logged_energy_j / s.logged_energy_j),
            _ => f64::NAN,
        }
    }

    /// The paper's finding: ours is longer than the shortest path and cheaper in logged energy.
    pub fn finding_holds(&self) -> bool {
        match (self.get(Method::Ours), self.get(Method::Shortest)) {
            (Some(o), Some(s)) => o.episode.length_m > s.episode.length_m && o.logged_energy_j < s.logged_energy_j,
            _ => false,
        }
    }
}

impl Field {
    /// Reads and validates a field file and the files it names.
    pub fn load(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read field file {}", path.display()))?;
        let file: FieldFile =
            ron::from_str(&text).with_context(|| format!("field file {} is not valid", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let ctx = |field: &str| format!("field file {}: field `{field}`", path.display());
        file.gp.validate().with_context(|| ctx("gp"))?;
        if file.replan_every == 0 {
            bail!("{}: must be >= 1", ctx("replan_every"));
        }
        let (map, palette) = crate::scenario::MapFiles {
            cell_size_m: file.cell_size_m,
            classes: &file.classes,
            palette: file.palette.as_deref(),
            impassable: &file.impassable,
            elevation: file.elevation.as_deref(),
        }
        .load(dir, &ctx)?;
        let robot = RobotModel::new(
            file.robot.mass_kg,
            file.robot.drivetrain_efficiency,
            file.robot.rolling_resistance.iter().map(|(&c, &mu)| (ClassId(c), mu)),
        )
        .with_context(|| ctx("robot"))?;
        let truth = robot.energy_grid(&map).with_context(|| ctx("robot.rolling_resistance"))?;
        let has_slope = map.elevation_m().is_some();
        let mut world = World::new(map, truth).with_context(|| ctx("classes"))?;
        if has_slope {
            world = world.with_slope(robot.mass_kg())?;
        }
        let mut names = std::collections::BTreeSet::new();
        for run in &file.runs {
            check_run_name(&run.name).with_context(|| ctx("runs"))?;
            if !names.insert(run.file_stem()) {
                bail!("{}: two runs are named {:?} (names become file names)", ctx("runs"), run.name);
            }
            if run.start == run.goal {
                bail!(
                    "{}: run {:?}: start and goal are the same cell {:?}; a pair needs two cells",
                    ctx("runs"),
                    run.name,
                    run.start
                );
            }
            let label = |which: &str| format!("{}: run {:?}: {which}", ctx("runs"), run.name);
            crate::scenario::check_endpoints(&world, run.start, run.goal, &label)
                .with_context(|| format!("{}: run {:?}", ctx("runs"), run.name))?;
        }
        if file.runs.is_empty() {
            bail!("{}: at least one start/goal pair is needed", ctx("runs"));
        }
        let field = Self { path: path.to_owned(), file, world, palette, robot };
        field.sensor().with_context(|| ctx("telemetry"))?;
        Ok(field)
    }

    /// The telemetry sensor of the field robot.
    pub fn sensor(&self) -> Result<TelemetrySensor> {
        let t = &self.file.telemetry;
        let sim = TelemetrySimulator {
            model: self.robot.clone(),
            speed_m_per_s: t.speed_m_per_s,
            turn_energy_j_per_rad: t.turn_energy_j_per_rad,
            turn_duration_s: t.turn_duration_s,
            rate_hz: t.rate_hz,
            voltage_v: t.voltage_v,
            voltage_noise_std: t.voltage_noise_std,
            current_noise_std: t.current_noise_std,
            seed: self.file.seed,
        };
        Ok(TelemetrySensor::new(sim, t.max_gap_s, t.min_distance_m)?)
    }

    /// Runs every pair with the three methods. Every drive is logged by the same simulated
    /// robot; "ours" also learns from its log while it drives.
    pub fn run(&self) -> Result<Vec<FieldRun>> {
        let params = LoopParams::every(self.file.replan_every);
        let mut out = Vec::new();
        for spec in &self.file.runs {
            let robots = [(Cell::new(spec.start.0, spec.start.1), Cell::new(spec.goal.0, spec.goal.1))];
            let mut trajectories = Vec::new();
            for method in FIELD_METHODS {
                let mut sensor = self.sensor()?;
                let ctx = || format!("field {}, run {:?}, method {}", self.file.name, spec.name, method.name());
                let mut estimator: Box<dyn CostEstimator> = match method {
                    Method::Ours => {
                        Box::new(GpCostEstimator::new(&self.world.map, &self.file.gp, DEFAULT_COST_FLOOR_J_PER_M)?)
                    }
                    Method::Shortest => Box::new(terrawatt_baselines::StaticCosts::shortest_distance(&self.world.map)?),
                    Method::Optimal => Box::new(terrawatt_baselines::StaticCosts::optimal(&self.world.truth)),
                    Method::Local => bail!("the field test has no local planner (the paper's had none)"),
                };
                let episode = terrawatt_nav::run_fleet(&self.world, &robots, estimator.as_mut(), &mut sensor, &params)
                    .with_context(ctx)?
                    .remove(0);
                let log = sensor.log(&self.world, 0, &episode.cells).with_context(ctx)?;
                let visits = measurements_from_telemetry(&log, &sensor.options(&self.world)).with_context(ctx)?;
                let mut along = 0.0;
                let profile = visits
                    .measurements
                    .iter()
                    .zip(&visits.visit_distances_m)
                    .map(|(m, d)| {
                        let mid = along + 0.5 * d;
                        along += d;
                        (mid, m.energy_j_per_m)
                    })
                    .collect();
                trajectories.push(FieldTrajectory { method, episode, logged_energy_j: log_energy_j(&log), profile });
            }
            out.push(FieldRun { spec: spec.clone(), trajectories });
        }
        Ok(out)
    }
}

/// One pair's results over many sensor-noise seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSummary {
    /// The pair's name.
    pub path: String,
    /// Ours' saving against the shortest path per seed, percent.
    pub saved_percent: Vec<f64>,
    /// Seeds where ours was longer and cheaper than the shortest path (the paper's finding).
    pub finding_holds: usize,
}

impl SeedSummary {
    /// Mean saving and its 95% percentile-bootstrap interval (10 000 resamples, seed 0).
    pub fn mean_ci(&self) -> (f64, (f64, f64)) {
        (crate::stats::mean(&self.saved_percent), crate::stats::bootstrap_mean_ci(&self.saved_percent, 0.95, 10_000, 0))
    }
}

impl Field {
    /// Runs every pair once per seed of `seeds` (the sensor noise; everything else as in the
    /// file), in parallel; bit-identical at any thread count.
    pub fn run_seeds(&self, seeds: std::ops::Range<u64>) -> Result<Vec<SeedSummary>> {
        use rayon::prelude::*;
        let per_seed: Vec<Vec<FieldRun>> = seeds
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&seed| {
                let mut f = self.clone();
                f.file.seed = seed;
                f.run()
            })
            .collect::<Result<_>>()?;
        Ok(self
            .file
            .runs
            .iter()
            .enumerate()
            .map(|(k, spec)| {
                let runs: Vec<&FieldRun> = per_seed.iter().map(|r| &r[k]).collect();
                SeedSummary {
                    path: spec.name.clone(),
                    saved_percent: runs.iter().map(|r| r.saved_percent()).collect(),
                    finding_holds: runs.iter().filter(|r| r.finding_holds()).count(),
                }
            })
            .collect())
    }
}

/// Per seed and pair, ours' saving: CSV `path,seed,saved_percent`.
pub fn seeds_csv(summaries: &[SeedSummary], seeds: std::ops::Range<u64>) -> String {
    let mut s = String::from("path,seed,saved_percent\n");
    for m in summaries {
        for (seed, v) in seeds.clone().zip(&m.saved_percent) {
            s.push_str(&format!("{},{seed},{v}\n", m.path));
        }
    }
    s
}

/// The sensor-noise seeds `reproduce-table` runs the field test over.
pub const REPORT_SEEDS: std::ops::Range<u64> = 1..51;

/// Everything the field test reports: the runs with the file's seed and, optionally, a seed
/// study.
#[derive(Debug, Clone)]
pub struct FieldReport {
    /// The runs with the file's seed.
    pub runs: Vec<FieldRun>,
    /// The seed study: the seeds and each pair's results over them.
    pub seeds: Option<(std::ops::Range<u64>, Vec<SeedSummary>)>,
}

impl FieldReport {
    /// Runs the field once with its seed and, if `seeds` is given, once per seed.
    pub fn run(field: &Field, seeds: Option<std::ops::Range<u64>>) -> Result<Self> {
        let runs = field.run()?;
        let seeds = seeds.map(|r| field.run_seeds(r.clone()).map(|s| (r, s))).transpose()?;
        Ok(Self { runs, seeds })
    }

    /// The seed study's summaries, if any.
    pub fn summaries(&self) -> Option<&[SeedSummary]> {
        self.seeds.as_ref().map(|(_, s)| s.as_slice())
    }

    /// The report's text files: `table.md` (the table, then the seed study's lines), `table.csv`,
    /// `table.json` and, with a seed study, `seeds.csv`.
    pub fn files(&self, name: &str) -> Result<Vec<(&'static str, String)>> {
        let mut md = field_markdown(name, &self.runs);
        let mut files = Vec::new();
        if let Some((range, summaries)) = &self.seeds {
            md.push('\n');
            md.push_str(&seeds_markdown(summaries));
            files.push(("seeds.csv", seeds_csv(summaries, range.clone())));
        }
        files.insert(0, ("table.json", serde_json::to_string_pretty(&field_json(&self.runs))? + "\n"));
        files.insert(0, ("table.csv", field_csv(&self.runs)));
        files.insert(0, ("table.md", md));
        Ok(files)
    }
}

/// The seed statistics in Markdown, one line per pair.
pub fn seeds_markdown(summaries: &[SeedSummary]) -> String {
    let mut s = String::new();
    for m in summaries {
        let (mean, (lo, hi)) = m.mean_ci();
        let (min, max) =
            m.saved_percent.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        s.push_str(&format!(
            "- {} over {} sensor-noise seeds: ours saves {mean:.1}% on average (95% CI {lo:.1}–{hi:.1}%, range {min:.1}–{max:.1}%); longer and cheaper than the shortest path in {} of {}\n",
            m.path,
            m.saved_percent.len(),
            m.finding_holds,
            m.saved_percent.len()
        ));
    }
    s
}

/// The field table in Markdown: per pair, each method's length and energy (logged and model)
/// and ours' saving against the shortest path, beside the paper's.
pub fn field_markdown(name: &str, runs: &[FieldRun]) -> String {
    let mut s = format!(
        "Field test `{name}` (simulated): energy = what the robot's log records, ∫V·I dt; model = the sum of the \
         moves' energies on the ground truth (no turning cost).\n\n"
    );
    s.push_str("| Path | Method | Length (m) | Energy (J) | Model (J) | Saved vs shortest | Paper: length (m) | Paper: energy (J) | Paper: saved |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for run in runs {
        let saved = run.saved_percent();
        for t in &run.trajectories {
            let (saved_here, paper) = match (t.method, run.spec.paper) {
                (Method::Shortest, Some(p)) => {
                    (String::new(), format!("{:.1} | {:.1} |", p.shortest_length_m, p.shortest_energy_j))
                }
                (Method::Ours, Some(p)) => (
                    format!("{saved:.1}%"),
                    format!("{:.1} | {:.1} | {:.1}%", p.ours_length_m, p.ours_energy_j, p.saved_percent),
                ),
                (Method::Ours, None) => (format!("{saved:.1}%"), " | |".to_owned()),
                _ => (String::new(), " | |".to_owned()),
            };
            s.push_str(&format!(
                "| {} | {} | {:.1} | {:.1} | {:.1} | {saved_here} | {paper} |\n",
                run.spec.name,
                t.method.name(),
                t.episode.length_m,
                t.logged_energy_j,
                t.episode.energy_j
            ));
        }
    }
    s
}

/// The field table as CSV: `path,method,length_m,energy_j,model_energy_j,replans,measured_cells`.
pub fn field_csv(runs: &[FieldRun]) -> String {
    let mut s = String::from("path,method,length_m,energy_j,model_energy_j,replans,measured_cells\n");
    for run in runs {
        for t in &run.trajectories {
            s.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                run.spec.name,
                t.method.name(),
                t.episode.length_m,
                t.logged_energy_j,
                t.episode.energy_j,
                t.episode.replans,
                t.episode.measured_cells
            ));
        }
    }
    s
}

/// The field table as JSON: one object per pair with every method's numbers and the saving.
pub fn field_json(runs: &[FieldRun]) -> serde_json::Value {
    serde_json::Value::Array(
        runs.iter()
            .map(|run| {
                let methods: serde_json::Map<String, serde_json::Value> = run
                    .trajectories
                    .iter()
                    .map(|t| {
                        (
                            t.method.name().to_owned(),
                            serde_json::json!({
                                "length_m": t.episode.length_m,
                                "energy_j": t.logged_energy_j,
                                "model_energy_j": t.episode.energy_j,
                                "replans": t.episode.replans,
                                "cells": t.episode.cells.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
                                "profile_m_j_per_m": t.profile.iter().map(|&(d, e)| [d, e]).collect::<Vec<_>>(),
                            }),
                        )
                    })
                    .collect();
                serde_json::json!({
                    "path": run.spec.name,
                    "saved_percent": run.saved_percent(),
                    "methods": methods,
                    "paper": run.spec.paper,
                })
            })
            .collect(),
    )
}

/// The committed expectation of the field test.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct FieldExpectation {
    /// One entry per pair, in file order.
    pub runs: Vec<FieldExpected>,
}

/// The expected numbers of one pair.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct FieldExpected {
    /// The pair's name.
    pub path: String,
    /// Shortest path: length, m.
    pub shortest_length_m: f64,
    /// Shortest path: logged energy, J.
    pub shortest_energy_j: f64,
    /// Ours: length, m.
    pub ours_length_m: f64,
    /// Ours: logged energy, J.
    pub ours_energy_j: f64,
    /// Ours' saving, percent.
    pub saved_percent: f64,
    /// Ours' mean saving over the seed study, percent (absent: no seed study was run).
    #[serde(default)]
    pub seeds_mean_saved_percent: Option<f64>,
}

/// How far the saving may move from the expectation, percentage points.
pub const SAVED_TOLERANCE_PP: f64 = 0.1;

/// The expectation of these results (what `--bless` writes), with the seed study's means if one
/// was run.
pub fn field_expectation(runs: &[FieldRun], seeds: Option<&[SeedSummary]>) -> FieldExpectation {
    let num = |run: &FieldRun, m: Method, f: fn(&FieldTrajectory) -> f64| run.get(m).map_or(f64::NAN, f);
    FieldExpectation {
        runs: runs
            .iter()
            .map(|r| FieldExpected {
                path: r.spec.name.clone(),
                shortest_length_m: num(r, Method::Shortest, |t| t.episode.length_m),
                shortest_energy_j: num(r, Method::Shortest, |t| t.logged_energy_j),
                ours_length_m: num(r, Method::Ours, |t| t.episode.length_m),
                ours_energy_j: num(r, Method::Ours, |t| t.logged_energy_j),
                saved_percent: r.saved_percent(),
                seeds_mean_saved_percent: seeds
                    .and_then(|ss| ss.iter().find(|m| m.path == r.spec.name))
                    .map(|m| crate::stats::mean(&m.saved_percent)),
            })
            .collect(),
    }
}

/// Share of the seeds in which the paper's finding must hold for `check_field` to pass.
pub const SEEDS_FINDING_SHARE: f64 = 0.9;

/// Checks the field results against the expectation and the paper's finding: on every pair
/// ours is longer than the shortest path and cheaper in logged energy; the saving is within
/// [`SAVED_TOLERANCE_PP`] of the expectation and the lengths within 1 mm. With a seed study,
/// its mean saving is within the same tolerance and the finding holds in at least
/// [`SEEDS_FINDING_SHARE`] of the seeds. Returns the failures.
pub fn check_field(runs: &[FieldRun], seeds: Option<&[SeedSummary]>, expected: &FieldExpectation) -> Vec<String> {
    let mut failures = Vec::new();
    if runs.len() != expected.runs.len() {
        failures.push(format!("{} field runs, the expectation has {}", runs.len(), expected.runs.len()));
    }
    let got = field_expectation(runs, seeds);
    for m in seeds.unwrap_or_default() {
        #[allow(clippy::cast_precision_loss, reason = "seed counts are small")]
        let share = m.finding_holds as f64 / m.saved_percent.len().max(1) as f64;
        if share < SEEDS_FINDING_SHARE {
            failures.push(format!(
                "{}: ours is longer and cheaper than the shortest path in only {} of {} seeds",
                m.path,
                m.finding_holds,
                m.saved_percent.len()
            ));
        }
    }
    for (g, e) in got.runs.iter().zip(&expected.runs) {
        if g.path != e.path {
            failures.push(format!("field run {:?} where the expectation has {:?}", g.path, e.path));
            continue;
        }
        match (g.seeds_mean_saved_percent, e.seeds_mean_saved_percent) {
            (Some(a), Some(b)) if (a - b).abs() > SAVED_TOLERANCE_PP || a.is_nan() => failures.push(format!(
                "{}: mean saving over the seeds {a:.2}% (expected {b:.2}% ± {SAVED_TOLERANCE_PP} pp)",
                g.path
            )),
            (None, Some(_)) => failures.push(format!("{}: the expectation has a seed study, this run none", g.path)),
            _ => {}
        }
        if (g.saved_percent - e.saved_percent).abs() > SAVED_TOLERANCE_PP || g.saved_percent.is_nan() {
            failures.push(format!(
                "{}: saved {:.2}% (expected {:.2}% ± {SAVED_TOLERANCE_PP} pp)",
                g.path, g.saved_percent, e.saved_percent
            ));
        }
        for (what, a, b) in [
            ("shortest length", g.shortest_length_m, e.shortest_length_m),
            ("ours length", g.ours_length_m, e.ours_length_m),
        ] {
            if (a - b).abs() > 1e-3 || a.is_nan() {
                failures.push(format!("{}: {what} {a:.3} m (expected {b:.3} m)", g.path));
            }
        }
        if g.ours_length_m.partial_cmp(&g.shortest_length_m) != Some(std::cmp::Ordering::Greater) {
            failures.push(format!(
                "{}: the paper's finding is a longer path ({:.1} m) than the shortest ({:.1} m)",
                g.path, g.ours_length_m, g.shortest_length_m
            ));
        }
        if g.ours_energy_j.partial_cmp(&g.shortest_energy_j) != Some(std::cmp::Ordering::Less) {
            failures.push(format!(
                "{}: ours ({:.1} J) must be cheaper than the shortest path ({:.1} J)",
                g.path, g.ours_energy_j, g.shortest_energy_j
            ));
        }
    }
    failures
}

/// Draws one figure per pair, returned as `(file name, PNG)` (`field-<pair>.png`, spaces as
/// dashes): the map with the shortest path (green), ours (red) and the optimum (light blue),
/// and the J/m measured along each, like the paper's field figure.
pub fn field_figures(field: &Field, runs: &[FieldRun]) -> Result<Vec<(String, Vec<u8>)>> {
    use plotters::style::RGBColor;
    let colour_of = |c: ClassId| -> RGBColor {
        field
            .palette
            .as_ref()
            .and_then(|p| p.entries().iter().find(|e| e.class == c))
            .map_or(RGBColor(128, 128, 128), |e| RGBColor(e.r, e.g, e.b))
    };
    let colours = |m: Method| match m {
        Method::Ours => RGBColor(220, 20, 20),
        Method::Shortest => RGBColor(20, 200, 20),
        _ => RGBColor(0, 200, 255),
    };
    // One legend row per class of the map: its palette name (or id), and whether the robot may
    // enter it.
    let legend: Vec<(String, RGBColor)> = field
        .world
        .map
        .classes_present()
        .iter()
        .map(|&c| {
            let name = field
                .palette
                .as_ref()
                .and_then(|p| p.entries().iter().find(|e| e.class == c))
                .and_then(|e| e.name.clone())
                .unwrap_or_else(|| format!("class {c}"));
            let blocked = if field.world.map.impassable_classes().contains(&c) { " (impassable)" } else { "" };
            (format!("{name}{blocked}"), colour_of(c))
        })
        .collect();
    let mut written = Vec::new();
    for run in runs {
        let labels: Vec<String> = run
            .trajectories
            .iter()
            .map(|t| format!("{}: {:.1} m, {:.0} J", t.method.name(), t.episode.length_m, t.logged_energy_j))
            .collect();
        // Ours on top.
        let mut order: Vec<usize> = (0..run.trajectories.len()).collect();
        order.sort_by_key(|&i| run.trajectories[i].method != Method::Ours);
        let traces: Vec<(crate::figures::Trace<'_>, &[(f64, f64)])> = order
            .iter()
            .map(|&i| {
                let t = &run.trajectories[i];
                (
                    crate::figures::Trace { label: &labels[i], cells: &t.episode.cells, colour: colours(t.method) },
                    t.profile.as_slice(),
                )
            })
            .collect();
        let file = format!("field-{}.png", run.spec.file_stem());
        let title = format!(
            "{} {}: ours saves {:.1}% against the shortest path",
            field.file.name,
            run.spec.name,
            run.saved_percent()
        );
        let map = &field.world.map;
        written.push((
            file,
            crate::figures::field_figure(&title, map.classes(), map.cell_size_m(), &colour_of, &legend, &traces)?,
        ));
    }
    Ok(written)
}
