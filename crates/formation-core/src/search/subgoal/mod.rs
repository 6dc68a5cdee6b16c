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
//!   then the path is read (next item) or found by A* on the graph (state per subgoal, none per
//!   cell), then each edge is refined into its
//!   diagonal-first or straight-first move sequence, the one legal on the mask (one bit per
//!   directed edge, found at prepare time; only the edge into the goal is walked). The caller tests every
//!   segment exactly when the clearance is positive and falls back to the jump search if anything
//!   fails.
//!
//! - *Read, not searched*, where the graph has the distance table: the start's and the goal's
//!   direct-h-reachable subgoals are paired by the table (the shortest start - `a` - `b` - goal),
//!   and the path is read: down the table from `a` to `b` (each step to the neighbour on a
//!   shortest path), or, where the any-angle layer fits (`corners` module), the layer's prepared
//!   shortest path over corner points, pulled with the chords it proves blocked skipped
//!   (`reduce::pull_layer_path`). The sweeps are bounded by the best route found so far (a cell
//!   through which no route can beat it is left out, with all the sweep reaches past it). With
//!   the layer on a small graph, routes seen straight from the start and the goal come first,
//!   each taken when it is certainly no longer than the octile optimum: round one corner point
//!   (`query::round_route`, where corners are dense), then through subgoals
//!   (`SubgoalState::seen_route`; on sparse maps the layer vertices' sight fans settle most of
//!   their segment tests, and of the pull's, with one lookup each, `sight` module). A* runs
//!   only when all that gives nothing.
//! - *Heuristic*: on a graph small enough that the distances between all subgoal pairs fit the
//!   memory budget (`table` module), the goal's distance through its direct-h-reachable
//!   subgoals (exact up to rounding; with the any-angle layer, the layer's distances, a lower
//!   bound); else the octile distance, raised by landmark bounds
//!   (`landmarks` module) as far as memory allows.
//!
//! Memory: 3.5 bits per cell (subgoal bit set and its rank, stop bits by rows and by columns)
//! plus 4 bytes per subgoal (its column and row, packed), 4 per subgoal and per directed edge (CSR),
//! 1 bit per directed edge (refinement) and
//! 2 per subgoal and landmark in the graph, or 1 per subgoal pair (a triangle) for the distance table; 20 bytes
//! per subgoal in the query state; the layer, 21 per vertex, 1 per vertex and subgoal and 2 per
//! directed edge; the sight fans, 4 per wedge and vertex (and 8 per corner point for its key). The table, else landmarks, are
//! added only while the whole (index, graph, query state) stays within 15 bytes per cell, and at
//! most 2 landmarks on a small graph (`SMALL_GRAPH_SUBGOALS`).

mod corners;
mod landmarks;
mod optimum;
mod query;
mod sight;
mod sweep;
mod table;

use super::index::{PrepareStats, SearchIndex};
use crate::obstacles::ObstacleMap;
use corners::Corners;
use landmarks::Landmarks;
use optimum::OptimumBound;
pub(crate) use query::{
    round_route, CornerRoute, SubgoalOutcome, SubgoalState, CERTIFIED_CANDIDATES,
    CERTIFIED_GIVE_UP_AFTER, SEEN_CANDIDATES, SEEN_GIVE_UP_AFTER,
};
use sight::SightFans;
use std::cmp::Ordering;
use std::f64::consts::SQRT_2;
use std::time::Instant;
use sweep::{StopBits, Stops, DIAGONALS};
use table::{DistanceTable, MAX_TABLE_SUBGOALS};

/// Bytes per cell the policy's state may take in all (index, graph, query state), and the part
/// of it the landmarks may fill: they are added only while the total stays within it.
const BYTES_PER_CELL_BUDGET: f64 = 15.0;

