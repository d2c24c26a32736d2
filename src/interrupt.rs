//! Ctrl-C (SIGINT) and SIGTERM: the process stops between whole pieces of output, never inside
//! one, and leaves no temporary file behind.
//!
//! Everything that must not be cut in half (renaming a finished temporary file into place,
//! writing one frame of a stream and flushing it) runs inside a [`critical`] section, and every
//! temporary file is registered there from the moment it is created. The signal thread that
//! [`install`] starts takes the same lock: it waits for the section in progress to end, removes
//! the registered temporary files, prints one `error:` line and exits with 128 + the signal's
//! number (130 for SIGINT, 143 for SIGTERM), still holding the lock so that nothing starts after.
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

/// Starts the signal thread for SIGINT and SIGTERM (see the module's note).
#[cfg(unix)]
pub fn install() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new().name("signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let state = critical();
            for t in &state.0.temps {
                let _ = std::fs::remove_file(t);
            }
            let name = if sig == SIGINT { "SIGINT" } else { "SIGTERM" };
            eprintln!("error: interrupted by {name}; no partial output was left");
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
