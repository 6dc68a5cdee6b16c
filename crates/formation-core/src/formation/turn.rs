//! Turn on the spot at the start (DESIGN.md section 8; a decision where the design is silent).
//!
//! A start heading that points away from the way the route must leave (a formation facing a wall
//! with its way out behind it) can leave no plan along that heading: the reference has to turn
//! round ahead of the start, and the followers behind the start stand in the way of its return
//! leg. There the planner plans the route with a free start heading (the heading of the path's
//! first leg) and puts a turn on the spot in front of it: the whole formation, in that plan's
//! start configuration, rotates rigidly about the reference point from the given heading to the
//! plan's. Three phases, all robots together:
//! 1. each robot turns in place to the tangent of its circle about the reference point;
//! 2. every robot drives its circle at one common angular rate (the reference robot, on the
//!    centre, turns in place at that rate): a rigid rotation, so every pairwise distance stays
//!    that of the plan's first sample, which the plan has checked;
//! 3. each robot turns in place to its heading at the plan's start.
//!
//! Every phase follows the cycloidal law `S(u) = u - sin(2 pi u) / (2 pi)` over `u = t / T`:
//! rate zero at both ends (speeds and turn rates stay continuous), peak rate `2 a / T` for an
//! angle `a`, peak angular acceleration `2 pi a / T^2`. `T` is the shortest that keeps every
//! robot at most [`LIMIT_SHARE`] of its turn rate, speed (`rho |a| S' / T` on a circle of radius
//! `rho`) and tangential acceleration (`rho |a| S'' / T^2`); the centripetal part `v omega` is
//! then within the `v_max omega_max` every limit check allows. The phases' total is rounded up
//! to whole sample steps by slowing all three alike.
//!
//! The centre: the reference point first (the route then starts where it was asked to). Where
//! that fails (the formation's rear, on the largest circle about the front robot, would swing
//! through an obstacle: a formation parked facing a wall with its way out behind it), the planner
//! turns the formation about its centre, the mean of the robots' nominal positions at the start,
//! by half a turn, then a quarter turn either way; the reference point then moves on its own
//! circle about that centre to a turned start, from which the route is planned with the turned
//! heading (planner.rs, the last attempt). Both are rigid rotations about a fixed point; the
//! code here takes any centre.
//!
//! Collision: each robot's circle arc (with its radius plus the margin) is tested exactly
//! ([`ObstacleMap::arc_is_free`]); its positions in phases 1 and 3 are the arc's ends. The
//! shorter way round is tried first, then the longer.

use super::planner::RobotSample;
use super::shape::Formation;
use super::track::RobotState;
use crate::obstacles::ObstacleMap;
use nalgebra::{Point2, Rotation2, Vector2};
use std::f64::consts::{PI, TAU};

/// The share of each limit (turn rate, speed, acceleration) the turn uses: the planner's and the
/// replay's finite-difference checks then pass with room for their rounding.
pub(super) const LIMIT_SHARE: f64 = 0.9;

/// A robot this close to the reference point (metres) turns on the spot with it.
const ON_CENTRE_M: f64 = 1e-9;

