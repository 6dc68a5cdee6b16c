//! Writes synthetic Moving AI maps and scenarios of the classes the benchmark set lacks: random
//! 40 % obstacles, mazes with wide corridors, and small rooms (DESIGN.md section 2 for the format).
//!
//! ```text
//! cargo run --release --example gen_maps -- [--out DIR] [--seed S] [--only NAME] [--verify-every N]
//! ```
//!
//! Writes `DIR/maps/<set>/<name>.map` and `DIR/scen/<set>/<name>.map.scen` (default `DIR` is
//! `extra_maps`) for
//! - `random/random512-40-{0,1}`: every cell blocked with probability 0.40;
//! - `maze/maze512-{32,16}-0`: a perfect maze (randomised depth-first carving) whose corridors are
//!   32 (16) cells wide, walls 1-2 cells, as Moving AI's `maze512-32-*`;
//! - `room/{8,16}room_000`: as Moving AI's `32room_000`, a wall on every `N`-th row and column
//!   (rooms of `N - 1` free cells between 1-cell walls), a door of random width 1-3 in every wall of
//!   a random spanning tree of the rooms and in 40 % of the others, and 8 % of the walls removed;
//! - `game/open512-0`: an open map with 16 solid rectangles of 8-63 cells a side at random
//!   places, as game maps' arenas and fields (few obstacles, long sight lines).
//!
//! Every map is 512 x 512, `type octile`, `.` free and `@` blocked. A scenario holds problems
//! between distinct free cells of the largest connected component, in buckets `floor(optimal / 4)`
//! with 10 problems each, every bucket from 0 up to the longest one that could be filled. The
//! optimal length (8-connected, diagonals sqrt 2, no corner cutting) is that of the generator's
//! Dijkstra, checked against our exact search ([`SearchOptions::exact_8_connected`]) to 1e-6 on
//! every problem of the 5 longest buckets and every `N`-th other one (default `N = 1`: all), and
//! every 50th checked problem also against the `pathfinding` crate's A*; a mismatch fails the run.
//! (`N = 1` takes about 20 minutes for a wide-corridor maze, whose buckets run to about 800.)
//! Everything is deterministic from the seed (default 1).

use formation::io::movingai::{parse_map, ScenarioProblem};
use formation::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const SIDE: usize = 512;
const PER_BUCKET: usize = 10;
/// Dijkstra sources tried per map before the unfilled long buckets are given up.
const MAX_SOURCES: usize = 400;
const SQRT2: f64 = std::f64::consts::SQRT_2;

/// SplitMix64: small, seeded, and the same on every platform.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            v.swap(i, self.below(i + 1));
        }
    }
}

/// A square map in text order: `blocked[y * SIDE + x]`, `y` counted from the top row.
struct Map {
    blocked: Vec<bool>,
}

impl Map {
    fn filled(value: bool) -> Self {
        Map {
            blocked: vec![value; SIDE * SIDE],
        }
    }
    fn set(&mut self, x: usize, y: usize, blocked: bool) {
        self.blocked[y * SIDE + x] = blocked;
    }
    fn free(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < SIDE
            && (y as usize) < SIDE
            && !self.blocked[y as usize * SIDE + x as usize]
    }
    fn text(&self) -> String {
        let mut s = format!("type octile\nheight {SIDE}\nwidth {SIDE}\nmap\n");
        for row in self.blocked.chunks(SIDE) {
            s.extend(row.iter().map(|&b| if b { '@' } else { '.' }));
            s.push('\n');
        }
        s
    }
    /// The 8 moves allowed from a free cell: diagonals only when both orthogonal cells are free.
    fn moves(&self, c: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (x, y) = ((c % SIDE) as i64, (c / SIDE) as i64);
        const D: [(i64, i64); 8] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        D.iter().filter_map(move |&(dx, dy)| {
            let ok = self.free(x + dx, y + dy)
                && (dx == 0 || dy == 0 || (self.free(x + dx, y) && self.free(x, y + dy)));
            let cost = if dx != 0 && dy != 0 { SQRT2 } else { 1.0 };
            ok.then(|| ((y + dy) as usize * SIDE + (x + dx) as usize, cost))
        })
    }
}

