//! Offset profiles: a nominal value changed by smooth transitions (DESIGN.md section 8).
//!
//! A width change over `[x0, x1]` is `v0 + dv b^2 (3 - 2b)` with `b = (x - x0) / (x1 - x0)` (the
//! paper's cubic), or `v0 + dv b^3 (10 - 15b + 6b^2)` (quintic, whose second derivative is
//! continuous, so the robot's turn rate does not step at the ends).

/// The blend of a transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Blend {
    /// `b^2 (3 - 2b)` (the paper's). Default.
    #[default]
    Cubic,
    /// `b^3 (10 - 15b + 6b^2)`.
    Quintic,
}

impl Blend {
    /// Value, first and second derivative of the blend at `b in [0, 1]`.
    fn eval(self, b: f64) -> (f64, f64, f64) {
        match self {
            Blend::Cubic => (b * b * (3.0 - 2.0 * b), 6.0 * b * (1.0 - b), 6.0 - 12.0 * b),
            Blend::Quintic => (
                b * b * b * (10.0 - 15.0 * b + 6.0 * b * b),
                30.0 * b * b * (1.0 - b) * (1.0 - b),
                60.0 * b * (1.0 - b) * (1.0 - 2.0 * b),
            ),
        }
    }

    /// Largest `|d^2 blend / db^2|` (at the ends for the cubic, inside for the quintic).
    pub fn max_second_derivative(self) -> f64 {
        match self {
            Blend::Cubic => 6.0,
            Blend::Quintic => 10.0 / 3.0_f64.sqrt(),
        }
    }

    /// Largest `|d blend / db|`.
    pub fn max_first_derivative(self) -> f64 {
        match self {
            Blend::Cubic => 1.5,
            Blend::Quintic => 1.875,
        }
    }
}

/// Ranges of a profile over an interval ([`OffsetProfile::bounds_on`]): `(lo, hi)` each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProfileBounds {
    /// The value.
    pub value: (f64, f64),
    /// The first derivative.
    pub d1: (f64, f64),
    /// The second derivative.
    pub d2: (f64, f64),
}

/// One change of value over `[start, end]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Where it starts (arc length or reference distance, metres).
    pub start: f64,
    /// Where it ends, `> start`.
    pub end: f64,
    /// Value after it.
    pub to: f64,
}

/// A value over a coordinate: `base`, then each transition in order.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetProfile {
    /// Value before the first transition.
    pub base: f64,
    /// Transitions, sorted and not overlapping.
    pub transitions: Vec<Transition>,
    /// The blend of every transition.
    pub blend: Blend,
}

impl OffsetProfile {
    /// A constant profile.
    pub fn constant(value: f64, blend: Blend) -> Self {
        OffsetProfile {
            base: value,
            transitions: Vec::new(),
            blend,
        }
    }

    /// Appends a transition, moved later if needed so that it starts no earlier than the previous
    /// one ends (overlapping transitions would make the value jump).
    ///
    /// ```
    /// use formation_core::formation::{Blend, OffsetProfile, Transition};
    /// let mut p = OffsetProfile::constant(0.0, Blend::Cubic);
    /// p.push(Transition { start: 0.0, end: 2.0, to: -1.0 });
    /// p.push(Transition { start: 1.0, end: 3.0, to: 0.0 });
    /// assert_eq!(p.transitions[1], Transition { start: 2.0, end: 4.0, to: 0.0 });
    /// ```
    pub fn push(&mut self, t: Transition) {
        let earliest = self.transitions.last().map_or(f64::NEG_INFINITY, |l| l.end);
        let shift = (earliest - t.start).max(0.0);
        self.transitions.push(Transition {
            start: t.start + shift,
            end: t.end + shift,
            to: t.to,
        });
    }

