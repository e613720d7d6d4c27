//! Calibration of path-energy predictions per study family (docs/real-data.md, "Calibration
//! per family"): does the realised energy of a path fall inside the predicted 50% and 90%
//! intervals ([`terrawatt_nav::PathEnergy::interval`]) as often as they say, on the worlds the studies
//! run on — synthetic (Voronoi, blobs, farm) and made of real BorealTC metres?
//!
//! On each environment (informative prior, [`crate::families::generate`]) the robot first
//! drives start → goal with "ours" and measures every cell it enters once (the truth plus the
//! family's measurement noise, seeded; on the real worlds the real value, nothing added). It
//! then asks for the energy of the way back, goal → start, under a GP fitted to those
//! measurements with a prior that is
//!
//! - **honest**: the class means and their spread ([`crate::families::honest_config`]) — what a
//!   user predicting a budget should give;
//! - **honest-std** (real worlds only): the same with each class's plain std as its signal std
//!   (the studies' honest prior takes the robust std, which ignores the tails);
//! - **admissible**: the planner's optimistic lower bound (the scenario's GP, the paper's prior),
//!   which is meant to make the robot explore, not to predict.
//!
//! Three return paths: the one **planned** on the posterior mean, **planned-λ1** on the mean
//! plus one posterior std (the budget planner's λ = 1 candidate, [`terrawatt_nav::budget`]) — both chosen
//! by the estimate — and the **shortest** one (fixed by geometry, independent of the estimate).
//! Their realised energy is the path's energy on the truth
//! ([`terrawatt_planners::GridGraph::path_energy_j`]).
//!
//! On a real world a cell's truth is the metre that was measured there, so beside the latent
//! interval a second one is reported there, **as driven**: the measured cells at their measured
//! values, the others latent plus their own per-metre fluctuation `σ_ε²·Σwⱼ²` (on a robot σ_ε
//! is energy really spent, not a sensor error). On the synthetic worlds the noise is the
//! sensor's and the truth is the latent field, so the latent interval is the right one there.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use anyhow::{Context, Result, bail};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use terrawatt_energy::{EnergyGrid, Measurement};
use terrawatt_nav::{GpConfig, MapEstimator, PathEnergy};
use terrawatt_terrain::Cell;

use terrawatt_borealtc::ClassSeries;
use terrawatt_experiments::{Check, Expected, Method};

use crate::families::{EnvironmentSpec, Family, Prior, generate, honest_config};

/// The families a calibration report covers, in its order.
pub const FAMILIES: [Family; 4] = [Family::Voronoi, Family::Blobs, Family::Farm, Family::Borealtc];

/// Environments per family in the committed report (`cargo xtask reproduce-table`): 1000, so
/// that a 90% coverage has a binomial std of about 1 point.
pub const REPORT_SEEDS: std::ops::Range<u64> = 0..1000;

/// Map side of the committed report, cells (the studies' default).
pub const REPORT_SIZE: usize = 48;

/// How far (percentage points) a coverage of the report may move from its expectation.
pub const COVERAGE_TOLERANCE_PP: f64 = 1.0;

/// How far (percentage points) a synthetic family's coverage under the honest prior may be from
/// nominal (the target).
pub const NOMINAL_TOLERANCE_PP: f64 = 5.0;

/// One prediction of one environment.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRow {
    /// The family.
    pub family: Family,
    /// The environment's seed.
    pub seed: u64,
    /// `honest`, `honest-std` (real worlds only) or `admissible`.
    pub prior: &'static str,
    /// `planned` (on the posterior mean), `planned-λ1` (on the mean plus one posterior std,
    /// the budget planner's λ = 1 candidate) or `shortest`.
    pub path: &'static str,
    /// Distinct cells measured on the way out.
    pub measured_cells: usize,
    /// Cells of the return path.
    pub path_cells: usize,
    /// The predicted energy of the return path: its latent part.
    pub latent: PathEnergy,
    /// The prediction as driven: measured cells exact, the others latent plus their per-metre
    /// fluctuation (`predict`).
    pub driven: PathEnergy,
    /// Its energy on the truth, J.
    pub realised_j: f64,
}

impl CalibrationRow {
    fn prediction(&self, driven: bool) -> &PathEnergy {
        if driven { &self.driven } else { &self.latent }
    }

