//! The search for the reference point (DESIGN.md section 3): one entry point, [`search`], and
//! the child policies chosen by [`SearchOptions::children`].
//!
//! - [`Children::Auto`] (the default): the subgoal graph below on maps where it is sparse, the
//!   jump search on the others (decided once per map and clearance from the graph's degree).
//! - [`Children::Subgoal`]: the subgoal graph ([`SubgoalGraph`]) of the clearance mask: its
//!   paths read from its all-pairs distance table, or from its any-angle layer of obstacle
//!   corners, where they fit the memory budget, else found by A* with landmark bounds; the jump
//!   search as its fallback. See the `subgoal` module's docs.
//! - [`Children::Jps`]: jump point search without corner cutting on the clearance
//!   mask of a [`SearchIndex`] (prepared once per map and clearance, cached in the workspace),
//!   then the exact 8-connected lattice search as a fallback when it cannot answer. See the
//!   `jps` module's docs for why the result is exact, at most the octile optimum long (with no
//!   clearance), and complete.
//! - [`Children::Ring`] and [`Children::Compass`]: the paper's loose ("modified", Warren 1993)
//!   A*, exactly as before, described next. Their buffers (64 bytes per cell,
//!   [`WORKSPACE_BYTES_PER_CELL`]) are allocated on their first use only.
//!
//! Loose A*: nodes are cells. Expanding a node with step `k` generates children `k` cells away (the square
//! ring `max(|dx|, |dy|) = k`, or only the 8 compass cells), each kept only if the segment to it is
//! exactly collision-free with the clearance ([`crate::obstacles`]). `g` is the Euclidean length of
//! the segments, `f = g + w h`. Every node taken off the open list first tests its segment to the
//! goal; if it is free the search ends there, so the goal need not lie on the `k` lattice. When
//! the open list empties, `k` is halved (then 1) and the search runs again.
//!
//! A [`SearchWorkspace`] is sized for one map and reused: once it has served a query of a policy
//! on a map (and clearance), further queries allocate nothing (see [`SearchWorkspace::prepare`]).

mod heap;
mod heuristic;
mod index;
mod jps;
mod subgoal;

pub use index::{PrepareStats, SearchIndex};
pub use subgoal::SubgoalGraph;

pub(crate) use heuristic::case1_length;
pub use heuristic::Heuristic;

use crate::error::{check_non_negative, check_positive, Endpoint, PlanError};
use crate::obstacles::ObstacleMap;
use heap::{Entry, IndexedHeap};
use nalgebra::{Point2, Vector2};
use std::fmt;

/// The largest loose A* step accepted.
pub const MAX_STEP: u32 = 256;

/// Memory per map cell of the loose A* lattice buffers ([`Children::Ring`], [`Children::Compass`]
/// and the fallback), in bytes: g, parent, stamp, block stamp, heap position, heap slot and path
/// point (64). A workspace allocates them on the first query that needs them.
pub const WORKSPACE_BYTES_PER_CELL: usize = 8 + 4 + 4 + 4 + 4 + std::mem::size_of::<Entry>() + 16;

/// Most attempts one query can make: `k`, `k/2`, ..., 1 for `k <= MAX_STEP`.
pub const MAX_ATTEMPTS: usize = 10;

const NO_PARENT: u32 = u32::MAX;

/// Which cells a node expands to: the child policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Children {
    /// Jump point search without corner cutting on the clearance mask (cell centres that keep
    /// the clearance), octile costs, then the caller's Algorithm 1. `k`, the heuristic, its
    /// weight, `goal_visibility_stop`, `reduce_k`, `start_heading_rad` and `block_pruning` do not
    /// apply; the start-to-goal segment is tested first. Falls back to the exact 8-connected
    /// lattice search when it cannot answer (counted in [`SearchStats::fallback`]).
    Jps,
    /// Every cell on the square ring `max(|dx|, |dy|) = k`: `8k` children (the paper's loose A*,
    /// the default before the jump search).
    Ring,
    /// Only the 8 compass cells at distance `k` (the narrow reading of the paper's Fig. 2).
    Compass,
    /// The simple subgoal graph ([`SubgoalGraph`]) of the clearance mask: the path read from its
    /// distance table or its any-angle layer where they fit, else A* with landmark heuristics;
    /// then the caller's Algorithm 1; the same options apply as for [`Children::Jps`]. When it
    /// cannot answer, the [`Children::Jps`] search (and its lattice fallback) runs instead,
    /// counted in [`SearchStats::subgoal_fallback`].
    Subgoal,
    /// The default: [`Children::Subgoal`] on maps whose subgoal graph is sparse (at most
    /// [`AUTO_MAX_DEGREE`] edges per subgoal on average and at most
    /// [`AUTO_MAX_EDGES_PER_CELL`] edges per cell of the clearance mask), [`Children::Jps`] on
    /// the others (open maps with many mutually visible corners, or small obstacles scattered
    /// everywhere, where relaxing the edges costs more than the jump search's table jumps; the
    /// graph is then dropped, so its memory is not held twice).
    /// Decided once per map and clearance, when the graph is prepared.
    #[default]
    Auto,
}

/// [`Children::Auto`] uses the subgoal graph when its subgoals have at most this many edges on
/// average (measured: 2-8 on room, maze, random and game maps, 17-31 on the street maps, where
/// the jump search was faster).
pub const AUTO_MAX_DEGREE: f64 = 12.0;

/// [`Children::Auto`] uses the subgoal graph only when it has at most this many edges per cell
/// of the clearance mask. Measured (no clearance; `movingai` example, median over each
/// scenario): random512-10-0 has 1.96 (the jump search 2.5x faster than the graph),
/// random512-40-0 1.17 (the graph 2.8x faster), the street, room, maze and game maps 0.36-0.84.
pub const AUTO_MAX_EDGES_PER_CELL: f64 = 1.5;

/// Options of the loose A*. `SearchOptions::default()` is the planner the examples use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Step `k` in cells, `1..=MAX_STEP`. Default 4.
    pub k: u32,
    /// Child policy. Default [`Children::Auto`]; `Ring` and `Compass` are the paper's loose A*.
    pub children: Children,
    /// Heuristic. Default [`Heuristic::Case1`] with a 1 m turning radius.
    pub heuristic: Heuristic,
    /// Weight `w` of the heuristic in `f = g + w h`, finite and `>= 0`. Default 1.
    pub heuristic_weight: f64,
    /// Radius that the reference point keeps from every occupied cell, metres, `>= 0`. Default 0.
    pub clearance_m: f64,
    /// Test the segment to the goal from every node taken off the open list and stop when it is
    /// free. Default `true`; `false` (with `k = 1`, Euclidean, weight 1) is exact 8-connected A*.
    pub goal_visibility_stop: bool,
    /// When the open list empties, retry with `k` halved down to 1. Default `true`.
    pub reduce_k: bool,
    /// Budget of node expansions over all attempts of one query. Default 10,000,000.
    pub max_expansions: u64,
    /// Heading at the start for the Case-1 heuristic, radians; `None` (default) means the start has
    /// no heading and its children pay no turn.
    pub start_heading_rad: Option<f64>,
    /// Expand at most one node per `k x k` block of cells per attempt (our addition to the paper's
    /// rule). Ring children reach every cell, so without it the search expands about as many
    /// nodes as 8-connected A*; with it, about `1 / k^2` as many, while children still land on any
    /// cell, so narrow openings stay reachable. If the open list empties, `k` is reduced as
    /// usual, and at `k = 1` a block is a cell: the search stays complete. Default `false`.
    pub block_pruning: bool,
    /// Where the jump search or the subgoal graph cannot answer (no path on the clearance mask,
    /// or a start or goal off it), run the exact 8-connected lattice search, which is complete
    /// for cell-centre paths whose diagonals may pass a corner the mask excludes. With
    /// `clearance_m = 0` the lattice's moves are the mask's, so the jump search's "no path"
    /// (start and goal on the mask) is final and no lattice search runs. Default
    /// `true`. `false` answers [`PlanError::NoPath`] there instead: for searches whose failure
    /// has a cheaper fallback of the caller's (a formation's wide reference, a search with an
    /// extra margin), since a failing lattice search sweeps the whole free space.
    pub lattice_fallback: bool,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            k: 4,
            children: Children::Auto,
            heuristic: Heuristic::default(),
            heuristic_weight: 1.0,
            clearance_m: 0.0,
            goal_visibility_stop: true,
            reduce_k: true,
            max_expansions: 10_000_000,
            start_heading_rad: None,
            block_pruning: false,
            lattice_fallback: true,
        }
    }
}

