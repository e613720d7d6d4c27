//! Real robot measurements: the BorealTC wheel-service logs (a Clearpath Husky A200 on asphalt,
//! flooring, ice, sandy loam and snow; LaRocque et al., IROS 2024, CC0) turned into energy per
//! metre, and what their noise looks like.
//!
//! **The derivation** (docs/real-data.md). A run is a `pro_XX.csv` of `time,curL,curR,velL,velR`
//! (s, A, A, m/s, m/s). Between two consecutive samples (an *interval*) the robot draws the mean
//! of the two samples' `V · (|I_L| + |I_R|)` (trapezoidal rule, `V` the nominal bus voltage, 24 V
//! by default: the data has no voltage) and drives `dt · (v̄_L + v̄_R)/2` (the mean of the two
//! wheels' mean speeds). Each interval is one of:
//! - a **gap**: `dt > max_gap_s`;
//! - **stopped**: a wheel's mean speed is below `min_speed` in magnitude with the other not
//!   reversing — slow creeping and standing;
//! - **reverse**: a wheel's mean speed is below `−min_speed`;
//! - **turning**: both wheels forward but `|v̄_L − v̄_R| > straight_tol` (skid-steer turning
//!   costs several times straight driving on a Husky);
//! - **straight**: the rest (with `include_reverse`, also both wheels backwards within the
//!   tolerance).
//!
//! Consecutive straight intervals are accumulated into windows of `window_m` metres (an interval
//! that crosses a window's end is split in proportion to distance); each full window is one
//! *metre*: its energy divided by its length, J/m. Any other interval ends the window in progress
//! and its partial length is dropped (counted as `leftover_m`).
//!
//! The MIXED run labels each row with its terrain (a sixth column): its rows go to their
//! label's class, a change of label ends a window like a turn, and unlabelled rows are skipped.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// One row of a wheel-service log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time from the start of the run, s.
    pub t_s: f64,
    /// Left motor current, A.
    pub cur_l_a: f64,
    /// Right motor current, A.
    pub cur_r_a: f64,
    /// Left wheel speed, m/s.
    pub vel_l_m_per_s: f64,
    /// Right wheel speed, m/s.
    pub vel_r_m_per_s: f64,
}

/// What the reader skipped in one file, by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Skipped {
    /// Rows with fewer fields than the header, or an empty required field.
    pub short_rows: usize,
    /// Rows with a field that is not a finite number.
    pub non_numeric: usize,
    /// Rows whose time does not increase.
    pub non_increasing: usize,
    /// Rows without a terrain label (the MIXED run).
    pub unlabelled: usize,
    /// Columns besides the five (named in the header).
    pub extra_columns: Vec<String>,
}

/// A stretch of one log on one terrain.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Terrain class (the folder's name, or the MIXED run's label).
    pub class: String,
    /// `FOLDER/pro_XX` (with `#k` for the k-th labelled stretch of the MIXED run).
    pub run: String,
    /// The samples, time increasing.
    pub samples: Vec<Sample>,
}

/// A log file as read: its stretches and what was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct LogFile {
    /// `FOLDER/pro_XX.csv`.
    pub name: String,
    /// Rows read (excluding the header).
    pub rows: usize,
    /// What was skipped.
    pub skipped: Skipped,
    /// The stretches of one terrain each.
    pub runs: Vec<Run>,
}

/// Reads one `pro_XX.csv`; `folder` is its terrain folder (`MIXED` for the labelled run).
pub fn read_log(path: &Path, folder: &str) -> Result<LogFile> {
    let stem = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = format!("{folder}/{stem}.csv");
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let headers = rdr.headers().with_context(|| format!("{}: no header", path.display()))?.clone();
    let col = |n: &str| headers.iter().position(|h| h == n);
    let cols: Vec<usize> = ["time", "curL", "curR", "velL", "velR"]
        .iter()
        .map(|n| {
            col(n).with_context(|| {
                format!("{}: the header lacks `{n}` (found {:?})", path.display(), headers.iter().collect::<Vec<_>>())
            })
        })
        .collect::<Result<_>>()?;
    let label_col = col("terrain");
    let mut skipped = Skipped {
        extra_columns: headers
            .iter()
            .filter(|h| !["time", "curL", "curR", "velL", "velR"].contains(h))
            .map(str::to_owned)
            .collect(),
        ..Skipped::default()
    };
    let mut rows = 0;
    // (label, sample) in file order.
    let mut labelled: Vec<(String, Sample)> = Vec::new();
    for record in rdr.records() {
        let record = record.with_context(|| format!("{}: malformed CSV", path.display()))?;
        rows += 1;
        let fields: Vec<&str> = cols.iter().map(|&c| record.get(c).unwrap_or("")).collect();
        if fields.iter().any(|f| f.is_empty()) {
            skipped.short_rows += 1;
            continue;
        }
        let Ok(v) = fields.iter().map(|f| f.parse::<f64>()).collect::<Result<Vec<f64>, _>>() else {
            skipped.non_numeric += 1;
            continue;
        };
        if v.iter().any(|x| !x.is_finite()) {
            skipped.non_numeric += 1;
            continue;
        }
        let s = Sample { t_s: v[0], cur_l_a: v[1], cur_r_a: v[2], vel_l_m_per_s: v[3], vel_r_m_per_s: v[4] };
        if labelled.last().is_some_and(|(_, p)| s.t_s <= p.t_s) {
            skipped.non_increasing += 1;
            continue;
        }
        let label = match label_col {
            None => folder.to_owned(),
            Some(c) => match record.get(c).unwrap_or("") {
                "" => {
                    skipped.unlabelled += 1;
                    continue;
                }
                l => l.to_owned(),
            },
        };
        labelled.push((label, s));
    }
    // Stretches of one label. A skipped row between two labelled rows of one label does not end
    // the stretch; the gap rule of the derivation handles the missing time.
    let mut runs: Vec<Run> = Vec::new();
    for (label, s) in labelled {
        match runs.last_mut() {
            Some(r) if r.class == label => r.samples.push(s),
            _ => {
                let run = if label_col.is_some() {
                    format!("{folder}/{stem}#{}", runs.len() + 1)
                } else {
                    format!("{folder}/{stem}")
                };
                runs.push(Run { class: label, run, samples: vec![s] });
            }
        }
    }
    Ok(LogFile { name, rows, skipped, runs })
}

