//! `terrawatt study` and `terrawatt study-merge`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use experiments::study::{
    EpisodeRow, PRESETS, merge_rows, parse_seeds, parse_shard, preset, read_episodes, run_study, shard_seeds,
    summary_markdown,
};

use crate::output;

/// Arguments of `terrawatt study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Study preset: informative, uninformative (Voronoi family), or their -farm / -blobs variants.
    #[arg(long, value_name = "NAME")]
    preset: String,
    /// Environment seeds A..B (half-open).
    #[arg(long, value_name = "A..B")]
    seeds: String,
    /// Run only shard K of N (every N-th seed from the K-th); merge shards with study-merge.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Map side in cells (default: the preset's).
    #[arg(long, value_name = "N")]
    size: Option<usize>,
    /// Output directory: episodes.csv and summary.md.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// Arguments of `terrawatt study-merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Output directory: the merged episodes.csv and summary.md.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Shard directories (each with an episodes.csv).
    #[arg(required = true, value_name = "SHARD_DIR")]
    shards: Vec<PathBuf>,
}

fn write_outputs(out: &Path, rows: &[EpisodeRow]) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    output::write_csv(&out.join("episodes.csv"), rows.iter())?;
    let summary = summary_markdown(rows);
    output::write_atomically(&out.join("summary.md"), |w| Ok(w.write_all(summary.as_bytes())?))?;
    if let Some(first) = rows.first() {
        let title = format!(
            "study {} ({}, {}×{}), {} environments",
            first.preset,
            first.family,
            first.size,
            first.size,
            rows.iter().filter(|r| r.method == "ours").count()
        );
        experiments::figures::study_plot(&out.join("plot.png"), &title, &experiments::study::method_stats(rows))?;
    }
    Ok(())
}

/// Runs `terrawatt study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    let Some(p) = preset(&args.preset) else {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        bail!("--preset {:?} is not known; presets: {}", args.preset, names.join(", "));
    };
    let seeds = parse_seeds(&args.seeds)?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let size = args.size.unwrap_or(p.size);
    if size < 8 {
        bail!("--size must be at least 8 cells, got {size}");
    }
    let seeds = shard_seeds(seeds, shard);
    let bar = indicatif::ProgressBar::new(seeds.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} environments, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("study {}", p.name));
    let t0 = std::time::Instant::now();
    let rows = merge_rows(run_study(&p, &seeds, size, &|| bar.inc(1))?)?;
    bar.finish_and_clear();
    write_outputs(&args.out, &rows)?;
    eprintln!(
        "study {}: {} environments × {} methods in {:.1} s; wrote {}",
        p.name,
        seeds.len(),
        4 + p.variants.len(),
        t0.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Runs `terrawatt study-merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let mut rows = Vec::new();
    for dir in &args.shards {
        rows.extend(read_episodes(&dir.join("episodes.csv"))?);
    }
    let rows = merge_rows(rows)?;
    write_outputs(&args.out, &rows)
}
