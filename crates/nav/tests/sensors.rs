#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
#![allow(clippy::cast_precision_loss, reason = "test and benchmark sizes, indices and counts are small")]
//! The loop's sensors: the default noisy-truth sensor keeps the loop's old behaviour, and the
//! telemetry sensor reports, leg by leg, exactly what `measure` makes of the final log.

use std::collections::BTreeMap;

use terrawatt_energy::telemetry::measurements_from_telemetry;
use terrawatt_energy::telemetry_sim::TelemetrySimulator;
use terrawatt_energy::{Measurement, RobotModel};
use terrawatt_nav::{
    ClassPrior, GpConfig, GpCostEstimator, KernelKind, LoopParams, NoisyTruth, Sensor, TelemetrySensor, World,
    run_fleet,
};
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

/// Records what a sensor reports.
struct Recording<S> {
    inner: S,
    got: Vec<Measurement>,
}

impl<S: Sensor> Sensor for Recording<S> {
    fn measure(
        &mut self,
        world: &World,
        robot: usize,
        trajectory: &[Cell],
        first_new: usize,
        finished: bool,
    ) -> Result<Vec<Measurement>, terrawatt_nav::NavError> {
        let m = self.inner.measure(world, robot, trajectory, first_new, finished)?;
        self.got.extend_from_slice(&m);
        Ok(m)
    }
}

/// 24 × 12 cells of 0.5 m: grass (1) with a dirt band (0) along the bottom rows.
fn world() -> (World, RobotModel) {
    let classes = Grid::from_vec(24, 12, (0..24 * 12).map(|i| ClassId(u16::from(i / 24 < 9))).collect()).unwrap();
    let map = TerrainMap::new(classes, 0.5).unwrap();
    let model = RobotModel::new(25.0, 0.7, [(ClassId(0), 0.12), (ClassId(1), 0.18)]).unwrap();
    let truth = model.energy_grid(&map).unwrap();
    (World::new(map, truth).unwrap(), model)
}

fn config() -> GpConfig {
    GpConfig {
        kernel: KernelKind::PerClass,
        noise_std: 1.0,
        default: ClassPrior { mean: 30.0, signal_std: 10.0, length_scale_m: 20.0, offset_std: 0.0 },
        classes: BTreeMap::new(),
        approximation: Default::default(),
    }
}

fn simulator(model: RobotModel, turn: f64) -> TelemetrySimulator {
    TelemetrySimulator {
        model,
        speed_m_per_s: 0.5,
        turn_energy_j_per_rad: turn,
        turn_duration_s: 0.4,
        rate_hz: 10.0,
        voltage_v: 25.0,
        voltage_noise_std: 0.05,
        current_noise_std: 0.05,
        seed: 11,
    }
}

fn params() -> LoopParams {
    LoopParams::every(3)
}

#[test]
fn noisy_truth_draws_truth_plus_noise_in_driving_order() {
    let (world, _) = world();
    let trajectory = [Cell::new(0, 0), Cell::new(1, 0), Cell::new(1, 10), Cell::new(2, 11)];
    let mut a = NoisyTruth::new(0.0, 5).unwrap();
    let exact = a.measure(&world, 0, &trajectory, 1, false).unwrap();
    let cells: Vec<Cell> = exact.iter().map(|m| m.cell).collect();
    assert_eq!(cells, trajectory[1..], "the entered cells, in order");
    for m in &exact {
        assert_eq!(m.energy_j_per_m.to_bits(), world.truth.grid()[m.cell].to_bits(), "no noise: the truth");
    }
    // With noise, the same seed gives the same draws, split over legs or not.
    let mut whole = NoisyTruth::new(2.0, 5).unwrap();
    let all = whole.measure(&world, 0, &trajectory, 1, false).unwrap();
    let mut legs = NoisyTruth::new(2.0, 5).unwrap();
    let mut split = legs.measure(&world, 0, &trajectory[..3], 1, false).unwrap();
    split.extend(legs.measure(&world, 0, &trajectory, 3, true).unwrap());
    assert_eq!(all, split);
    assert!(all.iter().zip(&exact).any(|(n, e)| (n.energy_j_per_m - e.energy_j_per_m).abs() > 1e-6), "noise is added");
    assert!(NoisyTruth::new(-1.0, 0).is_err());
    assert!(NoisyTruth::new(f64::NAN, 0).is_err());
}

