//! The segment test: supercover walk, distance-transform skip, exact narrow phase (DESIGN.md
//! section 2).

use super::geometry::{segment_meets_box, segment_square_dist2, Seg};
use super::*;

impl ObstacleMap {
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
        // With no clearance, a segment that crosses few lines of its minor axis costs a few run
        // lookups whatever its length: cheaper than tracing it, most of all along a wall. (The
        // run test rejects ends off the map by itself.)
        if c == 0.0 && du.abs().min(dv.abs()) <= RUNS_ONLY_MINOR_CELLS {
            return self.runs_are_free(&Seg { u0, v0, u1, v1 });
        }
        self.trace(Seg { u0, v0, u1, v1 }, c, |seg| {
            self.exact_segment_is_free(seg, c)
        })
    }

    /// Whether the segment from `a` to `b` (cell units) crosses no occupied square's interior:
    /// it may run along their borders and through their corners (each square shrunk by
    /// [`SLACK_CELLS`], so that rounding never blocks a segment that only touches). A path that
    /// touches obstacles is a limit of free ones, so this is the test of lower bounds on path
    /// lengths (`search::subgoal::optimum`). `false` when an end is not more than the slack
    /// inside the map, or not finite.
    pub(crate) fn segment_misses_interiors(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let seg = Seg {
            u0: a.0,
            v0: a.1,
            u1: b.0,
            v1: b.1,
        };
        if (seg.u1 - seg.u0).abs().min((seg.v1 - seg.v0).abs()) <= RUNS_ONLY_MINOR_CELLS {
            return self.runs_pass::<true>(&seg);
        }
        self.trace(seg, 0.0, |seg| self.runs_pass::<true>(seg))
    }

    /// The tracing of a disc of radius `c` (cells) along `seg`, with `exact` the exact test of a
    /// stretch where the free radius is small (the caller's, by the disc and squares it means).
    #[inline(always)]
    fn trace(&self, seg: Seg, c: f64, exact: impl Fn(&Seg) -> bool) -> bool {
        let Seg { u0, v0, u1, v1 } = seg;
        let (du, dv) = (u1 - u0, v1 - v0);
        // An end off the map or on its border touches the outside, which counts as occupied, and
        // so does a disc wider than the map. (This also keeps far-off ends and clearances, whose
        // lengths and reaches would overflow, out of the tracing.)
        let (w, h) = (self.grid.width() as f64, self.grid.height() as f64);
        let inside = |u: f64, v: f64| u > 0.0 && u < w && v > 0.0 && v < h;
        if !(inside(u0, v0) && inside(u1, v1)) || c > w + h {
            return false;
        }
        let len = (du * du + dv * dv).sqrt();
        // Multiplying by the inverse keeps a division off the walk's dependency chain.
        let inv_len = 1.0 / len;
        // Sphere tracing on the distance transform: every point within `D - c` of a point whose
        // cell is `D` from all obstacles is free, so skip that stretch without looking at cells.
        // Where the free radius is small, test the next stretch exactly cell by cell. `D` is read
        // from the one-byte codes (rounded down: skips are a little shorter, never unsafe).
        let mut t = 0.0_f64;
        let mut stretch = EXACT_STRETCH_CELLS;
        loop {
            let (pu, pv) = (u0 + t * du, v0 + t * dv);
            let (ix, iy) = (floor_i64(pu), floor_i64(pv));
            let free_radius = match self.free_radius_at(ix, iy) {
                Some(r) => r - c - SKIP_MARGIN_CELLS,
                None => return false, // outside the map
            };
            if free_radius >= MIN_SKIP_CELLS {
                if t * len + free_radius >= len {
                    return true;
                }
                t += free_radius * inv_len;
            } else {
                let t1 = if len > stretch {
                    (t + stretch * inv_len).min(1.0)
                } else {
                    1.0
                };
                let seg = Seg {
                    u0: pu,
                    v0: pv,
                    u1: if t1 >= 1.0 { u1 } else { u0 + t1 * du },
                    v1: if t1 >= 1.0 { v1 } else { v0 + t1 * dv },
                };
                if !exact(&seg) {
                    return false;
                }
                if t1 >= 1.0 {
                    return true;
                }
                t = t1;
                stretch = (stretch * 2.0).min(MAX_EXACT_STRETCH_CELLS);
            }
        }
    }

    /// Whether the segment `a b` certainly comes within `clearance_m` of the occupied square
    /// just past `b` towards `a`, or the one just past `a` towards `b` (a little less than one
    /// cell plus the clearance along the segment): where a chord that cuts a path's corner
    /// enters the obstacle that its end rounds. Then [`ObstacleMap::segment_is_free`] on `a b` is
    /// `false`: a quick exact proof that a chord is blocked, for Algorithm 1's pass over a path
    /// already pulled taut, whose way-points sit at the corners they round. `false` proves
    /// nothing. At most two cell reads and segment-square tests. A cell outside the map counts
    /// as occupied, as it does for the segment test.
    #[inline]
    pub(crate) fn segment_blocked_at_ends(
        &self,
        a: Point2<f64>,
        b: Point2<f64>,
        clearance_m: f64,
    ) -> bool {
        let (u0, v0) = self.grid.to_cell_units(a);
        let (u1, v1) = self.grid.to_cell_units(b);
        let c = clearance_m / self.grid.resolution_m();
        let (du, dv) = (u1 - u0, v1 - v0);
        // Any non-finite input (or a degenerate segment) makes the step non-finite.
        let step = (NEAR_STEP_CELLS + c) / (du * du + dv * dv).sqrt();
        let (su, sv) = (du * step, dv * step);
        if !(su.is_finite() && sv.is_finite() && u0.is_finite() && v0.is_finite() && c >= 0.0) {
            return false;
        }
        let seg = Seg { u0, v0, u1, v1 };
        // The segment test keeps SLACK_CELLS on the blocked side; this proof keeps none, so
        // whatever it calls blocked, the segment test does too.
        let touches = |pu: f64, pv: f64| {
            let (jx, jy) = (floor_i64(pu), floor_i64(pv));
            if !self.grid.is_occupied(jx, jy) {
                return false;
            }
            let (x, y) = (jx as f64, jy as f64);
            if c == 0.0 {
                segment_meets_box(&seg, x, y, x + 1.0, y + 1.0)
            } else {
                segment_square_dist2(&seg, x, y) <= c * c
            }
        };
        touches(u1 - su, v1 - sv) || touches(u0 + su, v0 + sv)
    }

    /// The exact supercover test of one segment (cell units, clearance `c` in cells).
    fn exact_segment_is_free(&self, seg: &Seg, c: f64) -> bool {
        if c == 0.0 {
            self.runs_are_free(seg)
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

    /// The exact test with no clearance, by runs: the supercover's cells grouped per line of the
    /// minor axis (rows for a shallow segment, columns for a steep one), each group a run along
    /// the major axis that the free-run tables settle in one lookup per [`RUN_CAP`] cells. A
    /// segment along a wall costs a lookup per row it crosses, not one per cell.
    #[inline(always)]
    pub(super) fn runs_are_free(&self, seg: &Seg) -> bool {
        self.runs_pass::<false>(seg)
    }

    /// [`ObstacleMap::runs_are_free`], of the squares shrunk by the slack when `SHRUNK` (see
    /// [`lines`]): what the segment crosses the interior of.
    #[inline(always)]
    fn runs_pass<const SHRUNK: bool>(&self, seg: &Seg) -> bool {
        let (w, h) = (self.grid.width(), self.grid.height());
        let (du, dv) = (seg.u1 - seg.u0, seg.v1 - seg.v0);
        if du.abs() >= dv.abs() {
            lines::<SHRUNK>(seg.u0, seg.v0, seg.u1, seg.v1, (w, h), |iy, lo, hi| {
                let row = iy * w;
                (SHRUNK && lo > hi) || free_run(lo, hi, |ix| self.run_x[row + ix])
            })
        } else {
            lines::<SHRUNK>(seg.v0, seg.u0, seg.v1, seg.u1, (h, w), |ix, lo, hi| {
                (SHRUNK && lo > hi) || free_run(lo, hi, |iy| self.run_y[iy * w + ix])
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

/// Whether cells `lo..=hi` of one line are all free, given `run(k)`: the free run starting at
/// cell `k` of the line (0 when occupied, [`RUN_CAP`] for "at least that many").
#[inline]
fn free_run(lo: usize, hi: usize, run: impl Fn(usize) -> u8) -> bool {
    let mut k = lo;
    loop {
        let r = run(k);
        if r == 0 {
            return false;
        }
        k += usize::from(r);
        if k > hi {
            return true;
        }
        if r < RUN_CAP {
            return false; // the cell after the run is occupied
        }
    }
}

/// The supercover of a segment grouped in lines across the major axis `a` (|da| >= |db|), on a
/// map `size.0` cells along `a` and `size.1` lines: for each unit line `j` of `b` that the
/// segment's closed neighbourhood meets (from the start's side on), the range `lo..=hi` of `a`
/// cells it covers in that line, given to `visit` until it returns `false`. Every cell whose
/// closed square meets the segment is in some range (each range widened by [`SLACK_CELLS`]
/// against rounding), so `true` means the supercover is all accepted. `SHRUNK`: the squares
/// shrink by the slack instead, so a range holds the cells whose interior the segment crosses
/// (a range may then be empty, `lo > hi`), and a segment that only touches a square's border or
/// corner is not given it. `false` at once when
/// a cell of it is off the map (outside counts as occupied), so `visit` gets only cells on it.
#[inline]
fn lines<const SHRUNK: bool>(
    a0: f64,
    b0: f64,
    a1: f64,
    b1: f64,
    size: (usize, usize),
    mut visit: impl FnMut(usize, usize, usize) -> bool,
) -> bool {
    let slack = if SHRUNK { -SLACK_CELLS } else { SLACK_CELLS };
    let (da, db) = (a1 - a0, b1 - b0);
    let (amin, amax) = if a0 <= a1 { (a0, a1) } else { (a1, a0) };
    let (bmin, bmax) = if b0 <= b1 { (b0, b1) } else { (b1, b0) };
    // The cells run from `ceil(min - slack) - 1` to `floor(max + slack)` on both axes: all on the
    // map exactly when these hold (written so that NaN fails them).
    // (Shrunk squares too ask the ends to keep the slack from the border.)
    let border = slack.abs();
    let on_map = amin - border > 0.0
        && amax + border < size.0 as f64
        && bmin - border > 0.0
        && bmax + border < size.1 as f64;
    if !on_map {
        return false;
    }
    // From here every value converted lies in (0, size), where truncating is flooring.
    let low_cell = |x: f64| {
        let y = x - slack;
        let t = y as i64;
        (t - i64::from(t as f64 == y)) as usize // ceil(y) - 1
    };
    let high_cell = |x: f64| (x + slack) as i64 as usize;
    let (cmin, cmax) = (low_cell(amin), high_cell(amax));
    let (first, last) = (low_cell(bmin), high_cell(bmax));
    // A segment that moves less than the slack across the lines covers its whole `a` range in
    // each (a superset, and no division by a vanishing `db`).
    if db.abs() <= slack.abs() {
        return (first..=last).all(|j| visit(j, cmin, cmax));
    }
    // Line `j` holds the part of the segment with `b` in `[j - slack, j + 1 + slack]`: its `a`
    // values lie between `at(j)` and `at(j + 1) + across`, clamped to the segment's own. `at`
    // advances by one addition a line (a half-unit rounding each, next to the formula's own
    // rounding of `b` times the slope; the test against the cell walk holds it to the cells).
    let inv_slope = da / db;
    let at = |j: usize| a0 + (j as i64 as f64 - slack - b0) * inv_slope;
    let across = 2.0 * slack * inv_slope;
    // Plain comparisons (no NaN here): one instruction each, where `min` and `clamp` take more.
    let (lo_of, hi_of) = (
        |x: f64, y: f64| if x < y { x } else { y },
        |x: f64, y: f64| if x > y { x } else { y },
    );
    let range = |x: f64, y: f64| {
        let (lo, hi) = (lo_of(x, y), hi_of(x, y));
        let clamp = |x: f64| lo_of(hi_of(x, amin), amax);
        (low_cell(clamp(lo)), high_cell(clamp(hi)))
    };
    if db >= 0.0 {
        let mut here = at(first);
        for j in first..=last {
            let next = here + inv_slope;
            let (lo, hi) = range(here, next + across);
            if !visit(j, lo, hi) {
                return false;
            }
            here = next;
        }
    } else {
        let mut above = at(last + 1);
        for j in (first..=last).rev() {
            let here = above - inv_slope;
            let (lo, hi) = range(here, above + across);
            if !visit(j, lo, hi) {
                return false;
            }
            above = here;
        }
    }
    true
}

/// Visits every cell `(ix, iy)` whose closed square meets the segment, from its start towards its
/// end, until `visit` returns `false`; returns `false` then, `true` if every cell passed.
#[inline]
pub(super) fn supercover(seg: &Seg, mut visit: impl FnMut(i64, i64) -> bool) -> bool {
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
pub(super) fn strips(
    a0: f64,
    b0: f64,
    a1: f64,
    b1: f64,
    mut visit: impl FnMut(i64, i64) -> bool,
) -> bool {
    let (da, db) = (a1 - a0, b1 - b0);
    let (amin, amax) = if a0 <= a1 { (a0, a1) } else { (a1, a0) };
    // Saturating: a far-off end must not wrap round to a cell index.
    let first = ceil_i64(amin - SLACK_CELLS).saturating_sub(1);
    let last = floor_i64(amax + SLACK_CELLS);
    // One division per segment, not two per strip; SLACK_CELLS covers the different rounding.
    let slope = if da == 0.0 { 0.0 } else { db / da };
    let b_at = |a: f64| b0 + (a - a0) * slope;
    let up = db >= 0.0;
    if da >= 0.0 {
        let mut i = first;
        while i <= last {
            if !column(i, amin, amax, b_at, up, &mut visit) {
                return false;
            }
            i += 1;
        }
    } else {
        let mut i = last;
        while i >= first {
            if !column(i, amin, amax, b_at, up, &mut visit) {
                return false;
            }
            i -= 1;
        }
    }
    true
}

/// The cells of strip `i` (the `a` interval `[i, i + 1]`) that the segment covers, in the order
/// of increasing `b` when `up`.
#[inline(always)]
fn column(
    i: i64,
    amin: f64,
    amax: f64,
    b_at: impl Fn(f64) -> f64,
    up: bool,
    visit: &mut impl FnMut(i64, i64) -> bool,
) -> bool {
    let lo = (i as f64).clamp(amin, amax);
    let hi = ((i + 1) as f64).clamp(amin, amax);
    let (bl, bh) = (b_at(lo), b_at(hi));
    let (bmin, bmax) = if bl <= bh { (bl, bh) } else { (bh, bl) };
    let jfirst = ceil_i64(bmin - SLACK_CELLS).saturating_sub(1);
    let jlast = floor_i64(bmax + SLACK_CELLS);
    if up {
        let mut j = jfirst;
        while j <= jlast {
            if !visit(i, j) {
                return false;
            }
            j += 1;
        }
    } else {
        let mut j = jlast;
        while j >= jfirst {
            if !visit(i, j) {
                return false;
            }
            j -= 1;
        }
    }
    true
}
