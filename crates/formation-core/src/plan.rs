//! One call from a start pose to a goal pose: loose A*, Algorithm 1, Algorithm 2 and the speed
//! law (DESIGN.md section 1, the pipeline up to the reference trajectory).

mod reach;

/// Shared with the search index (64 bytes of 0 or 1 to a word).
pub(crate) use reach::pack_bits;

use crate::error::PlanError;
use crate::obstacles::ObstacleMap;
use crate::search::{search, Children, SearchOptions, SearchStats, SearchWorkspace};
use crate::smooth::{smooth_waypoints, smooth_waypoints_cc, Pose, SmoothOptions, SmoothStats};
use crate::trajectory::{ReferenceTrajectory, SpeedLaw};

/// Pieces a [`PlanWorkspace`] holds without allocating: paths of up to 2047 way-points.
pub const PLAN_PIECE_CAPACITY: usize = 4096;

/// Options of [`plan_reference`]. The search clearance is the smoothing clearance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanOptions {
    /// The loose A*; its `clearance_m` is replaced by `smooth.clearance_m` and its start heading
    /// by the start pose's.
    pub search: SearchOptions,
    /// Algorithm 2, with the clearance used by every stage.
    pub smooth: SmoothOptions,
    /// The speed law of the reference.
    pub speed: SpeedLaw,
}

/// Statistics of every stage of one [`plan_reference`] call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStats {
    /// The loose A*.
    pub search: SearchStats,
    /// Way-points after the search.
    pub waypoints_searched: usize,
    /// Way-points after Algorithm 1.
    pub waypoints_reduced: usize,
    /// Algorithm 2.
    pub smooth: SmoothStats,
    /// Length of the smoothed path, metres.
    pub length_m: f64,
    /// Duration of the reference trajectory, seconds.
    pub duration_s: f64,
    /// Times the reference was searched again with the ring policy ([`Children::Ring`]) because
    /// the path of the requested policy could not be smoothed (formations only; else 0).
    ///
    /// [`Children::Ring`]: crate::search::Children::Ring
    pub ring_retries: usize,
}

/// Everything a plan needs for one map size, reused across calls.
#[derive(Debug, Clone)]
pub struct PlanWorkspace {
    /// The search workspace (its path holds the way-points of the last plan).
    pub search: SearchWorkspace,
    trajectory: ReferenceTrajectory,
    /// A trajectory kept aside while another is tried ([`PlanWorkspace::stash_trajectory`]).
    spare: ReferenceTrajectory,
    reach: reach::Reach,
}

impl PlanWorkspace {
    /// Whether a path with `clearance_m` may join `a` and `b` for a search with `children`
    /// (false only when a flood fill of the clearance mask proves it cannot): a cheap test before
    /// a search that would fail. Only where that failure costs more than the flood: the lattice
    /// policies sweep the whole free space per `k`, and `Auto` and `Subgoal` would build a
    /// subgoal graph at that clearance first. A failing jump search costs less than the flood
    /// (its jump tables skip what the flood visits row by row; callgrind on a 512 x 512 map split
    /// by a 2 m door, a 4-robot diamond whose wide reference cannot pass: -11 % per plan without
    /// the flood), so for [`Children::Jps`] the search answers itself and this is `true`.
    pub(crate) fn may_connect(
        &mut self,
        map: &ObstacleMap,
        a: nalgebra::Point2<f64>,
        b: nalgebra::Point2<f64>,
        clearance_m: f64,
        children: Children,
    ) -> bool {
        children == Children::Jps || self.reach.may_connect(map, a, b, clearance_m)
    }

    /// Keeps the current trajectory aside (no copy: the buffers are swapped) so that another plan
    /// can be tried and [`PlanWorkspace::restore_trajectory`] bring it back.
    pub(crate) fn stash_trajectory(&mut self) {
        std::mem::swap(&mut self.trajectory, &mut self.spare);
    }

    /// Brings back the trajectory of the last [`PlanWorkspace::stash_trajectory`].
    pub(crate) fn restore_trajectory(&mut self) {
        std::mem::swap(&mut self.trajectory, &mut self.spare);
    }

    /// A workspace for maps of `width x height` cells.
    pub fn new(width: usize, height: usize) -> Result<Self, PlanError> {
        Ok(PlanWorkspace {
            search: SearchWorkspace::new(width, height)?,
            trajectory: ReferenceTrajectory::with_capacity(PLAN_PIECE_CAPACITY),
            spare: ReferenceTrajectory::with_capacity(PLAN_PIECE_CAPACITY),
            reach: reach::Reach::new(width, height),
        })
    }

    /// The reference trajectory of the last successful plan.
    pub fn trajectory(&self) -> &ReferenceTrajectory {
        &self.trajectory
    }

