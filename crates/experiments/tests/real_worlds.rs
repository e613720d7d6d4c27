//! The `borealtc` study family on the real data (`../shared/data/borealtc`; skipped without it,
//! except under CI): every cell's truth is a real metre of its class, laid so that horizontal
//! neighbours in a region are consecutive metres; the robot measures without added noise; the
//! environments are seeded; the study presets run and give a summary.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use terrawatt_experiments::families::{EnvironmentSpec, Family, Prior, generate};

#[test]
fn real_measurement_worlds() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/borealtc");
    if !data.is_dir() {
        assert!(std::env::var_os("CI").is_none(), "CI: {} is missing", data.display());
        eprintln!("skipped: no {}", data.display());
        return;
    }
    terrawatt_experiments::borealtc::load_study_series(&data).unwrap();
    let series = terrawatt_experiments::borealtc::loaded_study_series().unwrap();
    assert_eq!(series.len(), 5);
    assert_eq!(series[0].name, "ASPHALT");
    let spec =
        EnvironmentSpec { family: Family::Borealtc, prior: Prior::Informative, size: 32, seed: 4, replan_every: 10 };
    let s = generate(&spec).unwrap();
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
    assert_eq!(generate(&spec).unwrap().world.truth, s.world.truth);
    let p = terrawatt_experiments::study::preset("real-informative").unwrap();
    let rows = terrawatt_experiments::study::run_study(p, &[0, 1, 2], 24, &|| {}).unwrap();
    assert_eq!(rows.len(), 3 * (4 + p.variants.len()));
    assert!(rows.iter().all(|r| r.ratio >= 1.0 - 1e-12 && r.ratio.is_finite()));
}
