//! The loose A* heuristics (DESIGN.md section 3: our definition of the paper's eq. 1, `h = d + c`).

use crate::smooth::primitives::case1_kernel;

/// Which heuristic the loose A* uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Heuristic {
    /// `h = d`, the straight distance to the goal: admissible, so with weight 1 and `k = 1` the
    /// search is exact 8-connected A*.
    Euclidean,
    /// `h = d + c` (the default): `c >= 0` is the extra length of the shorter Case-1 path (arc of
    /// radius `turning_radius_m`, then a tangent line) from the node, entering with the heading of
    /// its parent edge, to the goal. It prefers paths with fewer and gentler turns and is not
    /// admissible, so the result is optimal only "subject to the heuristic" (the paper's words).
    Case1 {
        /// Turning radius of the planning heuristic, in metres (finite, `> 0`).
        turning_radius_m: f64,
    },
}

impl Default for Heuristic {
    fn default() -> Self {
        Heuristic::Case1 {
            turning_radius_m: 1.0,
        }
    }
}

/// Length of the shorter Case-1 path (both turn directions) from `(px, py)` heading along the unit
/// vector `(tx, ty)` to `(gx, gy)` with turning radius `r`; `None` if the goal is inside both
/// turning circles, which only happens when it is the start point itself.
///
/// The closed form is the smoothing's own kernel ([`crate::smooth::primitives::case1_kernel`]),
/// so the heuristic and Algorithm 2 agree on every Case-1 length.
#[inline]
pub(crate) fn case1_length(
    px: f64,
    py: f64,
    tx: f64,
    ty: f64,
    r: f64,
    gx: f64,
    gy: f64,
) -> Option<f64> {
    let left = case1_kernel(px, py, tx, ty, r, 1.0, gx, gy).map(|k| k.length_m(r));
    let right = case1_kernel(px, py, tx, ty, r, -1.0, gx, gy).map(|k| k.length_m(r));
    match (left, right) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_ahead_costs_its_distance() {
        let l = case1_length(0.0, 0.0, 1.0, 0.0, 1.0, 10.0, 0.0).unwrap();
        assert!((l - 10.0).abs() < 1e-12, "{l}");
    }

    #[test]
    fn quarter_turn_then_line() {
        // Goal at (1, 11): left quarter circle of radius 1 to (1, 1) heading +y, then 10 m.
        let l = case1_length(0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 11.0).unwrap();
        assert!(
            (l - (std::f64::consts::FRAC_PI_2 + 10.0)).abs() < 1e-12,
            "{l}"
        );
    }

    #[test]
    fn never_shorter_than_the_straight_distance() {
        let mut seed = 99u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 20.0 - 10.0
        };
        for _ in 0..10_000 {
            let (gx, gy, a, r) = (next(), next(), next(), next().abs() / 2.0 + 0.01);
            if let Some(l) = case1_length(0.0, 0.0, a.cos(), a.sin(), r, gx, gy) {
                assert!(l >= (gx * gx + gy * gy).sqrt() - 1e-9);
            }
        }
    }

    #[test]
    fn agrees_with_the_smoothing_primitive() {
        use crate::smooth::{case1, Pose, Turn};
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 20.0 - 10.0
        };
        let mut compared = 0;
        for _ in 0..20_000 {
            let (px, py, a, gx, gy) = (next(), next(), next(), next(), next());
            let r = next().abs() / 4.0 + 0.05;
            let (s, c) = a.sin_cos();
            let h = case1_length(px, py, c, s, r, gx, gy);
            let pose = Pose::new(px, py, a);
            let g = nalgebra::Point2::new(gx, gy);
            let smooth = [Turn::Left, Turn::Right]
                .iter()
                .filter_map(|&t| case1(pose, r, g, t).map(|p| p.length_m()))
                .reduce(f64::min);
            match (h, smooth) {
                (Some(x), Some(y)) => {
                    assert!((x - y).abs() < 1e-9 * (1.0 + y), "{x} vs {y}");
                    compared += 1;
                }
                (None, None) => {}
                other => panic!("one side has no path: {other:?}"),
            }
        }
        assert!(compared > 19_000, "{compared}");
    }

    #[test]
    fn a_goal_straight_ahead_costs_no_turn_on_the_grid() {
        // The old heuristic's `rem_euclid` turned a sweep of -1e-16 into a full circle: 388 of
        // these grid-aligned cases came out 2 pi r too long.
        let mut cases = 0;
        for heading in 0..8 {
            let a = heading as f64 * std::f64::consts::FRAC_PI_4;
            let (s, c) = a.sin_cos();
            let (ux, uy) = (c.round(), s.round());
            for sx in 0..30 {
                for sy in 0..30 {
                    let (px, py) = (sx as f64 + 0.5, sy as f64 + 0.5);
                    for step in 1..=22 {
                        let (gx, gy) = (px + ux * step as f64, py + uy * step as f64);
                        let d = ((gx - px).powi(2) + (gy - py).powi(2)).sqrt();
                        let l = case1_length(px, py, c, s, 1.0, gx, gy).unwrap();
                        assert!(
                            (l - d).abs() < 1e-9,
                            "heading {a} from ({px}, {py}): {l} vs {d}"
                        );
                        cases += 1;
                    }
                }
            }
        }
        assert_eq!(cases, 8 * 900 * 22);
    }
}