/// Reads every `FOLDER/pro_XX.csv` under `dir`, folders and files in name order.
pub fn read_dataset(dir: &Path) -> Result<Vec<LogFile>> {
    let mut folders: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the BorealTC folder {} (--dir)", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut out = Vec::new();
    for f in folders {
        let folder = f.file_name().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let mut files: Vec<_> = std::fs::read_dir(&f)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .collect();
        files.sort();
        for p in files {
            out.push(read_log(&p, &folder)?);
        }
    }
    if out.is_empty() {
        bail!("{}: no FOLDER/pro_XX.csv files; is it the BorealTC data folder?", dir.display());
    }
    Ok(out)
}

/// The derivation's settings (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivation {
    /// Nominal bus voltage, V.
    pub voltage_v: f64,
    /// Largest `|v̄_L − v̄_R|` of a straight interval, m/s.
    pub straight_tol_m_per_s: f64,
    /// A wheel slower than this is stopped (or, below its negative, reversing), m/s.
    pub min_speed_m_per_s: f64,
    /// Longer intervals are gaps, s.
    pub max_gap_s: f64,
    /// Length of one window, m.
    pub window_m: f64,
    /// Count straight driving backwards (both wheels below `−min_speed`, within the tolerance)
    /// as straight driving too (default false: forward only).
    pub include_reverse: bool,
}

impl Default for Derivation {
    fn default() -> Self {
        Self {
            voltage_v: 24.0,
            straight_tol_m_per_s: 0.15,
            min_speed_m_per_s: 0.05,
            max_gap_s: 1.0,
            window_m: 1.0,
            include_reverse: false,
        }
    }
}

impl Derivation {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        for (name, v, lo, hi) in [
            ("--voltage-v", self.voltage_v, 0.0, 1e4),
            ("--straight-tol", self.straight_tol_m_per_s, 0.0, 100.0),
            ("--min-speed", self.min_speed_m_per_s, 0.0, 100.0),
            ("--max-gap-s", self.max_gap_s, 0.0, 1e6),
            ("--window-m", self.window_m, 0.0, 1e4),
        ] {
            if !(v.is_finite() && v > lo && v <= hi) {
                bail!("{name} must be in ({lo}, {hi}], got {v}");
            }
        }
        Ok(())
    }
}

/// How an interval is classified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Motion {
    /// Driving straight forward.
    Straight,
    /// Both wheels forward at different speeds.
    Turning,
    /// A wheel (nearly) still.
    Stopped,
    /// A wheel backwards.
    Reverse,
    /// Too long between the samples.
    Gap,
}

/// One metre (window) of straight driving.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metre {
    /// Terrain class.
    pub class: String,
    /// `FOLDER/pro_XX` (`#k` for the MIXED run's stretches).
    pub run: String,
    /// Index of the metre within its run, from 0 (consecutive indices are adjacent metres only
    /// within one straight stretch; see `stretch`).
    pub metre: usize,
    /// Index of the straight stretch within the run, from 0.
    pub stretch: usize,
    /// Time the metre starts, s from the run's start.
    pub t_start_s: f64,
    /// Mean speed over the metre, m/s.
    pub speed_m_per_s: f64,
    /// Energy per metre, J/m.
    pub energy_j_per_m: f64,
}

/// Seconds and metres of a run by motion.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Breakdown {
    /// Seconds per motion.
    pub seconds: BTreeMap<Motion, f64>,
    /// Metres driven per motion (wheel odometry).
    pub distance_m: BTreeMap<Motion, f64>,
    /// Straight driving dropped at the end of stretches (partial windows), m.
    pub leftover_m: f64,
}

