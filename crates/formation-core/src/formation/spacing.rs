//! Along-path spacing (DESIGN.md section 8): where two robots would come too close, the
//! lower-priority one drops back along the path, `p_i(d)`, and returns after.
//!
//! Decision where the design is silent: separation is checked on the reference distance `d`
//! (positions depend only on `d`) at steps of `chunk_m / 4`, with a Lipschitz allowance so that it
//! holds between the samples too.

use super::profile::{OffsetProfile, Transition};
use super::shape::Formation;
use super::track::Track;
use nalgebra::{Point2, Vector2};

/// Re-spaces `p` of lower-priority robots that would come closer than `rho_i + rho_j + margin`
/// to a higher-priority one: the lower one drops back smoothly before and returns after, further
/// on each attempt. Returns the first pair still too close, if any remains.
#[allow(clippy::too_many_arguments)]
pub(super) fn respace(
    formation: &Formation,
    track: &Track,
    q: &[OffsetProfile],
    p: &mut [OffsetProfile],
    chunk: f64,
    margin: f64,
    total: f64,
    order: &[usize],
) -> Option<(usize, usize, f64)> {
    let robots = formation.robots();
    let h = chunk / 4.0;
    // Positions move at most ~2.5 m per metre of d (|1 + p'| Q <= 2.5 here), so samples h apart
    // with this allowance cover every instant in between.
    let allowance = 2.5 * h;
    let position = |i: usize, p: &OffsetProfile, d: f64| {
        let (pv, _, _) = p.eval(d);
        let s = d + pv;
        let (pose, _) = track.pose(s);
        let n = Vector2::new(-pose.heading_rad.sin(), pose.heading_rad.cos());
        pose.position + q[i].eval(s).0 * n
    };
    // The sample distances, accumulated as the scan always did.
    let mut grid = Vec::new();
    let mut d = 0.0;
    while d <= total + h {
        grid.push(d);
        d += h;
    }
    // Each robot's positions on `grid` for its current `p`, computed once (a robot's `p` only
    // changes while it is the one re-spaced, which drops its entry).
    let mut cache: Vec<Option<Vec<Point2<f64>>>> = vec![None; robots.len()];
    // The d range where robot i is too close to a robot before it in `others`.
    let conflicts =
        |i: usize, p: &[OffsetProfile], others: &[usize], cache: &mut [Option<Vec<_>>]| {
            if others.is_empty() {
                return None;
            }
            for &r in others.iter().chain(std::iter::once(&i)) {
                if cache[r].is_none() {
                    cache[r] = Some(grid.iter().map(|&d| position(r, &p[r], d)).collect());
                }
            }
            let (mut first, mut last, mut worst) = (None, None, None);
            let pi = cache[i].as_ref().expect("filled above");
            for (k, &d) in grid.iter().enumerate() {
                for &j in others {
                    let need = robots[i].radius_m + robots[j].radius_m + margin + allowance;
                    let pj = cache[j].as_ref().expect("filled above");
                    let dist = (pi[k] - pj[k]).norm();
                    if dist < need {
                        first.get_or_insert(d);
                        last = Some(d);
                        worst.get_or_insert((i, j, d));
                    }
                }
            }
            first
                .zip(last)
                .map(|(a, b)| (a, b, worst.expect("set with first")))
        };
    for (rank, &i) in order.iter().enumerate() {
        let others = &order[..rank];
        let base = p[i].base;
        // The union of the conflicts of every attempt: a later attempt drops back over all of
        // them, never returning to the nominal spacing inside one.
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for attempt in 1..=6 {
            let Some((a, b, _)) = conflicts(i, p, others, &mut cache) else {
                break;
            };
            lo = lo.min(a);
            hi = hi.max(b);
            let (a, b) = (lo, hi);
            let need = others
                .iter()
                .map(|&j| robots[i].radius_m + robots[j].radius_m + margin + allowance)
                .fold(0.0, f64::max);
            // Behind the furthest-back any higher-priority robot ever gets (they may have
            // dropped back themselves).
            let behind = others
                .iter()
                .map(|&j| p[j].range(f64::NEG_INFINITY, f64::INFINITY).0)
                .fold(base, f64::min);
            let target = behind - need * attempt as f64 - margin;
            let len = (3.0 * (target - base).abs()).max(chunk);
            let start = a - len - chunk;
            let back = b + (base - target) + chunk;
            // Too close already at the start (at the goal): start (end) dropped back.
            let mut profile =
                OffsetProfile::constant(if start < 0.0 { target } else { base }, p[i].blend);
            if start >= 0.0 {
                profile.push(Transition {
                    start,
                    end: start + len,
                    to: target,
                });
            }
            if back + len <= total {
                profile.push(Transition {
                    start: back,
                    end: back + len,
                    to: base,
                });
            }
            p[i] = profile;
            cache[i] = None;
        }
    }
    order
        .iter()
        .enumerate()
        .find_map(|(rank, &i)| conflicts(i, p, &order[..rank], &mut cache).map(|(_, _, w)| w))
}
