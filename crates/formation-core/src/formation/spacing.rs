//! Along-path spacing (DESIGN.md section 8): where two robots would come too close, the
//! lower-priority one drops back along the path, `p_i(d)`, and returns after.
//!
//! Decisions where the design is silent:
//! - Separation is checked on the reference distance `d` (positions depend only on `d`) at samples
//!   `h = chunk_m / 4` apart ([`SAMPLES_PER_CHUNK`]; `chunk_m / 16`, [`FINE_SAMPLES_PER_CHUNK`],
//!   in the planner's last resort, below), with an allowance so that it holds between the samples
//!   too. A robot's
//!   position `x_i(d) = c(s) + q(s) N(s)` with `s = d + p(d)` moves by
//!   `|dx_i/dd| = |1 + p'| Q`, `Q = sqrt(q'^2 + (1 - qK)^2)` (section 7), so the distance of two
//!   robots changes by at most `(L_i + L_j)` per metre of `d`, with the bound per route and robot
//!   `L_i = (1 + max |p_i'|) sqrt(max |q_i'|^2 + (1 + max |q_i| max |K|)^2)` (from the profiles'
//!   steepest transitions and the path's largest curvature; `|1 - qK| <= 1 + |q| |K|`). Every
//!   instant is within `h / 2` of a sample, so a pair whose samples are at least
//!   `rho_i + rho_j + margin + (L_i + L_j) h / 2` apart is at least `rho_i + rho_j + margin` apart
//!   everywhere. (A constant allowance such as `2.5 h` would assume `L_i + L_j <= 5`; an outer
//!   robot at `|q| = 1 m` on a turn of radius `|q| + margin` has `Q` near 2 and, dropping back with
//!   `|p'| = 0.5`, `L` near 3.1, so no constant holds for every route.)
//! - The same bound skips samples that cannot conflict: a pair `D` apart at one sample stays at
//!   least `need` apart for `(D - need) / (L_i + L_j)` metres of `d`, so only samples where two
//!   robots' tracks can come within reach are evaluated (the verdict at every sample is the full
//!   scan's). Inside a block of samples the same bound taken over the block alone (`p`, `p'` there
//!   and `q`, `q'`, `K` where the robot's track is then, [`local_bounds`]) skips further: 1 on a
//!   straight stretch at constant offsets, where the route's `L_i` may be 3.
//! - Conflicts are zones (runs of conflicting samples); each zone gets its own drop-back and return,
//!   two zones whose transitions would overlap are one. A drop-back that would have to begin
//!   before the start begins at the start with a steeper slope (the speed law bounds the
//!   reference speed by `p''`), as deep as `1 + p' >= 1/16` reaches before the zone (a later
//!   attempt adds what it still lacks): starting dropped back would put the start pose behind
//!   the start, where it may not fit (issue 9). Only a conflict at the start itself starts the
//!   robot dropped back. One whose return would end past the goal stays dropped back to the
//!   goal (the robot stops behind its place: on the tested track).
//! - Fine samples (the planner's last resort, planner.rs): the allowance `(L_i + L_j) h / 2`
//!   takes `L_i` from the route's sharpest turn, so one tight turn anywhere (a door taken at a
//!   radius of 0.18 m: `L_i + L_j` near 13) asks every pair everywhere for 0.2 m more than
//!   `rho_i + rho_j + margin`, and each robot of a column that forms at a crowded start drops
//!   back that much further behind the one ahead (issue 9: the diamond's rear robots pushed
//!   through the wall behind a 7 x 7 m room). Where no plan fits with samples `chunk_m / 4`
//!   apart, the planner re-spaces once more with samples four times denser: the same rule, a
//!   quarter of the allowance (the guarantee between samples is the same bound), at four times
//!   the samples. Plans that fit at the coarse step never reach it and do not change. (A
//!   follower allowed to wait, `1 + p' = 0`, instead of the floor `1/16` above would shorten the
//!   steepest drop-back only from 1.6 to 1.5 m per metre of depth with the cubic blend; at that
//!   start the side robots both hold the column level from the start (lateral.rs), so the
//!   conflict is at the start itself and what does not fit is the depth behind it, not a slope.)

use super::profile::{Blend, OffsetProfile, Transition};
use super::shape::Formation;
use super::track::Track;
use nalgebra::Point2;

/// A conflict: the lower robot, the higher one, the reference distance.
type Conflict = (usize, usize, f64);

/// Most drop-back attempts per robot, each further back.
const ATTEMPTS: usize = 6;

/// Separation samples per chunk of track (module docs): `h = chunk / SAMPLES_PER_CHUNK`.
pub(super) const SAMPLES_PER_CHUNK: f64 = 4.0;

/// Separation samples per chunk in the planner's last resort (module docs, planner.rs): a
/// quarter of [`SAMPLES_PER_CHUNK`]'s allowance between samples.
pub(super) const FINE_SAMPLES_PER_CHUNK: f64 = 16.0;

