//! `terrawatt field`.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use terrawatt_experiments::field::{Field, FieldReport, field_figures};

use terrawatt_outputs::Outputs;

/// Arguments of `terrawatt field`.
#[derive(Debug, Args)]
pub struct FieldArgs {
    /// Field file (RON, docs/formats.md): map, robot, logger, start/goal pairs.
    #[arg(long, value_name = "F.ron")]
    file: PathBuf,
    /// Output directory: table.{md,csv,json} and one figure per pair.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Also write every trajectory's simulated robot log, `DIR/logs/<pair>-<method>.csv`
    /// (the robot log format `terrawatt measure` reads).
    #[arg(long)]
    logs: bool,
    /// Also run every pair once per sensor-noise seed A..B (half-open): mean saving with a 95%
    /// bootstrap interval in table.md, per seed in seeds.csv.
    #[arg(long, value_name = "A..B", value_parser = crate::args::seed_range)]
    seeds: Option<terrawatt_experiments::SeedRange>,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
    #[command(flatten)]
    seed_limit: crate::limits::SeedLimit,
}

/// Runs `terrawatt field`: the simulated field test of a field file.
pub fn run(args: &FieldArgs) -> Result<()> {
    let seeds = args.seeds;
    if let Some(r) = &seeds {
        args.seed_limit.check(r, r.len(), "--seeds")?;
    }
    args.limits.apply();
    let field = Field::load(&args.file)?;
    // Every output is checked before the work: the tables, one figure per pair, the logs.
    let mut outputs = Outputs::new([args.file.as_path()]);
    let mut names: Vec<String> = ["table.md", "table.csv", "table.json"].map(String::from).to_vec();
    if seeds.is_some() {
        names.push("seeds.csv".into());
    }
    names.extend(field.file.runs.iter().map(|r| format!("field-{}.png", r.file_stem())));
    if args.logs {
        for r in &field.file.runs {
            for m in terrawatt_experiments::field::FIELD_METHODS {
                names.push(format!("logs/{}-{}.csv", r.file_stem(), m.name()));
            }
        }
    }
    for name in &names {
        outputs.plan_in_dir(&args.out.join(name), "--out")?;
    }
    let report = FieldReport::run(&field, seeds)?;
    let runs = &report.runs;
    let files = report.files(&field.file.name)?;
    for (name, text) in &files {
        outputs.write_bytes(&args.out.join(name), text.as_bytes())?;
    }
    for (name, png) in field_figures(&field, runs)? {
        outputs.write_bytes(&args.out.join(name), &png)?;
    }
    if args.logs {
        let sensor = field.sensor()?;
        for run in runs {
            for t in &run.trajectories {
                let log = sensor.log(&field.world, 0, &t.episode.cells)?;
                let path = args.out.join(format!("logs/{}-{}.csv", run.spec.file_stem(), t.method.name()));
                outputs.write(&path, |w| Ok(terrawatt_energy::telemetry::write_telemetry_csv(w, &log)?))?;
            }
        }
    }
    outputs.commit()?;
    crate::stdout::print(&files[0].1)
}
