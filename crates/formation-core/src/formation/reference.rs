//! The formation's reference path (DESIGN.md sections 3-5 and 8): searched and smoothed wide
//! enough for the whole formation where the map allows, else for the reference robot.
//!
//! A robot at lateral offset `q` and radius `rho` is never further than `|q| + rho` from its
//! reference point, and a robot at along-path offset `p` sits at another point of the same
//! reference; so a reference that keeps `C_wide = max_i (|q_i| + rho_i) + margin` from every
//! occupied cell lets every robot keep its nominal place along the whole path, with no
//! narrowing and no flicker. It is tried first, when a flood fill does not already prove that no
//! such path exists; when the wide search or its smoothing fails, the reference keeps only the
//! reference robot's clearance and the robots narrow where the map asks (section 8). The wide
//! path may be longer (it avoids doors the formation would have to squeeze through): it is kept
//! only if its length is at most [`WIDE_DETOUR_FACTOR`] times the narrow path's; the narrow path
//! is searched only where the straight line allows it to be that much shorter, and smoothed only
//! where its polyline does (see [`plan_reference_for`]).
//!
//! Turn ahead of the start: the search ignores the start heading (the jump search and the subgoal
//! graph have no headings; the ring's heading only orders its first children), so its first leg
//! may leave the start backwards, and the smoothing then turns round on the spot at the robots'
//! radius floor, back through the followers behind the start. Where the first leg points more
//! than 90 degrees off the start heading, two way-points are put ahead of the start instead (see
//! [`turn_ahead`]): the reference drives on along the heading, crosses over to the side the route
//! goes and comes back on a line clear of the formation's own start, each turn less than a half
//! circle at the formation's radius. The segments are tested exactly; the smoothing and the band
//! tests test what is built from them as everywhere else.

use super::planner::FormationOptions;
use super::shape::Formation;
use crate::error::PlanError;
use crate::obstacles::ObstacleMap;
use crate::plan::{
    search_between, smooth_between, PlanOptions, PlanStats, PlanWorkspace, Searched,
};
use crate::plan::{RouteEnd, RouteOptions};
use crate::search::Children;
use crate::smooth::formation_radius_floor;

/// Extra clearance of the smoothed reference over the band tests, metres: the band tests'
/// covering arcs deviate by up to 2 mm from a clothoid (smooth/clothoid.rs), so the smoothing
/// clears by a little more and the band tests accept the parts of a piece the smoothing accepted.
pub(super) const REFERENCE_SLACK_M: f64 = 0.005;

/// Longest a wide reference may be, as a multiple of the narrow one's length, to be preferred.
pub const WIDE_DETOUR_FACTOR: f64 = 1.25;