impl SearchOptions {
    /// Exact 8-connected A* (Moving AI rules with `clearance_m = 0`): `k = 1`, ring children,
    /// Euclidean heuristic with weight 1, no goal-visibility stop.
    ///
    /// ```
    /// use formation_core::search::{SearchOptions, Heuristic};
    /// let o = SearchOptions::exact_8_connected();
    /// assert_eq!(o.k, 1);
    /// assert_eq!(o.heuristic, Heuristic::Euclidean);
    /// assert!(!o.goal_visibility_stop);
    /// ```
    pub fn exact_8_connected() -> Self {
        SearchOptions {
            k: 1,
            children: Children::Ring,
            heuristic: Heuristic::Euclidean,
            goal_visibility_stop: false,
            ..SearchOptions::default()
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), PlanError> {
        if self.k == 0 {
            return Err(PlanError::ZeroStep);
        }
        if self.k > MAX_STEP {
            return Err(PlanError::StepTooLarge {
                k: self.k,
                max: MAX_STEP,
            });
        }
        check_non_negative("heuristic_weight", self.heuristic_weight)?;
        check_non_negative("clearance_m", self.clearance_m)?;
        if let Heuristic::Case1 { turning_radius_m } = self.heuristic {
            check_positive("turning_radius_m", turning_radius_m)?;
        }
        if let Some(h) = self.start_heading_rad {
            if !h.is_finite() {
                return Err(PlanError::InvalidParameter {
                    name: "start_heading_rad",
                    value: h,
                    expected: "finite",
                });
            }
        }
        Ok(())
    }
}

/// What one attempt (one value of `k`) cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AttemptStats {
    /// The step of this attempt.
    pub k: u32,
    /// Nodes taken off the open list.
    pub expansions: u64,
    /// Exact segment tests (children and goal visibility).
    pub segment_tests: u64,
}

/// Statistics of one query. `Copy`, with the attempts in a fixed array: reporting allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SearchStats {
    attempts: [AttemptStats; MAX_ATTEMPTS],
    attempt_count: usize,
    /// The `k` of the attempt that found the path, if one did.
    pub k_succeeded: Option<u32>,
    /// Total node expansions.
    pub expansions: u64,
    /// Total exact segment tests.
    pub segment_tests: u64,
    /// Length of the path found, metres (0 if none).
    pub length_m: f64,
    /// [`Children::Jps`] only: the jump search could not answer (an endpoint's cell outside the
    /// clearance mask, a path segment not exactly free, or no path on the mask) and the exact
    /// 8-connected lattice search ran after it.
    pub fallback: bool,
    /// [`Children::Subgoal`] only: the subgoal-graph search could not answer and the jump search
    /// ran after it ([`SearchStats::fallback`] says whether the lattice ran too).
    pub subgoal_fallback: bool,
}

impl SearchStats {
    /// Each attempt in order, first `k` first.
    pub fn attempts(&self) -> &[AttemptStats] {
        &self.attempts[..self.attempt_count]
    }

    fn begin_attempt(&mut self, k: u32) {
        if self.attempt_count < MAX_ATTEMPTS {
            self.attempts[self.attempt_count] = AttemptStats {
                k,
                ..AttemptStats::default()
            };
            self.attempt_count += 1;
        }
    }

    fn current(&mut self) -> &mut AttemptStats {
        &mut self.attempts[self.attempt_count - 1]
    }
}

impl fmt::Display for SearchStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tried k =")?;
        for (i, a) in self.attempts().iter().enumerate() {
            let sep = if i == 0 { " " } else { ", " };
            write!(f, "{sep}{} ({} expansions)", a.k, a.expansions)?;
        }
        write!(
            f,
            "; {} expansions and {} segment tests in all",
            self.expansions, self.segment_tests
        )
    }
}

/// Most indices a [`SearchWorkspace`] keeps besides the current one (other clearances, same map).
const SPARE_INDICES: usize = 3;

/// Reusable memory of the loose A* for maps of one size.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::search::{search, SearchOptions, SearchWorkspace};
/// use nalgebra::Point2;
/// // A 20 x 20 map with a wall at x = 10 open only at the top row.
/// let mut cells = vec![false; 400];
/// for iy in 0..19 { cells[iy * 20 + 10] = true; }
/// let grid = OccupancyGrid::new(20, 20, 1.0, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let mut ws = SearchWorkspace::new(grid.width(), grid.height()).unwrap();
/// let stats = search(&mut ws, &map, Point2::new(2.5, 2.5), Point2::new(17.5, 2.5),
///                    &SearchOptions::default()).unwrap();
/// let path = ws.path();
/// assert_eq!(path.first(), Some(&Point2::new(2.5, 2.5)));
/// assert_eq!(path.last(), Some(&Point2::new(17.5, 2.5)));
/// assert!(stats.length_m > 2.0 * (8.0f64.hypot(16.5))); // it must pass the gap at the top
/// assert!(ws.path().iter().any(|p| p.y > 19.0));
/// assert!(path.windows(2).all(|s| map.segment_is_free(s[0], s[1], 0.0)));
/// ```
#[derive(Debug, Clone)]
pub struct SearchWorkspace {
    width: usize,
    height: usize,
    /// The default policy's index, for the map and clearance of the last query.
    index: Option<SearchIndex>,
    /// Indices of the same map at other clearances with their jump tables, oldest first (at most
    /// [`SPARE_INDICES`]): a formation plan searches at up to four clearances, so a reused
    /// workspace keeps each one's instead of preparing it again on every plan.
    spare: Vec<(SearchIndex, index::JumpTable)>,
    jps: jps::JpsState,
    jps_cells: Vec<(usize, usize)>,
    /// The subgoal graph of `index`, built on the first [`Children::Subgoal`] or
    /// [`Children::Auto`] query; boxed, so a query moves a pointer, not the struct, when it
    /// takes the graph out beside the workspace.
    subgoals: Option<Box<SubgoalGraph>>,
    subgoal: subgoal::SubgoalState,
    /// The (map id, clearance bits) whose graph [`Children::Auto`] found too dense.
    dense: Option<(u64, u64)>,
    // The lattice buffers below are empty until a lattice query needs them.
    g: Vec<f64>,
    parent: Vec<u32>,
    /// `2 * generation` if seen in this attempt, `+ 1` if closed.
    stamp: Vec<u32>,
    /// `generation` if a node of that `k x k` block was expanded in this attempt.
    block_stamp: Vec<u32>,
    generation: u32,
    seq: u32,
    heap: IndexedHeap,
    offsets: Vec<(i32, i32)>,
    path: Vec<Point2<f64>>,
    /// Beside `path` while a path read from the subgoal graph's any-angle layer is pulled: what
    /// is known of each way-point (`reduce::kind`).
    path_kinds: Vec<u8>,
    /// The (map id, clearance bits) of the last Algorithm 1 pass that wrote `path`, and where it
    /// removed way-points: `None` there when it removed nothing (`path` is a fixed point, so
    /// [`SearchWorkspace::reduce_path`] need not re-run it), else a repeat pass skips the tests
    /// it answered.
    last_pass: Option<(u64, u64, Option<crate::reduce::Removed>)>,
}

