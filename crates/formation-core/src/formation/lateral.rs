//! Lateral offsets (DESIGN.md section 8): the offset `q_i(s)` of one robot over its own track,
//! the widest level of its nominal offset the map allows in each chunk, grouped into
//! constrictions with transitions before and after.
//!
//! Decisions where the design is silent:
//! - Offsets are tested on the map exactly, in chunks of `chunk_m` of the robot's own track, at the
//!   levels `q0 * [1, 0.75, 0.5, 0.25, 0]`; a constriction takes the lowest level any of its chunks
//!   needs; transitions are as long as the robot's curvature limit `omega_max / v_max` asks (half
//!   of it, the rest is left for the path's own curvature) and at least `3 |dq|`.
//! - Merge rule (no flicker): two constrictions closer than a widening, a hold at the nominal
//!   offset as long as the longer of the two transitions, and a narrowing are one, at the lower
//!   level: a robot that widens holds its nominal offset at least that long, so the shape sequence
//!   names each real constriction once.
//! - Crowded start or goal: a narrowing that would have to begin before the start (a widening
//!   that would end after the goal) is made steeper, down to `1.5 |dq|` (`|q'| <= 1`), where
//!   that fits between the start (goal) and the constriction clear of the path's joints: the
//!   robot starts (ends) at its nominal offset and the column forms ahead of the start; the
//!   track's exact curvature (track.rs) and the speed caps (speed.rs) bound the robot's turn
//!   rate and speed on it. Only where even that does not fit does the robot hold the narrower
//!   level there (a column at the start then drops its followers back behind the start, which
//!   the free track there may not allow). A robot at its nominal offset at the start can itself
//!   be what does not fit once the robots ahead make it start dropped back: the orchestrator
//!   (planner.rs) then plans the offsets again without steep ends, and keeps that plan's result;
//!   where neither fits, both once more with the robots on the reference line first in priority
//!   (a rear robot already on the line keeps its place in the column the others narrow into).

use super::profile::{Blend, OffsetProfile, Transition};
use super::shape::{Formation, RobotSpec};
use super::track::Track;
use crate::error::{mm, Endpoint, PlanError};
use crate::obstacles::{floor_i64, ObstacleMap};
use nalgebra::{Point2, Vector2};

/// The fractions of its nominal offset a robot tries, widest first.
const LEVELS: [f64; 5] = [1.0, 0.75, 0.5, 0.25, 0.0];

/// A curvature step smaller than this (1/m) is rounding, not a joint.
pub(super) const CURVATURE_JUMP: f64 = 1e-9;

/// The levels of a robot's offset that the planner tries, as a message names them.
const LEVELS_TRIED: &str = "nominal, narrowed to 75/50/25 %, column";

pub(super) fn does_not_fit(track: &Track, robot: &RobotSpec, at: Endpoint, s: f64) -> PlanError {
    let (pose, _) = track.pose(s);
    PlanError::FormationDoesNotFit {
        at,
        robot: robot.name.clone(),
        x_m: mm(pose.position.x),
        y_m: mm(pose.position.y),
        levels: LEVELS_TRIED,
    }
}

pub(super) fn blocked_error(track: &Track, robot: &RobotSpec, s: f64) -> PlanError {
    let (pose, _) = track.pose(s);
    PlanError::FormationBlocked {
        robot: robot.name.clone(),
        s_m: mm(s),
        x_m: mm(pose.position.x),
        y_m: mm(pose.position.y),
    }
}

/// Chunks tested at once (at the nominal level, or the reference line) before they are tested
/// one by one: a band over the union of chunks contains each chunk's band (the same offsets on
/// a part of the track), so where the union is free every chunk is, by one test instead of
/// several; only where it is not are the chunks tested one by one, which finds the same levels.
const BLOCK_CHUNKS: usize = 8;

