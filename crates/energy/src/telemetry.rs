//! Robot telemetry to energy measurements (method.md §3): integrate `V·I` over time and divide
//! by the distance driven, one measurement per visit of a cell.
//!
//! Rules (documented in docs/formats.md):
//! - Between two consecutive samples the robot moves in a straight line at constant speed and
//!   the power is the mean of the two samples' `V·I` (trapezoidal rule), so the segment's energy
//!   is split along it in proportion to distance; where the segment crosses cell borders it is
//!   cut there.
//! - A segment with (almost) no displacement (< 1e-9 m) is stationary: its energy is idling, not
//!   a per-metre cost, and is attributed to no cell (reported as `idle_energy_j`).
//! - A segment longer in time than `max_gap_s` is a gap in the log: it is skipped (the power in
//!   between is unknown) and ends the current visit.
//! - The parts of segments outside the map are dropped with their energy.
//! - A visit is a maximal run of consecutive sub-segments inside the same cell; each visit with a
//!   driven distance of at least `min_distance_m` gives one measurement `energy / distance`.
//! - With an elevation grid (bilinear between cell centres) the gravity work `m·g·Δh/η` of each
//!   sub-segment is subtracted before dividing ([`Gravity`]; `η = 1`, method.md §2's term, by
//!   default), so the measurement is the flat-ground cost.

#[cfg(feature = "io")]
use std::path::Path;

use terrawatt_terrain::{Cell, Grid};

use crate::{EnergyError, Measurement, STANDARD_GRAVITY_M_PER_S2};

/// One telemetry sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s (strictly increasing along a log).
    pub t_s: f64,
    /// Position in the map frame, m.
    pub x_m: f64,
    /// Position in the map frame, m.
    pub y_m: f64,
    /// Battery voltage, V.
    pub voltage_v: f64,
    /// Current drawn, A.
    pub current_a: f64,
}

/// How to turn samples into measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryOptions<'a> {
    /// Side of a cell, m.
    pub cell_size_m: f64,
    /// Map columns.
    pub width: usize,
    /// Map rows.
    pub height: usize,
    /// Segments longer than this are gaps, s.
    pub max_gap_s: f64,
    /// Visits shorter than this give no measurement, m.
    pub min_distance_m: f64,
    /// The gravity term to remove, if the ground is not flat.
    pub gravity: Option<Gravity<'a>>,
}

/// What removing the gravity term needs: the work `m·g·Δh / η` of each sub-segment is
/// subtracted. `η = 1` subtracts method.md §2's term `m·g·Δh`, the planner's own gravity term;
/// the drivetrain efficiency of the robot instead recovers the physics' flat-ground cost exactly
/// (method.md §3: the robot pays the climb through its drivetrain).
#[derive(Debug, Clone, PartialEq)]
pub struct Gravity<'a> {
    /// Elevation per cell, m (bilinear between cell centres).
    pub elevation_m: &'a Grid<f64>,
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// Drivetrain efficiency `η` the climb is divided by, in (0, 1].
    pub drivetrain_efficiency: f64,
}

/// Measurements and what was not attributed.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryMeasurements {
    /// One measurement per visit of a cell, in time order.
    pub measurements: Vec<Measurement>,
    /// The distance driven in each measurement's visit, m (parallel to `measurements`).
    pub visit_distances_m: Vec<f64>,
    /// Energy spent while stationary, J.
    pub idle_energy_j: f64,
    /// Energy of segments (parts) outside the map or across gaps, J (gaps: not integrated, 0).
    pub outside_energy_j: f64,
}

