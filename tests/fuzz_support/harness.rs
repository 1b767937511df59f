//! Running one fuzz target: cases generated from (seed, target, case number), each written to
//! the target's work directory and executed on its own thread inside `catch_unwind` with the
//! panic message recorded, under a per-case CPU-time limit and a process memory limit; a panic, a
//! failed check or an overrun writes the reproducer to `target/fuzz-failures/` and fails.
//!
//! Budgets (see `docs/fuzzing.md`): by default (CI) seed [`CI_SEED`], at most
//! [`CI_CASES`] cases and [`CI_SECONDS`] per target; `MUSCO_FUZZ_SECONDS=<s>` runs each target
//! for `s` seconds with a seed from `MUSCO_FUZZ_SEED` or the clock; `MUSCO_FUZZ_CASE=<n>` (with
//! the seed of the failure) replays one case.

use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Once, OnceLock};
use std::time::{Duration, Instant};

use super::rng::Rng;

/// The CI seed: CI runs the same cases every time.
pub const CI_SEED: u64 = 14;
/// Most cases per target in CI.
pub const CI_CASES: u64 = 1_000;
/// Most seconds per target in CI (the case count is reached first on an idle machine).
pub const CI_SECONDS: f64 = 3.0;
/// The most CPU time a case's thread may use, in either mode (the slowest accepted cases,
/// capped solves of an infeasible compliant elbow, take about 12 s). CPU rather than wall time,
/// because the machine may be shared and the targets run in parallel.
pub const CASE_LIMIT: Duration = Duration::from_secs(30);
/// The most wall time a case may take (a backstop for a case that waits rather than computes,
/// or where the thread's CPU time cannot be read).
pub const CASE_WALL_LIMIT: Duration = Duration::from_secs(600);
/// The largest resident size of the test process (Linux `VmHWM`) allowed after a case.
pub const MEMORY_LIMIT_BYTES: u64 = 2 << 30;

/// Inputs of one case: the first file is the mutated input itself, the others what it refers
/// to (a table next to a problem file); `options` are what the entry point is called with
/// besides the files (fit options); `what` says how the case was made.
#[derive(Clone)]
pub struct Case<P = ()> {
    /// (file name, contents), written into the work directory.
    pub files: Vec<(String, Vec<u8>)>,
    /// The call's other arguments.
    pub options: P,
    /// The mutations and options, for the report.
    pub what: Vec<String>,
}

/// How a case ended, when it did not fail.
pub enum Outcome {
    /// Accepted, and the result passed its checks.
    Accepted,
    /// Refused with an error (its message, non-empty).
    Refused(String),
    /// Not run: larger than the target's stated size.
    Skipped,
}

/// A panic the fuzzer found in another engineer's area and reported, keyed by target and a
/// piece of its message; it is counted, not failed on. Listed in [`super::KNOWN_PANICS`].
pub struct KnownPanic {
    /// The target that finds it.
    pub target: &'static str,
    /// A substring of the panic message (with its location).
    pub message: &'static str,
    /// The reproducer, as reported.
    pub reproducer: &'static str,
}

/// One fuzz target.
pub struct Target<P = ()> {
    /// Its name (the test's).
    pub name: &'static str,
    /// Makes a case.
    pub generate: fn(&mut Rng) -> Case<P>,
    /// Runs a case on the files written into the directory: `Err` is a failed check.
    pub execute: fn(&Path, &Case<P>) -> Result<Outcome, String>,
}

thread_local! {
    /// The message of the last panic on this thread, when it is a case thread.
    static PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

const CASE_THREAD: &str = "fuzz-case";

/// Records (and silences) panics on case threads; other panics print as usual.
fn install_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if std::thread::current().name() == Some(CASE_THREAD) {
                let message = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(non-string panic payload)".into());
                let at = info
                    .location()
                    .map(|l| format!("{}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                PANIC.with(|p| *p.borrow_mut() = Some(format!("{message} at {at}")));
            } else {
                default(info);
            }
        }));
    });
}

fn env_u64(name: &str) -> Option<u64> {
    let text = std::env::var(name).ok()?;
    Some(
        text.trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={text}: expected a whole number")),
    )
}

