//! `terrawatt plan` run as a program on files, as users and the outside check run it.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(
    clippy::cast_possible_truncation,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_sign_loss,
    reason = "test and benchmark sizes, indices and counts are small"
)]

use crate::common;

use common::{fixture, json, terrawatt, write};

use std::path::{Path, PathBuf};
use std::process::Output;

/// A deliberately simple Bellman–Ford over the 8-connected grid (flat, no corner cutting).
fn reference_cost(costs: &[Vec<f64>], s: (usize, usize), t: (usize, usize), cell: f64) -> f64 {
    let (h, w) = (costs.len(), costs[0].len());
    let ok = |x: usize, y: usize| costs[y][x].is_finite();
    let mut d = vec![vec![f64::INFINITY; w]; h];
    d[s.1][s.0] = 0.0;
    for _ in 0..w * h {
        for y in 0..h {
            for x in 0..w {
                if !ok(x, y) || d[y][x].is_infinite() {
                    continue;
                }
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let (nx, ny) = (nx as usize, ny as usize);
                        if !ok(nx, ny) || (dx != 0 && dy != 0 && !(ok(nx, y) && ok(x, ny))) {
                            continue;
                        }
                        let len = if dx != 0 && dy != 0 { cell * 2f64.sqrt() } else { cell };
                        let c = d[y][x] + (costs[y][x] + costs[ny][nx]) / 2.0 * len;
                        if c < d[ny][nx] {
                            d[ny][nx] = c;
                        }
                    }
                }
            }
        }
    }
    d[t.1][t.0]
}

#[test]
fn plans_the_fixture_along_the_dirt_road() {
    let out = terrawatt(&["plan", "--energy", &fixture("plan/energy.csv"), "--from", "0,14", "--to", "19,0"]);
    let v = json(&out);
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.first().unwrap(), &serde_json::json!([0, 14]));
    assert_eq!(cells.last().unwrap(), &serde_json::json!([19, 0]));
    // The road (column 1, row 1) at 40 J/m beats the shorter diagonal across 60 J/m grass.
    assert!(cells.contains(&serde_json::json!([1, 5])) && cells.contains(&serde_json::json!([10, 1])), "{v}");
    let costs: Vec<Vec<f64>> = std::fs::read_to_string(fixture("plan/energy.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|s| s.parse().unwrap()).collect())
        .collect();
    let truth = reference_cost(&costs, (0, 14), (19, 0), 1.0);
    assert!(common::close(v["cost_j"].as_f64().unwrap(), truth, 1e-9), "{} vs {truth}", v["cost_j"]);
}

#[test]
fn agrees_with_a_reference_on_random_grids() {
    let dir = tempfile::tempdir().unwrap();
    for seed in 0..12u64 {
        let (w, h) = (3 + (seed % 7) as usize, 2 + (seed % 5) as usize);
        let grid = terrawatt_energy::EnergyGrid::random_uniform(w, h, 0.0, 1.0, seed).unwrap();
        // Turn the low draws into walls, scale the rest to 20–120 J/m.
        let costs: Vec<Vec<f64>> = (0..h)
            .map(|y| {
                (0..w)
                    .map(|x| {
                        let u = grid.as_slice()[y * w + x];
                        if u < 0.2 && (x, y) != (0, 0) && (x, y) != (w - 1, h - 1) {
                            f64::INFINITY
                        } else {
                            20.0 + 100.0 * u
                        }
                    })
                    .collect()
            })
            .collect();
        let text: String =
            costs.iter().map(|r| r.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(",") + "\n").collect();
        let path = write(dir.path(), &format!("g{seed}.csv"), &text);
        let cell = 0.5 + seed as f64 * 0.25;
        let truth = reference_cost(&costs, (0, 0), (w - 1, h - 1), cell);
        let to = format!("{},{}", w - 1, h - 1);
        for algorithm in ["dijkstra", "astar"] {
            let out = terrawatt(&[
                "plan",
                "--energy",
                &path,
                "--from",
                "0,0",
                "--to",
                &to,
                "--cell-size",
                &cell.to_string(),
                "--algorithm",
                algorithm,
            ]);
            if truth.is_infinite() {
                assert!(!out.status.success());
                assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be reached"));
            } else {
                let got = json(&out)["cost_j"].as_f64().unwrap();
                assert!(common::close(got, truth, 1e-9), "seed {seed} {algorithm}: {got} vs {truth}");
            }
        }
    }
}

#[test]
fn writes_the_path_csv() {
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "e.csv", "1,1,1\n1,inf,1\n1,1,1\n");
    let out_csv = dir.path().join("path.csv");
    let out = terrawatt(&["plan", "--energy", &e, "--from", "0,0", "--to", "2,2", "--out", out_csv.to_str().unwrap()]);
    let v = json(&out);
    let written = std::fs::read_to_string(&out_csv).unwrap();
    let mut lines = written.lines();
    assert_eq!(lines.next(), Some("x,y"));
    let rows: Vec<serde_json::Value> = lines
        .map(|l| {
            let (x, y) = l.split_once(',').unwrap();
            serde_json::json!([x.parse::<u64>().unwrap(), y.parse::<u64>().unwrap()])
        })
        .collect();
    assert_eq!(&serde_json::Value::Array(rows), &v["cells"]);
    // Around the wall: 4 straight moves of 1 J each.
    assert!(common::close(v["cost_j"].as_f64().unwrap(), 4.0, 1e-9), "{v}");
    assert!(common::close(v["length_m"].as_f64().unwrap(), 4.0, 1e-9), "{v}");
}