fn random_map(rng: &mut Rng, p_blocked: f64) -> Map {
    let mut m = Map::filled(false);
    for b in m.blocked.iter_mut() {
        *b = rng.unit() < p_blocked;
    }
    m
}

/// An open map (as game maps' arenas and fields): `n` solid rectangles of 8-63 cells a side
/// placed at random (they may overlap) on an empty map.
fn open_map(rng: &mut Rng, n: usize) -> Map {
    let mut m = Map::filled(false);
    for _ in 0..n {
        let (w, h) = (8 + rng.below(56), 8 + rng.below(56));
        let (x0, y0) = (rng.below(SIDE - w), rng.below(SIDE - h));
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                m.set(x, y, true);
            }
        }
    }
    m
}

/// Widths of the `n + 1` walls around `n` corridors of width `corridor` filling `SIDE` cells.
fn wall_widths(rng: &mut Rng, n: usize, corridor: usize) -> Vec<usize> {
    let mut walls = vec![1; n + 1];
    let mut order: Vec<usize> = (0..=n).collect();
    rng.shuffle(&mut order);
    let extra = SIDE - n * corridor - (n + 1);
    for i in 0..extra {
        walls[order[i % order.len()]] += 1;
    }
    walls
}

fn maze_map(rng: &mut Rng, corridor: usize) -> Map {
    let n = (SIDE - 1) / (corridor + 1);
    let (wx, wy) = (wall_widths(rng, n, corridor), wall_widths(rng, n, corridor));
    // Start of cell i's corridor along one axis.
    let starts = |walls: &[usize]| -> Vec<usize> {
        let mut s = Vec::with_capacity(n);
        let mut at = 0;
        for w in walls.iter().take(n) {
            at += w;
            s.push(at);
            at += corridor;
        }
        s
    };
    let (sx, sy) = (starts(&wx), starts(&wy));
    let mut m = Map::filled(true);
    let carve = |m: &mut Map, x0: usize, x1: usize, y0: usize, y1: usize| {
        for y in y0..y1 {
            for x in x0..x1 {
                m.set(x, y, false);
            }
        }
    };
    let mut seen = vec![false; n * n];
    let mut stack = vec![(rng.below(n), rng.below(n))];
    seen[stack[0].1 * n + stack[0].0] = true;
    carve(
        &mut m,
        sx[stack[0].0],
        sx[stack[0].0] + corridor,
        sy[stack[0].1],
        sy[stack[0].1] + corridor,
    );
    while let Some(&(i, j)) = stack.last() {
        let mut next: Vec<(usize, usize)> = Vec::with_capacity(4);
        if i > 0 {
            next.push((i - 1, j));
        }
        if i + 1 < n {
            next.push((i + 1, j));
        }
        if j > 0 {
            next.push((i, j - 1));
        }
        if j + 1 < n {
            next.push((i, j + 1));
        }
        next.retain(|&(a, b)| !seen[b * n + a]);
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (a, b) = next[rng.below(next.len())];
        seen[b * n + a] = true;
        // The cell and the wall between it and (i, j), as one rectangle.
        let (x0, x1) = (sx[a.min(i)], sx[a.max(i)] + corridor);
        let (y0, y1) = (sy[b.min(j)], sy[b.max(j)] + corridor);
        carve(&mut m, x0, x1, y0, y1);
        stack.push((a, b));
    }
    m
}

