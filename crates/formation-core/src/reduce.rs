//! Algorithm 1: way-point reduction by string pulling (DESIGN.md section 4, our definition).
//!
//! One forward sweep: keep the start as the anchor; walk the way-points in order and, as long as
//! the segment from the anchor to the next way-point is visible (exactly collision-free with the
//! clearance), skip the current one; when it is not, keep the current way-point as the new anchor.
//! Each way-point is tested once (a short stretch beside it first, a cheap rejection), so a path of
//! `n` way-points costs at most `n - 2` segment tests (the old backward scan from the goal cost up
//! to `n^2 / 2`). By the triangle inequality the
//! result is never longer than the input, and every segment it adds was tested.

use crate::error::{check_non_negative, PlanError};
use crate::obstacles::ObstacleMap;
use nalgebra::Point2;

/// Reduces `path` in place and returns how many way-points were removed. Allocates nothing.
///
/// Every segment of the result is either one that was tested free here or a segment of the input
/// (kept where the next way-point is not visible from the anchor), so a collision-free input stays
/// collision-free. At most `n - 2` segment tests for `n` way-points.
///
/// Errors: [`PlanError::InvalidParameter`] for a negative or non-finite clearance.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap, reduce::reduce_waypoints};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &[false; 100]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let mut path = vec![Point2::new(0.5, 0.5), Point2::new(1.5, 1.5), Point2::new(2.5, 1.5),
///                     Point2::new(5.5, 5.5)];
/// let removed = reduce_waypoints(&map, 0.0, &mut path).unwrap();
/// assert_eq!(removed, 2);
/// assert_eq!(path, vec![Point2::new(0.5, 0.5), Point2::new(5.5, 5.5)]);
/// ```
pub fn reduce_waypoints(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
) -> Result<usize, PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    Ok(sweep(map, clearance_m, path, None, false, None, None).0)
}

/// Where one pass of [`reduce_waypoints`] removed way-points, as positions of its output: every
/// output position `m` with a removed way-point just before it (a mark), the first [`MARKS`] of
/// them listed, and the first and the last. Another pass over that output (same map and
/// clearance) then knows the result of every test at a position `m` whose anchor is way-point
/// `m - 1` while neither `m` nor `m + 1` is a mark: the three way-points were consecutive in the
/// first pass too, which tested the same chord from the same anchor and found it blocked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Removed {
    first: usize,
    last: usize,
    /// The first `min(count, MARKS)` marks, rising.
    marks: [usize; MARKS],
    /// How many marks there are (more than [`MARKS`]: those after the listed ones are known only
    /// to lie up to `last`).
    count: usize,
}

/// How many marks a [`Removed`] lists.
const MARKS: usize = 24;

impl Removed {
    /// The first mark, at `m`.
    fn new(m: usize) -> Self {
        let mut r = Removed {
            first: m,
            last: m,
            marks: [0; MARKS],
            count: 0,
        };
        r.push(m);
        r
    }

    /// Another mark, at `m` (past every earlier one).
    fn push(&mut self, m: usize) {
        if self.count < MARKS {
            self.marks[self.count] = m;
        }
        self.count += 1;
        self.last = m;
    }

    /// Up to which position the listed marks are all the marks there are.
    fn listed_up_to(&self) -> usize {
        if self.count <= MARKS {
            self.last
        } else {
            // The last listed mark and every position before it.
            self.marks[MARKS - 1]
        }
    }
}

/// Reads the marks of a [`Removed`] at rising positions.
struct Marks<'r> {
    removed: &'r Removed,
    /// Index of the first listed mark not below the last position asked about.
    next: usize,
    listed_up_to: usize,
}

impl Marks<'_> {
    /// Whether position `m` (not below any position asked about before) is known to carry no
    /// mark.
    fn unmarked(&mut self, m: usize) -> bool {
        let r = self.removed;
        if m > r.last {
            return true;
        }
        if m > self.listed_up_to {
            return false;
        }
        let listed = r.count.min(MARKS);
        while self.next < listed && r.marks[self.next] < m {
            self.next += 1;
        }
        !(self.next < listed && r.marks[self.next] == m)
    }
}

/// One pass of Algorithm 1 over a path already pulled taut (a pass's output, or tightened to the
/// corners), known to follow a pass which removed way-points at `after` (its output being `path`,
/// for the same map and clearance; `None`: nothing known): the same result as
/// [`reduce_waypoints`], bit for bit, without the tests whose answer that pass already gave, and
/// with a quick proof of blockage at the chords' ends first.
/// Returns how many way-points were removed and, if any, where. Allocates nothing.
pub(crate) fn reduce_waypoints_after(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
    after: Option<Removed>,
) -> Result<(usize, Option<Removed>), PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    Ok(sweep(map, clearance_m, path, after, true, None, None))
}