/// `terrawatt plan` with the gravity term of a 2 kg robot.
fn slope_plan(energy: &str, from: &str, to: &str, cell_size: &str, elevation: &str) -> Output {
    terrawatt(&[
        "plan",
        "--energy",
        energy,
        "--from",
        from,
        "--to",
        to,
        "--cell-size",
        cell_size,
        "--elevation",
        elevation,
        "--mass-kg",
        "2",
    ])
}

#[test]
fn slope_term_from_an_elevation_grid() {
    let dir = tempfile::tempdir().unwrap();
    // 3×1, 4 m cells, 10 J/m; heights 0, 3, 0; 2 kg: up costs 50 + 2·g·3, down is clamped at 0.
    let e = write(dir.path(), "e.csv", "10,10,10\n");
    let h = write(dir.path(), "h.csv", "0,3,0\n");
    let out = slope_plan(&e, "0,0", "2,0", "4", &h);
    let v = json(&out);
    let want = 50.0 + 2.0 * terrawatt_energy::STANDARD_GRAVITY_M_PER_S2 * 3.0;
    assert!(common::close(v["cost_j"].as_f64().unwrap(), want, 1e-9), "{v}");
    let back = json(&slope_plan(&e, "1,0", "0,0", "4", &h));
    assert!(common::close(back["cost_j"].as_f64().unwrap(), 0.0, 1e-9), "{back}");
}

