//! Planning a formation (DESIGN.md sections 7 and 8): the reference trajectory, then, robot by
//! robot in priority order, the lateral offset `q_i(s)` that the map allows (narrow, or a column
//! at `q = 0`, with transitions before and after each constriction), then along-path re-spacing
//! `p_i(d)` where robots would come too close, then a reference speed law slow enough for every
//! robot's limits, and finally each robot's sampled trajectory.
//!
//! Decisions where the design is silent:
//! - The reference path is planned with the clearance of the robot at the reference point (or of
//!   the largest robot if the reference is virtual): every robot can always fall back to `q = 0`.
//! - Offsets are tested on the map exactly, in chunks of `chunk_m` of the robot's own track, at the
//!   levels `q0 * [1, 0.75, 0.5, 0.25, 0]`; a constriction takes the lowest level any of its chunks
//!   needs; transitions are as long as the robot's curvature limit `omega_max / v_max` asks (half
//!   of it, the rest is left for the path's own curvature) and at least `3 |dq|`.
//! - Separation is checked on the reference distance `d` (positions depend only on `d`) at steps
//!   of `chunk_m / 4`, with a Lipschitz allowance so that it holds between the samples too; the
//!   lower-priority robot of a pair that comes too close drops back along the path.
//! - The reference speed is capped, on sub-pieces of at most `cap_step_m`, so that every robot's
//!   speed, turn rate and acceleration stay within its limits.

use super::profile::{Blend, OffsetProfile, Transition};
use super::shape::Formation;
use super::track::{RobotState, Track};
use crate::error::Endpoint;
use crate::error::{check_non_negative, check_positive, PlanError};
use crate::obstacles::ObstacleMap;
use crate::plan::{
    search_between, smooth_between, PlanOptions, PlanStats, PlanWorkspace, RouteEnd, RouteOptions,
    Smoothing,
};
use crate::search::{Children, SearchOptions};
use crate::smooth::formation_radius_floor;
use crate::trajectory::{ReferencePath, ReferenceTrajectory, SpeedLaw, SpeedLimits};
use nalgebra::{Point2, Vector2};

/// Options of [`plan_formation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationOptions {
    /// The reference plan (search, smoothing). Its clearance and radius floor are set from the
    /// formation; its speed law is replaced by the capped fastest law. Default: the paper's ring
    /// search (`k = 4`) rather than the library's default jump point search, whose way-points sit
    /// on the clearance boundary at every corner: on the route test (`tests/formation_maps.rs`)
    /// the ring's paths let 26 of 28 open-space formation routes plan, the jump search's 24.
    pub reference: PlanOptions,
    /// Extra distance kept from obstacles and between robots, metres (`>= 0`). Default 0.05.
    pub margin_m: f64,
    /// Blend of the offset transitions. Default [`Blend::Cubic`] (the paper's).
    pub blend: Blend,
    /// Sampling step of the robot trajectories, seconds (`> 0`). Default 0.05.
    pub dt_s: f64,
    /// Chunk of track tested at once, metres; `None` (default) is half the smallest robot radius.
    pub chunk_m: Option<f64>,
    /// Longest sub-piece of the reference for the speed caps, metres (`> 0`). Default 0.25.
    pub cap_step_m: f64,
    /// The smoothing of the reference. Default [`Smoothing::ContinuousCurvature`]: every robot's
    /// speed and turn rate are then continuous.
    pub smoothing: Smoothing,
    /// Sharpness of the clothoids, 1/m^2; `None` (default) from the robots' limits:
    /// `min a_max / (2 max(|q|, 0.25 m) v_max^2)`, so that the speed change `q dK/dt` an offset
    /// robot sees in a turn costs at most half its acceleration budget at full speed.
    pub sharpness_per_m2: Option<f64>,
    /// Extra clearance of the search beyond the reference robot's, metres (`>= 0`): room for
    /// the turns to leave the polyline. Default 0.1.
    pub extra_search_margin_m: f64,
}

impl Default for FormationOptions {
    fn default() -> Self {
        FormationOptions {
            reference: PlanOptions {
                search: SearchOptions {
                    children: Children::Ring,
                    ..SearchOptions::default()
                },
                ..PlanOptions::default()
            },
            margin_m: 0.05,
            blend: Blend::Cubic,
            dt_s: 0.05,
            chunk_m: None,
            cap_step_m: 0.25,
            smoothing: Smoothing::ContinuousCurvature,
            sharpness_per_m2: None,
            extra_search_margin_m: 0.1,
        }
    }
}

