//! One test per error: every bad input gets its typed error, never a panic.
use formation_core::prelude::*;
use formation_core::search::MAX_STEP;
use nalgebra::Point2;

fn open_map(w: usize, h: usize) -> (OccupancyGrid, ObstacleMap, SearchWorkspace) {
    let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &vec![false; w * h]).unwrap();
    let map = ObstacleMap::new(&grid);
    (grid, map, SearchWorkspace::new(w, h).unwrap())
}

fn query(opts: &SearchOptions, start: Point2<f64>, goal: Point2<f64>) -> PlanError {
    let (_, map, mut ws) = open_map(10, 10);
    search(&mut ws, &map, start, goal, opts).unwrap_err()
}

const S: Point2<f64> = Point2::new(1.5, 1.5);
const G: Point2<f64> = Point2::new(8.5, 8.5);

#[test]
fn empty_grid() {
    let e = OccupancyGrid::new(0, 5, 1.0, Point2::origin(), &[]).unwrap_err();
    assert_eq!(
        e,
        PlanError::EmptyGrid {
            width: 0,
            height: 5
        }
    );
    assert!(matches!(
        SearchWorkspace::new(3, 0),
        Err(PlanError::EmptyGrid { .. })
    ));
}

#[test]
fn slice_length_mismatch() {
    let e = OccupancyGrid::new(3, 2, 1.0, Point2::origin(), &[false; 5]).unwrap_err();
    assert_eq!(
        e,
        PlanError::CellCountMismatch {
            width: 3,
            height: 2,
            len: 5,
            expected: 6
        }
    );
    assert_eq!(
        e.to_string(),
        "cell slice has 5 values but width 3 x height 2 needs 6"
    );
}

#[test]
fn oversized_map() {
    let e = OccupancyGrid::new(1 << 14, 1 << 13, 1.0, Point2::origin(), &[]).unwrap_err();
    assert!(matches!(e, PlanError::MapTooLarge { .. }), "{e}");
    assert!(matches!(
        SearchWorkspace::new(usize::MAX, 2),
        Err(PlanError::MapTooLarge { .. })
    ));
}

