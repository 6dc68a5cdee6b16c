//! Measures the loose A* + Algorithm 1 on a Moving AI scenario file.
//!
//! ```text
//! cargo run --release --example movingai -- <path/to/x.map.scen> [--k K] [--clearance-m X]
//! ```
//!
//! Loads the map the scenario names (next to the scen file, or in `../maps/<set>/` as the
//! benchmark is laid out), solves every problem with a point robot and default options, and prints,
//! as its last line:
//!
//! `movingai scen=<file> problems=<N> solved=<N> median_us=<X> p95_us=<X> len_ratio_median=<X> len_ratio_max=<X>`
//!
//! where `len_ratio` is the path length over the scenario's optimal 8-connected length. A problem
//! the planner cannot solve counts as unsolved; it does not stop the run.

use formation::io::movingai::{find_scenario_map, load_map, load_scenario};
use formation::prelude::*;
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
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut scen = None;
    let defaults = SearchOptions::default();
    let (mut k, mut clearance_m) = (defaults.k, defaults.clearance_m);
    let (mut euclidean, mut weight, mut goal_stop, mut compass) =
        (false, defaults.heuristic_weight, true, None);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--k" => k = value("--k")?.parse().map_err(|e| format!("--k: {e}"))?,
            "--clearance-m" => {
                clearance_m = value("--clearance-m")?
                    .parse()
                    .map_err(|e| format!("--clearance-m: {e}"))?
            }
            "--euclidean" => euclidean = true,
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
            if !e.is_empty() {
                eprintln!("error: {e}");
            }
            eprintln!("usage: movingai <path/to/x.map.scen> [--k K] [--clearance-m X]");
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
    let opts = SearchOptions {
        k: args.k,
        clearance_m: args.clearance_m,
        heuristic_weight: args.weight,
        goal_visibility_stop: args.goal_stop,
        children: args.compass.unwrap_or(Children::Ring),
        heuristic: if args.euclidean {
            Heuristic::Euclidean
        } else {
            SearchOptions::default().heuristic
        },
        ..SearchOptions::default()
    };
    opts.validate().map_err(|e| e.to_string())?;

    let mut loaded: Option<(String, ObstacleMap, SearchWorkspace)> = None;
    let (mut times_us, mut ratios) = (Vec::new(), Vec::new());
    let mut solved = 0usize;
    let (mut expansions, mut segment_tests) = (0u64, 0u64);
    for p in &problems {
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
            let ws =
                SearchWorkspace::new(grid.width(), grid.height()).map_err(|e| e.to_string())?;
            loaded = Some((p.map.clone(), ObstacleMap::new(&grid), ws));
        }
        let (_, map, ws) = loaded.as_mut().expect("loaded above");
        let t0 = Instant::now();
        let result = search(ws, map, p.start_point(), p.goal_point(), &opts).and_then(|stats| {
            expansions += stats.expansions;
            segment_tests += stats.segment_tests;
            ws.reduce_path(map, opts.clearance_m)
        });
        let dt_us = t0.elapsed().as_secs_f64() * 1e6;
        if result.is_ok() {
            solved += 1;
            times_us.push(dt_us);
            if p.optimal_length > 0.0 {
                ratios.push(polyline_length(ws.path()) / p.optimal_length);
            }
        }
    }
    times_us.sort_by(f64::total_cmp);
    ratios.sort_by(f64::total_cmp);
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
    println!(
        "movingai scen={name} problems={} solved={solved} median_us={:.1} p95_us={:.1} len_ratio_median={:.4} len_ratio_max={:.4}",
        problems.len(),
        percentile(&times_us, 0.5),
        percentile(&times_us, 0.95),
        percentile(&ratios, 0.5),
        ratios.last().copied().unwrap_or(f64::NAN),
    );
    Ok(())
}
