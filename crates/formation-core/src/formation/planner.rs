//! Planning a formation (DESIGN.md sections 7 and 8): the orchestrator. It plans the reference
//! trajectory, then, robot by robot in priority order, the lateral offset `q_i(s)` the map allows
//! ([`super::lateral`]), then along-path re-spacing `p_i(d)` where robots would come too close
//! ([`super::spacing`]), then a reference speed law slow enough for every robot's limits
//! ([`super::speed`]), and finally samples each robot and checks and names the result
//! ([`super::report`]).
//!
//! Decision where the design is silent: the reference path is planned with the clearance of the
//! robot at the reference point (or of the largest robot if the reference is virtual), so every
//! robot can always fall back to `q = 0`.

use super::lateral::{check_column, plan_lateral, retest_respaced};
use super::profile::{Blend, OffsetProfile};
use super::reference::plan_reference_for;
use super::report::{shape_sequence, LimitCheck, ShapeStage};
use super::shape::Formation;
use super::spacing::{respace, SpacingScratch, FINE_SAMPLES_PER_CHUNK, SAMPLES_PER_CHUNK};
use super::speed::{speed_caps, subdivide};
use super::track::{RobotState, Track};
use super::turn::prepend_start_turn;
use crate::error::{check_non_negative, check_positive, mm, PlanError};
use crate::obstacles::ObstacleMap;
use crate::plan::{PlanOptions, PlanStats, PlanWorkspace, RouteEnd, RouteOptions, Smoothing};
use crate::search::Children;
use crate::trajectory::{ReferenceTrajectory, SpeedLaw, SpeedLimits};
use nalgebra::{Point2, Rotation2, Vector2};
use std::f64::consts::{FRAC_PI_2, PI};

/// Options of [`plan_formation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationOptions {
    /// The reference plan (search, smoothing). Its clearance and radius floor are set from the
    /// formation; its speed law is replaced by the capped fastest law. Default
    /// `PlanOptions::default()` with the jump search ([`Children::Jps`]) rather than the library's
    /// `Children::Auto`: a formation searches at up to four clearances (wide and narrow, each
    /// with and without the extra margin), and the subgoal graph `Auto` prepares per clearance
    /// costs more than it saves in one plan (Berlin_0_512: 77 ms against 183 ms for a first
    /// plan). The ring policy (`k = 4`) is a retry where the path cannot be smoothed or followed
    /// ([`plan_formation_in`]).
    pub reference: PlanOptions,
    /// Extra distance kept from obstacles and between robots, metres (`>= 0`). Default 0.05.
    pub margin_m: f64,
    /// Blend of the offset transitions. Default [`Blend::Cubic`] (the paper's).
    pub blend: Blend,
    /// Sampling step of the robot trajectories, seconds (`> 0`). Default 0.05. The speed law
    /// does not depend on it (its caps are bounds, `formation/speed.rs`), except at curvature
    /// jumps of [`Smoothing::Paper`].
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
    /// Search and smooth the reference wide enough for the whole formation first (every robot
    /// keeps its nominal place, see `formation/reference.rs`), falling back to the reference
    /// robot's clearance. Default `true`; `false` plans the narrow reference directly (the robots
    /// then narrow wherever the path passes close to an obstacle).
    pub wide_reference: bool,
}

