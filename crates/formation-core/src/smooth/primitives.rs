//! The smoothing primitives of Algorithm 2 (DESIGN.md section 5): the Case-1 arc + line (start pose
//! fixed, end heading free) and the four CSC Dubins words (both poses fixed). Closed forms: no
//! iteration, no allocation.

use super::piece::{Arc, Line, Pose};
use nalgebra::{Point2, Vector2};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Direction of a turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Turn {
    /// Counter-clockwise (`sigma = +1`).
    Left,
    /// Clockwise (`sigma = -1`).
    Right,
}

impl Turn {
    /// `+1` for left, `-1` for right.
    pub fn sigma(self) -> f64 {
        match self {
            Turn::Left => 1.0,
            Turn::Right => -1.0,
        }
    }
}

/// `x mod 2 pi` in `[0, 2 pi)`, with values within rounding (1e-12 of a turn) of 0 or `2 pi`
/// snapped to 0: a turn that is zero up to rounding is no turn, not a full circle or a sliver.
pub(crate) fn mod_2pi(x: f64) -> f64 {
    let m = x.rem_euclid(TAU);
    if m >= TAU * (1.0 - 1e-12) || m <= TAU * 1e-12 {
        0.0
    } else {
        m
    }
}

fn left_normal(theta: f64) -> Vector2<f64> {
    Vector2::new(-theta.sin(), theta.cos())
}

/// A Case-1 path: an arc from the start pose, then the tangent line to the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case1Path {
    /// The turn.
    pub arc: Arc,
    /// The straight part, from the arc's end to the target.
    pub line: Line,
    /// Heading on the line and at the target, radians.
    pub exit_heading_rad: f64,
}

impl Case1Path {
    /// Total length `r phi + L`, metres.
    pub fn length_m(&self) -> f64 {
        self.arc.radius_m * self.arc.sweep_rad.abs() + (self.line.end - self.line.start).norm()
    }
}

/// The Case-1 primitive: from `start` turn on a circle of radius `radius_m` in direction `turn`,
/// then go straight to `target`. `None` when the target lies inside the turning circle (or the
/// radius is not finite and positive).
///
/// ```
/// use formation_core::smooth::{case1, Pose, Turn};
/// use nalgebra::Point2;
/// // Heading +x from the origin, target straight up at (1, 11): a left quarter turn of radius 1
/// // to (1, 1), then 10 m north.
/// let p = case1(Pose::new(0.0, 0.0, 0.0), 1.0, Point2::new(1.0, 11.0), Turn::Left).unwrap();
/// assert!((p.length_m() - (std::f64::consts::FRAC_PI_2 + 10.0)).abs() < 1e-12);
/// assert!((p.exit_heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// assert!(case1(Pose::new(0.0, 0.0, 0.0), 1.0, Point2::new(0.0, 1.5), Turn::Left).is_none());
/// ```
pub fn case1(start: Pose, radius_m: f64, target: Point2<f64>, turn: Turn) -> Option<Case1Path> {
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return None;
    }
    let (r, sigma, theta0) = (radius_m, turn.sigma(), start.heading_rad);
    let (sin0, cos0) = theta0.sin_cos();
    let k = case1_kernel(
        start.position.x,
        start.position.y,
        cos0,
        sin0,
        r,
        sigma,
        target.x,
        target.y,
    )?;
    let center = Point2::new(k.center_x, k.center_y);
    let psi0 = theta0 - sigma * FRAC_PI_2;
    let phi = k.sweep_rad;
    // The arc ends at angle psi0 + sigma * phi, which is the tangent angle up to rounding; the
    // line starts where the arc really ends so the path is continuous.
    let arc = Arc {
        center,
        radius_m: r,
        start_angle_rad: psi0,
        sweep_rad: sigma * phi,
    };
    let arc_end_angle = psi0 + sigma * phi;
    let arc_end = center + r * Vector2::new(arc_end_angle.cos(), arc_end_angle.sin());
    Some(Case1Path {
        arc,
        line: Line {
            start: arc_end,
            end: target,
        },
        exit_heading_rad: arc_end_angle + sigma * FRAC_PI_2,
    })
}