impl SearchWorkspace {
    /// A workspace for maps of `width x height` cells.
    ///
    /// Errors: [`PlanError::EmptyGrid`], [`PlanError::MapTooLarge`].
    pub fn new(width: usize, height: usize) -> Result<Self, PlanError> {
        if width == 0 || height == 0 {
            return Err(PlanError::EmptyGrid { width, height });
        }
        let cells = width
            .checked_mul(height)
            .filter(|&n| n <= crate::grid::MAX_CELLS)
            .ok_or(PlanError::MapTooLarge {
                width,
                height,
                max_cells: crate::grid::MAX_CELLS,
            })?;
        let _ = cells;
        Ok(SearchWorkspace {
            width,
            height,
            index: None,
            spare: Vec::new(),
            jps: jps::JpsState::default(),
            jps_cells: Vec::new(),
            subgoals: None,
            subgoal: subgoal::SubgoalState::default(),
            dense: None,
            g: Vec::new(),
            parent: Vec::new(),
            stamp: Vec::new(),
            block_stamp: Vec::new(),
            generation: 0,
            seq: 0,
            heap: IndexedHeap::with_nodes(0),
            offsets: Vec::new(),
            path: Vec::new(),
            path_kinds: Vec::new(),
            last_pass: None,
        })
    }

    /// Allocates now what queries with `opts` on `map` would allocate on first use: the prepared
    /// policies' index (for `map` and `opts.clearance_m` unless already held), the subgoal graph
    /// ([`Children::Subgoal`], and [`Children::Auto`], which decides here) and their state, or
    /// the lattice buffers. Returns what was built and its cost (index and graph summed; for
    /// `Auto` on a dense map that includes the graph it built and dropped).
    ///
    /// Errors: bad options, [`PlanError::WorkspaceMismatch`].
    pub fn prepare(
        &mut self,
        map: &ObstacleMap,
        opts: &SearchOptions,
    ) -> Result<Option<PrepareStats>, PlanError> {
        opts.validate()?;
        self.check_size(map)?;
        let mut children = opts.children;
        let mut auto_graph = None;
        if children == Children::Auto {
            let built = self.ensure_index(map, opts.clearance_m)?;
            let index = self.index.take().expect("ensured above");
            let (policy, graph) = self.resolve(children, map, &index);
            self.index = Some(index);
            children = policy;
            auto_graph = Some((built, graph));
        }
        let sum = sum_stats;
        let built = match children {
            Children::Jps | Children::Auto => {
                let built = self.ensure_index(map, opts.clearance_m)?;
                self.jps.ensure(self.width * self.height);
                if let Some(index) = &self.index {
                    self.jps.prepare_jumps(index);
                }
                let room = (self.width * self.height / 64).clamp(16, 1024);
                self.jps_cells.reserve(room);
                self.path.reserve(room);
                self.path_kinds.reserve(room);
                Ok(built)
            }
            Children::Subgoal => {
                let built = self.ensure_index(map, opts.clearance_m)?;
                let index = self.index.take().expect("ensured above");
                let graph = self.ensure_subgoals(map, &index, true);
                self.index = Some(index);
                // The jump search's per-cell state is its fallback's: allocated on first need.
                let room = (self.width * self.height / 64).clamp(16, 1024);
                self.jps_cells.reserve(room);
                self.path.reserve(room);
                self.path_kinds.reserve(room);
                Ok(sum(built, graph))
            }
            Children::Ring | Children::Compass => {
                self.ensure_lattice();
                Ok(None)
            }
        }?;
        // With `Auto`, what was built while choosing (the index, the graph even if dropped).
        Ok(match auto_graph {
            Some((index, graph)) => sum(sum(index, graph), built),
            None => built,
        })
    }

