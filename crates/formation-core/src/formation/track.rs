//! The reference path extended by straight lines before the start and after the goal (followers
//! start behind the reference point and stop behind it), the Barfoot-Clark robot kinematics on it
//! (DESIGN.md section 7, eqs. 4-8), and exact clearance tests of offset tracks.

use crate::obstacles::{ObstacleMap, SLACK_CELLS};
use crate::smooth::{Clothoid, Piece, Pose};
use crate::trajectory::ReferencePath;
use nalgebra::{Point2, Vector2};
use std::cell::{Cell, OnceCell};

/// Rounding allowed in the inner-radius test of [`Track::band_is_free`]: the smoothing's radius
/// floor is `|q| + min_inner` exactly, so a robot on such an arc sits on the limit, not inside it.
const INNER_TOLERANCE_M: f64 = 1e-9;

/// The reference path with its straight extensions.
#[derive(Debug, Clone)]
pub(crate) struct Track<'a> {
    pub path: &'a ReferencePath,
    start: Pose,
    end: Pose,
    /// `(sin, cos)` of the start and end headings (the extensions' normals).
    start_sin_cos: (f64, f64),
    end_sin_cos: (f64, f64),
    length: f64,
    /// The stretch the distance transform last proved free ([`Track::clear_by_distance`]):
    /// `(map id, s_lo, s_hi, reach)`, every band within `[s_lo, s_hi]` whose robots stay within
    /// `reach` of the track is clear on that map. Empty when `s_lo > s_hi`.
    free: Cell<(u64, f64, f64, f64)>,
    /// [`Track::curvature_bounds`]' table, built on its first call (most tracks never ask).
    curvature_table: OnceCell<CurvatureTable>,
    /// The first piece of the last [`Track::curvature_bounds`] range (a hint for the next).
    curvature_hint: Cell<usize>,
    /// Whether the path's heading is continuous at every joint (to [`TANGENT_TOLERANCE_RAD`]),
    /// found on the first band test that asks ([`clear_near_offset`] needs it).
    tangent_continuous: OnceCell<bool>,
}

/// Largest heading jump at a joint that counts as none, radians: at the robots' offsets it moves
/// them by far less than [`POINT_ACCEPT_MARGIN_M`].
const TANGENT_TOLERANCE_RAD: f64 = 1e-6;

/// The heading at the start and at the end of a piece (as the piece's geometry gives it).
fn end_headings(piece: &Piece) -> (f64, f64) {
    match piece {
        Piece::Line(l) => {
            let d = l.end - l.start;
            let h = d.y.atan2(d.x);
            (h, h)
        }
        Piece::Arc(a) => {
            let turn = if a.sweep_rad >= 0.0 { 1.0 } else { -1.0 };
            let h0 = a.start_angle_rad + turn * std::f64::consts::FRAC_PI_2;
            (h0, h0 + a.sweep_rad)
        }
        Piece::Clothoid(c) => (
            c.start.heading_rad,
            c.start.heading_rad
                + c.curvature_start * c.length_m
                + 0.5 * c.sharpness * c.length_m * c.length_m,
        ),
    }
}

/// Whether each piece of `path` starts with the heading the one before it ends with (to
/// [`TANGENT_TOLERANCE_RAD`], modulo a full turn).
fn is_tangent_continuous(path: &ReferencePath) -> bool {
    let tau = std::f64::consts::TAU;
    let mut prev: Option<f64> = None;
    for piece in path.pieces() {
        let (h0, h1) = end_headings(piece);
        if let Some(p) = prev {
            let d = (h0 - p).rem_euclid(tau);
            let jump = d.min(tau - d);
            if jump.is_nan() || jump > TANGENT_TOLERANCE_RAD {
                return false;
            }
        }
        prev = Some(h1);
    }
    true
}

/// Sparse table of the curvature extremes of runs of whole pieces: level `j` holds, for every
/// run of `2^j` pieces starting at piece `i`, `[k_min, k_max, max |sharpness|]` over the run, at
/// `j * n + i` (`n` pieces). Level 0 holds each piece's curvature at its two ends, as the walk
/// over the pieces computes them (`curvature_at(0)` and `curvature_at(end - start)` with the
/// running sums of `ReferencePath`), so that a look-up takes the same values.
#[derive(Debug, Clone, Default)]
struct CurvatureTable {
    n: usize,
    runs: Vec<[f64; 3]>,
}

impl CurvatureTable {
    fn new(path: &ReferencePath) -> Self {
        let pieces = path.pieces();
        let n = pieces.len();
        let mut runs = Vec::with_capacity(n * (usize::BITS - n.leading_zeros()) as usize);
        let starts = path.piece_starts_m();
        for (i, piece) in pieces.iter().enumerate() {
            let (k0, k1) = (
                piece.curvature_at(0.0),
                piece.curvature_at(starts[i + 1] - starts[i]),
            );
            let sharpness = match piece {
                Piece::Clothoid(c) => c.sharpness.abs(),
                _ => 0.0,
            };
            runs.push([k0.min(k1), k0.max(k1), sharpness]);
        }
        let mut width = 1;
        while 2 * width <= n {
            let below = runs.len() - n;
            for i in 0..n {
                let merged = if i + 2 * width <= n {
                    merge(runs[below + i], runs[below + i + width])
                } else {
                    [f64::INFINITY, f64::NEG_INFINITY, 0.0]
                };
                runs.push(merged);
            }
            width *= 2;
        }
        CurvatureTable { n, runs }
    }

    /// The extremes over whole pieces `first..=last` (`first <= last < n`).
    fn query(&self, first: usize, last: usize) -> [f64; 3] {
        let count = last - first + 1;
        let level = (usize::BITS - 1 - count.leading_zeros()) as usize;
        let base = level * self.n;
        merge(
            self.runs[base + first],
            self.runs[base + last + 1 - (1 << level)],
        )
    }

