//! `terrawatt measure` on a hand-made robot log.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]

use std::process::Command;

#[test]
fn a_log_becomes_measurements_ready_for_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_string_lossy().into_owned();
    std::fs::write(p("c.csv"), "0,1,1\n").unwrap();
    // 1 m/s along y = 0.5 at 20 V × 2 A = 40 W, extra column ignored; 40 J/m per cell.
    let mut log = String::from("t_s,x_m,y_m,voltage_v,current_a,gps_fix\n");
    for i in 0..=6 {
        log += &format!("{},{},0.5,20,2,1\n", f64::from(i) * 0.5, f64::from(i) * 0.5);
    }
    std::fs::write(p("log.csv"), log).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args(["measure", "--telemetry", &p("log.csv"), "--classes", &p("c.csv"), "--out", &p("m.csv")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(p("m.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,energy"));
    let rows: Vec<(usize, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 3);
    for (i, (x, e)) in rows.iter().enumerate() {
        assert_eq!(*x, i);
        assert!((e - 40.0).abs() < 1e-9, "{e}");
    }
    // The output feeds `terrawatt estimate` as it is.
    std::fs::write(
        p("gp.ron"),
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 30.0, signal_std: 10.0, length_scale_m: 5.0))",
    )
    .unwrap();
    let est = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
        .args([
            "estimate",
            "--classes",
            &p("c.csv"),
            "--measurements",
            &p("m.csv"),
            "--gp",
            &p("gp.ron"),
            "--out",
            &p("e.csv"),
        ])
        .output()
        .unwrap();
    assert!(est.status.success(), "{}", String::from_utf8_lossy(&est.stderr));

    for (log, needle) in [
        ("t_s,x_m,y_m,voltage_v\n0,0,0,1\n", "`current_a` is missing"),
        ("t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,20,1\n0,0.6,0.5,20,1\n", "line 3: t_s = 0 does not increase"),
        ("t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,20,nan\n", "line 2: current_a = nan is out of range"),
        ("t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,20,x\n", "not a number"),
    ] {
        std::fs::write(p("bad.csv"), log).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_terrawatt"))
            .args(["measure", "--telemetry", &p("bad.csv"), "--classes", &p("c.csv"), "--out", &p("never.csv")])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(needle), "{needle}: {stderr}");
        assert!(!dir.path().join("never.csv").exists());
    }
}