/// Angle difference in `(-pi, pi]`.
fn wrapped(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// The cycloidal law: `S(u)`, `S'(u)` (over `u` in `[0, 1]`).
fn cycloid(u: f64) -> (f64, f64) {
    let u = u.clamp(0.0, 1.0);
    (u - (TAU * u).sin() / TAU, 1.0 - (TAU * u).cos())
}

/// One robot's part of the turn.
struct RobotTurn {
    /// Its position after the turn (the plan's first sample) relative to the centre.
    offset: Vector2<f64>,
    /// Its circle's radius, metres.
    rho: f64,
    /// Heading at the plan's first sample (continuous with the plan's samples).
    heading_end: f64,
    /// Phase 1's and phase 3's turns in place, radians.
    turn_in: f64,
    turn_out: f64,
    first: RobotState,
}

/// Prepends a turn on the spot from `heading_rad` to `samples`' start configuration (module docs)
/// about `centre`, with the sample step `dt_s`; returns its duration in seconds, or `None` when
/// no robot's circle arc is free either way round (the samples are then untouched).
#[allow(clippy::too_many_arguments)]
pub(super) fn prepend_start_turn(
    map: &ObstacleMap,
    formation: &Formation,
    samples: &mut [Vec<RobotSample>],
    centre: Point2<f64>,
    heading_rad: f64,
    reference_heading_rad: f64,
    margin_m: f64,
    dt_s: f64,
) -> Option<f64> {
    let robots = formation.robots();
    if samples.len() != robots.len() || samples.iter().any(|s| s.is_empty()) {
        return None;
    }
    let short = wrapped(reference_heading_rad - heading_rad);
    if short == 0.0 {
        return None;
    }
    let long = short - TAU.copysign(short);
    let sweep = [short, long].into_iter().find(|&sweep| {
        robots.iter().zip(samples.iter()).all(|(r, s)| {
            let offset = s[0].state.position - centre;
            let rho = offset.norm();
            rho < ON_CENTRE_M || {
                let start_angle = offset.y.atan2(offset.x) - sweep;
                map.arc_is_free(centre, rho, start_angle, sweep, r.radius_m + margin_m)
            }
        })
    })?;

    let sigma = sweep.signum();
    let turns: Vec<RobotTurn> = samples
        .iter()
        .map(|s| {
            let first = s[0].state;
            let offset = first.position - centre;
            let rho = offset.norm();
            let heading_end = first.heading_rad;
            let (turn_in, turn_out) = if rho < ON_CENTRE_M {
                (0.0, 0.0)
            } else {
                // The tangent of the circle in the direction of travel, after and before.
                let tangent_end = offset.y.atan2(offset.x) + sigma * PI / 2.0;
                let turn_out = wrapped(heading_end - tangent_end);
                let heading_start = heading_end - sweep;
                let turn_in = wrapped(tangent_end - sweep - heading_start);
                (turn_in, turn_out)
            };
            RobotTurn {
                offset,
                rho,
                heading_end,
                turn_in,
                turn_out,
                first,
            }
        })
        .collect();

    // Each phase's shortest duration over every robot (module docs).
    let mut t = [0.0_f64; 3];
    for (r, turn) in robots.iter().zip(&turns) {
        let lim = &r.limits;
        let omega = LIMIT_SHARE * lim.omega_max_radps;
        let (v, a) = (LIMIT_SHARE * lim.v_max_mps, LIMIT_SHARE * lim.a_max_mps2);
        t[0] = t[0].max(2.0 * turn.turn_in.abs() / omega);
        t[2] = t[2].max(2.0 * turn.turn_out.abs() / omega);
        let arc = turn.rho * sweep.abs();
        t[1] = t[1]
            .max(2.0 * sweep.abs() / omega)
            .max(2.0 * arc / v)
            .max((TAU * arc / a).sqrt());
    }
    let total = t[0] + t[1] + t[2];
    let steps = (total / dt_s).ceil();
    if !(steps.is_finite() && steps >= 1.0) {
        return None;
    }
    let scale = steps * dt_s / total;
    let t = t.map(|x| x * scale);
    let steps = steps as usize;
    let duration = steps as f64 * dt_s;

    for (s, turn) in samples.iter_mut().zip(&turns) {
        let mut out = Vec::with_capacity(steps + s.len());
        for k in 0..steps {
            let time = k as f64 * dt_s;
            out.push(RobotSample {
                t_s: time,
                state: turn.state_at(time, t, sweep),
            });
        }
        for x in s.iter() {
            out.push(RobotSample {
                t_s: x.t_s + duration,
                state: x.state,
            });
        }
        *s = out;
    }
    Some(duration)
}

impl RobotTurn {
    /// The robot's state `time` seconds into the turn with phase durations `t` and rotation
    /// `sweep` (headings continuous, ending at the plan's first heading).
    fn state_at(&self, time: f64, t: [f64; 3], sweep: f64) -> RobotState {
        let heading_before_out = self.heading_end - self.turn_out;
        let heading_at_start = heading_before_out - sweep - self.turn_in;
        let at_rest = |position: Vector2<f64>, heading_rad: f64, omega_radps: f64| RobotState {
            position: Point2::from(position),
            heading_rad,
            v_mps: 0.0,
            omega_radps,
            curvature: 0.0,
            ..self.first
        };
        let rotated = |angle: f64| Rotation2::new(angle) * self.offset;
        let centre = self.first.position.coords - self.offset;
        if time < t[0] {
            let (s, ds) = cycloid(time / t[0]);
            return at_rest(
                centre + rotated(-sweep),
                heading_at_start + self.turn_in * s,
                self.turn_in * ds / t[0],
            );
        }
        let time = time - t[0];
        if time < t[1] {
            let (s, ds) = cycloid(time / t[1]);
            let rate = sweep * ds / t[1];
            let mut state = at_rest(
                centre + rotated(-sweep * (1.0 - s)),
                heading_at_start + self.turn_in + sweep * s,
                rate,
            );
            if self.rho >= ON_CENTRE_M {
                state.v_mps = self.rho * rate.abs();
                state.curvature = sweep.signum() / self.rho;
            }
            return state;
        }
        let time = time - t[1];
        let (s, ds) = cycloid(time / t[2]);
        at_rest(
            self.first.position.coords,
            heading_before_out + self.turn_out * s,
            if t[2] > 0.0 {
                self.turn_out * ds / t[2]
            } else {
                0.0
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::Shape;
    use crate::grid::OccupancyGrid;
    use crate::scenarios::paper_limits;

    const CENTRE: Point2<f64> = Point2::new(10.0, 10.0);

    /// A 20 m x 20 m map of 0.25 m cells with the cells containing `blocked` occupied.
    fn map_with(blocked: &[(f64, f64)]) -> ObstacleMap {
        let mut cells = vec![false; 80 * 80];
        for &(x, y) in blocked {
            cells[(y / 0.25) as usize * 80 + (x / 0.25) as usize] = true;
        }
        ObstacleMap::new(&OccupancyGrid::new(80, 80, 0.25, Point2::origin(), &cells).unwrap())
    }

    /// A diamond (spacing 1 m, radius 0.25 m) at rest in its start configuration around
    /// [`CENTRE`] facing `heading`, one sample per robot.
    fn diamond_at_rest(heading: f64) -> (Formation, Vec<Vec<RobotSample>>) {
        let f = Formation::preset(Shape::Diamond, 4, 1.0, 0.25, paper_limits()).unwrap();
        let t = Vector2::new(heading.cos(), heading.sin());
        let n = Vector2::new(-t.y, t.x);
        let samples = f
            .robots()
            .iter()
            .map(|r| {
                let state = RobotState {
                    position: CENTRE + t * r.p_m + n * r.q_m,
                    heading_rad: heading,
                    v_mps: 0.0,
                    omega_radps: 0.0,
                    curvature: 0.0,
                    s_m: r.p_m,
                    p_m: r.p_m,
                    q_m: r.q_m,
                };
                vec![RobotSample { t_s: 0.0, state }]
            })
            .collect();
        (f, samples)
    }

    fn angle_of(p: Point2<f64>) -> f64 {
        let a = p - CENTRE;
        a.y.atan2(a.x)
    }

    #[test]
    fn a_near_half_turn_is_rigid_within_the_limits_and_ends_at_the_plan_start() {
        let dt = 0.05;
        let (f, mut samples) = diamond_at_rest(0.3);
        let before = samples.clone();
        let map = map_with(&[]);
        let duration = prepend_start_turn(&map, &f, &mut samples, CENTRE, 0.3 - 3.0, 0.3, 0.05, dt)
            .expect("the empty map leaves room for the turn");
        assert!(duration > 0.0 && (duration / dt - (duration / dt).round()).abs() < 1e-9);
        for (s, b) in samples.iter().zip(&before) {
            // The last sample is the plan's first, now after the turn; the first faces the given
            // heading at the rotated place.
            let last = s.last().unwrap();
            assert_eq!(last.state, b[0].state);
            assert!((last.t_s - duration).abs() < 1e-12);
            assert!((s[0].state.heading_rad - (0.3 - 3.0)).abs() < 1e-12);
            let (a, p0) = (b[0].state.position, s[0].state.position);
            assert!(((a - CENTRE).norm() - (p0 - CENTRE).norm()).abs() < 1e-12);
            if (a - CENTRE).norm() > 0.0 {
                assert!((wrapped(angle_of(a) - angle_of(p0)) - 3.0).abs() < 1e-9);
            }
            for w in s.windows(2) {
                let (x, y) = (&w[0].state, &w[1].state);
                let speed = (y.position - x.position).norm() / dt;
                let turn = (y.heading_rad - x.heading_rad).abs() / dt;
                assert!(speed <= 0.5 * LIMIT_SHARE + 1e-9, "speed {speed}");
                assert!(turn <= 1.5 * LIMIT_SHARE + 1e-9, "turn {turn}");
                // The reported speed is that of the motion (to the chord's rounding).
                let mean = 0.5 * (x.v_mps + y.v_mps);
                assert!((speed - mean).abs() < 0.01, "{speed} vs {mean}");
            }
        }
        // Rigid: every pairwise distance stays that of the start configuration.
        for i in 0..4 {
            for j in i + 1..4 {
                let d0 = (before[i][0].state.position - before[j][0].state.position).norm();
                for (a, b) in samples[i].iter().zip(&samples[j]) {
                    let d = (a.state.position - b.state.position).norm();
                    assert!((d - d0).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn a_blocked_short_way_turns_the_long_way_and_a_blocked_circle_not_at_all() {
        let dt = 0.05;
        // From facing +y to facing +x the short way is clockwise, and the rear robot (2 m
        // behind) swings from (10, 8) through (8.59, 8.59) to (8, 10): block that point.
        let on_short_way = (CENTRE.x - 2f64.sqrt(), CENTRE.y - 2f64.sqrt());
        let (f, mut samples) = diamond_at_rest(0.0);
        let rear = f.robots().iter().position(|r| r.p_m < -1.5).unwrap();
        prepend_start_turn(
            &map_with(&[on_short_way]),
            &f,
            &mut samples,
            CENTRE,
            PI / 2.0,
            0.0,
            0.05,
            dt,
        )
        .expect("the long way is free");
        let s = &samples[rear];
        let k = s.iter().position(|x| x.state.v_mps > 0.0).unwrap() + 5;
        // Counter-clockwise: the rear robot's angle about the centre grows.
        assert!(wrapped(angle_of(s[k].state.position) - angle_of(s[0].state.position)) > 0.0);
        // Blocked both ways: the long way passes (11.41, 11.41).
        let on_long_way = (CENTRE.x + 2f64.sqrt(), CENTRE.y + 2f64.sqrt());
        let (_, mut samples) = diamond_at_rest(0.0);
        let before = samples.clone();
        let map = map_with(&[on_short_way, on_long_way]);
        assert!(
            prepend_start_turn(&map, &f, &mut samples, CENTRE, PI / 2.0, 0.0, 0.05, dt).is_none()
        );
        assert_eq!(samples, before);
    }
}