    /// Heap bytes this workspace holds now (its cached index included).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.index.as_ref().map_or(0, SearchIndex::bytes)
            + self
                .spare
                .iter()
                .map(|(i, j)| i.bytes() + j.bytes())
                .sum::<usize>()
            + self.spare.capacity() * size_of::<(SearchIndex, index::JumpTable)>()
            + self
                .subgoals
                .as_ref()
                .map_or(0, |g| g.bytes() + size_of::<SubgoalGraph>())
            + self.subgoal.bytes()
            + self.jps.bytes()
            + self.jps_cells.capacity() * size_of::<(usize, usize)>()
            + self.g.capacity() * 8
            + (self.parent.capacity() + self.stamp.capacity() + self.block_stamp.capacity()) * 4
            + self.heap.bytes()
            + self.offsets.capacity() * size_of::<(i32, i32)>()
            + self.path.capacity() * size_of::<Point2<f64>>()
            + self.path_kinds.capacity()
    }

    /// The index cached by the last default-policy query, if any.
    pub fn index(&self) -> Option<&SearchIndex> {
        self.index.as_ref()
    }

    fn check_size(&self, map: &ObstacleMap) -> Result<(), PlanError> {
        let grid = map.grid();
        if self.width != grid.width() || self.height != grid.height() {
            return Err(PlanError::WorkspaceMismatch {
                ws_width: self.width,
                ws_height: self.height,
                width: grid.width(),
                height: grid.height(),
            });
        }
        Ok(())
    }

    fn ensure_index(
        &mut self,
        map: &ObstacleMap,
        clearance_m: f64,
    ) -> Result<Option<PrepareStats>, PlanError> {
        let fits = self
            .index
            .as_ref()
            .is_some_and(|i| i.is_for(map) && i.clearance_m().to_bits() == clearance_m.to_bits());
        if fits {
            return Ok(None);
        }
        // The current index and its jump table aside (same map only); a spare one that fits
        // back in its place: the same index `prepare` would build.
        if let Some(old) = self.index.take().filter(|i| i.is_for(map)) {
            if self.spare.len() >= SPARE_INDICES {
                self.spare.remove(0);
            }
            let mut jumps = index::JumpTable::default();
            self.jps.swap_jumps(&mut jumps);
            self.spare.push((old, jumps));
        }
        self.spare.retain(|(i, _)| i.is_for(map));
        if let Some(k) = self
            .spare
            .iter()
            .position(|(i, _)| i.clearance_m().to_bits() == clearance_m.to_bits())
        {
            let (index, mut jumps) = self.spare.remove(k);
            self.jps.swap_jumps(&mut jumps);
            self.index = Some(index);
            return Ok(None);
        }
        let (index, stats) = SearchIndex::prepare(map, clearance_m)?;
        self.index = Some(index);
        Ok(Some(stats))
    }

    /// The policy that runs for `children` on `index` ([`Children::Auto`] decided: the graph is
    /// built to see its degree, and dropped if it is too dense), and the graph's preparation
    /// cost when one was built.
    fn resolve(
        &mut self,
        children: Children,
        map: &ObstacleMap,
        index: &SearchIndex,
    ) -> (Children, Option<PrepareStats>) {
        if children != Children::Auto {
            return (children, None);
        }
        let key = (index.map_id, index.clearance_m.to_bits());
        if self.dense == Some(key) {
            return (Children::Jps, None);
        }
        let built = self.ensure_subgoals(map, index, false);
        let graph = self.subgoals.as_ref().expect("ensured above");
        let per_cell = graph.edge_count() as f64 / index.mask_cells().max(1) as f64;
        if graph.average_degree() <= AUTO_MAX_DEGREE && per_cell <= AUTO_MAX_EDGES_PER_CELL {
            // Kept: now its layer (not for a graph that is dropped).
            let layer = self.ensure_subgoals(map, index, true);
            return (Children::Subgoal, sum_stats(built, layer));
        }
        self.subgoals = None;
        self.subgoal = subgoal::SubgoalState::default();
        self.dense = Some(key);
        (Children::Jps, built)
    }

    /// Builds the subgoal graph of `index` unless the one held is for it, and with `layer` adds
    /// its any-angle layer (of `map`) where it fits, unless that was tried: what was built.
    fn ensure_subgoals(
        &mut self,
        map: &ObstacleMap,
        index: &SearchIndex,
        layer: bool,
    ) -> Option<PrepareStats> {
        let mut built = None;
        if !self.subgoals.as_ref().is_some_and(|g| g.is_for(index)) {
            self.subgoals = None;
            let (graph, stats) = SubgoalGraph::prepare(index);
            self.subgoal.ensure(&graph);
            self.subgoals = Some(Box::new(graph));
            built = Some(stats);
        }
        if layer {
            let graph = self.subgoals.as_mut().expect("held above");
            built = sum_stats(built, graph.add_corners(map, index));
        }
        built
    }

    /// The subgoal graph cached by the last [`Children::Subgoal`] or [`Children::Auto`] query,
    /// if any (none when `Auto` found it dense).
    pub fn subgoal_graph(&self) -> Option<&SubgoalGraph> {
        self.subgoals.as_deref()
    }

    fn ensure_lattice(&mut self) {
        let cells = self.width * self.height;
        if self.g.len() != cells {
            self.g = vec![0.0; cells];
            self.parent = vec![NO_PARENT; cells];
            self.stamp = vec![0; cells];
            self.block_stamp = vec![0; cells];
            self.generation = 0;
            self.heap = IndexedHeap::with_nodes(cells);
            self.offsets = Vec::with_capacity(8 * MAX_STEP as usize);
            // A chain visits each cell at most once, plus the start and the goal points.
            self.path.reserve(cells + 2);
        }
    }

    /// Width of the maps this workspace serves, cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the maps this workspace serves, cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The way-points of the last successful query, start first and goal last, metres.
    pub fn path(&self) -> &[Point2<f64>] {
        &self.path
    }

    /// The stored way-points, for a caller that adds some before smoothing (a formation's turn
    /// ahead of its start, `formation/reference.rs`).
    pub(crate) fn path_mut(&mut self) -> &mut Vec<Point2<f64>> {
        // The caller may change the path: what the last pass left known no longer holds.
        self.last_pass = None;
        &mut self.path
    }

    /// Applies Algorithm 1 ([`crate::reduce::reduce_waypoints`]) to the stored path in place.
    pub fn reduce_path(&mut self, map: &ObstacleMap, clearance_m: f64) -> Result<usize, PlanError> {
        let (id, bits) = (map.id(), clearance_m.to_bits());
        let after = match self.last_pass {
            // A pass that removed nothing left the path as it was: the same pass again would
            // make the same tests and remove nothing again.
            Some((i, b, None)) if (i, b) == (id, bits) => return Ok(0),
            Some((i, b, at)) if (i, b) == (id, bits) => at,
            _ => None,
        };
        let (removed, at) =
            crate::reduce::reduce_waypoints_after(map, clearance_m, &mut self.path, after)?;
        self.note_pass(map, clearance_m, at);
        Ok(removed)
    }

    /// Records what the Algorithm 1 pass that just wrote `path` left known: a fixed point when it
    /// removed nothing (a later `reduce_path` has nothing to do), else where it removed.
    fn note_pass(
        &mut self,
        map: &ObstacleMap,
        clearance_m: f64,
        removed: Option<crate::reduce::Removed>,
    ) {
        self.last_pass = Some((map.id(), clearance_m.to_bits(), removed));
    }

    fn next_generation(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 || self.generation > u32::MAX / 2 - 1 {
            self.stamp.fill(0);
            self.block_stamp.fill(0);
            self.generation = 1;
        }
        self.heap.clear();
        self.seq = 0;
    }

    #[inline]
    fn seen(&self, n: usize) -> bool {
        self.stamp[n] >> 1 == self.generation
    }

    #[inline]
    fn closed(&self, n: usize) -> bool {
        self.stamp[n] == 2 * self.generation + 1
    }
}

/// Finds a path from `start` to `goal` (metres) with the policy of `opts.children`; the path is
/// left in [`SearchWorkspace::path`] (start first, goal last), for Algorithm 1
/// ([`SearchWorkspace::reduce_path`]).
///
/// With the default policy the workspace prepares the [`SearchIndex`] for `map` and
/// `opts.clearance_m` on the first query (or after a change of map or clearance) and keeps it;
/// [`search_with_index`] takes one explicitly.
///
/// Errors: bad options ([`SearchOptions::validate`]), [`PlanError::WorkspaceMismatch`],
/// [`PlanError::NonFinitePoint`], [`PlanError::OutsideMap`], [`PlanError::EndpointBlocked`],
/// [`PlanError::NoPath`] and [`PlanError::ExpansionBudget`].
pub fn search(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    start: Point2<f64>,
    goal: Point2<f64>,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    opts.validate()?;
    ws.check_size(map)?;
    ws.last_pass = None;
    if matches!(
        opts.children,
        Children::Jps | Children::Subgoal | Children::Auto
    ) {
        let start_cell = check_endpoint(map, Endpoint::Start, start, opts.clearance_m)?;
        let goal_cell = check_endpoint(map, Endpoint::Goal, goal, opts.clearance_m)?;
        ws.ensure_index(map, opts.clearance_m)?;
        let index = ws.index.take().expect("ensured above");
        let result = search_prepared(ws, map, &index, start, start_cell, goal, goal_cell, opts);
        ws.index = Some(index);
        return result;
    }
    search_lattice(ws, map, start, goal, opts)
}

/// The prepared policies on `index`: [`Children::Auto`] resolved, then the graph or the jump
/// search.
#[allow(clippy::too_many_arguments)]
fn search_prepared(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    start: Point2<f64>,
    start_cell: usize,
    goal: Point2<f64>,
    goal_cell: usize,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    match ws.resolve(opts.children, map, index).0 {
        Children::Subgoal => {
            search_subgoal(ws, map, index, start, start_cell, goal, goal_cell, opts)
        }
        _ => search_jps(ws, map, index, start, start_cell, goal, goal_cell, opts),
    }
}

