//! Python bindings of `formation` (the private native module `formation._formation`).
//!
//! Conversion only: numpy arrays and keyword options in, numpy arrays and dicts out, one mapping
//! from `PlanError` to the exception tree of `formation._errors`. Every entry point runs inside
//! `catch_unwind`, so a Rust panic surfaces as `formation.InternalError`, never as pyo3's
//! `PanicException`. Planning releases the GIL.
#![forbid(unsafe_code)]

use formation_core::formation::{
    plan_formation, Blend, Formation, FormationOptions, FormationPlan, RobotSpec, Shape,
};
use formation_core::grid::OccupancyGrid;
use formation_core::obstacles::ObstacleMap;
use formation_core::plan::{plan_reference, PlanOptions, PlanWorkspace};
use formation_core::replay::{replay, robots_from_plan, ContactWith};
use formation_core::search::{search, Children, Heuristic, SearchOptions, SearchWorkspace};
use formation_core::smooth::Pose;
use formation_core::trajectory::{SpeedLaw, SpeedLimits};
use formation_core::PlanError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

/// The exception class of `formation._errors` for each error kind.
fn class_name(e: &PlanError) -> &'static str {
    match e {
        PlanError::EmptyGrid { .. } => "EmptyGridError",
        PlanError::CellCountMismatch { .. } => "CellCountMismatchError",
        PlanError::MapTooLarge { .. } => "MapTooLargeError",
        PlanError::InvalidParameter { .. } => "InvalidParameterError",
        PlanError::ZeroStep => "ZeroStepError",
        PlanError::StepTooLarge { .. } => "StepTooLargeError",
        PlanError::OutsideMap { .. } => "OutsideMapError",
        PlanError::NonFinitePoint { .. } => "NonFinitePointError",
        PlanError::EndpointBlocked { .. } => "EndpointBlockedError",
        PlanError::NoPath { .. } => "NoPathError",
        PlanError::ExpansionBudget { .. } => "ExpansionBudgetError",
        PlanError::WorkspaceMismatch { .. } => "InternalError",
        PlanError::TooFewWaypoints { .. } => "TooFewWaypointsError",
        PlanError::CoincidentWaypoints { .. } => "CoincidentWaypointsError",
        PlanError::SmoothingFailed { .. } => "SmoothingFailedError",
        PlanError::EmptyFormation => "EmptyFormationError",
        PlanError::RobotsOverlap { .. } => "RobotsOverlapError",
        PlanError::FormationBlocked { .. } => "FormationBlockedError",
        PlanError::RobotsTooClose { .. } => "RobotsTooCloseError",
        PlanError::LimitExceeded { .. } => "LimitExceededError",
        PlanError::MapFile { .. } => "MapFileError",
        _ => "FormationError",
    }
}

fn raise(py: Python<'_>, name: &str, message: String) -> PyErr {
    match py.import("formation._errors").and_then(|m| m.getattr(name)) {
        Ok(cls) => PyErr::from_type(cls.cast_into().expect("an exception class"), message),
        Err(e) => e,
    }
}

fn to_py(py: Python<'_>, e: PlanError) -> PyErr {
    raise(py, class_name(&e), e.to_string())
}

/// Runs `f` under `catch_unwind`; a panic becomes its message.
fn unwind_guard<T>(
    f: impl FnOnce() -> Result<T, PlanError>,
) -> Result<Result<T, PlanError>, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into())
    })
}

/// The one mapping of outcomes to Python: a `PlanError` to its exception, a panic to `InternalError`.
fn to_py_result<T>(py: Python<'_>, outcome: Result<Result<T, PlanError>, String>) -> PyResult<T> {
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py(py, e)),
        Err(what) => Err(raise(
            py,
            "InternalError",
            format!("internal error (please report): {what}"),
        )),
    }
}

/// Runs `f`, turning a panic into `InternalError` and a `PlanError` into its exception.
fn guarded<T>(py: Python<'_>, f: impl FnOnce() -> Result<T, PlanError>) -> PyResult<T> {
    to_py_result(py, unwind_guard(f))
}

