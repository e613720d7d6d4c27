#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::float_cmp,
    reason = "tests; parsed values are compared exactly"
)]
//! ROS map_server maps: thresholds, negate, origin and resolution; malformed files rejected.

use std::path::{Path, PathBuf};

use terrawatt_terrain::ros_map::{FREE, OCCUPIED, UNKNOWN};
use terrawatt_terrain::{Cell, Point, read_class_map, read_ros_map};

/// A binary PGM (P5) written by hand: the format is three header fields and the bytes.
fn pgm(dir: &Path, name: &str, w: usize, h: usize, pixels: &[u8]) -> PathBuf {
    let mut bytes = format!("P5\n# written by the test\n{w} {h}\n255\n").into_bytes();
    bytes.extend_from_slice(pixels);
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn yaml(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("map.yaml");
    std::fs::write(&p, text).unwrap();
    p
}

const STANDARD: &str = "image: map.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

#[test]
fn thresholds_classify_like_map_server() {
    let dir = tempfile::tempdir().unwrap();
    // Gray values and their occupancy p = (255 - v)/255: 254 → 0.004 free, 205 → 0.196 (not
    // below free_thresh: unknown), 206 → 0.192 free, 89 → 0.651 occupied, 90 → 0.647 unknown, 0
    // occupied.
    pgm(dir.path(), "map.pgm", 6, 1, &[254, 205, 206, 89, 90, 0]);
    let m = read_ros_map(&yaml(dir.path(), STANDARD)).unwrap();
    assert_eq!(m.classes.as_slice(), &[FREE, UNKNOWN, FREE, OCCUPIED, UNKNOWN, OCCUPIED]);
    assert_eq!(m.resolution_m, 0.05);
    assert_eq!(m.origin, (-1.0, 2.0, 0.0));
    // negate: p = v/255.
    let m = read_ros_map(&yaml(dir.path(), &STANDARD.replace("negate: 0", "negate: 1"))).unwrap();
    assert_eq!(m.classes.as_slice(), &[OCCUPIED, OCCUPIED, OCCUPIED, UNKNOWN, UNKNOWN, FREE]);
    // Other thresholds move the boundaries: with free_thresh 0.5, 205 (p 0.196) becomes free and
    // 90 (p 0.647) stays unknown.
    let m = read_ros_map(&yaml(dir.path(), &STANDARD.replace("free_thresh: 0.196", "free_thresh: 0.5"))).unwrap();
    assert_eq!(m.classes.as_slice(), &[FREE, FREE, FREE, OCCUPIED, UNKNOWN, OCCUPIED]);
    // read_class_map dispatches on the extension.
    assert_eq!(read_class_map(&dir.path().join("map.yaml"), None).unwrap(), m.classes);
}

#[test]
fn origin_and_resolution_place_the_image_in_the_world() {
    let dir = tempfile::tempdir().unwrap();
    // 4 × 3 pixels; the top-right pixel is occupied.
    let mut px = vec![254u8; 12];
    px[3] = 0;
    pgm(dir.path(), "map.pgm", 4, 3, &px);
    let m = read_ros_map(&yaml(dir.path(), STANDARD)).unwrap();
    assert_eq!(m.classes[Cell::new(3, 0)], OCCUPIED);
    // The origin is the lower-left corner of the image: map frame (0, 3·0.05).
    let frame = m.frame().unwrap();
    let to_map = |wx: f64, wy: f64| {
        let p = frame.to_map(Point::new(wx, wy));
        (p.x, p.y)
    };
    let to_world = |x: f64, y: f64| {
        let p = frame.to_world(Point::new(x, y));
        (p.x, p.y)
    };
    let (x, y) = to_map(-1.0, 2.0);
    assert!(x.abs() < 1e-12 && (y - 0.15).abs() < 1e-12, "({x}, {y})");
    // The centre of the top-right pixel (3, 0): map (0.175, 0.025); world (-1 + 0.175, 2 + 0.125).
    let (wx, wy) = to_world(0.175, 0.025);
    assert!((wx + 0.825).abs() < 1e-12 && (wy - 2.125).abs() < 1e-12, "({wx}, {wy})");
    // Yaw rotates about the origin; the two conversions stay inverse.
    let m = read_ros_map(&yaml(dir.path(), &STANDARD.replace("[-1.0, 2.0, 0.0]", "[0.5, -0.25, 0.7]"))).unwrap();
    let frame = m.frame().unwrap();
    let w = frame.to_world(Point::new(0.11, 0.07));
    let (x, y) = (frame.to_map(w).x, frame.to_map(w).y);
    assert!((x - 0.11).abs() < 1e-12 && (y - 0.07).abs() < 1e-12);
    // A 90° yaw: the image's x axis points along world y.
    let m =
        read_ros_map(&yaml(dir.path(), &STANDARD.replace("[-1.0, 2.0, 0.0]", "[0, 0, 1.5707963267948966]"))).unwrap();
    let w = m.frame().unwrap().to_world(Point::new(0.2, 0.15));
    let (wx, wy) = (w.x, w.y);
    assert!(wx.abs() < 1e-12 && (wy - 0.2).abs() < 1e-12, "({wx}, {wy})");
}

#[test]
fn an_integer_resolution_and_a_colour_png_image() {
    let dir = tempfile::tempdir().unwrap();
    // RGB: map_server averages the channels. (255, 255, 0) → mean 170, p 0.333: unknown.
    let img = image::RgbImage::from_raw(2, 1, vec![255, 255, 255, 255, 255, 0]).unwrap();
    img.save(dir.path().join("map.png")).unwrap();
    let text = "image: map.png\nresolution: 1\norigin: [0, 0, 0]\n";
    let m = read_ros_map(&yaml(dir.path(), text)).unwrap();
    assert_eq!(m.classes.as_slice(), &[FREE, UNKNOWN]);
    assert_eq!(m.resolution_m, 1.0);
}

#[test]
fn malformed_maps_are_rejected_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    pgm(dir.path(), "map.pgm", 2, 2, &[0, 0, 254, 254]);
    let cases = [
        ("image: map.pgm\nresolution: [0.05\n", "not valid YAML"),
        ("", "empty"),
        ("- 1\n- 2\n", "not a mapping"),
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "`image` is missing"),
        ("image: map.pgm\norigin: [0, 0, 0]\n", "`resolution` is missing"),
        ("image: map.pgm\nresolution: -0.05\norigin: [0, 0, 0]\n", "must be > 0"),
        ("image: map.pgm\nresolution: fine\norigin: [0, 0, 0]\n", "`resolution` must be a finite number"),
        ("image: map.pgm\nresolution: .nan\norigin: [0, 0, 0]\n", "`resolution` must be a finite number"),
        ("image: map.pgm\nresolution: 0.05\norigin: [0, 0]\n", "[x, y, yaw]"),
        ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n", "`negate` must be 0 or 1"),
        ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", "thresholds must satisfy"),
        ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n", "not one of trinary, scale, raw"),
        ("a: &x [1, 2]\nb: *x\nimage: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "aliases"),
        ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "missing.pgm"),
        ("image: 12\nresolution: 0.05\norigin: [0, 0, 0]\n", "`image` must be a file name"),
    ];
    for (text, want) in cases {
        let p = yaml(dir.path(), text);
        let err = read_ros_map(&p).expect_err(text).to_string();
        assert!(err.contains(want), "{text:?}: {err}");
        assert!(err.contains("map.yaml") || err.contains("missing.pgm"), "{err}");
    }
    // A truncated image.
    std::fs::write(dir.path().join("bad.pgm"), b"P5\n4 4\n255\n\x00\x00").unwrap();
    let err = read_ros_map(&yaml(dir.path(), "image: bad.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")).unwrap_err();
    assert!(err.to_string().contains("cannot be decoded"), "{err}");
}

