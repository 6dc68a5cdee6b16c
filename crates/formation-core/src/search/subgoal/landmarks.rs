//! Landmark (differential) heuristics on the subgoal graph (ALT: Goldberg and Harrelson 2005):
//! graph distances from a few far-apart subgoals, stored as `u16` multiples of a per-graph
//! quantum (half the bytes of `f32`, so twice the landmarks in the same memory), give lower
//! bounds on the distance to the goal through the triangle inequality.
//!
//! For a landmark `L` and a goal `t`, `lo <= d(L, t) <= hi` with `lo = max(d(L, c) - oct(c, t))`
//! and `hi = min(d(L, c) + oct(c, t))` over the subgoals `c` direct-h-reachable from `t` (their
//! grid distance to `t` is the octile distance). Then `d(v, t) >= lo - d(L, v)` and
//! `d(v, t) >= d(L, v) - hi`. Graph distances are grid distances (the subgoal graph keeps them),
//! so the bounds are admissible; stored rounded to the quantum, each term is lowered by a margin
//! that covers the rounding (one quantum), and the query re-opens a closed subgoal when it finds a shorter way to it, so
//! the search stays optimal although the rounded bounds are not exactly consistent.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Most landmarks a graph keeps.
pub(super) const MAX_LANDMARKS: usize = 8;

/// The stored value of a subgoal a landmark does not reach.
pub(super) const UNREACHED: u16 = u16::MAX;

#[derive(Debug, Clone, Default)]
pub(super) struct Landmarks {
    /// Landmarks per subgoal.
    pub count: usize,
    /// `dist[v * count + l]`: graph distance from landmark `l` to subgoal `v` in quanta, rounded
    /// to nearest ([`UNREACHED`] when not connected). Moved into the graph's per-subgoal records
    /// once built (then empty).
    pub dist: Vec<u16>,
    /// The length of one unit of `dist`.
    pub quantum: f64,
    /// What each bound is lowered by: at least twice the largest rounding error of a distance.
    pub margin: f64,
}

/// A Dijkstra queue entry: distance and subgoal, popped smallest distance first.
#[derive(PartialEq)]
pub(super) struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl Landmarks {
    /// `count` landmarks chosen farthest-first in the largest connected component (each the
    /// subgoal farthest from those before, the first the farthest from a member), with their
    /// distances to every subgoal.
    pub fn build(
        n: usize,
        count: usize,
        offsets: &[u32],
        targets: &[u32],
        cost: &impl Fn(u32, u32) -> f64,
    ) -> Self {
        let count = count.min(MAX_LANDMARKS).min(n);
        if count == 0 {
            return Landmarks::default();
        }
        let mut dist = vec![0.0f64; n];
        let mut nearest = vec![f64::INFINITY; n];
        let mut heap = BinaryHeap::new();
        let mut exact = vec![0.0f64; n * count];
        let run = |source: u32, dist: &mut [f64], heap: &mut BinaryHeap<Item>| {
            dijkstra(offsets, targets, cost, source, dist, heap)
        };
        let farthest = |d: &[f64]| {
            (0..n)
                .filter(|&v| d[v].is_finite())
                .max_by(|&a, &b| d[a].total_cmp(&d[b]).then(b.cmp(&a)))
                .unwrap_or(0) as u32
        };
        run(
            largest_component_member(n, offsets, targets),
            &mut dist,
            &mut heap,
        );
        let mut next = farthest(&dist);
        let mut largest = 0.0f64;
        for l in 0..count {
            run(next, &mut dist, &mut heap);
            for v in 0..n {
                exact[v * count + l] = dist[v];
                if dist[v].is_finite() {
                    largest = largest.max(dist[v]);
                    nearest[v] = nearest[v].min(dist[v]);
                }
            }
            next = farthest(&nearest);
        }
        let quantum = super::table::quantum_for(largest);
        let dist = exact
            .iter()
            .map(|&d| {
                if d.is_finite() {
                    ((d / quantum).round() as u16).min(UNREACHED - 1)
                } else {
                    UNREACHED
                }
            })
            .collect();
        Landmarks {
            count,
            dist,
            quantum,
            // Rounding to nearest errs by at most half a quantum; two values meet in each bound,
            // and a little more covers the f64 arithmetic.
            margin: 1.001 * quantum + 1e-9,
        }
    }

    pub fn bytes(&self) -> usize {
        self.dist.capacity() * 2
    }

    /// The distance a stored value stands for (infinite for [`UNREACHED`]).
    #[inline]
    pub fn decode(&self, q: u16) -> f64 {
        if q == UNREACHED {
            f64::INFINITY
        } else {
            f64::from(q) * self.quantum
        }
    }
}

/// Dijkstra on the graph (`offsets`, `targets`, `cost`) from `source`: the distance of every
/// subgoal into `dist` (infinite if unreached).
pub(super) fn dijkstra(
    offsets: &[u32],
    targets: &[u32],
    cost: &impl Fn(u32, u32) -> f64,
    source: u32,
    dist: &mut [f64],
    heap: &mut BinaryHeap<Item>,
) {
    dist.fill(f64::INFINITY);
    dist[source as usize] = 0.0;
    heap.clear();
    heap.push(Item(0.0, source));
    while let Some(Item(d, u)) = heap.pop() {
        if d > dist[u as usize] {
            continue;
        }
        let (a, b) = (
            offsets[u as usize] as usize,
            offsets[u as usize + 1] as usize,
        );
        for &v in &targets[a..b] {
            let dv = d + cost(u, v);
            if dv < dist[v as usize] {
                dist[v as usize] = dv;
                heap.push(Item(dv, v));
            }
        }
    }
}

/// A subgoal of the connected component with the most subgoals (the first such, by id).
fn largest_component_member(n: usize, offsets: &[u32], targets: &[u32]) -> u32 {
    let mut component = vec![u32::MAX; n];
    let mut stack = Vec::new();
    let (mut best, mut best_size) = (0u32, 0usize);
    for root in 0..n as u32 {
        if component[root as usize] != u32::MAX {
            continue;
        }
        component[root as usize] = root;
        stack.push(root);
        let mut size = 0;
        while let Some(u) = stack.pop() {
            size += 1;
            let (a, b) = (
                offsets[u as usize] as usize,
                offsets[u as usize + 1] as usize,
            );
            for &v in &targets[a..b] {
                if component[v as usize] == u32::MAX {
                    component[v as usize] = root;
                    stack.push(v);
                }
            }
        }
        if size > best_size {
            (best, best_size) = (root, size);
        }
    }
    best
}
