//! Measures the loose A* + Algorithm 1 on a Moving AI scenario file.
//!
//! ```text
//! cargo run --release --example movingai -- <path/to/x.map.scen> [--planner NAME] [--k K]
//!     [--clearance-m X] [--smooth-radius-m R] [--dump <file.jsonl>]
//! ```
//!
//! `--planner` chooses the child policy: `auto` (the default, `Children::Auto`: the subgoal graph
//! where it is sparse, else the jump search), `jps` (jump point search on the clearance mask),
//! `subgoal` (A* with landmark bounds on the subgoal graph of the mask), `ring` and `compass`
//! (the paper's loose A* with step `--k`), `exact` (8-connected A*,
//! `SearchOptions::exact_8_connected`). `--help` lists every option.
//!
//! Loads the map the scenario names (next to the scen file, or in `../maps/<set>/` as the
//! benchmark is laid out), solves every problem with a point robot and default options, and prints,
//! as its last line:
//!
//! `movingai scen=<file> problems=<N> solved=<N> median_us=<X> p95_us=<X> len_ratio_median=<X> len_ratio_max=<X>`
//! `... prepare_ms=<X> bytes_per_cell=<X>`
//!
//! (one line; `prepare_ms` is the time to prepare the policy's per-map state, summed over the
//! maps, and `bytes_per_cell` the heap bytes the search workspace holds after the last query,
//! its index included, over the cells, largest map).
//! where `len_ratio` is the path length over the scenario's optimal 8-connected length. A problem
//! the planner cannot solve counts as unsolved; it does not stop the run. The times are those of
//! the search and Algorithm 1.
//!
//! With `--smooth-radius-m R` every solved problem is also smoothed by Algorithm 2 (turning radius
//! R, floor R / 10, start heading toward the first way-point, goal heading along the last segment,
//! the same clearance), and the last line gains
//! ` smoothed=<N> smooth_failed=<N> max_abs_curvature=<X> smooth_len_ratio_median=<X>`.
//! With `--dump <file.jsonl>` it writes one JSON object per problem, in map cell units (x right,
//! y up): `{"problem": i, "waypoints": [[x, y], ...], "pieces": [{"kind": "line", "start": [x, y],
//! "end": [x, y]} | {"kind": "arc", "center": [x, y], "radius": r, "start_angle": a, "sweep": b}]}`
//! (empty lists for a problem that was not solved or not smoothed).

use formation::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation::nalgebra::Point2;
use formation::prelude::*;
use formation::smooth::smooth_waypoints;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    scen: PathBuf,
    k: u32,
    clearance_m: f64,
    euclidean: bool,
    weight: f64,
    goal_stop: bool,
    compass: Option<Children>,
    smooth_radius_m: Option<f64>,
    dump: Option<PathBuf>,
    block_pruning: bool,
    planner: String,
}

