//! The arc test: a swept disc along a circular arc (DESIGN.md section 2).

use super::geometry::point_box_dist2;
use super::*;

/// Largest radius (cells) [`ObstacleMap::point_clears`] searches cell by cell; beyond it only the
/// distance transform answers.
const POINT_SCAN_CELLS: f64 = 2.0;

impl ObstacleMap {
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

    /// Row `iy` of the squared distances in cells from each cell's square to the nearest
    /// occupied square (what [`ObstacleMap::cell_clearance_m`] takes the root of), in order;
    /// `iy` inside the map.
    pub(crate) fn dist2_row(&self, iy: usize) -> &[u32] {
        let w = self.grid.width();
        &self.square_dist2[iy * w..(iy + 1) * w]
    }

    /// Whether every point within `radius_m` of `center` is farther than `clearance_m` from
    /// every occupied square: a quick accept for any curve known to stay within `radius_m` of
    /// `center` (the distance transform bounds the distance from any point of `center`'s cell
    /// from below). `false` says nothing.
    pub(crate) fn disc_is_clear(
        &self,
        center: Point2<f64>,
        radius_m: f64,
        clearance_m: f64,
    ) -> bool {
        let res = self.grid.resolution_m();
        let (cu, cv) = self.grid.to_cell_units(center);
        if !(cu.is_finite() && cv.is_finite() && radius_m.is_finite() && clearance_m.is_finite()) {
            return false;
        }
        match self.dist2_at(floor_i64(cu), floor_i64(cv)) {
            // Strictly farther (touching blocks), with a rounding allowance on the safe side.
            Some(d2) => (d2 as f64).sqrt() > (radius_m + clearance_m) / res + SKIP_MARGIN_CELLS,
            None => false,
        }
    }

    /// Whether every occupied square and the map border are farther than `radius_m` from `p`
    /// (with a rounding allowance of twice [`SLACK_CELLS`] on the safe side): the distance
    /// transform at `p`'s cell, else (for a radius up to [`POINT_SCAN_CELLS`]) the exact distance
    /// from `p` to every occupied square near it (cells outside the map count as occupied).
    /// `false` says nothing. The exact sibling of [`ObstacleMap::disc_is_clear`], whose distance
    /// transform test it starts with (with its own rounding allowance), for quick accepts that
    /// must hold the exact tests' answers (the band and clothoid tests).
    pub(crate) fn point_clears(&self, p: Point2<f64>, radius_m: f64) -> bool {
        let grid = &self.grid;
        let res = grid.resolution_m();
        let limit = radius_m / res + 2.0 * SLACK_CELLS;
        let (u, v) = grid.to_cell_units(p);
        // Inside the map (NaN fails), so the casts below are floors.
        if !(u >= 0.0
            && v >= 0.0
            && u < grid.width() as f64
            && v < grid.height() as f64
            && limit.is_finite()
            && limit >= 0.0)
        {
            return false;
        }
        if self.cell_clearance_m(u as usize, v as usize) / res > limit {
            return true;
        }
        if limit > POINT_SCAN_CELLS {
            return false;
        }
        // Squares outside these cells are at least `limit` away along an axis.
        let (x0, x1) = (floor_i64(u - limit), floor_i64(u + limit));
        let (y0, y1) = (floor_i64(v - limit), floor_i64(v + limit));
        for jy in y0..=y1 {
            for jx in x0..=x1 {
                let (sx, sy) = (jx as f64, jy as f64);
                if grid.is_occupied(jx, jy)
                    && point_box_dist2(u, v, sx, sy, sx + 1.0, sy + 1.0) <= limit * limit
                {
                    return false;
                }
            }
        }
        true
    }

    /// Exact test of a short arc (cell units) against every occupied square near its bounding box.
    fn exact_arc_is_free(&self, arc: &CellArc, c: f64) -> bool {
        // The arc's endpoints and axis extremes once, not per square tested.
        let points = arc.points();
        let (lo_u, lo_v, hi_u, hi_v) = points.bounding_box();
        let pad = c + SLACK_CELLS;
        let (x0, x1) = (floor_i64(lo_u - pad) - 1, floor_i64(hi_u + pad) + 1);
        let (y0, y1) = (floor_i64(lo_v - pad) - 1, floor_i64(hi_v + pad) + 1);
        let bounds = SquareBounds::new(arc, c + SLACK_CELLS);
        for jy in y0..=y1 {
            for jx in x0..=x1 {
                if !self.grid.is_occupied(jx, jy) {
                    continue;
                }
                let (x, y) = (jx as f64, jy as f64);
                let blocked = match bounds.verdict(x, y) {
                    Some(blocked) => blocked,
                    None => arc.square_distance(&points, x, y) <= bounds.limit,
                };
                if blocked {
                    return false;
                }
            }
        }
        true
    }
}

