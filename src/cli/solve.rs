//! `musco solve`: minimal-effort excitations by direct collocation, for one problem file or a
//! batch (files and directories of `*.toml`), solved in parallel. A convex problem (rigid
//! tendons, linear activation, prescribed motion) is one conic program on Clarabel; a
//! nonlinear one (elastic tendons, De Groote or asymmetric Winters–Stark activation) and a
//! predictive one (a `[skeleton]` table: the motion is unknown) go to the interior point and
//! sequential convex programming of `musco::ocp::backend::scp`. `musco::ocp::solve` chooses.
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::cli::{report_error, BatchArgs, Resumed, WorkArgs, EXIT_BAD_INPUT, EXIT_NOT_SOLVED};
use musco::error::{Error, Result};
use musco::io::output::{self, OutputSet};
use musco::io::problem_file::line_of_key;
use musco::ocp::observer::{Event, Observer, Restart};
use musco::ocp::problem::{load_with_limits, Override, Problem};
use musco::ocp::{self, report, Solution, SolveStatus};

/// Arguments of `musco solve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem files (TOML, see docs/problem-format.md) or directories of them.
    #[arg(required = true)]
    pub problems: Vec<PathBuf>,
    /// Output directory for `<name>_solution.csv`, `<name>_solution.sto`,
    /// `<name>_summary.json` (a batch writes each problem into `DIR/<name>/`).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout (an array for a batch).
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
    /// Show the iterations of the nonlinear solvers (interior point, sequential convex
    /// programming) on stderr (without it, a single problem on a terminal shows a spinner
    /// with the latest iteration).
    #[arg(long)]
    pub verbose: bool,
    /// Override a value of every problem file, e.g. `--set mesh.intervals=400` or
    /// `--set muscles.biceps_long.model.max_isometric_force=700` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Write one row per problem to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub summary: Option<PathBuf>,
    /// Write `<name>_solution.svg` (excitation, activation and force per muscle, the moment
    /// balance) for every solved muscle-redundancy problem into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// The work budget.
    #[command(flatten)]
    pub work: WorkArgs,
    /// `--shard`, `--resume`.
    #[command(flatten)]
    pub batch: BatchArgs,
}

/// The outcome of one problem of a batch.
enum Outcome {
    /// Bad input, or a computation that failed: the error says which.
    Failed(Error),
    /// A solution (solved or not: its status says).
    Ran(Box<Solution>),
    /// Complete outputs of an earlier run (`--resume`).
    Resumed(Box<Resumed>),
}

/// One row of the `--summary` CSV.
const SUMMARY_HEADER: [&str; 12] = [
    "file",
    "name",
    "status",
    "objective",
    "iterations",
    "solve_time_s",
    "assembly_time_s",
    "scheme",
    "mesh_intervals",
    "max_defect",
    "max_moment_error_Nm",
    "diagnosis",
];

