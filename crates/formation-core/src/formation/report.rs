//! The planner's own checks and the report of a finished formation plan: its limit check by
//! finite differences at the sample step, and the sequence of shapes it takes (DESIGN.md
//! section 8).

#[cfg(test)]
use super::planner::RobotSample;
use super::profile::OffsetProfile;
use super::shape::{Formation, RobotSpec};
use super::track::RobotState;
use crate::error::PlanError;
use crate::trajectory::SpeedLimits;

/// The planner's own check of a robot's samples against its limits, by finite differences at the
/// sample step (the quantities a controller running at that step would command): a plan that
/// would exceed a limit is an error, never returned. [`LimitCheck`] over the samples in order
/// (what the sampling runs as it goes).
#[cfg(test)]
pub(super) fn check_limits(
    r: &RobotSpec,
    samples: &[RobotSample],
    dt: f64,
) -> Result<(), PlanError> {
    let mut check = LimitCheck::new(r, dt);
    for w in samples.windows(2) {
        check.step(&w[0].state, &w[1].state, w[1].t_s);
    }
    check.result(r)
}

/// The limit check of [`check_limits`] one sample step at a time, so that the sampling can run
/// it on each new sample while the previous one is still at hand (no second pass over the
/// samples): [`LimitCheck::step`] with each pair of consecutive states in order, then
/// [`LimitCheck::result`]. Keeps the first limit exceeded (later steps are not looked at).
///
/// Each step after the first is first tested without a square root or a division, on the
/// squared length `n` of the step (against `(v dt)^2`), the heading change times `1 / dt`,
/// and for the acceleration `(n - n')^2 <= (a dt^2)^2 (n + n')` with the last step's `n'` (as
/// `|sqrt n - sqrt n'| = |n - n'| / (sqrt n + sqrt n') <= |n - n'| / sqrt(n + n')`), each
/// against the tolerance less a margin (`1e-9` of it, and for the acceleration `1e-9 v_tol / dt`
/// more) that is many orders of magnitude above the rounding these forms can differ by from the
/// finite differences (a few units of `2^-53` of the speeds and rates). A step that passes so
/// passes the exact test; any other step (or a NaN) takes the exact test, by the finite
/// differences themselves with the same values as the plain check (the last step's speed from
/// its two positions bit for bit). So the outcome and any error are the plain check's.
#[derive(Debug, Clone, Copy)]
pub(super) struct LimitCheck {
    dt: f64,
    /// `1 / dt`.
    inv_dt: f64,
    /// The robot's limits.
    limits: SpeedLimits,
    /// The tolerances once per robot, not three per sample (the same values).
    v_tol: f64,
    omega_tol: f64,
    a_tol: f64,
    /// Whether the quick tests are on (their bounds positive and finite).
    quick: bool,
    /// The quick tests' bounds: the tolerances less the margins, for the speed as
    /// `(v dt)^2`, for the acceleration as `(a dt^2)^2`.
    v_dt_squared: f64,
    omega_quick: f64,
    a_dt2_squared: f64,
    /// The last step's first position and its squared length, if any.
    last: Option<(nalgebra::Point2<f64>, f64)>,
    /// The first limit exceeded: what, the value, the limit and the time of the later sample.
    exceeded: Option<(&'static str, f64, f64, f64)>,
}

impl LimitCheck {
    /// A check of robot `r`'s limits at sample step `dt`.
    pub(super) fn new(r: &RobotSpec, dt: f64) -> Self {
        let tolerance = |limit: f64| limit * (1.0 + 1e-6) + 1e-9;
        let lim = &r.limits;
        let (v_tol, omega_tol, a_tol) = (
            tolerance(lim.v_max_mps),
            tolerance(lim.omega_max_radps),
            tolerance(lim.a_max_mps2),
        );
        let inv_dt = 1.0 / dt;
        const MARGIN: f64 = 1e-9;
        let v_quick = v_tol * (1.0 - MARGIN);
        let omega_quick = omega_tol * (1.0 - MARGIN);
        let a_quick = a_tol * (1.0 - MARGIN) - MARGIN * v_tol * inv_dt;
        let (v_dt, a_dt2) = (v_quick * dt, a_quick * dt * dt);
        let (v_dt_squared, a_dt2_squared) = (v_dt * v_dt, a_dt2 * a_dt2);
        let positive = |x: f64| x > 0.0 && x.is_finite();
        LimitCheck {
            dt,
            inv_dt,
            limits: *lim,
            v_tol,
            omega_tol,
            a_tol,
            quick: positive(inv_dt)
                && positive(v_dt)
                && positive(omega_quick)
                && positive(a_dt2)
                && positive(v_dt_squared)
                && positive(a_dt2_squared),
            v_dt_squared,
            omega_quick,
            a_dt2_squared,
            last: None,
            exceeded: None,
        }
    }

