//! Independent checks of formation plans (the crowded-start and start-facing-a-wall tests).

use formation_core::formation::{Formation, FormationPlan};
use formation_core::grid::OccupancyGrid;
use std::f64::consts::PI;

/// An angle wrapped to `[-pi, pi)`.
pub fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Checks of a formation plan that share no code with the planner; the first problem found.
/// Every robot's disc swept from each sample to the next clears every occupied cell (the parry
/// oracle above), no two robots' discs touch at a sample, speed, turn rate and acceleration by
/// finite differences stay within the limits (1e-6 relative slack), and, with `bounded`, the
/// duration is at most 1.5 x the longest robot path / v_max + 10 s (issue 9's rule).
pub fn check_formation_plan(
    grid: &OccupancyGrid,
    f: &Formation,
    plan: &FormationPlan,
    bounded: bool,
) -> Result<(), String> {
    let robots = f.robots();
    let n = plan.samples[0].len();
    let mut longest: f64 = 0.0;
    for (i, (r, s)) in robots.iter().zip(&plan.samples).enumerate() {
        if s.len() != n {
            return Err(format!("{} has {} samples, R1 {n}", r.name, s.len()));
        }
        let lim = &r.limits;
        let tol = |l: f64| l * (1.0 + 1e-6) + 1e-9;
        let mut last_v: Option<f64> = None;
        let mut length = 0.0;
        for (k, x) in s.iter().enumerate() {
            let a = x.state.position;
            for (j, o) in robots.iter().enumerate().skip(i + 1) {
                let b = plan.samples[j][k].state.position;
                if (a - b).norm() <= r.radius_m + o.radius_m {
                    return Err(format!(
                        "{} and {} touch at t = {:.3} s",
                        r.name, o.name, x.t_s
                    ));
                }
            }
            let Some(y) = s.get(k + 1) else {
                let d = super::oracle_distance(grid, a, a, r.radius_m + 1.0);
                if d <= r.radius_m {
                    return Err(format!("{} ends {d:.4} m from a cell", r.name));
                }
                continue;
            };
            let b = y.state.position;
            // The disc swept from this sample to the next.
            let d = super::oracle_distance(grid, a, b, r.radius_m + 1.0);
            if d <= r.radius_m {
                return Err(format!(
                    "{} at t = {:.3} s ({:.3}, {:.3}) is {d:.4} m from a cell",
                    r.name, x.t_s, a.x, a.y
                ));
            }
            let dt = y.t_s - x.t_s;
            let v = (b - a).norm() / dt;
            length += (b - a).norm();
            let w = wrap(y.state.heading_rad - x.state.heading_rad) / dt;
            if v > tol(lim.v_max_mps) || w.abs() > tol(lim.omega_max_radps) {
                return Err(format!(
                    "{} at t = {:.3} s: v = {v:.4}, omega = {w:.4}",
                    r.name, x.t_s
                ));
            }
            if let Some(v0) = last_v {
                let acc = (v - v0) / dt;
                if acc.abs() > tol(lim.a_max_mps2) {
                    return Err(format!("{} at t = {:.3} s: a = {acc:.4}", r.name, x.t_s));
                }
            }
            last_v = Some(v);
        }
        longest = longest.max(length);
    }
    let bound = 1.5 * longest / robots[0].limits.v_max_mps + 10.0;
    if bounded && plan.duration_s() > bound {
        return Err(format!(
            "duration {:.1} s > bound {bound:.1} s",
            plan.duration_s()
        ));
    }
    Ok(())
}
