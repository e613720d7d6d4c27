//! `terrawatt field`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use experiments::field::{Field, field_csv, field_figures, field_json, field_markdown};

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
}

/// Runs `terrawatt field`: the simulated field test of a field file.
pub fn run(args: &FieldArgs) -> Result<()> {
    let field = Field::load(&args.file)?;
    let runs = field.run()?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating --out {}", args.out.display()))?;
    let table = field_markdown(&field.file.name, &runs);
    let json = serde_json::to_string_pretty(&field_json(&runs))? + "\n";
    for (name, text) in [("table.md", table.as_str()), ("table.csv", &field_csv(&runs)), ("table.json", &json)] {
        let path = args.out.join(name);
        output::write_atomically(&path, |w| Ok(w.write_all(text.as_bytes())?))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    field_figures(&field, &runs, &args.out)?;
    if args.logs {
        let dir = args.out.join("logs");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let sensor = field.sensor()?;
        for run in &runs {
            for t in &run.trajectories {
                let log = sensor.log(&field.world, 0, &t.episode.cells)?;
                let path = dir.join(format!("{}-{}.csv", run.spec.name.replace(' ', "-"), t.method));
                output::write_atomically(&path, |w| Ok(energy::telemetry::write_telemetry_csv(w, &log)?))
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
    }
    print!("{table}");
    Ok(())
}