/// Plans the reference into `ws` (its trajectory holds the smoothed path): wide first, then
/// narrow. `ref_clearance` is the reference robot's radius plus the margin.
///
/// The narrow reference is needed only where the wide one may be a detour: not when the wide
/// length is at most [`WIDE_DETOUR_FACTOR`] times the straight line, and not when it is at most
/// that factor times the narrow search's reduced polyline (Algorithm 2 and its CC variant pass
/// through every way-point in order, so no smoothing of that polyline is shorter). Only then is
/// the narrow polyline smoothed, with the wide trajectory kept aside in the workspace instead of
/// planned again when the narrow one is not shorter enough (after a formation plan the
/// workspace's way-points may then be the narrow search's).
#[allow(clippy::too_many_arguments)]
pub(super) fn plan_reference_for(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &FormationOptions,
    route: &RouteOptions,
    ref_clearance: f64,
) -> Result<PlanStats, PlanError> {
    let margin = opts.margin_m;
    let wide = formation
        .robots()
        .iter()
        .map(|r| r.q_m.abs() + r.radius_m)
        .fold(0.0, f64::max)
        + margin;
    let narrow = Attempt::new(formation, opts, ref_clearance);
    let (a, b) = (start.position(), goal.position());
    // The wide search's own flood fill (with the extra margin) first: where it connects, the
    // workspace remembers it and every smaller clearance below needs no flood of its own (for
    // the policies that flood at all: `PlanWorkspace::may_connect`).
    let try_wide = opts.wide_reference && wide > ref_clearance + 1e-9;
    let with_extra = wide + REFERENCE_SLACK_M + route.extra_search_margin_m;
    let children = opts.reference.search.children;
    if try_wide && route.extra_search_margin_m > 0.0 {
        ws.may_connect(map, a, b, with_extra, children);
    }
    if try_wide && ws.may_connect(map, a, b, wide, children) {
        let mut wide_attempt = Attempt::new(formation, opts, wide);
        // Where the fast search finds no wide path the narrow reference is the fallback, not a
        // lattice sweep of the whole free space.
        wide_attempt.opts.search.lattice_fallback = false;
        if let Ok(stats) = wide_attempt.plan(ws, map, start, goal, route) {
            let wide_length = stats.length_m;
            // No narrow path is shorter than the straight line.
            let straight = (goal.position() - start.position()).norm();
            if wide_length <= WIDE_DETOUR_FACTOR * straight {
                return Ok(stats);
            }
            let Ok(searched) = narrow.search(ws, map, start, goal, route) else {
                return Ok(stats);
            };
            if wide_length <= WIDE_DETOUR_FACTOR * polyline_m(ws.waypoints()) {
                return Ok(stats);
            }
            ws.stash_trajectory();
            match narrow.smooth_or_ring(ws, map, start, goal, route, searched) {
                Ok(n) if wide_length > WIDE_DETOUR_FACTOR * n.length_m => return Ok(n),
                // The wide one back (the narrow attempt overwrote the trajectory).
                _ => {
                    ws.restore_trajectory();
                    return Ok(stats);
                }
            }
        }
    }
    narrow.plan(ws, map, start, goal, route)
}

/// Where the searched way-points in `ws` leave the start (`ws`'s first way-point) more than 90
/// degrees off `heading`, puts two way-points ahead of it (module docs): `W1 = a + L h` straight
/// ahead and `W2 = W1 + D n` across, on the side of the first leg, with `D` at least twice the
/// formation's half width `width` (the way back passes the start's robots clear) and both at
/// least two turning radii `radius`; the first of a few sizes (and of the two sides, the first
/// leg's first) whose three segments `a W1`, `W1 W2`, `W2 P1` are free at `clearance` is kept.
/// Without one the way-points stay as searched. Allocates nothing (the path has room for every
/// cell of the map).
fn turn_ahead(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    heading: f64,
    radius: f64,
    width: f64,
    clearance: f64,
) {
    let path = ws.search.path_mut();
    if path.len() < 2 {
        return;
    }
    let (a, p1) = (path[0], path[1]);
    let h = nalgebra::Vector2::new(heading.cos(), heading.sin());
    let leg = p1 - a;
    if leg.dot(&h) >= 0.0 {
        return;
    }
    // The left normal, turned to the side the first leg goes (left on a tie).
    let left = nalgebra::Vector2::new(-h.y, h.x);
    let side = if leg.dot(&left) >= 0.0 { 1.0 } else { -1.0 };
    let across = (2.0 * width).max(2.0 * radius) + radius;
    let ahead = 2.0 * radius;
    for s in [side, -side] {
        let n = left * s;
        for scale in [1.0, 1.5, 0.75] {
            let w1 = a + h * (ahead * scale);
            let w2 = w1 + n * (across * scale);
            if map.segment_is_free(a, w1, clearance)
                && map.segment_is_free(w1, w2, clearance)
                && map.segment_is_free(w2, p1, clearance)
            {
                path.splice(1..1, [w1, w2]);
                return;
            }
        }
    }
}

