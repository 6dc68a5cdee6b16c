//! The obstacle model's segment test against the independent parry2d-f64 oracle.
mod common;
use common::*;
use formation_core::obstacles::ObstacleMap;
use nalgebra::Point2;

/// Random segments in random maps: whenever the model says free the oracle agrees, and whenever it
/// says blocked the oracle's distance is within the documented slack of the clearance.
#[test]
fn segment_test_agrees_with_oracle() {
    let mut rng = Rng(2026);
    let (mut free, mut blocked) = (0, 0);
    for trial in 0..300 {
        let (w, h) = (5 + rng.below(30), 5 + rng.below(30));
        let res = [1.0, 0.05, 0.25, 0.7][trial % 4];
        let density = rng.range(0.0, 0.3);
        let grid = random_grid(&mut rng, w, h, density, res);
        let map = ObstacleMap::new(&grid);
        let o = grid.origin();
        for i in 0..100 {
            let clearance = match i % 4 {
                0 => 0.0,
                1 => rng.range(0.0, 0.5) * res,
                _ => rng.range(0.0, 3.0) * res,
            };
            let pt = |rng: &mut Rng| {
                if rng.unit() < 0.5 {
                    // Cell centres, corners and edges: where exact ties happen.
                    let q = |rng: &mut Rng, n: usize| (rng.below(2 * n + 1) as f64) * 0.5;
                    Point2::new(o.x + q(rng, w) * res, o.y + q(rng, h) * res)
                } else {
                    Point2::new(
                        o.x + rng.range(0.0, w as f64) * res,
                        o.y + rng.range(0.0, h as f64) * res,
                    )
                }
            };
            let (a, b) = (pt(&mut rng), pt(&mut rng));
            let d = oracle_distance(&grid, a, b, clearance + 2.0 * res);
            if map.segment_is_free(a, b, clearance) {
                free += 1;
                assert!(d > clearance, "trial {trial}: model says free, oracle distance {d} <= {clearance} for {a} -> {b}");
            } else {
                blocked += 1;
                assert!(
                    d <= clearance + 2e-6 * res,
                    "trial {trial}: model says blocked, oracle distance {d} > {clearance} for {a} -> {b}"
                );
            }
        }
    }
    // Both verdicts were exercised many times.
    assert!(
        free > 2000 && blocked > 2000,
        "free {free}, blocked {blocked}"
    );
}

/// The Moving AI rule: with no clearance a diagonal move past an occupied side cell is blocked,
/// and a straight move along an occupied row's edge is blocked too (closed squares touch).
#[test]
fn corner_and_edge_touches_are_blocked() {
    let mut cells = vec![false; 9];
    cells[1] = true; // cell (1, 0)
    let grid =
        formation_core::grid::OccupancyGrid::new(3, 3, 1.0, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    assert!(!map.segment_is_free(Point2::new(0.5, 0.5), Point2::new(1.5, 1.5), 0.0));
    assert!(!map.segment_is_free(Point2::new(0.5, 1.0), Point2::new(2.5, 1.0), 0.0));
    assert!(map.segment_is_free(Point2::new(0.5, 1.5), Point2::new(2.5, 1.5), 0.0));
    assert!(map.segment_is_free(Point2::new(0.5, 1.5), Point2::new(2.5, 1.5), 0.49));
    assert!(!map.segment_is_free(Point2::new(0.5, 1.5), Point2::new(2.5, 1.5), 0.5));
    // Leaving the map is blocked.
    assert!(!map.segment_is_free(Point2::new(0.5, 1.5), Point2::new(-0.5, 1.5), 0.0));
}

/// Regression for fuzz finding `planner/crash-fe74b2bc`: a segment at exactly the clearance from
/// an occupied square (a touch, so blocked) was accepted because rounding put its computed
/// distance a few ulps above the clearance. The comparison now keeps the slack on the blocked side.
#[test]
fn fuzz_planner_crash_fe74b2bc_touch_at_exact_clearance() {
    let mut cells = vec![false; 144];
    for ix in 7..=10 {
        cells[5 * 12 + ix] = true;
    }
    let res = 0.7168627450980392;
    let origin = Point2::new(0.4157015335317005, 0.2705882352941176);
    let grid = formation_core::grid::OccupancyGrid::new(12, 12, res, origin, &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let (a, b) = (
        Point2::new(4.358446631570915, 3.4964705882352938),
        Point2::new(4.358446631570915, 4.930196078431372),
    );
    let clearance = 1.0752941176470587; // 1.5 cells: exactly the distance to cell (7, 5)
    assert!(oracle_distance(&grid, a, b, 3.0) <= clearance);
    assert!(!map.segment_is_free(a, b, clearance));
    assert!(map.segment_is_free(a, b, clearance * (1.0 - 1e-6)));
}

/// Regression for fuzz finding `planner/crash-677f956c`: a smoothed line passing 1.8e-9 cells from
/// the corner of an occupied cell. It is free by that much, but parry (the oracle) reports a
/// touch within its tolerance; the model now keeps a slack of `SLACK_CELLS` = 1e-6 cells on the
/// blocked side, so model and oracle agree that it is blocked.
#[test]
fn fuzz_planner_crash_677f956c_grazing_a_corner_within_the_slack() {
    let mut cells = vec![false; 9];
    cells[3] = true; // (0, 1)
    cells[5] = true; // (2, 1)
    let res = 0.8118989852750439;
    let grid = formation_core::grid::OccupancyGrid::new(
        3,
        3,
        res,
        Point2::new(-1.9782558937972077, 3.0),
        &cells,
    )
    .unwrap();
    let map = ObstacleMap::new(&grid);
    let (a, b) = (
        Point2::new(-0.20711721005327144, 4.77114304514487),
        Point2::new(-1.3165152894995826, 3.661712141959696),
    );
    assert!(oracle_distance(&grid, a, b, 2.0) <= 0.0);
    assert!(!map.segment_is_free(a, b, 0.0));
    const { assert!(formation_core::obstacles::SLACK_CELLS >= 1e-6) };
}
