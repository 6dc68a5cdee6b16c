//! Criterion benchmark `search`: our planners against grid and any-angle peers on Moving AI maps,
//! all in the same run (issue 10, item 7).
//!
//! ```text
//! cargo bench --bench search                 # full run
//! cargo bench --bench search -- --quick      # criterion's quick mode
//! FORMATION_EXTRA_MAPS=/work/extra_maps cargo bench --bench search
//! ```
//!
//! Problems: per map, the 50 problems of the 5 longest buckets of its scenario. Maps: street
//! (`Berlin_0_256`, `Berlin_0_512`), room (`32room_000`, `8room_000`), random (`random512-10-0`,
//! `random512-40-0`), maze (`maze512-1-0`, `maze512-32-0`), game (`dao/brc202d`, `dao/den312d`,
//! `dao/arena`: 49 x 49, the smallest, where A* itself takes tens of microseconds).
//! Held out (other seeds and sizes of the synthetic classes, used to tune nothing):
//! `random512-40-1`, `16room_000`, `maze512-16-0`, and `game/open512-0` (an open map with 16
//! rectangles: few obstacles and long sight lines, as game maps' arenas and fields).
//! The shared set is read from `../shared/data/movingai`; `8room_000`, `random512-40-0`,
//! `maze512-32-0` and the held-out maps from the directory named by the environment variable `FORMATION_EXTRA_MAPS`
//! (laid out as `maps/<set>/` and `scen/<set>/`, as `cargo run --example gen_maps` writes it).
//! A map whose files are missing is skipped with a printed `SKIP` line.
//! Run as a test (`cargo test --all-targets`, no `--bench` argument) it does only `den312d`.
//! `FORMATION_BENCH_MAPS=Berlin_0_256,maze512-32-0` restricts the run to the maps named, and
//! `FORMATION_BENCH_PLANNERS=polyanya,pathfinding_astar` to the planners named.
//!
//! Planners (every row of ours is search + Algorithm 1, [`SearchWorkspace::reduce_path`]):
//! - `ours_default_alg1`: [`SearchOptions::default`] ([`Children::Auto`]: the subgoal graph where
//!   it is sparse, the jump search elsewhere; the `MEMORY` line names the policy it chose);
//! - `ours_subgoal_alg1`: the subgoal-graph policy ([`Children::Subgoal`]), otherwise default;
//! - `ours_jps_alg1`: jump point search on the clearance mask ([`Children::Jps`]), otherwise
//!   default;
//! - `ours_ring_k4_alg1`: the paper's ring children with `k = 4`, otherwise default (skipped,
//!   with a note, while it is the same options as the default);
//! - `ours_compass_k8_alg1`: the paper's compass children with `k = 8`, otherwise default;
//! - `ours_exact8_alg1`: our exact 8-connected A* ([`SearchOptions::exact_8_connected`]);
//! - `pathfinding_astar`: the `pathfinding` crate's `astar`, 8-connected, octile heuristic, no
//!   corner cutting, with a successor function that allocates nothing (a fixed array, filtered);
//! - `grid_pathfinding_jps`: the `grid_pathfinding` crate's JPS. It lets diagonal moves cut
//!   blocked corners, an easier problem than the others solve, so its lengths can be shorter than
//!   the scenario's optimum;
//! - `polyanya`: the `polyanya` crate (any-angle, optimal on its mesh, `f32`). Its navigation mesh
//!   is built here from the grid: free cells merged greedily into rectangles, every rectangle edge
//!   split at the corners of its neighbours (T-junctions) so polygons share whole edges.
//!
//! Before timing, per map and planner, the run prints
//! - `BUILD map=.. planner=.. ms=..`: what a planner builds once per map (our obstacle map and
//!   workspace, the default's and the subgoal policy's prepared index, the JPS grid with its
//!   components, the polyanya mesh), not part of the query times, and `MEMORY map=.. planner=..
//!   bytes_per_cell=..` for our prepared workspaces;
//! - `RATIO map=.. planner=.. median=.. max=.. solved=../..`: path length over the scenario's
//!   optimal 8-connected length;
//! - `TIME map=.. planner=.. median_us=.. p95_us=..`: each problem timed once, as the `movingai`
//!   example times it (median per query);
//! - `CHECK map=.. planner=polyanya segments_through_occupied_cells=.. segments_between_diagonal_obstacles=..`:
//!   polyanya's paths tested exactly against the grid (both should be 0: its lengths are then
//!   those of valid any-angle paths, which may touch obstacle corners).
//!
//! Criterion then times each planner solving all 50 problems (throughput in problems), 10 samples
//! of equal iteration counts (flat sampling) and a short measurement time. `scripts/search_bench_table.py`
//! turns the output into a markdown table. With `-- --quick` the whole run took 24 minutes on a
//! loaded 2-vCPU VM (load average 4-6); a full run does about 10 iterations per planner instead of
//! 1-3 and takes several times longer: the paper's ring `k = 4` (today's default) dominates.

