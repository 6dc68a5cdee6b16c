//! Continuous-curvature smoothing (DESIGN.md section 12; Fraichard and Scheuer, IEEE T-RO 20(6),
//! 2004): Algorithm 2 with every circular turn replaced by a CC turn, clothoid (curvature `0 ->
//! kappa` at sharpness `sigma`), arc of radius `1 / kappa`, clothoid back to 0. A turn of
//! deflection `|delta| < kappa^2 / sigma` has no arc: two clothoids meeting at
//! `kappa' = sqrt(sigma |delta|)`. The curvature of the whole path is then continuous, with
//! `|K| <= kappa` and `|dK/ds| <= sigma`.
//!
//! The primitives are solved by shooting on the deflection, not by closed forms: CC Case 1 (a CC
//! turn, then the line to the next way-point) finds `delta` where the line from the turn's end
//! along its exit heading passes through the target (a sign change of the cross product, scanned
//! on 64 steps of `2 pi` and bisected to `1e-12`); CC CSC (turn, line, turn to the goal pose) does
//! the same on the first deflection, the second following from the goal heading. Every piece is
//! tested exactly (clothoids on covering arcs with a proven bound, [`super::Clothoid`]).

use super::clothoid::{clothoid_displacement, Clothoid};
use super::piece::{Arc, Line, Piece, Pose};
use super::primitives::mod_2pi;
use super::SmoothStats;
use crate::error::PlanError;
use crate::obstacles::ObstacleMap;
use nalgebra::{Point2, Vector2};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// One CC turn: up to three pieces and the pose at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CcTurn {
    /// Clothoid in, arc (if any), clothoid out; `None` for an absent piece.
    pub pieces: [Option<Piece>; 3],
    /// Pose at the end of the turn.
    pub end: Pose,
    /// Length of the turn, metres.
    pub length_m: f64,
}

