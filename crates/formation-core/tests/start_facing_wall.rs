//! A formation parked facing a wall with its goal behind it (issue 9): the planner turns it on
//! the spot first (formation/turn.rs, planner.rs) instead of failing. The map is built here: a
//! 20 x 20 m room of 1 m cells with a border and a wall at x = 7 for y in 4..=15 (the cells
//! `x` in 7..8), the starts just left of the wall facing it (heading about 0), the goal at
//! (2.5, 10.5) facing away from it.
//!
//! Before the turn about the formation's centre (planner.rs) the diamond's starts here failed:
//! about the reference point (the diamond's front robot) the rear robot's circle reaches 2 m past
//! the start, into the wall, and along the given heading the reference had to turn round ahead
//! of the start through its followers ("robots R1 and R2 would come too close ..."). A 4 m
//! corridor facing its dead end is tested too. Each plan is held to the rapier replay (no
//! contact, no limit violation) and to this file's own checks: clearance of every step's swept
//! disc against the cells (parry2d-f64, tests/common), separation of every pair at every
//! sample, speed, turn rate and acceleration by finite differences, and the first sample of
//! the reference robot at the given start pose.
mod common;
use formation_core::formation::{plan_formation, Formation, Shape};
use formation_core::grid::OccupancyGrid;
use formation_core::obstacles::ObstacleMap;
use formation_core::replay::replay_plan;
use formation_core::scenarios::{paper_limits, paper_scenario, PaperScenario};
use formation_core::smooth::Pose;
use nalgebra::Point2;
use std::f64::consts::PI;

/// A `w` x `h` map of 1 m cells with a border and the cells `blocked(ix, iy)` occupied.
fn grid_with(w: usize, h: usize, blocked: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
    let mut cells = vec![false; w * h];
    for iy in 0..h {
        for ix in 0..w {
            cells[iy * w + ix] =
                ix == 0 || iy == 0 || ix + 1 == w || iy + 1 == h || blocked(ix, iy);
        }
    }
    OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap()
}

/// The wall map (module docs).
fn wall() -> OccupancyGrid {
    grid_with(20, 20, |ix, iy| ix == 7 && (4..=15).contains(&iy))
}

/// A 30 x 6 m map: a corridor 4 m wide (y in 1..5) between its dead ends at x = 1 and 29.
fn dead_end() -> OccupancyGrid {
    grid_with(30, 6, |_, _| false)
}

fn diamond() -> Formation {
    Formation::preset(Shape::Diamond, 4, 1.0, 0.25, paper_limits()).unwrap()
}

/// The corridor example's default formation: a 3-robot wedge, spacing 0.6 m, radius 0.15 m.
fn wedge() -> Formation {
    Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).unwrap()
}

/// Plans `f` from `start` to `goal` on `grid` and holds the plan to the replay and the checks;
/// the plan's start turn in seconds.
fn plan_and_check(grid: &OccupancyGrid, f: &Formation, start: Pose, goal: Pose) -> f64 {
    let map = ObstacleMap::new(grid);
    let opts = paper_scenario(PaperScenario::A).options;
    let what = format!("{} from {start:?} to {goal:?}", f.shape_name());
    let plan =
        plan_formation(&map, f, start, goal, &opts).unwrap_or_else(|e| panic!("{what}: {e}"));
    let report = replay_plan(grid, f, &plan);
    assert!(
        report.contacts.is_empty() && report.limit_violations == 0,
        "{what}: contacts {} (first {:?}), limit violations {}",
        report.contacts.len(),
        report.contacts.first(),
        report.limit_violations
    );
    common::plan_checks::check_formation_plan(grid, f, &plan, false)
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    // The reference robot starts at the given pose, whatever the turn.
    let (i, _) = f
        .robots()
        .iter()
        .enumerate()
        .find(|(_, r)| r.p_m == 0.0 && r.q_m == 0.0)
        .expect("a reference robot");
    let first = plan.samples[i][0].state;
    assert!(
        (first.position - start.position).norm() < 1e-9
            && common::plan_checks::wrap(first.heading_rad - start.heading_rad).abs() < 1e-9,
        "{what}: the reference robot starts at {} heading {}",
        first.position,
        first.heading_rad
    );
    plan.start_turn_s
}

/// The diamond facing the wall, its goal behind it: every start plans, the ones closest to the
/// wall (whose rear robot would swing into it about the front robot) with a turn on the spot.
#[test]
fn a_diamond_facing_a_wall_turns_and_plans() {
    let grid = wall();
    let f = diamond();
    let goal = Pose::new(2.5, 10.5, PI);
    let mut turned = 0;
    for (x, y, heading) in [
        (5.4, 10.0, 0.0),
        (5.2, 10.0, 0.0),
        (5.5, 10.0, 0.0),
        (5.5, 8.5, -0.5),
        (5.5, 11.5, 0.0),
        (5.5, 11.5, 0.5),
        (5.0, 8.5, 0.5),
    ] {
        if plan_and_check(&grid, &f, Pose::new(x, y, heading), goal) > 0.0 {
            turned += 1;
        }
    }
    assert!(turned >= 4, "{turned} starts turned on the spot");
}

/// The default wedge facing the wall, its goal behind it.
#[test]
fn a_wedge_facing_a_wall_plans() {
    let grid = wall();
    let f = wedge();
    let goal = Pose::new(2.5, 10.5, PI);
    for (x, y, heading) in [
        (6.0, 10.0, 0.0),
        (6.0, 8.5, 0.5),
        (5.5, 11.5, -0.5),
        (5.0, 10.0, 0.0),
    ] {
        plan_and_check(&grid, &f, Pose::new(x, y, heading), goal);
    }
}

/// The diamond in a 4 m corridor facing its dead end, its goal down the corridor behind it.
#[test]
fn a_diamond_facing_a_dead_end_turns_and_plans() {
    let grid = dead_end();
    let f = diamond();
    let goal = Pose::new(25.0, 3.0, 0.0);
    for (x, y) in [(2.5, 3.5), (3.0, 3.0), (3.0, 2.5), (4.0, 3.0), (5.0, 3.0)] {
        plan_and_check(&grid, &f, Pose::new(x, y, PI), goal);
    }
}
