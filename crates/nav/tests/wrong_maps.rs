#![allow(clippy::unwrap_used, clippy::expect_used, reason = "tests")]
//! The loop when the robot's class map is wrong about impassable cells (segmentation errors):
//! it finds walls by running into them, knows where it stands is passable, and tries cells it
//! believes impassable when its map shows no way at all. Every trajectory stays legal on the
//! truth and never beats the optimum.

use std::collections::BTreeMap;

use terrawatt_energy::EnergyGrid;
use terrawatt_nav::{ClassPrior, GpConfig, GpCostEstimator, KernelKind, LoopParams, NoisyTruth, World, run_episode};
use terrawatt_terrain::{Cell, ClassId, Grid, TerrainMap};

const WALL: ClassId = ClassId(2);

/// A map from rows of characters: `.` grass (1), `#` wall (2, impassable).
fn map(rows: &[&str]) -> TerrainMap {
    let (w, h) = (rows[0].len(), rows.len());
    let classes = rows.iter().flat_map(|r| r.chars().map(|c| if c == '#' { WALL } else { ClassId(1) })).collect();
    TerrainMap::new(Grid::from_vec(w, h, classes).unwrap(), 1.0).unwrap().with_impassable([WALL])
}

fn run(truth_rows: &[&str], robot_rows: &[&str], start: Cell, goal: Cell) -> (terrawatt_nav::Episode, f64) {
    let truth_map = map(truth_rows);
    let energy = EnergyGrid::new(truth_map.classes().map(|_| 50.0)).unwrap();
    let world = World::new(truth_map, energy).unwrap();
    let config = GpConfig {
        kernel: KernelKind::PerClass,
        noise_std: 1.0,
        default: ClassPrior { mean: 40.0, signal_std: 10.0, length_scale_m: 20.0, offset_std: 0.0 },
        classes: BTreeMap::new(),
        approximation: Default::default(),
    };
    let mut est = GpCostEstimator::new(&map(robot_rows), &config, 1e-3).unwrap();
    let mut sensor = NoisyTruth::new(0.0, 1).unwrap();
    let ep = run_episode(&world, start, goal, &mut est, &mut sensor, &LoopParams::every(3)).unwrap();
    let graph = world.truth_graph().unwrap();
    // Legal on the truth, move by move (path_energy_j checks), and no better than the optimum.
    let (e, _) = graph.path_energy_j(&ep.cells).unwrap();
    assert!((e - ep.energy_j).abs() < 1e-9 * e);
    let optimum = terrawatt_planners::dijkstra(&graph, start, goal).unwrap().cost_j;
    assert!(ep.energy_j >= optimum - 1e-9);
    (ep, optimum)
}

#[test]
fn a_wall_the_map_missed_is_found_and_driven_around() {
    let truth = ["........", "...#....", "...#....", "...#....", "........"];
    let robot = ["........", "........", "........", "........", "........"];
    let (ep, optimum) = run(&truth, &robot, Cell::new(0, 2), Cell::new(7, 2));
    assert_eq!(ep.cells.last(), Some(&Cell::new(7, 2)));
    assert!(ep.energy_j > optimum, "it learned the wall by driving into it");
}

#[test]
fn a_corner_the_map_missed_is_not_cut() {
    // The straight diagonal from (0, 0) to (3, 3) passes the corner of the true wall at (2, 1).
    let truth = ["....", "..#.", "....", "...."];
    let robot = ["....", "....", "....", "...."];
    let (ep, _) = run(&truth, &robot, Cell::new(0, 0), Cell::new(3, 3));
    assert_eq!(ep.cells.last(), Some(&Cell::new(3, 3)));
}

#[test]
fn a_start_the_map_calls_impassable_is_where_the_robot_stands() {
    let truth = ["......", "......", "......"];
    let robot = ["#.....", "......", ".....#"];
    let (ep, optimum) = run(&truth, &robot, Cell::new(0, 0), Cell::new(5, 2));
    assert_eq!(ep.cells.last(), Some(&Cell::new(5, 2)));
    assert!((ep.energy_j - optimum).abs() < 1e-9, "nothing else is wrong: the optimum");
}

#[test]
fn with_no_way_on_its_map_the_robot_tries_what_it_believes_impassable() {
    // The robot's map has a wall across the whole field that the truth does not.
    let truth = [".......", ".......", ".......", "......."];
    let robot = ["...#...", "...#...", "...#...", "...#..."];
    let (ep, _) = run(&truth, &robot, Cell::new(0, 1), Cell::new(6, 1));
    assert_eq!(ep.cells.last(), Some(&Cell::new(6, 1)));
    assert!(ep.cells.iter().any(|c| c.x == 3), "it crossed the believed wall");
}
