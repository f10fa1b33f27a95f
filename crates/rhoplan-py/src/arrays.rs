//! numpy arrays in and out. Every array handed to Python is built here, in Rust, as a new
//! array that owns its data (never a view into a simulation), one array per call.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike2};
use pyo3::prelude::*;
use rhoplan::map::{Grid, GridError, Position};

use crate::value_error;

/// An obstacle array from Python: anything numpy turns into a 2-D `bool` array.
pub(crate) type GridArray<'py> = PyArrayLike2<'py, bool, AllowTypeChange>;

/// Two `(n, 2)` arrays of `(x, y)` rows.
pub(crate) type XyPair<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<i64>>);

/// The obstacles of `grid` as a `(height, width)` `bool` array, `True` for an obstacle.
pub(crate) fn grid_array<'py>(py: Python<'py>, grid: &Grid) -> Bound<'py, PyArray2<bool>> {
    let shape = (grid.height() as usize, grid.width() as usize);
    obstacle_array(py, shape, grid.blocked_cells().to_vec())
}

/// A `(height, width)` `bool` array of the row-major obstacle flags `cells`.
pub(crate) fn obstacle_array(
    py: Python<'_>,
    shape: (usize, usize),
    cells: Vec<bool>,
) -> Bound<'_, PyArray2<bool>> {
    Array2::from_shape_vec(shape, cells)
        .expect("one flag per cell, row-major")
        .into_pyarray(py)
}

/// A grid of the obstacles of a `(height, width)` array, at most `limit` cells.
pub(crate) fn grid_from_array(array: &GridArray<'_>, limit: u64) -> PyResult<Grid> {
    let view = array.as_array();
    let (height, width) = view.dim();
    let mut grid = Grid::with_limit(width as u64, height as u64, limit).map_err(|e| {
        let hint = if matches!(e, GridError::TooLarge { .. }) {
            " (max_cells)"
        } else {
            ""
        };
        value_error(format!("grid: {e}{hint}"))
    })?;
    for ((y, x), &blocked) in view.indexed_iter() {
        if blocked {
            grid.set_blocked(grid.cell(x as u32, y as u32), true);
        }
    }
    Ok(grid)
}

/// `positions` as an `(n, 2)` `int64` array of `(x, y)` rows.
pub(crate) fn xy_array<'py>(py: Python<'py>, positions: &[Position]) -> Bound<'py, PyArray2<i64>> {
    let flat = positions
        .iter()
        .flat_map(|p| [i64::from(p.x), i64::from(p.y)])
        .collect();
    Array2::from_shape_vec((positions.len(), 2), flat)
        .expect("two numbers per position")
        .into_pyarray(py)
}

/// The rows of an `(n, 2)` array as positions; `which` (`start`, `target`) names them in
/// errors. A coordinate that is no position (negative, too large) is off the map, as the
/// library says of a position outside the grid.
pub(crate) fn positions_of(array: &Bound<'_, PyAny>, which: &str) -> PyResult<Vec<Position>> {
    rows_of(array, &format!("{which}s"), "n", |robot, x, y| {
        format!("robot {robot}: {which} ({x}, {y}) is off the map")
    })
}

/// The rows of an `(m, 2)` array of lifelong tasks' cells as positions; an error names the
/// row (`task 3: (60, 2) is off the map`).
pub(crate) fn task_positions_of(array: &Bound<'_, PyAny>) -> PyResult<Vec<Position>> {
    rows_of(array, "tasks", "m", |row, x, y| {
        format!("task {row}: ({x}, {y}) is off the map")
    })
}

/// The rows of an `(m, 2)` array of obstacle cells as positions; an error names the row
/// (`obstacle 3: (60, 2) is off the map`).
pub(crate) fn obstacle_positions_of(array: &Bound<'_, PyAny>) -> PyResult<Vec<Position>> {
    rows_of(array, "obstacles", "m", |row, x, y| {
        format!("obstacle {row}: ({x}, {y}) is off the map")
    })
}

/// One `(x, y)` cell, read as a row of [`positions_of`] (whole numbers only); a coordinate
/// that is no position is off the map (`robot 3: target (-1, 2) is off the map`).
pub(crate) fn position_of(xy: &Bound<'_, PyAny>, robot: usize) -> PyResult<Position> {
    let row = pyo3::types::PyList::new(xy.py(), [xy])?;
    let mut rows = rows_of(row.as_any(), "target", "1", |_, x, y| {
        format!("robot {robot}: target ({x}, {y}) is off the map")
    })?;
    Ok(rows.remove(0))
}

/// The rows of anything numpy reads as a `(count, 2)` array of whole numbers, named `plural`,
/// as positions; `off(row, x, y)` is the message for a coordinate that is no position. Integer
/// arrays are read as they are, float arrays only where every value is a whole number (a
/// fractional, infinite or NaN coordinate is refused, never truncated), any other kind
/// (complex, bool, strings, objects) is refused.
fn rows_of(
    array: &Bound<'_, PyAny>,
    plural: &str,
    count: &str,
    off: impl Fn(usize, i64, i64) -> String,
) -> PyResult<Vec<Position>> {
    let py = array.py();
    let array = py.import("numpy")?.call_method1("asarray", (array,))?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 2 {
        let shape: Vec<String> = shape.iter().map(ToString::to_string).collect();
        let comma = if shape.len() == 1 { "," } else { "" };
        return Err(value_error(format!(
            "{plural} must be an ({count}, 2) array of (x, y) rows, not of shape ({}{comma})",
            shape.join(", ")
        )));
    }
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    let rows: Vec<(i64, i64)> = match kind.as_str() {
        "i" | "u" => {
            let ints: PyArrayLike2<'_, i64, AllowTypeChange> = array.extract()?;
            ints.as_array()
                .rows()
                .into_iter()
                .map(|r| (r[0], r[1]))
                .collect()
        }
        "f" => {
            let floats: PyArrayLike2<'_, f64, AllowTypeChange> = array.extract()?;
            let view = floats.as_array();
            let mut rows = Vec::with_capacity(view.nrows());
            for (row, xy) in view.rows().into_iter().enumerate() {
                let whole = |v: f64| v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15;
                if !(whole(xy[0]) && whole(xy[1])) {
                    return Err(value_error(format!(
                        "{plural}: row {row} is ({}, {}): coordinates must be whole numbers",
                        xy[0], xy[1]
                    )));
                }
                rows.push((xy[0] as i64, xy[1] as i64));
            }
            rows
        }
        _ => {
            return Err(value_error(format!(
                "{plural} must be whole numbers (an integer array), not of dtype {}",
                dtype.str()?
            )))
        }
    };
    rows.into_iter()
        .enumerate()
        .map(|(row, (x, y))| match (u32::try_from(x), u32::try_from(y)) {
            (Ok(x), Ok(y)) => Ok(Position::new(x, y)),
            _ => Err(value_error(off(row, x, y))),
        })
        .collect()
}