fn room_map(rng: &mut Rng, pitch: usize) -> Map {
    let mut m = Map::filled(false);
    for y in 0..SIDE {
        for x in 0..SIDE {
            if x % pitch == 0 || y % pitch == 0 {
                m.set(x, y, true);
            }
        }
    }
    // Rooms (i, j) span cells i * pitch + 1 .. (i + 1) * pitch (clipped at the map edge).
    let n = SIDE.div_ceil(pitch);
    let span = |i: usize| (i * pitch + 1, ((i + 1) * pitch).min(SIDE));
    // Walls: (room, right neighbour) and (room, lower neighbour), as (i, j, vertical).
    let mut walls: Vec<(usize, usize, bool)> = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if i + 1 < n {
                walls.push((i, j, true));
            }
            if j + 1 < n {
                walls.push((i, j, false));
            }
        }
    }
    // A random spanning tree (Kruskal on shuffled walls) keeps every room reachable.
    rng.shuffle(&mut walls);
    let mut parent: Vec<usize> = (0..n * n).collect();
    fn root(p: &mut [usize], mut a: usize) -> usize {
        while p[a] != a {
            p[a] = p[p[a]];
            a = p[a];
        }
        a
    }
    for &(i, j, vertical) in &walls {
        let other = if vertical { (i + 1, j) } else { (i, j + 1) };
        let (ra, rb) = (
            root(&mut parent, j * n + i),
            root(&mut parent, other.1 * n + other.0),
        );
        let tree = ra != rb;
        if tree {
            parent[ra] = rb;
        }
        let roll = rng.unit();
        let (lo, hi) = if vertical { span(j) } else { span(i) };
        let wall_at = if vertical {
            (i + 1) * pitch
        } else {
            (j + 1) * pitch
        };
        let opening = if roll < 0.08 {
            Some((lo, hi))
        } else if tree || roll < 0.48 {
            let width = (1 + rng.below(3)).min(hi - lo);
            let at = lo + rng.below(hi - lo - width + 1);
            Some((at, at + width))
        } else {
            None
        };
        if let Some((a, b)) = opening {
            for t in a..b {
                if vertical {
                    m.set(wall_at, t, false);
                } else {
                    m.set(t, wall_at, false);
                }
            }
        }
    }
    m
}

fn largest_component(m: &Map) -> Vec<usize> {
    let mut label = vec![usize::MAX; SIDE * SIDE];
    let mut best: Vec<usize> = Vec::new();
    for s in 0..SIDE * SIDE {
        if m.blocked[s] || label[s] != usize::MAX {
            continue;
        }
        let mut comp = vec![s];
        label[s] = s;
        let mut head = 0;
        while head < comp.len() {
            let c = comp[head];
            head += 1;
            for (d, _) in m.moves(c) {
                if label[d] == usize::MAX {
                    label[d] = s;
                    comp.push(d);
                }
            }
        }
        if comp.len() > best.len() {
            best = comp;
        }
    }
    best.sort_unstable();
    best
}

/// 8-connected Dijkstra from `s`, no corner cutting; `f64::INFINITY` where unreachable.
fn dijkstra(m: &Map, s: usize, dist: &mut [f64]) {
    dist.fill(f64::INFINITY);
    dist[s] = 0.0;
    let mut heap = BinaryHeap::new();
    // Non-negative f64 order as their bit patterns.
    heap.push(Reverse((0u64, s)));
    while let Some(Reverse((bits, c))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[c] {
            continue;
        }
        for (n, cost) in m.moves(c) {
            let nd = d + cost;
            if nd < dist[n] {
                dist[n] = nd;
                heap.push(Reverse((nd.to_bits(), n)));
            }
        }
    }
}

