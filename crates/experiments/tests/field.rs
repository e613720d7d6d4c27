#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
#![allow(clippy::cast_possible_wrap, reason = "test and benchmark sizes, indices and counts are small")]
//! The simulated field test: physics recovered from the telemetry, turning peaks, determinism,
//! the check, and bad field files.

use std::path::{Path, PathBuf};

use terrawatt_experiments::Method;
use terrawatt_experiments::field::{Field, check_field, field_expectation, field_json};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/field/field.ron")
}

#[test]
fn measurements_recover_the_physics_and_show_the_turns() {
    let field = Field::load(&fixture()).unwrap();
    let runs = field.run().unwrap();
    for run in &runs {
        for t in &run.trajectories {
            let cells = &t.episode.cells;
            assert_eq!(t.profile.len(), cells.len(), "{} {}: one measurement per cell", run.spec.name, t.method.name());
            let mut peak: f64 = 0.0;
            for (k, &(_, e)) in t.profile.iter().enumerate() {
                let class = field.world.map.class_at(cells[k]).unwrap();
                let flat = field.robot.flat_cost_j_per_m(class).unwrap();
                let straight = k > 1
                    && k + 2 < cells.len()
                    && (k - 2..=k + 2).all(|j| field.world.map.class_at(cells[j]) == Some(class))
                    && {
                        let d = |a: usize| {
                            (cells[a + 1].x as i64 - cells[a].x as i64, cells[a + 1].y as i64 - cells[a].y as i64)
                        };
                        (k - 2..k + 2).all(|j| d(j) == d(k))
                    };
                if straight {
                    // Sensor noise only: σ_I = 0.08 A at 24 V over ~10 samples per cell.
                    assert!(
                        (e - flat).abs() < 0.08 * flat,
                        "{} {} cell {k}: {e} vs {flat}",
                        run.spec.name,
                        t.method.name()
                    );
                }
                peak = peak.max(e - flat);
            }
            // Every 8-connected path with a bend turns at least 45°: 12 J/rad · π/4 = 9.4 J in a
            // cell of 0.5 m or 0.71 m: at least +13 J/m.
            assert!(
                peak > 13.0,
                "{} {}: the turns must show (largest excess {peak:.1} J/m)",
                run.spec.name,
                t.method.name()
            );
        }
    }
    // The energy the log records is the model's plus the turns, never less.
    for run in &runs {
        for t in &run.trajectories {
            assert!(t.logged_energy_j > t.episode.energy_j, "{} {}", run.spec.name, t.method.name());
            assert!(t.logged_energy_j < 1.1 * t.episode.energy_j, "{} {}", run.spec.name, t.method.name());
        }
    }
}

#[test]
fn field_runs_are_bit_identical_at_any_thread_count() {
    let field = Field::load(&fixture()).unwrap();
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| field_json(&field.run().unwrap()).to_string())
    };
    let one = at(1);
    assert_eq!(one, at(2));
    assert_eq!(one, at(3));
}

#[test]
fn the_check_guards_the_papers_finding() {
    let field = Field::load(&fixture()).unwrap();
    let runs = field.run().unwrap();
    let expected = field_expectation(&runs, None);
    assert!(check_field(&runs, None, &expected).passed(), "{:?}", check_field(&runs, None, &expected));
    // Swap ours and the shortest path: longer-and-cheaper breaks both ways.
    let mut swapped = runs.clone();
    for r in &mut swapped {
        let (a, b) = (
            r.trajectories.iter().position(|t| t.method == Method::Ours).unwrap(),
            r.trajectories.iter().position(|t| t.method == Method::Shortest).unwrap(),
        );
        let (ea, eb) = (r.trajectories[a].clone(), r.trajectories[b].clone());
        r.trajectories[a] = terrawatt_experiments::field::FieldTrajectory { method: Method::Ours, ..eb };
        r.trajectories[b] = terrawatt_experiments::field::FieldTrajectory { method: Method::Shortest, ..ea };
    }
    let failures = check_field(&swapped, None, &field_expectation(&swapped, None)).failures().join("\n");
    assert!(failures.contains("longer path") && failures.contains("must be cheaper"), "{failures}");
    let failures = check_field(&runs[..1], None, &expected).failures().join("\n");
    assert!(failures.contains("1 field runs, the expectation has 2"), "{failures}");
}

