//! Sight fans (DESIGN.md section 12): per vertex, a polar table that settles most segment tests
//! between the vertex and a query's start or goal with one lookup, and leaves the rest to the
//! segment test. Where it settles one, its answer is the segment test's, so routes and lengths
//! are the same as without it. Two kinds ([`Touch`]): the any-angle layer's vertices for the
//! segment test with the clearance (routes seen from both ends, and the pull of the path read
//! from the layer), and the lower bound's corners for the interior test (its certificates,
//! `optimum` module).
//!
//! The plane round a vertex `a` is cut into `N` wedges by the *diamond angle* of a direction
//! (`pseudo_angle`: monotone in the angle, one division), each widened by [`ANGLE_SLACK`]
//! against rounding. The occupied cells are cut into rectangles (each row's runs, a run merged
//! into the one above it when they span the same columns). Per wedge two distances, in `u16`
//! quanta:
//! - `near` (rounded down): the distance from `a` to the nearest point, in the wedge's
//!   directions, of any rectangle widened by the clearance and [`SIGHT_MARGIN_CELLS`]. A point
//!   `p` in the wedge nearer than `near` (less the margin) is seen: the segment `a p` meets no
//!   widened rectangle, so it keeps the clearance and the margin from every occupied square. The
//!   map is convex, so `p` keeping them from the map's outside is enough for that too. (For the
//!   interior test a corner's own rectangle only closes the wedges of its quadrant.)
//! - `far` (rounded up): the least, over the rectangles every ray of the wedge enters, of the
//!   farthest such entry (along each edge of the rectangle's front the entry distance is convex
//!   in the angle, and where two front edges meet it has a local minimum, so it is largest at
//!   the wedge's sides; corners inside the wedge are counted too, which never lowers it). A
//!   point in the wedge
//!   farther than `far` (plus the margin) is hidden: the segment crosses that rectangle (for
//!   the interior test, shrunk by the margin, and only far from the axes:
//!   [`INTERIOR_MIN_CROSSING`]).
//!
//! The margin (1e-4 cells, far above the segment tests' slack) keeps a settled answer away from
//! the segment tests' own rounding, so they agree. Points within [`MIN_SIGHT_CELLS`] of the
//! vertex go to the segment test. Memory: 4 bytes per wedge and vertex (1024 wedges, fewer to
//! fit the budget, none below [`MIN_WEDGES`]).

use crate::grid::OccupancyGrid;

/// Most wedges per vertex (a power of two): 4 bytes each.
const MAX_WEDGES: usize = 1024;

/// Fewest wedges worth a table: with fewer, a wedge 400 cells out is some 20 cells wide and
/// settles little.
const MIN_WEDGES: usize = 128;

/// Most vertex-rectangle pairs a build may visit (prepare time: a pair costs a few hundred
/// instructions, most of them in the wedges of near rectangles).
const MAX_PAIRS: usize = 4_000_000;

/// How far (cells) beyond the clearance a seen segment stays from every occupied square, and
/// how far past a rectangle's entry a hidden point lies: far above the segment test's slack
/// and the rounding of the table's own arithmetic.
pub(super) const SIGHT_MARGIN_CELLS: f64 = 1e-4;

/// Points nearer the vertex than this (cells) are left to the segment test: a guard (the fans
/// would answer them too), since a query this near a vertex costs the test little.
const MIN_SIGHT_CELLS: f64 = 0.25;

/// A `far` entry with no rectangle that blocks its wedges.
const NO_FAR: u16 = u16::MAX;

/// What a segment may do at an occupied square: which segment test a fan answers for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Touch {
    /// `ObstacleMap::segment_is_free`'s: a disc of `clearance_cells` swept along the segment
    /// touches no occupied square (nor the map's outside).
    Blocks {
        /// The disc's radius, cells.
        clearance_cells: f64,
    },
    /// `ObstacleMap::segment_misses_interiors`': the segment crosses no occupied square's
    /// interior, so it may run along borders and through corners, and a vertex may be a corner
    /// of its own obstacle (the directions into that square's quadrant then settle nothing
    /// seen).
    Allowed,
}

