//! Running a study (every environment × method, in parallel, bit-identical at any thread
//! count) and reading and merging its per-episode rows.

use std::path::Path;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;

use terrawatt_borealtc::ClassSeries;
use terrawatt_experiments::{Init, Method, Scenario};

use super::EpisodeRow;
use super::presets::{Preset, preset, telemetry_sensor};
use crate::families::{EnvironmentSpec, fleet_endpoints, generate, honest_config, mislabel};

/// Runs every method on the environment of every seed (in parallel; rows sorted by seed and
/// method, so the output does not depend on the number of threads). `on_done` is called once
/// per finished environment (for a progress bar).
/// `real` is the BorealTC series for the `borealtc` family (`terrawatt_borealtc::load_study_series`).
pub fn run_study(
    preset: &Preset,
    seeds: &[u64],
    size: usize,
    real: Option<&[ClassSeries]>,
    on_done: &(dyn Fn() + Sync),
) -> Result<Vec<EpisodeRow>> {
    let per_seed: Vec<Result<Vec<EpisodeRow>>> = seeds
        .par_iter()
        .map(|&seed| {
            let spec = EnvironmentSpec {
                family: preset.family,
                prior: preset.prior,
                size,
                seed,
                replan_every: preset.replan_every,
            };
            let scenario = generate(&spec, real)?;
            let row =
                |method: String, energy_j: f64, optimal_j: f64, length_m: f64, replans, measured_cells| EpisodeRow {
                    preset: preset.name.clone(),
                    family: preset.family.name().to_owned(),
                    seed,
                    size,
                    method,
                    energy_j,
                    optimal_j,
                    ratio: energy_j / optimal_j,
                    length_m,
                    replans,
                    measured_cells,
                };
            let mut runs: Vec<(String, terrawatt_nav::Episode)> = Vec::new();
            for m in Method::ALL {
                runs.push((m.name().to_owned(), scenario.run(m, terrawatt_nav::Snapshots::Skip)?));
            }
            let optimal_j = runs
                .iter()
                .find(|(name, _)| name == Method::Optimal.name())
                .map(|(_, e)| e.energy_j)
                .context("the optimum's episode is missing")?;
            let mut fleet_rows: Vec<EpisodeRow> = Vec::new();
            for v in &preset.variants {
                let mut file = scenario.file.clone();
                if v.honest_prior {
                    let classes: Vec<u16> = scenario.world.map.classes_present().iter().map(|c| c.0).collect();
                    file.gp = honest_config(preset.family, preset.prior, &classes, file.gp.noise_std, real);
                }
                file.optimism_kappa = v.kappa;
                file.fit_hyperparameters = v.fit_hyperparameters;
                if let Some(m) = v.replan_every {
                    file.replan_every = m;
                }
                if let Some(h) = v.high_init_j_per_m {
                    file.init = Init::High(h);
                }
                if let Some(n) = v.noise_std {
                    file.measurement_noise_std = n;
                }
                file.outlier_clip_k = v.outlier_clip_k;
                let mut variant = Scenario::in_memory(file, scenario.world.clone())?;
                if let Some(f) = v.mislabel_fraction {
                    let (wrong, _) = mislabel(scenario.world.map.classes(), f, seed ^ 0x5E6);
                    let robot = terrawatt_terrain::TerrainMap::new(wrong, scenario.world.map.cell_size_m())?
                        .with_impassable(scenario.world.map.impassable_classes().iter().copied());
                    variant.robot_map = Some(robot);
                }
                if let Some(fleet) = v.fleet {
                    let robots = fleet_endpoints(&variant, fleet.robots, seed)?;
                    let eps = variant.run_robots(&robots, fleet.sharing)?;
                    let graph = scenario.world.truth_graph()?;
                    let mut optimal = 0.0;
                    for &(s, g) in &robots {
                        optimal += terrawatt_planners::dijkstra(&graph, s, g)?.cost_j;
                    }
                    let sum = |f: fn(&terrawatt_nav::Episode) -> f64| eps.iter().map(f).sum::<f64>();
                    fleet_rows.push(row(
                        v.name.clone(),
                        sum(|e| e.energy_j),
                        optimal,
                        sum(|e| e.length_m),
                        eps.iter().map(|e| e.replans).sum(),
                        eps.iter().map(|e| e.measured_cells).sum(),
                    ));
                    continue;
                }
                if let Some(turn) = v.telemetry_turn_j_per_rad {
                    let mut sensor = telemetry_sensor(turn, seed ^ 0x7E1E)?;
                    runs.push((v.name.clone(), variant.run_with_sensor(Method::Ours, &mut sensor)?));
                    continue;
                }
                runs.push((v.name.clone(), variant.run(Method::Ours, terrawatt_nav::Snapshots::Skip)?));
            }
            on_done();
            Ok(runs
                .into_iter()
                .map(|(name, e)| row(name, e.energy_j, optimal_j, e.length_m, e.replans, e.measured_cells))
                .chain(fleet_rows)
                .collect())
        })
        .collect();
    let mut rows = Vec::new();
    for r in per_seed {
        rows.extend(r?);
    }
    Ok(rows)
}

/// Reads an `episodes.csv`.
pub fn read_episodes(path: &Path) -> Result<Vec<EpisodeRow>> {
    let mut rdr = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    rdr.deserialize().enumerate().map(|(i, r)| r.with_context(|| format!("{} row {}", path.display(), i + 2))).collect()
}

/// Sorts rows by seed and method (table order) and rejects duplicates and mixed studies.
pub fn merge_rows(mut rows: Vec<EpisodeRow>) -> Result<Vec<EpisodeRow>> {
    // Table methods first, then the preset's variants in the preset's order.
    let variants: Vec<&str> = rows
        .first()
        .and_then(|r| preset(&r.preset).ok())
        .map(|p| p.variants.iter().map(|v| v.name.as_str()).collect())
        .unwrap_or_default();
    let order = |m: &str| match Method::parse(m) {
        Some(m) => Method::ALL.iter().position(|x| *x == m).unwrap_or(0),
        None => 4 + variants.iter().position(|v| *v == m).unwrap_or(usize::MAX - 4),
    };
    rows.sort_by(|a, b| (a.seed, order(&a.method), &a.method).cmp(&(b.seed, order(&b.method), &b.method)));
    for w in rows.windows(2) {
        if w[0].seed == w[1].seed && w[0].method == w[1].method {
            bail!("seed {} method {} appears twice: overlapping shards?", w[0].seed, w[0].method);
        }
        if w[0].preset != w[1].preset || w[0].size != w[1].size {
            bail!(
                "rows of different studies ({} at {} vs {} at {}) cannot be merged",
                w[0].preset,
                w[0].size,
                w[1].preset,
                w[1].size
            );
        }
    }
    Ok(rows)
}