/// A robot that drives on the reference line: its whole track must be clear.
pub(super) fn check_column(
    map: &ObstacleMap,
    track: &Track,
    r: &RobotSpec,
    chunk: f64,
    margin: f64,
    s0: f64,
    s1: f64,
) -> Result<(), PlanError> {
    let clearance = r.radius_m + margin;
    let mut s = s0;
    // The end of the current block of chunks and whether one test proved all of them free.
    let (mut block_end, mut block_free) = (s0, false);
    while s < s1 {
        let e = (s + chunk).min(s1);
        if s >= block_end {
            // The same chunk ends as the walk below computes them.
            let mut end = e;
            for _ in 1..BLOCK_CHUNKS {
                end = (end + chunk).min(s1);
            }
            block_end = end;
            block_free = end > e && track.band_is_free(map, s, end, 0.0, 0.0, clearance, 0.0);
        }
        if !block_free && !track.band_is_free(map, s, e, 0.0, 0.0, clearance, 0.0) {
            if s <= s0 {
                return Err(does_not_fit(track, r, Endpoint::Start, s));
            }
            if e >= s1 {
                return Err(does_not_fit(track, r, Endpoint::Goal, s));
            }
            return Err(blocked_error(track, r, s));
        }
        s = e;
    }
    Ok(())
}

