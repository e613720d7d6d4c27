//! Files as the tools researchers use write them: Pillow's PNG modes, numpy's `savetxt` and
//! `save`, rasterio/GDAL GeoTIFFs (nodata, SRTM int16, NaN nodata, EPSG:4326, ZSTD, LERC,
//! Deflate with the float predictor, a COG with overviews, two bands). `scripts/real_files.py`
//! writes them with those libraries and records what they hold; this test reads them with
//! terrawatt and compares.
//!
//! It needs a Python with numpy, Pillow and rasterio (and PyYAML, mcap, mcap-ros2-support and
//! rosbags for the ROS files: a Nav2 map, MCAP, rosbag2 recordings): `TERRAWATT_PYTHON` (set by `.ci/run`,
//! which installs them in a virtual environment), else `python3` if it has them. With
//! `TERRAWATT_REQUIRE_PYTHON=1` (CI) a missing Python is a failure, not a skip.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(
    clippy::cast_possible_truncation,
    clippy::cast_precision_loss,
    reason = "test and benchmark sizes, indices and counts are small"
)]

use crate::common;

use std::path::Path;
use std::process::Command;

use common::python_with;

#[test]
fn terrawatt_reads_what_pillow_numpy_and_gdal_write() {
    let Some(py) = python_with("numpy, PIL, rasterio") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/real_files.py");
    let out = Command::new(&py).arg(&script).arg(d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("expected.json")).unwrap()).unwrap();
    let rows = |v: &serde_json::Value| -> Vec<Vec<f64>> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
            .collect()
    };

    // Pillow's modes: 1-bit masks are 0/1, LA is the gray value, P is the index, I;16 the value.
    for (name, want) in expected["masks"].as_object().unwrap() {
        let g = terrawatt_terrain::read_class_png(&d.join(name), None).unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = rows(want);
        assert_eq!(g.shape(), (want[0].len(), want.len()), "{name}");
        for (cell, c) in g.iter_cells() {
            assert_eq!(f64::from(c.0).to_bits(), want[cell.y][cell.x].to_bits(), "{name} at {cell}");
        }
    }

    // numpy's grids, whatever the delimiter.
    for (name, want) in expected["grids"].as_object().unwrap() {
        let g = terrawatt_terrain::read_csv_grid(&d.join(name), terrawatt_terrain::parse_number)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = rows(want);
        for (cell, v) in g.iter_cells() {
            assert!(
                common::close(*v, want[cell.y][cell.x], 1e-12),
                "{name} at {cell}: {v} vs {}",
                want[cell.y][cell.x]
            );
        }
    }

    // GDAL's DEMs: values, nodata cells, pixel size, corner, EPSG.
    let size = expected["pixel_size_m"].as_f64().unwrap();
    for (name, want) in expected["dems"].as_object().unwrap() {
        let e = terrawatt_terrain::read_elevation(&d.join(name)).unwrap_or_else(|err| panic!("{name}: {err}"));
        assert_eq!(e.pixel_size_m, Some((size, size)), "{name}");
        let g = e.georef.unwrap_or_else(|| panic!("{name}: no georeference"));
        assert_eq!((g.top_left(), g.epsg), ((480_000.0, 4_980_000.0), Some(32615)), "{name}");
        let nodata: Vec<(usize, usize)> = want["nodata"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c[0].as_u64().unwrap() as usize, c[1].as_u64().unwrap() as usize))
            .collect();
        assert_eq!(e.nodata_cells, nodata.len(), "{name}");
        let values = rows(&want["values"]);
        for (cell, v) in e.grid.iter_cells() {
            if nodata.contains(&(cell.x, cell.y)) {
                assert!(v.is_nan(), "{name}: nodata cell {cell} is {v}");
            } else {
                assert!(
                    common::close(*v, values[cell.y][cell.x], 1e-12),
                    "{name} at {cell}: {v} vs {}",
                    values[cell.y][cell.x]
                );
            }
        }
    }

    // What is refused, and why.
    for (name, needle) in expected["refused"].as_object().unwrap() {
        let path = d.join(name);
        let err = if name.ends_with(".tif") {
            terrawatt_terrain::read_elevation(&path).map(|_| ()).unwrap_err().to_string()
        } else {
            terrawatt_terrain::read_csv_grid(&path, terrawatt_terrain::parse_number)
                .map(|_| ())
                .unwrap_err()
                .to_string()
        };
        assert!(err.contains(needle.as_str().unwrap()), "{name}: {err}");
    }

    // A plan on GDAL's DEM with nodata goes around the nodata cells, at finite cost.
    let energy = common::write(d, "e.csv", "10,10,10,10,10,10\n".repeat(4));
    // The plan every DEM below is tried with, and the options that differ.
    let plan_args = |extra: &[&str]| -> Vec<String> {
        let base = ["plan", "--energy", energy.as_str(), "--from", "1,0", "--to", "5,3", "--cell-size", "0.5"];
        base.iter().chain(extra).map(|s| (*s).to_owned()).collect()
    };
    let with_dem = |dem: &Path| plan_args(&["--elevation", &dem.to_string_lossy(), "--mass-kg", "20"]);
    let args = with_dem(&d.join("dem-nodata.tif"));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = common::terrawatt(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cells: Vec<(u64, u64)> =
        v["cells"].as_array().unwrap().iter().map(|c| (c[0].as_u64().unwrap(), c[1].as_u64().unwrap())).collect();
    assert!(!cells.contains(&(0, 0)) && !cells.contains(&(3, 2)), "{cells:?}");
    // Heights of 100–110 m and 20 kg: the climb term stays below m·g·10 m = 1962 J.
    assert!(v["cost_j"].as_f64().unwrap() < 2000.0, "{v}");
    // A rotated DEM's CRS frame (rasterio's affine, independent of ours): the GeoJSON of a plan
    // puts every cell centre where rasterio's transform puts it.
    let geojson = d.join("rotated.geojson");
    let rotated = d.join("dem-rotated.tif");
    let args = plan_args(&["--geojson", geojson.to_str().unwrap(), "--geo-frame", rotated.to_str().unwrap()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = common::terrawatt(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
    let t: Vec<f64> = expected["rotated_transform"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let coordinates = g["features"][0]["geometry"]["coordinates"].as_array().unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(coordinates.len(), cells.len());
    for (c, p) in cells.iter().zip(coordinates) {
        #[allow(clippy::cast_precision_loss, reason = "small cell indices")]
        let (col, row) = (c[0].as_u64().unwrap() as f64 + 0.5, c[1].as_u64().unwrap() as f64 + 0.5);
        let (x, y) = (t[0] * col + t[1] * row + t[2], t[3] * col + t[4] * row + t[5]);
        let (px, py) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        assert!((px - x).abs() < 1e-6 && (py - y).abs() < 1e-6, "cell {c}: ({px}, {py}) vs rasterio ({x}, {y})");
    }
    // The DEM in EPSG:4326 as the CLI user meets it.
    let args = with_dem(&d.join("dem-4326.tif"));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::assert_clean_failure(&common::terrawatt(&args), "gdalwarp", &args);
}

/// `estimate --nav2` read the way Nav2 loads it, by PyYAML and Pillow (`scripts/read_nav2.py`):
/// the OccupancyGrid rows bottom-up, the values the quantised mean, impassable lethal, and the
/// static layer's costs increasing with the energy.
#[test]
fn nav2_map_reads_with_pyyaml_and_pillow_as_map_server_does() {
    let Some(candidate) = python_with("yaml, PIL") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let classes = common::write(d, "c.csv", "0,0,1,1,2,2\n0,0,1,1,2,1\n0,1,1,0,0,1\n");
    let meas = common::write(d, "m.csv", "x,y,energy\n0,0,30\n3,0,80\n1,2,75\n5,2,60\n");
    let gp = common::write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 2.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 0.0), classes: {})",
    );
    let (mean, nav2) = (d.join("mean.csv"), d.join("nav2"));
    let out = common::terrawatt(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--cell-size",
        "0.25",
        "--impassable",
        "2",
        "--out",
        &common::path(d, "out.csv"),
        "--mean-grid",
        mean.to_str().unwrap(),
        "--nav2",
        nav2.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/read_nav2.py");
    let read = Command::new(&candidate).arg(&script).arg(nav2.join("energy.yaml")).output().unwrap();
    assert!(read.status.success(), "{}", String::from_utf8_lossy(&read.stderr));
    let v: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    let mean = terrawatt_energy::EnergyGrid::read_csv(&mean).unwrap();
    let (w, h) = mean.grid().shape();
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(w as u64), Some(h as u64)));
    assert_eq!(v["resolution"].as_f64(), Some(0.25));
    assert_eq!(v["origin"], serde_json::json!([0.0, 0.0, 0.0]));
    let scale = terrawatt_energy::occupancy::OccupancyScale::spanning(mean.grid()).unwrap();
    let data: Vec<i64> = v["data"].as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect();
    let costs: Vec<i64> = v["costs"].as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect();
    let mut by_energy: Vec<(f64, i64)> = Vec::new();
    for (cell, &e) in mean.grid().iter_cells() {
        // OccupancyGrid index: row 0 is the map's bottom row (terrawatt's row h − 1).
        let i = (h - 1 - cell.y) * w + cell.x;
        let want = i64::from(scale.value(e).unwrap());
        assert_eq!(data[i], want, "{cell}: e = {e}");
        if e.is_infinite() {
            assert_eq!(costs[i], 254, "{cell}: impassable is lethal in the costmap");
        } else {
            by_energy.push((e, costs[i]));
        }
    }
    by_energy.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(by_energy.windows(2).all(|p| p[0].1 <= p[1].1), "costs rise with the energy: {by_energy:?}");
    assert_eq!((by_energy[0].1, by_energy.last().unwrap().1), (0, 251), "the range spans costs 0..=251");
}

