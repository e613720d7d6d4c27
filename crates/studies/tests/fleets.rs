//! Several robots sharing one GP (the `fleet` presets): a fleet of one is the single-robot loop,
//! and no fleet beats the optimum.

#![allow(clippy::unwrap_used, reason = "tests")]

use terrawatt_experiments::Method;
use terrawatt_studies::families::{EnvironmentSpec, Family, Prior, fleet_endpoints, generate};

#[test]
fn a_fleet_of_one_is_the_single_robot_loop_and_fleets_never_beat_the_optimum() {
    let spec =
        EnvironmentSpec { family: Family::Voronoi, prior: Prior::Uninformative, size: 24, seed: 3, replan_every: 5 };
    let s = generate(&spec, None).unwrap();
    let one = s.run_robots(&[(s.start(), s.goal())], terrawatt_experiments::Sharing::OneEstimate).unwrap();
    let single = s.run(Method::Ours, terrawatt_nav::Snapshots::Skip).unwrap();
    assert_eq!(one[0], single, "one robot sharing with nobody is the plain loop");
    let robots = fleet_endpoints(&s, 4, 11).unwrap();
    assert_eq!(robots.len(), 4);
    let graph = s.world.truth_graph().unwrap();
    for sharing in [terrawatt_experiments::Sharing::OneEstimate, terrawatt_experiments::Sharing::EachOwn] {
        let eps = s.run_robots(&robots, sharing).unwrap();
        for (e, &(a, b)) in eps.iter().zip(&robots) {
            assert_eq!((e.cells.first(), e.cells.last()), (Some(&a), Some(&b)));
            let best = terrawatt_planners::dijkstra(&graph, a, b).unwrap().cost_j;
            assert!(e.energy_j >= best * (1.0 - 1e-12), "{} < {best}", e.energy_j);
            let (walked, _) = graph.path_energy_j(&e.cells).unwrap();
            assert!((walked - e.energy_j).abs() <= 1e-9 * walked);
        }
    }
}
