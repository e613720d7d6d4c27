//! Environment families generated from a seed, for studies (docs/studies.md).
//!
//! Every environment: a square map of `size × size` cells of 1 m, terrain classes laid out by
//! the family, per-site class levels, a ±5% smooth within-class variation (one std), a start
//! near the bottom-left corner and a goal near the top-right one, reachable on the truth.
//!
//! Two kinds of prior knowledge:
//! - *informative*: each class has a typical cost (35, 60, 110, 45, 80 J/m for classes 0–4); a
//!   site scales it by `U(0.8, 1.2)`; the robot's admissible prior for a class is its lower
//!   bound `0.8 × typical` (method.md §5);
//! - *uninformative*: each site draws every class's level from `U(30, 90)` J/m, unrelated to the
//!   class; the robot knows one global lower bound, 30 J/m.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use terrawatt_nav::{ClassPrior, GpConfig, KernelKind, World};
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

use terrawatt_borealtc::ClassSeries;
use terrawatt_experiments::{GeneratedTruth, Init, Scenario, ScenarioFile, TruthSource};

/// Layout families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Family {
    /// Voronoi regions of three classes (12 sites).
    Voronoi,
    /// A farm: crop rows (impassable) in a field with dirt paths between groups of rows and
    /// headland roads, grass around.
    Farm,
    /// Blobs of four or five classes on a background class.
    Blobs,
    /// Voronoi regions of the five BorealTC terrains (15 sites), each cell's truth a real
    /// measured metre of its terrain (the series of `terrawatt_borealtc::load_study_series`, passed
    /// to [`generate`]).
    Borealtc,
}

impl Family {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Family::Voronoi => "voronoi",
            Family::Farm => "farm",
            Family::Blobs => "blobs",
            Family::Borealtc => "borealtc",
        }
    }
}

/// Which prior knowledge the robot has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Prior {
    /// Per-class typical costs, per-class lower bounds.
    Informative,
    /// Levels unrelated to the class, one global lower bound.
    Uninformative,
}

/// Typical cost of classes 0–4, J/m.
pub const TYPICAL_J_PER_M: [f64; 5] = [35.0, 60.0, 110.0, 45.0, 80.0];

/// Everything that defines one generated environment and its run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvironmentSpec {
    /// Layout.
    pub family: Family,
    /// Prior knowledge.
    pub prior: Prior,
    /// Side in cells (1 m each).
    pub size: usize,
    /// Seed of the layout, levels, variation and measurement noise.
    pub seed: u64,
    /// Replan every `m` new cells.
    pub replan_every: usize,
}

fn classes_of(family: Family, size: usize, rng: &mut ChaCha8Rng) -> (Grid<ClassId>, Vec<u16>, Vec<u16>) {
    let n = size;
    #[allow(clippy::cast_precision_loss, reason = "small")]
    let nf = n as f64;
    let mut classes = vec![0u16; n * n];
    let mut impassable = Vec::new();
    let used: Vec<u16> = match family {
        Family::Voronoi | Family::Borealtc => {
            let (sites, kinds) = if family == Family::Borealtc { (15u16, 5u16) } else { (12, 3) };
            let sites: Vec<(f64, f64, u16)> =
                (0..sites).map(|i| (rng.random_range(0.0..nf), rng.random_range(0.0..nf), i % kinds)).collect();
            for y in 0..n {
                for x in 0..n {
                    #[allow(clippy::cast_precision_loss, reason = "small")]
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let nearest = sites
                        .iter()
                        .min_by(|a, b| {
                            ((a.0 - px).powi(2) + (a.1 - py).powi(2))
                                .total_cmp(&((b.0 - px).powi(2) + (b.1 - py).powi(2)))
                        })
                        .map_or(0, |s| s.2);
                    classes[y * n + x] = nearest;
                }
            }
            (0..kinds).collect()
        }
        Family::Farm => {
            // Grass (1) everywhere; a field from 15% to 85% of the map: crop rows (2, impassable)
            // every 3rd column, grouped by 4 with a dirt path (0) between groups; headland
            // roads (0) above and below the field.
            classes.fill(1);
            let (lo, hi) = (n * 15 / 100, n * 85 / 100);
            for y in lo..hi {
                for x in lo..hi {
                    let col = x - lo;
                    let group = col % 14;
                    classes[y * n + x] = if group >= 12 {
                        0
                    } else if col % 3 == 0 {
                        2
                    } else {
                        1
                    };
                }
            }
            for x in lo.saturating_sub(2)..(hi + 2).min(n) {
                for y in [lo.saturating_sub(2), lo.saturating_sub(1), hi, (hi + 1).min(n - 1)] {
                    classes[y * n + x] = 0;
                }
            }
            impassable.push(2);
            vec![0, 1, 2]
        }
        Family::Blobs => {
            let k: u16 = rng.random_range(4..6);
            for _ in 0..12 {
                let (cx, cy) = (rng.random_range(0.0..nf), rng.random_range(0.0..nf));
                let r = rng.random_range(nf / 10.0..nf / 4.0);
                let c = rng.random_range(1..k);
                for y in 0..n {
                    for x in 0..n {
                        #[allow(clippy::cast_precision_loss, reason = "small")]
                        let d2 = (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2);
                        if d2 < r * r {
                            classes[y * n + x] = c;
                        }
                    }
                }
            }
            (0..k).collect()
        }
    };
    let grid = Grid::from_vec(n, n, classes.into_iter().map(ClassId).collect()).unwrap_or_else(|_| unreachable!());
    (grid, used, impassable)
}

