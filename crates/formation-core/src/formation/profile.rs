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

/// Ranges of a profile over an interval ([`OffsetProfile::bounds_on_in`]): `(lo, hi)` each.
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
                return self.inside(t, v, x);
            }
            v = t.to;
        }
        (v, 0.0, 0.0)
    }

    /// Value and first two derivatives at `x` inside transition `t`, which starts from `v`.
    #[inline]
    fn inside(&self, t: &Transition, v: f64, x: f64) -> (f64, f64, f64) {
        let len = t.end - t.start;
        let (b0, b1, b2) = self.blend.eval((x - t.start) / len);
        let dv = t.to - v;
        (v + dv * b0, dv * b1 / len, dv * b2 / (len * len))
    }

    /// Whether the transitions are in order and do not overlap (`start < end <= next start`),
    /// as [`OffsetProfile::push`] makes them: what [`OffsetProfile::eval_from`] needs.
    pub(crate) fn is_ordered(&self) -> bool {
        self.transitions.iter().all(|t| t.start < t.end)
            && self.transitions.windows(2).all(|w| w[0].end <= w[1].start)
    }

    /// [`OffsetProfile::eval`] for arguments that mostly increase, on an ordered profile
    /// ([`OffsetProfile::is_ordered`]): `hint` is the transition the previous call stopped at
    /// (start with 0), so the walk goes on from there instead of from the first transition. The
    /// same values bit for bit (the same value before the transition and the same formula).
    #[inline]
    pub(crate) fn eval_from(&self, x: f64, hint: &mut usize) -> (f64, f64, f64) {
        let ts = &self.transitions;
        let mut i = (*hint).min(ts.len());
        // Every transition before i is passed iff x is at or after the end of the one before
        // i (ordered): else start again from the first.
        if i > 0 && (x < ts[i - 1].end || x.is_nan()) {
            i = 0;
        }
        while let Some(t) = ts.get(i) {
            let v = if i == 0 { self.base } else { ts[i - 1].to };
            if x <= t.start {
                *hint = i;
                return (v, 0.0, 0.0);
            }
            if x < t.end {
                *hint = i;
                return self.inside(t, v, x);
            }
            i += 1;
        }
        *hint = i;
        (ts.last().map_or(self.base, |t| t.to), 0.0, 0.0)
    }

    /// Where the constant stretch that [`OffsetProfile::eval_from`] found `x` on ends: `hint`
    /// as that call left it, so the same constant comes back for every `x' >= x` up to the
    /// returned start of transition `hint` (infinity after the last); `None` when `x` is inside
    /// that transition.
    pub(crate) fn constant_until(&self, hint: usize, x: f64) -> Option<f64> {
        match self.transitions.get(hint) {
            None => Some(f64::INFINITY),
            Some(t) if x <= t.start => Some(t.start),
            Some(_) => None,
        }
    }

    /// The smallest and largest value over `[a, b]`: each transition is monotone, so the
    /// extremes are at `a`, `b` or a transition boundary between them.
    pub fn range(&self, a: f64, b: f64) -> (f64, f64) {
        self.range_in(a, b, self.is_ordered())
    }

    /// [`OffsetProfile::range`]; with `ordered` ([`OffsetProfile::is_ordered`], which the
    /// caller has checked) the transitions that end at or before `a` (no boundary inside
    /// `[a, b]`) are skipped by a binary search, the walk stops at the first that starts at or
    /// after `b`, and the value at a boundary is known without an `eval` (before a transition's
    /// start the one before it, at its end its `to`): the same values in the same order, so the
    /// same range bit for bit.
    pub(crate) fn range_in(&self, a: f64, b: f64, ordered: bool) -> (f64, f64) {
        if !ordered {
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
            return (lo, hi);
        }
        let ts = &self.transitions;
        let first = ts.partition_point(|t| t.end <= a);
        let (mut hint_a, mut hint_b) = (first, first);
        let (va, vb) = (
            self.eval_from(a, &mut hint_a).0,
            self.eval_from(b, &mut hint_b).0,
        );
        let (mut lo, mut hi) = (va.min(vb), va.max(vb));
        let mut v = match first {
            0 => self.base,
            k => ts[k - 1].to,
        };
        for t in &ts[first..] {
            if t.start >= b {
                // This one's and every later boundary are at or after b.
                break;
            }
            for (x, vx) in [(t.start, v), (t.end, t.to)] {
                if x > a && x < b {
                    lo = lo.min(vx);
                    hi = hi.max(vx);
                }
            }
            v = t.to;
        }
        (lo, hi)
    }

    /// The value if it is constant over `[a, b]` (no transition overlaps the interval), else
    /// `None`.
    ///
    /// With `ordered` ([`OffsetProfile::is_ordered`], which the caller has checked) the
    /// transitions that end at or before `a` are skipped by a binary search (they only set the
    /// value, which is the last one's `to`): the same result.
    pub(crate) fn constant_on_in(&self, a: f64, b: f64, ordered: bool) -> Option<f64> {
        let first = if ordered {
            self.transitions.partition_point(|t| t.end <= a)
        } else {
            0
        };
        let mut v = match first {
            0 => self.base,
            k => self.transitions[k - 1].to,
        };
        for t in &self.transitions[first..] {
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
    ///
    /// With `ordered` ([`OffsetProfile::is_ordered`], which the caller has checked) only the transitions that can meet `[a, b]` are visited: those that
    /// end before `a` add nothing (their constant stretches and parts lie before it), and after
    /// the first that starts beyond `b` nothing more does. The same ranges bit for bit (the same
    /// values widened by min and max).
    pub(crate) fn bounds_on_in(&self, a: f64, b: f64, ordered: bool) -> ProfileBounds {
        let mut out = ProfileBounds {
            value: (f64::INFINITY, f64::NEG_INFINITY),
            d1: (f64::INFINITY, f64::NEG_INFINITY),
            d2: (f64::INFINITY, f64::NEG_INFINITY),
        };
        let widen = |r: &mut (f64, f64), x: f64| {
            r.0 = r.0.min(x);
            r.1 = r.1.max(x);
        };
        let first = if ordered {
            self.transitions.partition_point(|t| t.end < a)
        } else {
            0
        };
        let (mut v, mut flat_from) = match first {
            0 => (self.base, f64::NEG_INFINITY),
            k => (self.transitions[k - 1].to, self.transitions[k - 1].end),
        };
        // The constant stretch before each transition (and after the last) is (v, 0, 0).
        let constant = |out: &mut ProfileBounds, v: f64, from: f64, to: f64| {
            if from <= b && to >= a {
                widen(&mut out.value, v);
                widen(&mut out.d1, 0.0);
                widen(&mut out.d2, 0.0);
            }
        };
        for t in &self.transitions[first..] {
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
            if ordered && t.start > b {
                break;
            }
        }
        constant(&mut out, v, flat_from, f64::INFINITY);
        out
    }

    /// Whether the value ever differs from `base`.
    pub fn is_constant(&self) -> bool {
        self.transitions.iter().all(|t| t.to == self.base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile at 0.4 with four ordered transitions, two of them back to back.
    fn four_transitions(blend: Blend) -> OffsetProfile {
        let mut p = OffsetProfile::constant(0.4, blend);
        for (a, b, to) in [
            (1.0, 2.0, 0.1),
            (2.0, 2.5, -0.3),
            (4.0, 6.0, 0.4),
            (7.0, 7.1, 0.0),
        ] {
            p.push(Transition {
                start: a,
                end: b,
                to,
            });
        }
        p
    }

    /// The hinted evaluation gives `eval`'s values bit for bit, walking forward (through every
    /// transition, at its ends exactly), backward and jumping, for both blends.
    #[test]
    fn hinted_eval_is_eval() {
        for blend in [Blend::Cubic, Blend::Quintic] {
            let p = four_transitions(blend);
            assert!(p.is_ordered());
            let mut hint = 0;
            let mut xs: Vec<f64> = (0..=900).map(|k| -0.5 + k as f64 / 100.0).collect();
            xs.extend([
                1.0,
                2.0,
                2.5,
                4.0,
                6.0,
                7.0,
                7.1,
                0.3,
                9.0,
                1.5,
                f64::NAN,
                5.0,
                -3.0,
            ]);
            for x in xs {
                let (a, b) = (p.eval_from(x, &mut hint), p.eval(x));
                assert!(
                    a.0.to_bits() == b.0.to_bits()
                        && a.1.to_bits() == b.1.to_bits()
                        && a.2.to_bits() == b.2.to_bits(),
                    "at {x}: {a:?} != {b:?}"
                );
            }
        }
        bad_profiles_are_not_ordered();
    }

    /// The ordered variants of `bounds_on_in` and `constant_on_in` give the plain ones' results bit
    /// for bit on intervals before, across, inside and after transitions.
    #[test]
    fn ordered_bounds_are_the_bounds() {
        for blend in [Blend::Cubic, Blend::Quintic] {
            let p = four_transitions(blend);
            for k in 0..400 {
                let a = -1.0 + k as f64 * 0.0237;
                for len in [0.0, 0.01, 0.3, 1.0, 4.0] {
                    let b = a + len;
                    let (x, y) = (p.bounds_on_in(a, b, false), p.bounds_on_in(a, b, true));
                    assert_eq!(format!("{x:?}"), format!("{y:?}"), "[{a}, {b}]");
                    assert_eq!(p.constant_on_in(a, b, false), p.constant_on_in(a, b, true));
                }
            }
            for (a, b) in [(2.0, 2.0), (1.0, 2.5), (6.0, 7.0), (7.1, 9.0), (2.5, 4.0)] {
                let (x, y) = (p.bounds_on_in(a, b, false), p.bounds_on_in(a, b, true));
                assert_eq!(format!("{x:?}"), format!("{y:?}"), "[{a}, {b}]");
                assert_eq!(p.constant_on_in(a, b, false), p.constant_on_in(a, b, true));
            }
        }
    }

    /// `range` on an ordered profile (one pass) gives the `eval`-per-boundary ranges bit for bit,
    /// on intervals before, across, inside and after transitions, at their ends exactly.
    #[test]
    fn ordered_range_is_eval_range() {
        let by_eval = |p: &OffsetProfile, a: f64, b: f64| {
            let (va, vb) = (p.eval(a).0, p.eval(b).0);
            let (mut lo, mut hi) = (va.min(vb), va.max(vb));
            for t in &p.transitions {
                for x in [t.start, t.end] {
                    if x > a && x < b {
                        lo = lo.min(p.eval(x).0);
                        hi = hi.max(p.eval(x).0);
                    }
                }
            }
            (lo, hi)
        };
        for blend in [Blend::Cubic, Blend::Quintic] {
            let mut p = OffsetProfile::constant(0.4, blend);
            for (a, b, to) in [
                (1.0, 2.0, 0.1),
                (2.0, 2.5, -0.3),
                (4.0, 6.0, 0.4),
                (7.0, 7.1, -0.7),
            ] {
                p.push(Transition {
                    start: a,
                    end: b,
                    to,
                });
            }
            assert!(p.is_ordered());
            let mut cases = vec![(f64::NEG_INFINITY, f64::INFINITY), (2.0, 2.0), (1.0, 7.1)];
            for k in 0..400 {
                let a = -1.0 + k as f64 * 0.0237;
                for len in [0.0, 0.01, 0.3, 1.0, 4.0, f64::INFINITY] {
                    cases.push((a, a + len));
                }
            }
            for (a, b) in cases {
                let (x, y) = (p.range(a, b), p.range_in(a, b, false));
                let z = by_eval(&p, a, b);
                assert!(y.0.to_bits() == z.0.to_bits() && y.1.to_bits() == z.1.to_bits());
                assert!(
                    x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits(),
                    "[{a}, {b}]: {x:?} != {y:?}"
                );
            }
        }
    }

    fn bad_profiles_are_not_ordered() {
        let mut bad = OffsetProfile::constant(0.0, Blend::Cubic);
        bad.transitions.push(Transition {
            start: 2.0,
            end: 3.0,
            to: 1.0,
        });
        bad.transitions.push(Transition {
            start: 1.0,
            end: 2.5,
            to: 0.5,
        });
        assert!(!bad.is_ordered());
    }
}