/// The sight fans of a set of vertices, by id.
#[derive(Debug, Clone)]
pub(super) struct SightFans {
    /// Per vertex, its point in cell units.
    apex: Vec<(f64, f64)>,
    /// `log2` of the wedges per vertex.
    shift: u32,
    /// Wedges per diamond-angle unit (a quarter turn).
    scale: f64,
    /// The length of one quantum, cells.
    quantum: f64,
    /// Per vertex and wedge (`v << shift | b`): `[near, far]` in quanta.
    fans: Vec<[u16; 2]>,
    /// The box `[u0, u1] x [v0, v1]` (cells) of the points that keep the clearance plus the
    /// margin from the map's outside.
    inner: [f64; 4],
    /// The least `min(|dx|, |dy|) / length` of a segment the fan calls hidden (see
    /// [`INTERIOR_MIN_CROSSING`]).
    min_crossing: f64,
}

/// With [`Touch::Allowed`], a segment is called hidden only when its direction is at least
/// this far from both axes (`min(|dx|, |dy|)` over its length, some 3 degrees): a segment
/// along a grid line runs between two occupied squares of one rectangle and crosses neither
/// interior, and one nearly along it may keep within the interior test's slack of the line
/// for long. Past the entry of a rectangle shrunk by the margin, the segment runs on for the
/// margin inside the rectangle, and so far from both axes it cannot keep within the slack of
/// grid lines for that long (within `4 slack / 0.05`, less than the margin).
const INTERIOR_MIN_CROSSING: f64 = 0.05;

