//! `cargo xtask reproduce-table --check` against the committed and a tampered expectation.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use std::path::Path;
use std::process::Command;

fn reproduce(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce-table", "--no-real-data"])
        .args(args)
        .output()
        .expect("xtask runs")
}

#[test]
fn check_passes_on_the_committed_expectation_and_fails_when_tampered() {
    let dir = tempfile::tempdir().unwrap();
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/expected/table.ron");
    let text = std::fs::read_to_string(&committed).unwrap();
    let good = dir.path().join("good.ron");
    std::fs::write(&good, &text).unwrap();
    let results = dir.path().join("results");
    let r = results.to_str().unwrap();
    let out = reproduce(&["--check", "--expected", good.to_str().unwrap(), "--results", r]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.starts_with("| Index | Scenario | Ours | Shortest distance | Local planner | Optimal |"), "{table}");
    for f in ["table.md", "table.csv", "table.json"] {
        assert!(results.join(f).exists(), "{f} not written");
    }

    // Move the first `ours:` ratio by 0.2 percentage point.
    let start = text.find("ours: ").unwrap() + "ours: ".len();
    let end = start + text[start..].find(',').unwrap();
    let value: f64 = text[start..end].parse().unwrap();
    let tampered_text = format!("{}{}{}", &text[..start], value + 0.2, &text[end..]);
    let tampered = dir.path().join("tampered.ron");
    std::fs::write(&tampered, tampered_text).unwrap();
    let out = reproduce(&["--check", "--expected", tampered.to_str().unwrap(), "--results", r]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a tampered expectation must fail the check");
    assert!(stderr.contains("ours % of optimal") && stderr.contains("± 0.1"), "{stderr}");

    let out = reproduce(&["--json", "--results", r]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows[0]["index"], 1);
    for m in ["ours", "shortest", "local", "optimal"] {
        assert!(rows[0]["energy_j"][m].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn the_field_table_is_written_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let table = std::fs::read_to_string(root.join("fixtures/expected/table.ron")).unwrap();
    let field = std::fs::read_to_string(root.join("fixtures/expected/field.ron")).unwrap();
    let (t, f) = (dir.path().join("table.ron"), dir.path().join("field.ron"));
    std::fs::write(&t, &table).unwrap();
    std::fs::write(&f, &field).unwrap();
    let results = dir.path().join("results");
    let r = results.to_str().unwrap();
    let args = |f: &Path| {
        vec![
            "--check".to_owned(),
            "--no-real-data".into(),
            "--expected".into(),
            t.to_str().unwrap().into(),
            "--field-expected".into(),
            f.to_str().unwrap().into(),
            "--results".into(),
            r.into(),
        ]
    };
    let run =
        |a: Vec<String>| Command::new(env!("CARGO_BIN_EXE_xtask")).arg("reproduce-table").args(a).output().unwrap();
    let out = run(args(&f));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| path 1 | ours |") && stdout.contains("| path 2 | shortest |"), "{stdout}");
    assert!(stdout.contains("| 1 | hill |") && stdout.contains("the flat optimum"), "{stdout}");
    for file in ["table.md", "table.csv", "table.json", "hill.png"] {
        assert!(results.join("slope").join(file).exists(), "slope/{file} not written");
    }
    for file in ["table.md", "table.csv", "table.json", "field-path-1.png", "field-path-2.png"] {
        assert!(results.join("field").join(file).exists(), "field/{file} not written");
    }
    // Move path 1's saving by 0.2 pp: the check must fail and name it.
    let start = field.find("saved_percent: ").unwrap() + "saved_percent: ".len();
    let end = start + field[start..].find(',').unwrap();
    let v: f64 = field[start..end].parse().unwrap();
    let tampered = dir.path().join("tampered.ron");
    std::fs::write(&tampered, format!("{}{}{}", &field[..start], v + 0.2, &field[end..])).unwrap();
    let out = run(args(&tampered));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a tampered field expectation must fail the check");
    assert!(stderr.contains("path 1: saved"), "{stderr}");
}

#[test]
fn a_misspelt_option_is_refused_before_any_work() {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask")).args(["reproduce-table", "--chek"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--chek") && stderr.contains("--check"), "{stderr}");
    // A flag's value is never read as a flag (the old parser's `has("--check")` was).
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce-table", "--no-real-data", "--expected", "--check"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
