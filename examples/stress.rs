//! Random scenarios at scale: random maps (obstacles, rooms, corridors of random widths, mazes),
//! random start and goal poses and random formations; every returned plan is replayed.
//!
//! ```text
//! cargo run --release --example stress -- --scenarios N --seed S
//! cargo run --release --example stress -- --maps ../shared/data/movingai/maps [--routes N] [--seed S]
//! ```
//!
//! `--maps DIR` draws the routes from every Moving AI `.map` under `DIR` instead (issue 9):
//! `--routes N` (default 2) open-space routes per map (`--reference ring`: the reference searched
//! with the paper's ring policy rather than the default fast search; `--extra-margin-m M`: the
//! search's extra clearance) (start and goal with no blocked cell within 2.5 m, heading along the
//! line to the goal), each planned for a 3-robot wedge (0.15 m, 0.6 m) and a 4-robot diamond
//! (0.25 m, 1.0 m); `scenarios` is then the number of plans tried.
//!
//! Last line, exactly:
//! `stress scenarios=<N> planned=<N> typed_errors=<N> contacts=<N> limit_violations=<N> panics=<N> median_us=<X>`
//! where `contacts` and `limit_violations` are summed over the replays of the returned plans,
//! `panics` are caught with `catch_unwind` (counted, not hidden) and `median_us` is the median
//! planning time of the returned plans. A non-zero `contacts`, `limit_violations` or `panics`
//! makes the exit status 1; `--verbose` prints each failing scenario's seed, `--only I` runs just
//! scenario I, and `STRESS_DEBUG=1` prints the samples of a plan that exceeds a limit.

use formation::formation::{plan_formation, Formation, FormationOptions, FormationPlan, Shape};
use formation::grid::OccupancyGrid;
use formation::nalgebra::Point2;
use formation::obstacles::ObstacleMap;
use formation::replay::replay_plan;
use formation::smooth::Pose;
use formation::trajectory::SpeedLimits;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::process::ExitCode;
use std::time::Instant;

/// SplitMix64: the scenario of seed `s` is the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const RES_M: f64 = 0.05;

/// A random map of one of four kinds, with a free band on the left and right for start and goal.
fn random_map(rng: &mut Rng) -> OccupancyGrid {
    let (w, h) = (160 + rng.below(120), 80 + rng.below(80));
    let mut occ = vec![false; w * h];
    let fill = |occ: &mut Vec<bool>, x0: usize, y0: usize, x1: usize, y1: usize| {
        for iy in y0.min(h)..y1.min(h) {
            for ix in x0.min(w)..x1.min(w) {
                occ[iy * w + ix] = true;
            }
        }
    };
    let margin = 40; // 2 m kept free at both ends
    match rng.below(4) {
        0 => {
            // Random blocks.
            for _ in 0..rng.below(12) {
                let (x, y) = (margin + rng.below(w - 2 * margin), rng.below(h));
                fill(&mut occ, x, y, x + 2 + rng.below(20), y + 2 + rng.below(20));
            }
        }
        1 => {
            // Rooms: walls across the map with a door of random width.
            let mut x = margin + rng.below(20);
            while x + 4 < w - margin {
                let door = 8 + rng.below(30);
                let at = rng.below(h.saturating_sub(door).max(1));
                fill(&mut occ, x, 0, x + 3, at);
                fill(&mut occ, x, at + door, x + 3, h);
                x += 20 + rng.below(40);
            }
        }
        2 => {
            // A corridor of random width and length in a wall.
            let width = 8 + rng.below(40);
            let (x0, x1) = (margin + rng.below(30), w - margin - rng.below(30));
            let at = rng.below(h.saturating_sub(width).max(1));
            fill(&mut occ, x0, 0, x1, at);
            fill(&mut occ, x0, at + width, x1, h);
        }
        _ => {
            // A coarse maze: posts on a lattice with random walls between them.
            let cell = 24 + rng.below(16);
            let mut x = margin;
            while x + cell < w - margin {
                let mut y = cell;
                while y < h {
                    fill(&mut occ, x, y, x + 2, y + 2);
                    if rng.below(3) == 0 {
                        fill(&mut occ, x, y, x + 2, y + cell / 2);
                    }
                    if rng.below(3) == 0 {
                        fill(&mut occ, x, y, x + cell / 2, y + 2);
                    }
                    y += cell;
                }
                x += cell;
            }
        }
    }
    OccupancyGrid::new(w, h, RES_M, Point2::origin(), &occ).expect("valid random map")
}

