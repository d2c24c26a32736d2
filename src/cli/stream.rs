//! `defish stream`: video through pipes.

use super::*;

pub(crate) fn stream(cli: &Cli, a: &StreamArgs, log: &Log) -> anyhow::Result<()> {
    use defish::stream::{self, Input, Options};
    use std::io::IsTerminal;
    let input = match a.format {
        FormatArg::Y4m if a.size.is_some() || a.pix_fmt.is_some() => {
            return Err(usage("--size and --pix-fmt are for raw frames; a y4m stream's header gives the size and format (the output's size is --out-size)"));
        }
        FormatArg::Y4m => Input::Y4m,
        FormatArg::Raw => {
            let (Some((width, height)), Some(pix_fmt)) = (a.size, a.pix_fmt) else {
                use clap::CommandFactory;
                Cli::command()
                    .error(
                        clap::error::ErrorKind::MissingRequiredArgument,
                        "raw frames need --size WxH and --pix-fmt (or use --format y4m)",
                    )
                    .exit()
            };
            Input::Raw { width, height, format: pix_fmt }
        }
    };
    let (lens, view, sampling, dual) = a.dual.with(&a.chain, &a.sampling, a.out_size)?;
    say_lens(log, &lens);
    if a.dual.stereo && a.view_path.is_some() {
        return Err(usage("--view-path moves one view; a VR180 frame's eyes are fixed 180° latlongs (--yaw, --pitch and --roll turn both)"));
    }
    let view_path = a.view_path.as_deref().map(defish::view_path::ViewPath::load).transpose()?;
    let mut dual = dual;
    // A pair from two streams: joined side by side as they are read, the second's circle
    // moving right by the first's width.
    let pair = match &a.second_input {
        None => None,
        Some(_) if dual.is_none() => return Err(usage("--second-input is a pair's second lens: with --dual or --stereo")),
        Some(path) => {
            let file = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("cannot open --second-input {}: {e}", path.display()))?;
            let pair = stream::Pair::new(std::io::stdin(), std::io::BufReader::with_capacity(1 << 20, file), input)?;
            if let Some((_, setup::DualLenses::Ideal(Some((_, back))))) = &mut dual {
                back.cx += f64::from(pair.half_size().0);
            }
            Some(pair)
        }
    };
    let input = if pair.is_some() { input.joined() } else { input };
    let opts = Options { job: setup::Job { lens, view, circle: a.chain.circle, dual }, interp: sampling, view_path, even: false };
    let remapper = open_gpu(cli, log)?;
    // Frames so far and their rate on a terminal (the length of a stream is not known).
    let bar = progress(None, "frames", std::io::stderr().is_terminal());
    let reader: Box<dyn std::io::Read + Send> = match pair {
        Some(p) => Box::new(p),
        None => Box::new(std::io::stdin()),
    };
    let result = stream::run(&remapper, input, &opts, reader, raw_stdout(), |frames, _| bar.set_position(frames));
    match result {
        Ok(r) => {
            // The last count stays on the terminal.
            if r.frames > 0 {
                bar.finish();
            } else {
                bar.finish_and_clear();
            }
            for note in &r.notes {
                log.say(|| format!("note: {note}"));
            }
            for remark in &r.remarks {
                say!("note: {remark}");
            }
            log.say(|| {
                // The chain names the circles; say where they were found, if they were.
                let circles = if opts.job.dual.is_some() { "circles" } else { "circle" };
                let found = r.detected.map_or(String::new(), |f| format!(" ({circles} detected on frame {})", f + 1));
                format!(
                    "{} frame{} {}x{} -> {}x{}{found}: {}, {:.2} s, {:.1} frames/s",
                    r.frames,
                    if r.frames == 1 { "" } else { "s" },
                    r.in_size.0,
                    r.in_size.1,
                    r.out_size.0,
                    r.out_size.1,
                    r.chain.as_deref().unwrap_or("no lens (no frames)"),
                    r.seconds,
                    r.frames as f64 / r.seconds.max(1e-9)
                )
            });
            Ok(())
        }
        // The reader of our output went away (`| head`): stop quietly, as other filters do.
        Err(defish::Error::Closed) => Ok(()),
        Err(e) => {
            bar.finish_and_clear();
            Err(e.into())
        }
    }
}

/// Standard output as a plain file where the platform allows: `Stdout` is line buffered, and
/// looking for the last newline in every frame written through it is a pass over the frame.
pub(crate) fn raw_stdout() -> Box<dyn std::io::Write + Send> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        if let Ok(fd) = std::io::stdout().as_fd().try_clone_to_owned() {
            return Box::new(std::fs::File::from(fd));
        }
    }
    Box::new(std::io::stdout())
}
