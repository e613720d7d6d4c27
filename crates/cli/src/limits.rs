//! The documented limits of the commands (docs/robustness.md), each with the option that
//! raises it. They stop a command before it starts work that cannot finish: a map too large to
//! hold, a GP too large to factor, a seed range that would run for years.

use anyhow::{Result, bail};
use clap::Args;

/// `--max-cells`: the largest map (cells) a reader or a generator accepts.
#[derive(Debug, Clone, Copy, Args)]
pub struct CellLimit {
    /// Largest map accepted, in cells (default 4096² = 16 777 216; each cell needs about 100
    /// bytes while planning and estimating).
    #[arg(long, value_name = "N", default_value_t = terrawatt_terrain::limits::DEFAULT_MAX_CELLS)]
    pub max_cells: u64,
}

impl CellLimit {
    /// Makes the limit the readers' for this process.
    pub fn apply(&self) {
        terrawatt_terrain::limits::set_max_cells(self.max_cells);
    }

    /// Checks a generated map of `side × side` cells.
    pub fn check_side(&self, side: usize, option: &str) -> Result<()> {
        let cells = (side as u64).saturating_mul(side as u64);
        if cells > self.max_cells {
            bail!(
                "{option} {side} makes a {side}×{side} = {cells}-cell map, more than --max-cells {}; raise --max-cells if the machine has the memory (about 100 bytes a cell)",
                self.max_cells
            );
        }
        Ok(())
    }
}

/// `--max-seeds`: the most seeds (environments or noise draws) one run takes.
#[derive(Debug, Clone, Copy, Args)]
pub struct SeedLimit {
    /// Most seeds one run accepts (default 100 000; split larger studies with --shard).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub max_seeds: u64,
}

impl SeedLimit {
    /// Checks the `n` seeds a run of `range` (given with `option`) would take: the whole range,
    /// or one shard's part of it.
    pub fn check(&self, range: &terrawatt_experiments::SeedRange, n: u64, option: &str) -> Result<()> {
        if n > self.max_seeds {
            bail!(
                "{option} {range} gives {n} seeds to this run, more than --max-seeds {}; raise --max-seeds or split the range with --shard K/N",
                self.max_seeds
            );
        }
        Ok(())
    }
}

/// `--max-gp-measurements`: the most measurements one GP (one class) takes.
#[derive(Debug, Clone, Copy, Args)]
pub struct GpLimit {
    /// Most measurements of one class's GP (default 10 000: its Cholesky factor alone is
    /// 800 MB, and the time grows with the cube).
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    pub max_gp_measurements: usize,
}

impl GpLimit {
    /// Checks the measurements per GP (`counts`: class → count) and the memory they need
    /// against what the machine has.
    pub fn check(&self, counts: &std::collections::BTreeMap<u16, usize>, per_class: bool) -> Result<()> {
        for (&class, &n) in counts {
            if n > self.max_gp_measurements {
                let which =
                    if per_class { format!("class {class} has") } else { "the distance-only GP has".to_owned() };
                bail!(
                    "{which} {n} measurements, more than --max-gp-measurements {} (the exact GP needs 8·n² bytes and time ∝ n³); average repeated measurements of a cell, subsample, or raise the limit",
                    self.max_gp_measurements
                );
            }
        }
        // The factor of each GP (8·n² bytes, with the storage's 25% growth) is built one after
        // the other per thread; all may be alive at once.
        #[allow(clippy::cast_precision_loss, reason = "a memory estimate")]
        let bytes: f64 = counts.values().map(|&n| 8.0 * 1.5625 * (n as f64).powi(2)).sum();
        if let Some(available) = available_memory_bytes()
            && bytes > 0.8 * available
        {
            bail!(
                "the GP of these measurements needs about {:.1} GB, more than the {:.1} GB this machine has available",
                bytes / 1e9,
                available / 1e9
            );
        }
        Ok(())
    }
}

/// `MemAvailable` of /proc/meminfo, if there is one.
fn available_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}
