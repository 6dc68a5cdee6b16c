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
use formation_core::grid::OccupancyGrid;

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
    common::plan_checks::grid_from_rows(&ROWS)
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
    common::plan_checks::assert_starts_in_room(&plan, START, 17.0..24.0, 16.0..23.0);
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
    common::plan_checks::plan_diamond_and_check(&grid, (243.5, 178.5, 2.0430), (124.5, 411.5));
}