/// The lateral profile of one robot: the largest level of its nominal offset that each chunk of
/// its track allows, grouped into constrictions with transitions before and after; with
/// `steep_ends`, steeper transitions at a crowded start or goal (module docs).
#[allow(clippy::too_many_arguments)]
pub(super) fn plan_lateral(
    map: &ObstacleMap,
    track: &Track,
    r: &RobotSpec,
    chunk: f64,
    margin: f64,
    blend: Blend,
    total: f64,
    steep_ends: bool,
) -> Result<OffsetProfile, PlanError> {
    let (s0, s1) = (r.p_m, total + r.p_m);
    let clearance = r.radius_m + margin;
    // Where no width change may be: arc lengths where the path's curvature jumps (the extensions
    // have none) and the clothoids, where it varies; as intervals in order (a jump is `[s, s]`).
    let mut joints: Vec<(f64, f64)> = Vec::new();
    let (mut at, mut k_prev) = (0.0, 0.0);
    for piece in track.path.pieces() {
        let (k0, k1) = piece.end_curvatures();
        let len = piece.length_m();
        if (k0 - k_prev).abs() > CURVATURE_JUMP {
            joints.push((at, at));
        }
        if (k1 - k0).abs() > CURVATURE_JUMP {
            match joints.last_mut() {
                Some(last) if last.1 >= at => last.1 = at + len,
                _ => joints.push((at, at + len)),
            }
        }
        k_prev = k1;
        at += len;
    }
    if k_prev.abs() > CURVATURE_JUMP {
        joints.push((at, at));
    }
    let n = ((s1 - s0) / chunk).ceil().max(1.0) as usize;
    let bounds = |c: usize| (s0 + c as f64 * chunk, (s0 + (c + 1) as f64 * chunk).min(s1));
    // Level index allowed in each chunk (0 = nominal).
    let mut level = vec![0usize; n];
    // The chunks of the current block and whether one test proved all of them free.
    let (mut block_end, mut block_free) = (0, false);
    // The track's piece where the last chunk end was looked up (chunks come in order).
    let mut hint = 0;
    // The chunks before `run_end` (in the current block) and the level one test over their
    // union proved free (`LEVELS.len()`: none).
    let (mut run_end, mut run_level) = (0, LEVELS.len());
    // The last chunk end looked at: its arc length, the robot's place at offset 0 and the
    // normal there, and the witnesses found there per level.
    type End = (Point2<f64>, Vector2<f64>, [Option<bool>; LEVELS.len()]);
    let mut last_end: Option<(f64, End)> = None;
    for (c, lv) in level.iter_mut().enumerate() {
        let (a, b) = bounds(c);
        if c >= block_end {
            let last = (c + BLOCK_CHUNKS).min(n) - 1;
            block_end = last + 1;
            block_free = last > c
                && track.band_is_free(map, a, bounds(last).1, r.q_m, r.q_m, clearance, margin);
        }
        if block_free {
            // Free at the nominal level (0).
            continue;
        }
        let known = if c < run_end { run_level } else { LEVELS.len() };
        // The robot's place at the chunk's ends at offset 0 and the normal there, for a witness
        // that a level is blocked (on the track, not on the straight extensions).
        // With the witnesses found there per level (asked lazily); the chunk's start is the
        // previous chunk's end (the same arc length), whose place and witnesses are kept.
        let mut ends = (a >= 0.0 && b <= track.length()).then(|| {
            let start = match last_end {
                Some(e) if e.0.to_bits() == a.to_bits() => e.1,
                _ => {
                    let (pa, _, na) = track.pose_and_normal_from(a, &mut hint);
                    (pa.position, na, [None; LEVELS.len()])
                }
            };
            let (pb, _, nb) = track.pose_and_normal_from(b, &mut hint);
            [start, (pb.position, nb, [None; LEVELS.len()])]
        });
        let found = LEVELS.iter().enumerate().position(|(l, &f)| {
            let q = f * r.q_m;
            // A level whose robot surely overlaps an occupied cell at an end of the chunk is one
            // the band test rejects: skipped without it (a rejected band test changes nothing
            // later, so the levels found are the same).
            if ends.as_mut().is_some_and(|e| {
                e.iter_mut().any(|(p, n, witness)| {
                    *witness[l].get_or_insert_with(|| surely_blocked(map, *p + q * *n, clearance))
                })
            }) {
                return false;
            }
            // Inside a run proven free at this level: the chunk's band is part of the run's.
            l == known || track.band_is_free(map, a, b, q, q, clearance, margin)
        });
        last_end = ends.map(|e| (b, e[1]));
        match found {
            Some(l) => {
                *lv = l;
                // A narrower level found by its own test: the rest of the block most likely
                // needs the same one, so one test over their union first (where it is free,
                // each of those chunks is at that level, as in the block test at nominal; the
                // wider levels are still tried first chunk by chunk).
                if l > 0 && l != known && c + 1 < block_end {
                    let (a1, _) = bounds(c + 1);
                    let q = LEVELS[l] * r.q_m;
                    if c + 2 < block_end
                        && track.band_is_free(
                            map,
                            a1,
                            bounds(block_end - 1).1,
                            q,
                            q,
                            clearance,
                            margin,
                        )
                    {
                        (run_end, run_level) = (block_end, l);
                    }
                }
            }
            None if c == 0 || c + 1 == n => {
                return Err(does_not_fit(
                    track,
                    r,
                    if c == 0 {
                        Endpoint::Start
                    } else {
                        Endpoint::Goal
                    },
                    a,
                ))
            }
            None => return Err(blocked_error(track, r, a)),
        }
    }
    if level.iter().all(|&l| l == 0) {
        return Ok(OffsetProfile::constant(r.q_m, blend));
    }
    // The band each chunk has been proven free for, bit for bit as `band_is_free` was asked
    // (first the scan's level, then the last profile range that passed): the check below asks
    // again only where the profile's range there has changed, since the same question has the
    // same answer.
    let mut proven: Vec<(f64, f64)> = level
        .iter()
        .map(|&l| (LEVELS[l] * r.q_m, LEVELS[l] * r.q_m))
        .collect();
    // A constriction at the start or the goal: the robot starts (ends) at the narrower level
    // and widens (narrows) as soon (as late) as the map allows.
    // Curvature the robot may spend on a width change.
    let kappa = 0.5 * r.limits.omega_max_radps / r.limits.v_max_mps;
    let transition_length = |dq: f64| {
        let dq = dq.abs();
        (blend.max_second_derivative() * dq / kappa)
            .sqrt()
            .max(2.0 * blend.max_first_derivative() * dq)
            .max(chunk)
    };
    // A steeper width change, only where the gentle one does not fit between the start (goal)
    // and a constriction: `|q'| <= 1` (the robot then drives at most 45 degrees off its track).
    // Its curvature is the track's exact one (track.rs) and the speed caps (speed.rs) slow the
    // reference for it, so it costs speed there, never a limit.
    let steep_length = |dq: f64| (blend.max_first_derivative() * dq.abs()).max(chunk);
    // What two constrictions need between them to stay two: a widening, a hold at nominal as
    // long as the longer transition, a narrowing (the merge rule, module docs).
    let needed_between = |widen: f64, narrow: f64| widen + widen.max(narrow) + narrow;
    // Constrictions: runs of chunks below nominal, [first, last] chunk indices and level.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    let mut c = 0;
    while c < n {
        if level[c] == 0 {
            c += 1;
            continue;
        }
        let first = c;
        let mut lv = 0;
        while c < n && level[c] != 0 {
            lv = lv.max(level[c]);
            c += 1;
        }
        runs.push((first, c - 1, lv));
    }
    // Build the transitions, merging runs whose transitions would overlap; widen the approach
    // until the transition band itself is clear.
    loop {
        let mut profile = OffsetProfile::constant(r.q_m, blend);
        let mut merged: Vec<(f64, f64, f64)> = Vec::new(); // (start of narrow, end of narrow, q_f)
        for &(first, last, lv) in &runs {
            let (a, _) = bounds(first);
            let (_, b) = bounds(last);
            let qf = LEVELS[lv] * r.q_m;
            match merged.last_mut() {
                Some(m)
                    if a - needed_between(
                        transition_length(r.q_m - m.2),
                        transition_length(r.q_m - qf),
                    ) <= m.1 =>
                {
                    m.1 = b;
                    if qf.abs() < m.2.abs() {
                        m.2 = qf;
                    }
                }
                _ => merged.push((a, b, qf)),
            }
        }
        // A width change across a curvature jump of the path would kink the robot's track
        // (its tangent (1 - qK) T + q' N jumps with K while q' != 0), and one on a clothoid would
        // turn the robot by q q' K' / Q^2 more per metre than the track's curvature formula
        // (track.rs, exact where K' = 0) says: slide narrowing transitions earlier and widening
        // ones later until none overlaps a joint or a clothoid.
        let clear_of_joints = |x0: f64, x1: f64| {
            let k = joints.partition_point(|&(_, b)| b <= x0);
            joints.get(k).is_none_or(|&(a, b)| !(a < x1 && b > x0))
        };
        // (in start, in end, out start, out end, q_f, from the start, to the goal)
        let mut narrow: Vec<(f64, f64, f64, f64, f64, bool, bool)> = Vec::new();
        for &(a, b, qf) in &merged {
            let len = transition_length(r.q_m - qf);
            let mut end_in = a;
            while !clear_of_joints(end_in - len, end_in) && end_in - len > s0 {
                end_in -= chunk;
            }
            let mut start_out = b;
            while !clear_of_joints(start_out, start_out + len) && start_out + len < s1 {
                start_out += chunk;
            }
            // No room for the gentle transition after the start (before the goal): a steeper
            // one from the start (to the goal) where it fits, else hold the level there.
            let steep = steep_length(r.q_m - qf);
            let gentle_in = end_in - len >= s0 + 1e-9;
            let mut start_in = end_in - len;
            let mut steep_in = false;
            if !gentle_in && steep_ends {
                if let Some((x0, x1)) = steep_fit(a, s0, len, steep, -chunk, &clear_of_joints) {
                    (start_in, end_in, steep_in) = (x0, x1, true);
                }
            }
            let gentle_out = start_out + len <= s1 - 1e-9;
            let mut end_out = start_out + len;
            let mut steep_out = false;
            if !gentle_out && steep_ends {
                if let Some((x0, x1)) = steep_fit(b, s1, len, steep, chunk, &clear_of_joints) {
                    (start_out, end_out, steep_out) = (x1, x0, true);
                }
            }
            let from_start = !gentle_in && !steep_in;
            let to_goal = !gentle_out && !steep_out;
            match narrow.last_mut() {
                // The widening of the previous constriction would overlap this narrowing: stay
                // narrow (the merge rule: two constrictions closer than a widening and a
                // narrowing are one).
                Some(prev)
                    if from_start
                        || prev.2 + needed_between(transition_length(r.q_m - prev.4), len)
                            > end_in =>
                {
                    prev.2 = start_out;
                    prev.3 = end_out;
                    prev.6 = to_goal;
                    if qf.abs() < prev.4.abs() {
                        prev.4 = qf;
                    }
                }
                _ => narrow.push((
                    start_in, end_in, start_out, end_out, qf, from_start, to_goal,
                )),
            }
        }
        for &(in_start, in_end, out_start, out_end, qf, from_start, to_goal) in &narrow {
            if from_start {
                profile.base = qf;
            } else {
                profile.push(Transition {
                    start: in_start,
                    end: in_end,
                    to: qf,
                });
            }
            if !to_goal {
                profile.push(Transition {
                    start: out_start,
                    end: out_end,
                    to: r.q_m,
                });
            }
        }
        // A width change that would begin before the start (end after the goal): hold the
        // narrower level there instead.
        while profile.transitions.first().is_some_and(|t| t.start < s0) {
            profile.base = profile.transitions.remove(0).to;
        }
        while profile.transitions.last().is_some_and(|t| t.end > s1) {
            profile.transitions.pop();
        }
        // Check every chunk against the real profile's range there. Where a chunk's range has
        // changed, the block of chunks from it is tested first with the profile's range over
        // their union (a band containing each chunk's band, as in the scan): where that is
        // free, so is every chunk of it; else the chunks are tested one by one.
        let mut bad = None;
        let ordered = profile.is_ordered();
        let (mut block_end, mut block_free) = (0, false);
        // The transitions that end at or before the chunk's start (chunks come in order).
        let mut passed = 0;
        for (c, known) in proven.iter_mut().enumerate() {
            let (a, b) = bounds(c);
            let (lo, hi) = range_from(&profile, a, b, ordered, &mut passed);
            if known.0.to_bits() == lo.to_bits() && known.1.to_bits() == hi.to_bits() {
                continue;
            }
            if c >= block_end {
                let last = (c + BLOCK_CHUNKS).min(n) - 1;
                block_end = last + 1;
                block_free = last > c && {
                    let end = bounds(last).1;
                    let (lo, hi) = profile.range_in(a, end, ordered);
                    track.band_is_free(map, a, end, lo, hi, clearance, margin)
                };
            }
            if !block_free && !track.band_is_free(map, a, b, lo, hi, clearance, margin) {
                bad = Some(c);
                break;
            }
            *known = (lo, hi);
        }
        match bad {
            None => {
                if profile.transitions.first().is_some_and(|t| t.start < s0)
                    || profile.transitions.last().is_some_and(|t| t.end > s1)
                {
                    // The width change does not fit between the start and the goal.
                    return Err(blocked_error(track, r, s0));
                }
                return Ok(profile);
            }
            Some(c) => {
                // Mark the chunk as needing the lowest level next to its nearest run and retry.
                let bad_s = bounds(c).0;
                let run = runs
                    .iter()
                    .enumerate()
                    .min_by(|x, y| {
                        let dist = |&(_, &(f, l, _)): &(usize, &(usize, usize, usize))| {
                            let (a, _) = bounds(f);
                            let (_, b) = bounds(l);
                            (a - bad_s).abs().min((bad_s - b).abs())
                        };
                        dist(x).total_cmp(&dist(y))
                    })
                    .map(|(k, _)| k)
                    .expect("at least one run");
                let (f, l, lv) = runs[run];
                let widened = (
                    f.min(c),
                    l.max(c),
                    if lv < LEVELS.len() - 1 { lv + 1 } else { lv },
                );
                if widened == runs[run] {
                    if c == 0 || c + 1 == n {
                        let at = if c == 0 {
                            Endpoint::Start
                        } else {
                            Endpoint::Goal
                        };
                        return Err(does_not_fit(track, r, at, bad_s));
                    }
                    return Err(blocked_error(track, r, bad_s));
                }
                runs[run] = widened;
                runs.sort_unstable();
            }
        }
    }
}

