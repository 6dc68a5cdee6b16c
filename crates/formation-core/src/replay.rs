//! Validation by kinematic replay (DESIGN.md section 9): an independent check of a finished plan in
//! rapier2d-f64. It shares no collision code with the planner: this module is the only one that
//! speaks rapier, and the planner's tests use it as their oracle.
//!
//! The occupied cells become fixed cuboid colliders (runs of cells merged into rectangles, the
//! outside of the map as four large ones); each robot is a kinematic position-based body with a
//! ball collider. The robot colliders are sensors with `KINEMATIC_FIXED | KINEMATIC_KINEMATIC`
//! collision types, so an intersection is reported exactly when two shapes overlap, with no
//! prediction distance. At each sample the robots are put at their planned positions and the
//! collision pipeline runs (no integration). Distances come from rapier's point projection
//! (obstacles) and the discs' centres (robots); speed, turn rate and acceleration from finite
//! differences of the sampled poses.

use crate::formation::{Formation, FormationPlan};
use crate::grid::OccupancyGrid;
use crate::trajectory::SpeedLimits;
use rapier2d_f64::prelude::*;

/// One robot's planned motion for the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRobot {
    /// Name used in the report.
    pub name: String,
    /// Disc radius, metres.
    pub radius_m: f64,
    /// Limits to check against.
    pub limits: SpeedLimits,
    /// Poses `(t_s, x_m, y_m, theta_rad)` at a common, fixed time step.
    pub poses: Vec<(f64, f64, f64, f64)>,
}

/// What a robot touched.
#[derive(Debug, Clone, PartialEq)]
pub enum ContactWith {
    /// An occupied cell (or the outside of the map).
    Obstacle,
    /// Another robot, by name.
    Robot(String),
}

/// One contact found by the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Time, seconds.
    pub t_s: f64,
    /// The robot.
    pub robot: String,
    /// What it touched.
    pub with: ContactWith,
}

/// Per-robot extremes of the replay.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotReport {
    /// Largest speed, m/s.
    pub max_speed_mps: f64,
    /// Largest `|omega|`, rad/s.
    pub max_abs_omega_radps: f64,
    /// Largest `|dv/dt|`, m/s^2.
    pub max_abs_accel_mps2: f64,
    /// Samples where a limit was exceeded.
    pub violations: usize,
}

/// The result of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// Every contact, in time order (one per pair and sample).
    pub contacts: Vec<Contact>,
    /// Smallest gap between a robot's disc and an obstacle, metres (negative: overlap).
    pub min_obstacle_clearance_m: f64,
    /// Smallest gap between two robots' discs, metres (`INFINITY` for one robot).
    pub min_separation_m: f64,
    /// Per robot, in the order given.
    pub robots: Vec<RobotReport>,
    /// Samples with a limit exceeded, over all robots.
    pub limit_violations: usize,
}

/// The robots of a formation plan as the replay takes them (poses at the plan's sample step).
pub fn robots_from_plan(formation: &Formation, plan: &FormationPlan) -> Vec<ReplayRobot> {
    formation
        .robots()
        .iter()
        .zip(&plan.samples)
        .map(|(r, samples)| ReplayRobot {
            name: r.name.clone(),
            radius_m: r.radius_m,
            limits: r.limits,
            poses: samples
                .iter()
                .map(|x| {
                    (
                        x.t_s,
                        x.state.position.x,
                        x.state.position.y,
                        x.state.heading_rad,
                    )
                })
                .collect(),
        })
        .collect()
}

/// Replays a formation plan on `grid`: [`replay`] of [`robots_from_plan`].
///
/// ```
/// use formation_core::formation::plan_formation;
/// use formation_core::obstacles::ObstacleMap;
/// use formation_core::replay::replay_plan;
/// use formation_core::scenarios::{paper_scenario, PaperScenario};
/// let s = paper_scenario(PaperScenario::B);
/// let plan = plan_formation(&ObstacleMap::new(&s.grid), &s.formation, s.start, s.goal, &s.options).unwrap();
/// let report = replay_plan(&s.grid, &s.formation, &plan);
/// assert!(report.contacts.is_empty() && report.limit_violations == 0);
/// ```
pub fn replay_plan(
    grid: &OccupancyGrid,
    formation: &Formation,
    plan: &FormationPlan,
) -> ReplayReport {
    replay(grid, &robots_from_plan(formation, plan))
}

/// Relative tolerance of the limit checks (finite differences of exact samples).
const LIMIT_TOLERANCE: f64 = 1e-6;

