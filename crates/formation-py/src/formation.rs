//! `Formation`, `FormationPlan`, `plan_formation`, `replay` and the paper's scenarios.

use crate::args::{int_value, k_arg, max_expansions_arg, n_arg, route_end, FormationArgs};
use crate::errors::{guarded, guarded_detached, invalid};
use crate::map::Map;
use formation_core::formation::{plan_formation, Formation, FormationPlan, RobotSpec, Shape};
use formation_core::replay::{replay, ContactWith, ReplayRobot};
use formation_core::smooth::Pose;
use formation_core::trajectory::SpeedLimits;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};

/// A formation: robots with offsets from the reference point.
#[pyclass(module = "formation._formation", name = "Formation", frozen)]
#[derive(Clone)]
pub(crate) struct PyFormation {
    pub(crate) inner: Formation,
}

fn limits(v: f64, w: f64, a: f64) -> SpeedLimits {
    SpeedLimits {
        v_max_mps: v,
        omega_max_radps: w,
        a_max_mps2: a,
    }
}

/// The robots of a formation as dicts (what `Formation(...)` takes back).
fn robot_dicts<'py>(py: Python<'py>, f: &Formation) -> PyResult<Vec<Bound<'py, PyDict>>> {
    f.robots()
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
                    Some(v) => v.extract::<f64>().map_err(|_| {
                        invalid(py, format!("robot {i}: {key} must be a number, got {v}"))
                    }),
                    None => {
                        default.ok_or_else(|| invalid(py, format!("robot {i}: missing {key:?}")))
                    }
                }
            };
            let name = match r.get_item("name")? {
                Some(v) => v.extract::<String>().map_err(|_| {
                    invalid(py, format!("robot {i}: name must be a string, got {v}"))
                })?,
                None => format!("R{}", i + 1),
            };
            let priority = match r.get_item("priority")? {
                Some(v) => {
                    int_value(&v, &format!("robot {i}: priority"), 0, u32::MAX as i64)? as u32
                }
                None => i as u32,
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
                priority,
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
        #[pyo3(from_py_with = n_arg)] n: usize,
        spacing_m: f64,
        robot_radius_m: f64,
        v_max_mps: f64,
        omega_max_radps: f64,
        a_max_mps2: f64,
    ) -> PyResult<Self> {
        let shape = Shape::parse(shape).ok_or_else(|| {
            invalid(
                py,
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
        robot_dicts(py, &self.inner)
    }

    fn __len__(&self) -> usize {
        self.inner.robots().len()
    }

    /// Pickles as `Formation(robots, shape_name)`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let args = (robot_dicts(py, &self.inner)?, self.inner.shape_name()).into_pyobject(py)?;
        PyTuple::new(
            py,
            [py.get_type::<PyFormation>().into_any(), args.into_any()],
        )
    }
}

/// Columns of a robot's samples: `t, x, y, theta, v, omega, p, q`.
const COLS: usize = 8;

/// A planned formation: what Python reads of it, with the formation it was planned for. It
/// keeps the samples only (not the reference's pieces), so it pickles exactly as raw bytes.
#[pyclass(module = "formation._formation", name = "FormationPlan", frozen)]
pub(crate) struct PyFormationPlan {
    formation: Formation,
    /// Per robot, row-major `(M, 8)` samples.
    samples: Vec<Vec<f64>>,
    shapes: Vec<String>,
    adjusted: Vec<String>,
    duration_s: f64,
    start_turn_s: f64,
    reference_length_m: f64,
}

impl PyFormationPlan {
    pub(crate) fn new(formation: &Formation, plan: FormationPlan) -> Self {
        let samples = plan
            .samples
            .iter()
            .map(|robot| {
                robot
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
                    .collect()
            })
            .collect();
        let adjusted = plan
            .adjusted
            .iter()
            .map(|&i| formation.robots()[i].name.clone())
            .collect();
        PyFormationPlan {
            formation: formation.clone(),
            samples,
            shapes: plan.shape_names().iter().map(|s| s.to_string()).collect(),
            adjusted,
            duration_s: plan.duration_s(),
            start_turn_s: plan.start_turn_s,
            reference_length_m: plan.reference.path().length_m(),
        }
    }

    fn replay_robots(&self) -> Vec<ReplayRobot> {
        self.formation
            .robots()
            .iter()
            .zip(&self.samples)
            .map(|(r, rows)| ReplayRobot {
                name: r.name.clone(),
                radius_m: r.radius_m,
                limits: r.limits,
                poses: rows
                    .chunks_exact(COLS)
                    .map(|s| (s[0], s[1], s[2], s[3]))
                    .collect(),
            })
            .collect()
    }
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
        for (r, rows) in self.formation.robots().iter().zip(&self.samples) {
            let a: Bound<'py, PyArray2<f64>> =
                Array2::from_shape_vec((rows.len() / COLS, COLS), rows.clone())
                    .expect("shape")
                    .into_pyarray(py);
            d.set_item(&r.name, a)?;
        }
        Ok(d)
    }

    /// The formation this plan is for.
    #[getter]
    fn formation(&self) -> PyFormation {
        PyFormation {
            inner: self.formation.clone(),
        }
    }

    /// The shapes taken in order, e.g. `['wedge', 'column', 'wedge']`.
    #[getter]
    fn shapes(&self) -> Vec<String> {
        self.shapes.clone()
    }

    /// Names of the robots whose lateral offset changed.
    #[getter]
    fn adjusted(&self) -> Vec<String> {
        self.adjusted.clone()
    }

    /// Duration, seconds.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// How long the formation first turns on the spot at the start, seconds (0 unless no plan
    /// along the given start heading fits; the samples of that turn come first, and
    /// `duration_s` includes it).
    #[getter]
    fn start_turn_s(&self) -> f64 {
        self.start_turn_s
    }

    /// Length of the reference path, metres.
    #[getter]
    fn reference_length_m(&self) -> f64 {
        self.reference_length_m
    }

    /// Pickles as its formation, its samples as little-endian f64 bytes, and its summary.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let bytes: Vec<Bound<'py, PyBytes>> = self
            .samples
            .iter()
            .map(|rows| {
                let b: Vec<u8> = rows.iter().flat_map(|v| v.to_le_bytes()).collect();
                PyBytes::new(py, &b)
            })
            .collect();
        let state = (
            self.formation(),
            bytes,
            self.shapes.clone(),
            self.adjusted.clone(),
            self.duration_s,
            self.start_turn_s,
            self.reference_length_m,
        )
            .into_pyobject(py)?;
        let restore = py.get_type::<PyFormationPlan>().getattr("_restore")?;
        PyTuple::new(py, [restore, state.into_any()])
    }

    /// The inverse of `__reduce__`.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _restore(
        py: Python<'_>,
        formation: &PyFormation,
        samples: Vec<Vec<u8>>,
        shapes: Vec<String>,
        adjusted: Vec<String>,
        duration_s: f64,
        start_turn_s: f64,
        reference_length_m: f64,
    ) -> PyResult<Self> {
        let robots = formation.inner.robots().len();
        if samples.len() != robots || samples.iter().any(|b| b.len() % (8 * COLS) != 0) {
            return Err(invalid(
                py,
                format!("a FormationPlan state needs {robots} sample blocks of whole rows"),
            ));
        }
        let samples = samples
            .iter()
            .map(|b| {
                b.chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                    .collect()
            })
            .collect();
        Ok(PyFormationPlan {
            formation: formation.inner.clone(),
            samples,
            shapes,
            adjusted,
            duration_s,
            start_turn_s,
            reference_length_m,
        })
    }
}

