//! Interrupts: on SIGINT (Ctrl-C), SIGTERM (Slurm's `scancel`, a time limit) or SIGHUP, every
//! staged temporary output is removed ([`musco::io::output::abandon_staged`]) and the process
//! exits with the shell's status for the signal, 128 + its number (130, 143, 129). Outputs
//! already committed stay, and are in their directory's manifest.
//!
//! The signal handler itself only writes the signal's number into a pipe (`write` is
//! async-signal-safe, POSIX.1-2017 §2.4.3); a thread reading the pipe does the cleanup.
//! Interrupted system calls restart (`SA_RESTART`), so the workers never see `EINTR`.

use std::io::Read;
use std::os::fd::FromRawFd;
use std::sync::atomic::{AtomicI32, Ordering};

use musco::io::output::abandon_staged;

/// The write end of the pipe, for the handler.
static PIPE: AtomicI32 = AtomicI32::new(-1);

extern "C" fn on_signal(signal: libc::c_int) {
    let byte = signal as u8;
    // SAFETY: `write` of one byte from a live local to a file descriptor; nothing else.
    unsafe {
        libc::write(PIPE.load(Ordering::Relaxed), (&byte as *const u8).cast(), 1);
    }
}

/// Installs the handler for the whole process (once, before any output is staged). Without a
/// pipe or thread (a system out of resources) interrupts keep their default action.
pub fn install() {
    let mut ends = [0; 2];
    // SAFETY: `pipe` fills the two-element array it is given.
    if unsafe { libc::pipe(ends.as_mut_ptr()) } != 0 {
        return;
    }
    // SAFETY: the read end is a fresh descriptor owned by nothing else.
    let mut reader = unsafe { std::fs::File::from_raw_fd(ends[0]) };
    let cleanup = move || {
        let mut signal = [0u8];
        if reader.read_exact(&mut signal).is_err() {
            return;
        }
        let removed = abandon_staged();
        let name = match libc::c_int::from(signal[0]) {
            libc::SIGINT => "SIGINT",
            libc::SIGTERM => "SIGTERM",
            _ => "SIGHUP",
        };
        eprintln!(
            "interrupted by {name}: removed {removed} unfinished output file(s); outputs \
             already written are kept"
        );
        std::process::exit(128 + i32::from(signal[0]));
    };
    if std::thread::Builder::new()
        .name("interrupt".into())
        .spawn(cleanup)
        .is_err()
    {
        return;
    }
    PIPE.store(ends[1], Ordering::Relaxed);
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: sigaction structs are plain data (zero is a valid empty mask); `on_signal` is
        // async-signal-safe. A signal the parent set to be ignored (`nohup`, a background job)
        // stays ignored.
        unsafe {
            let mut previous: libc::sigaction = std::mem::zeroed();
            libc::sigaction(signal, std::ptr::null(), &mut previous);
            if previous.sa_sigaction == libc::SIG_IGN {
                continue;
            }
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
}
