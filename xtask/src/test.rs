//! `cargo xtask test`: every test of the project, the README's test command. First the Rust
//! workspace's (`cargo test --workspace`: unit, integration, property and doc tests), then the
//! Python package's: the extension module built by maturin (`maturin develop --release`) into
//! a virtual environment, and its pytest suite (`crates/python/tests`) run against the release
//! `terrawatt` binary it compares with.
//!
//! The environment is `TERRAWATT_PYTHON`'s if that is set (CI's, with the test packages
//! installed), else `target/python-test`, created on the first run with `python3 -m venv` and
//! the test-only packages: maturin, numpy, pytest, scipy, scikit-learn.

use std::path::{Path, PathBuf};
use std::process::Command;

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

/// Runs every test.
pub fn test(root: &Path, args: &TestArgs) -> Result<()> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    run(
        "the Rust tests (cargo test --workspace)",
        Command::new(&cargo).current_dir(root).args(["test", "--workspace"]),
    )?;
    run(
        "the terrawatt binary the Python tests compare with (release)",
        Command::new(&cargo).current_dir(root).args(["build", "--release", "--quiet", "-p", "terrawatt-cli"]),
    )?;
    let py = python(root)?;
    let prefix = Command::new(&py)
        .args(["-c", "import sys; print(sys.prefix)"])
        .output()
        .with_context(|| format!("running {}", py.display()))?;
    let prefix = String::from_utf8(prefix.stdout).context("sys.prefix")?.trim().to_owned();
    run(
        "the Python package, built by maturin into the test environment",
        Command::new(&py)
            .current_dir(root.join("crates/python"))
            .args(["-m", "maturin", "develop", "--release", "--quiet"])
            .env("VIRTUAL_ENV", &prefix)
            .env("CARGO", &cargo),
    )?;
    run(
        "the Python tests (pytest crates/python/tests)",
        Command::new(&py)
            .current_dir(root)
            .args(["-m", "pytest", "crates/python/tests", "-q"])
            .args(&args.pytest)
            .env("TERRAWATT_BIN", root.join("target/release/terrawatt")),
    )
}
