//! An exact any-angle oracle for small maps: the visibility graph over the corners of occupied
//! cells, with Dijkstra, for a point robot. Its length is the infimum over collision-free paths
//! (they may come arbitrarily close to corners but not cross an occupied square's interior, nor
//! squeeze through the single point where two occupied squares meet diagonally). The loose planner
//! after Algorithm 1 must be within a stated factor of it, and never below it.
mod common;
use common::any_angle::visibility_length;
use common::Rng;
use formation_core::prelude::*;
use nalgebra::Point2;

/// The stated factors, measured on these seeded maps (8-19 cells a side, 5-25 % obstacles):
/// - exact 8-connected A* + Algorithm 1: median within 1.05 of the any-angle optimum, within 1.3
///   on problems whose optimum is at least 8 cells, within 1.7 on all (short problems pay most
///   for keeping to cell centres: the optimum grazes corners);
/// - the default jump point search + Algorithm 1: it returns an octile-optimal path, so its bounds
///   are those of any octile-optimal path after string pulling: within 1.3 on problems of at least
///   8 cells, 1.7 on all, and the median within the 1.02 the issue asks of the default;
/// - the paper's loose planner (ring k = 4) + Algorithm 1: median within 1.10, within 2.5 on the
///   problems of at least 8 cells, within 5.0 on all: in clutter a ring step of 4 overshoots
///   narrow turns and Algorithm 1 cannot remove a detour the search committed to.
const EXACT: Bounds = Bounds {
    median: 1.05,
    long_max: 1.3,
    max: 1.7,
};
const DEFAULT: Bounds = Bounds {
    median: 1.02,
    long_max: 1.3,
    max: 1.7,
};
const RING: Bounds = Bounds {
    median: 1.10,
    long_max: 2.5,
    max: 5.0,
};

struct Bounds {
    median: f64,
    long_max: f64,
    max: f64,
}

fn check(name: &str, v: &[(f64, f64)], b: &Bounds) {
    let mut r: Vec<f64> = v.iter().map(|x| x.0).collect();
    r.sort_by(f64::total_cmp);
    let (median, max) = (r[r.len() / 2], *r.last().unwrap());
    let long_max = v
        .iter()
        .filter(|x| x.1 >= 8.0)
        .map(|x| x.0)
        .fold(0.0, f64::max);
    eprintln!("{name}: median {median:.4}, max {max:.4}, max with optimum >= 8 cells {long_max:.4} ({} problems)", r.len());
    assert!(
        median <= b.median && max <= b.max && long_max <= b.long_max,
        "{name}: {median} {max} {long_max}"
    );
}

#[test]
fn loose_planner_is_within_the_stated_factor_of_the_any_angle_optimum() {
    let mut rng = Rng(4242);
    let (mut ratios, mut exact_ratios, mut ring_ratios) = (Vec::new(), Vec::new(), Vec::new());
    for trial in 0..150 {
        let (w, h) = (8 + rng.below(12), 8 + rng.below(12));
        let density = rng.range(0.05, 0.25);
        let cells: Vec<bool> = (0..w * h).map(|_| rng.unit() < density).collect();
        let grid = OccupancyGrid::new(w, h, 1.0, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        let p = |rng: &mut Rng| Point2::new(rng.below(w) as f64 + 0.5, rng.below(h) as f64 + 0.5);
        let (s, g) = (p(&mut rng), p(&mut rng));
        if s == g
            || grid.is_occupied(s.x as i64, s.y as i64)
            || grid.is_occupied(g.x as i64, g.y as i64)
        {
            continue;
        }
        let Some(optimum) = visibility_length(&grid, s, g) else {
            assert!(
                search(&mut ws, &map, s, g, &SearchOptions::default()).is_err(),
                "trial {trial}: oracle found no path"
            );
            continue;
        };
        for (opts, out) in [
            (SearchOptions::default(), &mut ratios),
            (SearchOptions::exact_8_connected(), &mut exact_ratios),
            (
                SearchOptions {
                    children: Children::Ring,
                    ..SearchOptions::default()
                },
                &mut ring_ratios,
            ),
        ] {
            search(&mut ws, &map, s, g, &opts).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
            ws.reduce_path(&map, 0.0).unwrap();
            let len = polyline_length(ws.path());
            assert!(
                len >= optimum - 1e-9,
                "trial {trial}: {len} below the optimum {optimum}"
            );
            out.push((len / optimum, optimum));
        }
    }
    assert!(ratios.len() > 80, "{}", ratios.len());
    check("default jump point search", &ratios, &DEFAULT);
    check("paper's loose A* (ring k = 4)", &ring_ratios, &RING);
    check("exact 8-connected A*", &exact_ratios, &EXACT);
}
