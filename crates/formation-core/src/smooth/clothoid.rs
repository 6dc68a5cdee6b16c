//! Clothoids (Euler spirals): curvature linear in arc length, `K(s) = K0 + sigma s` (DESIGN.md
//! section 12), their points by the Fresnel integrals, and an exact-in-the-project's-sense
//! clearance test.
//!
//! Points: `P(s) = P0 + integral_0^s (cos theta(u), sin theta(u)) du` with
//! `theta(u) = theta0 + K0 u + sigma u^2 / 2`, the generalised Fresnel integral. It is evaluated by
//! composite 8-point Gauss-Legendre quadrature on sub-intervals over which the phase turns by at
//! most 0.25 rad: the rule is exact for polynomials of degree 15 and the integrand's Taylor
//! remainder over such a sub-interval is below `0.25^16 / 16! < 3e-23` of its length, so the error
//! is at the level of f64 rounding (tested against the Fresnel power series [`fresnel_cs`] to
//! `1e-13`).
//!
//! Collision test (never by sampling): the clothoid is cut into sub-pieces of length `l`; each is
//! replaced by the circular arc from the sub-piece's exact start pose with the sub-piece's middle
//! curvature. The heading of the arc and the clothoid differ by `sigma (u^2 - u l) / 2`, at most
//! `|sigma| l^2 / 8`, so their points differ by at most `|sigma| l^3 / 12` (the integral of the
//! heading difference), and points at lateral offset `q` by at most
//! `|sigma| l^3 / 12 + |q| |sigma| l^2 / 8`. Each arc is tested exactly with the clearance widened
//! by that bound (plus `1e-9` m for rounding): conservative, and exact where the bound is zero.
//! In front of it, a quick accept: a disc around the start or the middle that holds the whole
//! offset curve, clear on the distance transform.

use super::piece::Pose;
use crate::obstacles::ObstacleMap;
use nalgebra::{Point2, Vector2};
use std::f64::consts::FRAC_PI_2;

/// A clothoid piece: start pose, start curvature, sharpness and length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clothoid {
    /// Pose at the start.
    pub start: Pose,
    /// Curvature at the start, 1/m (positive to the left).
    pub curvature_start: f64,
    /// Sharpness `dK/ds`, 1/m^2.
    pub sharpness: f64,
    /// Length, metres (`> 0`).
    pub length_m: f64,
}

pub(crate) const GL_NODES: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
pub(crate) const GL_WEIGHTS: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Largest deviation allowed between a clothoid and its covering arcs, metres.
const COVER_DEVIATION_M: f64 = 0.002;

/// What the exact quick accept of [`Clothoid::offset_is_free`] keeps beyond the disc's radius,
/// metres: more than the covering arcs may give away (twice [`COVER_DEVIATION_M`] and a
/// little; checked per clothoid), so that a clothoid it accepts is one they accept too (the
/// answer is theirs).
const POINT_ACCEPT_MARGIN_M: f64 = 0.01;

/// `integral_0^s (cos, sin)(k0 u + sigma u^2 / 2) du`: the clothoid's displacement in the frame of
/// its start heading.
pub(crate) fn clothoid_displacement(k0: f64, sigma: f64, s: f64) -> Vector2<f64> {
    if s <= 0.0 {
        return Vector2::zeros();
    }
    let phase_change = k0.abs() * s + 0.5 * sigma.abs() * s * s;
    let m = ((phase_change / 0.25).ceil() as usize).clamp(1, 1 << 20);
    let h = s / m as f64;
    let (mut x, mut y) = (0.0, 0.0);
    for j in 0..m {
        let mid = (j as f64 + 0.5) * h;
        for (node, w) in GL_NODES.iter().zip(GL_WEIGHTS) {
            for u in [mid - 0.5 * h * node, mid + 0.5 * h * node] {
                let phi = k0 * u + 0.5 * sigma * u * u;
                x += w * phi.cos();
                y += w * phi.sin();
            }
        }
    }
    Vector2::new(x * 0.5 * h, y * 0.5 * h)
}