/// What is known of a way-point of a path read from the subgoal graph's any-angle layer
/// (`search::subgoal::corners`), for [`pull_layer_path`]: nothing, or that it is one of the
/// layer path's vertices, a subgoal's centre or a corner point (with the side its corner's
/// occupied cell is on).
pub(crate) mod kind {
    use nalgebra::Point2;

    /// Nothing known (the start and goal, the cells of moves, a moved way-point).
    pub const OTHER: u8 = 0;
    /// A subgoal's centre on the layer path.
    pub const CENTRE: u8 = 2;
    /// A corner point of the layer path: `CORNER | away(sx, sy)`.
    pub const CORNER: u8 = 4;
    /// The start or the goal, when the segment between them was tested and found blocked.
    pub const END: u8 = 8;

    /// A corner point's kind, its occupied cell diagonally opposite the signs `sx`, `sy` (+1 or
    /// -1: the direction away from it).
    pub fn corner(sx: i8, sy: i8) -> u8 {
        CORNER | u8::from(sx > 0) | u8::from(sy > 0) << 1
    }

    /// Whether `k` is a corner point's kind.
    pub fn is_corner(k: u8) -> bool {
        k & CORNER != 0
    }

    /// Whether `k` is a vertex of the layer path (a centre or a corner point; [`END`] shares no
    /// bit with them).
    pub fn is_layer(k: u8) -> bool {
        k & (CENTRE | CORNER) != 0
    }

    /// A corner point's away signs (+1 or -1 each, see [`corner`]) from its kind.
    #[inline]
    pub fn away(k: u8) -> (f64, f64) {
        (
            if k & 1 != 0 { 1.0 } else { -1.0 },
            if k & 2 != 0 { 1.0 } else { -1.0 },
        )
    }

    /// Whether a segment from the vertex of kind `k` at `p` to `q` cannot be taut at `p`: `p` is
    /// a corner point and `q` lies in the quadrant of its occupied cell or the one diagonally
    /// away, so the line through them has the two sides of its corner on either side. The layer
    /// has no such edge (`corners` module); the same test decides both there and here.
    #[inline]
    pub fn slack(k: u8, p: Point2<f64>, q: Point2<f64>) -> bool {
        is_corner(k) && {
            let (sx, sy) = away(k);
            let r = q - p;
            (r.x * sx) * (r.y * sy) > 0.0
        }
    }
}

/// Whether the chord from `a` to `b` (kinds `kinds`) that skips the way-point `q` is known to be
/// blocked. From the start to the goal ([`kind::END`] both) it is: the search tested that segment
/// first. The layer tested every pair of its vertices but two centres and the pairs
/// [`kind::slack`] at a corner end, and made the free ones edges; its path is a shortest one over
/// them. So a chord between two vertices of it that the layer tested and found free would give a
/// shorter path: it must be blocked, unless the path through `q` is no longer than the chord
/// (within rounding: `q` on or next to its line, a tie the layer's Dijkstra may break through
/// `q`). Otherwise nothing is known and the chord is tested. Should the reasoning fail anywhere,
/// the only effect is a way-point kept that could have gone: a kept way-point keeps an input
/// segment, so the result stays collision-free either way.
#[inline]
fn layer_chord_blocked(kinds: (u8, u8), a: Point2<f64>, q: Point2<f64>, b: Point2<f64>) -> bool {
    let (ka, kb) = kinds;
    // The chord from the start to the goal, tested by the search before it read the path.
    if ka == kind::END && kb == kind::END {
        return true;
    }
    kind::is_layer(ka)
        && kind::is_layer(kb)
        && !(ka == kind::CENTRE && kb == kind::CENTRE)
        && !kind::slack(ka, a, b)
        && !kind::slack(kb, b, a)
        // `q` off the line by more than 1e-5 of the chord: the detour is longer by at least
        // about 2e-10 of it, far above the Dijkstra's rounding.
        && (q - a).perp(&(b - a)).abs() > 1e-5 * (b - a).norm_squared()
}

/// What `search` does with a path read from the any-angle layer: as its pull of a cell path
/// (Algorithm 1, corner tightening, Algorithm 1 again), without the tests the layer answers:
/// `kinds[i]` is [`kind`] of `path[i]` (kept in step with `path`), chords between layer vertices
/// are known blocked ([`layer_chord_blocked`]) and corner points are not tightened (each is
/// already the corner candidate of its corner, and the layer path is shortest over them). So only
/// the ends, where the start and goal join the layer, cost segment tests, and `settle` (where
/// there are sight fans) answers most of them from their layer end.
pub(crate) fn pull_layer_path(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
    kinds: &mut Vec<u8>,
    settle: Option<&Settle>,
) -> Result<Option<Removed>, PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    debug_assert_eq!(path.len(), kinds.len());
    Ok(pull(map, clearance_m, path, true, Some(kinds), settle))
}

