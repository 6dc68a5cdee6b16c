//! The exact heuristic of a small subgoal graph: the graph distance between every pair of
//! subgoals (or, once the graph has its any-angle layer, the layer's distance, at most the
//! graph's: see the `corners` module), as `u16` multiples of a per-graph quantum (like the landmarks' distances, see the
//! `landmarks` module; DESIGN.md section 12). The graph is undirected, so only the lower
//! triangle is stored (half the bytes: more graphs fit the memory budget).
//!
//! The distance from subgoal `v` to a goal `t` is `min(d(v, c) + oct(c, t))` over the subgoals
//! `c` direct-h-reachable from `t` (a shortest path into `t` enters it from one of them, by the
//! subgoal graphs' theorem), so with all pairs stored the query's heuristic is that distance,
//! lowered by a margin for the rounding. A* then expands little beyond the subgoals of a shortest
//! path; where no such `c` is reachable from `v`, `v` cannot reach the goal and is not entered.

use super::landmarks::{dijkstra, Item, UNREACHED};
use std::collections::BinaryHeap;

/// Graphs with more subgoals get landmarks instead (prepare time grows with the square).
pub(super) const MAX_TABLE_SUBGOALS: usize = 2048;

/// All-pairs graph distances of a subgoal graph.
#[derive(Debug, Clone, Default)]
pub(super) struct DistanceTable {
    /// `dist[tri(v) + c]` for `c <= v` ([`DistanceTable::tri`]): graph (or layer) distance
    /// between `v` and `c` in quanta, rounded to nearest ([`UNREACHED`] when not connected).
    pub dist: Vec<u16>,
    /// The length of one unit of `dist`.
    pub quantum: f64,
    /// What the heuristic is lowered by: more than the largest rounding error of a distance.
    pub margin: f64,
}

/// The quantum of `u16` distances up to `largest` (every finite value below [`UNREACHED`]).
pub(super) fn quantum_for(largest: f64) -> f64 {
    if largest > 0.0 {
        largest / f64::from(UNREACHED - 1)
    } else {
        1.0
    }
}

impl DistanceTable {
    /// Bytes the table of a graph of `n` subgoals holds.
    pub fn bytes_for(n: usize) -> usize {
        Self::tri(n) * 2
    }

    /// Where row `v` (its entries `c <= v`) starts in `dist`.
    #[inline]
    pub fn tri(v: usize) -> usize {
        v * (v + 1) / 2
    }

    /// The entry of the pair `u`, `v` (in the row of the larger id), in quanta.
    #[inline]
    pub fn entry(&self, u: u32, v: u32) -> u16 {
        let (hi, lo) = (u.max(v) as usize, u.min(v) as usize);
        self.dist[Self::tri(hi) + lo]
    }

    /// The distance between `u` and `v` the table holds, `None` when they are not connected.
    #[inline]
    pub fn length(&self, u: u32, v: u32) -> Option<f64> {
        let q = self.entry(u, v);
        (q != UNREACHED).then(|| f64::from(q) * self.quantum)
    }

    /// Distances by one Dijkstra per subgoal on the graph (`offsets`, `targets`, `cost`).
    pub fn build(
        n: usize,
        offsets: &[u32],
        targets: &[u32],
        cost: &impl Fn(u32, u32) -> f64,
    ) -> Self {
        let mut row = vec![f64::INFINITY; n];
        let mut heap: BinaryHeap<Item> = BinaryHeap::new();
        // The quantum from a bound on every distance: within a component, twice the farthest
        // distance from one member (triangle inequality).
        let mut bound = 0.0f64;
        let mut seen = vec![false; n];
        for root in 0..n {
            if seen[root] {
                continue;
            }
            dijkstra(offsets, targets, cost, root as u32, &mut row, &mut heap);
            for (v, &d) in row.iter().enumerate() {
                if d.is_finite() {
                    seen[v] = true;
                    bound = bound.max(2.0 * d);
                }
            }
        }
        let quantum = quantum_for(bound);
        let mut dist = Vec::with_capacity(Self::tri(n));
        for source in 0..n {
            dijkstra(offsets, targets, cost, source as u32, &mut row, &mut heap);
            dist.extend(row[..=source].iter().map(|&d| {
                if d.is_finite() {
                    ((d / quantum).round() as u16).min(UNREACHED - 1)
                } else {
                    UNREACHED
                }
            }));
        }
        DistanceTable {
            dist,
            quantum,
            // Rounding to nearest errs by at most half a quantum; a little more covers the f64
            // arithmetic.
            margin: 0.501 * quantum + 1e-9,
        }
    }

    pub fn bytes(&self) -> usize {
        self.dist.capacity() * 2
    }
}
