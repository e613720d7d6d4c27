//! `terrawatt study` and `terrawatt study-merge`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use terrawatt_experiments::{SeedRange, Shard};
use terrawatt_studies::study::{EpisodeRow, merge_rows, preset, read_episodes, run_study, summary_markdown};

use crate::output::Outputs;

/// Arguments of `terrawatt study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Study preset: informative, uninformative (Voronoi family), or their -farm / -blobs variants.
    #[arg(long, value_name = "NAME")]
    preset: String,
    /// Environment seeds A..B (half-open).
    #[arg(long, value_name = "A..B", value_parser = crate::args::seed_range)]
    seeds: SeedRange,
    /// Run only shard K of N (every N-th seed from the K-th); merge shards with study-merge.
    /// Without it, inside a Slurm job array task, the shard is the task's (SLURM_ARRAY_TASK_ID
    /// within SLURM_ARRAY_TASK_MIN..MAX) and it writes to OUT/shard-K-of-N.
    #[arg(long, value_name = "K/N", value_parser = crate::args::shard)]
    shard: Option<Shard>,
    /// Skip the run if the output directory already holds this run's finished outputs (its
    /// study.json matches and episodes.csv and summary.md verify): for requeued or restarted
    /// shards.
    #[arg(long)]
    resume: bool,
    /// Print a script that submits this study to Slurm as an array of N tasks (each a shard,
    /// resumable) and then its merge into OUT, and exit without running anything.
    #[arg(long, value_name = "N")]
    sbatch: Option<u64>,
    /// An extra `#SBATCH`-style option for the printed script's jobs (repeatable), e.g.
    /// `--sbatch-arg=--time=02:00:00 --sbatch-arg=--partition=short`.
    #[arg(long, value_name = "ARG", requires = "sbatch", allow_hyphen_values = true)]
    sbatch_arg: Vec<String>,
    /// Map side in cells (default: the preset's).
    #[arg(long, value_name = "N")]
    size: Option<usize>,
    /// Output directory: episodes.csv, summary.md, plot.png and study.json (what was run).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The BorealTC data folder, for the presets on worlds of real measurements (`real-*`)
    /// [default: the repository's data/borealtc, found from where terrawatt was built]
    #[arg(long, value_name = "DIR")]
    data_dir: Option<PathBuf>,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
    #[command(flatten)]
    seed_limit: crate::limits::SeedLimit,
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

/// What one `study` run (or a merge) was: written as `DIR/study.json` beside the episodes, read
/// back by `study-merge` to check that the shards belong together and are all there.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// The preset's name.
    preset: String,
    /// Map side, cells.
    size: usize,
    /// The whole seed range `[A, B)` of the study (not only this shard's).
    seeds: [u64; 2],
    /// `[K, N]` for shard K of N, absent for a whole run or a merge.
    shard: Option<[u64; 2]>,
    /// terrawatt's version.
    version: String,
    /// Rows in episodes.csv.
    rows: usize,
}

const MANIFEST: &str = "study.json";

/// Plans the outputs of a study directory.
fn plan_outputs(outputs: &mut Outputs, out: &Path) -> Result<()> {
    for f in ["episodes.csv", "summary.md", "plot.png", MANIFEST] {
        outputs.plan_in_dir(&out.join(f), "--out")?;
    }
    Ok(())
}

fn write_outputs(mut outputs: Outputs, out: &Path, rows: &[EpisodeRow], manifest: &Manifest) -> Result<()> {
    outputs.write(&out.join("episodes.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        for row in rows {
            csv.serialize(row)?;
        }
        csv.flush()?;
        Ok(())
    })?;
    outputs.write_bytes(&out.join("summary.md"), summary_markdown(rows).as_bytes())?;
    if let Some(first) = rows.first() {
        let title = format!(
            "study {} ({}, {}×{}), {} environments",
            first.preset,
            first.family,
            first.size,
            first.size,
            rows.iter().filter(|r| r.method == "ours").count()
        );
        let png = terrawatt_studies::study::study_plot(&title, rows)?;
        outputs.write_bytes(&out.join("plot.png"), &png)?;
    }
    outputs.write_bytes(&out.join(MANIFEST), (serde_json::to_string_pretty(manifest)? + "\n").as_bytes())?;
    outputs.commit()
}

