//! The study presets: the variants of "ours" each runs beside the four methods, and the
//! preset table `terrawatt study --preset` names.

use anyhow::Result;

use crate::families::{Family, Prior};

/// A variant of "ours" that a study runs beside the four methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Name in `episodes.csv`.
    pub name: &'static str,
    /// Use the honest prior ([`crate::families::honest_config`]) instead of the admissible one.
    pub honest_prior: bool,
    /// Plan on `mean − κ·std`.
    pub kappa: f64,
    /// Replan interval instead of the preset's.
    pub replan_every: Option<usize>,
    /// Initial cost of every class instead of the admissible bounds (`Init::High`).
    pub high_init_j_per_m: Option<f64>,
    /// Measurement noise std instead of 1 J/m.
    pub noise_std: Option<f64>,
    /// Fraction of cells the robot's segmentation gets wrong ([`crate::families::mislabel`]).
    pub mislabel_fraction: Option<f64>,
    /// Fit each class's hyperparameters by maximum likelihood during the run.
    pub fit_hyperparameters: bool,
    /// Run `k` robots ([`crate::families::fleet_endpoints`]), sharing one GP (`true`) or each
    /// with its own (`false`); the row's energies are the fleet's sums.
    pub fleet: Option<(usize, bool)>,
    /// Measure through simulated telemetry instead of truth + Gaussian noise, with this turning
    /// energy in J/rad ([`telemetry_sensor`] gives the rest of the logger).
    pub telemetry_turn_j_per_rad: Option<f64>,
    /// Winsorise measurements at `median ± k·1.4826·MAD` of their class (robust update).
    pub outlier_clip_k: Option<f64>,
}

/// The logger of the telemetry ablation: a 25 kg robot with η = 0.6 whose flat-ground power
/// follows the environment's truth cell by cell, 0.5 m/s, 10 Hz, 24 V with σ_V = 0.05 V and
/// σ_I = 0.08 A (about 0.9 J/m of noise per 1 m cell; the plain `ours` has 1 J/m), turns spread over
/// 0.6 s; `measure` with 1 s gaps and 0.1 m minimum visits.
pub fn telemetry_sensor(turn_j_per_rad: f64, seed: u64) -> Result<terrawatt_nav::TelemetrySensor> {
    let sim = terrawatt_energy::telemetry_sim::TelemetrySimulator {
        model: terrawatt_energy::RobotModel::new(25.0, 0.6, [])?,
        speed_m_per_s: 0.5,
        turn_energy_j_per_rad: turn_j_per_rad,
        turn_duration_s: 0.6,
        rate_hz: 10.0,
        voltage_v: 24.0,
        voltage_noise_std: 0.05,
        current_noise_std: 0.08,
        seed,
    };
    Ok(terrawatt_nav::TelemetrySensor::new(sim, 1.0, 0.1)?.with_truth_costs())
}

impl Variant {
    /// The paper-faithful "ours" under another name (fields are then overridden).
    pub const fn faithful(name: &'static str) -> Self {
        Self {
            name,
            honest_prior: false,
            kappa: 0.0,
            replan_every: None,
            high_init_j_per_m: None,
            noise_std: None,
            mislabel_fraction: None,
            fit_hyperparameters: false,
            fleet: None,
            telemetry_turn_j_per_rad: None,
            outlier_clip_k: None,
        }
    }
}

/// The extended-method variants the default presets run.
pub const EXTENDED: [Variant; 5] = [
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, kappa: 0.5, ..Variant::faithful("ours-honest-k0.5") },
    Variant { honest_prior: true, kappa: 1.0, ..Variant::faithful("ours-honest-k1") },
    Variant { fit_hyperparameters: true, ..Variant::faithful("ours-fit") },
    Variant { honest_prior: true, fit_hyperparameters: true, ..Variant::faithful("ours-honest-fit") },
];

