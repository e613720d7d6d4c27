//! A telemetry simulator from the field-robot physics model (method.md §3): drives a path of
//! cells at constant speed and writes what the robot's logger would record.
//!
//! Power at time `t`: `max(0, m·g·(μ_T·v + dh/dt))/η` for the class `T` under the robot (and the
//! map's elevation, bilinear between cell centres, if it has one; with
//! [`TelemetrySimulator::simulate_with_costs`], `max(0, e·v + m·g·(dh/dt)/η)` for a given J/m
//! per cell), plus the turning cost of a
//! skid-steer robot: `turn_energy_j_per_rad · |Δθ|` at every vertex of the path, spread evenly
//! over the `turn_duration_s` centred on the vertex. Samples every `1/rate_hz` s, voltage
//! `voltage_v + N(0, σ_V²)`, current `P/voltage_v + N(0, σ_I²)`, seeded.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use terrawatt_terrain::nalgebra::{Rotation2, Vector2};
use terrawatt_terrain::{Cell, Grid, TerrainMap, cell_centre_m};

use crate::telemetry::Sample;
use crate::{EnergyError, RobotModel, STANDARD_GRAVITY_M_PER_S2};

/// The simulator's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetrySimulator {
    /// The robot's physics.
    pub model: RobotModel,
    /// Driving speed, m/s.
    pub speed_m_per_s: f64,
    /// Extra energy per radian of heading change, J/rad.
    pub turn_energy_j_per_rad: f64,
    /// Time over which a turn's energy is spent, s.
    pub turn_duration_s: f64,
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Nominal battery voltage, V.
    pub voltage_v: f64,
    /// Voltage sensor noise std, V.
    pub voltage_noise_std: f64,
    /// Current sensor noise std, A.
    pub current_noise_std: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
}

/// What drives the robot's flat-ground power: its model's rolling resistance per class, or a
/// given J/m per cell.
#[derive(Clone, Copy)]
enum Ground<'a> {
    Classes,
    Costs(&'a Grid<f64>),
}

/// The most samples one simulated drive logs.
pub const MAX_LOG_SAMPLES: usize = 20_000_000;

impl TelemetrySimulator {
    /// The log of driving `path` (consecutive cells) on `map`, from the first cell's centre to
    /// the last's; empty for a path of fewer than two cells. Fails on settings that
    /// [`validate`](Self::validate) rejects.
    pub fn simulate(&self, map: &TerrainMap, path: &[Cell]) -> Result<Vec<Sample>, EnergyError> {
        self.simulate_on(map, Ground::Classes, path)
    }

    /// As [`simulate`](Self::simulate), with the flat-ground cost of every cell given in J/m
    /// (e.g. a spatially varying ground truth): power `max(0, e·v + m·g·(dh/dt)/η)` plus the
    /// turns. `costs` must have the map's shape; cells on the path must be finite and `>= 0`.
    pub fn simulate_with_costs(
        &self,
        map: &TerrainMap,
        costs: &Grid<f64>,
        path: &[Cell],
    ) -> Result<Vec<Sample>, EnergyError> {
        map.classes().check_same_shape(costs, "costs")?;
        if let Some(&c) = path.iter().find(|&&c| !costs.get(c).is_some_and(|e| e.is_finite() && *e >= 0.0)) {
            return Err(EnergyError::BadParameter {
                field: "costs",
                what: "finite and >= 0 on every cell of the path",
                value: costs.get(c).copied().unwrap_or(f64::NAN),
            });
        }
        self.simulate_on(map, Ground::Costs(costs), path)
    }

