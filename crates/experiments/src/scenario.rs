//! Scenarios: one simulated episode each.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use terrawatt_energy::EnergyGrid;
use terrawatt_nav::{
    CostEstimator, DEFAULT_COST_FLOOR_J_PER_M, Episode, GpConfig, GpCostEstimator, LoopParams, NoisyTruth, Snapshots,
    World,
};
use terrawatt_terrain::{Cell, ClassId, Palette, TerrainMap};

use crate::generate::GeneratedTruth;

/// How unmeasured classes start (method.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
pub enum Init {
    /// The prior means of `gp` as given: meant to be lower bounds of the true costs.
    #[default]
    Admissible,
    /// Every class (and the local planner) starts at this mean, J/m, above the true costs.
    High(f64),
}

/// A scenario file (interfaces.md), paths relative to the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name shown in tables.
    pub name: String,
    /// Side of a cell, metres.
    pub cell_size_m: f64,
    /// Class map: CSV grid or PNG mask.
    pub classes: PathBuf,
    /// Palette for an RGB class PNG (optional).
    #[serde(default)]
    pub palette: Option<PathBuf>,
    /// Ground-truth J/m: a CSV grid (`"energy.csv"`) or a seeded description
    /// (`(levels: {0: 35.0, 1: 60.0}, variation: 0.05, length_scale_m: 6.0, seed: 1)`).
    pub truth_energy: TruthSource,
    /// Start cell `(x, y)`.
    pub start: (usize, usize),
    /// Goal cell `(x, y)`.
    pub goal: (usize, usize),
    /// The GP of "ours" (`kernel: PerClass`).
    pub gp: GpConfig,
    /// Replan every `m` new cells.
    pub replan_every: usize,
    /// Measurement noise std, J/m.
    pub measurement_noise_std: f64,
    /// Seed of the measurement noise.
    pub seed: u64,
    /// Classes that cannot be driven on (optional).
    #[serde(default)]
    pub impassable: Vec<u16>,
    /// The local planner's GP (optional; default: `gp` made distance-only with the smallest
    /// per-class prior mean).
    #[serde(default)]
    pub local_gp: Option<GpConfig>,
    /// Initialisation (optional, default `Admissible`).
    #[serde(default)]
    pub init: Init,
    /// "Ours" plans on `mean − κ·std` (optional, default 0: the paper's method).
    #[serde(default)]
    pub optimism_kappa: f64,
    /// "Ours" fits each class's hyperparameters by maximum likelihood as measurements arrive
    /// (optional, default false).
    #[serde(default)]
    pub fit_hyperparameters: bool,
    /// Elevation grid, metres: CSV grid or GeoTIFF (optional; needs `mass_kg`). Moves then pay
    /// the directed gravity term of method.md §2 in the truth and in every energy-aware plan.
    #[serde(default)]
    pub elevation: Option<PathBuf>,
    /// The robot's mass, kg, for the gravity term (with `elevation`).
    #[serde(default)]
    pub mass_kg: Option<f64>,
    /// "Ours" winsorises each measurement to its class's `median ± k·1.4826·MAD` so far
    /// (`GpCostEstimator::with_outlier_clipping`; optional, default off).
    #[serde(default)]
    pub outlier_clip_k: Option<f64>,
}

/// Where the ground truth comes from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum TruthSource {
    /// A CSV grid, relative to the scenario file.
    File(PathBuf),
    /// Generated from per-class levels and a seeded smooth variation.
    Generated(GeneratedTruth),
}

/// The methods of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Method {
    /// The per-class GP ("ours").
    Ours,
    /// Shortest distance.
    Shortest,
    /// The distance-only GP.
    Local,
    /// The ground-truth optimum.
    Optimal,
}

impl Method {
    /// Every method, in the table's column order.
    pub const ALL: [Method; 4] = [Method::Ours, Method::Shortest, Method::Local, Method::Optimal];

    /// The method's place in [`Method::ALL`] (and in a table row's episodes).
    pub fn index(self) -> usize {
        match self {
            Method::Ours => 0,
            Method::Shortest => 1,
            Method::Local => 2,
            Method::Optimal => 3,
        }
    }

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ours => "ours",
            Method::Shortest => "shortest",
            Method::Local => "local",
            Method::Optimal => "optimal",
        }
    }

    /// Parses a name.
    pub fn parse(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Whether several robots learn one estimate together or each its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum Sharing {
    /// One GP fed by every robot's measurements ([`terrawatt_nav::run_fleet`]).
    OneEstimate,
    /// Independent runs, each robot with its own GP (and its own noise seed).
    EachOwn,
}

/// A loaded scenario: the world, the endpoints and the configuration.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file it came from.
    pub path: PathBuf,
    /// The parsed file.
    pub file: ScenarioFile,
    /// The world.
    pub world: World,
    /// The class map the robot plans with, when it differs from the truth's (segmentation
    /// errors); `None`: the robot's map is the true one.
    pub robot_map: Option<TerrainMap>,
}

