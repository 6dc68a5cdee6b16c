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
        // Headings are continuous (no wrap between samples): the remainder only where needed.
        let raw = b.heading_rad - a.heading_rad;
        let dtheta = if raw.abs() <= std::f64::consts::PI {
            raw
        } else {
            (raw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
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

/// A settled shape of a formation along its path (the transitions between them are not named).
///
/// ```
/// use formation_core::formation::ShapeStage;
/// assert_eq!(ShapeStage::Nominal.name("wedge"), "wedge");
/// assert_eq!(ShapeStage::Narrow.name("wedge"), "narrow");
/// assert_eq!(ShapeStage::Column.name("diamond"), "column");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShapeStage {
    /// Every robot at its nominal offsets: the formation's own shape.
    Nominal,
    /// Some robots narrowed towards the reference line (none wider than nominal).
    Narrow,
    /// Every robot on the reference line (`q = 0`).
    Column,
}

impl ShapeStage {
    /// The stage's name: `nominal` (the formation's shape name, e.g. `"wedge"`) for
    /// [`ShapeStage::Nominal`], else `"narrow"` or `"column"`.
    pub fn name<'a>(&self, nominal: &'a str) -> &'a str {
        match self {
            ShapeStage::Nominal => nominal,
            ShapeStage::Narrow => "narrow",
            ShapeStage::Column => "column",
        }
    }
}

/// The stages the formation takes along the reference distance, in order, scanned every
/// `chunk` metres of `d`; a narrowing passed through on the way to a column is part of that
/// transition. Allocates only the (short) result and a hint per robot.
pub(super) fn shape_sequence(
    formation: &Formation,
    q: &[OffsetProfile],
    p: &[OffsetProfile],
    total: f64,
    chunk: f64,
) -> Vec<ShapeStage> {
    let robots = formation.robots();
    let mut shapes: Vec<ShapeStage> = Vec::new();
    // d and d + p(d) only increase: ordered profiles are evaluated from hints (the same values).
    let ordered: Vec<bool> = p
        .iter()
        .zip(q)
        .map(|(p, q)| p.is_ordered() && q.is_ordered())
        .collect();
    let mut hints = vec![(0usize, 0usize); robots.len().min(p.len()).min(q.len())];
    let mut d = 0.0;
    while d <= total + chunk {
        let (mut nominal, mut column, mut narrow) = (true, true, true);
        for ((i, r), (p_hint, q_hint)) in robots.iter().enumerate().zip(&mut hints) {
            let qv = if ordered[i] {
                q[i].eval_from(d + p[i].eval_from(d, p_hint).0, q_hint).0
            } else {
                q[i].eval(d + p[i].eval(d).0).0
            };
            nominal &= (qv - r.q_m).abs() < 1e-9;
            column &= qv.abs() < 1e-9;
            narrow &= qv.abs() <= r.q_m.abs() + 1e-9;
        }
        let stage = if nominal {
            Some(ShapeStage::Nominal)
        } else if column {
            Some(ShapeStage::Column)
        } else if narrow {
            Some(ShapeStage::Narrow)
        } else {
            None // in a transition
        };
        if let Some(stage) = stage {
            if shapes.last() != Some(&stage) {
                shapes.push(stage);
            }
        }
        d += chunk;
    }
    let mut out: Vec<ShapeStage> = Vec::with_capacity(shapes.len());
    for (k, &s) in shapes.iter().enumerate() {
        let squeezed = s == ShapeStage::Narrow
            && k > 0
            && k + 1 < shapes.len()
            && (shapes[k - 1] == ShapeStage::Column || shapes[k + 1] == ShapeStage::Column);
        if !squeezed && out.last() != Some(&s) {
            out.push(s);
        }
    }
    out
}
