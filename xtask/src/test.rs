//! `cargo xtask test`: every test of the project, the README's test command. First the Rust
//! workspace's (`cargo test --workspace`: unit, integration, property and doc tests), then the
//! Python package's: the extension module built by maturin (`maturin develop --release`) into
//! a virtual environment, and its pytest suite (`crates/python/tests`) run against the release
//! `terrawatt` binary it compares with.
//!
//! The environment is `TERRAWATT_PYTHON`'s if that is set (CI's, with the test packages
//! installed), else `target/python-test`, created on the first run with `python3 -m venv` and
//! the test-only packages: maturin, numpy, pytest, scipy, scikit-learn.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result, bail};

/// Packages the Python tests need (none is a dependency of the package but numpy).
const TEST_PACKAGES: [&str; 5] = ["maturin", "numpy", "pytest", "scipy", "scikit-learn"];

/// Options of `cargo xtask test`.
#[derive(Debug, clap::Args)]
pub struct TestArgs {
    /// Arguments passed on to pytest (e.g. `-k gp -x`), after `--`.
    #[arg(last = true, value_name = "PYTEST_ARGS")]
    pytest: Vec<String>,
}

fn run(what: &str, cmd: &mut Command) -> Result<()> {
    eprintln!("== {what}");
    let status = cmd.status().with_context(|| format!("{what}: cannot start {:?}", cmd.get_program()))?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}

/// Which runner's summary lines to count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Runner {
    Cargo,
    Pytest,
}

/// Tests counted from the runners' own summary lines.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    passed: u64,
    failed: u64,
    skipped: u64,
}

impl Counts {
    /// Adds what one summary line says: cargo's `test result: ok. 5 passed; 0 failed; 1 ignored;
    /// …` or pytest's `84 passed, 2 skipped in 1.80s`.
    fn read(&mut self, line: &str, runner: Runner) {
        let summary = match runner {
            Runner::Cargo => line.starts_with("test result:"),
            Runner::Pytest => (line.contains(" passed") || line.contains(" failed")) && line.contains(" in "),
        };
        if !summary {
            return;
        }
        let words: Vec<&str> =
            line.split(|c: char| c.is_whitespace() || c == ';' || c == ',').filter(|w| !w.is_empty()).collect();
        for pair in words.windows(2) {
            let Ok(n) = pair[0].parse::<u64>() else { continue };
            match pair[1] {
                "passed" => self.passed += n,
                "failed" => self.failed += n,
                "ignored" | "skipped" => self.skipped += n,
                _ => {}
            }
        }
    }
}

/// Runs a test runner, its standard output passed through line by line and counted.
fn run_counted(what: &str, runner: Runner, cmd: &mut Command, counts: &mut Counts) -> Result<()> {
    eprintln!("== {what}");
    let mut child =
        cmd.stdout(Stdio::piped()).spawn().with_context(|| format!("{what}: cannot start {:?}", cmd.get_program()))?;
    let stdout = child.stdout.take().context("the runner's standard output")?;
    let mut out = std::io::stdout().lock();
    for line in BufReader::new(stdout).lines() {
        let line = line.context("reading the runner's output")?;
        counts.read(&line, runner);
        writeln!(out, "{line}")?;
    }
    drop(out);
    let status = child.wait()?;
    if !status.success() {
        bail!("{what} failed ({status})");
    }
    Ok(())
}

/// The Python to test with: `TERRAWATT_PYTHON`, or the venv under `target/python-test`
/// (created and provisioned if missing).
fn python(root: &Path) -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("TERRAWATT_PYTHON") {
        return Ok(PathBuf::from(p));
    }
    let venv = root.join("target/python-test");
    let py = venv.join("bin/python");
    if !py.exists() {
        run("a virtual environment for the Python tests", Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
        run(
            "the Python test packages",
            Command::new(&py)
                .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
                .args(TEST_PACKAGES),
        )?;
    }
    Ok(py)
}

