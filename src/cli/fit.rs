//! `musco fit`: Hill's constants from force-velocity CSV files (see `docs/fitting.md`).
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rayon::prelude::*;

use musco::error::fixed;
use musco::fit::report::series_json;
use musco::fit::series::{fit_table, SeriesOptions, SeriesReport};
use musco::fit::{FitOptions, OrthogonalScales, ResidualKind};
use musco::io::dataset::{read_force_velocity, ColumnSelection};
use musco::io::output::{self, OutputSet};
use musco::plot::{self, LinePlot, Series, Style};

/// Arguments of `musco fit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV files or directories of them (header row; `#` comment lines kept as provenance).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Velocity column (default: the one named velocity…).
    #[arg(long)]
    pub velocity_column: Option<String>,
    /// Force column (default: the one named force…).
    #[arg(long)]
    pub force_column: Option<String>,
    /// Fit each value of this column as its own series.
    #[arg(long)]
    pub series_column: Option<String>,
    /// Weights column (inverse variances).
    #[arg(long)]
    pub weights_column: Option<String>,
    /// Keep only rows with COLUMN=VALUE (repeatable).
    #[arg(long = "where", value_name = "COLUMN=VALUE", value_parser = parse_filter)]
    pub filters: Vec<(String, String)>,
    /// The file has shortening < 0.
    #[arg(long)]
    pub shortening_negative: bool,
    /// Hold F0 at this measured isometric force (data units).
    #[arg(long)]
    pub f0: Option<f64>,
    /// Which variable carries the error.
    #[arg(long, value_enum, default_value_t = ResidualKind::Force)]
    pub residuals: ResidualKind,
    /// Velocity scale for orthogonal residuals (default: the data's range).
    #[arg(long)]
    pub velocity_scale: Option<f64>,
    /// Force scale for orthogonal residuals (default: the data's range).
    #[arg(long)]
    pub force_scale: Option<f64>,
    /// Also fit the eccentric branch (plateau, slope) to the lengthening points.
    #[arg(long)]
    pub eccentric: bool,
    /// Bootstrap replicates for percentile intervals.
    #[arg(long, value_name = "N")]
    pub bootstrap: Option<usize>,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// One JSON object per series on stdout instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Write an SVG per series (data, fit, 95 % band, residuals) into DIR.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Write one CSV row per series to FILE.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Overwrite existing plot and summary files.
    #[arg(long)]
    pub force: bool,
    /// Levenberg–Marquardt iteration limit.
    #[arg(long, default_value_t = 500)]
    pub max_iterations: u64,
    /// `--shard`, `--resume` (which needs `--summary`).
    #[command(flatten)]
    pub batch: super::BatchArgs,
}

fn parse_filter(text: &str) -> Result<(String, String), String> {
    text.split_once('=')
        .map(|(c, v)| (c.to_string(), v.to_string()))
        .ok_or_else(|| format!("expected COLUMN=VALUE, got `{text}`"))
}

fn expand_inputs(files: &[PathBuf]) -> Vec<Result<PathBuf, musco::Error>> {
    let mut out = Vec::new();
    for path in files {
        if path.is_dir() {
            match std::fs::read_dir(path) {
                Ok(entries) => {
                    let mut csvs: Vec<PathBuf> = entries
                        .filter_map(|e| e.ok().map(|e| e.path()))
                        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
                        .collect();
                    csvs.sort();
                    if csvs.is_empty() {
                        out.push(Err(musco::Error::Io {
                            path: path.clone(),
                            source: std::io::Error::new(
                                std::io::ErrorKind::NotFound,
                                "no data files (*.csv) in this directory; name the files or a \
                                 directory that holds them",
                            ),
                        }));
                    }
                    out.extend(csvs.into_iter().map(Ok));
                }
                Err(source) => out.push(Err(musco::Error::Io {
                    path: path.clone(),
                    source,
                })),
            }
        } else {
            out.push(Ok(path.clone()));
        }
    }
    out
}