/// The first passable cell reachable in a spiral-free scan of a corner region.
fn corner_cell(map: &TerrainMap, from_x: bool, from_y: bool, rng: &mut ChaCha8Rng) -> Option<Cell> {
    let n = map.width();
    let span = (n / 5).max(1);
    for _ in 0..200 {
        let (dx, dy) = (rng.random_range(0..span), rng.random_range(0..span));
        let x = if from_x { dx } else { n - 1 - dx };
        let y = if from_y { dy } else { n - 1 - dy };
        let c = Cell::new(x, y);
        if map.is_passable(c) {
            return Some(c);
        }
    }
    None
}

/// `k` robots' (start, goal) pairs on a generated scenario: the scenario's own pair first, then
/// starts near the bottom-left and goals near the top-right corner drawn from `seed`, each pair
/// connected on the truth. Fails if the truth's graph cannot be built or 1000 draws do not give
/// `k` connected pairs (never a silently smaller fleet).
pub fn fleet_endpoints(scenario: &Scenario, k: usize, seed: u64) -> Result<Vec<(Cell, Cell)>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xF1EE7);
    let map = &scenario.world.map;
    let mut out = vec![(scenario.start(), scenario.goal())];
    let graph = scenario.world.truth_graph().context("the fleet's endpoints need the truth's graph")?;
    let mut tries = 0;
    while out.len() < k && tries < 1000 {
        tries += 1;
        if let (Some(s), Some(g)) = (corner_cell(map, true, false, &mut rng), corner_cell(map, false, true, &mut rng))
            && terrawatt_planners::dijkstra(&graph, s, g).is_ok()
        {
            out.push((s, g));
        }
    }
    if out.len() < k {
        bail!("only {} of {k} robots could be given connected corners in 1000 draws (seed {seed})", out.len());
    }
    Ok(out)
}

/// A segmentation with errors: about `fraction` of the cells relabelled, in the two ways a
/// segmentation network errs — boundary shifts (a cell on a class boundary takes its
/// neighbour's class) and spurious patches (a disc of radius 1–3 cells takes a random other
/// class present in the map) — chosen half and half, seeded. Returns the wrong labels and the
/// fraction actually changed.
#[allow(
    clippy::cast_possible_truncation,
    clippy::cast_possible_wrap,
    clippy::cast_sign_loss,
    reason = "map coordinates are below the cell limit (2^24 cells), so they fit i64 and come back non-negative after clamping"
)]
pub fn mislabel(classes: &Grid<ClassId>, fraction: f64, seed: u64) -> (Grid<ClassId>, f64) {
    let (w, h) = classes.shape();
    let mut out = classes.clone();
    let present: Vec<ClassId> = {
        let mut v: Vec<ClassId> = classes.as_slice().to_vec();
        v.sort_unstable();
        v.dedup();
        v
    };
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "counts")]
    let target = (fraction.clamp(0.0, 1.0) * (w * h) as f64).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let changed = |out: &Grid<ClassId>| out.as_slice().iter().zip(classes.as_slice()).filter(|(a, b)| a != b).count();
    let mut guard = 0;
    while changed(&out) < target && present.len() > 1 && guard < 100 * (w * h) {
        guard += 1;
        let (x, y) = (rng.random_range(0..w), rng.random_range(0..h));
        if rng.random_bool(0.5) {
            // Boundary shift: copy a 4-neighbour's label if it differs.
            let (dx, dy) = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)][rng.random_range(0..4)];
            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
            if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                let n = out[Cell::new(nx as usize, ny as usize)];
                if let Some(c) = out.get_mut(Cell::new(x, y)) {
                    *c = n;
                }
            }
        } else {
            let r: i64 = rng.random_range(1..4);
            let c = present[rng.random_range(0..present.len())];
            for yy in (y as i64 - r).max(0)..=(y as i64 + r).min(h as i64 - 1) {
                for xx in (x as i64 - r).max(0)..=(x as i64 + r).min(w as i64 - 1) {
                    if (xx - x as i64).pow(2) + (yy - y as i64).pow(2) <= r * r
                        && let Some(cell) = out.get_mut(Cell::new(xx as usize, yy as usize))
                    {
                        *cell = c;
                    }
                }
            }
        }
    }
    #[allow(clippy::cast_precision_loss, reason = "counts")]
    let actual = changed(&out) as f64 / (w * h) as f64;
    (out, actual)
}

