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
//! only if its length is at most [`WIDE_DETOUR_FACTOR`] times the narrow path's, which is then
//! searched too.

use super::planner::FormationOptions;
use super::shape::Formation;
use crate::error::PlanError;
use crate::obstacles::ObstacleMap;
use crate::plan::{search_between, smooth_between, PlanOptions, PlanStats, PlanWorkspace};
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
    if opts.wide_reference
        && wide > ref_clearance + 1e-9
        && ws.may_connect(map, start.position(), goal.position(), wide)
    {
        if let Ok(stats) = plan_at(ws, map, formation, start, goal, opts, route, wide) {
            let wide_length = stats.length_m;
            // Only keep it if the narrow reference is not much shorter; no narrow path is
            // shorter than the straight line.
            let straight = (goal.position() - start.position()).norm();
            if wide_length <= WIDE_DETOUR_FACTOR * straight {
                return Ok(stats);
            }
            match plan_at(ws, map, formation, start, goal, opts, route, ref_clearance) {
                Ok(narrow) if wide_length > WIDE_DETOUR_FACTOR * narrow.length_m => {
                    return Ok(narrow)
                }
                // Re-plan the wide one into the workspace (the narrow attempt overwrote it).
                _ => return plan_at(ws, map, formation, start, goal, opts, route, wide),
            }
        }
    }
    plan_at(ws, map, formation, start, goal, opts, route, ref_clearance)
}

/// Search and smoothing at `clearance` (plus the slack), with the formation's radius floor first
/// and, where that cannot be smoothed, the robots' own (they narrow where the path turns
/// tighter, section 5).
#[allow(clippy::too_many_arguments)]
fn plan_at(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &FormationOptions,
    route: &RouteOptions,
    clearance: f64,
) -> Result<PlanStats, PlanError> {
    let mut ref_opts: PlanOptions = opts.reference;
    ref_opts.smooth.clearance_m = clearance + REFERENCE_SLACK_M;
    let robot_floor = ref_opts.smooth.min_turning_radius_m;
    let floor = formation_radius_floor(robot_floor, formation.max_abs_q_m(), opts.margin_m);
    ref_opts.smooth.min_turning_radius_m = floor;
    ref_opts.smooth.turning_radius_m = ref_opts.smooth.turning_radius_m.max(floor);
    // The search does not depend on the turning radius: the fallback re-smooths the same path.
    let smooth = |ws: &mut PlanWorkspace, searched, ref_opts: &mut PlanOptions| {
        ref_opts.smooth.min_turning_radius_m = floor;
        match smooth_between(ws, map, start, goal, ref_opts, route, searched) {
            Err(PlanError::SmoothingFailed { .. }) if floor > robot_floor => {
                ref_opts.smooth.min_turning_radius_m = robot_floor;
                smooth_between(ws, map, start, goal, ref_opts, route, searched)
            }
            other => other,
        }
    };
    let searched = search_between(ws, map, start, goal, &ref_opts, route)?;
    match smooth(ws, searched, &mut ref_opts) {
        // A fast search's way-points may sit where no turn fits; the ring's (`k = 4`) way-points
        // lie on a coarser lattice off the corners: search once more with it (counted).
        Err(PlanError::SmoothingFailed { .. }) if ref_opts.search.children != Children::Ring => {
            ref_opts.search.children = Children::Ring;
            let searched = search_between(ws, map, start, goal, &ref_opts, route)?;
            let mut stats = smooth(ws, searched, &mut ref_opts)?;
            stats.ring_retries += 1;
            Ok(stats)
        }
        other => other,
    }
}
