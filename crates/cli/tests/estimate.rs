//! `terrawatt estimate` run as a program on files.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::path::Path;

use common::{terrawatt, write};

const GP: &str = "(kernel: PerClass, noise_std: 2.0,
    default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 0.0),
    classes: { 1: (mean: 60.0, signal_std: 4.0, length_scale_m: 2.0, offset_std: 0.0) })";

/// Parses OUT.csv into rows of (x, y, class, mean, variance).
fn rows(path: &Path) -> Vec<(usize, usize, u16, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,class,mean,variance"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn one_measurement_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = write(d, "c.csv", "0,0,1\n0,1,1\n");
    let meas = write(d, "m.csv", "x,y,energy\n0,0,50\n");
    let gp = write(d, "gp.ron", GP);
    let out = d.join("out.csv");
    let o = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--cell-size",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = rows(&out);
    assert_eq!(r.len(), 6);
    assert_eq!((r[5].0, r[5].1, r[5].2), (2, 1, 1), "row-major order with classes");
    // At the measured cell: k0 = 25, σ² = 4: mean = 40 + 25/29·10, var = 25 − 625/29.
    let (k0, s2) = (25.0, 4.0);
    assert!((r[0].3 - (40.0 + k0 / (k0 + s2) * 10.0)).abs() < 1e-9, "{:?}", r[0]);
    assert!((r[0].4 - (k0 - k0 * k0 / (k0 + s2))).abs() < 1e-9, "{:?}", r[0]);
    // (1, 0) is 2 m away (cell size 2): k = 25·exp(−4/18).
    let k = 25.0 * (-4.0f64 / 18.0).exp();
    assert!((r[1].3 - (40.0 + k / (k0 + s2) * 10.0)).abs() < 1e-9, "{:?}", r[1]);
    assert!((r[1].4 - (k0 - k * k / (k0 + s2))).abs() < 1e-9, "{:?}", r[1]);
    // Class 1 has no data: its prior.
    assert!((r[2].3 - 60.0).abs() < 1e-12 && (r[2].4 - 16.0).abs() < 1e-12, "{:?}", r[2]);

    // The same run with the mean and std rendered as PNG.
    let (mean_png, std_png) = (d.join("mean.png"), d.join("std.png"));
    let o = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--cell-size",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--png",
        mean_png.to_str().unwrap(),
        "--std-png",
        std_png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for p in [mean_png, std_png] {
        let img = image::open(&p).unwrap();
        assert!(img.width() > 100 && img.height() > 50, "{}", p.display());
    }
}