fn rotate(v: Vector2<f64>, heading: f64) -> Vector2<f64> {
    let (s, c) = heading.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// The CC turn of signed deflection `delta_rad` from `start` with largest curvature `kappa` and
/// sharpness `sigma` (both `> 0`).
///
/// ```
/// use formation_core::smooth::{cc_turn, Pose};
/// let t = cc_turn(Pose::new(0.0, 0.0, 0.0), std::f64::consts::FRAC_PI_2, 1.0, 1.0);
/// assert!((t.end.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// // Two clothoids of 1 m (0.5 rad each) and an arc of radius 1 over the remaining 0.57 rad.
/// assert!((t.length_m - (2.0 + std::f64::consts::FRAC_PI_2 - 1.0)).abs() < 1e-12);
/// let k: Vec<f64> = t.pieces.iter().flatten().map(|p| p.end_curvatures().1).collect();
/// assert_eq!(k.len(), 3);
/// assert!((k[0] - 1.0).abs() < 1e-12 && k[2].abs() < 1e-12);
/// ```
pub fn cc_turn(start: Pose, delta_rad: f64, kappa: f64, sigma: f64) -> CcTurn {
    let turn = delta_rad.signum();
    let d = delta_rad.abs();
    if d == 0.0 {
        return CcTurn {
            pieces: [None; 3],
            end: start,
            length_m: 0.0,
        };
    }
    let (peak, arc_sweep) = if d >= kappa * kappa / sigma {
        (kappa, d - kappa * kappa / sigma)
    } else {
        ((sigma * d).sqrt(), 0.0)
    };
    let l = peak / sigma;
    let first = Clothoid {
        start,
        curvature_start: 0.0,
        sharpness: turn * sigma,
        length_m: l,
    };
    let p1 = first.pose_at(l);
    let mut pieces = [Some(Piece::Clothoid(first)), None, None];
    let mut at = p1;
    let mut length = 2.0 * l;
    if arc_sweep > 0.0 {
        let r = 1.0 / peak;
        let normal = Vector2::new(-at.heading_rad.sin(), at.heading_rad.cos());
        let arc = Arc {
            center: at.position + turn * r * normal,
            radius_m: r,
            start_angle_rad: at.heading_rad - turn * FRAC_PI_2,
            sweep_rad: turn * arc_sweep,
        };
        let piece = Piece::Arc(arc);
        at = piece.end_pose();
        pieces[1] = Some(piece);
        length += r * arc_sweep;
    }
    let last = Clothoid {
        start: at,
        curvature_start: turn * peak,
        sharpness: -turn * sigma,
        length_m: l,
    };
    // The exit clothoid is the entry one reversed: its end is exact by symmetry of the heading.
    let mut end = last.pose_at(l);
    end.heading_rad = start.heading_rad + delta_rad;
    pieces[2] = Some(Piece::Clothoid(last));
    CcTurn {
        pieces,
        end,
        length_m: length,
    }
}

/// The clothoids' displacements of full-curvature CC turns (peak `kappa`) left and right, which
/// do not depend on the deflection: computed once per primitive instead of at every step of its
/// shooting (the same calls, so the same values bit for bit).
struct TurnShape {
    kappa: f64,
    sigma: f64,
    /// `[left, right]`: (entry clothoid, exit clothoid) displacements.
    full: [(Vector2<f64>, Vector2<f64>); 2],
}

impl TurnShape {
    fn new(kappa: f64, sigma: f64) -> Self {
        let l = kappa / sigma;
        let full = [1.0, -1.0].map(|turn: f64| {
            (
                clothoid_displacement(0.0, turn * sigma, l),
                clothoid_displacement(turn * kappa, -turn * sigma, l),
            )
        });
        TurnShape { kappa, sigma, full }
    }

    /// Displacement of a CC turn of deflection `delta` that starts at the origin heading 0
    /// (cheaper than building it).
    fn displacement(&self, delta: f64) -> Vector2<f64> {
        let (kappa, sigma) = (self.kappa, self.sigma);
        let turn = delta.signum();
        let d = delta.abs();
        if d == 0.0 {
            return Vector2::zeros();
        }
        let full = d >= kappa * kappa / sigma;
        let (peak, sweep) = if full {
            (kappa, d - kappa * kappa / sigma)
        } else {
            ((sigma * d).sqrt(), 0.0)
        };
        let l = peak / sigma;
        let (c_in, c_out) = if full {
            self.full[usize::from(turn < 0.0)]
        } else {
            (
                clothoid_displacement(0.0, turn * sigma, l),
                clothoid_displacement(turn * peak, -turn * sigma, l),
            )
        };
        let h1 = turn * 0.5 * peak * l;
        let mut v = c_in;
        let mut h = h1;
        if sweep > 0.0 {
            let r = 1.0 / peak;
            // Chord of the arc in the frame of its start heading.
            let chord = Vector2::new(r * sweep.sin(), turn * r * (1.0 - sweep.cos()));
            v += rotate(chord, h);
            h += turn * sweep;
        }
        v + rotate(c_out, h)
    }
}

/// Bisects `g` on `[a, b]` where it changes sign.
fn bisect(mut a: f64, mut b: f64, g: impl Fn(f64) -> f64) -> f64 {
    let mut ga = g(a);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        let gm = g(m);
        if (gm < 0.0) == (ga < 0.0) {
            a = m;
            ga = gm;
        } else {
            b = m;
        }
        if (b - a).abs() < 1e-13 {
            break;
        }
    }
    0.5 * (a + b)
}

const SCAN_STEPS: usize = 64;

fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The deflection of the CC Case 1 from `start` to `target` turning `turn` (+1 left, -1 right):
/// the smallest `|delta|` whose exit line passes through the target ahead.
fn cc_case1_delta(
    start: Pose,
    target: Point2<f64>,
    turn: f64,
    kappa: f64,
    sigma: f64,
) -> Option<f64> {
    let shape = TurnShape::new(kappa, sigma);
    let eval = |delta: f64| {
        let h = start.heading_rad + delta;
        let e = start.position + rotate(shape.displacement(delta), start.heading_rad);
        let u = Vector2::new(h.cos(), h.sin());
        let w = target - e;
        (cross(u, w), u.dot(&w), w.norm())
    };
    let (g0, dot0, n0) = eval(0.0);
    if g0.abs() <= 1e-12 * n0.max(1.0) && dot0 > 0.0 {
        return Some(0.0);
    }
    let step = turn * TAU / SCAN_STEPS as f64;
    let mut prev = g0;
    for j in 1..=SCAN_STEPS {
        let delta = step * j as f64;
        let (g, _, _) = eval(delta);
        if (g < 0.0) != (prev < 0.0) {
            let root = bisect(delta - step, delta, |x| eval(x).0);
            let (gr, dot, n) = eval(root);
            if dot > 0.0 && gr.abs() <= 1e-9 * n.max(1.0) {
                return Some(root);
            }
        }
        prev = g;
    }
    None
}

/// CC Case 1: the turn and the line from its end to `target`.
pub fn cc_case1(
    start: Pose,
    target: Point2<f64>,
    left: bool,
    kappa: f64,
    sigma: f64,
) -> Option<(CcTurn, Line)> {
    let turn = if left { 1.0 } else { -1.0 };
    let delta = cc_case1_delta(start, target, turn, kappa, sigma)?;
    let t = cc_turn(start, delta, kappa, sigma);
    Some((
        t,
        Line {
            start: t.end.position,
            end: target,
        },
    ))
}

/// A CC CSC path: turn, line, turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CcCsc {
    /// The first turn.
    pub first: CcTurn,
    /// The line between the turns.
    pub line: Line,
    /// The second turn, ending at the goal pose.
    pub second: CcTurn,
}

impl CcCsc {
    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.first.length_m + (self.line.end - self.line.start).norm() + self.second.length_m
    }
}

/// CC CSC from `start` to `goal` with turn directions `(first, second)` (+1 left, -1 right).
pub fn cc_csc(start: Pose, goal: Pose, turns: (f64, f64), kappa: f64, sigma: f64) -> Option<CcCsc> {
    let total = goal.heading_rad - start.heading_rad;
    let second_of = |d1: f64| {
        let m = mod_2pi(turns.1 * (total - d1));
        turns.1 * m
    };
    let shape = TurnShape::new(kappa, sigma);
    let eval = |d1: f64| {
        let d2 = second_of(d1);
        let h = start.heading_rad + d1;
        let e1 = start.position + rotate(shape.displacement(d1), start.heading_rad);
        let e2 = goal.position - rotate(shape.displacement(d2), h);
        let u = Vector2::new(h.cos(), h.sin());
        let w = e2 - e1;
        (cross(u, w), u.dot(&w), w.norm())
    };
    let step = turns.0 * TAU / SCAN_STEPS as f64;
    let (g0, dot0, n0) = eval(0.0);
    let mut root = None;
    if g0.abs() <= 1e-12 * n0.max(1.0) && dot0 >= 0.0 {
        root = Some(0.0);
    } else {
        let mut prev = g0;
        for j in 1..SCAN_STEPS {
            let d1 = step * j as f64;
            let (g, _, _) = eval(d1);
            if (g < 0.0) != (prev < 0.0) {
                let r = bisect(d1 - step, d1, |x| eval(x).0);
                let (gr, dot, n) = eval(r);
                if dot >= 0.0 && gr.abs() <= 1e-9 * n.max(1.0) {
                    root = Some(r);
                    break;
                }
            }
            prev = g;
        }
    }
    let d1 = root?;
    let first = cc_turn(start, d1, kappa, sigma);
    let d2 = second_of(d1);
    let e2 = goal.position - rotate(shape.displacement(d2), first.end.heading_rad);
    let second = cc_turn(
        Pose {
            position: e2,
            heading_rad: first.end.heading_rad,
        },
        d2,
        kappa,
        sigma,
    );
    Some(CcCsc {
        first,
        line: Line {
            start: first.end.position,
            end: e2,
        },
        second,
    })
}

