//! `musco merge-summaries`: the `--summary` files of a batch's shards (`--shard K/N` of
//! `musco solve` or `musco fit`) joined into the summary the unsharded batch writes.
//!
//! Rows are copied byte for byte, never re-formatted, and ordered by their `file` column as a
//! batch orders its inputs (paths sorted as a directory's files are; the rows of one file, a
//! fit's series, keep their order). That is the unsharded batch's order whenever its inputs
//! were given in sorted order, as a directory's files are.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use musco::error::{Error, Result};
use musco::io::output::{self, OutputSet};

/// Arguments of `musco merge-summaries`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shards' summary CSV files, or directories of them (every `*.csv` but the output).
    #[arg(required = true, value_name = "SUMMARY")]
    pub summaries: Vec<PathBuf>,
    /// The merged summary to write.
    #[arg(long, value_name = "FILE.csv")]
    pub summary: PathBuf,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// The inputs the shards were given (files and directories, repeatable, in their order):
    /// the rows follow the batch's order exactly, also when the files were not named in
    /// sorted order, and a row of another input is refused. Without it, rows follow the order
    /// of their `file` paths.
    #[arg(long = "inputs", value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
}

/// The first columns of the summaries musco writes: `musco solve`'s and `musco fit`'s.
const KNOWN_HEADERS: [&str; 2] = ["file,name,status,objective,", "file,series,residuals,n,"];

/// Runs `musco merge-summaries`.
pub fn run(args: Args) -> ExitCode {
    match merge(&args) {
        Ok((rows, files)) => {
            eprintln!(
                "merged {rows} rows of {files} summaries into {}",
                args.summary.display()
            );
            ExitCode::SUCCESS
        }
        Err(error) => {
            super::report_error(&error);
            super::exit_code(&error)
        }
    }
}

/// An error about `path`.
fn refused(path: &Path, message: String) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, message),
    }
}

/// The summaries named, a directory's `*.csv` sorted (the output file excluded).
fn summary_files(args: &Args) -> Result<Vec<PathBuf>> {
    let output = std::fs::canonicalize(&args.summary).ok();
    let mut files = Vec::new();
    for path in &args.summaries {
        if !path.is_dir() {
            files.push(path.clone());
            continue;
        }
        let entries = std::fs::read_dir(path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        let mut found: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "csv"))
            .filter(|p| output.is_none() || std::fs::canonicalize(p).ok() != output)
            .collect();
        if found.is_empty() {
            return Err(refused(
                path,
                "holds no summary files (*.csv); name the shards' --summary files or their \
                 directory"
                    .into(),
            ));
        }
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

/// One summary: its header line and its rows (`file` column, the row's bytes).
struct Summary {
    header: Vec<u8>,
    rows: Vec<(String, Vec<u8>)>,
}

/// Reads a summary, keeping each row's bytes as written.
fn read_summary(path: &Path) -> Result<Summary> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let malformed = |e: csv::Error| refused(path, format!("is not a CSV file ({e})"));
    // Each row's start; a row ends where the next starts (or the file does).
    let mut records = Vec::new();
    for record in reader.byte_records() {
        let record = record.map_err(malformed)?;
        let start = record.position().map_or(0, |p| p.byte() as usize);
        let file = String::from_utf8_lossy(record.get(0).unwrap_or_default()).into_owned();
        records.push((start, file));
    }
    let header_end = records.first().map_or(bytes.len(), |(start, _)| *start);
    let header = bytes[..header_end].to_vec();
    let text = String::from_utf8_lossy(&header);
    if !KNOWN_HEADERS.iter().any(|known| text.starts_with(known)) {
        return Err(refused(
            path,
            format!(
                "is not a summary of `musco solve` or `musco fit` (its first line is `{}`); \
                 name the files the shards wrote with --summary",
                text.lines().next().unwrap_or_default()
            ),
        ));
    }
    let ends: Vec<usize> = records
        .iter()
        .skip(1)
        .map(|(start, _)| *start)
        .chain([bytes.len()])
        .collect();
    let rows = records
        .into_iter()
        .zip(ends)
        .map(|((start, file), end)| {
            let mut row = bytes[start..end].to_vec();
            if !row.ends_with(b"\n") {
                row.push(b'\n');
            }
            (file, row)
        })
        .collect();
    Ok(Summary { header, rows })
}