/// What [`case1_kernel`] computes for one turn direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Case1Kernel {
    /// Centre of the turning circle.
    pub center_x: f64,
    /// Centre of the turning circle.
    pub center_y: f64,
    /// Unsigned sweep of the arc, `[0, 2 pi)`, turns within rounding of a full circle snapped to 0.
    pub sweep_rad: f64,
    /// Length of the tangent line from the arc's end to the target.
    pub line_m: f64,
}

impl Case1Kernel {
    /// `r phi + L`.
    #[inline]
    pub fn length_m(&self, r: f64) -> f64 {
        r * self.sweep_rad + self.line_m
    }
}

/// The one Case-1 closed form (DESIGN.md section 5), used by [`case1`] (smoothing) and by the
/// search heuristic, so the two cannot drift apart. From `(px, py)` heading along the unit vector
/// `(tx, ty)`, turn `sigma` (`+1` left, `-1` right) on radius `r` toward `(gx, gy)`: centre
/// `C = P + sigma r (-ty, tx)`, `D = |G - C|`, `alpha = acos(r / D)`, sweep
/// `phi = mod_2pi(sigma * angle(P - C -> G - C) - alpha)`, line `sqrt(D^2 - r^2)`. `None` when the
/// target is inside the circle (`D < r`) or an input is NaN. The sweep goes through [`mod_2pi`], so a
/// turn that rounds to just below `2 pi` is no turn (it once added a full circle to the heuristic).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn case1_kernel(
    px: f64,
    py: f64,
    tx: f64,
    ty: f64,
    r: f64,
    sigma: f64,
    gx: f64,
    gy: f64,
) -> Option<Case1Kernel> {
    let (cx, cy) = (px - sigma * r * ty, py + sigma * r * tx);
    let (wx, wy) = (gx - cx, gy - cy);
    let d2 = wx * wx + wy * wy;
    let d = d2.sqrt();
    if d.is_nan() || d < r {
        return None;
    }
    let (ux, uy) = (px - cx, py - cy);
    let ang = (ux * wy - uy * wx).atan2(ux * wx + uy * wy);
    let alpha = (r / d).min(1.0).acos();
    Some(Case1Kernel {
        center_x: cx,
        center_y: cy,
        sweep_rad: mod_2pi(sigma * ang - alpha),
        line_m: (d2 - r * r).max(0.0).sqrt(),
    })
}

