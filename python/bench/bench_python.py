"""Python overhead and thread scaling, printed as a table (a benchmark, not a test).

    python python/bench/bench_python.py [--reps 5]

1. Per-query cost of ``Planner.search`` (compass k = 8 + Algorithm 1) on the longest bucket of the
   512-size maps, against the Rust ``movingai`` example run on the same problems with the same
   options in the same session (its ``median_us``).
2. A batch of ``Planner.search`` queries on one thread against two threads (one Planner each): the
   GIL is released while planning.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import subprocess
import tempfile
import threading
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


def rust_median_us(rel, rows):
    with tempfile.TemporaryDirectory() as d:
        scen = pathlib.Path(d) / "last.scen"
        scen.write_text("version 1\n" + "\n".join("\t".join(r) for r in rows) + "\n")
        mapfile = next((SCEN.parent / "maps").glob(f"*/{pathlib.Path(rel).name}.map"))
        (pathlib.Path(d) / mapfile.name).write_bytes(mapfile.read_bytes())
        out = subprocess.run(
            ["cargo", "run", "--quiet", "--release", "--example", "movingai", "--", str(scen), "--k", "8", "--compass"],
            cwd=REPO, capture_output=True, text=True, check=True,
        ).stdout.strip().splitlines()[-1]
    return float(dict(kv.split("=") for kv in out.split()[1:])["median_us"])


def python_median_us(planner, pts, reps):
    times = []
    for _ in range(reps):
        for s, g in pts:
            t0 = time.perf_counter()
            planner.search(s, g, **OPTS)
            times.append((time.perf_counter() - t0) * 1e6)
    return statistics.median(times)


def batch_seconds(m, pts, threads):
    planners = [formation.Planner(m) for _ in range(threads)]

    def work(i):
        for s, g in pts[i::threads]:
            planners[i].search(s, g, **OPTS)

    t0 = time.perf_counter()
    ts = [threading.Thread(target=work, args=(i,)) for i in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    print("| map | Rust median us | Python median us | Python / Rust | 1 thread s | 2 threads s | speed-up |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for rel in MAPS:
        rows, pts = problems(rel)
        m = formation.load_map(next((SCEN.parent / "maps").glob(f"*/{pathlib.Path(rel).name}.map")))
        planner = formation.Planner(m)
        py = python_median_us(planner, pts, args.reps)
        rust = rust_median_us(rel, rows)
        batch = pts * 20
        one = min(batch_seconds(m, batch, 1) for _ in range(3))
        two = min(batch_seconds(m, batch, 2) for _ in range(3))
        print(f"| {pathlib.Path(rel).name} | {rust:.1f} | {py:.1f} | {py / rust:.3f} | {one:.3f} | {two:.3f} | {one / two:.2f}x |")


if __name__ == "__main__":
    main()
