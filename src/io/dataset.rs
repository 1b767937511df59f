//! Measured data sets as CSV: a header row, `#` comment lines anywhere (kept as provenance),
//! columns chosen by name. Every fault names the file, the 1-based line and the column.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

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

impl SeriesData {
    /// An empty series with room for a typical trial (fewer reallocations in big batches).
    fn with_label(label: Option<String>, weighted: bool) -> Self {
        const TYPICAL: usize = 32;
        Self {
            label,
            velocity: Vec::with_capacity(TYPICAL),
            force: Vec::with_capacity(TYPICAL),
            weights: weighted.then(|| Vec::with_capacity(TYPICAL)),
            lines: Vec::with_capacity(TYPICAL),
        }
    }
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
            format!(
                "no {quantity} column found; name one with {flag} (columns: {})",
                listing()
            ),
        )),
        several => Err(data_error(
            path,
            Some(1),
            format!(
                "several {quantity} columns ({}); choose one with {flag}",
                several
                    .iter()
                    .map(|&i| headers[i].as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

fn parse_number(path: &Path, line: usize, column: &str, field: &[u8]) -> Result<f64> {
    let text = std::str::from_utf8(field)
        .map_err(|_| data_error(path, Some(line), format!("column `{column}`: not UTF-8")))?
        .trim();
    if text.is_empty() {
        return Err(data_error(
            path,
            Some(line),
            format!("column `{column}`: empty value"),
        ));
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

/// 1-based line numbers of byte offsets, for records read in file order. csv's own line
/// counter skips comment lines, and a record's position can point at comment or blank lines
/// skipped before it.
struct LineCounter<'a> {
    bytes: &'a [u8],
    /// 1-based number of the current line (0 before the first).
    line: usize,
    /// Offset where the current line starts.
    start: usize,
    /// Offset where the next line starts (`usize::MAX` after the last).
    next_start: usize,
}

impl<'a> LineCounter<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            line: 0,
            start: 0,
            next_start: 0,
        }
    }

    fn advance(&mut self) {
        self.line += 1;
        self.start = self.next_start;
        self.next_start = memchr::memchr(b'\n', &self.bytes[self.start..])
            .map_or(usize::MAX, |k| self.start + k + 1);
    }

    fn line_of(&mut self, position: Option<&csv::Position>) -> Option<usize> {
        let offset = position?.byte() as usize;
        while self.next_start <= offset {
            self.advance();
        }
        // Skip the comment and blank lines in front of the record.
        while self.next_start != usize::MAX
            && matches!(self.bytes.get(self.start), Some(b'#' | b'\n' | b'\r'))
        {
            self.advance();
        }
        Some(self.line)
    }
}

/// Indices of the chosen columns.
struct Selected<'a> {
    velocity: usize,
    force: usize,
    weights: Option<usize>,
    series: Option<usize>,
    filters: Vec<(usize, &'a [u8])>,
}

/// Collects parsed rows into series in order of first appearance.
struct RowSink<'a> {
    path: &'a Path,
    headers: &'a [String],
    columns: &'a Selected<'a>,
    series: Vec<SeriesData>,
    index_of: HashMap<Vec<u8>, usize>,
    last: Option<usize>,
}

impl<'a> RowSink<'a> {
    fn new(path: &'a Path, headers: &'a [String], columns: &'a Selected<'a>) -> Self {
        Self {
            path,
            headers,
            columns,
            series: Vec::new(),
            index_of: HashMap::new(),
            last: None,
        }
    }

    /// One data row (fields untrimmed) found on file line `line`.
    fn push(&mut self, line: usize, fields: &[&[u8]]) -> Result<()> {
        let (path, headers, columns) = (self.path, self.headers, self.columns);
        if fields.len() != headers.len() {
            return Err(data_error(
                path,
                Some(line),
                format!(
                    "{} fields, but the header has {}",
                    fields.len(),
                    headers.len()
                ),
            ));
        }
        if columns
            .filters
            .iter()
            .any(|&(i, value)| fields[i].trim_ascii() != value)
        {
            return Ok(());
        }
        let v = parse_number(
            path,
            line,
            &headers[columns.velocity],
            fields[columns.velocity],
        )?;
        let f = parse_number(path, line, &headers[columns.force], fields[columns.force])?;
        let w = columns
            .weights
            .map(|i| parse_number(path, line, &headers[i], fields[i]))
            .transpose()?;
        let target = match columns.series {
            None => 0,
            Some(i) => {
                let key = fields[i].trim_ascii();
                match self.last {
                    Some(k) if self.series[k].label.as_deref().map(str::as_bytes) == Some(key) => k,
                    _ => match self.index_of.get(key) {
                        Some(&k) => k,
                        None => {
                            self.index_of.insert(key.to_vec(), self.series.len());
                            self.series.push(SeriesData::with_label(
                                Some(String::from_utf8_lossy(key).into_owned()),
                                columns.weights.is_some(),
                            ));
                            self.series.len() - 1
                        }
                    },
                }
            }
        };
        if self.series.is_empty() {
            self.series
                .push(SeriesData::with_label(None, columns.weights.is_some()));
        }
        self.last = Some(target);
        let s = &mut self.series[target];
        s.velocity.push(v);
        s.force.push(f);
        if let (Some(ws), Some(w)) = (s.weights.as_mut(), w) {
            ws.push(w);
        }
        s.lines.push(line);
        Ok(())
    }
}

/// Parses the data rows of `chunk` (whole lines; `lines_before` lines precede it in the file)
/// into series in order of first appearance. Without quotes a line is split at commas
/// directly; with quotes (fields may hold commas or newlines) the csv crate parses it.
fn parse_rows(
    path: &Path,
    chunk: &[u8],
    lines_before: usize,
    headers: &[String],
    columns: &Selected,
    quoted: bool,
) -> Result<Vec<SeriesData>> {
    let mut sink = RowSink::new(path, headers, columns);
    if !quoted {
        let mut fields: Vec<&[u8]> = Vec::with_capacity(headers.len());
        let mut line = lines_before;
        let (mut line_start, mut field_start) = (0, 0);
        // One SIMD scan of the chunk for both separators; a final virtual newline ends a last
        // line without one.
        let separators =
            memchr::memchr2_iter(b',', b'\n', chunk).chain(std::iter::once(chunk.len()));
        for at in separators {
            if at < chunk.len() && chunk[at] == b',' {
                fields.push(&chunk[field_start..at]);
                field_start = at + 1;
                continue;
            }
            if line_start >= chunk.len() {
                break;
            }
            line += 1;
            let last = &chunk[field_start..at];
            fields.push(last.strip_suffix(b"\r").unwrap_or(last));
            let text = &chunk[line_start..at];
            line_start = at + 1;
            field_start = at + 1;
            // csv's rules: `#` lines are comments, empty lines are skipped.
            let blank = text.is_empty() || text == b"\r";
            if !(blank || text[0] == b'#') {
                sink.push(line, &fields)?;
            }
            fields.clear();
        }
        return Ok(sink.series);
    }
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(false)
        .flexible(true)
        .from_reader(chunk);
    let mut lines = LineCounter::new(chunk);
    let mut record = csv::ByteRecord::new();
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = lines.line_of(e.position()).map(|l| l + lines_before);
                return Err(data_error(path, line, e.to_string()));
            }
        }
        let line = lines.line_of(record.position()).unwrap_or(0) + lines_before;
        let fields: Vec<&[u8]> = record.iter().collect();
        sink.push(line, &fields)?;
    }
    Ok(sink.series)
}