/// The Fresnel integrals `C(x) = integral_0^x cos(pi t^2 / 2) dt` and `S(x)` (sine), by their
/// power series; for `|x| <= 2` (a clothoid turning at most `2 pi` from its inflection point) the
/// terms' cancellation costs at most 3 digits, so the error is below `1e-12`.
///
/// ```
/// use formation_core::smooth::fresnel_cs;
/// let (c, s) = fresnel_cs(1.0);
/// assert!((c - 0.779_893_400_376_822_8).abs() < 1e-14);
/// assert!((s - 0.438_259_147_390_354_8).abs() < 1e-14);
/// ```
pub fn fresnel_cs(x: f64) -> (f64, f64) {
    let a = std::f64::consts::PI / 2.0 * x * x;
    // C = sum (-1)^n a^(2n) x / ((2n)! (4n + 1)), S = sum (-1)^n a^(2n+1) x / ((2n+1)! (4n + 3)).
    let (mut c, mut s) = (0.0, 0.0);
    let mut term = x; // a^k x / k!
    for k in 0..200 {
        let kf = k as f64;
        let contribution = term / (2.0 * kf + 1.0);
        let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
        if k % 2 == 0 {
            c += sign * contribution;
        } else {
            s += sign * contribution;
        }
        term *= a / (kf + 1.0);
        if term.abs() < 1e-18 * x.abs().max(1e-300) && k > 4 {
            break;
        }
    }
    (c, s)
}

impl Clothoid {
    /// Curvature at arc length `s_m` from the start, 1/m.
    pub fn curvature_at(&self, s_m: f64) -> f64 {
        self.curvature_start + self.sharpness * s_m.clamp(0.0, self.length_m)
    }

    /// Curvature at the end, 1/m.
    pub fn curvature_end(&self) -> f64 {
        self.curvature_at(self.length_m)
    }

    /// The pose at arc length `s_m` (clamped to `[0, length]`).
    ///
    /// ```
    /// use formation_core::smooth::{Clothoid, Pose};
    /// // From the inflection point with sharpness pi: the point is (C(x), S(x)) with x = s.
    /// let c = Clothoid { start: Pose::new(0.0, 0.0, 0.0), curvature_start: 0.0,
    ///                    sharpness: std::f64::consts::PI, length_m: 1.0 };
    /// let p = c.pose_at(1.0);
    /// let (fc, fs) = formation_core::smooth::fresnel_cs(1.0);
    /// assert!((p.position.x - fc).abs() < 1e-13 && (p.position.y - fs).abs() < 1e-13);
    /// assert!((p.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    /// ```
    pub fn pose_at(&self, s_m: f64) -> Pose {
        let s = s_m.clamp(0.0, self.length_m);
        self.pose_at_displacement(
            s,
            clothoid_displacement(self.curvature_start, self.sharpness, s),
        )
    }

    /// [`pose_at`](Self::pose_at) at `s_m` (in `[0, length]`) given the displacement there,
    /// `clothoid_displacement(curvature_start, sharpness, s_m)`, known already: the same values.
    pub(crate) fn pose_at_displacement(&self, s_m: f64, d: Vector2<f64>) -> Pose {
        let s = s_m;
        let (sn, cs) = self.start.heading_rad.sin_cos();
        Pose {
            position: self.start.position + Vector2::new(cs * d.x - sn * d.y, sn * d.x + cs * d.y),
            heading_rad: self.start.heading_rad
                + self.curvature_start * s
                + 0.5 * self.sharpness * s * s,
        }
    }

    /// [`pose_at`](Self::pose_at) from a known point at `s_anchor_m` (`<= s_m`): its position
    /// and the `(sin, cos)` of its heading. The quadrature then covers `s - s_anchor` only; at
    /// `s_anchor_m = 0` with the start pose the values are `pose_at`'s bit for bit.
    pub(crate) fn pose_from(
        &self,
        s_anchor_m: f64,
        anchor: Point2<f64>,
        (sn, cs): (f64, f64),
        s_m: f64,
    ) -> Pose {
        let s = s_m.clamp(0.0, self.length_m);
        let d = clothoid_displacement(
            self.curvature_at(s_anchor_m),
            self.sharpness,
            s - s_anchor_m,
        );
        Pose {
            position: anchor + Vector2::new(cs * d.x - sn * d.y, sn * d.x + cs * d.y),
            heading_rad: self.start.heading_rad
                + self.curvature_start * s
                + 0.5 * self.sharpness * s * s,
        }
    }

