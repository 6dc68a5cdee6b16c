//! Smoothing properties over thousands of seeded random cases: primitives against `dubins_paths`,
//! Algorithm 2's continuity, way-points, goal pose, curvature bound and exact clearance (against
//! an oracle written here), and the speed law's limits and consistency.
mod common;
use common::*;
use formation_core::prelude::*;
use formation_core::smooth::{case1, csc, smooth_waypoints, Arc, CscWord, Turn};
use formation_core::trajectory::{ReferencePath, ReferenceTrajectory, SpeedLaw, SpeedLimits};
use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

fn random_pose(rng: &mut Rng, span: f64) -> Pose {
    Pose::new(
        rng.range(-span, span),
        rng.range(-span, span),
        rng.range(-PI, PI),
    )
}

#[test]
fn csc_lengths_match_dubins_paths() {
    use dubins_paths::f64::{DubinsPath, PosRot};
    use dubins_paths::PathType;
    let mut rng = Rng(11);
    let mut compared = 0;
    for _ in 0..20_000 {
        let (a, b) = (random_pose(&mut rng, 20.0), random_pose(&mut rng, 20.0));
        let r = rng.range(0.2, 6.0);
        let fast = formation_core::smooth::csc_lengths(a, b, r);
        for (i, (word, ty)) in [
            (CscWord::Lsl, PathType::LSL),
            (CscWord::Rsr, PathType::RSR),
            (CscWord::Lsr, PathType::LSR),
            (CscWord::Rsl, PathType::RSL),
        ]
        .into_iter()
        .enumerate()
        {
            let ours = csc(a, b, r, word);
            assert_eq!(ours.is_some(), fast[i].is_some());
            if let (Some(p), Some(l)) = (ours, fast[i]) {
                let d = (p.length_m() - l).abs();
                assert!(
                    d.min((d - TAU * r).abs()) < 1e-9,
                    "{word:?}: built {} fast {l}",
                    p.length_m()
                );
            }
            let theirs = DubinsPath::new(
                PosRot::from_floats(a.position.x, a.position.y, a.heading_rad),
                PosRot::from_floats(b.position.x, b.position.y, b.heading_rad),
                r,
                ty,
            );
            match (ours, theirs) {
                (Some(p), Ok(q)) => {
                    // A turn of (almost) exactly 2 pi is 0 for one of the two: compare modulo it.
                    let d = (p.length_m() - q.length()).abs();
                    let d = d.min((d - TAU * r).abs());
                    assert!(
                        d < 1e-9,
                        "{word:?} r {r}: ours {} theirs {}",
                        p.length_m(),
                        q.length()
                    );
                    compared += 1;
                    // The path is continuous and ends at the goal pose.
                    let pieces = [
                        Piece::Arc(p.first),
                        Piece::Line(p.line),
                        Piece::Arc(p.second),
                    ];
                    check_chain(&pieces, a, b);
                }
                (None, Err(_)) => {}
                (o, t) => panic!("{word:?}: ours {o:?}, theirs {t:?}"),
            }
        }
    }
    assert!(compared > 60_000, "{compared}");
}

/// Continuity in position and heading at every joint, from `start` to `goal`.
fn check_chain(pieces: &[Piece], start: Pose, goal: Pose) {
    let mut at = start;
    for (i, p) in pieces.iter().enumerate() {
        let s = p.start_pose();
        if p.length_m() > 0.0 {
            assert!(
                (s.position - at.position).norm() < 1e-9,
                "joint {i}: {s:?} vs {at:?}"
            );
            assert!(
                angle_diff(s.heading_rad, at.heading_rad) < 1e-9,
                "joint {i}: heading {s:?} vs {at:?}"
            );
        }
        at = if p.length_m() > 0.0 { p.end_pose() } else { at };
    }
    assert!(
        (at.position - goal.position).norm() < 1e-9,
        "end {at:?} vs goal {goal:?}"
    );
    assert!(
        angle_diff(at.heading_rad, goal.heading_rad) < 1e-9,
        "end {at:?} vs goal {goal:?}"
    );
}