fn random_formation(rng: &mut Rng) -> Formation {
    let shape = [
        Shape::Wedge,
        Shape::LineAbreast,
        Shape::Column,
        Shape::Square,
        Shape::Diamond,
    ][rng.below(5)];
    let n = if matches!(shape, Shape::Square | Shape::Diamond) {
        4
    } else {
        1 + rng.below(4)
    };
    let radius = rng.range(0.06, 0.15);
    let spacing = rng.range(2.5, 5.0) * radius;
    let limits = SpeedLimits {
        v_max_mps: rng.range(0.3, 1.0),
        omega_max_radps: rng.range(0.8, 2.5),
        a_max_mps2: rng.range(0.3, 1.0),
    };
    // Overlapping presets are rejected by the constructor; fall back to a looser spacing.
    Formation::preset(shape, n, spacing, radius, limits)
        .or_else(|_| Formation::preset(shape, n, 4.0 * radius, radius, limits))
        .expect("4 radii never overlap")
}

fn replay_counts(grid: &OccupancyGrid, f: &Formation, plan: &FormationPlan) -> (usize, usize) {
    let report = replay_plan(grid, f, plan);
    if report.limit_violations > 0 && std::env::var_os("STRESS_DEBUG").is_some() {
        for (r, rep) in f.robots().iter().zip(&report.robots) {
            eprintln!(
                "  {} limits {:?} got {rep:?} q {:?} p {:?}",
                r.name,
                r.limits,
                plan.q_profiles.len(),
                plan.p_profiles.len()
            );
        }
        for (i, s) in plan.samples.iter().enumerate() {
            for w in s.windows(3) {
                let v0 = (w[1].state.position - w[0].state.position).norm() / 0.05;
                let v1 = (w[2].state.position - w[1].state.position).norm() / 0.05;
                let a = (v1 - v0) / 0.05;
                let lim = f.robots()[i].limits;
                let om = ((w[2].state.heading_rad - w[1].state.heading_rad + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI)
                    / 0.05;
                if a.abs() > lim.a_max_mps2 * (1.0 + 1e-6)
                    || v1 > lim.v_max_mps
                    || om.abs() > lim.omega_max_radps
                {
                    eprintln!(
                        "    R{} t {:.2} v {v1:.4} a {a:.3} om {om:.3} state {:?}",
                        i + 1,
                        w[2].t_s,
                        w[2].state
                    );
                }
            }
        }
    }
    (report.contacts.len(), report.limit_violations)
}

fn main() -> ExitCode {
    let mut it = std::env::args().skip(1);
    let (mut n, mut seed, mut verbose) = (1000usize, 1u64, false);
    let mut only: Option<usize> = None;
    let mut maps: Option<std::path::PathBuf> = None;
    let mut routes = 2usize;
    let mut ring = false;
    let mut extra_margin: Option<f64> = None;
    while let Some(a) = it.next() {
        let parsed = match a.as_str() {
            "--scenarios" => it.next().and_then(|v| v.parse().ok()).map(|v| n = v),
            "--seed" => it.next().and_then(|v| v.parse().ok()).map(|v| seed = v),
            "--only" => it
                .next()
                .and_then(|v| v.parse().ok())
                .map(|v: usize| only = Some(v)),
            "--maps" => it.next().map(|v| maps = Some(std::path::PathBuf::from(v))),
            "--routes" => it.next().and_then(|v| v.parse().ok()).map(|v| routes = v),
            "--extra-margin-m" => it
                .next()
                .and_then(|v| v.parse().ok())
                .map(|v| extra_margin = Some(v)),
            "--reference" => it
                .next()
                .filter(|v| v == "ring" || v == "default")
                .map(|v| ring = v == "ring"),
            "--verbose" => {
                verbose = true;
                Some(())
            }
            _ => None,
        };
        if parsed.is_none() {
            eprintln!(
                "usage: stress --scenarios N --seed S [--verbose] [--only I] | stress --maps DIR [--routes N] [--reference default|ring] [--extra-margin-m M] [--seed S] [--verbose]"
            );
            return ExitCode::from(2);
        }
    }
    // Panics are counted; keep the default hook from printing each one.
    std::panic::set_hook(Box::new(|_| {}));
    if let Some(dir) = maps {
        return map_routes(&dir, routes, ring, extra_margin, seed, verbose);
    }
    let (mut planned, mut typed, mut contacts, mut violations, mut panics) =
        (0usize, 0usize, 0usize, 0usize, 0usize);
    let mut times_us = Vec::new();
    for i in 0..n {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let scenario_seed = seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let mut rng = Rng(scenario_seed);
            let grid = random_map(&mut rng);
            let f = random_formation(&mut rng);
            let (w, h) = (grid.width() as f64 * RES_M, grid.height() as f64 * RES_M);
            let start = Pose::new(
                rng.range(0.8, 1.6),
                rng.range(0.5, h - 0.5),
                rng.range(-0.6, 0.6),
            );
            let goal = Pose::new(
                w - rng.range(0.8, 1.6),
                rng.range(0.5, h - 0.5),
                rng.range(-0.6, 0.6),
            );
            let map = ObstacleMap::new(&grid);
            let t0 = Instant::now();
            let result = plan_formation(&map, &f, start, goal, &FormationOptions::default());
            let us = t0.elapsed().as_secs_f64() * 1e6;
            result.map(|plan| (replay_counts(&grid, &f, &plan), us))
        }));
        match outcome {
            Ok(Ok(((c, v), us))) => {
                planned += 1;
                contacts += c;
                violations += v;
                times_us.push(us);
                if verbose && (c > 0 || v > 0) {
                    eprintln!(
                        "scenario {i} (seed {scenario_seed}): {c} contacts, {v} limit violations"
                    );
                }
            }
            Ok(Err(_)) => typed += 1,
            Err(_) => {
                panics += 1;
                if verbose {
                    eprintln!("scenario {i} (seed {scenario_seed}): panic");
                }
            }
        }
    }
    times_us.sort_by(f64::total_cmp);
    let median = times_us
        .get(times_us.len() / 2)
        .copied()
        .unwrap_or(f64::NAN);
    println!(
        "stress scenarios={n} planned={planned} typed_errors={typed} contacts={contacts} limit_violations={violations} panics={panics} median_us={median:.1}"
    );
    if contacts + violations + panics > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Every `.map` file under `dir`, sorted.