impl Default for FormationOptions {
    fn default() -> Self {
        FormationOptions {
            reference: PlanOptions {
                search: crate::search::SearchOptions {
                    children: Children::Jps,
                    ..Default::default()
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
            wide_reference: true,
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
    /// Stages the formation takes in order, e.g. `[Nominal, Column, Nominal]`; see
    /// [`FormationPlan::shape_names`].
    pub shapes: Vec<ShapeStage>,
    /// The formation's own shape name (what [`ShapeStage::Nominal`] is called), e.g. `"wedge"`.
    pub nominal_shape: String,
    /// Indices of the robots whose `q` changed.
    pub adjusted: Vec<usize>,
    /// Statistics of the reference plan.
    pub reference_stats: PlanStats,
    /// How long the formation turns on the spot at the start before the reference drives,
    /// seconds (0 without such a turn; `formation/turn.rs`): the reference's own times start
    /// there, the samples' at the turn. After a turn about the formation's centre (the
    /// planner's last attempt) the reference starts where the turn has moved the reference
    /// point, not at the given start; the reference robot's first sample is the given start.
    pub start_turn_s: f64,
}

impl FormationPlan {
    /// The names of [`FormationPlan::shapes`], e.g. `["wedge", "column", "wedge"]` (what the
    /// examples print joined by `>`).
    pub fn shape_names(&self) -> Vec<&str> {
        self.shapes
            .iter()
            .map(|s| s.name(&self.nominal_shape))
            .collect()
    }

    /// The whole plan's duration (the turn on the spot at the start, if any, and the
    /// reference's), seconds.
    pub fn duration_s(&self) -> f64 {
        self.start_turn_s + self.reference.duration_s()
    }
}

/// Most samples per robot a plan may have ([`PlanError::TooManySamples`] beyond).
pub const MAX_SAMPLES: usize = 4_000_000;

/// Everything [`plan_formation_in`] needs for one map size, reused across calls.
#[derive(Debug, Clone)]
pub struct FormationWorkspace {
    plan: PlanWorkspace,
    /// Re-spacing's buffers, reused by every plan.
    spacing: SpacingScratch,
    /// The reference's distance and speed at every sample time of the last plan (the sampling's
    /// buffer, reused).
    reference_steps: Vec<(f64, f64)>,
}

impl FormationWorkspace {
    /// A workspace for maps of `width x height` cells.
    ///
    /// Errors: as [`PlanWorkspace::new`].
    pub fn new(width: usize, height: usize) -> Result<Self, PlanError> {
        Ok(FormationWorkspace {
            plan: PlanWorkspace::new(width, height)?,
            spacing: SpacingScratch::default(),
            reference_steps: Vec::new(),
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
/// [`plan_reference_between`]: crate::plan::plan_reference_between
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
///
/// A searched path that leaves the start backwards gets a turn ahead of the start before it is
/// smoothed (`formation/reference.rs`), so the reference does not turn round through the
/// followers. Where the formation still cannot follow a reference that starts along the given
/// start heading (a robot blocked or too close to another, a limit exceeded), the route is
/// planned with a free start heading behind a turn on the spot from the given one
/// (`formation/turn.rs`, [`FormationPlan::start_turn_s`]), if that turn is free. Failing that,
/// with a fast reference search (any policy but [`Children::Ring`]) whose path the
/// formation still cannot follow (a robot blocked or too close to another, a limit exceeded;
/// e.g. no room for that turn), the reference is searched once more with the ring policy, which
/// honours the start heading, as a last resort (it costs seconds on long routes); counted in
/// [`PlanStats::ring_retries`] of `reference_stats`. Where every one of those fails because the
/// formation cannot follow its reference, the given heading and then the turn on the spot are
/// tried once more with re-spacing's separation samples four times denser (`formation/spacing.rs`,
/// fine samples: a quarter of the allowance between samples, which takes the route's sharpest
/// turn, so the robots of a column forming at a crowded start need less room behind it); the
/// error is the one before if that fails too. Last, the turn on the spot about the formation's
/// centre rather than its reference point (`formation/turn.rs`; the reference point then moves
/// on a circle to a turned start before the route), by half a turn, then a quarter turn either
/// way. A plan found before those steps is never changed by them.
///
/// [`PlanStats::ring_retries`]: crate::plan::PlanStats::ring_retries
pub fn plan_formation_in(
    ws: &mut FormationWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: impl Into<RouteEnd>,
    goal: impl Into<RouteEnd>,
    opts: &FormationOptions,
) -> Result<FormationPlan, PlanError> {
    let (start, goal) = (start.into(), goal.into());
    let coarse = SAMPLES_PER_CHUNK;
    let first = plan_once(ws, map, formation, start, goal, opts, coarse);
    let retry = matches!(
        first,
        Err(PlanError::RobotsTooClose { .. }
            | PlanError::FormationBlocked { .. }
            | PlanError::FormationDoesNotFit { .. }
            | PlanError::LimitExceeded { .. }
            | PlanError::OffsetAtTurnCentre { .. })
    );
    let first = match first {
        Err(e) if retry => e,
        _ => return first,
    };
    if let Some(plan) = plan_with_start_turn(ws, map, formation, start, goal, opts, coarse) {
        return Ok(plan);
    }
    let err = if opts.reference.search.children == Children::Ring {
        first
    } else {
        let mut ring = *opts;
        ring.reference.search.children = Children::Ring;
        match plan_once(ws, map, formation, start, goal, &ring, coarse) {
            Ok(mut plan) => {
                plan.reference_stats.ring_retries += 1;
                return Ok(plan);
            }
            Err(e) => e,
        }
    };
    // The last resort: denser separation samples (spacing.rs), along the given heading, then
    // behind the turn on the spot.
    let fine = FINE_SAMPLES_PER_CHUNK;
    if let Ok(plan) = plan_once(ws, map, formation, start, goal, opts, fine) {
        return Ok(plan);
    }
    if let Some(plan) = plan_with_start_turn(ws, map, formation, start, goal, opts, fine) {
        return Ok(plan);
    }
    // Then the turn on the spot about the formation's centre (turn.rs): the reference point moves.
    plan_with_centred_turn(ws, map, formation, start, goal, opts).ok_or(err)
}

/// The turn on the spot of [`plan_with_start_turn`] about the formation's centre (the mean of
/// the robots' nominal positions at the given start) instead of the reference point, for a start
/// where the formation's rear would swing through an obstacle about the reference point (a
/// formation parked facing a wall with its way out behind it): the whole formation turns by half
/// a turn, then a quarter turn either way, the reference point moving on its circle about the
/// centre to the turned start, from which the route is planned with the turned heading (coarse
/// separation samples, then fine). `None` when the formation's centre is its reference point
/// (that turn was tried), the start has no heading, or no plan and free turn are found.
fn plan_with_centred_turn(
    ws: &mut FormationWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &FormationOptions,
) -> Option<FormationPlan> {
    let heading = start.heading_rad?;
    let robots = formation.robots();
    let n = robots.len() as f64;
    let (p_sum, q_sum) = robots
        .iter()
        .fold((0.0, 0.0), |(p, q), r| (p + r.p_m, q + r.q_m));
    let (p_m, q_m) = (p_sum / n, q_sum / n);
    let arm_m = p_m.hypot(q_m);
    if arm_m.is_nan() || arm_m <= CENTRED_TURN_MIN_ARM_M {
        return None;
    }
    let rotate = |v: Vector2<f64>, angle: f64| Rotation2::new(angle) * v;
    let origin = start.position();
    let centre = origin + rotate(Vector2::new(p_m, q_m), heading);
    for samples_per_chunk in [SAMPLES_PER_CHUNK, FINE_SAMPLES_PER_CHUNK] {
        for sweep in [PI, FRAC_PI_2, -FRAC_PI_2] {
            let moved = centre + rotate(origin - centre, sweep);
            let turned = RouteEnd {
                x_m: moved.x,
                y_m: moved.y,
                heading_rad: Some(heading + sweep),
            };
            let Ok(mut plan) = plan_once(ws, map, formation, turned, goal, opts, samples_per_chunk)
            else {
                continue;
            };
            if with_turn(map, formation, &mut plan, centre, heading, opts) {
                return Some(plan);
            }
        }
    }
    None
}

/// A reference point closer than this (metres) to the formation's centre turns about itself.
const CENTRED_TURN_MIN_ARM_M: f64 = 1e-6;

/// Prepends to `plan` the turn on the spot about `centre` from `heading_rad` to the plan's start
/// (turn.rs) and checks it within the limits; `false` (the plan then unusable) if either fails.
fn with_turn(
    map: &ObstacleMap,
    formation: &Formation,
    plan: &mut FormationPlan,
    centre: Point2<f64>,
    heading_rad: f64,
    opts: &FormationOptions,
) -> bool {
    let reference_heading = plan.reference.path().heading_at(0.0);
    let Some(turn_s) = prepend_start_turn(
        map,
        formation,
        &mut plan.samples,
        centre,
        heading_rad,
        reference_heading,
        opts.margin_m,
        opts.dt_s,
    ) else {
        return false;
    };
    plan.start_turn_s = turn_s;
    // The planner's own limit check over the turn and its join with the plan (built within the
    // limits; checked as every returned sample is).
    let turn_steps = (turn_s / opts.dt_s).round() as usize;
    formation
        .robots()
        .iter()
        .zip(&plan.samples)
        .all(|(r, samples)| {
            let mut check = LimitCheck::new(r, opts.dt_s);
            for w in samples[..=turn_steps.min(samples.len() - 1)].windows(2) {
                check.step(&w[0].state, &w[1].state, w[1].t_s);
            }
            check.result(r).is_ok()
        })
}

/// The route planned with a free start heading, behind a turn on the spot from the given one
/// (`formation/turn.rs`), if the start has a heading, that plan succeeds and starts along
/// another heading, and the turn is free. `samples_per_chunk`: as [`plan_once`].
fn plan_with_start_turn(
    ws: &mut FormationWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &FormationOptions,
    samples_per_chunk: f64,
) -> Option<FormationPlan> {
    let heading = start.heading_rad?;
    let free = RouteEnd {
        heading_rad: None,
        ..start
    };
    let mut plan = plan_once(ws, map, formation, free, goal, opts, samples_per_chunk).ok()?;
    with_turn(map, formation, &mut plan, start.position(), heading, opts).then_some(plan)
}

/// One attempt of [`plan_formation_in`] with the reference policy of `opts` and re-spacing's
/// separation samples `chunk / samples_per_chunk` apart (`formation/spacing.rs`).
fn plan_once(
    ws: &mut FormationWorkspace,
    map: &ObstacleMap,
    formation: &Formation,
    start: RouteEnd,
    goal: RouteEnd,
    opts: &FormationOptions,
    samples_per_chunk: f64,
) -> Result<FormationPlan, PlanError> {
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

    // The reference: wide enough for the whole formation where the map allows (reference.rs).
    let FormationWorkspace {
        plan: ws,
        spacing,
        reference_steps,
    } = ws;
    let reference_stats =
        plan_reference_for(ws, map, formation, start, goal, opts, &route, ref_clearance)?;
    // The workspace's reference path itself (its pieces and caches), not a copy.
    let path = ws.trajectory().path();
    let track = Track::new(path);
    let total = track.length();

    // Lateral offsets and along-path spacing, with steep width changes at a crowded start or
    // goal first (lateral.rs); where that plan does not fit, once more without them.
    // Where neither fits, once more with the robots on the reference line first (the order
    // of a column the others narrow into: a rear robot already on the line keeps its place
    // instead of being pushed back behind the start), if that order differs.
    let order = formation.priority_order();
    let mut offsets = |order: &[usize], steep_ends: bool| {
        plan_offsets(
            map,
            formation,
            &track,
            order,
            (chunk, samples_per_chunk),
            margin,
            opts,
            total,
            steep_ends,
            spacing,
        )
    };
    let retry = |e: &PlanError| {
        matches!(
            e,
            PlanError::RobotsTooClose { .. }
                | PlanError::FormationBlocked { .. }
                | PlanError::FormationDoesNotFit { .. }
        )
    };
    let mut planned = offsets(&order, true);
    if planned.as_ref().is_err_and(retry) {
        planned = offsets(&order, false);
    }
    if planned.as_ref().is_err_and(retry) {
        let line_first = line_first(formation, &order);
        if line_first != order {
            if let Ok(x) = offsets(&line_first, true).or_else(|_| offsets(&line_first, false)) {
                planned = Ok(x);
            }
        }
    }
    let (q_profiles, p_profiles) = planned?;

    // Reference speed law capped for every robot, on sub-pieces.
    let fine = subdivide(path, opts.cap_step_m);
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
    let reference = ReferenceTrajectory::capped(fine, &caps, law)?;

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
    reference.s_and_speed_steps(steps, opts.dt_s, reference_steps);
    let mut samples = Vec::with_capacity(robots.len());
    for ((r, p), q) in robots.iter().zip(&p_profiles).zip(&q_profiles) {
        // The planner's checks of each sample as it is made: finite values, then the limits
        // by finite differences (report.rs).
        let mut check = LimitCheck::new(r, opts.dt_s);
        let mut non_finite: Option<RobotSample> = None;
        let robot = sample_robot(&track, reference_steps, opts.dt_s, p, q, |prev, x| {
            // `&`, not `&&`: one branch for the four tests.
            let st = &x.state;
            if !(st.v_mps.is_finite()
                & st.omega_radps.is_finite()
                & st.position.x.is_finite()
                & st.position.y.is_finite())
                && non_finite.is_none()
            {
                non_finite = Some(*x);
            }
            if let Some(a) = prev {
                check.step(&a.state, st, x.t_s);
            }
        });
        // q K -> 1: the offset robot sits at the turn's centre (Q = 0), its speed formula divides
        // by zero. The band tests keep `margin_m` from the centre, so this is a guard, typed.
        if let Some(x) = non_finite {
            let (pose, k) = track.pose(x.state.s_m);
            return Err(PlanError::OffsetAtTurnCentre {
                robot: r.name.clone(),
                q_m: x.state.q_m,
                radius_m: 1.0 / k.abs(),
                x_m: mm(pose.position.x),
                y_m: mm(pose.position.y),
            });
        }
        check.result(r)?;
        samples.push(robot);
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
        nominal_shape: formation.shape_name().to_string(),
        adjusted,
        reference_stats,
        start_turn_s: 0.0,
    })
}

/// `order` with the robots on the reference line (`q = 0`) first, each group in its order.
fn line_first(formation: &Formation, order: &[usize]) -> Vec<usize> {
    let on_line = |i: &usize| formation.robots()[*i].q_m == 0.0;
    let (mut first, rest): (Vec<usize>, Vec<usize>) = order.iter().copied().partition(on_line);
    first.extend(rest);
    first
}

/// The offsets of every robot: lateral `q_i(s)` robot by robot in priority order, then
/// along-path re-spacing `p_i(d)` where robots would come too close, then each re-spaced robot's
/// whole track tested again.
#[allow(clippy::too_many_arguments)]
fn plan_offsets(
    map: &ObstacleMap,
    formation: &Formation,
    track: &Track,
    order: &[usize],
    (chunk, samples_per_chunk): (f64, f64),
    margin: f64,
    opts: &FormationOptions,
    total: f64,
    steep_ends: bool,
    spacing: &mut SpacingScratch,
) -> Result<(Vec<OffsetProfile>, Vec<OffsetProfile>), PlanError> {
    let robots = formation.robots();
    let mut q_profiles: Vec<OffsetProfile> = robots
        .iter()
        .map(|r| OffsetProfile::constant(r.q_m, opts.blend))
        .collect();
    for &i in order {
        let r = &robots[i];
        if r.q_m == 0.0 {
            check_column(map, track, r, chunk, margin, r.p_m, total + r.p_m)?;
            continue;
        }
        q_profiles[i] = plan_lateral(map, track, r, chunk, margin, opts.blend, total, steep_ends)?;
    }

    // Along-path re-spacing where robots would come too close.
    let mut p_profiles: Vec<OffsetProfile> = robots
        .iter()
        .map(|r| OffsetProfile::constant(r.p_m, opts.blend))
        .collect();
    if let Some(c) = respace(
        formation,
        track,
        &q_profiles,
        &mut p_profiles,
        chunk,
        samples_per_chunk,
        margin,
        total,
        order,
        spacing,
    ) {
        return Err(PlanError::RobotsTooClose {
            first: robots[c.higher].name.clone(),
            second: robots[c.lower].name.clone(),
            d_m: mm(c.d_m),
            x_m: mm(c.at.x),
            y_m: mm(c.at.y),
            dropped_back_m: mm(c.dropped_back_m),
        });
    }

    // Re-spacing moves robots along their tracks, past the stretches tested above (behind the
    // start, past the goal): test each robot's whole track again with its final profiles.
    retest_respaced(
        map,
        track,
        formation,
        &q_profiles,
        &p_profiles,
        chunk,
        margin,
        total,
    )?;
    Ok((q_profiles, p_profiles))
}

/// A robot with profiles `p` and `q` sampled at `t = k dt` for `k = 0..=steps`, where
/// `reference[k]` is the reference's distance and speed at that time (clamped to its duration:
/// past the end the robot stands at its goal; `ReferenceTrajectory::s_and_speed_steps`). The
/// robot walks on along the track with its own piece hint ([`Track::robot_state_from`]) and
/// through its profiles with hints, and `on_sample(previous, new)` sees each sample as it is
/// made (with the one before it, if any).
fn sample_robot(
    track: &Track,
    reference: &[(f64, f64)],
    dt: f64,
    p: &OffsetProfile,
    q: &OffsetProfile,
    mut on_sample: impl FnMut(Option<&RobotSample>, &RobotSample),
) -> Vec<RobotSample> {
    let mut out: Vec<RobotSample> = Vec::with_capacity(reference.len());
    // The piece of its track and the transitions of p and of q reached so far (hints only where
    // both profiles' transitions are in order), and the stretch of constant offsets it is on, if
    // any.
    let (mut piece, mut p_hint, mut q_hint) = (0, 0, 0);
    let ordered = p.is_ordered() && q.is_ordered();
    let mut constant: Option<Constant> = None;
    let mut k = 0;
    while let Some(&(d, v_r)) = reference.get(k) {
        // On a stretch of constant offsets along a line piece (most samples): the run of samples
        // that stays on both, each the state the general way below computes bit for bit
        // (`constant_offset_state` with the pose of `pose_and_normal_from`, whose hint stays at
        // this piece), with the values that do not change along the run computed once.
        if let (true, Some(c), Some(mut line)) = (ordered, constant, track.path.line_lookup(piece))
        {
            let k0 = k;
            // `constant_offset_state` at curvature 0.
            let curvature_k = 0.0;
            let w = 1.0 - c.q * curvature_k;
            // Piece by piece while the run goes on from one line piece to the next: where the
            // next sample's `s` is past this line's end and the next piece is a line that holds
            // it, `pose_and_normal_from` would walk its hint there (the next piece is the first
            // one ending at or after `s`) and return that line's pose: the run goes on with the
            // next piece's values, bit for bit those of the general way (one general sample
            // and one restart fewer per joint of the fine reference's pieces).
            'pieces: while w.abs() >= 1e-150 && w.abs() <= 1e150 {
                let sign = if w >= 0.0 { 1.0 } else { -1.0 };
                let zero = w * 0.0 + curvature_k * 0.0 * 0.0;
                let curvature = (1.0 / w) * (curvature_k + zero);
                let (sn, cs) = line.sin_cos();
                let offset = c.q * nalgebra::Vector2::new(-sn, cs);
                let heading_rad = line.heading_rad() + sign * 0.0;
                while let Some(&(d, v_r)) = reference.get(k) {
                    let s = d + c.p;
                    if !(d >= c.from_d && d <= c.p_until && s <= c.q_until) {
                        break 'pieces;
                    }
                    if !line.holds(s) {
                        match track.path.line_lookup(piece + 1) {
                            Some(next) if s > line.end_m() && next.holds(s) => {
                                piece += 1;
                                line = next;
                                continue 'pieces;
                            }
                            _ => break 'pieces,
                        }
                    }
                    let v = w * v_r;
                    let sample = RobotSample {
                        t_s: k as f64 * dt,
                        state: RobotState {
                            position: line.position(s) + offset,
                            heading_rad,
                            v_mps: v,
                            omega_radps: v * curvature,
                            curvature,
                            s_m: s,
                            p_m: c.p,
                            q_m: c.q,
                        },
                    };
                    on_sample(out.last(), &sample);
                    out.push(sample);
                    k += 1;
                }
                break;
            }
            if k > k0 {
                continue;
            }
        }
        let t = k as f64 * dt;
        let state = 'state: {
            let ((pv, dp, _), (qv, dq, ddq)) = match constant {
                // Still on the stretch: `eval_from` would return these very values, and the
                // state needs no square root (`constant_offset_state`).
                Some(c) if ordered && d >= c.from_d && d <= c.p_until && d + c.p <= c.q_until => {
                    let s = d + c.p;
                    let (pose, k, n) = track.pose_and_normal_from(s, &mut piece);
                    if let Some(state) = constant_offset_state(pose, k, n, s, v_r, c.p, c.q) {
                        break 'state state;
                    }
                    ((c.p, 0.0, 0.0), (c.q, 0.0, 0.0))
                }
                _ if ordered => {
                    let pe = p.eval_from(d, &mut p_hint);
                    let x = d + pe.0;
                    let qe = q.eval_from(x, &mut q_hint);
                    constant = Constant::after(p, p_hint, d, pe.0, q, q_hint, x, qe.0);
                    (pe, qe)
                }
                _ => {
                    let pe = p.eval(d);
                    (pe, q.eval(d + pe.0))
                }
            };
            track.robot_state_from(&mut piece, d, v_r, pv, dp, qv, dq, ddq)
        };
        let sample = RobotSample { t_s: t, state };
        on_sample(out.last(), &sample);
        out.push(sample);
        k += 1;
    }
    out
}

/// The Barfoot-Clark state ([`Track::robot_state`]) of a robot at constant offsets `p` and `q`
/// (`p' = q' = q'' = 0`) at track arc length `s = d + p`, where the reference pose is `pose`,
/// its curvature `k` and left normal `n`, and the reference moves at `v_r`; `None` where
/// `|1 - qK|` is 0 or outside `[1e-150, 1e150]` (use the general formula there).
///
/// With `w = 1 - qK`: `Q = sqrt(q'^2 + w^2) = |w|` and `S Q = w` (`S = sgn w`), so the speed is
/// `v = S Q v_r (1 + p') = w v_r`, the curvature `K_i = (S / Q) [K + (w q'' + K q'^2) / Q^2] =
/// K / w` (the bracket's second term is a signed zero) and the heading offset
/// `atan2(S q', S w) = S 0`: the robot moves along the offset curve at `v_r (1 - qK)` turning at
/// `omega = v K_i = v_r K`. Evaluated so that every value is the general formula's bit for bit
/// (IEEE: `sqrt(fl(w^2)) = |w|` without under- or overflow, `S / |w| = 1 / w`, `v_r (1 + 0) =
/// v_r`, the signed zeros kept), without its square root and two of its three divisions.
#[inline]
#[allow(clippy::too_many_arguments)]
fn constant_offset_state(
    pose: crate::smooth::Pose,
    k: f64,
    n: nalgebra::Vector2<f64>,
    s: f64,
    v_r: f64,
    p: f64,
    q: f64,
) -> Option<RobotState> {
    let w = 1.0 - q * k;
    // Also false for NaN.
    if !(w.abs() >= 1e-150 && w.abs() <= 1e150) {
        return None;
    }
    let sign = if w >= 0.0 { 1.0 } else { -1.0 };
    // The general formula's `(w q'' + K q' q') / Q^2` with q' = q'' = 0: a zero of that sign.
    let zero = w * 0.0 + k * 0.0 * 0.0;
    let curvature = (1.0 / w) * (k + zero);
    let v = w * v_r;
    Some(RobotState {
        position: pose.position + q * n,
        heading_rad: pose.heading_rad + sign * 0.0,
        v_mps: v,
        omega_radps: v * curvature,
        curvature,
        s_m: s,
        p_m: p,
        q_m: q,
    })
}

/// A stretch of reference distances `[from_d, p_until]` (with `d + p <= q_until`) on which
/// [`OffsetProfile::eval_from`] returns the constants `(p, 0, 0)` and `(q, 0, 0)`: found once
/// per stretch instead of two profile walks per sample (samples come in order of `d`).
#[derive(Debug, Clone, Copy)]
struct Constant {
    from_d: f64,
    p_until: f64,
    q_until: f64,
    p: f64,
    q: f64,
}

impl Constant {
    /// The stretch from `d`, where `p.eval_from` left its hint at `p_hint` with value `pv` and
    /// `q.eval_from(x = d + pv)` at `q_hint` with `qv`; `None` if either is in a transition
    /// ([`OffsetProfile::constant_until`]).
    #[allow(clippy::too_many_arguments)]
    fn after(
        p: &OffsetProfile,
        p_hint: usize,
        d: f64,
        pv: f64,
        q: &OffsetProfile,
        q_hint: usize,
        x: f64,
        qv: f64,
    ) -> Option<Constant> {
        Some(Constant {
            from_d: d,
            p_until: p.constant_until(p_hint, d)?,
            q_until: q.constant_until(q_hint, x)?,
            p: pv,
            q: qv,
        })
    }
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
    state_on(track, d, v_r, p, q)
}

/// The state of a robot when the reference has travelled `d` at speed `v_r`.
fn state_on(track: &Track, d: f64, v_r: f64, p: &OffsetProfile, q: &OffsetProfile) -> RobotState {
    let (pv, dp, _) = p.eval(d);
    let (qv, dq, ddq) = q.eval(d + pv);
    track.robot_state(d, v_r, pv, dp, qv, dq, ddq)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::profile::Transition;
    use crate::smooth::{Arc, Line, Piece};
    use crate::trajectory::ReferencePath;
    use nalgebra::Point2;

    /// Every field of a robot state as bits, for bit-for-bit comparisons.
    fn state_bits(x: &RobotState) -> [u64; 9] {
        [
            x.position.x,
            x.position.y,
            x.heading_rad,
            x.v_mps,
            x.omega_radps,
            x.curvature,
            x.s_m,
            x.p_m,
            x.q_m,
        ]
        .map(f64::to_bits)
    }

    #[test]
    fn line_first_puts_the_robots_on_the_reference_line_first_in_their_order() {
        use crate::formation::Shape;
        let limits = crate::scenarios::paper_limits();
        let diamond = Formation::preset(Shape::Diamond, 5, 1.0, 0.25, limits).unwrap();
        let order = diamond.priority_order();
        assert_eq!(order, vec![0, 1, 2, 3, 4]);
        // R1, R4 and R5 stand on the line (q = 0), R2 and R3 beside it.
        assert_eq!(line_first(&diamond, &order), vec![0, 3, 4, 1, 2]);
        assert_eq!(line_first(&diamond, &[4, 2, 0, 1, 3]), vec![4, 0, 3, 2, 1]);
        // A wedge is already in that order: no second attempt.
        let wedge = Formation::preset(Shape::Wedge, 5, 1.0, 0.25, limits).unwrap();
        assert_eq!(
            line_first(&wedge, &wedge.priority_order()),
            wedge.priority_order()
        );
    }

    /// The constant-offset state is the general Barfoot-Clark state bit for bit, on lines, arcs
    /// and clothoids turning either way, for offsets on either side (also beyond the turn centre,
    /// `1 - qK < 0`), signed zero curvatures and speeds; and declines at the turn centre.
    #[test]
    fn constant_offset_state_is_the_general_state_bit_for_bit() {
        use crate::smooth::{Clothoid, Pose};
        let path = ReferencePath::from_pieces(&[
            Piece::Line(Line {
                start: Point2::new(0.0, 0.0),
                end: Point2::new(6.0, 0.0),
            }),
            Piece::Arc(Arc {
                center: Point2::new(6.0, 3.0),
                radius_m: 3.0,
                start_angle_rad: -std::f64::consts::FRAC_PI_2,
                sweep_rad: std::f64::consts::FRAC_PI_2,
            }),
            Piece::Clothoid(Clothoid {
                start: Pose::new(9.0, 3.0, std::f64::consts::FRAC_PI_2),
                curvature_start: 1.0 / 3.0,
                sharpness: -0.3,
                length_m: 2.5,
            }),
        ]);
        let track = Track::new(&path);
        let mut checked = 0;
        for q in [0.0, -0.0, 0.6, -0.6, 2.9, -2.9, 3.5, -3.5, 5.0] {
            for v_r in [0.0, -0.0, 0.35, 1.0] {
                let (mut hint, mut general_hint) = (0, 0);
                for j in 0..=400 {
                    let s = -1.0 + (path.length_m() + 2.0) * j as f64 / 400.0;
                    let (pose, k, n) = track.pose_and_normal_from(s, &mut hint);
                    let want =
                        track.robot_state_from(&mut general_hint, s, v_r, 0.0, 0.0, q, 0.0, 0.0);
                    match constant_offset_state(pose, k, n, s, v_r, 0.0, q) {
                        Some(got) => {
                            assert_eq!(state_bits(&got), state_bits(&want), "q {q} v {v_r} s {s}");
                            checked += 1;
                        }
                        None => assert!((1.0 - q * k).abs() < 1e-150, "q {q} s {s}"),
                    }
                }
            }
        }
        assert!(checked > 9 * 4 * 390, "{checked}");
        // At the arc's centre (q K = 1) the general formula's way: no fast state.
        let (pose, k, n) = track.pose_and_normal_from(7.0, &mut 0);
        assert_eq!(k, 1.0 / 3.0);
        assert!(constant_offset_state(pose, k, n, 7.0, 1.0, 0.0, 3.0).is_none());
    }

    /// `sample_robot` (hints and constant stretches) gives every sample the offsets of a
    /// plain profile evaluation bit for bit and the state of `state_on` to rounding, through
    /// transitions of `p` and `q` that overlap, touch and follow each other.
    #[test]
    fn sampling_walk_matches_plain_evaluation() {
        let path = ReferencePath::from_pieces(&[
            Piece::Line(Line {
                start: Point2::new(0.0, 0.0),
                end: Point2::new(6.0, 0.0),
            }),
            Piece::Arc(Arc {
                center: Point2::new(6.0, 3.0),
                radius_m: 3.0,
                start_angle_rad: -std::f64::consts::FRAC_PI_2,
                sweep_rad: std::f64::consts::FRAC_PI_2,
            }),
            Piece::Line(Line {
                start: Point2::new(9.0, 3.0),
                end: Point2::new(9.0, 12.0),
            }),
        ]);
        let reference = ReferenceTrajectory::new(path, SpeedLaw::Constant { v_mps: 0.7 }).unwrap();
        let track = Track::new(reference.path());
        let mut p1 = OffsetProfile::constant(-0.5, Blend::Quintic);
        for (a, b, to) in [(2.0, 3.0, -0.2), (3.0, 5.5, -0.8), (9.0, 9.5, -0.5)] {
            p1.push(Transition {
                start: a,
                end: b,
                to,
            });
        }
        let mut q1 = OffsetProfile::constant(0.6, Blend::Quintic);
        for (a, b, to) in [(1.0, 2.5, 0.3), (4.0, 8.0, -0.4), (8.0, 8.7, 0.0)] {
            q1.push(Transition {
                start: a,
                end: b,
                to,
            });
        }
        let p = [OffsetProfile::constant(0.0, Blend::Cubic), p1];
        let q = [OffsetProfile::constant(-0.6, Blend::Cubic), q1];
        let dt = 0.05;
        let steps = (reference.duration_s() / dt).ceil() as usize;
        let mut steps_table = Vec::new();
        reference.s_and_speed_steps(steps, dt, &mut steps_table);
        let samples: Vec<Vec<RobotSample>> = p
            .iter()
            .zip(&q)
            .map(|(p, q)| sample_robot(&track, &steps_table, dt, p, q, |_, _| {}))
            .collect();
        let mut constant = 0;
        for (i, robot) in samples.iter().enumerate() {
            assert_eq!(robot.len(), steps + 1);
            for s in robot {
                let (d, v_r) = reference.s_and_speed_at(s.t_s.min(reference.duration_s()));
                let pe = p[i].eval(d);
                let qe = q[i].eval(d + pe.0);
                assert_eq!(s.state.p_m.to_bits(), pe.0.to_bits());
                assert_eq!(s.state.q_m.to_bits(), qe.0.to_bits());
                constant += usize::from(pe.1 == 0.0 && qe.1 == 0.0);
                let want = state_on(&track, d, v_r, &p[i], &q[i]);
                assert!((s.state.position - want.position).norm() < 1e-9);
                assert!((s.state.heading_rad - want.heading_rad).abs() < 1e-9);
                assert!((s.state.v_mps - want.v_mps).abs() < 1e-9);
                assert!((s.state.omega_radps - want.omega_radps).abs() < 1e-9);
            }
        }
        // Both kinds of stretch were sampled.
        assert!(constant > steps && constant < 2 * (steps + 1));
    }

    /// On a reference of many short line pieces (as the fine reference of the speed caps is cut
    /// into), with joints that turn and a piece shorter than one sample step, a robot at
    /// constant offsets is sampled run by run across the joints: every sample is the general
    /// way's state bit for bit (its own walk through the pieces with `pose_and_normal_from`
    /// and `robot_state_from`), and no sample is left out.
    #[test]
    fn constant_runs_go_on_across_line_joints_bit_for_bit() {
        let corners = [
            (0.0, 0.0),
            (0.25, 0.0),
            (0.5, 0.0),
            (0.75, 0.01),
            (0.751, 0.01),
            (1.0, 0.2),
            (1.25, 0.2),
            (1.5, 0.45),
            (4.0, 0.45),
        ];
        let pieces: Vec<Piece> = corners
            .windows(2)
            .map(|w| {
                Piece::Line(Line {
                    start: Point2::new(w[0].0, w[0].1),
                    end: Point2::new(w[1].0, w[1].1),
                })
            })
            .collect();
        let path = ReferencePath::from_pieces(&pieces);
        let reference = ReferenceTrajectory::new(path, SpeedLaw::Constant { v_mps: 0.5 }).unwrap();
        let track = Track::new(reference.path());
        let dt = 0.05;
        let steps = (reference.duration_s() / dt).ceil() as usize;
        let mut table = Vec::new();
        reference.s_and_speed_steps(steps, dt, &mut table);
        for (pv, qv) in [(0.0, 0.3), (-0.6, -0.35), (0.4, 0.0)] {
            let p = OffsetProfile::constant(pv, Blend::Cubic);
            let q = OffsetProfile::constant(qv, Blend::Cubic);
            let mut seen = 0;
            let got = sample_robot(&track, &table, dt, &p, &q, |_, _| seen += 1);
            assert_eq!(got.len(), steps + 1);
            assert_eq!(seen, steps + 1);
            let mut hint = 0;
            for (k, (x, &(d, v_r))) in got.iter().zip(&table).enumerate() {
                let s = d + pv;
                let (pose, curvature_k, n) = track.pose_and_normal_from(s, &mut hint);
                let want = constant_offset_state(pose, curvature_k, n, s, v_r, pv, qv)
                    .unwrap_or_else(|| {
                        track.robot_state_from(&mut hint, d, v_r, pv, 0.0, qv, 0.0, 0.0)
                    });
                assert_eq!(
                    state_bits(&x.state),
                    state_bits(&want),
                    "p {pv} q {qv} k {k}"
                );
                assert_eq!(x.t_s.to_bits(), (k as f64 * dt).to_bits());
            }
        }
    }
}
