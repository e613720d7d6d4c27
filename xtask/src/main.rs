//! `cargo xtask <task>`: the project's own automation.
//!
//! - `reproduce-table [--check] [--bless] [--json]`: runs every scenario in
//!   `fixtures/scenarios/*.ron` (sorted by file name) with the four methods, prints the paper's
//!   table (or, with `--json`, the JSON of interfaces.md), writes `results/table.{md,csv,json}`;
//!   `--check` fails if a ratio moved more than 0.1 percentage point from
//!   `fixtures/expected/table.ron` or a claim of the paper broke; `--bless` rewrites the
//!   expectation. Then the second table, the simulated field test of `fixtures/field/field.ron`
//!   (lengths and logged energies of ours and the shortest path beside the paper's), written to
//!   `results/field/` with one figure per pair; `--check` also fails if a field saving moved more
//!   than 0.1 pp from `fixtures/expected/field.ron` or ours stopped being longer and cheaper than
//!   the shortest path. Last, on the real BorealTC data (`--data-dir`, default the
//!   repository's `data/borealtc`; skipped with `--no-real-data`): the calibration report of path-energy predictions per family, written to
//!   `results/calibration/`, `--check`ed against `fixtures/expected/calibration.ron`, and the
//!   committed summaries of the real-measurement studies regenerated and compared byte for byte
//!   ([`real`]). `--expected FILE`, `--field-expected FILE`, `--calibration-expected FILE` and
//!   `--results DIR` point elsewhere (for tests).
//! - `gen-grid --size N [--seed S] --out FILE`: writes the seeded random energy grid the search
//!   benchmarks use (`EnergyGrid::random_uniform(N, N, 1, 100, S)`) as a CSV grid (or `.npy` by extension), so that
//!   `scripts/bench_scipy_dijkstra.py` times SciPy on exactly the same graph.
//!
//! - `gp-compare --dir DIR`: the terrawatt half of `scripts/bench_sklearn_gp.py`. Reads the
//!   measurements the script wrote, times appending the last 10 to a GP holding the first 2000
//!   and the posterior mean over the 500×500 lattice, and compares that mean with sklearn's.
//!
//! - `field-layout --out DIR`: writes the simulated farm of the field test (`fixtures/field/`):
//!   `segmentation.png`, an RGB class mask like the U-Net output of the paper's pipeline, and its
//!   `palette.csv` (see [`field_layout`] for the layout), the same map as `classes.csv`, and for
//!   the walkthrough of docs/field.md a DEM (`elevation.csv`) and a simulated robot log
//!   (`robot-log.csv`).
//!
//! - `test [-- PYTEST_ARGS]`: every test, the README's test command: `cargo test --workspace`,
//!   then the Python package built by maturin and its pytest suite ([`mod@test`]); it ends
//!   with one line counting both runners' tests, `tests: N passed, N failed, N skipped`.
//!
//! - `scale-episode --size N [--seed S]`: one "ours" episode corner to corner on the studies'
//!   Voronoi world of side N (`terrawatt_studies::scale`), printed as a table row: replans,
//!   measurements, the time in the planning maps, in the appends and in the rest, peak memory.
//!
//! The `xtask` alias builds in release mode (`.cargo/config.toml`): these are compute jobs.
//! Arguments are typed flags parsed by clap, as the CLI's are; every file is written
//! atomically (`terrawatt_outputs::write_atomically`).

#![allow(clippy::print_stdout, clippy::print_stderr, reason = "xtask is an edge that prints")]

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use terrawatt_experiments::bless_or_check;
use terrawatt_outputs::write_atomically;

mod real;
mod test;