fn options(args: &Args) -> Result<SeriesOptions, musco::Error> {
    let orthogonal_scales = match (args.velocity_scale, args.force_scale) {
        (None, None) => None,
        (Some(velocity), Some(force)) => {
            musco::error::require_positive("--velocity-scale", velocity)?;
            musco::error::require_positive("--force-scale", force)?;
            Some(OrthogonalScales { velocity, force })
        }
        _ => {
            return Err(musco::Error::invalid(
                "--velocity-scale/--force-scale",
                "give both scales or neither",
            ))
        }
    };
    if let Some(f0) = args.f0 {
        musco::error::require_positive("--f0", f0)?;
    }
    if args.max_iterations == 0 {
        return Err(musco::Error::invalid(
            "--max-iterations",
            "must be at least 1, got 0",
        ));
    }
    Ok(SeriesOptions {
        fit: FitOptions {
            residuals: args.residuals,
            fixed_f0: args.f0,
            start: None,
            orthogonal_scales,
            max_iterations: args.max_iterations,
        },
        shortening_negative: args.shortening_negative,
        eccentric: args.eccentric,
        bootstrap: args.bootstrap.map(|n| (n, args.seed)),
    })
}

/// Runs `musco fit`.
pub fn run(args: Args) -> ExitCode {
    let series_options = match options(&args) {
        Ok(o) => o,
        Err(e) => {
            super::report_error(&e);
            return super::exit_code(&e);
        }
    };
    let selection = ColumnSelection {
        velocity: args.velocity_column.clone(),
        force: args.force_column.clone(),
        weights: args.weights_column.clone(),
        series: args.series_column.clone(),
        filters: args.filters.clone(),
    };
    let all_inputs = expand_inputs(&args.files);
    let batch: Vec<PathBuf> = all_inputs.iter().flatten().cloned().collect();
    let inputs = select_inputs(&args, all_inputs);
    // What the summary holds before any fit (see `write_outputs`).
    let summary_state = args.summary.as_deref().map(output::FileState::of);
    if let Err(e) = check_outputs(&args, &batch, &inputs) {
        super::report_error(&e);
        return super::exit_code(&e);
    }
    if let Some(code) = resume(&args, &inputs, &selection) {
        return code;
    }
    let progress = (std::io::stderr().is_terminal() && inputs.len() > 1)
        .then(|| indicatif::ProgressBar::new(inputs.len() as u64));
    let results: Vec<Result<Vec<SeriesReport>, musco::Error>> = inputs
        .into_par_iter()
        .map(|input| {
            let result = input
                .and_then(|path| read_force_velocity(&path, &selection))
                .map(|table| fit_table(&table, &series_options));
            if let Some(bar) = &progress {
                bar.inc(1);
            }
            result
        })
        .collect();
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }

    let mut bad_input = false;
    let mut not_solved = false;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut reports = Vec::new();
    for result in results {
        match result {
            Err(e) => {
                super::report_error(&e);
                bad_input |= e.is_bad_input();
                not_solved |= !e.is_bad_input();
            }
            Ok(series) => reports.extend(series),
        }
    }
    for report in &reports {
        if report.failed() {
            bad_input |= report.bad_input;
            not_solved |= !report.bad_input;
            if let Err(reason) = &report.fit {
                eprintln!("error: {reason}");
            }
            if let Some(Err(reason)) = &report.eccentric {
                eprintln!("error: {reason}");
            }
        }
        if let Ok(fit) = &report.fit {
            not_solved |= !fit.termination.converged();
        }
        let text = if args.json {
            format!("{}\n", series_json(report))
        } else if report.failed() {
            continue;
        } else {
            text_report(report, args.residuals)
        };
        let _ = out.write_all(text.as_bytes());
    }
    let _ = out.flush();

    if let Err(e) = write_outputs(&args, &reports, summary_state) {
        super::report_error(&e);
        return super::exit_code(&e);
    }
    if bad_input {
        ExitCode::from(super::EXIT_BAD_INPUT)
    } else if not_solved {
        ExitCode::from(super::EXIT_NOT_SOLVED)
    } else {
        ExitCode::SUCCESS
    }
}

