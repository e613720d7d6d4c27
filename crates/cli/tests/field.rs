#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
//! `terrawatt field`: the same table as `cargo xtask reproduce-table`, logs that `measure`
//! turns back into exactly the measurements the run used.

use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn the_field_command_writes_the_table_figures_and_logs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("field");
    let file = root().join("fixtures/field/field.ron");
    let run = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(["field", "--file", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--logs", "--seeds", "1..51"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // The committed results of reproduce-table, byte for byte.
    for f in ["table.md", "table.csv", "table.json", "seeds.csv"] {
        let committed = std::fs::read_to_string(root().join("results/field").join(f)).unwrap();
        assert_eq!(std::fs::read_to_string(out.join(f)).unwrap(), committed, "{f}");
    }
    assert!(out.join("field-path-1.png").exists() && out.join("field-path-2.png").exists());
    // The log of ours on path 1, measured by `terrawatt measure`, is the profile of the run.
    let log = out.join("logs/path-1-ours.csv");
    let meas = dir.path().join("m.csv");
    let f = |rel: &str| root().join("fixtures/field").join(rel).to_str().unwrap().to_owned();
    let m = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args([
            "measure",
            "--telemetry",
            log.to_str().unwrap(),
            "--classes",
            &f("segmentation.png"),
            "--palette",
            &f("palette.csv"),
            "--elevation",
            &f("elevation.csv"),
            "--mass-kg",
            "25",
            "--cell-size",
            "0.5",
            "--max-gap-s",
            "1.0",
            "--min-distance-m",
            "0.1",
            "--out",
            meas.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table.json")).unwrap()).unwrap();
    let profile = json[0]["methods"]["ours"]["profile_m_j_per_m"].as_array().unwrap();
    let text = std::fs::read_to_string(&meas).unwrap();
    let measured: Vec<f64> = text.lines().skip(1).map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(measured.len(), profile.len());
    for (a, b) in measured.iter().zip(profile) {
        // (serde_json's default float parser may be 1 ulp off; the CSVs round-trip exactly.)
        let b = b[1].as_f64().unwrap();
        assert!((a - b).abs() <= 1e-13 * b, "the log round-trips: {a} vs {b}");
    }
    // A broken field file is an error naming it.
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "(name: \"x\")").unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(["field", "--file", bad.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("bad.ron"));
}