/// [`search`] with the default policy's index passed explicitly (prepared by
/// [`SearchIndex::prepare`] for this map and `opts.clearance_m`). With `opts.children` a lattice
/// policy the index is not used.
///
/// Errors: those of [`search`], and [`PlanError::IndexMismatch`] for an index of another map or
/// clearance.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::search::{search_with_index, SearchIndex, SearchOptions, SearchWorkspace};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(30, 30, 1.0, Point2::origin(), &[false; 900]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let (index, cost) = SearchIndex::prepare(&map, 0.0).unwrap();
/// assert_eq!(cost.bytes, 2 * 30 * 8); // one 64-bit word per row and one per column
/// let mut ws = SearchWorkspace::new(30, 30).unwrap();
/// let stats = search_with_index(&mut ws, &map, &index, Point2::new(0.5, 0.5),
///                               Point2::new(20.5, 10.5), &SearchOptions::default()).unwrap();
/// assert_eq!(ws.path().len(), 2); // the start sees the goal
/// assert!((stats.length_m - 20.0f64.hypot(10.0)).abs() < 1e-12);
/// ```
pub fn search_with_index(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    start: Point2<f64>,
    goal: Point2<f64>,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    opts.validate()?;
    ws.check_size(map)?;
    ws.last_pass = None;
    if !matches!(
        opts.children,
        Children::Jps | Children::Subgoal | Children::Auto
    ) {
        return search_lattice(ws, map, start, goal, opts);
    }
    if !index.is_for(map) || index.clearance_m().to_bits() != opts.clearance_m.to_bits() {
        return Err(PlanError::IndexMismatch {
            same_map: index.is_for(map),
            index_clearance_m: index.clearance_m(),
            clearance_m: opts.clearance_m,
        });
    }
    let start_cell = check_endpoint(map, Endpoint::Start, start, opts.clearance_m)?;
    let goal_cell = check_endpoint(map, Endpoint::Goal, goal, opts.clearance_m)?;
    search_prepared(ws, map, index, start, start_cell, goal, goal_cell, opts)
}

/// The subgoal policy: direct segment, then the path the graph's table (or its any-angle layer)
/// gives, else A* on the graph, then the jump search (and its lattice fallback) when the graph
/// cannot answer.
#[allow(clippy::too_many_arguments)]
fn search_subgoal(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    start: Point2<f64>,
    start_cell: usize,
    goal: Point2<f64>,
    goal_cell: usize,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    let clearance = opts.clearance_m;
    let grid = map.grid();
    let w = grid.width();
    ws.ensure_subgoals(map, index, true);
    let graph = ws.subgoals.take().expect("ensured above");
    let mut stats = SearchStats::default();
    stats.begin_attempt(1);
    let (s, t) = (
        (start_cell % w, start_cell / w),
        (goal_cell % w, goal_cell / w),
    );
    let mut answer = None;
    if direct_path(&mut ws.path, map, start, goal, clearance, &mut stats) {
        answer = Some(Ok(()));
    } else if !joins_cells(index, map, start, s, goal, t, clearance, &mut stats) {
        // No mask path: the jump search below settles it.
    } else if let Some(read) =
        table_route(ws, map, index, &graph, (start, s), (goal, t), &mut stats).and_then(|route| {
            table_path(ws, map, index, &graph, route, start, s, goal, t, &mut stats)
        })
    {
        answer = Some(read);
    } else {
        // No route from the table (or its path failed a test): search the graph.
        ws.path.clear();
        ws.jps_cells.clear();
        let mut expansions = 0;
        let outcome = ws.subgoal.run(
            index,
            &graph,
            s,
            t,
            opts.max_expansions,
            &mut expansions,
            &mut ws.jps_cells,
        );
        stats.expansions += expansions;
        stats.current().expansions += expansions;
        match outcome {
            subgoal::SubgoalOutcome::Budget => {
                answer = Some(Err(PlanError::ExpansionBudget {
                    max_expansions: opts.max_expansions,
                    stats: Box::new(stats),
                }))
            }
            subgoal::SubgoalOutcome::Found => {
                answer = pull_graph_cells(ws, map, start, goal, clearance, &mut stats);
            }
            subgoal::SubgoalOutcome::NoPath => {}
        }
    }
    ws.subgoals = Some(graph);
    match answer {
        Some(Ok(())) => {
            stats.k_succeeded = Some(1);
            stats.length_m = crate::reduce::polyline_length(&ws.path);
            return Ok(stats);
        }
        Some(Err(e)) => return Err(e),
        None => {}
    }
    let add = |jps: &mut SearchStats| {
        jps.subgoal_fallback = true;
        jps.expansions += stats.expansions;
        jps.segment_tests += stats.segment_tests;
    };
    // (An error's statistics are added to in their box: a failed query allocates only it.)
    match search_jps(ws, map, index, start, start_cell, goal, goal_cell, opts) {
        Ok(mut jps) => {
            add(&mut jps);
            Ok(jps)
        }
        Err(mut e) => {
            if let PlanError::NoPath { stats: j, .. }
            | PlanError::ExpansionBudget { stats: j, .. } = &mut e
            {
                add(j);
            }
            Err(e)
        }
    }
}

/// The route the distance table gives from `start` (in cell `s`) to `goal` (in cell `t`): on a
/// graph with the any-angle layer, first a route seen straight from both ends that is certainly
/// no longer than the octile optimum, round one corner point ([`subgoal::round_route`]) or
/// through subgoals ([`subgoal::SubgoalState::seen_route`]), their segments counted as tests;
/// else the sweeps' ([`subgoal::SubgoalState::table_route`]).
fn table_route(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    graph: &SubgoalGraph,
    (start, s): (Point2<f64>, (usize, usize)),
    (goal, t): (Point2<f64>, (usize, usize)),
    stats: &mut SearchStats,
) -> Option<subgoal::CornerRoute> {
    let grid = map.grid();
    let clearance = index.clearance_m();
    let cell = |c: (usize, usize)| (c.0 as i64, c.1 as i64);
    if graph.has_corner_layer() {
        let limit = seen_limit_cells(grid, (start, s), (goal, t));
        // The segment from the start to layer vertex `v` at `c`, or from it to the goal: a
        // subgoal's sight fan settles most, with the segment test's answer.
        let mut end_test = |v, c, from_start| {
            let (a, b) = if from_start { (start, c) } else { (c, goal) };
            if let Some(free) = graph.sight_settles(grid, v, if from_start { start } else { goal })
            {
                count_test(stats);
                return free;
            }
            tested(stats, map, a, b, clearance)
        };
        let round = subgoal::round_route(graph, grid, (start, goal), limit, &mut end_test);
        if let Some((v, _)) = round {
            return Some(subgoal::CornerRoute::Round(v));
        }
        // Routes through subgoals are tried up to the limit, or, where the lower bound on the
        // octile optimum may certify longer ones, whatever their length, over more subgoals.
        use subgoal::{CERTIFIED_CANDIDATES as CK, CERTIFIED_GIVE_UP_AFTER as CG};
        use subgoal::{SEEN_CANDIDATES as SK, SEEN_GIVE_UP_AFTER as SG};
        let points = (start, goal);
        let state = &mut ws.subgoal;
        let seen = if graph.has_optimum_bound() {
            let cap = f64::INFINITY;
            state.seen_route::<CK, CG>(graph, grid, points, cap, &mut end_test)
        } else {
            state.seen_route::<SK, SG>(graph, grid, points, limit, &mut end_test)
        };
        if let Some(r) = seen {
            // Within the limit, or no mask path between the cells is shorter than the route
            // less the end segments (which the limit counts beyond the cells' octile distance).
            let cells = r.cells + graph.table_margin();
            let end_cells = limit - subgoal::octile(cell(s), cell(t));
            if cells <= limit || graph.certifies(map, s, t, cells - end_cells) {
                return Some(subgoal::CornerRoute::Seen(r.a, r.b));
            }
        }
    }
    ws.subgoal.table_route(index, graph, s, t)
}

