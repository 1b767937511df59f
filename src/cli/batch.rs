//! Batches across several processes or machines: `--shard K/N` runs the K-th of N disjoint
//! parts of a batch (the tasks of a Slurm job array, K = 1..N, cover it exactly once) and
//! `--resume` skips the inputs whose outputs are already complete. `musco merge-summaries`
//! (`merge.rs`) joins the shards' `--summary` files into the unsharded batch's.
//!
//! The shards of one batch may write into the same `--out` and `--plot` directories at the
//! same time: each problem of a batch has its own directory, and a shared directory's manifest
//! is updated under a lock (`musco::io::output`). Each shard needs its own `--summary` file.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde_json::Value;

use musco::error::{Error, Result};
use musco::io::output;
use musco::ocp::problem::{parse_with_overrides, Override};
use musco::ocp::report;

/// The flags of a batch that runs in parts: `--shard` and `--resume`.
#[derive(Debug, Clone, clap::Args)]
pub struct BatchArgs {
    /// Run only the K-th of N parts of the batch (K = 1..N, e.g. `--shard
    /// $SLURM_ARRAY_TASK_ID/N` in a job array submitted with `--array=1-N`): input i of the
    /// batch's input list (0-based, directories expanded and sorted) belongs to part
    /// i mod N + 1. The N parts cover the batch exactly once.
    // Hyphen values reach the parser, so that `--shard -1/3` is refused as a bad K/N.
    #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
    pub shard: Option<Shard>,
    /// Skip the inputs whose outputs are complete (every file of their output set committed
    /// and unchanged, as their directory's manifest records it) and run the others; their
    /// rows are still in `--summary`, read back from the outputs.
    #[arg(long)]
    pub resume: bool,
}

/// The K-th of N parts of a batch, 1 ≤ K ≤ N.
///
/// The partition is round-robin by position in the batch's input list (the files named, in
/// the order given, each directory replaced by its sorted files): input i goes
/// to part i mod N + 1. It depends only on that list, so every task of an array computes the
/// same partition without talking to the others; the parts differ in size by at most one
/// whatever the inputs are called (a hash of the names would be stable when inputs are added,
/// but can leave one task with twice the work of another in a small batch); and neighbours
/// in the sorted list — often variants of one problem, of similar cost — go to different
/// tasks. Every task must therefore be given the same inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, from 1.
    pub index: usize,
    /// N ≥ 1.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(text: &str) -> std::result::Result<Self, String> {
        let usage = "give K/N with whole numbers 1 ≤ K ≤ N, e.g. --shard 2/8 for the second \
                     of 8 parts";
        let Some((k, n)) = text.trim().split_once('/') else {
            return Err(format!("`{text}` is not K/N; {usage}"));
        };
        let (Ok(index), Ok(count)) = (k.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            return Err(format!("`{text}` is not K/N; {usage}"));
        };
        if count == 0 {
            return Err(format!(
                "`{text}` asks for 0 parts; N must be at least 1 (--shard 1/1 is the whole \
                 batch)"
            ));
        }
        if index == 0 {
            return Err(format!(
                "`{text}`: K counts from 1 (K = 1..{count}); submit the job array with \
                 --array=1-{count}, or from a 0-based array pass --shard \
                 $((SLURM_ARRAY_TASK_ID + 1))/{count}"
            ));
        }
        if index > count {
            return Err(format!(
                "`{text}`: K = {index} is more than the N = {count} parts; K runs from 1 to \
                 {count}"
            ));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether the input at `position` (0-based) of the batch's list belongs to this part.
    pub fn contains(&self, position: usize) -> bool {
        position % self.count == self.index - 1
    }
}

/// A problem of a batch whose outputs a run found complete (`--resume`).
pub struct Resumed {
    /// Its summary, as in `<name>_summary.json`.
    pub summary: Value,
    /// Its `--summary` row, as the run that solved it wrote it.
    pub row: [String; 12],
    /// Whether it was solved.
    pub solved: bool,
}

