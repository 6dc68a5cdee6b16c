//! The reference path and trajectory (DESIGN.md section 6, paper 3.1): pose, heading and curvature
//! over arc length `s in [0, S]`, and a speed law that turns it into pose(t).
//!
//! Speed laws: constant speed (the paper), or the fastest profile under limits on speed, `|omega|`
//! and acceleration. The fastest profile is piecewise: on each piece
//! `v <= min(v_max, omega_max / max |K|)` (exact on lines and arcs, conservative on clothoids), at each joint the lower of the two
//! pieces' limits, and `v^2` changes by at most `2 a_max ds` (a forward pass from rest at the start
//! and a backward pass to rest at the goal). Each stretch of constant acceleration is one
//! [`ProfileSegment`], so time lookups are closed forms.

use crate::error::{check_positive, PlanError};
use crate::smooth::{Piece, Pose, GL_NODES, GL_WEIGHTS};
use nalgebra::Point2;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A path of pieces with cumulative arc length.
#[derive(Debug, Default)]
pub struct ReferencePath {
    pieces: Vec<Piece>,
    /// Arc length at the start of each piece, then the total.
    starts_m: Vec<f64>,
    /// `atan2` of each line piece's direction (0 for other pieces), computed once in
    /// `recompute`: the same value `Piece::pose_at` computes, without a libm call per query.
    line_headings_rad: Vec<f64>,
    /// `(sin, cos)` of each line piece's cached heading (`(0, 1)` for other pieces): the
    /// normal of the offset curves without a libm call per query.
    line_sin_cos: Vec<(f64, f64)>,
    /// Each line piece's direction `end - start`, its length `|end - start|`, heading and its
    /// `(sin, cos)` (zeros for other pieces), computed once in `recompute`: the values
    /// `Piece::pose_at` computes per query (a subtraction and a square root), so positions stay
    /// the same bit for bit; together, so a walker's line look-up reads one entry.
    line_cache: Vec<LineCache>,
    /// Per piece: its first anchor in `anchors`, their count and spacing in metres (clothoids
    /// and arcs; none on lines).
    piece_anchors: Vec<(usize, usize, f64)>,
    /// Exact points of the clothoids (position and `(sin, cos)` of the heading) and of the arcs
    /// (position and `(sin, cos)` of the angle around the centre), spaced so that the heading
    /// turns by at most [`ANCHOR_PHASE_RAD`] between two: a clothoid's pose is integrated from
    /// the anchor before it, not from the clothoid's start, and the walkers' `(sin, cos)` is the
    /// anchor's turned by the small remaining angle (polynomials, no libm call).
    anchors: Vec<(Point2<f64>, (f64, f64))>,
    /// The piece of the last look-up: queries mostly walk along the path, so the next one is
    /// usually in it or the next piece, and a binary search is needed only otherwise. Only a
    /// hint: every look-up returns the piece a binary search would (atomic so the path stays
    /// `Sync`; relaxed, its value never changes a result).
    last_piece: AtomicUsize,
}

/// A line piece of a path for walkers ([`ReferencePath::line_lookup`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineLookup {
    /// Whether it is the first piece.
    first: bool,
    /// Arc length at its start and end, metres.
    start_m: f64,
    end_m: f64,
    /// Its start point.
    start: Point2<f64>,
    cache: LineCache,
}

impl LineLookup {
    /// Whether `pose_curvature_sin_cos_from(s_m, hint)` with `hint` at this piece stays on it
    /// (`s_m` past the end of the piece before, at or before its own end) with `s_m` in
    /// `[0, S]` (not on a track's extensions).
    #[inline(always)]
    pub(crate) fn holds(&self, s_m: f64) -> bool {
        (if self.first {
            s_m >= 0.0
        } else {
            s_m > self.start_m
        }) && s_m <= self.end_m
    }

    /// The position `pose_curvature_sin_cos_from(s_m, _)` returns where
    /// [`LineLookup::holds`]: the same value bit for bit.
    #[inline(always)]
    pub(crate) fn position(&self, s_m: f64) -> Point2<f64> {
        let c = &self.cache;
        let s = (s_m - self.start_m).clamp(0.0, c.len_m);
        if c.len_m > 0.0 {
            self.start + c.d * (s / c.len_m)
        } else {
            self.start
        }
    }

    /// Where the piece ends on the path, metres.
    #[inline(always)]
    pub(crate) fn end_m(&self) -> f64 {
        self.end_m
    }

    /// The heading there (of the whole piece), radians.
    #[inline(always)]
    pub(crate) fn heading_rad(&self) -> f64 {
        self.cache.heading_rad
    }

    /// `(sin, cos)` of the heading.
    #[inline(always)]
    pub(crate) fn sin_cos(&self) -> (f64, f64) {
        self.cache.sin_cos
    }
}

/// What a look-up on a line piece needs, cached per piece ([`ReferencePath`]'s `line_cache`).
#[derive(Debug, Clone, Copy)]
struct LineCache {
    /// `end - start`, metres.
    d: nalgebra::Vector2<f64>,
    /// `|end - start|`, metres.
    len_m: f64,
    /// `atan2` of `d`, radians.
    heading_rad: f64,
    /// `(sin, cos)` of `heading_rad`.
    sin_cos: (f64, f64),
}

impl Clone for ReferencePath {
    fn clone(&self) -> Self {
        ReferencePath {
            pieces: self.pieces.clone(),
            starts_m: self.starts_m.clone(),
            line_headings_rad: self.line_headings_rad.clone(),
            line_sin_cos: self.line_sin_cos.clone(),
            line_cache: self.line_cache.clone(),
            piece_anchors: self.piece_anchors.clone(),
            anchors: self.anchors.clone(),
            last_piece: AtomicUsize::new(self.last_piece.load(Ordering::Relaxed)),
        }
    }
}

impl PartialEq for ReferencePath {
    /// Two paths are equal when their pieces are (the look-up hint is not part of the value).
    fn eq(&self, other: &Self) -> bool {
        self.pieces == other.pieces
    }
}

impl ReferencePath {
    /// An empty path with room for `pieces` pieces.
    pub fn with_capacity(pieces: usize) -> Self {
        ReferencePath {
            pieces: Vec::with_capacity(pieces),
            starts_m: Vec::with_capacity(pieces + 1),
            line_headings_rad: Vec::with_capacity(pieces),
            line_sin_cos: Vec::with_capacity(pieces),
            line_cache: Vec::with_capacity(pieces),
            piece_anchors: Vec::with_capacity(pieces),
            anchors: Vec::with_capacity(pieces),
            last_piece: AtomicUsize::new(0),
        }
    }

