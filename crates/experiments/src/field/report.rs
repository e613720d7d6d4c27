//! The field test's tables: Markdown beside the paper's numbers, CSV and JSON.

use super::run::{FieldRun, SeedSummary};
use crate::Method;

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