/// Like [`guarded`], with the GIL released for the duration of `f`.
fn guarded_detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, PlanError> + Send,
) -> PyResult<T> {
    let outcome = py.detach(|| unwind_guard(f));
    to_py_result(py, outcome)
}

fn rows_to_array(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> Bound<'_, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), data)
        .expect("shape matches")
        .into_pyarray(py)
}

/// An occupancy grid with its exact obstacle model. `occupied[iy, ix]`, row `iy = 0` at the
/// bottom (y up), any non-zero byte occupied.
#[pyclass(module = "formation._formation", frozen)]
struct Map {
    map: Arc<ObstacleMap>,
}

#[pymethods]
impl Map {
    #[new]
    #[pyo3(signature = (occupied, resolution_m = 1.0, origin = (0.0, 0.0)))]
    fn new(
        py: Python<'_>,
        occupied: PyReadonlyArray2<'_, u8>,
        resolution_m: f64,
        origin: (f64, f64),
    ) -> PyResult<Self> {
        let shape = occupied.shape();
        let (h, w) = (shape[0], shape[1]);
        let cells = occupied.as_slice().map_err(|_| {
            raise(
                py,
                "InvalidArrayError",
                "occupied must be C-contiguous".into(),
            )
        })?;
        let grid = guarded(py, || {
            OccupancyGrid::from_bytes(w, h, resolution_m, nalgebra_point(origin), cells)
        })?;
        Ok(Map {
            map: Arc::new(ObstacleMap::new(&grid)),
        })
    }

    /// Loads a Moving AI `.map` or a ROS map_server `.yaml`.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        let grid = guarded(py, || formation_core::io::load_map(&path))?;
        Ok(Map {
            map: Arc::new(ObstacleMap::new(&grid)),
        })
    }

    #[getter]
    fn width(&self) -> usize {
        self.map.grid().width()
    }

    #[getter]
    fn height(&self) -> usize {
        self.map.grid().height()
    }

    #[getter]
    fn resolution_m(&self) -> f64 {
        self.map.grid().resolution_m()
    }

    #[getter]
    fn origin(&self) -> (f64, f64) {
        let o = self.map.grid().origin();
        (o.x, o.y)
    }

    /// The cells as a `(height, width)` bool array, row 0 at the bottom.
    fn occupied<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<bool>> {
        let g = self.map.grid();
        Array2::from_shape_vec((g.height(), g.width()), g.cells().to_vec())
            .expect("shape")
            .into_pyarray(py)
    }

    /// Whether a disc of radius `clearance_m` swept from `a` to `b` touches no occupied cell.
    #[pyo3(signature = (a, b, clearance_m = 0.0))]
    fn segment_is_free(&self, a: (f64, f64), b: (f64, f64), clearance_m: f64) -> bool {
        self.map
            .segment_is_free(nalgebra_point(a), nalgebra_point(b), clearance_m)
    }

    fn __repr__(&self) -> String {
        let g = self.map.grid();
        format!(
            "Map(width={}, height={}, resolution_m={}, origin=({}, {}))",
            g.width(),
            g.height(),
            g.resolution_m(),
            g.origin().x,
            g.origin().y
        )
    }
}

fn nalgebra_point((x, y): (f64, f64)) -> formation_core::nalgebra::Point2<f64> {
    formation_core::nalgebra::Point2::new(x, y)
}

#[allow(clippy::too_many_arguments)]
fn search_options(
    py: Python<'_>,
    k: u32,
    children: &str,
    heuristic: &str,
    turning_radius_m: f64,
    heuristic_weight: f64,
    clearance_m: f64,
    goal_visibility_stop: bool,
    reduce_k: bool,
    max_expansions: u64,
) -> PyResult<SearchOptions> {
    let children = match children {
        "ring" => Children::Ring,
        "compass" => Children::Compass,
        other => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("children must be 'ring' or 'compass', got {other:?}"),
            ))
        }
    };
    let heuristic = match heuristic {
        "euclidean" => Heuristic::Euclidean,
        "case1" => Heuristic::Case1 { turning_radius_m },
        other => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("heuristic must be 'case1' or 'euclidean', got {other:?}"),
            ))
        }
    };
    Ok(SearchOptions {
        k,
        children,
        heuristic,
        heuristic_weight,
        clearance_m,
        goal_visibility_stop,
        reduce_k,
        max_expansions,
        start_heading_rad: None,
        block_pruning: false,
    })
}