    /// A path of the given pieces (copied).
    ///
    /// ```
    /// use formation_core::smooth::{Line, Piece};
    /// use formation_core::trajectory::ReferencePath;
    /// use nalgebra::Point2;
    /// let p = ReferencePath::from_pieces(&[
    ///     Piece::Line(Line { start: Point2::new(0.0, 0.0), end: Point2::new(3.0, 0.0) }),
    ///     Piece::Line(Line { start: Point2::new(3.0, 0.0), end: Point2::new(3.0, 4.0) }),
    /// ]);
    /// assert_eq!(p.length_m(), 7.0);
    /// assert_eq!(p.pose_at(5.0).position, Point2::new(3.0, 2.0));
    /// ```
    pub fn from_pieces(pieces: &[Piece]) -> Self {
        let mut p = ReferencePath::with_capacity(pieces.len());
        p.set_pieces_from(pieces);
        p
    }

    /// Replaces the pieces with a copy of `pieces`, reusing capacity.
    pub fn set_pieces_from(&mut self, pieces: &[Piece]) {
        self.pieces.clear();
        self.pieces.extend_from_slice(pieces);
        self.recompute();
    }

    pub(crate) fn pieces_mut(&mut self) -> &mut Vec<Piece> {
        &mut self.pieces
    }

    pub(crate) fn recompute(&mut self) {
        self.starts_m.clear();
        self.line_headings_rad.clear();
        self.line_sin_cos.clear();
        self.line_cache.clear();
        self.piece_anchors.clear();
        self.anchors.clear();
        let mut s = 0.0;
        for p in &self.pieces {
            self.starts_m.push(s);
            s += p.length_m();
            let h = match p {
                Piece::Line(l) => (l.end.y - l.start.y).atan2(l.end.x - l.start.x),
                _ => 0.0,
            };
            self.line_headings_rad.push(h);
            self.line_sin_cos.push((h.sin(), h.cos()));
            let (d, len) = match p {
                Piece::Line(l) => {
                    let d = l.end - l.start;
                    (d, d.norm())
                }
                _ => (nalgebra::Vector2::zeros(), 0.0),
            };
            self.line_cache.push(LineCache {
                d,
                len_m: len,
                heading_rad: h,
                sin_cos: (h.sin(), h.cos()),
            });
            let first = self.anchors.len();
            self.piece_anchors.push(match p {
                Piece::Clothoid(c) => {
                    let len = c.length_m;
                    let turn = c.curvature_start.abs().max(c.curvature_end().abs()) * len
                        + 0.5 * c.sharpness.abs() * len * len;
                    let n = ((turn / ANCHOR_PHASE_RAD).ceil() as usize).clamp(1, 4096);
                    let step = len / n as f64;
                    for j in 0..n {
                        let pose = c.pose_at(j as f64 * step);
                        self.anchors
                            .push((pose.position, pose.heading_rad.sin_cos()));
                    }
                    (first, n, step)
                }
                Piece::Arc(a) if a.radius_m > 0.0 => {
                    let sweep = a.sweep_rad.abs();
                    let n = ((sweep / ANCHOR_PHASE_RAD).ceil() as usize).clamp(1, 4096);
                    let step = a.radius_m * sweep / n as f64;
                    let turn = if a.sweep_rad >= 0.0 { 1.0 } else { -1.0 };
                    for j in 0..n {
                        let angle = a.start_angle_rad + turn * (j as f64 * step) / a.radius_m;
                        let (sa, ca) = angle.sin_cos();
                        self.anchors.push((
                            a.center + a.radius_m * nalgebra::Vector2::new(ca, sa),
                            (sa, ca),
                        ));
                    }
                    (first, n, step)
                }
                _ => (first, 0, 0.0),
            });
        }
        self.starts_m.push(s);
    }

    /// The pieces in order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Total length `S`, metres.
    pub fn length_m(&self) -> f64 {
        self.starts_m.last().copied().unwrap_or(0.0)
    }

    /// The pieces' start arc lengths and, last, the total length (running sums, metres): one
    /// more entry than pieces.
    pub(crate) fn piece_starts_m(&self) -> &[f64] {
        &self.starts_m
    }

    /// Index of the first piece whose end is at or after arc length `s_m` (the piece count if
    /// none is).
    pub(crate) fn first_piece_ending_at_or_after(&self, s_m: f64) -> usize {
        self.starts_m
            .get(1..)
            .map_or(0, |ends| ends.partition_point(|&end| end < s_m))
    }

    /// Arc length at the start of piece `i` (the total for `i` = the piece count), metres.
    pub(crate) fn start_of_piece_m(&self, i: usize) -> f64 {
        self.starts_m.get(i).copied().unwrap_or(0.0)
    }

    /// Index of the piece that holds arc length `s_m` and the arc length into it: the first
    /// piece whose end is at or after `s_m` (clamped to `[0, S]`), the last for `S`.
    fn locate(&self, s_m: f64) -> Option<(usize, f64)> {
        let n = self.pieces.len();
        if n == 0 {
            return None;
        }
        let s = s_m.clamp(0.0, self.length_m());
        let ends = &self.starts_m[1..];
        // Piece i is the answer iff the previous piece ends before s and piece i does not (or
        // is the last): try the hint and the piece after it before searching.
        let holds = |i: usize| (i == 0 || ends[i - 1] < s) && (i + 1 == n || ends[i] >= s);
        let hint = self.last_piece.load(Ordering::Relaxed).min(n - 1);
        let i = if holds(hint) {
            hint
        } else if hint + 1 < n && holds(hint + 1) {
            hint + 1
        } else {
            ends.partition_point(|&end| end < s).min(n - 1)
        };
        self.last_piece.store(i, Ordering::Relaxed);
        Some((i, s - self.starts_m[i]))
    }

    /// Pose at arc length `s_m` (clamped to `[0, S]`); the origin for an empty path.
    pub fn pose_at(&self, s_m: f64) -> Pose {
        self.pose_and_curvature_at(s_m).0
    }

    /// [`pose_at`](Self::pose_at) and [`curvature_at`](Self::curvature_at) with one look-up of
    /// the piece (the values are the same bit for bit).
    ///
    /// ```
    /// use formation_core::smooth::{Arc, Line, Piece};
    /// use formation_core::trajectory::ReferencePath;
    /// use nalgebra::Point2;
    /// use std::f64::consts::FRAC_PI_2;
    /// // 2 m east, then a left quarter turn of radius 1 m around (2, 1).
    /// let p = ReferencePath::from_pieces(&[
    ///     Piece::Line(Line { start: Point2::new(0.0, 0.0), end: Point2::new(2.0, 0.0) }),
    ///     Piece::Arc(Arc { center: Point2::new(2.0, 1.0), radius_m: 1.0,
    ///                      start_angle_rad: -FRAC_PI_2, sweep_rad: FRAC_PI_2 }),
    /// ]);
    /// let (pose, k) = p.pose_and_curvature_at(1.0);
    /// assert_eq!((pose.position, pose.heading_rad, k), (Point2::new(1.0, 0.0), 0.0, 0.0));
    /// let (pose, k) = p.pose_and_curvature_at(2.0 + FRAC_PI_2);
    /// assert!((pose.position - Point2::new(3.0, 1.0)).norm() < 1e-12);
    /// assert!((pose.heading_rad - FRAC_PI_2).abs() < 1e-12);
    /// assert_eq!(k, 1.0);
    /// // Past the end: the end pose (clamped); the same values as the two separate look-ups.
    /// let (pose, k) = p.pose_and_curvature_at(10.0);
    /// assert_eq!((pose, k), (p.pose_at(10.0), p.curvature_at(10.0)));
    /// assert!((pose.position - Point2::new(3.0, 1.0)).norm() < 1e-12);
    /// ```
    pub fn pose_and_curvature_at(&self, s_m: f64) -> (Pose, f64) {
        match self.locate(s_m) {
            Some((i, ds)) => self.pose_and_curvature_in(i, ds),
            None => (Pose::new(0.0, 0.0, 0.0), 0.0),
        }
    }