    /// Checks the settings: speed, sampling rate, voltage and turn duration positive and finite,
    /// turning energy and the two noise stds finite and `>= 0`.
    pub fn validate(&self) -> Result<(), EnergyError> {
        // (name, value, largest accepted): far beyond any ground robot and its logger.
        for (field, v, max, what) in [
            ("speed_m_per_s", self.speed_m_per_s, 100.0, "positive and at most 100 m/s"),
            ("rate_hz", self.rate_hz, 10_000.0, "positive and at most 10 000 Hz"),
            ("voltage_v", self.voltage_v, 1e4, "positive and at most 1e4 V"),
            ("turn_duration_s", self.turn_duration_s, 3600.0, "positive and at most 3600 s"),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(EnergyError::BadParameter { field, what, value: v });
            }
        }
        for (field, v, max, what) in [
            ("turn_energy_j_per_rad", self.turn_energy_j_per_rad, 1e9, "in [0, 1e9] J/rad"),
            ("voltage_noise_std", self.voltage_noise_std, 1e4, "in [0, 1e4] V"),
            ("current_noise_std", self.current_noise_std, 1e5, "in [0, 1e5] A"),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(EnergyError::BadParameter { field, what, value: v });
            }
        }
        Ok(())
    }

    fn simulate_on(&self, map: &TerrainMap, ground: Ground<'_>, path: &[Cell]) -> Result<Vec<Sample>, EnergyError> {
        self.validate()?;
        if path.len() < 2 {
            // Nothing driven, nothing logged.
            return Ok(Vec::new());
        }
        let s = map.cell_size_m();
        let points: Vec<terrawatt_terrain::Point> = path.iter().map(|&c| cell_centre_m(c, s)).collect();
        // Cumulative distance at each vertex.
        let mut along = vec![0.0];
        for w in points.windows(2) {
            along.push(along.last().copied().unwrap_or(0.0) + (w[1].x - w[0].x).hypot(w[1].y - w[0].y));
        }
        let total_m = along.last().copied().unwrap_or(0.0);
        let v = self.speed_m_per_s;
        let duration_s = total_m / v;
        // The log's length, before it is allocated: at most MAX_LOG_SAMPLES samples.
        #[allow(clippy::cast_precision_loss, reason = "an estimate")]
        let samples = (duration_s + path.len() as f64 * self.turn_duration_s) * self.rate_hz;
        #[allow(clippy::cast_precision_loss, reason = "a limit")]
        if samples.is_nan() || samples > MAX_LOG_SAMPLES as f64 {
            return Err(EnergyError::BadParameter {
                field: "rate_hz",
                what: "such that a drive's log has at most 20 million samples (lower the rate or shorten the drive)",
                value: self.rate_hz,
            });
        }
        let segment = |i: usize| -> Vector2<f64> { points[i + 1] - points[i] };
        let turns: Vec<(f64, f64)> = (1..points.len().saturating_sub(1))
            .map(|i| {
                // The turn at vertex i: the rotation from the segment before it to the one after,
                // an angle in (−π, π].
                let turn = Rotation2::rotation_between(&segment(i - 1), &segment(i)).angle();
                (along[i] / v, self.turn_energy_j_per_rad * turn.abs())
            })
            .collect();
        let position = |t: f64| -> (f64, f64) {
            let d = (t * v).clamp(0.0, total_m);
            let k = along.partition_point(|&a| a <= d).clamp(1, points.len().max(2) - 1);
            let seg = along[k] - along[k - 1];
            let u = if seg > 0.0 { (d - along[k - 1]) / seg } else { 0.0 };
            (
                points[k - 1].x + u * (points[k].x - points[k - 1].x),
                points[k - 1].y + u * (points[k].y - points[k - 1].y),
            )
        };
        let m = self.model.mass_kg();
        let eta = self.model.drivetrain_efficiency();
        let elevation =
            |x: f64, y: f64| -> f64 { map.elevation_m().map_or(0.0, |h| crate::telemetry::elevation_at(h, s, x, y)) };
        let power = |t: f64| -> Result<f64, EnergyError> {
            let (x, y) = position(t);
            let cell = map.cell_containing_m(terrawatt_terrain::Point::new(x, y)).unwrap_or(path[0]);
            let dt = 1e-3;
            let (x2, y2) = position(t + dt);
            let climb = (elevation(x2, y2) - elevation(x, y)) / dt;
            let moving = if t < duration_s { v } else { 0.0 };
            let climb = if t < duration_s { climb } else { 0.0 };
            let drive = match ground {
                Ground::Classes => {
                    let class = map.class_at(cell).unwrap_or(terrawatt_terrain::ClassId(0));
                    let mu = self.model.rolling_resistance(class).ok_or(EnergyError::UnknownClass(class))?;
                    (m * STANDARD_GRAVITY_M_PER_S2 * (mu * moving + climb) / eta).max(0.0)
                }
                Ground::Costs(costs) => {
                    let e = costs.get(cell).copied().unwrap_or(0.0);
                    (e * moving + m * STANDARD_GRAVITY_M_PER_S2 * climb / eta).max(0.0)
                }
            };
            // The turns are in time order: only those within half a turn's duration of `t` (the
            // same floating-point test on each as a scan over all of them; `t − tv` is monotone).
            let half = 0.5 * self.turn_duration_s;
            let first = turns.partition_point(|(tv, _)| t - tv > half);
            let turn: f64 = turns[first..]
                .iter()
                .take_while(|(tv, _)| (t - tv).abs() <= half)
                .map(|(_, e)| e / self.turn_duration_s)
                .sum();
            Ok(drive + turn)
        };
        // Both stds were checked by `validate`.
        let normal = |std: f64| {
            Normal::new(0.0, std).map_err(|_| EnergyError::BadParameter {
                field: "noise std",
                what: "finite and >= 0",
                value: std,
            })
        };
        let (noise_v, noise_i) = (normal(self.voltage_noise_std)?, normal(self.current_noise_std)?);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a sample count")]
        let n = (duration_s * self.rate_hz).ceil() as usize + 1;
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            #[allow(clippy::cast_precision_loss, reason = "sample counts are small")]
            let t = (k as f64 / self.rate_hz).min(duration_s);
            if out.last().is_some_and(|p: &Sample| p.t_s >= t) {
                break;
            }
            let (x, y) = position(t);
            let p = power(t)?;
            out.push(Sample {
                t_s: t,
                x_m: x,
                y_m: y,
                voltage_v: self.voltage_v + noise_v.sample(&mut rng),
                current_a: p / self.voltage_v + noise_i.sample(&mut rng),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::{TelemetryOptions, measurements_from_telemetry};
    use terrawatt_terrain::{ClassId, Grid};

    fn rover() -> RobotModel {
        RobotModel::new(20.0, 0.7, [(ClassId(0), 0.1428), (ClassId(1), 0.2142), (ClassId(2), 0.30)]).unwrap()
    }

    fn sim(turn: f64, noise: f64) -> TelemetrySimulator {
        TelemetrySimulator {
            model: rover(),
            speed_m_per_s: 0.8,
            turn_energy_j_per_rad: turn,
            turn_duration_s: 1.0,
            rate_hz: 20.0,
            voltage_v: 24.0,
            voltage_noise_std: noise * 0.05,
            current_noise_std: noise * 0.05,
            seed: 3,
        }
    }

    #[test]
    fn round_trip_recovers_the_model_cost_per_cell() {
        // 9 × 1 strip, 2 m cells, classes 0,0,0,1,1,1,2,2,2, straight: no turns.
        let classes = Grid::from_vec(9, 1, (0..9).map(|i| ClassId(i / 3)).collect()).unwrap();
        let map = TerrainMap::new(classes, 2.0).unwrap();
        let path: Vec<Cell> = (0..9).map(|x| Cell::new(x, 0)).collect();
        let log = sim(0.0, 1.0).simulate(&map, &path).unwrap();
        let opts = TelemetryOptions {
            cell_size_m: 2.0,
            width: 9,
            height: 1,
            max_gap_s: 1.0,
            min_distance_m: 0.5,
            gravity: None,
        };
        let m = measurements_from_telemetry(&log, &opts).unwrap();
        assert_eq!(m.measurements.len(), 9, "one per cell (the end cells are driven half)");
        for me in &m.measurements {
            let want = rover().flat_cost_j_per_m(ClassId(u16::try_from(me.cell.x / 3).unwrap())).unwrap();
            // Within the sensor noise and the half-sample smearing at class borders.
            assert!((me.energy_j_per_m - want).abs() < 0.03 * want, "{:?}: {} vs {want}", me.cell, me.energy_j_per_m);
        }
    }

    #[test]
    fn turns_show_up_as_peaks() {
        // An L: 5 cells right, then 4 down; 40 J/rad at the corner cell (4, 0).
        let classes = Grid::filled(5, 5, ClassId(1)).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap();
        let mut path: Vec<Cell> = (0..5).map(|x| Cell::new(x, 0)).collect();
        path.extend((1..5).map(|y| Cell::new(4, y)));
        let log = sim(40.0, 0.0).simulate(&map, &path).unwrap();
        let opts = TelemetryOptions {
            cell_size_m: 1.0,
            width: 5,
            height: 5,
            max_gap_s: 1.0,
            min_distance_m: 0.2,
            gravity: None,
        };
        let m = measurements_from_telemetry(&log, &opts).unwrap();
        let flat = rover().flat_cost_j_per_m(ClassId(1)).unwrap();
        let corner = m.measurements.iter().find(|me| me.cell == Cell::new(4, 0)).unwrap();
        let straight = m.measurements.iter().find(|me| me.cell == Cell::new(2, 0)).unwrap();
        assert!((straight.energy_j_per_m - flat).abs() < 0.01 * flat, "{straight:?} vs {flat}");
        assert!(corner.energy_j_per_m > flat + 20.0, "the turn's 40·π/2 J must show: {corner:?}");
    }

    #[test]
    fn on_a_slope_the_drivetrain_efficiency_decides_what_is_removed() {
        // 12 × 1 strip of 1 m cells, class 1, rising 5 cm per metre to the east; no noise, no
        // turns. The robot pays m·g·(μ + 0.05)/η per metre.
        use crate::telemetry::Gravity;
        let classes = Grid::filled(12, 1, ClassId(1)).unwrap();
        let h = Grid::from_vec(12, 1, (0..12).map(|x| 0.05 * (f64::from(x) + 0.5)).collect()).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap().with_elevation(h.clone()).unwrap();
        let path: Vec<Cell> = (0..12).map(|x| Cell::new(x, 0)).collect();
        let log = sim(0.0, 0.0).simulate(&map, &path).unwrap();
        let flat = rover().flat_cost_j_per_m(ClassId(1)).unwrap();
        let (m, eta) = (rover().mass_kg(), rover().drivetrain_efficiency());
        for (efficiency, want) in [
            (eta, flat),
            // method.md's term m·g·Δh leaves the drivetrain's share of the climb.
            (1.0, flat + m * STANDARD_GRAVITY_M_PER_S2 * 0.05 * (1.0 / eta - 1.0)),
        ] {
            let opts = TelemetryOptions {
                cell_size_m: 1.0,
                width: 12,
                height: 1,
                max_gap_s: 1.0,
                min_distance_m: 0.2,
                gravity: Some(Gravity { elevation_m: &h, mass_kg: m, drivetrain_efficiency: efficiency }),
            };
            let got = measurements_from_telemetry(&log, &opts).unwrap();
            // Interior cells (the bilinear ramp is clamped flat beyond the end cells' centres).
            for me in &got.measurements[1..11] {
                assert!((me.energy_j_per_m - want).abs() < 1e-3 * want, "η {efficiency}: {me:?} vs {want}");
            }
        }
        let bad = TelemetryOptions {
            cell_size_m: 1.0,
            width: 12,
            height: 1,
            max_gap_s: 1.0,
            min_distance_m: 0.2,
            gravity: Some(Gravity { elevation_m: &h, mass_kg: m, drivetrain_efficiency: 1.5 }),
        };
        assert!(measurements_from_telemetry(&log, &bad).is_err());
    }

    #[test]
    fn per_cell_costs_drive_the_power() {
        // 8 × 1 strip, one class, but a per-cell truth rising 40, 45, …, 75 J/m: recovered per
        // cell; and the model's own per-class costs give the class simulation's measurements.
        let classes = Grid::filled(8, 1, ClassId(1)).unwrap();
        let map = TerrainMap::new(classes, 1.0).unwrap();
        let path: Vec<Cell> = (0..8).map(|x| Cell::new(x, 0)).collect();
        let opts = TelemetryOptions {
            cell_size_m: 1.0,
            width: 8,
            height: 1,
            max_gap_s: 1.0,
            min_distance_m: 0.2,
            gravity: None,
        };
        let costs = Grid::from_vec(8, 1, (0..8).map(|x| 40.0 + 5.0 * f64::from(x)).collect()).unwrap();
        let log = sim(0.0, 0.0).simulate_with_costs(&map, &costs, &path).unwrap();
        let got = measurements_from_telemetry(&log, &opts).unwrap().measurements;
        for me in &got[1..7] {
            // The trapezoid smears one sample interval (0.04 m) across each border.
            let want = costs[me.cell];
            assert!((me.energy_j_per_m - want).abs() < 0.05 * 5.0, "{me:?} vs {want}");
        }
        let flat = rover().energy_grid(&map).unwrap();
        let a = measurements_from_telemetry(&sim(0.0, 1.0).simulate(&map, &path).unwrap(), &opts).unwrap();
        let b =
            measurements_from_telemetry(&sim(0.0, 1.0).simulate_with_costs(&map, flat.grid(), &path).unwrap(), &opts)
                .unwrap();
        for (x, y) in a.measurements.iter().zip(&b.measurements) {
            assert!((x.energy_j_per_m - y.energy_j_per_m).abs() < 1e-9 * x.energy_j_per_m, "{x:?} vs {y:?}");
        }
        let bad = Grid::filled(8, 1, f64::NAN).unwrap();
        assert!(sim(0.0, 0.0).simulate_with_costs(&map, &bad, &path).is_err());
        assert!(sim(0.0, 0.0).simulate_with_costs(&map, &Grid::filled(3, 1, 1.0).unwrap(), &path).is_err());
    }

    #[test]
    fn bad_settings_and_short_paths() {
        let map = TerrainMap::new(Grid::filled(3, 1, ClassId(1)).unwrap(), 1.0).unwrap();
        let path = [Cell::new(0, 0), Cell::new(1, 0)];
        for (field, edit) in [
            ("speed_m_per_s", (|s: &mut TelemetrySimulator| s.speed_m_per_s = 0.0) as fn(&mut TelemetrySimulator)),
            ("rate_hz", |s| s.rate_hz = f64::NAN),
            ("turn_duration_s", |s| s.turn_duration_s = 0.0),
            ("turn_energy_j_per_rad", |s| s.turn_energy_j_per_rad = -1.0),
            ("current_noise_std", |s| s.current_noise_std = f64::INFINITY),
            // Beyond any robot: 1e9 Hz aborted, 1e6 Hz hung before the bounds.
            ("rate_hz", |s| s.rate_hz = 1e6),
            ("speed_m_per_s", |s| s.speed_m_per_s = 1e3),
            ("voltage_v", |s| s.voltage_v = 1e200),
            // 10⁴ Hz is accepted, but the 1 m drive at 0.1 mm/s would log 10⁸ samples: refused
            // before the log is allocated.
            ("rate_hz", |s| {
                s.rate_hz = 1e4;
                s.speed_m_per_s = 1e-4;
            }),
        ] {
            let mut s = sim(1.0, 1.0);
            edit(&mut s);
            let err = s.simulate(&map, &path).unwrap_err().to_string();
            assert!(err.contains(field), "{field}: {err}");
        }
        // Fewer than two cells: nothing driven, nothing logged (a start equal to the goal).
        assert!(sim(1.0, 1.0).simulate(&map, &[Cell::new(1, 0)]).unwrap().is_empty());
        assert!(sim(1.0, 1.0).simulate(&map, &[]).unwrap().is_empty());
    }
}
