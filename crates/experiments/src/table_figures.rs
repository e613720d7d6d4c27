//! The comparison table's figures (`results/figures/`).

use std::path::Path;

use anyhow::{Context, Result};
use terrawatt_figures::{METHOD_COLOURS, Trace, init_figure, scenario_figure};
use terrawatt_nav::{Episode, Snapshots};

use crate::scenario::{Init, Method, Scenario};

/// The table's figures: `NAME.png` per scenario (the truth and the four trajectories), and
/// `initialisation.png`, "ours" on the scenario `init_scenario` with a high initial cost
/// (150 J/m) beside the admissible one, each with its estimate at the goal.
pub fn table_figures(
    scenarios: &[Scenario],
    episodes: &[[Episode; 4]],
    init_scenario: &Path,
) -> Result<Vec<(String, Vec<u8>)>> {
    let labels = ["ours", "shortest distance", "local planner", "optimal"];
    let mut out = Vec::new();
    for (s, eps) in scenarios.iter().zip(episodes) {
        let traces: Vec<Trace<'_>> = eps
            .iter()
            .zip(labels)
            .zip(METHOD_COLOURS)
            .map(|((e, label), colour)| Trace { label, cells: &e.cells, colour })
            .collect();
        let title = format!("{}: ground truth and trajectories", s.file.name);
        out.push((
            format!("{}.png", s.file.name),
            scenario_figure(&title, s.world.truth.grid(), s.world.map.cell_size_m(), &traces)?,
        ));
    }
    let admissible = Scenario::load(init_scenario)?;
    let mut file = admissible.file.clone();
    file.init = Init::High(150.0);
    let high = Scenario::from_file(init_scenario, file)?;
    let snapshots = Snapshots::Record;
    let (a, h) = (admissible.run(Method::Ours, snapshots)?, high.run(Method::Ours, snapshots)?);
    let last = |e: &Episode| e.snapshots.last().map(|s| s.costs.clone()).context("no snapshot recorded");
    let (ea, eh) = (last(&a)?, last(&h)?);
    let png = init_figure(
        &[
            (
                "high initial cost (150 J/m): estimate at the goal",
                &eh,
                Trace {
                    label: &format!("ours, high init: {:.0} J", h.energy_j),
                    cells: &h.cells,
                    colour: METHOD_COLOURS[0],
                },
            ),
            (
                "admissible initial cost (30 J/m): estimate at the goal",
                &ea,
                Trace {
                    label: &format!("ours, admissible init: {:.0} J", a.energy_j),
                    cells: &a.cells,
                    colour: METHOD_COLOURS[0],
                },
            ),
        ],
        admissible.world.map.cell_size_m(),
    )?;
    out.push(("initialisation.png".to_owned(), png));
    Ok(out)
}