/// What may settle a chord's segment test from one end that is a vertex of the layer path:
/// `settle(p, kind, q)` is the segment test's answer on `p q` for the way-point `p` of `kind`,
/// or `None` (the search's sight fans: `search::subgoal::sight`).
pub(crate) type Settle<'a> = dyn Fn(Point2<f64>, u8, Point2<f64>) -> Option<bool> + 'a;

/// What both grid policies of `search` do with their cell path: string pulling (Algorithm 1),
/// the way-points onto the corners they round, pulling again (each step never lengthens and
/// tests every new segment). Returns where the last pull removed way-points, for
/// [`reduce_waypoints_after`] (`None` when it removed nothing: the path is then a fixed point of
/// Algorithm 1).
pub(crate) fn pull_cell_path(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
) -> Result<Option<Removed>, PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    Ok(pull(map, clearance_m, path, false, None, None))
}

/// Algorithm 1 (chords first tested at their ends with `ends_first`), the corner tightening and
/// Algorithm 1 again, with the layer path's `kinds` and `settle` where there are.
fn pull(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
    ends_first: bool,
    mut kinds: Option<&mut Vec<u8>>,
    settle: Option<&Settle>,
) -> Option<Removed> {
    let (_, first) = sweep(
        map,
        clearance_m,
        path,
        None,
        ends_first,
        kinds.as_deref_mut(),
        settle,
    );
    let (_, tried) = tighten(map, clearance_m, path, kinds.as_deref_mut(), settle);
    second_pass(map, clearance_m, path, first, tried, kinds, settle)
}

/// The pass of Algorithm 1 after the tightening, given the first pass's removals `first` and how
/// many moves the tightening `tried` (counting those it took back, whose way-points' kinds it
/// did not restore). When it tried none the path and its kinds are the first pass's output: if
/// that pass removed nothing it is a fixed point (nothing to do), else the pass skips the tests
/// the first one answered. Bit for bit the result of a fresh pass either way.
fn second_pass(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
    first: Option<Removed>,
    tried: usize,
    kinds: Option<&mut Vec<u8>>,
    settle: Option<&Settle>,
) -> Option<Removed> {
    let known = match (tried, first) {
        (0, None) => return None,
        (0, first) => first,
        _ => None,
    };
    sweep(map, clearance_m, path, known, true, kinds, settle).1
}

/// The forward sweep of [`reduce_waypoints`], skipping the tests `known` answers (see [`Removed`]).
/// With `ends_first` every chord first gets [`ObstacleMap::segment_blocked_at_ends`]: for a path
/// already pulled taut (most chords blocked where they enter the obstacle an end rounds; on the
/// movingai example's maze512-32-0 it proves about three quarters of the final pass's blocked
/// chords), not for a cell path (a quarter there, for more than it saves). The answers, and so
/// the result, are the same either way. With `kinds`, `settle` may answer a chord's test from
/// an end that is a layer vertex, with the test's own answer.
fn sweep(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut Vec<Point2<f64>>,
    known: Option<Removed>,
    ends_first: bool,
    mut kinds: Option<&mut Vec<u8>>,
    settle: Option<&Settle>,
) -> (usize, Option<Removed>) {
    let n = path.len();
    if n <= 2 {
        return (0, None);
    }
    // Before the first removal every test was blocked: those way-points stay as they are.
    let begin = known.map_or(1, |k| k.first.saturating_sub(1).clamp(1, n - 1));
    // Kept way-point number m goes to slot m <= its index, so reads (always ahead of the write
    // slot) never see an overwritten slot.
    let mut write = begin;
    let mut anchor_at = begin - 1;
    let mut anchor = path[anchor_at];
    let mut removed: Option<Removed> = None;
    // Way-point `i` kept at slot `write` after the anchor at input index `anchor_at`.
    let keep = |removed: &mut Option<Removed>, anchor_at: usize, i: usize, write: usize| {
        if anchor_at + 1 < i {
            match removed {
                Some(r) => r.push(write),
                None => *removed = Some(Removed::new(write)),
            }
        }
    };
    let mut marks = known.as_ref().map(|k| Marks {
        removed: k,
        next: 0,
        listed_up_to: k.listed_up_to(),
    });
    for i in begin..n - 1 {
        // Way-point i can be skipped if the anchor sees way-point i + 1 directly.
        let known_blocked = anchor_at + 1 == i
            && marks
                .as_mut()
                .is_some_and(|k| k.unmarked(i) && k.unmarked(i + 1));
        let known_blocked = known_blocked
            || kinds.as_ref().is_some_and(|k| {
                layer_chord_blocked((k[anchor_at], k[i + 1]), anchor, path[i], path[i + 1])
            });
        let blocked = known_blocked || {
            let b = path[i + 1];
            let settled = match (kinds.as_ref(), settle) {
                (Some(k), Some(f)) => f(anchor, k[anchor_at], b).or_else(|| f(b, k[i + 1], anchor)),
                _ => None,
            };
            !settled
                .unwrap_or_else(|| chord_is_free(map, clearance_m, anchor, path[i], b, ends_first))
        };
        if blocked {
            keep(&mut removed, anchor_at, i, write);
            anchor = path[i];
            anchor_at = i;
            path[write] = anchor;
            if let Some(k) = kinds.as_mut() {
                k[write] = k[i];
            }
            write += 1;
        }
    }
    keep(&mut removed, anchor_at, n - 1, write);
    path[write] = path[n - 1];
    if let Some(k) = kinds.as_mut() {
        k[write] = k[n - 1];
        k.truncate(write + 1);
    }
    write += 1;
    path.truncate(write);
    (n - write, removed)
}