/// Runs `musco solve`.
pub fn run(args: Args) -> ExitCode {
    let overrides: Result<Vec<Override>> =
        args.overrides.iter().map(|o| Override::parse(o)).collect();
    let prepared = overrides.and_then(|overrides| {
        let files = problem_files(&args.problems)?;
        check_output_paths(&args)?;
        Ok((overrides, files, args.work.limits()?))
    });
    // What the summary holds before anything is solved: another run (a shard given the same
    // --summary) writing it meanwhile is refused at the end, not silently replaced.
    let summary_state = args.summary.as_deref().map(output::FileState::of);
    let (overrides, all_files, limits) = match prepared {
        Ok(prepared) => prepared,
        Err(error) => {
            report_error(&error);
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    // Whether this is a batch depends on the whole batch, not on this shard of it.
    let batch = all_files.len() > 1 || args.problems.iter().any(|p| p.is_dir());
    let files = args.batch.select(&all_files);
    args.batch.announce("solve", all_files.len(), files.len());
    let loaded: Vec<Result<Problem>> = files
        .iter()
        .map(|file| load_with_limits(file, &overrides, limits))
        .collect();
    // A shard checks the names of the whole batch: a clash with another shard's problem
    // would have both write (and replace) the same files.
    let mut own = loaded.iter();
    let names: Vec<Option<String>> = (0..all_files.len())
        .map(|i| {
            if args.batch.selects(i) {
                own.next()
                    .and_then(|p| p.as_ref().ok())
                    .map(|p| p.name.clone())
            } else {
                BatchArgs::problem_name(&all_files[i], &overrides)
            }
        })
        .collect();
    // Clashing names or outputs that may not be replaced: nothing is solved, nothing written.
    let conflicts = name_clashes(&all_files, &names, &overrides, batch)
        .into_iter()
        .chain(output_conflicts(&loaded, &args, batch))
        .chain(
            args.summary
                .as_deref()
                .and_then(|summary| args.batch.check_summary(summary, &files, args.force).err()),
        )
        .collect::<Vec<_>>();
    if !conflicts.is_empty() {
        for error in &conflicts {
            report_error(error);
        }
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let outcomes = solve_all(&files, loaded, &args, batch);

    let mut bad_input = false;
    let mut not_solved = false;
    let mut values = Vec::new();
    let mut rows = Vec::new();
    for (file, outcome) in files.iter().zip(&outcomes) {
        match outcome {
            Outcome::Failed(error) => {
                if error.is_bad_input() {
                    bad_input = true;
                } else {
                    not_solved = true;
                }
                report_error(error);
            }
            Outcome::Ran(solution) => {
                describe(solution);
                not_solved |= solution.status != SolveStatus::Solved;
                values.push(serde_json::to_value(solution.summary()).unwrap_or_default());
                rows.push(summary_row(file, solution));
            }
            Outcome::Resumed(done) => {
                let (name, status) = (&done.row[1], &done.row[2]);
                eprintln!(
                    "{name}: {status} by an earlier run, its outputs complete in {}: skipped \
                     (--resume)",
                    output_directory(&args, name, batch).display()
                );
                not_solved |= !done.solved;
                values.push(done.summary.clone());
                rows.push(done.row.clone());
            }
        }
    }
    if args.json {
        let json = if batch {
            serde_json::to_string_pretty(&values)
        } else {
            values
                .first()
                .map(serde_json::to_string_pretty)
                .unwrap_or_else(|| Ok(String::new()))
        };
        if let Ok(json) = json {
            // A closed pipe (e.g. `| head`) is not an error of the solve.
            let _ = writeln!(std::io::stdout(), "{json}");
        }
    }
    if let (Some(path), Some(state)) = (&args.summary, summary_state) {
        if let Err(error) = write_summary(path, &rows, args.force, state) {
            report_error(&error);
            bad_input = true;
        }
    }
    if bad_input {
        ExitCode::from(EXIT_BAD_INPUT)
    } else if not_solved {
        ExitCode::from(EXIT_NOT_SOLVED)
    } else {
        ExitCode::SUCCESS
    }
}

/// The files named, with every `*.toml` of a named directory (sorted); a directory without
/// any is an error.
fn problem_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let entries = std::fs::read_dir(path).map_err(|source| Error::Io {
                path: path.clone(),
                source,
            })?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                .collect();
            if found.is_empty() {
                return Err(Error::Io {
                    path: path.clone(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "no problem files (*.toml) in this directory; name the files or a \
                         directory that holds them",
                    ),
                });
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

/// The output paths that can be checked before anything runs: `--out` and `--plot` are
/// directories (or missing), `--summary` may be written.
fn check_output_paths(args: &Args) -> Result<()> {
    output::check_directory(&args.out)?;
    if let Some(plots) = &args.plot {
        output::check_directory(plots)?;
    }
    if let Some(summary) = &args.summary {
        output::check_file(summary, args.force)?;
    }
    Ok(())
}

/// The directory of a problem's outputs: `--out`, or `--out/<name>/` in a batch.
fn output_directory(args: &Args, name: &str, batch: bool) -> PathBuf {
    if batch {
        args.out.join(name)
    } else {
        args.out.clone()
    }
}

/// Problems of a batch with the same name (their outputs would overwrite each other): one
/// error per clash, naming both files and where each name comes from. `names` are the
/// problems' names (`None` for a file that failed to load).
fn name_clashes(
    files: &[PathBuf],
    names: &[Option<String>],
    overrides: &[Override],
    batch: bool,
) -> Vec<Error> {
    if !batch {
        return Vec::new();
    }
    // Where a problem's name comes from, to say what to change.
    let origin = |file: &Path| -> String {
        if let Some(set) = overrides.iter().find(|o| o.key == "name") {
            return format!("given by --set name={}", set.value);
        }
        let text = std::fs::read_to_string(file).unwrap_or_default();
        match line_of_key(&text, "name") {
            Some(line) => format!("line {line}, key `name`"),
            None => "no `name` key: named after the file".into(),
        }
    };
    let mut first: BTreeMap<&str, &Path> = BTreeMap::new();
    let mut clashes = Vec::new();
    for (file, name) in files.iter().zip(names) {
        let Some(name) = name else { continue };
        match first.get(name.as_str()) {
            Some(earlier) => clashes.push(Error::ProblemFile {
                path: file.clone(),
                message: format!(
                    "problem name `{}` ({}) is also the name of {} ({}); both would write \
                     their outputs into the same files: rename one",
                    name,
                    origin(file),
                    earlier.display(),
                    origin(earlier)
                ),
            }),
            None => {
                first.insert(name, file);
            }
        }
    }
    clashes
}

/// Output files of the problems that exist and may not be replaced (without `--force`, not
/// musco's unchanged earlier output), found before anything is solved.
fn output_conflicts(loaded: &[Result<Problem>], args: &Args, batch: bool) -> Vec<Error> {
    let mut conflicts = Vec::new();
    for problem in loaded.iter().flatten() {
        let name = &problem.name;
        let directory = output_directory(args, name, batch);
        let mut targets: Vec<PathBuf> = report::file_names(name)
            .iter()
            .map(|file| directory.join(file))
            .collect();
        if let Some(plots) = &args.plot {
            targets.push(plots.join(svg_name(name)));
        }
        let checks = std::iter::once(output::check_directory(&directory))
            .chain(targets.iter().map(|t| output::check_file(t, args.force)));
        conflicts.extend(checks.filter_map(Result::err));
    }
    conflicts
}

/// The `--plot` figure of a problem.
fn svg_name(name: &str) -> String {
    format!("{name}_solution.svg")
}

/// Solves every loaded problem, in parallel, and returns the outcomes in input order.
fn solve_all(
    files: &[PathBuf],
    loaded: Vec<Result<Problem>>,
    args: &Args,
    batch: bool,
) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let problems: Vec<Mutex<Option<Result<Problem>>>> =
        loaded.into_iter().map(|p| Mutex::new(Some(p))).collect();
    let results: Mutex<Vec<Option<Outcome>>> = Mutex::new((0..files.len()).map(|_| None).collect());
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(files.len())
        .max(1);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::SeqCst);
                let Some(file) = files.get(index) else { break };
                let problem = problems[index].lock().ok().and_then(|mut slot| slot.take());
                let outcome = match problem {
                    Some(Ok(problem)) => match resumed(file, &problem, args, batch) {
                        Some(done) => Outcome::Resumed(Box::new(done)),
                        None => solve_one(&problem, args, batch),
                    },
                    Some(Err(error)) => Outcome::Failed(error),
                    None => Outcome::Failed(Error::NoSolution("not run".into())),
                };
                let finished = done.fetch_add(1, Ordering::SeqCst) + 1;
                if batch {
                    eprintln!("[{finished}/{}] {}", files.len(), file.display());
                }
                if let Ok(mut results) = results.lock() {
                    results[index] = Some(outcome);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|o| o.unwrap_or_else(|| Outcome::Failed(Error::NoSolution("not run".into()))))
        .collect()
}

/// With `--resume`, the complete outputs of an earlier run of `problem`.
fn resumed(file: &Path, problem: &Problem, args: &Args, batch: bool) -> Option<Resumed> {
    let directory = output_directory(args, &problem.name, batch);
    args.batch
        .resumed_solution(file, &problem.name, &directory, args.plot.as_deref())
}

/// Solves one problem and commits its outputs as one set: the solution files and, with
/// `--plot`, its figure (in the plot directory), all or none.
fn solve_one(problem: &Problem, args: &Args, batch: bool) -> Outcome {
    let run = || -> Result<Solution> {
        let solution =
            ocp::solve_observed(problem, &mut Progress::new(args, batch, &problem.name))?;
        let mut outputs =
            OutputSet::new(&output_directory(args, &solution.name, batch), args.force)?;
        report::stage(&solution, &mut outputs)?;
        if let (Some(plots), SolveStatus::Solved) = (&args.plot, solution.status) {
            let svg = report::solution_svg(&solution);
            outputs.stage_in(plots, &svg_name(&solution.name), svg.as_bytes())?;
        }
        outputs.commit()?;
        Ok(solution)
    };
    match run() {
        Ok(solution) => Outcome::Ran(Box::new(solution)),
        Err(error) => Outcome::Failed(error),
    }
}

/// The solver's progress on stderr: with `--verbose` one line per SCP or interior-point
/// iteration, per switching decision and per ended attempt; without it, for a single problem
/// on a terminal, a spinner showing the latest of those lines (cleared when the solve ends), so
/// that a solve of a minute is seen to move; otherwise silent (batches print a line per
/// problem, scripts and logs get no control characters).
struct Progress {
    verbose: bool,
    spinner: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(args: &Args, batch: bool, name: &str) -> Self {
        let live = !args.verbose && !batch && std::io::stderr().is_terminal();
        Self::with_spinner(args.verbose, live.then(|| spinner(name)))
    }

    fn with_spinner(verbose: bool, spinner: Option<indicatif::ProgressBar>) -> Self {
        Self { verbose, spinner }
    }
}

/// A spinner on stderr with the elapsed time, ticking on its own (a conic program reports no
/// iterations while Clarabel runs), its line cut to the terminal's width.
fn spinner(name: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{spinner} {elapsed} {prefix}: {wide_msg}")
    {
        bar.set_style(style);
    }
    bar.set_prefix(name.to_string());
    bar.set_message("solving");
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.spinner {
            bar.finish_and_clear();
        }
    }
}

impl Observer for Progress {
    fn observe(&mut self, event: &Event<'_>) {
        match &self.spinner {
            Some(bar) => bar.set_message(progress_line(event)),
            None if self.verbose => eprintln!("{}", progress_line(event)),
            None => {}
        }
    }
}

/// The line `--verbose` prints for one solver event.
fn progress_line(event: &Event<'_>) -> String {
    match *event {
        Event::NewtonStep { iteration, record } => format!(
            "scp {iteration:3}: J = {:.10e}  |c| = {:.2e}  kkt = {:.2e}  Newton step",
            record.objective, record.infeasibility, record.stationarity,
        ),
        Event::InteriorPointStep {
            iteration,
            record,
            barrier,
            step,
            regularization,
        } => format!(
            "ipm {iteration:3}: J = {:.10e}  |c| = {:.2e}  kkt = {:.2e}  mu = {barrier:.1e}  \
             alpha = {step:.2e}{}",
            record.objective,
            record.infeasibility,
            record.stationarity,
            if regularization > 0.0 {
                format!("  delta_w = {regularization:.1e}")
            } else {
                String::new()
            }
        ),
        Event::Subproblem {
            iteration,
            record,
            trial,
        } => format!(
            "scp {iteration:3}: J = {:.10e}  |c| = {:.2e}  kkt = {:.2e}  r = {:.2e}  ratio = {:.3}  qp it {}{}",
            trial.objective,
            trial.infeasibility,
            record.stationarity,
            record.trust_radius,
            trial.ratio,
            record.qp_iterations,
            if trial.elastic { " (elastic)" } else { "" }
        ),
        Event::SecondOrderCorrection {
            iteration,
            ratio,
            corrected_ratio,
        } => format!(
            "scp {iteration:3}: second-order correction: ratio {ratio:.3} → {corrected_ratio:.3}"
        ),
        Event::SwitchCrossed { iteration, points } => {
            format!("scp {iteration:3}: {points} points cross the activation switch")
        }
        Event::BranchesAdopted { iteration, points } => {
            format!("scp {iteration:3}: {points} points take the branch they are on")
        }
        Event::AttemptEnded {
            status,
            objective,
            infeasibility,
            next,
        } => format!(
            "ipm attempt ended {} at J = {objective:.10e}, |c| = {infeasibility:.2e}: {}",
            status.name(),
            match next {
                Restart::FromIterate { barrier } => {
                    format!("starting again from its iterate, mu = {barrier:.1e}")
                }
                Restart::FromGuess { barrier } => {
                    format!("starting again from the guess, mu = {barrier:.1e}")
                }
                Restart::TrustRegion => "the trust-region SCP starts from the guess".into(),
                Restart::TrustRegionFromIterate => {
                    "the trust-region SCP starts from its iterate".into()
                }
            }
        ),
    }
}

/// One line on stderr per problem (a free final time first), then its warnings and diagnosis.
fn describe(solution: &Solution) {
    let name = &solution.name;
    if solution.final_time.free {
        eprintln!(
            "{name}: free final time T = {:.6} s chosen from {} problems (total objective {:.10e})",
            solution.final_time.value,
            solution.final_time.evaluations,
            solution.final_time.total_objective
        );
    }
    let time = solution.solve_time + solution.assembly_time;
    let moment = if solution.has_moment_balance() {
        format!(", max moment error {:.1e} N·m", solution.max_moment_error)
    } else {
        String::new()
    };
    let iterations = match (
        solution.scp_iterations(),
        solution.interior_point_iterations(),
    ) {
        (Some(all), Some(interior)) if interior == all => {
            Some(format!("{interior} interior-point iterations"))
        }
        (Some(all), Some(0)) => Some(format!("{all} SCP iterations")),
        (Some(all), Some(interior)) => Some(format!(
            "{} SCP iterations after {interior} interior-point ones",
            all - interior
        )),
        _ => None,
    };
    match (iterations, solution.kkt_residual) {
        (Some(iterations), Some(kkt)) => eprintln!(
            "{name}: {} (objective {:.10e}, {iterations}, {time:.3} s; max defect \
             {:.1e}, KKT residual {kkt:.1e}{moment})",
            solution.status.name(),
            solution.objective,
            solution.max_defect,
        ),
        _ if solution.status == SolveStatus::Solved => eprintln!(
            "{name}: solved (objective {:.6e}, {} iterations, {time:.3} s; max defect {:.1e}{moment})",
            solution.objective, solution.iterations, solution.max_defect,
        ),
        _ => eprintln!(
            "{name}: {} after {} iterations",
            solution.status.name(),
            solution.iterations
        ),
    }
    for warning in &solution.warnings {
        eprintln!("{name}: warning: {warning}");
    }
    if let Some(diagnosis) = &solution.diagnosis {
        eprintln!("{name}: infeasible: {diagnosis}");
    }
}

/// The `--summary` row of a problem (no moment error for a skeleton).
fn summary_row(file: &Path, s: &Solution) -> [String; 12] {
    [
        file.display().to_string(),
        s.name.clone(),
        s.status.name().to_string(),
        report::format_csv(s.objective),
        s.iterations.to_string(),
        report::format_csv(s.solve_time),
        report::format_csv(s.assembly_time),
        s.scheme.name().to_string(),
        s.intervals.to_string(),
        report::format_csv(s.max_defect),
        if s.has_moment_balance() {
            report::format_csv(s.max_moment_error)
        } else {
            String::new()
        },
        s.diagnosis.clone().unwrap_or_default(),
    ]
}

/// The batch summary: one CSV row per problem that ran, if `path` still holds what `state`
/// recorded.
fn write_summary(
    path: &Path,
    rows: &[[String; 12]],
    force: bool,
    state: output::FileState,
) -> Result<()> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let csv_error = |e: csv::Error| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    };
    writer.write_record(SUMMARY_HEADER).map_err(csv_error)?;
    for row in rows {
        writer.write_record(row).map_err(csv_error)?;
    }
    let bytes = writer.into_inner().map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })?;
    let (directory, name) = output::split_file_path(path)?;
    let mut outputs = OutputSet::new(&directory, force)?;
    outputs.stage(&name, &bytes)?;
    outputs.unchanged_since(&directory.join(&name), state);
    outputs.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use musco::ocp::observer::{IterationKind, ScpIteration};

    fn step(objective: f64) -> ScpIteration {
        ScpIteration {
            merit: objective,
            objective,
            infeasibility: 1e-6,
            stationarity: 2e-4,
            trust_radius: 0.0,
            accepted: true,
            qp_iterations: 0,
            kind: IterationKind::InteriorPoint,
        }
    }

    /// Without `--verbose` on a terminal the spinner shows the latest iteration's line, the
    /// one `--verbose` would print.
    #[test]
    fn the_spinner_shows_the_latest_iteration() {
        let bar = indicatif::ProgressBar::hidden();
        let mut progress = Progress::with_spinner(false, Some(bar.clone()));
        for (iteration, objective) in [(0, 2.5), (1, 1.25)] {
            let record = step(objective);
            progress.observe(&Event::InteriorPointStep {
                iteration,
                record: &record,
                barrier: 1e-9,
                step: 0.5,
                regularization: 0.0,
            });
        }
        assert_eq!(
            bar.message(),
            "ipm   1: J = 1.2500000000e0  |c| = 1.00e-6  kkt = 2.00e-4  mu = 1.0e-9  alpha = 5.00e-1"
        );
        drop(progress);
        assert!(bar.is_finished());
    }
}
