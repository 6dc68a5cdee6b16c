//! Exact clearance queries: does a disc of radius `clearance_m` swept along a segment touch an
//! occupied cell? (DESIGN.md section 2.)
//!
//! "Touch" is the closed test: a segment is blocked when its distance to some occupied closed square
//! is `<= clearance_m`. With `clearance_m = 0` a segment through the corner shared by an occupied
//! square is blocked, which is the Moving AI rule (no corner cutting). Outside the map is occupied.
//!
//! How it is exact and fast:
//! - Broad phase: a walk over every cell whose closed square the segment meets (a supercover, in
//!   column or row strips, conservative by [`SLACK_CELLS`] so rounding never drops a touched cell).
//! - Per cell, the exact squared distance in cells from the cell's square to the nearest occupied
//!   square, precomputed once per map by an exact Euclidean distance transform (Felzenszwalb and
//!   Huttenlocher) of the occupancy dilated by one cell. A cell farther than the clearance from
//!   every obstacle is accepted without more work; an occupied cell rejects.
//! - Narrow phase, only for the cells in between: the exact distance from the segment to each
//!   occupied square within reach.

mod arc;
mod distance_transform;
mod geometry;
mod segment;

use crate::grid::OccupancyGrid;
use distance_transform::{radius_codes, square_distance_transform, RADIUS_OF_CODE};
use nalgebra::Point2;

/// Rounding slack of the supercover walk, in cells: a segment that passes within this distance of a
/// cell's square is treated as touching it. It only ever makes the test more conservative.
pub const SLACK_CELLS: f64 = 1e-6;

/// Sphere-tracing steps stop this far (cells) short of the free radius, to absorb rounding.
const SKIP_MARGIN_CELLS: f64 = 1e-6;
/// Below this free radius (cells) the walk switches to the exact cell-by-cell test. Radii are 0
/// or at least 1 (square distances between cells), so a cell one free cell from an obstacle is
/// skipped: with 1 here such cells (radius 1 less the margin) went to exact stretches, and the
/// open maps took 5-8 % more instructions per query (the seeds' open512-0; the other bench maps
/// within 0.3 %).
const MIN_SKIP_CELLS: f64 = 0.5;
/// Length (cells) of one exact stretch of the walk.
const EXACT_STRETCH_CELLS: f64 = 2.0;
/// Longest exact stretch (cells): consecutive exact stretches double up to it.
const MAX_EXACT_STRETCH_CELLS: f64 = 32.0;

/// With no clearance, a segment whose extent along its minor axis is at most this (cells) is
/// tested by runs alone, without sphere tracing: a line costs about 35 instructions, less than
/// the tracing's short steps and exact stretches beside obstacles (on the movingai example's
/// arena, 21 % fewer instructions for the whole query than with 6 cells). Past it, a long
/// segment across open space is cheaper traced (open512-0: 22 % fewer than with no bound).
const RUNS_ONLY_MINOR_CELLS: f64 = 64.0;

/// How far along a segment from its ends [`ObstacleMap::segment_blocked_at_ends`] looks for an
/// occupied cell, cells (plus the clearance): less than one cell, so from a way-point just off
/// a corner it lands in the cell that the corner belongs to.
const NEAR_STEP_CELLS: f64 = 0.9;

/// `floor` for values well inside the i64 range, without a libm call.
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
    }
}

/// `ceil` for values well inside the i64 range, without a libm call.
#[inline]
fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t + 1
    } else {
        t
    }
}

