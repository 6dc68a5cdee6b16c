//! Validation by kinematic replay (DESIGN.md section 9): an independent check of a finished plan,
//! at its samples and between them. It shares no collision or limit code with the planner: the
//! planner's tests use it as their oracle.
//!
//! # At the samples
//! The occupied cells become fixed cuboid colliders in rapier2d-f64 (runs of cells merged into
//! rectangles, the outside of the map as four large ones); each robot is a kinematic
//! position-based body with a ball collider. The robot colliders are sensors with
//! `KINEMATIC_FIXED | KINEMATIC_KINEMATIC` collision types, so an intersection is reported exactly
//! when two shapes overlap, with no prediction distance. At each sample the robots are put at
//! their planned positions and the collision pipeline runs (no integration). Distances come from
//! rapier's point projection (obstacles) and the discs' centres (robots).
//!
//! # Between the samples: swept capsules with a stated bound
//! *Premise.* Between two samples at `t0` and `t1 = t0 + h` a robot's centre moves along a curve
//! `p(t)` whose acceleration is bounded: `|p''(t)| <= A`, with
//! `A = sqrt(a_max^2 + (v_max omega_max)^2)` from the robot's [`SpeedLimits`]. Every motion within
//! the limits whose heading is its direction of travel satisfies it, because
//! `p'' = v' T + v theta' N` with `|v'| <= a_max` and `|v theta'| <= v_max omega_max`. The limit
//! check below tests the premise where samples can (the second divided difference of the
//! positions is a weighted mean of `p''`, so it must not exceed `A`).
//!
//! *Bound.* Let `l(t)` be the linear interpolation of the two samples in time and
//! `e(t) = p(t) - l(t)`: `e(t0) = e(t1) = 0` and `|e''| <= A`. For any unit vector `u`,
//! `g = u . e` vanishes at both ends with `|g''| <= A`, so `|g(t)| <= A (t - t0)(t1 - t) / 2`
//! (compare `g` with that parabola, whose difference is convex or concave and zero at both ends).
//! With `u` along `e(t)`: `|p(t) - l(t)| <= delta = A h^2 / 8` at every `t` of the step, in space
//! and in time at once. For a circular arc at speed `v` this is the familiar chord-to-arc sagitta
//! bound `kappa l^2 / 8` (normal acceleration `v^2 kappa`, step length `l = v h`). With the paper's
//! limits (0.5 m/s, 1.5 rad/s, 0.5 m/s^2) `A = 0.901 m/s^2`, and at `dt_s = 0.05` `delta = 0.28`
//! mm.
//!
//! *Obstacles.* Over the step the disc of radius `r` stays inside the capsule of the chord
//! `p(t0) p(t1)` and radius `r + delta`. The step is a contact when the capsule's segment comes
//! within `r + delta` of an occupied cell (exact segment-cuboid distance in rapier's query
//! pipeline). Quick reject first: every point of the chord is within half its length `c / 2` of
//! an end, so when both ends are more than `c / 2 + r + delta` from every obstacle (the point
//! projections already made at the samples) the step is clear without a query.
//!
//! *Robots.* Both robots are within `delta_i` and `delta_j` of their interpolations at the same
//! time, and the interpolations' difference moves linearly, `d(tau) = d0 + tau (d1 - d0)` for
//! `tau` in `[0, 1]`: its smallest norm is a quadratic's minimum in closed form
//! (`tau* = clamp(-d0 . (d1 - d0) / |d1 - d0|^2, 0, 1)`). The step is a contact when that minimum
//! is at most `r_i + r_j + delta_i + delta_j`.
//!
//! So `contacts` is empty only if, under the premise, no disc touches an occupied cell or another
//! disc at any time; a reported step may be a near miss by at most `delta` (plus the sagitta of
//! the chord), never a miss of a real contact.
//!
//! # Limits by finite differences
//! The replay's own code, from the sampled poses only (the planner has its own check, and none of
//! its functions is called here). Each test is a *necessary* condition that every motion within
//! the limits between the samples meets, so a reported violation is a real one; the tolerances
//! say why, with samples taken as exact to 1 nm and 1 nrad and f64 rounding of `1e-9` relative:
//! - speed: the chord speed `|p1 - p0| / h` is at most the mean speed over the step, so at most
//!   `v_max`;
//! - turn rate: `|wrap(theta1 - theta0)| / h <= omega_max` (the wrapped difference is the
//!   smallest turn that explains the two headings);
//! - acceleration: mean speeds of two adjacent steps differ by at most `a_max` times the distance
//!   of the steps' midpoints `tau`; chord speeds are below the mean speeds by at most
//!   `u (1 / cos(omega_max h / 2) - 1)` each (the heading stays within `omega_max h / 2` of the
//!   step's mean heading, so the chord is at least `cos` of that times the arc). So
//!   `|u1 - u0| / tau <= a_max + (slack0 + slack1) / tau`: 2.8 % of `a_max` at full speed at 20 Hz
//!   with the paper's limits, less when slower;
//! - the premise of the bound: `|2 (dp1 / h1 - dp0 / h0) / (h0 + h1)| <= A`.
//!
//! One violation is counted per step where any of these fails.