fn map_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            map_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "map") {
            out.push(p);
        }
    }
}

/// A route as the corridor example's options spell it.
fn route(start: Pose, goal: Pose) -> String {
    format!(
        "--start {:.3},{:.3},{:.4} --goal {:.3},{:.3},{:.4}",
        start.position.x,
        start.position.y,
        start.heading_rad,
        goal.position.x,
        goal.position.y,
        goal.heading_rad
    )
}

/// The `--maps` mode: routes drawn from real maps, the same last line.
fn map_routes(
    dir: &std::path::Path,
    routes: usize,
    ring: bool,
    extra_margin: Option<f64>,
    seed: u64,
    verbose: bool,
) -> ExitCode {
    use formation::scenarios::{open_space_routes, paper_limits, paper_scenario, PaperScenario};
    let mut files = Vec::new();
    map_files(dir, &mut files);
    if files.is_empty() {
        eprintln!("error: no .map files under {}", dir.display());
        return ExitCode::from(2);
    }
    let formations = [
        Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).expect("valid"),
        Formation::preset(Shape::Diamond, 4, 1.0, 0.25, paper_limits()).expect("valid"),
    ];
    let mut opts = paper_scenario(PaperScenario::A).options;
    if ring {
        // The paper's ring search for the reference instead of the default (fast) one.
        opts.reference.search.children = formation::search::Children::Ring;
    }
    if let Some(m) = extra_margin {
        opts.extra_search_margin_m = m;
    }
    let mut ring_retries = 0usize;
    let (mut n, mut planned, mut typed, mut contacts, mut violations, mut panics) =
        (0usize, 0usize, 0usize, 0usize, 0usize, 0usize);
    let mut times_us = Vec::new();
    for file in &files {
        let grid = match formation::io::load_map(file) {
            Ok(g) => g,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let map = ObstacleMap::new(&grid);
        let side = grid.width().max(grid.height()) as f64 * grid.resolution_m();
        for (start, goal) in open_space_routes(
            &map,
            routes,
            seed,
            side / 4.0,
            formation::scenarios::OPEN_SPACE_M,
        ) {
            for f in &formations {
                n += 1;
                let outcome = catch_unwind(AssertUnwindSafe(|| {
                    let t0 = Instant::now();
                    let result = plan_formation(&map, f, start, goal, &opts);
                    let us = t0.elapsed().as_secs_f64() * 1e6;
                    result.map(|plan| {
                        let retries = plan.reference_stats.ring_retries;
                        (replay_counts(&grid, f, &plan), us, retries)
                    })
                }));
                match outcome {
                    Ok(Ok(((c, v), us, retries))) => {
                        ring_retries += retries;
                        planned += 1;
                        contacts += c;
                        violations += v;
                        times_us.push(us);
                        if verbose {
                            eprintln!(
                                "ok {} {} {}: {c} contacts, {v} limit violations, {us:.0} us, {retries} ring retries",
                                file.display(),
                                f.shape_name(),
                                route(start, goal)
                            );
                        }
                    }
                    Ok(Err(e)) => {
                        typed += 1;
                        if verbose {
                            eprintln!(
                                "FAIL {} {} {}: {e}",
                                file.display(),
                                f.shape_name(),
                                route(start, goal)
                            );
                        }
                    }
                    Err(_) => {
                        panics += 1;
                        if verbose {
                            eprintln!(
                                "PANIC {} {} {}",
                                file.display(),
                                f.shape_name(),
                                route(start, goal)
                            );
                        }
                    }
                }
            }
        }
    }
    times_us.sort_by(f64::total_cmp);
    let median = times_us
        .get(times_us.len() / 2)
        .copied()
        .unwrap_or(f64::NAN);
    eprintln!("reference searched again with the ring policy in {ring_retries} of {planned} plans");
    println!(
        "stress scenarios={n} planned={planned} typed_errors={typed} contacts={contacts} limit_violations={violations} panics={panics} median_us={median:.1}"
    );
    if contacts + violations + panics > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