/// The diamond angle of the direction `(x, y)`: in `[0, 4]`, one unit a quarter turn, rising
/// with the angle from the `+x` axis (NaN for the null vector).
#[inline]
pub(super) fn pseudo_angle(x: f64, y: f64) -> f64 {
    if y >= 0.0 {
        if x >= 0.0 {
            y / (x + y)
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// A direction whose diamond angle is `q` (any real: taken modulo 4), on the unit diamond.
fn direction(q: f64) -> (f64, f64) {
    let q = q.rem_euclid(4.0);
    let k = q.floor();
    let f = q - k;
    match k as u8 {
        0 => (1.0 - f, f),
        1 => (-f, 1.0 - f),
        2 => (f - 1.0, -f),
        _ => (f, f - 1.0),
    }
}

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]`, cells.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn widened(&self, by: f64) -> Rect {
        Rect {
            x0: self.x0 - by,
            y0: self.y0 - by,
            x1: self.x1 + by,
            y1: self.y1 + by,
        }
    }

    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }

    fn distance(&self, (x, y): (f64, f64)) -> f64 {
        let dx = (self.x0 - x).max(x - self.x1).max(0.0);
        let dy = (self.y0 - y).max(y - self.y1).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    fn corners(&self) -> [(f64, f64); 4] {
        [
            (self.x0, self.y0),
            (self.x1, self.y0),
            (self.x0, self.y1),
            (self.x1, self.y1),
        ]
    }

    /// How far from `a` (outside) the ray in direction `u` enters the rectangle, given that it
    /// meets it.
    fn entry(&self, (ax, ay): (f64, f64), (ux, uy): (f64, f64)) -> f64 {
        let slab = |a: f64, u: f64, lo: f64, hi: f64| {
            if u > 0.0 {
                (lo - a) / u
            } else if u < 0.0 {
                (hi - a) / u
            } else {
                f64::NEG_INFINITY
            }
        };
        let t = slab(ax, ux, self.x0, self.x1).max(slab(ay, uy, self.y0, self.y1));
        t * (ux * ux + uy * uy).sqrt()
    }
}

/// Slack on diamond angles (units): a wedge counts the directions this far beyond its sides,
/// and where the build decides which side of a wedge's side a point lies, it takes the
/// conservative one. A diamond angle rounds by about 1e-15 (the direction is one rounded
/// subtraction per axis, the angle a division and an addition), far below this: the slack is a
/// margin, which no test can see fail.
const ANGLE_SLACK: f64 = 1e-9;

impl Rect {
    /// Lowers `near[b]` (per wedge, `per_unit` wedges a unit) to the distance from `a` (outside)
    /// to the part of the rectangle in the directions of wedge `b`, for every wedge with such a
    /// part.
    fn lower_near(&self, a: (f64, f64), per_unit: f64, near: &mut [f64]) {
        let wedges = near.len() as i64;
        let (lo, hi, _) = span(self, a);
        let first = wedge_of(lo - ANGLE_SLACK, per_unit);
        let last = wedge_of(hi + ANGLE_SLACK, per_unit).min(first + wedges - 1);
        let full = self.distance(a);
        // The nearest point of the whole rectangle, in the span's frame.
        let foot = (a.0.clamp(self.x0, self.x1), a.1.clamp(self.y0, self.y1));
        let foot_q = unwrap(pseudo_angle(foot.0 - a.0, foot.1 - a.1), (lo + hi) * 0.5);
        for b in first..=last {
            let (qa, qb) = wedge_sides(b, per_unit);
            // The nearest point of the part in the wedge is the foot when it lies in it, else
            // where a side of the wedge enters the rectangle (the part is convex).
            let d = if foot_q >= qa - ANGLE_SLACK && foot_q <= qb + ANGLE_SLACK {
                full
            } else {
                let side = |q: f64| {
                    if q > lo + ANGLE_SLACK && q < hi - ANGLE_SLACK {
                        self.entry(a, direction(q))
                    } else if q >= lo - ANGLE_SLACK && q <= hi + ANGLE_SLACK {
                        full // too near the span's edge to tell
                    } else {
                        f64::INFINITY
                    }
                };
                let d = side(qa).min(side(qb));
                if d.is_finite() {
                    d
                } else {
                    full
                }
            };
            let x = &mut near[(b & (wedges - 1)) as usize];
            *x = x.min(d);
        }
    }

    /// Whether `a` is a corner of the rectangle.
    fn has_corner(&self, a: (f64, f64)) -> bool {
        (a.0 == self.x0 || a.0 == self.x1) && (a.1 == self.y0 || a.1 == self.y1)
    }

    /// Lowers `near` to 0 in the wedges that meet the quadrant the rectangle fills from its
    /// corner `a`: segments that leave `a` in any other direction miss it but at `a`.
    fn lower_near_own(&self, a: (f64, f64), per_unit: f64, near: &mut [f64]) {
        let wedges = near.len() as i64;
        let quadrant = match (self.x0 >= a.0, self.y0 >= a.1) {
            (true, true) => 0.0,
            (false, true) => 1.0,
            (false, false) => 2.0,
            (true, false) => 3.0,
        };
        let first = wedge_of(quadrant - ANGLE_SLACK, per_unit);
        for b in first..=wedge_of(quadrant + 1.0 + ANGLE_SLACK, per_unit) {
            near[(b & (wedges - 1)) as usize] = 0.0;
        }
    }

    /// Lowers `far[b]` to the farthest the rectangle is entered by a ray from `a` (outside) in
    /// wedge `b`, for every wedge inside its span (a hair inside it).
    fn lower_far(&self, a: (f64, f64), per_unit: f64, far: &mut [f64]) {
        let wedges = far.len() as i64;
        let (lo, hi, corners) = span(self, a);
        let first = ((lo + 2.0 * ANGLE_SLACK) * per_unit).ceil() as i64;
        let last = ((hi - 2.0 * ANGLE_SLACK) * per_unit).floor() as i64 - 1;
        for b in first..=last {
            let (qa, qb) = wedge_sides(b, per_unit);
            let mut reach = self
                .entry(a, direction(qa))
                .max(self.entry(a, direction(qb)));
            for (&q, c) in corners.iter().zip(self.corners()) {
                if q > qa && q < qb {
                    reach = reach.max((c.0 - a.0).hypot(c.1 - a.1));
                }
            }
            let x = &mut far[(b & (wedges - 1)) as usize];
            *x = x.min(reach);
        }
    }
}

/// The diamond angles of the sides of wedge `b` (unwrapped), widened by [`ANGLE_SLACK`]: every
/// direction a query may find in wedge `b`.
fn wedge_sides(b: i64, per_unit: f64) -> (f64, f64) {
    (
        b as f64 / per_unit - ANGLE_SLACK,
        (b + 1) as f64 / per_unit + ANGLE_SLACK,
    )
}

/// The wedge of diamond angle `q`, unwrapped (any integer; the table's index is it modulo the
/// wedge count).
fn wedge_of(q: f64, per_unit: f64) -> i64 {
    (q * per_unit).floor() as i64
}

/// The diamond angle `q` moved by whole turns to within two units of `around`.
fn unwrap(q: f64, around: f64) -> f64 {
    let mut o = q - around;
    o -= 4.0 * (o / 4.0).round();
    around + o
}

/// The occupied cells of `grid` as rectangles (each row's runs, a run merged into the one above
/// it when they span the same columns).
fn occupied_rects(grid: &OccupancyGrid) -> Vec<Rect> {
    let (w, h) = (grid.width(), grid.height());
    let mut done = Vec::new();
    // Open rectangles: (first column, end column, first row), ordered by column.
    let mut open: Vec<(usize, usize, usize)> = Vec::new();
    let mut next: Vec<(usize, usize, usize)> = Vec::new();
    let close = |done: &mut Vec<Rect>, (x0, x1, y0): (usize, usize, usize), y1: usize| {
        done.push(Rect {
            x0: x0 as f64,
            y0: y0 as f64,
            x1: x1 as f64,
            y1: y1 as f64,
        });
    };
    for y in 0..=h {
        next.clear();
        let mut k = 0;
        let mut x = 0;
        while y < h && x < w {
            if !grid.is_occupied(x as i64, y as i64) {
                x += 1;
                continue;
            }
            let x0 = x;
            while x < w && grid.is_occupied(x as i64, y as i64) {
                x += 1;
            }
            // Close the open rectangles that end before this run or differ from it.
            while k < open.len() && open[k].0 < x0 {
                close(&mut done, open[k], y);
                k += 1;
            }
            if k < open.len() && open[k].0 == x0 && open[k].1 == x {
                next.push(open[k]);
                k += 1;
            } else {
                next.push((x0, x, y));
            }
        }
        for &r in &open[k..] {
            close(&mut done, r, y);
        }
        std::mem::swap(&mut open, &mut next);
    }
    done
}

/// The diamond-angle span `[lo, hi]` (`lo` may be below 0 and `hi` above 4: unwrapped round the
/// rectangle's centre) of the rectangle `r` seen from `a` outside it, with each corner's
/// unwrapped angle.
fn span(r: &Rect, (ax, ay): (f64, f64)) -> (f64, f64, [f64; 4]) {
    let centre = pseudo_angle((r.x0 + r.x1) * 0.5 - ax, (r.y0 + r.y1) * 0.5 - ay);
    let mut angles = [0.0; 4];
    let (mut lo, mut hi) = (centre, centre);
    for (q, (cx, cy)) in angles.iter_mut().zip(r.corners()) {
        *q = unwrap(pseudo_angle(cx - ax, cy - ay), centre);
        lo = lo.min(*q);
        hi = hi.max(*q);
    }
    (lo, hi, angles)
}

impl SightFans {
    /// The fans of the vertices `apex` (cell units) of `grid` for the segment test `touch`,
    /// within `room` bytes; `None` when fewer than [`MIN_WEDGES`] wedges fit or the build would
    /// visit more than [`MAX_PAIRS`] pairs. A vertex not inside the map by the clearance (and
    /// the margin) settles nothing; one free with the clearance is outside every rectangle (or,
    /// with [`Touch::Allowed`], at most on a corner of one).
    pub fn build(
        grid: &OccupancyGrid,
        apex: Vec<(f64, f64)>,
        touch: Touch,
        room: f64,
    ) -> Option<SightFans> {
        let n = apex.len();
        let rects = occupied_rects(grid);
        if n == 0 || n.saturating_mul(rects.len()) > MAX_PAIRS {
            return None;
        }
        let per_vertex = room / (n as f64 * 4.0 + f64::MIN_POSITIVE) - 16.0 / 4.0;
        let mut wedges = MAX_WEDGES;
        while wedges as f64 > per_vertex && wedges >= MIN_WEDGES {
            wedges /= 2;
        }
        if wedges < MIN_WEDGES {
            return None;
        }
        let shift = wedges.trailing_zeros();
        let per_unit = (wedges / 4) as f64;
        let (w, h) = (grid.width() as f64, grid.height() as f64);
        let largest = (w + 2.0).hypot(h + 2.0) + 1.0;
        let quantum = super::table::quantum_for(largest);
        let clearance = match touch {
            Touch::Blocks { clearance_cells } => clearance_cells,
            Touch::Allowed => 0.0,
        };
        let keep = clearance + SIGHT_MARGIN_CELLS;
        let inner = [keep, keep, w - keep, h - keep];
        let inside =
            |(u, v): (f64, f64)| u > inner[0] && u < inner[2] && v > inner[1] && v < inner[3];
        let mut near = vec![f64::INFINITY; wedges];
        let mut far = vec![f64::INFINITY; wedges];
        let mut fans = Vec::with_capacity(n * wedges);
        for &a in &apex {
            near.fill(f64::INFINITY);
            far.fill(f64::INFINITY);
            if !inside(a) {
                near.fill(0.0);
            }
            for r in rects.iter().filter(|_| inside(a)) {
                match touch {
                    Touch::Allowed if r.has_corner(a) => r.lower_near_own(a, per_unit, &mut near),
                    _ => {
                        let wide = r.widened(keep);
                        if wide.contains(a) {
                            near.fill(0.0);
                        } else {
                            wide.lower_near(a, per_unit, &mut near);
                        }
                    }
                }
                // Blocked where the segment touches the square, or (interiors) enters it by
                // more than the margin.
                let solid = match touch {
                    Touch::Blocks { .. } => *r,
                    Touch::Allowed => r.widened(-SIGHT_MARGIN_CELLS),
                };
                if !solid.contains(a) {
                    solid.lower_far(a, per_unit, &mut far);
                }
            }
            fans.extend(near.iter().zip(&far).map(|(&nd, &fd)| {
                let near_q = (nd / quantum).floor().clamp(0.0, f64::from(NO_FAR - 1)) as u16;
                let far_q = (fd / quantum).ceil();
                let far_q = if far_q < f64::from(NO_FAR) {
                    far_q as u16
                } else {
                    NO_FAR
                };
                [near_q, far_q]
            }));
        }
        let min_crossing = match touch {
            Touch::Blocks { .. } => 0.0,
            Touch::Allowed => INTERIOR_MIN_CROSSING,
        };
        Some(SightFans {
            min_crossing,
            inner,
            apex,
            shift,
            scale: per_unit,
            quantum,
            fans,
        })
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.fans.capacity() * 4 + self.apex.capacity() * 16
    }

    /// Whether the segment from vertex `v` to the point `p` (cell units) is free with the
    /// clearance, as the segment test would answer, or `None` when the fan cannot tell.
    #[inline]
    pub fn settles(&self, v: u32, p: (f64, f64)) -> Option<bool> {
        let a = *self.apex.get(v as usize)?;
        // The map is convex, so a segment keeps from its outside what its ends keep; the
        // vertices keep the clearance (and NaN fails this).
        let [u0, v0, u1, v1] = self.inner;
        if !(p.0 > u0 && p.0 < u1 && p.1 > v0 && p.1 < v1) {
            return None;
        }
        let (dx, dy) = (p.0 - a.0, p.1 - a.1);
        let d2 = dx * dx + dy * dy;
        if d2 < MIN_SIGHT_CELLS * MIN_SIGHT_CELLS {
            return None;
        }
        let mask = (1usize << self.shift) - 1;
        let b = (pseudo_angle(dx, dy) * self.scale) as usize & mask;
        let [near, far] = self.fans[(v as usize) << self.shift | b];
        let d = d2.sqrt();
        if d < f64::from(near) * self.quantum - SIGHT_MARGIN_CELLS {
            Some(true)
        } else if far != NO_FAR
            && d > f64::from(far) * self.quantum + SIGHT_MARGIN_CELLS
            && dx.abs().min(dy.abs()) >= self.min_crossing * d
        {
            Some(false)
        } else {
            None
        }
    }
}
