//! Library values to Python and back, shaped as their JSON: the dicts and lists are those of
//! the command's JSON files (`metrics.json`, the trace), keys in the same order, so code that
//! reads those files reads these as they are.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::value_error;

/// `value` as the Python objects of its JSON text (dict, list, int, float, str, bool, None),
/// read by Python's `json.loads`: the command's JSON files, as `json.load` reads them.
pub(crate) fn to_python<'py, T: Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| value_error(format!("cannot convert to Python: {e}")))?;
    json_loads(py, text)
}

/// Python's `json.loads` of `text`.
pub(crate) fn json_loads(py: Python<'_>, text: String) -> PyResult<Bound<'_, PyAny>> {
    static LOADS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let loads = LOADS.get_or_try_init(py, || {
        Ok::<_, PyErr>(py.import("json")?.getattr("loads")?.unbind())
    })?;
    loads.bind(py).call1((text,))
}

/// A library value from the Python objects of its JSON; the error is serde's message.
pub(crate) fn from_python<T: DeserializeOwned>(obj: &Bound<'_, PyAny>) -> Result<T, String> {
    let json: serde_json::Value = pythonize::depythonize(obj).map_err(|e| e.to_string())?;
    serde_json::from_value(json).map_err(|e| e.to_string())
}
