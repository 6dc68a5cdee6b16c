//! `Map`: an occupancy grid with its exact obstacle model; pickles as its cells.

use crate::errors::{guarded, raise};
use formation_core::grid::OccupancyGrid;
use formation_core::nalgebra::Point2;
use formation_core::obstacles::ObstacleMap;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use std::sync::Arc;

pub(crate) fn point((x, y): (f64, f64)) -> Point2<f64> {
    Point2::new(x, y)
}

/// An occupancy grid with its exact obstacle model. `occupied[iy, ix]`, row `iy = 0` at the
/// bottom (y up), any non-zero byte occupied.
#[pyclass(module = "formation._formation", frozen)]
pub(crate) struct Map {
    pub(crate) map: Arc<ObstacleMap>,
}

impl Map {
    pub(crate) fn from_grid(grid: &OccupancyGrid) -> Self {
        Map {
            map: Arc::new(ObstacleMap::new(grid)),
        }
    }
}

#[pymethods]
impl Map {
    #[new]
    #[pyo3(signature = (occupied, resolution_m = 1.0, origin = (0.0, 0.0)))]
    fn new(
        py: Python<'_>,
        occupied: PyReadonlyArray2<'_, u8>,
        resolution_m: f64,
        origin: (f64, f64),
    ) -> PyResult<Self> {
        let shape = occupied.shape();
        let (h, w) = (shape[0], shape[1]);
        let cells = occupied.as_slice().map_err(|_| {
            raise(
                py,
                "InvalidArrayError",
                "occupied must be C-contiguous".into(),
            )
        })?;
        let grid = guarded(py, || {
            OccupancyGrid::from_bytes(w, h, resolution_m, point(origin), cells)
        })?;
        Ok(Map::from_grid(&grid))
    }

    /// Loads a Moving AI `.map` (1 m per cell) or a ROS map_server `.yaml`.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        let grid = guarded(py, || formation_core::io::load_map(&path))?;
        Ok(Map::from_grid(&grid))
    }

    #[getter]
    fn width(&self) -> usize {
        self.map.grid().width()
    }

    #[getter]
    fn height(&self) -> usize {
        self.map.grid().height()
    }

    #[getter]
    fn resolution_m(&self) -> f64 {
        self.map.grid().resolution_m()
    }

    #[getter]
    fn origin(&self) -> (f64, f64) {
        let o = self.map.grid().origin();
        (o.x, o.y)
    }

    /// The cells as a `(height, width)` bool array, row 0 at the bottom.
    fn occupied<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        let g = self.map.grid();
        Array2::from_shape_vec((g.height(), g.width()), g.cells().to_vec())
            .expect("shape")
            .into_pyarray(py)
    }

    /// Whether a disc of radius `clearance_m` swept from `a` to `b` touches no occupied cell.
    #[pyo3(signature = (a, b, clearance_m = 0.0))]
    fn segment_is_free(&self, a: (f64, f64), b: (f64, f64), clearance_m: f64) -> bool {
        self.map.segment_is_free(point(a), point(b), clearance_m)
    }

    /// Whether a disc of radius `clearance_m` at `p` touches no occupied cell.
    #[pyo3(signature = (p, clearance_m = 0.0))]
    fn point_is_free(&self, p: (f64, f64), clearance_m: f64) -> bool {
        self.map.point_is_free(point(p), clearance_m)
    }

    /// Pickles as `Map(occupied as uint8, resolution_m, origin)`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let g = self.map.grid();
        let cells: Vec<u8> = g.cells().iter().map(|&c| c as u8).collect();
        let occupied = Array2::from_shape_vec((g.height(), g.width()), cells)
            .expect("shape")
            .into_pyarray(py);
        let cls = py.get_type::<Map>();
        let args = (occupied, g.resolution_m(), self.origin()).into_pyobject(py)?;
        PyTuple::new(py, [cls.into_any(), args.into_any()])
    }

    fn __repr__(&self) -> String {
        let g = self.map.grid();
        format!(
            "Map(width={}, height={}, resolution_m={}, origin=({}, {}))",
            g.width(),
            g.height(),
            g.resolution_m(),
            g.origin().x,
            g.origin().y
        )
    }
}
