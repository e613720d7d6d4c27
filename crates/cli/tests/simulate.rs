//! `terrawatt simulate` on the fixture scenarios, as the outside check runs it.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(clippy::cast_possible_truncation, reason = "test and benchmark sizes, indices and counts are small")]

use std::path::Path;
use std::process::Command;

fn fixture(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures").join(rel).to_string_lossy().into_owned()
}

fn read_grid(path: &str) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect()
}

#[test]
fn every_method_reports_its_true_energy_and_none_beats_the_optimum() {
    let out = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(["simulate", "--scenario", &fixture("scenarios/2-cheap-band.ron")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let runs = v.as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(names, ["ours", "shortest", "local", "optimal"]);
    let truth = read_grid(&fixture("scenarios/2-cheap-band/energy.csv"));
    let optimal = runs[3]["energy_j"].as_f64().unwrap();
    for r in runs {
        let cells: Vec<(usize, usize)> = r["cells"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c[0].as_u64().unwrap() as usize, c[1].as_u64().unwrap() as usize))
            .collect();
        assert_eq!(cells.first(), Some(&(6, 113)));
        assert_eq!(cells.last(), Some(&(113, 6)));
        let (mut energy, mut length) = (0.0, 0.0);
        for w in cells.windows(2) {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            assert!(ax.abs_diff(bx) <= 1 && ay.abs_diff(by) <= 1 && w[0] != w[1], "{w:?}");
            let d = if ax != bx && ay != by { 2f64.sqrt() } else { 1.0 };
            energy += (truth[ay][ax] + truth[by][bx]) / 2.0 * d;
            length += d;
        }
        let reported = r["energy_j"].as_f64().unwrap();
        assert!((energy - reported).abs() < 1e-9 * energy, "{}: {energy} vs {reported}", r["method"]);
        assert!((length - r["length_m"].as_f64().unwrap()).abs() < 1e-9 * length);
        assert!(reported >= optimal * (1.0 - 1e-12), "{} below the optimum", r["method"]);
        assert!(r["replans"].as_u64().unwrap() >= 1);
        assert!(r["measured_cells"].as_u64().unwrap() <= cells.len() as u64);
    }
    let one = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(["simulate", "--scenario", &fixture("scenarios/2-cheap-band.ron"), "--method", "local"])
        .output()
        .unwrap();
    let single: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    assert_eq!(single.as_array().unwrap().len(), 1);
    assert_eq!(single[0], runs[2], "one method alone gives the same episode");
}

#[test]
fn bad_arguments_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "(name: \"x\", cell_size_m: 1.0)").unwrap();
    let good = fixture("scenarios/2-cheap-band.ron");
    let cases = [
        (vec!["simulate", "--scenario", &good, "--method", "best"], "not one of"),
        (vec!["simulate", "--scenario", "/nonexistent/s.ron"], "cannot read scenario"),
        (vec!["simulate", "--scenario", bad.to_str().unwrap()], "is not valid"),
    ];
    for (args, needle) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_terrawatt")).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