    /// `(realised − mean) / std` under the latent or the as-driven prediction.
    pub fn z(&self, driven: bool) -> f64 {
        let p = self.prediction(driven);
        (self.realised_j - p.mean_j) / p.std_j
    }

    /// Whether the realised energy is inside the central interval of `level`.
    pub fn inside(&self, level: f64, driven: bool) -> bool {
        let (a, b) = self.prediction(driven).interval(level);
        a <= self.realised_j && self.realised_j <= b
    }
}

/// The energy of `cells` under the estimate: the mean and std of its latent part, and the
/// prediction "as driven" — the measured cells at their measured values (exact: on a real world
/// a cell's value is the metre that was measured there), the others latent plus their own
/// per-metre fluctuation `σ_ε²·Σwⱼ²`.
fn predict(est: &MapEstimator, cells: &[Cell], measured: &BTreeMap<Cell, f64>) -> Result<(PathEnergy, PathEnergy)> {
    let weights = est.path_weights(cells)?;
    let latent = est.weighted_energy(&weights)?;
    let (known, unknown): (BTreeMap<Cell, f64>, BTreeMap<Cell, f64>) =
        weights.into_iter().partition(|(c, _)| measured.contains_key(c));
    let rest = est.weighted_energy(&unknown)?;
    let known_j: f64 = known.iter().map(|(c, w)| w * measured[c]).sum();
    let noise = est.noise_std() * unknown.values().map(|w| w * w).sum::<f64>().sqrt();
    Ok((latent, PathEnergy { mean_j: known_j + rest.mean_j, std_j: rest.std_j.hypot(noise) }))
}

/// The rows of one environment: each prior × three return paths.
fn environment_rows(
    family: Family,
    size: usize,
    seed: u64,
    real: Option<&[ClassSeries]>,
) -> Result<Vec<CalibrationRow>> {
    let spec = EnvironmentSpec { family, prior: Prior::Informative, size, seed, replan_every: 10 };
    let scenario = generate(&spec, real)?;
    let world = &scenario.world;
    let map = &world.map;
    let out = scenario.run(Method::Ours, terrawatt_nav::Snapshots::Skip)?;
    // The way out's measurements: each entered cell once (the start is where it stood).
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xCA1B_0000);
    let noise = scenario.file.measurement_noise_std;
    let mut measured = BTreeMap::new();
    let mut measurements = Vec::new();
    for &cell in &out.cells[1..] {
        if let std::collections::btree_map::Entry::Vacant(slot) = measured.entry(cell) {
            let e: f64 = StandardNormal.sample(&mut rng);
            let m = Measurement { cell, energy_j_per_m: world.truth.grid()[cell] + noise * e };
            slot.insert(m.energy_j_per_m);
            measurements.push(m);
        }
    }
    let truth = world.truth_graph()?;
    let (back_from, back_to) = (scenario.goal(), scenario.start());
    let uniform = EnergyGrid::new(terrawatt_terrain::Grid::filled(map.width(), map.height(), 1.0)?)?
        .with_impassable_classes(map)?;
    let shortest =
        terrawatt_planners::dijkstra(&world.graph(&uniform, terrawatt_nav::Gravity::Ignore)?, back_from, back_to)?
            .cells;
    let classes: Vec<u16> = map.classes_present().iter().map(|c| c.0).collect();
    let mut priors: Vec<(&'static str, GpConfig)> = vec![
        ("honest", honest_config(family, Prior::Informative, &classes, scenario.file.gp.noise_std, real)),
        ("admissible", scenario.ours_config()),
    ];
    if family == Family::Borealtc {
        // The honest prior with each class's plain std as its signal: the studies' honest prior
        // takes the robust std (better for planning, docs/studies.md), which is 24 J/m on
        // asphalt against a plain std of 489.
        let series = real.context("the borealtc family needs the BorealTC series")?;
        let mut c = priors[0].1.clone();
        for (k, p) in &mut c.classes {
            if let Some(s) = series.get(usize::from(*k)) {
                p.signal_std = s.std;
            }
        }
        priors.push(("honest-std", c));
    }
    let mut rows = Vec::with_capacity(3 * priors.len());
    for (prior, config) in priors {
        let mut est = MapEstimator::new(map, &config)?;
        est.add(&measurements)?;
        let mean = EnergyGrid::new(est.mean()?.map(|v| v.max(1e-3)))?.with_impassable_classes(map)?;
        let planned =
            terrawatt_planners::dijkstra(&world.graph(&mean, terrawatt_nav::Gravity::Ignore)?, back_from, back_to)?
                .cells;
        // The budget planner's λ = 1 candidate (`terrawatt_nav::budget`): planned on μ + σ.
        let post = est.posterior()?;
        let cautious =
            post.mean.as_slice().iter().zip(post.variance.as_slice()).map(|(m, v)| (m + v.max(0.0).sqrt()).max(1e-3));
        let cautious =
            EnergyGrid::new(terrawatt_terrain::Grid::from_vec(map.width(), map.height(), cautious.collect())?)?
                .with_impassable_classes(map)?;
        let cautious =
            terrawatt_planners::dijkstra(&world.graph(&cautious, terrawatt_nav::Gravity::Ignore)?, back_from, back_to)?
                .cells;
        for (path, cells) in [("planned", &planned), ("planned-λ1", &cautious), ("shortest", &shortest)] {
            let (latent, driven) = predict(&est, cells, &measured)?;
            let (realised_j, _) = truth.path_energy_j(cells)?;
            rows.push(CalibrationRow {
                family,
                seed,
                prior,
                path,
                measured_cells: measured.len(),
                path_cells: cells.len(),
                latent,
                driven,
                realised_j,
            });
        }
    }
    Ok(rows)
}

