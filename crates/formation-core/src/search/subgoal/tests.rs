//! The subgoal graph's query against Dijkstra on the mask.
use super::query::walk;
use super::sweep::{legal, CARDINALS, DIAGONALS};
use super::*;
use crate::grid::OccupancyGrid;
use crate::obstacles::ObstacleMap;
use nalgebra::Point2;

/// The cells of a `w x h` room with `k` random rectangles of 1-7 cells a side.
fn rectangles(next: &mut impl FnMut() -> u64, w: usize, h: usize, k: usize) -> Vec<bool> {
    let mut cells = vec![false; w * h];
    for _ in 0..k {
        let (rw, rh) = (1 + next() as usize % 7, 1 + next() as usize % 7);
        let (x0, y0) = (next() as usize % (w - rw), next() as usize % (h - rh));
        for y in y0..y0 + rh {
            cells[y * w + x0..y * w + x0 + rw].fill(true);
        }
    }
    cells
}

/// Octile distances from `s` on the mask (8-connected, no corner cutting), by Dijkstra.
fn dijkstra(index: &SearchIndex, s: (i64, i64)) -> Vec<f64> {
    let (w, h) = (index.width as i64, index.height as i64);
    let mut dist = vec![f64::INFINITY; (w * h) as usize];
    let mut done = vec![false; (w * h) as usize];
    dist[(s.1 * w + s.0) as usize] = 0.0;
    loop {
        let Some(u) = (0..dist.len())
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        else {
            return dist;
        };
        done[u] = true;
        let (x, y) = (u as i64 % w, u as i64 / w);
        for (dx, dy) in CARDINALS.iter().chain(DIAGONALS.iter()) {
            if legal(index, x, y, *dx, *dy) {
                let v = ((y + dy) * w + x + dx) as usize;
                let d = dist[u] + octile((0, 0), (*dx, *dy));
                if d < dist[v] {
                    dist[v] = d;
                }
            }
        }
    }
}

