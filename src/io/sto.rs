//! OpenSim storage (`.sto`) files as Moco writes and reads them (`STOFileAdapter`,
//! `MocoTrajectory::write`): `key=value` header lines, `DataType=double`, `version=3`,
//! `endheader`, then TAB-separated labels starting with `time` and rows of numbers printed
//! with 16 significant digits.
//!
//! Reading ([`read`]) takes what OpenSim's tools write: `.sto` and `.mot` files of any version
//! (free-text lines such as the table's name and `key=value` lines up to `endheader`, labels
//! separated by TABs — or by blanks in old files —, numbers separated by any blanks), and
//! CSV tables with a `time` column (OpenSim's `CSVFileAdapter` layout), into a
//! [`TimeSeries`] that keeps the line of every row for messages.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A table read from a file: header entries, labels, times and rows, and where each came from.
/// Every value is finite and the times strictly increase (checked on reading).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    /// The file.
    pub path: PathBuf,
    /// `key=value` header lines (storage files only), in order, with their 1-based lines.
    pub header: Vec<HeaderEntry>,
    /// Column labels after `time`.
    pub labels: Vec<String>,
    /// The 1-based line of the labels.
    pub labels_line: usize,
    /// Times \[s\].
    pub times: Vec<f64>,
    /// One row per time, one value per label.
    pub rows: Vec<Vec<f64>>,
    /// The 1-based line of each row.
    pub lines: Vec<usize>,
}

/// One `key=value` line of a storage file's header.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderEntry {
    /// The key (before `=`), trimmed.
    pub key: String,
    /// The value (after `=`), trimmed.
    pub value: String,
    /// Its 1-based line.
    pub line: usize,
}

impl TimeSeries {
    /// An [`Error::DataFile`] about this file.
    pub fn error(&self, line: Option<usize>, message: impl Into<String>) -> Error {
        Error::DataFile {
            path: self.path.clone(),
            line,
            message: message.into(),
        }
    }

    /// The header entry `key`, if there is one.
    pub fn header_entry(&self, key: &str) -> Option<&HeaderEntry> {
        self.header.iter().find(|entry| entry.key == key)
    }

    /// Whether the values are in degrees, from the header's `inDegrees=yes|no`: required, as
    /// OpenSim requires it (`TableUtilities::isInDegrees`) before converting coordinates.
    pub fn in_degrees(&self) -> Result<bool> {
        match self.header_entry("inDegrees") {
            Some(entry) if entry.value == "yes" => Ok(true),
            Some(entry) if entry.value == "no" => Ok(false),
            Some(entry) => Err(self.error(
                Some(entry.line),
                format!(
                    "header key `inDegrees` is `{}`; it must be `yes` or `no`",
                    entry.value
                ),
            )),
            None => Err(self.error(
                None,
                "the header has no `inDegrees` key; add the line `inDegrees=yes` (angles in \
                 degrees) or `inDegrees=no` (radians) before `endheader`",
            )),
        }
    }

    /// The column at `index` of [`TimeSeries::labels`].
    pub fn column(&self, index: usize) -> Vec<f64> {
        self.rows.iter().map(|row| row[index]).collect()
    }

    /// Checks every value is finite and the times strictly increase.
    fn checked(self) -> Result<Self> {
        for (r, row) in self.rows.iter().enumerate() {
            let line = Some(self.lines[r]);
            let time = self.times[r];
            if !time.is_finite() {
                return Err(self.error(
                    line,
                    format!("column `time`: {time} is not a finite number"),
                ));
            }
            if r > 0 && time <= self.times[r - 1] {
                return Err(self.error(
                    line,
                    format!(
                        "column `time`: {time} s does not increase (previous row: {} s); \
                         sort the rows and remove repeated times",
                        self.times[r - 1]
                    ),
                ));
            }
            if let Some(c) = row.iter().position(|v| !v.is_finite()) {
                return Err(self.error(
                    line,
                    format!(
                        "column `{}`: {} is not a finite number; fill or cut the gap",
                        self.labels[c], row[c]
                    ),
                ));
            }
        }
        Ok(self)
    }
}

/// Reads a storage file (`.sto`, `.mot`) or, by its extension, a CSV file.
pub fn read(path: &Path) -> Result<TimeSeries> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        parse_csv(path, &text)
    } else {
        parse_storage(path, &text)
    }
}

/// An empty table of `path`, to fill.
fn empty(path: &Path) -> TimeSeries {
    TimeSeries {
        path: path.to_path_buf(),
        header: Vec::new(),
        labels: Vec::new(),
        labels_line: 0,
        times: Vec::new(),
        rows: Vec::new(),
        lines: Vec::new(),
    }
}

