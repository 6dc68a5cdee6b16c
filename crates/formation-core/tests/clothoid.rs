//! Clothoids and the continuous-curvature smoothing (DESIGN.md section 12): the Fresnel
//! evaluation against its power series and against brute-force integration, the covering-arc
//! collision test against an independent oracle (never reporting a colliding clothoid free), and
//! the CC smoothing's continuity of position, heading and curvature, its limits and its exactness.
mod common;
use common::{oracle_free, Rng};
use formation_core::grid::OccupancyGrid;
use formation_core::obstacles::ObstacleMap;
use formation_core::smooth::{
    cc_case1, cc_csc, cc_turn, fresnel_cs, smooth_waypoints_cc, Clothoid, Piece, Pose,
    SmoothOptions,
};
use nalgebra::Point2;
use std::f64::consts::{FRAC_PI_2, PI};

/// Midpoint-rule integration with a million steps: an independent reference (error ~1e-12).
fn brute_force(c: &Clothoid, s: f64) -> Point2<f64> {
    let n = 1_000_000;
    let h = s / n as f64;
    let (mut x, mut y) = (c.start.position.x, c.start.position.y);
    for k in 0..n {
        let u = (k as f64 + 0.5) * h;
        let th = c.start.heading_rad + c.curvature_start * u + 0.5 * c.sharpness * u * u;
        x += h * th.cos();
        y += h * th.sin();
    }
    Point2::new(x, y)
}

#[test]
fn fresnel_series_matches_tabulated_values_and_the_quadrature() {
    // Abramowitz and Stegun, table 7.7.
    for (x, c, s) in [
        (0.5, 0.492_344_225_871_446_3, 0.064_732_432_859_999_29),
        (1.0, 0.779_893_400_376_822_8, 0.438_259_147_390_354_8),
        (1.5, 0.445_261_176_039_821_4, 0.697_504_960_082_093_2),
        (2.0, 0.488_253_406_075_340_8, 0.343_415_678_363_698_3),
    ] {
        let (fc, fs) = fresnel_cs(x);
        assert!((fc - c).abs() < 1e-12 && (fs - s).abs() < 1e-12, "x = {x}");
        // The clothoid of sharpness pi from its inflection point is (C, S).
        let cl = Clothoid {
            start: Pose::new(0.0, 0.0, 0.0),
            curvature_start: 0.0,
            sharpness: PI,
            length_m: x,
        };
        let p = cl.pose_at(x);
        assert!((p.position.x - c).abs() < 1e-13 && (p.position.y - s).abs() < 1e-13);
    }
}

#[test]
fn clothoid_points_match_brute_force_integration() {
    let mut rng = Rng(3);
    for _ in 0..6 {
        let c = Clothoid {
            start: Pose::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(-PI, PI),
            ),
            curvature_start: rng.range(-2.0, 2.0),
            sharpness: rng.range(-3.0, 3.0),
            length_m: rng.range(0.1, 3.0),
        };
        let p = c.pose_at(c.length_m);
        let q = brute_force(&c, c.length_m);
        assert!((p.position - q).norm() < 1e-9, "{c:?}: {p:?} vs {q}");
        // A part starts where the whole is.
        let part = c.part(0.3 * c.length_m, c.length_m);
        assert!((part.pose_at(part.length_m).position - p.position).norm() < 1e-12);
    }
}

/// A map with one occupied cell at (5, 5) of 1 m cells.
fn one_cell_map() -> OccupancyGrid {
    let mut cells = vec![false; 100];
    cells[5 * 10 + 5] = true;
    OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap()
}

#[test]
fn covering_arc_test_never_accepts_a_colliding_clothoid() {
    let grid = one_cell_map();
    let map = ObstacleMap::new(&grid);
    let mut rng = Rng(11);
    let (mut free, mut blocked) = (0, 0);
    for _ in 0..400 {
        let c = Clothoid {
            start: Pose::new(rng.range(2.0, 8.0), rng.range(2.0, 8.0), rng.range(-PI, PI)),
            curvature_start: rng.range(-1.5, 1.5),
            sharpness: rng.range(-2.0, 2.0),
            length_m: rng.range(0.2, 2.5),
        };
        let clearance = rng.range(0.05, 0.6);
        let says_free = Piece::Clothoid(c).is_free(&map, clearance);
        // Independent oracle: fine chords, each tested with its own deviation bound subtracted,
        // can only prove a collision (a chord within clearance - bound of the cell).
        let n = 2000;
        let h = c.length_m / n as f64;
        let bound = (c.curvature_start.abs() + c.sharpness.abs() * c.length_m) * h * h / 8.0;
        let collides = (0..n).any(|k| {
            let a = c.pose_at(k as f64 * h).position;
            let b = c.pose_at((k + 1) as f64 * h).position;
            !oracle_free(&grid, a, b, (clearance - bound - 1e-9).max(0.0))
        });
        assert!(
            !(says_free && collides),
            "{c:?} clearance {clearance}: said free, collides"
        );
        if says_free {
            free += 1;
        } else {
            blocked += 1;
        }
    }
    assert!(free > 50 && blocked > 50, "free {free}, blocked {blocked}");
}

