//! The any-angle layer of a small subgoal graph (DESIGN.md section 12): a visibility graph over
//! the subgoals' centres and the obstacle corners beside them, with its shortest paths between
//! all subgoal pairs prepared once per map and clearance, so a query joins its start and goal to
//! the graph and reads its path instead of searching.
//!
//! - *Vertices*: the subgoals' cell centres (ids `0..n`, the graph's own) and, after them, the
//!   *corner points*: for each convex corner of the occupied cells at a corner of a subgoal's
//!   cell (exactly one of the four cells round it occupied, the map's outside counting as
//!   occupied), the point just off it that `reduce::tighten_to_corners` moves a way-point to
//!   (clearance plus 1e-3 cells, diagonally away from the occupied cell), kept where a disc of the
//!   clearance there is free.
//! - *Edges*: every pair but two centres whose segment is exactly free with the clearance (the
//!   segment test), at its Euclidean length, except at a corner point the edges on a line that
//!   has the two sides of its corner on either side (into the quadrant of its occupied cell or
//!   the one diagonally away: a path bending there along it is not taut, so no shortest path
//!   needs it); and every subgoal-graph edge at its octile length, walked by its octile moves
//!   (whose segments the query tests, as it tests every graph path's, when the clearance is
//!   positive). So every subgoal-graph path is a path here, and the distances are at most the
//!   graph's. Two centres are joined by graph edges only: a layer path bends at corners, and the
//!   query's string pulling straightens its ends (the segment tests between centres would be
//!   most of the preparation).
//! - *Prepared*: Dijkstra from every subgoal gives the distances between all subgoal pairs (they
//!   replace the graph's distance table, still a consistent heuristic for its A*: every graph
//!   edge is an edge here) and, per vertex and target subgoal, the edge a shortest path takes
//!   (one byte: its place in the vertex's list, so at most 254 edges per vertex).
//!
//! Built only where it fits: at most [`MAX_VERTICES`] vertices, [`MAX_PAIRS`] pairs to test and
//! [`MAX_DEGREE`] edges per vertex, at most [`MAX_WORK`] for all the Dijkstra runs, and the
//! next-edge table and the edges within the memory budget (so the preparation stays under 2 s on
//! a 512 x 512 map).

use super::table::DistanceTable;
use super::{octile, SubgoalGraph};
use crate::obstacles::ObstacleMap;
use crate::reduce::kind;
use crate::search::index::SearchIndex;
use nalgebra::Point2;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Most vertices of a corner layer (their ids, and the move flag, fit a `u16`).
pub(super) const MAX_VERTICES: usize = 4096;

/// Most vertex pairs the visibility pass may test (`n m + m^2 / 2` for `n` subgoals and `m`
/// corner points): it is most of the preparation. A test costs about 800 instructions on a maze
/// (maze512-16-0: 590 000 pairs, the layer built in 0.1-0.3 s) and up to about 1 us where long
/// sight lines are free (scattered blocks on an open 512 x 512 map, a graph `Children::Auto`
/// finds dense and drops, but `Children::Subgoal` keeps): at this bound about 1 s there.
const MAX_PAIRS: usize = 1_000_000;

/// Most work for all the Dijkstra runs: subgoals times (directed edges + vertices times the
/// queue's depth).
const MAX_WORK: usize = 200_000_000;

/// The top bit of an edge's target: a subgoal-graph edge walked by its moves.
const BY_MOVES: u16 = 1 << 15;

/// A next-vertex entry for "not reachable".
const NONE: u8 = u8::MAX;

/// A next-vertex entry for "this is the target".
const HERE: u8 = u8::MAX - 1;

/// Most edges at a vertex: a next-vertex entry is the edge's place in its vertex's list.
const MAX_DEGREE: usize = HERE as usize;

/// The prepared layer (see the module docs).
#[derive(Debug, Clone)]
pub(super) struct Corners {
    /// Vertex points, metres: the subgoals' centres, then the corner points.
    points: Vec<Point2<f64>>,
    /// Per corner point, its grid vertex and side ([`corner_key`]), rising: how a way-point of
    /// the layer path finds its vertex. Empty until [`Corners::index_corners`] (where the
    /// vertices get sight fans).
    keys: Vec<u64>,
    /// The corner points' offset from their grid vertex per axis, cells, as the keys take it.
    key_offset_cells: f64,
    /// Per vertex, its `reduce::kind` (a corner point's with its side).
    kinds: Vec<u8>,
    /// Subgoals (the first `subgoals` vertices).
    subgoals: usize,
    /// `next[x * subgoals + b]`: the edge of `x` (its place in `x`'s list) that a shortest path
    /// from `x` to subgoal `b` takes, [`NONE`] when there is none, [`HERE`] when `x == b`.
    next: Vec<u8>,
    /// Edges of vertex `x`: `targets[offsets[x]..offsets[x + 1]]`, each the target vertex with
    /// [`BY_MOVES`] for a subgoal-graph edge.
    offsets: Vec<u32>,
    targets: Vec<u16>,
}

