"""Random maps and formations: every plan replays with no contact; failures are typed."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import formation


@st.composite
def worlds(draw):
    w, h = 160, 100
    occ = np.zeros((h, w), dtype=bool)
    for _ in range(draw(st.integers(0, 5))):
        x = draw(st.integers(40, w - 40))
        y = draw(st.integers(5, h - 5))
        occ[max(0, y - draw(st.integers(2, 15))):y, x:x + draw(st.integers(2, 12))] = True
    shape = draw(st.sampled_from(["wedge", "line", "column", "diamond", "square"]))
    n = 4 if shape in ("diamond", "square") else draw(st.integers(1, 4))
    radius = draw(st.floats(0.08, 0.15))
    spacing = draw(st.floats(3.0, 4.5)) * radius
    start = (draw(st.floats(1.5, 2.0)), draw(st.floats(1.8, 3.2)), draw(st.floats(-0.4, 0.4)))
    goal = (draw(st.floats(6.0, 7.0)), draw(st.floats(1.8, 3.2)), draw(st.floats(-0.4, 0.4)))
    return occ, shape, n, radius, spacing, start, goal


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_every_plan_replays_without_contact(world):
    occ, shape, n, radius, spacing, start, goal = world
    m = formation.map_from_array(occ, resolution_m=0.05)
    f = formation.Formation.preset(shape, n, spacing, radius)
    try:
        plan = formation.plan_formation(m, f, start, goal)
    except formation.FormationError as e:
        assert type(e).__name__.endswith("Error") and str(e)
        return
    rep = formation.replay(m, plan)
    assert rep["contacts"] == []
    assert rep["min_obstacle_clearance_m"] > 0 and rep["min_separation_m"] > 0
