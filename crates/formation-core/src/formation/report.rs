//! The planner's own checks and the report of a finished formation plan: its limit check by
//! finite differences at the sample step, and the sequence of shapes it takes (DESIGN.md
//! section 8).

use super::planner::RobotSample;
use super::profile::OffsetProfile;
use super::shape::{Formation, RobotSpec};
use crate::error::PlanError;

/// The planner's own check of a robot's samples against its limits, by finite differences at the
/// sample step (the quantities a controller running at that step would command): a plan that
/// would exceed a limit is an error, never returned.
pub(super) fn check_limits(
    r: &RobotSpec,
    samples: &[RobotSample],
    dt: f64,
) -> Result<(), PlanError> {
    let tolerance = |limit: f64| limit * (1.0 + 1e-6) + 1e-9;
    let mut last_speed: Option<f64> = None;
    for w in samples.windows(2) {
        let (a, b) = (&w[0].state, &w[1].state);
        let speed = (b.position - a.position).norm() / dt;
        let dtheta = (b.heading_rad - a.heading_rad + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let accel = last_speed.map_or(0.0, |v| (speed - v) / dt);
        last_speed = Some(speed);
        for (what, value, limit) in [
            ("speed", speed, r.limits.v_max_mps),
            ("turn rate", (dtheta / dt).abs(), r.limits.omega_max_radps),
            ("acceleration", accel.abs(), r.limits.a_max_mps2),
        ] {
            if value > tolerance(limit) {
                return Err(PlanError::LimitExceeded {
                    robot: r.name.clone(),
                    t_s: w[1].t_s,
                    what,
                    value,
                    limit,
                });
            }
        }
    }
    Ok(())
}

/// Names the shapes the formation takes along the reference distance, in order.
pub(super) fn shape_sequence(
    formation: &Formation,
    q: &[OffsetProfile],
    p: &[OffsetProfile],
    total: f64,
    chunk: f64,
) -> Vec<String> {
    let robots = formation.robots();
    let mut shapes: Vec<String> = Vec::new();
    let mut d = 0.0;
    while d <= total + chunk {
        let qs: Vec<f64> = (0..robots.len())
            .map(|i| q[i].eval(d + p[i].eval(d).0).0)
            .collect();
        let name = if qs.iter().zip(robots).all(|(q, r)| (q - r.q_m).abs() < 1e-9) {
            formation.shape_name().to_string()
        } else if qs.iter().all(|q| q.abs() < 1e-9) {
            "column".to_string()
        } else if qs
            .iter()
            .zip(robots)
            .all(|(q, r)| q.abs() <= r.q_m.abs() + 1e-9)
        {
            "narrow".to_string()
        } else {
            "transition".to_string()
        };
        // Report the settled shapes, not the transitions between them.
        if name != "transition" && shapes.last() != Some(&name) {
            shapes.push(name);
        }
        d += chunk;
    }
    // A narrowing that passes through on the way to a column is part of the transition.
    let mut out: Vec<String> = Vec::new();
    for (k, s) in shapes.iter().enumerate() {
        let squeezed = s == "narrow"
            && k > 0
            && k + 1 < shapes.len()
            && (shapes[k - 1] == "column" || shapes[k + 1] == "column");
        if !squeezed && out.last() != Some(s) {
            out.push(s.clone());
        }
    }
    out
}
