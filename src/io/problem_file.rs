//! TOML problem files: parsing with located errors.
//!
//! Every problem-file struct is `#[serde(deny_unknown_fields)]`, so a misspelt key is an error
//! that names the file, the line and the key (e.g. `problems/twitch.toml: line 7, column 1:
//! unknown field `tendon_slak_length`, expected one of ...`).

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// Reads and parses a TOML problem file into `T`.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T> {
    parse(&read_text(path)?, path)
}

/// The text of a problem file; a directory is named as such (these commands take one file).
pub fn read_text(path: &Path) -> Result<String> {
    if path.is_dir() {
        return Err(Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(
                "is a directory: this command takes one problem file (only `musco solve` and \
                 `musco fit` take directories)",
            ),
        });
    }
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Parses a problem file's `text` (read from `path`, or not from a file: `path` is what
/// messages name) into `T` and checks it with `validate`; validation errors are located on the
/// line of their key ([`locate_error`]).
pub fn parse_validated<T: DeserializeOwned>(
    text: &str,
    path: &Path,
    validate: impl FnOnce(&mut T) -> Result<()>,
) -> Result<T> {
    let mut value: T = parse(text, path)?;
    validate(&mut value).map_err(|e| locate_error(e, text, path))?;
    Ok(value)
}

/// Checks a problem's `format` (1) and `name` (used in output file names: non-empty ASCII
/// letters, digits, `-` and `_`).
pub fn check_format_and_name(format: u32, name: &str) -> Result<()> {
    if format != 1 {
        return Err(Error::invalid(
            "format",
            format!("unknown format {format}, expected 1"),
        ));
    }
    let valid = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !valid {
        return Err(Error::invalid(
            "name",
            format!("`{name}` must be non-empty letters, digits, `-` or `_`"),
        ));
    }
    Ok(())
}

/// Parses TOML `text` (read from `path`, used in messages) into `T`.
pub fn parse<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::ProblemFile {
        path: path.to_path_buf(),
        message: located_message(text, &e),
    })
}

/// "line L, column C (key `k`): message" for a TOML error.
///
/// Inside internally tagged tables (`kind = "..."`) the parser can only point at the table;
/// for an unknown field the line of that key is then looked up after the reported position.
fn located_message(text: &str, error: &toml::de::Error) -> String {
    let message = error.message().trim().to_string();
    let Some(span) = error.span() else {
        return message;
    };
    let (mut line, mut column) = line_and_column(text, span.start);
    if let Some(field) = unknown_field(&message) {
        let found =
            text.lines().enumerate().skip(line - 1).find(|(_, l)| {
                l.split('=').next().map(str::trim) == Some(field) && l.contains('=')
            });
        if let Some((index, _)) = found {
            line = index + 1;
            column = 1;
        }
    }
    let key = text
        .lines()
        .nth(line - 1)
        .and_then(|l| l.split('=').next())
        .map(|k| k.trim())
        .filter(|k| !k.is_empty() && !k.starts_with('['))
        .map(|k| format!(" (key `{k}`)"))
        .unwrap_or_default();
    format!("line {line}, column {column}{key}: {message}")
}

/// The field named by serde's "unknown field `x`, expected …" message.
fn unknown_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}

/// The 1-based line on which the dotted key `field` (e.g. `muscle.force_length.width`) is
/// written in TOML `text`, found by following `[table]` headers; `None` if it is not written
/// there (a default) or is inside an inline table.
pub fn line_of_key(text: &str, field: &str) -> Option<usize> {
    let mut table = String::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some(header) = line.strip_prefix('[') {
            table = header
                .trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .to_string();
            continue;
        }
        let Some((key, _)) = line.split_once('=') else {
            continue;
        };
        let key = key.trim().trim_matches('"');
        let path = if table.is_empty() {
            key.to_string()
        } else {
            format!("{table}.{key}")
        };
        if path == field {
            return Some(index + 1);
        }
    }
    None
}

/// Turns a validation error of a problem read from `path` (text `text`) into a located
/// [`Error::ProblemFile`]: "line L (key `a.b`): reason".
pub fn locate_error(error: Error, text: &str, path: &Path) -> Error {
    match error {
        Error::InvalidParameter { field, reason } => {
            // A key inside an inline table (`a = { b = 1 }`) is located by its table's line.
            let mut candidates = std::iter::successors(Some(field.as_str()), |key| {
                key.rsplit_once('.').map(|(table, _)| table)
            });
            let at = candidates
                .find_map(|key| line_of_key(text, key))
                .map(|line| format!("line {line} (key `{field}`)"))
                .unwrap_or_else(|| format!("key `{field}`"));
            Error::ProblemFile {
                path: path.to_path_buf(),
                message: format!("{at}: {reason}"),
            }
        }
        Error::ProblemFile { .. } | Error::DataFile { .. } | Error::Io { .. } => error,
        other => Error::ProblemFile {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

/// 1-based line and column of byte `offset` in `text`.
pub fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, column)
}

/// A data file a problem file names under `key` (e.g. `kinematics.file`) that cannot be read
/// becomes an error of that key, so that it is located on the key's line with the missing
/// path; errors in the data file's content stay errors of the data file.
pub fn unreadable_data_file(key: &str, error: Error) -> Error {
    match error {
        Error::Io { path, source } => Error::invalid(
            key,
            format!(
                "cannot read the data file `{}`: {source}; a relative path is taken from the \
                 problem file's directory",
                path.display()
            ),
        ),
        other => other,
    }
}

/// Resolves a path written in a problem file relative to that file's directory.
pub fn resolve_relative(problem_path: &Path, written: &Path) -> PathBuf {
    if written.is_absolute() {
        written.to_path_buf()
    } else {
        problem_path
            .parent()
            .map(|dir| dir.join(written))
            .unwrap_or_else(|| written.to_path_buf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Example {
        name: String,
        value: f64,
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let text = "name = \"x\"\nvalue = 1.0\nvalu = 2.0\n";
        let err = parse::<Example>(text, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("p.toml"), "{err}");
        assert!(err.contains("line 3"), "{err}");
        assert!(err.contains("valu"), "{err}");
    }

    #[test]
    fn keys_are_found_under_their_tables() {
        let text = "name = \"x\"\n[muscle]\nwidth = 1\n[muscle.force_length]\n# c\nwidth = 2 # w\n";
        assert_eq!(line_of_key(text, "name"), Some(1));
        assert_eq!(line_of_key(text, "muscle.width"), Some(3));
        assert_eq!(line_of_key(text, "muscle.force_length.width"), Some(6));
        assert_eq!(line_of_key(text, "muscle.force_length.kind"), None);
    }

    #[test]
    fn wrong_type_names_line() {
        let text = "name = \"x\"\nvalue = \"fast\"\n";
        let err = parse::<Example>(text, Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }
}