/// Runs the calibration of `family` on the environments of `seeds` (in parallel; rows in seed
/// order whatever the thread count).
pub fn run(family: Family, size: usize, seeds: &[u64], real: Option<&[ClassSeries]>) -> Result<Vec<CalibrationRow>> {
    let per_seed: Vec<Result<Vec<CalibrationRow>>> = seeds
        .par_iter()
        .map(|&seed| {
            environment_rows(family, size, seed, real)
                .with_context(|| format!("calibration, {} environment {seed}", family.name()))
        })
        .collect();
    let mut rows = Vec::new();
    for r in per_seed {
        rows.extend(r?);
    }
    Ok(rows)
}

/// The coverage of one (family, prior, path, interval) group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coverage {
    /// Family name.
    pub family: String,
    /// `honest`, `honest-std` or `admissible`.
    pub prior: String,
    /// `planned`, `planned-λ1` or `shortest`.
    pub path: String,
    /// `latent` or `as-driven`.
    pub interval: String,
    /// Environments.
    pub n: usize,
    /// Percentage inside the 50% interval.
    pub in_50_pct: f64,
    /// Percentage inside the 90% interval.
    pub in_90_pct: f64,
    /// Mean of `(realised − mean)/std`.
    pub mean_z: f64,
    /// Std of `(realised − mean)/std` (1 when the std is right).
    pub std_z: f64,
}