/// Parses CSV `bytes` (named `path` in errors) and selects the columns.
pub fn parse_force_velocity(
    path: &Path,
    bytes: &[u8],
    selection: &ColumnSelection,
) -> Result<ForceVelocityTable> {
    // `#` lines (csv skips them as comments) are the provenance.
    let provenance = std::iter::once(0)
        .chain(memchr::memchr_iter(b'\n', bytes).map(|k| k + 1))
        .filter(|&start| bytes.get(start) == Some(&b'#'))
        .map(|start| {
            let end = memchr::memchr(b'\n', &bytes[start..]).map_or(bytes.len(), |k| start + k);
            String::from_utf8_lossy(&bytes[start + 1..end])
                .trim()
                .to_string()
        })
        .collect();
    let mut lines = LineCounter::new(bytes);
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(true)
        .from_reader(bytes);
    let headers: Vec<String> = reader
        .headers()
        .map_err(|e| data_error(path, lines.line_of(e.position()), e.to_string()))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    if headers.iter().all(String::is_empty) {
        return Err(data_error(path, None, "no header row (the file is empty)"));
    }
    let velocity = choose_column(
        path,
        &headers,
        selection.velocity.as_deref(),
        "velocity",
        "--velocity-column",
    )?;
    let force = choose_column(
        path,
        &headers,
        selection.force.as_deref(),
        "force",
        "--force-column",
    )?;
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

    let columns = Selected {
        velocity,
        force,
        weights,
        series: series_column,
        filters,
    };
    // Rows are parsed in parallel in chunks of whole lines (unless quotes could hide a
    // newline inside a field) and merged in file order, so the result does not depend on the
    // chunking or the thread count.
    let body_start = reader.position().byte() as usize;
    let body = &bytes[body_start.min(bytes.len())..];
    let mut starts = vec![0];
    let quoted = memchr::memchr(b'"', body).is_some();
    if !quoted {
        const CHUNK: usize = 1 << 18;
        while let Some(&last) = starts.last() {
            let target = last + CHUNK;
            if target >= body.len() {
                break;
            }
            match memchr::memchr(b'\n', &body[target..]) {
                Some(k) if target + k + 1 < body.len() => starts.push(target + k + 1),
                _ => break,
            }
        }
    }
    let lines_before_body =
        memchr::memchr_iter(b'\n', &bytes[..body_start.min(bytes.len())]).count();
    let chunk_lines: Vec<usize> = (0..starts.len())
        .into_par_iter()
        .map(|k| {
            let end = starts.get(k + 1).copied().unwrap_or(body.len());
            memchr::memchr_iter(b'\n', &body[starts[k]..end]).count()
        })
        .collect();
    let mut line_offsets = Vec::with_capacity(starts.len());
    let mut offset = lines_before_body;
    for count in &chunk_lines {
        line_offsets.push(offset);
        offset += count;
    }
    let chunks: Vec<Result<Vec<SeriesData>>> = (0..starts.len())
        .into_par_iter()
        .map(|k| {
            let end = starts.get(k + 1).copied().unwrap_or(body.len());
            parse_rows(
                path,
                &body[starts[k]..end],
                line_offsets[k],
                &headers,
                &columns,
                quoted,
            )
        })
        .collect();
    let mut series: Vec<SeriesData> = Vec::new();
    let mut index_of: HashMap<Option<String>, usize> = HashMap::new();
    for chunk in chunks {
        for part in chunk? {
            match index_of.get(&part.label) {
                Some(&k) => {
                    let s = &mut series[k];
                    s.velocity.extend_from_slice(&part.velocity);
                    s.force.extend_from_slice(&part.force);
                    if let (Some(ws), Some(w)) = (s.weights.as_mut(), &part.weights) {
                        ws.extend_from_slice(w);
                    }
                    s.lines.extend_from_slice(&part.lines);
                }
                None => {
                    index_of.insert(part.label.clone(), series.len());
                    series.push(part);
                }
            }
        }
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
    fn chunked_parsing_keeps_order_and_line_numbers() {
        // Large enough for several parallel chunks; series interleaved across chunks.
        let mut text = String::from("# big\nseries,velocity,force\n");
        for i in 0..40_000 {
            if i == 30_000 {
                text.push_str("# a comment deep inside\n");
            }
            text.push_str(&format!("s{},{}.25,{}.5\n", i % 3, i, i));
        }
        let selection = ColumnSelection {
            series: Some("series".into()),
            ..ColumnSelection::default()
        };
        let table =
            parse_force_velocity(Path::new("big.csv"), text.as_bytes(), &selection).unwrap();
        let labels: Vec<_> = table
            .series
            .iter()
            .map(|s| s.label.clone().unwrap())
            .collect();
        assert_eq!(labels, ["s0", "s1", "s2"]);
        let s1 = &table.series[1];
        assert_eq!(s1.velocity.len(), 13_333);
        // Row i sits on line i + 3, one more after the comment.
        for (k, (&v, &line)) in s1.velocity.iter().zip(&s1.lines).enumerate() {
            let i = 3 * k + 1;
            assert_eq!(v, i as f64 + 0.25);
            assert_eq!(line, i + 3 + usize::from(i >= 30_000));
        }
        let bad = text.replace("\ns1,35002.25,", "\ns1,oops,");
        let err =
            parse_force_velocity(Path::new("big.csv"), bad.as_bytes(), &selection).unwrap_err();
        assert!(err.to_string().contains("line 35006"), "{err}");
    }

    #[test]
    fn line_numbers_count_comment_lines() {
        let text = b"# provenance one\nvelocity,force\n0,1\n# note\n1,x\n";
        let err = parse_force_velocity(Path::new("t.csv"), text, &ColumnSelection::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("t.csv, line 5") && err.contains("`x` is not a number"),
            "{err}"
        );
    }
}
