//! `terrawatt study` and `study-merge` run as programs.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use std::process::Command;

fn terrawatt(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_terrawatt")).args(args).output().expect("the binary runs")
}

#[test]
fn shards_merge_into_the_single_run_and_bad_arguments_fail() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let base = ["study", "--preset", "uninformative", "--seeds", "3..9", "--size", "16"];
    let whole = terrawatt(&[&base[..], &["--out", &d("whole")]].concat());
    assert!(whole.status.success(), "{}", String::from_utf8_lossy(&whole.stderr));
    let csv = std::fs::read_to_string(dir.path().join("whole/episodes.csv")).unwrap();
    assert!(csv.starts_with("preset,family,seed,size,method,energy_j,optimal_j,ratio,"), "{csv}");
    let per_env = 4 + experiments::study::EXTENDED.len();
    assert_eq!(csv.lines().count(), 1 + 6 * per_env, "4 methods and the variants of ours per environment");
    for k in ["1/2", "2/2"] {
        let out = terrawatt(&[&base[..], &["--shard", k, "--out", &d(&format!("s{}", &k[..1]))]].concat());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let merged = terrawatt(&["study-merge", "--out", &d("merged"), &d("s1"), &d("s2")]);
    assert!(merged.status.success(), "{}", String::from_utf8_lossy(&merged.stderr));
    for f in ["episodes.csv", "summary.md"] {
        assert_eq!(
            std::fs::read_to_string(dir.path().join("whole").join(f)).unwrap(),
            std::fs::read_to_string(dir.path().join("merged").join(f)).unwrap(),
            "{f} differs between the single run and the merged shards"
        );
    }
    let overlap = terrawatt(&["study-merge", "--out", &d("bad"), &d("s1"), &d("s1")]);
    assert!(!overlap.status.success());
    assert!(String::from_utf8_lossy(&overlap.stderr).contains("given twice"));
    // A missing shard is refused, not merged into a summary of the whole seed range.
    let missing = terrawatt(&["study-merge", "--out", &d("bad"), &d("s1")]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("shards 2/2 of the study are missing"));
    // Shards of another study are refused.
    let other = terrawatt(&[
        "study",
        "--preset",
        "uninformative",
        "--seeds",
        "3..9",
        "--size",
        "20",
        "--shard",
        "2/2",
        "--out",
        &d("o2"),
    ]);
    assert!(other.status.success());
    let mixed = terrawatt(&["study-merge", "--out", &d("bad"), &d("s1"), &d("o2")]);
    assert_eq!(mixed.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&mixed.stderr).contains("not shards of one study"));
    assert!(!dir.path().join("bad").exists(), "a refused merge writes nothing");
    for (args, needle) in [
        (vec!["study", "--preset", "nope", "--seeds", "0..2", "--out", "x"], "presets: informative"),
        (vec!["study", "--preset", "informative", "--seeds", "5..2", "--out", "x"], "empty"),
        (vec!["study", "--preset", "informative", "--seeds", "0..2", "--shard", "3/2", "--out", "x"], "1 <= K <= N"),
    ] {
        let out = terrawatt(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(needle),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
