//! The robustness suite's command half (docs/robustness.md): `plan`, `estimate`, `measure` and
//! `simulate` run on seeded random mutations of valid input files, each under a 1 GB address
//! space limit and a 20 s time limit. Every run must exit 0 or 1 (never a panic's 101, a
//! signal or the time limit), print one paragraph on failure, and leave no partial output: on
//! exit 1 no output file and no temporary exists; on exit 0 every requested output exists.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::path::Path;
use std::time::Duration;

use crate::mutation;

use proptest::prelude::*;
use proptest::test_runner::TestRunner;

/// Runs `cases` mutations: `setup(dir, mutated bytes)` writes the inputs and returns the
/// arguments and the output files the command was asked for.
fn fuzz_command(name: &str, cases: u32, base: &[u8], setup: impl Fn(&Path, &[u8]) -> (Vec<String>, Vec<String>)) {
    let mut runner = TestRunner::new(mutation::config(cases, 0x00c1_1f22));
    let result = runner.run(&mutation::mutations(3), |ops| {
        let dir = tempfile::tempdir().unwrap();
        let bytes = mutation::mutate(base, &ops);
        let (args, outputs) = setup(dir.path(), &bytes);
        let before = common::listing(dir.path());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (out, killed) = common::terrawatt_limited(&argv, 1000, Duration::from_secs(20));
        let err = common::stderr(&out);
        prop_assert!(!killed, "{name}: ran past 20 s: {argv:?}");
        match out.status.code() {
            Some(0) => {
                for o in &outputs {
                    prop_assert!(Path::new(o).exists(), "{name}: exit 0 without {o}");
                }
            }
            Some(1) => {
                common::assert_one_paragraph(&err, &argv);
                prop_assert_eq!(common::listing(dir.path()), before, "{}: a failed run left files: {}", name, err);
            }
            other => prop_assert!(false, "{name}: exit {other:?} for {argv:?}: {err}"),
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

#[test]
fn plan_on_mutated_energy_grids() {
    let base = std::fs::read(common::fixture("plan/energy.csv")).unwrap();
    fuzz_command("plan", 100, &base, |d, bytes| {
        let e = common::write(d, "e.csv", bytes);
        let (out, gj) = (s(&d.join("p.csv")), s(&d.join("p.geojson")));
        let args = ["plan", "--energy", &e, "--from", "0,14", "--to", "19,0", "--out", &out, "--geojson", &gj];
        (args.iter().map(|a| (*a).to_owned()).collect(), vec![out, gj])
    });
}

#[test]
fn estimate_on_mutated_classes_measurements_and_configs() {
    let classes = b"0,0,1,1\n0,1,1,2\n0,0,2,2\n";
    let meas = b"x,y,energy\n0,0,40\n1,0,41.5\n3,2,70\n2,1,55\n";
    let gp = b"(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0), classes: {2: (mean: 60.0, signal_std: 5.0, length_scale_m: 3.0)})";
    let run = |d: &Path, c: &[u8], m: &[u8], g: &[u8]| {
        let (c, m, g) = (common::write(d, "c.csv", c), common::write(d, "m.csv", m), common::write(d, "gp.ron", g));
        let (out, png, grid) = (s(&d.join("out.csv")), s(&d.join("mean.png")), s(&d.join("mean.csv")));
        let args = [
            "estimate",
            "--classes",
            &c,
            "--measurements",
            &m,
            "--gp",
            &g,
            "--out",
            &out,
            "--png",
            &png,
            "--mean-grid",
            &grid,
            "--impassable",
            "2",
        ];
        (args.iter().map(|a| (*a).to_owned()).collect(), vec![out, png, grid])
    };
    fuzz_command("estimate classes", 40, classes, |d, b| run(d, b, meas, gp));
    fuzz_command("estimate measurements", 40, meas, |d, b| run(d, classes, b, gp));
    fuzz_command("estimate gp", 40, gp, |d, b| run(d, classes, meas, b));
}

#[test]
fn measure_on_mutated_logs() {
    let base = b"t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,2\n0.5,1.0,0.6,24.1,2.1\n1.0,1.7,0.9,23.9,1.9\n1.5,2.6,1.4,24,2\n";
    fuzz_command("measure", 100, base, |d, bytes| {
        let log = common::write(d, "log.csv", bytes);
        let classes = common::write(d, "c.csv", "0,0,1\n0,1,1\n");
        let out = s(&d.join("m.csv"));
        let args = ["measure", "--telemetry", &log, "--classes", &classes, "--out", &out];
        (args.iter().map(|a| (*a).to_owned()).collect(), vec![out])
    });
}

#[test]
fn simulate_on_mutated_scenarios() {
    let base = br#"(
    name: "tiny",
    cell_size_m: 1.0,
    classes: "classes.csv",
    truth_energy: "energy.csv",
    start: (0, 0),
    goal: (3, 2),
    gp: (kernel: PerClass, noise_std: 1.0, default: (mean: 30.0, signal_std: 10.0, length_scale_m: 5.0)),
    replan_every: 2,
    measurement_noise_std: 0.5,
    seed: 1,
)"#;
    fuzz_command("simulate", 60, base, |d, bytes| {
        common::write(d, "classes.csv", "0,0,0,1\n0,1,1,1\n0,0,1,1\n");
        common::write(d, "energy.csv", "40,40,40,60\n40,60,60,60\n40,40,60,60\n");
        let sc = common::write(d, "s.ron", bytes);
        (["simulate", "--scenario", &sc].iter().map(|a| (*a).to_owned()).collect(), vec![])
    });
}

/// `measure --bag` on mutated bags: `fixtures/ros/run.mcap` (written by `scripts/write_bag.py`
/// with the official mcap-ros2-support writer: zstd chunks, BatteryState and Odometry) with bytes
/// flipped, inserted, deleted, truncated. Every run ends with measurements or one clear error,
/// within the memory and time limits (a mutated length must not allocate without bound).
#[test]
fn measure_on_mutated_bags() {
    let base = std::fs::read(common::fixture("ros/run.mcap")).unwrap();
    let row = "0,".repeat(19) + "0\n";
    fuzz_command("measure --bag", 100, &base, |d, bytes| {
        let bag = common::write(d, "run.mcap", bytes);
        let classes = common::write(d, "c.csv", row.repeat(10));
        let map = common::raw_ros_map(d, "map", 20, vec![0; 200], 1.0, [3.0, -2.0, 0.0]);
        let out = s(&d.join("m.csv"));
        let args = [
            "measure",
            "--bag",
            &bag,
            "--power-topic",
            "/battery",
            "--pose-topic",
            "/odom",
            "--classes",
            &classes,
            "--ros-frame",
            &map,
            "--out",
            &out,
        ];
        (args.iter().map(|a| (*a).to_owned()).collect(), vec![out])
    });
}