/// The largest magnitude accepted per column of a robot log (`t_s`, `x_m`, `y_m`, `voltage_v`,
/// `current_a`): 1e15 s, 1e9 m, 1e9 m, 1e4 V, 1e5 A — far beyond any robot, and small enough
/// that every product and sum the integration makes stays finite.
pub const SAMPLE_LIMITS: [f64; 5] = [1e15, 1e9, 1e9, 1e4, 1e5];
const SAMPLE_UNITS: [&str; 5] = ["seconds", "metres", "metres", "volts", "amperes"];
/// The columns of a robot log, in [`SAMPLE_LIMITS`]' order.
pub const SAMPLE_COLUMNS: [&str; 5] = ["t_s", "x_m", "y_m", "voltage_v", "current_a"];

/// What is wrong with value `v` (shown as `text`) of column `k` of a robot log, if anything: it
/// must be finite and within [`SAMPLE_LIMITS`]. One rule for the CSV reader and for arrays.
fn sample_value_problem(k: usize, v: f64, text: &str) -> Option<String> {
    let name = SAMPLE_COLUMNS[k];
    (!(v.is_finite() && v.abs() <= SAMPLE_LIMITS[k])).then(|| {
        format!(
            "{name} = {text} is out of range: |{name}| must be at most {:e} ({})",
            SAMPLE_LIMITS[k], SAMPLE_UNITS[k]
        )
    })
}

/// Samples from rows of `[t_s, x_m, y_m, voltage_v, current_a]` (e.g. an `(n, 5)` array), by the
/// rules of [`read_telemetry_csv`]: finite values within [`SAMPLE_LIMITS`], time strictly
/// increasing. An error names the row (from 0) and the column.
pub fn samples_from_rows(rows: impl IntoIterator<Item = [f64; 5]>) -> Result<Vec<Sample>, EnergyError> {
    let mut out: Vec<Sample> = Vec::new();
    for (i, v) in rows.into_iter().enumerate() {
        let bad = |message: String| EnergyError::BadSample { index: i, message };
        for (k, &value) in v.iter().enumerate() {
            if let Some(problem) = sample_value_problem(k, value, &value.to_string()) {
                return Err(bad(problem));
            }
        }
        let s = Sample { t_s: v[0], x_m: v[1], y_m: v[2], voltage_v: v[3], current_a: v[4] };
        if let Some(prev) = out.last()
            && s.t_s <= prev.t_s
        {
            return Err(bad(format!("t_s = {} does not increase (previous sample at {})", s.t_s, prev.t_s)));
        }
        out.push(s);
    }
    Ok(out)
}