/// Whether the segment `a b`, which cuts the path's turn at `q`, is exactly free. With
/// `ends_first`, [`ObstacleMap::segment_blocked_at_ends`] may prove it blocked first. A short stretch
/// of it beside `q` is tested first: an obstacle the path turns round at `q` usually crosses the
/// segment there, and a blocked stretch blocks the whole segment, so most rejections look at a few
/// cells instead of the whole length. Only then is the whole segment tested: the answer is that of
/// [`ObstacleMap::segment_is_free`] on `a b`, only cheaper when it is `false`.
fn chord_is_free(
    map: &ObstacleMap,
    clearance_m: f64,
    a: Point2<f64>,
    q: Point2<f64>,
    b: Point2<f64>,
    ends_first: bool,
) -> bool {
    if ends_first && map.segment_blocked_at_ends(a, b, clearance_m) {
        return false;
    }
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 > 0.0 {
        let len = len2.sqrt();
        let aq = q - a;
        let t = (aq.dot(&ab) / len2).clamp(0.0, 1.0);
        // Beside `q`: the stretch widens with `q`'s distance from the line, as an obstacle
        // slanting away from `q` crosses the segment farther along it.
        let off_line = aq.perp(&ab).abs() / len;
        let half = (2.0 * map.grid().resolution_m() + 1.5 * off_line + clearance_m) / len;
        if half < 0.4 {
            let (t0, t1) = ((t - half).max(0.0), (t + half).min(1.0));
            let (p0, p1) = (a + ab * t0, a + ab * t1);
            if !map.segment_is_free(p0, p1, clearance_m) {
                return false;
            }
            // The rest of the segment, on either side of the stretch just tested.
            return (t0 <= 0.0 || map.segment_is_free(a, p0, clearance_m))
                && (t1 >= 1.0 || map.segment_is_free(p1, b, clearance_m));
        }
    }
    map.segment_is_free(a, b, clearance_m)
}

/// Algorithm 1's sweep over a polyline given as runs `(from, to, steps)`: each run is a
/// collision-free segment whose `steps - 1` evenly spaced interior points may become way-points
/// too (a grid path's runs of cells: it turns where its runs meet, often in open space, and the
/// pulled path may leave a run anywhere along it). The kept way-points go to `out`.
///
/// Per run: if the anchor sees the run's end, the run is skipped; otherwise a bisection finds a
/// point `q` of the run that the anchor sees while the next point is hidden, and `q` becomes the
/// anchor (the rest of the run is input). So every segment of the result was tested free or lies
/// on an input run, the result is never longer (triangle inequality), and a run costs
/// `1 + log2(steps)` segment tests at most. Allocates nothing once `out` has room.
pub(crate) fn reduce_runs_into(
    map: &ObstacleMap,
    clearance_m: f64,
    start: Point2<f64>,
    runs: impl Iterator<Item = (Point2<f64>, Point2<f64>, usize)>,
    out: &mut Vec<Point2<f64>>,
) -> Result<(), PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    out.clear();
    out.push(start);
    let (mut anchor, mut current) = (start, start);
    for (from, to, steps) in runs {
        if to == from || steps == 0 {
            continue;
        }
        let at = |k: usize| {
            if k >= steps {
                to
            } else {
                from + (to - from) * (k as f64 / steps as f64)
            }
        };
        if current == anchor || map.segment_is_free(anchor, to, clearance_m) {
            // From the anchor itself the run is input; otherwise the anchor sees its end.
            current = to;
            continue;
        }
        // The anchor sees point 0 (`current`) and not point `steps`: bisect.
        let (mut seen, mut hidden) = (0, steps);
        while hidden - seen > 1 {
            let mid = seen + (hidden - seen) / 2;
            if map.segment_is_free(anchor, at(mid), clearance_m) {
                seen = mid;
            } else {
                hidden = mid;
            }
        }
        anchor = at(seen);
        out.push(anchor);
        current = to;
    }
    if current != anchor {
        out.push(current);
    }
    Ok(())
}

