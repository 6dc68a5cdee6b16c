//! Criterion benchmark `search`: the loose A* + Algorithm 1 against exact grid A* peers on the
//! longest bucket of standard Moving AI maps, all in the same run.
//!
//! ```text
//! cargo bench --bench search
//! ```
//!
//! Planners, per map (each iteration solves every problem of the longest bucket once):
//! - `loose_default`: [`SearchOptions::default`] (ring children, k = 4, Case-1 heuristic) + Algorithm 1;
//! - `loose_compass_k8`: compass children, k = 8, otherwise default, + Algorithm 1;
//! - `own_astar_k1`: our exact 8-connected A* ([`SearchOptions::exact_8_connected`]);
//! - `pathfinding_astar`: the `pathfinding` crate's `astar`, 8-connected, octile heuristic, no corner cutting;
//! - `grid_pathfinding_jps`: the `grid_pathfinding` crate's JPS. It lets diagonal moves cut blocked
//!   corners, an easier problem than the others solve, and its paths are not comparable in length.
//!
//! Before timing, each planner's median and maximum length ratio to the scenario optimum are printed
//! as `RATIO map=.. planner=.. median=.. max=.. solved=../..` lines.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use formation::io::movingai::{find_scenario_map, load_map, load_scenario, ScenarioProblem};
use formation::prelude::*;
use grid_pathfinding::PathingGrid;
use grid_util::grid::ValueGrid;
use grid_util::point::Point;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

const MAPS: [&str; 5] = [
    "street/Berlin_0_512.map.scen",
    "dao/brc202d.map.scen",
    "room/32room_000.map.scen",
    "random/random512-10-0.map.scen",
    "maze/maze512-1-0.map.scen",
];

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai/scen")
}

struct Case {
    name: String,
    grid: OccupancyGrid,
    problems: Vec<ScenarioProblem>,
}

fn load_case(rel: &str) -> Case {
    let scen = shared().join(rel);
    let all = load_scenario(&scen).unwrap_or_else(|e| panic!("{e}"));
    let last = all.iter().map(|p| p.bucket).max().expect("no problems");
    let problems: Vec<_> = all.into_iter().filter(|p| p.bucket == last).collect();
    let grid =
        load_map(find_scenario_map(&scen, &problems[0].map).expect("map not found")).unwrap();
    let name = Path::new(rel)
        .file_name()
        .unwrap()
        .to_string_lossy()
        .replace(".map.scen", "");
    Case {
        name,
        grid,
        problems,
    }
}

/// Cell (x, text row) of a scenario point, in the peers' coordinates (y down, as the text).
fn cell(p: (usize, usize)) -> (i32, i32) {
    (p.0 as i32, p.1 as i32)
}

struct Peers {
    free: Vec<bool>,
    w: i32,
    h: i32,
    jps: PathingGrid,
}

impl Peers {
    fn new(grid: &OccupancyGrid) -> Self {
        let (w, h) = (grid.width() as i32, grid.height() as i32);
        // Text-row order (y down) as the scenario files count.
        let free: Vec<bool> = (0..h)
            .flat_map(|r| (0..w).map(move |x| (x, r)))
            .map(|(x, r)| !grid.is_occupied(x as i64, (h - 1 - r) as i64))
            .collect();
        let mut jps = PathingGrid::new(w as usize, h as usize, false);
        for r in 0..h {
            for x in 0..w {
                if !free[(r * w + x) as usize] {
                    jps.set(x, r, true);
                }
            }
        }
        jps.generate_components();
        Peers { free, w, h, jps }
    }

    fn is_free(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.w && y < self.h && self.free[(y * self.w + x) as usize]
    }

