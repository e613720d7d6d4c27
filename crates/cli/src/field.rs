//! `terrawatt field`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use experiments::field::{Field, FieldReport, field_figures};

use crate::output;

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
    #[arg(long, value_name = "A..B")]
    seeds: Option<String>,
}

/// Runs `terrawatt field`: the simulated field test of a field file.
pub fn run(args: &FieldArgs) -> Result<()> {
    let seeds = args.seeds.as_deref().map(experiments::study::parse_seeds).transpose().context("--seeds")?;
    let field = Field::load(&args.file)?;
    let report = FieldReport::run(&field, seeds)?;
    let runs = &report.runs;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating --out {}", args.out.display()))?;
    let files = report.files(&field.file.name)?;
    for (name, text) in &files {
        let path = args.out.join(name);
        output::write_atomically(&path, |w| Ok(w.write_all(text.as_bytes())?))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    field_figures(&field, runs, &args.out)?;
    if args.logs {
        let dir = args.out.join("logs");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let sensor = field.sensor()?;
        for run in runs {
            for t in &run.trajectories {
                let log = sensor.log(&field.world, 0, &t.episode.cells)?;
                let path = dir.join(format!("{}-{}.csv", run.spec.name.replace(' ', "-"), t.method.name()));
                output::write_atomically(&path, |w| Ok(energy::telemetry::write_telemetry_csv(w, &log)?))
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
    }
    print!("{}", files[0].1);
    Ok(())
}