/// Cheap bounds on a [`CellArc`]'s distance to a unit square, computed once per arc: they settle
/// most squares near an arc without the exact distance's roots and angles.
#[derive(Debug, Clone, Copy)]
struct SquareBounds {
    /// The distance that blocks (cells): `clearance + SLACK_CELLS`.
    limit: f64,
    cu: f64,
    cv: f64,
    /// Squared distances from the centre beyond which a square is farther than `limit` from the
    /// whole circle (outside `outer2`, or wholly inside `inner2`).
    outer2: f64,
    inner2: f64,
    /// The arc's middle point, and the squared radius around it beyond which a square is farther
    /// than `limit` from every arc point.
    mu: f64,
    mv: f64,
    mid_far2: f64,
    /// Squared distance from the middle point below which a square is surely within `limit`.
    mid_near2: f64,
}

/// Rounding allowance of [`SquareBounds`]: a bound decides only when it clears `limit` by this
/// much (cells), so its verdict is the exact test's despite the different rounding.
const BOUND_MARGIN_CELLS: f64 = 1e-9;

impl SquareBounds {
    fn new(arc: &CellArc, limit: f64) -> Self {
        let (outer2, inner) = (
            (arc.r + limit + BOUND_MARGIN_CELLS).powi(2),
            arc.r - limit - BOUND_MARGIN_CELLS,
        );
        let (mu, mv) = arc.point(arc.a0 + 0.5 * arc.sweep);
        // A point at angle phi from the middle is the chord 2 r sin(|phi| / 2) away; |phi| is at
        // most half the sweep (<= pi), so the end chord bounds every arc point.
        let half = 0.5 * arc.sweep.abs().min(std::f64::consts::TAU);
        let rho = 2.0 * arc.r * (0.5 * half).sin() + BOUND_MARGIN_CELLS;
        let near = limit - BOUND_MARGIN_CELLS;
        SquareBounds {
            limit,
            cu: arc.cu,
            cv: arc.cv,
            outer2,
            inner2: if inner > 0.0 { inner * inner } else { -1.0 },
            mu,
            mv,
            mid_far2: (rho + limit + BOUND_MARGIN_CELLS).powi(2),
            mid_near2: if near > 0.0 { near * near } else { -1.0 },
        }
    }

    /// `Some(true)` if the arc surely comes within `limit` of the square `[x, x+1] x [y, y+1]`,
    /// `Some(false)` if it surely stays farther, `None` if only the exact distance can tell.
    #[inline]
    fn verdict(&self, x: f64, y: f64) -> Option<bool> {
        let near_u = self.cu.clamp(x, x + 1.0) - self.cu;
        let near_v = self.cv.clamp(y, y + 1.0) - self.cv;
        let far_u = (x - self.cu).abs().max((x + 1.0 - self.cu).abs());
        let far_v = (y - self.cv).abs().max((y + 1.0 - self.cv).abs());
        if near_u * near_u + near_v * near_v > self.outer2
            || far_u * far_u + far_v * far_v < self.inner2
        {
            return Some(false);
        }
        let d2 = point_box_dist2(self.mu, self.mv, x, y, x + 1.0, y + 1.0);
        if d2 > self.mid_far2 {
            return Some(false);
        }
        if d2 < self.mid_near2 {
            return Some(true);
        }
        None
    }
}

/// A circular arc in cell units: centre, radius, start angle and signed sweep (radians).
#[derive(Debug, Clone, Copy)]
pub(super) struct CellArc {
    pub(super) cu: f64,
    pub(super) cv: f64,
    pub(super) r: f64,
    pub(super) a0: f64,
    pub(super) sweep: f64,
}

/// A [`CellArc`]'s endpoints and the circle's axis-extreme points that lie on it ([`None`] for
/// the others): what every square's distance reads.
#[derive(Debug, Clone, Copy)]
struct ArcPoints {
    ends: [(f64, f64); 2],
    extremes: [Option<(f64, f64)>; 4],
}

impl ArcPoints {
    fn bounding_box(&self) -> (f64, f64, f64, f64) {
        let mut bb = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (u, v) in self
            .ends
            .into_iter()
            .chain(self.extremes.into_iter().flatten())
        {
            bb = (bb.0.min(u), bb.1.min(v), bb.2.max(u), bb.3.max(v));
        }
        bb
    }
}

