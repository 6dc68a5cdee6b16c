//! The replay in continuous time (issue 9 item 8): hand-made plans that touch an obstacle or
//! another robot only between two samples are contacts; the stated bound `A h^2 / 8` holds for
//! random motions within the limits (checked against a fine integration that shares nothing
//! with the replay); the verdict is sound against that oracle and conservative by at most
//! `2 delta`; and the replay's finite-difference limit check never flags a motion within the
//! limits, while it does flag motions beyond them.
mod common;
use common::Rng;
use formation_core::grid::OccupancyGrid;
use formation_core::replay::{replay, ContactWith, ReplayReport, ReplayRobot};
use formation_core::scenarios::paper_limits;
use formation_core::trajectory::SpeedLimits;
use nalgebra::Point2;

type Poses = Vec<(f64, f64, f64, f64)>;

fn robot(name: &str, radius_m: f64, poses: Poses) -> ReplayRobot {
    ReplayRobot {
        name: name.into(),
        radius_m,
        limits: paper_limits(),
        poses,
    }
}

/// A 10 m x 10 m map at 0.1 m with the cells `occupied(ix, iy)`.
fn grid_with(occupied: impl Fn(usize, usize) -> bool) -> OccupancyGrid {
    let (w, h) = (100, 100);
    let cells: Vec<bool> = (0..w * h).map(|i| occupied(i % w, i / w)).collect();
    OccupancyGrid::new(w, h, 0.1, Point2::origin(), &cells).unwrap()
}

/// Straight motion at `v` m/s through `(x, y)` at time `t_at`, heading `theta`, sampled every
/// `dt` s from t = 0 to 4 s.
fn straight(x: f64, y: f64, theta: f64, v: f64, t_at: f64, dt: f64) -> Poses {
    let n = (4.0 / dt).round() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 * dt;
            let s = v * (t - t_at);
            (t, x + s * theta.cos(), y + s * theta.sin(), theta)
        })
        .collect()
}

/// A wall one cell thick (x in [5.0, 5.1]) crossed in one step: both samples are clear of it
/// by more than the deviation bound (0.065 m before, 0.0725 m after; radius 0.03 m, delta
/// 0.028 m), the motion between them goes through it.
#[test]
fn wall_crossed_between_samples_is_a_contact() {
    let grid = grid_with(|ix, iy| ix == 50 && (20..80).contains(&iy));
    // 0.475 m/s sampled every 0.5 s: 0.2375 m per step; x = 4.935 at t = 1.5 s, 5.1725 at 2 s.
    let poses = straight(4.935, 5.0, 0.0, 0.475, 1.5, 0.5);
    assert!(poses.iter().all(|p| !(4.94..=5.17).contains(&p.1)));
    let report = replay(&grid, &[robot("R1", 0.03, poses)]);
    assert!(
        report
            .contacts
            .iter()
            .any(|c| c.robot == "R1" && c.with == ContactWith::Obstacle && c.between_samples),
        "{report:?}"
    );
    assert_eq!(report.contacts.len(), 1, "{report:?}");
    assert_eq!(report.between_sample_contacts, 1);
    assert!((report.contacts[0].t_s - 1.75).abs() < 1e-9);
    // At the samples it looks clear: 0.065 - 0.03 m.
    assert!((report.min_obstacle_clearance_m - 0.035).abs() < 1e-9);
    assert!(report.min_swept_obstacle_clearance_m < 0.0);
    assert_eq!(report.limit_violations, 0);
}

