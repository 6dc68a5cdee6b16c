//! The crate's one error type, [`PlanError`].
//!
//! Every variant says what was wrong and how to fix it. Nothing in this crate panics on bad input: a
//! caller gets one of these instead.

use crate::search::SearchStats;
use std::fmt;

/// Which end of a query an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// The start point or pose.
    Start,
    /// The goal point or pose.
    Goal,
}

/// `x` rounded to millimetres, as error messages name places (`+ 0.0`: a value just below 0
/// reads 0, not -0).
pub(crate) fn mm(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0 + 0.0
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Endpoint::Start => "start",
            Endpoint::Goal => "goal",
        })
    }
}

/// Everything that can go wrong in `formation-core`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The grid has zero width or zero height.
    ///
    /// Fix: pass at least one cell in each direction.
    #[error("empty grid: width {width} x height {height} has no cells; a map needs at least 1 x 1 cells")]
    EmptyGrid {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
    },

    /// The cell slice does not hold `width * height` values.
    ///
    /// Fix: pass a row-major slice (row `iy = 0` first) of exactly `width * height` cells.
    #[error("cell slice has {len} values but width {width} x height {height} needs {expected}")]
    CellCountMismatch {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
        /// Length of the slice given.
        len: usize,
        /// `width * height`.
        expected: usize,
    },

    /// The map is larger than the planner accepts.
    ///
    /// Fix: crop or downsample the map; see [`crate::grid::MAX_CELLS`].
    #[error("map of {width} x {height} cells exceeds the limit of {max_cells} cells")]
    MapTooLarge {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
        /// The limit, [`crate::grid::MAX_CELLS`].
        max_cells: usize,
    },

    /// A numeric parameter is NaN, infinite, or outside its allowed range.
    ///
    /// Fix: pass a finite value in the range the message names.
    #[error("invalid parameter `{name}` = {value}: must be {expected}")]
    InvalidParameter {
        /// The parameter's name, with its unit suffix.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        expected: &'static str,
    },

    /// The loose A* step `k` is zero.
    ///
    /// Fix: use `k >= 1` (1 is ordinary 8-connected A*).
    #[error("invalid step k = 0: the loose A* step must be at least 1")]
    ZeroStep,

    /// The loose A* step `k` is larger than the planner supports.
    ///
    /// Fix: use `k <=` [`crate::search::MAX_STEP`].
    #[error("invalid step k = {k}: the loose A* step must be at most {max}")]
    StepTooLarge {
        /// The step given.
        k: u32,
        /// The largest supported step.
        max: u32,
    },

    /// The start or goal lies outside the map.
    ///
    /// Fix: give a point inside `[origin, origin + size * resolution]`, in metres.
    #[error("{which} ({x_m}, {y_m}) m lies outside the map")]
    OutsideMap {
        /// Start or goal.
        which: Endpoint,
        /// x in metres.
        x_m: f64,
        /// y in metres.
        y_m: f64,
    },

    /// The start or goal is not finite.
    ///
    /// Fix: pass finite coordinates.
    #[error("{which} ({x_m}, {y_m}) is not a finite point")]
    NonFinitePoint {
        /// Start or goal.
        which: Endpoint,
        /// x in metres.
        x_m: f64,
        /// y in metres.
        y_m: f64,
    },

    /// The start or goal is in an occupied cell, or closer than the clearance to one.
    ///
    /// Fix: move the point into free space, or lower `clearance_m`.
    #[error("{which} ({x_m}, {y_m}) m is occupied or within clearance {clearance_m} m of an occupied cell")]
    EndpointBlocked {
        /// Start or goal.
        which: Endpoint,
        /// x in metres.
        x_m: f64,
        /// y in metres.
        y_m: f64,
        /// The clearance radius in metres.
        clearance_m: f64,
    },

    /// The search emptied its open list at every step size it tried: no path keeps `clearance_m`
    /// from every occupied cell between the two points.
    ///
    /// Fix: check that start and goal are in the same free region of the map (a closed door, a
    /// wall drawn across a corridor), or lower the clearance (for a formation it is that of its
    /// reference search: the radius of the robot on the reference point, else the largest, plus
    /// `FormationOptions::margin_m` and 5 mm of slack; a smaller robot or margin lowers it).
    #[error(
        "no path from ({start_x_m}, {start_y_m}) m to ({goal_x_m}, {goal_y_m}) m with clearance {clearance_m} m: {stats}"
    )]
    NoPath {
        /// Start x in metres, rounded to millimetres.
        start_x_m: f64,
        /// Start y in metres, rounded to millimetres.
        start_y_m: f64,
        /// Goal x in metres, rounded to millimetres.
        goal_x_m: f64,
        /// Goal y in metres, rounded to millimetres.
        goal_y_m: f64,
        /// The clearance the path had to keep, metres (rounded to micrometres): the one of the
        /// search that failed last (for a formation, its reference search without the extra
        /// search margin).
        clearance_m: f64,
        /// What each attempt tried and cost (boxed to keep `Result`s small; only failures allocate).
        stats: Box<SearchStats>,
    },

    /// The search reached `max_expansions` before finding a path.
    ///
    /// Fix: raise `SearchOptions::max_expansions`, or use a larger `k`.
    #[error("expansion budget of {max_expansions} reached: {stats}")]
    ExpansionBudget {
        /// The budget that was reached.
        max_expansions: u64,
        /// What each attempt tried and cost (boxed to keep `Result`s small; only failures allocate).
        stats: Box<SearchStats>,
    },

    /// The workspace was made for a map of another size.
    ///
    /// Fix: build the workspace with `SearchWorkspace::new(&grid)` for this map (or `resize`).
    #[error(
        "workspace is sized for {ws_width} x {ws_height} cells but the map has {width} x {height}"
    )]
    WorkspaceMismatch {
        /// Workspace width in cells.
        ws_width: usize,
        /// Workspace height in cells.
        ws_height: usize,
        /// Map width in cells.
        width: usize,
        /// Map height in cells.
        height: usize,
    },

    /// Smoothing needs at least two way-points.
    ///
    /// Fix: pass the start and the goal at least (the search always returns both).
    #[error("smoothing needs at least 2 way-points, got {len}")]
    TooFewWaypoints {
        /// How many were given.
        len: usize,
    },

    /// Two consecutive way-points coincide, so the segment between them has no direction.
    ///
    /// Fix: remove the duplicate (Algorithm 1 never produces one), or give start and goal apart.
    #[error("way-points {index} and {} coincide at ({x_m}, {y_m}) m", index + 1)]
    CoincidentWaypoints {
        /// Index of the first of the two.
        index: usize,
        /// x in metres.
        x_m: f64,
        /// y in metres.
        y_m: f64,
    },

    /// Algorithm 2 reduced the turning radius to its floor and still found no collision-free
    /// option for a way-point pair.
    ///
    /// Fix: lower the floor (`SmoothOptions::min_turning_radius_m`) or the clearance, or reach the
    /// goal with another heading; in a formation, narrow it before this place.
    #[error("smoothing failed between way-points {pair} and {}: no collision-free {what} down to the radius floor {radius_m} m", pair + 1)]
    SmoothingFailed {
        /// Index of the first way-point of the pair.
        pair: usize,
        /// The last radius tried (the floor), metres.
        radius_m: f64,
        /// `Case-1 arc + line` or `CSC Dubins path to the goal pose`.
        what: &'static str,
    },

    /// A formation has no robots.
    ///
    /// Fix: give at least one robot.
    #[error("empty formation: at least one robot is needed")]
    EmptyFormation,

    /// Two robots' discs overlap at their nominal offsets (at the start).
    ///
    /// Fix: increase the spacing or reduce the radii.
    #[error("robots {first} and {second} overlap: {distance_m} m apart, need {needed_m} m")]
    RobotsOverlap {
        /// The first robot.
        first: String,
        /// The second robot.
        second: String,
        /// Distance of their centres, metres.
        distance_m: f64,
        /// Sum of their radii, metres.
        needed_m: f64,
    },

    /// A robot cannot follow the path even on the reference line (as a column), or does not fit
    /// at its start or goal position.
    ///
    /// Fix: widen the passage, use smaller robots, or plan the reference with a larger clearance.
    #[error("robot {robot} cannot pass the constriction near ({x_m:.3}, {y_m:.3}) m (s = {s_m:.3} m along its track) even in a column (levels tried: nominal, narrowed to 75/50/25 %, column)")]
    FormationBlocked {
        /// The robot.
        robot: String,
        /// Arc length along the robot's track, metres.
        s_m: f64,
        /// x of that place, metres.
        x_m: f64,
        /// y of that place, metres.
        y_m: f64,
    },

    /// Two robots would come closer than their radii plus the margin and re-spacing along the path
    /// did not separate them.
    ///
    /// Fix: increase the spacing, or plan with a larger margin so the robots narrow earlier.
    #[error(
        "robots {first} and {second} would come too close near ({x_m:.3}, {y_m:.3}) m when the reference has travelled {d_m:.3} m, even with {second} dropped back by up to {dropped_back_m:.3} m"
    )]
    RobotsTooClose {
        /// The higher-priority robot.
        first: String,
        /// The lower-priority robot.
        second: String,
        /// Distance travelled by the reference there, metres.
        d_m: f64,
        /// Where the lower-priority robot would be, x, metres (rounded to millimetres).
        x_m: f64,
        /// y, metres (rounded to millimetres).
        y_m: f64,
        /// The furthest the lower-priority robot was dropped back behind its nominal place,
        /// metres (the re-spacing levels tried).
        dropped_back_m: f64,
    },

    /// The sampled trajectory of a robot would exceed one of its limits (a kink the planner could
    /// not smooth away, where a width change meets a curvature jump of the path).
    ///
    /// Fix: raise the robot's limits, lower its speed, or use the quintic blend; report the case.
    #[error("robot {robot} would exceed its {what} limit at t = {t_s:.3} s: {value:.4} > {limit}")]
    LimitExceeded {
        /// The robot.
        robot: String,
        /// When.
        t_s: f64,
        /// `speed`, `turn rate` or `acceleration`.
        what: &'static str,
        /// The value the samples show.
        value: f64,
        /// The limit.
        limit: f64,
    },

    /// A map or scenario file could not be read or parsed.
    ///
    /// Fix: as the message says; it names the file, the line or field, and the problem.
    #[error("{file}: {location}: {problem}")]
    MapFile {
        /// The file's path as given.
        file: String,
        /// `line N`, `field NAME`, or `file`.
        location: String,
        /// What is wrong.
        problem: String,
    },

    /// A [`crate::search::SearchIndex`] passed to `search_with_index` was prepared for another
    /// map or another clearance than the query's.
    ///
    /// Fix: prepare the index with `SearchIndex::prepare(&map, opts.clearance_m)` for this map and
    /// clearance, or call `search`, which prepares and caches it by itself.
    #[error(
        "search index does not fit the query: prepared with clearance {index_clearance_m} m, query clearance {clearance_m} m, same map: {same_map}"
    )]
    IndexMismatch {
        /// Whether the index comes from the query's map (or a clone of it).
        same_map: bool,
        /// Clearance the index was prepared for, metres.
        index_clearance_m: f64,
        /// Clearance of the query, metres.
        clearance_m: f64,
    },

    /// A batch could not start its thread pool: the thread count is 0, or the operating system
    /// refused to start the threads.
    ///
    /// Fix: pass a thread count of at least 1 (the number of cores is a good default), or fewer
    /// threads if the system is out of resources.
    #[error("cannot run the batch on {threads} threads: {reason}")]
    BatchThreads {
        /// The thread count asked for.
        threads: usize,
        /// Why the pool could not start.
        reason: String,
    },
    /// Start and goal are the same point: there is no path to follow (a formation cannot turn in
    /// place, its offset robots would have to drive around the reference point).
    ///
    /// Fix: give a goal apart from the start; to turn the formation, plan to a point a few metres
    /// away and back.
    #[error("start and goal coincide at ({x_m:.3}, {y_m:.3}) m: give a goal apart from the start")]
    StartIsGoal {
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
    },

    /// The formation does not fit at its start or goal even as a column (every robot on the
    /// reference path).
    ///
    /// Fix: move that end into more open space, or turn its heading so that the robots behind the
    /// reference point stand in free space (or leave the heading out: along the path).
    #[error("the formation does not fit at its {at} even as a column: robot {robot} at ({x_m:.3}, {y_m:.3}) m touches an obstacle; move the {at} into open space or change its heading (levels tried: {levels})")]
    FormationDoesNotFit {
        /// Start or goal.
        at: Endpoint,
        /// The robot that does not fit.
        robot: String,
        /// Where its centre would be, x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
        /// The levels tried, e.g. `nominal, narrowed, column`.
        levels: &'static str,
    },

    /// The sampling step would make more samples than [`crate::formation::MAX_SAMPLES`] per robot.
    ///
    /// Fix: use a larger `dt_s` (the plan itself does not depend on it).
    #[error("dt_s = {dt_s} s over a {duration_s:.3} s plan makes {samples} samples per robot, more than {max}: use a larger dt_s")]
    TooManySamples {
        /// The step asked for, seconds.
        dt_s: f64,
        /// The plan's duration, seconds.
        duration_s: f64,
        /// Samples it would make.
        samples: f64,
        /// The cap.
        max: usize,
    },

    /// A robot's offset reaches the centre of the reference's curvature (`q K -> 1`): it would
    /// stop or reverse there.
    ///
    /// Fix: plan with a larger turning radius floor, or narrow the formation there.
    #[error("robot {robot} at lateral offset {q_m:.3} m reaches the centre of a turn of radius {radius_m:.3} m near ({x_m:.3}, {y_m:.3}) m (q K -> 1)")]
    OffsetAtTurnCentre {
        /// The robot.
        robot: String,
        /// Its lateral offset, metres.
        q_m: f64,
        /// The turn's radius, metres.
        radius_m: f64,
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
    },
}

impl PlanError {
    /// A [`PlanError::MapFile`] error.
    pub(crate) fn map_file(
        file: impl Into<String>,
        location: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        PlanError::MapFile {
            file: file.into(),
            location: location.into(),
            problem: problem.into(),
        }
    }
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<f64, PlanError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PlanError::InvalidParameter {
            name,
            value,
            expected: "finite and > 0",
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<f64, PlanError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(PlanError::InvalidParameter {
            name,
            value,
            expected: "finite and >= 0",
        })
    }
}