/// Runs `cmd` with its output captured, and shows the output only if it fails: for a step that
/// runs beside another whose output is being shown.
fn run_quietly(what: &str, cmd: &mut Command) -> Result<()> {
    let out = cmd.output().with_context(|| format!("{what}: cannot start {:?}", cmd.get_program()))?;
    if !out.status.success() {
        std::io::stderr().write_all(&out.stdout)?;
        std::io::stderr().write_all(&out.stderr)?;
        bail!("{what} failed ({})", out.status);
    }
    Ok(())
}

/// Runs every test.
///
/// The release builds the Python tests need (the `terrawatt` binary, the extension module) run
/// on a second thread while the Rust tests build and run: they are another profile's target
/// directory, so neither waits for the other's lock, and a 2-core machine keeps both cores busy
/// through the tests' serial stretches.
pub fn test(root: &Path, args: &TestArgs) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let py = python(root)?;
    let prefix = Command::new(&py)
        .args(["-c", "import sys; print(sys.prefix)"])
        .output()
        .with_context(|| format!("running {}", py.display()))?;
    let prefix = String::from_utf8(prefix.stdout).context("sys.prefix")?.trim().to_owned();
    let mut counts = Counts::default();
    let (rust, release) = std::thread::scope(|scope| {
        let release = scope.spawn(|| -> Result<()> {
            eprintln!("== beside the Rust tests: the terrawatt binary the Python tests compare with (release), then the Python package, built by maturin into the test environment");
            run_quietly(
                "the terrawatt binary the Python tests compare with (release)",
                Command::new(&cargo).current_dir(root).args(["build", "--release", "--quiet", "-p", "terrawatt-cli"]),
            )?;
            run_quietly(
                "the Python package, built by maturin into the test environment",
                Command::new(&py)
                    .current_dir(root.join("crates/python"))
                    .args(["-m", "maturin", "develop", "--release", "--quiet"])
                    .env("VIRTUAL_ENV", &prefix)
                    .env("CARGO", &cargo),
            )
        });
        let rust = run_counted(
            "the Rust tests (cargo test --workspace)",
            Runner::Cargo,
            Command::new(&cargo).current_dir(root).args(["test", "--workspace"]),
            &mut counts,
        );
        (rust, release.join())
    });
    rust?;
    release.map_err(|_| anyhow::anyhow!("the release builds' thread panicked"))??;
    run_counted(
        "the Python tests (pytest crates/python/tests)",
        Runner::Pytest,
        Command::new(&py)
            .current_dir(root)
            .args(["-m", "pytest", "crates/python/tests", "-q"])
            .args(&args.pytest)
            .env("TERRAWATT_BIN", root.join("target/release/terrawatt")),
        &mut counts,
    )?;
    // One closing line for both runners (a failure ended the run above, after its own summary).
    println!("tests: {} passed, {} failed, {} skipped", counts.passed, counts.failed, counts.skipped);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_lines_are_counted() {
        let mut c = Counts::default();
        for (line, runner) in [
            (
                "test result: ok. 27 passed; 0 failed; 2 ignored; 0 measured; 0 filtered out; finished in 6.82s",
                Runner::Cargo,
            ),
            (
                "test result: FAILED. 2 passed; 1 failed; 0 ignored; 0 measured; 0 filtered out; finished in 0.1s",
                Runner::Cargo,
            ),
            ("82 passed, 2 skipped in 1.80s", Runner::Pytest),
            ("=== 3 failed, 5 passed in 0.2s ===", Runner::Pytest),
            ("test check::tests::within ... ok", Runner::Cargo),
            ("running 4 tests", Runner::Cargo),
            ("7 passed in 0.1s (not cargo's summary)", Runner::Cargo),
        ] {
            c.read(line, runner);
        }
        assert_eq!((c.passed, c.failed, c.skipped), (27 + 2 + 82 + 5, 1 + 3, 2 + 2));
    }
}
