//! The loose A* and Algorithm 1: paths pass the independent oracle, Algorithm 1 never lengthens,
//! and the same input gives bit-identical output.
mod common;
use common::*;
use formation_core::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation_core::prelude::*;
use nalgebra::{Point2, Vector2};

fn option_sets() -> Vec<SearchOptions> {
    vec![
        SearchOptions::default(),
        SearchOptions {
            k: 8,
            children: Children::Compass,
            ..SearchOptions::default()
        },
        SearchOptions {
            children: Children::Ring,
            ..SearchOptions::default()
        },
        SearchOptions {
            children: Children::Ring,
            block_pruning: true,
            ..SearchOptions::default()
        },
        SearchOptions {
            k: 3,
            children: Children::Ring,
            heuristic: Heuristic::Euclidean,
            heuristic_weight: 1.5,
            ..SearchOptions::default()
        },
        SearchOptions {
            children: Children::Ring,
            start_heading_rad: Some(1.0),
            ..SearchOptions::default()
        },
        SearchOptions {
            children: Children::Subgoal,
            ..SearchOptions::default()
        },
    ]
}

/// Random maps, clearances and endpoints: every returned path, before and after Algorithm 1,
/// passes the parry oracle; Algorithm 1 never lengthens it; it starts and ends where asked.
#[test]
fn random_maps_give_oracle_free_paths() {
    let mut rng = Rng(77);
    let mut solved = 0;
    for trial in 0..120 {
        let (w, h) = (10 + rng.below(40), 10 + rng.below(40));
        let res = [1.0, 0.1, 0.05][trial % 3];
        let density = rng.range(0.0, 0.35);
        let grid = random_grid(&mut rng, w, h, density, res);
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        for opts in option_sets() {
            let clearance_m = [0.0, 0.3 * res, 1.2 * res][rng.below(3)];
            let opts = SearchOptions {
                clearance_m,
                ..opts
            };
            let span = Vector2::new(w as f64 * res, h as f64 * res);
            let p = |rng: &mut Rng| {
                grid.origin() + Vector2::new(rng.unit() * span.x, rng.unit() * span.y)
            };
            let (s, g) = (p(&mut rng), p(&mut rng));
            let Ok(stats) = search(&mut ws, &map, s, g, &opts) else {
                continue;
            };
            solved += 1;
            let raw = ws.path().to_vec();
            assert_eq!((raw[0], *raw.last().unwrap()), (s, g));
            assert!(
                path_is_oracle_free(&grid, &raw, clearance_m),
                "trial {trial}: raw path collides"
            );
            assert!((polyline_length(&raw) - stats.length_m).abs() < 1e-9);
            ws.reduce_path(&map, clearance_m).unwrap();
            let reduced = ws.path();
            assert!(
                path_is_oracle_free(&grid, reduced, clearance_m),
                "trial {trial}: reduced path collides"
            );
            assert!(polyline_length(reduced) <= polyline_length(&raw) + 1e-9);
            assert_eq!((reduced[0], *reduced.last().unwrap()), (s, g));
        }
    }
    assert!(solved > 150, "only {solved} solved");
}

/// On the benchmark maps too, with a clearance: oracle-free, never longer after Algorithm 1.
#[test]
fn benchmark_maps_give_oracle_free_paths() {
    for rel in [
        "dao/den312d.map.scen",
        "street/Berlin_0_256.map.scen",
        "maze/maze512-1-0.map.scen",
    ] {
        let scen = shared_data().join("movingai/scen").join(rel);
        let problems = load_scenario(&scen).unwrap();
        let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
        let compass = SearchOptions {
            k: 8,
            children: Children::Compass,
            ..SearchOptions::default()
        };
        let subgoal = SearchOptions {
            children: Children::Subgoal,
            ..SearchOptions::default()
        };
        for (opts, clearance_m) in [
            (SearchOptions::default(), 0.0),
            (SearchOptions::default(), 0.45),
            (compass, 0.0),
            (compass, 0.45),
            (subgoal, 0.0),
            (subgoal, 0.45),
        ] {
            let opts = SearchOptions {
                clearance_m,
                ..opts
            };
            for p in problems.iter().step_by(problems.len() / 25) {
                let Ok(stats) = search(&mut ws, &map, p.start_point(), p.goal_point(), &opts)
                else {
                    assert!(
                        clearance_m > 0.0,
                        "{rel}: a point robot must always find the path"
                    );
                    continue;
                };
                let raw = ws.path().to_vec();
                assert!(path_is_oracle_free(&grid, &raw, clearance_m), "{rel}");
                ws.reduce_path(&map, clearance_m).unwrap();
                assert!(path_is_oracle_free(&grid, ws.path(), clearance_m), "{rel}");
                assert!(polyline_length(ws.path()) <= polyline_length(&raw) + 1e-9);
                let len = polyline_length(ws.path());
                if clearance_m == 0.0 && opts.children != Children::Compass {
                    // The jump search and the subgoal graph are octile-optimal and Algorithm 1
                    // only shortens.
                    assert!(!stats.fallback, "{rel}: a point robot needs no fallback");
                    assert!(!stats.subgoal_fallback, "{rel}: no subgoal fallback either");
                    assert!(
                        // The published optima are rounded to 4 decimals (den312d: 13.4142).
                        len <= p.optimal_length + 1e-4,
                        "{rel}: {len} above the octile optimum {}",
                        p.optimal_length
                    );
                    // Never shorter than the straight line.
                    assert!(len >= (p.goal_point() - p.start_point()).norm() - 1e-9);
                } else if clearance_m == 0.0 {
                    // Compass k = 8 measured up to 4.34 of the optimum on Berlin_0_256 (a
                    // lattice of step 8 overshoots narrow turns); 4.5 catches a regression.
                    assert!(len <= 4.5 * p.optimal_length + 1.0, "{rel}: {len}");
                }
            }
        }
    }
}

