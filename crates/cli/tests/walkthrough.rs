#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
#![allow(
    clippy::cast_possible_truncation,
    clippy::cast_precision_loss,
    reason = "test and benchmark sizes, indices and counts are small"
)]
//! The three commands of docs/field.md: a segmentation PNG, a DEM and a robot log become
//! measurements, an estimated energy map (PNG and grid) and a planned path (GeoJSON). Also a ROS
//! map as the class map.

use crate::common;

use common::{ok, terrawatt};

use std::path::{Path, PathBuf};
use std::process::Command;

fn field(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/field").join(rel).to_str().unwrap().to_owned()
}

#[test]
fn segmentation_dem_and_log_to_a_planned_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| -> PathBuf { dir.path().join(name) };
    let s = |p: &PathBuf| p.to_str().unwrap().to_owned();
    let (meas, est, mean, png, std_png, geojson) =
        (p("m.csv"), p("est.csv"), p("mean.csv"), p("mean.png"), p("std.png"), p("path.geojson"));
    let (seg, pal, dem, log, gp) = (
        field("segmentation.png"),
        field("palette.csv"),
        field("elevation.csv"),
        field("robot-log.csv"),
        field("gp.ron"),
    );
    // 1. The log to measurements, the climb removed with the robot's drivetrain efficiency.
    ok(&terrawatt(&[
        "measure",
        "--telemetry",
        &log,
        "--classes",
        &seg,
        "--palette",
        &pal,
        "--elevation",
        &dem,
        "--mass-kg",
        "25",
        "--drivetrain-efficiency",
        "0.6",
        "--cell-size",
        "0.5",
        "--out",
        &s(&meas),
    ]));
    let classes: Vec<Vec<u16>> = std::fs::read_to_string(field("classes.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let mut by_class: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut rdr = csv::Reader::from_path(&meas).unwrap();
    for r in rdr.records() {
        let r = r.unwrap();
        let (x, y, e): (usize, usize, f64) = (r[0].parse().unwrap(), r[1].parse().unwrap(), r[2].parse().unwrap());
        by_class[usize::from(classes[y][x])].push(e);
    }
    // The physics (field.ron's robot): dirt 25·g·0.11/0.6 = 44.9 J/m, grass 61.3 J/m. The
    // medians sit within 2% (noise; turns are the outliers the median ignores).
    for (c, want) in [(0, 25.0 * 9.80665 * 0.11 / 0.6), (1, 25.0 * 9.80665 * 0.15 / 0.6)] {
        let v = &mut by_class[c];
        assert!(v.len() > 50, "class {c}: {} measurements", v.len());
        v.sort_by(f64::total_cmp);
        let median = v[v.len() / 2];
        assert!((median - want).abs() < 0.02 * want, "class {c}: median {median} vs {want}");
    }
    // 2. The estimate: CSV, PNGs with a colour bar, and the grid `plan` reads (corn = inf).
    ok(&terrawatt(&[
        "estimate",
        "--classes",
        &seg,
        "--palette",
        &pal,
        "--measurements",
        &s(&meas),
        "--gp",
        &gp,
        "--cell-size",
        "0.5",
        "--impassable",
        "2",
        "--out",
        &s(&est),
        "--mean-grid",
        &s(&mean),
        "--png",
        &s(&png),
        "--std-png",
        &s(&std_png),
    ]));
    for f in [&png, &std_png] {
        assert!(image::open(f).unwrap().width() > 120, "{}", f.display());
    }
    let grid: Vec<Vec<f64>> = std::fs::read_to_string(&mean)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!((grid.len(), grid[0].len()), (80, 120));
    for (row, cls) in grid.iter().zip(&classes) {
        for (&v, &c) in row.iter().zip(cls) {
            assert_eq!(v.is_infinite(), c == 2, "corn and only corn is impassable");
        }
    }
    // 3. The plan on the estimate, with the slope, as GeoJSON in metres.
    let out = terrawatt(&[
        "plan",
        "--energy",
        &s(&mean),
        "--elevation",
        &dem,
        "--mass-kg",
        "25",
        "--cell-size",
        "0.5",
        "--from",
        "20,20",
        "--to",
        "86,68",
        "--geojson",
        &s(&geojson),
    ]);
    ok(&out);
    let plan: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = plan["cells"].as_array().unwrap();
    // It learned that dirt is cheaper: most of the path is on dirt, though the shortest path is
    // on grass (docs/field.md).
    let on_dirt =
        cells.iter().filter(|c| classes[c[1].as_u64().unwrap() as usize][c[0].as_u64().unwrap() as usize] == 0).count();
    assert!(on_dirt * 4 > cells.len() * 3, "{on_dirt} of {} cells on dirt", cells.len());
    common::validate_geojson(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
    let gj: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
    let coords = gj["features"][0]["geometry"]["coordinates"].as_array().unwrap();
    assert_eq!(coords.len(), cells.len());
    assert_eq!(coords[0], serde_json::json!([10.25, 10.25]));
}

#[test]
fn a_ros_map_is_a_class_map_with_its_resolution() {
    let dir = tempfile::tempdir().unwrap();
    // 3 × 2: free, occupied, unknown / free, free, free.
    let mut pgm = b"P5\n3 2\n255\n".to_vec();
    pgm.extend_from_slice(&[254, 0, 128, 254, 254, 254]);
    std::fs::write(dir.path().join("map.pgm"), pgm).unwrap();
    let yaml = dir.path().join("map.yaml");
    std::fs::write(&yaml, "image: map.pgm\nresolution: 0.25\norigin: [3.0, 4.0, 0.0]\n").unwrap();
    let meas = dir.path().join("m.csv");
    std::fs::write(&meas, "x,y,energy\n0,0,50\n").unwrap();
    let gp = dir.path().join("gp.ron");
    std::fs::write(
        &gp,
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 1.0))",
    )
    .unwrap();
    let out = dir.path().join("est.csv");
    let run = |cell: &str| {
        terrawatt(&[
            "estimate",
            "--classes",
            yaml.to_str().unwrap(),
            "--measurements",
            meas.to_str().unwrap(),
            "--gp",
            gp.to_str().unwrap(),
            "--cell-size",
            cell,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    ok(&run("0.25"));
    let text = std::fs::read_to_string(&out).unwrap();
    let classes: Vec<&str> = text.lines().skip(1).map(|l| l.split(',').nth(2).unwrap()).collect();
    assert_eq!(classes, ["0", "1", "2", "0", "0", "0"]);
    let bad = run("1.0");
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("resolution is 0.25") && err.contains("--cell-size 0.25"), "{err}");
}

#[test]
fn logs_and_paths_in_the_ros_world_frame() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_owned();
    // 4 × 2 free pixels of 0.5 m; the lower-left corner of the image is at world (10, 20).
    let mut pgm = b"P5\n4 2\n255\n".to_vec();
    pgm.extend_from_slice(&[254; 8]);
    std::fs::write(p("map.pgm"), pgm).unwrap();
    std::fs::write(p("map.yaml"), "image: map.pgm\nresolution: 0.5\norigin: [10.0, 20.0, 0.0]\n").unwrap();
    // Along the top row (map y = 0.25 m = world y 20 + 1 − 0.25), east from world x 10 to 12 at
    // 1 m/s and 30 W: 30 J/m in cells (0..4, 0).
    let mut log = String::from("t_s,x_m,y_m,voltage_v,current_a\n");
    for i in 0..=8 {
        log += &format!("{},{},20.75,10,3\n", f64::from(i) * 0.25, 10.0 + f64::from(i) * 0.25);
    }
    std::fs::write(p("log.csv"), log).unwrap();
    let args = |frame: bool| {
        let mut v: Vec<String> = ["measure", "--telemetry", &p("log.csv"), "--classes", &p("map.yaml")]
            .into_iter()
            .chain(["--cell-size", "0.5", "--out", &p("m.csv")])
            .map(str::to_owned)
            .collect();
        if frame {
            v.extend(["--ros-frame".to_owned(), p("map.yaml")]);
        }
        v
    };
    let run = |v: Vec<String>| Command::new(env!("CARGO_BIN_EXE_terrawatt")).args(v).output().unwrap();
    ok(&run(args(true)));
    let text = std::fs::read_to_string(p("m.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 4, "{text}");
    for (k, r) in rows.iter().enumerate() {
        assert_eq!((r[0], r[1]), (k as f64, 0.0));
        assert!((r[2] - 30.0).abs() < 1e-9, "{r:?}");
    }
    // Without --ros-frame the same log lies outside the 2 m × 1 m map: no measurement, only the
    // header (a valid, empty measurements file).
    ok(&run(args(false)));
    assert_eq!(std::fs::read_to_string(p("m.csv")).unwrap().lines().count(), 1);
    // plan --ros-frame writes the GeoJSON in world coordinates.
    std::fs::write(p("e.csv"), "1,1,1,1\n1,1,1,1\n").unwrap();
    let out = terrawatt(&[
        "plan",
        "--energy",
        &p("e.csv"),
        "--cell-size",
        "0.5",
        "--from",
        "0,0",
        "--to",
        "3,0",
        "--geojson",
        &p("path.geojson"),
        "--ros-frame",
        &p("map.yaml"),
    ]);
    ok(&out);
    common::validate_geojson(&std::fs::read_to_string(p("path.geojson")).unwrap()).unwrap();
    let gj: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p("path.geojson")).unwrap()).unwrap();
    let coords = &gj["features"][0]["geometry"]["coordinates"];
    assert_eq!(coords[0], serde_json::json!([10.25, 20.75]));
    assert_eq!(coords[3], serde_json::json!([11.75, 20.75]));
    // A ROS map of another shape is refused.
    std::fs::write(p("e3.csv"), "1,1,1\n1,1,1\n").unwrap();
    let bad = terrawatt(&[
        "plan",
        "--energy",
        &p("e3.csv"),
        "--cell-size",
        "0.5",
        "--from",
        "0,0",
        "--to",
        "2,0",
        "--geojson",
        &p("p2.geojson"),
        "--ros-frame",
        &p("map.yaml"),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("4×2 pixels but the map is 3×2"));
    assert!(!dir.path().join("p2.geojson").exists(), "no partial output");
}