/// Moves interior way-points onto obstacle corners where that shortens the path: our addition
/// after Algorithm 1 (DESIGN.md section 4), used by the default search. A path through cell
/// centres bends a little before each obstacle corner it rounds; the shortest path grazes the
/// corner itself. For each interior way-point `q` (in order, with its current neighbours `a` and
/// `b`), each convex corner of the occupied cells at a corner of `q`'s cell gives a candidate `q'`
/// just off the corner (clearance plus 1e-3 cells, diagonally away from the one occupied cell
/// there); the shortest candidate with `|a q'| + |q' b| < |a q| + |q b|` whose segment to `a` is
/// exactly free replaces `q`. Its segment to `b` is tested only if `b` stays where it is: when
/// the next way-point moves, that segment is not part of the path. Where the deferred test fails,
/// the move is taken back (the next candidate with both segments free, else `q` itself, whose own
/// segment to its predecessor is then settled the same way). So the path never lengthens and
/// every segment of the result was tested free or is one of the input. Returns how many
/// way-points moved. Allocates nothing.
///
/// Errors: [`PlanError::InvalidParameter`] for a negative or non-finite clearance.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::reduce::{polyline_length, tighten_to_corners};
/// use nalgebra::Point2;
/// // One occupied cell at (1, 1); the path goes round it through the centre of cell (2, 2).
/// let mut cells = vec![false; 16];
/// cells[1 * 4 + 1] = true;
/// let grid = OccupancyGrid::new(4, 4, 1.0, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let mut path = vec![Point2::new(0.5, 2.5), Point2::new(2.5, 2.5), Point2::new(2.5, 0.5)];
/// let before = polyline_length(&path);
/// assert_eq!(tighten_to_corners(&map, 0.0, &mut path).unwrap(), 1);
/// assert!(polyline_length(&path) < before - 0.5);
/// assert!((path[1] - Point2::new(2.0, 2.0)).norm() < 0.01); // next to the corner (2, 2)
/// assert!(path.windows(2).all(|s| map.segment_is_free(s[0], s[1], 0.0)));
/// ```
pub fn tighten_to_corners(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut [Point2<f64>],
) -> Result<usize, PlanError> {
    check_non_negative("clearance_m", clearance_m)?;
    Ok(tighten(map, clearance_m, path, None, None).0)
}

/// [`tighten_to_corners`]; with `kinds` ([`pull_layer_path`]) corner points stay where they are
/// and a moved way-point's kind becomes [`kind::OTHER`] (and stays so if the move is taken
/// back). Returns the way-points moved and the moves tried (with those taken back).
fn tighten(
    map: &ObstacleMap,
    clearance_m: f64,
    path: &mut [Point2<f64>],
    mut kinds: Option<&mut Vec<u8>>,
    sight: Option<&Settle>,
) -> (usize, usize) {
    let n = path.len();
    if n < 3 {
        return (0, 0);
    }
    let mut state = Tighten {
        map,
        clearance_m,
        offset: corner_offset_m(clearance_m, map.grid().resolution_m()),
        sight,
        chain: [Point2::origin(); CHAIN],
        chain_len: 0,
        moved: 0,
        tried: 0,
    };
    for i in 1..n - 1 {
        if let Some(k) = kinds.as_ref().map(|k| k[i]).filter(|&k| kind::is_corner(k)) {
            state.settle(path, i, k);
            continue;
        }
        let (a, q, b) = (path[i - 1], path[i], path[i + 1]);
        // A full chain tests both segments, which settles every move before it: the originals
        // to restore fit in a fixed array.
        let both = state.chain_len == CHAIN;
        let chosen = state.candidates(a, q, b).into_iter().find(|&(c, p)| {
            c.is_finite() && state.free_from(p, a) && (!both || state.free_from(p, b))
        });
        match chosen {
            Some((_, p)) => {
                path[i] = p;
                if let Some(k) = kinds.as_mut() {
                    k[i] = kind::OTHER;
                }
                state.moved += 1;
                state.tried += 1;
                if both {
                    state.chain_len = 0;
                } else {
                    state.chain[state.chain_len] = q;
                    state.chain_len += 1;
                }
            }
            None => state.settle(path, i, kind::OTHER),
        }
    }
    state.settle(path, n - 1, kind::OTHER);
    (state.moved, state.tried)
}

/// How far a corner candidate lies from its corner along each axis, metres: the clearance plus
/// 1e-3 cells, diagonally.
pub(crate) fn corner_offset_m(clearance_m: f64, resolution_m: f64) -> f64 {
    (clearance_m + 1e-3 * resolution_m) * std::f64::consts::FRAC_1_SQRT_2
}

/// The corner candidate of grid vertex `corner` (cell units): `offset_m` along each axis away
/// from its one occupied cell (`away`: the signs, +1 or -1). What the tightening moves a
/// way-point to and what the subgoal graph's any-angle layer takes as a corner point.
#[inline]
pub(crate) fn corner_candidate(
    grid: &crate::grid::OccupancyGrid,
    corner: (i64, i64),
    away: (f64, f64),
    offset_m: f64,
) -> Point2<f64> {
    let res = grid.resolution_m();
    let at = grid.origin() + nalgebra::Vector2::new(corner.0 as f64 * res, corner.1 as f64 * res);
    at + nalgebra::Vector2::new(away.0 * offset_m, away.1 * offset_m)
}