/// This run's part of the inputs (`--shard`): a directory that cannot be read or holds no
/// data file stays in every shard, so that each reports it.
fn select_inputs(
    args: &Args,
    inputs: Vec<Result<PathBuf, musco::Error>>,
) -> Vec<Result<PathBuf, musco::Error>> {
    let total = inputs.iter().filter(|i| i.is_ok()).count();
    let mut position = 0;
    let selected: Vec<_> = inputs
        .into_iter()
        .filter(|input| {
            input.is_err() || {
                position += 1;
                args.batch.selects(position - 1)
            }
        })
        .collect();
    let count = selected.iter().filter(|i| i.is_ok()).count();
    args.batch.announce("fit", total, count);
    selected
}

/// `--resume`: when the run's summary and figures are complete (its rows are those of this
/// run's inputs, in order, but for inputs that cannot be read, which are reported again),
/// says so and returns the exit status: 0, or 1 when an input cannot be read or a row
/// records a failed fit (nearly always bad input, such as too few points; the summary does
/// not say which). `None` to run.
fn resume(
    args: &Args,
    inputs: &[Result<PathBuf, musco::Error>],
    selection: &ColumnSelection,
) -> Option<ExitCode> {
    if !args.batch.resume {
        return None;
    }
    let Some(summary) = &args.summary else {
        let error = musco::Error::invalid(
            "--resume",
            "musco fit records what is done in its --summary file: give --summary FILE.csv \
             (one per shard)",
        );
        super::report_error(&error);
        return Some(super::exit_code(&error));
    };
    let fitted = args
        .batch
        .fitted_inputs(summary, args.plot.as_deref(), figure_name)?;
    let mut listed = fitted.iter().peekable();
    let mut unreadable = Vec::new();
    for input in inputs {
        let Ok(path) = input else { return None };
        if listed
            .peek()
            .is_some_and(|f| **f == path.display().to_string())
        {
            listed.next();
        } else {
            // Not in the summary: done only if it still cannot be read.
            unreadable.push(read_force_velocity(path, selection).err()?);
        }
    }
    if listed.next().is_some() {
        return None;
    }
    eprintln!(
        "musco fit: {} lists every input of this run and its figures are in place: nothing to \
         do (--resume)",
        summary.display()
    );
    for error in &unreadable {
        super::report_error(error);
    }
    let failed = csv::Reader::from_path(summary)
        .map(|mut r| {
            r.records()
                .any(|row| row.map_or(true, |row| !row.get(16).unwrap_or_default().is_empty()))
        })
        .unwrap_or(true);
    Some(if failed || !unreadable.is_empty() {
        ExitCode::from(super::EXIT_BAD_INPUT)
    } else {
        ExitCode::SUCCESS
    })
}

/// The output paths that can be checked before any fit: `--plot` is a directory (or missing)
/// where no two inputs of the `batch` would write the same figure, `--summary` may be written
/// (for this run's `inputs`).
fn check_outputs(
    args: &Args,
    batch: &[PathBuf],
    inputs: &[Result<PathBuf, musco::Error>],
) -> Result<(), musco::Error> {
    if let Some(dir) = &args.plot {
        output::check_directory(dir)?;
        let mut stems: Vec<(String, &Path)> = Vec::new();
        // The whole batch, not only this shard: two shards would write the same figure.
        for path in batch {
            let stem = clean_stem(path);
            if let Some((_, earlier)) = stems.iter().find(|(s, _)| *s == stem) {
                return Err(musco::Error::Io {
                    path: path.clone(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        format!(
                            "has the file name of {}: both would write figures named {stem}*.svg \
                             into {}; rename one of them or fit them separately",
                            earlier.display(),
                            dir.display()
                        ),
                    ),
                });
            }
            stems.push((stem, path));
        }
    }
    if let Some(file) = &args.summary {
        output::check_file(file, args.force)?;
        let files: Vec<PathBuf> = inputs.iter().flatten().cloned().collect();
        args.batch.check_summary(file, &files, args.force)?;
    }
    Ok(())
}

