"""Plans many formation routes on a Dask cluster (or in-process) and prints one summary line.

    python examples/dask_batch.py SCEN --map MAP --routes N [--local W | --scheduler ADDR | --in-process]

``SCEN`` is a Moving AI ``.scen`` file (the first ``N`` open-space routes are taken: start and goal
with no blocked cell within 2.5 m) or a TOML list of routes::

    map = "maps/corridor_a.yaml"      # optional, relative to this file (--map overrides it)
    [[route]]
    start = [1.5, 3.0, 0.0]           # x_m, y_m, theta_rad of the reference point
    goal = [10.5, 3.0, 0.0]

Moving AI cells are 1 m; a route's headings point from its start to its goal. ``--local W``
(default, W = 2) starts a ``LocalCluster`` of W single-threaded worker processes, ``--scheduler
ADDR`` joins a running cluster, ``--in-process`` runs ``formation.plan_batch`` here without Dask.
The map and the formation are sent to every worker once (they pickle); the routes go in chunks in
order. The last line is::

    dask_batch routes=N planned=N failed=N workers=W wall_s=X digest=HEX

where ``wall_s`` is the planning time (cluster start-up excluded) and ``digest`` is
``formation.batch_digest`` over every plan's samples in route order: a cluster run and an
in-process run of the same routes print the same ``planned`` and ``digest``.
Needs ``pip install '.[dask]'`` (``dask[distributed]``) for the cluster modes.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

import formation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

OPEN_SPACE_M = 2.5
Route = Tuple[Tuple[float, float, float], Tuple[float, float, float]]


def _along(sx: float, sy: float, gx: float, gy: float) -> Route:
    heading = math.atan2(gy - sy, gx - sx)
    return (sx, sy, heading), (gx, gy, heading)


def scen_routes(path: str, m: formation.Map, n: int) -> List[Route]:
    """The first ``n`` open-space routes of a Moving AI scen file on ``m`` (1 m cells, y up)."""
    routes: List[Route] = []
    with open(path) as fh:
        lines = fh.read().splitlines()[1:]
    for line in lines:
        f = line.split()
        if len(f) < 8:
            continue
        sx, sy = int(f[4]) + 0.5, m.height - 1 - int(f[5]) + 0.5
        gx, gy = int(f[6]) + 0.5, m.height - 1 - int(f[7]) + 0.5
        if m.point_is_free((sx, sy), OPEN_SPACE_M) and m.point_is_free((gx, gy), OPEN_SPACE_M):
            routes.append(_along(sx, sy, gx, gy))
            if len(routes) == n:
                break
    return routes


def toml_routes(path: str) -> Tuple[Optional[str], List[Route]]:
    """The map (absolute, or None) and the routes of a TOML route list."""
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    routes = [(tuple(map(float, r["start"])), tuple(map(float, r["goal"]))) for r in data.get("route", [])]
    m = data.get("map")
    return (os.path.join(os.path.dirname(os.path.abspath(path)), m) if m else None), routes  # type: ignore[return-value]


def load(scen: str, map_path: Optional[str], n: int) -> Tuple[formation.Map, List[Route]]:
    """The map and the first ``n`` routes of ``scen`` (a ``.scen`` or a ``.toml``)."""
    if scen.endswith(".toml"):
        toml_map, routes = toml_routes(scen)
        path = map_path or toml_map
        if path is None:
            raise SystemExit(f"error: {scen} names no map; pass --map")
        return formation.load_map(path), routes[:n]
    if map_path is None:
        raise SystemExit("error: a .scen file needs --map")
    m = formation.load_map(map_path)
    return m, scen_routes(scen, m, n)


def arrays(routes: List[Route]) -> Tuple[np.ndarray, np.ndarray]:
    starts = np.array([r[0] for r in routes], dtype=np.float64).reshape(-1, 3)
    goals = np.array([r[1] for r in routes], dtype=np.float64).reshape(-1, 3)
    return starts, goals


def plan_on_dask(client: Any, m: formation.Map, f: formation.Formation, routes: List[Route],
                 options: Dict[str, Any], chunks_per_worker: int = 4) -> Tuple[List[Any], int]:
    """Plans the routes on the cluster behind ``client``: results in route order, worker count."""
    workers = len(client.scheduler_info()["workers"])
    if workers == 0:
        raise SystemExit("error: the cluster has no workers")
    m_f = client.scatter(m, broadcast=True)
    f_f = client.scatter(f, broadcast=True)
    starts, goals = arrays(routes)
    n_chunks = max(1, min(len(routes), workers * chunks_per_worker))
    bounds = np.linspace(0, len(routes), n_chunks + 1).astype(int)
    futures = [
        client.submit(formation.plan_batch, m_f, f_f, starts[a:b], goals[a:b], threads=1, pure=False, **options)
        for a, b in zip(bounds[:-1], bounds[1:])
        if b > a
    ]
    results: List[Any] = []
    for chunk in client.gather(futures):
        results.extend(chunk)
    return results, workers


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="dask_batch.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("scen", help="Moving AI .scen file or TOML route list")
    ap.add_argument("--map", help="the map (Moving AI .map or ROS .yaml)")
    ap.add_argument("--routes", type=int, default=100, help="plan the first N routes (default 100)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--local", type=int, metavar="W", help="a LocalCluster of W worker processes (default 2)")
    mode.add_argument("--scheduler", metavar="ADDR", help="join the cluster at ADDR (tcp://host:8786)")
    mode.add_argument("--in-process", action="store_true", help="formation.plan_batch here, no Dask")
    ap.add_argument("--threads", type=int, default=None, help="--in-process: threads (default: one per core)")
    ap.add_argument("--shape", default="wedge", help="formation preset (default wedge)")
    ap.add_argument("--robots", type=int, default=3, help="robots (default 3)")
    ap.add_argument("--spacing-m", type=float, default=0.6)
    ap.add_argument("--robot-radius-m", type=float, default=0.15)
    ap.add_argument("--k", type=int, default=8, help="loose A* step (default 8)")
    ap.add_argument("--children", default="compass", choices=["ring", "compass"], help="default compass")
    args = ap.parse_args(argv)

    try:
        m, routes = load(args.scen, args.map, args.routes)
        f = formation.Formation.preset(args.shape, args.robots, args.spacing_m, args.robot_radius_m)
    except (formation.FormationError, OSError, tomllib.TOMLDecodeError, KeyError) as e:
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    options = dict(k=args.k, children=args.children)

    if args.in_process:
        t0 = time.perf_counter()
        starts, goals = arrays(routes)
        results = formation.plan_batch(m, f, starts, goals, threads=args.threads, **options)
        wall_s, workers = time.perf_counter() - t0, 1
    else:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            print("error: Dask is not installed: pip install '.[dask]' (or use --in-process)", file=sys.stderr)
            return 1
        cluster = None
        if args.scheduler:
            client = Client(args.scheduler)
        else:
            n = 2 if args.local is None else args.local
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
            client.wait_for_workers(n)
        try:
            t0 = time.perf_counter()
            results, workers = plan_on_dask(client, m, f, routes, options)
            wall_s = time.perf_counter() - t0
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    planned = sum(isinstance(r, formation.FormationPlan) for r in results)
    print(
        f"dask_batch routes={len(routes)} planned={planned} failed={len(results) - planned} "
        f"workers={workers} wall_s={wall_s:.3f} digest={formation.batch_digest(results)}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