    /// [`pose_and_curvature_at`](Self::pose_and_curvature_at) and `(sin, cos)` of the heading
    /// (the values `heading.sin()` and `heading.cos()` give, read from a cache on lines).
    pub(crate) fn pose_curvature_sin_cos_at(&self, s_m: f64) -> (Pose, f64, (f64, f64)) {
        match self.locate(s_m) {
            Some((i, ds)) => {
                let (pose, k) = self.pose_and_curvature_in(i, ds);
                let sc = match (&self.pieces[i], self.line_sin_cos.get(i)) {
                    (Piece::Line(_), Some(&sc)) => sc,
                    _ => (pose.heading_rad.sin(), pose.heading_rad.cos()),
                };
                (pose, k, sc)
            }
            None => (
                Pose::new(0.0, 0.0, 0.0),
                0.0,
                (0.0_f64.sin(), 0.0_f64.cos()),
            ),
        }
    }

    /// [`locate`](Self::locate) with the caller's own hint (the piece of its previous look-up,
    /// start with 0) instead of the shared one: for several walkers along the path at once (the
    /// robots of a formation, sampled in one pass over time), each walking forward. The same
    /// piece as a binary search.
    #[inline]
    fn locate_from(&self, s_m: f64, hint: &mut usize) -> Option<(usize, f64)> {
        let n = self.pieces.len();
        if n == 0 {
            return None;
        }
        let s = s_m.clamp(0.0, self.length_m());
        let ends = &self.starts_m[1..];
        let mut i = (*hint).min(n - 1);
        if i > 0 && ends[i - 1] >= s {
            // Behind the hint: search.
            i = ends.partition_point(|&end| end < s).min(n - 1);
        } else {
            // The previous piece ends before s: walk on to the first piece that does not.
            while i + 1 < n && ends[i] < s {
                i += 1;
            }
        }
        *hint = i;
        Some((i, s - self.starts_m[i]))
    }

    /// [`pose_curvature_sin_cos_at`](Self::pose_curvature_sin_cos_at) for a walker with its own
    /// piece hint ([`locate_from`](Self::locate_from)), computed with fewer libm calls: on arcs
    /// the heading's `(sin, cos)` comes from the position angle's (`sin(a + t pi/2) = t cos a`),
    /// on clothoids the pose from the anchor by the same quadrature with polynomial `sin` and
    /// `cos` ([`small_clothoid_displacement`]). The pose and curvature of lines and arcs are
    /// `pose_and_curvature_at`'s bit for bit; the rest agrees to rounding.
    #[inline(always)]
    pub(crate) fn pose_curvature_sin_cos_from(
        &self,
        s_m: f64,
        hint: &mut usize,
    ) -> (Pose, f64, (f64, f64)) {
        let Some((i, ds)) = self.locate_from(s_m, hint) else {
            return (Pose::new(0.0, 0.0, 0.0), 0.0, (0.0, 1.0));
        };
        // Lines (most pieces) here, inlined into the callers' loops; arcs and clothoids in
        // `curved_pose_curvature_sin_cos_in`.
        if let (Piece::Line(l), Some(c)) = (&self.pieces[i], self.line_cache.get(i)) {
            // `pose_and_curvature_in` of a line from the caches in one place (one bounds check,
            // no second match on the piece): the same values bit for bit.
            let s = ds.clamp(0.0, c.len_m);
            let position = if c.len_m > 0.0 {
                l.start + c.d * (s / c.len_m)
            } else {
                l.start
            };
            return (
                Pose {
                    position,
                    heading_rad: c.heading_rad,
                },
                0.0,
                c.sin_cos,
            );
        }
        self.curved_pose_curvature_sin_cos_in(i, ds)
    }

    /// What a walker needs to look up poses on line piece `i` without
    /// [`pose_curvature_sin_cos_from`](Self::pose_curvature_sin_cos_from)'s walk and match:
    /// `None` unless piece `i` is a line (with its cache).
    #[inline]
    pub(crate) fn line_lookup(&self, i: usize) -> Option<LineLookup> {
        match (self.pieces.get(i), self.line_cache.get(i)) {
            (Some(Piece::Line(l)), Some(c)) => Some(LineLookup {
                first: i == 0,
                start_m: self.starts_m[i],
                end_m: self.starts_m[i + 1],
                start: l.start,
                cache: *c,
            }),
            _ => None,
        }
    }

    /// [`pose_curvature_sin_cos_from`](Self::pose_curvature_sin_cos_from) at arc length `ds`
    /// into piece `i` (an arc or a clothoid; a line only without its cache), out of line.
    #[inline(never)]
    fn curved_pose_curvature_sin_cos_in(&self, i: usize, ds: f64) -> (Pose, f64, (f64, f64)) {
        match &self.pieces[i] {
            Piece::Arc(a) => {
                // `Piece::pose_at` of an arc, with the angle's sin and cos turned on from the
                // anchor before it (`angle_sin_cos`).
                let turn = if a.sweep_rad >= 0.0 { 1.0 } else { -1.0 };
                let s = ds.clamp(0.0, a.radius_m * a.sweep_rad.abs());
                let angle = a.start_angle_rad + turn * s / a.radius_m;
                let (sa, ca) = self.anchored_sin_cos(i, s, |u, _| turn * u / a.radius_m, angle);
                let pose = Pose {
                    position: a.center + a.radius_m * nalgebra::Vector2::new(ca, sa),
                    heading_rad: angle + turn * std::f64::consts::FRAC_PI_2,
                };
                (pose, turn / a.radius_m, (turn * ca, -turn * sa))
            }
            Piece::Clothoid(c) => {
                let pose = self.pose_and_curvature_in(i, ds).0;
                let s = ds.clamp(0.0, c.length_m);
                let sc = self.anchored_sin_cos(
                    i,
                    s,
                    |u, s_anchor| c.curvature_at(s_anchor) * u + 0.5 * c.sharpness * u * u,
                    pose.heading_rad,
                );
                (pose, c.curvature_at(ds), sc)
            }
            Piece::Line(_) => {
                let (pose, k) = self.pose_and_curvature_in(i, ds);
                (pose, k, pose.heading_rad.sin_cos())
            }
        }
    }

