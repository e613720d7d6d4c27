//! `terrawatt simulate`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use experiments::{Method, Scenario};
use serde::Serialize;
use terrain::Cell;

/// Arguments of `terrawatt simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario file (RON); paths inside are relative to it.
    #[arg(long, value_name = "S.ron")]
    scenario: PathBuf,
    /// Which method to run: ours, local, shortest, optimal or all.
    #[arg(long, value_name = "METHOD", default_value = "all")]
    method: String,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
}

#[derive(Serialize)]
struct EpisodeJson {
    method: &'static str,
    energy_j: f64,
    length_m: f64,
    replans: usize,
    measured_cells: usize,
    cells: Vec<Cell>,
}

/// Runs `terrawatt simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let methods: Vec<Method> = match args.method.as_str() {
        "all" => Method::ALL.to_vec(),
        name => vec![
            Method::parse(name)
                .with_context(|| format!("--method {name:?} is not one of ours, local, shortest, optimal, all"))?,
        ],
    };
    args.limits.apply();
    let scenario = Scenario::load(&args.scenario)?;
    let mut out = Vec::new();
    for m in methods {
        let e = scenario.run(m, false)?;
        if !e.energy_j.is_finite() {
            bail!("method {} produced a non-finite energy", m.name());
        }
        out.push(EpisodeJson {
            method: m.name(),
            energy_j: e.energy_j,
            length_m: e.length_m,
            replans: e.replans,
            measured_cells: e.measured_cells,
            cells: e.cells,
        });
    }
    crate::stdout::println(&serde_json::to_string(&out)?)
}
