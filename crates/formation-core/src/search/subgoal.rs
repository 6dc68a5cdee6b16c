//! The subgoal-graph policy, [`super::Children::Subgoal`]: simple subgoal graphs (Uras, Koenig
//! and Hernandez, ICAPS 2013) on the clearance mask of a [`SearchIndex`], octile costs.
//!
//! - *Subgoals* are the mask cells at convex corners of the mask: a diagonal neighbour out of the
//!   mask while both orthogonal cells between are in it.
//! - *Edges* join direct-h-reachable subgoal pairs: reachable by a diagonal-first octile-shortest
//!   move sequence on the mask (no corner cutting) with no other subgoal on the way, found once
//!   per map by the paper's bounded sweeps; undirected, stored compactly (CSR, `u32` ids). Their
//!   cost is the octile distance, so the graph search returns an octile-optimal cell path (the
//!   paper's theorem: a shortest grid path can always be split at subgoals into direct-h-reachable
//!   pieces).
//! - *Query*: start and goal are joined to their direct-h-reachable subgoals by the same sweep,
//!   then A* on the graph (state per subgoal, none per cell), then each edge is refined into its
//!   diagonal-first or straight-first move sequence checked on the mask. The caller tests every
//!   segment exactly when the clearance is positive and falls back to the jump search if anything
//!   fails.
//!
//! Memory: 1.5 bits per cell (subgoal bit set and its rank) plus 8 bytes per subgoal (its
//! column and row) and 4 per subgoal and per directed edge (CSR) in the graph; 24 bytes per subgoal in the query state.

use super::index::{PrepareStats, SearchIndex};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;
use std::time::Instant;

/// The subgoal graph of one [`SearchIndex`] (one map and clearance).
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::search::{SearchIndex, SubgoalGraph};
/// use nalgebra::Point2;
/// // One occupied cell in an open 8 x 8 map: its 4 diagonal neighbours are the subgoals, and
/// // each sees the two next to it around the block directly (4 undirected edges).
/// let mut cells = vec![false; 64];
/// cells[3 * 8 + 3] = true;
/// let grid = OccupancyGrid::new(8, 8, 1.0, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let (index, _) = SearchIndex::prepare(&map, 0.0).unwrap();
/// let (graph, stats) = SubgoalGraph::prepare(&index);
/// assert_eq!(graph.subgoal_count(), 4);
/// assert_eq!(graph.edge_count(), 8); // directed
/// assert!(graph.is_subgoal(2, 2) && graph.is_subgoal(4, 4) && !graph.is_subgoal(3, 2));
/// assert_eq!(stats.bytes, graph.bytes());
/// ```
#[derive(Debug, Clone)]
pub struct SubgoalGraph {
    pub(crate) map_id: u64,
    pub(crate) clearance_m: f64,
    width: usize,
    words_per_row: usize,
    /// Bit `x % 64` of word `y * words_per_row + x / 64`: cell `(x, y)` is a subgoal.
    bits: Vec<u64>,
    /// Subgoals in the words before each word: a subgoal's id is its rank in row-major order.
    rank: Vec<u32>,
    /// Column and row of each subgoal (no division on the hot path).
    xs: Vec<u32>,
    ys: Vec<u32>,
    /// Edges of subgoal `i`: `targets[offsets[i]..offsets[i + 1]]`.
    offsets: Vec<u32>,
    targets: Vec<u32>,
}

const CARDINALS: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
const DIAGONALS: [(i64, i64); 4] = [(1, 1), (-1, 1), (-1, -1), (1, -1)];

#[inline]
fn octile(a: (i64, i64), b: (i64, i64)) -> f64 {
    let (dx, dy) = ((a.0 - b.0).abs() as f64, (a.1 - b.1).abs() as f64);
    dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy)
}

/// A move from `(x, y)` by `(dx, dy)` on the mask, without corner cutting.
#[inline]
fn legal(index: &SearchIndex, x: i64, y: i64, dx: i64, dy: i64) -> bool {
    index.free(x + dx, y + dy)
        && (dx == 0 || dy == 0 || (index.free(x + dx, y) && index.free(x, y + dy)))
}

