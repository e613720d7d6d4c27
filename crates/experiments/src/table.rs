//! The paper's comparison table: energy per method and scenario, and its ratio to the optimum.

use std::fmt::Write as _;

use anyhow::Result;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use terrawatt_nav::Episode;

use crate::check::{Check, Expected};
use crate::{Method, Scenario};

/// Energy in J of each method on one scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ByMethod {
    /// The per-class GP.
    pub ours: f64,
    /// Shortest distance.
    pub shortest: f64,
    /// The distance-only GP.
    pub local: f64,
    /// The ground-truth optimum.
    pub optimal: f64,
}

impl ByMethod {
    /// The value of one method.
    pub fn get(&self, m: Method) -> f64 {
        match m {
            Method::Ours => self.ours,
            Method::Shortest => self.shortest,
            Method::Local => self.local,
            Method::Optimal => self.optimal,
        }
    }

    fn from_fn(mut f: impl FnMut(Method) -> f64) -> Self {
        Self {
            ours: f(Method::Ours),
            shortest: f(Method::Shortest),
            local: f(Method::Local),
            optimal: f(Method::Optimal),
        }
    }
}

/// Every method on every scenario (in parallel, deterministic), episodes in the order of
/// [`Method::ALL`].
pub fn run_all(scenarios: &[Scenario]) -> Result<Vec<[Episode; 4]>> {
    let jobs: Vec<(usize, Method)> =
        (0..scenarios.len()).flat_map(|i| Method::ALL.into_iter().map(move |m| (i, m))).collect();
    let mut episodes: Vec<Result<Episode>> =
        jobs.par_iter().map(|&(i, m)| scenarios[i].run(m, terrawatt_nav::Snapshots::Skip)).collect();
    let mut out = Vec::new();
    while !episodes.is_empty() {
        let rest = episodes.split_off(4);
        let four: Vec<Episode> = episodes.into_iter().collect::<Result<_>>()?;
        out.push(four.try_into().map_err(|_| anyhow::anyhow!("four methods per scenario"))?);
        episodes = rest;
    }
    Ok(out)
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableRow {
    /// 1-based index, in scenario order.
    pub index: usize,
    /// Scenario name.
    pub scenario: String,
    /// Energy per method, J.
    pub energy_j: ByMethod,
}

impl TableRow {
    /// Energy of each method as a percentage of the optimum.
    pub fn percent(&self) -> ByMethod {
        ByMethod::from_fn(|m| 100.0 * (self.energy_j.get(m) / self.energy_j.optimal))
    }
}

/// The table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// One row per scenario.
    pub rows: Vec<TableRow>,
}

impl Table {
    /// Runs every method on every scenario (in parallel; the result does not depend on the
    /// number of threads: each episode is independent and seeded by its scenario).
    pub fn run(scenarios: &[Scenario]) -> Result<Table> {
        Ok(Self::from_episodes(scenarios, &run_all(scenarios)?))
    }

    /// The table of episodes from [`run_all`].
    pub fn from_episodes(scenarios: &[Scenario], episodes: &[[Episode; 4]]) -> Table {
        let mut rows = Vec::new();
        for (i, (s, eps)) in scenarios.iter().zip(episodes).enumerate() {
            let e = [eps[0].energy_j, eps[1].energy_j, eps[2].energy_j, eps[3].energy_j];
            rows.push(TableRow {
                index: i + 1,
                scenario: s.file.name.clone(),
                energy_j: ByMethod { ours: e[0], shortest: e[1], local: e[2], optimal: e[3] },
            });
        }
        Table { rows }
    }

    /// The table in the paper's layout: energy in J and, in parentheses, % of optimal.
    pub fn markdown(&self) -> String {
        let mut s = String::from("| Index | Scenario | Ours | Shortest distance | Local planner | Optimal |\n");
        s.push_str("|---|---|---|---|---|---|\n");
        for r in &self.rows {
            let p = r.percent();
            let _ = write!(s, "| {} | {} |", r.index, r.scenario);
            for m in Method::ALL {
                let _ = write!(s, " {:.0} ({:.0}%) |", r.energy_j.get(m), p.get(m));
            }
            s.push('\n');
        }
        s
    }

    /// The table as CSV: one row per scenario and method.
    pub fn csv(&self) -> String {
        let mut s = String::from("index,scenario,method,energy_j,percent_of_optimal\n");
        for r in &self.rows {
            let p = r.percent();
            for m in Method::ALL {
                let _ = writeln!(s, "{},{},{},{:?},{:?}", r.index, r.scenario, m.name(), r.energy_j.get(m), p.get(m));
            }
        }
        s
    }