    /// The way-points (after Algorithm 1) of the last successful plan.
    pub fn waypoints(&self) -> &[nalgebra::Point2<f64>] {
        self.search.path()
    }
}

/// Plans a reference trajectory from `start` to `goal` (poses in metres and radians).
///
/// ```
/// use formation_core::prelude::*;
/// use formation_core::plan::{plan_reference, PlanOptions, PlanWorkspace};
/// use formation_core::smooth::Pose;
/// use nalgebra::Point2;
/// let mut cells = vec![false; 30 * 30];
/// for iy in 0..20 { cells[iy * 30 + 15] = true; } // a wall with a gap at the top
/// let grid = OccupancyGrid::new(30, 30, 0.5, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let mut ws = PlanWorkspace::new(30, 30).unwrap();
/// let mut opts = PlanOptions::default();
/// opts.smooth.clearance_m = 0.3;
/// let stats = plan_reference(&mut ws, &map, Pose::new(2.0, 2.0, 0.0), Pose::new(13.0, 2.0, -1.57),
///                            &opts).unwrap();
/// let traj = ws.trajectory();
/// assert!(stats.length_m > 11.0 && traj.duration_s() > 0.0);
/// let end = traj.pose_at(traj.duration_s());
/// assert!((end.position - Point2::new(13.0, 2.0)).norm() < 1e-9);
/// ```
pub fn plan_reference(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    start: Pose,
    goal: Pose,
    opts: &PlanOptions,
) -> Result<PlanStats, PlanError> {
    opts.smooth.validate()?;
    let search_opts = SearchOptions {
        clearance_m: opts.smooth.clearance_m,
        start_heading_rad: Some(start.heading_rad),
        ..opts.search
    };
    let search_stats = search(
        &mut ws.search,
        map,
        start.position,
        goal.position,
        &search_opts,
    )?;
    let waypoints_searched = ws.search.path().len();
    ws.search.reduce_path(map, opts.smooth.clearance_m)?;
    let path = ws.trajectory.path_mut();
    let smooth = smooth_waypoints(
        map,
        ws.search.path(),
        start.heading_rad,
        goal.heading_rad,
        &opts.smooth,
        path.pieces_mut(),
    )?;
    path.recompute();
    finish(ws, opts, search_stats, waypoints_searched, smooth)
}

/// One end of a route: a position and, optionally, a heading. `heading_rad: None` means "along
/// the first leg of the path" at the start and "along the last leg" at the goal.
///
/// ```
/// use formation_core::plan::RouteEnd;
/// use formation_core::smooth::Pose;
/// let e: RouteEnd = Pose::new(1.0, 2.0, 0.5).into();
/// assert_eq!(e, RouteEnd { x_m: 1.0, y_m: 2.0, heading_rad: Some(0.5) });
/// assert_eq!(RouteEnd::free(1.0, 2.0).heading_rad, None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteEnd {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading, radians; `None`: along the path.
    pub heading_rad: Option<f64>,
}

impl RouteEnd {
    /// A route end without a heading.
    pub fn free(x_m: f64, y_m: f64) -> Self {
        RouteEnd {
            x_m,
            y_m,
            heading_rad: None,
        }
    }

    /// The position.
    pub fn position(&self) -> nalgebra::Point2<f64> {
        nalgebra::Point2::new(self.x_m, self.y_m)
    }
}

impl From<Pose> for RouteEnd {
    fn from(p: Pose) -> Self {
        RouteEnd {
            x_m: p.position.x,
            y_m: p.position.y,
            heading_rad: Some(p.heading_rad),
        }
    }
}

/// How the way-points are smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Smoothing {
    /// The paper's Algorithm 2: arcs and lines (curvature jumps at every joint).
    Paper,
    /// Continuous curvature: clothoid-arc-clothoid turns ([`crate::smooth::smooth_waypoints_cc`]).
    #[default]
    ContinuousCurvature,
}

/// Options of [`plan_reference_between`] beyond [`PlanOptions`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteOptions {
    /// The smoothing.
    pub smoothing: Smoothing,
    /// Sharpness `dK/ds` of the clothoids, 1/m^2 (continuous curvature only).
    pub sharpness_per_m2: f64,
    /// Extra clearance of the search and Algorithm 1 beyond the smoothing clearance, metres: room
    /// for the turns to leave the polyline. If the search fails with it, it runs again without.
    pub extra_search_margin_m: f64,
}

