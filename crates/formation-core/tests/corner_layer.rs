//! The subgoal graph's any-angle layer (`search::subgoal::corners`), which the default search
//! reads its paths from on maps with few corners: on rooms with a handful of rectangular
//! obstacles (small enough for the layer to fit the memory budget, which each test checks), every
//! path is collision-free by the independent oracles, never shorter than the exact any-angle
//! optimum, never longer than the octile optimum, and close to the any-angle optimum.
mod common;
use common::any_angle::{visibility_length, visible};
use common::{free_point, path_is_oracle_free, rectangles, rectangles_at, Rng};
use formation_core::prelude::*;
use nalgebra::Point2;

/// A room of 48-79 cells a side with 3-8 rectangles, its model and a workspace for it.
fn random_rooms(rng: &mut Rng) -> (OccupancyGrid, ObstacleMap, SearchWorkspace) {
    let (w, h) = (48 + rng.below(32), 48 + rng.below(32));
    let k = 3 + rng.below(6);
    let grid = rectangles(rng, w, h, k);
    let map = ObstacleMap::new(&grid);
    (grid, map, SearchWorkspace::new(w, h).unwrap())
}

/// The workspace's subgoal graph has its any-angle layer (so its queries read their paths there).
fn assert_layer(ws: &SearchWorkspace, grid: &OccupancyGrid) {
    let graph = ws
        .subgoal_graph()
        .expect("the default policy is the subgoal graph here");
    let (w, h) = (grid.width(), grid.height());
    let n = graph.subgoal_count();
    assert!(
        graph.has_corner_layer(),
        "{w} x {h}: the layer should fit ({n} subgoals)"
    );
}

/// The octile optimum between the cells of `s` and `g` plus the joins to their centres: what the
/// exact 8-connected search returns before Algorithm 1.
fn octile_length(map: &ObstacleMap, s: Point2<f64>, g: Point2<f64>) -> f64 {
    let mut ws = SearchWorkspace::new(map.grid().width(), map.grid().height()).unwrap();
    search(&mut ws, map, s, g, &SearchOptions::exact_8_connected())
        .unwrap()
        .length_m
}

/// Checks a clearance-0 path from `s` to `g`: its ends, every segment clear of the occupied
/// interiors and every square (the oracles), no longer than the octile optimum. Its length and
/// that optimum.
fn check_free_within_octile(
    grid: &OccupancyGrid,
    map: &ObstacleMap,
    path: &[Point2<f64>],
    s: Point2<f64>,
    g: Point2<f64>,
) -> (f64, f64) {
    assert_eq!((path[0], *path.last().unwrap()), (s, g));
    for seg in path.windows(2) {
        assert!(visible(grid, seg[0], seg[1]), "{seg:?} crosses an obstacle");
    }
    assert!(path_is_oracle_free(grid, path, 0.0));
    let len = polyline_length(path);
    let octile = octile_length(map, s, g);
    assert!(
        len <= octile + 1e-9,
        "{len} longer than the octile optimum {octile}"
    );
    (len, octile)
}