/// The metres of one run, and where its time went.
pub fn metres(run: &Run, d: &Derivation) -> (Vec<Metre>, Breakdown) {
    let mut out = Vec::new();
    let mut bd = Breakdown::default();
    let (mut acc_e, mut acc_d, mut acc_t, mut t_start) = (0.0, 0.0, 0.0, None::<f64>);
    let mut stretch = 0usize;
    let mut in_stretch = false;
    for w in run.samples.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = b.t_s - a.t_s;
        let vl = 0.5 * (a.vel_l_m_per_s + b.vel_l_m_per_s);
        let vr = 0.5 * (a.vel_r_m_per_s + b.vel_r_m_per_s);
        let backwards = vl < -d.min_speed_m_per_s && vr < -d.min_speed_m_per_s;
        let motion = if dt > d.max_gap_s {
            Motion::Gap
        } else if d.include_reverse && backwards && (vl - vr).abs() <= d.straight_tol_m_per_s {
            Motion::Straight
        } else if vl < -d.min_speed_m_per_s || vr < -d.min_speed_m_per_s {
            Motion::Reverse
        } else if vl < d.min_speed_m_per_s || vr < d.min_speed_m_per_s {
            Motion::Stopped
        } else if (vl - vr).abs() > d.straight_tol_m_per_s {
            Motion::Turning
        } else {
            Motion::Straight
        };
        let dist = dt * 0.5 * (vl + vr).abs();
        *bd.seconds.entry(motion).or_default() += dt;
        *bd.distance_m.entry(motion).or_default() += dist.max(0.0);
        if motion != Motion::Straight {
            bd.leftover_m += acc_d;
            (acc_e, acc_d, acc_t, t_start) = (0.0, 0.0, 0.0, None);
            if in_stretch {
                stretch += 1;
                in_stretch = false;
            }
            continue;
        }
        in_stretch = true;
        let power = |s: Sample| d.voltage_v * (s.cur_l_a.abs() + s.cur_r_a.abs());
        let energy = 0.5 * (power(a) + power(b)) * dt;
        // Split the interval at window ends, in proportion to distance.
        let (mut e_left, mut d_left, mut t_left, mut t0) = (energy, dist, dt, a.t_s);
        while acc_d + d_left >= d.window_m {
            let f = (d.window_m - acc_d) / d_left;
            let (e, t) = (acc_e + f * e_left, acc_t + f * t_left);
            out.push(Metre {
                class: run.class.clone(),
                run: run.run.clone(),
                metre: out.len(),
                stretch,
                t_start_s: t_start.unwrap_or(t0),
                speed_m_per_s: d.window_m / t,
                energy_j_per_m: e / d.window_m,
            });
            t0 += f * t_left;
            (e_left, d_left, t_left) = ((1.0 - f) * e_left, (1.0 - f) * d_left, (1.0 - f) * t_left);
            (acc_e, acc_d, acc_t, t_start) = (0.0, 0.0, 0.0, None);
        }
        acc_e += e_left;
        acc_d += d_left;
        acc_t += t_left;
        t_start.get_or_insert(t0);
    }
    bd.leftover_m += acc_d;
    (out, bd)
}

/// Every run's metres, in dataset order, and the breakdown per class.
pub fn all_metres(files: &[LogFile], d: &Derivation) -> (Vec<Metre>, BTreeMap<String, Breakdown>) {
    let mut all = Vec::new();
    let mut per_class: BTreeMap<String, Breakdown> = BTreeMap::new();
    for f in files {
        for r in &f.runs {
            let (m, bd) = metres(r, d);
            all.extend(m);
            let c = per_class.entry(r.class.clone()).or_default();
            for (k, v) in bd.seconds {
                *c.seconds.entry(k).or_default() += v;
            }
            for (k, v) in bd.distance_m {
                *c.distance_m.entry(k).or_default() += v;
            }
            c.leftover_m += bd.leftover_m;
        }
    }
    all.sort_by(|a, b| (&a.class, &a.run, a.metre).cmp(&(&b.class, &b.run, b.metre)));
    (all, per_class)
}

/// The metres as the tidy CSV `class,run,metre,stretch,t_start_s,speed_m_per_s,energy_j_per_m`.
pub fn metres_csv(metres: &[Metre]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for m in metres {
        w.serialize(m)?;
    }
    Ok(String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?)?)
}

/// Quantile `q` of sorted values (linear interpolation, like numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    #[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "an index")]
    let (pos, n) = (q * (sorted.len() - 1) as f64, sorted.len());
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "an index in range")]
    let i = (pos.floor() as usize).min(n - 1);
    let j = (i + 1).min(n - 1);
    #[allow(clippy::cast_precision_loss, reason = "an index")]
    let f = pos - i as f64;
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// The per-class noise statistics of docs/real-data.md.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassNoise {
    /// Terrain class.
    pub class: String,
    /// Metres.
    pub n: usize,
    /// Runs with at least one metre.
    pub runs: usize,
    /// Median, J/m.
    pub median: f64,
    /// Mean, J/m.
    pub mean: f64,
    /// Standard deviation, J/m.
    pub std: f64,
    /// 25th and 75th percentiles, J/m.
    pub iqr: (f64, f64),
    /// 5th and 95th percentiles, J/m.
    pub p5_p95: (f64, f64),
    /// Median absolute deviation × 1.4826 (the std a Gaussian with that MAD has), J/m.
    pub robust_std: f64,
    /// Skewness.
    pub skewness: f64,
    /// Excess kurtosis (0 for a Gaussian).
    pub excess_kurtosis: f64,
    /// Share of metres beyond 3 robust stds of the median.
    pub beyond_3_robust_std: f64,
    /// Autocorrelation at metre lags 1..=20: the correlation coefficient of the pairs of metres
    /// `k` apart within one straight stretch (NaN with fewer than 10 pairs).
    pub acf: Vec<f64>,
    /// Std of the per-run medians (runs with ≥ 5 metres), J/m.
    pub between_run_std: f64,
}

