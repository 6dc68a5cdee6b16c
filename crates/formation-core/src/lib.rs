//! `formation-core`: planning and control of mobile-robot formations on grid maps.
//!
//! An implementation of Ngo, Nguyen and Ha, "Integration of Planning and Control in Robotic
//! Formations" (ACRA 2005). The design, with the math the paper's text lost, is `DESIGN.md` of the
//! project; each module names the section it implements.
//!
//! - [`grid`]: the occupancy grid (section 2); [`io`]: Moving AI and ROS loaders.
//! - [`obstacles`]: exact clearance queries for segments (section 2).
//! - [`search`]: the loose A* (section 3); [`reduce`]: Algorithm 1 (section 4).
//! - [`smooth`]: pieces, the Case-1 and CSC primitives, Algorithm 2 (section 5).
//! - [`trajectory`]: the reference path and its speed law (section 6).
//! - [`plan`]: the whole pipeline from a start pose to a goal pose.
//! - [`formation`]: formations, their trajectories and reshaping (sections 7 and 8).
//! - [`batch`]: many routes over a thread pool (section 12).
//!
//! ```
//! use formation_core::prelude::*;
//! use nalgebra::Point2;
//! let grid = OccupancyGrid::new(8, 8, 0.5, Point2::origin(), &[false; 64]).unwrap();
//! let map = ObstacleMap::new(&grid);
//! let mut ws = SearchWorkspace::new(8, 8).unwrap();
//! let opts = SearchOptions { clearance_m: 0.2, ..SearchOptions::default() };
//! search(&mut ws, &map, Point2::new(0.25, 0.25), Point2::new(3.75, 3.75), &opts).unwrap();
//! ws.reduce_path(&map, opts.clearance_m).unwrap();
//! assert_eq!(ws.path().len(), 2); // open map: one straight segment
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod batch;
pub mod error;
pub mod formation;
pub mod grid;
pub mod io;
pub mod obstacles;
pub mod plan;
pub mod reduce;
pub mod replay;
pub mod scenarios;
pub mod search;
pub mod smooth;
#[cfg(test)]
mod test_rng;
pub mod trajectory;

pub use error::{Endpoint, PlanError};
/// The math types of the public API, re-exported so callers use the same nalgebra version.
pub use nalgebra;

/// The types most programs need.
pub mod prelude {
    pub use crate::batch::{plan_batch, search_batch, SearchResult};
    pub use crate::error::{Endpoint, PlanError};
    pub use crate::formation::{plan_formation, Formation, FormationOptions, FormationPlan, Shape};
    pub use crate::grid::OccupancyGrid;
    pub use crate::io::load_map;
    pub use crate::obstacles::ObstacleMap;
    pub use crate::plan::{plan_reference, PlanOptions, PlanStats, PlanWorkspace};
    pub use crate::reduce::{polyline_length, reduce_waypoints};
    pub use crate::replay::{replay, replay_plan, ReplayReport};
    pub use crate::search::{
        search, search_with_index, Children, Heuristic, PrepareStats, SearchIndex, SearchOptions,
        SearchStats, SearchWorkspace,
    };
    pub use crate::smooth::{Piece, Pose, SmoothOptions};
    pub use crate::trajectory::{ReferencePath, ReferenceTrajectory, SpeedLaw, SpeedLimits};
}
