//! Studies: methods × generated environments, with statistics (docs/studies.md).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::Method;
use crate::families::{EnvironmentSpec, Family, Prior, generate, honest_config};
use crate::stats::{bootstrap_mean_ci, mean, median, wilcoxon};

/// A variant of "ours" that a study runs beside the four methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Name in `episodes.csv`.
    pub name: &'static str,
    /// Use the honest prior ([`crate::families::honest_config`]) instead of the admissible one.
    pub honest_prior: bool,
    /// Plan on `mean − κ·std`.
    pub kappa: f64,
    /// Replan interval instead of the preset's.
    pub replan_every: Option<usize>,
    /// Initial cost of every class instead of the admissible bounds (`Init::High`).
    pub high_init_j_per_m: Option<f64>,
    /// Measurement noise std instead of 1 J/m.
    pub noise_std: Option<f64>,
    /// Fraction of cells the robot's segmentation gets wrong ([`crate::families::mislabel`]).
    pub mislabel_fraction: Option<f64>,
    /// Fit each class's hyperparameters by maximum likelihood during the run.
    pub fit_hyperparameters: bool,
    /// Run `k` robots ([`crate::families::fleet_endpoints`]), sharing one GP (`true`) or each
    /// with its own (`false`); the row's energies are the fleet's sums.
    pub fleet: Option<(usize, bool)>,
    /// Measure through simulated telemetry instead of truth + Gaussian noise, with this turning
    /// energy in J/rad ([`telemetry_sensor`] gives the rest of the logger).
    pub telemetry_turn_j_per_rad: Option<f64>,
    /// Winsorise measurements at `median ± k·1.4826·MAD` of their class (robust update).
    pub outlier_clip_k: Option<f64>,
}

/// The logger of the telemetry ablation: a 25 kg robot with η = 0.6 whose flat-ground power
/// follows the environment's truth cell by cell, 0.5 m/s, 10 Hz, 24 V with σ_V = 0.05 V and
/// σ_I = 0.08 A (about 0.9 J/m of noise per 1 m cell; the plain `ours` has 1 J/m), turns spread over
/// 0.6 s; `measure` with 1 s gaps and 0.1 m minimum visits.
pub fn telemetry_sensor(turn_j_per_rad: f64, seed: u64) -> Result<terrawatt_nav::TelemetrySensor> {
    let sim = terrawatt_energy::telemetry_sim::TelemetrySimulator {
        model: terrawatt_energy::RobotModel::new(25.0, 0.6, [])?,
        speed_m_per_s: 0.5,
        turn_energy_j_per_rad: turn_j_per_rad,
        turn_duration_s: 0.6,
        rate_hz: 10.0,
        voltage_v: 24.0,
        voltage_noise_std: 0.05,
        current_noise_std: 0.08,
        seed,
    };
    Ok(terrawatt_nav::TelemetrySensor::new(sim, 1.0, 0.1)?.with_truth_costs())
}

impl Variant {
    /// The paper-faithful "ours" under another name (fields are then overridden).
    pub const fn faithful(name: &'static str) -> Self {
        Self {
            name,
            honest_prior: false,
            kappa: 0.0,
            replan_every: None,
            high_init_j_per_m: None,
            noise_std: None,
            mislabel_fraction: None,
            fit_hyperparameters: false,
            fleet: None,
            telemetry_turn_j_per_rad: None,
            outlier_clip_k: None,
        }
    }
}

/// The extended-method variants the default presets run.
pub const EXTENDED: [Variant; 5] = [
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, kappa: 0.5, ..Variant::faithful("ours-honest-k0.5") },
    Variant { honest_prior: true, kappa: 1.0, ..Variant::faithful("ours-honest-k1") },
    Variant { fit_hyperparameters: true, ..Variant::faithful("ours-fit") },
    Variant { honest_prior: true, fit_hyperparameters: true, ..Variant::faithful("ours-honest-fit") },
];

/// The real-measurement worlds' variants: the extended ones, and the robust update (measurements
/// winsorised at 3 robust stds of their class) with the paper's prior and with the honest one.
pub const REAL: [Variant; 7] = [
    EXTENDED[0],
    EXTENDED[1],
    EXTENDED[2],
    EXTENDED[3],
    EXTENDED[4],
    Variant { outlier_clip_k: Some(3.0), ..Variant::faithful("ours-robust") },
    Variant { honest_prior: true, outlier_clip_k: Some(3.0), ..Variant::faithful("ours-honest-robust") },
];

