//! Studies: methods × generated environments, with statistics (docs/studies.md).
//!
//! In `study/`: `presets.rs` (the variants and the preset table), `seeds.rs` (seed ranges,
//! shards, Slurm array tasks), `run.rs` (running a study, reading and merging rows),
//! `report.rs` (statistics and the summary); every item is re-exported here.

use serde::{Deserialize, Serialize};

mod presets;
mod report;
mod run;
mod seeds;

pub use presets::*;
pub use report::*;
pub use run::*;
pub use seeds::*;

/// One episode of a study (one row of `episodes.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Preset name.
    pub preset: String,
    /// Family name.
    pub family: String,
    /// Environment seed.
    pub seed: u64,
    /// Map side, cells.
    pub size: usize,
    /// Method name.
    pub method: String,
    /// Ground-truth energy of the driven trajectory, J.
    pub energy_j: f64,
    /// The optimum's energy on the same environment, J.
    pub optimal_j: f64,
    /// `energy_j / optimal_j`.
    pub ratio: f64,
    /// Driven length, m.
    pub length_m: f64,
    /// Plans made.
    pub replans: usize,
    /// Distinct cells measured.
    pub measured_cells: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsing() {
        assert_eq!(parse_seeds("0..200").unwrap(), 0..200);
        assert!(parse_seeds("5..5").is_err() && parse_seeds("a..b").is_err() && parse_seeds("3").is_err());
        assert_eq!(parse_shard("2/4").unwrap(), (2, 4));
        fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
            move |k: &str| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| (*v).to_owned())
        }
        assert_eq!(slurm_shard(env(&[])).unwrap(), None);
        let one_based = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(slurm_shard(env(&one_based)).unwrap(), Some((3, 4)));
        let zero_based = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "3")];
        assert_eq!(slurm_shard(env(&zero_based)).unwrap(), Some((1, 4)));
        assert_eq!(
            slurm_shard(env(&[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "5")])).unwrap(),
            Some((3, 5))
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
        assert!(parse_shard("0/4").is_err() && parse_shard("5/4").is_err() && parse_shard("1/0").is_err());
        assert_eq!(shard_seeds(10..20, Some((2, 3))), vec![11, 14, 17]);
        let mut all: Vec<u64> = (1..=3).flat_map(|k| shard_seeds(10..20, Some((k, 3)))).collect();
        all.sort_unstable();
        assert_eq!(all, (10..20).collect::<Vec<_>>(), "shards partition the seeds");
    }

    #[test]
    fn shards_merge_into_the_single_run() {
        let p = preset("informative").unwrap();
        let size = 20;
        let seeds: Vec<u64> = (0..6).collect();
        let whole = merge_rows(run_study(&p, &seeds, size, &|| {}).unwrap()).unwrap();
        let mut parts = Vec::new();
        for k in 1..=3 {
            parts.extend(run_study(&p, &shard_seeds(0..6, Some((k, 3))), size, &|| {}).unwrap());
        }
        let merged = merge_rows(parts).unwrap();
        assert_eq!(whole, merged);
        assert_eq!(summary_markdown(&whole), summary_markdown(&merged));
        let mut dup = merged.clone();
        dup.push(merged[0].clone());
        assert!(merge_rows(dup).is_err());
        // Pools of different sizes give the same rows.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let single = pool.install(|| merge_rows(run_study(&p, &seeds, size, &|| {}).unwrap()).unwrap());
        assert_eq!(single, whole);
        assert!(summary_markdown(&whole).contains("| ours vs shortest |"));
    }
}