#[pyfunction(name = "plan_formation")]
#[pyo3(signature = (map, formation, start, goal, *, margin_m = 0.05, dt_s = 0.05, blend = "cubic",
    turning_radius_m = 1.0, min_turning_radius_m = 0.1, k = 4, children = "jps", max_expansions = 10_000_000))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn py_plan_formation(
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
    let (m, f) = (&map.map, &formation.inner);
    let plan = guarded_detached(py, || {
        plan_formation(m, f, route_end(start)?, route_end(goal)?, &opts)
    })?;
    Ok(PyFormationPlan::new(&formation.inner, plan))
}

#[pyfunction(name = "replay")]
pub(crate) fn py_replay<'py>(
    py: Python<'py>,
    map: &Map,
    plan: &PyFormationPlan,
) -> PyResult<Bound<'py, PyDict>> {
    let robots = plan.replay_robots();
    let grid = map.map.grid();
    let report = guarded_detached(py, || Ok(replay(grid, &robots)))?;
    let d = PyDict::new(py);
    let contacts = PyList::empty(py);
    for c in &report.contacts {
        let with = match &c.with {
            ContactWith::Obstacle => "obstacle".to_string(),
            ContactWith::Robot(n) => n.clone(),
        };
        contacts.append((c.t_s, c.robot.clone(), with, c.between_samples))?;
    }
    d.set_item("contacts", contacts)?;
    d.set_item("min_obstacle_clearance_m", report.min_obstacle_clearance_m)?;
    d.set_item("min_separation_m", report.min_separation_m)?;
    d.set_item("limit_violations", report.limit_violations)?;
    // Continuous time: the swept minima and the contacts found only between samples.
    d.set_item(
        "min_swept_obstacle_clearance_m",
        report.min_swept_obstacle_clearance_m,
    )?;
    d.set_item("min_swept_separation_m", report.min_swept_separation_m)?;
    d.set_item("between_sample_contacts", report.between_sample_contacts)?;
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
pub(crate) fn paper_scenario(py: Python<'_>, name: &str) -> PyResult<ScenarioParts> {
    use formation_core::scenarios::{paper_scenario as make, PaperScenario};
    let which = match name {
        "A" | "a" => PaperScenario::A,
        "B" | "b" => PaperScenario::B,
        other => {
            return Err(invalid(
                py,
                format!("scenario must be 'A' or 'B', got {other:?}"),
            ))
        }
    };
    let s = make(which);
    let pose = |p: Pose| (p.position.x, p.position.y, p.heading_rad);
    Ok((
        Map::from_grid(&s.grid),
        PyFormation { inner: s.formation },
        pose(s.start),
        pose(s.goal),
    ))
}