#[cfg(feature = "io")]
/// Reads a robot log CSV: a header with at least `t_s,x_m,y_m,voltage_v,current_a` (other
/// columns ignored), one row per sample, finite values within [`SAMPLE_LIMITS`], time strictly
/// increasing.
pub fn read_telemetry_csv(path: &Path) -> Result<Vec<Sample>, EnergyError> {
    let bad = |line: u64, message: String| EnergyError::BadTelemetry { path: path.to_owned(), line, message };
    let (mut rdr, cols) = crate::measurements::open_headed_csv(path, SAMPLE_COLUMNS, bad)?;
    let mut out: Vec<Sample> = Vec::new();
    for record in rdr.records() {
        let record = record.map_err(|e| bad(e.position().map_or(0, csv::Position::line), e.to_string()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let mut v = [0.0f64; 5];
        for (k, name) in SAMPLE_COLUMNS.iter().enumerate() {
            let text = record.get(cols[k]).unwrap_or("");
            v[k] = text.parse().map_err(|_| {
                bad(line, format!("{name} = {:?} is not a number", terrawatt_terrain::cut_for_message(text)))
            })?;
            if let Some(problem) = sample_value_problem(k, v[k], &terrawatt_terrain::cut_for_message(text)) {
                return Err(bad(line, problem));
            }
        }
        let s = Sample { t_s: v[0], x_m: v[1], y_m: v[2], voltage_v: v[3], current_a: v[4] };
        if let Some(prev) = out.last()
            && s.t_s <= prev.t_s
        {
            return Err(bad(line, format!("t_s = {} does not increase (previous sample at {})", s.t_s, prev.t_s)));
        }
        out.push(s);
    }
    Ok(out)
}

/// Writes a log as a robot log CSV (`t_s,x_m,y_m,voltage_v,current_a`, shortest round-trip
/// decimals), the format [`read_telemetry_csv`] reads.
pub fn write_telemetry_csv(w: &mut dyn std::io::Write, samples: &[Sample]) -> std::io::Result<()> {
    writeln!(w, "t_s,x_m,y_m,voltage_v,current_a")?;
    for p in samples {
        writeln!(w, "{:?},{:?},{:?},{:?},{:?}", p.t_s, p.x_m, p.y_m, p.voltage_v, p.current_a)?;
    }
    Ok(())
}

/// The energy a log records, `∫ V·I dt` by the trapezoidal rule over every segment (gaps
/// included: this is what a battery monitor would count), J.
pub fn log_energy_j(samples: &[Sample]) -> f64 {
    samples
        .windows(2)
        .map(|w| 0.5 * (w[0].voltage_v * w[0].current_a + w[1].voltage_v * w[1].current_a) * (w[1].t_s - w[0].t_s))
        .sum()
}

/// Elevation at a map-frame point: bilinear between cell centres, clamped at the border.
pub fn elevation_at(h: &Grid<f64>, s: f64, x_m: f64, y_m: f64) -> f64 {
    let (w, hh) = h.shape();
    #[allow(clippy::cast_precision_loss, reason = "small")]
    let (fx, fy) = ((x_m / s - 0.5).clamp(0.0, (w - 1) as f64), (y_m / s - 0.5).clamp(0.0, (hh - 1) as f64));
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "clamped above")]
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(hh - 1));
    #[allow(clippy::cast_precision_loss, reason = "small")]
    let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
    let g = |x, y| h[Cell::new(x, y)];
    (1.0 - ay) * ((1.0 - ax) * g(x0, y0) + ax * g(x1, y0)) + ay * ((1.0 - ax) * g(x0, y1) + ax * g(x1, y1))
}

