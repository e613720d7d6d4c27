//! Regression tests of the robustness issue: each case was silently wrong, panicked, hung or
//! left outputs behind before. Every command must exit 0, or 1 with one paragraph, and leave
//! no output of a failed run.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{assert_clean_failure, listing, path, terrawatt, terrawatt_limited, validate_geojson, write};

/// A float32 GeoTIFF with a GDAL_NODATA tag and a pixel scale.
fn dem_with_nodata(p: &Path, w: u32, h: u32, data: &[f32], nodata: &str, scale: f64) {
    use tiff::encoder::{TiffEncoder, colortype};
    use tiff::tags::Tag;
    let mut enc = TiffEncoder::new(std::fs::File::create(p).unwrap()).unwrap();
    let mut img = enc.new_image::<colortype::Gray32Float>(w, h).unwrap();
    img.encoder().write_tag(Tag::ModelPixelScaleTag, &[scale, scale, 0.0][..]).unwrap();
    img.encoder().write_tag(Tag::GdalNodata, nodata).unwrap();
    img.write_data(data).unwrap();
}

#[test]
fn nodata_cells_of_a_dem_are_impassable_in_plan_and_refused_by_measure() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 3 × 2; the middle of the top row is nodata. The straight way (0,0)→(2,0) would cross it.
    let e = write(d, "e.csv", "10,10,10\n10,10,10\n");
    let dem = d.join("dem.tif");
    dem_with_nodata(&dem, 3, 2, &[0.0, -9999.0, 0.0, 0.0, 0.0, 0.0], "-9999", 1.0);
    let args = [
        "plan",
        "--energy",
        &e,
        "--from",
        "0,0",
        "--to",
        "2,0",
        "--elevation",
        dem.to_str().unwrap(),
        "--mass-kg",
        "10",
    ];
    let out = terrawatt(&args);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells: Vec<(u64, u64)> =
        v["cells"].as_array().unwrap().iter().map(|c| (c[0].as_u64().unwrap(), c[1].as_u64().unwrap())).collect();
    // Around the nodata cell through the bottom row (no corner is cut past it).
    assert_eq!(cells, [(0, 0), (0, 1), (1, 1), (2, 1), (2, 0)], "the path goes around the nodata cell");
    // Four moves of 10 J/m · 1 m, flat: no 2.98e6 J from a −9999 m "height".
    assert!((v["cost_j"].as_f64().unwrap() - 40.0).abs() < 1e-9, "{v}");
    assert!(common::stderr(&out).contains("1 cells of --elevation") && common::stderr(&out).contains("impassable"));
    // measure needs a height everywhere.
    let classes = write(d, "c.csv", "0,0,0\n0,0,0\n");
    let log = write(d, "log.csv", "t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,1\n1,2.5,0.5,24,1\n");
    let out_csv = path(d, "m.csv");
    let args = [
        "measure",
        "--telemetry",
        &log,
        "--classes",
        &classes,
        "--elevation",
        dem.to_str().unwrap(),
        "--mass-kg",
        "10",
        "--out",
        &out_csv,
    ];
    assert_clean_failure(&terrawatt(&args), "1 nodata pixels (value -9999), the first at pixel (1, 0)", &args);
    assert!(!Path::new(&out_csv).exists());
}

#[test]
fn an_output_is_never_an_input_a_link_or_a_device() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = write(d, "e.csv", "1,2\n3,4\n");
    let before = std::fs::read(&e).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--out".into(), e.clone()], "is the input file"),
        (vec!["--out".into(), format!("{}/./e.csv", d.display())], "is the input file"),
        (vec!["--out".into(), "/dev/null".into()], "not a regular file"),
        (vec!["--out".into(), path(d, "nodir/p.csv")], "does not exist"),
        (vec!["--out".into(), d.to_string_lossy().into_owned()], "is a directory"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["plan", "--energy", &e, "--from", "0,0", "--to", "1,1"];
        args.extend(extra.iter().map(String::as_str));
        assert_clean_failure(&terrawatt(&args), needle, &args);
    }
    #[cfg(unix)]
    {
        let link = d.join("link.csv");
        std::os::unix::fs::symlink(&e, &link).unwrap();
        let args = ["plan", "--energy", &e, "--from", "0,0", "--to", "1,1", "--out", link.to_str().unwrap()];
        assert_clean_failure(&terrawatt(&args), "symbolic link", &args);
    }
    assert_eq!(std::fs::read(&e).unwrap(), before, "the input is untouched");
    // An output that fails late (a GeoJSON in a missing directory) leaves the CSV unwritten too.
    let ok = path(d, "ok.csv");
    let args = [
        "plan",
        "--energy",
        &e,
        "--from",
        "0,0",
        "--to",
        "1,1",
        "--out",
        &ok,
        "--geojson",
        "/nonexistent-terrawatt/p.geojson",
    ];
    assert_clean_failure(&terrawatt(&args), "does not exist", &args);
    assert!(!Path::new(&ok).exists(), "ok.csv was left behind");
    assert_eq!(listing(d), ["e.csv", "link.csv"], "no temporaries");
}