/// [`OffsetProfile::range_in`] over `[a, b]` (`a < b`) for chunks in increasing order:
/// `passed` counts the transitions that end at or before `a` (start with 0; with `ordered`,
/// what `range_in`'s binary search finds). Where no transition meets `(a, b)`, the profile is
/// constant there and the range is that value, as `range_in` finds it (its two evaluations give
/// it and no boundary lies inside), without the search and the evaluations; else `range_in`.
fn range_from(
    profile: &OffsetProfile,
    a: f64,
    b: f64,
    ordered: bool,
    passed: &mut usize,
) -> (f64, f64) {
    if !ordered {
        return profile.range_in(a, b, false);
    }
    let ts = &profile.transitions;
    while ts.get(*passed).is_some_and(|t| t.end <= a) {
        *passed += 1;
    }
    match ts.get(*passed) {
        Some(t) if t.start < b => profile.range_in(a, b, true),
        _ => {
            let v = match *passed {
                0 => profile.base,
                k => ts[k - 1].to,
            };
            (v, v)
        }
    }
}

/// Witnesses closer than this (cells) to the disc's edge do not count: rounding of the place
/// and of the exact tests stays far below it.
const WITNESS_MARGIN_CELLS: f64 = 1e-6;

/// Whether a disc of radius `clearance_m` around `x` surely overlaps an occupied square or the
/// map border: an occupied cell (cells outside the map are) comes closer than the radius (less
/// [`WITNESS_MARGIN_CELLS`]). Then every band test whose offset curve passes through `x` with
/// that clearance rejects it (the exact tests never accept an overlap; the quick accepts prove
/// a clearance), and a rejected band test leaves the track's memo of free stretches as it was.
/// `false` says nothing; so does a disc wider than two cells (not searched).
fn surely_blocked(map: &ObstacleMap, x: nalgebra::Point2<f64>, clearance_m: f64) -> bool {
    let grid = map.grid();
    let (u, v) = grid.to_cell_units(x);
    let limit = clearance_m / grid.resolution_m() - WITNESS_MARGIN_CELLS;
    if !(u.is_finite() && v.is_finite() && limit > 0.0 && limit <= 2.0) {
        return false;
    }
    // Far outside the map: not searched (the conversion to cells would saturate).
    let span = (grid.width().max(grid.height()) + 4) as f64;
    if !(u.abs() < span && v.abs() < span) {
        return false;
    }
    let (x0, x1) = (floor_i64(u - limit), floor_i64(u + limit));
    let (y0, y1) = (floor_i64(v - limit), floor_i64(v + limit));
    for jy in y0..=y1 {
        for jx in x0..=x1 {
            if grid.is_occupied(jx, jy) {
                let (sx, sy) = (jx as f64, jy as f64);
                let dx = (sx - u).max(0.0).max(u - (sx + 1.0));
                let dy = (sy - v).max(0.0).max(v - (sy + 1.0));
                if dx * dx + dy * dy < limit * limit {
                    return true;
                }
            }
        }
    }
    false
}

