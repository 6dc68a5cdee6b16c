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
//!   edge is an edge here) and, per vertex and target subgoal, the next vertex on a shortest
//!   path (`u16`, its top bit marking a move-walked edge).
//!
//! Built only where it fits: at most [`MAX_VERTICES`] vertices, at most [`MAX_WORK`] edge
//! relaxations for all the Dijkstra runs, and the next-vertex table within the memory budget.

use super::table::DistanceTable;
use super::{octile, SubgoalGraph};
use crate::obstacles::ObstacleMap;
use crate::search::index::SearchIndex;
use nalgebra::{Point2, Vector2};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Most vertices of a corner layer: the visibility pass tests up to `V^2 / 2` segments.
pub(super) const MAX_VERTICES: usize = 2048;

/// Most edge relaxations over all the Dijkstra runs (subgoals times directed edges).
const MAX_WORK: usize = 150_000_000;

/// The top bit of a next-vertex entry: the edge is a subgoal-graph edge walked by its moves.
const BY_MOVES: u16 = 1 << 15;

/// No next vertex: the target is not reachable.
const NONE: u16 = u16::MAX;

/// The prepared layer (see the module docs).
#[derive(Debug, Clone)]
pub(super) struct Corners {
    /// Vertex points, metres: the subgoals' centres, then the corner points.
    points: Vec<Point2<f64>>,
    /// Subgoals (the first `subgoals` vertices).
    subgoals: usize,
    /// `next[x * subgoals + b]`: the vertex after `x` on a shortest path from `x` to subgoal
    /// `b` (with [`BY_MOVES`]), [`NONE`] when there is none, `x`'s own id when `x == b`.
    next: Vec<u16>,
}

/// A Dijkstra queue entry: distance, vertex; smallest distance first, then smallest vertex.
#[derive(Clone, Copy, PartialEq)]
struct Entry(f64, u32);

impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl Corners {
    /// The bytes of a layer of `vertices` vertices over `subgoals` subgoals.
    pub fn bytes_for(vertices: usize, subgoals: usize) -> usize {
        vertices * 16 + vertices * subgoals * 2
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.points.capacity() * 16 + self.next.capacity() * 2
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
        // As `tighten_to_corners` places its candidates.
        let offset = (clearance + 1e-3 * res) * std::f64::consts::FRAC_1_SQRT_2;
        let mut away: Vec<(f64, f64)> = vec![(0.0, 0.0); n];
        for &(vx, vy, sx, sy) in &corners {
            let corner = grid.origin() + Vector2::new(vx as f64 * res, vy as f64 * res);
            let p = corner + Vector2::new(f64::from(sx) * offset, f64::from(sy) * offset);
            if map.point_is_free(p, clearance) {
                points.push(p);
                away.push((f64::from(sx), f64::from(sy)));
            }
        }
        let v_count = points.len();
        if v_count > MAX_VERTICES || Self::bytes_for(v_count, n) as f64 > room {
            return None;
        }
        // The edges, both directions, with a flag for the move-walked ones.
        let mut edges: Vec<(u32, u32, bool)> = Vec::new();
        // Not taut at corner point `i` towards `q`: the line through them would have the two
        // sides of its corner on either side (`q` in the quadrant of its occupied cell or the
        // one diagonally away), so no shortest path bends there along it.
        let slack = |i: usize, q: Point2<f64>| {
            i >= n && {
                let (sx, sy) = away[i];
                let r = q - points[i];
                (r.x * sx) * (r.y * sy) > 0.0
            }
        };
        // Subgoal pairs are joined by their graph edges only: a layer path bends at corners, and
        // the query's string pulling straightens its ends.
        for i in 0..v_count {
            for j in (i + 1).max(n)..v_count {
                if slack(i, points[j]) || slack(j, points[i]) {
                    continue;
                }
                if map.segment_is_free(points[i], points[j], clearance) {
                    edges.push((i as u32, j as u32, false));
                    edges.push((j as u32, i as u32, false));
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
                edges.push((u, v, true));
            }
        }
        edges.sort_unstable();
        if n.saturating_mul(edges.len()) > MAX_WORK {
            return None;
        }
        // Adjacency with the lengths: the target, `BY_MOVES` in its top bit for a graph edge.
        let mut offsets = vec![0u32; v_count + 1];
        for &(u, _, _) in &edges {
            offsets[u as usize + 1] += 1;
        }
        for i in 0..v_count {
            offsets[i + 1] += offsets[i];
        }
        let adjacency: Vec<(u32, f64)> = edges
            .iter()
            .map(|&(u, v, moves)| {
                if moves {
                    (
                        v | u32::from(BY_MOVES),
                        octile(graph.coords(u), graph.coords(v)),
                    )
                } else {
                    (v, (points[v as usize] - points[u as usize]).norm())
                }
            })
            .collect();
        drop(edges);
        let mut next = vec![NONE; v_count * n];
        let mut dist = vec![f64::INFINITY; v_count];
        let mut heap = BinaryHeap::new();
        let quantize = |d: f64| {
            if d.is_finite() {
                ((d / table.quantum).round() as u16).min(super::landmarks::UNREACHED - 1)
            } else {
                super::landmarks::UNREACHED
            }
        };
        let mut rows = Vec::with_capacity(DistanceTable::tri(n));
        for b in 0..n {
            dist.fill(f64::INFINITY);
            dist[b] = 0.0;
            next[b * n + b] = b as u16;
            heap.clear();
            heap.push(Entry(0.0, b as u32));
            while let Some(Entry(d, x)) = heap.pop() {
                if d > dist[x as usize] {
                    continue;
                }
                let (from, to) = (
                    offsets[x as usize] as usize,
                    offsets[x as usize + 1] as usize,
                );
                for &(e, length) in &adjacency[from..to] {
                    let y = (e & !u32::from(BY_MOVES)) as usize;
                    let dy = d + length;
                    if dy < dist[y] {
                        dist[y] = dy;
                        // `y` goes to `b` through `x` (by the edge's moves if it is a graph edge).
                        next[y * n + b] = x as u16 | (e as u16 & BY_MOVES);
                        heap.push(Entry(dy, y as u32));
                    }
                }
            }
            rows.extend(dist[..=b].iter().map(|&d| quantize(d)));
        }
        table.dist = rows;
        Some(Corners {
            points,
            subgoals: n,
            next,
        })
    }

    /// Vertex `v`'s point, metres.
    #[inline]
    pub fn point(&self, v: u32) -> Point2<f64> {
        self.points[v as usize]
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
            if x == b {
                return true;
            }
            let e = self.next[x * n + b];
            let y = usize::from(e & !BY_MOVES);
            if !visit(x as u32, y as u32, e & BY_MOVES != 0) {
                return false;
            }
            x = y;
        }
        x == b
    }
}