/// The figures and the summary, committed as one set; the summary only if it still holds what
/// `summary_state` recorded when the run began (another run given the same path, e.g. another
/// shard, did not write it meanwhile).
fn write_outputs(
    args: &Args,
    reports: &[SeriesReport],
    summary_state: Option<output::FileState>,
) -> Result<(), musco::Error> {
    let summary = args
        .summary
        .as_deref()
        .map(output::split_file_path)
        .transpose()?;
    let Some(directory) = args
        .plot
        .clone()
        .or_else(|| summary.as_ref().map(|(d, _)| d.clone()))
    else {
        return Ok(());
    };
    let mut set = OutputSet::new(&directory, args.force)?;
    if let Some(dir) = &args.plot {
        for report in reports.iter().filter(|r| r.fit.is_ok()) {
            set.stage_in(dir, &plot_file_name(report), fit_plot(report).as_bytes())?;
        }
    }
    if let Some((dir, name)) = &summary {
        set.stage_in(dir, name, summary_csv(reports).as_bytes())?;
        if let Some(state) = summary_state {
            set.unchanged_since(&dir.join(name), state);
        }
    }
    set.commit()?;
    Ok(())
}

/// A name made of letters, digits, `-` and `.` (anything else becomes `_`).
fn clean(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The cleaned file stem of an input, which starts its figures' names.
fn clean_stem(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "data".into());
    clean(&stem)
}

fn plot_file_name(report: &SeriesReport) -> String {
    figure_name(&report.file, report.series.as_deref())
}

/// The figure of series `series` (or of the whole file) of input `file`.
fn figure_name(file: &Path, series: Option<&str>) -> String {
    let stem = clean_stem(file);
    match series {
        Some(s) => format!("{stem}_{}.svg", clean(s)),
        None => format!("{stem}.svg"),
    }
}

fn unit_suffix(unit: &Option<String>) -> String {
    unit.as_ref().map(|u| format!(" ({u})")).unwrap_or_default()
}