/// The steepest slope `|p'|` or `|q'|` of a profile's transitions.
fn max_slope(profile: &OffsetProfile) -> f64 {
    let mut v = profile.base;
    let mut slope: f64 = 0.0;
    for t in &profile.transitions {
        let len = t.end - t.start;
        if len > 0.0 {
            slope = slope.max(profile.blend.max_first_derivative() * (t.to - v).abs() / len);
        }
        v = t.to;
    }
    slope
}

/// `L_i`: a bound on `|dx_i/dd|` over the whole route (module docs).
fn speed_bound(p: &OffsetProfile, q: &OffsetProfile, k_max: f64) -> f64 {
    speed_bound_with(max_slope(p), q, k_max)
}

/// `L_i` for a robot whose `|p'|` is at most `p_slope`.
fn speed_bound_with(p_slope: f64, q: &OffsetProfile, k_max: f64) -> f64 {
    let (q_lo, q_hi) = q.range(f64::NEG_INFINITY, f64::INFINITY);
    let q_abs = q_lo.abs().max(q_hi.abs());
    (1.0 + p_slope) * (max_slope(q).powi(2) + (1.0 + q_abs * k_max).powi(2)).sqrt()
}

/// Samples per block of the local speed bounds ([`local_bounds`]).
const BLOCK: usize = 32;

/// What [`local_bounds`] finds for one robot over one block of samples.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BlockBound {
    /// `L_i` over the block (at most the route's).
    l: f64,
    /// The range of `a = (1 + p') (1 - q K)`, the robot's speed along the tangent `T`.
    a: (f64, f64),
    /// The largest `|(1 + p') q'|`, its speed along the normal.
    side: f64,
    /// The track arc lengths the robot reaches over the block.
    s: (f64, f64),
}

/// A bound on the rate `|d(x_i - x_j)/dd|` at which two robots' distance changes over a block:
/// `dx/dd = a T + (1 + p') q' N` (Frenet), so it is at most
/// `|a_i - a_j| + |a_j| |T_i - T_j| + side_i + side_j` with `|T_i - T_j| <= min(2, max |K| span)`
/// over the arc lengths both reach (the heading turns by at most that between them); and at most
/// `L_i + L_j`. It is 0 for two robots at constant offsets on one straight.
fn relative_bound(track: &Track, bi: &BlockBound, bj: &BlockBound) -> f64 {
    let (lo, hi) = (bi.s.0.min(bj.s.0), bi.s.1.max(bj.s.1));
    let kb = track.curvature_bounds(lo, hi);
    let k = kb.k_min.abs().max(kb.k_max.abs());
    let turn = (k * (hi - lo)).min(2.0);
    let da = (bi.a.1 - bj.a.0).max(bj.a.1 - bi.a.0).max(0.0);
    let aj = bj.a.0.abs().max(bj.a.1.abs());
    let rel = da + aj * turn + bi.side + bj.side;
    // `min` keeps the sum where the bound is NaN.
    rel.min(bi.l + bj.l)
}