/// Ablation of the replanning interval `m` (the paper's is 10, the plain `ours`).
pub const ABLATION_M: [Variant; 4] = [
    Variant { replan_every: Some(1), ..Variant::faithful("ours-m1") },
    Variant { replan_every: Some(5), ..Variant::faithful("ours-m5") },
    Variant { replan_every: Some(20), ..Variant::faithful("ours-m20") },
    Variant { replan_every: Some(50), ..Variant::faithful("ours-m50") },
];

/// Ablation of the initialisation: a high initial cost (200 J/m, above every true level).
pub const ABLATION_INIT: [Variant; 1] =
    [Variant { high_init_j_per_m: Some(200.0), ..Variant::faithful("ours-high-init") }];

/// Ablation of segmentation errors: the robot plans with a class map of which 5–30% of the cells
/// are wrong, the truth keeps the right labels.
pub const ABLATION_SEGMENTATION: [Variant; 4] = [
    Variant { mislabel_fraction: Some(0.05), ..Variant::faithful("ours-seg5") },
    Variant { mislabel_fraction: Some(0.10), ..Variant::faithful("ours-seg10") },
    Variant { mislabel_fraction: Some(0.20), ..Variant::faithful("ours-seg20") },
    Variant { mislabel_fraction: Some(0.30), ..Variant::faithful("ours-seg30") },
];

/// Several robots: 3 and 6 robots sharing one GP, against the same robots each with its own.
pub const FLEET: [Variant; 4] = [
    Variant { fleet: Some((3, true)), ..Variant::faithful("ours-fleet3-shared") },
    Variant { fleet: Some((3, false)), ..Variant::faithful("ours-fleet3-independent") },
    Variant { fleet: Some((6, true)), ..Variant::faithful("ours-fleet6-shared") },
    Variant { fleet: Some((6, false)), ..Variant::faithful("ours-fleet6-independent") },
];

/// Several robots with the extended method (honest class-offset prior), sharing one GP or not.
pub const FLEET_EXTENDED: [Variant; 5] = [
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, fleet: Some((3, true)), ..Variant::faithful("ours-honest-fleet3-shared") },
    Variant { honest_prior: true, fleet: Some((3, false)), ..Variant::faithful("ours-honest-fleet3-independent") },
    Variant { honest_prior: true, fleet: Some((6, true)), ..Variant::faithful("ours-honest-fleet6-shared") },
    Variant { honest_prior: true, fleet: Some((6, false)), ..Variant::faithful("ours-honest-fleet6-independent") },
];

/// Segmentation errors for the paper-faithful and the extended method side by side (for the
/// uninformative prior, where only the extended method beats shortest distance).
pub const ABLATION_SEGMENTATION_BOTH: [Variant; 9] = [
    Variant { mislabel_fraction: Some(0.05), ..Variant::faithful("ours-seg5") },
    Variant { mislabel_fraction: Some(0.10), ..Variant::faithful("ours-seg10") },
    Variant { mislabel_fraction: Some(0.20), ..Variant::faithful("ours-seg20") },
    Variant { mislabel_fraction: Some(0.30), ..Variant::faithful("ours-seg30") },
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.05), ..Variant::faithful("ours-honest-seg5") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.10), ..Variant::faithful("ours-honest-seg10") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.20), ..Variant::faithful("ours-honest-seg20") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.30), ..Variant::faithful("ours-honest-seg30") },
];

/// Ablation of the measurement noise (the plain `ours` has 1 J/m).
pub const ABLATION_NOISE: [Variant; 4] = [
    Variant { noise_std: Some(0.0), ..Variant::faithful("ours-noise0") },
    Variant { noise_std: Some(3.0), ..Variant::faithful("ours-noise3") },
    Variant { noise_std: Some(10.0), ..Variant::faithful("ours-noise10") },
    Variant { noise_std: Some(30.0), ..Variant::faithful("ours-noise30") },
];