/// `cargo xtask <task>`.
#[derive(Debug, Parser)]
#[command(name = "cargo xtask", bin_name = "cargo xtask", about = "terrawatt's own automation", version)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Debug, Subcommand)]
enum Task {
    /// The paper's table, the slope table, the field test and the real-data report; --check
    /// compares them with the committed expectations.
    ReproduceTable(ReproduceArgs),
    /// Writes the seeded random energy grid of the search benchmarks (CSV, or .npy by extension).
    GenGrid {
        /// Side of the square grid, cells.
        #[arg(long)]
        size: usize,
        /// Seed of the costs.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output grid file.
        #[arg(long)]
        out: PathBuf,
    },
    /// The terrawatt half of scripts/bench_sklearn_gp.py.
    GpCompare {
        /// The folder the script wrote.
        #[arg(long)]
        dir: PathBuf,
    },
    /// Writes the simulated farm of the field test (fixtures/field/).
    FieldLayout {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Every test: the Rust workspace's, then the Python package's (built by maturin, pytest).
    Test(test::TestArgs),
    /// One "ours" episode on a generated Voronoi world, with where its time went.
    ScaleEpisode {
        /// Side of the square map, cells.
        #[arg(long)]
        size: usize,
        /// Seed of the world.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Options of `reproduce-table`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Fail if a result moved from its committed expectation (or a claim of the paper broke).
    #[arg(long)]
    check: bool,
    /// Rewrite the expectations from this run.
    #[arg(long)]
    bless: bool,
    /// Print the table as the JSON of interfaces.md instead of Markdown.
    #[arg(long)]
    json: bool,
    /// The table's expectation (default fixtures/expected/table.ron).
    #[arg(long, value_name = "FILE")]
    expected: Option<PathBuf>,
    /// The slope table's expectation (default fixtures/expected/slope.ron).
    #[arg(long, value_name = "FILE")]
    slope_expected: Option<PathBuf>,
    /// The field test's expectation (default fixtures/expected/field.ron).
    #[arg(long, value_name = "FILE")]
    field_expected: Option<PathBuf>,
    /// The calibration report's expectation (default fixtures/expected/calibration.ron).
    #[arg(long, value_name = "FILE")]
    calibration_expected: Option<PathBuf>,
    /// The BorealTC data (default the repository's data/borealtc).
    #[arg(long, value_name = "DIR", conflicts_with = "no_real_data")]
    data_dir: Option<PathBuf>,
    /// Skip the report and checks on real data.
    #[arg(long)]
    no_real_data: bool,
    /// Where the results go (default results/).
    #[arg(long, value_name = "DIR")]
    results: Option<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.task {
        Task::ReproduceTable(args) => reproduce_table(&args),
        Task::GenGrid { size, seed, out } => gen_grid(size, seed, &out),
        Task::GpCompare { dir } => gp_compare(&dir),
        Task::FieldLayout { out } => field_layout(&out),
        Task::ScaleEpisode { size, seed } => scale_episode(size, seed),
        Task::Test(args) => test::test(&root(), &args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// One "ours" episode on a `--size`² Voronoi world with its time split, as a Markdown table row
/// (docs/benchmarks.md), and the process's peak memory.
fn scale_episode(size: usize, seed: u64) -> Result<()> {
    let b = terrawatt_studies::scale::ours_episode(size, seed)?;
    let peak = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l["VmHWM:".len()..].trim().to_owned()))
        .unwrap_or_else(|| "?".into());
    println!(
        "| map side | replans | measurements at the end | episode | planning maps (posterior mean → graph) | measurements in (append) | search + drive + rest | peak RSS | energy | cells expanded per plan (of which by references) | cells swept per plan by references (references) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    #[allow(clippy::cast_precision_loss, reason = "counts far below 2^52")]
    let per_plan = |n: usize| n as f64 / b.replans.max(1) as f64;
    println!(
        "| {} | {} | {} | {:.3} s | {:.3} s | {:.3} s | {:.3} s | {peak} | {:.3} J | {:.0} ({:.0}) | {:.0} ({}) |",
        b.size,
        b.replans,
        b.measured_cells,
        b.episode_s,
        b.plan_costs_s,
        b.observe_s,
        b.rest_s(),
        b.energy_j,
        per_plan(b.search.expanded + b.search.reference_expanded),
        per_plan(b.search.reference_expanded),
        per_plan(b.search.reference_swept),
        b.search.references
    );
    Ok(())
}

fn gen_grid(size: usize, seed: u64, out: &std::path::Path) -> Result<()> {
    let grid = terrawatt_energy::EnergyGrid::random_uniform(size, size, 1.0, 100.0, seed)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let layer = terrawatt_terrain::GridLayer::Number(grid.grid());
    write_atomically(out, |w| Ok(terrawatt_terrain::write_grid(w, out, layer, terrawatt_energy::ENERGY_RULE.member)?))?;
    println!("wrote {size}×{size} grid (seed {seed}) to {}", out.display());
    Ok(())
}

/// The terrawatt half of `scripts/bench_sklearn_gp.py`.
fn gp_compare(dir: &std::path::Path) -> Result<()> {
    const SIDE: usize = 500;
    const N_BASE: usize = 2000;
    let measurements = terrawatt_energy::read_measurements_csv(&dir.join("measurements.csv"), SIDE, SIDE)?;
    let point = |m: &terrawatt_energy::Measurement| {
        #[allow(clippy::cast_precision_loss, reason = "cell indices are small")]
        terrawatt_gp::Point::new(m.cell.x as f64 + 0.5, m.cell.y as f64 + 0.5)
    };
    let pts: Vec<terrawatt_gp::Point> = measurements.iter().map(point).collect();
    let ys: Vec<f64> = measurements.iter().map(|m| m.energy_j_per_m).collect();
    if pts.len() <= N_BASE {
        bail!("expected more than {N_BASE} measurements, found {}", pts.len());
    }
    let hyper = terrawatt_gp::Hyperparameters { mean: 50.0, signal_std: 5.0, length_scale_m: 10.0, offset_std: 0.0 };
    let mut base = terrawatt_gp::Gp::new(hyper, 1.0)?;
    base.add(&pts[..N_BASE], &ys[..N_BASE])?;
    let mut append_s = Vec::new();
    let mut grown_s = Vec::new();
    for _ in 0..20 {
        // The one append in n/4 that grows the factor's storage.
        let mut g = base.clone();
        let t = std::time::Instant::now();
        g.add(&pts[N_BASE..], &ys[N_BASE..])?;
        grown_s.push(t.elapsed().as_secs_f64());
    }
    grown_s.sort_by(f64::total_cmp);
    // Steady state: the storage has room (it grows by 25% when full).
    base.reserve(pts.len() - N_BASE);
    for _ in 0..20 {
        let mut g = base.clone();
        let t = std::time::Instant::now();
        g.add(&pts[N_BASE..], &ys[N_BASE..])?;
        append_s.push(t.elapsed().as_secs_f64());
    }
    append_s.sort_by(f64::total_cmp);
    #[allow(clippy::cast_precision_loss, reason = "small")]
    let centres: Vec<f64> = (0..SIDE).map(|i| i as f64 + 0.5).collect();
    let mut mean_s = Vec::new();
    let mut mean = terrawatt_terrain::ndarray::Array2::zeros((0, 0));
    for _ in 0..5 {
        let t = std::time::Instant::now();
        mean = base.predict_mean_lattice(&centres, &centres);
        mean_s.push(t.elapsed().as_secs_f64());
    }
    mean_s.sort_by(f64::total_cmp);
    let sk = terrawatt_terrain::read_csv_grid(&dir.join("sklearn_mean.csv"), terrawatt_terrain::parse_number)?;
    let (mut max_abs, mut max_rel) = (0.0f64, 0.0f64);
    for (a, b) in mean.iter().zip(sk.as_slice()) {
        max_abs = max_abs.max((a - b).abs());
        max_rel = max_rel.max((a - b).abs() / b.abs().max(1e-300));
    }
    let times = std::fs::read_to_string(dir.join("sklearn_times.txt")).unwrap_or_default();
    let sk_times: Vec<f64> = times.split_whitespace().filter_map(|t| t.parse().ok()).collect();
    println!(
        "terrawatt append 10 to {N_BASE}: {:.2} ms best, {:.2} ms median (of 20)",
        append_s[0] * 1e3,
        append_s[append_s.len() / 2] * 1e3
    );
    println!("  (the one append in n/4 that grows the storage: {:.2} ms best)", grown_s[0] * 1e3);
    println!("terrawatt lattice mean on {} cells: {:.1} ms best (of 5)", SIDE * SIDE, mean_s[0] * 1e3);
    if let [fit, predict] = sk_times[..] {
        println!("speed-up: refit {:.0}x, mean {:.0}x", fit / append_s[0], predict / mean_s[0]);
    }
    println!("max |terrawatt - sklearn| = {max_abs:.3e} J/m, max relative {max_rel:.3e}");
    if max_rel > 1e-9 {
        bail!("the means differ by more than 1e-9 relative");
    }
    Ok(())
}

/// The simulated farm, 60 m × 40 m in 0.5 m cells (120 × 80), like the paper's field: grass
/// all around; a block of corn (x 12–60 m, y 8–32 m) cut by three wide north–south dirt roads
/// (x 22–25, 37–40, 50–53 m) between groups of rows; a dirt farm track along the block's north
/// side (y 5–8 m, from x 10 m) and one south of it across 3 m of grass (y 35–37.5 m, from x 6 m).
/// Classes: 0 dirt, 1 grass, 2 corn.
fn field_layout(out: &std::path::Path) -> Result<()> {
    const CELL_M: f64 = 0.5;
    let (w, h) = (120usize, 80usize);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "small non-negative metres")]
    let c = |m: f64| (m / CELL_M).round() as usize;
    let mut classes = vec![1u8; w * h];
    let mut fill = |x: (f64, f64), y: (f64, f64), class: u8| {
        for row in c(y.0)..c(y.1) {
            for col in c(x.0)..c(x.1) {
                classes[row * w + col] = class;
            }
        }
    };
    fill((12.0, 60.0), (8.0, 32.0), 2);
    for x0 in [22.0, 37.0, 50.0] {
        fill((x0, x0 + 3.0), (8.0, 32.0), 0);
    }
    fill((10.0, 60.0), (5.0, 8.0), 0);
    fill((6.0, 60.0), (35.0, 37.5), 0);
    let palette = [(0u8, [139u8, 99, 61], "dirt"), (1, [70, 160, 60], "grass"), (2, [235, 200, 50], "corn")];
    let mut rgb = Vec::with_capacity(w * h * 3);
    for &k in &classes {
        rgb.extend_from_slice(&palette[usize::from(k)].1);
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    #[allow(clippy::cast_possible_truncation, reason = "120 × 80")]
    let image = image::RgbImage::from_raw(w as u32, h as u32, rgb).context("image buffer")?;
    let png = out.join("segmentation.png");
    image.save_with_format(&png, image::ImageFormat::Png).with_context(|| format!("writing {}", png.display()))?;
    let mut text = String::from("class,r,g,b,name\n");
    for (k, [r, g, b], name) in palette {
        text.push_str(&format!("{k},{r},{g},{b},{name}\n"));
    }
    write_atomically(&out.join("palette.csv"), |w| Ok(w.write_all(text.as_bytes())?))?;
    // The same map as a CSV grid of class ids (numpy-readable; scripts/field_pairs.py uses it).
    let class_grid = terrawatt_terrain::Grid::from_vec(
        w,
        h,
        classes.iter().map(|&k| terrawatt_terrain::ClassId(u16::from(k))).collect(),
    )?;
    let mut csv = Vec::new();
    terrawatt_terrain::write_csv_grid(&mut csv, terrawatt_terrain::GridLayer::Class(&class_grid))?;
    write_atomically(&out.join("classes.csv"), |w| Ok(w.write_all(&csv)?))?;
    // The farm's DEM (field.ron and the walkthrough of docs/field.md): flat, with the dirt
    // roads and tracks 5 cm below the grass beside them (the paper's "height gap on the
    // boundary between the dirt area and the grass").
    let elevation: Vec<f64> = classes.iter().map(|&k| if k == 0 { -0.05 } else { 0.0 }).collect();
    let elevation = terrawatt_terrain::Grid::from_vec(w, h, elevation)?;
    let mut text = Vec::new();
    terrawatt_terrain::write_csv_grid(&mut text, terrawatt_terrain::GridLayer::Number(&elevation))?;
    write_atomically(&out.join("elevation.csv"), |w| Ok(w.write_all(&text)?))?;
    // And a robot log: the field robot of field.ron driving a loop over grass and dirt on that
    // ground (north track, a road, back over the grass), logged by the telemetry simulator.
    let map = terrawatt_terrain::TerrainMap::new(class_grid, CELL_M)?
        .with_impassable([terrawatt_terrain::ClassId(2)])
        .with_elevation(elevation)?;
    let unit = terrawatt_energy::EnergyGrid::new(
        map.classes().map(|c| if *c == terrawatt_terrain::ClassId(2) { f64::INFINITY } else { 1.0 }),
    )?;
    let graph = terrawatt_planners::GridGraph::new(&unit, CELL_M)?;
    let waypoints = [(20, 20), (76, 12), (76, 60), (30, 68), (20, 40)];
    let mut path = vec![terrawatt_terrain::Cell::new(waypoints[0].0, waypoints[0].1)];
    for pair in waypoints.windows(2) {
        let leg = terrawatt_planners::dijkstra(
            &graph,
            terrawatt_terrain::Cell::new(pair[0].0, pair[0].1),
            terrawatt_terrain::Cell::new(pair[1].0, pair[1].1),
        )?;
        path.extend_from_slice(&leg.cells[1..]);
    }
    let robot = terrawatt_energy::RobotModel::new(
        25.0,
        0.6,
        [(terrawatt_terrain::ClassId(0), 0.11), (terrawatt_terrain::ClassId(1), 0.15)],
    )?;
    let sim = terrawatt_energy::telemetry_sim::TelemetrySimulator {
        model: robot,
        speed_m_per_s: 0.5,
        turn_energy_j_per_rad: 12.0,
        turn_duration_s: 0.6,
        rate_hz: 10.0,
        voltage_v: 24.0,
        voltage_noise_std: 0.05,
        current_noise_std: 0.08,
        seed: 7,
    };
    let log = sim.simulate(&map, &path)?;
    let mut text = Vec::new();
    terrawatt_energy::telemetry::write_telemetry_csv(&mut text, &log)?;
    write_atomically(&out.join("robot-log.csv"), |w| Ok(w.write_all(&text)?))?;
    println!(
        "wrote {}, palette.csv, classes.csv, elevation.csv and robot-log.csv ({w}×{h} cells of {CELL_M} m; a {:.0} s drive)",
        png.display(),
        log.last().map_or(0.0, |p| p.t_s)
    );
    Ok(())
}

/// The scenario files (`*.ron`) of a directory, sorted by name.
fn ron_files(dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    paths.sort();
    Ok(paths)
}

/// Writes `table.md`, `table.csv` and `table.json` into `dir`.
fn write_tables(dir: &std::path::Path, markdown: &str, csv: &str, json: &serde_json::Value) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let json = serde_json::to_string_pretty(json)? + "\n";
    for (name, text) in [("table.md", markdown), ("table.csv", csv), ("table.json", &json)] {
        write_atomically(&dir.join(name), |w| Ok(w.write_all(text.as_bytes())?))?;
    }
    Ok(())
}

/// The repository root (xtask's manifest is in `xtask/`).
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn reproduce_table(args: &ReproduceArgs) -> Result<()> {
    let root = root();
    let dir = root.join("fixtures/scenarios");
    let paths = ron_files(&dir)?;
    if paths.is_empty() {
        bail!("no scenarios (*.ron) in {}", dir.display());
    }
    let t0 = std::time::Instant::now();
    let scenarios = paths.iter().map(|p| terrawatt_experiments::Scenario::load(p)).collect::<Result<Vec<_>>>()?;
    let episodes = terrawatt_experiments::run_all(&scenarios)?;
    let table = terrawatt_experiments::Table::from_episodes(&scenarios, &episodes);
    let elapsed = t0.elapsed();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&table.json()?)?);
    } else {
        print!("{}", table.markdown());
        eprintln!("{} scenarios × 4 methods in {:.2} s", scenarios.len(), elapsed.as_secs_f64());
    }
    let results = args.results.clone().unwrap_or_else(|| root.join("results"));
    write_tables(&results, &table.markdown(), &table.csv(), &table.json()?)?;
    figures(&root, &results, &scenarios, &episodes)?;
    let expected_path = args.expected.clone().unwrap_or_else(|| root.join("fixtures/expected/table.ron"));
    bless_or_check(&table, &expected_path, args.bless, args.check)?;
    slope_table(args, &root, &results)?;
    field_table(args, &root, &results)?;
    real::real_data(args, &root, &results)
}