/// A circular arc of radius 0.5 m at 0.5 m/s (1 rad/s), sampled once a second: the arc bulges
/// 0.061 m beyond its chord. A cell the arc touches is a contact, though the chord and the
/// samples clear it; a cell beyond the chord's capsule of radius `r + delta` is not.
#[test]
fn arc_bulging_into_a_cell_between_samples_is_a_contact() {
    let (cx, cy, radius, r) = (5.0, 5.0, 0.5, 0.05);
    let poses: Poses = (0..=6)
        .map(|k| {
            let phi = k as f64;
            let heading = (phi + std::f64::consts::FRAC_PI_2 + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            (
                k as f64,
                cx + radius * phi.cos(),
                cy + radius * phi.sin(),
                heading,
            )
        })
        .collect();
    // A 1 cm grid on [4, 6] x [4, 6] with one cell at distance `rho` from the centre, in the
    // direction of the arc's middle between the first two samples.
    let cell_at = |rho: f64| {
        let (w, h, res) = (200, 200, 0.01);
        let (x, y) = (cx + rho * 0.5f64.cos(), cy + rho * 0.5f64.sin());
        let (ix, iy) = (((x - 4.0) / res) as usize, ((y - 4.0) / res) as usize);
        let mut cells = vec![false; w * h];
        cells[iy * w + ix] = true;
        OccupancyGrid::new(w, h, res, Point2::new(4.0, 4.0), &cells).unwrap()
    };
    // The cell's corner nearest the arc is within 0.03 m of it (radius 0.05): the arc touches.
    let report = replay(&cell_at(0.525), &[robot("R1", r, poses.clone())]);
    assert_eq!(report.limit_violations, 0, "{:?}", report.robots);
    assert!(report.min_obstacle_clearance_m > 0.1, "{report:?}");
    assert!(
        report.contacts.len() == 1 && report.contacts[0].between_samples,
        "{report:?}"
    );
    // delta = A h^2 / 8 with A = sqrt(0.5^2 + (0.5 * 1.5)^2) m/s^2 and h = 1 s.
    let delta = 0.8125f64.sqrt() / 8.0;
    assert!((report.robots[0].deviation_bound_m - delta).abs() < 1e-12);
    // The chord's middle is at 0.5 cos(0.5) = 0.439 m from the centre; a cell from 0.62 m on
    // is more than r + delta = 0.163 m from the chord: clear, though only by the bound.
    let report = replay(&cell_at(0.625), &[robot("R1", r, poses)]);
    assert!(report.contacts.is_empty(), "{report:?}");
    let gap = report.min_swept_obstacle_clearance_m;
    assert!(gap > 0.0 && gap < 0.02, "{gap}");
}

/// Two robots crossing at right angles, both at (5, 5) at t = 1.8 s, half-way between the
/// samples at 1.6 s and 2.0 s (where their discs are 0.034 m apart).
#[test]
fn robots_crossing_between_samples_are_a_contact() {
    let grid = grid_with(|_, _| false);
    let a = straight(5.0, 5.0, 0.0, 0.475, 1.8, 0.4);
    let b = straight(5.0, 5.0, std::f64::consts::FRAC_PI_2, 0.475, 1.8, 0.4);
    let report = replay(&grid, &[robot("R1", 0.05, a), robot("R2", 0.05, b)]);
    assert!(
        report
            .contacts
            .iter()
            .any(|c| c.robot == "R1" && c.with == ContactWith::Robot("R2".into())),
        "{report:?}"
    );
    // Head-on: they swap places between two samples.
    let a = straight(5.0, 5.0, 0.0, 0.475, 1.8, 0.4);
    let b = straight(5.0, 5.0, std::f64::consts::PI, 0.475, 1.8, 0.4);
    let report = replay(&grid, &[robot("R1", 0.05, a), robot("R2", 0.05, b)]);
    assert!(
        report
            .contacts
            .iter()
            .any(|c| c.with == ContactWith::Robot("R2".into())),
        "{report:?}"
    );
}

/// Two robots passing 0.2 m apart between samples (radii 0.05 m): the swept separation is the
/// closed form's, less both deviation bounds; no contact.
#[test]
fn near_miss_between_samples_is_measured_not_a_contact() {
    let grid = grid_with(|_, _| false);
    let a = straight(5.0, 5.0, 0.0, 0.475, 1.8, 0.4);
    let b = straight(5.0, 5.2, std::f64::consts::PI, 0.475, 1.8, 0.4);
    let report = replay(&grid, &[robot("R1", 0.05, a), robot("R2", 0.05, b)]);
    assert!(report.contacts.is_empty(), "{report:?}");
    let delta = 0.8125f64.sqrt() * 0.16 / 8.0;
    let expected = 0.2 - 0.1 - 2.0 * delta;
    assert!(
        (report.min_swept_separation_m - expected).abs() < 1e-12,
        "{} vs {expected}",
        report.min_swept_separation_m
    );
    // At the samples they are 0.19 m apart along x: sqrt(0.19^2 + 0.2^2) - 0.1.
    assert!((report.min_separation_m - (0.19f64.hypot(0.2) - 0.1)).abs() < 1e-12);
}

/// A unicycle driven by random piecewise-constant commands within 97 % of `lim`, integrated
/// with 1 ms steps: `(t, x, y, theta)` at every step, for `duration` seconds.
fn random_motion(rng: &mut Rng, lim: &SpeedLimits, start: (f64, f64, f64), duration: f64) -> Poses {
    let ds = 1e-3;
    let n = (duration / ds).round() as usize;
    let (mut x, mut y, mut th) = start;
    let mut v = rng.range(0.0, 0.97 * lim.v_max_mps);
    let (mut a, mut w, mut left) = (0.0, 0.0, 0.0);
    let mut out = Vec::with_capacity(n + 1);
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    out.push((0.0, x, y, wrap(th)));
    for k in 1..=n {
        if left <= 0.0 {
            // Mostly at the limits, so the bound is approached.
            let pick = |rng: &mut Rng, m: f64| match rng.below(3) {
                0 => 0.97 * m,
                1 => -0.97 * m,
                _ => rng.range(-0.97, 0.97) * m,
            };
            a = pick(rng, lim.a_max_mps2);
            w = pick(rng, lim.omega_max_radps);
            left = rng.range(0.1, 1.5);
        }
        left -= ds;
        let v1 = (v + a * ds).clamp(0.0, 0.97 * lim.v_max_mps);
        let th1 = th + w * ds;
        let (vm, thm) = ((v + v1) / 2.0, (th + th1) / 2.0);
        x += ds * vm * thm.cos();
        y += ds * vm * thm.sin();
        (v, th) = (v1, th1);
        out.push((k as f64 * ds, x, y, wrap(th)));
    }
    out
}

/// Every `every`-th pose of a fine motion.
fn sampled(fine: &Poses, every: usize) -> Poses {
    fine.iter().copied().step_by(every).collect()
}

/// The stated bound: every fine position is within `A h^2 / 8` of the linear interpolation of
/// its step's samples at the same time; and the bound is not loose (the largest deviation is
/// more than half of it for some step).
#[test]
fn deviation_bound_holds_for_random_motions_within_the_limits() {
    let lim = paper_limits();
    let big_a = lim.a_max_mps2.hypot(lim.v_max_mps * lim.omega_max_radps);
    let mut rng = Rng(7);
    for every in [50usize, 200, 1000] {
        let h = every as f64 * 1e-3;
        let delta = big_a * h * h / 8.0;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let heading = rng.range(-3.0, 3.0);
            let fine = random_motion(&mut rng, &lim, (0.0, 0.0, heading), 30.0);
            for (k, chunk) in fine.windows(every + 1).step_by(every).enumerate() {
                let (p0, p1) = (chunk[0], chunk[every]);
                for (j, p) in chunk.iter().enumerate() {
                    let s = j as f64 / every as f64;
                    let (lx, ly) = (p0.1 + s * (p1.1 - p0.1), p0.2 + s * (p1.2 - p0.2));
                    let dev = (p.1 - lx).hypot(p.2 - ly);
                    assert!(dev <= delta + 1e-12, "h = {h}, step {k}: {dev} > {delta}");
                    worst = worst.max(dev / delta);
                }
            }
            // And the replay, which sees only the samples, finds them within the limits.
            let report = replay(
                &grid_with(|_, _| false),
                &[robot("R1", 0.05, shifted(&sampled(&fine, every), 5.0, 5.0))],
            );
            assert_eq!(report.limit_violations, 0, "h = {h}: {:?}", report.robots);
        }
        assert!(worst > 0.5, "h = {h}: the bound is loose, worst {worst}");
    }
}