#[test]
fn reads_a_png_class_mask_through_a_palette() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = d.join("c.png");
    image::RgbImage::from_raw(2, 1, vec![0, 128, 0, 150, 100, 50]).unwrap().save(&png).unwrap();
    let palette = write(d, "p.csv", "class,name,r,g,b\n0,grass,0,128,0\n1,dirt,150,100,50\n");
    let meas = write(d, "m.csv", "x,y,energy\n1,0,70\n1,0,72\n");
    let gp = write(d, "gp.ron", GP);
    let out = d.join("out.csv");
    let o = terrawatt(&[
        "estimate",
        "--classes",
        png.to_str().unwrap(),
        "--palette",
        &palette,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = rows(&out);
    assert_eq!((r[0].2, r[1].2), (0, 1));
    assert!(r[1].3 > 60.0 && r[1].3 < 71.0, "{:?}", r[1]);
    assert!((r[0].3 - 40.0).abs() < 1e-12);
}

#[test]
fn bad_inputs_are_rejected_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = write(d, "c.csv", "0,0,1\n0,1,1\n");
    let meas = write(d, "m.csv", "x,y,energy\n0,0,50\n");
    let gp = write(d, "gp.ron", GP);
    let bad_ron = write(d, "bad.ron", "(kernel: PerClass,\n noise_std: 2.0\n default: (mean: 1.0))");
    let zero_ls = write(d, "zero.ron", GP.replace("length_scale_m: 3.0", "length_scale_m: 0.0"));
    let zero_noise = write(d, "noise.ron", GP.replace("noise_std: 2.0", "noise_std: 0.0"));
    let matern = write(d, "matern.ron", GP.replace("PerClass", "Matern52"));
    let outside = write(d, "outside.csv", "x,y,energy\n0,0,50\n3,0,50\n");
    let nan = write(d, "nan.csv", "x,y,energy\n0,0,nan\n");
    let header = write(d, "header.csv", "col,row,energy\n0,0,50\n");
    let ragged = write(d, "ragged.csv", "0,0,1\n0,1\n");
    let rgb = d.join("rgb.png");
    image::RgbImage::from_raw(1, 1, vec![1, 2, 3]).unwrap().save(&rgb).unwrap();
    let rgb = rgb.to_string_lossy().into_owned();
    let out = d.join("never.csv");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--classes", &classes, "--measurements", &meas, "--gp", &bad_ron], "3:"),
        (vec!["--classes", &classes, "--measurements", &meas, "--gp", &zero_ls], "length_scale_m"),
        (vec!["--classes", &classes, "--measurements", &meas, "--gp", &zero_noise], "noise_std"),
        (vec!["--classes", &classes, "--measurements", &meas, "--gp", &matern], "Matern52"),
        (vec!["--classes", &classes, "--measurements", &outside, "--gp", &gp], "line 3: x = 3 is outside the map"),
        (vec!["--classes", &classes, "--measurements", &nan, "--gp", &gp], "line 2: energy = nan is out of range"),
        (vec!["--classes", &classes, "--measurements", &header, "--gp", &gp], "`x` is missing"),
        (vec!["--classes", &ragged, "--measurements", &meas, "--gp", &gp], "ragged.csv line 2"),
        (vec!["--classes", &rgb, "--measurements", &meas, "--gp", &gp], "palette"),
        (vec!["--classes", &classes, "--measurements", &meas, "--gp", &gp, "--cell-size", "0"], "--cell-size"),
    ];
    for (args, needle) in cases {
        let mut full = vec!["estimate"];
        full.extend(args.iter().copied());
        full.extend(["--out", o]);
        let r = terrawatt(&full);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{full:?}: {stderr}");
        assert!(stderr.contains(needle), "{full:?}: stderr lacks {needle:?}:\n{stderr}");
        assert!(!out.exists(), "{full:?} left an output file");
    }
}

