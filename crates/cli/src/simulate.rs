//! `terrawatt simulate`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;
use terrawatt_experiments::{Method, Scenario};
use terrawatt_terrain::Cell;

/// Arguments of `terrawatt simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario file (RON); paths inside are relative to it.
    #[arg(long, value_name = "S.ron")]
    scenario: PathBuf,
    /// Which method to run: ours, local, shortest, optimal or all.
    #[arg(long, value_name = "METHOD", default_value = "all")]
    method: String,
    /// Also write each episode as ROS 2 messages on a time axis in an MCAP file, to scrub
    /// through the online loop in Foxglove: per replan the planning map, the plan and the
    /// trajectory so far, per move the robot's pose, on `/terrawatt/METHOD/...` (docs/ros2.md).
    #[arg(long, value_name = "OUT.mcap")]
    mcap: Option<PathBuf>,
    #[command(flatten)]
    limits: crate::limits::CellLimit,
}

#[derive(Serialize)]
struct EpisodeJson {
    method: &'static str,
    energy_j: f64,
    length_m: f64,
    replans: usize,
    measured_cells: usize,
    cells: Vec<Cell>,
}

/// Runs `terrawatt simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let methods: Vec<Method> = match args.method.as_str() {
        "all" => Method::ALL.to_vec(),
        name => vec![
            Method::parse(name)
                .with_context(|| format!("--method {name:?} is not one of ours, local, shortest, optimal, all"))?,
        ],
    };
    args.limits.apply();
    let scenario = Scenario::load(&args.scenario)?;
    let mut outputs = crate::output::Outputs::new([args.scenario.as_path()]);
    if let Some(p) = &args.mcap {
        outputs.plan(p, "--mcap")?;
    }
    let mut file = args.mcap.as_ref().map(|_| terrawatt_ros::McapFile::new()).transpose()?;
    let frame = terrawatt_ros::GridPlacement {
        resolution_m: scenario.world.map.cell_size_m(),
        origin: (0.0, 0.0, 0.0),
        height: scenario.world.map.height(),
    };
    let mut out = Vec::new();
    for m in methods {
        let snapshots = if file.is_some() { terrawatt_nav::Snapshots::Record } else { terrawatt_nav::Snapshots::Skip };
        let e = scenario.run(m, snapshots)?;
        if let Some(f) = file.as_mut() {
            terrawatt_experiments::write_episode(f, &format!("/terrawatt/{}", m.name()), &e, &frame)?;
        }
        if !e.energy_j.is_finite() {
            bail!("method {} produced a non-finite energy", m.name());
        }
        out.push(EpisodeJson {
            method: m.name(),
            energy_j: e.energy_j,
            length_m: e.length_m,
            replans: e.replans,
            measured_cells: e.measured_cells,
            cells: e.cells,
        });
    }
    if let (Some(f), Some(p)) = (file, &args.mcap) {
        outputs.write_bytes(p, &f.finish()?)?;
    }
    outputs.commit()?;
    crate::stdout::println(&serde_json::to_string(&out)?)
}