/// Clearance 0: the layer's paths against the exact any-angle oracle. The layer's path between
/// two subgoals is shortest over its corner points (each 1e-3 cells off its corner), and only the
/// joins of the start and goal to it are pulled by Algorithm 1, so the stated factors are tight:
/// median within 1.002 of the optimum and every path within 1.04 (measured 1.00000 and 1.02523
/// here, the worst where a start joins the layer through a subgoal behind it); the jump search's
/// octile paths pulled the same way are held to 1.02 in the median only (`any_angle_oracle.rs`).
#[test]
fn layer_paths_are_collision_free_and_near_the_any_angle_optimum() {
    let mut rng = Rng(0x5eed_c0a1);
    let mut ratios = Vec::new();
    for _ in 0..40 {
        let (grid, map, mut ws) = random_rooms(&mut rng);
        for _ in 0..4 {
            let (s, g) = (free_point(&mut rng, &grid), free_point(&mut rng, &grid));
            let Some(optimum) = visibility_length(&grid, s, g) else {
                assert!(search(&mut ws, &map, s, g, &SearchOptions::default()).is_err());
                continue;
            };
            search(&mut ws, &map, s, g, &SearchOptions::default()).unwrap();
            // The search's own path, then after a repeat Algorithm 1 pass.
            assert!(path_is_oracle_free(&grid, ws.path(), 0.0));
            ws.reduce_path(&map, 0.0).unwrap();
            assert_layer(&ws, &grid);
            let len = check_free_within_octile(&grid, &map, ws.path(), s, g).0;
            assert!(len >= optimum - 1e-9, "{len} below the optimum {optimum}");
            ratios.push(len / optimum);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let (median, max) = (ratios[ratios.len() / 2], *ratios.last().unwrap());
    eprintln!(
        "layer: median {median:.5}, max {max:.5} over {} problems",
        ratios.len()
    );
    assert!(ratios.len() >= 120, "{}", ratios.len());
    assert!(median <= 1.002 && max <= 1.04, "median {median}, max {max}");
}

/// With clearance, on the same kind of rooms: every path keeps a disc of the clearance clear of
/// every occupied square (the parry oracle), at a clearance with corner points (0.3 m: the
/// layer's corners are 0.3 m + 1e-3 cells off the obstacle corners) and at one without (0.7 m:
/// the subgoals' cells touch no corner, so the layer is the graph's edges, walked by moves that
/// the query tests).
#[test]
fn layer_paths_keep_the_clearance() {
    let mut rng = Rng(0xc1ea_2a9c);
    let mut planned = 0;
    for clearance_m in [0.3, 0.7] {
        let opts = SearchOptions {
            clearance_m,
            ..SearchOptions::default()
        };
        for _ in 0..30 {
            let (grid, map, mut ws) = random_rooms(&mut rng);
            for _ in 0..4 {
                let (s, g) = (free_point(&mut rng, &grid), free_point(&mut rng, &grid));
                if !(map.point_is_free(s, clearance_m) && map.point_is_free(g, clearance_m)) {
                    continue;
                }
                if search(&mut ws, &map, s, g, &opts).is_err() {
                    // Complete: then the exact 8-connected search finds nothing either.
                    let exact = SearchOptions {
                        clearance_m,
                        ..SearchOptions::exact_8_connected()
                    };
                    assert!(search(&mut ws, &map, s, g, &exact).is_err());
                    continue;
                }
                assert!(path_is_oracle_free(&grid, ws.path(), clearance_m));
                ws.reduce_path(&map, clearance_m).unwrap();
                assert_layer(&ws, &grid);
                assert!(
                    path_is_oracle_free(&grid, ws.path(), clearance_m),
                    "clearance {clearance_m}: {:?}",
                    ws.path()
                );
                planned += 1;
            }
        }
    }
    assert!(planned >= 150, "{planned}");
}

/// At other cell sizes and origins (0.05 m and 2.5 m cells, the origin off zero; the layer's
/// lengths are in cells, as the table's): every path keeps the clearance, is no longer than the
/// exact 8-connected search's path (the octile optimum plus the joins to the cell centres), and
/// is a fixed point of Algorithm 1 (`reduce_path`, then a fresh pass, removes nothing more).
#[test]
fn layer_paths_at_other_cell_sizes_and_origins() {
    let mut rng = Rng(0x0ce1_15e5);
    let mut planned = 0;
    for res in [0.05, 2.5] {
        for _ in 0..12 {
            let origin = Point2::new(rng.range(-50.0, 50.0) * res, rng.range(-50.0, 50.0) * res);
            let (w, h) = (48 + rng.below(32), 48 + rng.below(32));
            let k = 3 + rng.below(6);
            let grid = rectangles_at(&mut rng, w, h, k, res, origin);
            let map = ObstacleMap::new(&grid);
            let mut ws = SearchWorkspace::new(w, h).unwrap();
            for clearance_cells in [0.0, 0.3] {
                let clearance_m = clearance_cells * res;
                let opts = SearchOptions {
                    clearance_m,
                    ..SearchOptions::default()
                };
                let exact = SearchOptions {
                    clearance_m,
                    ..SearchOptions::exact_8_connected()
                };
                for _ in 0..6 {
                    let (s, g) = (free_point(&mut rng, &grid), free_point(&mut rng, &grid));
                    if !(map.point_is_free(s, clearance_m) && map.point_is_free(g, clearance_m)) {
                        continue;
                    }
                    let Ok(octile) = search(&mut ws, &map, s, g, &exact).map(|st| st.length_m)
                    else {
                        assert!(search(&mut ws, &map, s, g, &opts).is_err());
                        continue;
                    };
                    search(&mut ws, &map, s, g, &opts).unwrap();
                    assert_layer(&ws, &grid);
                    ws.reduce_path(&map, clearance_m).unwrap();
                    let path = ws.path().to_vec();
                    assert!(path_is_oracle_free(&grid, &path, clearance_m), "{path:?}");
                    let len = polyline_length(&path);
                    assert!(len <= octile + 1e-9 * res, "res {res}: {len} > {octile}");
                    let mut again = path.clone();
                    assert_eq!(reduce_waypoints(&map, clearance_m, &mut again).unwrap(), 0);
                    planned += 1;
                }
            }
        }
    }
    assert!(planned >= 200, "{planned}");
}

/// Open maps (2-4 solid blocks of 6-37 cells a side on 184-223 cells a side: sparse enough
/// that the graph keeps its lower bound on the octile optimum, which certifies routes seen from
/// both ends beyond the octile distance between the cells). Queries from corner to corner,
/// close to the diagonal, where that distance is the straight line's length and only the bound
/// certifies a route round a block, and random ones: the whole query where the bound applies,
/// every path collision-free by the oracles and never longer than the octile optimum (the exact
/// 8-connected search's length). A wrong certificate would seldom show here (a pulled any-angle
/// path runs well below the octile optimum): the unit test
/// `optimum_bound_never_exceeds_the_octile_optimum` holds the certified routes' table lengths to
/// the optimum.
#[test]
fn certified_routes_on_open_maps_stay_within_the_octile_optimum() {
    let mut rng = Rng(0x0be7_0a11);
    let mut ratios = Vec::new();
    for _ in 0..8 {
        let (w, h) = (184 + rng.below(40), 184 + rng.below(40));
        let mut cells = vec![false; w * h];
        for b in 0..2 + rng.below(3) {
            // Across a diagonal (the main one, then the other), where the long queries run.
            let (bw, bh) = (6 + rng.below(32), 6 + rng.below(32));
            let along = 0.15 + 0.7 * rng.unit();
            let (cx, cy) = (
                along * w as f64,
                if b % 2 == 0 { along } else { 1.0 - along } * h as f64,
            );
            let jitter = |rng: &mut Rng, c: f64, side: usize, size: usize| {
                (c + rng.range(-8.0, 8.0) - side as f64 / 2.0).clamp(8.0, (size - side - 8) as f64)
                    as usize
            };
            let (x0, y0) = (jitter(&mut rng, cx, bw, w), jitter(&mut rng, cy, bh, h));
            for y in y0..y0 + bh {
                cells[y * w + x0..y * w + x0 + bw].fill(true);
            }
        }
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        for k in 0..12 {
            let near = |rng: &mut Rng, x: usize, y: usize| loop {
                let p = Point2::new(
                    x as f64 + rng.range(-6.0, 6.0),
                    y as f64 + rng.range(-6.0, 6.0),
                );
                let (cx, cy) = (p.x.floor() as i64, p.y.floor() as i64);
                if cx >= 0 && cy >= 0 && cx < w as i64 && cy < h as i64 && !grid.is_occupied(cx, cy)
                {
                    return p;
                }
            };
            let (s, g) = match k % 3 {
                0 => (near(&mut rng, 7, 7), near(&mut rng, w - 7, h - 7)),
                1 => (near(&mut rng, w - 7, 7), near(&mut rng, 7, h - 7)),
                _ => (free_point(&mut rng, &grid), free_point(&mut rng, &grid)),
            };
            search(&mut ws, &map, s, g, &SearchOptions::default()).unwrap();
            let graph = ws.subgoal_graph().expect("the subgoal graph");
            assert!(
                graph.has_corner_layer() && graph.has_optimum_bound(),
                "{w} x {h}"
            );
            let (len, octile) = check_free_within_octile(&grid, &map, ws.path(), s, g);
            ratios.push(len / octile);
        }
    }
    // Any-angle paths: clearly below the octile optimum in the median.
    ratios.sort_by(f64::total_cmp);
    assert!(
        ratios[ratios.len() / 2] < 0.995,
        "median {}",
        ratios[ratios.len() / 2]
    );
}