fn shifted(poses: &Poses, dx: f64, dy: f64) -> Poses {
    poses
        .iter()
        .map(|p| (p.0, p.1 + dx, p.2 + dy, p.3))
        .collect()
}

/// Distance from a point to the nearest occupied cell (closed squares) or the outside of the
/// map, by brute force over the cells near it.
fn brute_distance(grid: &OccupancyGrid, x: f64, y: f64, reach: f64) -> f64 {
    let res = grid.resolution_m();
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let (cx, cy) = ((x / res).floor() as i64, (y / res).floor() as i64);
    let k = (reach / res).ceil() as i64 + 1;
    let mut best = reach;
    for iy in cy - k..=cy + k {
        for ix in cx - k..=cx + k {
            let outside = ix < 0 || iy < 0 || ix >= w || iy >= h;
            if outside || grid.is_occupied(ix, iy) {
                let (x0, y0) = (ix as f64 * res, iy as f64 * res);
                let dx = (x0 - x).max(0.0).max(x - (x0 + res));
                let dy = (y0 - y).max(0.0).max(y - (y0 + res));
                best = best.min(dx.hypot(dy));
            }
        }
    }
    best
}

/// Steps `k` (samples `k`, `k + 1`) where the replay reports `robot` touching `with`.
fn reported_steps(
    report: &ReplayReport,
    robot: &str,
    with: &ContactWith,
    h: f64,
    n: usize,
) -> Vec<bool> {
    let mut steps = vec![false; n];
    for c in report
        .contacts
        .iter()
        .filter(|c| c.robot == robot && &c.with == with)
    {
        let k = (c.t_s / h + 1e-9).floor() as usize;
        if c.between_samples {
            steps[k.min(n - 1)] = true;
        } else {
            // A contact at sample k belongs to both steps around it.
            if k < n {
                steps[k] = true;
            }
            if k > 0 {
                steps[k - 1] = true;
            }
        }
    }
    steps
}