/// Free steps from `(x, y)` along `(dx, dy)` before a blocked move or a stop cell, and the stop
/// cell's id when the walk ends at one.
#[inline]
fn clearance(
    index: &SearchIndex,
    stop: &impl Fn(i64, i64) -> Option<u32>,
    (x, y): (i64, i64),
    (dx, dy): (i64, i64),
) -> (i64, Option<u32>) {
    let (mut cx, mut cy, mut k) = (x, y, 0);
    loop {
        if !legal(index, cx, cy, dx, dy) {
            return (k, None);
        }
        cx += dx;
        cy += dy;
        if let Some(id) = stop(cx, cy) {
            return (k, Some(id));
        }
        k += 1;
    }
}

/// The direct-h-reachable stop cells of `s` (the paper's sweep): `visit` gets each one's id (an
/// id may come more than once).
fn direct_h_reachable(
    index: &SearchIndex,
    stop: &impl Fn(i64, i64) -> Option<u32>,
    s: (i64, i64),
    visit: &mut impl FnMut(u32),
) {
    for c in CARDINALS {
        if let (_, Some(id)) = clearance(index, stop, s, c) {
            visit(id);
        }
    }
    for (dx, dy) in DIAGONALS {
        let sides = [(dx, 0), (0, dy)];
        let mut max = [
            clearance(index, stop, s, sides[0]).0,
            clearance(index, stop, s, sides[1]).0,
        ];
        let (diag, hit) = clearance(index, stop, s, (dx, dy));
        if let Some(id) = hit {
            visit(id);
        }
        for i in 1..=diag {
            let p = (s.0 + i * dx, s.1 + i * dy);
            for (side, m) in sides.iter().zip(max.iter_mut()) {
                let (mut j, hit) = clearance(index, stop, p, *side);
                if j <= *m {
                    if let Some(id) = hit {
                        visit(id);
                        j -= 1;
                    }
                }
                if j < *m {
                    *m = j;
                }
            }
        }
    }
}

