"""plan_batch and Planner.search_batch: one-by-one results bit for bit, errors in place, pickling,
a Planner shared between threads, and typed errors for every bad argument."""

import math
import pickle
import threading

import numpy as np
import pytest

import formation

OPTS = dict(k=8, children="compass")


def berlin_routes(shared, n, buckets=range(10, 31)):
    """The first n open-space routes (no blocked cell within 2.5 m) of the given buckets."""
    m = formation.load_map(shared / "movingai/maps/street/Berlin_0_512.map")
    rows = (shared / "movingai/scen/street/Berlin_0_512.map.scen").read_text().splitlines()[1:]
    starts, goals = [], []
    for r in rows:
        f = r.split("\t")
        if int(f[0]) not in buckets:
            continue
        s = (int(f[4]) + 0.5, m.height - 1 - int(f[5]) + 0.5)
        g = (int(f[6]) + 0.5, m.height - 1 - int(f[7]) + 0.5)
        if m.point_is_free(s, 2.5) and m.point_is_free(g, 2.5):
            h = math.atan2(g[1] - s[1], g[0] - s[0])
            starts.append((*s, h))
            goals.append((*g, h))
        if len(starts) == n:
            break
    assert len(starts) == n
    return m, np.array(starts), np.array(goals)


@pytest.fixture(scope="module")
def berlin(shared):
    return berlin_routes(shared, 8)


def same_plan(a, b):
    assert a.names == b.names and a.shapes == b.shapes and a.adjusted == b.adjusted
    assert a.duration_s == b.duration_s and a.reference_length_m == b.reference_length_m
    for name in a.names:
        x, y = a.samples[name], b.samples[name]
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name


def test_plan_batch_is_plan_formation_bit_for_bit_with_errors_in_place(berlin):
    m, starts, goals = berlin
    f = formation.Formation.preset("wedge", n=3)
    starts = np.insert(starts, 2, [-4.0, 3.0, 0.0], axis=0)  # outside the map
    goals = np.insert(goals, 2, goals[0], axis=0)
    starts = np.insert(starts, 5, [starts[0][0], starts[0][1], np.nan], axis=0)  # NaN heading
    goals = np.insert(goals, 5, goals[0], axis=0)
    one = []
    for s, g in zip(starts, goals):
        try:
            one.append(formation.plan_formation(m, f, tuple(s), tuple(g), **OPTS))
        except formation.FormationError as e:
            one.append(e)
    assert isinstance(one[2], formation.OutsideMapError)
    assert isinstance(one[5], formation.FormationPlan)  # NaN heading: along the first leg
    assert sum(isinstance(r, formation.FormationPlan) for r in one) >= 7
    for threads in (1, 2):
        batch = formation.plan_batch(m, f, starts, goals, threads=threads, **OPTS)
        assert len(batch) == len(one)
        for b, o in zip(batch, one):
            if isinstance(o, formation.FormationPlan):
                same_plan(b, o)
            else:
                assert type(b) is type(o) and str(b) == str(o)
    assert formation.batch_digest(batch) == formation.batch_digest(one)
    # Sequences of tuples work the same as arrays.
    tuples = formation.plan_batch(m, f, [tuple(s) for s in starts[:2]], [tuple(g) for g in goals[:2]], **OPTS)
    assert formation.batch_digest(tuples) == formation.batch_digest(one[:2])


def test_plan_batch_rejects_bad_shapes_and_options(berlin):
    m, starts, goals = berlin
    f = formation.Formation.preset("wedge")
    with pytest.raises(formation.InvalidArrayError, match=r"shape \(N, 3\)"):
        formation.plan_batch(m, f, starts[:, :2], goals[:, :2])
    with pytest.raises(formation.InvalidArrayError, match="same number of rows"):
        formation.plan_batch(m, f, starts[:3], goals[:2])
    with pytest.raises(formation.InvalidArrayError):
        formation.plan_batch(m, f, [("a", 1, 2)], [(1, 2, 3)])
    with pytest.raises(formation.InvalidParameterError, match="threads"):
        formation.plan_batch(m, f, starts, goals, threads=0)
    with pytest.raises(formation.InvalidParameterError, match="blend"):
        formation.plan_batch(m, f, starts, goals, blend="linear")
    assert formation.plan_batch(m, f, np.zeros((0, 3)), np.zeros((0, 3))) == []


def test_search_batch_is_search_bit_for_bit(berlin):
    m, starts, goals = berlin
    p = formation.Planner(m)
    s = [tuple(x[:2]) for x in starts] + [(1e4, 1.0)]
    g = [tuple(x[:2]) for x in goals] + [(2.0, 2.0)]
    batch = p.search_batch(s, g, threads=2, clearance_m=0.4, **OPTS)
    assert isinstance(batch[-1], formation.OutsideMapError)
    for (a, b), got in zip(zip(s[:-1], g[:-1]), batch):
        wps, stats = p.search(a, b, clearance_m=0.4, **OPTS)
        assert got[0].tobytes() == wps.tobytes() and got[1] == stats