/// Runs a command that must fail: exit code 1, stderr containing every needle, no `--out` file.
fn check_rejected(dir: &Path, args: &[&str], needles: &[&str]) {
    let out_csv: PathBuf = dir.join("never.csv");
    let mut full: Vec<&str> = args.to_vec();
    let out_str = out_csv.to_string_lossy().into_owned();
    full.extend(["--out", &out_str]);
    let out = terrawatt(&full);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert_ne!(out.status.code(), Some(101), "{args:?} panicked: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: stderr lacks {n:?}:\n{stderr}");
    }
    assert!(out.stdout.is_empty(), "{args:?} printed to stdout on failure");
    assert!(!out_csv.exists(), "{args:?} left an output file");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".terrawatt-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn bad_inputs_are_rejected_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write(d, "good.csv", "1,2,3\n4,5,6\n");
    let wall = write(d, "wall.csv", "1,inf,1\n1,inf,1\n");
    let ragged = write(d, "ragged.csv", "1,2,3\n4,5\n");
    let nan = write(d, "nan.csv", "1,2,3\n4,nan,6\n");
    let negative = write(d, "neg.csv", "1,-2,3\n");
    let text = write(d, "text.csv", "1,2\nx,4\n");
    let empty = write(d, "empty.csv", "");
    let elev = write(d, "elev.csv", "0,0\n0,0\n");
    let missing = d.join("missing.csv").to_string_lossy().into_owned();
    let p = "plan";
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec![p, "--energy", &good, "--from", "3,0", "--to", "0,0"], vec!["start cell (3, 0) is outside the 3×2 grid"]),
        (vec![p, "--energy", &good, "--from", "0,0", "--to", "0,2"], vec!["goal cell (0, 2) is outside"]),
        (vec![p, "--energy", &wall, "--from", "1,0", "--to", "0,0"], vec!["start cell (1, 0) is impassable"]),
        (vec![p, "--energy", &wall, "--from", "0,0", "--to", "1,1"], vec!["goal cell (1, 1) is impassable"]),
        (vec![p, "--energy", &wall, "--from", "0,0", "--to", "2,1"], vec!["cannot be reached"]),
        (vec![p, "--energy", &ragged, "--from", "0,0", "--to", "1,0"], vec!["ragged.csv line 2", "2 values", "3"]),
        (vec![p, "--energy", &nan, "--from", "0,0", "--to", "1,0"], vec!["nan.csv line 2, column 2", "NaN"]),
        (vec![p, "--energy", &negative, "--from", "0,0", "--to", "1,0"], vec!["neg.csv line 1, column 2", "negative"]),
        (vec![p, "--energy", &text, "--from", "0,0", "--to", "1,0"], vec!["text.csv line 2, column 1", "not a number"]),
        (vec![p, "--energy", &empty, "--from", "0,0", "--to", "1,0"], vec!["empty.csv is empty"]),
        (vec![p, "--energy", &missing, "--from", "0,0", "--to", "1,0"], vec!["missing.csv"]),
        (vec![p, "--energy", &good, "--from", "0,0", "--to", "1,0", "--cell-size", "-1"], vec!["--cell-size"]),
        (vec![p, "--energy", &good, "--from", "0,0", "--to", "1,0", "--cell-size", "nan"], vec!["--cell-size"]),
        (
            vec![p, "--energy", &good, "--from", "0,0", "--to", "1,0", "--elevation", &elev, "--mass-kg", "10"],
            vec!["elevation grid is 2×2", "energy grid is 3×2"],
        ),
        (
            vec![p, "--energy", &good, "--from", "0,0", "--to", "1,0", "--elevation", &nan, "--mass-kg", "10"],
            vec!["nan.csv line 2, column 2"],
        ),
        (vec![p, "--energy", &good, "--from", "0,0", "--to", "1,0", "--elevation", &elev], vec!["--mass-kg"]),
        (vec![p, "--energy", &good, "--from", "-1,0", "--to", "1,0"], vec!["X,Y"]),
        (vec![p, "--energy", &good, "--from", "0;0", "--to", "1,0"], vec!["X,Y"]),
    ];
    for (args, needles) in cases {
        check_rejected(d, &args, &needles);
    }
}

#[test]
fn unwritable_output_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.csv", "1,2\n");
    let out =
        terrawatt(&["plan", "--energy", &good, "--from", "0,0", "--to", "1,0", "--out", "/nonexistent-dir/p.csv"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent-dir"));
}

#[test]
fn writes_the_path_as_geojson_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "e.csv", "1,1,1\n1,inf,1\n1,1,1\n");
    let gj = dir.path().join("p.geojson");
    let out = terrawatt(&[
        "plan",
        "--energy",
        &e,
        "--from",
        "0,0",
        "--to",
        "2,2",
        "--cell-size",
        "2",
        "--geojson",
        gj.to_str().unwrap(),
    ]);
    let v = json(&out);
    let text = std::fs::read_to_string(&gj).unwrap();
    common::validate_geojson(&text).unwrap();
    let g: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(g["type"], "FeatureCollection");
    let f = &g["features"][0];
    assert_eq!(f["geometry"]["type"], "LineString");
    let coords = f["geometry"]["coordinates"].as_array().unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(coords.len(), cells.len());
    for (c, cell) in coords.iter().zip(cells) {
        for k in 0..2 {
            let centre = (cell[k].as_f64().unwrap() + 0.5) * 2.0;
            assert!((c[k].as_f64().unwrap() - centre).abs() < 1e-12, "{c} vs {cell}");
        }
    }
    assert!((f["properties"]["cost_j"].as_f64().unwrap() - v["cost_j"].as_f64().unwrap()).abs() < 1e-12);
}

