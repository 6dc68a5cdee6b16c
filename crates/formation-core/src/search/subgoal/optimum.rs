//! A lower bound on the octile optimum between two cells, for maps searched with no clearance
//! (DESIGN.md section 12): the shortest path in the octile norm through the plane with the
//! occupied squares' interiors taken out, over the convex corners of the occupied cells,
//! prepared once per map between all corner pairs.
//!
//! - *Why it bounds*: a grid path (no corner cutting) never passes a diagonal pinch (a grid
//!   point with two diagonally opposite occupied cells), so it is a path in the plane without
//!   the occupied interiors and without the pinch points, and its length is its octile-norm
//!   length. A shortest path there can be taken taut, bending only at convex corners (exactly
//!   one of the four cells round the grid point occupied; none lies on the map's border, where
//!   two are outside): in its homotopy class the Euclidean-taut path is shortest in every norm,
//!   as every path of the class crosses the extension of each of its segments past the corner
//!   it bends at (the triangle inequality then gives the rest). So no grid path between two
//!   cell centres is shorter than the shortest path over the corners whose segments cross no
//!   occupied interior ([`ObstacleMap::segment_misses_interiors`]; a segment through a pinch
//!   passes it, which only lowers the bound).
//! - *What for*: a route seen straight from both ends (`SubgoalState::seen_route`) is taken
//!   without the sweeps only when it is certainly no longer than the octile optimum. The octile
//!   distance between the cells is a lower bound too, but near a diagonal it is the straight
//!   line's length, below every route round an obstacle; this one is at most `2 - sqrt 2` per
//!   bend below the optimum on the maps measured.
//! - *Prepared* where the graph has the any-angle layer, no clearance and at most
//!   [`MAX_BOUND_CORNERS`] corners (the corners are the subgoals' occupied diagonals): every
//!   corner pair tested, Dijkstra from every corner on the dense graph, distances stored as
//!   `u16` multiples of a quantum rounded down (a lower bound stays one). The corners' sight
//!   fans for the interior test (`sight` module) settle most of a certificate's segment tests.

use super::landmarks::UNREACHED;
use super::sight::{SightFans, Touch};
use super::table::{quantum_for, DistanceTable};
use super::SubgoalGraph;
use crate::obstacles::ObstacleMap;
use crate::search::index::SearchIndex;
use std::f64::consts::SQRT_2;

/// Most corners the bound is prepared for: the pairs tested grow with the square.
pub(super) const MAX_BOUND_CORNERS: usize = 512;

/// The bound is prepared only on maps with at most one subgoal per this many cells.
pub(super) const MIN_CELLS_PER_SUBGOAL: usize = 2048;

/// Most corners a query weighs (those that can lie on a path shorter than the route to
/// certify); with more, it certifies nothing.
const MAX_CANDIDATES: usize = 64;

/// The prepared bound (see the module docs).
#[derive(Debug, Clone)]
pub(super) struct OptimumBound {
    /// The corners, cell units (grid points).
    points: Vec<(f64, f64)>,
    /// Octile-norm distances between corners through the plane, in quanta rounded down (so
    /// no margin: every stored distance is at most the true one).
    table: DistanceTable,
    /// The corners' sight fans for the interior test, which settle most of a certificate's
    /// segment tests (`sight` module), where they fit.
    fans: Option<SightFans>,
}

/// The octile norm of the vector from `a` to `b`.
#[inline]
fn norm(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = ((a.0 - b.0).abs(), (a.1 - b.1).abs());
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    hi + (SQRT_2 - 1.0) * lo
}