/// Ablation of the sensor: measurements from simulated telemetry (turning peaks, border
/// smearing, sensor noise) with 0, 12 and 40 J/rad of turning energy.
pub const ABLATION_TELEMETRY: [Variant; 3] = [
    Variant { telemetry_turn_j_per_rad: Some(0.0), ..Variant::faithful("ours-telemetry-turn0") },
    Variant { telemetry_turn_j_per_rad: Some(12.0), ..Variant::faithful("ours-telemetry-turn12") },
    Variant { telemetry_turn_j_per_rad: Some(40.0), ..Variant::faithful("ours-telemetry-turn40") },
];

/// A named study configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    /// Name on the command line.
    pub name: &'static str,
    /// Layout family.
    pub family: Family,
    /// Prior knowledge.
    pub prior: Prior,
    /// Map side, cells.
    pub size: usize,
    /// Replan interval `m`.
    pub replan_every: usize,
    /// Variants of "ours" run beside the four methods.
    pub variants: &'static [Variant],
}

/// Every preset: `informative` and `uninformative` on the default (Voronoi) family, the same two
/// on the farm and blob families (all with the extended-method variants), and the ablations of
/// `m`, the initialisation, segmentation errors and the measurement noise (informative Voronoi),
/// `fleet` (several robots sharing one GP, uninformative Voronoi), `fleet-extended` (the same
/// with the extended method), `ablation-telemetry` (measurements from simulated telemetry,
/// informative Voronoi), and segmentation errors on the farm and blob families and with the
/// uninformative prior (`ablation-segmentation-farm`, `-blobs`, `-uninformative`), and the
/// worlds of real BorealTC measurements with either prior (`real-informative`,
/// `real-uninformative`; they need the data, `terrawatt study --data-dir`), and `scale`: the
/// paper's four methods on big informative Voronoi maps (500 × 500 by default; docs/scale.md
/// runs it at 500 and 1000).
pub const PRESETS: [Preset; 19] = [
    Preset {
        name: "informative",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "informative-farm",
        family: Family::Farm,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative-farm",
        family: Family::Farm,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "informative-blobs",
        family: Family::Blobs,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative-blobs",
        family: Family::Blobs,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "ablation-m",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_M,
    },
    Preset {
        name: "ablation-init",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_INIT,
    },
    Preset {
        name: "ablation-segmentation",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "fleet",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &FLEET,
    },
    Preset {
        name: "ablation-noise",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_NOISE,
    },
    Preset {
        name: "fleet-extended",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &FLEET_EXTENDED,
    },
    Preset {
        name: "ablation-segmentation-farm",
        family: Family::Farm,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "ablation-segmentation-blobs",
        family: Family::Blobs,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "ablation-segmentation-uninformative",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION_BOTH,
    },
    Preset {
        name: "ablation-telemetry",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_TELEMETRY,
    },
    Preset {
        name: "real-informative",
        family: Family::Borealtc,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &REAL,
    },
    Preset {
        name: "real-uninformative",
        family: Family::Borealtc,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &REAL,
    },
    Preset {
        name: "scale",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 500,
        replan_every: 10,
        variants: &[],
    },
];

/// The preset called `name`.
pub fn preset(name: &str) -> Option<Preset> {
    PRESETS.iter().copied().find(|p| p.name == name)
}

/// One episode of a study (one row of `episodes.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Preset name.
    pub preset: String,
    /// Family name.
    pub family: String,
    /// Environment seed.
    pub seed: u64,
    /// Map side, cells.
    pub size: usize,
    /// Method name.
    pub method: String,
    /// Ground-truth energy of the driven trajectory, J.
    pub energy_j: f64,
    /// The optimum's energy on the same environment, J.
    pub optimal_j: f64,
    /// `energy_j / optimal_j`.
    pub ratio: f64,
    /// Driven length, m.
    pub length_m: f64,
    /// Plans made.
    pub replans: usize,
    /// Distinct cells measured.
    pub measured_cells: usize,
}

/// Parses `A..B` (half-open).
pub fn parse_seeds(text: &str) -> Result<std::ops::Range<u64>> {
    let (a, b) = text.split_once("..").with_context(|| format!("--seeds must be A..B (half-open), got {text:?}"))?;
    let (a, b): (u64, u64) = (
        a.trim().parse().with_context(|| format!("--seeds: {a:?} is not a whole number"))?,
        b.trim().parse().with_context(|| format!("--seeds: {b:?} is not a whole number"))?,
    );
    if a >= b {
        bail!("--seeds {text}: the range is empty (A must be < B)");
    }
    Ok(a..b)
}