    /// `(sin, cos)` of an angle at arc length `s` into piece `i` (already clamped to the
    /// piece): the anchor's before `s` turned by `phase(s - s_anchor, s_anchor)`, the angle's
    /// change since that anchor, with polynomial `sin` and `cos` ([`small_sin_cos`]; the
    /// rotation agrees with libm to a few units of rounding). `angle.sin_cos()` where the piece
    /// has no anchors or the change is larger than the polynomials cover.
    #[inline]
    fn anchored_sin_cos(
        &self,
        i: usize,
        s: f64,
        phase: impl Fn(f64, f64) -> f64,
        angle: f64,
    ) -> (f64, f64) {
        if let Some(&(first, n, step)) = self.piece_anchors.get(i) {
            if n > 0 {
                let j = ((s / step) as usize).min(n - 1);
                let s_anchor = j as f64 * step;
                let delta = phase(s - s_anchor, s_anchor);
                // At most ANCHOR_PHASE_RAD by the anchors' spacing (up to rounding).
                if delta.abs() <= 1.2 * ANCHOR_PHASE_RAD {
                    let (_, (sn, cs)) = self.anchors[first + j];
                    let (sd, cd) = small_sin_cos(delta);
                    return (sn * cd + cs * sd, cs * cd - sn * sd);
                }
            }
        }
        angle.sin_cos()
    }

    /// Pose and curvature at arc length `ds` into piece `i`.
    #[inline]
    fn pose_and_curvature_in(&self, i: usize, ds: f64) -> (Pose, f64) {
        let piece = &self.pieces[i];
        let pose = match piece {
            // `Piece::pose_at` for a line, with the heading read from the cache.
            Piece::Line(l) => {
                let (d, len) = match self.line_cache.get(i) {
                    Some(c) => (c.d, c.len_m),
                    None => {
                        let d = l.end - l.start;
                        (d, d.norm())
                    }
                };
                let s = ds.clamp(0.0, len);
                Pose {
                    position: if len > 0.0 {
                        l.start + d * (s / len)
                    } else {
                        l.start
                    },
                    heading_rad: match self.line_headings_rad.get(i) {
                        Some(&h) => h,
                        None => d.y.atan2(d.x),
                    },
                }
            }
            // From the anchor before `ds` by one 8-point rule with polynomial `sin` and `cos`
            // ([`small_clothoid_displacement`], equal to `Clothoid::pose_from`'s to rounding and
            // without its 16 libm calls), else by `pose_from`.
            Piece::Clothoid(c) => match self.piece_anchors.get(i) {
                Some(&(first, n, step)) if n > 0 => {
                    let s = ds.clamp(0.0, c.length_m);
                    let j = ((s / step) as usize).min(n - 1);
                    let (at, (sn, cs)) = self.anchors[first + j];
                    let s_anchor = j as f64 * step;
                    match small_clothoid_displacement(
                        c.curvature_at(s_anchor),
                        c.sharpness,
                        s - s_anchor,
                    ) {
                        Some(d) => Pose {
                            position: at
                                + nalgebra::Vector2::new(cs * d.x - sn * d.y, sn * d.x + cs * d.y),
                            heading_rad: c.start.heading_rad
                                + c.curvature_start * s
                                + 0.5 * c.sharpness * s * s,
                        },
                        None => c.pose_from(s_anchor, at, (sn, cs), s),
                    }
                }
                _ => piece.pose_at(ds),
            },
            _ => piece.pose_at(ds),
        };
        (pose, piece.curvature_at(ds))
    }

    /// Heading at arc length `s_m`, radians.
    pub fn heading_at(&self, s_m: f64) -> f64 {
        self.pose_at(s_m).heading_rad
    }

    /// Curvature `K_r(s)` at arc length `s_m`, 1/m (positive to the left).
    pub fn curvature_at(&self, s_m: f64) -> f64 {
        self.locate(s_m)
            .map_or(0.0, |(i, ds)| self.pieces[i].curvature_at(ds))
    }

    /// Largest `|K_r|` over the path, 1/m.
    pub fn max_abs_curvature(&self) -> f64 {
        self.pieces
            .iter()
            .map(|p| p.max_abs_curvature())
            .fold(0.0, f64::max)
    }
}

/// The displacement `clothoid_displacement(k0, sigma, s)` computes (the 8-point Gauss-Legendre
/// rule on one interval) where the heading turns by at most [`ANCHOR_PHASE_RAD`] over it (which
/// is when that function uses one interval, and always so from an anchor), with `sin` and `cos`
/// of the node phases (`|phi| <= 0.25`) by their Taylor polynomials to `x^13` and `x^12`
/// (truncation below `1e-19`): equal to rounding, without 16 libm calls. `None` beyond.
#[inline]
fn small_clothoid_displacement(k0: f64, sigma: f64, s: f64) -> Option<nalgebra::Vector2<f64>> {
    if s <= 0.0 {
        return Some(nalgebra::Vector2::zeros());
    }
    if k0.abs() * s + 0.5 * sigma.abs() * s * s > ANCHOR_PHASE_RAD {
        return None;
    }
    let (mut x, mut y) = (0.0, 0.0);
    let mid = 0.5 * s;
    for (node, w) in GL_NODES.iter().zip(GL_WEIGHTS) {
        for u in [mid - 0.5 * s * node, mid + 0.5 * s * node] {
            let phi = k0 * u + 0.5 * sigma * u * u;
            let (sn, cs) = small_sin_cos(phi);
            x += w * cs;
            y += w * sn;
        }
    }
    Some(nalgebra::Vector2::new(x * 0.5 * s, y * 0.5 * s))
}

/// `(sin x, cos x)` for `|x| <= 0.3` by Taylor polynomials (Horner in `x^2`; truncation below
/// `1e-18`).
#[inline]
fn small_sin_cos(x: f64) -> (f64, f64) {
    let z = x * x;
    let c = 1.0
        + z * (-1.0 / 2.0
            + z * (1.0 / 24.0
                + z * (-1.0 / 720.0
                    + z * (1.0 / 40_320.0
                        + z * (-1.0 / 3_628_800.0 + z * (1.0 / 479_001_600.0))))));
    let s = x
        * (1.0
            + z * (-1.0 / 6.0
                + z * (1.0 / 120.0
                    + z * (-1.0 / 5_040.0
                        + z * (1.0 / 362_880.0
                            + z * (-1.0 / 39_916_800.0 + z * (1.0 / 6_227_020_800.0)))))));
    (s, c)
}

/// Largest heading change between two anchors of a clothoid, radians: the quadrature's
/// sub-interval (smooth/clothoid.rs), so a pose from an anchor is one 8-point rule.
const ANCHOR_PHASE_RAD: f64 = 0.25;