/// `estimate --mcap` and `plan --mcap` decoded by the official `mcap` and `mcap-ros2-support`
/// packages through the schemas in the file (`scripts/read_mcap.py`): OccupancyGrid info,
/// origin and data (rows bottom-up, the --nav2 values), Path poses at the cell centres in the
/// ROS world frame heading along the path.
#[test]
fn mcap_decodes_with_the_official_ros2_packages() {
    let Some(candidate) = python_with("mcap, mcap_ros2") else { return };
    let decode = |file: &Path| -> serde_json::Value {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/read_mcap.py");
        let out = Command::new(&candidate).arg(&script).arg(file).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A ROS class map with an origin and a yaw, 5 × 3 pixels of 0.5 m; 254 is unknown (255).
    let yaml = common::raw_ros_map(
        d,
        "classes",
        5,
        vec![0, 0, 100, 100, 254, 0, 0, 100, 0, 0, 0, 100, 100, 0, 0],
        0.5,
        [2.0, -1.0, 0.5],
    );
    let meas = common::write(d, "m.csv", "x,y,energy\n0,0,30\n2,1,80\n4,2,50\n");
    let gp = common::write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 2.0, default: (mean: 40.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 0.0), classes: {})",
    );
    let (mean, nav2, est_mcap) = (d.join("mean.csv"), d.join("nav2"), d.join("estimate.mcap"));
    let out = common::terrawatt(&[
        "estimate",
        "--classes",
        &yaml,
        "--measurements",
        &meas,
        "--gp",
        &gp,
        "--cell-size",
        "0.5",
        "--impassable",
        "255",
        "--out",
        &common::path(d, "out.csv"),
        "--mean-grid",
        mean.to_str().unwrap(),
        "--nav2",
        nav2.to_str().unwrap(),
        "--mcap",
        est_mcap.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let v = decode(&est_mcap);
    assert_eq!(v["profile"], "ros2");
    let msgs = v["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), 3);
    let nav2_map = terrawatt_terrain::read_ros_map(&nav2.join("energy.yaml")).unwrap();
    let (w, h) = nav2_map.classes.shape();
    for (m, topic) in msgs.iter().zip(["/terrawatt/energy_mean", "/terrawatt/energy_std"]) {
        assert_eq!(m["topic"], topic);
        assert_eq!(
            (m["schema"].as_str(), m["schema_encoding"].as_str(), m["message_encoding"].as_str()),
            (Some("nav_msgs/msg/OccupancyGrid"), Some("ros2msg"), Some("cdr"))
        );
        assert_eq!(m["header"]["frame_id"], "map");
        assert_eq!((m["info"]["width"].as_u64(), m["info"]["height"].as_u64()), (Some(w as u64), Some(h as u64)));
        assert_eq!(m["info"]["resolution"].as_f64(), Some(0.5));
        let o = &m["info"]["origin"];
        assert_eq!(o["position"], serde_json::json!([2.0, -1.0, 0.0]));
        let q: Vec<f64> = o["orientation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!((q[2] - 0.25f64.sin()).abs() < 1e-12 && (q[3] - 0.25f64.cos()).abs() < 1e-12, "{q:?}: yaw 0.5");
        assert_eq!(m["data"].as_array().unwrap().len(), w * h);
    }
    // The mean's data are the --nav2 values, rows from the bottom.
    let data: Vec<i64> = msgs[0]["data"].as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect();
    for (cell, c) in nav2_map.classes.iter_cells() {
        assert_eq!(data[(h - 1 - cell.y) * w + cell.x], i64::from(c.0), "{cell}");
    }
    // The GridMap: grid_map's layout (pose at the centre; matrix rows along x from its largest,
    // columns along y from its largest; column-major) holds the mean, NaN on impassable cells.
    let g = &msgs[2];
    assert_eq!(
        (g["topic"].as_str(), g["schema"].as_str()),
        (Some("/terrawatt/grid_map"), Some("grid_map_msgs/msg/GridMap"))
    );
    assert_eq!(g["layers"], serde_json::json!(["energy_mean_j_per_m", "energy_std_j_per_m", "class"]));
    assert_eq!(
        (g["info"]["length_x"].as_f64(), g["info"]["length_y"].as_f64()),
        (Some(w as f64 * 0.5), Some(h as f64 * 0.5))
    );
    let (s, c) = 0.5f64.sin_cos();
    let (u, v2) = (w as f64 * 0.25, h as f64 * 0.25);
    let centre: Vec<f64> =
        g["info"]["pose"]["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(
        (centre[0] - (2.0 + c * u - s * v2)).abs() < 1e-12 && (centre[1] - (-1.0 + s * u + c * v2)).abs() < 1e-12,
        "{centre:?}"
    );
    let layer = &g["data"][0];
    assert_eq!(
        layer["dim"],
        serde_json::json!([{"label": "column_index", "size": h, "stride": w * h}, {"label": "row_index", "size": w, "stride": w}])
    );
    let values = layer["data"].as_array().unwrap();
    let mean_grid = terrawatt_energy::EnergyGrid::read_csv(&mean).unwrap();
    for (cell, &e) in mean_grid.grid().iter_cells() {
        let got = &values[(w - 1 - cell.x) + cell.y * w];
        if e.is_finite() {
            #[allow(clippy::cast_possible_truncation, reason = "float32 layers")]
            let want = f64::from(e as f32);
            assert_eq!(got.as_f64().map(f64::to_bits), Some(want.to_bits()), "{cell}");
        } else {
            assert!(got.is_null(), "{cell}: impassable is NaN");
        }
    }
    let classes = g["data"][2]["data"].as_array().unwrap();
    for (cell, cl) in terrawatt_terrain::read_ros_map(Path::new(&yaml)).unwrap().classes.iter_cells() {
        assert_eq!(classes[(w - 1 - cell.x) + cell.y * w].as_f64(), Some(f64::from(cl.0)), "{cell}");
    }
    // plan --mcap: the path in the world frame of the ROS map.
    let plan_mcap = d.join("plan.mcap");
    let out = common::terrawatt(&[
        "plan",
        "--energy",
        mean.to_str().unwrap(),
        "--from",
        "0,0",
        "--to",
        "3,2",
        "--cell-size",
        "0.5",
        "--ros-frame",
        &yaml,
        "--mcap",
        plan_mcap.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let plan: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells: Vec<(f64, f64)> =
        plan["cells"].as_array().unwrap().iter().map(|c| (c[0].as_f64().unwrap(), c[1].as_f64().unwrap())).collect();
    let v = decode(&plan_mcap);
    let msgs = v["messages"].as_array().unwrap();
    let topics: Vec<&str> = msgs.iter().map(|m| m["topic"].as_str().unwrap()).collect();
    assert_eq!(topics, ["/terrawatt/energy", "/terrawatt/plan"]);
    let poses = msgs[1]["poses"].as_array().unwrap();
    assert_eq!(poses.len(), cells.len());
    let (s, c) = 0.5f64.sin_cos();
    for (p, &(x, y)) in poses.iter().zip(&cells) {
        assert_eq!(p["header"]["frame_id"], "map");
        // Cell centre in the map's lower-left frame, then the origin's rotation and shift.
        let (u, v) = ((x + 0.5) * 0.5, (h as f64 - y - 0.5) * 0.5);
        let want = (2.0 + c * u - s * v, -1.0 + s * u + c * v);
        let pos: Vec<f64> = p["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!((pos[0] - want.0).abs() < 1e-12 && (pos[1] - want.1).abs() < 1e-12, "{pos:?} vs {want:?}");
        let q: Vec<f64> = p["orientation"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!((q[2] * q[2] + q[3] * q[3] - 1.0).abs() < 1e-12, "a unit quaternion about z: {q:?}");
    }
    // Each pose heads to the next one.
    let xy = |p: &serde_json::Value| (p["position"][0].as_f64().unwrap(), p["position"][1].as_f64().unwrap());
    for pair in poses.windows(2) {
        let ((x0, y0), (x1, y1)) = (xy(&pair[0]), xy(&pair[1]));
        let (qz, qw) = (pair[0]["orientation"][2].as_f64().unwrap(), pair[0]["orientation"][3].as_f64().unwrap());
        let yaw = 2.0 * qz.atan2(qw);
        let want = (y1 - y0).atan2(x1 - x0);
        let diff = (yaw - want + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        assert!(diff.abs() < 1e-9, "heading {yaw} vs {want}");
    }
}

/// `simulate --mcap`: every method's episode on a time axis, decoded by the official packages:
/// a planning map, a plan and the trajectory so far at every replan (and the estimate at the
/// goal), the pose at every move, times one second per move, poses at the trajectory's cells.
#[test]
fn simulate_mcap_replays_the_online_loop() {
    let Some(candidate) = python_with("mcap, mcap_ros2") else { return };
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let scenario = common::fixture("scenarios/1-costly-middle.ron");
    let out =
        common::terrawatt(&["simulate", "--scenario", &scenario, "--method", "all", "--mcap", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let episodes: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/read_mcap.py");
    let read = Command::new(&candidate).arg(&script).arg(&file).output().unwrap();
    assert!(read.status.success(), "{}", String::from_utf8_lossy(&read.stderr));
    let v: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    let msgs = v["messages"].as_array().unwrap();
    for ep in episodes.as_array().unwrap() {
        let method = ep["method"].as_str().unwrap();
        let on = |t: &str| -> Vec<&serde_json::Value> {
            msgs.iter().filter(|m| m["topic"] == format!("/terrawatt/{method}/{t}")).collect()
        };
        let cells = ep["cells"].as_array().unwrap();
        let replans = usize::try_from(ep["replans"].as_u64().unwrap()).unwrap();
        let maps = on("planning_map");
        assert_eq!(maps.len(), replans + 1, "{method}: a map per replan and the estimate at the goal");
        assert_eq!(on("trajectory").len(), replans + 1, "{method}");
        let poses = on("pose");
        assert_eq!(poses.len(), cells.len(), "{method}: a pose per cell of the trajectory");
        for (k, p) in poses.iter().enumerate() {
            assert_eq!(p["log_time"].as_u64(), Some(k as u64 * 1_000_000_000), "{method}: one second per move");
            assert_eq!(p["sequence"].as_u64(), Some(k as u64), "{method}: each topic counts its own messages");
            assert_eq!(p["schema"], "geometry_msgs/msg/PoseStamped");
            assert_eq!(p["header"]["sec"].as_u64(), Some(k as u64));
        }
        let times: Vec<u64> = maps.iter().map(|m| m["log_time"].as_u64().unwrap()).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{method}: maps in time order");
        // The last trajectory is the whole episode's.
        let last = on("trajectory").last().unwrap()["poses"].as_array().unwrap().len();
        assert_eq!(last, cells.len(), "{method}");
    }
}

/// `measure --bag` on a rosbag2 recording written by the official `mcap` + `mcap-ros2-support`
/// writers (`scripts/write_bag.py`: zstd chunks, BatteryState with a negative discharge current,
/// Odometry, /tf with a second, unrelated transform, Float32 voltage and current, a 3 s gap)
/// gives byte for byte the measurements of `measure --telemetry` on the same drive as CSV, with
/// every power and pose source; a missing topic or a wrong type lists the bag's topics; a
/// truncated bag is refused.
#[test]
fn measure_bag_equals_measure_telemetry_on_the_same_drive() {
    let Some(py) = python_with("numpy, mcap, mcap_ros2, rosbags") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/write_bag.py");
    let out = Command::new(&py).arg(&script).arg(d).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let row = "0,".repeat(19) + "0\n";
    let classes = common::write(d, "classes.csv", row.repeat(10));
    let map = common::raw_ros_map(d, "map", 20, vec![0; 200], 1.0, [3.0, -2.0, 0.0]);
    let measure = |source: &[&str], out_name: &str| -> (std::process::Output, Vec<u8>) {
        let out_path = d.join(out_name);
        let mut args = vec!["measure", "--classes", &classes, "--ros-frame", &map, "--out", out_path.to_str().unwrap()];
        args.extend_from_slice(source);
        let o = common::terrawatt(&args);
        let bytes = std::fs::read(&out_path).unwrap_or_default();
        (o, bytes)
    };
    let csv = d.join("drive.csv");
    let bag = d.join("run.mcap");
    let (o, want) = measure(&["--telemetry", csv.to_str().unwrap()], "csv.csv");
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(String::from_utf8_lossy(&want).lines().count() > 10, "the drive crosses cells");
    let b = bag.to_str().unwrap();
    for (name, source) in [
        ("battery+odom", vec!["--bag", b, "--power-topic", "/battery", "--pose-topic", "/odom"]),
        ("battery+tf", vec!["--bag", b, "--power-topic", "/battery", "--tf", "map,base_link"]),
        ("battery+posestamped", vec!["--bag", b, "--power-topic", "/battery", "--pose-topic", "/pose"]),
        (
            "floats+odom",
            vec!["--bag", b, "--voltage-topic", "/voltage", "--current-topic", "/current", "--pose-topic", "/odom"],
        ),
    ] {
        let (o, got) = measure(&source, &format!("{name}.csv"));
        assert!(o.status.success(), "{name}: {}", common::stderr(&o));
        assert_eq!(
            String::from_utf8_lossy(&got),
            String::from_utf8_lossy(&want),
            "{name}: the bag's measurements differ from the CSV's"
        );
    }
    // The same drive written by rosbags as a rosbag2 directory (metadata.yaml beside the .mcap).
    let dir_bag = d.join("rosbags_run");
    let (o, got) = measure(
        &["--bag", dir_bag.to_str().unwrap(), "--power-topic", "/battery", "--pose-topic", "/odom"],
        "rosbags.csv",
    );
    assert!(o.status.success(), "rosbags: {}", common::stderr(&o));
    assert_eq!(String::from_utf8_lossy(&got), String::from_utf8_lossy(&want), "rosbags' bag differs from the CSV");
    // The log clock stamps the battery 5 ms and the odometry 7 ms after the header: close, not equal.
    let (o, got) =
        measure(&["--bag", b, "--power-topic", "/battery", "--pose-topic", "/odom", "--clock", "log"], "log.csv");
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_ne!(got, want);
    // Errors name what is wrong and list the bag's topics.
    for (source, needle) in [
        (vec!["--bag", b, "--power-topic", "/nope", "--pose-topic", "/odom"], "no topic /nope"),
        (
            vec!["--bag", b, "--power-topic", "/odom", "--pose-topic", "/odom"],
            "topic /odom is nav_msgs/msg/Odometry, not sensor_msgs/msg/BatteryState",
        ),
        (vec!["--bag", b, "--power-topic", "/battery", "--tf", "map,wheel"], "no map → wheel transform"),
    ] {
        let (o, _) = measure(&source, "bad.csv");
        assert_eq!(o.status.code(), Some(1), "{source:?}");
        let err = common::stderr(&o);
        assert!(err.contains(needle), "{source:?}: {err}");
        assert!(err.contains("/battery (sensor_msgs/msg/BatteryState)"), "the topics are listed: {err}");
    }
    // Topics that exist but carry no message.
    let empty = d.join("empty.mcap");
    let (o, _) =
        measure(&["--bag", empty.to_str().unwrap(), "--power-topic", "/battery", "--pose-topic", "/odom"], "bad.csv");
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("no power samples on /battery"), "{}", common::stderr(&o));
    let bytes = std::fs::read(&bag).unwrap();
    let cut = common::write(d, "cut.mcap", &bytes[..bytes.len() / 2]);
    let (o, _) = measure(&["--bag", &cut, "--power-topic", "/battery", "--pose-topic", "/odom"], "bad.csv");
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("cut.mcap"), "{}", common::stderr(&o));
    // A record declaring 10 GB is refused before anything is allocated for it: the first record
    // (after the 8-byte magic and its 1-byte opcode) gets a length of 10^10.
    let mut huge = bytes.clone();
    huge[9..17].copy_from_slice(&10_000_000_000u64.to_le_bytes());
    let huge = common::write(d, "huge.mcap", &huge);
    let (o, _) = measure(&["--bag", &huge, "--power-topic", "/battery", "--pose-topic", "/odom"], "bad.csv");
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("huge.mcap"), "{}", common::stderr(&o));
    // rosbag2's SQLite storage: refused with the conversion.
    let db = common::write(d, "run.db3", b"SQLite format 3\0rest of a database");
    let (o, _) = measure(&["--bag", &db, "--power-topic", "/battery", "--pose-topic", "/odom"], "bad.csv");
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stderr(&o).contains("ros2 bag convert"), "{}", common::stderr(&o));
    // The same world frame as a GeoTIFF's CRS (top-left corner at (3, 8), 1 m pixels): the same
    // measurements, up to rounding in the conversion.
    let dem = d.join("dem.tif");
    {
        use tiff::encoder::{TiffEncoder, colortype};
        use tiff::tags::Tag;
        let mut enc = TiffEncoder::new(std::fs::File::create(&dem).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(20, 10).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[1.0f64, 1.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, 3.0, 8.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 3072, 0, 1, 32615][..]).unwrap();
        img.write_data(&[0.0f32; 200]).unwrap();
    }
    let geo_out = d.join("geo.csv");
    let o = common::terrawatt(&[
        "measure",
        "--classes",
        &classes,
        "--geo-frame",
        dem.to_str().unwrap(),
        "--bag",
        b,
        "--power-topic",
        "/battery",
        "--pose-topic",
        "/odom",
        "--out",
        geo_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let rows = |text: &str| -> Vec<(String, String, f64)> {
        text.lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].to_owned(), f[1].to_owned(), f[2].parse().unwrap())
            })
            .collect()
    };
    let (a, b2) = (rows(&std::fs::read_to_string(&geo_out).unwrap()), rows(&String::from_utf8_lossy(&want)));
    assert_eq!(a.len(), b2.len());
    for (p, q) in a.iter().zip(&b2) {
        assert_eq!((&p.0, &p.1), (&q.0, &q.1));
        assert!((p.2 - q.2).abs() <= 1e-9 * q.2.abs(), "{p:?} vs {q:?}");
    }
    // A bag needs its world frame.
    let o = common::terrawatt(&[
        "measure",
        "--classes",
        &classes,
        "--bag",
        b,
        "--power-topic",
        "/battery",
        "--pose-topic",
        "/odom",
        "--out",
        d.join("x.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "clap refuses --bag without --ros-frame");
}

/// docs/ros2.md's walk, end to end: a rosbag2 recording (written by `rosbags`, as `ros2 bag
/// record` lays it out) → `measure --bag` → `estimate --nav2 --mcap` → `plan --mcap`; the Nav2 map
/// read as map_server does, the MCAPs decoded by the official packages.
#[test]
fn ros2_walk_from_a_bag_to_nav2_and_foxglove() {
    let Some(py) = python_with("numpy, yaml, PIL, mcap, mcap_ros2, rosbags") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |script: &str, args: &[&std::ffi::OsStr]| -> Vec<u8> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts").join(script);
        let out = Command::new(&py).arg(&path).args(args).output().unwrap();
        assert!(out.status.success(), "{script}: {}", String::from_utf8_lossy(&out.stderr));
        out.stdout
    };
    run("write_bag.py", &[d.as_os_str()]);
    // A two-class map in the bag's world frame: class 0 on the left half, class 1 on the right.
    let mut pixels = Vec::new();
    for _y in 0..10 {
        for x in 0..20u8 {
            pixels.push(if x < 10 { 0 } else { 1 });
        }
    }
    let classes = common::raw_ros_map(d, "classes", 20, pixels, 1.0, [3.0, -2.0, 0.0]);
    let p = |n: &str| d.join(n).to_string_lossy().into_owned();
    let ok = |args: &[&str]| {
        let o = common::terrawatt(args);
        assert!(o.status.success(), "{args:?}: {}", common::stderr(&o));
        o
    };
    ok(&[
        "measure",
        "--bag",
        &p("rosbags_run"),
        "--power-topic",
        "/battery",
        "--pose-topic",
        "/odom",
        "--classes",
        &classes,
        "--ros-frame",
        &classes,
        "--out",
        &p("measured.csv"),
    ]);
    let gp = common::write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 5.0, default: (mean: 100.0, signal_std: 40.0, length_scale_m: 4.0, offset_std: 30.0), classes: {})",
    );
    ok(&[
        "estimate",
        "--classes",
        &classes,
        "--measurements",
        &p("measured.csv"),
        "--gp",
        &gp,
        "--out",
        &p("estimate.csv"),
        "--mean-grid",
        &p("mean.csv"),
        "--nav2",
        &p("nav2"),
        "--mcap",
        &p("estimate.mcap"),
    ]);
    let plan = ok(&[
        "plan",
        "--energy",
        &p("mean.csv"),
        "--from",
        "0,9",
        "--to",
        "19,0",
        "--ros-frame",
        &classes,
        "--mcap",
        &p("plan.mcap"),
    ]);
    // Nav2 loads the energy map: 20 × 10 at the class map's origin, costs from 0 up.
    let nav2: serde_json::Value =
        serde_json::from_slice(&run("read_nav2.py", &[d.join("nav2/energy.yaml").as_os_str()])).unwrap();
    assert_eq!((nav2["width"].as_u64(), nav2["height"].as_u64()), (Some(20), Some(10)));
    assert_eq!(nav2["origin"], serde_json::json!([3.0, -2.0, 0.0]));
    let costs: Vec<i64> = nav2["costs"].as_array().unwrap().iter().map(|c| c.as_i64().unwrap()).collect();
    assert!(costs.iter().all(|&c| (0..=251).contains(&c)) && costs.contains(&0) && costs.contains(&251), "{costs:?}");
    // Foxglove opens the estimate and the plan.
    let est: serde_json::Value =
        serde_json::from_slice(&run("read_mcap.py", &[d.join("estimate.mcap").as_os_str()])).unwrap();
    let topics: Vec<&str> = est["messages"].as_array().unwrap().iter().map(|m| m["topic"].as_str().unwrap()).collect();
    assert_eq!(topics, ["/terrawatt/energy_mean", "/terrawatt/energy_std", "/terrawatt/grid_map"]);
    let pl: serde_json::Value =
        serde_json::from_slice(&run("read_mcap.py", &[d.join("plan.mcap").as_os_str()])).unwrap();
    let planned: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    let poses = pl["messages"][1]["poses"].as_array().unwrap();
    assert_eq!(poses.len(), planned["cells"].as_array().unwrap().len());
    // The path starts at cell (0, 9)'s centre in the world frame: (3.5, -1.5).
    assert_eq!(poses[0]["position"], serde_json::json!([3.5, -1.5, 0.0]));
}