/// Parses `K/N` (1-based shard `K` of `N`).
pub fn parse_shard(text: &str) -> Result<(u64, u64)> {
    let (k, n) = text.split_once('/').with_context(|| format!("--shard must be K/N, got {text:?}"))?;
    let (k, n): (u64, u64) = (
        k.trim().parse().with_context(|| format!("--shard: {k:?} is not a whole number"))?,
        n.trim().parse().with_context(|| format!("--shard: {n:?} is not a whole number"))?,
    );
    if n == 0 || k == 0 || k > n {
        bail!("--shard {text}: need 1 <= K <= N");
    }
    Ok((k, n))
}

/// The shard `K/N` of a Slurm job array task, from its environment: `K = SLURM_ARRAY_TASK_ID −
/// SLURM_ARRAY_TASK_MIN + 1` and `N = SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1` (so
/// `--array=0-3` and `--array=1-4` both give shards 1/4 … 4/4), or with only
/// `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT`, `K = ID + 1` of `N = COUNT` (IDs from 0).
/// `None` outside an array task. An array with a step or gaps (`COUNT ≠ MAX − MIN + 1`) is
/// refused: its tasks would not cover the shards. `get` reads a variable (`std::env::var`).
pub fn slurm_shard(get: impl Fn(&str) -> Option<String>) -> Result<Option<(u64, u64)>> {
    let Some(id) = get("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
    let num = |name: &str, text: &str| -> Result<u64> {
        text.trim().parse().with_context(|| format!("{name}={text:?} is not a whole number"))
    };
    let id = num("SLURM_ARRAY_TASK_ID", &id)?;
    let count = get("SLURM_ARRAY_TASK_COUNT").map(|c| num("SLURM_ARRAY_TASK_COUNT", &c)).transpose()?;
    let (k, n) = match (get("SLURM_ARRAY_TASK_MIN"), get("SLURM_ARRAY_TASK_MAX")) {
        (Some(lo), Some(hi)) => {
            let (lo, hi) = (num("SLURM_ARRAY_TASK_MIN", &lo)?, num("SLURM_ARRAY_TASK_MAX", &hi)?);
            if !(lo <= id && id <= hi) {
                bail!("SLURM_ARRAY_TASK_ID={id} is outside SLURM_ARRAY_TASK_MIN..=MAX = {lo}..={hi}");
            }
            let n = hi - lo + 1;
            if let Some(c) = count
                && c != n
            {
                bail!(
                    "the Slurm array {lo}-{hi} has {c} tasks, not {n}: an array with a step or gaps does not cover the shards; use --array={lo}-{hi} (or give --shard K/N)"
                );
            }
            (id - lo + 1, n)
        }
        _ => {
            let Some(c) = count else {
                bail!(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_MIN/MAX nor SLURM_ARRAY_TASK_COUNT is; give --shard K/N"
                )
            };
            if id >= c {
                bail!("SLURM_ARRAY_TASK_ID={id} with SLURM_ARRAY_TASK_COUNT={c}: IDs must run from 0 (or set MIN/MAX)");
            }
            (id + 1, c)
        }
    };
    Ok(Some((k, n)))
}

/// The seeds of shard `K/N` of `seeds`: every `N`-th seed starting at the `K`-th.
pub fn shard_seeds(seeds: std::ops::Range<u64>, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        None => seeds.collect(),
        Some((k, n)) => seeds.clone().filter(|s| (s - seeds.start) % n == k - 1).collect(),
    }
}