    /// The step from state `a` to the next sample's state `b` (at time `t_b`).
    #[inline]
    pub(super) fn step(&mut self, a: &RobotState, b: &RobotState, t_b: f64) {
        if self.exceeded.is_some() {
            return;
        }
        let d = b.position - a.position;
        let n = d.x * d.x + d.y * d.y;
        let raw = b.heading_rad - a.heading_rad;
        // `&`, not `&&`: one branch for the tests (all false for NaN).
        let passed = match self.last {
            Some((_, last_n)) => {
                let dn = n - last_n;
                self.quick
                    & (n <= self.v_dt_squared)
                    & (raw.abs() <= std::f64::consts::PI)
                    & (raw.abs() * self.inv_dt <= self.omega_quick)
                    & (dn * dn <= self.a_dt2_squared * (n + last_n))
            }
            None => false,
        };
        if !passed {
            self.exact_step(a, b, raw, t_b);
        }
        self.last = Some((a.position, n));
    }

    /// [`LimitCheck::step`] by the finite differences themselves.
    #[inline(never)]
    fn exact_step(&mut self, a: &RobotState, b: &RobotState, raw: f64, t_b: f64) {
        let dt = self.dt;
        let speed = (b.position - a.position).norm() / dt;
        // Headings are continuous (no wrap between samples): the remainder only where needed.
        let dtheta = if raw.abs() <= std::f64::consts::PI {
            raw
        } else {
            (raw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        // The last step's speed, from its positions as it was computed.
        let accel = self.last.map_or(0.0, |(last_a, _)| {
            (speed - (a.position - last_a).norm() / dt) / dt
        });
        let turn = (dtheta / dt).abs();
        // `|`, not `||`: one branch for the three tests; the first limit exceeded is named.
        if (speed > self.v_tol) | (turn > self.omega_tol) | (accel.abs() > self.a_tol) {
            let lim = &self.limits;
            self.exceeded = Some(if speed > self.v_tol {
                ("speed", speed, lim.v_max_mps, t_b)
            } else if turn > self.omega_tol {
                ("turn rate", turn, lim.omega_max_radps, t_b)
            } else {
                ("acceleration", accel.abs(), lim.a_max_mps2, t_b)
            });
        }
    }

    /// The outcome for robot `r` (the one given to [`LimitCheck::new`]):
    /// [`PlanError::LimitExceeded`] for the first limit a step exceeded.
    pub(super) fn result(&self, r: &RobotSpec) -> Result<(), PlanError> {
        match self.exceeded {
            None => Ok(()),
            Some((what, value, limit, t_s)) => Err(PlanError::LimitExceeded {
                robot: r.name.clone(),
                t_s,
                what,
                value,
                limit,
            }),
        }
    }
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
    // Per robot (ordered profiles only): the stretch of constant offsets `eval_from` found it on
    // last, `(p_until, q_until, p, q)`: up to `d <= p_until` with `d + p <= q_until` the hints
    // stay and the values are these (OffsetProfile::constant_until), so no look-up is needed;
    // and while every robot stays on its stretch the stage is the last one, already counted.
    let mut stretches: Vec<Option<(f64, f64, f64, f64)>> = vec![None; hints.len()];
    let mut d = 0.0;
    while d <= total + chunk {
        // Every robot still on its stretch (after the first stage): the step would change
        // nothing (no look-up, the stage already counted), on to the next one.
        if !shapes.is_empty()
            && stretches.iter().all(|x| {
                matches!(*x, Some((p_until, q_until, pv, _)) if d <= p_until && d + pv <= q_until)
            })
        {
            d += chunk;
            continue;
        }
        let (mut nominal, mut column, mut narrow) = (true, true, true);
        // (Always before the first stage: also with no robots.)
        let mut moved = shapes.is_empty();
        for (((i, r), (p_hint, q_hint)), stretch) in robots
            .iter()
            .enumerate()
            .zip(&mut hints)
            .zip(&mut stretches)
        {
            let qv = match *stretch {
                Some((p_until, q_until, pv, qv)) if d <= p_until && d + pv <= q_until => qv,
                _ => {
                    moved = true;
                    if ordered[i] {
                        let pv = p[i].eval_from(d, p_hint).0;
                        let x = d + pv;
                        let qv = q[i].eval_from(x, q_hint).0;
                        *stretch = p[i]
                            .constant_until(*p_hint, d)
                            .zip(q[i].constant_until(*q_hint, x))
                            .map(|(p_until, q_until)| (p_until, q_until, pv, qv));
                        qv
                    } else {
                        q[i].eval(d + p[i].eval(d).0).0
                    }
                }
            };
            nominal &= (qv - r.q_m).abs() < 1e-9;
            column &= qv.abs() < 1e-9;
            narrow &= qv.abs() <= r.q_m.abs() + 1e-9;
        }
        // Every robot at the offsets of the last step: its stage, already counted.
        if moved {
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
        }
        d += chunk;
    }
    without_squeezed_narrow(&shapes)
}

/// `shapes` without the narrow stages next to a column (a robot squeezed out on its way into
/// or out of the column, not a constriction of its own), repeats merged.
fn without_squeezed_narrow(shapes: &[ShapeStage]) -> Vec<ShapeStage> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    /// Samples at `dt` from positions and headings.
    fn samples(dt: f64, at: &[(f64, f64, f64)]) -> Vec<RobotSample> {
        at.iter()
            .enumerate()
            .map(|(k, &(x, y, h))| RobotSample {
                t_s: k as f64 * dt,
                state: RobotState {
                    position: Point2::new(x, y),
                    heading_rad: h,
                    v_mps: 0.0,
                    omega_radps: 0.0,
                    curvature: 0.0,
                    s_m: 0.0,
                    p_m: 0.0,
                    q_m: 0.0,
                },
            })
            .collect()
    }

    /// The check by finite differences as it ran before the quick tests: every step by
    /// divisions.
    fn plain_check(r: &RobotSpec, samples: &[RobotSample], dt: f64) -> Result<(), PlanError> {
        let tolerance = |limit: f64| limit * (1.0 + 1e-6) + 1e-9;
        let lim = &r.limits;
        let mut last_speed: Option<f64> = None;
        for w in samples.windows(2) {
            let (a, b) = (&w[0].state, &w[1].state);
            let speed = (b.position - a.position).norm() / dt;
            let raw = b.heading_rad - a.heading_rad;
            let dtheta = if raw.abs() <= std::f64::consts::PI {
                raw
            } else {
                (raw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI
            };
            let accel = last_speed.map_or(0.0, |v| (speed - v) / dt);
            last_speed = Some(speed);
            let turn = (dtheta / dt).abs();
            let (what, value, limit) = if speed > tolerance(lim.v_max_mps) {
                ("speed", speed, lim.v_max_mps)
            } else if turn > tolerance(lim.omega_max_radps) {
                ("turn rate", turn, lim.omega_max_radps)
            } else if accel.abs() > tolerance(lim.a_max_mps2) {
                ("acceleration", accel.abs(), lim.a_max_mps2)
            } else {
                continue;
            };
            return Err(PlanError::LimitExceeded {
                robot: r.name.clone(),
                t_s: w[1].t_s,
                what,
                value,
                limit,
            });
        }
        Ok(())
    }

    /// The quick tests change nothing: on random motions whose speed, acceleration or turn
    /// rate now and then runs at its tolerance to within `1e-11` (on both sides), at rest,
    /// through heading wraps, with NaNs, and at odd sample steps, the check gives the plain
    /// check's outcome and error exactly.
    #[test]
    fn quick_tests_give_the_plain_outcome() {
        let mut u = crate::test_rng::unit_lcg(77);
        let mut outcomes = std::collections::HashMap::new();
        for case in 0..4000 {
            // Which limit runs at its tolerance now and then (3: none), and how often.
            let kind = case % 4;
            let edge = [0.002, 0.02, 0.2][(case / 4) % 3];
            let limits = SpeedLimits {
                v_max_mps: 0.2 + 2.0 * u(),
                omega_max_radps: 0.5 + 2.0 * u(),
                // Room for the speed to jump to its tolerance where that is tested.
                a_max_mps2: if kind == 0 { 1e3 } else { 0.1 + u() },
            };
            let r = RobotSpec {
                name: "R".into(),
                p_m: 0.0,
                q_m: 0.0,
                radius_m: 0.2,
                limits,
                priority: 0,
            };
            let dt = [0.05, 0.1, 0.02, 1.0 / 3.0][(case / 12) % 4];
            let tol = |limit: f64| limit * (1.0 + 1e-6) + 1e-9;
            let (v_tol, a_tol, omega_tol) = (
                tol(limits.v_max_mps),
                tol(limits.a_max_mps2).min(1.0),
                tol(limits.omega_max_radps),
            );
            let sign = |u: f64| if u < 0.5 { 1.0 } else { -1.0 };
            let at_edge = |x: f64, u: f64| x * (1.0 + (2.0 * u - 1.0) * 1e-11);
            let (mut x, mut y, mut heading, mut v) =
                (500.0 * u(), -300.0 * u(), 6.0 * u() - 3.0, 0.0);
            let mut at = vec![(x, y, heading)];
            for k in 0..80 {
                let a = if kind == 1 && u() < edge {
                    sign(u()) * at_edge(a_tol, u())
                } else {
                    (2.0 * u() - 1.0) * 0.9 * a_tol
                };
                v = if kind == 0 && u() < edge {
                    at_edge(v_tol, u())
                } else if k % 37 == 36 && kind == 0 {
                    0.0
                } else {
                    (v + a * dt).clamp(0.0, 0.9 * v_tol)
                };
                let omega = if kind == 2 && u() < edge {
                    sign(u()) * at_edge(omega_tol, u())
                } else {
                    (2.0 * u() - 1.0) * 0.9 * omega_tol
                };
                heading += omega * dt;
                // Headings near +-pi wrap now and then (the check takes the remainder).
                if u() < 0.05 {
                    heading -= std::f64::consts::TAU * heading.signum();
                }
                x += v * dt * heading.cos();
                y += v * dt * heading.sin();
                let nan = case % 50 == 7 && k == 30;
                at.push((if nan { f64::NAN } else { x }, y, heading));
            }
            let samples = samples(dt, &at);
            let want = plain_check(&r, &samples, dt);
            let got = check_limits(&r, &samples, dt);
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "case {case}");
            let what = match want {
                Err(PlanError::LimitExceeded { what, .. }) => what,
                _ => "none",
            };
            *outcomes.entry((kind, what)).or_insert(0) += 1;
        }
        // Each limit was exceeded, and missed, by its tolerance, often.
        for (kind, what) in [(0, "speed"), (1, "acceleration"), (2, "turn rate")] {
            assert!(
                outcomes.get(&(kind, what)).copied().unwrap_or(0) > 100,
                "{outcomes:?}"
            );
            assert!(
                outcomes.get(&(kind, "none")).copied().unwrap_or(0) > 100,
                "{outcomes:?}"
            );
        }
    }

    /// The shape sequence is the plain one: every step's stage from the profiles evaluated
    /// from scratch (no hints, no stretches, no steps skipped), counted where it changes, then
    /// the narrow stages between a column and anything squeezed out. Over wedges whose wings
    /// narrow, go to the line and back (also one at a time, and with a robot dropping back),
    /// with long constant stretches between.
    #[test]
    fn shape_sequence_is_the_plain_step_by_step_one() {
        use super::super::profile::{Blend, Transition};
        use super::super::shape::Shape;
        let formation =
            Formation::preset(Shape::Wedge, 3, 0.6, 0.15, crate::scenarios::paper_limits())
                .unwrap();
        let robots = formation.robots();
        let (total, chunk) = (60.0, 0.075);
        let plain = |q: &[OffsetProfile], p: &[OffsetProfile]| {
            let mut shapes: Vec<ShapeStage> = Vec::new();
            let mut d = 0.0;
            while d <= total + chunk {
                let qs: Vec<f64> = (0..robots.len())
                    .map(|i| q[i].eval(d + p[i].eval(d).0).0)
                    .collect();
                let all =
                    |f: &dyn Fn(usize, f64) -> bool| qs.iter().enumerate().all(|(i, &x)| f(i, x));
                let stage = if all(&|i, x| (x - robots[i].q_m).abs() < 1e-9) {
                    Some(ShapeStage::Nominal)
                } else if all(&|_, x| x.abs() < 1e-9) {
                    Some(ShapeStage::Column)
                } else if all(&|i, x| x.abs() <= robots[i].q_m.abs() + 1e-9) {
                    Some(ShapeStage::Narrow)
                } else {
                    None
                };
                if let Some(stage) = stage {
                    if shapes.last() != Some(&stage) {
                        shapes.push(stage);
                    }
                }
                d += chunk;
            }
            // The squeezed stages dropped as the code does (not what this test is about).
            without_squeezed_narrow(&shapes)
        };
        let profile = |base: f64, steps: &[(f64, f64, f64)]| {
            let mut x = OffsetProfile::constant(base, Blend::Cubic);
            for &(start, end, to) in steps {
                x.push(Transition { start, end, to });
            }
            x
        };
        let mut checked = 0;
        for (k, wing) in [
            vec![(5.0, 7.0, 0.0), (20.0, 22.0, 1.0)],
            vec![(5.0, 6.0, 0.5), (6.0, 8.0, 0.0), (30.0, 33.0, 1.0)],
            vec![
                (10.0, 12.5, 0.2),
                (40.0, 41.0, 1.0),
                (41.0, 42.0, 0.0),
                (50.0, 51.0, 1.0),
            ],
            vec![],
        ]
        .iter()
        .enumerate()
        {
            let q: Vec<OffsetProfile> = robots
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let steps: Vec<(f64, f64, f64)> = wing
                        .iter()
                        .map(|&(a, b, f)| (a + i as f64, b + i as f64, f * r.q_m))
                        .collect();
                    profile(r.q_m, if r.q_m == 0.0 { &[] } else { &steps })
                })
                .collect();
            let p: Vec<OffsetProfile> = robots
                .iter()
                .map(|r| {
                    let back = if k % 2 == 1 && r.p_m != 0.0 {
                        vec![(8.0, 10.0, r.p_m - 0.4), (25.0, 27.0, r.p_m)]
                    } else {
                        vec![]
                    };
                    profile(r.p_m, &back)
                })
                .collect();
            let got = shape_sequence(&formation, &q, &p, total, chunk);
            assert_eq!(got, plain(&q, &p), "case {k}");
            checked += got.len();
        }
        assert!(checked > 6);
    }

