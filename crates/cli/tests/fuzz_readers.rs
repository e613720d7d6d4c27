//! The robustness suite's readers half (docs/robustness.md): every reader is fed seeded random
//! mutations of a valid input — bytes flipped, set, inserted, deleted, truncated, duplicated,
//! and tokens that broke readers before (`nan`, `1e308`, YAML aliases, huge dimensions) — and
//! must return `Ok` or an error whose message is one paragraph (one line, no Debug formatting),
//! never panic. The seed is fixed, so CI runs the same cases every time; the case counts keep
//! the whole file under ten seconds.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use std::path::Path;

use crate::mutation;

use proptest::prelude::*;
use proptest::test_runner::TestRunner;

/// Runs `check` on `cases` mutations of `base` with a fixed seed.
fn fuzz(name: &str, cases: u32, base: &[u8], check: impl Fn(&[u8]) -> Result<(), String>) {
    let mut runner = TestRunner::new(mutation::config(cases, 0x07e5_5a11));
    let result = runner.run(&mutation::mutations(4), |ops| {
        let bytes = mutation::mutate(base, &ops);
        check(&bytes).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

/// An error message must be one paragraph: one line (once the control characters that a file
/// name or a quoted value may hold are escaped, as the command-line program prints it), no
/// Debug formatting, not huge.
fn one_paragraph(message: &str) -> Result<(), String> {
    let message = &terrawatt_outputs::one_line(message);
    if message.trim().is_empty() {
        return Err("an empty error message".into());
    }
    if message.contains('\n') {
        return Err(format!("a message of several lines: {message:?}"));
    }
    for debug in ["Discriminant(", "ChunkType {", "Some(", "{ kind:", "Kind("] {
        if message.contains(debug) {
            return Err(format!("Debug formatting in {message:?}"));
        }
    }
    if message.len() > 2000 {
        return Err(format!("a {}-character message", message.len()));
    }
    Ok(())
}

fn outcome<T, E: std::fmt::Display>(r: Result<T, E>) -> Result<(), String> {
    match r {
        Ok(_) => Ok(()),
        Err(e) => one_paragraph(&e.to_string()),
    }
}

fn outcome_anyhow<T>(r: anyhow::Result<T>) -> Result<(), String> {
    match r {
        Ok(_) => Ok(()),
        Err(e) => one_paragraph(&format!("{e:#}")),
    }
}

fn png_bytes(img: image::DynamicImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn csv_grids() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("g.csv");
    let base = b"1.000000000000000000e+00,2.5,inf\n# comment\n3,4,5\n6 , 7 , 8\n";
    fuzz("csv grid", 1200, base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome(terrawatt_terrain::read_csv_grid(&p, terrawatt_terrain::parse_number))?;
        outcome(terrawatt_terrain::read_class_csv(&p))?;
        outcome(terrawatt_terrain::read_elevation_csv(&p))?;
        outcome(terrawatt_energy::EnergyGrid::read_csv(&p))
    });
    let base = b"1 2 3\n4 5 6\n";
    fuzz("whitespace grid", 600, base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome(terrawatt_terrain::read_class_csv(&p))
    });
}

#[test]
fn png_masks_and_palettes() {
    let dir = tempfile::tempdir().unwrap();
    let palette_path = dir.path().join("palette.csv");
    let base = b"class,name,r,g,b\n0,grass,0,128,0\n1,dirt,150,100,50\n";
    fuzz("palette", 900, base, |bytes| {
        std::fs::write(&palette_path, bytes).unwrap();
        outcome(terrawatt_terrain::Palette::read(&palette_path))
    });
    std::fs::write(&palette_path, base).unwrap();
    let palette = terrawatt_terrain::Palette::read(&palette_path).unwrap();
    let gray = png_bytes(image::GrayImage::from_raw(4, 3, (0..12).collect()).unwrap().into());
    let rgb = png_bytes(image::RgbImage::from_raw(2, 1, vec![0, 128, 0, 150, 100, 50]).unwrap().into());
    for (name, base) in [("gray png", gray), ("rgb png", rgb)] {
        fuzz(name, 900, &base, |bytes| {
            outcome(terrawatt_terrain::decode_class_png(bytes, Path::new("m.png"), None))?;
            outcome(terrawatt_terrain::decode_class_png(bytes, Path::new("m.png"), Some(&palette)))
        });
    }
}

#[test]
fn ros_maps() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("map.yaml");
    let pgm = dir.path().join("map.pgm");
    let pgm_base = {
        let mut b = b"P5\n3 2\n255\n".to_vec();
        b.extend_from_slice(&[0, 128, 254, 205, 90, 255]);
        b
    };
    let yaml_base = b"image: map.pgm\nmode: trinary\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    std::fs::write(&pgm, &pgm_base).unwrap();
    fuzz("ros yaml", 1200, yaml_base, |bytes| {
        std::fs::write(&yaml, bytes).unwrap();
        outcome(terrawatt_terrain::read_ros_map(&yaml))
    });
    std::fs::write(&yaml, yaml_base).unwrap();
    fuzz("ros pgm", 900, &pgm_base, |bytes| {
        std::fs::write(&pgm, bytes).unwrap();
        outcome(terrawatt_terrain::read_ros_map(&yaml))
    });
}