#[test]
fn case1_reaches_its_target_tangentially() {
    let mut rng = Rng(12);
    let mut found = 0;
    for _ in 0..20_000 {
        let a = random_pose(&mut rng, 10.0);
        let g = Point2::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
        let r = rng.range(0.1, 5.0);
        for turn in [Turn::Left, Turn::Right] {
            let centre = a.position
                + turn.sigma() * r * Vector2::new(-a.heading_rad.sin(), a.heading_rad.cos());
            match case1(a, r, g, turn) {
                Some(p) => {
                    found += 1;
                    assert!(p.arc.sweep_rad == 0.0 || p.arc.sweep_rad.signum() == turn.sigma());
                    let pieces = [Piece::Arc(p.arc), Piece::Line(p.line)];
                    check_chain(
                        &pieces,
                        a,
                        Pose {
                            position: g,
                            heading_rad: p.exit_heading_rad,
                        },
                    );
                    // The line really goes along the exit heading (unless it has no length).
                    let d = p.line.end - p.line.start;
                    if d.norm() > 1e-6 {
                        assert!(angle_diff(d.y.atan2(d.x), p.exit_heading_rad) < 1e-7);
                    }
                    assert!(p.length_m() >= (g - a.position).norm() - 1e-9);
                }
                None => assert!(
                    (g - centre).norm() < r + 1e-9,
                    "no path although the target is outside"
                ),
            }
        }
    }
    assert!(found > 30_000);
}

/// Random maps: search, Algorithm 1, Algorithm 2. Every smoothed path is continuous, passes
/// through every kept way-point, ends at the goal pose, respects the curvature bound and passes
/// the independent exact oracle.
#[test]
fn algorithm2_paths_are_continuous_bounded_and_free() {
    let mut rng = Rng(21);
    let (mut smoothed, mut failed_typed) = (0, 0);
    for trial in 0..1000 {
        let (w, h) = (20 + rng.below(40), 20 + rng.below(40));
        let res = [0.1, 0.05, 0.2][trial % 3];
        let density = rng.range(0.0, 0.15);
        let grid = random_grid(&mut rng, w, h, density, res);
        let map = ObstacleMap::new(&grid);
        let mut ws = SearchWorkspace::new(w, h).unwrap();
        let clearance_m = rng.range(0.0, 1.5) * res;
        let span = Vector2::new(w as f64 * res, h as f64 * res);
        let p =
            |rng: &mut Rng| grid.origin() + Vector2::new(rng.unit() * span.x, rng.unit() * span.y);
        let (s, g) = (p(&mut rng), p(&mut rng));
        let opts = SearchOptions {
            clearance_m,
            ..SearchOptions::default()
        };
        if search(&mut ws, &map, s, g, &opts).is_err() || s == g {
            continue;
        }
        ws.reduce_path(&map, clearance_m).unwrap();
        let wps = ws.path().to_vec();
        let floor = rng.range(0.1, 1.0) * res;
        let sopts = SmoothOptions {
            turning_radius_m: floor * rng.range(1.0, 20.0),
            min_turning_radius_m: floor,
            clearance_m,
            ..SmoothOptions::default()
        };
        let d0 = wps[1] - wps[0];
        let start_heading = d0.y.atan2(d0.x) + rng.range(-1.0, 1.0);
        let goal_heading = rng.range(-PI, PI);
        let mut pieces = Vec::new();
        match smooth_waypoints(&map, &wps, start_heading, goal_heading, &sopts, &mut pieces) {
            Ok(_) => {
                smoothed += 1;
                check_chain(
                    &pieces,
                    Pose {
                        position: s,
                        heading_rad: start_heading,
                    },
                    Pose {
                        position: g,
                        heading_rad: goal_heading,
                    },
                );
                for wp in &wps[1..wps.len() - 1] {
                    assert!(
                        pieces
                            .iter()
                            .any(|p| (p.end_pose().position - wp).norm() < 1e-9),
                        "trial {trial}: way-point {wp} not on the path"
                    );
                }
                for p in &pieces {
                    assert!(
                        p.curvature().abs() <= 1.0 / floor * (1.0 + 1e-12),
                        "trial {trial}"
                    );
                    let free = match p {
                        Piece::Line(l) => oracle_free(&grid, l.start, l.end, clearance_m),
                        Piece::Arc(Arc {
                            center,
                            radius_m,
                            start_angle_rad,
                            sweep_rad,
                        }) => oracle_arc_free(
                            &grid,
                            *center,
                            *radius_m,
                            *start_angle_rad,
                            *sweep_rad,
                            clearance_m,
                        ),
                        Piece::Clothoid(_) => panic!("the paper's smoothing makes no clothoids"),
                    };
                    assert!(free, "trial {trial}: piece {p:?} collides");
                }
            }
            Err(PlanError::SmoothingFailed { .. }) => failed_typed += 1,
            Err(e) => panic!("trial {trial}: {e}"),
        }
    }
    // Random goal headings in clutter cannot always be reached above the floor: those fail typed.
    assert!(
        smoothed > 300 && smoothed > 2 * failed_typed,
        "smoothed {smoothed}, failed {failed_typed}"
    );
}