/// Re-spacing moves robots along their tracks, past the stretches [`plan_lateral`] tested
/// (behind the start, past the goal): tests each re-spaced robot's whole track again with its
/// final profiles.
///
/// A robot with a lateral offset is tested in the chunks of [`plan_lateral`]'s grid
/// (`p_m + k chunk`, cut at the ends of its track): a chunk that is one of the chunks
/// [`plan_lateral`] checked against this very profile is the same band test with the same
/// answer (free), so only the chunks the re-spacing moved the robot onto are tested. A robot on
/// the reference line ([`check_column`], no inner limit there) is tested chunk by chunk from its
/// start as before.
#[allow(clippy::too_many_arguments)]
pub(super) fn retest_respaced(
    map: &ObstacleMap,
    track: &Track,
    formation: &Formation,
    q_profiles: &[OffsetProfile],
    p_profiles: &[OffsetProfile],
    chunk: f64,
    margin: f64,
    total: f64,
) -> Result<(), PlanError> {
    for (i, r) in formation.robots().iter().enumerate() {
        if p_profiles[i].is_constant() && p_profiles[i].base == r.p_m {
            continue;
        }
        // The robot's arc length s = d + p(d) increases with d (|p'| < 1, spacing.rs): over
        // d in [0, total] it covers [p(0), total + p(total)].
        let (s0, s1) = (
            p_profiles[i].eval(0.0).0,
            total + p_profiles[i].eval(total).0,
        );
        let q_ordered = q_profiles[i].is_ordered();
        // plan_lateral's grid and the number of its chunks (its `bounds`).
        let (g0, g1) = (r.p_m, total + r.p_m);
        let n_lateral = ((g1 - g0) / chunk).ceil().max(1.0) as i64;
        let on_grid = r.q_m != 0.0;
        let mut k = ((s0 - g0) / chunk).floor() as i64;
        let mut a = s0;
        while a < s1 {
            let b = if on_grid {
                // The grid point after `a` (rounding may put `a` on or past the next one).
                while g0 + (k + 1) as f64 * chunk <= a {
                    k += 1;
                }
                (g0 + (k + 1) as f64 * chunk).min(s1)
            } else {
                (a + chunk).min(s1)
            };
            let checked = on_grid && (0..n_lateral).contains(&k) && {
                let (ga, gb) = (g0 + k as f64 * chunk, (g0 + (k + 1) as f64 * chunk).min(g1));
                a.to_bits() == ga.to_bits() && b.to_bits() == gb.to_bits()
            };
            if checked {
                a = b;
                continue;
            }
            let (lo, hi) = q_profiles[i].range_in(a, b, q_ordered);
            if !track.band_is_free(map, a, b, lo, hi, r.radius_m + margin, margin) {
                return Err(if a <= s0 + chunk {
                    does_not_fit(track, r, Endpoint::Start, a)
                } else if b >= s1 - chunk {
                    does_not_fit(track, r, Endpoint::Goal, a)
                } else {
                    blocked_error(track, r, a)
                });
            }
            a = b;
        }
    }
    Ok(())
}