mod limits;
mod swept;
mod world;

use crate::formation::{Formation, FormationPlan};
use crate::grid::OccupancyGrid;
use crate::trajectory::SpeedLimits;
use swept::{acceleration_bound_mps2, closest_approach, deviation_bound_m};
use world::World;

/// One robot's planned motion for the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRobot {
    /// Name used in the report.
    pub name: String,
    /// Disc radius, metres.
    pub radius_m: f64,
    /// Limits to check against; they also bound the motion between samples (module doc).
    pub limits: SpeedLimits,
    /// Poses `(t_s, x_m, y_m, theta_rad)` at a common, fixed time step; `theta_rad` is the
    /// direction of travel.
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
    /// Time, seconds: the sample's, or for a contact between samples the time of closest
    /// approach (two robots) or the middle of the step (an obstacle).
    pub t_s: f64,
    /// The robot.
    pub robot: String,
    /// What it touched.
    pub with: ContactWith,
    /// `false`: the discs overlap at a sample. `true`: they do not at either end of the step,
    /// but the swept check (module doc) finds the step's motion touching.
    pub between_samples: bool,
}

/// Per-robot extremes of the replay.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotReport {
    /// Largest chord speed `|dp| / dt`, m/s.
    pub max_speed_mps: f64,
    /// Largest `|omega|`, rad/s.
    pub max_abs_omega_radps: f64,
    /// Largest `|dv/dt|` of the chord speeds, m/s^2.
    pub max_abs_accel_mps2: f64,
    /// Steps where a limit was exceeded.
    pub violations: usize,
    /// Largest second divided difference of the positions, m/s^2 (a mean of `|p''|`).
    pub max_accel_vector_mps2: f64,
    /// The bound `A` on `|p''|` that the robot's limits give, m/s^2 (module doc).
    pub acceleration_bound_mps2: f64,
    /// Largest distance `A dt^2 / 8` the motion may stray from the chord of a step, metres.
    pub deviation_bound_m: f64,
}

/// The result of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// Every contact, in time order: one per pair and sample where the discs overlap, and one per
    /// pair and step where they touch only between the samples.
    pub contacts: Vec<Contact>,
    /// Smallest gap between a robot's disc and an obstacle at the samples, metres (negative:
    /// overlap).
    pub min_obstacle_clearance_m: f64,
    /// Smallest gap between two robots' discs at the samples, metres (`INFINITY` for one robot).
    pub min_separation_m: f64,
    /// Per robot, in the order given.
    pub robots: Vec<RobotReport>,
    /// Steps with a limit exceeded, over all robots.
    pub limit_violations: usize,
    /// Smallest gap between a step's capsule (chord widened by `radius + delta`) and an
    /// obstacle, metres: a lower bound of the disc's clearance at every time (negative: the
    /// capsule meets an obstacle).
    pub min_swept_obstacle_clearance_m: f64,
    /// Smallest gap between two robots over every time of every step, less both `delta`s,
    /// metres: a lower bound of their discs' separation (`INFINITY` for one robot).
    pub min_swept_separation_m: f64,
    /// Contacts found between samples only (included in `contacts`).
    pub between_sample_contacts: usize,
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
/// // Clear between the samples too, by a stated margin.
/// assert!(report.min_swept_obstacle_clearance_m > 0.0 && report.min_swept_separation_m > 0.0);
/// ```
pub fn replay_plan(
    grid: &OccupancyGrid,
    formation: &Formation,
    plan: &FormationPlan,
) -> ReplayReport {
    replay(grid, &robots_from_plan(formation, plan))
}