#[test]
fn estimate_writes_all_its_outputs_or_none_and_draws_constant_maps() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = write(d, "c.csv", "0,0,1\n0,1,1\n");
    let gp = write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0))",
    );
    // No measurements: the field walkthrough's first estimate, every std equal (a plotters
    // colormap panic before).
    let meas = write(d, "m.csv", "x,y,energy\n");
    let (out, png, std_png) = (path(d, "out.csv"), path(d, "mean.png"), path(d, "std.png"));
    let args = [
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &out,
        "--png",
        &png,
        "--std-png",
        &std_png,
    ];
    let o = terrawatt(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    for p in [&png, &std_png] {
        let img = image::open(p).unwrap();
        assert!(img.width() > 100 && img.height() > 60);
    }
    // A PNG in a missing directory: the CSV is not written either.
    let out2 = path(d, "out2.csv");
    let args = [
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--out",
        &out2,
        "--png",
        "/nonexistent-terrawatt/x.png",
    ];
    assert_clean_failure(&terrawatt(&args), "does not exist", &args);
    assert!(!Path::new(&out2).exists());
    // A measurement of 1e308 (every posterior mean NaN before).
    let huge = write(d, "huge.csv", "x,y,energy\n0,0,1e308\n");
    let args = ["estimate", "--classes", &classes, "--measurements", &huge, "--gp", &gp, "--out", &out2];
    assert_clean_failure(&terrawatt(&args), "line 2: energy = 1e308 is out of range", &args);
    // GP stds whose squares overflow (an endless jitter loop before).
    let bad_gp = write(
        d,
        "bad.ron",
        "(kernel: PerClass, noise_std: 1.5e154, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0))",
    );
    let args = ["estimate", "--classes", &classes, "--measurements", &meas, "--gp", &bad_gp, "--out", &out2];
    assert_clean_failure(&terrawatt(&args), "noise_std", &args);
    // Too many measurements for one class's GP: refused before any allocation.
    let many: String =
        std::iter::once("x,y,energy\n".to_owned()).chain((0..50).map(|_| "0,0,40\n".to_owned())).collect();
    let many = write(d, "many.csv", many);
    let with_gp = |gp: &str| -> Vec<String> {
        ["estimate", "--classes", &classes, "--measurements", &many, "--gp", gp, "--out", &out2]
            .into_iter()
            .chain(["--max-gp-measurements", "20"])
            .map(String::from)
            .collect()
    };
    let exact = with_gp(&gp);
    let args: Vec<&str> = exact.iter().map(String::as_str).collect();
    assert_clean_failure(&terrawatt(&args), "class 0 has 50 measurements, more than --max-gp-measurements 20", &args);
    assert!(!Path::new(&out2).exists());
    // The limit is the exact GP's: a reduced-rank GP's memory does not grow with n.
    let rr_gp = write(
        d,
        "rr.ron",
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0), approximation: ReducedRank())",
    );
    let reduced = with_gp(&rr_gp);
    let out = terrawatt(&reduced.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(Path::new(&out2).exists());
}

#[test]
fn a_huge_map_draws_within_the_figure_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 1 × 100 000 cells (the figure size overflowed u32 for 1 × 10 000 000 before).
    let classes = write(d, "c.csv", "0\n".repeat(100_000));
    let gp = write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0))",
    );
    let meas = write(d, "m.csv", "x,y,energy\n0,5,41\n");
    let (out, png) = (path(d, "out.csv"), path(d, "mean.png"));
    let args = ["estimate", "--classes", &classes, "--measurements", &meas, "--gp", &gp, "--out", &out, "--png", &png];
    let o = terrawatt(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let img = image::open(&png).unwrap();
    assert!(img.height() <= 1400, "{}", img.height());
}