/// Writes the fixture with `edit` applied next to copies of its inputs and loads it.
fn load_edited(edit: impl Fn(String) -> String) -> String {
    let dir = tempfile::tempdir().unwrap();
    let src = fixture();
    let src_dir = src.parent().unwrap();
    for f in ["segmentation.png", "palette.csv", "elevation.csv"] {
        std::fs::copy(src_dir.join(f), dir.path().join(f)).unwrap();
    }
    let path = dir.path().join("field.ron");
    std::fs::write(&path, edit(std::fs::read_to_string(&src).unwrap())).unwrap();
    format!("{:#}", Field::load(&path).expect_err("must be rejected"))
}

#[test]
fn bad_field_files_name_the_field() {
    let cases: [(&str, &str, &str); 6] = [
        ("start: (20, 20)", "start: (30, 30)", "start: cell (30, 30) is impassable"),
        ("goal: (74, 62)", "goal: (500, 62)", "outside the 120×80 map"),
        ("rolling_resistance: {0: 0.11, 1: 0.15}", "rolling_resistance: {0: 0.11}", "robot.rolling_resistance"),
        ("turn_energy_j_per_rad: 12.0", "turn_energy_j_per_rad: -1.0", "turn_energy_j_per_rad"),
        ("replan_every: 5", "replan_every: 0", "replan_every"),
        ("mass_kg: 25.0", "mass_kg: 0.0", "`robot`"),
    ];
    for (from, to, want) in cases {
        let err = load_edited(|t| {
            assert!(t.contains(from), "{from}");
            t.replacen(from, to, 1)
        });
        assert!(err.contains(want), "{to}: {err}");
    }
    let err = load_edited(|t| t.replacen("seed: 1", "seed: 1, surprise: 2", 1));
    assert!(err.contains("surprise"), "{err}");
}

#[test]
fn the_segmentation_png_and_the_class_csv_are_the_same_map() {
    let dir = fixture().parent().unwrap().to_owned();
    let palette = terrawatt_terrain::Palette::read(&dir.join("palette.csv")).unwrap();
    let png = terrawatt_terrain::read_class_map(&dir.join("segmentation.png"), Some(&palette)).unwrap();
    let csv = terrawatt_terrain::read_class_map(&dir.join("classes.csv"), None).unwrap();
    assert_eq!(png, csv);
    assert_eq!(png.shape(), (120, 80));
}

#[test]
fn the_seed_study_is_deterministic_and_checked() {
    let field = Field::load(&fixture()).unwrap();
    let at = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| field.run_seeds(terrawatt_experiments::SeedRange::new(1, 5).unwrap()).unwrap())
    };
    let seeds = at(2);
    assert_eq!(seeds, at(1));
    assert_eq!(seeds.len(), 2);
    assert!(seeds.iter().all(|m| m.saved_percent.len() == 4));
    // Seed 1 of the study is the file's own run.
    let runs = field.run().unwrap();
    assert_eq!(seeds[0].saved_percent[0].to_bits(), runs[0].saved_percent().to_bits(), "bit-identical");
    let mut expected = field_expectation(&runs, Some(&seeds));
    assert!(check_field(&runs, Some(&seeds), &expected).passed());
    expected.runs[1].seeds_mean_saved_percent = expected.runs[1].seeds_mean_saved_percent.map(|v| v + 0.2);
    let failures = check_field(&runs, Some(&seeds), &expected).failures().join("\n");
    assert!(failures.contains("path 2: mean saving over the seeds"), "{failures}");
    assert!(!check_field(&runs, None, &expected).passed(), "an expected seed study must be run");
}