/// Graphs with at most this many subgoals keep at most 2 landmarks. Their queries expand a few
/// dozen subgoals whatever the heuristic, so each landmark's cost in every relaxation (a load
/// and two bounds) outweighs the expansions it saves: on den312d (179 subgoals) 2 landmarks take
/// 9 % fewer instructions than 8 and 0 take 9 % more; on brc202d (2046) and the random 40 % maps
/// (67 000) 8 expand clearly fewer than 2. The mean tightening of the octile bound over sampled
/// pairs at prepare time did not predict this (it chose too few on the large maps), the subgoal
/// count does.
const SMALL_GRAPH_SUBGOALS: usize = 1024;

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
    /// One record of `stride` words per subgoal, so a relaxation loads one place: its column
    /// and row packed as `y << x_bits | x` (no division on the hot path; `x_bits + y_bits <= 28`
    /// as a map has at most 2^26 cells), then its distances from the landmarks, two `u16` per
    /// word (`landmarks` module).
    xy: Vec<u32>,
    /// Words per record: 1 + half the landmark count, rounded up.
    stride: usize,
    x_bits: u32,
    /// Edges of subgoal `i`: `targets[offsets[i]..offsets[i + 1]]`.
    offsets: Vec<u32>,
    targets: Vec<u32>,
    /// Bit `e % 64` of word `e / 64`: the diagonal-first move sequence of directed edge `e`
    /// (`targets[e]`) is legal on the mask, else the straight-first one is (every edge comes
    /// from a sweep of one of its ends). Read by the query's refinement, so it walks no edge.
    diag_first: Vec<u64>,
    /// Mask boundaries and subgoals by rows and by columns, for the sweeps.
    stops: StopBits,
    /// Distances from a few landmarks, for the query's heuristic.
    landmarks: Landmarks,
    /// On a small graph, instead of the landmarks: the distances between all subgoal pairs.
    table: Option<DistanceTable>,
    /// With the table, where it fits: the any-angle layer (`corners` module), whose distances
    /// the table then holds.
    corners: Option<Corners>,
    /// With the layer, on a small graph searched with no clearance: the lower bound on the
    /// octile optimum that certifies routes seen from both ends (`optimum` module).
    optimum: Option<OptimumBound>,
    /// With the layer, on a sparse graph small enough for routes seen from both ends: the sight
    /// fans of the subgoals (and, with no clearance, of the corner points), which settle most of
    /// those routes' segment tests and the pull's from the start and the goal (`sight` module).
    sight: Option<SightFans>,
    /// Whether [`SubgoalGraph::add_corners`] ran (the layer is tried once).
    corners_tried: bool,
}

/// The heuristic bounds a graph is built with (the tests choose; [`SubgoalGraph::prepare`]
/// takes [`Bounds::Auto`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) enum Bounds {
    /// The distance table where it fits the budget, else as many landmarks as fit.
    Auto,
    /// This many landmarks (capped at 8).
    Landmarks(usize),
    /// The distance table whatever its size.
    Table,
}

#[inline]
pub(crate) fn octile(a: (i64, i64), b: (i64, i64)) -> f64 {
    let (dx, dy) = ((a.0 - b.0).abs() as f64, (a.1 - b.1).abs() as f64);
    dx.max(dy) + (SQRT_2 - 1.0) * dx.min(dy)
}

impl SubgoalGraph {
    /// Finds the subgoals of `index`'s mask and the edges between direct-h-reachable pairs.
    pub fn prepare(index: &SearchIndex) -> (Self, PrepareStats) {
        Self::build(index, Bounds::Auto)
    }

    /// Adds the any-angle layer (the `corners` module; `map` is the one `index` was prepared
    /// for) where the graph has its distance table and the layer fits the memory budget and the
    /// work bounds: what the workspace does once it keeps the graph. Its cost (bytes: the
    /// layer's), or `None` when it was tried before (built or not: it is tried once per graph).
    pub(crate) fn add_corners(
        &mut self,
        map: &ObstacleMap,
        index: &SearchIndex,
    ) -> Option<PrepareStats> {
        if self.corners_tried || !index.is_for(map) {
            return None;
        }
        self.corners_tried = true;
        let t0 = Instant::now();
        let before = self.bytes();
        // Less what the workspace reserves for a path (way-points, kinds and cells, as
        // `SearchWorkspace::prepare` does), so the whole search state stays within the budget.
        let path_room = (index.width * index.height / 64).clamp(16, 1024) * (16 + 1 + 16);
        let room = self.room(index) - path_room as f64;
        if let Some(mut table) = self.table.take() {
            self.corners = Corners::build(map, index, self, &mut table, room);
            self.table = Some(table);
        }
        let sparse =
            index.width * index.height >= optimum::MIN_CELLS_PER_SUBGOAL * self.subgoal_count();
        // Where routes seen from both ends are most of a query: the bound that certifies them
        // and the fans that settle their segment tests (on a maze of wide corridors the fans
        // saved a few percent of the instructions, for 2.3 bytes a cell and 45 ms).
        if self.subgoal_count() <= query::MAX_SEEN_SUBGOALS && sparse && self.corners.is_some() {
            let room = self.room(index) - path_room as f64;
            self.optimum = OptimumBound::build(map, index, self, room);
            let grid = map.grid();
            let res = grid.resolution_m();
            let clearance_cells = index.clearance_m / res;
            // The corner points get fans too where no clearance keeps them off their corners'
            // boxes, and their keys, by which the pull finds them.
            if let (0.0, Some(corners)) = (clearance_cells, self.corners.as_mut()) {
                corners.index_corners(grid, crate::reduce::corner_offset_m(0.0, res) / res);
            }
            let room = self.room(index) - path_room as f64;
            let layer = self.corners.as_ref().map_or(&[][..], |c| {
                if clearance_cells == 0.0 {
                    c.points()
                } else {
                    c.subgoal_points()
                }
            });
            let apex = layer.iter().map(|&p| grid.to_cell_units(p)).collect();
            let touch = sight::Touch::Blocks { clearance_cells };
            self.sight = SightFans::build(grid, apex, touch, room);
        }
        Some(PrepareStats {
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
            bytes: self.bytes().saturating_sub(before),
            mask_cells: index.mask_cells(),
        })
    }

