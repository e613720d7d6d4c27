//! The study's statistics per method and its Markdown summary.

use std::fmt::Write as _;

use anyhow::Result;
use terrawatt_experiments::Method;
use terrawatt_experiments::stats::{bootstrap_mean_ci, mean, median, wilcoxon};

use super::EpisodeRow;

/// Mean, median and 95% bootstrap CI of one method's ratios.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodStats {
    /// Method name.
    pub method: String,
    /// Mean ratio.
    pub mean: f64,
    /// Median ratio.
    pub median: f64,
    /// 95% percentile-bootstrap CI of the mean (2000 resamples, fixed seed).
    pub ci: (f64, f64),
}

/// The methods present in `rows`, in row order.
fn methods_of(rows: &[EpisodeRow]) -> Vec<&str> {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    methods
}

/// Per-method statistics of the ratio to the optimum.
pub fn method_stats(rows: &[EpisodeRow]) -> Vec<MethodStats> {
    methods_of(rows)
        .into_iter()
        .map(|m| {
            let v: Vec<f64> = rows.iter().filter(|r| r.method == m).map(|r| r.ratio).collect();
            MethodStats {
                method: m.to_owned(),
                mean: mean(&v),
                median: median(&v),
                ci: bootstrap_mean_ci(&v, 0.95, 2000, 20_261_213),
            }
        })
        .collect()
}

/// The summary: per method the mean, median and 95% bootstrap CI of the ratio to the optimum;
/// paired comparisons of ours against each baseline (wins, losses, Wilcoxon signed-rank p).
pub fn summary_markdown(rows: &[EpisodeRow]) -> String {
    let mut s = String::new();
    let Some(first) = rows.first() else {
        return "# Study\n\nNo episodes.\n".into();
    };
    let methods = methods_of(rows);
    let ratios = |m: &str| -> std::collections::BTreeMap<u64, f64> {
        rows.iter().filter(|r| r.method == m).map(|r| (r.seed, r.ratio)).collect()
    };
    let n_env = ratios(Method::Ours.name()).len();
    let (lo, hi) = (rows.iter().map(|r| r.seed).min().unwrap_or(0), rows.iter().map(|r| r.seed).max().unwrap_or(0));
    let _ = writeln!(
        s,
        "# Study `{}`\n\nFamily {}, {}×{} cells of 1 m; {} environments (seeds {}..{}). Ratios are energy / optimal energy on the same environment.\n",
        first.preset,
        first.family,
        first.size,
        first.size,
        n_env,
        lo,
        hi + 1
    );
    s.push_str(
        "| method | mean ratio | median | 95% CI of the mean (bootstrap, 2000 resamples) |\n|---|---|---|---|\n",
    );
    for st in method_stats(rows) {
        let _ = writeln!(s, "| {} | {:.4} | {:.4} | [{:.4}, {:.4}] |", st.method, st.mean, st.median, st.ci.0, st.ci.1);
    }
    s.push_str("\nPaired comparisons (same environments): difference = ratio of the first − ratio of the second; a win is a lower ratio.\n\n");
    s.push_str("| comparison | wins | losses | ties | mean difference | Wilcoxon signed-rank p (two-sided) |\n|---|---|---|---|---|---|\n");
    let ours_like: Vec<&str> = methods.iter().copied().filter(|m| m.starts_with("ours")).collect();
    let mut pairs: Vec<(&str, &str)> = Vec::new();
    for o in &ours_like {
        if let Some(base) = o.strip_suffix("-shared") {
            // A fleet is compared with the same robots, each with its own GP.
            if let Some(ind) = methods.iter().find(|m| m.strip_suffix("-independent") == Some(base)) {
                pairs.push((o, ind));
            }
            continue;
        }
        if o.ends_with("-independent") {
            continue;
        }
        for b in ["shortest", "local"] {
            pairs.push((o, b));
        }
        if *o != "ours" {
            pairs.push((o, "ours"));
        }
    }
    for (a, b) in pairs {
        let (ra, rb) = (ratios(a), ratios(b));
        let d: Vec<f64> = ra.iter().filter_map(|(seed, r)| rb.get(seed).map(|o| r - o)).collect();
        let wins = d.iter().filter(|v| **v < -1e-12).count();
        let losses = d.iter().filter(|v| **v > 1e-12).count();
        let w = wilcoxon(&d);
        let _ = writeln!(
            s,
            "| {a} vs {b} | {wins} | {losses} | {} | {:+.4} | {:.3e} |",
            d.len() - wins - losses,
            mean(&d),
            w.p_value
        );
    }
    s
}

/// The study's plot (`plot.png`): every method's mean ratio to the optimum with its 95% CI.
pub fn study_plot(title: &str, rows: &[EpisodeRow]) -> Result<Vec<u8>> {
    let stats = method_stats(rows);
    let bars: Vec<terrawatt_figures::RatioBar<'_>> =
        stats.iter().map(|s| terrawatt_figures::RatioBar { method: &s.method, mean: s.mean, ci: s.ci }).collect();
    terrawatt_figures::study_plot(title, &bars)
}
