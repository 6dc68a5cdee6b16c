//! The reference speed law (DESIGN.md section 6): caps on the reference speed, per sub-piece,
//! so that every robot's speed, turn rate and acceleration stay within its limits.
//!
//! Decision where the design is silent: the reference is capped on sub-pieces of at most
//! `cap_step_m`; a robot's acceleration `a_r F + v_r^2 dF/dd` (with `F = v_i / v_r`) gets half of
//! its budget for each term.

use super::lateral::CURVATURE_JUMP;
use super::profile::OffsetProfile;
use super::shape::Formation;
use super::track::Track;
use crate::trajectory::ReferencePath;

/// Splits lines and arcs into sub-pieces of at most `step` metres.
pub(super) fn subdivide(path: &ReferencePath, step: f64) -> ReferencePath {
    let mut out = Vec::new();
    for piece in path.pieces() {
        let len = piece.length_m();
        let n = (len / step).ceil().max(1.0) as usize;
        for k in 0..n {
            let (a, b) = (len * k as f64 / n as f64, len * (k + 1) as f64 / n as f64);
            out.push(piece.part(a, b));
        }
    }
    ReferencePath::from_pieces(&out)
}

/// Largest reference speed on each piece of `fine` that keeps every robot within its speed and
/// turn-rate limits, and its acceleration within reach (`v_r^2 |dF/dd| <= a_max / 2`); and the
/// largest speed factor `F = v_i / v_r` of any robot.
pub(super) fn speed_caps(
    formation: &Formation,
    track: &Track,
    fine: &ReferencePath,
    q: &[OffsetProfile],
    p: &[OffsetProfile],
    chunk: f64,
    dt: f64,
) -> (Vec<f64>, f64) {
    let mut max_factor: f64 = 0.0;
    let mut caps = Vec::with_capacity(fine.pieces().len());
    let factor = |i: usize, d: f64| {
        let (pv, dp, _) = p[i].eval(d);
        let (qv, dq, ddq) = q[i].eval(d + pv);
        track.robot_state(d, 1.0, pv, dp, qv, dq, ddq).v_mps.abs()
    };
    // Each piece's cap holds over the piece and `chunk / 4` beyond it on both sides.
    let ext = chunk / 4.0;
    let mut start = 0.0;
    for piece in fine.pieces() {
        let len = piece.length_m();
        let (a, b) = (start - ext, start + len + ext);
        let mut cap = f64::INFINITY;
        for (i, r) in formation.robots().iter().enumerate() {
            let lim = &r.limits;
            let mut limit = |fv: f64, fw: f64, dfv: f64| {
                cap = cap.min(0.95 * lim.v_max_mps / fv.max(1e-9));
                cap = cap.min(0.9 * lim.omega_max_radps / fw.max(1e-9));
                cap = cap.min((0.5 * lim.a_max_mps2 / dfv.max(1e-9)).sqrt());
            };
            let constant = p[i]
                .constant_on(a, b)
                .and_then(|pv| q[i].constant_on(a + pv, b + pv).map(|qv| (pv, qv)));
            if let Some((pv, qv)) = constant {
                // Constant offsets (most of the way): with p' = q' = q'' = 0 the speed factor is
                // F = |1 - q K(s)| at s = d + p, the turn-rate factor |F K_i| = |K| and
                // dF/dd = -q dK/ds. K is linear on every piece, so the bounds over the stretch
                // are exact (|1 - q K| is convex in K: largest at an end of K's range). Curvature
                // jumps (the paper's smoothing) are capped separately below.
                let bounds = track.curvature_bounds(a + pv, b + pv);
                let fv = (1.0 - qv * bounds.k_min)
                    .abs()
                    .max((1.0 - qv * bounds.k_max).abs());
                let fw = bounds.k_min.abs().max(bounds.k_max.abs());
                max_factor = max_factor.max(fv);
                limit(fv, fw, qv.abs() * bounds.max_abs_sharpness);
                continue;
            }
            let factors = |d: f64| {
                let (pv, dp, _) = p[i].eval(d);
                let (qv, dq, ddq) = q[i].eval(d + pv);
                let st = track.robot_state(d, 1.0, pv, dp, qv, dq, ddq);
                (st.v_mps.abs(), st.omega_radps.abs())
            };
            // In a transition: samples across the piece and a little beyond.
            let samples = ((len / ext).ceil() as usize).max(2);
            for k in 0..=samples {
                let d = a + (b - a) * k as f64 / samples as f64;
                let (fv, fw) = factors(d);
                max_factor = max_factor.max(fv);
                let (fv2, _) = factors(d + 1e-4);
                limit(fv, fw, ((fv2 - fv) / 1e-4).abs());
            }
        }
        caps.push(cap);
        start += len;
    }
    // Where the reference's curvature jumps (arc-line joints), an offset robot's speed steps by
    // v_r |q| dK as it passes the joint, which it does when the reference has travelled
    // d = joint - p(d): slow the reference there so that the step is at most half the robot's
    // acceleration budget over one sample step.
    let starts: Vec<f64> = fine
        .pieces()
        .iter()
        .scan(0.0, |acc, pc| {
            let s0 = *acc;
            *acc += pc.length_m();
            Some(s0)
        })
        .collect();
    let piece_at = |d: f64| starts.partition_point(|&s0| s0 <= d).saturating_sub(1);
    let n = fine.pieces().len();
    // Curvature at the start and the end of piece k - 1 (k = 0 and k = n + 1: the extensions).
    let curvature = |k: usize| {
        if k == 0 || k > n {
            (0.0, 0.0)
        } else {
            fine.pieces()[k - 1].end_curvatures()
        }
    };
    // Joint k is the start of piece k (k = n: the goal); the straight extensions before the
    // start and after the goal count as pieces of zero curvature.
    for k in 0..=n {
        let jump = curvature(k + 1).0 - curvature(k).1;
        if jump.abs() <= CURVATURE_JUMP {
            continue;
        }
        let joint = starts.get(k).copied().unwrap_or_else(|| fine.length_m());
        for (i, r) in formation.robots().iter().enumerate() {
            // d + p(d) increases with d (1 + p' > 0): bisect for the crossing.
            let (lo_p, hi_p) = p[i].range(f64::NEG_INFINITY, f64::INFINITY);
            let (mut lo, mut hi) = (joint - hi_p - 1.0, joint - lo_p + 1.0);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if mid + p[i].eval(mid).0 < joint {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let d = 0.5 * (lo + hi);
            let step = (factor(i, d + 1e-7) - factor(i, d - 1e-7)).abs();
            if step > 1e-12 {
                let cap = 0.5 * r.limits.a_max_mps2 * dt / step;
                let at = piece_at(d);
                for c in &mut caps[at.saturating_sub(1)..=(at + 1).min(n - 1)] {
                    *c = c.min(cap);
                }
            }
        }
    }
    (caps, max_factor)
}