impl SubgoalGraph {
    /// Finds the subgoals of `index`'s mask and the edges between direct-h-reachable pairs.
    pub fn prepare(index: &SearchIndex) -> (Self, PrepareStats) {
        let t0 = Instant::now();
        let (w, h) = (index.width, index.height);
        let wpr = w.div_ceil(64);
        let mut bits = vec![0u64; wpr * h];
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let mut mask_cells = 0;
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                if !index.free(x, y) {
                    continue;
                }
                mask_cells += 1;
                let corner = DIAGONALS.iter().any(|&(dx, dy)| {
                    index.free(x + dx, y) && index.free(x, y + dy) && !index.free(x + dx, y + dy)
                });
                if corner {
                    let (ux, uy) = (x as usize, y as usize);
                    bits[uy * wpr + ux / 64] |= 1 << (ux % 64);
                    xs.push(ux as u32);
                    ys.push(uy as u32);
                }
            }
        }
        let mut rank = Vec::with_capacity(bits.len());
        let mut total = 0u32;
        for b in &bits {
            rank.push(total);
            total += b.count_ones();
        }
        let mut graph = SubgoalGraph {
            map_id: index.map_id,
            clearance_m: index.clearance_m,
            width: w,
            words_per_row: wpr,
            bits,
            rank,
            xs,
            ys,
            offsets: Vec::new(),
            targets: Vec::new(),
        };
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        {
            let g = &graph;
            let stop = |x: i64, y: i64| g.id_at(x, y);
            for u in 0..g.xs.len() as u32 {
                let s = g.coords(u);
                direct_h_reachable(index, &stop, s, &mut |v| {
                    if v != u {
                        pairs.push((u, v));
                        pairs.push((v, u));
                    }
                });
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let n = graph.xs.len();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut targets = Vec::with_capacity(pairs.len());
        let mut at = 0;
        for u in 0..n as u32 {
            offsets.push(targets.len() as u32);
            while at < pairs.len() && pairs[at].0 == u {
                targets.push(pairs[at].1);
                at += 1;
            }
        }
        offsets.push(targets.len() as u32);
        drop(pairs);
        graph.offsets = offsets;
        graph.targets = targets;
        graph.prune_redundant_edges();
        graph.xs.shrink_to_fit();
        graph.ys.shrink_to_fit();
        let stats = PrepareStats {
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
            bytes: graph.bytes(),
            mask_cells,
        };
        (graph, stats)
    }

    /// Removes each edge `u v` for which some `w` has live edges `u w` and `w v` with
    /// `octile(u, w) + octile(w, v) = octile(u, v)` exactly (compared as counts of straight and
    /// diagonal steps, so no rounding). Each removal keeps every graph distance (the path through
    /// `w` is as short and its edges are still there when the edge goes), so the graph stays
    /// octile-optimal; it only has fewer edges to relax.
    fn prune_redundant_edges(&mut self) {
        let steps = |a: u32, b: u32| -> (i64, i64) {
            let (pa, pb) = (self.coords(a), self.coords(b));
            let (dx, dy) = ((pa.0 - pb.0).abs(), (pa.1 - pb.1).abs());
            (dx.max(dy) - dx.min(dy), dx.min(dy))
        };
        let mut alive = vec![true; self.targets.len()];
        let list =
            |u: u32| self.offsets[u as usize] as usize..self.offsets[u as usize + 1] as usize;
        for u in 0..self.xs.len() as u32 {
            for e in list(u) {
                let v = self.targets[e];
                if v < u || !alive[e] {
                    continue;
                }
                let direct = steps(u, v);
                let (ru, rv) = (list(u), list(v));
                let (mut i, mut j) = (ru.start, rv.start);
                let mut redundant = false;
                while i < ru.end && j < rv.end {
                    let (wu, wv) = (self.targets[i], self.targets[j]);
                    match wu.cmp(&wv) {
                        Ordering::Less => i += 1,
                        Ordering::Greater => j += 1,
                        Ordering::Equal => {
                            if alive[i] && alive[j] {
                                let (a, b) = (steps(u, wu), steps(wu, v));
                                if (a.0 + b.0, a.1 + b.1) == direct {
                                    redundant = true;
                                    break;
                                }
                            }
                            i += 1;
                            j += 1;
                        }
                    }
                }
                if redundant {
                    alive[e] = false;
                    let back = rv.start + self.targets[rv].binary_search(&u).expect("symmetric");
                    alive[back] = false;
                }
            }
        }
        let mut offsets = Vec::with_capacity(self.offsets.len());
        let mut targets = Vec::with_capacity(alive.iter().filter(|&&a| a).count());
        for u in 0..self.xs.len() as u32 {
            offsets.push(targets.len() as u32);
            for e in list(u) {
                if alive[e] {
                    targets.push(self.targets[e]);
                }
            }
        }
        offsets.push(targets.len() as u32);
        self.offsets = offsets;
        self.targets = targets;
    }

    /// Number of subgoals.
    pub fn subgoal_count(&self) -> usize {
        self.xs.len()
    }

    /// Number of directed edges (twice the undirected ones).
    pub fn edge_count(&self) -> usize {
        self.targets.len()
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.bits.capacity() * 8
            + (self.rank.capacity()
                + self.xs.capacity()
                + self.ys.capacity()
                + self.offsets.capacity()
                + self.targets.capacity())
                * 4
    }

    /// Whether cell `(ix, iy)` is a subgoal.
    pub fn is_subgoal(&self, ix: usize, iy: usize) -> bool {
        self.id_at(ix as i64, iy as i64).is_some()
    }

    /// Whether this graph was prepared from `index`.
    pub fn is_for(&self, index: &SearchIndex) -> bool {
        self.map_id == index.map_id && self.clearance_m.to_bits() == index.clearance_m.to_bits()
    }

    #[inline]
    fn id_at(&self, x: i64, y: i64) -> Option<u32> {
        if x < 0 || y < 0 || x as usize >= self.width {
            return None;
        }
        let (x, y) = (x as usize, y as usize);
        let word = y * self.words_per_row + x / 64;
        let b = *self.bits.get(word)?;
        if b >> (x % 64) & 1 == 0 {
            return None;
        }
        let below = b & ((1u64 << (x % 64)) - 1);
        Some(self.rank[word] + below.count_ones())
    }

    #[inline]
    fn coords(&self, id: u32) -> (i64, i64) {
        (self.xs[id as usize] as i64, self.ys[id as usize] as i64)
    }
}

