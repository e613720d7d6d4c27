//! The online loop and the table against independent truths.

#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a test that cannot set up should fail loudly")]
#![allow(
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    reason = "test and benchmark sizes, indices and counts are small"
)]

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use terrawatt_experiments::{Init, Method, Scenario, Table};
use terrawatt_terrain::Cell;

/// Writes a scenario (classes and truth as CSV grids) into `dir` and loads it.
#[allow(clippy::too_many_arguments)]
fn scenario(
    dir: &Path,
    classes: &[Vec<u16>],
    truth: &[Vec<f64>],
    start: (usize, usize),
    goal: (usize, usize),
    gp: &str,
    extra: &str,
) -> anyhow::Result<Scenario> {
    let grid = |rows: Vec<String>| rows.join("\n") + "\n";
    std::fs::write(
        dir.join("classes.csv"),
        grid(classes.iter().map(|r| r.iter().map(u16::to_string).collect::<Vec<_>>().join(",")).collect()),
    )
    .unwrap();
    std::fs::write(
        dir.join("energy.csv"),
        grid(truth.iter().map(|r| r.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(",")).collect()),
    )
    .unwrap();
    let text = format!(
        "(name: \"t\", cell_size_m: 1.0, classes: \"classes.csv\", truth_energy: \"energy.csv\",
          start: {start:?}, goal: {goal:?}, gp: {gp}, replan_every: 3, measurement_noise_std: 0.5, seed: 4, {extra})"
    );
    let path: PathBuf = dir.join("s.ron");
    std::fs::write(&path, text).unwrap();
    Scenario::load(&path)
}

const GP: &str =
    "(kernel: PerClass, noise_std: 1.0, default: (mean: 20.0, signal_std: 30.0, length_scale_m: 6.0, offset_std: 0.0))";

/// Energy of a trajectory on the truth, from method.md §2, written independently of `planners`.
fn walked_energy(truth: &[Vec<f64>], cells: &[Cell]) -> f64 {
    cells
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            assert!(a.is_8_adjacent(b), "{a} → {b} is not a move");
            let d = if a.x != b.x && a.y != b.y { 2f64.sqrt() } else { 1.0 };
            (truth[a.y][a.x] + truth[b.y][b.x]) / 2.0 * d
        })
        .sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// No method spends less than the optimum, and every episode's energy is the sum of the
    /// truth's move energies along its trajectory.
    #[test]
    fn no_method_beats_the_optimum(
        (w, h, classes, levels, variation, start, goal) in (3usize..12, 3usize..12).prop_flat_map(|(w, h)| (
            Just(w), Just(h),
            proptest::collection::vec(0u16..3, w * h),
            proptest::collection::vec(10.0f64..120.0, 3),
            proptest::collection::vec(0.8f64..1.2, w * h),
            (0..w, 0..h), (0..w, 0..h),
        ))
    ) {
        let dir = tempfile::tempdir().unwrap();
        let cls: Vec<Vec<u16>> = (0..h).map(|y| classes[y * w..(y + 1) * w].to_vec()).collect();
        let truth: Vec<Vec<f64>> = (0..h)
            .map(|y| (0..w).map(|x| levels[cls[y][x] as usize] * variation[y * w + x]).collect())
            .collect();
        let s = scenario(dir.path(), &cls, &truth, start, goal, GP, "").unwrap();
        let optimal = s.run(Method::Optimal, terrawatt_nav::Snapshots::Skip).unwrap();
        for m in Method::ALL {
            let e = s.run(m, terrawatt_nav::Snapshots::Skip).unwrap();
            prop_assert!(e.energy_j >= optimal.energy_j * (1.0 - 1e-12), "{} {} < optimal {}", m.name(), e.energy_j, optimal.energy_j);
            let walked = walked_energy(&truth, &e.cells);
            prop_assert!((walked - e.energy_j).abs() <= 1e-9 * (1.0 + walked), "{}: {walked} vs {}", m.name(), e.energy_j);
            prop_assert_eq!(e.cells.first(), Some(&s.start()));
            prop_assert_eq!(e.cells.last(), Some(&s.goal()));
        }
    }
}

/// Three vertical stripes of constant cost (every path crosses all three), zero noise and the
/// class-offset kernel: once all three classes are measured, the estimate is the truth up to a
/// tiny shrinkage, so the remaining plan costs what the optimal plan from that cell costs.
#[test]
fn ours_plans_optimally_once_every_class_is_measured() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (15, 9);
    let level = [60.0, 35.0, 90.0];
    let cls: Vec<Vec<u16>> = (0..h).map(|_| (0..w).map(|x| (x / 5) as u16).collect()).collect();
    let truth: Vec<Vec<f64>> = cls.iter().map(|r| r.iter().map(|&c| level[c as usize]).collect()).collect();
    let gp = "(kernel: PerClass, noise_std: 0.01, default: (mean: 20.0, signal_std: 5.0, length_scale_m: 3.0, offset_std: 100.0))";
    let s = scenario(dir.path(), &cls, &truth, (0, 4), (14, 2), gp, "").unwrap();
    let mut file = s.file.clone();
    file.measurement_noise_std = 0.0;
    let s = Scenario::from_file(&s.path, file).unwrap();
    let e = s.run(Method::Ours, terrawatt_nav::Snapshots::Record).unwrap();
    let truth_graph = s.world.truth_graph().unwrap();
    let field = terrawatt_planners::cost_to_go(&truth_graph, s.goal()).unwrap();
    let mut checked = 0;
    for snap in &e.snapshots {
        let seen: std::collections::BTreeSet<usize> = e.cells[1..=snap.at_step].iter().map(|c| c.x / 5).collect();
        if seen.len() < 3 {
            continue;
        }
        let (plan_cost, _) = truth_graph.path_energy_j(&snap.plan).unwrap();
        let best = field.cost_j(snap.plan[0]).unwrap();
        assert!(
            (plan_cost - best).abs() <= 1e-6 * best,
            "plan from {} costs {plan_cost}, optimum {best}",
            snap.plan[0]
        );
        checked += 1;
    }
    assert!(checked > 0, "the robot never had all classes measured before the goal");
}

