//! The rapier2d-f64 side of the replay (DESIGN.md section 9): the occupied cells as fixed
//! cuboids, the robots as kinematic sensor discs, and the queries the replay asks of them (disc
//! intersections at a sample, a point's distance to the obstacles, a segment's distance to the
//! obstacles). This is the only file of the crate that speaks rapier.

use crate::grid::OccupancyGrid;
use rapier2d_f64::prelude::*;

/// The physics world of one replay.
pub(super) struct World {
    world: PhysicsWorld,
    robots: Vec<(RigidBodyHandle, ColliderHandle)>,
    /// Longest distance a point query looks: the map's extent.
    span_m: f64,
}

/// What a sample's intersection pass found: index pairs `(i, None)` for robot `i` against an
/// obstacle, `(i, Some(j))` with `i < j` for two robots.
pub(super) type SampleHits = Vec<(usize, Option<usize>)>;

impl World {
    /// The obstacles of `grid` and one disc per radius, at the given first positions.
    pub(super) fn new(grid: &OccupancyGrid, robots: &[(f64, (f64, f64))]) -> Self {
        let mut world = PhysicsWorld::default();
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        for (x0, y0, x1, y1) in obstacle_rectangles(grid) {
            let c = ColliderBuilder::cuboid((x1 - x0) / 2.0, (y1 - y0) / 2.0)
                .translation(Vector::new((x0 + x1) / 2.0, (y0 + y1) / 2.0));
            world.insert_collider(c, Some(ground));
        }
        let handles = robots
            .iter()
            .map(|&(radius_m, (x, y))| {
                let body =
                    RigidBodyBuilder::kinematic_position_based().translation(Vector::new(x, y));
                let collider = ColliderBuilder::ball(radius_m)
                    .sensor(true)
                    .active_collision_types(
                        ActiveCollisionTypes::default()
                            | ActiveCollisionTypes::KINEMATIC_FIXED
                            | ActiveCollisionTypes::KINEMATIC_KINEMATIC,
                    )
                    .active_events(ActiveEvents::COLLISION_EVENTS);
                world.insert(body, collider)
            })
            .collect();
        // One collision pass builds the broad phase that the point and shape queries use.
        world.detect_collisions(&(), &());
        let span_m = grid.resolution_m() * (grid.width() + grid.height()) as f64;
        World {
            world,
            robots: handles,
            span_m,
        }
    }

    /// Puts the robots at `positions` and returns every overlapping pair, sorted.
    pub(super) fn intersections_at(&mut self, positions: &[(f64, f64)]) -> SampleHits {
        for (&(x, y), &(body, _)) in positions.iter().zip(&self.robots) {
            self.world.bodies[body].set_translation(Vector::new(x, y), true);
        }
        // Positions only, no integration: the intersections are those of these positions.
        self.world.detect_collisions(&(), &());
        let owner = |h: ColliderHandle| self.robots.iter().position(|&(_, c)| c == h);
        let mut hits: SampleHits = Vec::new();
        for (a, b, intersecting) in self.world.narrow_phase.intersection_pairs() {
            if !intersecting {
                continue;
            }
            match (owner(a), owner(b)) {
                (Some(i), Some(j)) => hits.push((i.min(j), Some(i.max(j)))),
                (Some(i), None) | (None, Some(i)) => hits.push((i, None)),
                (None, None) => {}
            }
        }
        hits.sort_unstable();
        hits.dedup();
        hits
    }

    /// Distance from `(x, y)` to the nearest obstacle (0 inside one, `INFINITY` beyond the map's
    /// extent).
    pub(super) fn obstacle_distance(&self, x: f64, y: f64) -> f64 {
        let p = Vector::new(x, y);
        match self
            .world
            .project_point(p, self.span_m, true, QueryFilter::only_fixed())
        {
            Some((_, proj)) if proj.is_inside => 0.0,
            Some((_, proj)) => (proj.point - p).length(),
            None => f64::INFINITY,
        }
    }

    /// Exact distance from the segment `a`-`b` to the nearest obstacle, given an upper bound
    /// `at_most_m` of it (the distance of either end): only obstacles within that reach are asked.
    pub(super) fn segment_obstacle_distance(
        &self,
        a: (f64, f64),
        b: (f64, f64),
        at_most_m: f64,
    ) -> f64 {
        let (a, b) = (Vector::new(a.0, a.1), Vector::new(b.0, b.1));
        if at_most_m <= 0.0 {
            return 0.0;
        }
        // Every obstacle closer than `at_most_m` meets this capsule (a little wider, for rounding).
        let reach = Capsule::new(a, b, at_most_m * (1.0 + 1e-9) + 1e-12);
        let segment = Segment::new(a, b);
        let dispatcher = self.world.narrow_phase.query_dispatcher();
        let mut best = at_most_m;
        for (_, co) in self
            .world
            .intersect_shape(Pose::IDENTITY, &reach, QueryFilter::only_fixed())
        {
            if let Ok(d) = dispatcher.distance(co.position(), &segment, co.shape()) {
                best = best.min(d.distance);
            }
        }
        best
    }
}