/// The obstacle model of one map: occupancy plus the exact square-to-square distance transform.
///
/// Build it once per map; every query borrows it immutably, so many threads may share one.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use nalgebra::Point2;
/// // 3 x 3 free map with the centre cell occupied, 1 m cells.
/// let mut cells = [false; 9];
/// cells[4] = true;
/// let grid = OccupancyGrid::new(3, 3, 1.0, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// // Along the bottom row: free with clearance 0.4 m, blocked with 0.5 m (it touches).
/// assert!(map.segment_is_free(Point2::new(0.5, 0.5), Point2::new(2.5, 0.5), 0.4));
/// assert!(!map.segment_is_free(Point2::new(0.5, 0.5), Point2::new(2.5, 0.5), 0.5));
/// // A diagonal through the occupied cell's corner is blocked even with no clearance.
/// assert!(!map.segment_is_free(Point2::new(0.5, 0.5), Point2::new(1.0, 1.0), 0.0));
/// ```
#[derive(Debug, Clone)]
pub struct ObstacleMap {
    grid: OccupancyGrid,
    /// Squared distance, in cells, from each cell's square to the nearest occupied square (0 for
    /// occupied cells and for cells touching one, the map border included).
    square_dist2: Vec<u32>,
    /// Per cell, `square_dist2`'s distance rounded down to a one-byte code
    /// ([`distance_transform::RADIUS_OF_CODE`]): what the segment walk reads.
    radius_code: Vec<u8>,
    /// Per cell, how many free cells start there going right (+x) along its row, 0 for an occupied
    /// cell, capped at [`RUN_CAP`] ("at least that many"): the no-clearance segment test settles a
    /// run of cells with one lookup.
    run_x: Vec<u8>,
    /// The same going up (+y) along the cell's column.
    run_y: Vec<u8>,
    /// Unique per [`ObstacleMap::new`] call (a clone keeps it: same content), so a search index
    /// can tell which map it was prepared for without hashing the cells.
    id: u64,
}

