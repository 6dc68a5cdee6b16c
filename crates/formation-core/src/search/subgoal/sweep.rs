//! The direct-h-reachable sweep of simple subgoal graphs (Uras, Koenig and Hernandez 2013), with
//! the straight runs found 64 cells per step in bit sets of "stop" cells.
//!
//! A cell `q` is direct-h-reachable from `s` when an octile-shortest move sequence on the mask (no
//! corner cutting), diagonal moves first, reaches it with no stop cell before `q`. The sweep walks
//! the diagonal ray of each quadrant and, from each of its cells, the two straight rays, each
//! bounded by the one before (the paper's "clearance" bounds), so every such `q` is seen once.

use super::SubgoalGraph;
use crate::search::index::SearchIndex;
use std::f64::consts::SQRT_2;

/// Cardinal and diagonal unit moves.
pub(super) const CARDINALS: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
pub(super) const DIAGONALS: [(i64, i64); 4] = [(1, 1), (-1, 1), (-1, -1), (1, -1)];

/// A move from `(x, y)` by `(dx, dy)` on the mask, without corner cutting.
#[inline]
pub(super) fn legal(index: &SearchIndex, x: i64, y: i64, dx: i64, dy: i64) -> bool {
    index.free(x + dx, y + dy)
        && (dx == 0 || dy == 0 || (index.free(x + dx, y) && index.free(x, y + dy)))
}

/// Cells where a straight run stops: out of the mask, or a subgoal. Kept by rows and by columns
/// so that both straight directions scan whole words (2 bits per cell).
#[derive(Debug, Clone)]
pub(super) struct StopBits {
    width: usize,
    height: usize,
    words_per_row: usize,
    words_per_col: usize,
    rows: Vec<u64>,
    cols: Vec<u64>,
}

impl StopBits {
    /// Stop cells of `index`'s mask and the subgoals `is_subgoal` names.
    pub fn new(index: &SearchIndex, is_subgoal: impl Fn(usize, usize) -> bool) -> Self {
        let (w, h) = (index.width, index.height);
        let (wpr, wpc) = (w.div_ceil(64), h.div_ceil(64));
        let mut rows = vec![0u64; wpr * h];
        let mut cols = vec![0u64; wpc * w];
        for y in 0..h {
            for x in 0..w {
                if !index.free(x as i64, y as i64) || is_subgoal(x, y) {
                    rows[y * wpr + x / 64] |= 1 << (x % 64);
                    cols[x * wpc + y / 64] |= 1 << (y % 64);
                }
            }
        }
        StopBits {
            width: w,
            height: h,
            words_per_row: wpr,
            words_per_col: wpc,
            rows,
            cols,
        }
    }

    pub fn bytes(&self) -> usize {
        (self.rows.capacity() + self.cols.capacity()) * 8
    }

    /// Whether cell `(x, y)` is a stop (a cell outside the map is).
    #[inline]
    pub fn is_stop(&self, x: i64, y: i64) -> bool {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return true;
        }
        let (x, y) = (x as usize, y as usize);
        self.rows[y * self.words_per_row + x / 64] >> (x % 64) & 1 == 1
    }

    /// The first stop cell strictly after `(x, y)` along the cardinal direction `(dx, dy)`, as
    /// its coordinate along the line; `-1` or the line's length when the run leaves the map.
    #[inline]
    pub fn first_stop(&self, x: i64, y: i64, dx: i64, dy: i64) -> i64 {
        if dy == 0 {
            let line = &self.rows[y as usize * self.words_per_row..][..self.words_per_row];
            first_set(line, self.width, x, dx > 0)
        } else {
            let line = &self.cols[x as usize * self.words_per_col..][..self.words_per_col];
            first_set(line, self.height, y, dy > 0)
        }
    }
}

/// First set bit of `line` (of `len` bits) strictly after `pos` (forward) or before it; `len` or
/// `-1` when there is none.
#[inline]
fn first_set(line: &[u64], len: usize, pos: i64, forward: bool) -> i64 {
    if forward {
        let start = pos + 1;
        if start >= len as i64 {
            return len as i64;
        }
        let start = start as usize;
        let mut i = start / 64;
        let mut word = line[i] & (!0u64 << (start % 64));
        loop {
            if word != 0 {
                return ((i * 64) + word.trailing_zeros() as usize).min(len) as i64;
            }
            i += 1;
            if i == line.len() {
                return len as i64;
            }
            word = line[i];
        }
    } else {
        if pos <= 0 {
            return -1;
        }
        let start = (pos - 1) as usize;
        let mut i = start / 64;
        let keep = if start % 64 == 63 {
            !0u64
        } else {
            (1u64 << (start % 64 + 1)) - 1
        };
        let mut word = line[i] & keep;
        loop {
            if word != 0 {
                return (i * 64 + 63 - word.leading_zeros() as usize) as i64;
            }
            if i == 0 {
                return -1;
            }
            i -= 1;
            word = line[i];
        }
    }
}

