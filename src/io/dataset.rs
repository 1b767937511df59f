//! Measured data sets as CSV: a header row, `#` comment lines anywhere (kept as provenance),
//! columns chosen by name. Every fault names the file, the 1-based line and the column.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Which columns to read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ColumnSelection {
    /// The velocity column (default: the column named `velocity…`, else the one with a
    /// `velocity` word in its name).
    pub velocity: Option<String>,
    /// The force column (default chosen like the velocity one, with `force`).
    pub force: Option<String>,
    /// An optional weights column.
    pub weights: Option<String>,
    /// An optional column whose values split the rows into series.
    pub series: Option<String>,
    /// Keep only rows where each `(column, value)` matches.
    pub filters: Vec<(String, String)>,
}

/// A chosen column: its header and the unit read from the header's suffix.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The header as written.
    pub name: String,
    /// Unit from the suffix (`velocity_mm_per_s` → `mm/s`), if recognised.
    pub unit: Option<String>,
}

/// The rows of one series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SeriesData {
    /// The series' value in the series column (`None` without a series column).
    pub label: Option<String>,
    /// Velocities as written in the file.
    pub velocity: Vec<f64>,
    /// Forces as written in the file.
    pub force: Vec<f64>,
    /// Weights, when a weights column was chosen.
    pub weights: Option<Vec<f64>>,
    /// The 1-based file line of every row.
    pub lines: Vec<usize>,
}

/// A force-velocity data file, read.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceVelocityTable {
    /// The file.
    pub path: PathBuf,
    /// The `#` comment lines, without the `#`.
    pub provenance: Vec<String>,
    /// The velocity column.
    pub velocity: Column,
    /// The force column.
    pub force: Column,
    /// The weights column.
    pub weights: Option<Column>,
    /// The series column's header.
    pub series_column: Option<String>,
    /// The series, in order of first appearance.
    pub series: Vec<SeriesData>,
}

