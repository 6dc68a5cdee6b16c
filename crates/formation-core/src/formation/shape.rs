//! Formations: robots with offsets `(p, q)` from the reference point, radii, limits and
//! priorities, and the presets people use (DESIGN.md section 7).

use crate::error::{check_positive, PlanError};
use crate::trajectory::SpeedLimits;

/// One robot of a formation.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Name used in reports (`R1`, `R2`, ...).
    pub name: String,
    /// Nominal offset along the path from the reference point, metres (negative: behind).
    pub p_m: f64,
    /// Nominal offset to the left of the path, metres (negative: right).
    pub q_m: f64,
    /// Radius of the robot's disc, metres.
    pub radius_m: f64,
    /// Speed, turn-rate and acceleration limits.
    pub limits: SpeedLimits,
    /// Priority: lower is planned first and keeps its trajectory where it can.
    pub priority: u32,
}

/// The preset shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Shape {
    /// A V: the leader in front, the others behind on alternating sides (`(-k s, +-k s)`).
    Wedge,
    /// Side by side: the leader in the middle, the others alternating left and right.
    LineAbreast,
    /// One behind the other.
    Column,
    /// A square of side `s` around a virtual reference point ahead of its back row (4 robots).
    Square,
    /// A diamond: leader, two behind on either side, one at the back (4 robots).
    Diamond,
}

impl Shape {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Wedge => "wedge",
            Shape::LineAbreast => "line",
            Shape::Column => "column",
            Shape::Square => "square",
            Shape::Diamond => "diamond",
        }
    }

    /// Parses a name ([`Shape::name`], also `line_abreast`).
    ///
    /// ```
    /// use formation_core::formation::Shape;
    /// assert_eq!(Shape::parse("wedge"), Some(Shape::Wedge));
    /// assert_eq!(Shape::parse("blob"), None);
    /// ```
    pub fn parse(name: &str) -> Option<Shape> {
        Some(match name {
            "wedge" => Shape::Wedge,
            "line" | "line_abreast" => Shape::LineAbreast,
            "column" => Shape::Column,
            "square" => Shape::Square,
            "diamond" => Shape::Diamond,
            _ => return None,
        })
    }

    /// Nominal offsets `(p, q)` of `n` robots with spacing `s`.
    fn offsets(self, n: usize, s: f64) -> Vec<(f64, f64)> {
        let side = |k: usize| if k % 2 == 1 { 1.0 } else { -1.0 };
        (0..n)
            .map(|i| match self {
                Shape::Wedge => {
                    let row = i.div_ceil(2) as f64;
                    (-row * s, if i == 0 { 0.0 } else { side(i) * row * s })
                }
                Shape::LineAbreast => {
                    let col = i.div_ceil(2) as f64;
                    (0.0, if i == 0 { 0.0 } else { side(i) * col * s })
                }
                Shape::Column => (-(i as f64) * s, 0.0),
                Shape::Square => {
                    let (row, col) = (i / 2, i % 2);
                    (-(row as f64) * s, if col == 0 { s / 2.0 } else { -s / 2.0 })
                }
                Shape::Diamond => match i {
                    0 => (0.0, 0.0),
                    1 => (-s, s),
                    2 => (-s, -s),
                    _ => (-2.0 * s * (i as f64 - 2.0), 0.0),
                },
            })
            .collect()
    }
}

/// A formation: robots and their nominal offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    robots: Vec<RobotSpec>,
    shape_name: String,
}

impl Formation {
    /// A formation of arbitrary robots; `shape_name` labels its nominal shape in reports.
    ///
    /// Errors: [`PlanError::EmptyFormation`]; [`PlanError::InvalidParameter`] for a non-finite
    /// offset or a radius or limit that is not finite and positive; [`PlanError::RobotsOverlap`]
    /// when two robots' discs overlap at their nominal offsets.
    pub fn new(robots: Vec<RobotSpec>, shape_name: &str) -> Result<Self, PlanError> {
        if robots.is_empty() {
            return Err(PlanError::EmptyFormation);
        }
        for r in &robots {
            for (name, v) in [("p_m", r.p_m), ("q_m", r.q_m)] {
                if !v.is_finite() {
                    return Err(PlanError::InvalidParameter {
                        name,
                        value: v,
                        expected: "finite",
                    });
                }
            }
            check_positive("radius_m", r.radius_m)?;
            r.limits.validate()?;
        }
        for (i, a) in robots.iter().enumerate() {
            for b in &robots[i + 1..] {
                let d = (a.p_m - b.p_m).hypot(a.q_m - b.q_m);
                if d < a.radius_m + b.radius_m {
                    return Err(PlanError::RobotsOverlap {
                        first: a.name.clone(),
                        second: b.name.clone(),
                        distance_m: d,
                        needed_m: a.radius_m + b.radius_m,
                    });
                }
            }
        }
        Ok(Formation {
            robots,
            shape_name: shape_name.to_string(),
        })
    }

    /// `n` identical robots in a preset shape with spacing `spacing_m`, named `R1`..`Rn` with
    /// priorities in that order.
    ///
    /// ```
    /// use formation_core::formation::{Formation, Shape};
    /// use formation_core::trajectory::SpeedLimits;
    /// let f = Formation::preset(Shape::Wedge, 3, 1.0, 0.2, SpeedLimits::default()).unwrap();
    /// let q: Vec<f64> = f.robots().iter().map(|r| r.q_m).collect();
    /// assert_eq!(q, vec![0.0, 1.0, -1.0]); // R2 left, R3 right
    /// assert_eq!(f.robots()[1].p_m, -1.0);
    /// assert!(Formation::preset(Shape::Wedge, 3, 0.2, 0.2, SpeedLimits::default()).is_err()); // overlap
    /// ```
    pub fn preset(
        shape: Shape,
        n: usize,
        spacing_m: f64,
        robot_radius_m: f64,
        limits: SpeedLimits,
    ) -> Result<Self, PlanError> {
        if n == 0 {
            return Err(PlanError::EmptyFormation);
        }
        check_positive("spacing_m", spacing_m)?;
        check_positive("robot_radius_m", robot_radius_m)?;
        let robots = shape
            .offsets(n, spacing_m)
            .into_iter()
            .enumerate()
            .map(|(i, (p, q))| RobotSpec {
                name: format!("R{}", i + 1),
                p_m: p,
                q_m: q,
                radius_m: robot_radius_m,
                limits,
                priority: i as u32,
            })
            .collect();
        Formation::new(robots, shape.name())
    }

    /// The robots, in the order given.
    pub fn robots(&self) -> &[RobotSpec] {
        &self.robots
    }

    /// The label of the nominal shape.
    pub fn shape_name(&self) -> &str {
        &self.shape_name
    }

    /// Largest `|q|` over the robots, metres.
    pub fn max_abs_q_m(&self) -> f64 {
        self.robots.iter().map(|r| r.q_m.abs()).fold(0.0, f64::max)
    }

    /// Largest robot radius, metres.
    pub fn max_radius_m(&self) -> f64 {
        self.robots.iter().map(|r| r.radius_m).fold(0.0, f64::max)
    }

    /// Robot indices in priority order (ties by index).
    pub fn priority_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.robots.len()).collect();
        order.sort_by_key(|&i| (self.robots[i].priority, i));
        order
    }
}