fn turn_is_free(t: &CcTurn, map: &ObstacleMap, clearance_m: f64) -> bool {
    t.pieces
        .iter()
        .flatten()
        .all(|p| p.is_free(map, clearance_m))
}

fn push_turn(out: &mut Vec<Piece>, t: &CcTurn) {
    out.extend(t.pieces.iter().flatten().copied());
}

fn push_line(out: &mut Vec<Piece>, l: Line) {
    if (l.end - l.start).norm() > 1e-12 {
        out.push(Piece::Line(l));
    }
}

/// Algorithm 2 with CC turns (module docs): way-points in order, a CC Case 1 per pair (the shorter
/// free one of left and right), a CC CSC into `goal_heading_rad` at the last pair when a goal
/// heading is given (else CC Case 1 there too), the radius reduced on collision as in
/// [`super::smooth_waypoints`]. `sharpness_per_m2` is `sigma` at the first radius; it grows as
/// `1 / r^2` when the radius shrinks, so that the whole turn scales with `r`. The pieces go into `out` (cleared
/// first); returns the statistics and the final heading.
///
/// Errors: as [`super::smooth_waypoints`]; [`PlanError::InvalidParameter`] for a sharpness that is
/// not finite and positive.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::smooth::{smooth_waypoints_cc, SmoothOptions};
/// use nalgebra::Point2;
/// let grid = OccupancyGrid::new(20, 20, 1.0, Point2::origin(), &[false; 400]).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let wps = [Point2::new(2.0, 2.0), Point2::new(10.0, 2.0), Point2::new(10.0, 10.0)];
/// let mut pieces = Vec::new();
/// smooth_waypoints_cc(&map, &wps, 0.0, Some(std::f64::consts::FRAC_PI_2), 1.0,
///                     &SmoothOptions::default(), &mut pieces).unwrap();
/// // Continuous curvature: every joint has the same curvature on both sides.
/// for w in pieces.windows(2) {
///     assert!((w[0].end_curvatures().1 - w[1].end_curvatures().0).abs() < 1e-9);
///     assert!((w[0].end_pose().position - w[1].start_pose().position).norm() < 1e-9);
/// }
/// let end = pieces.last().unwrap().end_pose();
/// assert!((end.position - wps[2]).norm() < 1e-9);
/// ```
pub fn smooth_waypoints_cc(
    map: &ObstacleMap,
    waypoints: &[Point2<f64>],
    start_heading_rad: f64,
    goal_heading_rad: Option<f64>,
    sharpness_per_m2: f64,
    opts: &super::SmoothOptions,
    out: &mut Vec<Piece>,
) -> Result<(SmoothStats, f64), PlanError> {
    crate::error::check_positive("sharpness_per_m2", sharpness_per_m2)?;
    // The same input checks as the paper's smoothing (it validates and rejects the same inputs).
    super::algorithm2::check_inputs(
        waypoints,
        start_heading_rad,
        goal_heading_rad.unwrap_or(0.0),
        opts,
    )?;
    out.clear();
    let sigma = sharpness_per_m2;
    let mut stats = SmoothStats {
        min_radius_used_m: f64::INFINITY,
        ..SmoothStats::default()
    };
    let n = waypoints.len();
    let mut pose = Pose {
        position: waypoints[0],
        heading_rad: start_heading_rad,
    };
    for i in 0..n - 1 {
        let target = waypoints[i + 1];
        let to_goal_pose = (i == n - 2).then_some(goal_heading_rad).flatten();
        let mut r = opts.turning_radius_m;
        let mut long_way_fallback: Option<((CcTurn, Line), f64)> = None;
        loop {
            let kappa = 1.0 / r;
            // The turn scales with the radius: a smaller radius with the same sharpness would
            // still need long clothoids.
            let sigma = sigma * (opts.turning_radius_m / r).powi(2);
            let found = match to_goal_pose {
                Some(h) => {
                    let goal = Pose {
                        position: target,
                        heading_rad: h,
                    };
                    let mut best: Option<CcCsc> = None;
                    for turns in [(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)] {
                        if let Some(p) = cc_csc(pose, goal, turns, kappa, sigma) {
                            stats.piece_tests += 1;
                            let free = turn_is_free(&p.first, map, opts.clearance_m)
                                && Piece::Line(p.line).is_free(map, opts.clearance_m)
                                && turn_is_free(&p.second, map, opts.clearance_m);
                            if free && best.is_none_or(|b| p.length_m() < b.length_m()) {
                                best = Some(p);
                            }
                        }
                    }
                    best.map(|p| {
                        push_turn(out, &p.first);
                        push_line(out, p.line);
                        push_turn(out, &p.second);
                        (p.first.length_m + p.second.length_m > 0.0, h)
                    })
                }
                None => {
                    let mut best: Option<(CcTurn, Line, bool)> = None;
                    for left in [true, false] {
                        if let Some((t, l)) = cc_case1(pose, target, left, kappa, sigma) {
                            stats.piece_tests += 1;
                            let len = t.length_m + (l.end - l.start).norm();
                            let free = turn_is_free(&t, map, opts.clearance_m)
                                && Piece::Line(l).is_free(map, opts.clearance_m);
                            if free
                                && best.is_none_or(|(bt, bl, _)| {
                                    len < bt.length_m + (bl.end - bl.start).norm()
                                })
                            {
                                best = Some((t, l, left));
                            }
                        }
                    }
                    // A turn the long way round (more than half a circle: a loop where the other
                    // side turns less) is kept only as a last resort: a smaller radius the short
                    // way is tried first. A formation cannot follow a loop (its robots meet where
                    // the path crosses itself).
                    let long_way = |t: &CcTurn, left: bool| {
                        let turned = t.end.heading_rad - pose.heading_rad;
                        (if left { turned } else { -turned }).rem_euclid(TAU) > PI
                    };
                    match best {
                        Some((t, l, left))
                            if long_way(&t, left) && r > opts.min_turning_radius_m =>
                        {
                            long_way_fallback.get_or_insert(((t, l), r));
                            None
                        }
                        other => other.map(|(t, l, _)| {
                            push_turn(out, &t);
                            push_line(out, l);
                            (t.length_m > 0.0, t.end.heading_rad)
                        }),
                    }
                }
            };
            if let Some((turned, heading)) = found {
                if turned {
                    stats.min_radius_used_m = stats.min_radius_used_m.min(r);
                }
                pose = Pose {
                    position: target,
                    heading_rad: heading,
                };
                break;
            }
            if r <= opts.min_turning_radius_m {
                if let Some(((t, l), r_long)) = long_way_fallback {
                    push_turn(out, &t);
                    push_line(out, l);
                    if t.length_m > 0.0 {
                        stats.min_radius_used_m = stats.min_radius_used_m.min(r_long);
                    }
                    pose = Pose {
                        position: target,
                        heading_rad: t.end.heading_rad,
                    };
                    break;
                }
                return Err(PlanError::SmoothingFailed {
                    pair: i,
                    radius_m: r,
                    what: if to_goal_pose.is_some() {
                        "continuous-curvature turn + line + turn to the goal pose"
                    } else {
                        "continuous-curvature turn + line"
                    },
                });
            }
            r = (r * opts.radius_reduction).max(opts.min_turning_radius_m);
            stats.radius_reductions += 1;
        }
        stats.pairs += 1;
    }
    Ok((stats, pose.heading_rad))
}
