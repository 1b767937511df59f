//! `musco._musco`, the compiled half of the Python package `musco` (see `python/musco/` and
//! `docs/python.md`): Hill fits, optimal control, simulations, Huxley studies and OpenSim
//! tables from Python, each a call into the musco library with the GIL released while Rust
//! works. Bad input raises `ValueError` carrying the command line's message; a computation
//! that ran without an answer raises `musco.ComputationError`; a solve that ran but did not
//! succeed returns its solution with the status saying so.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString};

mod convert;
mod fit;
mod problems;
mod sto;

create_exception!(
    _musco,
    ComputationError,
    PyRuntimeError,
    "A computation that ran but did not succeed (the command line's exit status 2): a \
     nonlinear equation without a solution, a non-finite value."
);

/// The Python exception for a musco error: `ValueError` for bad input, [`ComputationError`]
/// otherwise, with the message (and causes) the command line prints after `error: `.
pub(crate) fn py_error(error: musco::Error) -> PyErr {
    let message = musco::error::describe(&error);
    if error.is_bad_input() {
        PyValueError::new_err(message)
    } else {
        ComputationError::new_err(message)
    }
}

/// A JSON value as the Python object `json.loads` would give for its text: the same numbers
/// bit for bit (serde_json keeps f64 exactly), `None` for null.
pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    value: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_u64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let items = items
                .iter()
                .map(|item| json_to_py(py, item))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (key, item) in map {
                dict.set_item(key, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// `musco._musco`: the compiled functions and classes that `musco/__init__.py` re-exports.
#[pymodule]
fn _musco(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ComputationError", py.get_type::<ComputationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit_file, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit_codes, m)?)?;
    m.add_class::<fit::FitResult>()?;
    m.add_function(wrap_pyfunction!(problems::solve, m)?)?;
    m.add_function(wrap_pyfunction!(problems::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(problems::huxley, m)?)?;
    m.add_class::<problems::Solution>()?;
    m.add_class::<problems::Simulation>()?;
    m.add_class::<problems::HuxleyResult>()?;
    m.add_function(wrap_pyfunction!(sto::read_sto, m)?)?;
    m.add_function(wrap_pyfunction!(sto::write_sto, m)?)?;
    Ok(())
}