    /// Value, first and second derivative at `x`.
    ///
    /// ```
    /// use formation_core::formation::{Blend, OffsetProfile, Transition};
    /// let mut q = OffsetProfile::constant(1.0, Blend::Cubic);
    /// q.transitions.push(Transition { start: 2.0, end: 4.0, to: 0.0 });
    /// assert_eq!(q.eval(1.0), (1.0, 0.0, 0.0));
    /// assert_eq!(q.eval(3.0).0, 0.5);
    /// assert_eq!(q.eval(9.0).0, 0.0);
    /// ```
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let mut v = self.base;
        for t in &self.transitions {
            if x <= t.start {
                return (v, 0.0, 0.0);
            }
            if x < t.end {
                let len = t.end - t.start;
                let (b0, b1, b2) = self.blend.eval((x - t.start) / len);
                let dv = t.to - v;
                return (v + dv * b0, dv * b1 / len, dv * b2 / (len * len));
            }
            v = t.to;
        }
        (v, 0.0, 0.0)
    }

    /// The smallest and largest value over `[a, b]`: each transition is monotone, so the
    /// extremes are at `a`, `b` or a transition boundary between them.
    pub fn range(&self, a: f64, b: f64) -> (f64, f64) {
        let (va, vb) = (self.eval(a).0, self.eval(b).0);
        let (mut lo, mut hi) = (va.min(vb), va.max(vb));
        for t in &self.transitions {
            for x in [t.start, t.end] {
                if x > a && x < b {
                    let v = self.eval(x).0;
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        (lo, hi)
    }

    /// The value if it is constant over `[a, b]` (no transition overlaps the interval), else
    /// `None`.
    pub(crate) fn constant_on(&self, a: f64, b: f64) -> Option<f64> {
        let mut v = self.base;
        for t in &self.transitions {
            if t.end <= a {
                v = t.to;
            } else if t.start >= b {
                break;
            } else {
                return None;
            }
        }
        Some(v)
    }

    /// The ranges of the value and of its first and second derivatives over `[a, b]`, exact:
    /// each transition's value is monotone, its first derivative has its extreme in the middle
    /// and its second derivative is linear (cubic) or has its extremes at `(3 +- sqrt 3) / 6`
    /// (quintic); at a transition's ends both one-sided derivatives count.
    pub(crate) fn bounds_on(&self, a: f64, b: f64) -> ProfileBounds {
        let mut out = ProfileBounds {
            value: (f64::INFINITY, f64::NEG_INFINITY),
            d1: (f64::INFINITY, f64::NEG_INFINITY),
            d2: (f64::INFINITY, f64::NEG_INFINITY),
        };
        let widen = |r: &mut (f64, f64), x: f64| {
            r.0 = r.0.min(x);
            r.1 = r.1.max(x);
        };
        let mut v = self.base;
        // The constant stretch before each transition (and after the last) is (v, 0, 0).
        let mut flat_from = f64::NEG_INFINITY;
        let constant = |out: &mut ProfileBounds, v: f64, from: f64, to: f64| {
            if from <= b && to >= a {
                widen(&mut out.value, v);
                widen(&mut out.d1, 0.0);
                widen(&mut out.d2, 0.0);
            }
        };
        for t in &self.transitions {
            constant(&mut out, v, flat_from, t.start);
            let len = t.end - t.start;
            let (u, w) = (a.max(t.start), b.min(t.end));
            if u <= w {
                let dv = t.to - v;
                let (b0, b1) = ((u - t.start) / len, (w - t.start) / len);
                let mut betas = [b0, b1, 0.5, 0.5, 0.5];
                if self.blend == Blend::Quintic {
                    let r = 3.0_f64.sqrt() / 6.0;
                    betas[3] = 0.5 - r;
                    betas[4] = 0.5 + r;
                }
                for (k, &beta) in betas.iter().enumerate() {
                    if k >= 2 && !(beta > b0 && beta < b1) {
                        continue;
                    }
                    let (f0, f1, f2) = self.blend.eval(beta);
                    if k < 2 {
                        widen(&mut out.value, v + dv * f0);
                    }
                    widen(&mut out.d1, dv * f1 / len);
                    widen(&mut out.d2, dv * f2 / (len * len));
                }
            }
            v = t.to;
            flat_from = t.end;
        }
        constant(&mut out, v, flat_from, f64::INFINITY);
        out
    }

    /// Whether the value ever differs from `base`.
    pub fn is_constant(&self) -> bool {
        self.transitions.iter().all(|t| t.to == self.base)
    }
}
