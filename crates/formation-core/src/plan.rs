//! One call from a start pose to a goal pose: loose A*, Algorithm 1, Algorithm 2 and the speed
//! law (DESIGN.md section 1, the pipeline up to the reference trajectory).

use crate::error::PlanError;
use crate::obstacles::ObstacleMap;
use crate::search::{search, SearchOptions, SearchStats, SearchWorkspace};
use crate::smooth::{smooth_waypoints, Pose, SmoothOptions, SmoothStats};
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
}

/// Everything a plan needs for one map size, reused across calls.
#[derive(Debug, Clone)]
pub struct PlanWorkspace {
    /// The search workspace (its path holds the way-points of the last plan).
    pub search: SearchWorkspace,
    trajectory: ReferenceTrajectory,
}

impl PlanWorkspace {
    /// A workspace for maps of `width x height` cells.
    pub fn new(width: usize, height: usize) -> Result<Self, PlanError> {
        Ok(PlanWorkspace {
            search: SearchWorkspace::new(width, height)?,
            trajectory: ReferenceTrajectory::with_capacity(PLAN_PIECE_CAPACITY),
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
    ws.trajectory.compute_profile(opts.speed)?;
    Ok(PlanStats {
        search: search_stats,
        waypoints_searched,
        waypoints_reduced: ws.search.path().len(),
        smooth,
        length_m: ws.trajectory.path().length_m(),
        duration_s: ws.trajectory.duration_s(),
    })
}