/// Data, fitted curve with 95 % band, and residuals of one series.
fn fit_plot(report: &SeriesReport) -> String {
    let Ok(fit) = &report.fit else {
        return String::new();
    };
    let hill = fit.constants;
    let v_max = report.velocity.iter().copied().fold(0.0, f64::max);
    let v_min = report
        .eccentric_velocity
        .iter()
        .copied()
        .fold(0.0, f64::min);
    let curve_v: Vec<f64> = (0..=200).map(|i| v_max * 1.05 * i as f64 / 200.0).collect();
    let t95 = musco::fit::stats::student_t_975(fit.identifiability.degrees_of_freedom);
    let curve_f: Vec<f64> = curve_v.iter().map(|&v| hill.force(v)).collect();
    let half: Vec<f64> = curve_v
        .iter()
        .map(|&v| t95 * fit.force_standard_error(v))
        .collect();
    let lower: Vec<f64> = curve_f.iter().zip(&half).map(|(f, h)| f - h).collect();
    let upper: Vec<f64> = curve_f.iter().zip(&half).map(|(f, h)| f + h).collect();
    let mut series = vec![
        Series {
            name: "95 % band".into(),
            x: curve_v.clone(),
            y: lower,
            style: Style::Band {
                upper,
                color: "#1f77b4".into(),
                opacity: 0.2,
            },
        },
        Series {
            name: "Hill fit".into(),
            x: curve_v,
            y: curve_f,
            style: Style::line("#1f77b4"),
        },
        Series {
            name: "shortening data".into(),
            x: report.velocity.clone(),
            y: report.force.clone(),
            style: Style::points("black"),
        },
    ];
    if !report.eccentric_velocity.is_empty() {
        series.push(Series {
            name: "lengthening data (not in the fit)".into(),
            x: report.eccentric_velocity.clone(),
            y: report.eccentric_force.clone(),
            style: Style::points("#d62728"),
        });
        if let Some(Ok(ecc)) = &report.eccentric {
            let ev: Vec<f64> = (0..=100).map(|i| v_min * 1.05 * i as f64 / 100.0).collect();
            let (p1, k) = (ecc.plateau.value - 1.0, ecc.slope.value);
            let ef = ev
                .iter()
                .map(|&v| ecc.f0 * (1.0 + p1 - p1 / (1.0 - k * v / p1)))
                .collect();
            series.push(Series {
                name: "eccentric branch".into(),
                x: ev,
                y: ef,
                style: Style::line("#d62728"),
            });
        }
    }
    let (vu, fu) = (
        unit_suffix(&report.velocity_unit),
        unit_suffix(&report.force_unit),
    );
    let residuals: Vec<f64> = report
        .velocity
        .iter()
        .zip(&report.force)
        .map(|(&v, &f)| f - hill.force(v))
        .collect();
    let panels = [
        LinePlot {
            title: format!(
                "{}: a = {}, b = {}, F0 = {} ({} residuals)",
                report.label(),
                fixed(hill.a, 5),
                fixed(hill.b, 5),
                fixed(hill.f0, 5),
                fit.residuals.name()
            ),
            x_label: format!("shortening velocity{vu}"),
            y_label: format!("force{fu}"),
            series,
        },
        LinePlot {
            title: "force residuals (data − fit)".into(),
            x_label: format!("shortening velocity{vu}"),
            y_label: format!("residual{fu}"),
            series: vec![
                Series {
                    name: String::new(),
                    x: vec![0.0, v_max * 1.05],
                    y: vec![0.0, 0.0],
                    style: Style::Line {
                        color: "#888".into(),
                        width: 1.0,
                        dashed: true,
                    },
                },
                Series {
                    name: String::new(),
                    x: report.velocity.clone(),
                    y: residuals,
                    style: Style::points("black"),
                },
            ],
        },
    ];
    plot::stack(&panels, 760.0, 380.0)
}

