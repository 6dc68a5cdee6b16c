"""Python overhead, batch speed-up and Dask overhead, printed as tables (a benchmark, not a test).

    python python/bench/bench_python.py [--reps 5] [--routes 200] [--no-dask]

1. Per-query cost of ``Planner.search`` (compass k = 8 + Algorithm 1) on the longest bucket of the
   512-size maps against the Rust ``movingai`` example on the same problems with the same options,
   with the same statistic on both sides: each side makes ``reps`` passes over the problems (one
   query per problem per pass, the Rust side one process run per pass), takes the median per-query
   time of each pass, and reports the median of those pass medians.
2. Batch speed-up: ``formation.plan_batch`` (a 3-robot wedge on the first ``routes`` open-space
   routes of Berlin_0_512) and ``Planner.search_batch`` (the longest bucket, 20 times) on 1 and 2
   threads, alternating, ``reps`` runs each; median wall times, and a check that both thread
   counts give the same digest.
3. Dask: the same formation batch through ``examples/dask_batch.py``'s ``plan_on_dask`` on a
   2-worker ``LocalCluster`` against ``plan_batch(threads=2)``: the overhead per route is the
   difference of the median wall times divided by the number of routes.
"""

from __future__ import annotations

import argparse
import importlib.util
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import formation

REPO = pathlib.Path(__file__).resolve().parents[2]
SCEN = REPO.parent / "shared/data/movingai/scen"
MAPS = ["street/Berlin_0_512", "room/32room_000", "random/random512-10-0"]
OPTS = dict(k=8, children="compass")


def problems(rel):
    lines = (SCEN / f"{rel}.map.scen").read_text().splitlines()[1:]
    rows = [line.split("\t") for line in lines if line.strip()]
    last = max(int(r[0]) for r in rows)
    rows = [r for r in rows if int(r[0]) == last]
    h = int(rows[0][3])
    pts = [((int(r[4]) + 0.5, h - 1 - int(r[5]) + 0.5), (int(r[6]) + 0.5, h - 1 - int(r[7]) + 0.5)) for r in rows]
    return rows, pts


def rust_pass_medians_us(rel, rows, reps):
    """The ``median_us`` of ``reps`` runs of the Rust example (one pass each)."""
    with tempfile.TemporaryDirectory() as d:
        scen = pathlib.Path(d) / "last.scen"
        scen.write_text("version 1\n" + "\n".join("\t".join(r) for r in rows) + "\n")
        mapfile = next((SCEN.parent / "maps").glob(f"*/{pathlib.Path(rel).name}.map"))
        (pathlib.Path(d) / mapfile.name).write_bytes(mapfile.read_bytes())
        cmd = ["cargo", "run", "--quiet", "--release", "--example", "movingai", "--", str(scen), "--k", "8", "--compass"]
        subprocess.run(cmd, cwd=REPO, capture_output=True, check=True)  # build outside the timing
        out = []
        for _ in range(reps):
            last = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1]
            out.append(float(dict(kv.split("=") for kv in last.split()[1:])["median_us"]))
    return out


def python_pass_medians_us(planner, pts, reps):
    """The median per-query time of each of ``reps`` passes."""
    out = []
    for _ in range(reps):
        times = []
        for s, g in pts:
            t0 = time.perf_counter()
            planner.search(s, g, **OPTS)
            times.append((time.perf_counter() - t0) * 1e6)
        out.append(statistics.median(times))
    return out


def timed(f):
    t0 = time.perf_counter()
    r = f()
    return time.perf_counter() - t0, r


def dask_batch_module():
    spec = importlib.util.spec_from_file_location("dask_batch", REPO / "examples/dask_batch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--routes", type=int, default=200)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    print("Python overhead (median of per-pass medians, per query)")
    print("| map | Rust us | Python us | Python / Rust |")
    print("|---|---:|---:|---:|")
    for rel in MAPS:
        rows, pts = problems(rel)
        m = formation.load_map(next((SCEN.parent / "maps").glob(f"*/{pathlib.Path(rel).name}.map")))
        py = statistics.median(python_pass_medians_us(formation.Planner(m), pts, args.reps))
        rust = statistics.median(rust_pass_medians_us(rel, rows, args.reps))
        print(f"| {pathlib.Path(rel).name} | {rust:.1f} | {py:.1f} | {py / rust:.3f} |", flush=True)

    db = dask_batch_module()
    shared = SCEN.parent
    m, routes = db.load(str(SCEN / "street/Berlin_0_512.map.scen"), str(shared / "maps/street/Berlin_0_512.map"), args.routes)
    f = formation.Formation.preset("wedge", n=3)
    starts, goals = db.arrays(routes)
    rows, pts = problems("street/Berlin_0_512")
    queries = pts * 20
    planner = formation.Planner(m)
    print(f"\nBatch speed-up (median wall of {args.reps} alternating runs)")
    print("| batch | routes | 1 thread s | 2 threads s | per route, 1 thread | speed-up | same digest |")
    print("|---|---:|---:|---:|---:|---:|---|")
    jobs = {
        "plan_batch, wedge of 3": (len(routes), lambda t: formation.plan_batch(m, f, starts, goals, threads=t, **OPTS),
                                   formation.batch_digest),
        "search_batch, longest bucket x 20": (len(queries), lambda t: planner.search_batch([q[0] for q in queries], [q[1] for q in queries], threads=t, **OPTS),
                                              lambda r: hash(tuple(x[0].tobytes() for x in r))),
    }
    for name, (n, run, digest) in jobs.items():
        walls, digests = {1: [], 2: []}, {1: set(), 2: set()}
        for _ in range(args.reps):
            for t in (1, 2):
                w, r = timed(lambda: run(t))
                walls[t].append(w)
                digests[t].add(digest(r))
        one, two = statistics.median(walls[1]), statistics.median(walls[2])
        same = len(digests[1] | digests[2]) == 1
        print(f"| {name} | {n} | {one:.3f} | {two:.3f} | {1e3 * one / n:.2f} ms | {one / two:.2f}x | {same} |", flush=True)

    if args.no_dask:
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("\n(dask is not installed: pip install '.[dask]')")
        return
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        client.wait_for_workers(2)
        db.plan_on_dask(client, m, f, routes[:4], OPTS)  # warm the workers
        walls_dask, walls_local, same = [], [], True
        for _ in range(args.reps):
            w, remote = timed(lambda: db.plan_on_dask(client, m, f, routes, OPTS)[0])
            walls_dask.append(w)
            w, local = timed(lambda: formation.plan_batch(m, f, starts, goals, threads=2, **OPTS))
            walls_local.append(w)
            same &= formation.batch_digest(remote) == formation.batch_digest(local)
    d, l = statistics.median(walls_dask), statistics.median(walls_local)
    print("\nDask overhead (2-worker LocalCluster vs plan_batch threads=2, same routes)")
    print("| routes | Dask s | in-process s | overhead per route | same digest |")
    print("|---:|---:|---:|---:|---|")
    print(f"| {len(routes)} | {d:.3f} | {l:.3f} | {1e3 * (d - l) / len(routes):.2f} ms | {same} |")


if __name__ == "__main__":
    main()
