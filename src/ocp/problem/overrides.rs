//! `--set key=value` overrides of a problem file's values, applied to its parsed table before
//! the file is interpreted, and the location (line, column) of a key for error messages.

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::problem_file;

/// One `--set key.path=value` override of a problem file's value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Dotted key: `mesh.intervals`, `muscles[2].weight`, or a muscle by name,
    /// `muscles.biceps_long.model.max_isometric_force`.
    pub key: String,
    /// The new value.
    pub value: toml::Value,
}

impl Override {
    /// Parses `key=value`; the value is read as TOML (`200`, `1.5`, `"hermite-simpson"`,
    /// `[0, 0.5]`), and as a plain string if it is not valid TOML.
    pub fn parse(text: &str) -> Result<Self> {
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| Error::invalid(format!("--set {text}"), "expected key.path=value"))?;
        let key = key.trim().to_string();
        if key.is_empty() {
            return Err(Error::invalid(format!("--set {text}"), "the key is empty"));
        }
        let value = value.trim();
        let value = toml::from_str::<toml::Table>(&format!("value = {value}"))
            .ok()
            .and_then(|mut table| table.remove("value"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        Ok(Self { key, value })
    }

    /// Sets the value in a parsed problem file.
    fn apply(&self, root: &mut toml::Table) -> Result<()> {
        let fail = |reason: String| Error::invalid(format!("--set {}", self.key), reason);
        let segments: Vec<&str> = self.key.split('.').collect();
        let mut table = root;
        let mut i = 0;
        while i + 1 < segments.len() {
            let (name, index) = split_index(segments[i]);
            let entry = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match (entry, index) {
                (toml::Value::Array(items), Some(index)) => {
                    let count = items.len();
                    match items.get_mut(index).and_then(|v| v.as_table_mut()) {
                        Some(t) => t,
                        None => {
                            return Err(fail(format!(
                                "`{name}` has {count} entries, not {}",
                                index + 1
                            )))
                        }
                    }
                }
                (toml::Value::Array(items), None) => {
                    // `muscles.<name>`: the entry whose `name` is the next segment.
                    i += 1;
                    let wanted = segments[i];
                    let names: Vec<String> = items
                        .iter()
                        .filter_map(|v| v.get("name").and_then(|n| n.as_str()).map(String::from))
                        .collect();
                    match items
                        .iter_mut()
                        .find(|v| v.get("name").and_then(|n| n.as_str()) == Some(wanted))
                        .and_then(|v| v.as_table_mut())
                    {
                        Some(t) => t,
                        None => {
                            return Err(fail(format!(
                                "no entry of `{name}` is named `{wanted}`; the names are {}",
                                names.join(", ")
                            )))
                        }
                    }
                }
                (toml::Value::Table(t), None) => t,
                _ => return Err(fail(format!("`{name}` is not a table"))),
            };
            i += 1;
        }
        let Some(last) = segments.get(i) else {
            return Err(fail("the key names a muscle, not one of its values".into()));
        };
        table.insert(last.to_string(), self.value.clone());
        Ok(())
    }
}

fn split_index(segment: &str) -> (&str, Option<usize>) {
    match segment.split_once('[') {
        Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
        None => (segment, None),
    }
}

/// Parses the problem file `text` (read from `path`) into `T`, with the `--set` overrides
/// applied to its table first.
pub fn parse_with_overrides<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    overrides: &[Override],
) -> Result<T> {
    if overrides.is_empty() {
        return problem_file::parse(text, path);
    }
    let mut table: toml::Table = problem_file::parse(text, path)?;
    for item in overrides {
        item.apply(&mut table).map_err(|error| Error::ProblemFile {
            path: path.to_path_buf(),
            message: error.to_string(),
        })?;
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| Error::ProblemFile {
            path: path.to_path_buf(),
            message: format!("with the --set overrides: {}", e.message().trim()),
        })
}

/// Turns an [`Error::InvalidParameter`] into an [`Error::ProblemFile`] with the line of its key.
pub(crate) fn locate_error(error: Error, text: &str, path: &Path) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            let place = match locate_key(text, &field) {
                Some((line, column)) => format!("line {line}, column {column} (key `{field}`)"),
                None => format!("key `{field}`"),
            };
            Error::ProblemFile {
                path: path.to_path_buf(),
                message: format!("{place}: {reason}"),
            }
        }
        other => other,
    }
}

/// 1-based line and column of the dotted key `field` (e.g. `muscles[1].model.max_isometric_force`)
/// in TOML `text`; falls back to the deepest enclosing key that exists.
pub fn locate_key(text: &str, field: &str) -> Option<(usize, usize)> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let mut found = None;
    for segment in field.split('.') {
        let (key, index) = match segment.split_once('[') {
            Some((key, rest)) => (key, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (segment, None),
        };
        let Some((name, value)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        found = Some(name.span().start);
        let mut value = value;
        if let (Some(i), DeValue::Array(items)) = (index, value.get_ref()) {
            match items.get(i) {
                Some(item) => {
                    found = Some(item.span().start);
                    value = item;
                }
                None => break,
            }
        }
        match value.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => break,
        }
    }
    found.map(|offset| problem_file::line_and_column(text, offset))
}