/// The shorter of the two Case-1 options, both turns tried.
///
/// ```
/// use formation_core::smooth::{case1_shortest, Pose, Turn};
/// let p = case1_shortest(Pose::new(0.0, 0.0, 0.0), 1.0, nalgebra::Point2::new(3.0, -4.0)).unwrap();
/// assert!(p.arc.sweep_rad < 0.0); // the target is to the right
/// ```
pub fn case1_shortest(start: Pose, radius_m: f64, target: Point2<f64>) -> Option<Case1Path> {
    let l = case1(start, radius_m, target, Turn::Left);
    let r = case1(start, radius_m, target, Turn::Right);
    match (l, r) {
        (Some(a), Some(b)) => Some(if b.length_m() < a.length_m() { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The four curve-straight-curve Dubins words.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CscWord {
    /// Left, straight, left.
    Lsl,
    /// Right, straight, right.
    Rsr,
    /// Left, straight, right.
    Lsr,
    /// Right, straight, left.
    Rsl,
}

impl CscWord {
    /// All four, in a fixed order.
    pub const ALL: [CscWord; 4] = [CscWord::Lsl, CscWord::Rsr, CscWord::Lsr, CscWord::Rsl];

    /// The first and last turns.
    pub fn turns(self) -> (Turn, Turn) {
        match self {
            CscWord::Lsl => (Turn::Left, Turn::Left),
            CscWord::Rsr => (Turn::Right, Turn::Right),
            CscWord::Lsr => (Turn::Left, Turn::Right),
            CscWord::Rsl => (Turn::Right, Turn::Left),
        }
    }
}

/// A CSC Dubins path: arc, line, arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CscPath {
    /// Which word.
    pub word: CscWord,
    /// First turn, from the start pose.
    pub first: Arc,
    /// The straight part.
    pub line: Line,
    /// Last turn, into the goal pose.
    pub second: Arc,
}

impl CscPath {
    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.first.radius_m * (self.first.sweep_rad.abs() + self.second.sweep_rad.abs())
            + (self.line.end - self.line.start).norm()
    }
}

/// One CSC word from `start` to `goal` with radius `radius_m`; `None` when the word does not exist
/// (the mixed words need the circles at least `2r` apart) or the radius is not finite and positive.
///
/// ```
/// use formation_core::smooth::{csc, CscWord, Pose};
/// // Straight ahead: LSL with no turning is the straight line.
/// let p = csc(Pose::new(0.0, 0.0, 0.0), Pose::new(5.0, 0.0, 0.0), 1.0, CscWord::Lsl).unwrap();
/// assert!((p.length_m() - 5.0).abs() < 1e-12);
/// ```
pub fn csc(start: Pose, goal: Pose, radius_m: f64, word: CscWord) -> Option<CscPath> {
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return None;
    }
    let r = radius_m;
    let (t1, t2) = word.turns();
    let (s1, s2) = (t1.sigma(), t2.sigma());
    let c1 = start.position + s1 * r * left_normal(start.heading_rad);
    let c2 = goal.position + s2 * r * left_normal(goal.heading_rad);
    let v = c2 - c1;
    let d = v.norm();
    let psi = if s1 == s2 {
        if d > 0.0 {
            v.y.atan2(v.x)
        } else {
            start.heading_rad
        }
    } else {
        if d.is_nan() || d < 2.0 * r {
            return None;
        }
        // Inner tangent: C2 - C1 = L t(psi) - 2 sigma1 r n(psi), so |C2 - C1|^2 = L^2 + 4 r^2.
        let l = (d * d - 4.0 * r * r).max(0.0).sqrt();
        v.y.atan2(v.x) + s1 * (2.0 * r).atan2(l)
    };
    let sweep1 = s1 * mod_2pi(s1 * (psi - start.heading_rad));
    let sweep2 = s2 * mod_2pi(s2 * (goal.heading_rad - psi));
    let first = Arc {
        center: c1,
        radius_m: r,
        start_angle_rad: start.heading_rad - s1 * FRAC_PI_2,
        sweep_rad: sweep1,
    };
    let second_start_angle = psi - s2 * FRAC_PI_2;
    let second = Arc {
        center: c2,
        radius_m: r,
        start_angle_rad: second_start_angle,
        sweep_rad: sweep2,
    };
    let a1 = first.start_angle_rad + sweep1;
    let p1 = c1 + r * Vector2::new(a1.cos(), a1.sin());
    let p2 = c2 + r * Vector2::new(second_start_angle.cos(), second_start_angle.sin());
    Some(CscPath {
        word,
        first,
        line: Line { start: p1, end: p2 },
        second,
    })
}

/// The start-goal geometry shared by the four CSC lengths, in units of the radius (the normalized
/// form of Shkel and Lumelsky: distance `d`, and the headings `alpha`, `beta` relative to the
/// start-goal direction).
#[derive(Debug, Clone, Copy)]
struct CscFrame {
    d: f64,
    alpha: f64,
    beta: f64,
    sa: f64,
    ca: f64,
    sb: f64,
    cb: f64,
    c_ab: f64,
}

impl CscFrame {
    fn new(start: Pose, goal: Pose, r: f64) -> Self {
        let v = goal.position - start.position;
        let theta = if v.x == 0.0 && v.y == 0.0 {
            0.0
        } else {
            v.y.atan2(v.x)
        };
        let alpha = mod_2pi(start.heading_rad - theta);
        let beta = mod_2pi(goal.heading_rad - theta);
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        CscFrame {
            d: v.norm() / r,
            alpha,
            beta,
            sa,
            ca,
            sb,
            cb,
            c_ab: ca * cb + sa * sb,
        }
    }

    /// Length of one word in radius units: first turn + straight + last turn.
    fn length(&self, word: CscWord) -> Option<f64> {
        let CscFrame {
            d,
            alpha,
            beta,
            sa,
            ca,
            sb,
            cb,
            c_ab,
        } = *self;
        let (t, p, q) = match word {
            CscWord::Lsl => {
                let p2 = 2.0 + d * d - 2.0 * c_ab + 2.0 * d * (sa - sb);
                let tmp = (cb - ca).atan2(d + sa - sb);
                (
                    mod_2pi(tmp - alpha),
                    p2.max(0.0).sqrt(),
                    mod_2pi(beta - tmp),
                )
            }
            CscWord::Rsr => {
                let p2 = 2.0 + d * d - 2.0 * c_ab + 2.0 * d * (sb - sa);
                let tmp = (ca - cb).atan2(d - sa + sb);
                (
                    mod_2pi(alpha - tmp),
                    p2.max(0.0).sqrt(),
                    mod_2pi(tmp - beta),
                )
            }
            CscWord::Lsr => {
                let p2 = -2.0 + d * d + 2.0 * c_ab + 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                // atan2(y, x) - atan2(-2, p) as one atan2 (only its value mod 2 pi is used).
                let (y, x) = (-ca - cb, d + sa + sb);
                let tmp = (y * p + 2.0 * x).atan2(x * p - 2.0 * y);
                (mod_2pi(tmp - alpha), p, mod_2pi(tmp - beta))
            }
            CscWord::Rsl => {
                let p2 = -2.0 + d * d + 2.0 * c_ab - 2.0 * d * (sa + sb);
                if p2 < 0.0 {
                    return None;
                }
                let p = p2.sqrt();
                // atan2(y, x) - atan2(2, p) as one atan2.
                let (y, x) = (ca + cb, d - sa - sb);
                let tmp = (y * p - 2.0 * x).atan2(x * p + 2.0 * y);
                (mod_2pi(alpha - tmp), p, mod_2pi(beta - tmp))
            }
        };
        Some(t + p + q)
    }
}

/// Lengths of the four CSC words (in [`CscWord::ALL`] order), metres; `None` where a word does not
/// exist. One shared frame, one `atan2` per word: cheaper than building the paths.
///
/// ```
/// use formation_core::smooth::{csc, csc_lengths, CscWord, Pose};
/// let (a, b) = (Pose::new(0.0, 0.0, 0.3), Pose::new(4.0, -2.0, 2.0));
/// let lengths = csc_lengths(a, b, 1.5);
/// for (i, w) in CscWord::ALL.iter().enumerate() {
///     let built = csc(a, b, 1.5, *w).map(|p| p.length_m());
///     match (lengths[i], built) {
///         (Some(x), Some(y)) => assert!((x - y).abs() < 1e-9),
///         (x, y) => assert_eq!(x.is_some(), y.is_some()),
///     }
/// }
/// ```
pub fn csc_lengths(start: Pose, goal: Pose, radius_m: f64) -> [Option<f64>; 4] {
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return [None; 4];
    }
    let frame = CscFrame::new(start, goal, radius_m);
    CscWord::ALL.map(|w| frame.length(w).map(|l| l * radius_m))
}

/// The shortest of the four CSC words, built; `None` only for a radius that is not finite and
/// positive.
///
/// ```
/// use formation_core::smooth::{csc_shortest, CscWord, Pose};
/// let p = csc_shortest(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, 10.0, std::f64::consts::PI), 1.0).unwrap();
/// assert_eq!(p.word, CscWord::Lsl);
/// ```
pub fn csc_shortest(start: Pose, goal: Pose, radius_m: f64) -> Option<CscPath> {
    let lengths = csc_lengths(start, goal, radius_m);
    let mut best: Option<(f64, CscWord)> = None;
    for (l, w) in lengths.iter().zip(CscWord::ALL) {
        if let Some(l) = *l {
            if best.is_none_or(|(b, _)| l < b) {
                best = Some((l, w));
            }
        }
    }
    csc(start, goal, radius_m, best?.1)
}