/// The paper's figure-4 situation: the cheap class lies off the straight line. With the
/// admissible initialisation the robot explores it and saves energy; with a high initial cost
/// it never enters it.
#[test]
fn only_the_admissible_init_explores_the_cheap_class() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (30, 16);
    // Grass (1) everywhere, a dirt (0) road along row 2; start and goal on row 13.
    let cls: Vec<Vec<u16>> =
        (0..h).map(|y| (0..w).map(|_| if (1..4).contains(&y) { 0 } else { 1 }).collect()).collect();
    let truth: Vec<Vec<f64>> =
        cls.iter().map(|r| r.iter().map(|&c| if c == 0 { 10.0 } else { 80.0 }).collect()).collect();
    let gp = "(kernel: PerClass, noise_std: 1.0, default: (mean: 8.0, signal_std: 20.0, length_scale_m: 30.0, offset_std: 0.0))";
    let low = scenario(dir.path(), &cls, &truth, (1, 13), (28, 13), gp, "").unwrap();
    let high = scenario(dir.path(), &cls, &truth, (1, 13), (28, 13), gp, "init: High(200.0)").unwrap();
    assert_eq!(high.file.init, Init::High(200.0));
    let a = low.run(Method::Ours, terrawatt_nav::Snapshots::Skip).unwrap();
    let b = high.run(Method::Ours, terrawatt_nav::Snapshots::Skip).unwrap();
    let on_dirt = |cells: &[Cell]| cells.iter().filter(|c| cls[c.y][c.x] == 0).count();
    assert!(on_dirt(&a.cells) > 10, "admissible init should explore and use the road: {:?}", a.cells);
    assert_eq!(on_dirt(&b.cells), 0, "high init should never enter the road: {:?}", b.cells);
    assert!(a.energy_j < b.energy_j, "{} vs {}", a.energy_j, b.energy_j);
}

#[test]
fn the_table_is_bit_identical_at_any_thread_count() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenarios");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    paths.sort();
    let scenarios: Vec<Scenario> = paths.iter().map(|p| Scenario::load(p).unwrap()).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let t = pool.install(|| Table::run(&scenarios).unwrap());
        t.rows.iter().flat_map(|r| Method::ALL.map(|m| r.energy_j.get(m).to_bits())).collect::<Vec<u64>>()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn bad_scenarios_are_rejected_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cls = vec![vec![0u16, 1], vec![1, 0]];
    let truth = vec![vec![10.0, 20.0], vec![20.0, 10.0]];
    let check = |start, goal, gp: &str, extra: &str, needle: &str| {
        let e = scenario(dir.path(), &cls, &truth, start, goal, gp, extra).unwrap_err();
        assert!(format!("{e:#}").contains(needle), "{needle}: {e:#}");
    };
    check((2, 0), (1, 1), GP, "", "field `start`: cell (2, 0) is outside");
    check((0, 0), (0, 5), GP, "", "field `goal`");
    check((0, 0), (1, 1), &GP.replace("length_scale_m: 6.0", "length_scale_m: 0.0"), "", "field `gp`");
    check((0, 0), (1, 1), GP, "impassable: [1],", "cannot be reached");
    check((0, 0), (1, 1), GP, "impassable: [0],", "field `start`: cell (0, 0) is impassable");
    check((0, 0), (1, 1), GP, "init: Highest(3.0),", "Highest");
    check((0, 0), (1, 1), GP, "replan_every: 0,", "replan_every");
}

#[test]
fn a_generated_truth_loads_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("classes.csv"), "0,0,1,1\n0,0,1,1\n2,2,1,1\n").unwrap();
    let text = format!(
        "(name: \"g\", cell_size_m: 2.0, classes: \"classes.csv\",
          truth_energy: (levels: {{0: 35.0, 1: 60.0, 2: 90.0}}, variation: 0.05, length_scale_m: 4.0, seed: 9),
          start: (0, 0), goal: (3, 2), gp: {GP}, replan_every: 2, measurement_noise_std: 0.0, seed: 1)"
    );
    let path = dir.path().join("g.ron");
    std::fs::write(&path, &text).unwrap();
    let s = Scenario::load(&path).unwrap();
    let t = s.world.truth.as_slice();
    assert!((t[0] - 35.0).abs() < 35.0 * 0.25 && (t[2] - 60.0).abs() < 60.0 * 0.25, "{t:?}");
    let again = Scenario::load(&path).unwrap();
    assert_eq!(s.world.truth, again.world.truth, "seeded");
    for m in Method::ALL {
        assert!(s.run(m, terrawatt_nav::Snapshots::Skip).unwrap().energy_j > 0.0);
    }
    let missing = text.replace("2: 90.0", "3: 90.0");
    std::fs::write(&path, missing).unwrap();
    let e = Scenario::load(&path).unwrap_err();
    assert!(format!("{e:#}").contains("class 2 occurs in the map but has no level"), "{e:#}");
}
