//! OpenSim storage (`.sto`) files as Moco writes and reads them (`STOFileAdapter`,
//! `MocoTrajectory::write`): `key=value` header lines, `DataType=double`, `version=3`,
//! `endheader`, then TAB-separated labels starting with `time` and rows of numbers printed
//! with 16 significant digits.

use std::fmt::Write;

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
