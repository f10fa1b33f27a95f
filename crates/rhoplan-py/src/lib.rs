//! Python bindings of the `rhoplan` library: the extension module `rhoplan._rhoplan` of the
//! Python package `rhoplan` (built with maturin from `pyproject.toml`; the package's Python
//! side, its type stubs and the POGEMA policy are in `python/rhoplan/`).
//!
//! The bindings use only the library's user-facing items (config, scenario, simulation,
//! trace, validation, map readers). Settings go through the same serde/TOML path as the
//! command's config file, results come back shaped as the command's JSON files, and errors
//! raise `ValueError` with the message the command prints.

mod arrays;
mod config;
mod convert;
mod files;
mod simulation;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhoplan::trace::{Trace, FORMAT, VERSION};

/// A `ValueError` with `message`.
pub(crate) fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// Issue a `UserWarning` with `message` (what the command prints as `warning: …`); it is an
/// error only where the caller's warning filters make it one.
pub(crate) fn user_warning(py: Python<'_>, message: String) -> PyResult<()> {
    let message = std::ffi::CString::new(message).unwrap_or_default();
    let kind = py.get_type::<pyo3::exceptions::PyUserWarning>();
    PyErr::warn(py, &kind, &message, 1)
}

/// Check a trace on its own, as ``rhoplan validate`` does: map changes, unit moves, no
/// collision.
///
/// Parameters
/// ----------
/// trace : dict
///     A trace of format ``rhoplan-trace`` version 1, as ``Simulation.trace()`` gives it or
///     ``json.load`` reads a trace file.
///
/// Returns
/// -------
/// dict
///     ``valid`` (bool), ``robots`` and ``steps`` (int), ``violations`` (list of str, each as
///     ``rhoplan validate`` prints it: ``step 12, robot 3: moves from (4, 5) to (6, 5), more
///     than one cell``; at most 1,000), ``omitted`` (violations found past those) and
///     ``summary`` (the command's report text).
///
/// Raises
/// ------
/// ValueError
///     If ``trace`` is not a trace (a field missing or of the wrong type), or of another
///     format or version.
#[pyfunction]
fn validate<'py>(py: Python<'py>, trace: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let trace: Trace =
        convert::from_python(trace).map_err(|e| value_error(format!("not a valid trace: {e}")))?;
    if trace.format != FORMAT {
        return Err(value_error(format!(
            "not a rhoplan trace: format {:?}, expected {FORMAT:?}",
            trace.format
        )));
    }
    if trace.version != VERSION {
        return Err(value_error(format!(
            "trace version {} is not supported (this build reads version {VERSION})",
            trace.version
        )));
    }
    let report = py.detach(|| rhoplan::validation::validate(&trace));
    let out = PyDict::new(py);
    out.set_item("valid", report.is_valid())?;
    out.set_item("robots", report.robots)?;
    out.set_item("steps", report.steps)?;
    let violations: Vec<String> = report.violations.iter().map(ToString::to_string).collect();
    out.set_item("violations", violations)?;
    out.set_item("omitted", report.omitted)?;
    out.set_item("summary", report.to_string())?;
    Ok(out)
}

/// The extension module `rhoplan._rhoplan` (the package `rhoplan` re-exports it).
#[pymodule]
fn _rhoplan(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<config::Config>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_function(wrap_pyfunction!(files::read_map, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_scen, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add("TRACE_FORMAT", FORMAT)?;
    m.add("TRACE_VERSION", VERSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
