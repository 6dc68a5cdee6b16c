//! Algorithm 2: arcs and lines through the way-points under a turning radius, reduced on collision
//! (DESIGN.md section 5, paper 2.2 and Fig. 4).
//!
//! For each way-point pair in order: Case 1 (arc + line, end heading free) for every pair but the
//! last, Case 2 (the four CSC Dubins words to the goal pose) for the last. The shorter
//! collision-free option wins; when none is free the radius shrinks by `radius_reduction` and the
//! pair is tried again, down to `min_turning_radius_m`. The exit heading of one pair is the start
//! heading of the next. Every arc and line is tested exactly, so a returned path is collision-free
//! for the reference point; a pair that fails at the floor is an error, never a colliding path.

use super::piece::{Piece, Pose};
use super::primitives::{case1, csc, csc_lengths, CscWord, Turn};
use crate::error::{check_non_negative, check_positive, PlanError};
use crate::obstacles::ObstacleMap;
use nalgebra::Point2;

/// Options of Algorithm 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothOptions {
    /// First turning radius tried at every pair, metres (finite, `>= min_turning_radius_m`). Default 1.
    pub turning_radius_m: f64,
    /// Factor applied to the radius after a failure, in `(0, 1)`. Default 0.8 (the paper's reduction).
    pub radius_reduction: f64,
    /// The radius floor, metres (finite, `> 0`). For a formation use [`formation_radius_floor`].
    /// Default 0.1.
    pub min_turning_radius_m: f64,
    /// Clearance of the reference point, metres (`>= 0`). Default 0.
    pub clearance_m: f64,
}

impl Default for SmoothOptions {
    fn default() -> Self {
        SmoothOptions {
            turning_radius_m: 1.0,
            radius_reduction: 0.8,
            min_turning_radius_m: 0.1,
            clearance_m: 0.0,
        }
    }
}

impl SmoothOptions {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), PlanError> {
        check_positive("min_turning_radius_m", self.min_turning_radius_m)?;
        check_positive("turning_radius_m", self.turning_radius_m)?;
        if self.turning_radius_m < self.min_turning_radius_m {
            return Err(PlanError::InvalidParameter {
                name: "turning_radius_m",
                value: self.turning_radius_m,
                expected: ">= min_turning_radius_m",
            });
        }
        if !(self.radius_reduction > 0.0 && self.radius_reduction < 1.0) {
            return Err(PlanError::InvalidParameter {
                name: "radius_reduction",
                value: self.radius_reduction,
                expected: "in (0, 1)",
            });
        }
        check_non_negative("clearance_m", self.clearance_m)?;
        Ok(())
    }
}

/// The radius floor of a formation (DESIGN.md section 5): an inner robot at lateral offset `q`
/// moves at `v_r (1 - q K)`, so it stops at `r = |q|`; the floor is
/// `max(robot_min_radius_m, max |q_i| + margin_m)`.
///
/// ```
/// use formation_core::smooth::formation_radius_floor;
/// assert_eq!(formation_radius_floor(0.2, 0.6, 0.1), 0.7);
/// assert_eq!(formation_radius_floor(0.9, 0.6, 0.1), 0.9);
/// ```
pub fn formation_radius_floor(
    robot_min_radius_m: f64,
    max_abs_offset_m: f64,
    margin_m: f64,
) -> f64 {
    robot_min_radius_m.max(max_abs_offset_m.abs() + margin_m)
}

/// What Algorithm 2 did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SmoothStats {
    /// Way-point pairs smoothed.
    pub pairs: usize,
    /// Radius reductions over all pairs.
    pub radius_reductions: usize,
    /// Smallest radius used, metres (`f64::INFINITY` if no arc was needed).
    pub min_radius_used_m: f64,
    /// Exact piece tests made.
    pub piece_tests: usize,
}