/// Occupied cells as rectangles `(x0, y0, x1, y1)` in metres: runs along each row, merged with
/// identical runs of the rows above, plus four rectangles for the outside of the map.
pub(super) fn obstacle_rectangles(grid: &OccupancyGrid) -> Vec<(f64, f64, f64, f64)> {
    let (w, h, res, o) = (
        grid.width(),
        grid.height(),
        grid.resolution_m(),
        grid.origin(),
    );
    // Open rectangles keyed by their run: (x_start, x_end) -> (y_start, row count).
    let mut open: Vec<(usize, usize, usize)> = Vec::new(); // (x0, x1, y0)
    let mut out = Vec::new();
    let to_m = |x0: usize, x1: usize, y0: usize, y1: usize| {
        (
            o.x + x0 as f64 * res,
            o.y + y0 as f64 * res,
            o.x + x1 as f64 * res,
            o.y + y1 as f64 * res,
        )
    };
    for iy in 0..=h {
        let mut runs = Vec::new();
        if iy < h {
            let mut ix = 0;
            while ix < w {
                if grid.is_occupied(ix as i64, iy as i64) {
                    let start = ix;
                    while ix < w && grid.is_occupied(ix as i64, iy as i64) {
                        ix += 1;
                    }
                    runs.push((start, ix));
                } else {
                    ix += 1;
                }
            }
        }
        let mut still_open = Vec::new();
        for &(x0, x1, y0) in &open {
            if runs.contains(&(x0, x1)) {
                still_open.push((x0, x1, y0));
            } else {
                out.push(to_m(x0, x1, y0, iy));
            }
        }
        for &(x0, x1) in &runs {
            if !still_open.iter().any(|&(a, b, _)| (a, b) == (x0, x1)) {
                still_open.push((x0, x1, iy));
            }
        }
        open = still_open;
    }
    // The outside, as four slabs one map-size thick.
    let (mw, mh) = (w as f64 * res, h as f64 * res);
    let t = mw.max(mh);
    out.push((o.x - t, o.y - t, o.x + mw + t, o.y));
    out.push((o.x - t, o.y + mh, o.x + mw + t, o.y + mh + t));
    out.push((o.x - t, o.y, o.x, o.y + mh));
    out.push((o.x + mw, o.y, o.x + mw + t, o.y + mh));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    #[test]
    fn rectangles_cover_exactly_the_occupied_cells() {
        let cells: Vec<bool> = (0..12 * 9).map(|i| (i * 7919) % 5 < 2).collect();
        let grid = OccupancyGrid::new(12, 9, 0.5, Point2::new(1.0, -2.0), &cells).unwrap();
        let rects = obstacle_rectangles(&grid);
        for iy in 0..9 {
            for ix in 0..12 {
                let c = grid.cell_center(ix, iy);
                let covered = rects
                    .iter()
                    .any(|&(x0, y0, x1, y1)| c.x > x0 && c.x < x1 && c.y > y0 && c.y < y1);
                assert_eq!(
                    covered,
                    grid.is_occupied(ix as i64, iy as i64),
                    "cell ({ix}, {iy})"
                );
            }
        }
    }

    #[test]
    fn segment_distance_is_exact_for_a_single_cell() {
        // One cell [2, 3] x [2, 3]; a segment along y = 1 from x = 1.5 to 5: distance 1 (to the
        // cell and to the outside below).
        let mut cells = vec![false; 100];
        cells[2 * 10 + 2] = true;
        let grid = OccupancyGrid::new(10, 10, 1.0, Point2::origin(), &cells).unwrap();
        let w = World::new(&grid, &[]);
        let d = w.segment_obstacle_distance((1.5, 1.0), (5.0, 1.0), 1.5);
        assert!((d - 1.0).abs() < 1e-9, "{d}");
        // A diagonal past the corner (3, 3): distance from the corner to the line x + y = 7.
        let d = w.segment_obstacle_distance((3.0, 4.0), (4.0, 3.0), 5.0);
        assert!((d - 1.0 / 2f64.sqrt()).abs() < 1e-9, "{d}");
        // Through the cell: 0.
        assert_eq!(
            w.segment_obstacle_distance((1.5, 2.5), (3.5, 2.5), 0.5),
            0.0
        );
    }
}
