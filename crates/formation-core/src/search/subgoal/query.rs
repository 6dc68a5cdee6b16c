//! The query on a [`SubgoalGraph`]: start and goal joined to the graph by the sweep, A* with
//! the landmark heuristic (re-opening closed subgoals, see the `landmarks` module), and the
//! refinement of the graph path into mask cells; with the distance table, the route the table
//! gives instead (bounded sweeps, or a route seen straight from both ends), no search.

use super::landmarks::{MAX_LANDMARKS, UNREACHED};
use super::sweep::{legal, Quadrant};
use super::table::DistanceTable;
use super::{octile, SubgoalGraph};
use crate::search::heap::QuadHeap;
use crate::search::index::SearchIndex;
use nalgebra::Point2;
use std::cell::Cell;

/// An open-list key, 16 bytes, in the order the queue pops: smallest `f` first, then largest
/// `g` (only a tie-break), then smallest node. `f >= 0` and `g >= 0`, so their IEEE bits order
/// as the values do. No stale check beyond "closed" and the `g` is needed: with a consistent
/// heuristic an improved entry always pops before the old one.
#[inline]
fn open_key(f: f64, g: f32, node: u32) -> u128 {
    u128::from(f.to_bits()) << 64 | u128::from(!g.to_bits()) << 32 | u128::from(node)
}

/// The `g` and node of an open-list key.
#[inline]
fn open_entry(key: u128) -> (f32, u32) {
    (f32::from_bits(!((key >> 32) as u32)), key as u32)
}

/// Where a graph with the distance table takes a query ([`SubgoalState::table_route`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CornerRoute {
    /// The octile moves from the start into the goal (diagonal first: the start's sweep found
    /// them).
    Direct,
    /// The start's moves into subgoal `.0` (diagonal first), the layer's path to subgoal `.1`,
    /// its moves into the goal.
    Through(u32, u32),
    /// The segment from the start point to subgoal `.0`'s centre, the layer's path to subgoal
    /// `.1`, the segment from its centre to the goal point (both segments tested by
    /// [`SubgoalState::seen_route`]).
    Seen(u32, u32),
    /// The segment from the start point to the layer's vertex `.0` (a corner point), the
    /// segment from it to the goal point (both tested by [`round_route`]).
    Round(u32),
}

impl CornerRoute {
    /// The order ties between routes are broken in: the moves into the goal, then by subgoals.
    pub(super) fn rank(self) -> (u8, u32, u32) {
        match self {
            CornerRoute::Direct => (0, 0, 0),
            CornerRoute::Through(a, b) => (1, a, b),
            CornerRoute::Seen(a, b) => (2, a, b),
            CornerRoute::Round(v) => (3, v, 0),
        }
    }
}

/// The route [`SubgoalState::seen_route`] found: its subgoals and its length in cells (with the
/// table's rounded distance between them: within the table's margin of the layer path's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SeenRoute {
    pub a: u32,
    pub b: u32,
    pub cells: f64,
}

/// Graphs with at most this many subgoals (and the any-angle layer) try
/// [`SubgoalState::seen_route`] first, and layers with at most this many corner points
/// [`round_route`]: each bounds every subgoal (corner point) at each query, which on larger
/// graphs costs more than the sweeps it spares.
pub(crate) const MAX_SEEN_SUBGOALS: usize = 256;

/// How many subgoals [`SubgoalState::seen_route`] tries at most: those of least bound.
pub(crate) const SEEN_CANDIDATES: usize = 4;

/// [`SubgoalState::seen_route`] with [`SEEN_CANDIDATES`] stops when none of this many first
/// subgoals is seen from either end.
pub(crate) const SEEN_GIVE_UP_AFTER: usize = 1;

/// How many subgoals [`SubgoalState::seen_route`] tries at most where the graph has the lower
/// bound on the octile optimum (`optimum` module), whatever their straight-line bound: the
/// bound, not the octile distance, then decides whether the route is taken (any-angle routes
/// run a few percent below the octile optimum, the bound at most about `2 - sqrt 2` per bend).
/// Such graphs have the sight fans too (`sight` module), so most of these segment tests cost a
/// lookup. Measured on the seeds' open512-0 (callgrind, thousand instructions per query, seeds
/// 1-7), as `K / give-up`: 8 / 1 gave 99.9, 94.2, 26.6, 20.6, 44.2, 55.4, 65.6 (the first two
/// seeds' routes run round blocks across the diagonal, past every subgoal near the line);
/// 12 / 4 gives 93.2, 93.1, 25.5, 20.5, 43.6, 37.6, 48.5, the median length ratios the same
/// within 0.0003; 16 / 4 94.5, 91.7, 26.5, 21.5, 41.9, 39.6, 48.7; 16 / 8 49.2, 64.0, 26.5, 21.5,
/// 41.9, 39.6, 46.4, but the first two seeds' median length ratios rose from 0.961 to 0.968
/// and 0.966 (routes past the eighth subgoal, certified below the octile optimum but not the
/// shortest); 32 / 8 46.3, 59.9, 30.0, 25.1, 43.8, 43.9, 54.2.
pub(crate) const CERTIFIED_CANDIDATES: usize = 12;

/// [`SubgoalState::seen_route`] with [`CERTIFIED_CANDIDATES`] stops when none of this many
/// first subgoals is seen from either end.
pub(crate) const CERTIFIED_GIVE_UP_AFTER: usize = 4;

