//! The one mapping from `PlanError` (and panics) to the exception tree of `formation._errors`.

use formation_core::PlanError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The exception class of `formation._errors` for each error kind. New variants fall into the
/// catch-all until they get a class of their own.
pub(crate) fn class_name(e: &PlanError) -> &'static str {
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
        PlanError::BatchThreads { .. } => "InvalidParameterError",
        PlanError::IndexMismatch { .. } => "InternalError",
        PlanError::StartIsGoal { .. } => "StartIsGoalError",
        PlanError::FormationDoesNotFit { .. } => "FormationDoesNotFitError",
        PlanError::TooManySamples { .. } => "TooManySamplesError",
        PlanError::OffsetAtTurnCentre { .. } => "OffsetAtTurnCentreError",
        _ => "FormationError",
    }
}

/// An exception of class `name` of `formation._errors`.
pub(crate) fn raise(py: Python<'_>, name: &str, message: String) -> PyErr {
    match py.import("formation._errors").and_then(|m| m.getattr(name)) {
        Ok(cls) => PyErr::from_type(cls.cast_into().expect("an exception class"), message),
        Err(e) => e,
    }
}

/// An `InvalidParameterError`.
pub(crate) fn invalid(py: Python<'_>, message: String) -> PyErr {
    raise(py, "InvalidParameterError", message)
}

pub(crate) fn to_py(py: Python<'_>, e: PlanError) -> PyErr {
    raise(py, class_name(&e), e.to_string())
}

/// What a guarded call gives back: its result, or the message of the panic it raised.
pub(crate) type Outcome<T> = Result<Result<T, PlanError>, String>;

/// Runs `f` under `catch_unwind`; a panic becomes its message.
pub(crate) fn unwind_guard<T>(f: impl FnOnce() -> Result<T, PlanError>) -> Outcome<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into())
    })
}

/// The one mapping of outcomes to Python: a `PlanError` to its exception, a panic to `InternalError`.
pub(crate) fn to_py_result<T>(py: Python<'_>, outcome: Outcome<T>) -> PyResult<T> {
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
pub(crate) fn guarded<T>(py: Python<'_>, f: impl FnOnce() -> Result<T, PlanError>) -> PyResult<T> {
    to_py_result(py, unwind_guard(f))
}

/// Like [`guarded`], with the GIL released for the duration of `f`.
pub(crate) fn guarded_detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, PlanError> + Send,
) -> PyResult<T> {
    let outcome = py.detach(|| unwind_guard(f));
    to_py_result(py, outcome)
}