/// The process's peak resident size in bytes (Linux), or 0 where unknown.
fn peak_resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("CARGO_TARGET_TMPDIR is target/tmp")
        .to_path_buf()
}

/// Writes the case's files as `target/fuzz-failures/<target>-<seed>-<case>.txt` (the input)
/// and `…-<case>.<name>` (what it refers to); returns the input's path.
fn write_reproducer<P>(target: &str, seed: u64, number: u64, case: &Case<P>) -> PathBuf {
    let dir = target_dir().join("fuzz-failures");
    std::fs::create_dir_all(&dir).expect("create target/fuzz-failures");
    let stem = format!("{target}-{seed}-{number}");
    let main = dir.join(format!("{stem}.txt"));
    for (i, (name, bytes)) in case.files.iter().enumerate() {
        let path = if i == 0 {
            main.clone()
        } else {
            dir.join(format!("{stem}.{name}"))
        };
        std::fs::write(&path, bytes).expect("write the reproducer");
    }
    main
}

/// CPU time (user + system) of thread `tid` of this process (Linux `/proc`, in USER_HZ = 100
/// ticks per second), or `None` where it cannot be read.
fn thread_cpu_time(tid: &str) -> Option<Duration> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?;
    // Fields after the command name in parentheses: state is the 3rd, utime the 14th.
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

