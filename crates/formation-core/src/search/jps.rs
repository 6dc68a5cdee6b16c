//! The default child policy, [`super::Children::Jps`]: jump point search (Harabor and Grastien
//! 2011) without corner cutting on the clearance mask of a [`SearchIndex`], with octile costs.
//!
//! Why it is correct:
//! - *Exact clearance.* With no clearance a move between 8-adjacent free cells whose two
//!   orthogonal neighbours are free is decided by the cells alone (a point crosses only those four
//!   closed squares). With clearance `> 0` every segment of the found path is tested with
//!   [`ObstacleMap::segment_is_free`] before it is accepted; a failure sends the query to the
//!   fallback. The joins from the start point to its cell centre and from the goal cell centre to
//!   the goal point are tested too.
//! - *Length.* Jump point search returns an optimal path of the 8-connected grid without corner
//!   cutting (the Moving AI rules); Algorithm 1 never lengthens a path. So with no clearance and
//!   endpoints at cell centres the planned length is at most the octile optimum.
//! - *Completeness.* If the jump search finds nothing, or an endpoint's cell is not in the mask,
//!   or a tested segment fails, the exact 8-connected lattice search (`k = 1`, ring children,
//!   every edge tested exactly) runs instead; it is complete for the cell graph. The stats say
//!   so ([`super::SearchStats::fallback`]).
//!
//! Memory: 12 bytes per cell (`g` and a stamp that also holds the direction of the parent), an
//! open list of 16-byte entries with room for a sixteenth of the cells and a stack for a 256th
//! (both grow only past that, once), and the index's 2 bits per cell.

use super::index::SearchIndex;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;

/// The 8 directions, counter-clockwise from east; the index is what a stamp stores.
const DIRS: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// An open-list entry, 16 bytes. `g` only breaks ties (deeper first). No stale check is needed
/// beyond "closed": with a consistent heuristic an improved entry always pops before the old one.
#[derive(Debug, Clone, Copy)]
struct Open {
    f: f64,
    g: f32,
    node: u32,
}

impl PartialEq for Open {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Open {
    /// `BinaryHeap` pops the greatest: smallest `f`, then largest `g`, then smallest node.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.node.cmp(&self.node))
    }
}

/// The jump search's per-cell state, sized for one map.
#[derive(Debug, Clone, Default)]
pub(crate) struct JpsState {
    g: Vec<f64>,
    /// `generation << 4 | closed << 3 | direction of the move that reached the cell`.
    stamp: Vec<u32>,
    generation: u32,
    open: BinaryHeap<Open>,
    /// Cells reached with the same `f` as the cell being expanded: that is the minimum, so they
    /// are expanded next without going through the heap (with a consistent heuristic any order
    /// among the minimal cells keeps the search optimal).
    now: Vec<u32>,
}

/// Outcome of one jump search.
pub(crate) enum JpsOutcome {
    /// Cells of the path, goal first (reversed), in `out`.
    Found,
    /// The open list emptied.
    NoPath,
    /// More than the budget of expansions.
    Budget,
}

impl JpsState {
    pub fn ensure(&mut self, cells: usize) {
        if self.g.len() != cells {
            self.g = vec![0.0; cells];
            self.stamp = vec![0; cells];
            self.generation = 0;
            self.open = BinaryHeap::with_capacity((cells / 16).max(64));
            self.now = Vec::with_capacity((cells / 256).max(64));
        }
    }

    pub fn bytes(&self) -> usize {
        self.g.capacity() * 8
            + self.stamp.capacity() * 4
            + self.open.capacity() * std::mem::size_of::<Open>()
            + self.now.capacity() * 4
    }

    fn next_generation(&mut self) {
        self.generation += 1;
        if self.generation >= 1 << 27 {
            self.stamp.fill(0);
            self.generation = 1;
        }
        self.open.clear();
        self.now.clear();
    }

    #[inline]
    fn seen(&self, n: usize) -> bool {
        self.stamp[n] >> 4 == self.generation
    }

    #[inline]
    fn closed(&self, n: usize) -> bool {
        self.seen(n) && self.stamp[n] & 8 != 0
    }