/// An open-list entry, 16 bytes: smallest `f` first, then largest `g` (only a tie-break), then
/// smallest node. No stale check beyond "closed" is needed: with a consistent heuristic an
/// improved entry always pops before the old one.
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
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.node.cmp(&self.node))
    }
}

/// Outcome of one graph search.
pub(crate) enum SubgoalOutcome {
    /// The cells of the path, start first, in `out` (consecutive cells are joined by mask moves).
    Found,
    /// No path on the graph, or an edge could not be refined on the mask.
    NoPath,
    /// More than the budget of expansions.
    Budget,
}

/// The per-query state of the graph search, sized by the subgoal count.
#[derive(Debug, Clone, Default)]
pub(crate) struct SubgoalState {
    g: Vec<f64>,
    parent: Vec<u32>,
    /// `generation << 1 | closed`.
    stamp: Vec<u32>,
    /// `generation` when the subgoal is direct-h-reachable from the goal.
    goal_stamp: Vec<u32>,
    generation: u32,
    open: BinaryHeap<Open>,
    start_edges: Vec<u32>,
    nodes: Vec<u32>,
}

impl SubgoalState {
    pub fn ensure(&mut self, graph: &SubgoalGraph) {
        let n = graph.subgoal_count() + 2;
        if self.g.len() != n {
            self.g = vec![0.0; n];
            self.parent = vec![u32::MAX; n];
            self.stamp = vec![0; n];
            self.goal_stamp = vec![0; n];
            self.generation = 0;
            self.open = BinaryHeap::with_capacity(n.max(64));
            self.start_edges = Vec::with_capacity(256);
            self.nodes = Vec::with_capacity(256);
        }
    }

    pub fn bytes(&self) -> usize {
        self.g.capacity() * 8
            + (self.parent.capacity() + self.stamp.capacity() + self.goal_stamp.capacity()) * 4
            + self.open.capacity() * std::mem::size_of::<Open>()
            + (self.start_edges.capacity() + self.nodes.capacity()) * 4
    }

    fn next_generation(&mut self) {
        self.generation += 1;
        if self.generation >= 1 << 30 {
            self.stamp.fill(0);
            self.goal_stamp.fill(0);
            self.generation = 1;
        }
        self.open.clear();
        self.start_edges.clear();
        self.nodes.clear();
    }

