//! Python bindings of `formation` (the private native module `formation._formation`).
//!
//! Conversion only (DESIGN.md section 11): numpy arrays and keyword options in, numpy arrays and
//! dicts out, one mapping from `PlanError` to the exception tree of `formation._errors`, and
//! argument checks that turn every bad argument into a typed `FormationError` before the core
//! sees it. Every entry point runs inside `catch_unwind`, so a Rust panic surfaces as
//! `formation.InternalError`, never as pyo3's `PanicException`. Planning releases the GIL.
//!
//! - [`args`]: integer, dt_s and route-end checks; [`errors`]: exceptions and guards.
//! - [`map`]: `Map`; [`planner`]: `Planner` (thread-safe workspace pools);
//!   [`formation`]: `Formation`, `FormationPlan`, `plan_formation`, `replay`;
//!   [`batch`]: `plan_batch` over a thread pool (section 12).
#![forbid(unsafe_code)]

mod args;
mod batch;
mod errors;
mod formation;
mod map;
mod planner;

use errors::guarded;
use formation_core::PlanError;
use pyo3::prelude::*;

/// Panics inside the guard, to prove that no panic reaches Python as `PanicException`.
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), PlanError> {
        panic!("deliberate test panic")
    })
}

#[pymodule]
fn _formation(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<map::Map>()?;
    m.add_class::<planner::Planner>()?;
    m.add_class::<formation::PyFormation>()?;
    m.add_class::<formation::PyFormationPlan>()?;
    m.add_function(wrap_pyfunction!(formation::py_plan_formation, m)?)?;
    m.add_function(wrap_pyfunction!(formation::py_replay, m)?)?;
    m.add_function(wrap_pyfunction!(formation::paper_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(batch::_plan_batch, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add("MIN_DT_S", args::MIN_DT_S)?;
    m.add("MAX_SAMPLES", args::MAX_SAMPLES)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
