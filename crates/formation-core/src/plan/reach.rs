//! A cheap, provably conservative "no path" test in front of the search with an extra margin
//! (DESIGN.md section 2): a failed loose A* explores the whole free space once per `k`, which
//! costs orders of magnitude more than a flood fill over the distance transform.
//!
//! Why it is conservative: a search path with clearance `c` is a curve from start to goal whose
//! every point `p` has distance `d(p, O) > c` to the occupied squares (the map's outside
//! included). Each cell square `S` the curve enters holds such a `p`, and the distance is
//! 1-Lipschitz, so `d(S, O) >= d(p, O) - diam(S) > c - res * sqrt(2)`. The curve passes from
//! square to square across shared edges or corners, so those cells form an 8-connected chain.
//! When no 8-connected chain of cells with `cell_clearance_m > c - res * sqrt(2)` joins the
//! start's cell to the goal's, no search with clearance `c` can succeed.

use crate::obstacles::ObstacleMap;
use nalgebra::Point2;

/// Reusable memory of [`Reach::may_connect`] for maps of one size.
#[derive(Debug, Clone)]
pub(crate) struct Reach {
    width: usize,
    height: usize,
    seen: Vec<u64>,
    stack: Vec<u32>,
    /// The last answers that say something about other clearances, for one map and pair of
    /// points: the largest clearance found connected and the smallest found apart (the passable
    /// cells only grow as the clearance shrinks, so both answers carry over).
    memo: Option<Memo>,
}

#[derive(Debug, Clone, Copy)]
struct Memo {
    map_id: u64,
    start: Point2<f64>,
    goal: Point2<f64>,
    connected_at: f64,
    apart_at: f64,
}

impl Reach {
    pub(crate) fn new(width: usize, height: usize) -> Self {
        let cells = width * height;
        Reach {
            width,
            height,
            seen: vec![0; cells.div_ceil(64)],
            stack: Vec::with_capacity(cells),
            memo: None,
        }
    }

    /// `false` only when no search with clearance `clearance_m` can join `start` to `goal` (see
    /// the module docs); `true` says nothing. A map of another size than the workspace's, or a
    /// point outside the map, gives `true` so the search reports the problem itself.
    pub(crate) fn may_connect(
        &mut self,
        map: &ObstacleMap,
        start: Point2<f64>,
        goal: Point2<f64>,
        clearance_m: f64,
    ) -> bool {
        let grid = map.grid();
        let (w, h) = (grid.width(), grid.height());
        if w != self.width || h != self.height || !clearance_m.is_finite() {
            return true;
        }
        let (Some(s), Some(g)) = (grid.cell_at(start), grid.cell_at(goal)) else {
            return true;
        };
        let memo = self
            .memo
            .filter(|m| m.map_id == map.id() && m.start == start && m.goal == goal);
        if let Some(m) = memo {
            if clearance_m <= m.connected_at {
                return true;
            }
            if clearance_m >= m.apart_at {
                return false;
            }
        }
        let connected = self.flood(map, s, g, clearance_m);
        let mut m = memo.unwrap_or(Memo {
            map_id: map.id(),
            start,
            goal,
            connected_at: f64::NEG_INFINITY,
            apart_at: f64::INFINITY,
        });
        if connected {
            m.connected_at = m.connected_at.max(clearance_m);
        } else {
            m.apart_at = m.apart_at.min(clearance_m);
        }
        self.memo = Some(m);
        connected
    }