/// [`BlockBound`]s (with `L_i`) of each block `b` of samples `[b BLOCK, (b + 1) BLOCK]` (closed: a block's last
/// sample is the next one's first), never above `global` (the route's): the module docs' bound
/// from the ranges of `p` and `p'` over the block's reference distances and of `q`, `q'` and `K`
/// over the track arc lengths `d + p(d)` reaches there (within `[d_a + min p, d_b + max p]`). On
/// straight stretches at constant offsets it is 1, so the scans skip further than with `global`.
#[allow(clippy::too_many_arguments)]
fn local_bounds(
    track: &Track,
    p: &OffsetProfile,
    q: &OffsetProfile,
    (p_ordered, q_ordered): (bool, bool),
    h: f64,
    n: usize,
    global: f64,
    out: &mut Vec<BlockBound>,
) {
    let abs_max = |r: (f64, f64)| r.0.abs().max(r.1.abs());
    out.clear();
    let blocks = n.saturating_sub(1) / BLOCK + 1;
    for b in 0..blocks {
        let d_a = (b * BLOCK) as f64 * h;
        let d_b = ((b + 1) * BLOCK).min(n.saturating_sub(1)) as f64 * h;
        let pb = p.bounds_on_in(d_a, d_b, p_ordered);
        let (s_a, s_b) = (d_a + pb.value.0, d_b + pb.value.1);
        let qb = q.bounds_on_in(s_a, s_b, q_ordered);
        let kb = track.curvature_bounds(s_a, s_b);
        let k = abs_max((kb.k_min, kb.k_max));
        let l = (1.0 + abs_max(pb.d1))
            * (abs_max(qb.d1).powi(2) + (1.0 + abs_max(qb.value) * k).powi(2)).sqrt();
        let range = |x: [f64; 4]| {
            (
                x.iter().copied().fold(f64::INFINITY, f64::min),
                x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let (q_lo, q_hi) = qb.value;
        let qk = range([
            q_lo * kb.k_min,
            q_lo * kb.k_max,
            q_hi * kb.k_min,
            q_hi * kb.k_max,
        ]);
        let (w_lo, w_hi) = (1.0 - qk.1, 1.0 - qk.0);
        let (f_lo, f_hi) = (1.0 + pb.d1.0, 1.0 + pb.d1.1);
        out.push(BlockBound {
            // `min` keeps `global` where a bound is NaN.
            l: l.min(global),
            a: range([f_lo * w_lo, f_lo * w_hi, f_hi * w_lo, f_hi * w_hi]),
            side: abs_max((f_lo, f_hi)) * abs_max(qb.d1),
            s: (s_a, s_b),
        });
    }
}

/// The drop-back profile for conflict zones `(first, last conflict, target)` in order: before
/// each zone `p` reaches its target by `first - chunk` and holds it to `last + delta + chunk`
/// (`delta = base - target`), each transition at least `max(3 |change|, chunk)` long. Between
/// two zones too close to return to `base`, `p` goes straight from one target to the next (a
/// deeper one ends where its zone's hold begins, a shallower one begins where the last hold
/// ends: `p` is never above either target there). `Err(k)`: zones `k` and `k + 1` must merge.
fn drop_back_profile(
    levels: &[(f64, f64, f64)],
    base: f64,
    blend: Blend,
    chunk: f64,
    total: f64,
    clamp_start: bool,
) -> Result<OffsetProfile, usize> {
    let len_of = |change: f64| (3.0 * change.abs()).max(chunk);
    // The shortest drop-back from the start, per metre of depth: `1 + p' >= 1/16` (the robot
    // keeps moving forward, however slowly, while the reference leaves).
    let steepest = blend.max_first_derivative() / (1.0 - 1.0 / 16.0);
    let mut profile = OffsetProfile::constant(base, blend);
    // The level reached, where the last transition ends and where the last zone's hold ends.
    let (mut level, mut end, mut held) = (base, 0.0_f64, 0.0_f64);
    for (k, &(a, b, target)) in levels.iter().enumerate() {
        let mut target = target;
        let hold = a - chunk;
        if level == base {
            let delta = base - target;
            let start = hold - len_of(delta);
            if start >= end {
                profile.push(Transition {
                    start,
                    end: hold,
                    to: target,
                });
                end = hold;
            } else if k == 0 && hold >= (steepest * delta).max(chunk) {
                // Steeper, from the start (the speed law bounds the reference speed by `p''`
                // there): starting dropped back would move the start pose behind the start,
                // where it may not fit.
                profile.push(Transition {
                    start: 0.0,
                    end: hold,
                    to: target,
                });
                end = hold;
            } else if k == 0 && clamp_start && hold >= chunk {
                // Too close to the start for the full depth: as deep as the steepest drop-back
                // from the start reaches (a later attempt finds what it still lacks), not
                // dropped back at the start, where the start pose may not fit.
                target = target.max(base - hold / steepest);
                profile.push(Transition {
                    start: 0.0,
                    end: hold,
                    to: target,
                });
                end = hold;
            } else if k == 0 {
                // Too close already at the start: start dropped back.
                profile.base = target;
            } else {
                return Err(k - 1);
            }
        } else if target < level {
            let start = hold - len_of(level - target);
            if start < end {
                return Err(k - 1);
            }
            profile.push(Transition {
                start,
                end: hold,
                to: target,
            });
            end = hold;
        } else if target > level {
            let start = held.max(end);
            let stop = start + len_of(target - level);
            profile.push(Transition {
                start,
                end: stop,
                to: target,
            });
            end = stop;
        }
        level = target;
        held = b + (base - target) + chunk;
        let back = held.max(end);
        let back_end = back + len_of(base - target);
        let returns = match levels.get(k + 1) {
            Some(&(next_a, _, next_target)) => {
                back_end <= next_a - chunk - len_of(base - next_target)
            }
            // Past the goal: dropped back to the goal.
            None => back_end <= total,
        };
        if returns {
            profile.push(Transition {
                start: back,
                end: back_end,
                to: base,
            });
            level = base;
            end = back_end;
        } else if k + 1 == levels.len() {
            break;
        }
    }
    Ok(profile)
}

/// The buffers of [`respace`], kept in the formation workspace and reused by every plan (their
/// capacity grows to the longest route's; nothing is allocated per plan once it has).
#[derive(Debug, Clone, Default)]
pub(super) struct SpacingScratch {
    /// Per robot, its positions at the samples.
    at: Vec<Vec<Point2<f64>>>,
    /// The shortfall per sample.
    flagged: Vec<f64>,
    /// Per robot: hints, whether `p` is ordered, `L_i`.
    hints: Vec<[usize; 3]>,
    p_ordered: Vec<bool>,
    bound: Vec<f64>,
    /// Per robot, its bounds per block of samples ([`local_bounds`]).
    local: Vec<Vec<BlockBound>>,
}

/// What [`respace`] keeps per robot between its conflict scans (borrowed from a
/// [`SpacingScratch`]).
struct Cache<'a> {
    /// Positions at the samples for the current `p` (NaN: not yet computed).
    at: &'a mut [Vec<Point2<f64>>],
    /// Hints into `p` and `q` of the last evaluation ([`OffsetProfile::eval_from`]) and into
    /// the track's pieces ([`Track::pose_and_normal_from`]).
    hints: &'a mut Vec<[usize; 3]>,
    /// Whether the current `p` is ordered ([`OffsetProfile::is_ordered`]).
    p_ordered: &'a mut Vec<bool>,
    /// `L_i` for the current `p`.
    bound: &'a mut Vec<f64>,
    /// The bounds per block of samples for the current `p` ([`local_bounds`]).
    local: &'a mut [Vec<BlockBound>],
    /// The shortfall at each conflicting sample of one scan, 0 elsewhere (reused by every scan:
    /// all 0 between scans, each scan clears the range it flagged).
    flagged: &'a mut [f64],
}

/// A pair of robots that re-spacing could not separate.
pub(super) struct TooClose {
    /// The lower-priority robot.
    pub lower: usize,
    /// The higher-priority robot.
    pub higher: usize,
    /// Reference distance of the first conflict, metres.
    pub d_m: f64,
    /// The lower robot's position there.
    pub at: Point2<f64>,
    /// The furthest the lower robot was dropped back behind its nominal place, metres.
    pub dropped_back_m: f64,
}

/// Re-spaces `p` of lower-priority robots that would come closer than `rho_i + rho_j + margin`
/// to a higher-priority one: the lower one drops back smoothly before each conflict zone and
/// returns after, further on each attempt, with separation samples `chunk / samples_per_chunk`
/// apart ([`SAMPLES_PER_CHUNK`], [`FINE_SAMPLES_PER_CHUNK`]). Returns the first pair still too
/// close, if any remains.
#[allow(clippy::too_many_arguments)]
pub(super) fn respace(
    formation: &Formation,
    track: &Track,
    q: &[OffsetProfile],
    p: &mut [OffsetProfile],
    chunk: f64,
    samples_per_chunk: f64,
    margin: f64,
    total: f64,
    order: &[usize],
    scratch: &mut SpacingScratch,
) -> Option<TooClose> {
    let robots = formation.robots();
    let h = chunk / samples_per_chunk;
    let k_max = track.path.max_abs_curvature();
    // Whether each robot's `q` is ordered (then evaluated from a hint, the same values).
    let q_ordered: Vec<bool> = q.iter().map(OffsetProfile::is_ordered).collect();
    // `p` (walked from `hint[0]` if `p_ordered`) and `q` (from `hint[1]`) at `d`.
    let position = |i: usize, p: &OffsetProfile, d: f64, p_ordered: bool, hint: &mut [usize; 3]| {
        let pv = if p_ordered {
            p.eval_from(d, &mut hint[0]).0
        } else {
            p.eval(d).0
        };
        let s = d + pv;
        // The normal `(-sin, cos)` of the heading, cached on lines; the piece walked from the
        // robot's own hint (samples mostly come in order).
        let (pose, _, n) = track.pose_and_normal_from(s, &mut hint[2]);
        let qv = if q_ordered[i] {
            q[i].eval_from(s, &mut hint[1]).0
        } else {
            q[i].eval(s).0
        };
        pose.position + qv * n
    };
    // Samples d_k = k h for k = 0..n, the last at or past `total`.
    let n = (total / h).ceil() as usize + 1;
    // Blocks of samples ([`local_bounds`]).
    let blocks = n.saturating_sub(1) / BLOCK + 1;
    // Each robot's positions at the samples for its current `p`, filled lazily (NaN: not yet).
    let unknown = Point2::new(f64::NAN, f64::NAN);
    let SpacingScratch {
        at,
        flagged,
        hints,
        p_ordered,
        bound,
        local,
    } = scratch;
    if at.len() < robots.len() {
        at.resize_with(robots.len(), Vec::new);
    }
    for x in at.iter_mut().take(robots.len()) {
        x.clear();
        x.resize(n, unknown);
    }
    flagged.clear();
    flagged.resize(n, 0.0);
    hints.clear();
    hints.resize(robots.len(), [0, 0, 0]);
    p_ordered.clear();
    p_ordered.extend(p.iter().map(OffsetProfile::is_ordered));
    bound.clear();
    // `L_i` per robot for its current `p` (q does not change here).
    bound.extend((0..robots.len()).map(|r| speed_bound(&p[r], &q[r], k_max)));
    if local.len() < robots.len() {
        local.resize_with(robots.len(), Vec::new);
    }
    for (r, out) in local.iter_mut().take(robots.len()).enumerate() {
        let ordered = (p_ordered[r], q_ordered[r]);
        local_bounds(track, &p[r], &q[r], ordered, h, n, bound[r], out);
    }
    let mut cache = Cache {
        at: &mut at[..robots.len()],
        hints,
        p_ordered,
        bound,
        local: &mut local[..robots.len()],
        flagged: &mut flagged[..],
    };
    let at = |r: usize, k: usize, p: &[OffsetProfile], cache: &mut Cache| {
        let x = cache.at[r][k];
        if !x.x.is_nan() {
            return x;
        }
        let x = position(
            r,
            &p[r],
            k as f64 * h,
            cache.p_ordered[r],
            &mut cache.hints[r],
        );
        cache.at[r][k] = x;
        x
    };
    // The conflict zones (d ranges, and the largest shortfall in each) of robot i with the
    // robots before it in `others`, and the first conflicting pair.
    let conflicts = |i: usize,
                     p: &[OffsetProfile],
                     others: &[usize],
                     cache: &mut Cache|
     -> (Vec<(f64, f64, f64)>, Option<Conflict>) {
        // The flagged samples lie in `lo..=hi` (none: lo > hi).
        let (mut lo, mut hi) = (n, 0);
        let mut first: Option<Conflict> = None;
        let l_i = cache.bound[i];
        for &j in others {
            let l = l_i + cache.bound[j];
            let need = robots[i].radius_m + robots[j].radius_m + margin + l * h / 2.0;
            let mut k = 0;
            // The relative bound of the block the last skip was in (a block's pair bound is the
            // same for every skip in it: found once per block).
            let mut rel_of = (usize::MAX, 0.0);
            while k < n {
                let dist = (at(i, k, p, cache) - at(j, k, p, cache)).norm();
                if dist < need {
                    cache.flagged[k] = cache.flagged[k].max(need - dist);
                    (lo, hi) = (lo.min(k), hi.max(k));
                    if first.is_none_or(|(_, _, d)| (k as f64 * h) < d) {
                        first = Some((i, j, k as f64 * h));
                    }
                    k += 1;
                } else {
                    // Samples closer than this pass too (module docs): by the route's bound
                    // from k on, by the blocks' own bounds up to the end of k's block (then
                    // the next block's from there). The quotients are positive, so truncation
                    // is their floor. Only samples that cannot conflict are skipped: the same
                    // verdicts as a full scan.
                    let room = dist - need;
                    // Through the blocks from k's on, each by its own bound (less a hair for
                    // rounding at the pieces' joints, per block): the distance falls by at most
                    // `rel_b h` per sample in block b, so the room left at a block's end (its
                    // last sample is the next one's first) carries into the next block.
                    let mut left = room - 1e-9;
                    let mut to = k;
                    let mut b = k / BLOCK;
                    while b < blocks {
                        if rel_of.0 != b {
                            rel_of = (
                                b,
                                relative_bound(track, &cache.local[i][b], &cache.local[j][b]),
                            );
                        }
                        let rel = rel_of.1;
                        let end = ((b + 1) * BLOCK).min(n);
                        let steps = left / (rel * h);
                        // NaN stops here.
                        if steps.is_nan() || steps < (end - to) as f64 {
                            to += (steps as usize).min(end - to);
                            break;
                        }
                        left -= rel * (end - to) as f64 * h + 1e-9;
                        to = end;
                        b += 1;
                    }
                    let by_block = to - k;
                    k += ((room / (l * h)) as usize).max(by_block).max(1);
                }
            }
        }
        let mut zones: Vec<(f64, f64, f64)> = Vec::new();
        let flagged = cache.flagged.get_mut(lo..=hi).unwrap_or_default();
        for (k, &short) in flagged.iter().enumerate().filter(|(_, &f)| f > 0.0) {
            let d = (lo + k) as f64 * h;
            match zones.last_mut() {
                Some(z) if d - z.1 <= h * 1.5 => {
                    z.1 = d;
                    z.2 = z.2.max(short);
                }
                _ => zones.push((d, d, short)),
            }
        }
        flagged.fill(0.0);
        (zones, first)
    };
    // Robots whose last scan found no conflict: a robot is compared with the robots before it
    // in `order` only, whose `p` no longer changes once it is reached, so the final check below
    // would find the same nothing again.
    let mut clear = vec![false; robots.len()];
    for (rank, &i) in order.iter().enumerate() {
        let others = &order[..rank];
        if others.is_empty() {
            continue;
        }
        let base = p[i].base;
        let blend = p[i].blend;
        // The union of the conflicts of every attempt: a later attempt drops back over all of
        // them, never returning to the nominal spacing inside one.
        // Each with how much further back than `need` behind the robots ahead its drop-back
        // goes: each attempt adds what the last one still lacked there (the distance of two
        // robots on a turn is shorter than their arc-length spacing), doubled on each further
        // attempt, so a robot drops back little further than its conflicts ask and does not fall
        // behind the robots after it. Per zone: a conflict far along the route does not push a
        // zone at the start back behind the start.
        let mut zones: Vec<(f64, f64, f64)> = Vec::new();
        for attempt in 1..=ATTEMPTS {
            let (found, _) = conflicts(i, p, others, &mut cache);
            if found.is_empty() {
                clear[i] = true;
                break;
            }
            for &(a, b, shortfall) in &found {
                // Doubled on every further attempt: where the spacing barely grows with the
                // drop-back (robots around a U-turn) the shortfall alone shrinks too slowly.
                let add = if attempt > 1 {
                    (shortfall + margin) * f64::from(1u32 << (attempt - 2).min(16))
                } else {
                    0.0
                };
                let mut extra = add;
                for z in zones
                    .iter_mut()
                    .filter(|z| z.0 <= b + chunk && z.1 >= a - chunk)
                {
                    z.2 += add;
                    extra = extra.max(z.2);
                }
                zones.push((a, b, extra));
            }
            zones.sort_by(|a, b| a.0.total_cmp(&b.0));
            // The allowance for the drop-back this attempt builds: its transitions are at least
            // `2 delta` long (below), so `|p'| <= max_first_derivative / 2`. With the allowance of
            // the profile before it (constant on the first attempt), the next check would ask
            // for more than this target gives, and every attempt would drop back further.
            let l_i = speed_bound_with(
                max_slope(&p[i]).max(blend.max_first_derivative() / 2.0),
                &q[i],
                k_max,
            );
            let need = others
                .iter()
                .map(|&j| {
                    let l = l_i + cache.bound[j];
                    robots[i].radius_m + robots[j].radius_m + margin + l * h / 2.0
                })
                .fold(0.0, f64::max);
            // Each zone drops back behind the furthest-back any higher-priority robot gets near
            // it (they may have dropped back themselves), not behind the furthest-back anywhere on
            // the route: a robot dropped back more than its zone needs would fall behind the
            // robots after it in the column and then have to pass through them.
            let behind_on = |a: f64, b: f64| {
                others
                    .iter()
                    .map(|&j| p[j].range_in(a, b, cache.p_ordered[j]).0)
                    .fold(base, f64::min)
            };
            let target_of = |behind: f64, extra: f64| behind - need - margin - extra;
            // The farthest any zone's drop-back and return can reach (from the route's deepest
            // target): the window that decides a zone's own target.
            let most = zones.iter().map(|z| z.2).fold(0.0, f64::max);
            let deepest = base - target_of(behind_on(f64::NEG_INFINITY, f64::INFINITY), most);
            let reach = 3.0 * deepest.max(chunk / 3.0) + deepest + 2.0 * chunk;
            // Each zone's own target; two zones whose drop-back and return would overlap go
            // straight from one target to the next (not both to the deeper one: merged spans
            // would take the route's deepest target and cascade back to the start), and are
            // merged only where that transition does not fit between them.
            let mut levels: Vec<(f64, f64, f64)> = zones
                .iter()
                .map(|&(a, b, extra)| (a, b, target_of(behind_on(a - reach, b + reach), extra)))
                .collect();
            let profile = loop {
                // The later attempts drop back at the start where the clamped depth did not
                // suffice (the start pose may then still fit).
                let clamp = attempt <= ATTEMPTS / 2;
                match drop_back_profile(&levels, base, blend, chunk, total, clamp) {
                    Ok(profile) => break profile,
                    Err(k) => {
                        let next = levels.remove(k + 1);
                        let z = &mut levels[k];
                        *z = (z.0.min(next.0), z.1.max(next.1), z.2.min(next.2));
                    }
                }
            };
            // A robot's position at `d` depends on `p(d)` only: keep the positions where the new
            // profile has the old value (everywhere outside the spans that changed).
            // Both walked from hints when ordered (increasing d: the same values as `eval`).
            let (new_ordered, old_ordered) = (profile.is_ordered(), cache.p_ordered[i]);
            let (mut hint_new, mut hint_old) = (0, 0);
            for (k, x) in cache.at[i].iter_mut().enumerate() {
                if !x.x.is_nan() {
                    let d = k as f64 * h;
                    let new = if new_ordered {
                        profile.eval_from(d, &mut hint_new).0
                    } else {
                        profile.eval(d).0
                    };
                    let old = if old_ordered {
                        p[i].eval_from(d, &mut hint_old).0
                    } else {
                        p[i].eval(d).0
                    };
                    if new != old {
                        *x = unknown;
                    }
                }
            }
            p[i] = profile;
            cache.p_ordered[i] = new_ordered;
            cache.bound[i] = speed_bound(&p[i], &q[i], k_max);
            let ordered = (new_ordered, q_ordered[i]);
            let global = cache.bound[i];
            local_bounds(
                track,
                &p[i],
                &q[i],
                ordered,
                h,
                n,
                global,
                &mut cache.local[i],
            );
            cache.hints[i] = [0, 0, 0];
        }
    }
    let (i, j, d) = order.iter().enumerate().find_map(|(rank, &i)| {
        if rank == 0 || clear[i] {
            return None;
        }
        conflicts(i, p, &order[..rank], &mut cache).1
    })?;
    let nominal = robots[i].p_m;
    Some(TooClose {
        lower: i,
        higher: j,
        d_m: d,
        at: position(i, &p[i], d, cache.p_ordered[i], &mut [0, 0, 0]),
        dropped_back_m: (nominal - p[i].range(f64::NEG_INFINITY, f64::INFINITY).0).max(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two zones too close to return to the base between them: the shallow first zone keeps its
    /// own target (the old span merge gave it the deeper one and, on a long route, cascaded it
    /// back to the start), every hold is at or below its target and every transition within the
    /// slope bound.
    #[test]
    fn nearby_zones_keep_their_own_targets() {
        let (base, chunk, total) = (-1.0, 0.125, 200.0);
        // Zone 1 asks for 0.5 m back, zone 2 (close after) for 8 m back, zone 3 again 0.5 m.
        let levels = [(20.0, 22.0, -1.5), (45.0, 46.0, -9.0), (60.0, 61.0, -1.5)];
        let p = drop_back_profile(&levels, base, Blend::Cubic, chunk, total, true).unwrap();
        for &(a, b, target) in &levels {
            let (hold_a, hold_b) = (a - chunk, b + (base - target) + chunk);
            let mut d = hold_a;
            while d <= hold_b {
                assert!(p.eval(d).0 <= target + 1e-9, "p({d}) above {target}");
                d += 0.01;
            }
        }
        // The first zone is not dropped back to the second one's target before it begins.
        assert!(
            p.eval(levels[0].0).0 > -2.0,
            "p = {}",
            p.eval(levels[0].0).0
        );
        assert_eq!(p.eval(0.0).0, base);
        assert_eq!(p.eval(total).0, base);
        let mut v = p.base;
        for t in &p.transitions {
            assert!(t.start >= 0.0 && t.end > t.start);
            assert!(t.end - t.start >= (3.0 * (t.to - v).abs()).max(chunk) - 1e-9);
            v = t.to;
        }
        assert!(p.is_ordered());
    }

    /// The blocks' bounds hold: on a line, an arc and a clothoid-free turn with transitions of
    /// `p` and `q`, the robot's speed along `d` (central differences at dense points) stays
    /// within its block's `L_i`, which is 1 on the straight stretch at constant offsets and never
    /// above the route's; and so does the rate of two robots' difference ([`relative_bound`]),
    /// 0 where both are on the same straight at constant offsets.
    #[test]
    fn local_bounds_hold_and_are_tight_on_straights() {
        use crate::smooth::{Arc, Line, Piece};
        use crate::trajectory::ReferencePath;
        let arc = Piece::Arc(Arc {
            center: Point2::new(6.0, 1.5),
            radius_m: 1.5,
            start_angle_rad: -std::f64::consts::FRAC_PI_2,
            sweep_rad: 2.0,
        });
        let arc_end = arc.pose_at(arc.length_m());
        let path = ReferencePath::from_pieces(&[
            Piece::Line(Line {
                start: Point2::new(0.0, 0.0),
                end: Point2::new(6.0, 0.0),
            }),
            arc,
            Piece::Line(Line {
                start: arc_end.position,
                end: arc_end.position + 5.0 * arc_end.direction(),
            }),
        ]);
        let track = Track::new(&path);
        let mut q = OffsetProfile::constant(0.5, Blend::Cubic);
        q.push(Transition {
            start: 5.0,
            end: 6.5,
            to: -0.4,
        });
        let mut p = OffsetProfile::constant(-0.6, Blend::Cubic);
        p.push(Transition {
            start: 7.0,
            end: 8.5,
            to: -1.4,
        });
        let h = 0.02;
        let n = (track.length() / h) as usize;
        let global = speed_bound(&p, &q, track.path.max_abs_curvature());
        let mut local = Vec::new();
        local_bounds(&track, &p, &q, (true, true), h, n, global, &mut local);
        let at = |d: f64| {
            let pv = p.eval(d).0;
            let (pose, _, normal) = track.pose_and_normal(d + pv);
            pose.position + q.eval(d + pv).0 * normal
        };
        // The reference distances of block `b`'s first and last samples.
        let block_span = |b: usize| {
            (
                (b * BLOCK) as f64 * h,
                ((b + 1) * BLOCK).min(n - 1) as f64 * h,
            )
        };
        for (b, bound) in local.iter().enumerate() {
            let l = bound.l;
            assert!(l <= global);
            let (d_a, d_b) = block_span(b);
            for j in 0..=40 {
                let d = d_a + (d_b - d_a) * j as f64 / 40.0;
                let e = 1e-6;
                let speed = (at(d + e) - at(d - e)).norm() / (2.0 * e);
                assert!(speed <= l * (1.0 + 1e-6), "{speed} > {l} at d = {d}");
            }
        }
        // The first blocks: straight, constant offsets.
        assert!((local[0].l - 1.0).abs() < 1e-12, "{:?}", local[0]);
        // A second robot at constant offsets: the pair's relative bound holds (the rate of
        // x_i - x_j by central differences) and is 0 where both are on the first straight.
        let (qj, pj) = (
            OffsetProfile::constant(-0.5, Blend::Cubic),
            OffsetProfile::constant(-1.2, Blend::Cubic),
        );
        let mut local_j = Vec::new();
        let global_j = speed_bound(&pj, &qj, track.path.max_abs_curvature());
        local_bounds(&track, &pj, &qj, (true, true), h, n, global_j, &mut local_j);
        let at_j = |d: f64| {
            let (pose, _, normal) = track.pose_and_normal(d - 1.2);
            pose.position - 0.5 * normal
        };
        for (b, (bi, bj)) in local.iter().zip(&local_j).enumerate() {
            let rel = relative_bound(&track, bi, bj);
            assert!(rel <= bi.l + bj.l);
            let (d_a, d_b) = block_span(b);
            for j in 0..=40 {
                let d = d_a + (d_b - d_a) * j as f64 / 40.0;
                let e = 1e-6;
                let diff = |d: f64| at(d) - at_j(d);
                let rate = (diff(d + e) - diff(d - e)).norm() / (2.0 * e);
                assert!(
                    rate <= rel * (1.0 + 1e-6) + 1e-6,
                    "{rate} > {rel} at d = {d}"
                );
            }
        }
        assert_eq!(relative_bound(&track, &local[1], &local_j[1]), 0.0);
        assert!(global > 1.5, "{global}");
    }

    /// A zone too close to the start for a drop-back of its full depth (issue 9: the diamond's
    /// R4 on random512-10-0, 6 m from the start and 4.4 m deep): the robot still starts at its
    /// place (the old profile started it dropped back, behind the start, where its start pose
    /// did not fit) and drops back from the start as far as the steepest slope reaches, always
    /// moving forward (`1 + p' >= 1/16`), then holds over the zone and returns.
    #[test]
    fn a_zone_near_the_start_does_not_move_the_start() {
        let (base, chunk, total) = (-2.0, 0.125, 200.0);
        for blend in [Blend::Cubic, Blend::Quintic] {
            let levels = [(6.125, 85.0, -6.37), (130.0, 135.0, -6.37)];
            let p = drop_back_profile(&levels, base, blend, chunk, total, true).unwrap();
            assert_eq!(p.eval(0.0).0, base, "{blend:?}");
            let hold = levels[0].0 - chunk;
            let reached = p.eval(hold).0;
            // At least half a metre back per metre to the zone (the cubic's and quintic's
            // steepest slopes at `1 + p' = 1/16` are 1.6 and 2).
            assert!(reached <= base - hold / 2.0 + 1e-9, "{blend:?}: {reached}");
            let mut d = 0.0;
            while d <= total {
                let (v, d1) = (p.eval(d).0, p.eval(d).1);
                assert!(1.0 + d1 >= 1.0 / 16.0 - 1e-9, "{blend:?}: p'({d}) = {d1}");
                if (hold..=levels[0].1).contains(&d) {
                    assert!((v - reached).abs() < 1e-9, "{blend:?}: p({d}) = {v}");
                }
                d += 0.01;
            }
            assert_eq!(p.eval(total).0, base);
        }
        // Room for the full depth at the steepest slope: the target itself, from the start.
        let p = drop_back_profile(
            &[(6.125, 85.0, -5.5)],
            base,
            Blend::Cubic,
            chunk,
            total,
            true,
        );
        let p = p.unwrap();
        assert_eq!(p.eval(0.0).0, base);
        assert!((p.eval(6.0).0 + 5.5).abs() < 1e-9);
    }

    /// A deeper zone whose drop-back cannot begin after the last transition: the two merge.
    #[test]
    fn a_deeper_zone_without_room_merges() {
        let levels = [(20.0, 20.5, -1.5), (22.0, 23.0, -9.0)];
        assert_eq!(
            drop_back_profile(&levels, -1.0, Blend::Cubic, 0.125, 200.0, true).err(),
            Some(0)
        );
    }
}
