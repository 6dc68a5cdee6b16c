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


def _line_of(text: str, key: str, table: Optional[str] = None) -> Optional[int]:
    """The 1-based line where ``key`` is set (in ``[table]``, or at the top level), if found."""
    current: Optional[str] = None
    for n, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if stripped.startswith("["):
            current = stripped.strip("[]").strip()
        elif current == table and stripped.split("=", 1)[0].strip() == key and "=" in stripped:
            return n
    return None


def _scenario_error(file: str, text: str, key: str, problem: str, table: Optional[str] = None) -> _errors.ScenarioFileError:
    """A ScenarioFileError naming the file, the line (when the key is in the file) and the key."""
    line = _line_of(text, key, table)
    where = f"line {line}: " if line is not None else ""
    name = f"[{table}] {key}" if table else key
    return _errors.ScenarioFileError(f"{file}: {where}key {name!r}: {problem}")


def _pose(value: Any, key: str, file: str, text: str) -> tuple:
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise _scenario_error(file, text, key, f"must be [x_m, y_m, theta_rad], got {value!r}")
    return tuple(float(v) for v in value)


def load_scenario(path: str) -> Dict[str, Any]:
    """Reads and checks a scenario file; the map path becomes absolute."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise _errors.ScenarioFileError(f"{path}: cannot read: {e}") from e
    text = raw.decode("utf-8", errors="replace")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _errors.ScenarioFileError(f"{path}: invalid TOML: {e}") from e
    for key in ("map", "start", "goal"):
        if key not in data:
            raise _errors.ScenarioFileError(f"{path}: key {key!r}: missing (required: map, start, goal)")
    for key in sorted(set(data) - {"name", "map", "start", "goal", "formation", "planner"}):
        raise _scenario_error(path, text, key, "unknown key (known: name, map, start, goal, [formation], [planner])")
    for table, allowed in (("formation", FORMATION_KEYS), ("planner", PLANNER_KEYS)):
        if not isinstance(data.get(table, {}), dict):
            raise _scenario_error(path, text, table, "must be a table")
        for key in sorted(set(data.get(table, {})) - allowed):
            raise _scenario_error(path, text, key, f"unknown key (known: {', '.join(sorted(allowed))})", table)
    if not isinstance(data["map"], str):
        raise _scenario_error(path, text, "map", f"must be a path string, got {data['map']!r}")
    base = os.path.dirname(os.path.abspath(path))
    map_path = os.path.join(base, data["map"])
    if not os.path.exists(map_path):
        raise _scenario_error(path, text, "map", f"{map_path} does not exist (map paths are relative to the scenario file's folder, {base})")
    return {
        "name": str(data.get("name", os.path.splitext(os.path.basename(path))[0])),
        "map": map_path,
        "start": _pose(data["start"], "start", path, text),
        "goal": _pose(data["goal"], "goal", path, text),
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
    summary["figures_skipped"] = None
    if figures:
        try:
            from .plot import save_figures

            written = save_figures(plan, m, out, radii=[r["radius_m"] for r in formation.robots])
        except ImportError:
            summary["figures_skipped"] = "matplotlib is missing; install it with: pip install '.[plot]'"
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
    if s["figures_skipped"]:
        print(f"note: no figures: {s['figures_skipped']}", file=sys.stderr)
    print(summary_line(s))
    return 0