    /// The distance table's rounding margin (0 without a table).
    pub(crate) fn table_margin(&self) -> f64 {
        self.table.as_ref().map_or(0.0, |t| t.margin)
    }

    /// Whether the graph has the lower bound on the octile optimum that certifies routes seen
    /// from both ends (the `optimum` module): on sparse maps searched with no clearance, with
    /// the any-angle layer.
    ///
    /// ```
    /// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
    /// use formation_core::search::{search, SearchOptions, SearchWorkspace};
    /// use nalgebra::Point2;
    /// // One block in an open 128 x 128 map: 4 subgoals, far sparser than one per 2048 cells.
    /// let mut cells = vec![false; 128 * 128];
    /// for y in 50..70 {
    ///     cells[y * 128 + 50..y * 128 + 70].fill(true);
    /// }
    /// let grid = OccupancyGrid::new(128, 128, 1.0, Point2::origin(), &cells).unwrap();
    /// let map = ObstacleMap::new(&grid);
    /// let mut ws = SearchWorkspace::new(128, 128).unwrap();
    /// let (s, g) = (Point2::new(2.5, 2.5), Point2::new(125.5, 125.5));
    /// search(&mut ws, &map, s, g, &SearchOptions::default()).unwrap();
    /// let graph = ws.subgoal_graph().unwrap();
    /// assert!(graph.has_corner_layer() && graph.has_optimum_bound());
    /// ```
    pub fn has_optimum_bound(&self) -> bool {
        self.optimum.is_some()
    }

    /// Whether the graph has its layer vertices' sight fans, which settle most segment tests of
    /// routes seen from both ends, and of their pull, with one lookup each (the `sight` module):
    /// on sparse maps with the any-angle layer, with or without clearance.
    ///
    /// ```
    /// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
    /// use formation_core::search::{search, SearchOptions, SearchWorkspace};
    /// use nalgebra::Point2;
    /// // One block in an open 128 x 128 map, searched with clearance.
    /// let mut cells = vec![false; 128 * 128];
    /// for y in 50..70 {
    ///     cells[y * 128 + 50..y * 128 + 70].fill(true);
    /// }
    /// let grid = OccupancyGrid::new(128, 128, 1.0, Point2::origin(), &cells).unwrap();
    /// let map = ObstacleMap::new(&grid);
    /// let mut ws = SearchWorkspace::new(128, 128).unwrap();
    /// let (s, g) = (Point2::new(2.5, 2.5), Point2::new(125.5, 125.5));
    /// let options = SearchOptions { clearance_m: 0.6, ..SearchOptions::default() };
    /// search(&mut ws, &map, s, g, &options).unwrap();
    /// assert!(ws.subgoal_graph().unwrap().has_sight_fans());
    /// ```
    pub fn has_sight_fans(&self) -> bool {
        self.sight.is_some()
    }

    /// Whether the segment between layer vertex `v` (a subgoal's centre or a corner point) and
    /// the point `p` (metres) is free with the graph's clearance, as the segment test would
    /// answer it, when the vertex's sight fan settles it (`sight` module); `None` when it does
    /// not, or the vertex has no fan.
    #[inline]
    pub(crate) fn sight_settles(
        &self,
        grid: &crate::grid::OccupancyGrid,
        v: u32,
        p: nalgebra::Point2<f64>,
    ) -> Option<bool> {
        self.sight.as_ref()?.settles(v, grid.to_cell_units(p))
    }