/// Runs every method on the environment of every seed (in parallel; rows sorted by seed and
/// method, so the output does not depend on the number of threads). `on_done` is called once
/// per finished environment (for a progress bar).
pub fn run_study(preset: &Preset, seeds: &[u64], size: usize, on_done: &(dyn Fn() + Sync)) -> Result<Vec<EpisodeRow>> {
    let per_seed: Vec<Result<Vec<EpisodeRow>>> = seeds
        .par_iter()
        .map(|&seed| {
            let spec = EnvironmentSpec {
                family: preset.family,
                prior: preset.prior,
                size,
                seed,
                replan_every: preset.replan_every,
            };
            let scenario = generate(&spec)?;
            let mut runs: Vec<(String, terrawatt_nav::Episode)> = Vec::new();
            let mut fleet_rows: Vec<(String, f64, f64, f64, usize, usize)> = Vec::new();
            for m in Method::ALL {
                runs.push((m.name().to_owned(), scenario.run(m, terrawatt_nav::Snapshots::Skip)?));
            }
            for v in preset.variants {
                let mut file = scenario.file.clone();
                if v.honest_prior {
                    let classes: Vec<u16> = scenario.world.map.classes_present().iter().map(|c| c.0).collect();
                    file.gp = honest_config(preset.family, preset.prior, &classes, file.gp.noise_std);
                }
                file.optimism_kappa = v.kappa;
                file.fit_hyperparameters = v.fit_hyperparameters;
                if let Some(m) = v.replan_every {
                    file.replan_every = m;
                }
                if let Some(h) = v.high_init_j_per_m {
                    file.init = crate::Init::High(h);
                }
                if let Some(n) = v.noise_std {
                    file.measurement_noise_std = n;
                }
                file.outlier_clip_k = v.outlier_clip_k;
                let mut variant = crate::Scenario::in_memory(file, scenario.world.clone())?;
                if let Some(f) = v.mislabel_fraction {
                    let (wrong, _) = crate::families::mislabel(scenario.world.map.classes(), f, seed ^ 0x5E6);
                    let robot = terrawatt_terrain::TerrainMap::new(wrong, scenario.world.map.cell_size_m())?
                        .with_impassable(scenario.world.map.impassable_classes().iter().copied());
                    variant.robot_map = Some(robot);
                }
                if let Some((k, shared)) = v.fleet {
                    let robots = crate::families::fleet_endpoints(&variant, k, seed)?;
                    let sharing = if shared { crate::Sharing::OneEstimate } else { crate::Sharing::EachOwn };
                    let eps = variant.run_robots(&robots, sharing)?;
                    let graph = scenario.world.truth_graph()?;
                    let mut optimal = 0.0;
                    for &(s, g) in &robots {
                        optimal += terrawatt_planners::dijkstra(&graph, s, g)?.cost_j;
                    }
                    let sum = |f: fn(&terrawatt_nav::Episode) -> f64| eps.iter().map(f).sum::<f64>();
                    fleet_rows.push((
                        v.name.to_owned(),
                        sum(|e| e.energy_j),
                        optimal,
                        sum(|e| e.length_m),
                        eps.iter().map(|e| e.replans).sum(),
                        eps.iter().map(|e| e.measured_cells).sum(),
                    ));
                    continue;
                }
                if let Some(turn) = v.telemetry_turn_j_per_rad {
                    let mut sensor = telemetry_sensor(turn, seed ^ 0x7E1E)?;
                    runs.push((v.name.to_owned(), variant.run_with_sensor(Method::Ours, &mut sensor)?));
                    continue;
                }
                runs.push((v.name.to_owned(), variant.run(Method::Ours, terrawatt_nav::Snapshots::Skip)?));
            }
            let optimal_j = runs[3].1.energy_j;
            on_done();
            let fleet = fleet_rows.into_iter().map(|(name, energy_j, optimal_j, length_m, replans, measured_cells)| {
                EpisodeRow {
                    preset: preset.name.to_owned(),
                    family: preset.family.name().to_owned(),
                    seed,
                    size,
                    method: name,
                    energy_j,
                    optimal_j,
                    ratio: energy_j / optimal_j,
                    length_m,
                    replans,
                    measured_cells,
                }
            });
            Ok(runs
                .into_iter()
                .map(|(name, e)| EpisodeRow {
                    preset: preset.name.to_owned(),
                    family: preset.family.name().to_owned(),
                    seed,
                    size,
                    method: name,
                    energy_j: e.energy_j,
                    optimal_j,
                    ratio: e.energy_j / optimal_j,
                    length_m: e.length_m,
                    replans: e.replans,
                    measured_cells: e.measured_cells,
                })
                .chain(fleet)
                .collect())
        })
        .collect();
    let mut rows = Vec::new();
    for r in per_seed {
        rows.extend(r?);
    }
    Ok(rows)
}