#[test]
fn closed_pipes_end_quietly_and_full_disks_fail_clearly() {
    let e = common::fixture("plan/energy.csv");
    // stdout closed before the program writes: like `terrawatt plan … | head -c0`.
    let mut child = Command::new(common::bin())
        .args(["simulate", "--scenario", &common::fixture("scenarios/1-costly-middle.ron")])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert!(out.stderr.is_empty(), "{}", common::stderr(&out));
    // `> /dev/full`: an error naming standard output.
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    if let Ok(full) = full {
        let out = Command::new(common::bin())
            .args(["plan", "--energy", &e, "--from", "0,14", "--to", "19,0"])
            .stdout(full)
            .output()
            .unwrap();
        assert_clean_failure(&out, "cannot write to standard output", &["plan", "> /dev/full"]);
    }
}

#[test]
fn a_one_cell_path_is_a_geojson_point() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = write(d, "e.csv", "1,1\n1,1\n");
    let gj = path(d, "p.geojson");
    let out = terrawatt(&["plan", "--energy", &e, "--from", "1,1", "--to", "1,1", "--geojson", &gj]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let text = std::fs::read_to_string(&gj).unwrap();
    validate_geojson(&text).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["features"][0]["geometry"], serde_json::json!({"type": "Point", "coordinates": [1.5, 1.5]}));
    let gj2 = path(d, "q.geojson");
    let out = terrawatt(&["plan", "--energy", &e, "--from", "0,0", "--to", "1,1", "--geojson", &gj2]);
    assert!(out.status.success());
    validate_geojson(&std::fs::read_to_string(&gj2).unwrap()).unwrap();
    // The validator itself refuses what RFC 7946 refuses.
    let bad = r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[1,2]]}}]}"#;
    assert!(validate_geojson(bad).unwrap_err().contains("two or more"));
}

#[test]
fn grids_as_numpy_writes_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // np.savetxt(p, a) (space-delimited, %.18e) and np.save (binary).
    let e = write(
        d,
        "e.csv",
        "1.000000000000000000e+00 1.000000000000000000e+00\n1.000000000000000000e+00 1.000000000000000000e+00\n",
    );
    let out = terrawatt(&["plan", "--energy", &e, "--from", "0,0", "--to", "1,1"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    // A truncated .npy, as a .npy and under another extension.
    let truncated = b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }";
    let npy = write(d, "e.npy", truncated);
    let args = ["plan", "--energy", &npy, "--from", "0,0", "--to", "1,1"];
    assert_clean_failure(&terrawatt(&args), "e.npy is not a readable .npy array", &args);
    let misnamed = write(d, "e.txt", truncated);
    let args = ["plan", "--energy", &misnamed, "--from", "0,0", "--to", "1,1"];
    assert_clean_failure(&terrawatt(&args), "NumPy .npy file (give it the extension .npy", &args);
    // Costs that would overflow a path's sum.
    let big = write(d, "big.csv", "9e307,1\n1,1\n");
    let args = ["plan", "--energy", &big, "--from", "0,0", "--to", "1,1"];
    assert_clean_failure(&terrawatt(&args), "above the largest accepted value 1e12", &args);
    // A 25 000-character value is cut in the message.
    let long = write(d, "long.csv", format!("1,{}\n", "7".repeat(25_000)).replace("77", "7x"));
    let args = ["plan", "--energy", &long, "--from", "0,0", "--to", "1,0"];
    let o = terrawatt(&args);
    assert_clean_failure(&o, "characters)", &args);
    assert!(common::stderr(&o).len() < 500);
}