#[test]
fn billion_laughs_is_refused_before_expanding() {
    let dir = tempfile::tempdir().unwrap();
    let mut text =
        String::from("a0: &a0 [\"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\"]\n");
    for i in 1..12 {
        let refs: Vec<String> = (0..9).map(|_| format!("*a{}", i - 1)).collect();
        text.push_str(&format!("a{i}: &a{i} [{}]\n", refs.join(", ")));
    }
    let t0 = std::time::Instant::now();
    let err = read_ros_map(&yaml(dir.path(), &text)).unwrap_err().to_string();
    assert!(err.contains("aliases"), "{err}");
    assert!(t0.elapsed().as_secs() < 5);
}

/// An 8-bit PNG map image written with the image crate.
fn png(dir: &Path, name: &str, img: image::DynamicImage) {
    img.save(dir.join(name)).unwrap();
}

#[test]
fn scale_and_raw_modes_give_the_occupancy_grid_values() {
    let dir = tempfile::tempdir().unwrap();
    // Gray 254 (p 0.004), 205 (p 0.196), 128 (p 0.498), 89 (p 0.651), 0 (p 1).
    pgm(dir.path(), "map.pgm", 5, 1, &[254, 205, 128, 89, 0]);
    let base = "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let m = read_ros_map(&yaml(dir.path(), &format!("{base}mode: scale\n"))).unwrap();
    // 205: p = 50/255 = 0.19608 > 0.196 → rint((0.19608 − 0.196)/0.454·100) = 0; 128: p =
    // 127/255 → rint(66.54) = 67.
    let v: Vec<u16> = m.classes.as_slice().iter().map(|c| c.0).collect();
    assert_eq!(v, [0, 0, 67, 100, 100]);
    assert_eq!(m.mode, terrawatt_terrain::RosMapMode::Scale);
    // raw: the stored value, 0–100, else unknown (255).
    pgm(dir.path(), "raw.pgm", 4, 1, &[0, 37, 100, 101]);
    let m =
        read_ros_map(&yaml(dir.path(), "image: raw.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: raw\n")).unwrap();
    let v: Vec<u16> = m.classes.as_slice().iter().map(|c| c.0).collect();
    assert_eq!(v, [0, 37, 100, 255]);
    // scale: a translucent pixel is unknown.
    let rgba = image::RgbaImage::from_raw(2, 1, vec![0, 0, 0, 255, 0, 0, 0, 128]).unwrap();
    png(dir.path(), "a.png", rgba.into());
    let m =
        read_ros_map(&yaml(dir.path(), "image: a.png\nresolution: 0.05\norigin: [0, 0, 0]\nmode: scale\n")).unwrap();
    assert_eq!(m.classes.as_slice(), &[terrawatt_terrain::ClassId(100), terrawatt_terrain::ros_map::SCALED_UNKNOWN]);
}

#[test]
fn alpha_is_averaged_in_trinary_mode_like_map_server() {
    let dir = tempfile::tempdir().unwrap();
    // White but fully transparent: shade (255·3 + 0)/4/255 = 0.75, p = 0.25 → unknown (not
    // free, as ignoring alpha would say). Opaque white: free. Transparent black: shade 0 → p 1
    // occupied.
    let rgba = image::RgbaImage::from_raw(3, 1, vec![255, 255, 255, 0, 255, 255, 255, 255, 0, 0, 0, 0]).unwrap();
    png(dir.path(), "m.png", rgba.into());
    let m = read_ros_map(&yaml(dir.path(), "image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\n")).unwrap();
    assert_eq!(m.classes.as_slice(), &[UNKNOWN, FREE, OCCUPIED]);
}