use criterion::{
    criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput,
};
use formation::io::movingai::{find_scenario_map, load_map, load_scenario, ScenarioProblem};
use formation::prelude::*;
use glam::Vec2;
use grid_pathfinding::PathingGrid;
use grid_util::grid::ValueGrid;
use grid_util::point::Point;
use std::collections::HashMap;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Where a map's files live.
#[derive(Clone, Copy)]
enum Source {
    Shared,
    Extra,
}

const MAPS: [(Source, &str, &str); 15] = [
    (Source::Shared, "street", "Berlin_0_256"),
    (Source::Shared, "street", "Berlin_0_512"),
    (Source::Shared, "room", "32room_000"),
    (Source::Extra, "room", "8room_000"),
    (Source::Shared, "random", "random512-10-0"),
    (Source::Extra, "random", "random512-40-0"),
    (Source::Shared, "maze", "maze512-1-0"),
    (Source::Extra, "maze", "maze512-32-0"),
    (Source::Shared, "dao", "brc202d"),
    (Source::Shared, "dao", "den312d"),
    (Source::Shared, "dao", "arena"),
    // Held out: other seeds and sizes of the synthetic classes, not used to tune anything.
    (Source::Extra, "random", "random512-40-1"),
    (Source::Extra, "room", "16room_000"),
    (Source::Extra, "maze", "maze512-16-0"),
    (Source::Extra, "game", "open512-0"),
];

/// Problems per map: those of the longest `LONGEST_BUCKETS` buckets.
const LONGEST_BUCKETS: usize = 5;

fn scen_root(source: Source) -> Option<PathBuf> {
    match source {
        Source::Shared => {
            Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/scen"))
        }
        Source::Extra => {
            std::env::var_os("FORMATION_EXTRA_MAPS").map(|d| PathBuf::from(d).join("scen"))
        }
    }
}

struct Case {
    name: String,
    grid: OccupancyGrid,
    problems: Vec<ScenarioProblem>,
}

/// The map and the problems of its longest buckets, or why they cannot be loaded.
fn load_case(source: Source, set: &str, name: &str) -> Result<Case, String> {
    let root = scen_root(source).ok_or("FORMATION_EXTRA_MAPS is not set")?;
    let scen = root.join(set).join(format!("{name}.map.scen"));
    let all = load_scenario(&scen).map_err(|e| e.to_string())?;
    let mut buckets: Vec<u32> = all.iter().map(|p| p.bucket).collect();
    buckets.sort_unstable();
    buckets.dedup();
    let first = buckets[buckets.len().saturating_sub(LONGEST_BUCKETS)..]
        .first()
        .copied()
        .ok_or("no problems")?;
    let problems: Vec<_> = all.into_iter().filter(|p| p.bucket >= first).collect();
    let map = find_scenario_map(&scen, &problems[0].map)
        .ok_or_else(|| format!("map `{}` of {} not found", problems[0].map, scen.display()))?;
    let grid = load_map(map).map_err(|e| e.to_string())?;
    Ok(Case {
        name: name.to_string(),
        grid,
        problems,
    })
}