/// How many moves in a row may wait for the test of their segment to the next way-point.
const CHAIN: usize = 16;

/// The state of one [`tighten_to_corners`] pass.
struct Tighten<'m> {
    map: &'m ObstacleMap,
    clearance_m: f64,
    /// Distance of a candidate from its corner along each axis, metres.
    offset: f64,
    /// What may settle a segment test from a layer vertex ([`pull_layer_path`]).
    sight: Option<&'m Settle<'m>>,
    /// Original positions of the last `chain_len` moved way-points (`path[i - chain_len..i]` when
    /// way-point `i` is next), each moved with its segment to the next one not yet tested.
    chain: [Point2<f64>; CHAIN],
    chain_len: usize,
    moved: usize,
    /// Moves made, counting those taken back.
    tried: usize,
}

impl Tighten<'_> {
    /// Whether the segment from the corner candidate `p` to `q` is free: settled from `p` where
    /// it is a layer corner point with a fan, else tested.
    #[inline]
    fn free_from(&self, p: Point2<f64>, q: Point2<f64>) -> bool {
        if let Some(free) = self
            .sight
            .and_then(|settle| settle(p, self.candidate_kind(p), q))
        {
            return free;
        }
        self.map.segment_is_free(p, q, self.clearance_m)
    }

    /// Whether the segment from `a` to the way-point `b` of [`kind`] `k` is free: settled from `b`
    /// where it has a fan, else tested.
    #[inline]
    fn free_to(&self, a: Point2<f64>, b: Point2<f64>, k: u8) -> bool {
        if let Some(free) = self.sight.and_then(|settle| settle(b, k, a)) {
            return free;
        }
        self.map.segment_is_free(a, b, self.clearance_m)
    }

    /// The [`kind`] of the corner candidate `p`: its away signs are those of its offset from the
    /// nearest grid vertex (less than half a cell where corner points have fans: no clearance).
    fn candidate_kind(&self, p: Point2<f64>) -> u8 {
        let (u, v) = self.map.grid().to_cell_units(p);
        kind::corner(
            if u - u.round() > 0.0 { 1 } else { -1 },
            if v - v.round() > 0.0 { 1 } else { -1 },
        )
    }

    /// The corner candidates for `q` between `a` and `b` that shorten the path, shortest first;
    /// unused slots have an infinite cost.
    fn candidates(
        &self,
        a: Point2<f64>,
        q: Point2<f64>,
        b: Point2<f64>,
    ) -> [(f64, Point2<f64>); 4] {
        let mut candidates = [(f64::INFINITY, q); 4];
        let grid = self.map.grid();
        let Some((ix, iy)) = cell_of(grid, q) else {
            return candidates;
        };
        let cost = |p: Point2<f64>| (p - a).norm() + (b - p).norm();
        // The 3 x 3 cells round `q`'s cell, read once, as bit `3 dy + dx`: each corner of the cell
        // sees four of them.
        let w = grid.width();
        let mut block = 0u32;
        if ix >= 1 && iy >= 1 && ix + 1 < w && iy + 1 < grid.height() {
            // Inside the map: three rows of three cells, read straight from the grid.
            let cells = grid.cells();
            for dy in 0..3 {
                let row = &cells[(iy - 1 + dy) * w + ix - 1..][..3];
                let bits = u32::from(row[0]) | u32::from(row[1]) << 1 | u32::from(row[2]) << 2;
                block |= bits << (3 * dy);
            }
        } else {
            // At the border: cells outside the map count as occupied.
            let (ix, iy) = (ix as i64, iy as i64);
            for dy in 0..3 {
                for dx in 0..3 {
                    if grid.is_occupied(ix - 1 + dx, iy - 1 + dy) {
                        block |= 1 << (3 * dy + dx);
                    }
                }
            }
        }
        let (ix, iy) = (ix as i64, iy as i64);
        if block == 0 {
            return candidates;
        }
        let mut current = None;
        for (k, (ox, oy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
            // Below-left, below-right, above-left, above-right of the corner, as bits 0 to 3.
            let low = block >> (3 * oy + ox);
            let around = (low & 0b11) | ((low >> 3) & 0b11) << 2;
            if around.count_ones() != 1 {
                continue;
            }
            let j = around.trailing_zeros();
            let (cx, cy) = (ix + ox as i64, iy + oy as i64);
            // Away from the occupied cell: +1 where it lies below/left of the corner.
            let (sx, sy) = (
                if j % 2 == 0 { 1.0 } else { -1.0 },
                if j < 2 { 1.0 } else { -1.0 },
            );
            let p = corner_candidate(grid, (cx, cy), (sx, sy), self.offset);
            let c = cost(p);
            if c < *current.get_or_insert_with(|| cost(q)) {
                candidates[k] = (c, p);
            }
        }
        // Unused slots are skipped by every reader, so one candidate needs no sort.
        if candidates.iter().filter(|c| c.0.is_finite()).count() > 1 {
            // Insertion sort of four (stable, as `sort_by`: equal costs keep their order).
            for k in 1..4 {
                let mut j = k;
                while j > 0 && candidates[j - 1].0.total_cmp(&candidates[j].0).is_gt() {
                    candidates.swap(j - 1, j);
                    j -= 1;
                }
            }
        }
        candidates
    }

    /// Way-point `i` (of [`kind`] `k`) stays where it is: makes sure the segment to it from
    /// `path[i - 1]` is free, taking back moves of the chain (latest first) until it is.
    fn settle(&mut self, path: &mut [Point2<f64>], mut i: usize, mut k: u8) {
        while self.chain_len > 0 {
            if self.free_to(path[i - 1], path[i], k) {
                break;
            }
            // Way-point `k` moved against the original `b = path[i]`, which is still there, and
            // the same `a`: its candidates are those it chose from. Those before its choice
            // failed their test to `a`; try the ones after it with both tests.
            let j = i - 1;
            self.chain_len -= 1;
            let (a, q, b, failed) = (path[j - 1], self.chain[self.chain_len], path[i], path[j]);
            path[j] = q;
            self.moved -= 1;
            let mut rest = self
                .candidates(a, q, b)
                .into_iter()
                .skip_while(|&(_, p)| p != failed);
            let _ = rest.next();
            if let Some((_, p)) =
                rest.find(|&(c, p)| c.is_finite() && self.free_from(p, a) && self.free_from(p, b))
            {
                path[j] = p;
                self.moved += 1;
                break;
            }
            // Back at the original `q` (a moved way-point: nothing known of it): its segment to
            // `b` is an input one; settle the one to `a`.
            (i, k) = (j, kind::OTHER);
        }
        self.chain_len = 0;
    }
}

