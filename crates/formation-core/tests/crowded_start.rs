//! A crowded start (issue 9): a 4-robot diamond (radius 0.25 m, spacing 1 m) starts in the middle
//! of a 7 x 7 m room whose way out, a door one cell wide, is 3-4 m ahead, and the route leaves
//! through it with a turn of about 0.2 m radius in the door. The side robots must be in column
//! before the door, the rear ones behind them, with 2.5 m of free track behind the start. The
//! map is built here (a 36 x 40 cut of the 8room_000 map of `examples/gen_maps` around the
//! route of issue 9, walls all round), so the test needs neither `../shared` nor the extra maps.
//!
//! Before the fine-sample re-spacing (formation/spacing.rs, planner.rs) every route here failed:
//! re-spacing's allowance between samples takes the route's sharpest turn (the door's), so every
//! robot of the column dropped back 0.2 m further than its neighbour needs, and the rear ones
//! were pushed behind the start into the wall ("robot R3 cannot pass the constriction ... s =
//! -4.375 m", "does not fit at its start even as a column: robot R4 ..."). Each plan is held to
//! the rapier replay (no contact, no limit violation) and to this file's own checks: clearance
//! of every step's swept disc against the cells (parry2d-f64, tests/common), separation of every
//! pair at every sample, speed, turn rate and acceleration by finite differences, and the
//! duration bound of the route check (1.5 x the longest robot path / v_max + 10 s).
mod common;
use formation_core::formation::plan_formation;
use formation_core::grid::OccupancyGrid;
use formation_core::obstacles::ObstacleMap;
use formation_core::replay::replay_plan;
use formation_core::scenarios::{paper_scenario, PaperScenario};
use formation_core::smooth::Pose;
use nalgebra::Point2;

/// The map, text rows from the top (Moving AI: `@` occupied, `.` free), 1 m cells; the start room
/// is cells x 17-23, y 16-22 (world metres from the lower-left corner), its doors at (16, 20)
/// to the left, (17, 23) up and (20, 15) down.
const ROWS: [&str; 40] = [
    "@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@",
    "@.......@.......@.......@..........@",
    "@.......@.......@.......@..........@",
    "@.......@.......@.......@.......@..@",
    "@.......@.......@.......@.......@..@",
    "@.......@.......@.......@.......@..@",
    "@.......@.......@.......@.......@..@",
    "@.......@.......@.......@.......@..@",
    "@@.@@@@@@@@@@.@@@@@@@@.@@@@@@@.@@@@@",
    "@.......@.......@...............@..@",
    "@.......@.......@...............@..@",
    "@...............@...............@..@",
    "@...............@...............@..@",
    "@.......@.......@...............@..@",
    "@.......@.......@...............@..@",
    "@.......@.......@...............@..@",
    "@.......@@@@..@@@.@@@@@@@@@@@@..@@.@",
    "@.......@.......@.......@.......@..@",
    "@...............@.......@.......@..@",
    "@.......................@.......@..@",
    "@...............@...............@..@",
    "@.......@.......@.......@..........@",
    "@.......@.......@.......@.......@..@",
    "@.......@.......@.......@.......@..@",
    "@@...@@@@@@@@@@@@@@@.@@@@@@..@@@@..@",
    "@.......@..........................@",
    "@.......@..........................@",
    "@.......@..........................@",
    "@.......@...............@..........@",
    "@.......................@..........@",
    "@.......................@..........@",
    "@.......@...............@..........@",
    "@@.@@@@@@@@@@@@@@@@...@@@..@@@@@@..@",
    "@...............@.......@.......@..@",
    "@...............@.......@.......@..@",
    "@...............@.......@.......@..@",
    "@...............@...............@..@",
    "@...............@...............@..@",
    "@...............................@..@",
    "@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@",
];

fn grid() -> OccupancyGrid {
    let (w, h) = (ROWS[0].len(), ROWS.len());
    let mut cells = vec![false; w * h];
    for (r, row) in ROWS.iter().enumerate() {
        assert_eq!(row.len(), w);
        let iy = h - 1 - r;
        for (ix, c) in row.bytes().enumerate() {
            cells[iy * w + ix] = c == b'@';
        }
    }
    OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap()
}

/// The start of issue 9's route (8room_000, 243.5, 178.5 there), heading along it.
const START: (f64, f64, f64) = (19.5, 18.5, 2.0430);

/// Out through the left door and up to the far corner of the map (the direction of issue 9's
/// route): the side robots start in column, R3 behind R4; it used to be pushed 4.4 m behind the
/// start, through the wall.
#[test]
fn a_diamond_leaves_a_crowded_room_through_the_door_ahead() {
    let grid = grid();
    let plan = common::plan_checks::plan_diamond_and_check(&grid, START, (2.5, 37.5));
    // R1 starts at the start; every robot starts in the start room (the column forms there).
    let p0 = plan.samples[0][0].state.position;
    assert!((p0 - Point2::new(START.0, START.1)).norm() < 1e-9, "{p0}");
    for (i, s) in plan.samples.iter().enumerate() {
        let p = s[0].state.position;
        assert!(
            (17.0..24.0).contains(&p.x) && (16.0..23.0).contains(&p.y),
            "R{} starts at {p}",
            i + 1
        );
    }
}

/// Out through the left door into the next room: the formation did not fit at its start ("R4
/// ... touches an obstacle") for any goal there.
#[test]
fn a_diamond_leaves_a_crowded_room_into_the_next_one() {
    let grid = grid();
    for goal in [(2.5, 20.5), (6.5, 20.5), (10.5, 20.5)] {
        common::plan_checks::plan_diamond_and_check(&grid, START, goal);
    }
}

/// Issue 9's route itself, on the 8room_000 map of `examples/gen_maps` (not in the repository,
/// so ignored by default): run with `FORMATION_EXTRA_MAPS=DIR cargo test --release --test
/// crowded_start -- --ignored`.
#[test]
#[ignore = "needs FORMATION_EXTRA_MAPS (the maps of examples/gen_maps)"]
fn the_crowded_start_of_issue_9_plans_where_the_map_exists() {
    let dir = std::env::var("FORMATION_EXTRA_MAPS")
        .expect("set FORMATION_EXTRA_MAPS to the output folder of examples/gen_maps");
    let path = std::path::Path::new(&dir).join("maps/room/8room_000.map");
    let grid = formation_core::io::load_map(path.as_path()).unwrap();
    let f = common::plan_checks::diamond();
    let map = ObstacleMap::new(&grid);
    let opts = paper_scenario(PaperScenario::A).options;
    let (start, goal) = (
        Pose::new(243.5, 178.5, 2.0430),
        Pose::new(124.5, 411.5, 2.0430),
    );
    let plan = plan_formation(&map, &f, start, goal, &opts).unwrap_or_else(|e| panic!("{e}"));
    let report = replay_plan(&grid, &f, &plan);
    assert!(report.contacts.is_empty() && report.limit_violations == 0);
    common::plan_checks::check_formation_plan(&grid, &f, &plan, true).unwrap();
}
