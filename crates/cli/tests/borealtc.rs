//! `terrawatt data borealtc` on the real BorealTC logs (the repository's `data/borealtc`)
//! regenerates `results/borealtc/` byte for byte.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use crate::common;

use std::path::Path;

#[test]
fn the_committed_borealtc_results_regenerate_byte_for_byte() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = root.join("data/borealtc");
    assert!(data.is_dir(), "the repository's BorealTC data folder {} is missing", data.display());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bt");
    let args = ["data", "borealtc", "--dir", data.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let o = common::terrawatt(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    for f in ["metres.csv", "summary.md", "qq.png", "acf.png"] {
        let (got, want) =
            (std::fs::read(out.join(f)).unwrap(), std::fs::read(root.join("results/borealtc").join(f)).unwrap());
        assert!(got == want, "results/borealtc/{f} differs from a fresh `terrawatt data borealtc`: regenerate it");
    }
    let csv = std::fs::read_to_string(out.join("metres.csv")).unwrap();
    assert!(csv.starts_with("class,run,metre,stretch,t_start_s,speed_m_per_s,energy_j_per_m\n"));
    // Bad settings are refused.
    let args =
        ["data", "borealtc", "--dir", data.to_str().unwrap(), "--out", out.to_str().unwrap(), "--straight-tol", "-1"];
    common::assert_clean_failure(&common::terrawatt(&args), "--straight-tol must be in", &args);
    let args = ["data", "borealtc", "--dir", "/nonexistent-terrawatt", "--out", out.to_str().unwrap()];
    common::assert_clean_failure(&common::terrawatt(&args), "cannot read the BorealTC folder", &args);
}
