//! numpy arrays in and out, checked with numpy itself (`scripts/numpy_files.py`): what numpy
//! writes (`np.save` in Fortran order and big-endian float32, `np.savez_compressed`) plans and
//! estimates exactly as the same grids in CSV, and what terrawatt writes (`--mean-grid *.npy`,
//! `--npz`) numpy reads back bit for bit.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use common::{python_with, stderr, terrawatt};

fn run_ok(args: &[&str]) -> Output {
    let out = terrawatt(args);
    assert!(out.status.success(), "terrawatt {}: {}", args.join(" "), stderr(&out));
    out
}

fn script(py: &str, mode: &str, dir: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/numpy_files.py");
    let out = Command::new(py).arg(&script).arg(mode).arg(dir).output().unwrap();
    assert!(out.status.success(), "numpy_files.py {mode}: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn numpy_arrays_plan_and_estimate_as_their_csv_and_come_back_bit_for_bit() {
    let Some(py) = python_with("numpy") else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = |name: &str| d.join(name).to_string_lossy().into_owned();
    script(&py, "write", d);

    // plan: the same path, energy and output file from the .npy as from the CSV.
    let plan = |energy: &str, out: &str| {
        let stdout = run_ok(&["plan", "--energy", energy, "--from", "0,0", "--to", "8,6", "--out", out]).stdout;
        (stdout, std::fs::read(out).unwrap())
    };
    let from_csv = plan(&f("energy.csv"), &f("p-csv.csv"));
    assert_eq!(plan(&f("energy.npy"), &f("p-npy.csv")), from_csv);

    // estimate: classes from a Fortran-order uint8 .npy, an int64 .npz member and CSV agree.
    let gp = common::write(
        d,
        "gp.ron",
        "(kernel: PerClass, noise_std: 2.0, default: (mean: 30.0, signal_std: 6.0, length_scale_m: 2.0, offset_std: 0.0))",
    );
    let measurements = f("m.csv");
    let estimate = |classes: &str, out: &str, extra: &[&str]| {
        let mut args =
            vec!["estimate", "--classes", classes, "--measurements", &measurements, "--gp", &gp, "--out", out];
        args.extend_from_slice(extra);
        run_ok(&args);
        std::fs::read(out).unwrap()
    };
    let est_csv = estimate(&f("classes.csv"), &f("est-csv.csv"), &[]);
    assert_eq!(estimate(&f("scene.npz"), &f("est-npz.csv"), &[]), est_csv);
    let (mean_npy, mean_csv, npz) = (f("mean.npy"), f("mean.csv"), f("est.npz"));
    let written =
        estimate(&f("classes.npy"), &f("est.csv"), &["--impassable", "2", "--mean-grid", &mean_npy, "--npz", &npz]);
    assert_eq!(written, est_csv);
    estimate(&f("classes.npy"), &f("est-again.csv"), &["--impassable", "2", "--mean-grid", &mean_csv]);
    script(&py, "check", d);

    // The estimate's arrays are energy grids for plan: .npz member energy_j_per_m = the .npy.
    let a = plan(&npz, &f("p-est-npz.csv"));
    let b = plan(&mean_npy, &f("p-est-npy.csv"));
    let c = plan(&mean_csv, &f("p-est-csv.csv"));
    assert_eq!(a, b);
    assert_eq!(b, c);
}
