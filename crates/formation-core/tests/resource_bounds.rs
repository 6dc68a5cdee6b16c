//! Resource bounds: the largest map accepted, workspace memory per cell, the expansion budget.
use formation_core::grid::MAX_CELLS;
use formation_core::prelude::*;
use formation_core::search::WORKSPACE_BYTES_PER_CELL;
use nalgebra::Point2;

/// A 4096 x 4096 map (16.7 M cells) builds, gets a workspace and plans across its diagonal.
#[test]
fn a_4096_square_map_plans() {
    let n = 4096;
    let mut cells = vec![false; n * n];
    // A wall across the middle with a gap near the top, so the search has to work.
    for iy in 0..n - 200 {
        cells[iy * n + n / 2] = true;
    }
    let grid = OccupancyGrid::new(n, n, 0.05, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(n, n).unwrap();
    let opts = SearchOptions {
        k: 16,
        children: Children::Compass,
        ..SearchOptions::default()
    };
    let stats = search(
        &mut ws,
        &map,
        Point2::new(1.0, 1.0),
        Point2::new(203.0, 1.0),
        &opts,
    )
    .unwrap();
    ws.reduce_path(&map, 0.0).unwrap();
    assert!(stats.length_m > 2.0 * 190.0, "{}", stats.length_m);
    assert!(ws.path().iter().any(|p| p.y > 0.05 * (n - 200) as f64));
}

/// Past the limit, a typed error (no allocation is attempted).
#[test]
fn oversized_maps_are_typed_errors() {
    assert_eq!(MAX_CELLS, 8192 * 8192);
    let e = OccupancyGrid::new(8193, 8192, 1.0, Point2::origin(), &[]).unwrap_err();
    assert!(matches!(e, PlanError::MapTooLarge { .. }), "{e}");
    let e = SearchWorkspace::new(8193, 8192).unwrap_err();
    assert!(matches!(e, PlanError::MapTooLarge { .. }), "{e}");
    let e = formation_core::io::movingai::parse_map(
        "type octile\nheight 100000\nwidth 100000\nmap\n",
        "big.map",
    )
    .unwrap_err();
    assert!(e.to_string().contains("exceeds"), "{e}");
}

/// The documented memory per cell is what the workspace holds.
#[test]
fn workspace_memory_per_cell_is_documented() {
    // g (f64), parent, stamp, block stamp, heap position (u32), heap slot (24 B), path point (16 B).
    assert_eq!(WORKSPACE_BYTES_PER_CELL, 8 + 4 + 4 + 4 + 4 + 24 + 16);
}

/// The default expansion budget stops a search that would run long, with a typed error.
#[test]
fn expansion_budget_is_enforced() {
    let grid = OccupancyGrid::new(300, 300, 1.0, Point2::origin(), &vec![false; 90_000]).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(300, 300).unwrap();
    assert_eq!(SearchOptions::default().max_expansions, 10_000_000);
    let opts = SearchOptions {
        max_expansions: 100,
        ..SearchOptions::exact_8_connected()
    };
    let e = search(
        &mut ws,
        &map,
        Point2::new(0.5, 0.5),
        Point2::new(299.5, 299.5),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::ExpansionBudget {
                max_expansions: 100,
                ..
            }
        ),
        "{e}"
    );
}
