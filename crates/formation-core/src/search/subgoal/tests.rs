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
        for a in 0..n {
            for b in 0..n {
                let on_graph = graph_table.entry(a, b);
                let on_layer = table.entry(a, b);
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

/// The direct-h-reachable stops of `s` by the sweep's definition, one cell at a time (no stop
/// bits, no run skipping): the reference the bit-parallel sweep is held against. `extra` is
/// one more stop (a cell and the id it reports).
fn reference_sweep(
    index: &SearchIndex,
    graph: &SubgoalGraph,
    s: (i64, i64),
    extra: Option<((i64, i64), u32)>,
) -> Vec<u32> {
    let stop = |c: (i64, i64)| match extra {
        Some((e, id)) if c == e => Some(id),
        _ => graph.id_at(c.0, c.1),
    };
    // Free steps from `p` along `d` (no corner cutting) before a stop or a blocked move, and the
    // stop it ends at.
    let run = |p: (i64, i64), (dx, dy): (i64, i64)| {
        let (mut c, mut k) = (p, 0);
        loop {
            if !legal(index, c.0, c.1, dx, dy) {
                return (k, None);
            }
            c = (c.0 + dx, c.1 + dy);
            if let Some(id) = stop(c) {
                return (k, Some(id));
            }
            k += 1;
        }
    };
    let mut out = Vec::new();
    let mut from_s = [0i64; 4];
    for (steps, d) in from_s.iter_mut().zip(CARDINALS) {
        let (j, hit) = run(s, d);
        *steps = j;
        out.extend(hit);
    }
    for (dx, dy) in DIAGONALS {
        let mut max = [from_s[(1 - dx) as usize], from_s[(2 - dy) as usize]];
        let (diag, hit) = run(s, (dx, dy));
        out.extend(hit);
        for i in 1..=diag {
            let p = (s.0 + i * dx, s.1 + i * dy);
            for (side, m) in [(dx, 0), (0, dy)].into_iter().zip(max.iter_mut()) {
                if *m < 0 {
                    continue;
                }
                let (mut j, hit) = run(p, side);
                if j <= *m {
                    if let Some(id) = hit {
                        out.push(id);
                        j -= 1;
                    }
                }
                *m = (*m).min(j);
            }
        }
    }
    out.sort_unstable();
    out
}

/// Random maps of every kind the tests use (open rectangles, dense random cells, widths on both
/// sides of a word), with their masks at a clearance.
fn sweep_maps(next: &mut impl FnMut() -> u64) -> Vec<(ObstacleMap, SearchIndex)> {
    let mut maps = Vec::new();
    for (trial, clearance_m) in [0.0, 0.0, 0.3, 0.0, 0.7, 0.0, 0.0, 0.3]
        .into_iter()
        .enumerate()
    {
        let (w, h) = [
            (44, 40),
            (64, 30),
            (65, 41),
            (130, 24),
            (50, 50),
            (160, 120),
            (70, 66),
            (33, 90),
        ][trial];
        let cells = match trial % 3 {
            0 => rectangles(next, w, h, 3 + trial),
            1 => (0..w * h).map(|_| next() % 100 < 20).collect(),
            _ => (0..w * h).map(|_| next() % 100 < 2).collect(),
        };
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, clearance_m).unwrap();
        maps.push((map, index));
    }
    maps
}

/// The bit-parallel sweep visits exactly the stops of the cell-by-cell reference (as multisets),
/// with and without an extra stop.
#[test]
fn sweep_visits_what_the_definition_gives() {
    let mut next = crate::test_rng::xorshift(0x005e_ed0f_5ee9);
    let mut sweeps = 0usize;
    for (_, index) in sweep_maps(&mut next) {
        let (graph, _) = SubgoalGraph::build(&index, Bounds::Landmarks(0));
        let free: Vec<(i64, i64)> = (0..index.width * index.height)
            .map(|i| ((i % index.width) as i64, (i / index.width) as i64))
            .filter(|&(x, y)| index.free(x, y))
            .collect();
        let goal = graph.subgoal_count() as u32 + 1;
        for _ in 0..400 {
            let s = free[next() as usize % free.len()];
            let extra = (next() % 2 == 0).then(|| (free[next() as usize % free.len()], goal));
            let mut got = Vec::new();
            graph
                .stops(&index, extra)
                .direct_h_reachable(s, &mut |v| got.push(v));
            got.sort_unstable();
            assert_eq!(
                got,
                reference_sweep(&index, &graph, s, extra),
                "{s:?} {extra:?}"
            );
            sweeps += 1;
        }
    }
    assert_eq!(sweeps, 3200);
}

/// The table's route, found by sweeps bounded by the best route so far, costs exactly the least
/// over every pair of the start's and the goal's full direct-h-reachable sets (and the moves
/// straight into the goal where the start's sweep reaches it), on maps with and without the
/// any-angle layer and with clearance.
#[test]
fn bounded_table_route_is_the_best_pair_of_the_full_sweeps() {
    let mut next = crate::test_rng::xorshift(0x7ab1_e5ee_d00d);
    let (mut routes, mut through) = (0usize, 0usize);
    for (trial, clearance_m) in [0.0, 0.0, 0.3, 0.0, 0.7, 0.0].into_iter().enumerate() {
        let (w, h) = (44 + trial * 5, 40);
        // Rooms of rectangles, dense random cells, and a nearly open map (where the bound
        // leaves out whole quadrants).
        let cells = match trial % 3 {
            0 => rectangles(&mut next, w, h, 5 + trial),
            1 => (0..w * h).map(|_| next() % 100 < 2).collect(),
            _ => (0..w * h).map(|_| next() % 100 < 20).collect(),
        };
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, clearance_m).unwrap();
        let (mut graph, _) = SubgoalGraph::build(&index, Bounds::Table);
        if trial % 2 == 0 {
            graph.add_corners(&map, &index);
        }
        let table = graph.table.clone().expect("forced");
        let n = graph.subgoal_count() as u32;
        let goal = n + 1;
        let mut state = SubgoalState::default();
        state.ensure(&graph);
        let free: Vec<(usize, usize)> = (0..w * h)
            .filter(|&i| index.free((i % w) as i64, (i / w) as i64))
            .map(|i| (i % w, i / w))
            .collect();
        let cost = |s: (i64, i64), t: (i64, i64), a: u32, b: u32| -> f64 {
            let (hi, lo) = (a.max(b) as usize, a.min(b) as usize);
            let q = table.dist[DistanceTable::tri(hi) + lo];
            if q == super::landmarks::UNREACHED {
                return f64::INFINITY;
            }
            octile(s, graph.coords(a)) + f64::from(q) * table.quantum + octile(graph.coords(b), t)
        };
        for _ in 0..300 {
            let (s, t) = (
                free[next() as usize % free.len()],
                free[next() as usize % free.len()],
            );
            if s == t {
                continue;
            }
            let (si, ti) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
            let (mut from_s, mut into_t) = (Vec::new(), Vec::new());
            from_s.extend(graph.id_at(si.0, si.1));
            into_t.extend(graph.id_at(ti.0, ti.1));
            graph
                .stops(&index, Some((ti, goal)))
                .direct_h_reachable(si, &mut |v| from_s.push(v));
            graph
                .stops(&index, None)
                .direct_h_reachable(ti, &mut |v| into_t.push(v));
            // The least cost, ties to the least rank: the route whatever the sweeps' order.
            let mut best = (f64::INFINITY, None);
            let mut offer = |c: f64, r: CornerRoute| {
                let better = match best.1 {
                    None => c.is_finite(),
                    Some(b) => c < best.0 || c == best.0 && r.rank() < CornerRoute::rank(b),
                };
                if better {
                    best = (c, Some(r));
                }
            };
            for &a in &from_s {
                if a == goal {
                    offer(octile(si, ti), CornerRoute::Direct);
                    continue;
                }
                for &b in &into_t {
                    offer(cost(si, ti, a, b), CornerRoute::Through(a, b));
                }
            }
            // The sets paired are the definition's.
            for (got, c, extra) in [(&from_s, si, Some((ti, goal))), (&into_t, ti, None)] {
                let mut want = reference_sweep(&index, &graph, c, extra);
                want.extend(graph.id_at(c.0, c.1));
                want.sort_unstable();
                let mut got = got.clone();
                got.sort_unstable();
                assert_eq!(got, want);
            }
            let route = state.table_route(&index, &graph, s, t);
            assert_eq!(route, best.1, "trial {trial}: {s:?} -> {t:?}");
            let best = best.0;
            let got = match route {
                None => f64::INFINITY,
                Some(CornerRoute::Direct) => octile(si, ti),
                Some(CornerRoute::Through(a, b)) => {
                    assert!(from_s.contains(&a) && into_t.contains(&b), "{s:?} {t:?}");
                    through += 1;
                    cost(si, ti, a, b)
                }
                Some(CornerRoute::Seen(..) | CornerRoute::Round(_)) => {
                    panic!("only `seen_route` and `round_route` give such routes")
                }
            };
            assert_eq!(
                got.to_bits(),
                best.to_bits(),
                "trial {trial}: {s:?} -> {t:?}: {got} vs the full sweeps' {best}"
            );
            routes += usize::from(got.is_finite());
        }
    }
    assert!(
        routes > 1_000 && through > routes / 2,
        "{routes} routes, {through} through"
    );
}

