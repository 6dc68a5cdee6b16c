"""The command line: ``python -m formation run <scenario.toml> --out <dir>`` (also ``formation``).

Scenario file (TOML); every key but ``map``, ``start`` and ``goal`` has a default::

    name = "A"                          # label in the summary (default: the file's stem)
    map = "maps/corridor_a.yaml"        # Moving AI .map or ROS .yaml, relative to this file
    start = [1.5, 3.0, 0.0]             # x_m, y_m, theta_rad of the reference point
    goal = [10.5, 3.0, 0.0]

    [formation]
    shape = "wedge"                     # wedge, line, column, square, diamond
    robots = 3
    spacing_m = 0.6
    robot_radius_m = 0.15
    v_max_mps = 0.5
    omega_max_radps = 1.5
    a_max_mps2 = 0.5

    [planner]
    margin_m = 0.05
    dt_s = 0.05
    blend = "cubic"                     # or "quintic"
    turning_radius_m = 1.0
    min_turning_radius_m = 0.1

It plans, replays, writes ``trajectories.csv`` (``robot,t,x,y,theta,v,omega``), ``summary.json``
and the figures (PNG, if matplotlib is installed) into ``--out``, and prints a summary whose last
line has the fields of the corridor example's line.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from typing import Any, Dict, List, Optional

from . import _errors
from ._formation import Formation, Map, plan_formation, replay

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FORMATION_KEYS = {"shape", "robots", "spacing_m", "robot_radius_m", "v_max_mps", "omega_max_radps", "a_max_mps2"}
PLANNER_KEYS = {"margin_m", "dt_s", "blend", "turning_radius_m", "min_turning_radius_m"}


def _pose(value: Any, key: str, file: str) -> tuple:
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value)):
        raise _errors.MapFileError(f"{file}: {key} must be [x_m, y_m, theta_rad], got {value!r}")
    return tuple(float(v) for v in value)


def load_scenario(path: str) -> Dict[str, Any]:
    """Reads and checks a scenario file; the map path becomes absolute."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise _errors.MapFileError(f"{path}: cannot read: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise _errors.MapFileError(f"{path}: invalid TOML: {e}") from e
    for key in ("map", "start", "goal"):
        if key not in data:
            raise _errors.MapFileError(f"{path}: missing key {key!r}")
    unknown = set(data) - {"name", "map", "start", "goal", "formation", "planner"}
    if unknown:
        raise _errors.MapFileError(f"{path}: unknown keys {sorted(unknown)}")
    for table, allowed in (("formation", FORMATION_KEYS), ("planner", PLANNER_KEYS)):
        extra = set(data.get(table, {})) - allowed
        if extra:
            raise _errors.MapFileError(f"{path}: unknown keys in [{table}]: {sorted(extra)}")
    base = os.path.dirname(os.path.abspath(path))
    return {
        "name": str(data.get("name", os.path.splitext(os.path.basename(path))[0])),
        "map": os.path.join(base, str(data["map"])),
        "start": _pose(data["start"], "start", path),
        "goal": _pose(data["goal"], "goal", path),
        "formation": dict(data.get("formation", {})),
        "planner": dict(data.get("planner", {})),
    }


def run_scenario(path: str, out: str, figures: bool = True) -> Dict[str, Any]:
    """Plans, replays and writes the outputs of one scenario file; returns the summary."""
    sc = load_scenario(path)
    m = Map.from_file(sc["map"])
    f = sc["formation"]
    formation = Formation.preset(
        f.get("shape", "wedge"),
        int(f.get("robots", 3)),
        float(f.get("spacing_m", 0.6)),
        float(f.get("robot_radius_m", 0.15)),
        float(f.get("v_max_mps", 0.5)),
        float(f.get("omega_max_radps", 1.5)),
        float(f.get("a_max_mps2", 0.5)),
    )
    t0 = time.perf_counter()
    plan = plan_formation(m, formation, sc["start"], sc["goal"], **sc["planner"])
    plan_us = (time.perf_counter() - t0) * 1e6
    report = replay(m, plan)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "trajectories.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["robot", "t", "x", "y", "theta", "v", "omega"])
        for name, s in plan.samples.items():
            for row in s:
                w.writerow([name] + [repr(float(v)) for v in row[:6]])
    summary = {
        "scenario": sc["name"],
        "robots": len(formation),
        "shapes": plan.shapes,
        "adjusted": plan.adjusted,
        "contacts": len(report["contacts"]),
        "min_obstacle_clearance_m": report["min_obstacle_clearance_m"],
        "min_separation_m": report["min_separation_m"],
        "limit_violations": report["limit_violations"],
        "duration_s": plan.duration_s,
        "plan_us": plan_us,
        "replay": report["robots"],
    }
    written: List[str] = []
    if figures:
        try:
            from .plot import save_figures

            written = save_figures(plan, m, out, radii=[r["radius_m"] for r in formation.robots])
        except ImportError:
            written = []
    summary["figures"] = [os.path.basename(p) for p in written]
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def summary_line(s: Dict[str, Any]) -> str:
    """The one-line summary, with the corridor example's fields."""
    return (
        f"formation scenario={s['scenario']} robots={s['robots']} shapes={'>'.join(s['shapes'])} "
        f"adjusted={','.join(s['adjusted']) or 'none'} contacts={s['contacts']} "
        f"min_obstacle_clearance_m={s['min_obstacle_clearance_m']:.4f} min_separation_m={s['min_separation_m']:.4f} "
        f"limit_violations={s['limit_violations']} duration_s={s['duration_s']:.3f} plan_us={s['plan_us']:.0f}"
    )


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="formation", description="Plan and replay robot formations.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="plan, replay and draw a scenario file")
    run.add_argument("scenario", help="scenario .toml file")
    run.add_argument("--out", default="formation-out", help="output folder (default: formation-out)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    args = parser.parse_args(argv)
    try:
        s = run_scenario(args.scenario, args.out, figures=not args.no_figures)
    except _errors.FormationError as e:
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    print(f"wrote {os.path.join(args.out, 'trajectories.csv')}, summary.json and {len(s['figures'])} figures")
    print(summary_line(s))
    return 0