/// Reads an `episodes.csv`.
pub fn read_episodes(path: &Path) -> Result<Vec<EpisodeRow>> {
    let mut rdr = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    rdr.deserialize().enumerate().map(|(i, r)| r.with_context(|| format!("{} row {}", path.display(), i + 2))).collect()
}

/// Sorts rows by seed and method (table order) and rejects duplicates and mixed studies.
pub fn merge_rows(mut rows: Vec<EpisodeRow>) -> Result<Vec<EpisodeRow>> {
    // Table methods first, then the preset's variants in the preset's order.
    let variants: Vec<&str> = rows
        .first()
        .and_then(|r| preset(&r.preset))
        .map(|p| p.variants.iter().map(|v| v.name).collect())
        .unwrap_or_default();
    let order = |m: &str| match Method::parse(m) {
        Some(m) => Method::ALL.iter().position(|x| *x == m).unwrap_or(0),
        None => 4 + variants.iter().position(|v| *v == m).unwrap_or(usize::MAX - 4),
    };
    rows.sort_by(|a, b| (a.seed, order(&a.method), &a.method).cmp(&(b.seed, order(&b.method), &b.method)));
    for w in rows.windows(2) {
        if w[0].seed == w[1].seed && w[0].method == w[1].method {
            bail!("seed {} method {} appears twice: overlapping shards?", w[0].seed, w[0].method);
        }
        if w[0].preset != w[1].preset || w[0].size != w[1].size {
            bail!(
                "rows of different studies ({} at {} vs {} at {}) cannot be merged",
                w[0].preset,
                w[0].size,
                w[1].preset,
                w[1].size
            );
        }
    }
    Ok(rows)
}

/// Mean, median and 95% bootstrap CI of one method's ratios.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodStats {
    /// Method name.
    pub method: String,
    /// Mean ratio.
    pub mean: f64,
    /// Median ratio.
    pub median: f64,
    /// 95% percentile-bootstrap CI of the mean (2000 resamples, fixed seed).
    pub ci: (f64, f64),
}

/// The methods present in `rows`, in row order.
fn methods_of(rows: &[EpisodeRow]) -> Vec<&str> {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    methods
}

/// Per-method statistics of the ratio to the optimum.
pub fn method_stats(rows: &[EpisodeRow]) -> Vec<MethodStats> {
    methods_of(rows)
        .into_iter()
        .map(|m| {
            let v: Vec<f64> = rows.iter().filter(|r| r.method == m).map(|r| r.ratio).collect();
            MethodStats {
                method: m.to_owned(),
                mean: mean(&v),
                median: median(&v),
                ci: bootstrap_mean_ci(&v, 0.95, 2000, 20_261_213),
            }
        })
        .collect()
}