    /// The part between arc lengths `a` and `b` (`0 <= a < b <= length`).
    pub fn part(&self, a: f64, b: f64) -> Clothoid {
        Clothoid {
            start: self.pose_at(a),
            curvature_start: self.curvature_at(a),
            sharpness: self.sharpness,
            length_m: b - a,
        }
    }

    /// Whether a disc of radius `clearance_m` whose centre follows the clothoid's offset curve
    /// at lateral offset `q_m` (to the left) is clear of every occupied cell, tested on covering
    /// arcs with the clearance widened by the proven deviation (module docs). Also `false` where
    /// the offset curve's radius `1 / |K| - sign(K) q` falls below `min_inner_m` (the robot on the
    /// inside would stop).
    pub fn offset_is_free(
        &self,
        map: &ObstacleMap,
        q_m: f64,
        clearance_m: f64,
        min_inner_m: f64,
    ) -> bool {
        // |K| is largest at an end; on the inner side (q and K of one sign) the offset radius is
        // smallest there.
        for k in [self.curvature_start, self.curvature_end()] {
            if q_m * k > 0.0 && 1.0 / k.abs() - q_m.abs() < min_inner_m {
                return false;
            }
        }
        // Quick accept: every point of the offset curve lies within `s + |q|` of the start and
        // within `|s - L / 2| + |q|` of the middle (arc length bounds distance); a disc that
        // wide clear of the cells by the clearance clears the whole sweep.
        if !(self.length_m.is_finite() && q_m.is_finite()) {
            return false;
        }
        if map.disc_is_clear(self.start.position, self.length_m + q_m.abs(), clearance_m) {
            return true;
        }
        let middle = self.pose_at(0.5 * self.length_m).position;
        let reach = 0.5 * self.length_m + q_m.abs();
        if map.disc_is_clear(middle, reach, clearance_m) {
            return true;
        }
        let cover = self.cover(q_m);
        if self.middle_point_accepts(map, middle, q_m, clearance_m, cover) {
            return true;
        }
        self.covering_arcs_are_free(map, q_m, clearance_m, cover)
    }

    /// The covering arcs of [`Clothoid::offset_is_free`] at offset `q_m`: the number of
    /// sub-pieces (short enough for the deviation bound), their length and the deviation
    /// allowance.
    fn cover(&self, q_m: f64) -> (usize, f64, f64) {
        let sigma = self.sharpness.abs();
        let mut n = 1usize;
        loop {
            let l = self.length_m / n as f64;
            let dev = sigma * l * l * l / 12.0 + q_m.abs() * sigma * l * l / 8.0;
            if dev <= COVER_DEVIATION_M || n >= 4096 {
                break;
            }
            n *= 2;
        }
        let l = self.length_m / n as f64;
        let dev = sigma * l * l * l / 12.0 + q_m.abs() * sigma * l * l / 8.0 + 1e-9;
        (n, l, dev)
    }

    /// The exact quick accept of [`Clothoid::offset_is_free`] around `middle` (the pose at half
    /// the length) for the covering arcs `cover` ([`Clothoid::cover`]).
    fn middle_point_accepts(
        &self,
        map: &ObstacleMap,
        middle: Point2<f64>,
        q_m: f64,
        clearance_m: f64,
        (_, l, dev): (usize, f64, f64),
    ) -> bool {
        let sigma = self.sharpness.abs();
        let reach = 0.5 * self.length_m + q_m.abs();
        // The exact distance from the middle point to the squares near it, with a margin beyond
        // what the covering arcs below may give away (twice the deviation, and where a sub-piece
        // may be straight to rounding, its widening, at most `(1e-9 + sigma l^2) (l + |q|)`): a
        // clothoid accepted here is one they accept too. `K` is linear: its values at the
        // sub-pieces' middles lie between the first and the last one's.
        let (k_first, k_last) = (
            self.curvature_at(0.5 * l),
            self.curvature_at(self.length_m - 0.5 * l),
        );
        let straight = !(k_first * k_last > 0.0 && k_first.abs().min(k_last.abs()) * l >= 1e-9);
        let allowance = 2.0 * dev
            + if straight {
                (1e-9 + sigma * l * l) * (l + q_m.abs())
            } else {
                0.0
            };
        // Every sub-arc's offset radius positive (else the covering arcs refuse it).
        let k_max = self.curvature_start.abs().max(self.curvature_end().abs());
        allowance < POINT_ACCEPT_MARGIN_M
            && q_m.abs() * k_max < 1.0
            && map.point_clears(middle, reach + clearance_m + POINT_ACCEPT_MARGIN_M)
    }