/// Owns the workspaces for one map, so repeated queries allocate nothing in the core.
#[pyclass(module = "formation._formation")]
struct Planner {
    map: Arc<ObstacleMap>,
    search_ws: SearchWorkspace,
    plan_ws: PlanWorkspace,
}

fn stats_dict<'py>(
    py: Python<'py>,
    s: &formation_core::search::SearchStats,
) -> PyResult<Bound<'py, PyDict>> {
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

#[pymethods]
impl Planner {
    #[new]
    fn new(py: Python<'_>, map: &Map) -> PyResult<Self> {
        let g = map.map.grid();
        let (w, h) = (g.width(), g.height());
        let (search_ws, plan_ws) = guarded(py, || {
            Ok((SearchWorkspace::new(w, h)?, PlanWorkspace::new(w, h)?))
        })?;
        Ok(Planner {
            map: map.map.clone(),
            search_ws,
            plan_ws,
        })
    }

    /// The loose A* (and Algorithm 1 with `reduce=True`): way-points `(N, 2)` and statistics.
    #[pyo3(signature = (start, goal, *, k = 4, children = "ring", heuristic = "case1", turning_radius_m = 1.0,
        heuristic_weight = 1.0, clearance_m = 0.0, goal_visibility_stop = true, reduce_k = true,
        max_expansions = 10_000_000, start_heading_rad = None, reduce = true))]
    #[allow(clippy::too_many_arguments)]
    fn search<'py>(
        &mut self,
        py: Python<'py>,
        start: (f64, f64),
        goal: (f64, f64),
        k: u32,
        children: &str,
        heuristic: &str,
        turning_radius_m: f64,
        heuristic_weight: f64,
        clearance_m: f64,
        goal_visibility_stop: bool,
        reduce_k: bool,
        max_expansions: u64,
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
        let (map, ws) = (&self.map, &mut self.search_ws);
        let stats = guarded_detached(py, || {
            let stats = search(ws, map, nalgebra_point(start), nalgebra_point(goal), &opts)?;
            if reduce {
                ws.reduce_path(map, opts.clearance_m)?;
            }
            Ok(stats)
        })?;
        let flat: Vec<f64> = self
            .search_ws
            .path()
            .iter()
            .flat_map(|p| [p.x, p.y])
            .collect();
        Ok((
            rows_to_array(py, flat.len() / 2, 2, flat),
            stats_dict(py, &stats)?,
        ))
    }

    /// Search, Algorithm 1, Algorithm 2 and the speed law from a start pose to a goal pose
    /// `(x_m, y_m, theta_rad)`. Returns a dict with `waypoints (N, 2)`, `samples (M, 6)`
    /// (`t, x, y, theta, v, omega` at `dt_s`), `length_m`, `duration_s`, `max_abs_curvature`
    /// and `search` statistics.
    #[pyo3(signature = (start, goal, *, turning_radius_m = 1.0, min_turning_radius_m = 0.1, radius_reduction = 0.8,
        clearance_m = 0.0, v_max_mps = 0.5, omega_max_radps = 1.0, a_max_mps2 = 0.5, constant_speed_mps = None,
        dt_s = 0.05, k = 4, children = "ring", heuristic = "case1", max_expansions = 10_000_000))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &mut self,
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
        k: u32,
        children: &str,
        heuristic: &str,
        max_expansions: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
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
            smooth: formation_core::smooth::SmoothOptions {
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
        let (map, ws) = (&self.map, &mut self.plan_ws);
        let (stats, samples) = guarded_detached(py, || {
            if !(dt_s.is_finite() && dt_s > 0.0) {
                return Err(PlanError::InvalidParameter {
                    name: "dt_s",
                    value: dt_s,
                    expected: "finite and > 0",
                });
            }
            let stats = plan_reference(
                ws,
                map,
                Pose::new(start.0, start.1, start.2),
                Pose::new(goal.0, goal.1, goal.2),
                &opts,
            )?;
            let traj = ws.trajectory();
            let n = (traj.duration_s() / dt_s).ceil() as usize;
            let mut samples = Vec::with_capacity(6 * (n + 1));
            for i in 0..=n {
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
            Ok((stats, samples))
        })?;
        let d = PyDict::new(py);
        let wps: Vec<f64> = self
            .plan_ws
            .waypoints()
            .iter()
            .flat_map(|p| [p.x, p.y])
            .collect();
        d.set_item("waypoints", rows_to_array(py, wps.len() / 2, 2, wps))?;
        d.set_item("samples", rows_to_array(py, samples.len() / 6, 6, samples))?;
        d.set_item("length_m", stats.length_m)?;
        d.set_item("duration_s", stats.duration_s)?;
        d.set_item(
            "max_abs_curvature",
            self.plan_ws.trajectory().path().max_abs_curvature(),
        )?;
        d.set_item("search", stats_dict(py, &stats.search)?)?;
        Ok(d)
    }
}

