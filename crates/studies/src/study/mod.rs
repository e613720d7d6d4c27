//! Studies: methods × generated environments, with statistics (docs/studies.md).
//!
//! In `study/`: `presets.rs` (the variants and the preset table), `run.rs` (running a study,
//! reading and merging rows), `report.rs` (statistics and the summary); the public items are
//! re-exported here by name. Seed ranges and shards are `terrawatt_experiments`'s.

use serde::{Deserialize, Serialize};

mod presets;
mod report;
mod run;

pub use presets::{Fleet, Preset, Variant, parse_presets, preset, presets, telemetry_sensor};
pub use report::{MethodStats, method_stats, study_plot, summary_markdown};
pub use run::{merge_rows, read_episodes, run_study};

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
    use terrawatt_experiments::{SeedRange, Shard};

    #[test]
    fn the_preset_file() {
        let all = presets().unwrap();
        assert_eq!(all.len(), 19);
        let inf = preset("informative").unwrap();
        assert_eq!((inf.size, inf.replan_every, inf.variants.len()), (48, 10, 5));
        assert_eq!(
            inf.variants[1],
            Variant { honest_prior: true, kappa: 0.5, ..Variant::faithful("ours-honest-k0.5") }
        );
        assert_eq!(preset("real-informative").unwrap().variants.len(), 7);
        assert_eq!(preset("ablation-segmentation-uninformative").unwrap().variants.len(), 9);
        assert_eq!((preset("scale").unwrap().size, preset("scale").unwrap().variants.len()), (500, 0));
        let fleet = &preset("fleet").unwrap().variants[1];
        assert_eq!(fleet.fleet, Some(Fleet { robots: 3, sharing: terrawatt_experiments::Sharing::EachOwn }));
        let err = preset("informatve").unwrap_err().to_string();
        assert!(err.contains("informatve") && err.contains("uninformative"), "{err}");

        let file = |sets: &str, presets: &str| {
            format!(
                "#![enable(implicit_some)]\n(defaults: (size: 48, replan_every: 10), variant_sets: [{sets}], presets: [{presets}])"
            )
        };
        let ok = file(
            "(name: \"a\", variants: [(name: \"ours-x\", kappa: 1.0)])",
            "(name: \"p\", family: Farm, prior: Informative, size: 20, variants: [\"a\"])",
        );
        let parsed = parse_presets(&ok, "t.ron").unwrap();
        assert_eq!((parsed[0].size, parsed[0].variants[0].kappa), (20, 1.0));
        for (bad, says) in [
            (file("", "(name: \"p\", family: Farm, prior: Informative, variants: [\"b\"])"), "no variant set \"b\""),
            (file("(name: \"a\", variants: [(name: \"ours\")])", ""), "not a method's"),
            (file("(name: \"a\", variants: [(name: \"x\", fleet: (robots: 0, sharing: EachOwn))])", ""), "robots >= 1"),
            (file("(name: \"a\", variants: [(name: \"x\", kapa: 1.0)])", ""), "kapa"),
            (file("(name: \"a\", variants: []), (name: \"a\", variants: [])", ""), "defined twice"),
            (
                file(
                    "(name: \"a\", variants: [(name: \"x\")])",
                    "(name: \"p\", family: Farm, prior: Informative, variants: [\"a\", \"a\"])",
                ),
                "twice",
            ),
            (
                file(
                    "",
                    "(name: \"p\", family: Farm, prior: Informative, variants: []), (name: \"p\", family: Farm, prior: Informative, variants: [])",
                ),
                "defined twice",
            ),
        ] {
            let err = format!("{:#}", parse_presets(&bad, "t.ron").unwrap_err());
            assert!(err.contains("t.ron") && err.contains(says), "{err} lacks {says}");
        }
    }

    #[test]
    fn shards_merge_into_the_single_run() {
        let p = preset("informative").unwrap();
        let size = 20;
        let range = SeedRange::new(0, 6).unwrap();
        let seeds = range.seeds(None);
        let whole = merge_rows(run_study(p, &seeds, size, None, &|| {}).unwrap()).unwrap();
        let mut parts = Vec::new();
        for k in 1..=3 {
            parts.extend(run_study(p, &range.seeds(Some(Shard::new(k, 3).unwrap())), size, None, &|| {}).unwrap());
        }
        let merged = merge_rows(parts).unwrap();
        assert_eq!(whole, merged);
        assert_eq!(summary_markdown(&whole), summary_markdown(&merged));
        let mut dup = merged.clone();
        dup.push(merged[0].clone());
        assert!(merge_rows(dup).is_err());
        // Pools of different sizes give the same rows.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let single = pool.install(|| merge_rows(run_study(p, &seeds, size, None, &|| {}).unwrap()).unwrap());
        assert_eq!(single, whole);
        assert!(summary_markdown(&whole).contains("| ours vs shortest |"));
    }
}