/// Noise statistics per class.
pub fn class_noise(metres: &[Metre]) -> Vec<ClassNoise> {
    let mut by_class: BTreeMap<&str, Vec<&Metre>> = BTreeMap::new();
    for m in metres {
        by_class.entry(&m.class).or_default().push(m);
    }
    by_class
        .into_iter()
        .map(|(class, ms)| {
            let mut v: Vec<f64> = ms.iter().map(|m| m.energy_j_per_m).collect();
            v.sort_by(f64::total_cmp);
            #[allow(clippy::cast_precision_loss, reason = "counts")]
            let n = v.len() as f64;
            let mean = v.iter().sum::<f64>() / n;
            let m2 = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
            let m3 = v.iter().map(|x| (x - mean).powi(3)).sum::<f64>() / n;
            let m4 = v.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n;
            let median = quantile(&v, 0.5);
            let mut dev: Vec<f64> = v.iter().map(|x| (x - median).abs()).collect();
            dev.sort_by(f64::total_cmp);
            let robust_std = 1.4826 * quantile(&dev, 0.5);
            #[allow(clippy::cast_precision_loss, reason = "counts")]
            let beyond = v.iter().filter(|x| (*x - median).abs() > 3.0 * robust_std).count() as f64 / n;
            // Autocorrelation within stretches: the correlation coefficient of the pairs
            // (metre i, metre i + k) of one run and one straight stretch.
            let acf = (1..=20)
                .map(|k| {
                    let pairs: Vec<(f64, f64)> = ms
                        .windows(k + 1)
                        .filter(|w| {
                            w[0].run == w[k].run && w[0].stretch == w[k].stretch && w[k].metre == w[0].metre + k
                        })
                        .map(|w| (w[0].energy_j_per_m, w[k].energy_j_per_m))
                        .collect();
                    if pairs.len() < 10 {
                        return f64::NAN;
                    }
                    #[allow(clippy::cast_precision_loss, reason = "counts")]
                    let n = pairs.len() as f64;
                    let (ma, mb) =
                        (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
                    let cov = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum::<f64>();
                    let va = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum::<f64>();
                    let vb = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum::<f64>();
                    if va > 0.0 && vb > 0.0 { cov / (va * vb).sqrt() } else { f64::NAN }
                })
                .collect();
            let mut per_run: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
            for m in &ms {
                per_run.entry(&m.run).or_default().push(m.energy_j_per_m);
            }
            let runs = per_run.len();
            let medians: Vec<f64> = per_run
                .into_values()
                .filter(|r| r.len() >= 5)
                .map(|mut r| {
                    r.sort_by(f64::total_cmp);
                    quantile(&r, 0.5)
                })
                .collect();
            #[allow(clippy::cast_precision_loss, reason = "counts")]
            let between_run_std = if medians.len() >= 2 {
                let mm = medians.iter().sum::<f64>() / medians.len() as f64;
                (medians.iter().map(|x| (x - mm).powi(2)).sum::<f64>() / (medians.len() - 1) as f64).sqrt()
            } else {
                f64::NAN
            };
            ClassNoise {
                class: class.to_owned(),
                n: v.len(),
                runs,
                median,
                mean,
                std: m2.sqrt(),
                iqr: (quantile(&v, 0.25), quantile(&v, 0.75)),
                p5_p95: (quantile(&v, 0.05), quantile(&v, 0.95)),
                robust_std,
                skewness: m3 / m2.powf(1.5),
                excess_kurtosis: m4 / (m2 * m2) - 3.0,
                beyond_3_robust_std: beyond,
                acf,
                between_run_std,
            }
        })
        .collect()
}

/// The GP model of one class's metres fitted by marginal likelihood: a constant mean (the
/// class mean), a squared-exponential along the track with `signal_std` and `length_scale_m`,
/// and white noise `noise_std` — the model "ours" assumes for a class — beside white noise alone.
#[derive(Debug, Clone, PartialEq)]
pub struct GpFit {
    /// Terrain class.
    pub class: String,
    /// Metres fitted.
    pub n: usize,
    /// Best `σ_ε`, J/m.
    pub noise_std: f64,
    /// Best `σ_f`, J/m.
    pub signal_std: f64,
    /// Best length scale along the track, m.
    pub length_scale_m: f64,
    /// Its log marginal likelihood.
    pub lml: f64,
    /// The best white-noise-only model's log marginal likelihood (σ_f = 0).
    pub lml_white: f64,
}

/// The grids of the exhaustive search of [`fit_gp`]: J/m, J/m, m.
pub const FIT_NOISE: [f64; 7] = [5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0];
/// Signal stds searched, J/m (0 is the white-noise model).
pub const FIT_SIGNAL: [f64; 8] = [0.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0, 640.0];
/// Length scales searched, m.
pub const FIT_LENGTH: [f64; 7] = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];