/// A formation: robots with offsets from the reference point.
#[pyclass(module = "formation._formation", name = "Formation", frozen)]
#[derive(Clone)]
struct PyFormation {
    inner: Formation,
}

fn limits(v: f64, w: f64, a: f64) -> SpeedLimits {
    SpeedLimits {
        v_max_mps: v,
        omega_max_radps: w,
        a_max_mps2: a,
    }
}

#[pymethods]
impl PyFormation {
    /// Robots as dicts with `name`, `p_m`, `q_m`, `radius_m`, `v_max_mps`, `omega_max_radps`,
    /// `a_max_mps2` and `priority` (all but the offsets optional).
    #[new]
    #[pyo3(signature = (robots, shape_name = "custom"))]
    fn new(py: Python<'_>, robots: Vec<Bound<'_, PyDict>>, shape_name: &str) -> PyResult<Self> {
        let mut specs = Vec::new();
        for (i, r) in robots.iter().enumerate() {
            let get = |key: &str, default: Option<f64>| -> PyResult<f64> {
                match r.get_item(key)? {
                    Some(v) => v.extract::<f64>(),
                    None => default.ok_or_else(|| {
                        raise(
                            py,
                            "InvalidParameterError",
                            format!("robot {i}: missing {key:?}"),
                        )
                    }),
                }
            };
            let name = match r.get_item("name")? {
                Some(v) => v.extract::<String>()?,
                None => format!("R{}", i + 1),
            };
            specs.push(RobotSpec {
                name,
                p_m: get("p_m", None)?,
                q_m: get("q_m", None)?,
                radius_m: get("radius_m", Some(0.15))?,
                limits: limits(
                    get("v_max_mps", Some(0.5))?,
                    get("omega_max_radps", Some(1.5))?,
                    get("a_max_mps2", Some(0.5))?,
                ),
                priority: get("priority", Some(i as f64))? as u32,
            });
        }
        let inner = guarded(py, || Formation::new(specs, shape_name))?;
        Ok(PyFormation { inner })
    }

    /// `n` identical robots in a preset shape: `wedge`, `line`, `column`, `square`, `diamond`.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (shape, n = 3, spacing_m = 0.6, robot_radius_m = 0.15, v_max_mps = 0.5, omega_max_radps = 1.5, a_max_mps2 = 0.5))]
    fn preset(
        py: Python<'_>,
        shape: &str,
        n: usize,
        spacing_m: f64,
        robot_radius_m: f64,
        v_max_mps: f64,
        omega_max_radps: f64,
        a_max_mps2: f64,
    ) -> PyResult<Self> {
        let shape = Shape::parse(shape).ok_or_else(|| {
            raise(
                py,
                "InvalidParameterError",
                format!("unknown shape {shape:?}: wedge, line, column, square or diamond"),
            )
        })?;
        let inner = guarded(py, || {
            Formation::preset(
                shape,
                n,
                spacing_m,
                robot_radius_m,
                limits(v_max_mps, omega_max_radps, a_max_mps2),
            )
        })?;
        Ok(PyFormation { inner })
    }

