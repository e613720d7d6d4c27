//! The field test's expectation (`fixtures/expected/field.ron`) and its check.

use serde::{Deserialize, Serialize};

use super::run::{FieldReport, FieldRun, FieldTrajectory, SeedSummary};
use crate::Method;
use crate::check::{Check, Expected};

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
/// [`SEEDS_FINDING_SHARE`] of the seeds.
pub fn check_field(runs: &[FieldRun], seeds: Option<&[SeedSummary]>, expected: &FieldExpectation) -> Check {
    let mut failures = Check::default();
    if runs.len() != expected.runs.len() {
        failures.fail(format!("{} field runs, the expectation has {}", runs.len(), expected.runs.len()));
    }
    let got = field_expectation(runs, seeds);
    for m in seeds.unwrap_or_default() {
        #[allow(clippy::cast_precision_loss, reason = "seed counts are small")]
        let share = m.finding_holds as f64 / m.saved_percent.len().max(1) as f64;
        if share < SEEDS_FINDING_SHARE {
            failures.fail(format!(
                "{}: ours is longer and cheaper than the shortest path in only {} of {} seeds",
                m.path,
                m.finding_holds,
                m.saved_percent.len()
            ));
        }
    }
    for (g, e) in got.runs.iter().zip(&expected.runs) {
        if g.path != e.path {
            failures.fail(format!("field run {:?} where the expectation has {:?}", g.path, e.path));
            continue;
        }
        match (g.seeds_mean_saved_percent, e.seeds_mean_saved_percent) {
            (Some(a), Some(b)) if (a - b).abs() > SAVED_TOLERANCE_PP || a.is_nan() => failures.fail(format!(
                "{}: mean saving over the seeds {a:.2}% (expected {b:.2}% ± {SAVED_TOLERANCE_PP} pp)",
                g.path
            )),
            (None, Some(_)) => failures.fail(format!("{}: the expectation has a seed study, this run none", g.path)),
            _ => {}
        }
        if (g.saved_percent - e.saved_percent).abs() > SAVED_TOLERANCE_PP || g.saved_percent.is_nan() {
            failures.fail(format!(
                "{}: saved {:.2}% (expected {:.2}% ± {SAVED_TOLERANCE_PP} pp)",
                g.path, g.saved_percent, e.saved_percent
            ));
        }
        for (what, a, b) in [
            ("shortest length", g.shortest_length_m, e.shortest_length_m),
            ("ours length", g.ours_length_m, e.ours_length_m),
        ] {
            if (a - b).abs() > 1e-3 || a.is_nan() {
                failures.fail(format!("{}: {what} {a:.3} m (expected {b:.3} m)", g.path));
            }
        }
        if g.ours_length_m.partial_cmp(&g.shortest_length_m) != Some(std::cmp::Ordering::Greater) {
            failures.fail(format!(
                "{}: the paper's finding is a longer path ({:.1} m) than the shortest ({:.1} m)",
                g.path, g.ours_length_m, g.shortest_length_m
            ));
        }
        if g.ours_energy_j.partial_cmp(&g.shortest_energy_j) != Some(std::cmp::Ordering::Less) {
            failures.fail(format!(
                "{}: ours ({:.1} J) must be cheaper than the shortest path ({:.1} J)",
                g.path, g.ours_energy_j, g.shortest_energy_j
            ));
        }
    }
    failures
}

impl Expected for FieldReport {
    type Expectation = FieldExpectation;
    const WHAT: &'static str = "the field test";

    fn expectation(&self) -> FieldExpectation {
        field_expectation(&self.runs, self.summaries())
    }

    fn check(&self, expected: &FieldExpectation) -> Check {
        check_field(&self.runs, self.summaries(), expected)
    }

    fn passed_means(&self) -> String {
        format!(
            "savings (the file's seed and the mean over the seeds) within {SAVED_TOLERANCE_PP} pp, ours longer and cheaper than the shortest path on every pair"
        )
    }
}