/// Per query: its index and the bits of its reduced path, if it was solved.
type Outcome = Vec<(usize, Option<Vec<(u64, u64)>>)>;

/// Same input, same output, bit for bit: across runs, workspaces and interleaved queries.
#[test]
fn output_is_bit_identical() {
    let mut rng = Rng(3);
    let grid = random_grid(&mut rng, 80, 60, 0.25, 0.1);
    let map = ObstacleMap::new(&grid);
    let queries: Vec<(Point2<f64>, Point2<f64>)> = (0..60)
        .map(|_| {
            let p = |rng: &mut Rng| {
                grid.origin() + Vector2::new(rng.range(0.0, 8.0), rng.range(0.0, 6.0))
            };
            (p(&mut rng), p(&mut rng))
        })
        .collect();
    let run = |ws: &mut SearchWorkspace, order: &[usize]| -> Outcome {
        order
            .iter()
            .map(|&i| {
                let (s, g) = queries[i];
                let r = search(ws, &map, s, g, &SearchOptions::default())
                    .ok()
                    .map(|_| {
                        ws.reduce_path(&map, 0.0).unwrap();
                        ws.path()
                            .iter()
                            .map(|p| (p.x.to_bits(), p.y.to_bits()))
                            .collect()
                    });
                (i, r)
            })
            .collect()
    };
    let forward: Vec<usize> = (0..queries.len()).collect();
    let backward: Vec<usize> = forward.iter().rev().copied().collect();
    let mut ws1 = SearchWorkspace::new(80, 60).unwrap();
    let mut ws2 = SearchWorkspace::new(80, 60).unwrap();
    let a = run(&mut ws1, &forward);
    let b = run(&mut ws1, &forward);
    let mut c = run(&mut ws2, &backward);
    c.reverse();
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert!(a.iter().filter(|(_, r)| r.is_some()).count() > 20);
}

/// k = 1 with ring children and the goal-visibility stop is never longer than exact A*: it stops
/// at a node whose straight segment to the goal is free, with f = g + d <= the optimum.
#[test]
fn goal_visibility_never_lengthens_exact_search() {
    let scen = shared_data().join("movingai/scen/dao/den312d.map.scen");
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
    let opts = SearchOptions {
        goal_visibility_stop: true,
        ..SearchOptions::exact_8_connected()
    };
    for p in &problems {
        search(&mut ws, &map, p.start_point(), p.goal_point(), &opts).unwrap();
        assert!(polyline_length(ws.path()) <= p.optimal_length + 1e-3);
    }
}

/// `block_pruning` (one expansion per `k x k` block) keeps the search complete: whenever the
/// unpruned ring search finds a path, the pruned one finds one too, and it is oracle-free.
#[test]
fn block_pruning_stays_complete() {
    let mut rng = Rng(11);
    let (mut both, mut pruned_fewer) = (0, 0);
    for _ in 0..200 {
        let (w, h) = (20 + rng.below(30), 20 + rng.below(30));
        let density = rng.range(0.05, 0.3);
        let grid = random_grid(&mut rng, w, h, density, 1.0);
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        let p = |rng: &mut Rng| Point2::new(rng.below(w) as f64 + 0.5, rng.below(h) as f64 + 0.5);
        let (s, g) = (p(&mut rng), p(&mut rng));
        let ring = SearchOptions {
            children: Children::Ring,
            ..SearchOptions::default()
        };
        let Ok(plain) = search(&mut ws, &map, s, g, &ring) else {
            continue;
        };
        let pruned = search(
            &mut ws,
            &map,
            s,
            g,
            &SearchOptions {
                block_pruning: true,
                ..ring
            },
        )
        .expect("block pruning lost a path the plain ring search found");
        assert!(path_is_oracle_free(&grid, ws.path(), 0.0));
        both += 1;
        if pruned.expansions < plain.expansions {
            pruned_fewer += 1;
        }
    }
    assert!(both > 40, "{both}");
    // It is there to save expansions: most queries must see it do so.
    assert!(pruned_fewer * 2 > both, "{pruned_fewer} of {both}");
}