    /// The `--json` format of interfaces.md.
    pub fn json(&self) -> serde_json::Result<serde_json::Value> {
        serde_json::to_value(&self.rows)
    }

    /// The expectation that `--bless` writes.
    pub fn expectation(&self) -> Expectation {
        Expectation {
            rows: self
                .rows
                .iter()
                .map(|r| ExpectedRow { index: r.index, scenario: r.scenario.clone(), percent: r.percent() })
                .collect(),
        }
    }
}

/// The committed expectation: every ratio, in percent of the optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Expectation {
    /// One row per scenario.
    pub rows: Vec<ExpectedRow>,
}

/// One scenario's expected ratios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExpectedRow {
    /// 1-based index.
    pub index: usize,
    /// Scenario name.
    pub scenario: String,
    /// Percent of optimal per method.
    pub percent: ByMethod,
}

/// Largest allowed move of a ratio, percentage points.
pub const RATIO_TOLERANCE_PP: f64 = 0.1;

/// Checks the table against the expectation (every ratio within 0.1 percentage point) and the
/// paper's claims: ours within 120% of optimal and cheaper than both baselines in every
/// scenario, and no method below the optimum.
pub fn check_table(table: &Table, expected: &Expectation) -> Check {
    let mut check = Check::default();
    if table.rows.len() != expected.rows.len() {
        check.fail(format!("{} scenarios ran but the expectation lists {}", table.rows.len(), expected.rows.len()));
    }
    for (r, e) in table.rows.iter().zip(&expected.rows) {
        if r.scenario != e.scenario {
            check.fail(format!("row {}: scenario {:?} but the expectation has {:?}", r.index, r.scenario, e.scenario));
            continue;
        }
        let p = r.percent();
        for m in Method::ALL {
            let label = format!("row {} ({}), {} % of optimal", r.index, r.scenario, m.name());
            check.within(label, p.get(m), e.percent.get(m), RATIO_TOLERANCE_PP, "", 3);
        }
    }
    for r in &table.rows {
        let (p, e) = (r.percent(), r.energy_j);
        let name = format!("row {} ({})", r.index, r.scenario);
        check.claim(p.ours <= 120.0, || format!("{name}: claim broken: ours is {:.1}% of optimal (> 120%)", p.ours));
        for (m, v) in [(Method::Shortest, e.shortest), (Method::Local, e.local)] {
            check.claim(e.ours < v, || {
                format!("{name}: claim broken: ours ({:.1} J) is not cheaper than {} ({v:.1} J)", e.ours, m.name())
            });
        }
        for m in Method::ALL {
            check.claim(e.get(m) >= e.optimal * (1.0 - 1e-9), || {
                format!("{name}: {} ({:.3} J) is below the optimum ({:.3} J)", m.name(), e.get(m), e.optimal)
            });
        }
    }
    check
}

impl Expected for Table {
    type Expectation = Expectation;
    const WHAT: &'static str = "the table";

    fn expectation(&self) -> Expectation {
        Table::expectation(self)
    }

    fn check(&self, expected: &Expectation) -> Check {
        check_table(self, expected)
    }

    fn passed_means(&self) -> String {
        format!("every ratio within {RATIO_TOLERANCE_PP} pp, the paper's claims hold")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(ours: f64) -> Table {
        Table {
            rows: vec![TableRow {
                index: 1,
                scenario: "a".into(),
                energy_j: ByMethod { ours, shortest: 150.0, local: 140.0, optimal: 100.0 },
            }],
        }
    }

    #[test]
    fn check_passes_on_its_own_expectation_and_fails_when_tampered() {
        let t = table(110.0);
        assert!(check_table(&t, &t.expectation()).passed());
        let mut e = t.expectation();
        e.rows[0].percent.ours += 0.11;
        let c = check_table(&t, &e);
        assert_eq!(c.failures().len(), 1, "{:?}", c.failures());
        assert!(c.failures()[0].contains("ours"), "{:?}", c.failures());
        let mut e = t.expectation();
        e.rows[0].percent.local -= 0.09;
        assert!(check_table(&t, &e).passed(), "within 0.1 pp");
    }

    #[test]
    fn broken_claims_fail() {
        let t = table(125.0);
        let c = check_table(&t, &t.expectation());
        assert!(c.failures().iter().any(|f| f.contains("> 120%")), "{:?}", c.failures());
        let t = table(145.0);
        let c = check_table(&t, &t.expectation());
        assert!(c.failures().iter().any(|f| f.contains("not cheaper than local")), "{:?}", c.failures());
        let t = table(99.0);
        let c = check_table(&t, &t.expectation());
        assert!(c.failures().iter().any(|f| f.contains("below the optimum")), "{:?}", c.failures());
    }
}