/// The graph search finds a path exactly when the mask connects the cells, and its refined
/// cell path is made of legal straight runs of exactly the octile optimum's length.
#[test]
fn graph_paths_are_octile_optimal_on_random_maps() {
    let mut next = crate::test_rng::xorshift(0x2545_f491_4f6c_dd1d);
    let mut checked = 0;
    // A map narrower than a word and one wider than a word (the stop bits' word boundaries),
    // with no landmarks, a few, the most and the distance table.
    for ((w, h), sources, bounds) in [
        ((24usize, 20usize), 12, Bounds::Landmarks(0)),
        ((24, 20), 12, Bounds::Landmarks(3)),
        ((24, 20), 12, Bounds::Table),
        ((70, 66), 3, Bounds::Landmarks(8)),
        ((70, 66), 3, Bounds::Table),
        ((130, 20), 3, Bounds::Landmarks(2)),
        ((130, 20), 3, Bounds::Table),
    ] {
        for density in [10u64, 25, 40] {
            for _ in 0..3 {
                let cells: Vec<bool> = (0..w * h).map(|_| next() % 100 < density).collect();
                let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
                let map = ObstacleMap::new(&grid);
                let (index, _) = SearchIndex::prepare(&map, 0.0).unwrap();
                let (graph, _) = SubgoalGraph::build(&index, bounds);
                match bounds {
                    Bounds::Landmarks(count) => {
                        assert_eq!(graph.landmark_count(), count.min(graph.subgoal_count()));
                        assert!(!graph.has_distance_table());
                    }
                    _ => assert!(graph.has_distance_table() && graph.landmark_count() == 0),
                }
                let mut state = SubgoalState::default();
                state.ensure(&graph);
                let free: Vec<(usize, usize)> = (0..w * h)
                    .filter(|&i| !cells[i])
                    .map(|i| (i % w, i / w))
                    .collect();
                for _ in 0..sources {
                    let s = free[next() as usize % free.len()];
                    let dist = dijkstra(&index, (s.0 as i64, s.1 as i64));
                    for _ in 0..12 {
                        let t = free[next() as usize % free.len()];
                        let mut out = Vec::new();
                        let mut exp = 0;
                        let outcome = state.run(&index, &graph, s, t, u64::MAX, &mut exp, &mut out);
                        let best = dist[t.1 * w + t.0];
                        match outcome {
                            SubgoalOutcome::Found => {
                                assert_eq!(out.first(), Some(&s));
                                assert_eq!(out.last(), Some(&t));
                                let mut len = 0.0;
                                for p in out.windows(2) {
                                    let (a, b) = (
                                        (p[0].0 as i64, p[0].1 as i64),
                                        (p[1].0 as i64, p[1].1 as i64),
                                    );
                                    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                                    assert!(dx == 0 || dy == 0 || dx.abs() == dy.abs());
                                    let steps = dx.abs().max(dy.abs());
                                    assert!(walk(&index, a, (dx.signum(), dy.signum()), steps)
                                        .is_some());
                                    len += octile(a, b);
                                }
                                assert!(
                                    (len - best).abs() < 1e-9,
                                    "{s:?} -> {t:?}: {len} vs optimum {best}"
                                );
                                checked += 1;
                            }
                            SubgoalOutcome::NoPath => {
                                assert!(best.is_infinite(), "{s:?} -> {t:?}: missed {best}")
                            }
                            SubgoalOutcome::Budget => panic!("no budget was set"),
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "only {checked} connected pairs");
}

/// `reduce_path` after a subgoal query gives what Algorithm 1 run afresh on the query's path
/// gives (it may skip a pass only when that pass would change nothing), with and without
/// clearance, for the map searched and for another model of the same grid.
#[test]
fn reduce_path_equals_a_fresh_algorithm_1() {
    use crate::search::{search, Children, SearchOptions, SearchWorkspace};
    let mut next = crate::test_rng::xorshift(0x9e37_79b9_7f4a_7c15);
    let (w, h) = (60usize, 50usize);
    let mut compared = 0;
    // Random cells, and rooms of rectangles where the paths come from the any-angle layer.
    for density in [8u64, 20, 30, 0, 0] {
        let cells = if density > 0 {
            (0..w * h).map(|_| next() % 100 < density).collect()
        } else {
            rectangles(&mut next, w, h, 7)
        };
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let (map, other) = (ObstacleMap::new(&grid), ObstacleMap::new(&grid));
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        for clearance_m in [0.0, 0.3] {
            let opts = SearchOptions {
                children: Children::Subgoal,
                clearance_m,
                ..SearchOptions::default()
            };
            for round in 0..40 {
                let p = |n: u64| {
                    Point2::new(
                        (n % w as u64) as f64 + 0.5,
                        (n / w as u64 % h as u64) as f64 + 0.5,
                    )
                };
                let (a, b) = (p(next()), p(next()));
                if search(&mut ws, &map, a, b, &opts).is_err() {
                    continue;
                }
                if density == 0 {
                    let graph = ws.subgoal_graph().expect("the subgoal policy");
                    assert!(graph.has_corner_layer(), "the rooms' layer should fit");
                }
                let mut fresh = ws.path().to_vec();
                let removed =
                    crate::reduce::reduce_waypoints(&map, clearance_m, &mut fresh).unwrap();
                let on = if round % 4 == 0 { &other } else { &map };
                assert_eq!(ws.reduce_path(on, clearance_m).unwrap(), removed);
                assert_eq!(ws.path(), &fresh[..]);
                compared += 1;
            }
        }
    }
    assert!(compared > 100, "{compared}");
}

/// The any-angle layer against the graph it is built on (rooms of random rectangles, with and
/// without clearance): every subgoal pair the graph joins is joined by the layer, the walk's
/// length is its table entry (to the table's rounding), at most the graph's octile distance, and
/// shorter on some pairs (the layer cuts corners); every walked edge is free (a segment at the
/// clearance, or legal moves on the mask) and every corner point keeps the clearance.
#[test]
fn layer_walks_match_their_table_and_the_graph() {
    let mut next = crate::test_rng::xorshift(0x0ddb_a11c_0ffe);
    let (mut pairs, mut shorter) = (0usize, 0usize);
    for (trial, clearance_m) in [0.0, 0.0, 0.3, 0.0, 0.3, 0.7].into_iter().enumerate() {
        let (w, h) = (50 + trial * 4, 56);
        let cells = rectangles(&mut next, w, h, 6 + trial);
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, clearance_m).unwrap();
        let (mut graph, _) = SubgoalGraph::build(&index, Bounds::Table);
        let graph_table = graph.table.clone().expect("forced");
        assert!(graph.add_corners(&map, &index).is_some());
        assert!(graph.add_corners(&map, &index).is_none(), "tried once");
        assert!(
            graph.has_corner_layer(),
            "trial {trial}: the layer should fit"
        );
        let corners = graph.corners.as_ref().unwrap();
        let table = graph.table.as_ref().unwrap();
        let n = graph.subgoal_count() as u32;
        let entry = |t: &DistanceTable, a: u32, b: u32| {
            let (hi, lo) = (a.max(b) as usize, a.min(b) as usize);
            t.dist[DistanceTable::tri(hi) + lo]
        };
        for a in 0..n {
            for b in 0..n {
                let on_graph = entry(&graph_table, a, b);
                let on_layer = entry(table, a, b);
                let mut length = 0.0;
                let walked =
                    corners.walk(a, b, |x, y, by_moves| {
                        let (px, py) = (corners.point(x), corners.point(y));
                        if by_moves {
                            let (cx, cy) = (graph.coords(x), graph.coords(y));
                            let diagonal =
                                graph.edge_is_diagonal_first(x, y).expect("a graph edge");
                            let mid = query::split(cx, cy, diagonal);
                            for (from, to) in [(cx, mid), (mid, cy)] {
                                let (dx, dy) = (to.0 - from.0, to.1 - from.1);
                                let steps = dx.abs().max(dy.abs());
                                assert!(
                                    walk(&index, from, (dx.signum(), dy.signum()), steps).is_some()
                                );
                            }
                            length += octile(cx, cy);
                        } else {
                            assert!(map.segment_is_free(px, py, clearance_m), "{px} {py}");
                            assert!(
                                x >= n || y >= n,
                                "two centres are joined by graph edges only"
                            );
                            length += (py - px).norm();
                        }
                        assert!(map.point_is_free(py, clearance_m));
                        true
                    });
                if on_graph == super::landmarks::UNREACHED {
                    continue;
                }
                assert!(walked, "trial {trial}: {a} -> {b} joined on the graph only");
                let q = table.quantum;
                assert!(
                    (length - f64::from(on_layer) * q).abs() <= table.margin,
                    "{a} {b}"
                );
                assert!(length <= f64::from(on_graph) * q + table.margin, "{a} {b}");
                pairs += 1;
                shorter += usize::from(length < f64::from(on_graph) * q - 0.1);
            }
        }
    }
    // 9961 pairs, 1832 of them more than 0.1 cells shorter, when written.
    assert!(
        pairs > 5_000 && shorter > pairs / 10,
        "{pairs} pairs, {shorter} shorter"
    );
}