/// Runs one case on a case thread; `Err` says which limit it overran (the thread is left to
/// finish on its own: the test fails at once).
fn run_case<P: Send + 'static>(
    target: &Target<P>,
    dir: &Path,
    case: Case<P>,
) -> Result<Result<Outcome, String>, String> {
    let (send, receive) = mpsc::channel();
    let (send_tid, receive_tid) = mpsc::channel();
    let execute = target.execute;
    let dir = dir.to_path_buf();
    std::thread::Builder::new()
        .name(CASE_THREAD.into())
        .spawn(move || {
            let tid = std::fs::read_link("/proc/thread-self")
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
            let _ = send_tid.send(tid);
            for (name, bytes) in &case.files {
                std::fs::write(dir.join(name), bytes).expect("write the case's input");
            }
            let result = catch_unwind(AssertUnwindSafe(|| execute(&dir, &case)));
            let result = result.map_err(|_| {
                let message = PANIC.with(|p| p.borrow_mut().take());
                format!("panic: {}", message.unwrap_or_default())
            });
            let _ = send.send(result.and_then(|r| r));
        })
        .expect("spawn a case thread");
    let tid = receive_tid.recv().ok().flatten();
    let start = Instant::now();
    loop {
        match receive.recv_timeout(Duration::from_millis(250)) {
            Ok(result) => return Ok(result),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err("the case thread ended without a result".into())
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        let cpu = tid.as_deref().and_then(thread_cpu_time);
        if cpu.is_some_and(|t| t > CASE_LIMIT) {
            return Err(format!("used more than {CASE_LIMIT:?} of CPU time"));
        }
        if start.elapsed() > CASE_WALL_LIMIT {
            return Err(format!("took longer than {CASE_WALL_LIMIT:?}"));
        }
    }
}

/// Runs a target for its budget and prints one line of counts; panics on a failure.
pub fn fuzz<P: Clone + Send + 'static>(target: Target<P>, known: &[KnownPanic]) {
    install_hook();
    let long = std::env::var("MUSCO_FUZZ_SECONDS").ok().map(|s| {
        s.trim()
            .parse::<f64>()
            .unwrap_or_else(|_| panic!("MUSCO_FUZZ_SECONDS={s}: expected seconds"))
    });
    // One seed for every target of the run.
    static CLOCK_SEED: OnceLock<u64> = OnceLock::new();
    let seed = env_u64("MUSCO_FUZZ_SEED").unwrap_or_else(|| match long {
        Some(_) => *CLOCK_SEED.get_or_init(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_secs())
        }),
        None => CI_SEED,
    });
    let replay = env_u64("MUSCO_FUZZ_CASE");
    let (seconds, most_cases) = match (replay, long) {
        (Some(_), _) => (f64::INFINITY, 1),
        (None, Some(s)) => (s, u64::MAX),
        (None, None) => (CI_SECONDS, CI_CASES),
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("fuzz")
        .join(target.name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the work directory");

    let start = Instant::now();
    let (mut cases, mut accepted, mut refused, mut skipped, mut known_hits) = (0u64, 0, 0, 0, 0);
    let mut number = replay.unwrap_or(0);
    while cases < most_cases && start.elapsed().as_secs_f64() < seconds {
        let case = (target.generate)(&mut Rng::for_case(seed, target.name, number));
        let kept = case.clone();
        let result = run_case(&target, &dir, case);
        cases += 1;
        let failure = match result {
            Err(overrun) => Some(overrun),
            Ok(Ok(Outcome::Accepted)) => {
                accepted += 1;
                None
            }
            Ok(Ok(Outcome::Refused(message))) if message.trim().is_empty() => {
                Some("refused with an empty message".into())
            }
            Ok(Ok(Outcome::Refused(_))) => {
                refused += 1;
                None
            }
            Ok(Ok(Outcome::Skipped)) => {
                skipped += 1;
                None
            }
            Ok(Err(message))
                if known
                    .iter()
                    .any(|k| k.target == target.name && message.contains(k.message)) =>
            {
                if known_hits == 0 {
                    let k = known.iter().find(|k| message.contains(k.message));
                    let reproducer = k.map_or("", |k| k.reproducer);
                    println!(
                        "{}: case {number}: known panic ({reproducer}): {message}",
                        target.name
                    );
                }
                known_hits += 1;
                None
            }
            Ok(Err(message)) => Some(message),
        };
        let failure = failure.or_else(|| {
            let peak = peak_resident_bytes();
            (peak > MEMORY_LIMIT_BYTES).then(|| {
                format!("the process's peak resident size reached {peak} bytes (limit {MEMORY_LIMIT_BYTES})")
            })
        });
        if let Some(message) = failure {
            let path = write_reproducer(target.name, seed, number, &kept);
            panic!(
                "{}: case {number} of seed {seed}: {message}\n  input: {}\n  made by: {}\n  \
                 replay: MUSCO_FUZZ_SEED={seed} MUSCO_FUZZ_CASE={number} cargo test --release \
                 --test fuzz {} -- --nocapture",
                target.name,
                path.display(),
                kept.what.join("; "),
                target.name
            );
        }
        number += 1;
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "fuzz {:<28} seed {seed} seconds {:.1} cases {cases} ok {accepted} refused {refused} \
         skipped {skipped} known {known_hits} panics 0",
        target.name,
        start.elapsed().as_secs_f64()
    );
    assert!(cases > 0, "{}: no case ran", target.name);
}

/// Runs one stored case (an input the fuzzer once failed on, fixed since) through a target:
/// it must end accepted, refused with a message, or skipped, within the limits.
pub fn replay_found<P: Clone + Send + 'static>(target: Target<P>, case: Case<P>) {
    install_hook();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("fuzz-found")
        .join(target.name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the work directory");
    let what = case.what.join("; ");
    match run_case(&target, &dir, case) {
        Err(message) | Ok(Err(message)) => panic!("{}: {what}: {message}", target.name),
        Ok(Ok(Outcome::Refused(message))) if message.trim().is_empty() => {
            panic!("{}: {what}: refused with an empty message", target.name)
        }
        Ok(Ok(_)) => {}
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_busy_thread_accumulates_cpu_time_no_faster_than_the_clock() {
    let tid = std::fs::read_link("/proc/thread-self").unwrap();
    let tid = tid.file_name().unwrap().to_string_lossy().into_owned();
    let before = thread_cpu_time(&tid).unwrap();
    let start = Instant::now();
    // Reading /proc is itself CPU work: spin on it until 200 ms are counted.
    let used = loop {
        let used = thread_cpu_time(&tid).unwrap() - before;
        if used >= Duration::from_millis(200) || start.elapsed() > Duration::from_secs(30) {
            break used;
        }
    };
    assert!(
        used >= Duration::from_millis(200),
        "{used:?} after {:?}",
        start.elapsed()
    );
    // Two 10 ms ticks of rounding.
    let bound = start.elapsed() + Duration::from_millis(20);
    assert!(used <= bound, "{used:?} in {:?}", start.elapsed());
}
