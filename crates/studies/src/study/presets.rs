//! The study presets: the variants of "ours" each runs beside the four methods, and the preset
//! table `terrawatt study --preset` names. The table is data, `presets/studies.ron` (shared
//! defaults, named variant sets, one line a preset), embedded in the library and parsed once.

use std::sync::LazyLock;

use anyhow::{Context, Result, bail};
use serde::Deserialize;

use terrawatt_experiments::{Method, Sharing};

use crate::families::{Family, Prior};

/// The preset file, embedded.
const PRESETS_RON: &str = include_str!("../../presets/studies.ron");

/// Several robots on one environment ([`crate::families::fleet_endpoints`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fleet {
    /// How many robots (at least 1).
    pub robots: usize,
    /// One GP fed by every robot, or each robot its own.
    pub sharing: Sharing,
}

/// A variant of "ours" that a study runs beside the four methods. Every field but the name
/// defaults to the paper-faithful "ours".
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Variant {
    /// Name in `episodes.csv`.
    pub name: String,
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
    /// Run several robots; the row's energies are the fleet's sums.
    pub fleet: Option<Fleet>,
    /// Measure through simulated telemetry instead of truth + Gaussian noise, with this turning
    /// energy in J/rad ([`telemetry_sensor`] gives the rest of the logger).
    pub telemetry_turn_j_per_rad: Option<f64>,
    /// Winsorise measurements at `median ± k·1.4826·MAD` of their class (robust update).
    pub outlier_clip_k: Option<f64>,
}

impl Default for Variant {
    fn default() -> Self {
        Self::faithful("")
    }
}

impl Variant {
    /// The paper-faithful "ours" under another name (change fields from there).
    pub fn faithful(name: &str) -> Self {
        Self {
            name: name.to_owned(),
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

/// A named study configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Name on the command line.
    pub name: String,
    /// Layout family.
    pub family: Family,
    /// Prior knowledge.
    pub prior: Prior,
    /// Map side, cells.
    pub size: usize,
    /// Replan interval `m`.
    pub replan_every: usize,
    /// Variants of "ours" run beside the four methods, in row order.
    pub variants: Vec<Variant>,
}

/// The file's shape (`presets/studies.ron`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetFile {
    defaults: Defaults,
    variant_sets: Vec<VariantSet>,
    presets: Vec<PresetEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Defaults {
    size: usize,
    replan_every: usize,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantSet {
    name: String,
    variants: Vec<Variant>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetEntry {
    name: String,
    family: Family,
    prior: Prior,
    #[serde(default)]
    size: Option<usize>,
    #[serde(default)]
    replan_every: Option<usize>,
    variants: Vec<String>,
}

/// Parses and checks a preset file (the text of `presets/studies.ron`); `origin` names it in
/// errors.
pub fn parse_presets(text: &str, origin: &str) -> Result<Vec<Preset>> {
    let file: PresetFile = ron::from_str(text).with_context(|| format!("{origin}: not a preset file"))?;
    if file.defaults.size < 8 || file.defaults.replan_every == 0 {
        bail!("{origin}: defaults need size >= 8 and replan_every >= 1");
    }
    let mut sets: Vec<&VariantSet> = Vec::new();
    for set in &file.variant_sets {
        if sets.iter().any(|s| s.name == set.name) {
            bail!("{origin}: the variant set {:?} is defined twice", set.name);
        }
        for v in &set.variants {
            if v.name.is_empty() || Method::parse(&v.name).is_some() {
                bail!(
                    "{origin}: variant set {:?}: a variant needs a name that is not a method's, got {:?}",
                    set.name,
                    v.name
                );
            }
            if v.fleet.is_some_and(|f| f.robots == 0) || v.replan_every == Some(0) {
                bail!("{origin}: variant {:?}: a fleet needs robots >= 1 and replan_every >= 1", v.name);
            }
        }
        sets.push(set);
    }
    let mut presets: Vec<Preset> = Vec::new();
    for entry in file.presets {
        if presets.iter().any(|p| p.name == entry.name) {
            bail!("{origin}: the preset {:?} is defined twice", entry.name);
        }
        let mut variants: Vec<Variant> = Vec::new();
        for set_name in &entry.variants {
            let Some(set) = sets.iter().find(|s| s.name == *set_name) else {
                let known: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
                bail!("{origin}: preset {:?}: no variant set {set_name:?} (sets: {})", entry.name, known.join(", "));
            };
            for v in &set.variants {
                if variants.iter().any(|w| w.name == v.name) {
                    bail!("{origin}: preset {:?} runs the variant {:?} twice", entry.name, v.name);
                }
                variants.push(v.clone());
            }
        }
        let size = entry.size.unwrap_or(file.defaults.size);
        let replan_every = entry.replan_every.unwrap_or(file.defaults.replan_every);
        if size < 8 || replan_every == 0 {
            bail!("{origin}: preset {:?} needs size >= 8 and replan_every >= 1", entry.name);
        }
        presets.push(Preset {
            name: entry.name,
            family: entry.family,
            prior: entry.prior,
            size,
            replan_every,
            variants,
        });
    }
    Ok(presets)
}

static PRESETS: LazyLock<Result<Vec<Preset>, String>> =
    LazyLock::new(|| parse_presets(PRESETS_RON, "presets/studies.ron").map_err(|e| format!("{e:#}")));

/// Every preset of `presets/studies.ron`, in the file's order.
///
/// ```
/// let names: Vec<&str> = terrawatt_studies::study::presets()?.iter().map(|p| p.name.as_str()).collect();
/// assert!(names.contains(&"informative") && names.contains(&"scale"));
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn presets() -> Result<&'static [Preset]> {
    match &*PRESETS {
        Ok(p) => Ok(p),
        Err(e) => bail!("the embedded preset file is broken: {e}"),
    }
}

/// The preset called `name`, or an error listing the presets.
pub fn preset(name: &str) -> Result<&'static Preset> {
    let all = presets()?;
    all.iter().find(|p| p.name == name).with_context(|| {
        let names: Vec<&str> = all.iter().map(|p| p.name.as_str()).collect();
        format!("no study preset {name:?}; presets: {}", names.join(", "))
    })
}
