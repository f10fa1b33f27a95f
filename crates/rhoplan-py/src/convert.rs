//! Library values to Python and back, shaped as their JSON: the dicts and lists are those of
//! the command's JSON files (`metrics.json`, the trace), keys in the same order, so code that
//! reads those files reads these as they are.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use serde::de::DeserializeOwned;
use serde::Serialize;

use pyo3::types::{PyDict, PyList, PyTuple};

use crate::value_error;

/// How deeply lists, tuples and dicts may nest in a value handed to the library (a trace
/// nests 4 deep, a config's table 2).
pub(crate) const MAX_DEPTH: usize = 32;

/// An error where `obj` nests lists, tuples or dicts more than [`MAX_DEPTH`] deep (the
/// conversion would recurse that deep; a value nested thousands deep would overflow the
/// stack and end the interpreter). Walks the containers without recursion.
pub(crate) fn check_depth(obj: &Bound<'_, PyAny>, what: &str) -> Result<(), String> {
    let mut stack = vec![(obj.clone(), 0usize)];
    while let Some((item, depth)) = stack.pop() {
        let (list, tuple, dict) = (
            item.cast::<PyList>().ok(),
            item.cast::<PyTuple>().ok(),
            item.cast::<PyDict>().ok(),
        );
        if list.is_none() && tuple.is_none() && dict.is_none() {
            continue;
        }
        if depth >= MAX_DEPTH {
            return Err(format!(
                "{what}: lists, tuples or dicts nested more than {MAX_DEPTH} deep"
            ));
        }
        let inner = depth + 1;
        if let Some(list) = list {
            stack.extend(list.iter().map(|c| (c, inner)));
        } else if let Some(tuple) = tuple {
            stack.extend(tuple.iter().map(|c| (c, inner)));
        } else if let Some(dict) = dict {
            stack.extend(dict.values().iter().map(|c| (c, inner)));
        }
    }
    Ok(())
}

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
    check_depth(obj, "the value")?;
    let plain = |e: &dyn std::fmt::Display| rhoplan_config_text::plain_types(&e.to_string());
    let json: serde_json::Value = pythonize::depythonize(obj).map_err(|e| plain(&e))?;
    serde_json::from_value(json).map_err(|e| plain(&e))
}
