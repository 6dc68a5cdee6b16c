//! Zero heap allocations per query once a workspace exists: a counting global allocator watches
//! many loose A* + Algorithm 1 queries on several maps, with and without clearance (a `NoPath`
//! error boxes its statistics: one allocation, and only then).
mod common;
use common::*;
use formation_core::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation_core::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so the test harness's own threads do not count.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn queries_allocate_nothing() {
    // The counter sees allocations (so this test can fail).
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 10]);
    assert_eq!(allocations() - before, 1);
    drop(v);
    let mut cases = Vec::new();
    for rel in [
        "dao/den312d.map.scen",
        "street/Berlin_0_256.map.scen",
        "room/32room_000.map.scen",
    ] {
        let scen = shared_data().join("movingai/scen").join(rel);
        let problems = load_scenario(&scen).unwrap();
        let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
        let queries: Vec<_> = problems
            .iter()
            .step_by(15)
            .map(|p| (p.start_point(), p.goal_point()))
            .collect();
        cases.push((grid, queries));
    }
    let mut rng = Rng(5);
    cases.push((random_grid(&mut rng, 60, 40, 0.2, 0.1), Vec::new()));
    // A room of rectangles, where the default reads its paths from the subgoal graph's
    // any-angle layer (checked below).
    let rooms = rectangles(&mut rng, 64, 64, 8);
    let layer_queries: Vec<_> = (0..200)
        .map(|_| (free_point(&mut rng, &rooms), free_point(&mut rng, &rooms)))
        .collect();
    cases.push((rooms, layer_queries));
    // A sparse open map of a few blocks, where the graph has its sight fans, the lower bound
    // and the corner points' fans (with no clearance: checked below).
    let open = blocks(&mut rng, 250, 240, 4);
    let open_queries: Vec<_> = (0..200)
        .map(|_| (free_point(&mut rng, &open), free_point(&mut rng, &open)))
        .collect();
    cases.push((open, open_queries));
    let option_sets = [
        SearchOptions::default(),
        SearchOptions {
            children: Children::Compass,
            k: 8,
            ..SearchOptions::default()
        },
        SearchOptions::exact_8_connected(),
        SearchOptions {
            children: Children::Subgoal,
            ..SearchOptions::default()
        },
    ];
    let mut total_queries = 0;
    for (grid, queries) in &cases {
        let map = ObstacleMap::new(grid);
        let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
        // Random endpoints on the random map, generated before counting starts.
        let queries: Vec<_> = if queries.is_empty() {
            (0..200)
                .map(|_| {
                    let p = |rng: &mut Rng| {
                        grid.origin()
                            + nalgebra::Vector2::new(rng.range(0.0, 6.0), rng.range(0.0, 4.0))
                    };
                    (p(&mut rng), p(&mut rng))
                })
                .collect()
        } else {
            queries.clone()
        };
        let clearances = [0.3, 0.0].map(|c| grid.resolution_m() * c);
        for (opts, clearance_m) in option_sets.iter().flat_map(|o| clearances.map(|c| (o, c))) {
            let opts = SearchOptions {
                clearance_m,
                ..*opts
            };
            // Once prepared (index, state) and warmed (the open list and the path buffer grow to
            // the largest query once), queries allocate nothing.
            ws.prepare(&map, &opts).unwrap();
            if opts.children == Children::Auto && grid.width() == 64 {
                let graph = ws.subgoal_graph().expect("the subgoal graph on the rooms");
                assert!(graph.has_corner_layer(), "the rooms' layer should fit");
            }
            if opts.children == Children::Subgoal && grid.width() == 250 {
                let graph = ws
                    .subgoal_graph()
                    .expect("the subgoal graph on the open map");
                assert!(graph.has_sight_fans(), "the open map's fans");
                assert_eq!(graph.has_optimum_bound(), clearance_m == 0.0);
            }
            for &(s, g) in &queries {
                if search(&mut ws, &map, s, g, &opts).is_ok() {
                    ws.reduce_path(&map, opts.clearance_m).unwrap();
                }
            }
            let (mut solved, mut no_path) = (0, 0);
            for &(s, g) in &queries {
                let before = allocations();
                let outcome = search(&mut ws, &map, s, g, &opts);
                if outcome.is_ok() {
                    ws.reduce_path(&map, opts.clearance_m).unwrap();
                    solved += 1;
                }
                let during = allocations() - before;
                // Errors (blocked endpoints on the random map) allocate nothing either, but for
                // the one box of statistics a `NoPath` error carries (it keeps `PlanError`
                // small).
                let boxed = matches!(outcome, Err(PlanError::NoPath { .. }));
                no_path += usize::from(boxed);
                assert_eq!(during, u64::from(boxed), "{s} -> {g}: {outcome:?}");
            }
            assert!(solved > 0);
            // (The random map at no clearance has goals out of reach.)
            assert!(no_path < queries.len() / 4, "{no_path} unreachable");
            total_queries += queries.len();
        }
    }
    assert!(total_queries > 1000, "{total_queries}");
}

/// The whole plan (search, Algorithm 1, Algorithm 2, speed law) allocates nothing either.
#[test]
fn plans_allocate_nothing() {
    use formation_core::smooth::Pose;
    let scen = shared_data().join("movingai/scen/street/Berlin_0_256.map.scen");
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = PlanWorkspace::new(grid.width(), grid.height()).unwrap();
    let mut opts = PlanOptions::default();
    opts.smooth.clearance_m = 0.3;
    opts.smooth.min_turning_radius_m = 0.2;
    let poses: Vec<(Pose, Pose)> = problems
        .iter()
        .step_by(9)
        .map(|p| {
            let (s, g) = (p.start_point(), p.goal_point());
            let h = (g.y - s.y).atan2(g.x - s.x);
            (
                Pose {
                    position: s,
                    heading_rad: h,
                },
                Pose {
                    position: g,
                    heading_rad: -h,
                },
            )
        })
        .collect();
    // The first plan prepares the search index of this map and clearance and warms the buffers.
    for (s, g) in &poses {
        let _ = plan_reference(&mut ws, &map, *s, *g, &opts);
    }
    let before = allocations();
    let mut planned = 0;
    for (s, g) in &poses {
        if plan_reference(&mut ws, &map, *s, *g, &opts).is_ok() {
            planned += 1;
        }
    }
    let during = allocations() - before;
    assert_eq!(during, 0, "{during} allocations over {} plans", poses.len());
    assert!(planned > poses.len() / 2, "{planned} of {}", poses.len());
}