/// A route `seen_route` gives joins the start and the goal point to its subgoals' centres by
/// free segments (the exact test, with clearance), is as long as it says (the two segments and
/// the table's entry, in cells, at cell sizes other than 1 m and origins off zero), is at most
/// the octile optimum between the cells (Dijkstra on the mask) plus the end segments under the
/// limit the search gives it, has a layer walk, and is the route its rule defines: the best pair
/// over the 4 subgoals of least straight-line bound within the limit, none when the first is
/// seen from neither end. With no room it gives none. On these maps it finds one for many
/// problems. The same for `round_route`, on the same problems (`check_round_route`).
#[test]
fn seen_routes_are_free_short_enough_and_as_defined() {
    let mut next = crate::test_rng::xorshift(0x05ee_4007);
    let (mut found, mut asked, mut rounds) = (0usize, 0usize, 0usize);
    for (trial, (res, clearance_m)) in
        [(1.0, 0.0), (0.5, 0.0), (2.5, 0.0), (1.0, 0.3), (0.05, 0.02)]
            .into_iter()
            .enumerate()
    {
        let (w, h) = (48 + 6 * trial, 52);
        let cells = rectangles(&mut next, w, h, 4 + trial);
        let origin = Point2::new(-3.25 * trial as f64, 7.5);
        let grid = OccupancyGrid::new(w, h, res, origin, &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, clearance_m).unwrap();
        let (mut graph, _) = SubgoalGraph::build(&index, Bounds::Table);
        graph.add_corners(&map, &index);
        assert!(graph.has_corner_layer(), "trial {trial}");
        let (corners, table) = (
            graph.corners.as_ref().unwrap(),
            graph.table.as_ref().unwrap(),
        );
        let n = graph.subgoal_count() as u32;
        let mut state = SubgoalState::default();
        state.ensure(&graph);
        let free: Vec<(usize, usize)> = (0..w * h)
            .map(|i| (i % w, i / w))
            .filter(|&(x, y)| index.free(x as i64, y as i64))
            .collect();
        let point = |next: &mut dyn FnMut() -> u64| loop {
            let (x, y) = free[next() as usize % free.len()];
            let jitter = |r: u64| (r % 1000) as f64 / 1000.0 * 0.8 - 0.4;
            let p = grid.cell_center(x, y)
                + nalgebra::Vector2::new(jitter(next()), jitter(next())) * res;
            if map.point_is_free(p, clearance_m) {
                return (p, (x, y));
            }
        };
        let centre = |v: u32| {
            let (x, y) = graph.coords(v);
            grid.cell_center(x as usize, y as usize)
        };
        for _ in 0..60 {
            let (start, s) = point(&mut next);
            let dist = dijkstra(&index, (s.0 as i64, s.1 as i64));
            for _ in 0..5 {
                let (goal, t) = point(&mut next);
                let ends = ((start - grid.cell_center(s.0, s.1)).norm()
                    + (goal - grid.cell_center(t.0, t.1)).norm())
                    / res;
                let limit = crate::search::seen_limit_cells(&grid, (start, s), (goal, t));
                let free_to = |c: Point2<f64>, from_start: bool| {
                    let (a, b) = if from_start { (start, c) } else { (c, goal) };
                    map.segment_is_free(a, b, clearance_m)
                };
                assert_eq!(
                    state.seen_route::<4, 1>(&graph, &grid, (start, goal), 0.0, |_, c, e| free_to(
                        c, e
                    )),
                    None
                );
                assert_eq!(
                    round_route(&graph, &grid, (start, goal), 0.0, |_, c, e| free_to(c, e)),
                    None
                );
                asked += 1;
                rounds += check_round_route(&graph, &grid, (start, goal), limit, &free_to, res)
                    .inspect(|&length| {
                        // At most the octile optimum between the cells plus the end segments.
                        let optimum = dist[t.1 * w + t.0] + ends;
                        assert!(length <= optimum + 1e-9, "{length} > {optimum}");
                    })
                    .is_some() as usize;
                // The rule, by brute force: candidates by bound (ids break ties), the first
                // seen from neither end ends it, the best pair over the rest.
                let bound = |v: u32| ((start - centre(v)).norm() + (centre(v) - goal).norm()) / res;
                let mut order: Vec<u32> = (0..n).filter(|&v| bound(v) <= limit).collect();
                order.sort_by(|&a, &b| bound(a).total_cmp(&bound(b)).then(a.cmp(&b)));
                order.truncate(4);
                let seen: Vec<(bool, bool)> = order
                    .iter()
                    .map(|&v| (free_to(centre(v), true), free_to(centre(v), false)))
                    .collect();
                let mut want: Option<(f64, u32, u32)> = None;
                if !order.is_empty() && (seen[0].0 || seen[0].1) {
                    let from = |k: usize| {
                        order
                            .iter()
                            .zip(&seen)
                            .filter(move |(_, s)| if k == 0 { s.0 } else { s.1 })
                    };
                    for (&a, _) in from(0) {
                        for (&b, _) in from(1) {
                            let q = table.entry(a, b);
                            if q == super::landmarks::UNREACHED {
                                continue;
                            }
                            let c = ((start - centre(a)).norm() + (centre(b) - goal).norm()) / res
                                + f64::from(q) * table.quantum;
                            if want.is_none_or(|w| c < w.0) {
                                want = Some((c, a, b));
                            }
                        }
                    }
                }
                let want = want.filter(|w| w.0 + table.margin <= limit);
                // The caller takes the route within the limit (or certified: not here).
                let got = state
                    .seen_route::<4, 1>(&graph, &grid, (start, goal), limit, |_, c, e| {
                        free_to(c, e)
                    })
                    .filter(|r| r.cells + table.margin <= limit);
                assert!(
                    match (got, want) {
                        (Some(r), Some(w)) => (r.cells - w.0).abs() < 1e-9,
                        (g, w) => g.is_none() && w.is_none(),
                    },
                    "trial {trial}: {start} -> {goal}: {got:?} vs {want:?}"
                );
                let Some(r) = got else {
                    continue;
                };
                let (ca, cb) = (centre(r.a), centre(r.b));
                assert!(free_to(ca, true) && free_to(cb, false), "trial {trial}");
                let length = ((start - ca).norm() + (cb - goal).norm()) / res
                    + f64::from(table.entry(r.a, r.b)) * table.quantum;
                assert!(
                    (r.cells - length).abs() < 1e-9,
                    "trial {trial}: {} vs {length}",
                    r.cells
                );
                // At most the octile optimum between the cells plus the end segments.
                let optimum = dist[t.1 * w + t.0] + ends;
                assert!(
                    r.cells + table.margin <= optimum + 1e-9,
                    "trial {trial}: {} > {optimum}",
                    r.cells
                );
                assert!(corners.walk(r.a, r.b, |_, _, _| true), "trial {trial}");
                found += 1;
            }
        }
    }
    // 876 of 1500 when written; round routes 218.
    assert!(found > asked / 4, "{found} of {asked}");
    assert!(rounds > asked / 10, "{rounds} round routes of {asked}");
}