const USAGE: &str =
    "usage: movingai <path/to/x.map.scen> [--planner auto|jps|subgoal|ring|compass|exact] [--k K]
    [--clearance-m X] [--euclidean] [--weight W] [--no-goal-stop] [--compass] [--block-pruning]
    [--smooth-radius-m R] [--dump <file.jsonl>] [--help]";

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut scen = None;
    let mut planner = String::from("auto");
    let (mut smooth_radius_m, mut dump) = (None, None);
    let mut block_pruning = SearchOptions::default().block_pruning;
    let defaults = SearchOptions::default();
    let (mut k, mut clearance_m) = (defaults.k, defaults.clearance_m);
    let (mut euclidean, mut weight, mut goal_stop, mut compass) =
        (false, defaults.heuristic_weight, true, None);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--planner" => planner = value("--planner")?,
            "--k" => k = value("--k")?.parse().map_err(|e| format!("--k: {e}"))?,
            "--clearance-m" => {
                clearance_m = value("--clearance-m")?
                    .parse()
                    .map_err(|e| format!("--clearance-m: {e}"))?
            }
            "--euclidean" => euclidean = true,
            "--block-pruning" => block_pruning = true,
            "--smooth-radius-m" => {
                smooth_radius_m = Some(
                    value("--smooth-radius-m")?
                        .parse()
                        .map_err(|e| format!("--smooth-radius-m: {e}"))?,
                )
            }
            "--dump" => dump = Some(PathBuf::from(value("--dump")?)),
            "--compass" => compass = Some(Children::Compass),
            "--no-goal-stop" => goal_stop = false,
            "--weight" => {
                weight = value("--weight")?
                    .parse()
                    .map_err(|e| format!("--weight: {e}"))?
            }
            "-h" | "--help" => return Err(String::new()),
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => scen = Some(PathBuf::from(s)),
        }
    }
    let scen = scen.ok_or("missing the scenario file")?;
    Ok(Args {
        scen,
        k,
        clearance_m,
        euclidean,
        weight,
        goal_stop,
        compass,
        smooth_radius_m,
        dump,
        block_pruning,
        planner,
    })
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if e.is_empty() {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e}");
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let problems = load_scenario(&args.scen).map_err(|e| e.to_string())?;
    let children = match args.planner.as_str() {
        "auto" => args.compass.unwrap_or(Children::Auto),
        "jps" => args.compass.unwrap_or(Children::Jps),
        "ring" => Children::Ring,
        "compass" => Children::Compass,
        "subgoal" => Children::Subgoal,
        "exact" => Children::Ring,
        other => {
            return Err(format!(
                "unknown planner {other:?} (expected auto, jps, subgoal, ring, compass or exact)"
            ))
        }
    };
    let base = if args.planner == "exact" {
        SearchOptions::exact_8_connected()
    } else {
        SearchOptions::default()
    };
    let opts = SearchOptions {
        k: if args.planner == "exact" { 1 } else { args.k },
        clearance_m: args.clearance_m,
        heuristic_weight: args.weight,
        goal_visibility_stop: args.goal_stop && base.goal_visibility_stop,
        block_pruning: args.block_pruning,
        children,
        heuristic: if args.euclidean {
            Heuristic::Euclidean
        } else {
            base.heuristic
        },
        ..base
    };
    opts.validate().map_err(|e| e.to_string())?;
    let smooth_opts = args.smooth_radius_m.map(|r| SmoothOptions {
        turning_radius_m: r,
        min_turning_radius_m: r / 10.0,
        clearance_m: args.clearance_m,
        ..SmoothOptions::default()
    });
    if let Some(o) = &smooth_opts {
        o.validate().map_err(|e| e.to_string())?;
    }
    let mut dump = match &args.dump {
        Some(path) => {
            Some(BufWriter::new(File::create(path).map_err(|e| {
                format!("cannot write {}: {e}", path.display())
            })?))
        }
        None => None,
    };

    let mut loaded: Option<(String, ObstacleMap, SearchWorkspace)> = None;
    let (mut times_us, mut ratios, mut smooth_ratios) = (Vec::new(), Vec::new(), Vec::new());
    let (mut solved, mut smoothed, mut smooth_failed) = (0usize, 0usize, 0usize);
    let mut max_abs_curvature = 0.0_f64;
    let (mut expansions, mut segment_tests) = (0u64, 0u64);
    let mut pieces: Vec<Piece> = Vec::new();
    let (mut prepare_ms, mut bytes_per_cell) = (0.0_f64, 0.0_f64);
    let mut note_bytes = |ws: &SearchWorkspace| {
        bytes_per_cell = bytes_per_cell.max(ws.bytes() as f64 / (ws.width() * ws.height()) as f64);
    };
    for (index, p) in problems.iter().enumerate() {
        if loaded.as_ref().is_none_or(|(name, _, _)| *name != p.map) {
            let path = find_scenario_map(&args.scen, &p.map).ok_or_else(|| {
                format!("map `{}` named by {} not found", p.map, args.scen.display())
            })?;
            let grid = load_map(&path).map_err(|e| e.to_string())?;
            if (grid.width(), grid.height()) != (p.width, p.height) {
                return Err(format!(
                    "{} is {} x {} but the scenario says {} x {}",
                    path.display(),
                    grid.width(),
                    grid.height(),
                    p.width,
                    p.height
                ));
            }
            if let Some((_, _, ws)) = &loaded {
                note_bytes(ws);
            }
            let mut ws =
                SearchWorkspace::new(grid.width(), grid.height()).map_err(|e| e.to_string())?;
            let map = ObstacleMap::new(&grid);
            let t_prep = Instant::now();
            ws.prepare(&map, &opts).map_err(|e| e.to_string())?;
            prepare_ms += t_prep.elapsed().as_secs_f64() * 1e3;
            loaded = Some((p.map.clone(), map, ws));
        }
        let (_, map, ws) = loaded.as_mut().expect("loaded above");
        let t0 = Instant::now();
        let result = search(ws, map, p.start_point(), p.goal_point(), &opts).and_then(|stats| {
            expansions += stats.expansions;
            segment_tests += stats.segment_tests;
            ws.reduce_path(map, opts.clearance_m)
        });
        let dt_us = t0.elapsed().as_secs_f64() * 1e6;
        pieces.clear();
        let waypoints: &[Point2<f64>] = if result.is_ok() { ws.path() } else { &[] };
        if result.is_ok() {
            solved += 1;
            times_us.push(dt_us);
            if p.optimal_length > 0.0 {
                ratios.push(polyline_length(waypoints) / p.optimal_length);
            }
            if let (Some(sopts), true) = (&smooth_opts, waypoints.len() >= 2) {
                let heading = |a: Point2<f64>, b: Point2<f64>| (b.y - a.y).atan2(b.x - a.x);
                let n = waypoints.len();
                let start_heading = heading(waypoints[0], waypoints[1]);
                let goal_heading = heading(waypoints[n - 2], waypoints[n - 1]);
                match smooth_waypoints(
                    map,
                    waypoints,
                    start_heading,
                    goal_heading,
                    sopts,
                    &mut pieces,
                ) {
                    Ok(_) => {
                        smoothed += 1;
                        for piece in &pieces {
                            max_abs_curvature = max_abs_curvature.max(piece.curvature().abs());
                        }
                        if p.optimal_length > 0.0 {
                            let len: f64 = pieces.iter().map(Piece::length_m).sum();
                            smooth_ratios.push(len / p.optimal_length);
                        }
                    }
                    Err(_) => {
                        smooth_failed += 1;
                        pieces.clear();
                    }
                }
            } else if smooth_opts.is_some() {
                // A start equal to its goal has nothing to smooth.
                smooth_failed += 1;
            }
        }
        if let Some(out) = dump.as_mut() {
            write_dump_line(out, index, waypoints, &pieces)
                .map_err(|e| format!("cannot write the dump: {e}"))?;
        }
    }
    if let Some(mut out) = dump {
        out.flush()
            .map_err(|e| format!("cannot write the dump: {e}"))?;
    }
    if let Some((_, _, ws)) = &loaded {
        note_bytes(ws);
    }
    times_us.sort_by(f64::total_cmp);
    ratios.sort_by(f64::total_cmp);
    smooth_ratios.sort_by(f64::total_cmp);
    let name = args
        .scen
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    println!(
        "effort expansions_per_solved={:.1} segment_tests_per_solved={:.1}",
        expansions as f64 / solved.max(1) as f64,
        segment_tests as f64 / solved.max(1) as f64
    );
    let mut line = format!(
        "movingai scen={name} problems={} solved={solved} median_us={:.1} p95_us={:.1} len_ratio_median={:.4} len_ratio_max={:.4}",
        problems.len(),
        percentile(&times_us, 0.5),
        percentile(&times_us, 0.95),
        percentile(&ratios, 0.5),
        ratios.last().copied().unwrap_or(f64::NAN),
    );
    if smooth_opts.is_some() {
        line += &format!(
            " smoothed={smoothed} smooth_failed={smooth_failed} max_abs_curvature={max_abs_curvature:.6} smooth_len_ratio_median={:.4}",
            percentile(&smooth_ratios, 0.5)
        );
    }
    line += &format!(" prepare_ms={prepare_ms:.1} bytes_per_cell={bytes_per_cell:.2}");
    println!("{line}");
    Ok(())
}

