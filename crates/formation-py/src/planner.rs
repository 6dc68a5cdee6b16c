//! `Planner`: the planning calls of one map, safe to share between threads.
//!
//! The workspaces live in pools: a call takes one (or makes one when every workspace is in use by
//! another thread), plans with the GIL released, and puts it back. So concurrent calls never wait
//! for each other or see pyo3's "Already borrowed", and a single thread reuses one workspace.

use crate::args::{
    k_arg, max_expansions_arg, route_end, route_pose, sample_count, search_options, thread_count,
    threads_arg, FormationArgs,
};
use crate::errors::{guarded, guarded_detached, raise};
use crate::formation::{PyFormation, PyFormationPlan};
use crate::map::{point, Map};
use formation_core::batch::search_batch;
use formation_core::formation::{plan_formation_in, FormationWorkspace};
use formation_core::obstacles::ObstacleMap;
use formation_core::plan::{plan_reference, PlanOptions, PlanWorkspace};
use formation_core::search::{search, SearchStats, SearchWorkspace};
use formation_core::smooth::SmoothOptions;
use formation_core::trajectory::{SpeedLaw, SpeedLimits};
use formation_core::PlanError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Arc, Mutex};

/// Workspaces not in use; `take` makes a new one when the pool is empty.
struct Pool<W> {
    free: Mutex<Vec<W>>,
    make: fn(usize, usize) -> Result<W, PlanError>,
}

impl<W> Pool<W> {
    fn new(make: fn(usize, usize) -> Result<W, PlanError>) -> Self {
        Pool {
            free: Mutex::new(Vec::new()),
            make,
        }
    }

    /// Runs `f` with a workspace for a `w x h` map, then returns it to the pool.
    fn with<T>(
        &self,
        (w, h): (usize, usize),
        f: impl FnOnce(&mut W) -> Result<T, PlanError>,
    ) -> Result<T, PlanError> {
        let taken = self.free.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let mut ws = match taken {
            Some(ws) => ws,
            None => (self.make)(w, h)?,
        };
        let out = f(&mut ws);
        self.free.lock().unwrap_or_else(|p| p.into_inner()).push(ws);
        out
    }
}

/// Owns workspace pools for one map, so repeated queries allocate nothing in the core.
#[pyclass(module = "formation._formation", frozen)]
pub(crate) struct Planner {
    map: Arc<ObstacleMap>,
    search_pool: Pool<SearchWorkspace>,
    plan_pool: Pool<PlanWorkspace>,
    formation_pool: Pool<FormationWorkspace>,
}

impl Planner {
    fn size(&self) -> (usize, usize) {
        (self.map.grid().width(), self.map.grid().height())
    }
}

fn rows_to_array(py: Python<'_>, cols: usize, data: Vec<f64>) -> Bound<'_, PyArray2<f64>> {
    Array2::from_shape_vec((data.len() / cols, cols), data)
        .expect("shape matches")
        .into_pyarray(py)
}

fn stats_dict<'py>(py: Python<'py>, s: &SearchStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("expansions", s.expansions)?;
    d.set_item("segment_tests", s.segment_tests)?;
    d.set_item("k_succeeded", s.k_succeeded)?;
    d.set_item("length_m", s.length_m)?;
    let attempts = PyList::empty(py);
    for a in s.attempts() {
        attempts.append((a.k, a.expansions, a.segment_tests))?;
    }
    d.set_item("attempts", attempts)?;
    Ok(d)
}

fn flat_points(path: &[formation_core::nalgebra::Point2<f64>]) -> Vec<f64> {
    path.iter().flat_map(|p| [p.x, p.y]).collect()
}

#[pymethods]
impl Planner {
    #[new]
    fn new(py: Python<'_>, map: &Map) -> PyResult<Self> {
        let g = map.map.grid();
        let (w, h) = (g.width(), g.height());
        // Check the size now (typed error), and keep one workspace of each kind ready.
        let (s, p) = guarded(py, || {
            Ok((SearchWorkspace::new(w, h)?, PlanWorkspace::new(w, h)?))
        })?;
        let planner = Planner {
            map: map.map.clone(),
            search_pool: Pool::new(SearchWorkspace::new),
            plan_pool: Pool::new(PlanWorkspace::new),
            formation_pool: Pool::new(FormationWorkspace::new),
        };
        planner.search_pool.free.lock().expect("new").push(s);
        planner.plan_pool.free.lock().expect("new").push(p);
        Ok(planner)
    }