/// The exact arc test against the independent oracle, both verdicts.
#[test]
fn arc_test_agrees_with_oracle() {
    let mut rng = Rng(31);
    let (mut free, mut blocked) = (0, 0);
    for trial in 0..200 {
        let res = [1.0, 0.1][trial % 2];
        let density = rng.range(0.0, 0.2);
        let grid = random_grid(&mut rng, 25, 25, density, res);
        let map = ObstacleMap::new(&grid);
        for _ in 0..50 {
            let c = grid.origin() + Vector2::new(rng.range(3.0, 22.0), rng.range(3.0, 22.0)) * res;
            let r = rng.range(0.05, 8.0) * res;
            let (a0, sweep) = (rng.range(-PI, PI), rng.range(-TAU, TAU));
            let clearance = rng.range(0.0, 1.0) * res;
            let model = map.arc_is_free(c, r, a0, sweep, clearance);
            let oracle = oracle_arc_free(&grid, c, r, a0, sweep, clearance);
            if model {
                free += 1;
                assert!(oracle, "trial {trial}: model free, oracle blocked: c {c} r {r} a0 {a0} sweep {sweep} cl {clearance}");
            } else {
                blocked += 1;
                // Blocked by the model: the oracle agrees once the clearance gets the slack.
                assert!(
                    !oracle_arc_free(&grid, c, r, a0, sweep, clearance + 1e-6 * res),
                    "trial {trial}: model blocked, oracle free: c {c} r {r} a0 {a0} sweep {sweep} cl {clearance}"
                );
            }
        }
    }
    assert!(
        free > 1000 && blocked > 1000,
        "free {free} blocked {blocked}"
    );
}