/// What a sweep stops at: the subgoals (by id) and, in a query, one extra cell (the goal).
pub(super) struct Stops<'a> {
    pub index: &'a SearchIndex,
    pub bits: &'a StopBits,
    pub graph: &'a SubgoalGraph,
    pub extra: Option<((i64, i64), u32)>,
}

/// Where a straight run of a sweep ends: at the cell after its last free step (a subgoal, or a
/// cell out of the mask or the map: told apart only when it matters, by the subgoal's id), or at
/// the extra stop (its id).
#[derive(Clone, Copy)]
enum End {
    Cell((i64, i64)),
    Extra(u32),
}

impl Stops<'_> {
    /// Free steps from `p` along the cardinal direction `d` before a blocked move or a stop
    /// cell, and where the run ends.
    #[inline]
    fn straight(&self, (x, y): (i64, i64), (dx, dy): (i64, i64)) -> (i64, End) {
        let along = if dy == 0 { x } else { y };
        let c = self.bits.first_stop(x, y, dx, dy);
        let steps = (c - along).abs() - 1;
        let at = |k: i64| (x + k * dx, y + k * dy);
        if let Some((e, id)) = self.extra {
            // The extra stop on this ray, at or before the first stop cell.
            let k = if dy == 0 { e.0 - x } else { e.1 - y } * (dx + dy);
            if k >= 1 && k <= steps + 1 && at(k) == e {
                return (k - 1, End::Extra(id));
            }
        }
        (steps, End::Cell(at(steps + 1)))
    }

    /// Visits the stop a run ended at when `keep` accepts its cell (`octile`: the cell's octile
    /// distance from the sweep's centre); whether the run ended at a stop (visited or not).
    #[inline]
    fn reach(&self, end: End, octile: f64, keep: &impl Keep, visit: &mut impl FnMut(u32)) -> bool {
        match end {
            // A stop cell in the mask is a subgoal; out of it, no cell is.
            End::Cell(c) => match self.graph.id_at(c.0, c.1) {
                Some(id) => {
                    if keep(c, octile) {
                        visit(id);
                    }
                    true
                }
                None => false,
            },
            End::Extra(id) => {
                if self.extra.is_some_and(|(e, _)| keep(e, octile)) {
                    visit(id);
                }
                true
            }
        }
    }

    /// The direct-h-reachable stops of `s` (the paper's sweep): `visit` gets each one's id (an
    /// id may come more than once).
    pub fn direct_h_reachable(&self, s: (i64, i64), visit: &mut impl FnMut(u32)) {
        let all = |_: (i64, i64), _: f64| true;
        let from_s = self.cardinal_runs(s, &all, visit);
        for d in DIAGONALS {
            self.quadrant(s, &from_s, d, &all, visit);
        }
    }

    /// The straight runs from `s`, by direction of [`CARDINALS`]: their free steps (each bounds
    /// the side runs of the two diagonals beside it, see [`Stops::quadrant`]). `visit` gets
    /// the stops they end at whose cells `keep` accepts.
    pub fn cardinal_runs(
        &self,
        s: (i64, i64),
        keep: &impl Keep,
        visit: &mut impl FnMut(u32),
    ) -> [i64; 4] {
        let mut from_s = [0i64; 4];
        for (steps, c) in from_s.iter_mut().zip(CARDINALS) {
            let (j, end) = self.straight(s, c);
            *steps = j;
            self.reach(end, (j + 1) as f64, keep, visit);
        }
        from_s
    }

    /// The stops of `s`'s sweep in the quadrant of diagonal `d`, bounded by the straight runs
    /// `from_s` ([`Stops::cardinal_runs`]): `visit` gets those whose cells `keep` accepts.
    pub fn quadrant(
        &self,
        s: (i64, i64),
        from_s: &[i64; 4],
        d: (i64, i64),
        keep: &impl Keep,
        visit: &mut impl FnMut(u32),
    ) {
        let mut walk = Quadrant::new(s, from_s, d);
        while self.step(&mut walk, keep, visit) {}
    }

    /// One diagonal step of a [`Quadrant`] walk and the side runs from the cell it reaches;
    /// `false` once the quadrant is done (then and after, nothing is visited).
    #[inline]
    pub fn step(&self, walk: &mut Quadrant, keep: &impl Keep, visit: &mut impl FnMut(u32)) -> bool {
        if walk.done {
            return false;
        }
        let ((x, y), (dx, dy)) = (walk.at, walk.d);
        // The move's two corner cells (no corner cutting), where the last side runs did not
        // settle them.
        let corner = |k: usize, (cx, cy): (i64, i64)| match walk.first[k] {
            FIRST_FREE => true,
            FIRST_BLOCKED => false,
            _ => self.index.free(cx, cy),
        };
        let (x, y) = if corner(0, (x + dx, y)) && corner(1, (x, y + dy)) {
            (x + dx, y + dy)
        } else {
            walk.done = true;
            return false;
        };
        walk.at = (x, y);
        walk.steps += 1;
        let octile = walk.steps as f64 * SQRT_2;
        // The diagonal ends at a stop (the extra one first), or where its cell is out of the
        // mask: a stop cell that is no subgoal.
        let stop = match self.extra {
            Some((e, id)) if (x, y) == e => Some(id),
            _ if self.bits.is_stop(x, y) => match self.graph.id_at(x, y) {
                Some(id) => Some(id),
                None => {
                    walk.done = true;
                    return false;
                }
            },
            _ => None,
        };
        if let Some(id) = stop {
            if keep((x, y), octile) {
                visit(id);
            }
            walk.done = true;
            return false;
        }
        if !keep((x, y), octile) {
            walk.done = true;
            return false;
        }
        // A side whose bound is below 0 can neither visit nor lower it again: once both are,
        // the rest of the diagonal only walks to its end.
        for (k, side) in [(dx, 0), (0, dy)].into_iter().enumerate() {
            let m = &mut walk.max[k];
            if *m < 0 {
                walk.first[k] = FIRST_UNKNOWN;
                continue;
            }
            let (mut j, end) = self.straight((x, y), side);
            // The run's first cell is free when it takes a step or ends at a stop in the mask.
            let mut first = if j > 0 { FIRST_FREE } else { FIRST_BLOCKED };
            if j <= *m && self.reach(end, octile + (j + 1) as f64, keep, visit) {
                first = FIRST_FREE;
                j -= 1;
            }
            walk.first[k] = first;
            if j < *m {
                *m = j;
            }
        }
        true
    }
}