    /// The extremes over the part `[lo, hi]` of piece `i` of `path` (which meets it):
    /// `Piece::curvature_at` at both ends of the part for a clothoid (whose curvature varies),
    /// level 0's value for a line or an arc (constant).
    fn part(&self, path: &ReferencePath, i: usize, lo: f64, hi: f64) -> [f64; 3] {
        let starts = path.piece_starts_m();
        let (start, end) = (starts[i], starts[i + 1]);
        match &path.pieces()[i] {
            piece @ Piece::Clothoid(c) => {
                let (u, w) = (lo.max(start), hi.min(end));
                let (ku, kw) = (piece.curvature_at(u - start), piece.curvature_at(w - start));
                [ku.min(kw), ku.max(kw), c.sharpness.abs()]
            }
            _ => self.runs[i],
        }
    }
}

/// The extremes of two runs together.
fn merge(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0].min(b[0]), a[1].max(b[1]), a[2].max(b[2])]
}

/// A quick accept around a band's own middle offset point `P = r(m) + q_mid n(m)` (`m` the
/// middle of `[s_a, s_b]`, `centre` and `normal` the pose and left normal there), before the
/// exact test: a robot at `s` with offset `q` within `half` of `q_mid` is within
/// `|s - m| + half + |q_mid| |n(s) - n(m)|` of `P` (unit speed), and on a path whose heading is
/// continuous (the caller's condition: [`is_tangent_continuous`], the smoothing's paths are)
/// `|n(s) - n(m)| <= |theta(s) - theta(m)| <= |s - m| k_max` (`k_max` at least the largest `|K|`
/// of the pieces met; the extensions are straight). So where every occupied square (and the
/// map border) is farther from `P` than `(s_b - s_a) / 2 (1 + |q_mid| k_max) + clearance`
/// (`clearance` already widened by `half`) plus [`POINT_ACCEPT_MARGIN_M`], every robot of the
/// band clears by more than the exact tests' own allowances: they accept it too, so the answer
/// is theirs. Exact (the distance from `P` to the squares near it, the distance transform
/// farther out), never sampled: a `false` only means "test exactly".
#[allow(clippy::too_many_arguments)]
fn clear_near_offset(
    map: &ObstacleMap,
    s_a: f64,
    s_b: f64,
    q_mid: f64,
    clearance: f64,
    k_max: f64,
    centre: Pose,
    normal: Vector2<f64>,
) -> bool {
    let radius = 0.5 * (s_b - s_a) * (1.0 + q_mid.abs() * k_max) + clearance;
    map.point_clears(
        centre.position + q_mid * normal,
        radius + POINT_ACCEPT_MARGIN_M,
    )
}

/// What [`clear_near_offset`] keeps beyond the band's reach, metres: more than twice the
/// 2 mm by which the exact clothoid test's covering arcs may deviate (smooth/clothoid.rs), so
/// that a band it accepts is one every exact test accepts.
const POINT_ACCEPT_MARGIN_M: f64 = 0.01;

/// No stretch proven free yet.
const NO_STRETCH: (u64, f64, f64, f64) = (0, 1.0, 0.0, f64::NEG_INFINITY);

/// A robot's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Position, metres.
    pub position: Point2<f64>,
    /// Heading, radians.
    pub heading_rad: f64,
    /// Speed, m/s (negative would mean reversing).
    pub v_mps: f64,
    /// Turn rate, rad/s.
    pub omega_radps: f64,
    /// Curvature of the robot's own path, 1/m.
    pub curvature: f64,
    /// Arc length of the robot's point along the reference, metres (`d + p`).
    pub s_m: f64,
    /// Offset along the path, metres.
    pub p_m: f64,
    /// Offset to the left, metres.
    pub q_m: f64,
}

/// The range of the curvature over a stretch of track ([`Track::curvature_bounds`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CurvatureBounds {
    /// Smallest curvature, 1/m.
    pub k_min: f64,
    /// Largest curvature, 1/m.
    pub k_max: f64,
    /// Largest `|dK/ds|` of a clothoid in the stretch, 1/m^2 (0 on lines and arcs only).
    pub max_abs_sharpness: f64,
}

