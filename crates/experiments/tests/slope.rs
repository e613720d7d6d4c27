#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
//! Slope end to end: a scenario with an elevation grid, where the gravity term changes the best
//! path; energies checked against an independent sum of method.md §2's move energies.

use std::path::{Path, PathBuf};

use terrawatt_experiments::{Method, Scenario};
use terrawatt_terrain::Cell;

fn hill() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/slope/hill.ron")
}

/// method.md §2 by hand: `max(0, (e_a + e_b)/2 · ℓ + m·g·Δh)`, `ℓ = √(d² + Δh²)`.
fn walked_energy(s: &Scenario, cells: &[Cell]) -> f64 {
    let e = s.world.truth.grid();
    let h = s.world.map.elevation_m().unwrap();
    let m = s.world.mass_kg.unwrap();
    cells
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let d = if a.x != b.x && a.y != b.y { 2f64.sqrt() } else { 1.0 } * s.world.map.cell_size_m();
            let dh = h[b] - h[a];
            let l = d.hypot(dh);
            ((e[a] + e[b]) / 2.0 * l + m * 9.80665 * dh).max(0.0)
        })
        .sum()
}

#[test]
fn the_slope_changes_the_best_path_and_the_energies_are_method_md_s() {
    let s = Scenario::load(&hill()).unwrap();
    let optimal = s.run(Method::Optimal, terrawatt_nav::Snapshots::Skip).unwrap();
    let flat = s.run_flat_optimum().unwrap();
    let shortest = s.run(Method::Shortest, terrawatt_nav::Snapshots::Skip).unwrap();
    let ours = s.run(Method::Ours, terrawatt_nav::Snapshots::Skip).unwrap();
    for (name, ep) in [("optimal", &optimal), ("flat", &flat), ("shortest", &shortest), ("ours", &ours)] {
        let want = walked_energy(&s, &ep.cells);
        assert!((ep.energy_j - want).abs() < 1e-9 * want, "{name}: {} vs {want}", ep.energy_j);
        assert!(ep.energy_j >= optimal.energy_j - 1e-9, "{name} below the optimum");
    }
    // Flat, the straight road is best; with the slope the bypass north of the hill is.
    assert!(flat.cells.iter().all(|c| c.y == 40), "the flat optimum is the straight road");
    assert!(optimal.cells.iter().any(|c| c.y < 15), "the optimum takes the bypass");
    assert!(flat.energy_j > 1.2 * optimal.energy_j, "{} vs {}", flat.energy_j, optimal.energy_j);
    assert!(optimal.length_m > flat.length_m);
    // Shortest distance knows nothing of energy: it drives the straight road too.
    assert_eq!(shortest.cells, flat.cells);
    // Ours learns the two classes while planning with the DEM and ends within 1% of the optimum.
    assert!(ours.energy_j < 1.01 * optimal.energy_j, "{} vs {}", ours.energy_j, optimal.energy_j);
}

#[test]
fn elevation_and_mass_go_together() {
    let text = std::fs::read_to_string(hill()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for f in ["classes.csv", "energy.csv", "elevation.csv"] {
        std::fs::copy(hill().parent().unwrap().join(f), dir.path().join(f)).unwrap();
    }
    let cases = [
        ("    mass_kg: 60.0,\n", "", "needs the robot's `mass_kg`"),
        ("    elevation: \"elevation.csv\",\n", "", "only used with an `elevation`"),
        ("mass_kg: 60.0", "mass_kg: -1.0", "mass must be positive"),
        ("\"elevation.csv\"", "\"missing.csv\"", "missing.csv"),
    ];
    for (from, to, want) in cases {
        assert!(text.contains(from), "{from}");
        let p = dir.path().join("s.ron");
        std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
        let err = format!("{:#}", Scenario::load(&p).expect_err(from));
        assert!(err.contains(want), "{from:?} → {err}");
    }
    // The elevation must have the map's shape.
    std::fs::write(dir.path().join("elevation.csv"), "0,0\n0,0\n").unwrap();
    let p = dir.path().join("s.ron");
    std::fs::write(&p, &text).unwrap();
    let err = format!("{:#}", Scenario::load(&p).unwrap_err());
    assert!(err.contains("elevation"), "{err}");
}
