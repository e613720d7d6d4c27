//! `cargo xtask <task>`: the project's own automation.
//!
//! - `gen-grid --size N [--seed S] --out FILE`: writes the seeded random energy grid the search
//!   benchmarks use (`EnergyGrid::random_uniform(N, N, 1, 100, S)`) as a CSV grid, so that
//!   `scripts/bench_scipy_dijkstra.py` times SciPy on exactly the same graph.
//!
//! Argument parsing is by hand to keep xtask's dependencies few.

#![allow(clippy::print_stdout, clippy::print_stderr, reason = "xtask is an edge that prints")]

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};

fn main() -> std::process::ExitCode {
    match run(std::env::args().skip(1).collect()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

const USAGE: &str = "usage: cargo xtask gen-grid --size N [--seed S] --out FILE";

fn run(args: Vec<String>) -> Result<()> {
    match args.first().map(String::as_str) {
        Some("gen-grid") => gen_grid(&args[1..]),
        Some("-h" | "--help") | None => {
            println!("{USAGE}");
            Ok(())
        }
        Some(other) => bail!("unknown task {other:?}\n{USAGE}"),
    }
}

/// The value after `--name`, if present.
fn flag<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map(String::as_str)
}

fn gen_grid(args: &[String]) -> Result<()> {
    let size: usize = flag(args, "--size").context(USAGE)?.parse().context("--size must be a whole number")?;
    let seed: u64 = flag(args, "--seed").unwrap_or("1").parse().context("--seed must be a whole number")?;
    let out = PathBuf::from(flag(args, "--out").context(USAGE)?);
    let grid = energy::EnergyGrid::random_uniform(size, size, 1.0, 100.0, seed)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut w =
        std::io::BufWriter::new(std::fs::File::create(&out).with_context(|| format!("creating {}", out.display()))?);
    for y in 0..grid.height() {
        let row = &grid.as_slice()[y * size..(y + 1) * size];
        let line: Vec<String> = row.iter().map(|v| format!("{v:?}")).collect();
        writeln!(w, "{}", line.join(","))?;
    }
    w.flush()?;
    println!("wrote {size}×{size} grid (seed {seed}) to {}", out.display());
    Ok(())
}