    /// A* on `graph` from cell `s` to cell `t` (both in the mask); the refined cells go to `out`.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &mut self,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        s: (usize, usize),
        t: (usize, usize),
        max_expansions: u64,
        expansions: &mut u64,
        out: &mut Vec<(usize, usize)>,
    ) -> SubgoalOutcome {
        self.next_generation();
        let n = graph.subgoal_count() as u32;
        let (start, goal) = (n, n + 1);
        let (s, t) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
        let gen = self.generation;
        // Subgoals that reach the goal directly (the goal cell itself when it is a subgoal).
        {
            let stop = |x: i64, y: i64| graph.id_at(x, y);
            let goal_stamp = &mut self.goal_stamp;
            if let Some(id) = graph.id_at(t.0, t.1) {
                goal_stamp[id as usize] = gen;
            }
            direct_h_reachable(index, &stop, t, &mut |v| goal_stamp[v as usize] = gen);
        }
        {
            let stop = |x: i64, y: i64| {
                if (x, y) == t {
                    Some(goal)
                } else {
                    graph.id_at(x, y)
                }
            };
            let edges = &mut self.start_edges;
            if let Some(id) = graph.id_at(s.0, s.1) {
                edges.push(id);
            }
            direct_h_reachable(index, &stop, s, &mut |v| edges.push(v));
        }
        let at = |v: u32| -> (i64, i64) {
            match v {
                v if v == start => s,
                v if v == goal => t,
                v => graph.coords(v),
            }
        };
        self.g[start as usize] = 0.0;
        self.parent[start as usize] = u32::MAX;
        self.stamp[start as usize] = gen << 1;
        self.open.push(Open {
            f: octile(s, t),
            g: 0.0,
            node: start,
        });
        while let Some(top) = self.open.pop() {
            let u = top.node;
            let ui = u as usize;
            if self.stamp[ui] == gen << 1 | 1 {
                continue;
            }
            self.stamp[ui] = gen << 1 | 1;
            *expansions += 1;
            if *expansions > max_expansions {
                return SubgoalOutcome::Budget;
            }
            if u == goal {
                return self.refine(index, graph, start, goal, s, t, out);
            }
            let pu = at(u);
            let gu = self.g[ui];
            let relax = |this: &mut Self, v: u32| {
                let vi = v as usize;
                let pv = at(v);
                let gv = gu + octile(pu, pv);
                let seen = this.stamp[vi] >> 1 == gen;
                if seen && (this.stamp[vi] & 1 == 1 || gv >= this.g[vi]) {
                    return;
                }
                this.g[vi] = gv;
                this.parent[vi] = u;
                this.stamp[vi] = gen << 1;
                this.open.push(Open {
                    f: gv + octile(pv, t),
                    g: gv as f32,
                    node: v,
                });
            };
            if u == start {
                for i in 0..self.start_edges.len() {
                    let v = self.start_edges[i];
                    relax(self, v);
                }
                continue;
            }
            if self.goal_stamp[ui] == gen {
                relax(self, goal);
            }
            let (a, b) = (graph.offsets[ui] as usize, graph.offsets[ui + 1] as usize);
            for &v in &graph.targets[a..b] {
                relax(self, v);
            }
        }
        SubgoalOutcome::NoPath
    }

    /// The graph path into mask cells: each edge becomes its diagonal-first or straight-first
    /// octile move sequence, whichever is legal on the mask.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &mut self,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        start: u32,
        goal: u32,
        s: (i64, i64),
        t: (i64, i64),
        out: &mut Vec<(usize, usize)>,
    ) -> SubgoalOutcome {
        let mut v = goal;
        while v != u32::MAX {
            self.nodes.push(v);
            v = self.parent[v as usize];
        }
        let at = |v: u32| -> (i64, i64) {
            match v {
                v if v == start => s,
                v if v == goal => t,
                v => graph.coords(v),
            }
        };
        out.push((s.0 as usize, s.1 as usize));
        for i in (1..self.nodes.len()).rev() {
            let (a, b) = (at(self.nodes[i]), at(self.nodes[i - 1]));
            let (ddx, ddy) = (b.0 - a.0, b.1 - a.1);
            let diag = ddx.abs().min(ddy.abs());
            let (sx, sy) = (ddx.signum(), ddy.signum());
            let straight = if ddx.abs() > ddy.abs() {
                (sx, 0)
            } else {
                (0, sy)
            };
            let rest = ddx.abs().max(ddy.abs()) - diag;
            let diag_first = walk(index, a, (sx, sy), diag)
                .and_then(|m| walk(index, m, straight, rest).map(|_| m));
            let mid = match diag_first {
                Some(m) => m,
                None => {
                    let Some(m) = walk(index, a, straight, rest) else {
                        return SubgoalOutcome::NoPath;
                    };
                    if walk(index, m, (sx, sy), diag).is_none() {
                        return SubgoalOutcome::NoPath;
                    }
                    m
                }
            };
            for p in [mid, b] {
                let p = (p.0 as usize, p.1 as usize);
                if out.last() != Some(&p) {
                    out.push(p);
                }
            }
        }
        SubgoalOutcome::Found
    }
}

