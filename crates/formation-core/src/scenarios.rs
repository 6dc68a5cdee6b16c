//! The paper's two scenarios (DESIGN.md section 10, Figs. 6-13), on maps defined here, so that the
//! `corridor` example, the tests and the benchmarks use the same ones.
//!
//! Three robots of radius 0.15 m in a wedge with 0.6 m spacing (R1 the leader and reference point,
//! R2 behind on the left with the higher priority, R3 behind on the right), on a 12 m x 6 m map of
//! 0.05 m cells, from (1.5, 3.0) heading east to (10.5, 3.0) heading east.
//! - A: a wall across the map at x in [5, 7] m with a corridor 0.5 m wide: one robot wide, so the
//!   wedge becomes a column and a wedge again.
//! - B: walls at y >= 3.4 m and y <= 2.15 m over x in [5, 7] m: 1.25 m, narrower than the wedge's
//!   1.5 m, and only R2's side comes closer than its offset allows, so only R2 narrows.

use crate::formation::{Formation, FormationOptions, Shape};
use crate::grid::OccupancyGrid;
use crate::smooth::Pose;
use crate::trajectory::SpeedLimits;
use nalgebra::Point2;

/// Which of the paper's scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperScenario {
    /// The one-robot-wide corridor (column).
    A,
    /// The corridor narrower than the wedge (only R2 narrows).
    B,
}

/// Everything a scenario needs.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Its label (`A`, `B`).
    pub name: &'static str,
    /// The map.
    pub grid: OccupancyGrid,
    /// The formation.
    pub formation: Formation,
    /// Start pose of the reference point.
    pub start: Pose,
    /// Goal pose of the reference point.
    pub goal: Pose,
    /// Planning options.
    pub options: FormationOptions,
}

const RES_M: f64 = 0.05;
const W_M: f64 = 12.0;
const H_M: f64 = 6.0;

/// Limits of the paper's robots (small differential-drive robots).
pub fn paper_limits() -> SpeedLimits {
    SpeedLimits {
        v_max_mps: 0.5,
        omega_max_radps: 1.5,
        a_max_mps2: 0.5,
    }
}

/// Builds scenario `which`.
///
/// ```
/// use formation_core::scenarios::{paper_scenario, PaperScenario};
/// let s = paper_scenario(PaperScenario::A);
/// assert_eq!(s.formation.robots().len(), 3);
/// assert!(s.grid.is_occupied(120, 20)); // inside the wall at (6.0, 1.0) m
/// assert!(!s.grid.is_occupied(120, 60)); // the corridor at (6.0, 3.0) m
/// ```
pub fn paper_scenario(which: PaperScenario) -> Scenario {
    let (w, h) = ((W_M / RES_M) as usize, (H_M / RES_M) as usize);
    let mut cells = vec![false; w * h];
    for iy in 0..h {
        for ix in 0..w {
            let c = Point2::new((ix as f64 + 0.5) * RES_M, (iy as f64 + 0.5) * RES_M);
            let in_block = c.x > 5.0 && c.x < 7.0;
            let occupied = match which {
                PaperScenario::A => in_block && (c.y - 3.0).abs() > 0.25,
                PaperScenario::B => in_block && (c.y > 3.4 || c.y < 2.15),
            };
            cells[iy * w + ix] = occupied;
        }
    }
    let grid = OccupancyGrid::new(w, h, RES_M, Point2::origin(), &cells).expect("valid map");
    let formation =
        Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).expect("valid formation");
    let mut options = FormationOptions::default();
    options.reference.smooth.turning_radius_m = 1.0;
    options.reference.smooth.min_turning_radius_m = 0.1;
    Scenario {
        name: match which {
            PaperScenario::A => "A",
            PaperScenario::B => "B",
        },
        grid,
        formation,
        start: Pose::new(1.5, 3.0, 0.0),
        goal: Pose::new(10.5, 3.0, 0.0),
        options,
    }
}

/// Distance from a route's start and goal to the nearest blocked cell, metres: "open space" in the
/// routes of [`open_space_routes`].
pub const OPEN_SPACE_M: f64 = 2.5;

/// Up to `count` routes on `map`, drawn deterministically from `seed`: start and goal at cell
/// centres with no blocked cell within `open_space_m` (the issue's routes use [`OPEN_SPACE_M`]), at least `min_length_m` apart, headings
/// along the straight line from start to goal. Whether a route is drivable is not checked here
/// (callers plan a single robot first). Returns fewer routes when the map has too little open
/// space (a maze of one-cell corridors has none).
///
/// ```
/// use formation_core::grid::OccupancyGrid;
/// use formation_core::obstacles::ObstacleMap;
/// use formation_core::scenarios::{open_space_routes, OPEN_SPACE_M};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(40, 40, 1.0, Point2::origin(), &[false; 1600]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let routes = open_space_routes(&map, 3, 1, 10.0, OPEN_SPACE_M);
/// assert_eq!(routes.len(), 3);
/// for (a, b) in &routes {
///     assert!((a.position - b.position).norm() >= 10.0);
///     assert!(map.point_is_free(a.position, 2.5) && map.point_is_free(b.position, 2.5));
/// }
/// assert_eq!(routes, open_space_routes(&map, 3, 1, 10.0, OPEN_SPACE_M)); // deterministic
/// ```
pub fn open_space_routes(
    map: &crate::obstacles::ObstacleMap,
    count: usize,
    seed: u64,
    min_length_m: f64,
    open_space_m: f64,
) -> Vec<(Pose, Pose)> {
    let grid = map.grid();
    let open: Vec<Point2<f64>> = (0..grid.height())
        .flat_map(|iy| (0..grid.width()).map(move |ix| (ix, iy)))
        .map(|(ix, iy)| grid.cell_center(ix, iy))
        .filter(|&c| map.point_is_free(c, open_space_m))
        .collect();
    let mut state = seed;
    // SplitMix64, so the routes are the same on every machine.
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut routes = Vec::new();
    if open.len() < 2 {
        return routes;
    }
    for _ in 0..count * 50 {
        if routes.len() == count {
            break;
        }
        let a = open[(next() % open.len() as u64) as usize];
        let b = open[(next() % open.len() as u64) as usize];
        let d = b - a;
        if d.norm() < min_length_m {
            continue;
        }
        let heading = d.y.atan2(d.x);
        routes.push((Pose::new(a.x, a.y, heading), Pose::new(b.x, b.y, heading)));
    }
    routes
}
