//! The map model: an occupancy grid with a resolution and a world origin (DESIGN.md section 2).
//!
//! Cell `(ix, iy)` covers the closed square
//! `[origin.x + ix*res, origin.x + (ix+1)*res] x [origin.y + iy*res, origin.y + (iy+1)*res]`,
//! with `iy = 0` the bottom row (y up). Everything outside the map counts as occupied.

use crate::error::{check_positive, PlanError};
use nalgebra::Point2;

/// The largest number of cells a map may have: 8192 x 8192.
///
/// The search workspace needs [`crate::search::WORKSPACE_BYTES_PER_CELL`] bytes per cell, so this
/// bounds it at about 4 GiB; larger maps are refused with [`PlanError::MapTooLarge`] instead of
/// aborting on allocation.
pub const MAX_CELLS: usize = 1 << 26;

/// A grid of free and occupied cells with a resolution and a world origin.
///
/// ```
/// use formation_core::grid::OccupancyGrid;
/// use nalgebra::Point2;
/// // 3 x 2 cells of 0.5 m, bottom row first; the middle cell of the bottom row is occupied.
/// let grid = OccupancyGrid::new(3, 2, 0.5, Point2::new(-1.0, 0.0),
///     &[false, true, false, false, false, false]).unwrap();
/// assert!(grid.is_occupied(1, 0));
/// assert!(grid.is_occupied(-1, 0)); // outside counts as occupied
/// assert_eq!(grid.cell_center(1, 0), Point2::new(-0.25, 0.25));
/// assert_eq!(grid.cell_at(Point2::new(-0.3, 0.9)), Some((1, 1)));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution_m: f64,
    origin: Point2<f64>,
    occupied: Vec<bool>,
}

impl OccupancyGrid {
    /// Builds a grid from a row-major slice, row `iy = 0` (the bottom row) first; `true` is occupied.
    ///
    /// Errors: [`PlanError::EmptyGrid`], [`PlanError::CellCountMismatch`], [`PlanError::MapTooLarge`],
    /// and [`PlanError::InvalidParameter`] for a resolution that is not finite and positive or an
    /// origin that is not finite.
    pub fn new(
        width: usize,
        height: usize,
        resolution_m: f64,
        origin: Point2<f64>,
        occupied: &[bool],
    ) -> Result<Self, PlanError> {
        Self::check_shape(width, height, occupied.len(), resolution_m, origin)?;
        Ok(OccupancyGrid {
            width,
            height,
            resolution_m,
            origin,
            occupied: occupied.to_vec(),
        })
    }

    /// Builds a grid from row-major bytes (bottom row first); any non-zero byte is occupied.
    ///
    /// ```
    /// use formation_core::grid::OccupancyGrid;
    /// use nalgebra::Point2;
    /// let grid = OccupancyGrid::from_bytes(2, 1, 1.0, Point2::origin(), &[0, 255]).unwrap();
    /// assert_eq!(grid.occupied_count(), 1);
    /// ```
    pub fn from_bytes(
        width: usize,
        height: usize,
        resolution_m: f64,
        origin: Point2<f64>,
        cells: &[u8],
    ) -> Result<Self, PlanError> {
        Self::check_shape(width, height, cells.len(), resolution_m, origin)?;
        Ok(OccupancyGrid {
            width,
            height,
            resolution_m,
            origin,
            occupied: cells.iter().map(|&c| c != 0).collect(),
        })
    }

    fn check_shape(
        width: usize,
        height: usize,
        len: usize,
        resolution_m: f64,
        origin: Point2<f64>,
    ) -> Result<(), PlanError> {
        if width == 0 || height == 0 {
            return Err(PlanError::EmptyGrid { width, height });
        }
        match width.checked_mul(height) {
            Some(n) if n <= MAX_CELLS => {
                if len != n {
                    return Err(PlanError::CellCountMismatch {
                        width,
                        height,
                        len,
                        expected: n,
                    });
                }
            }
            _ => {
                return Err(PlanError::MapTooLarge {
                    width,
                    height,
                    max_cells: MAX_CELLS,
                })
            }
        }
        check_positive("resolution_m", resolution_m)?;
        for (name, v) in [("origin.x_m", origin.x), ("origin.y_m", origin.y)] {
            if !v.is_finite() {
                return Err(PlanError::InvalidParameter {
                    name,
                    value: v,
                    expected: "finite",
                });
            }
        }
        Ok(())
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Side of one cell in metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// World position of the lower-left corner of cell (0, 0), in metres.
    pub fn origin(&self) -> Point2<f64> {
        self.origin
    }

    /// The cells, row-major, bottom row first; `true` is occupied.
    pub fn cells(&self) -> &[bool] {
        &self.occupied
    }

    /// Number of occupied cells.
    pub fn occupied_count(&self) -> usize {
        self.occupied.iter().filter(|&&o| o).count()
    }

    /// Whether cell `(ix, iy)` is occupied; cells outside the map are.
    #[inline]
    pub fn is_occupied(&self, ix: i64, iy: i64) -> bool {
        if ix < 0 || iy < 0 || ix >= self.width as i64 || iy >= self.height as i64 {
            return true;
        }
        self.occupied[iy as usize * self.width + ix as usize]
    }

    /// Sets cell `(ix, iy)`; returns `false` (and changes nothing) if it is outside the map.
    pub fn set_occupied(&mut self, ix: usize, iy: usize, occupied: bool) -> bool {
        if ix >= self.width || iy >= self.height {
            return false;
        }
        self.occupied[iy * self.width + ix] = occupied;
        true
    }

    /// World position of the centre of cell `(ix, iy)`, in metres.
    #[inline]
    pub fn cell_center(&self, ix: usize, iy: usize) -> Point2<f64> {
        Point2::new(
            self.origin.x + (ix as f64 + 0.5) * self.resolution_m,
            self.origin.y + (iy as f64 + 0.5) * self.resolution_m,
        )
    }

    /// A world point in cell units: `(p - origin) / resolution`.
    #[inline]
    pub fn to_cell_units(&self, p: Point2<f64>) -> (f64, f64) {
        (
            (p.x - self.origin.x) / self.resolution_m,
            (p.y - self.origin.y) / self.resolution_m,
        )
    }

    /// The cell that contains world point `p`, or `None` outside the map. A point on a shared edge
    /// belongs to the cell above or to the right.
    pub fn cell_at(&self, p: Point2<f64>) -> Option<(usize, usize)> {
        let (u, v) = self.to_cell_units(p);
        if !(u >= 0.0 && v >= 0.0) {
            return None;
        }
        // Truncating is flooring here (`u`, `v` >= 0), without a libm call; past the i64 range
        // it saturates, still outside the map.
        let (ix, iy) = ((u as i64) as f64, (v as i64) as f64);
        // The top and right edges of the map still belong to the last cell.
        let ix = if ix == self.width as f64 && u == ix {
            ix - 1.0
        } else {
            ix
        };
        let iy = if iy == self.height as f64 && v == iy {
            iy - 1.0
        } else {
            iy
        };
        if ix < self.width as f64 && iy < self.height as f64 {
            Some((ix as usize, iy as usize))
        } else {
            None
        }
    }

    /// Whether world point `p` lies inside the map's closed rectangle.
    pub fn contains(&self, p: Point2<f64>) -> bool {
        self.cell_at(p).is_some()
    }
}
