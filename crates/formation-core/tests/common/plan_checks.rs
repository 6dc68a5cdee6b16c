//! Independent checks of formation plans (the crowded-start, unseen-room and start-facing-a-wall
//! tests), and the diamond route the crowded-start tests plan and check.

use formation_core::formation::{plan_formation, Formation, FormationPlan, Shape};
use formation_core::grid::OccupancyGrid;
use formation_core::obstacles::ObstacleMap;
use formation_core::plan::RouteEnd;
use formation_core::replay::replay_plan;
use formation_core::scenarios::{paper_limits, paper_scenario, PaperScenario};
use formation_core::smooth::Pose;
use std::f64::consts::PI;

/// An angle wrapped to `[-pi, pi)`.
pub fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Checks of a formation plan that share no code with the planner; the first problem found.
/// Every robot's disc swept from each sample to the next clears every occupied cell (the parry
/// oracle above), no two robots' discs touch at a sample, speed, turn rate and acceleration by
/// finite differences stay within the limits (1e-6 relative slack), and, with `bounded`, the
/// duration is at most 1.5 x the longest robot path / v_max + 10 s (issue 9's rule).
pub fn check_formation_plan(
    grid: &OccupancyGrid,
    f: &Formation,
    plan: &FormationPlan,
    bounded: bool,
) -> Result<(), String> {
    let robots = f.robots();
    let n = plan.samples[0].len();
    let mut longest: f64 = 0.0;
    for (i, (r, s)) in robots.iter().zip(&plan.samples).enumerate() {
        if s.len() != n {
            return Err(format!("{} has {} samples, R1 {n}", r.name, s.len()));
        }
        let lim = &r.limits;
        let tol = |l: f64| l * (1.0 + 1e-6) + 1e-9;
        let mut last_v: Option<f64> = None;
        let mut length = 0.0;
        for (k, x) in s.iter().enumerate() {
            let a = x.state.position;
            for (j, o) in robots.iter().enumerate().skip(i + 1) {
                let b = plan.samples[j][k].state.position;
                if (a - b).norm() <= r.radius_m + o.radius_m {
                    return Err(format!(
                        "{} and {} touch at t = {:.3} s",
                        r.name, o.name, x.t_s
                    ));
                }
            }
            let Some(y) = s.get(k + 1) else {
                let d = super::oracle_distance(grid, a, a, r.radius_m + 1.0);
                if d <= r.radius_m {
                    return Err(format!("{} ends {d:.4} m from a cell", r.name));
                }
                continue;
            };
            let b = y.state.position;
            // The disc swept from this sample to the next.
            let d = super::oracle_distance(grid, a, b, r.radius_m + 1.0);
            if d <= r.radius_m {
                return Err(format!(
                    "{} at t = {:.3} s ({:.3}, {:.3}) is {d:.4} m from a cell",
                    r.name, x.t_s, a.x, a.y
                ));
            }
            let dt = y.t_s - x.t_s;
            let v = (b - a).norm() / dt;
            length += (b - a).norm();
            let w = wrap(y.state.heading_rad - x.state.heading_rad) / dt;
            if v > tol(lim.v_max_mps) || w.abs() > tol(lim.omega_max_radps) {
                return Err(format!(
                    "{} at t = {:.3} s: v = {v:.4}, omega = {w:.4}",
                    r.name, x.t_s
                ));
            }
            if let Some(v0) = last_v {
                let acc = (v - v0) / dt;
                if acc.abs() > tol(lim.a_max_mps2) {
                    return Err(format!("{} at t = {:.3} s: a = {acc:.4}", r.name, x.t_s));
                }
            }
            last_v = Some(v);
        }
        longest = longest.max(length);
    }
    let bound = 1.5 * longest / robots[0].limits.v_max_mps + 10.0;
    if bounded && plan.duration_s() > bound {
        return Err(format!(
            "duration {:.1} s > bound {bound:.1} s",
            plan.duration_s()
        ));
    }
    Ok(())
}

/// The 4-robot diamond (radius 0.25 m, spacing 1 m, the paper's limits).
pub fn diamond() -> Formation {
    Formation::preset(Shape::Diamond, 4, 1.0, 0.25, paper_limits()).unwrap()
}

/// Plans the diamond from `start` (x, y, heading) to `goal` (with the start's heading), with
/// scenario A's options, and holds the plan to the rapier replay (no contact, no limit
/// violation) and to [`check_formation_plan`] with the duration bound; panics naming the goal.
pub fn plan_diamond_and_check(
    grid: &OccupancyGrid,
    start: (f64, f64, f64),
    goal: (f64, f64),
) -> FormationPlan {
    let f = diamond();
    let map = ObstacleMap::new(grid);
    let opts = paper_scenario(PaperScenario::A).options;
    let from = RouteEnd::from(Pose::new(start.0, start.1, start.2));
    let to = RouteEnd::from(Pose::new(goal.0, goal.1, start.2));
    let plan =
        plan_formation(&map, &f, from, to, &opts).unwrap_or_else(|e| panic!("goal {goal:?}: {e}"));
    let report = replay_plan(grid, &f, &plan);
    assert!(
        report.contacts.is_empty() && report.limit_violations == 0,
        "goal {goal:?}: contacts {} (first {:?}), limit violations {}",
        report.contacts.len(),
        report.contacts.first(),
        report.limit_violations
    );
    check_formation_plan(grid, &f, &plan, true).unwrap_or_else(|e| panic!("goal {goal:?}: {e}"));
    plan
}

/// A map of 1 m cells drawn as text rows, the top row first (`@` occupied), its origin at 0.
pub fn grid_from_rows(rows: &[&str]) -> OccupancyGrid {
    let (w, h) = (rows[0].len(), rows.len());
    let mut cells = vec![false; w * h];
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), w);
        let iy = h - 1 - r;
        for (ix, c) in row.bytes().enumerate() {
            cells[iy * w + ix] = c == b'@';
        }
    }
    OccupancyGrid::new(w, h, 1.0, nalgebra::Point2::origin(), &cells).unwrap()
}

/// R1 starts exactly at `start` and every robot starts inside the room `x` by `y` (metres).
pub fn assert_starts_in_room(
    plan: &FormationPlan,
    start: (f64, f64, f64),
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) {
    let p0 = plan.samples[0][0].state.position;
    assert!(
        (p0 - nalgebra::Point2::new(start.0, start.1)).norm() < 1e-9,
        "{p0}"
    );
    for (i, s) in plan.samples.iter().enumerate() {
        let p = s[0].state.position;
        assert!(
            x.contains(&p.x) && y.contains(&p.y),
            "R{} starts at {p}",
            i + 1
        );
    }
}
