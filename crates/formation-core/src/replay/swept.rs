//! Motion between two samples, as the replay bounds it (the derivation is in the module doc of
//! [`super`]): every position of the step lies within [`deviation_bound_m`] of the linear
//! interpolation of its two samples at the same time.

use crate::trajectory::SpeedLimits;

/// The largest acceleration `|p''|` of a robot's centre that its limits allow, m/s^2:
/// `p'' = v' T + v theta' N`, so `|p''| <= sqrt(a_max^2 + (v_max omega_max)^2)`.
pub(super) fn acceleration_bound_mps2(limits: &SpeedLimits) -> f64 {
    limits
        .a_max_mps2
        .hypot(limits.v_max_mps * limits.omega_max_radps)
}

/// `A h^2 / 8`: how far a motion with `|p''| <= A` strays within a step of `h` seconds from the
/// linear interpolation of its end samples (in space and time at once).
pub(super) fn deviation_bound_m(acceleration_bound_mps2: f64, h_s: f64) -> f64 {
    acceleration_bound_mps2 * h_s * h_s / 8.0
}

/// The smallest distance over `tau` in `[0, 1]` between two points moving linearly, given their
/// difference `d0` at `tau = 0` and `d1` at `tau = 1`, and the `tau` where it is reached: the
/// relative motion `d0 + tau (d1 - d0)` makes the squared distance a quadratic in `tau`.
pub(super) fn closest_approach(d0: (f64, f64), d1: (f64, f64)) -> (f64, f64) {
    let e = (d1.0 - d0.0, d1.1 - d0.1);
    let ee = e.0 * e.0 + e.1 * e.1;
    let tau = if ee > 0.0 {
        (-(d0.0 * e.0 + d0.1 * e.1) / ee).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((d0.0 + tau * e.0).hypot(d0.1 + tau * e.1), tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_approach_of_crossing_and_parallel_motions() {
        // Crossing through the origin half-way.
        let (d, tau) = closest_approach((-1.0, 1.0), (1.0, -1.0));
        assert!(d.abs() < 1e-15 && (tau - 0.5).abs() < 1e-15);
        // Parallel: the distance never changes.
        let (d, _) = closest_approach((0.0, 2.0), (0.0, 2.0));
        assert_eq!(d, 2.0);
        // Receding: the start is closest.
        let (d, tau) = closest_approach((1.0, 0.0), (3.0, 0.0));
        assert_eq!((d, tau), (1.0, 0.0));
        // Passing by at 0.5 beside.
        let (d, tau) = closest_approach((-2.0, 0.5), (2.0, 0.5));
        assert!((d - 0.5).abs() < 1e-15 && (tau - 0.5).abs() < 1e-15);
    }

    #[test]
    fn deviation_bound_of_the_paper_limits() {
        let lim = SpeedLimits {
            v_max_mps: 0.5,
            omega_max_radps: 1.5,
            a_max_mps2: 0.5,
        };
        let a = acceleration_bound_mps2(&lim);
        assert!((a - 0.8125f64.sqrt()).abs() < 1e-15);
        assert!((deviation_bound_m(a, 0.05) - 0.8125f64.sqrt() * 0.0025 / 8.0).abs() < 1e-18);
    }
}