impl<'a> Track<'a> {
    pub fn new(path: &'a ReferencePath) -> Self {
        let length = path.length_m();
        let (start, end) = (path.pose_at(0.0), path.pose_at(length));
        Track {
            path,
            start,
            end,
            start_sin_cos: (start.heading_rad.sin(), start.heading_rad.cos()),
            end_sin_cos: (end.heading_rad.sin(), end.heading_rad.cos()),
            length,
            free: Cell::new(NO_STRETCH),
            curvature_table: OnceCell::new(),
            curvature_hint: Cell::new(0),
            tangent_continuous: OnceCell::new(),
        }
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// [`Track::pose`] and the unit normal to the left of the heading, `(-sin, cos)` (the same
    /// values as computed from the heading, from caches where the track is straight).
    pub fn pose_and_normal(&self, s: f64) -> (Pose, f64, Vector2<f64>) {
        let (pose, k, (sn, cs)) = if s < 0.0 {
            let (pose, k) = self.pose(s);
            (pose, k, self.start_sin_cos)
        } else if s > self.length {
            let (pose, k) = self.pose(s);
            (pose, k, self.end_sin_cos)
        } else {
            self.path.pose_curvature_sin_cos_at(s)
        };
        (pose, k, Vector2::new(-sn, cs))
    }

    /// [`Track::pose_and_normal`] for a walker with its own piece hint (start with 0; see
    /// `ReferencePath::pose_curvature_sin_cos_from`): a walk on instead of a binary search where
    /// `s` mostly increases; the same values to rounding.
    #[inline(always)]
    pub fn pose_and_normal_from(&self, s: f64, hint: &mut usize) -> (Pose, f64, Vector2<f64>) {
        if s < 0.0 || s > self.length {
            return self.pose_and_normal(s);
        }
        let (pose, k, (sn, cs)) = self.path.pose_curvature_sin_cos_from(s, hint);
        (pose, k, Vector2::new(-sn, cs))
    }

    /// Pose and curvature at arc length `s` (any real `s`).
    pub fn pose(&self, s: f64) -> (Pose, f64) {
        if s < 0.0 {
            let p = self.start.position + s * self.start.direction();
            (
                Pose {
                    position: p,
                    heading_rad: self.start.heading_rad,
                },
                0.0,
            )
        } else if s > self.length {
            let p = self.end.position + (s - self.length) * self.end.direction();
            (
                Pose {
                    position: p,
                    heading_rad: self.end.heading_rad,
                },
                0.0,
            )
        } else {
            self.path.pose_and_curvature_at(s)
        }
    }

    /// The range of the curvature `K(s)` over track arc lengths `[s_a, s_b]` (the extensions are
    /// straight) and the largest `|dK/ds|` of a clothoid piece meeting it. `K` is linear on every
    /// piece, so its extremes are at the ends of the pieces' parts in the range: exact. The two
    /// pieces at the ends of the range are evaluated where the range cuts them, the whole pieces
    /// between them are looked up in a sparse table of their extremes (built on the first call):
    /// two binary searches and O(1) instead of a walk over the pieces.
    pub fn curvature_bounds(&self, s_a: f64, s_b: f64) -> CurvatureBounds {
        let mut b = CurvatureBounds {
            k_min: f64::INFINITY,
            k_max: f64::NEG_INFINITY,
            max_abs_sharpness: 0.0,
        };
        let mut include = |r: [f64; 3]| {
            b.k_min = b.k_min.min(r[0]);
            b.k_max = b.k_max.max(r[1]);
            b.max_abs_sharpness = b.max_abs_sharpness.max(r[2]);
        };
        let n = self.path.pieces().len();
        if s_a < 0.0 || s_b > self.length || n == 0 {
            include([0.0, 0.0, 0.0]);
        }
        let (lo, hi) = (s_a.max(0.0), s_b.min(self.length));
        if lo <= hi && n > 0 {
            let t = self
                .curvature_table
                .get_or_init(|| CurvatureTable::new(self.path));
            let starts = self.path.piece_starts_m();
            // The pieces that meet [lo, hi]: from the first that ends at or after `lo` to the
            // last that starts at or before `hi` (the walk's stopping rule). The callers ask in
            // increasing order: try the previous answer's first piece and the next one.
            let holds = |i: usize| i < n && (i == 0 || starts[i] < lo) && starts[i + 1] >= lo;
            let hint = self.curvature_hint.get();
            let first = if holds(hint) {
                hint
            } else if holds(hint + 1) {
                hint + 1
            } else {
                self.path.first_piece_ending_at_or_after(lo).min(n - 1)
            };
            self.curvature_hint.set(first);
            let mut last = first;
            while last + 1 < n && starts[last + 1] <= hi {
                last += 1;
                if last == first + 4 {
                    // A long range: the last piece by a binary search.
                    last += starts[last + 1..n].partition_point(|&x| x <= hi);
                    break;
                }
            }
            include(t.part(self.path, first, lo, hi));
            if last > first {
                include(t.part(self.path, last, lo, hi));
            }
            if last > first + 1 {
                include(t.query(first + 1, last - 1));
            }
        }
        b
    }

    /// Barfoot-Clark: the state of a robot with offsets `p(d)` (with `dp/dd`) and `q(s)` (with
    /// `q'`, `q''`) when the reference has travelled `d` at speed `v_r`.
    ///
    /// `S = sgn(1 - qK)`, `Q = sqrt(q'^2 + (1 - qK)^2)`, `v = S Q ds/dt` with `ds/dt = v_r (1 + p')`,
    /// `K_i = (S / Q) [K + ((1 - qK) q'' + K q'^2) / Q^2]`, `omega = v K_i`, and the heading of the
    /// offset curve `theta_r + atan2(q', 1 - qK)`.
    #[allow(clippy::too_many_arguments)]
    pub fn robot_state(
        &self,
        d: f64,
        v_r: f64,
        p: f64,
        dp: f64,
        q: f64,
        dq: f64,
        ddq: f64,
    ) -> RobotState {
        let s = d + p;
        let (pose, k, n) = self.pose_and_normal(s);
        barfoot_clark(pose, k, n, s, v_r, p, dp, q, dq, ddq)
    }

    /// Whether a robot of clearance `clearance_m` whose lateral offset stays within `[q_lo, q_hi]`
    /// over track arc lengths `[s_a, s_b]` is clear of every obstacle: the band of offsets is tested
    /// exactly as its middle offset curve with the clearance widened by half the band (which
    /// contains the band's Minkowski sum). Also `false` where the band reaches an arc's centre
    /// side within `min_inner_m` (the inner robot would stop or reverse there).
    #[allow(clippy::too_many_arguments)]
    pub fn band_is_free(
        &self,
        map: &ObstacleMap,
        s_a: f64,
        s_b: f64,
        q_lo: f64,
        q_hi: f64,
        clearance_m: f64,
        min_inner_m: f64,
    ) -> bool {
        let (q_mid, half) = ((q_lo + q_hi) / 2.0, (q_hi - q_lo) / 2.0);
        let clearance = clearance_m + half;
        let (lo, hi) = (s_a.max(0.0), s_b.min(self.length));
        // Where the band reaches an arc's or a clothoid's centre side within `min_inner_m`: no
        // (a property of the path, not of the map).
        let too_tight = |piece: &Piece| match piece {
            Piece::Line(_) => false,
            Piece::Arc(a) => {
                // Offset q to the left moves the point toward the centre on a left turn.
                let radius = a.radius_m - a.sweep_rad.signum() * q_mid;
                radius - half < min_inner_m - INNER_TOLERANCE_M
            }
            // The inner edge of the band is the one that stops first.
            Piece::Clothoid(c) => [c.curvature_start, c.curvature_end()].iter().any(|&k| {
                [q_lo, q_hi].iter().any(|&q| {
                    q * k > 0.0 && 1.0 / k.abs() - q.abs() < min_inner_m - INNER_TOLERANCE_M
                })
            }),
        };
        // The largest |K| of the pieces met (for the quick accept around the offset point).
        let mut k_max = 0.0_f64;
        if !self.all_parts(lo, hi, |piece, _, _, _| {
            k_max = k_max.max(match piece {
                Piece::Line(_) => 0.0,
                Piece::Arc(a) => 1.0 / a.radius_m,
                Piece::Clothoid(c) => c.curvature_start.abs().max(c.curvature_end().abs()),
            });
            !too_tight(piece)
        }) {
            return false;
        }
        let reach = q_lo.abs().max(q_hi.abs()) + clearance_m;
        if self.remembered_free(map, s_a, s_b, reach) {
            return true;
        }
        // The middle pose once for both quick accepts (`pose_and_normal`'s pose is `pose`'s).
        let mid = 0.5 * (s_a + s_b);
        let (centre, _, normal) = self.pose_and_normal(mid);
        if self.clear_around(map, s_a, s_b, reach, centre) {
            return true;
        }
        if *self
            .tangent_continuous
            .get_or_init(|| is_tangent_continuous(self.path))
            && clear_near_offset(map, s_a, s_b, q_mid, clearance, k_max, centre, normal)
        {
            return true;
        }
        self.band_is_free_exactly(map, s_a, s_b, q_mid, clearance)
    }

    /// The exact part of [`Track::band_is_free`]: the offset curve at `q_mid` from `s_a` to
    /// `s_b` with clearance `clearance` (already widened by half the band).
    fn band_is_free_exactly(
        &self,
        map: &ObstacleMap,
        s_a: f64,
        s_b: f64,
        q_mid: f64,
        clearance: f64,
    ) -> bool {
        let offset_segment = |a: f64, b: f64| {
            let (pa, _, na) = self.pose_and_normal(a);
            let (pb, _) = self.pose(b);
            map.segment_is_free(
                pa.position + q_mid * na,
                pb.position + q_mid * na,
                clearance,
            )
        };
        let (lo, hi) = (s_a.max(0.0), s_b.min(self.length));
        // Extensions before the start and after the goal are straight.
        if s_a < 0.0 && !offset_segment(s_a, s_b.min(0.0)) {
            return false;
        }
        if s_b > self.length && !offset_segment(s_a.max(self.length), s_b) {
            return false;
        }
        self.all_parts(lo, hi, |piece, start, u, w| match piece {
            Piece::Line(_) => offset_segment(u, w),
            Piece::Arc(a) => {
                let sigma = a.sweep_rad.signum();
                let radius = a.radius_m - sigma * q_mid;
                let a0 = a.start_angle_rad + sigma * (u - start) / a.radius_m;
                let sweep = sigma * (w - u) / a.radius_m;
                map.arc_is_free(a.center, radius, a0, sweep, clearance)
            }
            Piece::Clothoid(c) => {
                if self.clothoid_part_by_chord(map, c, start, u, w, q_mid, clearance) {
                    return true;
                }
                // The part from the path's (anchored) pose at `u`: `c.part` would integrate
                // from the clothoid's start.
                Clothoid {
                    start: self.path.pose_at(u),
                    curvature_start: c.curvature_at(u - start),
                    sharpness: c.sharpness,
                    length_m: w - u,
                }
                .offset_is_free(map, q_mid, clearance, f64::NEG_INFINITY)
            }
        })
    }

    /// A quick accept of the offset curve at `q_mid` over the part `[u, w]` of clothoid `c`
    /// (which starts at track arc length `start`), before its exact test: the curve
    /// `c(s) = r(s) + q_mid n(s)` moves along the heading `theta(s)` at speed `1 - q_mid K > 0`
    /// (where `|q_mid| max |K| < 1`), and `theta` spans at most `dtheta = max |K| (w - u)` (`K`
    /// is linear: its largest `|K|` is at an end). The chord's direction is an average of those
    /// headings, so with `dtheta <= 1` every point of the curve projects onto the chord and lies
    /// within `(l / 2) sin(dtheta) <= l dtheta / 2` of it, `l <= (1 + |q_mid| max |K|) (w - u)`
    /// its length: the chord with the clearance widened by that is a superset. Exact (a `false`
    /// only means "test exactly"); the chunks are short, so the widening is millimetres.
    #[allow(clippy::too_many_arguments)]
    fn clothoid_part_by_chord(
        &self,
        map: &ObstacleMap,
        c: &Clothoid,
        start: f64,
        u: f64,
        w: f64,
        q_mid: f64,
        clearance: f64,
    ) -> bool {
        let k_max = c
            .curvature_at(u - start)
            .abs()
            .max(c.curvature_at(w - start).abs());
        let len = w - u;
        let turn = k_max * len;
        let qk = q_mid.abs() * k_max;
        // NaN fails both.
        if !(qk < 1.0 && turn <= 1.0) {
            return false;
        }
        let deviation = 0.5 * (1.0 + qk) * len * turn;
        let (pu, _, nu) = self.pose_and_normal(u);
        let (pw, _, nw) = self.pose_and_normal(w);
        map.segment_is_free(
            pu.position + q_mid * nu,
            pw.position + q_mid * nw,
            clearance + deviation,
        )
    }

    /// Whether `test(piece, start of the piece, u, w)` holds for the part `[u, w]` of every
    /// piece of the path that meets `[lo, hi]` (true if none does), in order, stopping at the
    /// first that fails.
    fn all_parts(
        &self,
        lo: f64,
        hi: f64,
        mut test: impl FnMut(&Piece, f64, f64, f64) -> bool,
    ) -> bool {
        if lo > hi {
            return true;
        }
        // Pieces that end before `lo` do not meet the range: start at the first one that does
        // not (`starts_m` is the same running sum a walk from the start would compute).
        let first = self.path.first_piece_ending_at_or_after(lo);
        let mut start = self.path.start_of_piece_m(first);
        for piece in &self.path.pieces()[first..] {
            let len = piece.length_m();
            let (u, w) = (lo.max(start), hi.min(start + len));
            if u <= w && !test(piece, start, u, w) {
                return false;
            }
            start += len;
            if start > hi {
                break;
            }
        }
        true
    }

    /// A quick accept by the distance transform: every point of the track within `[s_a, s_b]`
    /// is within `(s_b - s_a) / 2` of the point at the middle (the track has unit speed), so a
    /// robot whose offset is at most `reach_m - clearance` from it is inside the disc of radius
    /// `(s_b - s_a) / 2 + reach_m` around that point; if the middle point's cell is farther
    /// than that from every occupied square and the map border, the band is free. Exact, never
    /// sampled: a `false` only means "test exactly".
    ///
    /// The same argument proves a whole stretch: with clearance `C` at the middle point's cell,
    /// every point within `delta = C - reach_m - 2 slack` of it along the track (and every robot
    /// within `reach_m` of those) is clear, so the stretch `mid +- delta` (shrunk by 0.1 % against
    /// rounding) is remembered and later bands inside it with no larger reach on the same map are
    /// accepted without a pose or a look-up (the chunks of one robot's track come in order).
    #[cfg(test)]
    fn clear_by_distance(&self, map: &ObstacleMap, s_a: f64, s_b: f64, reach_m: f64) -> bool {
        self.remembered_free(map, s_a, s_b, reach_m)
            || self.clear_around(map, s_a, s_b, reach_m, self.pose(0.5 * (s_a + s_b)).0)
    }

    /// The memo part of [`Track::clear_by_distance`]: `[s_a, s_b]` inside the stretch last
    /// proven free, with no larger reach, on the same map.
    fn remembered_free(&self, map: &ObstacleMap, s_a: f64, s_b: f64, reach_m: f64) -> bool {
        let (id, lo, hi, reach) = self.free.get();
        id == map.id() && lo <= s_a && s_b <= hi && reach_m <= reach
    }

    /// The distance-transform part of [`Track::clear_by_distance`], with `centre` the pose at
    /// the middle of `[s_a, s_b]` (what `pose` gives there); remembers the stretch it proves.
    fn clear_around(
        &self,
        map: &ObstacleMap,
        s_a: f64,
        s_b: f64,
        reach_m: f64,
        centre: Pose,
    ) -> bool {
        let mid = 0.5 * (s_a + s_b);
        let radius = 0.5 * (s_b - s_a) + reach_m;
        let grid = map.grid();
        match grid.cell_at(centre.position) {
            Some((ix, iy)) => {
                // The exact tests count touching within SLACK_CELLS as blocked: keep twice that.
                let slack = 2.0 * SLACK_CELLS * grid.resolution_m();
                let c = map.cell_clearance_m(ix, iy);
                let free = c > radius + slack;
                if free {
                    let delta = (c - reach_m - slack) * 0.999;
                    self.free.set((map.id(), mid - delta, mid + delta, reach_m));
                }
                free
            }
            None => false,
        }
    }
}

impl Track<'_> {
    /// [`Track::robot_state`] for a robot sampled in time order with its own piece hint
    /// (`ReferencePath::pose_curvature_sin_cos_from`; start with 0), so that several robots can
    /// be sampled in one pass over time without a binary search per sample and with fewer libm
    /// calls. The same Barfoot-Clark formulas; the state agrees with `robot_state`'s to rounding
    /// (bit for bit on lines and the extensions).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn robot_state_from(
        &self,
        hint: &mut usize,
        d: f64,
        v_r: f64,
        p: f64,
        dp: f64,
        q: f64,
        dq: f64,
        ddq: f64,
    ) -> RobotState {
        let s = d + p;
        let (pose, k, n) = self.pose_and_normal_from(s, hint);
        barfoot_clark(pose, k, n, s, v_r, p, dp, q, dq, ddq)
    }
}