/// Turns samples into one measurement per visit of a cell (rules in the module docs).
pub fn measurements_from_telemetry(
    samples: &[Sample],
    opts: &TelemetryOptions<'_>,
) -> Result<TelemetryMeasurements, EnergyError> {
    let s = opts.cell_size_m;
    if !(s.is_finite() && s > 0.0) {
        return Err(EnergyError::BadParameter { field: "cell_size_m", what: "positive and finite", value: s });
    }
    if let Some(g) = &opts.gravity {
        if !(g.mass_kg.is_finite() && g.mass_kg > 0.0) {
            return Err(EnergyError::BadParameter { field: "mass_kg", what: "positive and finite", value: g.mass_kg });
        }
        if !(g.drivetrain_efficiency > 0.0 && g.drivetrain_efficiency <= 1.0) {
            return Err(EnergyError::BadParameter {
                field: "drivetrain_efficiency",
                what: "in (0, 1]",
                value: g.drivetrain_efficiency,
            });
        }
    }
    let mut out = TelemetryMeasurements {
        measurements: Vec::new(),
        visit_distances_m: Vec::new(),
        idle_energy_j: 0.0,
        outside_energy_j: 0.0,
    };
    // The visit in progress: cell, energy (J), distance (m).
    let mut visit: Option<(Cell, f64, f64)> = None;
    let flush = |visit: &mut Option<(Cell, f64, f64)>, out: &mut TelemetryMeasurements| {
        if let Some((cell, e, d)) = visit.take()
            && d >= opts.min_distance_m
            && d > 0.0
        {
            out.measurements.push(Measurement { cell, energy_j_per_m: e / d });
            out.visit_distances_m.push(d);
        }
    };
    for pair in samples.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let dt = b.t_s - a.t_s;
        if dt > opts.max_gap_s {
            flush(&mut visit, &mut out);
            continue;
        }
        let energy = 0.5 * (a.voltage_v * a.current_a + b.voltage_v * b.current_a) * dt;
        let (dx, dy) = (b.x_m - a.x_m, b.y_m - a.y_m);
        let length = dx.hypot(dy);
        if length < 1e-9 {
            out.idle_energy_j += energy;
            continue;
        }
        // Parameters where the segment crosses a cell border: the part inside the map's
        // rectangle is cut at the borders it crosses (at most width + height of them, however
        // far off the map the samples lie); what lies outside is one part on each side.
        let mut cuts = vec![0.0, 1.0];
        #[allow(clippy::cast_precision_loss, reason = "map sides are far below 2^52")]
        let sides = [(a.x_m, dx, opts.width as f64), (a.y_m, dy, opts.height as f64)];
        let (mut u_in, mut u_out) = (0.0f64, 1.0f64);
        let on_map = |x: f64, y: f64| sides.iter().zip([x, y]).all(|(&(_, _, n), p)| (0.0..=n * s).contains(&p));
        let clip = !(on_map(a.x_m, a.y_m) && on_map(b.x_m, b.y_m));
        for &(p0, d, n) in sides.iter().filter(|_| clip) {
            if d == 0.0 {
                if p0 < 0.0 || p0 > n * s {
                    (u_in, u_out) = (1.0, 0.0);
                }
            } else {
                let (t0, t1) = ((0.0 - p0) / d, (n * s - p0) / d);
                u_in = u_in.max(t0.min(t1));
                u_out = u_out.min(t0.max(t1));
            }
        }
        if u_in < u_out {
            cuts.extend([u_in, u_out]);
            for &(p0, d, n) in &sides {
                if d == 0.0 {
                    continue;
                }
                let (e0, e1) = (p0 + u_in * d, p0 + u_out * d);
                let (lo, hi) = (e0.min(e1), e0.max(e1));
                // Interior borders k·s (1 <= k <= n - 1) between lo and hi.
                let mut k = ((lo / s).floor() + 1.0).max(1.0);
                while k * s < hi && k <= n - 1.0 {
                    cuts.push((k * s - p0) / d);
                    k += 1.0;
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        for w in cuts.windows(2) {
            let (u0, u1) = (w[0], w[1]);
            if u1 - u0 <= 0.0 {
                continue;
            }
            let um = 0.5 * (u0 + u1);
            let (mx, my) = (a.x_m + um * dx, a.y_m + um * dy);
            let part_d = (u1 - u0) * length;
            let mut part_e = (u1 - u0) * energy;
            let cell = if mx >= 0.0 && my >= 0.0 {
                #[allow(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "non-negative, checked below"
                )]
                let c = Cell::new((mx / s).floor() as usize, (my / s).floor() as usize);
                (c.x < opts.width && c.y < opts.height).then_some(c)
            } else {
                None
            };
            let Some(cell) = cell else {
                out.outside_energy_j += part_e;
                flush(&mut visit, &mut out);
                continue;
            };
            if let Some(g) = &opts.gravity {
                let (x0, y0, x1, y1) = (a.x_m + u0 * dx, a.y_m + u0 * dy, a.x_m + u1 * dx, a.y_m + u1 * dy);
                let h = &g.elevation_m;
                part_e -=
                    g.mass_kg * STANDARD_GRAVITY_M_PER_S2 * (elevation_at(h, s, x1, y1) - elevation_at(h, s, x0, y0))
                        / g.drivetrain_efficiency;
            }
            match &mut visit {
                Some((c, e, d)) if *c == cell => {
                    *e += part_e;
                    *d += part_d;
                }
                _ => {
                    flush(&mut visit, &mut out);
                    visit = Some((cell, part_e, part_d));
                }
            }
        }
    }
    flush(&mut visit, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::relative_eq;

    fn opts(w: usize, h: usize) -> TelemetryOptions<'static> {
        TelemetryOptions { cell_size_m: 1.0, width: w, height: h, max_gap_s: 5.0, min_distance_m: 1e-6, gravity: None }
    }

    fn sample(t: f64, x: f64, y: f64, p: f64) -> Sample {
        Sample { t_s: t, x_m: x, y_m: y, voltage_v: 20.0, current_a: p / 20.0 }
    }

    #[cfg(feature = "io")]
    #[test]
    fn rows_and_the_csv_reader_apply_one_rule() {
        let rows = [[0.0, 0.5, 0.5, 24.0, 1.5], [0.1, 0.6, 0.5, 24.1, 1.4], [0.25, 0.7, 0.55, 23.9, 1.6]];
        let samples = samples_from_rows(rows).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        let mut text = Vec::new();
        write_telemetry_csv(&mut text, &samples).unwrap();
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read_telemetry_csv(&path).unwrap(), samples);
        // The same bad values are refused by both, with the same words.
        for (k, bad) in [(3, f64::NAN), (0, 1e16), (4, -2e5)] {
            let mut r = rows;
            r[1][k] = bad;
            let from_rows = samples_from_rows(r).unwrap_err().to_string();
            assert!(from_rows.starts_with("robot log sample 1: "), "{from_rows}");
            let line = format!("{},{},{},{},{}", r[1][0], r[1][1], r[1][2], r[1][3], r[1][4]);
            let csv = format!("t_s,x_m,y_m,voltage_v,current_a\n0,0.5,0.5,24,1.5\n{line}\n");
            std::fs::write(&path, csv).unwrap();
            let from_csv = read_telemetry_csv(&path).unwrap_err().to_string();
            let tail = |m: &str| m.split_once(": ").map(|(_, t)| t.to_owned()).unwrap_or_default();
            assert!(from_csv.contains(" line 3: "), "{from_csv}");
            assert_eq!(tail(&from_rows), tail(&from_csv), "{from_csv}");
        }
        let mut r = rows;
        r[2][0] = 0.1;
        assert!(samples_from_rows(r).unwrap_err().to_string().contains("sample 2: t_s = 0.1 does not increase"));
        assert!(samples_from_rows([]).unwrap().is_empty());
    }

    #[test]
    fn constant_power_straight_through_three_cells() {
        // 40 W at 1 m/s along y = 0.5 from x = 0 to 3: 40 J/m in each of three cells.
        let s: Vec<Sample> = (0..=6).map(|i| sample(f64::from(i) * 0.5, f64::from(i) * 0.5, 0.5, 40.0)).collect();
        let m = measurements_from_telemetry(&s, &opts(3, 1)).unwrap();
        assert_eq!(m.measurements.len(), 3);
        for (k, me) in m.measurements.iter().enumerate() {
            assert_eq!(me.cell, Cell::new(k, 0));
            assert!(relative_eq!(me.energy_j_per_m, 40.0, epsilon = 1e-9, max_relative = 1e-9), "{me:?}");
        }
    }

    #[test]
    fn a_diagonal_through_a_cell_corner() {
        // From (0.5, 0.5) to (1.5, 1.5) in 2 s at 30 W: half the length in cell (0,0), half in
        // (1,1), none in the corner-sharing cells; 30 J over √2 m = 21.2 J/m each.
        let s = [sample(0.0, 0.5, 0.5, 30.0), sample(2.0, 1.5, 1.5, 30.0)];
        let m = measurements_from_telemetry(&s, &opts(2, 2)).unwrap();
        let cells: Vec<Cell> = m.measurements.iter().map(|m| m.cell).collect();
        assert_eq!(cells, vec![Cell::new(0, 0), Cell::new(1, 1)]);
        for me in &m.measurements {
            // 30 J over √2/2 m.
            assert!(relative_eq!(me.energy_j_per_m, 60.0 / 2f64.sqrt(), epsilon = 1e-9, max_relative = 1e-9), "{me:?}");
        }
    }

    #[test]
    fn a_stop_in_the_middle_of_a_cell_is_idle_energy() {
        // Drive 0 → 0.5 (1 s, 40 W), stand 10 s at 15 W, drive 0.5 → 1.5 (2 s, 40 W).
        let s = [
            sample(0.0, 0.0, 0.5, 40.0),
            sample(1.0, 0.5, 0.5, 40.0),
            sample(6.0, 0.5, 0.5, 15.0),
            sample(11.0, 0.5, 0.5, 15.0),
            sample(11.0 + 1e-9, 0.5, 0.5, 40.0),
            sample(13.0, 1.5, 0.5, 40.0),
        ];
        let m = measurements_from_telemetry(&s, &opts(2, 1)).unwrap();
        // Trapezoidal: 40 → 15 W over the first 5 s, 15 W for 5 s, then 15 → 40 W over 1 ns.
        let idle = 0.5 * (40.0 + 15.0) * 5.0 + 15.0 * 5.0 + 0.5 * (15.0 + 40.0) * 1e-9;
        assert!(relative_eq!(m.idle_energy_j, idle, epsilon = 1e-9, max_relative = 1e-9), "{}", m.idle_energy_j);
        // Cell 0: 40 J over its first 0.5 m and 40 J over the next 0.5 m (the stop between does not
        // end the visit): 80 J/m; cell 1: 40 J over 0.5 m = 80 J/m.
        assert_eq!(m.measurements.len(), 2);
        assert!(
            relative_eq!(m.measurements[0].energy_j_per_m, 80.0, epsilon = 1e-9, max_relative = 1e-9),
            "{:?}",
            m.measurements
        );
        assert!(
            relative_eq!(m.measurements[1].energy_j_per_m, 80.0, epsilon = 1e-9, max_relative = 1e-9),
            "{:?}",
            m.measurements
        );
    }

    #[test]
    fn irregular_sampling_and_a_sample_outside_the_map() {
        // Irregular times, same 1 m/s and 50 W: still 50 J/m. The path starts 0.5 m outside.
        let ts = [0.0, 0.1, 0.35, 0.4, 1.3, 2.0, 2.9, 3.5];
        let s: Vec<Sample> = ts.iter().map(|&t| sample(t, t - 0.5, 0.5, 50.0)).collect();
        let m = measurements_from_telemetry(&s, &opts(3, 1)).unwrap();
        assert!(relative_eq!(m.outside_energy_j, 25.0, epsilon = 1e-9, max_relative = 1e-9), "{}", m.outside_energy_j);
        assert_eq!(m.measurements.len(), 3);
        for me in &m.measurements {
            assert!(relative_eq!(me.energy_j_per_m, 50.0, epsilon = 1e-9, max_relative = 1e-9), "{me:?}");
        }
    }

    #[test]
    fn gaps_are_skipped_and_heading_changes_stay_in_one_visit() {
        // An L inside cell (0,0): (0.2,0.2)→(0.8,0.2)→(0.8,0.8), 1 s each at 12 W: 24 J / 1.2 m.
        let s = [sample(0.0, 0.2, 0.2, 12.0), sample(1.0, 0.8, 0.2, 12.0), sample(2.0, 0.8, 0.8, 12.0)];
        let m = measurements_from_telemetry(&s, &opts(1, 1)).unwrap();
        assert_eq!(m.measurements.len(), 1);
        assert!(relative_eq!(m.measurements[0].energy_j_per_m, 20.0, epsilon = 1e-9, max_relative = 1e-9));
        let gap = [sample(0.0, 0.2, 0.5, 10.0), sample(100.0, 2.5, 0.5, 10.0)];
        let m = measurements_from_telemetry(&gap, &opts(3, 1)).unwrap();
        assert!(m.measurements.is_empty());
    }
}