#[test]
fn elevation_from_a_geotiff_with_its_pixel_size() {
    use tiff::encoder::{TiffEncoder, colortype};
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "e.csv", "10,10,10\n");
    let dem = dir.path().join("h.tif");
    {
        let mut enc = TiffEncoder::new(std::fs::File::create(&dem).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(3, 1).unwrap();
        img.encoder().write_tag(tiff::tags::Tag::ModelPixelScaleTag, &[4.0f64, 4.0, 0.0][..]).unwrap();
        img.write_data(&[0.0f32, 3.0, 0.0]).unwrap();
    }
    let d = dem.to_str().unwrap();
    let v = json(&slope_plan(&e, "0,0", "2,0", "4", d));
    let want = 50.0 + 2.0 * terrawatt_energy::STANDARD_GRAVITY_M_PER_S2 * 3.0;
    assert!(common::close(v["cost_j"].as_f64().unwrap(), want, 1e-9), "{v}");
    let out = slope_plan(&e, "0,0", "2,0", "1", d);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pixels are 4 × 4 m but --cell-size is 1 m"));
}

#[test]
fn geojson_in_the_crs_of_a_georeferenced_geotiff() {
    use tiff::encoder::{TiffEncoder, colortype};
    use tiff::tags::Tag;
    let dir = tempfile::tempdir().unwrap();
    let e = write(dir.path(), "e.csv", "10,10,10\n10,10,10\n");
    let dem = dir.path().join("dem.tif");
    {
        let mut enc = TiffEncoder::new(std::fs::File::create(&dem).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(3, 2).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[2.0f64, 2.0, 0.0][..]).unwrap();
        // The top-left corner of the image at UTM 15N (480 000, 4 980 000).
        img.encoder().write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, 480_000.0, 4_980_000.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 3072, 0, 1, 32615][..]).unwrap();
        img.write_data(&[0.0f32; 6]).unwrap();
    }
    let gj = dir.path().join("p.geojson");
    let run = |cell: &str, dem: &Path| {
        terrawatt(&[
            "plan",
            "--energy",
            &e,
            "--from",
            "0,0",
            "--to",
            "2,1",
            "--cell-size",
            cell,
            "--geojson",
            gj.to_str().unwrap(),
            "--geo-frame",
            dem.to_str().unwrap(),
        ])
    };
    let out = run("2", &dem);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&gj).unwrap();
    common::validate_geojson(&text).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let coords = &v["features"][0]["geometry"]["coordinates"];
    // Cell (0, 0)'s centre is 1 m east and 1 m south of the corner; the goal (2, 1) 5 m and 3 m.
    assert_eq!(coords[0], serde_json::json!([480_001.0, 4_979_999.0]));
    let last = coords.as_array().unwrap().last().unwrap().clone();
    assert_eq!(last, serde_json::json!([480_005.0, 4_979_997.0]));
    assert_eq!(v["crs"]["properties"]["name"], "urn:ogc:def:crs:EPSG::32615");
    // The pixel size must be the cell size, and a plain TIFF has no georeference.
    let bad = run("1", &dem);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("pixels are 2 × 2 m"));
    let plain = dir.path().join("plain.tif");
    {
        let mut enc = TiffEncoder::new(std::fs::File::create(&plain).unwrap()).unwrap();
        enc.write_image::<colortype::Gray32Float>(3, 2, &[0.0f32; 6]).unwrap();
    }
    std::fs::remove_file(&gj).unwrap();
    let bad = run("2", &plain);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("no georeference"));
    assert!(!gj.exists(), "no output on error");
}