/// The real-measurement worlds' variants: the extended ones, and the robust update (measurements
/// winsorised at 3 robust stds of their class) with the paper's prior and with the honest one.
pub const REAL: [Variant; 7] = [
    EXTENDED[0],
    EXTENDED[1],
    EXTENDED[2],
    EXTENDED[3],
    EXTENDED[4],
    Variant { outlier_clip_k: Some(3.0), ..Variant::faithful("ours-robust") },
    Variant { honest_prior: true, outlier_clip_k: Some(3.0), ..Variant::faithful("ours-honest-robust") },
];

/// Ablation of the replanning interval `m` (the paper's is 10, the plain `ours`).
pub const ABLATION_M: [Variant; 4] = [
    Variant { replan_every: Some(1), ..Variant::faithful("ours-m1") },
    Variant { replan_every: Some(5), ..Variant::faithful("ours-m5") },
    Variant { replan_every: Some(20), ..Variant::faithful("ours-m20") },
    Variant { replan_every: Some(50), ..Variant::faithful("ours-m50") },
];

/// Ablation of the initialisation: a high initial cost (200 J/m, above every true level).
pub const ABLATION_INIT: [Variant; 1] =
    [Variant { high_init_j_per_m: Some(200.0), ..Variant::faithful("ours-high-init") }];

/// Ablation of segmentation errors: the robot plans with a class map of which 5–30% of the cells
/// are wrong, the truth keeps the right labels.
pub const ABLATION_SEGMENTATION: [Variant; 4] = [
    Variant { mislabel_fraction: Some(0.05), ..Variant::faithful("ours-seg5") },
    Variant { mislabel_fraction: Some(0.10), ..Variant::faithful("ours-seg10") },
    Variant { mislabel_fraction: Some(0.20), ..Variant::faithful("ours-seg20") },
    Variant { mislabel_fraction: Some(0.30), ..Variant::faithful("ours-seg30") },
];

/// Several robots: 3 and 6 robots sharing one GP, against the same robots each with its own.
pub const FLEET: [Variant; 4] = [
    Variant { fleet: Some((3, true)), ..Variant::faithful("ours-fleet3-shared") },
    Variant { fleet: Some((3, false)), ..Variant::faithful("ours-fleet3-independent") },
    Variant { fleet: Some((6, true)), ..Variant::faithful("ours-fleet6-shared") },
    Variant { fleet: Some((6, false)), ..Variant::faithful("ours-fleet6-independent") },
];

/// Several robots with the extended method (honest class-offset prior), sharing one GP or not.
pub const FLEET_EXTENDED: [Variant; 5] = [
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, fleet: Some((3, true)), ..Variant::faithful("ours-honest-fleet3-shared") },
    Variant { honest_prior: true, fleet: Some((3, false)), ..Variant::faithful("ours-honest-fleet3-independent") },
    Variant { honest_prior: true, fleet: Some((6, true)), ..Variant::faithful("ours-honest-fleet6-shared") },
    Variant { honest_prior: true, fleet: Some((6, false)), ..Variant::faithful("ours-honest-fleet6-independent") },
];

/// Segmentation errors for the paper-faithful and the extended method side by side (for the
/// uninformative prior, where only the extended method beats shortest distance).
pub const ABLATION_SEGMENTATION_BOTH: [Variant; 9] = [
    Variant { mislabel_fraction: Some(0.05), ..Variant::faithful("ours-seg5") },
    Variant { mislabel_fraction: Some(0.10), ..Variant::faithful("ours-seg10") },
    Variant { mislabel_fraction: Some(0.20), ..Variant::faithful("ours-seg20") },
    Variant { mislabel_fraction: Some(0.30), ..Variant::faithful("ours-seg30") },
    Variant { honest_prior: true, ..Variant::faithful("ours-honest") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.05), ..Variant::faithful("ours-honest-seg5") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.10), ..Variant::faithful("ours-honest-seg10") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.20), ..Variant::faithful("ours-honest-seg20") },
    Variant { honest_prior: true, mislabel_fraction: Some(0.30), ..Variant::faithful("ours-honest-seg30") },
];

