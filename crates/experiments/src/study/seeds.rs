//! Seed ranges and shards: `--seeds A..B`, `--shard K/N` and a Slurm array task's shard.

use anyhow::{Context, Result, bail};

/// Parses `A..B` (half-open).
pub fn parse_seeds(text: &str) -> Result<std::ops::Range<u64>> {
    let (a, b) = text.split_once("..").with_context(|| format!("--seeds must be A..B (half-open), got {text:?}"))?;
    let (a, b): (u64, u64) = (
        a.trim().parse().with_context(|| format!("--seeds: {a:?} is not a whole number"))?,
        b.trim().parse().with_context(|| format!("--seeds: {b:?} is not a whole number"))?,
    );
    if a >= b {
        bail!("--seeds {text}: the range is empty (A must be < B)");
    }
    Ok(a..b)
}

/// Parses `K/N` (1-based shard `K` of `N`).
pub fn parse_shard(text: &str) -> Result<(u64, u64)> {
    let (k, n) = text.split_once('/').with_context(|| format!("--shard must be K/N, got {text:?}"))?;
    let (k, n): (u64, u64) = (
        k.trim().parse().with_context(|| format!("--shard: {k:?} is not a whole number"))?,
        n.trim().parse().with_context(|| format!("--shard: {n:?} is not a whole number"))?,
    );
    if n == 0 || k == 0 || k > n {
        bail!("--shard {text}: need 1 <= K <= N");
    }
    Ok((k, n))
}

/// The shard `K/N` of a Slurm job array task, from its environment: `K = SLURM_ARRAY_TASK_ID −
/// SLURM_ARRAY_TASK_MIN + 1` and `N = SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1` (so
/// `--array=0-3` and `--array=1-4` both give shards 1/4 … 4/4), or with only
/// `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT`, `K = ID + 1` of `N = COUNT` (IDs from 0).
/// `None` outside an array task. An array with a step or gaps (`COUNT ≠ MAX − MIN + 1`) is
/// refused: its tasks would not cover the shards. `get` reads a variable (`std::env::var`).
pub fn slurm_shard(get: impl Fn(&str) -> Option<String>) -> Result<Option<(u64, u64)>> {
    let Some(id) = get("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
    let num = |name: &str, text: &str| -> Result<u64> {
        text.trim().parse().with_context(|| format!("{name}={text:?} is not a whole number"))
    };
    let id = num("SLURM_ARRAY_TASK_ID", &id)?;
    let count = get("SLURM_ARRAY_TASK_COUNT").map(|c| num("SLURM_ARRAY_TASK_COUNT", &c)).transpose()?;
    let (k, n) = match (get("SLURM_ARRAY_TASK_MIN"), get("SLURM_ARRAY_TASK_MAX")) {
        (Some(lo), Some(hi)) => {
            let (lo, hi) = (num("SLURM_ARRAY_TASK_MIN", &lo)?, num("SLURM_ARRAY_TASK_MAX", &hi)?);
            if !(lo <= id && id <= hi) {
                bail!("SLURM_ARRAY_TASK_ID={id} is outside SLURM_ARRAY_TASK_MIN..=MAX = {lo}..={hi}");
            }
            let n = hi - lo + 1;
            if let Some(c) = count
                && c != n
            {
                bail!(
                    "the Slurm array {lo}-{hi} has {c} tasks, not {n}: an array with a step or gaps does not cover the shards; use --array={lo}-{hi} (or give --shard K/N)"
                );
            }
            (id - lo + 1, n)
        }
        _ => {
            let Some(c) = count else {
                bail!(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_MIN/MAX nor SLURM_ARRAY_TASK_COUNT is; give --shard K/N"
                )
            };
            if id >= c {
                bail!("SLURM_ARRAY_TASK_ID={id} with SLURM_ARRAY_TASK_COUNT={c}: IDs must run from 0 (or set MIN/MAX)");
            }
            (id + 1, c)
        }
    };
    Ok(Some((k, n)))
}

/// The seeds of shard `K/N` of `seeds`: every `N`-th seed starting at the `K`-th.
pub fn shard_seeds(seeds: std::ops::Range<u64>, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        None => seeds.collect(),
        Some((k, n)) => seeds.clone().filter(|s| (s - seeds.start) % n == k - 1).collect(),
    }
}
