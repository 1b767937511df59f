//! Python values in: sequences of numbers as `Vec<f64>`, and dicts, lists and scalars as TOML
//! values (a problem given as a dict, `set={...}` overrides).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::GILOnceCell;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString, PyTuple};

/// `numpy.ascontiguousarray`, looked up once.
static AS_CONTIGUOUS: GILOnceCell<Py<PyAny>> = GILOnceCell::new();

/// A one-dimensional sequence of numbers (NumPy array, pandas Series, list) as `f64`s: a
/// contiguous float64 array is read directly, anything else through
/// `numpy.ascontiguousarray(x, dtype=float)`. `what` names the argument in the error.
pub fn floats(py: Python<'_>, value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.downcast::<PyArray1<f64>>() {
        if let Ok(slice) = array.readonly().as_slice() {
            return Ok(slice.to_vec());
        }
    }
    let convert = AS_CONTIGUOUS.get_or_try_init(py, || {
        Ok::<_, PyErr>(py.import("numpy")?.getattr("ascontiguousarray")?.unbind())
    })?;
    let not_numbers = |detail: String| {
        PyValueError::new_err(format!(
            "`{what}` must be a one-dimensional sequence of numbers{detail}"
        ))
    };
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = convert
        .bind(py)
        .call((value,), Some(&kwargs))
        .map_err(|e| not_numbers(format!(": {e}")))?;
    let array = array
        .downcast::<PyArray1<f64>>()
        .map_err(|_| not_numbers(String::new()))?;
    let values = array.readonly().as_slice()?.to_vec();
    Ok(values)
}

/// A Python value as a TOML value: bool, int (also NumPy integers), float, str, list or
/// tuple (also NumPy arrays, by `tolist()`), dict with str keys. `key` names it in errors.
pub fn toml_value(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = value.downcast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(s) = value.downcast::<PyString>() {
        return Ok(toml::Value::String(s.extract::<String>()?));
    }
    if let Ok(dict) = value.downcast::<PyDict>() {
        return toml_table(dict, key).map(toml::Value::Table);
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, item)| toml_value(&item?, &format!("{key}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    if let Ok(f) = value.downcast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if value.hasattr("tolist")? {
        return toml_value(&value.call_method0("tolist")?, key);
    }
    Err(PyValueError::new_err(format!(
        "invalid value for `{key}`: a {} cannot be written in a problem file (use bool, int, \
         float, str, list or dict)",
        value.get_type().name()?
    )))
}

/// A dict with str keys as a TOML table.
pub fn toml_table(dict: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in dict.iter() {
        let name: String = k.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "invalid key in `{}`: problem-file keys are strings, got {}",
                if prefix.is_empty() {
                    "the problem"
                } else {
                    prefix
                },
                k.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        if v.is_none() {
            continue;
        }
        table.insert(name, toml_value(&v, &key)?);
    }
    Ok(table)
}
