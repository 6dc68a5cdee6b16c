#!/usr/bin/env python3
"""Markdown table from the output of `cargo bench --bench search` (benches/search.rs).

    cargo bench --bench search > bench.log 2>&1; python3 scripts/search_bench_table.py bench.log

Per map and planner: the median per query of the run's `TIME` line (each problem timed once), the
criterion mean per query (time of one iteration over the map's problems, divided by their count),
that time as a multiple of the peers' (`pathfinding` A*, `grid_pathfinding` JPS, `polyanya`; above 1
means faster than the peer), and the `RATIO` line's length ratio median / max and solved count.
"""
import re
import sys

UNITS = {"ps": 1e-6, "ns": 1e-3, "µs": 1.0, "us": 1.0, "ms": 1e3, "s": 1e6}
PEERS = ["pathfinding_astar", "grid_pathfinding_jps", "polyanya"]


def parse(lines):
    rows, order, builds, memory, current = {}, [], {}, {}, None
    for line in lines:
        m = re.match(r"(RATIO|TIME|BUILD|MEMORY) map=(\S+) planner=(\S+) (.*)", line)
        if m:
            kind, mp, pl, rest = m.groups()
            fields = dict(kv.split("=") for kv in rest.split())
            if kind == "BUILD":
                builds.setdefault(mp, {})[pl] = float(fields["ms"])
                continue
            if kind == "MEMORY":
                memory.setdefault(mp, {})[pl] = fields
                continue
            if (mp, pl) not in rows:
                rows[(mp, pl)] = {}
                order.append((mp, pl))
            rows[(mp, pl)].update(fields)
            continue
        m = re.match(r"^search/([^/\s]+)/([^/\s]+)/(\d+)\s*$", line.strip())
        if m:
            current = m.groups()
            continue
        m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", line)
        if m and current:
            mp, pl, n = current
            value = float(m.group(1)) * UNITS[m.group(2)]
            rows.setdefault((mp, pl), {})["crit_us"] = value / int(n)
            current = None
    return rows, order, builds, memory


def fmt_us(us):
    return f"{us / 1e3:.2f} ms" if us >= 1000 else f"{us:.1f} us"


def main():
    rows, order, builds, memory = parse(open(sys.argv[1], encoding="utf-8"))
    print("| map | planner | median/query | criterion mean/query | vs A* | vs JPS | vs polyanya "
          "| length ratio median / max | solved |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for mp, pl in order:
        r = rows[(mp, pl)]
        med = float(r.get("median_us", "nan"))
        crit = r.get("crit_us")
        vs = []
        for peer in PEERS:
            p = rows.get((mp, peer), {})
            if peer == pl or "median_us" not in p:
                vs.append("-")
            else:
                vs.append(f"{float(p['median_us']) / med:.2f}x")
        print(f"| {mp} | {pl} | {fmt_us(med)} | {fmt_us(crit) if crit else '-'} | "
              f"{' | '.join(vs)} | {r.get('median', '-')} / {r.get('max', '-')} | "
              f"{r.get('solved', '-')} |")
    print()
    print("| map | " + " | ".join(f"build {k} (ms)" for k in
                                    ["ours_obstacle_map", "ours_workspace", "grid_pathfinding_jps", "polyanya"]) + " |")
    print("|---|---:|---:|---:|---:|")
    for mp, b in builds.items():
        print(f"| {mp} | " + " | ".join(f"{b.get(k, float('nan')):.1f}" for k in
                                       ["ours_obstacle_map", "ours_workspace", "grid_pathfinding_jps", "polyanya"]) + " |")

    print()
    print("| map | prepare (ms): default / subgoal / jps | bytes per cell: default / subgoal / jps "
          "| default's policy | landmarks |")
    print("|---|---:|---:|---|---:|")
    for mp, mem in memory.items():
        b = builds.get(mp, {})
        names = ["ours_default_prepare", "ours_subgoal_prepare", "ours_jps_prepare"]
        prep = " / ".join(f"{b[n]:.1f}" if n in b else "-" for n in names)
        bpc = " / ".join(mem[n]["bytes_per_cell"] if n in mem else "-" for n in names)
        d = mem.get("ours_default_prepare", {})
        print(f"| {mp} | {prep} | {bpc} | {d.get('policy', '-')} | {d.get('landmarks', '-')} |")


if __name__ == "__main__":
    main()