/// Replays `robots` on `grid`: at the samples and between them (module doc).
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
/// let report = replay(&grid, &[robot.clone()]);
/// assert!(report.contacts.iter().any(|c| c.with == ContactWith::Obstacle));
/// assert!(report.min_obstacle_clearance_m < 0.0);
/// assert!(report.limit_violations > 0); // 1 m/s is above the default 0.5 m/s
/// // Sampled every 2.5 s instead (x = 1, 3.5, 6, 8.5), no sample touches the cell: still a
/// // contact, between the samples.
/// let sparse = ReplayRobot { poses: robot.poses.iter().copied().step_by(25).collect(), ..robot };
/// let report = replay(&grid, &[sparse]);
/// assert!(report.contacts.iter().all(|c| c.between_samples) && report.between_sample_contacts > 0);
/// ```
pub fn replay(grid: &OccupancyGrid, robots: &[ReplayRobot]) -> ReplayReport {
    let first = |r: &ReplayRobot| r.poses.first().map_or((0.0, 0.0), |p| (p.1, p.2));
    let mut world = World::new(
        grid,
        &robots
            .iter()
            .map(|r| (r.radius_m, first(r)))
            .collect::<Vec<_>>(),
    );
    let steps = robots.iter().map(|r| r.poses.len()).min().unwrap_or(0);
    let mut report = ReplayReport {
        contacts: Vec::new(),
        min_obstacle_clearance_m: f64::INFINITY,
        min_separation_m: f64::INFINITY,
        robots: robots
            .iter()
            .map(|r| limits::finite_difference_limits(&r.poses, &r.limits))
            .collect(),
        limit_violations: 0,
        min_swept_obstacle_clearance_m: f64::INFINITY,
        min_swept_separation_m: f64::INFINITY,
        between_sample_contacts: 0,
    };
    report.limit_violations = report.robots.iter().map(|r| r.violations).sum();

    // At the samples: rapier's intersections, and each centre's distance to the obstacles.
    let mut hits = Vec::with_capacity(steps);
    let mut centre_distance: Vec<Vec<f64>> = vec![Vec::with_capacity(steps); robots.len()];
    let mut positions = vec![(0.0, 0.0); robots.len()];
    for k in 0..steps {
        for (p, r) in positions.iter_mut().zip(robots) {
            *p = (r.poses[k].1, r.poses[k].2);
        }
        hits.push(world.intersections_at(&positions));
        for (i, r) in robots.iter().enumerate() {
            let (x, y) = positions[i];
            let d = world.obstacle_distance(x, y);
            centre_distance[i].push(d);
            let gap = if d > 0.0 { d - r.radius_m } else { -r.radius_m };
            report.min_obstacle_clearance_m = report.min_obstacle_clearance_m.min(gap);
            for (j, o) in robots.iter().enumerate().skip(i + 1) {
                let gap = (x - positions[j].0).hypot(y - positions[j].1) - r.radius_m - o.radius_m;
                report.min_separation_m = report.min_separation_m.min(gap);
            }
        }
    }

    // Between the samples: the swept check of every step.
    let mut between = swept_contacts(&world, robots, &hits, &centre_distance, &mut report);
    report.between_sample_contacts = between.iter().map(Vec::len).sum();
    for (k, at_sample) in hits.iter().enumerate() {
        let t = robots[0].poses[k].0;
        for &(i, j) in at_sample {
            report.contacts.push(Contact {
                t_s: t,
                robot: robots[i].name.clone(),
                with: j.map_or(ContactWith::Obstacle, |j| {
                    ContactWith::Robot(robots[j].name.clone())
                }),
                between_samples: false,
            });
        }
        if let Some(found) = between.get_mut(k) {
            found.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &(t_s, i, j) in found.iter() {
                report.contacts.push(Contact {
                    t_s,
                    robot: robots[i].name.clone(),
                    with: j.map_or(ContactWith::Obstacle, |j| {
                        ContactWith::Robot(robots[j].name.clone())
                    }),
                    between_samples: true,
                });
            }
        }
    }
    report
}

