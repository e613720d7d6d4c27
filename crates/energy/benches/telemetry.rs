//! Telemetry benchmarks (docs/benchmarks.md has the numbers and the command): simulating the
//! log of a long drive and turning a log into per-cell measurements.
//!
//! Input: a 200 × 200 map of 0.5 m cells in three classes (vertical bands) and a serpentine
//! path over it of 2000 cells (8-connected moves, a bend every 10 cells), driven at 0.5 m/s and
//! logged at 50 Hz.

#![allow(clippy::expect_used, reason = "benchmark inputs are constructed valid; a failure is a bug to see")]
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use terrawatt_energy::RobotModel;
use terrawatt_energy::telemetry::{TelemetryOptions, measurements_from_telemetry};
use terrawatt_energy::telemetry_sim::TelemetrySimulator;
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

fn setup() -> (TerrainMap, Vec<Cell>, TelemetrySimulator) {
    let n = 200;
    let classes =
        Grid::from_vec(n, n, (0..n * n).map(|i| ClassId(u16::try_from((i % n) / 70).expect("< 3"))).collect())
            .expect("valid grid");
    let map = TerrainMap::new(classes, 0.5).expect("valid map");
    // Serpentine: along a row, shifted one row down and back every 10 cells (diagonal moves),
    // then 4 cells south to the next row, and back the other way.
    let mut path: Vec<Cell> = Vec::new();
    let (mut y, mut east) = (10usize, true);
    while path.len() < 2000 {
        for k in 0..n {
            let x = if east { k } else { n - 1 - k };
            path.push(Cell::new(x, y + (k / 10) % 2));
        }
        let x = path.last().expect("non-empty").x;
        for d in 2..=4 {
            path.push(Cell::new(x, y + d));
        }
        y += 4;
        east = !east;
    }
    path.truncate(2000);
    let model =
        RobotModel::new(25.0, 0.6, [(ClassId(0), 0.11), (ClassId(1), 0.15), (ClassId(2), 0.2)]).expect("valid model");
    let sim = TelemetrySimulator {
        model,
        speed_m_per_s: 0.5,
        turn_energy_j_per_rad: 12.0,
        turn_duration_s: 0.6,
        rate_hz: 50.0,
        voltage_v: 24.0,
        voltage_noise_std: 0.05,
        current_noise_std: 0.08,
        seed: 1,
    };
    (map, path, sim)
}

fn telemetry(c: &mut Criterion) {
    let (map, path, sim) = setup();
    let log = sim.simulate(&map, &path).expect("valid path");
    let mut group = c.benchmark_group("telemetry");
    group.sample_size(10);
    group.throughput(Throughput::Elements(log.len() as u64));
    group.bench_function("simulate_2000_cells", |b| b.iter(|| black_box(sim.simulate(&map, &path).expect("valid"))));
    let opts = TelemetryOptions {
        cell_size_m: 0.5,
        width: map.width(),
        height: map.height(),
        max_gap_s: 1.0,
        min_distance_m: 0.05,
        gravity: None,
    };
    group.bench_function("measure_2000_cells", |b| {
        b.iter(|| black_box(measurements_from_telemetry(&log, &opts).expect("valid")))
    });
    group.finish();
}

criterion_group!(benches, telemetry);
criterion_main!(benches);
