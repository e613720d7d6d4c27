//! Helpers shared by the CLI's test modules: running the program (optionally under a memory
//! limit and a time limit), writing input files, and checking what every command promises.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The program's path.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_terrawatt")
}

/// Runs `terrawatt args…` and waits.
pub fn terrawatt(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("the binary runs")
}

/// Runs `terrawatt args…` with its address space limited to `mem_mb` MB (`ulimit -v`) and
/// killed after `timeout`; returns the output and whether it was killed.
pub fn terrawatt_limited(args: &[&str], mem_mb: u64, timeout: Duration) -> (Output, bool) {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!("ulimit -v {}; exec \"$0\" \"$@\"", mem_mb * 1024))
        .arg(bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("sh runs");
    let t0 = Instant::now();
    let mut killed = false;
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            killed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    (child.wait_with_output().expect("output"), killed)
}

/// A fixture's path.
pub fn fixture(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures").join(rel).to_string_lossy().into_owned()
}

/// Writes a file and returns its path as a string.
pub fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> String {
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p.to_string_lossy().into_owned()
}

/// `dir/name` as a string.
pub fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

/// The standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts a failure the way every command must fail: exit 1, one paragraph naming `needle`
/// (one line after `error: `), no panic, no Debug formatting or OS error numbers.
pub fn assert_clean_failure(out: &Output, needle: &str, args: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(1), "{args:?}: exit {:?}, stderr: {err}", out.status);
    assert!(err.contains(needle), "{args:?}: stderr lacks {needle:?}:\n{err}");
    assert_one_paragraph(&err, args);
}

/// A command's error output is one `error: …` line (notes may come before it).
pub fn assert_one_paragraph(err: &str, args: &[&str]) {
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{args:?} panicked:\n{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: one error line expected:\n{err}");
    let other: Vec<&str> = err.lines().filter(|l| !l.starts_with("error: ") && !l.starts_with("note: ")).collect();
    assert!(other.is_empty(), "{args:?}: lines besides the error and notes: {other:?}");
    let line = errors[0];
    assert!(!line.contains("os error"), "{args:?}: OS error number in {line}");
    assert!(!line.contains(".terrawatt-"), "{args:?}: a temporary path in {line}");
    for debug in ["Discriminant(", "ChunkType {", "Some(", "Kind(", "{ kind:"] {
        assert!(!line.contains(debug), "{args:?}: Debug formatting in {line}");
    }
    assert!(line.len() < 2000, "{args:?}: a {}-character message", line.len());
}

/// The files in `dir` (names), sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// Checks a GeoJSON text against the rules of RFC 7946 that terrawatt's output can break: a
/// FeatureCollection of Features, each with a geometry whose coordinates are positions of two
/// or three finite numbers; a LineString has at least two positions; properties an object or
/// null.
pub fn validate_geojson(text: &str) -> Result<(), String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    if v["type"] != "FeatureCollection" {
        return Err(format!("type is {}, not FeatureCollection", v["type"]));
    }
    let features = v["features"].as_array().ok_or("features is not an array")?;
    for f in features {
        if f["type"] != "Feature" {
            return Err(format!("a feature's type is {}", f["type"]));
        }
        if !(f["properties"].is_object() || f["properties"].is_null()) {
            return Err("properties must be an object or null".into());
        }
        let g = &f["geometry"];
        let position = |p: &serde_json::Value| -> Result<(), String> {
            let a = p.as_array().ok_or("a position is not an array")?;
            if !(2..=3).contains(&a.len()) || !a.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)) {
                return Err(format!("{p} is not a position of 2 or 3 finite numbers"));
            }
            Ok(())
        };
        match g["type"].as_str() {
            Some("Point") => position(&g["coordinates"])?,
            Some("LineString") => {
                let c = g["coordinates"].as_array().ok_or("LineString coordinates is not an array")?;
                if c.len() < 2 {
                    return Err(format!("a LineString of {} positions (RFC 7946 §3.1.4 needs two or more)", c.len()));
                }
                c.iter().try_for_each(position)?;
            }
            other => return Err(format!("geometry type {other:?}")),
        }
    }
    Ok(())
}

/// Writes a map_server map in raw mode: `NAME.pgm` of `pixels` (`width` per row, row 0 at the
/// top) and `NAME.yaml` with `resolution` and `origin` `[x, y, yaw]`; returns the YAML's path.
pub fn raw_ros_map(dir: &Path, name: &str, width: u32, pixels: Vec<u8>, resolution: f64, origin: [f64; 3]) -> String {
    let height = u32::try_from(pixels.len()).unwrap() / width;
    image::GrayImage::from_raw(width, height, pixels).unwrap().save(dir.join(format!("{name}.pgm"))).unwrap();
    write(
        dir,
        &format!("{name}.yaml"),
        format!(
            "image: {name}.pgm\nmode: raw\nresolution: {resolution:?}\norigin: [{:?}, {:?}, {:?}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
            origin[0], origin[1], origin[2]
        ),
    )
}

/// A Python that imports `modules` (`TERRAWATT_PYTHON`, else `python3`), or `None` with a
/// message: then the test is skipped, unless `TERRAWATT_REQUIRE_PYTHON` is set (as `.ci/run`
/// sets it), which makes a missing package a failure.
pub fn python_with(modules: &str) -> Option<String> {
    let candidate = std::env::var("TERRAWATT_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok =
        Command::new(&candidate).args(["-c", &format!("import {modules}")]).output().is_ok_and(|o| o.status.success());
    if ok {
        return Some(candidate);
    }
    assert!(
        std::env::var_os("TERRAWATT_REQUIRE_PYTHON").is_none(),
        "TERRAWATT_REQUIRE_PYTHON is set but {candidate} cannot import {modules}"
    );
    eprintln!("skipped: no Python that imports {modules} (set TERRAWATT_PYTHON)");
    None
}

/// The command's stdout as one JSON object, after checking it succeeded.
pub fn json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "exit {:?}, stderr: {}", out.status, String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Fails the test with the command's stderr unless it succeeded.
pub fn ok(out: &Output) {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `a` and `b` agree within `rel` relative to the larger (and `rel` absolute near 0): the one
/// float comparison of the CLI tests.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}