#[test]
fn runaway_requests_are_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t0 = Instant::now();
    let out = path(d, "s");
    for (args, needle) in [
        (
            vec!["study", "--preset", "informative", "--seeds", "7..1000000007", "--out", &out],
            "7..1000000007 gives 1000000000 seeds",
        ),
        (
            vec!["study", "--preset", "informative", "--seeds", "0..300000", "--shard", "1/2", "--out", &out],
            "gives 150000 seeds to this run",
        ),
        (
            vec!["study", "--preset", "informative", "--seeds", "0..18446744073709551615", "--out", &out],
            "more than --max-seeds",
        ),
        (
            vec!["study", "--preset", "informative", "--seeds", "0..2", "--size", "4294967296", "--out", &out],
            "more than --max-cells",
        ),
        (
            vec!["study", "--preset", "informative", "--seeds", "0..2", "--size", "1000000", "--out", &out],
            "more than --max-cells",
        ),
        (
            vec![
                "field",
                "--file",
                &common::fixture("field/field.ron"),
                "--seeds",
                "0..18446744073709551615",
                "--out",
                &out,
            ],
            "more than --max-seeds",
        ),
    ] {
        let (o, killed) = terrawatt_limited(&args, 2000, Duration::from_secs(20));
        assert!(!killed, "{args:?} ran away");
        assert_clean_failure(&o, needle, &args);
    }
    assert!(!Path::new(&out).exists());
    // A field run named to escape --out, and start = goal (NaN% before).
    let field = std::fs::read_to_string(common::fixture("field/field.ron")).unwrap();
    let fixtures = Path::new(&common::fixture("field")).canonicalize().unwrap();
    let field = field.replace("\"segmentation.png\"", &format!("{:?}", fixtures.join("segmentation.png")));
    let field = field.replace("\"palette.csv\"", &format!("{:?}", fixtures.join("palette.csv")));
    let field = field.replace("\"elevation.csv\"", &format!("{:?}", fixtures.join("elevation.csv")));
    for (from, to, needle) in [
        ("name: \"path 1\"", "name: \"x/../../escaped\"", "names become file names"),
        ("goal: (86, 68)", "goal: (20, 20)", "start and goal are the same cell"),
        ("rate_hz: 10.0", "rate_hz: 1e9", "rate_hz"),
    ] {
        let f = write(d, "f.ron", field.replace(from, to));
        let args = ["field", "--file", &f, "--out", &out];
        assert_clean_failure(&terrawatt(&args), needle, &args);
    }
    assert!(!Path::new(&out).exists() && !d.join("escaped").exists());
    // `DIR/logs` is a file: refused before the run, and nothing of the tables is left behind.
    std::fs::create_dir(&out).unwrap();
    write(Path::new(&out), "logs", "not a directory");
    let f = write(d, "f.ron", &field);
    let args = ["field", "--file", &f, "--out", &out, "--logs"];
    assert_clean_failure(&terrawatt(&args), "logs is not a directory", &args);
    assert_eq!(listing(Path::new(&out)), ["logs"]);
    assert!(t0.elapsed() < Duration::from_secs(60));
}

#[test]
fn measure_handles_samples_far_off_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = write(d, "c.csv", "0,0,0\n0,0,0\n");
    let out = path(d, "m.csv");
    // 1e8 m away took 6 s and 786 MB, 1e17 m looped for ever: now the segment is clipped.
    for far in ["1e8", "5e8"] {
        let log = write(
            d,
            "log.csv",
            format!("t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,1\n1,2.5,0.5,24,1\n2,{far},0.5,24,1\n"),
        );
        let args = ["measure", "--telemetry", &log, "--classes", &classes, "--out", &out, "--max-gap-s", "5"];
        let (o, killed) = terrawatt_limited(&args, 500, Duration::from_secs(10));
        assert!(!killed && o.status.success(), "{far}: {}", common::stderr(&o));
        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(text.lines().count(), 1 + 3, "{text}");
    }
    let log = write(d, "log.csv", "t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,1\n1,1e17,0.5,24,1\n");
    let args = ["measure", "--telemetry", &log, "--classes", &classes, "--out", &out];
    assert_clean_failure(&terrawatt(&args), "x_m = 1e17 is out of range", &args);
    let log = write(d, "log.csv", "t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,1e200,1e200\n1,1.5,0.5,1e200,1e200\n");
    let args = ["measure", "--telemetry", &log, "--classes", &classes, "--out", &out];
    assert_clean_failure(&terrawatt(&args), "voltage_v = 1e200 is out of range", &args);
    for (opt, v, needle) in [
        ("--cell-size", "1e-12", "--cell-size: cell size must be"),
        ("--min-distance-m", "NaN", "--min-distance-m must be"),
    ] {
        let log = write(d, "log.csv", "t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,1\n1,1.5,0.5,24,1\n");
        let args = ["measure", "--telemetry", &log, "--classes", &classes, "--out", &out, opt, v];
        assert_clean_failure(&terrawatt(&args), needle, &args);
    }
}

#[test]
fn repeated_os_errors_are_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_string_lossy().into_owned();
    let args = ["plan", "--energy", &d, "--from", "0,0", "--to", "1,1"];
    let o = terrawatt(&args);
    assert_clean_failure(&o, "Is a directory", &args);
    assert_eq!(common::stderr(&o).matches("Is a directory").count(), 1, "{}", common::stderr(&o));
}