fn assert_continuous(pieces: &[Piece], kappa: f64, sigma: f64) {
    for w in pieces.windows(2) {
        let (a, b) = (w[0].end_pose(), w[1].start_pose());
        assert!((a.position - b.position).norm() < 1e-9, "{w:?}");
        let dh = (a.heading_rad - b.heading_rad + PI).rem_euclid(2.0 * PI) - PI;
        assert!(dh.abs() < 1e-9, "{w:?}");
        assert!(
            (w[0].end_curvatures().1 - w[1].end_curvatures().0).abs() < 1e-9,
            "{w:?}"
        );
    }
    for p in pieces {
        assert!(p.max_abs_curvature() <= kappa * (1.0 + 1e-9), "{p:?}");
        if let Piece::Clothoid(c) = p {
            assert!(c.sharpness.abs() <= sigma * (1.0 + 1e-12));
        }
    }
}

#[test]
fn cc_primitives_reach_their_targets_with_continuous_curvature() {
    let mut rng = Rng(5);
    let (kappa, sigma) = (1.0, 0.8);
    let mut found = 0;
    for _ in 0..200 {
        let start = Pose::new(0.0, 0.0, rng.range(-PI, PI));
        let target = Point2::new(rng.range(-8.0, 8.0), rng.range(-8.0, 8.0));
        for left in [true, false] {
            if let Some((t, line)) = cc_case1(start, target, left, kappa, sigma) {
                found += 1;
                let mut pieces: Vec<Piece> = t.pieces.iter().flatten().copied().collect();
                pieces.push(Piece::Line(line));
                assert_continuous(&pieces, kappa, sigma);
                let d = line.end - line.start;
                let h = d.y.atan2(d.x);
                let dh = (h - t.end.heading_rad + PI).rem_euclid(2.0 * PI) - PI;
                assert!(
                    d.norm() < 1e-9 || dh.abs() < 1e-7,
                    "exit line not along the heading"
                );
            }
        }
        let goal = Pose::new(target.x, target.y, rng.range(-PI, PI));
        for turns in [(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)] {
            if let Some(p) = cc_csc(start, goal, turns, kappa, sigma) {
                let mut pieces: Vec<Piece> = p.first.pieces.iter().flatten().copied().collect();
                pieces.push(Piece::Line(p.line));
                pieces.extend(p.second.pieces.iter().flatten().copied());
                assert_continuous(&pieces, kappa, sigma);
                let end = pieces.last().unwrap().end_pose();
                assert!(
                    (end.position - goal.position).norm() < 1e-7,
                    "{end:?} vs {goal:?}"
                );
                let dh = (end.heading_rad - goal.heading_rad + PI).rem_euclid(2.0 * PI) - PI;
                assert!(dh.abs() < 1e-9);
            }
        }
    }
    assert!(found > 300, "{found}");
    // A quarter turn: heading and curvature at the ends.
    let t = cc_turn(Pose::new(0.0, 0.0, 0.0), -FRAC_PI_2, 1.0, 1.0);
    assert!((t.end.heading_rad + FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn cc_smoothing_on_a_random_map_is_free_continuous_and_ends_at_the_goal() {
    let mut rng = Rng(21);
    let (w, h) = (40usize, 40usize);
    let cells: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            (10..30).contains(&x) && (10..30).contains(&y) && rng.unit() < 0.08
        })
        .collect();
    let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let mut ws = formation_core::search::SearchWorkspace::new(w, h).unwrap();
    let clearance = 0.3;
    let opts = formation_core::search::SearchOptions {
        clearance_m: clearance + 0.1,
        ..Default::default()
    };
    let mut smoothed = 0;
    for k in 0..20 {
        let a = Point2::new(1.0 + 0.1 * k as f64, 1.0);
        let b = Point2::new(18.5, 18.0 - 0.3 * k as f64);
        if formation_core::search::search(&mut ws, &map, a, b, &opts).is_err() {
            continue;
        }
        ws.reduce_path(&map, clearance + 0.1).unwrap();
        let s = SmoothOptions {
            clearance_m: clearance,
            turning_radius_m: 1.0,
            min_turning_radius_m: 0.2,
            ..SmoothOptions::default()
        };
        let mut pieces = Vec::new();
        let goal_heading = if k % 2 == 0 { Some(0.3) } else { None };
        if smooth_waypoints_cc(&map, ws.path(), 0.0, goal_heading, 1.0, &s, &mut pieces).is_err() {
            continue;
        }
        smoothed += 1;
        assert_continuous(&pieces, 1.0 / 0.2, 1.0 / 0.04);
        let end = pieces.last().unwrap().end_pose();
        assert!((end.position - b).norm() < 1e-7);
        // Independent oracle on lines and on fine chords of the curves.
        for p in &pieces {
            let n = (p.length_m() / 0.01).ceil().max(1.0) as usize;
            let bound = p.max_abs_curvature() * (p.length_m() / n as f64).powi(2) / 8.0;
            for j in 0..n {
                let u = p.pose_at(p.length_m() * j as f64 / n as f64).position;
                let v = p.pose_at(p.length_m() * (j + 1) as f64 / n as f64).position;
                assert!(oracle_free(&grid, u, v, clearance - bound - 1e-9), "{p:?}");
            }
        }
    }
    assert!(smoothed >= 15, "only {smoothed} of 20 smoothed");
}