/// The longest a route seen straight from `start` (in cell `s`) and `goal` (in cell `t`) may be
/// to be taken without a sweep, cells: the octile distance between the cells plus the start's
/// and the goal's distances from their centres. No path of mask moves between the cells is
/// shorter than that octile distance, so a route within it is at most the octile optimum (with
/// the same two end segments).
pub(crate) fn seen_limit_cells(
    grid: &crate::grid::OccupancyGrid,
    (start, s): (Point2<f64>, (usize, usize)),
    (goal, t): (Point2<f64>, (usize, usize)),
) -> f64 {
    let ends_m =
        (start - grid.cell_center(s.0, s.1)).norm() + (goal - grid.cell_center(t.0, t.1)).norm();
    let cell = |c: (usize, usize)| (c.0 as i64, c.1 as i64);
    subgoal::octile(cell(s), cell(t)) + ends_m / grid.resolution_m()
}

/// The path of a route the distance table gave ([`subgoal::SubgoalState::table_route`],
/// [`subgoal::SubgoalState::seen_route`] or [`subgoal::round_route`]): read
/// from the any-angle layer and pulled knowing what the layer answers, or, without the layer,
/// walked down the table and pulled as a searched cell path (the caller found the segment from
/// `start` to `goal` blocked, which the pull then need not test again). `None` when a test of a move fails
/// (with clearance) or the walk stops: the caller then takes the jump search, as for a searched
/// path.
#[allow(clippy::too_many_arguments)]
fn table_path(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    graph: &SubgoalGraph,
    route: subgoal::CornerRoute,
    start: Point2<f64>,
    s: (usize, usize),
    goal: Point2<f64>,
    t: (usize, usize),
    stats: &mut SearchStats,
) -> Option<Result<(), PlanError>> {
    let clearance = index.clearance_m();
    if !graph.has_corner_layer() {
        ws.jps_cells.clear();
        if !graph.table_cells(index, route, s, t, &mut ws.jps_cells) {
            return None;
        }
        return pull_graph_cells(ws, map, start, goal, clearance, stats);
    }
    ws.path.push(start);
    let test = |a, b| tested(stats, map, a, b, clearance);
    let kinds = &mut ws.path_kinds;
    if !graph.corner_points(index, map.grid(), route, s, t, &mut ws.path, kinds, test) {
        return None;
    }
    if ws.path.last() != Some(&goal) {
        ws.path.push(goal);
        kinds.push(crate::reduce::kind::OTHER);
    }
    // The caller found the segment from the start to the goal blocked (`direct_path`).
    if let [first, .., last] = kinds.as_mut_slice() {
        (*first, *last) = (crate::reduce::kind::END, crate::reduce::kind::END);
    }
    // (Only where there are fans: on a long maze path the calls alone would cost 20 %.)
    let settle = |p, k, q| graph.sight_settles_at(map.grid(), p, k, q);
    let settle = graph
        .has_sight_fans()
        .then_some(&settle as &crate::reduce::Settle);
    let pulled = crate::reduce::pull_layer_path(map, clearance, &mut ws.path, kinds, settle);
    Some(pulled.map(|removed| ws.note_pass(map, clearance, removed)))
}

/// The subgoal graph's cell path in `ws.jps_cells` (searched or walked down the table) made
/// way-points from `start` to `goal` and pulled taut; `None` when a segment fails its test (with
/// clearance).
fn pull_graph_cells(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    start: Point2<f64>,
    goal: Point2<f64>,
    clearance: f64,
    stats: &mut SearchStats,
) -> Option<Result<(), PlanError>> {
    let cells = ws.jps_cells.iter();
    if !cell_path(&mut ws.path, map, start, cells, goal, clearance, stats) {
        return None;
    }
    Some(
        crate::reduce::pull_cell_path(map, clearance, &mut ws.path).map(|removed| {
            ws.note_pass(map, clearance, removed);
        }),
    )
}

/// Two preparation costs added (times and bytes; the first's mask count).
fn sum_stats(a: Option<PrepareStats>, b: Option<PrepareStats>) -> Option<PrepareStats> {
    match (a, b) {
        (Some(a), Some(b)) => Some(PrepareStats {
            prepare_ms: a.prepare_ms + b.prepare_ms,
            bytes: a.bytes + b.bytes,
            mask_cells: a.mask_cells,
        }),
        (a, b) => a.or(b),
    }
}

/// [`PlanError::NoPath`] between `start` and `goal` at the clearance of `opts`, the points rounded
/// to millimetres as messages give them.
fn no_path(
    start: Point2<f64>,
    goal: Point2<f64>,
    opts: &SearchOptions,
    stats: SearchStats,
) -> PlanError {
    use crate::error::mm;
    PlanError::NoPath {
        start_x_m: mm(start.x),
        start_y_m: mm(start.y),
        goal_x_m: mm(goal.x),
        goal_y_m: mm(goal.y),
        clearance_m: (opts.clearance_m * 1e6).round() / 1e6,
        stats: Box::new(stats),
    }
}

/// One exact segment test, counted in `stats`.
fn tested(
    stats: &mut SearchStats,
    map: &ObstacleMap,
    a: Point2<f64>,
    b: Point2<f64>,
    clearance: f64,
) -> bool {
    count_test(stats);
    map.segment_is_free(a, b, clearance)
}

/// Counts one segment test (however it was answered).
fn count_test(stats: &mut SearchStats) {
    stats.segment_tests += 1;
    stats.current().segment_tests += 1;
}

/// Clears `path` and, when the segment from `start` to `goal` is free (or they coincide), makes
/// it that segment: the first thing both grid policies try.
fn direct_path(
    path: &mut Vec<Point2<f64>>,
    map: &ObstacleMap,
    start: Point2<f64>,
    goal: Point2<f64>,
    clearance: f64,
    stats: &mut SearchStats,
) -> bool {
    path.clear();
    if start != goal && !tested(stats, map, start, goal, clearance) {
        return false;
    }
    path.push(start);
    if goal != start {
        path.push(goal);
    }
    true
}

/// Whether the start and goal cells `s`, `t` are on the clearance mask and `start` and `goal`
/// reach their centres: then a path of mask cells joins them.
#[allow(clippy::too_many_arguments)]
fn joins_cells(
    index: &SearchIndex,
    map: &ObstacleMap,
    start: Point2<f64>,
    s: (usize, usize),
    goal: Point2<f64>,
    t: (usize, usize),
    clearance: f64,
    stats: &mut SearchStats,
) -> bool {
    let grid = map.grid();
    let (cs, ct) = (grid.cell_center(s.0, s.1), grid.cell_center(t.0, t.1));
    index.cell_is_walkable(s.0, s.1)
        && index.cell_is_walkable(t.0, t.1)
        && (start == cs || tested(stats, map, start, cs, clearance))
        && (goal == ct || tested(stats, map, ct, goal, clearance))
}