/// One sample of a robot's trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotSample {
    /// Time, seconds.
    pub t_s: f64,
    /// The state.
    pub state: RobotState,
}

/// A planned formation.
#[derive(Debug, Clone)]
pub struct FormationPlan {
    /// The reference trajectory (with the capped speed law).
    pub reference: ReferenceTrajectory,
    /// Lateral offset of each robot over its own track arc length.
    pub q_profiles: Vec<OffsetProfile>,
    /// Along-path offset of each robot over the reference distance `d`.
    pub p_profiles: Vec<OffsetProfile>,
    /// Sampled trajectory of each robot, from rest at `t = 0` to rest at the end.
    pub samples: Vec<Vec<RobotSample>>,
    /// Shapes the formation takes in order, e.g. `["wedge", "column", "wedge"]`.
    pub shapes: Vec<String>,
    /// Indices of the robots whose `q` changed.
    pub adjusted: Vec<usize>,
    /// Statistics of the reference plan.
    pub reference_stats: PlanStats,
}

const LEVELS: [f64; 5] = [1.0, 0.75, 0.5, 0.25, 0.0];

/// Extra clearance of the smoothed reference over the band tests, metres (see its use).
const REFERENCE_SLACK_M: f64 = 0.005;

/// A curvature step smaller than this (1/m) is rounding, not a joint.
const CURVATURE_JUMP: f64 = 1e-9;

/// Most samples per robot a plan may have ([`PlanError::TooManySamples`] beyond).
pub const MAX_SAMPLES: usize = 4_000_000;

/// Everything [`plan_formation_in`] needs for one map size, reused across calls.
#[derive(Debug, Clone)]
pub struct FormationWorkspace {
    plan: PlanWorkspace,
}

impl FormationWorkspace {
    /// A workspace for maps of `width x height` cells.
    ///
    /// Errors: as [`PlanWorkspace::new`].
    pub fn new(width: usize, height: usize) -> Result<Self, PlanError> {
        Ok(FormationWorkspace {
            plan: PlanWorkspace::new(width, height)?,
        })
    }

    /// The plan workspace (search and reference of the last plan).
    pub fn plan(&self) -> &PlanWorkspace {
        &self.plan
    }
}

/// Plans `formation` from `start` to `goal` (of the reference point: [`Pose`]s or
/// [`RouteEnd`]s, whose heading may be left free). Builds a [`FormationWorkspace`] and calls
/// [`plan_formation_in`].
///
/// Errors: everything [`plan_reference_between`] returns; bad options;
/// [`PlanError::FormationDoesNotFit`] when even a column does not fit at the start or goal;
/// [`PlanError::FormationBlocked`] when a robot cannot pass even at `q = 0`.
///
/// [`Pose`]: crate::smooth::Pose
pub fn plan_formation(
    map: &ObstacleMap,
    formation: &Formation,
    start: impl Into<RouteEnd>,
    goal: impl Into<RouteEnd>,
    opts: &FormationOptions,
) -> Result<FormationPlan, PlanError> {
    let grid = map.grid();
    let mut ws = FormationWorkspace::new(grid.width(), grid.height())?;
    plan_formation_in(&mut ws, map, formation, start, goal, opts)
}