#[test]
fn a_planned_paths_energy_with_its_uncertainty_and_budget() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |n: &str| d.join(n).to_string_lossy().into_owned();
    let classes = write(d, "c.csv", "0,0,0,1,1\n0,0,1,1,1\n0,1,1,1,1\n");
    let meas = write(d, "m.csv", "x,y,energy\n0,0,41\n1,1,39\n4,2,62\n3,0,60\n");
    let gp = write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 45.0, signal_std: 6.0, length_scale_m: 3.0, offset_std: 3.0))",
    );
    let (est, grid, path) = (p("est.csv"), p("mean.csv"), p("path.csv"));
    let out = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &est,
        "--mean-grid",
        &grid,
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan = terrawatt(&["plan", "--energy", &grid, "--from", "0,0", "--to", "4,2", "--out", &path]);
    assert!(plan.status.success(), "{}", String::from_utf8_lossy(&plan.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    let (est2, b) = (p("est2.csv"), plan["cost_j"].as_f64().unwrap());
    let out = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &est2,
        "--path-energy",
        &path,
        "--budget-j",
        &b.to_string(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The mean is the planner's cost on the mean grid; at that budget the odds are even.
    let mean = v["energy_mean_j"].as_f64().unwrap();
    assert!((mean - b).abs() < 1e-6 * b, "{v} vs plan {b}");
    assert!((v["p_within_budget"].as_f64().unwrap() - 0.5).abs() < 1e-6, "{v}");
    let sd = v["energy_std_j"].as_f64().unwrap();
    assert!(sd > 0.0 && sd < mean, "{v}");
    let i90 = v["interval_90_j"].as_array().unwrap();
    assert!((i90[1].as_f64().unwrap() - (mean + 1.644_853_626_951_472 * sd)).abs() < 1e-6 * mean, "{v}");
    // A path with a jump, or through an impassable class, is refused.
    let jump = write(d, "jump.csv", "x,y\n0,0\n2,2\n");
    let out = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &p("e3.csv"),
        "--path-energy",
        &jump,
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("does not neighbour"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &p("e3.csv"),
        "--path-energy",
        &path,
        "--impassable",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("impassable class 1"));
    assert!(!d.join("e3.csv").exists());
}

#[test]
fn budget_picks_the_cheapest_path_that_fits_with_the_confidence_asked() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |n: &str| d.join(n).to_string_lossy().into_owned();
    // A measured corridor of class 0 on top, an unmeasured, cheaper-looking but uncertain class 1.
    let classes = write(d, "c.csv", format!("{}\n{}", ["0"; 12].join(","), vec![["1"; 12].join(","); 4].join("\n")));
    let meas: String = std::iter::once("x,y,energy".to_owned())
        .chain((0..12).map(|x| format!("{x},0,50")))
        .collect::<Vec<_>>()
        .join("\n");
    let meas = write(d, "m.csv", &meas);
    let gp = write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 50.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 5.0), classes: {1: (mean: 40.0, signal_std: 30.0, length_scale_m: 3.0, offset_std: 30.0)})",
    );
    let run = |budget: &str, extra: &[&str]| {
        let mut args = vec![
            "budget",
            "--classes",
            &classes,
            "--measurements",
            &meas,
            "--gp",
            &gp,
            "--from",
            "0,1",
            "--to",
            "11,1",
            "--budget-j",
            budget,
        ];
        args.extend_from_slice(extra);
        let out = terrawatt(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let easy = run("100000", &[]);
    assert_eq!(easy["feasible"], true);
    assert_eq!(easy["chosen"]["lambda"], 0.0);
    let cands = easy["candidates"].as_array().unwrap();
    let certain = cands
        .iter()
        .min_by(|a, b| a["energy_std_j"].as_f64().unwrap().total_cmp(&b["energy_std_j"].as_f64().unwrap()))
        .unwrap();
    let budget = certain["energy_mean_j"].as_f64().unwrap() + 2.0 * certain["energy_std_j"].as_f64().unwrap();
    let path = p("chosen.csv");
    let tight = run(&budget.to_string(), &["--out", &path]);
    assert_eq!(tight["feasible"], true, "{tight}");
    assert!(tight["chosen"]["lambda"].as_f64().unwrap() > 0.0, "{tight}");
    assert!(tight["chosen"]["p_within_budget"].as_f64().unwrap() >= 0.95);
    let rows = std::fs::read_to_string(&path).unwrap();
    assert_eq!(rows.lines().count(), 1 + tight["cells"].as_array().unwrap().len());
    let impossible = run("10", &[]);
    assert_eq!(impossible["feasible"], false);
    assert!(impossible["chosen"].is_null() && !impossible["candidates"].as_array().unwrap().is_empty());
    let back = run("100000", &["--return-to-start"]);
    let cells = back["cells"].as_array().unwrap();
    assert_eq!(cells.first(), cells.last());
    let out = terrawatt(&[
        "budget",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--from",
        "0,1",
        "--to",
        "11,1",
        "--budget-j",
        "100",
        "--confidence",
        "1.5",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("confidence level must be in (0, 1)"));
}

/// `--nav2 DIR`: a map_server map in raw mode whose values are the quantised mean, impassable
/// classes lethal, read back by terrawatt's map_server reader (Nav2's raw-mode rules); the
/// origin of a ROS class map carries over; a bad range is refused and writes nothing.
#[test]
fn nav2_map_is_the_quantised_mean_and_reads_back_in_raw_mode() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = write(d, "c.csv", "0,0,1,1,2\n0,0,1,1,2\n0,1,1,0,2\n");
    let meas = write(d, "m.csv", "x,y,energy\n0,0,30\n3,0,80\n1,2,75\n");
    let gp = write(d, "gp.ron", GP);
    let (out, grid, nav2) = (d.join("out.csv"), d.join("mean.csv"), d.join("nav2"));
    let args = |extra: &[&str]| {
        let mut a = vec![
            "estimate",
            "--classes",
            &classes,
            "--measurements",
            &meas,
            "--gp",
            &gp,
            "--cell-size",
            "0.5",
            "--impassable",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--mean-grid",
            grid.to_str().unwrap(),
            "--nav2",
            nav2.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| std::process::Command::new(common::bin()).args(a).output().unwrap();
    let o = run(args(&[]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mean = terrawatt_energy::EnergyGrid::read_csv(&grid).unwrap();
    let map = terrawatt_terrain::read_ros_map(&nav2.join("energy.yaml")).unwrap();
    assert_eq!(map.mode, terrawatt_terrain::RosMapMode::Raw);
    assert_eq!((map.resolution_m.to_bits(), map.origin), (0.5f64.to_bits(), (0.0, 0.0, 0.0)));
    let scale = terrawatt_energy::occupancy::OccupancyScale::spanning(mean.grid()).unwrap();
    let text = std::fs::read_to_string(nav2.join("energy_scale.yaml")).unwrap();
    assert!(text.contains(&format!("lo_j_per_m: {:?}", scale.lo_j_per_m)), "{text}");
    assert!(text.contains(&format!("hi_j_per_m: {:?}", scale.hi_j_per_m)), "{text}");
    let (mut seen_lo, mut seen_hi) = (false, false);
    for (cell, &e) in mean.grid().iter_cells() {
        let v = map.classes[cell].0;
        if e.is_infinite() {
            assert_eq!(v, 100, "{cell}: impassable is lethal");
            continue;
        }
        assert_eq!(v, u16::from(scale.value(e).unwrap()), "{cell}");
        assert!(
            (scale.energy_j_per_m(u8::try_from(v).unwrap()) - e).abs()
                <= (scale.hi_j_per_m - scale.lo_j_per_m) / 198.0 + 1e-9
        );
        seen_lo |= v == 0;
        seen_hi |= v == 99;
    }
    assert!(seen_lo && seen_hi, "the default range spans the map's means");
    // A given range; values clamp to it.
    let o = run(args(&["--nav2-range", "0,1000"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let map = terrawatt_terrain::read_ros_map(&nav2.join("energy.yaml")).unwrap();
    let c = terrawatt_terrain::Cell::new(0, 0);
    assert_eq!(
        map.classes[c].0,
        u16::from(
            terrawatt_energy::occupancy::OccupancyScale::new(0.0, 1000.0).unwrap().value(mean.grid()[c]).unwrap()
        )
    );
    // A ROS class map's origin carries over to the energy map.
    let pgm = d.join("classes.pgm");
    image::GrayImage::from_raw(4, 2, vec![0, 0, 254, 254, 0, 100, 100, 0]).unwrap().save(&pgm).unwrap();
    let yaml = write(
        d,
        "classes.yaml",
        "image: classes.pgm\nmode: raw\nresolution: 0.5\norigin: [12.5, -3.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
    );
    let ros_meas = write(d, "rm.csv", "x,y,energy\n0,0,30\n1,1,70\n");
    let ros_nav2 = d.join("ros-nav2");
    let o = terrawatt(&[
        "estimate",
        "--classes",
        &yaml,
        "--measurements",
        &ros_meas,
        "--gp",
        &gp,
        "--cell-size",
        "0.5",
        "--impassable",
        "255",
        "--out",
        d.join("ros.csv").to_str().unwrap(),
        "--nav2",
        ros_nav2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = terrawatt_terrain::read_ros_map(&ros_nav2.join("energy.yaml")).unwrap();
    assert_eq!(m.origin, (12.5, -3.0, 0.0));
    assert_eq!(m.classes[terrawatt_terrain::Cell::new(2, 0)].0, 100, "unknown (255) was --impassable: lethal");
    // Bad ranges are refused and nothing is written.
    let fresh = d.join("never");
    for range in ["5,4", "nan,4"] {
        let mut a = args(&["--nav2-range", range]);
        let k = a.iter().position(|x| x == "--nav2").unwrap();
        a[k + 1] = fresh.to_string_lossy().into_owned();
        let o = run(a);
        assert_eq!(o.status.code(), Some(1), "{range}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--nav2-range"), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!fresh.exists(), "a refused run writes nothing");
    }
}