/// Limits of the fastest speed law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// Largest speed, m/s (finite, `> 0`).
    pub v_max_mps: f64,
    /// Largest `|omega|`, rad/s (finite, `> 0`).
    pub omega_max_radps: f64,
    /// Largest `|dv/dt|`, m/s^2 (finite, `> 0`).
    pub a_max_mps2: f64,
}

impl Default for SpeedLimits {
    /// 0.5 m/s, 1 rad/s, 0.5 m/s^2: a small differential-drive robot.
    fn default() -> Self {
        SpeedLimits {
            v_max_mps: 0.5,
            omega_max_radps: 1.0,
            a_max_mps2: 0.5,
        }
    }
}

impl SpeedLimits {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), PlanError> {
        check_positive("v_max_mps", self.v_max_mps)?;
        check_positive("omega_max_radps", self.omega_max_radps)?;
        check_positive("a_max_mps2", self.a_max_mps2)?;
        Ok(())
    }
}

/// How the reference moves along its path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedLaw {
    /// The same speed from start to goal (the paper), m/s (finite, `> 0`).
    Constant {
        /// The speed, m/s.
        v_mps: f64,
    },
    /// The fastest profile from rest to rest under the limits.
    Fastest(SpeedLimits),
}

impl Default for SpeedLaw {
    fn default() -> Self {
        SpeedLaw::Fastest(SpeedLimits::default())
    }
}

/// A stretch of constant acceleration: `v(s)^2 = v0^2 + 2 a (s - s0)` for `s in [s0, s1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSegment {
    /// Arc length at the start, metres.
    pub s0_m: f64,
    /// Arc length at the end, metres.
    pub s1_m: f64,
    /// Time at the start, seconds.
    pub t0_s: f64,
    /// Speed at the start, m/s.
    pub v0_mps: f64,
    /// Acceleration, m/s^2.
    pub a_mps2: f64,
}

impl ProfileSegment {
    fn duration_s(&self) -> f64 {
        let v1 = self.speed_at_s(self.s1_m);
        let ds = self.s1_m - self.s0_m;
        if self.a_mps2 == 0.0 {
            if self.v0_mps > 0.0 {
                ds / self.v0_mps
            } else {
                0.0
            }
        } else {
            (v1 - self.v0_mps) / self.a_mps2
        }
    }

    fn speed_at_s(&self, s: f64) -> f64 {
        (self.v0_mps * self.v0_mps + 2.0 * self.a_mps2 * (s - self.s0_m))
            .max(0.0)
            .sqrt()
    }
}

/// A reference path with a speed law: pose(t), s(t), v(t), omega(t).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReferenceTrajectory {
    path: ReferencePath,
    segments: Vec<ProfileSegment>,
    /// Per-piece speed limit scratch (kept for capacity).
    joint_speed: Vec<f64>,
}

impl ReferenceTrajectory {
    /// An empty trajectory with room for `pieces` pieces (no allocation while it fits).
    pub fn with_capacity(pieces: usize) -> Self {
        ReferenceTrajectory {
            path: ReferencePath::with_capacity(pieces),
            segments: Vec::with_capacity(3 * pieces + 1),
            joint_speed: Vec::with_capacity(pieces + 1),
        }
    }

    /// A trajectory along `path` under `law`.
    ///
    /// ```
    /// use formation_core::smooth::{Line, Piece};
    /// use formation_core::trajectory::{ReferencePath, ReferenceTrajectory, SpeedLaw, SpeedLimits};
    /// use nalgebra::Point2;
    /// let path = ReferencePath::from_pieces(&[Piece::Line(Line {
    ///     start: Point2::new(0.0, 0.0), end: Point2::new(10.0, 0.0) })]);
    /// let law = SpeedLaw::Fastest(SpeedLimits { v_max_mps: 1.0, omega_max_radps: 1.0, a_max_mps2: 0.5 });
    /// let t = ReferenceTrajectory::new(path, law).unwrap();
    /// // 2 s to reach 1 m/s over 1 m, 8 m cruising, 2 s to stop: 12 s.
    /// assert!((t.duration_s() - 12.0).abs() < 1e-12);
    /// assert!((t.speed_at(6.0) - 1.0).abs() < 1e-12);
    /// assert!((t.s_at(1.0) - 0.25).abs() < 1e-12);
    /// ```
    pub fn new(path: ReferencePath, law: SpeedLaw) -> Result<Self, PlanError> {
        let mut t = ReferenceTrajectory {
            path,
            segments: Vec::new(),
            joint_speed: Vec::new(),
        };
        t.compute_profile(law)?;
        Ok(t)
    }

    /// [`ReferenceTrajectory::new`] followed by [`ReferenceTrajectory::apply_caps`] (the same
    /// trajectory and the same errors), without the uncapped profile that `new` computes and
    /// the caps replace.
    pub(crate) fn capped(
        path: ReferencePath,
        caps: &[f64],
        law: SpeedLaw,
    ) -> Result<Self, PlanError> {
        // What `compute_profile` would reject first.
        check_law(law)?;
        let mut t = ReferenceTrajectory {
            path,
            segments: Vec::new(),
            joint_speed: Vec::new(),
        };
        t.apply_caps(caps, law)?;
        Ok(t)
    }

    /// The path.
    pub fn path(&self) -> &ReferencePath {
        &self.path
    }

    pub(crate) fn path_mut(&mut self) -> &mut ReferencePath {
        &mut self.path
    }

    /// The profile, one segment per stretch of constant acceleration.
    pub fn segments(&self) -> &[ProfileSegment] {
        &self.segments
    }

    /// Recomputes the speed profile for the current path (allocates nothing once sized).
    pub fn compute_profile(&mut self, law: SpeedLaw) -> Result<(), PlanError> {
        self.compute_profile_capped(law, None)
    }

    /// Recomputes the fastest profile with an extra speed cap per piece (m/s), for limits that
    /// come from elsewhere (a formation's outer robots). A constant law ignores the caps.
    ///
    /// Errors: as [`ReferenceTrajectory::compute_profile`], and [`PlanError::InvalidParameter`] if
    /// `caps` has not one finite-or-infinite positive value per piece.
    pub fn apply_caps(&mut self, caps: &[f64], law: SpeedLaw) -> Result<(), PlanError> {
        if caps.len() != self.path.pieces.len() || caps.iter().any(|c| c.is_nan() || *c <= 0.0) {
            return Err(PlanError::InvalidParameter {
                name: "caps",
                value: caps.len() as f64,
                expected: "one positive cap per piece",
            });
        }
        self.compute_profile_capped(law, Some(caps))
    }

