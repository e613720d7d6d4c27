//! The `borealtc` study family on the real data (the repository's copy, `data/borealtc`): every
//! cell's truth is a real metre of its class, laid so that horizontal
//! neighbours in a region are consecutive metres; the robot measures without added noise; the
//! environments are seeded; the study presets run and give a summary.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use terrawatt_borealtc::{ClassSeries, load_study_series};
use terrawatt_studies::families::{EnvironmentSpec, Family, Prior, generate};

fn repository_data() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc")
}

#[test]
fn real_measurement_worlds() {
    let series = load_study_series(&repository_data()).unwrap();
    let real = Some(series.as_slice());
    assert_eq!(series.len(), 5);
    assert_eq!(series[0].name, "ASPHALT");
    let spec =
        EnvironmentSpec { family: Family::Borealtc, prior: Prior::Informative, size: 32, seed: 4, replan_every: 10 };
    let s = generate(&spec, real).unwrap();
    assert_eq!(s.file.measurement_noise_std.to_bits(), 0f64.to_bits());
    // Every cell's truth is a value of its class's real series.
    for (cell, c) in s.world.map.classes().iter_cells() {
        let v = s.world.truth.grid()[cell];
        assert!(series[usize::from(c.0)].values.iter().any(|x| x.to_bits() == v.to_bits()), "{cell}: {v}");
    }
    // Along a row, neighbours of one class are consecutive metres of its series.
    let (mut consecutive, mut pairs) = (0, 0);
    for y in 0..32 {
        for x in 0..31 {
            let (a, b) = (terrawatt_terrain::Cell::new(x, y), terrawatt_terrain::Cell::new(x + 1, y));
            let (ca, cb) = (s.world.map.classes()[a], s.world.map.classes()[b]);
            if ca != cb {
                continue;
            }
            let vals = &series[usize::from(ca.0)].values;
            let (va, vb) = (s.world.truth.grid()[a], s.world.truth.grid()[b]);
            pairs += 1;
            consecutive += usize::from(vals.windows(2).any(|w| {
                (w[0].to_bits() == va.to_bits() && w[1].to_bits() == vb.to_bits())
                    || (w[1].to_bits() == va.to_bits() && w[0].to_bits() == vb.to_bits())
            }));
        }
    }
    assert!(consecutive * 10 >= pairs * 9, "{consecutive} of {pairs} horizontal pairs consecutive");
    // Seeded; a preset runs.
    assert_eq!(generate(&spec, real).unwrap().world.truth, s.world.truth);
    let p = terrawatt_studies::study::preset("real-informative").unwrap();
    let rows = terrawatt_studies::study::run_study(p, &[0, 1, 2], 24, real, &|| {}).unwrap();
    assert_eq!(rows.len(), 3 * (4 + p.variants.len()));
    assert!(rows.iter().all(|r| r.ratio >= 1.0 - 1e-12 && r.ratio.is_finite()));
}

/// Each call works on the data it is given: a second data set in the same process gives its own
/// worlds (with a process-wide cache, the first load won).
#[test]
fn two_data_sets_in_one_process_give_their_own_worlds() {
    let full = load_study_series(&repository_data()).unwrap();
    // A second data set: every terrain, but only its first two runs.
    let dir = tempfile::tempdir().unwrap();
    for terrain in ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"] {
        let to = dir.path().join(terrain);
        std::fs::create_dir(&to).unwrap();
        for run in ["pro_00.csv", "pro_01.csv"] {
            std::fs::copy(repository_data().join(terrain).join(run), to.join(run)).unwrap();
        }
    }
    let two: Vec<ClassSeries> = load_study_series(dir.path()).unwrap();
    assert_eq!((two.len(), full.len()), (5, 5));
    assert_ne!(
        two.iter().map(|s| s.values.len()).collect::<Vec<_>>(),
        full.iter().map(|s| s.values.len()).collect::<Vec<_>>(),
        "the second data set has fewer metres"
    );
    let spec =
        EnvironmentSpec { family: Family::Borealtc, prior: Prior::Informative, size: 24, seed: 1, replan_every: 10 };
    let a = generate(&spec, Some(&full)).unwrap();
    let b = generate(&spec, Some(&two)).unwrap();
    assert_ne!(a.world.truth, b.world.truth);
    assert_eq!(generate(&spec, Some(&full)).unwrap().world.truth, a.world.truth, "the first again, unchanged");
    let err = generate(&spec, None).unwrap_err().to_string();
    assert!(err.contains("BorealTC"), "{err}");
}