/// (start cell, goal cell, Dijkstra length) per bucket, every bucket full.
fn pick_problems(m: &Map, comp: &[usize], rng: &mut Rng) -> Vec<Vec<(usize, usize, f64)>> {
    let mut buckets: Vec<Vec<(usize, usize, f64)>> = Vec::new();
    let mut dist = vec![f64::INFINITY; SIDE * SIDE];
    let mut far = comp[rng.below(comp.len())];
    for t in 0..MAX_SOURCES {
        // Alternate random sources with the farthest cell from the last one, which reaches the
        // long buckets.
        let s = if t % 2 == 0 {
            comp[rng.below(comp.len())]
        } else {
            far
        };
        dijkstra(m, s, &mut dist);
        // One random goal per bucket (reservoir sampling), so each source adds at most one.
        let mut chosen: Vec<(usize, usize)> = Vec::new();
        let mut far_d = 0.0;
        for &g in comp {
            let d = dist[g];
            if g == s || !d.is_finite() {
                continue;
            }
            if d > far_d {
                (far_d, far) = (d, g);
            }
            let b = (d / 4.0) as usize;
            if b >= chosen.len() {
                chosen.resize(b + 1, (0, usize::MAX));
            }
            chosen[b].0 += 1;
            if rng.below(chosen[b].0) == 0 {
                chosen[b].1 = g;
            }
        }
        if chosen.len() > buckets.len() {
            buckets.resize(chosen.len(), Vec::new());
        }
        for (b, &(count, g)) in chosen.iter().enumerate() {
            if count > 0 && buckets[b].len() < PER_BUCKET {
                buckets[b].push((s, g, dist[g]));
            }
        }
        if t >= 40 && buckets.iter().all(|b| b.len() == PER_BUCKET) {
            break;
        }
    }
    let full = buckets
        .iter()
        .position(|b| b.len() < PER_BUCKET)
        .unwrap_or(buckets.len());
    buckets.truncate(full);
    buckets
}

/// The `pathfinding` crate's A* (integer costs in 1e-6 cells), as an independent check.
fn pathfinding_length(m: &Map, s: usize, g: usize) -> Option<f64> {
    let (gx, gy) = ((g % SIDE) as i64, (g / SIDE) as i64);
    let scaled = |c: f64| (c * 1e6).round() as u64;
    let (_, cost) = pathfinding::directed::astar::astar(
        &s,
        |&c| m.moves(c).map(move |(n, c)| (n, scaled(c))),
        |&c| {
            let (dx, dy) = (
                ((c % SIDE) as i64 - gx).unsigned_abs(),
                ((c / SIDE) as i64 - gy).unsigned_abs(),
            );
            let (lo, hi) = (dx.min(dy), dx.max(dy));
            lo * 1_414_213 + (hi - lo) * 1_000_000
        },
        |&c| c == g,
    )?;
    Some(cost as f64 / 1e6)
}

struct Spec {
    set: &'static str,
    name: &'static str,
    build: fn(&mut Rng) -> Map,
}

const SPECS: [Spec; 7] = [
    Spec {
        set: "random",
        name: "random512-40-0",
        build: |r| random_map(r, 0.40),
    },
    Spec {
        set: "random",
        name: "random512-40-1",
        build: |r| random_map(r, 0.40),
    },
    Spec {
        set: "maze",
        name: "maze512-32-0",
        build: |r| maze_map(r, 32),
    },
    Spec {
        set: "maze",
        name: "maze512-16-0",
        build: |r| maze_map(r, 16),
    },
    Spec {
        set: "room",
        name: "8room_000",
        build: |r| room_map(r, 8),
    },
    Spec {
        set: "room",
        name: "16room_000",
        build: |r| room_map(r, 16),
    },
    Spec {
        set: "game",
        name: "open512-0",
        build: |r| open_map(r, 16),
    },
];

