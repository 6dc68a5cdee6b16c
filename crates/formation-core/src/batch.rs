//! Batch planning over a thread pool (DESIGN.md section 12, "Batch and cluster").
//!
//! Routes are independent, so a batch is a map over them on a [rayon] pool with an explicit thread
//! count. Every pool thread owns its workspaces (created once per batch, reused by every route the
//! thread takes), every route's outcome stays with it (`Ok` or its [`PlanError`]), and the results
//! come back in input order. Each route is computed exactly as a one-by-one call would compute it,
//! so a batch is bit-for-bit identical to a loop, whatever the thread count
//! (`tests/batch.rs` checks it).
//!
//! ```
//! use formation_core::batch::search_batch;
//! use formation_core::prelude::*;
//! use nalgebra::Point2;
//! let grid = OccupancyGrid::new(20, 10, 0.5, Point2::origin(), &[false; 200]).unwrap();
//! let map = ObstacleMap::new(&grid);
//! let queries = [
//!     (Point2::new(0.5, 0.5), Point2::new(9.5, 4.5)),
//!     (Point2::new(0.5, 0.5), Point2::new(99.0, 4.5)), // outside the map
//! ];
//! let out = search_batch(&map, &queries, &SearchOptions::default(), true, 2).unwrap();
//! assert_eq!(out[0].as_ref().unwrap().path.len(), 2); // open map: one segment
//! assert!(matches!(out[1], Err(PlanError::OutsideMap { .. })));
//! ```

use crate::error::PlanError;
use crate::formation::{
    plan_formation_in, Formation, FormationOptions, FormationPlan, FormationWorkspace,
};
use crate::obstacles::ObstacleMap;
use crate::plan::RouteEnd;
use crate::search::{search, SearchOptions, SearchStats, SearchWorkspace};
use nalgebra::Point2;
use rayon::prelude::*;
use std::sync::Mutex;

/// One route of a formation batch: the reference point's start and goal (a `Pose`, or a
/// [`RouteEnd`] whose heading may be left to the path).
pub type Route = (RouteEnd, RouteEnd);

/// One query of a search batch: start and goal points, metres.
pub type Query = (Point2<f64>, Point2<f64>);

/// The result of one query of [`search_batch`].
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// Way-points, start first and goal last, metres (after Algorithm 1 if the batch reduces).
    pub path: Vec<Point2<f64>>,
    /// The search statistics.
    pub stats: SearchStats,
}

/// Plans `formation` along every route on a pool of `threads` threads; entry `i` is what
/// [`crate::formation::plan_formation`]`(map, formation, routes[i].0, routes[i].1, opts)` returns.
/// Routes may be given as `(Pose, Pose)` or as [`Route`]s.
///
/// Errors (of the batch as a whole): [`PlanError::BatchThreads`] when `threads` is 0 or the
/// operating system refuses to start the threads. A route's own error is its entry.
pub fn plan_batch<E: Into<RouteEnd> + Copy + Sync>(
    map: &ObstacleMap,
    formation: &Formation,
    routes: &[(E, E)],
    opts: &FormationOptions,
    threads: usize,
) -> Result<Vec<Result<FormationPlan, PlanError>>, PlanError> {
    let (w, h) = (map.grid().width(), map.grid().height());
    run_on_pool(
        threads,
        routes.len(),
        || FormationWorkspace::new(w, h),
        |ws: &mut FormationWorkspace, i| {
            let (start, goal) = routes[i];
            plan_formation_in(ws, map, formation, start, goal, opts)
        },
    )
}

/// Runs the loose A* ([`search`]) for every query on a pool of `threads` threads, each with its
/// own [`SearchWorkspace`], and with `reduce` also Algorithm 1 ([`SearchWorkspace::reduce_path`]
/// at `opts.clearance_m`). Entry `i` is the outcome of query `i`.
///
/// Errors (of the batch as a whole): [`PlanError::BatchThreads`]; the errors of
/// [`SearchWorkspace::new`] for the map's size. A query's own error is its entry.
pub fn search_batch(
    map: &ObstacleMap,
    queries: &[Query],
    opts: &SearchOptions,
    reduce: bool,
    threads: usize,
) -> Result<Vec<Result<SearchResult, PlanError>>, PlanError> {
    let (w, h) = (map.grid().width(), map.grid().height());
    run_on_pool(
        threads,
        queries.len(),
        || SearchWorkspace::new(w, h),
        |ws: &mut SearchWorkspace, i| {
            let (start, goal) = queries[i];
            let stats = search(ws, map, start, goal, opts)?;
            if reduce {
                ws.reduce_path(map, opts.clearance_m)?;
            }
            Ok(SearchResult {
                path: ws.path().to_vec(),
                stats,
            })
        },
    )
}

/// Maps `job` over `0..n` on a new pool of `threads` threads, each thread with its own state made
/// by `make_state` before any job runs; the outputs in index order.
fn run_on_pool<S: Send, T: Send>(
    threads: usize,
    n: usize,
    make_state: impl Fn() -> Result<S, PlanError>,
    job: impl Fn(&mut S, usize) -> T + Sync,
) -> Result<Vec<T>, PlanError> {
    if threads == 0 {
        return Err(PlanError::BatchThreads {
            threads,
            reason: "the thread count must be at least 1".into(),
        });
    }
    let states: Vec<Mutex<S>> = (0..threads)
        .map(|_| make_state().map(Mutex::new))
        .collect::<Result<_, _>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PlanError::BatchThreads {
            threads,
            reason: e.to_string(),
        })?;
    Ok(pool.install(|| {
        (0..n)
            .into_par_iter()
            // One route per task: routes differ a lot in cost, so let work stealing balance them.
            .with_max_len(1)
            .map(|i| {
                // Each pool thread takes only its own slot, so the lock is never contended; it is
                // there because the slots are shared with the pool by reference.
                let slot = rayon::current_thread_index().unwrap_or(0) % threads;
                let mut state = states[slot].lock().unwrap_or_else(|p| p.into_inner());
                job(&mut state, i)
            })
            .collect()
    }))
}
