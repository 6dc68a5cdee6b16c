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