/// The Barfoot-Clark state of [`Track::robot_state`] from the reference pose, curvature `k` and
/// left normal `n` at track arc length `s` (shared by the look-up and the walking variant).
#[allow(clippy::too_many_arguments)]
#[inline]
fn barfoot_clark(
    pose: Pose,
    k: f64,
    n: Vector2<f64>,
    s: f64,
    v_r: f64,
    p: f64,
    dp: f64,
    q: f64,
    dq: f64,
    ddq: f64,
) -> RobotState {
    let w = 1.0 - q * k;
    let sign = if w >= 0.0 { 1.0 } else { -1.0 };
    let big_q = (dq * dq + w * w).sqrt();
    let ds_dt = v_r * (1.0 + dp);
    let v = sign * big_q * ds_dt;
    let curvature = sign / big_q * (k + (w * ddq + k * dq * dq) / (big_q * big_q));
    RobotState {
        position: pose.position + q * n,
        // atan2(+-0, x > 0) is +-0 exactly: skip the libm call where q is constant.
        heading_rad: pose.heading_rad
            + if dq == 0.0 && sign * w > 0.0 {
                sign * dq
            } else {
                (sign * dq).atan2(sign * w)
            },
        v_mps: v,
        omega_radps: v * curvature,
        curvature,
        s_m: s,
        p_m: p,
        q_m: q,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;
    use crate::smooth::{Arc, Line};

    /// The distance-transform accept never accepts a band the exact test rejects (lines and
    /// arcs, where the exact test is exact), and accepts a good share of the bands in open
    /// space.
    /// A line, a half circle of radius 4 m and a last line from (12, 10) to `end`.
    fn line_arc_line(end: Point2<f64>) -> ReferencePath {
        ReferencePath::from_pieces(&[
            Piece::Line(Line {
                start: Point2::new(2.0, 2.0),
                end: Point2::new(12.0, 2.0),
            }),
            Piece::Arc(Arc {
                center: Point2::new(12.0, 6.0),
                radius_m: 4.0,
                start_angle_rad: -std::f64::consts::FRAC_PI_2,
                sweep_rad: std::f64::consts::PI,
            }),
            Piece::Line(Line {
                start: Point2::new(12.0, 10.0),
                end,
            }),
        ])
    }

    #[test]
    fn quick_accept_implies_the_exact_test() {
        // A 40 x 40 map of 0.5 m cells, about 8 % occupied (a fixed LCG, deterministic).
        let (w, h) = (40, 40);
        let mut rnd = crate::test_rng::unit_lcg(12345);
        let cells: Vec<bool> = (0..w * h).map(|_| rnd() < 0.08).collect();
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let path = line_arc_line(Point2::new(4.0, 18.0));
        let track = Track::new(&path);
        let (mut quick, mut exact_free) = (0, 0);
        for _ in 0..20_000 {
            let s_a = -1.0 + rnd() * (track.length() + 2.0);
            let s_b = s_a + 0.02 + rnd() * 0.5;
            let q_lo = -0.6 + rnd() * 1.2;
            let q_hi = q_lo + rnd() * 0.3;
            let clearance = 0.05 + rnd() * 0.3;
            let (q_mid, half) = ((q_lo + q_hi) / 2.0, (q_hi - q_lo) / 2.0);
            let exact = track.band_is_free_exactly(&map, s_a, s_b, q_mid, clearance + half);
            let reach = q_lo.abs().max(q_hi.abs()) + clearance;
            if track.clear_by_distance(&map, s_a, s_b, reach) {
                quick += 1;
                assert!(
                    exact,
                    "quick accept of a blocked band at s = [{s_a}, {s_b}]"
                );
            }
            exact_free += usize::from(exact);
        }
        assert!(
            quick > 1000,
            "only {quick} quick accepts of {exact_free} free bands"
        );
        // The remembered stretches: bands walked in order along the track (as the lateral
        // planner's chunks come), at shrinking levels and varying clearances, are accepted only
        // where the exact test accepts them, and the memo does accept some of them.
        let (mut remembered, mut walked) = (0, 0);
        for _ in 0..40 {
            let track = Track::new(&path);
            let q0 = -0.6 + rnd() * 1.2;
            let clearance = 0.05 + rnd() * 0.3;
            let chunk = 0.05 + rnd() * 0.1;
            let mut s_a = -1.0;
            while s_a < track.length() + 1.0 {
                let s_b = s_a + chunk;
                for f in [1.0, 0.5, 0.0] {
                    let q = f * q0;
                    let before = track.free.get();
                    let (id, lo, hi, reach) = before;
                    let from_memo =
                        id == map.id() && lo <= s_a && s_b <= hi && q.abs() + clearance <= reach;
                    let free = track.band_is_free(&map, s_a, s_b, q, q, clearance, 0.0);
                    let exact = track.band_is_free_exactly(&map, s_a, s_b, q, clearance);
                    assert!(
                        !free || exact,
                        "accepted a blocked band at s = [{s_a}, {s_b}]"
                    );
                    remembered += usize::from(free && from_memo);
                    walked += 1;
                }
                s_a = s_b;
            }
        }
        assert!(
            remembered > walked / 10,
            "only {remembered} of {walked} bands accepted by a remembered stretch"
        );
        // A block of chunks accepted by one band over their union (lateral.rs tests blocks of
        // chunks first): every chunk's own band, with the same offsets, passes the exact test.
        // On a tangent-continuous path, as the smoothing makes them (the path above has a kink
        // at its last joint, where a line's offset would start from the arc's normal).
        let path = line_arc_line(Point2::new(3.0, 10.0));
        let (mut blocks, mut chunks_free) = (0, 0);
        for _ in 0..4000 {
            let track = Track::new(&path);
            let s_a = -1.0 + rnd() * (track.length() + 2.0);
            let chunk = 0.05 + rnd() * 0.1;
            let count = 2 + (rnd() * 8.0) as usize;
            let q = -0.6 + rnd() * 1.2;
            let clearance = 0.05 + rnd() * 0.3;
            let s_b = s_a + count as f64 * chunk;
            if !track.band_is_free(&map, s_a, s_b, q, q, clearance, 0.1) {
                continue;
            }
            blocks += 1;
            for k in 0..count {
                let (a, b) = (s_a + k as f64 * chunk, s_a + (k + 1) as f64 * chunk);
                let b = b.min(s_b);
                assert!(
                    track.band_is_free_exactly(&map, a, b, q, clearance),
                    "chunk [{a}, {b}] of a free block [{s_a}, {s_b}] is blocked"
                );
                assert!(Track::new(&path).band_is_free(&map, a, b, q, q, clearance, 0.1));
                chunks_free += 1;
            }
        }
        assert!(
            blocks > 200,
            "only {blocks} free blocks ({chunks_free} chunks)"
        );
    }

    /// The quick accept around the band's middle offset point never accepts a band the exact
    /// test rejects (lines, arcs, clothoids and the extensions; bands of one offset and ranges
    /// of offsets), and accepts a good share of the free ones: what `band_is_free` answers is
    /// the exact test's answer.
    #[test]
    fn offset_point_accept_implies_the_exact_test() {
        let (w, h) = (40, 40);
        let mut rnd = crate::test_rng::unit_lcg(777);
        let cells: Vec<bool> = (0..w * h).map(|_| rnd() < 0.12).collect();
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let turn = crate::smooth::cc_turn(Pose::new(12.0, 4.0, 0.0), 2.0, 0.6, 0.4);
        let mut pieces = vec![Piece::Line(Line {
            start: Point2::new(2.0, 4.0),
            end: Point2::new(12.0, 4.0),
        })];
        pieces.extend(turn.pieces.iter().flatten().copied());
        let end = turn.end.position + 8.0 * turn.end.direction();
        pieces.push(Piece::Line(Line {
            start: turn.end.position,
            end,
        }));
        let (mut quick, mut exact_free) = (0, 0);
        for path in [
            line_arc_line(Point2::new(3.0, 10.0)),
            ReferencePath::from_pieces(&pieces),
        ] {
            let track = Track::new(&path);
            assert!(is_tangent_continuous(&path));
            for _ in 0..20_000 {
                let s_a = -1.0 + rnd() * (track.length() + 2.0);
                let s_b = s_a + 0.02 + rnd() * [0.1, 0.6][usize::from(rnd() < 0.5)];
                let q_lo = -0.8 + rnd() * 1.6;
                let q_hi = q_lo + if rnd() < 0.5 { 0.0 } else { rnd() * 0.3 };
                let clearance = 0.05 + rnd() * 0.3;
                let (q_mid, half) = ((q_lo + q_hi) / 2.0, (q_hi - q_lo) / 2.0);
                let (lo, hi) = (s_a.max(0.0), s_b.min(track.length()));
                let mut k_max = 0.0_f64;
                track.all_parts(lo, hi, |piece, _, _, _| {
                    k_max = k_max.max(match piece {
                        Piece::Line(_) => 0.0,
                        Piece::Arc(a) => 1.0 / a.radius_m,
                        Piece::Clothoid(c) => c.curvature_start.abs().max(c.curvature_end().abs()),
                    });
                    true
                });
                let (centre, _, normal) = track.pose_and_normal(0.5 * (s_a + s_b));
                let accept = clear_near_offset(
                    &map,
                    s_a,
                    s_b,
                    q_mid,
                    clearance + half,
                    k_max,
                    centre,
                    normal,
                );
                let exact = track.band_is_free_exactly(&map, s_a, s_b, q_mid, clearance + half);
                assert!(
                    !accept || exact,
                    "accepted a blocked band at s = [{s_a}, {s_b}], q = [{q_lo}, {q_hi}]"
                );
                quick += usize::from(accept);
                exact_free += usize::from(exact);
            }
        }
        assert!(
            quick * 4 > exact_free,
            "only {quick} offset point accepts of {exact_free} free bands"
        );
        // A kink (the line after the half circle leaves at 45 degrees): no such accept there.
        assert!(!is_tangent_continuous(&line_arc_line(Point2::new(
            4.0, 18.0
        ))));
    }

    /// The walk over every piece that [`Track::curvature_bounds`]' table replaces: the part of
    /// each piece in the range, evaluated at its ends.
    fn curvature_bounds_by_walk(track: &Track, s_a: f64, s_b: f64) -> CurvatureBounds {
        let mut b = CurvatureBounds {
            k_min: f64::INFINITY,
            k_max: f64::NEG_INFINITY,
            max_abs_sharpness: 0.0,
        };
        let mut include = |k: f64| {
            b.k_min = b.k_min.min(k);
            b.k_max = b.k_max.max(k);
        };
        if s_a < 0.0 || s_b > track.length() || track.path.pieces().is_empty() {
            include(0.0);
        }
        let (lo, hi) = (s_a.max(0.0), s_b.min(track.length()));
        let mut start = 0.0;
        for piece in track.path.pieces() {
            let len = piece.length_m();
            let (u, w) = (lo.max(start), hi.min(start + len));
            if lo <= hi && u <= w {
                include(piece.curvature_at(u - start));
                include(piece.curvature_at(w - start));
                if let Piece::Clothoid(c) = piece {
                    b.max_abs_sharpness = b.max_abs_sharpness.max(c.sharpness.abs());
                }
            }
            start += len;
        }
        b
    }

    /// The table look-up gives the walk's bounds bit for bit, on ranges of every length over a
    /// path of lines, arcs and clothoids of both signs (ranges inside one piece, across joints,
    /// at joints exactly, over the extensions and over everything).
    #[test]
    fn curvature_table_is_the_walk() {
        let mut pieces = Vec::new();
        let mut pose = Pose::new(0.0, 0.0, 0.3);
        for k in 0..23 {
            let piece = match k % 4 {
                0 => Piece::Line(Line {
                    start: pose.position,
                    end: pose.position + (0.5 + 0.1 * k as f64) * pose.direction(),
                }),
                1 => Piece::Clothoid(Clothoid {
                    start: pose,
                    curvature_start: 0.0,
                    sharpness: if k % 8 == 1 {
                        0.7
                    } else {
                        -0.4 - 0.01 * k as f64
                    },
                    length_m: 0.3 + 0.05 * k as f64,
                }),
                2 => {
                    let sweep = if k % 8 == 2 { 0.8 } else { -1.1 };
                    let radius = 1.0 + 0.1 * k as f64;
                    let sigma: f64 = if sweep > 0.0 { 1.0 } else { -1.0 };
                    let normal = Vector2::new(-pose.heading_rad.sin(), pose.heading_rad.cos());
                    Piece::Arc(Arc {
                        center: pose.position + sigma * radius * normal,
                        radius_m: radius,
                        start_angle_rad: pose.heading_rad - sigma * std::f64::consts::FRAC_PI_2,
                        sweep_rad: sweep,
                    })
                }
                _ => Piece::Clothoid(Clothoid {
                    start: pose,
                    curvature_start: 0.9 - 0.1 * k as f64,
                    sharpness: 0.2 * k as f64 - 2.0,
                    length_m: 0.25,
                }),
            };
            pose = piece.end_pose();
            pieces.push(piece);
        }
        let path = ReferencePath::from_pieces(&pieces);
        let track = Track::new(&path);
        let l = track.length();
        let mut cases = vec![(-1.0, l + 1.0), (0.0, l), (l, l), (0.0, 0.0), (-2.0, -1.0)];
        for i in 0..=pieces.len() {
            let s = path.start_of_piece_m(i);
            cases.push((s, s));
            cases.push((s, path.start_of_piece_m((i + 3).min(pieces.len()))));
        }
        for k in 0..3000 {
            let a = -0.5 + (k as f64 * 0.618_034).fract() * (l + 1.0);
            let len = [0.0, 0.01, 0.2, 1.0, 3.0, 10.0, 100.0][k % 7];
            cases.push((a, a + len));
        }
        for (a, b) in cases {
            let (x, y) = (
                track.curvature_bounds(a, b),
                curvature_bounds_by_walk(&track, a, b),
            );
            assert!(
                x.k_min.to_bits() == y.k_min.to_bits()
                    && x.k_max.to_bits() == y.k_max.to_bits()
                    && x.max_abs_sharpness.to_bits() == y.max_abs_sharpness.to_bits(),
                "[{a}, {b}]: {x:?} != {y:?}"
            );
        }
    }

    /// The chord accept of a clothoid part never accepts a part whose exact offset test fails,
    /// and accepts most short free parts (a random map, parts of random clothoids of both turns).
    #[test]
    fn clothoid_chord_accept_implies_the_exact_test() {
        let (w, h) = (40, 40);
        let mut rnd = crate::test_rng::unit_lcg(987654321);
        let cells: Vec<bool> = (0..w * h).map(|_| rnd() < 0.08).collect();
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (mut accepted, mut free) = (0, 0);
        for _ in 0..400 {
            let clothoid = Clothoid {
                start: Pose::new(4.0 + rnd() * 12.0, 4.0 + rnd() * 12.0, rnd() * 6.3),
                curvature_start: -2.0 + 4.0 * rnd(),
                sharpness: -6.0 + 12.0 * rnd(),
                length_m: 0.3 + rnd() * 1.5,
            };
            let path = ReferencePath::from_pieces(&[Piece::Clothoid(clothoid)]);
            let track = Track::new(&path);
            let c = match &path.pieces()[0] {
                Piece::Clothoid(c) => *c,
                _ => unreachable!(),
            };
            for _ in 0..20 {
                let u = rnd() * c.length_m;
                let v = (u + 0.02 + rnd() * 0.2).min(c.length_m);
                let q = -0.4 + 0.8 * rnd();
                let clearance = 0.05 + 0.3 * rnd();
                let exact = Clothoid {
                    start: path.pose_at(u),
                    curvature_start: c.curvature_at(u),
                    sharpness: c.sharpness,
                    length_m: v - u,
                }
                .offset_is_free(&map, q, clearance, f64::NEG_INFINITY);
                let quick = track.clothoid_part_by_chord(&map, &c, 0.0, u, v, q, clearance);
                assert!(
                    !quick || exact,
                    "chord accept of a blocked part [{u}, {v}], q = {q}"
                );
                accepted += usize::from(quick);
                free += usize::from(exact);
            }
        }
        assert!(
            accepted * 10 > free * 6,
            "only {accepted} chord accepts of {free} free parts"
        );
    }

    /// A robot on an arc whose radius is the smoothing's floor `|q| + min_inner` sits on the
    /// inner limit, which the test allows whatever the rounding of `radius - |q|`; a robot further
    /// in (or a band reaching further in) is refused.
    #[test]
    fn inner_limit_is_allowed_exactly_at_the_floor() {
        let grid = OccupancyGrid::new(40, 40, 0.5, Point2::origin(), &vec![false; 1600]).unwrap();
        let map = ObstacleMap::new(&grid);
        for q in [0.3, 0.45, 0.6, 0.7, 0.9, 1.1] {
            for min_inner in [0.05, 0.1, 0.15] {
                // A left turn: offsets to the left (q > 0) are on the centre side.
                let path = ReferencePath::from_pieces(&[Piece::Arc(Arc {
                    center: Point2::new(10.0, 10.0),
                    radius_m: q + min_inner,
                    start_angle_rad: -std::f64::consts::FRAC_PI_2,
                    sweep_rad: std::f64::consts::FRAC_PI_2,
                })]);
                let track = Track::new(&path);
                let l = track.length();
                let free =
                    |lo: f64, hi: f64| track.band_is_free(&map, 0.0, l, lo, hi, 0.1, min_inner);
                assert!(free(q, q), "q = {q}, min_inner = {min_inner}");
                // Transition bands ending on the inner limit: middle and half-width round apart.
                for f in [0.25, 0.5, 0.75, 1.0] {
                    assert!(
                        free(q - f * q, q),
                        "q = {q}, min_inner = {min_inner}, f = {f}"
                    );
                    assert!(!free(q - f * q, q + 1e-6));
                }
                assert!(!free(q + 1e-6, q + 1e-6));
                assert!(free(-q, -q));
            }
        }
    }
}