/// Sets the labels from the label fields (`time` first, any case), with the line.
fn set_labels(table: &mut TimeSeries, fields: Vec<String>, line: usize) -> Result<()> {
    match fields.first() {
        Some(first) if first.eq_ignore_ascii_case("time") => {}
        _ => {
            return Err(table.error(
                Some(line),
                format!(
                    "the first column must be `time`, the labels are: {}",
                    fields.join(", ")
                ),
            ))
        }
    }
    table.labels = fields[1..].to_vec();
    table.labels_line = line;
    if let Some(repeated) = table
        .labels
        .iter()
        .enumerate()
        .find(|(i, l)| table.labels[..*i].contains(l))
        .map(|(_, l)| l.clone())
    {
        return Err(table.error(Some(line), format!("column `{repeated}` appears twice")));
    }
    Ok(())
}

/// Appends a row of number fields (time first), with the line.
fn push_row<'a>(
    table: &mut TimeSeries,
    fields: impl Iterator<Item = &'a str>,
    line: usize,
) -> Result<()> {
    let mut values = Vec::with_capacity(table.labels.len() + 1);
    for (c, field) in fields.enumerate() {
        let label = if c == 0 {
            "time"
        } else {
            table.labels.get(c - 1).map_or("?", String::as_str)
        };
        let value: f64 = field.trim().parse().map_err(|_| {
            table.error(
                Some(line),
                format!("column `{label}`: `{field}` is not a number"),
            )
        })?;
        values.push(value);
    }
    if values.len() != table.labels.len() + 1 {
        return Err(table.error(
            Some(line),
            format!(
                "{} values, but the labels (line {}) name {} columns",
                values.len(),
                table.labels_line,
                table.labels.len() + 1
            ),
        ));
    }
    table.times.push(values[0]);
    table.rows.push(values[1..].to_vec());
    table.lines.push(line);
    Ok(())
}

/// A storage file's text.
fn parse_storage(path: &Path, text: &str) -> Result<TimeSeries> {
    let mut table = empty(path);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    loop {
        let Some((number, line)) = lines.next() else {
            return Err(table.error(
                None,
                "no `endheader` line: an OpenSim storage file (.sto, .mot) has a header that \
                 ends with `endheader`, then the labels; give a CSV file a `.csv` name",
            ));
        };
        let line = line.trim();
        if line == "endheader" {
            break;
        }
        if let Some((key, value)) = line.split_once('=') {
            table.header.push(HeaderEntry {
                key: key.trim().to_string(),
                value: value.trim().to_string(),
                line: number,
            });
        }
    }
    let (number, labels) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| table.error(None, "no labels after `endheader`"))?;
    let fields: Vec<String> = if labels.contains('\t') {
        labels.split('\t').map(|l| l.trim().to_string()).collect()
    } else {
        labels.split_whitespace().map(str::to_string).collect()
    };
    set_labels(&mut table, fields, number)?;
    for (number, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        push_row(&mut table, line.split_whitespace(), number)?;
    }
    table.checked()
}

/// A CSV file's text: a header row of labels, `time` first; `#` lines are comments.
fn parse_csv(path: &Path, text: &str) -> Result<TimeSeries> {
    let mut table = empty(path);
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| table.error(None, e.to_string()))?
        .clone();
    let line_of = |position: Option<&csv::Position>| position.map_or(0, |p| p.line() as usize);
    let fields = headers.iter().map(str::to_string).collect();
    set_labels(&mut table, fields, line_of(headers.position()))?;
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            table.error(line, e.to_string())
        })?;
        push_row(&mut table, record.iter(), line_of(record.position()))?;
    }
    table.checked()
}

/// A table to write as `.sto`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoTable {
    /// Header lines `key=value`, in order (before `DataType`, `version`, `endheader`).
    pub header: Vec<(String, String)>,
    /// Column labels after `time`.
    pub labels: Vec<String>,
    /// Times \[s\].
    pub times: Vec<f64>,
    /// One row per time, one value per label.
    pub rows: Vec<Vec<f64>>,
}

impl StoTable {
    /// The file's text.
    pub fn to_text(&self, name: &str) -> String {
        let mut text = String::new();
        let _ = writeln!(text, "{name}");
        for (key, value) in &self.header {
            let _ = writeln!(text, "{key}={value}");
        }
        text.push_str("DataType=double\nversion=3\nOpenSimVersion=4.5\nendheader\ntime");
        for label in &self.labels {
            text.push('\t');
            text.push_str(label);
        }
        text.push('\n');
        for (time, row) in self.times.iter().zip(&self.rows) {
            text.push_str(&format_number(*time));
            for value in row {
                text.push('\t');
                text.push_str(&format_number(*value));
            }
            text.push('\n');
        }
        text
    }
}