/// [`plan_reference`] between two [`RouteEnd`]s with the smoothing of `route`; the heading a free
/// end takes is the first (last) leg's. Returns the statistics.
///
/// Errors: as [`plan_reference`]; [`PlanError::StartIsGoal`] when start and goal coincide.
pub fn plan_reference_between(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &PlanOptions,
    route: &RouteOptions,
) -> Result<PlanStats, PlanError> {
    let searched = search_between(ws, map, start, goal, opts, route)?;
    smooth_between(ws, map, start, goal, opts, route, searched)
}

/// What [`search_between`] found: its statistics and the waypoint count before reduction (the
/// reduced path stays in the workspace).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Searched {
    stats: SearchStats,
    waypoints_searched: usize,
}

/// The speed law on the smoothed path in `ws`, and the statistics of the plan.
fn finish(
    ws: &mut PlanWorkspace,
    opts: &PlanOptions,
    search: SearchStats,
    waypoints_searched: usize,
    smooth: SmoothStats,
) -> Result<PlanStats, PlanError> {
    ws.trajectory.compute_profile(opts.speed)?;
    Ok(PlanStats {
        search,
        waypoints_searched,
        waypoints_reduced: ws.search.path().len(),
        smooth,
        length_m: ws.trajectory.path().length_m(),
        duration_s: ws.trajectory.duration_s(),
        ring_retries: 0,
    })
}

/// The first half of [`plan_reference_between`]: checks, the search (with the extra margin
/// first) and Algorithm 1.
pub(crate) fn search_between(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &PlanOptions,
    route: &RouteOptions,
) -> Result<Searched, PlanError> {
    opts.smooth.validate()?;
    crate::error::check_non_negative("extra_search_margin_m", route.extra_search_margin_m)?;
    if start.position() == goal.position() {
        return Err(PlanError::StartIsGoal {
            x_m: start.x_m,
            y_m: start.y_m,
        });
    }
    let clearance = opts.smooth.clearance_m;
    let mut extra = route.extra_search_margin_m;
    // A failed lattice search costs a sweep of the whole free space per `k`: skip the one with
    // the extra margin where a flood fill proves it would fail (the outcome is the same, see
    // `reach`; `may_connect` says which policies it pays for).
    let (a, b) = (start.position(), goal.position());
    if extra > 0.0 && !ws.may_connect(map, a, b, clearance + extra, opts.search.children) {
        extra = 0.0;
    }
    let search_stats = loop {
        let search_opts = SearchOptions {
            clearance_m: clearance + extra,
            start_heading_rad: start.heading_rad,
            // The search with the extra margin falls back to the one without it, not to a
            // lattice sweep of the whole free space.
            lattice_fallback: opts.search.lattice_fallback && extra == 0.0,
            ..opts.search
        };
        match search(
            &mut ws.search,
            map,
            start.position(),
            goal.position(),
            &search_opts,
        ) {
            Ok(s) => break s,
            Err(_) if extra > 0.0 => extra = 0.0,
            Err(e) => return Err(e),
        }
    };
    let waypoints_searched = ws.search.path().len();
    ws.search.reduce_path(map, clearance + extra)?;
    Ok(Searched {
        stats: search_stats,
        waypoints_searched,
    })
}

/// The second half of [`plan_reference_between`]: smoothing and speed law on the reduced path
/// `searched` left in the workspace (a fallback re-smooths the same path without searching again).
pub(crate) fn smooth_between(
    ws: &mut PlanWorkspace,
    map: &ObstacleMap,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &PlanOptions,
    route: &RouteOptions,
    searched: Searched,
) -> Result<PlanStats, PlanError> {
    opts.smooth.validate()?;
    let Searched {
        stats: search_stats,
        waypoints_searched,
    } = searched;
    let wps = ws.search.path();
    let leg = |a: nalgebra::Point2<f64>, b: nalgebra::Point2<f64>| (b.y - a.y).atan2(b.x - a.x);
    let n = wps.len();
    let start_heading = match start.heading_rad {
        Some(h) => h,
        None if n >= 2 => leg(wps[0], wps[1]),
        None => 0.0,
    };
    let path = ws.trajectory.path_mut();
    let smooth = match route.smoothing {
        Smoothing::Paper => {
            let goal_heading = match goal.heading_rad {
                Some(h) => h,
                None if n >= 2 => leg(wps[n - 2], wps[n - 1]),
                None => 0.0,
            };
            smooth_waypoints(
                map,
                wps,
                start_heading,
                goal_heading,
                &opts.smooth,
                path.pieces_mut(),
            )?
        }
        Smoothing::ContinuousCurvature => {
            smooth_waypoints_cc(
                map,
                wps,
                start_heading,
                goal.heading_rad,
                route.sharpness_per_m2,
                &opts.smooth,
                path.pieces_mut(),
            )?
            .0
        }
    };
    path.recompute();
    finish(ws, opts, search_stats, waypoints_searched, smooth)
}