    #[getter]
    fn shape_name(&self) -> String {
        self.inner.shape_name().to_string()
    }

    /// The robots as dicts.
    #[getter]
    fn robots<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .robots()
            .iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("name", &r.name)?;
                d.set_item("p_m", r.p_m)?;
                d.set_item("q_m", r.q_m)?;
                d.set_item("radius_m", r.radius_m)?;
                d.set_item("v_max_mps", r.limits.v_max_mps)?;
                d.set_item("omega_max_radps", r.limits.omega_max_radps)?;
                d.set_item("a_max_mps2", r.limits.a_max_mps2)?;
                d.set_item("priority", r.priority)?;
                Ok(d)
            })
            .collect()
    }

    fn __len__(&self) -> usize {
        self.inner.robots().len()
    }
}

/// A planned formation.
#[pyclass(module = "formation._formation", name = "FormationPlan", frozen)]
struct PyFormationPlan {
    plan: FormationPlan,
    formation: Formation,
}

#[pymethods]
impl PyFormationPlan {
    /// Robot names in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.formation
            .robots()
            .iter()
            .map(|r| r.name.clone())
            .collect()
    }

    /// Per robot name, an `(M, 8)` array: `t, x, y, theta, v, omega, p, q` (s, m, rad, m/s, rad/s, m, m).
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (r, samples) in self.formation.robots().iter().zip(&self.plan.samples) {
            let flat: Vec<f64> = samples
                .iter()
                .flat_map(|s| {
                    let st = s.state;
                    [
                        s.t_s,
                        st.position.x,
                        st.position.y,
                        st.heading_rad,
                        st.v_mps,
                        st.omega_radps,
                        st.p_m,
                        st.q_m,
                    ]
                })
                .collect();
            d.set_item(&r.name, rows_to_array(py, samples.len(), 8, flat))?;
        }
        Ok(d)
    }

    /// The shapes taken in order, e.g. `['wedge', 'column', 'wedge']`.
    #[getter]
    fn shapes(&self) -> Vec<String> {
        self.plan.shapes.clone()
    }

    /// Names of the robots whose lateral offset changed.
    #[getter]
    fn adjusted(&self) -> Vec<String> {
        self.plan
            .adjusted
            .iter()
            .map(|&i| self.formation.robots()[i].name.clone())
            .collect()
    }

    /// Duration, seconds.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.plan.reference.duration_s()
    }

    /// The reference path's way-points after Algorithm 1 are not kept; its length, metres.
    #[getter]
    fn reference_length_m(&self) -> f64 {
        self.plan.reference.path().length_m()
    }
}

#[pyfunction(name = "plan_formation")]
#[pyo3(signature = (map, formation, start, goal, *, margin_m = 0.05, dt_s = 0.05, blend = "cubic",
    turning_radius_m = 1.0, min_turning_radius_m = 0.1, k = 4, children = "ring", max_expansions = 10_000_000))]