/// `path` = `start`, the centres of `cells` in order (repeats dropped), `goal`. Mask moves are
/// exact with no clearance; with clearance every segment is tested: `false` when one is not free.
fn cell_path<'a>(
    path: &mut Vec<Point2<f64>>,
    map: &ObstacleMap,
    start: Point2<f64>,
    cells: impl Iterator<Item = &'a (usize, usize)>,
    goal: Point2<f64>,
    clearance: f64,
    stats: &mut SearchStats,
) -> bool {
    let grid = map.grid();
    path.push(start);
    for &(x, y) in cells {
        let p = grid.cell_center(x, y);
        if path.last() != Some(&p) {
            path.push(p);
        }
    }
    if path.last() != Some(&goal) {
        path.push(goal);
    }
    clearance == 0.0 || (1..path.len()).all(|i| tested(stats, map, path[i - 1], path[i], clearance))
}

/// The default policy: direct segment, then the jump search, then the lattice fallback.
#[allow(clippy::too_many_arguments)]
fn search_jps(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    index: &SearchIndex,
    start: Point2<f64>,
    start_cell: usize,
    goal: Point2<f64>,
    goal_cell: usize,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    let clearance = opts.clearance_m;
    let grid = map.grid();
    let w = grid.width();
    ws.jps.ensure(w * grid.height());
    let mut stats = SearchStats::default();
    stats.begin_attempt(1);
    if direct_path(&mut ws.path, map, start, goal, clearance, &mut stats) {
        stats.k_succeeded = Some(1);
        stats.length_m = crate::reduce::polyline_length(&ws.path);
        return Ok(stats);
    }
    let (s, t) = (
        (start_cell % w, start_cell / w),
        (goal_cell % w, goal_cell / w),
    );
    if joins_cells(index, map, start, s, goal, t, clearance, &mut stats) {
        ws.jps_cells.clear();
        let mut expansions = 0;
        let outcome = ws.jps.run(
            index,
            s,
            t,
            opts.max_expansions,
            &mut expansions,
            &mut ws.jps_cells,
        );
        stats.expansions += expansions;
        stats.current().expansions += expansions;
        match outcome {
            jps::JpsOutcome::Budget => {
                return Err(PlanError::ExpansionBudget {
                    max_expansions: opts.max_expansions,
                    stats: Box::new(stats),
                })
            }
            jps::JpsOutcome::Found => {
                // The jump search writes its cells from the goal back.
                let cells = ws.jps_cells.iter().rev();
                if cell_path(&mut ws.path, map, start, cells, goal, clearance, &mut stats) {
                    // String pulling that may leave a run of the jump path anywhere along it,
                    // not only at the jump points.
                    let centre = |&(x, y): &(usize, usize)| grid.cell_center(x, y);
                    let cells = &ws.jps_cells;
                    let (first, last) = (centre(&cells[cells.len() - 1]), centre(&cells[0]));
                    let runs = std::iter::once((start, first, 1))
                        .chain(cells.windows(2).rev().map(|pair| {
                            let steps = pair[0]
                                .0
                                .abs_diff(pair[1].0)
                                .max(pair[0].1.abs_diff(pair[1].1));
                            (centre(&pair[1]), centre(&pair[0]), steps)
                        }))
                        .chain(std::iter::once((last, goal, 1)));
                    crate::reduce::reduce_runs_into(map, clearance, start, runs, &mut ws.path)?;
                    // The same sweep from the goal back over the pulled path: a turn that the
                    // forward sweep had to keep can leave its first segment anywhere too.
                    let back = &mut ws.jps.scratch;
                    back.clear();
                    back.extend(ws.path.iter().rev());
                    let res = grid.resolution_m();
                    let runs = back.windows(2).map(|s| {
                        let steps = ((s[1] - s[0]).norm() / res).ceil() as usize;
                        (s[0], s[1], steps)
                    });
                    crate::reduce::reduce_runs_into(map, clearance, back[0], runs, &mut ws.path)?;
                    ws.path.reverse();
                    crate::reduce::tighten_to_corners(map, clearance, &mut ws.path)?;
                    let (_, removed) =
                        crate::reduce::reduce_waypoints_after(map, clearance, &mut ws.path, None)?;
                    ws.note_pass(map, clearance, removed);
                    stats.k_succeeded = Some(1);
                    stats.length_m = crate::reduce::polyline_length(&ws.path);
                    return Ok(stats);
                }
            }
            // With no clearance the lattice's moves are exactly the mask's (a move between
            // cell centres is free just when every cell its closed segment touches is free:
            // the cells themselves and, for a diagonal, both cells beside it, which is the
            // mask's no-corner-cutting rule), so the jump search, which is complete on the mask,
            // has settled it: no lattice search that would sweep the whole component again.
            jps::JpsOutcome::NoPath if clearance == 0.0 => {
                return Err(no_path(start, goal, opts, stats))
            }
            jps::JpsOutcome::NoPath => {}
        }
    }
    if !opts.lattice_fallback {
        return Err(no_path(start, goal, opts, stats));
    }
    // The exact 8-connected lattice search: complete for the cell graph.
    let fallback = SearchOptions {
        k: 1,
        children: Children::Ring,
        heuristic: Heuristic::Euclidean,
        heuristic_weight: 1.0,
        goal_visibility_stop: true,
        reduce_k: false,
        start_heading_rad: None,
        block_pruning: false,
        ..*opts
    };
    let budget_left = opts.max_expansions.saturating_sub(stats.expansions);
    let result = search_lattice(
        ws,
        map,
        start,
        goal,
        &SearchOptions {
            max_expansions: budget_left,
            ..fallback
        },
    );
    let merge = |lattice: SearchStats| {
        let mut merged = stats;
        merged.fallback = true;
        for a in lattice.attempts() {
            merged.begin_attempt(a.k);
            *merged.current() = *a;
        }
        merged.expansions += lattice.expansions;
        merged.segment_tests += lattice.segment_tests;
        merged.k_succeeded = lattice.k_succeeded;
        merged.length_m = lattice.length_m;
        merged
    };
    match result {
        Ok(lattice) => Ok(merge(lattice)),
        Err(PlanError::NoPath { stats: l, .. }) => Err(no_path(start, goal, opts, merge(*l))),
        Err(PlanError::ExpansionBudget { stats: l, .. }) => Err(PlanError::ExpansionBudget {
            max_expansions: opts.max_expansions,
            stats: Box::new(merge(*l)),
        }),
        Err(e) => Err(e),
    }
}

/// The paper's loose A* (ring or compass children), `k` halved when the open list empties.
fn search_lattice(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    start: Point2<f64>,
    goal: Point2<f64>,
    opts: &SearchOptions,
) -> Result<SearchStats, PlanError> {
    let start_cell = check_endpoint(map, Endpoint::Start, start, opts.clearance_m)?;
    let goal_cell = check_endpoint(map, Endpoint::Goal, goal, opts.clearance_m)?;
    ws.ensure_lattice();
    ws.path.clear();

    let mut stats = SearchStats::default();
    let mut k = opts.k;
    loop {
        stats.begin_attempt(k);
        match attempt(
            ws, map, start, start_cell, goal, goal_cell, k, opts, &mut stats,
        ) {
            Ok(true) => {
                stats.k_succeeded = Some(k);
                stats.length_m = ws.path.windows(2).map(|s| (s[1] - s[0]).norm()).sum();
                return Ok(stats);
            }
            Ok(false) if opts.reduce_k && k > 1 => k = (k / 2).max(1),
            Ok(false) => return Err(no_path(start, goal, opts, stats)),
            Err(()) => {
                return Err(PlanError::ExpansionBudget {
                    max_expansions: opts.max_expansions,
                    stats: Box::new(stats),
                })
            }
        }
    }
}