/// [`plan_formation`] in a caller's workspace (for a map of the workspace's size).
pub fn plan_formation_in(
    ws: &mut FormationWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: impl Into<RouteEnd>,
    goal: impl Into<RouteEnd>,
    opts: &FormationOptions,
) -> Result<FormationPlan, PlanError> {
    let (start, goal) = (start.into(), goal.into());
    check_non_negative("margin_m", opts.margin_m)?;
    check_positive("dt_s", opts.dt_s)?;
    check_positive("cap_step_m", opts.cap_step_m)?;
    check_non_negative("extra_search_margin_m", opts.extra_search_margin_m)?;
    let robots = formation.robots();
    let min_radius = robots
        .iter()
        .map(|r| r.radius_m)
        .fold(f64::INFINITY, f64::min);
    let chunk = match opts.chunk_m {
        Some(c) => check_positive("chunk_m", c)?,
        None => min_radius / 2.0,
    };
    let margin = opts.margin_m;
    let reference_robot = robots.iter().find(|r| r.p_m == 0.0 && r.q_m == 0.0);
    let ref_clearance = reference_robot.map_or(formation.max_radius_m(), |r| r.radius_m) + margin;
    let sharpness = match opts.sharpness_per_m2 {
        Some(v) => check_positive("sharpness_per_m2", v)?,
        None => robots
            .iter()
            .map(|r| {
                r.limits.a_max_mps2
                    / (2.0 * formation.max_abs_q_m().max(0.25) * r.limits.v_max_mps.powi(2))
            })
            .fold(f64::INFINITY, f64::min),
    };
    let route = RouteOptions {
        smoothing: opts.smoothing,
        sharpness_per_m2: sharpness,
        extra_search_margin_m: opts.extra_search_margin_m,
    };

    // The reference: the formation's radius floor first; where that cannot be smoothed, the
    // robots' own floor (they narrow where the path turns tighter, section 5).
    let ws = &mut ws.plan;
    let mut ref_opts = opts.reference;
    // The smoothing clears the reference robot by a little more than the later band tests ask,
    // so that their covering arcs (which deviate by up to 2 mm from a clothoid, smooth/clothoid.rs)
    // always accept the parts of a piece the smoothing accepted whole.
    ref_opts.smooth.clearance_m = ref_clearance + REFERENCE_SLACK_M;
    let robot_floor = ref_opts.smooth.min_turning_radius_m;
    let floor = formation_radius_floor(robot_floor, formation.max_abs_q_m(), margin);
    ref_opts.smooth.min_turning_radius_m = floor;
    ref_opts.smooth.turning_radius_m = ref_opts.smooth.turning_radius_m.max(floor);
    // The search does not depend on the turning radius: the fallback re-smooths the same path.
    let searched = search_between(ws, map, start, goal, &ref_opts, &route)?;
    let reference_stats = match smooth_between(ws, map, start, goal, &ref_opts, &route, searched) {
        Err(PlanError::SmoothingFailed { .. }) if floor > robot_floor => {
            ref_opts.smooth.min_turning_radius_m = robot_floor;
            smooth_between(ws, map, start, goal, &ref_opts, &route, searched)?
        }
        other => other?,
    };
    let path = ReferencePath::from_pieces(ws.trajectory().path().pieces());
    let track = Track::new(&path);
    let total = track.length();

    // Lateral offsets, robot by robot in priority order.
    let order = formation.priority_order();
    let mut q_profiles: Vec<OffsetProfile> = robots
        .iter()
        .map(|r| OffsetProfile::constant(r.q_m, opts.blend))
        .collect();
    for &i in &order {
        let r = &robots[i];
        if r.q_m == 0.0 {
            check_column(map, &track, r, chunk, margin, r.p_m, total + r.p_m)?;
            continue;
        }
        q_profiles[i] = plan_lateral(map, &track, r, chunk, margin, opts.blend, total)?;
    }

    // Along-path re-spacing where robots would come too close.
    let mut p_profiles: Vec<OffsetProfile> = robots
        .iter()
        .map(|r| OffsetProfile::constant(r.p_m, opts.blend))
        .collect();
    if let Some((i, j, d)) = respace(
        formation,
        &track,
        &q_profiles,
        &mut p_profiles,
        chunk,
        margin,
        total,
        &order,
    ) {
        return Err(PlanError::RobotsTooClose {
            first: robots[j].name.clone(),
            second: robots[i].name.clone(),
            d_m: d,
        });
    }

    // Re-spacing moves robots along their tracks, past the stretches tested above (behind the
    // start, past the goal): test each robot's whole track again with its final profiles.
    for (i, r) in robots.iter().enumerate() {
        if p_profiles[i].is_constant() && p_profiles[i].base == r.p_m {
            continue;
        }
        let (p_lo, p_hi) = p_profiles[i].range(f64::NEG_INFINITY, f64::INFINITY);
        let (s0, s1) = (p_lo.min(r.p_m), total + p_hi.max(r.p_m));
        let mut a = s0;
        while a < s1 {
            let b = (a + chunk).min(s1);
            let (lo, hi) = q_profiles[i].range(a, b);
            if !track.band_is_free(map, a, b, lo, hi, r.radius_m + margin, margin) {
                return Err(if a <= p_lo.min(r.p_m) + chunk {
                    does_not_fit(&track, r, Endpoint::Start, a)
                } else if b >= s1 - chunk {
                    does_not_fit(&track, r, Endpoint::Goal, a)
                } else {
                    blocked_error(&track, r, a)
                });
            }
            a = b;
        }
    }

    // Reference speed law capped for every robot, on sub-pieces.
    let fine = subdivide(&path, opts.cap_step_m);
    let (caps, max_speed_factor) = speed_caps(
        formation,
        &track,
        &fine,
        &q_profiles,
        &p_profiles,
        chunk,
        opts.dt_s,
    );
    let limits = reference_robot.map_or(robots[order[0]].limits, |r| r.limits);
    // A robot's acceleration is a_r F + v_r^2 dF/dd with F = v_i / v_r: half of its budget for
    // each term (the caps hold the second).
    let a_min = robots
        .iter()
        .map(|r| r.limits.a_max_mps2)
        .fold(f64::INFINITY, f64::min);
    let a_cap = a_min / (2.0 * max_speed_factor.max(1.0));
    let law = SpeedLaw::Fastest(SpeedLimits {
        a_max_mps2: a_cap.min(limits.a_max_mps2),
        ..limits
    });
    let mut reference = ReferenceTrajectory::new(fine, law)?;
    reference.apply_caps(&caps, law)?;

    // Sample every robot.
    let duration = reference.duration_s();
    let steps_f = (duration / opts.dt_s).ceil();
    if steps_f.is_nan() || steps_f >= MAX_SAMPLES as f64 {
        return Err(PlanError::TooManySamples {
            dt_s: opts.dt_s,
            duration_s: duration,
            samples: steps_f + 1.0,
            max: MAX_SAMPLES,
        });
    }
    let steps = steps_f as usize;
    let track = Track::new(reference.path());
    let samples: Vec<Vec<RobotSample>> = (0..robots.len())
        .map(|i| {
            (0..=steps)
                .map(|k| {
                    // A fixed step; past the end the robots stand at their goals.
                    let t = k as f64 * opts.dt_s;
                    RobotSample {
                        t_s: t,
                        state: state_at(
                            &track,
                            &reference,
                            t.min(duration),
                            &p_profiles[i],
                            &q_profiles[i],
                        ),
                    }
                })
                .collect()
        })
        .collect();

    for (r, samples) in robots.iter().zip(&samples) {
        // q K -> 1: the offset robot sits at the turn's centre (Q = 0), its speed formula divides
        // by zero. The band tests keep `margin_m` from the centre, so this is a guard, typed.
        if let Some(x) = samples.iter().find(|x| {
            let st = &x.state;
            ![st.v_mps, st.omega_radps, st.position.x, st.position.y]
                .iter()
                .all(|v| v.is_finite())
        }) {
            let (pose, k) = track.pose(x.state.s_m);
            return Err(PlanError::OffsetAtTurnCentre {
                robot: r.name.clone(),
                q_m: x.state.q_m,
                radius_m: 1.0 / k.abs(),
                x_m: (pose.position.x * 1000.0).round() / 1000.0,
                y_m: (pose.position.y * 1000.0).round() / 1000.0,
            });
        }
        check_limits(r, samples, opts.dt_s)?;
    }

    let adjusted: Vec<usize> = (0..robots.len())
        .filter(|&i| !q_profiles[i].is_constant())
        .collect();
    let shapes = shape_sequence(formation, &q_profiles, &p_profiles, total, chunk);
    Ok(FormationPlan {
        reference,
        q_profiles,
        p_profiles,
        samples,
        shapes,
        adjusted,
        reference_stats,
    })
}

