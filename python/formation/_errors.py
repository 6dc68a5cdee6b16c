"""The exception tree of formation: one class per error kind of the Rust core.

Every class derives from :class:`FormationError`. Those raised because the input was wrong also
derive from :class:`ValueError`; planning failures (no path, blocked formation) do not.
"""

from __future__ import annotations


class FormationError(Exception):
    """Base class of every error formation raises."""


class InvalidInputError(FormationError, ValueError):
    """The input was wrong: a bad parameter, array, map file, point or formation."""


class InvalidArrayError(InvalidInputError):
    """A numpy array has the wrong dtype, shape or memory layout, or non-finite values."""


class EmptyGridError(InvalidInputError):
    """The grid has zero width or height."""


class CellCountMismatchError(InvalidInputError):
    """The cells do not number width x height."""


class MapTooLargeError(InvalidInputError):
    """The map has more cells than the planner accepts."""


class InvalidParameterError(InvalidInputError):
    """A numeric option is NaN, infinite or out of range."""


class ZeroStepError(InvalidInputError):
    """The loose A* step k is 0."""


class StepTooLargeError(InvalidInputError):
    """The loose A* step k is above the supported maximum."""


class OutsideMapError(InvalidInputError):
    """The start or goal lies outside the map."""


class NonFinitePointError(InvalidInputError):
    """The start or goal is not finite."""


class EndpointBlockedError(InvalidInputError):
    """The start or goal is occupied or closer than the clearance to an obstacle."""


class TooFewWaypointsError(InvalidInputError):
    """Smoothing needs at least two way-points."""


class CoincidentWaypointsError(InvalidInputError):
    """Two consecutive way-points coincide."""


class EmptyFormationError(InvalidInputError):
    """A formation has no robots."""


class RobotsOverlapError(InvalidInputError):
    """Two robots overlap at their nominal offsets."""


class MapFileError(InvalidInputError):
    """A map or scenario file could not be read or parsed."""


class ScenarioFileError(InvalidInputError):
    """A scenario file (TOML) is malformed: the message names the file, the line and the key."""


class StartIsGoalError(InvalidInputError):
    """The start and goal positions coincide."""


class TooManySamplesError(InvalidParameterError):
    """dt_s is so small that the plan would have more samples than the documented cap."""


class PlanningError(FormationError):
    """The input was valid but no plan was found."""


class NoPathError(PlanningError):
    """The search emptied its open list at every step size."""


class ExpansionBudgetError(PlanningError):
    """The search reached its expansion budget."""


class SmoothingFailedError(PlanningError):
    """Algorithm 2 reached its radius floor without a collision-free option."""


class FormationBlockedError(PlanningError):
    """A robot cannot pass even in a column, or does not fit at its start or goal."""


class FormationDoesNotFitError(FormationBlockedError):
    """Not even a column of the formation fits at the start or goal: move that end or turn its heading."""


class OffsetAtTurnCentreError(PlanningError):
    """A robot's lateral offset would reach the centre of a turn (q K -> 1)."""


class RobotsTooCloseError(PlanningError):
    """Re-spacing along the path could not keep two robots apart."""


class LimitExceededError(PlanningError):
    """A robot's sampled trajectory would exceed one of its limits."""


class InternalError(FormationError):
    """A bug in formation (a Rust panic, caught before it reached Python). Please report it."""


__all__ = [name for name in dir() if name.endswith("Error")]