/// 16 significant digits in exponent form, with OpenSim's spelling of non-finite values.
fn format_number(value: f64) -> String {
    if value.is_nan() {
        "NaN".into()
    } else if value.is_infinite() {
        if value > 0.0 {
            "Inf".into()
        } else {
            "-Inf".into()
        }
    } else {
        format!("{:.15e}", value + 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_an_old_mot_file_with_blank_separated_numbers() {
        let text = "Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\n\nendheader\n\
                    time\tknee_angle_r\tpelvis_tx\n   0.1000  \t  30.0\t 0.5\n\n 0.2\t45.0 0.25\n";
        let table = parse_storage(Path::new("ik.mot"), text).unwrap();
        assert_eq!(table.labels, ["knee_angle_r", "pelvis_tx"]);
        assert_eq!(table.times, [0.1, 0.2]);
        assert_eq!(table.rows, [vec![30.0, 0.5], vec![45.0, 0.25]]);
        assert_eq!(table.lines, [9, 11]);
        assert_eq!(table.labels_line, 8);
        assert!(table.in_degrees().unwrap());
        assert_eq!(table.header_entry("nRows").unwrap().line, 3);
    }

    #[test]
    fn bad_tables_name_the_file_line_and_column() {
        let message = |text: &str| {
            parse_storage(Path::new("x.sto"), text)
                .unwrap_err()
                .to_string()
        };
        let head = "inDegrees=no\nendheader\ntime\ta\tb\n";
        let nan = message(&format!("{head}0\t1\t2\n0.1\t1\tNaN\n"));
        assert!(nan.starts_with("x.sto, line 5: column `b`"), "{nan}");
        let back = message(&format!("{head}0\t1\t2\n0.1\t1\t2\n0.1\t1\t2\n"));
        assert!(back.starts_with("x.sto, line 6: column `time`"), "{back}");
        let word = message(&format!("{head}0\t1\tmany\n"));
        assert!(
            word.contains("line 4: column `b`: `many` is not a number"),
            "{word}"
        );
        let short = message(&format!("{head}0\t1\n"));
        assert!(short.contains("line 4: 2 values"), "{short}");
        assert!(message("time\ta\n0\t1\n").contains("no `endheader`"));
        let degrees = parse_storage(
            Path::new("x.sto"),
            "inDegrees=maybe\nendheader\ntime\ta\n0\t1\n",
        )
        .unwrap()
        .in_degrees()
        .unwrap_err()
        .to_string();
        assert!(
            degrees.starts_with("x.sto, line 1: header key `inDegrees` is `maybe`"),
            "{degrees}"
        );
        let missing = parse_storage(Path::new("x.sto"), "endheader\ntime\ta\n0\t1\n").unwrap();
        assert!(missing
            .in_degrees()
            .unwrap_err()
            .to_string()
            .contains("inDegrees=yes"));
    }

    #[test]
    fn reads_a_csv_with_its_lines() {
        let table = parse_csv(
            Path::new("g.csv"),
            "# a comment\ntime,knee\n0,1.5\n0.5,-2\n",
        )
        .unwrap();
        assert_eq!(table.labels, ["knee"]);
        assert_eq!(table.lines, [3, 4]);
        assert_eq!(table.column(0), [1.5, -2.0]);
        let nan = parse_csv(Path::new("g.csv"), "time,knee\n0,1.5\n0.5,nan\n")
            .unwrap_err()
            .to_string();
        assert!(nan.starts_with("g.csv, line 3: column `knee`"), "{nan}");
    }

    #[test]
    fn round_trips_numbers_and_has_moco_header() {
        let table = StoTable {
            header: vec![("inDegrees".into(), "no".into())],
            labels: vec!["/forceset/a".into(), "/forceset/a/activation".into()],
            times: vec![0.0, 0.1],
            rows: vec![vec![0.25, 1.0 / 3.0], vec![-2.5e-7, 0.5]],
        };
        let text = table.to_text("x");
        let lines: Vec<&str> = text.lines().collect();
        let end = lines.iter().position(|l| *l == "endheader").unwrap();
        assert_eq!(lines[end + 1], "time\t/forceset/a\t/forceset/a/activation");
        let values: Vec<f64> = lines[end + 2]
            .split('\t')
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(values, vec![0.0, 0.25, 1.0 / 3.0]);
        assert!(text.contains("inDegrees=no\nDataType=double\nversion=3\n"));
    }
}
