"""Round trips of the API, results equal to the Rust ones, errors, threads."""

import math
import threading

import numpy as np
import pytest

import formation


def open_map(h=40, w=60, res=0.1):
    return formation.map_from_array(np.zeros((h, w), dtype=bool), resolution_m=res)


def test_map_round_trip():
    occ = np.zeros((30, 50), dtype=bool)
    occ[10:20, 25] = True
    m = formation.map_from_array(occ, resolution_m=0.2, origin=(-1.0, 2.0))
    assert (m.width, m.height, m.resolution_m, m.origin) == (50, 30, 0.2, (-1.0, 2.0))
    np.testing.assert_array_equal(m.occupied(), occ)
    u8 = formation.map_from_array(occ.astype(np.uint8) * 255, resolution_m=0.2, origin=(-1.0, 2.0))
    np.testing.assert_array_equal(u8.occupied(), occ)
    # Row 0 is the bottom row: the wall at ix = 25 spans y in [-1 + 10*0.2, ...] = [4, 6].
    x = -1.0 + 25.5 * 0.2
    assert not m.segment_is_free((x - 1, 5.0), (x + 1, 5.0))
    assert m.segment_is_free((x - 1, 2.5), (x + 1, 2.5))


def test_files_load(shared):
    m = formation.load_map(shared / "movingai/maps/dao/arena.map")
    assert (m.width, m.height) == (49, 49)
    r = formation.load_map(str(shared / "rosmaps/turtlebot3_world/map.yaml"))
    assert (r.width, r.height, r.resolution_m, r.origin) == (384, 384, 0.05, (-10.0, -10.0))


def test_search_matches_rust_pinned_effort(shared):
    """k = 1 exact A* from Python: the optimal lengths of the scenario file and the total effort
    the Rust test pins (26,485 expansions on arena)."""
    m = formation.load_map(shared / "movingai/maps/dao/arena.map")
    planner = formation.Planner(m)
    total = 0
    lines = (shared / "movingai/scen/dao/arena.map.scen").read_text().splitlines()[1:]
    for line in lines:
        f = line.split("\t")
        sx, sy, gx, gy, opt = int(f[4]), int(f[5]), int(f[6]), int(f[7]), float(f[8])
        start, goal = (sx + 0.5, 49 - 1 - sy + 0.5), (gx + 0.5, 49 - 1 - gy + 0.5)
        wps, stats = planner.search(start, goal, k=1, children="ring", heuristic="euclidean", goal_visibility_stop=False, reduce=False)
        assert wps.shape[1] == 2 and wps.dtype == np.float64
        assert tuple(wps[0]) == start and tuple(wps[-1]) == goal
        length = float(np.sum(np.hypot(*np.diff(wps, axis=0).T)))
        assert abs(length - opt) <= 1e-3 * max(opt, 1.0)
        total += stats["expansions"]
    assert total == 26_485


def test_plan_reference_round_trip():
    planner = formation.Planner(open_map())
    r = planner.plan((0.5, 0.5, 0.0), (5.0, 3.5, math.pi / 2), clearance_m=0.1, turning_radius_m=0.5)
    s = r["samples"]
    assert s.shape[1] == 6 and s[0, 0] == 0.0
    assert np.allclose(s[-1, 1:3], (5.0, 3.5), atol=1e-9)
    assert np.all(s[:, 4] <= 0.5 + 1e-12)
    assert r["max_abs_curvature"] <= 1 / 0.05 + 1e-9
    assert r["duration_s"] > 0 and r["length_m"] >= math.hypot(4.5, 3.0)


def test_paper_scenarios_equal_the_rust_example():
    # The same facts the Rust corridor example prints.
    for name, shapes, adjusted in (("A", ["wedge", "column", "wedge"], ["R2", "R3"]), ("B", ["wedge", "narrow", "wedge"], ["R2"])):
        m, f, start, goal = formation.paper_scenario(name)
        plan = formation.plan_formation(m, f, start, goal)
        assert plan.shapes == shapes and plan.adjusted == adjusted
        rep = formation.replay(m, plan)
        assert rep["contacts"] == [] and rep["limit_violations"] == 0
        assert rep["min_obstacle_clearance_m"] >= 0.05 - 1e-9 and rep["min_separation_m"] >= 0.05 - 1e-9
        # Between samples: lower bounds, within a millimetre of the sampled minima here.
        assert rep["between_sample_contacts"] == 0
        assert 0 < rep["min_swept_obstacle_clearance_m"] <= rep["min_obstacle_clearance_m"]
        assert rep["min_obstacle_clearance_m"] - rep["min_swept_obstacle_clearance_m"] < 1e-3
        assert 0 < rep["min_swept_separation_m"] <= rep["min_separation_m"]
        s = plan.samples
        assert list(s) == ["R1", "R2", "R3"] and all(a.shape[1] == 8 for a in s.values())