fn text_report(report: &SeriesReport, residuals: ResidualKind) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let (vu, fu) = (
        report.velocity_unit.clone().unwrap_or_default(),
        report.force_unit.clone().unwrap_or_default(),
    );
    let _ = writeln!(s, "{}", report.label());
    if let Ok(fit) = &report.fit {
        let _ = writeln!(
            s,
            "  {} residuals, n = {} shortening points{}",
            residuals.name(),
            fit.n,
            if fit.fixed_f0 { ", F0 fixed" } else { "" }
        );
        let row = |s: &mut String, name: &str, value: f64, se: f64, ci: [f64; 2], unit: &str| {
            let _ = writeln!(
                s,
                "  {name:<12} = {:>12} ± {:<10}  95 % CI [{}, {}] {unit}",
                fixed(value, 6),
                fixed(se, 4),
                fixed(ci[0], 6),
                fixed(ci[1], 6)
            );
        };
        let c = fit.constants;
        row(&mut s, "a", c.a, fit.standard_errors[0], fit.ci95[0], &fu);
        row(&mut s, "b", c.b, fit.standard_errors[1], fit.ci95[1], &vu);
        row(&mut s, "F0", c.f0, fit.standard_errors[2], fit.ci95[2], &fu);
        row(
            &mut s,
            "c = F0/a",
            fit.c.value,
            fit.c.standard_error,
            fit.c.ci95,
            "",
        );
        row(
            &mut s,
            "v0 = b·F0/a",
            fit.v0.value,
            fit.v0.standard_error,
            fit.v0.ci95,
            &vu,
        );
        row(
            &mut s,
            "a/F0",
            fit.curvature.value,
            fit.curvature.standard_error,
            fit.curvature.ci95,
            "",
        );
        let _ = writeln!(s, "  correlation      a        b        F0");
        for (i, name) in ["a", "b", "F0"].iter().enumerate() {
            let r = fit.correlation[i];
            let _ = writeln!(
                s,
                "    {name:<10} {:>8.4} {:>8.4} {:>8.4}",
                r[0], r[1], r[2]
            );
        }
        let _ = writeln!(
            s,
            "  RMSE {} {}, R² {:.5}, {} iterations ({})",
            fixed(fit.rmse, 6),
            if residuals == ResidualKind::Velocity {
                &vu
            } else {
                &fu
            },
            fit.r2,
            fit.iterations,
            fit.termination.describe()
        );
        let _ = writeln!(
            s,
            "  identifiable: {}",
            if fit.identifiability.identifiable() {
                "yes"
            } else {
                "no"
            }
        );
    }
    if let Some(b) = &report.bootstrap {
        let _ = writeln!(
            s,
            "  bootstrap ({} of {} resamples, seed {}): a [{}, {}], b [{}, {}], F0 [{}, {}], v0 [{}, {}]",
            b.successful,
            b.replicates,
            b.seed,
            fixed(b.ci95[0][0], 6),
            fixed(b.ci95[0][1], 6),
            fixed(b.ci95[1][0], 6),
            fixed(b.ci95[1][1], 6),
            fixed(b.ci95[2][0], 6),
            fixed(b.ci95[2][1], 6),
            fixed(b.v0_ci95[0], 6),
            fixed(b.v0_ci95[1], 6)
        );
    }
    match &report.eccentric {
        Some(Ok(e)) => {
            let _ = writeln!(
                s,
                "  eccentric branch ({} points): plateau {} ± {} F0, slope k {} ± {} per {vu}{}",
                e.n,
                fixed(e.plateau.value, 4),
                fixed(e.plateau.standard_error, 4),
                fixed(e.slope.value, 5),
                fixed(e.slope.standard_error, 5),
                e.branch
                    .map(|b| format!(", slope_factor {}", fixed(b.slope_factor, 4)))
                    .unwrap_or_default()
            );
        }
        Some(Err(reason)) => {
            let _ = writeln!(s, "  eccentric fit failed: {reason}");
        }
        None => {}
    }
    for w in &report.warnings {
        let _ = writeln!(s, "  warning: {w}");
    }
    s
}

fn summary_csv(reports: &[SeriesReport]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "file,series,residuals,n,a,b,f0,se_a,se_b,se_f0,c,v0,rmse,r2,iterations,identifiable,error\n",
    );
    let quote = |t: &str| {
        if t.contains([',', '"', '\n']) {
            format!("\"{}\"", t.replace('"', "\"\""))
        } else {
            t.to_string()
        }
    };
    for r in reports {
        let head = format!(
            "{},{}",
            quote(&r.file.display().to_string()),
            quote(r.series.as_deref().unwrap_or(""))
        );
        match &r.fit {
            Ok(f) => {
                let c = f.constants;
                // No NaN in the table: a value that does not exist (a standard error without
                // degrees of freedom) is an empty field.
                let num = |x: f64| {
                    if x.is_finite() {
                        format!("{x:e}")
                    } else {
                        String::new()
                    }
                };
                let values = [
                    c.a,
                    c.b,
                    c.f0,
                    f.standard_errors[0],
                    f.standard_errors[1],
                    f.standard_errors[2],
                    f.c.value,
                    f.v0.value,
                    f.rmse,
                    f.r2,
                ]
                .map(num)
                .join(",");
                let _ = writeln!(
                    s,
                    "{head},{},{},{values},{},{},",
                    f.residuals.name(),
                    f.n,
                    f.iterations,
                    f.identifiability.identifiable()
                );
            }
            Err(reason) => {
                // The 13 columns from `residuals` to `iterations` are empty.
                let _ = writeln!(s, "{head},{}false,{}", ",".repeat(13), quote(reason));
            }
        }
    }
    s
}
