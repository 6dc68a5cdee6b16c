//! Helpers shared by the integration tests: the shared data, seeded randomness, and an exact
//! collision oracle that shares no code with the planner (it asks parry2d-f64).
#![allow(dead_code)]

use formation_core::grid::OccupancyGrid;
use nalgebra::Point2;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::shape::{Cuboid, Segment};
use std::path::PathBuf;

/// `../shared/data` beside the checkout, where CI and the sessions keep the benchmark maps.
pub fn shared_data() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    assert!(
        p.is_dir(),
        "the shared data folder {} is missing: these tests read the Moving AI and ROS maps there",
        p.display()
    );
    p
}

/// A small deterministic generator (SplitMix64), so failures reproduce from the seed.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// A random grid with obstacle density `density`.
pub fn random_grid(rng: &mut Rng, w: usize, h: usize, density: f64, res: f64) -> OccupancyGrid {
    let cells: Vec<bool> = (0..w * h).map(|_| rng.unit() < density).collect();
    OccupancyGrid::new(
        w,
        h,
        res,
        Point2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)),
        &cells,
    )
    .unwrap()
}

/// Exact distance (metres) from segment `a`-`b` to the nearest occupied square of `grid`, outside
/// squares included, looking only within `reach_m` of the segment (returns `f64::INFINITY` when
/// nothing is that close). Computed by parry2d-f64, one square at a time.
pub fn oracle_distance(grid: &OccupancyGrid, a: Point2<f64>, b: Point2<f64>, reach_m: f64) -> f64 {
    let res = grid.resolution_m();
    let o = grid.origin();
    let seg = Segment::new(Vector::new(a.x, a.y), Vector::new(b.x, b.y));
    let cube = Cuboid::new(Vector::new(res / 2.0, res / 2.0));
    let cell = |v: f64, o: f64| ((v - o) / res).floor() as i64;
    let (x0, x1) = (
        cell(a.x.min(b.x) - reach_m, o.x) - 1,
        cell(a.x.max(b.x) + reach_m, o.x) + 1,
    );
    let (y0, y1) = (
        cell(a.y.min(b.y) - reach_m, o.y) - 1,
        cell(a.y.max(b.y) + reach_m, o.y) + 1,
    );
    let mut best = f64::INFINITY;
    for iy in y0..=y1 {
        for ix in x0..=x1 {
            if !grid.is_occupied(ix, iy) {
                continue;
            }
            let c = Pose::translation(o.x + (ix as f64 + 0.5) * res, o.y + (iy as f64 + 0.5) * res);
            let d = parry2d_f64::query::distance(&Pose::IDENTITY, &seg, &c, &cube)
                .unwrap()
                .distance;
            best = best.min(d);
        }
    }
    best
}

/// The oracle's verdict: a disc of radius `clearance_m` swept along `a`-`b` stays strictly clear
/// of every occupied square.
pub fn oracle_free(grid: &OccupancyGrid, a: Point2<f64>, b: Point2<f64>, clearance_m: f64) -> bool {
    oracle_distance(grid, a, b, clearance_m + grid.resolution_m()) > clearance_m
}

/// Every segment of `path` passes the oracle.
pub fn path_is_oracle_free(grid: &OccupancyGrid, path: &[Point2<f64>], clearance_m: f64) -> bool {
    path.windows(2)
        .all(|s| oracle_free(grid, s[0], s[1], clearance_m))
}
