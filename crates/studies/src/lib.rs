//! Studies over generated environments, on top of the paper's experiments
//! (`terrawatt-experiments`): the environment families ([`families`]: Voronoi, farm, blob
//! layouts and worlds made of real BorealTC metres), the study presets, their runner and
//! report with bootstrap intervals and paired Wilcoxon tests ([`study`]), the calibration of
//! path-energy predictions per family ([`calibration`]), the million-cell episodes of the
//! scale study ([`scale`]) and the dataset's figures ([`borealtc_figures`]).
//!
//! Worlds of real measurements need the BorealTC series, which the caller loads
//! (`terrawatt_borealtc::load_study_series`) and passes in; nothing is kept between calls.
//!
//! A small study on two Voronoi environments:
//!
//! ```
//! use terrawatt_experiments::SeedRange;
//! use terrawatt_studies::study::{method_stats, preset, run_study};
//!
//! let p = preset("informative")?;
//! let seeds: Vec<u64> = SeedRange::new(0, 2)?.seeds(None);
//! let rows = run_study(&p, &seeds, 16, None, &|| {})?;
//! let stats = method_stats(&rows);
//! assert!(stats.iter().all(|s| s.mean >= 1.0 - 1e-9), "no method beats the optimum");
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod borealtc_figures;
pub mod calibration;
pub mod families;
pub mod scale;
pub mod study;