/// Checks `round_route` from `start` to `goal` under `limit` against its rule, by brute force:
/// of the corner points where both ends lie in the two quadrants beside the corner (one in
/// each: the quadrants next to its occupied cell's, which lies diagonally behind the point) and
/// the route turns towards the occupied cell, within the limit, the 4 of least `|start q| + |q
/// goal|` (ids break ties), the first seen from both ends. Its segments are free and its length
/// (cells) is what it says. Returns the length.
fn check_round_route(
    graph: &SubgoalGraph,
    grid: &OccupancyGrid,
    (start, goal): (Point2<f64>, Point2<f64>),
    limit: f64,
    free_to: &impl Fn(Point2<f64>, bool) -> bool,
    res: f64,
) -> Option<f64> {
    let corners = graph.corners.as_ref().unwrap();
    let n = graph.subgoal_count() as u32;
    let points = corners.corner_points();
    let length = |q: Point2<f64>| ((start - q).norm() + (q - goal).norm()) / res;
    let side = |k: u8, q: Point2<f64>, p: Point2<f64>| {
        // The occupied cell is behind `q` against its away signs.
        let (ax, ay) = (k & 1 != 0, k & 2 != 0);
        let (east, north) = (p.x > q.x, p.y > q.y);
        let off_axes = p.x != q.x && p.y != q.y;
        match (off_axes, east == ax, north == ay) {
            (true, true, false) => Some(0),
            (true, false, true) => Some(1),
            _ => None,
        }
    };
    // The route turns towards the occupied cell at `q`: the cell on the inside of the turn.
    let wraps = |k: u8, q: Point2<f64>| {
        let inward = -nalgebra::Vector2::new(
            if k & 1 != 0 { 1.0 } else { -1.0 },
            if k & 2 != 0 { 1.0 } else { -1.0 },
        );
        let (into, out) = (q - start, goal - q);
        into.perp(&out) * into.perp(&inward) > 0.0
    };
    let mut order: Vec<(f64, u32)> = (0..points.len() as u32)
        .filter(|&i| {
            let (k, q) = (corners.kind(n + i), points[i as usize]);
            matches!((side(k, q, start), side(k, q, goal)), (Some(a), Some(b)) if a != b)
                && wraps(k, q)
        })
        .map(|i| (length(points[i as usize]), i))
        .filter(|&(l, _)| l <= limit)
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    order.truncate(4);
    let want = order.iter().find(|&&(_, i)| {
        let q = points[i as usize];
        free_to(q, true) && free_to(q, false)
    });
    let got = round_route(graph, grid, (start, goal), limit, |_, c, e| free_to(c, e));
    match (got, want) {
        (Some((v, l)), Some(&(wl, i))) => {
            assert_eq!(v, n + i, "{start} -> {goal}");
            assert!((l - wl).abs() < 1e-9, "{l} vs {wl}");
            let q = corners.point(v);
            assert!(free_to(q, true) && free_to(q, false));
            assert!((l - length(q)).abs() < 1e-9);
            Some(l)
        }
        (None, None) => None,
        (g, w) => panic!("{start} -> {goal}: {g:?} vs {w:?}"),
    }
}