/// Merges the summaries and writes the result; returns the numbers of rows and summaries.
fn merge(args: &Args) -> Result<(usize, usize)> {
    output::check_file(&args.summary, args.force)?;
    let files = summary_files(args)?;
    let mut header: Option<(Vec<u8>, &Path)> = None;
    // file column → (the position of the summary it is in, its rows in order).
    let mut by_file: BTreeMap<PathBuf, (usize, Vec<Vec<u8>>)> = BTreeMap::new();
    let mut count = 0;
    for (index, path) in files.iter().enumerate() {
        let summary = read_summary(path)?;
        match &header {
            Some((first, first_path)) if *first != summary.header => {
                return Err(refused(
                    path,
                    format!(
                        "has another header than {}: they are not summaries of one batch \
                         (`musco solve` and `musco fit` write different columns); merge the \
                         summaries of one batch's shards",
                        first_path.display()
                    ),
                ))
            }
            Some(_) => {}
            None => header = Some((summary.header, path)),
        }
        for (file, row) in summary.rows {
            let entry = by_file
                .entry(PathBuf::from(&file))
                .or_insert_with(|| (index, Vec::new()));
            if entry.0 != index {
                return Err(refused(
                    path,
                    format!(
                        "has rows of `{file}`, as {} has: the shards of a batch are disjoint, \
                         so these are not two shards of one batch (or one summary was named \
                         twice)",
                        files[entry.0].display()
                    ),
                ));
            }
            entry.1.push(row);
            count += 1;
        }
    }
    let mut groups: Vec<(PathBuf, Vec<Vec<u8>>)> = by_file
        .into_iter()
        .map(|(file, (_, rows))| (file, rows))
        .collect();
    if let Some((header, _)) = &header {
        order_by_inputs(args, header, &mut groups)?;
    }
    let mut bytes = header.map(|(h, _)| h).unwrap_or_default();
    for (_, rows) in groups {
        rows.iter().for_each(|row| bytes.extend_from_slice(row));
    }
    let (directory, name) = output::split_file_path(&args.summary)?;
    let mut outputs = OutputSet::new(&directory, args.force)?;
    outputs.stage(&name, &bytes)?;
    outputs.commit()?;
    Ok((count, files.len()))
}

/// With `--inputs`, orders the rows' `groups` (by file) as the batch listed its inputs: the
/// files named, in the order given, each directory replaced by its sorted `*.toml` (a `musco
/// solve` summary) or `*.csv` (`musco fit`) files.
fn order_by_inputs(
    args: &Args,
    header: &[u8],
    groups: &mut [(PathBuf, Vec<Vec<u8>>)],
) -> Result<()> {
    if args.inputs.is_empty() {
        return Ok(());
    }
    let extension = if header.starts_with(KNOWN_HEADERS[0].as_bytes()) {
        "toml"
    } else {
        "csv"
    };
    let mut position: BTreeMap<PathBuf, usize> = BTreeMap::new();
    for input in &args.inputs {
        let files = if input.is_dir() {
            let entries = std::fs::read_dir(input).map_err(|source| Error::Io {
                path: input.clone(),
                source,
            })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == extension))
                .collect();
            found.sort();
            found
        } else {
            vec![input.clone()]
        };
        for file in files {
            let next = position.len();
            position.entry(file).or_insert(next);
        }
    }
    if let Some((file, _)) = groups.iter().find(|(file, _)| !position.contains_key(file)) {
        return Err(Error::invalid(
            "--inputs",
            format!(
                "the summaries have rows of `{}`, which is not among the inputs given; give                  the inputs the shards were given, as they were given",
                file.display()
            ),
        ));
    }
    groups.sort_by_key(|(file, _)| position[file]);
    Ok(())
}
