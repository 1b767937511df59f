//! Interrupts: on SIGINT (Ctrl-C) or SIGTERM (Slurm's `scancel`, a time limit) every staged
//! temporary output is removed ([`musco::io::output::abandon_staged`]) and the process exits
//! with the shell's status for the signal, 128 + its number (130, 143). Outputs already
//! committed stay, and are in their directory's manifest.
//!
//! signal-hook's handler only records the signal (async-signal-safe); a thread waiting on its
//! iterator does the cleanup. SIGHUP keeps its default, so a run under `nohup` is not stopped.

use std::io::IsTerminal;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

use musco::io::output::abandon_staged;

/// Installs the handler for the whole process (once, before any output is staged). The
/// handler is registered by the thread that waits for it, so that if either cannot be set up
/// (a system out of resources) interrupts keep their default action.
pub fn install() {
    let (registered, wait) = std::sync::mpsc::channel();
    let cleanup = move || {
        let signals = Signals::new([SIGINT, SIGTERM]);
        let _ = registered.send(());
        let Some(signal) = signals.ok().and_then(|mut s| s.forever().next()) else {
            return;
        };
        let removed = abandon_staged();
        let name = if signal == SIGINT {
            "SIGINT"
        } else {
            "SIGTERM"
        };
        // On a terminal the line may hold `musco solve`'s spinner: erase it first.
        let erase = if std::io::stderr().is_terminal() {
            "\r\x1b[2K"
        } else {
            ""
        };
        eprintln!(
            "{erase}interrupted by {name}: removed {removed} unfinished output file(s); outputs \
             already written are kept"
        );
        std::process::exit(128 + signal);
    };
    if std::thread::Builder::new()
        .name("interrupt".into())
        .spawn(cleanup)
        .is_ok()
    {
        let _ = wait.recv();
    }
}
