//! The `defish` command line: a thin layer over the library (geometry.md §6).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use defish::decode::{self, Budget};
use defish::setup::{self, LensChoice, ViewChoice};
use defish::error::check_size;
use defish::model::{Circle, Mapping};
use defish::{say, still, AdapterPreference, Context, Error, Interp, Remapper};

mod args;
mod correct;
mod map;
mod synth;
mod detect;
mod stream;
mod bench;
mod lens;
mod profile;
mod video;

use args::*;
use correct::*;
use map::*;
use synth::*;
use detect::*;
use stream::*;
use bench::*;
use lens::*;
use profile::*;
use video::*;

/// A progress bar of `len` pieces of work called `what` (a count, where the length is not
/// known), with their rate and the time left; hidden where `shown` is false (off a terminal).
pub(crate) fn progress(len: Option<u64>, what: &'static str, shown: bool) -> indicatif::ProgressBar {
    if !shown {
        return indicatif::ProgressBar::hidden();
    }
    let template = if len.is_some() { "{bar:40} {pos}/{len} {what}, {rate}, {eta} left" } else { "{spinner} {pos} {what}, {rate}, {elapsed}" };
    let style = indicatif::ProgressStyle::with_template(template)
        .expect("a valid template")
        .with_key("what", move |_: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(what);
        })
        .with_key("rate", move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            // The average since the start (indicatif's own rate follows the last few steps).
            let _ = write!(w, "{:.1} {what}/s", s.pos() as f64 / s.elapsed().as_secs_f64().max(1e-9));
        });
    let bar = len.map_or_else(indicatif::ProgressBar::new_spinner, indicatif::ProgressBar::new);
    bar.set_style(style);
    bar
}

/// A usage error found after parsing (options that do not go together): exit status 2, in
/// clap's words and format.
pub(crate) fn usage(msg: &str) -> anyhow::Error {
    use clap::CommandFactory;
    Cli::command().error(clap::error::ErrorKind::ArgumentConflict, msg).into()
}

pub(crate) fn main() -> ExitCode {
    let cli = Cli::parse();
    static WARNINGS: defish::diag::WarningLines = defish::diag::WarningLines;
    if log::set_logger(&WARNINGS).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    if let Err(e) = defish::interrupt::install() {
        say!("error: cannot watch for Ctrl-C: {e}");
        return ExitCode::FAILURE;
    }
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<clap::Error>() => e.downcast::<clap::Error>().expect("checked").exit(),
        Err(e) => {
            say!("error: {}", error_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes on one line.
pub(crate) fn error_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        // Some errors (the image crate's) repeat their source in their own message.
        let cause = cause.to_string();
        if !line.contains(&cause) {
            line.push_str(&format!(": {cause}"));
        }
    }
    line
}

pub(crate) struct Log {
    pub(crate) on: bool,
    pub(crate) start: Instant,
}

impl Log {
    pub(crate) fn say(&self, msg: impl FnOnce() -> String) {
        if self.on {
            say!("[{:7.1} ms] {}", self.start.elapsed().as_secs_f64() * 1e3, msg());
        }
    }
}

pub(crate) fn open_gpu(cli: &Cli, log: &Log) -> anyhow::Result<Remapper> {
    let ctx = Context::new(cli.adapter)?;
    log.say(|| format!("adapter: {}", ctx.describe()));
    Ok(Remapper::new(&ctx)?)
}

pub(crate) fn run(cli: &Cli) -> anyhow::Result<()> {
    let log = Log { on: cli.verbose, start: Instant::now() };
    match &cli.command {
        Command::Correct(a) => correct(cli, a, &log),
        Command::Map(a) => map(cli, a, &log),
        Command::Detect(a) => detect(a, &log),
        Command::Stream(a) => stream(cli, a, &log),
        Command::Video(a) => video(cli, a, &log),
        Command::Bench(a) => bench(cli, a, &log),
        Command::Synth(a) => synth(a, &log),
        Command::Lens(LensCommand::Search(a)) => lens_search(a, &log),
    }
}

/// Fails unless a file can be written at `path`: its folder exists and it is not a folder.
pub(crate) fn check_writable(path: &std::path::Path) -> anyhow::Result<()> {
    if path.is_dir() {
        anyhow::bail!("cannot write {}: it is a folder", path.display());
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !parent.is_dir() {
        anyhow::bail!("cannot write {}: folder {} does not exist", path.display(), parent.display());
    }
    Ok(())
}

/// Writes a text file by way of a temporary name beside it, so that a failure leaves nothing.
pub(crate) fn write_text(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    still::write_atomic(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| Error::Io { what: "cannot write", path: path.to_owned(), source })
    })?;
    Ok(())
}

/// Writes `text` to stdout; a reader that went away (`| head`) is not an error.
pub(crate) fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(anyhow::anyhow!("cannot write to stdout: {e}")),
        _ => Ok(()),
    }
}