/// The slope table: the scenarios of `fixtures/slope/*.ron` (elevation grids, the gravity term
/// of method.md §2) with the four methods and the optimum of a planner that ignores the slope,
/// written to `results/slope/`, checked against `fixtures/expected/slope.ron`
/// (`--slope-expected`): the table's claims, and that ignoring the slope costs energy.
fn slope_table(args: &ReproduceArgs, root: &std::path::Path, results: &std::path::Path) -> Result<()> {
    let report = terrawatt_experiments::slope::SlopeReport::run(&ron_files(&root.join("fixtures/slope"))?)?;
    let text = report.markdown();
    if !args.json {
        print!("\n{text}");
    }
    let out = results.join("slope");
    write_tables(&out, &text, &report.table.csv(), &report.table.json()?)?;
    for (name, png) in report.figures()? {
        terrawatt_figures::save(&out.join(name), &png)?;
    }
    let expected_path = args.slope_expected.clone().unwrap_or_else(|| root.join("fixtures/expected/slope.ron"));
    bless_or_check(&report, &expected_path, args.bless, args.check)
}

/// The second table: the simulated field test of `fixtures/field/field.ron`, written to
/// `results/field/`, checked against `fixtures/expected/field.ron` (`--field-expected`).
fn field_table(args: &ReproduceArgs, root: &std::path::Path, results: &std::path::Path) -> Result<()> {
    use terrawatt_experiments::field::{Field, FieldReport, REPORT_SEEDS, field_figures};
    let t0 = std::time::Instant::now();
    let field = Field::load(&root.join("fixtures/field/field.ron"))?;
    let report = FieldReport::run(&field, Some(REPORT_SEEDS))?;
    let elapsed = t0.elapsed();
    let files = report.files(&field.file.name)?;
    if !args.json {
        print!("\n{}", files[0].1);
        eprintln!(
            "field test: {} pairs × 3 methods, then × {} seeds, in {:.2} s",
            report.runs.len(),
            REPORT_SEEDS.len(),
            elapsed.as_secs_f64()
        );
    }
    let dir = results.join("field");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for (name, text) in &files {
        write_atomically(&dir.join(name), |w| Ok(w.write_all(text.as_bytes())?))?;
    }
    for (name, png) in field_figures(&field, &report.runs)? {
        terrawatt_figures::save(&dir.join(name), &png)?;
    }
    let expected_path = args.field_expected.clone().unwrap_or_else(|| root.join("fixtures/expected/field.ron"));
    bless_or_check(&report, &expected_path, args.bless, args.check)
}

/// One figure per scenario (truth + the four trajectories) and the initialisation figure, in
/// `results/figures/` ([`terrawatt_experiments::table_figures`]).
fn figures(
    root: &std::path::Path,
    results: &std::path::Path,
    scenarios: &[terrawatt_experiments::Scenario],
    episodes: &[[terrawatt_nav::Episode; 4]],
) -> Result<()> {
    let dir = results.join("figures");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let init = root.join("fixtures/init/scenario.ron");
    for (name, png) in terrawatt_experiments::table_figures(scenarios, episodes, &init)? {
        terrawatt_figures::save(&dir.join(name), &png)?;
    }
    eprintln!("figures in {}", dir.display());
    Ok(())
}