fn data_error(path: &Path, line: Option<usize>, message: impl Into<String>) -> Error {
    Error::DataFile {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// Reads `path` and selects the columns.
pub fn read_force_velocity(path: &Path, selection: &ColumnSelection) -> Result<ForceVelocityTable> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_force_velocity(path, &bytes, selection)
}

/// The unit carried by a header such as `velocity_mm_per_s` (`mm/s`), `force_kg_wt` (`kg-wt`),
/// `torque_N_m` (`N·m`), `velocity_L0_per_s` (`L0/s`), `force_P_over_P0` (`P/P0`) or
/// `force_norm` (`F0`, i.e. normalised).
pub fn unit_from_header(name: &str) -> Option<String> {
    const UNITS: [&str; 19] = [
        "mm", "cm", "m", "um", "L0", "l0", "Lopt", "deg", "rad", "N", "mN", "kN", "kg", "g", "lb",
        "norm", "F", "P", "s",
    ];
    let tokens: Vec<&str> = name.split('_').collect();
    // The unit starts at the first recognised token after the quantity's own name.
    let start = (1..tokens.len()).find(|&i| {
        UNITS.contains(&tokens[i])
            && (tokens[i] != "F" && tokens[i] != "P"
                || tokens.get(i + 1).is_some_and(|t| *t == "over"))
    })?;
    let rest = &tokens[start..];
    if rest == ["norm"] {
        return Some("F0".to_string());
    }
    let mut unit = String::new();
    let mut i = 0;
    while i < rest.len() {
        match rest[i] {
            "per" | "over" => unit.push('/'),
            "wt" if i > 0 => unit.push_str("-wt"),
            token => {
                if !unit.is_empty() && !unit.ends_with('/') {
                    // `deg_s` after a velocity quantity reads deg/s; otherwise a product.
                    unit.push(if token == "s" { '/' } else { '·' });
                }
                unit.push_str(token);
            }
        }
        i += 1;
    }
    Some(unit)
}

/// Chooses a column by explicit name or by the default rule for `quantity`.
fn choose_column(
    path: &Path,
    headers: &[String],
    explicit: Option<&str>,
    quantity: &str,
    flag: &str,
) -> Result<usize> {
    let listing = || headers.join(", ");
    if let Some(name) = explicit {
        return headers.iter().position(|h| h == name).ok_or_else(|| {
            data_error(
                path,
                Some(1),
                format!("no column `{name}` (columns: {})", listing()),
            )
        });
    }
    let starting: Vec<usize> = (0..headers.len())
        .filter(|&i| headers[i].to_ascii_lowercase().starts_with(quantity))
        .collect();
    let candidates = if starting.is_empty() {
        (0..headers.len())
            .filter(|&i| {
                headers[i]
                    .to_ascii_lowercase()
                    .split('_')
                    .any(|word| word == quantity)
            })
            .collect()
    } else {
        starting
    };
    match candidates.as_slice() {
        [only] => Ok(*only),
        [] => Err(data_error(
            path,
            Some(1),
            format!("no {quantity} column found; name one with {flag} (columns: {})", listing()),
        )),
        several => Err(data_error(
            path,
            Some(1),
            format!(
                "several {quantity} columns ({}); choose one with {flag}",
                several.iter().map(|&i| headers[i].as_str()).collect::<Vec<_>>().join(", ")
            ),
        )),
    }
}

fn parse_number(path: &Path, line: usize, column: &str, field: &[u8]) -> Result<f64> {
    let text = std::str::from_utf8(field)
        .map_err(|_| data_error(path, Some(line), format!("column `{column}`: not UTF-8")))?
        .trim();
    if text.is_empty() {
        return Err(data_error(path, Some(line), format!("column `{column}`: empty value")));
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(data_error(
            path,
            Some(line),
            format!("column `{column}`: `{text}` is not a finite number"),
        )),
        Err(_) => Err(data_error(
            path,
            Some(line),
            format!("column `{column}`: `{text}` is not a number"),
        )),
    }
}

/// Parses CSV `bytes` (named `path` in errors) and selects the columns.
pub fn parse_force_velocity(
    path: &Path,
    bytes: &[u8],
    selection: &ColumnSelection,
) -> Result<ForceVelocityTable> {
    let provenance = bytes
        .split(|&b| b == b'\n')
        .filter_map(|line| {
            let text = String::from_utf8_lossy(line);
            let trimmed = text.trim_start();
            trimmed
                .strip_prefix('#')
                .map(|rest| rest.trim_end_matches('\r').trim().to_string())
        })
        .collect();
    // csv's own line counter skips comment lines; count from byte offsets instead.
    let line_starts: Vec<usize> = std::iter::once(0)
        .chain(bytes.iter().enumerate().filter(|(_, &b)| b == b'\n').map(|(i, _)| i + 1))
        .collect();
    let line_text = |line: usize| {
        let start = line_starts[line - 1];
        let end = line_starts.get(line).copied().unwrap_or(bytes.len());
        &bytes[start..end]
    };
    // A record's position can point at comment lines skipped before it.
    let line_of = |position: Option<&csv::Position>| {
        position.map(|p| {
            let mut line = line_starts.partition_point(|&start| start <= p.byte() as usize);
            while line < line_starts.len()
                && line_text(line).trim_ascii_start().first().is_none_or(|&b| b == b'#')
            {
                line += 1;
            }
            line
        })
    };
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers: Vec<String> = reader
        .headers()
        .map_err(|e| data_error(path, line_of(e.position()), e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    if headers.iter().all(String::is_empty) {
        return Err(data_error(path, None, "no header row (the file is empty)"));
    }
    let velocity = choose_column(path, &headers, selection.velocity.as_deref(), "velocity", "--velocity-column")?;
    let force = choose_column(path, &headers, selection.force.as_deref(), "force", "--force-column")?;
    let weights = selection
        .weights
        .as_deref()
        .map(|name| choose_column(path, &headers, Some(name), "weights", "--weights-column"))
        .transpose()?;
    let series_column = selection
        .series
        .as_deref()
        .map(|name| choose_column(path, &headers, Some(name), "series", "--series-column"))
        .transpose()?;
    let filters = selection
        .filters
        .iter()
        .map(|(name, value)| {
            choose_column(path, &headers, Some(name), name, "--where")
                .map(|i| (i, value.as_bytes()))
        })
        .collect::<Result<Vec<_>>>()?;

    let mut series: Vec<SeriesData> = Vec::new();
    let mut index_of: HashMap<Vec<u8>, usize> = HashMap::new();
    let mut last: Option<usize> = None;
    let mut record = csv::ByteRecord::new();
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                return Err(data_error(path, line_of(e.position()), e.to_string()));
            }
        }
        let line = line_of(record.position()).unwrap_or(0);
        if filters.iter().any(|&(i, value)| &record[i] != value) {
            continue;
        }
        let v = parse_number(path, line, &headers[velocity], &record[velocity])?;
        let f = parse_number(path, line, &headers[force], &record[force])?;
        let w = weights
            .map(|i| parse_number(path, line, &headers[i], &record[i]))
            .transpose()?;
        let target = match series_column {
            None => 0,
            Some(i) => {
                let key = &record[i];
                match last {
                    Some(k) if series[k].label.as_deref().map(str::as_bytes) == Some(key) => k,
                    _ => match index_of.get(key) {
                        Some(&k) => k,
                        None => {
                            index_of.insert(key.to_vec(), series.len());
                            series.push(SeriesData {
                                label: Some(String::from_utf8_lossy(key).into_owned()),
                                weights: weights.map(|_| Vec::new()),
                                ..SeriesData::default()
                            });
                            series.len() - 1
                        }
                    },
                }
            }
        };
        if series.is_empty() {
            series.push(SeriesData {
                weights: weights.map(|_| Vec::new()),
                ..SeriesData::default()
            });
        }
        last = Some(target);
        let s = &mut series[target];
        s.velocity.push(v);
        s.force.push(f);
        if let (Some(ws), Some(w)) = (s.weights.as_mut(), w) {
            ws.push(w);
        }
        s.lines.push(line);
    }
    if series.is_empty() {
        return Err(data_error(path, None, "no data rows"));
    }
    let column = |i: usize| Column {
        name: headers[i].clone(),
        unit: unit_from_header(&headers[i]),
    };
    Ok(ForceVelocityTable {
        path: path.to_path_buf(),
        provenance,
        velocity: column(velocity),
        force: column(force),
        weights: weights.map(column),
        series_column: series_column.map(|i| headers[i].clone()),
        series,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_header_suffixes() {
        for (header, unit) in [
            ("velocity_mm_per_s", Some("mm/s")),
            ("force_kg_wt", Some("kg-wt")),
            ("torque_N_m", Some("N·m")),
            ("fascicle_velocity_L0_per_s", Some("L0/s")),
            ("force_P_over_P0", Some("P/P0")),
            ("force_F_over_F0", Some("F/F0")),
            ("force_norm", Some("F0")),
            ("load_kg", Some("kg")),
            ("velocity_mid_cm_per_s", Some("cm/s")),
            ("isomed_angular_velocity_deg_s", Some("deg/s")),
            ("velocity", None),
            ("norm_muscle_force", None),
        ] {
            assert_eq!(unit_from_header(header).as_deref(), unit, "{header}");
        }
    }

    #[test]
    fn line_numbers_count_comment_lines() {
        let text = b"# provenance one\nvelocity,force\n0,1\n# note\n1,x\n";
        let err = parse_force_velocity(Path::new("t.csv"), text, &ColumnSelection::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("t.csv, line 5") && err.contains("`x` is not a number"), "{err}");
    }
}