/// The coverages of `rows`, grouped in a fixed order (families as [`FAMILIES`], honest before
/// honest-std before admissible, planned before planned-λ1 before shortest, latent before as-driven — the latter
/// only on the real worlds).
#[allow(clippy::cast_precision_loss, reason = "counts of a few thousand predictions are exact in f64")]
pub fn coverages(rows: &[CalibrationRow]) -> Vec<Coverage> {
    let mut out = Vec::new();
    for family in FAMILIES {
        for prior in ["honest", "honest-std", "admissible"] {
            for path in ["planned", "planned-λ1", "shortest"] {
                let group: Vec<&CalibrationRow> =
                    rows.iter().filter(|r| r.family == family && r.prior == prior && r.path == path).collect();
                if group.is_empty() {
                    continue;
                }
                let noise_options: &[bool] = if family == Family::Borealtc { &[false, true] } else { &[false] };
                for &with_noise in noise_options {
                    #[allow(clippy::cast_precision_loss, reason = "hundreds of environments")]
                    let n = group.len() as f64;
                    let pct =
                        |level: f64| 100.0 * group.iter().filter(|r| r.inside(level, with_noise)).count() as f64 / n;
                    let z: Vec<f64> = group.iter().map(|r| r.z(with_noise)).collect();
                    let mean_z = terrawatt_experiments::stats::mean(&z);
                    let std_z = (z.iter().map(|v| (v - mean_z).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
                    out.push(Coverage {
                        family: family.name().to_owned(),
                        prior: prior.to_owned(),
                        path: path.to_owned(),
                        interval: if with_noise { "as-driven" } else { "latent" }.to_owned(),
                        n: group.len(),
                        in_50_pct: pct(0.5),
                        in_90_pct: pct(0.9),
                        mean_z,
                        std_z,
                    });
                }
            }
        }
    }
    out
}

/// The report: one row per coverage group.
pub fn summary_markdown(coverages: &[Coverage], size: usize, seeds: &std::ops::Range<u64>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Calibration of path-energy predictions per family\n");
    let _ = writeln!(
        s,
        "{size}×{size} cells of 1 m, informative prior, environments {}..{} of each family \
         (`cargo xtask reproduce-table`; method: crates/experiments/src/calibration.rs). The robot \
         drives start → goal with \"ours\", then predicts the way back from those measurements; \
         `in 50%` / `in 90%`: the share of environments whose realised energy fell inside the \
         predicted central interval; `z` = (realised − predicted mean) / predicted std.\n",
        seeds.start, seeds.end
    );
    let _ = writeln!(s, "| family | prior | return path | interval | n | in 50% | in 90% | mean z | std z |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for c in coverages {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} |",
            c.family, c.prior, c.path, c.interval, c.n, c.in_50_pct, c.in_90_pct, c.mean_z, c.std_z
        );
    }
    s
}

/// The rows as CSV (one prediction per line).
pub fn csv(rows: &[CalibrationRow]) -> Result<String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    w.write_record([
        "family",
        "seed",
        "prior",
        "path",
        "measured_cells",
        "path_cells",
        "mean_j",
        "std_j",
        "driven_mean_j",
        "driven_std_j",
        "realised_j",
    ])?;
    for r in rows {
        w.write_record([
            r.family.name().to_owned(),
            r.seed.to_string(),
            r.prior.to_owned(),
            r.path.to_owned(),
            r.measured_cells.to_string(),
            r.path_cells.to_string(),
            format!("{:.3}", r.latent.mean_j),
            format!("{:.3}", r.latent.std_j),
            format!("{:.3}", r.driven.mean_j),
            format!("{:.3}", r.driven.std_j),
            format!("{:.3}", r.realised_j),
        ])?;
    }
    Ok(String::from_utf8(w.into_inner().context("CSV buffer")?)?)
}

/// The committed expectation of the report (`fixtures/expected/calibration.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationExpectation {
    /// Map side.
    pub size: usize,
    /// Seeds per family.
    pub seeds: std::ops::Range<u64>,
    /// Every coverage group.
    pub coverages: Vec<Coverage>,
}

/// The failures of a report against its expectation: a group missing or added, a coverage moved
/// more than [`COVERAGE_TOLERANCE_PP`], or a synthetic family's honest latent coverage more than
/// [`NOMINAL_TOLERANCE_PP`] from nominal.
pub fn check(got: &[Coverage], expected: &CalibrationExpectation) -> Check {
    let key = |c: &Coverage| format!("{} / {} / {} / {}", c.family, c.prior, c.path, c.interval);
    let mut failures = Check::default();
    if got.len() != expected.coverages.len() {
        failures.fail(format!("{} coverage groups, expected {}", got.len(), expected.coverages.len()));
    }
    for (g, e) in got.iter().zip(&expected.coverages) {
        if key(g) != key(e) {
            failures.fail(format!("group {} where {} was expected", key(g), key(e)));
            continue;
        }
        for (what, a, b) in [("in 50%", g.in_50_pct, e.in_50_pct), ("in 90%", g.in_90_pct, e.in_90_pct)] {
            if (a - b).abs() > COVERAGE_TOLERANCE_PP {
                failures.fail(format!("{}: {what} is {a:.1}%, expected {b:.1}% ± {COVERAGE_TOLERANCE_PP}", key(g)));
            }
        }
    }
    for g in got.iter().filter(|g| g.prior == "honest" && g.family != Family::Borealtc.name()) {
        for (what, a, nominal) in [("in 50%", g.in_50_pct, 50.0), ("in 90%", g.in_90_pct, 90.0)] {
            if (a - nominal).abs() > NOMINAL_TOLERANCE_PP {
                failures.fail(format!(
                    "{}: {what} is {a:.1}%, more than {NOMINAL_TOLERANCE_PP} points from nominal",
                    key(g)
                ));
            }
        }
    }
    failures
}

/// The calibration report: its size, seeds and coverage groups.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReport {
    /// Map side.
    pub size: usize,
    /// Seeds per family.
    pub seeds: std::ops::Range<u64>,
    /// Every coverage group ([`coverages`]).
    pub coverages: Vec<Coverage>,
}