/// One JSON object per problem (numbers in Rust's shortest round-trip form, valid JSON).
fn write_dump_line(
    out: &mut impl Write,
    index: usize,
    waypoints: &[Point2<f64>],
    pieces: &[Piece],
) -> std::io::Result<()> {
    write!(out, "{{\"problem\": {index}, \"waypoints\": [")?;
    for (i, w) in waypoints.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        write!(out, "{sep}[{:?}, {:?}]", w.x, w.y)?;
    }
    write!(out, "], \"pieces\": [")?;
    for (i, piece) in pieces.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        match piece {
            Piece::Line(l) => write!(
                out,
                "{sep}{{\"kind\": \"line\", \"start\": [{:?}, {:?}], \"end\": [{:?}, {:?}]}}",
                l.start.x, l.start.y, l.end.x, l.end.y
            )?,
            Piece::Arc(a) => write!(
                out,
                "{sep}{{\"kind\": \"arc\", \"center\": [{:?}, {:?}], \"radius\": {:?}, \"start_angle\": {:?}, \"sweep\": {:?}}}",
                a.center.x, a.center.y, a.radius_m, a.start_angle_rad, a.sweep_rad
            )?,
            // Algorithm 2 (the paper's smoothing, used here) makes no clothoids.
            Piece::Clothoid(c) => write!(
                out,
                "{sep}{{\"kind\": \"clothoid\", \"start\": [{:?}, {:?}, {:?}], \"curvature\": {:?}, \"sharpness\": {:?}, \"length\": {:?}}}",
                c.start.position.x, c.start.position.y, c.start.heading_rad, c.curvature_start, c.sharpness, c.length_m
            )?,
        }
    }
    writeln!(out, "]}}")
}
