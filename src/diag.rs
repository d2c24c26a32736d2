//! Messages on standard error that never decide a run's result: a write that fails (standard
//! error closed, on a full disk, or read by a program that went away, as `2>&1 | head -1`) is
//! dropped and the work goes on, so that the exit status is the work's.
//!
//! The library's warnings go through the `log` crate (target `defish…`, level `Warn`): the
//! command line prints them as `warning:` lines through [`stderr`]; a program using the library
//! sees them in its own logger, or not at all.

use std::fmt;
use std::io::Write;

/// Writes `args` to standard error, ignoring any failure.
pub fn stderr(args: fmt::Arguments) {
    let mut e = std::io::stderr().lock();
    let _ = e.write_fmt(args);
    let _ = e.flush();
}

/// `eprintln!` that ignores a failed write (see the module's note).
#[macro_export]
macro_rules! say {
    () => {
        $crate::diag::stderr(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::diag::stderr(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// A logger for the command line: the library's warnings (and nothing of other crates') as
/// `warning:` lines on standard error.
pub struct WarningLines;

impl log::Log for WarningLines {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn && m.target().starts_with("defish")
    }

    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            stderr(format_args!("warning: {}\n", record.args()));
        }
    }

    fn flush(&self) {}
}