/// The "honest" prior of the extended method for a prior kind: mean = the typical cost of past
/// sites, class-offset std = their spread (informative: `typical · 0.4/√12`, the std of
/// `U(0.8, 1.2)·typical`; uninformative: 60 J/m and `60/√12`, the mean and std of `U(30, 90)`),
/// signal std = 5% of the mean (the within-class variation), length scale 4 m.
pub fn honest_config(
    family: Family,
    prior: Prior,
    classes: &[u16],
    noise_std: f64,
    real: Option<&[ClassSeries]>,
) -> GpConfig {
    if family == Family::Borealtc
        && let Some(series) = real
    {
        return honest_real_config(prior, classes, series);
    }
    let p = |mean: f64, offset_std: f64| ClassPrior { mean, signal_std: 0.05 * mean, length_scale_m: 4.0, offset_std };
    let per_class: BTreeMap<u16, ClassPrior> = classes
        .iter()
        .map(|&c| {
            let typical = TYPICAL_J_PER_M[usize::from(c)];
            let prior = match prior {
                Prior::Informative => p(typical, typical * 0.4 / 12f64.sqrt()),
                Prior::Uninformative => p(60.0, 60.0 / 12f64.sqrt()),
            };
            (c, prior)
        })
        .collect();
    let default = per_class.values().next().copied().unwrap_or(p(60.0, 60.0 / 12f64.sqrt()));
    GpConfig { kernel: KernelKind::PerClass, noise_std, default, classes: per_class, approximation: Default::default() }
}

/// The GP noise of the real-measurement worlds, J/m: the σ_ε the marginal likelihood fitted on
/// the BorealTC series is 20–160 (80 on three classes of five; docs/real-data.md).
pub const REAL_NOISE_STD_J_PER_M: f64 = 80.0;
/// The GP's signal std and length scale in the real-measurement worlds (the fitted σ_f is
/// 160–320 J/m, ℓ 1–8 m on four classes of five).
const REAL_SIGNAL: (f64, f64) = (320.0, 4.0);

/// The honest prior of the real-measurement worlds: informative, each class's mean (not its
/// median: a path's energy sums values, and asphalt's heavy tail puts its mean far above its
/// median) with the spread of its runs' medians as the class offset and its robust std as the
/// signal; uninformative, the mean and spread of the five class means for every class.
fn honest_real_config(prior: Prior, classes: &[u16], series: &[ClassSeries]) -> GpConfig {
    let medians: Vec<f64> = series.iter().map(|s| s.mean).collect();
    #[allow(clippy::cast_precision_loss, reason = "five classes")]
    let m = medians.iter().sum::<f64>() / medians.len() as f64;
    #[allow(clippy::cast_precision_loss, reason = "five classes")]
    let spread = (medians.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (medians.len() - 1).max(1) as f64).sqrt();
    let per_class: BTreeMap<u16, ClassPrior> = classes
        .iter()
        .filter_map(|&c| series.get(usize::from(c)).map(|s| (c, s)))
        .map(|(c, s)| {
            let p = match prior {
                Prior::Informative => ClassPrior {
                    mean: s.mean,
                    signal_std: s.robust_std,
                    length_scale_m: REAL_SIGNAL.1,
                    offset_std: s.between_run_std,
                },
                Prior::Uninformative => {
                    ClassPrior { mean: m, signal_std: REAL_SIGNAL.0, length_scale_m: REAL_SIGNAL.1, offset_std: spread }
                }
            };
            (c, p)
        })
        .collect();
    let default = per_class.values().next().copied().unwrap_or(ClassPrior {
        mean: m,
        signal_std: REAL_SIGNAL.0,
        length_scale_m: REAL_SIGNAL.1,
        offset_std: spread,
    });
    GpConfig {
        kernel: KernelKind::PerClass,
        noise_std: REAL_NOISE_STD_J_PER_M,
        default,
        classes: per_class,
        approximation: Default::default(),
    }
}