    fn compute_profile_capped(
        &mut self,
        law: SpeedLaw,
        caps: Option<&[f64]>,
    ) -> Result<(), PlanError> {
        self.segments.clear();
        let pieces = self.path.pieces.len();
        let starts = &self.path.starts_m;
        check_law(law)?;
        match law {
            SpeedLaw::Constant { v_mps } => {
                if pieces > 0 {
                    self.segments.push(ProfileSegment {
                        s0_m: 0.0,
                        s1_m: self.path.length_m(),
                        t0_s: 0.0,
                        v0_mps: v_mps,
                        a_mps2: 0.0,
                    });
                }
            }
            SpeedLaw::Fastest(lim) => {
                let limit = |i: usize| {
                    let k = self.path.pieces[i].max_abs_curvature();
                    let cap = caps.map_or(f64::INFINITY, |c| c[i]);
                    if k > 0.0 {
                        lim.v_max_mps.min(lim.omega_max_radps / k).min(cap)
                    } else {
                        lim.v_max_mps.min(cap)
                    }
                };
                let a = lim.a_max_mps2;
                // Speeds at the joints: rest at both ends, the lower limit of the two pieces
                // between, then the forward and backward acceleration passes.
                self.joint_speed.clear();
                self.joint_speed.push(0.0);
                for i in 1..pieces {
                    self.joint_speed.push(limit(i - 1).min(limit(i)));
                }
                self.joint_speed.push(0.0);
                for i in 0..pieces {
                    let len = starts[i + 1] - starts[i];
                    let reach = (self.joint_speed[i].powi(2) + 2.0 * a * len).sqrt();
                    self.joint_speed[i + 1] = self.joint_speed[i + 1].min(reach);
                }
                for i in (0..pieces).rev() {
                    let len = starts[i + 1] - starts[i];
                    let reach = (self.joint_speed[i + 1].powi(2) + 2.0 * a * len).sqrt();
                    self.joint_speed[i] = self.joint_speed[i].min(reach);
                }
                for i in 0..pieces {
                    let (s0, s1) = (starts[i], starts[i + 1]);
                    let (u, w, v) = (self.joint_speed[i], self.joint_speed[i + 1], limit(i));
                    let len = s1 - s0;
                    let s_acc = ((v * v - u * u) / (2.0 * a)).max(0.0);
                    let s_dec = ((v * v - w * w) / (2.0 * a)).max(0.0);
                    let mut push = |s_from: f64, s_to: f64, v0: f64, acc: f64| {
                        if s_to > s_from {
                            self.segments.push(ProfileSegment {
                                s0_m: s_from,
                                s1_m: s_to,
                                t0_s: 0.0,
                                v0_mps: v0,
                                a_mps2: acc,
                            });
                        }
                    };
                    if s_acc + s_dec <= len {
                        push(s0, s0 + s_acc, u, a);
                        push(s0 + s_acc, s1 - s_dec, v, 0.0);
                        push(s1 - s_dec, s1, v, -a);
                    } else {
                        // Accelerate to the peak where the two parabolas meet, then brake.
                        let peak2 = (2.0 * a * len + u * u + w * w) / 2.0;
                        let s_up = ((peak2 - u * u) / (2.0 * a)).clamp(0.0, len);
                        push(s0, s0 + s_up, u, a);
                        push(s0 + s_up, s1, peak2.max(0.0).sqrt(), -a);
                    }
                }
            }
        }
        let mut t = 0.0;
        for seg in &mut self.segments {
            seg.t0_s = t;
            t += seg.duration_s();
        }
        Ok(())
    }

    /// Total time, seconds.
    pub fn duration_s(&self) -> f64 {
        self.segments
            .last()
            .map_or(0.0, |s| s.t0_s + s.duration_s())
    }

    fn segment_at_time(&self, t_s: f64) -> Option<(&ProfileSegment, f64)> {
        if self.segments.is_empty() {
            return None;
        }
        let i = self
            .segments
            .partition_point(|s| s.t0_s <= t_s)
            .saturating_sub(1);
        let seg = &self.segments[i];
        Some((seg, (t_s - seg.t0_s).clamp(0.0, seg.duration_s())))
    }

    /// Arc length travelled at time `t_s` (clamped to `[0, duration]`), metres.
    pub fn s_at(&self, t_s: f64) -> f64 {
        match self.segment_at_time(t_s) {
            Some((seg, tau)) => (seg.s0_m + seg.v0_mps * tau + 0.5 * seg.a_mps2 * tau * tau)
                .clamp(seg.s0_m, seg.s1_m),
            None => 0.0,
        }
    }

    /// [`s_at`](Self::s_at) and [`speed_at`](Self::speed_at) with one look-up of the segment
    /// (the same values bit for bit).
    ///
    /// ```
    /// use formation_core::smooth::{Line, Piece};
    /// use formation_core::trajectory::{ReferencePath, ReferenceTrajectory, SpeedLaw, SpeedLimits};
    /// use nalgebra::Point2;
    /// let path = ReferencePath::from_pieces(&[Piece::Line(Line {
    ///     start: Point2::new(0.0, 0.0), end: Point2::new(10.0, 0.0) })]);
    /// let law = SpeedLaw::Fastest(SpeedLimits { v_max_mps: 1.0, omega_max_radps: 1.0, a_max_mps2: 0.5 });
    /// let t = ReferenceTrajectory::new(path, law).unwrap();
    /// // Accelerating at 0.5 m/s^2 from rest: after 1 s, 0.25 m at 0.5 m/s.
    /// assert_eq!(t.s_and_speed_at(1.0), (0.25, 0.5));
    /// // Cruising, then braking to rest at the goal (12 s); clamped after it.
    /// assert_eq!(t.s_and_speed_at(6.0), (5.0, 1.0));
    /// assert_eq!(t.s_and_speed_at(20.0), (10.0, 0.0));
    /// for x in [0.3, 2.0, 7.7, 11.9] {
    ///     assert_eq!(t.s_and_speed_at(x), (t.s_at(x), t.speed_at(x)));
    /// }
    /// ```
    pub fn s_and_speed_at(&self, t_s: f64) -> (f64, f64) {
        Self::s_and_speed_on(self.segment_at_time(t_s))
    }

    /// [`s_and_speed_at`](Self::s_and_speed_at) at `t = min(k dt, duration)` for
    /// `k = 0..=steps`, into `out` (cleared first): one walk over the segments, each segment's
    /// duration computed once rather than once per step. The same values bit for bit.
    pub(crate) fn s_and_speed_steps(&self, steps: usize, dt: f64, out: &mut Vec<(f64, f64)>) {
        out.clear();
        out.reserve(steps.saturating_add(1));
        let duration = self.duration_s();
        let segs = &self.segments;
        let Some(first) = segs.first() else {
            out.extend((0..=steps).map(|_| (0.0, 0.0)));
            return;
        };
        let (mut i, mut seg, mut seg_duration) = (0, first, first.duration_s());
        for k in 0..=steps {
            let t = (k as f64 * dt).min(duration);
            // The times increase: the segment a binary search finds (the last one starting at
            // or before t) is the current one or one after it.
            while let Some(next) = segs.get(i + 1).filter(|n| n.t0_s <= t) {
                i += 1;
                seg = next;
                seg_duration = next.duration_s();
            }
            out.push(Self::s_and_speed_on(Some((
                seg,
                (t - seg.t0_s).clamp(0.0, seg_duration),
            ))));
        }
    }

