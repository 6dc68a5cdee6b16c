//! A crowded start on a map no test had seen (issue 9): the room of the session-9 failure on the
//! 8room_000 map that `examples/gen_maps --seed 2` makes (start 395.5, 356.5 there, heading
//! -2.1187 rad, along the straight line to a goal 420 m away). A 4-robot diamond (radius 0.25 m,
//! spacing 1 m) starts in a 15 x 7 m room 2.5 m from its back wall, facing a door one cell wide
//! about 5 m ahead at an angle; behind the start there is no room for the column the side robots
//! must form before that door. The map is built here: a 38 x 42 cut of that map around the start
//! (cells x 372-409, y 322-363 there, walls all round), so the test needs neither `../shared`
//! nor the extra maps; the goal is two rooms on, down the route.
//!
//! Along the given heading no plan fits (the side robots hold the column from the start, and
//! the rear ones are pushed through the back wall: "robot R3 cannot pass ... s = -4.5 m" with
//! the ring search); the route plans behind a turn on the spot (planner.rs, the last resorts:
//! with re-spacing's fine samples, else the turn about the formation's centre), and the test
//! asserts that the plan begins with such a turn. Each plan is held to the rapier replay (no
//! contact, no limit violation) and to the independent checks of tests/common: swept-disc
//! clearance against the cells, separation at every sample, speed, turn rate and acceleration
//! by finite differences, and the route check's duration bound (1.5 x the longest robot path /
//! v_max + 10 s).
mod common;
use formation_core::grid::OccupancyGrid;

/// The map, text rows from the top (Moving AI: `@` occupied, `.` free), 1 m cells; the start
/// room is cells x 21-35, y 30-36 (world metres from the lower-left corner), its doors at
/// (21, 29) and (34-35, 29) down, (20, 31-32) to the left.
const ROWS: [&str; 42] = [
    "@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@",
    "@...@.......@.......@.......@........@",
    "@...@.......@.......@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@.@@@@..@@@@@@@@@@@@@@@@@@@@@@@@@@..@@",
    "@...@.......@.......@...............@@",
    "@...@.......@.......@...............@@",
    "@...........@.......@...............@@",
    "@...................@...............@@",
    "@...................................@@",
    "@...@...............................@@",
    "@...@.......@.......@...............@@",
    "@.@@@@@@.@@@@@.@@@@@@.@@@@@@@@@@@@..@@",
    "@...@.......@.......@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@...@...............@.......@.......@@",
    "@...@...............@.......@.......@@",
    "@...@...............@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@@@@@...@@@@@@@@@@@@@@@@@@.@@@@...@@@@",
    "@...........@.......@...............@@",
    "@...........@.......@................@",
    "@...........@.......................@@",
    "@...@.......@.......@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@...@...............@.......@.......@@",
    "@...@...............@.......@.......@@",
    "@...@@@@@...@@@@@@.@@..@@@@@@.......@@",
    "@...@.......@.......@.......@........@",
    "@...@.......@.......@.......@........@",
    "@...@...............@.......@........@",
    "@...@...............@.......@........@",
    "@...@.......@...............@........@",
    "@...@.......@.......@.......@........@",
    "@...@.......@.......@.......@........@",
    "@@@@@@@@@@@@@@@@@@@.@@@@@..@@@@@@...@@",
    "@...@.......@.......@.......@.......@@",
    "@...@.......@.......@.......@.......@@",
    "@...........@...............@.......@@",
    "@...........@.......................@@",
    "@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@@",
];

fn grid() -> OccupancyGrid {
    common::plan_checks::grid_from_rows(&ROWS)
}

/// The session-9 start (395.5, 356.5 on the full map), heading along its route.
const START: (f64, f64, f64) = (23.5, 34.5, -2.1187);

/// Out of the crowded room and two rooms on, down the session-9 route: a plan exists, passes
/// every check, and every robot starts in the start room (the column forms there, nobody is
/// placed behind the back wall).
#[test]
fn a_diamond_leaves_the_crowded_room_of_an_unseen_map() {
    let grid = grid();
    let plan = common::plan_checks::plan_diamond_and_check(&grid, START, (9.5, 9.5));
    assert!(plan.start_turn_s > 0.0, "no turn on the spot first");
    common::plan_checks::assert_starts_in_room(&plan, START, 21.0..36.0, 30.0..37.0);
}

/// The session-9 route itself, on the 8room_000 map of `examples/gen_maps --seed 2` (not in the
/// repository, so ignored by default): run with `FORMATION_EXTRA_MAPS2=DIR cargo test --release
/// --test unseen_room_start -- --ignored`.
#[test]
#[ignore = "needs FORMATION_EXTRA_MAPS2 (the maps of examples/gen_maps --seed 2)"]
fn the_session_9_route_plans_where_the_map_exists() {
    let dir = std::env::var("FORMATION_EXTRA_MAPS2")
        .expect("set FORMATION_EXTRA_MAPS2 to the output folder of examples/gen_maps --seed 2");
    let path = std::path::Path::new(&dir).join("maps/room/8room_000.map");
    let grid = formation_core::io::load_map(path.as_path()).unwrap();
    common::plan_checks::plan_diamond_and_check(&grid, (395.5, 356.5, -2.1187), (179.5, 2.5));
}