    /// [`SubgoalGraph::sight_settles`] from the way-point `p` of `reduce::kind` `k` of a path
    /// read from the layer (a subgoal's centre or a corner point, whose fan is looked up), to
    /// `q`; `None` for any other way-point.
    pub(crate) fn sight_settles_at(
        &self,
        grid: &crate::grid::OccupancyGrid,
        p: nalgebra::Point2<f64>,
        k: u8,
        q: nalgebra::Point2<f64>,
    ) -> Option<bool> {
        use crate::reduce::kind;
        let sight = self.sight.as_ref()?;
        let v = if k == kind::CENTRE {
            let (x, y) = grid.cell_at(p)?;
            let v = self.id_at(x as i64, y as i64)?;
            // (Should the kinds fall out of step with the points, nothing is settled.)
            (self.corners.as_ref()?.point(v) == p).then_some(v)?
        } else if kind::is_corner(k) {
            self.corners.as_ref()?.corner_vertex(grid, p, k)?
        } else {
            return None;
        };
        sight.settles(v, grid.to_cell_units(q))
    }

    /// Whether no mask path from the centre of cell `s` to that of cell `t` is shorter than
    /// `need` cells, by the lower bound of the `optimum` module; `false` without it, or when it
    /// proves nothing.
    pub(crate) fn certifies(
        &self,
        map: &ObstacleMap,
        s: (usize, usize),
        t: (usize, usize),
        need: f64,
    ) -> bool {
        let centre = |c: (usize, usize)| (c.0 as f64 + 0.5, c.1 as f64 + 0.5);
        self.optimum
            .as_ref()
            .is_some_and(|b| b.certifies(map, centre(s), centre(t), need))
    }

    /// Whether the graph has the any-angle layer (the `corners` module).
    pub fn has_corner_layer(&self) -> bool {
        self.corners.is_some()
    }