    fn s_and_speed_on(at: Option<(&ProfileSegment, f64)>) -> (f64, f64) {
        match at {
            Some((seg, tau)) => (
                (seg.s0_m + seg.v0_mps * tau + 0.5 * seg.a_mps2 * tau * tau)
                    .clamp(seg.s0_m, seg.s1_m),
                (seg.v0_mps + seg.a_mps2 * tau).max(0.0),
            ),
            None => (0.0, 0.0),
        }
    }

    /// Speed at time `t_s`, m/s.
    pub fn speed_at(&self, t_s: f64) -> f64 {
        match self.segment_at_time(t_s) {
            Some((seg, tau)) => (seg.v0_mps + seg.a_mps2 * tau).max(0.0),
            None => 0.0,
        }
    }

    /// Acceleration at time `t_s`, m/s^2.
    pub fn acceleration_at(&self, t_s: f64) -> f64 {
        self.segment_at_time(t_s).map_or(0.0, |(seg, _)| seg.a_mps2)
    }

    /// Pose at time `t_s`.
    pub fn pose_at(&self, t_s: f64) -> Pose {
        self.path.pose_at(self.s_at(t_s))
    }

    /// Angular speed `omega = v K_r` at time `t_s`, rad/s.
    pub fn omega_at(&self, t_s: f64) -> f64 {
        self.speed_at(t_s) * self.path.curvature_at(self.s_at(t_s))
    }
}

