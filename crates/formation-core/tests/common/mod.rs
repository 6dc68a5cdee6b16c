//! Helpers shared by the integration tests: the shared data, seeded randomness, and an exact
//! collision oracle that shares no code with the planner (it asks parry2d-f64).
#![allow(dead_code)]

pub mod any_angle;
pub mod plan_checks;

use formation_core::grid::OccupancyGrid;
use nalgebra::Point2;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::shape::{Cuboid, Segment};
use std::path::PathBuf;

/// `../shared/data` beside the checkout, where CI and the sessions keep the benchmark maps.
pub fn shared_data() -> PathBuf {
    // The workspace root is the nearest folder up with the workspace's Cargo.lock.
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = manifest
        .ancestors()
        .find(|a| a.join("Cargo.lock").is_file())
        .unwrap_or(&manifest);
    let p = root.join("../shared/data");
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

/// Exact distance from a circular arc to segment `p`-`q` (all metres), by its own decomposition:
/// 0 if the circle crosses the segment on the arc; else the least of the arc's endpoints to the
/// segment, the segment's endpoints to the arc, and the arc point whose radius is perpendicular to
/// the segment's line (where that foot lies on the segment).
pub fn arc_segment_distance(
    c: Point2<f64>,
    r: f64,
    a0: f64,
    sweep: f64,
    p: Point2<f64>,
    q: Point2<f64>,
) -> f64 {
    let on_arc = |a: f64| {
        let (start, sw) = if sweep >= 0.0 {
            (a0, sweep)
        } else {
            (a0 + sweep, -sweep)
        };
        let d = (a - start).rem_euclid(std::f64::consts::TAU);
        d <= sw + 1e-12 || d >= std::f64::consts::TAU - 1e-12
    };
    let point = |a: f64| c + r * nalgebra::Vector2::new(a.cos(), a.sin());
    let seg_dist = |x: Point2<f64>| {
        let d = q - p;
        let t = if d.norm_squared() > 0.0 {
            ((x - p).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p + t * d - x).norm()
    };
    let arc_dist = |x: Point2<f64>| {
        let v = x - c;
        let a = v.y.atan2(v.x);
        if on_arc(a) {
            (v.norm() - r).abs()
        } else {
            (point(a0) - x).norm().min((point(a0 + sweep) - x).norm())
        }
    };
    // Circle-segment crossings.
    let d = q - p;
    let (aa, bb, cc) = (
        d.norm_squared(),
        2.0 * d.dot(&(p - c)),
        (p - c).norm_squared() - r * r,
    );
    let disc = bb * bb - 4.0 * aa * cc;
    if aa > 0.0 && disc >= 0.0 {
        for t in [
            (-bb - disc.sqrt()) / (2.0 * aa),
            (-bb + disc.sqrt()) / (2.0 * aa),
        ] {
            if (0.0..=1.0).contains(&t) {
                let x = p + t * d;
                if on_arc((x.y - c.y).atan2(x.x - c.x)) {
                    return 0.0;
                }
            }
        }
    }
    let mut best = seg_dist(point(a0)).min(seg_dist(point(a0 + sweep)));
    best = best.min(arc_dist(p)).min(arc_dist(q));
    if aa > 0.0 {
        let n = nalgebra::Vector2::new(-d.y, d.x) / aa.sqrt();
        for s in [1.0, -1.0] {
            let a = (s * n.y).atan2(s * n.x);
            if on_arc(a) {
                best = best.min(seg_dist(point(a)));
            }
        }
    }
    best
}

/// Whether an arc (metres) keeps more than `clearance_m` from every occupied square: the arc is
/// inside a square (an endpoint in it) or within reach of one of its four edges.
pub fn oracle_arc_free(
    grid: &OccupancyGrid,
    c: Point2<f64>,
    r: f64,
    a0: f64,
    sweep: f64,
    clearance_m: f64,
) -> bool {
    let res = grid.resolution_m();
    let o = grid.origin();
    let reach = r + clearance_m + 2.0 * res;
    let cell = |v: f64, o: f64| ((v - o) / res).floor() as i64;
    for iy in cell(c.y - reach, o.y)..=cell(c.y + reach, o.y) {
        for ix in cell(c.x - reach, o.x)..=cell(c.x + reach, o.x) {
            if !grid.is_occupied(ix, iy) {
                continue;
            }
            let (x0, y0) = (o.x + ix as f64 * res, o.y + iy as f64 * res);
            let (x1, y1) = (x0 + res, y0 + res);
            let e = c + r * nalgebra::Vector2::new(a0.cos(), a0.sin());
            if (x0..=x1).contains(&e.x) && (y0..=y1).contains(&e.y) {
                return false;
            }
            let corners = [
                Point2::new(x0, y0),
                Point2::new(x1, y0),
                Point2::new(x1, y1),
                Point2::new(x0, y1),
            ];
            for k in 0..4 {
                if arc_segment_distance(c, r, a0, sweep, corners[k], corners[(k + 1) % 4])
                    <= clearance_m
                {
                    return false;
                }
            }
        }
    }
    true
}

/// A `w x h` room with `k` random rectangles of 1-7 cells a side (at 48 cells a side or more,
/// large enough for the subgoal graph's any-angle layer to fit the memory budget, whose fixed
/// part dominates on a small map).
pub fn rectangles(rng: &mut Rng, w: usize, h: usize, k: usize) -> OccupancyGrid {
    rectangles_at(rng, w, h, k, 1.0, Point2::origin())
}

/// A `w x h` open map (1 m cells) with `k` solid blocks of 6-37 cells a side, at least 8 cells
/// from the border: sparse enough for the subgoal graph's sight fans and lower bound.
pub fn blocks(rng: &mut Rng, w: usize, h: usize, k: usize) -> OccupancyGrid {
    let mut cells = vec![false; w * h];
    for _ in 0..k {
        let (bw, bh) = (6 + rng.below(32), 6 + rng.below(32));
        let (x0, y0) = (8 + rng.below(w - bw - 16), 8 + rng.below(h - bh - 16));
        for y in y0..y0 + bh {
            cells[y * w + x0..y * w + x0 + bw].fill(true);
        }
    }
    OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap()
}

/// [`rectangles`] with cells of `res` metres and cell `(0, 0)`'s corner at `origin`.
pub fn rectangles_at(
    rng: &mut Rng,
    w: usize,
    h: usize,
    k: usize,
    res: f64,
    origin: Point2<f64>,
) -> OccupancyGrid {
    let mut cells = vec![false; w * h];
    for _ in 0..k {
        let (rw, rh) = (1 + rng.below(7), 1 + rng.below(7));
        let (x0, y0) = (rng.below(w - rw), rng.below(h - rh));
        for y in y0..y0 + rh {
            for x in x0..x0 + rw {
                cells[y * w + x] = true;
            }
        }
    }
    OccupancyGrid::new(w, h, res, origin, &cells).unwrap()
}

/// A random point in a random free cell (not only cell centres: the search joins the start and
/// goal to their cells' centres by tested segments).
pub fn free_point(rng: &mut Rng, grid: &OccupancyGrid) -> Point2<f64> {
    loop {
        let (x, y) = (rng.below(grid.width()), rng.below(grid.height()));
        if !grid.is_occupied(x as i64, y as i64) {
            let (u, v) = (
                x as f64 + rng.range(0.05, 0.95),
                y as f64 + rng.range(0.05, 0.95),
            );
            let res = grid.resolution_m();
            return grid.origin() + nalgebra::Vector2::new(u * res, v * res);
        }
    }
}