/// The lower bound on the octile optimum (`optimum` module) never certifies more than the
/// optimum (Dijkstra on the mask), on maps of rectangles and of scattered cells (grazing lines,
/// diagonal pinches, rectangles touching at corners), for pairs of cells whose straight segment
/// is blocked and pairs whose segment only touches (the bound's own straight test); and it is
/// close to it: within 2 cells on at least 60 % of the blocked pairs (the bound loses
/// `2 - sqrt 2` per bend), where the octile distance between the cells is mostly further. The
/// routes seen from both ends (`seen_route` over 8 subgoals, no cap) that it certifies are no
/// longer than the optimum, by their table length, and it certifies some.
#[test]
fn optimum_bound_never_exceeds_the_octile_optimum() {
    let mut next = crate::test_rng::xorshift(0x0b7e_5eed);
    let (mut pairs, mut close, mut octile_close) = (0usize, 0usize, 0usize);
    let (mut certified, mut touching) = (0usize, 0usize);
    for trial in 0..12 {
        let (w, h) = (40 + 2 * trial, 36);
        let cells: Vec<bool> = if trial % 2 == 0 {
            rectangles(&mut next, w, h, 6 + trial)
        } else {
            let density = [4, 10, 20][trial / 2 % 3];
            (0..w * h).map(|_| next() % 100 < density).collect()
        };
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, 0.0).unwrap();
        let (mut graph, _) = SubgoalGraph::build(&index, Bounds::Table);
        graph.add_corners(&map, &index);
        let Some(bound) = OptimumBound::build(&map, &index, &graph, f64::INFINITY) else {
            continue; // more corners than it takes
        };
        let mut state = SubgoalState::default();
        state.ensure(&graph);
        let free: Vec<(i64, i64)> = (0..(w * h) as i64)
            .map(|i| (i % w as i64, i / w as i64))
            .filter(|&(x, y)| index.free(x, y))
            .collect();
        let centre = |c: (i64, i64)| (c.0 as f64 + 0.5, c.1 as f64 + 0.5);
        for _ in 0..12 {
            let s = free[next() as usize % free.len()];
            let dist = dijkstra(&index, s);
            for _ in 0..25 {
                let t = free[next() as usize % free.len()];
                let optimum = dist[(t.1 * w as i64 + t.0) as usize];
                let (ps, pt) = (centre(s), centre(t));
                if !optimum.is_finite() || s == t {
                    continue;
                }
                for over in [1e-6, 1e-3, 0.3] {
                    assert!(
                        !bound.certifies(&map, ps, pt, optimum + over),
                        "trial {trial}: {s:?} -> {t:?} certified above its optimum {optimum}"
                    );
                }
                let point = |p: (f64, f64)| Point2::new(p.0, p.1);
                if map.segment_misses_interiors(ps, pt) {
                    touching += !map.segment_is_free(point(ps), point(pt), 0.0) as usize;
                    continue;
                }
                pairs += 1;
                close += bound.certifies(&map, ps, pt, optimum - 2.0) as usize;
                octile_close += (octile(s, t) >= optimum - 2.0) as usize;
                let Some(table) = graph.table.as_ref() else {
                    continue;
                };
                let free_to = |c: Point2<f64>, from_start: bool| {
                    let (a, b) = if from_start {
                        (point(ps), c)
                    } else {
                        (c, point(pt))
                    };
                    map.segment_is_free(a, b, 0.0)
                };
                let ends = (point(ps), point(pt));
                let seen = state.seen_route::<CERTIFIED_CANDIDATES, CERTIFIED_GIVE_UP_AFTER>(
                    &graph,
                    &grid,
                    ends,
                    f64::INFINITY,
                    |_, c, e| free_to(c, e),
                );
                if let Some(r) = seen {
                    let cells = r.cells + table.margin;
                    if bound.certifies(&map, ps, pt, cells) {
                        certified += 1;
                        assert!(
                            cells <= optimum + 1e-9,
                            "trial {trial}: {cells} > {optimum}"
                        );
                    }
                }
            }
        }
    }
    assert!(
        pairs > 1000 && touching > 20,
        "{pairs} pairs, {touching} touching"
    );
    assert!(close * 10 >= pairs * 6, "{close} of {pairs} within 2 cells");
    assert!(
        octile_close < close,
        "{octile_close} of {pairs} by the octile distance"
    );
    assert!(certified > 100, "{certified} certified");
}

