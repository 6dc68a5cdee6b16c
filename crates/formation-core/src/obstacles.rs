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

use crate::grid::OccupancyGrid;
use nalgebra::Point2;

/// Rounding slack of the supercover walk, in cells: a segment that passes within this distance of a
/// cell's square is treated as touching it. It only ever makes the test more conservative.
pub const SLACK_CELLS: f64 = 1e-6;

/// Sphere-tracing steps stop this far (cells) short of the free radius, to absorb rounding.
const SKIP_MARGIN_CELLS: f64 = 1e-6;
/// Below this free radius (cells) the walk switches to the exact cell-by-cell test.
const MIN_SKIP_CELLS: f64 = 1.0;
/// Length (cells) of one exact stretch of the walk.
const EXACT_STRETCH_CELLS: f64 = 2.0;

/// `floor` for values well inside the i64 range, without a libm call.
#[inline]
fn floor_i64(x: f64) -> i64 {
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
    /// Unique per [`ObstacleMap::new`] call (a clone keeps it: same content), so a search index
    /// can tell which map it was prepared for without hashing the cells.
    id: u64,
}

static NEXT_MAP_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl ObstacleMap {
    /// Builds the obstacle model of `grid` (one distance transform, O(cells)).
    pub fn new(grid: &OccupancyGrid) -> Self {
        let square_dist2 = square_distance_transform(grid);
        ObstacleMap {
            grid: grid.clone(),
            square_dist2,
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
        self.segment_is_free(p, p, clearance_m)
    }

    /// Whether a disc of radius `clearance_m` swept from `a` to `b` stays clear of every occupied
    /// square; exact up to [`SLACK_CELLS`], in the conservative direction.
    ///
    /// A non-finite point or clearance gives `false`.
    pub fn segment_is_free(&self, a: Point2<f64>, b: Point2<f64>, clearance_m: f64) -> bool {
        let (u0, v0) = self.grid.to_cell_units(a);
        let (u1, v1) = self.grid.to_cell_units(b);
        let c = clearance_m / self.grid.resolution_m();
        let finite = u0.is_finite() && v0.is_finite() && u1.is_finite() && v1.is_finite();
        if !(finite && c.is_finite() && c >= 0.0) {
            return false;
        }
        let (du, dv) = (u1 - u0, v1 - v0);
        let len = (du * du + dv * dv).sqrt();
        // Sphere tracing on the distance transform: every point within `D - c` of a point whose
        // cell is `D` from all obstacles is free, so skip that stretch without looking at cells.
        // Where the free radius is small, test the next stretch exactly cell by cell.
        let mut t = 0.0_f64;
        loop {
            let (pu, pv) = (u0 + t * du, v0 + t * dv);
            let (ix, iy) = (floor_i64(pu), floor_i64(pv));
            let free_radius = match self.dist2_at(ix, iy) {
                Some(d2) => (d2 as f64).sqrt() - c - SKIP_MARGIN_CELLS,
                None => return false, // outside the map
            };
            if free_radius >= MIN_SKIP_CELLS {
                if t * len + free_radius >= len {
                    return true;
                }
                t += free_radius / len;
            } else {
                let t1 = if len > EXACT_STRETCH_CELLS {
                    (t + EXACT_STRETCH_CELLS / len).min(1.0)
                } else {
                    1.0
                };
                let seg = Seg {
                    u0: pu,
                    v0: pv,
                    u1: if t1 >= 1.0 { u1 } else { u0 + t1 * du },
                    v1: if t1 >= 1.0 { v1 } else { v0 + t1 * dv },
                };
                if !self.exact_segment_is_free(&seg, c) {
                    return false;
                }
                if t1 >= 1.0 {
                    return true;
                }
                t = t1;
            }
        }
    }

    /// Whether a disc of radius `clearance_m` swept along a circular arc stays clear of every
    /// occupied square; exact up to [`SLACK_CELLS`], in the conservative direction.
    ///
    /// The arc has centre `center`, radius `radius_m`, starts at polar angle `start_angle_rad`
    /// around the centre and turns by `sweep_rad` (positive counter-clockwise). It is tested by
    /// sphere tracing along its length on the distance transform, with exact arc-to-square
    /// distances where obstacles are near; never by sampling points.
    ///
    /// ```
    /// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
    /// use nalgebra::Point2;
    /// use std::f64::consts::PI;
    /// let mut cells = vec![false; 100];
    /// cells[5 * 10 + 5] = true; // cell (5, 5) covers [5, 6] x [5, 6]
    /// let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
    /// let map = ObstacleMap::new(&grid);
    /// let c = Point2::new(5.5, 5.5);
    /// // A full circle of radius 2 around the obstacle clears it by 1.5 m at most corners.
    /// assert!(map.arc_is_free(c, 2.0, 0.0, 2.0 * PI, 0.0));
    /// assert!(!map.arc_is_free(c, 2.0, 0.0, 2.0 * PI, 1.5));
    /// // Half a circle of radius 0.7 passes through the occupied cell.
    /// assert!(!map.arc_is_free(c, 0.7, 0.0, PI, 0.0));
    /// ```
    pub fn arc_is_free(
        &self,
        center: Point2<f64>,
        radius_m: f64,
        start_angle_rad: f64,
        sweep_rad: f64,
        clearance_m: f64,
    ) -> bool {
        let res = self.grid.resolution_m();
        let (cu, cv) = self.grid.to_cell_units(center);
        let (r, c) = (radius_m / res, clearance_m / res);
        let finite = cu.is_finite()
            && cv.is_finite()
            && start_angle_rad.is_finite()
            && sweep_rad.is_finite();
        if !(finite && r.is_finite() && r >= 0.0 && c.is_finite() && c >= 0.0) {
            return false;
        }
        let length = r * sweep_rad.abs();
        let dir = if sweep_rad >= 0.0 { 1.0 } else { -1.0 };
        let angle_at = |sigma: f64| {
            if r > 0.0 {
                start_angle_rad + dir * sigma / r
            } else {
                start_angle_rad
            }
        };
        let mut sigma = 0.0_f64;
        loop {
            let a = angle_at(sigma);
            let (pu, pv) = (cu + r * a.cos(), cv + r * a.sin());
            let free_radius = match self.dist2_at(floor_i64(pu), floor_i64(pv)) {
                Some(d2) => (d2 as f64).sqrt() - c - SKIP_MARGIN_CELLS,
                None => return false,
            };
            // Arc length bounds the distance along the arc, so a free disc covers that much arc.
            if free_radius >= MIN_SKIP_CELLS {
                if sigma + free_radius >= length {
                    return true;
                }
                sigma += free_radius;
            } else {
                let end = (sigma + EXACT_STRETCH_CELLS).min(length);
                let arc = CellArc {
                    cu,
                    cv,
                    r,
                    a0: a,
                    sweep: dir * (end - sigma) / r.max(f64::MIN_POSITIVE),
                };
                let arc = if r > 0.0 {
                    arc
                } else {
                    CellArc { sweep: 0.0, ..arc }
                };
                if !self.exact_arc_is_free(&arc, c) {
                    return false;
                }
                if end >= length {
                    return true;
                }
                sigma = end;
            }
        }
    }

    /// Exact test of a short arc (cell units) against every occupied square near its bounding box.
    fn exact_arc_is_free(&self, arc: &CellArc, c: f64) -> bool {
        let (lo_u, lo_v, hi_u, hi_v) = arc.bounding_box();
        let pad = c + SLACK_CELLS;
        let (x0, x1) = (floor_i64(lo_u - pad) - 1, floor_i64(hi_u + pad) + 1);
        let (y0, y1) = (floor_i64(lo_v - pad) - 1, floor_i64(hi_v + pad) + 1);
        let limit = c + SLACK_CELLS;
        for jy in y0..=y1 {
            for jx in x0..=x1 {
                if self.grid.is_occupied(jx, jy)
                    && arc.square_distance(jx as f64, jy as f64) <= limit
                {
                    return false;
                }
            }
        }
        true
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

    /// The exact supercover test of one segment (cell units, clearance `c` in cells).
    fn exact_segment_is_free(&self, seg: &Seg, c: f64) -> bool {
        if c == 0.0 {
            supercover(seg, |ix, iy| !self.grid.is_occupied(ix, iy))
        } else {
            // Both comparisons keep SLACK_CELLS on the blocked side, so a segment that touches
            // the inflated obstacle exactly (distance == clearance) stays blocked despite rounding.
            let c2 = (c + SLACK_CELLS) * (c + SLACK_CELLS);
            let unsafe_below = c2;
            let reach = (c + SLACK_CELLS).floor() as i64 + 1;
            supercover(seg, |ix, iy| {
                if self.grid.is_occupied(ix, iy) {
                    return false;
                }
                let d2 = self.square_dist2[iy as usize * self.grid.width() + ix as usize];
                if d2 as f64 > unsafe_below {
                    return true;
                }
                self.narrow_phase_clear(seg, ix, iy, reach, c2)
            })
        }
    }

    /// Exact test of the segment against every occupied square within `reach` cells of (ix, iy).
    fn narrow_phase_clear(&self, seg: &Seg, ix: i64, iy: i64, reach: i64, c2: f64) -> bool {
        for jy in iy - reach..=iy + reach {
            for jx in ix - reach..=ix + reach {
                if self.grid.is_occupied(jx, jy)
                    && segment_square_dist2(seg, jx as f64, jy as f64) <= c2
                {
                    return false;
                }
            }
        }
        true
    }
}

/// A segment in cell units.
#[derive(Debug, Clone, Copy)]
struct Seg {
    u0: f64,
    v0: f64,
    u1: f64,
    v1: f64,
}

/// Visits every cell `(ix, iy)` whose closed square meets the segment, from its start towards its
/// end, until `visit` returns `false`; returns `false` then, `true` if every cell passed.
#[inline]
fn supercover(seg: &Seg, mut visit: impl FnMut(i64, i64) -> bool) -> bool {
    let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
    if du.abs() >= dv.abs() {
        strips(seg.u0, seg.v0, seg.u1, seg.v1, &mut visit)
    } else {
        strips(seg.v0, seg.u0, seg.v1, seg.u1, |j, i| visit(i, j))
    }
}

/// Supercover in strips along the major axis `a` (|da| >= |db|): for each unit strip of `a` the
/// segment crosses, the range of `b` it covers there.
#[inline]
fn strips(a0: f64, b0: f64, a1: f64, b1: f64, mut visit: impl FnMut(i64, i64) -> bool) -> bool {
    let (da, db) = (a1 - a0, b1 - b0);
    let (amin, amax) = if a0 <= a1 { (a0, a1) } else { (a1, a0) };
    let first = ceil_i64(amin - SLACK_CELLS) - 1;
    let last = floor_i64(amax + SLACK_CELLS);
    let b_at = |a: f64| {
        if da == 0.0 {
            b0
        } else {
            b0 + (a - a0) * db / da
        }
    };
    let column = |i: i64, visit: &mut dyn FnMut(i64, i64) -> bool| -> bool {
        let lo = (i as f64).clamp(amin, amax);
        let hi = ((i + 1) as f64).clamp(amin, amax);
        let (bl, bh) = (b_at(lo), b_at(hi));
        let (bmin, bmax) = if bl <= bh { (bl, bh) } else { (bh, bl) };
        let jfirst = ceil_i64(bmin - SLACK_CELLS) - 1;
        let jlast = floor_i64(bmax + SLACK_CELLS);
        if db >= 0.0 {
            (jfirst..=jlast).all(|j| visit(i, j))
        } else {
            (jfirst..=jlast).rev().all(|j| visit(i, j))
        }
    };
    if da >= 0.0 {
        (first..=last).all(|i| column(i, &mut visit))
    } else {
        (first..=last).rev().all(|i| column(i, &mut visit))
    }
}

/// Exact squared distance, in cells, from the segment to the closed unit square `[x, x+1] x [y, y+1]`.
fn segment_square_dist2(seg: &Seg, x: f64, y: f64) -> f64 {
    let (x1, y1) = (x + 1.0, y + 1.0);
    if segment_meets_box(seg, x, y, x1, y1) {
        return 0.0;
    }
    // Disjoint convex sets: the closest pair has a vertex of one of them.
    let mut best = point_box_dist2(seg.u0, seg.v0, x, y, x1, y1)
        .min(point_box_dist2(seg.u1, seg.v1, x, y, x1, y1));
    for (cx, cy) in [(x, y), (x1, y), (x, y1), (x1, y1)] {
        best = best.min(point_segment_dist2(cx, cy, seg));
    }
    best
}

/// Liang-Barsky clip of the segment against a closed box.
fn segment_meets_box(seg: &Seg, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-du, seg.u0 - x0),
        (du, x1 - seg.u0),
        (-dv, seg.v0 - y0),
        (dv, y1 - seg.v0),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

fn point_box_dist2(px: f64, py: f64, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
    let dx = (x0 - px).max(0.0).max(px - x1);
    let dy = (y0 - py).max(0.0).max(py - y1);
    dx * dx + dy * dy
}

fn point_segment_dist2(px: f64, py: f64, seg: &Seg) -> f64 {
    let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
    let len2 = du * du + dv * dv;
    let t = if len2 > 0.0 {
        (((px - seg.u0) * du + (py - seg.v0) * dv) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (seg.u0 + t * du - px, seg.v0 + t * dv - py);
    ex * ex + ey * ey
}

/// A circular arc in cell units: centre, radius, start angle and signed sweep (radians).
#[derive(Debug, Clone, Copy)]
struct CellArc {
    cu: f64,
    cv: f64,
    r: f64,
    a0: f64,
    sweep: f64,
}

/// Angular tolerance of "this angle lies on the arc"; it only widens the arc (conservative).
const ANGLE_SLACK_RAD: f64 = 1e-12;

impl CellArc {
    fn point(&self, a: f64) -> (f64, f64) {
        (self.cu + self.r * a.cos(), self.cv + self.r * a.sin())
    }

    /// The arc as counter-clockwise: (start angle, non-negative sweep).
    fn ccw(&self) -> (f64, f64) {
        if self.sweep >= 0.0 {
            (self.a0, self.sweep)
        } else {
            (self.a0 + self.sweep, -self.sweep)
        }
    }

    fn contains_angle(&self, a: f64) -> bool {
        let (start, sweep) = self.ccw();
        let d = (a - start).rem_euclid(std::f64::consts::TAU);
        d <= sweep + ANGLE_SLACK_RAD || d >= std::f64::consts::TAU - ANGLE_SLACK_RAD
    }

    fn endpoints(&self) -> [(f64, f64); 2] {
        [self.point(self.a0), self.point(self.a0 + self.sweep)]
    }

    /// The circle's axis-extreme points that lie on the arc (at most 4, `None` for the others).
    fn axis_extremes(&self) -> [Option<(f64, f64)>; 4] {
        let mut out = [None; 4];
        for (i, (a, du, dv)) in [
            (0.0, 1.0, 0.0),
            (0.5, 0.0, 1.0),
            (1.0, -1.0, 0.0),
            (1.5, 0.0, -1.0),
        ]
        .into_iter()
        .enumerate()
        {
            if self.contains_angle(a * std::f64::consts::PI) {
                out[i] = Some((self.cu + self.r * du, self.cv + self.r * dv));
            }
        }
        out
    }

    fn bounding_box(&self) -> (f64, f64, f64, f64) {
        let mut bb = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let points = self
            .endpoints()
            .into_iter()
            .chain(self.axis_extremes().into_iter().flatten());
        for (u, v) in points {
            bb = (bb.0.min(u), bb.1.min(v), bb.2.max(u), bb.3.max(v));
        }
        bb
    }

    /// Exact distance from the arc to the closed unit square `[x, x+1] x [y, y+1]` (cells).
    ///
    /// 0 if they meet. Otherwise the closest pair has an arc endpoint, or a square corner (whose
    /// nearest arc point is radial or an endpoint), or a point inside an edge, where the pair is
    /// perpendicular to that axis-aligned edge and, being radial too, an axis-extreme arc point.
    fn square_distance(&self, x: f64, y: f64) -> f64 {
        let (x1, y1) = (x + 1.0, y + 1.0);
        let ends = self.endpoints();
        for &(u, v) in &ends {
            if (x..=x1).contains(&u) && (y..=y1).contains(&v) {
                return 0.0;
            }
        }
        if self.crosses_box_edge(x, y, x1, y1) {
            return 0.0;
        }
        let mut best2 = f64::INFINITY;
        for (u, v) in ends
            .into_iter()
            .chain(self.axis_extremes().into_iter().flatten())
        {
            best2 = best2.min(point_box_dist2(u, v, x, y, x1, y1));
        }
        let mut best = best2.sqrt();
        for (qx, qy) in [(x, y), (x1, y), (x, y1), (x1, y1)] {
            let (du, dv) = (qx - self.cu, qy - self.cv);
            let dc = (du * du + dv * dv).sqrt();
            let d = if self.contains_angle(dv.atan2(du)) {
                (dc - self.r).abs()
            } else {
                ends.iter()
                    .map(|&(u, v)| ((qx - u).powi(2) + (qy - v).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min)
            };
            best = best.min(d);
        }
        best
    }

    /// Whether the arc crosses one of the four edges of the box.
    fn crosses_box_edge(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
        let r2 = self.r * self.r;
        // Vertical edges x = const, y in [y0, y1]; then horizontal ones.
        for (fixed, lo, hi, vertical) in [
            (x0, y0, y1, true),
            (x1, y0, y1, true),
            (y0, x0, x1, false),
            (y1, x0, x1, false),
        ] {
            let (cf, co) = if vertical {
                (self.cu, self.cv)
            } else {
                (self.cv, self.cu)
            };
            let d = fixed - cf;
            let h2 = r2 - d * d;
            if h2 < 0.0 {
                continue;
            }
            let h = h2.sqrt();
            for other in [co - h, co + h] {
                if other >= lo && other <= hi {
                    let (du, dv) = if vertical {
                        (d, other - co)
                    } else {
                        (other - co, d)
                    };
                    if self.contains_angle(dv.atan2(du)) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Squared square-to-square distance, in cells, from every cell to the nearest occupied cell or the
/// outside of the map.
///
/// The distance between squares `A` and `B` is `sqrt(max(|dx|-1, 0)^2 + max(|dy|-1, 0)^2)`, which
/// is the centre-to-centre distance from `A` to the occupancy dilated by one cell (3 x 3): so one
/// exact squared Euclidean distance transform of the dilated, border-framed grid gives it.
fn square_distance_transform(grid: &OccupancyGrid) -> Vec<u32> {
    let (w, h) = (grid.width(), grid.height());
    // Padded by one cell of "outside" on every side, then dilated by one cell.
    let (pw, ph) = (w + 2, h + 2);
    let occupied_padded = |x: usize, y: usize| grid.is_occupied(x as i64 - 1, y as i64 - 1);
    const INF: i64 = i64::MAX / 4;
    let mut f = vec![INF; pw * ph];
    for y in 0..ph {
        for x in 0..pw {
            let dilated = (y.saturating_sub(1)..=(y + 1).min(ph - 1)).any(|yy| {
                (x.saturating_sub(1)..=(x + 1).min(pw - 1)).any(|xx| occupied_padded(xx, yy))
            });
            if dilated {
                f[y * pw + x] = 0;
            }
        }
    }
    let n = pw.max(ph);
    let mut line = vec![0i64; n];
    let mut out = vec![0i64; n];
    let mut hull_v = vec![0usize; n];
    let mut hull_z = vec![0f64; n + 1];
    // Columns, then rows.
    for x in 0..pw {
        for y in 0..ph {
            line[y] = f[y * pw + x];
        }
        edt_1d(&line[..ph], &mut out[..ph], &mut hull_v, &mut hull_z);
        for y in 0..ph {
            f[y * pw + x] = out[y];
        }
    }
    for y in 0..ph {
        line[..pw].copy_from_slice(&f[y * pw..(y + 1) * pw]);
        edt_1d(&line[..pw], &mut out[..pw], &mut hull_v, &mut hull_z);
        f[y * pw..(y + 1) * pw].copy_from_slice(&out[..pw]);
    }
    let mut d2 = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let v = f[(y + 1) * pw + (x + 1)];
            d2.push(u32::try_from(v).unwrap_or(u32::MAX));
        }
    }
    d2
}

/// One-dimensional squared distance transform: `out[p] = min_q f[q] + (p - q)^2` (lower envelope of
/// parabolas). Values are exact integers; only the envelope breakpoints use floating point.
fn edt_1d(f: &[i64], out: &mut [i64], v: &mut [usize], z: &mut [f64]) {
    const INF: i64 = i64::MAX / 4;
    let n = f.len();
    // Start the envelope at the first finite sample; with none, everything stays infinite.
    let Some(first) = (0..n).find(|&q| f[q] < INF) else {
        out.copy_from_slice(f);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in first + 1..n {
        if f[q] >= INF {
            continue;
        }
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as i64) - (f[p] + (p * p) as i64)) as f64
                / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
            } else if s <= z[k] {
                // k == 0 and z[0] is -inf: cannot happen, but keep the envelope valid.
                v[0] = q;
                z[1] = f64::INFINITY;
                break;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    let mut k = 0usize;
    for (p, o) in out.iter_mut().enumerate() {
        while z[k + 1] < p as f64 {
            k += 1;
        }
        let q = v[k];
        let d = p as i64 - q as i64;
        *o = f[q] + d * d;
    }
}

#[cfg(test)]
mod tests {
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