/// The contacts `(t_s, robot, other)` of each step `k` (samples `k`, `k + 1`) that the samples
/// do not show, and the swept minima into `report`.
fn swept_contacts(
    world: &World,
    robots: &[ReplayRobot],
    hits: &[world::SampleHits],
    centre_distance: &[Vec<f64>],
    report: &mut ReplayReport,
) -> Vec<Vec<(f64, usize, Option<usize>)>> {
    let steps = hits.len();
    // A step whose end samples already show the pair is not reported again.
    let at_ends = |k: usize, pair: (usize, Option<usize>)| {
        hits[k].binary_search(&pair).is_ok() || hits[k + 1].binary_search(&pair).is_ok()
    };
    let mut found = vec![Vec::new(); steps.saturating_sub(1)];
    let bounds: Vec<f64> = robots
        .iter()
        .map(|r| acceleration_bound_mps2(&r.limits))
        .collect();
    let delta = |i: usize, k: usize| {
        let p = &robots[i].poses;
        deviation_bound_m(bounds[i], (p[k + 1].0 - p[k].0).max(0.0))
    };
    for (i, rep) in report.robots.iter_mut().enumerate() {
        for k in 0..steps.saturating_sub(1) {
            rep.deviation_bound_m = rep.deviation_bound_m.max(delta(i, k));
        }
    }
    // Obstacles. Every point of a chord is within half its length of an end, so the ends'
    // distances bound the chord's from both sides: `ends - c / 2 <= chord <= ends`. First the
    // upper bound of the smallest gap, then the exact distance only where it can matter.
    let ends = |i: usize, k: usize| centre_distance[i][k].min(centre_distance[i][k + 1]);
    let chord = |i: usize, k: usize| {
        let p = &robots[i].poses;
        (p[k + 1].1 - p[k].1).hypot(p[k + 1].2 - p[k].2)
    };
    let mut upper = f64::INFINITY;
    for (i, r) in robots.iter().enumerate() {
        for k in 0..steps.saturating_sub(1) {
            upper = upper.min(ends(i, k) - r.radius_m - delta(i, k));
        }
    }
    let threshold = upper.max(0.0);
    let mut smallest = upper;
    for (i, r) in robots.iter().enumerate() {
        let p = &robots[i].poses;
        for k in 0..steps.saturating_sub(1) {
            let reach = r.radius_m + delta(i, k);
            if ends(i, k) - chord(i, k) / 2.0 - reach > threshold {
                continue; // quick reject: no contact, not the smallest gap
            }
            let d = world.segment_obstacle_distance(
                (p[k].1, p[k].2),
                (p[k + 1].1, p[k + 1].2),
                ends(i, k),
            );
            let gap = if d > 0.0 { d - reach } else { -reach };
            smallest = smallest.min(gap);
            if gap <= 0.0 && !at_ends(k, (i, None)) {
                let t = (p[k].0 + p[k + 1].0) / 2.0;
                found[k].push((t, i, None));
            }
        }
    }
    report.min_swept_obstacle_clearance_m = smallest;
    // Robots: the closest approach of the interpolations, less both deviations.
    for i in 0..robots.len() {
        for j in i + 1..robots.len() {
            let (a, b) = (&robots[i].poses, &robots[j].poses);
            let radii = robots[i].radius_m + robots[j].radius_m;
            let diff = |k: usize| (a[k].1 - b[k].1, a[k].2 - b[k].2);
            for k in 0..steps.saturating_sub(1) {
                let (d, tau) = closest_approach(diff(k), diff(k + 1));
                let gap = d - radii - delta(i, k) - delta(j, k);
                report.min_swept_separation_m = report.min_swept_separation_m.min(gap);
                if gap <= 0.0 && !at_ends(k, (i, Some(j))) {
                    found[k].push((a[k].0 + tau * (a[k + 1].0 - a[k].0), i, Some(j)));
                }
            }
        }
    }
    found
}
