//! Memory of the prepared searches, measured: a counting allocator records the bytes actually
//! allocated (net of frees) while a workspace is built, prepared and used for queries on
//! 512 x 512 Moving AI maps, for the default ([`Children::Auto`]: the subgoal graph, or the jump
//! search on dense graphs), the subgoal graph and the jump search. The bound is 16 bytes
//! per cell for all search state (index, graph, workspace).
mod common;
use common::shared_data;
use formation_core::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation_core::prelude::*;
use formation_core::search::{AUTO_MAX_DEGREE, WORKSPACE_BYTES_PER_CELL};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Net live bytes allocated by this thread.
    static LIVE: Cell<i64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.with(|c| c.set(c.get() + layout.size() as i64));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.with(|c| c.set(c.get() - layout.size() as i64));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.with(|c| c.set(c.get() + new_size as i64 - layout.size() as i64));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live() -> i64 {
    LIVE.with(Cell::get)
}

#[test]
fn default_search_state_fits_16_bytes_per_cell() {
    // The counter sees allocations (so this test can fail).
    let before = live();
    let v = std::hint::black_box(vec![0u8; 1000]);
    assert_eq!(live() - before, 1000);
    drop(v);
    for rel in [
        "street/Berlin_0_512.map.scen",
        "random/random512-10-0.map.scen",
        "maze/maze512-1-0.map.scen",
        // Small maps, where the fixed part weighs most: den312d reads its paths from the
        // distance table, arena from the any-angle layer (checked below).
        "dao/den312d.map.scen",
        "dao/arena.map.scen",
    ] {
        let scen = shared_data().join("movingai/scen").join(rel);
        let problems = load_scenario(&scen).unwrap();
        let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
        let map = ObstacleMap::new(&grid);
        let cells = (grid.width() * grid.height()) as f64;
        let queries: Vec<_> = problems
            .iter()
            .rev()
            .step_by(40)
            .map(|p| (p.start_point(), p.goal_point()))
            .collect();
        for children in [Children::Auto, Children::Subgoal, Children::Jps] {
            let before = live();
            let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
            let opts = SearchOptions {
                children,
                ..SearchOptions::default()
            };
            let prep = ws
                .prepare(&map, &opts)
                .unwrap()
                .expect("a fresh workspace prepares");
            assert!(prep.bytes > 0 && prep.prepare_ms >= 0.0);
            for &(s, g) in &queries {
                let stats = search(&mut ws, &map, s, g, &opts).unwrap();
                assert!(
                    !stats.fallback && !stats.subgoal_fallback,
                    "{rel} {children:?}"
                );
                ws.reduce_path(&map, 0.0).unwrap();
            }
            if rel.contains("arena") && children != Children::Jps {
                let graph = ws.subgoal_graph().expect("the subgoal graph on arena");
                assert!(
                    graph.has_corner_layer(),
                    "{children:?}: arena's layer should fit"
                );
            }
            let held = live() - before;
            let per_cell = held as f64 / cells;
            // Above 16 only for the subgoal graph forced onto a dense map (what `Auto` avoids).
            let dense = ws
                .subgoal_graph()
                .is_some_and(|g| g.average_degree() > AUTO_MAX_DEGREE);
            if !(children == Children::Subgoal && dense) {
                assert!(
                    per_cell <= 16.0,
                    "{rel} {children:?}: {per_cell} bytes per cell"
                );
            }
            // The workspace's own account agrees with what was allocated.
            assert_eq!(ws.bytes() as i64, held, "{rel} {children:?}");
            drop(ws);
            assert_eq!(live(), before, "{rel}: the workspace frees what it took");
            // Printed last: the first write to stderr allocates a buffer of its own.
            eprintln!(
                "{rel} {children:?}: {held} bytes held, {per_cell:.2} per cell ({} queries)",
                queries.len()
            );
        }
    }
}

/// The lattice policies keep their 64 bytes per cell, allocated only once one is used.
#[test]
fn lattice_buffers_are_allocated_on_first_use_only() {
    let scen = shared_data().join("movingai/scen/street/Berlin_0_256.map.scen");
    let problems = load_scenario(&scen).unwrap();
    let grid = load_map(find_scenario_map(&scen, &problems[0].map).unwrap()).unwrap();
    let map = ObstacleMap::new(&grid);
    let cells = (grid.width() * grid.height()) as f64;
    let before = live();
    let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
    assert!(
        ((live() - before) as f64) < cells / 8.0,
        "an empty workspace is small"
    );
    let (s, g) = (problems[100].start_point(), problems[100].goal_point());
    search(&mut ws, &map, s, g, &SearchOptions::default()).unwrap();
    assert!(((live() - before) as f64) < 16.0 * cells);
    let ring = SearchOptions {
        children: Children::Ring,
        ..SearchOptions::default()
    };
    search(&mut ws, &map, s, g, &ring).unwrap();
    let per_cell = (live() - before) as f64 / cells;
    assert!(
        per_cell >= WORKSPACE_BYTES_PER_CELL as f64,
        "ring buffers: {per_cell} per cell"
    );
}