/// A Dijkstra queue entry, popped smallest first: the distance's bits (a non-negative `f64`'s
/// bits order as its value) above the vertex, so ties go to the smaller vertex.
fn entry(d: f64, v: u32) -> Reverse<u128> {
    Reverse(u128::from(d.to_bits()) << 32 | u128::from(v))
}

/// The key of the corner point at `p` of kind `k`: its grid vertex (`p` less the offset, to the
/// nearest integer), then its side, so keys rise as the build's sorted corners do; `None` off
/// the map.
fn corner_key(
    grid: &crate::grid::OccupancyGrid,
    offset_cells: f64,
    p: Point2<f64>,
    k: u8,
) -> Option<u64> {
    let (u, v) = grid.to_cell_units(p);
    let (sx, sy) = kind::away(k);
    let (u, v) = (u - sx * offset_cells + 0.5, v - sy * offset_cells + 0.5);
    // On the map, so truncating is flooring.
    let (w, h) = (grid.width() as f64 + 1.0, grid.height() as f64 + 1.0);
    if !(u >= 0.0 && v >= 0.0 && u < w && v < h) {
        return None;
    }
    let side = u64::from(sx > 0.0) << 1 | u64::from(sy > 0.0);
    Some((u as u64) << 34 | (v as u64) << 2 | side)
}

impl Corners {
    /// The bytes of a layer of `vertices` vertices over `subgoals` subgoals with `edges`
    /// directed edges.
    pub fn bytes_for(vertices: usize, subgoals: usize, edges: usize) -> usize {
        vertices * 17 + vertices * subgoals + (vertices + 1) * 4 + edges * 2
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.points.capacity() * 16
            + self.keys.capacity() * 8
            + self.kinds.capacity()
            + self.next.capacity()
            + self.offsets.capacity() * 4
            + self.targets.capacity() * 2
    }