/// A route from the point `start` to the point `goal` (metres) round one corner point `q` of the
/// any-angle layer: the segment to `q` and the segment from it, both of which `seen(q,
/// from_start)` finds free, certainly no longer than `limit` cells. `q` is the first, by rising
/// `|start q| + |q goal|` (the route's length) and then id, of the [`ROUND_CANDIDATES`] corner
/// points of least length within `limit` where the route is taut, that is seen from both ends:
/// so the shortest such route over them. Taut at `q`: the start and the goal in the two
/// quadrants beside its corner, one in each, and the line between them passing on the side of
/// its occupied cell (else the route bends away from the obstacle and a shorter one passes
/// elsewhere). So the pull that follows has nothing to test. It is not always the shortest
/// route: one round a single corner can go round an obstacle the long way where a route over two
/// corners would be shorter (still within `limit`). Its returned length is in cells. `None` when
/// there is no such route, no layer, or more than [`MAX_SEEN_SUBGOALS`] corner points.
pub(crate) fn round_route(
    graph: &SubgoalGraph,
    grid: &crate::grid::OccupancyGrid,
    (start, goal): (Point2<f64>, Point2<f64>),
    limit: f64,
    mut seen: impl FnMut(u32, Point2<f64>, bool) -> bool,
) -> Option<(u32, f64)> {
    let corners = graph.corners.as_ref()?;
    let points = corners.corner_points();
    let cells = grid.width() * grid.height();
    if points.len() > MAX_SEEN_SUBGOALS || cells > ROUND_CELLS_PER_CORNER * points.len() {
        return None;
    }
    let per_m = 1.0 / grid.resolution_m();
    let first = graph.subgoal_count() as u32;
    // Taut at `q` (see above): `q` strictly inside the box of the start and the goal (then each
    // end is in a quadrant beside the corner exactly when its corner is turned across the line
    // between them: its away signs' product opposite to that of the line's direction), and the
    // line on the side of the occupied cell, which lies against the away signs from `q`. A few
    // comparisons and one cross product, before the square roots.
    let (x0, x1) = (start.x.min(goal.x), start.x.max(goal.x));
    let (y0, y1) = (start.y.min(goal.y), start.y.max(goal.y));
    let line = goal - start;
    let taut = |k: u8, q: Point2<f64>| {
        let (sx, sy) = crate::reduce::kind::away(k);
        ((sx > 0.0) == (sy > 0.0)) != (line.x * line.y > 0.0)
            && line.perp(&(q - start)) * line.perp(&nalgebra::Vector2::new(-sx, -sy)) < 0.0
    };
    let mut least = Least::<ROUND_CANDIDATES>::new();
    for (i, &q) in points.iter().enumerate() {
        if !(q.x > x0
            && q.x < x1
            && q.y > y0
            && q.y < y1
            && taut(corners.kind(first + i as u32), q))
        {
            continue;
        }
        let length = ((start - q).norm() + (q - goal).norm()) * per_m;
        if length <= limit {
            least.offer(length, i as u32);
        }
    }
    least.held().iter().find_map(|&(length, i)| {
        let q = points[i as usize];
        let v = first + i;
        (seen(v, q, true) && seen(v, q, false)).then_some((v, length))
    })
}

/// The `K` entries of least value offered so far, rising; of equal values the one offered first
/// comes first.
struct Least<const K: usize> {
    items: [(f64, u32); K],
    count: usize,
}

impl<const K: usize> Least<K> {
    fn new() -> Self {
        Least {
            items: [(f64::INFINITY, 0); K],
            count: 0,
        }
    }

    /// Keeps `(value, id)` if it is among the `K` least so far (mostly one comparison).
    #[inline]
    fn offer(&mut self, value: f64, id: u32) {
        if self.count == K && value >= self.items[K - 1].0 {
            return;
        }
        let mut i = self.count.min(K - 1);
        while i > 0 && self.items[i - 1].0 > value {
            self.items[i] = self.items[i - 1];
            i -= 1;
        }
        self.items[i] = (value, id);
        self.count = (self.count + 1).min(K);
    }

    /// The entries held, least first.
    fn held(&self) -> &[(f64, u32)] {
        &self.items[..self.count]
    }
}

/// How many corner points [`round_route`] tries at most: those of least route length. On the
/// movingai example's arena, measured before the turn condition (which made every count a
/// little lower), the query took 11.2 k instructions without the route, 9.3 k trying 2, 8.6 k
/// trying 4.
const ROUND_CANDIDATES: usize = 4;

/// [`round_route`] is tried only on maps with at most this many cells per corner point. Where
/// obstacles are sparser a long route crosses several of them and one corner seldom takes it:
/// on the bench's open512-0 (4 096 cells per corner point) the route was never found and its
/// tests took 4 % more instructions (the third seed's map: 10 %); on maze512-32-0 (about 1 000)
/// 6 % more. Arena has 37.
const ROUND_CELLS_PER_CORNER: usize = 256;

/// Outcome of one graph search.
pub(crate) enum SubgoalOutcome {
    /// The cells of the path, start first, in `out` (consecutive cells are joined by mask moves).
    Found,
    /// No path on the graph, or an edge could not be refined on the mask.
    NoPath,
    /// More than the budget of expansions.
    Budget,
}