#[test]
fn telemetry_sensor_reports_what_measure_makes_of_the_final_log() {
    let (world, model) = world();
    let robots = [(Cell::new(1, 1), Cell::new(22, 2))];
    for turn in [0.0, 8.0] {
        let sensor = TelemetrySensor::new(simulator(model.clone(), turn), 1.0, 0.05).unwrap();
        let mut rec = Recording { inner: sensor, got: Vec::new() };
        let mut est = GpCostEstimator::new(&world.map, &config(), 1e-3).unwrap();
        let ep = run_fleet(&world, &robots, &mut est, &mut rec, &params()).unwrap().remove(0);
        assert!(ep.replans > 2, "the loop replanned: {}", ep.replans);
        let log = rec.inner.log(&world, 0, &ep.cells).unwrap();
        let whole = measurements_from_telemetry(&log, &rec.inner.options(&world)).unwrap().measurements;
        let cells = |m: &[Measurement]| m.iter().map(|m| m.cell).collect::<Vec<_>>();
        assert_eq!(cells(&rec.got), cells(&whole), "turn {turn}: one report per visit, in order");
        for (a, b) in rec.got.iter().zip(&whole) {
            if turn == 0.0 {
                assert_eq!(a, b, "no turns: the leg-by-leg reports are the final log's, bit for bit");
            } else {
                // A turn decided at a replan changes the power sampled just before it.
                assert!((a.energy_j_per_m - b.energy_j_per_m).abs() < 0.05 * b.energy_j_per_m, "{a:?} vs {b:?}");
            }
        }
        // Every cell of the trajectory was visited and measured once (no revisits here).
        assert_eq!(cells(&whole), ep.cells, "turn {turn}");
    }
}

#[test]
fn telemetry_sensor_recovers_the_physics() {
    let (world, model) = world();
    let (start, goal) = (Cell::new(1, 1), Cell::new(22, 2));
    let sensor = TelemetrySensor::new(simulator(model.clone(), 0.0), 1.0, 0.05).unwrap();
    let mut rec = Recording { inner: sensor, got: Vec::new() };
    let mut est = GpCostEstimator::new(&world.map, &config(), 1e-3).unwrap();
    let ep = run_fleet(&world, &[(start, goal)], &mut est, &mut rec, &params()).unwrap().remove(0);
    for m in &rec.got {
        let want = model.flat_cost_j_per_m(world.map.class_at(m.cell).unwrap()).unwrap();
        // Sensor noise and the trapezoid's smearing across class borders.
        assert!((m.energy_j_per_m - want).abs() < 0.08 * want, "{m:?} vs {want}");
    }
    assert_eq!(rec.got.len(), ep.cells.len(), "one measurement per cell driven");
    assert!(TelemetrySensor::new(simulator(model.clone(), 0.0), 0.0, 0.05).is_err());
    assert!(TelemetrySensor::new(simulator(model, 0.0), 1.0, f64::NAN).is_err());
}

/// The robust update winsorises a class's outliers once it has 8 measurements, and only then;
/// other classes keep their own history.
#[test]
fn outlier_clipping_winsorises_a_classes_outliers() {
    use terrawatt_nav::{CostEstimator, GpConfig, GpCostEstimator};
    let classes = terrawatt_terrain::Grid::from_vec(
        20,
        2,
        (0..40).map(|i| terrawatt_terrain::ClassId(u16::from(i >= 20))).collect(),
    )
    .unwrap();
    let map = terrawatt_terrain::TerrainMap::new(classes, 1.0).unwrap();
    let config = GpConfig::from_ron_str(
        "(kernel: PerClass, noise_std: 1.0, default: (mean: 50.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 5.0))",
    )
    .unwrap();
    let m = |x: usize, y: usize, e: f64| terrawatt_energy::Measurement {
        cell: terrawatt_terrain::Cell::new(x, y),
        energy_j_per_m: e,
    };
    let mut robust = GpCostEstimator::new(&map, &config, 1e-3).unwrap().with_outlier_clipping(3.0).unwrap();
    let mut plain = GpCostEstimator::new(&map, &config, 1e-3).unwrap();
    // Eight ordinary values of class 0 (50 ± 2), then an outlier of 5000 J/m at (10, 0).
    let batch: Vec<_> = (0..8).map(|x| m(x, 0, 48.0 + 0.5 * x as f64)).collect();
    for e in [&mut robust as &mut dyn CostEstimator, &mut plain] {
        e.observe(&batch).unwrap();
        e.observe(&[m(10, 0, 5000.0), m(10, 1, 5000.0)]).unwrap();
    }
    let (r, p) = (robust.estimator().mean().unwrap(), plain.estimator().mean().unwrap());
    let at = |g: &terrawatt_terrain::Grid<f64>, x, y| g[terrawatt_terrain::Cell::new(x, y)];
    // Class 0's outlier is clipped (median 50, MAD 1 → at most 50 + 3·1.48), so the estimate
    // stays near 50; the plain update follows it to thousands.
    assert!(at(&r, 10, 0) < 60.0, "{}", at(&r, 10, 0));
    assert!(at(&p, 10, 0) > 1000.0, "{}", at(&p, 10, 0));
    // Class 1 had no history: its first measurement is taken as it is.
    assert!((at(&r, 10, 1) - at(&p, 10, 1)).abs() < 1e-9);
    assert!(GpCostEstimator::new(&map, &config, 1e-3).unwrap().with_outlier_clipping(0.0).is_err());
}
