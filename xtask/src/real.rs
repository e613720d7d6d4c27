//! The part of `reproduce-table` on real robot measurements (BorealTC, docs/real-data.md):
//! the calibration report of path-energy predictions per family, written to
//! `results/calibration/` and checked against `fixtures/expected/calibration.ron`, and the
//! committed summaries of the real-measurement studies (`results/studies/real-*/summary.md`),
//! regenerated and compared byte for byte under `--check`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use terrawatt_experiments::bless_or_check;
use terrawatt_outputs::Outputs;
use terrawatt_studies::calibration::{self, CalibrationReport, REPORT_SEEDS, REPORT_SIZE};

use crate::ReproduceArgs;

/// The presets whose committed summaries `--check` regenerates.
const REAL_PRESETS: [&str; 2] = ["real-informative", "real-uninformative"];

/// Where the data is: `--data-dir`, else the repository's `data/borealtc`. `None` with
/// `--no-real-data`; an error when the folder is missing.
fn data_dir(args: &ReproduceArgs, root: &Path) -> Result<Option<PathBuf>> {
    if args.no_real_data {
        return Ok(None);
    }
    if let Some(d) = args.data_dir.clone() {
        if !d.is_dir() {
            bail!("--data-dir {}: no such folder", d.display());
        }
        return Ok(Some(d));
    }
    let d = root.join("data/borealtc");
    if !d.is_dir() {
        bail!("the repository's BorealTC data is missing at {} (give --data-dir, or --no-real-data)", d.display());
    }
    Ok(Some(d))
}

/// Runs the calibration report and, with `--check`, the real-study summaries.
pub fn real_data(args: &ReproduceArgs, root: &Path, results: &Path) -> Result<()> {
    let Some(data) = data_dir(args, root)? else { return Ok(()) };
    let series = terrawatt_borealtc::load_study_series(&data)?;
    let t0 = std::time::Instant::now();
    let rows = calibration::run_all(REPORT_SIZE, &REPORT_SEEDS, &series)?;
    let coverages = calibration::coverages(&rows);
    let summary = calibration::summary_markdown(&coverages, REPORT_SIZE, &REPORT_SEEDS);
    let dir = results.join("calibration");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut outputs = Outputs::new([data.as_path()]);
    let (md, csv) = (dir.join("summary.md"), dir.join("calibration.csv"));
    outputs.plan(&md, "calibration summary")?;
    outputs.plan(&csv, "calibration rows")?;
    outputs.write_bytes(&md, summary.as_bytes())?;
    outputs.write_bytes(&csv, calibration::csv(&rows)?.as_bytes())?;
    outputs.commit()?;
    eprintln!(
        "calibration: {} families × {} environments in {:.1} s; wrote {}",
        calibration::FAMILIES.len(),
        REPORT_SEEDS.end - REPORT_SEEDS.start,
        t0.elapsed().as_secs_f64(),
        dir.display()
    );
    let expected_path =
        args.calibration_expected.clone().unwrap_or_else(|| root.join("fixtures/expected/calibration.ron"));
    let report = CalibrationReport { size: REPORT_SIZE, seeds: REPORT_SEEDS, coverages };
    bless_or_check(&report, &expected_path, args.bless, args.check)?;
    if !args.check {
        return Ok(());
    }
    for name in REAL_PRESETS {
        check_study(root, name, &series)?;
    }
    Ok(())
}

/// Regenerates a committed study summary from its manifest's seeds and size and compares it
/// byte for byte.
fn check_study(root: &Path, name: &str, series: &[terrawatt_borealtc::ClassSeries]) -> Result<()> {
    #[derive(serde::Deserialize)]
    struct Manifest {
        size: usize,
        seeds: [u64; 2],
    }
    let dir = root.join("results/studies").join(name);
    let manifest_path = dir.join("study.json");
    let text =
        std::fs::read_to_string(&manifest_path).with_context(|| format!("reading {}", manifest_path.display()))?;
    let m: Manifest = serde_json::from_str(&text).with_context(|| format!("parsing {}", manifest_path.display()))?;
    let preset = terrawatt_studies::study::preset(name)?;
    let seeds: Vec<u64> = (m.seeds[0]..m.seeds[1]).collect();
    let t0 = std::time::Instant::now();
    let rows = terrawatt_studies::study::run_study(preset, &seeds, m.size, Some(series), &|| {})?;
    let got = terrawatt_studies::study::summary_markdown(&rows);
    let committed_path = dir.join("summary.md");
    let committed =
        std::fs::read_to_string(&committed_path).with_context(|| format!("reading {}", committed_path.display()))?;
    if got != committed {
        let (i, (a, b)) = got
            .lines()
            .zip(committed.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .unwrap_or((got.lines().count().min(committed.lines().count()), ("<end>", "<end>")));
        bail!(
            "reproduce-table --check failed: study {name} no longer gives {} (line {}):\n  now:       {a}\n  committed: {b}\n(rerun `terrawatt study --preset {name} --seeds {}..{} --size {} --out {}` if the change is intended)",
            committed_path.display(),
            i + 1,
            m.seeds[0],
            m.seeds[1],
            m.size,
            dir.display()
        );
    }
    eprintln!(
        "study check passed: {name} ({} environments) regenerates {} in {:.1} s",
        seeds.len(),
        committed_path.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