impl Expected for CalibrationReport {
    type Expectation = CalibrationExpectation;
    const WHAT: &'static str = "the calibration report";

    fn expectation(&self) -> CalibrationExpectation {
        CalibrationExpectation { size: self.size, seeds: self.seeds.clone(), coverages: self.coverages.clone() }
    }

    fn check(&self, expected: &CalibrationExpectation) -> Check {
        if (expected.size, &expected.seeds) != (self.size, &self.seeds) {
            let mut c = Check::default();
            c.fail(format!(
                "the expectation was made for {}² and seeds {:?}, this report is {}² and {:?}; run --bless",
                expected.size, expected.seeds, self.size, self.seeds
            ));
            return c;
        }
        check(&self.coverages, expected)
    }

    fn passed_means(&self) -> String {
        format!(
            "coverages within {COVERAGE_TOLERANCE_PP} pp, synthetic honest ones within {NOMINAL_TOLERANCE_PP} pp of nominal"
        )
    }
}

/// Runs every family of [`FAMILIES`] on `seeds`; the real one runs on `real`, the BorealTC
/// series (`terrawatt_borealtc::load_study_series`).
pub fn run_all(size: usize, seeds: &std::ops::Range<u64>, real: &[ClassSeries]) -> Result<Vec<CalibrationRow>> {
    if seeds.is_empty() {
        bail!("calibration needs at least one seed");
    }
    let seeds: Vec<u64> = seeds.clone().collect();
    let mut rows = Vec::new();
    for family in FAMILIES {
        rows.extend(run(family, size, &seeds, Some(real))?);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coverage(family: &str, prior: &str, in_50_pct: f64, in_90_pct: f64) -> Coverage {
        Coverage {
            family: family.into(),
            prior: prior.into(),
            path: "planned".into(),
            interval: "latent".into(),
            n: 10,
            in_50_pct,
            in_90_pct,
            mean_z: 0.0,
            std_z: 1.0,
        }
    }

    #[test]
    fn rows_are_seeded_and_inside_counts_the_interval() {
        let a = run(Family::Voronoi, 16, &[3, 4], None).unwrap();
        assert_eq!(a.len(), 2 * 6);
        assert_eq!(a, run(Family::Voronoi, 16, &[3, 4], None).unwrap());
        for r in &a {
            assert!(r.latent.std_j > 0.0 && r.driven.std_j > 0.0 && r.realised_j > 0.0, "{r:?}");
            let half = r.z(false).abs();
            // The central interval of level p holds |z| ≤ Φ⁻¹((1 + p)/2).
            assert_eq!(r.inside(0.5, false), half <= terrawatt_nav::normal_quantile(0.75), "{r:?}");
            assert_eq!(r.inside(0.9, false), half <= terrawatt_nav::normal_quantile(0.95), "{r:?}");
        }
        let c = coverages(&a);
        assert_eq!(c.len(), 6, "honest/admissible × planned/planned-λ1/shortest, latent only on a synthetic family");
        assert!(c.iter().all(|c| c.n == 2));
    }

    #[test]
    fn check_names_a_moved_coverage_and_a_miss_of_nominal() {
        let good = vec![coverage("voronoi", "honest", 50.0, 90.0), coverage("borealtc", "honest", 30.0, 60.0)];
        let expected = CalibrationExpectation { size: 48, seeds: 0..10, coverages: good.clone() };
        assert!(check(&good, &expected).passed());
        let report = CalibrationReport { size: 48, seeds: 0..10, coverages: good.clone() };
        assert!(Expected::check(&report, &expected).passed());
        let other = CalibrationReport { size: 64, ..report.clone() };
        assert!(Expected::check(&other, &expected).failures()[0].contains("run --bless"));
        let mut moved = good.clone();
        moved[1].in_90_pct = 61.5;
        let f = check(&moved, &expected);
        let f = f.failures();
        assert!(f.len() == 1 && f[0].contains("borealtc") && f[0].contains("in 90%"), "{f:?}");
        // A synthetic family far from nominal fails even when the expectation says so.
        let off = vec![coverage("voronoi", "honest", 50.0, 80.0), good[1].clone()];
        let f = check(&off, &CalibrationExpectation { coverages: off.clone(), ..expected.clone() });
        let f = f.failures();
        assert!(f.len() == 1 && f[0].contains("nominal"), "{f:?}");
        assert!(!check(&good[..1], &expected).passed(), "a missing group fails");
    }
}
