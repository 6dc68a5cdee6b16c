//! Exact 8-connected A* (k = 1) reproduces the published optimal length of every problem of the
//! dao and street scenario files, within 1e-3, the way the `pathfinding` crate pins itself; and
//! the default planner (jump point search + Algorithm 1) is never longer than that optimum, on
//! every shared scenario file, all buckets; so is the subgoal-graph policy.
mod common;
use common::shared_data;
use formation_core::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation_core::prelude::*;

fn check_scenario(rel: &str) -> (usize, u64) {
    let scen = shared_data().join("movingai/scen").join(rel);
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
    let opts = SearchOptions::exact_8_connected();
    let mut expansions = 0;
    for (i, p) in problems.iter().enumerate() {
        let stats = search(&mut ws, &map, p.start_point(), p.goal_point(), &opts)
            .unwrap_or_else(|e| panic!("{rel} problem {i}: {e}"));
        let len = polyline_length(ws.path());
        assert!(
            (len - p.optimal_length).abs() <= 1e-3 * p.optimal_length.max(1.0),
            "{rel} problem {i}: length {len}, optimal {}",
            p.optimal_length
        );
        assert_eq!(stats.k_succeeded, Some(1));
        expansions += stats.expansions;
    }
    (problems.len(), expansions)
}

#[test]
fn dao_arena() {
    // The problem count and the total search effort are pinned: a change in either is a change
    // of behaviour to look at.
    assert_eq!(check_scenario("dao/arena.map.scen"), (160, 26_485));
}

#[test]
fn dao_den312d() {
    assert_eq!(check_scenario("dao/den312d.map.scen").0, 320);
}

#[test]
fn dao_brc202d() {
    assert_eq!(check_scenario("dao/brc202d.map.scen").0, 2519);
}

#[test]
fn street_berlin_256() {
    assert_eq!(check_scenario("street/Berlin_0_256.map.scen").0, 930);
}

#[test]
fn street_berlin_512() {
    assert_eq!(check_scenario("street/Berlin_0_512.map.scen").0, 1870);
}

/// Default options, then Algorithm 1: every problem solved without the fallback, never above the
/// octile optimum (the jump search is octile-optimal, Algorithm 1 only shortens), never below the
/// straight line. Returns the median ratio. `step` thins the 1-wide maze (12,120 problems).
fn check_default(rel: &str, step: usize) -> f64 {
    check_policy(rel, step, Children::Jps)
}

/// [`check_default`] for one policy; the subgoal policy must not fall back to the jump search.
fn check_policy(rel: &str, step: usize, children: Children) -> f64 {
    let scen = shared_data().join("movingai/scen").join(rel);
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
    let opts = SearchOptions {
        children,
        ..SearchOptions::default()
    };
    let mut ratios = Vec::new();
    for (i, p) in problems.iter().enumerate().step_by(step) {
        let stats = search(&mut ws, &map, p.start_point(), p.goal_point(), &opts)
            .unwrap_or_else(|e| panic!("{rel} problem {i}: {e}"));
        assert!(!stats.fallback, "{rel} problem {i}: fell back");
        assert!(
            !stats.subgoal_fallback,
            "{rel} problem {i}: subgoal fell back"
        );
        ws.reduce_path(&map, 0.0).unwrap();
        let len = polyline_length(ws.path());
        // The published optima are rounded to 4-8 decimals (arena: 1.41421, den312d: 13.4142).
        assert!(
            len <= p.optimal_length + 1e-4,
            "{rel} problem {i}: length {len} above the optimum {}",
            p.optimal_length
        );
        assert!(len >= (p.goal_point() - p.start_point()).norm() - 1e-9);
        if p.optimal_length > 0.0 {
            ratios.push(len / p.optimal_length);
        }
    }
    ratios.sort_by(f64::total_cmp);
    ratios[ratios.len() / 2]
}

#[test]
fn default_never_above_the_optimum_dao_and_street() {
    for rel in [
        "dao/arena.map.scen",
        "dao/den312d.map.scen",
        "dao/brc202d.map.scen",
        "street/Berlin_0_256.map.scen",
        "street/Berlin_0_512.map.scen",
    ] {
        let median = check_default(rel, 1);
        // Measured 0.955-0.971 (all buckets); string pulling must keep paying.
        assert!(median <= 0.975, "{rel}: median ratio {median}");
    }
}

#[test]
fn default_never_above_the_optimum_room_random_maze() {
    let median = check_default("room/32room_000.map.scen", 1);
    assert!(median <= 0.975, "room: median ratio {median}");
    let median = check_default("random/random512-10-0.map.scen", 1);
    assert!(median <= 0.975, "random: median ratio {median}");
    for rel in ["maze/maze512-1-0.map.scen", "maze/maze512-1-1.map.scen"] {
        // 1-wide corridors: nothing to pull, the ratio is 1.
        check_default(rel, 12);
    }
}

/// The subgoal-graph policy: octile-optimal graph paths, then the same string pulling, so the
/// same bounds hold on every shared scenario file (all buckets; the 1-wide mazes thinned).
#[test]
fn subgoal_never_above_the_optimum() {
    for rel in [
        "dao/arena.map.scen",
        "dao/den312d.map.scen",
        "dao/brc202d.map.scen",
        "street/Berlin_0_256.map.scen",
        "street/Berlin_0_512.map.scen",
        "room/32room_000.map.scen",
        "random/random512-10-0.map.scen",
    ] {
        let median = check_policy(rel, 1, Children::Subgoal);
        assert!(median <= 0.975, "{rel}: median ratio {median}");
    }
    for rel in ["maze/maze512-1-0.map.scen", "maze/maze512-1-1.map.scen"] {
        check_policy(rel, 12, Children::Subgoal);
    }
}
