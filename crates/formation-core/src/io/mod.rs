//! Map and scenario loaders (DESIGN.md section 2).

pub mod movingai;
pub mod ros;

use crate::error::PlanError;
use crate::grid::OccupancyGrid;
use std::path::Path;

/// Loads a map by its extension: `.map` is Moving AI, `.yaml` or `.yml` is ROS map_server.
///
/// ```
/// let e = formation_core::io::load_map("plan.txt").unwrap_err();
/// assert!(e.to_string().contains("unknown map format"));
/// ```
pub fn load_map(path: impl AsRef<Path>) -> Result<OccupancyGrid, PlanError> {
    let path = path.as_ref();
    match path.extension().and_then(|e| e.to_str()) {
        Some("map") => movingai::load_map(path),
        Some("yaml" | "yml") => ros::load_map(path),
        _ => Err(PlanError::map_file(
            path.display().to_string(),
            "file",
            "unknown map format: expected a Moving AI `.map` or a ROS `.yaml`",
        )),
    }
}