/// Fits [`GpFit`] per class on an exhaustive grid ([`FIT_NOISE`] × [`FIT_SIGNAL`] ×
/// [`FIT_LENGTH`]). Each straight stretch is an independent series (metres of different
/// stretches are not adjacent on the ground), so the likelihood is the sum over stretches.
pub fn fit_gp(metres: &[Metre], window_m: f64) -> Result<Vec<GpFit>> {
    let mut groups: BTreeMap<&str, BTreeMap<(&str, usize), Vec<&Metre>>> = BTreeMap::new();
    for m in metres {
        groups.entry(&m.class).or_default().entry((&m.run, m.stretch)).or_default().push(m);
    }
    let mut out = Vec::new();
    for (class, stretches) in groups {
        let all: Vec<f64> = stretches.values().flatten().map(|m| m.energy_j_per_m).collect();
        #[allow(clippy::cast_precision_loss, reason = "counts")]
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let series: Vec<(Vec<terrawatt_gp::Point>, Vec<f64>)> = stretches
            .values()
            .map(|ms| {
                let first = ms[0].metre;
                #[allow(clippy::cast_precision_loss, reason = "metre indices")]
                let points =
                    ms.iter().map(|m| terrawatt_gp::Point::new((m.metre - first) as f64 * window_m, 0.0)).collect();
                (points, ms.iter().map(|m| m.energy_j_per_m).collect())
            })
            .collect();
        let lml = |signal_std: f64, length_scale_m: f64, noise: f64| -> Result<f64> {
            let h = terrawatt_gp::Hyperparameters { mean, signal_std, length_scale_m, offset_std: 0.0 };
            let mut total = 0.0;
            for (p, v) in &series {
                let mut g = terrawatt_gp::Gp::new(h, noise)?;
                g.add(p, v)?;
                total += g.log_marginal_likelihood();
            }
            Ok(total)
        };
        let mut best = (f64::NEG_INFINITY, 0.0, 0.0, 0.0);
        let mut white = f64::NEG_INFINITY;
        for &noise in &FIT_NOISE {
            for &signal in &FIT_SIGNAL {
                for &len in &FIT_LENGTH {
                    if signal == 0.0 && len > FIT_LENGTH[0] {
                        continue;
                    }
                    let l = lml(signal, len, noise)?;
                    if signal == 0.0 {
                        white = white.max(l);
                    }
                    if l > best.0 {
                        best = (l, noise, signal, len);
                    }
                }
            }
        }
        out.push(GpFit {
            class: class.to_owned(),
            n: all.len(),
            noise_std: best.1,
            signal_std: best.2,
            length_scale_m: best.3,
            lml: best.0,
            lml_white: white,
        });
    }
    Ok(out)
}

/// One class's real series for the study worlds (docs/studies.md, "Worlds of real
/// measurements"): its metres in dataset order (run by run, stretch by stretch) and the
/// statistics the priors use.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassSeries {
    /// Terrain name.
    pub name: String,
    /// J/m, consecutive values adjacent on the ground within a stretch.
    pub values: Vec<f64>,
    /// 10th percentile, J/m (the informative prior's lower bound).
    pub p10: f64,
    /// Median, J/m.
    pub median: f64,
    /// Mean, J/m (what a path's expected energy sums; heavy tails put it far above the median
    /// on asphalt).
    pub mean: f64,
    /// 1.4826 · MAD, J/m.
    pub robust_std: f64,
    /// Sample standard deviation of every metre, J/m (tails included: asphalt's is 20 times its
    /// robust std).
    pub std: f64,
    /// Std of the per-run medians, J/m.
    pub between_run_std: f64,
}

/// The five terrains' series, classes 0–4 in name order (ASPHALT, FLOORING, ICE, SANDY_LOAM,
/// SNOW).
pub fn study_series(metres: &[Metre]) -> Result<Vec<ClassSeries>> {
    let noise = class_noise(metres);
    if noise.len() < 2 {
        bail!("the BorealTC data gives {} classes with metres; the study worlds need at least two", noise.len());
    }
    Ok(noise
        .into_iter()
        .map(|c| {
            let values: Vec<f64> = metres.iter().filter(|m| m.class == c.class).map(|m| m.energy_j_per_m).collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            ClassSeries {
                name: c.class,
                p10: quantile(&sorted, 0.1),
                median: c.median,
                mean: c.mean,
                robust_std: c.robust_std,
                std: c.std,
                between_run_std: if c.between_run_std.is_finite() { c.between_run_std } else { c.robust_std },
                values,
            }
        })
        .collect())
}

/// The repository's copy of the dataset: `data/borealtc/` of the source tree this crate was
/// built from, if it is still there. It is the default of `terrawatt data borealtc --dir`,
/// `terrawatt study --data-dir` and Python's `data_dir`, so a clone (or a `cargo install
/// --path`, `pip install ./crates/python` from it) needs no argument; a build from a package
/// registry, or a clone that was moved or deleted, has none and the folder must be given. The
/// working directory plays no part.
pub fn repository_copy() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc");
    dir.is_dir().then(|| dir.canonicalize().unwrap_or(dir))
}