/// The per-query state of the graph search, sized by the subgoal count (20 bytes per subgoal:
/// `g`, parent and stamp in a 16-byte slot, and room for a quarter of them on the open list, which grows past that
/// once if a query needs it).
#[derive(Debug, Clone, Default)]
pub(crate) struct SubgoalState {
    /// Per subgoal (and the start and the goal, last), in one place: one cache line per visit.
    slots: Vec<Slot>,
    generation: u32,
    /// With the front slot (most pushes here go below everything held).
    open: QuadHeap<true>,
    start_edges: Vec<u32>,
    /// The subgoals that reach the goal directly, with where their row of the distance table
    /// starts and their octile distance to the goal (for the table's heuristic; filled only
    /// with a table).
    goals: Vec<(u32, u32, f64)>,
    nodes: Vec<u32>,
    /// Per landmark, the bounds on its distance to the goal (see the `landmarks` module).
    lo: [f64; MAX_LANDMARKS],
    hi: [f64; MAX_LANDMARKS],
}

/// A subgoal's search state, 16 bytes.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    g: f64,
    parent: u32,
    /// `generation << 3 | seen << 2 | reaches the goal << 1 | closed`.
    stamp: u32,
}

const SEEN: u32 = 4;
const TO_GOAL: u32 = 2;
const CLOSED: u32 = 1;

impl SubgoalState {
    /// The bytes [`SubgoalState::ensure`] allocates for a graph of `subgoals`.
    pub fn bytes_for(subgoals: usize) -> usize {
        let n = subgoals + 2;
        n * (8 + 4 + 4) + Self::open_room(n) * 16 + 2 * 256 * 4 + 256 * 16
    }

    fn open_room(n: usize) -> usize {
        (n / 8).max(64)
    }

    pub fn ensure(&mut self, graph: &SubgoalGraph) {
        let n = graph.subgoal_count() + 2;
        if self.slots.len() != n {
            self.slots = vec![Slot::default(); n];
            self.generation = 0;
            self.open = QuadHeap::with_capacity(Self::open_room(n));
            self.start_edges = Vec::with_capacity(256);
            self.goals = Vec::with_capacity(256);
            self.nodes = Vec::with_capacity(256);
        }
    }

    pub fn bytes(&self) -> usize {
        self.slots.capacity() * std::mem::size_of::<Slot>()
            + self.open.capacity() * 16
            + (self.start_edges.capacity() + self.nodes.capacity()) * 4
            + self.goals.capacity() * std::mem::size_of::<(u32, u32, f64)>()
    }

    /// Removes the open-list entries that can no longer be expanded (their subgoal closed, or
    /// reached since with a smaller `g`), in place, so a full list need not grow; it grows only if
    /// that frees less than a quarter of it.
    fn drop_stale_entries(&mut self) {
        let slots = &self.slots;
        self.open.retain(|&key| {
            let (g, node) = open_entry(key);
            let s = slots[node as usize];
            s.stamp & CLOSED == 0 && g <= s.g as f32
        });
        if self.open.len() > self.open.capacity() / 4 * 3 {
            self.open.reserve(self.open.capacity());
        }
    }

    /// Whether `gv` improves subgoal (or goal) `v` in generation `gen`: then the goal mark to keep
    /// (`TO_GOAL` or 0), else `None`.
    #[inline]
    fn improves(&self, v: u32, gv: f64, gen: u32) -> Option<u32> {
        let slot = &self.slots[v as usize];
        let sv = slot.stamp;
        let current = sv >> 3 == gen;
        if current && sv & SEEN != 0 && gv >= slot.g {
            return None;
        }
        Some(if current { sv & TO_GOAL } else { 0 })
    }

    /// Puts `v` on the open list with `g = gv`, heuristic `h`, parent `u` and `stamp` (seen and
    /// open again, re-opened if it was closed).
    #[inline(always)]
    fn open_at(&mut self, v: u32, gv: f64, h: f64, u: u32, stamp: u32) {
        self.slots[v as usize] = Slot {
            g: gv,
            parent: u,
            stamp,
        };
        if self.open.len() == self.open.capacity() {
            self.drop_stale_entries();
        }
        self.open.push(open_key(gv + h, gv as f32, v));
    }

    fn next_generation(&mut self) {
        self.generation += 1;
        if self.generation >= 1 << 28 {
            self.slots.fill(Slot::default());
            self.generation = 1;
        }
        self.open.clear();
        self.start_edges.clear();
        self.goals.clear();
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
        if s == t {
            out.push(s);
            return SubgoalOutcome::Found;
        }
        let (s, t) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
        self.connect(index, graph, s, t);
        // Taken out for the search (no allocation), so its heuristic and the start's expansion
        // can read them.
        let goals = std::mem::take(&mut self.goals);
        let start_edges = std::mem::take(&mut self.start_edges);
        let lists = (&goals[..], &start_edges[..]);
        let outcome = if graph.table.is_some() {
            self.search::<true, false>(index, graph, s, t, lists, max_expansions, expansions, out)
        } else if graph.landmarks.count == MAX_LANDMARKS {
            self.search::<false, true>(index, graph, s, t, lists, max_expansions, expansions, out)
        } else {
            self.search::<false, false>(index, graph, s, t, lists, max_expansions, expansions, out)
        };
        self.goals = goals;
        self.start_edges = start_edges;
        outcome
    }