/// Which cells a sweep keeps: `keep(q, octile)` with `octile` the octile distance of cell `q`
/// from the sweep's centre.
///
/// It must be monotone along a quadrant: when it refuses a cell of the diagonal it refuses every
/// cell the sweep reaches from there on (the diagonal's later cells and the side runs from
/// them), so the walk stops there. `octile` plus any distance from `q` that is 1-Lipschitz (each
/// move changes it by at most the move's length) compared with a bound is.
pub(super) trait Keep: Fn((i64, i64), f64) -> bool {}
impl<F: Fn((i64, i64), f64) -> bool> Keep for F {}

/// What a [`Quadrant`] walk knows of the first cell of a side run from its last diagonal cell
/// (the corner cell of the next diagonal move).
const FIRST_UNKNOWN: u8 = 0;
const FIRST_FREE: u8 = 1;
const FIRST_BLOCKED: u8 = 2;

/// A quadrant of a sweep walked a diagonal step at a time ([`Stops::step`]), so that two sweeps
/// can take turns.
pub(super) struct Quadrant {
    /// The last diagonal cell reached.
    at: (i64, i64),
    d: (i64, i64),
    /// The bounds of the two side runs (along `(d.0, 0)` and `(0, d.1)`): a run longer than its
    /// bound is not h-reachable past it.
    max: [i64; 2],
    /// The first cells of the last side runs ([`FIRST_UNKNOWN`] and the others).
    first: [u8; 2],
    /// Diagonal steps taken.
    steps: i64,
    done: bool,
}

impl Quadrant {
    /// The walk of the quadrant of diagonal `(dx, dy)` of the sweep from `s` whose straight runs
    /// are `from_s` ([`Stops::cardinal_runs`]).
    pub fn new(s: (i64, i64), from_s: &[i64; 4], (dx, dy): (i64, i64)) -> Self {
        // `CARDINALS` is (1, 0), (0, 1), (-1, 0), (0, -1).
        Quadrant {
            at: s,
            d: (dx, dy),
            max: [from_s[(1 - dx) as usize], from_s[(2 - dy) as usize]],
            // A straight run from `s` with a free step starts with a free cell.
            first: [(1 - dx) as usize, (2 - dy) as usize].map(|c| {
                if from_s[c] > 0 {
                    FIRST_FREE
                } else {
                    FIRST_UNKNOWN
                }
            }),
            steps: 0,
            done: false,
        }
    }
}