/// Runs `terrawatt study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    let p = preset(&args.preset).context("--preset")?;
    let range = args.seeds;
    let size = args.size.unwrap_or(p.size);
    if let Some(n) = args.sbatch {
        return print_sbatch(args, &range, size, n);
    }
    let (shard, out) = match args.shard {
        Some(s) => (Some(s), args.out.clone()),
        None => match terrawatt_experiments::slurm_shard(|k| std::env::var(k).ok())? {
            Some(s) => {
                let out = args.out.join(format!("shard-{}-of-{}", s.k(), s.n()));
                eprintln!("Slurm array task: shard {s}, writing {}", out.display());
                (Some(s), out)
            }
            None => (None, args.out.clone()),
        },
    };
    if size < 8 {
        bail!("--size must be at least 8 cells, got {size}");
    }
    args.limits.check_side(size, "--size")?;
    args.seed_limit.check(&range, range.per_shard(shard), "--seeds")?;
    let mut manifest = Manifest {
        preset: p.name.clone(),
        size,
        seeds: [range.start(), range.end()],
        shard: shard.map(|s| [s.k(), s.n()]),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        rows: 0,
    };
    if args.resume && finished(&out, &manifest) {
        eprintln!("study {}: {} already holds this run's verified outputs; skipped (--resume)", p.name, out.display());
        return Ok(());
    }
    let mut outputs = Outputs::default();
    plan_outputs(&mut outputs, &out)?;
    let real = if p.family == terrawatt_studies::families::Family::Borealtc {
        let dir = terrawatt_borealtc::data_dir(args.data_dir.as_deref()).context("--data-dir")?;
        Some(terrawatt_borealtc::load_study_series(&dir).with_context(|| format!("--data-dir {}", dir.display()))?)
    } else {
        None
    };
    let seeds = range.seeds(shard);
    let bar = indicatif::ProgressBar::new(seeds.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} environments, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("study {}", p.name));
    let t0 = std::time::Instant::now();
    let rows = merge_rows(run_study(p, &seeds, size, real.as_deref(), &|| bar.inc(1))?)?;
    bar.finish_and_clear();
    manifest.rows = rows.len();
    write_outputs(outputs, &out, &rows, &manifest)?;
    eprintln!(
        "study {}: {} environments × {} methods in {:.1} s; wrote {}",
        p.name,
        seeds.len(),
        4 + p.variants.len(),
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// Whether `dir` holds the finished outputs of the run `expected` describes (its rows aside):
/// the same manifest, an episodes.csv with the rows it promises, the summary those rows give,
/// and the plot. Outputs are written all-or-nothing, so an interrupted run leaves none of them.
fn finished(dir: &Path, expected: &Manifest) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) else { return false };
    let Ok(m) = serde_json::from_str::<Manifest>(&text) else { return false };
    if (Manifest { rows: expected.rows, ..m.clone() }) != *expected {
        return false;
    }
    let Ok(rows) = read_episodes(&dir.join("episodes.csv")) else { return false };
    rows.len() == m.rows
        && std::fs::read_to_string(dir.join("summary.md")).is_ok_and(|s| s == summary_markdown(&rows))
        && dir.join("plot.png").is_file()
}