/// How far the fine oracle looks for obstacles, metres.
const REACH_M: f64 = 0.4;

/// Random motions among random blocks, sampled every 0.5 s (delta = 28 mm): the replay reports
/// every step where the fine motion touches an obstacle or another robot (sound), and every
/// step it reports comes within `2 delta` of touching (conservative by at most the bound).
#[test]
fn swept_verdict_is_sound_and_tight_against_a_fine_oracle() {
    let lim = paper_limits();
    let (every, h) = (500usize, 0.5);
    let delta = lim.a_max_mps2.hypot(lim.v_max_mps * lim.omega_max_radps) * h * h / 8.0;
    let r = 0.2;
    let mut rng = Rng(2026);
    let (mut touching_steps, mut between_only, mut robot_between) = (0, 0, 0);
    for trial in 0..12 {
        let mut blocks = Vec::new();
        for _ in 0..12 {
            let (bx, by) = (rng.below(90) + 5, rng.below(90) + 5);
            blocks.push((bx, by, rng.below(6) + 1, rng.below(6) + 1));
        }
        let grid = grid_with(|ix, iy| {
            blocks
                .iter()
                .any(|&(bx, by, bw, bh)| (bx..bx + bw).contains(&ix) && (by..by + bh).contains(&iy))
        });
        let fines: Vec<Poses> = (0..2)
            .map(|_| {
                let start = (
                    rng.range(3.0, 7.0),
                    rng.range(3.0, 7.0),
                    rng.range(-3.0, 3.0),
                );
                shifted(
                    &random_motion(&mut rng, &lim, (0.0, 0.0, start.2), 20.0),
                    start.0,
                    start.1,
                )
            })
            .collect();
        let robots: Vec<ReplayRobot> = fines
            .iter()
            .enumerate()
            .map(|(i, f)| robot(&format!("R{}", i + 1), r, sampled(f, every)))
            .collect();
        let report = replay(&grid, &robots);
        assert_eq!(report.limit_violations, 0, "trial {trial}");
        let n = robots[0].poses.len() - 1;
        let mut true_min_gap = f64::INFINITY;
        for (i, fine) in fines.iter().enumerate() {
            let reported = reported_steps(&report, &robots[i].name, &ContactWith::Obstacle, h, n);
            for k in 0..n {
                let gap = fine[k * every..=(k + 1) * every]
                    .iter()
                    .map(|p| brute_distance(&grid, p.1, p.2, REACH_M) - r)
                    .fold(f64::INFINITY, f64::min);
                true_min_gap = true_min_gap.min(gap);
                if gap <= 0.0 {
                    touching_steps += 1;
                    assert!(
                        reported[k],
                        "trial {trial} robot {i} step {k}: touches, not reported"
                    );
                }
                if reported[k] {
                    assert!(
                        gap <= 2.0 * delta + 1e-9,
                        "trial {trial} robot {i} step {k}: gap {gap}"
                    );
                }
            }
            between_only += report
                .contacts
                .iter()
                .filter(|c| {
                    c.between_samples
                        && c.robot == robots[i].name
                        && c.with == ContactWith::Obstacle
                })
                .count();
        }
        if true_min_gap < REACH_M - r - 1e-9 {
            // Not capped by the oracle's reach: the swept minimum is a tight lower bound.
            assert!(report.min_swept_obstacle_clearance_m <= true_min_gap + 1e-12);
            assert!(report.min_swept_obstacle_clearance_m >= true_min_gap - 2.0 * delta - 1e-9);
        }
        // The two robots against each other.
        let reported = reported_steps(&report, "R1", &ContactWith::Robot("R2".into()), h, n);
        let mut true_sep = f64::INFINITY;
        for (k, &reported) in reported.iter().enumerate() {
            let gap = (k * every..=(k + 1) * every)
                .map(|j| {
                    (fines[0][j].1 - fines[1][j].1).hypot(fines[0][j].2 - fines[1][j].2) - 2.0 * r
                })
                .fold(f64::INFINITY, f64::min);
            true_sep = true_sep.min(gap);
            if gap <= 0.0 {
                assert!(
                    reported,
                    "trial {trial} step {k}: robots touch, not reported"
                );
            }
            if reported {
                assert!(
                    gap <= 4.0 * delta + 1e-9,
                    "trial {trial} step {k}: robots {gap}"
                );
            }
        }
        assert!(report.min_swept_separation_m <= true_sep + 1e-12);
        assert!(report.min_swept_separation_m >= true_sep - 4.0 * delta - 1e-9);
        robot_between += report
            .contacts
            .iter()
            .filter(|c| c.between_samples && c.with != ContactWith::Obstacle)
            .count();
    }
    // The trials exercise what they test.
    assert!(
        touching_steps > 20 && between_only > 3 && robot_between > 0,
        "{touching_steps} {between_only}"
    );
    eprintln!("touching steps {touching_steps}, obstacle contacts between samples only {between_only}, robot {robot_between}");
}

