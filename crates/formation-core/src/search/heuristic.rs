//! The loose A* heuristics (DESIGN.md section 3: our definition of the paper's eq. 1, `h = d + c`).

use std::f64::consts::TAU;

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
/// Closed form of DESIGN.md section 5: centre `C = P + sigma r (-ty, tx)`, `D = |G - C|`,
/// `alpha = acos(r / D)`, arc angle `phi = mod_2pi(sigma * angle(P - C -> G - C) - alpha)`,
/// length `r phi + sqrt(D^2 - r^2)`.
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
    let mut best: Option<f64> = None;
    for sigma in [1.0_f64, -1.0] {
        let (cx, cy) = (px - sigma * r * ty, py + sigma * r * tx);
        let (wx, wy) = (gx - cx, gy - cy);
        let d2 = wx * wx + wy * wy;
        if d2 < r * r {
            continue;
        }
        let d = d2.sqrt();
        let (ux, uy) = (px - cx, py - cy);
        let ang = (ux * wy - uy * wx).atan2(ux * wx + uy * wy);
        let alpha = (r / d).min(1.0).acos();
        let phi = (sigma * ang - alpha).rem_euclid(TAU);
        // rem_euclid can return TAU itself for a tiny negative input.
        let phi = if phi >= TAU { 0.0 } else { phi };
        let len = r * phi + (d2 - r * r).max(0.0).sqrt();
        best = Some(best.map_or(len, |b: f64| b.min(len)));
    }
    best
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
}
