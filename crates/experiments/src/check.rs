//! One way to check a report against its committed expectation: [`Check`] collects the lines
//! of what failed (a number outside its tolerance, a claim broken), [`Expected`] is what a
//! report implements (its expectation, its check, what a pass means), and [`bless_or_check`]
//! is what `cargo xtask reproduce-table --bless/--check` calls once per report.
//!
//! ```
//! use terrawatt_experiments::check::Check;
//!
//! let mut check = Check::default();
//! check.within("ours", 101.02, 101.0, 0.1, "%", 2);
//! check.within("shortest", f64::NAN, 120.0, 0.1, "%", 2); // NaN never passes
//! check.claim(101.02 <= 120.0, || "ours is above 120% of the optimum".to_owned());
//! assert_eq!(check.failures().len(), 1);
//! assert!(check.into_result("the table").is_err());
//! ```

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The failures of a check, one line each; it passes when there are none.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Check {
    failures: Vec<String>,
}

impl Check {
    /// Fails unless `got` is within `tolerance` of `want` (a NaN `got` or `want` never is). The
    /// line names `label` and shows both numbers with `digits` decimals and `unit`.
    pub fn within(
        &mut self,
        label: impl std::fmt::Display,
        got: f64,
        want: f64,
        tolerance: f64,
        unit: &str,
        digits: usize,
    ) {
        let close = (got - want).abs() <= tolerance;
        if !close {
            self.failures
                .push(format!("{label}: {got:.digits$}{unit}, expected {want:.digits$}{unit} ± {tolerance}{unit}"));
        }
    }

    /// Fails with the line `broken()` unless `holds`.
    pub fn claim(&mut self, holds: bool, broken: impl FnOnce() -> String) {
        if !holds {
            self.failures.push(broken());
        }
    }

    /// Fails with `line`.
    pub fn fail(&mut self, line: impl Into<String>) {
        self.failures.push(line.into());
    }

    /// Adds another check's failures.
    pub fn extend(&mut self, other: Check) {
        self.failures.extend(other.failures);
    }

    /// The failure lines.
    pub fn failures(&self) -> &[String] {
        &self.failures
    }

    /// Whether nothing failed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }

    /// `Ok` if nothing failed, else an error listing the failures of `what` (e.g. "the slope
    /// table").
    pub fn into_result(self, what: &str) -> Result<()> {
        if self.failures.is_empty() {
            Ok(())
        } else {
            bail!("reproduce-table --check failed on {what}:\n  {}", self.failures.join("\n  "))
        }
    }
}

/// A report with a committed expectation.
pub trait Expected {
    /// What is committed (a RON file under `fixtures/expected/`).
    type Expectation: Serialize + DeserializeOwned;
    /// The report's name in messages ("the table", "the field test", …).
    const WHAT: &'static str;
    /// This report's expectation, for `--bless`.
    fn expectation(&self) -> Self::Expectation;
    /// This report against a committed expectation: every number within its tolerance, every
    /// claim holding.
    fn check(&self, expected: &Self::Expectation) -> Check;
    /// What a passing check means, for the line printed after it.
    fn passed_means(&self) -> String;
}

/// Writes the report's expectation to `path` if `bless` (atomically), then, if `check`, reads
/// `path` and checks the report against it; says on stderr what it did.
pub fn bless_or_check<R: Expected>(report: &R, path: &Path, bless: bool, check: bool) -> Result<()> {
    if bless {
        let text = ron::ser::to_string_pretty(&report.expectation(), ron::ser::PrettyConfig::default())? + "\n";
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut out = terrawatt_outputs::Outputs::default();
        out.plan(path, "the expectation")?;
        out.write_bytes(path, text.as_bytes())?;
        out.commit()?;
        eprintln!("blessed {}", path.display());
    }
    if check {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the expectation {} (run --bless to create it)", path.display()))?;
        let expected: R::Expectation = ron::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        report.check(&expected).into_result(R::WHAT)?;
        eprintln!("{} check passed against {}: {}", R::WHAT, path.display(), report.passed_means());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_and_claims() {
        let mut c = Check::default();
        c.within("a", 1.05, 1.0, 0.1, " m", 2);
        c.within("b", 1.0, f64::NAN, 0.1, " m", 2);
        c.within("c", f64::INFINITY, f64::INFINITY, 0.1, " m", 2);
        c.within("d", 1.2, 1.0, 0.1, " m", 2);
        assert_eq!(c.failures().len(), 3, "{:?}", c.failures());
        assert_eq!(c.failures()[2], "d: 1.20 m, expected 1.00 m ± 0.1 m");
        c.claim(true, || unreachable!());
        c.claim(false, || "broken".into());
        let err = c.into_result("the test").unwrap_err().to_string();
        assert!(err.starts_with("reproduce-table --check failed on the test:\n  b: 1.00 m, expected NaN m"), "{err}");
        assert!(err.ends_with("\n  broken"), "{err}");
        assert!(Check::default().into_result("x").is_ok());
    }
}
