//! `plan_batch`: many routes of one formation over a thread pool, one GIL release for the batch.

use crate::args::{k_arg, max_expansions_arg, route_end, thread_count, threads_arg, FormationArgs};
use crate::errors::{guarded_detached, raise, to_py};
use crate::formation::{PyFormation, PyFormationPlan};
use crate::map::Map;
use formation_core::batch::plan_batch;
use formation_core::PlanError;
use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// The rows of an `(N, 3)` float64 array.
fn poses(
    py: Python<'_>,
    name: &str,
    a: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<(f64, f64, f64)>> {
    let shape = a.shape();
    if shape[1] != 3 {
        return Err(raise(
            py,
            "InvalidArrayError",
            format!("{name} must have shape (N, 3): x_m, y_m, theta_rad; got {shape:?}"),
        ));
    }
    let a = a.as_array();
    Ok(a.rows().into_iter().map(|r| (r[0], r[1], r[2])).collect())
}

/// The native half of `formation.plan_batch` (which converts `starts` and `goals` to `(N, 3)`
/// float64 arrays): one entry per route, a `FormationPlan` or the `FormationError` instance.
#[pyfunction]
#[pyo3(signature = (map, formation, starts, goals, *, threads = None, margin_m = 0.05, dt_s = 0.05,
    blend = "cubic", turning_radius_m = 1.0, min_turning_radius_m = 0.1, k = 4, children = "jps",
    max_expansions = 10_000_000))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _plan_batch<'py>(
    py: Python<'py>,
    map: &Map,
    formation: &PyFormation,
    starts: PyReadonlyArray2<'py, f64>,
    goals: PyReadonlyArray2<'py, f64>,
    #[pyo3(from_py_with = threads_arg)] threads: Option<usize>,
    margin_m: f64,
    dt_s: f64,
    blend: &str,
    turning_radius_m: f64,
    min_turning_radius_m: f64,
    #[pyo3(from_py_with = k_arg)] k: u32,
    children: &str,
    #[pyo3(from_py_with = max_expansions_arg)] max_expansions: u64,
) -> PyResult<Bound<'py, PyList>> {
    let (starts, goals) = (poses(py, "starts", &starts)?, poses(py, "goals", &goals)?);
    if starts.len() != goals.len() {
        return Err(raise(
            py,
            "InvalidArrayError",
            format!(
                "starts and goals must have the same number of rows, got {} and {}",
                starts.len(),
                goals.len()
            ),
        ));
    }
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
    // A route end the bindings refuse stays the error of its own route.
    let ends: Vec<Result<_, PlanError>> = starts
        .iter()
        .zip(&goals)
        .map(|(&s, &g)| Ok((route_end(s)?, route_end(g)?)))
        .collect();
    let routes: Vec<_> = ends
        .iter()
        .filter_map(|e| e.as_ref().ok().copied())
        .collect();
    let threads = thread_count(threads);
    let (m, f) = (&map.map, &formation.inner);
    let planned = guarded_detached(py, || plan_batch(m, f, &routes, &opts, threads))?;
    let mut planned = planned.into_iter();
    let out = PyList::empty(py);
    for end in ends {
        let result = match end {
            Ok(_) => planned.next().expect("one result per route"),
            Err(e) => Err(e),
        };
        match result {
            Ok(plan) => out.append(PyFormationPlan::new(f, plan))?,
            Err(e) => out.append(to_py(py, e).into_value(py))?,
        }
    }
    Ok(out)
}