/// A width change steeper than the gentle one of length `len`, at least `steep` long, between
/// `from` (a constriction's edge) and `limit` (the start or the goal), clear of the path's
/// joints: tried from the constriction outwards in steps of `step` (negative towards the start).
/// Returns (the end at the limit's side, the end at the constriction's side), each inside
/// `[limit, from]` (or `[from, limit]`).
fn steep_fit(
    from: f64,
    limit: f64,
    len: f64,
    steep: f64,
    step: f64,
    clear_of_joints: &impl Fn(f64, f64) -> bool,
) -> Option<(f64, f64)> {
    let room = |x: f64| (x - limit).abs();
    let mut edge = from;
    while room(edge) >= steep {
        // The longest clear transition ending at `edge`, up to `len`.
        let mut far = if step < 0.0 {
            (edge - len).max(limit)
        } else {
            (edge + len).min(limit)
        };
        while (far - edge).abs() >= steep {
            let (x0, x1) = if step < 0.0 { (far, edge) } else { (edge, far) };
            if clear_of_joints(x0, x1) {
                return Some((far, edge));
            }
            far -= step;
        }
        edge += step;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;
    use crate::smooth::{cc_turn, Line, Piece, Pose};
    use crate::trajectory::ReferencePath;
    use nalgebra::Point2;

    /// A witness at a chunk's end at some offset means the band test of that chunk at that
    /// offset rejects it, on lines, arcs and clothoids; witnesses occur often on a cluttered map.
    #[test]
    fn a_witness_means_the_band_test_rejects() {
        let (w, h) = (40, 40);
        let mut rnd = crate::test_rng::unit_lcg(424242);
        let cells: Vec<bool> = (0..w * h).map(|_| rnd() < 0.1).collect();
        let grid = OccupancyGrid::new(w, h, 0.5, Point2::origin(), &cells).unwrap();
        let map = ObstacleMap::new(&grid);
        let turn = cc_turn(Pose::new(12.0, 2.0, 0.0), 2.0, 0.5, 0.3);
        let mut pieces = vec![Piece::Line(Line {
            start: Point2::new(2.0, 2.0),
            end: Point2::new(12.0, 2.0),
        })];
        pieces.extend(turn.pieces.iter().flatten().copied());
        let end = turn.end.position + 8.0 * turn.end.direction();
        pieces.push(Piece::Line(Line {
            start: turn.end.position,
            end,
        }));
        let path = ReferencePath::from_pieces(&pieces);
        let (mut witnesses, mut free) = (0, 0);
        for _ in 0..20_000 {
            let track = Track::new(&path);
            let a = rnd() * (track.length() - 0.3);
            let b = a + 0.02 + rnd() * 0.28;
            let q = -0.9 + rnd() * 1.8;
            let clearance = 0.05 + rnd() * 0.3;
            let mut hint = 0;
            let blocked = [a, b].iter().any(|&s| {
                let (p, _, n) = track.pose_and_normal_from(s, &mut hint);
                surely_blocked(&map, p.position + q * n, clearance)
            });
            let passes = track.band_is_free(&map, a, b, q, q, clearance, 0.05);
            assert!(
                !(blocked && passes),
                "a = {a}, b = {b}, q = {q}, c = {clearance}"
            );
            witnesses += usize::from(blocked);
            free += usize::from(passes);
        }
        assert!(witnesses > 2000 && free > 2000, "{witnesses} {free}");
        assert!(!surely_blocked(&map, Point2::new(f64::NAN, 1.0), 0.2));
    }
}
