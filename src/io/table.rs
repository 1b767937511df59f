//! Numeric columns from CSV tables (time series given as input).

use std::path::Path;

use crate::error::{Error, Result};

/// Reads the named numeric columns of a CSV file (header row; `#` lines are comments).
pub fn read_columns(path: &Path, names: &[&String]) -> Result<Vec<Vec<f64>>> {
    let data_error = |line: Option<usize>, message: String| Error::DataFile {
        path: path.to_path_buf(),
        line,
        message,
    };
    let file = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = reader
        .headers()
        .map_err(|e| data_error(Some(1), e.to_string()))?
        .clone();
    let indices = names
        .iter()
        .map(|name| {
            headers
                .iter()
                .position(|h| h == name.as_str())
                .ok_or_else(|| {
                    data_error(
                        headers.position().map(|p| p.line() as usize),
                        format!(
                            "no column `{name}`; the columns are: {}",
                            headers.iter().collect::<Vec<_>>().join(", ")
                        ),
                    )
                })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut columns = vec![Vec::new(); names.len()];
    for record in reader.records() {
        let record = record.map_err(|e| data_error(None, e.to_string()))?;
        let line = record.position().map(|p| p.line() as usize);
        for (column, &index) in columns.iter_mut().zip(&indices) {
            let text = record.get(index).unwrap_or("");
            let value: f64 = text.parse().map_err(|_| {
                data_error(
                    line,
                    format!("`{text}` in column `{}` is not a number", &headers[index]),
                )
            })?;
            if !value.is_finite() {
                return Err(data_error(line, format!("non-finite value `{text}`")));
            }
            column.push(value);
        }
    }
    Ok(columns)
}
