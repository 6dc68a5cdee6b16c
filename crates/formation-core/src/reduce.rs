//! Algorithm 1: way-point reduction by string pulling (DESIGN.md section 4, our definition).
//!
//! One forward sweep: keep the start as the anchor; walk the way-points in order and, as long as
//! the segment from the anchor to the next way-point is visible (exactly collision-free with the
//! clearance), skip the current one; when it is not, keep the current way-point as the new anchor.
//! Each way-point is tested once, so a path of `n` way-points costs at most `n - 2` segment tests
//! (the old backward scan from the goal cost up to `n^2 / 2`). By the triangle inequality the
//! result is never longer than the input, and every segment it adds was tested.

use crate::error::{check_non_negative, PlanError};
use crate::obstacles::ObstacleMap;
use nalgebra::Point2;

/// Reduces `path` in place and returns how many way-points were removed. Allocates nothing.
///
/// Every segment of the result is either one that was tested free here or a segment of the input
/// (kept where the next way-point is not visible from the anchor), so a collision-free input stays
/// collision-free. At most `n - 2` segment tests for `n` way-points.
///
/// Errors: [`PlanError::InvalidParameter`] for a negative or non-finite clearance.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap, reduce::reduce_waypoints};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &[false; 100]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let mut path = vec![Point2::new(0.5, 0.5), Point2::new(1.5, 1.5), Point2::new(2.5, 1.5),
///                     Point2::new(5.5, 5.5)];
/// let removed = reduce_waypoints(&map, 0.0, &mut path).unwrap();
/// assert_eq!(removed, 2);
/// assert_eq!(path, vec![Point2::new(0.5, 0.5), Point2::new(5.5, 5.5)]);
/// ```
pub fn reduce_waypoints(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
) -> Result<usize, PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    let n = path.len();
    if n <= 2 {
        return Ok(0);
    }
    // Kept way-point number m goes to slot m <= its index, so reads (always ahead of the write
    // slot) never see an overwritten slot.
    let mut write = 1;
    let mut anchor = path[0];
    for i in 1..n - 1 {
        // Way-point i can be skipped if the anchor sees way-point i + 1 directly.
        if !map.segment_is_free(anchor, path[i + 1], clearance_m) {
            anchor = path[i];
            path[write] = anchor;
            write += 1;
        }
    }
    path[write] = path[n - 1];
    write += 1;
    path.truncate(write);
    Ok(n - write)
}

/// Length of a polyline, metres.
///
/// ```
/// use formation_core::reduce::polyline_length;
/// use nalgebra::Point2;
/// let l = polyline_length(&[Point2::new(0.0, 0.0), Point2::new(3.0, 4.0), Point2::new(3.0, 5.0)]);
/// assert_eq!(l, 6.0);
/// ```
pub fn polyline_length(path: &[Point2<f64>]) -> f64 {
    path.windows(2).map(|s| (s[1] - s[0]).norm()).sum()
}
