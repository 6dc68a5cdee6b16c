"""One test per row of docs/bad-inputs.md with a Python class: the Python side."""

import pathlib

import numpy as np
import pytest

import formation
from formation import _errors as E
from formation import cli

TABLE = pathlib.Path(__file__).resolve().parents[2] / "docs" / "bad-inputs.md"
OPEN = np.zeros((20, 30), dtype=bool)


def open_planner():
    return formation.Planner(formation.map_from_array(OPEN, resolution_m=0.1))


def walled_planner():
    occ = OPEN.copy()
    occ[:, 15] = True
    return formation.Planner(formation.map_from_array(occ, resolution_m=0.1))


def write(tmp, name, data):
    p = tmp / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


YAML = "resolution: 0.05\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"


def dead_end_plan():
    occ = np.ones((10, 10), dtype=bool)
    occ[5, 1:9] = False
    m = formation.map_from_array(occ, resolution_m=1.0)
    return formation.Planner(m).plan((1.5, 5.5, 0.0), (8.5, 5.5, np.pi), turning_radius_m=2.0, min_turning_radius_m=0.5, clearance_m=0.2)


def blocked_formation():
    m, f, s, g = formation.paper_scenario("A")
    robots = f.robots
    robots[1]["radius_m"] = 0.3
    return formation.plan_formation(m, formation.Formation(robots, "wedge"), s, g)