/// The fastest speed law respects every limit, and pose(t) integrates consistently with v(t) and
/// omega(t) (central finite differences).
#[test]
fn speed_law_limits_and_consistency() {
    let mut rng = Rng(41);
    for trial in 0..300 {
        // A random chain of arcs and lines.
        let mut pieces = Vec::new();
        let mut pose = random_pose(&mut rng, 5.0);
        for _ in 0..1 + rng.below(6) {
            let p = if rng.unit() < 0.5 {
                let len = rng.range(0.01, 5.0);
                Piece::Line(formation_core::smooth::Line {
                    start: pose.position,
                    end: pose.position + len * pose.direction(),
                })
            } else {
                let r = rng.range(0.1, 4.0);
                let sigma = if rng.unit() < 0.5 { 1.0 } else { -1.0 };
                let centre = pose.position
                    + sigma * r * Vector2::new(-pose.heading_rad.sin(), pose.heading_rad.cos());
                Piece::Arc(Arc {
                    center: centre,
                    radius_m: r,
                    start_angle_rad: pose.heading_rad - sigma * PI / 2.0,
                    sweep_rad: sigma * rng.range(0.01, 3.0),
                })
            };
            pose = p.end_pose();
            pieces.push(p);
        }
        let lim = SpeedLimits {
            v_max_mps: rng.range(0.1, 3.0),
            omega_max_radps: rng.range(0.1, 3.0),
            a_max_mps2: rng.range(0.1, 3.0),
        };
        let traj =
            ReferenceTrajectory::new(ReferencePath::from_pieces(&pieces), SpeedLaw::Fastest(lim))
                .unwrap();
        let total = traj.duration_s();
        assert!(total > 0.0);
        assert!(
            (traj.s_at(total) - traj.path().length_m()).abs() < 1e-9,
            "trial {trial}"
        );
        assert!(
            traj.speed_at(0.0) < 1e-12 && traj.speed_at(total) < 1e-6,
            "trial {trial}: rest to rest"
        );
        let n = 400;
        for i in 0..=n {
            let t = total * i as f64 / n as f64;
            let v = traj.speed_at(t);
            assert!(v <= lim.v_max_mps * (1.0 + 1e-12), "trial {trial}: v {v}");
            assert!(
                traj.omega_at(t).abs() <= lim.omega_max_radps * (1.0 + 1e-9),
                "trial {trial}"
            );
            assert!(traj.acceleration_at(t).abs() <= lim.a_max_mps2 * (1.0 + 1e-12));
            // Finite differences, away from the piece joints where curvature jumps.
            let dt = 1e-6;
            if t > dt && t < total - dt {
                let (a, b) = (traj.pose_at(t - dt), traj.pose_at(t + dt));
                let (sa, sb) = (traj.s_at(t - dt), traj.s_at(t + dt));
                let same_piece = traj.path().curvature_at(sa) == traj.path().curvature_at(sb);
                let speed_fd = (b.position - a.position).norm() / (2.0 * dt);
                assert!(
                    (speed_fd - v).abs() < 1e-4 * (1.0 + v),
                    "trial {trial} t {t}: fd {speed_fd} v {v}"
                );
                if same_piece {
                    let omega_fd = (b.heading_rad - a.heading_rad) / (2.0 * dt);
                    let omega = traj.omega_at(t);
                    assert!(
                        (omega_fd - omega).abs() < 1e-4 * (1.0 + omega.abs()),
                        "trial {trial}: {omega_fd} vs {omega}"
                    );
                }
            }
        }
    }
}

#[test]
fn constant_speed_law_is_constant() {
    let pieces = [Piece::Line(formation_core::smooth::Line {
        start: Point2::new(0.0, 0.0),
        end: Point2::new(4.0, 0.0),
    })];
    let t = ReferenceTrajectory::new(
        ReferencePath::from_pieces(&pieces),
        SpeedLaw::Constant { v_mps: 2.0 },
    )
    .unwrap();
    assert_eq!(t.duration_s(), 2.0);
    assert_eq!(t.speed_at(1.3), 2.0);
    assert_eq!(t.pose_at(1.0).position, Point2::new(2.0, 0.0));
}

