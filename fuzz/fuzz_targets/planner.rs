//! The planner on arbitrary small grids, poses and options: a typed error, or a path whose every
//! segment and arc passes the independent exact oracle (parry2d-f64 and the test oracle).
#![no_main]
mod bytes;
#[path = "../../crates/formation-core/tests/common/mod.rs"]
mod common;

use bytes::Bytes;
use formation_core::prelude::*;
use formation_core::smooth::Piece;
use libfuzzer_sys::fuzz_target;
use nalgebra::Point2;

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let (w, h) = (1 + b.u8() as usize % 24, 1 + b.u8() as usize % 24);
    let res = b.unit(0.05, 1.0);
    let density = b.u8();
    let cells: Vec<bool> = (0..w * h).map(|_| b.u8() < density / 3).collect();
    let Ok(grid) = OccupancyGrid::new(
        w,
        h,
        res,
        Point2::new(b.unit(-3.0, 3.0), b.unit(-3.0, 3.0)),
        &cells,
    ) else {
        return;
    };
    let map = ObstacleMap::new(&grid);
    let o = grid.origin();
    let point = |b: &mut Bytes| {
        Point2::new(
            o.x + b.wild(-0.2, 1.2) * w as f64 * res,
            o.y + b.wild(-0.2, 1.2) * h as f64 * res,
        )
    };
    let (s, g) = (point(&mut b), point(&mut b));
    let opts = SearchOptions {
        k: b.u8() as u32 % 12,
        children: match b.u8() % 3 {
            0 => Children::Ring,
            1 => Children::Compass,
            _ => Children::Jps,
        },
        heuristic: if b.u8() % 2 == 0 {
            Heuristic::Euclidean
        } else {
            Heuristic::Case1 {
                turning_radius_m: b.wild(0.01, 3.0),
            }
        },
        heuristic_weight: b.wild(0.0, 3.0),
        clearance_m: b.wild(0.0, 1.5) * res,
        goal_visibility_stop: b.u8() % 4 != 0,
        reduce_k: b.u8() % 4 != 0,
        max_expansions: 1 + b.u8() as u64 * 100,
        start_heading_rad: None,
        block_pruning: b.u8() % 2 == 0,
        lattice_fallback: b.u8() % 2 == 0,
    };
    let mut ws = SearchWorkspace::new(w, h).expect("small");
    if search(&mut ws, &map, s, g, &opts).is_ok() {
        if !common::path_is_oracle_free(&grid, ws.path(), opts.clearance_m) {
            let bad: Vec<_> = ws
                .path()
                .windows(2)
                .filter(|s| !common::oracle_free(&grid, s[0], s[1], opts.clearance_m))
                .map(|s| {
                    (
                        s[0],
                        s[1],
                        common::oracle_distance(&grid, s[0], s[1], opts.clearance_m + res),
                    )
                })
                .collect();
            panic!("search path collides: grid {w}x{h} res {res} origin {o} cells {:?} s {s} g {g} opts {opts:?} path {:?} bad {bad:?}", grid.cells(), ws.path());
        }
        ws.reduce_path(&map, opts.clearance_m)
            .expect("valid clearance");
        assert!(
            common::path_is_oracle_free(&grid, ws.path(), opts.clearance_m),
            "reduced path collides"
        );
    }
    // The whole reference pipeline.
    let mut pws = PlanWorkspace::new(w, h).expect("small");
    let popts = PlanOptions {
        search: opts,
        smooth: SmoothOptions {
            turning_radius_m: b.wild(0.05, 3.0),
            min_turning_radius_m: b.wild(0.01, 0.5),
            radius_reduction: b.wild(0.1, 0.99),
            clearance_m: opts.clearance_m,
        },
        speed: SpeedLaw::default(),
    };
    let (hs, hg) = (b.wild(-4.0, 4.0), b.wild(-4.0, 4.0));
    if plan_reference(
        &mut pws,
        &map,
        Pose {
            position: s,
            heading_rad: hs,
        },
        Pose {
            position: g,
            heading_rad: hg,
        },
        &popts,
    )
    .is_ok()
    {
        let c = popts.smooth.clearance_m;
        for p in pws.trajectory().path().pieces() {
            let free = match p {
                Piece::Line(l) => common::oracle_free(&grid, l.start, l.end, c),
                Piece::Arc(a) => common::oracle_arc_free(
                    &grid,
                    a.center,
                    a.radius_m,
                    a.start_angle_rad,
                    a.sweep_rad,
                    c,
                ),
                // plan_reference uses the paper's smoothing: no clothoids.
                Piece::Clothoid(_) => unreachable!("plan_reference makes no clothoids"),
            };
            if !free {
                let model = p.is_free(&map, c);
                let d = match p {
                    Piece::Line(l) => common::oracle_distance(&grid, l.start, l.end, c + res),
                    Piece::Arc(_) | Piece::Clothoid(_) => f64::NAN,
                };
                panic!(
                    "smoothed piece collides: {p:?} clearance {c} oracle distance {d} model says free {model} grid {w}x{h} res {res} origin {o} cells {:?}",
                    grid.cells()
                );
            }
        }
    }
});