/// Angular tolerance of "this angle lies on the arc"; it only widens the arc (conservative).
pub(super) const ANGLE_SLACK_RAD: f64 = 1e-12;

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

    /// The endpoints and the axis extremes on the arc.
    fn points(&self) -> ArcPoints {
        ArcPoints {
            ends: self.endpoints(),
            extremes: self.axis_extremes(),
        }
    }

    /// Exact distance from the arc to the closed unit square `[x, x+1] x [y, y+1]` (cells).
    ///
    /// 0 if they meet. Otherwise the closest pair has an arc endpoint, or a square corner (whose
    /// nearest arc point is radial or an endpoint), or a point inside an edge, where the pair is
    /// perpendicular to that axis-aligned edge and, being radial too, an axis-extreme arc point.
    fn square_distance(&self, points: &ArcPoints, x: f64, y: f64) -> f64 {
        let (x1, y1) = (x + 1.0, y + 1.0);
        let ends = points.ends;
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
            .chain(points.extremes.into_iter().flatten())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-square bounds against the exact distance on many random short arcs and squares
    /// near them: whenever a bound decides, it agrees with the exact test; both decisions and
    /// undecided squares all occur.
    #[test]
    fn square_bounds_agree_with_the_exact_distance() {
        let mut next = crate::test_rng::unit_lcg(987654321);
        let (mut free, mut blocked, mut undecided) = (0, 0, 0);
        for _ in 0..20_000 {
            let r = 0.05 + 40.0 * next() * next();
            let length = 0.1 + 2.0 * next();
            let sweep =
                (length / r).min(std::f64::consts::TAU) * if next() < 0.5 { 1.0 } else { -1.0 };
            let arc = CellArc {
                cu: 20.0 * next(),
                cv: 20.0 * next(),
                r,
                a0: 7.0 * next() - 3.5,
                sweep,
            };
            let points = arc.points();
            let limit = 1.5 * next() + SLACK_CELLS;
            let bounds = SquareBounds::new(&arc, limit);
            let (lo_u, lo_v, hi_u, hi_v) = points.bounding_box();
            for _ in 0..8 {
                let x = (lo_u - limit - 1.5 + (hi_u - lo_u + 2.0 * limit + 2.0) * next()).floor();
                let y = (lo_v - limit - 1.5 + (hi_v - lo_v + 2.0 * limit + 2.0) * next()).floor();
                let exact = arc.square_distance(&points, x, y) <= limit;
                match bounds.verdict(x, y) {
                    Some(v) => {
                        assert_eq!(v, exact, "{arc:?} limit {limit} square ({x}, {y})");
                        if v {
                            blocked += 1;
                        } else {
                            free += 1;
                        }
                    }
                    None => undecided += 1,
                }
            }
        }
        assert!(
            free > 1000 && blocked > 1000 && undecided > 100,
            "{free} {blocked} {undecided}"
        );
    }

    /// The quick accept against brute force: a disc it accepts keeps `radius + clearance` from
    /// every occupied square (the border included); and it accepts where the map is open.
    #[test]
    fn disc_is_clear_never_accepts_a_disc_near_an_occupied_square() {
        let (w, h) = (40usize, 30usize);
        let mut next = crate::test_rng::unit_lcg(12345);
        let cells: Vec<bool> = (0..w * h).map(|_| next() < 0.03).collect();
        let res = 0.25;
        let grid = OccupancyGrid::new(w, h, res, Point2::new(-1.0, 2.0), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut accepted = 0;
        for _ in 0..20_000 {
            let p = Point2::new(
                -1.0 + next() * w as f64 * res,
                2.0 + next() * h as f64 * res,
            );
            let (radius, clearance) = (next() * 1.0, next() * 0.5);
            if !map.disc_is_clear(p, radius, clearance) {
                continue;
            }
            accepted += 1;
            let (pu, pv) = grid.to_cell_units(p);
            let limit = (radius + clearance) / res;
            for jy in -1..=h as i64 {
                for jx in -1..=w as i64 {
                    if grid.is_occupied(jx, jy) {
                        let (x, y) = (jx as f64, jy as f64);
                        let d2 = point_box_dist2(pu, pv, x, y, x + 1.0, y + 1.0);
                        assert!(d2.sqrt() > limit, "{p} r {radius} c {clearance}");
                    }
                }
            }
        }
        assert!(accepted > 2000, "{accepted}");
        assert!(!map.disc_is_clear(Point2::new(f64::NAN, 3.0), 0.1, 0.1));
    }
}