/// Counts of [`check_fans`]: random end points, how many of them the fans settled seen and
/// hidden, and how many grazing ones they settled.
#[derive(Default, Clone, Copy)]
struct FanCounts {
    random: usize,
    seen: usize,
    hidden: usize,
    grazing: usize,
}

impl FanCounts {
    /// At least half the random end points settled (some 12 % are off the map, which the fans
    /// leave to the test), over a thousand each way, and over a hundred grazing ones.
    fn assert_most_settled(&self) {
        let FanCounts {
            random,
            seen,
            hidden,
            grazing,
        } = *self;
        eprintln!("settled seen {seen}, hidden {hidden} of {random}; grazing {grazing}");
        let settled = seen + hidden;
        assert!(settled * 2 >= random, "settled {settled} of {random}");
        assert!(seen > 1000 && hidden > 1000, "seen {seen}, hidden {hidden}");
        assert!(grazing > 100, "grazing settled {grazing}");
    }
}

/// Holds `fans` (of the vertices `apex`, cell units) to `exact` (the segment test they answer,
/// on cell units, tried both ways) for end points anywhere (off the map too), at grid points,
/// and on and just beside the lines from a vertex through obstacle corners (where a segment
/// touches a square).
fn check_fans(
    next: &mut impl FnMut() -> u64,
    (w, h, cells): (usize, usize, &[bool]),
    fans: &sight::SightFans,
    apex: &[(f64, f64)],
    exact: impl Fn((f64, f64), (f64, f64)) -> bool,
    counts: &mut FanCounts,
) {
    let check = |v: usize, p: (f64, f64)| -> Option<bool> {
        let got = fans.settles(v as u32, p)?;
        let a = apex[v];
        assert_eq!(got, exact(a, p), "{a:?} -> {p:?}");
        assert_eq!(got, exact(p, a), "{p:?} -> {a:?}");
        Some(got)
    };
    let mut unit = || (next() % 1_000_000) as f64 / 1e6;
    for _ in 0..3000 {
        let v = (unit() * apex.len() as f64) as usize;
        let p = (unit() * (w + 4) as f64 - 2.0, unit() * (h + 4) as f64 - 2.0);
        counts.random += 1;
        if let Some(free) = check(v, p) {
            *if free {
                &mut counts.seen
            } else {
                &mut counts.hidden
            } += 1;
        }
        // A grid point, and the line through an obstacle corner, on it and a hair beside.
        let grid_point = |x: f64, n: usize| (x * (n + 1) as f64).floor();
        let (gx, gy) = (unit(), unit());
        check(v, (grid_point(gx, w), grid_point(gy, h)));
        let (ix, iy) = ((unit() * w as f64) as usize, (unit() * h as f64) as usize);
        if cells[iy * w + ix] {
            let corner = (ix as f64 + unit().round(), iy as f64 + unit().round());
            let a = apex[v];
            let t = 1.0 + unit() * 3.0;
            let (pu, pv) = (a.0 + t * (corner.0 - a.0), a.1 + t * (corner.1 - a.1));
            let (nu, nv) = (a.1 - corner.1, corner.0 - a.0);
            let off = 1e-7 / nu.hypot(nv).max(1e-12);
            for k in [-1.0, 0.0, 1.0] {
                counts.grazing +=
                    check(v, (pu + k * off * nu, pv + k * off * nv)).is_some() as usize;
            }
        }
    }
}

