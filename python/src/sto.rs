//! `musco.read_sto` and `musco.write_sto`: OpenSim storage tables by `musco::io::sto`.

use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use musco::io::sto::{read, StoTable};

use crate::convert::floats;
use crate::py_error;

/// Header keys `StoTable::to_text` writes itself.
const WRITTEN_KEYS: [&str; 3] = ["DataType", "version", "OpenSimVersion"];

/// Reads an OpenSim storage file (`.sto`, `.mot`, any version) or a CSV table with a `time`
/// column, as musco reads motions and tables. Returns `(columns, header)`: a dict of NumPy
/// arrays (`time` first, then the labels in file order) and the `key=value` header lines as a
/// dict. Malformed files raise `ValueError` naming the file and line.
#[pyfunction]
pub fn read_sto<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let table = py.allow_threads(|| read(&path)).map_err(py_error)?;
    let columns = PyDict::new(py);
    columns.set_item("time", PyArray1::from_vec(py, table.times.clone()))?;
    for (index, label) in table.labels.iter().enumerate() {
        columns.set_item(label, PyArray1::from_vec(py, table.column(index)))?;
    }
    let header = PyDict::new(py);
    for entry in &table.header {
        header.set_item(&entry.key, &entry.value)?;
    }
    Ok((columns, header))
}

/// Writes an OpenSim storage file as Moco writes its trajectories: the table's `name` line,
/// the `header` lines, `DataType=double`, `version=3`, `endheader`, then TAB-separated labels
/// and rows with 16 significant digits. `columns` maps labels to equally long sequences, with
/// the times under `time`.
#[pyfunction]
#[pyo3(signature = (path, columns, *, name=None, header=None))]
pub fn write_sto(
    py: Python<'_>,
    path: PathBuf,
    columns: &Bound<'_, PyDict>,
    name: Option<String>,
    header: Option<&Bound<'_, PyDict>>,
) -> PyResult<()> {
    let mut times = None;
    let mut labels = Vec::new();
    let mut values: Vec<Vec<f64>> = Vec::new();
    for (key, column) in columns.iter() {
        let label: String = key.str()?.extract()?;
        let column = floats(py, &column, &label)?;
        if label == "time" {
            times = Some(column);
        } else {
            labels.push(label);
            values.push(column);
        }
    }
    let times = times.ok_or_else(|| PyValueError::new_err("the table has no `time` column"))?;
    if let Some((label, column)) = labels
        .iter()
        .zip(&values)
        .find(|(_, c)| c.len() != times.len())
    {
        return Err(PyValueError::new_err(format!(
            "column `{label}` has {} values and `time` {}: give one per time",
            column.len(),
            times.len()
        )));
    }
    let header = match header {
        Some(header) => header
            .iter()
            .map(|(k, v)| Ok((k.str()?.extract::<String>()?, v.str()?.extract::<String>()?)))
            .filter(|entry: &PyResult<(String, String)>| {
                entry
                    .as_ref()
                    .map_or(true, |(k, _)| !WRITTEN_KEYS.contains(&k.as_str()))
            })
            .collect::<PyResult<Vec<_>>>()?,
        None => Vec::new(),
    };
    let rows = (0..times.len())
        .map(|j| values.iter().map(|c| c[j]).collect())
        .collect();
    let table = StoTable {
        header,
        labels,
        times,
        rows,
    };
    let name = name.unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let text = table.to_text(&name);
    py.allow_threads(|| std::fs::write(&path, text))
        .map_err(|source| py_error(musco::Error::Io { path, source }))
}
