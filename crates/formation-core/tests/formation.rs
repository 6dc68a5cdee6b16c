//! Formations: Barfoot-Clark closed forms against finite differences, rigidity, the paper's two
//! scenarios through the independent rapier replay, the replay's ability to fail, random
//! formations on random maps, and the typed errors.
mod common;
use common::Rng;
use formation_core::formation::*;
use formation_core::obstacles::ObstacleMap;
use formation_core::prelude::*;
use formation_core::replay::{replay, replay_plan, ContactWith, ReplayReport, ReplayRobot};
use formation_core::scenarios::{paper_limits, paper_scenario, PaperScenario};
use formation_core::smooth::{Arc, Line};
use nalgebra::{Point2, Vector2};
use std::f64::consts::PI;

/// A line, a left arc, a line, a right arc, a line.
fn wiggle_path() -> ReferencePath {
    let mut pieces = Vec::new();
    let mut pose = Pose::new(0.0, 0.0, 0.0);
    let mut push = |p: Piece, pose: &mut Pose| {
        *pose = p.end_pose();
        pieces.push(p);
    };
    for (kind, value) in [(0, 3.0), (1, 2.0), (0, 2.0), (-1, 3.0), (0, 3.0)] {
        let p = if kind == 0 {
            Piece::Line(Line {
                start: pose.position,
                end: pose.position + value * pose.direction(),
            })
        } else {
            let sigma = kind as f64;
            let n = Vector2::new(-pose.heading_rad.sin(), pose.heading_rad.cos());
            Piece::Arc(Arc {
                center: pose.position + sigma * value * n,
                radius_m: value,
                start_angle_rad: pose.heading_rad - sigma * PI / 2.0,
                sweep_rad: sigma * 1.0,
            })
        };
        push(p, &mut pose);
    }
    ReferencePath::from_pieces(&pieces)
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// v, omega and the path curvature from the closed forms agree with central finite differences
/// of the robot's own positions and headings, for constant and changing offsets, cubic and
/// quintic, constant and fastest speed laws.
#[test]
fn closed_forms_match_finite_differences() {
    let path = wiggle_path();
    let mut rng = Rng(8);
    let mut checked = 0;
    for case in 0..8 {
        let law = if case % 2 == 0 {
            SpeedLaw::Constant { v_mps: 0.7 }
        } else {
            SpeedLaw::Fastest(SpeedLimits {
                v_max_mps: 1.0,
                omega_max_radps: 2.0,
                a_max_mps2: 0.8,
            })
        };
        let reference = ReferenceTrajectory::new(path.clone(), law).unwrap();
        let blend = if case < 4 {
            Blend::Cubic
        } else {
            Blend::Quintic
        };
        let q0 = rng.range(-0.8, 0.8);
        let mut q = OffsetProfile::constant(q0, blend);
        let mut p = OffsetProfile::constant(rng.range(-1.5, 0.0), blend);
        if case % 4 >= 2 {
            q.transitions.push(Transition {
                start: 1.0,
                end: 4.5,
                to: q0 * 0.3,
            });
            q.transitions.push(Transition {
                start: 7.5,
                end: 10.0,
                to: q0,
            });
            p.transitions.push(Transition {
                start: 2.0,
                end: 6.0,
                to: p.base - 0.8,
            });
        }
        let total = reference.duration_s();
        for _ in 0..400 {
            let t = rng.range(0.05 * total, 0.95 * total);
            let h = 1e-5;
            let (a, m, b) = (
                robot_state_at(&reference, t - h, &p, &q),
                robot_state_at(&reference, t, &p, &q),
                robot_state_at(&reference, t + h, &p, &q),
            );
            // Skip instants next to a joint of the path or a transition end, where curvature
            // or q'' jumps and a central difference straddles the jump.
            if (a.curvature - b.curvature).abs() > 1e-3
                || (a.omega_radps - b.omega_radps).abs() > 1e-3
            {
                continue;
            }
            let v_fd = (b.position - a.position).norm() / (2.0 * h);
            let w_fd = wrap(b.heading_rad - a.heading_rad) / (2.0 * h);
            assert!(
                (v_fd - m.v_mps).abs() < 1e-5,
                "case {case} t {t}: v {} fd {v_fd}",
                m.v_mps
            );
            assert!(
                (w_fd - m.omega_radps).abs() < 1e-4,
                "case {case} t {t}: omega {} fd {w_fd}",
                m.omega_radps
            );
            // The heading is the direction of motion.
            let d = b.position - a.position;
            if d.norm() > 1e-9 {
                assert!(
                    wrap(d.y.atan2(d.x) - m.heading_rad).abs() < 1e-4,
                    "case {case} t {t}"
                );
            }
            // Constant offsets and constant speed: eq. 8.
            if case == 0 {
                let k = reference
                    .path()
                    .curvature_at(m.s_m.clamp(0.0, reference.path().length_m()));
                let k = if m.s_m < 0.0 || m.s_m > reference.path().length_m() {
                    0.0
                } else {
                    k
                };
                let v_r = reference.speed_at(t);
                assert!((m.v_mps - v_r * (1.0 - q0 * k)).abs() < 1e-9);
                assert!((m.omega_radps - m.v_mps * k / (1.0 - q0 * k)).abs() < 1e-9);
            }
            checked += 1;
        }
    }
    assert!(checked > 2500, "{checked}");
}

/// With q constant the formation is rigid in (p, q): each robot sits at its offsets in the
/// reference's moving frame, and on straight stretches the Euclidean shape does not change.
#[test]
fn constant_offsets_are_rigid_in_p_q() {
    let reference =
        ReferenceTrajectory::new(wiggle_path(), SpeedLaw::Constant { v_mps: 0.5 }).unwrap();
    let offsets = [(0.0, 0.0), (-0.6, 0.6), (-0.6, -0.6), (-1.2, 0.0)];
    let profiles: Vec<(OffsetProfile, OffsetProfile)> = offsets
        .iter()
        .map(|&(p, q)| {
            (
                OffsetProfile::constant(p, Blend::Cubic),
                OffsetProfile::constant(q, Blend::Cubic),
            )
        })
        .collect();
    let total = reference.duration_s();
    for k in 0..200 {
        let t = total * k as f64 / 200.0;
        let d = reference.s_at(t);
        for (i, (p, q)) in profiles.iter().enumerate() {
            let st = robot_state_at(&reference, t, p, q);
            assert!((st.s_m - (d + offsets[i].0)).abs() < 1e-12);
            assert_eq!(st.q_m, offsets[i].1);
            let s = st.s_m.clamp(0.0, reference.path().length_m());
            if s == st.s_m {
                let base = reference.path().pose_at(s);
                let n = Vector2::new(-base.heading_rad.sin(), base.heading_rad.cos());
                assert!((st.position - (base.position + offsets[i].1 * n)).norm() < 1e-12);
            }
        }
    }
    // On the first straight stretch every pairwise distance is the nominal one.
    for t in [0.5, 1.0, 1.5] {
        let pos: Vec<Point2<f64>> = profiles
            .iter()
            .map(|(p, q)| robot_state_at(&reference, t, p, q).position)
            .collect();
        for i in 0..4 {
            for j in 0..4 {
                let nominal = (offsets[i].0 - offsets[j].0).hypot(offsets[i].1 - offsets[j].1);
                assert!(((pos[i] - pos[j]).norm() - nominal).abs() < 1e-12);
            }
        }
    }
}

fn run_paper(which: PaperScenario) -> (FormationPlan, ReplayReport, f64) {
    let s = paper_scenario(which);
    let map = ObstacleMap::new(&s.grid);
    let plan = plan_formation(&map, &s.formation, s.start, s.goal, &s.options).unwrap();
    let report = replay_plan(&s.grid, &s.formation, &plan);
    (plan, report, s.options.margin_m)
}

#[test]
fn scenario_a_becomes_a_column_and_a_wedge_again() {
    let (plan, report, margin) = run_paper(PaperScenario::A);
    assert_eq!(plan.shape_names(), vec!["wedge", "column", "wedge"]);
    assert_eq!(plan.adjusted, vec![1, 2]); // R2 and R3
    assert!(report.contacts.is_empty(), "{:?}", report.contacts);
    assert!(
        report.min_obstacle_clearance_m >= margin - 1e-9,
        "{}",
        report.min_obstacle_clearance_m
    );
    assert!(
        report.min_separation_m >= margin - 1e-9,
        "{}",
        report.min_separation_m
    );
    assert_eq!(report.limit_violations, 0, "{:?}", report.robots);
    // R3 (lower priority) dropped back to follow R2 through the column, and came back.
    assert!(plan.p_profiles[2].transitions.len() == 2 && plan.p_profiles[1].transitions.is_empty());
}

#[test]
fn scenario_b_narrows_only_r2() {
    let (plan, report, margin) = run_paper(PaperScenario::B);
    assert_eq!(plan.shape_names(), vec!["wedge", "narrow", "wedge"]);
    assert_eq!(plan.adjusted, vec![1]); // only R2
    assert!(report.contacts.is_empty(), "{:?}", report.contacts);
    assert!(report.min_obstacle_clearance_m >= margin - 1e-9);
    assert!(report.min_separation_m >= margin - 1e-9);
    assert_eq!(report.limit_violations, 0, "{:?}", report.robots);
    // Narrowed, not a column: R2's smallest q is between 0 and its nominal 0.6 m.
    let (lo, _) = plan.q_profiles[1].range(-10.0, 100.0);
    assert!(lo > 0.0 && lo < 0.6, "{lo}");
}

/// The oracle can fail: a trajectory through an obstacle and two robots crossing are caught.
#[test]
fn replay_catches_hand_made_collisions() {
    let s = paper_scenario(PaperScenario::A);
    let line = |y: f64, dir: f64| -> Vec<(f64, f64, f64, f64)> {
        (0..200)
            .map(|k| {
                (
                    k as f64 * 0.05,
                    6.0 + dir * (-3.0 + 0.03 * k as f64),
                    y,
                    0.0,
                )
            })
            .collect()
    };
    let robot = |name: &str, poses| ReplayRobot {
        name: name.into(),
        radius_m: 0.15,
        limits: paper_limits(),
        poses,
    };
    // Through the wall at y = 1.
    let report = replay(&s.grid, &[robot("R1", line(1.0, 1.0))]);
    assert!(report
        .contacts
        .iter()
        .any(|c| c.robot == "R1" && c.with == ContactWith::Obstacle));
    assert!(report.min_obstacle_clearance_m < 0.0);
    // Head-on in the corridor.
    let report = replay(
        &s.grid,
        &[robot("R1", line(3.0, 1.0)), robot("R2", line(3.0, -1.0))],
    );
    assert!(
        report
            .contacts
            .iter()
            .any(|c| c.with == ContactWith::Robot("R2".into())),
        "{:?}",
        report.contacts
    );
    assert!(report.min_separation_m < 0.0);
    // Just clear: no contact, and the gaps are what they are.
    let report = replay(&s.grid, &[robot("R1", line(3.0, 1.0))]);
    assert!(report.contacts.is_empty());
    assert!(
        (report.min_obstacle_clearance_m - 0.1).abs() < 1e-9,
        "{}",
        report.min_obstacle_clearance_m
    );
}

/// Random formations on random maps of rooms and blocks: every plan the planner returns replays
/// with no contact; failures are typed errors.
#[test]
fn random_formations_replay_without_contacts() {
    let mut rng = Rng(99);
    let (mut planned, mut typed) = (0, 0);
    for trial in 0..150 {
        let (w, h, res) = (200, 120, 0.05);
        let mut cells = vec![false; w * h];
        for _ in 0..rng.below(6) {
            let (bx, by) = (rng.below(w - 20) + 10, rng.below(h - 20) + 10);
            let (bw, bh) = (rng.below(25) + 3, rng.below(25) + 3);
            for iy in by..(by + bh).min(h) {
                for ix in bx..(bx + bw).min(w) {
                    cells[iy * w + ix] = true;
                }
            }
        }
        let grid = OccupancyGrid::new(w, h, res, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let shape = [
            Shape::Wedge,
            Shape::LineAbreast,
            Shape::Column,
            Shape::Diamond,
            Shape::Square,
        ][trial % 5];
        let n = if matches!(shape, Shape::Diamond | Shape::Square) {
            4
        } else {
            2 + rng.below(3)
        };
        let radius = rng.range(0.08, 0.15);
        let f = Formation::preset(
            shape,
            n,
            rng.range(2.5, 4.0) * radius,
            radius,
            paper_limits(),
        )
        .unwrap();
        let start = Pose::new(
            rng.range(2.0, 3.0),
            rng.range(2.0, 4.0),
            rng.range(-0.5, 0.5),
        );
        let goal = Pose::new(
            rng.range(7.0, 8.0),
            rng.range(2.0, 4.0),
            rng.range(-0.5, 0.5),
        );
        match plan_formation(&map, &f, start, goal, &FormationOptions::default()) {
            Ok(plan) => {
                planned += 1;
                let report = replay_plan(&grid, &f, &plan);
                assert!(
                    report.contacts.is_empty(),
                    "trial {trial}: {:?}",
                    &report.contacts[..report.contacts.len().min(3)]
                );
                assert!(
                    report.min_separation_m > 0.0 && report.min_obstacle_clearance_m > 0.0,
                    "trial {trial}"
                );
            }
            Err(e) => {
                typed += 1;
                assert!(!e.to_string().is_empty());
                if std::env::var_os("FORMATION_SHOW_ERRORS").is_some() {
                    eprintln!("trial {trial}: {e}");
                }
            }
        }
    }
    assert!(planned >= 60, "planned {planned}, typed errors {typed}");
}

#[test]
fn formation_errors_are_typed() {
    let lim = paper_limits();
    assert_eq!(
        Formation::new(vec![], "x").unwrap_err(),
        PlanError::EmptyFormation
    );
    assert_eq!(
        Formation::preset(Shape::Wedge, 0, 0.6, 0.15, lim).unwrap_err(),
        PlanError::EmptyFormation
    );
    for (spacing, radius, name) in [
        (0.0, 0.15, "spacing_m"),
        (f64::NAN, 0.15, "spacing_m"),
        (0.6, -0.1, "robot_radius_m"),
        (0.6, f64::INFINITY, "robot_radius_m"),
    ] {
        let e = Formation::preset(Shape::Wedge, 3, spacing, radius, lim).unwrap_err();
        assert!(
            matches!(e, PlanError::InvalidParameter { name: n, .. } if n == name),
            "{e}"
        );
    }
    let bad_limits = SpeedLimits {
        v_max_mps: 0.0,
        ..lim
    };
    assert!(matches!(
        Formation::preset(Shape::Wedge, 3, 0.6, 0.15, bad_limits),
        Err(PlanError::InvalidParameter {
            name: "v_max_mps",
            ..
        })
    ));
    let e = Formation::preset(Shape::Column, 2, 0.2, 0.15, lim).unwrap_err();
    assert!(matches!(e, PlanError::RobotsOverlap { .. }), "{e}");
    assert!(e.to_string().contains("R1 and R2 overlap"), "{e}");

    // A robot too large for the corridor even in a column: the error names the place.
    let s = paper_scenario(PaperScenario::A);
    let mut robots = s.formation.robots().to_vec();
    robots[1].radius_m = 0.3;
    let f = Formation::new(robots, "wedge").unwrap();
    let e =
        plan_formation(&ObstacleMap::new(&s.grid), &f, s.start, s.goal, &s.options).unwrap_err();
    match e {
        PlanError::FormationBlocked { robot, x_m, .. } => {
            assert_eq!(robot, "R2");
            assert!(x_m > 4.0 && x_m < 7.5, "{x_m}");
        }
        e => panic!("{e}"),
    }
    let mut o = s.options;
    o.dt_s = 0.0;
    assert!(matches!(
        plan_formation(
            &ObstacleMap::new(&s.grid),
            &s.formation,
            s.start,
            s.goal,
            &o
        ),
        Err(PlanError::InvalidParameter { name: "dt_s", .. })
    ));
}

/// Issue 9: a start without a heading plans along the path with the scenario's outcome; start ==
/// goal and a sample step that would make too many samples are typed errors.
#[test]
fn route_ends_and_typed_errors_of_issue_9() {
    use formation_core::plan::RouteEnd;
    let s = paper_scenario(PaperScenario::A);
    let map = ObstacleMap::new(&s.grid);
    let start = RouteEnd::free(s.start.position.x, s.start.position.y);
    let goal = RouteEnd::free(s.goal.position.x, s.goal.position.y);
    let plan = plan_formation(&map, &s.formation, start, goal, &s.options).unwrap();
    assert_eq!(plan.shape_names(), ["wedge", "column", "wedge"]);
    let report = replay_plan(&s.grid, &s.formation, &plan);
    assert!(report.contacts.is_empty() && report.limit_violations == 0);
    // Start == goal.
    let e = plan_formation(&map, &s.formation, s.start, s.start, &s.options).unwrap_err();
    assert!(matches!(e, PlanError::StartIsGoal { .. }), "{e}");
    // A sample step far too small for the plan's duration.
    let mut o = s.options;
    o.dt_s = 1e-6;
    let e = plan_formation(&map, &s.formation, s.start, s.goal, &o).unwrap_err();
    assert!(matches!(e, PlanError::TooManySamples { .. }), "{e}");
    // The same plan in a reused workspace is the same plan.
    let mut ws = FormationWorkspace::new(s.grid.width(), s.grid.height()).unwrap();
    let a = plan_formation_in(&mut ws, &map, &s.formation, s.start, s.goal, &s.options).unwrap();
    let b = plan_formation_in(&mut ws, &map, &s.formation, s.start, s.goal, &s.options).unwrap();
    assert_eq!(a.samples, b.samples);
}

/// Issue 9 item 5: a route with no path for the formation's reference names its two points and
/// the clearance the reference had to keep (the robots' radius plus the margin), not only the
/// search's attempts.
#[test]
fn formation_without_a_path_names_the_route_and_its_clearance() {
    let s = paper_scenario(PaperScenario::A);
    let (w, h) = (s.grid.width(), s.grid.height());
    // The scenario's map with a full wall across it halfway between start and goal.
    let wall_x = ((s.start.position.x + s.goal.position.x) / 2.0 / s.grid.resolution_m()) as i64;
    let cells: Vec<bool> = (0..w * h)
        .map(|i| s.grid.is_occupied((i % w) as i64, (i / w) as i64) || (i % w) as i64 == wall_x)
        .collect();
    let grid = OccupancyGrid::new(w, h, s.grid.resolution_m(), s.grid.origin(), &cells).unwrap();
    let e = plan_formation(
        &ObstacleMap::new(&grid),
        &s.formation,
        s.start,
        s.goal,
        &s.options,
    )
    .unwrap_err();
    let PlanError::NoPath {
        start_x_m,
        start_y_m,
        goal_x_m,
        goal_y_m,
        clearance_m,
        ..
    } = e
    else {
        panic!("{e}")
    };
    let (start, goal) = (s.start.position, s.goal.position);
    assert_eq!((start_x_m, start_y_m), (start.x, start.y));
    assert_eq!((goal_x_m, goal_y_m), (goal.x, goal.y));
    // The reference search's clearance: every robot's radius here (all equal), the margin and
    // the reference's few millimetres of slack, not the wide attempt's or the extra search
    // margin's (0.1 m more).
    let radius = s.formation.robots()[0].radius_m;
    assert!(s.formation.robots().iter().all(|r| r.radius_m == radius));
    let floor = radius + s.options.margin_m;
    assert!(
        clearance_m >= floor && clearance_m <= floor + 0.01,
        "{clearance_m} against {floor}"
    );
    let text = e.to_string();
    let from = format!(
        "no path from ({}, {}) m",
        s.start.position.x, s.start.position.y
    );
    assert!(text.starts_with(&from), "{text}");
    assert!(
        text.contains(&format!("with clearance {clearance_m} m")),
        "{text}"
    );
}

/// Issue 9: a formation that does not fit at its start even as a column is a typed error that
/// names the robot, the end and what to do.
#[test]
fn formation_that_does_not_fit_at_the_start_is_typed() {
    // A corridor 0.6 m wide along x; the start faces a wall 0.3 m behind it, so the followers
    // (0.6 m behind) stand in the wall whatever their lateral offset.
    let (w, h) = (200usize, 40usize);
    let cells: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 * 0.05 + 0.025, (i / w) as f64 * 0.05 + 0.025);
            (y - 1.0).abs() > 0.3 || x < 0.5
        })
        .collect();
    let grid = OccupancyGrid::new(w, h, 0.05, Point2::origin(), &cells).unwrap();
    let map = ObstacleMap::new(&grid);
    let f = Formation::preset(Shape::Wedge, 3, 0.6, 0.15, paper_limits()).unwrap();
    let o = paper_scenario(PaperScenario::A).options;
    let e = plan_formation(
        &map,
        &f,
        Pose::new(0.8, 1.0, 0.0),
        Pose::new(9.0, 1.0, 0.0),
        &o,
    )
    .unwrap_err();
    match &e {
        PlanError::FormationDoesNotFit { at, robot, .. } => {
            assert_eq!(*at, Endpoint::Start);
            assert!(robot == "R2" || robot == "R3", "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains("move the start") && msg.contains("column"),
                "{msg}"
            );
        }
        other => panic!("expected FormationDoesNotFit, got {other}"),
    }
}