    /// The flood fill of [`Reach::may_connect`] from cell `s` to cell `g`.
    fn flood(
        &mut self,
        map: &ObstacleMap,
        s: (usize, usize),
        g: (usize, usize),
        clearance_m: f64,
    ) -> bool {
        let grid = map.grid();
        let (w, h) = (grid.width(), grid.height());
        // Strictly above the bound of the module docs, minus a rounding allowance (a lower
        // threshold lets more cells in, so it keeps the test conservative).
        let threshold = clearance_m - grid.resolution_m() * std::f64::consts::SQRT_2 - 1e-9;
        // On the squared distance in cells, without a root per cell; the allowance only lets
        // more cells in.
        let t_cells = threshold / grid.resolution_m();
        let min_d2 = if t_cells < 0.0 {
            -1.0
        } else {
            t_cells * t_cells * (1.0 - 1e-12) - 1e-9
        };
        let passable = |ix: usize, iy: usize| {
            !grid.is_occupied(ix as i64, iy as i64) && map.cell_dist2(ix, iy) as f64 > min_d2
        };
        if !passable(s.0, s.1) || !passable(g.0, g.1) {
            return false;
        }
        self.seen.fill(0);
        self.stack.clear();
        let (si, gi) = (s.1 * w + s.0, g.1 * w + g.0);
        self.seen[si / 64] |= 1 << (si % 64);
        self.stack.push(si as u32);
        // Depth first, the neighbour nearest the goal pushed last so it is expanded first (the
        // order only changes how soon the goal is found, not whether).
        while let Some(c) = self.stack.pop() {
            let c = c as usize;
            if c == gi {
                return true;
            }
            let (cx, cy) = ((c % w) as i64, (c / w) as i64);
            let mut best: Option<(i64, u32)> = None;
            for dy in -1..=1_i64 {
                for dx in -1..=1_i64 {
                    let (nx, ny) = (cx + dx, cy + dy);
                    if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let ni = ny as usize * w + nx as usize;
                    if self.seen[ni / 64] & (1 << (ni % 64)) != 0
                        || !passable(nx as usize, ny as usize)
                    {
                        continue;
                    }
                    self.seen[ni / 64] |= 1 << (ni % 64);
                    let d = (nx - g.0 as i64).pow(2) + (ny - g.1 as i64).pow(2);
                    match best {
                        Some((bd, _)) if bd <= d => self.stack.push(ni as u32),
                        Some((_, bi)) => {
                            self.stack.push(bi);
                            best = Some((d, ni as u32));
                        }
                        None => best = Some((d, ni as u32)),
                    }
                }
            }
            if let Some((_, bi)) = best {
                self.stack.push(bi);
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;
    use crate::search::{search, SearchOptions, SearchWorkspace};

    /// A wall at x = 10 with a gap of `gap` cells at the top; 0.1 m cells.
    fn wall_map(gap: usize) -> ObstacleMap {
        let mut cells = vec![false; 400];
        for iy in 0..20 - gap {
            cells[iy * 20 + 10] = true;
        }
        ObstacleMap::new(&OccupancyGrid::new(20, 20, 0.1, Point2::origin(), &cells).unwrap())
    }

    #[test]
    fn never_rejects_what_the_search_finds_and_rejects_the_closed_gap() {
        let (a, b) = (Point2::new(0.25, 0.25), Point2::new(1.75, 0.25));
        let mut reach = Reach::new(20, 20);
        let mut ws = SearchWorkspace::new(20, 20).unwrap();
        let mut rejected = 0;
        for gap in 0..4 {
            let map = wall_map(gap);
            for step in 0..30 {
                let c = 0.01 * step as f64;
                let opts = SearchOptions {
                    clearance_m: c,
                    ..SearchOptions::default()
                };
                let found = search(&mut ws, &map, a, b, &opts).is_ok();
                let may = reach.may_connect(&map, a, b, c);
                assert!(
                    may || !found,
                    "gap {gap}, clearance {c}: rejected a path found"
                );
                rejected += usize::from(!may);
            }
        }
        // Closed wall: rejected at every clearance; narrow gaps: at the larger clearances.
        assert!(rejected > 60, "{rejected}");
        assert!(!reach.may_connect(&wall_map(0), a, b, 0.0));
        assert!(reach.may_connect(&wall_map(3), a, b, 0.0));
    }
}