impl Scenario {
    /// Reads and validates a scenario file and the files it names.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read scenario {}", path.display()))?;
        let file: ScenarioFile =
            ron::from_str(&text).with_context(|| format!("scenario {} is not valid", path.display()))?;
        Self::from_file(path, file)
    }

    /// Builds a scenario from a parsed file; relative paths are taken from `path`'s directory.
    pub fn from_file(path: &Path, file: ScenarioFile) -> Result<Self> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let ctx = |field: &str| format!("scenario {}: field `{field}`", path.display());
        file.gp.validate().with_context(|| ctx("gp"))?;
        if let Some(l) = &file.local_gp {
            l.validate().with_context(|| ctx("local_gp"))?;
        }
        if file.replan_every == 0 {
            bail!("{}: must be >= 1", ctx("replan_every"));
        }
        if !(file.measurement_noise_std.is_finite() && file.measurement_noise_std >= 0.0) {
            bail!("{}: must be a finite number >= 0, got {}", ctx("measurement_noise_std"), file.measurement_noise_std);
        }
        if let Init::High(v) = file.init
            && !v.is_finite()
        {
            bail!("{}: High(..) needs a finite mean, got {v}", ctx("init"));
        }
        match (&file.elevation, file.mass_kg) {
            (Some(_), None) => bail!("{}: an elevation grid needs the robot's `mass_kg`", ctx("mass_kg")),
            (None, Some(_)) => bail!("{}: `mass_kg` is only used with an `elevation` grid", ctx("elevation")),
            _ => {}
        }
        let (map, _) = MapFiles {
            cell_size_m: file.cell_size_m,
            classes: &file.classes,
            palette: file.palette.as_deref(),
            impassable: &file.impassable,
            elevation: file.elevation.as_deref(),
        }
        .load(dir, &ctx)?;
        let truth = match &file.truth_energy {
            TruthSource::File(p) => EnergyGrid::read(&dir.join(p)).with_context(|| ctx("truth_energy"))?,
            TruthSource::Generated(g) => g.generate(&map).with_context(|| ctx("truth_energy"))?,
        };
        if truth.grid().shape() != map.classes().shape() {
            bail!(
                "{}: the energy grid is {}×{} but the class map is {}×{}",
                ctx("truth_energy"),
                truth.width(),
                truth.height(),
                map.width(),
                map.height()
            );
        }
        let mut world = World::new(map, truth).with_context(|| ctx("truth_energy"))?;
        if let Some(m) = file.mass_kg {
            world = world.with_slope(m).with_context(|| ctx("mass_kg"))?;
        }
        check_endpoints(&world, file.start, file.goal, &ctx)
            .with_context(|| format!("scenario {}: start and goal", path.display()))?;
        Ok(Self { path: path.to_owned(), file, world, robot_map: None })
    }

    /// A scenario over a world built in memory (a generated environment). `file` gives the run
    /// parameters; its `classes` and `truth_energy` fields only describe where the world came
    /// from. Validates the configs and that the goal is reachable.
    pub fn in_memory(file: ScenarioFile, world: World) -> Result<Self> {
        file.gp.validate().context("field `gp`")?;
        let graph = world.truth_graph()?;
        terrawatt_planners::dijkstra(
            &graph,
            Cell::new(file.start.0, file.start.1),
            Cell::new(file.goal.0, file.goal.1),
        )
        .with_context(|| format!("environment {}: start and goal", file.name))?;
        Ok(Self { path: PathBuf::from(&file.name), file, world, robot_map: None })
    }

    /// Start cell.
    pub fn start(&self) -> Cell {
        Cell::new(self.file.start.0, self.file.start.1)
    }

    /// Goal cell.
    pub fn goal(&self) -> Cell {
        Cell::new(self.file.goal.0, self.file.goal.1)
    }

    /// The GP config of "ours" after the initialisation is applied.
    pub fn ours_config(&self) -> GpConfig {
        apply_init(&self.file.gp, self.file.init)
    }

    /// The GP config of the local planner after the initialisation is applied.
    pub fn local_config(&self) -> GpConfig {
        let base = self
            .file
            .local_gp
            .clone()
            .unwrap_or_else(|| terrawatt_baselines::local_planner_config(&self.file.gp, &self.world.map));
        apply_init(&base, self.file.init)
    }

    /// The loop parameters of this scenario.
    pub fn loop_params(&self, snapshots: Snapshots) -> LoopParams {
        LoopParams { replan_every: self.file.replan_every, max_steps: None, snapshots }
    }

    /// The scenario's sensor: the truth plus its measurement noise, from its seed.
    pub fn sensor(&self) -> Result<NoisyTruth> {
        Ok(NoisyTruth::new(self.file.measurement_noise_std, self.file.seed)?)
    }

    /// Runs "ours" for several robots with their own (start, goal), either sharing one GP
    /// ([`terrawatt_nav::run_fleet`]) or each with its own (independent runs). Returns one episode per robot.
    pub fn run_robots(&self, robots: &[(Cell, Cell)], sharing: Sharing) -> Result<Vec<Episode>> {
        let map = self.robot_map.as_ref().unwrap_or(&self.world.map);
        let ours = || -> Result<GpCostEstimator> {
            Ok(GpCostEstimator::new(map, &self.ours_config(), DEFAULT_COST_FLOOR_J_PER_M)?
                .with_optimism(self.file.optimism_kappa)?)
        };
        let params = self.loop_params(Snapshots::Skip);
        match sharing {
            Sharing::OneEstimate => {
                Ok(terrawatt_nav::run_fleet(&self.world, robots, &mut ours()?, &mut self.sensor()?, &params)?)
            }
            Sharing::EachOwn => robots
                .iter()
                .enumerate()
                .map(|(i, &(s, g))| {
                    let seed = self.file.seed.wrapping_add(i as u64);
                    let mut sensor = NoisyTruth::new(self.file.measurement_noise_std, seed)?;
                    Ok(terrawatt_nav::run_episode(&self.world, s, g, &mut ours()?, &mut sensor, &params)?)
                })
                .collect(),
        }
    }

    /// The cost estimator of a method on this scenario (the robot's map for the GP methods).
    fn estimator(&self, method: Method) -> Result<Box<dyn CostEstimator>> {
        // The estimators see the robot's (possibly mislabelled) map; the truth keeps the right one.
        let map = self.robot_map.as_ref().unwrap_or(&self.world.map);
        Ok(match method {
            Method::Ours => {
                let mut e = GpCostEstimator::new(map, &self.ours_config(), DEFAULT_COST_FLOOR_J_PER_M)?
                    .with_optimism(self.file.optimism_kappa)?;
                if let Some(k) = self.file.outlier_clip_k {
                    e = e.with_outlier_clipping(k)?;
                }
                if self.file.fit_hyperparameters {
                    #[allow(clippy::cast_precision_loss, reason = "map sizes are small")]
                    let span_m = map.width().max(map.height()) as f64 * map.cell_size_m();
                    e = e.with_hyperparameter_fitting(terrawatt_gp::FitGrid::default_for(span_m));
                }
                Box::new(e)
            }
            Method::Local => {
                Box::new(terrawatt_baselines::local_planner(map, &self.local_config(), DEFAULT_COST_FLOOR_J_PER_M)?)
            }
            Method::Shortest => Box::new(terrawatt_baselines::StaticCosts::shortest_distance(map)?),
            Method::Optimal => Box::new(terrawatt_baselines::StaticCosts::optimal(&self.world.truth)),
        })
    }

    /// Runs one method through the online loop.
    pub fn run(&self, method: Method, snapshots: Snapshots) -> Result<Episode> {
        let mut estimator = self.estimator(method)?;
        let params = self.loop_params(snapshots);
        let mut sensor = self.sensor()?;
        terrawatt_nav::run_episode(&self.world, self.start(), self.goal(), estimator.as_mut(), &mut sensor, &params)
            .with_context(|| format!("scenario {} ({}), method {}", self.file.name, self.path.display(), method.name()))
    }

    /// Runs one method through the online loop with another sensor than the scenario's noisy
    /// truth (e.g. [`terrawatt_nav::TelemetrySensor`]).
    pub fn run_with_sensor(&self, method: Method, sensor: &mut dyn terrawatt_nav::Sensor) -> Result<Episode> {
        let mut estimator = self.estimator(method)?;
        let params = self.loop_params(Snapshots::Skip);
        let mut eps =
            terrawatt_nav::run_fleet(&self.world, &[(self.start(), self.goal())], estimator.as_mut(), sensor, &params)
                .with_context(|| {
                    format!("scenario {} ({}), method {}", self.file.name, self.path.display(), method.name())
                })?;
        eps.pop().context("no episode")
    }
}