/// The data folder to read: `given` if there is one, else the [`repository_copy`]; an error
/// that says how to give one if neither is there.
pub fn data_dir(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(dir) = given {
        return Ok(dir.to_owned());
    }
    repository_copy().with_context(|| {
        format!(
            "no BorealTC data folder was given, and the repository's copy ({}) is not there; give the folder of the dataset's `pro_XX.csv` files (e.g. a clone's data/borealtc)",
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc").display()
        )
    })
}

/// Reads the dataset in `dir` with the default derivation and returns the series of the
/// `borealtc` study family (what `terrawatt study --data-dir` loads).
pub fn load_study_series(dir: &Path) -> Result<Vec<ClassSeries>> {
    let files = read_dataset(dir)?;
    let (metres, _) = all_metres(&files, &Derivation::default());
    study_series(&metres)
}

/// The summary report (Markdown): what was read and skipped, where the time went, the metres
/// and their noise, and how the derivation's choices move the result.
pub fn summary_markdown(files: &[LogFile], d: &Derivation) -> String {
    let (ms, per_class) = all_metres(files, d);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "BorealTC wheel-service logs → energy per metre (`terrawatt data borealtc`): V = {} V (nominal), straight = both \
         wheels ≥ {} m/s{} and |v̄_L − v̄_R| ≤ {} m/s, gaps > {} s, windows of {} m.\n",
        d.voltage_v,
        d.min_speed_m_per_s,
        if d.include_reverse { " (or both ≤ its negative)" } else { "" },
        d.straight_tol_m_per_s,
        d.max_gap_s,
        d.window_m
    );
    let _ = writeln!(s, "## Read and skipped\n");
    let _ = writeln!(
        s,
        "| file | rows | stretches | skipped: short | non-numeric | not increasing | unlabelled | extra columns |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for f in files {
        let k = &f.skipped;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            f.name,
            f.rows,
            f.runs.len(),
            k.short_rows,
            k.non_numeric,
            k.non_increasing,
            k.unlabelled,
            if k.extra_columns.is_empty() { "—".to_owned() } else { k.extra_columns.join(", ") }
        );
    }
    let _ = writeln!(s, "\n## Where the time went (seconds; metres of wheel odometry)\n");
    let _ = writeln!(
        s,
        "| class | straight | turning | stopped | reverse | gap | straight m | dropped partial windows m |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for (c, bd) in &per_class {
        let sec = |m| bd.seconds.get(&m).copied().unwrap_or(0.0);
        let _ = writeln!(
            s,
            "| {c} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            sec(Motion::Straight),
            sec(Motion::Turning),
            sec(Motion::Stopped),
            sec(Motion::Reverse),
            sec(Motion::Gap),
            bd.distance_m.get(&Motion::Straight).copied().unwrap_or(0.0),
            bd.leftover_m
        );
    }
    let _ = writeln!(s, "\n## Metres and their noise (J/m)\n");
    let _ = writeln!(
        s,
        "| class | metres | runs | median | IQR | 5–95% | robust std | std | skew | excess kurtosis | beyond 3 robust std | lag-1/5/20 autocorrelation | between-run std of medians |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for c in class_noise(&ms) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.0} | {:.0}–{:.0} | {:.0}–{:.0} | {:.0} | {:.0} | {:.2} | {:.1} | {:.1}% | {:.2} / {:.2} / {:.2} | {:.0} |",
            c.class,
            c.n,
            c.runs,
            c.median,
            c.iqr.0,
            c.iqr.1,
            c.p5_p95.0,
            c.p5_p95.1,
            c.robust_std,
            c.std,
            c.skewness,
            c.excess_kurtosis,
            100.0 * c.beyond_3_robust_std,
            c.acf[0],
            c.acf[4],
            c.acf[19],
            c.between_run_std
        );
    }
    let _ = writeln!(s, "\n## The GP model fitted by marginal likelihood (per class, along the track)\n");
    let _ = writeln!(
        s,
        "Constant mean (the class mean) + squared exponential (σ_f, ℓ) + white noise σ_ε, each straight stretch an \
         independent series; exhaustive grid σ_ε ∈ {{5…320}}, σ_f ∈ {{0, 10…640}}, ℓ ∈ {{1…64}} m (powers of 2).\n"
    );
    let _ = writeln!(
        s,
        "| class | metres | σ_ε (J/m) | σ_f (J/m) | ℓ (m) | log ML | log ML, white noise only | smooth share of the variance |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    match fit_gp(&ms, d.window_m) {
        Ok(fits) => {
            for f in fits {
                let share = f.signal_std.powi(2) / (f.signal_std.powi(2) + f.noise_std.powi(2));
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.0}% |",
                    f.class,
                    f.n,
                    f.noise_std,
                    f.signal_std,
                    f.length_scale_m,
                    f.lml,
                    f.lml_white,
                    100.0 * share
                );
            }
        }
        Err(e) => {
            let _ = writeln!(s, "(the fit failed: {e:#})");
        }
    }
    let _ = writeln!(s, "\n## How the choices move the result (metres; median J/m)\n");
    let variants: [(&str, Derivation); 7] = [
        ("as above", *d),
        ("straight tol 0.05 m/s", Derivation { straight_tol_m_per_s: 0.05, ..*d }),
        ("straight tol 0.3 m/s", Derivation { straight_tol_m_per_s: 0.3, ..*d }),
        ("turns kept (tol 100 m/s)", Derivation { straight_tol_m_per_s: 100.0, ..*d }),
        ("min speed 0.2 m/s", Derivation { min_speed_m_per_s: 0.2, ..*d }),
        ("windows of 2 m", Derivation { window_m: 2.0, ..*d }),
        ("straight reversing counted", Derivation { include_reverse: true, ..*d }),
    ];
    let classes: Vec<String> = per_class.keys().cloned().collect();
    let _ = writeln!(s, "| derivation | {} |", classes.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(classes.len()));
    for (label, v) in variants {
        let (vm, _) = all_metres(files, &v);
        let noise = class_noise(&vm);
        let cells: Vec<String> = classes
            .iter()
            .map(|c| {
                noise.iter().find(|n| &n.class == c).map_or("0".to_owned(), |n| format!("{} ; {:.0}", n.n, n.median))
            })
            .collect();
        let _ = writeln!(s, "| {label} | {} |", cells.join(" | "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(samples: &[(f64, f64, f64, f64, f64)]) -> Run {
        Run {
            class: "T".into(),
            run: "T/pro_00".into(),
            samples: samples
                .iter()
                .map(|&(t, il, ir, vl, vr)| Sample {
                    t_s: t,
                    cur_l_a: il,
                    cur_r_a: ir,
                    vel_l_m_per_s: vl,
                    vel_r_m_per_s: vr,
                })
                .collect(),
        }
    }

    #[test]
    fn straight_driving_at_constant_current_gives_its_energy_per_metre() {
        // 0.5 m/s, 2 A + 3 A at 24 V: 120 W over 0.5 m/s = 240 J/m. 0.25 s steps, 5 s: 2.5 m → 2
        // metres and 0.5 m dropped.
        let s: Vec<_> = (0..=20).map(|k| (0.25 * f64::from(k), 2.0, -3.0, 0.5, 0.5)).collect();
        let (m, bd) = metres(&run(&s), &Derivation::default());
        assert_eq!(m.len(), 2);
        for x in &m {
            assert!((x.energy_j_per_m - 240.0).abs() < 1e-9, "{x:?}");
            assert!((x.speed_m_per_s - 0.5).abs() < 1e-9);
        }
        assert!((m[1].t_start_s - 2.0).abs() < 1e-9, "{:?}", m[1]);
        assert!((bd.leftover_m - 0.5).abs() < 1e-9);
        assert!((bd.seconds[&Motion::Straight] - 5.0).abs() < 1e-9);
    }

    #[test]
    fn turns_stops_reverse_and_gaps_end_windows_and_are_excluded() {
        let mut s = vec![(0.0, 1.0, 1.0, 0.5, 0.5), (1.0, 1.0, 1.0, 0.5, 0.5), (1.5, 1.0, 1.0, 0.5, 0.5)];
        // A turn (0.5 vs 0.1 m/s) — its energy never enters a metre.
        s.push((2.0, 50.0, 50.0, 0.5, 0.1));
        s.push((2.5, 1.0, 1.0, 0.5, 0.5));
        // Straight again for 2 s: 1 m.
        s.push((3.5, 1.0, 1.0, 0.5, 0.5));
        s.push((4.5, 1.0, 1.0, 0.5, 0.5));
        // A stop, a reverse and a gap.
        s.push((5.0, 1.0, 1.0, 0.0, 0.0));
        s.push((5.5, 1.0, 1.0, 0.0, 0.0));
        s.push((6.0, 1.0, 1.0, -0.5, -0.5));
        s.push((9.5, 1.0, 1.0, 0.5, 0.5));
        let (m, bd) = metres(&run(&s), &Derivation::default());
        // 0.75 m before the turn (dropped); after it 1 m at 48 W / 0.5 m/s = 96 J/m.
        assert_eq!(m.len(), 1, "{m:?}");
        assert!((m[0].energy_j_per_m - 96.0).abs() < 1e-9, "{m:?}");
        assert_eq!(m[0].stretch, 1);
        assert!(bd.seconds[&Motion::Turning] > 0.0 && bd.seconds[&Motion::Gap] > 3.0);
        assert!(bd.seconds.contains_key(&Motion::Stopped) && bd.seconds.contains_key(&Motion::Reverse));
        // Keeping the turns (a huge tolerance) puts the turn's energy into a metre.
        let (m, _) = metres(&run(&s), &Derivation { straight_tol_m_per_s: 100.0, ..Derivation::default() });
        assert!(m.iter().any(|x| x.energy_j_per_m > 500.0), "{m:?}");
    }

    #[test]
    fn an_interval_longer_than_a_window_gives_several_metres() {
        let s = [(0.0, 1.0, 1.0, 1.0, 1.0), (0.9, 1.0, 1.0, 1.0, 1.0)];
        let d = Derivation { window_m: 0.3, ..Derivation::default() };
        let (m, bd) = metres(&run(&s), &d);
        assert_eq!(m.len(), 3);
        assert!(m.iter().all(|x| (x.energy_j_per_m - 48.0).abs() < 1e-9), "{m:?}");
        assert!(bd.leftover_m.abs() < 1e-9);
    }

    #[test]
    fn the_reader_reports_what_it_skips_and_splits_labelled_runs() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pro_00.csv");
        std::fs::write(
            &p,
            "time,curL,curR,velL,velR,terrain\n0,1,1,0.5,0.5,\n0.5,1,1,0.5,0.5,ICE\n1.0,1,1,0.5,0.5,ICE\n1.0,1,1,0.5,0.5,ICE\n1.5,x,1,0.5,0.5,ICE\n2.0,1\n2.5,1,1,0.5,0.5,SNOW\n",
        )
        .unwrap();
        let f = read_log(&p, "MIXED").unwrap();
        assert_eq!(f.rows, 7);
        assert_eq!(
            f.skipped,
            Skipped {
                short_rows: 1,
                non_numeric: 1,
                non_increasing: 1,
                unlabelled: 1,
                extra_columns: vec!["terrain".into()]
            }
        );
        assert_eq!(f.runs.len(), 2);
        assert_eq!(
            (f.runs[0].class.as_str(), f.runs[0].run.as_str(), f.runs[0].samples.len()),
            ("ICE", "MIXED/pro_00#1", 2)
        );
        assert_eq!((f.runs[1].class.as_str(), f.runs[1].run.as_str()), ("SNOW", "MIXED/pro_00#2"));
        std::fs::write(&p, "t,curL\n1,2\n").unwrap();
        assert!(read_log(&p, "ICE").unwrap_err().to_string().contains("lacks `time`"));
    }

    #[test]
    #[allow(clippy::needless_range_loop, reason = "a dense Cholesky written out by index")]
    #[allow(clippy::cast_precision_loss, reason = "sample indices of a series (a few thousand) are exact in f64")]
    fn the_fit_finds_the_model_that_made_the_data() {
        // Two stretches of 60 metres from a GP with σ_f = 80, ℓ = 8 m, σ_ε = 20: the grid point
        // nearest the truth must win over white noise by a wide margin.
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let h = terrawatt_gp::Hyperparameters { mean: 0.0, signal_std: 80.0, length_scale_m: 8.0, offset_std: 0.0 };
        let mut ms = Vec::new();
        for stretch in 0..2 {
            let n = 60;
            // Sample the smooth part through its Cholesky factor (a dense one, written here).
            let k = |i: usize, j: usize| {
                h.kernel(terrawatt_gp::Point::new(i as f64, 0.0), terrawatt_gp::Point::new(j as f64, 0.0))
                    + if i == j { 1e-6 } else { 0.0 }
            };
            let mut l = vec![vec![0.0; n]; n];
            for i in 0..n {
                for j in 0..=i {
                    let s: f64 = (0..j).map(|m| l[i][m] * l[j][m]).sum();
                    l[i][j] = if i == j { (k(i, i) - s).sqrt() } else { (k(i, j) - s) / l[j][j] };
                }
            }
            let z: Vec<f64> = (0..n).map(|_| rand_distr::StandardNormal.sample(&mut rng)).collect();
            for i in 0..n {
                let f: f64 = (0..=i).map(|j| l[i][j] * z[j]).sum();
                let e: f64 = rand_distr::StandardNormal.sample(&mut rng);
                ms.push(Metre {
                    class: "A".into(),
                    run: "A/r".into(),
                    metre: stretch * 100 + i,
                    stretch,
                    t_start_s: 0.0,
                    speed_m_per_s: 1.0,
                    energy_j_per_m: 400.0 + f + 20.0 * e,
                });
            }
        }
        let fit = &fit_gp(&ms, 1.0).unwrap()[0];
        assert_eq!(fit.n, 120);
        assert!((40.0..=160.0).contains(&fit.signal_std), "{fit:?}");
        assert!((4.0..=16.0).contains(&fit.length_scale_m), "{fit:?}");
        assert!((10.0..=40.0).contains(&fit.noise_std), "{fit:?}");
        assert!(fit.lml > fit.lml_white + 50.0, "{fit:?}");
    }

    #[test]
    fn statistics_on_known_values() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((quantile(&v, 0.5) - 3.0).abs() < 1e-12);
        assert!((quantile(&v, 0.25) - 2.0).abs() < 1e-12);
        assert!((quantile(&v, 0.1) - 1.4).abs() < 1e-12);
        // A perfectly alternating series has lag-1 autocorrelation −1 and lag-2 +1.
        let ms: Vec<Metre> = (0..40)
            .map(|i| Metre {
                class: "A".into(),
                run: "A/r".into(),
                metre: i,
                stretch: 0,
                t_start_s: 0.0,
                speed_m_per_s: 1.0,
                energy_j_per_m: if i % 2 == 0 { 10.0 } else { 20.0 },
            })
            .collect();
        let n = &class_noise(&ms)[0];
        assert!((n.acf[0] + 1.0).abs() < 1e-9 && (n.acf[1] - 1.0).abs() < 1e-9, "{:?}", &n.acf[..2]);
        assert!((n.median - 15.0).abs() < 1e-12 && n.skewness.abs() < 1e-12);
        assert!((n.excess_kurtosis + 2.0).abs() < 1e-9, "a two-point distribution has excess kurtosis −2");
    }
}