#[test]
fn smoothing_errors_are_typed() {
    let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &[false; 100]).unwrap();
    let map = ObstacleMap::new(&grid);
    let wps = [Point2::new(1.0, 1.0), Point2::new(5.0, 5.0)];
    let mut out = Vec::new();
    let bad =
        |o: SmoothOptions| smooth_waypoints(&map, &wps, 0.0, 0.0, &o, &mut Vec::new()).unwrap_err();
    for (o, name) in [
        (
            SmoothOptions {
                turning_radius_m: 0.0,
                ..Default::default()
            },
            "min_turning_radius_m",
        ),
        (
            SmoothOptions {
                turning_radius_m: f64::NAN,
                ..Default::default()
            },
            "turning_radius_m",
        ),
        (
            SmoothOptions {
                min_turning_radius_m: 0.0,
                ..Default::default()
            },
            "min_turning_radius_m",
        ),
        (
            SmoothOptions {
                min_turning_radius_m: -1.0,
                ..Default::default()
            },
            "min_turning_radius_m",
        ),
        (
            SmoothOptions {
                radius_reduction: 1.0,
                ..Default::default()
            },
            "radius_reduction",
        ),
        (
            SmoothOptions {
                clearance_m: -0.1,
                ..Default::default()
            },
            "clearance_m",
        ),
    ] {
        let e = bad(o);
        let ok = matches!(&e, PlanError::InvalidParameter { name: n, .. } if *n == name)
            || (name == "min_turning_radius_m"
                && matches!(
                    &e,
                    PlanError::InvalidParameter {
                        name: "turning_radius_m",
                        ..
                    }
                ));
        assert!(ok, "{name}: {e}");
    }
    let e = smooth_waypoints(
        &map,
        &wps[..1],
        0.0,
        0.0,
        &SmoothOptions::default(),
        &mut out,
    )
    .unwrap_err();
    assert_eq!(e, PlanError::TooFewWaypoints { len: 1 });
    let dup = [wps[0], wps[0], wps[1]];
    let e =
        smooth_waypoints(&map, &dup, 0.0, 0.0, &SmoothOptions::default(), &mut out).unwrap_err();
    assert!(
        matches!(e, PlanError::CoincidentWaypoints { index: 0, .. }),
        "{e}"
    );
    let e = smooth_waypoints(
        &map,
        &wps,
        f64::NAN,
        0.0,
        &SmoothOptions::default(),
        &mut out,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::InvalidParameter {
                name: "start_heading_rad",
                ..
            }
        ),
        "{e}"
    );
    // A goal heading no CSC word reaches inside a 1-cell-wide dead end: the floor is reached.
    let mut cells = vec![true; 100];
    for ix in 1..9 {
        cells[5 * 10 + ix] = false;
    }
    let corridor = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
    let cmap = ObstacleMap::new(&corridor);
    let straight = [Point2::new(1.5, 5.5), Point2::new(8.5, 5.5)];
    let o = SmoothOptions {
        turning_radius_m: 2.0,
        min_turning_radius_m: 0.5,
        clearance_m: 0.2,
        ..Default::default()
    };
    let e = smooth_waypoints(&cmap, &straight, 0.0, PI, &o, &mut out).unwrap_err();
    assert_eq!(
        e,
        PlanError::SmoothingFailed {
            pair: 0,
            radius_m: 0.5,
            what: "CSC Dubins path to the goal pose"
        }
    );
    // The same corridor with a reachable goal heading works.
    smooth_waypoints(&cmap, &straight, 0.0, 0.0, &o, &mut out).unwrap();
    assert_eq!(out.len(), 1);
    // Speed law errors.
    let path = ReferencePath::from_pieces(&[Piece::Line(formation_core::smooth::Line {
        start: wps[0],
        end: wps[1],
    })]);
    for law in [
        SpeedLaw::Constant { v_mps: 0.0 },
        SpeedLaw::Constant {
            v_mps: f64::INFINITY,
        },
        SpeedLaw::Fastest(SpeedLimits {
            v_max_mps: -1.0,
            ..Default::default()
        }),
        SpeedLaw::Fastest(SpeedLimits {
            omega_max_radps: f64::NAN,
            ..Default::default()
        }),
        SpeedLaw::Fastest(SpeedLimits {
            a_max_mps2: 0.0,
            ..Default::default()
        }),
    ] {
        let e = ReferenceTrajectory::new(path.clone(), law).unwrap_err();
        assert!(
            matches!(e, PlanError::InvalidParameter { .. }),
            "{law:?}: {e}"
        );
    }
}
