//! `terrawatt data borealtc`: real robot measurements into energy per metre.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use terrawatt_borealtc::{Derivation, all_metres, metres_csv, read_dataset, summary_markdown};
use terrawatt_outputs::Outputs;

/// Datasets `terrawatt data` reads.
#[derive(Debug, Subcommand)]
pub enum DataCommand {
    /// BorealTC (a Husky A200's motor currents and wheel speeds on five terrains, CC0;
    /// LaRocque et al., IROS 2024): writes OUT/metres.csv (class, run, metre, J/m) and
    /// OUT/summary.md (what was skipped, where the time went, the noise, the GP fitted by
    /// marginal likelihood, the choices' effect), OUT/qq.png and OUT/acf.png.
    Borealtc(BorealtcArgs),
}

/// Arguments of `terrawatt data borealtc`.
#[derive(Debug, Args)]
pub struct BorealtcArgs {
    /// The dataset's folder: one folder per terrain holding `pro_XX.csv` files [default: the
    /// repository's data/borealtc, found from where terrawatt was built]
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "OUT")]
    out: PathBuf,
    /// Nominal bus voltage, V (the data has none; a Husky A200 runs on 24 V).
    #[arg(long, value_name = "V", default_value_t = 24.0, allow_negative_numbers = true)]
    voltage_v: f64,
    /// Straight driving: both wheels' speeds within this of each other, m/s.
    #[arg(long, value_name = "M/S", default_value_t = 0.15, allow_negative_numbers = true)]
    straight_tol: f64,
    /// A wheel slower than this is stopped, m/s.
    #[arg(long, value_name = "M/S", default_value_t = 0.05, allow_negative_numbers = true)]
    min_speed: f64,
    /// Samples further apart than this are a gap, s.
    #[arg(long, value_name = "S", default_value_t = 1.0, allow_negative_numbers = true)]
    max_gap_s: f64,
    /// Window length, m.
    #[arg(long, value_name = "M", default_value_t = 1.0, allow_negative_numbers = true)]
    window_m: f64,
    /// Also count straight driving backwards as straight.
    #[arg(long)]
    include_reverse: bool,
}

/// Runs `terrawatt data …`.
pub fn run(command: &DataCommand) -> Result<()> {
    let DataCommand::Borealtc(args) = command;
    let d = Derivation {
        voltage_v: args.voltage_v,
        straight_tol_m_per_s: args.straight_tol,
        min_speed_m_per_s: args.min_speed,
        max_gap_s: args.max_gap_s,
        window_m: args.window_m,
        include_reverse: args.include_reverse,
    };
    d.validate()?;
    let mut outputs = Outputs::default();
    let (csv_path, md_path) = (args.out.join("metres.csv"), args.out.join("summary.md"));
    outputs.plan_in_dir(&csv_path, "--out")?;
    outputs.plan_in_dir(&md_path, "--out")?;
    for f in ["qq.png", "acf.png"] {
        outputs.plan_in_dir(&args.out.join(f), "--out")?;
    }
    let dir = terrawatt_borealtc::data_dir(args.dir.as_deref()).context("--dir")?;
    let files = read_dataset(&dir)?;
    let (metres, _) = all_metres(&files, &d);
    outputs.write_bytes(&csv_path, metres_csv(&metres)?.as_bytes())?;
    outputs.write_bytes(&md_path, summary_markdown(&files, &d).as_bytes())?;
    for (name, png) in terrawatt_studies::borealtc_figures::figures(&metres)? {
        outputs.write_bytes(&args.out.join(name), &png)?;
    }
    outputs.commit()?;
    eprintln!("{} metres from {} files; wrote {}", metres.len(), files.len(), args.out.display());
    Ok(())
}