/// Ablation of the measurement noise (the plain `ours` has 1 J/m).
pub const ABLATION_NOISE: [Variant; 4] = [
    Variant { noise_std: Some(0.0), ..Variant::faithful("ours-noise0") },
    Variant { noise_std: Some(3.0), ..Variant::faithful("ours-noise3") },
    Variant { noise_std: Some(10.0), ..Variant::faithful("ours-noise10") },
    Variant { noise_std: Some(30.0), ..Variant::faithful("ours-noise30") },
];

/// Ablation of the sensor: measurements from simulated telemetry (turning peaks, border
/// smearing, sensor noise) with 0, 12 and 40 J/rad of turning energy.
pub const ABLATION_TELEMETRY: [Variant; 3] = [
    Variant { telemetry_turn_j_per_rad: Some(0.0), ..Variant::faithful("ours-telemetry-turn0") },
    Variant { telemetry_turn_j_per_rad: Some(12.0), ..Variant::faithful("ours-telemetry-turn12") },
    Variant { telemetry_turn_j_per_rad: Some(40.0), ..Variant::faithful("ours-telemetry-turn40") },
];

/// A named study configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    /// Name on the command line.
    pub name: &'static str,
    /// Layout family.
    pub family: Family,
    /// Prior knowledge.
    pub prior: Prior,
    /// Map side, cells.
    pub size: usize,
    /// Replan interval `m`.
    pub replan_every: usize,
    /// Variants of "ours" run beside the four methods.
    pub variants: &'static [Variant],
}

/// Every preset: `informative` and `uninformative` on the default (Voronoi) family, the same two
/// on the farm and blob families (all with the extended-method variants), and the ablations of
/// `m`, the initialisation, segmentation errors and the measurement noise (informative Voronoi),
/// `fleet` (several robots sharing one GP, uninformative Voronoi), `fleet-extended` (the same
/// with the extended method), `ablation-telemetry` (measurements from simulated telemetry,
/// informative Voronoi), and segmentation errors on the farm and blob families and with the
/// uninformative prior (`ablation-segmentation-farm`, `-blobs`, `-uninformative`), and the
/// worlds of real BorealTC measurements with either prior (`real-informative`,
/// `real-uninformative`; they need the data, `terrawatt study --data-dir`), and `scale`: the
/// paper's four methods on big informative Voronoi maps (500 × 500 by default; docs/scale.md
/// runs it at 500 and 1000).
pub const PRESETS: [Preset; 19] = [
    Preset {
        name: "informative",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "informative-farm",
        family: Family::Farm,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative-farm",
        family: Family::Farm,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "informative-blobs",
        family: Family::Blobs,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "uninformative-blobs",
        family: Family::Blobs,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &EXTENDED,
    },
    Preset {
        name: "ablation-m",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_M,
    },
    Preset {
        name: "ablation-init",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_INIT,
    },
    Preset {
        name: "ablation-segmentation",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "fleet",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &FLEET,
    },
    Preset {
        name: "ablation-noise",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_NOISE,
    },
    Preset {
        name: "fleet-extended",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &FLEET_EXTENDED,
    },
    Preset {
        name: "ablation-segmentation-farm",
        family: Family::Farm,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "ablation-segmentation-blobs",
        family: Family::Blobs,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION,
    },
    Preset {
        name: "ablation-segmentation-uninformative",
        family: Family::Voronoi,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_SEGMENTATION_BOTH,
    },
    Preset {
        name: "ablation-telemetry",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &ABLATION_TELEMETRY,
    },
    Preset {
        name: "real-informative",
        family: Family::Borealtc,
        prior: Prior::Informative,
        size: 48,
        replan_every: 10,
        variants: &REAL,
    },
    Preset {
        name: "real-uninformative",
        family: Family::Borealtc,
        prior: Prior::Uninformative,
        size: 48,
        replan_every: 10,
        variants: &REAL,
    },
    Preset {
        name: "scale",
        family: Family::Voronoi,
        prior: Prior::Informative,
        size: 500,
        replan_every: 10,
        variants: &[],
    },
];

/// The preset called `name`.
pub fn preset(name: &str) -> Option<Preset> {
    PRESETS.iter().copied().find(|p| p.name == name)
}
