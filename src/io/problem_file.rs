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
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses TOML `text` (read from `path`, used in messages) into `T`.
pub fn parse<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::ProblemFile {
        path: path.to_path_buf(),
        message: located_message(text, &e),
    })
}

/// "line L, column C: message" for a TOML error.
fn located_message(text: &str, error: &toml::de::Error) -> String {
    let message = error.message().trim().to_string();
    match error.span() {
        Some(span) => {
            let (line, column) = line_and_column(text, span.start);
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
        None => message,
    }
}

/// 1-based line and column of byte `offset` in `text`.
pub fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, column)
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
        let err = parse::<Example>(text, Path::new("p.toml")).unwrap_err().to_string();
        assert!(err.contains("p.toml"), "{err}");
        assert!(err.contains("line 3"), "{err}");
        assert!(err.contains("valu"), "{err}");
    }

    #[test]
    fn wrong_type_names_line() {
        let text = "name = \"x\"\nvalue = \"fast\"\n";
        let err = parse::<Example>(text, Path::new("p.toml")).unwrap_err().to_string();
        assert!(err.contains("line 2"), "{err}");
    }
}