impl Scenario {
    /// On a scenario with slope: the optimum of the flat-ground truth (the best path of a
    /// planner that ignores the DEM), driven on the world with slope, so its energy includes the
    /// gravity term. Equal to the optimal method on flat scenarios.
    pub fn run_flat_optimum(&self) -> Result<Episode> {
        let mut estimator = terrawatt_baselines::StaticCosts::optimal_ignoring_slope(&self.world.truth);
        let (params, mut sensor) = (self.loop_params(Snapshots::Skip), self.sensor()?);
        terrawatt_nav::run_episode(&self.world, self.start(), self.goal(), &mut estimator, &mut sensor, &params)
            .with_context(|| format!("scenario {} ({}), flat optimum", self.file.name, self.path.display()))
    }
}

/// The files and fields that make a map, shared by scenario and field files (paths relative to
/// the file's directory).
pub(crate) struct MapFiles<'a> {
    pub(crate) cell_size_m: f64,
    pub(crate) classes: &'a Path,
    pub(crate) palette: Option<&'a Path>,
    pub(crate) impassable: &'a [u16],
    pub(crate) elevation: Option<&'a Path>,
}

impl MapFiles<'_> {
    /// Reads the class map (through the palette, returned too), sets the impassable classes and
    /// the elevation; errors name the field through `ctx`.
    pub(crate) fn load(&self, dir: &Path, ctx: &dyn Fn(&str) -> String) -> Result<(TerrainMap, Option<Palette>)> {
        let palette = self.palette.map(|p| Palette::read(&dir.join(p))).transpose().with_context(|| ctx("palette"))?;
        let classes = terrawatt_terrain::read_class_map(&dir.join(self.classes), palette.as_ref())
            .with_context(|| ctx("classes"))?;
        let mut map = TerrainMap::new(classes, self.cell_size_m)
            .with_context(|| ctx("cell_size_m"))?
            .with_impassable(self.impassable.iter().map(|&c| ClassId(c)));
        if let Some(p) = self.elevation {
            let h = read_elevation(&dir.join(p), self.cell_size_m).with_context(|| ctx("elevation"))?;
            map = map.with_elevation(h).with_context(|| ctx("elevation"))?;
        }
        Ok((map, palette))
    }
}

