//! `terrawatt budget`: the cheapest path that fits an energy budget with a given confidence
//! under the GP learned from the measurements (`terrawatt_nav::budget`, docs/real-data.md).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;
use terrawatt_terrain::{Cell, ClassId};

use crate::estimate::GpInputs;
use crate::output::{self, Outputs};

/// Arguments of `terrawatt budget`.
#[derive(Debug, Args)]
pub struct BudgetArgs {
    #[command(flatten)]
    inputs: GpInputs,
    /// Start cell as X,Y.
    #[arg(long, value_name = "X,Y", value_parser = crate::plan::parse_cell)]
    from: Cell,
    /// Goal cell as X,Y.
    #[arg(long, value_name = "X,Y", value_parser = crate::plan::parse_cell)]
    to: Cell,
    /// The energy available, J.
    #[arg(long, value_name = "B", allow_negative_numbers = true)]
    budget_j: f64,
    /// The probability the chosen path must fit the budget with.
    #[arg(long, value_name = "P", default_value_t = 0.95, allow_negative_numbers = true)]
    confidence: f64,
    /// Plan the way there and back to the start (the two legs' energies are correlated).
    #[arg(long)]
    return_to_start: bool,
    /// Classes that cannot be driven on, comma-separated.
    #[arg(long, value_name = "C,C,...", value_delimiter = ',')]
    impassable: Vec<u16>,
    /// Also write the chosen path as CSV with header `x,y`.
    #[arg(long, value_name = "path.csv")]
    out: Option<PathBuf>,
}

/// Runs `terrawatt budget`: prints JSON with the chosen path (or `"feasible": false`) and every
/// candidate evaluated.
pub fn run(args: &BudgetArgs) -> Result<()> {
    let mut outputs = Outputs::new(args.inputs.files());
    if let Some(out) = &args.out {
        outputs.plan(out, "--out")?;
    }
    let (map, estimator) = args.inputs.fit()?;
    for (what, c) in [("--from", args.from), ("--to", args.to)] {
        match map.class_at(c) {
            None => anyhow::bail!("{what} {c} is outside the {}×{} map", map.width(), map.height()),
            Some(class) if args.impassable.contains(&class.0) => {
                anyhow::bail!("{what} {c} is of impassable class {class}")
            }
            Some(_) => {}
        }
    }
    let impassable = args.impassable.iter().map(|&c| ClassId(c)).collect();
    let plan = terrawatt_nav::budget::plan_within_budget(
        &estimator,
        &map,
        &impassable,
        args.from,
        args.to,
        args.budget_j,
        args.confidence,
        args.return_to_start,
    )?;
    let candidate = |c: &terrawatt_nav::budget::Candidate| {
        json!({
            "lambda": c.lambda,
            "energy_mean_j": c.energy.mean_j,
            "energy_std_j": c.energy.std_j,
            "p_within_budget": c.probability,
            "length_m": c.length_m,
        })
    };
    let chosen = plan.chosen.map(|i| &plan.candidates[i]);
    let report = json!({
        "feasible": chosen.is_some(),
        "budget_j": args.budget_j,
        "confidence": args.confidence,
        "return_to_start": args.return_to_start,
        "chosen": chosen.map(candidate),
        "cells": chosen.map(|c| c.cells.clone()),
        "candidates": plan.candidates.iter().map(candidate).collect::<Vec<_>>(),
    });
    if let (Some(out), Some(c)) = (&args.out, chosen) {
        #[derive(serde::Serialize)]
        struct Row {
            x: usize,
            y: usize,
        }
        output::write_csv_with_header(&mut outputs, out, &["x", "y"], c.cells.iter().map(|c| Row { x: c.x, y: c.y }))?;
    }
    outputs.commit()?;
    crate::stdout::println(&report.to_string())
}