/// Cell (x, text row) of a scenario point, in the grid peers' coordinates (y down, as the text).
fn cell(p: (usize, usize)) -> (i32, i32) {
    (p.0 as i32, p.1 as i32)
}

/// The free cells in text-row order (y down), as the grid peers index them.
struct FreeCells {
    free: Vec<bool>,
    w: i32,
    h: i32,
}

impl FreeCells {
    fn new(grid: &OccupancyGrid) -> Self {
        let (w, h) = (grid.width() as i32, grid.height() as i32);
        let free = (0..h)
            .flat_map(|r| (0..w).map(move |x| (x, r)))
            .map(|(x, r)| !grid.is_occupied(x as i64, (h - 1 - r) as i64))
            .collect();
        FreeCells { free, w, h }
    }

    fn is_free(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.w && y < self.h && self.free[(y * self.w + x) as usize]
    }

    /// `pathfinding::astar`, 8-connected without corner cutting; costs in 1e-6 cells.
    fn pathfinding_astar(&self, s: (i32, i32), g: (i32, i32)) -> Option<f64> {
        const STRAIGHT: u64 = 1_000_000;
        const DIAGONAL: u64 = 1_414_214;
        const MOVES: [(i32, i32); 8] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        let octile = |&(x, y): &(i32, i32)| {
            let (dx, dy) = (
                (x - g.0).unsigned_abs() as u64,
                (y - g.1).unsigned_abs() as u64,
            );
            let (lo, hi) = (dx.min(dy), dx.max(dy));
            // Floor of the exact octile distance keeps the heuristic admissible.
            lo * 1_414_213 + (hi - lo) * STRAIGHT
        };
        // A fixed array filtered lazily: no allocation per expansion.
        let successors = |&(x, y): &(i32, i32)| {
            MOVES.into_iter().filter_map(move |(dx, dy)| {
                let (nx, ny) = (x + dx, y + dy);
                if !self.is_free(nx, ny) {
                    return None;
                }
                if dx == 0 || dy == 0 {
                    return Some(((nx, ny), STRAIGHT));
                }
                (self.is_free(x + dx, y) && self.is_free(x, y + dy)).then_some(((nx, ny), DIAGONAL))
            })
        };
        let (path, _) = pathfinding::directed::astar::astar(&s, successors, octile, |p| *p == g)?;
        Some(cells_length(&path))
    }
}

fn jps_grid(free: &FreeCells) -> PathingGrid {
    let mut jps = PathingGrid::new(free.w as usize, free.h as usize, false);
    for r in 0..free.h {
        for x in 0..free.w {
            if !free.is_free(x, r) {
                jps.set(x, r, true);
            }
        }
    }
    jps.generate_components();
    jps
}

fn jps(grid: &PathingGrid, s: (i32, i32), g: (i32, i32)) -> Option<f64> {
    let path = grid.get_path_single_goal(Point::new(s.0, s.1), Point::new(g.0, g.1), false)?;
    let cells: Vec<(i32, i32)> = path.iter().map(|p| (p.x, p.y)).collect();
    Some(cells_length(&cells))
}

fn cells_length(cells: &[(i32, i32)]) -> f64 {
    cells
        .windows(2)
        .map(|w| (((w[1].0 - w[0].0).pow(2) + (w[1].1 - w[0].1).pow(2)) as f64).sqrt())
        .sum()
}

