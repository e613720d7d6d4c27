//! `terrawatt study` and `study-merge` run as programs.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::process::Command;

use common::terrawatt;

#[test]
fn shards_merge_into_the_single_run_and_bad_arguments_fail() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let base = ["study", "--preset", "uninformative", "--seeds", "3..9", "--size", "16"];
    let whole = terrawatt(&[&base[..], &["--out", &d("whole")]].concat());
    assert!(whole.status.success(), "{}", String::from_utf8_lossy(&whole.stderr));
    let csv = std::fs::read_to_string(dir.path().join("whole/episodes.csv")).unwrap();
    assert!(csv.starts_with("preset,family,seed,size,method,energy_j,optimal_j,ratio,"), "{csv}");
    let per_env = 4 + terrawatt_studies::study::preset("informative").unwrap().variants.len();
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
    // An unknown preset is a bad value (exit 1); a malformed seed range or shard is a usage
    // error that clap reports naming the option (exit 2), before any work.
    for (args, code, needle) in [
        (vec!["study", "--preset", "nope", "--seeds", "0..2", "--out", "x"], 1, "presets: informative"),
        (
            vec!["study", "--preset", "informative", "--seeds", "5..2", "--out", "x"],
            2,
            "'--seeds <A..B>': the seed range 5..2 is empty",
        ),
        (vec!["study", "--preset", "informative", "--seeds", "0..2", "--shard", "3/2", "--out", "x"], 2, "1 <= K <= N"),
        (vec!["study", "--preset", "informative", "--seeds", "0-2", "--out", "x"], 2, "expected A..B"),
    ] {
        let out = terrawatt(&args);
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(needle),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// Runs `terrawatt` with the environment of Slurm array task `id` of `min..=max`.
fn in_slurm_task(args: &[&str], id: u64, (min, max): (u64, u64)) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(args)
        .env("SLURM_ARRAY_TASK_ID", id.to_string())
        .env("SLURM_ARRAY_TASK_MIN", min.to_string())
        .env("SLURM_ARRAY_TASK_MAX", max.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", (max - min + 1).to_string())
        .output()
        .expect("the binary runs")
}

#[test]
fn slurm_array_tasks_take_their_shard_resume_and_merge_into_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    let base = ["study", "--preset", "informative", "--seeds", "0..7", "--size", "16"];
    let whole = terrawatt(&[&base[..], &["--out", &d("whole")]].concat());
    assert!(whole.status.success(), "{}", String::from_utf8_lossy(&whole.stderr));
    // An array --array=0-2: each task writes OUT/shard-K-of-3.
    let array_dir = d("array");
    let array = [&base[..], &["--out", &array_dir, "--resume"]].concat();
    for id in 0..3 {
        let out = in_slurm_task(&array, id, (0, 2));
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("shard {}/3", id + 1)), "{err}");
    }
    let shards: Vec<String> = (1..=3).map(|k| d(&format!("array/shard-{k}-of-3"))).collect();
    let merged_dir = d("merged");
    let mut merge = vec!["study-merge", "--out", &merged_dir];
    merge.extend(shards.iter().map(String::as_str));
    let merged = terrawatt(&merge);
    assert!(merged.status.success(), "{}", String::from_utf8_lossy(&merged.stderr));
    for f in ["episodes.csv", "summary.md"] {
        assert_eq!(
            std::fs::read(dir.path().join("whole").join(f)).unwrap(),
            std::fs::read(dir.path().join("merged").join(f)).unwrap(),
            "{f}: the array's merge differs from the single run"
        );
    }
    // A requeued task whose outputs verify is skipped; one whose outputs were damaged reruns.
    let again = in_slurm_task(&array, 1, (0, 2));
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("skipped (--resume)"));
    let summary = dir.path().join("array/shard-2-of-3/summary.md");
    std::fs::write(&summary, "damaged\n").unwrap();
    let rerun = in_slurm_task(&array, 1, (0, 2));
    assert!(rerun.status.success());
    assert!(!String::from_utf8_lossy(&rerun.stderr).contains("skipped"), "a damaged shard must run again");
    assert_ne!(std::fs::read_to_string(&summary).unwrap(), "damaged\n");
    // Without --resume a finished run is recomputed; another seed range is not "finished".
    let other =
        in_slurm_task(&[&base[..4], &["0..8", "--size", "16", "--out", &array_dir, "--resume"]].concat(), 1, (0, 2));
    assert!(other.status.success());
    assert!(!String::from_utf8_lossy(&other.stderr).contains("skipped"));
    // An array with a step does not cover the shards.
    let stepped = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(&array)
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "4")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert_eq!(stepped.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&stepped.stderr).contains("step or gaps"));
}

#[test]
fn sbatch_prints_an_array_and_a_merge_that_depends_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("it's here");
    let out = out_dir.to_string_lossy().into_owned();
    let base = ["study", "--preset", "informative", "--seeds", "0..40", "--out", &out];
    let printed = terrawatt(&[&base[..], &["--sbatch", "8", "--sbatch-arg=--time=01:00:00"]].concat());
    assert!(printed.status.success(), "{}", String::from_utf8_lossy(&printed.stderr));
    let script = String::from_utf8(printed.stdout).unwrap();
    assert!(script.starts_with("#!/bin/sh\n"), "{script}");
    assert!(script.contains("--array=1-8 ") && script.contains("--time=01:00:00"), "{script}");
    assert!(script.contains("--dependency=afterok:") && script.contains("study-merge"), "{script}");
    assert!(script.contains("--resume") && script.contains("shard-8-of-8"), "{script}");
    // The output path with a quote and a space survives the shell's quoting.
    assert!(script.contains(r"it'\''s here"), "{script}");
    assert!(!out_dir.exists(), "--sbatch runs nothing and writes nothing");
    let check = Command::new("sh").args(["-n", "-c", &script]).output().unwrap();
    assert!(check.status.success(), "sh -n: {}", String::from_utf8_lossy(&check.stderr));
    for (extra, needle) in [
        (&["--sbatch", "0"][..], "at least one task"),
        (&["--sbatch", "41"][..], "more tasks than the 40 seeds"),
        (&["--sbatch", "2", "--shard", "1/2"][..], "leave out --shard"),
    ] {
        let bad = terrawatt(&[&base[..], extra].concat());
        assert_eq!(bad.status.code(), Some(1), "{extra:?}");
        assert!(
            String::from_utf8_lossy(&bad.stderr).contains(needle),
            "{extra:?}: {}",
            String::from_utf8_lossy(&bad.stderr)
        );
    }
}
