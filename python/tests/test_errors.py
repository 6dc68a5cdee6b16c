"""The bad-input catalogue through Python: each raises its documented class, never a panic."""

import numpy as np
import pytest

import formation
from formation import _errors as E

OPEN = np.zeros((20, 30), dtype=bool)


def open_map():
    return formation.map_from_array(OPEN, resolution_m=0.1)


def planner():
    return formation.Planner(open_map())


CASES = [
    ("wrong dtype", lambda: formation.map_from_array(OPEN.astype(np.float32)), E.InvalidArrayError),
    ("wrong ndim", lambda: formation.map_from_array(np.zeros(10, dtype=bool)), E.InvalidArrayError),
    ("non-contiguous", lambda: formation.map_from_array(np.zeros((20, 30), dtype=bool)[:, ::2]), E.InvalidArrayError),
    ("not an array", lambda: formation.map_from_array([[0, 1]]), E.InvalidArrayError),
    ("non-finite resolution", lambda: formation.map_from_array(OPEN, resolution_m=float("nan")), E.InvalidParameterError),
    ("zero resolution", lambda: formation.map_from_array(OPEN, resolution_m=0.0), E.InvalidParameterError),
    ("non-finite origin", lambda: formation.map_from_array(OPEN, origin=(float("inf"), 0.0)), E.InvalidParameterError),
    ("empty grid", lambda: formation.map_from_array(np.zeros((0, 5), dtype=bool)), E.EmptyGridError),
    ("missing file", lambda: formation.load_map("/nonexistent/x.map"), E.MapFileError),
    ("unknown format", lambda: formation.load_map("x.txt"), E.MapFileError),
    ("k = 0", lambda: planner().search((0.5, 0.5), (2.5, 1.5), k=0), E.ZeroStepError),
    ("k too large", lambda: planner().search((0.5, 0.5), (2.5, 1.5), k=100000), E.StepTooLargeError),
    ("bad children", lambda: planner().search((0.5, 0.5), (2.5, 1.5), children="hex"), E.InvalidParameterError),
    ("negative clearance", lambda: planner().search((0.5, 0.5), (2.5, 1.5), clearance_m=-1.0), E.InvalidParameterError),
    ("start outside", lambda: planner().search((-0.5, 0.5), (2.5, 1.5)), E.OutsideMapError),
    ("nan goal", lambda: planner().search((0.5, 0.5), (float("nan"), 1.5)), E.NonFinitePointError),
    ("start too close", lambda: planner().search((0.05, 0.5), (2.5, 1.5), clearance_m=0.1), E.EndpointBlockedError),
    ("budget", lambda: planner().search((0.5, 0.5), (2.5, 1.5), k=1, children="ring", max_expansions=1, goal_visibility_stop=False), E.ExpansionBudgetError),
    ("bad radius", lambda: planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), turning_radius_m=-1.0), E.InvalidParameterError),
    ("bad floor", lambda: planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), min_turning_radius_m=0.0), E.InvalidParameterError),
    ("bad speed", lambda: planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), v_max_mps=0.0), E.InvalidParameterError),
    ("bad dt", lambda: planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), dt_s=0.0), E.InvalidParameterError),
    ("empty formation", lambda: formation.Formation([]), E.EmptyFormationError),
    ("overlap", lambda: formation.Formation.preset("column", 2, 0.2, 0.15), E.RobotsOverlapError),
    ("bad spacing", lambda: formation.Formation.preset("wedge", 3, float("nan"), 0.15), E.InvalidParameterError),
    ("bad radius robot", lambda: formation.Formation.preset("wedge", 3, 0.6, -0.15), E.InvalidParameterError),
    ("unknown shape", lambda: formation.Formation.preset("blob"), E.InvalidParameterError),
    ("missing offset", lambda: formation.Formation([{"p_m": 0.0}]), E.InvalidParameterError),
    ("bad scenario", lambda: formation.paper_scenario("C"), E.InvalidParameterError),
]


@pytest.mark.parametrize("name,call,cls", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_its_class(name, call, cls):
    with pytest.raises(cls) as info:
        call()
    assert isinstance(info.value, formation.FormationError)
    assert str(info.value)
    assert type(info.value).__name__ != "PanicException"


def test_input_errors_are_value_errors_and_planning_failures_are_not():
    assert issubclass(E.OutsideMapError, ValueError)
    assert issubclass(E.InvalidArrayError, ValueError)
    assert not issubclass(E.NoPathError, ValueError)
    assert not issubclass(E.FormationBlockedError, ValueError)


def test_no_path_and_blocked_formation():
    occ = np.zeros((20, 30), dtype=bool)
    occ[:, 15] = True
    m = formation.map_from_array(occ, resolution_m=0.1)
    with pytest.raises(E.NoPathError, match="no path"):
        formation.Planner(m).search((0.5, 0.5), (2.5, 1.5))
    big = formation.Formation([{"p_m": 0.0, "q_m": 0.0}, {"p_m": -0.7, "q_m": 0.0, "radius_m": 0.3}])
    mA, _, start, goal = formation.paper_scenario("A")
    with pytest.raises(E.FormationBlockedError, match="R2 cannot pass"):
        formation.plan_formation(mA, big, start, goal)


def test_a_rust_panic_is_an_internal_error_not_a_panic_exception():
    with pytest.raises(E.InternalError, match="deliberate test panic"):
        formation._formation._panic_for_test()
    try:
        formation._formation._panic_for_test()
    except Exception as e:  # noqa: BLE001 - exactly what PanicException would slip past
        assert isinstance(e, formation.FormationError)
