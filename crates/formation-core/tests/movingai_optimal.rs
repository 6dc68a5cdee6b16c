//! Exact 8-connected A* (k = 1) reproduces the published optimal length of every problem of the
//! dao and street scenario files, within 1e-3, the way the `pathfinding` crate pins itself.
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