/// The cell that contains `q`, as [`crate::grid::OccupancyGrid::cell_at`] finds it (the same
/// cell for every point), without its calls of `floor`.
#[inline]
fn cell_of(grid: &crate::grid::OccupancyGrid, q: Point2<f64>) -> Option<(usize, usize)> {
    let (u, v) = grid.to_cell_units(q);
    // For `x >= 0` the cast rounds down (and saturates), as `floor` does; the top and right
    // edges of the map still belong to the last cell.
    let index = |x: f64, n: usize| {
        if x == n as f64 {
            Some(n - 1)
        } else if x >= 0.0 {
            Some(x as u64).filter(|&i| i < n as u64).map(|i| i as usize)
        } else {
            None // below the map, or not a number
        }
    };
    Some((index(u, grid.width())?, index(v, grid.height())?))
}

/// Length of a polyline, metres.
///
/// ```
/// use formation_core::reduce::polyline_length;
/// use nalgebra::Point2;
/// let l = polyline_length(&[Point2::new(0.0, 0.0), Point2::new(3.0, 4.0), Point2::new(3.0, 5.0)]);
/// assert_eq!(l, 6.0);
/// ```
pub fn polyline_length(path: &[Point2<f64>]) -> f64 {
    path.windows(2).map(|s| (s[1] - s[0]).norm()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    /// Random walks through free cell centres on random grids, tightened: every segment of the
    /// result is exactly free and the path is never longer, whichever moves had to be taken back.
    #[test]
    fn tightening_keeps_every_segment_free() {
        let mut next = crate::test_rng::xorshift(0x9e37_79b9_7f4a_7c15);
        let mut moved_total = 0;
        for round in 0..60 {
            let (w, h) = (24, 24);
            let cells: Vec<bool> = (0..w * h).map(|_| next() % 100 < 22).collect();
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            let clearance = [0.0, 0.2, 0.35][round % 3];
            let Some(start) = (0..w * h).find(|&c| !cells[c]) else {
                continue;
            };
            let mut path = vec![grid.cell_center(start % w, start / w)];
            let (mut x, mut y) = ((start % w) as i64, (start / w) as i64);
            for _ in 0..400 {
                let (dx, dy) = ((next() % 3) as i64 - 1, (next() % 3) as i64 - 1);
                let (nx, ny) = (x + dx, y + dy);
                if (dx, dy) == (0, 0) || grid.is_occupied(nx, ny) {
                    continue;
                }
                let c = grid.cell_center(nx as usize, ny as usize);
                if map.segment_is_free(*path.last().unwrap(), c, clearance) {
                    path.push(c);
                    (x, y) = (nx, ny);
                }
            }
            let before = polyline_length(&path);
            moved_total += tighten_to_corners(&map, clearance, &mut path).unwrap();
            assert!(polyline_length(&path) <= before + 1e-9);
            for s in path.windows(2) {
                assert!(map.segment_is_free(s[0], s[1], clearance), "{round}: {s:?}");
            }
        }
        assert!(moved_total > 0);
    }

    /// `cell_of` finds the cell `cell_at` finds, inside, on the edges and corners, outside.
    #[test]
    fn cell_of_is_cell_at() {
        let grid = OccupancyGrid::new(7, 5, 0.3, p(-1.0, 2.0), &[false; 35]).unwrap();
        let mut next = crate::test_rng::xorshift(0x1234_5678);
        let mut points: Vec<Point2<f64>> = (0..2000)
            .map(|_| {
                let (x, y) = (
                    (next() % 1000) as f64 / 1000.0,
                    (next() % 1000) as f64 / 1000.0,
                );
                p(-1.2 + x * 2.5, 1.8 + y * 1.9)
            })
            .collect();
        for ix in -1..=8 {
            for iy in -1..=6 {
                points.push(p(-1.0 + ix as f64 * 0.3, 2.0 + iy as f64 * 0.3));
            }
        }
        points.extend([p(f64::NAN, 2.5), p(0.0, f64::INFINITY), p(f64::MAX, 2.5)]);
        for q in points {
            assert_eq!(cell_of(&grid, q), grid.cell_at(q), "{q:?}");
        }
    }

    /// A second pass told where the first removed way-points gives what a plain second pass
    /// gives, on random walks over random grids (with and without clearance).
    #[test]
    fn repeat_pass_equals_a_fresh_pass() {
        let mut next = crate::test_rng::xorshift(0x2545_f491_4f6c_dd1d);
        let (mut skipped_some, mut overflowed) = (false, false);
        for round in 0..80 {
            let (w, h) = (20, 20);
            // Long paths on sparse grids have more removals than a `Removed` lists.
            let (points, density) = if round % 4 == 3 { (300, 8) } else { (30, 25) };
            let cells: Vec<bool> = (0..w * h).map(|_| next() % 100 < density).collect();
            let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            let clearance = [0.0, 0.25][round % 2];
            let free: Vec<usize> = (0..w * h).filter(|&c| !cells[c]).collect();
            // Any points, not only a collision-free walk: the equality holds for every input.
            let mut path: Vec<Point2<f64>> = (0..points)
                .map(|_| {
                    let c = free[(next() % free.len() as u64) as usize];
                    grid.cell_center(c % w, c / w)
                })
                .collect();
            let (_, at) = reduce_waypoints_after(&map, clearance, &mut path, None).unwrap();
            let mut fresh = path.clone();
            let removed = reduce_waypoints(&map, clearance, &mut fresh).unwrap();
            let (again, _) = reduce_waypoints_after(&map, clearance, &mut path, at).unwrap();
            assert_eq!((again, &path), (removed, &fresh), "{round}");
            skipped_some |= at.is_some_and(|r| r.first > 2 || r.last + 2 < path.len());
            overflowed |= at.is_some_and(|r| r.count > MARKS);
        }
        assert!(skipped_some && overflowed);
    }

    /// A grid path that turns in open space is pulled off the turn; one that must round an
    /// obstacle keeps a way-point on the run, seen from the anchor; nothing gets longer and every
    /// segment is free.
    #[test]
    fn runs_are_left_anywhere_along_them() {
        // 20 x 20, a wall at x = 10 for y in 0..12.
        let mut cells = vec![false; 400];
        for y in 0..12 {
            cells[y * 20 + 10] = true;
        }
        let grid = OccupancyGrid::new(20, 20, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut out = Vec::new();
        // Open space: diagonal first, then straight; the start sees the goal's whole run.
        let (s, turn, g) = (p(0.5, 12.5), p(6.5, 18.5), p(9.5, 18.5));
        reduce_runs_into(
            &map,
            0.0,
            s,
            [(s, turn, 6), (turn, g, 3)].into_iter(),
            &mut out,
        )
        .unwrap();
        assert_eq!(out, vec![s, g]);
        // Around the wall's end: up the left side, across above it, down the right side.
        let (s, a, b, g) = (p(5.5, 2.5), p(5.5, 14.5), p(14.5, 14.5), p(14.5, 2.5));
        let runs = [(s, a, 12), (a, b, 9), (b, g, 12)];
        reduce_runs_into(&map, 0.0, s, runs.into_iter(), &mut out).unwrap();
        let before = polyline_length(&[s, a, b, g]);
        assert!(out.len() >= 3 && out[0] == s && out[out.len() - 1] == g);
        assert!(polyline_length(&out) < before - 1.0, "{out:?}");
        assert!(out.windows(2).all(|w| map.segment_is_free(w[0], w[1], 0.0)));
        // A kept way-point lies on an input run, not only at its ends.
        assert!(out[1..out.len() - 1].iter().any(|q| *q != a && *q != b));
        assert!(reduce_runs_into(&map, -1.0, s, runs.into_iter(), &mut out).is_err());
    }
}
