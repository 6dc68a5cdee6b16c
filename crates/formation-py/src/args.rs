//! Argument checks: every bad argument becomes a typed `FormationError` subclass that names the
//! argument, before anything reaches the core.

use crate::errors::invalid;
use formation_core::formation::{Blend, FormationOptions};
use formation_core::plan::RouteEnd;
use formation_core::search::{Children, Heuristic, SearchOptions};
use formation_core::smooth::Pose;
use formation_core::PlanError;
use pyo3::prelude::*;
use pyo3::types::PyBool;

/// The smallest sampling step the bindings accept, seconds. Smaller steps are refused before
/// planning, because the samples of a long route would not fit in memory.
pub(crate) const MIN_DT_S: f64 = 1e-3;

/// The most samples per robot the bindings produce (`duration_s / dt_s + 1`); a plan that would
/// need more is refused with `InvalidParameterError` before its arrays are allocated.
pub(crate) const MAX_SAMPLES: usize = 5_000_000;

/// `ob` as an integer in `[lo, hi]`, or an `InvalidParameterError` naming `name`.
pub(crate) fn int_value(ob: &Bound<'_, PyAny>, name: &str, lo: i64, hi: i64) -> PyResult<i64> {
    let py = ob.py();
    let value = if ob.is_instance_of::<PyBool>() {
        None
    } else {
        ob.extract::<i64>().ok()
    };
    match value {
        Some(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(invalid(
            py,
            format!(
                "{name} must be an integer in [{lo}, {hi}], got {}",
                repr(ob)
            ),
        )),
    }
}

fn repr(ob: &Bound<'_, PyAny>) -> String {
    ob.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Extractors for `#[pyo3(from_py_with = ...)]`, one per argument so the message names it.
pub(crate) fn k_arg(ob: &Bound<'_, PyAny>) -> PyResult<u32> {
    Ok(int_value(ob, "k", 0, u32::MAX as i64)? as u32)
}

pub(crate) fn max_expansions_arg(ob: &Bound<'_, PyAny>) -> PyResult<u64> {
    Ok(int_value(ob, "max_expansions", 0, i64::MAX)? as u64)
}

pub(crate) fn n_arg(ob: &Bound<'_, PyAny>) -> PyResult<usize> {
    Ok(int_value(ob, "n", 0, u32::MAX as i64)? as usize)
}

/// `threads`: `None` (one per core) or an integer >= 1.
pub(crate) fn threads_arg(ob: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    if ob.is_none() {
        return Ok(None);
    }
    Ok(Some(int_value(ob, "threads", 1, 1024)? as usize))
}

/// The thread count of a batch: `threads`, or one per core.
pub(crate) fn thread_count(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `dt_s` must be finite and at least [`MIN_DT_S`].
pub(crate) fn check_dt(py: Python<'_>, dt_s: f64) -> PyResult<()> {
    if dt_s.is_finite() && dt_s >= MIN_DT_S {
        Ok(())
    } else {
        Err(invalid(
            py,
            format!("dt_s must be finite and >= {MIN_DT_S} s (formation.MIN_DT_S), got {dt_s}"),
        ))
    }
}

/// The number of samples at `dt_s` over `duration_s`, or `Err` past [`MAX_SAMPLES`].
pub(crate) fn sample_count(duration_s: f64, dt_s: f64) -> Result<usize, PlanError> {
    let n = (duration_s / dt_s).ceil();
    if n.is_finite() && n < MAX_SAMPLES as f64 {
        Ok(n as usize + 1)
    } else {
        Err(PlanError::InvalidParameter {
            name: "dt_s",
            value: dt_s,
            expected: "large enough for at most formation.MAX_SAMPLES samples over the plan",
        })
    }
}

/// A route end `(x_m, y_m, theta_rad)` of a formation plan: a NaN heading means "along the first
/// / last leg of the path" (`RouteEnd::heading_rad = None`).
pub(crate) fn route_end((x, y, theta): (f64, f64, f64)) -> Result<RouteEnd, PlanError> {
    Ok(RouteEnd {
        x_m: x,
        y_m: y,
        heading_rad: (!theta.is_nan()).then_some(theta),
    })
}

/// A pose `(x_m, y_m, theta_rad)` of a reference plan (`Planner.plan`, the paper's pipeline),
/// which needs both headings: a NaN heading is refused with a typed error.
pub(crate) fn route_pose((x, y, theta): (f64, f64, f64)) -> Result<Pose, PlanError> {
    if theta.is_nan() {
        return Err(PlanError::InvalidParameter {
            name: "theta_rad",
            value: theta,
            expected: "a heading (Planner.plan needs both headings; plan_formation accepts NaN)",
        });
    }
    Ok(Pose::new(x, y, theta))
}

/// The search options of the keyword arguments.
#[allow(clippy::too_many_arguments)]
pub(crate) fn search_options(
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
        "auto" => Children::Auto,
        "jps" => Children::Jps,
        "subgoal" => Children::Subgoal,
        "ring" => Children::Ring,
        "compass" => Children::Compass,
        other => {
            return Err(invalid(
                py,
                format!(
                    "children must be 'auto' (the default), 'jps', 'subgoal', 'ring' or 'compass', got {other:?}"
                ),
            ))
        }
    };
    let heuristic = match heuristic {
        "euclidean" => Heuristic::Euclidean,
        "case1" => Heuristic::Case1 { turning_radius_m },
        other => {
            return Err(invalid(
                py,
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
        lattice_fallback: true,
    })
}

/// The keyword options of `plan_formation` (and `plan_batch`, `Planner.plan_formation`).
#[derive(Clone, Copy)]
pub(crate) struct FormationArgs<'a> {
    pub margin_m: f64,
    pub dt_s: f64,
    pub blend: &'a str,
    pub turning_radius_m: f64,
    pub min_turning_radius_m: f64,
    pub k: u32,
    pub children: &'a str,
    pub max_expansions: u64,
}

impl FormationArgs<'_> {
    /// The core's options, or the typed error of the first bad argument.
    pub(crate) fn options(&self, py: Python<'_>) -> PyResult<FormationOptions> {
        check_dt(py, self.dt_s)?;
        let blend = match self.blend {
            "cubic" => Blend::Cubic,
            "quintic" => Blend::Quintic,
            other => {
                return Err(invalid(
                    py,
                    format!("blend must be 'cubic' or 'quintic', got {other:?}"),
                ))
            }
        };
        let mut opts = FormationOptions {
            margin_m: self.margin_m,
            dt_s: self.dt_s,
            blend,
            ..FormationOptions::default()
        };
        opts.reference.search = search_options(
            py,
            self.k,
            self.children,
            "case1",
            self.turning_radius_m,
            1.0,
            0.0,
            true,
            true,
            self.max_expansions,
        )?;
        opts.reference.smooth.turning_radius_m = self.turning_radius_m;
        opts.reference.smooth.min_turning_radius_m = self.min_turning_radius_m;
        Ok(opts)
    }
}