CASES = {
    "grid-empty": lambda tmp: formation.map_from_array(np.zeros((0, 5), dtype=bool)),
    "grid-resolution-zero": lambda tmp: formation.map_from_array(OPEN, resolution_m=0.0),
    "grid-resolution-nan": lambda tmp: formation.map_from_array(OPEN, resolution_m=float("nan")),
    "grid-origin-inf": lambda tmp: formation.map_from_array(OPEN, origin=(float("inf"), 0.0)),
    "array-dtype": lambda tmp: formation.map_from_array(OPEN.astype(np.float32)),
    "array-ndim": lambda tmp: formation.map_from_array(np.zeros(5, dtype=bool)),
    "array-noncontiguous": lambda tmp: formation.map_from_array(np.zeros((20, 30), dtype=bool)[:, ::2]),
    "search-k-zero": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), k=0),
    "search-k-large": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), k=100000),
    "search-clearance-negative": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), clearance_m=-1.0),
    "search-radius-zero": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), turning_radius_m=0.0),
    "start-outside": lambda tmp: open_planner().search((-0.5, 0.5), (2.5, 1.5)),
    "goal-nan": lambda tmp: open_planner().search((0.5, 0.5), (float("nan"), 1.5)),
    "start-occupied": lambda tmp: walled_planner().search((1.55, 0.55), (0.5, 0.5)),
    "goal-too-close": lambda tmp: walled_planner().search((0.5, 0.5), (1.42, 0.5), clearance_m=0.1),
    "no-path": lambda tmp: walled_planner().search((0.5, 0.5), (2.5, 1.5)),
    "budget": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), k=1, children="ring", heuristic="euclidean", goal_visibility_stop=False, max_expansions=1),
    "smooth-floor-zero": lambda tmp: open_planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), min_turning_radius_m=0.0),
    "smooth-reduction-one": lambda tmp: open_planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), radius_reduction=1.0),
    "smooth-radius-below-floor": lambda tmp: open_planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), turning_radius_m=0.05, min_turning_radius_m=0.1),
    "smooth-unreachable-heading": lambda tmp: dead_end_plan(),
    "speed-vmax-zero": lambda tmp: open_planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), v_max_mps=0.0),
    "speed-dt-zero": lambda tmp: formation.plan_formation(*formation.paper_scenario("B"), dt_s=0.0),
    "formation-empty": lambda tmp: formation.Formation([]),
    "formation-overlap": lambda tmp: formation.Formation.preset("column", 2, 0.2, 0.15),
    "formation-spacing-nan": lambda tmp: formation.Formation.preset("wedge", 3, float("nan"), 0.15),
    "formation-radius-negative": lambda tmp: formation.Formation.preset("wedge", 3, 0.6, -0.15),
    "formation-limit-zero": lambda tmp: formation.Formation([{"p_m": 0.0, "q_m": 0.0, "radius_m": 0.1, "omega_max_radps": 0.0}]),
    "formation-blocked": lambda tmp: blocked_formation(),
    "movingai-terrain": lambda tmp: formation.load_map(write(tmp, "t.map", "type octile\nheight 1\nwidth 2\nmap\n.x\n")),
    "movingai-short-row": lambda tmp: formation.load_map(write(tmp, "r.map", "type octile\nheight 1\nwidth 3\nmap\n..\n")),
    "ros-missing-image": lambda tmp: formation.load_map(write(tmp, "m.yaml", "image: nothing.pgm\norigin: [0, 0, 0]\n" + YAML)),
    "ros-yaw": lambda tmp: formation.load_map(write(tmp, "y.yaml", "image: x.pgm\norigin: [0, 0, 0.5]\n" + YAML)),
    "ros-bad-image": lambda tmp: (write(tmp, "bad.pgm", b"not an image"), formation.load_map(write(tmp, "b.yaml", "image: bad.pgm\norigin: [0, 0, 0]\n" + YAML))),
    "unknown-format": lambda tmp: formation.load_map(write(tmp, "map.txt", "")),
    "batch-zero-threads": lambda tmp: formation.Planner(formation.map_from_array(OPEN)).search_batch([(0.5, 0.5)], [(2.5, 1.5)], threads=0),
    "py-k-negative": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), k=-1),
    "py-k-float": lambda tmp: open_planner().search((0.5, 0.5), (2.5, 1.5), k=2.5),
    "py-priority-range": lambda tmp: formation.Formation([{"p_m": 0.0, "q_m": 0.0, "priority": 2**40}]),
    "py-n-negative": lambda tmp: formation.Formation.preset("wedge", n=-1),
    "py-dt-tiny": lambda tmp: formation.plan_formation(*formation.paper_scenario("B"), dt_s=1e-9),
    "py-too-many-samples": lambda tmp: open_planner().plan((0.5, 0.5, 0), (2.5, 1.5, 0), dt_s=formation.MIN_DT_S, constant_speed_mps=1e-6),
    "py-batch-shape": lambda tmp: formation.plan_batch(formation.map_from_array(OPEN), formation.Formation.preset("wedge"), np.zeros((1, 2)), np.zeros((1, 2))),
    "scenario-missing-key": lambda tmp: cli.load_scenario(str(write(tmp, "s.toml", 'map = "m.map"\nstart = [0, 0, 0]\n'))),
    "scenario-unknown-key": lambda tmp: cli.load_scenario(str(write(tmp, "s.toml", 'map = "m.map"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\nspeed = 3\n'))),
    "scenario-missing-map": lambda tmp: cli.load_scenario(str(write(tmp, "s.toml", 'map = "m.map"\nstart = [0, 0, 0]\ngoal = [1, 1, 0]\n'))),
}


def rows():
    out = []
    for line in TABLE.read_text().splitlines():
        if line.startswith("| ") and not line.startswith("| id"):
            cols = [c.strip() for c in line.strip("|").split("|")]
            out.append((cols[0], cols[3], cols[4]))
    return out


ROWS = rows()


def test_the_table_has_at_least_30_rows_and_every_python_row_a_case():
    assert len(ROWS) >= 30
    python_rows = {r[0] for r in ROWS if r[1] != "-"}
    assert python_rows == set(CASES), python_rows ^ set(CASES)


@pytest.mark.parametrize("row", [r for r in ROWS if r[1] != "-"], ids=[r[0] for r in ROWS if r[1] != "-"])
def test_row_raises_its_class(row, tmp_path):
    rid, cls_name, fragment = row
    cls = getattr(E, cls_name)
    with pytest.raises(cls) as info:
        CASES[rid](tmp_path)
    assert isinstance(info.value, formation.FormationError)
    assert fragment in str(info.value), f"{rid}: {info.value!s} lacks {fragment!r}"
