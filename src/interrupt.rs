//! Ctrl-C (SIGINT), SIGTERM and every other terminating signal that can be caught (SIGHUP,
//! SIGUSR1, …): the process stops between whole pieces of output, never inside one, and leaves
//! no temporary file behind.
//!
//! Everything that must not be cut in half (renaming a finished temporary file into place,
//! writing one frame of a stream and flushing it) runs inside a [`critical`] section, and every
//! temporary file is registered there from the moment it is created. The signal thread that
//! [`install`] starts takes the same lock: it waits for the section in progress to end, removes
//! the registered temporary files, prints one `error:` line and exits with 128 + the signal's
//! number (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP), still holding the lock so that nothing starts after.
//!
//! Without [`install`] (the library used on its own) the lock is just a lock, and temporary
//! files are still removed on every error path by their owners.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// What the signal thread cleans up.
struct State {
    temps: Vec<PathBuf>,
}

static STATE: Mutex<State> = Mutex::new(State { temps: Vec::new() });

/// A section that a signal does not cut: held, the signal thread waits for it to end.
pub struct Critical(MutexGuard<'static, State>);

/// Enters a critical section (see the module's note).
pub fn critical() -> Critical {
    Critical(STATE.lock().unwrap_or_else(|poisoned| poisoned.into_inner()))
}

impl Critical {
    /// Registers a temporary file to be removed if a signal stops the process.
    pub fn register(&mut self, temp: &Path) {
        self.0.temps.push(temp.to_owned());
    }

    /// Forgets a temporary file that was renamed into place or removed.
    pub fn forget(&mut self, temp: &Path) {
        self.0.temps.retain(|t| t != temp);
    }
}

/// The signals whose default action ends the process and that a program may catch: each one
/// is cleaned up after as Ctrl-C is (a terminal closed, `kill -USR1`, a CPU or file-size limit,
/// a timer). SIGPIPE is not among them: it is ignored, and a write to a closed pipe fails.
#[cfg(unix)]
fn terminating() -> Vec<i32> {
    use signal_hook::consts::signal::*;
    #[allow(unused_mut)]
    let mut v = vec![SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGUSR1, SIGUSR2, SIGALRM, SIGVTALRM, SIGPROF, SIGXCPU, SIGXFSZ, SIGIO];
    // Linux's SIGSTKFLT (16) and SIGPWR (30), which signal-hook names no constant for.
    #[cfg(any(target_os = "linux", target_os = "android"))]
    v.extend([16, 30]);
    v
}

/// Starts the signal thread for every terminating signal that can be caught (see the
/// module's note).
#[cfg(unix)]
pub fn install() -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new(terminating())?;
    std::thread::Builder::new().name("signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let state = critical();
            for t in &state.0.temps {
                let _ = std::fs::remove_file(t);
            }
            let name = signal_hook::low_level::signal_name(sig).map_or_else(|| format!("signal {sig}"), str::to_owned);
            crate::say!("error: interrupted by {name}; no partial output was left");
            std::process::exit(128 + sig);
        }
    })?;
    Ok(())
}

/// Elsewhere the platform's default handling stays.
#[cfg(not(unix))]
pub fn install() -> std::io::Result<()> {
    Ok(())
}