    /// The check passes motion within the limits (also a heading wrapping past pi) and names
    /// the first limit a step exceeds, at that step, by its finite difference.
    #[test]
    fn limit_check_names_the_first_limit_exceeded() {
        let r = RobotSpec {
            name: "R1".into(),
            p_m: 0.0,
            q_m: 0.0,
            radius_m: 0.2,
            limits: SpeedLimits {
                v_max_mps: 1.0,
                omega_max_radps: 2.0,
                a_max_mps2: 0.5,
            },
            priority: 0,
        };
        let dt = 0.1;
        // 0.5 m/s, then 0.54 m/s (0.4 m/s^2), turning at 1.5 rad/s across the wrap at pi.
        let pi = std::f64::consts::PI;
        let ok = samples(
            dt,
            &[
                (0.0, 0.0, pi - 0.1),
                (0.05, 0.0, pi + 0.05 - std::f64::consts::TAU),
                (0.104, 0.0, pi + 0.2 - std::f64::consts::TAU),
            ],
        );
        assert!(check_limits(&r, &ok, dt).is_ok());
        let fail = |at: &[(f64, f64, f64)]| match check_limits(&r, &samples(dt, at), dt) {
            Err(PlanError::LimitExceeded {
                what, t_s, value, ..
            }) => (what, (t_s / dt).round() as usize, value),
            other => panic!("{other:?}"),
        };
        // Too fast (and too sharp a turn: speed is named first).
        let (what, k, value) = fail(&[(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.2, 0.0, 0.5)]);
        assert_eq!((what, k), ("speed", 2));
        assert!((value - 1.5).abs() < 1e-9);
        let (what, k, value) = fail(&[(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.1, 0.0, 0.25)]);
        assert_eq!((what, k), ("turn rate", 2));
        assert!((value - 2.5).abs() < 1e-9);
        // 0.5 m/s to 0.6 m/s in 0.1 s: 1 m/s^2.
        let (what, k, value) = fail(&[(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.11, 0.0, 0.0)]);
        assert_eq!((what, k), ("acceleration", 2));
        assert!((value - 1.0).abs() < 1e-9);
    }
}
