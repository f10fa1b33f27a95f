//! Reading map, scenario and config files, with the errors the `rhoplan` command prints for
//! them (the library reads text, never files).

use std::path::{Path, PathBuf};

use numpy::PyArray2;
use pyo3::prelude::*;
use rhoplan::map::formats::{check_scen, parse_scen, scen_map_mismatch, FormatError, MapFormat};
use rhoplan::map::{Grid, Position, DEFAULT_MAX_CELLS};

use crate::arrays::{grid_array, grid_from_array, xy_array, GridArray, XyPair};
use crate::value_error;

/// A whole text file; `cannot read PATH: …` or `PATH: not UTF-8 text …` as the command says.
pub(crate) fn read_text(path: &Path) -> PyResult<String> {
    let bytes = std::fs::read(path)
        .map_err(|e| value_error(format!("cannot read {}: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        value_error(format!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

/// `PATH:LINE:COLUMN: message`, or `PATH: message` for an error of the whole file.
fn at(path: &Path, e: &FormatError) -> String {
    let sep = if e.location().is_some() { ":" } else { ": " };
    format!("{}{sep}{e}", path.display())
}

/// A map file as the command reads it: MovingAI `.map` by its extension, a plain text grid
/// (`.` free, `#` or `@` obstacle) otherwise; at most `limit` cells.
pub(crate) fn load_map(path: &Path, limit: u64) -> PyResult<Grid> {
    let text = read_text(path)?;
    let format = MapFormat::of_file_name(&path.to_string_lossy());
    format.parse(&text, limit).map_err(|e| {
        let hint = if e.is_too_large() { " (max_cells)" } else { "" };
        value_error(format!("{}{hint}", at(path, &e)))
    })
}

/// A `.scen` file's start/goal pairs, checked against `grid` (and, with `map_path`, its
/// entries' map names against that file's name: a `UserWarning` where one names another map).
pub(crate) fn load_scen(
    py: Python<'_>,
    path: &Path,
    grid: Option<&Grid>,
    map_path: Option<&Path>,
) -> PyResult<Vec<(Position, Position)>> {
    let text = read_text(path)?;
    let entries = parse_scen(&text).map_err(|e| value_error(at(path, &e)))?;
    if let Some(grid) = grid {
        let name = map_path
            .and_then(|p| p.file_name())
            .and_then(|n| n.to_str());
        check_scen(&entries, grid).map_err(|e| value_error(at(path, &e)))?;
        if let Some(e) = name.and_then(|n| scen_map_mismatch(&entries, n)) {
            let message = format!("{} (the map column is ignored)", at(path, &e));
            crate::user_warning(py, message)?;
        }
    }
    Ok(entries.iter().map(|e| (e.start, e.goal)).collect())
}

/// Read a map file into an obstacle array.
///
/// Parameters
/// ----------
/// path : str or os.PathLike
///     A MovingAI ``.map`` file (by its extension), or a plain text grid for any other
///     extension (``.`` free, ``#`` or ``@`` obstacle, one row per line).
/// max_cells : int, optional
///     The largest map accepted, in cells (the config key ``max_cells``).
///
/// Returns
/// -------
/// numpy.ndarray
///     ``bool`` array of shape ``(height, width)``, row-major (``grid[y, x]``), ``True`` for
///     an obstacle.
///
/// Raises
/// ------
/// ValueError
///     The message the ``rhoplan`` command prints (``room.map:5:12: ...``).
#[pyfunction]
#[pyo3(signature = (path, max_cells = DEFAULT_MAX_CELLS))]
pub(crate) fn read_map<'py>(
    py: Python<'py>,
    path: PathBuf,
    max_cells: u64,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let grid = load_map(&path, max_cells)?;
    Ok(grid_array(py, &grid))
}

/// Read a MovingAI ``.scen`` file: the robots' starts and goals.
///
/// Parameters
/// ----------
/// path : str or os.PathLike
///     The scenario file.
/// grid : array_like of bool, optional
///     The map (as from ``read_map``): then every entry is checked against it (its size, its
///     start and goal on free cells, no start or goal used twice), as the command does.
///
/// Returns
/// -------
/// starts, targets : numpy.ndarray
///     ``int64`` arrays of shape ``(n, 2)``, one ``(x, y)`` row per entry, in file order.
///
/// Raises
/// ------
/// ValueError
///     The message the ``rhoplan`` command prints (``room.scen:7:0: ...``).
#[pyfunction]
#[pyo3(signature = (path, grid = None))]
pub(crate) fn read_scen<'py>(
    py: Python<'py>,
    path: PathBuf,
    grid: Option<GridArray<'py>>,
) -> PyResult<XyPair<'py>> {
    let grid = grid
        .map(|g| grid_from_array(&g, DEFAULT_MAX_CELLS))
        .transpose()?;
    let pairs = load_scen(py, &path, grid.as_ref(), None)?;
    let starts: Vec<Position> = pairs.iter().map(|p| p.0).collect();
    let goals: Vec<Position> = pairs.iter().map(|p| p.1).collect();
    Ok((xy_array(py, &starts), xy_array(py, &goals)))
}