    /// Appends the way-points of `route` from cell `s` to cell `t` to `path` (which ends at the
    /// start point) and their kinds (`reduce::kind`) to `kinds`: the centres of `s`, of the
    /// moves' turning cells and ends, and the layer path's vertices, repeats dropped. Segments of
    /// moves are tested by `test` when the clearance is positive (with none, mask moves are
    /// exact); the layer's edges were tested when it was built, and `s`'s centre is joined to the
    /// start by the caller. A [`CornerRoute::Seen`] route has no moves at its ends: its centres
    /// are joined to the start and the goal point by segments its search tested. `false` when a
    /// test fails or the graph has no layer.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn corner_points(
        &self,
        index: &SearchIndex,
        grid: &crate::grid::OccupancyGrid,
        route: CornerRoute,
        s: (usize, usize),
        t: (usize, usize),
        path: &mut Vec<nalgebra::Point2<f64>>,
        kinds: &mut Vec<u8>,
        mut test: impl FnMut(nalgebra::Point2<f64>, nalgebra::Point2<f64>) -> bool,
    ) -> bool {
        use crate::reduce::kind::{CENTRE, OTHER};
        let Some(corners) = self.corners.as_ref() else {
            return false;
        };
        let (s, t) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
        let centre = |c: (i64, i64)| grid.cell_center(c.0 as usize, c.1 as usize);
        let checked = index.clearance_m > 0.0;
        // A point of kind `k` after the last one (dropped if it repeats it, `moved`: reached by
        // a move, tested with clearance).
        let mut push =
            |path: &mut Vec<nalgebra::Point2<f64>>, kinds: &mut Vec<u8>, q, moved: bool, k| {
                let last = *path.last().expect("the start is there");
                if last != q {
                    if moved && checked && !test(last, q) {
                        return false;
                    }
                    path.push(q);
                    kinds.push(k);
                }
                true
            };
        // The turning cell's and the end's centres of the octile moves from `a` to `b`.
        let moves = |a: (i64, i64), b: (i64, i64), diagonal: bool| {
            (centre(query::split(a, b, diagonal)), centre(b))
        };
        kinds.clear();
        kinds.resize(path.len(), OTHER);
        let (a, b) = match route {
            // Both segments were tested by the route's search.
            CornerRoute::Round(v) => {
                return push(path, kinds, corners.point(v), false, corners.kind(v));
            }
            // The segment from the start was tested by the route's search.
            CornerRoute::Seen(a, b) => {
                push(path, kinds, centre(self.coords(a)), false, CENTRE);
                (a, b)
            }
            CornerRoute::Direct | CornerRoute::Through(..) => {
                let s_centre = centre(s);
                if path.last() != Some(&s_centre) {
                    path.push(s_centre);
                    kinds.push(OTHER);
                }
                let CornerRoute::Through(a, b) = route else {
                    let (mid, end) = moves(s, t, true);
                    return push(path, kinds, mid, true, OTHER)
                        && push(path, kinds, end, true, OTHER);
                };
                let (m, e) = moves(s, self.coords(a), true);
                if !(push(path, kinds, m, true, OTHER) && push(path, kinds, e, true, CENTRE)) {
                    return false;
                }
                (a, b)
            }
        };
        let layer = corners.walk(a, b, |x, y, by_moves| {
            if !by_moves {
                return push(path, kinds, corners.point(y), false, corners.kind(y));
            }
            let Some(diagonal) = self.edge_is_diagonal_first(x, y) else {
                return false;
            };
            let (m, e) = moves(self.coords(x), self.coords(y), diagonal);
            push(path, kinds, m, true, OTHER) && push(path, kinds, e, true, CENTRE)
        });
        if !layer {
            return false;
        }
        if let CornerRoute::Seen(..) = route {
            // The segment into the goal was tested by the route's search.
            return true;
        }
        let pb = self.coords(b);
        let (mid, end) = moves(pb, t, query::into_goal_diagonal_first(index, pb, t));
        push(path, kinds, mid, true, OTHER) && push(path, kinds, end, true, OTHER)
    }

    /// Appends to `out` the cells of `route` from cell `s` to cell `t` on a graph with the
    /// distance table and no any-angle layer: the start's moves into `a`, then from each subgoal
    /// `x` the edge to the neighbour `v` that minimises `octile(x, v) + d(v, b)` among those with
    /// `d(v, b) < d(x, b)` (table entries: with the table exact up to rounding, a neighbour on a
    /// shortest path; the strict decrease ends the walk in at most `n` steps), refined by its
    /// moves, then the moves into `t`. `false` when no neighbour gets closer (rounding; the
    /// caller then searches) or the graph has no table. Consecutive cells are joined by mask
    /// moves, as the search's refinement gives them. Rounding: the table's entries are within
    /// half a quantum (its largest distance over 32 767) of the graph distances, so a step can
    /// take a neighbour less than a quantum longer than the best; on every problem of den312d
    /// and 32room_000 that takes this walk (2 143) the cell path is exactly as long as A*'s.
    pub(crate) fn table_cells(
        &self,
        index: &SearchIndex,
        route: CornerRoute,
        s: (usize, usize),
        t: (usize, usize),
        out: &mut Vec<(usize, usize)>,
    ) -> bool {
        let Some(table) = self.table.as_ref() else {
            return false;
        };
        let (s, t) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
        let mut push = |c: (i64, i64)| {
            let c = (c.0 as usize, c.1 as usize);
            if out.last() != Some(&c) {
                out.push(c);
            }
        };
        push(s);
        let mut moves = |a: (i64, i64), b: (i64, i64), diagonal: bool| {
            push(query::split(a, b, diagonal));
            push(b);
        };
        let (a, b) = match route {
            CornerRoute::Direct => {
                moves(s, t, true);
                return true;
            }
            CornerRoute::Through(a, b) => (a, b),
            // Only graphs with the any-angle layer take such routes.
            CornerRoute::Seen(..) | CornerRoute::Round(_) => return false,
        };
        moves(s, self.coords(a), true);
        let mut x = a;
        for _ in 0..self.subgoal_count() {
            if x == b {
                break;
            }
            let (px, dx) = (self.coords(x), table.entry(x, b));
            let (from, to) = (
                self.offsets[x as usize] as usize,
                self.offsets[x as usize + 1] as usize,
            );
            let mut best = (f64::INFINITY, x);
            for &v in &self.targets[from..to] {
                let dv = table.entry(v, b);
                if dv < dx {
                    let c = octile(px, self.coords(v)) + f64::from(dv) * table.quantum;
                    if c < best.0 {
                        best = (c, v);
                    }
                }
            }
            let v = best.1;
            let Some(diagonal) = self.edge_is_diagonal_first(x, v).filter(|_| v != x) else {
                return false;
            };
            moves(px, self.coords(v), diagonal);
            x = v;
        }
        if x != b {
            return false;
        }
        let pb = self.coords(b);
        moves(pb, t, query::into_goal_diagonal_first(index, pb, t));
        true
    }

    /// [`SubgoalGraph::prepare`] with the heuristic bounds `bounds`.
    pub(crate) fn build(index: &SearchIndex, bounds: Bounds) -> (Self, PrepareStats) {
        let t0 = Instant::now();
        let (w, h) = (index.width, index.height);
        let wpr = w.div_ceil(64);
        let mut bits = vec![0u64; wpr * h];
        let x_bits = usize::BITS - (w.max(2) - 1).leading_zeros();
        let mut xy = Vec::new();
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
                    xy.push(((uy as u32) << x_bits) | ux as u32);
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
            xy,
            stride: 1,
            x_bits,
            offsets: Vec::new(),
            targets: Vec::new(),
            diag_first: Vec::new(),
            stops: StopBits::new(index, |_, _| false),
            landmarks: Landmarks::default(),
            table: None,
            corners: None,
            sight: None,
            optimum: None,
            corners_tried: false,
        };
        graph.stops = StopBits::new(index, |x, y| graph.is_subgoal(x, y));
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        {
            let g = &graph;
            let stops = g.stops(index, None);
            for u in 0..g.subgoal_count() as u32 {
                let s = g.coords(u);
                stops.direct_h_reachable(s, &mut |v| {
                    if v != u {
                        pairs.push((u, v));
                        pairs.push((v, u));
                    }
                });
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let n = graph.subgoal_count();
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
        graph.diag_first = graph.diag_first_bits(index);
        graph.xy.shrink_to_fit();
        let n = graph.subgoal_count();
        let table = match bounds {
            Bounds::Table => true,
            Bounds::Landmarks(_) => false,
            Bounds::Auto => {
                n > 0
                    && n <= MAX_TABLE_SUBGOALS
                    && graph.room(index) >= DistanceTable::bytes_for(n) as f64
            }
        };
        if table {
            let cost = |u: u32, v: u32| octile(graph.coords(u), graph.coords(v));
            let t = DistanceTable::build(n, &graph.offsets, &graph.targets, &cost);
            graph.table = Some(t);
        } else {
            let forced = match bounds {
                Bounds::Landmarks(count) => Some(count),
                _ => None,
            };
            graph.landmarks = graph.landmarks_within_budget(index, forced);
            graph.interleave_landmarks();
        }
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
        for u in 0..self.subgoal_count() as u32 {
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
        for u in 0..self.subgoal_count() as u32 {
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

    /// [`SubgoalGraph::diag_first`]: per directed edge, whether its diagonal-first move sequence
    /// is legal on `index`'s mask.
    fn diag_first_bits(&self, index: &SearchIndex) -> Vec<u64> {
        let mut bits = vec![0u64; self.targets.len().div_ceil(64)];
        for u in 0..self.subgoal_count() as u32 {
            let a = self.coords(u);
            let (from, to) = (self.offsets[u as usize], self.offsets[u as usize + 1]);
            for e in from as usize..to as usize {
                if query::diagonal_first(index, a, self.coords(self.targets[e])).is_some() {
                    bits[e / 64] |= 1 << (e % 64);
                }
            }
        }
        bits
    }

    /// Whether the edge `u v` (present in the graph) is refined diagonal first: `None` when
    /// there is no such edge.
    pub(super) fn edge_is_diagonal_first(&self, u: u32, v: u32) -> Option<bool> {
        let (from, to) = (
            self.offsets[u as usize] as usize,
            self.offsets[u as usize + 1] as usize,
        );
        let e = from + self.targets[from..to].binary_search(&v).ok()?;
        Some(self.diag_first[e / 64] >> (e % 64) & 1 == 1)
    }

    /// As many landmarks (up to 8, up to 2 on a graph of at most [`SMALL_GRAPH_SUBGOALS`]) as fit
    /// the budget of [`BYTES_PER_CELL_BUDGET`] with the index, the graph and the query state
    /// ([`SubgoalState::bytes_for`]).
    fn landmarks_within_budget(&self, index: &SearchIndex, forced: Option<usize>) -> Landmarks {
        let n = self.subgoal_count();
        let room = self.room(index);
        let count = match forced {
            Some(count) => count,
            None if n == 0 || room <= 0.0 => 0,
            None if n <= SMALL_GRAPH_SUBGOALS => ((room / (2.0 * n as f64)) as usize).min(2),
            None => (room / (2.0 * n as f64)) as usize,
        };
        let cost = |u: u32, v: u32| octile(self.coords(u), self.coords(v));
        Landmarks::build(n, count, &self.offsets, &self.targets, &cost)
    }

    /// Bytes left for the heuristic's data within [`BYTES_PER_CELL_BUDGET`] with the index, the
    /// graph and the query state ([`SubgoalState::bytes_for`]).
    fn room(&self, index: &SearchIndex) -> f64 {
        let cells = (index.width * index.height) as f64;
        let used = index.bytes() + self.bytes() + SubgoalState::bytes_for(self.subgoal_count());
        BYTES_PER_CELL_BUDGET * cells - used as f64
    }

    /// Whether the query's heuristic is the all-pairs distance table (else landmarks, if any).
    pub fn has_distance_table(&self) -> bool {
        self.table.is_some()
    }

    /// Moves the landmark distances into the subgoal records (beside the coordinates), so the
    /// query finds both in one cache line.
    fn interleave_landmarks(&mut self) {
        let count = self.landmarks.count;
        if count == 0 {
            return;
        }
        let n = self.subgoal_count();
        let stride = 1 + count.div_ceil(2);
        let mut records = Vec::with_capacity(n * stride);
        for v in 0..n {
            records.push(self.xy[v]);
            let row = &self.landmarks.dist[v * count..][..count];
            records.extend(
                row.chunks(2)
                    .map(|p| u32::from(p[0]) | u32::from(*p.get(1).unwrap_or(&0)) << 16),
            );
        }
        self.xy = records;
        self.stride = stride;
        self.landmarks.dist = Vec::new();
    }

    /// Subgoal `id`'s record: its packed coordinates, then its landmark distances, two per word.
    #[inline]
    pub(super) fn record(&self, id: u32) -> &[u32] {
        &self.xy[id as usize * self.stride..][..self.stride]
    }

    /// Number of landmarks of the query's heuristic.
    pub fn landmark_count(&self) -> usize {
        self.landmarks.count
    }

    /// The sweep's stops: the subgoals, and `extra` (a cell and the id it reports) first.
    fn stops<'a>(&'a self, index: &'a SearchIndex, extra: Option<((i64, i64), u32)>) -> Stops<'a> {
        // The sweep's step takes the extra stop for a free cell.
        debug_assert!(extra.is_none_or(|(e, _)| index.free(e.0, e.1)));
        Stops {
            index,
            bits: &self.stops,
            graph: self,
            extra,
        }
    }

    /// Number of subgoals.
    pub fn subgoal_count(&self) -> usize {
        self.xy.len() / self.stride
    }

    /// Directed edges per subgoal (0 without subgoals).
    pub fn average_degree(&self) -> f64 {
        self.targets.len() as f64 / self.subgoal_count().max(1) as f64
    }

    /// Number of directed edges (twice the undirected ones).
    pub fn edge_count(&self) -> usize {
        self.targets.len()
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.bits.capacity() * 8
            + (self.rank.capacity()
                + self.xy.capacity()
                + self.offsets.capacity()
                + self.targets.capacity())
                * 4
            + self.diag_first.capacity() * 8
            + self.stops.bytes()
            + self.landmarks.bytes()
            + self.table.as_ref().map_or(0, DistanceTable::bytes)
            + self.corners.as_ref().map_or(0, Corners::bytes)
            + self.optimum.as_ref().map_or(0, OptimumBound::bytes)
            + self.sight.as_ref().map_or(0, SightFans::bytes)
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
    pub(super) fn id_at(&self, x: i64, y: i64) -> Option<u32> {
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
    pub(super) fn coords(&self, id: u32) -> (i64, i64) {
        self.unpack(self.xy[id as usize * self.stride])
    }

    /// Column and row of a packed coordinate word.
    #[inline]
    pub(super) fn unpack(&self, c: u32) -> (i64, i64) {
        (
            (c & ((1 << self.x_bits) - 1)) as i64,
            (c >> self.x_bits) as i64,
        )
    }
}

#[cfg(test)]
mod tests;