/// The planner's own check of a robot's samples against its limits, by finite differences at the
/// sample step (the quantities a controller running at that step would command): a plan that
/// would exceed a limit is an error, never returned.
fn check_limits(
    r: &super::shape::RobotSpec,
    samples: &[RobotSample],
    dt: f64,
) -> Result<(), PlanError> {
    let tolerance = |limit: f64| limit * (1.0 + 1e-6) + 1e-9;
    let mut last_speed: Option<f64> = None;
    for w in samples.windows(2) {
        let (a, b) = (&w[0].state, &w[1].state);
        let speed = (b.position - a.position).norm() / dt;
        let dtheta = (b.heading_rad - a.heading_rad + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let accel = last_speed.map_or(0.0, |v| (speed - v) / dt);
        last_speed = Some(speed);
        for (what, value, limit) in [
            ("speed", speed, r.limits.v_max_mps),
            ("turn rate", (dtheta / dt).abs(), r.limits.omega_max_radps),
            ("acceleration", accel.abs(), r.limits.a_max_mps2),
        ] {
            if value > tolerance(limit) {
                return Err(PlanError::LimitExceeded {
                    robot: r.name.clone(),
                    t_s: w[1].t_s,
                    what,
                    value,
                    limit,
                });
            }
        }
    }
    Ok(())
}

/// The state of a robot at time `t`.
pub(crate) fn state_at(
    track: &Track,
    reference: &ReferenceTrajectory,
    t: f64,
    p: &OffsetProfile,
    q: &OffsetProfile,
) -> RobotState {
    let (d, v_r) = reference.s_and_speed_at(t);
    let (pv, dp, _) = p.eval(d);
    let (qv, dq, ddq) = q.eval(d + pv);
    track.robot_state(d, v_r, pv, dp, qv, dq, ddq)
}

/// The levels of a robot's offset that the planner tries, as a message names them.
const LEVELS_TRIED: &str = "nominal, narrowed to 75/50/25 %, column";

fn does_not_fit(track: &Track, robot: &super::shape::RobotSpec, at: Endpoint, s: f64) -> PlanError {
    let (pose, _) = track.pose(s);
    PlanError::FormationDoesNotFit {
        at,
        robot: robot.name.clone(),
        x_m: (pose.position.x * 1000.0).round() / 1000.0,
        y_m: (pose.position.y * 1000.0).round() / 1000.0,
        levels: LEVELS_TRIED,
    }
}

fn blocked_error(track: &Track, robot: &super::shape::RobotSpec, s: f64) -> PlanError {
    let (pose, _) = track.pose(s);
    PlanError::FormationBlocked {
        robot: robot.name.clone(),
        s_m: s,
        x_m: pose.position.x,
        y_m: pose.position.y,
    }
}

/// A robot that drives on the reference line: its whole track must be clear.
fn check_column(
    map: &ObstacleMap,
    track: &Track,
    r: &super::shape::RobotSpec,
    chunk: f64,
    margin: f64,
    s0: f64,
    s1: f64,
) -> Result<(), PlanError> {
    let mut s = s0;
    while s < s1 {
        let e = (s + chunk).min(s1);
        if !track.band_is_free(map, s, e, 0.0, 0.0, r.radius_m + margin, 0.0) {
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
/// its track allows, grouped into constrictions with transitions before and after.
fn plan_lateral(
    map: &ObstacleMap,
    track: &Track,
    r: &super::shape::RobotSpec,
    chunk: f64,
    margin: f64,
    blend: Blend,
    total: f64,
) -> Result<OffsetProfile, PlanError> {
    let (s0, s1) = (r.p_m, total + r.p_m);
    let clearance = r.radius_m + margin;
    // Arc lengths where the path's curvature jumps (the extensions have none).
    let mut joints = Vec::new();
    let (mut at, mut k_prev) = (0.0, 0.0);
    for piece in track.path.pieces() {
        let (k0, k1) = piece.end_curvatures();
        if (k0 - k_prev).abs() > CURVATURE_JUMP {
            joints.push(at);
        }
        k_prev = k1;
        at += piece.length_m();
    }
    if k_prev.abs() > CURVATURE_JUMP {
        joints.push(at);
    }
    let n = ((s1 - s0) / chunk).ceil().max(1.0) as usize;
    let bounds = |c: usize| (s0 + c as f64 * chunk, (s0 + (c + 1) as f64 * chunk).min(s1));
    // Level index allowed in each chunk (0 = nominal).
    let mut level = vec![0usize; n];
    for (c, lv) in level.iter_mut().enumerate() {
        let (a, b) = bounds(c);
        match LEVELS
            .iter()
            .position(|&f| track.band_is_free(map, a, b, f * r.q_m, f * r.q_m, clearance, margin))
        {
            Some(l) => *lv = l,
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
                    if a - transition_length(r.q_m - qf) - transition_length(r.q_m - m.2)
                        <= m.1 =>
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
        // (its tangent (1 - qK) T + q' N jumps with K while q' != 0): slide narrowing transitions
        // earlier and widening ones later until none spans a joint.
        let clear_of_joints = |x0: f64, x1: f64| !joints.iter().any(|&j| j > x0 && j < x1);
        // (in start, in end, out start, q_f, from the start, to the goal)
        let mut narrow: Vec<(f64, f64, f64, f64, bool, bool)> = Vec::new();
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
            // No room to narrow after the start (widen before the goal): hold the level there.
            let from_start = end_in - len < s0 + 1e-9;
            let to_goal = start_out + len > s1 - 1e-9;
            match narrow.last_mut() {
                // The widening of the previous constriction would overlap this narrowing: stay
                // narrow (the merge rule: two constrictions closer than a widening and a
                // narrowing are one).
                Some(prev)
                    if from_start || prev.2 + transition_length(r.q_m - prev.3) > end_in - len =>
                {
                    prev.2 = start_out;
                    prev.5 = to_goal;
                    if qf.abs() < prev.3.abs() {
                        prev.3 = qf;
                    }
                }
                _ => narrow.push((end_in - len, end_in, start_out, qf, from_start, to_goal)),
            }
        }
        for &(in_start, in_end, out_start, qf, from_start, to_goal) in &narrow {
            let len = transition_length(r.q_m - qf);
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
                    end: out_start + len,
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
        // Check every chunk against the real profile's range there.
        let mut bad = None;
        for c in 0..n {
            let (a, b) = bounds(c);
            let (lo, hi) = profile.range(a, b);
            if !track.band_is_free(map, a, b, lo, hi, clearance, margin) {
                bad = Some(c);
                break;
            }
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

/// Re-spaces `p` of lower-priority robots that would come closer than `rho_i + rho_j + margin`
/// to a higher-priority one: the lower one drops back smoothly before and returns after, further
/// on each attempt. Returns the first pair still too close, if any remains.
#[allow(clippy::too_many_arguments)]
fn respace(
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

/// Splits lines and arcs into sub-pieces of at most `step` metres.
fn subdivide(path: &ReferencePath, step: f64) -> ReferencePath {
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
fn speed_caps(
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
    let mut start = 0.0;
    for piece in fine.pieces() {
        let len = piece.length_m();
        let samples = ((len / (chunk / 4.0)).ceil() as usize).max(2);
        let mut cap = f64::INFINITY;
        for (i, r) in formation.robots().iter().enumerate() {
            let factors = |d: f64| {
                let (pv, dp, _) = p[i].eval(d);
                let (qv, dq, ddq) = q[i].eval(d + pv);
                let st = track.robot_state(d, 1.0, pv, dp, qv, dq, ddq);
                (st.v_mps.abs(), st.omega_radps.abs())
            };
            // Samples across the piece and a little beyond, for the limits between samples.
            for k in 0..=samples {
                let d = start - chunk / 4.0 + (len + chunk / 2.0) * k as f64 / samples as f64;
                let (fv, fw) = factors(d);
                max_factor = max_factor.max(fv);
                let (fv2, _) = factors(d + 1e-4);
                let dfv = ((fv2 - fv) / 1e-4).abs();
                let lim = &r.limits;
                cap = cap.min(0.95 * lim.v_max_mps / fv.max(1e-9));
                cap = cap.min(0.9 * lim.omega_max_radps / fw.max(1e-9));
                cap = cap.min((0.5 * lim.a_max_mps2 / dfv.max(1e-9)).sqrt());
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

/// Names the shapes the formation takes along the reference distance, in order.
fn shape_sequence(
    formation: &Formation,
    q: &[OffsetProfile],
    p: &[OffsetProfile],
    total: f64,
    chunk: f64,
) -> Vec<String> {
    let robots = formation.robots();
    let mut shapes: Vec<String> = Vec::new();
    let mut d = 0.0;
    while d <= total + chunk {
        let qs: Vec<f64> = (0..robots.len())
            .map(|i| q[i].eval(d + p[i].eval(d).0).0)
            .collect();
        let name = if qs.iter().zip(robots).all(|(q, r)| (q - r.q_m).abs() < 1e-9) {
            formation.shape_name().to_string()
        } else if qs.iter().all(|q| q.abs() < 1e-9) {
            "column".to_string()
        } else if qs
            .iter()
            .zip(robots)
            .all(|(q, r)| q.abs() <= r.q_m.abs() + 1e-9)
        {
            "narrow".to_string()
        } else {
            "transition".to_string()
        };
        // Report the settled shapes, not the transitions between them.
        if name != "transition" && shapes.last() != Some(&name) {
            shapes.push(name);
        }
        d += chunk;
    }
    // A narrowing that passes through on the way to a column is part of the transition.
    let mut out: Vec<String> = Vec::new();
    for (k, s) in shapes.iter().enumerate() {
        let squeezed = s == "narrow"
            && k > 0
            && k + 1 < shapes.len()
            && (shapes[k - 1] == "column" || shapes[k + 1] == "column");
        if !squeezed && out.last() != Some(s) {
            out.push(s.clone());
        }
    }
    out
}
