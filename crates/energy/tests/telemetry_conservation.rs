//! Energy conservation of the telemetry-to-measurements step: on a log without gaps and without
//! gravity, every joule of the log (trapezoidal power × time, computed here independently) is
//! either in a measurement (J/m × the visit's distance), idle (stationary samples) or outside
//! the map — for random drives that leave the map, stand still and cross cells diagonally.

#![allow(clippy::unwrap_used, reason = "tests")]

use proptest::prelude::*;
use terrawatt_energy::telemetry::{Sample, TelemetryOptions, measurements_from_telemetry};

/// A drive: per step a time increment, a move (or none: idle) and the power.
fn drive() -> impl Strategy<Value = Vec<Sample>> {
    let step = (
        0.01f64..2.0,
        prop_oneof![3 => (-1.5f64..1.5, -1.5f64..1.5), 1 => Just((0.0, 0.0))],
        10.0f64..60.0,
        0.0f64..40.0,
    );
    ((-2.0f64..10.0, -2.0f64..8.0), proptest::collection::vec(step, 1..80)).prop_map(|((x0, y0), steps)| {
        let mut samples = vec![Sample { t_s: 0.0, x_m: x0, y_m: y0, voltage_v: 24.0, current_a: 5.0 }];
        for (dt, (dx, dy), v, i) in steps {
            let last = samples.last().copied().unwrap();
            samples.push(Sample {
                t_s: last.t_s + dt,
                x_m: last.x_m + dx,
                y_m: last.y_m + dy,
                voltage_v: v,
                current_a: i,
            });
        }
        samples
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_joule_of_a_gap_free_log_is_measured_idle_or_outside(samples in drive(), cell in 0.25f64..2.0) {
        let opts = TelemetryOptions {
            cell_size_m: cell,
            width: 8,
            height: 6,
            max_gap_s: 1e9,
            min_distance_m: 0.0,
            gravity: None,
        };
        let out = measurements_from_telemetry(&samples, &opts).unwrap();
        let logged: f64 = samples
            .windows(2)
            .map(|w| 0.5 * (w[0].voltage_v * w[0].current_a + w[1].voltage_v * w[1].current_a) * (w[1].t_s - w[0].t_s))
            .sum();
        let measured: f64 =
            out.measurements.iter().zip(&out.visit_distances_m).map(|(m, d)| m.energy_j_per_m * d).sum();
        let total = measured + out.idle_energy_j + out.outside_energy_j;
        prop_assert!(
            (total - logged).abs() <= 1e-9 * (1.0 + logged.abs()),
            "{total} vs {logged} (measured {measured}, idle {}, outside {})",
            out.idle_energy_j,
            out.outside_energy_j
        );
        // Every measured cell is on the map, and every visit drove some distance.
        prop_assert!(out.measurements.iter().all(|m| m.cell.x < 8 && m.cell.y < 6));
        prop_assert!(out.visit_distances_m.iter().all(|&d| d > 0.0));
    }
}