/// The maps of the sight fans' tests: 36 of rectangles or scattered cells, 30-99 cells a side.
fn fan_maps(next: &mut impl FnMut() -> u64) -> Vec<(usize, usize, Vec<bool>)> {
    (0..36)
        .map(|trial| {
            let (w, h) = (30 + next() as usize % 70, 30 + next() as usize % 70);
            let cells = if trial % 4 == 3 {
                (0..w * h).map(|_| next() % 50 == 0).collect()
            } else {
                let k = 3 + next() as usize % 12;
                rectangles(next, w, h, k)
            };
            (w, h, cells)
        })
        .collect()
}

/// Rooms of 128 to 1024 wedges per vertex, for `n` vertices.
fn fan_room(trial: usize, n: usize) -> f64 {
    [f64::INFINITY, 134.0, 604.0][trial % 3] * 4.0 * n as f64
}

/// The sight fans settle a segment test only with the segment test's answer (both directions),
/// with and without clearance, at every wedge count; and they settle most random ones, both
/// ways (the vertices are cell centres free with the clearance, as subgoals' are).
#[test]
fn sight_fans_settle_segments_as_the_segment_test_does() {
    let mut next = crate::test_rng::xorshift(0x51_6E7);
    let res = 0.5;
    let mut counts = FanCounts::default();
    for (trial, (w, h, cells)) in fan_maps(&mut next).into_iter().enumerate() {
        let grid = OccupancyGrid::new(w, h, res, Point2::new(-3.0, 2.0), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let clearance = [0.0, 0.0, 0.3, 0.8][trial % 4 / 2 + trial % 2 * 2 % 3];
        let mut apex = Vec::new();
        while apex.len() < 12 {
            let (x, y) = (next() as usize % w, next() as usize % h);
            if map.point_is_free(grid.cell_center(x, y), clearance) {
                apex.push((x as f64 + 0.5, y as f64 + 0.5));
            }
        }
        let touch = sight::Touch::Blocks {
            clearance_cells: clearance / res,
        };
        let room = fan_room(trial, apex.len());
        let fans = sight::SightFans::build(&grid, apex.clone(), touch, room).unwrap();
        let metres = |(u, v): (f64, f64)| grid.origin() + nalgebra::Vector2::new(u, v) * res;
        let exact = |a, b| map.segment_is_free(metres(a), metres(b), clearance);
        check_fans(&mut next, (w, h, &cells), &fans, &apex, exact, &mut counts);
    }
    counts.assert_most_settled();
}

/// The same for the interior test, from convex corners of the occupied cells (as the lower
/// bound's corners are): a segment may touch squares, and its own corner's square, but at the
/// corner, in the directions outside its quadrant.
#[test]
fn interior_fans_settle_segments_as_the_interior_test_does() {
    let mut next = crate::test_rng::xorshift(0x1_7E51);
    let mut counts = FanCounts::default();
    for (trial, (w, h, cells)) in fan_maps(&mut next).into_iter().enumerate() {
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        // Grid points with one occupied cell of four round them (none on the border: the
        // outside counts as occupied).
        let occupied = |x: i64, y: i64| grid.is_occupied(x, y);
        let apex: Vec<(f64, f64)> = (0..=h as i64)
            .flat_map(|y| (0..=w as i64).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let round = [(x - 1, y - 1), (x, y - 1), (x - 1, y), (x, y)];
                round.iter().filter(|&&(a, b)| occupied(a, b)).count() == 1
            })
            .map(|(x, y)| (x as f64, y as f64))
            .take(40)
            .collect();
        let room = fan_room(trial, apex.len());
        let fans = sight::SightFans::build(&grid, apex.clone(), sight::Touch::Allowed, room);
        let exact = |a, b| map.segment_misses_interiors(a, b);
        check_fans(
            &mut next,
            (w, h, &cells),
            &fans.unwrap(),
            &apex,
            exact,
            &mut counts,
        );
    }
    counts.assert_most_settled();
}