#[allow(clippy::too_many_arguments)]
fn py_plan_formation(
    py: Python<'_>,
    map: &Map,
    formation: &PyFormation,
    start: (f64, f64, f64),
    goal: (f64, f64, f64),
    margin_m: f64,
    dt_s: f64,
    blend: &str,
    turning_radius_m: f64,
    min_turning_radius_m: f64,
    k: u32,
    children: &str,
    max_expansions: u64,
) -> PyResult<PyFormationPlan> {
    let blend = match blend {
        "cubic" => Blend::Cubic,
        "quintic" => Blend::Quintic,
        other => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("blend must be 'cubic' or 'quintic', got {other:?}"),
            ))
        }
    };
    let mut opts = FormationOptions {
        margin_m,
        dt_s,
        blend,
        ..FormationOptions::default()
    };
    opts.reference.search = search_options(
        py,
        k,
        children,
        "case1",
        turning_radius_m,
        1.0,
        0.0,
        true,
        true,
        max_expansions,
    )?;
    opts.reference.smooth.turning_radius_m = turning_radius_m;
    opts.reference.smooth.min_turning_radius_m = min_turning_radius_m;
    let (m, f) = (map.map.clone(), formation.inner.clone());
    let plan = guarded_detached(py, || {
        plan_formation(
            &m,
            &f,
            Pose::new(start.0, start.1, start.2),
            Pose::new(goal.0, goal.1, goal.2),
            &opts,
        )
    })?;
    Ok(PyFormationPlan {
        plan,
        formation: formation.inner.clone(),
    })
}

#[pyfunction(name = "replay")]
fn py_replay<'py>(
    py: Python<'py>,
    map: &Map,
    plan: &PyFormationPlan,
) -> PyResult<Bound<'py, PyDict>> {
    let robots = robots_from_plan(&plan.formation, &plan.plan);
    let grid = map.map.grid().clone();
    let report = guarded_detached(py, || Ok(replay(&grid, &robots)))?;
    let d = PyDict::new(py);
    let contacts = PyList::empty(py);
    for c in &report.contacts {
        let with = match &c.with {
            ContactWith::Obstacle => "obstacle".to_string(),
            ContactWith::Robot(n) => n.clone(),
        };
        contacts.append((c.t_s, c.robot.clone(), with))?;
    }
    d.set_item("contacts", contacts)?;
    d.set_item("min_obstacle_clearance_m", report.min_obstacle_clearance_m)?;
    d.set_item("min_separation_m", report.min_separation_m)?;
    d.set_item("limit_violations", report.limit_violations)?;
    let per = PyList::empty(py);
    for (r, rep) in robots.iter().zip(&report.robots) {
        let e = PyDict::new(py);
        e.set_item("name", &r.name)?;
        e.set_item("max_speed_mps", rep.max_speed_mps)?;
        e.set_item("max_abs_omega_radps", rep.max_abs_omega_radps)?;
        e.set_item("max_abs_accel_mps2", rep.max_abs_accel_mps2)?;
        e.set_item("violations", rep.violations)?;
        per.append(e)?;
    }
    d.set_item("robots", per)?;
    Ok(d)
}

/// A scenario as Python sees it: map, formation, start pose, goal pose.
type ScenarioParts = (Map, PyFormation, (f64, f64, f64), (f64, f64, f64));

/// The paper's scenario `"A"` or `"B"`: `(map, formation, start, goal)`.
#[pyfunction]
fn paper_scenario(py: Python<'_>, name: &str) -> PyResult<ScenarioParts> {
    use formation_core::scenarios::{paper_scenario as make, PaperScenario};
    let which = match name {
        "A" | "a" => PaperScenario::A,
        "B" | "b" => PaperScenario::B,
        other => {
            return Err(raise(
                py,
                "InvalidParameterError",
                format!("scenario must be 'A' or 'B', got {other:?}"),
            ))
        }
    };
    let s = make(which);
    let pose = |p: Pose| (p.position.x, p.position.y, p.heading_rad);
    Ok((
        Map {
            map: Arc::new(ObstacleMap::new(&s.grid)),
        },
        PyFormation { inner: s.formation },
        pose(s.start),
        pose(s.goal),
    ))
}

/// Panics inside the guard, to prove that no panic reaches Python as `PanicException`.
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), PlanError> {
        panic!("deliberate test panic")
    })
}

#[pymodule]
fn _formation(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Map>()?;
    m.add_class::<Planner>()?;
    m.add_class::<PyFormation>()?;
    m.add_class::<PyFormationPlan>()?;
    m.add_function(wrap_pyfunction!(py_plan_formation, m)?)?;
    m.add_function(wrap_pyfunction!(py_replay, m)?)?;
    m.add_function(wrap_pyfunction!(paper_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