    /// `pathfinding::astar`, 8-connected without corner cutting; costs in 1e-6 cells.
    fn pathfinding_astar(&self, s: (i32, i32), g: (i32, i32)) -> Option<f64> {
        const STRAIGHT: u64 = 1_000_000;
        const DIAGONAL: u64 = 1_414_214;
        let octile = |&(x, y): &(i32, i32)| {
            let (dx, dy) = (
                (x - g.0).unsigned_abs() as u64,
                (y - g.1).unsigned_abs() as u64,
            );
            let (lo, hi) = (dx.min(dy), dx.max(dy));
            // Floor of the exact octile distance keeps the heuristic admissible.
            lo * 1_414_213 + (hi - lo) * STRAIGHT
        };
        let successors = |&(x, y): &(i32, i32)| {
            let mut out = Vec::with_capacity(8);
            for (dx, dy) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (nx, ny) = (x + dx, y + dy);
                if !self.is_free(nx, ny) {
                    continue;
                }
                if dx != 0 && dy != 0 {
                    if !(self.is_free(x + dx, y) && self.is_free(x, y + dy)) {
                        continue;
                    }
                    out.push(((nx, ny), DIAGONAL));
                } else {
                    out.push(((nx, ny), STRAIGHT));
                }
            }
            out
        };
        let (path, _) = pathfinding::directed::astar::astar(&s, successors, octile, |p| *p == g)?;
        Some(cells_length(path.iter().copied()))
    }

    fn jps(&self, s: (i32, i32), g: (i32, i32)) -> Option<f64> {
        let path =
            self.jps
                .get_path_single_goal(Point::new(s.0, s.1), Point::new(g.0, g.1), false)?;
        Some(cells_length(path.iter().map(|p| (p.x, p.y))))
    }
}

fn cells_length(cells: impl Iterator<Item = (i32, i32)>) -> f64 {
    let pts: Vec<(i32, i32)> = cells.collect();
    pts.windows(2)
        .map(|w| (((w[1].0 - w[0].0).pow(2) + (w[1].1 - w[0].1).pow(2)) as f64).sqrt())
        .sum()
}

fn loose(
    map: &ObstacleMap,
    ws: &mut SearchWorkspace,
    p: &ScenarioProblem,
    opts: &SearchOptions,
    reduce: bool,
) -> Option<f64> {
    search(ws, map, p.start_point(), p.goal_point(), opts).ok()?;
    if reduce {
        ws.reduce_path(map, opts.clearance_m).ok()?;
    }
    Some(polyline_length(ws.path()))
}

fn report_ratios(case: &str, planner: &str, lengths: &[Option<f64>], problems: &[ScenarioProblem]) {
    let mut r: Vec<f64> = lengths
        .iter()
        .zip(problems)
        .filter_map(|(l, p)| l.map(|l| l / p.optimal_length))
        .collect();
    r.sort_by(f64::total_cmp);
    let median = r.get(r.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "RATIO map={case} planner={planner} median={median:.4} max={:.4} solved={}/{}",
        r.last().copied().unwrap_or(f64::NAN),
        r.len(),
        problems.len()
    );
}

/// A planner under test: problem index to path length (`None` if unsolved).
type Planner<'a> = Box<dyn FnMut(usize) -> Option<f64> + 'a>;

fn bench_search(c: &mut Criterion) {
    let compass = SearchOptions {
        children: Children::Compass,
        k: 8,
        ..SearchOptions::default()
    };
    let exact = SearchOptions::exact_8_connected();
    for rel in MAPS {
        let case = load_case(rel);
        let map = ObstacleMap::new(&case.grid);
        let new_ws = || SearchWorkspace::new(case.grid.width(), case.grid.height()).unwrap();
        let (mut ws1, mut ws2, mut ws3) = (new_ws(), new_ws(), new_ws());
        let peers = Peers::new(&case.grid);
        let ps = &case.problems;
        let ends: Vec<_> = ps.iter().map(|p| (cell(p.start), cell(p.goal))).collect();

        let planners: [(&str, Planner<'_>); 5] = [
            (
                "loose_default",
                Box::new(|i| loose(&map, &mut ws1, &ps[i], &SearchOptions::default(), true)),
            ),
            (
                "loose_compass_k8",
                Box::new(|i| loose(&map, &mut ws2, &ps[i], &compass, true)),
            ),
            (
                "own_astar_k1",
                Box::new(|i| loose(&map, &mut ws3, &ps[i], &exact, false)),
            ),
            (
                "pathfinding_astar",
                Box::new(|i| peers.pathfinding_astar(ends[i].0, ends[i].1)),
            ),
            (
                "grid_pathfinding_jps",
                Box::new(|i| peers.jps(ends[i].0, ends[i].1)),
            ),
        ];
        let mut group = c.benchmark_group(format!("search/{}", case.name));
        group.throughput(Throughput::Elements(ps.len() as u64));
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(500));
        group.measurement_time(Duration::from_secs(3));
        for (name, mut plan) in planners {
            let lengths: Vec<Option<f64>> = (0..ps.len()).map(&mut plan).collect();
            report_ratios(&case.name, name, &lengths, ps);
            group.bench_function(BenchmarkId::new(name, ps.len()), |b| {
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