static NEXT_MAP_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl ObstacleMap {
    /// Builds the obstacle model of `grid` (one distance transform, O(cells)).
    pub fn new(grid: &OccupancyGrid) -> Self {
        let square_dist2 = square_distance_transform(grid);
        let radius_code = radius_codes(&square_dist2);
        let (run_x, run_y) = free_runs(grid);
        ObstacleMap {
            grid: grid.clone(),
            square_dist2,
            radius_code,
            run_x,
            run_y,
            id: NEXT_MAP_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// Identity of this model (see the field), for caches keyed by map.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    /// The map this model was built from.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Exact distance in metres from cell `(ix, iy)`'s square to the nearest occupied square or the
    /// map border (0 when they touch).
    pub fn cell_clearance_m(&self, ix: usize, iy: usize) -> f64 {
        let d2 = self.square_dist2[iy * self.grid.width() + ix];
        (d2 as f64).sqrt() * self.grid.resolution_m()
    }

    /// Whether a disc of radius `clearance_m` centred at `p` stays clear of every occupied square
    /// (touching counts as blocked).
    pub fn point_is_free(&self, p: Point2<f64>, clearance_m: f64) -> bool {
        // Every point of a cell is at least its free radius from all obstacles: past the
        // clearance (and the margin) the disc is free with no walk. Else the exact test.
        let (u, v) = self.grid.to_cell_units(p);
        let c = clearance_m / self.grid.resolution_m();
        let (w, h) = (self.grid.width() as f64, self.grid.height() as f64);
        // On the map (so truncating is flooring, and no far-off value is converted).
        if u >= 0.0 && u < w && v >= 0.0 && v < h && c >= 0.0 {
            if let Some(r) = self.free_radius_at(u as i64, v as i64) {
                if r - c - SKIP_MARGIN_CELLS > 0.0 {
                    return true;
                }
            }
        }
        self.segment_is_free(p, p, clearance_m)
    }

    /// A lower bound on the square distance of cell (ix, iy) in cells (within 1/4 cell below 32
    /// cells), `None` outside the map.
    #[inline]
    fn free_radius_at(&self, ix: i64, iy: i64) -> Option<f64> {
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        if ix < 0 || iy < 0 || ix >= w || iy >= h {
            return None;
        }
        Some(RADIUS_OF_CODE[self.radius_code[(iy * w + ix) as usize] as usize])
    }

    /// Squared square distance of cell (ix, iy), `None` outside the map.
    #[inline]
    fn dist2_at(&self, ix: i64, iy: i64) -> Option<u32> {
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        if ix < 0 || iy < 0 || ix >= w || iy >= h {
            return None;
        }
        Some(self.square_dist2[(iy * w + ix) as usize])
    }
}

/// Largest value of the free-run tables: a run of at least this many free cells.
const RUN_CAP: u8 = u8::MAX;

/// The free-run tables of `grid` (see [`ObstacleMap`]'s `run_x` and `run_y`), each one byte per
/// cell, built from the far end of every row and column back (the map border ends every run).
fn free_runs(grid: &OccupancyGrid) -> (Vec<u8>, Vec<u8>) {
    let (w, h) = (grid.width(), grid.height());
    let (mut run_x, mut run_y) = (vec![0u8; w * h], vec![0u8; w * h]);
    let next = |occupied: bool, after: u8| {
        if occupied {
            0
        } else {
            after.saturating_add(1)
        }
    };
    for iy in 0..h {
        let mut after = 0;
        for ix in (0..w).rev() {
            after = next(grid.is_occupied(ix as i64, iy as i64), after);
            run_x[iy * w + ix] = after;
        }
    }
    for ix in 0..w {
        let mut after = 0;
        for iy in (0..h).rev() {
            after = next(grid.is_occupied(ix as i64, iy as i64), after);
            run_y[iy * w + ix] = after;
        }
    }
    (run_x, run_y)
}

#[cfg(test)]
mod tests {
    use super::geometry::Seg;
    use super::segment::supercover;
    use super::*;

    fn brute_square_dist2(grid: &OccupancyGrid, ix: i64, iy: i64) -> i64 {
        let mut best = i64::MAX;
        for jy in -1..=grid.height() as i64 {
            for jx in -1..=grid.width() as i64 {
                if grid.is_occupied(jx, jy) {
                    let dx = ((ix - jx).abs() - 1).max(0);
                    let dy = ((iy - jy).abs() - 1).max(0);
                    best = best.min(dx * dx + dy * dy);
                }
            }
        }
        best
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let mut seed = 12345u64;
        for trial in 0..30 {
            let (w, h) = (3 + trial % 17, 2 + (trial * 7) % 19);
            let cells: Vec<bool> = (0..w * h)
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (seed >> 33) % 100 < 6
                })
                .collect();
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            for iy in 0..h {
                for ix in 0..w {
                    assert_eq!(
                        map.square_dist2[iy * w + ix] as i64,
                        brute_square_dist2(&grid, ix as i64, iy as i64),
                        "cell ({ix}, {iy}) of trial {trial}"
                    );
                }
            }
        }
    }

    /// The point test (with its shortcut through the free radius) answers as the brute-force
    /// distance to every occupied square and the outside does, away from the slack's band, on
    /// random maps, points (some on cell edges and corners) and clearances; it also agrees with
    /// the segment test of the point.
    #[test]
    fn point_test_agrees_with_brute_force() {
        let mut next = crate::test_rng::xorshift(0x9017_0003);
        let mut unit = || (next() % 1_000_000) as f64 / 1_000_000.0;
        let (mut free, mut blocked, mut shortcut) = (0, 0, 0);
        for trial in 0..30 {
            let (w, h) = (20 + trial % 7, 17 + trial % 5);
            let res = [1.0, 0.5, 0.05][trial % 3];
            let origin = Point2::new(-2.0 * trial as f64, 3.0);
            let density = [0.03, 0.1, 0.25][trial % 3];
            let cells: Vec<bool> = (0..w * h).map(|_| unit() < density).collect();
            let grid = OccupancyGrid::new(w, h, res, origin, &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            for k in 0..300 {
                let (mut u, mut v) = (unit() * w as f64, unit() * h as f64);
                if k % 5 == 0 {
                    (u, v) = (u.round(), v.round());
                } else if k % 5 == 1 {
                    u = u.round();
                }
                let c = [0.0, unit() * 0.6, unit() * 3.0][k % 3];
                let mut nearest = f64::INFINITY;
                for jy in -1..=h as i64 {
                    for jx in -1..=w as i64 {
                        if grid.is_occupied(jx, jy) {
                            let dx = (jx as f64 - u).max(u - (jx + 1) as f64).max(0.0);
                            let dy = (jy as f64 - v).max(v - (jy + 1) as f64).max(0.0);
                            nearest = nearest.min((dx * dx + dy * dy).sqrt());
                        }
                    }
                }
                let p = origin + nalgebra::Vector2::new(u, v) * res;
                let got = map.point_is_free(p, c * res);
                assert_eq!(got, map.segment_is_free(p, p, c * res), "{p} {c}");
                if (nearest - c).abs() < 1e-5 {
                    continue;
                }
                assert_eq!(got, nearest > c, "{p} {c} trial {trial}");
                let r = map.free_radius_at(floor_i64(u), floor_i64(v));
                shortcut += usize::from(r.is_some_and(|r| r - c - SKIP_MARGIN_CELLS > 0.0));
                if got {
                    free += 1;
                } else {
                    blocked += 1;
                }
            }
        }
        assert!(
            free > 1500 && blocked > 1500 && shortcut > 1000,
            "{free} free, {blocked} blocked, {shortcut} by the free radius"
        );
    }

    /// Ends off the map, on its border or far off (where a segment's length overflows) are
    /// blocked at once, with and without clearance, in either order, and the point test of a
    /// far-off point says so too (no overflow, no endless walk); a nearly flat segment inside the
    /// map still answers as the cell walk does.
    #[test]
    fn far_off_and_border_ends_are_blocked() {
        let grid = OccupancyGrid::new(20, 10, 1.0, Point2::origin(), &[false; 200]).unwrap();
        let map = ObstacleMap::new(&grid);
        let inner = Point2::new(0.5, 0.5);
        let far = [
            Point2::new(1e300, 0.5),
            Point2::new(-1e300, 0.5),
            Point2::new(1e300, 1e300),
            Point2::new(1e200, 300.0),
            Point2::new(-1e20, 0.5),
            Point2::new(0.0, 5.0),
            Point2::new(20.0, 5.0),
            Point2::new(3.0, 10.0),
        ];
        for p in far {
            for c in [0.0, 0.25] {
                assert!(!map.segment_is_free(inner, p, c), "{p} {c}");
                assert!(!map.segment_is_free(p, inner, c), "{p} {c}");
                assert!(!map.point_is_free(p, c), "{p} {c}");
            }
        }
        assert!(!map.segment_is_free(inner, Point2::new(1.5, 0.5), 1e300));
        assert!(!map.point_is_free(Point2::new(10.0, 5.0), 1e300));
        for db in [0.9e-6, 1.1e-6, 2e-6, 1e-5] {
            let seg = Seg {
                u0: 0.5,
                v0: 4.0,
                u1: 19.5,
                v1: 4.0 + db,
            };
            let walk = supercover(&seg, |ix, iy| !grid.is_occupied(ix, iy));
            assert_eq!(map.runs_are_free(&seg), walk, "{db}");
            assert!(walk);
        }
    }

    /// The run test answers as the cell-by-cell supercover walk does, on random maps and
    /// segments (short and long, shallow and steep, some leaving the map, some axis-parallel),
    /// with runs longer than the tables' cap.
    #[test]
    fn runs_agree_with_the_cell_walk() {
        let mut next = crate::test_rng::xorshift(0x5eed_0007);
        let mut unit = || (next() % 1_000_000) as f64 / 1_000_000.0;
        let (mut free, mut blocked) = (0, 0);
        for trial in 0..40 {
            let (w, h) = if trial % 4 == 0 { (600, 9) } else { (37, 29) };
            let density = [0.02, 0.1, 0.3][trial % 3];
            let cells: Vec<bool> = (0..w * h).map(|_| unit() < density).collect();
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            for k in 0..400 {
                let (u0, v0) = (unit() * w as f64, unit() * h as f64);
                let (mut u1, mut v1) = match k % 4 {
                    0 => (u0 + (unit() - 0.5) * 8.0, v0 + (unit() - 0.5) * 8.0),
                    1 => (u0, unit() * h as f64),
                    2 => (unit() * w as f64, v0),
                    _ => (
                        unit() * (w as f64 + 4.0) - 2.0,
                        unit() * (h as f64 + 4.0) - 2.0,
                    ),
                };
                if k % 7 == 0 {
                    // Through a grid point: the corner-touch case.
                    (u1, v1) = (u1.round(), v1.round());
                }
                let seg = Seg { u0, v0, u1, v1 };
                let walk = supercover(&seg, |ix, iy| !grid.is_occupied(ix, iy));
                assert_eq!(map.runs_are_free(&seg), walk, "{seg:?} on trial {trial}");
                if walk {
                    free += 1;
                } else {
                    blocked += 1;
                }
            }
        }
        assert!(
            free > 1000 && blocked > 1000,
            "{free} free, {blocked} blocked"
        );
    }

    /// Whether the segment between points on the half-cell lattice (`2 * p` integer, cell
    /// units) meets the open interior of an occupied square: exact, in integers. The segment is
    /// `p + t d`, `t` in `[0, 1]`; it meets the open square `(x, x + 1) x (y, y + 1)` when the
    /// open `t` intervals of both axes and `[0, 1]` share a point.
    fn crosses_an_interior_exactly(grid: &OccupancyGrid, p: (i64, i64), q: (i64, i64)) -> bool {
        // A fraction `n / d` with `d > 0`; `less(a, b)` is `a < b`.
        let less = |a: (i64, i64), b: (i64, i64)| a.0 * b.1 < b.0 * a.1;
        let open_interval = |p: i64, d: i64, lo: i64| -> Option<((i64, i64), (i64, i64))> {
            // Doubled units: the square's side is `lo..lo + 2`.
            if d == 0 {
                return (p > lo && p < lo + 2).then_some(((-1, 1), (2, 1)));
            }
            let (a, b) = (((lo - p) * d.signum()), ((lo + 2 - p) * d.signum()));
            let den = d.abs();
            Some(if a < b {
                ((a, den), (b, den))
            } else {
                ((b, den), (a, den))
            })
        };
        let (du, dv) = (q.0 - p.0, q.1 - p.1);
        for y in 0..grid.height() as i64 {
            for x in 0..grid.width() as i64 {
                if !grid.is_occupied(x, y) {
                    continue;
                }
                let (Some(iu), Some(iv)) =
                    (open_interval(p.0, du, 2 * x), open_interval(p.1, dv, 2 * y))
                else {
                    continue;
                };
                let lo = if less(iu.0, iv.0) { iv.0 } else { iu.0 };
                let hi = if less(iu.1, iv.1) { iu.1 } else { iv.1 };
                if less(lo, hi) && less(lo, (1, 1)) && less((0, 1), hi) {
                    return true;
                }
            }
        }
        false
    }

    /// The interior test answers as the exact integer oracle does on segments between cell
    /// centres and grid points (what the lower bound on the octile optimum tests), short and
    /// long (so both the run test and the tracing answer), through corners, along borders and
    /// diagonal pinches; and the ordinary segment test never passes one it blocks.
    #[test]
    fn interior_test_agrees_with_exact_rationals() {
        let mut next = crate::test_rng::xorshift(0x1e57_0b0d);
        let (mut free, mut blocked, mut touching) = (0, 0, 0);
        for trial in 0..24 {
            let (w, h) = if trial % 3 == 0 { (160, 120) } else { (31, 23) };
            let density = [0.03, 0.12, 0.3][trial % 3];
            let mut cells: Vec<bool> = (0..w * h)
                .map(|_| next() % 1000 < (density * 1000.0) as u64)
                .collect();
            if trial % 3 == 0 {
                // Solid blocks, some touching at corners only.
                for _ in 0..12 {
                    let (x0, y0) = (
                        (next() % (w as u64 - 20)) as usize,
                        (next() % (h as u64 - 20)) as usize,
                    );
                    let (bw, bh) = (4 + (next() % 14) as usize, 4 + (next() % 14) as usize);
                    for y in y0..y0 + bh {
                        for x in x0..x0 + bw {
                            cells[y * w + x] = true;
                        }
                    }
                    let (cx, cy) = (x0 + bw, y0 + bh);
                    if cx + 3 < w && cy + 3 < h {
                        cells[cy * w + cx] = true;
                    }
                }
            }
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            // Half-lattice points at least half a cell inside the map (doubled units).
            let mut point = || {
                let corner = next() % 2 == 0;
                let (x, y) = (1 + next() % (w as u64 - 1), 1 + next() % (h as u64 - 1));
                if corner {
                    (2 * x as i64, 2 * y as i64)
                } else {
                    (2 * x as i64 - 1, 2 * y as i64 - 1)
                }
            };
            for k in 0..300 {
                let p = point();
                let mut q = point();
                if k % 5 == 0 {
                    q.1 = p.1; // along a row (a border when both are grid points)
                } else if k % 5 == 1 {
                    let d = (q.0 - p.0).abs().min(2 * h as i64 - 2 - p.1);
                    q = (p.0 + d * (q.0 - p.0).signum(), p.1 + d); // a diagonal, through corners
                }
                let crosses = crosses_an_interior_exactly(&grid, p, q);
                let half = |p: (i64, i64)| (p.0 as f64 / 2.0, p.1 as f64 / 2.0);
                let (a, b) = (half(p), half(q));
                assert_eq!(
                    map.segment_misses_interiors(a, b),
                    !crosses,
                    "{a:?} {b:?} on trial {trial}"
                );
                let strict = map.segment_is_free(Point2::new(a.0, a.1), Point2::new(b.0, b.1), 0.0);
                assert!(!(strict && crosses), "{a:?} {b:?}");
                match (crosses, strict) {
                    (true, _) => blocked += 1,
                    (false, true) => free += 1,
                    (false, false) => touching += 1,
                }
            }
        }
        assert!(
            free > 500 && blocked > 500 && touching > 200,
            "{free} free, {blocked} blocked, {touching} touching"
        );
    }

    /// The quick proof of blockage at a segment's ends never calls a free segment blocked (the
    /// exact test is the oracle), and it does prove some, with and without clearance: random
    /// segments between points just off cell corners, as a pulled path's way-points are.
    #[test]
    fn blockage_at_ends_implies_blocked() {
        let mut next = crate::test_rng::xorshift(0x0bad_5eed);
        let (mut proved, mut blocked) = (0, 0);
        for trial in 0..30 {
            let (w, h) = (40, 30);
            let density = [0.05, 0.15, 0.3][trial % 3];
            let cells: Vec<bool> = (0..w * h)
                .map(|_| (next() % 1000) as f64 / 1000.0 < density)
                .collect();
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            let clearance = [0.0, 0.0, 0.3, 1.2][trial % 4];
            let mut corner_point = || {
                let (x, y) = (
                    (next() % (w as u64 + 1)) as f64,
                    (next() % (h as u64 + 1)) as f64,
                );
                let off = |r: u64| if r % 2 == 0 { 1e-3 } else { -1e-3 };
                Point2::new(x + off(next()), y + off(next()))
            };
            for _ in 0..300 {
                let (a, b) = (corner_point(), corner_point());
                let free = map.segment_is_free(a, b, clearance);
                let at_ends = map.segment_blocked_at_ends(a, b, clearance);
                assert!(!(at_ends && free), "{a:?} {b:?} clearance {clearance}");
                blocked += usize::from(!free);
                proved += usize::from(at_ends);
            }
            assert!(!map.segment_blocked_at_ends(
                Point2::new(f64::NAN, 1.0),
                Point2::new(2.0, 2.0),
                0.0
            ));
            assert!(!map.segment_blocked_at_ends(
                Point2::new(1.0, 1.0),
                Point2::new(1.0, 1.0),
                0.0
            ));
        }
        assert!(proved > blocked / 10, "{proved} of {blocked}");
    }

    #[test]
    fn supercover_includes_corner_touches() {
        let seg = Seg {
            u0: 0.5,
            v0: 0.5,
            u1: 1.5,
            v1: 1.5,
        };
        let mut cells = Vec::new();
        supercover(&seg, |i, j| {
            cells.push((i, j));
            true
        });
        for c in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            assert!(cells.contains(&c), "{c:?} missing from {cells:?}");
        }
        assert_eq!(cells.len(), 4);
    }
}