    /// The route from cell `s` to cell `t` (both in the mask, different) that the distance table
    /// gives: the shortest of the octile moves into the goal (where the start's sweep reaches it)
    /// and the routes start, subgoal `a`, the shortest path to subgoal `b`, goal, over the
    /// start's and the goal's direct-h-reachable subgoals (a shortest path leaves the start and
    /// enters the goal through them: the subgoal graphs' theorem). With the any-angle layer the
    /// table holds the layer's distances, else the graph's. `None` when there is neither route or
    /// no table. Ties go to the least [`CornerRoute::rank`], whatever order the sweeps find them
    /// in. No search: the table answers.
    ///
    /// Each sweep leaves out the cells through which no route can beat the best found so far
    /// (their octile distance from its end plus the straight line to the other end exceeds it),
    /// and every cell it would reach past them; the quadrants facing each other take turns, so
    /// that a first route comes early.
    pub fn table_route(
        &mut self,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        s: (usize, usize),
        t: (usize, usize),
    ) -> Option<CornerRoute> {
        let table = graph.table.as_ref()?;
        self.next_generation();
        let (s, t) = ((s.0 as i64, s.1 as i64), (t.0 as i64, t.1 as i64));
        if s == t {
            return None;
        }
        let best = Cell::new(f64::INFINITY);
        let mut pairing = Pairing {
            graph,
            table,
            s,
            t,
            goal: graph.subgoal_count() as u32 + 1,
            generation: self.generation,
            slots: &mut self.slots,
            starts: &mut self.start_edges,
            goals: &mut self.goals,
            best: &best,
            route: None,
        };
        // A route through cell `q` of `c`'s sweep is at least `octile(c, q)` plus the straight
        // line from `q` to the other end `o` (the table's distances are lengths of paths, less
        // their rounding): once that exceeds the best route found, `q` and every cell the sweep
        // reaches past it (the bound is monotone along it) are left out.
        let margin = table.margin;
        let within = |o: (i64, i64)| {
            let best = &best;
            move |q: (i64, i64), octile_from_end: f64| {
                let rest = best.get() + margin - octile_from_end;
                let (dx, dy) = ((q.0 - o.0) as f64, (q.1 - o.1) as f64);
                rest >= 0.0 && dx * dx + dy * dy <= rest * rest
            }
        };
        let (near_t, near_s) = (within(s), within(t));
        // Both cells and their straight runs first, then the quadrants facing each other, then
        // the start's other quadrants and the goal's: each bounded by the best route so far.
        let goal_stops = graph.stops(index, None);
        let start_stops = graph.stops(index, Some((t, pairing.goal)));
        if let Some(id) = graph.id_at(t.0, t.1) {
            pairing.add_goal(id);
        }
        if let Some(id) = graph.id_at(s.0, s.1) {
            pairing.add_start(id);
        }
        let from_t = goal_stops.cardinal_runs(t, &near_t, &mut |b| pairing.add_goal(b));
        let from_s = start_stops.cardinal_runs(s, &near_s, &mut |a| pairing.add_start(a));
        let (to_s, to_t) = (quadrants_facing(t, s), quadrants_facing(s, t));
        // The two quadrants facing each other take turns, a diagonal step each, so that the
        // first route (and with it the bound) comes as early as it can.
        let mut from_goal = Quadrant::new(t, &from_t, to_s[0]);
        let mut from_start = Quadrant::new(s, &from_s, to_t[0]);
        loop {
            let goal_on = goal_stops.step(&mut from_goal, &near_t, &mut |b| pairing.add_goal(b));
            let start_on =
                start_stops.step(&mut from_start, &near_s, &mut |a| pairing.add_start(a));
            if !(goal_on || start_on) {
                break;
            }
        }
        for &d in &to_t[1..] {
            start_stops.quadrant(s, &from_s, d, &near_s, &mut |a| pairing.add_start(a));
        }
        for &d in &to_s[1..] {
            goal_stops.quadrant(t, &from_t, d, &near_t, &mut |b| pairing.add_goal(b));
        }
        pairing.route
    }

    /// A route from the point `start` to the point `goal` (metres) of the form: the segment to
    /// subgoal `a`'s centre, the layer's path to subgoal `b`, the segment from `b`'s centre; the
    /// segments are those `seen(v, centre, from_start)` finds free (from the start to subgoal
    /// `v`'s centre, or from it to the goal). The shortest such route over the `K` subgoals of least
    /// straight-line bound `|start v| + |v goal|` (no route through `v` is shorter) within `cap`
    /// cells, taken rising until the bound passes the best route, and given up when none of the
    /// first `GIVE_UP` is seen from either end: on an open map only the few subgoals round the
    /// straight line cost segment tests, and a route round one obstacle is found without a
    /// sweep (`K` and `GIVE_UP`, the caller's choice: [`SEEN_CANDIDATES`] or
    /// [`CERTIFIED_CANDIDATES`] and theirs). Its length is the table's (up to its rounding
    /// margin), and the caller takes it only where it is certainly no longer than the octile
    /// optimum. `None` when there is no such route, no table, or more than [`MAX_SEEN_SUBGOALS`]
    /// subgoals.
    pub fn seen_route<const K: usize, const GIVE_UP: usize>(
        &mut self,
        graph: &SubgoalGraph,
        grid: &crate::grid::OccupancyGrid,
        (start, goal): (Point2<f64>, Point2<f64>),
        cap: f64,
        mut seen: impl FnMut(u32, Point2<f64>, bool) -> bool,
    ) -> Option<SeenRoute> {
        let (Some(table), Some(corners)) = (graph.table.as_ref(), graph.corners.as_ref()) else {
            return None;
        };
        let centres = corners.subgoal_points();
        if centres.len() > MAX_SEEN_SUBGOALS {
            return None;
        }
        self.next_generation();
        let per_m = 1.0 / grid.resolution_m();
        let cells = |p: Point2<f64>, q: Point2<f64>| (p - q).norm() * per_m;
        // The bounds first, in a loop with no branch, then the choice, which mostly compares one
        // bound and moves on.
        let mut bounds = [0.0_f64; MAX_SEEN_SUBGOALS];
        for (bound, &c) in bounds.iter_mut().zip(centres) {
            *bound = ((start - c).norm() + (c - goal).norm()) * per_m;
        }
        // The `K` subgoals of least bound, rising.
        let mut least = Least::<K>::new();
        for (v, &bound) in bounds[..centres.len()].iter().enumerate() {
            if bound <= cap {
                least.offer(bound, v as u32);
            }
        }
        let order = least.held();
        let (starts, goals) = (&mut self.start_edges, &mut self.goals);
        let mut best: Option<SeenRoute> = None;
        let offer = |best: &mut Option<SeenRoute>, a: u32, b: u32, ends: f64| {
            if let Some(d) = table.length(a, b) {
                let cells = ends + d;
                if best.is_none_or(|r| cells < r.cells || cells == r.cells && (a, b) < (r.a, r.b)) {
                    *best = Some(SeenRoute { a, b, cells });
                }
            }
        };
        for (i, &(bound, v)) in order.iter().enumerate() {
            // The subgoals nearest the straight line seen from neither end: more than one
            // obstacle is in the way, and a route short enough is unlikely.
            if best.is_some_and(|r| bound - table.margin > r.cells)
                || i == GIVE_UP && starts.is_empty() && goals.is_empty()
            {
                break;
            }
            let c = centres[v as usize];
            if seen(v, c, true) {
                starts.push(v);
                for &(b, _, b_to_goal) in goals.iter() {
                    offer(&mut best, v, b, cells(start, c) + b_to_goal);
                }
            }
            if seen(v, c, false) {
                let to_goal = cells(c, goal);
                goals.push((v, DistanceTable::tri(v as usize) as u32, to_goal));
                for &a in starts.iter() {
                    offer(&mut best, a, v, cells(start, centres[a as usize]) + to_goal);
                }
            }
        }
        best
    }