    /// Jump point search from cell `s` to cell `t` on `index`; on success the cells of the path
    /// (every jump point, goal first) are appended to `out`. `expansions` counts pops.
    pub fn run(
        &mut self,
        index: &SearchIndex,
        s: (usize, usize),
        t: (usize, usize),
        max_expansions: u64,
        expansions: &mut u64,
        out: &mut Vec<(usize, usize)>,
    ) -> JpsOutcome {
        let w = index.width;
        self.next_generation();
        let id = |x: usize, y: usize| y * w + x;
        let octile = |x: usize, y: usize| {
            let (dx, dy) = (x.abs_diff(t.0) as f64, y.abs_diff(t.1) as f64);
            dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy)
        };
        let start = id(s.0, s.1);
        self.g[start] = 0.0;
        self.stamp[start] = self.generation << 4;
        self.now.push(start as u32);
        loop {
            let n = if let Some(n) = self.now.pop() {
                n as usize
            } else if let Some(top) = self.open.pop() {
                top.node as usize
            } else {
                break;
            };
            if self.closed(n) {
                continue;
            }
            self.stamp[n] |= 8;
            *expansions += 1;
            if *expansions > max_expansions {
                return JpsOutcome::Budget;
            }
            let (x, y) = (n % w, n / w);
            if (x, y) == t {
                return if self.trace(index, start, n, out) {
                    JpsOutcome::Found
                } else {
                    JpsOutcome::NoPath
                };
            }
            let d = (self.stamp[n] & 7) as usize;
            let (dirs, count): ([usize; 8], usize) = if n == start {
                ([0, 1, 2, 3, 4, 5, 6, 7], 8)
            } else if d % 2 == 1 {
                ([d, (d + 7) % 8, (d + 1) % 8, 0, 0, 0, 0, 0], 3)
            } else {
                (
                    [
                        d,
                        (d + 1) % 8,
                        (d + 7) % 8,
                        (d + 2) % 8,
                        (d + 6) % 8,
                        0,
                        0,
                        0,
                    ],
                    5,
                )
            };
            let gn = self.g[n];
            let fn_ = gn + octile(x, y);
            for &dir in &dirs[..count] {
                let Some((jx, jy)) = jump(index, x, y, dir, t) else {
                    continue;
                };
                let steps = jx.abs_diff(x).max(jy.abs_diff(y));
                let gj = gn + step_cost(dir, steps);
                let j = id(jx, jy);
                if self.seen(j) && (self.closed(j) || gj >= self.g[j]) {
                    continue;
                }
                self.g[j] = gj;
                self.stamp[j] = self.generation << 4 | dir as u32;
                let fj = gj + octile(jx, jy);
                if fj <= fn_ {
                    self.now.push(j as u32);
                } else {
                    self.open.push(Open {
                        f: fj,
                        g: gj as f32,
                        node: j as u32,
                    });
                }
            }
        }
        JpsOutcome::NoPath
    }

    /// Walks back from `last` to `start` along the stored directions: the parent of a jump point
    /// is the closed cell behind it whose `g` plus the jump's cost is exactly its `g`.
    fn trace(
        &self,
        index: &SearchIndex,
        start: usize,
        last: usize,
        out: &mut Vec<(usize, usize)>,
    ) -> bool {
        let w = index.width as i64;
        let mut n = last;
        out.push((n % index.width, n / index.width));
        while n != start {
            let dir = (self.stamp[n] & 7) as usize;
            let (dx, dy) = DIRS[dir];
            let (x, y) = ((n as i64) % w, (n as i64) / w);
            let mut found = None;
            for m in 1.. {
                let (px, py) = (x - m * dx, y - m * dy);
                if !index.free(px, py) {
                    break;
                }
                let p = (py * w + px) as usize;
                if self.closed(p) && self.g[p] + step_cost(dir, m as usize) == self.g[n] {
                    found = Some(p);
                    break;
                }
            }
            let Some(p) = found else {
                return false;
            };
            n = p;
            out.push((n % index.width, n / index.width));
        }
        true
    }
}

#[inline]
fn step_cost(dir: usize, steps: usize) -> f64 {
    if dir % 2 == 1 {
        steps as f64 * SQRT_2
    } else {
        steps as f64
    }
}

/// The jump from `(x, y)` in direction `dir`: the next jump point, or `None`.
#[inline]
fn jump(
    index: &SearchIndex,
    x: usize,
    y: usize,
    dir: usize,
    t: (usize, usize),
) -> Option<(usize, usize)> {
    let (dx, dy) = DIRS[dir];
    match (dx, dy) {
        (_, 0) => index
            .scan_row(x, y, dx > 0, (t.1 == y).then_some(t.0))
            .map(|c| (c, y)),
        (0, _) => index
            .scan_col(x, y, dy > 0, (t.0 == x).then_some(t.1))
            .map(|c| (x, c)),
        _ => {
            let (mut cx, mut cy) = (x as i64, y as i64);
            loop {
                // No corner cutting: both orthogonal neighbours must be walkable.
                if !(index.free(cx + dx, cy)
                    && index.free(cx, cy + dy)
                    && index.free(cx + dx, cy + dy))
                {
                    return None;
                }
                cx += dx;
                cy += dy;
                let (ux, uy) = (cx as usize, cy as usize);
                if (ux, uy) == t {
                    return Some(t);
                }
                let h = index.scan_row(ux, uy, dx > 0, (t.1 == uy).then_some(t.0));
                if h.is_some()
                    || index
                        .scan_col(ux, uy, dy > 0, (t.0 == ux).then_some(t.1))
                        .is_some()
                {
                    return Some((ux, uy));
                }
            }
        }
    }
}