    /// The covering arcs' test of [`Clothoid::offset_is_free`] (after its inner-radius check).
    fn covering_arcs_are_free(
        &self,
        map: &ObstacleMap,
        q_m: f64,
        clearance_m: f64,
        (n, l, dev): (usize, f64, f64),
    ) -> bool {
        let sigma = self.sharpness.abs();
        // Each sub-piece's start from the previous one's: the quadrature covers `l` per step, not
        // the whole length up to it (rounding differences are inside the `1e-9` allowance).
        let mut p = self.start;
        let mut sc = p.heading_rad.sin_cos();
        for j in 0..n {
            if j > 0 {
                let s_prev = (j - 1) as f64 * l;
                p = self.pose_from(s_prev, p.position, sc, j as f64 * l);
                sc = p.heading_rad.sin_cos();
            }
            let k = self.curvature_at((j as f64 + 0.5) * l);
            let normal = Vector2::new(-sc.0, sc.1);
            let free = if k.abs() * l < 1e-9 {
                // Straight to rounding: the segment, with the heading change's deviation added.
                let a = p.position + q_m * normal;
                let b = a + l * Vector2::new(sc.1, sc.0);
                let extra = (k.abs() + sigma * l) * l * (l + q_m.abs());
                map.segment_is_free(a, b, clearance_m + dev + extra)
            } else {
                let turn = k.signum();
                let radius = 1.0 / k.abs();
                let center: Point2<f64> = p.position + turn * radius * normal;
                let offset_radius = radius - turn * q_m;
                if offset_radius <= 0.0 {
                    return false;
                }
                map.arc_is_free(
                    center,
                    offset_radius,
                    p.heading_rad - turn * FRAC_PI_2,
                    k * l,
                    clearance_m + dev,
                )
            };
            if !free {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;

    /// The exact quick accept around the middle point never accepts a clothoid (at an offset)
    /// that the covering arcs refuse, and accepts a good share of the ones they accept (random
    /// clothoids of both turns and inflections on a random map, the clearances of the band
    /// tests and the smoothing).
    #[test]
    fn middle_point_accept_implies_the_covering_arcs() {
        let (w, h) = (40, 40);
        let mut rnd = crate::test_rng::unit_lcg(31337);
        let cells: Vec<bool> = (0..w * h).map(|_| rnd() < 0.08).collect();
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let (mut accepted, mut free) = (0, 0);
        for _ in 0..20_000 {
            let c = Clothoid {
                start: Pose::new(2.0 + rnd() * 16.0, 2.0 + rnd() * 16.0, rnd() * 6.3),
                curvature_start: -2.0 + 4.0 * rnd(),
                sharpness: -4.0 + 8.0 * rnd(),
                length_m: 0.05 + rnd() * 1.5,
            };
            let q = if rnd() < 0.3 { 0.0 } else { -0.6 + 1.2 * rnd() };
            let clearance = 0.05 + 0.3 * rnd();
            let cover = c.cover(q);
            let middle = c.pose_at(0.5 * c.length_m).position;
            let quick = c.middle_point_accepts(&map, middle, q, clearance, cover);
            let arcs = c.covering_arcs_are_free(&map, q, clearance, cover);
            assert!(!quick || arcs, "{c:?} q = {q}, clearance = {clearance}");
            accepted += usize::from(quick);
            free += usize::from(arcs);
        }
        assert!(
            accepted * 5 > free,
            "only {accepted} accepts of {free} free clothoids"
        );
    }
}