    /// Builds the layer of `graph` (prepared on `index` of `map`) and writes its distances into
    /// `table` (the graph's, same quantum), or `None` (and `table` untouched) when it does not fit
    /// `room` bytes or the work bounds.
    pub fn build(
        map: &ObstacleMap,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        table: &mut DistanceTable,
        room: f64,
    ) -> Option<Corners> {
        let n = graph.subgoal_count();
        let clearance = index.clearance_m;
        let grid = map.grid();
        let res = grid.resolution_m();
        let mut points: Vec<Point2<f64>> = (0..n as u32)
            .map(|u| {
                let (x, y) = graph.coords(u);
                grid.cell_center(x as usize, y as usize)
            })
            .collect();
        // Corner points: (vertex, away signs), each vertex once.
        let mut corners: Vec<(i64, i64, i8, i8)> = Vec::new();
        for u in 0..n as u32 {
            let (x, y) = graph.coords(u);
            for (ox, oy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (vx, vy) = (x + ox, y + oy);
                let mut occupied = None;
                let mut count = 0;
                for (jx, jy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    if grid.is_occupied(vx - 1 + jx, vy - 1 + jy) {
                        count += 1;
                        occupied = Some((jx, jy));
                    }
                }
                if let (1, Some((jx, jy))) = (count, occupied) {
                    let away = (if jx == 0 { 1 } else { -1 }, if jy == 0 { 1 } else { -1 });
                    corners.push((vx, vy, away.0, away.1));
                }
            }
        }
        corners.sort_unstable();
        corners.dedup();
        points.reserve_exact(corners.len());
        // As `tighten_to_corners` places its candidates.
        let offset = crate::reduce::corner_offset_m(clearance, res);
        let mut kinds: Vec<u8> = Vec::with_capacity(n + corners.len());
        kinds.resize(n, kind::CENTRE);
        for &(vx, vy, sx, sy) in &corners {
            let away = (f64::from(sx), f64::from(sy));
            let p = crate::reduce::corner_candidate(grid, (vx, vy), away, offset);
            if map.point_is_free(p, clearance) {
                points.push(p);
                kinds.push(kind::corner(sx, sy));
            }
        }
        // Held as long as the layer: no slack beyond what was counted.
        points.shrink_to_fit();
        kinds.shrink_to_fit();
        let v_count = points.len();
        let m = v_count - n;
        if v_count > MAX_VERTICES
            || n * m + m * m / 2 > MAX_PAIRS
            || Self::bytes_for(v_count, n, 0) as f64 > room
        {
            return None;
        }
        // The edges, both directions, with a flag for the move-walked ones (ids below
        // `MAX_VERTICES`: 6 bytes an edge while building).
        let mut edges: Vec<(u16, u16, bool)> = Vec::new();
        // Not taut at corner point `i` towards `q` (`reduce::kind::slack`, which the query's
        // pull uses to tell the pairs tested here): the line through them would have the two
        // sides of its corner on either side, so no shortest path bends there along it.
        let slack = |i: usize, q: Point2<f64>| kind::slack(kinds[i], points[i], q);
        // Subgoal pairs are joined by their graph edges only: a layer path bends at corners, and
        // the query's string pulling straightens its ends.
        for i in 0..v_count {
            for j in (i + 1).max(n)..v_count {
                if slack(i, points[j]) || slack(j, points[i]) {
                    continue;
                }
                if map.segment_is_free(points[i], points[j], clearance) {
                    edges.push((i as u16, j as u16, false));
                    edges.push((j as u16, i as u16, false));
                }
            }
        }
        // The graph's edges (between centres: no visibility edge duplicates one).
        for u in 0..n as u32 {
            let (from, to) = (
                graph.offsets[u as usize] as usize,
                graph.offsets[u as usize + 1] as usize,
            );
            for &v in &graph.targets[from..to] {
                edges.push((u as u16, v as u16, true));
            }
        }
        edges.sort_unstable();
        let depth = (usize::BITS - v_count.leading_zeros()) as usize;
        if n.saturating_mul(edges.len() + v_count * depth) > MAX_WORK
            || Self::bytes_for(v_count, n, edges.len()) as f64 > room
        {
            return None;
        }
        let mut offsets = vec![0u32; v_count + 1];
        for &(u, _, _) in &edges {
            offsets[u as usize + 1] += 1;
        }
        for i in 0..v_count {
            offsets[i + 1] += offsets[i];
        }
        if (0..v_count).any(|x| (offsets[x + 1] - offsets[x]) as usize > MAX_DEGREE) {
            return None;
        }
        let targets: Vec<u16> = edges
            .iter()
            .map(|&(_, v, moves)| v | if moves { BY_MOVES } else { 0 })
            .collect();
        let lengths: Vec<f64> = edges
            .iter()
            .map(|&(u, v, moves)| {
                // In cells, as the graph's octile lengths and the table are.
                if moves {
                    octile(graph.coords(u.into()), graph.coords(v.into()))
                } else {
                    (points[usize::from(v)] - points[usize::from(u)]).norm() / res
                }
            })
            .collect();
        // Per edge `x y`, the place of `y x` in `y`'s list: what `y`'s entry towards a target
        // reached through `x` holds.
        let mut back = Vec::with_capacity(edges.len());
        for &(u, v, moves) in &edges {
            let v = usize::from(v);
            let list = &edges[offsets[v] as usize..offsets[v + 1] as usize];
            // Every edge was pushed in both directions; a lone one would leave no layer.
            let at = list.binary_search(&(v as u16, u, moves)).ok()?;
            back.push(at as u8);
        }
        drop(edges);
        let mut next = vec![NONE; v_count * n];
        let mut dist = vec![f64::INFINITY; v_count];
        let mut heap = BinaryHeap::new();
        // The layer can join subgoals of different mask components, farther apart than the
        // graph's quantum can count: no layer then (a clamped entry would be too short).
        let top = f64::from(super::landmarks::UNREACHED - 1);
        let quantize = |d: f64| {
            if !d.is_finite() {
                return Some(super::landmarks::UNREACHED);
            }
            let q = (d / table.quantum).round();
            (q <= top).then_some(q as u16)
        };
        let mut rows = Vec::with_capacity(DistanceTable::tri(n));
        for b in 0..n {
            dist.fill(f64::INFINITY);
            dist[b] = 0.0;
            next[b * n + b] = HERE;
            heap.clear();
            heap.push(entry(0.0, b as u32));
            while let Some(Reverse(key)) = heap.pop() {
                let (d, x) = (f64::from_bits((key >> 32) as u64), key as u32);
                if d > dist[x as usize] {
                    continue;
                }
                let (from, to) = (
                    offsets[x as usize] as usize,
                    offsets[x as usize + 1] as usize,
                );
                for e in from..to {
                    let y = usize::from(targets[e] & !BY_MOVES);
                    let dy = d + lengths[e];
                    if dy < dist[y] {
                        dist[y] = dy;
                        // `y` goes to `b` through `x`: by its edge back to `x`.
                        next[y * n + b] = back[e];
                        heap.push(entry(dy, y as u32));
                    }
                }
            }
            for &d in &dist[..=b] {
                rows.push(quantize(d)?);
            }
        }
        table.dist = rows;
        Some(Corners {
            points,
            keys: Vec::new(),
            key_offset_cells: 0.0,
            kinds,
            subgoals: n,
            next,
            offsets,
            targets,
        })
    }