/// Quotes a word for a POSIX shell (single quotes; a quote inside becomes `'\''`).
fn shell_quote(word: &str) -> String {
    if !word.is_empty() && word.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_./=:,+@%".contains(&b)) {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// `terrawatt study --sbatch N`: prints the script that submits the study as a Slurm array and
/// its merge (docs/scale.md).
fn print_sbatch(args: &StudyArgs, range: &SeedRange, size: usize, n: u64) -> Result<()> {
    use std::fmt::Write as _;
    if n == 0 {
        bail!("--sbatch needs at least one task, got 0");
    }
    if args.shard.is_some() || args.resume {
        bail!("--sbatch prints the whole array's script; leave out --shard and --resume (every task resumes)");
    }
    let total = range.len();
    if n > total {
        bail!("--sbatch {n}: more tasks than the {total} seeds of --seeds {}", args.seeds);
    }
    let exe = std::env::current_exe().context("finding the terrawatt executable for the script")?;
    let out = std::path::absolute(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    // Every task must find the data, so the script names the folder, given or found (a preset
    // of synthetic worlds needs none).
    let data = match terrawatt_borealtc::data_dir(args.data_dir.as_deref()) {
        Ok(d) => {
            let d = std::path::absolute(&d).with_context(|| format!("--data-dir {}", d.display()))?;
            format!(" --data-dir {}", shell_quote(&d.to_string_lossy()))
        }
        Err(_) if preset(&args.preset)?.family != terrawatt_studies::families::Family::Borealtc => String::new(),
        Err(e) => return Err(e.context("--data-dir")),
    };
    let q = |p: &Path| shell_quote(&p.to_string_lossy());
    let extra: String = args.sbatch_arg.iter().map(|a| format!(" {}", shell_quote(a))).collect();
    let run = format!(
        "{} study --preset {} --seeds {}..{} --size {size}{data} --max-cells {} --max-seeds {} --out {} --resume",
        q(&exe),
        shell_quote(&args.preset),
        range.start(),
        range.end(),
        args.limits.max_cells,
        args.seed_limit.max_seeds,
        q(&out)
    );
    let shards: String = (1..=n).map(|k| format!(" {}", q(&out.join(format!("shard-{k}-of-{n}"))))).collect();
    let merge = format!("{} study-merge --out {}{shards}", q(&exe), q(&out));
    let name = shell_quote(&format!("terrawatt-{}", args.preset));
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/sh");
    let _ = writeln!(
        s,
        "# terrawatt study {} (seeds {}..{}, {size}×{size}) as a Slurm array of {n} tasks and a merge.",
        args.preset,
        range.start(),
        range.end()
    );
    let _ = writeln!(s, "# Run this script on the login node (it calls sbatch twice). Each task is shard K/{n}");
    let _ = writeln!(s, "# (from SLURM_ARRAY_TASK_ID) and writes OUT/shard-K-of-{n}; a requeued task whose outputs");
    let _ = writeln!(s, "# verify is skipped (--resume); the merge runs once every task succeeded and writes OUT.");
    let _ = writeln!(s, "set -eu");
    let _ = writeln!(s, "mkdir -p {}", q(&out));
    let _ = writeln!(
        s,
        "array=$(sbatch --parsable --job-name={name} --array=1-{n} --output={}{extra} --wrap={})",
        q(&out.join("slurm-%A_%a.out")),
        shell_quote(&run)
    );
    let _ = writeln!(
        s,
        "merge=$(sbatch --parsable --job-name={name}-merge --dependency=afterok:\"${{array%%;*}}\" --output={}{extra} --wrap={})",
        q(&out.join("slurm-merge-%j.out")),
        shell_quote(&merge)
    );
    let _ = writeln!(s, "echo \"submitted array $array and merge $merge; results in {}\"", out.display());
    crate::stdout::print(&s)
}

/// Runs `terrawatt study-merge`: every shard of one study must be there exactly once (their
/// `study.json` say which), with the rows their manifests promise.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let mut outputs = Outputs::default();
    plan_outputs(&mut outputs, &args.out)?;
    let mut rows = Vec::new();
    let mut manifests: Vec<(Manifest, &PathBuf)> = Vec::new();
    for dir in &args.shards {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "{}: no {MANIFEST} (written by `terrawatt study` beside episodes.csv); is it a study directory?",
                dir.display()
            )
        })?;
        let m: Manifest =
            serde_json::from_str(&text).with_context(|| format!("{} is not a study manifest", path.display()))?;
        let shard_rows = read_episodes(&dir.join("episodes.csv"))?;
        if shard_rows.len() != m.rows {
            bail!(
                "{}: episodes.csv has {} rows but {MANIFEST} says {}; the shard is incomplete or was edited",
                dir.display(),
                shard_rows.len(),
                m.rows
            );
        }
        if let Some((first, first_dir)) = manifests.first() {
            let same = (&m.preset, m.size, m.seeds, &m.version, m.shard.map(|s| s[1]))
                == (&first.preset, first.size, first.seeds, &first.version, first.shard.map(|s| s[1]));
            if !same {
                bail!(
                    "{} and {} are not shards of one study: {} at {} cells, seeds {}..{}, {} shards, version {} vs {} at {}, seeds {}..{}, {} shards, version {}",
                    first_dir.display(),
                    dir.display(),
                    first.preset,
                    first.size,
                    first.seeds[0],
                    first.seeds[1],
                    first.shard.map_or(1, |s| s[1]),
                    first.version,
                    m.preset,
                    m.size,
                    m.seeds[0],
                    m.seeds[1],
                    m.shard.map_or(1, |s| s[1]),
                    m.version
                );
            }
        }
        if let Some((_, other)) = manifests.iter().find(|(o, _)| o.shard == m.shard) {
            bail!(
                "shard {} is given twice ({} and {})",
                m.shard.map_or_else(|| "(whole run)".to_owned(), |[k, n]| format!("{k}/{n}")),
                other.display(),
                dir.display()
            );
        }
        rows.extend(shard_rows);
        manifests.push((m, dir));
    }
    let first = manifests.first().map(|(m, _)| m.clone()).context("no shard directories given")?;
    let n = first.shard.map_or(1, |s| s[1]);
    let present: Vec<u64> = manifests.iter().map(|(m, _)| m.shard.map_or(1, |s| s[0])).collect();
    let missing: Vec<String> = (1..=n).filter(|k| !present.contains(k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        bail!("shards {} of the study are missing; every shard 1..{n} must be given", missing.join(", "));
    }
    let rows = merge_rows(rows)?;
    let manifest = Manifest { shard: None, rows: rows.len(), ..first };
    write_outputs(outputs, &args.out, &rows, &manifest)
}
