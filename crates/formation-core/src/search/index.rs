//! What the default search prepares once per (map, clearance): the clearance mask as two bit
//! sets, one by rows and one by columns, so that a straight jump scans 64 cells per step.
//!
//! A cell is in the mask when the disc of the clearance radius around its centre touches no
//! occupied cell ([`ObstacleMap::point_is_free`]). Memory: 2 bits per cell (plus row padding).

use crate::error::{check_non_negative, PlanError};
use crate::obstacles::ObstacleMap;
use std::time::Instant;

/// What [`SearchIndex::prepare`] cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PrepareStats {
    /// Wall time of the preparation, milliseconds.
    pub prepare_ms: f64,
    /// Heap bytes the index holds.
    pub bytes: usize,
    /// Cells whose centre keeps the clearance (the cells the jump point search walks on).
    pub mask_cells: usize,
}

/// The per-(map, clearance) index of the default search ([`super::Children::Jps`]).
///
/// Built by [`SearchIndex::prepare`] and used by [`super::search_with_index`]; [`super::search`]
/// builds one lazily and keeps it in its workspace, keyed by the map and the clearance.
///
/// ```
/// use formation_core::{grid::OccupancyGrid, obstacles::ObstacleMap};
/// use formation_core::search::SearchIndex;
/// use nalgebra::Point2;
/// let mut cells = vec![false; 64];
/// cells[3 * 8 + 3] = true;
/// let grid = OccupancyGrid::new(8, 8, 1.0, Point2::origin(), &cells).unwrap();
/// let map = ObstacleMap::new(&grid);
/// let (index, stats) = SearchIndex::prepare(&map, 0.0).unwrap();
/// assert_eq!(stats.mask_cells, 63);
/// assert!(!index.cell_is_walkable(3, 3) && index.cell_is_walkable(4, 3));
/// assert_eq!(stats.bytes, index.bytes());
/// // With 0.6 cells of clearance the 4 side neighbours' centres (0.5 from the occupied square)
/// // are out; the diagonal ones (0.707 away) stay in.
/// let (index, _) = SearchIndex::prepare(&map, 0.6).unwrap();
/// assert!(!index.cell_is_walkable(4, 3) && index.cell_is_walkable(4, 4));
/// ```
#[derive(Debug, Clone)]
pub struct SearchIndex {
    pub(crate) map_id: u64,
    pub(crate) clearance_m: f64,
    pub(crate) width: usize,
    pub(crate) height: usize,
    words_per_row: usize,
    words_per_col: usize,
    /// Bit `x % 64` of word `y * words_per_row + x / 64`: cell `(x, y)` is in the mask.
    rows: Vec<u64>,
    /// Bit `y % 64` of word `x * words_per_col + y / 64`: the same mask, transposed.
    cols: Vec<u64>,
}

impl SearchIndex {
    /// Builds the clearance mask of `map` for `clearance_m` (one point test per cell).
    ///
    /// Errors: [`PlanError::InvalidParameter`] for a negative or non-finite clearance.
    pub fn prepare(map: &ObstacleMap, clearance_m: f64) -> Result<(Self, PrepareStats), PlanError> {
        check_non_negative("clearance_m", clearance_m)?;
        let t0 = Instant::now();
        let grid = map.grid();
        let (w, h) = (grid.width(), grid.height());
        let (wpr, wpc) = (w.div_ceil(64), h.div_ceil(64));
        let mut rows = vec![0u64; wpr * h];
        let mut cols = vec![0u64; wpc * w];
        let mut mask_cells = 0;
        for y in 0..h {
            for x in 0..w {
                let free = if clearance_m == 0.0 {
                    !grid.is_occupied(x as i64, y as i64)
                } else {
                    map.point_is_free(grid.cell_center(x, y), clearance_m)
                };
                if free {
                    rows[y * wpr + x / 64] |= 1 << (x % 64);
                    cols[x * wpc + y / 64] |= 1 << (y % 64);
                    mask_cells += 1;
                }
            }
        }
        let index = SearchIndex {
            map_id: map.id(),
            clearance_m,
            width: w,
            height: h,
            words_per_row: wpr,
            words_per_col: wpc,
            rows,
            cols,
        };
        let stats = PrepareStats {
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
            bytes: index.bytes(),
            mask_cells,
        };
        Ok((index, stats))
    }

    /// Heap bytes held (the two bit sets).
    pub fn bytes(&self) -> usize {
        (self.rows.capacity() + self.cols.capacity()) * std::mem::size_of::<u64>()
    }