fn check_endpoint(
    map: &ObstacleMap,
    which: Endpoint,
    p: Point2<f64>,
    clearance_m: f64,
) -> Result<usize, PlanError> {
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err(PlanError::NonFinitePoint {
            which,
            x_m: p.x,
            y_m: p.y,
        });
    }
    let Some((ix, iy)) = map.grid().cell_at(p) else {
        return Err(PlanError::OutsideMap {
            which,
            x_m: p.x,
            y_m: p.y,
        });
    };
    if !map.point_is_free(p, clearance_m) {
        return Err(PlanError::EndpointBlocked {
            which,
            x_m: p.x,
            y_m: p.y,
            clearance_m,
        });
    }
    Ok(iy * map.grid().width() + ix)
}

/// Fills `offsets` with the children of step `k`, in a fixed order.
fn fill_offsets(offsets: &mut Vec<(i32, i32)>, k: i32, children: Children) {
    offsets.clear();
    match children {
        // The jump search has no offsets; its fallback uses the ring.
        Children::Ring | Children::Jps | Children::Subgoal | Children::Auto => {
            // Counter-clockwise around the ring, starting east.
            for dy in -k + 1..=k {
                offsets.push((k, dy));
            }
            for dx in (-k..k).rev() {
                offsets.push((dx, k));
            }
            for dy in (-k..k).rev() {
                offsets.push((-k, dy));
            }
            for dx in -k + 1..=k {
                offsets.push((dx, -k));
            }
        }
        Children::Compass => {
            for (dx, dy) in [
                (1, 0),
                (1, 1),
                (0, 1),
                (-1, 1),
                (-1, 0),
                (-1, -1),
                (0, -1),
                (1, -1),
            ] {
                offsets.push((dx * k, dy * k));
            }
        }
    }
}

/// One search with step `k`. `Ok(true)`: path stored; `Ok(false)`: open list emptied;
/// `Err(())`: expansion budget reached.
#[allow(clippy::too_many_arguments)]
fn attempt(
    ws: &mut SearchWorkspace,
    map: &ObstacleMap,
    start: Point2<f64>,
    start_cell: usize,
    goal: Point2<f64>,
    goal_cell: usize,
    k: u32,
    opts: &SearchOptions,
    stats: &mut SearchStats,
) -> Result<bool, ()> {
    let grid = map.grid();
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let clearance = opts.clearance_m;
    let weight = opts.heuristic_weight;
    fill_offsets(&mut ws.offsets, k as i32, opts.children);
    ws.next_generation();

    let node_pos = |n: usize| -> Point2<f64> {
        if n == start_cell {
            start
        } else {
            grid.cell_center(n % grid.width(), n / grid.width())
        }
    };
    let heuristic = |p: Point2<f64>, dir: Option<Vector2<f64>>| -> f64 {
        let d = (goal - p).norm();
        match (opts.heuristic, dir) {
            (Heuristic::Case1 { turning_radius_m }, Some(t)) => {
                case1_length(p.x, p.y, t.x, t.y, turning_radius_m, goal.x, goal.y)
                    .map_or(d, |l| l.max(d))
            }
            _ => d,
        }
    };

    let start_dir = opts
        .start_heading_rad
        .map(|a| Vector2::new(a.cos(), a.sin()));
    let h0 = heuristic(start, start_dir);
    ws.g[start_cell] = 0.0;
    ws.parent[start_cell] = NO_PARENT;
    ws.stamp[start_cell] = 2 * ws.generation;
    ws.heap.push_or_update(Entry {
        f: weight * h0,
        h: h0,
        seq: 0,
        node: start_cell as u32,
    });

    let (kb, blocks_w) = (k as usize, grid.width().div_ceil(k as usize));
    let block_of = |c: usize| (c / grid.width() / kb) * blocks_w + (c % grid.width()) / kb;
    let prune = opts.block_pruning && k > 1;
    while let Some(top) = ws.heap.pop() {
        let n = top.node as usize;
        ws.stamp[n] = 2 * ws.generation + 1;
        if prune {
            let b = block_of(n);
            if ws.block_stamp[b] == ws.generation {
                continue;
            }
            ws.block_stamp[b] = ws.generation;
        }
        stats.expansions += 1;
        stats.current().expansions += 1;
        if stats.expansions > opts.max_expansions {
            return Err(());
        }
        let pn = node_pos(n);
        let at_goal_cell = n == goal_cell;
        if at_goal_cell || opts.goal_visibility_stop {
            let trivially_free = at_goal_cell && pn == goal;
            if !trivially_free {
                stats.segment_tests += 1;
                stats.current().segment_tests += 1;
            }
            if trivially_free || map.segment_is_free(pn, goal, clearance) {
                store_path(ws, n, goal, &node_pos);
                return Ok(true);
            }
        }
        let (nx, ny) = ((n % grid.width()) as i64, (n / grid.width()) as i64);
        let gn = ws.g[n];
        // Unit moves between cell centres with no clearance are decided by the cells alone.
        let unit_moves_exact = clearance == 0.0
            && (n != start_cell || pn == grid.cell_center(nx as usize, ny as usize));
        for i in 0..ws.offsets.len() {
            let (cx, cy) = (nx + ws.offsets[i].0 as i64, ny + ws.offsets[i].1 as i64);
            if cx < 0 || cy < 0 || cx >= w || cy >= h || grid.is_occupied(cx, cy) {
                continue;
            }
            let c = (cy * w + cx) as usize;
            if ws.closed(c) || (prune && ws.block_stamp[block_of(c)] == ws.generation) {
                continue;
            }
            let pc = node_pos(c);
            let delta = pc - pn;
            let len = delta.norm();
            let gc = gn + len;
            if ws.seen(c) && gc >= ws.g[c] {
                continue;
            }
            stats.segment_tests += 1;
            stats.current().segment_tests += 1;
            let (dx, dy) = (cx - nx, cy - ny);
            let free = if unit_moves_exact && dx.abs() <= 1 && dy.abs() <= 1 {
                dx == 0
                    || dy == 0
                    || !(grid.is_occupied(nx + dx, ny) || grid.is_occupied(nx, ny + dy))
            } else {
                map.segment_is_free(pn, pc, clearance)
            };
            if !free {
                continue;
            }
            let hc = heuristic(pc, (len > 0.0).then(|| delta / len));
            ws.g[c] = gc;
            ws.parent[c] = n as u32;
            ws.stamp[c] = 2 * ws.generation;
            ws.seq = ws.seq.wrapping_add(1);
            ws.heap.push_or_update(Entry {
                f: gc + weight * hc,
                h: hc,
                seq: ws.seq,
                node: c as u32,
            });
        }
    }
    Ok(false)
}

/// Writes start, the chain of cell centres and the goal into `ws.path`.
fn store_path(
    ws: &mut SearchWorkspace,
    last: usize,
    goal: Point2<f64>,
    node_pos: &impl Fn(usize) -> Point2<f64>,
) {
    ws.path.clear();
    let at_goal = node_pos(last) == goal;
    if !at_goal {
        ws.path.push(goal);
    }
    let mut n = last as u32;
    while n != NO_PARENT {
        ws.path.push(node_pos(n as usize));
        n = ws.parent[n as usize];
    }
    ws.path.reverse();
}