def test_formations_round_trip():
    f = formation.Formation.preset("diamond", n=4, spacing_m=0.7, robot_radius_m=0.2)
    assert len(f) == 4 and f.shape_name == "diamond"
    g = formation.Formation(f.robots, shape_name="mine")
    assert g.robots == f.robots
    h = formation.Formation([{"p_m": 0.0, "q_m": 0.0}, {"p_m": -1.0, "q_m": 0.5, "radius_m": 0.2}])
    assert [r["name"] for r in h.robots] == ["R1", "R2"]


def test_a_start_facing_a_wall_turns_on_the_spot_first():
    """A formation parked 1-2 m in front of a wall, the goal behind it: no plan along the start
    heading fits, so it turns on the spot about the reference point first. The turn is reported,
    counted in the duration, survives pickling, and its samples stand still and rotate rigidly."""
    import pickle

    occ = np.zeros((20, 20), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[4:16, 7] = True  # the wall at x in [7, 8] m
    m = formation.map_from_array(occ, resolution_m=1.0)
    for shape, n, spacing, radius, start in (("wedge", 3, 0.6, 0.15, (6.0, 8.5, -0.5)),
                                             ("diamond", 4, 1.0, 0.25, (5.0, 8.5, 0.0))):
        f = formation.Formation.preset(shape, n=n, spacing_m=spacing, robot_radius_m=radius)
        plan = formation.plan_formation(m, f, start, (2.5, 10.5, math.pi))
        assert 0.0 < plan.start_turn_s < plan.duration_s
        assert pickle.loads(pickle.dumps(plan)).start_turn_s == plan.start_turn_s
        r = formation.replay(m, plan)
        assert r["contacts"] == [] and r["limit_violations"] == 0
        s = plan.samples
        turning = [s[name][s[name][:, 0] <= plan.start_turn_s] for name in plan.names]
        # Rigid: every pair of robots keeps its distance through the turn.
        for i in range(n):
            for j in range(i + 1, n):
                d = np.hypot(*(turning[i][:, 1:3] - turning[j][:, 1:3]).T)
                assert np.ptp(d) < 1e-6
        # The formation faces the goal side afterwards: the heading turned by more than 90 degrees.
        lead = turning[0]
        assert abs(math.remainder(lead[-1, 3] - lead[0, 3], math.tau)) > math.pi / 2


def test_threads_plan_in_parallel_with_the_same_answers():
    m, f, start, goal = formation.paper_scenario("A")
    one = formation.plan_formation(m, f, start, goal).samples
    results = [None, None]

    def work(i):
        results[i] = formation.plan_formation(m, f, start, goal).samples

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        for name in one:
            np.testing.assert_array_equal(r[name], one[name])


def test_planner_per_thread_gives_identical_paths(shared):
    m = formation.load_map(shared / "movingai/maps/street/Berlin_0_256.map")
    lines = (shared / "movingai/scen/street/Berlin_0_256.map.scen").read_text().splitlines()[-6:]
    queries = []
    for line in lines:
        f = line.split("\t")
        queries.append(((int(f[4]) + 0.5, 255 - int(f[5]) + 0.5), (int(f[6]) + 0.5, 255 - int(f[7]) + 0.5)))
    serial = [formation.Planner(m).search(s, g, k=8, children="compass")[0] for s, g in queries]
    out = [None] * len(queries)

    def work(lo):
        p = formation.Planner(m)
        for i in range(lo, len(queries), 2):
            out[i] = p.search(*queries[i], k=8, children="compass")[0]

    ts = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    [t.start() for t in ts]
    [t.join() for t in ts]
    for a, b in zip(serial, out):
        np.testing.assert_array_equal(a, b)
