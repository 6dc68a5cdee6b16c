//! The exact any-angle oracle for small maps, shared by `any_angle_oracle.rs` and
//! `corner_layer.rs`: the visibility graph over the corners of occupied cells, with Dijkstra, for
//! a point robot. Its length is the infimum over collision-free paths (they may come arbitrarily
//! close to corners but not cross an occupied square's interior, nor squeeze through the single
//! point where two occupied squares meet diagonally). It shares no code with the planner.
use formation_core::grid::OccupancyGrid;
use nalgebra::Point2;

/// Whether point `p` is in the interior of the union of occupied closed squares (outside the map
/// counts as occupied): inside an occupied cell, on an edge between two occupied cells, or at a
/// corner of four.
fn in_union_interior(grid: &OccupancyGrid, p: Point2<f64>) -> bool {
    let occ = |x: f64, y: f64| grid.is_occupied(x as i64, y as i64);
    let (fx, fy) = (p.x.floor(), p.y.floor());
    let (on_x, on_y) = (p.x == fx, p.y == fy);
    match (on_x, on_y) {
        (false, false) => occ(fx, fy),
        (true, false) => occ(fx - 1.0, fy) && occ(fx, fy),
        (false, true) => occ(fx, fy - 1.0) && occ(fx, fy),
        (true, true) => {
            occ(fx - 1.0, fy - 1.0) && occ(fx, fy) && occ(fx - 1.0, fy) && occ(fx, fy - 1.0)
        }
    }
}

/// A corner where exactly two diagonally opposite cells are occupied: free space meets itself in a
/// single point there, which no collision-free path can pass.
fn is_pinch(grid: &OccupancyGrid, cx: i64, cy: i64) -> bool {
    let occ = |x: i64, y: i64| grid.is_occupied(x, y);
    let (a, b, c, d) = (
        occ(cx - 1, cy - 1),
        occ(cx, cy),
        occ(cx, cy - 1),
        occ(cx - 1, cy),
    );
    (a && b && !c && !d) || (c && d && !a && !b)
}

/// Segment a-b (cell units) avoids the interior of the occupied union and every pinch: split it
/// at every grid-line crossing; each open piece lies in one cell or along one grid line, so its
/// midpoint decides it, and each crossing point is checked on its own.
pub fn visible(grid: &OccupancyGrid, a: Point2<f64>, b: Point2<f64>) -> bool {
    let d = b - a;
    let mut ts = vec![0.0, 1.0];
    for (p0, dp) in [(a.x, d.x), (a.y, d.y)] {
        if dp != 0.0 {
            let (lo, hi) = if dp > 0.0 {
                (p0, p0 + dp)
            } else {
                (p0 + dp, p0)
            };
            let mut k = lo.ceil();
            while k <= hi {
                ts.push((k - p0) / dp);
                k += 1.0;
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    let at = |t: f64| {
        let p = a + d * t;
        // Snap crossing points onto the grid line they were computed for.
        Point2::new(
            if (p.x - p.x.round()).abs() < 1e-12 {
                p.x.round()
            } else {
                p.x
            },
            if (p.y - p.y.round()).abs() < 1e-12 {
                p.y.round()
            } else {
                p.y
            },
        )
    };
    for w in ts.windows(2) {
        if in_union_interior(grid, at((w[0] + w[1]) / 2.0)) {
            return false;
        }
    }
    ts.iter().all(|&t| {
        let p = at(t);
        let at_pinch =
            p.x == p.x.round() && p.y == p.y.round() && is_pinch(grid, p.x as i64, p.y as i64);
        !(in_union_interior(grid, p) || at_pinch)
    })
}

pub fn visibility_length(grid: &OccupancyGrid, s: Point2<f64>, g: Point2<f64>) -> Option<f64> {
    let (w, h) = (grid.width() as i64, grid.height() as i64);
    let mut vertices = vec![s, g];
    for cy in 0..=h {
        for cx in 0..=w {
            let around = [
                grid.is_occupied(cx - 1, cy - 1),
                grid.is_occupied(cx, cy),
                grid.is_occupied(cx, cy - 1),
                grid.is_occupied(cx - 1, cy),
            ];
            let n = around.iter().filter(|&&o| o).count();
            if n > 0 && n < 4 && !is_pinch(grid, cx, cy) {
                vertices.push(Point2::new(cx as f64, cy as f64));
            }
        }
    }
    let n = vertices.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[0] = 0.0;
    for _ in 0..n {
        let u = (0..n)
            .filter(|&i| !done[i])
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
        if dist[u].is_infinite() {
            return None;
        }
        if u == 1 {
            return Some(dist[1]);
        }
        done[u] = true;
        for v in 0..n {
            if !done[v] {
                let l = (vertices[v] - vertices[u]).norm();
                if dist[u] + l < dist[v] && visible(grid, vertices[u], vertices[v]) {
                    dist[v] = dist[u] + l;
                }
            }
        }
    }
    None
}
