//! The replay's own limit check: speed, turn rate and acceleration of one robot from finite
//! differences of its sampled poses. It shares no function with the planner (which has its own
//! check); the tolerances are derived in the module doc of [`super`] so that no motion within
//! the limits between the samples is ever flagged, whatever happens between them.

use super::swept::acceleration_bound_mps2;
use super::RobotReport;
use crate::trajectory::SpeedLimits;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// How exactly the samples are taken to be given: positions to 1 nm, headings to 1 nrad (the
/// planner's samples are evaluated in f64 from closed forms and series good to far better).
pub(super) const POSITION_NOISE_M: f64 = 1e-9;
/// See [`POSITION_NOISE_M`].
pub(super) const HEADING_NOISE_RAD: f64 = 1e-9;
/// Relative slack for f64 rounding of the limits themselves.
const RELATIVE: f64 = 1e-9;

/// Angle difference in `(-pi, pi]`.
fn wrapped(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// One step between two consecutive samples.
#[derive(Clone, Copy)]
struct Step {
    h_s: f64,
    /// Displacement over the step.
    dx: f64,
    dy: f64,
    /// Chord speed `|dp| / h`.
    chord_speed_mps: f64,
    /// Most the mean speed over the step can exceed the chord speed (see the module doc).
    chord_slack_mps: f64,
}

impl Step {
    fn new(a: &(f64, f64, f64, f64), b: &(f64, f64, f64, f64), limits: &SpeedLimits) -> Self {
        let h_s = b.0 - a.0;
        let (dx, dy) = (b.1 - a.1, b.2 - a.2);
        let chord_speed_mps = dx.hypot(dy) / h_s;
        // Headings stay within omega_max h / 2 of the mean heading of the step, so the chord is
        // at least cos(omega_max h / 2) of the arc.
        let half_turn = limits.omega_max_radps * h_s / 2.0;
        let chord_slack_mps = if half_turn < FRAC_PI_2 * 0.99 {
            chord_speed_mps * (1.0 / half_turn.cos() - 1.0)
        } else {
            f64::INFINITY
        };
        Step {
            h_s,
            dx,
            dy,
            chord_speed_mps,
            chord_slack_mps,
        }
    }

    /// How much noise in the positions can change the chord speed.
    fn speed_noise_mps(&self) -> f64 {
        2.0 * POSITION_NOISE_M / self.h_s
    }
}

/// Limits of one robot checked on its `poses` `(t_s, x_m, y_m, theta_rad)`.
pub(super) fn finite_difference_limits(
    poses: &[(f64, f64, f64, f64)],
    limits: &SpeedLimits,
) -> RobotReport {
    let mut rep = RobotReport {
        acceleration_bound_mps2: acceleration_bound_mps2(limits),
        ..RobotReport::default()
    };
    let over = |value: f64, limit: f64, noise: f64| value > limit * (1.0 + RELATIVE) + noise;
    let mut previous: Option<Step> = None;
    for w in poses.windows(2) {
        // A step that does not advance in time (or NaN) has no rates.
        if w[1].0 - w[0].0 <= 0.0 || (w[1].0 - w[0].0).is_nan() {
            previous = None;
            continue;
        }
        let step = Step::new(&w[0], &w[1], limits);
        let speed = step.chord_speed_mps;
        let omega = (wrapped(w[1].3 - w[0].3) / step.h_s).abs();
        rep.max_speed_mps = rep.max_speed_mps.max(speed);
        rep.max_abs_omega_radps = rep.max_abs_omega_radps.max(omega);
        let mut violated = over(speed, limits.v_max_mps, step.speed_noise_mps())
            || over(
                omega,
                limits.omega_max_radps,
                2.0 * HEADING_NOISE_RAD / step.h_s,
            );
        if let Some(p) = previous {
            // Between the midpoints of the two steps.
            let tau = (p.h_s + step.h_s) / 2.0;
            let noise = p.speed_noise_mps() + step.speed_noise_mps();
            let accel = (step.chord_speed_mps - p.chord_speed_mps).abs() / tau;
            let slack = (p.chord_slack_mps + step.chord_slack_mps + noise) / tau;
            // The second divided difference of the positions: a weighted mean of p''.
            let ax = (step.dx / step.h_s - p.dx / p.h_s) / tau;
            let ay = (step.dy / step.h_s - p.dy / p.h_s) / tau;
            let accel_vector = ax.hypot(ay);
            rep.max_abs_accel_mps2 = rep.max_abs_accel_mps2.max(accel);
            rep.max_accel_vector_mps2 = rep.max_accel_vector_mps2.max(accel_vector);
            violated |= over(accel, limits.a_max_mps2, slack)
                || over(accel_vector, rep.acceleration_bound_mps2, noise / tau);
        }
        if violated {
            rep.violations += 1;
        }
        previous = Some(step);
    }
    rep
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> SpeedLimits {
        SpeedLimits {
            v_max_mps: 0.5,
            omega_max_radps: 1.5,
            a_max_mps2: 0.5,
        }
    }

    /// Straight line along x with speed `v(t)`, sampled at 20 Hz for 4 s.
    fn line(v: impl Fn(f64) -> f64) -> Vec<(f64, f64, f64, f64)> {
        let mut x = 0.0;
        let mut out = vec![(0.0, 0.0, 0.0, 0.0)];
        for k in 1..=80 {
            let (t0, t1) = ((k - 1) as f64 * 0.05, k as f64 * 0.05);
            // Simpson's rule: exact for the quadratics used here.
            x += (t1 - t0) / 6.0 * (v(t0) + 4.0 * v((t0 + t1) / 2.0) + v(t1));
            out.push((t1, x, 0.0, 0.0));
        }
        out
    }

    #[test]
    fn motions_at_the_limits_pass_and_beyond_them_fail() {
        let lim = limits();
        // Accelerating at a_max from rest to v_max, then cruising.
        let at_limit = line(|t| (0.5 * t).min(0.5));
        assert_eq!(finite_difference_limits(&at_limit, &lim).violations, 0);
        // 1 % too fast.
        let fast = line(|_| 0.505);
        assert!(finite_difference_limits(&fast, &lim).violations > 0);
        // 5 % too hard an acceleration (the chord slack at 20 Hz is below 3 %).
        let hard = line(|t| (0.525 * t).min(0.5));
        assert!(finite_difference_limits(&hard, &lim).violations > 0);
        // Turning 2 % too fast on the spot.
        let spin: Vec<_> = (0..40)
            .map(|k| (k as f64 * 0.05, 0.0, 0.0, wrapped(1.53 * k as f64 * 0.05)))
            .collect();
        let rep = finite_difference_limits(&spin, &lim);
        assert!(rep.violations > 0 && (rep.max_abs_omega_radps - 1.53).abs() < 1e-9);
    }

    #[test]
    fn wrapped_is_in_the_half_open_interval() {
        for a in [-7.0, -PI, 0.0, PI, 3.0 * PI, 10.0] {
            let w = wrapped(a);
            assert!(w > -PI && w <= PI + 1e-15, "{a} -> {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-12);
        }
    }
}