/// Replays `robots` on `grid`.
///
/// ```
/// use formation_core::grid::OccupancyGrid;
/// use formation_core::replay::{replay, ContactWith, ReplayRobot};
/// use formation_core::trajectory::SpeedLimits;
/// use nalgebra::Point2;
/// let mut cells = vec![false; 100];
/// cells[5 * 10 + 7] = true; // cell (7, 5)
/// let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
/// // A robot of radius 0.4 driving along y = 5.5 at 1 m/s hits the cell.
/// let poses = (0..80).map(|k| { let t = k as f64 * 0.1; (t, 1.0 + t, 5.5, 0.0) }).collect();
/// let robot = ReplayRobot { name: "R1".into(), radius_m: 0.4, limits: SpeedLimits::default(), poses };
/// let report = replay(&grid, &[robot]);
/// assert!(report.contacts.iter().any(|c| c.with == ContactWith::Obstacle));
/// assert!(report.min_obstacle_clearance_m < 0.0);
/// assert!(report.limit_violations > 0); // 1 m/s is above the default 0.5 m/s
/// ```
pub fn replay(grid: &OccupancyGrid, robots: &[ReplayRobot]) -> ReplayReport {
    let mut world = PhysicsWorld::default();
    let ground = world.insert_body(RigidBodyBuilder::fixed());
    for (x0, y0, x1, y1) in obstacle_rectangles(grid) {
        let c = ColliderBuilder::cuboid((x1 - x0) / 2.0, (y1 - y0) / 2.0)
            .translation(Vector::new((x0 + x1) / 2.0, (y0 + y1) / 2.0));
        world.insert_collider(c, Some(ground));
    }
    let mut handles = Vec::with_capacity(robots.len());
    for r in robots {
        let (x, y) = r.poses.first().map_or((0.0, 0.0), |p| (p.1, p.2));
        let body = RigidBodyBuilder::kinematic_position_based().translation(Vector::new(x, y));
        let collider = ColliderBuilder::ball(r.radius_m)
            .sensor(true)
            .active_collision_types(
                ActiveCollisionTypes::default()
                    | ActiveCollisionTypes::KINEMATIC_FIXED
                    | ActiveCollisionTypes::KINEMATIC_KINEMATIC,
            )
            .active_events(ActiveEvents::COLLISION_EVENTS);
        handles.push(world.insert(body, collider));
    }
    let owner = |h: ColliderHandle| handles.iter().position(|&(_, c)| c == h);

    let steps = robots.iter().map(|r| r.poses.len()).min().unwrap_or(0);
    let mut report = ReplayReport {
        contacts: Vec::new(),
        min_obstacle_clearance_m: f64::INFINITY,
        min_separation_m: f64::INFINITY,
        robots: vec![RobotReport::default(); robots.len()],
        limit_violations: 0,
    };
    let span = grid.resolution_m() * (grid.width() + grid.height()) as f64;
    for k in 0..steps {
        for (r, &(body, _)) in robots.iter().zip(&handles) {
            let p = r.poses[k];
            world.bodies[body].set_translation(Vector::new(p.1, p.2), true);
        }
        world.detect_collisions(&(), &());
        let t = robots[0].poses[k].0;
        let mut found: Vec<Contact> = Vec::new();
        for (a, b, intersecting) in world.narrow_phase.intersection_pairs() {
            if !intersecting {
                continue;
            }
            match (owner(a), owner(b)) {
                (Some(i), Some(j)) => {
                    let (i, j) = (i.min(j), i.max(j));
                    found.push(Contact {
                        t_s: t,
                        robot: robots[i].name.clone(),
                        with: ContactWith::Robot(robots[j].name.clone()),
                    });
                }
                (Some(i), None) | (None, Some(i)) => {
                    found.push(Contact {
                        t_s: t,
                        robot: robots[i].name.clone(),
                        with: ContactWith::Obstacle,
                    });
                }
                (None, None) => {}
            }
        }
        found.sort_by(|x, y| {
            (&x.robot, format!("{:?}", x.with)).cmp(&(&y.robot, format!("{:?}", y.with)))
        });
        found.dedup();
        report.contacts.extend(found);
        for (i, r) in robots.iter().enumerate() {
            let p = r.poses[k];
            let centre = Vector::new(p.1, p.2);
            let gap = match world.project_point(centre, span, true, QueryFilter::only_fixed()) {
                Some((_, proj)) if proj.is_inside => -r.radius_m,
                Some((_, proj)) => (proj.point - centre).length() - r.radius_m,
                None => f64::INFINITY,
            };
            report.min_obstacle_clearance_m = report.min_obstacle_clearance_m.min(gap);
            for (j, o) in robots.iter().enumerate().skip(i + 1) {
                let q = o.poses[k];
                let gap = (p.1 - q.1).hypot(p.2 - q.2) - r.radius_m - o.radius_m;
                report.min_separation_m = report.min_separation_m.min(gap);
                let _ = j;
            }
        }
    }
    for (i, r) in robots.iter().enumerate() {
        let rep = &mut report.robots[i];
        let over = |v: f64, lim: f64| v > lim * (1.0 + LIMIT_TOLERANCE) + 1e-9;
        let mut last_speed: Option<f64> = None;
        for w in r.poses.windows(2) {
            let dt = w[1].0 - w[0].0;
            if dt <= 0.0 {
                continue;
            }
            let speed = (w[1].1 - w[0].1).hypot(w[1].2 - w[0].2) / dt;
            let dtheta = (w[1].3 - w[0].3 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let omega = (dtheta / dt).abs();
            let accel = last_speed.map_or(0.0, |v: f64| ((speed - v) / dt).abs());
            last_speed = Some(speed);
            rep.max_speed_mps = rep.max_speed_mps.max(speed);
            rep.max_abs_omega_radps = rep.max_abs_omega_radps.max(omega);
            rep.max_abs_accel_mps2 = rep.max_abs_accel_mps2.max(accel);
            if over(speed, r.limits.v_max_mps)
                || over(omega, r.limits.omega_max_radps)
                || over(accel, r.limits.a_max_mps2)
            {
                rep.violations += 1;
            }
        }
        report.limit_violations += rep.violations;
    }
    report
}

/// Occupied cells as rectangles `(x0, y0, x1, y1)` in metres: runs along each row, merged with
/// identical runs of the rows above, plus four rectangles for the outside of the map.
fn obstacle_rectangles(grid: &OccupancyGrid) -> Vec<(f64, f64, f64, f64)> {
    let (w, h, res, o) = (
        grid.width(),
        grid.height(),
        grid.resolution_m(),
        grid.origin(),
    );
    // Open rectangles keyed by their run: (x_start, x_end) -> (y_start, row count).
    let mut open: Vec<(usize, usize, usize)> = Vec::new(); // (x0, x1, y0)
    let mut out = Vec::new();
    let to_m = |x0: usize, x1: usize, y0: usize, y1: usize| {
        (
            o.x + x0 as f64 * res,
            o.y + y0 as f64 * res,
            o.x + x1 as f64 * res,
            o.y + y1 as f64 * res,
        )
    };
    for iy in 0..=h {
        let mut runs = Vec::new();
        if iy < h {
            let mut ix = 0;
            while ix < w {
                if grid.is_occupied(ix as i64, iy as i64) {
                    let start = ix;
                    while ix < w && grid.is_occupied(ix as i64, iy as i64) {
                        ix += 1;
                    }
                    runs.push((start, ix));
                } else {
                    ix += 1;
                }
            }
        }
        let mut still_open = Vec::new();
        for &(x0, x1, y0) in &open {
            if runs.contains(&(x0, x1)) {
                still_open.push((x0, x1, y0));
            } else {
                out.push(to_m(x0, x1, y0, iy));
            }
        }
        for &(x0, x1) in &runs {
            if !still_open.iter().any(|&(a, b, _)| (a, b) == (x0, x1)) {
                still_open.push((x0, x1, iy));
            }
        }
        open = still_open;
    }
    // The outside, as four slabs one map-size thick.
    let (mw, mh) = (w as f64 * res, h as f64 * res);
    let t = mw.max(mh);
    out.push((o.x - t, o.y - t, o.x + mw + t, o.y));
    out.push((o.x - t, o.y + mh, o.x + mw + t, o.y + mh + t));
    out.push((o.x - t, o.y, o.x, o.y + mh));
    out.push((o.x + mw, o.y, o.x + mw + t, o.y + mh));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    #[test]
    fn rectangles_cover_exactly_the_occupied_cells() {
        let cells: Vec<bool> = (0..12 * 9).map(|i| (i * 7919) % 5 < 2).collect();
        let grid = OccupancyGrid::new(12, 9, 0.5, Point2::new(1.0, -2.0), &cells).unwrap();
        let rects = obstacle_rectangles(&grid);
        for iy in 0..9 {
            for ix in 0..12 {
                let c = grid.cell_center(ix, iy);
                let covered = rects
                    .iter()
                    .any(|&(x0, y0, x1, y1)| c.x > x0 && c.x < x1 && c.y > y0 && c.y < y1);
                assert_eq!(
                    covered,
                    grid.is_occupied(ix as i64, iy as i64),
                    "cell ({ix}, {iy})"
                );
            }
        }
    }
}