/// Length of a polyline, metres.
fn polyline_m(points: &[nalgebra::Point2<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Search and smoothing at one clearance (plus the slack), with the formation's radius floor
/// first and, where that cannot be smoothed, the robots' own (they narrow where the path turns
/// tighter, section 5).
struct Attempt {
    opts: PlanOptions,
    floor: f64,
    robot_floor: f64,
    /// The formation's half width, `max (|q| + radius) + margin`, metres.
    width: f64,
}

impl Attempt {
    fn new(formation: &Formation, opts: &FormationOptions, clearance: f64) -> Self {
        let mut ref_opts: PlanOptions = opts.reference;
        ref_opts.smooth.clearance_m = clearance + REFERENCE_SLACK_M;
        let robot_floor = ref_opts.smooth.min_turning_radius_m;
        let floor = formation_radius_floor(robot_floor, formation.max_abs_q_m(), opts.margin_m);
        ref_opts.smooth.min_turning_radius_m = floor;
        ref_opts.smooth.turning_radius_m = ref_opts.smooth.turning_radius_m.max(floor);
        let width = formation
            .robots()
            .iter()
            .map(|r| r.q_m.abs() + r.radius_m)
            .fold(0.0, f64::max)
            + opts.margin_m;
        Attempt {
            opts: ref_opts,
            floor,
            robot_floor,
            width,
        }
    }

    fn plan(
        &self,
        ws: &mut PlanWorkspace,
        map: &ObstacleMap,
        start: RouteEnd,
        goal: RouteEnd,
        route: &RouteOptions,
    ) -> Result<PlanStats, PlanError> {
        let searched = self.search(ws, map, start, goal, route)?;
        self.smooth_or_ring(ws, map, start, goal, route, searched)
    }

    fn search(
        &self,
        ws: &mut PlanWorkspace,
        map: &ObstacleMap,
        start: RouteEnd,
        goal: RouteEnd,
        route: &RouteOptions,
    ) -> Result<Searched, PlanError> {
        let searched = search_between(ws, map, start, goal, &self.opts, route)?;
        if let Some(heading) = start.heading_rad {
            turn_ahead(
                ws,
                map,
                heading,
                self.opts.smooth.turning_radius_m,
                self.width,
                self.opts.smooth.clearance_m,
            );
        }
        Ok(searched)
    }

    /// The smoothing at the formation's floor, then the robots' (the search does not depend on
    /// the turning radius: the same path is smoothed again).
    #[allow(clippy::too_many_arguments)]
    fn smooth(
        &self,
        ws: &mut PlanWorkspace,
        map: &ObstacleMap,
        start: RouteEnd,
        goal: RouteEnd,
        route: &RouteOptions,
        opts: &PlanOptions,
        searched: Searched,
    ) -> Result<PlanStats, PlanError> {
        match smooth_between(ws, map, start, goal, opts, route, searched) {
            Err(PlanError::SmoothingFailed { .. }) if self.floor > self.robot_floor => {
                let mut robot = *opts;
                robot.smooth.min_turning_radius_m = self.robot_floor;
                smooth_between(ws, map, start, goal, &robot, route, searched)
            }
            other => other,
        }
    }

    /// [`Attempt::smooth`] of the searched path; where it fails with a fast search, the ring's
    /// (`k = 4`) way-points, which lie on a coarser lattice off the corners, once more (counted).
    fn smooth_or_ring(
        &self,
        ws: &mut PlanWorkspace,
        map: &ObstacleMap,
        start: RouteEnd,
        goal: RouteEnd,
        route: &RouteOptions,
        searched: Searched,
    ) -> Result<PlanStats, PlanError> {
        match self.smooth(ws, map, start, goal, route, &self.opts, searched) {
            Err(PlanError::SmoothingFailed { .. })
                if self.opts.search.children != Children::Ring =>
            {
                let mut ring = self.opts;
                ring.search.children = Children::Ring;
                let searched = search_between(ws, map, start, goal, &ring, route)?;
                let mut stats = self.smooth(ws, map, start, goal, route, &ring, searched)?;
                stats.ring_retries += 1;
                Ok(stats)
            }
            other => other,
        }
    }
}