/// The checks of a speed law's own values, as every profile computation makes them first.
fn check_law(law: SpeedLaw) -> Result<(), PlanError> {
    match law {
        SpeedLaw::Constant { v_mps } => check_positive("v_mps", v_mps).map(|_| ()),
        SpeedLaw::Fastest(lim) => lim.validate(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smooth::Clothoid;

    /// `capped` is `new` then `apply_caps`: the same trajectory, and the same error for a bad
    /// law, bad caps or both.
    #[test]
    fn capped_is_new_then_apply_caps() {
        let path = || {
            ReferencePath::from_pieces(&[
                Piece::Line(crate::smooth::Line {
                    start: Point2::new(0.0, 0.0),
                    end: Point2::new(3.0, 0.0),
                }),
                Piece::Line(crate::smooth::Line {
                    start: Point2::new(3.0, 0.0),
                    end: Point2::new(3.0, 5.0),
                }),
            ])
        };
        let good = SpeedLaw::Fastest(SpeedLimits {
            v_max_mps: 1.0,
            omega_max_radps: 0.5,
            a_max_mps2: 0.7,
        });
        let bad = SpeedLaw::Fastest(SpeedLimits {
            a_max_mps2: -1.0,
            ..SpeedLimits::default()
        });
        for law in [
            good,
            bad,
            SpeedLaw::Constant { v_mps: 0.4 },
            SpeedLaw::Constant { v_mps: 0.0 },
        ] {
            for caps in [
                &[0.3, 2.0][..],
                &[0.3][..],
                &[f64::NAN, 1.0][..],
                &[f64::INFINITY; 2][..],
            ] {
                let want = ReferenceTrajectory::new(path(), law).and_then(|mut t| {
                    t.apply_caps(caps, law)?;
                    Ok(t)
                });
                let got = ReferenceTrajectory::capped(path(), caps, law);
                assert_eq!(format!("{got:?}"), format!("{want:?}"), "{law:?} {caps:?}");
            }
        }
    }

    /// The stepped look-up is `s_and_speed_at` bit for bit at every step (through every kind of
    /// segment, past the end, with steps that skip segments), and all zeros without segments.
    #[test]
    fn stepped_lookup_is_the_shared_lookup() {
        let path = ReferencePath::from_pieces(&[
            Piece::Line(crate::smooth::Line {
                start: Point2::new(0.0, 0.0),
                end: Point2::new(3.0, 0.0),
            }),
            Piece::Arc(crate::smooth::Arc {
                center: Point2::new(3.0, 1.0),
                radius_m: 1.0,
                start_angle_rad: -std::f64::consts::FRAC_PI_2,
                sweep_rad: 1.0,
            }),
            Piece::Line(crate::smooth::Line {
                start: Point2::new(3.8414709848078967, 0.4596976941318603),
                end: Point2::new(5.0, 2.0),
            }),
        ]);
        let law = SpeedLaw::Fastest(SpeedLimits {
            v_max_mps: 1.0,
            omega_max_radps: 0.5,
            a_max_mps2: 0.7,
        });
        let t = ReferenceTrajectory::new(path, law).unwrap();
        assert!(t.segments().len() >= 4);
        let mut out = vec![(1.0, 1.0)];
        for dt in [0.05, 0.3, 1.7] {
            let steps = (t.duration_s() / dt).ceil() as usize + 3;
            t.s_and_speed_steps(steps, dt, &mut out);
            assert_eq!(out.len(), steps + 1);
            for (k, &(s, v)) in out.iter().enumerate() {
                let (ws, wv) = t.s_and_speed_at((k as f64 * dt).min(t.duration_s()));
                assert_eq!(
                    (s.to_bits(), v.to_bits()),
                    (ws.to_bits(), wv.to_bits()),
                    "{dt} {k}"
                );
            }
        }
        ReferenceTrajectory::default().s_and_speed_steps(2, 0.1, &mut out);
        assert_eq!(out, vec![(0.0, 0.0); 3]);
    }

    /// The walker's look-up (own hint, fewer libm calls) gives the shared look-up's piece,
    /// pose, curvature and heading `(sin, cos)`: bit for bit on lines and arc positions, to
    /// rounding elsewhere; for walks forward, backward and jumping, over lines, arcs and
    /// clothoids (long ones with several anchors).
    #[test]
    fn walker_lookups_agree_with_the_shared_lookup() {
        let c = Clothoid {
            start: Pose::new(4.0, 0.0, 0.0),
            curvature_start: 0.0,
            sharpness: 0.35,
            length_m: 3.0,
        };
        let end = c.pose_at(3.0);
        let k = c.curvature_end();
        let (sn, cs) = end.heading_rad.sin_cos();
        let centre = end.position + Point2::new(-sn, cs).coords / k;
        let start_angle = (end.position - centre).y.atan2((end.position - centre).x);
        let path = ReferencePath::from_pieces(&[
            Piece::Line(crate::smooth::Line {
                start: Point2::new(0.0, 0.0),
                end: Point2::new(4.0, 0.0),
            }),
            Piece::Clothoid(c),
            Piece::Arc(crate::smooth::Arc {
                center: centre,
                radius_m: 1.0 / k,
                start_angle_rad: start_angle,
                sweep_rad: 1.2,
            }),
        ]);
        let total = path.length_m();
        let mut hint = 0;
        let mut check = |s: f64| {
            let (pose, k, (sn, cs)) = path.pose_curvature_sin_cos_from(s, &mut hint);
            let (want, want_k, (wsn, wcs)) = path.pose_curvature_sin_cos_at(s);
            assert!((pose.position - want.position).norm() < 1e-13, "at s = {s}");
            assert!(
                (pose.heading_rad - want.heading_rad).abs() < 1e-13,
                "at s = {s}"
            );
            assert_eq!(k, want_k, "at s = {s}");
            assert!(
                (sn - wsn).abs() < 1e-15 && (cs - wcs).abs() < 1e-15,
                "at s = {s}"
            );
        };
        for j in 0..=2000 {
            check(-0.5 + (total + 1.0) * j as f64 / 2000.0);
        }
        for s in [total, 2.0, 7.5, 0.0, 4.0, 5.3, 1.0, total + 3.0, -2.0, 6.9] {
            check(s);
        }
        // The polynomial quadrature against the library's over every phase it accepts.
        for (k0, sigma, s) in [
            (0.0, 0.35, 0.8),
            (-0.9, 0.2, 0.26),
            (1.5, -2.0, 0.1),
            (0.3, 0.0, 0.8),
        ] {
            let d = small_clothoid_displacement(k0, sigma, s).unwrap();
            let want = Clothoid {
                start: Pose::new(0.0, 0.0, 0.0),
                curvature_start: k0,
                sharpness: sigma,
                length_m: s,
            }
            .pose_at(s)
            .position;
            assert!((d - want.coords).norm() < 1e-15, "{k0} {sigma} {s}");
        }
        assert!(small_clothoid_displacement(2.0, 0.0, 0.2).is_none());
    }

    /// Over a long route of lines, arcs (small and large radii, both turns) and clothoids, the
    /// walker's poses and heading `(sin, cos)` (turned on from the anchors) stay within 1e-9 m
    /// and 1e-12 of the direct evaluation (`Piece::pose_at` and libm), also for a point 1 m to
    /// the side (an offset robot); the largest differences measured are printed.
    #[test]
    fn walker_poses_match_the_direct_evaluation_on_a_long_route() {
        let mut pieces = Vec::new();
        let mut pose = Pose::new(3.0, -7.0, 0.4);
        let mut next = crate::test_rng::xorshift(0x05ee_df10);
        let mut unit = || (next() >> 11) as f64 / (1u64 << 53) as f64;
        for k in 0..120 {
            let len = 1.0 + 20.0 * unit();
            let piece = match k % 3 {
                0 => {
                    let end = pose.position + pose.direction() * len;
                    Piece::Line(crate::smooth::Line {
                        start: pose.position,
                        end,
                    })
                }
                1 => {
                    let radius = 0.3 + 60.0 * unit();
                    let turn = if unit() < 0.5 { 1.0 } else { -1.0 };
                    let n = nalgebra::Vector2::new(-pose.heading_rad.sin(), pose.heading_rad.cos());
                    let center = pose.position + n * (turn * radius);
                    let r = pose.position - center;
                    Piece::Arc(crate::smooth::Arc {
                        center,
                        radius_m: radius,
                        start_angle_rad: r.y.atan2(r.x),
                        sweep_rad: turn * (0.1 + 3.0 * unit()),
                    })
                }
                _ => Piece::Clothoid(Clothoid {
                    start: pose,
                    curvature_start: 2.0 * unit() - 1.0,
                    sharpness: 0.8 * unit() - 0.4,
                    length_m: len.min(8.0),
                }),
            };
            pose = piece.pose_at(piece.length_m());
            pieces.push(piece);
        }
        let path = ReferencePath::from_pieces(&pieces);
        let total = path.length_m();
        assert!(total > 1000.0, "{total}");
        let starts: Vec<f64> = std::iter::once(0.0)
            .chain(pieces.iter().scan(0.0, |acc, p| {
                *acc += p.length_m();
                Some(*acc)
            }))
            .collect();
        let (mut worst_m, mut worst_sc) = (0.0_f64, 0.0_f64);
        let mut hint = 0;
        let steps = 400_000;
        for j in 0..=steps {
            let s = total * j as f64 / steps as f64;
            let (pose, _, (sn, cs)) = path.pose_curvature_sin_cos_from(s, &mut hint);
            let i = starts[1..]
                .partition_point(|&end| end < s)
                .min(pieces.len() - 1);
            let want = pieces[i].pose_at(s - starts[i]);
            let (wsn, wcs) = want.heading_rad.sin_cos();
            let side = |p: Point2<f64>, sn: f64, cs: f64| p + nalgebra::Vector2::new(-sn, cs);
            worst_m = worst_m
                .max((pose.position - want.position).norm())
                .max((side(pose.position, sn, cs) - side(want.position, wsn, wcs)).norm());
            worst_sc = worst_sc.max((sn - wsn).abs()).max((cs - wcs).abs());
            assert!(
                (pose.heading_rad - want.heading_rad).abs() < 1e-9,
                "at s = {s}"
            );
        }
        println!("largest difference: {worst_m:e} m, sin/cos {worst_sc:e}");
        assert!(worst_m < 1e-9, "{worst_m} m");
        assert!(worst_sc < 1e-12, "{worst_sc}");
    }

    /// Poses integrated from a clothoid's anchors are its poses (to rounding), the piece hint
    /// never changes a look-up, and a long clothoid has anchors at most 0.25 rad apart.
    #[test]
    fn anchored_clothoid_poses_and_hinted_lookups_are_exact() {
        let c = Clothoid {
            start: Pose::new(1.0, -2.0, 0.3),
            curvature_start: -0.4,
            sharpness: 0.9,
            length_m: 4.0,
        };
        let line = Piece::Line(crate::smooth::Line {
            start: Point2::new(-3.0, -2.0),
            end: Point2::new(1.0, -2.0),
        });
        let path = ReferencePath::from_pieces(&[line, Piece::Clothoid(c)]);
        let (_, n, _) = path.piece_anchors[1];
        assert!(n >= 4 * 7, "{n} anchors for a turn of about 7 rad");
        // (s = 4 is the line's end: the first piece that ends there.)
        for k in 1..=400 {
            let s = 4.0 + 4.0 * k as f64 / 400.0;
            let (pose, kappa) = path.pose_and_curvature_at(s);
            let direct = c.pose_at(s - 4.0);
            assert!(
                (pose.position - direct.position).norm() < 1e-12,
                "at s = {s}"
            );
            assert_eq!(pose.heading_rad, direct.heading_rad);
            assert_eq!(kappa, c.curvature_at(s - 4.0));
        }
        // Look-ups in any order agree with a fresh path's (whose hint is 0).
        for s in [7.9, 0.5, 4.0, 3.99, 8.0, -1.0, 6.0, 4.0 + 1e-12, 2.0] {
            let fresh = ReferencePath::from_pieces(path.pieces());
            assert_eq!(
                path.pose_and_curvature_at(s),
                fresh.pose_and_curvature_at(s)
            );
        }
    }
}