/// The summary: per method the mean, median and 95% bootstrap CI of the ratio to the optimum;
/// paired comparisons of ours against each baseline (wins, losses, Wilcoxon signed-rank p).
pub fn summary_markdown(rows: &[EpisodeRow]) -> String {
    let mut s = String::new();
    let Some(first) = rows.first() else {
        return "# Study\n\nNo episodes.\n".into();
    };
    let methods = methods_of(rows);
    let ratios = |m: &str| -> std::collections::BTreeMap<u64, f64> {
        rows.iter().filter(|r| r.method == m).map(|r| (r.seed, r.ratio)).collect()
    };
    let n_env = ratios(Method::Ours.name()).len();
    let (lo, hi) = (rows.iter().map(|r| r.seed).min().unwrap_or(0), rows.iter().map(|r| r.seed).max().unwrap_or(0));
    let _ = writeln!(
        s,
        "# Study `{}`\n\nFamily {}, {}×{} cells of 1 m; {} environments (seeds {}..{}). Ratios are energy / optimal energy on the same environment.\n",
        first.preset,
        first.family,
        first.size,
        first.size,
        n_env,
        lo,
        hi + 1
    );
    s.push_str(
        "| method | mean ratio | median | 95% CI of the mean (bootstrap, 2000 resamples) |\n|---|---|---|---|\n",
    );
    for st in method_stats(rows) {
        let _ = writeln!(s, "| {} | {:.4} | {:.4} | [{:.4}, {:.4}] |", st.method, st.mean, st.median, st.ci.0, st.ci.1);
    }
    s.push_str("\nPaired comparisons (same environments): difference = ratio of the first − ratio of the second; a win is a lower ratio.\n\n");
    s.push_str("| comparison | wins | losses | ties | mean difference | Wilcoxon signed-rank p (two-sided) |\n|---|---|---|---|---|---|\n");
    let ours_like: Vec<&str> = methods.iter().copied().filter(|m| m.starts_with("ours")).collect();
    let mut pairs: Vec<(&str, &str)> = Vec::new();
    for o in &ours_like {
        if let Some(base) = o.strip_suffix("-shared") {
            // A fleet is compared with the same robots, each with its own GP.
            if let Some(ind) = methods.iter().find(|m| m.strip_suffix("-independent") == Some(base)) {
                pairs.push((o, ind));
            }
            continue;
        }
        if o.ends_with("-independent") {
            continue;
        }
        for b in ["shortest", "local"] {
            pairs.push((o, b));
        }
        if *o != "ours" {
            pairs.push((o, "ours"));
        }
    }
    for (a, b) in pairs {
        let (ra, rb) = (ratios(a), ratios(b));
        let d: Vec<f64> = ra.iter().filter_map(|(seed, r)| rb.get(seed).map(|o| r - o)).collect();
        let wins = d.iter().filter(|v| **v < -1e-12).count();
        let losses = d.iter().filter(|v| **v > 1e-12).count();
        let w = wilcoxon(&d);
        let _ = writeln!(
            s,
            "| {a} vs {b} | {wins} | {losses} | {} | {:+.4} | {:.3e} |",
            d.len() - wins - losses,
            mean(&d),
            w.p_value
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsing() {
        assert_eq!(parse_seeds("0..200").unwrap(), 0..200);
        assert!(parse_seeds("5..5").is_err() && parse_seeds("a..b").is_err() && parse_seeds("3").is_err());
        assert_eq!(parse_shard("2/4").unwrap(), (2, 4));
        fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| (*v).to_owned())
        }
        assert_eq!(slurm_shard(env(&[])).unwrap(), None);
        let one_based = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(slurm_shard(env(&one_based)).unwrap(), Some((3, 4)));
        let zero_based = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "3")];
        assert_eq!(slurm_shard(env(&zero_based)).unwrap(), Some((1, 4)));
        assert_eq!(
            slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "5")])).unwrap(),
            Some((3, 5))
        );
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(slurm_shard(env(&stepped)).unwrap_err().to_string().contains("step or gaps"));
        assert!(slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "5")])).is_err());
        assert!(slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "1")])).is_err());
        assert!(parse_shard("0/4").is_err() && parse_shard("5/4").is_err() && parse_shard("1/0").is_err());
        assert_eq!(shard_seeds(10..20, Some((2, 3))), vec![11, 14, 17]);
        let mut all: Vec<u64> = (1..=3).flat_map(|k| shard_seeds(10..20, Some((k, 3)))).collect();
        all.sort_unstable();
        assert_eq!(all, (10..20).collect::<Vec<_>>(), "shards partition the seeds");
    }

    #[test]
    fn shards_merge_into_the_single_run() {
        let p = preset("informative").unwrap();
        let size = 20;
        let seeds: Vec<u64> = (0..6).collect();
        let whole = merge_rows(run_study(&p, &seeds, size, &|| {}).unwrap()).unwrap();
        let mut parts = Vec::new();
        for k in 1..=3 {
            parts.extend(run_study(&p, &shard_seeds(0..6, Some((k, 3))), size, &|| {}).unwrap());
        }
        let merged = merge_rows(parts).unwrap();
        assert_eq!(whole, merged);
        assert_eq!(summary_markdown(&whole), summary_markdown(&merged));
        let mut dup = merged.clone();
        dup.push(merged[0].clone());
        assert!(merge_rows(dup).is_err());
        // Pools of different sizes give the same rows.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let single = pool.install(|| merge_rows(run_study(&p, &seeds, size, &|| {}).unwrap()).unwrap());
        assert_eq!(single, whole);
        assert!(summary_markdown(&whole).contains("| ours vs shortest |"));
    }
}