#[test]
fn geotiffs() {
    use tiff::encoder::{TiffEncoder, colortype};
    use tiff::tags::Tag;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dem.tif");
    {
        let mut enc = TiffEncoder::new(std::fs::File::create(&p).unwrap()).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(4, 3).unwrap();
        img.encoder().write_tag(Tag::ModelPixelScaleTag, &[0.5f64, 0.5, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::ModelTiepointTag, &[0.0f64, 0.0, 0.0, 480_000.0, 4_980_000.0, 0.0][..]).unwrap();
        img.encoder().write_tag(Tag::GeoKeyDirectoryTag, &[1u16, 1, 0, 1, 3072, 0, 1, 32615][..]).unwrap();
        img.encoder().write_tag(Tag::GdalNodata, "-9999").unwrap();
        img.write_data(&[1.0f32, 2.0, -9999.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0]).unwrap();
    }
    let base = std::fs::read(&p).unwrap();
    fuzz("geotiff", 1200, &base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome(terrawatt_terrain::read_elevation(&p))
    });
}

#[test]
fn measurements_and_robot_logs() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.csv");
    fuzz("measurements", 900, b"x,y,energy\n0,0,40.5\n2,1,-3\n1,1,1e3\n", |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome(terrawatt_energy::read_measurements_csv(&p, 3, 2))
    });
    let base = b"t_s,x_m,y_m,voltage_v,current_a,extra\n0,0.5,0.5,24,2,x\n0.5,1.0,0.6,24.1,2.1,y\n1.0,1.7,0.9,23.9,1.9,z\n3.5,2.6,1.4,24,2,w\n";
    let opts = terrawatt_energy::telemetry::TelemetryOptions {
        cell_size_m: 1.0,
        width: 3,
        height: 2,
        max_gap_s: 2.0,
        min_distance_m: 0.1,
        gravity: None,
    };
    fuzz("robot log", 1200, base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        match terrawatt_energy::telemetry::read_telemetry_csv(&p) {
            Ok(samples) => outcome(terrawatt_energy::telemetry::measurements_from_telemetry(&samples, &opts)),
            Err(e) => one_paragraph(&e.to_string()),
        }
    });
}

#[test]
fn gp_configs() {
    let base = b"(\n    kernel: PerClass,\n    noise_std: 1.0,\n    default: (mean: 40.0, signal_std: 5.0, length_scale_m: 10.0, offset_std: 0.0),\n    classes: { 2: (mean: 45.0, signal_std: 3.0, length_scale_m: 8.0) },\n)\n";
    fuzz("gp ron", 1500, base, |bytes| {
        let Ok(text) = std::str::from_utf8(bytes) else { return Ok(()) };
        outcome(terrawatt_nav::GpConfig::from_ron_str(text))
    });
    // Deep nesting does not overflow the stack.
    let deep = format!("{}{}", "(".repeat(100_000), ")".repeat(100_000));
    assert!(terrawatt_nav::GpConfig::from_ron_str(&deep).is_err());
}

#[test]
fn scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("classes.csv"), "0,0,0,1\n0,1,1,1\n0,0,1,1\n").unwrap();
    std::fs::write(d.join("energy.csv"), "40,40,40,60\n40,60,60,60\n40,40,60,60\n").unwrap();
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
    let p = d.join("s.ron");
    fuzz("scenario ron", 900, base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome_anyhow(terrawatt_experiments::Scenario::load(&p))
    });
    let generated = String::from_utf8(base.to_vec()).unwrap().replace(
        r#"truth_energy: "energy.csv","#,
        "truth_energy: (levels: {0: 40.0, 1: 60.0}, variation: 0.1, length_scale_m: 6.0, seed: 3),",
    );
    fuzz("scenario with a generated truth", 600, generated.as_bytes(), |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome_anyhow(terrawatt_experiments::Scenario::load(&p))
    });
    std::fs::write(&p, base).unwrap();
    let classes = std::fs::read(d.join("classes.csv")).unwrap();
    fuzz("a scenario's class grid", 600, &classes, |bytes| {
        std::fs::write(d.join("classes.csv"), bytes).unwrap();
        outcome_anyhow(terrawatt_experiments::Scenario::load(&p))
    });
}

#[test]
fn field_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/field");
    let dir = tempfile::tempdir().unwrap();
    for f in ["segmentation.png", "palette.csv", "elevation.csv"] {
        std::fs::copy(root.join(f), dir.path().join(f)).unwrap();
    }
    let base = std::fs::read(root.join("field.ron")).unwrap();
    let p = dir.path().join("field.ron");
    fuzz("field ron", 180, &base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        outcome_anyhow(terrawatt_experiments::field::Field::load(&p))
    });
}

#[test]
fn study_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("episodes.csv");
    let base = b"preset,family,seed,size,method,energy_j,optimal_j,ratio,length_m,replans,measured_cells\ninformative,voronoi,0,32,ours,100.5,100,1.005,40.2,5,44\ninformative,voronoi,0,32,optimal,100,100,1,39.9,1,0\n";
    fuzz("episodes.csv", 900, base, |bytes| {
        std::fs::write(&p, bytes).unwrap();
        match terrawatt_studies::study::read_episodes(&p) {
            Ok(rows) => outcome_anyhow(
                terrawatt_studies::study::merge_rows(rows).map(|r| terrawatt_studies::study::summary_markdown(&r)),
            ),
            Err(e) => one_paragraph(&format!("{e:#}")),
        }
    });
}
