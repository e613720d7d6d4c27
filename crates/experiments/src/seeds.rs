//! Seed ranges and shards: what `--seeds A..B` and `--shard K/N` stand for, checked when they
//! are made, and a Slurm array task's shard. The text forms are parsed by the command line
//! (`terrawatt study`), not here.

use anyhow::{Context, Result, bail};

/// A non-empty half-open range of environment seeds `[start, end)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SeedRange {
    start: u64,
    end: u64,
}

impl SeedRange {
    /// The seeds `start..end`; refused if empty.
    pub fn new(start: u64, end: u64) -> Result<Self> {
        if start >= end {
            bail!("the seed range {start}..{end} is empty (A must be < B)");
        }
        Ok(Self { start, end })
    }

    /// The seeds `start..end` of a constant, checked when it is compiled: in a `const` item an
    /// empty range fails the build; called at run time it panics (use [`SeedRange::new`] there).
    pub const fn constant(start: u64, end: u64) -> Self {
        assert!(start < end, "a seed range must not be empty");
        Self { start, end }
    }

    /// The first seed.
    pub fn start(&self) -> u64 {
        self.start
    }

    /// One past the last seed.
    pub fn end(&self) -> u64 {
        self.end
    }

    /// How many seeds (at least 1).
    pub fn len(&self) -> u64 {
        self.end - self.start
    }

    /// Never: a seed range is not empty (here for the `len` convention).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// As a `Range`.
    pub fn range(&self) -> std::ops::Range<u64> {
        self.start..self.end
    }

    /// The seeds of `shard` (all of them for `None`): every `N`-th seed starting at the `K`-th.
    pub fn seeds(&self, shard: Option<Shard>) -> Vec<u64> {
        match shard {
            None => self.range().collect(),
            Some(s) => self.range().filter(|x| (x - self.start) % s.n == s.k - 1).collect(),
        }
    }

    /// The most seeds one shard of this range holds (all of them for `None`).
    pub fn per_shard(&self, shard: Option<Shard>) -> u64 {
        shard.map_or(self.len(), |s| self.len().div_ceil(s.n))
    }
}

impl std::fmt::Display for SeedRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// Shard `K` of `N` (1-based, `1 ≤ K ≤ N`): every `N`-th seed from the `K`-th.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    k: u64,
    n: u64,
}

impl Shard {
    /// Shard `k` of `n`; refused unless `1 ≤ k ≤ n`.
    pub fn new(k: u64, n: u64) -> Result<Self> {
        if n == 0 || k == 0 || k > n {
            bail!("shard {k}/{n}: need 1 <= K <= N");
        }
        Ok(Self { k, n })
    }

    /// `K`, from 1.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// `N`, the number of shards.
    pub fn n(&self) -> u64 {
        self.n
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The shard of a Slurm job array task, from its environment: `K = SLURM_ARRAY_TASK_ID −
/// SLURM_ARRAY_TASK_MIN + 1` and `N = SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1` (so
/// `--array=0-3` and `--array=1-4` both give shards 1/4 … 4/4), or with only
/// `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT`, `K = ID + 1` of `N = COUNT` (IDs from 0).
/// `None` outside an array task. An array with a step or gaps (`COUNT ≠ MAX − MIN + 1`) is
/// refused: its tasks would not cover the shards. `get` reads a variable (`std::env::var`).
pub fn slurm_shard(get: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>> {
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
    Shard::new(k, n).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_ranges_and_shards() {
        let r = SeedRange::new(10, 20).unwrap();
        assert_eq!((r.start(), r.end(), r.len(), r.to_string()), (10, 20, 10, "10..20".to_owned()));
        assert!(SeedRange::new(5, 5).is_err() && SeedRange::new(6, 5).is_err());
        assert!(Shard::new(0, 4).is_err() && Shard::new(5, 4).is_err() && Shard::new(1, 0).is_err());
        let s = Shard::new(2, 3).unwrap();
        assert_eq!(r.seeds(Some(s)), vec![11, 14, 17]);
        assert_eq!((r.per_shard(Some(s)), r.per_shard(None)), (4, 10));
        let mut all: Vec<u64> = (1..=3).flat_map(|k| r.seeds(Some(Shard::new(k, 3).unwrap()))).collect();
        all.sort_unstable();
        assert_eq!(all, r.seeds(None), "shards partition the seeds");
    }

    #[test]
    fn slurm_array_tasks() {
        fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| (*v).to_owned())
        }
        let shard = |k, n| Some(Shard::new(k, n).unwrap());
        assert_eq!(slurm_shard(env(&[])).unwrap(), None);
        let one_based = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(slurm_shard(env(&one_based)).unwrap(), shard(3, 4));
        let zero_based = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "3")];
        assert_eq!(slurm_shard(env(&zero_based)).unwrap(), shard(1, 4));
        assert_eq!(
            slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "5")])).unwrap(),
            shard(3, 5)
        );
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(slurm_shard(env(&stepped)).unwrap_err().to_string().contains("step or gaps"));
        assert!(slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "5")])).is_err());
        assert!(slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "1")])).is_err());
    }
}
