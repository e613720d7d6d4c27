//! Runs a scenario (RON, docs/formats.md) through every method and prints each one's energy
//! against the optimum: `cargo run -p example-run-scenario [-- SCENARIO.ron]` (default: the
//! first committed scenario).

use anyhow::Result;
use terrawatt_experiments::{Method, Scenario, Snapshots};

#[allow(clippy::print_stdout, reason = "an example program prints its result")]
fn main() -> Result<()> {
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/scenarios/1-costly-middle.ron");
    let path = std::env::args().nth(1).unwrap_or_else(|| default.to_owned());
    let scenario = Scenario::load(std::path::Path::new(&path))?;
    let optimum = scenario.run(Method::Optimal, Snapshots::Skip)?.energy_j;
    for method in Method::ALL {
        let episode = scenario.run(method, Snapshots::Skip)?;
        let percent = 100.0 * episode.energy_j / optimum;
        println!(
            "{:>8}: {:9.1} J ({percent:5.1}% of optimal), {:6.1} m, {} plans",
            method.name(),
            episode.energy_j,
            episode.length_m,
            episode.replans
        );
    }
    Ok(())
}