/// Motions beyond the limits are flagged by the replay's own finite differences.
#[test]
fn motions_beyond_the_limits_are_violations() {
    let grid = grid_with(|_, _| false);
    let lim = paper_limits();
    let check = |poses: Poses| replay(&grid, &[robot("R1", 0.05, poses)]).limit_violations;
    // 2 % too fast, at 20 Hz.
    assert!(check(straight(2.0, 5.0, 0.0, 0.51, 0.0, 0.05)) > 0);
    assert_eq!(check(straight(2.0, 5.0, 0.0, 0.5, 0.0, 0.05)), 0);
    // A step in speed (0 to 0.2 m/s in one sample): 4 m/s^2.
    let mut poses = straight(2.0, 5.0, 0.0, 0.2, 0.0, 0.05);
    for p in poses.iter_mut().take(20) {
        p.1 = 2.0;
    }
    assert!(check(poses) > 0);
    // Turning on a circle at 1.6 rad/s (limit 1.5) at 0.1 m/s.
    let circle = |w: f64| -> Poses {
        (0..100)
            .map(|k| {
                let t = k as f64 * 0.05;
                let phi = w * t;
                let th = (phi + std::f64::consts::FRAC_PI_2 + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                (t, 5.0 + 0.1 / w * phi.cos(), 5.0 + 0.1 / w * phi.sin(), th)
            })
            .collect()
    };
    assert!(check(circle(1.6)) > 0);
    assert_eq!(check(circle(1.45)), 0);
    // Jumping sideways (position jerks, headings unchanged): the acceleration bound A.
    let mut poses = straight(2.0, 5.0, 0.0, 0.3, 0.0, 0.05);
    poses[30].2 += 0.002; // 2 mm: |p''| ~ 0.002 * 2 / 0.0025 = 1.6 m/s^2 > A = 0.9
    assert!(check(poses) > 0);
    let _ = lim;
}

/// The paper's scenarios are clear between their samples too, and the swept minima sit where the
/// bound says: below the sampled ones by at most half a step's chord plus `delta`.
#[test]
fn paper_scenarios_are_clear_between_samples() {
    use formation_core::formation::plan_formation;
    use formation_core::obstacles::ObstacleMap;
    use formation_core::replay::replay_plan;
    use formation_core::scenarios::{paper_scenario, PaperScenario};
    for which in [PaperScenario::A, PaperScenario::B] {
        let s = paper_scenario(which);
        let plan = plan_formation(
            &ObstacleMap::new(&s.grid),
            &s.formation,
            s.start,
            s.goal,
            &s.options,
        )
        .unwrap();
        let rep = replay_plan(&s.grid, &s.formation, &plan);
        let delta = rep
            .robots
            .iter()
            .map(|r| r.deviation_bound_m)
            .fold(0.0, f64::max);
        let half_chord = 0.5 * s.formation.robots()[0].limits.v_max_mps * s.options.dt_s;
        eprintln!(
            "scenario {}: clearance {:.5} swept {:.5}, separation {:.5} swept {:.5}, delta {delta:.2e}",
            s.name,
            rep.min_obstacle_clearance_m,
            rep.min_swept_obstacle_clearance_m,
            rep.min_separation_m,
            rep.min_swept_separation_m
        );
        assert!(rep.contacts.is_empty() && rep.between_sample_contacts == 0);
        assert_eq!(rep.limit_violations, 0, "{:?}", rep.robots);
        assert!(rep.min_swept_obstacle_clearance_m > 0.0);
        assert!(rep.min_swept_obstacle_clearance_m <= rep.min_obstacle_clearance_m);
        assert!(
            rep.min_swept_obstacle_clearance_m
                >= rep.min_obstacle_clearance_m - half_chord - delta - 1e-12
        );
        assert!(rep.min_swept_separation_m > 0.0);
        assert!(rep.min_swept_separation_m <= rep.min_separation_m);
        assert!(delta > 0.0 && delta < 1e-3);
    }
}