    /// The loose A* (and Algorithm 1 with `reduce=True`): way-points `(N, 2)` and statistics.
    #[pyo3(signature = (start, goal, *, k = 4, children = "auto", heuristic = "case1", turning_radius_m = 1.0,
        heuristic_weight = 1.0, clearance_m = 0.0, goal_visibility_stop = true, reduce_k = true,
        max_expansions = 10_000_000, start_heading_rad = None, reduce = true))]
    #[allow(clippy::too_many_arguments)]
    fn search<'py>(
        &self,
        py: Python<'py>,
        start: (f64, f64),
        goal: (f64, f64),
        #[pyo3(from_py_with = k_arg)] k: u32,
        children: &str,
        heuristic: &str,
        turning_radius_m: f64,
        heuristic_weight: f64,
        clearance_m: f64,
        goal_visibility_stop: bool,
        reduce_k: bool,
        #[pyo3(from_py_with = max_expansions_arg)] max_expansions: u64,
        start_heading_rad: Option<f64>,
        reduce: bool,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyDict>)> {
        let mut opts = search_options(
            py,
            k,
            children,
            heuristic,
            turning_radius_m,
            heuristic_weight,
            clearance_m,
            goal_visibility_stop,
            reduce_k,
            max_expansions,
        )?;
        opts.start_heading_rad = start_heading_rad;
        let (map, size) = (&self.map, self.size());
        let (stats, flat) = guarded_detached(py, || {
            self.search_pool.with(size, |ws| {
                let stats = search(ws, map, point(start), point(goal), &opts)?;
                if reduce {
                    ws.reduce_path(map, opts.clearance_m)?;
                }
                Ok((stats, flat_points(ws.path())))
            })
        })?;
        Ok((rows_to_array(py, 2, flat), stats_dict(py, &stats)?))
    }

    /// `search` for many queries on a pool of `threads` threads (default: one per core), with
    /// the GIL released once for the whole batch. Returns one entry per query, in order: a
    /// `(waypoints, stats)` tuple, or the `FormationError` instance that query raised.
    #[pyo3(signature = (starts, goals, *, threads = None, k = 4, children = "auto", heuristic = "case1",
        turning_radius_m = 1.0, heuristic_weight = 1.0, clearance_m = 0.0, goal_visibility_stop = true,
        reduce_k = true, max_expansions = 10_000_000, reduce = true))]
    #[allow(clippy::too_many_arguments)]
    fn search_batch<'py>(
        &self,
        py: Python<'py>,
        starts: Vec<(f64, f64)>,
        goals: Vec<(f64, f64)>,
        #[pyo3(from_py_with = threads_arg)] threads: Option<usize>,
        #[pyo3(from_py_with = k_arg)] k: u32,
        children: &str,
        heuristic: &str,
        turning_radius_m: f64,
        heuristic_weight: f64,
        clearance_m: f64,
        goal_visibility_stop: bool,
        reduce_k: bool,
        #[pyo3(from_py_with = max_expansions_arg)] max_expansions: u64,
        reduce: bool,
    ) -> PyResult<Bound<'py, PyList>> {
        if starts.len() != goals.len() {
            return Err(raise(
                py,
                "InvalidArrayError",
                format!(
                    "starts and goals must have the same length, got {} and {}",
                    starts.len(),
                    goals.len()
                ),
            ));
        }
        let opts = search_options(
            py,
            k,
            children,
            heuristic,
            turning_radius_m,
            heuristic_weight,
            clearance_m,
            goal_visibility_stop,
            reduce_k,
            max_expansions,
        )?;
        let queries: Vec<_> = starts
            .iter()
            .zip(&goals)
            .map(|(&s, &g)| (point(s), point(g)))
            .collect();
        let threads = thread_count(threads);
        let map = &self.map;
        let results = guarded_detached(py, || search_batch(map, &queries, &opts, reduce, threads))?;
        let out = PyList::empty(py);
        for r in results {
            match r {
                Ok(r) => out.append((
                    rows_to_array(py, 2, flat_points(&r.path)),
                    stats_dict(py, &r.stats)?,
                ))?,
                Err(e) => out.append(crate::errors::to_py(py, e).into_value(py))?,
            }
        }
        Ok(out)
    }

    /// Search, Algorithm 1, Algorithm 2 and the speed law from a start pose to a goal pose
    /// `(x_m, y_m, theta_rad)`. Returns a dict with `waypoints (N, 2)`, `samples (M, 6)`
    /// (`t, x, y, theta, v, omega` at `dt_s`), `length_m`, `duration_s`, `max_abs_curvature`
    /// and `search` statistics.
    #[pyo3(signature = (start, goal, *, turning_radius_m = 1.0, min_turning_radius_m = 0.1, radius_reduction = 0.8,
        clearance_m = 0.0, v_max_mps = 0.5, omega_max_radps = 1.0, a_max_mps2 = 0.5, constant_speed_mps = None,
        dt_s = 0.05, k = 4, children = "auto", heuristic = "case1", max_expansions = 10_000_000))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        start: (f64, f64, f64),
        goal: (f64, f64, f64),
        turning_radius_m: f64,
        min_turning_radius_m: f64,
        radius_reduction: f64,
        clearance_m: f64,
        v_max_mps: f64,
        omega_max_radps: f64,
        a_max_mps2: f64,
        constant_speed_mps: Option<f64>,
        dt_s: f64,
        #[pyo3(from_py_with = k_arg)] k: u32,
        children: &str,
        heuristic: &str,
        #[pyo3(from_py_with = max_expansions_arg)] max_expansions: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        crate::args::check_dt(py, dt_s)?;
        let search = search_options(
            py,
            k,
            children,
            heuristic,
            turning_radius_m,
            1.0,
            clearance_m,
            true,
            true,
            max_expansions,
        )?;
        let opts = PlanOptions {
            search,
            smooth: SmoothOptions {
                turning_radius_m,
                min_turning_radius_m,
                radius_reduction,
                clearance_m,
            },
            speed: match constant_speed_mps {
                Some(v) => SpeedLaw::Constant { v_mps: v },
                None => SpeedLaw::Fastest(SpeedLimits {
                    v_max_mps,
                    omega_max_radps,
                    a_max_mps2,
                }),
            },
        };
        let (map, size) = (&self.map, self.size());
        let (stats, samples, waypoints, max_k) = guarded_detached(py, || {
            let (start, goal) = (route_pose(start)?, route_pose(goal)?);
            self.plan_pool.with(size, |ws| {
                let stats = plan_reference(ws, map, start, goal, &opts)?;
                let traj = ws.trajectory();
                // Counted before anything is allocated: a tiny dt_s is an error, not an abort.
                let n = sample_count(traj.duration_s(), dt_s)?;
                let mut samples = Vec::with_capacity(6 * n);
                for i in 0..n {
                    let t = (i as f64 * dt_s).min(traj.duration_s());
                    let p = traj.pose_at(t);
                    samples.extend([
                        t,
                        p.position.x,
                        p.position.y,
                        p.heading_rad,
                        traj.speed_at(t),
                        traj.omega_at(t),
                    ]);
                }
                let max_k = traj.path().max_abs_curvature();
                Ok((stats, samples, flat_points(ws.waypoints()), max_k))
            })
        })?;
        let d = PyDict::new(py);
        d.set_item("waypoints", rows_to_array(py, 2, waypoints))?;
        d.set_item("samples", rows_to_array(py, 6, samples))?;
        d.set_item("length_m", stats.length_m)?;
        d.set_item("duration_s", stats.duration_s)?;
        d.set_item("max_abs_curvature", max_k)?;
        d.set_item("search", stats_dict(py, &stats.search)?)?;
        Ok(d)
    }

    /// `plan_formation` on this planner's map (same options and result).
    #[pyo3(signature = (formation, start, goal, *, margin_m = 0.05, dt_s = 0.05, blend = "cubic",
        turning_radius_m = 1.0, min_turning_radius_m = 0.1, k = 4, children = "jps", max_expansions = 10_000_000))]
    #[allow(clippy::too_many_arguments)]
    fn plan_formation(
        &self,
        py: Python<'_>,
        formation: &PyFormation,
        start: (f64, f64, f64),
        goal: (f64, f64, f64),
        margin_m: f64,
        dt_s: f64,
        blend: &str,
        turning_radius_m: f64,
        min_turning_radius_m: f64,
        #[pyo3(from_py_with = k_arg)] k: u32,
        children: &str,
        #[pyo3(from_py_with = max_expansions_arg)] max_expansions: u64,
    ) -> PyResult<PyFormationPlan> {
        let opts = FormationArgs {
            margin_m,
            dt_s,
            blend,
            turning_radius_m,
            min_turning_radius_m,
            k,
            children,
            max_expansions,
        }
        .options(py)?;
        let (map, f, size) = (&self.map, &formation.inner, self.size());
        let plan = guarded_detached(py, || {
            let (start, goal) = (route_end(start)?, route_end(goal)?);
            self.formation_pool
                .with(size, |ws| plan_formation_in(ws, map, f, start, goal, &opts))
        })?;
        Ok(PyFormationPlan::new(&formation.inner, plan))
    }
}
