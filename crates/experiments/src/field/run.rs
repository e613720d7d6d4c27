//! Loading a field and driving its pairs with every method, the seed study, and the report
//! that `terrawatt field` and `cargo xtask reproduce-table` both write.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use terrawatt_energy::RobotModel;
use terrawatt_energy::telemetry::{log_energy_j, measurements_from_telemetry};
use terrawatt_energy::telemetry_sim::TelemetrySimulator;
use terrawatt_nav::{
    CostEstimator, DEFAULT_COST_FLOOR_J_PER_M, Episode, GpCostEstimator, LoopParams, TelemetrySensor, World,
};
use terrawatt_terrain::{Cell, ClassId, Palette};

use super::report::{field_csv, field_json, field_markdown, seeds_markdown};
use super::schema::{FieldFile, FieldRunSpec, check_run_name};
use crate::Method;
use crate::seeds::SeedRange;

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
    pub fn run_seeds(&self, seeds: SeedRange) -> Result<Vec<SeedSummary>> {
        use rayon::prelude::*;
        let per_seed: Vec<Vec<FieldRun>> = seeds
            .seeds(None)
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
pub fn seeds_csv(summaries: &[SeedSummary], seeds: SeedRange) -> String {
    let mut s = String::from("path,seed,saved_percent\n");
    for m in summaries {
        for (seed, v) in seeds.range().zip(&m.saved_percent) {
            s.push_str(&format!("{},{seed},{v}\n", m.path));
        }
    }
    s
}

/// The sensor-noise seeds `reproduce-table` runs the field test over.
pub const REPORT_SEEDS: SeedRange = SeedRange::constant(1, 51);

/// Everything the field test reports: the runs with the file's seed and, optionally, a seed
/// study.
#[derive(Debug, Clone)]
pub struct FieldReport {
    /// The runs with the file's seed.
    pub runs: Vec<FieldRun>,
    /// The seed study: the seeds and each pair's results over them.
    pub seeds: Option<(SeedRange, Vec<SeedSummary>)>,
}

impl FieldReport {
    /// Runs the field once with its seed and, if `seeds` is given, once per seed.
    pub fn run(field: &Field, seeds: Option<SeedRange>) -> Result<Self> {
        let runs = field.run()?;
        let seeds = seeds.map(|r| field.run_seeds(r).map(|s| (r, s))).transpose()?;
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
            files.push(("seeds.csv", seeds_csv(summaries, *range)));
        }
        files.insert(0, ("table.json", serde_json::to_string_pretty(&field_json(&self.runs))? + "\n"));
        files.insert(0, ("table.csv", field_csv(&self.runs)));
        files.insert(0, ("table.md", md));
        Ok(files)
    }
}