impl BatchArgs {
    /// Whether the input at `position` of the batch's list is this run's (all are without
    /// `--shard`).
    pub fn selects(&self, position: usize) -> bool {
        self.shard.is_none_or(|shard| shard.contains(position))
    }

    /// The inputs of this run, in the batch's order.
    pub fn select<T: Clone>(&self, inputs: &[T]) -> Vec<T> {
        inputs
            .iter()
            .enumerate()
            .filter(|(i, _)| self.selects(*i))
            .map(|(_, input)| input.clone())
            .collect()
    }

    /// One line on stderr saying which part of the batch this run is.
    pub fn announce(&self, command: &str, total: usize, selected: usize) {
        if let Some(Shard { index, count }) = self.shard {
            eprintln!(
                "musco {command}: shard {index}/{count}: {selected} of the batch's {total} inputs"
            );
        }
    }

    /// With `--shard`, refuses (unless `force`) a `--summary` file that musco wrote for inputs
    /// that are not among this run's `inputs` (their `file` column): most likely another
    /// shard's summary, which every shard was given.
    pub fn check_summary(&self, summary: &Path, inputs: &[PathBuf], force: bool) -> Result<()> {
        if self.shard.is_none() || force || !output::is_committed(summary) {
            return Ok(());
        }
        let inputs: BTreeSet<String> = inputs.iter().map(|p| p.display().to_string()).collect();
        let Ok(mut reader) = csv::Reader::from_path(summary) else {
            return Ok(());
        };
        let other = reader.records().flatten().find_map(|row| {
            row.get(0)
                .filter(|f| !inputs.contains(*f))
                .map(str::to_string)
        });
        match other {
            None => Ok(()),
            Some(file) => Err(Error::Io {
                path: summary.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    format!(
                        "holds the summary of other inputs than this shard's (`{file}`), most \
                         likely another shard's: give each shard its own --summary, e.g. \
                         summaries/shard-K.csv, or pass --force to replace it"
                    ),
                ),
            }),
        }
    }

    /// The name a problem file gives its problem (`name`, after `--set`, else the file's
    /// stem), read without loading the problem: the shards of a batch check every name of the
    /// batch for clashes, not only their own. `None` when the file cannot be read or parsed
    /// (the shard that loads it reports why).
    pub fn problem_name(file: &Path, overrides: &[Override]) -> Option<String> {
        #[derive(serde::Deserialize)]
        struct Named {
            name: Option<String>,
        }
        let text = std::fs::read_to_string(file).ok()?;
        let named: Named = parse_with_overrides(&text, file, overrides).ok()?;
        named
            .name
            .or_else(|| Some(file.file_stem()?.to_string_lossy().into_owned()))
    }

    /// With `--resume`, the outputs of problem `name` (from `file`) in `directory` (and its
    /// figure in `plots`), when every file of its output set is committed and unchanged:
    /// `<name>_summary.json`, and for a solved problem the solution CSV and `.sto` (and the
    /// figure). `None` otherwise, also when the summary lacks a number the row needs (JSON
    /// writes a non-finite number as null), so that the problem is solved again.
    pub fn resumed_solution(
        &self,
        file: &Path,
        name: &str,
        directory: &Path,
        plots: Option<&Path>,
    ) -> Option<Resumed> {
        if !self.resume {
            return None;
        }
        let [csv, sto, summary_name] = report::file_names(name);
        let summary_path = directory.join(summary_name);
        if !output::is_committed(&summary_path) {
            return None;
        }
        let summary: Value =
            serde_json::from_str(&std::fs::read_to_string(&summary_path).ok()?).ok()?;
        let text = |key: &str| summary.get(key)?.as_str().map(str::to_string);
        let number_of = |value: &Value| value.as_f64().map(report::format_csv);
        let number = |key: &str| number_of(summary.get(key)?);
        let whole = |key: &str| summary.get(key)?.as_u64().map(|n| n.to_string());
        let status = text("status")?;
        let solved = status == "solved";
        if solved {
            let mut outputs = vec![directory.join(&csv), directory.join(&sto)];
            outputs.extend(plots.map(|p| p.join(format!("{name}_solution.svg"))));
            if !outputs.iter().all(|path| output::is_committed(path)) {
                return None;
            }
        }
        // An absent moment error (no moment balance: a skeleton) is an empty field, a null one
        // (not finite) cannot be written back exactly; no diagnosis is null.
        let moment = match summary.get("max_moment_error") {
            None => Some(String::new()),
            Some(value) => number_of(value),
        };
        let diagnosis = match summary.get("diagnosis") {
            None | Some(Value::Null) => Some(String::new()),
            Some(value) => value.as_str().map(str::to_string),
        };
        if text("name")? != name {
            return None;
        }
        let row = [
            file.display().to_string(),
            name.to_string(),
            status,
            number("objective")?,
            whole("iterations")?,
            number("solve_time_s")?,
            number("assembly_time_s")?,
            text("scheme")?,
            whole("mesh_intervals")?,
            number("max_defect")?,
            moment?,
            diagnosis?,
        ];
        Some(Resumed {
            summary,
            row,
            solved,
        })
    }

    /// `musco fit --resume`: the inputs a complete earlier run fitted, in order. A fit run
    /// commits its figures and its summary as one set at its end, so an interrupted run left
    /// none of them and the unit of resuming is the run: it is complete when the `--summary`
    /// file is committed and unchanged and every figure its rows name (`figure`, of a row's
    /// file and series) is committed in `plots`. `None` when it is not, or without `--resume`.
    pub fn fitted_inputs(
        &self,
        summary: &Path,
        plots: Option<&Path>,
        figure: impl Fn(&Path, Option<&str>) -> String,
    ) -> Option<Vec<String>> {
        if !self.resume || !output::is_committed(summary) {
            return None;
        }
        let mut reader = csv::Reader::from_path(summary).ok()?;
        let mut files: Vec<String> = Vec::new();
        for record in reader.records() {
            let record = record.ok()?;
            let (file, series, error) = (record.get(0)?, record.get(1)?, record.get(16)?);
            if files.last().is_none_or(|last| last != file) {
                files.push(file.to_string());
            }
            if let (Some(plots), true) = (plots, error.is_empty()) {
                let series = (!series.is_empty()).then_some(series);
                if !output::is_committed(&plots.join(figure(Path::new(file), series))) {
                    return None;
                }
            }
        }
        Some(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parts_cover_every_position_once_and_differ_in_size_by_at_most_one() {
        for count in 1..=9 {
            for total in 0..=40 {
                let parts: Vec<Shard> = (1..=count).map(|index| Shard { index, count }).collect();
                for position in 0..total {
                    let owners = parts.iter().filter(|p| p.contains(position)).count();
                    assert_eq!(owners, 1, "position {position} of {total}, N = {count}");
                }
                let sizes: Vec<usize> = parts
                    .iter()
                    .map(|p| (0..total).filter(|&i| p.contains(i)).count())
                    .collect();
                let (min, max) = (sizes.iter().min(), sizes.iter().max());
                assert!(max.unwrap() - min.unwrap() <= 1, "{sizes:?}");
            }
        }
    }

    #[test]
    fn k_over_n_parses_from_one_and_refuses_the_rest() {
        assert_eq!("2/8".parse(), Ok(Shard { index: 2, count: 8 }));
        assert_eq!(" 1 / 1 ".parse(), Ok(Shard { index: 1, count: 1 }));
        for bad in [
            "0/8", "9/8", "1/0", "0/0", "a/8", "2/b", "2", "", "/", "2/8/1", "-1/8", "1.5/8",
        ] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let message = "0/4".parse::<Shard>().unwrap_err();
        assert!(message.contains("--array=1-4"), "{message}");
    }
}