    /// Joins cells `s` and `t` (both in the mask) to the graph: the subgoals that reach the goal
    /// directly marked (with the landmark bounds through them, and listed in `goals` with a
    /// table), the start's direct-h-reachable subgoals (and the goal's id `n + 1` if it is one)
    /// in `start_edges`.
    fn connect(&mut self, index: &SearchIndex, graph: &SubgoalGraph, s: (i64, i64), t: (i64, i64)) {
        let goal = graph.subgoal_count() as u32 + 1;
        let gen = self.generation;
        let lm = &graph.landmarks;
        let count = lm.count;
        self.lo = [f64::NEG_INFINITY; MAX_LANDMARKS];
        self.hi = [f64::INFINITY; MAX_LANDMARKS];
        // Subgoals that reach the goal directly (the goal cell itself when it is a subgoal), and
        // the landmark bounds on the goal's distance through them.
        {
            let (slots, lo, hi) = (&mut self.slots, &mut self.lo, &mut self.hi);
            let goals = &mut self.goals;
            let table = graph.table.is_some();
            let mut mark = |v: u32| {
                let vi = v as usize;
                if slots[vi].stamp == gen << 3 | TO_GOAL {
                    return;
                }
                slots[vi].stamp = gen << 3 | TO_GOAL;
                let rec = graph.record(v);
                let to_goal = octile(graph.unpack(rec[0]), t);
                if table {
                    goals.push((v, DistanceTable::tri(vi) as u32, to_goal));
                }
                for l in 0..count {
                    let d = lm.decode(stored(&rec[1..], l));
                    if d.is_finite() {
                        lo[l] = lo[l].max(d - to_goal);
                        hi[l] = hi[l].min(d + to_goal);
                    }
                }
            };
            if let Some(id) = graph.id_at(t.0, t.1) {
                mark(id);
            }
            graph.stops(index, None).direct_h_reachable(t, &mut mark);
        }
        {
            let edges = &mut self.start_edges;
            if let Some(id) = graph.id_at(s.0, s.1) {
                edges.push(id);
            }
            graph
                .stops(index, Some((t, goal)))
                .direct_h_reachable(s, &mut |v| edges.push(v));
        }
    }