/// The truth of a real-measurement world: the map's cells in serpentine order (row by row,
/// alternating direction), each class walking through its real series from a seeded starting
/// metre (wrapping around), so horizontally adjacent cells of a region hold consecutive real
/// metres and the real autocorrelation along a track survives on the ground.
fn real_truth(map: &TerrainMap, series: &[ClassSeries], rng: &mut ChaCha8Rng) -> Result<terrawatt_energy::EnergyGrid> {
    let (w, h) = (map.width(), map.height());
    let mut cursor: Vec<usize> = series.iter().map(|s| rng.random_range(0..s.values.len().max(1))).collect();
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for i in 0..w {
            let x = if y % 2 == 0 { i } else { w - 1 - i };
            let c = usize::from(map.classes()[Cell::new(x, y)].0);
            let Some(s) = series.get(c) else { bail!("class {c} has no BorealTC series") };
            out[y * w + x] = s.values[cursor[c] % s.values.len()];
            cursor[c] += 1;
        }
    }
    Ok(terrawatt_energy::EnergyGrid::new(Grid::from_vec(w, h, out)?)?)
}

/// The scenario description of a generated environment.
fn generated_file(
    spec: &EnvironmentSpec,
    (start, goal): (Cell, Cell),
    gp: GpConfig,
    impassable: Vec<u16>,
    truth_energy: TruthSource,
    measurement_noise_std: f64,
) -> ScenarioFile {
    let name = format!("{}-{}", spec.family.name(), spec.seed);
    ScenarioFile {
        classes: PathBuf::from(format!("<generated {name}>")),
        name,
        cell_size_m: 1.0,
        palette: None,
        truth_energy,
        start: (start.x, start.y),
        goal: (goal.x, goal.y),
        gp,
        replan_every: spec.replan_every,
        measurement_noise_std,
        seed: spec.seed,
        impassable,
        local_gp: None,
        init: Init::Admissible,
        optimism_kappa: 0.0,
        fit_hyperparameters: false,
        elevation: None,
        mass_kg: None,
        outlier_clip_k: None,
    }
}