fn generate(
    out: &Path,
    seed: u64,
    index: usize,
    spec: &Spec,
    verify_every: usize,
) -> Result<String, String> {
    let t0 = Instant::now();
    let mut rng = Rng(seed ^ (index as u64 + 1).wrapping_mul(0xA24B_AED4_963E_E407));
    let map = (spec.build)(&mut rng);
    let file = format!("{}.map", spec.name);
    let text = map.text();
    // The text goes through our own parser: the file is exactly what the loader reads.
    let grid = parse_map(&text, &file).map_err(|e| e.to_string())?;
    let comp = largest_component(&map);
    let buckets = pick_problems(&map, &comp, &mut rng);
    let obstacles = ObstacleMap::new(&grid);
    let mut ws = SearchWorkspace::new(SIDE, SIDE).map_err(|e| e.to_string())?;
    let exact = SearchOptions::exact_8_connected();
    let mut scen = String::from("version 1\n");
    let (mut count, mut checked) = (0, 0);
    let long = buckets.len().saturating_sub(5);
    for (b, problems) in buckets.iter().enumerate() {
        for &(s, g, len) in problems {
            count += 1;
            let _ = writeln!(
                scen,
                "{b}\t{file}\t{SIDE}\t{SIDE}\t{}\t{}\t{}\t{}\t{len:.8}",
                s % SIDE,
                s / SIDE,
                g % SIDE,
                g / SIDE
            );
            if b < long && (count - 1) % verify_every != 0 {
                continue;
            }
            let p = ScenarioProblem {
                bucket: b as u32,
                map: file.clone(),
                width: SIDE,
                height: SIDE,
                start: (s % SIDE, s / SIDE),
                goal: (g % SIDE, g / SIDE),
                optimal_length: 0.0,
            };
            let stats = search(&mut ws, &obstacles, p.start_point(), p.goal_point(), &exact)
                .map_err(|e| format!("{}: exact search failed: {e}", spec.name))?;
            let exact_len = stats.length_m;
            if (exact_len - len).abs() > 1e-6 {
                return Err(format!(
                    "{}: {:?} -> {:?}: exact search {exact_len} but Dijkstra {len}",
                    spec.name, p.start, p.goal
                ));
            }
            if checked % 50 == 0 {
                let pf = pathfinding_length(&map, s, g).ok_or("pathfinding found no path")?;
                if (pf - len).abs() > 1e-3 {
                    return Err(format!(
                        "{}: {:?} -> {:?}: exact search {len} but pathfinding {pf}",
                        spec.name, p.start, p.goal
                    ));
                }
            }
            checked += 1;
        }
    }
    let map_path = out.join("maps").join(spec.set).join(&file);
    let scen_path = out.join("scen").join(spec.set).join(format!("{file}.scen"));
    for (path, body) in [(&map_path, &text), (&scen_path, &scen)] {
        std::fs::create_dir_all(path.parent().expect("has a parent"))
            .and_then(|_| std::fs::write(path, body))
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    let free = map.blocked.iter().filter(|b| !**b).count();
    Ok(format!(
        "{} free={:.3} component={:.3} problems={count} checked_by_exact_search={checked} buckets={} longest_optimal={:.2} seconds={:.1}\n{}",
        map_path.display(),
        free as f64 / (SIDE * SIDE) as f64,
        comp.len() as f64 / (SIDE * SIDE) as f64,
        buckets.len(),
        buckets
            .last()
            .and_then(|b| b.iter().map(|p| p.2).reduce(f64::max))
            .unwrap_or(0.0),
        t0.elapsed().as_secs_f64(),
        scen_path.display()
    ))
}

fn main() -> ExitCode {
    let mut it = std::env::args().skip(1);
    let (mut out, mut seed, mut only) = (PathBuf::from("extra_maps"), 1u64, None);
    let mut verify_every = 1usize;
    while let Some(a) = it.next() {
        let value = it.next();
        match (a.as_str(), value) {
            ("--out", Some(v)) => out = PathBuf::from(v),
            ("--seed", Some(v)) => match v.parse() {
                Ok(s) => seed = s,
                Err(e) => {
                    eprintln!("error: --seed: {e}");
                    return ExitCode::from(2);
                }
            },
            ("--only", Some(v)) => only = Some(v),
            ("--verify-every", Some(v)) => match v.parse() {
                Ok(n) if n >= 1 => verify_every = n,
                _ => {
                    eprintln!("error: --verify-every `{v}` is not a whole number >= 1");
                    return ExitCode::from(2);
                }
            },
            _ => {
                eprintln!(
                    "usage: gen_maps [--out DIR] [--seed S] [--only NAME] [--verify-every N]  (names: {})",
                    SPECS.map(|s| s.name).join(", ")
                );
                return ExitCode::from(2);
            }
        }
    }
    for (i, spec) in SPECS.iter().enumerate() {
        if only.as_deref().is_some_and(|o| o != spec.name) {
            continue;
        }
        match generate(&out, seed, i, spec, verify_every) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
