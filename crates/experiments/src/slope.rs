//! The slope table (`fixtures/slope/*.ron`: scenarios with elevation grids and the gravity term
//! of method.md §2): the four methods and the optimum of a planner that ignores the slope, its
//! Markdown (the table, then what ignoring the slope costs), its figures, and its check — what
//! `cargo xtask reproduce-table` writes to `results/slope/`.

use std::path::Path;

use anyhow::{Context, Result};
use terrawatt_nav::Episode;

use crate::check::{Check, Expected};
use crate::{Expectation, Method, Scenario, Table, check_table, run_all};
use terrawatt_figures::{METHOD_COLOURS, RGBColor, Trace, map_figure};

/// The slope scenarios, run.
#[derive(Debug)]
pub struct SlopeReport {
    /// The scenarios, sorted by file name.
    pub scenarios: Vec<Scenario>,
    /// The four methods' episodes per scenario.
    pub episodes: Vec<[Episode; 4]>,
    /// Per scenario, the optimum of the flat-ground truth driven on the slope.
    pub flat: Vec<Episode>,
    /// The table of the four methods.
    pub table: Table,
}

impl SlopeReport {
    /// Loads and runs the scenario files `paths`.
    pub fn run(paths: &[impl AsRef<Path>]) -> Result<Self> {
        let scenarios = paths.iter().map(|p| Scenario::load(p.as_ref())).collect::<Result<Vec<_>>>()?;
        let episodes = run_all(&scenarios)?;
        let flat = scenarios.iter().map(Scenario::run_flat_optimum).collect::<Result<Vec<_>>>()?;
        let table = Table::from_episodes(&scenarios, &episodes);
        Ok(Self { scenarios, episodes, flat, table })
    }

    /// The report: the table, then per scenario what the flat optimum costs on the slope.
    pub fn markdown(&self) -> String {
        let mut text = String::from(
            "Slope (fixtures/slope/): energies with the gravity term of method.md §2; under the table, what \
             the optimum of the flat-ground truth (a planner that ignores the DEM) costs on the slope.\n\n",
        );
        text.push_str(&self.table.markdown());
        text.push('\n');
        for ((s, eps), f) in self.scenarios.iter().zip(&self.episodes).zip(&self.flat) {
            let opt = eps[3].energy_j;
            text.push_str(&format!(
                "- {}: the flat optimum ({:.1} m) costs {:.0} J on the slope, {:.0}% of the optimum ({:.1} m, {:.0} J)\n",
                s.file.name,
                f.length_m,
                f.energy_j,
                100.0 * f.energy_j / opt,
                eps[3].length_m,
                opt
            ));
        }
        text
    }

    /// One figure per scenario, `NAME.png`: the elevation and the five trajectories.
    pub fn figures(&self) -> Result<Vec<(String, Vec<u8>)>> {
        let labels = ["ours", "shortest distance", "local planner", "optimal"];
        let mut out = Vec::new();
        for ((s, eps), f) in self.scenarios.iter().zip(&self.episodes).zip(&self.flat) {
            let mut traces: Vec<Trace<'_>> = eps
                .iter()
                .zip(labels)
                .zip(METHOD_COLOURS)
                .map(|((e, label), colour)| Trace { label, cells: &e.cells, colour })
                .collect();
            traces.push(Trace { label: "optimum ignoring the slope", cells: &f.cells, colour: RGBColor(255, 0, 200) });
            let elevation = s.world.map.elevation_m().context("a slope scenario needs an elevation grid")?;
            let png = map_figure(
                &format!("{}: elevation and trajectories", s.file.name),
                elevation,
                s.world.map.cell_size_m(),
                "m",
                &traces,
            )?;
            out.push((format!("{}.png", s.file.name), png));
        }
        Ok(out)
    }
}

impl Expected for SlopeReport {
    type Expectation = Expectation;
    const WHAT: &'static str = "the slope table";

    fn expectation(&self) -> Expectation {
        self.table.expectation()
    }

    /// The table's check and claims, and that ignoring the slope costs energy: on every
    /// scenario the flat optimum costs more than 101% of the optimum.
    fn check(&self, expected: &Expectation) -> Check {
        let mut check = check_table(&self.table, expected);
        for ((s, eps), f) in self.scenarios.iter().zip(&self.episodes).zip(&self.flat) {
            let optimum = eps[Method::Optimal.index()].energy_j;
            check.claim(f.energy_j > 1.01 * optimum, || {
                format!(
                    "{}: the slope no longer changes the best path (flat optimum {:.1} J, optimum {:.1} J)",
                    s.file.name, f.energy_j, optimum
                )
            });
        }
        check
    }

    fn passed_means(&self) -> String {
        "ratios within 0.1 pp, ignoring the slope costs energy".to_owned()
    }
}