/// `steps` legal moves from `a` along `d` on the mask: the end cell, or `None`.
fn walk(index: &SearchIndex, a: (i64, i64), d: (i64, i64), steps: i64) -> Option<(i64, i64)> {
    let (mut x, mut y) = a;
    for _ in 0..steps {
        if !legal(index, x, y, d.0, d.1) {
            return None;
        }
        x += d.0;
        y += d.1;
    }
    Some((x, y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;
    use crate::obstacles::ObstacleMap;
    use nalgebra::Point2;

    /// Octile distances from `s` on the mask (8-connected, no corner cutting), by Dijkstra.
    fn dijkstra(index: &SearchIndex, s: (i64, i64)) -> Vec<f64> {
        let (w, h) = (index.width as i64, index.height as i64);
        let mut dist = vec![f64::INFINITY; (w * h) as usize];
        let mut done = vec![false; (w * h) as usize];
        dist[(s.1 * w + s.0) as usize] = 0.0;
        loop {
            let Some(u) = (0..dist.len())
                .filter(|&i| !done[i] && dist[i].is_finite())
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            else {
                return dist;
            };
            done[u] = true;
            let (x, y) = (u as i64 % w, u as i64 / w);
            for (dx, dy) in CARDINALS.iter().chain(DIAGONALS.iter()) {
                if legal(index, x, y, *dx, *dy) {
                    let v = ((y + dy) * w + x + dx) as usize;
                    let d = dist[u] + octile((0, 0), (*dx, *dy));
                    if d < dist[v] {
                        dist[v] = d;
                    }
                }
            }
        }
    }

    /// The graph search finds a path exactly when the mask connects the cells, and its refined
    /// cell path is made of legal straight runs of exactly the octile optimum's length.
    #[test]
    fn graph_paths_are_octile_optimal_on_random_maps() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let (w, h) = (24usize, 20usize);
        let mut checked = 0;
        for density in [10u64, 25, 40] {
            for _ in 0..3 {
                let cells: Vec<bool> = (0..w * h).map(|_| next() % 100 < density).collect();
                let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
                let map = ObstacleMap::new(&grid);
                let (index, _) = SearchIndex::prepare(&map, 0.0).unwrap();
                let (graph, _) = SubgoalGraph::prepare(&index);
                let mut state = SubgoalState::default();
                state.ensure(&graph);
                let free: Vec<(usize, usize)> = (0..w * h)
                    .filter(|&i| !cells[i])
                    .map(|i| (i % w, i / w))
                    .collect();
                for _ in 0..12 {
                    let s = free[next() as usize % free.len()];
                    let dist = dijkstra(&index, (s.0 as i64, s.1 as i64));
                    for _ in 0..12 {
                        let t = free[next() as usize % free.len()];
                        let mut out = Vec::new();
                        let mut exp = 0;
                        let outcome = state.run(&index, &graph, s, t, u64::MAX, &mut exp, &mut out);
                        let best = dist[t.1 * w + t.0];
                        match outcome {
                            SubgoalOutcome::Found => {
                                assert_eq!(out.first(), Some(&s));
                                assert_eq!(out.last(), Some(&t));
                                let mut len = 0.0;
                                for p in out.windows(2) {
                                    let (a, b) = (
                                        (p[0].0 as i64, p[0].1 as i64),
                                        (p[1].0 as i64, p[1].1 as i64),
                                    );
                                    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                                    assert!(dx == 0 || dy == 0 || dx.abs() == dy.abs());
                                    let steps = dx.abs().max(dy.abs());
                                    assert!(walk(&index, a, (dx.signum(), dy.signum()), steps)
                                        .is_some());
                                    len += octile(a, b);
                                }
                                assert!(
                                    (len - best).abs() < 1e-9,
                                    "{s:?} -> {t:?}: {len} vs optimum {best}"
                                );
                                checked += 1;
                            }
                            SubgoalOutcome::NoPath => {
                                assert!(best.is_infinite(), "{s:?} -> {t:?}: missed {best}")
                            }
                            SubgoalOutcome::Budget => panic!("no budget was set"),
                        }
                    }
                }
            }
        }
        assert!(checked > 300, "only {checked} connected pairs");
    }
}