    /// Vertex `v`'s point, metres.
    #[inline]
    pub fn point(&self, v: u32) -> Point2<f64> {
        self.points[v as usize]
    }

    /// Every vertex's point, metres, by id.
    #[inline]
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// The subgoals' centres, metres (the first vertices), by subgoal id.
    #[inline]
    pub fn subgoal_points(&self) -> &[Point2<f64>] {
        &self.points[..self.subgoals]
    }

    /// The corner points, metres: vertex `subgoals + i` is the `i`-th.
    #[inline]
    pub fn corner_points(&self) -> &[Point2<f64>] {
        &self.points[self.subgoals..]
    }

    /// Fills the corner points' keys, for [`Corners::corner_vertex`] (`offset_cells`: the corner
    /// candidates' offset per axis, cells). They come from the points as the lookup computes
    /// them; left empty should they not rise (so the lookup finds nothing).
    pub fn index_corners(&mut self, grid: &crate::grid::OccupancyGrid, offset_cells: f64) {
        self.key_offset_cells = offset_cells;
        let n = self.subgoals;
        let keys: Vec<u64> = (n..self.points.len())
            .map(|v| corner_key(grid, offset_cells, self.points[v], self.kinds[v]))
            .collect::<Option<_>>()
            .unwrap_or_default();
        if keys.windows(2).all(|k| k[0] < k[1]) {
            self.keys = keys;
        }
    }

    /// The corner point at `p` with kind `k` (as the layer path gives them), by its id: found by
    /// its grid vertex and side, which `p` and `k` give back. `None` before
    /// [`Corners::index_corners`].
    pub fn corner_vertex(
        &self,
        grid: &crate::grid::OccupancyGrid,
        p: Point2<f64>,
        k: u8,
    ) -> Option<u32> {
        let key = corner_key(grid, self.key_offset_cells, p, k)?;
        let i = self.keys.binary_search(&key).ok()?;
        (self.points[self.subgoals + i] == p).then_some((self.subgoals + i) as u32)
    }

    /// Vertex `v`'s `reduce::kind`.
    #[inline]
    pub fn kind(&self, v: u32) -> u8 {
        self.kinds[v as usize]
    }

    /// Walks a shortest path from subgoal `a` to subgoal `b`: `visit(x, y, moves)` for each
    /// edge in order (`moves`: a subgoal-graph edge walked by its moves). `false` when `b` is
    /// not reachable from `a` (nothing visited then) or `visit` stops it.
    pub fn walk(&self, a: u32, b: u32, mut visit: impl FnMut(u32, u32, bool) -> bool) -> bool {
        let n = self.subgoals;
        let b = b as usize;
        if self.next[a as usize * n + b] == NONE {
            return false;
        }
        let mut x = a as usize;
        // A shortest-path tree has no cycle: at most one step per vertex.
        for _ in 0..self.points.len() {
            let e = self.next[x * n + b];
            if e == HERE {
                return true;
            }
            let Some(&target) = self
                .targets
                .get(self.offsets[x] as usize + usize::from(e))
                .filter(|_| e != NONE)
            else {
                return false;
            };
            let y = usize::from(target & !BY_MOVES);
            if !visit(x as u32, y as u32, target & BY_MOVES != 0) {
                return false;
            }
            x = y;
        }
        false
    }
}