/// A start off the clearance mask (its cell's centre is too close to the map's edge, the start
/// itself is not): the jump and subgoal searches cannot start there, the lattice fallback plans
/// from the start point itself; with `lattice_fallback: false` the answer is a typed `NoPath`
/// that says no fallback ran.
#[test]
fn lattice_fallback_can_be_turned_off() {
    // 20 x 12, a block across the straight line between start and goal.
    let mut cells = vec![false; 20 * 12];
    for y in 3..9 {
        for x in 8..11 {
            cells[y * 20 + x] = true;
        }
    }
    let grid = OccupancyGrid::new(20, 12, 1.0, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(20, 12).unwrap();
    let (s, g) = (Point2::new(0.9, 5.5), Point2::new(18.5, 5.5));
    for children in [Children::Jps, Children::Subgoal, Children::Auto] {
        let opts = SearchOptions {
            children,
            clearance_m: 0.6,
            ..SearchOptions::default()
        };
        assert!(opts.lattice_fallback, "on by default");
        let stats = search(&mut ws, &map, s, g, &opts).expect("the lattice plans from the start");
        assert!(stats.fallback, "{children:?}: the fallback ran");
        assert!(path_is_oracle_free(&grid, ws.path(), 0.6));
        let off = SearchOptions {
            lattice_fallback: false,
            ..opts
        };
        match search(&mut ws, &map, s, g, &off) {
            Err(PlanError::NoPath { stats, .. }) => assert!(!stats.fallback, "{children:?}"),
            other => panic!("{children:?}: expected NoPath, got {other:?}"),
        }
    }
}

/// With no clearance the jump search's "no path" is final (the lattice's moves are the mask's):
/// on random grids dense enough that many pairs lie in different components, every default
/// policy finds a path exactly when an independent breadth-first search over the free cells
/// (8-connected, no corner cutting) joins start and goal, and never runs the lattice fallback.
#[test]
fn no_path_without_clearance_is_settled_without_the_lattice() {
    let mut rng = Rng(0x005e_ed0f_0bad);
    let (mut apart, mut joined) = (0, 0);
    for round in 0..40 {
        let (w, h) = (24 + rng.below(20), 18 + rng.below(20));
        let grid = random_grid(&mut rng, w, h, 0.40 + 0.05 * (round % 2) as f64, 1.0);
        let map = ObstacleMap::new(&grid);
        let free: Vec<(usize, usize)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| !grid.is_occupied(x as i64, y as i64))
            .collect();
        if free.len() < 2 {
            continue;
        }
        // The oracle: components of the free cells.
        let mut label = vec![usize::MAX; w * h];
        for &(x0, y0) in &free {
            if label[y0 * w + x0] != usize::MAX {
                continue;
            }
            let id = y0 * w + x0;
            let mut stack = vec![(x0 as i64, y0 as i64)];
            label[y0 * w + x0] = id;
            while let Some((x, y)) = stack.pop() {
                for (dx, dy) in [
                    (1, 0),
                    (-1, 0),
                    (0, 1),
                    (0, -1),
                    (1, 1),
                    (1, -1),
                    (-1, 1),
                    (-1, -1),
                ] {
                    let (nx, ny) = (x + dx, y + dy);
                    let free_at = |a: i64, b: i64| !grid.is_occupied(a, b);
                    if !(free_at(nx, ny) && free_at(x + dx, y) && free_at(x, y + dy)) {
                        continue;
                    }
                    let n = ny as usize * w + nx as usize;
                    if label[n] == usize::MAX {
                        label[n] = id;
                        stack.push((nx, ny));
                    }
                }
            }
        }
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        for _ in 0..6 {
            let (a, b) = (free[rng.below(free.len())], free[rng.below(free.len())]);
            let connected = label[a.1 * w + a.0] == label[b.1 * w + b.0];
            let (s, g) = (grid.cell_center(a.0, a.1), grid.cell_center(b.0, b.1));
            for children in [Children::Auto, Children::Subgoal, Children::Jps] {
                let opts = SearchOptions {
                    children,
                    ..SearchOptions::default()
                };
                match search(&mut ws, &map, s, g, &opts) {
                    Ok(stats) => {
                        assert!(connected, "{round} {children:?}: a path across components");
                        assert!(!stats.fallback, "{round} {children:?}");
                        assert!(path_is_oracle_free(&grid, ws.path(), 0.0));
                    }
                    Err(PlanError::NoPath { stats, .. }) => {
                        assert!(!connected, "{round} {children:?}: {a:?} -> {b:?} missed");
                        assert!(!stats.fallback, "{round} {children:?}: the lattice ran");
                    }
                    Err(e) => panic!("{round} {children:?}: {e}"),
                }
            }
            if connected {
                joined += 1;
            } else {
                apart += 1;
            }
        }
    }
    assert!(apart > 30 && joined > 30, "{apart} apart, {joined} joined");
}