    /// The A* of [`SubgoalState::run`] once the goal's subgoals are marked and the start's
    /// edges found; `TABLE`: the graph has the distance table (the heuristic's two kinds are
    /// compiled apart, so a relaxation tests neither which one nor whether a table is there);
    /// `FULL`: the graph has all [`MAX_LANDMARKS`] landmarks (a fixed kernel over all of them).
    #[allow(clippy::too_many_arguments)]
    fn search<const TABLE: bool, const FULL: bool>(
        &mut self,
        index: &SearchIndex,
        graph: &SubgoalGraph,
        s: (i64, i64),
        t: (i64, i64),
        (goals, start_edges): (&[(u32, u32, f64)], &[u32]),
        max_expansions: u64,
        expansions: &mut u64,
        out: &mut Vec<(usize, usize)>,
    ) -> SubgoalOutcome {
        let n = graph.subgoal_count() as u32;
        let (start, goal) = (n, n + 1);
        let gen = self.generation;
        let lm = &graph.landmarks;
        let count = lm.count;
        // The landmarks that reach the goal (both bounds finite; the others bound nothing), with
        // their bounds lowered by the rounding margin: once, not per evaluation.
        let mut active = [(0usize, 0.0f64, 0.0f64); MAX_LANDMARKS];
        let mut active_count = 0;
        for l in 0..count {
            if self.lo[l].is_finite() && self.hi[l].is_finite() {
                active[active_count] = (l, self.lo[l] - lm.margin, self.hi[l] + lm.margin);
                active_count += 1;
            }
        }
        let active = &active[..active_count];
        // The same bounds laid out per landmark for the eight-landmark kernel (`FULL`): a
        // landmark that does not reach the goal bounds nothing (`-inf` both ways), and only the
        // ones that reach it make an unreached subgoal hopeless (`reach`).
        let mut lo8 = [f64::NEG_INFINITY; MAX_LANDMARKS];
        let mut hi8 = [f64::INFINITY; MAX_LANDMARKS];
        let mut reach = [false; MAX_LANDMARKS];
        for &(l, lo, hi) in active {
            (lo8[l], hi8[l], reach[l]) = (lo, hi, true);
        }
        let quantum8 = lm.quantum;
        // The table's entries and scale, loaded once (not per goal subgoal in the loop below).
        let (dist, quantum, margin) = graph
            .table
            .as_ref()
            .map_or((&[][..], 1.0, 0.0), |t| (&t.dist[..], t.quantum, t.margin));
        // The heuristic of subgoal `v` (not the start or the goal) at `pv`: octile distance
        // raised by the landmark bounds; infinite when a landmark reaches the goal and not `v`
        // (then `v` cannot reach it either). `row`: the subgoal's landmark distances (two `u16`
        // per word).
        let heuristic = |v: u32, pv: (i64, i64), row: &[u32]| -> f64 {
            let h = octile(pv, t);
            if TABLE {
                // The goal's distance through the subgoals that reach it; infinite (not
                // entered) when `v` reaches none of them.
                // The pair's entry is in the row of the larger id.
                let tri_v = DistanceTable::tri(v as usize);
                let mut best = f64::INFINITY;
                for &(c, tri_c, to_goal) in goals {
                    let at = if c <= v {
                        tri_v + c as usize
                    } else {
                        tri_c as usize + v as usize
                    };
                    let q = dist[at];
                    // Finite terms and an infinite start: no NaN, so a plain comparison is `min`.
                    let through = f64::from(q) * quantum + to_goal;
                    if q != UNREACHED && through < best {
                        best = through;
                    }
                }
                let bound = best - margin;
                return if bound > h { bound } else { h };
            }
            if FULL {
                return match row.first_chunk() {
                    Some(words) => eight_landmark_bound(h, words, &lo8, &hi8, &reach, quantum8),
                    None => f64::INFINITY,
                };
            }
            landmark_bound(h, row, active, lm.quantum)
        };
        self.slots[start as usize] = Slot {
            g: 0.0,
            parent: u32::MAX,
            stamp: gen << 3 | SEEN,
        };
        self.open.push(open_key(octile(s, t), 0.0, start));
        while let Some(top) = self.open.pop() {
            let (top_g, u) = open_entry(top);
            let ui = u as usize;
            let Slot {
                g: gu,
                parent: pu_id,
                stamp: su,
            } = self.slots[ui];
            if su & CLOSED != 0 || top_g > gu as f32 {
                continue;
            }
            self.slots[ui].stamp = su | CLOSED;
            *expansions += 1;
            if *expansions > max_expansions {
                return SubgoalOutcome::Budget;
            }
            if u == goal {
                return self.refine(index, graph, start, goal, s, t, out);
            }
            let pu = if u == start { s } else { graph.coords(u) };
            // Subgoal `v` reached from `u`: its record gives its coordinates and its landmark
            // distances (one load); its heuristic is evaluated only if that improves it.
            let subgoal = |this: &mut Self, v: u32| {
                let rec = graph.record(v);
                let pv = graph.unpack(rec[0]);
                let gv = gu + octile(pu, pv);
                let Some(keep) = this.improves(v, gv, gen) else {
                    return;
                };
                let h = heuristic(v, pv, &rec[1..]);
                if h == f64::INFINITY {
                    return;
                }
                this.open_at(v, gv, h, u, gen << 3 | SEEN | keep);
            };
            // The goal reached from `u` (heuristic 0).
            let into_goal = |this: &mut Self| {
                let gv = gu + octile(pu, t);
                if let Some(keep) = this.improves(goal, gv, gen) {
                    this.open_at(goal, gv, 0.0, u, gen << 3 | SEEN | keep);
                }
            };
            // The start's edges are its sweep's stops (the goal among them if it reaches it);
            // a subgoal's are its graph edges, and the goal if it reaches it directly.
            let edges = if u == start {
                start_edges
            } else {
                if su & TO_GOAL != 0 {
                    into_goal(self);
                }
                &graph.targets[graph.offsets[ui] as usize..graph.offsets[ui + 1] as usize]
            };
            for &v in edges {
                // The edge back to the parent never improves it (its `g` is smaller by the
                // edge's positive length), so it is not relaxed.
                if v == goal {
                    into_goal(self);
                } else if v != pu_id {
                    subgoal(self, v);
                }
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
            v = self.slots[v as usize].parent;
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
            let (u, v) = (self.nodes[i], self.nodes[i - 1]);
            let (a, b) = (at(u), at(v));
            // Which sequence is legal is known without walking it, except into the goal: an
            // edge from the start comes from its sweep (diagonal first), a graph edge has its
            // bit. Into the goal the goal's sweep proves straight first legal, and diagonal first
            // is preferred where it is legal too (so the path does not depend on this shortcut).
            let diagonal = if u == start {
                true
            } else if v == goal {
                into_goal_diagonal_first(index, a, b)
            } else {
                match graph.edge_is_diagonal_first(u, v) {
                    Some(d) => d,
                    None => return SubgoalOutcome::NoPath,
                }
            };
            // Straight first into the goal needs no walk: it is the goal sweep's diagonal-first
            // sequence reversed (`u` is marked only by that sweep).
            let mid = split(a, b, diagonal);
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

/// The four diagonals, the one facing from `c` towards `o` first (either, where `o` is level with
/// `c`), then the two beside it, then the opposite one.
fn quadrants_facing(c: (i64, i64), o: (i64, i64)) -> [(i64, i64); 4] {
    let d = (
        if o.0 >= c.0 { 1 } else { -1 },
        if o.1 >= c.1 { 1 } else { -1 },
    );
    [d, (-d.0, d.1), (d.0, -d.1), (-d.0, -d.1)]
}

/// The table's route being found ([`SubgoalState::table_route`]): the start's and the goal's
/// direct-h-reachable subgoals seen so far, each new one paired with every one of the other
/// side's, and the best route yet.
struct Pairing<'a> {
    graph: &'a SubgoalGraph,
    table: &'a DistanceTable,
    s: (i64, i64),
    t: (i64, i64),
    /// The goal's id (as the start's sweep reports it).
    goal: u32,
    generation: u32,
    /// Marks who is listed: `SEEN` on the start's side, `TO_GOAL` on the goal's.
    slots: &'a mut [Slot],
    starts: &'a mut Vec<u32>,
    /// As in [`SubgoalState`]: id, where its table row starts, octile distance to the goal.
    goals: &'a mut Vec<(u32, u32, f64)>,
    /// The best route's length (read by the sweeps' bounds).
    best: &'a Cell<f64>,
    route: Option<CornerRoute>,
}

impl Pairing<'_> {
    /// Whether `v` was not yet listed on the side `flag` names (and marks it).
    fn first_time(&mut self, v: u32, flag: u32) -> bool {
        let slot = &mut self.slots[v as usize];
        let held = if slot.stamp >> 3 == self.generation {
            slot.stamp & 7
        } else {
            0
        };
        slot.stamp = self.generation << 3 | held | flag;
        held & flag == 0
    }

    /// Takes `route` if it is shorter than the best, or as short and first in [`CornerRoute::rank`]
    /// (so the choice does not depend on the order the sweeps find routes in).
    fn offer(&mut self, cost: f64, route: CornerRoute) {
        let best = self.best.get();
        if cost < best || cost == best && self.route.is_some_and(|r| route.rank() < r.rank()) {
            self.best.set(cost);
            self.route = Some(route);
        }
    }

    /// A stop of the start's sweep: the goal (the moves into it) or a subgoal.
    fn add_start(&mut self, a: u32) {
        if a == self.goal {
            self.offer(octile(self.s, self.t), CornerRoute::Direct);
            return;
        }
        if !self.first_time(a, SEEN) {
            return;
        }
        self.starts.push(a);
        let from_start = octile(self.s, self.graph.coords(a));
        for i in 0..self.goals.len() {
            let (b, _, to_goal) = self.goals[i];
            if let Some(d) = self.table.length(a, b) {
                self.offer(from_start + d + to_goal, CornerRoute::Through(a, b));
            }
        }
    }

    /// A stop of the goal's sweep (or the goal's own cell).
    fn add_goal(&mut self, b: u32) {
        if !self.first_time(b, TO_GOAL) {
            return;
        }
        let to_goal = octile(self.graph.coords(b), self.t);
        let tri_b = DistanceTable::tri(b as usize);
        self.goals.push((b, tri_b as u32, to_goal));
        for i in 0..self.starts.len() {
            let a = self.starts[i];
            let from_start = octile(self.s, self.graph.coords(a));
            if let Some(d) = self.table.length(a, b) {
                self.offer(from_start + d + to_goal, CornerRoute::Through(a, b));
            }
        }
    }
}

/// The cell where an octile move sequence from `a` to `b` turns: after the diagonal moves
/// (`diagonal`) or after the straight ones.
#[inline]
pub(super) fn split(a: (i64, i64), b: (i64, i64), diagonal: bool) -> (i64, i64) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let diag = dx.abs().min(dy.abs());
    let (sx, sy) = (dx.signum(), dy.signum());
    if diagonal {
        (a.0 + diag * sx, a.1 + diag * sy)
    } else if dx.abs() > dy.abs() {
        (b.0 - diag * sx, a.1)
    } else {
        (a.0, b.1 - diag * sy)
    }
}

/// Whether the moves from subgoal `a` into the goal `t` (marked by the goal's sweep, which proves
/// straight first legal) take their diagonal moves first: where that is legal too, so the path
/// does not depend on the shortcut. With one kind of move the two orders are the same sequence.
pub(super) fn into_goal_diagonal_first(index: &SearchIndex, a: (i64, i64), t: (i64, i64)) -> bool {
    let (dx, dy) = ((t.0 - a.0).abs(), (t.1 - a.1).abs());
    dx == 0 || dy == 0 || dx == dy || diagonal_first(index, a, t).is_some()
}

/// The octile move sequence from `a` to `b` with its diagonal moves first, walked on the mask:
/// its turning cell when every move is legal.
pub(super) fn diagonal_first(
    index: &SearchIndex,
    a: (i64, i64),
    b: (i64, i64),
) -> Option<(i64, i64)> {
    sequence(index, a, b, true)
}

fn sequence(
    index: &SearchIndex,
    a: (i64, i64),
    b: (i64, i64),
    diagonal: bool,
) -> Option<(i64, i64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let diag = dx.abs().min(dy.abs());
    let (sx, sy) = (dx.signum(), dy.signum());
    let straight = if dx.abs() > dy.abs() {
        (sx, 0)
    } else {
        (0, sy)
    };
    let rest = dx.abs().max(dy.abs()) - diag;
    let mid = split(a, b, diagonal);
    if diagonal {
        walk(index, a, (sx, sy), diag)?;
        walk(index, mid, straight, rest)?;
    } else {
        walk(index, a, straight, rest)?;
        walk(index, mid, (sx, sy), diag)?;
    }
    Some(mid)
}

/// The heuristic `h` raised by the bounds of the landmarks in `active` (index, lowered `lo`,
/// raised `hi`: those that reach the goal; the others raise nothing) for a subgoal whose
/// record's landmark words are `row`: infinite when one of them does not reach the subgoal (then
/// it cannot reach the goal either). Both bounds finite and the distance finite, so no NaN and a
/// plain comparison is `max`.
#[inline]
fn landmark_bound(mut h: f64, row: &[u32], active: &[(usize, f64, f64)], quantum: f64) -> f64 {
    for &(l, lo, hi) in active {
        let q = stored(row, l);
        if q == UNREACHED {
            return f64::INFINITY;
        }
        let d = f64::from(q) * quantum;
        let (below, above) = (lo - d, d - hi);
        if below > h {
            h = below;
        }
        if above > h {
            h = above;
        }
    }
    h
}

/// The heuristic `h` raised by the bounds of all [`MAX_LANDMARKS`] landmarks of a subgoal whose
/// record's landmark words are `words`: `max(h, lo[l] - d_l, d_l - hi[l])` over the landmarks,
/// `d_l` the decoded distance; infinite when a landmark with `reach[l]` does not reach the
/// subgoal. A landmark that bounds nothing has `lo[l] = -inf` and `hi[l] = inf` (then its terms
/// are `-inf`), so this is the maximum of the per-landmark loop bit for bit (a maximum does not
/// depend on the order), without a branch per landmark: the terms pair up in two running
/// maxima (even and odd landmarks), which compile to packed instructions.
#[inline]
fn eight_landmark_bound(
    h: f64,
    words: &[u32; MAX_LANDMARKS / 2],
    lo: &[f64; MAX_LANDMARKS],
    hi: &[f64; MAX_LANDMARKS],
    reach: &[bool; MAX_LANDMARKS],
    quantum: f64,
) -> f64 {
    let mut unreached = false;
    // Landmark `l` stored as `q` raises the running maximum `best`.
    let mut raise = |best: f64, l: usize, q: u16| {
        unreached |= (q == UNREACHED) & reach[l];
        let d = f64::from(q) * quantum;
        let below = lo[l] - d;
        let best = if below > best { below } else { best };
        let above = d - hi[l];
        if above > best {
            above
        } else {
            best
        }
    };
    let mut best = [h; 2];
    for (w, &word) in words.iter().enumerate() {
        best[0] = raise(best[0], 2 * w, word as u16);
        best[1] = raise(best[1], 2 * w + 1, (word >> 16) as u16);
    }
    if unreached {
        f64::INFINITY
    } else if best[1] > best[0] {
        best[1]
    } else {
        best[0]
    }
}

/// Landmark `l`'s stored distance in a record's landmark words (two per word, low half first).
#[inline]
fn stored(row: &[u32], l: usize) -> u16 {
    (row[l >> 1] >> ((l & 1) * 16)) as u16
}

/// `steps` legal moves from `a` along `d` on the mask: the end cell, or `None`.
pub(super) fn walk(
    index: &SearchIndex,
    a: (i64, i64),
    d: (i64, i64),
    steps: i64,
) -> Option<(i64, i64)> {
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

    /// The eight-landmark kernel against the per-landmark loop, bit for bit: random stored
    /// distances (some unreached), random subsets of landmarks that reach the goal (the others
    /// `-inf` / `inf` in the kernel), starting heuristics below and above the bounds.
    #[test]
    fn eight_landmark_kernel_matches_the_loop() {
        let mut next = crate::test_rng::xorshift(0x8e1);
        let quantum = 0.0123;
        let (mut raised, mut infinite) = (0, 0);
        for _ in 0..20_000 {
            let mut words = [0u32; MAX_LANDMARKS / 2];
            for w in &mut words {
                let mut half = || {
                    if next() % 9 == 0 {
                        UNREACHED
                    } else {
                        (next() % 60_000) as u16
                    }
                };
                *w = u32::from(half()) | u32::from(half()) << 16;
            }
            let mut active = Vec::new();
            let (mut lo, mut hi) = ([f64::NEG_INFINITY; 8], [f64::INFINITY; 8]);
            let mut reach = [false; 8];
            for l in 0..MAX_LANDMARKS {
                if next() % 3 != 0 {
                    let a = (next() % 700_000) as f64 / 1000.0;
                    let b = a + (next() % 50_000) as f64 / 1000.0;
                    active.push((l, a, b));
                    (lo[l], hi[l], reach[l]) = (a, b, true);
                }
            }
            let h = (next() % 400_000) as f64 / 1000.0;
            let want = landmark_bound(h, &words, &active, quantum);
            let got = eight_landmark_bound(h, &words, &lo, &hi, &reach, quantum);
            assert_eq!(got.to_bits(), want.to_bits(), "{words:?} {active:?} {h}");
            raised += usize::from(want.is_finite() && want > h);
            infinite += usize::from(want.is_infinite());
        }
        // Both outcomes (raised, unreached) are exercised.
        assert!(raised > 1000 && infinite > 1000, "{raised} {infinite}");
    }
}