/// Runs Algorithm 2 over `waypoints` from heading `start_heading_rad` to `goal_heading_rad`,
/// writing the pieces into `out` (cleared first; it allocates only if it has too little capacity).
///
/// Errors: bad options; [`PlanError::TooFewWaypoints`]; [`PlanError::CoincidentWaypoints`];
/// [`PlanError::InvalidParameter`] for a non-finite heading or way-point;
/// [`PlanError::SmoothingFailed`].
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::smooth::{smooth_waypoints, SmoothOptions, Piece};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(20, 20, 1.0, Point2::origin(), &[false; 400]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let wps = [Point2::new(2.0, 2.0), Point2::new(10.0, 2.0), Point2::new(10.0, 10.0)];
/// let mut pieces = Vec::new();
/// smooth_waypoints(&map, &wps, 0.0, std::f64::consts::FRAC_PI_2, &SmoothOptions::default(),
///                  &mut pieces).unwrap();
/// let end = pieces.last().unwrap().end_pose();
/// assert!((end.position - wps[2]).norm() < 1e-9);
/// assert!(pieces.iter().all(|p| p.curvature().abs() <= 1.0 + 1e-12));
/// ```
pub fn smooth_waypoints(
    map: &ObstacleMap,
    waypoints: &[Point2<f64>],
    start_heading_rad: f64,
    goal_heading_rad: f64,
    opts: &SmoothOptions,
    out: &mut Vec<Piece>,
) -> Result<SmoothStats, PlanError> {
    check_inputs(waypoints, start_heading_rad, goal_heading_rad, opts)?;
    let n = waypoints.len();
    out.clear();
    let mut stats = SmoothStats {
        min_radius_used_m: f64::INFINITY,
        ..SmoothStats::default()
    };
    let mut pose = Pose {
        position: waypoints[0],
        heading_rad: start_heading_rad,
    };
    for i in 0..n - 1 {
        let last = i == n - 2;
        let target = waypoints[i + 1];
        let mut r = opts.turning_radius_m;
        loop {
            let found = if last {
                let goal = Pose {
                    position: target,
                    heading_rad: goal_heading_rad,
                };
                try_csc(map, pose, goal, r, opts.clearance_m, &mut stats, out)
            } else {
                try_case1(map, pose, target, r, opts.clearance_m, &mut stats, out)
            };
            if let Some(exit_heading) = found {
                pose = Pose {
                    position: target,
                    heading_rad: exit_heading,
                };
                break;
            }
            if r <= opts.min_turning_radius_m {
                return Err(PlanError::SmoothingFailed {
                    pair: i,
                    radius_m: r,
                    what: if last {
                        "CSC Dubins path to the goal pose"
                    } else {
                        "Case-1 arc + line"
                    },
                });
            }
            // Shrink, but try the floor itself last.
            r = (r * opts.radius_reduction).max(opts.min_turning_radius_m);
            stats.radius_reductions += 1;
        }
        stats.pairs += 1;
    }
    Ok(stats)
}

fn push_arc_and_line(out: &mut Vec<Piece>, arc: super::Arc, line: super::Line) {
    if arc.sweep_rad != 0.0 {
        out.push(Piece::Arc(arc));
    }
    if line.start != line.end {
        out.push(Piece::Line(line));
    }
}

/// Tries both Case-1 options, shorter first; pushes the first free one and returns its exit heading.
fn try_case1(
    map: &ObstacleMap,
    pose: Pose,
    target: Point2<f64>,
    r: f64,
    clearance_m: f64,
    stats: &mut SmoothStats,
    out: &mut Vec<Piece>,
) -> Option<f64> {
    let mut options = [
        case1(pose, r, target, Turn::Left),
        case1(pose, r, target, Turn::Right),
    ];
    if let [Some(a), Some(b)] = &options {
        if b.length_m() < a.length_m() {
            options.swap(0, 1);
        }
    }
    for p in options.into_iter().flatten() {
        stats.piece_tests += 2;
        let arc = Piece::Arc(p.arc);
        if arc.is_free(map, clearance_m) && Piece::Line(p.line).is_free(map, clearance_m) {
            if p.arc.sweep_rad != 0.0 {
                stats.min_radius_used_m = stats.min_radius_used_m.min(r);
            }
            push_arc_and_line(out, p.arc, p.line);
            return Some(p.exit_heading_rad);
        }
    }
    None
}

/// Tries the four CSC words, shortest first; pushes the first free one and returns the goal heading.
fn try_csc(
    map: &ObstacleMap,
    pose: Pose,
    goal: Pose,
    r: f64,
    clearance_m: f64,
    stats: &mut SmoothStats,
    out: &mut Vec<Piece>,
) -> Option<f64> {
    // Order the words by their lengths (cheap), then build and test them in that order.
    let lengths = csc_lengths(pose, goal, r);
    let mut order = [0usize, 1, 2, 3];
    order.sort_unstable_by(|&a, &b| {
        let (la, lb) = (
            lengths[a].unwrap_or(f64::INFINITY),
            lengths[b].unwrap_or(f64::INFINITY),
        );
        la.total_cmp(&lb).then(a.cmp(&b))
    });
    for p in order
        .iter()
        .filter_map(|&i| csc(pose, goal, r, CscWord::ALL[i]))
    {
        stats.piece_tests += 3;
        let free = Piece::Arc(p.first).is_free(map, clearance_m)
            && Piece::Line(p.line).is_free(map, clearance_m)
            && Piece::Arc(p.second).is_free(map, clearance_m);
        if free {
            if p.first.sweep_rad != 0.0 || p.second.sweep_rad != 0.0 {
                stats.min_radius_used_m = stats.min_radius_used_m.min(r);
            }
            push_arc_and_line(out, p.first, p.line);
            if p.second.sweep_rad != 0.0 {
                out.push(Piece::Arc(p.second));
            }
            return Some(goal.heading_rad);
        }
    }
    None
}

/// The input checks shared by both smoothings.
pub(crate) fn check_inputs(
    waypoints: &[Point2<f64>],
    start_heading_rad: f64,
    goal_heading_rad: f64,
    opts: &SmoothOptions,
) -> Result<(), PlanError> {
    opts.validate()?;
    for (name, h) in [
        ("start_heading_rad", start_heading_rad),
        ("goal_heading_rad", goal_heading_rad),
    ] {
        if !h.is_finite() {
            return Err(PlanError::InvalidParameter {
                name,
                value: h,
                expected: "finite",
            });
        }
    }
    let n = waypoints.len();
    if n < 2 {
        return Err(PlanError::TooFewWaypoints { len: n });
    }
    for (i, w) in waypoints.windows(2).enumerate() {
        if !(w[1].x.is_finite() && w[1].y.is_finite() && w[0].x.is_finite() && w[0].y.is_finite()) {
            return Err(PlanError::InvalidParameter {
                name: "waypoint",
                value: f64::NAN,
                expected: "finite coordinates",
            });
        }
        if w[0] == w[1] {
            return Err(PlanError::CoincidentWaypoints {
                index: i,
                x_m: w[0].x,
                y_m: w[0].y,
            });
        }
    }
    Ok(())
}