impl OptimumBound {
    /// The bound of `graph`'s map (`index` prepared with no clearance), `None` when it has more
    /// than [`MAX_BOUND_CORNERS`] corners or would take more than `room` bytes.
    pub fn build(
        map: &ObstacleMap,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        room: f64,
    ) -> Option<Self> {
        if index.clearance_m() != 0.0 || !index.is_for(map) {
            return None;
        }
        // A convex corner's one free diagonal cell, with both cells beside it free, is a
        // subgoal: so the corners are the subgoals' occupied diagonals, each met once.
        let mut points = Vec::new();
        for id in 0..graph.subgoal_count() as u32 {
            let (x, y) = graph.coords(id);
            for (dx, dy) in [(1, 1), (-1, 1), (1, -1), (-1, -1)] {
                if !index.free(x + dx, y + dy) && index.free(x + dx, y) && index.free(x, y + dy) {
                    if points.len() == MAX_BOUND_CORNERS {
                        return None;
                    }
                    points.push((
                        (x + i64::from(dx > 0)) as f64,
                        (y + i64::from(dy > 0)) as f64,
                    ));
                }
            }
        }
        let n = points.len();
        let bytes = DistanceTable::bytes_for(n) + n * 16;
        if n == 0 || bytes as f64 > room {
            return None;
        }
        // The dense graph's edges (a bit per pair: the segment crosses no interior), then
        // Dijkstra from every corner on it. (At most 512 corners: 32 KB of bits and 2 MB of
        // distances while it is built, n^3 steps, about 0.4 s at 484 corners.)
        let mut sees = vec![0u64; (n * n).div_ceil(64)];
        for a in 0..n {
            for b in 0..a {
                if map.segment_misses_interiors(points[a], points[b]) {
                    for e in [a * n + b, b * n + a] {
                        sees[e / 64] |= 1 << (e % 64);
                    }
                }
            }
        }
        let edge = |a: usize, b: usize| {
            let e = a * n + b;
            (sees[e / 64] >> (e % 64) & 1 == 1).then(|| norm(points[a], points[b]))
        };
        let mut all = vec![f64::INFINITY; n * n];
        let mut done = vec![false; n];
        for source in 0..n {
            let row = &mut all[source * n..][..n];
            row[source] = 0.0;
            done.fill(false);
            for _ in 0..n {
                let Some(u) = (0..n)
                    .filter(|&v| !done[v] && row[v].is_finite())
                    .min_by(|&x, &y| row[x].total_cmp(&row[y]))
                else {
                    break;
                };
                done[u] = true;
                for v in 0..n {
                    if let Some(d) = edge(u, v) {
                        if row[u] + d < row[v] {
                            row[v] = row[u] + d;
                        }
                    }
                }
            }
        }
        let largest = all
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        let quantum = quantum_for(largest);
        let mut dist = Vec::with_capacity(DistanceTable::tri(n));
        for a in 0..n {
            dist.extend(all[a * n..][..=a].iter().map(|&d| {
                if d.is_finite() {
                    // Rounded down, and a little more for the division's rounding.
                    ((d / quantum * (1.0 - 1e-12)).floor() as u16).min(UNREACHED - 1)
                } else {
                    UNREACHED
                }
            }));
        }
        let table = DistanceTable {
            dist,
            quantum,
            margin: 0.0,
        };
        let room = room - (table.bytes() + points.capacity() * 16) as f64;
        let fans = SightFans::build(map.grid(), points.clone(), Touch::Allowed, room);
        Some(OptimumBound {
            points,
            table,
            fans,
        })
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.points.capacity() * 16
            + self.table.bytes()
            + self.fans.as_ref().map_or(0, SightFans::bytes)
    }

    /// Whether the segment from `p` (cell units) to corner `i` crosses no occupied interior: the
    /// corner's fan's answer where it settles it, else the interior test's.
    #[inline]
    fn sees(&self, map: &ObstacleMap, p: (f64, f64), i: u16) -> bool {
        match self.fans.as_ref().and_then(|f| f.settles(i.into(), p)) {
            Some(seen) => seen,
            None => map.segment_misses_interiors(p, self.points[usize::from(i)]),
        }
    }

    /// The stored distance between corners `a` and `b` (at most the true one), infinite when
    /// they are not connected.
    #[inline]
    fn distance(&self, a: u16, b: u16) -> f64 {
        self.table
            .length(a.into(), b.into())
            .unwrap_or(f64::INFINITY)
    }

    /// Whether no grid path from the cell centre `s` to the cell centre `t` (cell units) is
    /// shorter than `need` cells: whether every path through the plane without the occupied
    /// interiors is at least that long, in the octile norm. `false` proves nothing (a path
    /// that might be shorter, or more than [`MAX_CANDIDATES`] corners to weigh). At most two
    /// segment tests per corner whose straight bound `|s c| + |c t|` (octile norm) is below
    /// `need`, and only for those through which a path below `need` could pass.
    pub fn certifies(&self, map: &ObstacleMap, s: (f64, f64), t: (f64, f64), need: f64) -> bool {
        // Sums below `need` by less than the arithmetic's rounding count as below it.
        let need = need + 1e-9;
        if norm(s, t) >= need {
            return true;
        }
        // The corners a path below `need` can pass: with their octile distances from both ends.
        let mut ids = [0u16; MAX_CANDIDATES];
        let mut from_s = [0.0; MAX_CANDIDATES];
        let mut to_t = [0.0; MAX_CANDIDATES];
        let mut k = 0;
        for (i, &p) in self.points.iter().enumerate() {
            let (a, b) = (norm(s, p), norm(p, t));
            if a + b < need {
                if k == MAX_CANDIDATES {
                    return false;
                }
                (ids[k], from_s[k], to_t[k]) = (i as u16, a, b);
                k += 1;
            }
        }
        // First corners: those through which a path below `need` could pass (to any candidate
        // last corner) are tested from `s`; the others, and the blocked ones, drop out.
        let mut first = [false; MAX_CANDIDATES];
        for i in 0..k {
            let best = (0..k)
                .map(|j| self.distance(ids[i], ids[j]) + to_t[j])
                .fold(f64::INFINITY, f64::min);
            first[i] = from_s[i] + best < need && self.sees(map, s, ids[i]);
        }
        // Last corners, against the first ones left: one seen from `t` that closes a path below
        // `need` ends the proof.
        let closed = (0..k).any(|j| {
            let best = (0..k)
                .filter(|&i| first[i])
                .map(|i| from_s[i] + self.distance(ids[i], ids[j]))
                .fold(f64::INFINITY, f64::min);
            best + to_t[j] < need && self.sees(map, t, ids[j])
        });
        // Last the straight path, the longest test (the caller's own test found it blocked,
        // so it seldom passes this one).
        !closed && !map.segment_misses_interiors(s, t)
    }
}