/// Generates the environment of `spec` as a scenario ready to run.
pub fn generate(spec: &EnvironmentSpec, real: Option<&[ClassSeries]>) -> Result<Scenario> {
    if spec.size < 8 {
        bail!("environment size must be at least 8 cells, got {}", spec.size);
    }
    for attempt in 0..20u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(spec.seed.wrapping_mul(1_000_003).wrapping_add(attempt));
        let (classes, used, impassable) = classes_of(spec.family, spec.size, &mut rng);
        let map = TerrainMap::new(classes, 1.0)?.with_impassable(impassable.iter().map(|&c| ClassId(c)));
        if spec.family == Family::Borealtc {
            let Some(series) = real else {
                bail!("the borealtc family needs the BorealTC data (terrawatt study --data-dir data/borealtc)");
            };
            let truth = real_truth(&map, series, &mut rng)?;
            let (Some(start), Some(goal)) =
                (corner_cell(&map, true, false, &mut rng), corner_cell(&map, false, true, &mut rng))
            else {
                continue;
            };
            // The paper's admissible prior: a lower bound per class (its 10th percentile) or one
            // global bound (the least of them), the fitted smoothness, the fitted noise.
            let bound = |c: u16| series.get(usize::from(c)).map_or(0.0, |s| s.p10);
            let global = used.iter().map(|&c| bound(c)).fold(f64::INFINITY, f64::min);
            let prior = |mean: f64| ClassPrior {
                mean,
                signal_std: REAL_SIGNAL.0,
                length_scale_m: REAL_SIGNAL.1,
                offset_std: 0.0,
            };
            let gp = GpConfig {
                kernel: KernelKind::PerClass,
                noise_std: REAL_NOISE_STD_J_PER_M,
                default: prior(global),
                classes: used
                    .iter()
                    .map(|&c| (c, prior(if spec.prior == Prior::Informative { bound(c) } else { global })))
                    .collect(),
                approximation: Default::default(),
            };
            // The robot measures the real value of a cell: real noise, nothing added.
            let truth_source = TruthSource::File(PathBuf::from("<BorealTC metres>"));
            let file = generated_file(spec, (start, goal), gp, impassable, truth_source, 0.0);
            if let Ok(s) = Scenario::in_memory(file, World::new(map, truth)?) {
                return Ok(s);
            }
            continue;
        }
        let mut levels = BTreeMap::new();
        let mut priors = BTreeMap::new();
        for &c in &used {
            let typical = TYPICAL_J_PER_M[usize::from(c)];
            match spec.prior {
                Prior::Informative => {
                    levels.insert(c, typical * rng.random_range(0.8..1.2));
                    priors.insert(c, 0.8 * typical);
                }
                Prior::Uninformative => {
                    levels.insert(c, rng.random_range(30.0..90.0));
                    priors.insert(c, 30.0);
                }
            }
        }
        let truth_spec =
            GeneratedTruth { levels, variation: 0.05, length_scale_m: 4.0, seed: rng.random_range(0..u64::MAX) };
        let truth = truth_spec.generate(&map)?;
        let (Some(start), Some(goal)) =
            (corner_cell(&map, true, false, &mut rng), corner_cell(&map, false, true, &mut rng))
        else {
            continue;
        };
        #[allow(clippy::cast_precision_loss, reason = "small")]
        let length_scale_m = spec.size as f64;
        let prior = |mean: f64| ClassPrior { mean, signal_std: 20.0, length_scale_m, offset_std: 0.0 };
        let gp = GpConfig {
            kernel: KernelKind::PerClass,
            noise_std: 1.0,
            default: prior(priors.values().copied().fold(f64::INFINITY, f64::min)),
            classes: priors.iter().map(|(&c, &m)| (c, prior(m))).collect(),
            approximation: Default::default(),
        };
        let file = generated_file(spec, (start, goal), gp, impassable, TruthSource::Generated(truth_spec), 1.0);
        let world = World::new(map, truth)?;
        if let Ok(s) = Scenario::in_memory(file, world) {
            return Ok(s);
        }
    }
    bail!("could not place a reachable start and goal in {:?} environment {}", spec.family, spec.seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mislabelling_changes_about_the_asked_fraction() {
        let spec =
            EnvironmentSpec { family: Family::Voronoi, prior: Prior::Informative, size: 40, seed: 2, replan_every: 10 };
        let s = generate(&spec, None).unwrap();
        for f in [0.0, 0.05, 0.1, 0.3] {
            let (wrong, actual) = mislabel(s.world.map.classes(), f, 7);
            assert!(actual >= f && actual < f + 0.03, "asked {f}, got {actual}");
            assert_eq!(wrong.shape(), s.world.map.classes().shape());
            assert_eq!(mislabel(s.world.map.classes(), f, 7).0, wrong, "seeded");
        }
    }

    #[test]
    fn environments_are_seeded_and_valid() {
        for family in [Family::Voronoi, Family::Farm, Family::Blobs] {
            for prior in [Prior::Informative, Prior::Uninformative] {
                let spec = EnvironmentSpec { family, prior, size: 32, seed: 5, replan_every: 10 };
                let a = generate(&spec, None).unwrap();
                let b = generate(&spec, None).unwrap();
                assert_eq!(a.world.truth, b.world.truth, "{family:?} seeded");
                assert_eq!((a.file.start, a.file.goal), (b.file.start, b.file.goal));
                let c = generate(&EnvironmentSpec { seed: 6, ..spec }, None).unwrap();
                assert_ne!(a.world.truth, c.world.truth);
                // Admissible: every class's prior mean is at or below its site level.
                let TruthSource::Generated(g) = &a.file.truth_energy else { panic!("generated") };
                for (c, level) in &g.levels {
                    let bound = a.file.gp.prior(*c).mean;
                    assert!(bound <= *level, "{family:?} {prior:?}: class {c} bound {bound} above level {level}");
                }
            }
        }
    }
}
