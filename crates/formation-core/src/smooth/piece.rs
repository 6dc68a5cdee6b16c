//! Path pieces: [`Line`] and [`Arc`], with length, curvature and pose at arc length (DESIGN.md
//! section 6).

use super::clothoid::Clothoid;
use crate::obstacles::ObstacleMap;
use nalgebra::{Point2, Vector2};
use std::f64::consts::FRAC_PI_2;

/// A position and a heading (radians, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position, metres.
    pub position: Point2<f64>,
    /// Heading, radians.
    pub heading_rad: f64,
}

impl Pose {
    /// A pose from coordinates in metres and a heading in radians.
    ///
    /// ```
    /// let p = formation_core::smooth::Pose::new(1.0, 2.0, 0.5);
    /// assert_eq!(p.position.y, 2.0);
    /// assert_eq!(p.heading_rad, 0.5);
    /// ```
    pub fn new(x_m: f64, y_m: f64, heading_rad: f64) -> Self {
        Pose {
            position: Point2::new(x_m, y_m),
            heading_rad,
        }
    }

    /// Unit vector of the heading.
    pub fn direction(&self) -> Vector2<f64> {
        Vector2::new(self.heading_rad.cos(), self.heading_rad.sin())
    }
}

/// A straight piece from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// Start point, metres.
    pub start: Point2<f64>,
    /// End point, metres.
    pub end: Point2<f64>,
}

/// A circular arc: centre, radius, the polar angle of its start around the centre, and a signed
/// sweep (positive: counter-clockwise, a left turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// Centre, metres.
    pub center: Point2<f64>,
    /// Radius, metres (`> 0`).
    pub radius_m: f64,
    /// Polar angle of the start point around the centre, radians.
    pub start_angle_rad: f64,
    /// Signed turn, radians: `> 0` left (counter-clockwise), `< 0` right.
    pub sweep_rad: f64,
}

impl Arc {
    fn turn(&self) -> f64 {
        if self.sweep_rad >= 0.0 {
            1.0
        } else {
            -1.0
        }
    }
}

/// One piece of a smoothed path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    /// A straight piece.
    Line(Line),
    /// A circular arc.
    Arc(Arc),
    /// A clothoid (curvature linear in arc length), from the continuous-curvature smoothing.
    Clothoid(Clothoid),
}

impl Piece {
    /// Length, metres.
    ///
    /// ```
    /// use formation_core::smooth::{Arc, Piece};
    /// let quarter = Piece::Arc(Arc { center: nalgebra::Point2::origin(), radius_m: 2.0,
    ///                                start_angle_rad: 0.0, sweep_rad: -std::f64::consts::FRAC_PI_2 });
    /// assert!((quarter.length_m() - std::f64::consts::PI).abs() < 1e-12);
    /// assert_eq!(quarter.curvature(), -0.5); // a right turn
    /// ```
    pub fn length_m(&self) -> f64 {
        match self {
            Piece::Line(l) => (l.end - l.start).norm(),
            Piece::Arc(a) => a.radius_m * a.sweep_rad.abs(),
            Piece::Clothoid(c) => c.length_m,
        }
    }

    /// Curvature, 1/m: 0 on a line, `+1/r` on a left arc, `-1/r` on a right arc; on a clothoid
    /// the curvature in its middle (see [`Piece::curvature_at`]).
    pub fn curvature(&self) -> f64 {
        match self {
            Piece::Line(_) => 0.0,
            Piece::Arc(a) => a.turn() / a.radius_m,
            Piece::Clothoid(c) => c.curvature_at(0.5 * c.length_m),
        }
    }

    /// Curvature at arc length `s_m` from the start, 1/m.
    pub fn curvature_at(&self, s_m: f64) -> f64 {
        match self {
            Piece::Clothoid(c) => c.curvature_at(s_m),
            _ => self.curvature(),
        }
    }

    /// Curvature at the start and at the end, 1/m.
    pub fn end_curvatures(&self) -> (f64, f64) {
        match self {
            Piece::Clothoid(c) => (c.curvature_start, c.curvature_end()),
            _ => (self.curvature(), self.curvature()),
        }
    }

    /// Largest `|K|` over the piece, 1/m.
    pub fn max_abs_curvature(&self) -> f64 {
        let (a, b) = self.end_curvatures();
        a.abs().max(b.abs())
    }

    /// The part between arc lengths `a` and `b` (`0 <= a < b <= length`), as a piece of the same kind.
    pub fn part(&self, a: f64, b: f64) -> Piece {
        match self {
            Piece::Line(_) => Piece::Line(Line {
                start: self.pose_at(a).position,
                end: self.pose_at(b).position,
            }),
            Piece::Arc(arc) => {
                let sigma = arc.turn();
                Piece::Arc(Arc {
                    start_angle_rad: arc.start_angle_rad + sigma * a / arc.radius_m,
                    sweep_rad: sigma * (b - a) / arc.radius_m,
                    ..*arc
                })
            }
            Piece::Clothoid(c) => Piece::Clothoid(c.part(a, b)),
        }
    }

    /// The pose at arc length `s_m` from the start (clamped to `[0, length]`).
    ///
    /// ```
    /// use formation_core::smooth::{Line, Piece};
    /// use nalgebra::Point2;
    /// let l = Piece::Line(Line { start: Point2::new(0.0, 0.0), end: Point2::new(0.0, 4.0) });
    /// let p = l.pose_at(1.0);
    /// assert_eq!(p.position, Point2::new(0.0, 1.0));
    /// assert!((p.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    /// ```
    pub fn pose_at(&self, s_m: f64) -> Pose {
        let s = s_m.clamp(0.0, self.length_m());
        match self {
            Piece::Line(l) => {
                let d = l.end - l.start;
                let len = d.norm();
                let heading = d.y.atan2(d.x);
                let position = if len > 0.0 {
                    l.start + d * (s / len)
                } else {
                    l.start
                };
                Pose {
                    position,
                    heading_rad: heading,
                }
            }
            Piece::Arc(a) => {
                let angle = a.start_angle_rad + a.turn() * s / a.radius_m;
                Pose {
                    position: a.center + a.radius_m * Vector2::new(angle.cos(), angle.sin()),
                    heading_rad: angle + a.turn() * FRAC_PI_2,
                }
            }
            Piece::Clothoid(c) => c.pose_at(s),
        }
    }

    /// Pose at the start.
    pub fn start_pose(&self) -> Pose {
        self.pose_at(0.0)
    }

    /// Pose at the end.
    pub fn end_pose(&self) -> Pose {
        self.pose_at(self.length_m())
    }

    /// Exact clearance test of the whole piece ([`ObstacleMap::segment_is_free`] or
    /// [`ObstacleMap::arc_is_free`]; a clothoid on covering arcs with a proven deviation bound,
    /// [`Clothoid::offset_is_free`]).
    pub fn is_free(&self, map: &ObstacleMap, clearance_m: f64) -> bool {
        match self {
            Piece::Line(l) => map.segment_is_free(l.start, l.end, clearance_m),
            Piece::Arc(a) => map.arc_is_free(
                a.center,
                a.radius_m,
                a.start_angle_rad,
                a.sweep_rad,
                clearance_m,
            ),
            Piece::Clothoid(c) => c.offset_is_free(map, 0.0, clearance_m, 0.0),
        }
    }
}