def test_pickles_round_trip_exactly(berlin):
    m, starts, goals = berlin
    f = formation.Formation([{"p_m": 0.0, "q_m": 0.0, "name": "lead", "priority": 2},
                             {"p_m": -0.6, "q_m": 0.5, "radius_m": 0.2, "v_max_mps": 0.4},
                             {"p_m": -0.6, "q_m": -0.5, "priority": 7}], shape_name="vee")
    m2, f2 = pickle.loads(pickle.dumps(m)), pickle.loads(pickle.dumps(f))
    assert (m2.width, m2.height, m2.resolution_m, m2.origin) == (m.width, m.height, m.resolution_m, m.origin)
    assert (m2.occupied() == m.occupied()).all()
    assert f2.robots == f.robots and f2.shape_name == "vee"
    plan = formation.plan_formation(m, f, tuple(starts[0]), tuple(goals[0]), **OPTS)
    same_plan(pickle.loads(pickle.dumps(plan)), plan)
    same_plan(formation.plan_formation(m2, f2, tuple(starts[0]), tuple(goals[0]), **OPTS), plan)
    assert formation.replay(m, pickle.loads(pickle.dumps(plan))) == formation.replay(m, plan)


def test_one_planner_shared_by_threads(berlin):
    m, starts, goals = berlin
    p = formation.Planner(m)
    f = formation.Formation.preset("wedge")
    expected = [p.search(tuple(s[:2]), tuple(g[:2]), **OPTS)[0].tobytes() for s, g in zip(starts, goals)]
    expected_plan = p.plan(tuple(starts[0]), tuple(goals[0]), **OPTS)["samples"].tobytes()
    errors, got = [], {}

    def work(i):
        try:
            for j in range(len(starts)):
                got[(i, j)] = p.search(tuple(starts[j][:2]), tuple(goals[j][:2]), **OPTS)[0].tobytes()
            got[(i, "plan")] = p.plan(tuple(starts[0]), tuple(goals[0]), **OPTS)["samples"].tobytes()
            got[(i, "formation")] = p.plan_formation(f, tuple(starts[1]), tuple(goals[1]), **OPTS)
        except Exception as e:  # noqa: BLE001 (any error fails the test below)
            errors.append(e)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert errors == []
    for i in range(4):
        assert [got[(i, j)] for j in range(len(starts))] == expected
        assert got[(i, "plan")] == expected_plan
        same_plan(got[(i, "formation")], formation.plan_formation(m, f, tuple(starts[1]), tuple(goals[1]), **OPTS))


BAD_INTS = [-1, 2**70, 1.5, "4", True, None]


@pytest.mark.parametrize("bad", BAD_INTS)
def test_bad_ints_are_typed_errors(bad):
    m = formation.map_from_array(np.zeros((20, 20), dtype=bool), resolution_m=0.5)
    p = formation.Planner(m)
    f = formation.Formation.preset("wedge")
    calls = [
        lambda: p.search((1, 1), (8, 8), k=bad),
        lambda: p.search((1, 1), (8, 8), max_expansions=bad),
        lambda: p.plan((1, 1, 0), (8, 8, 0), k=bad),
        lambda: p.plan_formation(f, (2, 2, 0), (8, 8, 0), k=bad),
        lambda: formation.plan_formation(m, f, (2, 2, 0), (8, 8, 0), k=bad),
        lambda: formation.plan_batch(m, f, [(2, 2, 0)], [(8, 8, 0)], k=bad),
        lambda: formation.Formation.preset("wedge", n=bad),
        lambda: formation.Formation([{"p_m": 0, "q_m": 0, "priority": bad}]),
    ]
    if bad is not None:  # threads=None means one per core
        calls.append(lambda: formation.plan_batch(m, f, [(2, 2, 0)], [(8, 8, 0)], threads=bad))
    for call in calls:
        with pytest.raises(formation.InvalidParameterError, match="must be an integer in"):
            call()


def test_tiny_dt_and_too_many_samples_are_typed_errors():
    m = formation.map_from_array(np.zeros((20, 200), dtype=bool), resolution_m=0.5)
    f = formation.Formation.preset("wedge")
    for dt in (1e-9, 0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(formation.InvalidParameterError, match="dt_s"):
            formation.plan_formation(m, f, (2, 5, 0), (90, 5, 0), dt_s=dt)
        with pytest.raises(formation.InvalidParameterError, match="dt_s"):
            formation.Planner(m).plan((2, 5, 0), (90, 5, 0), dt_s=dt)
    # At the smallest step, a slow 88 m route needs more than MAX_SAMPLES samples.
    with pytest.raises(formation.InvalidParameterError, match="MAX_SAMPLES"):
        formation.Planner(m).plan((2, 5, 0), (90, 5, 0), dt_s=formation.MIN_DT_S, constant_speed_mps=0.01)


@pytest.mark.parametrize("kw,match", [
    (dict(v_max_mps=float("nan")), "v_max_mps"), (dict(a_max_mps2=float("inf")), "a_max_mps2"),
    (dict(spacing_m=float("nan")), "spacing"), (dict(robot_radius_m=-1.0), "radius"),
])
def test_non_finite_formation_values_are_typed(kw, match):
    with pytest.raises(formation.InvalidParameterError, match=match):
        formation.Formation.preset("wedge", **kw)
