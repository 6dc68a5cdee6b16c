//! What the default search prepares once per (map, clearance): the clearance mask as two bit
//! sets, one by rows and one by columns, so that a straight jump scans 64 cells per step.
//!
//! A cell is in the mask when the disc of the clearance radius around its centre touches no
//! occupied cell ([`ObstacleMap::point_is_free`]). Memory: 2 bits per cell (plus row padding).

use crate::error::{check_non_negative, PlanError};
use crate::obstacles::{ObstacleMap, SLACK_CELLS};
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
    /// Builds the clearance mask of `map` for `clearance_m`: the same cells as one
    /// [`ObstacleMap::point_is_free`] test per cell centre would give, computed as the occupied
    /// cells dilated by the disc's footprint, 64 cells per word operation.
    ///
    /// Errors: [`PlanError::InvalidParameter`] for a negative or non-finite clearance.
    pub fn prepare(map: &ObstacleMap, clearance_m: f64) -> Result<(Self, PrepareStats), PlanError> {
        check_non_negative("clearance_m", clearance_m)?;
        let t0 = Instant::now();
        let grid = map.grid();
        let (w, h) = (grid.width(), grid.height());
        let (wpr, wpc) = (w.div_ceil(64), h.div_ceil(64));
        let rows = clearance_rows(map, clearance_m / grid.resolution_m(), wpr);
        let mut cols = vec![0u64; wpc * w];
        let mut mask_cells = 0;
        for y in 0..h {
            for (i, &word) in rows[y * wpr..(y + 1) * wpr].iter().enumerate() {
                let mut bits = word;
                while bits != 0 {
                    let x = i * 64 + bits.trailing_zeros() as usize;
                    cols[x * wpc + y / 64] |= 1 << (y % 64);
                    mask_cells += 1;
                    bits &= bits - 1;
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

/// The mask's rows (`wpr` words per row): cell `(x, y)` is in it when no occupied cell, nor any
/// cell outside the map, meets the disc of `c` cells (plus [`SLACK_CELLS`], as the exact tests
/// keep) around its centre.
///
/// Why this is the per-cell point test: from a cell centre, the closed square at offset
/// `(ox, oy)` lies `sqrt(a(ox)^2 + a(oy)^2)` away with `a(o) = max(|o| - 1/2, 0)`, the same for
/// every cell (half-integers: exact in `f64`). So the blocked cells are the occupied ones
/// dilated by the footprint `{(ox, oy): a(ox)^2 + a(oy)^2 <= (c + slack)^2}`, which is, row by
/// row, an interval `|ox| <= half_width(oy)`: each row of the result is an OR over `oy` of the
/// occupied row `y + oy` dilated by that half-width.
fn clearance_rows(map: &ObstacleMap, c: f64, wpr: usize) -> Vec<u64> {
    let grid = map.grid();
    let (w, h) = (grid.width(), grid.height());
    let mut rows = vec![0u64; wpr * h];
    let c2 = (c + SLACK_CELLS) * (c + SLACK_CELLS);
    let reach = (c + SLACK_CELLS).floor() as i64 + 1;
    if c > 0.0 && reach > w.min(h) as i64 {
        // Every centre is within min(w, h) / 2 cells of the outside: nothing is in the mask.
        return rows;
    }
    let a = |o: i64| (o.abs() as f64 - 0.5).max(0.0);
    // Half-width of the footprint in each row offset, `None` where the row is out of reach.
    let reach = if c == 0.0 { 0 } else { reach };
    let half_widths: Vec<Option<i64>> = (-reach..=reach)
        .map(|oy| {
            (0..=reach)
                .take_while(|&ox| a(ox).powi(2) + a(oy).powi(2) <= c2)
                .last()
        })
        .collect();
    // Occupied bits of the map framed by `reach` cells of outside (occupied) on every side.
    let pad = reach as usize;
    let pw = w + 2 * pad;
    let pwords = pw.div_ceil(64) + 1;
    let ph = h + 2 * pad;
    let mut occupied = vec![0u64; pwords * ph];
    for py in 0..ph {
        let row = &mut occupied[py * pwords..(py + 1) * pwords];
        for px in 0..pw {
            let (x, y) = (px as i64 - pad as i64, py as i64 - pad as i64);
            if grid.is_occupied(x, y) {
                row[px / 64] |= 1 << (px % 64);
            }
        }
    }
    let (mut blocked, mut spread, mut shifted) =
        (vec![0u64; pwords], vec![0u64; pwords], vec![0u64; pwords]);
    for y in 0..h {
        blocked.fill(0);
        for (k, half_width) in half_widths.iter().enumerate() {
            let Some(half_width) = *half_width else {
                continue;
            };
            let py = y + k; // the occupied row y + oy, framed
            spread.copy_from_slice(&occupied[py * pwords..(py + 1) * pwords]);
            dilate(&mut spread, &mut shifted, half_width as usize);
            for (b, s) in blocked.iter_mut().zip(&spread) {
                *b |= s;
            }
        }
        // Cell x of the map is bit x + pad of the framed row.
        let out = &mut rows[y * wpr..(y + 1) * wpr];
        for (i, word) in out.iter_mut().enumerate() {
            let bit = i * 64 + pad;
            let (lo, hi) = (blocked[bit / 64], blocked[bit / 64 + 1]);
            let framed = if bit % 64 == 0 {
                lo
            } else {
                (lo >> (bit % 64)) | (hi << (64 - bit % 64))
            };
            let valid = if (i + 1) * 64 <= w {
                !0
            } else {
                (1u64 << (w % 64)) - 1
            };
            *word = !framed & valid;
        }
    }
    rows
}

/// Dilates the bit row `bits` by `half_width` cells either way (every set bit spreads over
/// `[x - half_width, x + half_width]`), by doubling spans; `tmp` is scratch of the same length.
fn dilate(bits: &mut [u64], tmp: &mut [u64], half_width: usize) {
    let mut span = 0;
    while span < half_width {
        let step = (span + 1).min(half_width - span);
        tmp.copy_from_slice(bits);
        shift_or(bits, tmp, step, true);
        shift_or(bits, tmp, step, false);
        span += step;
    }
}

/// `dst |= src` shifted by `k` bits towards higher (`up`) or lower bit indices.
fn shift_or(dst: &mut [u64], src: &[u64], k: usize, up: bool) {
    let (words, bits) = (k / 64, k % 64);
    let n = src.len();
    let at = |i: isize| -> u64 {
        if i < 0 || i as usize >= n {
            0
        } else {
            src[i as usize]
        }
    };
    for (i, d) in dst.iter_mut().enumerate() {
        let i = i as isize;
        let v = if up {
            let j = i - words as isize;
            if bits == 0 {
                at(j)
            } else {
                (at(j) << bits) | (at(j - 1) >> (64 - bits))
            }
        } else {
            let j = i + words as isize;
            if bits == 0 {
                at(j)
            } else {
                (at(j) >> bits) | (at(j + 1) << (64 - bits))
            }
        };
        *d |= v;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::OccupancyGrid;
    use nalgebra::Point2;

    /// SplitMix64, so the maps are the same on every machine.
    fn rng(seed: u64) -> impl FnMut() -> u64 {
        let mut s = seed;
        move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
    }

    /// The dilated mask is the per-cell exact point test, cell for cell: widths across word
    /// boundaries, densities from empty to dense, clearances on and off the footprint's
    /// boundaries (half-integers, `sqrt(1/2)`), resolutions and origins other than 1 and 0, and
    /// clearances larger than the map.
    #[test]
    fn mask_is_the_point_test() {
        let mut next = rng(7);
        let clearances = [
            0.0,
            0.1,
            0.5,
            0.5 - 1e-9,
            0.5 + 1e-9,
            std::f64::consts::FRAC_1_SQRT_2,
            0.75,
            1.0,
            1.2,
            1.5,
            2.3,
            3.0,
            6.7,
        ];
        for case in 0..60 {
            let w = 1 + (next() % 140) as usize;
            let h = 1 + (next() % 90) as usize;
            let density = [0.0, 0.02, 0.1, 0.3, 0.6][case % 5];
            let cells: Vec<bool> = (0..w * h)
                .map(|_| (next() % 1000) as f64 / 1000.0 < density)
                .collect();
            let (res, origin) = if case % 3 == 0 {
                (0.05, Point2::new(-10.0, 3.25))
            } else {
                (1.0, Point2::origin())
            };
            let grid = OccupancyGrid::new(w, h, res, origin, &cells).unwrap();
            let map = ObstacleMap::new(&grid);
            for &c in &clearances {
                let clearance_m = c * res;
                let (index, stats) = SearchIndex::prepare(&map, clearance_m).unwrap();
                let mut count = 0;
                for y in 0..h {
                    for x in 0..w {
                        let expected = if clearance_m == 0.0 {
                            !grid.is_occupied(x as i64, y as i64)
                        } else {
                            map.point_is_free(grid.cell_center(x, y), clearance_m)
                        };
                        assert_eq!(
                            index.cell_is_walkable(x, y),
                            expected,
                            "case {case} ({w}x{h}, res {res}) clearance {c} cells at ({x}, {y})"
                        );
                        // The transposed copy holds the same cells.
                        let col = index.cols[x * index.words_per_col + y / 64] >> (y % 64) & 1;
                        assert_eq!(col == 1, expected);
                        count += expected as usize;
                    }
                }
                assert_eq!(stats.mask_cells, count);
            }
        }
    }
}