/// Reads an elevation grid (CSV grid or GeoTIFF); a GeoTIFF's pixel size must be the cell size
/// and every pixel must have a height (no nodata: the simulation drives on every cell).
fn read_elevation(path: &Path, cell_size_m: f64) -> Result<terrawatt_terrain::Grid<f64>> {
    let e = terrawatt_terrain::read_elevation(path)?;
    if let Some((sx, sy)) = e.pixel_size_m
        && ((sx - cell_size_m).abs() > 1e-6 * cell_size_m || (sy - cell_size_m).abs() > 1e-6 * cell_size_m)
    {
        bail!("{}: the GeoTIFF's pixels are {sx} × {sy} m, the cell size {cell_size_m} m", path.display());
    }
    Ok(e.complete()?)
}

/// Checks a start and a goal: inside the map, passable, and the goal reachable on the truth;
/// `label("start")` / `label("goal")` prefix the errors.
pub(crate) fn check_endpoints(
    world: &World,
    start: (usize, usize),
    goal: (usize, usize),
    label: &dyn Fn(&str) -> String,
) -> Result<()> {
    for (which, (x, y)) in [("start", start), ("goal", goal)] {
        let cell = Cell::new(x, y);
        if !world.truth.grid().contains(cell) {
            bail!("{}: cell {cell} is outside the {}×{} map", label(which), world.map.width(), world.map.height());
        }
        if !world.truth.is_passable(cell) {
            bail!("{}: cell {cell} is impassable", label(which));
        }
    }
    terrawatt_planners::dijkstra(&world.truth_graph()?, Cell::new(start.0, start.1), Cell::new(goal.0, goal.1))?;
    Ok(())
}

/// Sets every prior mean to `v` for `Init::High(v)`.
fn apply_init(config: &GpConfig, init: Init) -> GpConfig {
    let mut c = config.clone();
    if let Init::High(v) = init {
        c.default.mean = v;
        for p in c.classes.values_mut() {
            p.mean = v;
        }
    }
    c
}