    /// The clearance this index was prepared for, metres.
    pub fn clearance_m(&self) -> f64 {
        self.clearance_m
    }

    /// Whether this index was prepared from `map` (the same [`ObstacleMap`] or a clone of it).
    pub fn is_for(&self, map: &ObstacleMap) -> bool {
        self.map_id == map.id()
    }

    /// Whether cell `(ix, iy)` is in the mask; `false` outside the map.
    pub fn cell_is_walkable(&self, ix: usize, iy: usize) -> bool {
        self.free(ix as i64, iy as i64)
    }

    #[inline]
    pub(crate) fn free(&self, x: i64, y: i64) -> bool {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return false;
        }
        let (x, y) = (x as usize, y as usize);
        self.rows[y * self.words_per_row + x / 64] >> (x % 64) & 1 == 1
    }

    /// First jump point strictly after `x` along row `y` moving `+x` (`forward`) or `-x`.
    #[inline]
    pub(crate) fn scan_row(
        &self,
        x: usize,
        y: usize,
        forward: bool,
        goal: Option<usize>,
    ) -> Option<usize> {
        scan(
            &self.rows,
            self.words_per_row,
            self.height,
            self.width,
            y,
            x,
            forward,
            goal,
        )
    }

    /// First jump point strictly after `y` along column `x` moving `+y` (`forward`) or `-y`.
    #[inline]
    pub(crate) fn scan_col(
        &self,
        x: usize,
        y: usize,
        forward: bool,
        goal: Option<usize>,
    ) -> Option<usize> {
        scan(
            &self.cols,
            self.words_per_col,
            self.width,
            self.height,
            x,
            y,
            forward,
            goal,
        )
    }
}

/// The straight jump of jump point search without corner cutting, 64 cells per step.
///
/// Along `line` (a row or a column of `len` cells) from `pos`, the first cell `c` past `pos` that
/// is blocked (no jump point: `None`), or is `goal`, or has a forced neighbour: a side line's
/// cell `c` in the mask while that side line's cell before `c` (in the direction of travel) is
/// not. Cells outside the map count as blocked.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
#[inline]
fn scan(
    bits: &[u64],
    wpl: usize,
    lines: usize,
    len: usize,
    line: usize,
    pos: usize,
    forward: bool,
    goal: Option<usize>,
) -> Option<usize> {
    let at = |l: usize| &bits[l * wpl..(l + 1) * wpl];
    let cur = at(line);
    let side_a = (line + 1 < lines).then(|| at(line + 1));
    let side_b = (line > 0).then(|| at(line - 1));
    let word = |s: Option<&[u64]>, i: usize| s.map_or(0, |s| s[i]);
    let goal_bit = |i: usize| match goal {
        Some(g) if g / 64 == i => 1u64 << (g % 64),
        _ => 0,
    };
    let hit =
        |c: usize| -> Option<usize> { (c < len && cur[c / 64] >> (c % 64) & 1 == 1).then_some(c) };
    if forward {
        let start = pos + 1;
        if start >= len {
            return None;
        }
        for i in start / 64..wpl {
            let (a, b) = (word(side_a, i), word(side_b, i));
            let carry = |s: Option<&[u64]>| if i > 0 { word(s, i - 1) >> 63 } else { 0 };
            let a_before = (a << 1) | carry(side_a);
            let b_before = (b << 1) | carry(side_b);
            let mut stop = !cur[i] | (a & !a_before) | (b & !b_before) | goal_bit(i);
            if i == start / 64 {
                stop &= !0u64 << (start % 64);
            }
            if stop != 0 {
                return hit(i * 64 + stop.trailing_zeros() as usize);
            }
        }
        None
    } else {
        if pos == 0 {
            return None;
        }
        let start = pos - 1;
        for i in (0..=start / 64).rev() {
            let (a, b) = (word(side_a, i), word(side_b, i));
            let carry = |s: Option<&[u64]>| if i + 1 < wpl { word(s, i + 1) << 63 } else { 0 };
            let a_before = (a >> 1) | carry(side_a);
            let b_before = (b >> 1) | carry(side_b);
            let mut stop = !cur[i] | (a & !a_before) | (b & !b_before) | goal_bit(i);
            if i == start / 64 && start % 64 != 63 {
                stop &= (1u64 << (start % 64 + 1)) - 1;
            }
            if stop != 0 {
                return hit(i * 64 + 63 - stop.leading_zeros() as usize);
            }
        }
        None
    }
}