/// A layer path's way-points find their own fans: with no clearance every corner point is found
/// by its point and kind (and a point beside it is not), and the fans' answers from the
/// way-points, centres and corner points, are the segment test's; with clearance only the
/// centres have fans, and corner points are not found.
#[test]
fn layer_way_points_find_their_fans() {
    let mut next = crate::test_rng::xorshift(0xFA_5E7);
    let (mut settled, mut corner_points) = (0, [0, 0]);
    for (trial, clearance_m) in [0.0, 0.0, 0.1, 0.0].into_iter().enumerate() {
        let (w, h) = (256, 240 + trial * 8);
        let mut cells = vec![false; w * h];
        for _ in 0..3 {
            let (rw, rh) = (5 + next() as usize % 40, 5 + next() as usize % 40);
            let (x0, y0) = (next() as usize % (w - rw), next() as usize % (h - rh));
            for y in y0..y0 + rh {
                cells[y * w + x0..y * w + x0 + rw].fill(true);
            }
        }
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::new(1.0, -2.0), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (index, _) = SearchIndex::prepare(&map, clearance_m).unwrap();
        let (mut graph, _) = SubgoalGraph::build(&index, Bounds::Table);
        graph.add_corners(&map, &index);
        assert!(graph.has_sight_fans(), "trial {trial}");
        let corners = graph.corners.as_ref().unwrap();
        for (v, &p) in corners.points().iter().enumerate() {
            let k = corners.kind(v as u32);
            if crate::reduce::kind::is_corner(k) {
                let found = corners.corner_vertex(&grid, p, k);
                let want = (clearance_m == 0.0).then_some(v as u32);
                assert_eq!(found, want, "trial {trial}: {p}");
                corner_points[usize::from(clearance_m > 0.0)] += 1;
                let beside = p + nalgebra::Vector2::new(1e-9, 0.0);
                assert_eq!(corners.corner_vertex(&grid, beside, k), None);
            }
            for _ in 0..200 {
                let q = grid.cell_center(next() as usize % w, next() as usize % grid.height());
                if let Some(free) = graph.sight_settles_at(&grid, p, k, q) {
                    assert_eq!(free, map.segment_is_free(p, q, clearance_m), "{p} -> {q}");
                    assert!(clearance_m == 0.0 || k == crate::reduce::kind::CENTRE);
                    settled += 1;
                }
            }
        }
    }
    assert!(settled > 5000, "settled {settled}");
    assert!(
        corner_points[0] > 10 && corner_points[1] > 3,
        "{corner_points:?}"
    );
}