/// A polyanya navigation mesh of the free cells (x right, y up, one unit per cell, as the
/// world frame of [`load_map`]): greedy maximal rectangles, with the edges split at T-junctions.
fn polyanya_mesh(grid: &OccupancyGrid) -> Result<polyanya::Mesh, String> {
    let (w, h) = (grid.width(), grid.height());
    let mut used = vec![false; w * h];
    let open = |used: &[bool], x: usize, y: usize| {
        !used[y * w + x] && !grid.is_occupied(x as i64, y as i64)
    };
    // Rectangles [x0, x1) x [y0, y1) in cells.
    let mut rects: Vec<[usize; 4]> = Vec::new();
    for y0 in 0..h {
        for x0 in 0..w {
            if !open(&used, x0, y0) {
                continue;
            }
            let mut x1 = x0 + 1;
            while x1 < w && open(&used, x1, y0) {
                x1 += 1;
            }
            let mut y1 = y0 + 1;
            while y1 < h && (x0..x1).all(|x| open(&used, x, y1)) {
                y1 += 1;
            }
            for y in y0..y1 {
                used[y * w + x0..y * w + x1].fill(true);
            }
            rects.push([x0, y0, x1, y1]);
        }
    }
    let mut index: HashMap<(usize, usize), u32> = HashMap::new();
    for &[x0, y0, x1, y1] in &rects {
        for corner in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
            let next = index.len() as u32;
            index.entry(corner).or_insert(next);
        }
    }
    let mut vertex_polygons: Vec<Vec<u32>> = vec![Vec::new(); index.len()];
    let mut polygons = Vec::with_capacity(rects.len());
    for (p, &[x0, y0, x1, y1]) in rects.iter().enumerate() {
        // Counter-clockwise boundary, every lattice point on it that is some rectangle's corner.
        let boundary = (x0..x1)
            .map(|x| (x, y0))
            .chain((y0..y1).map(|y| (x1, y)))
            .chain((x0 + 1..=x1).rev().map(|x| (x, y1)))
            .chain((y0 + 1..=y1).rev().map(|y| (x0, y)));
        let vertices: Vec<u32> = boundary.filter_map(|q| index.get(&q).copied()).collect();
        for &v in &vertices {
            vertex_polygons[v as usize].push(p as u32);
        }
        polygons.push(vertices);
    }
    // A polygon with at most one neighbour across an edge is a dead end ("one way").
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for vs in &polygons {
        for i in 0..vs.len() {
            let (a, b) = (vs[i], vs[(i + 1) % vs.len()]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let polygons: Vec<polyanya::Polygon> = polygons
        .into_iter()
        .map(|vs| {
            let shared = (0..vs.len())
                .filter(|&i| {
                    let (a, b) = (vs[i], vs[(i + 1) % vs.len()]);
                    edges[&(a.min(b), a.max(b))] == 2
                })
                .count();
            polyanya::Polygon::new(vs, shared <= 1)
        })
        .collect();
    let mut coords = vec![Vec2::ZERO; index.len()];
    for (&(x, y), &v) in &index {
        coords[v as usize] = Vec2::new(x as f32, y as f32);
    }
    let vertices = coords
        .into_iter()
        .zip(vertex_polygons)
        .map(|(c, ps)| polyanya::Vertex::new(c, ps))
        .collect();
    let mut mesh = polyanya::Mesh::new(vertices, polygons).map_err(|e| e.to_string())?;
    // Orders each vertex's polygons counter-clockwise and marks the obstacle gaps between them.
    mesh.reorder_neighbors_ccw_and_fix_corners();
    Ok(mesh)
}

/// The polyanya path from the problem's start, as points (x right, y up).
fn polyanya_path(mesh: &polyanya::Mesh, p: &ScenarioProblem) -> Option<Vec<(f64, f64)>> {
    let (s, g) = (p.start_point(), p.goal_point());
    let path = mesh.path(
        Vec2::new(s.x as f32, s.y as f32),
        Vec2::new(g.x as f32, g.y as f32),
    )?;
    let rest = path.path.iter().map(|v| (v.x as f64, v.y as f64));
    Some(std::iter::once((s.x, s.y)).chain(rest).collect())
}

fn points_length(pts: &[(f64, f64)]) -> f64 {
    pts.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// Whether the segment `a b` meets the open interior of cell `(ix, iy)`: the midpoint of its
/// chord through the closed cell (Liang-Barsky) is strictly inside, as a chord of a convex set
/// is either on its boundary or inside it.
fn segment_enters_cell(a: (f64, f64), b: (f64, f64), ix: i64, iy: i64) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - ix as f64),
        (dx, ix as f64 + 1.0 - a.0),
        (-dy, a.1 - iy as f64),
        (dy, iy as f64 + 1.0 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    if t0 > t1 {
        return false;
    }
    let t = 0.5 * (t0 + t1);
    let (x, y) = (a.0 + t * dx - ix as f64, a.1 + t * dy - iy as f64);
    const EPS: f64 = 1e-4;
    x > EPS && x < 1.0 - EPS && y > EPS && y < 1.0 - EPS
}

/// Segments of `pts` that pass through a cell corner whose two occupied cells touch only there
/// (one diagonal occupied, the other free): such a path slips between them, which the 8-connected
/// rules (no corner cutting) forbid. Lattice points within a cell of a sample point every quarter
/// cell are tested exactly (distance to the segment below 1e-6).
fn diagonal_squeezes(grid: &OccupancyGrid, pts: &[(f64, f64)]) -> usize {
    let squeeze = |ix: i64, iy: i64| {
        let occ = |dx: i64, dy: i64| grid.is_occupied(ix + dx, iy + dy);
        let (sw, se, nw, ne) = (occ(-1, -1), occ(0, -1), occ(-1, 0), occ(0, 0));
        (sw && ne && !se && !nw) || (se && nw && !sw && !ne)
    };
    pts.windows(2)
        .filter(|w| {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let n = (len2.sqrt() * 4.0).ceil() as usize + 1;
            (0..=n).any(|k| {
                let t = k as f64 / n as f64;
                let (ix, iy) = ((a.0 + t * dx).round() as i64, (a.1 + t * dy).round() as i64);
                let u = if len2 > 0.0 {
                    (((ix as f64 - a.0) * dx + (iy as f64 - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (a.0 + u * dx - ix as f64).hypot(a.1 + u * dy - iy as f64);
                d < 1e-6 && squeeze(ix, iy)
            })
        })
        .count()
}

/// Segments of `pts` that cross the interior of an occupied cell (touching a corner or running
/// along a wall is allowed, as in polyanya's model). Every cell within one of a sample point every
/// quarter cell is tested exactly.
fn segments_through_walls(grid: &OccupancyGrid, pts: &[(f64, f64)]) -> usize {
    pts.windows(2)
        .filter(|w| {
            let (a, b) = (w[0], w[1]);
            let n = ((b.0 - a.0).hypot(b.1 - a.1) * 4.0).ceil() as usize + 1;
            (0..=n).any(|k| {
                let t = k as f64 / n as f64;
                let (cx, cy) = (
                    (a.0 + t * (b.0 - a.0)).floor() as i64,
                    (a.1 + t * (b.1 - a.1)).floor() as i64,
                );
                (-1..=1).any(|ox| {
                    (-1..=1).any(|oy| {
                        let (ix, iy) = (cx + ox, cy + oy);
                        grid.is_occupied(ix, iy) && segment_enters_cell(a, b, ix, iy)
                    })
                })
            })
        })
        .count()
}

fn ours(
    map: &ObstacleMap,
    ws: &mut SearchWorkspace,
    p: &ScenarioProblem,
    opts: &SearchOptions,
) -> Option<f64> {
    search(ws, map, p.start_point(), p.goal_point(), opts).ok()?;
    ws.reduce_path(map, opts.clearance_m).ok()?;
    Some(polyline_length(ws.path()))
}

fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN),
        v.last().copied().unwrap_or(f64::NAN),
    )
}

fn report_ratios(case: &str, planner: &str, lengths: &[Option<f64>], problems: &[ScenarioProblem]) {
    let r: Vec<f64> = lengths
        .iter()
        .zip(problems)
        .filter_map(|(l, p)| l.map(|l| l / p.optimal_length))
        .collect();
    let solved = r.len();
    let (median, max) = median_max(r);
    println!(
        "RATIO map={case} planner={planner} median={median:.4} max={max:.4} solved={solved}/{}",
        problems.len()
    );
}

fn report_times(case: &str, planner: &str, plan: &mut Planner<'_>, n: usize) {
    let mut us: Vec<f64> = (0..n)
        .map(|i| {
            let t0 = Instant::now();
            black_box(plan(i));
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    us.sort_by(f64::total_cmp);
    let p95 = us[((us.len() - 1) as f64 * 0.95).round() as usize];
    println!(
        "TIME map={case} planner={planner} median_us={:.1} p95_us={p95:.1}",
        us[us.len() / 2]
    );
}

/// Runs `build`, printing its wall time as a `BUILD` line.
fn timed_build<T>(case: &str, planner: &str, build: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = build();
    println!(
        "BUILD map={case} planner={planner} ms={:.1}",
        t0.elapsed().as_secs_f64() * 1e3
    );
    out
}

/// The path checks of the `CHECK` line can fail: on a 2 x 2 grid whose occupied cells touch only
/// at a corner, a path between the free ones through that corner is a squeeze and not a crossing,
/// and a path into an occupied cell is a crossing.
fn self_check_path_tests() {
    let grid = OccupancyGrid::new(
        2,
        2,
        1.0,
        formation::nalgebra::Point2::origin(),
        &[true, false, false, true],
    )
    .expect("a valid 2 x 2 grid");
    let squeeze = [(1.5, 0.5), (0.5, 1.5)];
    assert_eq!(diagonal_squeezes(&grid, &squeeze), 1);
    assert_eq!(segments_through_walls(&grid, &squeeze), 0);
    let crossing = [(1.5, 0.5), (0.7, 0.2)];
    assert_eq!(segments_through_walls(&grid, &crossing), 1);
    assert_eq!(diagonal_squeezes(&grid, &crossing), 0);
}

/// A planner under test: problem index to path length (`None` if unsolved).
type Planner<'a> = Box<dyn FnMut(usize) -> Option<f64> + 'a>;

fn bench_search(c: &mut Criterion) {
    self_check_path_tests();
    let default = SearchOptions::default();
    let ring_k4 = SearchOptions {
        children: Children::Ring,
        k: 4,
        ..SearchOptions::default()
    };
    let compass_k8 = SearchOptions {
        children: Children::Compass,
        k: 8,
        ..SearchOptions::default()
    };
    let exact = SearchOptions::exact_8_connected();
    let subgoal = SearchOptions {
        children: Children::Subgoal,
        ..SearchOptions::default()
    };
    let jump = SearchOptions {
        children: Children::Jps,
        ..SearchOptions::default()
    };
    if ring_k4 == default {
        println!("NOTE ours_ring_k4_alg1 is SearchOptions::default() today: reported as ours_default_alg1");
    }
    // `cargo test --all-targets` (CI) runs this binary without `--bench`, and criterion then runs
    // each benchmark once: keep that a smoke test on the smallest map.
    let benching = std::env::args().any(|a| a == "--bench");
    let only = std::env::var("FORMATION_BENCH_MAPS")
        .ok()
        .or((!benching).then(|| "den312d".to_string()));
    for (source, set, name) in MAPS {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|m| m == name))
        {
            continue;
        }
        let case = match load_case(source, set, name) {
            Ok(case) => case,
            Err(e) => {
                println!("SKIP map={name}: {e}");
                continue;
            }
        };
        let cn = case.name.as_str();
        let (w, h) = (case.grid.width(), case.grid.height());
        let map = timed_build(cn, "ours_obstacle_map", || ObstacleMap::new(&case.grid));
        let new_ws = || SearchWorkspace::new(w, h).expect("a Moving AI map fits a workspace");
        let first = timed_build(cn, "ours_workspace", new_ws);
        let mut wss = [first, new_ws(), new_ws(), new_ws(), new_ws(), new_ws()];
        // What the default and the subgoal policy prepare once per map and clearance, timed apart
        // (a query prepares it lazily otherwise).
        for (i, opts, name) in [
            (0, &default, "ours_default_prepare"),
            (4, &subgoal, "ours_subgoal_prepare"),
            (5, &jump, "ours_jps_prepare"),
        ] {
            let ws = &mut wss[i];
            timed_build(cn, name, || ws.prepare(&map, opts)).expect("prepare");
            let policy = if ws.subgoal_graph().is_some() {
                "subgoal"
            } else {
                "jps"
            };
            let landmarks = ws.subgoal_graph().map_or(0, |g| g.landmark_count());
            println!(
                "MEMORY map={cn} planner={name} bytes_per_cell={:.1} policy={policy} landmarks={landmarks}",
                ws.bytes() as f64 / (w * h) as f64
            );
        }
        let free = FreeCells::new(&case.grid);
        let jps_grid = timed_build(cn, "grid_pathfinding_jps", || jps_grid(&free));
        let mesh = match timed_build(cn, "polyanya", || polyanya_mesh(&case.grid)) {
            Ok(m) => Some(m),
            Err(e) => {
                println!("SKIP map={cn} planner=polyanya: mesh rejected: {e}");
                None
            }
        };
        let ps = &case.problems;
        let ends: Vec<_> = ps.iter().map(|p| (cell(p.start), cell(p.goal))).collect();

        let [ws1, ws2, ws3, ws4, ws5, ws6] = &mut wss;
        let mut planners: Vec<(&str, Planner<'_>)> = vec![(
            "ours_default_alg1",
            Box::new(|i| ours(&map, ws1, &ps[i], &default)),
        )];
        if ring_k4 != default {
            planners.push((
                "ours_ring_k4_alg1",
                Box::new(|i| ours(&map, ws2, &ps[i], &ring_k4)),
            ));
        }
        planners.push((
            "ours_subgoal_alg1",
            Box::new(|i| ours(&map, ws5, &ps[i], &subgoal)),
        ));
        planners.push((
            "ours_jps_alg1",
            Box::new(|i| ours(&map, ws6, &ps[i], &jump)),
        ));
        planners.push((
            "ours_compass_k8_alg1",
            Box::new(|i| ours(&map, ws3, &ps[i], &compass_k8)),
        ));
        planners.push((
            "ours_exact8_alg1",
            Box::new(|i| ours(&map, ws4, &ps[i], &exact)),
        ));
        planners.push((
            "pathfinding_astar",
            Box::new(|i| free.pathfinding_astar(ends[i].0, ends[i].1)),
        ));
        planners.push((
            "grid_pathfinding_jps",
            Box::new(|i| jps(&jps_grid, ends[i].0, ends[i].1)),
        ));
        if let Some(mesh) = &mesh {
            let paths: Vec<_> = ps.iter().map(|p| polyanya_path(mesh, p)).collect();
            let through: usize = paths
                .iter()
                .flatten()
                .map(|pts| segments_through_walls(&case.grid, pts))
                .sum();
            let squeezes: usize = paths
                .iter()
                .flatten()
                .map(|pts| diagonal_squeezes(&case.grid, pts))
                .sum();
            println!("CHECK map={cn} planner=polyanya segments_through_occupied_cells={through} segments_between_diagonal_obstacles={squeezes}");
            planners.push((
                "polyanya",
                Box::new(|i| polyanya_path(mesh, &ps[i]).map(|pts| points_length(&pts))),
            ));
        }

        let mut group = c.benchmark_group(format!("search/{cn}"));
        group.throughput(Throughput::Elements(ps.len() as u64));
        group.sample_size(10);
        // Ten samples of the same iteration count, not criterion's 1 + 2 + ... + 10 iterations.
        group.sampling_mode(SamplingMode::Flat);
        group.warm_up_time(Duration::from_millis(300));
        group.measurement_time(Duration::from_secs(2));
        let keep = std::env::var("FORMATION_BENCH_PLANNERS").ok();
        planners.retain(|(planner, _)| {
            keep.as_deref()
                .is_none_or(|k| k.split(',').any(|p| p == *planner))
        });
        for (planner, mut plan) in planners {
            let lengths: Vec<Option<f64>> = (0..ps.len()).map(&mut plan).collect();
            report_ratios(cn, planner, &lengths, ps);
            report_times(cn, planner, &mut plan, ps.len());
            group.bench_function(BenchmarkId::new(planner, ps.len()), |b| {
                b.iter(|| {
                    for i in 0..ps.len() {
                        black_box(plan(i));
                    }
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_search);
criterion_main!(benches);
