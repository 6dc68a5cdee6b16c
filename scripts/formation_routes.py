#!/usr/bin/env python3
"""Formation routes on Moving AI maps through the corridor example, checked independently
(issue 9, "What it must show"); shares no code with the library.

For each Moving AI map: random open-space routes (no blocked cell within 2.5 m of start and goal,
heading along the straight line), kept if a single robot (r 0.25) plans; then a 3-robot wedge
(r 0.15, s 0.6) and a 4-robot diamond (r 0.25, s 1.0) through `corridor --map ... --dump F`.
Checks the last line (contacts=0 limit_violations=0), the dump (clearance against occupied cells at
every second sample and the last, separation, speed and turn rate at every sample, the duration
bound 1.5 x longest robot path / v_max + 10 s) by its own geometry, and collects plan_us.
usage: python3 scripts/formation_routes.py target/release/examples/corridor ROUTES_PER_MAP SEED MAP [MAP...]
(build the example first: cargo build --release --example corridor). One JSON line per plan, then
`SUMMARY plans=N ok=N fail=N median_plan_us=X`.
"""
import json, math, os, random, re, subprocess, sys, tempfile, statistics

OPEN = 2.5


def load(path):
    lines = open(path).read().split("\n")
    h = int(lines[1].split()[1]); w = int(lines[2].split()[1])
    rows = lines[4:4 + h]
    occ = [[rows[h - 1 - iy][ix] not in ".GS" for ix in range(w)] for iy in range(h)]
    return w, h, occ


def blocked(occ, w, h, ix, iy):
    return ix < 0 or iy < 0 or ix >= w or iy >= h or occ[iy][ix]


def rect_dist(px, py, ix, iy):
    dx = max(ix - px, 0.0, px - (ix + 1)); dy = max(iy - py, 0.0, py - (iy + 1))
    return math.hypot(dx, dy)


def clearance(occ, w, h, x, y, reach):
    best = reach
    r = int(math.ceil(reach)) + 1
    cx, cy = int(math.floor(x)), int(math.floor(y))
    for iy in range(cy - r, cy + r + 1):
        for ix in range(cx - r, cx + r + 1):
            if blocked(occ, w, h, ix, iy):
                best = min(best, rect_dist(x, y, ix, iy))
    return best


def check_dump(path, occ, w, h):
    d = json.load(open(path))
    plan = d["plans"][0]
    robots = plan["robots"]
    errs = []
    n = min(len(r["samples"]) for r in robots)
    longest = 0.0
    for r in robots:
        s = r["samples"]
        L = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(s, s[1:]))
        longest = max(longest, L)
        for k, (t, x, y, th, v, om) in enumerate(s):
            if k % 2 == 0 or k == len(s) - 1:
                c = clearance(occ, w, h, x, y, r["radius_m"] + 0.5)
                if c < r["radius_m"] - 1e-9:
                    errs.append(f"{r['name']} overlaps a cell at t={t:.2f} ({x:.3f},{y:.3f}) clearance {c:.4f}")
                    break
            if v > r["v_max_mps"] * (1 + 1e-6) + 1e-9:
                errs.append(f"{r['name']} speed {v:.4f} > {r['v_max_mps']} at t={t:.2f}"); break
            if abs(om) > r["omega_max_radps"] * (1 + 1e-6) + 1e-9:
                errs.append(f"{r['name']} omega {om:.4f} > {r['omega_max_radps']} at t={t:.2f}"); break
    for i in range(len(robots)):
        for j in range(i + 1, len(robots)):
            need = robots[i]["radius_m"] + robots[j]["radius_m"]
            for k in range(n):
                a, b = robots[i]["samples"][k], robots[j]["samples"][k]
                if math.hypot(a[1] - b[1], a[2] - b[2]) < need - 1e-9:
                    errs.append(f"{robots[i]['name']}-{robots[j]['name']} too close at t={a[0]:.2f}"); break
    dur = robots[0]["samples"][-1][0]
    vmax = robots[0]["v_max_mps"]
    bound = 1.5 * longest / vmax + 10.0
    return errs, dur, bound


def main():
    binary, per_map, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    rng = random.Random(seed)
    tmp = tempfile.mkdtemp()
    results = []
    for mp in sys.argv[4:]:
        w, h, occ = load(mp)
        name = os.path.basename(mp)
        free = [(ix, iy) for iy in range(h) for ix in range(w) if not occ[iy][ix]]
        got = 0
        for attempt in range(5000):
            if got >= per_map:
                break
            a = rng.choice(free); b = rng.choice(free)
            ax, ay, bx, by = a[0] + .5, a[1] + .5, b[0] + .5, b[1] + .5
            if math.hypot(bx - ax, by - ay) < max(w, h) / 4:
                continue
            if clearance(occ, w, h, ax, ay, OPEN) < OPEN or clearance(occ, w, h, bx, by, OPEN) < OPEN:
                continue
            th = math.atan2(by - ay, bx - ax)
            st, gl = f"{ax},{ay},{th:.4f}", f"{bx},{by},{th:.4f}"
            base = [binary, "--map", mp, "--start", st, "--goal", gl, "--out", tmp]
            single = subprocess.run(base + ["--shape", "column", "--robots", "1", "--robot-radius-m", "0.25"],
                                    capture_output=True, text=True)
            if single.returncode != 0:
                continue
            got += 1
            for label, extra in [("wedge", []), ("diamond", ["--shape", "diamond", "--robots", "4", "--spacing-m", "1.0", "--robot-radius-m", "0.25"])]:
                dump = os.path.join(tmp, "d.json")
                if os.path.exists(dump):
                    os.remove(dump)
                p = subprocess.run(base + extra + ["--dump", dump], capture_output=True, text=True)
                last = p.stdout.strip().split("\n")[-1] if p.stdout.strip() else ""
                row = {"map": name, "f": label, "start": st, "goal": gl}
                if p.returncode != 0 or not (" contacts=0 " in last and " limit_violations=0 " in last):
                    row["fail"] = (p.stderr.strip().split("\n")[-1] if p.returncode else last)[:300]
                else:
                    errs, dur, bound = check_dump(dump, occ, w, h)
                    m = re.search(r"plan_us=(\d+)", last)
                    row["plan_us"] = int(m.group(1)) if m else None
                    row["shapes"] = re.search(r"shapes=(\S+)", last).group(1)
                    if errs:
                        row["fail"] = "dump: " + "; ".join(errs[:3])
                    elif dur > bound:
                        row["fail"] = f"duration {dur:.1f} > bound {bound:.1f}"
                results.append(row)
                print(json.dumps(row), flush=True)
        if got < per_map:
            print(json.dumps({"map": name, "note": f"only {got} routes"}), flush=True)
    fails = [r for r in results if "fail" in r]
    us = [r["plan_us"] for r in results if r.get("plan_us")]
    print(f"SUMMARY plans={len(results)} ok={len(results)-len(fails)} fail={len(fails)} "
          f"median_plan_us={statistics.median(us) if us else 'n/a'}")


if __name__ == "__main__":
    main()
