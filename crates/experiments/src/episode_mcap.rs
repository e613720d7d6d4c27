//! An episode of the online loop as ROS 2 messages in an MCAP file (`terrawatt simulate
//! --mcap`, docs/ros2.md), for Foxglove and rerun to replay.

use anyhow::{Context, Result, bail};
use terrawatt_energy::occupancy::OccupancyScale;
use terrawatt_nav::Episode;
use terrawatt_ros::{GridPlacement, McapFile, geometry_msgs, nav_msgs};

/// Writes one episode as messages on a time axis (the robot takes one second per move): at
/// every replan the planning map (`OccupancyGrid` of J/m on one scale for the whole episode),
/// the plan and the trajectory so far (`Path`); at every move the robot's pose
/// (`PoseStamped`). Topics `{prefix}/planning_map`, `{prefix}/plan`, `{prefix}/trajectory`,
/// `{prefix}/pose`. `episode` must have been run with snapshots recorded.
pub fn write_episode(file: &mut McapFile, prefix: &str, episode: &Episode, frame: &GridPlacement) -> Result<()> {
    const SECOND: u64 = 1_000_000_000;
    let spans = episode.snapshots.iter().filter_map(|s| OccupancyScale::spanning(&s.costs));
    let Some(scale) = spans.reduce(|a, b| OccupancyScale {
        lo_j_per_m: a.lo_j_per_m.min(b.lo_j_per_m),
        hi_j_per_m: a.hi_j_per_m.max(b.hi_j_per_m),
    }) else {
        bail!("{prefix}: the episode has no planning maps (run it with snapshots recorded)");
    };
    let at = |step: usize| -> Result<u64> {
        u64::try_from(step)
            .ok()
            .and_then(|s| s.checked_mul(SECOND))
            .context("an episode too long for nanosecond stamps")
    };
    for s in &episode.snapshots {
        let t = at(s.at_step)?;
        let values = scale.values(&s.costs)?;
        file.write(
            &format!("{prefix}/planning_map"),
            "nav_msgs/msg/OccupancyGrid",
            t,
            &nav_msgs::occupancy_grid(&values, frame, "map", t)?,
        )?;
        if s.plan.len() > 1 {
            file.write(&format!("{prefix}/plan"), "nav_msgs/msg/Path", t, &nav_msgs::path(&s.plan, frame, "map", t)?)?;
        }
        let so_far = &episode.cells[..=s.at_step.min(episode.cells.len().saturating_sub(1))];
        file.write(&format!("{prefix}/trajectory"), "nav_msgs/msg/Path", t, &nav_msgs::path(so_far, frame, "map", t)?)?;
    }
    let points = frame.cell_centres(&episode.cells)?;
    for (step, (&cell, yaw)) in episode.cells.iter().zip(nav_msgs::headings(&points)).enumerate() {
        let t = at(step)?;
        file.write(
            &format!("{prefix}/pose"),
            "geometry_msgs/msg/PoseStamped",
            t,
            &geometry_msgs::pose_stamped(cell, yaw, frame, "map", t)?,
        )?;
    }
    Ok(())
}