#[test]
fn bad_resolution_and_origin() {
    for res in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = OccupancyGrid::new(1, 1, res, Point2::origin(), &[false]).unwrap_err();
        assert!(
            matches!(
                e,
                PlanError::InvalidParameter {
                    name: "resolution_m",
                    ..
                }
            ),
            "{e}"
        );
    }
    let e = OccupancyGrid::new(1, 1, 1.0, Point2::new(f64::NAN, 0.0), &[false]).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::InvalidParameter {
                name: "origin.x_m",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn zero_and_oversized_step() {
    assert_eq!(
        query(
            &SearchOptions {
                k: 0,
                ..Default::default()
            },
            S,
            G
        ),
        PlanError::ZeroStep
    );
    let e = query(
        &SearchOptions {
            k: MAX_STEP + 1,
            ..Default::default()
        },
        S,
        G,
    );
    assert_eq!(
        e,
        PlanError::StepTooLarge {
            k: MAX_STEP + 1,
            max: MAX_STEP
        }
    );
}

#[test]
fn bad_numeric_options() {
    let cases: [(SearchOptions, &str); 6] = [
        (
            SearchOptions {
                clearance_m: -0.1,
                ..Default::default()
            },
            "clearance_m",
        ),
        (
            SearchOptions {
                clearance_m: f64::NAN,
                ..Default::default()
            },
            "clearance_m",
        ),
        (
            SearchOptions {
                heuristic_weight: -1.0,
                ..Default::default()
            },
            "heuristic_weight",
        ),
        (
            SearchOptions {
                heuristic_weight: f64::INFINITY,
                ..Default::default()
            },
            "heuristic_weight",
        ),
        (
            SearchOptions {
                heuristic: Heuristic::Case1 {
                    turning_radius_m: 0.0,
                },
                ..Default::default()
            },
            "turning_radius_m",
        ),
        (
            SearchOptions {
                start_heading_rad: Some(f64::NAN),
                ..Default::default()
            },
            "start_heading_rad",
        ),
    ];
    for (opts, field) in cases {
        match query(&opts, S, G) {
            PlanError::InvalidParameter { name, .. } => assert_eq!(name, field),
            e => panic!("{field}: {e}"),
        }
    }
}

#[test]
fn endpoint_outside_map() {
    let e = query(&SearchOptions::default(), Point2::new(-0.5, 1.0), G);
    assert_eq!(
        e,
        PlanError::OutsideMap {
            which: Endpoint::Start,
            x_m: -0.5,
            y_m: 1.0
        }
    );
    let e = query(&SearchOptions::default(), S, Point2::new(3.0, 10.5));
    assert_eq!(e.to_string(), "goal (3, 10.5) m lies outside the map");
}

#[test]
fn endpoint_not_finite() {
    let e = query(&SearchOptions::default(), Point2::new(f64::NAN, 1.0), G);
    assert!(
        matches!(
            e,
            PlanError::NonFinitePoint {
                which: Endpoint::Start,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn endpoint_occupied_or_too_close() {
    let mut cells = vec![false; 100];
    cells[5 * 10 + 5] = true;
    let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(10, 10).unwrap();
    let opts = SearchOptions {
        clearance_m: 0.6,
        ..Default::default()
    };
    let e = search(&mut ws, &map, S, Point2::new(5.5, 5.5), &opts).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::EndpointBlocked {
                which: Endpoint::Goal,
                ..
            }
        ),
        "{e}"
    );
    // Free cell, but 0.5 m from the occupied one: closer than the clearance.
    let e = search(&mut ws, &map, Point2::new(4.5, 5.5), G, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::EndpointBlocked {
                which: Endpoint::Start,
                ..
            }
        ),
        "{e}"
    );
    // Near the map border too: outside counts as occupied.
    let e = search(&mut ws, &map, Point2::new(0.3, 5.5), G, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::EndpointBlocked {
                which: Endpoint::Start,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn no_path_reports_every_k_tried() {
    // A full wall at x = 5.
    let mut cells = vec![false; 100];
    for iy in 0..10 {
        cells[iy * 10 + 5] = true;
    }
    let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(10, 10).unwrap();
    let e = search(
        &mut ws,
        &map,
        S,
        G,
        &SearchOptions {
            k: 4,
            children: Children::Ring,
            ..Default::default()
        },
    )
    .unwrap_err();
    let PlanError::NoPath { stats, .. } = &e else {
        panic!("{e}")
    };
    let ks: Vec<u32> = stats.attempts().iter().map(|a| a.k).collect();
    assert_eq!(ks, vec![4, 2, 1]);
    assert!(stats.attempts().iter().all(|a| a.expansions > 0));
    // It names the two points and the clearance, then what each attempt tried.
    assert!(
        e.to_string().starts_with(
            "no path from (1.5, 1.5) m to (8.5, 8.5) m with clearance 0 m: tried k = 4 ("
        ),
        "{e}"
    );
    // Without k reduction only one attempt is made.
    let e = search(
        &mut ws,
        &map,
        S,
        G,
        &SearchOptions {
            reduce_k: false,
            children: Children::Ring,
            ..Default::default()
        },
    )
    .unwrap_err();
    let PlanError::NoPath { stats, .. } = e else {
        panic!()
    };
    assert_eq!(stats.attempts().len(), 1);
}

#[test]
fn expansion_budget() {
    let opts = SearchOptions {
        max_expansions: 3,
        ..SearchOptions::exact_8_connected()
    };
    let e = query(&opts, S, G);
    let PlanError::ExpansionBudget {
        max_expansions: 3,
        stats,
    } = e
    else {
        panic!("{e}")
    };
    assert_eq!(stats.expansions, 4);
}

#[test]
fn workspace_of_another_size() {
    let (_, map, _) = open_map(10, 10);
    let mut ws = SearchWorkspace::new(10, 11).unwrap();
    let e = search(&mut ws, &map, S, G, &SearchOptions::default()).unwrap_err();
    assert!(
        matches!(e, PlanError::WorkspaceMismatch { ws_height: 11, .. }),
        "{e}"
    );
}

#[test]
fn reduce_rejects_bad_clearance() {
    let (_, map, _) = open_map(4, 4);
    let mut path = vec![
        Point2::new(0.5, 0.5),
        Point2::new(1.5, 1.5),
        Point2::new(2.5, 2.5),
    ];
    let e = formation_core::reduce::reduce_waypoints(&map, -1.0, &mut path).unwrap_err();
    assert!(matches!(
        e,
        PlanError::InvalidParameter {
            name: "clearance_m",
            ..
        }
    ));
}

#[test]
fn segment_queries_never_panic_on_garbage() {
    let (_, map, _) = open_map(4, 4);
    for v in [f64::NAN, f64::INFINITY, -1e300, 1e300] {
        assert!(!map.segment_is_free(Point2::new(v, 0.5), Point2::new(0.5, 0.5), 0.0));
        // With a clearance the far end goes through the exact stretches' strip walk.
        assert!(!map.segment_is_free(Point2::new(v, 0.5), Point2::new(0.5, 0.5), 0.25));
        assert!(!map.segment_is_free(Point2::new(0.5, v), Point2::new(0.5, 0.5), 0.25));
        assert!(!map.segment_is_free(Point2::new(0.5, 0.5), Point2::new(1.5, 0.5), v));
    }
}
